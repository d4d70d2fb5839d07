//! Thruster selection logic (paper section 3.2): allocation of a body wrench to eight
//! continuous thrusts (Eqs. 17-19), then PWM on/off modulation with a minimum on-time.

pub mod allocation;
pub mod pwm;
pub mod thrusters;
