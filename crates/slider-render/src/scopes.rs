//! Scope panels: the experiment as time plots beside the scene, drawn with an egui
//! [`egui::Painter`] (no GPU here; `super::panels` puts the shapes on a texture, a window
//! viewer on its surface).
//!
//! What it draws, over the whole log's time range with a cursor at the frame's time:
//! `e_x, e_y, e_theta` inside the shaded `+-b(t)` and the rate errors inside `+-b_d(t)`,
//! each with a strip of violation markers (`|e| >= b`, the log's own rows) along its
//! top; the delivered body wrench `F_x, F_y, tau_z`; the eight thrusters as a
//! logic-analyser raster of valve states (open where the row's delivered thrust is
//! above zero); the adaptive gains on a log scale; payload attach and detach times as
//! dashed lines on every plot. Several runs overlay, each in its colour
//! ([`RUN_COLOURS`]); the first run's bounds are shaded.
//!
//! Inputs: [`Replay`]s (log rows) and a time. Outputs: egui shapes in the rectangles
//! of a [`ScopesLayout`], all on whole pixels, so tests can find the cursor, a marker or
//! a lit valve at the pixel computed from the log ([`x_of_t`]). Limits: non-finite
//! values are skipped (a gap in the curve), never drawn; an interval of markers or of
//! an open valve is at least [`MIN_INTERVAL_PX`] wide so a one-tick pulse stays
//! visible; curves are reduced to at most four points per pixel column.

use egui::{Align2, Color32, FontId, Mesh, Painter, Pos2, Rect, Shape, Stroke, pos2, vec2};

use crate::frame::phase_colour;
use crate::replay::Replay;

/// The cursor at the frame's time: one pixel column across every scope.
pub const CURSOR: Color32 = Color32::from_rgb(255, 140, 0);
/// Violation markers (`|e| >= b` in that row).
pub const VIOLATION: Color32 = Color32::from_rgb(215, 25, 25);
/// Background of a plot.
pub const PLOT_BG: Color32 = Color32::WHITE;
/// The shaded `+-b(t)` band.
pub const BOUND_FILL: Color32 = Color32::from_rgb(218, 229, 244);
/// The edges of that band.
pub const BOUND_EDGE: Color32 = Color32::from_rgb(120, 150, 200);
/// Background of the panels around the plots.
pub const PANEL_BG: Color32 = Color32::from_rgb(236, 238, 242);
/// Text.
pub const TEXT: Color32 = Color32::from_rgb(40, 44, 52);
/// Colour of run 0, 1, ... in the legend, the curves, the raster and the ghosts.
pub const RUN_COLOURS: [Color32; 4] = [
    Color32::from_rgb(25, 25, 25),
    Color32::from_rgb(0, 110, 200),
    Color32::from_rgb(190, 50, 150),
    Color32::from_rgb(0, 145, 110),
];
/// The six gains of one run, when only one run is drawn.
pub const GAIN_COLOURS: [Color32; 6] = [
    Color32::from_rgb(25, 25, 25),
    Color32::from_rgb(0, 110, 200),
    Color32::from_rgb(190, 50, 150),
    Color32::from_rgb(0, 145, 110),
    Color32::from_rgb(150, 100, 30),
    Color32::from_rgb(110, 110, 110),
];
/// Height of one run's lane of violation markers at the top of an error plot (px).
pub const MARKER_LANE_PX: f32 = 4.0;
/// Narrowest marker or lit valve interval (px).
pub const MIN_INTERVAL_PX: f32 = 1.0;
/// Width of the label gutter left of the plots (px).
pub const GUTTER_PX: f32 = 40.0;
/// Height of the text block (HUD and legend) above the plots (px).
pub const HEADER_PX: f32 = 58.0;
/// Height of the time axis below the plots (px).
pub const AXIS_PX: f32 = 18.0;
/// Gap between two plots (px).
pub const GAP_PX: f32 = 3.0;

/// One scope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScopeKind {
    /// `e_i` inside `+-b_i(t)`, i = 0 (x), 1 (y), 2 (theta).
    Error(usize),
    /// `ed_i` inside `+-bd_i(t)`.
    RateError(usize),
    /// Delivered body wrench component i (`F_x, F_y, tau_z`).
    Wrench(usize),
    /// The eight valves as a raster.
    Thrusters,
    /// The adaptive gains, log scale.
    Gains,
}

/// The scopes, top to bottom.
pub const SCOPES: [ScopeKind; 11] = [
    ScopeKind::Error(0),
    ScopeKind::Error(1),
    ScopeKind::Error(2),
    ScopeKind::RateError(0),
    ScopeKind::RateError(1),
    ScopeKind::RateError(2),
    ScopeKind::Wrench(0),
    ScopeKind::Wrench(1),
    ScopeKind::Wrench(2),
    ScopeKind::Thrusters,
    ScopeKind::Gains,
];

