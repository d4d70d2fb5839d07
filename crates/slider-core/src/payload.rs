//! Payloads and the initial state as a scenario describes them: plain data the plant
//! builds its colliders from and the renderer draws. Each payload field has a physical
//! range ([`MAX_PAYLOAD_MASS_KG`], [`MAX_PAYLOAD_LENGTH_M`]).

use serde::Deserialize;

use crate::config::{ConfigError, check};

/// Shape of a payload, for its collider, its own inertia and the renderer.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum PayloadShape {
    /// Rectangle, `size_m = [length along its own x, width]` (m).
    Box {
        /// `[length along its own x, width]` (m).
        size_m: [f64; 2],
    },
    /// Disk of radius `radius_m` (m).
    Disk {
        /// Radius (m).
        radius_m: f64,
    },
}

impl PayloadShape {
    /// Moment of inertia of a uniform shape of mass `mass_kg` about its own centre
    /// (kg m^2): box `m (a^2 + b^2) / 12`, disk `m r^2 / 2`.
    pub fn izz_own_kgm2(&self, mass_kg: f64) -> f64 {
        match self {
            PayloadShape::Box { size_m: [a, b] } => mass_kg * (a * a + b * b) / 12.0,
            PayloadShape::Disk { radius_m: r } => mass_kg * r * r / 2.0,
        }
    }
}

/// A payload that can be attached to the Slider (uniform density).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadSpec {
    /// Its name (letters, digits, `-`, `_`, `.`), as the payload events and the log's
    /// `payloads` column refer to it.
    pub name: String,
    /// Mass (kg), > 0.
    pub mass_kg: f64,
    /// Its outline, for its collider, its own inertia and the renderer.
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

/// Largest payload mass accepted (kg): twenty times the unloaded Slider's.
pub const MAX_PAYLOAD_MASS_KG: f64 = 100.0;
/// Largest payload size (box side, disk radius, m) and mounting offset from the body
/// origin per axis (m): five times the Slider's 0.4 m footprint.
pub const MAX_PAYLOAD_LENGTH_M: f64 = 2.0;

/// Checks one payload description; keys are `payloads[k].field`. Masses, sizes and the
/// mounting point have physical ranges ([`MAX_PAYLOAD_MASS_KG`],
/// [`MAX_PAYLOAD_LENGTH_M`]) so that no accepted payload can make the plant's mass
/// properties overflow.
pub fn validate_payload(k: usize, p: &PayloadSpec) -> Result<(), ConfigError> {
    validate_mass_and_shape(&format!("payloads[{k}]"), p.mass_kg, &p.shape)?;
    for (i, v) in p.position_in_body_m.iter().enumerate() {
        let key = format!("payloads[{k}].position_in_body_m[{i}]");
        check::within(&key, *v, -MAX_PAYLOAD_LENGTH_M, MAX_PAYLOAD_LENGTH_M, "m")?;
    }
    check::finite(&format!("payloads[{k}].angle_rad"), p.angle_rad)
}

/// The mass and shape ranges of any payload, scheduled or free ([`MAX_PAYLOAD_MASS_KG`],
/// [`MAX_PAYLOAD_LENGTH_M`]); keys `{prefix}.mass_kg`, `{prefix}.shape.size_m[i]`,
/// `{prefix}.shape.radius_m`.
pub fn validate_mass_and_shape(
    prefix: &str,
    mass_kg: f64,
    shape: &PayloadShape,
) -> Result<(), ConfigError> {
    check::positive_at_most(
        &format!("{prefix}.mass_kg"),
        mass_kg,
        MAX_PAYLOAD_MASS_KG,
        "kg",
    )?;
    match shape {
        PayloadShape::Box { size_m } => {
            for (i, v) in size_m.iter().enumerate() {
                let key = format!("{prefix}.shape.size_m[{i}]");
                check::positive_at_most(&key, *v, MAX_PAYLOAD_LENGTH_M, "m")?;
            }
            Ok(())
        }
        PayloadShape::Disk { radius_m } => check::positive_at_most(
            &format!("{prefix}.shape.radius_m"),
            *radius_m,
            MAX_PAYLOAD_LENGTH_M,
            "m",
        ),
    }
}
