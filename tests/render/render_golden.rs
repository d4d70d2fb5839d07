//! Golden images, compared with the references in `tests/golden/` within a tolerance
//! (at most 64 pixels more than 24/255 off and a mean of at most 0.1,
//! `render_common::check_goldens`; the measurement is in tests/golden/README.md); on
//! failure `<name>-actual.png` and `<name>-diff.png` are written beside the reference.
//!
//! The main ones are frames of the short fixed log `tests/fixtures/short_run/` (8 s of
//! the tracking experiment, both payloads on in turn; see its `source.toml` for how it
//! was made). The log is read as data and never rerun, so these pictures do not depend
//! on the physics: they go through the replay path `slider-twin render` uses
//! (`Replay::load`, `Replay::frame_times`, `render_frames` into numbered PNGs with
//! pipelined readback; `render_overview` for `--overview`), on a pinned backend and
//! adapter (GL, software: llvmpipe) with pinned multisampling (4x) at 1280x720. One more
//! is a frame of the hand-made scene of `render_common` with the error outside `b(t)`
//! (the red bound circle, which the short log never shows).
//!
//! Every golden also has its pixel facts checked (`pixel_facts`), computed from the
//! fixture's `log.csv` read here as CSV, its `scenario.toml` and the scene's documented
//! geometry and colours, not from the references: the bound circle at `b_x` times the
//! scale along rays from the desired position (within 1.5 px), a plume on each thruster
//! the row opens and none on the others, the payload's colour where an attached payload
//! is and not where a detached one would be, grid lines at whole and half metres and none
//! between. A picture that changes with its reference still has to show these. The HUD's
//! delta-V is checked against the fixture's `metrics.json`.
//!
//! To accept a deliberate change of the pictures, regenerate the references with
//! `UPDATE_GOLDEN=1 cargo test --test integration render_golden::` (which then fails: it compared
//! nothing), look at them, and run the test again without the variable.

use crate::render_common;

use std::path::Path;

use render_common::{check_goldens, difference, frame_at, golden_dir, offscreen, scene};
use slider_twin::render::replay::{Replay, render_frames, render_overview};
use slider_twin::render::{FrameDesc, GpuRequest, Offscreen, RenderOptions, VideoFormat, wgpu};

fn fixture() -> Replay {
    Replay::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/short_run"))
        .expect("the fixture run directory loads")
}

/// The multisampling the references were made with.
fn pinned() -> RenderOptions {
    RenderOptions {
        width: 1280,
        height: 720,
        samples: 4,
        ..RenderOptions::default()
    }
}

fn load_png(path: &Path) -> image::RgbaImage {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgba8()
}

/// The three frames of the short run the references hold, through the replay path
/// `slider-twin render DIR --format png --fps 2 --from 1 --to 7` takes (13 numbered PNGs):
/// frames 0, 3 and 12 (t = 1.0, 2.5, 7.0 s).
fn short_run_frames(off: &mut Offscreen) -> Vec<(&'static str, f64, image::RgbaImage)> {
    let replay = fixture();
    let times = replay.frame_times(2.0, Some(1.0), Some(7.0));
    assert_eq!(times.len(), 13);
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    let n = render_frames(
        &replay,
        off,
        VideoFormat::PngSequence,
        &frames,
        2.0,
        &times,
        |_, _| {},
    )
    .unwrap();
    assert_eq!(n, 13);
    [
        (0, "short_run_1.0s"),
        (3, "short_run_2.5s"),
        (12, "short_run_7.0s"),
    ]
    .into_iter()
    .map(|(k, name)| {
        (
            name,
            times[k],
            load_png(&frames.join(format!("frame_{k:06}.png"))),
        )
    })
    .collect()
}

fn overview_image(off: &mut Offscreen) -> image::RgbaImage {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("overview.png");
    render_overview(&fixture(), off, &path).unwrap();
    load_png(&path)
}

/// Hand-made scene: payload 2 on, a disturbance pushed the error outside b(t), so the
/// circle is red; thrusts T1 and T7 fully open (0.7 N).
fn violated_frame() -> FrameDesc {
    frame_at(118.0, [0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.7, 0.0], true)
}

/// Every golden picture, drawn on `off`.
fn all_goldens(off: &mut Offscreen) -> Vec<(&'static str, image::RgbaImage)> {
    let mut v: Vec<_> = short_run_frames(off)
        .into_iter()
        .map(|(n, _, i)| (n, i))
        .collect();
    v.push(("short_run_overview", overview_image(off)));
    v.push((
        "render_disk_violated",
        off.render_image(&scene(), &violated_frame()).unwrap(),
    ));
    v
}

