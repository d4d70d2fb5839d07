//! The video paths: numbered PNG files, an animated PNG (frame count, size and delay read
//! back with the png crate), an MP4 (frame count and size through ffprobe; a missing ffmpeg
//! or ffprobe fails the test, see `system_tools`), and the error when ffmpeg is not on PATH.
//!
//! `measure_fps` (ignored) prints frames per second at 1280x720 with 4x MSAA:
//! `cargo test --release --test integration -- --ignored --nocapture measure_fps`.

use crate::render_common;
use crate::system_tools;

use render_common::{frame_at, offscreen, scene};
use slider_twin::render::{
    ApngWriter, BackgroundSink, FrameSink, Mp4Writer, PngSequence, RenderOptions, VideoError,
    VideoFormat, open_sink,
};
use std::io::BufReader;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

const W: u32 = 320;
const H: u32 = 180;

fn small() -> RenderOptions {
    RenderOptions {
        width: W,
        height: H,
        ..RenderOptions::default()
    }
}

/// Thrusts that change from frame to frame so the frames differ.
fn thrust(k: usize) -> [f64; 8] {
    let mut t = [0.0; 8];
    t[k % 8] = 0.7;
    t[(k + 3) % 8] = 0.35;
    t
}

/// Renders `n` frames at 10 fps of simulated time starting at `t0_s` into `write`.
fn render_frames(n: usize, t0_s: f64, opts: RenderOptions, mut write: impl FnMut(&[u8])) {
    let scene = scene();
    let mut o = offscreen(opts);
    let mut buf = Vec::new();
    for k in 0..n {
        let f = frame_at(t0_s + k as f64 * 0.1, thrust(k), k % 5 == 0);
        o.render_rgba(&scene, &f, &mut buf).unwrap();
        write(&buf);
    }
}

#[test]
fn png_sequence_writes_numbered_frames() {
    let dir = tempfile::tempdir().unwrap();
    let mut seq = PngSequence::new(dir.path(), "frame", W, H).unwrap();
    render_frames(3, 45.0, small(), |rgba| {
        seq.write(rgba).unwrap();
    });
    assert_eq!(seq.frames_written(), 3);
    for k in 0..3 {
        let path = dir.path().join(format!("frame_{k:06}.png"));
        let img = image::open(&path).unwrap();
        assert_eq!((img.width(), img.height()), (W, H), "{}", path.display());
    }
    assert!(!dir.path().join("frame_000003.png").exists());
}

