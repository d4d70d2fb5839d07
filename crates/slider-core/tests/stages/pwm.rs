//! PWM modulation with minimum on-time (section 3.2): on-times for hand cases, each
//! minimum on-time policy, sampling at the physics step, the period latch, delivered
//! impulse, configuration errors.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use slider_core::actuation::pwm::{MinOnPolicy, Pwm, PwmConfig};
use slider_core::config::ConfigError;
use slider_core::msg::{AllocPath, N_THRUSTERS, ThrustCmd, ValveState, Vec3};

const TMAX: f64 = 0.7;
const DT: f64 = 0.002;

fn cfg(period_s: f64, min_on_time_s: f64, min_on_policy: MinOnPolicy) -> PwmConfig {
    PwmConfig {
        period_s,
        min_on_time_s,
        min_on_policy,
    }
}

fn pwm(period_s: f64, min_on_time_s: f64, policy: MinOnPolicy) -> Pwm {
    Pwm::new(&cfg(period_s, min_on_time_s, policy), DT, TMAX).unwrap()
}

/// The modulator counts in the physics step it was given and keeps its configuration.
#[test]
fn the_modulator_keeps_its_step_and_configuration() {
    let p = Pwm::new(&cfg(0.1, 0.01, MinOnPolicy::Drop), 0.0025, TMAX).unwrap();
    assert_eq!(p.physics_dt_s(), 0.0025);
    assert_eq!(p.config(), &cfg(0.1, 0.01, MinOnPolicy::Drop));
}

fn cmd(thrust_n: [f64; N_THRUSTERS]) -> ThrustCmd {
    ThrustCmd {
        thrust_n,
        wrench_achieved_in_body: Vec3::zeros(),
        saturated: false,
        path: AllocPath::ActiveSet,
        solver_failures: 0,
    }
}

fn one(t: f64) -> ThrustCmd {
    let mut a = [0.0; N_THRUSTERS];
    a[0] = t;
    cmd(a)
}

/// Steps `n` times with the same command and returns the valve states.
fn run(p: &mut Pwm, c: &ThrustCmd, n: usize) -> Vec<ValveState> {
    (0..n).map(|_| p.step(c)).collect()
}

fn open_steps(states: &[ValveState], l: usize) -> usize {
    states.iter().filter(|v| v[l]).count()
}

#[test]
fn half_thrust_opens_half_the_period_from_its_start() {
    // period 0.1 s = 50 steps of 2 ms; 0.35 N of 0.7 N is a duty of 1/2: 25 steps.
    let mut p = pwm(0.1, 0.0, MinOnPolicy::Drop);
    assert_eq!(p.period_steps(), 50);
    assert_eq!(p.on_steps_for(0.35), 25);
    let s = run(&mut p, &one(0.35), 50);
    for (k, v) in s.iter().enumerate() {
        assert_eq!(v[0], k < 25, "step {k}");
        assert!(!v[1..].iter().any(|&o| o));
    }
}

#[test]
fn duty_is_clamped_and_garbage_is_off() {
    let p = pwm(0.1, 0.0, MinOnPolicy::Drop);
    assert_eq!(p.on_steps_for(0.7), 50);
    assert_eq!(p.on_steps_for(1.5), 50);
    assert_eq!(p.on_steps_for(0.0), 0);
    assert_eq!(p.on_steps_for(-0.2), 0);
    assert_eq!(p.on_steps_for(f64::NAN), 0);
    assert_eq!(p.on_steps_for(f64::INFINITY), 0);
    // 0.07 N: duty 0.1, 0.01 s, 5 steps; 0.0714 N: 5.1 steps -> 5; 0.0735 N: 5.25 -> 5;
    // 0.0749 N: 5.35 -> 5; 0.0756 N: 5.4 -> 5; 0.077 N: 5.5 -> 6 (half away from zero).
    assert_eq!(p.on_steps_for(0.07), 5);
    assert_eq!(p.on_steps_for(0.0756), 5);
    assert_eq!(p.on_steps_for(0.0777), 6);
    // All eight thrusters at once.
    let mut p = pwm(0.1, 0.0, MinOnPolicy::Drop);
    let c = cmd([0.7, 0.35, 0.07, 0.0, 0.14, 0.56, 0.014, 0.28]);
    let s = run(&mut p, &c, 50);
    let want = [50, 25, 5, 0, 10, 40, 1, 20];
    for (l, &n) in want.iter().enumerate() {
        assert_eq!(open_steps(&s, l), n, "T{}", l + 1);
    }
    assert_eq!(p.latched_on_steps(), want.map(|n| n as u32));
}

