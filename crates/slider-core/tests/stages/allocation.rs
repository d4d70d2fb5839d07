//! Thrust allocation (Eqs. 17-20) on the LTU layout: hand cases with hand-computed
//! thrusts, seeded property tests against the math and against clarabel, absurd inputs,
//! configuration errors.
//!
//! LTU layout (docs/platform.md), columns of W per newton `[f_x, f_y, tau_z]`:
//! T1 (-1, 0, -0.14), T2 (0, 1, 0.14), T3 (1, 0, 0.14), T4 (0, 1, -0.14),
//! T5 (1, 0, -0.14), T6 (0, -1, 0.14), T7 (-1, 0, 0.14), T8 (0, -1, -0.14); T_max = 0.7 N.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slider_core::actuation::allocation::{
    AllocError, AllocationConfig, Allocator, ClarabelAllocator, SolverChoice,
};
use slider_core::config::ConfigError;
use slider_core::msg::{AllocPath, N_THRUSTERS, ThrustCmd, Vec3};
use slider_core::platform::Platform;

const TMAX: f64 = 0.7;
const N: usize = N_THRUSTERS;

/// W of the LTU layout written out by hand (not taken from the code under test).
fn w_hand() -> [[f64; N]; 3] {
    [
        [-1.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0],
        [0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, -1.0],
        [-0.14, 0.14, 0.14, -0.14, -0.14, 0.14, 0.14, -0.14],
    ]
}

fn wrench_of(t: &[f64; N]) -> [f64; 3] {
    let w = w_hand();
    [0, 1, 2].map(|i| (0..N).map(|l| w[i][l] * t[l]).sum())
}

fn ltu() -> Platform {
    Platform::ltu_slider()
}

fn cfg() -> AllocationConfig {
    AllocationConfig {
        thrust_weights: [1.0; N],
        wrench_weights: [1.0; 3],
        solver: SolverChoice::ActiveSet,
        max_torque_nm: None,
    }
}

fn fast() -> Allocator {
    Allocator::new(&ltu(), &cfg()).unwrap()
}

fn reference() -> ClarabelAllocator {
    ClarabelAllocator::new(&ltu(), &cfg()).unwrap()
}

fn v(w: [f64; 3]) -> Vec3 {
    Vec3::new(w[0], w[1], w[2])
}

fn assert_thrusts(cmd: &ThrustCmd, want: [f64; N], tol: f64) {
    for (l, (&got, &expected)) in cmd.thrust_n.iter().zip(&want).enumerate() {
        assert!(
            (got - expected).abs() <= tol,
            "T{}: got {got} want {expected} (all: {:?})",
            l + 1,
            cmd.thrust_n
        );
    }
}

fn assert_in_box(cmd: &ThrustCmd) {
    for (l, &t) in cmd.thrust_n.iter().enumerate() {
        assert!(
            t.is_finite() && (0.0..=TMAX).contains(&t),
            "T{} = {t}",
            l + 1
        );
    }
}

/// Diagonal weights of a configuration, for computing costs in the tests.
#[derive(Clone, Copy)]
struct Weights {
    r: [f64; N],
    q: [f64; 3],
}

const UNIT: Weights = Weights {
    r: [1.0; N],
    q: [1.0; 3],
};

impl Weights {
    fn config(&self, solver: SolverChoice) -> AllocationConfig {
        AllocationConfig {
            thrust_weights: self.r,
            wrench_weights: self.q,
            solver,
            max_torque_nm: None,
        }
    }
    /// `T^T R T`.
    fn effort(&self, t: &[f64; N]) -> f64 {
        (0..N).map(|l| self.r[l] * t[l] * t[l]).sum()
    }
    /// `(W T - w)^T Q (W T - w)`.
    fn residual2(&self, t: &[f64; N], w: &[f64; 3]) -> f64 {
        let a = wrench_of(t);
        (0..3).map(|i| self.q[i] * (a[i] - w[i]).powi(2)).sum()
    }
    /// `mu = 1e-6 tr(W^T Q W) / tr(R)` (the documented choice), from the hand W.
    fn mu(&self) -> f64 {
        let w = w_hand();
        let tr_wqw: f64 = (0..N)
            .map(|l| (0..3).map(|i| self.q[i] * w[i][l] * w[i][l]).sum::<f64>())
            .sum();
        1e-6 * tr_wqw / self.r.iter().sum::<f64>()
    }
    fn soft_cost(&self, t: &[f64; N], w: &[f64; 3]) -> f64 {
        self.residual2(t, w) + self.mu() * self.effort(t)
    }
    fn random(rng: &mut ChaCha8Rng) -> Self {
        Self {
            r: [0; N].map(|_| rng.random_range(0.3..3.0)),
            q: [0; 3].map(|_| rng.random_range(0.3..3.0)),
        }
    }
}

