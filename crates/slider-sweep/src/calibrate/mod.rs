//! `slider-twin calibrate`: the tuning protocol every controller goes through and the fit
//! of the platform's unknowns to the paper's Table 2, both written in
//! `assets/report/calibration.toml` (`[tuning]`, `[platform_fit]`).
//!
//! The protocol, in order, each step with the one search of [`search`](mod@search):
//! 1. **Tune (round 1).** For each controller, its free parameters minimise the tuning
//!    objective ([`objective::tuning_cost`]) averaged over the *training* scenarios only
//!    (the holding runs), on the platform with the fit's parameters at their `start`
//!    values. The evaluation scenarios (tracking) are never run by the search.
//! 2. **Fit the platform.** The parameters shared by every controller (disturbances,
//!    PWM, measurement chain) minimise the RMS log ratio between the twin's and the
//!    paper's 36 Table 2 numbers ([`objective::table2_residual`]), the BLF at its round-1
//!    values (Table 2 is the BLF's); discrete values (`[[platform_fit.grid]]`) are an
//!    outer grid, one Nelder-Mead per combination.
//! 3. **Tune (round 2)** on the fitted platform, as in step 1. These are the values the
//!    shipped scenarios carry.
//! 4. **Predict** the evaluation scenarios with every controller: Table 3 twin against
//!    paper, with the ratio.
//!
//! Output: a [`CalibrationResult`], written as TOML by the CLI. A search that stops at its
//! iteration cap says so (`converged = false`) with its best point and cost.

pub mod apply;
pub mod config;
pub mod objective;
pub mod search;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use crate::calibrate::config::DeriveError;
use crate::calibrate::config::{read_table, scenario_with, tidy};
use crate::spec::{KeyPath, inline_toml};
use objective::{ObjectiveWeights, ResidualEntry, table2_residual, tuning_cost};
use search::{LogRange, SearchOptions, SearchResult, search};
use slider_core::control::ControllerKind;
use slider_core::metrics::Metrics;
use slider_core::scenario::Scenario;

/// One searched parameter: a positive value written to every key in `keys`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ParamSpec {
    /// Dotted keys into the scenario (as in sweeps); all get the same value.
    pub keys: Vec<String>,
    /// Lower end of the searched range, positive (the key's unit).
    pub lo: f64,
    /// Upper end of the searched range (the key's unit).
    pub hi: f64,
    /// Value used before the fit has chosen one (platform parameters only).
    #[serde(default)]
    pub start: Option<f64>,
}

/// A controller and its free parameters.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TunedController {
    /// The controller.
    pub controller: ControllerKind,
    /// Its free parameters, searched together.
    pub parameters: Vec<ParamSpec>,
}

/// `[tuning]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TuningSpec {
    /// Scenario files the search runs (relative to the calibration file).
    pub training: Vec<String>,
    /// Scenario files the search never runs: the prediction.
    pub evaluation: Vec<String>,
    /// `[tuning.objective]`: the weights of the tuning cost.
    pub objective: ObjectiveWeights,
    /// `[tuning.search]`: how the search runs.
    pub search: SearchOptions,
    /// The controllers tuned, each with its parameters.
    pub controllers: Vec<TunedController>,
    /// Seeds each training scenario runs with (the objective is the mean over scenarios
    /// and seeds); empty: each scenario's own `seed`.
    #[serde(default)]
    pub seeds: Vec<u64>,
}

/// One discrete platform value tried as an outer grid.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Dotted key into the scenario.
    pub key: String,
    /// The values tried.
    pub values: Vec<toml::Value>,
    /// Value used before the fit has chosen one.
    pub start: toml::Value,
}

/// One Table 2 row and the scenario that reproduces it.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FitScenario {
    /// Scenario file (relative to the calibration file).
    pub scenario: String,
    /// The paper's load label, as in [`slider_core::paper::TABLE2`].
    pub table2_row: String,
}

