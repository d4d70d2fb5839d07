//! The two objectives of the calibration, written once and used for every controller.
//!
//! - [`tuning_cost`]: how well a controller did on one training run,
//!   `J = error_weight * mean_i(RMS_i / rho_ss_i) + violation_weight * f_viol +
//!   delta_v_weight_per_mps * delta-V`, over the six states (x, y, theta and their
//!   rates, each RMS over the whole run divided by its steady-state bound, the accuracy the
//!   paper asks for), `f_viol` the share of ticks with any error at or beyond its bound,
//!   delta-V in m/s. Lower is better; the protocol averages it over the training runs.
//! - [`table2_residual`]: how far the twin's BLF holding runs are from the paper's
//!   Table 2, `sqrt(mean(ln(twin / paper)^2))` over its 36 numbers (RMS over the whole
//!   run and peaks after 15 s, six states, three loads), twin values floored at
//!   [`RESIDUAL_FLOOR`] so that a zero stays finite. A ratio of 2 either way is a term of
//!   `ln 2 = 0.69`.

use serde::{Deserialize, Serialize};

use slider_core::metrics::Metrics;
use slider_core::paper::HoldingRow;

/// Smallest twin value entering a log ratio (m, rad, m/s or rad/s).
pub const RESIDUAL_FLOOR: f64 = 1e-4;

/// The weights of [`tuning_cost`], from `[tuning.objective]`.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveWeights {
    /// Weight of the mean RMS error over the steady-state bounds.
    pub error_weight: f64,
    /// Weight of the fraction of ticks with a violation.
    pub violation_weight: f64,
    /// Weight per m/s of delta-V (1/(m/s)).
    pub delta_v_weight_per_mps: f64,
}

/// Objective weights that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WeightsError {
    /// A weight is negative or not finite.
    #[error("`tuning.objective.{key}` = {value} must be a finite number >= 0")]
    Weight {
        /// The weight's key.
        key: &'static str,
        /// Its value.
        value: f64,
    },
    /// Every weight is zero.
    #[error("`tuning.objective`: the weights are all zero")]
    AllZero,
}

impl ObjectiveWeights {
    /// Every weight finite and at least zero, not all zero.
    pub fn validate(&self) -> Result<(), WeightsError> {
        for (k, v) in [
            ("error_weight", self.error_weight),
            ("violation_weight", self.violation_weight),
            ("delta_v_weight_per_mps", self.delta_v_weight_per_mps),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(WeightsError::Weight { key: k, value: v });
            }
        }
        if self.error_weight + self.violation_weight + self.delta_v_weight_per_mps == 0.0 {
            return Err(WeightsError::AllZero);
        }
        Ok(())
    }
}

/// `J` of one run (module doc); `rho_ss` is `[x, y, theta, vx, vy, omega]` steady-state
/// bounds. Non-finite for a run with a non-finite metric.
pub fn tuning_cost(m: &Metrics, rho_ss: &[f64; 6], w: &ObjectiveWeights) -> f64 {
    let rms = m.rms.to_array();
    let err: f64 = (0..6).map(|i| rms[i] / rho_ss[i]).sum::<f64>() / 6.0;
    w.error_weight * err
        + w.violation_weight * m.violations.time_fraction
        + w.delta_v_weight_per_mps * m.delta_v_mps
}

/// One number of Table 2, twin against paper.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResidualEntry {
    /// The paper's load label.
    pub load: String,
    /// `rms_x` ... `peak_omega`.
    pub quantity: String,
    /// The paper's value (m, rad, m/s or rad/s).
    pub paper: f64,
    /// None when the run failed.
    pub twin: Option<f64>,
}

impl ResidualEntry {
    /// `twin / paper`.
    pub fn ratio(&self) -> Option<f64> {
        self.twin.map(|t| t / self.paper)
    }
}

const STATES: [&str; 6] = ["x", "y", "theta", "vx", "vy", "omega"];