fn rel_diff(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-12)
}

fn max_thrust_diff(a: &ThrustCmd, b: &ThrustCmd) -> f64 {
    (0..N)
        .map(|l| (a.thrust_n[l] - b.thrust_n[l]).abs())
        .fold(0.0, f64::max)
}

/// Support function of the zonotope `W [0, Tmax]^8`: `max over the box of y^T W T`.
fn support(y: &[f64; 3]) -> f64 {
    let w = w_hand();
    (0..N)
        .map(|l| TMAX * (0..3).map(|i| y[i] * w[i][l]).sum::<f64>().max(0.0))
        .sum()
}

fn random_box_thrusts(rng: &mut ChaCha8Rng) -> [f64; N] {
    let mut t = [0.0; N];
    for x in t.iter_mut() {
        // A quarter of the entries on a bound, so that boundary faces are exercised.
        *x = match rng.random_range(0..8) {
            0 => 0.0,
            1 => TMAX,
            _ => rng.random_range(0.0..TMAX),
        };
    }
    t
}

/// A wrench certainly outside the zonotope: beyond the supporting plane of a random
/// direction `y` by `delta`, plus a random component along the plane.
fn random_infeasible(rng: &mut ChaCha8Rng) -> [f64; 3] {
    loop {
        let y = [0, 1, 2].map(|_| rng.random_range(-1.0..1.0));
        let yy: f64 = y.iter().map(|a| a * a).sum();
        if yy < 0.05 {
            continue;
        }
        let delta = rng.random_range(1e-3..3.0);
        let h = support(&y);
        let mut w = y.map(|a| a * (h + delta) / yy);
        // Add something orthogonal to y (keeps y^T w = h + delta).
        let p = [0, 1, 2].map(|_| rng.random_range(-1.0..1.0));
        let py: f64 = (0..3).map(|i| p[i] * y[i]).sum();
        for i in 0..3 {
            w[i] += p[i] - py / yy * y[i];
        }
        return w;
    }
}

// ---------------------------------------------------------------------------------------
// Hand cases
// ---------------------------------------------------------------------------------------

#[test]
fn forward_force_uses_the_two_rear_thrusters_equally() {
    // f_x = T3 + T5 - T1 - T7 = 0.7 with no torque: T3 = T5 = 0.35 is the minimum norm.
    for cmd in [
        fast().allocate(&v([0.7, 0.0, 0.0])),
        reference().allocate(&v([0.7, 0.0, 0.0])),
    ] {
        let tol = if cmd.path == AllocPath::ActiveSet {
            1e-12
        } else {
            1e-6
        };
        assert_thrusts(&cmd, [0.0, 0.0, 0.35, 0.0, 0.35, 0.0, 0.0, 0.0], tol);
        assert!(!cmd.saturated);
        assert_eq!(cmd.solver_failures, 0);
    }
    assert_eq!(
        fast().allocate(&v([0.7, 0.0, 0.0])).path,
        AllocPath::ActiveSet
    );
}

#[test]
fn pure_torque_uses_four_thrusters_at_a_quarter() {
    // tau = 0.14 (T2 + T3 + T6 + T7) = 0.098 with no force: 0.175 N each.
    let cmd = fast().allocate(&v([0.0, 0.0, 0.098]));
    assert_thrusts(
        &cmd,
        [0.0, 0.175, 0.175, 0.0, 0.0, 0.175, 0.175, 0.0],
        1e-12,
    );
    assert!(!cmd.saturated && cmd.path == AllocPath::ActiveSet);
    // Clockwise: T1, T4, T5, T8.
    let cmd = fast().allocate(&v([0.0, 0.0, -0.098]));
    assert_thrusts(
        &cmd,
        [0.175, 0.0, 0.0, 0.175, 0.175, 0.0, 0.0, 0.175],
        1e-12,
    );
    let cmd = reference().allocate(&v([0.0, 0.0, 0.098]));
    assert_thrusts(&cmd, [0.0, 0.175, 0.175, 0.0, 0.0, 0.175, 0.175, 0.0], 1e-6);
}

