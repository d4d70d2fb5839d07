//! `compare-real`: the recording against two twins. The closed-loop twin runs the
//! scenario (the recording's, or `--scenario`) from the recording's first pose and
//! velocity for the recording's length with the named controller; it follows the
//! scenario's `[reference]` and `[[events]]` (the payload schedule an import writes
//! there). The open-loop twin replays the recorded valve commands ([`crate::replay`],
//! one window over the whole recording from its first measured state, the scenario's
//! nominal parameters). Outputs in `DIR`: `twin_closed_loop/` (a run directory of
//! `slider-sim`), `twin_open_loop/` (the recording's `log.csv` with the pose, velocity
//! and error columns replaced by the replay's, and its `scenario.toml`), one figure per
//! state (`state_x.png` ... overlaid real, closed loop, open loop), and `comparison.md`:
//! residual RMS and max per state for both twins and the three runs' metrics side by side.
//!
//! The closed-loop twin follows the scenario's reference: for an imported recording that
//! is the recorded one (`kind = "recorded"`), which the log's reference columns hold too;
//! `comparison.md` states the largest difference (non-zero with a `--scenario` of another
//! reference). Twin rows are linearly interpolated to the recording's times. A closed
//! loop that stops early (a non-finite value, a stage error) keeps its run directory; the
//! comparison is then made over the rows it reached, says so, and
//! [`Comparison::closed_stop`] carries the reason (the CLI exits with 3).

use std::path::{Path, PathBuf};

use slider_core::control::{ControllerKind, wrap_angle};
use slider_core::scenario::Scenario;
use slider_doc::doc::markdown_table;
use slider_doc::plot::{Figure, Item, Panel, padded, write_figure};

use slider_core::log::LogRow;
use slider_sim::run::RunError;
use slider_sim::session::{Interrupt, Progress, RunSession, Stop};

use crate::params::Values;
use crate::recording::Recording;
use crate::replay::{Replay, commanded_pulses};
use crate::{IdentError, write_file};

/// States compared: name, unit for figures, scale to that unit.
pub const STATES: [(&str, &str, f64); 6] = [
    ("x", "m", 1.0),
    ("y", "m", 1.0),
    ("theta", "rad", 1.0),
    ("vx", "m/s", 1.0),
    ("vy", "m/s", 1.0),
    ("omega", "rad/s", 1.0),
];

/// One trajectory on the recording's times: `[x, y, theta, vx, vy, omega]` per row.
pub type Track = Vec<[f64; 6]>;

/// RMS and max of real minus twin per state.
#[derive(Debug, Clone, PartialEq)]
pub struct ResidualStats {
    /// RMS per state of [`STATES`] (their units).
    pub rms: [f64; 6],
    /// Largest absolute difference per state.
    pub max: [f64; 6],
}

/// Error metrics computed the same way for the three runs (from pose minus the logged
/// reference, heading wrapped).
#[derive(Debug, Clone, PartialEq)]
pub struct RunMetrics {
    /// RMS tracking error `[x m, y m, theta rad]`.
    pub rms_e: [f64; 3],
    /// Largest absolute tracking error `[x m, y m, theta rad]`.
    pub peak_e: [f64; 3],
    /// Sum of thrust impulses over the mass (m/s).
    pub delta_v_mps: f64,
}

/// What `compare-real` found.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The recording's measured trajectory.
    pub real: Track,
    /// The twin with its controller on the recording's reference.
    pub closed_loop: Track,
    /// The twin replaying the recording's commands.
    pub open_loop: Track,
    /// Real minus closed loop.
    pub closed_stats: ResidualStats,
    /// Real minus open loop.
    pub open_stats: ResidualStats,
    /// Error metrics of the real run, the closed loop and the open loop, in that order.
    pub metrics: [RunMetrics; 3],
    /// Largest distance between the logged reference and the scenario's (m).
    pub reference_mismatch_m: f64,
    /// The closed loop's run directory (`twin_closed_loop`).
    pub closed_dir: PathBuf,
    /// The open loop's run directory (`twin_open_loop`).
    pub open_dir: PathBuf,
    /// The closed-loop twin's controller (`blf`, `asmc`, `pd`).
    pub closed_loop_controller: String,
    /// The closed loop stopped early: why, and the recording rows its comparison covers.
    pub closed_stop: Option<ClosedLoopStop>,
}

