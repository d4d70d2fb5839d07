//! Golden images: three frames (thrusts are T1..T8 in newtons, 0.7 fully open) of the hand-made tracking scene, rendered headless on the
//! GL backend's software adapter (llvmpipe) with 4x MSAA at 1280x720, compared with the
//! references in `tests/golden/` within a tolerance (mean and max per-pixel difference).
//! On failure `<name>-actual.png` and `<name>-diff.png` are written beside the reference;
//! `UPDATE_GOLDEN=1 cargo test --test render_golden` regenerates the references.

mod render_common;

use render_common::{check_golden, frame_at, offscreen, scene};
use slider_twin::render::RenderOptions;

#[test]
fn golden_approach_unloaded() {
    // Converging from the corner: large bound, +X_B and +Y_B thrusters open.
    let frame = frame_at(12.0, [0.0, 0.7, 0.7, 0.7, 0.7, 0.0, 0.0, 0.0], false);
    let img = offscreen(RenderOptions::default())
        .render_image(&scene(), &frame)
        .unwrap();
    check_golden("render_approach", &img);
}

#[test]
fn golden_tracking_with_box() {
    // Payload 1 on, inside the bound, a torque pair firing at 0.35 N (half open).
    let frame = frame_at(62.0, [0.0, 0.35, 0.0, 0.0, 0.0, 0.35, 0.0, 0.0], false);
    let img = offscreen(RenderOptions::default())
        .render_image(&scene(), &frame)
        .unwrap();
    check_golden("render_box", &img);
}

#[test]
fn golden_disk_bound_violated() {
    // Payload 2 on, a disturbance pushed the error outside b(t): the circle is red.
    let frame = frame_at(118.0, [0.7, 0.0, 0.0, 0.0, 0.0, 0.0, 0.7, 0.0], true);
    assert!(frame.bound_violated);
    let img = offscreen(RenderOptions::default())
        .render_image(&scene(), &frame)
        .unwrap();
    check_golden("render_disk_violated", &img);
}