#[test]
fn golden_frames_of_the_short_run() {
    let replay = fixture();
    assert_eq!(replay.time_range(), (0.0, 7.9));
    // 1.0 s unloaded, large bound, T2-T5 open; 2.5 s the box on, T2 and T4 open; 7.0 s
    // the disk on, T1 and T6-T8 open.
    let frames = short_run_frames(&mut offscreen(pinned()));
    let items: Vec<(&str, &image::RgbaImage)> = frames.iter().map(|(n, _, i)| (*n, i)).collect();
    check_goldens(&items);
}

#[test]
fn golden_overview_of_the_short_run() {
    let replay = fixture();
    // The bound does not converge in 8 s: the steady-state circle only at the end.
    assert!(replay.overview_rho_ss_centres().is_empty());
    let img = overview_image(&mut offscreen(pinned()));
    check_goldens(&[("short_run_overview", &img)]);
}

#[test]
fn golden_disk_bound_violated() {
    let frame = violated_frame();
    assert!(frame.bound_violated);
    let img = offscreen(pinned()).render_image(&scene(), &frame).unwrap();
    check_goldens(&[("render_disk_violated", &img)]);
}

/// How far the goldens drawn on this machine are from the references: GL/llvmpipe (the
/// pinned adapter) twice, each on a new device, and Vulkan/lavapipe, with 4x MSAA. The
/// numbers behind `GOLDEN_PIXEL_TOL`, `GOLDEN_MAX_PIXELS_OVER` and `GOLDEN_MEAN_TOL`
/// (tests/golden/README.md).
#[test]
#[ignore = "measurement: cargo test --test integration render_golden:: -- --ignored --nocapture"]
fn measure_golden_differences() {
    for (label, backend) in [
        ("GL run 1", wgpu::Backends::GL),
        ("GL run 2", wgpu::Backends::GL),
        ("Vulkan", wgpu::Backends::VULKAN),
    ] {
        let mut off = match Offscreen::new(&GpuRequest::software_on(backend), pinned()) {
            Ok(o) => o,
            Err(e) => panic!("{label}: no software adapter: {e}"),
        };
        eprintln!("{label}: adapter {}", off.gpu.adapter);
        for (name, img) in all_goldens(&mut off) {
            let reference = load_png(&golden_dir().join(format!("{name}.png")));
            let d = difference(&reference, &img);
            let over = |t: u8| d.per_pixel.iter().filter(|&&p| p > t).count();
            eprintln!(
                "{label:>9} {name:<22} mean {:.4} max {:3} pixels over 8: {:5} over 16: {:5} over 24: {:5} over 48: {:5}",
                d.mean,
                d.max,
                over(8),
                over(16),
                over(24),
                over(48)
            );
        }
    }
    // What real breaks cost, for comparison: the 2.5 s frame drawn whole, and again with
    // one thing wrong.
    let replay = fixture();
    let mut off = offscreen(pinned());
    let good = replay.frame_at(2.5).unwrap();
    let base = off.render_image(&replay.scene, &good).unwrap();
    let mut cases: Vec<(&str, image::RgbaImage)> = Vec::new();
    let mut f = good.clone();
    f.bound_m *= 0.9;
    cases.push((
        "bound at 0.9 b",
        off.render_image(&replay.scene, &f).unwrap(),
    ));
    let mut f = good.clone();
    f.bound_m *= 0.98;
    cases.push((
        "bound at 0.98 b",
        off.render_image(&replay.scene, &f).unwrap(),
    ));
    let mut f = good.clone();
    f.attached_payloads.clear();
    cases.push((
        "payload missing",
        off.render_image(&replay.scene, &f).unwrap(),
    ));
    let mut f = good.clone();
    f.pose_in_world[0] += 1.0 / 168.0;
    cases.push((
        "Slider 1 px east",
        off.render_image(&replay.scene, &f).unwrap(),
    ));
    let mut f = good.clone();
    f.t_s += 0.01;
    cases.push((
        "HUD time +0.01 s",
        off.render_image(&replay.scene, &f).unwrap(),
    ));
    for (label, layers) in [
        (
            "grid off",
            slider_twin::render::Layers {
                grid: false,
                ..Default::default()
            },
        ),
        (
            "plumes off",
            slider_twin::render::Layers {
                plumes: false,
                ..Default::default()
            },
        ),
        (
            "trail off",
            slider_twin::render::Layers {
                trail: false,
                ..Default::default()
            },
        ),
    ] {
        off.set_options(RenderOptions { layers, ..pinned() })
            .unwrap();
        cases.push((label, off.render_image(&replay.scene, &good).unwrap()));
    }
    off.set_options(pinned()).unwrap();
    for (label, img) in &cases {
        let d = difference(&base, img);
        let over = |t: u8| d.per_pixel.iter().filter(|&&p| p > t).count();
        eprintln!(
            "break {label:<18} mean {:.4} max {:3} pixels over 16: {:5} over 24: {:5}",
            d.mean,
            d.max,
            over(16),
            over(24)
        );
    }
}

