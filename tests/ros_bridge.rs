//! `slider-twin bridge` against an independent ROS 2 peer: `tests/ros_peer.py`, a PD loop
//! in Python on Cyclone DDS (`pip install cyclonedds`, `scripts/test` installs it), with
//! its own message definitions and its own thrust split. Loopback only (`--loopback`
//! here, a 127.0.0.1 unicast configuration in the peer), one DDS domain per test so the
//! tests of this file can run in parallel, each process bounded in time (killed and the
//! test failed past its bound). These are tests of the root crate because they drive the
//! binary's commands.
//!
//! Without python3 or its module the tests fail naming what to install, unless
//! `SLIDER_TWIN_ALLOW_MISSING_TOOLS=1`.

use crate::system_tools;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const PIP: &str = "pip install cyclonedds";

/// True when python3 and cyclonedds are there; else fails naming them (or skips).
fn python_ready(test: &str) -> bool {
    system_tools::require_python_module(test, "cyclonedds", PIP)
}

/// The unloaded hold scenario cut to `duration_s` (peaks from the start), with its
/// platform path absolute.
fn scenario(dir: &Path, duration_s: f64) -> PathBuf {
    let root = env!("CARGO_MANIFEST_DIR");
    let text = std::fs::read_to_string(format!("{root}/tests/fixtures/base/hold_noload.toml"))
        .unwrap()
        .replace("duration_s = 60.0", &format!("duration_s = {duration_s:?}"))
        .replace("peak_after_s = 15.0", "peak_after_s = 0.0")
        .replace(
            "../../../assets/platform/slider.toml",
            &format!("{root}/assets/platform/slider.toml"),
        );
    assert!(text.contains(&format!("duration_s = {duration_s:?}")));
    let p = dir.join("scenario.in.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn bridge(scenario: &Path, out: &Path, domain: u16, clock: &str, extra: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_slider-twin"))
        .arg("bridge")
        .arg(scenario)
        .args(["--clock", clock, "--loopback", "--wait-peer-s", "20"])
        .args(["--domain-id", &domain.to_string(), "--out"])
        .arg(out)
        .args(extra)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// `slider-twin control SCENARIO --ros` on loopback with `clock` and `--publish publish`.
