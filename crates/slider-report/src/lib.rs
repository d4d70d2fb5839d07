//! `slider-twin report`: runs scenarios with every controller and writes a self-contained
//! report of the paper's experiments (`report.md`, `report.html`), with Table 2 (position
//! holding) and Table 3 (tracking) next to the paper's numbers ([`slider_core::paper`]), the
//! shape criteria, per-run metrics (RMS, peaks, delta-V, violations per state,
//! allocation saturation), the figures of the paper (PNG and SVG), the conclusions, the
//! tuning protocol and platform fit, Table 3 as a prediction, ablations and free-parameter
//! sweeps ([`fidelity`]), the calibration with its sensitivity table and the remedy
//! demonstrations (from `calibration.toml`, see [`calibration`]), every run's parameters
//! and the software versions.
//!
//! Inputs: scenario files, an output directory, optionally a calibration file. Outputs,
//! in the directory:
//!
//! - `runs/<scenario>/<controller>/` (`log.csv`, `metrics.json`, `scenario.toml`), one
//!   per scenario and controller, as `slider-twin run` writes them;
//! - `figures/<scenario>/<figure>.png|.svg|.axes.json` (the axes file gives each panel's
//!   data-to-pixel transform) and `figures/<scenario>/overview.png` (the renderer's);
//! - `tables/<table>.csv`: every table of the report as CSV;
//! - `sensitivity/<parameter>-x<factor>/<controller>.json` (metrics of each perturbed
//!   run), `demos/<name>/{off,on}/` (run directories);
//! - `report.md` (figures linked) and `report.html` (figures embedded).
//!
//! The numbers in the tables are the runs' metrics (`metrics.json` holds the same f64
//! values), formatted with fixed decimals. Runs go in parallel (rayon) and each is
//! deterministic, so the report is the same for the same inputs and commit. A run that
//! fails, a perturbed scenario that is refused, a figure or the overview that cannot be
//! drawn appear in the report as a message, not as a failure of the command.

#![warn(missing_docs)]
// Numeric code indexes parallel fixed-size arrays; index loops say that more plainly.
#![allow(clippy::needless_range_loop)]

pub use slider_sweep::calibrate::config as calibration;
pub mod fidelity;
pub mod figures;
/// The document writer and the figure style, shared with the sweeps ([`slider_doc`]).
pub use slider_doc::{doc, plot};
pub mod versions;

use std::collections::BTreeMap;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use rayon::prelude::*;

use calibration::{Calibration, DeriveError, ScaleError, scaled, scenario_with};
use doc::{Block, Doc};
use figures::{RunView, controller_label};
use slider_core::control::ControllerKind;
use slider_core::log::{LogRecord, read_log};
use slider_core::metrics::{Metrics, PerState};
use slider_core::paper::{self, Criterion};
use slider_core::scenario::edit::inline_toml;
use slider_core::scenario::{PlatformSource, ReferenceSpec, Scenario};

/// Where the calibration file comes from.
#[derive(Debug, Clone)]
pub enum CalibrationSource {
    /// The default path: when it is missing the report says so and goes on.
    Default(PathBuf),
    /// Given on the command line: it must exist.
    Given(PathBuf),
    /// No calibration sections.
    Skip,
}

/// What to report.
#[derive(Debug, Clone)]
pub struct ReportConfig {
    /// The scenario files to run (names must differ: runs go to `runs/<name>/`).
    pub scenarios: Vec<PathBuf>,
    /// The output directory.
    pub out: PathBuf,
    /// Where the calibration sections come from, or none.
    pub calibration: CalibrationSource,
    /// Run the sensitivity table (each calibrated parameter halved and doubled).
    pub sensitivity: bool,
    /// Run the ablations and sweeps and write the conclusions ([`fidelity`]).
    pub fidelity: bool,
}

/// The default calibration file.
pub const DEFAULT_CALIBRATION: &str = "assets/report/calibration.toml";
/// The default scenario directory (every `*.toml` in it).
pub const DEFAULT_SCENARIOS: &str = "assets/scenarios";

