//! The paper's metrics (section 5) computed from a run's rows: RMS of every error over the
//! whole run, peak absolute error after `peak_after_s` (15 s in the paper), total delta-V,
//! bound violations, settling times, allocation saturation and solver failures.
//!
//! Delta-V is the fuel measure: the sum over thrusters of delivered impulse divided by the
//! current mass, `sum_ticks sum_l T_l dt / m` (m/s); it counts opposing thrusters both,
//! as fuel does.

use serde::Serialize;

use crate::log::LogRow;

/// One number per state, in the paper's order: x, y, theta and their rates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct PerState {
    /// x position (m as an error, RMS or peak).
    pub x: f64,
    /// y position (m as an error, RMS or peak).
    pub y: f64,
    /// Heading (rad as an error, RMS or peak).
    pub theta: f64,
    /// x velocity (m/s as an error, RMS or peak).
    pub vx: f64,
    /// y velocity (m/s as an error, RMS or peak).
    pub vy: f64,
    /// Heading rate (rad/s as an error, RMS or peak).
    pub omega: f64,
}

impl PerState {
    /// From `[x, y, theta, vx, vy, omega]`.
    pub fn from_array(a: [f64; 6]) -> Self {
        PerState {
            x: a[0],
            y: a[1],
            theta: a[2],
            vx: a[3],
            vy: a[4],
            omega: a[5],
        }
    }
    /// As `[x, y, theta, vx, vy, omega]`.
    pub fn to_array(&self) -> [f64; 6] {
        [self.x, self.y, self.theta, self.vx, self.vy, self.omega]
    }
}

/// Violation count of one state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct StateViolations {
    /// Ticks with `|e| >= b` for this state.
    pub ticks: usize,
    /// Those ticks over all ticks of the run (0 for an empty run).
    pub time_fraction: f64,
}

/// Ticks where an error was at or beyond its bound (|e| >= b).
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Violations {
    /// Ticks where any of the six errors was at or beyond its bound.
    pub ticks: usize,
    /// Those ticks over all ticks of the run (0 for an empty run).
    pub time_fraction: f64,
    /// Position error x against `b_x` (m).
    pub x: StateViolations,
    /// Position error y against `b_y` (m).
    pub y: StateViolations,
    /// Heading error against `b_theta` (rad).
    pub theta: StateViolations,
    /// Rate error x against `bd_x` (m/s).
    pub vx: StateViolations,
    /// Rate error y against `bd_y` (m/s).
    pub vy: StateViolations,
    /// Heading rate error against `bd_theta` (rad/s).
    pub omega: StateViolations,
}

/// Allocation health over the run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct AllocationStats {
    /// Ticks whose command was beyond what the thrusters can give.
    pub saturated_ticks: usize,
    /// Solver answers other than "solved" (each fell back safely).
    pub solver_failures: u64,
}

/// First time after which each position/heading error stays inside its steady-state
/// bound `rho_ss` until the end (None: never settled).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct SettleTimes {
    /// Settle time of the x error (s).
    pub x: Option<f64>,
    /// Settle time of the y error (s).
    pub y: Option<f64>,
    /// Settle time of the heading error (s).
    pub theta: Option<f64>,
}

