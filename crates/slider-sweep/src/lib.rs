//! Sweeps: many variations of one scenario, run in parallel, one row per run.
//!
//! A sweep file (TOML, strict: unknown keys are errors) names a base scenario, a seed and
//! the parameters to vary; every case is the base scenario's TOML with some keys set,
//! validated like any scenario file, run in memory ([`slider_sim::run::run`]), and reduced to
//! its metrics. Outputs: `sweep.csv` (one row per case, in case order), `sweep.json`
//! (what the sweep was, with its hash, for merges), `sweep.parquet` (the same rows, typed),
//! `sweep.progress` (the rows as they completed, for resumes), `summary.md` and `plots/*.svg`. The summary
//! is written by the document writer and the plots in the figure style that the report
//! uses ([`slider_doc`]).
//!
//! # The file
//!
//! ```toml
//! name = "payload_mass_offset"         # output directory captures/sweeps/<name>/
//! description = "free text"
//! scenario = "../scenarios/tracking.toml"   # the base, relative to this file
//! seed = 7                              # sweep seed: case seeds and draws come from it
//! samples = 1                           # cases per grid point (default 1)
//!
//! [set]                                 # fixed values for every case (optional)
//! duration_s = 60.0
//! "measurement.latency_s" = 0.02        # quote keys with dots or brackets
//!
//! [[parameters]]                        # a grid axis: explicit values
//! key = "controller"
//! values = ["blf", "asmc"]
//!
//! [[parameters]]                        # a grid axis: linspace(start, stop, count)
//! key = "payloads[1].position_in_body_m[0]"
//! range = { start = 0.0, stop = 0.15, count = 6 }
//!
//! [[parameters]]                        # a grid axis whose levels set several keys
//! name = "disk_mass_kg"                 # its sweep.csv column (required here)
//! variants = [
//!   { label = "0", set = { events = [{ payload = "box", attach_s = 40.0, detach_s = 87.0 }] } },
//!   { label = "5", set = { "payloads[1].mass_kg" = 5.0 } },
//! ]
//!
//! [[parameters]]                        # drawn per case from a seeded distribution
//! key = "initial.pose[0]"
//! normal = { mean = 0.2, std = 0.05, min = 0.1, max = 0.3 }   # min, max optional
//! # or: uniform = [low, high]           # low + (high - low) u
//! # or: choice = [v1, v2, ...]          # any TOML values, uniformly
//!
//! [plots]
//! map = ["disk_mass_kg", "payloads[1].position_in_body_m[0]"]  # the violation map's axes
//! ```
//!
//! **Keys** are dotted paths into the scenario's TOML: `a.b`, `a[0]`, `payloads[1].mass_kg`,
//! `initial.pose[2]`, `actuators.faults[0]`. A value may be any TOML value, a whole table
//! included: `key = "actuators.faults[0]"` with `values = [{thruster = 1, at_s = 20.0, kind
//! = "stuck-closed", allocation_knows = true}, ...]` sets a whole `[[actuators.faults]]`
//! entry per level. Setting a key creates missing tables (`measurement.latency_s` on a base
//! without `[measurement]`) and arrays (at index 0); an index may replace an element or
//! append one (index = length), never leave a gap. Whether the result is a scenario is
//! decided by the scenario parser and validation, so a mistyped key is named there.
//!
//! **Parameters** are exactly one of: `values` (a list), `range` (`count` values from
//! `start` to `stop` inclusive, evenly spaced; integers when both ends are integers and
//! the step is whole, otherwise floats rounded to 12 significant digits with exact ends),
//! `variants` (levels that each set several keys, with a `label` for the CSV) — these
//! three are **grid axes** — or `uniform`, `normal` (clamped to `[min, max]`) or `choice`,
//! which are **drawn** once per case. A parameter's `name` defaults to its key and names
//! its `sweep.csv` column (the `seed` and `controller` keys share the fixed columns).
//!
//! **Cases.** The grid is the cartesian product of the axes (file order, the last axis
//! varying fastest, like nested loops); each grid point runs `samples` times. Case `k` is
//! grid point `k / samples`, sample `k % samples`; there are `grid points x samples` cases.
//! A Monte Carlo sweep is one with only drawn parameters and `samples = N`; a grid has
//! only axes; both mix (e.g. each controller x 100 draws).
//!
//! **Building case `k`**, in this order, on a copy of the base scenario's table:
//! 1. `seed` = the case seed: `splitmix64_mix(sweep_seed + (k + 1) * 0x9E3779B97F4A7C15) >> 1`,
//!    i.e. the `(k + 1)`-th output of the splitmix64 generator started at the sweep seed,
//!    shifted to 63 bits so it is a TOML integer ([`spec::case_seed`]);
//! 2. the `[set]` keys, in sorted key order (so a whole table is set before keys inside it;
//!    setting `seed` here gives every case the same scenario seed, common random numbers);
//! 3. each parameter's value, in file order (a later parameter may set a key inside a table
//!    an earlier one set). A drawn parameter `i` draws from ChaCha8 seeded with the case
//!    seed, stream `2^32 + i`, so draws are independent of each other and of the
//!    scenario's own streams ([`slider_core::random`]).
//!
//! The case's text (`toml::to_string` of the table) is then parsed and validated by
//! [`Scenario::from_str_at`] at the base scenario's path (so a relative platform path
//! works). Before anything runs, the sweep itself is refused if case 0 does not parse as a
//! scenario (an unknown key, a wrong type): that catches a mistyped key at once. A value
//! that parses but fails validation makes its case `invalid`, with the message.
//!
//! # Statuses and `sweep.csv`
//! Columns: `case, seed, <one per parameter with a column>, controller, status, reason,`
//! then the metrics ([`slider_core::metrics::Metrics`]): `ticks`, `rms_x_m, rms_y_m,
//! rms_position_m (= sqrt(rms_x^2 + rms_y^2)), rms_theta_rad, rms_vx_mps, rms_vy_mps,
//! rms_omega_radps`, `peak_*` (after `metrics.peak_after_s`), `delta_v_mps`,
//! `violation_ticks, violation_time_fraction, violation_ticks_x ... _omega`,
//! `saturated_ticks, solver_failures`. `status` is `ok`, `invalid` (the scenario was
//! refused; `reason` is the message) or `failed` (the run stopped on a non-finite value,
//! panicked, or gave a non-finite metric; `reason` says which, and such a metric is an
//! empty cell, so no NaN or infinity reaches the file). A case that fails never
//! stops the sweep. Numbers are Rust's shortest round-trip form, so the file reads back
//! exactly and two runs give the same bytes; nothing in it depends on the thread count,
//! the shard or the time.
//!
//! # Outputs
//! In `--out` (default `captures/sweeps/<name>/`): `sweep.csv`, `sweep.json`, `summary.md`
//! (per controller: runs by status, violation rate = share of ok runs with any violation
//! tick, mean share of the run in violation, and the distributions of RMS position
//! (`sqrt(rms_x^2 + rms_y^2)`), RMS per axis, peaks, delta-V and violation time: mean, min,
//! p5, median, p95, max, percentiles by linear interpolation between closest ranks; then a
//! table per grid axis of 2 to 24 levels; then the cases that did not run), and `plots/`:
//! `box_plots.svg`, `histograms.svg` (per controller) and `violation_map.svg` (per
//! controller, over the two parameters of `[plots] map`, by default the first two with
//! a column; a heat map for grids, a scatter plot for drawn values), drawn with plotters
//! in the report's figure style ([`plots`], [`slider_doc::plot`]). Statistics and plots
//! use the ok runs only; an ok run has finite metrics (a non-finite metric makes the case
//! `failed`, and a `sweep.csv` read back for a merge with an ok row that is not finite is
//! refused), and a figure with a non-finite coordinate is refused, never drawn.
//!
//! # Running
//! `slider-twin sweep SWEEP.toml [--threads N] [--shard I/N] [--out DIR] [--case K]`:
//! the cases run in parallel on a rayon pool of `N` threads (all cores by default) with a
//! progress bar and ETA on a terminal; the per-controller table is printed at the end.
//! `--case K` reruns case `K` alone into `captures/sweeps/<name>/case-K/` (or `--out`)
//! with [`slider_sim::run::run_to_dir`]: `log.csv`, `metrics.json`, `scenario.toml` (the
//! case's own scenario, replayable) and `sweep_row.csv` (header and row `K` exactly as
//! in `sweep.csv`).
//!
//! # Shards and merges
//! `--shard I/N` runs the cases with `k % N == I` and writes their rows (in case order)
//! and `sweep.json`; `sweep-merge` checks that every shard carries the same sweep hash
//! (FNV-1a 64 of the program version, the sweep file, the base scenario and its platform
//! file: [`Sweep::hash`]) and that together they hold every case exactly once, then writes
//! `sweep.csv`, `summary.md` and the plots, byte-identical to an unsharded run. Without
//! `--shard`, the shard comes from a Slurm array task or a Kubernetes Indexed Job when
//! their variables are set ([`engine::shard_from_env`]); `--emit-slurm N` and `--emit-k8s N`
//! write the job files of an `N`-shard campaign and its merge ([`engine`]).
//!
//! # Resume and Parquet
//! Every run appends each finished case's row, with a checksum, to `sweep.progress` in its
//! output directory; a rerun into the same directory keeps the complete rows and runs only
//! the other cases ([`progress`]), and its outputs are byte-identical to an uninterrupted
//! run. Every directory also gets `sweep.parquet`, the rows of `sweep.csv` with typed
//! columns ([`table`]); `sweep-merge` reads both and refuses a directory where they differ.

