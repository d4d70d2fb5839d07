//! The static cache of the off-screen target (`crates/slider-render/src/layered.rs`): frames drawn over
//! the cached picture of their static parts match frames drawn whole (within a small
//! tolerance with 4x MSAA, exactly without), the static picture is drawn once per view,
//! only the changing part of the frame is multisampled, and the legend stays on top when
//! the Slider passes under it. GL backend, software adapter (llvmpipe), as the goldens.

use crate::render_common;

use render_common::{difference, frame_at, offscreen, scene};
use slider_twin::render::{Camera, Layers, RenderOptions};

/// Renders `frame` with the cache off and on; returns (whole, cached).
fn both(
    opts: RenderOptions,
    scene: &slider_twin::render::SceneStatic,
    frame: &slider_twin::render::FrameDesc,
) -> (image::RgbaImage, image::RgbaImage) {
    let mut o = offscreen(opts);
    let gpu = o.gpu.clone();
    o.target.set_static_cache(&gpu, false).unwrap();
    let whole = o.render_image(scene, frame).unwrap();
    o.target.set_static_cache(&gpu, true).unwrap();
    let cached = o.render_image(scene, frame).unwrap();
    (whole, cached)
}

#[test]
fn cached_frames_match_frames_drawn_whole() {
    let scene = scene();
    for (t, push) in [(3.0, false), (45.0, false), (118.0, true)] {
        let f = frame_at(t, [0.7, 0.0, 0.35, 0.0, 0.0, 0.7, 0.0, 0.2], push);
        let (whole, cached) = both(RenderOptions::default(), &scene, &f);
        let d = difference(&whole, &cached);
        eprintln!(
            "t = {t}: mean {:.4}, max {}, {} pixels over 16",
            d.mean, d.max, d.over_16
        );
        // Only where an edge of the static picture and one of the changing part share
        // a pixel do they differ.
        assert!(d.mean < 0.05, "t = {t}: mean difference {:.4}", d.mean);
        assert!(
            d.over_16 < 400,
            "t = {t}: {} pixels differ by > 16",
            d.over_16
        );
        let (whole, cached) = both(
            RenderOptions {
                samples: 1,
                ..RenderOptions::default()
            },
            &scene,
            &f,
        );
        assert!(
            whole.as_raw() == cached.as_raw(),
            "t = {t}: without MSAA the cached frame is the whole frame"
        );
    }
}

#[test]
fn the_static_picture_is_drawn_once_per_view_and_only_the_changing_part_is_multisampled() {
    let scene = scene();
    let mut o = offscreen(RenderOptions::default());
    let gpu = o.gpu.clone();
    // A fresh cache for this test.
    o.target.set_static_cache(&gpu, false).unwrap();
    o.target.set_static_cache(&gpu, true).unwrap();
    let mut buf = Vec::new();
    for k in 0..10 {
        let f = frame_at(60.0 + k as f64 * 0.1, [0.0; 8], false);
        o.render_rgba(&scene, &f, &mut buf).unwrap();
    }
    let stats = o.target.static_cache_stats().unwrap();
    assert_eq!(stats.static_draws, 1);
    let [_, _, w, h] = stats.multisampled_part_px.expect("the Slider is in view");
    let share = f64::from(w * h) / (1280.0 * 720.0);
    eprintln!(
        "multisampled part {w}x{h} px ({:.1} % of the frame), {} tiles",
        100.0 * share,
        stats.changing_tiles.count()
    );
    assert!(share < 0.3, "{w}x{h}");

    // New options or a new scene draw it again; the same ones do not.
    let f = frame_at(61.0, [0.0; 8], false);
    let no_grid = RenderOptions {
        layers: Layers {
            grid: false,
            ..Layers::default()
        },
        ..RenderOptions::default()
    };
    o.set_options(no_grid).unwrap();
    o.render_rgba(&scene, &f, &mut buf).unwrap();
    o.render_rgba(&scene, &f, &mut buf).unwrap();
    assert_eq!(o.target.static_cache_stats().unwrap().static_draws, 2);
    let mut other = scene.clone();
    other.rho_ss_m = 0.1;
    o.render_rgba(&other, &f, &mut buf).unwrap();
    assert_eq!(o.target.static_cache_stats().unwrap().static_draws, 3);

    // A camera that follows the Slider draws whole frames and leaves the cache alone.
    o.set_options(RenderOptions {
        camera: Camera::Follow {
            metres_per_px: 0.004,
        },
        ..RenderOptions::default()
    })
    .unwrap();
    o.render_rgba(&other, &f, &mut buf).unwrap();
    assert_eq!(o.target.static_cache_stats().unwrap().static_draws, 3);
}