/// Everything `metrics.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Metrics {
    /// The scenario's name.
    pub scenario: String,
    /// The controller's name (`blf`, `asmc`, `pd`, or a user controller's `name()`).
    pub controller: String,
    /// Time covered: `ticks` control periods (s).
    pub duration_s: f64,
    /// Control ticks (log rows) the metrics cover.
    pub ticks: usize,
    /// Peaks are taken from this time on (s), `metrics.peak_after_s`.
    pub peak_after_s: f64,
    /// RMS of each error over all ticks (m, m, rad, m/s, m/s, rad/s).
    pub rms: PerState,
    /// Largest absolute error from `peak_after_s` on (same units).
    pub peak: PerState,
    /// Delta-V spent: the sum over ticks of the delivered thrusts times the control period
    /// over the total mass (m/s).
    pub delta_v_mps: f64,
    /// Ticks with an error at or beyond its bound.
    pub violations: Violations,
    /// Saturated commands and solver failures.
    pub allocation: AllocationStats,
    /// When each position and heading error settled inside `rho_ss` (s).
    pub settle_time_s: SettleTimes,
    /// Largest value each adaptive gain reached (None where the controller has fewer).
    pub gains_max: Vec<Option<f64>>,
    /// Gains at the last tick.
    pub gains_final: Vec<Option<f64>>,
    /// Ticks whose controller input was not usable (zero wrench, gains untouched): counted
    /// by the controller while the run ran; `None` when the metrics are recomputed from a
    /// log, which does not record it.
    pub controller_invalid_inputs: Option<u64>,
    /// The run reached its scenario's end; `false` for a run that stopped early (a signal,
    /// a stage error, a non-finite value, a panic), whose numbers cover `ticks` only.
    pub complete: bool,
    /// Why an incomplete run stopped.
    pub stop_reason: Option<String>,
}

fn errors_of(r: &LogRow) -> [f64; 6] {
    let e = &r.error;
    [e.e.x, e.e.y, e.e.z, e.ed.x, e.ed.y, e.ed.z]
}

fn bounds_of(r: &LogRow) -> [f64; 6] {
    let b = &r.bounds;
    [b.b.x, b.b.y, b.b.z, b.bd.x, b.bd.y, b.bd.z]
}

/// Computes the metrics of a run. `tick_s` is the control period, `rho_ss` the
/// steady-state bounds `[m, m, rad]`.
pub fn compute(
    scenario: &str,
    controller: &str,
    rows: &[LogRow],
    tick_s: f64,
    peak_after_s: f64,
    rho_ss: [f64; 3],
) -> Metrics {
    let n = rows.len();
    let mut sum_sq = [0.0f64; 6];
    let mut peak = [0.0f64; 6];
    let mut viol = [0usize; 6];
    let mut viol_any = 0usize;
    let mut delta_v = 0.0;
    let mut alloc = AllocationStats::default();
    let mut gains_max: Vec<Option<f64>> = vec![None; crate::msg::N_GAINS];
    for r in rows {
        let e = errors_of(r);
        let b = bounds_of(r);
        let mut any = false;
        for i in 0..6 {
            sum_sq[i] += e[i] * e[i];
            if r.t_s >= peak_after_s - 1e-9 {
                peak[i] = peak[i].max(e[i].abs());
            }
            if e[i].abs() >= b[i] {
                viol[i] += 1;
                any = true;
            }
        }
        viol_any += any as usize;
        delta_v += r.delivered.thrust_n.iter().sum::<f64>() * tick_s / r.state.mass_kg;
        alloc.saturated_ticks += r.cmd.saturated as usize;
        alloc.solver_failures += r.cmd.solver_failures as u64;
        for (m, g) in gains_max.iter_mut().zip(r.control.gains) {
            if let Some(g) = g {
                *m = Some(m.map_or(g, |m: f64| m.max(g)));
            }
        }
    }
    let frac = |k: usize| if n == 0 { 0.0 } else { k as f64 / n as f64 };
    let rms = sum_sq.map(|s| if n == 0 { 0.0 } else { (s / n as f64).sqrt() });
    let sv = |i: usize| StateViolations {
        ticks: viol[i],
        time_fraction: frac(viol[i]),
    };
    let settle = |i: usize| -> Option<f64> {
        // last tick outside the steady-state bound; settled from the next tick on
        match rows.iter().rposition(|r| errors_of(r)[i].abs() > rho_ss[i]) {
            None => rows.first().map(|r| r.t_s),
            Some(k) if k + 1 < n => Some(rows[k + 1].t_s),
            Some(_) => None,
        }
    };
    Metrics {
        scenario: scenario.to_string(),
        controller: controller.to_string(),
        duration_s: n as f64 * tick_s,
        ticks: n,
        peak_after_s,
        rms: PerState::from_array(rms),
        peak: PerState::from_array(peak),
        delta_v_mps: delta_v,
        violations: Violations {
            ticks: viol_any,
            time_fraction: frac(viol_any),
            x: sv(0),
            y: sv(1),
            theta: sv(2),
            vx: sv(3),
            vy: sv(4),
            omega: sv(5),
        },
        allocation: alloc,
        settle_time_s: SettleTimes {
            x: settle(0),
            y: settle(1),
            theta: settle(2),
        },
        gains_max,
        gains_final: rows
            .last()
            .map(|r| r.control.gains.to_vec())
            .unwrap_or_default(),
        controller_invalid_inputs: None,
        complete: true,
        stop_reason: None,
    }
}

