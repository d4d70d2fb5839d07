//! A recording read for identification: a run directory (`log.csv` + `scenario.toml`),
//! from `slider-twin import` or from any twin run (they share the log format).
//!
//! Inputs: the directory. Outputs: per row its time, the *measured* pose (the log's
//! `x_m, y_m, theta_rad`: an import puts the motion capture there; a twin run directory
//! gives its true pose, so it carries no measurement noise), the velocity columns (an
//! import's are central differences), the reference, the valve command as the open
//! fraction of the row's interval (`thr_l / thrust_max_n`, clamped to [0, 1]: an import
//! writes the integrated valve states there, left-aligned pulses as the twin's PWM makes
//! them; a twin run writes the delivered thrust, so its valve model is already in it) and
//! which payloads are on. Limits: commands recorded only as continuous thrusts
//! (`/slider/thrust_cmd`) are read as the same open fraction, i.e. as PWM with no minimum
//! on-time.

use std::path::{Path, PathBuf};

use slider_core::log::{LogRecord, read_log};
use slider_core::msg::N_THRUSTERS;
use slider_core::scenario::Scenario;

use crate::IdentError;

/// The payload the fitted scenario uses to carry a centre-of-mass offset (the platform
/// file has no such key): attached from t = 0, never detached.
pub const COM_BALLAST: &str = "com_ballast";

/// A recording, row by row.
#[derive(Debug, Clone)]
pub struct Recording {
    /// The run directory it was read from.
    pub dir: PathBuf,
    /// Its `scenario.toml`.
    pub scenario: Scenario,
    /// Its `log.csv` rows.
    pub records: Vec<LogRecord>,
    /// Row times (s).
    pub t_s: Vec<f64>,
    /// Measured pose `[x m, y m, theta rad]` (heading continuous).
    pub pose: Vec<[f64; 3]>,
    /// Velocity columns `[vx m/s, vy m/s, omega rad/s]`.
    pub vel: Vec<[f64; 3]>,
    /// Open fraction of `[t_k, t_k+1)` of each valve.
    pub valve_fraction: Vec<[f64; N_THRUSTERS]>,
    /// Per row, per payload of the scenario (without a [`COM_BALLAST`]), whether it is on.
    pub attached: Vec<Vec<bool>>,
    /// Warnings of the log reader, for the caller to show.
    pub warnings: Vec<String>,
}

impl Recording {
    /// Reads `dir/log.csv` and `dir/scenario.toml`.
    pub fn load(dir: &Path) -> Result<Recording, IdentError> {
        let need = |name: &'static str| -> Result<PathBuf, IdentError> {
            let p = dir.join(name);
            if p.is_file() {
                Ok(p)
            } else {
                Err(IdentError::Missing {
                    dir: dir.display().to_string(),
                    what: name,
                })
            }
        };
        let scenario = Scenario::load(&need("scenario.toml")?)?;
        let read = read_log(&need("log.csv")?)?;
        Recording::from_records(
            dir,
            scenario,
            read.records,
            read.warnings.iter().map(|w| w.to_string()).collect(),
        )
    }

    /// A recording from rows already read.
    pub fn from_records(
        dir: &Path,
        scenario: Scenario,
        records: Vec<LogRecord>,
        warnings: Vec<String>,
    ) -> Result<Recording, IdentError> {
        if records.len() < 10 {
            return Err(IdentError::TooShort {
                rows: records.len(),
                need: 10,
            });
        }
        let tmax = scenario.platform.thrust_max_n;
        let names: Vec<&str> = scenario
            .file
            .payloads
            .iter()
            .map(|p| p.name.as_str())
            .filter(|n| *n != COM_BALLAST)
            .collect();
        let mut attached = Vec::with_capacity(records.len());
        for (i, r) in records.iter().enumerate() {
            let mut on = vec![false; names.len()];
            for n in &r.payloads {
                if n == COM_BALLAST {
                    continue;
                }
                match names.iter().position(|m| m == n) {
                    Some(j) => on[j] = true,
                    None => {
                        return Err(IdentError::UnknownPayload {
                            name: n.clone(),
                            row: i,
                        });
                    }
                }
            }
            attached.push(on);
        }
        Ok(Recording {
            dir: dir.to_path_buf(),
            t_s: records.iter().map(|r| r.t_s).collect(),
            pose: records.iter().map(|r| r.pose).collect(),
            vel: records.iter().map(|r| r.vel).collect(),
            valve_fraction: records
                .iter()
                .map(|r| r.thrust_n.map(|t| (t / tmax).clamp(0.0, 1.0)))
                .collect(),
            attached,
            records,
            scenario,
            warnings,
        })
    }

    /// Rows (at least 10 for a loaded recording).
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The end of row `k`'s interval: the next row's time, or one control period after
    /// the last row.
    pub fn row_end_s(&self, k: usize) -> f64 {
        self.t_s
            .get(k + 1)
            .copied()
            .unwrap_or(self.t_s[k] + self.scenario.file.timing.control_period_s)
    }

    /// Consecutive windows of rows `[k0, k1)` of about `window_s` each (the last one
    /// takes a short remainder of fewer than half a window).
    pub fn windows(&self, window_s: f64) -> Vec<(usize, usize)> {
        let mut out: Vec<(usize, usize)> = Vec::new();
        let mut k0 = 0;
        while k0 < self.len() {
            let t_end = self.t_s[k0] + window_s;
            let mut k1 = k0 + 1;
            while k1 < self.len() && self.t_s[k1] < t_end - 1e-9 {
                k1 += 1;
            }
            out.push((k0, k1));
            k0 = k1;
        }
        if out.len() > 1 {
            let (a, b) = out[out.len() - 1];
            let span = self.t_s[b - 1] - self.t_s[a];
            if span < 0.5 * window_s || b - a < 3 {
                out.pop();
                let last = out.len() - 1;
                out[last].1 = b;
            }
        }
        out
    }
}
