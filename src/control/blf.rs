//! The paper's BLF adaptive controller, Eqs. (7)-(16) with sat(s, eps) (Remark 5).
//! TO BE IMPLEMENTED (helper).

use serde::Deserialize;

use super::Controller;
use crate::msg::{ControlInput, ControlOutput, N_GAINS};

/// Gains of the BLF controller (paper section 5.1).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlfConfig {
    /// `Phi`, diagonal, positive.
    pub phi: [f64; 3],
    /// `Lambda`, diagonal, positive.
    pub lambda: [f64; 3],
    /// `K_j(0) > 0`, j = 1..6.
    pub k0: [f64; N_GAINS],
    /// `eta_j > 0`: leakage of the adaptive law (16) (1/s).
    pub eta: [f64; N_GAINS],
    /// `eps` of sat(s, eps) (Remark 5), > 0, in the units of `s`.
    pub eps: f64,
    /// Fraction of a bound kept free when an error reaches it: the barrier terms are
    /// evaluated at an error clamped to `(1 - barrier_margin) * b` so they stay finite.
    /// In (0, 1).
    pub barrier_margin: f64,
}

pub struct Blf {
    cfg: BlfConfig,
    k: [f64; N_GAINS],
}

impl Blf {
    pub fn new(cfg: BlfConfig) -> Self {
        let k = cfg.k0;
        Blf { cfg, k }
    }
    pub fn gains(&self) -> [f64; N_GAINS] {
        self.k
    }
}

impl Controller for Blf {
    fn name(&self) -> &'static str {
        "blf"
    }
    fn reset(&mut self) {
        self.k = self.cfg.k0;
    }
    fn update(&mut self, _input: &ControlInput) -> ControlOutput {
        todo!("BLF law")
    }
}