fn control_node(scenario: &Path, out: &Path, domain: u16, clock: &str, publish: &str) -> Child {
    Command::new(env!("CARGO_BIN_EXE_slider-twin"))
        .arg("control")
        .arg(scenario)
        .args([
            "--ros",
            "--clock",
            clock,
            "--loopback",
            "--publish",
            publish,
        ])
        .args(["--domain-id", &domain.to_string()])
        .args(["--wait-peer-s", "20", "--out"])
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn peer(domain: u16, args: &[&str]) -> Child {
    let script = format!("{}/tests/ros_peer.py", env!("CARGO_MANIFEST_DIR"));
    Command::new("python3")
        .arg(script)
        .args(["--domain", &domain.to_string(), "--idle-exit-s", "2"])
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits for `child` at most `bound`; past it the child is killed and the test fails.
fn bounded(what: &str, mut child: Child, bound: Duration) -> Output {
    let started = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            return child.wait_with_output().unwrap();
        }
        if started.elapsed() > bound {
            let _ = child.kill();
            let o = child.wait_with_output().unwrap();
            panic!(
                "{what} still running after {bound:?}: killed\nstdout: {}\nstderr: {}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn ok(what: &str, o: &Output) {
    assert!(
        o.status.success(),
        "{what}: {}\nstdout: {}\nstderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// `log.csv` as rows of named cells.
fn log_rows(dir: &Path) -> Vec<std::collections::BTreeMap<String, String>> {
    let mut r = csv::Reader::from_path(dir.join("log.csv")).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    r.records()
        .map(|rec| {
            let rec = rec.unwrap();
            h.iter()
                .cloned()
                .zip(rec.iter().map(String::from))
                .collect()
        })
        .collect()
}

fn num(row: &std::collections::BTreeMap<String, String>, c: &str) -> f64 {
    row[c]
        .parse()
        .unwrap_or_else(|_| panic!("{c} = {:?}", row[c]))
}

/// Every pose and velocity error of every row inside its bound, checked from the columns.
fn assert_inside_bounds(dir: &Path) {
    let rows = log_rows(dir);
    for row in &rows {
        for (e, b) in [
            ("e_x_m", "b_x_m"),
            ("e_y_m", "b_y_m"),
            ("e_theta_rad", "b_theta_rad"),
            ("ed_x_mps", "bd_x_mps"),
            ("ed_y_mps", "bd_y_mps"),
            ("ed_theta_radps", "bd_theta_radps"),
        ] {
            assert!(
                num(row, e).abs() < num(row, b),
                "t = {} s: |{e}| = {} not inside {b} = {}",
                row["t_s"],
                num(row, e).abs(),
                num(row, b)
            );
        }
    }
}

/// Runs the bridge and the peer together; returns both outputs.
fn closed_loop(
    scen: &Path,
    out: &Path,
    domain: u16,
    clock: &str,
    bridge_extra: &[&str],
    peer_args: &[&str],
    bound: Duration,
) -> (Output, Output) {
    let b = bridge(scen, out, domain, clock, bridge_extra);
    let p = peer(domain, peer_args);
    let bo = bounded("bridge", b, bound);
    let po = bounded("peer", p, Duration::from_secs(10));
    ok("bridge", &bo);
    ok("peer", &po);
    (bo, po)
}

#[test]
fn lockstep_closed_loop_with_a_python_pd_holds_the_bounds_and_refuses_malformed_messages() {
    if !python_ready("lockstep_closed_loop_with_a_python_pd") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    // 12 s of table time: the error starts at 0.6 m against a bound of 0.7 m that shrinks
    let scen = scenario(tmp.path(), 12.0);
    let clean = tmp.path().join("clean");
    closed_loop(
        &scen,
        &clean,
        61,
        "lockstep",
        &[],
        &["--mode", "pd"],
        Duration::from_secs(40),
    );
    let m = json(&clean.join("metrics.json"));
    assert_eq!(m["complete"], true, "{m}");
    assert_eq!(m["ticks"], 120);
    assert_eq!(m["controller"], "external");
    assert_inside_bounds(&clean);
    let s = json(&clean.join("bridge.json"));
    assert_eq!(s["clock"], "lockstep");
    // every tick ran on the peer's own answer, none timed out, nothing refused
    assert_eq!(s["commanded_ticks"], 120, "{s}");
    assert_eq!(s["timeout_ticks"], 0, "{s}");
    assert_eq!(s["refused"], serde_json::json!({}), "{s}");
    // the PD moved the Slider: from 0.6 m off to within 5 cm of the centre
    let rows = log_rows(&clean);
    let last = rows.last().unwrap();
    let dist = num(last, "e_x_m").hypot(num(last, "e_y_m"));
    assert!(dist < 0.05, "{dist} m from the reference at the end");

    // The same run with four malformed messages sent before the first four answers:
    // each refused and counted, none applied, so the log is the clean run's, byte for byte.
    let bad = tmp.path().join("malformed");
    closed_loop(
        &scen,
        &bad,
        62,
        "lockstep",
        &[],
        &["--mode", "malformed"],
        Duration::from_secs(40),
    );
    let s = json(&bad.join("bridge.json"));
    assert_eq!(
        s["refused"],
        serde_json::json!({"/slider/thrust_cmd": 2, "/slider/valves": 1, "/slider/payload": 1}),
        "{s}"
    );
    assert_eq!(s["commanded_ticks"], 120, "{s}");
    let events = std::fs::read_to_string(bad.join("bridge_events.csv")).unwrap();
    assert_eq!(events.matches(",refused,").count(), 4, "{events}");
    assert!(events.contains("7 elements (expected 8)"), "{events}");
    assert!(events.contains("thrust[0] = NaN N"), "{events}");
    assert!(events.contains("valve[0] = 2"), "{events}");
    assert!(events.contains("no payload 'no_such_payload'"), "{events}");
    assert_eq!(
        std::fs::read(bad.join("log.csv")).unwrap(),
        std::fs::read(clean.join("log.csv")).unwrap(),
        "refused messages changed the run"
    );
}

#[test]
fn realtime_closed_loop_with_a_python_pd_holds_the_bounds() {
    if !python_ready("realtime_closed_loop_with_a_python_pd") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    // 4 s of wall time
    let scen = scenario(tmp.path(), 4.0);
    let out = tmp.path().join("rt");
    closed_loop(
        &scen,
        &out,
        63,
        "realtime",
        &[],
        &["--mode", "pd"],
        Duration::from_secs(40),
    );
    let m = json(&out.join("metrics.json"));
    assert_eq!(m["complete"], true, "{m}");
    assert_eq!(m["ticks"], 40);
    assert_inside_bounds(&out);
    let s = json(&out.join("bridge.json"));
    assert_eq!(s["clock"], "realtime");
    // Every tick ran on the peer's command, except that tick 0 may have none. The peer
    // answers only once it has a reference; the bridge starts when the peer's odometry
    // reader is matched and then waits 0.5 s for the rest of the peer's endpoints (a
    // wait, not a handshake: a controller need not read the reference). On a loaded
    // machine the peer's reference reader can still be unmatched then, so tick 0's
    // reference never reaches it. A run with 39 commanded ticks and 1 timeout was seen
    // once in a whole test run (its events were not kept); a timeout on any later tick
    // fails.
    let events = std::fs::read_to_string(out.join("bridge_events.csv")).unwrap();
    let timeout_ticks: Vec<&str> = events
        .lines()
        .filter(|l| l.contains(",timeout,"))
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert!(
        timeout_ticks.is_empty() || timeout_ticks == ["0"],
        "timeouts at ticks {timeout_ticks:?}:\n{events}"
    );
    let first_missed = i64::from(timeout_ticks == ["0"]);
    assert_eq!(s["timeout_ticks"], first_missed, "{s}");
    assert_eq!(s["commanded_ticks"], 40 - first_missed, "{s}");
    // the Slider was driven: thrust was delivered
    let rows = log_rows(&out);
    let total: f64 = rows
        .iter()
        .map(|r| (1..=8).map(|l| num(r, &format!("thr{l}"))).sum::<f64>())
        .sum();
    assert!(total > 1.0, "{total} N of thrust over the run");
}

#[test]
fn a_silent_peer_times_out_and_every_valve_closes() {
    if !python_ready("a_silent_peer_times_out") {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let scen = scenario(tmp.path(), 3.0);
    let out = tmp.path().join("silent");
    // the peer answers the first 12 poses, then none: 18 ticks of 0.1 s timeout each
    closed_loop(
        &scen,
        &out,
        64,
        "lockstep",
        &["--command-timeout-s", "0.1"],
        &["--mode", "silent", "--answers", "12"],
        Duration::from_secs(40),
    );
    let s = json(&out.join("bridge.json"));
    assert_eq!(s["commanded_ticks"], 12, "{s}");
    assert_eq!(s["timeout_ticks"], 18, "{s}");
    assert_eq!(s["timeouts"], 1, "{s}");
    let events = std::fs::read_to_string(out.join("bridge_events.csv")).unwrap();
    assert!(
        events.contains("12,1.2000000000000002,timeout,") || events.contains("12,1.2,timeout,"),
        "{events}"
    );
    let rows = log_rows(&out);
    assert_eq!(rows.len(), 30);
    let thrust = |r: &std::collections::BTreeMap<String, String>, p: &str| -> f64 {
        (1..=8).map(|l| num(r, &format!("{p}{l}"))).sum()
    };
    // the PD thrusts while it answers (0.6 m off), nothing once it is silent
    assert!(rows[..12].iter().any(|r| thrust(r, "thr") > 0.0));
    for r in &rows[12..] {
        for c in ["cmd_fx_body_n", "cmd_fy_body_n", "cmd_tz_body_nm"] {
            assert_eq!(num(r, c), 0.0, "t = {}: {c}", r["t_s"]);
        }
        assert_eq!(thrust(r, "thr"), 0.0, "t = {}", r["t_s"]);
    }
    let m = json(&out.join("metrics.json"));
    assert_eq!(m["complete"], true, "{m}");
}

/// Column `c` of two logs equal row by row within `tol` (relative above 1, absolute below).
fn assert_columns_close(a: &Path, b: &Path, columns: &[&str], tol: f64) -> f64 {
    let (ra, rb) = (log_rows(a), log_rows(b));
    assert_eq!(
        ra.len(),
        rb.len(),
        "rows of {} and {}",
        a.display(),
        b.display()
    );
    let mut worst = 0.0f64;
    for (x, y) in ra.iter().zip(&rb) {
        for c in columns {
            if x[*c] == y[*c] {
                continue;
            }
            let (u, v) = (num(x, c), num(y, c));
            let d = (u - v).abs() / v.abs().max(1.0);
            worst = worst.max(d);
            assert!(d <= tol, "t = {}: {c} = {u} against {v}", x["t_s"]);
        }
    }
    worst
}

/// `control --ros --publish PUBLISH` against `bridge` in lockstep on `domain`, and the
/// in-process `run` of the same 8 s scenario: the three run directories (bridge, node,
/// run) in `tmp`, after checking that every tick ran on the node's command.
fn control_against_bridge(tmp: &Path, domain: u16, publish: &str) -> [PathBuf; 3] {
    let scen = scenario(tmp, 8.0);
    let dirs = ["bridge", "control", "run"].map(|d| tmp.join(d));
    let [bridged, node, local] = &dirs;
    let b = bridge(&scen, bridged, domain, "lockstep", &[]);
    let c = control_node(&scen, node, domain, "lockstep", publish);
    let bo = bounded("bridge", b, Duration::from_secs(40));
    let co = bounded("control", c, Duration::from_secs(10));
    ok("bridge", &bo);
    ok("control --ros", &co);
    let r = Command::new(env!("CARGO_BIN_EXE_slider-twin"))
        .arg("run")
        .arg(&scen)
        .arg("--out")
        .arg(local)
        .output()
        .unwrap();
    ok("run", &r);
    let s = json(&bridged.join("bridge.json"));
    assert_eq!(s["commanded_ticks"], 80, "{s}");
    assert_eq!(s["timeout_ticks"], 0, "{s}");
    assert_eq!(s["refused"], serde_json::json!({}), "{s}");
    dirs
}

/// The true state, errors, delivered thrust and wrench, and measurement columns.
const PLANT: [&str; 29] = [
    "x_m",
    "y_m",
    "theta_rad",
    "vx_mps",
    "vy_mps",
    "omega_radps",
    "e_x_m",
    "e_y_m",
    "e_theta_rad",
    "ed_x_mps",
    "ed_y_mps",
    "ed_theta_radps",
    "thr1",
    "thr2",
    "thr3",
    "thr4",
    "thr5",
    "thr6",
    "thr7",
    "thr8",
    "fx_body_n",
    "fy_body_n",
    "tz_body_nm",
    "meas_x_m",
    "meas_y_m",
    "meas_theta_rad",
    "meas_vx_mps",
    "meas_vy_mps",
    "meas_omega_radps",
];

/// What the controller decided, and what it saw of the bounds and the time.
const CONTROL: [&str; 17] = [
    "tau_x_n",
    "tau_y_n",
    "tau_theta_nm",
    "gain1",
    "gain2",
    "gain3",
    "gain4",
    "gain5",
    "gain6",
    "cmd_fx_body_n",
    "cmd_fy_body_n",
    "cmd_tz_body_nm",
    "alloc_saturated",
    "barrier_clamped",
    "b_x_m",
    "bd_theta_radps",
    "meas_t_s",
];

// The plant side (the bridge's log) and the controller side (the node's log) are the
// in-process run's up to the rounding of the wire: the heading through a quaternion and
// back, the velocity through the body-frame twist and back, the stamp in integer
// nanoseconds (each about 1e-16 relative, 0.5 ns for the stamp), hence 1e-9.
const WIRE_TOL: f64 = 1e-9;

#[test]
fn control_ros_against_the_bridge_in_lockstep_is_the_in_process_run() {
    // Needs no Python: the twin's two ROS 2 commands talk to each other.
    let tmp = tempfile::tempdir().unwrap();
    let [bridged, node, local] = control_against_bridge(tmp.path(), 65, "thrusts");
    let mut plant = PLANT.to_vec();
    plant.extend(["cmd_fx_body_n", "cmd_fy_body_n", "cmd_tz_body_nm"]);
    let worst_plant = assert_columns_close(&bridged, &local, &plant, WIRE_TOL);
    let worst_control = assert_columns_close(&node, &local, &CONTROL, WIRE_TOL);
    println!("largest relative differences: plant {worst_plant:e}, controller {worst_control:e}");
}

#[test]
fn control_ros_publishing_valves_against_the_bridge_in_lockstep_is_the_in_process_run() {
    // The node runs the scenario's PWM and sends each tick's 20 valve states (5 ms steps
    // of the 0.1 s tick, one PWM period); the bridge turns them into the duties that its
    // own PWM fires as the same steps. So the plant is the in-process run's (same valve
    // steps, same physics), within the wire's rounding as with thrusts.
    let tmp = tempfile::tempdir().unwrap();
    let [bridged, node, local] = control_against_bridge(tmp.path(), 66, "valves");
    let worst_plant = assert_columns_close(&bridged, &local, &PLANT, WIRE_TOL);
    // The node's decisions are the in-process run's, and so are its continuous thrusts
    // before PWM; what it logs as delivered (T_max per open valve and step, averaged) is
    // the in-process delivered thrust on its ideal valves.
    let mut control = CONTROL.to_vec();
    let thrusts: Vec<String> = (1..=8)
        .flat_map(|l| [format!("cmd_thr{l}"), format!("thr{l}")])
        .collect();
    control.extend(thrusts.iter().map(String::as_str));
    let worst_control = assert_columns_close(&node, &local, &control, WIRE_TOL);
    // What the bridge was commanded is the duty of the pulses it got (n_on / 20 of
    // T_max): the thrust the in-process valves delivered, not the continuous command.
    let (rb, rl) = (log_rows(&bridged), log_rows(&local));
    let mut partial = 0;
    for (b, l) in rb.iter().zip(&rl) {
        for k in 1..=8 {
            let (cmd, delivered) = (num(b, &format!("cmd_thr{k}")), num(l, &format!("thr{k}")));
            assert!(
                (cmd - delivered).abs() <= WIRE_TOL,
                "t = {}: bridge cmd_thr{k} = {cmd}, run thr{k} = {delivered}",
                b["t_s"]
            );
            // a pulse shorter than the period: per-step timing crossed the wire
            if delivered > 0.0 && delivered < 0.7 - 1e-12 {
                partial += 1;
            }
        }
    }
    assert!(partial > 10, "only {partial} partial pulses in the run");
    println!(
        "largest relative differences: plant {worst_plant:e}, controller {worst_control:e}; {partial} partial pulses"
    );
}

#[test]
fn control_ros_publishing_valves_in_real_time_drives_a_real_time_bridge() {
    // Both on the wall clock: the node sends each tick's valve sequence as one message,
    // and the bridge plays it in its next tick. Over the run, the thrust the bridge
    // delivered is the thrust the node sent (the sum of T_max x open steps), within the
    // few ticks at the start and end that one side ran without the other's latest
    // message. A bridge that applied only one step's states of each tick would deliver
    // about 1/20 of it.
    let tmp = tempfile::tempdir().unwrap();
    let scen = scenario(tmp.path(), 3.0);
    let (bridged, node) = (tmp.path().join("bridge"), tmp.path().join("control"));
    let domain = 67u16;
    let b = bridge(&scen, &bridged, domain, "realtime", &[]);
    let c = control_node(&scen, &node, domain, "realtime", "valves");
    let bo = bounded("bridge", b, Duration::from_secs(40));
    let co = bounded("control", c, Duration::from_secs(40));
    ok("bridge", &bo);
    ok("control --ros", &co);
    let total = |dir: &Path| -> f64 {
        log_rows(dir)
            .iter()
            .map(|r| (1..=8).map(|k| num(r, &format!("thr{k}"))).sum::<f64>())
            .sum()
    };
    let (sent, delivered) = (total(&node), total(&bridged));
    // the hold's start needs thrust: enough ticks with pulses to judge
    assert!(sent > 1.0, "the node sent {sent} N ticks in all");
    let rows = log_rows(&node);
    let per_tick_max = rows
        .iter()
        .map(|r| (1..=8).map(|k| num(r, &format!("thr{k}"))).sum::<f64>())
        .fold(0.0, f64::max);
    // at most three ticks of the largest tick's thrust lost or gained at the ends
    assert!(
        (sent - delivered).abs() <= 3.0 * per_tick_max,
        "the node sent {sent} N ticks, the bridge delivered {delivered} (largest tick {per_tick_max})"
    );
    let s = json(&bridged.join("bridge.json"));
    assert_eq!(s["refused"], serde_json::json!({}), "{s}");
}

#[test]
fn a_release_on_the_payload_topic_reaches_the_latch_and_an_unknown_one_is_refused() {
    // dock-carry cut to 2 s (without its release at 70 s): the box is still on the table when the peer sends `release
    // box` (its 5th answer), so the plant logs `release_ignored` for the box at that tick;
    // `release no_such` (a second peer run) is refused naming the free payloads.
    let root = env!("CARGO_MANIFEST_DIR");
    let tmp = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(format!("{root}/assets/contact/dock_carry.toml"))
        .unwrap()
        .replace("duration_s = 100.0", "duration_s = 2.0")
        .replace("[[releases]]\npayload = \"box\"\nat_s = 70.0\n", "")
        .replace(
            "platform = \"../platform/slider_dock.toml\"",
            &format!("platform = \"{root}/assets/platform/slider_dock.toml\""),
        );
    let scen = tmp.path().join("dock.toml");
    // peaks from the start: the default 15 s is past the end of a 2 s run
    std::fs::write(&scen, text + "\n[metrics]\npeak_after_s = 0.0\n").unwrap();
    for (domain, said, released) in [(68u16, "release box", true), (69, "release no_such", false)] {
        let out = tmp.path().join(format!("run{domain}"));
        let b = bridge(&scen, &out, domain, "lockstep", &[]);
        let mut p = peer(
            domain,
            &["--mode", "pd", "--payload-text", said, "--payload-at", "5"],
        );
        let bo = bounded("bridge", b, Duration::from_secs(40));
        if !bo.status.success() {
            // not left answering the next run on this domain
            let _ = p.kill();
            let _ = p.wait();
        }
        ok("bridge", &bo);
        let _ = bounded("peer", p, Duration::from_secs(40));
        let s = json(&out.join("bridge.json"));
        let events = std::fs::read_to_string(out.join("events.csv")).unwrap();
        if released {
            assert_eq!(s["payload_events"], 1, "{s}");
            assert!(
                events.lines().any(|l| l.contains(",release_ignored,box,")),
                "{events}"
            );
        } else {
            assert_eq!(s["payload_events"], 0, "{s}");
            assert_eq!(s["refused"]["/slider/payload"], 1, "{s}");
            let log = std::fs::read_to_string(out.join("bridge_events.csv")).unwrap();
            assert!(log.contains("no free payload"), "{log}");
            assert!(!events.contains("release"), "{events}");
        }
    }
}