// ---------------------------------------------------------------------------------------
// Pixel facts of every golden, from the fixture's log (read here as CSV) and the scene's
// documented geometry and colours; nothing here comes from the references or from the
// renderer's own layout code, so a picture that drifts with its reference still fails.

/// The camera of every golden, from the documented default `Camera::FitTable { margin_px:
/// 24, left_panel_px: 400 }` on a 1280x720 frame and the 4 m x 4 m table: the table gets
/// the height less two margins (672 px for 4 m: 168 px/m) and is centred in the 880 px
/// right of the 400 px panel. Pixel x east, pixel y south, (0, 0) the top-left corner.
const PX_PER_M: f64 = (720.0 - 2.0 * 24.0) / 4.0;
const TABLE_CENTRE_PX: [f64; 2] = [400.0 + (1280.0 - 400.0) / 2.0, 720.0 / 2.0];
const TABLE_HALF_M: f64 = 2.0;
/// The table colour (`Colours::default().table`).
const TABLE_RGB: [u8; 3] = [252, 252, 250];
/// Slider footprint half-size (m), `assets/platform/slider.toml`.
const FOOTPRINT_HALF_M: f64 = 0.2;

fn to_px(p: [f64; 2]) -> [f64; 2] {
    [
        TABLE_CENTRE_PX[0] + p[0] * PX_PER_M,
        TABLE_CENTRE_PX[1] - p[1] * PX_PER_M,
    ]
}

fn rgb_at(img: &image::RgbaImage, p_px: [f64; 2]) -> Option<[u8; 3]> {
    let (x, y) = (p_px[0].floor(), p_px[1].floor());
    if x < 0.0 || y < 0.0 || x >= f64::from(img.width()) || y >= f64::from(img.height()) {
        return None;
    }
    let p = img.get_pixel(x as u32, y as u32).0;
    Some([p[0], p[1], p[2]])
}

fn body_to_world_m(pose: [f64; 3], q: [f64; 2]) -> [f64; 2] {
    let (s, c) = pose[2].sin_cos();
    [pose[0] + c * q[0] - s * q[1], pose[1] + s * q[0] + c * q[1]]
}

fn world_to_body_m(pose: [f64; 3], p: [f64; 2]) -> [f64; 2] {
    let (s, c) = pose[2].sin_cos();
    let (dx, dy) = (p[0] - pose[0], p[1] - pose[1]);
    [c * dx + s * dy, -s * dx + c * dy]
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let l2 = d[0] * d[0] + d[1] * d[1];
    let u = if l2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + u * d[0], a[1] + u * d[1]])
}

/// One row of `log.csv`, the columns the pictures show.
struct Row {
    t_s: f64,
    pose: [f64; 3],
    des: [f64; 3],
    b_x_m: f64,
    thrust_n: [f64; 8],
    mass_kg: f64,
    payloads: Vec<String>,
}

fn fixture_dir() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/short_run")
}

/// The fixture's `log.csv`, read with the csv crate by column name.
fn log_rows() -> Vec<Row> {
    let mut rd = csv::Reader::from_path(fixture_dir().join("log.csv")).unwrap();
    let header = rd.headers().unwrap().clone();
    let col = |name: &str| {
        header
            .iter()
            .position(|c| c == name)
            .unwrap_or_else(|| panic!("log.csv has no column {name}"))
    };
    let idx = |names: &[&str]| names.iter().map(|n| col(n)).collect::<Vec<_>>();
    let pose = idx(&["x_m", "y_m", "theta_rad"]);
    let des = idx(&["x_des_m", "y_des_m", "theta_des_rad"]);
    let thr = idx(&[
        "thr1", "thr2", "thr3", "thr4", "thr5", "thr6", "thr7", "thr8",
    ]);
    let (t, b_x, mass, payloads) = (col("t_s"), col("b_x_m"), col("mass_kg"), col("payloads"));
    rd.records()
        .map(|r| {
            let r = r.unwrap();
            let num = |i: usize| -> f64 { r[i].parse().unwrap() };
            Row {
                t_s: num(t),
                pose: [num(pose[0]), num(pose[1]), num(pose[2])],
                des: [num(des[0]), num(des[1]), num(des[2])],
                b_x_m: num(b_x),
                thrust_n: std::array::from_fn(|l| num(thr[l])),
                mass_kg: num(mass),
                payloads: match &r[payloads] {
                    "none" => Vec::new(),
                    s => s.split('+').map(str::to_string).collect(),
                },
            }
        })
        .collect()
}

#[derive(Clone, Copy, Debug)]
enum Shape {
    Box { size_m: [f64; 2] },
    Disk { radius_m: f64 },
}

