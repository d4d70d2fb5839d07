//! The table as a physical place, end to end: the shipped pick-up scenario (approach,
//! dock, carry, release), its events file and metrics, same bytes twice, and the
//! scenario keys of free payloads, the table, releases and the docking interface.

use std::path::Path;

use slider_twin::contact::ContactKind;
use slider_twin::platform::Platform;
use slider_twin::scenario::Scenario;

const DOCK_CARRY: &str = "assets/contact/dock_carry.toml";

fn dock_carry() -> Scenario {
    Scenario::load(Path::new(DOCK_CARRY)).unwrap()
}

#[test]
fn the_dock_carry_scenario_picks_up_carries_and_releases_the_box() {
    let s = dock_carry();
    let mut session = slider_twin::session::RunSession::new(&s).unwrap();
    session.run_to_end().unwrap();
    let out = session.finish().unwrap();
    assert!(out.stop.is_none());
    let kinds: Vec<ContactKind> = out.contact_events.iter().map(|e| e.kind).collect();
    assert_eq!(
        kinds,
        [
            ContactKind::Capture,
            ContactKind::Latch,
            ContactKind::Release
        ],
        "{:?}",
        out.contact_events
    );
    let capture = &out.contact_events[0];
    // Capture at the approach's end, well inside the 0.1 m/s tolerance.
    assert!(capture.t_s > 20.0 && capture.t_s < 30.0, "{}", capture.t_s);
    assert!(capture.speed_mps > 0.0 && capture.speed_mps < 0.1);
    let latch = &out.contact_events[1];
    assert!((latch.t_s - capture.t_s - 0.1).abs() < 1e-9);
    assert!((out.contact_events[2].t_s - 70.0).abs() < 1e-9);
    // The log: unloaded before the lock, 4.528 + 0.7 kg while carried, unloaded after the
    // release; the `payloads` column names the box from the capture (held by the latch).
    for r in &out.rows {
        let carried = r.t_s >= latch.t_s - 1e-9 && r.t_s < 70.0 - 1e-9;
        let held = r.t_s >= capture.t_s - 1e-9 && r.t_s < 70.0 - 1e-9;
        let m = if carried { 5.228 } else { 4.528 };
        let (got, t) = (r.state.mass_kg, r.t_s);
        assert!((got - m).abs() < 1e-12, "{got} kg at {t}");
        let want = if held { "box" } else { "none" };
        assert_eq!(r.payloads, want, "at {t}");
    }
    let c = out.contacts.expect("contact metrics");
    assert_eq!(
        (c.captures, c.failed_captures, c.latches, c.releases),
        (1, 0, 1, 1)
    );
    assert_eq!(c.after_capture.len(), 1);
    assert!(c.after_capture[0].peak_position_error_m < 0.07);
    assert!(c.after_capture[0].impulse_n_s.unwrap() > 0.0);
}

