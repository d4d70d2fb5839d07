//! A whole run from a scenario to a run directory: `log.csv`, `metrics.json` and the
//! resolved `scenario.toml` (self-contained, so the directory can be replayed alone).

use std::path::{Path, PathBuf};

use crate::sim::{Sim, SimError};
use slider_core::control::ControllerKind;
use slider_core::log::{LogRow, write_log};
use slider_core::metrics::{Metrics, compute};
use slider_core::scenario::Scenario;

/// A finished run.
pub struct RunResult {
    pub rows: Vec<LogRow>,
    pub metrics: Metrics,
}

/// Why a run did not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Sim(#[from] SimError),
    #[error("{0}")]
    Io(String),
    #[error("{0}")]
    Hook(String),
}

/// The scenario with another controller.
pub fn with_controller(s: &Scenario, kind: ControllerKind) -> Scenario {
    let mut s = s.clone();
    s.file.controller = kind;
    s
}

/// Runs a scenario in memory (no files).
pub fn run(s: &Scenario, progress: impl FnMut(usize, usize)) -> Result<RunResult, RunError> {
    let mut sim = Sim::new(s)?;
    let out = sim.run(progress);
    if let Some(e) = out.error {
        return Err(e.into());
    }
    let mut metrics = metrics_of(s, &out.rows);
    metrics.controller_invalid_inputs = Some(sim.controller_invalid_inputs());
    Ok(RunResult {
        rows: out.rows,
        metrics,
    })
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

/// Runs a scenario and writes its run directory. A run stopped by a non-finite value
/// still writes the rows it had (and says so in the error).
pub fn run_to_dir(
    s: &Scenario,
    out: &Path,
    mut progress: impl FnMut(usize, usize),
) -> Result<RunResult, RunError> {
    run_to_dir_observed(s, out, |_, k, n| {
        progress(k, n);
        Ok(())
    })
}

/// [`run_to_dir`] with a hook called after every tick with its row and `(done, total)`;
/// an error from the hook (a renderer failing, say) stops the run, keeps the rows so far
/// (written to `log.csv`) and is returned.
pub fn run_to_dir_observed(
    s: &Scenario,
    out: &Path,
    mut on_row: impl FnMut(&LogRow, usize, usize) -> Result<(), String>,
) -> Result<RunResult, RunError> {
    let io = |what: &str, p: &Path, e: std::io::Error| {
        RunError::Io(format!("cannot {what} {}: {e}", p.display()))
    };
    std::fs::create_dir_all(out).map_err(|e| io("create", out, e))?;
    let mut sim = Sim::new(s)?;
    let n = sim.n_ticks();
    let mut rows = Vec::with_capacity(n);
    let mut error = None;
    while !sim.done() {
        match sim.tick() {
            Ok(row) => {
                let hook = on_row(&row, rows.len() + 1, n);
                rows.push(row);
                if let Err(e) = hook {
                    error = Some(RunError::Hook(e));
                    break;
                }
            }
            Err(e) => {
                error = Some(e.into());
                break;
            }
        }
    }
    write_log(&out.join("log.csv"), &rows).map_err(|e| RunError::Io(e.to_string()))?;
    let scen = out.join("scenario.toml");
    std::fs::write(&scen, s.resolved_toml()).map_err(|e| io("write", &scen, e))?;
    if let Some(e) = error {
        return Err(e);
    }
    let mut metrics = metrics_of(s, &rows);
    metrics.controller_invalid_inputs = Some(sim.controller_invalid_inputs());
    let mpath = out.join("metrics.json");
    std::fs::write(&mpath, metrics.to_json()).map_err(|e| io("write", &mpath, e))?;
    Ok(RunResult { rows, metrics })
}
