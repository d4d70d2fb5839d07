//! A fixed-gain PD baseline: what the Slider does without adaptation, on the same
//! allocation, PWM and thrusters as the paper's two controllers.
//!
//! `tau = -Kp e - Kd ed` per world axis (x, y, theta), no adaptation, no knowledge of the
//! payloads. The gains are not written as numbers but as a second-order design for the
//! **unloaded** Slider (the nominal mass `m` and inertia `Izz` of the platform file):
//! `Kp = M omega_n^2`, `Kd = 2 zeta omega_n M` with `M = [m, m, Izz]`, so that with no
//! payload each axis behaves (while the thrusters are not saturated) like a mass-spring-damper
//! of natural frequency `omega_n` and damping ratio `zeta`. With a payload on, the same
//! gains act on a heavier body: the loop slows down by `sqrt(M / M_loaded)` and its damping
//! ratio drops likewise, which is what adaptation is meant to fix.
//!
//! The bounds are only reported (`barrier_clamped`), never used, as for the ASMC.

use serde::Deserialize;

use super::Controller;
use super::blf::bound_violations;
use crate::config::{ConfigError, check};
use crate::limits::{MAX_DAMPING_RATIO, MAX_NATURAL_FREQUENCY_RADPS};
use crate::msg::{ControlInput, ControlOutput, Vec3};
use crate::platform::Platform;

/// `[pd]` of a scenario: the design of the PD baseline for the unloaded Slider.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PdConfig {
    /// `omega_n` per axis (x, y, theta), rad/s, > 0.
    pub natural_frequency_radps: [f64; 3],
    /// `zeta` per axis, > 0 (1: critically damped).
    pub damping_ratio: [f64; 3],
}

impl Default for PdConfig {
    /// The shipped tuning: critically damped, `omega_n = 1.5` rad/s on x and y and `2.0`
    /// rad/s on theta, so that for the unloaded Slider an error at the steady-state bound
    /// (0.07 m, 0.4 rad) asks for about half of what the thrusters give on that axis:
    /// `Kp = 4.528 x 1.5^2 = 10.2` N/m, 0.71 N of 1.4 N; `Kp = 0.1092 x 2^2 = 0.437` N m/rad,
    /// 0.175 N m of 0.392 N m. The other half is left for the payloads and the reference.
    fn default() -> Self {
        PdConfig {
            natural_frequency_radps: [1.5, 1.5, 2.0],
            damping_ratio: [1.0, 1.0, 1.0],
        }
    }
}

impl PdConfig {
    /// `natural_frequency_radps` in (0, 100] rad/s, `damping_ratio` in (0, 100]
    /// ([`MAX_NATURAL_FREQUENCY_RADPS`], [`MAX_DAMPING_RATIO`]); errors name
    /// `pd.<key>[i]` and the value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, values, max, unit) in [
            (
                "natural_frequency_radps",
                &self.natural_frequency_radps,
                MAX_NATURAL_FREQUENCY_RADPS,
                "rad/s",
            ),
            ("damping_ratio", &self.damping_ratio, MAX_DAMPING_RATIO, ""),
        ] {
            for (i, &v) in values.iter().enumerate() {
                check::positive_at_most(&format!("pd.{name}[{i}]"), v, max, unit)?;
            }
        }
        Ok(())
    }

    /// `(Kp, Kd)` for a body of nominal mass `mass_kg` and inertia `izz_kgm2`:
    /// `Kp` in N/m, N/m, N m/rad; `Kd` in N s/m, N s/m, N m s/rad.
    pub fn gains(&self, mass_kg: f64, izz_kgm2: f64) -> (Vec3, Vec3) {
        let inertia = [mass_kg, mass_kg, izz_kgm2];
        let kp = Vec3::from_fn(|i, _| inertia[i] * self.natural_frequency_radps[i].powi(2));
        let kd = Vec3::from_fn(|i, _| {
            2.0 * self.damping_ratio[i] * self.natural_frequency_radps[i] * inertia[i]
        });
        (kp, kd)
    }
}

/// The PD baseline with its gains fixed at construction.
pub struct Pd {
    kp: Vec3,
    kd: Vec3,
    invalid_inputs: u64,
}

impl Pd {
    /// Gains designed from `cfg` for the unloaded `platform`.
    pub fn new(cfg: &PdConfig, platform: &Platform) -> Self {
        let (kp, kd) = cfg.gains(platform.mass_kg, platform.izz_kgm2);
        Pd {
            kp,
            kd,
            invalid_inputs: 0,
        }
    }
    /// [`Pd::new`] after [`PdConfig::validate`].
    pub fn try_new(cfg: &PdConfig, platform: &Platform) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Pd::new(cfg, platform))
    }
    /// `(Kp, Kd)` as used.
    pub fn gains(&self) -> (Vec3, Vec3) {
        (self.kp, self.kd)
    }
}

