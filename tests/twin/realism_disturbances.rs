//! Disturbances (`[disturbances]`, src/plant/disturbance.rs) on an uncontrolled Slider:
//! a tilted table accelerates it at g sin(angle) whatever it carries, drag decays its
//! velocity exponentially with time constant m / c (and its rate with I / c_w), a push of
//! F for t changes its velocity by F t / m, off-centre pushes turn it; and the same keys
//! through the whole loop. Every expected value is derived from the parameters.

// Parallel fixed-size arrays (x, y, theta; eight thrusters) read more plainly with index
// loops, as in the library.

use std::path::Path;

use slider_twin::disturbance::{DisturbanceConfig, Disturbances, PushSpec, STANDARD_GRAVITY_MPS2};
use slider_twin::plant::{InitialState, PayloadShape, PayloadSpec, Plant};
use slider_twin::platform::Platform;
use slider_twin::scenario::Scenario;

const DT: f64 = 0.005;
const MASS: f64 = 4.528;
const IZZ: f64 = 0.1092;

fn plant(velocity: [f64; 3], payloads: &[PayloadSpec]) -> Plant {
    let init = InitialState {
        pose: [0.0; 3],
        velocity,
    };
    Plant::new(&Platform::ltu_slider(), payloads, &init, DT).unwrap()
}

/// Runs `n` physics steps with only the disturbances acting.
fn coast(p: &mut Plant, d: &mut Disturbances, n: usize) {
    for _ in 0..n {
        let w = d.update(&p.state());
        p.apply_wrench_for_step(&w);
        p.step(&[false; 8]);
    }
}

fn disk() -> PayloadSpec {
    PayloadSpec {
        name: "disk".into(),
        mass_kg: 5.0,
        shape: PayloadShape::Disk { radius_m: 0.15 },
        position_in_body_m: [0.0, 0.0],
        angle_rad: 0.0,
    }
}

#[test]
fn a_tilted_table_accelerates_at_g_sin_angle_whatever_the_load() {
    // alpha = (0.01, -0.004) rad: a = g (sin 0.01, sin -0.004), the same with the 5 kg
    // disk on (the force scales with the mass). The plant's step is exact for a constant
    // force: after N steps v = a N dt and x = a dt^2 N (N + 1) / 2 (semi-implicit Euler,
    // src/plant/mod.rs).
    let cfg = DisturbanceConfig {
        tilt_rad: [0.01, -0.004],
        ..Default::default()
    };
    let a = [
        STANDARD_GRAVITY_MPS2 * 0.01f64.sin(),
        STANDARD_GRAVITY_MPS2 * (-0.004f64).sin(),
    ];
    for loaded in [false, true] {
        let mut p = plant([0.0; 3], &[disk()]);
        if loaded {
            p.attach(0);
        }
        let mut d = Disturbances::new(&cfg, DT, 0).unwrap();
        let n = 400;
        coast(&mut p, &mut d, n);
        let s = p.state();
        let nf = n as f64;
        for i in 0..2 {
            let v = a[i] * nf * DT;
            let x = a[i] * DT * DT * nf * (nf + 1.0) / 2.0;
            assert!(
                (s.vel_in_world[i] - v).abs() < 1e-12 * v.abs().max(1.0),
                "v{i}"
            );
            assert!((s.pose_in_world[i] - x).abs() < 1e-12, "x{i}");
        }
        assert_eq!(s.vel_in_world.z, 0.0, "no torque about the centre of mass");
    }
}

#[test]
fn linear_drag_decays_the_velocity_with_time_constant_m_over_c() {
    // c = 0.9056 N s/m: tau = m / c = 5 s. v(t) = v0 exp(-t / tau), exactly at every step
    // (the drag impulse is the exact one of the step); v(tau) = v0 / e.
    let c = MASS / 5.0;
    let cfg = DisturbanceConfig {
        linear_drag_n_s_per_m: c,
        ..Default::default()
    };
    let v0 = [0.2, -0.1];
    let mut p = plant([v0[0], v0[1], 0.0], &[]);
    let mut d = Disturbances::new(&cfg, DT, 0).unwrap();
    for step in 1..=2000 {
        coast(&mut p, &mut d, 1);
        let decay = (-(step as f64) * DT * c / MASS).exp();
        let v = p.state().vel_in_world;
        for i in 0..2 {
            assert!(
                (v[i] - v0[i] * decay).abs() < 1e-13,
                "step {step}: {} vs {}",
                v[i],
                v0[i] * decay
            );
        }
        if step == 1000 {
            // t = 5 s = tau
            assert!((v.x - 0.2 / std::f64::consts::E).abs() < 1e-13);
        }
    }
}

