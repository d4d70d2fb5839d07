//! The measurement model: a motion-capture system (Vicon in the paper) that samples the
//! true pose of the body origin, and the network (ROS over WiFi) that delivers the samples
//! late, sometimes out of order, sometimes not at all. Stage `measure` of the pipeline.
//!
//! # Inputs and outputs
//! [`MotionCapture::update`] is called once per physics step, at the start of the step
//! (after the payload events of that step, before its impulses), with the true
//! [`PlantState`]; it returns the [`Measurement`] the controller would use at that
//! instant: the newest-captured sample delivered so far. The simulation loop hands the
//! value of each control tick's first step to the controller. The stage never sees rapier.
//!
//! # The model, in order
//! 1. **Sampling.** Without `rate_hz` a sample is captured at every physics step. With
//!    `rate_hz = f`, sample `j` is due at `j / f` and is captured at the first physics step
//!    at or after that time (step `ceil(j / (f dt))`), so any rate up to `1 / dt` works and
//!    the capture instant is late by less than one step; the sample carries that step's
//!    true time as its capture time `t_s`.
//! 2. **Noise.** Each captured pose gets independent Gaussian noise of standard deviation
//!    `noise_std = [x m, y m, theta rad]` on the body origin's `x`, `y` and heading (the
//!    measured point stays the body origin whatever the payload). The heading stays
//!    continuous (not wrapped), like the true one.
//! 3. **Latency.** Each sample's delay is `latency_s` plus a jitter: `jitter = "uniform"`
//!    adds a uniform draw in `[0, jitter_s)`, `jitter = "gaussian"` adds `|z| jitter_s`
//!    with `z` standard normal (a zero-mean Gaussian truncated at zero, i.e. half-normal,
//!    mean `jitter_s sqrt(2 / pi)`). So every delay is at least `latency_s`. The sample is
//!    delivered at the first physics step at or after capture + delay.
//! 4. **Drops.** Each sample is lost with probability `drop_probability`, independently;
//!    a lost sample is never delivered and the controller keeps the previous one.
//! 5. **Order.** Of the samples delivered by a step, those captured after the one held
//!    are taken in capture order; an older one arriving late (jitter larger than the
//!    sample interval) is discarded, so the capture time the controller sees never goes
//!    back.
//! 6. **Velocity.** `velocity = "true"`: the true velocity of the body origin at the
//!    sample's capture instant (delayed with it, no noise). `velocity = "differentiated"`:
//!    the receiver differentiates consecutive accepted poses,
//!    `v_raw = (p_k - p_{k-1}) / (t_k - t_{k-1})` (capture times; the heading difference
//!    is wrapped to (-pi, pi], i.e. taken on the unwrapped angle), and low-pass filters it
//!    with a first-order filter of cut-off `velocity_cutoff_hz` (`tau = 1 / (2 pi f_c)`),
//!    discretised exactly for the actual interval `h`: `v += (1 - exp(-h / tau)) (v_raw - v)`.
//!    A constant velocity is then reproduced exactly (after the first sample), and a step
//!    in velocity is followed with time constant `tau` (plus half a sample interval from
//!    the difference quotient).
//!
//! Until the first sample is delivered, the controller sees the state of the first call
//! (the initial state, noise-free, `t_s = 0`); the differentiating filter starts at that
//! state's velocity (as if it had been running on a body at its initial velocity), and the
//! first accepted sample only starts the difference quotient.
//!
//! # Randomness
//! Three streams of the scenario seed ([`crate::random`]): pose noise (three
//! normals per sample), jitter (one number per sample) and drops (one uniform per sample),
//! each drawn for every sample whether or not it is dropped, so each imperfection's draws
//! are independent of the others being on.
//!
//! # Assumptions and limits
//! - Noise is white and Gaussian, independent per axis and per sample; no outliers, no
//!   bias, no noise on the "true" velocity.
//! - Delays are sampled at the physics step (delivery at the first step at or after it);
//!   the controller reads at its own ticks, so the age it sees is the delay plus up to one
//!   control period.
//! - Validation keeps every number finite: `noise_std <= 1` (m, rad), `latency_s` and
//!   `jitter_s <= 10 s` (and at most [`MAX_DELAY_STEPS`] physics steps each), `rate_hz` in
//!   [0.01, 1/dt], `velocity_cutoff_hz` in (0, 1e6].

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use crate::config::{ConfigError, check};
use crate::control::wrap_angle;
use crate::msg::{Measurement, PlantState, Vec3};
use crate::random::{StdNormal, Stream, stream_rng, uniform01};

