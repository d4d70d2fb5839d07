//! The actuation model: what eight real cold-gas valves make of the PWM's on/off commands.
//! Stage `actuate` of the pipeline, between the modulator and the plant.
//!
//! # Inputs and outputs
//! [`Actuators::update`] is called once per physics step with that step's commanded
//! [`ValveState`] (from [`crate::actuation::pwm`]) and returns each thruster's delivered
//! thrust (N) averaged over the step, which the plant applies as the impulse
//! `thrust * dt` (`slider_plant::Plant::step_thrust`) and the log reports (`thr*`,
//! `fx_body_n` ...). [`Actuators::allocation_limits`] gives, for a physics step, the
//! per-thruster bounds allocation should plan with, from the faults it is told of.
//!
//! # The model, per thruster `l` and physics step `k`, in order
//! 1. **Valve delays.** The commanded signal `c(k)` reaches the valve with its rising
//!    edges delayed by `n_o = round(open_delay_s / dt)` steps and its falling edges by
//!    `n_c = round(close_delay_s / dt)` steps (rounded to the nearest step): the valve is
//!    open at `k` if `c(k - n_o) && c(k - n_c)` when `n_o >= n_c`, `c(k - n_o) || c(k - n_c)`
//!    otherwise (`c` is closed before the run). So a pulse `[k_r, k_f)` opens the valve over
//!    `[k_r + n_o, k_f + n_c)`; a pulse shorter than `n_o - n_c` steps never opens it, and
//!    a gap shorter than `n_c - n_o` steps never closes it.
//! 2. **Faults** (`[[actuators.faults]]`, active over the steps from the first at or
//!    after `at_s` to the first at or after `until_s`, or to the end): `stuck-closed`
//!    closes the valve whatever the command, `stuck-open` opens it whatever the command
//!    (both after the delays: a stuck valve does not follow commands), `degraded` scales
//!    its thrust by `fraction`.
//! 3. **Thrust level.** An open valve drives its thrust towards
//!    `u = factor_l * fraction * T_max`, a closed one towards its leakage `leakage_n[l]`
//!    (0 by default). `factor_l` is the valve's force scatter, drawn once per run:
//!    `1 + thrust_scatter_rel_std * z_l` (`z_l` standard normal, T1 to T8 in order from
//!    the scatter stream of the seed, clamped to [0, 2]), or given as `thrust_factors`.
//!    A stuck-closed valve is a closed one, so it still leaks; an open one (also stuck
//!    open or degraded) gives its `factor * fraction * T_max`, the leak is not added on
//!    top. The thrust state starts at the leakage (the valves leaked before the run), so
//!    all valves closed for `t` deliver exactly `leakage_n[l] * t` whatever the lag.
//! 4. **Rise and fall.** The thrust `F` follows `u` as a first-order lag,
//!    `dF/dt = (u - F) / tau`, with `tau = rise_time_constant_s` while `u > F` and
//!    `fall_time_constant_s` while `u < F` (`u` is constant over a step, so `F` moves
//!    monotonically towards it and the choice of `tau` holds for the whole step). It is
//!    solved exactly over each step, `F_{k+1} = u + (F_k - u) e^{-dt/tau}`, and the thrust
//!    delivered in step `k` is the exact average of the continuous response over it,
//!    `u + (F_k - u) (tau/dt) (1 - e^{-dt/tau})`, so the impulse is exact: a valve opened
//!    at step 0 from rest has `F_n = u (1 - e^{-n dt/tau})` after `n` steps and has
//!    delivered `u (t - tau (1 - e^{-t/tau}))` by `t = n dt`. A zero time constant is an
//!    instant change (`F = u` within the step).
//!
//! With every parameter at its default (factors 1, no delays, zero time constants, no
//! faults, no leakage) the delivered thrust is exactly `T_max` for an open valve and 0
//! otherwise, what the ideal plant does.
//!
//! # As-built geometry
//! `misalignment_rad` (or `misalignment_std_rad`: `s z_l`, T1 to T8, drawn once per run
//! from the misalignment stream, clamped to +-0.5 rad) rotates each nozzle's force
//! direction counter-clockwise about Z_B; `point_offset_in_body_m` moves its point of
//! application. [`Actuators::as_built`] is the platform with those changes; the plant
//! applies each thrust along the as-built direction at the as-built point, and the log's
//! delivered wrench (`fx_body_n` ...) is the as-built wrench about the body origin.
//!
//! # What allocation is told
//! A fault with `allocation_knows = true` changes the bounds allocation plans with, from
//! the control tick at or after `at_s` to the one at or after `until_s`:
//! `stuck-closed` -> `(0, 0)` (never commanded), `degraded` -> `(0, fraction T_max)`,
//! `stuck-open` -> `(T_max, T_max)`: the thruster is a known constant at full thrust and
//! the others compensate its wrench (the faithful form: allocation plans the wrench the
//! eight valves really give, at the least effort of the seven it can command). Allocation
//! never knows the scatter factors (it plans with the nominal `T_max`), the leakage or the
//! as-built geometry (it plans with the nominal platform). With
//! `allocation_knows = false` the allocator plans as if nothing were wrong and the
//! controller must cope.
//!
//! # Assumptions and limits
//! - The valves are independent; no supply-pressure drop when several fire, no plume
//!   interaction; the thrust direction and point do not change with a fault.
//! - Validation: scatter std in [0, 0.5], factors in [0, 2], delays and time constants in
//!   [0, 10] s (delays also at most [`MAX_DELAY_STEPS`] physics steps), `thruster` in 1..=8, `fraction` in [0, 1] and only for `degraded`,
//!   `until_s > at_s`, faults of one thruster may not overlap (the scenario also checks
//!   that a fault starts inside the run). Leakage in [0, 0.5 T_max] N, misalignment
//!   angles and their std in [-0.5, 0.5] and [0, 0.5] rad (`misalignment_rad` and
//!   `misalignment_std_rad` refused together), point offsets at most 0.05 m per axis.

