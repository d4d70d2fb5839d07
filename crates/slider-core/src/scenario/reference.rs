//! Desired trajectories (Assumption 2: smooth and bounded): hold a pose, follow a circle,
//! pass through timed waypoints with quintic (minimum-jerk) segments that start and end
//! at rest, so position, velocity and acceleration are continuous everywhere, or follow a
//! recorded reference: samples joined by shape-preserving cubics (PCHIP), so position and
//! velocity are continuous and no overshoot appears between samples (a recorded step stays
//! a monotone ramp between its two samples); the acceleration is that of the cubics,
//! continuous inside a segment and not across samples.

use serde::Deserialize;
use std::f64::consts::TAU;

use crate::config::{ConfigError, check};
use crate::limits::{MAX_DURATION_S, MAX_HEADING_RAD, MAX_POSITION_M, REFERENCE_PERIOD_RANGE_S};
use crate::msg::{Reference, Vec3};

/// How the desired heading moves along a circle.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum HeadingSpec {
    /// A fixed heading (rad).
    Constant {
        /// The heading (rad).
        theta_rad: f64,
    },
    /// Face along the direction of travel, plus an offset (rad).
    Tangent {
        /// Added to the direction of travel (rad).
        offset_rad: f64,
    },
}

/// Sense of travel on a circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    /// Counter-clockwise, seen from above (+Z up).
    Ccw,
    /// Clockwise.
    Cw,
}

/// A desired trajectory, as written in a scenario's `[reference]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// Position holding: a constant pose `[x m, y m, theta rad]`.
    Hold {
        /// `[x m, y m, theta rad]`, world frame.
        pose: [f64; 3],
    },
    /// A circle: centre (m), radius (m), period of one lap (s), angle on the circle at
    /// t = 0 (rad, from +X), sense of travel, heading law.
    Circle {
        /// Centre `[x, y]` (m, world frame).
        center_m: [f64; 2],
        /// Radius (m), in (0, 100].
        radius_m: f64,
        /// Time of one lap (s).
        period_s: f64,
        /// Angle on the circle at t = 0 (rad, from +X).
        phase_rad: f64,
        /// Sense of travel.
        direction: Direction,
        /// How the desired heading moves.
        heading: HeadingSpec,
    },
    /// Timed waypoints `[t s, x m, y m, theta rad]`, strictly increasing in time, the first
    /// at t = 0; the pose is held after the last one.
    Waypoints {
        /// `[t s, x m, y m, theta rad]`, increasing in time, the first at t = 0.
        points: Vec<[f64; 4]>,
    },
    /// A recorded reference: samples `[t s, x m, y m, theta rad]` (heading unwrapped),
    /// strictly increasing in time from t >= 0, joined by monotone cubic Hermite segments
    /// (Fritsch-Carlson slopes, as SciPy's `PchipInterpolator`) with zero slope at the
    /// first and last sample; the first pose is held before it and the last after it, so
    /// the velocity is continuous everywhere. `slider-twin import` writes this kind from
    /// a recording's `/slider/reference`.
    Recorded {
        /// `[t s, x m, y m, theta rad]`, increasing in time from t >= 0.
        points: Vec<[f64; 4]>,
    },
    /// Go to a free payload and dock with it ([`crate::contact`]): hold the initial pose
    /// until `start_s`, then a quintic rest-to-rest segment to the docking pose at
    /// `arrive_s`, then the waypoints `after` (`[t s, x m, y m, theta rad]`, later than
    /// `arrive_s`, increasing), holding the last. The docking pose has the heading
    /// `theta_rad` and puts the docking point `overshoot_m` beyond the payload's surface
    /// along the interface's direction, the payload where the scenario puts it at t = 0
    /// (resolved once, when the scenario is loaded, [`ReferenceSpec::resolve_approach`]).
    Approach {
        /// A free payload's name.
        payload: String,
        /// Start of the approach (s); default 0.
        #[serde(default)]
        start_s: f64,
        /// Arrival at the docking pose (s).
        arrive_s: f64,
        /// Heading at the docking pose (rad).
        theta_rad: f64,
        /// How far the docking point aims beyond the payload's surface (m): the segment
        /// is rest-to-rest, so contact happens while it is still moving, slowly.
        overshoot_m: f64,
        /// Waypoints after the docking pose (carry, release, back off); default none.
        #[serde(default)]
        after: Vec<[f64; 4]>,
        /// The resolved waypoints (from the initial pose, the payload and the docking
        /// interface); empty until [`ReferenceSpec::resolve_approach`].
        #[serde(skip)]
        resolved: Vec<[f64; 4]>,
    },
}

