//! The report's fidelity sections: the tuning protocol and the platform fit (read from
//! the calibration result that `slider-twin calibrate` wrote), Table 3 as a prediction
//! (twin against paper with the ratio), the ablations (adaptation off, no payloads, the
//! paper's torque levels, no platform disturbances, the earlier tracking start), the
//! sweeps of each controller's free parameter with the shipped value marked, and the
//! conclusions: each claim of the paper with what the twin finds, every number from a run
//! of this report.
//!
//! Inputs: the report's main runs, the scenarios' TOML, the result file. Outputs: runs in
//! memory (metrics only), figures `figures/<scenario>/sweeps.png|svg`, sections of the
//! document. A run that fails is a row with its reason.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::calibration::scenario_with;
use super::doc::Doc;
use super::figures::{WIDTH_PX, controller_colour, controller_label};
use super::plot::{self, Figure, Item, Panel, padded};
use super::{FigureEntry, Missing, ScenarioRuns, f3, named_table, run_metrics};
use slider_core::control::ControllerKind;
use slider_core::metrics::Metrics;
use slider_core::paper;
use slider_core::scenario::edit::KeyPath;
use slider_sweep::calibrate::search::{LogRange, log_grid};

/// The result file next to the calibration file.
pub const RESULT_FILE: &str = "calibration_result.json";

/// The paper's torque levels (Fig. 12 text): the largest is 0.196 N m.
pub const PAPER_TORQUE_LEVEL_NM: f64 = 0.196;

/// The tracking start an earlier calibration used (0.29 m from the circle's start).
pub const EARLIER_TRACKING_START: [f64; 3] = [0.35, -0.15, 0.4];

/// What one ablation changes.
#[derive(Debug, Clone)]
struct Variant {
    label: &'static str,
    kinds: &'static [ControllerKind],
    sets: Vec<(KeyPath, toml::Value)>,
    tracking_only: bool,
}

const ALL: &[ControllerKind] = &ControllerKind::ALL;
const BLF: &[ControllerKind] = &[ControllerKind::Blf];

fn key(k: &str) -> KeyPath {
    KeyPath::parse(k).expect("a fixed key path")
}

fn variants() -> Vec<Variant> {
    vec![
        Variant {
            label: "BLF, adaptation off (`blf.adaptation = false`)",
            kinds: BLF,
            sets: vec![(key("blf.adaptation"), toml::Value::Boolean(false))],
            tracking_only: false,
        },
        Variant {
            label: "no payload events (`events = []`)",
            kinds: ALL,
            sets: vec![(key("events"), toml::Value::Array(vec![]))],
            tracking_only: false,
        },
        Variant {
            label: "torque capped at the paper's 0.196 N m (`allocation.max_torque_nm`)",
            kinds: ALL,
            sets: vec![(
                key("allocation.max_torque_nm"),
                toml::Value::Float(PAPER_TORQUE_LEVEL_NM),
            )],
            tracking_only: false,
        },
        Variant {
            label: "no platform disturbances (`disturbances = {}`)",
            kinds: ALL,
            sets: vec![(key("disturbances"), toml::Value::Table(toml::Table::new()))],
            tracking_only: false,
        },
        Variant {
            label: "earlier tracking start, 0.29 m from the circle",
            kinds: ALL,
            sets: vec![(
                key("initial.pose"),
                toml::Value::Array(
                    EARLIER_TRACKING_START
                        .iter()
                        .map(|v| toml::Value::Float(*v))
                        .collect(),
                ),
            )],
            tracking_only: true,
        },
    ]
}

/// One swept parameter of one controller.
#[derive(Debug, Clone, Copy)]
struct SweepAxis {
    kind: ControllerKind,
    keys: &'static [&'static str],
    label: &'static str,
    range: (f64, f64),
    per_decade: f64,
}

