//! The disturbance models the paper names: the unknown `d` of Eq. (1)
//! as constant and Ornstein-Uhlenbeck force and torque, an uneven table
//! (`[disturbances]`, src/plant/disturbance.rs); irregular thruster outputs as valve
//! leakage, nozzle misalignment and moved nozzle points (`[actuators]`,
//! src/actuation/thrusters.rs); and the heading jolt of a payload that arrives moving
//! (`events[].arrival_velocity_in_body_mps`). Every expected value is computed here from
//! the parameters and docs/platform.md's numbers, never by the code under test.

// Parallel fixed-size arrays (x, y; eight thrusters) read more plainly with index loops,
// as in the library.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::path::Path;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slider_twin::actuation::thrusters::{ActuatorConfig, Actuators, FaultKind, FaultSpec};
use slider_twin::disturbance::{
    DisturbanceConfig, Disturbances, ForceOuSpec, STANDARD_GRAVITY_MPS2, TableWave, TorqueOuSpec,
};
use slider_twin::log::LogRow;
use slider_twin::msg::{N_THRUSTERS, PlantState, ValveState, Vec3};
use slider_twin::plant::{InitialState, PayloadShape, PayloadSpec, Plant};
use slider_twin::platform::Platform;
use slider_twin::scenario::Scenario;

const DT: f64 = 0.005;
/// docs/platform.md: unloaded mass, Izz about the body origin (the unloaded centre of mass),
/// thrust of one valve.
const MASS: f64 = 4.528;
const IZZ: f64 = 0.1092;
const TMAX: f64 = 0.7;
/// docs/platform.md's thruster table: force direction beta (rad from X_B) and position (m).
const BETA: [f64; N_THRUSTERS] = [
    PI, FRAC_PI_2, 0.0, FRAC_PI_2, 0.0, -FRAC_PI_2, PI, -FRAC_PI_2,
];
const POS: [[f64; 2]; N_THRUSTERS] = [
    [0.14, -0.14],
    [0.14, -0.14],
    [-0.14, -0.14],
    [-0.14, -0.14],
    [-0.14, 0.14],
    [-0.14, 0.14],
    [0.14, 0.14],
    [0.14, 0.14],
];

fn plant_at(pose: [f64; 3], velocity: [f64; 3], payloads: &[PayloadSpec]) -> Plant {
    Plant::new(
        &Platform::ltu_slider(),
        payloads,
        &InitialState { pose, velocity },
        DT,
    )
    .unwrap()
}

/// Runs `n` physics steps with only the disturbances acting.
fn coast(p: &mut Plant, d: &mut Disturbances, n: usize) {
    for _ in 0..n {
        let w = d.update(&p.state());
        p.apply_wrench_for_step(&w);
        p.step(&[false; N_THRUSTERS]);
    }
}

fn open(ls: &[usize]) -> ValveState {
    let mut v = [false; N_THRUSTERS];
    for &l in ls {
        v[l] = true;
    }
    v
}