impl Metrics {
    /// `metrics.json` text.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("metrics serialise") + "\n"
    }

    /// `metrics.json` text with the `contacts` object last when there is one; without
    /// one, exactly [`Metrics::to_json`].
    pub fn to_json_with(&self, contacts: Option<&crate::contact::ContactMetrics>) -> String {
        #[derive(Serialize)]
        struct WithContacts<'a> {
            #[serde(flatten)]
            metrics: &'a Metrics,
            contacts: &'a crate::contact::ContactMetrics,
        }
        match contacts {
            None => self.to_json(),
            Some(contacts) => {
                serde_json::to_string_pretty(&WithContacts {
                    metrics: self,
                    contacts,
                })
                .expect("metrics serialise")
                    + "\n"
            }
        }
    }

    /// A plain-text table for the terminal.
    pub fn table(&self) -> String {
        let mut s = String::new();
        s += &format!(
            "{} / {}  ({:.1} s, {} ticks)\n",
            self.scenario, self.controller, self.duration_s, self.ticks
        );
        s += &format!(
            "{:<22}{:>9}{:>9}{:>10}{:>10}{:>10}{:>12}\n",
            "", "x (m)", "y (m)", "th (rad)", "vx (m/s)", "vy (m/s)", "om (rad/s)"
        );
        let row = |name: &str, p: &PerState| {
            let a = p.to_array();
            format!(
                "{:<22}{:>9.4}{:>9.4}{:>10.4}{:>10.4}{:>10.4}{:>12.4}\n",
                name, a[0], a[1], a[2], a[3], a[4], a[5]
            )
        };
        s += &row("RMS", &self.rms);
        s += &row(&format!("peak after {} s", self.peak_after_s), &self.peak);
        let v = &self.violations;
        s += &format!(
            "{:<22}{:>9}{:>9}{:>10}{:>10}{:>10}{:>12}\n",
            "violation ticks",
            v.x.ticks,
            v.y.ticks,
            v.theta.ticks,
            v.vx.ticks,
            v.vy.ticks,
            v.omega.ticks
        );
        let st = |o: Option<f64>| {
            o.map(|t| format!("{t:.1} s"))
                .unwrap_or_else(|| "never".into())
        };
        s += &format!(
            "delta-V {:.3} m/s | ticks with any violation {} ({:.1}%) | allocation saturated {} ticks, solver failures {}\n",
            self.delta_v_mps,
            v.ticks,
            100.0 * v.time_fraction,
            self.allocation.saturated_ticks,
            self.allocation.solver_failures
        );
        s += &format!(
            "inside steady-state bounds from: x {}, y {}, theta {}\n",
            st(self.settle_time_s.x),
            st(self.settle_time_s.y),
            st(self.settle_time_s.theta)
        );
        let gm: Vec<String> = self
            .gains_max
            .iter()
            .flatten()
            .map(|g| format!("{g:.3e}"))
            .collect();
        s += &format!("largest adaptive gains: [{}]\n", gm.join(", "));
        if let Some(n) = self.controller_invalid_inputs.filter(|&n| n > 0) {
            s += &format!("controller inputs not usable (zero wrench): {n} ticks\n");
        }
        s
    }
}

