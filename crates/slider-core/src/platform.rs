//! The platform: rigid-body numbers and the thruster layout, read from a TOML file
//! (`assets/platform/slider.toml` is the LTU Slider of docs/platform.md).
//!
//! Allocation (the `W` of Eq. 20, with the torque row corrected to
//! `r_x sin(beta) - r_y cos(beta)`), the plant (where impulses are applied) and the
//! metrics (delivered wrench) all take the geometry from here, so it is written once.

use nalgebra::SMatrix;
use serde::Deserialize;
use std::path::Path;

use crate::config::{ConfigError, check};
use crate::contact::DockingSpec;
use crate::limits::{
    MAX_DIRECTION_DEG, MAX_PLATFORM_IZZ_KGM2, MAX_PLATFORM_MASS_KG, MAX_PLATFORM_SIZE_M,
    MAX_THRUST_N,
};
use crate::msg::{N_THRUSTERS, Vec3};

/// The allocation matrix `W` (3 x 8): column `l` is the body wrench of thruster `l` at 1 N.
pub type AllocationMatrix = SMatrix<f64, 3, N_THRUSTERS>;

/// One on/off thruster, in the body frame.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThrusterSpec {
    /// Label used in logs and figures ("T1" ...).
    pub name: String,
    /// Where the force acts, body frame (m).
    pub position_in_body_m: [f64; 2],
    /// Direction of the force on the Slider, `beta` measured from X_B counter-clockwise
    /// (degrees): 0 = +X_B, 90 = +Y_B.
    pub direction_deg: f64,
}

/// The Slider's physical description.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Platform {
    /// The platform's name, for reports.
    pub name: String,
    /// Unloaded mass (kg).
    pub mass_kg: f64,
    /// Unloaded moment of inertia about Z_B through the body origin (kg m^2).
    pub izz_kgm2: f64,
    /// Footprint, length along X_B and width along Y_B (m); also the collider shape.
    pub footprint_m: [f64; 2],
    /// Thrust of one open thruster (N).
    pub thrust_max_n: f64,
    /// Exactly eight thrusters, T1..T8.
    pub thrusters: Vec<ThrusterSpec>,
}

/// What is wrong with a platform description.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlatformError {
    /// The platform file cannot be read.
    #[error("cannot read platform file {path}: {reason}")]
    Read {
        /// The platform file.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// The platform file is not valid TOML or does not fit the schema.
    #[error("platform file {path}: {reason}")]
    Parse {
        /// The platform file.
        path: String,
        /// The TOML parser's message (an unknown, missing or mistyped key).
        reason: String,
    },
    /// A refused value; the key is the platform file's own (`mass_kg`, `thrusters[2].direction_deg`).
    #[error("platform file {path}: {error}")]
    Invalid {
        /// The platform file.
        path: String,
        /// The key, the value and the rule.
        error: ConfigError,
    },
}

impl Platform {
    /// Reads and validates a platform file. A `[docking]` table in it is checked too and
    /// then left out ([`Platform::load_with_docking`] keeps it).
    pub fn load(path: &Path) -> Result<Self, PlatformError> {
        Self::load_with_docking(path).map(|(p, _)| p)
    }