#[test]
fn angular_drag_decays_the_rate_with_time_constant_i_over_c() {
    // c_w = 0.0546 N m s/rad: tau = I / c_w = 2 s; omega(t) = omega0 exp(-t / tau).
    let cw = IZZ / 2.0;
    let cfg = DisturbanceConfig {
        angular_drag_n_m_s_per_rad: cw,
        ..Default::default()
    };
    let mut p = plant([0.0, 0.0, 0.5], &[]);
    let mut d = Disturbances::new(&cfg, DT, 0).unwrap();
    coast(&mut p, &mut d, 400);
    let w = p.state().vel_in_world.z;
    let want = 0.5 * (-2.0f64 / 2.0).exp();
    assert!((w - want).abs() < 1e-13, "{w} vs {want}");
    assert!(p.state().vel_in_world.x.abs() < 1e-15);
}

#[test]
fn a_push_of_f_for_t_gives_delta_v_f_t_over_m() {
    // At the body origin (the centre of mass, unloaded): Delta-v = F t / m exactly, also
    // when the pulse does not start or end on a physics step (each step gets its share).
    for (at, dur) in [(0.1, 0.2), (0.0123, 0.1037), (0.5, 0.001)] {
        let f = [0.8, -0.3];
        let cfg = DisturbanceConfig {
            pushes: vec![PushSpec {
                at_s: at,
                duration_s: dur,
                force_n: f,
                point_in_body_m: [0.0, 0.0],
            }],
            ..Default::default()
        };
        let mut p = plant([0.0; 3], &[]);
        let mut d = Disturbances::new(&cfg, DT, 0).unwrap();
        coast(&mut p, &mut d, 200);
        let v = p.state().vel_in_world;
        for i in 0..2 {
            let want = f[i] * dur / MASS;
            assert!(
                (v[i] - want).abs() < 1e-12,
                "at {at} dur {dur}: {} vs {want}",
                v[i]
            );
        }
        assert_eq!(v.z, 0.0);
    }
}

#[test]
fn a_push_starts_at_its_first_step_and_not_before() {
    // Push from 0.1 s (step 20): nothing in steps 0..20, F dt / m per step after.
    let cfg = DisturbanceConfig {
        pushes: vec![PushSpec {
            at_s: 0.1,
            duration_s: 0.05,
            force_n: [1.0, 0.0],
            point_in_body_m: [0.0, 0.0],
        }],
        ..Default::default()
    };
    let mut p = plant([0.0; 3], &[]);
    let mut d = Disturbances::new(&cfg, DT, 0).unwrap();
    for k in 0..40 {
        coast(&mut p, &mut d, 1);
        let steps_in = (k + 1).clamp(20, 30) - 20;
        let want = steps_in as f64 * DT / MASS;
        assert!((p.state().vel_in_world.x - want).abs() < 1e-14, "step {k}");
    }
}

#[test]
fn an_off_centre_push_also_turns_the_body() {
    // F = (1, 0) N at the body point (0, 0.2) for 20 ms: torque r_x F_y - r_y F_x =
    // -0.2 N m, Delta-omega = -0.2 x 0.02 / I, Delta-v = F t / m; the body turns by
    // < 2e-4 rad meanwhile, which changes the moment by a relative 2e-8.
    let cfg = DisturbanceConfig {
        pushes: vec![PushSpec {
            at_s: 0.0,
            duration_s: 0.02,
            force_n: [1.0, 0.0],
            point_in_body_m: [0.0, 0.2],
        }],
        ..Default::default()
    };
    let mut p = plant([0.0; 3], &[]);
    let mut d = Disturbances::new(&cfg, DT, 0).unwrap();
    coast(&mut p, &mut d, 10);
    let v = p.state().vel_in_world;
    assert!((v.x - 0.02 / MASS).abs() < 1e-14);
    let want = -0.2 * 0.02 / IZZ;
    assert!((v.z - want).abs() < 1e-6 * want.abs(), "{} vs {want}", v.z);
}

