//! Render speed (criterion): the cost of one 1280x720 frame with 4x MSAA on the adapter
//! the environment picks (the CLI's choice; set WGPU_BACKEND=gl or vulkan to pin one).
//! Frames come from a real 180 s tracking run, late in it (longest trail), in order at
//! 30 fps, as `slider-twin render` draws them.
//!
//! - `frame_render_readback`: one frame drawn and read back, waiting for it (static cache
//!   on, the default); `..._whole` the same with every frame drawn and resolved whole.
//! - `frame_render_readback_pipelined`: drawing frame N+1 while frame N is read back, as
//!   the CLI does (time per frame).
//! - `frame_to_png`, `frame_to_apng`: plus PNG or APNG encoding on this thread.
//! - `frame_to_mp4`: the CLI's whole path per frame: pipelined readback into a
//!   `BackgroundSink` feeding ffmpeg's H.264 encoder (needs ffmpeg on PATH).
//!
//! - `scopes_render_readback_pipelined`, `scopes_to_mp4`: the same two for the
//!   `scene+scopes` layout (`PanelRenderer`: the scene panel at 720x720 with its cache,
//!   egui's scopes over the whole 180 s run with the cursor, egui-wgpu, readback).
//!
//! - `viewer_window_1280x720`: the window viewer itself (`slider-twin view`, this
//!   build's binary) in the `scene+scopes` layout under Xvfb, playing the same run at
//!   speed 25 for 6 s (0 to 150 s), `--no-vsync` and with vsync: each criterion sample is one
//!   viewer session, its time per frame the mean interval its `--fps-report` measured
//!   (which the bench feeds to criterion through `iter_custom`), and the bench prints the
//!   frames per second of every session. Needs Xvfb (`apt-get install xvfb`): without it
//!   the bench panics saying so (through `tests/system_tools`).
//!
//! `cargo bench --bench render`; per-frame times, so frames per second is 1 / time.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};

use slider_twin::render::frame::{FrameDesc, RenderOptions};
use slider_twin::render::offscreen::{GpuRequest, Offscreen};
use slider_twin::render::panels::PanelRenderer;
use slider_twin::render::replay::Replay;
use slider_twin::render::video::{
    ApngWriter, BackgroundSink, FrameSink, Mp4Writer, ffmpeg_available, write_png,
};
use slider_twin::scenario::Scenario;

#[path = "../tests/system_tools/mod.rs"]
mod system_tools;
use system_tools::Xvfb;

fn bench_render(c: &mut Criterion) {
    let tmp = tempfile::tempdir().unwrap();
    let s = Scenario::load(Path::new("assets/scenarios/tracking.toml")).unwrap();
    let run_dir = tmp.path().join("run");
    slider_twin::run::run_to_dir(&s, &run_dir, |_, _| {}).unwrap();
    let replay = Replay::load(&run_dir).unwrap();
    let mut off =
        Offscreen::new(&GpuRequest::from_env().unwrap(), RenderOptions::default()).unwrap();
    eprintln!("adapter: {}", off.gpu.adapter);
    let frames: Vec<FrameDesc> = (0..300)
        .map(|i| replay.frame_at(150.0 + i as f64 / 30.0).unwrap())
        .collect();
    let mut buf = Vec::new();
    let n = frames.len();
    let mut k = 0;
    let mut next = move || {
        k = (k + 1) % n;
        k
    };
    let mut g = c.benchmark_group("render_1280x720_msaa4");
    g.sample_size(30);
    g.bench_function("frame_render_readback", |b| {
        b.iter(|| {
            off.render_rgba(&replay.scene, &frames[next()], &mut buf)
                .unwrap();
            black_box(buf.len())
        })
    });
    let gpu = off.gpu.clone();
    off.target.set_static_cache(&gpu, false).unwrap();
    g.bench_function("frame_render_readback_whole", |b| {
        b.iter(|| {
            off.render_rgba(&replay.scene, &frames[next()], &mut buf)
                .unwrap();
            black_box(buf.len())
        })
    });
    off.target.set_static_cache(&gpu, true).unwrap();
    g.bench_function("frame_render_readback_pipelined", |b| {
        b.iter(|| {
            off.render_rgba_pipelined(&replay.scene, &frames[next()], &mut buf)
                .unwrap();
            black_box(buf.len())
        })
    });
    off.finish_pipeline(&mut buf).unwrap();
    let png_path = tmp.path().join("f.png");
    g.bench_function("frame_to_png", |b| {
        b.iter(|| {
            off.render_rgba(&replay.scene, &frames[next()], &mut buf)
                .unwrap();
            write_png(&png_path, 1280, 720, &buf).unwrap();
        })
    });
    let mut apng =
        ApngWriter::create(&tmp.path().join("a.apng"), 1280, 720, 30.0, u32::MAX / 2).unwrap();
    g.bench_function("frame_to_apng", |b| {
        b.iter(|| {
            off.render_rgba(&replay.scene, &frames[next()], &mut buf)
                .unwrap();
            apng.write(&buf).unwrap();
        })
    });
    if ffmpeg_available() {
        let mp4 = Mp4Writer::create(&tmp.path().join("m.mp4"), 1280, 720, 30.0).unwrap();
        let mut sink: Box<dyn FrameSink> = Box::new(BackgroundSink::new(Box::new(mp4), 3));
        g.bench_function("frame_to_mp4", |b| {
            b.iter(|| {
                if off
                    .render_rgba_pipelined(&replay.scene, &frames[next()], &mut buf)
                    .unwrap()
                {
                    sink.write_frame(&buf).unwrap();
                }
            })
        });
        if off.finish_pipeline(&mut buf).unwrap() {
            sink.write_frame(&buf).unwrap();
        }
        let _ = sink.finish();
    } else {
        eprintln!("ffmpeg not on PATH: frame_to_mp4 not measured");
    }
    g.finish();

    let mut g = c.benchmark_group("scopes_1280x720_msaa4");
    g.sample_size(30);
    let opts = RenderOptions::default();
    let replays = [&replay];
    let mut panels = PanelRenderer::new(&gpu, &opts, &replays).unwrap();
    let times: Vec<f64> = (0..300).map(|i| 150.0 + i as f64 / 30.0).collect();
    let mut i = 0;
    let mut next_t = move || {
        i = (i + 1) % times.len();
        times[i]
    };
    g.bench_function("scopes_render_readback_pipelined", |b| {
        b.iter(|| {
            panels
                .render_rgba_pipelined(&gpu, &replays, next_t(), &mut buf)
                .unwrap();
            black_box(buf.len())
        })
    });
    panels.finish_pipeline(&gpu, &mut buf).unwrap();
    if ffmpeg_available() {
        let mp4 = Mp4Writer::create(&tmp.path().join("s.mp4"), 1280, 720, 30.0).unwrap();
        let mut sink: Box<dyn FrameSink> = Box::new(BackgroundSink::new(Box::new(mp4), 3));
        g.bench_function("scopes_to_mp4", |b| {
            b.iter(|| {
                if panels
                    .render_rgba_pipelined(&gpu, &replays, next_t(), &mut buf)
                    .unwrap()
                {
                    sink.write_frame(&buf).unwrap();
                }
            })
        });
        if panels.finish_pipeline(&gpu, &mut buf).unwrap() {
            sink.write_frame(&buf).unwrap();
        }
        let _ = sink.finish();
    }
    g.finish();
}