fn rot(theta: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn close(got: f64, want: f64, rel: f64, what: &str) {
    assert!(
        (got - want).abs() <= rel * want.abs().max(1e-300),
        "{what}: {got} vs {want}"
    );
}

fn boxed(mass_kg: f64, at: [f64; 2], angle_rad: f64) -> PayloadSpec {
    PayloadSpec {
        name: "box".into(),
        mass_kg,
        shape: PayloadShape::Box {
            size_m: [0.20, 0.12],
        },
        position_in_body_m: at,
        angle_rad,
    }
}

/// The documented Box-Muller normals of stream `k` of `seed`, written out independently:
/// pairs `sqrt(-2 ln(1 - u1)) (cos 2 pi u2, sin 2 pi u2)`.
fn documented_normals(seed: u64, stream: u64, n: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    let mut z = Vec::with_capacity(n + 1);
    while z.len() < n {
        let u1 = 1.0 - rng.random::<f64>();
        let u2 = rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        z.push(r * (TAU * u2).cos());
        z.push(r * (TAU * u2).sin());
    }
    z.truncate(n);
    z
}

fn still_state() -> PlantState {
    PlantState {
        t_s: 0.0,
        pose_in_world: Vec3::zeros(),
        vel_in_world: Vec3::zeros(),
        mass_kg: MASS,
        izz_com_kgm2: IZZ,
        com_in_body_m: [0.0, 0.0],
    }
}

// ---------------------------------------------------------------------------------------
// Biases

#[test]
fn a_constant_torque_bias_spins_a_free_body_at_tau_t_over_i() {
    // tau = 0.05 N m for t = 5 s: omega = tau t / I with I about the centre of mass.
    // Unloaded I = 0.1092; with a 0.7 kg box (0.20 x 0.12 m) at (0.10, 0.08) the centre
    // of mass is c = 0.7 p / 5.228 and I_c = 0.1092 + 4.528 |c|^2 + 0.7 (0.2^2 + 0.12^2) / 12
    // + 0.7 |p - c|^2. A pure torque is a couple: no force on the centre of mass.
    let tau = 0.05;
    let cfg = DisturbanceConfig {
        torque_bias_nm: tau,
        ..Default::default()
    };
    let n = 1000;
    let t = n as f64 * DT;
    for loaded in [false, true] {
        let mut p = plant_at([0.1, -0.2, 0.3], [0.0; 3], &[boxed(0.7, [0.10, 0.08], 0.0)]);
        let izz = if loaded {
            p.attach(0);
            let m = MASS + 0.7;
            let c = [0.7 * 0.10 / m, 0.7 * 0.08 / m];
            let pc = [0.10 - c[0], 0.08 - c[1]];
            IZZ + MASS * (c[0] * c[0] + c[1] * c[1])
                + 0.7 * (0.2 * 0.2 + 0.12 * 0.12) / 12.0
                + 0.7 * (pc[0] * pc[0] + pc[1] * pc[1])
        } else {
            IZZ
        };
        let mut d = Disturbances::new(&cfg, DT, 3).unwrap();
        coast(&mut p, &mut d, n);
        let s = p.state();
        close(s.izz_com_kgm2, izz, 1e-12, "I_c");
        close(s.vel_in_world.z, tau * t / izz, 1e-9, "omega");
        if !loaded {
            assert_eq!(s.vel_in_world.x, 0.0);
            assert_eq!(s.vel_in_world.y, 0.0);
        }
    }
}

#[test]
fn a_constant_body_force_bias_accelerates_along_the_rotated_direction() {
    // F_body = (0.3, -0.2) N at the body origin, heading 0.7 rad, unloaded: the origin is
    // the centre of mass, so no torque, the heading stays and v = R(0.7) F t / m.
    let f = [0.3, -0.2];
    let theta = 0.7;
    let cfg = DisturbanceConfig {
        force_bias_in_body_n: f,
        ..Default::default()
    };
    let mut p = plant_at([0.0, 0.0, theta], [0.0; 3], &[]);
    let mut d = Disturbances::new(&cfg, DT, 3).unwrap();
    let n = 800;
    coast(&mut p, &mut d, n);
    let s = p.state();
    let fw = rot(theta, f);
    for i in 0..2 {
        close(s.vel_in_world[i], fw[i] * n as f64 * DT / MASS, 1e-12, "v");
    }
    assert_eq!(s.vel_in_world.z, 0.0);
    assert_eq!(s.pose_in_world.z, theta);

    // With the box on, the force still acts at the body origin, so one step gives the
    // centre of mass Delta-v = R F dt / m and Delta-omega = ((0 - R c) x R F) dt / I_c.
    let mut p = plant_at(
        [0.0, 0.0, theta],
        [0.0; 3],
        &[boxed(0.7, [0.10, 0.08], 0.0)],
    );
    p.attach(0);
    let s0 = p.state();
    let mut d = Disturbances::new(&cfg, DT, 3).unwrap();
    coast(&mut p, &mut d, 1);
    let m = MASS + 0.7;
    let c = [0.7 * 0.10 / m, 0.7 * 0.08 / m];
    let cw = rot(theta, c);
    let want_omega = cross([-cw[0], -cw[1]], fw) * DT / s0.izz_com_kgm2;
    let s = p.state();
    close(s.vel_in_world.z, want_omega, 1e-12, "omega loaded");
    // The body turned about the centre of mass by atan(omega dt) over the step (rapier's
    // rotation update, src/plant/mod.rs), so the origin velocity is
    // v_c + omega x (origin - c) with c rotated to the new heading.
    let theta1 = theta + (want_omega * DT).atan();
    close(s.pose_in_world.z, theta1, 1e-12, "heading");
    let cw1 = rot(theta1, c);
    let v_c = [fw[0] * DT / m, fw[1] * DT / m];
    let want_v = [
        v_c[0] - want_omega * (-cw1[1]),
        v_c[1] + want_omega * (-cw1[0]),
    ];
    for i in 0..2 {
        close(s.vel_in_world[i], want_v[i], 1e-12, "v loaded");
    }
}

// ---------------------------------------------------------------------------------------
// Ornstein-Uhlenbeck force and torque

#[test]
fn the_torque_process_is_the_documented_exact_discretisation_of_stream_5() {
    // x_0 = s z_0, x_{k+1} = x_k e^{-dt/T} + s sqrt(1 - e^{-2 dt/T}) z_{k+1}, z from
    // stream 5 (one normal per step); the value over step k is x_k.
    let (s, t) = (0.02, 0.3);
    let cfg = DisturbanceConfig {
        torque_ou: Some(TorqueOuSpec {
            std_nm: s,
            correlation_time_s: t,
        }),
        ..Default::default()
    };
    let mut d = Disturbances::new(&cfg, DT, 42).unwrap();
    let z = documented_normals(42, 5, 50);
    let e = (-DT / t).exp();
    let mut x = s * z[0];
    for k in 0..50 {
        if k > 0 {
            x = x * e + s * (1.0 - (-2.0 * DT / t).exp()).sqrt() * z[k];
        }
        let w = d.update(&still_state());
        close(w.torque_about_com_nm, x, 1e-12, &format!("step {k}"));
        assert_eq!(w.force_in_world_n, [0.0, 0.0]);
    }
    // reset() starts the same sequence again.
    d.reset();
    close(
        d.update(&still_state()).torque_about_com_nm,
        s * z[0],
        1e-15,
        "after reset",
    );
}

#[test]
fn the_force_process_draws_x_then_y_from_stream_6_whatever_the_std() {
    // Two normals per step from stream 6: x gets z_{2k}, y gets z_{2k+1}. A zero std on x
    // leaves y's draws unchanged (the numbers are drawn whatever the std). Body frame at
    // the body origin: at heading 0.4 the world force is R(0.4) x.
    let (t, theta) = (0.2, 0.4);
    let make = |std_n: [f64; 2]| {
        Disturbances::new(
            &DisturbanceConfig {
                force_ou: Some(ForceOuSpec {
                    std_n,
                    correlation_time_s: t,
                }),
                ..Default::default()
            },
            DT,
            9,
        )
        .unwrap()
    };
    let mut both = make([0.1, 0.05]);
    let mut y_only = make([0.0, 0.05]);
    let z = documented_normals(9, 6, 40);
    let e = (-DT / t).exp();
    let q = (1.0 - (-2.0 * DT / t).exp()).sqrt();
    let mut x = [0.1 * z[0], 0.05 * z[1]];
    let mut state = still_state();
    state.pose_in_world.z = theta;
    for k in 0..20 {
        if k > 0 {
            x = [
                x[0] * e + 0.1 * q * z[2 * k],
                x[1] * e + 0.05 * q * z[2 * k + 1],
            ];
        }
        let w = both.update(&state);
        let want = rot(theta, x);
        for i in 0..2 {
            close(w.force_in_world_n[i], want[i], 1e-12, &format!("step {k}"));
        }
        assert!(
            w.torque_about_com_nm.abs() < 1e-15,
            "no moment about the origin"
        );
        let wy = y_only.update(&state);
        let want_y = rot(theta, [0.0, x[1]]);
        for i in 0..2 {
            close(wy.force_in_world_n[i], want_y[i], 1e-12, "y alone");
        }
    }
}

/// Sample variance and autocorrelation at lags `lags` (in steps) of `x`.
fn variance_and_autocorrelation(x: &[f64], lags: &[usize]) -> (f64, Vec<f64>) {
    let n = x.len() as f64;
    let mean = x.iter().sum::<f64>() / n;
    let c0 = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
    let r = lags
        .iter()
        .map(|&l| {
            let c: f64 = x[..x.len() - l]
                .iter()
                .zip(&x[l..])
                .map(|(a, b)| (a - mean) * (b - mean))
                .sum::<f64>()
                / n;
            c / c0
        })
        .collect();
    (c0, r)
}

#[test]
fn the_processes_have_the_stated_variance_and_correlation_over_a_long_run() {
    // 10^6 steps of 5 ms with T = 0.1 s (20 steps): the process is AR(1) with
    // rho = e^{-dt/T} = e^{-0.05} per step. For AR(1) the sample
    // variance has relative std sqrt(2 (1 + rho^2) / ((1 - rho^2) N)) = 0.0063 and the
    // lag-L autocorrelation (Bartlett) std sqrt(((1 + rho^2)(1 - rho^2L) / (1 - rho^2)
    // - 2 L rho^2L) / N) = 0.0035 at L = T / dt = 20. The tolerances, 5 % on the variance
    // and 0.05 on the autocorrelation, are 8 and 14 of those stds: a fixed seed, and any
    // error in the discretisation (a wrong decay or innovation factor by even 10 %) fails.
    let n = 1_000_000;
    let t = 0.1;
    let lag = 20; // T / dt
    let cfg = DisturbanceConfig {
        torque_ou: Some(TorqueOuSpec {
            std_nm: 0.03,
            correlation_time_s: t,
        }),
        force_ou: Some(ForceOuSpec {
            std_n: [0.2, 0.08],
            correlation_time_s: t,
        }),
        ..Default::default()
    };
    let mut d = Disturbances::new(&cfg, DT, 2024).unwrap();
    let state = still_state();
    let mut tq = Vec::with_capacity(n);
    let mut fx = Vec::with_capacity(n);
    let mut fy = Vec::with_capacity(n);
    for _ in 0..n {
        let w = d.update(&state);
        tq.push(w.torque_about_com_nm);
        fx.push(w.force_in_world_n[0]);
        fy.push(w.force_in_world_n[1]);
    }
    for (name, x, s) in [("torque", &tq, 0.03), ("fx", &fx, 0.2), ("fy", &fy, 0.08)] {
        let (var, r) = variance_and_autocorrelation(x, &[lag, 2 * lag]);
        assert!(
            (var / (s * s) - 1.0).abs() < 0.05,
            "{name}: variance {var} vs {}",
            s * s
        );
        assert!(
            (r[0] - (-1.0f64).exp()).abs() < 0.05,
            "{name}: lag-T autocorrelation {} vs e^-1",
            r[0]
        );
        assert!(
            (r[1] - (-2.0f64).exp()).abs() < 0.05,
            "{name}: lag-2T autocorrelation {} vs e^-2",
            r[1]
        );
    }
    // The axes are independent: the cross-correlation at lag 0 has std about
    // sqrt((1 + rho^2) / ((1 - rho^2) N)) = 0.0045; 0.05 is 11 of those.
    let mx = fx.iter().sum::<f64>() / n as f64;
    let my = fy.iter().sum::<f64>() / n as f64;
    let cxy: f64 = fx
        .iter()
        .zip(&fy)
        .map(|(a, b)| (a - mx) * (b - my))
        .sum::<f64>()
        / n as f64;
    let rho_xy = cxy / (0.2 * 0.08);
    assert!(rho_xy.abs() < 0.05, "cross-correlation {rho_xy}");
}

// ---------------------------------------------------------------------------------------
// Uneven table

/// `grad h` of `h = sum A sin(2 pi (x cos psi + y sin psi) / lambda + phi)` at `p`, by hand.
fn slope(waves: &[(f64, f64, f64, f64)], p: [f64; 2]) -> [f64; 2] {
    let mut g = [0.0; 2];
    for &(a, lambda, psi, phi) in waves {
        let k = TAU / lambda;
        let d = a * k * (k * (p[0] * psi.cos() + p[1] * psi.sin()) + phi).cos();
        g[0] += d * psi.cos();
        g[1] += d * psi.sin();
    }
    g
}

#[test]
fn a_body_at_rest_on_the_uneven_table_accelerates_at_minus_g_grad_h() {
    let waves = [(5e-4, 0.8, 0.6, 0.3), (2e-4, 0.25, -1.2, 0.0)];
    let cfg = DisturbanceConfig {
        table_waves: waves
            .iter()
            .map(|&(a, l, psi, phi)| TableWave {
                amplitude_m: a,
                wavelength_m: l,
                direction_rad: psi,
                phase_rad: phi,
            })
            .collect(),
        ..Default::default()
    };
    let p0 = [0.3, -0.2];
    // Unloaded: one step from rest at p0 gives v = -g grad h(p0) dt, no rotation.
    let mut p = plant_at([p0[0], p0[1], 0.0], [0.0; 3], &[]);
    let mut d = Disturbances::new(&cfg, DT, 1).unwrap();
    coast(&mut p, &mut d, 1);
    let g = slope(&waves, p0);
    assert!(g[0].abs() > 1e-4 && g[1].abs() > 1e-4, "a real slope {g:?}");
    let s = p.state();
    for i in 0..2 {
        close(
            s.vel_in_world[i],
            -STANDARD_GRAVITY_MPS2 * g[i] * DT,
            1e-12,
            "v",
        );
    }
    assert_eq!(s.vel_in_world.z, 0.0);
    // With the box on at heading 0.4 the slope is taken at the centre of mass,
    // p0 + R(0.4) c, and the acceleration is the same whatever the mass.
    let mut p = plant_at(
        [p0[0], p0[1], 0.4],
        [0.0; 3],
        &[boxed(0.7, [0.10, 0.08], 0.0)],
    );
    p.attach(0);
    let mut d = Disturbances::new(&cfg, DT, 1).unwrap();
    coast(&mut p, &mut d, 1);
    let m = MASS + 0.7;
    let cw = rot(0.4, [0.7 * 0.10 / m, 0.7 * 0.08 / m]);
    let g = slope(&waves, [p0[0] + cw[0], p0[1] + cw[1]]);
    let s = p.state();
    for i in 0..2 {
        close(
            s.vel_in_world[i],
            -STANDARD_GRAVITY_MPS2 * g[i] * DT,
            1e-12,
            "v loaded",
        );
    }
    assert_eq!(s.vel_in_world.z, 0.0, "the force is at the centre of mass");
}

// ---------------------------------------------------------------------------------------
// Thruster irregularities

#[test]
fn a_misaligned_moved_nozzle_pushes_along_its_actual_direction_at_its_actual_point() {
    // T2 (docs/platform.md: +Y_B, beta = 90 deg, at (0.14, -0.14)) turned by a = 0.1 rad and
    // moved by d = (0.01, -0.02): F' = T (cos(beta + a), sin(beta + a)) at
    // r' = (0.15, -0.16), torque r' x F'. Fired alone for one step at heading 0.3 from
    // rest (unloaded: centre of mass = body origin): Delta-v = R(0.3) F' dt / m and
    // Delta-omega = (r' x F') dt / I.
    let a = 0.1;
    let d = [0.01, -0.02];
    let mut mis = [0.0; N_THRUSTERS];
    mis[1] = a;
    let mut off = [[0.0; 2]; N_THRUSTERS];
    off[1] = d;
    let cfg = ActuatorConfig {
        misalignment_rad: Some(mis),
        point_offset_in_body_m: Some(off),
        ..Default::default()
    };
    let mut act = Actuators::new(&cfg, TMAX, DT, 1).unwrap();
    let as_built = act.as_built(&Platform::ltu_slider());
    let init = InitialState {
        pose: [0.0, 0.0, 0.3],
        velocity: [0.0; 3],
    };
    let mut p = Plant::new(&as_built, &[], &init, DT).unwrap();
    let thrust = act.update(&open(&[1]));
    assert_eq!(thrust[1], TMAX);
    p.step_thrust(&thrust);
    let f_body = [TMAX * (BETA[1] + a).cos(), TMAX * (BETA[1] + a).sin()];
    let r = [POS[1][0] + d[0], POS[1][1] + d[1]];
    let torque = cross(r, f_body);
    let fw = rot(0.3, f_body);
    let s = p.state();
    for i in 0..2 {
        close(s.vel_in_world[i], fw[i] * DT / MASS, 1e-12, "Delta-v");
    }
    close(s.vel_in_world.z, torque * DT / IZZ, 1e-12, "Delta-omega");
    // The as-built wrench of 1 N of T2 is the same hand-computed column.
    let w = as_built.wrench_in_body(&std::array::from_fn(|l| if l == 1 { 1.0 } else { 0.0 }));
    close(w.x, f_body[0] / TMAX, 1e-12, "W x");
    close(w.y, f_body[1] / TMAX, 1e-12, "W y");
    close(w.z, torque / TMAX, 1e-12, "W torque");
}

/// A shipped scenario made short: `duration_s` set, peaks from 0 s, `extra` appended.
fn short(path: &str, duration_s: f64, extra: &str) -> Scenario {
    short_text(
        &std::fs::read_to_string(path).unwrap(),
        path,
        duration_s,
        extra,
    )
}

/// [`short`] of the scenario text `text`, read as if at `path`.
fn short_text(text: &str, path: &str, duration_s: f64, extra: &str) -> Scenario {
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with("duration_s") {
            out.push_str(&format!("duration_s = {duration_s:?}\n"));
        } else if line.starts_with("peak_after_s") {
            out.push_str("peak_after_s = 0.0\n");
        } else {
            out.push_str(line);
            out.push('\n');
        }
    }
    out.push_str(extra);
    Scenario::from_str_at(&out, Some(Path::new(path))).unwrap_or_else(|e| panic!("{e}"))
}

