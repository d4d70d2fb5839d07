//! The window viewer, end to end through the binary: the no-display path, and under a
//! virtual X display (Xvfb) a scripted replay whose screenshots show the Slider where
//! the log says it is and the same pixels as the off-screen renderer, resizing and a
//! scale factor of 2 (the table's aspect and the text size measured in the screenshots),
//! a live run whose log equals `run`'s byte for byte, a push by mouse, and the frame rate
//! at 1280x720 on the software adapter against a floor.
//!
//! The Xvfb tests fail when `Xvfb` is not installed (`scripts/test` installs it; the message
//! names the install command), unless `SLIDER_TWIN_ALLOW_MISSING_TOOLS=1` makes that a
//! printed skip (`system_tools`). They run one at a time (a lock), each on its own
//! display that Xvfb chooses (`-displayfd`).

use crate::system_tools;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use slider_twin::log::read_log;
use slider_twin::render::frame::{Camera, RenderOptions, View, body_to_world};
use slider_twin::render::offscreen::{GpuRequest, Offscreen};
use slider_twin::render::replay::Replay;
use slider_twin::run::run_to_dir;
use slider_twin::scenario::Scenario;
use slider_twin::viewer::{Layout, fit_view};

/// Held by every test: one viewer at a time (the frame rate is measured alone), and
/// no test reads the environment while another sets it.
static DISPLAY_LOCK: Mutex<()> = Mutex::new(());

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slider-twin"))
}

/// A 0700 runtime directory (Mesa warns without one).
fn runtime_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("slider-twin-xdg-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&d, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    d
}

/// `hold_noload` cut to `duration_s`, written into `dir` with an absolute platform path.
fn short_scenario(dir: &Path, duration_s: f64) -> (PathBuf, Scenario) {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/assets/scenarios/hold_noload.toml"))
        .unwrap()
        .replace("duration_s = 60.0", &format!("duration_s = {duration_s}"))
        .replace("peak_after_s = 15.0", "peak_after_s = 0.5")
        .replace(
            "../platform/slider.toml",
            &format!("{root}/assets/platform/slider.toml"),
        );
    let path = dir.join("short.toml");
    std::fs::write(&path, text).unwrap();
    let s = Scenario::load(&path).unwrap();
    (path, s)
}

use system_tools::Xvfb;

/// The viewer on a virtual display.
trait Viewer {
    /// The viewer on this display, in `cwd`, with a scale factor, in the scene layout.
    fn viewer(&self, cwd: &Path, scale_factor: &str, args: &[&str]) -> Output;
    /// The viewer with exactly `args`.
    fn viewer_raw(&self, cwd: &Path, scale_factor: &str, args: &[&str]) -> Output;
}

impl Viewer for Xvfb {
    /// The viewer on this display, in `cwd`, with a scale factor, in the scene layout
    /// (what these tests measure: the scene filling the window with its overlay bar).
    fn viewer(&self, cwd: &Path, scale_factor: &str, args: &[&str]) -> Output {
        let mut all = vec!["--layout", "scene"];
        all.extend_from_slice(args);
        self.viewer_raw(cwd, scale_factor, &all)
    }

    /// The viewer with exactly `args` (the default layout is scene+scopes).
    fn viewer_raw(&self, cwd: &Path, scale_factor: &str, args: &[&str]) -> Output {
        let mut cmd = bin();
        cmd.current_dir(cwd)
            .arg("view")
            .args(args)
            .env("DISPLAY", &self.display)
            .env_remove("WAYLAND_DISPLAY")
            .env_remove("WAYLAND_SOCKET")
            .env("WINIT_X11_SCALE_FACTOR", scale_factor)
            .env("XDG_RUNTIME_DIR", runtime_dir())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        run_with_timeout(cmd, Duration::from_secs(120))
    }
}