#[test]
fn sideways_force_with_torque() {
    // w = (0, 0.35, 0.049). By symmetry guess T3 = T7 = a (torque without f_x),
    // T2 = 0.175 + d, T4 = 0.175 - d (f_y = 0.35), T1 = T5 = T6 = T8 = 0.
    // Torque: 0.14 (2 d) + 0.14 (2 a) = 0.049 -> d + a = 0.175; effort 2 d^2 + 2 a^2 is least
    // at d = a = 0.0875. KKT check, T = clamp(W^T lambda, 0, Tmax) with
    // lambda = (0, 0.175, 0.625): T2 = 0.175 + 0.0875, T4 = 0.175 - 0.0875, T3 = T7 = 0.0875,
    // T6 = T8 = -0.175 +- 0.0875 < 0 -> 0, T1 = T5 = -0.0875 -> 0. Optimal.
    let cmd = fast().allocate(&v([0.0, 0.35, 0.049]));
    assert_thrusts(
        &cmd,
        [0.0, 0.2625, 0.0875, 0.0875, 0.0, 0.0, 0.0875, 0.0],
        1e-12,
    );
    assert!(!cmd.saturated);
}

#[test]
fn full_forward_force_is_feasible_at_the_limit() {
    let cmd = fast().allocate(&v([1.4, 0.0, 0.0]));
    assert_thrusts(&cmd, [0.0, 0.0, 0.7, 0.0, 0.7, 0.0, 0.0, 0.0], 1e-12);
    assert!(!cmd.saturated);
    assert!((cmd.wrench_achieved_in_body - v([1.4, 0.0, 0.0])).amax() <= 1e-9);
    let cmd = reference().allocate(&v([1.4, 0.0, 0.0]));
    assert_thrusts(&cmd, [0.0, 0.0, 0.7, 0.0, 0.7, 0.0, 0.0, 0.0], 1e-5);
    assert!((cmd.wrench_achieved_in_body - v([1.4, 0.0, 0.0])).amax() <= 1e-5);
}

#[test]
fn too_much_forward_force_saturates_at_the_best_achievable() {
    // f_x can be at most 1.4 N; f_y = tau = 0 stay achievable: T3 = T5 = 0.7, the rest 0.
    for mut a in [
        fast(),
        Allocator::new(
            &ltu(),
            &AllocationConfig {
                solver: SolverChoice::Clarabel,
                ..cfg()
            },
        )
        .unwrap(),
    ] {
        let cmd = a.allocate(&v([2.0, 0.0, 0.0]));
        assert!(cmd.saturated);
        let tol = if cmd.path == AllocPath::ActiveSet {
            1e-12
        } else {
            1e-6
        };
        assert_thrusts(&cmd, [0.0, 0.0, 0.7, 0.0, 0.7, 0.0, 0.0, 0.0], tol);
        assert!((cmd.wrench_achieved_in_body - v([1.4, 0.0, 0.0])).amax() <= 2.0 * tol);
    }
}

#[test]
fn too_much_torque_saturates_at_four_full_thrusters() {
    // Largest counter-clockwise torque: T2, T3, T6, T7 full, 4 x 0.7 x 0.14 = 0.392 N m.
    let cmd = fast().allocate(&v([0.0, 0.0, 1.0]));
    assert!(cmd.saturated && cmd.path == AllocPath::ActiveSet);
    assert_thrusts(&cmd, [0.0, 0.7, 0.7, 0.0, 0.0, 0.7, 0.7, 0.0], 1e-12);
    assert!((cmd.wrench_achieved_in_body[2] - 0.392).abs() < 1e-12);
}

#[test]
fn zero_wrench_is_all_off_and_solved() {
    let cmd = fast().allocate(&v([0.0, 0.0, 0.0]));
    assert_eq!(cmd.thrust_n, [0.0; N]);
    assert!(!cmd.saturated && cmd.path == AllocPath::ActiveSet && cmd.solver_failures == 0);
}

#[test]
fn clarabel_choice_always_answers_with_clarabel() {
    let c = AllocationConfig {
        solver: SolverChoice::Clarabel,
        ..cfg()
    };
    let mut a = Allocator::new(&ltu(), &c).unwrap();
    assert!(!a.uses_active_set());
    for w in [[0.7, 0.0, 0.0], [3.0, -2.0, 0.5], [0.1, 0.2, -0.01]] {
        assert_eq!(a.allocate(&v(w)).path, AllocPath::Clarabel);
    }
    assert_eq!(a.stats().clarabel, 3);
}