/// `[platform_fit]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FitSpec {
    /// The Table 2 rows and their scenarios.
    pub scenarios: Vec<FitScenario>,
    /// Fixed values written before the parameters (for example the tables the parameters
    /// live in).
    #[serde(default)]
    pub set: toml::Table,
    /// The continuous parameters fitted.
    pub parameters: Vec<ParamSpec>,
    /// The discrete parameters, an outer grid.
    #[serde(default)]
    pub grid: Vec<GridSpec>,
    /// How each search runs.
    pub search: SearchOptions,
    /// Seeds each fit scenario runs with (the residual pools every seed's 12 numbers);
    /// empty: each scenario's own `seed`.
    #[serde(default)]
    pub seeds: Vec<u64>,
}

/// The two sections of the calibration file this module reads.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ProtocolText {
    /// `[tuning]`.
    pub tuning: TuningSpec,
    /// `[platform_fit]`.
    pub platform_fit: FitSpec,
}

/// What is wrong with the protocol or its scenarios.
#[derive(Debug, thiserror::Error)]
#[error("calibration {path}: {message}")]
pub struct ProtocolError {
    /// The calibration file.
    pub path: String,
    /// What is wrong, naming the key or the scenario.
    pub message: String,
}

/// A loaded scenario file (its TOML table, kept to apply overrides).
#[derive(Debug, Clone)]
struct Base {
    path: PathBuf,
    table: toml::Table,
}

impl Base {
    fn load(path: &Path) -> Result<Self, DeriveError> {
        let table = read_table(path)?;
        let s = Scenario::load(path)?;
        slider_sim::sim::check(&s)?;
        Ok(Base {
            path: path.to_path_buf(),
            table,
        })
    }
    fn with(&self, sets: &[(KeyPath, toml::Value)]) -> Result<Scenario, DeriveError> {
        scenario_with(&self.table, &self.path, sets)
    }
}

/// Overrides: dotted key and value, applied in order.
pub type Sets = Vec<(KeyPath, toml::Value)>;

fn param_sets(params: &[ParamSpec], x: &[f64]) -> Result<Sets, DeriveError> {
    let mut out = Vec::new();
    for (p, &v) in params.iter().zip(x) {
        for k in &p.keys {
            out.push((KeyPath::parse(k)?, toml::Value::Float(v)));
        }
    }
    Ok(out)
}

/// The loaded protocol.
#[derive(Debug, Clone)]
pub struct Protocol {
    /// The calibration file.
    pub path: PathBuf,
    /// Its `[tuning]` and `[platform_fit]`.
    pub text: ProtocolText,
    training: Vec<Base>,
    evaluation: Vec<Base>,
    fit: Vec<(Base, slider_core::paper::HoldingRow)>,
    fixed: Sets,
}