fn run_with_timeout(mut cmd: Command, limit: Duration) -> Output {
    let mut child = cmd.spawn().expect("viewer starts");
    let start = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!(
                "viewer did not exit within {limit:?}; stderr:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn assert_ok(out: &Output) {
    let e = stderr(out);
    assert!(out.status.success(), "viewer failed ({}):\n{e}", out.status);
    assert!(!e.contains("panicked"), "{e}");
}

/// `(t_s, path)` of each "screenshot t = T s: PATH" line, paths relative to `cwd`.
fn screenshots(out: &Output, cwd: &Path) -> Vec<(f64, PathBuf)> {
    stderr(out)
        .lines()
        .filter_map(|l| l.strip_prefix("screenshot t = "))
        .map(|l| {
            let (t, p) = l.split_once(" s: ").unwrap();
            (t.parse().unwrap(), cwd.join(p))
        })
        .collect()
}

/// Expected colour of the footprint (translucent body over the table).
const BODY_ON_TABLE: [u8; 3] = [183, 190, 204];

/// Fraction of sample points of the footprint at `pose` whose pixel has the body colour
/// (lines drawn over the body, the bound circle and the grid, take some: at the right
/// place it is well above half, elsewhere near zero).
fn footprint_fraction(img: &image::RgbaImage, view: &View, pose: [f64; 3]) -> f64 {
    // A ring of points inside the 0.4 m footprint, clear of the centre mark, the heading
    // arrow (along +X_B) and the nozzles at the corners.
    let pts: Vec<[f64; 2]> = (0..48)
        .map(|k| {
            let a = std::f64::consts::TAU * (k as f64 + 0.5) / 24.0;
            let r = if k < 24 { 0.07 } else { 0.12 };
            [r * a.cos(), r * a.sin()]
        })
        .filter(|p| !(p[0] > 0.0 && p[1].abs() < 0.03))
        .collect();
    let hits = pts
        .iter()
        .filter(|&&p| {
            let [x, y] = view.world_to_px(body_to_world(pose, p));
            let (x, y) = (x.floor() as i64, y.floor() as i64);
            if x < 0 || y < 0 || x >= i64::from(img.width()) || y >= i64::from(img.height()) {
                return false;
            }
            let px = img.get_pixel(x as u32, y as u32).0;
            (0..3).all(|c| (i32::from(px[c]) - i32::from(BODY_ON_TABLE[c])).abs() <= 16)
        })
        .count();
    hits as f64 / pts.len() as f64
}

/// The table edge's colour (`scene.rs` ink `TABLE_EDGE`), drawn 2 px wide.
const TABLE_EDGE: [u8; 3] = [88, 94, 108];

/// The table's drawn extent in a screenshot, `[left, top, right, bottom]` (px), measured
/// from its edge lines alone: the columns and the rows with at least 100 pixels of the
/// edge colour are the table's vertical and horizontal edges (the HUD and the legend
/// cover parts of them, nothing else has that colour in bulk); each edge is the mean of
/// its run of such columns or rows, pixel centres.
fn table_extent_px(img: &image::RgbaImage) -> [f64; 4] {
    let is_edge = |p: &image::Rgba<u8>| (0..3).all(|c| p.0[c].abs_diff(TABLE_EDGE[c]) <= 24);
    let (w, h) = img.dimensions();
    let mut cols = vec![0usize; w as usize];
    let mut rows = vec![0usize; h as usize];
    for (x, y, p) in img.enumerate_pixels() {
        if is_edge(p) {
            cols[x as usize] += 1;
            rows[y as usize] += 1;
        }
    }
    // First and last run of indices with a count of at least 100: their mean positions.
    let ends = |counts: &[usize], what: &str| -> (f64, f64) {
        let hits: Vec<usize> = (0..counts.len()).filter(|&i| counts[i] >= 100).collect();
        assert!(
            hits.len() >= 2,
            "no table edges found among the {what}: {hits:?}"
        );
        let run_mean = |from: usize, step: isize| {
            let mut i = from as isize;
            let (mut sum, mut n) = (0.0, 0.0);
            while i >= 0 && (i as usize) < counts.len() && counts[i as usize] >= 100 {
                sum += i as f64 + 0.5;
                n += 1.0;
                i += step;
            }
            sum / n
        };
        (run_mean(hits[0], 1), run_mean(*hits.last().unwrap(), -1))
    };
    let (left, right) = ends(&cols, "columns");
    let (top, bottom) = ends(&rows, "rows");
    [left, top, right, bottom]
}

/// Colour of HUD text (`scene.rs` ink `TEXT`).
const HUD_TEXT: [u8; 3] = [24, 27, 36];

/// Height and width (px) of the ink of the first HUD text line (the scenario name) in a
/// screenshot: the first run of rows in the top-left quarter-ish (0.3 of each side) with
/// text-coloured pixels, and the columns those rows' ink spans.
fn first_hud_line_px(img: &image::RgbaImage) -> (u32, u32) {
    let is_text = |p: [u8; 4]| (0..3).all(|c| p[c].abs_diff(HUD_TEXT[c]) <= 40);
    let (w, h) = (img.width() * 3 / 10, img.height() * 3 / 10);
    let ink_cols =
        |y: u32| -> Vec<u32> { (0..w).filter(|&x| is_text(img.get_pixel(x, y).0)).collect() };
    let first = (0..h)
        .find(|&y| !ink_cols(y).is_empty())
        .expect("HUD text in the top-left of the screenshot");
    let last = (first..h)
        .take_while(|&y| !ink_cols(y).is_empty())
        .last()
        .unwrap();
    let xs: Vec<u32> = (first..=last).flat_map(ink_cols).collect();
    let (x0, x1) = (xs.iter().min().unwrap(), xs.iter().max().unwrap());
    (last - first + 1, x1 - x0 + 1)
}

#[test]
fn the_overlay_adds_to_the_frame_and_an_empty_one_changes_nothing() {
    use slider_twin::render::frame::{Overlay, OverlayLine};
    use slider_twin::render::mesh::Mesh;
    use slider_twin::render::scene::{build_frame, build_overlay};
    use slider_twin::viewer::chrome::{ChromeInput, overlay};

    let dir = tempfile::tempdir().unwrap();
    let (_, s) = short_scenario(dir.path(), 1.0);
    run_to_dir(&s, dir.path(), |_, _| {}).unwrap();
    let replay = Replay::load(dir.path()).unwrap();
    let frame = replay.frame_at(0.5).unwrap();
    let layout = Layout::new(1280, 720, 1.0);
    let view = fit_view(&replay.scene, &layout);
    let opts = RenderOptions {
        camera: Camera::Fixed {
            centre_in_world_m: view.centre_in_world_m,
            metres_per_px: view.metres_per_px,
        },
        ..RenderOptions::default()
    };
    let mut bare = Mesh::default();
    build_frame(&mut bare, &replay.scene, &frame, &opts, &view);
    let mut with_none = bare.clone();
    build_overlay(&mut with_none, &Overlay::default());
    assert_eq!(with_none.vertices, bare.vertices);
    assert_eq!(with_none.text, bare.text);

    let status = slider_twin::viewer::Playback::replay(Replay::load(dir.path()).unwrap()).status();
    let chrome = overlay(&ChromeInput {
        layout,
        status: &status,
        following: false,
        help: true,
        message: Some(("a message", false)),
        push: Some(([600.0, 300.0], [700.0, 300.0], 0.2)),
    });
    chrome.validate().unwrap();
    let mut with = bare.clone();
    build_overlay(&mut with, &chrome);
    assert_eq!(&with.vertices[..bare.vertices.len()], &bare.vertices[..]);
    assert!(with.vertices.len() > bare.vertices.len() && with.text.len() > bare.text.len());
    assert!(with.vertices[bare.vertices.len()..].iter().all(|v| {
        let [x, y] = v.pos_px;
        (-1.0..=1281.0).contains(&x) && (-1.0..=721.0).contains(&y)
    }));
    let bad = Overlay {
        lines: vec![OverlayLine {
            from_px: [0.0, f32::NAN],
            to_px: [1.0, 1.0],
            width_px: 1.0,
            colour: [0, 0, 0, 255],
            arrow: false,
        }],
        ..Overlay::default()
    };
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("overlay.lines[0].from_px[1]"), "{e}");
}