    /// Reads and validates a platform file and its optional `[docking]` table (the
    /// Slider's docking interface, [`DockingSpec`]).
    pub fn load_with_docking(path: &Path) -> Result<(Self, Option<DockingSpec>), PlatformError> {
        let shown = || path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| PlatformError::Read {
            path: shown(),
            reason: e.to_string(),
        })?;
        let mut table: toml::Table = toml::from_str(&text).map_err(|e| PlatformError::Parse {
            path: shown(),
            reason: e.to_string(),
        })?;
        let docking = match table.remove("docking") {
            None => None,
            Some(d) => {
                let d: DockingSpec =
                    d.try_into()
                        .map_err(|e: toml::de::Error| PlatformError::Parse {
                            path: shown(),
                            reason: format!("in the [docking] table: {}", e.message()),
                        })?;
                d.validate().map_err(|error| PlatformError::Invalid {
                    path: shown(),
                    error,
                })?;
                Some(d)
            }
        };
        // Without a docking table the text is parsed as it always was (same messages).
        let platform: Platform = if docking.is_none() {
            toml::from_str(&text)
        } else {
            toml::Value::Table(table).try_into()
        }
        .map_err(|e| PlatformError::Parse {
            path: shown(),
            reason: e.to_string(),
        })?;
        platform
            .validate()
            .map_err(|error| PlatformError::Invalid {
                path: shown(),
                error,
            })?;
        Ok((platform, docking))
    }

    /// The LTU Slider of docs/platform.md, from the shipped `assets/platform/slider.toml`
    /// (compiled in, so tests and examples need no file system).
    pub fn ltu_slider() -> Self {
        let p: Platform = toml::from_str(include_str!("../../../assets/platform/slider.toml"))
            .expect("shipped platform file parses");
        p.validate().expect("shipped platform file is valid");
        p
    }

    /// Checks every number against its physical range ([`crate::limits`]): mass in
    /// (0, 1000] kg, inertia in (0, 1000] kg m^2, thrust in (0, 1000] N, footprint sides
    /// in (0, 10] m, thruster positions at most 10 m and directions at most 360 deg in
    /// magnitude, exactly eight thrusters. Keys are the platform table's own (`mass_kg`);
    /// a scenario puts them under `platform` ([`ConfigError::under`]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        check::positive_at_most("mass_kg", self.mass_kg, MAX_PLATFORM_MASS_KG, "kg")?;
        check::positive_at_most("izz_kgm2", self.izz_kgm2, MAX_PLATFORM_IZZ_KGM2, "kg m^2")?;
        check::positive_at_most("thrust_max_n", self.thrust_max_n, MAX_THRUST_N, "N")?;
        for (i, &v) in self.footprint_m.iter().enumerate() {
            check::positive_at_most(&format!("footprint_m[{i}]"), v, MAX_PLATFORM_SIZE_M, "m")?;
        }
        if self.thrusters.len() != N_THRUSTERS {
            return Err(ConfigError::new(
                "thrusters",
                format!("{} entries", self.thrusters.len()),
                "exactly 8 entries",
            ));
        }
        for (l, t) in self.thrusters.iter().enumerate() {
            for (i, &v) in t.position_in_body_m.iter().enumerate() {
                let key = format!("thrusters[{l}].position_in_body_m[{i}]");
                check::magnitude_at_most(&key, v, MAX_PLATFORM_SIZE_M, "m")?;
            }
            let key = format!("thrusters[{l}].direction_deg");
            check::magnitude_at_most(&key, t.direction_deg, MAX_DIRECTION_DEG, "deg")?;
        }
        Ok(())
    }

    /// Unit force direction of thruster `l` in the body frame.
    pub fn direction_in_body(&self, l: usize) -> [f64; 2] {
        let beta = self.thrusters[l].direction_deg.to_radians();
        // Snap exact multiples of 90 degrees so that cos(90 deg) is exactly 0.
        let snap = |v: f64| if v.abs() < 1e-12 { 0.0 } else { v };
        [snap(beta.cos()), snap(beta.sin())]
    }

    /// `W` of Eq. (20), torque row corrected: `tau_z = r_x sin(beta) - r_y cos(beta)`
    /// about the body origin.
    pub fn allocation_matrix(&self) -> AllocationMatrix {
        let mut w = AllocationMatrix::zeros();
        for l in 0..N_THRUSTERS {
            let [c, s] = self.direction_in_body(l);
            let [rx, ry] = self.thrusters[l].position_in_body_m;
            w[(0, l)] = c;
            w[(1, l)] = s;
            w[(2, l)] = rx * s - ry * c;
        }
        w
    }

    /// Body wrench about the body origin produced by the given thrusts (N).
    pub fn wrench_in_body(&self, thrust_n: &[f64; N_THRUSTERS]) -> Vec3 {
        self.allocation_matrix() * nalgebra::SVector::<f64, N_THRUSTERS>::from(*thrust_n)
    }
}