/// Distribution of the latency jitter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum JitterKind {
    /// Uniform in `[0, jitter_s)`.
    #[default]
    Uniform,
    /// `|z| jitter_s`, `z` standard normal (half-normal).
    Gaussian,
}

/// Where the measured velocity comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum VelocitySource {
    /// The true velocity at the capture instant.
    #[default]
    True,
    /// Differentiated from the measured poses and low-pass filtered.
    Differentiated,
}

/// `[measurement]`: the motion capture. Every key is optional; the defaults are the ideal
/// sensor (no noise, no delay, no drops, a sample every physics step, true velocity).
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MeasurementConfig {
    /// Standard deviation of the pose noise `[x m, y m, theta rad]`, each in [0, 1].
    #[serde(default)]
    pub noise_std: [f64; 3],
    /// Motion-capture rate (Hz), in [0.01, 1 / physics_dt_s]; absent: every physics step.
    #[serde(default)]
    pub rate_hz: Option<f64>,
    /// Fixed part of the delay (s), in [0, 10].
    #[serde(default)]
    pub latency_s: f64,
    /// Scale of the random extra delay (s), in [0, 10]: the width of the uniform jitter or
    /// the standard deviation of the half-normal one.
    #[serde(default)]
    pub jitter_s: f64,
    /// `"uniform"` (default) or `"gaussian"`.
    #[serde(default)]
    pub jitter: JitterKind,
    /// Probability that a sample is lost, in [0, 1].
    #[serde(default)]
    pub drop_probability: f64,
    /// `"true"` (default) or `"differentiated"`.
    #[serde(default)]
    pub velocity: VelocitySource,
    /// Cut-off frequency (Hz) of the velocity filter, in (0, 1e6]; required with
    /// `velocity = "differentiated"`, refused otherwise.
    #[serde(default)]
    pub velocity_cutoff_hz: Option<f64>,
}

/// Largest noise standard deviation (m or rad).
pub const MAX_NOISE_STD: f64 = 1.0;
/// Largest fixed latency and jitter scale (s).
pub const MAX_DELAY_S: f64 = 10.0;
/// Largest latency or jitter scale in physics steps (bounds the samples in flight).
pub const MAX_DELAY_STEPS: usize = 100_000;
/// Smallest motion-capture rate (Hz).
pub const MIN_RATE_HZ: f64 = 0.01;
/// Largest velocity-filter cut-off (Hz).
pub const MAX_CUTOFF_HZ: f64 = 1e6;