#[test]
fn without_a_display_view_says_so_in_one_line_and_exits_2() {
    let _lock = DISPLAY_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let out = bin()
        .args(["view", "assets/scenarios/tracking.toml"])
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .env("XDG_RUNTIME_DIR", runtime_dir())
        .output()
        .unwrap();
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    assert!(
        e.contains("no display") && e.contains("slider-twin render"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");

    // A display that is named but not there: the event loop cannot be made.
    let out = bin()
        .args(["view", "assets/scenarios/tracking.toml"])
        .env("DISPLAY", ":59999")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .env("XDG_RUNTIME_DIR", runtime_dir())
        .output()
        .unwrap();
    let e = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{e}");
    assert_eq!(e.trim_end().lines().count(), 1, "one line: {e}");
    assert!(
        e.contains("no display") && e.contains("slider-twin render"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
}

#[test]
fn replay_screenshots_show_the_slider_where_the_log_says_and_the_offscreen_pixels() {
    let _lock = DISPLAY_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) = Xvfb::start(
        "replay_screenshots_show_the_slider_where_the_log_says_and_the_offscreen_pixels",
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = short_scenario(dir.path(), 4.0);
    let run = dir.path().join("run");
    run_to_dir(&s, &run, |_, _| {}).unwrap();
    let out = x.viewer(
        dir.path(),
        "1",
        &[
            run.to_str().unwrap(),
            "--script",
            "at 0.3 key end; at 0.8 key S; at 1.0 key s; at 1.5 quit",
        ],
    );
    assert_ok(&out);
    let shots = screenshots(&out, dir.path());
    assert_eq!(shots.len(), 2, "{}", stderr(&out));

    let records = read_log(&run.join("log.csv")).unwrap().records;
    let last = records.last().unwrap();
    let first = records.first().unwrap();
    let (t, frame_png) = &shots[0];
    assert!(
        (t - last.t_s).abs() < 1e-9,
        "the end key went to the last row"
    );
    assert!(frame_png.to_str().unwrap().ends_with("_frame.png"));
    assert!(
        frame_png.starts_with(dir.path().join("captures/hold-noload/screenshots")),
        "{}",
        frame_png.display()
    );
    let img = image::open(frame_png).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (1280, 720), "the window's size");

    let replay = Replay::load(&run).unwrap();
    let view = fit_view(&replay.scene, &Layout::new(1280, 720, 1.0));
    let here = footprint_fraction(&img, &view, last.pose);
    let there = footprint_fraction(&img, &view, first.pose);
    eprintln!("footprint colour at the logged pose {here:.2}, at the initial pose {there:.2}");
    assert!(here >= 0.6, "footprint at the logged pose: {here}");
    assert!(there <= 0.2, "footprint at the initial pose: {there}");

    // The same pixels as the off-screen renderer with the viewer's camera.
    let opts = RenderOptions {
        camera: Camera::Fixed {
            centre_in_world_m: view.centre_in_world_m,
            metres_per_px: view.metres_per_px,
        },
        ..RenderOptions::default()
    };
    let mut off = Offscreen::new(&GpuRequest::from_env().unwrap(), opts).unwrap();
    let reference = off
        .render_image(&replay.scene, &replay.frame_at(last.t_s).unwrap())
        .unwrap();
    let (mut sum, mut far) = (0u64, 0usize);
    for (a, b) in img.pixels().zip(reference.pixels()) {
        let d = (0..3)
            .map(|c| (i32::from(a.0[c]) - i32::from(b.0[c])).unsigned_abs())
            .max()
            .unwrap();
        sum += u64::from(d);
        far += usize::from(d > 8);
    }
    let n = img.pixels().len();
    let mean = sum as f64 / n as f64;
    assert!(
        mean < 0.5 && far < n / 200,
        "window frame vs off-screen: mean {mean}, {far} pixels off by more than 8"
    );

    // The window screenshot has the timeline bar at the bottom.
    let (_, window_png) = &shots[1];
    let win = image::open(window_png).unwrap().to_rgba8();
    assert_eq!(win.dimensions(), (1280, 720));
    let bar = win.get_pixel(1000, 720 - 4).0;
    assert!(bar[0] > 240 && bar[2] > 240, "bar panel: {bar:?}");
}

#[test]
fn resize_and_scale_factor_two_keep_the_aspect_and_the_slider_in_place() {
    let _lock = DISPLAY_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) =
        Xvfb::start("resize_and_scale_factor_two_keep_the_aspect_and_the_slider_in_place")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = short_scenario(dir.path(), 2.0);
    let run = dir.path().join("run");
    run_to_dir(&s, &run, |_, _| {}).unwrap();
    let records = read_log(&run.join("log.csv")).unwrap().records;
    let replay = Replay::load(&run).unwrap();

    // Resized to 900x700 by the script.
    let out = x.viewer(
        dir.path(),
        "1",
        &[
            run.to_str().unwrap(),
            "--paused",
            "--script",
            "at 0.2 resize 900 700; at 1.0 key S; at 1.5 quit",
        ],
    );
    assert_ok(&out);
    let shots = screenshots(&out, dir.path());
    let img = image::open(&shots[0].1).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (900, 700));
    // The aspect as drawn: the table's extent in pixels, measured from its edge lines in
    // the screenshot, has the table's own width-to-height ratio (within 2 px over its
    // ~600 px), and the whole table is inside the window.
    let [left, top, right, bottom] = table_extent_px(&img);
    let (w_px, h_px) = (right - left, bottom - top);
    let [tw_m, th_m] = replay.scene.table_size_m;
    eprintln!(
        "900x700: table drawn {w_px:.1} x {h_px:.1} px from ({left:.1}, {top:.1}); {tw_m} x {th_m} m"
    );
    assert!(
        (w_px - h_px * tw_m / th_m).abs() <= 2.0,
        "after the resize the {tw_m} x {th_m} m table is drawn {w_px:.1} x {h_px:.1} px"
    );
    assert!(
        left > 0.0 && top > 0.0 && right < 900.0 && bottom < 700.0 && h_px > 500.0,
        "table at {left:.1}..{right:.1} x {top:.1}..{bottom:.1} px in a 900x700 window"
    );
    let (glyph_h_1, line_w_1) = first_hud_line_px(&img);
    let view = fit_view(&replay.scene, &Layout::new(900, 700, 1.0));
    let pose = records[0].pose;
    assert!(footprint_fraction(&img, &view, pose) >= 0.6);

    // Scale factor 2: a 640x360 logical window is 1280x720 pixels, text twice as big.
    let out = x.viewer(
        dir.path(),
        "2",
        &[
            run.to_str().unwrap(),
            "--paused",
            "--size",
            "640x360",
            "--script",
            "at 0.5 key S; at 1.0 quit",
        ],
    );
    assert_ok(&out);
    assert!(stderr(&out).contains("scale factor 2"), "{}", stderr(&out));
    let shots = screenshots(&out, dir.path());
    let img = image::open(&shots[0].1).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (1280, 720));
    // Text twice as big, measured: the first HUD line's ink is twice as tall and wide as
    // at scale factor 1 (the 8x8 font at 4 instead of 2 px per font pixel).
    let (glyph_h_2, line_w_2) = first_hud_line_px(&img);
    eprintln!(
        "first HUD line: {glyph_h_1} x {line_w_1} px at scale factor 1, {glyph_h_2} x {line_w_2} px at 2"
    );
    assert!(
        glyph_h_1 >= 10,
        "HUD text {glyph_h_1} px tall at scale factor 1"
    );
    assert!(
        glyph_h_2.abs_diff(2 * glyph_h_1) <= 1 && line_w_2.abs_diff(2 * line_w_1) <= 1,
        "HUD line {glyph_h_2} x {line_w_2} px at scale factor 2, {glyph_h_1} x {line_w_1} px at 1"
    );
    let view = fit_view(&replay.scene, &Layout::new(1280, 720, 2.0));
    assert!(footprint_fraction(&img, &view, pose) >= 0.6);
}

