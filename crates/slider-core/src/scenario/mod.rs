//! Scenario files: one TOML file per experiment, parsed strictly (unknown or missing keys
//! are errors) and validated as a whole before anything runs.
//!
//! A scenario holds the platform (a path to a platform file, relative to the scenario
//! file, or an inline table), the initial state, the reference, the bounds of Eq. (6), the
//! gains of both controllers, allocation, timing and PWM settings, payloads and their
//! events, the duration and the seed, and optionally the imperfections of the real table:
//! `[measurement]` (motion capture), `[actuators]` (valves and faults) and
//! `[disturbances]` (tilt, uneven table, drag, pushes, biases, random force and torque),
//! each absent by default, which gives exactly the
//! ideal twin. Their random parts draw from separate streams of the seed ([`random`]). [`Scenario::load`] returns either a fully checked
//! scenario or a [`ScenarioError`] that names the key and the value that were wrong.

pub mod edit;
pub mod reference;

use serde::Deserialize;
use std::path::{Path, PathBuf};

use crate::actuation::allocation::AllocationConfig;
use crate::actuation::pwm::PwmConfig;
use crate::actuation::thrusters::{ActuatorConfig, ActuatorError};
use crate::control::asmc::AsmcConfig;
use crate::control::blf::BlfConfig;
use crate::control::bounds::BoundsConfig;
use crate::control::pd::PdConfig;
use crate::control::{ControllerKind, tracking_error};
use crate::disturbance::{DisturbanceConfig, DisturbanceError};
use crate::mocap::{MeasurementConfig, MeasurementError};
use crate::msg::Measurement;
use crate::payload::{InitialState, PayloadSpec, validate_payload};
use crate::platform::Platform;
pub use reference::ReferenceSpec;

/// Where the platform comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum PlatformSource {
    /// Path of a platform file, relative to the scenario file.
    Path(String),
    /// The platform written inline.
    Inline(Platform),
}

impl<'de> Deserialize<'de> for PlatformSource {
    /// A string is a path; a table is an inline platform, parsed strictly so that an
    /// unknown or missing key inside it is named (an untagged enum would only say that
    /// nothing matched).
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        match toml::Value::deserialize(d)? {
            toml::Value::String(p) => Ok(PlatformSource::Path(p)),
            toml::Value::Table(t) => toml::Value::Table(t)
                .try_into::<Platform>()
                .map(PlatformSource::Inline)
                .map_err(|e| {
                    D::Error::custom(format!("in the inline [platform] table: {}", e.message()))
                }),
            other => Err(D::Error::custom(format!(
                "`platform` must be a path (a string) or an inline table, not {}",
                other.type_str()
            ))),
        }
    }
}

/// Longest run accepted: 10^6 control ticks and 10^9 physics steps (memory for the log
/// rows is about 1 KB a tick).
pub const MAX_TICKS: usize = 1_000_000;
pub const MAX_PHYSICS_STEPS: f64 = 1e9;

/// A name used in file paths and in the log's `payloads` column: letters, digits, `-`,
/// `_` and `.`, not starting with `.`, not `none`, at most 64 characters.
fn is_plain_name(n: &str) -> bool {
    !n.is_empty()
        && n.len() <= 64
        && !n.starts_with('.')
        && n != "none"
        && n.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}

/// Physics and control rates.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingConfig {
    /// Fixed physics step (s); valves are sampled at this step.
    pub physics_dt_s: f64,
    /// Control period (s), an integer multiple of the physics step.
    pub control_period_s: f64,
}

/// Metric settings.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsConfig {
    /// Peak errors are taken after this time (s); the paper uses 15 s.
    #[serde(default = "default_peak_after")]
    pub peak_after_s: f64,
}

fn default_peak_after() -> f64 {
    15.0
}

impl Default for MetricsConfig {
    fn default() -> Self {
        MetricsConfig {
            peak_after_s: default_peak_after(),
        }
    }
}