#![warn(missing_docs)]
// Numeric code indexes parallel fixed-size arrays; index loops say that more plainly.
#![allow(clippy::needless_range_loop)]

pub mod calibrate;
pub mod cli;
pub mod engine;
pub mod plots;
pub mod progress;
pub mod report;
pub mod spec;
pub mod table;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub use report::{CaseRow, RowMetrics, Status};
use slider_core::metrics::Metrics;
use slider_core::scenario::edit::KeyPathError;
use slider_core::scenario::{Scenario, ScenarioError, ScenarioFile};
use slider_sim::run::RunError;
pub use spec::SweepSpec;

/// Why a sweep cannot be read, run or written.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A file (the sweep file, its base scenario, `sweep.json`, a table) cannot be read.
    #[error("cannot read {path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// A file does not parse, or case 0 is not a scenario.
    #[error("sweep {path}: {reason}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message.
        reason: String,
    },
    /// A sweep file value (or an option) breaks its rule.
    #[error("sweep {path}: `{key}` = {value}: must be {what}")]
    Invalid {
        /// The sweep file.
        path: String,
        /// The key.
        key: String,
        /// Its value as written.
        value: String,
        /// What it must be.
        what: String,
    },
    /// An output file or directory cannot be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file or directory.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// Shard directories do not join into one sweep.
    #[error("sweep-merge: {0}")]
    Merge(#[from] MergeError),
    /// A shard's `sweep.csv` cannot be read back.
    #[error("sweep-merge: {0}")]
    ReadCsv(#[from] report::CsvError),
    /// `sweep.progress` cannot be read or written.
    #[error("sweep progress: {0}")]
    Progress(progress::ProgressError),
    /// `sweep.parquet` cannot be written or read.
    #[error("{0}")]
    Table(#[from] table::TableError),
    /// The shard given by the environment (Slurm, Kubernetes) is not usable.
    #[error("{0}")]
    EnvShard(#[from] engine::EnvShardError),
    /// Measuring a case for a job script failed.
    #[error("--emit-slurm/--emit-k8s: {0}")]
    Measure(#[from] engine::MeasureError),
    /// A directory's CSV and Parquet tables disagree.
    #[error("{csv} and {parquet} do not hold the same rows (first difference at row {row})")]
    TablesDiffer {
        /// The CSV file.
        csv: String,
        /// The Parquet file.
        parquet: String,
        /// The first row that differs (from 0).
        row: usize,
    },
    /// A plot cannot be drawn or written.
    #[error("plot: {0}")]
    Plot(#[from] slider_doc::plot::PlotError),
    /// The rayon pool cannot be started.
    #[error("cannot start a pool of {threads} threads: {source}")]
    Threads {
        /// The thread count asked.
        threads: String,
        /// rayon's error.
        source: rayon::ThreadPoolBuildError,
    },
    /// `--case` is beyond the sweep's cases.
    #[error("--case {case}: the sweep has {cases} cases (0 to {last})", last = cases.saturating_sub(1))]
    NoSuchCase {
        /// The case asked.
        case: usize,
        /// Cases in the sweep.
        cases: usize,
    },
    /// The one case run by `--case` is invalid or failed.
    #[error("case {case} is {status}: {reason}")]
    CaseNotOk {
        /// The case.
        case: usize,
        /// Its status (`invalid`, `failed`).
        status: &'static str,
        /// Why.
        reason: String,
    },
}

/// Why shard directories do not join into one sweep.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// No directory to merge.
    #[error("no directories given")]
    NoDirectories,
    /// A directory holds another sweep (or the same one of another version).
    #[error(
        "{dir} is from another sweep or version (hash {hash}, {cases} cases) than {first_dir} (hash {first_hash}, {first_cases} cases)"
    )]
    OtherSweep {
        /// The directory.
        dir: String,
        /// Its sweep hash.
        hash: String,
        /// Its case count.
        cases: usize,
        /// The first directory given.
        first_dir: String,
        /// The first directory's sweep hash.
        first_hash: String,
        /// The first directory's case count.
        first_cases: usize,
    },
    /// A directory holds a case number beyond the sweep.
    #[error("{dir}: case {case} is beyond the sweep's {cases} cases")]
    CaseBeyond {
        /// The directory.
        dir: String,
        /// The case.
        case: usize,
        /// Cases in the sweep.
        cases: usize,
    },
    /// Two directories hold the same case.
    #[error("case {case} is in both {first_dir} and {second_dir}")]
    CaseTwice {
        /// The case.
        case: usize,
        /// One directory.
        first_dir: String,
        /// The other.
        second_dir: String,
    },
    /// Some cases are in none of the directories.
    #[error(
        "{} of {cases} cases are in none of the directories (cases {}{}): a shard is missing",
        missing.len(),
        missing.iter().take(10).map(|k| k.to_string()).collect::<Vec<_>>().join(", "),
        if missing.len() > 10 { ", ..." } else { "" }
    )]
    Missing {
        /// The missing cases.
        missing: Vec<usize>,
        /// Cases in the sweep.
        cases: usize,
    },
}