impl Protocol {
    /// Reads `[tuning]` and `[platform_fit]` of a calibration file and loads their
    /// scenarios; every error names the key or file.
    pub fn load(path: &Path) -> Result<Self, ProtocolError> {
        let fail = |message: String| ProtocolError {
            path: path.display().to_string(),
            message,
        };
        let raw = std::fs::read_to_string(path).map_err(|e| fail(format!("cannot read: {e}")))?;
        let table: toml::Table = toml::from_str(&raw).map_err(|e| fail(e.to_string()))?;
        let pick = |k: &str| -> Result<toml::Value, ProtocolError> {
            table
                .get(k)
                .cloned()
                .ok_or_else(|| fail(format!("no `[{k}]` section")))
        };
        let text = ProtocolText {
            tuning: pick("tuning")?
                .try_into()
                .map_err(|e: toml::de::Error| fail(format!("[tuning]: {}", e.message())))?,
            platform_fit: pick("platform_fit")?
                .try_into()
                .map_err(|e: toml::de::Error| fail(format!("[platform_fit]: {}", e.message())))?,
        };
        text.tuning
            .objective
            .validate()
            .map_err(|e| fail(e.to_string()))?;
        text.tuning
            .search
            .validate()
            .map_err(|e| fail(format!("[tuning.search]: {e}")))?;
        text.platform_fit
            .search
            .validate()
            .map_err(|e| fail(format!("[platform_fit.search]: {e}")))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let load_all = |files: &[String], what: &str| -> Result<Vec<Base>, ProtocolError> {
            files
                .iter()
                .enumerate()
                .map(|(i, f)| {
                    Base::load(&tidy(&base.join(f))).map_err(|e| fail(format!("{what}[{i}]: {e}")))
                })
                .collect()
        };
        let training = load_all(&text.tuning.training, "tuning.training")?;
        let evaluation = load_all(&text.tuning.evaluation, "tuning.evaluation")?;
        if training.is_empty() {
            return Err(fail("tuning.training: at least one scenario".into()));
        }
        for t in &text.tuning.evaluation {
            if text.tuning.training.contains(t) {
                return Err(fail(format!(
                    "tuning.evaluation: {t:?} is also a training scenario; the evaluation must be held out"
                )));
            }
        }
        let check_params = |ps: &[ParamSpec], what: &str| -> Result<(), ProtocolError> {
            for (i, p) in ps.iter().enumerate() {
                if p.keys.is_empty() {
                    return Err(fail(format!("{what}[{i}].keys: at least one key")));
                }
                for k in &p.keys {
                    KeyPath::parse(k).map_err(|e| fail(format!("{what}[{i}].keys: {e}")))?;
                }
                if !(p.lo.is_finite() && p.lo > 0.0 && p.hi.is_finite() && p.hi >= p.lo) {
                    return Err(fail(format!(
                        "{what}[{i}]: lo = {} and hi = {} must be finite with 0 < lo <= hi (searched in log10)",
                        p.lo, p.hi
                    )));
                }
                if let Some(s) = p.start
                    && !(s >= p.lo && s <= p.hi)
                {
                    return Err(fail(format!(
                        "{what}[{i}].start = {s} must lie in [lo, hi]"
                    )));
                }
            }
            Ok(())
        };
        for (c, tc) in text.tuning.controllers.iter().enumerate() {
            check_params(
                &tc.parameters,
                &format!("tuning.controllers[{c}].parameters"),
            )?;
        }
        check_params(&text.platform_fit.parameters, "platform_fit.parameters")?;
        for (i, p) in text.platform_fit.parameters.iter().enumerate() {
            if p.start.is_none() {
                return Err(fail(format!(
                    "platform_fit.parameters[{i}]: needs a `start`"
                )));
            }
        }
        let mut fit = Vec::new();
        for (i, fs) in text.platform_fit.scenarios.iter().enumerate() {
            let row = slider_core::paper::TABLE2
                .iter()
                .find(|r| r.load == fs.table2_row)
                .copied()
                .ok_or_else(|| {
                    fail(format!(
                        "platform_fit.scenarios[{i}].table2_row = {:?}: must be one of \"no load\", \"0.7 kg\", \"5.0 kg\"",
                        fs.table2_row
                    ))
                })?;
            let b = Base::load(&tidy(&base.join(&fs.scenario)))
                .map_err(|e| fail(format!("platform_fit.scenarios[{i}]: {e}")))?;
            fit.push((b, row));
        }
        let mut fixed = Vec::new();
        for (k, v) in &text.platform_fit.set {
            fixed.push((
                KeyPath::parse(k).map_err(|e| fail(format!("platform_fit.set: {e}")))?,
                v.clone(),
            ));
        }
        for (i, g) in text.platform_fit.grid.iter().enumerate() {
            KeyPath::parse(&g.key).map_err(|e| fail(format!("platform_fit.grid[{i}].key: {e}")))?;
            if g.values.is_empty() || !g.values.contains(&g.start) {
                return Err(fail(format!(
                    "platform_fit.grid[{i}]: `values` must be non-empty and contain `start` = {}",
                    inline_toml(&g.start)
                )));
            }
        }
        Ok(Protocol {
            path: path.to_path_buf(),
            text,
            training,
            evaluation,
            fit,
            fixed,
        })
    }

