//! The measurement model (`[measurement]`, src/plant/mocap.rs): noise statistics, sample
//! rate, latency and jitter, dropped samples, out-of-order delivery, differentiated and
//! filtered velocity, and the same through the whole simulation loop. Every expected
//! value is derived from the parameters (stated next to each assertion).

// Parallel fixed-size arrays (x, y, theta; eight thrusters) read more plainly with index
// loops, as in the library.

use crate::common;
use std::f64::consts::{PI, TAU};
use std::path::Path;

use slider_twin::mocap::{JitterKind, MeasurementConfig, MotionCapture, VelocitySource};
use slider_twin::msg::{PlantState, Vec3};
use slider_twin::scenario::Scenario;

const DT: f64 = 0.005;

fn state(k: u64, pose: [f64; 3], vel: [f64; 3]) -> PlantState {
    PlantState {
        t_s: k as f64 * DT,
        pose_in_world: Vec3::from(pose),
        vel_in_world: Vec3::from(vel),
        mass_kg: 4.528,
        izz_com_kgm2: 0.1092,
        com_in_body_m: [0.0; 2],
    }
}

/// A state whose x is its step index: the measured x says which step was captured.
fn tagged(k: u64) -> PlantState {
    state(k, [k as f64, 0.0, 0.0], [0.0; 3])
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, var.sqrt())
}

/// Tolerances at 4 sigma for `n` independent draws of N(0, s^2): the sample mean has
/// standard deviation `s / sqrt(n)`, the sample standard deviation about
/// `s / sqrt(2 (n - 1))`.
fn assert_gaussian_stats(v: &[f64], s: f64, what: &str) {
    let n = v.len() as f64;
    let (m, sd) = mean_std(v);
    let tol_mean = 4.0 * s / n.sqrt();
    let tol_sd = 4.0 * s / (2.0 * (n - 1.0)).sqrt();
    assert!(
        m.abs() <= tol_mean,
        "{what}: mean {m} beyond 4 sigma {tol_mean}"
    );
    assert!(
        (sd - s).abs() <= tol_sd,
        "{what}: std {sd} vs {s}, beyond 4 sigma {tol_sd}"
    );
}

#[test]
fn pose_noise_has_zero_mean_and_the_configured_std_per_axis() {
    let std = [0.002, 0.005, 0.01];
    let cfg = MeasurementConfig {
        noise_std: std,
        ..Default::default()
    };
    let mut m = MotionCapture::new(&cfg, DT, 42).unwrap();
    let truth = [1.0, -2.0, 7.0];
    let n = 40_000;
    let mut err = [vec![], vec![], vec![]];
    for k in 0..n {
        let got = m.update(&state(k, truth, [0.0; 3]));
        for i in 0..3 {
            err[i].push(got.pose_in_world[i] - truth[i]);
        }
    }
    // n = 40 000: mean within 4 s / 200 = 0.02 s, std within 4 s / 283 = 0.014 s.
    for i in 0..3 {
        assert_gaussian_stats(&err[i], std[i], &format!("axis {i}"));
    }
    // Independent axes and samples: correlation coefficients within 4 / sqrt(n) = 0.02.
    let corr = |a: &[f64], b: &[f64]| {
        let (ma, sa) = mean_std(a);
        let (mb, sb) = mean_std(b);
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - ma) * (y - mb))
            .sum::<f64>()
            / ((a.len() as f64 - 1.0) * sa * sb)
    };
    let tol = 4.0 / (n as f64).sqrt();
    assert!(corr(&err[0], &err[1]).abs() < tol);
    assert!(corr(&err[1], &err[2]).abs() < tol);
    assert!(
        corr(&err[0][1..], &err[0][..n as usize - 1]).abs() < tol,
        "lag-1"
    );
}

