//! One row per case (`sweep.csv`), read back for merges, and the statistics of
//! `summary.md`. Everything here is computed from the rows in case order, so a sweep,
//! the same sweep on other threads and its merged shards give the same bytes.

use slider_core::metrics::Metrics;
use slider_doc::doc::{Doc, markdown_table};

use super::spec::{Dist, ParamKind, SweepSpec, TAIL_COLUMNS};

/// How a case ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Ran to the end with finite metrics.
    Ok,
    /// Its scenario was refused (a key could not be set, or validation failed).
    Invalid,
    /// It was valid but did not finish: a non-finite value, a panic, or a non-finite metric.
    Failed,
}

impl Status {
    /// The `status` cell: `ok`, `invalid` or `failed`.
    pub fn as_str(self) -> &'static str {
        match self {
            Status::Ok => "ok",
            Status::Invalid => "invalid",
            Status::Failed => "failed",
        }
    }

    /// The status of a `status` cell; `None` for any other text.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "ok" => Some(Status::Ok),
            "invalid" => Some(Status::Invalid),
            "failed" => Some(Status::Failed),
            _ => None,
        }
    }
}

/// The metrics of one case, as `sweep.csv` holds them (see [`Metrics`] for their
/// meaning; the six-element arrays are x, y, theta, vx, vy, omega).
#[derive(Debug, Clone, PartialEq)]
pub struct RowMetrics {
    /// Control ticks run.
    pub ticks: usize,
    /// RMS errors over the run (m, m, rad, m/s, m/s, rad/s).
    pub rms: [f64; 6],
    /// Peak absolute errors after `metrics.peak_after_s` (same units).
    pub peak: [f64; 6],
    /// Delta-V spent (m/s).
    pub delta_v_mps: f64,
    /// Ticks with any error at or beyond its bound.
    pub violation_ticks: usize,
    /// Those ticks over all ticks.
    pub violation_time_fraction: f64,
    /// Violation ticks of each state.
    pub violation_ticks_per_state: [usize; 6],
    /// Ticks whose command the thrusters could not give.
    pub saturated_ticks: usize,
    /// Allocation solver answers other than "solved".
    pub solver_failures: u64,
}

impl RowMetrics {
    /// The row's metrics of a run's [`Metrics`].
    pub fn of(m: &Metrics) -> Self {
        let v = &m.violations;
        RowMetrics {
            ticks: m.ticks,
            rms: m.rms.to_array(),
            peak: m.peak.to_array(),
            delta_v_mps: m.delta_v_mps,
            violation_ticks: v.ticks,
            violation_time_fraction: v.time_fraction,
            violation_ticks_per_state: [
                v.x.ticks,
                v.y.ticks,
                v.theta.ticks,
                v.vx.ticks,
                v.vy.ticks,
                v.omega.ticks,
            ],
            saturated_ticks: m.allocation.saturated_ticks,
            solver_failures: m.allocation.solver_failures,
        }
    }

    /// RMS of the position error's norm, `sqrt(rms_x^2 + rms_y^2)` (m).
    pub fn rms_position_m(&self) -> f64 {
        (self.rms[0] * self.rms[0] + self.rms[1] * self.rms[1]).sqrt()
    }

    /// The floating-point metrics with their column names.
    fn floats(&self) -> Vec<(&'static str, f64)> {
        let mut v = vec![
            ("rms_x_m", self.rms[0]),
            ("rms_y_m", self.rms[1]),
            ("rms_theta_rad", self.rms[2]),
            ("rms_vx_mps", self.rms[3]),
            ("rms_vy_mps", self.rms[4]),
            ("rms_omega_radps", self.rms[5]),
        ];
        let peak = [
            "peak_x_m",
            "peak_y_m",
            "peak_theta_rad",
            "peak_vx_mps",
            "peak_vy_mps",
            "peak_omega_radps",
        ];
        v.extend(peak.iter().zip(self.peak).map(|(n, x)| (*n, x)));
        v.push(("delta_v_mps", self.delta_v_mps));
        v.push(("violation_time_fraction", self.violation_time_fraction));
        v
    }

    /// The first metric that is NaN or infinite.
    pub fn first_non_finite(&self) -> Option<(&'static str, f64)> {
        self.floats().into_iter().find(|(_, x)| !x.is_finite())
    }

