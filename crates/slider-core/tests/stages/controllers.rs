//! The BLF controller (Eqs. 7, 14, 15, 16) and the ASMC baseline on hand-made inputs, with
//! the truth computed in each test from the equations (written out, not printed by the
//! code), plus seeded property tests: finite commands and positive, finite gains for any
//! finite input.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slider_core::config::ConfigError;
use slider_core::control::asmc::{Asmc, AsmcConfig};
use slider_core::control::blf::{Blf, BlfConfig, GAIN_CAP, Remedy};
use slider_core::control::{Controller, tracking_error};
use slider_core::msg::{
    BoundsNow, ControlInput, ControlOutput, Measurement, Reference, TrackingError, Vec3,
};

// ---------------------------------------------------------------------------------------
// Helpers

/// The paper's bounds shape, with non-zero bound derivatives (the law must not use them).
fn bounds(b: [f64; 3], bd: [f64; 3]) -> BoundsNow {
    BoundsNow {
        b: Vec3::from(b),
        b_dot: Vec3::new(-0.063, -0.063, -0.08),
        bd: Vec3::from(bd),
        bd_dot: Vec3::new(-0.035, -0.035, -0.055),
    }
}

/// A control input with the given errors (measurement = error, reference at the origin).
fn input(e: [f64; 3], ed: [f64; 3], bounds: BoundsNow, dt_s: f64) -> ControlInput {
    let e = Vec3::from(e);
    let ed = Vec3::from(ed);
    ControlInput {
        t_s: 1.0,
        dt_s,
        measurement: Measurement {
            t_s: 1.0,
            pose_in_world: e,
            vel_in_world: ed,
        },
        reference: Reference {
            t_s: 1.0,
            pose_in_world: Vec3::zeros(),
            vel_in_world: Vec3::zeros(),
            acc_in_world: Vec3::zeros(),
        },
        error: TrackingError { e, ed },
        bounds,
    }
}

fn blf_cfg(eps: f64, barrier_margin: f64) -> BlfConfig {
    BlfConfig {
        phi: [1.2, 1.2, 1.5],
        lambda: [2.0, 2.0, 0.3],
        k0: [0.1; 6],
        eta: [0.1; 6],
        eps,
        barrier_margin,
        remedy: Remedy::None,
        adaptation: true,
    }
}

fn asmc_cfg(eps: f64) -> AsmcConfig {
    AsmcConfig {
        phi: [1.2, 1.2, 1.5],
        lambda: [2.0, 2.0, 0.3],
        k0: [0.1; 3],
        alpha: [0.1; 3],
        eps,
    }
}

fn assert_rel(actual: f64, expected: f64, tol: f64, what: &str) {
    let scale = expected.abs().max(1e-300);
    assert!(
        ((actual - expected) / scale).abs() <= tol,
        "{what}: got {actual:e}, expected {expected:e} (rel err {:e})",
        ((actual - expected) / scale).abs()
    );
}

fn assert_vec_rel(actual: &Vec3, expected: [f64; 3], tol: f64, what: &str) {
    for (i, want) in expected.into_iter().enumerate() {
        assert_rel(actual[i], want, tol, &format!("{what}[{i}]"));
    }
}

fn assert_finite_output(out: &ControlOutput) {
    assert!(
        out.tau_in_world.iter().all(|v| v.is_finite()),
        "tau {:?}",
        out.tau_in_world
    );
    for g in out.gains.iter().flatten() {
        assert!(g.is_finite() && *g > 0.0 && *g <= GAIN_CAP, "gain {g:e}");
    }
}

/// The hand-made state inside the bounds used by the BLF and ASMC hand cases.
const E: [f64; 3] = [0.1, -0.05, 0.2];
const ED: [f64; 3] = [0.02, 0.0, -0.1];
const B: [f64; 3] = [0.5, 0.5, 1.0];
const BD: [f64; 3] = [0.4, 0.4, 0.6];

/// Hand evaluation of Eqs. (7) and (14) at (E, ED, B, BD): (z_b, s, chi).
fn blf_hand_terms() -> ([f64; 3], [f64; 3], [f64; 6]) {
    // Eq. (7c): b^2 - e^2 = 0.25 - 0.01 = 0.24; 0.25 - 0.0025 = 0.2475; 1.0 - 0.04 = 0.96.
    let za = [1.0 / 0.24, 1.0 / 0.2475, 1.0 / 0.96]; // 4.1667, 4.0404, 1.0417
    // Eq. (7b): bd^2 - ed^2 = 0.16 - 0.0004 = 0.1596; 0.16 - 0 = 0.16; 0.36 - 0.01 = 0.35.
    let zb = [1.0 / 0.1596, 1.0 / 0.16, 1.0 / 0.35]; // 6.2657, 6.25, 2.8571
    // Eq. (7a): s_i = z_b,i ed_i + phi_i z_a,i e_i.
    let s = [
        zb[0] * 0.02 + 1.2 * za[0] * 0.1,  // 0.125313 + 0.5      =  0.625313
        zb[1] * 0.0 + 1.2 * za[1] * -0.05, // 0       - 0.242424 = -0.242424
        zb[2] * -0.1 + 1.5 * za[2] * 0.2,  // -0.285714 + 0.3125  =  0.026786
    ];
    // ||xi||^2 = 0.1^2 + 0.05^2 + 0.2^2 + 0.02^2 + 0^2 + 0.1^2 = 0.0629, ||xi|| = 0.250799.
    let xi2 = 0.0629_f64;
    let xi = xi2.sqrt();
    // Induced 2-norms of the diagonal matrices: the largest entry.
    let za_n = 1.0 / 0.24; // max(4.1667, 4.0404, 1.0417)
    let zb_n = 1.0 / 0.1596; // max(6.2657, 6.25, 2.8571)
    // Eq. (14): chi ~ (1.04499, 4.35414, 0.273876, 6.26566, 9.84599, 2.46936).
    let chi = [
        za_n * xi,
        za_n * za_n * xi,
        za_n * za_n * xi * xi2,
        zb_n,
        zb_n * zb_n * xi,
        zb_n * zb_n * xi2,
    ];
    (zb, s, chi)
}

fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Eq. (15) by hand: tau_i = (-lambda_i s_i - rho sat_i) / (z_b,i + 2 z_b,i^2 ed_i^2).
fn blf_hand_tau(k: [f64; 6], eps: f64, zb: [f64; 3], s: [f64; 3], chi: [f64; 6]) -> [f64; 3] {
    let lambda = [2.0, 2.0, 0.3];
    let rho: f64 = (0..6).map(|j| k[j] * chi[j]).sum();
    let sn = norm3(s);
    let sat_den = if sn >= eps { sn } else { eps };
    let mut tau = [0.0; 3];
    for i in 0..3 {
        let den = zb[i] + 2.0 * zb[i] * zb[i] * ED[i] * ED[i];
        tau[i] = (-lambda[i] * s[i] - rho * s[i] / sat_den) / den;
    }
    tau
}

// ---------------------------------------------------------------------------------------
// BLF: hand cases

#[test]
fn blf_hand_case_small_eps_unit_direction() {
    let (zb, s, chi) = blf_hand_terms();
    let sn = norm3(s); // 0.671196
    let eps = 0.01;
    assert!(sn >= eps, "this case must take the s/||s|| branch of sat");
    let mut blf = Blf::try_new(blf_cfg(eps, 0.01)).unwrap();
    let out = blf.update(&input(E, ED, bounds(B, BD), 0.1));

    // rho = 0.1 * sum(chi) = 2.425404; tau ~ (-0.557439, 0.217738, -0.034706).
    let expected = blf_hand_tau([0.1; 6], eps, zb, s, chi);
    assert_vec_rel(&out.tau_in_world, expected, 1e-12, "tau");
    assert_eq!(
        out.gains,
        [Some(0.1); 6],
        "the command uses the gains before the update"
    );
    assert_eq!(out.barrier_clamped, [false; 6]);

    // Eq. (16), exact ZOH over dt = 0.1 s with eta = 0.1:
    // K_j = 0.1 exp(-0.01) + ||s|| chi_j (1 - exp(-0.01)) / 0.1
    // ~ (0.168795, 0.389797, 0.117296, 0.517458, 0.756571, 0.263922).
    let a = (-0.1_f64 * 0.1).exp();
    let k1 = blf.gains();
    for j in 0..6 {
        let expected = 0.1 * a + sn * chi[j] * (1.0 - a) / 0.1;
        assert_rel(
            k1[j],
            expected,
            1e-12,
            &format!("K_{} after one tick", j + 1),
        );
    }
    // The next tick reports (and uses) the updated gains.
    let out2 = blf.update(&input(E, ED, bounds(B, BD), 0.1));
    assert_eq!(out2.gains, k1.map(Some));
    let expected2 = blf_hand_tau(k1, eps, zb, s, chi);
    assert_vec_rel(&out2.tau_in_world, expected2, 1e-12, "tick 2 tau");
}

#[test]
fn blf_hand_case_large_eps_linear_branch_distinct_gains() {
    let (zb, s, chi) = blf_hand_terms();
    let eps = 10.0;
    assert!(
        norm3(s) < eps,
        "this case must take the s/eps branch of sat"
    );
    let k0 = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    let eta = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    let cfg = BlfConfig {
        k0,
        eta,
        ..blf_cfg(eps, 0.01)
    };
    let mut blf = Blf::try_new(cfg).unwrap();
    let out = blf.update(&input(E, ED, bounds(B, BD), 0.1));

    // rho = sum K_j chi_j = 9.968371, sat = s / 10;
    // tau ~ (-0.297593, 0.116241, -0.011501).
    let expected = blf_hand_tau(k0, eps, zb, s, chi);
    assert_vec_rel(&out.tau_in_world, expected, 1e-12, "tau");
    assert_eq!(out.gains, k0.map(Some));
    // K_j = K_j(0) exp(-eta_j dt) + ||s|| chi_j (1 - exp(-eta_j dt)) / eta_j
    // ~ (0.168795, 0.485385, 0.309243, 0.796565, 1.120224, 0.725927).
    let sn = norm3(s);
    let k1 = blf.gains();
    for j in 0..6 {
        let a = (-eta[j] * 0.1).exp();
        let expected = k0[j] * a + sn * chi[j] * (1.0 - a) / eta[j];
        assert_rel(
            k1[j],
            expected,
            1e-12,
            &format!("K_{} after one tick", j + 1),
        );
    }
}