use serde::Deserialize;

use crate::config::{ConfigError, check};
use crate::msg::{N_THRUSTERS, ThrustLimits, ValveState};
use crate::platform::Platform;
use crate::random::{StdNormal, Stream, stream_rng};

/// Largest scatter standard deviation (relative).
pub const MAX_SCATTER_REL_STD: f64 = 0.5;
/// Largest thrust factor.
pub const MAX_THRUST_FACTOR: f64 = 2.0;
/// Largest valve delay and lag time constant (s).
pub const MAX_ACTUATOR_TIME_S: f64 = 10.0;
/// Largest valve delay in physics steps (bounds the per-step command history).
pub const MAX_DELAY_STEPS: usize = 100_000;
/// Largest leakage, as a fraction of `T_max`.
pub const MAX_LEAKAGE_REL: f64 = 0.5;
/// Largest nozzle misalignment (rad), also the clamp of drawn angles.
pub const MAX_MISALIGNMENT_RAD: f64 = 0.5;
/// Largest move of a nozzle's point of application per axis (m).
pub const MAX_POINT_OFFSET_M: f64 = 0.05;

/// What a faulty valve does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// Never opens.
    StuckClosed,
    /// Always open.
    StuckOpen,
    /// Gives `fraction` of its thrust when open.
    Degraded,
}

/// One scheduled fault.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaultSpec {
    /// Thruster number, 1 to 8 (Table 1).
    pub thruster: i64,
    /// Start (s).
    pub at_s: f64,
    /// What the valve does from `at_s` (`stuck-closed`, `stuck-open`, `degraded`).
    pub kind: FaultKind,
    /// Remaining thrust fraction, in [0, 1]; `degraded` only (required there).
    #[serde(default)]
    pub fraction: Option<f64>,
    /// End (s), later than `at_s`; absent: to the end of the run.
    #[serde(default)]
    pub until_s: Option<f64>,
    /// Whether allocation is told (and plans around it) from the fault's start.
    pub allocation_knows: bool,
}