/// Why a case has no metrics: its scenario is not valid, or its run did not finish.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// A value of the sweep could not be set in the base table.
    #[error(transparent)]
    Set(#[from] KeyPathError),
    /// The case's table cannot be written as TOML.
    #[error("cannot write the case's TOML: {0}")]
    Toml(#[from] toml::ser::Error),
    /// The case's table is not a valid scenario (it parses, and every stage builds).
    #[error(transparent)]
    Scenario(Box<ScenarioError>),
    /// The run stopped with an error.
    #[error(transparent)]
    Run(Box<RunError>),
    /// The twin panicked (a bug of the twin, caught so the other cases go on).
    #[error("panic{}: {message}", if *building { " while building the case" } else { "" })]
    Panic {
        /// It panicked while building the case, not while running it.
        building: bool,
        /// The panic's message.
        message: String,
    },
    /// A runner's own reason (for runners other than [`default_runner`]).
    #[error("{0}")]
    Runner(String),
    /// The case was not run because its scenario is invalid.
    #[error("not run: the case's scenario is invalid")]
    NotRun,
}

/// `--shard I/N`: the cases with `k % N == I`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    /// `I`, from 0.
    pub index: usize,
    /// `N`, at least 1.
    pub count: usize,
}

/// A `--shard` that is not `I/N` with `0 <= I < N` (the text given).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("shard `{0}` must be I/N with 0 <= I < N, e.g. 0/4")]
pub struct ShardError(pub String);