    /// The cells from `ticks` on, in [`TAIL_COLUMNS`] order. A metric that is not finite
    /// (only a `failed` row has one) is an empty cell, so no NaN or infinity reaches
    /// `sweep.csv`, `sweep.parquet` (null there) or `sweep.progress`; the row's `reason`
    /// names the metric and its value.
    fn cells(&self) -> Vec<String> {
        let f = |x: f64| {
            if x.is_finite() {
                format!("{x}")
            } else {
                String::new()
            }
        };
        let mut c = vec![self.ticks.to_string()];
        c.push(f(self.rms[0]));
        c.push(f(self.rms[1]));
        c.push(f(self.rms_position_m()));
        c.extend(self.rms[2..].iter().map(|x| f(*x)));
        c.extend(self.peak.iter().map(|x| f(*x)));
        c.push(f(self.delta_v_mps));
        c.push(self.violation_ticks.to_string());
        c.push(f(self.violation_time_fraction));
        c.extend(self.violation_ticks_per_state.iter().map(|n| n.to_string()));
        c.push(self.saturated_ticks.to_string());
        c.push(self.solver_failures.to_string());
        c
    }

    fn from_cells(c: &[&str]) -> Result<Self, CellError> {
        let bad = |i: usize, want| CellError {
            column: TAIL_COLUMNS[i + 3],
            value: c[i].to_string(),
            want,
        };
        // an empty metric cell is one that was not finite (see `cells`); it reads as NaN
        // in memory, which `row_from_cells` refuses for an ok row
        let f = |i: usize| match c[i] {
            "" => Ok(f64::NAN),
            s => s.parse::<f64>().map_err(|_| bad(i, "a number")),
        };
        let u = |i: usize| c[i].parse::<usize>().map_err(|_| bad(i, "a count"));
        Ok(RowMetrics {
            ticks: u(0)?,
            rms: [f(1)?, f(2)?, f(4)?, f(5)?, f(6)?, f(7)?],
            peak: [f(8)?, f(9)?, f(10)?, f(11)?, f(12)?, f(13)?],
            delta_v_mps: f(14)?,
            violation_ticks: u(15)?,
            violation_time_fraction: f(16)?,
            violation_ticks_per_state: [u(17)?, u(18)?, u(19)?, u(20)?, u(21)?, u(22)?],
            saturated_ticks: u(23)?,
            solver_failures: u(24)? as u64,
        })
    }
}

/// A metric cell of `sweep.csv` that is not what its column holds.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("`{column}` = {value:?} is not {want}")]
pub struct CellError {
    /// The column.
    pub column: &'static str,
    /// The cell as written.
    pub value: String,
    /// What it must be (`a number`, `a count`).
    pub want: &'static str,
}

/// One row of `sweep.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseRow {
    /// The case number, from 0.
    pub case: usize,
    /// The scenario `seed` the case ran with.
    pub seed: String,
    /// The values of the parameters that have a column, in order.
    pub params: Vec<String>,
    /// The scenario's `controller` (as written, also for an invalid case).
    pub controller: String,
    /// How the case ended.
    pub status: Status,
    /// Why the case is invalid or failed (one line); empty when ok.
    pub reason: String,
    /// Present when the run finished (also for a failed case with a non-finite metric).
    pub metrics: Option<RowMetrics>,
}

impl CaseRow {
    /// The row as CSV fields, in [`SweepSpec::header`] order.
    pub fn record(&self) -> Vec<String> {
        let mut r = vec![self.case.to_string(), self.seed.clone()];
        r.extend(self.params.iter().cloned());
        r.push(self.controller.clone());
        r.push(self.status.as_str().into());
        r.push(self.reason.clone());
        match &self.metrics {
            Some(m) => r.extend(m.cells()),
            None => r.extend((3..TAIL_COLUMNS.len()).map(|_| String::new())),
        }
        r
    }

    /// Whether the run had any tick with an error at or beyond its bound.
    pub fn violated(&self) -> bool {
        self.metrics.as_ref().is_some_and(|m| m.violation_ticks > 0)
    }

    /// The metrics of an `ok` row; `None` for any other.
    pub fn ok_metrics(&self) -> Option<&RowMetrics> {
        if self.status == Status::Ok {
            self.metrics.as_ref()
        } else {
            None
        }
    }
}

/// Collapses a multi-line message (TOML errors draw carets) into one line.
pub fn one_line(s: &str) -> String {
    s.lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && *l != "|")
        .collect::<Vec<_>>()
        .join(" / ")
}