/// `[actuators]`. Every key is optional; the defaults are the ideal valves.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct ActuatorConfig {
    /// Relative standard deviation of the per-valve thrust factor, drawn once per run
    /// (in [0, 0.5]); refused together with `thrust_factors`.
    #[serde(default)]
    pub thrust_scatter_rel_std: f64,
    /// The eight thrust factors (T1 to T8) given explicitly, each in [0, 2].
    #[serde(default)]
    pub thrust_factors: Option<[f64; N_THRUSTERS]>,
    /// Delay from a commanded opening to the valve opening (s), rounded to physics steps.
    #[serde(default)]
    pub open_delay_s: f64,
    /// Delay from a commanded closing to the valve closing (s), rounded to physics steps.
    #[serde(default)]
    pub close_delay_s: f64,
    /// Time constant of the thrust build-up (s); 0: instant.
    #[serde(default)]
    pub rise_time_constant_s: f64,
    /// Time constant of the thrust decay (s); 0: instant.
    #[serde(default)]
    pub fall_time_constant_s: f64,
    /// Scheduled faults.
    #[serde(default)]
    pub faults: Vec<FaultSpec>,
    /// Thrust each valve gives while closed (N), T1 to T8, each in [0, 0.5 T_max].
    #[serde(default)]
    pub leakage_n: Option<[f64; N_THRUSTERS]>,
    /// Each nozzle's force direction rotated counter-clockwise by this (rad), T1 to T8.
    #[serde(default)]
    pub misalignment_rad: Option<[f64; N_THRUSTERS]>,
    /// Std (rad) of misalignment angles drawn once per run; refused together with
    /// `misalignment_rad`.
    #[serde(default)]
    pub misalignment_std_rad: Option<f64>,
    /// Each nozzle's point of application moved by `[dx m, dy m]`, body frame, T1 to T8.
    #[serde(default)]
    pub point_offset_in_body_m: Option<[[f64; 2]; N_THRUSTERS]>,
}

