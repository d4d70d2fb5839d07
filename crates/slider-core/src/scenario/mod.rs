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
//! ideal twin. Their random parts draw from separate streams of the seed ([`random`](crate::random)).
//!
//! [`Scenario::load`] checks the scenario-level rules (names, the timing, the bounds of
//! Eq. 6, the reference, payloads and events, the initial state, faults and pushes inside
//! the run; the ranges of [`crate::limits`]); each stage checks its own keys when it is
//! built, once (`slider_sim::sim::Pipeline::build`, or `slider_sim::sim::check` to build
//! and drop). Either way a refusal is a [`ScenarioError`] naming the key and the value.

pub mod edit;
pub mod reference;

use serde::Deserialize;
use std::path::{Path, PathBuf};

use crate::actuation::allocation::AllocError;
use crate::actuation::allocation::AllocationConfig;
use crate::actuation::pwm::PwmConfig;
use crate::actuation::thrusters::ActuatorConfig;
use crate::config::{ConfigError, check};
use crate::contact::{DockingSpec, FreePayloadSpec, ReleaseEvent, TableConfig};
use crate::control::asmc::AsmcConfig;
use crate::control::blf::BlfConfig;
use crate::control::bounds::BoundsConfig;
use crate::control::pd::PdConfig;
use crate::control::{ControllerKind, tracking_error};
use crate::disturbance::DisturbanceConfig;
use crate::limits::{
    MAX_CONTROL_PERIOD_S, MAX_DURATION_S, MAX_HEADING_BOUND_RAD, MAX_HEADING_RAD, MAX_PHYSICS_DT_S,
    MAX_POSITION_M, MAX_RATE_PER_S, MAX_RATE_RADPS, MAX_SPEED_MPS, MIN_PHYSICS_DT_S,
};
use crate::mocap::MeasurementConfig;
use crate::msg::Measurement;
use crate::payload::{InitialState, PayloadSpec, validate_payload};
use crate::platform::{Platform, PlatformError};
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
            toml::Value::Table(mut t) => {
                // An inline `[platform.docking]` is read by `Scenario::from_str_at`.
                t.remove("docking");
                toml::Value::Table(t)
                    .try_into::<Platform>()
                    .map(PlatformSource::Inline)
                    .map_err(|e| {
                        D::Error::custom(format!("in the inline [platform] table: {}", e.message()))
                    })
            }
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
/// Most physics steps a run may take (`duration_s / timing.physics_dt_s`), with
/// [`MAX_TICKS`]; an `f64` because it is compared with the unrounded quotient.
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
    /// The scenario's name: a plain name (letters, digits, `-`, `_`, `.`) that names its
    /// output directory.
    pub name: String,
    /// Free text shown in reports; empty when absent.
    #[serde(default)]
    pub description: String,
    /// Length of the run (s), a whole number of control periods.
    pub duration_s: f64,
    /// Seed of every random stream of the run ([`crate::random`]).
    pub seed: u64,
    /// The controller that runs (`"blf"`, `"asmc"` or `"pd"`).
    pub controller: ControllerKind,
    /// `platform`: a platform file's path (relative to the scenario file) or an inline
    /// table.
    pub platform: PlatformSource,
    /// `[initial]`: the body origin's pose and velocity at t = 0 (world frame).
    pub initial: InitialState,
    /// `[reference]`: the desired trajectory.
    pub reference: ReferenceSpec,
    /// `[bounds]`: the time-varying error bounds of Eq. (6).
    pub bounds: BoundsConfig,
    /// `[blf]`: the BLF controller's gains.
    pub blf: BlfConfig,
    /// `[asmc]`: the adaptive sliding-mode controller's gains.
    pub asmc: AsmcConfig,
    /// `[pd]`: the PD baseline's design; absent: [`PdConfig::default`].
    #[serde(default)]
    pub pd: PdConfig,
    /// `[allocation]`: the thrust allocator's weights and limits.
    pub allocation: AllocationConfig,
    /// `[timing]`: the physics step and the control period.
    pub timing: TimingConfig,
    /// `[pwm]`: the modulator's period, minimum on-time and its policy.
    pub pwm: PwmConfig,
    /// `[metrics]`: when peak errors are taken; absent: after 15 s.
    #[serde(default)]
    pub metrics: MetricsConfig,
    /// `[[payloads]]`: the payloads that events can attach; none when absent.
    #[serde(default)]
    pub payloads: Vec<PayloadSpec>,
    /// `[[events]]`: when each payload is attached and detached; none when absent.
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
    /// `[table]`: the table's size and edges ([`crate::contact`]); absent: unbounded.
    #[serde(default)]
    pub table: Option<TableConfig>,
    /// `[[free_payloads]]`: payloads resting on the table as bodies of their own, picked
    /// up by the docking interface of the platform file.
    #[serde(default)]
    pub free_payloads: Vec<FreePayloadSpec>,
    /// `[[releases]]`: the latch holding a free payload opens at a time.
    #[serde(default)]
    pub releases: Vec<ReleaseEvent>,
}