    /// The platform overrides for a fit point: fixed sets, grid values, parameters.
    fn platform_sets(&self, grid: &[toml::Value], x: &[f64]) -> Result<Sets, DeriveError> {
        let mut s = self.fixed.clone();
        for (g, v) in self.text.platform_fit.grid.iter().zip(grid) {
            s.push((KeyPath::parse(&g.key)?, v.clone()));
        }
        s.extend(param_sets(&self.text.platform_fit.parameters, x)?);
        Ok(s)
    }

    fn start_platform(&self) -> (Vec<toml::Value>, Vec<f64>) {
        let grid = self
            .text
            .platform_fit
            .grid
            .iter()
            .map(|g| g.start.clone())
            .collect();
        let x = self
            .text
            .platform_fit
            .parameters
            .iter()
            .map(|p| p.start.expect("checked at load"))
            .collect();
        (grid, x)
    }
}

/// Counts runs for a progress display.
pub struct Progress<'a> {
    runs: AtomicUsize,
    on_run: &'a (dyn Fn(usize) + Sync),
}

impl<'a> Progress<'a> {
    /// A counter at zero that calls `on_run` with the new count after each run.
    pub fn new(on_run: &'a (dyn Fn(usize) + Sync)) -> Self {
        Progress {
            runs: AtomicUsize::new(0),
            on_run,
        }
    }
    fn tick(&self) {
        let n = self.runs.fetch_add(1, Ordering::Relaxed) + 1;
        (self.on_run)(n);
    }
    /// Runs counted so far.
    pub fn runs(&self) -> usize {
        self.runs.load(Ordering::Relaxed)
    }
}

fn run_one(
    base: &Base,
    sets: &[(KeyPath, toml::Value)],
    kind: ControllerKind,
    p: &Progress,
) -> Result<Metrics, DeriveError> {
    run_scenario(base, sets, kind, p).map(|(m, _)| m)
}

/// A run and the scenario's steady-state bounds `[x, y, theta, vx, vy, omega]`.
fn run_scenario(
    base: &Base,
    sets: &[(KeyPath, toml::Value)],
    kind: ControllerKind,
    p: &Progress,
) -> Result<(Metrics, [f64; 6]), DeriveError> {
    let s = base.with(sets)?;
    let s = slider_sim::run::with_controller(&s, kind);
    let b = &s.file.bounds;
    let rho = [
        b.rho_ss[0],
        b.rho_ss[1],
        b.rho_ss[2],
        b.rho_ss_d[0],
        b.rho_ss_d[1],
        b.rho_ss_d[2],
    ];
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        slider_sim::run::run(&s, |_, _| {})
    }));
    p.tick();
    match r {
        Ok(Ok(r)) => Ok((r.metrics, rho)),
        Ok(Err(e)) => Err(e.into()),
        Err(_) => Err(DeriveError::Panic),
    }
}

/// One controller's tuning.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuningOutcome {
    /// The controller tuned.
    pub controller: ControllerKind,
    /// The values, in parameter order, and the keys they go to.
    pub values: Vec<f64>,
    /// Per parameter, the keys its value is written to.
    pub keys: Vec<Vec<String>>,
    /// The tuning cost at `values`.
    pub cost: f64,
    /// Cost evaluations, grid included.
    pub evaluations: usize,
    /// Nelder-Mead iterations.
    pub iterations: u64,
    /// Nelder-Mead met its tolerance before its iteration cap.
    pub converged: bool,
    /// Every grid point: values and cost.
    pub grid: Vec<(Vec<f64>, f64)>,
}

