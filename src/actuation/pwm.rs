//! PWM on/off modulation with minimum on-time. TO BE IMPLEMENTED (helper).

use serde::Deserialize;

use crate::msg::{ThrustCmd, ValveState};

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
    pub min_on_policy: MinOnPolicy,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PwmError {
    #[error("pwm: `{key}` = {value} must be {what}")]
    Invalid { key: String, value: String, what: String },
}

pub struct Pwm {}

impl Pwm {
    pub fn new(_cfg: &PwmConfig, _physics_dt_s: f64, _thrust_max_n: f64) -> Result<Self, PwmError> {
        todo!()
    }
    pub fn reset(&mut self) {
        todo!()
    }
    /// Called once per physics step with the latest thrust command; latches it at the start
    /// of each PWM period and returns the valve states for this step.
    pub fn step(&mut self, _latest: &ThrustCmd) -> ValveState {
        todo!()
    }
}
