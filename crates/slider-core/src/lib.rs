//! The Slider twin's core: everything one control period needs except the physics
//! engine and the GPU.
//!
//! One control period is the pipeline
//! `measure -> reference -> bounds -> control -> allocate -> modulate (PWM) -> actuate -> step -> log`;
//! the structs that flow along it are in [`msg`]. This crate holds every stage but the
//! step (the `slider-plant` crate, the only one that depends on rapier) and the loop
//! (`slider-sim`); it also reads scenario files ([`scenario`]), writes and reads logs
//! ([`log`]) and computes the paper's metrics ([`metrics`]). Every stage's constructor
//! refuses a bad value with one error type, [`config::ConfigError`].

#![warn(missing_docs)]
// Numeric code indexes parallel fixed-size arrays (x, y, theta; eight thrusters); index
// loops say that more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod actuation;
pub mod config;
pub mod contact;
pub mod control;
pub mod disturbance;
pub mod limits;
pub mod log;
pub mod metrics;
pub mod mocap;
pub mod msg;
pub mod paper;
pub mod payload;
pub mod platform;
pub mod random;
pub mod rundir;
pub mod scenario;
