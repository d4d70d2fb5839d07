//! Force and moment generation (paper section 3.1): the controllers behind one trait.
//!
//! Input: a [`ControlInput`] (errors in the world frame, heading wrapped, and the bounds of
//! Eq. 6 at this tick). Output: a [`ControlOutput`] with the world-frame wrench `tau`;
//! the simulation loop rotates it to the body frame (Eq. 2) for allocation.
//! Controllers never see the plant, the allocator or rapier; the only thing that comes
//! back from downstream is one flag per tick, whether the allocation saturated
//! ([`Controller::allocation_feedback`]), which only the BLF's optional remedy uses.
//!
//! Three laws: the paper's BLF ([`blf`]), the ASMC baseline it compares against
//! ([`asmc`]) and a fixed-gain PD baseline ([`pd`]).

pub mod asmc;
pub mod blf;
pub mod bounds;
pub mod pd;

use crate::msg::{ControlInput, ControlOutput, Measurement, Reference, TrackingError, Vec3};

/// A force-and-moment law: the control stage of the pipeline, pluggable (a user's type
/// implementing this trait runs in the same pipeline, logs and metrics as the three
/// built-in laws; see `slider_sim::sim::Pipeline::with_controller`).
///
/// Called once per control tick, in time order, with a [`ControlInput`]:
///
/// - `t_s` (s since the start of the run) and `dt_s` (the control period, s);
/// - `measurement`: the measured pose `[x m, y m, theta rad]` and velocity
///   `[vx m/s, vy m/s, omega rad/s]` of the body origin, **world frame** (the motion
///   capture's output when the scenario has `[measurement]`, else the true state);
/// - `reference`: the desired pose, velocity and acceleration, world frame;
/// - `error`: `e = q - q_des` `[m, m, rad]` (heading wrapped to (-pi, pi]) and
///   `ed = dq - dq_des` `[m/s, m/s, rad/s]`, world frame;
/// - `bounds`: the prescribed bounds of Eq. (6) now, `b` `[m, m, rad]` on `|e|` and `bd`
///   `[m/s, m/s, rad/s]` on `|ed|`, with their time derivatives.
///
/// It returns a [`crate::msg::ControlOutput`]: `tau_in_world`, the wrench
/// `[f_x N, f_y N, tau_z N m]` in the **world frame** (the loop rotates it into the body
/// frame at the measured heading, Eq. 2, and allocates it to the eight thrusters), the
/// adaptive gains to log (`None` where there are fewer) and which errors were at or beyond
/// their bound (`barrier_clamped`, logged; [`blf::bound_violations`] computes it).
pub trait Controller: Send {
    /// Short name used on the command line and in logs (`blf`, `asmc`, `pd`).
    fn name(&self) -> &'static str;
    /// Back to the initial adaptive gains, as before the first tick.
    fn reset(&mut self);
    /// One control tick: the command for the next control period, and one step of the
    /// adaptive laws.
    fn update(&mut self, input: &ControlInput) -> ControlOutput;
    /// [`Controller::update`] for laws that can fail (one written in another language,
    /// say): an error stops the tick before anything downstream of the controller ran,
    /// so the pipeline can retry the same tick. The built-in laws never fail.
    fn try_update(&mut self, input: &ControlInput) -> Result<ControlOutput, ControllerError> {
        Ok(self.update(input))
    }
    /// After allocation: whether the command of this tick was beyond what the thrusters
    /// can give (the allocator saturated). Controllers that do not use it ignore it; the
    /// BLF's saturation remedy ([`blf::Remedy`]) uses it on the next tick.
    fn allocation_feedback(&mut self, _saturated: bool) {}
    /// Ticks since the last reset whose input was not usable (a bug upstream: non-finite
    /// error, bad bounds or period); each got a zero wrench and left the gains untouched.
    fn invalid_input_count(&self) -> u64;
}

/// A controller that could not give a command for a tick ([`Controller::try_update`]).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("controller `{controller}`: {message}")]
pub struct ControllerError {
    /// [`Controller::name`].
    pub controller: String,
    /// What went wrong, naming the value.
    pub message: String,
}

/// `sat(s, eps)` of the paper's notation: `s/||s||` when `||s|| >= eps`, else `s/eps`.
pub fn sat(s: &Vec3, eps: f64) -> Vec3 {
    let n = s.norm();
    if n >= eps { s / n } else { s / eps }
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::PI;
    let w = a.rem_euclid(2.0 * PI); // [0, 2pi)
    if w > PI { w - 2.0 * PI } else { w }
}

/// `e = q - q_des`, `de = dq - dq_des`, world frame, heading error wrapped to (-pi, pi].
pub fn tracking_error(m: &Measurement, r: &Reference) -> TrackingError {
    let mut e = m.pose_in_world - r.pose_in_world;
    e.z = wrap_angle(e.z);
    TrackingError {
        e,
        ed: m.vel_in_world - r.vel_in_world,
    }
}