#[test]
fn the_legend_stays_on_top_of_a_slider_under_it() {
    // A fixed camera that puts the Slider (at t = 118 s, near (-0.3, -1.0)) under the
    // legend panel bottom-left.
    let scene = scene();
    let f = frame_at(118.0, [0.7; 8], false);
    let opts = RenderOptions {
        camera: Camera::Fixed {
            centre_in_world_m: [f.pose_in_world[0] + 1.8, f.pose_in_world[1] + 0.6],
            metres_per_px: 0.004,
        },
        ..RenderOptions::default()
    };
    let (whole, cached) = both(opts, &scene, &f);
    let d = difference(&whole, &cached);
    eprintln!(
        "Slider under the legend: mean {:.4}, max {}, {} pixels over 16",
        d.mean, d.max, d.over_16
    );
    assert!(d.mean < 0.05 && d.over_16 < 400, "mean {:.4}", d.mean);
    // The Slider's centre is under the panel, and the panel's inside is the same as
    // with the Slider elsewhere.
    let v = slider_twin::render::View::new(
        &opts.camera,
        &scene,
        [f.pose_in_world[0], f.pose_in_world[1]],
        1280,
        720,
    );
    let [x, y] = v.world_to_px([f.pose_in_world[0], f.pose_in_world[1]]);
    assert!(
        (30.0..370.0).contains(&x) && (460.0..650.0).contains(&y),
        "({x}, {y})"
    );
    let mut away = f.clone();
    away.pose_in_world[0] += 1.5;
    let (_, clear) = both(opts, &scene, &away);
    // (the legend box spans x 16-290, y 447-661 at the default text scale)
    for y in 460..650 {
        for x in 30..280 {
            let (a, b) = (cached.get_pixel(x, y), clear.get_pixel(x, y));
            assert!(
                (0..3).all(|c| a[c].abs_diff(b[c]) <= 2),
                "({x}, {y}): {a:?} with the Slider under the legend, {b:?} without"
            );
        }
    }
}

#[test]
fn a_frame_leaves_nothing_behind_in_the_next() {
    // Frames whose changing parts lie in different places and have different sizes (a
    // large bound early, the Slider elsewhere later, a longer and a shorter HUD): each
    // one drawn after the others is the same as drawn first.
    let scene = scene();
    let mut long_hud = frame_at(40.0, [0.7; 8], false);
    long_hud
        .hud_lines
        .extend((0..8).map(|k| format!("a longer line of the HUD, number {k}")));
    let mut no_hud = frame_at(80.0, [0.0; 8], false);
    no_hud.hud_lines.clear();
    let frames = [
        frame_at(3.0, [0.7, 0.0, 0.7, 0.0, 0.0, 0.0, 0.0, 0.0], false),
        long_hud,
        frame_at(118.0, [0.0, 0.0, 0.0, 0.0, 0.7, 0.0, 0.0, 0.7], true),
        no_hud,
        frame_at(3.0, [0.0; 8], false),
    ];
    let mut o = offscreen(RenderOptions::default());
    let gpu = o.gpu.clone();
    let fresh = |o: &mut slider_twin::render::Offscreen, f| {
        o.target.set_static_cache(&gpu, false).unwrap();
        o.target.set_static_cache(&gpu, true).unwrap();
        o.render_image(&scene, f).unwrap()
    };
    let firsts: Vec<_> = frames.iter().map(|f| fresh(&mut o, f)).collect();
    let mut buf = Vec::new();
    o.target.set_static_cache(&gpu, false).unwrap();
    o.target.set_static_cache(&gpu, true).unwrap();
    for round in 0..2 {
        for (k, f) in frames.iter().enumerate() {
            o.render_rgba(&scene, f, &mut buf).unwrap();
            assert!(
                buf == *firsts[k].as_raw(),
                "round {round}: frame {k} differs from the same frame drawn first"
            );
        }
    }
    assert_eq!(o.target.static_cache_stats().unwrap().static_draws, 1);
}
