//! The report's figures, built from the runs' logs as read back from `log.csv`: the
//! paper's Figs. 3/8 (pose against the reference), 4/9 (errors in their bounds), 5/10
//! (rate errors in their bounds), 6/12 (body-frame inputs delivered by the thrusters), 11
//! (the XY path with the steady-state bounds and the load phases) and the adaptive gains.
//! Every time plot marks the payload events with vertical lines.

use crate::plot::{BLACK_RGB, Figure, GREY_RGB, Item, Panel, Rgb, padded};
use slider_core::control::ControllerKind;
use slider_core::log::LogRecord;
use slider_core::scenario::Scenario;

/// Width of every figure (px): an A4 page at about 190 dpi.
pub const WIDTH_PX: u32 = 1600;

/// The colour of a controller's curves.
pub fn controller_colour(k: ControllerKind) -> Rgb {
    match k {
        ControllerKind::Blf => (31, 119, 180),
        ControllerKind::Asmc => (214, 39, 40),
        ControllerKind::Pd => (148, 103, 189),
    }
}

/// BLF, ASMC, PD.
pub fn controller_label(k: ControllerKind) -> String {
    k.as_str().to_uppercase()
}

/// Load-phase colours, as the renderer's trail and the paper's Fig. 11: unloaded blue,
/// payload 1 green, payload 2 red, then more.
const PHASE_COLOURS: [Rgb; 6] = [
    (31, 119, 180),
    (44, 160, 44),
    (214, 39, 40),
    (255, 127, 14),
    (140, 86, 75),
    (23, 190, 207),
];

/// The envelope's colour (±b(t)).
pub const ENVELOPE_RGB: Rgb = (150, 150, 150);
/// The envelope's fill opacity (0 clear, 1 opaque).
pub const ENVELOPE_OPACITY: f64 = 0.35;

/// One controller's run as the figures need it.
pub struct RunView<'a> {
    /// The controller that ran.
    pub kind: ControllerKind,
    /// Its log rows.
    pub records: &'a [LogRecord],
}

/// Payload events of a scenario: (time s, text), in time order.
pub fn payload_events(s: &Scenario) -> Vec<(f64, String)> {
    let mut v = Vec::new();
    for ev in &s.file.events {
        v.push((ev.attach_s, format!("{} on", ev.payload)));
        if let Some(d) = ev.detach_s {
            v.push((d, format!("{} off", ev.payload)));
        }
    }
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v
}

fn event_lines(events: &[(f64, String)], with_text: bool) -> Vec<Item> {
    events
        .iter()
        .enumerate()
        .map(|(i, (t, text))| Item::VLine {
            x: *t,
            colour: GREY_RGB,
            text: with_text.then(|| text.clone()),
            label: (i == 0).then(|| "payload on/off".to_string()),
        })
        .collect()
}

fn time_range(runs: &[RunView]) -> (f64, f64) {
    let lo = runs
        .iter()
        .filter_map(|r| r.records.first())
        .map(|r| r.t_s)
        .fold(f64::INFINITY, f64::min);
    let hi = runs
        .iter()
        .filter_map(|r| r.records.last())
        .map(|r| r.t_s)
        .fold(f64::NEG_INFINITY, f64::max);
    if lo.is_finite() && hi > lo {
        (lo, hi)
    } else {
        padded(lo, hi, 0.0)
    }
}

fn value_range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    padded(lo, hi, 0.06)
}

const AXES: [&str; 3] = ["x", "y", "theta"];
const POSE_UNITS: [&str; 3] = ["m", "m", "rad"];
const RATE_UNITS: [&str; 3] = ["m/s", "m/s", "rad/s"];

fn height_for(rows: usize) -> u32 {
    80 + 420 * rows as u32
}