#[test]
fn blf_adaptation_off_is_the_non_adaptive_part_of_eq_15() {
    // The ablation switch must remove exactly the adaptive term K_j chi_j sat(s, eps):
    // tau_i = -Lambda_i s_i / (z_b,i + 2 z_b,i^2 ed_i^2), written out by hand from the
    // terms of blf_hand_terms (independent of the code's blf_terms/blf_tau):
    //   x: -2.0 * 0.625313 / (6.26566 + 2 * 6.26566^2 * 0.0004)   ~ -0.198604
    //   y: -2.0 * -0.242424 / 6.25                                ~ +0.077576
    //   theta: -0.3 * 0.026786 / (2.85714 + 2 * 2.85714^2 * 0.01) ~ -0.002660
    let (zb, s, _chi) = blf_hand_terms();
    let lambda = [2.0, 2.0, 0.3];
    let expected: [f64; 3] =
        std::array::from_fn(|i| -lambda[i] * s[i] / (zb[i] + 2.0 * zb[i] * zb[i] * ED[i] * ED[i]));
    assert_rel(expected[0], -0.198604, 1e-5, "hand value x");
    assert_rel(expected[1], 0.077576, 1e-5, "hand value y");
    assert_rel(expected[2], -0.002660, 1e-3, "hand value theta");
    // eps and the gains must not matter once adaptation is off: a thin and a wide layer,
    // and gains far from K(0).
    for eps in [1e-3, 10.0, 1e8] {
        let cfg = BlfConfig {
            adaptation: false,
            k0: [5.0, 4.0, 3.0, 2.0, 1.0, 0.5],
            ..blf_cfg(eps, 0.01)
        };
        let mut blf = Blf::try_new(cfg).unwrap();
        for tick in 0..3 {
            let out = blf.update(&input(E, ED, bounds(B, BD), 0.1));
            assert_vec_rel(
                &out.tau_in_world,
                expected,
                1e-12,
                &format!("tau, eps {eps}, tick {tick}"),
            );
            assert_eq!(
                out.gains, [None; 6],
                "no gain is reported with adaptation off"
            );
        }
        assert_eq!(
            blf.gains(),
            [5.0, 4.0, 3.0, 2.0, 1.0, 0.5],
            "no gain is integrated"
        );
    }
    // With adaptation on the same input gives a different (stronger) command.
    let mut on = Blf::new(blf_cfg(10.0, 0.01));
    let tau_on = on.update(&input(E, ED, bounds(B, BD), 0.1)).tau_in_world;
    assert!((tau_on[0] - expected[0]).abs() > 1e-3);
}

/// Eq. (7)'s `z = 1 / (b^2 - e^2)` is below 1 wherever a bound is wider than 1 (3 m, a
/// heading bound of 2 rad, a rate bound of 1.5 m/s): the terms' lower cap (1e-100) must not
/// lift it. Values from the definition, by hand: 1/8.99, 1/3.96, 1/2.21.
#[test]
fn blf_barrier_terms_below_one_for_wide_bounds() {
    let b = BoundsNow {
        b: Vec3::new(3.0, 0.5, 2.0),
        b_dot: Vec3::zeros(),
        bd: Vec3::new(1.5, 0.4, 0.6),
        bd_dot: Vec3::zeros(),
    };
    let error = TrackingError {
        e: Vec3::new(0.1, 0.0, -0.2),
        ed: Vec3::new(0.2, 0.0, 0.0),
    };
    let t = slider_core::control::blf::blf_terms(&blf_cfg(0.01, 0.01), &error, &b).unwrap();
    assert_rel(t.z_a.x, 1.0 / 8.99, 1e-14, "z_a,x");
    assert_rel(t.z_a.z, 1.0 / 3.96, 1e-14, "z_a,theta");
    assert_rel(t.z_b.x, 1.0 / 2.21, 1e-14, "z_b,x");
    // and the narrow ones above 1: 1/0.25, 1/0.36
    assert_rel(t.z_a.y, 4.0, 1e-14, "z_a,y");
    assert_rel(t.z_b.z, 1.0 / 0.36, 1e-14, "z_b,theta");
}

/// Where `leak dt` underflows to 0 the hold step's gain `(1 - exp(-leak dt)) / leak` is its
/// limit `dt` (and not `0 / leak`): `K' = K + forcing dt` = 1 + 1e200 x 1e-200 = 2.
#[test]
fn zoh_step_where_leak_times_dt_underflows() {
    let next = slider_core::control::blf::zoh_leaky_step(1.0, 1e200, 1e-200, 1e-200);
    assert_rel(next, 2.0, 1e-15, "K after the step");
}

#[test]
fn blf_zoh_composes_exactly_for_a_held_state() {
    // With a constant state the forcing ||s|| chi_j is constant, and the exact ZOH step
    // composes: one tick of 1 s equals 1000 ticks of 1 ms.
    let mut one = Blf::new(blf_cfg(0.01, 0.01));
    let mut many = Blf::new(blf_cfg(0.01, 0.01));
    one.update(&input(E, ED, bounds(B, BD), 1.0));
    for _ in 0..1000 {
        many.update(&input(E, ED, bounds(B, BD), 1e-3));
    }
    for j in 0..6 {
        assert_rel(
            many.gains()[j],
            one.gains()[j],
            1e-11,
            &format!("K_{}", j + 1),
        );
    }
    // dt = 0 leaves the gains unchanged.
    let mut frozen = Blf::new(blf_cfg(0.01, 0.01));
    frozen.update(&input(E, ED, bounds(B, BD), 0.0));
    assert_eq!(frozen.gains(), [0.1; 6]);
}