#[test]
fn live_run_without_keys_writes_the_log_run_writes_and_a_push_changes_it() {
    let _lock = DISPLAY_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) =
        Xvfb::start("live_run_without_keys_writes_the_log_run_writes_and_a_push_changes_it")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (scen, s) = short_scenario(dir.path(), 4.0);
    let reference = dir.path().join("reference");
    run_to_dir(&s, &reference, |_, _| {}).unwrap();

    let live = dir.path().join("live");
    let out = x.viewer(
        dir.path(),
        "1",
        &[
            scen.to_str().unwrap(),
            "--speed",
            "20",
            "--out",
            live.to_str().unwrap(),
            "--script",
            "at end quit; at 60 quit",
        ],
    );
    assert_ok(&out);
    assert!(stderr(&out).contains("wrote live run"), "{}", stderr(&out));
    for f in ["log.csv", "metrics.json", "scenario.toml"] {
        assert_eq!(
            std::fs::read(live.join(f)).unwrap(),
            std::fs::read(reference.join(f)).unwrap(),
            "{f} differs from `run`"
        );
    }
    assert!(!live.join("inputs.csv").exists());

    // Paused at t = 0, a right-drag from the Slider 100 px east pushes it east.
    let replay = Replay::load(&reference).unwrap();
    let view = fit_view(&replay.scene, &Layout::new(1280, 720, 1.0));
    let p = view.world_to_px([s.file.initial.pose[0], s.file.initial.pose[1]]);
    let script = format!(
        "at 0.3 drag right {} {} {} {}; at 0.5 key space; at end quit; at 60 quit",
        p[0] - 20.0,
        p[1] + 15.0,
        p[0] + 80.0,
        p[1] + 15.0
    );
    let pushed = dir.path().join("pushed");
    let out = x.viewer(
        dir.path(),
        "1",
        &[
            scen.to_str().unwrap(),
            "--paused",
            "--speed",
            "20",
            "--out",
            pushed.to_str().unwrap(),
            "--script",
            &script,
        ],
    );
    assert_ok(&out);
    let inputs = std::fs::read_to_string(pushed.join("inputs.csv")).unwrap();
    let row: Vec<&str> = inputs.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(row[2], "push", "{inputs}");
    let (ix, iy): (f64, f64) = (row[4].parse().unwrap(), row[5].parse().unwrap());
    assert!(ix > 0.01 && iy.abs() < 1e-9, "{inputs}");
    assert_ne!(
        std::fs::read(pushed.join("log.csv")).unwrap(),
        std::fs::read(reference.join("log.csv")).unwrap()
    );
}