/// Where each part of the scope column goes (px, whole pixels).
#[derive(Debug, Clone, PartialEq)]
pub struct ScopesLayout {
    /// The whole scope column.
    pub area: Rect,
    /// HUD and legend.
    pub header: Rect,
    /// The data area of each scope (the time axis maps onto its width).
    pub plots: Vec<(ScopeKind, Rect)>,
    /// Time tick labels.
    pub axis: Rect,
}

impl ScopesLayout {
    /// The layout of `area` (px); the thruster raster gets 8 px per valve, the other
    /// scopes share the rest evenly.
    pub fn new(area: Rect) -> Self {
        let x0 = (area.min.x + GUTTER_PX).round();
        let x1 = (area.max.x - 8.0).round().max(x0 + 1.0);
        let header = Rect::from_min_max(area.min, pos2(area.max.x, area.min.y + HEADER_PX));
        let top = header.max.y.round();
        let bottom = (area.max.y - AXIS_PX).round().max(top + 1.0);
        let n = SCOPES.len() as f32;
        let avail = bottom - top - GAP_PX * (n - 1.0);
        let raster_h = 64.0f32.min(avail / n * 1.3).max(8.0).floor();
        let each = ((avail - raster_h) / (n - 1.0)).floor().max(4.0);
        let mut y = top;
        let mut plots = Vec::with_capacity(SCOPES.len());
        for kind in SCOPES {
            let h = if kind == ScopeKind::Thrusters {
                raster_h
            } else {
                each
            };
            plots.push((kind, Rect::from_min_max(pos2(x0, y), pos2(x1, y + h))));
            y += h + GAP_PX;
        }
        let axis = Rect::from_min_max(pos2(x0, y - GAP_PX), pos2(x1, area.max.y));
        Self {
            area,
            header,
            plots,
            axis,
        }
    }

    /// The rectangle of `kind`.
    pub fn rect_of(&self, kind: ScopeKind) -> Option<Rect> {
        self.plots.iter().find(|(k, _)| *k == kind).map(|(_, r)| *r)
    }
}

/// x (px) of time `t_s` in a plot `rect` over `[t0_s, t1_s]` (clamped to the plot).
pub fn x_of_t(rect: Rect, t0_s: f64, t1_s: f64, t_s: f64) -> f32 {
    let span = t1_s - t0_s;
    let u = if span > 0.0 {
        ((t_s - t0_s) / span).clamp(0.0, 1.0)
    } else {
        0.0
    };
    rect.min.x + (u * f64::from(rect.width())) as f32
}

/// The pixel column of the cursor at `t_s`.
pub fn cursor_column(rect: Rect, t0_s: f64, t1_s: f64, t_s: f64) -> f32 {
    x_of_t(rect, t0_s, t1_s, t_s).floor().min(rect.max.x - 1.0)
}

/// Time (s) at pixel x in a plot `rect` over `[t0_s, t1_s]`, the inverse of [`x_of_t`]
/// (click-to-seek).
pub fn t_of_x(rect: Rect, t0_s: f64, t1_s: f64, x_px: f32) -> f64 {
    let u = f64::from(((x_px - rect.min.x) / rect.width().max(1.0)).clamp(0.0, 1.0));
    t0_s + u * (t1_s - t0_s)
}

