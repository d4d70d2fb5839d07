//! Allocation with changed per-thruster limits (known thruster faults): a stuck-closed
//! thruster is never commanded, a stuck-open one is a constant the others compensate, a
//! degraded one stays below its fraction of T_max, and the fast active-set path still
//! agrees with clarabel on the changed box (seeded random commands and limits).
//!
//! LTU layout (docs/platform.md), columns of W per newton `[f_x, f_y, tau_z]`:
//! T1 (-1, 0, -0.14), T2 (0, 1, 0.14), T3 (1, 0, 0.14), T4 (0, 1, -0.14),
//! T5 (1, 0, -0.14), T6 (0, -1, 0.14), T7 (-1, 0, 0.14), T8 (0, -1, -0.14); T_max = 0.7 N.

// Parallel fixed-size arrays (x, y, theta; eight thrusters) read more plainly with index
// loops, as in the library.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slider_core::actuation::allocation::{
    AllocError, AllocationConfig, Allocator, ClarabelAllocator, SolverChoice,
};
use slider_core::msg::{AllocPath, N_THRUSTERS, ThrustCmd, Vec3};
use slider_core::platform::Platform;

const TMAX: f64 = 0.7;
const N: usize = N_THRUSTERS;
type Limits = [(f64, f64); N];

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

fn v(w: [f64; 3]) -> Vec3 {
    Vec3::new(w[0], w[1], w[2])
}

fn cfg(solver: SolverChoice) -> AllocationConfig {
    AllocationConfig {
        thrust_weights: [1.0; N],
        wrench_weights: [1.0; 3],
        solver,
        max_torque_nm: None,
    }
}

fn fast() -> Allocator {
    Allocator::new(&Platform::ltu_slider(), &cfg(SolverChoice::ActiveSet)).unwrap()
}

fn reference() -> ClarabelAllocator {
    ClarabelAllocator::new(&Platform::ltu_slider(), &cfg(SolverChoice::Clarabel)).unwrap()
}

fn nominal() -> Limits {
    [(0.0, TMAX); N]
}

fn assert_in(cmd: &ThrustCmd, lim: &Limits) {
    for l in 0..N {
        let t = cmd.thrust_n[l];
        assert!(
            t.is_finite() && lim[l].0 <= t && t <= lim[l].1,
            "T{} = {t} outside {:?} (all {:?})",
            l + 1,
            lim[l],
            cmd.thrust_n
        );
    }
}

/// `T^T T` (unit weights).
fn effort(t: &[f64; N]) -> f64 {
    t.iter().map(|x| x * x).sum()
}

/// Soft cost with unit weights: `|W T - w|^2 + mu |T|^2`, `mu = 1e-6 (1 + 0.14^2)`.
fn soft_cost(t: &[f64; N], w: &[f64; 3]) -> f64 {
    let a = wrench_of(t);
    let mu = 1e-6 * (1.0 + 0.14 * 0.14);
    (0..3).map(|i| (a[i] - w[i]).powi(2)).sum::<f64>() + mu * effort(t)
}

/// Random limits: each thruster nominal, stuck closed, stuck open, degraded, or a random
/// interval.
fn random_limits(rng: &mut ChaCha8Rng) -> Limits {
    let mut lim = nominal();
    for x in lim.iter_mut() {
        *x = match rng.random_range(0..10) {
            0 => (0.0, 0.0),
            1 => (TMAX, TMAX),
            2 => (0.0, rng.random_range(0.0..1.0) * TMAX),
            3 => {
                let a = rng.random_range(0.0..TMAX);
                let b = rng.random_range(0.0..TMAX);
                (a.min(b), a.max(b))
            }
            _ => (0.0, TMAX),
        };
    }
    lim
}

fn random_in(rng: &mut ChaCha8Rng, lim: &Limits) -> [f64; N] {
    let mut t = [0.0; N];
    for l in 0..N {
        let (lo, hi) = lim[l];
        t[l] = match rng.random_range(0..6) {
            0 => lo,
            1 => hi,
            _ => lo + (hi - lo) * rng.random_range(0.0..1.0),
        };
    }
    t
}

#[test]
fn nominal_limits_set_explicitly_change_nothing_bit_for_bit() {
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    let mut a = fast();
    let mut b = fast();
    b.set_thrust_limits(&[(0.0, 0.7); N]).unwrap();
    let mut c = reference();
    let mut d = reference();
    d.set_thrust_limits(&nominal()).unwrap();
    for _ in 0..500 {
        let w = [0, 1, 2].map(|i| rng.random_range(-2.0..2.0) * if i == 2 { 0.3 } else { 1.0 });
        assert_eq!(a.allocate(&v(w)), b.allocate(&v(w)), "w = {w:?}");
        assert_eq!(c.allocate(&v(w)), d.allocate(&v(w)), "w = {w:?}");
    }
}

