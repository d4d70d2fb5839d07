//! The figure style of the twin: a small figure model (panels of lines, shaded envelopes,
//! markers, crosses, filled rectangles and dots, text, vertical event lines) drawn with
//! plotters into PNG and SVG from the same description, plus the axis transform of every
//! panel (`<name>.axes.json`) so a test can map data to pixels and check what a figure
//! shows. The report's figures and the sweeps' plots are both drawn here.
//!
//! Text is DejaVu Sans from `assets/fonts/`, compiled in and registered with plotters'
//! `ab_glyph` renderer on first use: no system font is read. A logarithmic axis is drawn
//! as log10 of the data on a linear axis with `1e<k>` tick labels. An axis has plotters'
//! automatic ticks unless the panel gives its own (labelled positions: categories, or
//! round numbers chosen by the caller).
//!
//! Limits: every coordinate, range and tick must be finite; a figure with a NaN or an
//! infinity anywhere is refused with [`PlotError::NonFinite`] naming the panel, the item
//! and the value, and nothing is written. Output is deterministic: plotters draws at
//! integer pixels, so the same figure gives the same bytes.

use std::path::{Path, PathBuf};
use std::sync::Once;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{
    BoldPoints, KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter,
};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontStyle;
use plotters::style::text_anchor::{HPos, Pos, VPos};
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

/// Black (0, 0, 0): references and reference lines in the figures.
pub const BLACK_RGB: Rgb = (0, 0, 0);
/// Mid grey (110, 110, 110): secondary lines (event markers, steady-state bounds).
pub const GREY_RGB: Rgb = (110, 110, 110);

/// Why a figure was not drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A coordinate, range or tick is NaN or infinite.
    #[error("figure `{figure}`, panel `{panel}`: {what} = {value} is not finite")]
    NonFinite {
        /// The figure's title.
        figure: String,
        /// The panel's title.
        panel: String,
        /// Which number (`x range start`, `item 2, line point 5 y`).
        what: String,
        /// The number.
        value: f64,
    },
    /// plotters refused to draw (the backend's error).
    #[error("figure {stem} ({format}): {source}")]
    Draw {
        /// The figure's file stem.
        stem: String,
        /// `svg` or `png`.
        format: &'static str,
        /// The backend's error.
        #[source]
        source: DrawFailure,
    },
    /// The SVG or PNG file cannot be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The PNG encoder failed.
    #[error("cannot write {}: {source}", path.display())]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's error.
        #[source]
        source: png::EncodingError,
    },
}

/// What a plotters backend reported (its error type depends on the backend).
pub type DrawFailure = Box<dyn std::error::Error + Send + Sync>;