#[test]
fn blf_reset_restores_initial_gains() {
    let mut blf = Blf::new(blf_cfg(0.01, 0.01));
    blf.update(&input(E, ED, bounds(B, BD), 0.1));
    assert_ne!(blf.gains(), [0.1; 6]);
    blf.reset();
    assert_eq!(blf.gains(), [0.1; 6]);
}

/// `reset` through the trait (what the run session calls) puts each controller back where
/// a fresh one starts: no invalid input counted, and the same output on the next two ticks
/// (the second one uses the gains the first integrated). The BLF with the saturation remedy
/// must also forget the saturation reported just before the reset, or its first tick after
/// it would not integrate.
#[test]
fn every_controller_resets_through_its_trait() {
    let b = bounds(B, BD);
    let good = input(E, ED, b, 0.1);
    let bad = input([f64::NAN, 0.0, 0.0], [0.0; 3], b, 0.1);
    type Fresh = fn() -> Box<dyn Controller>;
    let fresh: [(&str, Fresh); 4] = [
        ("blf", || Box::new(Blf::new(blf_cfg(0.01, 0.01)))),
        ("blf freeze_on_saturation", || {
            Box::new(Blf::new(BlfConfig {
                remedy: Remedy::FreezeOnSaturation,
                ..blf_cfg(0.01, 0.01)
            }))
        }),
        ("asmc", || Box::new(Asmc::new(asmc_cfg(0.01)))),
        ("pd", || {
            Box::new(slider_core::control::pd::Pd::new(
                &slider_core::control::pd::PdConfig::default(),
                &slider_core::platform::Platform::ltu_slider(),
            ))
        }),
    ];
    for (name, make) in fresh {
        let mut used = make();
        let first = used.update(&good);
        for _ in 0..3 {
            used.update(&good);
        }
        used.update(&bad);
        used.allocation_feedback(true);
        assert_eq!(used.invalid_input_count(), 1, "{name}");
        if name != "pd" {
            // the adaptive gains moved, so a missing reset would show
            assert_ne!(used.update(&good).gains, first.gains, "{name}");
        }
        used.reset();
        assert_eq!(used.invalid_input_count(), 0, "{name}");
        let mut new = make();
        for tick in 0..2 {
            assert_eq!(
                used.update(&good),
                new.update(&good),
                "{name}, tick {tick} after reset"
            );
        }
    }
}

/// A scenario that leaves `adaptation` out gets the paper's law (Eq. 16 on).
#[test]
fn blf_adaptation_defaults_to_the_papers_law() {
    let cfg: BlfConfig = toml::from_str(
        "phi = [1.2, 1.2, 1.5]\nlambda = [2, 2, 0.3]\nk0 = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]\n\
         eta = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]\neps = 0.01\nbarrier_margin = 0.01",
    )
    .unwrap();
    assert!(cfg.adaptation);
    assert_eq!(cfg.remedy, Remedy::None);
    assert_eq!(cfg, blf_cfg(0.01, 0.01));
}

// ---------------------------------------------------------------------------------------
// BLF: near, at and beyond the bounds

#[test]
fn blf_near_bound_is_large_unclamped_and_pushes_back() {
    // e_x = 0.99 b_x with barrier_margin 0.005 < 0.01: the clamp (at 0.995 b) is not reached.
    let margin = 0.005;
    let b = bounds(B, BD);
    let ex = 0.99 * 0.5; // 0.495
    let mut blf = Blf::new(blf_cfg(0.01, margin));
    let out = blf.update(&input([ex, 0.0, 0.0], [0.0; 3], b, 0.1));
    assert_finite_output(&out);
    assert_eq!(out.barrier_clamped, [false; 6]);

    // By hand: z_a = (1/(0.25 - 0.245025), 1/0.25, 1/1) = (201.005, 4, 1),
    // z_b = (1/0.16, 1/0.16, 1/0.36) (ed = 0), s = (1.2 * 201.005 * 0.495, 0, 0) = (119.40, 0, 0),
    // ||xi|| = 0.495, ||z_a|| = 201.005, ||z_b|| = 6.25, sat(s) = (1, 0, 0).
    let za_n = 1.0 / (0.25 - ex * ex);
    let zb_n = 1.0 / 0.16;
    let sx = 1.2 * za_n * ex;
    let xi = ex;
    let chi_sum = za_n * xi
        + za_n * za_n * xi
        + za_n * za_n * xi * xi * xi
        + zb_n
        + zb_n * zb_n * xi
        + zb_n * zb_n * xi * xi; // ~ 25028
    // tau_x = (-2 s_x - 0.1 chi_sum) / z_b,x (ed = 0) ~ -438.7 N.
    let expected = (-2.0 * sx - 0.1 * chi_sum) / (1.0 / 0.16);
    assert_rel(out.tau_in_world.x, expected, 1e-12, "tau_x near the bound");
    assert!(out.tau_in_world.x < 0.0, "pushes e_x back toward zero");
    assert_eq!(out.tau_in_world.y, 0.0);
    assert_eq!(out.tau_in_world.z, 0.0);

    // "Large": compared with the same controller at e_x = 0.1 (tau_x ~ -0.364).
    let mut fresh = Blf::new(blf_cfg(0.01, margin));
    let mid = fresh.update(&input([0.1, 0.0, 0.0], [0.0; 3], b, 0.1));
    assert!(out.tau_in_world.x.abs() > 100.0 * mid.tau_in_world.x.abs());
}