#[test]
fn drop_policy_removes_short_pulses() {
    // min on 0.02 s (10 steps), period 0.1 s. t_on = (T / 0.7) 0.1.
    let p = pwm(0.1, 0.02, MinOnPolicy::Drop);
    assert_eq!(p.min_on_steps(), 10);
    assert_eq!(p.on_time_s(0.042), 0.0); // 0.006 s < 0.02 s
    assert_eq!(p.on_steps_for(0.042), 0);
    assert_eq!(p.on_steps_for(0.084), 0); // 0.012 s
    assert_eq!(p.on_steps_for(0.14), 10); // exactly 0.02 s: kept
    assert_eq!(p.on_steps_for(0.21), 15); // 0.03 s
}

/// The comparisons with the minimum on-time allow `1e-12` of the period (1e-13 s here) for
/// the rounding of `duty * period`, and no more: a pulse 1e-14 s short of 0.02 s is kept
/// as it is, one 1e-12 s short is dropped, and the same at half the minimum for `Nearest`.
#[test]
fn the_rounding_slack_is_1e_12_of_the_period() {
    // T = t_on / period * T_max
    let thrust = |t_on: f64| t_on / 0.1 * TMAX;
    let drop = pwm(0.1, 0.02, MinOnPolicy::Drop);
    let kept = drop.on_time_s(thrust(0.02 - 1e-14));
    assert!((kept - (0.02 - 1e-14)).abs() < 1e-16, "kept {kept:e}");
    assert_eq!(drop.on_time_s(thrust(0.02 - 1e-12)), 0.0);
    let nearest = pwm(0.1, 0.02, MinOnPolicy::Nearest);
    assert_eq!(nearest.on_time_s(thrust(0.01 - 1e-14)), 0.02);
    assert_eq!(nearest.on_time_s(thrust(0.01 - 1e-12)), 0.0);
}

#[test]
fn stretch_policy_lengthens_short_pulses() {
    let p = pwm(0.1, 0.02, MinOnPolicy::Stretch);
    assert_eq!(p.on_time_s(0.042), 0.02);
    assert_eq!(p.on_steps_for(0.042), 10);
    assert_eq!(p.on_steps_for(0.084), 10);
    assert_eq!(p.on_steps_for(1e-9), 10);
    assert_eq!(p.on_steps_for(0.0), 0);
    assert_eq!(p.on_steps_for(0.14), 10);
    assert_eq!(p.on_steps_for(0.21), 15);
}

#[test]
fn nearest_policy_stretches_from_half_the_minimum() {
    let p = pwm(0.1, 0.02, MinOnPolicy::Nearest);
    assert_eq!(p.on_steps_for(0.042), 0); // 0.006 s < 0.01 s
    assert_eq!(p.on_steps_for(0.0693), 0); // 0.0099 s
    assert_eq!(p.on_steps_for(0.07), 10); // 0.01 s = half: stretched
    assert_eq!(p.on_steps_for(0.084), 10); // 0.012 s
    assert_eq!(p.on_steps_for(0.21), 15);
}

#[test]
fn sampling_never_shortens_a_pulse_below_the_minimum() {
    // min on 0.0042 s = 2.1 steps -> at least 3 steps. A 0.0044 s pulse (2.2 steps) would
    // round to 2: it keeps 3.
    let p = pwm(0.1, 0.0042, MinOnPolicy::Drop);
    assert_eq!(p.min_on_steps(), 3);
    let t = 0.044 * TMAX; // duty 0.044 -> 0.0044 s
    assert_eq!(p.on_steps_for(t), 3);
    // And a long pulse still rounds to nearest: 0.0146 s = 7.3 steps -> 7.
    assert_eq!(p.on_steps_for(0.146 * TMAX), 7);
    // A whole-step minimum is not rounded up by float noise: 0.01 / 0.002 = 5.000000000000001.
    assert_eq!(pwm(0.1, 0.01, MinOnPolicy::Drop).min_on_steps(), 5);
    // Minimum on-time equal to the period: any pulse is all or nothing.
    let p = pwm(0.1, 0.1, MinOnPolicy::Stretch);
    assert_eq!(p.on_steps_for(0.01), 50);
    let p = pwm(0.1, 0.1, MinOnPolicy::Drop);
    assert_eq!(p.on_steps_for(0.69), 0);
    assert_eq!(p.on_steps_for(0.7), 50);
}