/// A payload as it should look: shape and place in the body frame, fill colour.
#[derive(Clone, Debug)]
struct PayloadLook {
    name: String,
    shape: Shape,
    pos_in_body_m: [f64; 2],
    angle_rad: f64,
    fill: [u8; 3],
}

/// Fill of payload k (0-based): the load phase colour k + 1 of the paper's Fig. 11
/// (green [30, 150, 60], red [210, 40, 40]) moved 30 % towards white, as the scene
/// documents (`lighten(colour, 0.3)`).
const PAYLOAD_FILLS: [[u8; 3]; 2] = [[97, 181, 118], [224, 104, 104]];

impl PayloadLook {
    /// How far a body point lies inside the shape (m); negative outside.
    fn inside_m(&self, q_body: [f64; 2]) -> f64 {
        let (s, c) = self.angle_rad.sin_cos();
        let d = [
            q_body[0] - self.pos_in_body_m[0],
            q_body[1] - self.pos_in_body_m[1],
        ];
        let l = [c * d[0] + s * d[1], -s * d[0] + c * d[1]];
        match self.shape {
            Shape::Box { size_m } => {
                (0.5 * size_m[0] - l[0].abs()).min(0.5 * size_m[1] - l[1].abs())
            }
            Shape::Disk { radius_m } => radius_m - l[0].hypot(l[1]),
        }
    }
}

/// The payloads of the fixture's `scenario.toml`, read with the toml crate.
fn fixture_payloads() -> Vec<PayloadLook> {
    let text = std::fs::read_to_string(fixture_dir().join("scenario.toml")).unwrap();
    let v: toml::Value = toml::from_str(&text).unwrap();
    let f = |x: &toml::Value| {
        x.as_float()
            .unwrap_or_else(|| x.as_integer().unwrap() as f64)
    };
    v["payloads"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let shape = &p["shape"];
            PayloadLook {
                name: p["name"].as_str().unwrap().to_string(),
                shape: match shape["kind"].as_str().unwrap() {
                    "box" => Shape::Box {
                        size_m: [f(&shape["size_m"][0]), f(&shape["size_m"][1])],
                    },
                    "disk" => Shape::Disk {
                        radius_m: f(&shape["radius_m"]),
                    },
                    other => panic!("payload shape {other}"),
                },
                pos_in_body_m: [
                    f(&p["position_in_body_m"][0]),
                    f(&p["position_in_body_m"][1]),
                ],
                angle_rad: f(&p["angle_rad"]),
                fill: PAYLOAD_FILLS[k],
            }
        })
        .collect()
}

/// What one golden picture must show.
struct Expect {
    label: String,
    pose: [f64; 3],
    desired: [f64; 2],
    /// Desired heading (rad): the desired pose marker's tick points this way.
    desired_heading: f64,
    bound_m: f64,
    violated: bool,
    /// Thrusters with a plume drawn (the row opens them and plumes are drawn).
    plume: [bool; 8],
    /// Every payload with whether it is attached.
    payloads: Vec<(PayloadLook, bool)>,
    /// Lines drawn on the table (trail, desired path), world points.
    polylines: Vec<Vec<[f64; 2]>>,
}

/// `a (1 - u) + b u`, the heading the short way round.
fn lerp3(a: [f64; 3], b: [f64; 3], u: f64) -> [f64; 3] {
    let mut d = b[2] - a[2];
    while d > std::f64::consts::PI {
        d -= std::f64::consts::TAU;
    }
    while d < -std::f64::consts::PI {
        d += std::f64::consts::TAU;
    }
    [
        a[0] * (1.0 - u) + b[0] * u,
        a[1] * (1.0 - u) + b[1] * u,
        a[2] + d * u,
    ]
}

/// The fixture at `t_s` as the README documents the replay: poses interpolated between
/// the two rows around `t_s`, thrusts, bound and payloads those of the last row at or
/// before `t_s`; the trail the rows so far, the desired path every row's desired position.
fn expect_from_log(label: &str, t_s: f64, plumes_drawn: bool) -> Expect {
    let rows = log_rows();
    let k = rows
        .iter()
        .rposition(|r| r.t_s <= t_s)
        .expect("a row at or before t");
    let r = &rows[k];
    let (pose, des) = match rows.get(k + 1) {
        Some(n) => {
            let u = (t_s - r.t_s) / (n.t_s - r.t_s);
            (lerp3(r.pose, n.pose, u), lerp3(r.des, n.des, u))
        }
        None => (r.pose, r.des),
    };
    let mut trail: Vec<[f64; 2]> = rows[..=k].iter().map(|q| [q.pose[0], q.pose[1]]).collect();
    trail.push([pose[0], pose[1]]);
    let path = rows.iter().map(|q| [q.des[0], q.des[1]]).collect();
    Expect {
        label: format!("{label} (row t = {} s)", r.t_s),
        pose,
        desired: [des[0], des[1]],
        desired_heading: des[2],
        bound_m: r.b_x_m,
        violated: false,
        plume: std::array::from_fn(|l| plumes_drawn && r.thrust_n[l] > 0.0),
        payloads: fixture_payloads()
            .into_iter()
            .map(|p| {
                let on = r.payloads.contains(&p.name);
                (p, on)
            })
            .collect(),
        polylines: vec![trail, path],
    }
}

