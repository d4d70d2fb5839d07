//! A small figure model (panels of lines, shaded envelopes, markers, vertical event lines)
//! drawn with plotters into PNG and SVG from the same description, plus the axis
//! transform of every panel (`<name>.axes.json`) so a test can map data to pixels and
//! check what a figure shows.
//!
//! Text is DejaVu Sans from `assets/fonts/`, compiled in and registered with plotters'
//! `ab_glyph` renderer on first use: no system font is read. A logarithmic axis is drawn
//! as log10 of the data on a linear axis with `1e<k>` tick labels.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;
use serde::Serialize;

/// The font every figure's text uses (see `assets/fonts/README.md`).
static FONT: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");
const FAMILY: &str = "sans-serif";

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The font is compiled in; a failure here is a broken build, not an input error.
        let ok = plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok();
        assert!(ok, "the shipped DejaVu Sans font parses");
    });
}

/// An RGB colour.
pub type Rgb = (u8, u8, u8);

pub const BLACK_RGB: Rgb = (0, 0, 0);
pub const GREY_RGB: Rgb = (110, 110, 110);

/// One thing drawn in a panel. Coordinates are data units (already log10 on a log axis).
#[derive(Debug, Clone)]
pub enum Item {
    /// A polyline; `dashed` draws dashes of 12 px with gaps of 8 px.
    Line {
        points: Vec<(f64, f64)>,
        colour: Rgb,
        width: u32,
        dashed: bool,
        label: Option<String>,
    },
    /// A filled band between `upper` and `lower` (same abscissae), drawn as one polygon:
    /// the upper points left to right, then the lower points right to left.
    Band {
        upper: Vec<(f64, f64)>,
        lower: Vec<(f64, f64)>,
        colour: Rgb,
        opacity: f64,
        label: Option<String>,
    },
    /// Hollow circles of radius 6 px at each point.
    Markers {
        points: Vec<(f64, f64)>,
        colour: Rgb,
        label: Option<String>,
    },
    /// A vertical dashed line over the whole panel at `x`, with an optional text at its top.
    VLine {
        x: f64,
        colour: Rgb,
        text: Option<String>,
        label: Option<String>,
    },
}

/// One set of axes.
#[derive(Debug, Clone)]
pub struct Panel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    /// Data are log10 values; tick labels show `1e<k>`.
    pub y_log: bool,
    pub items: Vec<Item>,
    /// Draw a legend row of the labelled items above the axes.
    pub legend: bool,
    /// Widen one of the ranges so that both axes have the same scale (m per pixel).
    pub equal_aspect: bool,
}

impl Panel {
    /// A panel against time `t (s)`, with a legend, linear in `y` unless `y_log`.
    pub fn time_series(
        title: String,
        y_label: String,
        x_range: (f64, f64),
        y_range: (f64, f64),
        y_log: bool,
        items: Vec<Item>,
    ) -> Self {
        Panel {
            title,
            x_label: "t (s)".into(),
            y_label,
            x_range,
            y_range,
            y_log,
            items,
            legend: true,
            equal_aspect: false,
        }
    }
}

/// A figure: a title over a grid of panels, `cols` panels per row.
#[derive(Debug, Clone)]
pub struct Figure {
    pub title: String,
    pub width: u32,
    pub height: u32,
    pub cols: usize,
    pub panels: Vec<Panel>,
}

/// How one panel maps data to pixels (image coordinates, y down): the pixel of
/// `(x_range.0, y_range.0)` and of `(x_range.1, y_range.1)`; in between it is linear.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PanelAxes {
    pub title: String,
    pub x_range: [f64; 2],
    pub y_range: [f64; 2],
    pub y_log: bool,
    pub pixel_at_min: [i32; 2],
    pub pixel_at_max: [i32; 2],
}

const TITLE_PX: u32 = 36;
const PANEL_TITLE_PX: u32 = 28;
const AXIS_DESC_PX: u32 = 26;
const TICK_PX: u32 = 22;
const LEGEND_PX: u32 = 22;
const MARGIN_PX: u32 = 12;
const X_LABEL_AREA_PX: u32 = 66;
const Y_LABEL_AREA_PX: u32 = 112;
const LEGEND_ROW_PX: u32 = 32;
const MARKER_RADIUS_PX: u32 = 5;

fn colour(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("{e:?}")
}

/// Range with a margin on both sides; a degenerate range gets a width.
pub fn padded(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let w = hi - lo;
    if w <= 1e-12 * lo.abs().max(hi.abs()).max(1.0) {
        let d = lo.abs().max(1.0) * 0.05;
        return (lo - d, hi + d);
    }
    (lo - frac * w, hi + frac * w)
}

