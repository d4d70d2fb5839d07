//! A whole run from a scenario, as the front ends call it: thin wrappers over the one
//! [`RunSession`] (in memory, or to a run directory with `log.csv`, `metrics.json` and the
//! resolved `scenario.toml`, self-contained so the directory can be replayed alone).

use std::path::{Path, PathBuf};

use crate::session::{Observer, ObserverError, Progress, RunSession, SessionError, Stop};
use slider_core::control::ControllerKind;
use slider_core::log::LogRow;
use slider_core::metrics::{Metrics, compute};
use slider_core::scenario::Scenario;

/// A finished run.
pub struct RunResult {
    /// Every row of the run, in order.
    pub rows: Vec<LogRow>,
    /// Its metrics (as written to `metrics.json`).
    pub metrics: Metrics,
}

/// Why a run did not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The pipeline could not be built or the run directory not written.
    #[error("{0}")]
    Session(#[from] SessionError),
    /// The run stopped early after `rows` rows (kept in the run directory, if any).
    #[error("{stop} (after {rows} of {total} ticks)")]
    Stopped {
        /// Why.
        stop: Box<Stop>,
        /// Rows produced.
        rows: usize,
        /// Rows in the whole run.
        total: usize,
    },
}

/// The scenario with another controller.
pub fn with_controller(s: &Scenario, kind: ControllerKind) -> Scenario {
    let mut s = s.clone();
    s.file.controller = kind;
    s
}

/// The metrics of a run's rows under its scenario's settings.
pub fn metrics_of(s: &Scenario, rows: &[LogRow]) -> Metrics {
    let f = &s.file;
    compute(
        &f.name,
        f.controller.as_str(),
        rows,
        f.timing.control_period_s,
        f.metrics.peak_after_s,
        f.bounds.rho_ss,
    )
}

/// The default run directory: `captures/<scenario name>/<controller>`.
pub fn default_out_dir(s: &Scenario) -> PathBuf {
    Path::new("captures")
        .join(&s.file.name)
        .join(s.file.controller.as_str())
}

fn finish(session: RunSession) -> Result<RunResult, RunError> {
    let total = session.sim().n_ticks();
    let out = session.finish()?;
    match out.stop {
        None => Ok(RunResult {
            rows: out.rows,
            metrics: out.metrics,
        }),
        Some(stop) => Err(RunError::Stopped {
            stop: Box::new(stop),
            rows: out.rows.len(),
            total,
        }),
    }
}

fn progress_observer(
    mut progress: impl FnMut(usize, usize),
) -> impl FnMut(&LogRow, Progress) -> Result<(), ObserverError> {
    move |_, p| {
        progress(p.done, p.total);
        Ok(())
    }
}

/// Runs a scenario in memory (no files).
pub fn run(s: &Scenario, progress: impl FnMut(usize, usize)) -> Result<RunResult, RunError> {
    let mut session = RunSession::new(s)?.observe(progress_observer(progress));
    session.run_to_end()?;
    finish(session)
}

/// Runs a scenario and writes its run directory. A run that stops early still writes
/// the rows it had and a `metrics.json` with `"complete": false` (and says so in the
/// error).
pub fn run_to_dir(
    s: &Scenario,
    out: &Path,
    progress: impl FnMut(usize, usize),
) -> Result<RunResult, RunError> {
    run_to_dir_observed(s, out, progress_observer(progress))
}

/// [`run_to_dir`] with an observer called after every row; an error from it (a renderer
/// failing, say) stops the run, keeps the rows so far and is returned.
pub fn run_to_dir_observed(
    s: &Scenario,
    out: &Path,
    observer: impl Observer,
) -> Result<RunResult, RunError> {
    let mut session = RunSession::to_dir(s, out)?.observe(observer);
    session.run_to_end()?;
    finish(session)
}
