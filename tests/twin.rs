//! The twin's loop end to end without a GPU, in one test binary (one link of the whole
//! stack instead of nine): the closed loop and its log, the plant's physics, the
//! disturbance and realism models, the scenarios and the limits.

#![allow(clippy::needless_range_loop)]

mod common;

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
