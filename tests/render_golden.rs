//! Golden images, compared with the references in `tests/golden/` within a tolerance
//! (mean and max per-pixel difference, `render_common::check_golden`); on failure
//! `<name>-actual.png` and `<name>-diff.png` are written beside the reference.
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
//! `UPDATE_GOLDEN=1 cargo test --test render_golden` and look at them before committing.

mod render_common;

use std::path::Path;

use render_common::{check_golden, frame_at, offscreen, scene};
use slider_twin::render::replay::{Replay, render_frames, render_overview};
use slider_twin::render::{RenderOptions, VideoFormat};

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

#[test]
fn golden_frames_of_the_short_run() {
    let replay = fixture();
    assert_eq!(replay.time_range(), (0.0, 7.9));
    // As `slider-twin render DIR --format png --fps 2 --from 1 --to 7` would: 13 frames.
    let times = replay.frame_times(2.0, Some(1.0), Some(7.0));
    assert_eq!(times.len(), 13);
    let dir = tempfile::tempdir().unwrap();
    let frames = dir.path().join("frames");
    let n = render_frames(
        &replay,
        &mut offscreen(pinned()),
        VideoFormat::PngSequence,
        &frames,
        2.0,
        &times,
        |_, _| {},
    )
    .unwrap();
    assert_eq!(n, 13);
    // 1.0 s unloaded, large bound, T2-T5 open; 2.5 s the box on, T2 and T4 open; 7.0 s
    // the disk on, T1 and T6-T8 open.
    for (k, name) in [
        (0, "short_run_1.0s"),
        (3, "short_run_2.5s"),
        (12, "short_run_7.0s"),
    ] {
        check_golden(name, &load_png(&frames.join(format!("frame_{k:06}.png"))));
    }
}

#[test]
fn golden_overview_of_the_short_run() {
    let replay = fixture();
    // The bound does not converge in 8 s: the steady-state circle only at the end.
    assert!(replay.overview_rho_ss_centres().is_empty());
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("overview.png");
    render_overview(&replay, &mut offscreen(pinned()), &path).unwrap();
    check_golden("short_run_overview", &load_png(&path));
}

#[test]
fn golden_disk_bound_violated() {
    // Hand-made scene: payload 2 on, a disturbance pushed the error outside b(t), so the
    // circle is red; thrusts T1 and T7 fully open (0.7 N).
    let frame = frame_at(118.0, [0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.7, 0.0], true);
    assert!(frame.bound_violated);
    let img = offscreen(pinned()).render_image(&scene(), &frame).unwrap();
    check_golden("render_disk_violated", &img);
}