/// The hand-made violated scene from `render_common`'s own data (its frame and scene are
/// made by the test code, not the renderer).
fn expect_violated() -> Expect {
    let f = violated_frame();
    let s = scene();
    let looks = s.payloads.iter().map(|p| PayloadLook {
        name: p.name.clone(),
        shape: match p.shape {
            slider_twin::render::PayloadShape::Box { size_m } => Shape::Box { size_m },
            slider_twin::render::PayloadShape::Disk { radius_m } => Shape::Disk { radius_m },
        },
        pos_in_body_m: p.pos_in_body_m,
        angle_rad: p.angle_in_body_rad,
        fill: PAYLOAD_FILLS[usize::from(p.colour_index) - 1],
    });
    Expect {
        label: "render_disk_violated".into(),
        pose: f.pose_in_world,
        desired: [f.desired_pose_in_world[0], f.desired_pose_in_world[1]],
        desired_heading: f.desired_pose_in_world[2],
        bound_m: render_common::bound_m(f.t_s),
        violated: true,
        plume: std::array::from_fn(|l| f.thrust_n[l] > 0.0),
        payloads: looks
            .enumerate()
            .map(|(k, p)| (p, f.attached_payloads.contains(&k)))
            .collect(),
        polylines: vec![
            f.trail.iter().map(|p| p.pos_in_world_m).collect(),
            s.desired_path_m.clone(),
        ],
    }
}

/// Thruster l: (force direction, nozzle position) in the body frame (docs/platform.md).
fn thruster(l: usize) -> ([f64; 2], [f64; 2]) {
    render_common::LAYOUT[l]
}

/// What a probe looks for, which decides what else must not be near it.
#[derive(Clone, Copy, PartialEq)]
enum Probe {
    /// Grid lines, lighter than anything else: nothing else may be near, the Slider's
    /// whole footprint included.
    Grid,
    /// The teal bound circle, green-channel ink over 80: inside the footprint only the
    /// translucent body (lighter) is clear, not its edge, nozzles, heading arrow or
    /// attached payloads (the disk's fill is as dark), nor the trail and desired path,
    /// which show through the body.
    TealBound,
    /// The red bound circle, green-channel ink over 170: darker than a payload fill and
    /// than the trail or path seen through the body, so inside the footprint only the
    /// edge, nozzles, arrow and payload outlines count.
    RedBound,
}

/// Whether a world point lies within `margin_px` of something drawn that `probe` could
/// mistake for what it looks for: the Slider, an open plume, the trail, the desired path.
fn near_drawn(e: &Expect, p: [f64; 2], margin_px: f64, probe: Probe) -> bool {
    let m = margin_px / PX_PER_M;
    let line_m = 2.0 / PX_PER_M;
    let q = world_to_body_m(e.pose, p);
    let inside_fp = (FOOTPRINT_HALF_M - q[0].abs()).min(FOOTPRINT_HALF_M - q[1].abs());
    if probe == Probe::Grid {
        if inside_fp > -(m + line_m) {
            return true;
        }
    } else {
        let on_body_part = inside_fp.abs() < m + line_m
            || (0..8).any(|l| {
                let (force, pos) = thruster(l);
                let end = [pos[0] - force[0] * 0.035, pos[1] - force[1] * 0.035];
                dist_to_segment(q, pos, end) < 0.012 + m
            })
            || dist_to_segment(q, [0.0, 0.0], [0.15, 0.0]) < 0.026 + m
            || e.payloads.iter().any(|(look, on)| {
                let d = look.inside_m(q);
                *on && if probe == Probe::RedBound {
                    d.abs() < m + line_m
                } else {
                    d > -(m + line_m)
                }
            });
        if on_body_part {
            return true;
        }
    }
    for l in (0..8).filter(|&l| e.plume[l]) {
        let (force, pos) = thruster(l);
        let tip = [pos[0] - force[0] * 0.37, pos[1] - force[1] * 0.37];
        if dist_to_segment(q, pos, tip) < 0.06 + m {
            return true;
        }
    }
    let under_body = inside_fp > m + line_m;
    if probe == Probe::RedBound && under_body {
        return false;
    }
    e.polylines.iter().any(|line| {
        line.windows(2)
            .any(|w| dist_to_segment(p, w[0], w[1]) < m + line_m)
    })
}