/// Why no report was written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A scenario file is refused.
    #[error(transparent)]
    Scenario(#[from] slider_core::scenario::ScenarioError),
    /// The calibration file is refused.
    #[error(transparent)]
    Calibration(#[from] calibration::CalibrationError),
    /// A directory cannot be listed, created or written; the message names it.
    #[error("{0}")]
    Io(String),
    /// The inputs do not make a report (no scenarios, two with the same name).
    #[error("{0}")]
    Input(String),
}

/// Why a run, a table cell or a figure of the report is missing; the report shows the
/// message in its place and goes on.
#[derive(Debug, thiserror::Error)]
pub enum Missing {
    /// A derived scenario that is refused (a key path, TOML or a stage that does not build).
    #[error(transparent)]
    Derive(Box<DeriveError>),
    /// A calibrated value cannot be scaled for the sensitivity table.
    #[error(transparent)]
    Scale(#[from] ScaleError),
    /// The run could not be built or stopped early.
    #[error(transparent)]
    Run(Box<slider_sim::run::RunError>),
    /// The run panicked; the panic's message.
    #[error("the run panicked: {0}")]
    Panic(String),
    /// The scenario's own text (already loaded once) does not parse as TOML.
    #[error("{0}")]
    Toml(#[from] toml::de::Error),
    /// Not run, because the scenario it would run is refused (the row says why).
    #[error("not run: the scenario is refused")]
    NotRun,
    /// A sensitivity parameter has no value written in the scenario file.
    #[error(
        "`{key}` is not written in {path}, so it has its default there; write it in the scenario to perturb it"
    )]
    NotWritten {
        /// The parameter's key path.
        key: String,
        /// The scenario file.
        path: String,
    },
    /// A figure directory cannot be created.
    #[error("cannot create {path}: {source}")]
    CreateDir {
        /// The directory.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A file the report reads (the calibration result) cannot be read.
    #[error("cannot read {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A JSON file the report reads does not parse.
    #[error("{path}: {source}")]
    Json {
        /// The file.
        path: String,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// No run of the scenario has a log row, so there is nothing to plot.
    #[error("{scenario}: no run has log rows to plot")]
    NoRows {
        /// The scenario's name.
        scenario: String,
    },
    /// The scenario has no completed BLF run to draw the overview from.
    #[error("{scenario}: no completed BLF run for the overview")]
    NoBlfRun {
        /// The scenario's name.
        scenario: String,
    },
    /// No GPU adapter or device (the reason, shared by every overview of the report).
    #[error("the renderer's overview is not available: {0}")]
    NoRenderer(String),
    /// The overview's replay could not be built from the BLF run.
    #[error("overview: {0}")]
    Replay(#[from] slider_render::replay::ReplayError),
    /// Rendering or writing the overview failed.
    #[error("overview of {scenario}: {reason}")]
    Overview {
        /// The scenario's name.
        scenario: String,
        /// The renderer's or the writer's error.
        reason: String,
    },
    /// A figure could not be drawn or written.
    #[error("{0}")]
    Figure(#[from] plot::PlotError),
}

impl From<DeriveError> for Missing {
    fn from(e: DeriveError) -> Self {
        Missing::Derive(Box::new(e))
    }
}

impl From<slider_sim::run::RunError> for Missing {
    fn from(e: slider_sim::run::RunError) -> Self {
        Missing::Run(Box::new(e))
    }
}

/// What was written.
#[derive(Debug, Clone)]
pub struct ReportSummary {
    /// `report.md`.
    pub markdown: PathBuf,
    /// `report.html`.
    pub html: PathBuf,
    /// Simulation runs done.
    pub runs: usize,
    /// Things that could not be done (also in the report).
    pub notes: Vec<String>,
}

/// The shipped scenarios: `assets/scenarios/*.toml` in file-name order.
pub fn default_scenarios() -> Result<Vec<PathBuf>, ReportError> {
    let dir = Path::new(DEFAULT_SCENARIOS);
    let rd = std::fs::read_dir(dir)
        .map_err(|e| ReportError::Io(format!("cannot list {}: {e}", dir.display())))?;
    let mut v: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// One finished (or failed) run.
#[derive(Debug, Clone)]
struct RunData {
    kind: ControllerKind,
    dir: PathBuf,
    metrics: Option<Metrics>,
    error: Option<String>,
    records: Vec<LogRecord>,
}

struct ScenarioRuns {
    path: PathBuf,
    scenario: Scenario,
    runs: Vec<RunData>,
}

impl ScenarioRuns {
    fn name(&self) -> &str {
        &self.scenario.file.name
    }
    fn metrics(&self, k: ControllerKind) -> Option<&Metrics> {
        self.runs
            .iter()
            .find(|r| r.kind == k)
            .and_then(|r| r.metrics.as_ref())
    }
    fn is_holding(&self) -> bool {
        matches!(self.scenario.file.reference, ReferenceSpec::Hold { .. })
    }
}

fn panic_text(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".into())
}

/// Runs one scenario into a run directory and reads its log back.
fn run_into(s: &Scenario, dir: &Path) -> RunData {
    let kind = s.file.controller;
    let res = catch_unwind(AssertUnwindSafe(|| {
        slider_sim::run::run_to_dir(s, dir, |_, _| {})
    }));
    let (metrics, mut error) = match res {
        Ok(Ok(r)) => (Some(r.metrics), None),
        Ok(Err(e)) => (None, Some(e.to_string())),
        Err(p) => (None, Some(format!("the run panicked: {}", panic_text(p)))),
    };
    // the log was just written whole (`write_log` renames a finished file into place), so
    // it has no truncated line to warn of
    let records = match read_log(&dir.join("log.csv")) {
        Ok(r) => r.records,
        Err(e) => {
            if error.is_none() {
                error = Some(e.to_string());
            }
            Vec::new()
        }
    };
    RunData {
        kind,
        dir: dir.to_path_buf(),
        metrics,
        error,
        records,
    }
}

/// Runs one scenario in memory.
fn run_metrics(s: &Scenario) -> Result<Metrics, Missing> {
    match catch_unwind(AssertUnwindSafe(|| slider_sim::run::run(s, |_, _| {}))) {
        Ok(Ok(r)) => Ok(r.metrics),
        Ok(Err(e)) => Err(e.into()),
        Err(p) => Err(Missing::Panic(panic_text(p))),
    }
}

fn io_err(what: &str, p: &Path, e: std::io::Error) -> ReportError {
    ReportError::Io(format!("cannot {what} {}: {e}", p.display()))
}

/// One row of the sensitivity table.
struct SensitivityRow {
    key: String,
    factor: f64,
    value: String,
    /// Per controller, in [`ControllerKind::ALL`] order.
    results: Vec<Result<Metrics, Missing>>,
    /// The perturbed scenario's own error, if it was refused.
    error: Option<Missing>,
}

/// One demonstration: remedy off and on.
struct DemoResult {
    off: Result<(Scenario, RunData), Missing>,
    on: Result<(Scenario, RunData), Missing>,
}

/// Writes the report; `progress(done, total)` after each simulation run.
pub fn generate(
    cfg: &ReportConfig,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<ReportSummary, ReportError> {
    if cfg.scenarios.is_empty() {
        return Err(ReportError::Input("no scenarios to report".into()));
    }
    let mut scenarios = Vec::new();
    for p in &cfg.scenarios {
        let s = Scenario::load(p)?;
        slider_sim::sim::check(&s)?;
        if let Some((q, _)) = scenarios
            .iter()
            .find(|(_, o): &&(PathBuf, Scenario)| o.file.name == s.file.name)
        {
            return Err(ReportError::Input(format!(
                "scenarios {} and {} have the same name `{}` (runs go to runs/<name>/)",
                q.display(),
                p.display(),
                s.file.name
            )));
        }
        scenarios.push((p.clone(), s));
    }
    let mut notes = Vec::new();
    let calibration = match &cfg.calibration {
        CalibrationSource::Skip => None,
        CalibrationSource::Given(p) => Some(Calibration::load(p)?),
        CalibrationSource::Default(p) if p.is_file() => Some(Calibration::load(p)?),
        CalibrationSource::Default(p) => {
            notes.push(format!(
                "No calibration file at {}: the calibration, sensitivity and remedy sections are left out.",
                p.display()
            ));
            None
        }
    };
    std::fs::create_dir_all(&cfg.out).map_err(|e| io_err("create", &cfg.out, e))?;

    // every simulation run, for the progress count
    let n_ctrl = ControllerKind::ALL.len();
    let n_main = scenarios.len() * n_ctrl;
    let n_sens = match (&calibration, cfg.sensitivity) {
        (Some(c), true) => (1 + 2 * c.parameters.len()) * n_ctrl,
        _ => 0,
    };
    let n_demo = calibration.as_ref().map_or(0, |c| 2 * c.demos.len());
    let n_fid = if cfg.fidelity {
        // the ablations and sweeps run per scenario; counted from the scenarios alone
        fidelity::n_runs_for(
            scenarios.len(),
            scenarios
                .iter()
                .filter(|(_, s)| !matches!(s.file.reference, ReferenceSpec::Hold { .. }))
                .count(),
        )
    } else {
        0
    };
    let total = n_main + n_sens + n_demo + n_fid;
    let done = AtomicUsize::new(0);
    let tick = || progress(done.fetch_add(1, Ordering::Relaxed) + 1, total);
    progress(0, total);

    // the main runs
    let jobs: Vec<(usize, ControllerKind)> = (0..scenarios.len())
        .flat_map(|i| ControllerKind::ALL.iter().map(move |k| (i, *k)))
        .collect();
    let results: Vec<RunData> = jobs
        .par_iter()
        .map(|(i, k)| {
            let s = slider_sim::run::with_controller(&scenarios[*i].1, *k);
            let dir = cfg.out.join("runs").join(&s.file.name).join(k.as_str());
            let r = run_into(&s, &dir);
            tick();
            r
        })
        .collect();
    let mut results = results.into_iter();
    let all: Vec<ScenarioRuns> = scenarios
        .into_iter()
        .map(|(path, scenario)| ScenarioRuns {
            path,
            scenario,
            runs: results.by_ref().take(n_ctrl).collect(),
        })
        .collect();

    // ablations, sweeps and the calibration result
    let fid = cfg.fidelity.then(|| {
        let cal_path = match &cfg.calibration {
            CalibrationSource::Default(p) | CalibrationSource::Given(p) => Some(p.as_path()),
            CalibrationSource::Skip => None,
        };
        fidelity::run(&all, cal_path, &tick)
    });

    // sensitivity and demonstrations
    let sensitivity = match (&calibration, cfg.sensitivity) {
        (Some(c), true) => Some(run_sensitivity(c, &cfg.out, &tick)?),
        _ => None,
    };
    let demos: Vec<DemoResult> = calibration.as_ref().map_or(Vec::new(), |c| {
        c.demos
            .par_iter()
            .map(|d| {
                let one = |on: bool| -> Result<(Scenario, RunData), Missing> {
                    let mut sets = d.set.clone();
                    if on {
                        sets.extend(d.remedy.iter().cloned());
                    }
                    let r = scenario_with(&d.scenario_table, &d.scenario_path, &sets);
                    let r = r.map_err(Missing::from).map(|s| {
                        let dir =
                            cfg.out
                                .join("demos")
                                .join(&d.name)
                                .join(if on { "on" } else { "off" });
                        let run = run_into(&s, &dir);
                        (s, run)
                    });
                    tick();
                    r
                };
                DemoResult {
                    off: one(false),
                    on: one(true),
                }
            })
            .collect()
    });

    // figures, one scenario per task
    let fig_results: Vec<Result<Vec<FigureEntry>, Missing>> = all
        .par_iter()
        .map(|sr| scenario_figures(sr, &cfg.out))
        .collect();
    let overviews = render_overviews(&all, &cfg.out);

    let mut doc = Doc {
        title: "Slider twin: reproduction of the paper's experiments".into(),
        blocks: Vec::new(),
    };
    intro(&mut doc, &all, &calibration, cfg.sensitivity, &notes);
    table2(&mut doc, &all);
    table3(&mut doc, &all);
    let mut fid_notes = Vec::new();
    if let Some(f) = &fid {
        fidelity::conclusions_section(&mut doc, &all, f);
        fidelity::protocol_section(&mut doc, f);
        fidelity::prediction_section(&mut doc, &all);
        fid_notes = fidelity::ablation_section(&mut doc, &all, f, &cfg.out);
    }
    for ((sr, figs), ov) in all.iter().zip(&fig_results).zip(&overviews) {
        scenario_section(&mut doc, sr, figs, ov);
    }
    if let Some(c) = &calibration {
        calibration_section(&mut doc, c, sensitivity.as_deref(), cfg.sensitivity);
        remedy_section(&mut doc, c, &demos, &cfg.out);
    }
    parameters_section(&mut doc, &all, calibration.as_ref(), &demos);
    versions_section(&mut doc, &all);

    write_tables(&doc, &cfg.out)?;
    let md = cfg.out.join("report.md");
    std::fs::write(&md, doc.to_markdown()).map_err(|e| io_err("write", &md, e))?;
    let html_text = doc
        .to_html(&cfg.out)
        .map_err(|e| ReportError::Io(e.to_string()))?;
    let html = cfg.out.join("report.html");
    std::fs::write(&html, html_text).map_err(|e| io_err("write", &html, e))?;
    for f in fig_results.iter().filter_map(|r| r.as_ref().err()) {
        notes.push(f.to_string());
    }
    for o in overviews.iter().filter_map(|r| r.as_ref().err()) {
        notes.push(o.to_string());
    }
    notes.extend(fid_notes);
    Ok(ReportSummary {
        markdown: md,
        html,
        runs: done.load(Ordering::Relaxed),
        notes,
    })
}

/// The calibration scenario as given, then every parameter halved and doubled, with
/// every controller; each perturbed run's metrics go to `sensitivity/`.
fn run_sensitivity(
    c: &Calibration,
    out: &Path,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<SensitivityRow>, ReportError> {
    let mut cases: Vec<(String, f64, String, Result<Scenario, Missing>)> = vec![(
        "(as calibrated)".into(),
        1.0,
        String::new(),
        Ok(c.scenario.clone()),
    )];
    for p in &c.parameters {
        for f in [0.5, 2.0] {
            let scaled = match &p.value {
                Some(v) => scaled(v, f).map_err(Missing::from),
                None => Err(Missing::NotWritten {
                    key: p.key.text.clone(),
                    path: c.scenario_path.display().to_string(),
                }),
            };
            let (value, s) = match scaled {
                Ok(v) => (
                    inline_toml(&v),
                    scenario_with(&c.scenario_table, &c.scenario_path, &[(p.key.clone(), v)])
                        .map_err(Missing::from),
                ),
                Err(e) => (String::new(), Err(e)),
            };
            cases.push((p.key.text.clone(), f, value, s));
        }
    }
    let rows: Vec<SensitivityRow> = cases
        .into_par_iter()
        .map(|(key, factor, value, s)| {
            let results = ControllerKind::ALL
                .iter()
                .map(|k| {
                    let r = match &s {
                        Ok(s) => run_metrics(&slider_sim::run::with_controller(s, *k)),
                        Err(_) => Err(Missing::NotRun),
                    };
                    tick();
                    r
                })
                .collect();
            SensitivityRow {
                key,
                factor,
                value,
                results,
                error: s.err(),
            }
        })
        .collect();
    for r in &rows {
        let slug: String = if r.factor == 1.0 {
            "as-calibrated".into()
        } else {
            format!("{}-x{}", slug_of(&r.key), r.factor)
        };
        let dir = out.join("sensitivity").join(slug);
        std::fs::create_dir_all(&dir).map_err(|e| io_err("create", &dir, e))?;
        for (k, m) in ControllerKind::ALL.iter().zip(&r.results) {
            let p = dir.join(format!("{}.json", k.as_str()));
            let text = match m {
                Ok(m) => m.to_json(),
                Err(e) => {
                    // a refused scenario's runs carry the scenario's own reason
                    let why = r.error.as_ref().unwrap_or(e).to_string();
                    serde_json::to_string_pretty(&serde_json::json!({ "error": why }))
                        .expect("a string serialises")
                        + "\n"
                }
            };
            std::fs::write(&p, text).map_err(|e| io_err("write", &p, e))?;
        }
    }
    Ok(rows)
}

fn slug_of(key: &str) -> String {
    key.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' || c == '-' {
                c
            } else {
                '.'
            }
        })
        .collect::<String>()
        .replace("..", ".")
        .trim_matches('.')
        .to_string()
}

/// A figure written: its file stem (relative to the report) and caption.
struct FigureEntry {
    png: PathBuf,
    svg: PathBuf,
    caption: String,
}

fn views(sr: &ScenarioRuns) -> Vec<RunView<'_>> {
    sr.runs
        .iter()
        .filter(|r| !r.records.is_empty())
        .map(|r| RunView {
            kind: r.kind,
            records: &r.records,
        })
        .collect()
}

fn scenario_figures(sr: &ScenarioRuns, out: &Path) -> Result<Vec<FigureEntry>, Missing> {
    let name = sr.name();
    let rel = PathBuf::from("figures").join(name);
    let dir = out.join(&rel);
    std::fs::create_dir_all(&dir).map_err(|source| Missing::CreateDir {
        path: dir.display().to_string(),
        source,
    })?;
    let v = views(sr);
    if v.is_empty() {
        return Err(Missing::NoRows {
            scenario: name.to_string(),
        });
    }
    let ev = figures::payload_events(&sr.scenario);
    let mut figs: Vec<(String, plot::Figure, String)> = vec![
        (
            "pose".into(),
            figures::pose_figure(name, &v, &ev),
            "Position and heading of every controller against the reference (dashed); grey dashed verticals: payload on/off (paper Figs. 3 and 8).".into(),
        ),
        (
            "errors".into(),
            figures::error_figure(name, &v, &ev, false),
            "Errors e = q - q_des with the time-varying bounds ±b(t) of Eq. (6a) shaded; circles: ticks with |e| >= b (paper Figs. 4 and 9).".into(),
        ),
        (
            "rate_errors".into(),
            figures::error_figure(name, &v, &ev, true),
            "Rate errors with their bounds ±b_d(t) of Eq. (6b) shaded; circles: ticks at or beyond the bound (paper Figs. 5 and 10).".into(),
        ),
    ];
    for r in &v {
        figs.push((
            format!("inputs_{}", r.kind.as_str()),
            figures::inputs_figure(name, r, &ev),
            format!(
                "Body-frame force and torque delivered by the thrusters (tick averages) with {} (paper Figs. 6 and 12).",
                controller_label(r.kind)
            ),
        ));
    }
    figs.push((
        "xy".into(),
        figures::xy_figure(name, &sr.scenario, &v),
        "XY path coloured by load phase (blue unloaded, then one colour per payload as in the paper's Fig. 11), the desired path dashed and the steady-state position bound drawn around points of it.".into(),
    ));
    if let Some(f) = figures::gains_figure(name, &v, &ev) {
        figs.push((
            "gains".into(),
            f,
            "Adaptive gains over time, log scale (BLF K1..K6 of Eq. 16, ASMC K1..K3; PD has none)."
                .into(),
        ));
    }
    let mut out_figs = Vec::new();
    for (stem, fig, caption) in figs {
        plot::write_figure(&fig, &dir, &stem)?;
        out_figs.push(FigureEntry {
            png: rel.join(format!("{stem}.png")),
            svg: rel.join(format!("{stem}.svg")),
            caption,
        });
    }
    Ok(out_figs)
}

/// The renderer's overview of each scenario's BLF run (`figures/<scenario>/overview.png`),
/// or why there is none.
fn render_overviews(all: &[ScenarioRuns], out: &Path) -> Vec<Result<PathBuf, Missing>> {
    use slider_render::frame::RenderOptions;
    use slider_render::offscreen::{GpuRequest, Offscreen};
    use slider_render::replay::{Replay, render_overview};
    // one renderer for all overviews, made at the first one; `Err` holds why there is none
    let mut renderer: Option<Result<Offscreen, String>> = None;
    all.iter()
        .map(|sr| {
            let run = sr
                .runs
                .iter()
                .find(|r| r.kind == ControllerKind::Blf && r.error.is_none())
                .ok_or_else(|| Missing::NoBlfRun {
                    scenario: sr.name().to_string(),
                })?;
            let o = renderer.get_or_insert_with(|| {
                GpuRequest::from_env()
                    .map_err(|e| e.to_string())
                    .and_then(|req| {
                        Offscreen::new(&req, RenderOptions::default()).map_err(|e| e.to_string())
                    })
            });
            let o = o.as_mut().map_err(|why| Missing::NoRenderer(why.clone()))?;
            let replay = Replay::load(&run.dir)?;
            let rel = PathBuf::from("figures")
                .join(sr.name())
                .join("overview.png");
            render_overview(&replay, o, &out.join(&rel)).map_err(|e| Missing::Overview {
                scenario: sr.name().to_string(),
                reason: e.to_string(),
            })?;
            Ok(rel)
        })
        .collect()
}

// ---- formatting -----------------------------------------------------------------------

/// Per-run numbers: 4 decimals (the values of `metrics.json`).
fn f4(x: f64) -> String {
    format!("{x:.4}")
}
/// Paper comparisons: 3 decimals, as the paper prints.
fn f3(x: f64) -> String {
    format!("{x:.3}")
}
fn settle(t: Option<f64>) -> String {
    t.map(|t| format!("{t:.3}"))
        .unwrap_or_else(|| "never".into())
}

const STATES: [&str; 6] = [
    "x (m)",
    "y (m)",
    "theta (rad)",
    "vx (m/s)",
    "vy (m/s)",
    "omega (rad/s)",
];

fn state_header(first: &[&str]) -> Vec<String> {
    first
        .iter()
        .map(|s| s.to_string())
        .chain(STATES.iter().map(|s| s.to_string()))
        .collect()
}

fn row_of(first: &[String], v: &PerState, fmt: fn(f64) -> String) -> Vec<String> {
    first
        .iter()
        .cloned()
        .chain(v.to_array().iter().map(|x| fmt(*x)))
        .collect()
}

fn improvement_row(first: &[String], a: &PerState, b: &PerState) -> Vec<String> {
    let (a, b) = (a.to_array(), b.to_array());
    first
        .iter()
        .cloned()
        .chain((0..6).map(|i| format!("{:.1}", paper::improvement_pct(a[i], b[i]))))
        .collect()
}

fn criteria_rows(who: &str, cs: &[Criterion]) -> Vec<Vec<String>> {
    cs.iter()
        .map(|c| {
            vec![
                who.to_string(),
                c.what.to_string(),
                c.measured.clone(),
                c.threshold.to_string(),
                if c.pass { "pass" } else { "FAIL" }.to_string(),
            ]
        })
        .collect()
}

fn criteria_header() -> Vec<String> {
    ["controller", "criterion", "measured", "threshold", "result"]
        .map(String::from)
        .to_vec()
}

/// A table with a CSV file name (`tables/<name>.csv`).
fn named_table(doc: &mut Doc, name: &str, header: Vec<String>, rows: Vec<Vec<String>>) {
    doc.named_table(name, header, rows);
}

// ---- sections -------------------------------------------------------------------------

fn intro(
    doc: &mut Doc,
    all: &[ScenarioRuns],
    cal: &Option<Calibration>,
    sensitivity: bool,
    notes: &[String],
) {
    let names: Vec<String> = all
        .iter()
        .map(|s| format!("`{}` ({})", s.name(), s.path.display()))
        .collect();
    let ctrls: Vec<String> = ControllerKind::ALL
        .iter()
        .map(|k| controller_label(*k))
        .collect();
    doc.p(format!(
        "The digital twin of the LTU Slider runs each scenario with every controller ({}): the paper's barrier-Lyapunov-function controller (BLF), the adaptive sliding-mode baseline (ASMC) and a fixed-gain PD baseline tuned for the unloaded Slider (what adaptation buys). Scenarios: {}. Every number below is computed from the runs' logs by the metrics of `metrics.json` (RMS over the whole run, peaks after `metrics.peak_after_s`, 15 s as in the paper). slider-twin {}.",
        ctrls.join(", "),
        names.join(", "),
        env!("CARGO_PKG_VERSION")
    ));
    let mut n = Vec::new();
    if cal.is_some() && !sensitivity {
        n.push("- The sensitivity runs were skipped (`--no-sensitivity`).".to_string());
    }
    n.extend(notes.iter().map(|s| format!("- {s}")));
    if !n.is_empty() {
        doc.p(n.join("\n"));
    }
}

/// The load of a holding scenario: the total mass of the payloads its events attach (kg).
fn load_kg(s: &Scenario) -> f64 {
    let f = &s.file;
    f.payloads
        .iter()
        .filter(|p| f.events.iter().any(|e| e.payload == p.name))
        .map(|p| p.mass_kg)
        .sum()
}

fn paper_load_kg(label: &str) -> f64 {
    if label == "no load" {
        0.0
    } else {
        label
            .trim_end_matches("kg")
            .trim()
            .parse()
            .unwrap_or(f64::NAN)
    }
}

fn table2(doc: &mut Doc, all: &[ScenarioRuns]) {
    let holds: Vec<&ScenarioRuns> = all.iter().filter(|s| s.is_holding()).collect();
    if holds.is_empty() {
        return;
    }
    doc.h(1, "Table 2: position holding");
    doc.p("The holding scenarios (reference kind `hold`), matched to the paper's loads by the payloads their events attach. RMS over the whole run, peaks after 15 s (docs/platform.md: that is how the paper's RMS can exceed its peak). The paper reports BLF only; ASMC and PD are the twin's baselines.");
    let mut groups: Vec<(String, Option<&paper::HoldingRow>, Vec<&ScenarioRuns>)> = paper::TABLE2
        .iter()
        .map(|r| (r.load.to_string(), Some(r), Vec::new()))
        .collect();
    for s in &holds {
        let m = load_kg(&s.scenario);
        match groups.iter_mut().find(|g| {
            g.1.is_some_and(|r| (paper_load_kg(r.load) - m).abs() < 1e-6)
        }) {
            Some(g) => g.2.push(s),
            None => groups.push((format!("{m} kg"), None, vec![*s])),
        }
    }
    for (what, rms) in [("RMS over the whole run", true), ("peak after 15 s", false)] {
        let mut rows = Vec::new();
        for (load, paper_row, runs) in &groups {
            if runs.is_empty() {
                continue;
            }
            if let Some(p) = paper_row {
                let v = if rms { &p.rms } else { &p.peak_after_15s };
                rows.push(row_of(&[load.clone(), "paper".into(), "BLF".into()], v, f3));
            } else {
                let mut r = vec![load.clone(), "paper".into(), "-".into()];
                r.extend(std::iter::repeat_n("(no such load)".to_string(), 6));
                rows.push(r);
            }
            for s in runs {
                for k in ControllerKind::ALL {
                    if let Some(m) = s.metrics(k) {
                        let v = if rms { &m.rms } else { &m.peak };
                        rows.push(row_of(
                            &[
                                load.clone(),
                                format!("twin `{}`", s.name()),
                                controller_label(k),
                            ],
                            v,
                            f3,
                        ));
                    }
                }
            }
        }
        doc.h(2, format!("Table 2, {what}"));
        named_table(
            doc,
            if rms { "table2_rms" } else { "table2_peak" },
            state_header(&["load", "source", "controller"]),
            rows,
        );
    }
    doc.h(2, "Holding shape");
    doc.p("The paper: with no load, 0.7 kg and 5 kg the BLF reaches the steady-state bounds at about the same time (`paper::holding_shape`: every load settles inside rho_ss in x, y and theta and stays, and the settling times differ by at most 10 s). The criterion is the BLF's; ASMC and PD are shown for comparison. Nothing was tuned to pass these checks: they show whether the twin, calibrated by the protocol below, has the paper's shape.");
    let mut rows = Vec::new();
    for k in ControllerKind::ALL {
        let ms: Vec<&Metrics> = holds.iter().filter_map(|s| s.metrics(k)).collect();
        if !ms.is_empty() {
            rows.extend(criteria_rows(
                &controller_label(k),
                &paper::holding_shape(&ms),
            ));
        }
    }
    named_table(doc, "holding_shape", criteria_header(), rows);
}

fn table3(doc: &mut Doc, all: &[ScenarioRuns]) {
    for s in all.iter().filter(|s| !s.is_holding()) {
        let (Some(b), Some(a)) = (
            s.metrics(ControllerKind::Blf),
            s.metrics(ControllerKind::Asmc),
        ) else {
            continue;
        };
        let pd = s.metrics(ControllerKind::Pd);
        doc.h(1, format!("Table 3: tracking, `{}`", s.name()));
        doc.p(format!(
            "Scenario `{}` against the paper's Table 3 (the circle with payload changes). % improvement is `100 (ASMC - BLF) / ASMC` (and against PD likewise). The paper's RMS improvement row is as printed; its peak row is garbled, so the paper's peak improvement here is computed from its peaks.",
            s.name()
        ));
        for (what, rms) in [("RMS over the whole run", true), ("peak after 15 s", false)] {
            let pick = |m: &Metrics| if rms { m.rms } else { m.peak };
            let pp = |r: &paper::TrackingRow| if rms { r.rms } else { r.peak_after_15s };
            let mut rows = vec![
                row_of(&["twin".into(), "BLF".into()], &pick(b), f3),
                row_of(&["twin".into(), "ASMC".into()], &pick(a), f3),
            ];
            if let Some(pd) = pd {
                rows.push(row_of(&["twin".into(), "PD".into()], &pick(pd), f3));
            }
            rows.push(improvement_row(
                &["twin".into(), "% improvement BLF vs ASMC".into()],
                &pick(b),
                &pick(a),
            ));
            if let Some(pd) = pd {
                rows.push(improvement_row(
                    &["twin".into(), "% improvement BLF vs PD".into()],
                    &pick(b),
                    &pick(pd),
                ));
            }
            rows.push(row_of(
                &["paper".into(), "BLF".into()],
                &pp(&paper::TABLE3[0]),
                f3,
            ));
            rows.push(row_of(
                &["paper".into(), "ASMC".into()],
                &pp(&paper::TABLE3[1]),
                f3,
            ));
            if rms {
                let v = paper::TABLE3_RMS_IMPROVEMENT_PCT.to_array();
                let mut r = vec!["paper".into(), "% improvement (as printed)".into()];
                r.extend(v.iter().map(|x| format!("{x:.2}")));
                rows.push(r);
            } else {
                rows.push(improvement_row(
                    &["paper".into(), "% improvement (from its peaks)".into()],
                    &pp(&paper::TABLE3[0]),
                    &pp(&paper::TABLE3[1]),
                ));
            }
            doc.h(2, format!("Table 3 `{}`, {what}", s.name()));
            named_table(
                doc,
                &format!("table3_{}_{}", s.name(), if rms { "rms" } else { "peak" }),
                state_header(&["source", "controller"]),
                rows,
            );
        }
        doc.h(2, format!("Delta-V and violations, `{}`", s.name()));
        let mut rows = Vec::new();
        for k in ControllerKind::ALL {
            if let Some(m) = s.metrics(k) {
                rows.push(vec![
                    controller_label(k),
                    f3(m.delta_v_mps),
                    if k == ControllerKind::Blf {
                        f3(paper::TRACKING_BLF_DELTA_V_MPS)
                    } else {
                        "-".into()
                    },
                    m.violations.ticks.to_string(),
                    (m.violations.x.ticks + m.violations.y.ticks).to_string(),
                ]);
            }
        }
        named_table(
            doc,
            &format!("table3_{}_delta_v", s.name()),
            [
                "controller",
                "delta-V twin (m/s)",
                "delta-V paper (m/s)",
                "ticks with any violation",
                "x + y violation ticks",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        );
        doc.h(2, format!("Tracking shape, `{}`", s.name()));
        doc.p("The paper's shape (`paper::tracking_shape`): BLF keeps every error inside its bound, ASMC leaves the position bounds at least once, BLF's RMS position error well under ASMC's, BLF's delta-V of the paper's order. (PD is not part of the paper's claim; its numbers are in the tables above.) Nothing was tuned to pass these checks; the Conclusions section says what holds.");
        let rows = criteria_rows("BLF vs ASMC", &paper::tracking_shape(b, a));
        named_table(
            doc,
            &format!("tracking_shape_{}", s.name()),
            criteria_header(),
            rows,
        );
    }
}

fn scenario_section(
    doc: &mut Doc,
    sr: &ScenarioRuns,
    figs: &Result<Vec<FigureEntry>, Missing>,
    overview: &Result<PathBuf, Missing>,
) {
    let s = &sr.scenario;
    let f = &s.file;
    doc.h(1, format!("Runs: `{}`", sr.name()));
    let kind = match &f.reference {
        ReferenceSpec::Hold { .. } => "hold",
        ReferenceSpec::Circle { .. } => "circle",
        ReferenceSpec::Waypoints { .. } => "waypoints",
        ReferenceSpec::Recorded { .. } => "recorded",
        ReferenceSpec::Approach { .. } => "approach",
    };
    doc.p(format!(
        "{} File {}; reference `{kind}`; {} s in {} control ticks of {} s (physics step {} s); peaks after {} s. Run directories: `runs/{}/<controller>/`.",
        if f.description.is_empty() {
            String::new()
        } else {
            format!("{}.", f.description.trim_end_matches('.'))
        },
        sr.path.display(),
        f.duration_s,
        s.n_ticks(),
        f.timing.control_period_s,
        f.timing.physics_dt_s,
        f.metrics.peak_after_s,
        sr.name()
    ));
    if !f.events.is_empty() {
        let rows = f
            .events
            .iter()
            .map(|e| {
                let mass = f
                    .payloads
                    .iter()
                    .find(|p| p.name == e.payload)
                    .map_or(String::new(), |p| p.mass_kg.to_string());
                vec![
                    e.payload.clone(),
                    mass,
                    e.attach_s.to_string(),
                    e.detach_s.map_or("end".into(), |d| d.to_string()),
                ]
            })
            .collect();
        doc.table(
            ["payload", "mass (kg)", "on at (s)", "off at (s)"]
                .map(String::from)
                .to_vec(),
            rows,
        );
    }
    doc.h(
        2,
        format!("Errors and violations per state, `{}`", sr.name()),
    );
    let mut rows = Vec::new();
    for r in &sr.runs {
        let c = controller_label(r.kind);
        match &r.metrics {
            Some(m) => {
                rows.push(row_of(&[c.clone(), "RMS".into()], &m.rms, f4));
                rows.push(row_of(
                    &[c.clone(), format!("peak after {} s", m.peak_after_s)],
                    &m.peak,
                    f4,
                ));
                let v = &m.violations;
                let per = [v.x, v.y, v.theta, v.vx, v.vy, v.omega];
                let mut ticks = vec![c.clone(), "violation ticks".into()];
                ticks.extend(per.iter().map(|p| p.ticks.to_string()));
                rows.push(ticks);
                let mut frac = vec![c.clone(), "violation time fraction".into()];
                frac.extend(per.iter().map(|p| f4(p.time_fraction)));
                rows.push(frac);
            }
            None => {
                let mut row = vec![
                    c.clone(),
                    "run failed".into(),
                    r.error.clone().unwrap_or_default(),
                ];
                row.extend(std::iter::repeat_n(String::new(), 5));
                rows.push(row);
            }
        }
    }
    named_table(
        doc,
        &format!("runs_{}_states", sr.name()),
        state_header(&["controller", "quantity"]),
        rows,
    );
    doc.h(
        2,
        format!("Delta-V, saturation and settling, `{}`", sr.name()),
    );
    let rows = sr
        .runs
        .iter()
        .filter_map(|r| r.metrics.as_ref().map(|m| (r, m)))
        .map(|(r, m)| {
            let gmax = m
                .gains_max
                .iter()
                .flatten()
                .cloned()
                .fold(None, |a: Option<f64>, g| Some(a.map_or(g, |a| a.max(g))));
            vec![
                controller_label(r.kind),
                m.ticks.to_string(),
                f4(m.delta_v_mps),
                m.violations.ticks.to_string(),
                f4(m.violations.time_fraction),
                m.allocation.saturated_ticks.to_string(),
                m.allocation.solver_failures.to_string(),
                m.controller_invalid_inputs
                    .map_or("-".into(), |n| n.to_string()),
                settle(m.settle_time_s.x),
                settle(m.settle_time_s.y),
                settle(m.settle_time_s.theta),
                gmax.map_or("-".into(), |g| format!("{g:.4e}")),
            ]
        })
        .collect();
    named_table(
        doc,
        &format!("runs_{}_summary", sr.name()),
        [
            "controller",
            "ticks",
            "delta-V (m/s)",
            "ticks with any violation",
            "time fraction",
            "allocation saturated ticks",
            "solver failures",
            "controller invalid inputs",
            "inside rho_ss x from (s)",
            "y from (s)",
            "theta from (s)",
            "largest gain",
        ]
        .map(String::from)
        .to_vec(),
        rows,
    );
    doc.h(2, format!("Figures, `{}`", sr.name()));
    match figs {
        Ok(figs) => {
            for fe in figs {
                doc.figure(fe.caption.clone(), fe.png.clone(), Some(fe.svg.clone()));
            }
        }
        Err(e) => doc.p(format!("The figures could not be drawn: {e}")),
    }
    match overview {
        Ok(p) => doc.figure(
            "The renderer's overview of the BLF run (`slider-twin render --overview`): desired path, trail by load phase, steady-state bound, final pose.",
            p.clone(),
            None,
        ),
        Err(e) => doc.p(format!("No renderer overview: {e}")),
    }
}

fn criteria_pass(b: &Metrics, a: &Metrics) -> String {
    let cs = paper::tracking_shape(b, a);
    let failed: Vec<String> = cs
        .iter()
        .enumerate()
        .filter(|(_, c)| !c.pass)
        .map(|(i, _)| (i + 1).to_string())
        .collect();
    if failed.is_empty() {
        "pass".into()
    } else {
        format!("fail ({})", failed.join(", "))
    }
}

fn value_text(v: &Option<toml::Value>) -> String {
    match v {
        Some(v) => format!("`{}`", inline_toml(v)),
        None => "not written in the scenario file (its default)".into(),
    }
}

fn calibration_section(
    doc: &mut Doc,
    c: &Calibration,
    rows: Option<&[SensitivityRow]>,
    asked: bool,
) {
    doc.h(1, "Calibration");
    doc.p(format!(
        "The paper leaves these out; the values are chosen in {} for the scenario {}, with the reasons below (from {}).",
        c.scenario_path.display(),
        c.scenario.file.name,
        c.path.display()
    ));
    let summary = c
        .parameters
        .iter()
        .map(|p| {
            vec![
                format!("`{}`", p.key.text),
                p.label.clone(),
                value_text(&p.value),
            ]
        })
        .collect();
    named_table(
        doc,
        "calibration",
        ["key", "parameter", "value"].map(String::from).to_vec(),
        summary,
    );
    for p in &c.parameters {
        doc.h(2, format!("{} (`{}`)", p.label, p.key.text));
        doc.p(format!("Value: {}.", value_text(&p.value)));
        doc.p(p.reason.clone());
    }
    doc.h(2, "Sensitivity");
    let Some(rows) = rows else {
        doc.p(if asked {
            "No sensitivity runs."
        } else {
            "Skipped (`--no-sensitivity`)."
        });
        return;
    };
    doc.p(format!(
        "Scenario `{}` with each parameter halved and doubled (every element of an array), run with every controller. RMS position is `sqrt(rms_x^2 + rms_y^2)`. Shape: `paper::tracking_shape` of BLF against ASMC; the numbers of failed criteria are those of the tracking shape table (1 BLF inside its bounds, 2 ASMC leaves the position bounds, 3 BLF's RMS position well under ASMC's, 4 BLF's delta-V of the paper's order). A value the scenario refuses is shown with the reason and not run.",
        c.scenario.file.name
    ));
    let idx = |k: ControllerKind| {
        ControllerKind::ALL
            .iter()
            .position(|x| *x == k)
            .expect("in ALL")
    };
    let table = rows
        .iter()
        .map(|r| {
            let m = |k: ControllerKind| r.results[idx(k)].as_ref().ok();
            let pos = |k| m(k).map_or("-".into(), |m| f4(paper::rms_position_m(m)));
            let (b, a) = (m(ControllerKind::Blf), m(ControllerKind::Asmc));
            let note = match &r.error {
                Some(e) => e.to_string(),
                None => r
                    .results
                    .iter()
                    .zip(ControllerKind::ALL)
                    .filter_map(|(x, k)| x.as_ref().err().map(|e| format!("{}: {e}", k.as_str())))
                    .collect::<Vec<_>>()
                    .join("; "),
            };
            vec![
                if r.factor == 1.0 {
                    r.key.clone()
                } else {
                    format!("`{}`", r.key)
                },
                if r.factor == 1.0 {
                    "1".into()
                } else {
                    format!("x{}", r.factor)
                },
                if r.value.is_empty() {
                    "-".into()
                } else {
                    format!("`{}`", r.value)
                },
                pos(ControllerKind::Blf),
                pos(ControllerKind::Asmc),
                pos(ControllerKind::Pd),
                match (b, a) {
                    (Some(b), Some(a)) => format!(
                        "{:.1}",
                        paper::improvement_pct(paper::rms_position_m(b), paper::rms_position_m(a))
                    ),
                    _ => "-".into(),
                },
                b.map_or("-".into(), |b| format!("{:.3}", b.delta_v_mps)),
                b.map_or("-".into(), |b| b.violations.ticks.to_string()),
                a.map_or("-".into(), |a| {
                    (a.violations.x.ticks + a.violations.y.ticks).to_string()
                }),
                match (b, a) {
                    (Some(b), Some(a)) => criteria_pass(b, a),
                    _ => "-".into(),
                },
                note,
            ]
        })
        .collect();
    named_table(
        doc,
        "sensitivity",
        [
            "parameter",
            "factor",
            "value",
            "BLF RMS position (m)",
            "ASMC RMS position (m)",
            "PD RMS position (m)",
            "BLF vs ASMC (%)",
            "BLF delta-V (m/s)",
            "BLF violation ticks",
            "ASMC x/y violation ticks",
            "tracking shape",
            "note",
        ]
        .map(String::from)
        .to_vec(),
        table,
    );
}

fn remedy_section(doc: &mut Doc, c: &Calibration, demos: &[DemoResult], out: &Path) {
    if c.demos.is_empty() {
        return;
    }
    doc.h(1, "Remedy");
    for (d, r) in c.demos.iter().zip(demos) {
        doc.h(2, d.title.clone());
        if !d.text.is_empty() {
            doc.p(d.text.clone());
        }
        let shown = |v: &[(slider_core::scenario::edit::KeyPath, toml::Value)]| -> String {
            if v.is_empty() {
                "none".into()
            } else {
                v.iter()
                    .map(|(k, x)| format!("`{} = {}`", k.text, inline_toml(x)))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        doc.p(format!(
            "Scenario {}; overrides for both runs: {}; for the remedy-on run also: {}. Run directories: `demos/{}/off/` and `demos/{}/on/`.",
            d.scenario_path.display(),
            shown(&d.set),
            shown(&d.remedy),
            d.name,
            d.name
        ));
        let mut rows = Vec::new();
        for (what, x) in [("remedy off", &r.off), ("remedy on", &r.on)] {
            match x {
                Ok((_, run)) => match &run.metrics {
                    Some(m) => {
                        let gmax = m
                            .gains_max
                            .iter()
                            .flatten()
                            .cloned()
                            .fold(f64::NAN, f64::max);
                        rows.push(vec![
                            what.to_string(),
                            m.controller.to_uppercase(),
                            f4(m.delta_v_mps),
                            m.violations.ticks.to_string(),
                            (m.violations.x.ticks + m.violations.y.ticks).to_string(),
                            m.allocation.saturated_ticks.to_string(),
                            if gmax.is_nan() {
                                "-".into()
                            } else {
                                format!("{gmax:.4e}")
                            },
                            f4(paper::rms_position_m(m)),
                            String::new(),
                        ]);
                    }
                    None => rows.push(demo_error_row(what, run.error.as_deref().unwrap_or(""))),
                },
                Err(e) => rows.push(demo_error_row(what, &e.to_string())),
            }
        }
        named_table(
            doc,
            &format!("demo_{}", d.name),
            [
                "run",
                "controller",
                "delta-V (m/s)",
                "ticks with any violation",
                "x + y violation ticks",
                "allocation saturated ticks",
                "largest gain",
                "RMS position (m)",
                "note",
            ]
            .map(String::from)
            .to_vec(),
            rows,
        );
        if let (Ok((s, off)), Ok((_, on))) = (&r.off, &r.on)
            && !off.records.is_empty()
            && !on.records.is_empty()
        {
            let rel = PathBuf::from("figures").join(format!("demo-{}", d.name));
            let dir = out.join(&rel);
            let ev = figures::payload_events(s);
            let fig = figures::remedy_figure(&d.title, &off.records, &on.records, &ev);
            match std::fs::create_dir_all(&dir)
                .map_err(|e| format!("cannot create {}: {e}", dir.display()))
                .and_then(|_| plot::write_figure(&fig, &dir, "remedy").map_err(|e| e.to_string()))
            {
                Ok(()) => doc.figure(
                    "Adaptive gains with the remedy off and on (same log axis) and the cumulative delta-V of both runs.",
                    rel.join("remedy.png"),
                    Some(rel.join("remedy.svg")),
                ),
                Err(e) => doc.p(format!("The figure could not be drawn: {e}")),
            }
        }
    }
}

fn demo_error_row(what: &str, e: &str) -> Vec<String> {
    let mut r = vec![what.to_string()];
    r.extend(std::iter::repeat_n("-".to_string(), 7));
    r.push(e.to_string());
    r
}

fn parameters_section(
    doc: &mut Doc,
    all: &[ScenarioRuns],
    cal: Option<&Calibration>,
    demos: &[DemoResult],
) {
    doc.h(1, "Parameters of every run");
    doc.p("The resolved `scenario.toml` each run recorded (platform inline, the controller that ran), as in its run directory; it reruns alone with `slider-twin run <dir>/scenario.toml`. A sensitivity run is the calibration scenario with the one value its row shows.");
    let mut show = |what: String, dir: &Path| {
        let p = dir.join("scenario.toml");
        let text = std::fs::read_to_string(&p)
            .unwrap_or_else(|e| format!("# cannot read {}: {e}", p.display()));
        doc.code(what, "toml", text);
    };
    for sr in all {
        for r in &sr.runs {
            show(
                format!("`{}` with {}", sr.name(), controller_label(r.kind)),
                &r.dir,
            );
        }
    }
    if let Some(c) = cal {
        for (d, r) in c.demos.iter().zip(demos) {
            for (what, x) in [("remedy off", &r.off), ("remedy on", &r.on)] {
                if let Ok((_, run)) = x {
                    show(format!("demo `{}`, {what}", d.name), &run.dir);
                }
            }
        }
    }
}

fn versions_section(doc: &mut Doc, all: &[ScenarioRuns]) {
    doc.h(1, "Platform and software");
    let mut platforms: BTreeMap<String, String> = BTreeMap::new();
    for sr in all {
        match &sr.scenario.file.platform {
            PlatformSource::Path(rel) => {
                let base = sr.path.parent().unwrap_or(Path::new("."));
                let p = base.join(rel);
                let text = std::fs::read_to_string(&p)
                    .unwrap_or_else(|e| format!("# cannot read {}: {e}", p.display()));
                platforms.entry(p.display().to_string()).or_insert(text);
            }
            PlatformSource::Inline(pl) => {
                platforms
                    .entry(format!("inline in {}", sr.path.display()))
                    .or_insert_with(|| format!("{pl:#?}"));
            }
        }
    }
    for (name, text) in platforms {
        doc.code(format!("Platform {name}"), "toml", text);
    }
    let mut rows = vec![vec![
        "slider-twin".to_string(),
        env!("CARGO_PKG_VERSION").to_string(),
    ]];
    rows.push(vec![
        "git commit".into(),
        versions::git_commit().unwrap_or_else(|| "not available".into()),
    ]);
    rows.push(vec![
        "rustc on PATH".into(),
        versions::rustc_on_path().unwrap_or_else(|| "not available".into()),
    ]);
    rows.extend(
        versions::locked_versions()
            .into_iter()
            .map(|(n, v)| vec![n, v]),
    );
    named_table(
        doc,
        "versions",
        ["software", "version"].map(String::from).to_vec(),
        rows,
    );
}

/// Writes every named table as `tables/<name>.csv`.
fn write_tables(doc: &Doc, out: &Path) -> Result<(), ReportError> {
    let dir = out.join("tables");
    std::fs::create_dir_all(&dir).map_err(|e| io_err("create", &dir, e))?;
    for b in &doc.blocks {
        if let Block::Table {
            name: Some(name),
            header,
            rows,
        } = b
        {
            let p = dir.join(format!("{}.csv", slug_of(name)));
            let fail =
                |e: csv::Error| ReportError::Io(format!("cannot write {}: {e}", p.display()));
            let mut w = csv::Writer::from_path(&p).map_err(fail)?;
            let clean = |c: &String| c.replace('`', "");
            w.write_record(header.iter().map(clean)).map_err(fail)?;
            for r in rows {
                w.write_record(r.iter().map(clean)).map_err(fail)?;
            }
            w.flush().map_err(|e| fail(e.into()))?;
        }
    }
    Ok(())
}