#[test]
fn thrust_weights_shift_the_effort() {
    // R = diag(1, 1, 4, 1, 1, 1, 1, 1), w = (0.7, 0, 0): T3 is expensive, so T5 = b takes
    // more than T3 = a (a + b = 0.7), and the torque 0.14 (a - b) is cancelled by
    // T2 = T6 = c (0.28 c = 0.14 (b - a), no f_y). Minimise 4 a^2 + b^2 + 2 c^2:
    // f(a) = 4 a^2 + (0.7 - a)^2 + (0.7 - 2 a)^2 / 2, f'(a) = 14 a - 2.8 = 0 -> a = 0.2,
    // b = 0.5, c = 0.15. KKT: lambda = (0.65, 0, 0.15 / 0.14): T3 = (0.65 + 0.15) / 4 = 0.2,
    // T5 = 0.65 - 0.15 = 0.5, T2 = T6 = 0.15, the others negative -> 0.
    let c = AllocationConfig {
        thrust_weights: [1.0, 1.0, 4.0, 1.0, 1.0, 1.0, 1.0, 1.0],
        ..cfg()
    };
    let want = [0.0, 0.15, 0.2, 0.0, 0.5, 0.15, 0.0, 0.0];
    let cmd = Allocator::new(&ltu(), &c)
        .unwrap()
        .allocate(&v([0.7, 0.0, 0.0]));
    assert_thrusts(&cmd, want, 1e-12);
    let cmd = ClarabelAllocator::new(&ltu(), &c)
        .unwrap()
        .allocate(&v([0.7, 0.0, 0.0]));
    assert_thrusts(&cmd, want, 1e-6);
}

// ---------------------------------------------------------------------------------------
// Seeded property tests
// ---------------------------------------------------------------------------------------

/// The three allocators a property test compares: the default (active set), the clarabel
/// reference with its polishing, and raw clarabel.
fn trio(wts: &Weights) -> (Allocator, ClarabelAllocator, ClarabelAllocator) {
    let a = Allocator::new(&ltu(), &wts.config(SolverChoice::ActiveSet)).unwrap();
    let c = ClarabelAllocator::new(&ltu(), &wts.config(SolverChoice::Clarabel)).unwrap();
    let mut raw = ClarabelAllocator::new(&ltu(), &wts.config(SolverChoice::Clarabel)).unwrap();
    raw.set_polish(false);
    (a, c, raw)
}

#[test]
fn soft_effort_weight_is_the_documented_formula() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for wts in [UNIT, Weights::random(&mut rng), Weights::random(&mut rng)] {
        let a = Allocator::new(&ltu(), &wts.config(SolverChoice::ActiveSet)).unwrap();
        assert!(rel_diff(a.soft_effort_weight(), wts.mu()) < 1e-14);
        let c = ClarabelAllocator::new(&ltu(), &wts.config(SolverChoice::Clarabel)).unwrap();
        assert!(rel_diff(c.soft_effort_weight(), wts.mu()) < 1e-14);
    }
    // Unit weights: tr(W^T W) = 8 (1 + 0.14^2), tr(R) = 8.
    assert!(rel_diff(UNIT.mu(), 1e-6 * (1.0 + 0.14 * 0.14)) < 1e-14);
}

/// The largest thrust difference between the active-set answer and clarabel's answers
/// that were polished, on 200 fresh commands (feasible and saturated, alternating), and
/// how many of them were polished.
fn polished_gap(a: &mut Allocator, c: &mut ClarabelAllocator, rng: &mut ChaCha8Rng) -> (f64, u64) {
    let mut gap = 0.0f64;
    let mut n = 0;
    for i in 0..200 {
        let w = if i % 2 == 0 {
            wrench_of(&random_box_thrusts(rng))
        } else {
            random_infeasible(rng)
        };
        let before = c.stats().polished;
        let (x, y) = (a.allocate(&v(w)), c.allocate(&v(w)));
        if c.stats().polished > before {
            gap = gap.max(max_thrust_diff(&x, &y));
            n += 1;
        }
    }
    (gap, n)
}

/// Clarabel's answers are replaced by their exact form (the active set read off the
/// interior point, then the closed-form solve) unless that guess fails the KKT check,
/// which happens at near-degenerate active sets (8 of the 2000 feasible commands of seed
/// 1): at least 99 %. The strictly convex problem has one answer, so on fresh commands
/// both exact solvers agree far below the 1e-6 of the comparisons above.
fn assert_polished_agrees(a: &mut Allocator, c: &mut ClarabelAllocator, rng: &mut ChaCha8Rng) {
    let st = c.stats();
    assert!(100 * st.polished >= 99 * st.solves, "{st:?}");
    let (gap, n) = polished_gap(a, c, rng);
    assert!(n >= 190 && gap <= 1e-10, "{n} polished, gap {gap:e}");
}