#[test]
fn noise_on_one_axis_does_not_change_the_draws_of_another_nor_drops() {
    // Stream independence (crate::scenario::random): the heading noise of every sample is
    // the same with or without x noise and with or without drops.
    let run = |cfg: MeasurementConfig| {
        let mut m = MotionCapture::new(&cfg, DT, 5).unwrap();
        (0..2000)
            .map(|k| m.update(&tagged(k)))
            .map(|s| (s.pose_in_world.x, s.pose_in_world.z))
            .collect::<Vec<_>>()
    };
    let theta_only = run(MeasurementConfig {
        noise_std: [0.0, 0.0, 0.01],
        ..Default::default()
    });
    let with_x = run(MeasurementConfig {
        noise_std: [0.01, 0.0, 0.01],
        ..Default::default()
    });
    for (a, b) in theta_only.iter().zip(&with_x) {
        assert_eq!(a.1, b.1);
    }
    let with_drops = run(MeasurementConfig {
        noise_std: [0.0, 0.0, 0.01],
        drop_probability: 0.5,
        ..Default::default()
    });
    // Where a sample got through (x = its step), its heading noise is the same draw.
    for (k, (a, b)) in theta_only.iter().zip(&with_drops).enumerate() {
        if b.0 == k as f64 {
            assert_eq!(a.1, b.1, "step {k}");
        }
    }
}

#[test]
fn a_step_appears_exactly_latency_later_rounded_up_to_a_physics_step() {
    // True x jumps from 0 to 1 at step 100. The sample captured at step 100 is delivered
    // at the first step at or after 100 dt + latency: step 100 + ceil(latency / dt).
    for (latency, extra_steps) in [(0.0, 0), (0.05, 10), (0.0123, 3), (0.2, 40)] {
        let cfg = MeasurementConfig {
            latency_s: latency,
            ..Default::default()
        };
        let mut m = MotionCapture::new(&cfg, DT, 1).unwrap();
        let mut first_seen = None;
        for k in 0..400u64 {
            let x = if k >= 100 { 1.0 } else { 0.0 };
            let got = m.update(&state(k, [x, 0.0, 0.0], [0.0; 3]));
            if got.pose_in_world.x == 1.0 && first_seen.is_none() {
                first_seen = Some(k);
                // Its capture time is the step of the jump.
                assert!((got.t_s - 100.0 * DT).abs() < 1e-12);
            }
        }
        assert_eq!(first_seen, Some(100 + extra_steps), "latency {latency}");
    }
}

#[test]
fn uniform_jitter_delays_lie_in_latency_to_latency_plus_jitter() {
    // 20 Hz at dt = 1 ms (a sample every 50 steps) with at most 30 ms of jitter: no sample
    // can overtake another, so every sample is seen and its delay (delivery step minus
    // capture step) is observable. Delay = 20 ms + U[0, 30 ms), delivered at the first
    // step at or after: delay_steps in [20, 50]. Mean of the continuous delay 35 ms; the
    // step rounding adds up to 1 ms: 35.5 ms expected, and the mean of n = 2000 uniform
    // delays has std 30 ms / sqrt(12 n) = 0.19 ms; tolerance 4 sigma + 0.5 ms.
    let dt = 0.001;
    let cfg = MeasurementConfig {
        rate_hz: Some(20.0),
        latency_s: 0.02,
        jitter_s: 0.03,
        jitter: JitterKind::Uniform,
        ..Default::default()
    };
    let mut m = MotionCapture::new(&cfg, dt, 3).unwrap();
    let mut delays = Vec::new();
    // The initial state (x = 0) is held until the first sample arrives; sample 0 (also
    // x = 0) cannot be told from it and is not counted.
    let mut held = 0.0;
    for k in 0..100_050u64 {
        let got = m.update(&state(k, [k as f64, 0.0, 0.0], [0.0; 3]));
        if got.pose_in_world.x != held {
            held = got.pose_in_world.x;
            delays.push((k as f64 - held) * dt);
        }
    }
    assert_eq!(m.stats().stale, 0);
    assert!(delays.len() >= 1999, "{} samples seen", delays.len());
    for d in &delays {
        assert!(*d >= 0.02 - 1e-12 && *d <= 0.05 + 1e-12, "delay {d}");
    }
    let (mean, _) = mean_std(&delays);
    let tol = 4.0 * 0.03 / (12.0 * delays.len() as f64).sqrt() + 0.0005;
    assert!((mean - 0.0355).abs() <= tol, "mean delay {mean}");
    // The range is used: some delays near each end.
    assert!(delays.iter().any(|d| *d <= 0.022) && delays.iter().any(|d| *d >= 0.048));
}