/// Every fact `e` states about `img`; the failures, empty when all hold.
fn pixel_facts(img: &image::RgbaImage, e: &Expect) -> Vec<String> {
    let mut bad = Vec::new();
    let label = &e.label;

    // 1. The bound circle: along rays from the desired position, the circle's ink (how
    // much darker than the table its green channel is) is centred at b * scale. The red
    // circle of a violated bound is darker in green (24) than a payload fill (104 and
    // more), so it is looked for over payloads too, with a higher ink threshold.
    let r_px = e.bound_m * PX_PER_M;
    let (ink_min, probe) = if e.violated {
        (170.0, Probe::RedBound)
    } else {
        (80.0, Probe::TealBound)
    };
    let mut rays = 0;
    let mut worst_px: f64 = 0.0;
    for k in 0..48 {
        let a = std::f64::consts::TAU * k as f64 / 48.0;
        let dir_m = [a.cos(), a.sin()];
        let at_m = |d_px: f64| {
            [
                e.desired[0] + dir_m[0] * d_px / PX_PER_M,
                e.desired[1] + dir_m[1] * d_px / PX_PER_M,
            ]
        };
        // The desired pose marker's tick runs 5-26 px along the desired heading.
        let tick = [e.desired_heading.cos(), e.desired_heading.sin()];
        let off_tick = |d_px: f64| {
            let w = at_m(d_px);
            let d = [
                (w[0] - e.desired[0]) * PX_PER_M,
                (w[1] - e.desired[1]) * PX_PER_M,
            ];
            let along = d[0] * tick[0] + d[1] * tick[1];
            let across = (d[0] * tick[1] - d[1] * tick[0]).abs();
            !(along > 0.0 && along < 30.0 && across < 5.0)
        };
        // The window searched: 8 px either side, less for a small circle so that the
        // 5 px desired marker stays out; it and `pad` px more must be clear of other ink
        // within `margin` px (the red circle's ink is so dark that only a few things are
        // as dark, and a small circle has no room for more).
        let half = 8.0f64.min(r_px - 8.0);
        let (pad, margin) = if probe == Probe::RedBound {
            (1.0, 1.0)
        } else {
            (2.0, 3.0)
        };
        let clear = (0..=(4.0 * (half + pad)) as i32).all(|i| {
            let d = r_px - half - pad + 0.5 * f64::from(i);
            off_tick(d) && !near_drawn(e, at_m(d), margin, probe)
        });
        if !clear {
            continue;
        }
        rays += 1;
        let (mut sw, mut swd, mut darkest) = (0.0, 0.0, (0.0, [0u8; 3]));
        let mut d = r_px - half;
        while d <= r_px + half {
            let px = rgb_at(img, to_px(at_m(d))).unwrap_or(TABLE_RGB);
            let ink = f64::from(TABLE_RGB[1]) - f64::from(px[1]);
            if ink > ink_min {
                sw += ink;
                swd += ink * d;
                if ink > darkest.0 {
                    darkest = (ink, px);
                }
            }
            d += 0.25;
        }
        if sw == 0.0 {
            bad.push(format!(
                "{label}: ray at {:.0} deg: no bound ink within {half:.0} px of b * scale = {r_px:.1} px",
                a.to_degrees()
            ));
            continue;
        }
        let found = swd / sw;
        worst_px = worst_px.max((found - r_px).abs());
        if (found - r_px).abs() > 1.5 {
            bad.push(format!(
                "{label}: ray at {:.0} deg: bound circle at {found:.2} px, b * scale = {r_px:.2} px",
                a.to_degrees()
            ));
        }
        let c = darkest.1.map(i32::from);
        // Red: the dotted steady-state circle crosses it at this small radius, so its
        // darkest pixel may be a blend of the two, still far redder than green or blue.
        let colour_ok = if e.violated {
            c[0] - c[1] > 60 && c[0] - c[2] > 60
        } else {
            c[1] - c[0] > 60 && c[2] - c[0] > 50
        };
        if !colour_ok {
            bad.push(format!(
                "{label}: ray at {:.0} deg: bound colour {:?} is not {}",
                a.to_degrees(),
                darkest.1,
                if e.violated { "red" } else { "teal" }
            ));
        }
    }
    eprintln!(
        "{label}: bound radius {r_px:.2} px checked on {rays} of 48 rays, worst {worst_px:.2} px off"
    );
    if rays < 6 {
        bad.push(format!(
            "{label}: only {rays} clear rays to the bound circle"
        ));
    }

    // 2. Plumes: on the exhaust axis of each nozzle, 0.012-0.03 m beyond the footprint
    // edge (inside even the shortest plume, 30 % of 0.3 m past the 0.035 m nozzle), the
    // plume's orange (red and green both above blue) where the row opens the thruster
    // and nothing orange where it does not.
    let mut oranges = Vec::new();
    for l in 0..8 {
        let (force, pos) = thruster(l);
        let orange = (0..=6)
            .filter_map(|i| {
                let d = 0.072 + 0.003 * f64::from(i);
                let q = [pos[0] - force[0] * d, pos[1] - force[1] * d];
                let c = rgb_at(img, to_px(body_to_world_m(e.pose, q)))?.map(i32::from);
                Some((c[0] - c[2]).min(c[1] - c[2]))
            })
            .max()
            .unwrap_or(0);
        oranges.push(format!(
            "T{}{} {orange}",
            l + 1,
            if e.plume[l] { " open" } else { "" }
        ));
        if e.plume[l] && orange < 12 {
            bad.push(format!(
                "{label}: T{} is open but has no plume (orange {orange})",
                l + 1
            ));
        }
        if !e.plume[l] && orange > 5 {
            bad.push(format!(
                "{label}: T{} is closed but shows a plume (orange {orange})",
                l + 1
            ));
        }
    }

    eprintln!("{label}: plume orange {}", oranges.join(", "));

    // 3. Payloads: inside an attached payload's outline its fill colour; inside a
    // detached one's (away from any attached one) not.
    let nozzles: Vec<[f64; 2]> = (0..8).map(|l| thruster(l).1).collect();
    for (look, attached) in &e.payloads {
        let (mut n, mut hits) = (0, 0);
        for i in -30..=30 {
            for j in -30..=30 {
                let q = [f64::from(i) * 0.01, f64::from(j) * 0.01];
                let clear = look.inside_m(q) >= 0.02
                    && q[0].abs() <= FOOTPRINT_HALF_M - 0.015
                    && q[1].abs() <= FOOTPRINT_HALF_M - 0.015
                    // the heading arrow and the centre mark
                    && !(q[1].abs() < 0.035 && (-0.03..0.17).contains(&q[0]))
                    && nozzles.iter().all(|&z| dist(q, z) > 0.045)
                    && e.payloads
                        .iter()
                        .filter(|(o, on)| *on && o.name != look.name)
                        .all(|(o, _)| o.inside_m(q) < -0.01);
                if !clear {
                    continue;
                }
                let w = body_to_world_m(e.pose, q);
                // the bound circle, the steady-state circle and the desired marker on top
                if (dist(w, e.desired) - e.bound_m).abs() < 6.0 / PX_PER_M
                    || dist(w, e.desired) < 30.0 / PX_PER_M
                {
                    continue;
                }
                let Some(c) = rgb_at(img, to_px(w)) else {
                    continue;
                };
                n += 1;
                if c.iter().zip(look.fill).all(|(a, b)| a.abs_diff(b) <= 12) {
                    hits += 1;
                }
            }
        }
        eprintln!(
            "{label}: {} {}: {hits} of {n} probes have its colour",
            look.name,
            if *attached { "attached" } else { "detached" }
        );
        if *attached && (n < 10 || (hits as f64) < 0.9 * n as f64) {
            bad.push(format!(
                "{label}: {} attached: {hits} of {n} probes have its colour {:?}",
                look.name, look.fill
            ));
        }
        if !*attached && n > 0 && (hits as f64) > 0.05 * n as f64 {
            bad.push(format!(
                "{label}: {} detached: {hits} of {n} probes have its colour {:?}",
                look.name, look.fill
            ));
        }
    }

    // 4. Grid: 1 px lines at whole metres (the major colour), at half metres (the minor
    // one), nothing at quarter metres. A line lies on a pixel boundary, so it is the two
    // pixels either side; darkness = table red minus the lighter one's red.
    let inside_bound = |w: [f64; 2]| dist(w, e.desired) < e.bound_m + 8.0 / PX_PER_M;
    let mut grid_summary = Vec::new();
    for v2 in -7i32..=7 {
        let v = f64::from(v2) * 0.25;
        let kind = match v2.rem_euclid(4) {
            0 => "whole",
            2 => "half",
            _ => "none",
        };
        for vertical in [true, false] {
            let (mut n, mut ok) = (0, 0);
            let mut s = -TABLE_HALF_M + 0.03;
            while s < TABLE_HALF_M - 0.03 {
                let near_crossing = ((s / 0.5).round() * 0.5 - s).abs() < 4.0 / PX_PER_M;
                let w = if vertical { [v, s] } else { [s, v] };
                s += 5.0 / PX_PER_M;
                if near_crossing
                    || near_drawn(e, w, 6.0, Probe::Grid)
                    || inside_bound(w)
                    || dist(w, e.desired) < 30.0 / PX_PER_M
                {
                    continue;
                }
                let p = to_px(w);
                let (a, b) = if vertical {
                    ([p[0] - 0.5, p[1]], [p[0] + 0.5, p[1]])
                } else {
                    ([p[0], p[1] - 0.5], [p[0], p[1] + 0.5])
                };
                let (Some(ca), Some(cb)) = (rgb_at(img, a), rgb_at(img, b)) else {
                    continue;
                };
                let dark = i32::from(TABLE_RGB[0]) - i32::from(ca[0].max(cb[0]));
                n += 1;
                let good = match kind {
                    "whole" => (14..=32).contains(&dark),
                    "half" => (4..=13).contains(&dark),
                    _ => dark <= 2,
                };
                ok += usize::from(good);
            }
            grid_summary.push(format!("{}{v} {ok}/{n}", if vertical { "x" } else { "y" }));
            if n < 20 || (ok as f64) < 0.9 * n as f64 {
                bad.push(format!(
                    "{label}: {} grid line at {} = {v} m ({kind} metre): {ok} of {n} samples as expected",
                    if vertical { "vertical" } else { "horizontal" },
                    if vertical { "x" } else { "y" }
                ));
            }
        }
    }
    eprintln!(
        "{label}: grid lines as expected: {}",
        grid_summary.join(", ")
    );
    bad
}