#[test]
fn a_stuck_closed_thruster_allocation_knows_of_is_never_commanded() {
    // T3 (+X at the rear right) closed: forward force must come from T5 alone, whose torque
    // (-0.14 per newton) needs a counter-torque: the answer still meets w where it can.
    let mut rng = ChaCha8Rng::seed_from_u64(62);
    for l_dead in 0..N {
        let mut lim = nominal();
        lim[l_dead] = (0.0, 0.0);
        let mut a = fast();
        a.set_thrust_limits(&lim).unwrap();
        let mut c = reference();
        c.set_thrust_limits(&lim).unwrap();
        for _ in 0..300 {
            let w = [
                rng.random_range(-1.6..1.6),
                rng.random_range(-1.6..1.6),
                rng.random_range(-0.45..0.45),
            ];
            for cmd in [a.allocate(&v(w)), c.allocate(&v(w))] {
                assert_eq!(cmd.thrust_n[l_dead], 0.0, "T{} for w = {w:?}", l_dead + 1);
                assert_in(&cmd, &lim);
                assert_ne!(cmd.path, AllocPath::FallbackAllOff);
            }
        }
    }
}

#[test]
fn pure_forward_force_without_t3_is_met_by_t5_and_a_counter_torque() {
    // w = (0.35, 0, 0), T3 out. Least-norm solution on the remaining seven, by hand: the
    // forward thrust is T5 - T1 - T7 = 0.35, torque -0.14 (T1 + T5 + T4 + T8) + 0.14 (T2 +
    // T6 + T7) = 0, f_y = T2 + T4 - T6 - T8 = 0. By symmetry T1 = 0 and T7 = 0 (they
    // oppose f_x and cost effort), T5 = 0.35; the torque 0.049 comes from T2, T6 (+) with
    // f_y = 0: T2 = T6 = 0.175 (T4 = T8 = 0 would add negative torque).
    let mut lim = nominal();
    lim[2] = (0.0, 0.0);
    let mut a = fast();
    a.set_thrust_limits(&lim).unwrap();
    let cmd = a.allocate(&v([0.35, 0.0, 0.0]));
    assert!(!cmd.saturated);
    let want = [0.0, 0.175, 0.0, 0.0, 0.35, 0.175, 0.0, 0.0];
    for l in 0..N {
        assert!(
            (cmd.thrust_n[l] - want[l]).abs() < 1e-12,
            "T{}: {:?}",
            l + 1,
            cmd.thrust_n
        );
    }
}

#[test]
fn a_stuck_open_thruster_is_a_constant_the_others_compensate() {
    // T1 stuck open gives (-0.7, 0, -0.098); holding still (w = 0) needs the other seven to
    // give b = (0.7, 0, 0.098) with least effort. By hand: the unconstrained least-norm
    // answer (M = W_F W_F^T = [[3, 0, -0.14], [0, 4, 0], [-0.14, 0, 0.1372]], lambda =
    // (0.28, 0, 1)) makes T4, T7, T8 negative; with those at 0 the rest (T2, T3, T5, T6)
    // has M = diag(2, 2, 0.0784), lambda = (0.35, 0, 1.25): T2 = T6 = 0.175,
    // T3 = 0.525, T5 = 0.175, and T4, T7, T8 have multipliers -0.175 < 0 (stay at 0).
    let mut lim = nominal();
    lim[0] = (TMAX, TMAX);
    let want = [TMAX, 0.175, 0.525, 0.0, 0.175, 0.175, 0.0, 0.0];
    let mut a = fast();
    a.set_thrust_limits(&lim).unwrap();
    let mut c = reference();
    c.set_thrust_limits(&lim).unwrap();
    for (cmd, tol) in [
        (a.allocate(&v([0.0; 3])), 1e-12),
        (c.allocate(&v([0.0; 3])), 1e-6),
    ] {
        assert!(!cmd.saturated && cmd.solver_failures == 0, "{cmd:?}");
        assert_eq!(cmd.thrust_n[0], TMAX);
        for l in 0..N {
            assert!(
                (cmd.thrust_n[l] - want[l]).abs() <= tol,
                "T{}: {cmd:?}",
                l + 1
            );
        }
    }
}

#[test]
fn a_degraded_thruster_stays_below_its_fraction() {
    // T3 at 40 % (hi = 0.28 N). Pure forward 0.5 N: the nominal answer T3 = T5 = 0.25 is
    // inside the new box and stays. 0.6 N: still feasible (e.g. T3 = 0.28, T5 = 0.32 and
    // T2 = T6 = 0.02 for the torque), so it is met exactly with T3 <= 0.28. 1.2 N: at most
    // T3 + T5 = 0.28 + 0.7 = 0.98 N can go forward with the torque cancelled (by
    // T2 = T6 = 0.21), so the command saturates with T3 on its new bound.
    let mut lim = nominal();
    lim[2] = (0.0, 0.4 * TMAX);
    let mut a = fast();
    a.set_thrust_limits(&lim).unwrap();
    let cmd = a.allocate(&v([0.5, 0.0, 0.0]));
    assert!(!cmd.saturated);
    assert!((cmd.thrust_n[2] - 0.25).abs() < 1e-12 && (cmd.thrust_n[4] - 0.25).abs() < 1e-12);
    let cmd = a.allocate(&v([0.6, 0.0, 0.0]));
    assert_in(&cmd, &lim);
    assert!(
        !cmd.saturated,
        "0.6 N forward stays feasible with T3 <= 0.28"
    );
    let got = wrench_of(&cmd.thrust_n);
    assert!((got[0] - 0.6).abs() < 1e-9 && got[1].abs() < 1e-9 && got[2].abs() < 1e-9);
    let cmd = a.allocate(&v([1.2, 0.0, 0.0]));
    assert!(cmd.saturated);
    assert_in(&cmd, &lim);
    assert_eq!(cmd.thrust_n[2], lim[2].1);
    assert!(wrench_of(&cmd.thrust_n)[0] <= 0.98 + 1e-9);
}