const SWEEPS: [SweepAxis; 3] = [
    SweepAxis {
        kind: ControllerKind::Blf,
        keys: &["blf.eps"],
        label: "eps",
        range: (1e-3, 1e10),
        per_decade: 1.0,
    },
    SweepAxis {
        kind: ControllerKind::Asmc,
        keys: &["asmc.eps"],
        label: "eps",
        range: (1e-3, 1e10),
        per_decade: 1.0,
    },
    SweepAxis {
        kind: ControllerKind::Pd,
        keys: &[
            "pd.natural_frequency_radps[0]",
            "pd.natural_frequency_radps[1]",
        ],
        label: "omega_n of x and y (rad/s)",
        range: (0.1, 10.0),
        per_decade: 2.0,
    },
];

fn shipped_value(s: &slider_core::scenario::Scenario, kind: ControllerKind) -> f64 {
    match kind {
        ControllerKind::Blf => s.file.blf.eps,
        ControllerKind::Asmc => s.file.asmc.eps,
        ControllerKind::Pd => s.file.pd.natural_frequency_radps[0],
    }
}

/// One ablation or sweep run.
#[derive(Debug, Clone)]
struct Job {
    scenario: usize,
    kind: ControllerKind,
    sets: Vec<(KeyPath, toml::Value)>,
    /// Ablation index, or the sweep axis and value.
    what: JobKind,
}

#[derive(Debug, Clone, Copy)]
enum JobKind {
    Ablation(usize),
    Sweep(usize, f64),
}

/// The runs of these sections.
pub(super) struct Fidelity {
    jobs: Vec<(Job, Result<Metrics, Missing>)>,
    variants: Vec<Variant>,
    result: Result<serde_json::Value, Missing>,
    result_path: PathBuf,
}

fn jobs_for(all: &[ScenarioRuns]) -> Vec<Job> {
    let mut jobs = Vec::new();
    for (i, sr) in all.iter().enumerate() {
        for (v, var) in variants().iter().enumerate() {
            if var.tracking_only && sr.is_holding() {
                continue;
            }
            for &kind in var.kinds {
                jobs.push(Job {
                    scenario: i,
                    kind,
                    sets: var.sets.clone(),
                    what: JobKind::Ablation(v),
                });
            }
        }
        for (a, ax) in SWEEPS.iter().enumerate() {
            let grid = log_grid(
                &LogRange {
                    lo: ax.range.0,
                    hi: ax.range.1,
                },
                ax.per_decade,
            );
            for v in grid {
                jobs.push(Job {
                    scenario: i,
                    kind: ax.kind,
                    sets: ax
                        .keys
                        .iter()
                        .map(|k| (key(k), toml::Value::Float(v)))
                        .collect(),
                    what: JobKind::Sweep(a, v),
                });
            }
        }
    }
    jobs
}

fn sweep_points() -> usize {
    SWEEPS
        .iter()
        .map(|ax| {
            log_grid(
                &LogRange {
                    lo: ax.range.0,
                    hi: ax.range.1,
                },
                ax.per_decade,
            )
            .len()
        })
        .sum()
}

/// How many runs [`run`] makes for `n` scenarios of which `tracking` are not holding runs.
pub(super) fn n_runs_for(n: usize, tracking: usize) -> usize {
    let per = |tracking_too: bool| -> usize {
        variants()
            .iter()
            .filter(|v| tracking_too || !v.tracking_only)
            .map(|v| v.kinds.len())
            .sum::<usize>()
            + sweep_points()
    };
    tracking * per(true) + (n - tracking) * per(false)
}

/// Runs every ablation and sweep (in parallel) and reads the calibration result next to
/// `calibration_file`.
pub(super) fn run(
    all: &[ScenarioRuns],
    calibration_file: Option<&Path>,
    tick: &(dyn Fn() + Sync),
) -> Fidelity {
    let tables: Vec<Result<toml::Table, toml::de::Error>> = all
        .iter()
        .map(|sr| toml::from_str(&sr.scenario.text))
        .collect();
    let jobs: Vec<(Job, Result<Metrics, Missing>)> = jobs_for(all)
        .into_par_iter()
        .map(|j| {
            let sr = &all[j.scenario];
            let m = match &tables[j.scenario] {
                Ok(t) => scenario_with(t, &sr.path, &j.sets)
                    .map_err(Missing::from)
                    .and_then(|s| run_metrics(&slider_sim::run::with_controller(&s, j.kind))),
                Err(e) => Err(Missing::Toml(e.clone())),
            };
            tick();
            (j, m)
        })
        .collect();
    let result_path = calibration_file
        .and_then(|p| p.parent())
        .unwrap_or(Path::new("."))
        .join(RESULT_FILE);
    let shown = || result_path.display().to_string();
    let result = std::fs::read_to_string(&result_path)
        .map_err(|source| Missing::Read {
            path: shown(),
            source,
        })
        .and_then(|t| {
            serde_json::from_str(&t).map_err(|source| Missing::Json {
                path: shown(),
                source,
            })
        });
    Fidelity {
        jobs,
        variants: variants(),
        result,
        result_path,
    }
}

