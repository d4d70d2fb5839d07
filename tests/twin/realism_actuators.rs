//! The actuation model (`[actuators]`, src/actuation/thrusters.rs): force scatter, valve
//! delays, thrust rise and fall, and scheduled faults, alone on hand-made commands, on the
//! plant (Delta-v = F t / m), and through the whole loop with allocation told of a fault
//! or not. Every expected value is derived from the parameters.

// Parallel fixed-size arrays (x, y, theta; eight thrusters) read more plainly with index
// loops, as in the library.

use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slider_twin::actuation::thrusters::{ActuatorConfig, Actuators, FaultKind, FaultSpec};
use slider_twin::msg::{N_THRUSTERS, ValveState};
use slider_twin::plant::{InitialState, Plant};
use slider_twin::platform::Platform;
use slider_twin::scenario::Scenario;
use slider_twin::sim::Sim;

const DT: f64 = 0.005;
const TMAX: f64 = 0.7;
const MASS: f64 = 4.528;

fn open(ls: &[usize]) -> ValveState {
    let mut v = [false; N_THRUSTERS];
    for &l in ls {
        v[l] = true;
    }
    v
}

fn fault(thruster: i64, at_s: f64, kind: FaultKind, fraction: Option<f64>) -> FaultSpec {
    FaultSpec {
        thruster,
        at_s,
        kind,
        fraction,
        until_s: None,
        allocation_knows: false,
    }
}

fn actuators(cfg: ActuatorConfig) -> Actuators {
    Actuators::new(&cfg, TMAX, DT, 17).unwrap()
}

fn rest_plant() -> Plant {
    let init = InitialState {
        pose: [0.0; 3],
        velocity: [0.0; 3],
    };
    Plant::new(&Platform::ltu_slider(), &[], &init, DT).unwrap()
}

/// The documented scatter draw, written out independently: stream 4 of the seed, Box-Muller
/// pairs `sqrt(-2 ln(1 - u1)) (cos 2 pi u2, sin 2 pi u2)`, T1 to T8 in order.
fn documented_factors(seed: u64, std: f64) -> [f64; N_THRUSTERS] {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(4);
    let mut z = Vec::new();
    while z.len() < N_THRUSTERS {
        let u1 = 1.0 - rng.random::<f64>();
        let u2 = rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let a = std::f64::consts::TAU * u2;
        z.push(r * a.cos());
        z.push(r * a.sin());
    }
    std::array::from_fn(|l| (1.0 + std * z[l]).clamp(0.0, 2.0))
}

#[test]
fn scatter_factors_are_the_documented_draw_and_scale_each_valve() {
    let a = Actuators::new(
        &ActuatorConfig {
            thrust_scatter_rel_std: 0.1,
            ..Default::default()
        },
        TMAX,
        DT,
        17,
    )
    .unwrap();
    let want = documented_factors(17, 0.1);
    assert_eq!(a.factors(), want);
    assert!(want.iter().any(|f| (f - 1.0).abs() > 0.01), "{want:?}");
    let mut a = a;
    let got = a.update(&[true; N_THRUSTERS]);
    for l in 0..N_THRUSTERS {
        assert_eq!(got[l], want[l] * TMAX, "T{}", l + 1);
    }
}