#[test]
fn random_limits_active_set_matches_clarabel() {
    let mut rng = ChaCha8Rng::seed_from_u64(63);
    let mut active = 0usize;
    let mut total = 0usize;
    for _ in 0..60 {
        let lim = random_limits(&mut rng);
        let mut a = fast();
        a.set_thrust_limits(&lim).unwrap();
        assert_eq!(a.thrust_limits(), lim);
        let mut c = reference();
        c.set_thrust_limits(&lim).unwrap();
        for k in 0..60 {
            // Half feasible by construction (W T of an in-box T), half arbitrary.
            let (w, feasible) = if k % 2 == 0 {
                (wrench_of(&random_in(&mut rng, &lim)), true)
            } else {
                (
                    [
                        rng.random_range(-2.0..2.0),
                        rng.random_range(-2.0..2.0),
                        rng.random_range(-0.5..0.5),
                    ],
                    false,
                )
            };
            let x = a.allocate(&v(w));
            let y = c.allocate(&v(w));
            assert_in(&x, &lim);
            assert_in(&y, &lim);
            assert_eq!(x.solver_failures, 0, "w {w:?} lim {lim:?}");
            assert_eq!(y.solver_failures, 0, "w {w:?} lim {lim:?}");
            total += 1;
            active += usize::from(x.path == AllocPath::ActiveSet);
            if feasible {
                assert!(!x.saturated && !y.saturated, "w {w:?} lim {lim:?}");
                let got = wrench_of(&x.thrust_n);
                for i in 0..3 {
                    assert!((got[i] - w[i]).abs() <= 1e-9, "{got:?} vs {w:?}");
                }
            }
            assert_eq!(x.saturated, y.saturated, "w {w:?} lim {lim:?}");
            let diff = (0..N)
                .map(|l| (x.thrust_n[l] - y.thrust_n[l]).abs())
                .fold(0.0, f64::max);
            assert!(
                diff <= 1e-6,
                "w {w:?} lim {lim:?}: {:?} vs {:?}",
                x.thrust_n,
                y.thrust_n
            );
            if x.saturated {
                let (jx, jy) = (soft_cost(&x.thrust_n, &w), soft_cost(&y.thrust_n, &w));
                assert!((jx - jy).abs() <= 1e-8 * jx.max(1e-6), "{jx} vs {jy}");
            } else {
                let (jx, jy) = (effort(&x.thrust_n), effort(&y.thrust_n));
                assert!((jx - jy).abs() <= 1e-8 * jx.max(1e-6), "{jx} vs {jy}");
            }
        }
    }
    // The comparison is meaningful only if the fast path answered (almost) everything.
    println!("active-set answered {active} of {total}");
    assert!(
        active * 100 >= total * 95,
        "active-set answered only {active} of {total}"
    );
}

#[test]
fn invalid_limits_are_refused_with_index_and_value() {
    let mut a = fast();
    for (lim, key, value) in [
        ((-0.1, 0.7), "thrust_limits[3]", "-0.1"),
        ((0.0, 0.8), "thrust_limits[3]", "0.8"),
        ((0.5, 0.4), "thrust_limits[3]", "0.4"),
        ((0.0, f64::NAN), "thrust_limits[3]", "NaN"),
    ] {
        let mut l = nominal();
        l[3] = lim;
        let e = a.set_thrust_limits(&l).unwrap_err();
        assert!(matches!(e, AllocError::Config(_)));
        let msg = e.to_string();
        assert!(msg.contains(key) && msg.contains(value), "{msg}");
        assert_eq!(
            a.thrust_limits(),
            nominal(),
            "a refused change changes nothing"
        );
    }
}

#[test]
fn reset_restores_the_nominal_limits() {
    let mut a = fast();
    let mut lim = nominal();
    lim[5] = (0.0, 0.0);
    a.set_thrust_limits(&lim).unwrap();
    a.reset();
    assert_eq!(a.thrust_limits(), nominal());
    let mut fresh = fast();
    let w = v([0.0, -0.7, 0.098]);
    assert_eq!(a.allocate(&w), fresh.allocate(&w));
}
