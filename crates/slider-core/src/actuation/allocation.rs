//! Thrust allocation, paper section 3.2, Eqs. (17)-(20): from the body wrench the
//! controller wants to eight continuous thrusts.
//!
//! # What it does
//!
//! Input: the commanded body wrench `w = [f_x N, f_y N, tau_z N m]` (the controller's
//! world-frame `tau` rotated into the body frame, Eq. 2). Output: a [`ThrustCmd`], eight
//! thrusts `0 <= T_l <= T_max` (N), the wrench `W T` they produce, whether the command was
//! saturated, which solver answered and how many solver answers were not "solved".
//!
//! `W` (3 x 8) is [`Platform::allocation_matrix`]: Eq. (20) with its torque row corrected to
//! `r_x sin(beta) - r_y cos(beta)` (docs/platform.md errata), counter-clockwise positive.
//!
//! # The two problems
//!
//! 1. **Feasible command** (Eqs. 17-19), `R = diag(thrust_weights)`:
//!    `min T^T R T  s.t.  W T = w,  0 <= T_l <= T_max`. `saturated = false`.
//! 2. **Saturated command**: when the equality cannot hold inside the box (the command is
//!    outside the zonotope `W [0, T_max]^8`), the best achievable wrench is returned:
//!    `min (W T - w)^T Q (W T - w) + mu T^T R T  s.t.  0 <= T_l <= T_max`, with
//!    `Q = diag(wrench_weights)` and `mu = SOFT_EFFORT_WEIGHT_REL * tr(W^T Q W) / tr(R)`
//!    (about `1e-6` for the LTU Slider with unit weights). The small `mu` makes the answer
//!    unique and makes it pick the least effort among the (many) thrust vectors that give
//!    the same best wrench; the residual it adds is of order `mu`. `saturated = true`.
//!
//! # Pre-conditioning (absurd commands)
//!
//! * Any non-finite component: nothing is solved, all thrusters are off, the command is
//!   counted as one failure (`solver_failures = 1`, `path = FallbackAllOff`).
//! * If some component exceeds [`MAX_COMMAND_OVER_CAPACITY`] (100) times what the
//!   thrusters can give on that axis ([`Allocator::wrench_capacity_in_body`]: the largest
//!   `|(W T)_i|` over the box), the whole wrench is scaled down uniformly, keeping its
//!   direction, until the largest such ratio is exactly 100. The result is the best
//!   achievable wrench for the scaled command (such a command is saturated anyway; the
//!   scaling only keeps the solvers' numbers well conditioned).
//!
//! # Solvers
//!
//! * [`SolverChoice::Clarabel`] ([`ClarabelAllocator`]): the reference. Both problems are
//!   built once as clarabel QPs (presolve off, structural zeros kept, so only `b` of the
//!   equality problem and `q` of the soft problem are updated in place; tolerances
//!   tightened to `1e-12`). The equality QP is tried first; `PrimalInfeasible` is the
//!   expected sign of saturation (not counted) and leads to the soft QP. An interior-point
//!   answer approaches a bound with zero (or tiny, order `mu`) multiplier only as the
//!   square root of its barrier parameter, so raw clarabel thrusts can be off by up to
//!   ~1e-3 N along directions the cost barely sees (same cost to 1e-10). The reference
//!   therefore *polishes* its answers (as OSQP does): the active set is read off
//!   clarabel's primal-dual solution (a bound is active where its dual exceeds its
//!   slack), the problem on that set is solved in closed form (`Core::polish`), and the
//!   polished answer replaces the raw one only if it passes the KKT check below;
//!   [`ClarabelAllocator::set_polish`] turns this off.
//! * [`SolverChoice::ActiveSet`] (default): first the command is tested against the
//!   zonotope's facets (normals = cross products of pairs of columns of `W`, supports
//!   precomputed): beyond a facet by more than `1e-9 c` (`c` = largest axis capacity) it
//!   is certainly saturated and goes straight to the soft problem. Otherwise an exact dual
//!   active-set method (Goldfarb and Idnani 1983, Givens-updated `J = L^-T Q` and `R`
//!   factors, all on the stack, no heap) solves the equality problem: it starts at the
//!   unconstrained minimum, adds the three equality rows, then adds the most violated
//!   bound and drops bounds whose multipliers would turn negative until no bound is
//!   violated, or proves that a violated bound cannot be met (then `y = -r_E`, its dual
//!   direction on the equality rows, is a Farkas certificate and the soft problem is
//!   solved, by the same method). At most [`ACTIVE_SET_MAX_STEPS`] add/drop steps per
//!   problem. The final active set is re-solved in closed form (push-through identity,
//!   one 3 x 3 Cholesky), which removes the round-off of the updates (the soft Hessian's
//!   condition number is about `1 / mu`).
//!
//!   An answer is accepted only after a check of its KKT conditions
//!   (`tol` = [`KKT_TOL_REL`] = 1e-9): for the equality problem `|W T - w|_inf <= 0.1 tol c`,
//!   `T` in the box and `|T_l - clamp(w_l^T lambda / R_l, 0, T_max)| <= tol T_max`
//!   (stationarity, dual sign and complementarity at once, because `R` is diagonal); for
//!   the soft problem the projected-gradient conditions (`g_l = 0` on free thrusters,
//!   `g_l >= 0` at 0, `g_l <= 0` at `T_max`, to `tol` of the gradient scale), and
//!   infeasibility of the equality problem shown by a Farkas direction `y` (a facet
//!   normal, the dual direction above, or the residual `Q (w - W T)`): the command must
//!   lie beyond the supporting plane `y^T x = T_max sum_l max(0, w_l^T y)` of the zonotope,
//!   or within `tol c` short of it (then it is on the edge, where both problems give the
//!   same answer to `O(mu)`). A rejected answer, a numerical degeneracy or an exhausted
//!   step budget falls back to the reference clarabel path (`path = Clarabel`, counted in
//!   [`AllocStats::active_set_rejected`], not in `solver_failures`). Results equal the
//!   reference's (thrusts to 1e-6, cost to 1e-8, seeded tests), at about 1-2 us a solve
//!   instead of 40-100 us.
//!
//! # Changed limits (known thruster faults)
//!
//! [`Allocator::set_thrust_limits`] replaces the box by per-thruster bounds
//! `0 <= lo_l <= T_l <= hi_l <= T_max` for every later solve; both problems above then
//! hold on that box (the zonotope becomes `W [lo, hi]`). The active-set path, its facet
//! supports, its KKT checks and certificates, the polish and clarabel's `b` vectors all
//! use the new bounds; a thruster with `lo_l = hi_l` is a constant. The nominal box (and
//! the arithmetic of every solve in it) is unchanged until limits are set. The
//! pre-conditioning scale and the tolerances stay those of the nominal box.
//!
//! # Failures
//!
//! `allocate` never fails and never panics. Every clarabel status other than `Solved`
//! (except the expected `PrimalInfeasible` of the equality problem) is counted in
//! `solver_failures`. `AlmostSolved` answers are used (clamped into the box) but counted.
//! When no solver gives a usable answer, all thrusters are off
//! (`path = FallbackAllOff`, achieved wrench zero), or at their lower bounds when changed
//! limits fix some above zero.
//!
//! # Limits
//!
//! * `R` and `Q` are diagonal (as in the paper, where `R_T` is the unit matrix).
//! * The fast path assumes `W` has rank 3 (the LTU layout does); otherwise every solve
//!   goes to clarabel.
//! * The soft problem's effort term biases a saturated answer by `O(mu)`: just beyond the
//!   edge the residual is a few `1e-7 N` (up to ~`3e-6 N m` in torque, whose weight per
//!   newton is `0.14^2`) instead of the distance to the edge. A command that crosses the
//!   edge sees that small jump.
//! * Thrusts are continuous: the on/off quantisation is the PWM stage's job
//!   ([`crate::actuation::pwm`]).

// Dense 8 x 8 / 3 x 8 linear algebra reads as the textbook does with explicit indices.
#![allow(clippy::needless_range_loop)]

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::SMatrix;
use serde::Deserialize;

use crate::config::{ConfigError, check};
use crate::limits::{MAX_THRUST_N, WEIGHT_RANGE};
use crate::msg::{AllocPath, N_THRUSTERS, ThrustCmd, Vec3};
use crate::platform::{AllocationMatrix, Platform};

const N: usize = N_THRUSTERS;
/// Number of equality rows (wrench components).
const M_EQ: usize = 3;
/// Number of constraints the active-set solver knows: 3 equalities, 8 lower, 8 upper bounds.
const N_CON: usize = M_EQ + 2 * N;

/// `mu = SOFT_EFFORT_WEIGHT_REL * tr(W^T Q W) / tr(R)`: weight of the effort term in the
/// saturated (best-achievable) problem, relative to the residual term.
pub const SOFT_EFFORT_WEIGHT_REL: f64 = 1e-6;

/// Commands larger than this many times the per-axis capacity are scaled down uniformly.
pub const MAX_COMMAND_OVER_CAPACITY: f64 = 100.0;

/// Step budget (constraint additions plus deletions) of the active-set solver per problem.
pub const ACTIVE_SET_MAX_STEPS: usize = 64;

/// Rounds of active-set corrections when polishing an answer (see [`ClarabelAllocator`]).
pub const POLISH_MAX_ROUNDS: usize = 8;

/// Relative tolerance of the KKT check of the active-set answer (stationarity, bounds and
/// the infeasibility certificate); the equality residual is held to a tenth of it.
pub const KKT_TOL_REL: f64 = 1e-9;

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
    /// Largest body torque the allocation may command (N m), in (0, 10]; absent: no cap
    /// beyond the thrusters themselves (four thrusters give `4 T_max r`, 0.392 N m on the
    /// Slider). A demand beyond it is clamped to `+-max_torque_nm` before allocation and
    /// the command counts as saturated. An ablation of the torque authority: the paper's
    /// text on Fig. 12 lists torque levels up to 0.196 N m.
    #[serde(default)]
    pub max_torque_nm: Option<f64>,
}

impl Default for AllocationConfig {
    /// Unit weights (the paper's `R_T = I`), `Q = I`, active-set solver.
    fn default() -> Self {
        Self {
            thrust_weights: [1.0; N],
            wrench_weights: [1.0; 3],
            solver: SolverChoice::default(),
            max_torque_nm: None,
        }
    }
}

/// Errors building an allocator (never returned by `allocate`).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum AllocError {
    /// A refused value (`allocation.thrust_weights[3]`, `thrust_limits[2]`, ...).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// clarabel refused to set up the problem (a bug: the dimensions are fixed).
    #[error("allocation: clarabel setup failed: {reason}")]
    SolverSetup {
        /// clarabel's message.
        reason: String,
    },
}

/// Counters over the life of an allocator (since `new` or `reset`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct AllocStats {
    /// Calls to `allocate`.
    pub solves: u64,
    /// Answers returned with `saturated = true`.
    pub saturated: u64,
    /// Answers from the active-set solver.
    pub active_set: u64,
    /// Answers from clarabel (by choice or as fallback).
    pub clarabel: u64,
    /// All-off fallbacks.
    pub fallback_all_off: u64,
    /// Active-set answers rejected (KKT check, certificate, degeneracy or step budget),
    /// then answered by clarabel.
    pub active_set_rejected: u64,
    /// clarabel answers replaced by their exact polished form (see
    /// [`ClarabelAllocator::set_polish`]).
    pub polished: u64,
    /// Commands scaled down by the pre-conditioning.
    pub preconditioned: u64,
    /// Sum of `solver_failures` of the returned commands.
    pub solver_failures: u64,
}

impl AllocStats {
    fn record(&mut self, cmd: &ThrustCmd) {
        self.solves += 1;
        self.saturated += u64::from(cmd.saturated);
        match cmd.path {
            AllocPath::ActiveSet => self.active_set += 1,
            AllocPath::Clarabel => self.clarabel += 1,
            AllocPath::FallbackAllOff => self.fallback_all_off += 1,
            // the shipped allocator never answers this way
            AllocPath::User => {}
        }
        self.solver_failures += u64::from(cmd.solver_failures);
    }
}

// ---------------------------------------------------------------------------------------
// Problem data shared by both solvers
// ---------------------------------------------------------------------------------------

/// Validated geometry and weights, and the derived data of the soft problem.
#[derive(Debug, Clone)]
struct Core {
    w: AllocationMatrix,
    /// `W` by rows, for dot products.
    rows: [[f64; N]; M_EQ],
    r: [f64; N],
    q: [f64; M_EQ],
    /// Nominal `T_max` (N): the scale of thrust tolerances and of the nominal box.
    tmax: f64,
    /// Current per-thruster bounds `lo_l <= T_l <= hi_l` (N), `0 <= lo_l <= hi_l <= T_max`;
    /// `[0, T_max]` unless [`Allocator::set_thrust_limits`] changed them.
    lo: [f64; N],
    hi: [f64; N],
    mu: f64,
    /// Per axis: the largest `|(W T)_i|` over the nominal box (the pre-conditioning scale;
    /// it does not shrink with changed limits).
    capacity: [f64; M_EQ],
    /// Largest capacity: the scale of wrench tolerances.
    cap_scale: f64,
    /// Soft Hessian `G = W^T Q W + mu R` (objective `1/2 T^T G T + a^T T`, `a = -W^T Q w`).
    g_soft: SMatrix<f64, N, N>,
}

impl Core {
    fn new(platform: &Platform, cfg: &AllocationConfig) -> Result<Self, AllocError> {
        let (w_lo, w_hi) = WEIGHT_RANGE;
        for (l, &v) in cfg.thrust_weights.iter().enumerate() {
            check::within(
                &format!("allocation.thrust_weights[{l}]"),
                v,
                w_lo,
                w_hi,
                "",
            )?;
        }
        for (i, &v) in cfg.wrench_weights.iter().enumerate() {
            check::within(
                &format!("allocation.wrench_weights[{i}]"),
                v,
                w_lo,
                w_hi,
                "",
            )?;
        }
        let tmax = platform.thrust_max_n;
        check::positive_at_most("platform.thrust_max_n", tmax, MAX_THRUST_N, "N")?;
        let w = platform.allocation_matrix();
        if w.iter().any(|v| !v.is_finite()) {
            return Err(ConfigError::new(
                "platform.thrusters",
                "a non-finite allocation matrix",
                "finite",
            )
            .into());
        }
        let mut rows = [[0.0; N]; M_EQ];
        let mut capacity = [0.0; M_EQ];
        for i in 0..M_EQ {
            let (mut pos, mut neg) = (0.0, 0.0);
            for l in 0..N {
                rows[i][l] = w[(i, l)];
                pos += w[(i, l)].max(0.0);
                neg += (-w[(i, l)]).max(0.0);
            }
            capacity[i] = tmax * f64::max(pos, neg);
        }
        let cap_scale = capacity.iter().fold(0.0_f64, |a, &b| a.max(b));
        if cap_scale <= 0.0 {
            return Err(ConfigError::new(
                "platform.thrusters",
                "an all-zero allocation matrix",
                "able to produce some wrench",
            )
            .into());
        }
        let qm = SMatrix::<f64, M_EQ, M_EQ>::from_diagonal(&cfg.wrench_weights.into());
        let rm = SMatrix::<f64, N, N>::from_diagonal(&cfg.thrust_weights.into());
        let wtqw = w.transpose() * qm * w;
        let mu = SOFT_EFFORT_WEIGHT_REL * wtqw.trace() / rm.trace();
        let g_soft = wtqw + rm * mu;
        Ok(Self {
            w,
            rows,
            r: cfg.thrust_weights,
            q: cfg.wrench_weights,
            tmax,
            lo: [0.0; N],
            hi: [tmax; N],
            mu,
            capacity,
            cap_scale,
            g_soft,
        })
    }