/// `sweep.csv` text: the header and the rows in the order given.
pub fn csv_text(spec: &SweepSpec, rows: &[CaseRow]) -> String {
    let mut w = csv::WriterBuilder::new().from_writer(Vec::new());
    w.write_record(spec.header()).expect("write to memory");
    for r in rows {
        w.write_record(r.record()).expect("write to memory");
    }
    String::from_utf8(w.into_inner().expect("flush to memory")).expect("CSV of UTF-8 cells")
}

/// Why `sweep.csv` text cannot be read back.
#[derive(Debug, thiserror::Error)]
pub enum CsvError {
    /// Not CSV (the reader's message).
    #[error("{shown}: {reason}")]
    Csv {
        /// The file, as shown in messages.
        shown: String,
        /// The CSV reader's message.
        reason: String,
    },
    /// The header is not the sweep's.
    #[error(
        "{shown}: the columns are not those of sweep `{sweep}` (expected {expected} columns starting {start:?})"
    )]
    Columns {
        /// The file, as shown in messages.
        shown: String,
        /// The sweep's name.
        sweep: String,
        /// Columns the sweep's header has.
        expected: usize,
        /// Its first (up to four) column names.
        start: Vec<String>,
    },
    /// A cell that is not what its column holds.
    #[error("{shown}, line {line}: {what}")]
    Row {
        /// The file, as shown in messages.
        shown: String,
        /// The CSV line.
        line: u64,
        /// What is wrong with the cells.
        what: String,
    },
}

/// Reads `sweep.csv` text written for `spec`; `shown` names it in messages. A row whose
/// status is `ok` must have finite metrics (that is what `ok` means, and the summary and
/// plots use ok rows only), so a NaN or an infinity there is refused naming the column.
pub fn read_csv_text(spec: &SweepSpec, text: &str, shown: &str) -> Result<Vec<CaseRow>, CsvError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let csv_err = |e: csv::Error| CsvError::Csv {
        shown: shown.to_string(),
        reason: e.to_string(),
    };
    let header: Vec<String> = rdr
        .headers()
        .map_err(csv_err)?
        .iter()
        .map(str::to_string)
        .collect();
    let want = spec.header();
    if header != want {
        return Err(CsvError::Columns {
            shown: shown.to_string(),
            sweep: spec.name.clone(),
            expected: want.len(),
            start: want[..want.len().min(4)].to_vec(),
        });
    }
    let np = spec.columns().len();
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(csv_err)?;
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let c: Vec<&str> = rec.iter().collect();
        rows.push(row_from_cells(np, &c).map_err(|e| CsvError::Row {
            shown: shown.to_string(),
            line,
            what: e.0,
        })?);
    }
    Ok(rows)
}

/// What is wrong with the cells of a row (one line, naming the column and value).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct BadRow(pub String);

/// A row from its cells in [`SweepSpec::header`] order (`np` parameter columns), with the
/// checks of [`read_csv_text`]; the error says what is wrong with the cells.
pub fn row_from_cells(np: usize, c: &[&str]) -> Result<CaseRow, BadRow> {
    if c.len() != 2 + np + TAIL_COLUMNS.len() {
        return Err(BadRow(format!(
            "{} cells where the sweep has {} columns",
            c.len(),
            2 + np + TAIL_COLUMNS.len()
        )));
    }
    let case = c[0]
        .parse::<usize>()
        .map_err(|_| BadRow(format!("case {:?} is not an index", c[0])))?;
    let tail = &c[2 + np..];
    let status = Status::parse(tail[1])
        .ok_or_else(|| BadRow(format!("status {:?} is not ok, invalid or failed", tail[1])))?;
    let metrics = if tail[3].is_empty() {
        None
    } else {
        Some(RowMetrics::from_cells(&tail[3..]).map_err(|e| BadRow(e.to_string()))?)
    };
    if status == Status::Ok
        && let Some((name, v)) = metrics.as_ref().and_then(|m| m.first_non_finite())
    {
        return Err(BadRow(format!(
            "case {case} has status ok but `{name}` is {}",
            if v.is_nan() {
                "empty or NaN".to_string()
            } else {
                format!("{v}, not finite")
            }
        )));
    }
    Ok(CaseRow {
        case,
        seed: c[1].to_string(),
        params: c[2..2 + np].iter().map(|s| s.to_string()).collect(),
        controller: tail[0].to_string(),
        status,
        reason: tail[2].to_string(),
        metrics,
    })
}