impl ActuatorConfig {
    /// Checks every key (errors name `actuators.<key>` and the value). The run-relative
    /// check (a fault starts inside the run) is the scenario's.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |key: String, v: String, what: String| Err(ConfigError::new(key, v, what));
        let s = self.thrust_scatter_rel_std;
        if !(s.is_finite() && (0.0..=MAX_SCATTER_REL_STD).contains(&s)) {
            return bad(
                "actuators.thrust_scatter_rel_std".into(),
                check::num(s),
                format!("in [0, {MAX_SCATTER_REL_STD}]"),
            );
        }
        if let Some(factors) = &self.thrust_factors {
            if s > 0.0 {
                return bad(
                    "actuators.thrust_scatter_rel_std".into(),
                    check::num(s),
                    "0 when actuators.thrust_factors are given (one or the other)".into(),
                );
            }
            for (l, &f) in factors.iter().enumerate() {
                if !(f.is_finite() && (0.0..=MAX_THRUST_FACTOR).contains(&f)) {
                    return bad(
                        format!("actuators.thrust_factors[{l}]"),
                        check::num(f),
                        format!("in [0, {MAX_THRUST_FACTOR}]"),
                    );
                }
            }
        }
        for (key, v) in [
            ("open_delay_s", self.open_delay_s),
            ("close_delay_s", self.close_delay_s),
            ("rise_time_constant_s", self.rise_time_constant_s),
            ("fall_time_constant_s", self.fall_time_constant_s),
        ] {
            if !(v.is_finite() && (0.0..=MAX_ACTUATOR_TIME_S).contains(&v)) {
                return bad(
                    format!("actuators.{key}"),
                    check::num(v),
                    format!("in [0, {MAX_ACTUATOR_TIME_S}] s"),
                );
            }
        }
        if let Some(angles) = &self.misalignment_rad {
            if let Some(sd) = self.misalignment_std_rad {
                return bad(
                    "actuators.misalignment_std_rad".into(),
                    check::num(sd),
                    "absent when actuators.misalignment_rad is given (one or the other)".into(),
                );
            }
            for (l, &a) in angles.iter().enumerate() {
                if !(a.is_finite() && a.abs() <= MAX_MISALIGNMENT_RAD) {
                    return bad(
                        format!("actuators.misalignment_rad[{l}]"),
                        check::num(a),
                        format!("an angle with |angle| <= {MAX_MISALIGNMENT_RAD} rad"),
                    );
                }
            }
        }
        if let Some(sd) = self.misalignment_std_rad
            && !(sd.is_finite() && (0.0..=MAX_MISALIGNMENT_RAD).contains(&sd))
        {
            return bad(
                "actuators.misalignment_std_rad".into(),
                check::num(sd),
                format!("in [0, {MAX_MISALIGNMENT_RAD}] rad"),
            );
        }
        if let Some(offsets) = &self.point_offset_in_body_m {
            for (l, o) in offsets.iter().enumerate() {
                for (i, &d) in o.iter().enumerate() {
                    if !(d.is_finite() && d.abs() <= MAX_POINT_OFFSET_M) {
                        return bad(
                            format!("actuators.point_offset_in_body_m[{l}][{i}]"),
                            check::num(d),
                            format!("at most {MAX_POINT_OFFSET_M} m in magnitude"),
                        );
                    }
                }
            }
        }
        if let Some(leak) = &self.leakage_n {
            for (l, &x) in leak.iter().enumerate() {
                if !(x.is_finite() && x >= 0.0) {
                    return bad(
                        format!("actuators.leakage_n[{l}]"),
                        check::num(x),
                        format!("in [0, {MAX_LEAKAGE_REL} T_max] N"),
                    );
                }
            }
        }
        for (k, f) in self.faults.iter().enumerate() {
            let key = |n: &str| format!("actuators.faults[{k}].{n}");
            if !(1..=N_THRUSTERS as i64).contains(&f.thruster) {
                return bad(
                    key("thruster"),
                    f.thruster.to_string(),
                    format!("a thruster number 1 to {N_THRUSTERS}"),
                );
            }
            if !(f.at_s.is_finite() && f.at_s >= 0.0) {
                return bad(key("at_s"), check::num(f.at_s), "zero or more".into());
            }
            if let Some(u) = f.until_s
                && !(u.is_finite() && u > f.at_s)
            {
                return bad(
                    key("until_s"),
                    check::num(u),
                    format!("later than actuators.faults[{k}].at_s = {}", f.at_s),
                );
            }
            match (f.kind, f.fraction) {
                (FaultKind::Degraded, None) => {
                    return bad(
                        key("fraction"),
                        "(missing)".into(),
                        "given (in [0, 1]) for kind = \"degraded\"".into(),
                    );
                }
                (FaultKind::Degraded, Some(x)) => {
                    if !(x.is_finite() && (0.0..=1.0).contains(&x)) {
                        return bad(key("fraction"), check::num(x), "in [0, 1]".into());
                    }
                }
                (_, Some(x)) => {
                    return bad(
                        key("fraction"),
                        check::num(x),
                        "absent unless kind = \"degraded\"".into(),
                    );
                }
                (_, None) => {}
            }
            let end = |f: &FaultSpec| f.until_s.unwrap_or(f64::INFINITY);
            for (j, other) in self.faults[..k].iter().enumerate() {
                if other.thruster == f.thruster && f.at_s < end(other) && other.at_s < end(f) {
                    return bad(
                        key("at_s"),
                        check::num(f.at_s),
                        format!(
                            "outside actuators.faults[{j}] of the same thruster T{} ({} s to {})",
                            f.thruster,
                            other.at_s,
                            other
                                .until_s
                                .map(|u| format!("{u} s"))
                                .unwrap_or_else(|| "the end".into())
                        ),
                    );
                }
            }
        }
        Ok(())
    }
}

/// A fault in physics steps.
#[derive(Debug, Clone, Copy)]
struct StepFault {
    thruster: usize,
    start: u64,
    /// Exclusive; `u64::MAX` for "to the end".
    end: u64,
    kind: FaultKind,
    fraction: f64,
    known: bool,
}

impl StepFault {
    fn active(&self, k: u64) -> bool {
        self.start <= k && k < self.end
    }
}

