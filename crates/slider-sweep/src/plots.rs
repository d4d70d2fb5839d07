//! The sweep's plots, drawn in the report's figure style ([`slider_doc::plot`], plotters,
//! SVG): box plots and histograms per controller, and a violation map over two
//! parameters.
//!
//! Input: the sweep's spec and its rows in case order; only ok rows give numbers (an ok
//! row has finite metrics: the sweep marks a run with a non-finite metric `failed`, and [`crate::report::read_csv_text`] refuses an ok row with one). Output:
//! one [`Figure`] per plot, written as SVG text; the same rows give the same bytes, so
//! merged shards give the same files. A figure with a non-finite coordinate is refused
//! by the figure writer, never drawn.

use slider_doc::plot::{self, Figure, Item, Panel, PlotError, Rgb};

use super::report::{CaseRow, RowMetrics, controllers, sig4, stats};
use super::spec::{ParamKind, SweepSpec};

/// Width of every sweep figure (px), the report's figure width.
const WIDTH_PX: u32 = 1600;

/// Tick values from `lo` (rounded down) to at least `hi`: steps of 1, 2 or 5 times a
/// power of ten, about five of them.
fn ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p);
    let first = (lo / step).floor() as i64;
    let last = (hi / step).ceil() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label: four significant digits without trailing zeros.
fn tick_label(v: f64) -> String {
    let s = sig4(v);
    if s.contains('.') && !s.contains('e') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn labelled(values: &[f64]) -> Vec<(f64, String)> {
    values.iter().map(|v| (*v, tick_label(*v))).collect()
}

/// The controllers' colours in order of first appearance (the report's palette: blue,
/// red, green, purple, orange, brown).
const PALETTE: [Rgb; 6] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (148, 103, 189),
    (255, 127, 14),
    (140, 86, 75),
];
const BOX_FILL: Rgb = (244, 244, 244);
const WHITE: Rgb = (255, 255, 255);
/// A heat-map cell whose runs were all invalid or failed.
const NO_OK_CELL: Rgb = (187, 187, 187);
/// A scatter dot of an invalid or failed run.
const NO_OK_DOT: Rgb = (153, 153, 153);
const DOT_STROKE: Rgb = (51, 51, 51);

struct Metric {
    title: &'static str,
    get: fn(&RowMetrics) -> f64,
}

const METRICS: [Metric; 5] = [
    Metric {
        title: "RMS position error (m)",
        get: |m| m.rms_position_m(),
    },
    Metric {
        title: "RMS heading error (rad)",
        get: |m| m.rms[2],
    },
    Metric {
        title: "peak |e_x| (m)",
        get: |m| m.peak[0],
    },
    Metric {
        title: "peak |e_y| (m)",
        get: |m| m.peak[1],
    },
    Metric {
        title: "delta-V (m/s)",
        get: |m| m.delta_v_mps,
    },
];

fn ok_values(rows: &[CaseRow], ctl: &str, get: fn(&RowMetrics) -> f64) -> Vec<f64> {
    rows.iter()
        .filter(|r| r.controller == ctl)
        .filter_map(|r| r.ok_metrics())
        .map(get)
        .collect()
}

/// The largest value of all controllers' ok runs, or 1 when there is none above 0.
fn top_of(rows: &[CaseRow], ctls: &[String], get: fn(&RowMetrics) -> f64) -> f64 {
    let hi = ctls
        .iter()
        .flat_map(|c| ok_values(rows, c, get))
        .fold(0.0f64, f64::max);
    if hi > 0.0 { hi } else { 1.0 }
}

fn short(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        s.chars().take(n - 1).collect::<String>() + "~"
    }
}

fn hline(x0: f64, x1: f64, y: f64, colour: Rgb, width: u32) -> Item {
    Item::Line {
        points: vec![(x0, y), (x1, y)],
        colour,
        width,
        dashed: false,
        label: None,
    }
}

