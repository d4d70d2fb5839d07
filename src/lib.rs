//! slider-twin: a digital twin of the LTU Slider air-bearing testbed.
//!
//! This crate is the command-line front end and one namespace over the workspace's
//! layers, each a crate of its own (the README's layout section draws the graph):
//!
//! - [`slider_core`]: messages, platform, controllers, allocation, modulation, sensor and
//!   disturbance models, scenarios, logs, metrics (no rapier, no GPU);
//! - [`slider_plant`]: the Slider as a rapier rigid body, the only crate with rapier;
//! - [`slider_sim`]: the loop and the run session;
//! - [`slider_render`]: wgpu off-screen rendering; [`slider_viewer`]: the winit window;
//! - [`slider_sweep`]: sweeps and the calibration; [`slider_report`]: the report;
//! - [`slider_record`]: the ROS 2 interface, recordings imported, runs exported as MCAP;
//! - [`slider_ident`]: identification from a recording, real against twin;
//! - [`slider_ros`]: the ROS 2 bridge and the controllers as a ROS 2 node (DDS).

#![warn(missing_docs)]

pub use slider_core::{
    actuation, config, contact, control, disturbance, limits, log, metrics, mocap, msg, paper,
    payload, platform, random, rundir, scenario,
};
pub use slider_ident as ident;
pub use slider_plant as plant;
pub use slider_record as record;
pub use slider_render as render;
pub use slider_report as report;
pub use slider_ros as ros;
pub use slider_sim::{run, session, sim};
pub use slider_sweep as sweep;
pub use slider_sweep::calibrate;
pub use slider_viewer as viewer;