/// One viewer session of `run_dir` on `x`: (frame intervals measured, mean interval s,
/// median interval ms).
fn viewer_session(x: &Xvfb, run_dir: &Path, vsync: bool) -> (usize, f64, f64) {
    let runtime = std::env::temp_dir().join("slider-twin-xdg");
    std::fs::create_dir_all(&runtime).unwrap();
    let mut args = vec![
        "view",
        run_dir.to_str().unwrap(),
        "--speed",
        "25",
        "--fps-report",
        "--script",
        "at 6 quit",
    ];
    if !vsync {
        args.push("--no-vsync");
    }
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slider-twin"))
        .args(&args)
        .env("DISPLAY", &x.display)
        .env_remove("WAYLAND_DISPLAY")
        .env("WINIT_X11_SCALE_FACTOR", "1")
        .env("XDG_RUNTIME_DIR", &runtime)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "viewer failed: {stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // fps: F frames/s mean over N frame intervals ...
    let line = stdout
        .lines()
        .find(|l| l.starts_with("fps: "))
        .unwrap_or_else(|| panic!("no fps line in {stdout}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    let fps: f64 = words[1].parse().unwrap();
    let n: usize = words[5].parse().unwrap();
    let median_ms: f64 = words[words.iter().position(|w| *w == "median").unwrap() + 1]
        .parse()
        .unwrap();
    (n, 1.0 / fps, median_ms)
}

fn bench_viewer(c: &mut Criterion) {
    let mut g = c.benchmark_group("viewer_window_1280x720");
    g.sample_size(10);
    g.warm_up_time(std::time::Duration::from_millis(1));
    let mut setup: Option<(tempfile::TempDir, Xvfb)> = None;
    for vsync in [false, true] {
        let name = if vsync {
            "scene_scopes_vsync"
        } else {
            "scene_scopes_no_vsync"
        };
        let mut fps = Vec::new();
        g.bench_function(name, |b| {
            let (tmp, x) = setup.get_or_insert_with(|| {
                let tmp = tempfile::tempdir().unwrap();
                let s = Scenario::load(Path::new("assets/scenarios/tracking.toml")).unwrap();
                slider_twin::run::run_to_dir(&s, &tmp.path().join("run"), |_, _| {}).unwrap();
                let x = Xvfb::start("viewer_window_1280x720").expect(
                    "viewer_window_1280x720 needs Xvfb: SLIDER_TWIN_ALLOW_MISSING_TOOLS does not \
                     apply to a benchmark",
                );
                (tmp, x)
            });
            let run_dir = tmp.path().join("run");
            b.iter_custom(|iters| {
                let (frames, interval_s, median_ms) = viewer_session(x, &run_dir, vsync);
                fps.push((frames, 1.0 / interval_s, median_ms));
                std::time::Duration::from_secs_f64(interval_s * iters as f64)
            })
        });
        if !fps.is_empty() {
            let mut v: Vec<f64> = fps.iter().map(|f| f.1).collect();
            v.sort_by(f64::total_cmp);
            let mut m: Vec<f64> = fps.iter().map(|f| f.2).collect();
            m.sort_by(f64::total_cmp);
            println!(
                "viewer scene+scopes 1280x720 {name}: {} sessions of {}-{} frame intervals; \
                 mean frames/s per session: median {:.1}, range {:.1}-{:.1}; \
                 median frame interval per session: median {:.1} ms, range {:.1}-{:.1} ms",
                v.len(),
                fps.iter().map(|f| f.0).min().unwrap(),
                fps.iter().map(|f| f.0).max().unwrap(),
                v[v.len() / 2],
                v[0],
                v[v.len() - 1],
                m[m.len() / 2],
                m[0],
                m[m.len() - 1]
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench_render, bench_viewer);
criterion_main!(benches);