#[test]
fn frame_rate_at_1280x720_on_the_software_adapter() {
    let _lock = DISPLAY_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) = Xvfb::start("frame_rate_at_1280x720_on_the_software_adapter") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = short_scenario(dir.path(), 4.0);
    let run = dir.path().join("run");
    run_to_dir(&s, &run, |_, _| {}).unwrap();
    let mut lines = Vec::new();
    for msaa in ["auto", "4"] {
        let args = [
            run.to_str().unwrap(),
            "--layout",
            "scene",
            "--speed",
            "0.5",
            "--msaa",
            msaa,
            "--fps-report",
            "--script",
            "at 6 quit",
        ];
        let out = {
            let mut cmd = bin();
            cmd.current_dir(dir.path())
                .arg("view")
                .args(args)
                .env("DISPLAY", &x.display)
                .env_remove("WAYLAND_DISPLAY")
                .env("WINIT_X11_SCALE_FACTOR", "1")
                .env("SLIDER_ADAPTER", "software-only")
                .env("XDG_RUNTIME_DIR", runtime_dir())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped());
            run_with_timeout(cmd, Duration::from_secs(120))
        };
        assert_ok(&out);
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let line = stdout
            .lines()
            .find(|l| l.starts_with("fps: "))
            .unwrap_or_else(|| panic!("no fps line in {stdout}"))
            .to_string();
        let fps: f64 = line["fps: ".len()..]
            .split(' ')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        // Measured here under Xvfb at 1280x720 on llvmpipe (Vulkan), with the other
        // engineer's builds loading the 2 cores (load average 2.6-3.5): 59-61 frames/s
        // with 1x MSAA (the 60 Hz display's rate), 23-33 with 4x. The floors are a third
        // of that and less: a viewer that falls to a few frames per second (a blocking
        // readback or wait per frame, drawing only on events) fails, a busy machine not.
        let floor = if msaa == "auto" { 20.0 } else { 8.0 };
        assert!(
            fps >= floor,
            "--msaa {msaa}: {fps} frames/s, at least {floor}: {line}"
        );
        assert!(line.contains("1280x720") && line.contains("Cpu"), "{line}");
        let samples = if msaa == "auto" { "1x MSAA" } else { "4x MSAA" };
        assert!(line.contains(samples), "--msaa {msaa}: {line}");
        lines.push(format!("--msaa {msaa}: {line}"));
    }
    // Seen with `cargo test --test integration viewer:: -- --nocapture`.
    for l in lines {
        println!("{l}");
    }
}