#[test]
fn a_command_changed_mid_period_waits_for_the_next_period() {
    let mut p = pwm(0.1, 0.0, MinOnPolicy::Drop);
    let a = one(0.35); // 25 steps
    let b = one(0.7); // 50 steps
    let off = one(0.0);
    let mut s = run(&mut p, &a, 10); // steps 0..9 of period 1
    s.extend(run(&mut p, &off, 10)); // 10..19: still A (open)
    s.extend(run(&mut p, &b, 30)); // 20..49: still A (open to 24, then closed)
    assert_eq!(p.step_in_period(), 0);
    for (k, v) in s.iter().enumerate() {
        assert_eq!(v[0], k < 25, "period 1 step {k}");
    }
    // Period 2 latches B at its first step.
    let s = run(&mut p, &b, 1);
    assert!(s[0][0]);
    let s = run(&mut p, &off, 49);
    assert_eq!(open_steps(&s, 0), 49);
    // Period 3 latches "off".
    assert!(!p.step(&off)[0]);
}

#[test]
fn reset_goes_back_to_before_the_first_step() {
    let mut p = pwm(0.1, 0.0, MinOnPolicy::Drop);
    run(&mut p, &one(0.7), 7);
    assert_eq!(p.step_in_period(), 7);
    p.reset();
    assert_eq!(p.step_in_period(), 0);
    assert_eq!(p.latched_on_steps(), [0; N_THRUSTERS]);
    // The next step latches the new command.
    let s = run(&mut p, &one(0.14), 50); // 0.02 s = 10 steps
    assert_eq!(open_steps(&s, 0), 10);
    assert!(s[9][0] && !s[10][0]);
}

#[test]
fn long_runs_stay_aligned_to_the_period() {
    // Integer counting: after 20 000 periods (2000 s) the latch is still on step 0.
    let mut p = pwm(0.1, 0.01, MinOnPolicy::Stretch);
    let c = one(0.35);
    let mut open = 0_usize;
    for _ in 0..20_000 * 50 {
        open += usize::from(p.step(&c)[0]);
    }
    assert_eq!(p.step_in_period(), 0);
    assert_eq!(open, 20_000 * 25);
}

#[test]
fn delivered_impulse_matches_the_command_within_one_step() {
    // Over one period the valve delivers n_on dt T_max; the command asked T period. For
    // pulses of at least the minimum on-time the two agree within dt T_max.
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..200 {
        let period_steps = rng.random_range(5..200_u32);
        let period = f64::from(period_steps) * DT;
        let min_on = rng.random_range(0.0..0.5) * period;
        let policy = [
            MinOnPolicy::Drop,
            MinOnPolicy::Stretch,
            MinOnPolicy::Nearest,
        ][rng.random_range(0..3)];
        let mut p = Pwm::new(&cfg(period, min_on, policy), DT, TMAX).unwrap();
        assert_eq!(p.period_steps(), period_steps);
        for _ in 0..20 {
            let t = rng.random_range(0.0..TMAX);
            let s = run(&mut p, &one(t), period_steps as usize);
            let n_on = open_steps(&s, 0);
            // Pulses are left-aligned and contiguous.
            assert!(s.iter().take(n_on).all(|v| v[0]) && s.iter().skip(n_on).all(|v| !v[0]));
            let t_on = t / TMAX * period;
            let delivered = n_on as f64 * DT * TMAX;
            if t_on >= min_on {
                assert!(
                    (delivered - t * period).abs() <= DT * TMAX * (1.0 + 1e-9),
                    "T {t}, period {period}, min on {min_on}: {n_on} steps"
                );
            }
            // Whatever the policy, a nonzero pulse lasts at least the minimum on-time.
            if n_on > 0 {
                assert!(n_on as f64 * DT >= min_on - 1e-11);
            }
            match policy {
                MinOnPolicy::Drop if t_on < min_on - 1e-9 => assert_eq!(n_on, 0),
                MinOnPolicy::Stretch if t_on < min_on => {
                    assert_eq!(n_on, (min_on / DT - 1e-9).ceil() as usize)
                }
                _ => {}
            }
        }
    }
}

