//! Render speed (criterion) at 1280x720 with 4x MSAA on the adapter the environment picks
//! (set WGPU_BACKEND=gl or vulkan to pin one): one frame rendered and read back, the same
//! plus PNG encoding, plus APNG encoding, and plus the pipe into ffmpeg's H.264 encoder.
//! Frames come from a real 180 s tracking run, late in it (longest trail).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};

use slider_twin::render::frame::RenderOptions;
use slider_twin::render::offscreen::{GpuRequest, Offscreen};
use slider_twin::render::replay::Replay;
use slider_twin::render::video::{ApngWriter, FrameSink, Mp4Writer, ffmpeg_available, write_png};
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
    let frames: Vec<_> = (0..30)
        .map(|i| replay.frame_at(150.0 + i as f64 / 30.0).unwrap())
        .collect();
    let mut buf = Vec::new();
    let mut k = 0;
    let mut g = c.benchmark_group("render_1280x720_msaa4");
    g.sample_size(30);
    g.bench_function("frame_render_readback", |b| {
        b.iter(|| {
            k = (k + 1) % frames.len();
            off.render_rgba(&replay.scene, &frames[k], &mut buf)
                .unwrap();
            black_box(buf.len())
        })
    });
    let png_path = tmp.path().join("f.png");
    g.bench_function("frame_to_png", |b| {
        b.iter(|| {
            k = (k + 1) % frames.len();
            off.render_rgba(&replay.scene, &frames[k], &mut buf)
                .unwrap();
            write_png(&png_path, 1280, 720, &buf).unwrap();
        })
    });
    let mut apng =
        ApngWriter::create(&tmp.path().join("a.apng"), 1280, 720, 30.0, u32::MAX / 2).unwrap();
    g.bench_function("frame_to_apng", |b| {
        b.iter(|| {
            k = (k + 1) % frames.len();
            off.render_rgba(&replay.scene, &frames[k], &mut buf)
                .unwrap();
            apng.write(&buf).unwrap();
        })
    });
    if ffmpeg_available() {
        let mut mp4: Box<dyn FrameSink> =
            Box::new(Mp4Writer::create(&tmp.path().join("m.mp4"), 1280, 720, 30.0).unwrap());
        g.bench_function("frame_to_mp4", |b| {
            b.iter(|| {
                k = (k + 1) % frames.len();
                off.render_rgba(&replay.scene, &frames[k], &mut buf)
                    .unwrap();
                mp4.write_frame(&buf).unwrap();
            })
        });
        let _ = mp4.finish();
    } else {
        eprintln!("ffmpeg not on PATH: frame_to_mp4 not measured");
    }
    g.finish();
}

criterion_group!(benches, bench_render);
criterion_main!(benches);