/// Intervals `[t_start, t_end)` of consecutive rows where `pred` holds; a row lasts to
/// the next row's time, the last row to `t_last_s`.
pub fn row_intervals(t_s: &[f64], t_last_s: f64, pred: impl Fn(usize) -> bool) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start: Option<f64> = None;
    for k in 0..t_s.len() {
        let on = pred(k);
        match (on, start) {
            (true, None) => start = Some(t_s[k]),
            (false, Some(a)) => {
                out.push((a, t_s[k]));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(a) = start {
        out.push((a, t_last_s.max(a)));
    }
    out
}

/// The pixel span `[x_start, x_end)` an interval is drawn over (at least
/// [`MIN_INTERVAL_PX`], inside the plot).
pub fn interval_px(rect: Rect, t0_s: f64, t1_s: f64, (a, b): (f64, f64)) -> (f32, f32) {
    let xa = x_of_t(rect, t0_s, t1_s, a);
    let xb = x_of_t(rect, t0_s, t1_s, b).max(xa + MIN_INTERVAL_PX);
    if xb > rect.max.x {
        ((rect.max.x - MIN_INTERVAL_PX).min(xa), rect.max.x)
    } else {
        (xa, xb)
    }
}

/// A payload put on or taken off.
#[derive(Debug, Clone, PartialEq)]
pub struct PayloadEvent {
    /// Log time of the first row with the new load (s).
    pub t_s: f64,
    /// The payload's name.
    pub name: String,
    /// Put on (true) or taken off.
    pub attached: bool,
    /// Load phase colour index of the payload (1 = first declared).
    pub phase: u8,
}

/// What the scopes of one run draw, computed once from its rows.
#[derive(Debug, Clone)]
pub struct RunTrace {
    /// Legend text.
    pub label: String,
    /// Colour of the run's curves.
    pub colour: Color32,
    /// Row times (s).
    pub t_s: Vec<f64>,
    /// Errors per row, `e_x` (m), `e_y` (m), `e_theta` (rad).
    pub e: [Vec<f64>; 3],
    /// Rate errors per row (m/s, m/s, rad/s).
    pub ed: [Vec<f64>; 3],
    /// Error bounds per row (m, m, rad).
    pub b: [Vec<f64>; 3],
    /// Rate error bounds per row (m/s, m/s, rad/s).
    pub bd: [Vec<f64>; 3],
    /// Delivered body wrench per row (log `fx_body_n`, `fy_body_n`, `tz_body_nm`: N, N, N m).
    pub wrench: [Vec<f64>; 3],
    /// `gain1..gain6`; `None` where the log has no value (or it is not positive and
    /// finite, so it has no logarithm).
    pub gains: [Vec<Option<f64>>; 6],
    /// Per thruster: intervals with the valve open (delivered thrust > 0).
    pub open: [Vec<(f64, f64)>; 8],
    /// Per axis: intervals with `|e| >= b` / `|ed| >= bd`.
    pub out_e: [Vec<(f64, f64)>; 3],
    /// Likewise for the rate errors.
    pub out_ed: [Vec<(f64, f64)>; 3],
    /// Payload changes, in time order.
    pub events: Vec<PayloadEvent>,
}

impl RunTrace {
    /// The trace of `replay`, drawn in `colour`, over rows that last until `t_end_s`
    /// (the last row's tick end).
    pub fn new(replay: &Replay, label: String, colour: Color32) -> Self {
        let r = &replay.records;
        let t_s: Vec<f64> = r.iter().map(|q| q.t_s).collect();
        let t_last = replay.time_range().1;
        let col = |f: &dyn Fn(usize) -> f64| -> Vec<f64> { (0..r.len()).map(f).collect() };
        let e = [0, 1, 2].map(|i| col(&|k| r[k].e[i]));
        let ed = [0, 1, 2].map(|i| col(&|k| r[k].ed[i]));
        let b = [0, 1, 2].map(|i| col(&|k| r[k].b[i]));
        let bd = [0, 1, 2].map(|i| col(&|k| r[k].bd[i]));
        let wrench = [0, 1, 2].map(|i| col(&|k| r[k].wrench_body[i]));
        let gains = [0, 1, 2, 3, 4, 5].map(|i| {
            r.iter()
                .map(|q| q.gains[i].filter(|g| g.is_finite() && *g > 0.0))
                .collect()
        });
        let open = [0, 1, 2, 3, 4, 5, 6, 7].map(|l| {
            row_intervals(&t_s, t_last, |k| {
                r[k].thrust_n.get(l).is_some_and(|f| *f > 0.0)
            })
        });
        let out_e =
            [0, 1, 2].map(|i| row_intervals(&t_s, t_last, |k| r[k].e[i].abs() >= r[k].b[i]));
        let out_ed =
            [0, 1, 2].map(|i| row_intervals(&t_s, t_last, |k| r[k].ed[i].abs() >= r[k].bd[i]));
        let mut events = Vec::new();
        let names = replay.payload_names();
        for k in 0..r.len() {
            let before: &[String] = if k == 0 { &[] } else { &r[k - 1].payloads };
            let now = &r[k].payloads;
            let phase = |n: &str| {
                names
                    .iter()
                    .position(|m| m == n)
                    .map_or(0, |i| (i + 1).min(255) as u8)
            };
            for n in now.iter().filter(|n| !before.contains(n)) {
                events.push(PayloadEvent {
                    t_s: r[k].t_s,
                    name: n.clone(),
                    attached: true,
                    phase: phase(n),
                });
            }
            for n in before.iter().filter(|n| !now.contains(n)) {
                events.push(PayloadEvent {
                    t_s: r[k].t_s,
                    name: n.clone(),
                    attached: false,
                    phase: phase(n),
                });
            }
        }
        Self {
            label,
            colour,
            t_s,
            e,
            ed,
            b,
            bd,
            wrench,
            gains,
            open,
            out_e,
            out_ed,
            events,
        }
    }
}

/// The scopes of one or more runs over one time range, with the value ranges of every
/// plot fixed once (so the axes do not jump from frame to frame).
#[derive(Debug, Clone)]
pub struct Scopes {
    /// The runs, run 0 first (its load and HUD are the header's).
    pub runs: Vec<RunTrace>,
    /// Start of the time axis (s).
    pub t0_s: f64,
    /// End of the time axis (s).
    pub t1_s: f64,
    /// Half-range of each error / rate error / wrench plot (value units).
    pub e_max: [f64; 3],
    /// Half-range of each rate error plot (m/s, m/s, rad/s).
    pub ed_max: [f64; 3],
    /// Half-range of each wrench plot (N, N, N m).
    pub wrench_max: [f64; 3],
    /// Decades of the gain plot, `[log10 low, log10 high]`.
    pub gain_decades: [f64; 2],
    /// Run 0's payload names (the legend's load phases).
    pub payload_names: Vec<String>,
}

/// The largest finite `|v|`, or 0.
fn max_abs<'a>(vs: impl Iterator<Item = &'a f64>) -> f64 {
    vs.filter(|v| v.is_finite())
        .fold(0.0, |m, v| m.max(v.abs()))
}

/// A half-range that shows `v_max`, at least `floor`, and 1 when there is nothing.
fn half_range(v_max: f64, floor: f64) -> f64 {
    let r = 1.2 * v_max.max(floor);
    if r.is_finite() && r > 0.0 { r } else { 1.0 }
}

impl Scopes {
    /// The scopes of `runs` (run 0 first: its bounds are shaded); each run is labelled by
    /// its controller (and its scenario when they differ).
    pub fn new(replays: &[&Replay]) -> Self {
        let scenarios: Vec<&str> = replays
            .iter()
            .map(|r| r.scene.scenario_name.as_str())
            .collect();
        let same_scenario = scenarios.windows(2).all(|w| w[0] == w[1]);
        let runs: Vec<RunTrace> = replays
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let label = if same_scenario {
                    r.scene.controller_name.clone()
                } else {
                    format!("{} ({})", r.scene.controller_name, r.scene.scenario_name)
                };
                RunTrace::new(r, label, RUN_COLOURS[i % RUN_COLOURS.len()])
            })
            .collect();
        let ranges: Vec<(f64, f64)> = replays
            .iter()
            .filter(|r| !r.records.is_empty())
            .map(|r| r.time_range())
            .collect();
        let t0 = ranges.iter().map(|r| r.0).fold(f64::INFINITY, f64::min);
        let t1 = ranges.iter().map(|r| r.1).fold(f64::NEG_INFINITY, f64::max);
        let (t0_s, t1_s) = if t0.is_finite() && t1.is_finite() && t1 > t0 {
            (t0, t1)
        } else if t0.is_finite() {
            (t0, t0 + 1.0)
        } else {
            (0.0, 1.0)
        };
        // Errors and rate errors: the largest error, or the final bound when larger, so the
        // bound shrinks into view and the error at the end is readable.
        let last_b = |f: &dyn Fn(&RunTrace) -> &Vec<f64>| {
            runs.first()
                .and_then(|r| f(r).iter().rev().find(|v| v.is_finite()).copied())
                .unwrap_or(0.0)
        };
        let e_max = [0, 1, 2].map(|i| {
            half_range(
                max_abs(runs.iter().flat_map(|r| r.e[i].iter())),
                last_b(&|r| &r.b[i]),
            )
        });
        let ed_max = [0, 1, 2].map(|i| {
            half_range(
                max_abs(runs.iter().flat_map(|r| r.ed[i].iter())),
                last_b(&|r| &r.bd[i]),
            )
        });
        let wrench_max = [0, 1, 2]
            .map(|i| half_range(max_abs(runs.iter().flat_map(|r| r.wrench[i].iter())), 0.0));
        let logs = runs
            .iter()
            .flat_map(|r| r.gains.iter().flatten().flatten())
            .map(|g| g.log10())
            .filter(|l| l.is_finite());
        let (lo, hi) = logs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), l| {
            (a.min(l), b.max(l))
        });
        let gain_decades = if lo.is_finite() && hi.is_finite() {
            let (a, b) = (lo.floor(), hi.ceil());
            if b > a { [a, b] } else { [a, a + 1.0] }
        } else {
            [0.0, 1.0]
        };
        Self {
            payload_names: replays
                .first()
                .map(|r| r.payload_names().to_vec())
                .unwrap_or_default(),
            runs,
            t0_s,
            t1_s,
            e_max,
            ed_max,
            wrench_max,
            gain_decades,
        }
    }
}