#[test]
fn bad_configuration_is_refused_naming_key_and_value() {
    let check = |r: Result<Pwm, ConfigError>, key: &str, value: &str| {
        let e = r
            .err()
            .unwrap_or_else(|| panic!("expected an error for {key}"));
        let ConfigError {
            key: k, value: v, ..
        } = &e;
        assert_eq!((k.as_str(), v.as_str()), (key, value));
        let msg = e.to_string();
        assert!(msg.contains(key) && msg.contains(value), "{msg}");
    };
    let d = MinOnPolicy::Drop;
    check(Pwm::new(&cfg(0.0, 0.0, d), DT, TMAX), "pwm.period_s", "0.0");
    check(
        Pwm::new(&cfg(-0.1, 0.0, d), DT, TMAX),
        "pwm.period_s",
        "-0.1",
    );
    check(
        Pwm::new(&cfg(f64::NAN, 0.0, d), DT, TMAX),
        "pwm.period_s",
        "NaN",
    );
    check(
        Pwm::new(&cfg(f64::INFINITY, 0.0, d), DT, TMAX),
        "pwm.period_s",
        "inf",
    );
    check(
        Pwm::new(&cfg(0.101, 0.0, d), DT, TMAX),
        "pwm.period_s",
        "0.101",
    );
    check(
        Pwm::new(&cfg(0.001, 0.0, d), DT, TMAX),
        "pwm.period_s",
        "0.001",
    );
    check(
        Pwm::new(&cfg(0.1, -0.01, d), DT, TMAX),
        "pwm.min_on_time_s",
        "-0.01",
    );
    check(
        Pwm::new(&cfg(0.1, 0.2, d), DT, TMAX),
        "pwm.min_on_time_s",
        "0.2",
    );
    check(
        Pwm::new(&cfg(0.1, f64::NAN, d), DT, TMAX),
        "pwm.min_on_time_s",
        "NaN",
    );
    check(
        Pwm::new(&cfg(0.1, 0.0, d), 0.0, TMAX),
        "timing.physics_dt_s",
        "0.0",
    );
    check(
        Pwm::new(&cfg(0.1, 0.0, d), f64::NAN, TMAX),
        "timing.physics_dt_s",
        "NaN",
    );
    check(
        Pwm::new(&cfg(0.1, 0.0, d), DT, 0.0),
        "platform.thrust_max_n",
        "0.0",
    );
    check(
        Pwm::new(&cfg(0.1, 0.0, d), DT, -1.0),
        "platform.thrust_max_n",
        "-1.0",
    );
    // Within 1e-9 relative of a multiple is accepted; the step count is exact.
    assert_eq!(
        Pwm::new(&cfg(0.1 * (1.0 + 1e-12), 0.0, d), DT, TMAX)
            .unwrap()
            .period_steps(),
        50
    );
    assert_eq!(
        Pwm::new(&cfg(0.3, 0.1, d), 0.1, TMAX)
            .unwrap()
            .period_steps(),
        3
    );
    assert_eq!(
        Pwm::new(&cfg(0.1, 0.1, d), DT, TMAX)
            .unwrap()
            .min_on_steps(),
        50
    );
}

#[test]
fn config_reads_from_toml() {
    let c: PwmConfig =
        toml::from_str("period_s = 0.1\nmin_on_time_s = 0.01\nmin_on_policy = \"nearest\"")
            .unwrap();
    assert_eq!(c, cfg(0.1, 0.01, MinOnPolicy::Nearest));
    assert!(
        toml::from_str::<PwmConfig>(
            "period_s = 0.1\nmin_on_time_s = 0.01\nmin_on_policy = \"round\""
        )
        .is_err()
    );
}