#[test]
fn blf_at_and_beyond_bound_is_clamped_finite_and_pushes_back() {
    let margin = 0.01;
    let b = bounds(B, BD);
    // The law at the clamp value itself: |e_x| = (1 - margin) b_x, inside the bound.
    let clamp = (1.0 - margin) * 0.5;
    let at_clamp =
        Blf::new(blf_cfg(0.01, margin)).update(&input([clamp, 0.0, 0.0], [0.0; 3], b, 0.1));
    assert_eq!(at_clamp.barrier_clamped, [false; 6]);
    assert!(at_clamp.tau_in_world.x < 0.0);

    for ex in [0.5, 0.75, 1.5, 1e6, 1e300] {
        let mut blf = Blf::new(blf_cfg(0.01, margin));
        let out = blf.update(&input([ex, 0.0, 0.0], [0.0; 3], b, 0.1));
        assert_finite_output(&out);
        assert_eq!(
            out.barrier_clamped,
            [true, false, false, false, false, false],
            "e_x = {ex}"
        );
        // Evaluated at the clamped error: exactly the command at the clamp.
        assert_eq!(out.tau_in_world, at_clamp.tau_in_world, "e_x = {ex}");
        assert!(blf.gains().iter().all(|k| k.is_finite() && *k > 0.0));

        let out = Blf::new(blf_cfg(0.01, margin)).update(&input([-ex, 0.0, 0.0], [0.0; 3], b, 0.1));
        assert_finite_output(&out);
        assert!(out.barrier_clamped[0]);
        assert!(
            out.tau_in_world.x > 0.0,
            "e_x = -{ex} pushed back toward zero"
        );
    }

    // Heading exactly at its bound, negative.
    let out = Blf::new(blf_cfg(0.01, margin)).update(&input([0.0, 0.0, -1.0], [0.0; 3], b, 0.1));
    assert_finite_output(&out);
    assert_eq!(
        out.barrier_clamped,
        [false, false, true, false, false, false]
    );
    assert!(out.tau_in_world.z > 0.0);
}

#[test]
fn blf_rate_beyond_bound_is_clamped_finite_and_pushes_back() {
    let b = bounds(B, BD);
    for edy in [-0.4, -0.8, -1e9] {
        let out = Blf::new(blf_cfg(0.01, 0.01)).update(&input([0.0; 3], [0.0, edy, 0.0], b, 0.1));
        assert_finite_output(&out);
        assert_eq!(
            out.barrier_clamped,
            [false, false, false, false, true, false],
            "ed_y = {edy}"
        );
        assert!(out.tau_in_world.y > 0.0, "ed_y = {edy} is opposed");
        assert_eq!(out.tau_in_world.x, 0.0);
    }
    let out = Blf::new(blf_cfg(0.01, 0.01)).update(&input([0.0; 3], [0.0, 0.0, 0.7], b, 0.1));
    assert_finite_output(&out);
    assert!(out.barrier_clamped[5]);
    assert!(out.tau_in_world.z < 0.0);
}

#[test]
fn blf_non_finite_input_gives_zero_wrench_and_keeps_gains() {
    let mut blf = Blf::new(blf_cfg(0.01, 0.01));
    blf.update(&input(E, ED, bounds(B, BD), 0.1));
    let before = blf.gains();
    let bad_inputs = [
        input([f64::NAN, 0.0, 0.0], [0.0; 3], bounds(B, BD), 0.1),
        input([0.0; 3], [0.0, f64::INFINITY, 0.0], bounds(B, BD), 0.1),
        input(E, ED, bounds([0.5, f64::NAN, 1.0], BD), 0.1),
        input(E, ED, bounds(B, [0.4, 0.4, 0.0]), 0.1),
        input(E, ED, bounds(B, BD), f64::NAN),
        input(E, ED, bounds(B, BD), -0.1),
    ];
    for (n, inp) in bad_inputs.iter().enumerate() {
        let out = blf.update(inp);
        assert_eq!(out.tau_in_world, Vec3::zeros(), "bad input {n}");
        assert_eq!(out.gains, before.map(Some));
        assert_eq!(
            blf.gains(),
            before,
            "bad input {n} must not touch the gains"
        );
    }
    assert_eq!(blf.invalid_input_count(), bad_inputs.len() as u64);
    // A NaN error is not known to be inside its bound: flagged.
    let out = blf.update(&bad_inputs[0]);
    assert!(out.barrier_clamped[0]);
}

// ---------------------------------------------------------------------------------------
// Property test: finite commands, positive finite gains

/// A random error component relative to its bound: zero, inside, near, beyond, or huge.
fn random_error(rng: &mut ChaCha8Rng, bound: f64) -> f64 {
    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    match rng.random_range(0..6) {
        0 => 0.0,
        1 => sign * bound * rng.random_range(0.0..0.9),
        2 => sign * bound * rng.random_range(0.9..1.0),
        3 => sign * bound,
        4 => sign * bound * rng.random_range(1.0..10.0),
        _ => sign * 10f64.powf(rng.random_range(-300.0..300.0)),
    }
}

fn random_bound(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    match rng.random_range(0..100) {
        0 => 10f64.powf(rng.random_range(-300.0..-3.0)),
        1 => 10f64.powf(rng.random_range(3.0..300.0)),
        _ => rng.random_range(lo..hi),
    }
}