fn run_rows(s: &Scenario) -> Vec<LogRow> {
    slider_twin::run::run(s, |_, _| {}).unwrap().rows
}

fn csv(rows: &[LogRow]) -> Vec<u8> {
    let mut out = Vec::new();
    slider_twin::log::write_csv(&mut out, rows).unwrap();
    out
}

#[test]
fn the_log_reports_the_as_built_wrench_and_the_nominal_command() {
    // T2 stuck open and every other valve stuck closed from the start, whatever the
    // controller commands: each tick T2 delivers 0.7 N along beta + a at r', so the logged
    // body wrench about the body origin is (F'x, F'y, r' x F') by hand; the cmd_* columns
    // stay the nominal W (docs/platform.md's table) times the allocated thrusts.
    let mut faults = String::new();
    for th in 1..=8 {
        let kind = if th == 2 {
            "stuck-open"
        } else {
            "stuck-closed"
        };
        faults.push_str(&format!(
            "\n[[actuators.faults]]\nthruster = {th}\nat_s = 0.0\nkind = \"{kind}\"\nallocation_knows = false\n"
        ));
    }
    let extra = format!(
        "\n[actuators]\nmisalignment_rad = [0.0, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
         point_offset_in_body_m = [[0.0, 0.0], [0.01, -0.02], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]\n{faults}"
    );
    let s = short("tests/fixtures/base/hold_noload.toml", 1.0, &extra);
    let rows = run_rows(&s);
    let f_body = [TMAX * (BETA[1] + 0.1).cos(), TMAX * (BETA[1] + 0.1).sin()];
    let torque = cross([0.15, -0.16], f_body);
    let mut commanded = false;
    for r in &rows {
        for l in 0..N_THRUSTERS {
            let want = if l == 1 { TMAX } else { 0.0 };
            close(r.delivered.thrust_n[l], want, 1e-12, "thr");
        }
        let w = r.delivered.wrench_in_body;
        close(w.x, f_body[0], 1e-12, "fx_body_n");
        close(w.y, f_body[1], 1e-12, "fy_body_n");
        close(w.z, torque, 1e-12, "tz_body_nm");
        let mut nominal = [0.0; 3];
        for l in 0..N_THRUSTERS {
            let t = r.cmd.thrust_n[l];
            commanded |= t > 0.0;
            nominal[0] += t * BETA[l].cos();
            nominal[1] += t * BETA[l].sin();
            nominal[2] += t * cross(POS[l], [BETA[l].cos(), BETA[l].sin()]);
        }
        let c = r.cmd.wrench_achieved_in_body;
        for i in 0..3 {
            assert!(
                (c[i] - nominal[i]).abs() < 1e-12,
                "cmd {i}: {} vs {}",
                c[i],
                nominal[i]
            );
        }
    }
    assert!(commanded, "the controller commanded something");
}

