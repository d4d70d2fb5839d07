//! Recordings from the command line. `import` of the README's Vicon CSV map and `export`
//! then `import` of a twin run: numbers against the units and the log, exit codes.
//! `identify` and `compare-real` end to end on a recording made from a perturbed twin run
//! (crates/slider-ident/tests/common): exit codes, the files written, a fitted value
//! against the perturbation applied, the fitted scenario running as it is.

#[path = "../crates/slider-ident/tests/common/mod.rs"]
mod common;

use std::process::Command;

fn twin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slider-twin"))
}

#[test]
fn identify_and_compare_real_from_the_command_line() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = tmp.path().join("rec");
    let truth = common::Truth {
        mass_scale: 1.08,
        thrust_factors: [1.0; 8],
        latency_s: 0.025,
        torque_bias_nm: 0.012,
        noise_std: [0.0005, 0.0005, 0.001],
        seed: 3,
    };
    common::make_recording(&rec, 30.0, &truth);

    let out = tmp.path().join("ident");
    let o = twin()
        .args([
            "identify",
            rec.to_str().unwrap(),
            "--params",
            "mass_kg,latency_s,torque_bias_nm",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let t: toml::Table =
        toml::from_str(&std::fs::read_to_string(out.join("identified.toml")).unwrap()).unwrap();
    let m = t["parameters"]["mass_kg"]["value"].as_float().unwrap();
    assert!((m / (4.528 * 1.08) - 1.0).abs() < 0.03, "mass {m}");
    assert!(t["parameters"]["mass_kg"]["std_error"].as_float().unwrap() > 0.0);
    for f in ["residuals.png", "residuals.svg", "scenario.toml"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    // The fitted scenario runs as it is.
    let run_dir = tmp.path().join("fitted_run");
    let o = twin()
        .arg("run")
        .arg(out.join("scenario.toml"))
        .arg("--out")
        .arg(&run_dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(run_dir.join("log.csv").is_file());

    // Unidentifiable set: reported, exit 0, nothing fitted.
    let out2 = tmp.path().join("ident2");
    let o = twin()
        .args([
            "identify",
            rec.to_str().unwrap(),
            "--params",
            "mass_kg,izz_kgm2,thrust_factors",
            "--out",
        ])
        .arg(&out2)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("not identifiable") && err.contains("mass_kg"),
        "{err}"
    );

    // Bad input: exit 2 with the name.
    let o = twin()
        .args([
            "identify",
            rec.to_str().unwrap(),
            "--params",
            "mass",
            "--out",
        ])
        .arg(tmp.path().join("x"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown parameter `mass`"));
    let o = twin()
        .args([
            "identify",
            tmp.path().join("nothing").to_str().unwrap(),
            "--params",
            "mass_kg",
            "--out",
        ])
        .arg(tmp.path().join("y"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));

    // compare-real
    let cmp = tmp.path().join("cmp");
    let o = twin()
        .args([
            "compare-real",
            rec.to_str().unwrap(),
            "--controller",
            "blf",
            "--format",
            "png",
            "--fps",
            "0.5",
            "--size",
            "960x540",
            "--msaa",
            "1",
            "--out",
        ])
        .arg(&cmp)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "comparison.md",
        "state_x.png",
        "state_omega.svg",
        "twin_closed_loop/log.csv",
        "twin_closed_loop/scenario.toml",
        "twin_open_loop/log.csv",
        "twin_open_loop/scenario.toml",
    ] {
        assert!(cmp.join(f).is_file(), "{f}");
    }
    let md = std::fs::read_to_string(cmp.join("comparison.md")).unwrap();
    assert!(md.contains("| x (m) |") && md.contains("delta-V"), "{md}");
    // The open-loop run directory reads back as a log.
    slider_twin::log::read_log(&cmp.join("twin_open_loop/log.csv")).unwrap();
    // The imported recording's reference is the scenario's, so the twin follows it: the
    // same interpolation at tick times k 0.1 s against the log's times through integer
    // nanoseconds, equal to rounding.
    let at_most: f64 = md
        .split("by at most ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no reference difference in {md}"));
    assert!(at_most < 1e-12, "reference difference {at_most} m");
    // The video: the recording's 30 s (rows 0 to 29.99 s) at 0.5 fps is frames at 0, 2, ...
    // 28 s: 15 frames of the requested size, scene+scopes with both twins overlaid.
    let frames: Vec<_> = std::fs::read_dir(cmp.join("render/frames"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "png"))
        .collect();
    assert_eq!(frames.len(), 15, "{frames:?}");
    let img = image::open(&frames[0]).unwrap();
    assert_eq!((img.width(), img.height()), (960, 540));
}

/// A compare-real stopped by SIGTERM while its closed loop runs: exit 143, the closed
/// loop's rows kept, the comparison of the rows it reached written and saying so.
#[test]
fn a_terminated_compare_real_keeps_what_it_made_and_exits_143() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = tmp.path().join("rec");
    let truth = common::Truth::nominal([0.0; 3], 1);
    // long enough that the closed loop is still running when its rows reach the disk
    common::make_recording(&rec, 1800.0, &truth);
    let cmp = tmp.path().join("cmp");
    let mut child = twin()
        .args(["compare-real", rec.to_str().unwrap(), "--no-video", "--out"])
        .arg(&cmp)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let log = cmp.join("twin_closed_loop/log.csv");
    let started = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(&log)
            .map(|t| t.lines().count().saturating_sub(1))
            .unwrap_or(0);
        if n >= 20 {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "compare-real ended first"
        );
        assert!(started.elapsed().as_secs() < 120, "{n} rows after 120 s");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: kill(2) on our own child's pid has no memory effects.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(143), "{err}");
    assert!(
        err.contains("stopped after") && err.contains("SIGTERM"),
        "{err}"
    );
    let n = slider_twin::log::read_log(&log).unwrap().records.len();
    assert!((20..18_000).contains(&n), "{n} closed-loop rows");
    let md = std::fs::read_to_string(cmp.join("comparison.md")).unwrap();
    assert!(
        md.contains(&format!("stopped early** after {n} of 18000 ticks")),
        "{md}"
    );
    // the recording rows up to the closed loop's last tick (rows every 0.1 s from 0)
    assert!(
        md.contains(&format!("the first {n} of the recording's 18000 rows")),
        "{md}"
    );
    for f in ["state_x.png", "twin_open_loop/log.csv"] {
        assert!(cmp.join(f).is_file(), "{f}");
    }
}

/// The map file of the README's section that starts with `heading` (its first `toml` block).
fn readme_map(heading: &str) -> String {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let at = readme
        .find(heading)
        .unwrap_or_else(|| panic!("README has no `{heading}`"));
    let block = &readme[at..];
    let start = block.find("```toml\n").unwrap() + "```toml\n".len();
    let len = block[start..].find("```").unwrap();
    block[start..start + len].to_string()
}

#[test]
fn import_a_vicon_csv_with_the_readme_map() {
    let tmp = tempfile::tempdir().unwrap();
    let map = tmp.path().join("vicon.toml");
    std::fs::write(&map, readme_map("A Vicon Tracker CSV export")).unwrap();
    // Objects, the rate, the header, a units line; 100 Hz frames from 1, mm and degrees
    let mut csv =
        String::from("Objects\n100\nFrame,Sub Frame,RX,RY,RZ,TX,TY,TZ\n,,deg,deg,deg,mm,mm,mm\n");
    for f in 1..=3000 {
        let k = f as f64;
        csv.push_str(&format!(
            "{f},0,0,0,{},{},{},0\n",
            0.01 * k,
            100.0 + 0.1 * k,
            -50.0
        ));
    }
    let rec = tmp.path().join("vicon.csv");
    std::fs::write(&rec, csv).unwrap();
    let out = tmp.path().join("imported");
    let o = twin()
        .args([
            "import",
            rec.to_str().unwrap(),
            "--map",
            map.to_str().unwrap(),
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let log = slider_twin::log::read_log(&out.join("log.csv"))
        .unwrap()
        .records;
    assert_eq!(log.len(), 3000);
    // frame 1 is t = 0; frame 1001 is 10 s: x = (100 + 100.1) mm, y = -50 mm, heading
    // 10.01 degrees
    let r = &log[1000];
    assert!((r.t_s - 10.0).abs() < 1e-9, "{}", r.t_s);
    assert!((r.pose[0] - 0.2001).abs() < 1e-12, "{:?}", r.pose);
    assert!((r.pose[1] + 0.05).abs() < 1e-12, "{:?}", r.pose);
    assert!(
        (r.pose[2] - 10.01f64.to_radians()).abs() < 1e-12,
        "{:?}",
        r.pose
    );
    // velocity by central differences: 0.1 mm per 10 ms = 0.01 m/s
    assert!((r.vel[0] - 0.01).abs() < 1e-9, "{:?}", r.vel);
    // the map's payload event: attached at 20 s in the scenario, in the log from then
    let s = slider_twin::scenario::Scenario::load(&out.join("scenario.toml")).unwrap();
    assert_eq!(s.file.events.len(), 1);
    assert_eq!(
        (s.file.events[0].payload.as_str(), s.file.events[0].attach_s),
        ("box", 20.0)
    );
    assert_eq!(s.file.timing.control_period_s, 0.01);
    assert!(
        log[1999].payloads.is_empty() && log[2000].payloads == ["box"],
        "{:?}",
        log[2000].payloads
    );

    // bad input: a map key out of range names the key and the value, exit 2
    let bad = tmp.path().join("bad.toml");
    std::fs::write(&bad, "[units]\nlength = \"inch\"\n").unwrap();
    let o = twin()
        .args([
            "import",
            rec.to_str().unwrap(),
            "--map",
            bad.to_str().unwrap(),
            "--out",
        ])
        .arg(tmp.path().join("x"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("units.length") && err.contains("inch"),
        "{err}"
    );
    assert!(
        !tmp.path().join("x").exists(),
        "a refused import wrote its directory"
    );
}

#[test]
fn export_then_import_from_the_command_line() {
    let tmp = tempfile::tempdir().unwrap();
    let rec = tmp.path().join("rec");
    let truth = common::Truth::nominal([0.0005, 0.0005, 0.001], 2);
    common::make_recording(&rec, 20.0, &truth);
    let bag = tmp.path().join("rec.mcap");
    let o = twin()
        .args(["export", rec.to_str().unwrap(), "--format", "mcap", "--out"])
        .arg(&bag)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&bag).unwrap();
    // MCAP's magic at both ends (the MCAP specification)
    assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
    assert_eq!(&bytes[bytes.len() - 8..], b"\x89MCAP0\r\n");
    let out = tmp.path().join("back");
    let o = twin()
        .args(["import", bag.to_str().unwrap(), "--scenario"])
        .arg(rec.join("scenario.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = slider_twin::log::read_log(&rec.join("log.csv"))
        .unwrap()
        .records;
    let b = slider_twin::log::read_log(&out.join("log.csv"))
        .unwrap()
        .records;
    assert_eq!(a.len(), b.len());
    for (k, (x, y)) in a.iter().zip(&b).enumerate() {
        // times through integer nanoseconds; poses and commands as they were
        assert!((x.t_s - y.t_s).abs() <= 0.5e-9 + 1e-15, "row {k}");
        assert_eq!(x.pose[..2], y.pose[..2], "row {k}");
        assert!((x.pose[2] - y.pose[2]).abs() < 1e-12, "row {k}");
        assert_eq!(x.thrust_n, y.thrust_n, "row {k}");
        assert_eq!(x.pose_des[..2], y.pose_des[..2], "row {k}");
    }
    // bad input: an unknown format and a missing run directory, exit 2
    let o = twin()
        .args(["export", rec.to_str().unwrap(), "--format", "csv", "--out"])
        .arg(tmp.path().join("x.csv"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = twin()
        .args(["export", tmp.path().join("none").to_str().unwrap(), "--out"])
        .arg(tmp.path().join("y.mcap"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("none"), "{err}");
    assert!(!tmp.path().join("y.mcap").exists());
}