/// The platform fit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FitOutcome {
    /// The chosen discrete values, in `[[platform_fit.grid]]` order.
    pub grid_values: Vec<toml::Value>,
    /// The fitted continuous values, in `parameters` order.
    pub values: Vec<f64>,
    /// The Table 2 residual at the fitted point.
    pub residual: f64,
    /// Residual evaluations over all combinations.
    pub evaluations: usize,
    /// The chosen combination's Nelder-Mead converged.
    pub converged: bool,
    /// Each grid combination's best residual and whether its Nelder-Mead converged.
    pub combinations: Vec<(Vec<toml::Value>, Vec<f64>, f64, bool)>,
    /// The 36 numbers at the fitted point.
    pub entries: Vec<ResidualEntry>,
    /// The residual at the start values, for comparison.
    pub start_residual: f64,
}

/// A prediction of one evaluation scenario with one controller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Prediction {
    /// The evaluation scenario's path.
    pub scenario: String,
    /// The controller.
    pub controller: ControllerKind,
    /// The run's metrics; `None` when it failed.
    pub metrics: Option<Metrics>,
    /// Why it failed.
    pub error: Option<String>,
}

/// Everything the protocol produced.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationResult {
    /// Round 1: each controller tuned on the start platform.
    pub round1: Vec<TuningOutcome>,
    /// The platform fit to Table 2.
    pub fit: FitOutcome,
    /// Round 2: each controller tuned on the fitted platform.
    pub round2: Vec<TuningOutcome>,
    /// Every evaluation scenario with every controller.
    pub predictions: Vec<Prediction>,
    /// Runs made in all.
    pub runs: usize,
}

impl CalibrationResult {
    /// Every search converged.
    pub fn converged(&self) -> bool {
        self.round1.iter().chain(&self.round2).all(|t| t.converged) && self.fit.converged
    }

    /// The overrides the shipped scenarios must carry: the fitted platform, then every
    /// controller's round-2 values.
    pub fn final_sets(&self, p: &Protocol) -> Result<Sets, DeriveError> {
        final_sets_of(p, &self.fit, &self.round2)
    }
}

/// The fitted platform's overrides, then every controller's values of `tuned`.
fn final_sets_of(
    p: &Protocol,
    fit: &FitOutcome,
    tuned: &[TuningOutcome],
) -> Result<Sets, DeriveError> {
    let mut s = p.platform_sets(&fit.grid_values, &fit.values)?;
    for (tc, t) in p.text.tuning.controllers.iter().zip(tuned) {
        s.extend(param_sets(&tc.parameters, &t.values)?);
    }
    Ok(s)
}

fn tune(
    p: &Protocol,
    platform: &Sets,
    progress: &Progress,
) -> Result<Vec<TuningOutcome>, DeriveError> {
    let w = &p.text.tuning.objective;
    let mut out = Vec::new();
    for tc in &p.text.tuning.controllers {
        let ranges: Vec<LogRange> = tc
            .parameters
            .iter()
            .map(|q| LogRange { lo: q.lo, hi: q.hi })
            .collect();
        let cost = |x: &[f64]| -> f64 {
            let mut sets = platform.clone();
            match param_sets(&tc.parameters, x) {
                Ok(s) => sets.extend(s),
                Err(_) => return f64::NAN,
            }
            let jobs = with_seeds(&p.training, &p.text.tuning.seeds);
            let costs: Vec<f64> = jobs
                .par_iter()
                .map(|(b, seed)| {
                    let mut sets = sets.clone();
                    if let Some(seed) = seed {
                        sets.push((KeyPath::parse("seed").expect("a key"), seed_value(*seed)));
                    }
                    match run_scenario(b, &sets, tc.controller, progress) {
                        Ok((m, rho)) => tuning_cost(&m, &rho, w),
                        Err(_) => f64::NAN,
                    }
                })
                .collect();
            costs.iter().sum::<f64>() / costs.len() as f64
        };
        let r: SearchResult = search(&ranges, &p.text.tuning.search, &cost)?;
        out.push(TuningOutcome {
            controller: tc.controller,
            values: r.best.x.clone(),
            keys: tc.parameters.iter().map(|q| q.keys.clone()).collect(),
            cost: r.best.cost,
            evaluations: r.evaluations,
            iterations: r.iterations,
            converged: r.converged,
            grid: r.grid.into_iter().map(|g| (g.x, g.cost)).collect(),
        });
    }
    Ok(out)
}

