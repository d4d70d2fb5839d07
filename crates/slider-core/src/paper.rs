//! What the paper publishes (Tables 2 and 3, the delta-V of section 5.2) and its
//! qualitative "shape" (BLF inside its bounds, ASMC outside, BLF better) as checks on
//! metrics. The report shows whether the twin has that shape; nothing is tuned to pass
//! these checks (the calibration protocol of `slider_sweep::calibrate` does not see them).
//!
//! The numbers are copied from the paper's tables (docs/platform.md lists them and the errata:
//! Table 2's RMS covers the whole run, its peaks and Table 3's are after 15 s).

use crate::metrics::{Metrics, PerState};

/// One row of a paper table: x, y, theta (m, m, rad) and their rates.
const fn row(a: [f64; 6]) -> PerState {
    PerState {
        x: a[0],
        y: a[1],
        theta: a[2],
        vx: a[3],
        vy: a[4],
        omega: a[5],
    }
}

/// One load case of Table 2 (position holding, BLF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoldingRow {
    /// The load as the paper names it.
    pub load: &'static str,
    /// RMS errors over the whole run (m, m, rad, m/s, m/s, rad/s).
    pub rms: PerState,
    /// Peak absolute errors after 15 s (same units).
    pub peak_after_15s: PerState,
}

/// Table 2: position holding with the proposed (BLF) controller.
pub const TABLE2: [HoldingRow; 3] = [
    HoldingRow {
        load: "no load",
        rms: row([0.097, 0.090, 0.061, 0.057, 0.051, 0.059]),
        peak_after_15s: row([0.026, 0.039, 0.133, 0.038, 0.041, 0.153]),
    },
    HoldingRow {
        load: "0.7 kg",
        rms: row([0.083, 0.080, 0.147, 0.036, 0.061, 0.083]),
        peak_after_15s: row([0.016, 0.019, 0.175, 0.014, 0.012, 0.121]),
    },
    HoldingRow {
        load: "5.0 kg",
        rms: row([0.142, 0.132, 0.068, 0.037, 0.044, 0.028]),
        peak_after_15s: row([0.021, 0.038, 0.031, 0.012, 0.012, 0.088]),
    },
];

/// One controller of Table 3 (tracking with payload changes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingRow {
    /// The controller, as the scenario files name it (`blf`, `asmc`).
    pub controller: &'static str,
    /// RMS errors (m, m, rad, m/s, m/s, rad/s).
    pub rms: PerState,
    /// Peak absolute errors after 15 s (same units).
    pub peak_after_15s: PerState,
}

/// Table 3, BLF ("proposed") then ASMC. The table's "% improvement" row for RMS is
/// [`TABLE3_RMS_IMPROVEMENT_PCT`]; its peak improvement row is garbled in the paper.
pub const TABLE3: [TrackingRow; 2] = [
    TrackingRow {
        controller: "blf",
        rms: row([0.033, 0.044, 0.078, 0.037, 0.034, 0.091]),
        peak_after_15s: row([0.048, 0.069, 0.302, 0.089, 0.071, 0.222]),
    },
    TrackingRow {
        controller: "asmc",
        rms: row([0.073, 0.095, 0.104, 0.037, 0.036, 0.101]),
        peak_after_15s: row([0.151, 0.194, 0.532, 0.099, 0.137, 0.659]),
    },
];

/// Table 3's "% improvement" row of the RMS errors, as printed.
pub const TABLE3_RMS_IMPROVEMENT_PCT: PerState = row([54.79, 53.68, 25.0, 0.0, 5.55, 9.99]);

/// Section 5.2: the BLF's total delta-V for the tracking manoeuvre (m/s).
pub const TRACKING_BLF_DELTA_V_MPS: f64 = 4.65;

/// `100 (asmc - blf) / asmc`, the paper's "% improvement" (0 where `asmc` is 0).
pub fn improvement_pct(blf: f64, asmc: f64) -> f64 {
    if asmc == 0.0 {
        0.0
    } else {
        100.0 * (asmc - blf) / asmc
    }
}

/// `sqrt(rms_x^2 + rms_y^2)`: the RMS of the position error vector.
pub fn rms_position_m(m: &Metrics) -> f64 {
    m.rms.x.hypot(m.rms.y)
}

/// One criterion of the paper's shape: what was measured against which threshold.
#[derive(Debug, Clone, PartialEq)]
pub struct Criterion {
    /// What the paper reports, in words.
    pub what: &'static str,
    /// The measured value, in words with its number.
    pub measured: String,
    /// The threshold, in words, with the constant of this module it comes from.
    pub threshold: String,
    /// Whether the measured value meets the threshold.
    pub pass: bool,
}