impl std::str::FromStr for Shard {
    type Err = ShardError;
    fn from_str(s: &str) -> Result<Self, ShardError> {
        let bad = || ShardError(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (usize, usize) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index >= count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

/// `sweep.json`: what a sweep directory holds, for merges.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepMeta {
    /// Format of this file (1).
    pub format: u32,
    /// The sweep's `name`.
    pub name: String,
    /// [`Sweep::hash`] as 16 hex digits.
    pub sweep_hash: String,
    /// Cases in the whole sweep.
    pub cases: usize,
    /// `[I, N]` for a shard, absent for a whole sweep.
    pub shard: Option<[usize; 2]>,
    /// The directories a merged sweep came from.
    #[serde(default)]
    pub merged_from: Vec<String>,
    /// The sweep file's path, as given.
    pub sweep_file: String,
    /// The base scenario's path.
    pub base_scenario: String,
    /// The program that ran it.
    pub program: String,
    /// The sweep file's text (a merge rebuilds the spec from it).
    pub sweep_text: String,
    /// How this directory's rows were run (absent for a merge).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<RunInfo>,
}

/// How a sweep or shard ran: what `sweep.json` records for resumes and resource planning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// Cases taken from `sweep.progress` (complete before this run).
    pub resumed: usize,
    /// Cases this run ran.
    pub ran: usize,
    /// The cases this run ran, when there are at most 1000 of them.
    #[serde(default)]
    pub ran_cases: Option<Vec<usize>>,
    /// Worker threads used.
    pub threads: usize,
    /// Wall time of this run's cases (s).
    pub seconds: f64,
    /// Peak resident set of the process (`VmHWM`, KiB), on Linux.
    pub peak_rss_kib: Option<u64>,
    /// Where the shard came from: `--shard`, `slurm`, `kubernetes` (absent for a whole sweep).
    pub shard_from: Option<String>,
}

/// A loaded sweep: the checked spec and the base scenario's table.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The checked sweep file.
    pub spec: SweepSpec,
    /// Where it was read from.
    pub path: PathBuf,
    /// The base scenario file.
    pub base_path: PathBuf,
    /// The base scenario's TOML, every case's starting point.
    pub base: toml::Table,
    /// FNV-1a 64 of `slider-twin <version>`, the sweep text, the base scenario text and
    /// the platform file's text when the base names one (each followed by a zero byte).
    pub hash: u64,
}