/// The goldens' tolerance (`tests/render_common`, `tests/golden/README.md`): at most 64
/// pixels more than 24/255 off, and a mean difference of at most 0.1.
fn within_golden_tolerance(a: &image::RgbaImage, b: &image::RgbaImage) -> Result<(), String> {
    assert_eq!(a.dimensions(), b.dimensions());
    let (mut sum, mut over) = (0u64, 0usize);
    for (p, q) in a.pixels().zip(b.pixels()) {
        let d = (0..3).map(|c| p.0[c].abs_diff(q.0[c])).max().unwrap();
        sum += u64::from(d);
        over += usize::from(d > 24);
    }
    let mean = sum as f64 / a.pixels().len() as f64;
    if over <= 64 && mean <= 0.1 {
        Ok(())
    } else {
        Err(format!("{over} pixels more than 24 off, mean {mean:.4}"))
    }
}

#[test]
fn scopes_window_shows_the_offscreen_frame_and_a_click_on_a_scope_seeks() {
    use slider_twin::render::panels::FrameLayout;
    use slider_twin::render::scopes::{ScopeKind, t_of_x};
    use slider_twin::viewer::scopes_ui::BAR_PX;

    let _lock = DISPLAY_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) =
        Xvfb::start("scopes_window_shows_the_offscreen_frame_and_a_click_on_a_scope_seeks")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = short_scenario(dir.path(), 4.0);
    let run = dir.path().join("run");
    run_to_dir(&s, &run, |_, _| {}).unwrap();
    let replay = Replay::load(&run).unwrap();
    let (t0, t1) = replay.time_range();
    // The frame is the window less the bar; a click at 40 % of the e_x scope seeks to the
    // time under it.
    let (fw, fh) = (1280, 720 - BAR_PX as u32);
    let frame = FrameLayout::new(fw, fh).unwrap();
    let rect = frame.scopes.rect_of(ScopeKind::Error(0)).unwrap();
    let cx = (rect.min.x + 0.4 * rect.width()).floor() + 0.5;
    let cy = rect.center().y;
    let t_click = t_of_x(rect, t0, t1, cx);
    let script = format!("at 0.5 click {cx} {cy}; at 1.0 key S; at 1.4 key s; at 2.0 quit");
    let out = x.viewer_raw(
        dir.path(),
        "1",
        &[run.to_str().unwrap(), "--paused", "--script", &script],
    );
    assert_ok(&out);
    let shots = screenshots(&out, dir.path());
    assert_eq!(shots.len(), 2, "{}", stderr(&out));
    let (t_shot, frame_png) = &shots[0];
    assert!(
        (t_shot - t_click).abs() < 1e-3,
        "the click on e_x at x = {cx} seeks to {t_click} s, the screenshot is at {t_shot} s"
    );
    let img = image::open(frame_png).unwrap().to_rgba8();
    assert_eq!(
        img.dimensions(),
        (fw, fh),
        "the frame is the window less the bar"
    );

    // The off-screen frame of the same layout, size and time.
    let reference = offscreen_panel_frame(&[&replay], t_click, fw, fh);
    if let Err(e) = within_golden_tolerance(&img, &reference) {
        panic!("the viewer's frame against the off-screen frame: {e}");
    }
    // The window as seen: the same frame above the bar.
    let win = image::open(&shots[1].1).unwrap().to_rgba8();
    assert_eq!(win.dimensions(), (1280, 720));
    let top = image::imageops::crop_imm(&win, 0, 0, fw, fh).to_image();
    if let Err(e) = within_golden_tolerance(&top, &reference) {
        panic!("the window's frame area against the off-screen frame: {e}");
    }
}