/// Figs. 3 and 8: x, y, theta of every controller against the reference.
pub fn pose_figure(name: &str, runs: &[RunView], events: &[(f64, String)]) -> Figure {
    let tr = time_range(runs);
    let panels = (0..3)
        .map(|i| {
            let mut items = Vec::new();
            // BLF last, on top (the legend lists them in drawing order)
            for r in runs.iter().rev() {
                items.push(Item::Line {
                    points: r.records.iter().map(|q| (q.t_s, q.pose[i])).collect(),
                    colour: controller_colour(r.kind),
                    width: 2,
                    dashed: false,
                    label: Some(controller_label(r.kind)),
                });
            }
            // the reference on top, dashed, so it shows where the curves follow it
            if let Some(r) = runs.first() {
                items.push(Item::Line {
                    points: r.records.iter().map(|q| (q.t_s, q.pose_des[i])).collect(),
                    colour: BLACK_RGB,
                    width: 2,
                    dashed: true,
                    label: Some("reference".into()),
                });
            }
            items.extend(event_lines(events, i == 0));
            let yr = value_range(runs.iter().flat_map(|r| {
                r.records
                    .iter()
                    .flat_map(move |q| [q.pose[i], q.pose_des[i]])
            }));
            Panel::time_series(
                format!("{} against the reference", AXES[i]),
                format!("{} ({})", AXES[i], POSE_UNITS[i]),
                tr,
                yr,
                false,
                items,
            )
        })
        .collect();
    Figure {
        title: format!("{name}: position and heading against the reference (paper Figs. 3 and 8)"),
        width: WIDTH_PX,
        height: height_for(3),
        cols: 1,
        panels,
    }
}

/// Figs. 4/9 (`rates` false) and 5/10 (`rates` true): each error with its bound as a
/// shaded envelope ±b(t) (from the first run's log; the bounds depend on time only) and
/// the ticks with |e| >= b marked per controller.
pub fn error_figure(name: &str, runs: &[RunView], events: &[(f64, String)], rates: bool) -> Figure {
    let tr = time_range(runs);
    let err = |q: &LogRecord, i: usize| if rates { q.ed[i] } else { q.e[i] };
    let bound = |q: &LogRecord, i: usize| if rates { q.bd[i] } else { q.b[i] };
    let panels = (0..3)
        .map(|i| {
            let mut items = Vec::new();
            if let Some(r) = runs.first() {
                items.push(Item::Band {
                    upper: r.records.iter().map(|q| (q.t_s, bound(q, i))).collect(),
                    lower: r.records.iter().map(|q| (q.t_s, -bound(q, i))).collect(),
                    colour: ENVELOPE_RGB,
                    opacity: ENVELOPE_OPACITY,
                    label: Some(if rates { "±b_d(t)" } else { "±b(t)" }.into()),
                });
            }
            // BLF last, on top (the legend lists them in drawing order)
            for r in runs.iter().rev() {
                items.push(Item::Line {
                    points: r.records.iter().map(|q| (q.t_s, err(q, i))).collect(),
                    colour: controller_colour(r.kind),
                    width: 2,
                    dashed: false,
                    label: Some(controller_label(r.kind)),
                });
            }
            let mut marked = false;
            for r in runs {
                let pts: Vec<(f64, f64)> = r
                    .records
                    .iter()
                    .filter(|q| err(q, i).abs() >= bound(q, i))
                    .map(|q| (q.t_s, err(q, i)))
                    .collect();
                if !pts.is_empty() {
                    items.push(Item::Markers {
                        points: pts,
                        colour: controller_colour(r.kind),
                        label: (!marked).then(|| {
                            if rates {
                                "|de| >= b_d (violation)"
                            } else {
                                "|e| >= b (violation)"
                            }
                            .to_string()
                        }),
                    });
                    marked = true;
                }
            }
            items.extend(event_lines(events, i == 0));
            let yr = value_range(runs.iter().flat_map(|r| {
                r.records
                    .iter()
                    .flat_map(move |q| [err(q, i), bound(q, i), -bound(q, i)])
            }));
            let (sym, units) = if rates {
                (format!("de_{}", AXES[i]), RATE_UNITS[i])
            } else {
                (format!("e_{}", AXES[i]), POSE_UNITS[i])
            };
            Panel::time_series(
                format!("{sym} and its bound"),
                format!("{sym} ({units})"),
                tr,
                yr,
                false,
                items,
            )
        })
        .collect();
    let what = if rates {
        "rate errors and their bounds (paper Figs. 5 and 10)"
    } else {
        "errors and their bounds (paper Figs. 4 and 9)"
    };
    Figure {
        title: format!("{name}: {what}"),
        width: WIDTH_PX,
        height: height_for(3),
        cols: 1,
        panels,
    }
}