fn blf_sets(p: &Protocol, tuned: &[TuningOutcome]) -> Result<Sets, DeriveError> {
    let mut s = Vec::new();
    for (tc, t) in p.text.tuning.controllers.iter().zip(tuned) {
        if tc.controller == ControllerKind::Blf {
            s.extend(param_sets(&tc.parameters, &t.values)?);
        }
    }
    Ok(s)
}

/// The Table 2 residual of the BLF on a platform (sets applied after `blf`).
fn fit_residual(
    p: &Protocol,
    platform: &Sets,
    blf: &Sets,
    progress: &Progress,
) -> (f64, Vec<ResidualEntry>) {
    let mut sets = platform.clone();
    sets.extend(blf.iter().cloned());
    let seeds: Vec<Option<u64>> = if p.text.platform_fit.seeds.is_empty() {
        vec![None]
    } else {
        p.text.platform_fit.seeds.iter().map(|s| Some(*s)).collect()
    };
    let jobs: Vec<(&Base, slider_core::paper::HoldingRow, Option<u64>)> = p
        .fit
        .iter()
        .flat_map(|(b, row)| seeds.iter().map(move |s| (b, *row, *s)))
        .collect();
    let runs: Vec<(slider_core::paper::HoldingRow, Option<Metrics>)> = jobs
        .par_iter()
        .map(|(b, row, seed)| {
            let mut sets = sets.clone();
            if let Some(seed) = seed {
                sets.push((KeyPath::parse("seed").expect("a key"), seed_value(*seed)));
            }
            (*row, run_one(b, &sets, ControllerKind::Blf, progress).ok())
        })
        .collect();
    let (r, entries) = table2_residual(&runs);
    (r, mean_entries(&entries))
}

/// Entries of the same load and quantity averaged (over seeds), in first-seen order; a
/// missing twin value makes the mean missing.
fn mean_entries(entries: &[ResidualEntry]) -> Vec<ResidualEntry> {
    let mut out: Vec<(ResidualEntry, usize)> = Vec::new();
    for e in entries {
        match out
            .iter_mut()
            .find(|(o, _)| o.load == e.load && o.quantity == e.quantity)
        {
            Some((o, n)) => {
                o.twin = o.twin.zip(e.twin).map(|(a, b)| a + b);
                *n += 1;
            }
            None => out.push((e.clone(), 1)),
        }
    }
    out.into_iter()
        .map(|(mut e, n)| {
            e.twin = e.twin.map(|t| t / n as f64);
            e
        })
        .collect()
}

/// Each scenario with each seed (`None`: its own seed).
fn with_seeds<'a>(bases: &'a [Base], seeds: &[u64]) -> Vec<(&'a Base, Option<u64>)> {
    if seeds.is_empty() {
        bases.iter().map(|b| (b, None)).collect()
    } else {
        bases
            .iter()
            .flat_map(|b| seeds.iter().map(move |s| (b, Some(*s))))
            .collect()
    }
}

fn seed_value(seed: u64) -> toml::Value {
    // Scenario seeds are TOML integers; sweeps keep them below 2^63 likewise.
    toml::Value::Integer((seed & (i64::MAX as u64)) as i64)
}

fn cartesian(values: &[Vec<toml::Value>]) -> Vec<Vec<toml::Value>> {
    let mut out = vec![Vec::new()];
    for axis in values {
        let mut next = Vec::new();
        for prefix in &out {
            for v in axis {
                let mut c = prefix.clone();
                c.push(v.clone());
                next.push(c);
            }
        }
        out = next;
    }
    out
}