impl From<ScenarioError> for CaseError {
    fn from(e: ScenarioError) -> Self {
        CaseError::Scenario(Box::new(e))
    }
}

impl From<RunError> for CaseError {
    fn from(e: RunError) -> Self {
        CaseError::Run(Box::new(e))
    }
}

/// A case ready to run: its scenario, or why there is none.
pub struct CaseInput {
    /// The case number, from 0.
    pub index: usize,
    /// The scenario `seed` of the case, as its table holds it.
    pub seed: String,
    /// One label per parameter (all of them, in order).
    pub labels: Vec<String>,
    /// The scenario's `controller`, as written.
    pub controller: String,
    /// The case's scenario, or why it is not valid.
    pub scenario: Result<Scenario, CaseError>,
}

fn read(path: &Path) -> Result<String, SweepError> {
    std::fs::read_to_string(path).map_err(|e| SweepError::Read {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

pub(crate) fn program() -> String {
    format!("slider-twin {}", env!("CARGO_PKG_VERSION"))
}

fn spec_error(path: &Path, e: spec::SpecError) -> SweepError {
    let path = path.display().to_string();
    match e {
        spec::SpecError::Parse(reason) => SweepError::Parse { path, reason },
        spec::SpecError::Invalid { key, value, what } => SweepError::Invalid {
            path,
            key,
            value,
            what,
        },
    }
}

impl Sweep {
    /// Reads and checks a sweep file and its base scenario's TOML.
    pub fn load(path: &Path) -> Result<Self, SweepError> {
        let text = read(path)?;
        Self::from_str_at(&text, path)
    }

    /// Checks sweep text as if read from `path` (the base scenario is relative to it).
    pub fn from_str_at(text: &str, path: &Path) -> Result<Self, SweepError> {
        let spec = SweepSpec::parse(text).map_err(|e| spec_error(path, e))?;
        let base_path = path.parent().unwrap_or(Path::new(".")).join(&spec.scenario);
        let base_text = read(&base_path)?;
        let base: toml::Table = toml::from_str(&base_text).map_err(|e| SweepError::Parse {
            path: base_path.display().to_string(),
            reason: e.to_string(),
        })?;
        let platform_text = match base.get("platform") {
            Some(toml::Value::String(rel)) => {
                std::fs::read(base_path.parent().unwrap_or(Path::new(".")).join(rel))
                    .unwrap_or_default()
            }
            _ => Vec::new(),
        };
        let hash = spec::fnv1a64(&[
            program().as_bytes(),
            text.as_bytes(),
            base_text.as_bytes(),
            &platform_text,
        ]);
        let sweep = Sweep {
            spec,
            path: path.to_path_buf(),
            base_path,
            base,
            hash,
        };
        // case 0 must at least parse as a scenario: catches mistyped keys before anything runs
        let (_, table, _) = sweep.spec.apply(&sweep.base, 0);
        let check = table.map_err(|e| e.to_string()).and_then(|t| {
            let text = toml::to_string(&t).map_err(|e| e.to_string())?;
            toml::from_str::<ScenarioFile>(&text)
                .map(|_| ())
                .map_err(|e| e.to_string())
        });
        if let Err(e) = check {
            return Err(SweepError::Parse {
                path: path.display().to_string(),
                reason: format!(
                    "case 0 (the base with [set] and the first value of every parameter) is not a scenario: {}",
                    report::one_line(&e)
                ),
            });
        }
        Ok(sweep)
    }

    /// Cases in the whole sweep.
    pub fn n_cases(&self) -> usize {
        self.spec.n_cases()
    }

    /// The hash as 16 hex digits.
    pub fn hash_hex(&self) -> String {
        format!("{:016x}", self.hash)
    }

    /// `captures/sweeps/<name>/`.
    pub fn default_out_dir(&self) -> PathBuf {
        Path::new("captures").join("sweeps").join(&self.spec.name)
    }

    /// The cases of a shard (all cases without one), in order.
    pub fn case_indices(&self, shard: Option<Shard>) -> Vec<usize> {
        let n = self.n_cases();
        match shard {
            None => (0..n).collect(),
            Some(s) => (s.index..n).step_by(s.count).collect(),
        }
    }

    /// Builds case `k`: its table, then its validated scenario.
    pub fn case(&self, k: usize) -> CaseInput {
        let (seed, table, labels) = self.spec.apply(&self.base, k);
        let shown = |t: &toml::Table, key: &str| t.get(key).map(spec::label_of).unwrap_or_default();
        let (seed_s, controller) = match &table {
            Ok(t) => (shown(t, "seed"), shown(t, "controller")),
            Err(_) => (seed.to_string(), shown(&self.base, "controller")),
        };
        let scenario = table.map_err(CaseError::from).and_then(|t| {
            let text = toml::to_string(&t)?;
            let s = Scenario::from_str_at(&text, Some(&self.base_path))?;
            // A case is valid when every stage builds, not only when it parses.
            slider_sim::sim::check(&s)?;
            Ok(s)
        });
        CaseInput {
            index: k,
            seed: seed_s,
            labels,
            controller,
            scenario,
        }
    }

    /// The metadata of a run of this sweep (a shard, or the whole).
    pub fn meta(&self, shard: Option<Shard>) -> SweepMeta {
        SweepMeta {
            format: 1,
            name: self.spec.name.clone(),
            sweep_hash: self.hash_hex(),
            cases: self.n_cases(),
            shard: shard.map(|s| [s.index, s.count]),
            merged_from: Vec::new(),
            sweep_file: self.path.display().to_string(),
            base_scenario: self.base_path.display().to_string(),
            program: program(),
            sweep_text: self.spec.text.clone(),
            run: None,
        }
    }
}

/// How a case is run: the scenario to its metrics, or why it did not finish.
pub type Runner<'a> = dyn Fn(&Scenario) -> Result<Metrics, CaseError> + Sync + 'a;

/// The sweep's runner: [`slider_sim::run::run`] in memory, keeping only the metrics.
pub fn default_runner(s: &Scenario) -> Result<Metrics, CaseError> {
    Ok(slider_sim::run::run(s, |_, _| {})?.metrics)
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".into()
    }
}

/// The row of a case from its input and how its run ended.
fn row_of(spec: &SweepSpec, input: &CaseInput, outcome: Result<Metrics, CaseError>) -> CaseRow {
    let params = spec
        .params
        .iter()
        .zip(&input.labels)
        .filter(|(p, _)| p.column.is_some())
        .map(|(_, l)| l.clone())
        .collect();
    let mut row = CaseRow {
        case: input.index,
        seed: input.seed.clone(),
        params,
        controller: input.controller.clone(),
        status: Status::Ok,
        reason: String::new(),
        metrics: None,
    };
    match (&input.scenario, outcome) {
        (Err(e), _) => {
            row.status = Status::Invalid;
            row.reason = report::one_line(&e.to_string());
        }
        (Ok(_), Err(e)) => {
            row.status = Status::Failed;
            row.reason = report::one_line(&e.to_string());
        }
        (Ok(_), Ok(m)) => {
            let rm = RowMetrics::of(&m);
            if let Some((name, v)) = rm.first_non_finite() {
                row.status = Status::Failed;
                row.reason = format!("non-finite metric `{name}` = {v}");
            }
            row.metrics = Some(rm);
        }
    }
    row
}

/// Runs case `k` with `runner`, catching panics (in building the case or in the run).
pub fn run_case(sweep: &Sweep, k: usize, runner: &Runner) -> CaseRow {
    let input = match catch_unwind(AssertUnwindSafe(|| sweep.case(k))) {
        Ok(i) => i,
        Err(p) => {
            // a panic while validating is a bug of the twin: the case failed
            let (seed, _, labels) = sweep.spec.apply(&sweep.base, k);
            let input = CaseInput {
                index: k,
                seed: seed.to_string(),
                labels,
                controller: String::new(),
                scenario: Err(CaseError::NotRun),
            };
            let e = CaseError::Panic {
                building: true,
                message: panic_message(p.as_ref()),
            };
            let mut row = row_of(&sweep.spec, &input, Err(CaseError::NotRun));
            row.status = Status::Failed;
            row.reason = report::one_line(&e.to_string());
            return row;
        }
    };
    let outcome = match &input.scenario {
        Ok(s) => match catch_unwind(AssertUnwindSafe(|| runner(s))) {
            Ok(r) => r,
            Err(p) => Err(CaseError::Panic {
                building: false,
                message: panic_message(p.as_ref()),
            }),
        },
        Err(_) => Err(CaseError::NotRun),
    };
    row_of(&sweep.spec, &input, outcome)
}

/// Runs the given cases on a pool of `threads` (all cores when `None`); `on_done` is
/// called from the workers after each case. Rows come back in the order of `cases`.
pub fn run_cases(
    sweep: &Sweep,
    cases: &[usize],
    threads: Option<usize>,
    runner: &Runner,
    on_done: &(dyn Fn(&CaseRow) + Sync),
) -> Result<Vec<CaseRow>, SweepError> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n.max(1));
    }
    let pool = b.build().map_err(|source| SweepError::Threads {
        threads: threads.map_or("all-core".into(), |n| n.to_string()),
        source,
    })?;
    let rows: Vec<CaseRow> = pool.install(|| {
        cases
            .par_iter()
            .map(|&k| {
                let r = run_case(sweep, k, runner);
                on_done(&r);
                r
            })
            .collect()
    });
    Ok(rows)
}

