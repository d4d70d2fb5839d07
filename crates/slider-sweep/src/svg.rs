//! The sweep's plots as hand-written SVG (no plotting dependency): box plots and
//! histograms per controller, and a violation map over two parameters. Deterministic
//! text from the rows (coordinates with two decimals), so merged shards give the same
//! files.

use super::report::{CaseRow, RowMetrics, controllers, sig4, stats};
use super::spec::{ParamKind, SweepSpec};

/// A minimal SVG document writer.
struct Svg {
    out: String,
}

fn c(x: f64) -> String {
    format!("{x:.2}")
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

impl Svg {
    fn new(w: f64, h: f64) -> Self {
        let mut out = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" font-family=\"sans-serif\">\n",
            c(w),
            c(h),
            c(w),
            c(h)
        );
        out += &format!(
            "<rect x=\"0\" y=\"0\" width=\"{}\" height=\"{}\" fill=\"white\"/>\n",
            c(w),
            c(h)
        );
        Svg { out }
    }
    fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, fill: &str, stroke: &str) {
        self.out += &format!(
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"{fill}\" stroke=\"{stroke}\"/>\n",
            c(x),
            c(y),
            c(w.max(0.0)),
            c(h.max(0.0))
        );
    }
    fn line(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, stroke: &str, width: f64) {
        self.out += &format!(
            "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" stroke=\"{stroke}\" stroke-width=\"{}\"/>\n",
            c(x1),
            c(y1),
            c(x2),
            c(y2),
            c(width)
        );
    }
    fn circle(&mut self, x: f64, y: f64, r: f64, fill: &str, stroke: &str) {
        self.out += &format!(
            "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{fill}\" stroke=\"{stroke}\"/>\n",
            c(x),
            c(y),
            c(r)
        );
    }
    /// `anchor`: start, middle or end.
    fn text(&mut self, x: f64, y: f64, s: &str, size: f64, anchor: &str) {
        self.out += &format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"{anchor}\">{}</text>\n",
            c(x),
            c(y),
            c(size),
            esc(s)
        );
    }
    fn vtext(&mut self, x: f64, y: f64, s: &str, size: f64) {
        self.out += &format!(
            "<text x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 {} {})\">{}</text>\n",
            c(x),
            c(y),
            c(size),
            c(x),
            c(y),
            esc(s)
        );
    }
    fn finish(mut self) -> String {
        self.out += "</svg>\n";
        self.out
    }
}

/// Tick values from 0 (or `lo`) to at least `hi`: steps of 1, 2 or 5 times a power of ten.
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

const PALETTE: [&str; 6] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b",
];

struct Panel {
    key: &'static str,
    title: &'static str,
    get: fn(&RowMetrics) -> f64,
}

const PANELS: [Panel; 5] = [
    Panel {
        key: "rms_position_m",
        title: "RMS position error (m)",
        get: |m| m.rms_position_m(),
    },
    Panel {
        key: "rms_theta_rad",
        title: "RMS heading error (rad)",
        get: |m| m.rms[2],
    },
    Panel {
        key: "peak_x_m",
        title: "peak |e_x| (m)",
        get: |m| m.peak[0],
    },
    Panel {
        key: "peak_y_m",
        title: "peak |e_y| (m)",
        get: |m| m.peak[1],
    },
    Panel {
        key: "delta_v_mps",
        title: "delta-V (m/s)",
        get: |m| m.delta_v_mps,
    },
];

fn ok_of<'a>(rows: &'a [CaseRow], ctl: &str) -> Vec<&'a RowMetrics> {
    rows.iter()
        .filter(|r| r.controller == ctl)
        .filter_map(|r| r.ok_metrics())
        .collect()
}

fn short(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        s.chars().take(n - 1).collect::<String>() + "~"
    }
}

