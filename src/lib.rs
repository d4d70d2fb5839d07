//! slider-twin: a digital twin of the LTU Slider air-bearing testbed.
//!
//! One control period is the pipeline
//! `measure -> reference -> control -> allocate -> modulate (PWM) -> actuate -> step -> log`;
//! the structs that flow along it are in [`msg`]. Only [`plant`] touches rapier.

pub mod actuation;
pub mod control;
pub mod msg;
pub mod plant;
pub mod platform;