fn write(path: &Path, text: &str) -> Result<(), SweepError> {
    write_bytes(path, text.as_bytes())
}

fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    let err = |e: std::io::Error| SweepError::Write {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!("{name}.partial"));
    std::fs::write(&tmp, bytes).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(err)
}

/// Writes a sweep directory: `sweep.csv`, `sweep.parquet` and `sweep.json`, and for a whole sweep (not a
/// shard) `summary.md` and `plots/`. Returns the files written.
pub fn write_outputs(
    dir: &Path,
    meta: &SweepMeta,
    spec: &SweepSpec,
    rows: &[CaseRow],
) -> Result<Vec<PathBuf>, SweepError> {
    let mkdir = |d: &Path| {
        std::fs::create_dir_all(d).map_err(|e| SweepError::Write {
            path: d.display().to_string(),
            reason: e.to_string(),
        })
    };
    mkdir(dir)?;
    let mut files = Vec::new();
    let mut put = |p: PathBuf, bytes: &[u8]| -> Result<(), SweepError> {
        write_bytes(&p, bytes)?;
        files.push(p);
        Ok(())
    };
    put(
        dir.join("sweep.csv"),
        report::csv_text(spec, rows).as_bytes(),
    )?;
    put(
        dir.join("sweep.parquet"),
        &table::parquet_bytes(spec, rows)?,
    )?;
    put(
        dir.join("sweep.json"),
        (serde_json::to_string_pretty(meta).expect("meta serialises") + "\n").as_bytes(),
    )?;
    if meta.shard.is_none() {
        put(
            dir.join("summary.md"),
            report::summary_md(spec, &meta.sweep_hash, rows).as_bytes(),
        )?;
        let plots = dir.join("plots");
        mkdir(&plots)?;
        let mut figures = vec![
            ("box_plots", plots::box_plots(spec, rows)),
            ("histograms", plots::histograms(spec, rows)),
        ];
        if let Some(m) = plots::violation_map(spec, rows) {
            figures.push(("violation_map", m));
        }
        for (stem, fig) in figures {
            put(
                plots.join(format!("{stem}.svg")),
                plots::svg(&fig, stem)?.as_bytes(),
            )?;
        }
    }
    Ok(files)
}