#[test]
fn gaussian_jitter_is_a_half_normal_extra_delay() {
    // delay = 10 ms + |z| 8 ms: never below 10 ms; mean 10 + 8 sqrt(2/pi) = 16.383 ms,
    // std of the half-normal 8 sqrt(1 - 2/pi) = 4.823 ms; n = 2000: 4 sigma of the mean
    // 0.43 ms, plus up to 1 ms of step rounding (+0.5 ms on average).
    let dt = 0.001;
    let cfg = MeasurementConfig {
        rate_hz: Some(10.0),
        latency_s: 0.01,
        jitter_s: 0.008,
        jitter: JitterKind::Gaussian,
        ..Default::default()
    };
    let mut m = MotionCapture::new(&cfg, dt, 4).unwrap();
    let mut delays = Vec::new();
    // The initial state (x = 0) is held until the first sample arrives; sample 0 (also
    // x = 0) cannot be told from it and is not counted.
    let mut held = 0.0;
    for k in 0..200_100u64 {
        let got = m.update(&state(k, [k as f64, 0.0, 0.0], [0.0; 3]));
        if got.pose_in_world.x != held {
            held = got.pose_in_world.x;
            delays.push((k as f64 - held) * dt);
        }
    }
    assert!(delays.iter().all(|d| *d >= 0.01 - 1e-12));
    let (mean, _) = mean_std(&delays);
    let expected = 0.01 + 0.008 * (2.0 / PI).sqrt() + 0.0005;
    let tol = 4.0 * 0.008 * (1.0 - 2.0 / PI).sqrt() / (delays.len() as f64).sqrt() + 0.0005;
    assert!(
        (mean - expected).abs() <= tol,
        "mean delay {mean} vs {expected}"
    );
}

#[test]
fn jitter_larger_than_the_interval_keeps_the_newest_capture() {
    // A sample every step, delays 5 ms + U[0, 50 ms): samples overtake each other. The
    // controller's capture time never goes back, its age is never below the fixed
    // latency (1 step), and some late arrivals are discarded.
    let cfg = MeasurementConfig {
        latency_s: 0.005,
        jitter_s: 0.05,
        ..Default::default()
    };
    let mut m = MotionCapture::new(&cfg, DT, 8).unwrap();
    let mut last = 0.0;
    for k in 0..20_000u64 {
        let got = m.update(&tagged(k));
        let captured = got.pose_in_world.x;
        assert!(
            captured >= last,
            "step {k}: went back to {captured} from {last}"
        );
        if k >= 1 && got.t_s > 0.0 {
            assert!(
                captured <= (k - 1) as f64,
                "step {k}: age below the latency"
            );
        }
        last = captured;
    }
    let s = m.stats();
    assert!(s.stale > 1000, "{s:?}");
    // Every sample is accounted for: accepted, stale, or still in flight at the end (at
    // most the 55 ms window's 11 steps of samples).
    let in_flight = s.captured - s.accepted - s.stale - s.dropped;
    assert!(in_flight <= 11, "{s:?}");
}

#[test]
fn dropped_samples_hold_the_previous_value() {
    // No latency, a sample per step, each lost with p = 0.3: at each step the controller
    // sees either this step's sample or, if it was lost, exactly the previous value. The
    // number of held steps equals the number of drops, and the drop rate is p within
    // 4 sigma = 4 sqrt(p (1 - p) / n).
    let p = 0.3;
    let cfg = MeasurementConfig {
        drop_probability: p,
        ..Default::default()
    };
    let mut m = MotionCapture::new(&cfg, DT, 11).unwrap();
    let n = 20_000u64;
    let mut previous = m.update(&tagged(0)).pose_in_world.x;
    let mut held = 0u64;
    for k in 1..n {
        let x = m.update(&tagged(k)).pose_in_world.x;
        if x != k as f64 {
            assert_eq!(
                x, previous,
                "step {k}: neither the new sample nor the held one"
            );
            held += 1;
        }
        previous = x;
    }
    // Sample 0 looks like the initial state it replaces, so its drop is not visible.
    let dropped = m.stats().dropped;
    assert!(
        held == dropped || held + 1 == dropped,
        "{held} held, {dropped} dropped"
    );
    let rate = m.stats().dropped as f64 / n as f64;
    assert!(
        (rate - p).abs() <= 4.0 * (p * (1.0 - p) / n as f64).sqrt(),
        "rate {rate}"
    );
}