#[test]
fn scopes_window_frame_rate_at_1280x720() {
    let _lock = DISPLAY_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) = Xvfb::start("scopes_window_frame_rate_at_1280x720") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = short_scenario(dir.path(), 4.0);
    let run = dir.path().join("run");
    run_to_dir(&s, &run, |_, _| {}).unwrap();
    let out = x.viewer_raw(
        dir.path(),
        "1",
        &[
            run.to_str().unwrap(),
            "--speed",
            "0.5",
            "--fps-report",
            "--script",
            "at 6 quit",
        ],
    );
    assert_ok(&out);
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let line = stdout
        .lines()
        .find(|l| l.starts_with("fps: "))
        .unwrap_or_else(|| panic!("no fps line in {stdout}"))
        .to_string();
    let fps: f64 = line["fps: ".len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    println!("scene+scopes: {line}");
    // Frame rates are benchmark figures, not test assertions: `cargo bench --bench render
    // -- viewer_window` measures the 60 frames/s target (the README's Speed section).
    // The floor only catches a viewer that stalls (no frames while playing).
    assert!(fps >= 1.0, "scene+scopes: {fps} frames/s: {line}");
}

#[test]
fn runs_overlaid_in_the_window_are_the_offscreen_overlay() {
    use slider_twin::viewer::scopes_ui::BAR_PX;

    let _lock = DISPLAY_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) = Xvfb::start("runs_overlaid_in_the_window_are_the_offscreen_overlay") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = short_scenario(dir.path(), 4.0);
    let (blf, pd) = (dir.path().join("blf"), dir.path().join("pd"));
    run_to_dir(&s, &blf, |_, _| {}).unwrap();
    let s_pd = slider_twin::run::with_controller(&s, slider_twin::control::ControllerKind::Pd);
    run_to_dir(&s_pd, &pd, |_, _| {}).unwrap();
    // paused at 1.5 s (scrubbed there by the script), the clean frame
    let out = x.viewer_raw(
        dir.path(),
        "1",
        &[
            blf.to_str().unwrap(),
            "--runs",
            pd.to_str().unwrap(),
            "--paused",
            "--script",
            "at 0.5 key S; at 1.0 quit",
        ],
    );
    assert_ok(&out);
    let shots = screenshots(&out, dir.path());
    assert_eq!(shots.len(), 1, "{}", stderr(&out));
    let (t_shot, png) = &shots[0];
    let img = image::open(png).unwrap().to_rgba8();
    let (fw, fh) = (1280, 720 - BAR_PX as u32);
    assert_eq!(img.dimensions(), (fw, fh));

    let (rb, rp) = (Replay::load(&blf).unwrap(), Replay::load(&pd).unwrap());
    let reference = offscreen_panel_frame(&[&rb, &rp], *t_shot, fw, fh);
    if let Err(e) = within_golden_tolerance(&img, &reference) {
        panic!("the window's overlay against the off-screen overlay: {e}");
    }
    // and the overlay is there: the frame of the BLF run alone differs from it
    let alone = offscreen_panel_frame(&[&rb], *t_shot, fw, fh);
    assert!(
        within_golden_tolerance(&img, &alone).is_err(),
        "the window with --runs shows the run alone"
    );
}

#[test]
fn runs_are_refused_in_the_scene_layout_and_a_missing_one_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let (_, s) = short_scenario(dir.path(), 1.0);
    let run = dir.path().join("run");
    run_to_dir(&s, &run, |_, _| {}).unwrap();
    let view = |args: &[&str]| {
        let o = bin().arg("view").args(args).output().unwrap();
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let r = run.to_str().unwrap();
    let (code, err) = view(&[r, "--runs", r, "--layout", "scene"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--runs") && err.contains("scene+scopes"),
        "{err}"
    );
    let missing = dir.path().join("nothing");
    let (code, err) = view(&[r, "--runs", missing.to_str().unwrap()]);
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains(missing.to_str().unwrap()), "{err}");
}

/// The off-screen `scene+scopes` frame of `replays` at `t_s` (`fw x fh`, 4x MSAA where
/// the adapter can, as the window's panel frame). Call with DISPLAY_LOCK held.
fn offscreen_panel_frame(replays: &[&Replay], t_s: f64, fw: u32, fh: u32) -> image::RgbaImage {
    use slider_twin::render::offscreen::create_gpu;
    use slider_twin::render::panels::PanelRenderer;
    let gpu = create_gpu(&GpuRequest::from_env().unwrap()).unwrap();
    let opts = RenderOptions {
        width: fw,
        height: fh,
        samples: if gpu.msaa4 { 4 } else { 1 },
        ..RenderOptions::default()
    };
    let mut p = PanelRenderer::new(&gpu, &opts, replays).unwrap();
    let mut buf = Vec::new();
    p.render_rgba(&gpu, replays, t_s, &mut buf).unwrap();
    image::RgbaImage::from_raw(fw, fh, buf).unwrap()
}