#[test]
fn misalignment_angles_drawn_from_stream_7_and_clamped() {
    // s z_l, T1 to T8 from stream 7, clamped to +-0.5 rad.
    for s in [0.05, 0.5] {
        let a = Actuators::new(
            &ActuatorConfig {
                misalignment_std_rad: Some(s),
                ..Default::default()
            },
            TMAX,
            DT,
            11,
        )
        .unwrap();
        let z = documented_normals(11, 7, N_THRUSTERS);
        let want: [f64; N_THRUSTERS] = std::array::from_fn(|l| (s * z[l]).clamp(-0.5, 0.5));
        assert_eq!(a.misalignment_rad(), want, "std {s}");
    }
    let a = Actuators::new(&ActuatorConfig::default(), TMAX, DT, 11).unwrap();
    assert_eq!(a.misalignment_rad(), [0.0; N_THRUSTERS]);
    assert_eq!(a.as_built(&Platform::ltu_slider()), Platform::ltu_slider());
}

#[test]
fn leakage_integrates_to_leak_times_t_and_moves_a_free_body() {
    // All valves closed for 2 s (400 steps), with lags on (rise 20 ms, fall 30 ms): each
    // valve delivers its leak from the first step (the thrust state starts at it), so the
    // impulse is leak_l * t.
    let leak = [0.01, 0.02, 0.03, 0.005, 0.015, 0.0, 0.025, 0.035];
    let mut a = Actuators::new(
        &ActuatorConfig {
            leakage_n: Some(leak),
            rise_time_constant_s: 0.02,
            fall_time_constant_s: 0.03,
            ..Default::default()
        },
        TMAX,
        DT,
        1,
    )
    .unwrap();
    let n = 400;
    let mut impulse = [0.0; N_THRUSTERS];
    for _ in 0..n {
        let t = a.update(&[false; N_THRUSTERS]);
        for l in 0..N_THRUSTERS {
            impulse[l] += t[l] * DT;
        }
    }
    for l in 0..N_THRUSTERS {
        close(
            impulse[l],
            leak[l] * n as f64 * DT,
            1e-12,
            &format!("T{}", l + 1),
        );
    }
    // A stuck-closed valve still leaks; an open one gives T_max, not T_max + leak.
    let mut a = Actuators::new(
        &ActuatorConfig {
            leakage_n: Some(leak),
            faults: vec![FaultSpec {
                thruster: 1,
                at_s: 0.0,
                kind: FaultKind::StuckClosed,
                fraction: None,
                until_s: None,
                allocation_knows: false,
            }],
            ..Default::default()
        },
        TMAX,
        DT,
        1,
    )
    .unwrap();
    let t = a.update(&[true; N_THRUSTERS]);
    assert_eq!(t[0], leak[0]);
    assert_eq!(t[1], TMAX);

    // Free body: leaks of 0.02 N on T3 and T5 (+X_B, moments +0.14 and -0.14 m) and
    // 0.01 N on T2 and T4 (+Y_B, +0.14 and -0.14 m): the net leak wrench by hand is
    // (0.04 N, 0.02 N, 0), so from rest at heading 0 for t = 2 s, v = F t / m.
    let leak = [0.0, 0.01, 0.02, 0.01, 0.02, 0.0, 0.0, 0.0];
    let mut a = Actuators::new(
        &ActuatorConfig {
            leakage_n: Some(leak),
            ..Default::default()
        },
        TMAX,
        DT,
        1,
    )
    .unwrap();
    let mut p = plant_at([0.0; 3], [0.0; 3], &[]);
    for _ in 0..n {
        let t = a.update(&[false; N_THRUSTERS]);
        p.step_thrust(&t);
    }
    let s = p.state();
    let t = n as f64 * DT;
    close(s.vel_in_world.x, 0.04 * t / MASS, 1e-9, "vx");
    close(s.vel_in_world.y, 0.02 * t / MASS, 1e-9, "vy");
    assert!(s.vel_in_world.z.abs() < 1e-15, "omega {}", s.vel_in_world.z);
}