#[test]
fn random_feasible_wrenches_are_met_exactly_with_least_effort() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let weights = [UNIT, Weights::random(&mut rng), Weights::random(&mut rng)];
    for (k, wts) in weights.iter().enumerate() {
        let (mut a, mut c, mut raw) = trio(wts);
        let samples = if k == 0 { 2000 } else { 500 };
        for _ in 0..samples {
            let t_gen = random_box_thrusts(&mut rng);
            let w = wrench_of(&t_gen);
            let x = a.allocate(&v(w));
            assert_in_box(&x);
            assert!(!x.saturated, "w = {w:?} is W T of an in-box T");
            assert_eq!(x.path, AllocPath::ActiveSet, "w = {w:?}");
            assert_eq!(x.solver_failures, 0);
            let got = wrench_of(&x.thrust_n);
            for i in 0..3 {
                assert!((got[i] - w[i]).abs() <= 1e-9, "W T = {got:?}, w = {w:?}");
                assert!((x.wrench_achieved_in_body[i] - got[i]).abs() <= 1e-12);
            }
            // The generating T is feasible, so the answer cannot need more effort.
            assert!(wts.effort(&x.thrust_n) <= wts.effort(&t_gen) + 1e-12);
            // clarabel (reference, polished): same thrusts and cost.
            let y = c.allocate(&v(w));
            assert!(!y.saturated && y.path == AllocPath::Clarabel && y.solver_failures == 0);
            assert!(
                max_thrust_diff(&x, &y) <= 1e-6,
                "w {w:?}: {:?} vs {:?}",
                x.thrust_n,
                y.thrust_n
            );
            assert!(rel_diff(wts.effort(&x.thrust_n), wts.effort(&y.thrust_n)) <= 1e-8);
            // Raw interior-point answer: the same cost to 1e-8 and close thrusts.
            let z = raw.allocate(&v(w));
            assert!(!z.saturated);
            assert!(rel_diff(wts.effort(&x.thrust_n), wts.effort(&z.thrust_n)) <= 1e-8);
            assert!(
                max_thrust_diff(&x, &z) <= 1e-5,
                "w {w:?}: {:?} vs raw {:?}",
                x.thrust_n,
                z.thrust_n
            );
        }
        assert_eq!(a.stats().active_set_rejected, 0);
        // polishing off means raw interior-point answers
        assert_eq!(raw.stats().polished, 0);
        assert_polished_agrees(&mut a, &mut c, &mut rng);
    }
}

#[test]
fn random_saturated_wrenches_give_the_best_achievable() {
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let weights = [UNIT, Weights::random(&mut rng), Weights::random(&mut rng)];
    for (k, wts) in weights.iter().enumerate() {
        let (mut a, mut c, mut raw) = trio(wts);
        let samples = if k == 0 { 2000 } else { 500 };
        for _ in 0..samples {
            let w = random_infeasible(&mut rng);
            let x = a.allocate(&v(w));
            assert_in_box(&x);
            assert!(x.saturated, "w = {w:?} is outside the zonotope");
            assert_eq!(x.path, AllocPath::ActiveSet, "w = {w:?}");
            assert_eq!(x.solver_failures, 0);
            let jx = wts.soft_cost(&x.thrust_n, &w);
            // Reference clarabel (polished): same thrusts and cost.
            let y = c.allocate(&v(w));
            assert!(y.saturated && y.path == AllocPath::Clarabel && y.solver_failures == 0);
            assert!(
                max_thrust_diff(&x, &y) <= 1e-6,
                "w {w:?}: {:?} vs {:?}",
                x.thrust_n,
                y.thrust_n
            );
            assert!(rel_diff(jx, wts.soft_cost(&y.thrust_n, &w)) <= 1e-8);
            // Raw interior point: same cost to 1e-8, never better than the exact answer.
            // (Its thrusts can differ by up to ~1e-3 N along directions the cost hardly sees:
            // see the module doc of the allocator.)
            let z = raw.allocate(&v(w));
            let jz = wts.soft_cost(&z.thrust_n, &w);
            assert!(z.saturated && rel_diff(jx, jz) <= 1e-8);
            assert!(jx <= jz + 1e-12 * jz, "exact {jx} vs raw clarabel {jz}");
            // No thrust vector in the box does better (random samples), so no feasible T
            // has a smaller weighted residual than the answer's, up to the effort term.
            for _ in 0..50 {
                let t = random_box_thrusts(&mut rng);
                assert!(jx <= wts.soft_cost(&t, &w) + 1e-12);
                assert!(
                    wts.residual2(&x.thrust_n, &w)
                        <= wts.residual2(&t, &w) + wts.mu() * wts.effort(&t) + 1e-12
                );
            }
            // Nor does any small move inside the box (local optimality).
            for _ in 0..20 {
                let eps = if rng.random_range(0..2) == 0 {
                    1e-3
                } else {
                    1e-6
                };
                let mut t = x.thrust_n;
                for tl in t.iter_mut() {
                    *tl = (*tl + eps * rng.random_range(-1.0..1.0)).clamp(0.0, TMAX);
                }
                assert!(jx <= wts.soft_cost(&t, &w) + 1e-14 * jx.max(1.0));
            }
        }
        assert_eq!(a.stats().active_set_rejected, 0);
        // polishing off means raw interior-point answers
        assert_eq!(raw.stats().polished, 0);
        assert_polished_agrees(&mut a, &mut c, &mut rng);
    }
}

