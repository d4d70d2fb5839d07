//! The ASMC baseline the paper compares against ("of the form of Sankaranarayanan et al.
//! 2020"; the paper only cites it, docs/platform.md writes it out):
//!
//! - `s = ed + Phi e`, `xi = [e; ed]` (6-vector, Euclidean norm);
//! - `rho = K1 + K2 ||xi|| + K3 ||xi||^2`;
//! - `tau = -Lambda s - rho sat(s, eps)` (world frame);
//! - `dK_n/dt = ||s|| ||xi||^(n-1) - alpha_n K_n`, `K_n(0) = 0.1`, n = 1..3.
//!
//! Same discretisation as the BLF controller ([`super::blf`]): the command uses the gains
//! before this tick's update (and `ControlOutput::gains` reports those, as
//! `[Some(K1), Some(K2), Some(K3), None, None, None]`), then the adaptive law is stepped
//! over `dt = input.dt_s` with the exact zero-order-hold solution
//! ([`zoh_leaky_step`]), which keeps `K_n > 0` for any `dt`.
//!
//! The ASMC has no barrier: the bounds only feed `barrier_clamped`, which reports where
//! `|e| >= b` or `|ed| >= b_d` (so runs can count its violations), nothing is clamped.
//!
//! Numerical guards, as in the BLF: the errors are first clamped to `+-`[`ERROR_CAP`]
//! (`1e50`), every product is clamped to `+-TERM_CAP` (`1e100`), so that `tau` is finite
//! and opposes `s` for every finite input; the gains stay in
//! `[f64::MIN_POSITIVE, GAIN_CAP = 1e12]`; a non-finite `e`, `ed` or `dt`, or `dt < 0`,
//! gives a zero wrench with the gains untouched, and is counted
//! ([`Asmc::invalid_input_count`]).
//!
//! Limits: `s` adds metres (radians) and metres per second (radians per second), so
//! `||s||`, `||xi||`, `eps` and the gains are in mixed units, and the largest error of any
//! axis drives `rho` on all three.

use serde::Deserialize;

use super::Controller;
use super::blf::{GAIN_CAP, TERM_CAP, bound_violations, cap, cap_mul, zoh_leaky_step};
use super::sat;
use crate::config::{ConfigError, check};
use crate::limits::MAX_RATE_PER_S;
use crate::msg::{ControlInput, ControlOutput, TrackingError, Vec3};

/// Errors are clamped to `+-ERROR_CAP` (m, m/s, rad, rad/s) before use: far beyond
/// anything physical, small enough that `ed + Phi e` neither overflows nor loses its sign.
pub const ERROR_CAP: f64 = 1e50;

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

impl AsmcConfig {
    /// Checks every number: all finite; `phi` and `alpha` rates in (0, 100] 1/s
    /// ([`MAX_RATE_PER_S`]); `lambda`, `k0` and `eps` in (0, GAIN_CAP]. Errors name
    /// `asmc.<key>[i]` and the value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, values, max, unit) in [
            ("phi", &self.phi, MAX_RATE_PER_S, "1/s"),
            ("lambda", &self.lambda, GAIN_CAP, ""),
            ("alpha", &self.alpha, MAX_RATE_PER_S, "1/s"),
            ("k0", &self.k0, GAIN_CAP, ""),
        ] {
            for (i, &v) in values.iter().enumerate() {
                check::positive_at_most(&format!("asmc.{name}[{i}]"), v, max, unit)?;
            }
        }
        check::positive_at_most("asmc.eps", self.eps, GAIN_CAP, "")
    }
}

/// The intermediate quantities of one evaluation of the ASMC law. All finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AsmcTerms {
    /// `s = ed + Phi e` (mixed units).
    pub s: Vec3,
    /// `||xi||`, `xi = [e; ed]`.
    pub xi_norm: f64,
}