/// Draws a figure on any plotters backend; returns every panel's axis transform.
/// `joined`: draw each solid line as one polyline (SVG; the viewer joins the segments).
/// The bitmap backend draws a wide polyline with miter joins, which overshoot at the
/// sharp corners of a noisy signal, so there each segment is drawn on its own.
fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    fig: &Figure,
    joined: bool,
) -> Result<Vec<PanelAxes>, String> {
    register_font();
    root.fill(&WHITE).map_err(err)?;
    let body = root
        .titled(&fig.title, (FAMILY, TITLE_PX).into_font().color(&BLACK))
        .map_err(err)?;
    let cols = fig.cols.max(1);
    let rows = fig.panels.len().div_ceil(cols).max(1);
    let areas = body.split_evenly((rows, cols));
    let mut axes = Vec::with_capacity(fig.panels.len());
    for (p, area) in fig.panels.iter().zip(areas.iter()) {
        axes.push(draw_panel(area, p, joined)?);
    }
    root.present().map_err(err)?;
    Ok(axes)
}

/// What a legend entry shows.
enum Glyph {
    Line(ShapeStyle),
    Band(ShapeStyle),
    Marker(ShapeStyle),
}

fn legend_entries(items: &[Item]) -> Vec<(Glyph, String)> {
    items
        .iter()
        .filter_map(|it| match it {
            Item::Line {
                colour: c,
                width,
                label: Some(l),
                ..
            } => Some((
                Glyph::Line(colour(*c).stroke_width((*width).max(2))),
                l.clone(),
            )),
            Item::VLine {
                colour: c,
                label: Some(l),
                ..
            } => Some((Glyph::Line(colour(*c).stroke_width(2)), l.clone())),
            Item::Band {
                colour: c,
                opacity,
                label: Some(l),
                ..
            } => Some((Glyph::Band(colour(*c).mix(*opacity).filled()), l.clone())),
            Item::Markers {
                colour: c,
                label: Some(l),
                ..
            } => Some((Glyph::Marker(colour(*c).stroke_width(2)), l.clone())),
            _ => None,
        })
        .collect()
}

/// Draws the legend as rows of entries at the top of `area`; returns the area left.
fn draw_legend<DB: DrawingBackend>(
    area: DrawingArea<DB, Shift>,
    entries: &[(Glyph, String)],
) -> Result<DrawingArea<DB, Shift>, String> {
    if entries.is_empty() {
        return Ok(area);
    }
    let font = (FAMILY, LEGEND_PX).into_font();
    let measure: TextStyle = font.clone().into();
    let (w, _) = area.dim_in_pixel();
    let left = (MARGIN_PX + Y_LABEL_AREA_PX) as i32;
    let mut rows: Vec<Vec<(usize, i32)>> = vec![Vec::new()];
    let mut x = left;
    for (k, (_, label)) in entries.iter().enumerate() {
        let tw = area.estimate_text_size(label, &measure).map_err(err)?.0 as i32;
        let ew = 42 + tw + 26;
        if x + ew > w as i32 - MARGIN_PX as i32 && x > left {
            rows.push(Vec::new());
            x = left;
        }
        rows.last_mut().expect("a row").push((k, x));
        x += ew;
    }
    let (strip, rest) = area.split_vertically(rows.len() as u32 * LEGEND_ROW_PX + 4);
    let text = font
        .color(&BLACK)
        .pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        ));
    for (r, row) in rows.iter().enumerate() {
        let y = r as i32 * LEGEND_ROW_PX as i32 + LEGEND_ROW_PX as i32 / 2 + 2;
        for (k, x) in row {
            let (g, label) = &entries[*k];
            match g {
                Glyph::Line(st) => strip
                    .draw(&PathElement::new(vec![(*x, y), (*x + 34, y)], *st))
                    .map_err(err)?,
                Glyph::Band(st) => strip
                    .draw(&Rectangle::new([(*x, y - 10), (*x + 34, y + 10)], *st))
                    .map_err(err)?,
                Glyph::Marker(st) => strip
                    .draw(&Circle::new((*x + 17, y), MARKER_RADIUS_PX, *st))
                    .map_err(err)?,
            }
            strip
                .draw(&Text::new(label.clone(), (*x + 42, y), text.clone()))
                .map_err(err)?;
        }
    }
    Ok(rest)
}

/// Tick label of a log10 axis value: `1e<k>` at a decade, else the value itself.
fn log_tick(v: f64) -> String {
    if (v - v.round()).abs() < 1e-6 {
        return format!("1e{}", v.round() as i64);
    }
    let x = 10f64.powf(v);
    if (0.01..10000.0).contains(&x) {
        let s = format!("{x:.2}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{x:.1e}")
    }
}