/// Box plots per controller of RMS position, RMS heading, peaks and delta-V (one panel
/// each, controllers side by side): box from p25 to p75, median line, whiskers p5 to
/// p95, open circles at min and max, a cross at the mean.
pub fn box_plots(spec: &SweepSpec, rows: &[CaseRow]) -> Figure {
    let ctls = controllers(rows);
    let n = ctls.len().max(1) as f64;
    let panels = METRICS
        .iter()
        .map(|m| {
            let tk = ticks(0.0, top_of(rows, &ctls, m.get));
            let top = *tk.last().expect("ticks");
            let mut items = Vec::new();
            let mut x_ticks = Vec::new();
            for (ci, ctl) in ctls.iter().enumerate() {
                let xc = ci as f64;
                let col = PALETTE[ci % PALETTE.len()];
                let v = ok_values(rows, ctl, m.get);
                x_ticks.push((xc, format!("{} (n={})", short(ctl, 10), v.len())));
                let Some(st) = stats(&v) else { continue };
                let (hw, cap) = (0.2, 0.1);
                items.push(Item::Line {
                    points: vec![(xc, st.p5), (xc, st.p95)],
                    colour: col,
                    width: 2,
                    dashed: false,
                    label: None,
                });
                items.push(hline(xc - cap, xc + cap, st.p5, col, 2));
                items.push(hline(xc - cap, xc + cap, st.p95, col, 2));
                items.push(Item::Rect {
                    from: (xc - hw, st.p25),
                    to: (xc + hw, st.p75),
                    fill: Some(BOX_FILL),
                    stroke: Some(col),
                    label: None,
                });
                items.push(hline(xc - hw, xc + hw, st.median, col, 3));
                items.push(Item::Markers {
                    points: vec![(xc, st.min), (xc, st.max)],
                    colour: col,
                    label: None,
                });
                items.push(Item::Crosses {
                    points: vec![(xc, st.mean)],
                    colour: plot::BLACK_RGB,
                    label: None,
                });
            }
            Panel {
                title: m.title.into(),
                x_range: (-0.5, n - 0.5),
                y_range: (0.0, top),
                items,
                x_ticks,
                y_ticks: labelled(&tk),
                ..Panel::default()
            }
        })
        .collect();
    Figure {
        title: format!(
            "{}: over ok runs (box p25-p75, whiskers p5-p95, o min/max, x mean)",
            spec.name
        ),
        width: WIDTH_PX,
        height: 1200,
        cols: 3,
        panels,
    }
}

/// Histograms per controller (rows) of RMS position and delta-V (columns), 20 bins from
/// 0 to the largest value of all controllers (a value at the top is in the last bin).
pub fn histograms(spec: &SweepSpec, rows: &[CaseRow]) -> Figure {
    const BINS: usize = 20;
    let ctls = controllers(rows);
    let metrics = [&METRICS[0], &METRICS[4]];
    let mut panels = Vec::new();
    for (ci, ctl) in ctls.iter().enumerate() {
        let col = PALETTE[ci % PALETTE.len()];
        for m in metrics {
            let hi = top_of(rows, &ctls, m.get);
            let v = ok_values(rows, ctl, m.get);
            let mut counts = [0usize; BINS];
            for x in &v {
                let k = ((x / hi) * BINS as f64).floor() as usize;
                counts[k.min(BINS - 1)] += 1;
            }
            let cmax = counts.iter().copied().max().unwrap_or(0).max(1);
            let bw = hi / BINS as f64;
            let items = counts
                .iter()
                .enumerate()
                .filter(|(_, c)| **c > 0)
                .map(|(k, c)| Item::Rect {
                    from: (k as f64 * bw, 0.0),
                    to: ((k + 1) as f64 * bw, *c as f64),
                    fill: Some(col),
                    stroke: Some(WHITE),
                    label: None,
                })
                .collect();
            let x_ticks: Vec<f64> = ticks(0.0, hi)
                .into_iter()
                .filter(|t| *t <= hi * (1.0 + 1e-9))
                .collect();
            // whole counts only
            let y_ticks: Vec<f64> = ticks(0.0, cmax as f64)
                .into_iter()
                .filter(|t| t.fract() == 0.0 && *t <= cmax as f64)
                .collect();
            panels.push(Panel {
                title: format!("{} - {} (n={})", short(ctl, 12), m.title, v.len()),
                y_label: "runs".into(),
                x_range: (0.0, hi),
                y_range: (0.0, cmax as f64 * 1.08),
                items,
                x_ticks: labelled(&x_ticks),
                y_ticks: labelled(&y_ticks),
                ..Panel::default()
            });
        }
    }
    Figure {
        title: format!("{}: histograms over ok runs", spec.name),
        width: WIDTH_PX,
        height: 80 + 420 * ctls.len().max(1) as u32,
        cols: 2,
        panels,
    }
}

/// The levels of a map axis: the grid's own order, or the distinct values in numeric
/// order (first-appearance order when not all numbers).
fn axis_levels(spec: &SweepSpec, name: &str, col: usize, rows: &[CaseRow]) -> Vec<String> {
    if let Some(ParamKind::Axis(l)) = spec.params.iter().find(|p| p.name == name).map(|p| &p.kind) {
        return l.iter().map(|l| l.label.clone()).collect();
    }
    let mut v: Vec<String> = Vec::new();
    for r in rows {
        if !v.contains(&r.params[col]) {
            v.push(r.params[col].clone());
        }
    }
    let num: Option<Vec<f64>> = v.iter().map(|s| s.parse::<f64>().ok()).collect();
    if let Some(num) = num {
        let mut both: Vec<(f64, String)> = num.into_iter().zip(v).collect();
        both.sort_by(|a, b| a.0.total_cmp(&b.0));
        v = both.into_iter().map(|(_, s)| s).collect();
    }
    v
}