/// `s` and `||xi||`, or `None` when an error is not finite.
pub fn asmc_terms(cfg: &AsmcConfig, error: &TrackingError) -> Option<AsmcTerms> {
    if !(error.e.iter().chain(error.ed.iter()).all(|v| v.is_finite())) {
        return None;
    }
    // Clamping the errors first (not the terms of s) keeps the sign of s right for any
    // finite error: ed + Phi e cannot saturate both of its terms in opposite directions.
    let e = error.e.map(|v| v.clamp(-ERROR_CAP, ERROR_CAP));
    let ed = error.ed.map(|v| v.clamp(-ERROR_CAP, ERROR_CAP));
    let s = Vec3::from_fn(|i, _| cap(ed[i] + cap_mul(cfg.phi[i], e[i])));
    let xi_norm = (e.norm_squared() + ed.norm_squared()).sqrt().min(TERM_CAP);
    Some(AsmcTerms { s, xi_norm })
}

/// `rho = K1 + K2 ||xi|| + K3 ||xi||^2`.
pub fn asmc_rho(k: &[f64; 3], xi_norm: f64) -> f64 {
    k[0] + cap_mul(k[1], xi_norm) + cap_mul(k[2], cap_mul(xi_norm, xi_norm))
}

/// `tau = -Lambda s - rho sat(s, eps)`, world frame (finite for finite `k`).
pub fn asmc_tau(cfg: &AsmcConfig, k: &[f64; 3], terms: &AsmcTerms) -> Vec3 {
    let rho = asmc_rho(k, terms.xi_norm);
    let dir = sat(&terms.s, cfg.eps).map(cap);
    Vec3::from_fn(|i, _| cap(-cap_mul(cfg.lambda[i], terms.s[i]) - cap_mul(rho, dir[i])))
}

/// The ASMC baseline: configuration and the three adaptive gains.
pub struct Asmc {
    cfg: AsmcConfig,
    k: [f64; 3],
    invalid_inputs: u64,
}

impl Asmc {
    /// A controller with gains `cfg.k0`. Does not validate `cfg`; see [`Asmc::try_new`].
    pub fn new(cfg: AsmcConfig) -> Self {
        let k = cfg.k0;
        Asmc {
            cfg,
            k,
            invalid_inputs: 0,
        }
    }
    /// [`Asmc::new`] after [`AsmcConfig::validate`].
    pub fn try_new(cfg: AsmcConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Asmc::new(cfg))
    }
    /// The current adaptive gains `K_1..K_3` (those the next tick will use).
    pub fn gains(&self) -> [f64; 3] {
        self.k
    }
    /// The validated configuration it was built with.
    pub fn config(&self) -> &AsmcConfig {
        &self.cfg
    }
}

impl Controller for Asmc {
    fn name(&self) -> &'static str {
        "asmc"
    }
    /// Ticks whose input was not usable (non-finite error or `dt`, `dt < 0`) since the
    /// last reset; each got a zero wrench.
    fn invalid_input_count(&self) -> u64 {
        self.invalid_inputs
    }
    fn reset(&mut self) {
        self.k = self.cfg.k0;
        self.invalid_inputs = 0;
    }
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let [k1, k2, k3] = self.k;
        let gains = [Some(k1), Some(k2), Some(k3), None, None, None];
        let barrier_clamped = bound_violations(&input.error, &input.bounds);
        let dt = input.dt_s;
        let terms = match asmc_terms(&self.cfg, &input.error) {
            Some(t) if dt.is_finite() && dt >= 0.0 => t,
            _ => {
                self.invalid_inputs += 1;
                return ControlOutput {
                    tau_in_world: Vec3::zeros(),
                    gains,
                    barrier_clamped,
                };
            }
        };
        let tau_in_world = asmc_tau(&self.cfg, &self.k, &terms);
        let s_norm = terms.s.norm();
        // ||xi||^(n-1), n = 1..3.
        let regressor = [1.0, terms.xi_norm, cap_mul(terms.xi_norm, terms.xi_norm)];
        for ((k, reg), alpha) in self.k.iter_mut().zip(regressor).zip(self.cfg.alpha) {
            *k = zoh_leaky_step(*k, cap_mul(s_norm, reg), alpha, dt);
        }
        ControlOutput {
            tau_in_world,
            gains,
            barrier_clamped,
        }
    }
}