#[test]
fn drag_acts_at_the_centre_of_mass_with_a_payload_off_centre() {
    // A 1 kg disk at (0.1, 0) body: m = 5.528, the centre of mass at 0.0181 m. The body
    // translating (no rotation): the centre of mass's velocity decays as
    // exp(-c t / m_total), the rotation stays zero.
    let payload = PayloadSpec {
        name: "off".into(),
        mass_kg: 1.0,
        shape: PayloadShape::Disk { radius_m: 0.05 },
        position_in_body_m: [0.1, 0.0],
        angle_rad: 0.0,
    };
    let mut p = plant([0.1, 0.05, 0.0], &[payload]);
    p.attach(0);
    let m = p.state().mass_kg;
    assert!((m - 5.528).abs() < 1e-12);
    let c = 2.0;
    let mut d = Disturbances::new(
        &DisturbanceConfig {
            linear_drag_n_s_per_m: c,
            ..Default::default()
        },
        DT,
        0,
    )
    .unwrap();
    coast(&mut p, &mut d, 600);
    let s = p.state();
    let decay = (-600.0 * DT * c / m).exp();
    assert!((s.vel_in_world.x - 0.1 * decay).abs() < 1e-13);
    assert!((s.vel_in_world.y - 0.05 * decay).abs() < 1e-13);
    assert!(s.vel_in_world.z.abs() < 1e-15);
}

#[test]
fn in_the_loop_the_controller_fights_a_tilt() {
    // hold_noload with the table tilted 5 mrad towards +X (0.22 N at 4.528 kg, 16 % of
    // the 1.4 N the thrusters give along X): the run finishes; compared with the level
    // table, the Slider sits further towards +X on average over the last 30 s, and the
    // thrusters push towards -X on average (the mean body force, the body turned by at
    // most the heading error, is negative in world X).
    let path = "tests/fixtures/base/hold_noload.toml";
    let text = std::fs::read_to_string(path).unwrap();
    let level = Scenario::from_str_at(&text, Some(Path::new(path))).unwrap();
    let tilted = Scenario::from_str_at(
        &format!("{text}\n[disturbances]\ntilt_rad = [0.005, 0.0]\n"),
        Some(Path::new(path)),
    )
    .unwrap();
    let a = slider_twin::run::run(&level, |_, _| {}).unwrap();
    let b = slider_twin::run::run(&tilted, |_, _| {}).unwrap();
    let late = |rows: &[slider_twin::log::LogRow], f: &dyn Fn(&slider_twin::log::LogRow) -> f64| {
        let v: Vec<f64> = rows.iter().filter(|r| r.t_s >= 30.0).map(f).collect();
        v.iter().sum::<f64>() / v.len() as f64
    };
    let x = |r: &slider_twin::log::LogRow| r.state.pose_in_world.x;
    let fx_world = |r: &slider_twin::log::LogRow| {
        let th = r.state.pose_in_world.z;
        let w = r.delivered.wrench_in_body;
        th.cos() * w.x - th.sin() * w.y
    };
    assert!(late(&b.rows, &x) > late(&a.rows, &x));
    let push_back = late(&b.rows, &fx_world);
    assert!(push_back < 0.0, "mean world force {push_back}");
    // Holding still, its mean thrust balances the tilt force m g sin(alpha) = 0.222 N (to
    // 10 %: the momentum it gains or loses over the window is small against 0.222 N x 30 s).
    let tilt = MASS * STANDARD_GRAVITY_MPS2 * 0.005f64.sin();
    assert!(
        (push_back + tilt).abs() < 0.1 * tilt,
        "{push_back} vs -{tilt}"
    );
}
