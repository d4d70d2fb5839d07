//! slider-twin: a digital twin of the LTU Slider air-bearing testbed.
//!
//! One control period is the pipeline
//! `measure -> reference -> bounds -> control -> allocate -> modulate (PWM) -> actuate -> step -> log`;
//! the structs that flow along it are in [`msg`], the loop is [`sim`]. Only [`plant`]
//! touches rapier.

// Numeric code indexes parallel fixed-size arrays (x, y, theta; eight thrusters); index
// loops say that more plainly than zipped iterators.
#![allow(clippy::needless_range_loop)]

pub mod actuation;
pub mod calibrate;
pub mod control;
pub mod log;
pub mod metrics;
pub mod msg;
pub mod paper;
pub mod plant;
pub mod platform;
pub mod render;
pub mod report;
pub mod run;
pub mod scenario;
pub mod sim;
pub mod sweep;
pub mod viewer;