/// The eight valves. Build with [`Actuators::new`].
#[derive(Debug, Clone)]
pub struct Actuators {
    cfg: ActuatorConfig,
    dt_s: f64,
    thrust_max_n: f64,
    factors: [f64; N_THRUSTERS],
    /// Thrust of a closed valve (N).
    leakage_n: [f64; N_THRUSTERS],
    /// Per nozzle, the rotation of its force direction (rad).
    misalignment_rad: [f64; N_THRUSTERS],
    open_steps: usize,
    close_steps: usize,
    faults: Vec<StepFault>,
    /// Commanded valve states of the last `max(n_o, n_c) + 1` steps, one bit per
    /// thruster, as a ring indexed by step.
    history: Vec<u8>,
    /// Thrust state `F` per thruster (N).
    thrust_n: [f64; N_THRUSTERS],
    /// `(e^{-dt/tau}, (tau/dt)(1 - e^{-dt/tau}))` for rise and fall; `None`: instant.
    rise: Option<(f64, f64)>,
    fall: Option<(f64, f64)>,
    /// Index of the next physics step.
    step: u64,
}

/// Step of the first physics step at or after `t_s`.
fn step_at_or_after(t_s: f64, dt_s: f64) -> u64 {
    (t_s / dt_s - 1e-9).ceil().max(0.0) as u64
}

impl Actuators {
    /// Validates `cfg`, draws the scatter factors and misalignment angles from the scenario
    /// `seed` and converts delays and fault times to physics steps of `physics_dt_s`.
    pub fn new(
        cfg: &ActuatorConfig,
        thrust_max_n: f64,
        physics_dt_s: f64,
        seed: u64,
    ) -> Result<Self, ConfigError> {
        check::positive("timing.physics_dt_s", physics_dt_s)?;
        check::positive("platform.thrust_max_n", thrust_max_n)?;
        cfg.validate()?;
        let factors = match cfg.thrust_factors {
            Some(f) => f,
            None => {
                // Eight normals, T1 to T8, always drawn (see crate::random).
                let mut rng = stream_rng(seed, Stream::ThrustScatter);
                let mut normal = StdNormal::new();
                let mut f = [1.0; N_THRUSTERS];
                for x in f.iter_mut() {
                    let z = normal.sample(&mut rng);
                    if cfg.thrust_scatter_rel_std > 0.0 {
                        *x = (1.0 + cfg.thrust_scatter_rel_std * z).clamp(0.0, MAX_THRUST_FACTOR);
                    }
                }
                f
            }
        };
        let leakage_n = cfg.leakage_n.unwrap_or([0.0; N_THRUSTERS]);
        for (l, &x) in leakage_n.iter().enumerate() {
            if x > MAX_LEAKAGE_REL * thrust_max_n {
                return Err(ConfigError::number(
                    format!("actuators.leakage_n[{l}]"),
                    x,
                    format!(
                        "in [0, {MAX_LEAKAGE_REL} T_max] = [0, {}] N",
                        MAX_LEAKAGE_REL * thrust_max_n
                    ),
                ));
            }
        }
        let misalignment_rad = match (cfg.misalignment_rad, cfg.misalignment_std_rad) {
            (Some(a), _) => a,
            (None, Some(sd)) => {
                // Eight normals, T1 to T8, always drawn (see crate::random).
                let mut rng = stream_rng(seed, Stream::Misalignment);
                let mut normal = StdNormal::new();
                std::array::from_fn(|_| {
                    (sd * normal.sample(&mut rng))
                        .clamp(-MAX_MISALIGNMENT_RAD, MAX_MISALIGNMENT_RAD)
                })
            }
            (None, None) => [0.0; N_THRUSTERS],
        };
        let dt = physics_dt_s;
        for (key, d) in [
            ("actuators.open_delay_s", cfg.open_delay_s),
            ("actuators.close_delay_s", cfg.close_delay_s),
        ] {
            if d / dt > MAX_DELAY_STEPS as f64 {
                return Err(ConfigError::number(
                    key,
                    d,
                    format!(
                        "at most {MAX_DELAY_STEPS} physics steps of {dt} s (the valve history is kept per step)"
                    ),
                ));
            }
        }
        let open_steps = (cfg.open_delay_s / dt).round() as usize;
        let close_steps = (cfg.close_delay_s / dt).round() as usize;
        let faults = cfg
            .faults
            .iter()
            .map(|f| StepFault {
                thruster: (f.thruster - 1) as usize,
                start: step_at_or_after(f.at_s, dt),
                end: f.until_s.map_or(u64::MAX, |u| step_at_or_after(u, dt)),
                kind: f.kind,
                fraction: f.fraction.unwrap_or(1.0),
                known: f.allocation_knows,
            })
            .collect();
        let lag = |tau: f64| {
            (tau > 0.0).then(|| {
                let one_minus = -(-dt / tau).exp_m1();
                (1.0 - one_minus, tau / dt * one_minus)
            })
        };
        Ok(Self {
            cfg: cfg.clone(),
            dt_s: dt,
            thrust_max_n,
            factors,
            leakage_n,
            misalignment_rad,
            open_steps,
            close_steps,
            faults,
            history: vec![0; open_steps.max(close_steps) + 1],
            thrust_n: leakage_n,
            rise: lag(cfg.rise_time_constant_s),
            fall: lag(cfg.fall_time_constant_s),
            step: 0,
        })
    }

