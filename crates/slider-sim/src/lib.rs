//! The simulation loop of the Slider twin: builds the pipeline from a scenario and steps it
//! one control period at a time ([`sim`]); runs a scenario to the end and writes its run
//! directory ([`run`]).

#![allow(clippy::needless_range_loop)]

pub mod run;
pub mod sim;