/// Box plots per controller of RMS position, RMS heading, peaks and delta-V: box from
/// p25 to p75, median line, whiskers p5 to p95, open circles at min and max, a cross
/// at the mean.
pub fn box_plots(spec: &SweepSpec, rows: &[CaseRow]) -> String {
    let ctls = controllers(rows);
    let (pw, ph) = (250.0, 340.0);
    let w = pw * PANELS.len() as f64 + 20.0;
    let h = ph + 60.0;
    let mut s = Svg::new(w, h);
    s.text(
        w / 2.0,
        22.0,
        &format!(
            "{}: distributions over ok runs (box p25-p75, whiskers p5-p95, o min/max, x mean)",
            spec.name
        ),
        14.0,
        "middle",
    );
    for (pi, p) in PANELS.iter().enumerate() {
        let x0 = 10.0 + pi as f64 * pw;
        let (l, r, t, b) = (x0 + 55.0, x0 + pw - 10.0, 60.0, 40.0 + ph - 40.0);
        s.text((l + r) / 2.0, 48.0, p.title, 12.0, "middle");
        let all: Vec<f64> = ctls
            .iter()
            .flat_map(|c| ok_of(rows, c))
            .map(|m| (p.get)(m))
            .collect();
        let hi = all.iter().cloned().fold(0.0f64, f64::max);
        let tk = ticks(0.0, if hi > 0.0 { hi } else { 1.0 });
        let top = *tk.last().expect("ticks");
        let y = |v: f64| b - (b - t) * v / top;
        s.rect(l, t, r - l, b - t, "none", "#444");
        for v in &tk {
            s.line(l - 4.0, y(*v), l, y(*v), "#444", 1.0);
            s.line(l, y(*v), r, y(*v), "#eee", 1.0);
            s.text(l - 6.0, y(*v) + 4.0, &tick_label(*v), 10.0, "end");
        }
        let slot = (r - l) / ctls.len().max(1) as f64;
        for (ci, ctl) in ctls.iter().enumerate() {
            let xc = l + slot * (ci as f64 + 0.5);
            let col = PALETTE[ci % PALETTE.len()];
            let v: Vec<f64> = ok_of(rows, ctl).iter().map(|m| (p.get)(m)).collect();
            s.text(
                xc,
                b + 16.0,
                &format!("{} (n={})", short(ctl, 10), v.len()),
                11.0,
                "middle",
            );
            let Some(st) = stats(&v) else { continue };
            let bw = (slot * 0.45).min(60.0);
            s.line(xc, y(st.p5), xc, y(st.p95), col, 1.5);
            s.line(xc - bw / 4.0, y(st.p5), xc + bw / 4.0, y(st.p5), col, 1.5);
            s.line(xc - bw / 4.0, y(st.p95), xc + bw / 4.0, y(st.p95), col, 1.5);
            s.rect(
                xc - bw / 2.0,
                y(st.p75),
                bw,
                y(st.p25) - y(st.p75),
                "#f4f4f4",
                col,
            );
            s.line(
                xc - bw / 2.0,
                y(st.median),
                xc + bw / 2.0,
                y(st.median),
                col,
                2.5,
            );
            s.circle(xc, y(st.min), 3.0, "none", col);
            s.circle(xc, y(st.max), 3.0, "none", col);
            let m = y(st.mean);
            s.line(xc - 4.0, m - 4.0, xc + 4.0, m + 4.0, "#000", 1.0);
            s.line(xc - 4.0, m + 4.0, xc + 4.0, m - 4.0, "#000", 1.0);
        }
        let _ = p.key;
    }
    s.finish()
}

/// Histograms per controller (rows) of RMS position and delta-V (columns), 20 bins
/// from 0 to the largest value of all controllers.
pub fn histograms(spec: &SweepSpec, rows: &[CaseRow]) -> String {
    let ctls = controllers(rows);
    let panels = [&PANELS[0], &PANELS[4]];
    let (pw, ph) = (380.0, 170.0);
    let w = pw * panels.len() as f64 + 20.0;
    let h = 40.0 + ph * ctls.len().max(1) as f64 + 10.0;
    let mut s = Svg::new(w, h);
    s.text(
        w / 2.0,
        22.0,
        &format!("{}: histograms over ok runs", spec.name),
        14.0,
        "middle",
    );
    const BINS: usize = 20;
    for (pi, p) in panels.iter().enumerate() {
        let all: Vec<f64> = ctls
            .iter()
            .flat_map(|c| ok_of(rows, c))
            .map(|m| (p.get)(m))
            .collect();
        let hi = all.iter().cloned().fold(0.0f64, f64::max);
        let hi = if hi > 0.0 { hi } else { 1.0 };
        for (ci, ctl) in ctls.iter().enumerate() {
            let x0 = 10.0 + pi as f64 * pw;
            let y0 = 40.0 + ci as f64 * ph;
            let (l, r, t, b) = (x0 + 45.0, x0 + pw - 15.0, y0 + 18.0, y0 + ph - 30.0);
            let col = PALETTE[ci % PALETTE.len()];
            let v: Vec<f64> = ok_of(rows, ctl).iter().map(|m| (p.get)(m)).collect();
            s.text(
                (l + r) / 2.0,
                y0 + 12.0,
                &format!("{} - {} (n={})", short(ctl, 12), p.title, v.len()),
                11.0,
                "middle",
            );
            let mut counts = [0usize; BINS];
            for x in &v {
                let k = ((x / hi) * BINS as f64).floor() as usize;
                counts[k.min(BINS - 1)] += 1;
            }
            let cmax = counts.iter().cloned().max().unwrap_or(0).max(1);
            s.rect(l, t, r - l, b - t, "none", "#444");
            let bw = (r - l) / BINS as f64;
            for (k, n) in counts.iter().enumerate() {
                let hgt = (b - t) * *n as f64 / cmax as f64;
                if *n > 0 {
                    s.rect(l + k as f64 * bw, b - hgt, bw, hgt, col, "white");
                }
            }
            s.text(l - 4.0, t + 8.0, &cmax.to_string(), 10.0, "end");
            s.text(l - 4.0, b, "0", 10.0, "end");
            for v in ticks(0.0, hi).iter().filter(|v| **v <= hi * (1.0 + 1e-9)) {
                let x = l + (r - l) * v / hi;
                s.line(x, b, x, b + 4.0, "#444", 1.0);
                s.text(x, b + 15.0, &tick_label(*v), 10.0, "middle");
            }
        }
    }
    s.finish()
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
    if v.iter().all(|s| s.parse::<f64>().is_ok()) {
        v.sort_by(|a, b| {
            a.parse::<f64>()
                .unwrap()
                .total_cmp(&b.parse::<f64>().unwrap())
        });
    }
    v
}

