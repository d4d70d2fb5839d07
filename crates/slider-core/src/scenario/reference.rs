//! Desired trajectories (Assumption 2: smooth and bounded): hold a pose, follow a circle,
//! or pass through timed waypoints with quintic (minimum-jerk) segments that start and end
//! at rest, so position, velocity and acceleration are continuous everywhere.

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
    Constant { theta_rad: f64 },
    /// Face along the direction of travel, plus an offset (rad).
    Tangent { offset_rad: f64 },
}

/// Sense of travel on a circle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Direction {
    Ccw,
    Cw,
}

/// A desired trajectory, as written in a scenario's `[reference]` table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum ReferenceSpec {
    /// Position holding: a constant pose `[x m, y m, theta rad]`.
    Hold { pose: [f64; 3] },
    /// A circle: centre (m), radius (m), period of one lap (s), angle on the circle at
    /// t = 0 (rad, from +X), sense of travel, heading law.
    Circle {
        center_m: [f64; 2],
        radius_m: f64,
        period_s: f64,
        phase_rad: f64,
        direction: Direction,
        heading: HeadingSpec,
    },
    /// Timed waypoints `[t s, x m, y m, theta rad]`, strictly increasing in time, the first
    /// at t = 0; the pose is held after the last one.
    Waypoints { points: Vec<[f64; 4]> },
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
                if points.is_empty() {
                    return Err(ConfigError::new(
                        "reference.points",
                        "[]",
                        "at least one waypoint",
                    ));
                }
                if points[0][0] != 0.0 {
                    return Err(ConfigError::number(
                        "reference.points[0][0]",
                        points[0][0],
                        "0 (the first waypoint is at t = 0)",
                    ));
                }
                for (k, p) in points.iter().enumerate() {
                    let key = |i: usize| format!("reference.points[{k}][{i}]");
                    check::within(&key(0), p[0], 0.0, MAX_DURATION_S, "s")?;
                    pos(&key(1), p[1])?;
                    pos(&key(2), p[2])?;
                    ang(&key(3), p[3])?;
                    if k > 0 && p[0] <= points[k - 1][0] {
                        return Err(ConfigError::number(
                            key(0),
                            p[0],
                            "later than the waypoint before it",
                        ));
                    }
                }
                Ok(())
            }
        }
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
        };
        Reference {
            t_s,
            pose_in_world: p,
            vel_in_world: v,
            acc_in_world: a,
        }
    }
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
}