/// Figs. 6 and 12: the body-frame force and torque the thrusters delivered, one figure
/// per controller.
pub fn inputs_figure(name: &str, run: &RunView, events: &[(f64, String)]) -> Figure {
    let tr = time_range(std::slice::from_ref(run));
    let labels = ["F_x body (N)", "F_y body (N)", "tau_z body (N m)"];
    let titles = [
        "body-frame force along X_B",
        "body-frame force along Y_B",
        "torque about Z_B",
    ];
    let panels = (0..3)
        .map(|i| {
            let mut items = vec![Item::Line {
                points: run
                    .records
                    .iter()
                    .map(|q| (q.t_s, q.wrench_body[i]))
                    .collect(),
                colour: controller_colour(run.kind),
                width: 2,
                dashed: false,
                label: Some(format!("{} (delivered)", controller_label(run.kind))),
            }];
            items.extend(event_lines(events, i == 0));
            Panel::time_series(
                titles[i].into(),
                labels[i].into(),
                tr,
                value_range(run.records.iter().map(|q| q.wrench_body[i])),
                false,
                items,
            )
        })
        .collect();
    Figure {
        title: format!(
            "{name}: control inputs delivered by the thrusters, {} (paper Figs. 6 and 12)",
            controller_label(run.kind)
        ),
        width: WIDTH_PX,
        height: height_for(3),
        cols: 1,
        panels,
    }
}

/// Load phase of a row: 0 unloaded, else 1 + the index of the last declared payload
/// attached (the renderer's rule).
fn phase_of(s: &Scenario, q: &LogRecord) -> usize {
    s.file
        .payloads
        .iter()
        .enumerate()
        .filter(|(_, p)| q.payloads.contains(&p.name))
        .map(|(k, _)| k + 1)
        .max()
        .unwrap_or(0)
}

fn phase_label(s: &Scenario, phase: usize) -> String {
    if phase == 0 {
        "unloaded".into()
    } else {
        let p = &s.file.payloads[phase - 1];
        format!("{} on ({} kg)", p.name, p.mass_kg)
    }
}