#[test]
fn differentiated_velocity_follows_a_velocity_step_with_the_filter_time_constant() {
    // At rest until t = 0, then constant velocity v (x = v t, theta = w t). Samples every
    // step, no noise: every difference quotient is exactly v, so the filter (exact
    // first-order discretisation) gives v (1 - exp(-n dt / tau)) after n samples, tau =
    // 1 / (2 pi f_c): 63.2 % at t = tau, and v itself after many tau.
    let fc = 2.0;
    let tau = 1.0 / (TAU * fc);
    let v = [0.1, -0.05, 0.3];
    let cfg = MeasurementConfig {
        velocity: VelocitySource::Differentiated,
        velocity_cutoff_hz: Some(fc),
        ..Default::default()
    };
    let mut m = MotionCapture::new(&cfg, DT, 1).unwrap();
    assert!((m.filter_time_constant_s().unwrap() - tau).abs() < 1e-15);
    for k in 0..2000u64 {
        let t = k as f64 * DT;
        let vel = if k == 0 { [0.0; 3] } else { v };
        let got = m.update(&state(k, [v[0] * t, v[1] * t, v[2] * t], vel));
        let want = 1.0 - (-(k as f64) * DT / tau).exp();
        for i in 0..3 {
            assert!(
                (got.vel_in_world[i] - v[i] * want).abs() <= 1e-9 * v[i].abs().max(1e-3),
                "step {k} axis {i}: {} vs {}",
                got.vel_in_world[i],
                v[i] * want
            );
        }
        if k == 1999 {
            // 10 s = 125 tau: converged.
            assert!((got.vel_in_world - Vec3::from(v)).norm() < 1e-12);
        }
    }
}

#[test]
fn differentiated_velocity_at_a_lower_rate_and_with_latency() {
    // 50 Hz (every 4th step, h = 20 ms), 30 ms latency: the velocity seen at step k is the
    // filter after the samples captured up to k - 6, i.e. m = floor((k - 6) / 4) + 1
    // samples, m - 1 difference quotients of v: v (1 - exp(-(m - 1) h / tau)).
    let fc = 1.0;
    let tau = 1.0 / (TAU * fc);
    let h = 0.02;
    let cfg = MeasurementConfig {
        rate_hz: Some(50.0),
        latency_s: 0.03,
        velocity: VelocitySource::Differentiated,
        velocity_cutoff_hz: Some(fc),
        ..Default::default()
    };
    let mut m = MotionCapture::new(&cfg, DT, 1).unwrap();
    for k in 0..1000u64 {
        let t = k as f64 * DT;
        let got = m.update(&state(k, [0.2 * t, 0.0, 0.0], [0.0; 3]));
        let want = if k < 6 {
            0.0
        } else {
            let samples = (k - 6) / 4 + 1;
            0.2 * (1.0 - (-((samples - 1) as f64) * h / tau).exp())
        };
        assert!(
            (got.vel_in_world.x - want).abs() < 1e-9,
            "step {k}: {} vs {want}",
            got.vel_in_world.x
        );
    }
}

#[test]
fn heading_is_differentiated_on_the_unwrapped_angle() {
    // A heading given wrapped to (-pi, pi] (as a tracker would report it), turning at
    // 2 rad/s through many wraps: the rate estimate converges to 2, not to jumps of
    // 2 pi / h at each wrap.
    let cfg = MeasurementConfig {
        velocity: VelocitySource::Differentiated,
        velocity_cutoff_hz: Some(5.0),
        ..Default::default()
    };
    let mut m = MotionCapture::new(&cfg, DT, 1).unwrap();
    let mut last = Vec3::zeros();
    for k in 0..4000u64 {
        let t = k as f64 * DT;
        let wrapped = (2.0 * t + PI).rem_euclid(TAU) - PI;
        last = m
            .update(&state(k, [0.0, 0.0, wrapped], [0.0, 0.0, 2.0]))
            .vel_in_world;
        if k > 400 {
            assert!((last.z - 2.0).abs() < 1e-9, "step {k}: {}", last.z);
        }
    }
    assert!((last.z - 2.0).abs() < 1e-9);
}

// ---------------------------------------------------------------------------------------
// Through the whole loop
// ---------------------------------------------------------------------------------------

const HOLD: &str = "tests/fixtures/base/hold_noload.toml";
const HOLD_BOX: &str = "tests/fixtures/base/hold_box.toml";