/// One thing drawn in a panel. Coordinates are data units (already log10 on a log axis).
#[derive(Debug, Clone)]
pub enum Item {
    /// A polyline; `dashed` draws dashes of 12 px with gaps of 8 px.
    Line {
        /// The vertices, in drawing order.
        points: Vec<(f64, f64)>,
        /// Stroke colour.
        colour: Rgb,
        /// Stroke width (px).
        width: u32,
        /// Dashed instead of solid.
        dashed: bool,
        /// Legend text; `None`: not in the legend.
        label: Option<String>,
    },
    /// A filled band between `upper` and `lower` (same abscissae), drawn as one polygon:
    /// the upper points left to right, then the lower points right to left.
    Band {
        /// Upper edge, left to right.
        upper: Vec<(f64, f64)>,
        /// Lower edge, at the same abscissae.
        lower: Vec<(f64, f64)>,
        /// Fill colour.
        colour: Rgb,
        /// Fill opacity, 0 (clear) to 1 (opaque).
        opacity: f64,
        /// Legend text; `None`: not in the legend.
        label: Option<String>,
    },
    /// Hollow circles of radius 6 px at each point.
    Markers {
        /// Where the circles are centred.
        points: Vec<(f64, f64)>,
        /// Stroke colour.
        colour: Rgb,
        /// Legend text; `None`: not in the legend.
        label: Option<String>,
    },
    /// Crosses (x marks) of half-width 6 px at each point.
    Crosses {
        /// Where the crosses are centred.
        points: Vec<(f64, f64)>,
        /// Stroke colour.
        colour: Rgb,
        /// Legend text; `None`: not in the legend.
        label: Option<String>,
    },
    /// A vertical dashed line over the whole panel at `x`, with an optional text at its top.
    VLine {
        /// Abscissa (data units).
        x: f64,
        /// Stroke colour.
        colour: Rgb,
        /// Text written at the line's top.
        text: Option<String>,
        /// Legend text; `None`: not in the legend.
        label: Option<String>,
    },
    /// An axis-aligned rectangle between two corners, filled and/or outlined (1 px).
    Rect {
        /// One corner (data units).
        from: (f64, f64),
        /// The opposite corner (data units).
        to: (f64, f64),
        /// Fill colour; `None`: not filled.
        fill: Option<Rgb>,
        /// Outline colour; `None`: no outline.
        stroke: Option<Rgb>,
        /// Legend text; `None`: not in the legend.
        label: Option<String>,
    },
    /// Filled dots of radius 5 px, each in its own colour, outlined in `stroke`.
    Dots {
        /// Each dot's centre and fill colour.
        points: Vec<((f64, f64), Rgb)>,
        /// Outline colour of every dot.
        stroke: Rgb,
        /// Legend text; `None`: not in the legend.
        label: Option<String>,
    },
    /// Text centred on a point.
    Text {
        /// Where the text is centred (data units).
        at: (f64, f64),
        /// The text.
        text: String,
        /// Text colour.
        colour: Rgb,
        /// Font size (px).
        size_px: u32,
    },
    /// A legend entry only (a filled swatch), nothing in the axes: a colour scale's stops.
    Key {
        /// Swatch colour.
        colour: Rgb,
        /// Legend text.
        label: String,
    },
}

impl Item {
    /// Every data coordinate of the item, with what it is (for the finiteness check).
    fn coordinates(&self) -> Vec<(String, f64)> {
        let pts = |name: &str, v: &[(f64, f64)]| -> Vec<(String, f64)> {
            v.iter()
                .enumerate()
                .flat_map(|(i, (x, y))| {
                    [
                        (format!("{name} point {i} x"), *x),
                        (format!("{name} point {i} y"), *y),
                    ]
                })
                .collect()
        };
        match self {
            Item::Line { points, .. } => pts("line", points),
            Item::Band { upper, lower, .. } => {
                let mut v = pts("band upper", upper);
                v.extend(pts("band lower", lower));
                v
            }
            Item::Markers { points, .. } => pts("marker", points),
            Item::Crosses { points, .. } => pts("cross", points),
            Item::VLine { x, .. } => vec![("vertical line x".into(), *x)],
            Item::Rect { from, to, .. } => pts("rectangle corner", &[*from, *to]),
            Item::Dots { points, .. } => {
                let p: Vec<(f64, f64)> = points.iter().map(|(p, _)| *p).collect();
                pts("dot", &p)
            }
            Item::Text { at, text, .. } => pts(&format!("text {text:?}"), &[*at]),
            Item::Key { .. } => Vec::new(),
        }
    }
}

/// One set of axes.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title above the axes.
    pub title: String,
    /// The x axis' description, with its unit (`t (s)`).
    pub x_label: String,
    /// The y axis' description, with its unit.
    pub y_label: String,
    /// Shown x range `(min, max)`, data units.
    pub x_range: (f64, f64),
    /// Shown y range `(min, max)`, data units (log10 on a log axis).
    pub y_range: (f64, f64),
    /// Data are log10 values; tick labels show `1e<k>`.
    pub y_log: bool,
    /// What is drawn, in drawing order.
    pub items: Vec<Item>,
    /// Draw a legend row of the labelled items above the axes.
    pub legend: bool,
    /// Widen one of the ranges so that both axes have the same scale (m per pixel).
    pub equal_aspect: bool,
    /// The x axis' ticks (position, label); empty: plotters' automatic ticks.
    pub x_ticks: Vec<(f64, String)>,
    /// The y axis' ticks (position, label); empty: plotters' automatic ticks.
    pub y_ticks: Vec<(f64, String)>,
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
            x_ticks: Vec::new(),
            y_ticks: Vec::new(),
        }
    }
}