/// Fig. 11: per controller, the XY path coloured by load phase, the desired path and the
/// steady-state bound (an ellipse of half-axes rho_ss x, y) at points along it, with
/// equal scales on both axes.
pub fn xy_figure(name: &str, s: &Scenario, runs: &[RunView]) -> Figure {
    let rho = s.file.bounds.rho_ss;
    let cols = runs.len().clamp(1, 3);
    let panel_w = WIDTH_PX as f64 / cols as f64;
    // Square-ish panels; the data ranges are widened so both axes have the same scale.
    let height = (panel_w * 1.2).round() as u32 + 80;
    let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for r in runs {
        for q in r.records {
            for (x, y) in [
                (q.pose[0], q.pose[1]),
                (q.pose_des[0] - rho[0], q.pose_des[1] - rho[1]),
                (q.pose_des[0] + rho[0], q.pose_des[1] + rho[1]),
            ] {
                x_lo = x_lo.min(x);
                x_hi = x_hi.max(x);
                y_lo = y_lo.min(y);
                y_hi = y_hi.max(y);
            }
        }
    }
    let (x_lo, x_hi) = padded(x_lo, x_hi, 0.05);
    let (y_lo, y_hi) = padded(y_lo, y_hi, 0.05);
    // the panels widen one range so both axes have the same scale
    let (xr, yr) = ((x_lo, x_hi), (y_lo, y_hi));

    let panels = runs
        .iter()
        .map(|r| {
            let mut items = Vec::new();
            items.push(Item::Line {
                points: r
                    .records
                    .iter()
                    .map(|q| (q.pose_des[0], q.pose_des[1]))
                    .collect(),
                colour: BLACK_RGB,
                width: 2,
                dashed: true,
                label: Some("desired path".into()),
            });
            // the steady-state bound at about 24 points along the run
            let n = r.records.len();
            let step = (n / 24).max(1);
            let mut first = true;
            for q in r.records.iter().step_by(step) {
                let pts = (0..=48)
                    .map(|k| {
                        let a = k as f64 * std::f64::consts::TAU / 48.0;
                        (
                            q.pose_des[0] + rho[0] * a.cos(),
                            q.pose_des[1] + rho[1] * a.sin(),
                        )
                    })
                    .collect();
                items.push(Item::Line {
                    points: pts,
                    colour: GREY_RGB,
                    width: 1,
                    dashed: false,
                    label: first.then(|| "steady-state bound rho_ss".to_string()),
                });
                first = false;
            }
            // the path in one polyline per load phase (each starting where the last ended)
            let mut seen = vec![false; s.file.payloads.len() + 1];
            let mut k = 0;
            while k < n {
                let ph = phase_of(s, &r.records[k]);
                let mut j = k;
                while j + 1 < n && phase_of(s, &r.records[j + 1]) == ph {
                    j += 1;
                }
                let start = k.saturating_sub(1);
                let pts = r.records[start..=j]
                    .iter()
                    .map(|q| (q.pose[0], q.pose[1]))
                    .collect();
                items.push(Item::Line {
                    points: pts,
                    colour: PHASE_COLOURS[ph % PHASE_COLOURS.len()],
                    width: 3,
                    dashed: false,
                    label: (!seen[ph]).then(|| phase_label(s, ph)),
                });
                seen[ph] = true;
                k = j + 1;
            }
            if let Some(q) = r.records.first() {
                items.push(Item::Markers {
                    points: vec![(q.pose[0], q.pose[1])],
                    colour: BLACK_RGB,
                    label: Some("start".into()),
                });
            }
            Panel {
                title: format!("{} path", controller_label(r.kind)),
                x_label: "x (m)".into(),
                y_label: "y (m)".into(),
                x_range: xr,
                y_range: yr,
                y_log: false,
                items,
                legend: true,
                equal_aspect: true,
                x_ticks: Vec::new(),
                y_ticks: Vec::new(),
            }
        })
        .collect();
    Figure {
        title: format!(
            "{name}: XY path by load phase, desired path and steady-state bounds (paper Fig. 11)"
        ),
        width: WIDTH_PX,
        height,
        cols,
        panels,
    }
}

/// Gain colours for up to six gains.
const GAIN_COLOURS: [Rgb; 6] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
];

/// The adaptive gains of one run as log10 lines; None when the run has no gains.
fn gain_items(records: &[LogRecord], dashed: bool, suffix: &str) -> Vec<Item> {
    (0..slider_core::msg::N_GAINS)
        .filter_map(|j| {
            let pts: Vec<(f64, f64)> = records
                .iter()
                .filter_map(|q| q.gains[j].filter(|g| *g > 0.0).map(|g| (q.t_s, g.log10())))
                .collect();
            (!pts.is_empty()).then(|| Item::Line {
                points: pts,
                colour: GAIN_COLOURS[j],
                width: 2,
                dashed,
                label: Some(format!("K{}{suffix}", j + 1)),
            })
        })
        .collect()
}

