//! The command line: bad input gives a clear message and a non-zero exit code with no
//! panic and nothing written; a good run writes its directory.

use std::path::Path;
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slider-twin"))
}

#[test]
fn bad_scenario_is_refused_without_panic_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string("tests/fixtures/base/tracking.toml")
        .unwrap()
        .replace("min_on_time_s = 0.01", "min_on_time_s = 0.5")
        .replace(
            "../../../assets/platform/slider.toml",
            &format!("{}/assets/platform/slider.toml", env!("CARGO_MANIFEST_DIR")),
        );
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, text).unwrap();
    let out_dir = dir.path().join("out");
    let out = bin()
        .args([
            "run",
            bad.to_str().unwrap(),
            "--out",
            out_dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr.contains("pwm.min_on_time_s") && stderr.contains("0.5"),
        "{stderr}"
    );
    assert!(
        !stderr.contains("panicked") && !stderr.contains("backtrace"),
        "{stderr}"
    );
    assert!(
        !out_dir.exists(),
        "nothing may be written for a refused scenario"
    );
}

#[test]
fn missing_file_and_unknown_controller_are_refused() {
    let out = bin().args(["run", "no/such/file.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no/such/file.toml"), "{stderr}");
    let out = bin()
        .args([
            "run",
            "assets/scenarios/tracking.toml",
            "--controller",
            "pid",
        ])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("pid"), "{stderr}");
}

#[test]
fn run_writes_log_metrics_and_resolved_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("run");
    let out = bin()
        .args([
            "run",
            "assets/scenarios/hold_box.toml",
            "--controller",
            "asmc",
            "--out",
            out_dir.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("RMS") && stdout.contains("delta-V"),
        "{stdout}"
    );
    let log = std::fs::read_to_string(out_dir.join("log.csv")).unwrap();
    let header = log.lines().next().unwrap();
    assert!(header.starts_with("t_s,x_m,y_m,theta_rad,vx_mps,vy_mps,omega_radps,x_des_m"));
    assert_eq!(log.lines().count(), 1 + 600, "header + 60 s at 10 Hz");
    let metrics: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("metrics.json")).unwrap())
            .unwrap();
    assert_eq!(metrics["controller"], "asmc");
    for key in ["x", "y", "theta", "vx", "vy", "omega"] {
        assert!(metrics["rms"][key].is_number() && metrics["peak"][key].is_number());
    }
    assert!(
        metrics["violations"]["ticks"].is_number()
            && metrics["allocation"]["saturated_ticks"].is_number()
    );
    // The resolved scenario loads on its own (platform inline) and names the controller used.
    let resolved = out_dir.join("scenario.toml");
    let s = slider_twin::scenario::Scenario::load(&resolved).unwrap();
    assert_eq!(s.file.controller.as_str(), "asmc");
    assert_eq!(s.platform.mass_kg, 4.528);
}

#[test]
fn help_lists_exactly_the_commands_the_readme_documents() {
    // The commands are the `Commands:` lines of --help, matched as whole words (not as
    // substrings of the text), and compared with the set the README shows as
    // `cargo run --release -- <command>`: a command added, removed or renamed without the
    // manual following fails here. Each command's own --help must work too.
    let out = bin().arg("--help").output().unwrap();
    assert!(out.status.success());
    let stdout = String::from_utf8_lossy(&out.stdout);
    let listed: std::collections::BTreeSet<String> = stdout
        .lines()
        .skip_while(|l| l.trim() != "Commands:")
        .skip(1)
        .take_while(|l| l.starts_with("  "))
        .filter_map(|l| l.split_whitespace().next().map(String::from))
        .filter(|c| c != "help")
        .collect();
    let readme = std::fs::read_to_string("README.md").unwrap();
    let documented: std::collections::BTreeSet<String> = readme
        .match_indices("cargo run --release -- ")
        .filter_map(|(i, m)| {
            readme[i + m.len()..]
                .split(|c: char| c.is_whitespace() || c == '`')
                .next()
                .map(String::from)
        })
        .filter(|c| !c.is_empty() && !c.starts_with('-'))
        .collect();
    assert_eq!(listed, documented, "--help commands vs README commands");
    assert!(listed.len() >= 9, "{listed:?}");
    for c in &listed {
        let o = bin().args([c.as_str(), "--help"]).output().unwrap();
        assert!(
            o.status.success(),
            "{c} --help: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        assert!(
            String::from_utf8_lossy(&o.stdout).contains("Usage: slider-twin"),
            "{c}"
        );
    }
}

/// A tracking scenario long enough to be interrupted (1 hour of table time), with its
/// platform path made absolute so it loads from a temporary directory.
fn long_scenario(dir: &std::path::Path) -> std::path::PathBuf {
    let text = std::fs::read_to_string("tests/fixtures/base/tracking.toml")
        .unwrap()
        .replace("duration_s = 180.0", "duration_s = 3600.0")
        .replace(
            "../../../assets/platform/slider.toml",
            &format!("{}/assets/platform/slider.toml", env!("CARGO_MANIFEST_DIR")),
        );
    assert!(text.contains("duration_s = 3600.0"));
    let p = dir.join("long.toml");
    std::fs::write(&p, text).unwrap();
    p
}