impl Figure {
    /// Refuses the figure when any range, tick or coordinate is NaN or infinite.
    pub fn check_finite(&self) -> Result<(), PlotError> {
        for p in &self.panels {
            let bad = |what: String, value: f64| PlotError::NonFinite {
                figure: self.title.clone(),
                panel: p.title.clone(),
                what,
                value,
            };
            let mut all = vec![
                ("x range start".to_string(), p.x_range.0),
                ("x range end".to_string(), p.x_range.1),
                ("y range start".to_string(), p.y_range.0),
                ("y range end".to_string(), p.y_range.1),
            ];
            all.extend(p.x_ticks.iter().map(|(v, l)| (format!("x tick {l:?}"), *v)));
            all.extend(p.y_ticks.iter().map(|(v, l)| (format!("y tick {l:?}"), *v)));
            for (i, it) in p.items.iter().enumerate() {
                all.extend(
                    it.coordinates()
                        .into_iter()
                        .map(|(w, v)| (format!("item {i}, {w}"), v)),
                );
            }
            if let Some((what, value)) = all.into_iter().find(|(_, v)| !v.is_finite()) {
                return Err(bad(what, value));
            }
        }
        Ok(())
    }
}

/// A figure: a title over a grid of panels, `cols` panels per row.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title over the whole figure (also names it in errors).
    pub title: String,
    /// Image width (px).
    pub width: u32,
    /// Image height (px).
    pub height: u32,
    /// Panels per row.
    pub cols: usize,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
}

/// How one panel maps data to pixels (image coordinates, y down): the pixel of
/// `(x_range.0, y_range.0)` and of `(x_range.1, y_range.1)`; in between it is linear.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct PanelAxes {
    /// The panel's title.
    pub title: String,
    /// The x range as drawn (after any equal-aspect widening), data units.
    pub x_range: [f64; 2],
    /// The y range as drawn, data units (log10 on a log axis).
    pub y_range: [f64; 2],
    /// The y axis is log10.
    pub y_log: bool,
    /// Pixel `[column, row]` of `(x_range[0], y_range[0])`.
    pub pixel_at_min: [i32; 2],
    /// Pixel `[column, row]` of `(x_range[1], y_range[1])`.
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
const CROSS_PX: u32 = 6;

fn colour(c: Rgb) -> RGBColor {
    RGBColor(c.0, c.1, c.2)
}

fn err<E: std::error::Error + Send + Sync + 'static>(e: E) -> DrawFailure {
    Box::new(e)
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
) -> Result<Vec<PanelAxes>, DrawFailure>
where
    DB::ErrorType: 'static,
{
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
    Cross(ShapeStyle),
    Dot(ShapeStyle, ShapeStyle),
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
            Item::Crosses {
                colour: c,
                label: Some(l),
                ..
            } => Some((Glyph::Cross(colour(*c).stroke_width(2)), l.clone())),
            Item::Rect {
                fill: Some(c),
                label: Some(l),
                ..
            } => Some((Glyph::Band(colour(*c).filled()), l.clone())),
            Item::Rect {
                fill: None,
                stroke: Some(c),
                label: Some(l),
                ..
            } => Some((Glyph::Band(colour(*c).stroke_width(2)), l.clone())),
            Item::Dots {
                points,
                stroke,
                label: Some(l),
            } => points.first().map(|(_, c)| {
                (
                    Glyph::Dot(colour(*c).filled(), colour(*stroke).stroke_width(1)),
                    l.clone(),
                )
            }),
            Item::Key { colour: c, label } => {
                Some((Glyph::Band(colour(*c).filled()), label.clone()))
            }
            _ => None,
        })
        .collect()
}