/// A loaded scenario: parsed, its scenario-level rules checked (the stages check their
/// own keys when they are built, see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The file as parsed (edit it to change the scenario in code).
    pub file: ScenarioFile,
    /// The platform in use: the inline table or the file `file.platform` names, validated.
    pub platform: Platform,
    /// The platform's docking interface (`[docking]` of the platform file or of the
    /// inline `[platform]` table), if it has one.
    pub docking: Option<DockingSpec>,
    /// Where it was read from (for messages), if from a file.
    pub source: Option<PathBuf>,
    /// The original text (kept so a run directory records exactly what ran).
    pub text: String,
}

/// What is wrong with a scenario.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The scenario file at `path` cannot be read; `reason` is the I/O error.
    #[error("cannot read scenario {path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// The text of `path` is not valid TOML or does not fit the schema (an unknown, missing
    /// or mistyped key); `reason` names the key.
    #[error("scenario {path}: {reason}")]
    Parse {
        /// The file (`<text>` for text not read from a file).
        path: String,
        /// The TOML parser's message.
        reason: String,
    },
    /// A refused value: ``scenario PATH: `key` = value must be rule``.
    #[error("scenario {path}: {error}")]
    Invalid {
        /// The file (`<text>` for text not read from a file).
        path: String,
        /// The key, the value and the rule.
        error: ConfigError,
    },
    /// The platform file cannot be read, parsed, or has a refused value.
    #[error("scenario {path}: {source}")]
    Platform {
        /// The scenario file.
        path: String,
        /// What is wrong with the platform.
        #[source]
        source: PlatformError,
    },
    /// The allocator could not set up its solver (a bug: its dimensions are fixed); a
    /// refused allocation value is [`ScenarioError::Invalid`].
    #[error("scenario {path}: {source}")]
    Allocation {
        /// The scenario file.
        path: String,
        /// The allocator's error.
        #[source]
        source: AllocError,
    },
}