// ---------------------------------------------------------------- statistics

/// Distribution of one metric over a set of runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stats {
    /// Number of values.
    pub n: usize,
    /// Their mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// 5th percentile ([`percentile`]).
    pub p5: f64,
    /// 50th percentile.
    pub median: f64,
    /// 25th percentile.
    pub p25: f64,
    /// 75th percentile.
    pub p75: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest value.
    pub max: f64,
}

/// Percentile `p` (0 to 1) of sorted values by linear interpolation between the closest
/// ranks (rank `p (n - 1)`, the "type 7" definition of R and NumPy's default).
pub fn percentile(sorted: &[f64], p: f64) -> f64 {
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo])
}

/// Statistics of the values (in the order given for the mean); `None` when empty.
pub fn stats(values: &[f64]) -> Option<Stats> {
    if values.is_empty() {
        return None;
    }
    let mut s = values.to_vec();
    s.sort_by(f64::total_cmp);
    Some(Stats {
        n: s.len(),
        mean: values.iter().sum::<f64>() / values.len() as f64,
        min: s[0],
        p5: percentile(&s, 0.05),
        p25: percentile(&s, 0.25),
        median: percentile(&s, 0.5),
        p75: percentile(&s, 0.75),
        p95: percentile(&s, 0.95),
        max: s[s.len() - 1],
    })
}

/// A metric summarised per controller: label, unit, and how to get it from a row.
pub struct MetricDef {
    /// Its key (a `sweep.csv` column or a derived name such as `rms_position_m`).
    pub key: &'static str,
    /// Its name in the tables.
    pub label: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// Its value in a row.
    pub get: fn(&RowMetrics) -> f64,
}

/// The metrics of `summary.md`'s distribution tables.
pub const SUMMARY_METRICS: [MetricDef; 9] = [
    MetricDef {
        key: "rms_position_m",
        label: "RMS position error",
        unit: "m",
        get: |m| m.rms_position_m(),
    },
    MetricDef {
        key: "rms_x_m",
        label: "RMS e_x",
        unit: "m",
        get: |m| m.rms[0],
    },
    MetricDef {
        key: "rms_y_m",
        label: "RMS e_y",
        unit: "m",
        get: |m| m.rms[1],
    },
    MetricDef {
        key: "rms_theta_rad",
        label: "RMS e_theta",
        unit: "rad",
        get: |m| m.rms[2],
    },
    MetricDef {
        key: "peak_x_m",
        label: "peak abs e_x",
        unit: "m",
        get: |m| m.peak[0],
    },
    MetricDef {
        key: "peak_y_m",
        label: "peak abs e_y",
        unit: "m",
        get: |m| m.peak[1],
    },
    MetricDef {
        key: "peak_theta_rad",
        label: "peak abs e_theta",
        unit: "rad",
        get: |m| m.peak[2],
    },
    MetricDef {
        key: "delta_v_mps",
        label: "delta-V",
        unit: "m/s",
        get: |m| m.delta_v_mps,
    },
    MetricDef {
        key: "violation_time_fraction",
        label: "violation time fraction",
        unit: "",
        get: |m| m.violation_time_fraction,
    },
];

/// A number with four significant digits (fixed notation between 1e-3 and 1e5).
pub fn sig4(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}

/// The controllers of the rows in order of first appearance.
pub fn controllers(rows: &[CaseRow]) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for r in rows {
        if !out.contains(&r.controller) {
            out.push(r.controller.clone());
        }
    }
    out
}

fn rate(k: usize, n: usize) -> String {
    if n == 0 {
        "-".into()
    } else {
        format!("{:.1}% ({k}/{n})", 100.0 * k as f64 / n as f64)
    }
}

/// Mean violation time fraction of the runs, as a percentage of the run.
fn mean_pct(ok: &[&RowMetrics]) -> String {
    let v: Vec<f64> = ok.iter().map(|m| m.violation_time_fraction).collect();
    stats(&v)
        .map(|s| format!("{:.1}%", 100.0 * s.mean))
        .unwrap_or_else(|| "-".into())
}