#[test]
fn random_wrenches_around_the_edge_agree_with_clarabel() {
    // Uniform in a box somewhat larger than what the thrusters can give: about half the
    // commands are feasible.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let (mut a, mut c, _) = trio(&UNIT);
    let mut n_saturated = 0;
    for _ in 0..3000 {
        let w = [
            rng.random_range(-2.0..2.0),
            rng.random_range(-2.0..2.0),
            rng.random_range(-0.5..0.5),
        ];
        let x = a.allocate(&v(w));
        let y = c.allocate(&v(w));
        assert_in_box(&x);
        assert_eq!(x.saturated, y.saturated, "w = {w:?}");
        assert!(
            max_thrust_diff(&x, &y) <= 1e-6,
            "w {w:?}: {:?} vs {:?}",
            x.thrust_n,
            y.thrust_n
        );
        if !x.saturated {
            assert!((x.wrench_achieved_in_body - v(w)).amax() <= 1e-9);
        }
        n_saturated += usize::from(x.saturated);
    }
    assert!(
        (500..2500).contains(&n_saturated),
        "{n_saturated} of 3000 saturated"
    );
}

#[test]
fn allocation_is_deterministic() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let ws: Vec<[f64; 3]> = (0..500)
        .map(|_| {
            [
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-1.0..1.0),
            ]
        })
        .collect();
    let run = || {
        let mut a = fast();
        ws.iter().map(|w| a.allocate(&v(*w))).collect::<Vec<_>>()
    };
    let (r1, r2) = (run(), run());
    for (x, y) in r1.iter().zip(&r2) {
        assert_eq!(x.thrust_n.map(f64::to_bits), y.thrust_n.map(f64::to_bits));
        assert_eq!(x.path, y.path);
    }
}

// ---------------------------------------------------------------------------------------
// Absurd inputs
// ---------------------------------------------------------------------------------------

#[test]
fn non_finite_commands_turn_every_thruster_off_and_count_a_failure() {
    let bad = [
        [f64::NAN, 0.0, 0.0],
        [0.0, f64::INFINITY, 0.0],
        [0.0, 0.0, f64::NEG_INFINITY],
        [f64::NAN, f64::NAN, f64::NAN],
        [1.0, f64::NAN, 1e300],
    ];
    for w in bad {
        let mut fast_alloc = fast();
        let mut clarabel = reference();
        for cmd in [fast_alloc.allocate(&v(w)), clarabel.allocate(&v(w))] {
            assert_eq!(cmd.thrust_n, [0.0; N], "w = {w:?}");
            assert_eq!(cmd.path, AllocPath::FallbackAllOff);
            assert_eq!(cmd.solver_failures, 1);
            assert!(!cmd.saturated);
            assert_eq!(cmd.wrench_achieved_in_body, Vec3::zeros());
        }
        assert_eq!(fast_alloc.stats().fallback_all_off, 1);
        assert_eq!(fast_alloc.stats().solver_failures, 1);
    }
}

#[test]
fn huge_commands_are_scaled_down_keeping_their_direction() {
    // Axis capacities by hand: |f_x|, |f_y| <= 2 x 0.7 = 1.4 N, |tau| <= 4 x 0.098 = 0.392 N m.
    let cap = [1.4, 1.4, 0.392];
    let a = fast();
    let c = a.wrench_capacity_in_body();
    for i in 0..3 {
        assert!((c[i] - cap[i]).abs() < 1e-12);
    }
    let huge = [
        [1e12, 0.0, 0.0],
        [1e300, -1e300, 1e300],
        [f64::MAX, f64::MAX, -f64::MAX],
        [-1e20, 3e19, 1e-300],
        [0.0, 0.0, -1e200],
        [200.0, 0.0, 0.0],
    ];
    for w in huge {
        let ratio = (0..3)
            .map(|i| w[i].abs() / (100.0 * cap[i]))
            .fold(0.0, f64::max);
        assert!(ratio > 1.0);
        let scaled = w.map(|x| x / ratio);
        let mut alloc = fast();
        let x = alloc.allocate(&v(w));
        assert_in_box(&x);
        assert!(
            x.saturated && x.solver_failures == 0 && x.path == AllocPath::ActiveSet,
            "{w:?}"
        );
        assert_eq!(alloc.stats().preconditioned, 1);
        let y = fast().allocate(&v(scaled));
        assert!(
            max_thrust_diff(&x, &y) <= 1e-12,
            "{w:?}: {:?} vs {:?}",
            x.thrust_n,
            y.thrust_n
        );
        let z = reference().allocate(&v(w));
        assert_in_box(&z);
        assert!(z.saturated && z.solver_failures == 0);
        assert!(
            max_thrust_diff(&x, &z) <= 1e-6,
            "{w:?}: {:?} vs {:?}",
            x.thrust_n,
            z.thrust_n
        );
    }
    // Straight ahead: T3 = T5 full, as for any f_x beyond 1.4 N.
    let x = fast().allocate(&v([1e12, 0.0, 0.0]));
    assert_thrusts(&x, [0.0, 0.0, 0.7, 0.0, 0.7, 0.0, 0.0, 0.0], 1e-12);
    // Below 100 x capacity nothing is scaled: 139 N forward is just saturated.
    let mut alloc = fast();
    alloc.allocate(&v([139.0, 0.0, 0.0]));
    assert_eq!(alloc.stats().preconditioned, 0);
}