/// A closed-loop twin that did not reach the recording's end.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoopStop {
    /// Why it stopped.
    pub reason: String,
    /// The signal that stopped it (SIGINT, SIGTERM), if one did.
    pub signal: Option<i32>,
    /// Ticks it ran, of the ticks the recording's length needs.
    pub ticks: usize,
    /// Ticks the recording's length needs.
    pub total_ticks: usize,
    /// Recording rows up to its last tick (the closed-loop statistics cover these).
    pub rows_compared: usize,
}

fn stats(real: &Track, twin: &Track) -> ResidualStats {
    let n = real.len().min(twin.len()).max(1) as f64;
    let mut rms = [0.0; 6];
    let mut max = [0.0f64; 6];
    for (r, t) in real.iter().zip(twin) {
        for i in 0..6 {
            let d = if i == 2 {
                wrap_angle(r[i] - t[i])
            } else {
                r[i] - t[i]
            };
            rms[i] += d * d;
            max[i] = max[i].max(d.abs());
        }
    }
    ResidualStats {
        rms: rms.map(|s| (s / n).sqrt()),
        max,
    }
}

fn metrics_of(
    track: &Track,
    des: &[[f64; 3]],
    thr: &[[f64; 8]],
    dt: &[f64],
    mass: &[f64],
) -> RunMetrics {
    let n = track.len().max(1) as f64;
    let mut rms = [0.0; 3];
    let mut peak = [0.0f64; 3];
    let mut dv = 0.0;
    for k in 0..track.len() {
        for i in 0..3 {
            let e = if i == 2 {
                wrap_angle(track[k][i] - des[k][i])
            } else {
                track[k][i] - des[k][i]
            };
            rms[i] += e * e;
            peak[i] = peak[i].max(e.abs());
        }
        dv += thr[k].iter().sum::<f64>() * dt[k] / mass[k];
    }
    RunMetrics {
        rms_e: rms.map(|s| (s / n).sqrt()),
        peak_e: peak,
        delta_v_mps: dv,
    }
}

/// Linear interpolation of `(t, v)` samples at `at` (held beyond the ends).
fn interp(t: &[f64], v: &[[f64; 6]], at: f64) -> [f64; 6] {
    let j = t.partition_point(|x| *x <= at);
    if j == 0 {
        return v[0];
    }
    if j >= t.len() {
        return v[t.len() - 1];
    }
    let a = (at - t[j - 1]) / (t[j] - t[j - 1]);
    std::array::from_fn(|i| v[j - 1][i] + a * (v[j][i] - v[j - 1][i]))
}

/// The closed-loop scenario: `base` from the recording's first state for its length.
fn closed_loop_scenario(
    base: &Scenario,
    rec: &Recording,
    controller: Option<ControllerKind>,
) -> Result<Scenario, IdentError> {
    let mut t: toml::Table =
        toml::from_str(&base.resolved_toml()).map_err(|e| IdentError::Model {
            what: e.to_string(),
        })?;
    let tc = base.file.timing.control_period_s;
    let span = rec.t_s[rec.len() - 1] - rec.t_s[0] + tc;
    let ticks = (span / tc).round().max(1.0);
    t.insert("duration_s".into(), toml::Value::Float(ticks * tc));
    let arr = |v: [f64; 3]| toml::Value::Array(v.iter().map(|x| toml::Value::Float(*x)).collect());
    let mut init = toml::Table::new();
    init.insert("pose".into(), arr(rec.pose[0]));
    init.insert("velocity".into(), arr(rec.vel[0]));
    t.insert("initial".into(), toml::Value::Table(init));
    if let Some(c) = controller {
        t.insert("controller".into(), toml::Value::String(c.as_str().into()));
    }
    let text = toml::to_string(&t).map_err(|e| IdentError::Model {
        what: e.to_string(),
    })?;
    Ok(Scenario::from_str_at(&text, base.source.as_deref())?)
}

