//! The plant: the Slider as a rapier2d rigid body. TO BE IMPLEMENTED (helper).
//! The only module that imports rapier.

use serde::Deserialize;

use crate::msg::{PlantState, ValveState, Vec3, N_THRUSTERS};
use crate::platform::Platform;

/// Shape of a payload, for its collider, its own inertia and the renderer.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum PayloadShape {
    /// Rectangle, `size_m = [length along its own x, width]` (m).
    Box { size_m: [f64; 2] },
    /// Disk of radius `radius_m` (m).
    Disk { radius_m: f64 },
}

/// A payload that can be attached to the Slider (uniform density).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    pub name: String,
    /// Mass (kg), > 0.
    pub mass_kg: f64,
    pub shape: PayloadShape,
    /// Where its centre sits in the body frame (m).
    pub position_in_body_m: [f64; 2],
    /// Its rotation relative to the body frame (rad).
    #[serde(default)]
    pub angle_rad: f64,
}

/// Initial state of the body origin.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialState {
    /// `[x m, y m, theta rad]`, world frame.
    pub pose: [f64; 3],
    /// `[vx m/s, vy m/s, omega rad/s]` of the body origin, world frame.
    pub velocity: [f64; 3],
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlantError {
    #[error("plant: `{key}` = {value} must be {what}")]
    Invalid { key: String, value: String, what: String },
}

pub struct Plant {}

impl Plant {
    pub fn new(
        _platform: &Platform,
        _payloads: &[PayloadSpec],
        _initial: &InitialState,
        _physics_dt_s: f64,
    ) -> Result<Self, PlantError> {
        todo!()
    }
    pub fn state(&self) -> PlantState {
        todo!()
    }
    /// One physics step with these valves open; returns each thruster's delivered thrust
    /// during the step (N).
    pub fn step(&mut self, _valves: &ValveState) -> [f64; N_THRUSTERS] {
        todo!()
    }
    /// Advance one physics step with nothing applied (the benchmark floor).
    pub fn step_free(&mut self) {
        todo!()
    }
    pub fn attach(&mut self, _payload: usize) {
        todo!()
    }
    pub fn detach(&mut self, _payload: usize) {
        todo!()
    }
    pub fn attached(&self) -> &[bool] {
        todo!()
    }
    /// An external impulse (N s) at a world point (m), e.g. a push.
    pub fn apply_impulse_in_world(&mut self, _impulse_n_s: [f64; 2], _point_in_world_m: [f64; 2]) {
        let _ = Vec3::zeros();
        todo!()
    }
}