/// Runs the whole protocol (module doc).
pub fn calibrate(p: &Protocol, progress: &Progress) -> Result<CalibrationResult, DeriveError> {
    let (g0, x0) = p.start_platform();
    let start = p.platform_sets(&g0, &x0)?;
    let round1 = tune(p, &start, progress)?;
    let blf = blf_sets(p, &round1)?;
    let (start_residual, _) = fit_residual(p, &start, &blf, progress);
    let fs = &p.text.platform_fit;
    let ranges: Vec<LogRange> = fs
        .parameters
        .iter()
        .map(|q| LogRange { lo: q.lo, hi: q.hi })
        .collect();
    let combos = cartesian(&fs.grid.iter().map(|g| g.values.clone()).collect::<Vec<_>>());
    let results: Vec<Result<(Vec<toml::Value>, SearchResult), DeriveError>> = combos
        .par_iter()
        .map(|combo| {
            let cost = |x: &[f64]| -> f64 {
                match p.platform_sets(combo, x) {
                    Ok(s) => fit_residual(p, &s, &blf, progress).0,
                    Err(_) => f64::NAN,
                }
            };
            search(&ranges, &fs.search, &cost)
                .map(|r| (combo.clone(), r))
                .map_err(DeriveError::from)
        })
        .collect();
    let mut combinations = Vec::new();
    let mut best: Option<(Vec<toml::Value>, SearchResult)> = None;
    let mut evaluations = 0;
    for r in results {
        let (combo, sr) = r?;
        evaluations += sr.evaluations;
        combinations.push((combo.clone(), sr.best.x.clone(), sr.best.cost, sr.converged));
        if best
            .as_ref()
            .is_none_or(|(_, b)| sr.best.cost < b.best.cost)
        {
            best = Some((combo, sr));
        }
    }
    let (grid_values, sr) = best.ok_or(DeriveError::NoGridCombination)?;
    let fitted = p.platform_sets(&grid_values, &sr.best.x)?;
    let (residual, entries) = fit_residual(p, &fitted, &blf, progress);
    let fit = FitOutcome {
        grid_values,
        values: sr.best.x.clone(),
        residual,
        evaluations,
        converged: sr.converged,
        combinations,
        entries,
        start_residual,
    };
    let round2 = tune(p, &fitted, progress)?;
    let final_sets = final_sets_of(p, &fit, &round2)?;
    let mut jobs = Vec::new();
    for b in &p.evaluation {
        for tc in &p.text.tuning.controllers {
            jobs.push((b, tc.controller));
        }
    }
    let predictions = jobs
        .par_iter()
        .map(|(b, kind)| {
            let r = run_one(b, &final_sets, *kind, progress);
            Prediction {
                scenario: b.path.display().to_string(),
                controller: *kind,
                error: r.as_ref().err().map(|e| e.to_string()),
                metrics: r.ok(),
            }
        })
        .collect();
    Ok(CalibrationResult {
        round1,
        fit,
        round2,
        predictions,
        runs: progress.runs(),
    })
}

impl Protocol {
    /// Every scenario file the protocol names (training, evaluation, fit), once each.
    pub fn scenario_files(&self) -> Vec<PathBuf> {
        let mut v: Vec<PathBuf> = Vec::new();
        for b in self
            .training
            .iter()
            .chain(&self.evaluation)
            .chain(self.fit.iter().map(|(b, _)| b))
        {
            if !v.contains(&b.path) {
                v.push(b.path.clone());
            }
        }
        v
    }

