//! Every integration test of the root crate, in one test binary: one link of the whole
//! stack (wgpu, egui, rapier, Parquet, DDS) instead of sixteen, and the tests that wait
//! on other processes (Xvfb, Slurm's daemons, a DDS peer) overlap with the rest on the
//! test threads instead of running one binary after another. Each module is one of the
//! former test binaries; run one with `cargo test --test integration MODULE::` (the filter
//! is a substring: `cli::` runs `render_cli::` and `recordings_cli::` too).
//!
//! `render`: the renderer: layer caching, golden frames with their pixel facts, pixels of
//! frames drawn from hand-made logs, the shaders, and the video writers.
//!
//! `twin`: the twin's loop end to end without a GPU: the closed loop and its log, the
//! plant's physics, the disturbance and realism models, the scenarios and the limits.

#![allow(clippy::needless_range_loop)]

mod common;
mod render_common;
mod system_tools;

mod calibration;
mod cli;
mod fuzz_log;
mod fuzz_regressions;
mod fuzz_scenario;
mod layers;
mod recordings_cli;
mod render_cli;
mod render_pipeline;
mod report;
mod ros_bridge;
mod slurm;
mod sweep;
mod viewer;

mod render {
    mod render_cache;
    mod render_contacts;
    mod render_golden;
    mod render_pixels;
    mod render_scopes;
    mod render_shaders;
    mod render_video;
}

mod twin {
    mod closed_loop;
    mod contacts;
    mod disturbance_models;
    mod limits;
    mod physics;
    mod realism_actuators;
    mod realism_disturbances;
    mod realism_measurement;
    mod realism_scenarios;
    mod scenarios;
}