/// Reads a sweep directory (`sweep.json`, `sweep.csv` and `sweep.parquet`, which must
/// hold the same rows).
pub fn read_dir(dir: &Path) -> Result<(SweepMeta, SweepSpec, Vec<CaseRow>), SweepError> {
    let mpath = dir.join("sweep.json");
    let meta: SweepMeta = serde_json::from_str(&read(&mpath)?).map_err(|e| SweepError::Parse {
        path: mpath.display().to_string(),
        reason: e.to_string(),
    })?;
    let spec = SweepSpec::parse(&meta.sweep_text).map_err(|e| spec_error(&mpath, e))?;
    let cpath = dir.join("sweep.csv");
    let rows = report::read_csv_text(&spec, &read(&cpath)?, &cpath.display().to_string())?;
    let ppath = dir.join("sweep.parquet");
    let prows = table::read_parquet(&spec, &ppath, &ppath.display().to_string())?;
    if prows != rows {
        let row = rows
            .iter()
            .zip(&prows)
            .position(|(a, b)| a != b)
            .unwrap_or(rows.len().min(prows.len()));
        return Err(SweepError::TablesDiffer {
            csv: cpath.display().to_string(),
            parquet: ppath.display().to_string(),
            row,
        });
    }
    Ok((meta, spec, rows))
}

