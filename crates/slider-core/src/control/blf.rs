//! The paper's BLF adaptive tracking controller: Eqs. (7), (14), (15) and (16), with the
//! discontinuous `s/||s||` of Eq. (15) replaced by `sat(s, eps)` (Remark 5).
//!
//! # What it computes
//!
//! Per state `i` in `{x, y, theta}` (world frame), from the tracking error `e`, its rate
//! `ed` and the time-varying bounds `b`, `b_d` of Eq. (6):
//!
//! - Eq. (7c) `z_a = diag(1 / (b_i^2 - e_i^2))`, Eq. (7b) `z_b = diag(1 / (b_di^2 - ed_i^2))`;
//! - Eq. (7a) `s = z_b ed + Phi z_a e`;
//! - Eq. (14) regressors, with `xi = [e; ed]` (6-vector, Euclidean norm) and `||z_a||`,
//!   `||z_b||` the induced 2-norms of the diagonal matrices (largest `|entry|`):
//!   `chi1 = ||z_a|| ||xi||`, `chi2 = ||z_a||^2 ||xi||`, `chi3 = ||z_a||^2 ||xi||^3`,
//!   `chi4 = ||z_b||`, `chi5 = ||z_b||^2 ||xi||`, `chi6 = ||z_b||^2 ||xi||^2`;
//! - Eq. (15) `tau = (z_b + 2 z_b^2 diag(ed)^2)^-1 (-Lambda s - sum_j K_j chi_j sat(s, eps))`.
//!   The matrix is diagonal and positive, so its inverse is taken per component. Its factor
//!   2 is the one of Eq. (9)/(10) (`d/d(ed) [ed / (b_d^2 - ed^2)] = z_b + 2 z_b^2 ed^2`);
//!   Eq. (11) drops it (docs/platform.md errata);
//! - Eq. (16) `dK_j/dt = ||s|| chi_j - eta_j K_j`, `K_j(0) > 0`.
//!
//! The bound derivatives `b_dot`, `bd_dot` do not enter the law: in the paper they only
//! appear inside the unknown constants `K_2`, `K_5` of Eq. (14), which the adaptation
//! estimates. Neither do the mass, the inertia nor `q_des''` (Assumption 1).
//!
//! # Discretisation
//!
//! The command of a tick uses the gains *before* that tick's adaptation step, and
//! [`ControlOutput::gains`] reports exactly those. The adaptive law is then integrated over
//! the control period `dt = input.dt_s` with the exact zero-order-hold solution of the
//! linear ODE (forcing `||s|| chi_j` held constant over the period), see [`zoh_leaky_step`]:
//! `K <- K exp(-eta dt) + ||s|| chi (1 - exp(-eta dt)) / eta`.
//! It is exact for a held forcing, unconditionally stable, and keeps `K_j > 0` for any
//! `dt >= 0` (forward Euler would need `eta dt < 1`). `1 - exp(-x)` is evaluated with
//! `exp_m1` so that small `eta dt` loses no digits.
//!
//! # Optional remedy for wind-up (off by default)
//!
//! With `remedy = "freeze_on_saturation"` ([`Remedy`]) the forcing `||s|| chi_j` of
//! Eq. (16) is dropped on a tick that follows a saturated allocation (the simulation loop
//! reports it through [`Controller::allocation_feedback`]); the command law is unchanged.
//! The default, `"none"`, is the paper's law.
//!
//! # Ablation: adaptation off
//!
//! With `adaptation = false` the command is the non-adaptive part of Eq. (15),
//! `(z_b + 2 z_b^2 diag(ed)^2)^-1 (-Lambda s)`, the gains are neither integrated nor
//! reported (the log's gain columns are empty), and `eps`, `k0`, `eta`, `remedy` have no
//! effect. It is the named switch the report's ablations use.
//!
//! # At and beyond the bounds
//!
//! The barrier terms are singular at `|e_i| = b_i` and meaningless beyond. For each state
//! whose `|e_i| >= (1 - barrier_margin) b_i`, the error is clamped to
//! `(1 - barrier_margin) b_i` with its sign kept, and likewise the rate errors against
//! `b_di`. The *clamped* errors then enter everything: `z_a`, `z_b`, `s`, `xi` (so the
//! `chi_j`) and the `diag(ed)^2` of Eq. (15). Reasons:
//! - every quantity becomes a bounded function of the bounds alone, so an error far
//!   beyond its bound (a motion-capture glitch, a collision) cannot overflow `||xi||^3` or
//!   inflate the adaptive forcing without limit;
//! - clamping is continuous, so the command is continuous in the error everywhere,
//!   including where the clamp engages; beyond the margin the command is the one at the
//!   margin: the strongest push-back the barrier produces, with the sign of the true error.
//!
//! Using the true error in `s` and `xi` with the clamped one only in `z_a`, `z_b` would
//! also be continuous, but it is unbounded in the error (`||xi||^3`) and lets one outlier
//! pump the gains. Either way the BLF guarantee is gone once a bound is crossed.
//! [`ControlOutput::barrier_clamped`] flags each state whose *true* error is at or beyond
//! its bound (`|e| >= b`); the clamp between `(1 - barrier_margin) b` and `b` is not
//! flagged (it is part of the law, not a violation).
//!
//! # Numerical guards
//!
//! - Every product in the law is clamped to `+-`[`TERM_CAP`] (`1e100`), far beyond
//!   any physically meaningful value, so that no finite input (even bounds of `1e300`
//!   or `1e-300`) can produce an infinity or a NaN; `tau` is finite for every finite input
//!   and always opposes `s` component-wise (only with absurd bounds, outside roughly
//!   `1e-90..1e50`, can the two capped terms of `s` cancel and lose the error's sign).
//! - The gains are kept in `[f64::MIN_POSITIVE, GAIN_CAP]` with [`GAIN_CAP`] `= 1e12`:
//!   the floor only matters when `K exp(-eta dt)` underflows (`eta dt` of several
//!   hundred with no forcing), the cap when `||s|| chi_j / eta_j` exceeds `1e12`, which
//!   happens when an error sits at the clamp long enough with a `barrier_margin` below
//!   about 4e-3 (for `b = 0.07` m, `eta = 0.1`; the forcing there grows as
//!   `barrier_margin^-3`, see the numbers below).
//! - An input that is not usable (any non-finite `e`, `ed`, `b`, `b_d` or `dt`, a bound
//!   `<= 0` or `dt < 0`) is a bug upstream, but the controller must keep running: it then
//!   returns a zero wrench, leaves the gains untouched (no poisoning by a NaN), counts the
//!   event ([`Blf::invalid_input_count`]) and flags every state whose error is not known to
//!   be inside its bound (`!(|e| < b)`, true for a NaN).
//!
//! # Limits
//!
//! - The law mixes units. Per axis, `z_b ed` is in s/m while `z_a e` is in 1/m, so `s`
//!   is consistent only if `Phi` is read in seconds (the reverse of the classical surface
//!   `ed + Phi e`, where `Phi` is in 1/s). Across axes `||s||` adds s/m and s/rad, and
//!   `xi` adds m, m/s, rad and rad/s, so `eps`, the `chi_j`, the `K_j` and
//!   `||s|| chi_j` are in mixed units, not SI: their values change with the choice of
//!   units (metres vs millimetres, radians vs degrees).
//! - The regressor norms `||z_a||`, `||z_b||` take the largest entry over x, y and theta,
//!   so the tightest bound (usually position, 0.07 m at steady state) drives all six
//!   `chi_j` and therefore the command on every axis.
//! - The forcing grows fast near a bound: with the paper's steady state (`b = 0.07` m,
//!   `b_d = 0.15` m/s) and `e_x = 0.03` m (other errors zero), `z_a,x = 250`, `s_x = 9`,
//!   `chi_2 = 1875`, so `dK_2/dt ~ 1.7e4` per second; at the clamp with
//!   `barrier_margin = 0.01`, `||s|| chi_2` is about `6e9` per second. The command is then
//!   far above what eight 0.7 N thrusters deliver: downstream saturation, not this law,
//!   sets the force.
//! - Beyond a bound the law has no guarantee; see above for what it does there.

