//! A run directory as `slider-twin run` writes it (`log.csv`, `scenario.toml`,
//! `metrics.json`, with contacts `events.csv` and `payloads.csv`) read back as plain data:
//! the rows, the free payloads' poses, the contact events and the [`RunInfo`] a replay
//! needs (platform, payload shapes, table, docking interface, steady-state bound, names).
//! The renderer draws from these and never reads a scenario file itself.

use std::path::{Path, PathBuf};

use crate::contact::{
    ContactEvent, ContactFileError, DockingSpec, FreePayloadSpec, PayloadPoses, TableConfig,
    read_events_csv, read_payloads_csv,
};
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
    /// The scenario's `[[free_payloads]]`, in file order (`payloads.csv` names them).
    pub free_payloads: Vec<FreePayloadSpec>,
    /// The scenario's `[table]`, if it has one.
    pub table: Option<TableConfig>,
    /// The platform's docking interface, if it has one.
    pub docking: Option<DockingSpec>,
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
            free_payloads: f.free_payloads.clone(),
            table: f.table.clone(),
            docking: self.docking.clone(),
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
    /// `payloads.csv`: the free payloads at each tick's start; empty when the run has no
    /// free payloads or the directory predates the file.
    pub payload_poses: Vec<PayloadPoses>,
    /// `events.csv`: the contact events; empty when there is none or no file.
    pub events: Vec<ContactEvent>,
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
    /// `payloads.csv` or `events.csv` could not be read or parsed.
    #[error("{0}")]
    Contact(#[from] ContactFileError),
    /// `payloads.csv` names a payload that is not one of the scenario's free payloads.
    #[error(
        "{path}: payload `{name}` at t = {t_s} s is not a free payload of the scenario (it declares {known:?})"
    )]
    UnknownFreePayload {
        /// The file.
        path: String,
        /// The payload named.
        name: String,
        /// The time of the line (s).
        t_s: f64,
        /// The scenario's free payloads.
        known: Vec<String>,
    },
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

/// Reads `dir/log.csv` and `dir/scenario.toml`, and `dir/payloads.csv` and
/// `dir/events.csv` when they are there (a directory written before them still reads).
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
    let info = scenario.run_info();
    let optional = |name: &str| -> Result<Option<(String, String)>, RunDirError> {
        let p = dir.join(name);
        if !p.is_file() {
            return Ok(None);
        }
        let shown = p.display().to_string();
        let text = std::fs::read_to_string(&p).map_err(|e| ContactFileError::Read {
            path: shown.clone(),
            reason: e.to_string(),
        })?;
        Ok(Some((text, shown)))
    };
    let payload_poses = match optional("payloads.csv")? {
        Some((text, shown)) => {
            let poses = read_payloads_csv(&text, &shown)?;
            let known: Vec<String> = info.free_payloads.iter().map(|p| p.name.clone()).collect();
            for t in &poses {
                if let Some(p) = t.poses.iter().find(|p| !known.contains(&p.name)) {
                    return Err(RunDirError::UnknownFreePayload {
                        path: shown,
                        name: p.name.clone(),
                        t_s: t.t_s,
                        known,
                    });
                }
            }
            poses
        }
        None => Vec::new(),
    };
    let events = match optional("events.csv")? {
        Some((text, shown)) => read_events_csv(&text, &shown)?,
        None => Vec::new(),
    };
    Ok(RunDir {
        info,
        records: read.records,
        warnings: read.warnings,
        payload_poses,
        events,
    })
}
