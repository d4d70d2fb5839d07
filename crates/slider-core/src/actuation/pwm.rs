//! PWM on/off modulation with a minimum on-time (paper section 3.2, the relay rule after
//! Eq. 20).
//!
//! # What it does
//!
//! Input, once per physics step: the latest [`ThrustCmd`] of the allocator (continuous
//! thrusts `0 <= T_l <= T_max`). Output, once per physics step: a [`ValveState`], eight
//! open/closed valves (an open valve thrusts `T_max`).
//!
//! At the first physics step of each PWM period the stage latches the latest command (a
//! command that arrives mid-period waits for the next period) and computes each
//! thruster's on-time
//!
//! `t_on = clamp(T_l / T_max, 0, 1) * period` (a non-finite thrust counts as 0),
//!
//! then applies the minimum on-time `Delta t_c` of the relays
//! (paper: `T_l = 1 if 0 <= t <= t_on and t_on >= Delta t_c, else 0`), per
//! [`MinOnPolicy`]: `Drop` removes pulses shorter than `Delta t_c` (the paper's rule),
//! `Stretch` lengthens any nonzero pulse shorter than `Delta t_c` to `Delta t_c`, `Nearest`
//! stretches it when it is at least `Delta t_c / 2` and drops it otherwise. These comparisons
//! allow `1e-12` of the period for rounding, so a pulse equal to `Delta t_c` is kept as is.
//!
//! The on-time is then sampled at the physics step `dt`:
//! `n_on = round(t_on / dt)` steps (half away from zero), but, for a nonzero pulse, never
//! fewer than `ceil(Delta t_c / dt - 1e-9)` steps (so the relay rule survives sampling)
//! and never more than the period's `period / dt` steps. The valves are open from the
//! start of the period for `n_on` steps, then closed for the rest of it.
//!
//! # Assumptions and limits
//!
//! * The period is an integer multiple of `dt` (to `1e-9` relative); all timing is integer
//!   step counting, so there is no accumulated floating-point time and runs are
//!   deterministic.
//! * Sampling moves the delivered impulse of a pulse of at least `Delta t_c` by at most half
//!   a physics step (`dt T_max / 2`); pulses below `Delta t_c` are dropped or stretched
//!   by design, so their impulse error can reach `Delta t_c T_max`.
//! * All valves open at the start of the period (left-aligned pulses), so the thrusters'
//!   common on-window carries the wrench the allocator chose only on average over the
//!   period.

use serde::Deserialize;

use crate::config::{ConfigError, check};
use crate::limits::MAX_CONTROL_PERIOD_S;
use crate::msg::{N_THRUSTERS, ThrustCmd, ValveState};

/// What happens to a pulse shorter than the minimum on-time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MinOnPolicy {
    /// The pulse is dropped (thruster stays closed this period).
    Drop,
    /// The pulse is stretched to the minimum on-time.
    Stretch,
    /// Stretched when at least half the minimum on-time, dropped otherwise.
    Nearest,
}

/// PWM settings.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PwmConfig {
    /// PWM period (s), an integer multiple of the physics step.
    pub period_s: f64,
    /// Minimum on-time `Delta t_c` of the relays (s), `0 <= min_on_time_s <= period_s`.
    pub min_on_time_s: f64,
    /// What happens to a pulse shorter than `min_on_time_s` (`drop`, `stretch`, `nearest`).
    pub min_on_policy: MinOnPolicy,
}

/// Relative tolerance of "the period is an integer multiple of the physics step".
pub const PERIOD_MULTIPLE_TOL_REL: f64 = 1e-9;

/// The PWM stage: configuration, the step counter within the period and the latched
/// on-times.
#[derive(Debug, Clone)]
pub struct Pwm {
    cfg: PwmConfig,
    dt_s: f64,
    thrust_max_n: f64,
    period_steps: u32,
    min_on_steps: u32,
    /// Index of the next physics step within the period (0: latch on the next `step`).
    step_in_period: u32,
    /// On-steps latched for the current period.
    on_steps: [u32; N_THRUSTERS],
}

impl Pwm {
    /// Validates the configuration (errors name the key and the value): every number
    /// finite, `0 < period_s <= 1 s` ([`MAX_CONTROL_PERIOD_S`]), `physics_dt_s > 0`,
    /// `0 <= min_on_time_s <= period_s`, `period_s` an integer multiple of `physics_dt_s`
    /// (to `1e-9` relative), `thrust_max_n > 0`.
    pub fn new(cfg: &PwmConfig, physics_dt_s: f64, thrust_max_n: f64) -> Result<Self, ConfigError> {
        check::positive_at_most("pwm.period_s", cfg.period_s, MAX_CONTROL_PERIOD_S, "s")?;
        check::positive("timing.physics_dt_s", physics_dt_s)?;
        check::positive("platform.thrust_max_n", thrust_max_n)?;
        let m = cfg.min_on_time_s;
        if !(m.is_finite() && m >= 0.0 && m <= cfg.period_s) {
            return Err(ConfigError::number(
                "pwm.min_on_time_s",
                m,
                format!(
                    "finite, at least 0 and no longer than the PWM period pwm.period_s = {}",
                    cfg.period_s
                ),
            ));
        }
        let k = (cfg.period_s / physics_dt_s).round();
        if !(k >= 1.0 && k <= u32::MAX as f64)
            || (cfg.period_s - k * physics_dt_s).abs() > PERIOD_MULTIPLE_TOL_REL * cfg.period_s
        {
            return Err(ConfigError::number(
                "pwm.period_s",
                cfg.period_s,
                format!("an integer multiple of timing.physics_dt_s = {physics_dt_s} s"),
            ));
        }
        let period_steps = k as u32;
        let min_on_steps = ((m / physics_dt_s - 1e-9).ceil().max(0.0) as u32).min(period_steps);
        Ok(Self {
            cfg: cfg.clone(),
            dt_s: physics_dt_s,
            thrust_max_n,
            period_steps,
            min_on_steps,
            step_in_period: 0,
            on_steps: [0; N_THRUSTERS],
        })
    }