// ---------------------------------------------------------------------------------------
// Configuration
// ---------------------------------------------------------------------------------------

#[test]
fn bad_weights_are_refused_naming_key_and_value() {
    let cases: [(usize, f64, &str); 4] = [
        (3, 0.0, "0.0"),
        (0, -1.0, "-1.0"),
        (7, f64::NAN, "NaN"),
        (5, f64::INFINITY, "inf"),
    ];
    for (l, value, shown) in cases {
        let mut c = cfg();
        c.thrust_weights[l] = value;
        let key = format!("allocation.thrust_weights[{l}]");
        for err in [
            Allocator::new(&ltu(), &c).err().unwrap(),
            ClarabelAllocator::new(&ltu(), &c).err().unwrap(),
        ] {
            match &err {
                AllocError::Config(ConfigError {
                    key: k, value: v, ..
                }) => {
                    assert_eq!(k, &key);
                    assert_eq!(v, shown);
                }
                other => panic!("unexpected {other:?}"),
            }
            let msg = err.to_string();
            assert!(msg.contains(&key) && msg.contains(shown), "{msg}");
        }
    }
    let mut c = cfg();
    c.wrench_weights[2] = -0.5;
    let err = Allocator::new(&ltu(), &c).err().unwrap();
    assert_eq!(
        err,
        AllocError::Config(ConfigError {
            key: "allocation.wrench_weights[2]".into(),
            value: "-0.5".into(),
            rule: "in [0.000001, 1000000]".into()
        })
    );
}

#[test]
fn config_reads_from_toml() {
    let c: AllocationConfig = toml::from_str(
        "thrust_weights = [1, 1, 1, 1, 1, 1, 1, 1]\nwrench_weights = [1, 1, 10]\nsolver = \"clarabel\"",
    )
    .unwrap();
    assert_eq!(c.solver, SolverChoice::Clarabel);
    assert_eq!(c.wrench_weights, [1.0, 1.0, 10.0]);
    let c: AllocationConfig =
        toml::from_str("thrust_weights = [1, 1, 1, 1, 1, 1, 1, 1]\nwrench_weights = [1, 1, 1]")
            .unwrap();
    assert_eq!(c.solver, SolverChoice::ActiveSet);
    assert!(
        toml::from_str::<AllocationConfig>("thrust_weights = [1]\nwrench_weights = [1, 1, 1]")
            .is_err()
    );
}

#[test]
fn stats_count_paths_saturation_and_failures() {
    let mut a = fast();
    a.allocate(&v([0.7, 0.0, 0.0]));
    a.allocate(&v([2.0, 0.0, 0.0]));
    a.allocate(&v([f64::NAN, 0.0, 0.0]));
    let s = a.stats();
    assert_eq!(
        (
            s.solves,
            s.active_set,
            s.saturated,
            s.fallback_all_off,
            s.solver_failures
        ),
        (3, 2, 1, 1, 1)
    );
    a.reset();
    assert_eq!(a.stats().solves, 0);
}