use serde::Deserialize;

use super::{Controller, sat};
use crate::config::{ConfigError, check};
use crate::limits::MAX_RATE_PER_S;
use crate::msg::{BoundsNow, ControlInput, ControlOutput, N_GAINS, TrackingError, Vec3};

/// Largest magnitude of any intermediate product of the law and of `tau`; only reached
/// with inputs no physical run produces, it makes overflow (and so NaN) impossible.
pub const TERM_CAP: f64 = 1e100;

/// Largest value an adaptive gain may reach (units of the gain, see the module doc).
pub const GAIN_CAP: f64 = 1e12;

/// Smallest value an adaptive gain may reach: keeps `K_j > 0` when `exp(-eta dt)`
/// underflows.
pub const GAIN_FLOOR: f64 = f64::MIN_POSITIVE;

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
    /// A remedy for gain growth under saturation; absent: `"none"`, the paper's law.
    #[serde(default)]
    pub remedy: Remedy,
    /// The adaptive term of Eq. (15); absent: `true`, the paper's law. `false` is the
    /// ablation "adaptation off": `tau = (z_b + 2 z_b^2 diag(ed)^2)^-1 (-Lambda s)`, the
    /// non-adaptive part of Eq. (15) alone, and no gain is integrated or logged.
    #[serde(default = "adaptation_on")]
    pub adaptation: bool,
}