fn scenario(path: &str, extra: &str, duration: f64) -> Scenario {
    let text = common::without_measurement(&std::fs::read_to_string(path).unwrap())
        .replace("duration_s = 60.0", &format!("duration_s = {duration:?}"))
        .replace("peak_after_s = 15.0", "peak_after_s = 0.0");
    Scenario::from_str_at(&format!("{text}\n{extra}"), Some(Path::new(path)))
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn in_the_loop_a_push_reaches_the_controller_exactly_the_latency_later() {
    // 0.2 s latency = two control ticks: row k's measurement is the true state of row
    // k - 2, bit for bit (pose, velocity, capture time); before that the initial state.
    let push = "[[disturbances.pushes]]\nat_s = 1.0\nduration_s = 0.05\nforce_n = [3.0, 0.0]\n";
    let with = scenario(
        HOLD,
        &format!("[measurement]\nlatency_s = 0.2\n\n[disturbances]\n{push}"),
        5.0,
    );
    let without = scenario(HOLD, "[measurement]\nlatency_s = 0.2\n", 5.0);
    let rows = slider_twin::run::run(&with, |_, _| {}).unwrap().rows;
    let base = slider_twin::run::run(&without, |_, _| {}).unwrap().rows;
    assert_eq!(rows.len(), 50);
    for k in 0..rows.len() {
        let m = &rows[k].measurement;
        let src = &rows[k.saturating_sub(2)].state;
        assert_eq!(m.pose_in_world, src.pose_in_world, "row {k}");
        assert_eq!(m.vel_in_world, src.vel_in_world, "row {k}");
        assert_eq!(m.t_s, if k < 2 { 0.0 } else { src.t_s }, "row {k}");
        // The errors the controller used are the measured ones.
        assert_eq!(
            rows[k].error.e.x,
            m.pose_in_world.x - rows[k].reference.pose_in_world.x
        );
    }
    // The push (3 N for 50 ms at the centre of mass, from 1.0 s) changes the true
    // velocity by F t / m = 0.15 / 4.528 m/s by the row at 1.1 s; the controller still
    // sees the same measurements as without it until the row at 1.3 s (1.1 s + latency),
    // so up to there the runs differ by exactly that impulse.
    let dv = 3.0 * 0.05 / 4.528;
    for k in 0..=12 {
        let diff = rows[k].state.vel_in_world.x - base[k].state.vel_in_world.x;
        let want = if k >= 11 { dv } else { 0.0 };
        assert!((diff - want).abs() < 1e-12, "row {k}: {diff} vs {want}");
        let seen = rows[k].measurement.vel_in_world.x - base[k].measurement.vel_in_world.x;
        assert_eq!(seen, 0.0, "row {k}: seen before the latency");
        assert_eq!(rows[k].control.tau_in_world, base[k].control.tau_in_world);
    }
    let seen = rows[13].measurement.vel_in_world.x - base[13].measurement.vel_in_world.x;
    assert!((seen - dv).abs() < 1e-12, "row 13 sees {seen}");
}

#[test]
fn in_the_loop_latency_not_a_multiple_of_the_step_is_rounded_up() {
    // 12.3 ms at dt = 5 ms: delivered 3 steps (15 ms) after capture, so at each tick the
    // newest sample is the one captured 15 ms before it.
    let s = scenario(HOLD, "[measurement]\nlatency_s = 0.0123\n", 3.0);
    let rows = slider_twin::run::run(&s, |_, _| {}).unwrap().rows;
    for r in &rows[1..] {
        assert!(
            (r.measurement.t_s - (r.t_s - 0.015)).abs() < 1e-12,
            "{}",
            r.t_s
        );
    }
}

#[test]
fn in_the_loop_noise_is_centred_on_the_body_origin_with_a_payload_on() {
    // hold_box: the 0.7 kg box is on from 0 s, moving the centre of mass 13 mm and 11 mm
    // off the origin (6.7 and 3.6 sigma per sample). The measured pose stays centred on
    // the origin (x_m, y_m): n = 1200 rows, mean within 4 s / sqrt(n) = 0.115 s, std within
    // 4 s / sqrt(2 n) = 0.082 s.
    let std = [0.002, 0.003, 0.004];
    let s = scenario(
        HOLD_BOX,
        "[measurement]\nnoise_std = [0.002, 0.003, 0.004]\n",
        120.0,
    );
    let rows = slider_twin::run::run(&s, |_, _| {}).unwrap().rows;
    assert_eq!(rows.len(), 1200);
    for i in 0..3 {
        let err: Vec<f64> = rows
            .iter()
            .map(|r| r.measurement.pose_in_world[i] - r.state.pose_in_world[i])
            .collect();
        assert_gaussian_stats(&err, std[i], &format!("axis {i}"));
    }
}