/// The paper's Table 3 layout for two runs: RMS and peaks side by side with the
/// percentage improvement of `a` over `b` (`100 (b - a) / b`).
pub fn compare_table(a: &Metrics, b: &Metrics) -> String {
    let mut s = String::new();
    let hdr = format!(
        "{:<16}{:>9}{:>9}{:>10}{:>10}{:>10}{:>12}\n",
        "", "x (m)", "y (m)", "th (rad)", "vx (m/s)", "vy (m/s)", "om (rad/s)"
    );
    let line = |name: &str, v: [f64; 6]| {
        format!(
            "{:<16}{:>9.3}{:>9.3}{:>10.3}{:>10.3}{:>10.3}{:>12.3}\n",
            name, v[0], v[1], v[2], v[3], v[4], v[5]
        )
    };
    let imp = |x: [f64; 6], y: [f64; 6]| {
        let mut o = [0.0; 6];
        for i in 0..6 {
            o[i] = if y[i] > 0.0 {
                100.0 * (y[i] - x[i]) / y[i]
            } else {
                0.0
            };
        }
        o
    };
    s += &format!(
        "Root mean squared error ({} over the whole run)\n",
        a.scenario
    );
    s += &hdr;
    s += &line(&a.controller, a.rms.to_array());
    s += &line(&b.controller, b.rms.to_array());
    s += &line("% improvement", imp(a.rms.to_array(), b.rms.to_array()));
    s += &format!("Peak absolute error (after {} s)\n", a.peak_after_s);
    s += &hdr;
    s += &line(&a.controller, a.peak.to_array());
    s += &line(&b.controller, b.peak.to_array());
    s += &line("% improvement", imp(a.peak.to_array(), b.peak.to_array()));
    for m in [a, b] {
        s += &format!(
            "{:<6} delta-V {:.3} m/s, ticks with a violation {} ({:.1}% of the run), saturated ticks {}, solver failures {}\n",
            m.controller,
            m.delta_v_mps,
            m.violations.ticks,
            100.0 * m.violations.time_fraction,
            m.allocation.saturated_ticks,
            m.allocation.solver_failures
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::*;

    fn row(
        t_s: f64,
        e: [f64; 6],
        b: [f64; 6],
        thrust: [f64; 8],
        mass_kg: f64,
        gain1: f64,
    ) -> LogRow {
        let z = Vec3::zeros();
        LogRow {
            t_s,
            state: PlantState {
                t_s,
                pose_in_world: z,
                vel_in_world: z,
                mass_kg,
                izz_com_kgm2: 0.1,
                com_in_body_m: [0.0; 2],
            },
            reference: Reference {
                t_s,
                pose_in_world: z,
                vel_in_world: z,
                acc_in_world: z,
            },
            measurement: Measurement {
                t_s,
                pose_in_world: z,
                vel_in_world: z,
            },
            error: TrackingError {
                e: Vec3::new(e[0], e[1], e[2]),
                ed: Vec3::new(e[3], e[4], e[5]),
            },
            bounds: BoundsNow {
                b: Vec3::new(b[0], b[1], b[2]),
                b_dot: z,
                bd: Vec3::new(b[3], b[4], b[5]),
                bd_dot: z,
            },
            control: ControlOutput {
                tau_in_world: z,
                gains: [Some(gain1), Some(0.1), Some(0.1), None, None, None],
                barrier_clamped: [false; 6],
            },
            cmd: ThrustCmd {
                thrust_n: thrust,
                wrench_achieved_in_body: z,
                saturated: gain1 > 1.0,
                path: AllocPath::ActiveSet,
                solver_failures: 0,
            },
            delivered: Delivered {
                thrust_n: thrust,
                wrench_in_body: z,
            },
            payloads: "none".into(),
        }
    }

    #[test]
    fn metrics_by_hand() {
        let b = [0.1, 0.1, 0.5, 0.2, 0.2, 0.3];
        let rows = vec![
            row(
                0.0,
                [0.3, 0.0, 0.0, 0.0, 0.0, 0.0],
                b,
                [0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                5.0,
                0.1,
            ),
            row(
                1.0,
                [-0.04, 0.0, 0.6, 0.0, 0.0, 0.0],
                b,
                [0.7, 0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                8.0,
                2.0,
            ),
            // Every row's own mass divides its thrust: a delta-V taken with the first
            // row's mass (0.56 m/s) or the last row's (0.28 m/s) fails below.
            row(
                2.0,
                [0.03, 0.0, 0.0, 0.0, 0.0, -0.1],
                b,
                [0.0, 0.0, 0.7, 0.0, 0.0, 0.0, 0.0, 0.0],
                10.0,
                0.5,
            ),
        ];
        let m = compute("t", "blf", &rows, 1.0, 1.0, [0.05, 0.05, 0.4]);
        // RMS x = sqrt((0.09 + 0.0016 + 0.0009) / 3)
        assert!((m.rms.x - ((0.09f64 + 0.0016 + 0.0009) / 3.0).sqrt()).abs() < 1e-15);
        assert!((m.rms.theta - (0.36f64 / 3.0).sqrt()).abs() < 1e-15);
        // peaks from t >= 1 s only: |x| max(0.04, 0.03)
        assert_eq!(m.peak.x, 0.04);
        assert_eq!(m.peak.omega, 0.1);
        // delta-V = sum over ticks of (sum of thrusts) dt / m = 0.7/5 + 1.4/8 + 0.7/10
        //         = 0.14 + 0.175 + 0.07 = 0.385 m/s
        assert!((m.delta_v_mps - 0.385).abs() < 1e-15, "{}", m.delta_v_mps);
        // violations: tick 0 (x 0.3 >= 0.1), tick 1 (theta 0.6 >= 0.5)
        assert_eq!(m.violations.ticks, 2);
        assert_eq!(m.violations.x.ticks, 1);
        assert_eq!(m.violations.theta.ticks, 1);
        assert!((m.violations.time_fraction - 2.0 / 3.0).abs() < 1e-15);
        // settle: x is inside 0.05 from tick 1 on; theta from tick 2 on
        assert_eq!(m.settle_time_s.x, Some(1.0));
        assert_eq!(m.settle_time_s.theta, Some(2.0));
        assert_eq!(m.settle_time_s.y, Some(0.0));
        assert_eq!(m.gains_max[0], Some(2.0));
        assert_eq!(m.gains_max[3], None);
        assert_eq!(m.allocation.saturated_ticks, 1);
        let json: serde_json::Value = serde_json::from_str(&m.to_json()).unwrap();
        assert_eq!(json["violations"]["theta"]["ticks"], 1);
        assert_eq!(json["peak"]["x"], 0.04);
    }

    /// Settling and duration at their edges, by hand: an error exactly on its
    /// steady-state bound is inside it (`|e| <= rho`), a run whose last tick is outside has
    /// not settled, and the duration is ticks x period.
    #[test]
    fn settling_and_duration_at_the_edges() {
        let b = [1.0; 6];
        let none = [0.0; 8];
        let one = [0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        // x: 0.5, 0.25 (= rho, inside), 0.0; y: 0.0, 0.0, 0.5 (outside at the last tick)
        let rows = vec![
            row(0.0, [0.5, 0.0, 0.0, 0.0, 0.0, 0.0], b, one, 5.0, 0.1),
            row(0.25, [0.25, 0.0, 0.0, 0.0, 0.0, 0.0], b, none, 5.0, 0.1),
            row(0.5, [0.0, 0.5, 0.0, 0.0, 0.0, 0.0], b, none, 5.0, 0.1),
        ];
        let m = compute("t", "blf", &rows, 0.25, 0.0, [0.25, 0.25, 0.25]);
        assert_eq!(m.settle_time_s.x, Some(0.25));
        assert_eq!(m.settle_time_s.y, None);
        assert_eq!(m.settle_time_s.theta, Some(0.0));
        assert_eq!(m.duration_s, 0.75);
        assert_eq!(m.ticks, 3);
        // one tick of 0.7 N for 0.25 s on 5 kg (a period other than 1 s, so that
        // thrust x period and thrust / period differ)
        assert!((m.delta_v_mps - 0.035).abs() < 1e-15, "{}", m.delta_v_mps);
    }

    /// `metrics.json` with a `contacts` object: every metric as `to_json` writes it, then
    /// `contacts` as the last key; without one, exactly `to_json`.
    #[test]
    fn contacts_come_last_in_metrics_json() {
        let b = [1.0; 6];
        let rows = vec![row(
            0.0,
            [0.5, 0.0, 0.0, 0.0, 0.0, 0.0],
            b,
            [0.0; 8],
            5.0,
            0.1,
        )];
        let m = compute("t", "blf", &rows, 0.25, 0.0, [0.25, 0.25, 0.25]);
        assert_eq!(m.to_json_with(None), m.to_json());
        let c = crate::contact::ContactMetrics {
            contacts: 3,
            captures: 1,
            edge_hits: 2,
            ..Default::default()
        };
        let text = m.to_json_with(Some(&c));
        assert!(text.ends_with("\n"));
        let with: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text).unwrap();
        let plain: serde_json::Map<String, serde_json::Value> =
            serde_json::from_str(&m.to_json()).unwrap();
        // the text of to_json up to its closing brace, then `contacts`
        let head = m.to_json();
        let head = head.trim_end().strip_suffix('}').unwrap().trim_end();
        assert!(text.starts_with(head), "{text}");
        assert!(
            text[head.len()..].starts_with(",\n  \"contacts\": {"),
            "{text}"
        );
        assert_eq!(with["contacts"]["contacts"], 3);
        assert_eq!(with["contacts"]["edge_hits"], 2);
        assert_eq!(with.len(), plain.len() + 1);
        for (k, v) in &plain {
            assert_eq!(&with[k], v, "{k}");
        }
    }

    /// The numbers of a line of a printed table, after its label (`skip` words).
    fn numbers(line: &str, skip: usize) -> Vec<f64> {
        line.split_whitespace()
            .skip(skip)
            .map(|w| w.parse().unwrap())
            .collect()
    }

    /// The CLI's `run` table, every number checked against the hand-computed metrics of
    /// `metrics_by_hand` (3 ticks of 1 s, RMS x sqrt(0.0925/3) = 0.1756, ...).
    #[test]
    fn the_run_table_prints_the_metrics_it_was_given() {
        let b = [0.1, 0.1, 0.5, 0.2, 0.2, 0.3];
        let t = [0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let rows = vec![
            row(0.0, [0.3, 0.0, 0.0, 0.0, 0.0, 0.0], b, t, 5.0, 0.1),
            row(1.0, [-0.04, 0.0, 0.6, 0.0, 0.0, 0.0], b, t, 5.0, 2.0),
            row(2.0, [0.03, 0.0, 0.0, 0.0, 0.0, -0.1], b, t, 5.0, 0.5),
        ];
        let mut rows = rows;
        rows[1].cmd.solver_failures = 2;
        rows[2].cmd.solver_failures = 1;
        let mut m = compute("t", "blf", &rows, 1.0, 1.0, [0.05, 0.05, 0.4]);
        m.controller_invalid_inputs = Some(4);
        let text = m.table();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "t / blf  (3.0 s, 3 ticks)", "{text}");
        let rms = numbers(lines[2], 1);
        // sqrt(0.0925 / 3) = 0.17559, sqrt(0.36 / 3) = 0.34641, sqrt(0.01 / 3) = 0.05774
        assert_eq!(rms, vec![0.1756, 0.0, 0.3464, 0.0, 0.0, 0.0577], "{text}");
        assert!(lines[3].starts_with("peak after 1 s"), "{text}");
        assert_eq!(numbers(lines[3], 4), vec![0.04, 0.0, 0.6, 0.0, 0.0, 0.1]);
        assert_eq!(numbers(lines[4], 2), vec![1.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        // delta-V 3 x 0.7 N x 1 s / 5 kg = 0.42 m/s; 2 of 3 ticks violate = 66.7 %;
        // the tick with gain 2 > 1 is the saturated one (see `row`)
        assert_eq!(
            lines[5],
            "delta-V 0.420 m/s | ticks with any violation 2 (66.7%) | allocation saturated 1 ticks, solver failures 3"
        );
        assert_eq!(
            lines[6],
            "inside steady-state bounds from: x 1.0 s, y 0.0 s, theta 2.0 s"
        );
        assert_eq!(
            lines[7],
            "largest adaptive gains: [2.000e0, 1.000e-1, 1.000e-1]"
        );
        assert_eq!(
            lines[8],
            "controller inputs not usable (zero wrench): 4 ticks"
        );
        assert_eq!(lines.len(), 9);
        m.controller_invalid_inputs = Some(0);
        assert_eq!(m.table().lines().count(), 8);
        m.settle_time_s.y = None;
        assert!(m.table().contains("y never,"));
    }

    /// Table 3's layout: the improvement of `a` over `b` is `100 (b - a) / b`, and 0
    /// where `b` is 0 (no division by zero).
    #[test]
    fn the_compare_table_improvement_is_relative_to_the_second_run() {
        let b = [0.1, 0.1, 0.5, 0.2, 0.2, 0.3];
        let t = [0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let small = vec![
            row(0.0, [0.01, 0.0, 0.2, 0.0, 0.0, 0.0], b, t, 5.0, 0.1),
            row(1.0, [0.01, 0.0, 0.2, 0.0, 0.0, 0.0], b, t, 5.0, 0.1),
        ];
        let large = vec![
            row(0.0, [0.04, 0.0, 0.1, 0.0, 0.0, 0.0], b, t, 5.0, 0.1),
            row(1.0, [0.04, 0.0, 0.1, 0.0, 0.0, 0.0], b, t, 5.0, 2.0),
        ];
        let a = compute("s", "blf", &small, 1.0, 0.0, [0.05, 0.05, 0.4]);
        let c = compute("s", "asmc", &large, 1.0, 0.0, [0.05, 0.05, 0.4]);
        let text = compare_table(&a, &c);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "Root mean squared error (s over the whole run)");
        assert_eq!(numbers(lines[2], 1), vec![0.01, 0.0, 0.2, 0.0, 0.0, 0.0]);
        assert_eq!(numbers(lines[3], 1), vec![0.04, 0.0, 0.1, 0.0, 0.0, 0.0]);
        // x: 100 (0.04 - 0.01) / 0.04 = 75 %; theta: 100 (0.1 - 0.2) / 0.1 = -100 %
        assert_eq!(numbers(lines[4], 2), vec![75.0, 0.0, -100.0, 0.0, 0.0, 0.0]);
        assert_eq!(lines[5], "Peak absolute error (after 0 s)");
        assert_eq!(numbers(lines[7], 1), vec![0.01, 0.0, 0.2, 0.0, 0.0, 0.0]);
        assert_eq!(numbers(lines[8], 1), vec![0.04, 0.0, 0.1, 0.0, 0.0, 0.0]);
        assert_eq!(numbers(lines[9], 2), vec![75.0, 0.0, -100.0, 0.0, 0.0, 0.0]);
        // 2 ticks x 0.7 N x 1 s / 5 kg = 0.28 m/s; asmc: theta inside 0.5, x inside 0.1
        assert_eq!(
            lines[10],
            "blf    delta-V 0.280 m/s, ticks with a violation 0 (0.0% of the run), saturated ticks 0, solver failures 0"
        );
        assert_eq!(
            lines[11],
            "asmc   delta-V 0.280 m/s, ticks with a violation 0 (0.0% of the run), saturated ticks 1, solver failures 0"
        );
        assert_eq!(lines.len(), 12);
    }
}