    /// `W T`.
    fn wrench(&self, t: &[f64; N]) -> [f64; M_EQ] {
        let mut out = [0.0; M_EQ];
        for (o, row) in out.iter_mut().zip(&self.rows) {
            *o = dot(row, t);
        }
        out
    }

    /// Non-finite command: `None`. Absurd command: scaled down uniformly (and `true`).
    fn precondition(&self, w: &Vec3) -> Option<([f64; M_EQ], bool)> {
        let w = [w[0], w[1], w[2]];
        if w.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut ratio = 0.0_f64;
        for i in 0..M_EQ {
            if self.capacity[i] > 0.0 {
                ratio = ratio.max(w[i].abs() / (MAX_COMMAND_OVER_CAPACITY * self.capacity[i]));
            }
        }
        if ratio > 1.0 {
            Some((w.map(|v| v / ratio), true))
        } else {
            Some((w, false))
        }
    }

    fn command(
        &self,
        thrust_n: [f64; N],
        saturated: bool,
        path: AllocPath,
        failures: u32,
    ) -> ThrustCmd {
        let achieved = self.wrench(&thrust_n);
        ThrustCmd {
            thrust_n,
            wrench_achieved_in_body: Vec3::new(achieved[0], achieved[1], achieved[2]),
            saturated,
            path,
            solver_failures: failures,
        }
    }

    /// The fallback: every thruster at its lower bound (all off, unless a limit fixes a
    /// thruster above zero, e.g. a stuck-open valve allocation was told of).
    fn all_off(&self, failures: u32) -> ThrustCmd {
        self.command(self.lo, false, AllocPath::FallbackAllOff, failures)
    }

    /// Whether thruster `l` is fixed (`lo_l = hi_l`): a constant, never a free variable.
    fn fixed(&self, l: usize) -> bool {
        self.lo[l] == self.hi[l]
    }

    /// `max over lo_l <= T_l <= hi_l of c T_l`: thruster `l`'s term of the support of the
    /// zonotope `W [lo, hi]` along a direction with `c = w_l^T y`.
    fn support_term(&self, l: usize, c: f64) -> f64 {
        (c * self.lo[l]).max(c * self.hi[l])
    }

    /// Validates and installs new per-thruster bounds (see [`Allocator::set_thrust_limits`]).
    fn set_limits(&mut self, limits: &[(f64, f64); N]) -> Result<(), AllocError> {
        for (l, &(lo, hi)) in limits.iter().enumerate() {
            let bad = |v: f64, what: String| -> AllocError {
                ConfigError::number(format!("thrust_limits[{l}]"), v, what).into()
            };
            if !(lo.is_finite() && (0.0..=self.tmax).contains(&lo)) {
                return Err(bad(
                    lo,
                    format!("a lower bound in [0, T_max = {}]", self.tmax),
                ));
            }
            if !(hi.is_finite() && (lo..=self.tmax).contains(&hi)) {
                return Err(bad(
                    hi,
                    format!(
                        "an upper bound in [lower bound {lo}, T_max = {}]",
                        self.tmax
                    ),
                ));
            }
        }
        for l in 0..N {
            (self.lo[l], self.hi[l]) = limits[l];
        }
        Ok(())
    }

    /// Clamp into the box; `None` if any entry is not finite.
    fn clamp_box(&self, x: &[f64]) -> Option<[f64; N]> {
        if x.len() != N || x.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let mut t = [0.0; N];
        for l in 0..N {
            t[l] = x[l].clamp(self.lo[l], self.hi[l]);
        }
        Some(t)
    }

    /// The problem restricted to an active set (`lo`: at its lower bound `lo_l`, `hi`: at
    /// its upper bound `hi_l`, the rest free), solved in closed form by the push-through
    /// identity (a 3 x 3 solve): `T_F = R_F^-1 W_F^T lambda`,
    /// `(W_F R_F^-1 W_F^T + c Q^-1) lambda = w - W_U T_U`, `c = 0` for the equality problem,
    /// `c = mu` for the soft one. The free thrusts are returned unclamped. `None` when the
    /// 3 x 3 matrix is not positive definite.
    fn solve_on_set(
        &self,
        lo: &[bool; N],
        hi: &[bool; N],
        c: f64,
        w: &[f64; M_EQ],
    ) -> Option<([f64; N], [f64; M_EQ])> {
        let mut m = nalgebra::Matrix3::<f64>::zeros();
        let mut rhs = nalgebra::Vector3::new(w[0], w[1], w[2]);
        for l in 0..N {
            let wl = nalgebra::Vector3::new(self.rows[0][l], self.rows[1][l], self.rows[2][l]);
            if hi[l] {
                rhs -= wl * self.hi[l];
            } else if lo[l] {
                if self.lo[l] != 0.0 {
                    rhs -= wl * self.lo[l];
                }
            } else {
                m += wl * wl.transpose() / self.r[l];
            }
        }
        for i in 0..M_EQ {
            m[(i, i)] += c / self.q[i];
        }
        let lambda = m.cholesky()?.solve(&rhs);
        let lambda = [lambda[0], lambda[1], lambda[2]];
        let mut t = [0.0; N];
        for l in 0..N {
            t[l] = if hi[l] {
                self.hi[l]
            } else if lo[l] {
                self.lo[l]
            } else {
                self.col_dot(l, &lambda) / self.r[l]
            };
        }
        Some((t, lambda))
    }

    /// `w_l^T y` for column `l` of `W`.
    fn col_dot(&self, l: usize, y: &[f64; M_EQ]) -> f64 {
        self.rows[0][l] * y[0] + self.rows[1][l] * y[1] + self.rows[2][l] * y[2]
    }

    /// Gradient of the soft objective `1/2 T^T G T + a^T T`, `a = -W^T Q w`, and its scale
    /// `|a|_inf + |G|_max T_max` for tolerances.
    fn soft_gradient(&self, t: &[f64; N], w: &[f64; M_EQ]) -> ([f64; N], f64) {
        let qw = [0, 1, 2].map(|i| self.q[i] * w[i]);
        let mut g = [0.0; N];
        let mut a_max = 0.0_f64;
        for l in 0..N {
            let a = -self.col_dot(l, &qw);
            a_max = a_max.max(a.abs());
            g[l] = a + (0..N).map(|k| self.g_soft[(l, k)] * t[k]).sum::<f64>();
        }
        (g, a_max + self.g_soft.abs().max() * self.tmax)
    }

    /// KKT conditions of the equality problem at `(T, lambda)`, `T` in the box:
    /// `|W T - w|_inf <= 0.1 tol c` and `|T_l - clamp(w_l^T lambda / R_l, lo_l, hi_l)| <= tol T_max`
    /// (stationarity, dual sign and complementarity at once, `R` diagonal), `tol = KKT_TOL_REL`.
    fn kkt_hard(&self, t: &[f64; N], lambda: &[f64; M_EQ], w: &[f64; M_EQ]) -> bool {
        let tol = KKT_TOL_REL;
        self.residual_inf(t, w) <= 0.1 * tol * self.cap_scale
            && (0..N).all(|l| {
                let s = (self.col_dot(l, lambda) / self.r[l]).clamp(self.lo[l], self.hi[l]);
                (self.lo[l]..=self.hi[l]).contains(&t[l]) && (t[l] - s).abs() <= tol * self.tmax
            })
    }

    /// KKT conditions of the soft problem, `T` in the box: with `g` its gradient,
    /// `|g_l| <= tol s` where `lo_l < T_l < hi_l`, `g_l >= -tol s` at `lo_l`, `g_l <= tol s`
    /// at `hi_l`, any `g_l` for a fixed thruster (`lo_l = hi_l = T_l`).
    fn kkt_soft(&self, t: &[f64; N], w: &[f64; M_EQ]) -> bool {
        let (g, scale) = self.soft_gradient(t, w);
        let tol = KKT_TOL_REL * scale;
        (0..N).all(|l| {
            if self.fixed(l) {
                t[l] == self.lo[l]
            } else if t[l] == self.lo[l] {
                g[l] >= -tol
            } else if t[l] == self.hi[l] {
                g[l] <= tol
            } else {
                (self.lo[l]..self.hi[l]).contains(&t[l]) && g[l].abs() <= tol
            }
        })
    }