// ---------------------------------------------------------------------------------------
// A payload arriving with a velocity

#[test]
fn an_arriving_payload_brings_its_momentum() {
    // Slider at (0.2, -0.1, 0.5) moving at (0.05, -0.02) m/s, 0.3 rad/s; a 0.7 kg box
    // (0.20 x 0.12 m, own inertia m (a^2 + b^2) / 12) at body (0.12, 0.05), turned 0.3 rad,
    // arrives with v_rel = (0.1, -0.05) body frame relative to the Slider's velocity at its
    // centre, spinning with the Slider. Perfectly inelastic: after the attach the linear
    // momentum is M v_o + m_p (v_field(p) + R v_rel) and the angular momentum about the
    // world origin is conserved too.
    let (pose, vel) = ([0.2, -0.1, 0.5], [0.05, -0.02, 0.3]);
    let (mp, at, v_rel) = (0.7, [0.12, 0.05], [0.1, -0.05]);
    let payload = boxed(mp, at, 0.3);
    let theta = pose[2];
    let w0 = vel[2];
    let rp = rot(theta, at);
    let xp = [pose[0] + rp[0], pose[1] + rp[1]];
    let vr = rot(theta, v_rel);
    let vp = [vel[0] - w0 * rp[1] + vr[0], vel[1] + w0 * rp[0] + vr[1]];
    let p_want = [MASS * vel[0] + mp * vp[0], MASS * vel[1] + mp * vp[1]];
    let i_own = mp * (0.2 * 0.2 + 0.12 * 0.12) / 12.0;
    let l_want = IZZ * w0
        + MASS * cross([pose[0], pose[1]], [vel[0], vel[1]])
        + i_own * w0
        + mp * cross(xp, vp);

    let momentum = |p: &Plant| {
        let s = p.state();
        let m = s.mass_kg;
        let c = rot(s.pose_in_world.z, s.com_in_body_m);
        let w = s.vel_in_world.z;
        let vc = [s.vel_in_world.x - w * c[1], s.vel_in_world.y + w * c[0]];
        let xc = [s.pose_in_world.x + c[0], s.pose_in_world.y + c[1]];
        (
            [m * vc[0], m * vc[1]],
            s.izz_com_kgm2 * w + m * cross(xc, vc),
        )
    };
    let mut arriving = plant_at(pose, vel, std::slice::from_ref(&payload));
    arriving.attach_arriving(0, v_rel);
    assert_eq!(arriving.attached(), &[true]);
    let (pl, l) = momentum(&arriving);
    for i in 0..2 {
        assert!(
            (pl[i] - p_want[i]).abs() < 1e-9,
            "P{i}: {} vs {}",
            pl[i],
            p_want[i]
        );
    }
    assert!((l - l_want).abs() < 1e-9, "L: {l} vs {l_want}");
    // Against a plain attach (the payload set down at the Slider's velocity), the
    // difference is exactly the payload's relative momentum m_p R v_rel.
    let mut plain = plant_at(pose, vel, &[payload]);
    plain.attach(0);
    let (pp, _) = momentum(&plain);
    for i in 0..2 {
        assert!((pl[i] - pp[i] - mp * vr[i]).abs() < 1e-12);
    }
    // The jolt turns the Slider: the rate changed.
    assert!((arriving.state().vel_in_world.z - plain.state().vel_in_world.z).abs() > 1e-3);
}