    /// Back to before the first step (the factors and angles stay: they are drawn once per
    /// run).
    pub fn reset(&mut self) {
        self.history.fill(0);
        self.thrust_n = self.leakage_n;
        self.step = 0;
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &ActuatorConfig {
        &self.cfg
    }

    /// Each valve's thrust factor (real thrust = factor * T_max when fully open).
    pub fn factors(&self) -> [f64; N_THRUSTERS] {
        self.factors
    }

    /// Each nozzle's misalignment (rad), given or drawn; zeros without either key.
    pub fn misalignment_rad(&self) -> [f64; N_THRUSTERS] {
        self.misalignment_rad
    }

    /// Each valve's thrust while closed (N).
    pub fn leakage_n(&self) -> [f64; N_THRUSTERS] {
        self.leakage_n
    }

    /// The platform as built: `nominal` with each thruster's direction turned by its
    /// misalignment and its point moved by its offset (module doc). Without
    /// `misalignment_rad`, `misalignment_std_rad` and `point_offset_in_body_m` it is
    /// `nominal` unchanged, bit for bit.
    pub fn as_built(&self, nominal: &Platform) -> Platform {
        let mut p = nominal.clone();
        if self.cfg.misalignment_rad.is_some() || self.cfg.misalignment_std_rad.is_some() {
            for (t, a) in p.thrusters.iter_mut().zip(self.misalignment_rad) {
                t.direction_deg += a.to_degrees();
            }
        }
        if let Some(offsets) = &self.cfg.point_offset_in_body_m {
            for (t, o) in p.thrusters.iter_mut().zip(offsets) {
                t.position_in_body_m[0] += o[0];
                t.position_in_body_m[1] += o[1];
            }
        }
        p
    }

    /// The first-order lag's thrust state `F` (N) per thruster at the end of the last
    /// step (the instantaneous thrust, where [`Actuators::update`] returns step averages).
    pub fn thrust_state_n(&self) -> [f64; N_THRUSTERS] {
        self.thrust_n
    }

    /// Valve delays in physics steps: `(opening, closing)`.
    pub fn delay_steps(&self) -> (usize, usize) {
        (self.open_steps, self.close_steps)
    }

    /// The commanded state of thruster `l` at step `k - back` (closed before the run).
    fn commanded(&self, k: u64, back: usize, l: usize) -> bool {
        if (back as u64) > k {
            return false;
        }
        let idx = ((k - back as u64) % self.history.len() as u64) as usize;
        self.history[idx] & (1 << l) != 0
    }

    /// One physics step: the commanded valves of this step in, each thruster's delivered
    /// thrust averaged over the step (N) out.
    pub fn update(&mut self, valves: &ValveState) -> [f64; N_THRUSTERS] {
        let k = self.step;
        let len = self.history.len() as u64;
        let mut bits = 0u8;
        for l in 0..N_THRUSTERS {
            if valves[l] {
                bits |= 1 << l;
            }
        }
        self.history[(k % len) as usize] = bits;
        let mut out = [0.0; N_THRUSTERS];
        for l in 0..N_THRUSTERS {
            let c_o = self.commanded(k, self.open_steps, l);
            let c_c = self.commanded(k, self.close_steps, l);
            let mut open = if self.open_steps >= self.close_steps {
                c_o && c_c
            } else {
                c_o || c_c
            };
            let mut fraction = 1.0;
            if let Some(f) = self.faults.iter().find(|f| f.thruster == l && f.active(k)) {
                match f.kind {
                    FaultKind::StuckClosed => open = false,
                    FaultKind::StuckOpen => open = true,
                    FaultKind::Degraded => fraction = f.fraction,
                }
            }
            let u = if open {
                self.factors[l] * self.thrust_max_n * fraction
            } else {
                self.leakage_n[l]
            };
            let f0 = self.thrust_n[l];
            let lag = if u > f0 { self.rise } else { self.fall };
            match lag {
                _ if u == f0 => out[l] = u,
                None => {
                    out[l] = u;
                    self.thrust_n[l] = u;
                }
                Some((decay, avg_share)) => {
                    out[l] = u + (f0 - u) * avg_share;
                    self.thrust_n[l] = u + (f0 - u) * decay;
                }
            }
        }
        self.step += 1;
        out
    }

    /// The bounds `(lo, hi)` (N) allocation should plan with at physics step `step`: the
    /// nominal `(0, T_max)`, changed for each fault active then that allocation is told of
    /// (module doc).
    pub fn allocation_limits(&self, step: u64) -> ThrustLimits {
        let tmax = self.thrust_max_n;
        let mut lim = [(0.0, tmax); N_THRUSTERS];
        for f in &self.faults {
            if f.known && f.active(step) {
                lim[f.thruster] = match f.kind {
                    FaultKind::StuckClosed => (0.0, 0.0),
                    FaultKind::StuckOpen => (tmax, tmax),
                    FaultKind::Degraded => (0.0, f.fraction * tmax),
                };
            }
        }
        lim
    }

    /// The physics step (s) this stage counts in.
    pub fn physics_dt_s(&self) -> f64 {
        self.dt_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open(ls: &[usize]) -> ValveState {
        let mut v = [false; N_THRUSTERS];
        for &l in ls {
            v[l] = true;
        }
        v
    }

    #[test]
    fn defaults_are_the_ideal_valve() {
        let mut a = Actuators::new(&ActuatorConfig::default(), 0.7, 0.005, 1).unwrap();
        assert_eq!(a.factors(), [1.0; N_THRUSTERS]);
        for k in 0..20 {
            let v = open(&[k % 8, (k * 3) % 8]);
            let got = a.update(&v);
            for l in 0..N_THRUSTERS {
                assert_eq!(got[l], if v[l] { 0.7 } else { 0.0 });
            }
        }
    }

    #[test]
    fn short_pulse_vanishes_when_opening_is_slower_than_closing() {
        // n_o = 3, n_c = 1: a 2-step pulse [0, 2) would open over [3, 3): never.
        let cfg = ActuatorConfig {
            open_delay_s: 0.03,
            close_delay_s: 0.01,
            ..Default::default()
        };
        let mut a = Actuators::new(&cfg, 0.7, 0.01, 1).unwrap();
        assert_eq!(a.delay_steps(), (3, 1));
        let mut fired = 0.0;
        for k in 0..10 {
            fired += a.update(&open(if k < 2 { &[0] } else { &[] }))[0];
        }
        assert_eq!(fired, 0.0);
        // A 5-step pulse opens over [3, 6).
        a.reset();
        let seq: Vec<f64> = (0..10)
            .map(|k| a.update(&open(if k < 5 { &[0] } else { &[] }))[0])
            .collect();
        assert_eq!(seq, vec![0.0, 0.0, 0.0, 0.7, 0.7, 0.7, 0.0, 0.0, 0.0, 0.0]);
    }
}
