//! The simulation loop of the Slider twin: builds the pipeline from a scenario and steps it
//! one control period at a time ([`sim`]); one run session for every front end
//! ([`session`]: observers, streaming log, partial runs kept); the front ends' short
//! calls ([`run`]); a pipeline commanded from outside, tick by tick ([`commanded`]).

#![warn(missing_docs)]
#![allow(clippy::needless_range_loop)]

pub mod commanded;
pub mod run;
pub mod session;
pub mod sim;