fn rate_colour(r: f64) -> String {
    // green (0) -> yellow (0.5) -> red (1)
    let (a, b, u) = if r <= 0.5 {
        ([44.0, 160.0, 44.0], [240.0, 200.0, 40.0], r / 0.5)
    } else {
        ([240.0, 200.0, 40.0], [214.0, 39.0, 40.0], (r - 0.5) / 0.5)
    };
    let m = |i: usize| (a[i] + (b[i] - a[i]) * u).round() as u8;
    format!("#{:02x}{:02x}{:02x}", m(0), m(1), m(2))
}

/// The violation map: per controller, over the sweep's two map parameters, each cell
/// coloured by the mean share of its ok runs' ticks with a bound violated (green 0% to
/// red 100%) and labelled with it (and, for cells of several runs, how many of them had
/// any violation); grey cells had no ok run. Axes with more than 30 distinct numeric
/// values (a Monte Carlo draw) give a scatter plot instead: one dot per run in the same
/// colours, grey for invalid or failed. `None` when the sweep has no parameter to map.
pub fn violation_map(spec: &SweepSpec, rows: &[CaseRow]) -> Option<String> {
    if spec.map.is_empty() {
        return None;
    }
    let cols = spec.columns();
    let col_of = |n: &str| cols.iter().position(|c| *c == n);
    let axes: Vec<(String, usize)> = spec
        .map
        .iter()
        .filter_map(|n| col_of(n).map(|i| (n.clone(), i)))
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
    let (pw, ph) = (460.0, 420.0);
    let w = 20.0 + pw * ctls.len().max(1) as f64;
    let h = ph + 80.0;
    let mut s = Svg::new(w, h);
    let xname = &axes[0].0;
    let yname = axes.get(1).map(|a| a.0.as_str()).unwrap_or("");
    s.text(
        w / 2.0,
        22.0,
        &format!(
            "{}: time with a bound violated, over {}{}",
            spec.name,
            xname,
            if yname.is_empty() {
                String::new()
            } else {
                format!(" and {yname}")
            }
        ),
        14.0,
        "middle",
    );
    for (ci, ctl) in ctls.iter().enumerate() {
        let x0 = 10.0 + ci as f64 * pw;
        let (l, r, t, b) = (x0 + 90.0, x0 + pw - 20.0, 60.0, ph - 10.0);
        s.text((l + r) / 2.0, 46.0, ctl, 13.0, "middle");
        s.text((l + r) / 2.0, b + 48.0, xname, 12.0, "middle");
        if !yname.is_empty() {
            s.vtext(x0 + 14.0, (t + b) / 2.0, yname, 12.0);
        }
        let mine: Vec<&CaseRow> = rows.iter().filter(|r| &r.controller == ctl).collect();
        if scatter {
            let pos = |k: usize, v: &str| -> f64 {
                v.parse::<f64>()
                    .unwrap_or_else(|_| lv[k].iter().position(|x| x == v).unwrap_or(0) as f64)
            };
            let range = |k: usize| -> (f64, f64) {
                let v: Vec<f64> = lv[k].iter().map(|x| pos(k, x)).collect();
                let lo = v.iter().cloned().fold(f64::INFINITY, f64::min);
                let hi = v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                if hi > lo {
                    (lo, hi)
                } else {
                    (lo - 0.5, lo + 0.5)
                }
            };
            let (x_lo, x_hi) = range(0);
            let (y_lo, y_hi) = if axes.len() > 1 { range(1) } else { (0.0, 1.0) };
            let px = |v: f64| l + (r - l) * (v - x_lo) / (x_hi - x_lo);
            let py = |v: f64| b - (b - t) * (v - y_lo) / (y_hi - y_lo);
            s.rect(l, t, r - l, b - t, "none", "#444");
            for (lo, hi, horiz) in [(x_lo, x_hi, true), (y_lo, y_hi, false)] {
                if !horiz && axes.len() < 2 {
                    continue;
                }
                for v in ticks(lo, hi)
                    .into_iter()
                    .filter(|v| *v >= lo - 1e-12 && *v <= hi + 1e-12)
                {
                    if horiz {
                        s.line(px(v), b, px(v), b + 4.0, "#444", 1.0);
                        s.text(px(v), b + 16.0, &tick_label(v), 10.0, "middle");
                    } else {
                        s.line(l - 4.0, py(v), l, py(v), "#444", 1.0);
                        s.text(l - 6.0, py(v) + 4.0, &tick_label(v), 10.0, "end");
                    }
                }
            }
            for row in &mine {
                let xv = pos(0, &row.params[axes[0].1]);
                let yv = if axes.len() > 1 {
                    pos(1, &row.params[axes[1].1])
                } else {
                    0.5
                };
                let fill = match row.ok_metrics() {
                    Some(m) => rate_colour(m.violation_time_fraction),
                    None => "#999999".to_string(),
                };
                s.circle(px(xv), py(yv), 3.5, &fill, "#333");
            }
        } else {
            let nx = lv[0].len();
            let ny = if axes.len() > 1 { lv[1].len() } else { 1 };
            let cw = (r - l) / nx as f64;
            let chh = (b - t) / ny as f64;
            for (ix, xl) in lv[0].iter().enumerate() {
                s.text(
                    l + cw * (ix as f64 + 0.5),
                    b + 16.0,
                    &short(xl, 12),
                    10.0,
                    "middle",
                );
                for iy in 0..ny {
                    let in_cell: Vec<&&CaseRow> = mine
                        .iter()
                        .filter(|row| {
                            &row.params[axes[0].1] == xl
                                && (axes.len() < 2 || row.params[axes[1].1] == lv[1][iy])
                        })
                        .collect();
                    let ok: Vec<&RowMetrics> =
                        in_cell.iter().filter_map(|r| r.ok_metrics()).collect();
                    let (x, y) = (l + cw * ix as f64, b - chh * (iy as f64 + 1.0));
                    let (fill, label) = if in_cell.is_empty() {
                        ("white".to_string(), String::new())
                    } else if ok.is_empty() {
                        ("#bbbbbb".to_string(), "n/a".to_string())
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
                    s.rect(x, y, cw, chh, &fill, "white");
                    if cw >= 26.0 && chh >= 12.0 {
                        s.text(
                            x + cw / 2.0,
                            y + chh / 2.0 + 4.0,
                            &label,
                            10.0_f64.min(cw / 3.0),
                            "middle",
                        );
                    }
                }
            }
            if axes.len() > 1 {
                for (iy, yl) in lv[1].iter().enumerate() {
                    s.text(
                        l - 4.0,
                        b - chh * (iy as f64 + 0.5) + 4.0,
                        &short(yl, 12),
                        10.0,
                        "end",
                    );
                }
            }
        }
    }
    // legend
    let ly = h - 18.0;
    let (what, x0) = if scatter {
        (
            "one dot per run; share of the run with a bound violated: 0%",
            345.0,
        )
    } else {
        (
            "mean share of the run with a bound violated (runs with any / runs): 0%",
            410.0,
        )
    };
    s.text(20.0, ly + 4.0, what, 11.0, "start");
    for k in 0..=10 {
        let x = x0 + 14.0 * k as f64;
        s.rect(
            x,
            ly - 8.0,
            14.0,
            12.0,
            &rate_colour(k as f64 / 10.0),
            "none",
        );
    }
    let rest = "100%; grey: no ok run (invalid or failed)";
    s.text(x0 + 160.0, ly + 4.0, rest, 11.0, "start");
    Some(s.finish())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_are_round() {
        assert_eq!(
            ticks(0.0, 1.0),
            vec![0.0, 0.2, 0.4, 0.6000000000000001, 0.8, 1.0]
        );
        assert_eq!(ticks(0.0, 0.07).len(), 5);
        assert_eq!(rate_colour(0.0), "#2ca02c");
        assert_eq!(rate_colour(1.0), "#d62728");
    }
}