#[test]
fn payloads_csv_holds_each_free_payload_at_each_tick_and_reads_back_bit_for_bit() {
    use slider_twin::contact::DockState;
    let s = dock_carry();
    let d = tempfile::tempdir().unwrap();
    let mut session = slider_twin::session::RunSession::to_dir(&s, d.path()).unwrap();
    session.run_to_end().unwrap();
    let out = session.finish().unwrap();
    let run = slider_twin::rundir::read_run_dir(d.path()).unwrap();
    assert_eq!(run.payload_poses.len(), out.rows.len());
    assert_eq!(run.events, out.contact_events);
    let (capture, latch, release) = (
        out.contact_events[0].t_s,
        out.contact_events[1].t_s,
        out.contact_events[2].t_s,
    );
    let mut rel_latched: Option<[f64; 3]> = None;
    for ((row, back), wrote) in out
        .rows
        .iter()
        .zip(&run.payload_poses)
        .zip(&out.payload_poses)
    {
        // Every field as written, bit for bit.
        assert_eq!(back.t_s.to_bits(), row.t_s.to_bits());
        assert_eq!(back.poses.len(), 1);
        let (b, w) = (&back.poses[0], &wrote.poses[0]);
        assert_eq!((b.name.as_str(), b.state), (w.name.as_str(), w.state));
        for i in 0..3 {
            assert_eq!(b.pose_in_world[i].to_bits(), w.pose_in_world[i].to_bits());
        }
        let t = row.t_s;
        // The state from the events: a tick's state is its start's, so a tick that
        // starts after the capture step is capturing, after the lock latched, after the
        // release (at its step, 70 s: the tick's first step) free again.
        let want = if t < capture - 1e-9 || t >= release - 1e-9 {
            DockState::Free
        } else if t < latch - 1e-9 {
            DockState::Capturing
        } else {
            DockState::Latched
        };
        assert_eq!(b.state, want, "at {t}");
        let [x, y, th] = b.pose_in_world;
        if t < capture - 1.0 {
            // Resting on its air bearing, untouched: exactly where the scenario put it.
            assert_eq!([x, y, th], [0.5, 0.0, 0.0], "at {t}");
        }
        if b.state == DockState::Latched {
            // Rigidly on the Slider: the same pose in its body frame every tick.
            let p = row.state.pose_in_world;
            let (sn, cs) = p.z.sin_cos();
            let (dx, dy) = (x - p.x, y - p.y);
            let rel = [cs * dx + sn * dy, -sn * dx + cs * dy, th - p.z];
            let first = *rel_latched.get_or_insert(rel);
            for i in 0..3 {
                assert!(
                    (rel[i] - first[i]).abs() < 1e-9,
                    "{rel:?} vs {first:?} at {t}"
                );
            }
        }
    }
    // Docked in front of the face: its centre 0.2 m + half its 0.12 m side ahead.
    let rel = rel_latched.expect("latched ticks");
    assert!((rel[0] - 0.26).abs() < 5e-3, "{rel:?}");
    // A directory written before payloads.csv existed still reads, without poses.
    std::fs::remove_file(d.path().join("payloads.csv")).unwrap();
    let old = slider_twin::rundir::read_run_dir(d.path()).unwrap();
    assert!(old.payload_poses.is_empty());
    assert_eq!(old.records.len(), out.rows.len());
}

