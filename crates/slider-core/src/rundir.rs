//! A run directory as `slider-twin run` writes it (`log.csv`, `scenario.toml`,
//! `metrics.json`) read back as plain data: the rows and the [`RunInfo`] a replay needs
//! (platform, payload shapes, steady-state bound, names). The renderer draws from these
//! and never reads a scenario file itself.

use std::path::{Path, PathBuf};

use crate::log::{LogReadError, LogRecord, LogWarning, read_log};
use crate::payload::PayloadSpec;
use crate::platform::Platform;
use crate::scenario::{Scenario, ScenarioError};

/// What a replay of a run needs to know besides its rows.
#[derive(Debug, Clone, PartialEq)]
pub struct RunInfo {
    /// The scenario's platform (geometry, mass, thrusters), what the Slider is drawn from.
    pub platform: Platform,
    /// The scenario's payloads, in file order (the log's `payload` state indexes them).
    pub payloads: Vec<PayloadSpec>,
    /// Steady-state position bound `rho_ss` of x (m).
    pub rho_ss_m: f64,
    /// `BLF`, `ASMC`, `PD`.
    pub controller_name: String,
    /// The scenario's `name`.
    pub scenario_name: String,
    /// Control period of the run (s), the time between log rows.
    pub control_period_s: f64,
}

impl Scenario {
    /// The [`RunInfo`] of a run of this scenario.
    pub fn run_info(&self) -> RunInfo {
        let f = &self.file;
        RunInfo {
            platform: self.platform.clone(),
            payloads: f.payloads.clone(),
            rho_ss_m: f.bounds.rho_ss[0],
            controller_name: f.controller.as_str().to_uppercase(),
            scenario_name: f.name.clone(),
            control_period_s: f.timing.control_period_s,
        }
    }

    /// The desired path over the whole run, one point per control tick (the same points
    /// the log's `x_des_m, y_des_m` will hold).
    pub fn desired_path_m(&self) -> Vec<[f64; 2]> {
        let tc = self.file.timing.control_period_s;
        (0..self.n_ticks())
            .map(|k| {
                let r = self.file.reference.at(k as f64 * tc);
                [r.pose_in_world.x, r.pose_in_world.y]
            })
            .collect()
    }
}

/// A run directory read back.
#[derive(Debug, Clone)]
pub struct RunDir {
    /// What the run's `scenario.toml` says a replay needs.
    pub info: RunInfo,
    /// The rows of `log.csv`, in file order.
    pub records: Vec<LogRecord>,
    /// What the log reader tolerated (a truncated last line), for the caller to show.
    pub warnings: Vec<LogWarning>,
}

/// Why a run directory cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum RunDirError {
    /// `log.csv` could not be read or parsed.
    #[error("{0}")]
    Log(#[from] LogReadError),
    /// `scenario.toml` could not be loaded or is refused.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// The directory `dir` has no file `what` (`log.csv` or `scenario.toml`).
    #[error(
        "{dir}: no {what} (a run directory holds log.csv and scenario.toml, as `slider-twin run` writes them)"
    )]
    Missing {
        /// The directory.
        dir: String,
        /// The missing file (`log.csv` or `scenario.toml`).
        what: &'static str,
    },
}

/// Reads `dir/log.csv` and `dir/scenario.toml`.
pub fn read_run_dir(dir: &Path) -> Result<RunDir, RunDirError> {
    let need = |name: &'static str| -> Result<PathBuf, RunDirError> {
        let p = dir.join(name);
        if p.is_file() {
            Ok(p)
        } else {
            Err(RunDirError::Missing {
                dir: dir.display().to_string(),
                what: name,
            })
        }
    };
    let log = need("log.csv")?;
    let scenario = Scenario::load(&need("scenario.toml")?)?;
    let read = read_log(&log)?;
    Ok(RunDir {
        info: scenario.run_info(),
        records: read.records,
        warnings: read.warnings,
    })
}