    /// Signed distance (in wrench units, along `y / |y|`) by which the command lies beyond
    /// the supporting plane of the zonotope `W [lo, hi]` with outer normal `y`:
    /// `(y^T w - sum_l max(lo_l w_l^T y, hi_l w_l^T y)) / |y|` (with the nominal box,
    /// `T_max sum_l max(0, w_l^T y)`). Positive: a Farkas certificate that
    /// `W T = w` has no solution in the box. Greater than `-d`: the command is outside or
    /// within `d` of the zonotope's boundary (the plane supports the zonotope).
    fn infeasibility_margin(&self, y: &[f64; M_EQ], w: &[f64; M_EQ]) -> f64 {
        let y_norm = (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt();
        let support: f64 = (0..N)
            .map(|l| self.support_term(l, self.col_dot(l, y)))
            .sum();
        let margin = (y[0] * w[0] + y[1] * w[1] + y[2] * w[2] - support) / y_norm;
        if margin.is_finite() {
            margin
        } else {
            f64::NEG_INFINITY
        }
    }

    /// The residual direction `y = Q (w - W T)` of a best-achievable answer `T`.
    fn residual_direction(&self, t: &[f64; N], w: &[f64; M_EQ]) -> [f64; M_EQ] {
        let achieved = self.wrench(t);
        [0, 1, 2].map(|i| self.q[i] * (w[i] - achieved[i]))
    }

    /// Exact answer from a guess of the active set (`lo`, `hi`): closed-form solves on the
    /// set, with at most [`POLISH_MAX_ROUNDS`] primal-dual corrections (free thrusts outside
    /// the box join their bound; bound thrusts whose multiplier has the wrong sign are
    /// freed). Returns only an answer that passes the KKT check.
    fn polish(
        &self,
        mut lo: [bool; N],
        mut hi: [bool; N],
        soft: bool,
        w: &[f64; M_EQ],
    ) -> Option<[f64; N]> {
        let tmax = self.tmax;
        let tol_b = box_tol(tmax);
        let c = if soft { self.mu } else { 0.0 };
        // A fixed thruster is a constant: always at its (single) bound, never freed.
        for l in 0..N {
            if self.fixed(l) {
                (lo[l], hi[l]) = (true, false);
            }
        }
        for _ in 0..POLISH_MAX_ROUNDS {
            let (raw, lambda) = self.solve_on_set(&lo, &hi, c, w)?;
            let mut changed = false;
            // The equality problem frees first: a bound thruster whose multiplier pulls it
            // off its bound is freed before any free thruster joins a bound (joins can leave
            // fewer than three free columns, where the closed form has no answer).
            if !soft {
                let tol = KKT_TOL_REL * tmax;
                for l in 0..N {
                    let s = self.col_dot(l, &lambda) / self.r[l];
                    if !self.fixed(l)
                        && ((lo[l] && s > self.lo[l] + tol) || (hi[l] && s < self.hi[l] - tol))
                    {
                        (lo[l], hi[l], changed) = (false, false, true);
                    }
                }
                if changed {
                    continue;
                }
            }
            // Then the free thruster farthest outside the box joins its bound, one a round
            // (joining every one outside at once can also leave too few free columns).
            let mut worst = (tol_b, usize::MAX);
            for l in 0..N {
                if !lo[l] && !hi[l] {
                    let out = (self.lo[l] - raw[l]).max(raw[l] - self.hi[l]);
                    if out > worst.0 {
                        worst = (out, l);
                    }
                }
            }
            let l = worst.1;
            if l < N {
                if raw[l] < self.lo[l] {
                    lo[l] = true;
                } else {
                    hi[l] = true;
                }
                continue;
            }
            let mut t = [0.0; N];
            for l in 0..N {
                t[l] = raw[l].clamp(self.lo[l], self.hi[l]);
            }
            if soft {
                let (g, scale) = self.soft_gradient(&t, w);
                let tol = KKT_TOL_REL * scale;
                for l in 0..N {
                    if !self.fixed(l) && ((lo[l] && g[l] < -tol) || (hi[l] && g[l] > tol)) {
                        (lo[l], hi[l], changed) = (false, false, true);
                    }
                }
                if changed {
                    continue;
                }
            }
            let ok = if soft {
                self.kkt_soft(&t, w)
            } else {
                self.kkt_hard(&t, &lambda, w)
            };
            return ok.then_some(t);
        }
        None
    }

    /// `max_i |(W T)_i - w_i|`.
    fn residual_inf(&self, t: &[f64; N], w: &[f64; M_EQ]) -> f64 {
        let a = self.wrench(t);
        (0..M_EQ).fold(0.0_f64, |m, i| m.max((a[i] - w[i]).abs()))
    }
}

#[inline]
fn dot(a: &[f64; N], b: &[f64; N]) -> f64 {
    let mut s = 0.0;
    for l in 0..N {
        s += a[l] * b[l];
    }
    s
}

// ---------------------------------------------------------------------------------------
// Reference: clarabel
// ---------------------------------------------------------------------------------------

/// The reference allocator: clarabel 0.11 for every solve (the equality QP, then on
/// `PrimalInfeasible` the soft QP). Same interface as [`Allocator`]; about 60 us a solve.
pub struct ClarabelAllocator {
    core: Core,
    hard: DefaultSolver<f64>,
    soft: DefaultSolver<f64>,
    /// `b` of the equality problem: `[w; hi; -lo]` (nominally `[w; T_max x 8; 0 x 8]`;
    /// fixed thrusters see `build_clarabel`).
    b_hard: Vec<f64>,
    /// `b` of the soft problem: `[hi; -lo]` (and the fixed thrusters, see `build_clarabel`).
    b_soft: Vec<f64>,
    /// `q` of the soft problem: `-W^T Q w`.
    q_soft: Vec<f64>,
    stats: AllocStats,
    polish: bool,
}

/// Dense to CSC, keeping the entries `keep(row, col)` accepts (zeros included, so that
/// clarabel never sees a structure that depends on the values).
fn csc(
    m: usize,
    n: usize,
    value: impl Fn(usize, usize) -> f64,
    keep: impl Fn(usize, usize) -> bool,
) -> CscMatrix<f64> {
    let mut colptr = vec![0];
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    for c in 0..n {
        for r in 0..m {
            if keep(r, c) {
                rowval.push(r);
                nzval.push(value(r, c));
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

fn clarabel_settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(100)
        // Tighter than the defaults (1e-8): the soft problem's effort term is ~1e-6 of
        // its residual term, and the reference is compared to the exact solver.
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .tol_ktratio(1e-9)
        .build()
        .expect("clarabel settings are valid")
}

/// Both clarabel problems for the bounds of `core`.
///
/// Equality problem: `min 1/2 T^T R T`, `[W; I; -I; E] T + s = [w; hi; -lo; c]`,
/// `s in {0}^3 x R+^16 x {0}^n_f`; soft problem: `min 1/2 T^T G T - (W^T Q w)^T T`,
/// `[I; -I; E] T + s = [hi; -lo; c]`, `s in R+^16 x {0}^n_f`. `E` picks the `n_f` fixed
/// thrusters (`lo_l = hi_l = c_l`): an interior-point method needs a strictly feasible
/// point, which two inequalities `c <= T_l <= c` do not have, so a fixed thruster is an
/// equality row and its two inequality rows are relaxed to `c_l -/+ T_max` (never active).
/// With the nominal box there are no fixed thrusters and the problems are
/// `[W; I; -I] T + s = [w; T_max; 0]` and `[I; -I] T + s = [T_max; 0]`.
#[allow(clippy::type_complexity)]
fn build_clarabel(
    core: &Core,
) -> Result<(DefaultSolver<f64>, DefaultSolver<f64>, Vec<f64>, Vec<f64>), AllocError> {
    let setup = |e: clarabel::solver::SolverError| AllocError::SolverSetup {
        reason: e.to_string(),
    };
    let fixed: Vec<usize> = (0..N).filter(|&l| core.fixed(l)).collect();
    let n_f = fixed.len();
    // Inequality right-hand sides `[hi; -lo]`, relaxed for fixed thrusters.
    let mut b_box = vec![0.0; 2 * N];
    for l in 0..N {
        if core.fixed(l) {
            b_box[l] = core.lo[l] + core.tmax;
            b_box[N + l] = core.tmax - core.lo[l];
        } else {
            b_box[l] = core.hi[l];
            b_box[N + l] = 0.0 - core.lo[l];
        }
    }
    let is_fixed_row = |r: usize, first: usize, c: usize| r >= first && fixed[r - first] == c;

    let p_hard = csc(N, N, |r, _| core.r[r], |r, c| r == c);
    let a_hard = csc(
        N_CON + n_f,
        N,
        |r, c| {
            if r < M_EQ {
                core.rows[r][c]
            } else if !(M_EQ + N..N_CON).contains(&r) {
                1.0
            } else {
                -1.0
            }
        },
        |r, c| r < M_EQ || r == M_EQ + c || r == M_EQ + N + c || is_fixed_row(r, N_CON, c),
    );
    let mut b_hard = vec![0.0; N_CON + n_f];
    b_hard[M_EQ..N_CON].copy_from_slice(&b_box);
    for (k, &l) in fixed.iter().enumerate() {
        b_hard[N_CON + k] = core.lo[l];
    }
    let mut cones_hard = vec![
        SupportedConeT::ZeroConeT(M_EQ),
        SupportedConeT::NonnegativeConeT(2 * N),
    ];
    let p_soft = csc(N, N, |r, c| core.g_soft[(r, c)], |r, c| r <= c);
    let a_soft = csc(
        2 * N + n_f,
        N,
        |r, _| if (N..2 * N).contains(&r) { -1.0 } else { 1.0 },
        |r, c| r == c || r == N + c || is_fixed_row(r, 2 * N, c),
    );
    let mut b_soft = b_box;
    b_soft.extend(fixed.iter().map(|&l| core.lo[l]));
    let mut cones_soft = vec![SupportedConeT::NonnegativeConeT(2 * N)];
    if n_f > 0 {
        cones_hard.push(SupportedConeT::ZeroConeT(n_f));
        cones_soft.push(SupportedConeT::ZeroConeT(n_f));
    }
    let hard = DefaultSolver::new(
        &p_hard,
        &[0.0; N],
        &a_hard,
        &b_hard,
        &cones_hard,
        clarabel_settings(),
    )
    .map_err(setup)?;
    let soft = DefaultSolver::new(
        &p_soft,
        &[0.0; N],
        &a_soft,
        &b_soft,
        &cones_soft,
        clarabel_settings(),
    )
    .map_err(setup)?;
    if !hard.is_data_update_allowed() || !soft.is_data_update_allowed() {
        return Err(AllocError::SolverSetup {
            reason: "in-place data updates refused".into(),
        });
    }
    Ok((hard, soft, b_hard, b_soft))
}

impl ClarabelAllocator {
    /// Validates `cfg` (every weight finite and > 0) and builds both clarabel problems.
    pub fn new(platform: &Platform, cfg: &AllocationConfig) -> Result<Self, AllocError> {
        Self::from_core(Core::new(platform, cfg)?)
    }

    fn from_core(core: Core) -> Result<Self, AllocError> {
        let (hard, soft, b_hard, b_soft) = build_clarabel(&core)?;
        Ok(Self {
            core,
            hard,
            soft,
            b_hard,
            b_soft,
            q_soft: vec![0.0; N],
            stats: AllocStats::default(),
            polish: true,
        })
    }

    /// Never fails: infeasible commands give the best achievable wrench; solver failures
    /// are counted in the returned command and give all thrusters off.
    pub fn allocate(&mut self, wrench_in_body: &Vec3) -> ThrustCmd {
        let cmd = match self.core.precondition(wrench_in_body) {
            None => self.core.all_off(1),
            Some((w, scaled)) => {
                self.stats.preconditioned += u64::from(scaled);
                self.solve(&w)
            }
        };
        self.stats.record(&cmd);
        cmd
    }

    /// Counters since `new` or `reset`.
    pub fn stats(&self) -> AllocStats {
        self.stats
    }

    /// Clears the counters and restores the nominal limits `[0, T_max]`.
    pub fn reset(&mut self) {
        self.stats = AllocStats::default();
        let nominal = [(0.0, self.core.tmax); N];
        if self.thrust_limits() != nominal {
            self.set_thrust_limits(&nominal)
                .expect("the nominal limits are valid");
        }
    }

    /// Turns polishing of clarabel's answers on (the default) or off (raw interior-point
    /// answers, for comparisons).
    pub fn set_polish(&mut self, on: bool) {
        self.polish = on;
    }

    /// clarabel's (clamped) answer `t`, polished when that is on and succeeds: the active
    /// set is read off clarabel's solution ([`active_set_guess`]) and `Core::polish`
    /// re-solves it exactly, accepting only a KKT-checked answer.
    fn polished(&mut self, t: [f64; N], soft: bool, w: &[f64; M_EQ]) -> [f64; N] {
        if !self.polish {
            return t;
        }
        let (lo, hi) = if soft {
            active_set_guess(
                &self.soft.solution.z,
                &self.soft.solution.s,
                SOFT_BOUND_ROWS,
            )
        } else {
            active_set_guess(
                &self.hard.solution.z,
                &self.hard.solution.s,
                HARD_BOUND_ROWS,
            )
        };
        match self.core.polish(lo, hi, soft, w) {
            Some(p) => {
                self.stats.polished += 1;
                p
            }
            None => t,
        }
    }

    /// Both phases on an already pre-conditioned (finite) wrench.
    fn solve(&mut self, w: &[f64; M_EQ]) -> ThrustCmd {
        self.b_hard[..M_EQ].copy_from_slice(w);
        let hard_status = match self.hard.update_b(&self.b_hard) {
            Ok(()) => {
                self.hard.solve();
                self.hard.solution.status
            }
            Err(_) => SolverStatus::NumericalError,
        };
        let answer = self.core.clamp_box(&self.hard.solution.x);
        let (answer, mut failures) = phase_outcome(hard_status, answer, true);
        if let Some(t) = answer {
            let t = self.polished(t, false, w);
            return self.core.command(t, false, AllocPath::Clarabel, failures);
        }
        let core = &self.core;
        for l in 0..N {
            self.q_soft[l] = -(0..M_EQ)
                .map(|i| core.rows[i][l] * core.q[i] * w[i])
                .sum::<f64>();
        }
        let soft_status = match self.soft.update_q(&self.q_soft) {
            Ok(()) => {
                self.soft.solve();
                self.soft.solution.status
            }
            Err(_) => SolverStatus::NumericalError,
        };
        let answer = self.core.clamp_box(&self.soft.solution.x);
        let (answer, soft_failures) = phase_outcome(soft_status, answer, false);
        failures += soft_failures;
        match answer {
            Some(t) => {
                let t = self.polished(t, true, w);
                let core = &self.core;
                let saturated =
                    soft_answer_saturated(hard_status, core.residual_inf(&t, w), core.cap_scale);
                core.command(t, saturated, AllocPath::Clarabel, failures)
            }
            None => self.core.all_off(failures),
        }
    }
}

/// Where the bound rows of clarabel's cones start, upper then lower (eight each): hard
/// problem `[equality 3, upper 8, lower 8]`, soft problem `[upper 8, lower 8]`.
const HARD_BOUND_ROWS: (usize, usize) = (M_EQ, M_EQ + N);
const SOFT_BOUND_ROWS: (usize, usize) = (0, N);

/// The active set `(lo, hi)` read off a conic solution with duals `z` and slacks `s`: a
/// bound is active where the dual of its row exceeds the row's slack (upper bounds in rows
/// `rows.0 ..`, lower ones in `rows.1 ..`). At a converged interior point complementarity
/// (`z s ~ 0` per row) lets at most one bound of a thruster with `lo < hi` pass, since
/// their slacks add up to `hi - lo`; where both do (a fixed thruster, or an answer that
/// did not converge) `Core::polish` pins the fixed one and checks the rest.
fn active_set_guess(z: &[f64], s: &[f64], rows: (usize, usize)) -> ([bool; N], [bool; N]) {
    let mut lo = [false; N];
    let mut hi = [false; N];
    for l in 0..N {
        hi[l] = z[rows.0 + l] > s[rows.0 + l];
        lo[l] = z[rows.1 + l] > s[rows.1 + l];
    }
    (lo, hi)
}

/// What one clarabel phase gives the allocation: its answer (clamped into the box, `None`
/// when not finite) if the status allows using it, and the failures it counts, at most one:
/// `Solved` with a finite answer counts none; `AlmostSolved` is used and counted; an
/// unusable answer or any other status is counted, except `PrimalInfeasible` of the
/// equality phase (`infeasible_expected`), the expected sign of saturation.
fn phase_outcome(
    status: SolverStatus,
    answer: Option<[f64; N]>,
    infeasible_expected: bool,
) -> (Option<[f64; N]>, u32) {
    match status {
        SolverStatus::Solved => (answer, u32::from(answer.is_none())),
        SolverStatus::AlmostSolved => (answer, 1),
        SolverStatus::PrimalInfeasible if infeasible_expected => (None, 0),
        _ => (None, 1),
    }
}

/// Whether a command whose largest infeasibility margin is `margin` (wrench units, see
/// `Core::infeasibility_margin`) is outside the zonotope or on its edge: beyond the
/// supporting plane, or less than `KKT_TOL_REL c` short of it (`c` the largest axis
/// capacity), where the equality and soft problems give the same answer to `O(mu)`.
fn outside_or_on_edge(margin: f64, cap_scale: f64) -> bool {
    margin > -KKT_TOL_REL * cap_scale
}

/// Whether the soft phase's answer counts as saturated: always after an equality phase
/// that found (or almost found) the command infeasible; after an equality phase that
/// failed otherwise, only if the answer misses the command by more than `1e-6` of the
/// largest axis capacity (`residual_inf_n`: `max_i |(W T)_i - w_i|`).
fn soft_answer_saturated(hard_status: SolverStatus, residual_inf_n: f64, cap_scale: f64) -> bool {
    matches!(
        hard_status,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible
    ) || residual_inf_n > 1e-6 * cap_scale
}

// ---------------------------------------------------------------------------------------
// Fast path: dual active-set (Goldfarb-Idnani) on the stack
// ---------------------------------------------------------------------------------------

/// How a Goldfarb-Idnani run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum GiOutcome {
    /// No bound violated: optimal.
    Optimal,
    /// A violated bound can be met neither by a primal step nor by dropping a bound.
    Infeasible,
    /// A (nearly) dependent constraint normal: let the reference decide.
    Degenerate,
    /// Step budget exhausted.
    StepCap,
}

/// `min 1/2 x^T G x + a^T x  s.t.  rows x = rhs (first n_eq rows), lo <= x <= hi`, for a
/// fixed positive definite `G` (given by `j0 = L^-T`, `G = L L^T`).
#[derive(Debug, Clone)]
struct GiProblem {
    j0: [[f64; N]; N],
    n_eq: usize,
    rows: [[f64; N]; M_EQ],
    /// Nominal `T_max`: the scale of the violation tolerance.
    tmax: f64,
    lo: [f64; N],
    hi: [f64; N],
}

/// Working state of one run (all fixed-size, on the stack).
struct Gi {
    x: [f64; N],
    /// `J = L^-T Q`, `j[i][k]` row `i`, column `k`.
    j: [[f64; N]; N],
    /// Upper-triangular `R` (`r[row][col]`), `q x q` in use.
    r: [[f64; N]; N],
    /// Active constraint ids, equalities first.
    act: [usize; N],
    /// Multipliers of the active constraints.
    u: [f64; N],
    q: usize,
    active: [bool; N_CON],
    steps: usize,
    /// On `Infeasible`: the dual direction of the equality rows, a Farkas certificate.
    farkas: [f64; M_EQ],
}

/// Constraint ids: `0..3` equality rows, `3 + l` is `T_l >= 0`, `3 + 8 + l` is `-T_l >= -T_max`.
const LO: usize = M_EQ;
const HI: usize = M_EQ + N;

/// How far outside `[lo, hi]` a thrust may lie before it counts as beyond its bound, for a
/// largest thrust `tmax`: `1e-12 tmax`, in `Gi::run` (which bound to add) and in
/// `Core::polish` (which free thruster joins its bound).
fn box_tol(tmax: f64) -> f64 {
    1e-12 * tmax
}

/// Squared-norm ratio below which a constraint normal counts as dependent on the active ones.
const DEPENDENT_RATIO: f64 = 1e-24;

/// Whether a constraint's normal is dependent on the active ones: `d2`, the squared norm of
/// its part outside their span, is at most [`DEPENDENT_RATIO`] times `dd`, its whole
/// squared norm (an angle below 1e-12 rad), or not a number.
fn dependent(d2: f64, dd: f64) -> bool {
    d2 <= DEPENDENT_RATIO * dd || d2.is_nan()
}

impl Gi {
    fn new(p: &GiProblem, x0: &[f64; N]) -> Self {
        Self {
            x: *x0,
            j: p.j0,
            r: [[0.0; N]; N],
            act: [0; N],
            u: [0.0; N],
            q: 0,
            active: [false; N_CON],
            steps: 0,
            farkas: [0.0; M_EQ],
        }
    }

    /// `d = J^T n_c`.
    fn d_of(&self, p: &GiProblem, c: usize) -> [f64; N] {
        let mut d = [0.0; N];
        if c < LO {
            let n = &p.rows[c];
            for (i, ni) in n.iter().enumerate() {
                if *ni != 0.0 {
                    for k in 0..N {
                        d[k] += self.j[i][k] * ni;
                    }
                }
            }
        } else if c < HI {
            d = self.j[c - LO];
        } else {
            let row = &self.j[c - HI];
            for k in 0..N {
                d[k] = -row[k];
            }
        }
        d
    }

    /// `n_c^T x - b_c`.
    fn slack(&self, p: &GiProblem, c: usize, rhs: &[f64; M_EQ]) -> f64 {
        if c < LO {
            dot(&p.rows[c], &self.x) - rhs[c]
        } else if c < HI {
            self.x[c - LO] - p.lo[c - LO]
        } else {
            p.hi[c - HI] - self.x[c - HI]
        }
    }

    /// Primal direction `z = J2 d2`, dual direction `r = R^-1 d1`, and `|d2|^2`, `|d|^2`.
    fn directions(&self, d: &[f64; N]) -> ([f64; N], [f64; N], f64, f64) {
        let q = self.q;
        let mut z = [0.0; N];
        let mut d2 = 0.0;
        let mut dd = 0.0;
        for k in 0..N {
            dd += d[k] * d[k];
            if k >= q {
                d2 += d[k] * d[k];
                for i in 0..N {
                    z[i] += self.j[i][k] * d[k];
                }
            }
        }
        let mut r = [0.0; N];
        for k in (0..q).rev() {
            let mut s = d[k];
            for m in k + 1..q {
                s -= self.r[k][m] * r[m];
            }
            r[k] = s / self.r[k][k];
        }
        (z, r, d2, dd)
    }

    /// Adds constraint `c` with `d = J^T n_c` (Givens rotations zero `d[q+1..]`).
    fn add(&mut self, c: usize, mut d: [f64; N], u_new: f64) {
        let q = self.q;
        for jj in (q + 1..N).rev() {
            let (a, b) = (d[jj - 1], d[jj]);
            if b == 0.0 {
                continue;
            }
            let h = (a * a + b * b).sqrt();
            let (cs, sn) = (a / h, b / h);
            d[jj - 1] = h;
            d[jj] = 0.0;
            for row in self.j.iter_mut() {
                let (x1, x2) = (row[jj - 1], row[jj]);
                row[jj - 1] = cs * x1 + sn * x2;
                row[jj] = -sn * x1 + cs * x2;
            }
        }
        for i in 0..=q {
            self.r[i][q] = d[i];
        }
        self.act[q] = c;
        self.u[q] = u_new;
        self.active[c] = true;
        self.q += 1;
    }

    /// Removes the active constraint at position `k` and restores `R` to triangular form.
    fn drop_at(&mut self, k: usize) {
        let q_old = self.q;
        self.active[self.act[k]] = false;
        for col in k..q_old - 1 {
            for row in 0..q_old {
                self.r[row][col] = self.r[row][col + 1];
            }
            self.act[col] = self.act[col + 1];
            self.u[col] = self.u[col + 1];
        }
        for row in 0..q_old {
            self.r[row][q_old - 1] = 0.0;
        }
        self.u[q_old - 1] = 0.0;
        self.q -= 1;
        let q = self.q;
        for jj in k..q {
            let (a, b) = (self.r[jj][jj], self.r[jj + 1][jj]);
            if b == 0.0 {
                continue;
            }
            let h = (a * a + b * b).sqrt();
            let (cs, sn) = (a / h, b / h);
            self.r[jj][jj] = h;
            self.r[jj + 1][jj] = 0.0;
            for col in jj + 1..q {
                let (x1, x2) = (self.r[jj][col], self.r[jj + 1][col]);
                self.r[jj][col] = cs * x1 + sn * x2;
                self.r[jj + 1][col] = -sn * x1 + cs * x2;
            }
            for row in self.j.iter_mut() {
                let (x1, x2) = (row[jj], row[jj + 1]);
                row[jj] = cs * x1 + sn * x2;
                row[jj + 1] = -sn * x1 + cs * x2;
            }
        }
    }

    /// Runs the method from the unconstrained minimum `x0` (already in `self.x`). On
    /// `Optimal` no bound is violated by more than `1e-12 T_max` (the threshold for adding
    /// one), so the answer needs no box check.
    fn run(&mut self, p: &GiProblem, rhs: &[f64; M_EQ]) -> GiOutcome {
        // Equalities: full steps, multipliers unrestricted.
        for c in 0..p.n_eq {
            let d = self.d_of(p, c);
            let (z, r, d2, dd) = self.directions(&d);
            if dependent(d2, dd) {
                return GiOutcome::Degenerate;
            }
            let t = -self.slack(p, c, rhs) / d2;
            for i in 0..N {
                self.x[i] += t * z[i];
            }
            for k in 0..self.q {
                self.u[k] -= t * r[k];
            }
            self.add(c, d, t);
        }
        let tol_viol = box_tol(p.tmax);
        loop {
            // Most violated bound (ties: lowest id, so the run is deterministic).
            let mut worst = -tol_viol;
            let mut cp = usize::MAX;
            for c in LO..N_CON {
                if !self.active[c] {
                    let s = self.slack(p, c, rhs);
                    if s < worst {
                        worst = s;
                        cp = c;
                    }
                }
            }
            if cp == usize::MAX {
                return GiOutcome::Optimal;
            }
            let mut s_p = worst;
            let mut u_plus = 0.0;
            loop {
                self.steps += 1;
                if self.steps > ACTIVE_SET_MAX_STEPS {
                    return GiOutcome::StepCap;
                }
                let d = self.d_of(p, cp);
                let (z, r, d2, dd) = self.directions(&d);
                // Partial (dual) step: the first active bound whose multiplier reaches zero.
                let mut t1 = f64::INFINITY;
                let mut kdrop = usize::MAX;
                for k in p.n_eq..self.q {
                    if r[k] > 0.0 {
                        let tk = self.u[k] / r[k];
                        if tk < t1 {
                            t1 = tk;
                            kdrop = k;
                        }
                    }
                }
                // Full (primal) step: makes the violated bound active.
                let t2 = if dependent(d2, dd) {
                    f64::INFINITY
                } else {
                    -s_p / d2
                };
                let t = t1.min(t2);
                if t == f64::INFINITY {
                    // n_p = N_A r with r <= 0 on the active bounds: y = -r_E is a Farkas
                    // direction for the equality rows (see `Core::certifies_infeasible`).
                    for i in 0..p.n_eq {
                        self.farkas[i] = -r[i];
                    }
                    return GiOutcome::Infeasible;
                }
                if !t.is_finite() {
                    return GiOutcome::Degenerate;
                }
                for k in 0..self.q {
                    self.u[k] -= t * r[k];
                }
                u_plus += t;
                if t2.is_finite() {
                    for i in 0..N {
                        self.x[i] += t * z[i];
                    }
                }
                if t2 <= t1 {
                    self.add(cp, d, u_plus);
                    break;
                }
                // (drop_at shifts the multipliers over the dropped one)
                self.drop_at(kdrop);
                s_p = self.slack(p, cp, rhs);
            }
        }
    }

    /// `x` with the active bounds snapped exactly onto their bound and the rest clamped.
    fn thrusts(&self, p: &GiProblem) -> [f64; N] {
        let mut t = [0.0; N];
        for l in 0..N {
            t[l] = if self.active[LO + l] {
                p.lo[l]
            } else if self.active[HI + l] {
                p.hi[l]
            } else {
                self.x[l].clamp(p.lo[l], p.hi[l])
            };
        }
        t
    }

    /// The bounds the run ended with: `(at 0, at T_max)` per thruster.
    fn bound_sets(&self) -> ([bool; N], [bool; N]) {
        let mut lo = [false; N];
        let mut hi = [false; N];
        lo.copy_from_slice(&self.active[LO..HI]);
        hi.copy_from_slice(&self.active[HI..N_CON]);
        (lo, hi)
    }

    /// Largest distance of `x` outside the box.
    #[cfg(test)]
    fn box_violation(&self, p: &GiProblem) -> f64 {
        (0..N).fold(0.0_f64, |m, l| {
            m.max(p.lo[l] - self.x[l]).max(self.x[l] - p.hi[l])
        })
    }
}

/// The precomputed data of both active-set problems.
#[derive(Debug, Clone)]
struct FastSolver {
    hard: GiProblem,
    soft: GiProblem,
    /// Unconstrained soft minimiser per unit wrench: `x0 = M w`, `M = G^-1 W^T Q`.
    soft_x0_per_w: SMatrix<f64, N, M_EQ>,
    /// Unit outer normals of the zonotope's facets (cross products of pairs of columns
    /// of `W`, both signs, parallel ones once), and how many are in use.
    facets: [[f64; M_EQ]; MAX_FACETS],
    /// Support `h(n) = T_max sum_l max(0, w_l^T n)` of each facet normal.
    facet_support: [f64; MAX_FACETS],
    n_facets: usize,
}

/// Facet normals of a 3-D zonotope with 8 generators: at most 2 x C(8, 2).
const MAX_FACETS: usize = N * (N - 1);

impl FastSolver {
    /// `None` when the soft Hessian cannot be factorised (it is positive definite for any
    /// valid configuration, so this would be a bug) or `W` has rank below 3.
    fn new(core: &Core) -> Option<Self> {
        let mut j_hard = [[0.0; N]; N];
        for l in 0..N {
            j_hard[l][l] = 1.0 / core.r[l].sqrt();
        }
        let chol = core.g_soft.cholesky()?;
        let lt_inv = chol.l().transpose().try_inverse()?;
        let mut j_soft = [[0.0; N]; N];
        for i in 0..N {
            for k in 0..N {
                j_soft[i][k] = lt_inv[(i, k)];
            }
        }
        let qm = SMatrix::<f64, M_EQ, M_EQ>::from_diagonal(&core.q.into());
        let soft_x0_per_w = chol.solve(&(core.w.transpose() * qm));
        let wrw = core.w
            * SMatrix::<f64, N, N>::from_diagonal(&core.r.map(|v| 1.0 / v).into())
            * core.w.transpose();
        if wrw.determinant().abs() <= 1e-12 * wrw.norm().powi(3) {
            return None;
        }
        let mut facets = [[0.0; M_EQ]; MAX_FACETS];
        let mut n_facets = 0;
        for a in 0..N {
            for b in a + 1..N {
                let ca = nalgebra::Vector3::new(core.rows[0][a], core.rows[1][a], core.rows[2][a]);
                let cb = nalgebra::Vector3::new(core.rows[0][b], core.rows[1][b], core.rows[2][b]);
                let n = ca.cross(&cb);
                if n.norm() <= 1e-9 * ca.norm() * cb.norm() {
                    continue;
                }
                let n = n.normalize();
                let known = facets[..n_facets]
                    .iter()
                    .any(|m| (m[0] * n[0] + m[1] * n[1] + m[2] * n[2]).abs() >= 1.0 - 1e-12);
                if !known {
                    facets[n_facets] = [n[0], n[1], n[2]];
                    facets[n_facets + 1] = [-n[0], -n[1], -n[2]];
                    n_facets += 2;
                }
            }
        }
        let mut fast = Self {
            hard: GiProblem {
                j0: j_hard,
                n_eq: M_EQ,
                rows: core.rows,
                tmax: core.tmax,
                lo: core.lo,
                hi: core.hi,
            },
            soft: GiProblem {
                j0: j_soft,
                n_eq: 0,
                rows: core.rows,
                tmax: core.tmax,
                lo: core.lo,
                hi: core.hi,
            },
            soft_x0_per_w,
            facets,
            facet_support: [0.0; MAX_FACETS],
            n_facets,
        };
        fast.load_limits(core);
        Some(fast)
    }

    /// Takes the bounds of `core` (after they changed): the box of both problems and the
    /// facet supports. The facet normals stay: a thruster with `lo_l = hi_l` only removes
    /// generators, whose facets are among those of the full layout, and a supporting plane
    /// of a zonotope is valid whatever it is.
    fn load_limits(&mut self, core: &Core) {
        for p in [&mut self.hard, &mut self.soft] {
            p.lo = core.lo;
            p.hi = core.hi;
        }
        for k in 0..self.n_facets {
            let n = &self.facets[k];
            self.facet_support[k] = (0..N)
                .map(|l| core.support_term(l, core.col_dot(l, n)))
                .sum();
        }
    }

    /// The checked active-set answer, or `None` to hand over to clarabel.
    fn solve(&self, core: &Core, w: &[f64; M_EQ]) -> Option<ThrustCmd> {
        // Clearly outside the zonotope (beyond one of its facets by more than the
        // tolerance): the equality problem is infeasible, that facet's normal proves it.
        let mut best = (f64::NEG_INFINITY, 0);
        for k in 0..self.n_facets {
            let n = &self.facets[k];
            let m = n[0] * w[0] + n[1] * w[1] + n[2] * w[2] - self.facet_support[k];
            if m > best.0 {
                best = (m, k);
            }
        }
        if best.0 > KKT_TOL_REL * core.cap_scale {
            return self.solve_soft(core, w, &self.facets[best.1]);
        }
        let mut gi = Gi::new(&self.hard, &[0.0; N]);
        match gi.run(&self.hard, w) {
            // (an optimal run has every bound within 1e-12 T_max: see `Gi::run`)
            GiOutcome::Optimal => {
                let (lo, hi) = gi.bound_sets();
                let t = match core.polish(lo, hi, false, w) {
                    Some(t) => t,
                    None => {
                        let t = gi.thrusts(&self.hard);
                        if !core.kkt_hard(&t, &[gi.u[0], gi.u[1], gi.u[2]], w) {
                            return None;
                        }
                        t
                    }
                };
                Some(core.command(t, false, AllocPath::ActiveSet, 0))
            }
            GiOutcome::Infeasible => self.solve_soft(core, w, &gi.farkas),
            GiOutcome::Degenerate | GiOutcome::StepCap => None,
        }
    }

    /// The soft problem, once the equality problem was found infeasible (`farkas`: the
    /// certificate the equality run ended with).
    fn solve_soft(&self, core: &Core, w: &[f64; M_EQ], farkas: &[f64; M_EQ]) -> Option<ThrustCmd> {
        let x0v = self.soft_x0_per_w * nalgebra::Vector3::new(w[0], w[1], w[2]);
        let mut x0 = [0.0; N];
        for l in 0..N {
            x0[l] = x0v[l];
        }
        let mut gi = Gi::new(&self.soft, &x0);
        if gi.run(&self.soft, w) != GiOutcome::Optimal {
            return None;
        }
        // The soft problem's closed form exists for any set (`mu > 0`), so the exact answer
        // is polish's from the run's bounds, or none.
        let (lo, hi) = gi.bound_sets();
        let t = core.polish(lo, hi, true, w)?;
        // Accept only a command proven to be outside, or within KKT_TOL_REL c of the edge,
        // by the equality run's dual direction or by the answer's own residual direction.
        let margin = core
            .infeasibility_margin(farkas, w)
            .max(core.infeasibility_margin(&core.residual_direction(&t, w), w));
        if !outside_or_on_edge(margin, core.cap_scale) {
            return None;
        }
        Some(core.command(t, true, AllocPath::ActiveSet, 0))
    }
}

// ---------------------------------------------------------------------------------------
// The allocator the pipeline uses
// ---------------------------------------------------------------------------------------

/// The allocation stage of the pipeline, pluggable: turns the body-frame wrench the
/// controller asked for into eight thrusts. [`Allocator`] (the configured QP) is the one
/// every scenario uses; a user's type implementing this trait runs in the same pipeline
/// instead (see `slider_sim::sim::Pipeline::with_allocator`).
pub trait ThrustAllocator: Send {
    /// One tick: `wrench_in_body` `[f_x N, f_y N, tau_z N m]` in the **body frame** to a
    /// [`ThrustCmd`]: a thrust per thruster in `[lo_l, hi_l]` of the limits in use (N),
    /// the body wrench they give, whether the demand was beyond reach (`saturated`, fed
    /// back to the controller) and the solver failures met. Must not fail.
    fn allocate(&mut self, wrench_in_body: &Vec3) -> ThrustCmd;
    /// New per-thruster limits `(lo_l, hi_l)` (N) for every later tick (a fault the
    /// allocation is told of); an error leaves the limits unchanged.
    fn set_thrust_limits(&mut self, limits: &[(f64, f64); N]) -> Result<(), AllocError>;
    /// The limits before any fault, `[(0, T_max); 8]` for the shipped allocator.
    fn nominal_thrust_limits(&self) -> [(f64, f64); N];
}

impl ThrustAllocator for Allocator {
    fn allocate(&mut self, wrench_in_body: &Vec3) -> ThrustCmd {
        Allocator::allocate(self, wrench_in_body)
    }
    fn set_thrust_limits(&mut self, limits: &[(f64, f64); N]) -> Result<(), AllocError> {
        Allocator::set_thrust_limits(self, limits)
    }
    fn nominal_thrust_limits(&self) -> [(f64, f64); N] {
        Allocator::nominal_thrust_limits(self)
    }
}

/// The allocation stage: the configured solver, with clarabel always at hand.
pub struct Allocator {
    /// `None` with `SolverChoice::Clarabel` (or a layout the fast path cannot take).
    fast: Option<FastSolver>,
    reference: ClarabelAllocator,
    stats: AllocStats,
    /// `allocation.max_torque_nm`.
    max_torque_nm: Option<f64>,
}

impl Allocator {
    /// Validates `cfg` (every weight finite and > 0; errors name the key, e.g.
    /// `allocation.thrust_weights[3]`, and the value) and prepares the solvers.
    pub fn new(platform: &Platform, cfg: &AllocationConfig) -> Result<Self, AllocError> {
        if let Some(c) = cfg.max_torque_nm
            && !(c.is_finite() && c > 0.0 && c <= 10.0)
        {
            return Err(ConfigError::number(
                "allocation.max_torque_nm",
                c,
                "a torque in (0, 10] N m",
            )
            .into());
        }
        let core = Core::new(platform, cfg)?;
        let fast = match cfg.solver {
            SolverChoice::ActiveSet => FastSolver::new(&core),
            SolverChoice::Clarabel => None,
        };
        let reference = ClarabelAllocator::from_core(core)?;
        Ok(Self {
            fast,
            reference,
            stats: AllocStats::default(),
            max_torque_nm: cfg.max_torque_nm,
        })
    }

    /// Never fails: infeasible commands give the best achievable wrench; solver failures
    /// are counted in the returned command and give all thrusters off. With
    /// `max_torque_nm` the torque demand is clamped first (and the command is saturated).
    pub fn allocate(&mut self, wrench_in_body: &Vec3) -> ThrustCmd {
        let mut demand = *wrench_in_body;
        let mut capped = false;
        if let Some(c) = self.max_torque_nm
            && demand.z.abs() > c
        {
            demand.z = c.copysign(demand.z);
            capped = true;
        }
        let mut cmd = self.allocate_uncapped(&demand);
        cmd.saturated |= capped;
        self.stats.record(&cmd);
        cmd
    }

    fn allocate_uncapped(&mut self, wrench_in_body: &Vec3) -> ThrustCmd {
        match self.reference.core.precondition(wrench_in_body) {
            None => self.reference.core.all_off(1),
            Some((w, scaled)) => {
                self.stats.preconditioned += u64::from(scaled);
                let fast = self
                    .fast
                    .as_ref()
                    .and_then(|f| f.solve(&self.reference.core, &w));
                match fast {
                    Some(cmd) => cmd,
                    None => {
                        self.stats.active_set_rejected += u64::from(self.fast.is_some());
                        self.reference.solve(&w)
                    }
                }
            }
        }
    }

    /// Counters since `new` or `reset`.
    pub fn stats(&self) -> AllocStats {
        self.stats
    }

    /// Clears the counters and restores the nominal limits `[0, T_max]` (the allocator
    /// has no other state between solves).
    pub fn reset(&mut self) {
        self.stats = AllocStats::default();
        if self.thrust_limits() != self.nominal_thrust_limits() {
            let nominal = self.nominal_thrust_limits();
            self.set_thrust_limits(&nominal)
                .expect("the nominal limits are valid");
        }
    }

    /// Changes the per-thruster bounds to `lo_l <= T_l <= hi_l` (N) for every later solve,
    /// e.g. when a thruster fault becomes known: `(0, 0)` for a valve stuck closed (never
    /// commanded), `(0, f T_max)` for one degraded to a fraction `f`, `(T_max, T_max)` for
    /// one stuck open (it is then a constant the others compensate). Both solvers use the new box: the active-set path (its box, the facet
    /// supports of its feasibility test and its infeasibility certificates) and clarabel
    /// (`b` of both problems). Thrusters with `lo_l = hi_l` are constants in the closed-form
    /// polish. Requires `0 <= lo_l <= hi_l <= T_max`, all finite; otherwise nothing changes
    /// and the error names `thrust_limits[l]` and the value.
    pub fn set_thrust_limits(&mut self, limits: &[(f64, f64); N]) -> Result<(), AllocError> {
        self.reference.set_thrust_limits(limits)?;
        if let Some(fast) = self.fast.as_mut() {
            fast.load_limits(&self.reference.core);
        }
        Ok(())
    }

    /// The per-thruster bounds `(lo, hi)` (N) in use.
    pub fn thrust_limits(&self) -> [(f64, f64); N] {
        self.reference.thrust_limits()
    }

    /// `[(0, T_max); 8]`, the limits after `new`.
    pub fn nominal_thrust_limits(&self) -> [(f64, f64); N] {
        [(0.0, self.reference.core.tmax); N]
    }

    /// `mu` of the soft problem (see the module doc), `[1/N^2 per 1/N^2]`.
    pub fn soft_effort_weight(&self) -> f64 {
        self.reference.core.mu
    }

    /// Per axis, the largest `|f_x|`, `|f_y|`, `|tau_z|` the thrusters can give alone
    /// (`[N, N, N m]`); the pre-conditioning scale.
    pub fn wrench_capacity_in_body(&self) -> Vec3 {
        let c = self.reference.core.capacity;
        Vec3::new(c[0], c[1], c[2])
    }

    /// Whether the fast active-set path is in use.
    pub fn uses_active_set(&self) -> bool {
        self.fast.is_some()
    }
}

impl ClarabelAllocator {
    /// `mu` of the soft problem (see the module doc).
    pub fn soft_effort_weight(&self) -> f64 {
        self.core.mu
    }

    /// As [`Allocator::set_thrust_limits`]: the bounds `lo_l <= T_l <= hi_l` (N) of every
    /// later solve (the `b` vectors of both clarabel problems).
    /// The problems are rebuilt (fixed thrusters change their structure, see
    /// `build_clarabel`); nothing changes if the limits are refused.
    pub fn set_thrust_limits(&mut self, limits: &[(f64, f64); N]) -> Result<(), AllocError> {
        let mut core = self.core.clone();
        core.set_limits(limits)?;
        let (hard, soft, b_hard, b_soft) = build_clarabel(&core)?;
        (self.core, self.hard, self.soft, self.b_hard, self.b_soft) =
            (core, hard, soft, b_hard, b_soft);
        Ok(())
    }

    /// The per-thruster bounds `(lo, hi)` (N) in use.
    pub fn thrust_limits(&self) -> [(f64, f64); N] {
        std::array::from_fn(|l| (self.core.lo[l], self.core.hi[l]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ltu() -> (Platform, AllocationConfig) {
        (Platform::ltu_slider(), AllocationConfig::default())
    }

    #[test]
    fn pure_fx_uses_the_two_rear_thrusters() {
        let (p, cfg) = ltu();
        let mut a = Allocator::new(&p, &cfg).unwrap();
        let cmd = a.allocate(&Vec3::new(0.7, 0.0, 0.0));
        assert_eq!(cmd.path, AllocPath::ActiveSet);
        assert!(!cmd.saturated);
        for (l, &t) in cmd.thrust_n.iter().enumerate() {
            let want = if l == 2 || l == 4 { 0.35 } else { 0.0 };
            assert!((t - want).abs() < 1e-12, "T{} = {t}", l + 1);
        }
    }

    #[test]
    fn givens_updates_keep_the_factorisation() {
        // After adds and drops, N_A = L Q1 R must hold: J1 R = G^-1 N_A ... checked through
        // J^T n_c = [R col; 0] for every active constraint.
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let fast = FastSolver::new(&core).unwrap();
        let mut gi = Gi::new(&fast.soft, &[0.1; N]);
        for c in [LO + 2, HI + 5, LO + 7, HI] {
            let d = gi.d_of(&fast.soft, c);
            gi.add(c, d, 0.0);
        }
        gi.drop_at(1);
        gi.drop_at(0);
        for k in 0..gi.q {
            let d = gi.d_of(&fast.soft, gi.act[k]);
            for i in 0..N {
                let want = if i <= k { gi.r[i][k] } else { 0.0 };
                assert!(
                    (d[i] - want).abs() < 1e-12,
                    "k {k} i {i}: {} vs {want}",
                    d[i]
                );
            }
        }
    }

    /// `directions` by hand with unit weights (`J = I` before any constraint): `d2` is the
    /// part of `|d|^2` outside the active columns, `dd` all of it, `z = J2 d2`, and with
    /// one active column of `R = [r00]` the dual direction is `d0 / r00`.
    #[test]
    fn directions_by_hand() {
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let fast = FastSolver::new(&core).unwrap();
        let mut gi = Gi::new(&fast.hard, &[0.0; N]);
        let d = [3.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 12.0];
        let (z, r, d2, dd) = gi.directions(&d);
        assert_eq!((d2, dd), (169.0, 169.0));
        assert_eq!(z, d);
        assert_eq!(r, [0.0; N]);
        gi.q = 1;
        gi.r[0][0] = 2.0;
        let (z, r, d2, dd) = gi.directions(&d);
        assert_eq!((d2, dd), (160.0, 169.0));
        assert_eq!(z, [0.0, 4.0, 0.0, 0.0, 0.0, 0.0, 0.0, 12.0]);
        assert_eq!(r[0], 1.5);
    }

    #[test]
    fn infeasible_equality_run_leaves_a_farkas_certificate() {
        // f_x = 2 N > 1.4 N: the command is 0.6 N beyond the plane f_x = 1.4.
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let fast = FastSolver::new(&core).unwrap();
        let w = [2.0, 0.0, 0.0];
        let mut gi = Gi::new(&fast.hard, &[0.0; N]);
        assert_eq!(gi.run(&fast.hard, &w), GiOutcome::Infeasible);
        let m = core.infeasibility_margin(&gi.farkas, &w);
        assert!(m > 0.0 && m <= 0.6 + 1e-12, "margin {m}");
        // A feasible command has no positive margin along any direction.
        assert!(core.infeasibility_margin(&[1.0, 0.0, 0.0], &[1.0, 0.0, 0.0]) < 0.0);
    }

    /// When the active-set path gives up (here its equality rows are poisoned with a NaN,
    /// so its run is degenerate), clarabel answers, on its own path, and each give-up is
    /// counted once: f_x = 0.7 N is still T3 = T5 = 0.35 N.
    #[test]
    fn a_rejected_active_set_answer_falls_back_to_clarabel_and_is_counted() {
        let (p, cfg) = ltu();
        let mut a = Allocator::new(&p, &cfg).unwrap();
        a.fast.as_mut().unwrap().hard.rows[0][0] = f64::NAN;
        for k in 1..=3 {
            let cmd = a.allocate(&Vec3::new(0.7, 0.0, 0.0));
            assert_eq!(cmd.path, AllocPath::Clarabel);
            assert_eq!(a.stats().active_set_rejected, k);
            let t = cmd.thrust_n;
            assert!(
                (t[2] - 0.35).abs() < 1e-9 && (t[4] - 0.35).abs() < 1e-9,
                "{t:?}"
            );
        }
    }

    /// The dependency test by hand: `d2 <= 1e-24 dd`, equality included, or NaN.
    #[test]
    fn dependent_by_hand() {
        assert!(dependent(1e-24, 1.0) && dependent(3e-24, 4.0) && dependent(0.0, 0.0));
        assert!(!dependent(5e-24, 4.0) && !dependent(1e-23, 1.0) && !dependent(1e-300, 0.0));
        assert!(dependent(f64::NAN, 1.0));
    }

    /// With every thruster but T3 and T5 stuck off (limits `[0, 0]`), f_x = 0.7 N is
    /// T3 = T5 = 0.35 N: two free columns, where `polish` has no closed form, so the
    /// active-set path checks and keeps its run's own answer (no fallback to clarabel).
    #[test]
    fn an_answer_with_two_free_thrusters_stays_on_the_active_set_path() {
        let (p, cfg) = ltu();
        let mut a = Allocator::new(&p, &cfg).unwrap();
        let mut limits = [(0.0, 0.0); N];
        (limits[2], limits[4]) = ((0.0, 0.7), (0.0, 0.7));
        a.set_thrust_limits(&limits).unwrap();
        let cmd = a.allocate(&Vec3::new(0.7, 0.0, 0.0));
        assert_eq!(cmd.path, AllocPath::ActiveSet);
        assert_eq!(a.stats().active_set_rejected, 0);
        let mut want = [0.0; N];
        (want[2], want[4]) = (0.35, 0.35);
        for l in 0..N {
            assert!(
                (cmd.thrust_n[l] - want[l]).abs() < 1e-12,
                "{:?}",
                cmd.thrust_n
            );
        }
    }

    /// The run adds the most violated bound first, the lowest id on a tie: for f_x = 0.7 N
    /// the least-norm answer has T1 = T7 = -0.175 N (by symmetry), and T1's bound comes
    /// first.
    #[test]
    fn the_run_adds_the_most_violated_bound_lowest_id_first() {
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let fast = FastSolver::new(&core).unwrap();
        let mut gi = Gi::new(&fast.hard, &[0.0; N]);
        assert_eq!(gi.run(&fast.hard, &[0.7, 0.0, 0.0]), GiOutcome::Optimal);
        assert_eq!(gi.act[M_EQ], LO);
    }

    /// A run may take [`ACTIVE_SET_MAX_STEPS`] add/drop steps in all and no more: the run
    /// for f_x = 0.7 N (which adds the bounds of the thrusters the least-norm answer drives
    /// negative) finishes when it starts with just enough steps left, and stops at the cap
    /// with one step fewer.
    #[test]
    fn the_step_cap_allows_exactly_its_steps() {
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let fast = FastSolver::new(&core).unwrap();
        let w = [0.7, 0.0, 0.0];
        let mut fresh = Gi::new(&fast.hard, &[0.0; N]);
        assert_eq!(fresh.run(&fast.hard, &w), GiOutcome::Optimal);
        let needed = fresh.steps;
        assert!(needed >= 2, "{needed} steps");
        let mut just = Gi::new(&fast.hard, &[0.0; N]);
        just.steps = ACTIVE_SET_MAX_STEPS - needed;
        assert_eq!(just.run(&fast.hard, &w), GiOutcome::Optimal);
        assert_eq!(just.x, fresh.x);
        let mut short = Gi::new(&fast.hard, &[0.0; N]);
        short.steps = ACTIVE_SET_MAX_STEPS - needed + 1;
        assert_eq!(short.run(&fast.hard, &w), GiOutcome::StepCap);
    }

    /// Eq. (17)'s zonotope by hand: along `y`, the nominal box supports `T_max sum_l
    /// max(0, w_l^T y)`; the margin is `(y^T w - support) / |y|`, independent of `|y|`.
    #[test]
    fn infeasibility_margin_by_hand() {
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        // along +x: T3 and T5 push +x, so the support is 0.7 (1 + 1) = 1.4 N
        for scale in [1.0, 2.0, 0.25] {
            let m = core.infeasibility_margin(&[scale, 0.0, 0.0], &[2.0, 0.0, 0.0]);
            assert!((m - 0.6).abs() < 1e-12, "|y| = {scale}: margin {m}");
        }
        // along +z: four thrusters at +0.14 m: 0.7 x 4 x 0.14 = 0.392 N m
        let m = core.infeasibility_margin(&[0.0, 0.0, 3.0], &[0.0, 0.0, 0.5]);
        assert!((m - (0.5 - 0.392)).abs() < 1e-12, "margin {m}");
        // along (1, 1, 0) / sqrt 2: T3, T5 (+x) and T2, T4 (+y) give 0.7 x 4 / sqrt 2
        let m = core.infeasibility_margin(&[1.0, 1.0, 0.0], &[1.0, 1.0, 0.0]);
        let want = (2.0 - 2.8) / 2f64.sqrt();
        assert!((m - want).abs() < 1e-12, "margin {m} against {want}");
    }

    /// `y = Q (w - W T)`, with `W` of the LTU layout written out (docs/platform.md).
    #[test]
    fn residual_direction_by_hand() {
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let mut t = [0.0; N];
        t[2] = 0.7; // T3: (+1, 0, +0.14)
        t[1] = 0.3; // T2: (0, +1, +0.14)
        let w = [1.0, -1.0, 0.2];
        let achieved = [0.7, 0.3, 0.14 * 1.0];
        let y = core.residual_direction(&t, &w);
        for i in 0..M_EQ {
            let want = core.q[i] * (w[i] - achieved[i]);
            assert!(
                (y[i] - want).abs() < 1e-12,
                "y[{i}] = {} against {want}",
                y[i]
            );
            assert!(core.q[i] > 0.0);
        }
    }

    /// `polish` from a wrong guess of the active set reaches the exact answer within its
    /// rounds: by hand, f_x = 0.7 N is T3 = T5 = 0.35 N (the least effort, unit weights)
    /// and f_x = 2 N, beyond the 1.4 N the box allows, is T3 = T5 = 0.7 N (soft problem).
    #[test]
    fn polish_corrects_wrong_guesses() {
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let mut want = [0.0; N];
        (want[2], want[4]) = (0.35, 0.35);
        let w = [0.7, 0.0, 0.0];
        // all free: the least-norm answer has T1 = T7 = -0.175 N, which must join their
        // bound (from other wrong guesses polish may give up: then the caller keeps its
        // own answer)
        for (lo, hi) in [([false; N], [false; N])] {
            let Some(t) = core.polish(lo, hi, false, &w) else {
                panic!("hard: no answer from lo {lo:?} hi {hi:?}")
            };
            for l in 0..N {
                assert!(
                    (t[l] - want[l]).abs() < 1e-12,
                    "hard, T{} = {}",
                    l + 1,
                    t[l]
                );
            }
        }
        // T5 wrongly at zero, T2, T3, T6 free: the closed form on that set is T3 = 0.7,
        // T2 = T6 = -0.35 N (they cancel T3's torque), with lambda = (1.05, 0, -2.5); T5's
        // multiplier 1.05 + 0.14 x 2.5 = 1.4 > 0 frees it (so do T4's and T8's, 0.35),
        // before T2 and T6 may join zero, which would leave T3 alone: no closed form
        let mut lo = [true; N];
        for l in [1, 2, 5] {
            lo[l] = false;
        }
        let t = core
            .polish(lo, [false; N], false, &w)
            .expect("an exact answer");
        for l in 0..N {
            assert!(
                (t[l] - want[l]).abs() < 1e-12,
                "hard, T{} = {}",
                l + 1,
                t[l]
            );
        }
        // T3 wrongly at T_max, T2, T5, T6 free: T5 = 0, T2 = T6 = -0.35 N, lambda = (-0.35,
        // 0, -2.5); T3's multiplier -0.35 - 0.35 = -0.7 < 0.7 frees it from its upper bound
        let mut lo = [true; N];
        let mut hi = [false; N];
        for l in [1, 4, 5] {
            lo[l] = false;
        }
        (lo[2], hi[2]) = (false, true);
        let t = core.polish(lo, hi, false, &w).expect("an exact answer");
        for l in 0..N {
            assert!(
                (t[l] - want[l]).abs() < 1e-12,
                "hard from T3 high, T{} = {}",
                l + 1,
                t[l]
            );
        }
        (want[2], want[4]) = (0.7, 0.7);
        let w = [2.0, 0.0, 0.0];
        for (lo, hi) in [([true; N], [false; N]), ([false; N], [false; N])] {
            let t = core.polish(lo, hi, true, &w).expect("an exact answer");
            for l in 0..N {
                assert!(
                    (t[l] - want[l]).abs() < 1e-12,
                    "soft, T{} = {}",
                    l + 1,
                    t[l]
                );
            }
        }
    }

    /// Which side of its box thruster `l` is on in a guess: `Some(false)` at its lower bound,
    /// `Some(true)` at its upper one, `None` free.
    type Side = Option<bool>;

    /// A command on the line `w0 + a w_l` (`w_l` column `l` of `W`) where `f`, affine in
    /// the command for a fixed guess, equals `target` to 1e-14 (a secant and one correction).
    fn placed(
        core: &Core,
        w0: &[f64; M_EQ],
        l: usize,
        f: &dyn Fn(&[f64; M_EQ]) -> Option<f64>,
        target: f64,
    ) -> Option<[f64; M_EQ]> {
        let along = |a: f64| [0, 1, 2].map(|i| w0[i] + a * core.rows[i][l]);
        let f0 = f(w0)?;
        let slope = (f(&along(1e-3))? - f0) / 1e-3;
        if slope.abs() < 1e-3 {
            return None;
        }
        let mut a = (target - f0) / slope;
        a -= (f(&along(a))? - target) / slope;
        let w = along(a);
        ((f(&w)? - target).abs() < 1e-14).then_some(w)
    }

    /// A guess (`lo`, `hi`) and a command for which thruster `l`, on side `side`, has the
    /// quantity polish compares with a tolerance at `target`: its multiplier
    /// `w_l^T lambda / R_l` (hard, bound), its closed-form value (hard, free) or its gradient
    /// (soft, bound), while every other thruster is at least 1e-6 from its own edge: free
    /// ones inside the box, bound ones with a multiplier or gradient that keeps them bound,
    /// and (hard) at least three free columns besides `l`. Searched from the exact answers
    /// to seeded random commands.
    fn edge_case(
        core: &Core,
        reference: &mut Allocator,
        soft: bool,
        side: Side,
        target: &dyn Fn(&[f64; M_EQ]) -> f64,
    ) -> ([bool; N], [bool; N], [f64; M_EQ], usize) {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(99);
        let c = if soft { core.mu } else { 0.0 };
        let margin = 1e-6;
        for _ in 0..2000 {
            let w0 = random_command(core, &mut rng, soft);
            let want = reference.allocate(&Vec3::new(w0[0], w0[1], w0[2]));
            if want.saturated != soft {
                continue;
            }
            let lo0 = want.thrust_n.map(|v| v <= 1e-12 * core.tmax);
            let hi0 = want.thrust_n.map(|v| v >= core.tmax * (1.0 - 1e-12));
            for l in 0..N {
                if (side == Some(false) && !lo0[l])
                    || (side == Some(true) && !hi0[l])
                    || (side.is_none() && (lo0[l] || hi0[l]))
                {
                    continue;
                }
                let (lo, hi) = (lo0, hi0);
                // the quantity of thruster k on this guess, at command w
                let quantity = |k: usize, w: &[f64; M_EQ]| -> Option<f64> {
                    let (raw, lambda) = core.solve_on_set(&lo, &hi, c, w)?;
                    Some(if !lo[k] && !hi[k] {
                        raw[k]
                    } else if soft {
                        let t: [f64; N] =
                            std::array::from_fn(|j| raw[j].clamp(core.lo[j], core.hi[j]));
                        core.soft_gradient(&t, w).0[k]
                    } else {
                        core.col_dot(k, &lambda) / core.r[k]
                    })
                };
                let Some(w) = placed(core, &w0, l, &|w| quantity(l, w), target(&w0)) else {
                    continue;
                };
                let free = (0..N).filter(|&k| k != l && !lo[k] && !hi[k]).count();
                let clear = (0..N).filter(|&k| k != l).all(|k| {
                    let Some(q) = quantity(k, &w) else {
                        return false;
                    };
                    if !lo[k] && !hi[k] {
                        q >= core.lo[k] + margin && q <= core.hi[k] - margin
                    } else if soft {
                        // at lo the gradient must be >= 0, at hi <= 0
                        if lo[k] { q >= margin } else { q <= -margin }
                    } else if lo[k] {
                        q <= core.lo[k] - margin
                    } else {
                        q >= core.hi[k] + margin
                    }
                });
                if clear && (soft || free >= 3) {
                    return (lo, hi, w, l);
                }
            }
        }
        panic!("no command puts a thruster there (soft {soft}, side {side:?})")
    }

    /// `polish`'s tolerances at their edges, each from both sides where a mutant moves it
    /// (`edge_case` places one thruster's quantity there, everything else well clear). The
    /// equality problem: a bound thruster's multiplier within `1e-9 T_max` (7e-10 N) of its
    /// bound, on either side, stays bound; at 1e-9 N beyond it, it is freed. A free
    /// thruster whose closed-form value is 1.07e-12 N below zero, beyond `1e-12 T_max`
    /// (7e-13 N), joins its bound, so the answer solves `W T = w` to rounding, not to
    /// 1e-12. The soft problem: a bound thruster whose gradient is 0.7 of `1e-9` times the
    /// gradient's scale (about 1.4) on the wrong side stays bound.
    #[test]
    fn polish_tolerances_at_their_edges() {
        // a layout without antiparallel pairs (in the LTU one, a pair's multipliers and
        // values are tied: one at its edge puts the other at its own)
        let (mut p, cfg) = ltu();
        general_layout(&mut p);
        let core = Core::new(&p, &cfg).unwrap();
        let mut reference = Allocator::new(&p, &cfg).unwrap();
        let (tmax, tol) = (core.tmax, KKT_TOL_REL * core.tmax);
        let hard = |core: &Core, reference: &mut Allocator, side: Side, target: f64| {
            let (lo, hi, w, l) = edge_case(core, reference, false, side, &|_| target);
            let got = core.polish(lo, hi, false, &w);
            (got, l, w)
        };
        // multipliers just inside the tolerance, above and below the lower bound: kept there
        for target in [0.43 * tol, -0.43 * tol] {
            let (got, l, _) = hard(&core, &mut reference, Some(false), target);
            let t = got.unwrap_or_else(|| panic!("no answer at multiplier {target:e}"));
            assert_eq!(t[l], 0.0, "multiplier {target:e}: T{} = {:e}", l + 1, t[l]);
        }
        // and at the upper bound, just above it
        let (got, l, _) = hard(&core, &mut reference, Some(true), tmax + 0.43 * tol);
        let t = got.expect("an answer with the multiplier just above T_max");
        assert_eq!(t[l], core.hi[l]);
        // beyond the tolerance (1e-9 N = 1.43 tol): freed, on both sides
        let (got, l, _) = hard(&core, &mut reference, Some(false), 1e-9);
        let t = got.expect("an answer with the multiplier 1e-9 N above zero");
        assert!(t[l] > 0.0 && t[l] < 1e-8, "T{} = {:e}", l + 1, t[l]);
        let (got, l, _) = hard(&core, &mut reference, Some(true), tmax - 1e-9);
        let t = got.expect("an answer with the multiplier 1e-9 N below T_max");
        assert!(
            t[l] < core.hi[l] && t[l] > core.hi[l] - 1e-8,
            "T{} = {:e}",
            l + 1,
            t[l]
        );
        // a free thruster 1.07e-12 N below zero joins it: the residual is rounding only
        let (got, l, w) = hard(&core, &mut reference, None, -1.07e-12);
        let t = got.expect("an answer with a free thruster just below zero");
        assert_eq!(t[l], 0.0);
        let residual = core.residual_inf(&t, &w);
        assert!(residual <= 1e-14, "|W T - w| = {residual:e}");
        // soft: the gradient's tolerance is relative to its scale
        let target = |w: &[f64; M_EQ]| {
            let scale = core.soft_gradient(&[0.0; N], w).1;
            -0.7 * KKT_TOL_REL * scale
        };
        let (lo, hi, w, l) = edge_case(&core, &mut reference, true, Some(false), &target);
        let scale = core.soft_gradient(&[0.0; N], &w).1;
        assert!(
            scale > 1.2,
            "scale {scale}: the mutants 1e-9 / scale and 1e-9 scale must differ"
        );
        let t = core.polish(lo, hi, true, &w).expect("a soft answer");
        assert_eq!(t[l], 0.0, "soft, T{} = {:e}", l + 1, t[l]);
    }

    /// `polish` from the exact active set with one thruster wrong (a bound one freed, or a
    /// free one put on a bound), on random problems of both kinds under eight weightings.
    /// Any answer it gives is the optimum (the allocator's, checked against clarabel in the
    /// stage tests); the soft problem always gets back to it; the equality problem, whose
    /// closed form needs three free columns, mostly does (its frees before its joins and
    /// one join a round: `polish_corrects_wrong_guesses` has the cases by hand). The
    /// solvers hand `polish` the exact set, so only here do its corrections run.
    #[test]
    fn polish_recovers_from_one_wrong_thruster() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
        let (mut soft_flips, mut hard_flips, mut hard_recovered) = (0, 0, 0);
        for config in 0..8 {
            let p = Platform::ltu_slider();
            let cfg = weighting(config, &mut rng);
            let core = Core::new(&p, &cfg).unwrap();
            let mut reference = Allocator::new(&p, &cfg).unwrap();
            for case in 0..60 {
                let w = random_command(&core, &mut rng, case % 2 == 1);
                let want = reference.allocate(&Vec3::new(w[0], w[1], w[2]));
                let soft = want.saturated;
                let at_lo = want.thrust_n.map(|v| v <= 1e-12 * core.tmax);
                let at_hi = want.thrust_n.map(|v| v >= core.tmax * (1.0 - 1e-12));
                for l in 0..N {
                    let (mut lo, mut hi) = (at_lo, at_hi);
                    if lo[l] || hi[l] {
                        (lo[l], hi[l]) = (false, false);
                    } else if want.thrust_n[l] < 0.5 * core.tmax {
                        lo[l] = true;
                    } else {
                        hi[l] = true;
                    }
                    let what = format!("weights {config}, case {case}, thruster {}", l + 1);
                    let got = core.polish(lo, hi, soft, &w);
                    if soft {
                        soft_flips += 1;
                        assert!(got.is_some(), "{what}: soft, gave up");
                    } else {
                        hard_flips += 1;
                        hard_recovered += usize::from(got.is_some());
                    }
                    if let Some(got) = got {
                        for k in 0..N {
                            assert!(
                                (got[k] - want.thrust_n[k]).abs() <= 1e-9,
                                "{what}: T{} = {} vs {}",
                                k + 1,
                                got[k],
                                want.thrust_n[k]
                            );
                        }
                    }
                }
            }
        }
        assert!(
            soft_flips > 1000 && hard_flips > 1000,
            "{soft_flips} soft, {hard_flips} hard"
        );
        // (on this seed 2503 of 2664; 158 of the 161 others start from a set with fewer
        // than three free columns, which has no closed form)
        assert!(
            hard_recovered > hard_flips / 2,
            "{hard_recovered} of {hard_flips}"
        );
    }

    /// The largest distance outside `[0, T_max]` of an iterate, by hand.
    #[test]
    fn box_violation_by_hand() {
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let fast = FastSolver::new(&core).unwrap();
        let inside = Gi::new(&fast.hard, &[0.0, 0.7, 0.35, 0.1, 0.0, 0.0, 0.2, 0.7]);
        assert_eq!(inside.box_violation(&fast.hard), 0.0);
        let above = Gi::new(&fast.hard, &[0.0, 0.9, 0.35, 0.1, 0.0, 0.0, 0.2, 0.7]);
        assert!((above.box_violation(&fast.hard) - 0.2).abs() < 1e-12);
        let below = Gi::new(&fast.hard, &[0.0, 0.7, 0.35, -0.3, 0.0, 0.0, 0.2, 0.75]);
        assert!((below.box_violation(&fast.hard) - 0.3).abs() < 1e-12);
    }

    /// The paper's unit weights for `config` 0, else thrust and wrench weights drawn over
    /// two decades (weights that differ make the active-set runs drop bounds they added).
    fn weighting(config: usize, rng: &mut rand_chacha::ChaCha8Rng) -> AllocationConfig {
        use rand::RngExt;
        let mut cfg = AllocationConfig::default();
        if config > 0 {
            cfg.thrust_weights = std::array::from_fn(|_| 10f64.powf(rng.random_range(-1.0..1.0)));
            cfg.wrench_weights = std::array::from_fn(|_| 10f64.powf(rng.random_range(-1.0..1.0)));
        }
        cfg
    }

    /// `W T` of a random `T` in the box, or (`beyond`) of one up to 2.5 times beyond it
    /// (mostly out of reach).
    fn random_command(core: &Core, rng: &mut rand_chacha::ChaCha8Rng, beyond: bool) -> [f64; M_EQ] {
        use rand::RngExt;
        let scale = if beyond { 2.5 } else { 1.0 };
        let t: [f64; N] = std::array::from_fn(|_| rng.random_range(0.0..1.0) * core.tmax * scale);
        core.wrench(&t)
    }

    /// Constraint `c`'s normal `n_c` (`n_c^T x >= b_c`, equalities `= rhs`).
    fn normal_of(p: &GiProblem, c: usize) -> [f64; N] {
        let mut n = [0.0; N];
        if c < LO {
            n = p.rows[c];
        } else if c < HI {
            n[c - LO] = 1.0;
        } else {
            n[c - HI] = -1.0;
        }
        n
    }

    /// A finished run checked against the optimality conditions of its own problem, not
    /// through `polish` or the KKT gate of `FastSolver`, which would hide a wrong inner
    /// step by answering exactly anyway: every active constraint holds with equality, no
    /// bound is violated, the bound multipliers are not negative, `x = x0 + G^-1 N_A u`
    /// (stationarity, `G^-1 = J0 J0^T`), and the factorisation `J^T n_c = [R col; 0]` of
    /// every active constraint.
    fn assert_optimal_run(gi: &Gi, p: &GiProblem, rhs: &[f64; M_EQ], x0: &[f64; N], what: &str) {
        let tol = 1e-9;
        for k in 0..gi.q {
            let c = gi.act[k];
            assert!(gi.active[c], "{what}: act[{k}] = {c} not flagged active");
            assert!(
                gi.slack(p, c, rhs).abs() <= tol,
                "{what}: active {c} slack {}",
                gi.slack(p, c, rhs)
            );
            if c >= LO {
                assert!(gi.u[k] >= -tol, "{what}: bound {c} multiplier {}", gi.u[k]);
            }
            let d = gi.d_of(p, c);
            for i in 0..N {
                let want = if i <= k { gi.r[i][k] } else { 0.0 };
                assert!(
                    (d[i] - want).abs() <= tol,
                    "{what}: J^T n_{c}[{i}] = {} vs {want}",
                    d[i]
                );
            }
        }
        assert_eq!(
            gi.active.iter().filter(|a| **a).count(),
            gi.q,
            "{what}: active flags"
        );
        // the answer read off the run: active bounds exactly on their bound, the rest x
        let (lo_set, hi_set) = gi.bound_sets();
        let t = gi.thrusts(p);
        for l in 0..N {
            assert_eq!(
                (lo_set[l], hi_set[l]),
                (gi.active[LO + l], gi.active[HI + l]),
                "{what}"
            );
            let want = if lo_set[l] {
                p.lo[l]
            } else if hi_set[l] {
                p.hi[l]
            } else {
                gi.x[l].clamp(p.lo[l], p.hi[l])
            };
            assert_eq!(t[l], want, "{what}: thrust {l}");
        }
        // every bound within 1e-12 T_max (plus rounding), which the fast path relies on
        let violation = gi.box_violation(p);
        assert!(
            violation <= 1e-12 * p.tmax + 1e-14,
            "{what}: box violated by {violation:e}"
        );
        let mut nu = [0.0; N];
        for k in 0..gi.q {
            let n = normal_of(p, gi.act[k]);
            for i in 0..N {
                nu[i] += gi.u[k] * n[i];
            }
        }
        // (relative: G^-1 of the soft problem has entries up to ~1/mu)
        let scale = (0..N).fold(1.0_f64, |m, i| m.max((gi.x[i] - x0[i]).abs()));
        for i in 0..N {
            let ginv_nu: f64 = (0..N)
                .map(|j| (0..N).map(|k| p.j0[i][k] * p.j0[j][k]).sum::<f64>() * nu[j])
                .sum();
            assert!(
                (gi.x[i] - x0[i] - ginv_nu).abs() <= 1e-8 * scale,
                "{what}: stationarity row {i}: x - x0 = {} vs G^-1 N u = {ginv_nu}",
                gi.x[i] - x0[i]
            );
        }
    }

    #[test]
    fn goldfarb_idnani_runs_meet_their_optimality_conditions() {
        use rand::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let (mut n_hard, mut n_soft, mut most_active, mut n_drops) = (0, 0, 0, 0);
        // unit weights (the paper's), then random ones over two decades: weights that
        // differ make runs drop bounds they added
        for config in 0..8 {
            let p = Platform::ltu_slider();
            let cfg = weighting(config, &mut rng);
            let core = Core::new(&p, &cfg).unwrap();
            let fast = FastSolver::new(&core).unwrap();
            let mut reference = Allocator::new(&p, &cfg).unwrap();
            for case in 0..150 {
                let what = format!("weights {config}, case {case}");
                // W T of a T in the box (feasible), or of one pushed beyond it (mostly not)
                let w = random_command(&core, &mut rng, case % 2 == 1);
                let Some((w, _)) = core.precondition(&Vec3::new(w[0], w[1], w[2])) else {
                    panic!("{what}: {w:?} refused")
                };
                let want = reference.allocate(&Vec3::new(w[0], w[1], w[2]));
                let mut gi = Gi::new(&fast.hard, &[0.0; N]);
                match gi.run(&fast.hard, &w) {
                    GiOutcome::Optimal => {
                        n_hard += 1;
                        assert!(
                            !want.saturated,
                            "{what}: hard optimum of a saturated command"
                        );
                        assert_optimal_run(&gi, &fast.hard, &w, &[0.0; N], &what);
                        for l in 0..N {
                            assert!(
                                (gi.x[l] - want.thrust_n[l]).abs() <= 1e-9,
                                "{what}: T{}",
                                l + 1
                            );
                        }
                        most_active = most_active.max(gi.q);
                        // each step adds or drops one bound
                        n_drops += (gi.steps - (gi.q - M_EQ)) / 2;
                    }
                    GiOutcome::Infeasible => {
                        assert!(want.saturated, "{what}: infeasible but met");
                        let x0v = fast.soft_x0_per_w * nalgebra::Vector3::new(w[0], w[1], w[2]);
                        let x0: [f64; N] = std::array::from_fn(|l| x0v[l]);
                        let mut soft = Gi::new(&fast.soft, &x0);
                        assert_eq!(soft.run(&fast.soft, &w), GiOutcome::Optimal, "soft, {what}");
                        n_soft += 1;
                        n_drops += (soft.steps - soft.q) / 2;
                        assert_optimal_run(&soft, &fast.soft, &w, &x0, &format!("soft, {what}"));
                        for l in 0..N {
                            assert!(
                                (soft.x[l] - want.thrust_n[l]).abs() <= 1e-9,
                                "soft, {what}: T{}",
                                l + 1
                            );
                        }
                    }
                    other => panic!("{what}: {other:?}"),
                }
            }
        }
        // both problems, runs that end with bounds active beyond the 3 equalities, and runs
        // that dropped a bound on the way
        assert!(n_hard > 300 && n_soft > 200, "{n_hard} hard, {n_soft} soft");
        assert!(most_active > M_EQ + 2, "at most {most_active} active");
        assert!(n_drops > 20, "{n_drops} drops");
    }

    /// Pre-conditioning at its edges: a command exactly `MAX_COMMAND_OVER_CAPACITY` times
    /// the capacity is left alone (the next float above is scaled), and an axis the layout
    /// cannot move at all (capacity 0: every thruster through the origin, no torque) does
    /// not take part, so a torque demand there does not scale the force away.
    #[test]
    fn preconditioning_at_its_edges() {
        let (p, cfg) = ltu();
        let mut a = Allocator::new(&p, &cfg).unwrap();
        let cap_x = a.wrench_capacity_in_body().x;
        assert!((cap_x - 1.4).abs() < 1e-12, "T3 and T5 push +x: {cap_x}");
        let at = MAX_COMMAND_OVER_CAPACITY * cap_x;
        a.allocate(&Vec3::new(at, 0.0, 0.0));
        assert_eq!(a.stats().preconditioned, 0, "exactly at the limit");
        a.allocate(&Vec3::new(at.next_up(), 0.0, 0.0));
        assert_eq!(a.stats().preconditioned, 1, "just above it");

        let mut centred = Platform::ltu_slider();
        for t in &mut centred.thrusters {
            t.position_in_body_m = [0.0, 0.0];
        }
        let mut a = Allocator::new(&centred, &cfg).unwrap();
        assert_eq!(a.wrench_capacity_in_body().z, 0.0);
        let cmd = a.allocate(&Vec3::new(0.5, 0.0, 0.1));
        assert_eq!(a.stats().preconditioned, 0);
        // the force is met (T3 = T5 = 0.25 N, less the soft problem's effort term of
        // relative weight 1e-6), the torque cannot be: saturated
        assert!(cmd.saturated);
        assert!(
            (cmd.wrench_achieved_in_body.x - 0.5).abs() < 1e-6,
            "{cmd:?}"
        );
    }

    /// The KKT gates alone, by hand, at the answer of `pure_fx_uses_the_two_rear_thrusters`
    /// (f_x = 0.7 N: T3 = T5 = 0.35 N, lambda = (0.35, 0, 0): the +x columns are (1, 0,
    /// +-0.14), so `T_F = W_F^T lambda` needs lambda_z = 0, and the +y and -y thrusters at
    /// zero need lambda_y = 0) and near it. The solvers' answers never fail these checks
    /// in the other tests, so only here can a check that passes everything be seen.
    #[test]
    fn kkt_checks_by_hand() {
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let w = [0.7, 0.0, 0.0];
        let mut t = [0.0; N];
        (t[2], t[4]) = (0.35, 0.35);
        let lambda = [0.35, 0.0, 0.0];
        assert!(core.kkt_hard(&t, &lambda, &w));
        // a residual of 1e-10 N is within 0.1 x 1e-9 x 1.4 N; 1e-9 N is not
        let mut near = t;
        near[2] += 1e-10;
        assert!(core.kkt_hard(&near, &lambda, &w));
        near[2] = 0.35 + 1e-9;
        assert!(!core.kkt_hard(&near, &lambda, &w));
        // stationary thrusts for the wrong command
        assert!(!core.kkt_hard(&t, &lambda, &[0.8, 0.0, 0.0]));
        // a multiplier that asks the +y thrusters for 0.1 N, or T3 and T5 for 1e-9 N more
        // than they give (the thrust tolerance is 1e-9 x 0.7 N)
        assert!(!core.kkt_hard(&t, &[0.35, 0.1, 0.0], &w));
        assert!(!core.kkt_hard(&t, &[0.35 + 1e-9, 0.0, 0.0], &w));
        assert!(core.kkt_hard(&t, &[0.35 + 5e-10, 0.0, 0.0], &w));
        // stationary within tolerance but outside the box
        let mut out = t;
        out[0] = -1e-12;
        assert!(!core.kkt_hard(&out, &lambda, &w));

        // The soft problem's gradient `a + G T` with `a = -W^T Q w`: at `W T = w` it is
        // `mu R T` (the `W^T Q` terms cancel), and its scale `|a|_inf + |G|_max T_max` is
        // 0.7 + (1 + 0.14^2 + mu) 0.7 (the largest entry of `G` is a diagonal one,
        // `|w_l|^2 + mu`).
        let (g, scale) = core.soft_gradient(&t, &w);
        for l in 0..N {
            assert!(
                (g[l] - core.mu * t[l]).abs() < 1e-15,
                "g{} = {}",
                l + 1,
                g[l]
            );
        }
        let want = 0.7 + (1.0 + 0.14 * 0.14 + core.mu) * 0.7;
        assert!((scale - want).abs() < 1e-12, "scale {scale} vs {want}");
        // so the equality answer is not the soft one: T3's gradient mu 0.35, about 3.6e-7, is far
        // beyond 1e-9 x scale
        assert!(!core.kkt_soft(&t, &w));
        // f_x = 2 N is beyond the 1.4 N of T3 + T5: both at T_max is the soft answer, one
        // of them short of it is not (its gradient pulls it up), nor is T1 switched on
        let mut sat = [0.0; N];
        (sat[2], sat[4]) = (0.7, 0.7);
        let w2 = [2.0, 0.0, 0.0];
        assert!(core.kkt_soft(&sat, &w2));
        let mut short = sat;
        short[2] = 0.6;
        assert!(!core.kkt_soft(&short, &w2));
        let mut on = sat;
        on[0] = 0.1;
        assert!(!core.kkt_soft(&on, &w2));
    }

    /// Into the box: clamped per thruster; `None` for a non-finite entry or a wrong length.
    #[test]
    fn clamp_box_by_hand() {
        let (p, cfg) = ltu();
        let core = Core::new(&p, &cfg).unwrap();
        let x = [-1.0, 2.0, 0.3, 0.0, 0.7, -0.0, 1e-300, 0.7000001];
        assert_eq!(
            core.clamp_box(&x),
            Some([0.0, 0.7, 0.3, 0.0, 0.7, -0.0, 1e-300, 0.7])
        );
        let mut bad = x;
        bad[5] = f64::NAN;
        assert_eq!(core.clamp_box(&bad), None);
        bad[5] = f64::INFINITY;
        assert_eq!(core.clamp_box(&bad), None);
        assert_eq!(core.clamp_box(&x[..7]), None);
    }

    /// The reference allocator's own counters and reset: a command beyond 100x capacity
    /// is pre-conditioned (counted once per command), and `reset` clears the counters and
    /// restores the nominal limits after a fault.
    #[test]
    fn clarabel_counts_preconditioning_and_resets() {
        let (p, cfg) = ltu();
        let mut c = ClarabelAllocator::new(&p, &cfg).unwrap();
        c.allocate(&Vec3::new(1000.0, 0.0, 0.0));
        c.allocate(&Vec3::new(0.0, -1000.0, 0.0));
        c.allocate(&Vec3::new(0.7, 0.0, 0.0));
        let s = c.stats();
        assert_eq!((s.solves, s.preconditioned, s.clarabel), (3, 2, 3));
        let mut limits = [(0.0, 0.7); N];
        limits[2] = (0.0, 0.0);
        c.set_thrust_limits(&limits).unwrap();
        assert_eq!(c.thrust_limits()[2], (0.0, 0.0));
        c.reset();
        assert_eq!(c.stats(), AllocStats::default());
        assert_eq!(c.thrust_limits(), [(0.0, 0.7); N]);
        // and the nominal box is in use again: f_x = 0.7 N is T3 = T5 = 0.35 N
        let t = c.allocate(&Vec3::new(0.7, 0.0, 0.0)).thrust_n;
        assert!(
            (t[2] - 0.35).abs() < 1e-9 && (t[4] - 0.35).abs() < 1e-9,
            "{t:?}"
        );
    }

    /// A clarabel phase that stops early (a termination callback here; a numerical failure
    /// in use) counts one failure, and the two phases' failures add up: with the soft
    /// phase stopped, an out-of-reach command (f_x = 3 N of the 1.4 N the box gives) gets
    /// every thruster off and one failure (its equality phase is infeasible, as expected:
    /// none); a reachable one never gets to the soft phase; with both stopped, two.
    #[test]
    fn clarabel_phase_failures_add_up() {
        let (p, cfg) = ltu();
        let mut c = ClarabelAllocator::new(&p, &cfg).unwrap();
        c.soft.set_termination_callback(|_| true);
        let cmd = c.allocate(&Vec3::new(3.0, 0.0, 0.0));
        assert_eq!((cmd.solver_failures, cmd.thrust_n), (1, [0.0; N]));
        let cmd = c.allocate(&Vec3::new(0.7, 0.0, 0.0));
        assert_eq!(cmd.solver_failures, 0);
        c.hard.set_termination_callback(|_| true);
        let cmd = c.allocate(&Vec3::new(0.7, 0.0, 0.0));
        assert_eq!((cmd.solver_failures, cmd.thrust_n), (2, [0.0; N]));
    }

    /// The active set read off duals and slacks, by hand: a bound is active where its
    /// row's dual exceeds its slack (not where they are equal), in the bound rows of each
    /// problem's cones, which hold 3 + 16 and 16 rows.
    #[test]
    fn active_set_guess_by_hand() {
        let (p, cfg) = ltu();
        let c = ClarabelAllocator::new(&p, &cfg).unwrap();
        assert_eq!(c.hard.solution.z.len(), HARD_BOUND_ROWS.1 + N);
        assert_eq!(c.soft.solution.z.len(), SOFT_BOUND_ROWS.1 + N);
        // hard rows: equality 0..3, upper 3..11, lower 11..19
        let mut z = [0.0; M_EQ + 2 * N];
        let mut s = [0.1; M_EQ + 2 * N];
        // the equality rows' duals are not bounds
        z[..M_EQ].fill(5.0);
        // T1 at T_max, T2 at zero
        (z[3], s[3]) = (0.3, 1e-9);
        (z[12], s[12]) = (0.2, 1e-10);
        // T3: dual equal to slack on both rows, so free
        (z[5], s[5], z[13], s[13]) = (0.1, 0.1, 0.1, 0.1);
        // T8 fixed: both rows pass
        (z[10], s[10], z[18], s[18]) = (1.0, 0.0, 1.0, 0.0);
        let want_hi = [true, false, false, false, false, false, false, true];
        let want_lo = [false, true, false, false, false, false, false, true];
        assert_eq!(
            active_set_guess(&z, &s, HARD_BOUND_ROWS),
            (want_lo, want_hi)
        );
        // the same bound rows without the equality rows, as the soft problem has them
        assert_eq!(
            active_set_guess(&z[M_EQ..], &s[M_EQ..], SOFT_BOUND_ROWS),
            (want_lo, want_hi)
        );
    }

    /// The soft answer's acceptance by hand: a command counts as outside or on the edge up
    /// to (not including) `1e-9 c` short of the supporting plane, `c` = 1.4 N here.
    #[test]
    fn outside_or_on_edge_by_hand() {
        assert!(outside_or_on_edge(0.0, 1.4) && outside_or_on_edge(-0.7e-9 * 1.4, 1.4));
        assert!(!outside_or_on_edge(-1e-9 * 1.4, 1.4) && !outside_or_on_edge(-1.3e-9 * 1.4, 1.4));
        assert!(!outside_or_on_edge(f64::NEG_INFINITY, 1.4));
    }

    /// The reading of clarabel's statuses, by hand, for every status: which answers are
    /// used and how many failures each phase counts.
    #[test]
    fn clarabel_statuses_by_hand() {
        use SolverStatus as S;
        let t = Some([0.1; N]);
        assert_eq!(phase_outcome(S::Solved, t, true), (t, 0));
        assert_eq!(phase_outcome(S::Solved, t, false), (t, 0));
        assert_eq!(phase_outcome(S::Solved, None, true), (None, 1));
        assert_eq!(phase_outcome(S::AlmostSolved, t, true), (t, 1));
        assert_eq!(phase_outcome(S::AlmostSolved, None, false), (None, 1));
        assert_eq!(phase_outcome(S::PrimalInfeasible, t, true), (None, 0));
        assert_eq!(phase_outcome(S::PrimalInfeasible, t, false), (None, 1));
        for s in [
            S::Unsolved,
            S::DualInfeasible,
            S::AlmostPrimalInfeasible,
            S::AlmostDualInfeasible,
            S::MaxIterations,
            S::MaxTime,
            S::NumericalError,
            S::InsufficientProgress,
            S::CallbackTerminated,
        ] {
            assert_eq!(phase_outcome(s, t, true), (None, 1), "{s:?}");
            assert_eq!(phase_outcome(s, t, false), (None, 1), "{s:?}");
        }
        // saturation of the soft answer: cap_scale 1.4 N, so the residual threshold is
        // 1.4e-6 N
        assert!(soft_answer_saturated(S::PrimalInfeasible, 0.0, 1.4));
        assert!(soft_answer_saturated(S::AlmostPrimalInfeasible, 0.0, 1.4));
        assert!(!soft_answer_saturated(S::NumericalError, 0.0, 1.4));
        assert!(!soft_answer_saturated(S::MaxIterations, 1.3e-6, 1.4));
        assert!(soft_answer_saturated(S::MaxIterations, 1.5e-6, 1.4));
        // "more than": a miss of exactly 1e-6 of the capacity is not saturated
        assert!(!soft_answer_saturated(S::MaxIterations, 1e-6 * 1.4, 1.4));
    }

    /// A layout in general position (eight different directions and lever arms) has a
    /// facet normal for each of its C(8, 2) = 28 pairs of columns, both signs: 56, the
    /// most `MAX_FACETS` must hold. (The Slider's symmetric layout has far fewer.)
    #[test]
    fn a_general_layout_has_every_facet() {
        let mut p = Platform::ltu_slider();
        general_layout(&mut p);
        let core = Core::new(&p, &AllocationConfig::default()).unwrap();
        let fast = FastSolver::new(&core).unwrap();
        assert_eq!(fast.n_facets, 56);
        assert_eq!(MAX_FACETS, 56);
    }

    /// Eight thrusters in general position: no two parallel, no three concurrent.
    fn general_layout(p: &mut Platform) {
        for (l, t) in p.thrusters.iter_mut().enumerate() {
            let k = l as f64;
            t.direction_deg = 17.0 + 41.0 * k + 3.0 * k * k;
            t.position_in_body_m = [0.1 + 0.013 * k, -0.2 + 0.029 * k * k];
        }
    }

    /// The allocator through the pipeline's trait (what `Pipeline` holds): the nominal
    /// limits are `[0, T_max]`, new limits take effect (a stuck-off T3 leaves T5 alone
    /// for +x, so f_x = 0.7 N is met by T5 at T_max), and the default allocator uses the
    /// active-set path.
    #[test]
    fn the_allocator_through_its_trait() {
        let (p, cfg) = ltu();
        let mut a = Allocator::new(&p, &cfg).unwrap();
        assert!(a.uses_active_set());
        let dyn_a: &mut dyn ThrustAllocator = &mut a;
        assert_eq!(dyn_a.nominal_thrust_limits(), [(0.0, 0.7); N]);
        let mut limits = [(0.0, 0.7); N];
        limits[2] = (0.0, 0.0);
        dyn_a.set_thrust_limits(&limits).unwrap();
        let cmd = dyn_a.allocate(&Vec3::new(0.7, 0.0, 0.0));
        assert_eq!(cmd.thrust_n[2], 0.0);
        assert!((cmd.thrust_n[4] - 0.7).abs() < 1e-9, "{cmd:?}");
        assert_eq!(a.thrust_limits(), limits);
    }

    /// `max_torque_nm`: a demand exactly at the cap is not clamped (nor saturated: 0.2 N m
    /// is within the 0.392 N m four thrusters give), one beyond it is clamped to it.
    #[test]
    fn the_torque_cap_at_its_edge() {
        let (p, mut cfg) = ltu();
        cfg.max_torque_nm = Some(0.2);
        let mut a = Allocator::new(&p, &cfg).unwrap();
        let at = a.allocate(&Vec3::new(0.0, 0.0, 0.2));
        assert!(!at.saturated, "{at:?}");
        assert!((at.wrench_achieved_in_body.z - 0.2).abs() < 1e-9);
        let beyond = a.allocate(&Vec3::new(0.0, 0.0, 0.3));
        assert!(beyond.saturated);
        assert!(
            (beyond.wrench_achieved_in_body.z - 0.2).abs() < 1e-9,
            "{beyond:?}"
        );
    }

    #[test]
    fn non_finite_is_all_off_and_counted() {
        let (p, cfg) = ltu();
        let mut a = Allocator::new(&p, &cfg).unwrap();
        let cmd = a.allocate(&Vec3::new(f64::NAN, 0.0, 0.0));
        assert_eq!(cmd.path, AllocPath::FallbackAllOff);
        assert_eq!(cmd.solver_failures, 1);
        assert_eq!(cmd.thrust_n, [0.0; N]);
    }
}