/// Joins shard directories: same sweep hash, every case exactly once. Returns the
/// merged metadata, spec and rows in case order.
pub fn merge(dirs: &[PathBuf]) -> Result<(SweepMeta, SweepSpec, Vec<CaseRow>), SweepError> {
    let mut parts = Vec::new();
    for d in dirs {
        parts.push(read_dir(d)?);
    }
    let Some((first, spec, _)) = parts.first().cloned() else {
        return Err(MergeError::NoDirectories.into());
    };
    for (d, (m, _, _)) in dirs.iter().zip(&parts) {
        if m.sweep_hash != first.sweep_hash || m.cases != first.cases {
            return Err(MergeError::OtherSweep {
                dir: d.display().to_string(),
                hash: m.sweep_hash.clone(),
                cases: m.cases,
                first_dir: dirs[0].display().to_string(),
                first_hash: first.sweep_hash.clone(),
                first_cases: first.cases,
            }
            .into());
        }
    }
    let mut owner: Vec<Option<usize>> = vec![None; first.cases];
    let mut rows = Vec::with_capacity(first.cases);
    for (di, (_, _, rs)) in parts.into_iter().enumerate() {
        for r in rs {
            let Some(slot) = owner.get_mut(r.case) else {
                return Err(MergeError::CaseBeyond {
                    dir: dirs[di].display().to_string(),
                    case: r.case,
                    cases: first.cases,
                }
                .into());
            };
            if let Some(prev) = slot {
                return Err(MergeError::CaseTwice {
                    case: r.case,
                    first_dir: dirs[*prev].display().to_string(),
                    second_dir: dirs[di].display().to_string(),
                }
                .into());
            }
            *slot = Some(di);
            rows.push(r);
        }
    }
    let missing: Vec<usize> = owner
        .iter()
        .enumerate()
        .filter(|(_, o)| o.is_none())
        .map(|(k, _)| k)
        .collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing {
            missing,
            cases: first.cases,
        }
        .into());
    }
    rows.sort_by_key(|r| r.case);
    let meta = SweepMeta {
        shard: None,
        merged_from: dirs.iter().map(|d| d.display().to_string()).collect(),
        ..first
    };
    Ok((meta, spec, rows))
}

/// `--case K`: reruns case `k` alone into `out` with [`slider_sim::run::run_to_dir`] (log.csv,
/// metrics.json, scenario.toml) and writes `sweep_row.csv`, the header and the case's row
/// exactly as in `sweep.csv`. Returns the row and the run's metrics when it finished.
pub fn run_case_to_dir(
    sweep: &Sweep,
    k: usize,
    out: &Path,
) -> Result<(CaseRow, Option<Metrics>), SweepError> {
    let n = sweep.n_cases();
    if k >= n {
        return Err(SweepError::NoSuchCase { case: k, cases: n });
    }
    let input = sweep.case(k);
    let outcome = match &input.scenario {
        Ok(s) => match catch_unwind(AssertUnwindSafe(|| {
            slider_sim::run::run_to_dir(s, out, |_, _| {})
        })) {
            Ok(r) => r.map(|r| r.metrics).map_err(CaseError::from),
            Err(p) => Err(CaseError::Panic {
                building: false,
                message: panic_message(p.as_ref()),
            }),
        },
        Err(_) => Err(CaseError::NotRun),
    };
    let metrics = outcome.as_ref().ok().cloned();
    let row = row_of(&sweep.spec, &input, outcome);
    std::fs::create_dir_all(out).map_err(|e| SweepError::Write {
        path: out.display().to_string(),
        reason: e.to_string(),
    })?;
    write(
        &out.join("sweep_row.csv"),
        &report::csv_text(&sweep.spec, std::slice::from_ref(&row)),
    )?;
    Ok((row, metrics))
}