fn log_range(items: &[Item]) -> (f64, f64) {
    let vals = items.iter().flat_map(|it| match it {
        Item::Line { points, .. } => points.iter().map(|p| p.1).collect::<Vec<_>>(),
        _ => Vec::new(),
    });
    let (lo, hi) = value_range(vals);
    (lo.min(hi - 1.0), hi)
}

/// The adaptive gains over time on a log scale: one panel per adaptive controller
/// (BLF six, ASMC three); None when no run adapts.
pub fn gains_figure(name: &str, runs: &[RunView], events: &[(f64, String)]) -> Option<Figure> {
    let tr = time_range(runs);
    let panels: Vec<Panel> = runs
        .iter()
        .filter_map(|r| {
            let mut items = gain_items(r.records, false, "");
            if items.is_empty() {
                return None;
            }
            let yr = log_range(&items);
            items.extend(event_lines(events, true));
            Some(Panel::time_series(
                format!("{} adaptive gains", controller_label(r.kind)),
                "gain (log scale)".into(),
                tr,
                yr,
                true,
                items,
            ))
        })
        .collect();
    if panels.is_empty() {
        return None;
    }
    let n = panels.len();
    Some(Figure {
        title: format!("{name}: adaptive gains over time (log scale)"),
        width: WIDTH_PX,
        height: height_for(n),
        cols: 1,
        panels,
    })
}

/// The remedy demonstration: gains with the remedy off and on (same log axis) and the
/// cumulative delta-V of both.
pub fn remedy_figure(
    title: &str,
    off: &[LogRecord],
    on: &[LogRecord],
    events: &[(f64, String)],
) -> Figure {
    let tr = time_range(&[
        RunView {
            kind: ControllerKind::Blf,
            records: off,
        },
        RunView {
            kind: ControllerKind::Blf,
            records: on,
        },
    ]);
    let off_items = gain_items(off, false, "");
    let on_items = gain_items(on, false, "");
    let all: Vec<Item> = off_items.iter().chain(on_items.iter()).cloned().collect();
    let yr = log_range(&all);
    let mut panels = Vec::new();
    for (what, mut items) in [("remedy off", off_items), ("remedy on", on_items)] {
        items.extend(event_lines(events, true));
        panels.push(Panel::time_series(
            format!("adaptive gains, {what}"),
            "gain (log scale)".into(),
            tr,
            yr,
            true,
            items,
        ));
    }
    let cum = |rows: &[LogRecord]| -> Vec<(f64, f64)> {
        let mut acc = 0.0;
        let mut out = Vec::with_capacity(rows.len());
        for (k, q) in rows.iter().enumerate() {
            out.push((q.t_s, acc));
            let dt = rows
                .get(k + 1)
                .map(|n| n.t_s - q.t_s)
                .or_else(|| k.checked_sub(1).map(|p| q.t_s - rows[p].t_s))
                .unwrap_or(0.0);
            let m = q.mass_kg.unwrap_or(1.0);
            acc += q.thrust_n.iter().sum::<f64>() * dt / m;
        }
        out
    };
    let (dv_off, dv_on) = (cum(off), cum(on));
    let yr = value_range(dv_off.iter().chain(dv_on.iter()).map(|p| p.1));
    let mut items = vec![
        Item::Line {
            points: dv_off,
            colour: (214, 39, 40),
            width: 3,
            dashed: false,
            label: Some("remedy off".into()),
        },
        Item::Line {
            points: dv_on,
            colour: (44, 160, 44),
            width: 3,
            dashed: false,
            label: Some("remedy on".into()),
        },
    ];
    items.extend(event_lines(events, false));
    panels.push(Panel::time_series(
        "cumulative delta-V".into(),
        "delta-V (m/s)".into(),
        tr,
        yr,
        false,
        items,
    ));
    Figure {
        title: title.to_string(),
        width: WIDTH_PX,
        height: height_for(3),
        cols: 1,
        panels,
    }
}