impl MeasurementConfig {
    /// Checks every key (errors name `measurement.<key>` and the value).
    pub fn validate(&self, physics_dt_s: f64) -> Result<(), ConfigError> {
        let bad = |key: String, v: f64, what: String| Err(ConfigError::number(key, v, what));
        let within = |v: f64, lo: f64, hi: f64| v.is_finite() && v >= lo && v <= hi;
        for (i, &s) in self.noise_std.iter().enumerate() {
            if !within(s, 0.0, MAX_NOISE_STD) {
                return bad(
                    format!("measurement.noise_std[{i}]"),
                    s,
                    format!("in [0, {MAX_NOISE_STD}]"),
                );
            }
        }
        if let Some(f) = self.rate_hz {
            let max = 1.0 / physics_dt_s;
            if !(f.is_finite() && f >= MIN_RATE_HZ && f <= max * (1.0 + 1e-9)) {
                return bad(
                    "measurement.rate_hz".into(),
                    f,
                    format!(
                        "in [{MIN_RATE_HZ}, {max}] (at most one sample per physics step of {physics_dt_s} s)"
                    ),
                );
            }
        }
        for (key, v) in [("latency_s", self.latency_s), ("jitter_s", self.jitter_s)] {
            if !within(v, 0.0, MAX_DELAY_S) {
                return bad(
                    format!("measurement.{key}"),
                    v,
                    format!("in [0, {MAX_DELAY_S}] s"),
                );
            }
            if v / physics_dt_s > MAX_DELAY_STEPS as f64 {
                return bad(
                    format!("measurement.{key}"),
                    v,
                    format!(
                        "at most {MAX_DELAY_STEPS} physics steps of {physics_dt_s} s (samples in flight are kept per step)"
                    ),
                );
            }
        }
        if !within(self.drop_probability, 0.0, 1.0) {
            return bad(
                "measurement.drop_probability".into(),
                self.drop_probability,
                "a probability in [0, 1]".into(),
            );
        }
        match (self.velocity, self.velocity_cutoff_hz) {
            (VelocitySource::Differentiated, None) => {
                return Err(ConfigError::new(
                    "measurement.velocity_cutoff_hz",
                    "(missing)",
                    "given (in Hz) with velocity = \"differentiated\"",
                ));
            }
            (VelocitySource::Differentiated, Some(f)) => {
                if !(f.is_finite() && f > 0.0 && f <= MAX_CUTOFF_HZ) {
                    return bad(
                        "measurement.velocity_cutoff_hz".into(),
                        f,
                        format!("in (0, {MAX_CUTOFF_HZ}] Hz"),
                    );
                }
            }
            (VelocitySource::True, Some(f)) => {
                return bad(
                    "measurement.velocity_cutoff_hz".into(),
                    f,
                    "absent with velocity = \"true\" (it is the filter of the differentiated velocity)".into(),
                );
            }
            (VelocitySource::True, None) => {}
        }
        Ok(())
    }
}

/// One captured sample on its way.
#[derive(Debug, Clone, Copy)]
struct Sample {
    capture_step: u64,
    pose: Vec3,
    true_vel: Vec3,
}

/// A sample in flight, ordered by (delivery step, capture step).
#[derive(Debug, Clone, Copy)]
struct InFlight {
    deliver_step: u64,
    sample: Sample,
}

impl InFlight {
    fn key(&self) -> (u64, u64) {
        (self.deliver_step, self.sample.capture_step)
    }
}

impl PartialEq for InFlight {
    fn eq(&self, other: &Self) -> bool {
        self.key() == other.key()
    }
}
impl Eq for InFlight {}
impl PartialOrd for InFlight {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for InFlight {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.key().cmp(&other.key())
    }
}

/// What the receiver holds.
#[derive(Debug, Clone, Copy)]
struct Held {
    /// `None` for the initial state (replaced by any delivered sample).
    capture_step: Option<u64>,
    t_s: f64,
    pose: Vec3,
    true_vel: Vec3,
}

/// The motion capture and its link. Build with [`MotionCapture::new`].
#[derive(Debug, Clone)]
pub struct MotionCapture {
    cfg: MeasurementConfig,
    seed: u64,
    dt_s: f64,
    /// `1 - exp(...)` needs `tau`: `1 / (2 pi f_c)` (s), differentiated velocity only.
    filter_tau_s: Option<f64>,
    noise_rng: ChaCha8Rng,
    noise_normal: StdNormal,
    jitter_rng: ChaCha8Rng,
    jitter_normal: StdNormal,
    drop_rng: ChaCha8Rng,
    /// Index of the next physics step (calls so far).
    step: u64,
    /// Index of the next sample to capture.
    next_sample: u64,
    /// In flight, earliest delivery first.
    in_flight: BinaryHeap<Reverse<InFlight>>,
    held: Option<Held>,
    /// Last accepted sample for the difference quotient: (capture time s, pose).
    prev: Option<(f64, Vec3)>,
    /// Filtered velocity estimate `[m/s, m/s, rad/s]`.
    vel_filtered: Vec3,
    /// Counters: captured, dropped, delivered-and-accepted, delivered-but-stale.
    stats: MocapStats,
}

/// Counters since `new` or `reset`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MocapStats {
    /// Samples taken (one per capture period), dropped ones included.
    pub captured: u64,
    /// Samples lost (never delivered).
    pub dropped: u64,
    /// Samples delivered and used as the latest measurement.
    pub accepted: u64,
    /// Delivered after a newer sample had been accepted (discarded).
    pub stale: u64,
}