    /// Back to before the first step: the next `step` latches a new command.
    pub fn reset(&mut self) {
        self.step_in_period = 0;
        self.on_steps = [0; N_THRUSTERS];
    }

    /// Called once per physics step with the latest thrust command; latches it at the start
    /// of each PWM period and returns the valve states for this step.
    pub fn step(&mut self, latest: &ThrustCmd) -> ValveState {
        if self.step_in_period == 0 {
            self.on_steps = latest.thrust_n.map(|t| self.on_steps_for(t));
        }
        let k = self.step_in_period;
        self.step_in_period = (k + 1) % self.period_steps;
        self.on_steps.map(|n| k < n)
    }

    /// On-time (s) of a thrust (N) after the minimum on-time rule, before sampling.
    pub fn on_time_s(&self, thrust_n: f64) -> f64 {
        let duty = if thrust_n.is_finite() {
            (thrust_n / self.thrust_max_n).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let t_on = duty * self.cfg.period_s;
        let min_on = self.cfg.min_on_time_s;
        // Comparisons allow 1e-12 of the period for the rounding of `duty * period`.
        let slack = 1e-12 * self.cfg.period_s;
        if t_on <= 0.0 || t_on >= min_on - slack {
            return t_on;
        }
        match self.cfg.min_on_policy {
            MinOnPolicy::Drop => 0.0,
            MinOnPolicy::Stretch => min_on,
            MinOnPolicy::Nearest => {
                if t_on >= 0.5 * min_on - slack {
                    min_on
                } else {
                    0.0
                }
            }
        }
    }

    /// Number of physics steps a thrust (N) keeps its valve open in one period (the
    /// minimum on-time rule, then sampling; see the module doc).
    pub fn on_steps_for(&self, thrust_n: f64) -> u32 {
        let t_on = self.on_time_s(thrust_n);
        if t_on <= 0.0 {
            return 0;
        }
        // t_on / dt through the exact integer step count of the period.
        let n = (t_on / self.cfg.period_s * f64::from(self.period_steps)).round() as u32;
        n.max(self.min_on_steps).min(self.period_steps)
    }

    /// Physics steps per PWM period.
    pub fn period_steps(&self) -> u32 {
        self.period_steps
    }

    /// `ceil(min_on_time_s / dt - 1e-9)`: fewest steps of a nonzero pulse.
    pub fn min_on_steps(&self) -> u32 {
        self.min_on_steps
    }

    /// Index of the next physics step within the current period (0: the next `step`
    /// latches a new command).
    pub fn step_in_period(&self) -> u32 {
        self.step_in_period
    }

    /// On-steps latched for the current period, per thruster.
    pub fn latched_on_steps(&self) -> [u32; N_THRUSTERS] {
        self.on_steps
    }

    /// The physics step (s) this modulator counts in.
    pub fn physics_dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &PwmConfig {
        &self.cfg
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{AllocPath, Vec3};

    fn cmd(t: [f64; N_THRUSTERS]) -> ThrustCmd {
        ThrustCmd {
            thrust_n: t,
            wrench_achieved_in_body: Vec3::zeros(),
            saturated: false,
            path: AllocPath::ActiveSet,
            solver_failures: 0,
        }
    }

    #[test]
    fn half_thrust_is_half_the_period() {
        let cfg = PwmConfig {
            period_s: 0.1,
            min_on_time_s: 0.01,
            min_on_policy: MinOnPolicy::Drop,
        };
        let mut p = Pwm::new(&cfg, 0.002, 0.7).unwrap();
        assert_eq!(p.period_steps(), 50);
        let c = cmd([0.35, 0.0, 0.7, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let open: Vec<ValveState> = (0..50).map(|_| p.step(&c)).collect();
        assert_eq!(open.iter().filter(|v| v[0]).count(), 25);
        assert!(open[24][0] && !open[25][0]);
        assert!(open.iter().all(|v| v[2]));
        assert_eq!(p.step_in_period(), 0);
    }

    #[test]
    fn min_on_steps_rounds_up_only_past_roundoff() {
        // 0.01 / 0.002 is 5.000000000000001 in floating point: 5 steps, not 6.
        let cfg = PwmConfig {
            period_s: 0.1,
            min_on_time_s: 0.01,
            min_on_policy: MinOnPolicy::Stretch,
        };
        assert_eq!(Pwm::new(&cfg, 0.002, 0.7).unwrap().min_on_steps(), 5);
        let cfg = PwmConfig {
            min_on_time_s: 0.011,
            ..cfg
        };
        assert_eq!(Pwm::new(&cfg, 0.002, 0.7).unwrap().min_on_steps(), 6);
    }
}