#[test]
fn the_same_contact_scenario_gives_the_same_bytes() {
    let mut s = dock_carry();
    // To the first seconds after the capture (about 27 s).
    s.file.duration_s = 30.0;
    s.file.releases.clear();
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    for d in [&a, &b] {
        slider_twin::run::run_to_dir(&s, d.path(), |_, _| {}).unwrap();
    }
    for f in [
        "log.csv",
        "events.csv",
        "payloads.csv",
        "metrics.json",
        "scenario.toml",
    ] {
        let (x, y) = (
            std::fs::read(a.path().join(f)).unwrap(),
            std::fs::read(b.path().join(f)).unwrap(),
        );
        assert!(!x.is_empty() && x == y, "{f} differs");
    }
    let events = std::fs::read_to_string(a.path().join("events.csv")).unwrap();
    assert!(events.starts_with("t_s,event,body,other,speed_mps,impulse_n_s,detail\n"));
    assert!(events.contains(",capture,box,slider,"), "{events}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(a.path().join("metrics.json")).unwrap())
            .unwrap();
    assert_eq!(m["contacts"]["captures"], 1);
    // The resolved scenario replays alone: the docking interface is written inline.
    let back = Scenario::from_str_at(
        &std::fs::read_to_string(a.path().join("scenario.toml")).unwrap(),
        None,
    )
    .unwrap();
    assert_eq!(back.docking, s.docking);
}

#[test]
fn a_run_without_contacts_has_no_events_file_and_no_contacts_in_its_metrics() {
    let mut s = Scenario::load(Path::new("assets/scenarios/hold_noload.toml")).unwrap();
    s.file.duration_s = 1.0;
    s.file.metrics.peak_after_s = 0.0;
    let d = tempfile::tempdir().unwrap();
    std::fs::write(d.path().join("events.csv"), "stale").unwrap();
    std::fs::write(d.path().join("payloads.csv"), "stale").unwrap();
    slider_twin::run::run_to_dir(&s, d.path(), |_, _| {}).unwrap();
    assert!(!d.path().join("events.csv").exists());
    assert!(!d.path().join("payloads.csv").exists());
    let m = std::fs::read_to_string(d.path().join("metrics.json")).unwrap();
    assert!(!m.contains("contacts"), "{m}");
}

#[test]
fn the_docking_platform_is_the_ltu_slider_with_an_interface() {
    let (p, d) =
        Platform::load_with_docking(Path::new("assets/platform/slider_dock.toml")).unwrap();
    let mut ltu = Platform::ltu_slider();
    ltu.name = p.name.clone();
    assert_eq!(p, ltu);
    assert!(d.is_some());
    // Platform::load reads it too, without the interface.
    assert_eq!(
        Platform::load(Path::new("assets/platform/slider_dock.toml")).unwrap(),
        p
    );
}

fn refused(text: &str) -> String {
    match Scenario::from_str_at(text, Some(Path::new(DOCK_CARRY)))
        .and_then(|s| slider_twin::sim::check(&s))
    {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_contact_keys_are_refused_naming_key_and_value() {
    let text = std::fs::read_to_string(DOCK_CARRY).unwrap();
    let cases = [
        (
            "size_m = [3.0, 3.0]",
            "size_m = [3.0, 0.0]",
            "table.size_m[1]",
        ),
        (
            "mass_kg = 0.7   ",
            "mass_kg = -0.7  ",
            "free_payloads[0].mass_kg",
        ),
        (
            "payload = \"box\"\nat_s = 70.0",
            "payload = \"boxx\"\nat_s = 70.0",
            "releases[0].payload",
        ),
        ("at_s = 70.0", "at_s = 100.0", "releases[0].at_s"),
        (
            "edges = \"walls\"",
            "edges = \"walls\"\nrestitution = 2.0",
            "table.restitution",
        ),
    ];
    for (from, to, key) in cases {
        assert_eq!(text.matches(from).count(), 1, "{from}");
        let msg = refused(&text.replacen(from, to, 1));
        assert!(msg.contains(&format!("`{key}`")), "{key}: {msg}");
    }
    // The name `slider` is the Slider's (the reference and the release renamed with it).
    let renamed = (text.replace("name = \"box\"", "name = \"slider\""))
        .replace("payload = \"box\"", "payload = \"slider\"");
    let msg = refused(&renamed);
    assert!(msg.contains("`free_payloads[0].name`"), "{msg}");
    // An inline platform with a bad docking interface.
    let ltu = std::fs::read_to_string("assets/platform/slider_dock.toml").unwrap();
    let inline = text.replacen("platform = \"../platform/slider_dock.toml\"\n", "", 1)
        + "\n[platform]\n"
        + &ltu
            .replace("[[thrusters]]", "[[platform.thrusters]]")
            .replace("[docking]", "[platform.docking]")
            .replace("capture_speed_mps = 0.1", "capture_speed_mps = 20.0");
    let msg = refused(&inline);
    assert!(
        msg.contains("`platform.docking.capture_speed_mps` = 20.0"),
        "{msg}"
    );
}

#[test]
fn the_approach_reference_aims_the_docking_point_beyond_the_box() {
    let s = dock_carry();
    let r = &s.file.reference;
    // Box centre x = 0.5 m, half side 0.06 m, overshoot 0.03 m, docking point 0.2 m ahead
    // of the body origin, heading 0: the body origin goes to x = 0.27 m.
    let end = r.at(30.0);
    assert!((end.pose_in_world.x - (0.5 - 0.06 + 0.03 - 0.2)).abs() < 1e-12);
    assert_eq!((end.pose_in_world.y, end.pose_in_world.z), (0.0, 0.0));
    assert_eq!(end.vel_in_world.x, 0.0);
    assert_eq!(r.at(0.0).pose_in_world.x, -0.6);
    // Then the `after` waypoints.
    assert!((r.at(60.0).pose_in_world.y - 0.6).abs() < 1e-12);
    assert!((r.at(100.0).pose_in_world.x + 0.13).abs() < 1e-12);
    // Without a docking interface it cannot be resolved: refused, naming the key.
    let text = std::fs::read_to_string(DOCK_CARRY).unwrap().replacen(
        "../platform/slider_dock.toml",
        "../platform/slider.toml",
        1,
    );
    let msg = refused(&text);
    assert!(msg.contains("`reference.payload`"), "{msg}");
}
