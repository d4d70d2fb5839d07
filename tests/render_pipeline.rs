//! Pipelined readback (used for videos) gives the same bytes, in the same order, as
//! rendering each frame synchronously.

use std::path::Path;

use slider_twin::render::frame::RenderOptions;
use slider_twin::render::offscreen::{GpuRequest, Offscreen};
use slider_twin::render::replay::Replay;

#[test]
fn pipelined_frames_equal_synchronous_frames() {
    let tmp = tempfile::tempdir().unwrap();
    let mut s =
        slider_twin::scenario::Scenario::load(Path::new("assets/scenarios/tracking.toml")).unwrap();
    s.file.duration_s = 3.0;
    s.file.metrics.peak_after_s = 1.0;
    slider_twin::run::run_to_dir(&s, tmp.path(), |_, _| {}).unwrap();
    let replay = Replay::load(tmp.path()).unwrap();
    let opts = RenderOptions {
        width: 320,
        height: 200,
        ..RenderOptions::default()
    };
    let mut off = Offscreen::new(&GpuRequest::software_on(wgpu::Backends::GL), opts).unwrap();
    let times = replay.frame_times(4.0, None, None);
    assert_eq!(times.len(), 12);
    let mut sync = Vec::new();
    for t in &times {
        sync.push(
            off.render_image(&replay.scene, &replay.frame_at(*t).unwrap())
                .unwrap()
                .into_raw(),
        );
    }
    let mut piped = Vec::new();
    let mut buf = Vec::new();
    for t in &times {
        if off
            .render_rgba_pipelined(&replay.scene, &replay.frame_at(*t).unwrap(), &mut buf)
            .unwrap()
        {
            piped.push(buf.clone());
        }
    }
    assert_eq!(piped.len(), times.len() - 1, "one frame late");
    assert!(off.finish_pipeline(&mut buf).unwrap());
    piped.push(buf.clone());
    assert!(
        !off.finish_pipeline(&mut buf).unwrap(),
        "nothing left in flight"
    );
    assert_ne!(sync[0], sync[11], "frames differ over time");
    for (k, (a, b)) in sync.iter().zip(&piped).enumerate() {
        assert!(
            a == b,
            "frame {k} differs between synchronous and pipelined readback"
        );
    }
}
