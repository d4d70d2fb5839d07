//! Disturbances: what the world does to the Slider besides its thrusters (the `d` of
//! Eq. 1): a table that is not quite level, drag of the air bearings, and pushes.
//!
//! # Inputs and outputs
//! [`Disturbances::update`] is called once per physics step, at its start, with the true
//! [`PlantState`] (pose and velocity of the body origin, mass, `Izz` about the centre of
//! mass, centre of mass in the body frame). It returns a [`DisturbanceWrench`]: the total
//! disturbance reduced to the current centre of mass, a world-frame force (N) and a torque
//! about the centre of mass (N m), each the average over the step. The plant applies it
//! as the impulse `wrench * dt` before the step, like the thruster impulses
//! ([`crate::plant::Plant::apply_wrench_for_step`]). The stage never sees rapier.
//!
//! # The model
//! - **Tilt** (`tilt_rad = [alpha_x, alpha_y]`): gravity's in-plane component on a
//!   tilted table, `m g (sin alpha_x, sin alpha_y)` in the world frame with the current
//!   total mass `m` (payloads included) and `g` = [`STANDARD_GRAVITY_MPS2`], at the centre
//!   of mass (so it has no torque about it). Positive `alpha_x` means the table descends
//!   towards world +X. For a tilt about one axis `alpha` is the table's slope angle; with
//!   both nonzero the two components are as given (exact to first order in the angles).
//!   Angles rather than a force, because the force on a tilted table scales with the mass
//!   the Slider carries.
//! - **Drag** (`linear_drag_n_s_per_m = c`, `angular_drag_n_m_s_per_rad = c_w`): viscous
//!   drag of the air film, `-c v_c` at the centre of mass (`v_c` its velocity) and a torque
//!   `-c_w omega`. Each is applied as the exact impulse of that drag alone over the step,
//!   `J = m v_c (exp(-c dt / m) - 1)` and `L = I_c omega (exp(-c_w dt / I_c) - 1)`, so a
//!   free body's speed decays exactly as `exp(-t c / m)` (time constant `m / c`) and its
//!   rate as `exp(-t c_w / I_c)`, for any step (no overshoot, no sign flip).
//! - **Pushes** (`[[disturbances.pushes]]`): a constant world-frame force `force_n` from
//!   `at_s` for `duration_s`, applied at the body point `point_in_body_m` (body frame,
//!   from the body origin; rotated with the body at each step). Each physics step gets
//!   the force times the fraction of the step that overlaps the pulse (overlaps below
//!   `1e-9` of a step count as none), so the total impulse is `F duration_s` whatever the
//!   alignment and a free body's velocity changes by exactly `F duration_s / m`. The force
//!   is reduced to the centre of mass with its moment `(p - c) x F`. Overlapping pushes
//!   add.
//!
//! # Assumptions and limits
//! - Each part uses the state at the start of the step (operator splitting with the
//!   thrusters and with each other); rapier then integrates the step.
//! - Validation: `|alpha| <= 0.1 rad` (a "small tilt": 0.1 rad already accelerates at
//!   0.98 m/s^2, three times what the thrusters can give the unloaded Slider), drag
//!   coefficients in [0, 1000], pushes with `|F| <= 100 N`, the point within 10 m of the
//!   body origin, `duration_s > 0`, inside the run (checked by the scenario).

use serde::Deserialize;

use crate::msg::{DisturbanceWrench, PlantState};

/// Standard gravity (m/s^2) used for the table tilt.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;
/// Largest tilt angle (rad) accepted.
pub const MAX_TILT_RAD: f64 = 0.1;
/// Largest drag coefficient accepted (N s/m or N m s/rad).
pub const MAX_DRAG: f64 = 1000.0;
/// Largest push force component accepted (N).
pub const MAX_PUSH_N: f64 = 100.0;
/// Largest distance of a push point from the body origin per axis (m).
pub const MAX_PUSH_POINT_M: f64 = 10.0;