#[test]
fn apng_has_the_frame_count_size_and_delay() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.png");
    let n = 12;
    let mut apng = ApngWriter::create(&path, W, H, 25.0, n).unwrap();
    render_frames(n as usize, 45.0, small(), |rgba| apng.write(rgba).unwrap());
    assert_eq!(apng.finish().unwrap(), n);

    let decoder = png::Decoder::new(BufReader::new(std::fs::File::open(&path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let info = reader.info();
    assert_eq!((info.width, info.height), (W, H));
    let actl = info.animation_control.expect("animated PNG");
    assert_eq!(actl.num_frames, n);
    assert_eq!(actl.num_plays, 0, "loops forever");
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let mut frames = 0;
    let mut previous: Option<Vec<u8>> = None;
    while frames < n + 1 {
        match reader.next_frame(&mut buf) {
            Ok(out) => {
                assert_eq!((out.width, out.height), (W, H));
                let fc = reader.info().frame_control.expect("fcTL per frame");
                assert_eq!((fc.delay_num, fc.delay_den), (1, 25));
                if let Some(p) = &previous {
                    assert_ne!(p, &buf, "frame {frames} repeats the previous one");
                }
                previous = Some(buf.clone());
                frames += 1;
            }
            Err(_) => break,
        }
    }
    assert_eq!(frames, n, "decoded frames");
}

#[test]
fn apng_refuses_a_wrong_frame_count() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("short.png");
    let mut apng = ApngWriter::create(&path, 4, 2, 30.0, 2).unwrap();
    apng.write(&[0; 32]).unwrap();
    assert!(matches!(
        apng.write(&[0; 31]),
        Err(VideoError::FrameSize {
            expected: 32,
            got: 31,
            ..
        })
    ));
    match apng.finish() {
        Err(VideoError::FrameCount {
            expected: 2,
            got: 1,
            ..
        }) => {}
        other => panic!("expected a frame count error, got {other:?}"),
    }
}

/// `(frames, width, height)` of the first video stream, counted by decoding.
fn ffprobe(path: &Path) -> (u32, u32, u32) {
    let out = Command::new("ffprobe")
        .args(["-v", "error", "-select_streams", "v:0", "-count_frames"])
        .args([
            "-show_entries",
            "stream=nb_read_frames,width,height,codec_name",
        ])
        .args(["-of", "default=noprint_wrappers=1"])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let get = |key: &str| -> String {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{key}=")))
            .unwrap_or_else(|| panic!("{key} missing in ffprobe output: {text}"))
            .to_string()
    };
    assert_eq!(get("codec_name"), "h264");
    (
        get("nb_read_frames").parse().unwrap(),
        get("width").parse().unwrap(),
        get("height").parse().unwrap(),
    )
}

#[test]
fn mp4_has_the_frame_count_and_size() {
    if !system_tools::require("mp4_has_the_frame_count_and_size", &["ffmpeg", "ffprobe"]) {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("run.mp4");
    let n = 20;
    let mut mp4 = Mp4Writer::create(&path, W, H, 30.0).unwrap();
    render_frames(n, 100.0, small(), |rgba| mp4.write(rgba).unwrap());
    assert_eq!(mp4.finish().unwrap(), n as u32);
    assert_eq!(ffprobe(&path), (n as u32, W, H));
}

#[test]
fn a_missing_tool_fails_naming_it_and_only_the_variable_skips() {
    // Why: a test that returned early without its program passed without checking anything.
    let none = |_: &str| false;
    let all = |_: &str| true;
    let e = std::panic::catch_unwind(|| system_tools::require_with("t", &["ffprobe"], false, none))
        .expect_err("a missing program fails the test");
    let msg = e.downcast_ref::<String>().cloned().unwrap_or_default();
    assert!(
        msg.contains("`ffprobe`") && msg.contains(system_tools::INSTALL),
        "{msg}"
    );
    assert!(!system_tools::require_with("t", &["ffprobe"], true, none));
    assert!(system_tools::require_with(
        "t",
        &["ffmpeg", "ffprobe"],
        false,
        all
    ));
    // Only the exact value 1 of the one variable allows the skip.
    for (value, allowed) in [
        (Some("1"), true),
        (Some("0"), false),
        (Some("true"), false),
        (Some("yes"), false),
        (Some(""), false),
        (None, false),
    ] {
        assert_eq!(system_tools::allows_skip(value), allowed, "{value:?}");
    }
}

#[test]
fn mp4_without_ffmpeg_is_a_clear_error() {
    let dir = tempfile::tempdir().unwrap();
    let err = Mp4Writer::with_program(
        "ffmpeg-that-is-not-installed",
        &dir.path().join("x.mp4"),
        W,
        H,
        30.0,
    )
    .err()
    .expect("spawning a missing program fails");
    assert!(matches!(err, VideoError::FfmpegNotFound { .. }), "{err}");
    assert!(err.to_string().contains("apt-get install ffmpeg"), "{err}");
    let odd = Mp4Writer::create(&dir.path().join("odd.mp4"), 321, 180, 30.0).err();
    assert!(matches!(odd, Some(VideoError::BadSize { .. })), "{odd:?}");
}

#[test]
#[ignore = "measurement: run in release with --ignored --nocapture"]
fn measure_fps() {
    let opts = RenderOptions::default();
    let (w, h) = (opts.width, opts.height);
    let n = 150;
    let dir = tempfile::tempdir().unwrap();
    eprintln!("adapter: {}", offscreen(opts).gpu.adapter);
    // Warm up (pipeline compile, first allocations).
    render_frames(5, 30.0, opts, |_| {});
    let time = |label: &str, f: &mut dyn FnMut()| {
        let t = Instant::now();
        f();
        let s = t.elapsed().as_secs_f64();
        eprintln!(
            "{label:>22}: {n} frames {w}x{h} 4x MSAA in {s:.2} s = {:.1} frames/s",
            n as f64 / s
        );
    };
    time("render + readback", &mut || {
        render_frames(n, 30.0, opts, |_| {})
    });
    time("to PNG files", &mut || {
        let mut sink = open_sink(
            VideoFormat::PngSequence,
            &dir.path().join("png"),
            w,
            h,
            30.0,
            0,
        )
        .unwrap();
        render_frames(n, 30.0, opts, |rgba| sink.write_frame(rgba).unwrap());
        sink.finish().unwrap();
    });
    time("to APNG", &mut || {
        let mut sink = open_sink(
            VideoFormat::Apng,
            &dir.path().join("run.png"),
            w,
            h,
            30.0,
            n as u32,
        )
        .unwrap();
        render_frames(n, 30.0, opts, |rgba| sink.write_frame(rgba).unwrap());
        sink.finish().unwrap();
    });
    time("to APNG, background", &mut || {
        let inner = open_sink(
            VideoFormat::Apng,
            &dir.path().join("run.png"),
            w,
            h,
            30.0,
            n as u32,
        )
        .unwrap();
        let mut sink = BackgroundSink::new(inner, 2);
        render_frames(n, 30.0, opts, |rgba| sink.write_frame(rgba).unwrap());
        Box::new(sink).finish().unwrap();
    });
    time("to PNG files, background", &mut || {
        let inner = open_sink(
            VideoFormat::PngSequence,
            &dir.path().join("png"),
            w,
            h,
            30.0,
            0,
        )
        .unwrap();
        let mut sink = BackgroundSink::new(inner, 2);
        render_frames(n, 30.0, opts, |rgba| sink.write_frame(rgba).unwrap());
        Box::new(sink).finish().unwrap();
    });
    if system_tools::require("measure_fps", &["ffmpeg"]) {
        time("to MP4, background", &mut || {
            let inner =
                open_sink(VideoFormat::Mp4, &dir.path().join("run.mp4"), w, h, 30.0, 0).unwrap();
            let mut sink = BackgroundSink::new(inner, 2);
            render_frames(n, 30.0, opts, |rgba| sink.write_frame(rgba).unwrap());
            Box::new(sink).finish().unwrap();
        });
        time("to MP4 (ffmpeg x264)", &mut || {
            let mut sink =
                open_sink(VideoFormat::Mp4, &dir.path().join("run.mp4"), w, h, 30.0, 0).unwrap();
            render_frames(n, 30.0, opts, |rgba| sink.write_frame(rgba).unwrap());
            sink.finish().unwrap();
        });
    }
    for name in ["run.png", "run.mp4"] {
        if let Ok(m) = std::fs::metadata(dir.path().join(name)) {
            eprintln!("{name}: {:.1} MB", m.len() as f64 / 1e6);
        }
    }
}

#[test]
fn background_sink_writes_every_frame_and_reports_errors() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bg.png");
    let n = 6;
    let inner = open_sink(VideoFormat::Apng, &path, W, H, 10.0, n).unwrap();
    let mut sink = BackgroundSink::new(inner, 2);
    render_frames(n as usize, 50.0, small(), |rgba| {
        sink.write_frame(rgba).unwrap()
    });
    assert_eq!(Box::new(sink).finish().unwrap(), n);
    let reader = png::Decoder::new(BufReader::new(std::fs::File::open(&path).unwrap()))
        .read_info()
        .unwrap();
    assert_eq!(reader.info().animation_control.unwrap().num_frames, n);

    // A frame of the wrong size fails in the worker; the error comes back.
    let inner = open_sink(
        VideoFormat::Apng,
        &dir.path().join("bad.png"),
        4,
        2,
        10.0,
        3,
    )
    .unwrap();
    let mut sink = BackgroundSink::new(inner, 1);
    let mut first_err = None;
    for _ in 0..4 {
        if let Err(e) = sink.write_frame(&[0; 5]) {
            first_err = Some(e);
            break;
        }
    }
    let err = match first_err {
        Some(e) => e,
        None => Box::new(sink).finish().unwrap_err(),
    };
    assert!(matches!(err, VideoError::FrameSize { got: 5, .. }), "{err}");
}