impl ReferenceSpec {
    /// Checks the numbers a trajectory needs against their physical ranges
    /// ([`crate::limits`]): positions at most 100 m and headings at most 1000 rad in
    /// magnitude, a circle's radius in (0, 100] m and its period in [1, 360000] s,
    /// waypoint times from 0, increasing, at most one hour. The error names the key
    /// (`reference.radius_m`) and the value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let pos = |key: &str, v: f64| check::magnitude_at_most(key, v, MAX_POSITION_M, "m");
        let ang = |key: &str, v: f64| check::magnitude_at_most(key, v, MAX_HEADING_RAD, "rad");
        match self {
            ReferenceSpec::Hold { pose } => {
                pos("reference.pose[0]", pose[0])?;
                pos("reference.pose[1]", pose[1])?;
                ang("reference.pose[2]", pose[2])
            }
            ReferenceSpec::Circle {
                center_m,
                radius_m,
                period_s,
                phase_rad,
                heading,
                ..
            } => {
                pos("reference.center_m[0]", center_m[0])?;
                pos("reference.center_m[1]", center_m[1])?;
                check::positive_at_most("reference.radius_m", *radius_m, MAX_POSITION_M, "m")?;
                let (lo, hi) = REFERENCE_PERIOD_RANGE_S;
                check::within("reference.period_s", *period_s, lo, hi, "s")?;
                ang("reference.phase_rad", *phase_rad)?;
                match heading {
                    HeadingSpec::Constant { theta_rad } => {
                        ang("reference.heading.theta_rad", *theta_rad)
                    }
                    HeadingSpec::Tangent { offset_rad } => {
                        ang("reference.heading.offset_rad", *offset_rad)
                    }
                }
            }
            ReferenceSpec::Waypoints { points } => {
                if let Some(p) = points.first().filter(|p| p[0] != 0.0) {
                    return Err(ConfigError::number(
                        "reference.points[0][0]",
                        p[0],
                        "0 (the first waypoint is at t = 0)",
                    ));
                }
                check_points(points)
            }
            ReferenceSpec::Recorded { points } => check_points(points),
            ReferenceSpec::Approach {
                start_s,
                arrive_s,
                theta_rad,
                overshoot_m,
                after,
                resolved,
                ..
            } => {
                check::within("reference.start_s", *start_s, 0.0, MAX_DURATION_S, "s")?;
                if !(*arrive_s > *start_s && *arrive_s <= MAX_DURATION_S) {
                    return Err(ConfigError::number(
                        "reference.arrive_s",
                        *arrive_s,
                        format!(
                            "later than reference.start_s = {start_s}, at most {MAX_DURATION_S} s"
                        ),
                    ));
                }
                ang("reference.theta_rad", *theta_rad)?;
                check::within("reference.overshoot_m", *overshoot_m, 0.0, 0.5, "m")?;
                for (k, p) in after.iter().enumerate() {
                    let key = |i: usize| format!("reference.after[{k}][{i}]");
                    pos(&key(1), p[1])?;
                    pos(&key(2), p[2])?;
                    ang(&key(3), p[3])?;
                    let prev = if k == 0 { *arrive_s } else { after[k - 1][0] };
                    if p[0] <= prev || p[0] > MAX_DURATION_S {
                        return Err(ConfigError::number(
                            format!("reference.after[{k}][0]"),
                            p[0],
                            format!(
                                "later than the point before it ({prev} s), at most {MAX_DURATION_S} s"
                            ),
                        ));
                    }
                }
                if resolved.is_empty() {
                    return Err(ConfigError::new(
                        "reference.payload",
                        "(unresolved)",
                        "a free payload of the scenario, with a docking interface in the platform",
                    ));
                }
                check_points(resolved)
            }
        }
    }

    /// Fills an `approach` reference's waypoints: from `initial_pose` (held until
    /// `start_s`) to the docking pose next to `payload` (pose `[x, y, theta]` at t = 0,
    /// `shape`) for an interface at `dock_point_in_body_m` facing `dock_direction_in_body`
    /// (unit), then `after`. Nothing for the other kinds.
    pub fn resolve_approach(
        &mut self,
        initial_pose: [f64; 3],
        payload_pose: [f64; 3],
        shape: &crate::payload::PayloadShape,
        dock_point_in_body_m: [f64; 2],
        dock_direction_in_body: [f64; 2],
    ) {
        let ReferenceSpec::Approach {
            start_s,
            arrive_s,
            theta_rad,
            overshoot_m,
            after,
            resolved,
            ..
        } = self
        else {
            return;
        };
        let (s, c) = theta_rad.sin_cos();
        let rot = |v: [f64; 2]| [c * v[0] - s * v[1], s * v[0] + c * v[1]];
        let u = rot(dock_direction_in_body);
        // The payload's extent towards the Slider: its support distance along -u.
        let half = match shape {
            crate::payload::PayloadShape::Disk { radius_m } => *radius_m,
            crate::payload::PayloadShape::Box { size_m: [a, b] } => {
                let (ps, pc) = payload_pose[2].sin_cos();
                // u in the payload's frame
                let ux = pc * u[0] + ps * u[1];
                let uy = -ps * u[0] + pc * u[1];
                ux.abs() * a / 2.0 + uy.abs() * b / 2.0
            }
        };
        let d = rot(dock_point_in_body_m);
        let reach = half - *overshoot_m;
        let target = [
            payload_pose[0] - reach * u[0] - d[0],
            payload_pose[1] - reach * u[1] - d[1],
            *theta_rad,
        ];
        let [x0, y0, th0] = initial_pose;
        let mut points = vec![[0.0, x0, y0, th0]];
        if *start_s > 0.0 {
            points.push([*start_s, x0, y0, th0]);
        }
        points.push([*arrive_s, target[0], target[1], target[2]]);
        points.extend(after.iter().copied());
        *resolved = points;
    }

    /// The desired pose, velocity and acceleration at time `t_s`.
    pub fn at(&self, t_s: f64) -> Reference {
        let (p, v, a) = match self {
            ReferenceSpec::Hold { pose } => (Vec3::from(*pose), Vec3::zeros(), Vec3::zeros()),
            ReferenceSpec::Circle {
                center_m,
                radius_m,
                period_s,
                phase_rad,
                direction,
                heading,
            } => {
                let sign = match direction {
                    Direction::Ccw => 1.0,
                    Direction::Cw => -1.0,
                };
                let w = sign * TAU / period_s;
                let phi = phase_rad + w * t_s;
                let (s, c) = phi.sin_cos();
                let r = *radius_m;
                let (theta, theta_dot) = match heading {
                    HeadingSpec::Constant { theta_rad } => (*theta_rad, 0.0),
                    // Velocity direction is phi + sign*pi/2; unwrapped, so it keeps turning.
                    HeadingSpec::Tangent { offset_rad } => {
                        (phi + sign * std::f64::consts::FRAC_PI_2 + offset_rad, w)
                    }
                };
                (
                    Vec3::new(center_m[0] + r * c, center_m[1] + r * s, theta),
                    Vec3::new(-r * w * s, r * w * c, theta_dot),
                    Vec3::new(-r * w * w * c, -r * w * w * s, 0.0),
                )
            }
            ReferenceSpec::Waypoints { points } => waypoints_at(points, t_s),
            ReferenceSpec::Recorded { points } => recorded_at(points, t_s),
            ReferenceSpec::Approach { resolved, .. } if !resolved.is_empty() => {
                waypoints_at(resolved, t_s)
            }
            // Unresolved (refused by validate): rest at the origin.
            ReferenceSpec::Approach { .. } => (Vec3::zeros(), Vec3::zeros(), Vec3::zeros()),
        };
        Reference {
            t_s,
            pose_in_world: p,
            vel_in_world: v,
            acc_in_world: a,
        }
    }
}