// ---------------------------------------------------------------------------------------
// Through the loop: each key changes the log; zero values do not

#[test]
fn each_new_key_changes_the_log_and_zero_values_do_not() {
    let path = "tests/fixtures/base/hold_box.toml";
    let base = csv(&run_rows(&short(path, 2.0, "")));
    let zeros = "\n[disturbances]\nforce_bias_in_body_n = [0.0, 0.0]\ntorque_bias_nm = 0.0\n\
        \n[actuators]\nleakage_n = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
        misalignment_rad = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n\
        point_offset_in_body_m = [[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]\n";
    assert!(
        csv(&run_rows(&short(path, 2.0, zeros))) == base,
        "zero-valued keys change the log"
    );
    let variants = [
        "\n[disturbances]\nforce_bias_in_body_n = [0.05, 0.0]\n",
        "\n[disturbances]\ntorque_bias_nm = 0.005\n",
        "\n[disturbances.force_ou]\nstd_n = [0.05, 0.05]\ncorrelation_time_s = 1.0\n",
        "\n[disturbances.torque_ou]\nstd_nm = 0.005\ncorrelation_time_s = 1.0\n",
        "\n[[disturbances.table_waves]]\namplitude_m = 1e-4\nwavelength_m = 0.5\n",
        "\n[actuators]\nleakage_n = [0.01, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n",
        "\n[actuators]\nmisalignment_rad = [0.05, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]\n",
        "\n[actuators]\nmisalignment_std_rad = 0.02\n",
        "\n[actuators]\npoint_offset_in_body_m = [[0.0, 0.01], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]\n",
    ];
    for v in variants {
        assert!(
            csv(&run_rows(&short(path, 2.0, v))) != base,
            "no change from {v}"
        );
    }
}

#[test]
fn an_arrival_velocity_changes_the_run_from_its_attach_step_only() {
    // hold_box with the box attached at 0.5 s (the first step of tick 5), once set down
    // and once arriving at (0.2, 0) m/s: identical rows before the attach; the events of a
    // tick's first step happen before it is measured, so tick 5's state already differs.
    let path = "tests/fixtures/base/hold_box.toml";
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains("attach_s = 0.0"));
    let make = |arrival: &str| {
        let t = text.replace("attach_s = 0.0", &format!("attach_s = 0.5\n{arrival}"));
        short_text(&t, path, 2.0, "")
    };
    let set_down = run_rows(&make(""));
    let arriving = run_rows(&make("arrival_velocity_in_body_mps = [0.2, 0.0]"));
    for k in 0..5 {
        assert!(csv(&set_down[k..=k]) == csv(&arriving[k..=k]), "tick {k}");
    }
    assert_eq!(set_down[5].payloads, "box");
    assert_ne!(
        set_down[5].state.vel_in_world,
        arriving[5].state.vel_in_world
    );
    assert!(csv(&set_down[5..]) != csv(&arriving[5..]));
}