#[test]
fn wrenches_of_box_corners_are_met_on_the_edge() {
    // W T for T in {0, Tmax/2, Tmax}^8: many of these lie exactly on the boundary of what
    // the thrusters can give (faces, edges, corners of the zonotope), the hardest case for
    // deciding feasibility. Whatever path answers, the wrench must be met to 1e-9.
    let mut a = fast();
    let mut worst = 0.0_f64;
    let mut n_sat = 0;
    for code in 0..3_usize.pow(8) {
        let mut t = [0.0; N];
        let mut k = code;
        for tl in t.iter_mut() {
            *tl = [0.0, 0.5 * TMAX, TMAX][k % 3];
            k /= 3;
        }
        let w = wrench_of(&t);
        let x = a.allocate(&v(w));
        assert_in_box(&x);
        assert_eq!(x.solver_failures, 0, "w = {w:?}");
        let r = (x.wrench_achieved_in_body - v(w)).amax();
        worst = worst.max(r);
        assert!(r <= 1e-9, "w = {w:?}: residual {r:e}, {x:?}");
        // Just outside (or inside) by up to 1e-8 of the wrench: met to that distance.
        for s in [1.0 + 1e-8, 1.0 + 1e-11, 1.0 - 1e-11] {
            let ws = w.map(|x| x * s);
            let x = a.allocate(&v(ws));
            assert_in_box(&x);
            assert_eq!(x.solver_failures, 0, "w = {ws:?}");
            let r = (x.wrench_achieved_in_body - v(ws)).amax();
            if x.saturated {
                // Beyond the edge the soft problem's effort term moves the answer by O(mu).
                assert!(r <= 1e-5, "w = {ws:?}: residual {r:e}, {x:?}");
                n_sat += 1;
            } else {
                assert!(r <= 1e-9, "w = {ws:?}: residual {r:e}, {x:?}");
            }
        }
    }
    println!("worst {worst:e}, saturated {n_sat}, {:?}", a.stats());
}

#[test]
fn allocators_can_move_to_worker_threads() {
    // Batch runs put one pipeline per thread.
    fn is_send<T: Send>() {}
    is_send::<Allocator>();
    is_send::<ClarabelAllocator>();
    let mut a = fast();
    let cmd = std::thread::spawn(move || a.allocate(&v([0.7, 0.0, 0.0])))
        .join()
        .unwrap();
    assert_thrusts(&cmd, [0.0, 0.0, 0.35, 0.0, 0.35, 0.0, 0.0, 0.0], 1e-12);
}

#[test]
fn table_1_geometry_reaches_0_392_n_m_and_the_torque_cap_limits_it() {
    // Torque authority (the paper's Fig. 12 text lists levels up to 0.196 N m). By Table 1
    // and docs/platform.md's layout, T1, T4, T5, T8 each give -0.7 N x 0.14 m = -0.098 N m and
    // their forces cancel in pairs (T1 -X with T5 +X, T4 +Y with T8 -Y), so a pure torque
    // of -4 x 0.098 = -0.392 N m is reachable with all four fully open, and +0.392 N m
    // with T2, T3, T6, T7.
    let mut a = fast();
    let cmd = a.allocate(&v([0.0, 0.0, -0.392]));
    assert!(!cmd.saturated, "0.392 N m is inside the thrusters' reach");
    assert_thrusts(&cmd, [0.7, 0.0, 0.0, 0.7, 0.7, 0.0, 0.0, 0.7], 1e-9);
    let cmd = a.allocate(&v([0.0, 0.0, 0.392]));
    assert_thrusts(&cmd, [0.0, 0.7, 0.7, 0.0, 0.0, 0.7, 0.7, 0.0], 1e-9);
    // With allocation.max_torque_nm = 0.196 the same demand is clamped to 0.196 N m
    // (half of each of the four thrusters, minimum norm) and flagged as saturated.
    let mut capped = Allocator::new(
        &ltu(),
        &AllocationConfig {
            max_torque_nm: Some(0.196),
            ..cfg()
        },
    )
    .unwrap();
    let cmd = capped.allocate(&v([0.0, 0.0, 0.392]));
    assert!(cmd.saturated);
    assert_thrusts(&cmd, [0.0, 0.35, 0.35, 0.0, 0.0, 0.35, 0.35, 0.0], 1e-9);
    assert!((cmd.wrench_achieved_in_body.z - 0.196).abs() < 1e-9);
    // Below the cap nothing changes, byte for byte.
    let below = v([0.3, -0.2, -0.15]);
    let (c1, c2) = (capped.allocate(&below), fast().allocate(&below));
    assert_eq!(c1.thrust_n, c2.thrust_n);
    assert!(!c1.saturated);
    // A cap outside (0, 10] N m is refused with the key and the value.
    for bad in [0.0, -0.1, 11.0, f64::NAN] {
        let err = Allocator::new(
            &ltu(),
            &AllocationConfig {
                max_torque_nm: Some(bad),
                ..cfg()
            },
        )
        .err()
        .expect("refused");
        let text = err.to_string();
        assert!(text.contains("allocation.max_torque_nm"), "{text}");
        assert!(text.contains(&bad.to_string()), "{text}");
    }
}