/// What the header says about the frame (run 0 at the cursor).
#[derive(Debug, Clone, PartialEq)]
pub struct HudText {
    /// The scenario's name.
    pub scenario: String,
    /// The cursor's time, clamped to the log (s).
    pub t_s: f64,
    /// Attached payloads joined by ` + `, or `none`.
    pub load: String,
    /// Total mass (kg).
    pub mass_kg: f64,
    /// Delta-V spent up to `t_s` (m/s).
    pub delta_v_mps: f64,
}

fn font(size: f32) -> FontId {
    FontId::proportional(size)
}

/// A filled axis-aligned rectangle as a mesh (not feathered: its pixels are exactly
/// those whose centres lie inside).
fn fill(mesh: &mut Mesh, min: Pos2, max: Pos2, colour: Color32) {
    if max.x > min.x && max.y > min.y {
        mesh.add_colored_rect(Rect::from_min_max(min, max), colour);
    }
}

/// Points of a series for a polyline over the plot: at most first, min, max, last per
/// pixel column; a non-finite value ends a piece.
fn decimate(
    rect: Rect,
    t0: f64,
    t1: f64,
    t_s: &[f64],
    v: impl Fn(usize) -> Option<f32>,
) -> Vec<Vec<Pos2>> {
    let mut pieces: Vec<Vec<Pos2>> = Vec::new();
    let mut cur: Vec<Pos2> = Vec::new();
    let mut col: Option<(i64, Pos2, Pos2, Pos2, Pos2)> = None;
    let flush = |cur: &mut Vec<Pos2>, c: (i64, Pos2, Pos2, Pos2, Pos2)| {
        let (_, first, lo, hi, last) = c;
        cur.push(first);
        if lo.y < hi.y {
            cur.push(lo);
            cur.push(hi);
        } else {
            cur.push(hi);
            cur.push(lo);
        }
        cur.push(last);
    };
    for k in 0..t_s.len() {
        let Some(y) = v(k).filter(|y| y.is_finite()) else {
            if let Some(c) = col.take() {
                flush(&mut cur, c);
            }
            if cur.len() > 1 {
                pieces.push(std::mem::take(&mut cur));
            }
            cur.clear();
            continue;
        };
        let x = x_of_t(rect, t0, t1, t_s[k]);
        let p = pos2(x, y);
        let c = x.floor() as i64;
        col = match col {
            Some((cc, first, lo, hi, _)) if cc == c => Some((
                cc,
                first,
                if p.y < lo.y { p } else { lo },
                if p.y > hi.y { p } else { hi },
                p,
            )),
            other => {
                if let Some(o) = other {
                    flush(&mut cur, o);
                }
                Some((c, p, p, p, p))
            }
        };
    }
    if let Some(c) = col {
        flush(&mut cur, c);
    }
    if cur.len() > 1 {
        pieces.push(cur);
    }
    for piece in &mut pieces {
        piece.dedup();
    }
    pieces
}