/// Thresholds of the tracking shape.
///
/// - BLF: no tick with any of the six errors at or beyond its bound;
/// - ASMC: at least one tick with a position error (x or y) at or beyond its bound;
/// - BLF's RMS position error at most [`WELL_UNDER`] of the ASMC's (the paper: 0.55 of
///   it, "about 54 % better"; we ask for at least 30 % better);
/// - BLF's delta-V within a factor [`DELTA_V_FACTOR`] of the paper's 4.65 m/s.
pub const WELL_UNDER: f64 = 0.7;
/// See [`WELL_UNDER`].
pub const DELTA_V_FACTOR: f64 = 3.0;

/// The tracking shape: every criterion with its measurement.
pub fn tracking_shape(blf: &Metrics, asmc: &Metrics) -> Vec<Criterion> {
    let (pb, pa) = (rms_position_m(blf), rms_position_m(asmc));
    let pos_viol = asmc.violations.x.ticks + asmc.violations.y.ticks;
    let dv = blf.delta_v_mps;
    let (lo, hi) = (
        TRACKING_BLF_DELTA_V_MPS / DELTA_V_FACTOR,
        TRACKING_BLF_DELTA_V_MPS * DELTA_V_FACTOR,
    );
    vec![
        Criterion {
            what: "BLF keeps every error inside its bound for the whole run",
            measured: format!(
                "{} ticks with an error at or beyond its bound",
                blf.violations.ticks
            ),
            threshold: "0 ticks".into(),
            pass: blf.violations.ticks == 0,
        },
        Criterion {
            what: "ASMC leaves the position bounds at least once",
            measured: format!(
                "x beyond its bound on {} ticks, y on {}",
                asmc.violations.x.ticks, asmc.violations.y.ticks
            ),
            threshold: "at least 1 tick".into(),
            pass: pos_viol >= 1,
        },
        Criterion {
            what: "BLF's RMS position error well under ASMC's (paper: about 54 % better)",
            measured: format!(
                "BLF {pb:.4} m, ASMC {pa:.4} m: {:.1} % better",
                improvement_pct(pb, pa)
            ),
            threshold: format!(
                "BLF at most {WELL_UNDER} x ASMC (at least {:.0} % better)",
                100.0 * (1.0 - WELL_UNDER)
            ),
            pass: pb <= WELL_UNDER * pa,
        },
        Criterion {
            what: "BLF's delta-V of the paper's order (4.65 m/s)",
            measured: format!("{dv:.2} m/s"),
            threshold: format!(
                "between {TRACKING_BLF_DELTA_V_MPS}/{DELTA_V_FACTOR} = {lo:.2} and \
                 {TRACKING_BLF_DELTA_V_MPS} x {DELTA_V_FACTOR} = {hi:.2} m/s"
            ),
            pass: dv >= lo && dv <= hi,
        },
    ]
}

/// Largest spread allowed between the settling times of the three loads (s): one time
/// constant `1 / alpha = 10 s` of the bounds of section 5.1 (alpha = 0.1).
pub const SETTLE_SPREAD_S: f64 = 10.0;

/// The holding shape: every load settles inside its steady-state bounds (x, y and
/// theta, and stays there), and the loads do so "at about the same time": each load's
/// settling time (the latest of x, y and theta) differs from the others' by at most
/// [`SETTLE_SPREAD_S`]. `runs` are the BLF holding runs, one per load.
pub fn holding_shape(runs: &[&Metrics]) -> Vec<Criterion> {
    let settle = |m: &Metrics| -> Option<f64> {
        let s = &m.settle_time_s;
        Some(s.x?.max(s.y?).max(s.theta?))
    };
    let times: Vec<Option<f64>> = runs.iter().map(|m| settle(m)).collect();
    let all = times.iter().all(|t| t.is_some());
    let shown: Vec<String> = runs
        .iter()
        .zip(&times)
        .map(|(m, t)| match t {
            Some(t) => format!("{} {t:.1} s", m.scenario),
            None => format!("{} never", m.scenario),
        })
        .collect();
    let ts: Vec<f64> = times.iter().flatten().copied().collect();
    let spread = if ts.is_empty() {
        f64::INFINITY
    } else {
        ts.iter().cloned().fold(f64::MIN, f64::max) - ts.iter().cloned().fold(f64::MAX, f64::min)
    };
    vec![
        Criterion {
            what: "every load settles inside the steady-state bounds (x, y, theta) and stays",
            measured: shown.join(", "),
            threshold: "a settling time for every load".into(),
            pass: all && !runs.is_empty(),
        },
        Criterion {
            what: "the loads settle at about the same time",
            measured: if all {
                format!("spread {spread:.1} s")
            } else {
                "not all settle".into()
            },
            threshold: format!("spread of the settling times at most {SETTLE_SPREAD_S} s"),
            pass: all && !runs.is_empty() && spread <= SETTLE_SPREAD_S,
        },
    ]
}