impl MotionCapture {
    /// Validates `cfg` for this physics step; `seed` is the scenario's.
    pub fn new(cfg: &MeasurementConfig, physics_dt_s: f64, seed: u64) -> Result<Self, ConfigError> {
        check::positive("timing.physics_dt_s", physics_dt_s)?;
        cfg.validate(physics_dt_s)?;
        let filter_tau_s = match cfg.velocity {
            VelocitySource::Differentiated => cfg
                .velocity_cutoff_hz
                .map(|f| 1.0 / (std::f64::consts::TAU * f)),
            VelocitySource::True => None,
        };
        Ok(Self {
            cfg: cfg.clone(),
            seed,
            dt_s: physics_dt_s,
            filter_tau_s,
            noise_rng: stream_rng(seed, Stream::MocapNoise),
            noise_normal: StdNormal::new(),
            jitter_rng: stream_rng(seed, Stream::MocapJitter),
            jitter_normal: StdNormal::new(),
            drop_rng: stream_rng(seed, Stream::MocapDrop),
            step: 0,
            next_sample: 0,
            in_flight: BinaryHeap::new(),
            held: None,
            prev: None,
            vel_filtered: Vec3::zeros(),
            stats: MocapStats::default(),
        })
    }

    /// Back to before the first step (same seed, so the same draws again).
    pub fn reset(&mut self) {
        *self = Self::new(&self.cfg, self.dt_s, self.seed).expect("validated at construction");
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &MeasurementConfig {
        &self.cfg
    }

    /// Counters since `new` or `reset`.
    pub fn stats(&self) -> MocapStats {
        self.stats
    }

    /// The time constant of the velocity filter (s), `1 / (2 pi velocity_cutoff_hz)`.
    pub fn filter_time_constant_s(&self) -> Option<f64> {
        self.filter_tau_s
    }

    /// Physics step at which sample `j` is captured.
    fn capture_step_of(&self, j: u64) -> u64 {
        match self.cfg.rate_hz {
            None => j,
            Some(f) => (j as f64 / (f * self.dt_s) - 1e-9).ceil().max(0.0) as u64,
        }
    }

    /// One physics step: `state` is the true state at its start. Returns what the
    /// controller sees now.
    pub fn update(&mut self, state: &PlantState) -> Measurement {
        let k = self.step;
        if self.held.is_none() {
            self.held = Some(Held {
                capture_step: None,
                t_s: 0.0,
                pose: state.pose_in_world,
                true_vel: state.vel_in_world,
            });
            self.vel_filtered = state.vel_in_world;
        }
        // Capture the samples due at this step.
        while self.capture_step_of(self.next_sample) <= k {
            self.next_sample += 1;
            self.capture(k, state);
        }
        // Deliver what has arrived, in capture order.
        let mut batch: Vec<Sample> = Vec::new();
        while let Some(Reverse(f)) = self.in_flight.peek() {
            if f.deliver_step > k {
                break;
            }
            batch.push(f.sample);
            self.in_flight.pop();
        }
        batch.sort_by_key(|s| s.capture_step);
        for s in batch {
            self.accept(s);
        }
        self.step += 1;
        self.measurement()
    }

    fn capture(&mut self, k: u64, state: &PlantState) {
        self.stats.captured += 1;
        // Draw every number of this sample, whatever the parameters (see the module doc).
        let mut pose = state.pose_in_world;
        for i in 0..3 {
            let z = self.noise_normal.sample(&mut self.noise_rng);
            if self.cfg.noise_std[i] > 0.0 {
                pose[i] += self.cfg.noise_std[i] * z;
            }
        }
        let jitter = match self.cfg.jitter {
            JitterKind::Uniform => uniform01(&mut self.jitter_rng) * self.cfg.jitter_s,
            JitterKind::Gaussian => {
                self.jitter_normal.sample(&mut self.jitter_rng).abs() * self.cfg.jitter_s
            }
        };
        let dropped = uniform01(&mut self.drop_rng) < self.cfg.drop_probability;
        if dropped {
            self.stats.dropped += 1;
            return;
        }
        let delay_s = self.cfg.latency_s + jitter;
        let delay_steps = (delay_s / self.dt_s - 1e-9).ceil().max(0.0) as u64;
        self.in_flight.push(Reverse(InFlight {
            deliver_step: k + delay_steps,
            sample: Sample {
                capture_step: k,
                pose,
                true_vel: state.vel_in_world,
            },
        }));
    }

    fn accept(&mut self, s: Sample) {
        let held = self.held.expect("set on the first update");
        if held.capture_step.is_some_and(|c| c >= s.capture_step) {
            self.stats.stale += 1;
            return;
        }
        self.stats.accepted += 1;
        let t_s = s.capture_step as f64 * self.dt_s;
        if let Some(tau) = self.filter_tau_s {
            if let Some((t_prev, p_prev)) = self.prev {
                let h = t_s - t_prev;
                if h > 0.0 {
                    let mut d = s.pose - p_prev;
                    d.z = wrap_angle(d.z);
                    let raw = d / h;
                    let gain = -(-h / tau).exp_m1();
                    self.vel_filtered += (raw - self.vel_filtered) * gain;
                }
            }
            self.prev = Some((t_s, s.pose));
        }
        self.held = Some(Held {
            capture_step: Some(s.capture_step),
            t_s,
            pose: s.pose,
            true_vel: s.true_vel,
        });
    }

    /// What the controller sees now (all zeros before the first `update`).
    pub fn measurement(&self) -> Measurement {
        match self.held {
            None => Measurement {
                t_s: 0.0,
                pose_in_world: Vec3::zeros(),
                vel_in_world: Vec3::zeros(),
            },
            Some(h) => Measurement {
                t_s: h.t_s,
                pose_in_world: h.pose,
                vel_in_world: if self.filter_tau_s.is_some() {
                    self.vel_filtered
                } else {
                    h.true_vel
                },
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn state(t: f64, x: f64) -> PlantState {
        PlantState {
            t_s: t,
            pose_in_world: Vec3::new(x, 0.0, 0.0),
            vel_in_world: Vec3::new(1.0, 0.0, 0.0),
            mass_kg: 1.0,
            izz_com_kgm2: 1.0,
            com_in_body_m: [0.0; 2],
        }
    }

    #[test]
    fn ideal_sensor_is_the_truth_now() {
        let mut m = MotionCapture::new(&MeasurementConfig::default(), 0.01, 3).unwrap();
        for k in 0..50 {
            let s = state(k as f64 * 0.01, 0.3 * k as f64);
            let got = m.update(&s);
            assert_eq!(got.pose_in_world, s.pose_in_world);
            assert_eq!(got.vel_in_world, s.vel_in_world);
            assert_eq!(got.t_s, k as f64 * 0.01);
        }
    }

    #[test]
    fn rate_samples_at_the_first_step_at_or_after_each_sample_time() {
        // 30 Hz at dt = 0.01: samples due at 0, 0.0333, 0.0667, 0.1 -> steps 0, 4, 7, 10.
        let cfg = MeasurementConfig {
            rate_hz: Some(30.0),
            ..Default::default()
        };
        let mut m = MotionCapture::new(&cfg, 0.01, 3).unwrap();
        let mut steps = Vec::new();
        for k in 0..11u64 {
            let got = m.update(&state(k as f64 * 0.01, k as f64));
            if got.pose_in_world.x == k as f64 {
                steps.push(k);
            }
        }
        assert_eq!(steps, vec![0, 4, 7, 10]);
    }

    #[test]
    fn out_of_order_samples_keep_the_newest_capture() {
        let cfg = MeasurementConfig {
            latency_s: 0.0,
            jitter_s: 0.2,
            ..Default::default()
        };
        let mut m = MotionCapture::new(&cfg, 0.01, 9).unwrap();
        let mut last = -1.0;
        for k in 0..2000u64 {
            let got = m.update(&state(k as f64 * 0.01, k as f64));
            assert!(got.t_s >= last, "capture time went back at step {k}");
            last = got.t_s;
        }
        assert!(
            m.stats().stale > 0,
            "jitter 20x the interval must reorder some"
        );
    }
}
