//! The ASMC baseline of PLATFORM.md (Sankaranarayanan et al. 2020 form).
//! TO BE IMPLEMENTED (helper).

use serde::Deserialize;

use super::Controller;
use crate::msg::{ControlInput, ControlOutput};

/// Gains of the ASMC baseline.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsmcConfig {
    /// `Phi`, diagonal, positive (same as the BLF's in the paper).
    pub phi: [f64; 3],
    /// `Lambda`, diagonal, positive (same as the BLF's in the paper).
    pub lambda: [f64; 3],
    /// `K_n(0)`, n = 1..3 (paper: 0.1).
    pub k0: [f64; 3],
    /// `alpha_n > 0`: leakage (paper: 0.1) (1/s).
    pub alpha: [f64; 3],
    /// `eps` of sat(s, eps), > 0.
    pub eps: f64,
}

pub struct Asmc {
    cfg: AsmcConfig,
    k: [f64; 3],
}

impl Asmc {
    pub fn new(cfg: AsmcConfig) -> Self {
        let k = cfg.k0;
        Asmc { cfg, k }
    }
}

impl Controller for Asmc {
    fn name(&self) -> &'static str {
        "asmc"
    }
    fn reset(&mut self) {
        self.k = self.cfg.k0;
    }
    fn update(&mut self, _input: &ControlInput) -> ControlOutput {
        todo!("ASMC law")
    }
}