/// Starts `slider-twin run` of the long scenario, waits until `log.csv` has at least
/// `rows` rows on disk, sends `signal` and returns the exit status and stderr.
fn run_and_signal(
    scenario: &std::path::Path,
    out: &std::path::Path,
    rows: usize,
    signal: i32,
) -> (std::process::ExitStatus, String) {
    let mut child = bin()
        .args([
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let log = out.join("log.csv");
    let started = std::time::Instant::now();
    loop {
        let n = std::fs::read_to_string(&log)
            .map(|t| t.lines().count().saturating_sub(1))
            .unwrap_or(0);
        if n >= rows {
            break;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before {rows} rows were on disk"
        );
        assert!(
            started.elapsed().as_secs() < 120,
            "{n} rows on disk after 120 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: kill(2) on our own child's pid has no memory effects.
    assert_eq!(unsafe { libc::kill(child.id() as i32, signal) }, 0);
    let out = child.wait_with_output().unwrap();
    (
        out.status,
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn an_interrupted_run_keeps_its_rows_says_so_in_one_line_and_replays() {
    use slider_twin::session::RunSession;
    let dir = tempfile::tempdir().unwrap();
    let scenario = long_scenario(dir.path());
    let out = dir.path().join("out");
    let (status, stderr) = run_and_signal(&scenario, &out, 30, libc::SIGINT);
    // 128 + SIGINT (2), the README's exit status of an interrupted run.
    assert_eq!(status.code(), Some(130), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("stopped: ")
            && stderr.contains("interrupted by SIGINT")
            && stderr.contains("\"complete\": false"),
        "{stderr}"
    );
    // Every row the run made is in log.csv, and they are the rows of the same scenario
    // run for that many ticks in memory, byte for byte.
    let rows = slider_twin::log::read_log(&out.join("log.csv"))
        .unwrap()
        .records;
    let n = rows.len();
    assert!((30..36_000).contains(&n), "{n} rows");
    let s = slider_twin::scenario::Scenario::load(&scenario).unwrap();
    let mut session = RunSession::new(&s).unwrap();
    for _ in 0..n {
        assert!(session.step().unwrap());
    }
    let mut want = Vec::new();
    slider_twin::log::write_csv(&mut want, session.rows()).unwrap();
    assert!(
        std::fs::read(out.join("log.csv")).unwrap() == want,
        "the partial log differs from the first {n} rows"
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["complete"], false);
    assert_eq!(m["stop_reason"], "interrupted by SIGINT");
    assert_eq!(m["ticks"], n);
    assert!(
        stderr.contains(&format!("after {n} of 36000 ticks")),
        "{stderr}"
    );
    // The partial run replays: its last row is drawn at its own time.
    let replay = slider_twin::render::replay::Replay::load(&out).unwrap();
    let (_, t_end) = replay.time_range();
    assert!((t_end - (n - 1) as f64 * 0.1).abs() < 1e-9, "{t_end}");
    assert!(replay.frame_at(t_end).is_some());
}

#[test]
fn a_terminated_run_exits_143_and_keeps_its_rows() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = long_scenario(dir.path());
    let out = dir.path().join("out");
    let (status, stderr) = run_and_signal(&scenario, &out, 10, libc::SIGTERM);
    assert_eq!(status.code(), Some(143), "{stderr}");
    assert!(stderr.contains("interrupted by SIGTERM"), "{stderr}");
    let n = slider_twin::log::read_log(&out.join("log.csv"))
        .unwrap()
        .records
        .len();
    assert!(n >= 10, "{n} rows");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["complete"], false);
    assert_eq!(m["ticks"], n);
}

#[test]
fn a_log_cut_mid_line_renders_with_a_warning_naming_the_line() {
    // A run killed mid-write (SIGKILL, power) leaves a last line without its end: `render`
    // drops that line, says which, and draws the rows before it.
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    for f in ["scenario.toml", "log.csv"] {
        std::fs::copy(Path::new("tests/fixtures/short_run").join(f), run.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(run.join("log.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // Keep the header and 10 rows, then half of row 11 with no newline.
    let cut = &lines[11][..lines[11].len() / 2];
    let cut_text = format!("{}\n{cut}", lines[..11].join("\n"));
    std::fs::write(run.join("log.csv"), cut_text).unwrap();
    let out = bin()
        .args([
            "render",
            run.to_str().unwrap(),
            "--still",
            "0.5",
            "--size",
            "320x180",
            "--out",
            dir.path().join("frames").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    // The header is line 1, so the cut row is line 12.
    assert!(
        stderr.contains("warning: log ") && stderr.contains("line 12: the last line is truncated"),
        "{stderr}"
    );
    let rows = slider_twin::log::read_log(&run.join("log.csv")).unwrap();
    assert_eq!(rows.records.len(), 10);
    assert_eq!(rows.dropped_last_line(), Some(12));
}
