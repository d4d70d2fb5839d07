//! A run rendered to video: runs a scenario to a run directory, then renders its log
//! off-screen (wgpu; a software adapter works) to PNG frames, or to an MP4 when ffmpeg
//! is installed and `mp4` is given.
//!
//! `cargo run --example render_video [out_dir] [png|mp4]`

use std::path::PathBuf;

use slider_twin::render::frame::RenderOptions;
use slider_twin::render::offscreen::{GpuRequest, Offscreen};
use slider_twin::render::replay::{Replay, render_frames};
use slider_twin::render::video::{VideoFormat, ffmpeg_available};
use slider_twin::run::run_to_dir;
use slider_twin::scenario::Scenario;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let out = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("slider-render-video"));
    let mp4 = args.next().as_deref() == Some("mp4");
    if mp4 && !ffmpeg_available() {
        anyhow::bail!("ffmpeg is not installed (apt-get install ffmpeg), or ask for png");
    }
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/hold_noload.toml");
    let mut scenario = Scenario::load(&path)?;
    scenario.file.duration_s = 5.0;
    scenario.file.metrics.peak_after_s = 0.0;
    let run_dir = out.join("run");
    run_to_dir(&scenario, &run_dir, |_, _| {})?;

    let replay = Replay::load(&run_dir)?;
    let options = RenderOptions {
        width: 320,
        height: 240,
        ..RenderOptions::default()
    };
    let mut offscreen = Offscreen::new(&GpuRequest::from_env()?, options)?;
    let fps = 10.0;
    let times = replay.frame_times(fps, None, None);
    let (format, target) = if mp4 {
        (VideoFormat::Mp4, out.join("run.mp4"))
    } else {
        (VideoFormat::PngSequence, out.join("frames"))
    };
    let n = render_frames(
        &replay,
        &mut offscreen,
        format,
        &target,
        fps,
        &times,
        |_, _| {},
    )?;
    println!(
        "{n} frames ({}) on {} -> {}",
        if mp4 { "MP4" } else { "PNG" },
        offscreen.gpu.adapter,
        target.display()
    );
    Ok(())
}