fn assert_facts(img: &image::RgbaImage, e: &Expect) {
    let bad = pixel_facts(img, e);
    assert!(
        bad.is_empty(),
        "{} pixel facts fail:\n{}",
        bad.len(),
        bad.join("\n")
    );
}

#[test]
fn pixel_facts_of_the_short_run_frames() {
    for (name, t, img) in short_run_frames(&mut offscreen(pinned())) {
        assert_facts(&img, &expect_from_log(name, t, true));
    }
}

#[test]
fn pixel_facts_of_the_overview_and_the_violated_scene() {
    // The overview: the last row, no plumes (the overview draws none).
    let t_end = log_rows().last().unwrap().t_s;
    let img = overview_image(&mut offscreen(pinned()));
    assert_facts(&img, &expect_from_log("short_run_overview", t_end, false));
    let img = offscreen(pinned())
        .render_image(&scene(), &violated_frame())
        .unwrap();
    assert_facts(&img, &expect_violated());
}

#[test]
fn replay_hud_delta_v_matches_metrics_json() {
    // Why: the HUD's delta-V is the replay's own sum over the log; it must be the number
    // the run's metrics.json reports, so a wrong tick length or mass shows.
    let text = std::fs::read_to_string(fixture_dir().join("metrics.json")).unwrap();
    let metrics: serde_json::Value = serde_json::from_str(&text).unwrap();
    let expected_total = metrics["delta_v_mps"].as_f64().unwrap();
    let rows = log_rows();
    let tick_s = 0.1; // the fixture's control period (scenario.toml [timing])
    // Delta-V of each row's own tick: sum of the thrusts times the tick over the mass.
    let own = |r: &Row| r.thrust_n.iter().sum::<f64>() * tick_s / r.mass_kg;
    let total: f64 = rows.iter().map(own).sum();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
    assert!(
        rel(total, expected_total) < 1e-9,
        "the log's own sum {total} against metrics.json {expected_total}"
    );

    let replay = fixture();
    // The total the overview prints.
    assert!(
        rel(replay.delta_v_total(), expected_total) < 1e-9,
        "Replay::delta_v_total {} against metrics.json {expected_total}",
        replay.delta_v_total()
    );
    // The HUD at the last row: everything but that row's own tick, which is still ahead.
    let last = rows.last().unwrap();
    let at_last = replay.delta_v_at(last.t_s);
    let expected_at_last = expected_total - own(last);
    assert!(
        own(last) > 0.0 && rel(at_last, expected_at_last) < 1e-9,
        "HUD delta-V at the last row {at_last} against metrics.json less the last tick \
         {expected_at_last}"
    );
    let hud = replay.frame_at(last.t_s).unwrap().hud_lines;
    let line = format!("delta-V   {expected_at_last:.3} m/s");
    assert!(hud.contains(&line), "HUD {hud:?} has no {line:?}");
    // And at every row the sum of the ticks before it; half-way through a tick, half of
    // that tick more.
    let mut before = 0.0;
    for (k, r) in rows.iter().enumerate() {
        let got = replay.delta_v_at(r.t_s);
        assert!(
            (got - before).abs() <= 1e-9 * before.max(1e-3),
            "HUD delta-V at t = {} s: {got}, the log's sum before it {before}",
            r.t_s
        );
        if let Some(next) = rows.get(k + 1) {
            let mid = 0.5 * (r.t_s + next.t_s);
            let want = before + 0.5 * own(r);
            let got = replay.delta_v_at(mid);
            assert!(
                (got - want).abs() <= 1e-9 * want.max(1e-3),
                "HUD delta-V at t = {mid} s: {got}, the log's sum to then {want}"
            );
        }
        before += own(r);
    }
}