fn adaptation_on() -> bool {
    true
}

/// `blf.remedy`: what the adaptive law does while the thrusters are saturated.
///
/// The paper's law (16) integrates `||s|| chi_j` whatever the thrusters can deliver. When
/// the command is beyond them (the allocator saturates), a larger gain cannot produce more
/// force, yet the forcing keeps growing the gains, and they must later leak away at
/// `eta_j = 0.1`/s, ten seconds per e-fold: classical integrator wind-up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Remedy {
    /// The paper's law, unchanged (the default).
    #[default]
    None,
    /// Conditional adaptation (anti-windup): on a tick that follows a saturated
    /// allocation, the forcing `||s|| chi_j` is switched off and only the leakage
    /// `-eta_j K_j` acts, so the gains stop growing while more gain cannot help and
    /// resume as soon as the thrusters have margin again. The command law (15) is not
    /// changed. Gains grow only on ticks that follow an unsaturated allocation; on the
    /// others each shrinks by exactly `exp(-eta_j dt)`. This bounds wind-up, not the gains
    /// themselves: a run that is rarely saturated adapts as with the paper's law.
    FreezeOnSaturation,
}

impl BlfConfig {
    /// Checks every number: all finite; `phi` and `eta` rates in (0, 100] 1/s
    /// ([`MAX_RATE_PER_S`]); `lambda`, `eps` and `k0` in (0, GAIN_CAP];
    /// `0 < barrier_margin < 1`. Errors name `blf.<key>[i]` and the value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (name, values, max, unit) in [
            ("phi", &self.phi[..], MAX_RATE_PER_S, "1/s"),
            ("lambda", &self.lambda[..], GAIN_CAP, ""),
            ("eta", &self.eta[..], MAX_RATE_PER_S, "1/s"),
            ("k0", &self.k0[..], GAIN_CAP, ""),
        ] {
            for (i, &v) in values.iter().enumerate() {
                check::positive_at_most(&format!("blf.{name}[{i}]"), v, max, unit)?;
            }
        }
        check::positive_at_most("blf.eps", self.eps, GAIN_CAP, "")?;
        let m = self.barrier_margin;
        if !(m.is_finite() && m > 0.0 && m < 1.0) {
            return Err(ConfigError::number(
                "blf.barrier_margin",
                m,
                "a number strictly between 0 and 1",
            ));
        }
        Ok(())
    }
}

/// The intermediate quantities of one evaluation of the law (Eqs. 7 and 14), for tests
/// and logs. All finite.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BlfTerms {
    /// `e` as the law used it: clamped to `(1 - barrier_margin) b` where it reached that.
    pub e_eval: Vec3,
    /// `ed` as the law used it: clamped to `(1 - barrier_margin) b_d` likewise.
    pub ed_eval: Vec3,
    /// Diagonal of `z_a`, Eq. (7c).
    pub z_a: Vec3,
    /// Diagonal of `z_b`, Eq. (7b).
    pub z_b: Vec3,
    /// `s`, Eq. (7a) (mixed units, see the module doc).
    pub s: Vec3,
    /// `||xi||`, `xi = [e_eval; ed_eval]`.
    pub xi_norm: f64,
    /// `chi_1..chi_6` of Eq. (14).
    pub chi: [f64; N_GAINS],
}

/// Clamps to `+-TERM_CAP`; a NaN (which only `0 * inf` can produce here) becomes 0.
pub(crate) fn cap(x: f64) -> f64 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-TERM_CAP, TERM_CAP)
    }
}