/// y (px) of `v` in the value area `[top, bottom]` for the range `[-half, half]`,
/// clamped to the area.
fn y_lin(top: f32, bottom: f32, half: f64, v: f64) -> f32 {
    let u = (0.5 - 0.5 * v / half).clamp(0.0, 1.0);
    top + (u * f64::from(bottom - top)) as f32
}

/// The number as a short label (`0.05`, `1.2`, `150`).
fn short(v: f64) -> String {
    let a = v.abs();
    if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 0.1 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

/// A nice time tick step (s) for a span: 1, 2, 5 times a power of ten, about 6 ticks.
fn tick_step(span_s: f64) -> f64 {
    let raw = (span_s / 6.0).max(1e-9);
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

/// Which shapes of the scopes to draw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// Everything.
    All,
    /// What does not change with the frame's time: plots, bounds, markers, raster,
    /// events, axes (drawn once and cached by `super::panels`).
    Static,
    /// What does: the header (HUD), each plot's label with its value now, the cursor.
    Dynamic,
}

/// Draws the scopes (and the header) of `scopes` at time `t_s` into `layout`; `part`
/// picks the static or the changing shapes, or both. Static then dynamic gives the same
/// picture as all at once (the dynamic shapes lie over the static ones).
pub fn paint_scopes(
    painter: &Painter,
    layout: &ScopesLayout,
    scopes: &Scopes,
    hud: &HudText,
    t_s: f64,
    part: Part,
) {
    let mut hidden = painter.clone();
    hidden.set_invisible();
    let (sp, dp) = match part {
        Part::All => (painter.clone(), painter.clone()),
        Part::Static => (painter.clone(), hidden),
        Part::Dynamic => (hidden, painter.clone()),
    };
    let painter = &sp;
    let (t0, t1) = (scopes.t0_s, scopes.t1_s);
    // The area's background is the caller's ([`PANEL_BG`]; a clear is cheaper than a
    // rectangle through egui's shader).
    paint_header(&dp, layout.header, scopes, hud);
    let run0 = scopes.runs.first();
    let k0 = run0.map(|r| r.t_s.partition_point(|t| *t <= t_s).saturating_sub(1));
    let value_at = |series: &[f64]| k0.and_then(|k| series.get(k).copied());
    for (kind, rect) in &layout.plots {
        let rect = *rect;
        let mut bg = Mesh::default();
        fill(&mut bg, rect.min, rect.max, PLOT_BG);
        painter.add(Shape::mesh(bg));
        let lanes = scopes.runs.len().max(1) as f32;
        match *kind {
            ScopeKind::Error(i) | ScopeKind::RateError(i) => {
                let rate = matches!(kind, ScopeKind::RateError(_));
                let half = if rate {
                    scopes.ed_max[i]
                } else {
                    scopes.e_max[i]
                };
                let strip = rect.min.y + MARKER_LANE_PX * lanes;
                let (top, bottom) = (strip + 1.0, rect.max.y);
                // shaded +-b(t) of run 0
                if let Some(r) = run0 {
                    let b = if rate { &r.bd[i] } else { &r.b[i] };
                    let mut m = Mesh::default();
                    for k in 0..r.t_s.len() {
                        let bk = b[k];
                        if !bk.is_finite() || bk <= 0.0 {
                            continue;
                        }
                        let xa = x_of_t(rect, t0, t1, r.t_s[k]);
                        // the last row ends where it is (a live run's future stays blank)
                        let xb = r
                            .t_s
                            .get(k + 1)
                            .map_or((xa + MIN_INTERVAL_PX).min(rect.max.x), |t| {
                                x_of_t(rect, t0, t1, *t)
                            });
                        fill(
                            &mut m,
                            pos2(xa, y_lin(top, bottom, half, bk)),
                            pos2(xb, y_lin(top, bottom, half, -bk)),
                            BOUND_FILL,
                        );
                    }
                    painter.add(Shape::mesh(m));
                    for sign in [1.0, -1.0] {
                        for piece in decimate(rect, t0, t1, &r.t_s, |k| {
                            let bk = b[k];
                            (bk.is_finite() && bk > 0.0)
                                .then(|| y_lin(top, bottom, half, sign * bk))
                        }) {
                            painter.add(Shape::line(piece, Stroke::new(1.0, BOUND_EDGE)));
                        }
                    }
                }
                let zero = y_lin(top, bottom, half, 0.0).floor();
                let mut m = Mesh::default();
                fill(
                    &mut m,
                    pos2(rect.min.x, zero),
                    pos2(rect.max.x, zero + 1.0),
                    Color32::from_gray(200),
                );
                painter.add(Shape::mesh(m));
                paint_events(painter, scopes, rect, top);
                for r in scopes.runs.iter().rev() {
                    let v = if rate { &r.ed[i] } else { &r.e[i] };
                    for piece in decimate(rect, t0, t1, &r.t_s, |k| {
                        Some(y_lin(top, bottom, half, v[k])).filter(|_| v[k].is_finite())
                    }) {
                        painter.add(Shape::line(piece, Stroke::new(1.25, r.colour)));
                    }
                }
                // violation markers, one lane per run
                let mut m = Mesh::default();
                for (j, r) in scopes.runs.iter().enumerate() {
                    let y = rect.min.y + MARKER_LANE_PX * j as f32;
                    let out = if rate { &r.out_ed[i] } else { &r.out_e[i] };
                    for iv in out {
                        let (xa, xb) = interval_px(rect, t0, t1, *iv);
                        fill(&mut m, pos2(xa, y), pos2(xb, y + MARKER_LANE_PX), VIOLATION);
                    }
                }
                painter.add(Shape::mesh(m));
                let axis = ["x", "y", "θ"][i];
                let unit = match (rate, i) {
                    (false, 2) => "rad",
                    (false, _) => "m",
                    (true, 2) => "rad/s",
                    (true, _) => "m/s",
                };
                let name = if rate {
                    format!("ė_{axis}")
                } else {
                    format!("e_{axis}")
                };
                let (vs, bs) = match run0 {
                    Some(r) if rate => (value_at(&r.ed[i]), value_at(&r.bd[i])),
                    Some(r) => (value_at(&r.e[i]), value_at(&r.b[i])),
                    None => (None, None),
                };
                let now = match (vs, bs) {
                    (Some(v), Some(b)) if v.is_finite() && b.is_finite() => {
                        format!("   {v:+.3}   b {b:.3}")
                    }
                    _ => String::new(),
                };
                label(&dp, rect, top, &format!("{name} [{unit}]{now}"));
                gutter_range(painter, rect, top, bottom, half);
            }
            ScopeKind::Wrench(i) => {
                let half = scopes.wrench_max[i];
                let (top, bottom) = (rect.min.y + 1.0, rect.max.y);
                let zero = y_lin(top, bottom, half, 0.0).floor();
                let mut m = Mesh::default();
                fill(
                    &mut m,
                    pos2(rect.min.x, zero),
                    pos2(rect.max.x, zero + 1.0),
                    Color32::from_gray(200),
                );
                painter.add(Shape::mesh(m));
                paint_events(painter, scopes, rect, top);
                for r in scopes.runs.iter().rev() {
                    let v = &r.wrench[i];
                    for piece in decimate(rect, t0, t1, &r.t_s, |k| {
                        Some(y_lin(top, bottom, half, v[k])).filter(|_| v[k].is_finite())
                    }) {
                        painter.add(Shape::line(piece, Stroke::new(1.25, r.colour)));
                    }
                }
                let (name, unit) = [("F_x", "N"), ("F_y", "N"), ("τ_z", "N m")][i];
                let now = run0
                    .and_then(|r| value_at(&r.wrench[i]))
                    .filter(|v| v.is_finite())
                    .map(|v| format!("   {v:+.3}"))
                    .unwrap_or_default();
                label(&dp, rect, top, &format!("{name} body [{unit}]{now}"));
                gutter_range(painter, rect, top, bottom, half);
            }
            ScopeKind::Thrusters => {
                paint_events(painter, scopes, rect, rect.min.y);
                let row_h = rect.height() / 8.0;
                let mut m = Mesh::default();
                for l in 0..8 {
                    let y = (rect.min.y + row_h * l as f32).floor();
                    let y_end = (rect.min.y + row_h * (l + 1) as f32).floor() - 1.0;
                    let lane_h = ((y_end - y) / lanes).max(1.0);
                    for (j, r) in scopes.runs.iter().enumerate() {
                        let ya = (y + lane_h * j as f32).floor();
                        let yb = (y + lane_h * (j + 1) as f32)
                            .floor()
                            .min(y_end)
                            .max(ya + 1.0);
                        for iv in &r.open[l] {
                            let (xa, xb) = interval_px(rect, t0, t1, *iv);
                            fill(&mut m, pos2(xa, ya), pos2(xb, yb), r.colour);
                        }
                    }
                    // separator line under each row
                    fill(
                        &mut m,
                        pos2(rect.min.x, y_end),
                        pos2(rect.max.x, y_end + 1.0),
                        Color32::from_gray(228),
                    );
                    painter.text(
                        pos2(rect.min.x - 4.0, (y + y_end) * 0.5),
                        Align2::RIGHT_CENTER,
                        format!("{}", l + 1),
                        font(9.0),
                        TEXT,
                    );
                }
                painter.add(Shape::mesh(m));
                painter.text(
                    pos2(layout.area.min.x + 2.0, rect.min.y - 1.0),
                    Align2::LEFT_TOP,
                    "valve",
                    font(9.0),
                    TEXT,
                );
            }
            ScopeKind::Gains => {
                let [lo, hi] = scopes.gain_decades;
                let (top, bottom) = (rect.min.y + 1.0, rect.max.y - 1.0);
                let y_log = |g: f64| {
                    let u = ((g.log10() - lo) / (hi - lo)).clamp(0.0, 1.0);
                    bottom - (u * f64::from(bottom - top)) as f32
                };
                let mut m = Mesh::default();
                for d in (lo as i64)..=(hi as i64) {
                    let y = y_log(10f64.powi(d as i32)).floor().min(rect.max.y - 1.0);
                    fill(
                        &mut m,
                        pos2(rect.min.x, y),
                        pos2(rect.max.x, y + 1.0),
                        Color32::from_gray(225),
                    );
                }
                painter.add(Shape::mesh(m));
                paint_events(painter, scopes, rect, top);
                let single = scopes.runs.len() == 1;
                let mut any = false;
                for r in scopes.runs.iter().rev() {
                    for (g, series) in r.gains.iter().enumerate() {
                        let colour = if single { GAIN_COLOURS[g] } else { r.colour };
                        for piece in decimate(rect, t0, t1, &r.t_s, |k| series[k].map(y_log)) {
                            any = true;
                            painter.add(Shape::line(piece, Stroke::new(1.25, colour)));
                        }
                    }
                }
                let text = if any {
                    "adaptive gains (log)".to_string()
                } else {
                    "adaptive gains: none in this log".to_string()
                };
                label(painter, rect, top, &text);
                painter.text(
                    pos2(rect.min.x - 4.0, rect.min.y),
                    Align2::RIGHT_TOP,
                    format!("1e{hi:.0}"),
                    font(9.0),
                    TEXT,
                );
                painter.text(
                    pos2(rect.min.x - 4.0, rect.max.y),
                    Align2::RIGHT_BOTTOM,
                    format!("1e{lo:.0}"),
                    font(9.0),
                    TEXT,
                );
            }
        }
        // the cursor, over everything in the plot
        let c = cursor_column(rect, t0, t1, t_s);
        let mut m = Mesh::default();
        fill(
            &mut m,
            pos2(c, rect.min.y),
            pos2(c + 1.0, rect.max.y),
            CURSOR,
        );
        dp.add(Shape::mesh(m));
    }
    // time axis
    let axis = layout.axis;
    let step = tick_step(t1 - t0);
    let first = (t0 / step).ceil() as i64;
    let last = (t1 / step).floor() as i64;
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    for n in first..=last.min(first + 50) {
        let t = n as f64 * step;
        let x = x_of_t(axis, t0, t1, t).round();
        let mut m = Mesh::default();
        fill(
            &mut m,
            pos2(x, axis.min.y),
            pos2(x + 1.0, axis.min.y + 3.0),
            TEXT,
        );
        painter.add(Shape::mesh(m));
        painter.text(
            pos2(x, axis.min.y + 3.0),
            Align2::CENTER_TOP,
            format!("{t:.decimals$}"),
            font(10.0),
            TEXT,
        );
    }
    painter.text(
        pos2(layout.area.min.x + 2.0, axis.min.y + 3.0),
        Align2::LEFT_TOP,
        "t [s]",
        font(10.0),
        TEXT,
    );
}

/// Dashed payload event lines over a plot's value area (from `top` down).
fn paint_events(painter: &Painter, scopes: &Scopes, rect: Rect, top: f32) {
    let Some(r) = scopes.runs.first() else { return };
    for ev in &r.events {
        let x = x_of_t(rect, scopes.t0_s, scopes.t1_s, ev.t_s).floor() + 0.5;
        let colour = if ev.attached {
            let [r, g, b, _] = phase_colour(ev.phase);
            Color32::from_rgb(r, g, b)
        } else {
            Color32::from_gray(120)
        };
        painter.add(Shape::dashed_line(
            &[pos2(x, top), pos2(x, rect.max.y)],
            Stroke::new(1.0, colour),
            3.0,
            3.0,
        ));
    }
}

fn label(painter: &Painter, rect: Rect, top: f32, text: &str) {
    painter.text(
        pos2(rect.min.x + 4.0, top),
        Align2::LEFT_TOP,
        text,
        font(10.5),
        TEXT,
    );
}

fn gutter_range(painter: &Painter, rect: Rect, top: f32, bottom: f32, half: f64) {
    painter.text(
        pos2(rect.min.x - 4.0, top),
        Align2::RIGHT_TOP,
        format!("+{}", short(half)),
        font(9.0),
        TEXT,
    );
    painter.text(
        pos2(rect.min.x - 4.0, bottom),
        Align2::RIGHT_BOTTOM,
        format!("−{}", short(half)),
        font(9.0),
        TEXT,
    );
}

/// The HUD and the compact legend above the plots.
fn paint_header(painter: &Painter, header: Rect, scopes: &Scopes, hud: &HudText) {
    let x = header.min.x + 8.0;
    let mut y = header.min.y + 4.0;
    let controller = scopes.runs.first().map_or("", |r| r.label.as_str());
    painter.text(
        pos2(x, y),
        Align2::LEFT_TOP,
        format!("{}   {}   t = {:.2} s", hud.scenario, controller, hud.t_s),
        font(14.0),
        TEXT,
    );
    y += 18.0;
    painter.text(
        pos2(x, y),
        Align2::LEFT_TOP,
        format!(
            "load {}   mass {:.3} kg   Δv {:.3} m/s",
            hud.load, hud.mass_kg, hud.delta_v_mps
        ),
        font(11.5),
        TEXT,
    );
    y += 16.0;
    // legend: runs (when several), the bound band, markers, the cursor
    let mut lx = x;
    let swatch = |lx: &mut f32, colour: Color32, text: &str| {
        painter.rect_filled(
            Rect::from_min_size(pos2(*lx, y + 3.0), vec2(10.0, 8.0)),
            0.0,
            colour,
        );
        let g = painter.layout_no_wrap(text.to_string(), font(10.5), TEXT);
        let w = g.size().x;
        painter.galley(pos2(*lx + 13.0, y), g, TEXT);
        *lx += 13.0 + w + 10.0;
    };
    if scopes.runs.len() > 1 {
        for r in &scopes.runs {
            swatch(&mut lx, r.colour, &r.label);
        }
    }
    swatch(&mut lx, BOUND_FILL, "±b(t)");
    swatch(&mut lx, VIOLATION, "|e| ≥ b");
    swatch(&mut lx, CURSOR, "now");
    let [r, g, b, _] = phase_colour(0);
    swatch(&mut lx, Color32::from_rgb(r, g, b), "unloaded");
    for (k, name) in scopes.payload_names.iter().enumerate().take(4) {
        let [r, g, b, _] = phase_colour((k + 1).min(255) as u8);
        swatch(&mut lx, Color32::from_rgb(r, g, b), name);
    }
}
