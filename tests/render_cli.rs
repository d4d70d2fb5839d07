//! The `render` command on a real run directory: frame counts and sizes of every output
//! (numbered PNGs, APNG, MP4 read back with ffprobe), `--still` (the Slider at the
//! logged pose of the asked time), `--overview`, `run
//! --render`, and clear refusals. A missing ffmpeg or ffprobe fails the MP4 test
//! (`system_tools`).

use crate::system_tools;

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_slider-twin"));
    // The software GL adapter, pinned so these tests do not depend on what else is installed.
    let xdg = std::env::temp_dir().join("slider-twin-xdg");
    std::fs::create_dir_all(&xdg).unwrap();
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&xdg, std::fs::Permissions::from_mode(0o700)).unwrap();
    }
    c.env("WGPU_BACKEND", "gl").env("XDG_RUNTIME_DIR", xdg);
    c
}

/// A 6 s run of the tracking scenario written as a run directory.
fn run_dir(dir: &Path) -> std::path::PathBuf {
    let mut s =
        slider_twin::scenario::Scenario::load(Path::new("assets/scenarios/tracking.toml")).unwrap();
    s.file.duration_s = 6.0;
    let out = dir.join("run");
    slider_twin::run::run_to_dir(&s, &out, |_, _| {}).unwrap();
    out
}