/// A product that can neither overflow nor be NaN (for non-NaN factors).
pub(crate) fn cap_mul(a: f64, b: f64) -> f64 {
    cap(a * b)
}

/// Per state `[e_x, e_y, e_theta, ed_x, ed_y, ed_theta]`: true where the error is at or
/// beyond its bound, or is not known to be inside it (NaN error or bound):
/// `!(|e| < b)`, `!(|ed| < b_d)`. Shared with the ASMC, which only reports these.
pub fn bound_violations(error: &TrackingError, bounds: &BoundsNow) -> [bool; 6] {
    let mut out = [false; 6];
    for i in 0..3 {
        out[i] = outside(error.e[i], bounds.b[i]);
        out[3 + i] = outside(error.ed[i], bounds.bd[i]);
    }
    out
}

/// `|v| >= bound`, or either is NaN.
fn outside(v: f64, bound: f64) -> bool {
    v.is_nan() || bound.is_nan() || v.abs() >= bound
}

/// One control period of `dK/dt = forcing - leak K` with `forcing` held constant (exact
/// zero-order-hold solution): `K exp(-leak dt) + forcing (1 - exp(-leak dt)) / leak`,
/// kept in `[GAIN_FLOOR, GAIN_CAP]`. Needs `leak > 0`, `forcing >= 0`, `dt_s >= 0`, all
/// finite. `dt_s = 0` leaves `k` unchanged.
pub fn zoh_leaky_step(k: f64, forcing: f64, leak: f64, dt_s: f64) -> f64 {
    let x = leak * dt_s;
    let decay = (-x).exp();
    // (1 - exp(-x)) / leak, accurate for small x; tends to dt_s as x -> 0.
    let gain = if x > 0.0 { -(-x).exp_m1() / leak } else { dt_s };
    let next = k * decay + cap_mul(forcing, gain);
    if next.is_nan() {
        k
    } else {
        next.clamp(GAIN_FLOOR, GAIN_CAP)
    }
}

/// `v` clamped to `+-keep * bound` (sign kept) where `|v| >= keep * bound`.
fn clamp_to_margin(v: f64, bound: f64, keep: f64) -> f64 {
    let lim = keep * bound;
    if v.abs() >= lim { lim.copysign(v) } else { v }
}

/// `1 / (bound^2 - v^2)` for `|v| < bound`, kept in `[1/TERM_CAP, TERM_CAP]`.
fn barrier_inverse(bound: f64, v: f64) -> f64 {
    let d = (bound - v.abs()) * (bound + v.abs());
    if d > 0.0 {
        (1.0 / d).clamp(1.0 / TERM_CAP, TERM_CAP)
    } else {
        TERM_CAP
    }
}

/// Eqs. (7) and (14) at one instant, or `None` when the input is not usable (any
/// non-finite error or bound, or a bound `<= 0`).
pub fn blf_terms(cfg: &BlfConfig, error: &TrackingError, bounds: &BoundsNow) -> Option<BlfTerms> {
    let usable = |v: &Vec3| v.iter().all(|x| x.is_finite());
    let positive = |v: &Vec3| v.iter().all(|x| x.is_finite() && *x > 0.0);
    if !(usable(&error.e) && usable(&error.ed) && positive(&bounds.b) && positive(&bounds.bd)) {
        return None;
    }
    let keep = 1.0 - cfg.barrier_margin;
    let e_eval = Vec3::from_fn(|i, _| clamp_to_margin(error.e[i], bounds.b[i], keep));
    let ed_eval = Vec3::from_fn(|i, _| clamp_to_margin(error.ed[i], bounds.bd[i], keep));
    let z_a = Vec3::from_fn(|i, _| barrier_inverse(bounds.b[i], e_eval[i]));
    let z_b = Vec3::from_fn(|i, _| barrier_inverse(bounds.bd[i], ed_eval[i]));
    // Eq. (7a).
    let s = Vec3::from_fn(|i, _| {
        cap(cap_mul(z_b[i], ed_eval[i]) + cap_mul(cap_mul(cfg.phi[i], z_a[i]), e_eval[i]))
    });
    // Eq. (14). z entries are positive, so the induced 2-norm is the largest entry.
    let za_n = z_a.max();
    let zb_n = z_b.max();
    let xi_norm = (e_eval.norm_squared() + ed_eval.norm_squared())
        .sqrt()
        .min(TERM_CAP);
    let za2 = cap_mul(za_n, za_n);
    let zb2 = cap_mul(zb_n, zb_n);
    let xi2 = cap_mul(xi_norm, xi_norm);
    let xi3 = cap_mul(xi2, xi_norm);
    let chi = [
        cap_mul(za_n, xi_norm),
        cap_mul(za2, xi_norm),
        cap_mul(za2, xi3),
        zb_n,
        cap_mul(zb2, xi_norm),
        cap_mul(zb2, xi2),
    ];
    Some(BlfTerms {
        e_eval,
        ed_eval,
        z_a,
        z_b,
        s,
        xi_norm,
        chi,
    })
}