// ---------------------------------------------------------------------------------------
// Bad values are refused with the key named

fn refused(extra: &str, key: &str, value: &str) {
    let path = "tests/fixtures/base/hold_noload.toml";
    let text = std::fs::read_to_string(path).unwrap();
    let e = Scenario::from_str_at(&format!("{text}\n{extra}"), Some(Path::new(path)))
        .and_then(|s| slider_twin::sim::check(&s))
        .err()
        .unwrap_or_else(|| panic!("accepted: {extra}"))
        .to_string();
    assert!(
        e.contains(key) && e.contains(value),
        "{extra}: error {e:?} should name {key} and {value}"
    );
}

#[test]
fn bad_biases_are_refused() {
    refused(
        "[disturbances]\nforce_bias_in_body_n = [0.0, -11.0]",
        "disturbances.force_bias_in_body_n[1]",
        "-11",
    );
    refused(
        "[disturbances]\ntorque_bias_nm = 1.5",
        "disturbances.torque_bias_nm",
        "1.5",
    );
    refused(
        "[disturbances]\ntorque_bias_nm = nan",
        "disturbances.torque_bias_nm",
        "NaN",
    );
}

#[test]
fn bad_random_disturbances_are_refused() {
    refused(
        "[disturbances.force_ou]\nstd_n = [-0.1, 0.1]\ncorrelation_time_s = 1.0",
        "disturbances.force_ou.std_n[0]",
        "-0.1",
    );
    refused(
        "[disturbances.force_ou]\nstd_n = [0.1, 12.0]\ncorrelation_time_s = 1.0",
        "disturbances.force_ou.std_n[1]",
        "12",
    );
    refused(
        "[disturbances.force_ou]\nstd_n = [0.1, 0.1]\ncorrelation_time_s = 1e5",
        "disturbances.force_ou.correlation_time_s",
        "100000",
    );
    refused(
        "[disturbances.torque_ou]\nstd_nm = 2.0\ncorrelation_time_s = 1.0",
        "disturbances.torque_ou.std_nm",
        "2",
    );
    refused(
        "[disturbances.torque_ou]\nstd_nm = 0.01\ncorrelation_time_s = 0.0",
        "disturbances.torque_ou.correlation_time_s",
        "0",
    );
    refused(
        "[disturbances.torque_ou]\nstd_nm = 0.01\ncorrelation_time_s = -inf",
        "disturbances.torque_ou.correlation_time_s",
        "inf",
    );
}