/// A force pulse.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushSpec {
    /// Start (s).
    pub at_s: f64,
    /// Length (s), > 0.
    pub duration_s: f64,
    /// Force `[fx N, fy N]`, world frame.
    pub force_n: [f64; 2],
    /// Point of application `[x m, y m]`, body frame, from the body origin.
    #[serde(default)]
    pub point_in_body_m: [f64; 2],
}

/// `[disturbances]`. Every key is optional; the defaults are no disturbance.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceConfig {
    /// Table tilt `[alpha_x rad, alpha_y rad]`: the in-plane gravity is
    /// `m g (sin alpha_x, sin alpha_y)`, world frame.
    #[serde(default)]
    pub tilt_rad: [f64; 2],
    /// Linear drag coefficient `c` (N s/m) against the centre of mass's velocity.
    #[serde(default)]
    pub linear_drag_n_s_per_m: f64,
    /// Angular drag coefficient `c_w` (N m s/rad) against the rotation rate.
    #[serde(default)]
    pub angular_drag_n_m_s_per_rad: f64,
    /// Force pulses.
    #[serde(default)]
    pub pushes: Vec<PushSpec>,
}

/// A bad `[disturbances]` value.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DisturbanceError {
    #[error("disturbances: `{key}` = {value} must be {what}")]
    Invalid {
        key: String,
        value: String,
        what: String,
    },
}

impl DisturbanceConfig {
    /// Checks every key (errors name `disturbances.<key>` and the value). The run-relative
    /// check (a push starts inside the run) is the scenario's.
    pub fn validate(&self) -> Result<(), DisturbanceError> {
        let bad = |key: String, v: f64, what: String| {
            Err(DisturbanceError::Invalid {
                key,
                value: v.to_string(),
                what,
            })
        };
        for (i, &a) in self.tilt_rad.iter().enumerate() {
            if !(a.is_finite() && a.abs() <= MAX_TILT_RAD) {
                return bad(
                    format!("disturbances.tilt_rad[{i}]"),
                    a,
                    format!("a small angle, |angle| <= {MAX_TILT_RAD} rad"),
                );
            }
        }
        for (key, c) in [
            ("linear_drag_n_s_per_m", self.linear_drag_n_s_per_m),
            (
                "angular_drag_n_m_s_per_rad",
                self.angular_drag_n_m_s_per_rad,
            ),
        ] {
            if !(c.is_finite() && (0.0..=MAX_DRAG).contains(&c)) {
                return bad(
                    format!("disturbances.{key}"),
                    c,
                    format!("in [0, {MAX_DRAG}]"),
                );
            }
        }
        for (k, p) in self.pushes.iter().enumerate() {
            let key = |f: &str| format!("disturbances.pushes[{k}].{f}");
            if !(p.at_s.is_finite() && p.at_s >= 0.0) {
                return bad(key("at_s"), p.at_s, "zero or more".into());
            }
            if !(p.duration_s.is_finite() && p.duration_s > 0.0) {
                return bad(key("duration_s"), p.duration_s, "greater than zero".into());
            }
            for (i, &f) in p.force_n.iter().enumerate() {
                if !(f.is_finite() && f.abs() <= MAX_PUSH_N) {
                    return bad(
                        key(&format!("force_n[{i}]")),
                        f,
                        format!("at most {MAX_PUSH_N} N in magnitude"),
                    );
                }
            }
            for (i, &x) in p.point_in_body_m.iter().enumerate() {
                if !(x.is_finite() && x.abs() <= MAX_PUSH_POINT_M) {
                    return bad(
                        key(&format!("point_in_body_m[{i}]")),
                        x,
                        format!("at most {MAX_PUSH_POINT_M} m in magnitude"),
                    );
                }
            }
        }
        Ok(())
    }
}