/// The colour of a share of the run in violation: green (0) to yellow (0.5) to red (1).
pub fn rate_colour(r: f64) -> Rgb {
    let (a, b, u) = if r <= 0.5 {
        ([44.0, 160.0, 44.0], [240.0, 200.0, 40.0], r / 0.5)
    } else {
        ([240.0, 200.0, 40.0], [214.0, 39.0, 40.0], (r - 0.5) / 0.5)
    };
    let m = |i: usize| (a[i] + (b[i] - a[i]) * u).round() as u8;
    (m(0), m(1), m(2))
}

/// The colour scale as legend keys.
fn scale_keys(no_ok: Rgb, no_ok_text: &str) -> Vec<Item> {
    let mut v: Vec<Item> = [0.0, 0.25, 0.5, 0.75, 1.0]
        .iter()
        .map(|r| Item::Key {
            colour: rate_colour(*r),
            label: format!("{:.0}%", 100.0 * r),
        })
        .collect();
    v.push(Item::Key {
        colour: no_ok,
        label: no_ok_text.into(),
    });
    v
}

/// The violation map: per controller, over the sweep's two map parameters, each cell
/// coloured by the mean share of its ok runs' ticks with a bound violated (green 0% to
/// red 100%) and labelled with it (and, for cells of several runs, how many of them had
/// any violation); grey cells had no ok run, empty cells no run. Axes with more than 30
/// distinct numeric values (a Monte Carlo draw) give a scatter plot instead: one dot per
/// run in the same colours, grey for invalid or failed. `None` when the sweep has no
/// parameter to map.
pub fn violation_map(spec: &SweepSpec, rows: &[CaseRow]) -> Option<Figure> {
    let cols = spec.columns();
    let axes: Vec<(String, usize)> = spec
        .map
        .iter()
        .filter_map(|n| cols.iter().position(|c| c == n).map(|i| (n.clone(), i)))
        .collect();
    if axes.is_empty() {
        return None;
    }
    let ctls = controllers(rows);
    let lv: Vec<Vec<String>> = axes
        .iter()
        .map(|(n, i)| axis_levels(spec, n, *i, rows))
        .collect();
    let numeric = |l: &Vec<String>| l.iter().all(|s| s.parse::<f64>().is_ok());
    let scatter = lv.iter().any(|l| l.len() > 30 && numeric(l));
    let xname = axes[0].0.clone();
    let yname = axes.get(1).map(|a| a.0.clone()).unwrap_or_default();
    let fig_cols = ctls.len().clamp(1, 3);
    let fig_rows = ctls.len().div_ceil(fig_cols).max(1);
    let height = 80 + 820 * fig_rows as u32;
    // the plot area of a panel, roughly (for whether a cell's text fits)
    let area_w = (WIDTH_PX as f64 / fig_cols as f64) - 140.0;
    let area_h = ((height - 40) as f64 / fig_rows as f64) - 180.0;
    let mut panels = Vec::new();
    for ctl in &ctls {
        let mine: Vec<&CaseRow> = rows.iter().filter(|r| &r.controller == ctl).collect();
        let mut p = Panel {
            title: ctl.clone(),
            x_label: xname.clone(),
            y_label: yname.clone(),
            legend: true,
            ..Panel::default()
        };
        if scatter {
            let pos = |k: usize, v: &str| -> f64 {
                v.parse::<f64>()
                    .unwrap_or_else(|_| lv[k].iter().position(|x| x == v).unwrap_or(0) as f64)
            };
            let range = |k: usize| -> (f64, f64) {
                let v: Vec<f64> = lv[k].iter().map(|x| pos(k, x)).collect();
                let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                plot::padded(lo, hi, 0.03)
            };
            p.x_range = range(0);
            p.y_range = if axes.len() > 1 { range(1) } else { (0.0, 1.0) };
            let in_range =
                |(lo, hi): (f64, f64)| move |v: &f64| *v >= lo - 1e-12 && *v <= hi + 1e-12;
            let xt: Vec<f64> = ticks(p.x_range.0, p.x_range.1)
                .into_iter()
                .filter(in_range(p.x_range))
                .collect();
            p.x_ticks = labelled(&xt);
            p.y_ticks = if axes.len() > 1 {
                let yt: Vec<f64> = ticks(p.y_range.0, p.y_range.1)
                    .into_iter()
                    .filter(in_range(p.y_range))
                    .collect();
                labelled(&yt)
            } else {
                vec![(0.5, String::new())]
            };
            let points = mine
                .iter()
                .map(|row| {
                    let xv = pos(0, &row.params[axes[0].1]);
                    let yv = if axes.len() > 1 {
                        pos(1, &row.params[axes[1].1])
                    } else {
                        0.5
                    };
                    let fill = match row.ok_metrics() {
                        Some(m) => rate_colour(m.violation_time_fraction),
                        None => NO_OK_DOT,
                    };
                    ((xv, yv), fill)
                })
                .collect();
            p.items.push(Item::Dots {
                points,
                stroke: DOT_STROKE,
                label: None,
            });
            p.items.extend(scale_keys(NO_OK_DOT, "invalid or failed"));
        } else {
            let nx = lv[0].len();
            let ny = if axes.len() > 1 { lv[1].len() } else { 1 };
            p.x_range = (0.0, nx.max(1) as f64);
            p.y_range = (0.0, ny.max(1) as f64);
            p.x_ticks = lv[0]
                .iter()
                .enumerate()
                .map(|(i, l)| (i as f64 + 0.5, short(l, 12)))
                .collect();
            p.y_ticks = if axes.len() > 1 {
                lv[1]
                    .iter()
                    .enumerate()
                    .map(|(i, l)| (i as f64 + 0.5, short(l, 12)))
                    .collect()
            } else {
                vec![(0.5, String::new())]
            };
            let (cw, ch) = (area_w / nx.max(1) as f64, area_h / ny as f64);
            let text_px = if cw >= 70.0 && ch >= 26.0 {
                Some((ch * 0.45).min(cw / 5.0).clamp(12.0, 20.0) as u32)
            } else {
                None
            };
            for (ix, xl) in lv[0].iter().enumerate() {
                for iy in 0..ny {
                    let in_cell: Vec<&&CaseRow> = mine
                        .iter()
                        .filter(|row| {
                            &row.params[axes[0].1] == xl
                                && (axes.len() < 2 || row.params[axes[1].1] == lv[1][iy])
                        })
                        .collect();
                    if in_cell.is_empty() {
                        continue;
                    }
                    let ok: Vec<&RowMetrics> =
                        in_cell.iter().filter_map(|r| r.ok_metrics()).collect();
                    let (fill, label) = if ok.is_empty() {
                        (NO_OK_CELL, "n/a".to_string())
                    } else {
                        let f = ok.iter().map(|m| m.violation_time_fraction).sum::<f64>()
                            / ok.len() as f64;
                        let runs = ok.iter().filter(|m| m.violation_ticks > 0).count();
                        let label = if in_cell.len() == 1 {
                            format!("{:.0}%", 100.0 * f)
                        } else {
                            format!("{:.0}% {runs}/{}", 100.0 * f, in_cell.len())
                        };
                        (rate_colour(f), label)
                    };
                    let (x, y) = (ix as f64, iy as f64);
                    p.items.push(Item::Rect {
                        from: (x, y),
                        to: (x + 1.0, y + 1.0),
                        fill: Some(fill),
                        stroke: Some(WHITE),
                        label: None,
                    });
                    if let Some(px) = text_px {
                        p.items.push(Item::Text {
                            at: (x + 0.5, y + 0.5),
                            text: label,
                            colour: plot::BLACK_RGB,
                            size_px: px,
                        });
                    }
                }
            }
            p.items.extend(scale_keys(NO_OK_CELL, "no ok run"));
        }
        panels.push(p);
    }
    let over = if yname.is_empty() {
        xname.clone()
    } else {
        format!("{xname} and {yname}")
    };
    let what = if scatter {
        "one dot per run"
    } else {
        "cells: mean, runs with any / runs"
    };
    Some(Figure {
        title: format!(
            "{}: share of the run with a bound violated over {over} ({what})",
            spec.name
        ),
        width: WIDTH_PX,
        height,
        cols: fig_cols,
        panels,
    })
}

/// A figure as SVG text (`name` says which in errors).
pub fn svg(fig: &Figure, name: &str) -> Result<String, PlotError> {
    plot::render_svg(fig, name).map(|(s, _)| s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round_and_colours_span_the_scale() {
        assert_eq!(
            ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        assert_eq!(ticks(0.0, 0.07).len(), 5);
        assert_eq!(rate_colour(0.0), (44, 160, 44));
        assert_eq!(rate_colour(0.5), (240, 200, 40));
        assert_eq!(rate_colour(1.0), (214, 39, 40));
        assert_eq!(tick_label(0.6000000000000001), "0.6");
    }
}