/// Timed samples `[t, x, y, theta]`: at least one, times from 0 to an hour and strictly
/// increasing, positions and headings in range.
fn check_points(points: &[[f64; 4]]) -> Result<(), ConfigError> {
    if points.is_empty() {
        return Err(ConfigError::new(
            "reference.points",
            "[]",
            "at least one point",
        ));
    }
    for (k, p) in points.iter().enumerate() {
        let key = |i: usize| format!("reference.points[{k}][{i}]");
        check::within(&key(0), p[0], 0.0, MAX_DURATION_S, "s")?;
        check::magnitude_at_most(&key(1), p[1], MAX_POSITION_M, "m")?;
        check::magnitude_at_most(&key(2), p[2], MAX_POSITION_M, "m")?;
        check::magnitude_at_most(&key(3), p[3], MAX_HEADING_RAD, "rad")?;
        if k > 0 && p[0] <= points[k - 1][0] {
            return Err(ConfigError::number(
                key(0),
                p[0],
                "later than the point before it",
            ));
        }
    }
    Ok(())
}

/// Quintic rest-to-rest blend between successive waypoints.
fn waypoints_at(points: &[[f64; 4]], t_s: f64) -> (Vec3, Vec3, Vec3) {
    let pose = |k: usize| Vec3::new(points[k][1], points[k][2], points[k][3]);
    let last = points.len() - 1;
    if t_s >= points[last][0] {
        return (pose(last), Vec3::zeros(), Vec3::zeros());
    }
    if t_s <= 0.0 {
        return (pose(0), Vec3::zeros(), Vec3::zeros());
    }
    let k = points.partition_point(|p| p[0] <= t_s) - 1;
    let (t0, t1) = (points[k][0], points[k + 1][0]);
    let d = t1 - t0;
    let u = (t_s - t0) / d;
    // s(u) = 10u^3 - 15u^4 + 6u^5, s' = 30u^2(1-u)^2, s'' = 60u(1-u)(1-2u)
    let s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u);
    let ds = 30.0 * u * u * (1.0 - u) * (1.0 - u) / d;
    let dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (d * d);
    let delta = pose(k + 1) - pose(k);
    (pose(k) + delta * s, delta * ds, delta * dds)
}