fn rms_pos(m: &Metrics) -> f64 {
    paper::rms_position_m(m)
}

/// A table header from its column names.
fn header(cols: &[&str]) -> Vec<String> {
    cols.iter().map(|c| c.to_string()).collect()
}

fn f2(x: f64) -> String {
    format!("{x:.2}")
}

/// A number as people read it: its shortest form when that is short (`2`, `0.1`, `1e-4`),
/// else 4 significant digits.
fn num(v: &serde_json::Value) -> String {
    match v.as_f64() {
        Some(x) => {
            let short = format!("{x}");
            if short.len() <= 7 {
                short
            } else if x != 0.0 && (x.abs() >= 1e4 || x.abs() < 1e-2) {
                format!("{x:.3e}")
            } else {
                format!("{x:.4}")
            }
        }
        None => v.to_string(),
    }
}

fn list(v: &serde_json::Value) -> String {
    v.as_array()
        .into_iter()
        .flatten()
        .map(|x| format!("`{}`", x.as_str().unwrap_or("?")))
        .collect::<Vec<_>>()
        .join(", ")
}

// ---- the protocol and the fit -----------------------------------------------------------

/// `[tuning]` and `[platform_fit]` as run, with their results.
pub(super) fn protocol_section(doc: &mut Doc, f: &Fidelity) {
    doc.h(1, "Tuning protocol and platform fit");
    let r = match &f.result {
        Ok(r) => r,
        Err(e) => {
            doc.p(format!(
                "No calibration result: {e}. Run `slider-twin calibrate --out {}` to make it.",
                f.result_path.display()
            ));
            return;
        }
    };
    let p = &r["protocol"];
    let w = &p["objective"];
    doc.p(format!(
        "Every controller's free parameters are chosen by one rule, written in the calibration file before any search ran, on the training scenarios only ({}, each run with the seeds {}); the evaluation scenario ({}) is never run by the search. Objective, averaged over the training runs: `J = {} mean_i(RMS_i / rho_ss_i) + {} f_viol + {} delta-V/(m/s)` (six states, RMS over the whole run relative to the steady-state bound; f_viol the share of ticks with any error at or beyond its bound). Search, the same for every controller: a log10 grid of {} points per decade, then Nelder-Mead (argmin) in log10 from the best grid point (at most {} iterations, stop when the costs at the simplex vertices have a standard deviation below {}). The PD is designed from the unloaded mass and inertia (critically damped, only its natural frequencies are free); the BLF and the ASMC know neither (the paper's Assumption 1). Protocol: tune (round 1) on the platform at its start values, fit the platform to Table 2 with the BLF at its round-1 value, tune again (round 2) on the fitted platform; the shipped scenarios carry round 2 and the fitted platform. All searches converged: {}. Runs: {}.",
        list(&p["training"]),
        p["seeds"],
        list(&p["evaluation"]),
        num(&w["error_weight"]),
        num(&w["violation_weight"]),
        num(&w["delta_v_weight_per_mps"]),
        num(&p["search"]["grid_per_decade"]),
        p["search"]["max_iterations"],
        num(&p["search"]["cost_sd_tolerance"]),
        r["converged"],
        r["runs"],
    ));
    let mut rows = Vec::new();
    for round in ["round1", "round2"] {
        for t in r[round].as_array().into_iter().flatten() {
            let keys: Vec<String> = t["keys"]
                .as_array()
                .into_iter()
                .flatten()
                .map(|k| {
                    k.as_array()
                        .into_iter()
                        .flatten()
                        .filter_map(|s| s.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                })
                .collect();
            let values: Vec<String> = t["values"]
                .as_array()
                .into_iter()
                .flatten()
                .map(num)
                .collect();
            rows.push(vec![
                round.replace("round", "round "),
                t["controller"].as_str().unwrap_or("?").to_uppercase(),
                keys.iter()
                    .zip(&values)
                    .map(|(k, v)| format!("`{k}` = {v}"))
                    .collect::<Vec<_>>()
                    .join("; "),
                num(&t["cost"]),
                t["evaluations"].to_string(),
                t["converged"].to_string(),
            ]);
        }
    }
    named_table(
        doc,
        "tuning",
        header(&[
            "round",
            "controller",
            "values",
            "J (training)",
            "evaluations",
            "converged",
        ]),
        rows,
    );
    let fit = &r["fit"];
    let fs = &r["platform_fit"];
    let mut rows = Vec::new();
    for (g, v) in fs["grid"]
        .as_array()
        .into_iter()
        .flatten()
        .zip(fit["grid_values"].as_array().into_iter().flatten())
    {
        rows.push(vec![
            format!("`{}`", g["key"].as_str().unwrap_or("?")),
            "grid".into(),
            g["values"].to_string(),
            v.to_string(),
        ]);
    }
    for (q, v) in fs["parameters"]
        .as_array()
        .into_iter()
        .flatten()
        .zip(fit["values"].as_array().into_iter().flatten())
    {
        let keys: Vec<&str> = q["keys"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|s| s.as_str())
            .collect();
        rows.push(vec![
            format!("`{}`", keys.join("`, `")),
            "Nelder-Mead".into(),
            format!(
                "[{}, {}], start {}",
                num(&q["lo"]),
                num(&q["hi"]),
                num(&q["start"])
            ),
            num(v),
        ]);
    }
    doc.p(format!(
        "Platform fit on the paper's Table 2 (BLF): residual `sqrt(mean(ln(twin/paper)^2))` over the 36 numbers {} (at the start values {}; a residual of 0.69 is a factor 2 on average), {} evaluations, converged: {}.",
        num(&fit["residual"]),
        num(&fit["start_residual"]),
        fit["evaluations"],
        fit["converged"]
    ));
    named_table(
        doc,
        "platform_fit",
        header(&["parameter", "how", "range", "fitted value"]),
        rows,
    );
    let rows: Vec<Vec<String>> = fit["entries"]
        .as_array()
        .into_iter()
        .flatten()
        .map(|e| {
            let paper = e["paper"].as_f64().unwrap_or(f64::NAN);
            let twin = e["twin"].as_f64();
            vec![
                e["load"].as_str().unwrap_or("?").to_string(),
                e["quantity"].as_str().unwrap_or("?").to_string(),
                f3(paper),
                twin.map(f3).unwrap_or_else(|| "failed".into()),
                twin.map(|t| f2(t / paper)).unwrap_or_default(),
            ]
        })
        .collect();
    named_table(
        doc,
        "table2_residuals",
        header(&["load", "quantity", "paper", "twin (fit)", "twin / paper"]),
        rows,
    );
}

// ---- Table 3 as a prediction ----------------------------------------------------------

/// Table 3 of the report's own tracking runs against the paper, with the ratio.
pub(super) fn prediction_section(doc: &mut Doc, all: &[ScenarioRuns]) {
    for sr in all.iter().filter(|s| !s.is_holding()) {
        doc.h(1, format!("Table 3 predicted: `{}`", sr.name()));
        doc.p("Nothing of the tracking run was used to tune a controller or to fit the platform: this table is a prediction. Ratio = twin / paper (1 is a perfect prediction).");
        let mut rows = Vec::new();
        for (k, pr) in [
            (ControllerKind::Blf, &paper::TABLE3[0]),
            (ControllerKind::Asmc, &paper::TABLE3[1]),
        ] {
            let Some(m) = sr.metrics(k) else { continue };
            for (what, t, p) in [
                ("RMS", m.rms, pr.rms),
                ("peak after 15 s", m.peak, pr.peak_after_15s),
            ] {
                let (t, p) = (t.to_array(), p.to_array());
                for (i, st) in ["x", "y", "theta", "vx", "vy", "omega"].iter().enumerate() {
                    rows.push(vec![
                        controller_label(k),
                        format!("{what} {st}"),
                        f3(p[i]),
                        f3(t[i]),
                        f2(t[i] / p[i]),
                    ]);
                }
            }
        }
        if let Some(m) = sr.metrics(ControllerKind::Blf) {
            rows.push(vec![
                "BLF".into(),
                "delta-V (m/s)".into(),
                f2(paper::TRACKING_BLF_DELTA_V_MPS),
                f2(m.delta_v_mps),
                f2(m.delta_v_mps / paper::TRACKING_BLF_DELTA_V_MPS),
            ]);
        }
        named_table(
            doc,
            &format!("prediction_{}", sr.name()),
            header(&["controller", "quantity", "paper", "twin", "twin / paper"]),
            rows,
        );
    }
}

// ---- ablations and sweeps -------------------------------------------------------------

fn metric_cells(m: Result<&Metrics, &dyn std::fmt::Display>) -> Vec<String> {
    match m {
        Ok(m) => vec![
            format!("{:.4}", rms_pos(m)),
            format!("{:.4}", m.rms.theta),
            f2(m.delta_v_mps),
            m.violations.ticks.to_string(),
            m.allocation.saturated_ticks.to_string(),
        ],
        Err(e) => vec![
            format!("failed: {e}"),
            String::new(),
            String::new(),
            String::new(),
            String::new(),
        ],
    }
}

/// The ablation tables (one per scenario) and the sweep figures; returns the figures.
pub(super) fn ablation_section(
    doc: &mut Doc,
    all: &[ScenarioRuns],
    f: &Fidelity,
    out: &Path,
) -> Vec<String> {
    let mut notes = Vec::new();
    doc.h(1, "Ablations and sweeps");
    doc.p("What each part contributes, per scenario and controller: the shipped run, then one change at a time. Columns: RMS position error `sqrt(rms_x^2 + rms_y^2)` (m), RMS heading error (rad), delta-V (m/s), ticks with any error at or beyond its bound, saturated allocations. The sweeps vary each controller's free parameter over its whole range with everything else as shipped (dashed vertical: the shipped value).");
    let header: Vec<String> = header(&[
        "change",
        "controller",
        "RMS position (m)",
        "RMS theta (rad)",
        "delta-V (m/s)",
        "violation ticks",
        "saturated ticks",
    ]);
    for (i, sr) in all.iter().enumerate() {
        doc.h(2, format!("`{}`", sr.name()));
        let mut rows = Vec::new();
        for r in &sr.runs {
            let why = r.error.as_deref().unwrap_or("");
            let m = r.metrics.as_ref().ok_or(&why as &dyn std::fmt::Display);
            let mut row = vec!["as shipped".to_string(), controller_label(r.kind)];
            row.extend(metric_cells(m));
            rows.push(row);
        }
        for (j, m) in f.jobs.iter().filter(|(j, _)| j.scenario == i) {
            if let JobKind::Ablation(v) = j.what {
                let mut row = vec![f.variants[v].label.to_string(), controller_label(j.kind)];
                row.extend(metric_cells(
                    m.as_ref().map_err(|e| e as &dyn std::fmt::Display),
                ));
                rows.push(row);
            }
        }
        named_table(
            doc,
            &format!("ablations_{}", sr.name()),
            header.clone(),
            rows,
        );
        match sweep_figure(sr, i, f) {
            Some(fig) => {
                let rel = PathBuf::from("figures").join(sr.name());
                let dir = out.join(&rel);
                let written = std::fs::create_dir_all(&dir)
                    .map_err(|e| e.to_string())
                    .and_then(|_| {
                        plot::write_figure(&fig, &dir, "sweeps").map_err(|e| e.to_string())
                    });
                match written {
                    Ok(()) => {
                        let e = FigureEntry {
                            png: rel.join("sweeps.png"),
                            svg: rel.join("sweeps.svg"),
                            caption: "Each controller's free parameter swept with everything else as shipped: RMS position error, delta-V and violation ticks (rows: BLF and ASMC against eps, PD against its x/y natural frequency; dashed: the shipped value).".into(),
                        };
                        doc.figure(e.caption, e.png, Some(e.svg));
                    }
                    Err(e) => notes.push(format!("sweep figure of {}: {e}", sr.name())),
                }
            }
            None => notes.push(format!("sweep figure of {}: no run succeeded", sr.name())),
        }
    }
    notes
}

fn sweep_figure(sr: &ScenarioRuns, i: usize, f: &Fidelity) -> Option<Figure> {
    type Metric = (&'static str, fn(&Metrics) -> f64);
    let metrics: [Metric; 3] = [
        ("RMS position (m)", rms_pos),
        ("delta-V (m/s)", |m| m.delta_v_mps),
        ("violation ticks", |m| m.violations.ticks as f64),
    ];
    let mut panels = Vec::new();
    let mut any = false;
    for row in [&[0usize, 1][..], &[2][..]] {
        for (title, get) in metrics {
            let mut items = Vec::new();
            let mut xs = Vec::new();
            let mut ys = Vec::new();
            for &a in row {
                let ax = SWEEPS[a];
                let pts: Vec<(f64, f64)> = f
                    .jobs
                    .iter()
                    .filter_map(|(j, m)| match (j.what, m) {
                        (JobKind::Sweep(b, v), Ok(m)) if j.scenario == i && b == a => {
                            Some((v.log10(), get(m)))
                        }
                        _ => None,
                    })
                    .collect();
                any |= !pts.is_empty();
                xs.extend(pts.iter().map(|p| p.0));
                ys.extend(pts.iter().map(|p| p.1));
                let colour = controller_colour(ax.kind);
                items.push(Item::Line {
                    points: pts.clone(),
                    colour,
                    width: 2,
                    dashed: false,
                    label: Some(controller_label(ax.kind)),
                });
                items.push(Item::Markers {
                    points: pts,
                    colour,
                    label: None,
                });
                let v = shipped_value(&sr.scenario, ax.kind).log10();
                xs.push(v);
                items.push(Item::VLine {
                    x: v,
                    colour,
                    text: Some("shipped".into()),
                    label: None,
                });
            }
            let x_label = format!("log10 {}", SWEEPS[row[0]].label);
            let (x0, x1) = bounds(&xs);
            let (y0, y1) = bounds(&ys);
            panels.push(Panel {
                title: title.into(),
                x_label,
                y_label: title.into(),
                x_range: padded(x0, x1, 0.03),
                y_range: padded(y0.min(0.0), y1, 0.08),
                y_log: false,
                items,
                legend: true,
                equal_aspect: false,
                x_ticks: Vec::new(),
                y_ticks: Vec::new(),
            });
        }
    }
    any.then(|| Figure {
        title: format!("{}: each controller's free parameter swept", sr.name()),
        width: WIDTH_PX,
        height: 900,
        cols: 3,
        panels,
    })
}

fn bounds(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo.is_finite() && hi.is_finite() {
        if hi > lo {
            (lo, hi)
        } else {
            (lo - 1.0, hi + 1.0)
        }
    } else {
        (0.0, 1.0)
    }
}

// ---- conclusions ----------------------------------------------------------------------

/// A claim's verdict.
fn verdict(holds: bool, partly: bool) -> &'static str {
    if holds {
        "holds in the twin"
    } else if partly {
        "holds only in part in the twin"
    } else {
        "does not hold in the twin"
    }
}

/// Relative change below which an ablation "changes nothing measurable".
pub const NEGLIGIBLE_CHANGE: f64 = 0.05;

fn ablation<'a>(
    f: &'a Fidelity,
    scenario: usize,
    label_start: &str,
    kind: ControllerKind,
) -> Option<&'a Metrics> {
    f.jobs.iter().find_map(|(j, m)| match (j.what, m) {
        (JobKind::Ablation(v), Ok(m))
            if j.scenario == scenario
                && j.kind == kind
                && f.variants[v].label.starts_with(label_start) =>
        {
            Some(m)
        }
        _ => None,
    })
}