/// Draws the legend as rows of entries at the top of `area`; returns the area left.
fn draw_legend<DB: DrawingBackend>(
    area: DrawingArea<DB, Shift>,
    entries: &[(Glyph, String)],
) -> Result<DrawingArea<DB, Shift>, DrawFailure>
where
    DB::ErrorType: 'static,
{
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
                Glyph::Cross(st) => strip
                    .draw(&Cross::new((*x + 17, y), CROSS_PX, *st))
                    .map_err(err)?,
                Glyph::Dot(fill, line) => {
                    strip
                        .draw(&Circle::new((*x + 17, y), MARKER_RADIUS_PX, *fill))
                        .map_err(err)?;
                    strip
                        .draw(&Circle::new((*x + 17, y), MARKER_RADIUS_PX, *line))
                        .map_err(err)?
                }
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
) -> Result<PanelAxes, DrawFailure>
where
    DB::ErrorType: 'static,
{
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
    let mut builder = ChartBuilder::on(&area);
    builder
        .margin(MARGIN_PX)
        .margin_top(4)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(Y_LABEL_AREA_PX);
    let axes = if p.x_ticks.is_empty() && p.y_ticks.is_empty() {
        let chart = builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?;
        draw_in_axes(chart, p, joined, (x0, x1), (y0, y1))?
    } else {
        // Both axes carry explicit key points; an axis without ticks of its own gets
        // plotters' automatic ones (and no light lines).
        let keyed = |lo: f64, hi: f64, ticks: &[(f64, String)], n: usize| {
            let r: RangedCoordf64 = (lo..hi).into();
            let pts: Vec<f64> = if ticks.is_empty() {
                r.key_points(BoldPoints(n))
            } else {
                let (a, b) = (lo.min(hi), lo.max(hi));
                ticks
                    .iter()
                    .map(|t| t.0)
                    .filter(|v| *v >= a && *v <= b)
                    .collect()
            };
            KeyedAxis {
                inner: r,
                ticks: pts,
            }
        };
        let chart = builder
            .build_cartesian_2d(keyed(x0, x1, &p.x_ticks, 12), keyed(y0, y1, &p.y_ticks, 8))
            .map_err(err)?;
        draw_in_axes(chart, p, joined, (x0, x1), (y0, y1))?
    };
    Ok(axes)
}

/// A linear axis with bold ticks at given positions only (and no light lines).
struct KeyedAxis {
    inner: RangedCoordf64,
    ticks: Vec<f64>,
}

impl Ranged for KeyedAxis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;
    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.ticks.clone()
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

impl ValueFormatter<f64> for KeyedAxis {
    fn format(value: &f64) -> String {
        lin_tick(*value)
    }
}

/// The label of tick `v`: the panel's own when it has one there, else the default.
fn tick_text(ticks: &[(f64, String)], v: f64, log: bool) -> String {
    match ticks.iter().find(|t| t.0 == v) {
        Some(t) => t.1.clone(),
        None if log => log_tick(v),
        None => lin_tick(v),
    }
}