/// Fritsch-Carlson slope of axis `i` at interior sample `k`: zero where the secants on
/// either side differ in sign or one is flat, else their weighted harmonic mean; zero
/// at the first and last sample.
fn pchip_slope(points: &[[f64; 4]], k: usize, i: usize) -> f64 {
    if k == 0 || k + 1 >= points.len() {
        return 0.0;
    }
    let (h0, h1) = (
        points[k][0] - points[k - 1][0],
        points[k + 1][0] - points[k][0],
    );
    let (d0, d1) = (
        (points[k][i] - points[k - 1][i]) / h0,
        (points[k + 1][i] - points[k][i]) / h1,
    );
    if d0 == 0.0 || d1 == 0.0 || (d0 > 0.0) != (d1 > 0.0) {
        return 0.0;
    }
    let (w0, w1) = (2.0 * h1 + h0, h1 + 2.0 * h0);
    (w0 + w1) / (w0 / d0 + w1 / d1)
}

/// Monotone cubic Hermite interpolation of recorded samples (see [`ReferenceSpec::Recorded`]).
fn recorded_at(points: &[[f64; 4]], t_s: f64) -> (Vec3, Vec3, Vec3) {
    let pose = |k: usize| Vec3::new(points[k][1], points[k][2], points[k][3]);
    let last = points.len() - 1;
    if t_s >= points[last][0] {
        return (pose(last), Vec3::zeros(), Vec3::zeros());
    }
    if t_s <= points[0][0] {
        return (pose(0), Vec3::zeros(), Vec3::zeros());
    }
    let k = points.partition_point(|p| p[0] <= t_s) - 1;
    let h = points[k + 1][0] - points[k][0];
    let u = (t_s - points[k][0]) / h;
    let mut out = [[0.0; 3]; 3];
    for i in 0..3 {
        let (m0, m1) = (
            pchip_slope(points, k, i + 1),
            pchip_slope(points, k + 1, i + 1),
        );
        let delta = points[k + 1][i + 1] - points[k][i + 1];
        // p(u) = p_k + delta (3u^2 - 2u^3) + h (m0 (u - 2u^2 + u^3) + m1 (u^3 - u^2)):
        // a flat segment (delta = m0 = m1 = 0) gives p_k exactly
        let p = points[k][i + 1]
            + delta * u * u * (3.0 - 2.0 * u)
            + h * (m0 * u * (1.0 - u) * (1.0 - u) + m1 * u * u * (u - 1.0));
        let v = delta * 6.0 * u * (1.0 - u) / h
            + m0 * (1.0 - 4.0 * u + 3.0 * u * u)
            + m1 * u * (3.0 * u - 2.0);
        let a =
            delta * (6.0 - 12.0 * u) / (h * h) + (m0 * (6.0 * u - 4.0) + m1 * (6.0 * u - 2.0)) / h;
        out[0][i] = p;
        out[1][i] = v;
        out[2][i] = a;
    }
    (Vec3::from(out[0]), Vec3::from(out[1]), Vec3::from(out[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn circle_is_on_radius_with_tangent_speed() {
        let c = ReferenceSpec::Circle {
            center_m: [0.1, -0.2],
            radius_m: 0.5,
            period_s: 40.0,
            phase_rad: 0.3,
            direction: Direction::Ccw,
            heading: HeadingSpec::Constant { theta_rad: 0.2 },
        };
        for t in [0.0, 3.7, 21.0] {
            let r = c.at(t);
            let d = r.pose_in_world.xy() - nalgebra::Vector2::new(0.1, -0.2);
            assert!((d.norm() - 0.5).abs() < 1e-12);
            // speed = 2 pi r / T
            assert!((r.vel_in_world.xy().norm() - TAU * 0.5 / 40.0).abs() < 1e-12);
            // velocity perpendicular to the radius, acceleration points to the centre
            assert!(d.dot(&r.vel_in_world.xy()).abs() < 1e-12);
            let a = r.acc_in_world.xy();
            assert!((a.norm() - 0.5 * (TAU / 40.0).powi(2)).abs() < 1e-12);
            assert!((a.normalize() + d.normalize()).norm() < 1e-9);
            assert_eq!(r.pose_in_world.z, 0.2);
        }
    }

    #[test]
    fn clockwise_circle_with_tangent_heading_by_hand() {
        // Radius 1 about the origin, 4 s per lap, clockwise from phase 0, tangent heading
        // with a 0.1 rad offset. At t = 1 s a clockwise lap has gone a quarter turn: the
        // point is (0, -1), moving at 2 pi / 4 = pi/2 m/s towards -X, so the heading
        // (direction of travel, unwrapped from -pi/2 at t = 0) is -pi + 0.1 and turns at
        // -pi/2 rad/s; the acceleration (pi/2)^2 points to the centre, +Y.
        let c = ReferenceSpec::Circle {
            center_m: [0.0, 0.0],
            radius_m: 1.0,
            period_s: 4.0,
            phase_rad: 0.0,
            direction: Direction::Cw,
            heading: HeadingSpec::Tangent { offset_rad: 0.1 },
        };
        let q = std::f64::consts::FRAC_PI_2;
        let r = c.at(1.0);
        let near =
            |a: f64, b: f64, what: &str| assert!((a - b).abs() < 1e-12, "{what}: {a} vs {b}");
        near(r.pose_in_world.x, 0.0, "x");
        near(r.pose_in_world.y, -1.0, "y");
        near(r.pose_in_world.z, -std::f64::consts::PI + 0.1, "heading");
        near(r.vel_in_world.x, -q, "vx");
        near(r.vel_in_world.y, 0.0, "vy");
        near(r.vel_in_world.z, -q, "heading rate");
        near(r.acc_in_world.x, 0.0, "ax");
        near(r.acc_in_world.y, q * q, "ay");
        // At t = 0 the clockwise start (1, 0) moves towards -Y: heading -pi/2 + 0.1.
        let r0 = c.at(0.0);
        near(r0.pose_in_world.z, -q + 0.1, "heading at 0");
        near(r0.vel_in_world.y, -q, "vy at 0");
        // Counter-clockwise, the same start moves towards +Y, heading +pi/2 + 0.1.
        let ccw = ReferenceSpec::Circle {
            center_m: [0.0, 0.0],
            radius_m: 1.0,
            period_s: 4.0,
            phase_rad: 0.0,
            direction: Direction::Ccw,
            heading: HeadingSpec::Tangent { offset_rad: 0.1 },
        };
        near(ccw.at(0.0).pose_in_world.z, q + 0.1, "ccw heading at 0");
        near(ccw.at(1.0).pose_in_world.y, 1.0, "ccw y at 1 s");
    }

    #[test]
    fn waypoints_are_smooth_and_hit_their_poses() {
        let w = ReferenceSpec::Waypoints {
            points: vec![[0.0, 0.0, 0.0, 0.0], [10.0, 1.0, -1.0, 0.5]],
        };
        assert_eq!(w.at(10.0).pose_in_world, Vec3::new(1.0, -1.0, 0.5));
        let mid = w.at(5.0);
        assert!((mid.pose_in_world - Vec3::new(0.5, -0.5, 0.25)).norm() < 1e-12);
        // peak speed of a minimum-jerk segment is 1.875 * distance / duration
        assert!((mid.vel_in_world.x - 1.875 * 1.0 / 10.0).abs() < 1e-12);
        assert!(mid.acc_in_world.norm() < 1e-12);
        assert!(
            w.at(0.0).vel_in_world.norm() < 1e-12 && w.at(9.999_999).vel_in_world.norm() < 1e-6
        );
    }
    #[test]
    fn recorded_samples_by_hand() {
        // Three samples on x: (0 s, 0 m), (1 s, 1 m), (3 s, 2 m); y and heading flat.
        // Secants 1 and 0.5 m/s; the slope at t = 1 s is the weighted harmonic mean with
        // w0 = 2 h1 + h0 = 5, w1 = h1 + 2 h0 = 4: 9 / (5/1 + 4/0.5) = 9/13 m/s. End slopes 0.
        let r = ReferenceSpec::Recorded {
            points: vec![
                [0.0, 0.0, 0.5, 0.2],
                [1.0, 1.0, 0.5, 0.2],
                [3.0, 2.0, 0.5, 0.2],
            ],
        };
        let m1 = 9.0 / 13.0;
        let near =
            |a: f64, b: f64, what: &str| assert!((a - b).abs() < 1e-12, "{what}: {a} vs {b}");
        // at the samples: the sample, with its slope
        near(r.at(1.0).pose_in_world.x, 1.0, "x at 1 s");
        near(r.at(1.0).vel_in_world.x, m1, "vx at 1 s");
        // mid first segment (u = 1/2, h = 1): 0 + 1 * 1/2 + 1 * (0 * 1/8 + m1 * (-1/8))
        near(r.at(0.5).pose_in_world.x, 0.5 - m1 / 8.0, "x at 0.5 s");
        // velocity there: 6 * 1/4 * 1 + m1 * (1/2 * (3/2 - 2)) = 1.5 - m1/4
        near(r.at(0.5).vel_in_world.x, 1.5 - m1 / 4.0, "vx at 0.5 s");
        // acceleration at u = 1/2: 0 + (0 + m1 * 1) / 1
        near(r.at(0.5).acc_in_world.x, m1, "ax at 0.5 s");
        // second segment at u = 1/2 (t = 2 s, h = 2): 1 + 1/2 + 2 (m1/8 + 0)
        near(r.at(2.0).pose_in_world.x, 1.5 + m1 / 4.0, "x at 2 s");
        // flat axes stay exactly flat, held before and after
        assert_eq!(r.at(0.7).pose_in_world.y, 0.5);
        assert_eq!(r.at(0.7).pose_in_world.z, 0.2);
        assert_eq!(r.at(2.9).vel_in_world.y, 0.0);
        assert_eq!(r.at(10.0).pose_in_world.x, 2.0);
        assert_eq!(r.at(10.0).vel_in_world.x, 0.0);
        // velocity continuous across the sample at 1 s
        assert!((r.at(1.0 - 1e-9).vel_in_world.x - m1).abs() < 1e-8);
        assert!((r.at(1.0 + 1e-9).vel_in_world.x - m1).abs() < 1e-8);
    }

    #[test]
    fn recorded_step_is_a_monotone_ramp_without_overshoot() {
        // a held setpoint that steps at 2 s: samples every 0.01 s
        let points: Vec<[f64; 4]> = (0..400)
            .map(|k| {
                let t = k as f64 * 0.01;
                [t, if t < 2.0 { 0.0 } else { 0.3 }, 0.0, 0.0]
            })
            .collect();
        let r = ReferenceSpec::Recorded { points };
        let mut last = 0.0;
        for k in 0..4000 {
            let x = r.at(k as f64 * 0.001).pose_in_world.x;
            assert!(
                (0.0..=0.3).contains(&x),
                "overshoot {x} at {} s",
                k as f64 * 0.001
            );
            assert!(x >= last, "not monotone at {} s", k as f64 * 0.001);
            last = x;
        }
        // flat before the step (both neighbouring secants zero): exactly the held value
        assert_eq!(r.at(1.985).pose_in_world.x, 0.0);
        assert_eq!(r.at(2.005).pose_in_world.x, 0.3);
        // the ramp between the two samples: a smoothstep over 10 ms, peak 1.5 * 0.3 / 0.01
        let mid = r.at(1.995);
        assert!((mid.pose_in_world.x - 0.15).abs() < 1e-9);
        assert!((mid.vel_in_world.x - 45.0).abs() < 1e-6);
    }

    #[test]
    fn recorded_points_are_checked() {
        let bad = |points: Vec<[f64; 4]>| {
            ReferenceSpec::Recorded { points }
                .validate()
                .unwrap_err()
                .to_string()
        };
        assert!(bad(vec![]).contains("reference.points"));
        let e = bad(vec![[0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]);
        assert!(
            e.contains("reference.points[1][0]") && e.contains("later"),
            "{e}"
        );
        let e = bad(vec![[0.0, f64::NAN, 0.0, 0.0]]);
        assert!(e.contains("reference.points[0][1]"), "{e}");
        let e = bad(vec![[-1.0, 0.0, 0.0, 0.0]]);
        assert!(e.contains("reference.points[0][0]"), "{e}");
        // a recording may start later than 0 s, unlike waypoints
        assert!(
            ReferenceSpec::Recorded {
                points: vec![[0.5, 0.0, 0.0, 0.0]]
            }
            .validate()
            .is_ok()
        );
        assert!(
            ReferenceSpec::Waypoints {
                points: vec![[0.5, 0.0, 0.0, 0.0]]
            }
            .validate()
            .is_err()
        );
    }
}