/// The disturbance stage. Build with [`Disturbances::new`].
#[derive(Debug, Clone)]
pub struct Disturbances {
    cfg: DisturbanceConfig,
    dt_s: f64,
    /// `g (sin alpha_x, sin alpha_y)` (m/s^2).
    tilt_accel_mps2: [f64; 2],
    /// Index of the next physics step.
    step: u64,
}

impl Disturbances {
    /// Validates `cfg` for this physics step.
    pub fn new(cfg: &DisturbanceConfig, physics_dt_s: f64) -> Result<Self, DisturbanceError> {
        if !(physics_dt_s.is_finite() && physics_dt_s > 0.0) {
            return Err(DisturbanceError::Invalid {
                key: "timing.physics_dt_s".into(),
                value: physics_dt_s.to_string(),
                what: "a finite number greater than zero".into(),
            });
        }
        cfg.validate()?;
        Ok(Self {
            cfg: cfg.clone(),
            dt_s: physics_dt_s,
            tilt_accel_mps2: cfg.tilt_rad.map(|a| STANDARD_GRAVITY_MPS2 * a.sin()),
            step: 0,
        })
    }

    /// Back to before the first step.
    pub fn reset(&mut self) {
        self.step = 0;
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &DisturbanceConfig {
        &self.cfg
    }

    /// One physics step: the average disturbance over it, given the true state at its
    /// start (see the module doc).
    pub fn update(&mut self, s: &PlantState) -> DisturbanceWrench {
        let dt = self.dt_s;
        let t0 = self.step as f64 * dt;
        self.step += 1;
        let m = s.mass_kg;
        let (sin_t, cos_t) = s.pose_in_world.z.sin_cos();
        let rot = |p: [f64; 2]| [cos_t * p[0] - sin_t * p[1], sin_t * p[0] + cos_t * p[1]];
        let c_rel = rot(s.com_in_body_m); // origin -> centre of mass, world frame
        let omega = s.vel_in_world.z;
        let mut f = [0.0f64; 2];
        let mut torque = 0.0f64;

        // Tilt: at the centre of mass.
        for i in 0..2 {
            f[i] += m * self.tilt_accel_mps2[i];
        }
        // Linear drag: exact impulse of -c v_c over the step, at the centre of mass.
        let c = self.cfg.linear_drag_n_s_per_m;
        if c > 0.0 && m > 0.0 {
            // v_c = v_origin + omega x (c - origin)
            let v_c = [
                s.vel_in_world.x - omega * c_rel[1],
                s.vel_in_world.y + omega * c_rel[0],
            ];
            let factor = (-c * dt / m).exp_m1(); // exp(-c dt / m) - 1, in (-1, 0]
            for i in 0..2 {
                f[i] += m * v_c[i] * factor / dt;
            }
        }
        // Angular drag: exact angular impulse of -c_w omega over the step.
        let cw = self.cfg.angular_drag_n_m_s_per_rad;
        let izz = s.izz_com_kgm2;
        if cw > 0.0 && izz > 0.0 {
            torque += izz * omega * (-cw * dt / izz).exp_m1() / dt;
        }
        // Pushes: the overlapping fraction of this step, reduced to the centre of mass.
        let t1 = t0 + dt;
        for p in &self.cfg.pushes {
            let overlap = (t1.min(p.at_s + p.duration_s) - t0.max(p.at_s)).max(0.0);
            if overlap <= 1e-9 * dt {
                continue;
            }
            let share = overlap / dt;
            let fp = [p.force_n[0] * share, p.force_n[1] * share];
            let r_rel = rot(p.point_in_body_m);
            // r = point - centre of mass (world frame)
            let r = [r_rel[0] - c_rel[0], r_rel[1] - c_rel[1]];
            f[0] += fp[0];
            f[1] += fp[1];
            torque += r[0] * fp[1] - r[1] * fp[0];
        }
        DisturbanceWrench {
            force_in_world_n: [f[0], f[1]],
            torque_about_com_nm: torque,
        }
    }
}