fn lin_tick(v: f64) -> String {
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.').to_string();
    if s == "-0" { "0".to_string() } else { s }
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    joined: bool,
) -> Result<PanelAxes, String> {
    let area = area
        .titled(&p.title, (FAMILY, PANEL_TITLE_PX).into_font().color(&BLACK))
        .map_err(err)?;
    let area = if p.legend {
        draw_legend(area, &legend_entries(&p.items))?
    } else {
        area
    };
    let (mut x0, mut x1) = p.x_range;
    let (mut y0, mut y1) = p.y_range;
    if p.equal_aspect {
        let (w, h) = area.dim_in_pixel();
        let pw = w as f64 - (2 * MARGIN_PX + Y_LABEL_AREA_PX) as f64;
        let ph = h as f64 - (MARGIN_PX + 4 + X_LABEL_AREA_PX) as f64;
        if pw > 1.0 && ph > 1.0 {
            let s = ((x1 - x0) / pw).max((y1 - y0) / ph);
            let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
            (x0, x1) = (cx - s * pw / 2.0, cx + s * pw / 2.0);
            (y0, y1) = (cy - s * ph / 2.0, cy + s * ph / 2.0);
        }
    }
    let mut chart = ChartBuilder::on(&area)
        .margin(MARGIN_PX)
        .margin_top(4)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(Y_LABEL_AREA_PX)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    let log_fmt = |v: &f64| log_tick(*v);
    let lin_fmt = |v: &f64| lin_tick(*v);
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .axis_desc_style((FAMILY, AXIS_DESC_PX))
        .label_style((FAMILY, TICK_PX))
        .max_light_lines(1)
        .light_line_style(RGBColor(240, 240, 240))
        .bold_line_style(RGBColor(215, 215, 215))
        .x_labels(12)
        .y_labels(8)
        .x_label_formatter(&lin_fmt);
    if p.y_log {
        mesh.y_label_formatter(&log_fmt);
    } else {
        mesh.y_label_formatter(&lin_fmt);
    }
    mesh.draw().map_err(err)?;

    for item in &p.items {
        match item {
            Item::Band {
                upper,
                lower,
                colour: c,
                opacity,
                ..
            } => {
                let pts: Vec<(f64, f64)> = upper
                    .iter()
                    .copied()
                    .chain(lower.iter().rev().copied())
                    .collect();
                let style = colour(*c).mix(*opacity).filled();
                chart
                    .draw_series(std::iter::once(Polygon::new(pts, style)))
                    .map_err(err)?;
            }
            Item::Line {
                points,
                colour: c,
                width,
                dashed,
                ..
            } => {
                let style = colour(*c).stroke_width(*width);
                if *dashed {
                    chart
                        .draw_series(DashedLineSeries::new(points.iter().copied(), 12, 8, style))
                        .map_err(err)?;
                } else if joined || *width <= 1 {
                    chart
                        .draw_series(LineSeries::new(points.iter().copied(), style))
                        .map_err(err)?;
                } else {
                    chart
                        .draw_series(
                            points
                                .windows(2)
                                .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                        )
                        .map_err(err)?;
                }
            }
            Item::Markers {
                points, colour: c, ..
            } => {
                let style = colour(*c).stroke_width(2);
                chart
                    .draw_series(
                        points
                            .iter()
                            .map(|q| Circle::new(*q, MARKER_RADIUS_PX, style)),
                    )
                    .map_err(err)?;
            }
            Item::VLine {
                x, colour: c, text, ..
            } => {
                let style = colour(*c).stroke_width(2);
                chart
                    .draw_series(DashedLineSeries::new([(*x, y0), (*x, y1)], 10, 8, style))
                    .map_err(err)?;
                if let Some(t) = text {
                    let font = (FAMILY, 20).into_font().color(&colour(*c));
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at((*x, y1)) + Text::new(t.clone(), (5, 4), font),
                        ))
                        .map_err(err)?;
                }
            }
        }
    }
    let a = chart.backend_coord(&(x0, y0));
    let b = chart.backend_coord(&(x1, y1));
    Ok(PanelAxes {
        title: p.title.clone(),
        x_range: [x0, x1],
        y_range: [y0, y1],
        y_log: p.y_log,
        pixel_at_min: [a.0, a.1],
        pixel_at_max: [b.0, b.1],
    })
}

/// Writes `<stem>.png`, `<stem>.svg` and `<stem>.axes.json` in `dir`.
pub fn write_figure(fig: &Figure, dir: &Path, stem: &str) -> Result<(), String> {
    let io = |p: &Path, e: std::io::Error| format!("cannot write {}: {e}", p.display());
    let (w, h) = (fig.width, fig.height);
    let mut svg = String::new();
    let axes = draw(
        SVGBackend::with_string(&mut svg, (w, h)).into_drawing_area(),
        fig,
        true,
    )
    .map_err(|e| format!("figure {stem} (SVG): {e}"))?;
    let svg_path = dir.join(format!("{stem}.svg"));
    std::fs::write(&svg_path, svg).map_err(|e| io(&svg_path, e))?;

    let mut rgb = vec![0u8; (w * h * 3) as usize];
    draw(
        BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
        fig,
        false,
    )
    .map_err(|e| format!("figure {stem} (PNG): {e}"))?;
    let png_path = dir.join(format!("{stem}.png"));
    write_png_rgb(&png_path, w, h, &rgb)?;

    let json_path = dir.join(format!("{stem}.axes.json"));
    let json = serde_json::to_string_pretty(&axes).expect("axes serialise") + "\n";
    std::fs::write(&json_path, json).map_err(|e| io(&json_path, e))?;
    Ok(())
}

fn write_png_rgb(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), String> {
    let msg = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", path.display());
    let file = std::fs::File::create(path).map_err(|e| msg(&e))?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Balanced);
    let mut wr = enc.write_header().map_err(|e| msg(&e))?;
    wr.write_image_data(rgb).map_err(|e| msg(&e))?;
    wr.finish().map_err(|e| msg(&e))
}