#[test]
fn gains_stay_positive_and_finite_over_1e5_random_ticks() {
    let mut rng = ChaCha8Rng::seed_from_u64(0x5_11de);
    let mut blf = Blf::new(blf_cfg(0.01, 0.01));
    let mut blf_thin = Blf::new(BlfConfig {
        eta: [1e-3; 6],
        ..blf_cfg(1e-3, 1e-6)
    });
    let mut asmc = Asmc::new(asmc_cfg(0.01));
    for tick in 0..100_000 {
        let b = [0, 1, 2].map(|i| random_bound(&mut rng, 0.07, [0.7, 0.7, 1.2][i]));
        let bd = [0, 1, 2].map(|i| random_bound(&mut rng, 0.15, [0.5, 0.5, 0.8][i]));
        let e = b.map(|bi| random_error(&mut rng, bi));
        let ed = bd.map(|bi| random_error(&mut rng, bi));
        let dt = match rng.random_range(0..20) {
            0 => 0.0,
            1 => 1e-9,
            2 => 1e4,
            3 => 1e300,
            _ => 0.1,
        };
        let inp = input(e, ed, bounds(b, bd), dt);
        for c in [&mut blf as &mut dyn Controller, &mut blf_thin, &mut asmc] {
            let out = c.update(&inp);
            assert_finite_output(&out);
            assert_eq!(
                out.gains.iter().flatten().count(),
                if c.name() == "blf" { 6 } else { 3 }
            );
            for k in 0..3 {
                assert_eq!(out.barrier_clamped[k], e[k].abs() >= b[k], "tick {tick}");
                assert_eq!(
                    out.barrier_clamped[3 + k],
                    ed[k].abs() >= bd[k],
                    "tick {tick}"
                );
            }
        }
        for k in blf
            .gains()
            .iter()
            .chain(&blf_thin.gains())
            .chain(&asmc.gains())
        {
            assert!(
                k.is_finite() && *k > 0.0 && *k <= GAIN_CAP,
                "tick {tick}: gain {k:e}"
            );
        }
    }
    assert_eq!(blf.invalid_input_count(), 0);
    assert_eq!(asmc.invalid_input_count(), 0);
}

// ---------------------------------------------------------------------------------------
// ASMC

#[test]
fn asmc_hand_case() {
    for eps in [0.01, 1.0] {
        let mut asmc = Asmc::try_new(asmc_cfg(eps)).unwrap();
        let out = asmc.update(&input(E, ED, bounds(B, BD), 0.1));
        // s = ed + Phi e = (0.02 + 0.12, 0 - 0.06, -0.1 + 0.3) = (0.14, -0.06, 0.2),
        // ||s|| = sqrt(0.0196 + 0.0036 + 0.04) = sqrt(0.0632) = 0.251396.
        let s = [0.02 + 1.2 * 0.1, 1.2 * -0.05, -0.1 + 1.5 * 0.2];
        let sn = 0.0632_f64.sqrt();
        // ||xi||^2 = 0.0629; rho = 0.1 + 0.1 ||xi|| + 0.1 ||xi||^2 = 0.131370.
        let xi = 0.0629_f64.sqrt();
        let rho = 0.1 + 0.1 * xi + 0.1 * 0.0629;
        let sat_den = if sn >= eps { sn } else { eps };
        // eps = 0.01: tau ~ (-0.353159, 0.151354, -0.164512).
        let lambda = [2.0, 2.0, 0.3];
        for i in 0..3 {
            let expected = -lambda[i] * s[i] - rho * s[i] / sat_den;
            assert_rel(
                out.tau_in_world[i],
                expected,
                1e-12,
                &format!("eps {eps}: tau[{i}]"),
            );
        }
        assert_eq!(
            out.gains,
            [Some(0.1), Some(0.1), Some(0.1), None, None, None]
        );
        assert_eq!(out.barrier_clamped, [false; 6]);
        // K_n = 0.1 exp(-0.01) + ||s|| ||xi||^(n-1) (1 - exp(-0.01)) / 0.1
        // ~ (0.124019, 0.105279, 0.100578).
        let a = (-0.1_f64 * 0.1).exp();
        for (n, reg) in [1.0, xi, 0.0629].into_iter().enumerate() {
            let expected = 0.1 * a + sn * reg * (1.0 - a) / 0.1;
            assert_rel(asmc.gains()[n], expected, 1e-12, &format!("K_{}", n + 1));
        }
    }
}

#[test]
fn asmc_signs_oppose_the_errors_and_report_violations() {
    let b = bounds([0.07, 0.07, 0.4], [0.15, 0.15, 0.25]);
    let out = Asmc::new(asmc_cfg(0.01)).update(&input([0.3, 0.0, 0.0], [0.0, -0.2, 0.0], b, 0.1));
    assert!(out.tau_in_world.x < 0.0);
    assert!(out.tau_in_world.y > 0.0);
    assert_eq!(out.tau_in_world.z, 0.0);
    // |e_x| = 0.3 >= 0.07 and |ed_y| = 0.2 >= 0.15: reported, nothing else.
    assert_eq!(
        out.barrier_clamped,
        [true, false, false, false, true, false]
    );
}