/// One payload on the Slider for a time interval.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PayloadEvent {
    /// Name of a payload in `[[payloads]]`.
    pub payload: String,
    /// Attach time (s).
    pub attach_s: f64,
    /// Detach time (s); absent = stays on to the end.
    pub detach_s: Option<f64>,
    /// Velocity `[vx m/s, vy m/s]` (body frame) the payload arrives with relative to the
    /// Slider's velocity at the payload's centre; at the attach step the combined body
    /// gets the impulse `mass_kg * v_rel` (rotated to the world) at that centre (perfectly
    /// inelastic docking, `Plant::attach_arriving` in slider-plant). Absent: it is set
    /// down at the Slider's own velocity. Acts at the attach only.
    #[serde(default)]
    pub arrival_velocity_in_body_mps: Option<[f64; 2]>,
}

/// Largest arrival velocity of a payload per body axis (m/s): twice the tracking
/// scenario's initial rate bound, far beyond a payload set down by hand.
pub const MAX_ARRIVAL_SPEED_MPS: f64 = 1.0;

/// The file as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub duration_s: f64,
    pub seed: u64,
    pub controller: ControllerKind,
    pub platform: PlatformSource,
    pub initial: InitialState,
    pub reference: ReferenceSpec,
    pub bounds: BoundsConfig,
    pub blf: BlfConfig,
    pub asmc: AsmcConfig,
    /// `[pd]`: the PD baseline's design; absent: [`PdConfig::default`].
    #[serde(default)]
    pub pd: PdConfig,
    pub allocation: AllocationConfig,
    pub timing: TimingConfig,
    pub pwm: PwmConfig,
    #[serde(default)]
    pub metrics: MetricsConfig,
    #[serde(default)]
    pub payloads: Vec<PayloadSpec>,
    #[serde(default)]
    pub events: Vec<PayloadEvent>,
    /// `[measurement]`: the motion-capture model ([`crate::mocap`]); absent: the
    /// controller sees the true state at each tick.
    #[serde(default)]
    pub measurement: Option<MeasurementConfig>,
    /// `[actuators]`: the valve model ([`crate::actuation::thrusters`]); absent: ideal
    /// valves (full thrust while open).
    #[serde(default)]
    pub actuators: Option<ActuatorConfig>,
    /// `[disturbances]`: tilt, drag, pushes ([`crate::disturbance`]); absent: none.
    #[serde(default)]
    pub disturbances: Option<DisturbanceConfig>,
}

/// A loaded, fully validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    pub file: ScenarioFile,
    pub platform: Platform,
    /// Where it was read from (for messages), if from a file.
    pub source: Option<PathBuf>,
    /// The original text (kept so a run directory records exactly what ran).
    pub text: String,
}