/// Draws the mesh and the items of a panel into its chart (automatic or keyed axes).
fn draw_in_axes<DB, X, Y>(
    mut chart: ChartContext<'_, DB, Cartesian2d<X, Y>>,
    p: &Panel,
    joined: bool,
    (x0, x1): (f64, f64),
    (y0, y1): (f64, f64),
) -> Result<PanelAxes, DrawFailure>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let x_fmt = |v: &f64| tick_text(&p.x_ticks, *v, false);
    let y_fmt = |v: &f64| tick_text(&p.y_ticks, *v, p.y_log);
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
        .x_label_formatter(&x_fmt)
        .y_label_formatter(&y_fmt);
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
            Item::Crosses {
                points, colour: c, ..
            } => {
                let style = colour(*c).stroke_width(2);
                chart
                    .draw_series(points.iter().map(|q| Cross::new(*q, CROSS_PX, style)))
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
            Item::Rect {
                from,
                to,
                fill,
                stroke,
                ..
            } => {
                if let Some(f) = fill {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [*from, *to],
                            colour(*f).filled(),
                        )))
                        .map_err(err)?;
                }
                if let Some(c) = stroke {
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [*from, *to],
                            colour(*c).stroke_width(1),
                        )))
                        .map_err(err)?;
                }
            }
            Item::Dots { points, stroke, .. } => {
                let line = colour(*stroke).stroke_width(1);
                chart
                    .draw_series(points.iter().flat_map(|(q, c)| {
                        [
                            Circle::new(*q, MARKER_RADIUS_PX, colour(*c).filled()),
                            Circle::new(*q, MARKER_RADIUS_PX, line),
                        ]
                    }))
                    .map_err(err)?;
            }
            Item::Text {
                at,
                text,
                colour: c,
                size_px,
            } => {
                let font = (FAMILY, *size_px)
                    .into_font()
                    .color(&colour(*c))
                    .pos(Pos::new(HPos::Center, VPos::Center));
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(*at) + Text::new(text.clone(), (0, 0), font),
                    ))
                    .map_err(err)?;
            }
            Item::Key { .. } => {}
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

/// The figure as SVG text, with every panel's axis transform; `stem` names it in errors.
pub fn render_svg(fig: &Figure, stem: &str) -> Result<(String, Vec<PanelAxes>), PlotError> {
    fig.check_finite()?;
    let mut svg = String::new();
    let axes = draw(
        SVGBackend::with_string(&mut svg, (fig.width, fig.height)).into_drawing_area(),
        fig,
        true,
    )
    .map_err(|source| PlotError::Draw {
        stem: stem.to_string(),
        format: "SVG",
        source,
    })?;
    Ok((svg, axes))
}

/// The figure as RGB pixels (`width x height x 3`, rows top down).
pub fn render_rgb(fig: &Figure, stem: &str) -> Result<Vec<u8>, PlotError> {
    fig.check_finite()?;
    let (w, h) = (fig.width, fig.height);
    let mut rgb = vec![0u8; (w * h * 3) as usize];
    draw(
        BitMapBackend::with_buffer(&mut rgb, (w, h)).into_drawing_area(),
        fig,
        false,
    )
    .map_err(|source| PlotError::Draw {
        stem: stem.to_string(),
        format: "PNG",
        source,
    })?;
    Ok(rgb)
}

/// Writes `<stem>.png`, `<stem>.svg` and `<stem>.axes.json` in `dir`.
pub fn write_figure(fig: &Figure, dir: &Path, stem: &str) -> Result<(), PlotError> {
    let io = |p: &Path, source: std::io::Error| PlotError::Write {
        path: p.to_path_buf(),
        source,
    };
    let (svg, axes) = render_svg(fig, stem)?;
    let svg_path = dir.join(format!("{stem}.svg"));
    std::fs::write(&svg_path, svg).map_err(|e| io(&svg_path, e))?;

    let rgb = render_rgb(fig, stem)?;
    let png_path = dir.join(format!("{stem}.png"));
    write_png_rgb(&png_path, fig.width, fig.height, &rgb)?;

    let json_path = dir.join(format!("{stem}.axes.json"));
    let json = serde_json::to_string_pretty(&axes).expect("axes serialise") + "\n";
    std::fs::write(&json_path, json).map_err(|e| io(&json_path, e))?;
    Ok(())
}

fn write_png_rgb(path: &Path, w: u32, h: u32, rgb: &[u8]) -> Result<(), PlotError> {
    let png = |source: png::EncodingError| PlotError::Png {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::create(path).map_err(|source| PlotError::Write {
        path: path.to_path_buf(),
        source,
    })?;
    let mut enc = png::Encoder::new(std::io::BufWriter::new(file), w, h);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Balanced);
    let mut wr = enc.write_header().map_err(png)?;
    wr.write_image_data(rgb).map_err(png)?;
    wr.finish().map_err(png)
}