/// Each claim of the paper with the twin's numbers (all from this report's runs) and a
/// verdict by a rule written here.
pub(super) fn conclusions_section(doc: &mut Doc, all: &[ScenarioRuns], f: &Fidelity) {
    doc.h(1, "Conclusions");
    doc.p(format!(
        "Each claim of the paper against what the twin finds under the protocol above (every number from this report's runs; the rule of each verdict is in its row; \"nothing measurable\" means a change below {:.0} %).",
        100.0 * NEGLIGIBLE_CHANGE
    ));
    let mut rows: Vec<Vec<String>> = Vec::new();
    let holds_idx: Vec<usize> = (0..all.len()).filter(|&i| all[i].is_holding()).collect();
    // 1. BLF keeps every bound.
    let blf_viol: Vec<(String, usize)> = all
        .iter()
        .filter_map(|s| {
            s.metrics(ControllerKind::Blf)
                .map(|m| (s.name().to_string(), m.violations.ticks))
        })
        .collect();
    let total: usize = blf_viol.iter().map(|v| v.1).sum();
    rows.push(vec![
        "The BLF keeps every error inside its bound (Theorem 1; Tables 2, 3)".into(),
        "no violation".into(),
        blf_viol
            .iter()
            .map(|(n, t)| format!("{n}: {t} ticks"))
            .collect::<Vec<_>>()
            .join("; "),
        "holds if 0 ticks in every scenario".into(),
        verdict(total == 0, false).into(),
    ]);
    for (ti, tr) in all.iter().enumerate().filter(|(_, s)| !s.is_holding()) {
        let (Some(b), Some(a)) = (
            tr.metrics(ControllerKind::Blf),
            tr.metrics(ControllerKind::Asmc),
        ) else {
            continue;
        };
        let n = tr.name();
        // 2. ASMC leaves the bounds.
        rows.push(vec![
            format!("The ASMC leaves the bounds several times (`{n}`)"),
            "\"violates the error bounds by high margins\"".into(),
            format!(
                "{} ticks ({:.1} % of the run)",
                a.violations.ticks,
                100.0 * a.violations.time_fraction
            ),
            "holds if more than 0 ticks".into(),
            verdict(a.violations.ticks > 0, false).into(),
        ]);
        // 3. BLF better RMS.
        let ix = paper::improvement_pct(b.rms.x, a.rms.x);
        let iy = paper::improvement_pct(b.rms.y, a.rms.y);
        let it = paper::improvement_pct(b.rms.theta, a.rms.theta);
        let p = paper::TABLE3_RMS_IMPROVEMENT_PCT;
        rows.push(vec![
            format!("The BLF tracks better than the ASMC (RMS, `{n}`)"),
            format!(
                "improvement x {:.1} %, y {:.1} %, theta {:.1} %",
                p.x, p.y, p.theta
            ),
            format!("x {ix:.1} %, y {iy:.1} %, theta {it:.1} %"),
            "holds if all three > 0; in part if x and y > 0".into(),
            verdict(ix > 0.0 && iy > 0.0 && it > 0.0, ix > 0.0 && iy > 0.0).into(),
        ]);
        // 4. delta-V.
        let r = b.delta_v_mps / paper::TRACKING_BLF_DELTA_V_MPS;
        rows.push(vec![
            format!("The BLF's delta-V for the manoeuvre (`{n}`)"),
            format!("{:.2} m/s", paper::TRACKING_BLF_DELTA_V_MPS),
            format!(
                "{:.2} m/s (ratio {r:.2}); ASMC {:.2} m/s",
                b.delta_v_mps, a.delta_v_mps
            ),
            "holds if the ratio is within [0.5, 2]".into(),
            verdict((0.5..=2.0).contains(&r), false).into(),
        ]);
        // 5. Adaptation matters.
        if let Some(off) = ablation(f, ti, "BLF, adaptation off", ControllerKind::Blf) {
            let (on_p, off_p) = (rms_pos(b), rms_pos(off));
            let change = (off_p - on_p) / on_p;
            let (on_t, off_t) = (b.rms.theta, off.rms.theta);
            let change_t = (off_t - on_t) / on_t;
            let more_viol = off.violations.ticks > b.violations.ticks;
            rows.push(vec![
                format!("The adaptive term is what handles the unknown payloads (Remark 4, `{n}`)"),
                "adaptive gains \"adapt quickly to match up for the variation in the dynamics\"".into(),
                format!(
                    "RMS position {on_p:.4} m with adaptation, {off_p:.4} m without ({:+.1} %); RMS theta {on_t:.4} and {off_t:.4} rad ({:+.1} %); violation ticks {} and {}",
                    100.0 * change,
                    100.0 * change_t,
                    b.violations.ticks,
                    off.violations.ticks
                ),
                format!(
                    "holds if switching adaptation off worsens RMS position and RMS theta by more than {0:.0} % or adds violations; in part if only one worsens by more than {0:.0} %",
                    100.0 * NEGLIGIBLE_CHANGE
                ),
                verdict(
                    (change > NEGLIGIBLE_CHANGE && change_t > NEGLIGIBLE_CHANGE) || more_viol,
                    change > NEGLIGIBLE_CHANGE || change_t > NEGLIGIBLE_CHANGE,
                )
                .into(),
            ]);
        }
        // 6. Payloads matter for the BLF.
        if let Some(np) = ablation(f, ti, "no payload events", ControllerKind::Blf) {
            let (with, without) = (rms_pos(b), rms_pos(np));
            let change = (with - without) / without;
            rows.push(vec![
                format!("The payload changes are a hard test for the controller (`{n}`)"),
                "\"rapid variation in the system dynamics\"; the ASMC \"deviates heavily\" when the first payload is added".into(),
                format!("BLF RMS position {with:.4} m with the payloads, {without:.4} m without ({:+.1} %)", 100.0 * change),
                format!("holds if the payloads worsen the BLF's RMS position by more than {:.0} %", 100.0 * NEGLIGIBLE_CHANGE),
                verdict(change > NEGLIGIBLE_CHANGE, false).into(),
            ]);
        }
        // 7. A non-adaptive controller fails where payloads change.
        if let Some(pd) = tr.metrics(ControllerKind::Pd) {
            rows.push(vec![
                format!("A non-adaptive controller approaches the bounds when payloads change, so it is not compared (section 5.2, `{n}`)"),
                "not measured in the paper".into(),
                format!(
                    "fixed-gain PD designed for the unloaded Slider: RMS position {:.4} m, {} violation ticks; BLF {:.4} m, {} ticks",
                    rms_pos(pd),
                    pd.violations.ticks,
                    rms_pos(b),
                    b.violations.ticks
                ),
                "holds if the PD leaves a bound or tracks worse than the BLF".into(),
                verdict(pd.violations.ticks > 0 || rms_pos(pd) > rms_pos(b), false).into(),
            ]);
        }
    }
    // 8. Holding across loads.
    let hold: Vec<(&str, f64)> = holds_idx
        .iter()
        .filter_map(|&i| {
            all[i]
                .metrics(ControllerKind::Blf)
                .map(|m| (all[i].name(), rms_pos(m)))
        })
        .collect();
    if hold.len() >= 2 {
        let lo = hold.iter().map(|h| h.1).fold(f64::INFINITY, f64::min);
        let hi = hold.iter().map(|h| h.1).fold(0.0, f64::max);
        let pp: Vec<f64> = paper::TABLE2
            .iter()
            .map(|r| r.rms.x.hypot(r.rms.y))
            .collect();
        let (plo, phi) = (
            pp.iter().copied().fold(f64::INFINITY, f64::min),
            pp.iter().copied().fold(0.0, f64::max),
        );
        rows.push(vec![
            "Holding: the BLF's performance \"does not deviate much\" across loads (Table 2)"
                .into(),
            format!(
                "RMS position from {plo:.3} to {phi:.3} m (ratio {:.2})",
                phi / plo
            ),
            format!(
                "{} (ratio {:.2})",
                hold.iter()
                    .map(|(n, v)| format!("{n} {v:.3} m"))
                    .collect::<Vec<_>>()
                    .join(", "),
                hi / lo
            ),
            "holds if the twin's ratio is at most the paper's".into(),
            verdict(hi / lo <= phi / plo, false).into(),
        ]);
    }
    named_table(
        doc,
        "conclusions",
        header(&["claim of the paper", "paper", "twin", "rule", "verdict"]),
        rows,
    );
}