#[test]
fn bad_table_waves_are_refused() {
    refused(
        "[[disturbances.table_waves]]\namplitude_m = 0.002\nwavelength_m = 1.0",
        "disturbances.table_waves[0].amplitude_m",
        "0.002",
    );
    refused(
        "[[disturbances.table_waves]]\namplitude_m = 1e-4\nwavelength_m = 1.0\n\
         [[disturbances.table_waves]]\namplitude_m = 1e-4\nwavelength_m = 0.001",
        "disturbances.table_waves[1].wavelength_m",
        "0.001",
    );
    refused(
        "[[disturbances.table_waves]]\namplitude_m = 1e-4\nwavelength_m = 1.0\ndirection_rad = 7.0",
        "disturbances.table_waves[0].direction_rad",
        "7",
    );
    refused(
        "[[disturbances.table_waves]]\namplitude_m = 1e-4\nwavelength_m = 1.0\nphase_rad = -6.5",
        "disturbances.table_waves[0].phase_rad",
        "-6.5",
    );
}

#[test]
fn bad_thruster_irregularities_are_refused() {
    // 0.5 T_max = 0.35 N.
    refused(
        "[actuators]\nleakage_n = [0.36, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
        "actuators.leakage_n[0]",
        "0.36",
    );
    refused(
        "[actuators]\nleakage_n = [0.0, 0.0, -0.01, 0.0, 0.0, 0.0, 0.0, 0.0]",
        "actuators.leakage_n[2]",
        "-0.01",
    );
    refused(
        "[actuators]\nmisalignment_rad = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.6]",
        "actuators.misalignment_rad[7]",
        "0.6",
    );
    refused(
        "[actuators]\nmisalignment_std_rad = 0.7",
        "actuators.misalignment_std_rad",
        "0.7",
    );
    refused(
        "[actuators]\nmisalignment_std_rad = 0.01\nmisalignment_rad = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
        "actuators.misalignment_std_rad",
        "one or the other",
    );
    refused(
        "[actuators]\npoint_offset_in_body_m = [[0.0, 0.0], [0.0, 0.0], [0.0, 0.06], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]]",
        "actuators.point_offset_in_body_m[2][1]",
        "0.06",
    );
}

#[test]
fn a_bad_arrival_velocity_is_refused() {
    let path = "tests/fixtures/base/hold_box.toml";
    let text = std::fs::read_to_string(path).unwrap().replace(
        "attach_s = 0.0",
        "attach_s = 0.0\narrival_velocity_in_body_mps = [0.0, -1.5]",
    );
    let e = Scenario::from_str_at(&text, Some(Path::new(path)))
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("events[0].arrival_velocity_in_body_mps[1]") && e.contains("-1.5"),
        "{e}"
    );
}