/// Writes the open-loop twin's run directory: the recording's log with its pose,
/// velocity, error and measurement columns replaced.
fn write_open_loop_dir(rec: &Recording, track: &Track, dir: &Path) -> Result<(), IdentError> {
    let io = |p: &Path, e: std::io::Error| IdentError::Write {
        path: p.display().to_string(),
        source: e,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let src = rec.dir.join("log.csv");
    let text = std::fs::read_to_string(&src).map_err(|e| io(&src, e))?;
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let header: Vec<String> = rd
        .headers()
        .map_err(|e| IdentError::Model {
            what: e.to_string(),
        })?
        .iter()
        .map(String::from)
        .collect();
    let col = |name: &str| header.iter().position(|h| h == name);
    let mut out = Vec::new();
    out.extend_from_slice(header.join(",").as_bytes());
    out.push(b'\n');
    for (k, rowr) in rd.records().enumerate() {
        let row = rowr.map_err(|e| IdentError::Model {
            what: e.to_string(),
        })?;
        if k >= track.len() {
            break;
        }
        let mut cells: Vec<String> = row.iter().map(String::from).collect();
        let s = track[k];
        let r = &rec.records[k];
        let mut set = |name: &str, v: f64| {
            if let Some(i) = col(name) {
                let mut b = Vec::new();
                slider_core::log::push_f64(&mut b, v);
                cells[i] = String::from_utf8_lossy(&b).into_owned();
            }
        };
        let names = ["x_m", "y_m", "theta_rad", "vx_mps", "vy_mps", "omega_radps"];
        let meas = [
            "meas_x_m",
            "meas_y_m",
            "meas_theta_rad",
            "meas_vx_mps",
            "meas_vy_mps",
            "meas_omega_radps",
        ];
        for i in 0..6 {
            set(names[i], s[i]);
            set(meas[i], s[i]);
        }
        for i in 0..3 {
            let e = if i == 2 {
                wrap_angle(s[i] - r.pose_des[i])
            } else {
                s[i] - r.pose_des[i]
            };
            set(["e_x_m", "e_y_m", "e_theta_rad"][i], e);
            // rate error: the recording's reference rate is its velocity minus its rate error
            let vdes = r.vel[i] - r.ed[i];
            set(
                ["ed_x_mps", "ed_y_mps", "ed_theta_radps"][i],
                s[3 + i] - vdes,
            );
        }
        out.extend_from_slice(cells.join(",").as_bytes());
        out.push(b'\n');
    }
    let p = dir.join("log.csv");
    std::fs::write(&p, out).map_err(|e| io(&p, e))?;
    write_file(&dir.join("scenario.toml"), &rec.scenario.resolved_toml())
}

/// Runs both twins against `rec` and writes everything into `out` (module doc).
pub fn compare_real(
    rec: &Recording,
    scenario: Option<&Scenario>,
    controller: Option<ControllerKind>,
    out: &Path,
    interrupt: Option<Interrupt>,
    progress: impl FnMut(usize, usize),
) -> Result<Comparison, IdentError> {
    let base = scenario.unwrap_or(&rec.scenario);
    std::fs::create_dir_all(out).map_err(|source| IdentError::Write {
        path: out.display().to_string(),
        source,
    })?;
    let n = rec.len();
    let t0 = rec.t_s[0];
    let real: Track = (0..n)
        .map(|k| {
            let (p, v) = (rec.pose[k], rec.vel[k]);
            [p[0], p[1], p[2], v[0], v[1], v[2]]
        })
        .collect();

    // Closed loop, through the run session, so a run that stops early keeps its rows.
    let s_cl = closed_loop_scenario(base, rec, controller)?;
    let closed_dir = out.join("twin_closed_loop");
    let mut progress = progress;
    let mut session = RunSession::to_dir(&s_cl, &closed_dir).map_err(RunError::from)?;
    if let Some(i) = interrupt {
        session = session.interruptible(i);
    }
    let mut session = session.observe(move |_: &LogRow, p: Progress| {
        progress(p.done, p.total);
        Ok(())
    });
    session.run_to_end().map_err(RunError::from)?;
    let total_ticks = session.sim().n_ticks();
    let run = session.finish().map_err(RunError::from)?;
    let tw: Vec<f64> = run.rows.iter().map(|r| r.t_s + t0).collect();
    let vw: Vec<[f64; 6]> = run
        .rows
        .iter()
        .map(|r| {
            let (p, v) = (r.state.pose_in_world, r.state.vel_in_world);
            [p.x, p.y, p.z, v.x, v.y, v.z]
        })
        .collect();
    // the recording rows the closed loop reached (all of them unless it stopped)
    let n_cl = match (run.stop.is_some(), tw.last()) {
        (false, _) => n,
        (true, None) => 0,
        (true, Some(last)) => rec.t_s.partition_point(|t| *t <= *last + 1e-9),
    };
    let closed_stop = run.stop.as_ref().map(|stop| ClosedLoopStop {
        reason: stop.to_string(),
        signal: match stop {
            Stop::Interrupted { signal } => Some(*signal),
            _ => None,
        },
        ticks: run.rows.len(),
        total_ticks,
        rows_compared: n_cl,
    });
    let closed_loop: Track = rec.t_s[..n_cl]
        .iter()
        .map(|t| interp(&tw, &vw, *t))
        .collect();
    let reference_mismatch_m = run
        .rows
        .iter()
        .zip(&rec.records)
        .map(|(r, l)| {
            let d = r.reference.pose_in_world;
            ((d.x - l.pose_des[0]).powi(2) + (d.y - l.pose_des[1]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max);

    // Open loop: one window from the first measured state.
    let values = Values::nominal(base);
    let mut rec_open = rec.clone();
    rec_open.scenario = base.clone();
    let cmd = commanded_pulses(&rec_open);
    let replay = Replay::new(
        &rec_open,
        &cmd,
        &Values {
            latency_s: 0.0,
            ..values
        },
    )?;
    let poses = replay.window(0, n, &real[0])?;
    let open_loop: Track = (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let dt = rec.t_s[b] - rec.t_s[a];
            let v: [f64; 3] = std::array::from_fn(|i| {
                if dt > 0.0 {
                    (poses[b][i] - poses[a][i]) / dt
                } else {
                    0.0
                }
            });
            [poses[k][0], poses[k][1], poses[k][2], v[0], v[1], v[2]]
        })
        .collect();
    let open_dir = out.join("twin_open_loop");
    write_open_loop_dir(rec, &open_loop, &open_dir)?;

    // Figures, one per state.
    let (ta, tb) = (t0, rec.t_s[n - 1].max(t0 + 1e-3));
    for (i, (name, unit, k)) in STATES.iter().enumerate() {
        let line = |tr: &Track| -> Vec<(f64, f64)> {
            rec.t_s
                .iter()
                .zip(tr)
                .map(|(t, s)| (*t, s[i] * k))
                .collect()
        };
        let (r, c, o) = (line(&real), line(&closed_loop), line(&open_loop));
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, y) in r.iter().chain(&c).chain(&o) {
            lo = lo.min(*y);
            hi = hi.max(*y);
        }
        if (hi - lo).is_nan() || hi - lo <= 1e-9 {
            hi = lo + 1.0;
        }
        let fig = Figure {
            title: format!("{name}: real and twins"),
            width: 1200,
            height: 500,
            cols: 1,
            panels: vec![Panel::time_series(
                (*name).to_string(),
                format!("{name} ({unit})"),
                (ta, tb),
                padded(lo, hi, 0.05),
                false,
                vec![
                    Item::Line {
                        points: r,
                        colour: (0, 0, 0),
                        width: 2,
                        dashed: false,
                        label: Some("real".into()),
                    },
                    Item::Line {
                        points: c,
                        colour: (31, 119, 180),
                        width: 1,
                        dashed: false,
                        label: Some("twin, closed loop".into()),
                    },
                    Item::Line {
                        points: o,
                        colour: (214, 39, 40),
                        width: 1,
                        dashed: true,
                        label: Some("twin, open loop".into()),
                    },
                ],
            )],
        };
        write_figure(&fig, out, &format!("state_{name}"))?;
    }

    let closed_stats = stats(&real, &closed_loop);
    let open_stats = stats(&real, &open_loop);
    let des: Vec<[f64; 3]> = rec.records.iter().map(|r| r.pose_des).collect();
    let thr_real: Vec<[f64; 8]> = rec.records.iter().map(|r| r.thrust_n).collect();
    let dts: Vec<f64> = (0..n).map(|k| rec.row_end_s(k) - rec.t_s[k]).collect();
    let mass: Vec<f64> = rec
        .records
        .iter()
        .map(|r| r.mass_kg.unwrap_or(base.platform.mass_kg))
        .collect();
    // the closed-loop row holding at each recording time
    let held_cl: Vec<usize> = rec.t_s[..n_cl]
        .iter()
        .map(|t| {
            tw.partition_point(|x| *x <= *t)
                .saturating_sub(1)
                .min(run.rows.len() - 1)
        })
        .collect();
    let thr_cl: Vec<[f64; 8]> = held_cl
        .iter()
        .map(|&j| run.rows[j].delivered.thrust_n)
        .collect();
    let des_cl: Vec<[f64; 3]> = held_cl
        .iter()
        .map(|&j| {
            let d = run.rows[j].reference.pose_in_world;
            [d.x, d.y, d.z]
        })
        .collect();
    let metrics = [
        metrics_of(&real, &des, &thr_real, &dts, &mass),
        metrics_of(&closed_loop, &des_cl, &thr_cl, &dts, &mass),
        metrics_of(&open_loop, &des, &thr_real, &dts, &mass),
    ];
    let cmp = Comparison {
        real,
        closed_loop,
        open_loop,
        closed_stats,
        open_stats,
        metrics,
        reference_mismatch_m,
        closed_dir,
        open_dir,
        closed_loop_controller: s_cl.file.controller.as_str().to_string(),
        closed_stop,
    };
    write_file(&out.join("comparison.md"), &comparison_md(&cmp, rec))?;
    Ok(cmp)
}

fn g(x: f64) -> String {
    format!("{x:.4e}")
}

/// `comparison.md`.
pub fn comparison_md(c: &Comparison, rec: &Recording) -> String {
    let mut s = format!("# Real against twin: {}\n\n", rec.dir.display());
    if let Some(st) = &c.closed_stop {
        s.push_str(&format!(
            "**The closed-loop twin stopped early** after {} of {} ticks: {}. Its run directory holds those rows; its residuals and metrics below cover the first {} of the recording's {} rows.\n\n",
            st.ticks,
            st.total_ticks,
            st.reason,
            st.rows_compared,
            c.real.len()
        ));
    }
    s.push_str("## Residuals, real minus twin\n\n");
    let header: Vec<String> = [
        "state",
        "closed loop RMS",
        "closed loop max",
        "open loop RMS",
        "open loop max",
    ]
    .map(String::from)
    .into();
    let rows: Vec<Vec<String>> = STATES
        .iter()
        .enumerate()
        .map(|(i, (n, u, _))| {
            vec![
                format!("{n} ({u})"),
                g(c.closed_stats.rms[i]),
                g(c.closed_stats.max[i]),
                g(c.open_stats.rms[i]),
                g(c.open_stats.max[i]),
            ]
        })
        .collect();
    s.push_str(&markdown_table(&header, &rows));
    s.push_str("\n## Metrics side by side\n\nErrors are pose minus each run's reference (heading wrapped); delta-V is the thrust impulse over the mass.\n\n");
    let header: Vec<String> = ["metric", "real", "twin, closed loop", "twin, open loop"]
        .map(String::from)
        .into();
    let mut rows = Vec::new();
    for (i, n) in ["x (m)", "y (m)", "theta (rad)"].iter().enumerate() {
        rows.push(vec![
            format!("RMS e {n}"),
            g(c.metrics[0].rms_e[i]),
            g(c.metrics[1].rms_e[i]),
            g(c.metrics[2].rms_e[i]),
        ]);
    }
    for (i, n) in ["x (m)", "y (m)", "theta (rad)"].iter().enumerate() {
        rows.push(vec![
            format!("peak e {n}"),
            g(c.metrics[0].peak_e[i]),
            g(c.metrics[1].peak_e[i]),
            g(c.metrics[2].peak_e[i]),
        ]);
    }
    rows.push(vec![
        "delta-V (m/s)".into(),
        g(c.metrics[0].delta_v_mps),
        g(c.metrics[1].delta_v_mps),
        g(c.metrics[2].delta_v_mps),
    ]);
    s.push_str(&markdown_table(&header, &rows));
    s.push_str(&format!(
        "\nThe closed-loop twin follows the scenario's reference; it differs from the logged one by at most {} m.\n\nRun directories: `{}`, `{}` (`slider-twin render` and `view` replay them).\n",
        g(c.reference_mismatch_m),
        c.closed_dir.display(),
        c.open_dir.display()
    ));
    s
}