    /// About how many runs [`calibrate`] makes (grids in full, Nelder-Mead at its cap), for
    /// a progress bar.
    pub fn estimated_runs(&self) -> usize {
        let t = &self.text.tuning;
        let grid_of = |ps: &[ParamSpec], o: &SearchOptions| -> usize {
            ps.iter()
                .map(|q| {
                    search::log_grid(&LogRange { lo: q.lo, hi: q.hi }, o.grid_per_decade).len()
                })
                .product::<usize>()
                + (o.max_iterations as usize) * 2
        };
        let tune: usize = t
            .controllers
            .iter()
            .map(|c| grid_of(&c.parameters, &t.search) * self.training.len() * t.seeds.len().max(1))
            .sum();
        let f = &self.text.platform_fit;
        let combos: usize = f.grid.iter().map(|g| g.values.len()).product();
        let fit =
            combos * grid_of(&f.parameters, &f.search) * self.fit.len() * f.seeds.len().max(1);
        2 * tune + fit + self.evaluation.len() * t.controllers.len()
    }
}

fn sets_json(sets: &Sets) -> serde_json::Value {
    serde_json::Value::Array(
        sets.iter()
            .map(|(k, v)| serde_json::json!([k.text, v]))
            .collect(),
    )
}

/// The result as JSON: the protocol's outcome, and `final_sets`, the overrides the
/// shipped scenarios carry (checked by a test).
pub fn result_json(p: &Protocol, r: &CalibrationResult) -> Result<String, DeriveError> {
    let v = serde_json::json!({
        "protocol": p.text.tuning,
        "platform_fit": p.text.platform_fit,
        "converged": r.converged(),
        "runs": r.runs,
        "round1": r.round1,
        "fit": r.fit,
        "round2": r.round2,
        "predictions": r.predictions,
        "final_sets": sets_json(&r.final_sets(p)?),
    });
    Ok(serde_json::to_string_pretty(&v)?)
}

fn fmt_values(keys: &[Vec<String>], values: &[f64]) -> String {
    keys.iter()
        .zip(values)
        .map(|(k, v)| format!("{} = {v:.4e}", k.join(", ")))
        .collect::<Vec<_>>()
        .join("; ")
}

/// A short text of the outcome for the terminal.
pub fn summary_text(p: &Protocol, r: &CalibrationResult) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for (round, ts) in [("round 1", &r.round1), ("round 2", &r.round2)] {
        for t in ts {
            let _ = writeln!(
                s,
                "tuning {round} {:<4} {}  J = {:.4}  ({} evaluations{})",
                t.controller.as_str(),
                fmt_values(&t.keys, &t.values),
                t.cost,
                t.evaluations,
                if t.converged { "" } else { ", NOT converged" }
            );
        }
    }
    let f = &r.fit;
    let keys: Vec<Vec<String>> = p
        .text
        .platform_fit
        .parameters
        .iter()
        .map(|q| q.keys.clone())
        .collect();
    let grid: Vec<String> = p
        .text
        .platform_fit
        .grid
        .iter()
        .zip(&f.grid_values)
        .map(|(g, v)| format!("{} = {}", g.key, inline_toml(v)))
        .collect();
    let _ = writeln!(
        s,
        "platform fit: {}; {}\n  Table 2 residual (RMS of ln twin/paper) {:.4} (at the start values {:.4}), {} evaluations{}",
        grid.join(", "),
        fmt_values(&keys, &f.values),
        f.residual,
        f.start_residual,
        f.evaluations,
        if f.converged { "" } else { ", NOT converged" }
    );
    for pr in &r.predictions {
        match &pr.metrics {
            Some(m) => {
                let _ = writeln!(
                    s,
                    "prediction {} {:<4} RMS x {:.4} y {:.4} theta {:.4}  delta-V {:.2} m/s  violation ticks {}",
                    pr.scenario,
                    pr.controller.as_str(),
                    m.rms.x,
                    m.rms.y,
                    m.rms.theta,
                    m.delta_v_mps,
                    m.violations.ticks
                );
            }
            None => {
                let _ = writeln!(
                    s,
                    "prediction {} {}: failed: {}",
                    pr.scenario,
                    pr.controller.as_str(),
                    pr.error.as_deref().unwrap_or("")
                );
            }
        }
    }
    s
}
