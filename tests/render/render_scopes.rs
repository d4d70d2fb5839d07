//! The `scene+scopes` layout (`slider_twin::render::panels`): goldens of the short fixed
//! log within the goldens' tolerance (`render_common::check_goldens`), pixel facts
//! computed from the log read here as CSV (not from the renderer's own traces), and
//! determinism.
//!
//! Pixel facts, in every scope of a frame at 1280x720 (the layout's rectangles are the
//! renderer's; where a time falls in them is computed here, `x = x0 + (t - t0) / (t1 -
//! t0) * width` over the log's first and last row):
//! - the cursor: the column `floor(x(t))` is the cursor colour from top to bottom, and
//!   no other column is more than half cursor;
//! - violation markers: along the marker lane of each error and rate-error plot, a
//!   pixel is the marker colour exactly where a run of rows with `|e| >= b` covers the
//!   pixel's centre (each run of rows drawn at least 1 px wide), on a copy of the fixture
//!   with violations written into its log;
//! - the valve raster: in each thruster's row, a pixel is lit exactly where a run of
//!   rows with that thruster's delivered thrust above zero covers the pixel's centre.
//!
//! Columns whose centre lies within 0.01 px of an interval's end and the cursor column
//! are not judged (the rasteriser's tie rule, the cursor over everything).

use crate::render_common;

use std::path::{Path, PathBuf};

use render_common::{check_goldens, offscreen};
use slider_twin::render::RenderOptions;
use slider_twin::render::egui::{Color32, Rect};
use slider_twin::render::panels::{FrameLayout, PanelRenderer};
use slider_twin::render::replay::Replay;
use slider_twin::render::scopes::{CURSOR, MARKER_LANE_PX, RUN_COLOURS, ScopeKind, VIOLATION};

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/short_run")
}

fn pinned() -> RenderOptions {
    RenderOptions {
        width: 1280,
        height: 720,
        samples: 4,
        ..RenderOptions::default()
    }
}

/// The log as a header and rows of cells.
fn read_csv(dir: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(dir.join("log.csv")).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|x| x.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], rows: &[Vec<String>], name: &str) -> Vec<f64> {
    let i = header.iter().position(|h| h == name).unwrap();
    rows.iter().map(|r| r[i].parse::<f64>().unwrap()).collect()
}

/// A copy of the fixture with `e_x` outside `b_x` at rows 20..=24 and 50, and `ed_y`
/// outside `bd_y` at row 61 (a lone one-tick violation), written into `tmp`.
fn violated_copy(tmp: &Path) -> PathBuf {
    let dir = tmp.join("violated");
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["scenario.toml", "metrics.json"] {
        std::fs::copy(fixture_dir().join(f), dir.join(f)).unwrap();
    }
    let (header, mut rows) = read_csv(&fixture_dir());
    let at = |n: &str| header.iter().position(|h| h == n).unwrap();
    let (ex, bx, edy, bdy) = (at("e_x_m"), at("b_x_m"), at("ed_y_mps"), at("bd_y_mps"));
    for k in [20, 21, 22, 23, 24, 50] {
        let b: f64 = rows[k][bx].parse().unwrap();
        rows[k][ex] = format!("{}", 1.5 * b);
    }
    let b: f64 = rows[61][bdy].parse().unwrap();
    rows[61][edy] = format!("{}", -1.2 * b);
    let mut w = csv::Writer::from_path(dir.join("log.csv")).unwrap();
    w.write_record(&header).unwrap();
    for r in &rows {
        w.write_record(r).unwrap();
    }
    w.flush().unwrap();
    dir
}

fn render(replays: &[&Replay], t_s: f64) -> image::RgbaImage {
    let off = offscreen(pinned());
    let mut p = PanelRenderer::new(&off.gpu, &pinned(), replays).unwrap();
    let mut buf = Vec::new();
    p.render_rgba(&off.gpu, replays, t_s, &mut buf).unwrap();
    image::RgbaImage::from_raw(1280, 720, buf).unwrap()
}

fn px(img: &image::RgbaImage, x: f32, y: f32) -> Color32 {
    let p = img.get_pixel(x as u32, y as u32).0;
    Color32::from_rgba_unmultiplied(p[0], p[1], p[2], p[3])
}

/// Runs of rows where `on(k)`, as `[t_start, t_end)`, the last row lasting to `t_last`.
fn runs_of(t: &[f64], t_last: f64, on: impl Fn(usize) -> bool) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < t.len() {
        if on(k) {
            let a = t[k];
            while k < t.len() && on(k) {
                k += 1;
            }
            out.push((a, t.get(k).copied().unwrap_or(t_last)));
        } else {
            k += 1;
        }
    }
    out
}