/// `assets/contact/dock_carry.toml` cut to `duration_s`, without its release, written into
/// `dir` with an absolute platform path.
fn dock_scenario(dir: &Path, duration_s: f64) -> (PathBuf, Scenario) {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/assets/contact/dock_carry.toml"))
        .unwrap()
        .replace("duration_s = 100.0", &format!("duration_s = {duration_s}"))
        .replace("[[releases]]\npayload = \"box\"\nat_s = 70.0\n", "")
        .replace(
            "../platform/slider_dock.toml",
            &format!("{root}/assets/platform/slider_dock.toml"),
        )
        + "\n[metrics]\npeak_after_s = 0.5\n";
    let path = dir.join("dock.toml");
    std::fs::write(&path, text).unwrap();
    let s = Scenario::load(&path).unwrap();
    assert!(s.file.releases.is_empty());
    (path, s)
}

#[test]
fn live_a_right_drag_pushes_a_free_payload_and_the_l_key_releases_the_latch() {
    let _lock = DISPLAY_LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let Some(x) =
        Xvfb::start("live_a_right_drag_pushes_a_free_payload_and_the_l_key_releases_the_latch")
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (scen, s) = dock_scenario(dir.path(), 2.0);
    let reference = dir.path().join("reference");
    run_to_dir(&s, &reference, |_, _| {}).unwrap();
    // Paused at t = 0, a right-drag from the box 60 px north pushes it north.
    let replay = Replay::load(&reference).unwrap();
    let view = fit_view(&replay.scene, &Layout::new(1280, 720, 1.0));
    let b = s.file.free_payloads[0].pose;
    let p = view.world_to_px([b[0], b[1]]);
    let script = format!(
        "at 0.3 drag right {} {} {} {}; at 0.5 key space; at end quit; at 60 quit",
        p[0],
        p[1],
        p[0],
        p[1] - 60.0
    );
    let pushed = dir.path().join("pushed");
    let out = x.viewer(
        dir.path(),
        "1",
        &[
            scen.to_str().unwrap(),
            "--paused",
            "--speed",
            "20",
            "--out",
            pushed.to_str().unwrap(),
            "--script",
            &script,
        ],
    );
    assert_ok(&out);
    let inputs = std::fs::read_to_string(pushed.join("inputs.csv")).unwrap();
    let row: Vec<&str> = inputs.lines().nth(1).unwrap().split(',').collect();
    assert_eq!((row[2], row[3]), ("push", "box"), "{inputs}");
    let (ix, iy): (f64, f64) = (row[4].parse().unwrap(), row[5].parse().unwrap());
    assert!(iy > 0.01 && ix.abs() < 1e-9, "{inputs}");
    // The box moves north at iy / 0.7 kg; the Slider is untouched by it.
    let poses = std::fs::read_to_string(pushed.join("payloads.csv")).unwrap();
    let last: Vec<f64> = (poses.lines().last().unwrap().split(','))
        .filter_map(|c| c.parse().ok())
        .collect();
    // From the push's time on (the tick it acted before, in inputs.csv).
    let t_push: f64 = row[0].parse().unwrap();
    let t = last[0];
    assert!((last[2] - iy / 0.7 * (t - t_push)).abs() < 1e-6, "{poses}");
    assert!((last[1] - b[0]).abs() < 1e-9);

    // Latched at about 24.4 s; `l` at 0.9 s of wall time (50x: t near 45 s) releases it.
    let (scen, _) = dock_scenario(dir.path(), 60.0);
    let released = dir.path().join("released");
    let out = x.viewer(
        dir.path(),
        "1",
        &[
            scen.to_str().unwrap(),
            "--speed",
            "50",
            "--out",
            released.to_str().unwrap(),
            "--script",
            "at 0.9 key l; at end quit; at 60 quit",
        ],
    );
    assert_ok(&out);
    let inputs = std::fs::read_to_string(released.join("inputs.csv")).unwrap();
    let row: Vec<&str> = inputs.lines().nth(1).unwrap().split(',').collect();
    assert_eq!((row[2], row[3]), ("release", "box"), "{inputs}");
    let events = std::fs::read_to_string(released.join("events.csv")).unwrap();
    assert!(events.contains(",release,box,slider,"), "{events}");
    let states: Vec<String> = (std::fs::read_to_string(released.join("payloads.csv")).unwrap())
        .lines()
        .skip(1)
        .map(|l| l.rsplit(',').next().unwrap().to_string())
        .collect();
    assert_eq!(states.last().map(String::as_str), Some("free"));
    assert!(states.iter().any(|s| s == "latched"));
}