#[test]
fn asmc_finite_for_huge_and_non_finite_inputs() {
    let b = bounds(B, BD);
    let mut asmc = Asmc::new(asmc_cfg(0.01));
    for big in [1e6, 1e150, 1e300, f64::MAX] {
        let out = asmc.update(&input([big, -big, big], [-big, big, 0.0], b, 0.1));
        assert_finite_output(&out);
        assert!(out.tau_in_world.x < 0.0 && out.tau_in_world.y > 0.0);
    }
    let before = asmc.gains();
    let out = asmc.update(&input([f64::NAN, 0.0, 0.0], [0.0; 3], b, 0.1));
    assert_eq!(out.tau_in_world, Vec3::zeros());
    assert_eq!(asmc.gains(), before);
    assert_eq!(asmc.invalid_input_count(), 1);
    // A period that is negative or infinite is as unusable as a NaN one (a finite error
    // does not make it usable).
    for (n, dt) in [-0.1, f64::INFINITY, f64::NAN].into_iter().enumerate() {
        let out = asmc.update(&input([0.3, 0.0, 0.0], [0.0; 3], b, dt));
        assert_eq!(out.tau_in_world, Vec3::zeros(), "dt = {dt}");
        assert_eq!(asmc.gains(), before, "dt = {dt}");
        assert_eq!(asmc.invalid_input_count(), 2 + n as u64);
    }
}

/// Each controller names itself as the scenario format does (`controller = "..."`).
#[test]
fn controllers_name_themselves_as_the_scenario_format() {
    assert_eq!(Blf::new(blf_cfg(0.01, 0.01)).name(), "blf");
    assert_eq!(Asmc::new(asmc_cfg(0.01)).name(), "asmc");
    let pd = slider_core::control::pd::Pd::new(
        &slider_core::control::pd::PdConfig::default(),
        &slider_core::platform::Platform::ltu_slider(),
    );
    assert_eq!(pd.name(), "pd");
}

// ---------------------------------------------------------------------------------------
// Heading wrap

fn heading_input(theta_meas: f64, theta_ref: f64) -> ControlInput {
    let m = Measurement {
        t_s: 0.0,
        pose_in_world: Vec3::new(0.0, 0.0, theta_meas),
        vel_in_world: Vec3::zeros(),
    };
    let r = Reference {
        t_s: 0.0,
        pose_in_world: Vec3::new(0.0, 0.0, theta_ref),
        vel_in_world: Vec3::zeros(),
        acc_in_world: Vec3::zeros(),
    };
    let mut inp = input(
        [0.0; 3],
        [0.0; 3],
        bounds([0.07, 0.07, 0.4], [0.15, 0.15, 0.25]),
        0.1,
    );
    inp.measurement = m;
    inp.reference = r;
    inp.error = tracking_error(&m, &r);
    inp
}

#[test]
fn heading_error_wraps_and_torque_takes_the_short_way_round() {
    // theta = 3.1, theta_des = -3.1: raw difference 6.2, wrapped 6.2 - 2 pi = -0.0831853.
    let inp = heading_input(3.1, -3.1);
    let expected = 6.2 - 2.0 * std::f64::consts::PI;
    assert!(
        (inp.error.e.z - expected).abs() < 1e-12,
        "e_theta = {}",
        inp.error.e.z
    );
    assert!(inp.error.e.z.abs() < 0.1);
    // The reference is reached by increasing theta through pi: positive (CCW) torque.
    let blf = Blf::new(blf_cfg(0.01, 0.01)).update(&inp);
    let asmc = Asmc::new(asmc_cfg(0.01)).update(&inp);
    assert_eq!(
        blf.barrier_clamped, [false; 6],
        "a wrapped error is well inside 0.4 rad"
    );
    assert!(
        blf.tau_in_world.z > 0.0,
        "blf tau_z = {}",
        blf.tau_in_world.z
    );
    assert!(
        asmc.tau_in_world.z > 0.0,
        "asmc tau_z = {}",
        asmc.tau_in_world.z
    );

    // The mirror case: theta = -3.1, theta_des = 3.1 -> e_theta = +0.0831853, negative torque.
    let inp = heading_input(-3.1, 3.1);
    assert!((inp.error.e.z + expected).abs() < 1e-12);
    assert!(Blf::new(blf_cfg(0.01, 0.01)).update(&inp).tau_in_world.z < 0.0);
    assert!(Asmc::new(asmc_cfg(0.01)).update(&inp).tau_in_world.z < 0.0);
}

// ---------------------------------------------------------------------------------------
// Configuration validation

fn blf_invalid(cfg: BlfConfig) -> (String, String, String) {
    let err = cfg.validate().unwrap_err();
    let msg = err.to_string();
    let ConfigError { key, value, .. } = err;
    (key, value, msg)
}

fn asmc_invalid(cfg: AsmcConfig) -> (String, String, String) {
    let err = cfg.validate().unwrap_err();
    let msg = err.to_string();
    let ConfigError { key, value, .. } = err;
    (key, value, msg)
}