/// For each column of `rect`: `Some(covered)` or `None` (too close to an end to judge).
fn expected_columns(rect: Rect, t0: f64, t1: f64, ivs: &[(f64, f64)]) -> Vec<Option<bool>> {
    let w = f64::from(rect.width());
    let x = |t: f64| f64::from(rect.min.x) + (t - t0) / (t1 - t0) * w;
    let spans: Vec<(f64, f64)> = ivs
        .iter()
        .map(|(a, b)| {
            let xa = x(*a);
            let xb = x(*b).max(xa + 1.0).min(f64::from(rect.max.x));
            (xa.min(xb - 1.0), xb)
        })
        .collect();
    (rect.min.x as i32..rect.max.x as i32)
        .map(|c| {
            let centre = f64::from(c) + 0.5;
            if spans
                .iter()
                .any(|(a, b)| (centre - a).abs() < 0.01 || (centre - b).abs() < 0.01)
            {
                None
            } else {
                Some(spans.iter().any(|(a, b)| centre >= *a && centre < *b))
            }
        })
        .collect()
}

fn cursor_col(rect: Rect, t0: f64, t1: f64, t: f64) -> i32 {
    let x = f64::from(rect.min.x) + (t - t0) / (t1 - t0) * f64::from(rect.width());
    (x.floor() as i32).min(rect.max.x as i32 - 1)
}

/// The pixel facts of one frame at `t_s` of the run in `dir` (see the module doc).
fn check_facts(img: &image::RgbaImage, dir: &Path, t_s: f64) -> Vec<String> {
    let (header, rows) = read_csv(dir);
    let t = column(&header, &rows, "t_s");
    let (t0, t1) = (t[0], *t.last().unwrap());
    let layout = FrameLayout::new(1280, 720).unwrap();
    let mut bad = Vec::new();
    for (kind, rect) in &layout.scopes.plots {
        let c = cursor_col(*rect, t0, t1, t_s);
        let ys = rect.min.y as i32..rect.max.y as i32;
        let in_col = |x: i32| {
            ys.clone()
                .filter(|y| px(img, x as f32, *y as f32) == CURSOR)
                .count()
        };
        if in_col(c) != ys.len() {
            bad.push(format!(
                "{kind:?}: cursor column {c} has {} of {} cursor pixels",
                in_col(c),
                ys.len()
            ));
        }
        for x in rect.min.x as i32..rect.max.x as i32 {
            if x != c && in_col(x) * 2 > ys.len() {
                bad.push(format!("{kind:?}: column {x} looks like a cursor too"));
            }
        }
        let mut judge = |what: String, y: f32, ivs: &[(f64, f64)], colour: Color32| {
            let exp = expected_columns(*rect, t0, t1, ivs);
            for (j, e) in exp.iter().enumerate() {
                let x = rect.min.x as i32 + j as i32;
                let Some(e) = e else { continue };
                if x == c {
                    continue;
                }
                let got = px(img, x as f32, y) == colour;
                if got != *e {
                    bad.push(format!("{what}: column {x}: expected {e}, drawn {got}"));
                }
            }
        };
        let axis = ["x", "y", "theta"];
        match *kind {
            ScopeKind::Error(i) | ScopeKind::RateError(i) => {
                let rate = matches!(kind, ScopeKind::RateError(_));
                let (en, bn) = if rate {
                    let u = if i == 2 { "radps" } else { "mps" };
                    (format!("ed_{}_{u}", axis[i]), format!("bd_{}_{u}", axis[i]))
                } else {
                    let u = if i == 2 { "rad" } else { "m" };
                    (format!("e_{}_{u}", axis[i]), format!("b_{}_{u}", axis[i]))
                };
                let e = column(&header, &rows, &en);
                let b = column(&header, &rows, &bn);
                let ivs = runs_of(&t, t1, |k| e[k].abs() >= b[k]);
                judge(
                    format!("{kind:?} markers"),
                    rect.min.y + 0.5 * MARKER_LANE_PX,
                    &ivs,
                    VIOLATION,
                );
            }
            ScopeKind::Thrusters => {
                let row_h = rect.height() / 8.0;
                for l in 0..8 {
                    let thr = column(&header, &rows, &format!("thr{}", l + 1));
                    let ivs = runs_of(&t, t1, |k| thr[k] > 0.0);
                    let y0 = (rect.min.y + row_h * l as f32).floor();
                    judge(format!("valve {}", l + 1), y0 + 1.0, &ivs, RUN_COLOURS[0]);
                }
            }
            _ => {}
        }
    }
    bad
}

#[test]
fn scopes_goldens_and_pixel_facts() {
    let tmp = tempfile::tempdir().unwrap();
    let plain = Replay::load(&fixture_dir()).unwrap();
    let vdir = violated_copy(tmp.path());
    let violated = Replay::load(&vdir).unwrap();
    let frames = [
        ("scopes_short_run_2.5s", &plain, fixture_dir(), 2.5),
        ("scopes_short_run_7.0s", &plain, fixture_dir(), 7.0),
        ("scopes_violated_3.3s", &violated, vdir.clone(), 3.3),
    ];
    let mut images = Vec::new();
    let mut bad = Vec::new();
    for (name, replay, dir, t) in &frames {
        let img = render(&[replay], *t);
        for b in check_facts(&img, dir, *t) {
            bad.push(format!("{name}: {b}"));
        }
        images.push((*name, img));
    }
    // The copy has violations; the facts above would pass vacuously without any.
    let layout = FrameLayout::new(1280, 720).unwrap();
    let r = layout.scopes.rect_of(ScopeKind::Error(0)).unwrap();
    let marked = (r.min.x as i32..r.max.x as i32)
        .filter(|x| px(&images[2].1, *x as f32, r.min.y + 1.0) == VIOLATION)
        .count();
    assert!(
        marked >= 2,
        "the violated copy shows its e_x markers ({marked} px)"
    );
    assert!(
        bad.is_empty(),
        "{} pixel facts failed:\n{}",
        bad.len(),
        bad.join("\n")
    );
    let items: Vec<(&str, &image::RgbaImage)> = images.iter().map(|(n, i)| (*n, i)).collect();
    check_goldens(&items);
}

