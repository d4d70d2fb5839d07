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

criterion_group!(benches, bench_render);
criterion_main!(benches);
