//! Thrust allocation, Eqs. (17)-(19). TO BE IMPLEMENTED (helper).

use serde::Deserialize;

use crate::msg::{N_THRUSTERS, ThrustCmd, Vec3};
use crate::platform::Platform;

/// Which solver answers allocation requests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SolverChoice {
    /// Fast exact active-set solver, KKT-checked, with clarabel as fallback (default).
    #[default]
    ActiveSet,
    /// clarabel for every solve (the reference).
    Clarabel,
}

/// Allocation settings.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AllocationConfig {
    /// Diagonal of `R_T` in `J = T^T R_T T` (Eq. 17), > 0 (paper: unity).
    pub thrust_weights: [f64; N_THRUSTERS],
    /// Diagonal of `Q` in the saturated (best-achievable) form
    /// `min (W T - w)^T Q (W T - w)`, `[1/N^2, 1/N^2, 1/(N m)^2]`, > 0.
    pub wrench_weights: [f64; 3],
    /// Solver, default `active-set`.
    #[serde(default)]
    pub solver: SolverChoice,
}

/// Errors building an allocator (never returned by `allocate`).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AllocError {
    #[error("allocation: `{key}` = {value} must be {what}")]
    Invalid { key: String, value: String, what: String },
}

pub struct Allocator {}

impl Allocator {
    pub fn new(_platform: &Platform, _cfg: &AllocationConfig) -> Result<Self, AllocError> {
        todo!()
    }
    /// Never fails: infeasible commands give the best achievable wrench; solver failures
    /// are counted in the returned command and give all thrusters off.
    pub fn allocate(&mut self, _wrench_in_body: &Vec3) -> ThrustCmd {
        todo!()
    }
}