#[test]
fn scopes_frames_are_the_same_bytes_every_time() {
    // Two renderers, and a pipelined sequence, give the same bytes for the same frame.
    let replay = Replay::load(&fixture_dir()).unwrap();
    let a = render(&[&replay], 4.2);
    let b = render(&[&replay], 4.2);
    assert!(a.as_raw() == b.as_raw(), "two renderers differ");
    let off = offscreen(pinned());
    let mut p = PanelRenderer::new(&off.gpu, &pinned(), &[&replay]).unwrap();
    let mut buf = Vec::new();
    let mut got = Vec::new();
    for t in [1.0, 4.2, 6.0] {
        if p.render_rgba_pipelined(&off.gpu, &[&replay], t, &mut buf)
            .unwrap()
        {
            got.push(buf.clone());
        }
    }
    assert!(p.finish_pipeline(&off.gpu, &mut buf).unwrap());
    got.push(buf);
    assert_eq!(got.len(), 3);
    assert!(got[1] == *a.as_raw(), "the pipelined frame differs");
}

#[test]
fn overlaid_runs_each_light_their_own_lane() {
    // The fixture and its violated copy overlaid: run 1's valves are lit in its colour in
    // its lane (the lower half of each valve row), and its markers in the second lane.
    let tmp = tempfile::tempdir().unwrap();
    let plain = Replay::load(&fixture_dir()).unwrap();
    let vdir = violated_copy(tmp.path());
    let violated = Replay::load(&vdir).unwrap();
    let img = render(&[&plain, &violated], 3.3);
    let layout = FrameLayout::new(1280, 720).unwrap();
    let raster = layout.scopes.rect_of(ScopeKind::Thrusters).unwrap();
    let lit1 = (raster.min.x as i32..raster.max.x as i32)
        .flat_map(|x| (raster.min.y as i32..raster.max.y as i32).map(move |y| (x, y)))
        .filter(|(x, y)| px(&img, *x as f32, *y as f32) == RUN_COLOURS[1])
        .count();
    assert!(
        lit1 > 50,
        "run 1's valves are drawn in its colour ({lit1} px)"
    );
    let e = layout.scopes.rect_of(ScopeKind::Error(0)).unwrap();
    let lane1 = e.min.y + 1.5 * MARKER_LANE_PX;
    let lane0 = e.min.y + 0.5 * MARKER_LANE_PX;
    let count = |y: f32| {
        (e.min.x as i32..e.max.x as i32)
            .filter(|x| px(&img, *x as f32, y) == VIOLATION)
            .count()
    };
    assert!(
        count(lane1) >= 2,
        "run 1's violations are marked in its lane"
    );
    assert_eq!(count(lane0), 0, "run 0 has no e_x violation");
}

#[test]
fn a_bgra_panel_renderer_draws_the_same_pixels_in_b_g_r_a_order() {
    // The window makes its frame in its surface's Bgra8Unorm and copies it in: the same
    // colours must land in the other channel order, byte for byte (a texture format is
    // only a storage order; blending happens on the same sRGB values).
    let replay = Replay::load(&fixture_dir()).unwrap();
    let rgba = render(&[&replay], 4.2);
    let off = offscreen(pinned());
    let mut p = PanelRenderer::with_format(
        &off.gpu,
        &pinned(),
        &[&replay],
        slider_twin::render::wgpu::TextureFormat::Bgra8Unorm,
    )
    .unwrap();
    let mut bgra = Vec::new();
    p.render_rgba(&off.gpu, &[&replay], 4.2, &mut bgra).unwrap();
    assert_eq!(bgra.len(), rgba.as_raw().len());
    let differing = bgra
        .chunks_exact(4)
        .zip(rgba.as_raw().chunks_exact(4))
        .filter(|(b, r)| [b[2], b[1], b[0], b[3]] != [r[0], r[1], r[2], r[3]])
        .count();
    assert_eq!(differing, 0, "pixels differ beyond the channel order");
    // a format the panels cannot be made in is refused, naming it
    let err = PanelRenderer::with_format(
        &off.gpu,
        &pinned(),
        &[&replay],
        slider_twin::render::wgpu::TextureFormat::R8Unorm,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("R8Unorm"), "{err}");
}