/// What is wrong with a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("cannot read scenario {path}: {reason}")]
    Read { path: String, reason: String },
    #[error("scenario {path}: {reason}")]
    Parse { path: String, reason: String },
    #[error("scenario {path}: `{key}` = {value}: must be {what}")]
    Invalid {
        path: String,
        key: String,
        value: String,
        what: String,
    },
    #[error("scenario {path}: {source}")]
    Platform {
        path: String,
        #[source]
        source: crate::platform::PlatformError,
    },
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError::Read {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_str_at(&text, Some(path))
    }

    /// Parses and validates scenario text; `path` locates a relative platform file.
    pub fn from_str_at(text: &str, path: Option<&Path>) -> Result<Self, ScenarioError> {
        let shown = path
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "<text>".into());
        // Non-finite numbers first, with their full key path (TOML allows nan and inf).
        let table: toml::Table = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        check_finite(&toml::Value::Table(table), "", &shown)?;
        let file: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        let platform = match &file.platform {
            PlatformSource::Inline(p) => {
                p.validate().map_err(|e| ScenarioError::Platform {
                    path: shown.clone(),
                    source: e,
                })?;
                p.clone()
            }
            PlatformSource::Path(rel) => {
                let base = path.and_then(Path::parent).unwrap_or(Path::new("."));
                Platform::load(&base.join(rel)).map_err(|e| ScenarioError::Platform {
                    path: shown.clone(),
                    source: e,
                })?
            }
        };
        let s = Scenario {
            file,
            platform,
            source: path.map(Path::to_path_buf),
            text: text.to_string(),
        };
        s.validate()?;
        Ok(s)
    }

    fn shown(&self) -> String {
        self.source
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "<text>".into())
    }

    fn invalid(
        &self,
        key: impl Into<String>,
        value: impl ToString,
        what: impl Into<String>,
    ) -> ScenarioError {
        ScenarioError::Invalid {
            path: self.shown(),
            key: key.into(),
            value: value.to_string(),
            what: what.into(),
        }
    }

    /// Every check that needs more than one key, plus the per-stage checks, so that a
    /// scenario that loads is one that runs.
    fn validate(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        let positive = |key: &str, v: f64| {
            if v > 0.0 {
                Ok(())
            } else {
                Err(self.invalid(key, v, "greater than zero"))
            }
        };
        positive("duration_s", f.duration_s)?;
        positive("timing.physics_dt_s", f.timing.physics_dt_s)?;
        positive("timing.control_period_s", f.timing.control_period_s)?;
        positive("pwm.period_s", f.pwm.period_s)?;
        if f.pwm.min_on_time_s < 0.0 {
            return Err(self.invalid("pwm.min_on_time_s", f.pwm.min_on_time_s, "zero or more"));
        }
        if f.pwm.min_on_time_s > f.pwm.period_s {
            return Err(self.invalid(
                "pwm.min_on_time_s",
                f.pwm.min_on_time_s,
                format!(
                    "no longer than the PWM period pwm.period_s = {}",
                    f.pwm.period_s
                ),
            ));
        }
        let multiple = |key: &str, v: f64| {
            let n = v / f.timing.physics_dt_s;
            if (n - n.round()).abs() <= 1e-9 * n.max(1.0) && n.round() >= 1.0 {
                Ok(())
            } else {
                Err(self.invalid(
                    key,
                    v,
                    format!(
                        "an integer multiple of timing.physics_dt_s = {}",
                        f.timing.physics_dt_s
                    ),
                ))
            }
        };
        multiple("timing.control_period_s", f.timing.control_period_s)?;
        multiple("pwm.period_s", f.pwm.period_s)?;
        if !is_plain_name(&f.name) {
            return Err(self.invalid(
                "name",
                format!("{:?}", f.name),
                "a plain name (letters, digits, - _ . ; not starting with a dot; it names the output directory)",
            ));
        }
        let ticks = f.duration_s / f.timing.control_period_s;
        if (ticks - ticks.round()).abs() > 1e-9 * ticks.max(1.0) {
            return Err(self.invalid(
                "duration_s",
                f.duration_s,
                format!(
                    "a whole number of control periods (timing.control_period_s = {})",
                    f.timing.control_period_s
                ),
            ));
        }
        let steps = f.duration_s / f.timing.physics_dt_s;
        if ticks.round() > MAX_TICKS as f64 || steps > MAX_PHYSICS_STEPS {
            return Err(self.invalid(
                "duration_s",
                f.duration_s,
                format!("at most {MAX_TICKS} control ticks and {MAX_PHYSICS_STEPS:e} physics steps ({ticks:.0} ticks, {steps:.0} steps asked)"),
            ));
        }
        if f.timing.control_period_s > f.duration_s {
            return Err(self.invalid(
                "timing.control_period_s",
                f.timing.control_period_s,
                format!("no longer than duration_s = {}", f.duration_s),
            ));
        }
        let last_tick_s = f.duration_s - f.timing.control_period_s;
        if f.metrics.peak_after_s < 0.0 || f.metrics.peak_after_s > last_tick_s + 1e-9 {
            return Err(self.invalid(
                "metrics.peak_after_s",
                f.metrics.peak_after_s,
                format!("in [0, {last_tick_s}] (the start of the last control tick), so peaks cover at least one tick"),
            ));
        }
        // Bounds, Eq. (6): 0 < rho_ss <= rho_0, alpha > 0.
        let b = &f.bounds;
        for i in 0..3 {
            for (name, ss, r0) in [
                ("rho_ss", b.rho_ss[i], b.rho0[i]),
                ("rho_ss_d", b.rho_ss_d[i], b.rho0_d[i]),
            ] {
                positive(&format!("bounds.{name}[{i}]"), ss)?;
                let r0name = if name == "rho_ss" { "rho0" } else { "rho0_d" };
                if r0 < ss {
                    return Err(self.invalid(
                        format!("bounds.{r0name}[{i}]"),
                        r0,
                        format!("at least bounds.{name}[{i}] = {ss}"),
                    ));
                }
            }
            positive(&format!("bounds.alpha[{i}]"), b.alpha[i])?;
            positive(&format!("bounds.alpha_d[{i}]"), b.alpha_d[i])?;
        }
        self.file
            .reference
            .validate()
            .map_err(|(k, v, w)| self.invalid(k, v, w))?;
        f.blf
            .validate()
            .map_err(|e| self.invalid_from(e.to_string()))?;
        f.asmc
            .validate()
            .map_err(|e| self.invalid_from(e.to_string()))?;
        f.pd.validate()
            .map_err(|e| self.invalid_from(e.to_string()))?;
        // Stages validate their own configs; build them once here so a bad one is refused
        // before anything runs.
        crate::actuation::allocation::Allocator::new(&self.platform, &f.allocation)
            .map_err(|e| self.invalid_from(e.to_string()))?;
        crate::actuation::pwm::Pwm::new(&f.pwm, f.timing.physics_dt_s, self.platform.thrust_max_n)
            .map_err(|e| self.invalid_from(e.to_string()))?;
        self.validate_payloads()?;
        self.validate_realism()?;
        self.validate_initial_error()
    }

    /// `[measurement]`, `[actuators]`, `[disturbances]`: each stage checks its own keys
    /// (built once here), and the scheduled faults and pushes must lie inside the run.
    fn validate_realism(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        let dt = f.timing.physics_dt_s;
        if let Some(m) = &f.measurement {
            crate::mocap::MotionCapture::new(m, dt, f.seed).map_err(
                |MeasurementError::Invalid { key, value, what }| self.invalid(key, value, what),
            )?;
        }
        if let Some(a) = &f.actuators {
            crate::actuation::thrusters::Actuators::new(a, self.platform.thrust_max_n, dt, f.seed)
                .map_err(|ActuatorError::Invalid { key, value, what }| {
                    self.invalid(key, value, what)
                })?;
            for (k, fault) in a.faults.iter().enumerate() {
                if fault.at_s >= f.duration_s {
                    return Err(self.invalid(
                        format!("actuators.faults[{k}].at_s"),
                        fault.at_s,
                        format!("inside the run [0, duration_s = {})", f.duration_s),
                    ));
                }
                if let Some(u) = fault.until_s.filter(|u| *u > f.duration_s) {
                    return Err(self.invalid(
                        format!("actuators.faults[{k}].until_s"),
                        u,
                        format!("inside the run (at most duration_s = {})", f.duration_s),
                    ));
                }
            }
        }
        if let Some(d) = &f.disturbances {
            crate::disturbance::Disturbances::new(d, dt, f.seed).map_err(
                |DisturbanceError::Invalid { key, value, what }| self.invalid(key, value, what),
            )?;
            for (k, p) in d.pushes.iter().enumerate() {
                if p.at_s >= f.duration_s {
                    return Err(self.invalid(
                        format!("disturbances.pushes[{k}].at_s"),
                        p.at_s,
                        format!("inside the run [0, duration_s = {})", f.duration_s),
                    ));
                }
                if p.at_s + p.duration_s > f.duration_s {
                    return Err(self.invalid(
                        format!("disturbances.pushes[{k}].duration_s"),
                        p.duration_s,
                        format!(
                            "such that the push ends inside the run (at_s + duration_s <= duration_s = {})",
                            f.duration_s
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    fn invalid_from(&self, message: String) -> ScenarioError {
        ScenarioError::Parse {
            path: self.shown(),
            reason: message,
        }
    }

    fn validate_payloads(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        for (i, v) in f.initial.pose.iter().enumerate() {
            crate::config::check::finite(&format!("initial.pose[{i}]"), *v)
                .map_err(|e| self.invalid_from(e.to_string()))?;
        }
        for (i, v) in f.initial.velocity.iter().enumerate() {
            crate::config::check::finite(&format!("initial.velocity[{i}]"), *v)
                .map_err(|e| self.invalid_from(e.to_string()))?;
        }
        for (k, p) in f.payloads.iter().enumerate() {
            validate_payload(k, p).map_err(|e| self.invalid_from(e.to_string()))?;
            if !is_plain_name(&p.name) {
                return Err(self.invalid(
                    format!("payloads[{k}].name"),
                    format!("{:?}", p.name),
                    "a plain name (letters, digits, - _ . ; not `none`; the log joins names with +)",
                ));
            }
            if f.payloads[..k].iter().any(|q| q.name == p.name) {
                return Err(self.invalid(
                    format!("payloads[{k}].name"),
                    format!("{:?}", p.name),
                    "unique",
                ));
            }
        }
        for (k, ev) in f.events.iter().enumerate() {
            if !f.payloads.iter().any(|p| p.name == ev.payload) {
                let names: Vec<&str> = f.payloads.iter().map(|p| p.name.as_str()).collect();
                return Err(self.invalid(
                    format!("events[{k}].payload"),
                    format!("{:?}", ev.payload),
                    format!("one of the declared payloads {names:?}"),
                ));
            }
            for (i, &v) in ev.arrival_velocity_in_body_mps.iter().flatten().enumerate() {
                if !(v.is_finite() && v.abs() <= MAX_ARRIVAL_SPEED_MPS) {
                    return Err(self.invalid(
                        format!("events[{k}].arrival_velocity_in_body_mps[{i}]"),
                        v,
                        format!("at most {MAX_ARRIVAL_SPEED_MPS} m/s in magnitude"),
                    ));
                }
            }
            if ev.attach_s < 0.0 || ev.attach_s >= f.duration_s {
                return Err(self.invalid(
                    format!("events[{k}].attach_s"),
                    ev.attach_s,
                    format!("inside the run [0, duration_s = {})", f.duration_s),
                ));
            }
            if let Some(d) = ev.detach_s {
                if d <= ev.attach_s {
                    return Err(self.invalid(
                        format!("events[{k}].detach_s"),
                        d,
                        format!("later than events[{k}].attach_s = {}", ev.attach_s),
                    ));
                }
                // Events act at the first physics step at or after their time: the
                // payload must be on for at least one step.
                let step = |t: f64| (t / f.timing.physics_dt_s - 1e-9).ceil();
                if step(d) <= step(ev.attach_s) {
                    return Err(self.invalid(
                        format!("events[{k}].detach_s"),
                        d,
                        format!(
                            "at least one physics step (timing.physics_dt_s = {}) after events[{k}].attach_s = {}",
                            f.timing.physics_dt_s, ev.attach_s
                        ),
                    ));
                }
                if d > f.duration_s {
                    return Err(self.invalid(
                        format!("events[{k}].detach_s"),
                        d,
                        format!("inside the run (at most duration_s = {})", f.duration_s),
                    ));
                }
            }
            let end = |e: &PayloadEvent| e.detach_s.unwrap_or(f64::INFINITY);
            for (j, other) in f.events[..k].iter().enumerate() {
                if other.payload == ev.payload
                    && ev.attach_s < end(other)
                    && other.attach_s < end(ev)
                {
                    return Err(self.invalid(
                        format!("events[{k}].attach_s"),
                        ev.attach_s,
                        format!(
                            "outside events[{j}] of the same payload {:?} ({} s to {})",
                            ev.payload,
                            other.attach_s,
                            other
                                .detach_s
                                .map(|d| format!("{d} s"))
                                .unwrap_or_else(|| "the end".into())
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Eq. (6): |e_i(0)| < rho_0i and |de_i(0)| < rho_0di, else a BLF is infeasible.
    fn validate_initial_error(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        let r = f.reference.at(0.0);
        let m = Measurement {
            t_s: 0.0,
            pose_in_world: f.initial.pose.into(),
            vel_in_world: f.initial.velocity.into(),
        };
        let e = tracking_error(&m, &r);
        let names = ["x", "y", "theta"];
        for i in 0..3 {
            if e.e[i].abs() >= f.bounds.rho0[i] {
                return Err(self.invalid(
                    format!("initial.pose[{i}]"),
                    f.initial.pose[i],
                    format!(
                        "such that the initial error |e_{}(0)| = {:.6} is inside its initial bound bounds.rho0[{i}] = {} (Eq. 6a; otherwise the BLF is infeasible)",
                        names[i], e.e[i].abs(), f.bounds.rho0[i]
                    ),
                ));
            }
            if e.ed[i].abs() >= f.bounds.rho0_d[i] {
                return Err(self.invalid(
                    format!("initial.velocity[{i}]"),
                    f.initial.velocity[i],
                    format!(
                        "such that the initial rate error |de_{}(0)| = {:.6} is inside its initial bound bounds.rho0_d[{i}] = {} (Eq. 6b; otherwise the BLF is infeasible)",
                        names[i], e.ed[i].abs(), f.bounds.rho0_d[i]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The number of control ticks in the run.
    pub fn n_ticks(&self) -> usize {
        (self.file.duration_s / self.file.timing.control_period_s).round() as usize
    }

    /// Physics steps per control tick.
    pub fn steps_per_tick(&self) -> usize {
        (self.file.timing.control_period_s / self.file.timing.physics_dt_s).round() as usize
    }

    /// A self-contained copy of the scenario as it ran: the original keys with the
    /// platform written inline and the controller that was used, so a run directory can
    /// be replayed without the assets it came from.
    pub fn resolved_toml(&self) -> String {
        let mut table: toml::Table = toml::from_str(&self.text).expect("validated text parses");
        let platform_text = platform_toml(&self.platform);
        let platform_table: toml::Table =
            toml::from_str(&platform_text).expect("platform serialises");
        table.insert("platform".into(), toml::Value::Table(platform_table));
        table.insert(
            "controller".into(),
            toml::Value::String(self.file.controller.as_str().into()),
        );
        toml::to_string(&table).expect("a table serialises")
    }
}

fn platform_toml(p: &Platform) -> String {
    use toml::Value as V;
    let pair = |a: [f64; 2]| V::Array(vec![V::Float(a[0]), V::Float(a[1])]);
    let mut t = toml::Table::new();
    t.insert("name".into(), V::String(p.name.clone()));
    t.insert("mass_kg".into(), V::Float(p.mass_kg));
    t.insert("izz_kgm2".into(), V::Float(p.izz_kgm2));
    t.insert("footprint_m".into(), pair(p.footprint_m));
    t.insert("thrust_max_n".into(), V::Float(p.thrust_max_n));
    let thrusters = p
        .thrusters
        .iter()
        .map(|th| {
            let mut u = toml::Table::new();
            u.insert("name".into(), V::String(th.name.clone()));
            u.insert("position_in_body_m".into(), pair(th.position_in_body_m));
            u.insert("direction_deg".into(), V::Float(th.direction_deg));
            V::Table(u)
        })
        .collect();
    t.insert("thrusters".into(), V::Array(thrusters));
    toml::to_string(&t).expect("a table of strings and finite floats serialises")
}

/// Refuses NaN and infinities anywhere in the file, naming the dotted key.
fn check_finite(v: &toml::Value, key: &str, shown: &str) -> Result<(), ScenarioError> {
    match v {
        toml::Value::Float(x) if !x.is_finite() => Err(ScenarioError::Invalid {
            path: shown.into(),
            key: key.into(),
            value: x.to_string(),
            what: "a finite number".into(),
        }),
        toml::Value::Table(t) => {
            for (k, child) in t {
                let path = if key.is_empty() {
                    k.clone()
                } else {
                    format!("{key}.{k}")
                };
                check_finite(child, &path, shown)?;
            }
            Ok(())
        }
        toml::Value::Array(a) => {
            for (i, child) in a.iter().enumerate() {
                check_finite(child, &format!("{key}[{i}]"), shown)?;
            }
            Ok(())
        }
        _ => Ok(()),
    }
}