fn ok(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn png_size(path: &Path) -> (u32, u32, u32) {
    let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let reader = dec.read_info().unwrap();
    let info = reader.info();
    let frames = info.animation_control().map(|a| a.num_frames).unwrap_or(1);
    (info.width, info.height, frames)
}

#[test]
fn apng_and_png_frames_have_the_right_count_and_size() {
    let tmp = tempfile::tempdir().unwrap();
    let run = run_dir(tmp.path());
    // log rows at 0.0 .. 5.9 s; --from 1 --to 3 at 10 fps is t = 1.0, 1.1, ..., 3.0: 21 frames
    let out = bin()
        .args([
            "render",
            run.to_str().unwrap(),
            "--format",
            "apng",
            "--fps",
            "10",
            "--from",
            "1",
            "--to",
            "3",
        ])
        .args([
            "--size",
            "320x240",
            "--out",
            tmp.path().join("a").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    ok(&out);
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("adapter: llvmpipe"),
        "the adapter is announced"
    );
    assert_eq!(png_size(&tmp.path().join("a/replay.apng")), (320, 240, 21));

    let out = bin()
        .args([
            "render",
            run.to_str().unwrap(),
            "--format",
            "png",
            "--fps",
            "2",
            "--size",
            "200x100",
        ])
        .args(["--out", tmp.path().join("p").to_str().unwrap()])
        .output()
        .unwrap();
    ok(&out);
    // 0 .. 5.9 s at 2 fps: t = 0, 0.5, ..., 5.5: 12 frames
    let mut frames: Vec<_> = std::fs::read_dir(tmp.path().join("p/frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    frames.sort();
    assert_eq!(frames.len(), 12);
    for f in &frames {
        assert_eq!(png_size(f), (200, 100, 1));
    }
}

#[test]
fn mp4_has_the_right_frame_count_and_size() {
    if !system_tools::require(
        "mp4_has_the_right_frame_count_and_size",
        &["ffmpeg", "ffprobe"],
    ) {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let run = run_dir(tmp.path());
    let out = bin()
        .args([
            "render",
            run.to_str().unwrap(),
            "--fps",
            "25",
            "--size",
            "640x360",
            "--from",
            "0",
            "--to",
            "2",
        ])
        .args(["--out", tmp.path().join("m").to_str().unwrap()])
        .output()
        .unwrap();
    ok(&out);
    let mp4 = tmp.path().join("m/replay.mp4");
    let probe = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args([
            "-show_entries",
            "stream=nb_read_frames,width,height,codec_name",
            "-of",
            "csv=p=0",
        ])
        .arg(&mp4)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&probe.stdout);
    // 0 .. 2 s at 25 fps inclusive: 51 frames
    assert_eq!(text.trim(), "h264,640,360,51", "ffprobe said {text}");
}

/// `(t_s, [x_m, y_m, theta_rad])` of every row of a run's `log.csv`, read as CSV.
fn logged_poses(run: &Path) -> Vec<(f64, [f64; 3])> {
    let mut rd = csv::Reader::from_path(run.join("log.csv")).unwrap();
    let header = rd.headers().unwrap().clone();
    let col = |name: &str| header.iter().position(|c| c == name).unwrap();
    let (t, x, y, th) = (col("t_s"), col("x_m"), col("y_m"), col("theta_rad"));
    rd.records()
        .map(|r| {
            let r = r.unwrap();
            let f = |i: usize| -> f64 { r[i].parse().unwrap() };
            (f(t), [f(x), f(y), f(th)])
        })
        .collect()
}

/// The logged pose at `t_s`, linear between the two rows around it (the replay's rule).
fn pose_at(rows: &[(f64, [f64; 3])], t_s: f64) -> [f64; 3] {
    let k = rows.iter().rposition(|r| r.0 <= t_s).unwrap();
    match rows.get(k + 1) {
        Some(n) => {
            let u = (t_s - rows[k].0) / (n.0 - rows[k].0);
            std::array::from_fn(|i| rows[k].1[i] * (1.0 - u) + n.1[i] * u)
        }
        None => rows[k].1,
    }
}

/// Share of points inside the Slider's 0.4 m footprint at `pose` whose pixel in a
/// 1280x720 still has the colour of the translucent body over the table. The still's
/// camera is the documented default (`FitTable`, 24 px margin, 400 px panel) on the 4 m
/// table: 168 px/m with the table centre at (840, 360) px. The points form two rings
/// (0.07 and 0.12 m) clear of the heading arrow along +X_B, the centre mark and the
/// nozzles at the corners: at the Slider well above half match, elsewhere nearly none.
fn body_colour_share(img: &image::RgbaImage, pose: [f64; 3]) -> f64 {
    const BODY_ON_TABLE: [u8; 3] = [183, 190, 204];
    let (s, c) = pose[2].sin_cos();
    let pts: Vec<[f64; 2]> = (0..48)
        .map(|k| {
            let a = std::f64::consts::TAU * (k as f64 + 0.5) / 24.0;
            let r = if k < 24 { 0.07 } else { 0.12 };
            [r * a.cos(), r * a.sin()]
        })
        .filter(|p| !(p[0] > 0.0 && p[1].abs() < 0.03))
        .collect();
    let hits = pts
        .iter()
        .filter(|q| {
            let w = [pose[0] + c * q[0] - s * q[1], pose[1] + s * q[0] + c * q[1]];
            let (x, y) = (840.0 + 168.0 * w[0], 360.0 - 168.0 * w[1]);
            let px = img.get_pixel(x.floor() as u32, y.floor() as u32).0;
            (0..3).all(|i| px[i].abs_diff(BODY_ON_TABLE[i]) <= 16)
        })
        .count();
    hits as f64 / pts.len() as f64
}

#[test]
fn still_overview_and_run_render() {
    let tmp = tempfile::tempdir().unwrap();
    let run = run_dir(tmp.path());
    let o = tmp.path().join("s");
    // Two stills far apart in time: each must show the Slider where the log has it then,
    // not where it is at the other time (why: a still that ignored --still T passed on
    // its size alone).
    let rows = logged_poses(&run);
    let (early, late) = (0.5, 5.5);
    let (p_early, p_late) = (pose_at(&rows, early), pose_at(&rows, late));
    let apart = (p_early[0] - p_late[0]).hypot(p_early[1] - p_late[1]);
    assert!(
        apart > 0.45,
        "the poses at {early} and {late} s are only {apart} m apart"
    );
    for (t, name) in [
        (early, "still_00000.50s.png"),
        (late, "still_00005.50s.png"),
    ] {
        ok(&bin()
            .args([
                "render",
                run.to_str().unwrap(),
                "--still",
                &t.to_string(),
                "--out",
                o.to_str().unwrap(),
            ])
            .output()
            .unwrap());
        assert_eq!(png_size(&o.join(name)), (1280, 720, 1));
    }
    for (t, name, other) in [
        (early, "still_00000.50s.png", late),
        (late, "still_00005.50s.png", early),
    ] {
        let img = image::open(o.join(name)).unwrap().to_rgba8();
        let here = body_colour_share(&img, pose_at(&rows, t));
        let there = body_colour_share(&img, pose_at(&rows, other));
        eprintln!("{name}: body colour at the pose of {t} s {here:.2}, of {other} s {there:.2}");
        assert!(
            here >= 0.6,
            "{name}: the Slider is not at the logged pose of {t} s ({here:.2})"
        );
        assert!(
            there <= 0.2,
            "{name}: the Slider is drawn at the pose of {other} s ({there:.2})"
        );
    }
    ok(&bin()
        .args([
            "render",
            run.to_str().unwrap(),
            "--overview",
            "--out",
            o.to_str().unwrap(),
        ])
        .output()
        .unwrap());
    assert_eq!(png_size(&o.join("overview.png")), (1280, 720, 1));

    // run --render: the same run directory as `run`, plus its video while it runs
    let text = std::fs::read_to_string("assets/scenarios/hold_box.toml")
        .unwrap()
        .replace("duration_s = 60.0", "duration_s = 3.0")
        .replace("peak_after_s = 15.0", "peak_after_s = 1.0")
        .replace(
            "../platform/slider.toml",
            &format!("{}/assets/platform/slider.toml", env!("CARGO_MANIFEST_DIR")),
        );
    let scen = tmp.path().join("short.toml");
    std::fs::write(&scen, text).unwrap();
    let live = tmp.path().join("live");
    let out = bin()
        .args([
            "run",
            scen.to_str().unwrap(),
            "--render",
            "--format",
            "apng",
            "--fps",
            "10",
            "--size",
            "160x120",
        ])
        .args(["--out", live.to_str().unwrap()])
        .output()
        .unwrap();
    ok(&out);
    // rows 0.0 .. 2.9 s: frames at 0, 0.1, ..., 2.9: 30
    assert_eq!(png_size(&live.join("render/replay.apng")), (160, 120, 30));
    let plain = tmp.path().join("plain");
    ok(&bin()
        .args([
            "run",
            scen.to_str().unwrap(),
            "--out",
            plain.to_str().unwrap(),
        ])
        .output()
        .unwrap());
    assert_eq!(
        std::fs::read(live.join("log.csv")).unwrap(),
        std::fs::read(plain.join("log.csv")).unwrap(),
        "rendering while running changes nothing in the log"
    );
}

#[test]
fn bad_render_requests_are_refused_with_a_message() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (
            vec![
                "render".into(),
                tmp.path().to_str().unwrap().into(),
                "--format".into(),
                "apng".into(),
            ],
            "log.csv",
        ),
        (
            vec!["render".into(), ".".into(), "--size".into(), "12x7".into()],
            "16 to 8192",
        ),
        (
            vec!["render".into(), ".".into(), "--format".into(), "gif".into()],
            "gif",
        ),
        (
            vec!["render".into(), ".".into(), "--fps".into(), "0".into()],
            "--fps",
        ),
    ];
    for (args, needle) in cases {
        let out = bin().args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    // A log with a NaN is refused, naming the line and the column.
    let run = run_dir(tmp.path());
    let log = std::fs::read_to_string(run.join("log.csv")).unwrap();
    let mut lines: Vec<String> = log.lines().map(str::to_string).collect();
    let mut cells: Vec<String> = lines[3].split(',').map(str::to_string).collect();
    cells[1] = "NaN".into();
    lines[3] = cells.join(",");
    std::fs::write(run.join("log.csv"), lines.join("\n") + "\n").unwrap();
    let out = bin()
        .args(["render", run.to_str().unwrap(), "--format", "apng"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr.contains("line 4") && stderr.contains("x_m") && stderr.contains("NaN"),
        "{stderr}"
    );
}