#[test]
fn scatter_statistics_over_many_runs() {
    // 4000 seeds x 8 valves, relative std 0.05 (clamping at 0 and 2 is 20 sigma away):
    // mean 1 within 4 x 0.05 / sqrt(32000) = 0.0011, std 0.05 within
    // 4 x 0.05 / sqrt(64000) = 0.0008.
    let std = 0.05;
    let cfg = ActuatorConfig {
        thrust_scatter_rel_std: std,
        ..Default::default()
    };
    let f: Vec<f64> = (0..4000u64)
        .flat_map(|seed| Actuators::new(&cfg, TMAX, DT, seed).unwrap().factors())
        .collect();
    let n = f.len() as f64;
    let mean = f.iter().sum::<f64>() / n;
    let sd = (f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    assert!((mean - 1.0).abs() <= 4.0 * std / n.sqrt(), "mean {mean}");
    assert!((sd - std).abs() <= 4.0 * std / (2.0 * n).sqrt(), "std {sd}");
}

#[test]
fn explicit_factors_scale_each_valve() {
    let factors = [1.0, 0.9, 1.1, 0.5, 1.25, 0.0, 2.0, 0.95];
    let mut a = actuators(ActuatorConfig {
        thrust_factors: Some(factors),
        ..Default::default()
    });
    assert_eq!(a.factors(), factors);
    let got = a.update(&[true; N_THRUSTERS]);
    for l in 0..N_THRUSTERS {
        assert_eq!(got[l], factors[l] * TMAX);
    }
}

#[test]
fn a_degraded_valve_gives_its_fraction_and_the_delta_v_follows() {
    // T3 and T5 (both +X_B, opposite moments) degraded to 40 % from the start: each gives
    // 0.28 N when open, the pair 0.56 N with no torque, so N steps from rest give
    // Delta-v = 0.56 N dt / m along world X (the plant's step is exact for F t / m).
    let cfg = ActuatorConfig {
        faults: vec![
            fault(3, 0.0, FaultKind::Degraded, Some(0.4)),
            fault(5, 0.0, FaultKind::Degraded, Some(0.4)),
        ],
        ..Default::default()
    };
    let mut a = actuators(cfg);
    let mut p = rest_plant();
    let n = 60;
    for _ in 0..n {
        let thrust = a.update(&open(&[2, 4]));
        assert_eq!(thrust[2], 0.4 * TMAX);
        assert_eq!(thrust[4], 0.4 * TMAX);
        p.step_thrust(&thrust);
    }
    let s = p.state();
    let want = 2.0 * 0.4 * TMAX * n as f64 * DT / MASS;
    assert!(
        (s.vel_in_world.x - want).abs() < 1e-14,
        "{} vs {want}",
        s.vel_in_world.x
    );
    assert!(s.vel_in_world.y.abs() < 1e-15 && s.vel_in_world.z.abs() < 1e-15);
}

#[test]
fn a_stuck_open_valve_fires_with_every_command_zero() {
    // T1 and T7 (both -X_B, opposite moments) stuck open from 0.1 s (step 20): all
    // commands closed, yet from step 20 each gives 0.7 N: after 100 steps
    // Delta-v = -1.4 N x 80 dt / m.
    let cfg = ActuatorConfig {
        faults: vec![
            fault(1, 0.1, FaultKind::StuckOpen, None),
            fault(7, 0.1, FaultKind::StuckOpen, None),
        ],
        ..Default::default()
    };
    let mut a = actuators(cfg);
    let mut p = rest_plant();
    for k in 0..100 {
        let thrust = a.update(&[false; N_THRUSTERS]);
        let want = if k >= 20 { TMAX } else { 0.0 };
        assert_eq!(thrust[0], want, "step {k}");
        assert_eq!(thrust[6], want, "step {k}");
        assert!(
            thrust
                .iter()
                .enumerate()
                .all(|(l, t)| l == 0 || l == 6 || *t == 0.0)
        );
        p.step_thrust(&thrust);
    }
    let want = -2.0 * TMAX * 80.0 * DT / MASS;
    assert!((p.state().vel_in_world.x - want).abs() < 1e-14);
}

#[test]
fn a_stuck_closed_valve_never_fires_and_recovers_at_until() {
    let mut f = fault(2, 0.05, FaultKind::StuckClosed, None);
    f.until_s = Some(0.1);
    let mut a = actuators(ActuatorConfig {
        faults: vec![f],
        ..Default::default()
    });
    for k in 0..40 {
        let t = a.update(&[true; N_THRUSTERS])[1];
        let want = if (10..20).contains(&k) { 0.0 } else { TMAX };
        assert_eq!(t, want, "step {k}");
    }
}

#[test]
fn opening_and_closing_delays_shift_the_edges_by_whole_steps() {
    // dt = 5 ms. open 20 ms = 4 steps, close 10 ms = 2 steps: a command open over steps
    // [10, 30) opens the valve over [14, 32).
    let mut a = actuators(ActuatorConfig {
        open_delay_s: 0.02,
        close_delay_s: 0.01,
        ..Default::default()
    });
    assert_eq!(a.delay_steps(), (4, 2));
    for k in 0..50 {
        let cmd = (10..30).contains(&k);
        let t = a.update(&open(if cmd { &[0] } else { &[] }))[0];
        let want = if (14..32).contains(&k) { TMAX } else { 0.0 };
        assert_eq!(t, want, "step {k}");
    }
    // Rounding to the nearest step: 12.4 ms -> 2 steps, 12.6 ms -> 3 steps.
    let steps = |d: f64| {
        actuators(ActuatorConfig {
            open_delay_s: d,
            ..Default::default()
        })
        .delay_steps()
        .0
    };
    assert_eq!(steps(0.0124), 2);
    assert_eq!(steps(0.0126), 3);
    // Closing slower than opening (1 and 4 steps): pulses [10, 20) and [22, 30) give
    // [11, 24) and [23, 34): the 2-step gap is shorter than 4 - 1 and never closes.
    let mut a = actuators(ActuatorConfig {
        open_delay_s: 0.005,
        close_delay_s: 0.02,
        ..Default::default()
    });
    for k in 0..50 {
        let cmd = (10..20).contains(&k) || (22..30).contains(&k);
        let t = a.update(&open(if cmd { &[0] } else { &[] }))[0];
        let want = if (11..34).contains(&k) { TMAX } else { 0.0 };
        assert_eq!(t, want, "step {k}");
    }
}

#[test]
fn thrust_rises_and_falls_as_exact_first_order_lags() {
    // Rise tau_r = 50 ms, fall tau_f = 20 ms, dt = 5 ms. Open from step 0 to 100: the
    // thrust state after n steps is 0.7 (1 - e^{-n dt / tau_r}); the thrust delivered in
    // step n is the exact mean over the step, 0.7 (1 - (tau_r / dt)(1 - e^{-dt / tau_r})
    // e^{-n dt / tau_r}); the impulse by t = n dt is 0.7 (t - tau_r (1 - e^{-t / tau_r})).
    // Closed from step 100: F = F_100 e^{-m dt / tau_f}, mean over step 100 + m
    // F_100 (tau_f / dt)(1 - e^{-dt / tau_f}) e^{-m dt / tau_f}.
    let (tr, tf) = (0.05, 0.02);
    let mut a = actuators(ActuatorConfig {
        rise_time_constant_s: tr,
        fall_time_constant_s: tf,
        ..Default::default()
    });
    let mut impulse = 0.0;
    for n in 0..100 {
        let e = |k: f64, tau: f64| (-k * DT / tau).exp();
        let mean = a.update(&open(&[3]))[3];
        let want_mean = TMAX * (1.0 - tr / DT * (1.0 - e(1.0, tr)) * e(n as f64, tr));
        assert!(
            (mean - want_mean).abs() < 1e-12,
            "step {n}: {mean} vs {want_mean}"
        );
        let want_state = TMAX * (1.0 - e(n as f64 + 1.0, tr));
        assert!((a.thrust_state_n()[3] - want_state).abs() < 1e-12);
        impulse += mean * DT;
        let t = (n + 1) as f64 * DT;
        let want_impulse = TMAX * (t - tr * (1.0 - (-t / tr).exp()));
        assert!((impulse - want_impulse).abs() < 1e-12, "step {n}");
    }
    // 63.2 % of full thrust one time constant (10 steps) after opening.
    let f100 = a.thrust_state_n()[3];
    assert!((f100 - TMAX * (1.0 - (-10.0f64).exp())).abs() < 1e-12);
    for m in 0..60 {
        let mean = a.update(&[false; N_THRUSTERS])[3];
        let want = f100 * tf / DT * (1.0 - (-DT / tf).exp()) * (-(m as f64) * DT / tf).exp();
        assert!(
            (mean - want).abs() < 1e-12,
            "fall step {m}: {mean} vs {want}"
        );
    }
}

// ---------------------------------------------------------------------------------------
// Through the whole loop
// ---------------------------------------------------------------------------------------

const HOLD: &str = "assets/scenarios/hold_noload.toml";
const TRACKING: &str = "assets/scenarios/tracking.toml";

fn scenario(path: &str, extra: &str, duration: Option<f64>) -> Scenario {
    let mut text = std::fs::read_to_string(path).unwrap();
    if let Some(d) = duration {
        text = text
            .replace("duration_s = 60.0", &format!("duration_s = {d:?}"))
            .replace("peak_after_s = 15.0", "peak_after_s = 0.0");
    }
    Scenario::from_str_at(&format!("{text}\n{extra}"), Some(Path::new(path)))
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_stuck_closed_thruster_allocation_is_told_of_is_never_commanded_in_a_tracking_run() {
    // T3 stuck closed from the start, allocation told: its allocated thrust is exactly 0
    // at every one of the 1800 ticks, it never delivers, and the run finishes.
    for l in [3, 6] {
        let s = scenario(
            TRACKING,
            &format!(
                "[actuators]\n[[actuators.faults]]\nthruster = {l}\nat_s = 0.0\nkind = \"stuck-closed\"\nallocation_knows = true\n"
            ),
            None,
        );
        let r = slider_twin::run::run(&s, |_, _| {}).unwrap();
        assert_eq!(r.rows.len(), 1800);
        for row in &r.rows {
            assert_eq!(row.cmd.thrust_n[l - 1], 0.0, "T{l} at {} s", row.t_s);
            assert_eq!(row.delivered.thrust_n[l - 1], 0.0);
        }
        // The other thrusters did work.
        assert!(r.metrics.delta_v_mps > 0.0);
    }
}

#[test]
fn a_stuck_closed_thruster_allocation_is_not_told_of_still_finishes() {
    let s = scenario(
        TRACKING,
        "[actuators]\n[[actuators.faults]]\nthruster = 3\nat_s = 30.0\nkind = \"stuck-closed\"\nallocation_knows = false\n",
        None,
    );
    let r = slider_twin::run::run(&s, |_, _| {}).unwrap();
    assert_eq!(r.rows.len(), 1800);
    // Allocation keeps planning T3 (it does not know), the valve gives nothing.
    let after: Vec<_> = r.rows.iter().filter(|row| row.t_s >= 30.0).collect();
    assert!(after.iter().any(|row| row.cmd.thrust_n[2] > 0.0));
    assert!(after.iter().all(|row| row.delivered.thrust_n[2] == 0.0));
}

#[test]
fn allocation_is_told_at_the_fault_time_and_untold_at_until() {
    // T6 stuck closed from 2 s to 6 s, told: the allocator's limits are (0, 0) for T6 from
    // the tick at 2 s to the one before 6 s, nominal before and after.
    let s = scenario(
        HOLD,
        "[actuators]\n[[actuators.faults]]\nthruster = 6\nat_s = 2.0\nuntil_s = 6.0\nkind = \"stuck-closed\"\nallocation_knows = true\n",
        Some(10.0),
    );
    let mut sim = Sim::new(&s).unwrap();
    while !sim.done() {
        let row = sim.tick().unwrap();
        let told = (2.0 - 1e-9..6.0 - 1e-9).contains(&row.t_s);
        let lim = sim.thrust_limits()[5];
        assert_eq!(
            lim,
            if told { (0.0, 0.0) } else { (0.0, TMAX) },
            "{} s",
            row.t_s
        );
        if told {
            assert_eq!(row.cmd.thrust_n[5], 0.0);
        }
    }
}

#[test]
fn a_known_stuck_open_thruster_is_planned_at_full_thrust() {
    // T1 stuck open from 2 s, told: allocation plans it at T_max (a constant the others
    // compensate), and it delivers T_max every tick from then on.
    let s = scenario(
        HOLD,
        "[actuators]\n[[actuators.faults]]\nthruster = 1\nat_s = 2.0\nkind = \"stuck-open\"\nallocation_knows = true\n",
        Some(8.0),
    );
    let r = slider_twin::run::run(&s, |_, _| {}).unwrap();
    for row in r.rows.iter().filter(|row| row.t_s >= 2.0 - 1e-9) {
        assert_eq!(row.cmd.thrust_n[0], TMAX, "{} s", row.t_s);
        assert!((row.delivered.thrust_n[0] - TMAX).abs() < 1e-12);
    }
}

#[test]
fn logged_thrust_is_what_the_valves_delivered() {
    // Explicit factors and a degraded T2: every logged thr_l is a whole number of physics
    // steps of factor_l x fraction_l x 0.7 N, averaged over the 0.1 s tick
    // (thr_l x 0.1 / (factor x fraction x 0.7 x 0.005) is an integer from 0 to 20).
    let factors = [1.0, 0.9, 1.1, 0.8, 1.2, 0.95, 1.05, 1.15];
    let s = scenario(
        HOLD,
        &format!(
            "[actuators]\nthrust_factors = {factors:?}\n[[actuators.faults]]\nthruster = 2\nat_s = 0.0\nkind = \"degraded\"\nfraction = 0.5\nallocation_knows = false\n"
        ),
        Some(20.0),
    );
    let r = slider_twin::run::run(&s, |_, _| {}).unwrap();
    let mut fired = [0usize; N_THRUSTERS];
    for row in &r.rows {
        for l in 0..N_THRUSTERS {
            let level = factors[l] * if l == 1 { 0.5 } else { 1.0 } * TMAX;
            let steps = row.delivered.thrust_n[l] * 0.1 / (level * DT);
            assert!(
                (steps - steps.round()).abs() < 1e-9 && (0.0..=20.0).contains(&steps.round()),
                "T{} at {} s: {} N = {steps} steps",
                l + 1,
                row.t_s,
                row.delivered.thrust_n[l]
            );
            fired[l] += usize::from(steps.round() > 0.0);
        }
        // The logged body wrench is that of the delivered thrusts, by docs/platform.md's table
        // (direction, and tau_z per newton), written out here rather than through the
        // Platform code the simulation uses.
        const DIR_X: [f64; 8] = [-1.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0];
        const DIR_Y: [f64; 8] = [0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, -1.0];
        const TZ_PER_N: [f64; 8] = [-0.14, 0.14, 0.14, -0.14, -0.14, 0.14, 0.14, -0.14];
        let t = &row.delivered.thrust_n;
        let fx: f64 = (0..8).map(|l| DIR_X[l] * t[l]).sum();
        let fy: f64 = (0..8).map(|l| DIR_Y[l] * t[l]).sum();
        let tz: f64 = (0..8).map(|l| TZ_PER_N[l] * t[l]).sum();
        let w = row.delivered.wrench_in_body;
        assert!(
            (w.x - fx).abs() < 1e-12 && (w.y - fy).abs() < 1e-12 && (w.z - tz).abs() < 1e-12,
            "logged {w:?} vs by hand ({fx}, {fy}, {tz})"
        );
    }
    assert!(fired[1] > 0, "T2 fired at some tick");
}