fn cells(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// The per-controller overview table: runs by status, violation rate, and the means of
/// RMS position, peaks and delta-V (header, rows).
pub fn overview(rows: &[CaseRow]) -> (Vec<String>, Vec<Vec<String>>) {
    let header = cells(&[
        "controller",
        "runs",
        "ok",
        "invalid",
        "failed",
        "violation rate",
        "violation time mean",
        "RMS position mean (m)",
        "RMS e_theta mean (rad)",
        "peak e_x mean (m)",
        "peak e_y mean (m)",
        "delta-V mean (m/s)",
    ]);
    let mut out = Vec::new();
    for c in controllers(rows) {
        let mine: Vec<&CaseRow> = rows.iter().filter(|r| r.controller == c).collect();
        let count = |st: Status| mine.iter().filter(|r| r.status == st).count();
        let ok: Vec<&RowMetrics> = mine.iter().filter_map(|r| r.ok_metrics()).collect();
        let viol = ok.iter().filter(|m| m.violation_ticks > 0).count();
        let mean = |f: fn(&RowMetrics) -> f64| -> String {
            let v: Vec<f64> = ok.iter().map(|m| f(m)).collect();
            stats(&v)
                .map(|s| sig4(s.mean))
                .unwrap_or_else(|| "-".into())
        };
        out.push(vec![
            if c.is_empty() {
                "(none)".into()
            } else {
                c.clone()
            },
            mine.len().to_string(),
            ok.len().to_string(),
            count(Status::Invalid).to_string(),
            count(Status::Failed).to_string(),
            rate(viol, ok.len()),
            mean_pct(&ok),
            mean(|m| m.rms_position_m()),
            mean(|m| m.rms[2]),
            mean(|m| m.peak[0]),
            mean(|m| m.peak[1]),
            mean(|m| m.delta_v_mps),
        ]);
    }
    (header, out)
}

/// The per-controller overview table as Markdown (printed at the end of a sweep).
pub fn overview_table(rows: &[CaseRow]) -> String {
    let (header, body) = overview(rows);
    markdown_table(&header, &body)
}

/// How a parameter varies, for the summary's list.
fn param_how(kind: &ParamKind) -> String {
    match kind {
        ParamKind::Axis(l) => {
            let labels: Vec<&str> = l.iter().map(|l| l.label.as_str()).collect();
            if labels.len() <= 12 {
                format!("grid {}", labels.join(", "))
            } else {
                format!(
                    "grid of {} values, {} to {}",
                    labels.len(),
                    labels[0],
                    labels[labels.len() - 1]
                )
            }
        }
        ParamKind::Draw { dist, .. } => match dist {
            Dist::Uniform { low, high } => format!("uniform in [{low}, {high})"),
            Dist::Normal {
                mean,
                std,
                min,
                max,
            } => format!("normal mean {mean} std {std}, clamped to [{min}, {max}]"),
            Dist::Choice(v) => format!("one of {} values, uniformly", v.len()),
        },
    }
}

/// `summary.md`, written by the document writer ([`slider_doc::doc`]): the sweep, the
/// per-controller overview, each controller's distributions over its ok runs, a table
/// per grid axis of 2 to 24 levels, and the cases that did not run to the end (at most
/// 50 listed).
pub fn summary_md(spec: &SweepSpec, hash: &str, rows: &[CaseRow]) -> String {
    summary_doc(spec, hash, rows).to_markdown()
}

/// The summary as a document.
pub fn summary_doc(spec: &SweepSpec, hash: &str, rows: &[CaseRow]) -> Doc {
    let mut d = Doc {
        title: format!("Sweep `{}`", spec.name),
        blocks: Vec::new(),
    };
    if !spec.description.is_empty() {
        d.p(spec.description.clone());
    }
    let count = |st: Status| rows.iter().filter(|r| r.status == st).count();
    d.p(format!(
        "Base scenario `{}`, sweep seed {}, {} cases ({} grid points x {} samples), sweep hash `{hash}`.\nStatus: {} ok, {} invalid, {} failed.",
        spec.scenario,
        spec.seed,
        rows.len(),
        spec.grid_points(),
        spec.samples,
        count(Status::Ok),
        count(Status::Invalid),
        count(Status::Failed)
    ));
    if !spec.params.is_empty() {
        d.p("Parameters:");
        let list: Vec<String> = spec
            .params
            .iter()
            .map(|p| format!("- `{}`: {}", p.name, param_how(&p.kind)))
            .collect();
        d.p(list.join("\n"));
    }
    d.h(1, "Per controller");
    let (header, body) = overview(rows);
    d.table(header, body);
    d.p("Violation rate: share of the controller's ok runs with at least one tick where an error (position, heading or a rate) was at or beyond its bound; violation time: the mean share of a run's ticks with such an error. Means and distributions are over ok runs only.");
    for c in controllers(rows) {
        let ok: Vec<&RowMetrics> = rows
            .iter()
            .filter(|r| r.controller == c)
            .filter_map(|r| r.ok_metrics())
            .collect();
        d.h(1, format!("`{c}`: distributions over {} ok runs", ok.len()));
        if ok.is_empty() {
            d.p("No ok runs.");
            continue;
        }
        let header = cells(&[
            "metric", "unit", "mean", "min", "p5", "median", "p95", "max",
        ]);
        let body = SUMMARY_METRICS
            .iter()
            .map(|m| {
                let v: Vec<f64> = ok.iter().map(|r| (m.get)(r)).collect();
                let st = stats(&v).expect("not empty");
                vec![
                    m.label.to_string(),
                    m.unit.to_string(),
                    sig4(st.mean),
                    sig4(st.min),
                    sig4(st.p5),
                    sig4(st.median),
                    sig4(st.p95),
                    sig4(st.max),
                ]
            })
            .collect();
        d.table(header, body);
    }
    // breakdown over each grid axis with a column and few levels
    for (pi, p) in spec.params.iter().enumerate() {
        let (Some(col), ParamKind::Axis(levels)) = (&p.column, &p.kind) else {
            continue;
        };
        if levels.len() < 2 || levels.len() > 24 {
            continue;
        }
        let ci = spec.params[..pi]
            .iter()
            .filter(|q| q.column.is_some())
            .count();
        d.h(1, format!("By `{col}`"));
        let header = cells(&[
            col,
            "controller",
            "ok",
            "violation rate",
            "violation time mean",
            "RMS position mean (m)",
            "peak e_x mean (m)",
            "peak e_y mean (m)",
            "delta-V mean (m/s)",
        ]);
        let mut body = Vec::new();
        for l in levels {
            for c in controllers(rows) {
                let at_level = |r: &&CaseRow| r.controller == c && r.params[ci] == l.label;
                let n_all = rows.iter().filter(at_level).count();
                if n_all == 0 {
                    continue;
                }
                let ok: Vec<&RowMetrics> = rows
                    .iter()
                    .filter(at_level)
                    .filter_map(|r| r.ok_metrics())
                    .collect();
                let viol = ok.iter().filter(|m| m.violation_ticks > 0).count();
                let mean = |f: fn(&RowMetrics) -> f64| -> String {
                    let v: Vec<f64> = ok.iter().map(|m| f(m)).collect();
                    stats(&v)
                        .map(|s| sig4(s.mean))
                        .unwrap_or_else(|| "-".into())
                };
                body.push(vec![
                    l.label.clone(),
                    c.clone(),
                    format!("{}/{n_all}", ok.len()),
                    rate(viol, ok.len()),
                    mean_pct(&ok),
                    mean(|m| m.rms_position_m()),
                    mean(|m| m.peak[0]),
                    mean(|m| m.peak[1]),
                    mean(|m| m.delta_v_mps),
                ]);
            }
        }
        d.table(header, body);
    }
    let bad: Vec<&CaseRow> = rows.iter().filter(|r| r.status != Status::Ok).collect();
    if !bad.is_empty() {
        d.h(1, "Cases that did not run to the end");
        let header = cells(&["case", "status", "controller", "reason"]);
        let body = bad
            .iter()
            .take(50)
            .map(|r| {
                vec![
                    r.case.to_string(),
                    r.status.as_str().to_string(),
                    r.controller.clone(),
                    r.reason.clone(),
                ]
            })
            .collect();
        d.table(header, body);
        if bad.len() > 50 {
            d.p(format!("... and {} more (see sweep.csv).", bad.len() - 50));
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_by_hand() {
        let s = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(percentile(&s, 0.5), 3.0);
        assert_eq!(percentile(&s, 0.05), 1.2);
        assert_eq!(percentile(&s, 0.95), 4.8);
        assert_eq!(percentile(&[7.0], 0.95), 7.0);
        let st = stats(&[5.0, 1.0, 3.0]).unwrap();
        assert_eq!((st.min, st.median, st.max, st.mean), (1.0, 3.0, 5.0, 3.0));
        assert_eq!(sig4(0.012345), "0.01235");
        assert_eq!(sig4(123.456), "123.5");
        assert_eq!(sig4(1.5e-5), "1.500e-5");
    }
}