impl ScenarioError {
    /// The refused value, if that is what is wrong (also one in the platform file).
    pub fn config(&self) -> Option<&ConfigError> {
        match self {
            ScenarioError::Invalid { error, .. } => Some(error),
            ScenarioError::Platform {
                source: PlatformError::Invalid { error, .. },
                ..
            } => Some(error),
            ScenarioError::Allocation {
                source: AllocError::Config(error),
                ..
            } => Some(error),
            _ => None,
        }
    }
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
        let table = toml::Value::Table(table);
        check_finite(&table, "", &shown)?;
        let file: ScenarioFile = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        let (platform, docking) = match &file.platform {
            PlatformSource::Inline(p) => {
                p.validate().map_err(|e| ScenarioError::Invalid {
                    path: shown.clone(),
                    error: e.under("platform"),
                })?;
                (p.clone(), inline_docking(&table, &shown)?)
            }
            PlatformSource::Path(rel) => {
                let base = path.and_then(Path::parent).unwrap_or(Path::new("."));
                Platform::load_with_docking(&base.join(rel)).map_err(|e| {
                    ScenarioError::Platform {
                        path: shown.clone(),
                        source: e,
                    }
                })?
            }
        };
        let mut file = file;
        if let ReferenceSpec::Approach { payload, .. } = &file.reference
            && let (Some(p), Some(d)) = (
                file.free_payloads.iter().find(|p| &p.name == payload),
                docking.as_ref(),
            )
        {
            let (pose, shape) = (p.pose, p.shape.clone());
            file.reference.resolve_approach(
                file.initial.pose,
                pose,
                &shape,
                d.point_in_body_m,
                d.direction_in_body(),
            );
        }
        let s = Scenario {
            file,
            platform,
            docking,
            source: path.map(Path::to_path_buf),
            text: text.to_string(),
        };
        s.validate()?;
        Ok(s)
    }

    /// Where the scenario came from, as error messages show it (`<text>` if not a file).
    pub fn shown(&self) -> String {
        self.source
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| "<text>".into())
    }

    /// `error` as this scenario's [`ScenarioError::Invalid`] (its path and the value).
    pub fn refuse(&self, error: ConfigError) -> ScenarioError {
        ScenarioError::Invalid {
            path: self.shown(),
            error,
        }
    }

    fn invalid(
        &self,
        key: impl Into<String>,
        value: impl std::fmt::Display,
        rule: impl Into<String>,
    ) -> ScenarioError {
        self.refuse(ConfigError::new(key, value, rule))
    }

    /// The scenario-level rules, those that need more than one stage's keys or none:
    /// the name, the timing (ranges of [`crate::limits`], whole numbers of steps and
    /// ticks), the metrics window, the bounds of Eq. (6), the reference, the payloads and
    /// their events, the initial state (Eq. 6 at t = 0), and that scheduled faults and
    /// pushes lie inside the run. Each stage's own keys are checked when the stage is
    /// built (`slider_sim::sim::Pipeline::build`), once.
    fn validate(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        let r = |e: ConfigError| self.refuse(e);
        if !is_plain_name(&f.name) {
            return Err(self.invalid(
                "name",
                format!("{:?}", f.name),
                "a plain name (letters, digits, - _ . ; not starting with a dot; it names the output directory)",
            ));
        }
        check::positive_at_most("duration_s", f.duration_s, MAX_DURATION_S, "s").map_err(r)?;
        let dt = f.timing.physics_dt_s;
        check::within(
            "timing.physics_dt_s",
            dt,
            MIN_PHYSICS_DT_S,
            MAX_PHYSICS_DT_S,
            "s",
        )
        .map_err(r)?;
        check::positive_at_most(
            "timing.control_period_s",
            f.timing.control_period_s,
            MAX_CONTROL_PERIOD_S,
            "s",
        )
        .map_err(r)?;
        let n = f.timing.control_period_s / dt;
        if !((n - n.round()).abs() <= 1e-9 * n.max(1.0) && n.round() >= 1.0) {
            return Err(self.invalid(
                "timing.control_period_s",
                check::num(f.timing.control_period_s),
                format!("an integer multiple of timing.physics_dt_s = {dt}"),
            ));
        }
        let ticks = f.duration_s / f.timing.control_period_s;
        if (ticks - ticks.round()).abs() > 1e-9 * ticks.max(1.0) {
            return Err(self.invalid(
                "duration_s",
                check::num(f.duration_s),
                format!(
                    "a whole number of control periods (timing.control_period_s = {})",
                    f.timing.control_period_s
                ),
            ));
        }
        let steps = f.duration_s / dt;
        if ticks.round() > MAX_TICKS as f64 || steps > MAX_PHYSICS_STEPS {
            return Err(self.invalid(
                "duration_s",
                check::num(f.duration_s),
                format!("at most {MAX_TICKS} control ticks and {MAX_PHYSICS_STEPS:e} physics steps ({ticks:.0} ticks, {steps:.0} steps asked)"),
            ));
        }
        if f.timing.control_period_s > f.duration_s {
            return Err(self.invalid(
                "timing.control_period_s",
                check::num(f.timing.control_period_s),
                format!("no longer than duration_s = {}", f.duration_s),
            ));
        }
        let last_tick_s = f.duration_s - f.timing.control_period_s;
        if !(f.metrics.peak_after_s >= 0.0 && f.metrics.peak_after_s <= last_tick_s + 1e-9) {
            return Err(self.invalid(
                "metrics.peak_after_s",
                check::num(f.metrics.peak_after_s),
                format!("in [0, {last_tick_s}] (the start of the last control tick), so peaks cover at least one tick"),
            ));
        }
        self.validate_bounds()?;
        f.reference.validate().map_err(r)?;
        self.validate_initial()?;
        self.validate_payloads()?;
        self.validate_contacts()?;
        self.validate_schedules()?;
        self.validate_initial_error()
    }

    /// Eq. (6): `0 < rho_ss <= rho_0` at most a table's size (m), a turn (rad), the speeds
    /// of [`crate::limits`] for the rate bounds; `alpha` in (0, 100] 1/s.
    fn validate_bounds(&self) -> Result<(), ScenarioError> {
        let b = &self.file.bounds;
        let r = |e: ConfigError| self.refuse(e);
        for i in 0..3 {
            let (max, unit, max_d, unit_d) = if i < 2 {
                (MAX_POSITION_M, "m", MAX_SPEED_MPS, "m/s")
            } else {
                (MAX_HEADING_BOUND_RAD, "rad", MAX_RATE_RADPS, "rad/s")
            };
            for (name, r0name, ss, r0, max, unit) in [
                ("rho_ss", "rho0", b.rho_ss[i], b.rho0[i], max, unit),
                (
                    "rho_ss_d",
                    "rho0_d",
                    b.rho_ss_d[i],
                    b.rho0_d[i],
                    max_d,
                    unit_d,
                ),
            ] {
                check::positive_at_most(&format!("bounds.{name}[{i}]"), ss, max, unit)
                    .map_err(r)?;
                check::positive_at_most(&format!("bounds.{r0name}[{i}]"), r0, max, unit)
                    .map_err(r)?;
                if r0 < ss {
                    return Err(self.invalid(
                        format!("bounds.{r0name}[{i}]"),
                        check::num(r0),
                        format!("at least bounds.{name}[{i}] = {ss}"),
                    ));
                }
            }
            for name in ["alpha", "alpha_d"] {
                let v = if name == "alpha" {
                    b.alpha[i]
                } else {
                    b.alpha_d[i]
                };
                check::positive_at_most(&format!("bounds.{name}[{i}]"), v, MAX_RATE_PER_S, "1/s")
                    .map_err(r)?;
            }
        }
        Ok(())
    }

    /// The initial state on the table: positions at most 100 m, the heading at most
    /// 1000 rad, speeds at most 10 m/s and 10 rad/s in magnitude.
    fn validate_initial(&self) -> Result<(), ScenarioError> {
        let init = &self.file.initial;
        let r = |e: ConfigError| self.refuse(e);
        for (i, (max, unit)) in [
            (MAX_POSITION_M, "m"),
            (MAX_POSITION_M, "m"),
            (MAX_HEADING_RAD, "rad"),
        ]
        .into_iter()
        .enumerate()
        {
            check::magnitude_at_most(&format!("initial.pose[{i}]"), init.pose[i], max, unit)
                .map_err(r)?;
        }
        for (i, (max, unit)) in [
            (MAX_SPEED_MPS, "m/s"),
            (MAX_SPEED_MPS, "m/s"),
            (MAX_RATE_RADPS, "rad/s"),
        ]
        .into_iter()
        .enumerate()
        {
            let key = format!("initial.velocity[{i}]");
            check::magnitude_at_most(&key, init.velocity[i], max, unit).map_err(r)?;
        }
        Ok(())
    }

    /// Scheduled faults (`[actuators]`) and pushes (`[disturbances]`) lie inside the run;
    /// their other keys are the stages' own.
    fn validate_schedules(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        if let Some(a) = &f.actuators {
            for (k, fault) in a.faults.iter().enumerate() {
                if fault.at_s >= f.duration_s {
                    return Err(self.invalid(
                        format!("actuators.faults[{k}].at_s"),
                        check::num(fault.at_s),
                        format!("inside the run [0, duration_s = {})", f.duration_s),
                    ));
                }
                if let Some(u) = fault.until_s.filter(|u| *u > f.duration_s) {
                    return Err(self.invalid(
                        format!("actuators.faults[{k}].until_s"),
                        check::num(u),
                        format!("inside the run (at most duration_s = {})", f.duration_s),
                    ));
                }
            }
        }
        if let Some(d) = &f.disturbances {
            for (k, p) in d.pushes.iter().enumerate() {
                if p.at_s >= f.duration_s {
                    return Err(self.invalid(
                        format!("disturbances.pushes[{k}].at_s"),
                        check::num(p.at_s),
                        format!("inside the run [0, duration_s = {})", f.duration_s),
                    ));
                }
                if p.at_s + p.duration_s > f.duration_s {
                    return Err(self.invalid(
                        format!("disturbances.pushes[{k}].duration_s"),
                        check::num(p.duration_s),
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

    fn validate_payloads(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        for (k, p) in f.payloads.iter().enumerate() {
            validate_payload(k, p).map_err(|e| self.refuse(e))?;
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
                check::magnitude_at_most(
                    &format!("events[{k}].arrival_velocity_in_body_mps[{i}]"),
                    v,
                    MAX_ARRIVAL_SPEED_MPS,
                    "m/s",
                )
                .map_err(|e| self.refuse(e))?;
            }
            if !(ev.attach_s >= 0.0 && ev.attach_s < f.duration_s) {
                return Err(self.invalid(
                    format!("events[{k}].attach_s"),
                    check::num(ev.attach_s),
                    format!("inside the run [0, duration_s = {})", f.duration_s),
                ));
            }
            if let Some(d) = ev.detach_s {
                if d <= ev.attach_s {
                    return Err(self.invalid(
                        format!("events[{k}].detach_s"),
                        check::num(d),
                        format!("later than events[{k}].attach_s = {}", ev.attach_s),
                    ));
                }
                // Events act at the first physics step at or after their time: the
                // payload must be on for at least one step.
                let step = |t: f64| (t / f.timing.physics_dt_s - 1e-9).ceil();
                if step(d) <= step(ev.attach_s) {
                    return Err(self.invalid(
                        format!("events[{k}].detach_s"),
                        check::num(d),
                        format!(
                            "at least one physics step (timing.physics_dt_s = {}) after events[{k}].attach_s = {}",
                            f.timing.physics_dt_s, ev.attach_s
                        ),
                    ));
                }
                if d > f.duration_s {
                    return Err(self.invalid(
                        format!("events[{k}].detach_s"),
                        check::num(d),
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
                        check::num(ev.attach_s),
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

    /// The table, the free payloads (names plain and unique among all payloads) and the
    /// releases (a free payload's name, inside the run).
    fn validate_contacts(&self) -> Result<(), ScenarioError> {
        let f = &self.file;
        let r = |e: ConfigError| self.refuse(e);
        if let Some(t) = &f.table {
            t.validate().map_err(r)?;
        }
        for (k, p) in f.free_payloads.iter().enumerate() {
            p.validate(k).map_err(r)?;
            let taken = f.payloads.iter().any(|q| q.name == p.name)
                || f.free_payloads[..k].iter().any(|q| q.name == p.name);
            if !is_plain_name(&p.name) || taken || p.name == crate::contact::SLIDER_NAME {
                return Err(self.invalid(
                    format!("free_payloads[{k}].name"),
                    format!("{:?}", p.name),
                    "a plain name (letters, digits, - _ . ; not `none` or `slider`), unique among [[payloads]] and [[free_payloads]]",
                ));
            }
        }
        for (k, ev) in f.releases.iter().enumerate() {
            if !f.free_payloads.iter().any(|p| p.name == ev.payload) {
                let names: Vec<&str> = f.free_payloads.iter().map(|p| p.name.as_str()).collect();
                return Err(self.invalid(
                    format!("releases[{k}].payload"),
                    format!("{:?}", ev.payload),
                    format!("one of the declared free payloads {names:?}"),
                ));
            }
            ev.validate(k, f.duration_s).map_err(r)?;
        }
        Ok(())
    }

    /// Whether the run has contacts to log: a `[table]` or `[[free_payloads]]` (then
    /// the run directory gets `events.csv` and `metrics.json` a `contacts` object).
    pub fn has_contacts(&self) -> bool {
        self.file.table.is_some() || !self.file.free_payloads.is_empty()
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
                    check::num(f.initial.pose[i]),
                    format!(
                        "such that the initial error |e_{}(0)| = {:.6} is inside its initial bound bounds.rho0[{i}] = {} (Eq. 6a; otherwise the BLF is infeasible)",
                        names[i], e.e[i].abs(), f.bounds.rho0[i]
                    ),
                ));
            }
            if e.ed[i].abs() >= f.bounds.rho0_d[i] {
                return Err(self.invalid(
                    format!("initial.velocity[{i}]"),
                    check::num(f.initial.velocity[i]),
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
        let mut platform_table: toml::Table =
            toml::from_str(&platform_text).expect("platform serialises");
        if let Some(d) = &self.docking {
            platform_table.insert("docking".into(), toml::Value::Table(d.to_toml()));
        }
        table.insert("platform".into(), toml::Value::Table(platform_table));
        table.insert(
            "controller".into(),
            toml::Value::String(self.file.controller.as_str().into()),
        );
        toml::to_string(&table).expect("a table serialises")
    }
}

/// The `[platform.docking]` table of an inline platform, parsed and checked.
fn inline_docking(table: &toml::Value, shown: &str) -> Result<Option<DockingSpec>, ScenarioError> {
    let Some(d) = table.get("platform").and_then(|p| p.get("docking")) else {
        return Ok(None);
    };
    let d: DockingSpec =
        d.clone()
            .try_into()
            .map_err(|e: toml::de::Error| ScenarioError::Parse {
                path: shown.into(),
                reason: format!("in the inline [platform.docking] table: {}", e.message()),
            })?;
    d.validate().map_err(|e| ScenarioError::Invalid {
        path: shown.into(),
        error: e.under("platform"),
    })?;
    Ok(Some(d))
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
            error: ConfigError::number(key, *x, "a finite number"),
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