impl Controller for Pd {
    fn name(&self) -> &'static str {
        "pd"
    }
    /// Ticks whose error was not finite (each got a zero wrench).
    fn invalid_input_count(&self) -> u64 {
        self.invalid_inputs
    }
    fn reset(&mut self) {
        self.invalid_inputs = 0;
    }
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let e = &input.error;
        let barrier_clamped = bound_violations(e, &input.bounds);
        let finite = e.e.iter().chain(e.ed.iter()).all(|v| v.is_finite());
        let tau_in_world = if finite {
            // |e| of a physical run is metres: no product here can overflow.
            -self.kp.component_mul(&e.e) - self.kd.component_mul(&e.ed)
        } else {
            self.invalid_inputs += 1;
            Vec3::zeros()
        };
        ControlOutput {
            tau_in_world,
            gains: [None; crate::msg::N_GAINS],
            barrier_clamped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{BoundsNow, Measurement, Reference, TrackingError};

    fn input(e: Vec3, ed: Vec3) -> ControlInput {
        ControlInput {
            t_s: 0.0,
            dt_s: 0.1,
            measurement: Measurement {
                t_s: 0.0,
                pose_in_world: e,
                vel_in_world: ed,
            },
            reference: Reference {
                t_s: 0.0,
                pose_in_world: Vec3::zeros(),
                vel_in_world: Vec3::zeros(),
                acc_in_world: Vec3::zeros(),
            },
            error: TrackingError { e, ed },
            bounds: BoundsNow {
                b: Vec3::new(0.07, 0.07, 0.4),
                b_dot: Vec3::zeros(),
                bd: Vec3::new(0.15, 0.15, 0.25),
                bd_dot: Vec3::zeros(),
            },
        }
    }

    #[test]
    fn gains_are_the_second_order_design_of_the_unloaded_slider() {
        // m = 4.528 kg, wn = 1.5: Kp = 4.528 * 2.25 = 10.188, Kd = 2 * 1.5 * 4.528 = 13.584.
        let cfg = PdConfig::default();
        let (kp, kd) = cfg.gains(4.528, 0.1092);
        assert!((kp.x - 10.188).abs() < 1e-12 && (kp.y - 10.188).abs() < 1e-12);
        assert!((kd.x - 13.584).abs() < 1e-12);
        // Izz = 0.1092, wn = 2: Kp = 0.4368, Kd = 2 * 2 * 0.1092 = 0.4368.
        assert!((kp.z - 0.4368).abs() < 1e-12 && (kd.z - 0.4368).abs() < 1e-12);
        // At the steady-state bound: about half of the 1.4 N / 0.392 N m of one axis.
        assert!((kp.x * 0.07 / 1.4 - 0.5094).abs() < 1e-4);
        assert!((kp.z * 0.4 / 0.392 - 0.4457).abs() < 1e-4);
        // Under- and over-damped: Kd = 2 zeta wn m = 2 x 0.5 x 1.5 x 4.528 = 6.792 N s/m,
        // 2 x 2 x 1.5 x 4.528 = 27.168 N s/m, 2 x 0.7 x 2 x 0.1092 = 0.30576 N m s/rad;
        // Kp does not depend on zeta.
        let cfg = PdConfig {
            damping_ratio: [0.5, 2.0, 0.7],
            ..PdConfig::default()
        };
        let (kp2, kd) = cfg.gains(4.528, 0.1092);
        assert_eq!(kp2, kp);
        assert!((kd.x - 6.792).abs() < 1e-12, "{}", kd.x);
        assert!((kd.y - 27.168).abs() < 1e-12, "{}", kd.y);
        assert!((kd.z - 0.30576).abs() < 1e-12, "{}", kd.z);
    }

    #[test]
    fn command_is_minus_kp_e_minus_kd_ed() {
        let mut pd = Pd::new(&PdConfig::default(), &Platform::ltu_slider());
        let (kp, kd) = pd.gains();
        let out = pd.update(&input(
            Vec3::new(0.1, -0.2, 0.3),
            Vec3::new(0.01, 0.0, -0.1),
        ));
        let want = Vec3::new(
            -kp.x * 0.1 - kd.x * 0.01,
            kp.y * 0.2,
            -kp.z * 0.3 + kd.z * 0.1,
        );
        assert!((out.tau_in_world - want).norm() < 1e-12);
        assert_eq!(out.gains, [None; 6]);
        assert_eq!(
            out.barrier_clamped,
            [true, true, false, false, false, false]
        );
    }

    #[test]
    fn non_finite_error_gives_zero_and_is_counted() {
        let mut pd = Pd::new(&PdConfig::default(), &Platform::ltu_slider());
        let out = pd.update(&input(Vec3::new(f64::NAN, 0.0, 0.0), Vec3::zeros()));
        assert_eq!(out.tau_in_world, Vec3::zeros());
        assert_eq!(pd.invalid_input_count(), 1);
    }

    #[test]
    fn bad_config_names_the_key() {
        let mut cfg = PdConfig::default();
        cfg.damping_ratio[2] = -1.0;
        let e = cfg.validate().unwrap_err();
        assert_eq!(e.key, "pd.damping_ratio[2]");
        assert!(e.to_string().contains("-1"));
    }
}