/// Eq. (15) with `sat(s, eps)`: the world-frame wrench for gains `k` (finite for finite
/// `k`).
pub fn blf_tau(cfg: &BlfConfig, k: &[f64; N_GAINS], terms: &BlfTerms) -> Vec3 {
    let rho: f64 = k
        .iter()
        .zip(terms.chi)
        .map(|(&kj, chi)| cap_mul(kj, chi))
        .sum();
    let dir = sat(&terms.s, cfg.eps).map(cap);
    Vec3::from_fn(|i, _| {
        let num = -cap_mul(cfg.lambda[i], terms.s[i]) - cap_mul(rho, dir[i]);
        let zb = terms.z_b[i];
        let ed = terms.ed_eval[i];
        // z_b + 2 z_b^2 ed^2 >= z_b > 0.
        let den = zb + 2.0 * cap_mul(cap_mul(zb, zb), cap_mul(ed, ed));
        cap(num / den)
    })
}

/// The BLF controller: configuration and the six adaptive gains.
pub struct Blf {
    cfg: BlfConfig,
    k: [f64; N_GAINS],
    invalid_inputs: u64,
    /// The last allocation feedback: the previous command saturated the thrusters.
    saturated: bool,
}

impl Blf {
    /// A controller with gains `cfg.k0`. Does not validate `cfg`; see [`Blf::try_new`].
    pub fn new(cfg: BlfConfig) -> Self {
        let k = cfg.k0;
        Blf {
            cfg,
            k,
            invalid_inputs: 0,
            saturated: false,
        }
    }
    /// [`Blf::new`] after [`BlfConfig::validate`].
    pub fn try_new(cfg: BlfConfig) -> Result<Self, ConfigError> {
        cfg.validate()?;
        Ok(Blf::new(cfg))
    }
    /// The current adaptive gains `K_1..K_6` (those the next tick will use).
    pub fn gains(&self) -> [f64; N_GAINS] {
        self.k
    }
    /// The validated configuration it was built with.
    pub fn config(&self) -> &BlfConfig {
        &self.cfg
    }
}

impl Controller for Blf {
    fn name(&self) -> &'static str {
        "blf"
    }
    fn reset(&mut self) {
        self.k = self.cfg.k0;
        self.invalid_inputs = 0;
        self.saturated = false;
    }
    fn allocation_feedback(&mut self, saturated: bool) {
        self.saturated = saturated;
    }
    /// Ticks whose input was not usable (non-finite, bound `<= 0`, `dt < 0`) since the
    /// last reset; each got a zero wrench.
    fn invalid_input_count(&self) -> u64 {
        self.invalid_inputs
    }
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let gains = if self.cfg.adaptation {
            self.k.map(Some)
        } else {
            [None; N_GAINS]
        };
        let barrier_clamped = bound_violations(&input.error, &input.bounds);
        let dt = input.dt_s;
        let terms = match blf_terms(&self.cfg, &input.error, &input.bounds) {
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
        if !self.cfg.adaptation {
            return ControlOutput {
                tau_in_world: blf_tau(&self.cfg, &[0.0; N_GAINS], &terms),
                gains,
                barrier_clamped,
            };
        }
        let tau_in_world = blf_tau(&self.cfg, &self.k, &terms);
        let frozen = self.cfg.remedy == Remedy::FreezeOnSaturation && self.saturated;
        let s_norm = if frozen { 0.0 } else { terms.s.norm() };
        for ((k, chi), eta) in self.k.iter_mut().zip(terms.chi).zip(self.cfg.eta) {
            *k = zoh_leaky_step(*k, cap_mul(s_norm, chi), eta, dt);
        }
        ControlOutput {
            tau_in_world,
            gains,
            barrier_clamped,
        }
    }
}
