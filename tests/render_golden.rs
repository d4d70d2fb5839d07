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
//! To accept a deliberate change of the pictures, regenerate the references with
//! `UPDATE_GOLDEN=1 cargo test --test render_golden` (which then fails: it compared
//! nothing), look at them, and run the test again without the variable.

mod render_common;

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
#[ignore = "measurement: cargo test --test render_golden -- --ignored --nocapture"]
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