/// The residual and its 36 entries (module doc). NaN when a run is missing.
pub fn table2_residual(runs: &[(HoldingRow, Option<Metrics>)]) -> (f64, Vec<ResidualEntry>) {
    let mut entries = Vec::new();
    let mut sum = 0.0;
    let mut missing = false;
    for (row, m) in runs {
        let paper = [row.rms.to_array(), row.peak_after_15s.to_array()];
        let twin = m.as_ref().map(|m| [m.rms.to_array(), m.peak.to_array()]);
        for (which, label) in ["rms", "peak"].iter().enumerate() {
            for (i, st) in STATES.iter().enumerate() {
                let p = paper[which][i];
                let t = twin.map(|t| t[which][i]);
                match t {
                    Some(t) => sum += (t.max(RESIDUAL_FLOOR) / p).ln().powi(2),
                    None => missing = true,
                }
                entries.push(ResidualEntry {
                    load: row.load.to_string(),
                    quantity: format!("{label}_{st}"),
                    paper: p,
                    twin: t,
                });
            }
        }
    }
    let r = if missing || entries.is_empty() {
        f64::NAN
    } else {
        (sum / entries.len() as f64).sqrt()
    };
    (r, entries)
}

#[cfg(test)]
mod tests {
    use super::*;
    use slider_core::metrics::PerState;

    fn metrics(rms: [f64; 6], peak: [f64; 6], viol: f64, dv: f64) -> Metrics {
        Metrics {
            scenario: "t".into(),
            controller: "blf".into(),
            duration_s: 60.0,
            ticks: 600,
            peak_after_s: 15.0,
            rms: PerState::from_array(rms),
            peak: PerState::from_array(peak),
            delta_v_mps: dv,
            violations: slider_core::metrics::Violations {
                time_fraction: viol,
                ..Default::default()
            },
            allocation: Default::default(),
            settle_time_s: Default::default(),
            gains_max: vec![],
            gains_final: vec![],
            controller_invalid_inputs: None,
            complete: true,
            stop_reason: None,
        }
    }

    #[test]
    fn tuning_cost_by_hand() {
        // RMS = rho_ss / 2 on every state -> mean ratio 0.5; 10 % of ticks outside a
        // bound; 2 m/s: J = 1 * 0.5 + 10 * 0.1 + 0.1 * 2 = 1.7.
        let rho = [0.07, 0.07, 0.4, 0.15, 0.15, 0.25];
        let m = metrics(rho.map(|r| r / 2.0), [0.0; 6], 0.1, 2.0);
        let w = ObjectiveWeights {
            error_weight: 1.0,
            violation_weight: 10.0,
            delta_v_weight_per_mps: 0.1,
        };
        assert!((tuning_cost(&m, &rho, &w) - 1.7).abs() < 1e-12);
    }

    #[test]
    fn table2_residual_is_zero_on_the_paper_and_ln2_at_twice() {
        let rows = slider_core::paper::TABLE2;
        let exact: Vec<_> = rows
            .iter()
            .map(|r| {
                (
                    *r,
                    Some(metrics(
                        r.rms.to_array(),
                        r.peak_after_15s.to_array(),
                        0.0,
                        0.0,
                    )),
                )
            })
            .collect();
        let (r, e) = table2_residual(&exact);
        assert_eq!(e.len(), 36);
        assert!(r.abs() < 1e-12);
        let twice: Vec<_> = rows
            .iter()
            .map(|r| {
                (
                    *r,
                    Some(metrics(
                        r.rms.to_array().map(|v| 2.0 * v),
                        r.peak_after_15s.to_array().map(|v| 0.5 * v),
                        0.0,
                        0.0,
                    )),
                )
            })
            .collect();
        let (r, e) = table2_residual(&twice);
        assert!((r - 2f64.ln()).abs() < 1e-12, "{r}");
        assert_eq!(e[0].quantity, "rms_x");
        assert!((e[0].ratio().unwrap() - 2.0).abs() < 1e-12);
        let missing = vec![(rows[0], None)];
        assert!(table2_residual(&missing).0.is_nan());
    }
}