#[test]
fn blf_config_validation_names_key_and_value() {
    assert_eq!(blf_cfg(0.01, 0.01).validate(), Ok(()));
    let base = || blf_cfg(0.01, 0.01);
    let cases: Vec<(BlfConfig, &str, &str)> = vec![
        (
            BlfConfig {
                phi: [1.2, 1.2, -1.0],
                ..base()
            },
            "blf.phi[2]",
            "-1.0",
        ),
        (
            BlfConfig {
                lambda: [2.0, 0.0, 0.3],
                ..base()
            },
            "blf.lambda[1]",
            "0.0",
        ),
        (
            BlfConfig {
                k0: [0.1, 0.1, 0.1, 0.0, 0.1, 0.1],
                ..base()
            },
            "blf.k0[3]",
            "0.0",
        ),
        (
            BlfConfig {
                k0: [1e13, 0.1, 0.1, 0.1, 0.1, 0.1],
                ..base()
            },
            "blf.k0[0]",
            "10000000000000.0",
        ),
        (
            BlfConfig {
                eta: [0.1, 0.1, 0.1, 0.1, 0.1, f64::INFINITY],
                ..base()
            },
            "blf.eta[5]",
            "inf",
        ),
        (
            BlfConfig {
                eps: f64::NAN,
                ..base()
            },
            "blf.eps",
            "NaN",
        ),
        (
            BlfConfig {
                eps: -0.5,
                ..base()
            },
            "blf.eps",
            "-0.5",
        ),
        (
            BlfConfig {
                barrier_margin: 1.0,
                ..base()
            },
            "blf.barrier_margin",
            "1.0",
        ),
        (
            BlfConfig {
                barrier_margin: 0.0,
                ..base()
            },
            "blf.barrier_margin",
            "0.0",
        ),
    ];
    for (cfg, key, value) in cases {
        let (k, v, msg) = blf_invalid(cfg.clone());
        assert_eq!((k.as_str(), v.as_str()), (key, value));
        assert!(msg.contains(key) && msg.contains(value), "message `{msg}`");
        assert!(Blf::try_new(cfg).is_err());
    }
}

#[test]
fn asmc_config_validation_names_key_and_value() {
    assert_eq!(asmc_cfg(0.01).validate(), Ok(()));
    let cases: Vec<(AsmcConfig, &str, &str)> = vec![
        (
            AsmcConfig {
                alpha: [-0.1, 0.1, 0.1],
                ..asmc_cfg(0.01)
            },
            "asmc.alpha[0]",
            "-0.1",
        ),
        (
            AsmcConfig {
                phi: [1.2, f64::NAN, 1.5],
                ..asmc_cfg(0.01)
            },
            "asmc.phi[1]",
            "NaN",
        ),
        (
            AsmcConfig {
                lambda: [2.0, 2.0, 0.0],
                ..asmc_cfg(0.01)
            },
            "asmc.lambda[2]",
            "0.0",
        ),
        (
            AsmcConfig {
                k0: [0.1, -1.0, 0.1],
                ..asmc_cfg(0.01)
            },
            "asmc.k0[1]",
            "-1.0",
        ),
        (asmc_cfg(0.0), "asmc.eps", "0.0"),
    ];
    for (cfg, key, value) in cases {
        let (k, v, msg) = asmc_invalid(cfg.clone());
        assert_eq!((k.as_str(), v.as_str()), (key, value));
        assert!(msg.contains(key) && msg.contains(value), "message `{msg}`");
        assert!(Asmc::try_new(cfg).is_err());
    }
}

// ---------------------------------------------------------------------------------------
// The saturation remedy: conditional adaptation, off by default.

#[test]
fn remedy_freezes_the_forcing_only_after_a_saturated_allocation() {
    // Expected gains from the hand evaluation of Eqs. (7), (14) at (E, ED, B, BD)
    // (blf_hand_terms), not from the code's blf_terms.
    let (_zb, s, chi) = blf_hand_terms();
    let s_norm = norm3(s);
    let inp = input(E, ED, bounds(B, BD), 0.1);
    let mut cfg = blf_cfg(0.5, 0.01);
    cfg.remedy = Remedy::FreezeOnSaturation;
    let decay = (-0.1f64 * 0.1).exp();
    let paper_step: Vec<f64> = (0..6)
        .map(|j| 0.1 * decay + s_norm * chi[j] * (1.0 - decay) / 0.1)
        .collect();
    // Unsaturated: the paper's ZOH step K e^{-eta dt} + ||s|| chi (1 - e^{-eta dt}) / eta.
    let mut blf = Blf::try_new(cfg.clone()).unwrap();
    blf.allocation_feedback(false);
    blf.update(&inp);
    for (j, k) in blf.gains().iter().enumerate() {
        assert_rel(
            *k,
            paper_step[j],
            1e-12,
            &format!("remedy, unsaturated, K_{}", j + 1),
        );
    }
    // Saturated: only the leak acts, the gains shrink by exactly e^{-eta dt}.
    let mut blf = Blf::try_new(cfg.clone()).unwrap();
    blf.allocation_feedback(true);
    let out = blf.update(&inp);
    for k in blf.gains() {
        assert!((k - 0.1 * decay).abs() < 1e-15, "{k}");
    }
    // The command itself is the paper's, remedy or not.
    let mut paper = Blf::try_new(blf_cfg(0.5, 0.01)).unwrap();
    paper.allocation_feedback(true);
    let out_paper = paper.update(&inp);
    assert_eq!(out.tau_in_world, out_paper.tau_in_world);
    // Without the remedy, saturation feedback changes nothing: all six gains take the
    // paper's step whether the allocation saturated or not.
    for (j, k) in paper.gains().iter().enumerate() {
        assert_rel(
            *k,
            paper_step[j],
            1e-12,
            &format!("paper's law, saturated, K_{}", j + 1),
        );
    }
    let mut unsat = Blf::try_new(blf_cfg(0.5, 0.01)).unwrap();
    unsat.allocation_feedback(false);
    unsat.update(&inp);
    assert_eq!(paper.gains(), unsat.gains());
}