/// Eq. (2) inverted: `tau = R(theta) [f_x, f_y, tau_z]_body`, so the body wrench is
/// `R(theta)^T tau`; the torque about Z is the same in both frames.
pub fn wrench_world_to_body(theta_rad: f64, tau_in_world: &Vec3) -> Vec3 {
    let (s, c) = theta_rad.sin_cos();
    let t = tau_in_world;
    Vec3::new(c * t.x + s * t.y, -s * t.x + c * t.y, t.z)
}

/// The controllers a scenario can choose.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ControllerKind {
    /// The paper's barrier Lyapunov function controller ([`blf`]).
    Blf,
    /// The adaptive sliding-mode baseline ([`asmc`]).
    Asmc,
    /// The fixed-gain PD baseline ([`pd`]).
    Pd,
}

impl ControllerKind {
    /// Every controller, in the order reports list them.
    pub const ALL: [ControllerKind; 3] = [
        ControllerKind::Blf,
        ControllerKind::Asmc,
        ControllerKind::Pd,
    ];

    /// The name in scenarios, logs and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            ControllerKind::Blf => "blf",
            ControllerKind::Asmc => "asmc",
            ControllerKind::Pd => "pd",
        }
    }
}

/// A controller name that is not `blf`, `asmc` or `pd`.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown controller `{0}` (expected blf, asmc or pd)")]
pub struct UnknownController(pub String);

impl std::str::FromStr for ControllerKind {
    type Err = UnknownController;
    fn from_str(s: &str) -> Result<Self, UnknownController> {
        match s {
            "blf" => Ok(ControllerKind::Blf),
            "asmc" => Ok(ControllerKind::Asmc),
            "pd" => Ok(ControllerKind::Pd),
            other => Err(UnknownController(other.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_range() {
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
        assert!((wrap_angle(0.1 + 4.0 * PI) - 0.1).abs() < 1e-12);
    }

    #[test]
    fn world_wrench_rotates_into_the_body_frame() {
        // Heading +90 deg: X_B points north. A push east (+X world) is to the right of
        // the Slider, i.e. along -Y_B; a push north is along +X_B.
        let b = wrench_world_to_body(PI / 2.0, &Vec3::new(1.0, 0.0, 0.3));
        assert!((b - Vec3::new(0.0, -1.0, 0.3)).norm() < 1e-15);
        let b = wrench_world_to_body(PI / 2.0, &Vec3::new(0.0, 2.0, 0.0));
        assert!((b - Vec3::new(2.0, 0.0, 0.0)).norm() < 1e-15);
        // Any heading: R(theta) applied back gives the world wrench again (Eq. 2).
        let th: f64 = 0.7;
        let w = Vec3::new(0.4, -0.9, -0.05);
        let b = wrench_world_to_body(th, &w);
        let back = Vec3::new(
            th.cos() * b.x - th.sin() * b.y,
            th.sin() * b.x + th.cos() * b.y,
            b.z,
        );
        assert!((back - w).norm() < 1e-15);
    }

    /// `e = q - q_des` and `de = dq - dq_des` component by component (Eq. 5), the heading
    /// error wrapped.
    #[test]
    fn tracking_error_by_hand() {
        let m = Measurement {
            t_s: 1.0,
            pose_in_world: Vec3::new(1.0, 2.0, 3.0),
            vel_in_world: Vec3::new(0.1, -0.2, 0.3),
        };
        let r = Reference {
            t_s: 1.0,
            pose_in_world: Vec3::new(0.5, 2.5, -3.0),
            vel_in_world: Vec3::new(0.4, 0.1, -0.1),
            acc_in_world: Vec3::new(9.0, 9.0, 9.0),
        };
        let e = tracking_error(&m, &r);
        // heading: 3 - (-3) = 6 rad, wrapped: 6 - 2 pi = -0.2832
        assert!(
            (e.e - Vec3::new(0.5, -0.5, 6.0 - 2.0 * PI)).norm() < 1e-12,
            "{:?}",
            e.e
        );
        assert!(
            (e.ed - Vec3::new(-0.3, -0.3, 0.4)).norm() < 1e-12,
            "{:?}",
            e.ed
        );
    }

    /// The names scenarios, logs and reports use (the scenario format in the README).
    #[test]
    fn controller_names_are_the_scenario_format_s() {
        let names: Vec<&str> = ControllerKind::ALL.iter().map(|k| k.as_str()).collect();
        assert_eq!(names, ["blf", "asmc", "pd"]);
        for k in ControllerKind::ALL {
            assert_eq!(k.as_str().parse::<ControllerKind>(), Ok(k));
        }
        assert_eq!(
            "BLF".parse::<ControllerKind>(),
            Err(UnknownController("BLF".into()))
        );
    }

    #[test]
    fn sat_inside_and_outside_eps() {
        let s = Vec3::new(0.03, 0.04, 0.0); // norm 0.05
        assert!((sat(&s, 0.1) - Vec3::new(0.3, 0.4, 0.0)).norm() < 1e-15);
        let u = sat(&s, 0.01);
        assert!((u - Vec3::new(0.6, 0.8, 0.0)).norm() < 1e-15);
    }
}
