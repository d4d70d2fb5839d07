//! Regression tests for what the fuzz targets (`tests/fuzz_scenario.rs`,
//! `tests/fuzz_log.rs`) found, one per finding, each opening with its cause. The ones
//! marked `#[ignore]` wait for a fix outside the fuzzers' files (the reason names it);
//! remove the `ignore` and the matching entry of `KNOWN` in the fuzz target with the fix.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use slider_twin::log::{COLUMNS, read_csv};
use slider_twin::render::replay::{DEFAULT_TABLE_SIZE_M, Replay};
use slider_twin::scenario::Scenario;

fn hold_box() -> Scenario {
    Scenario::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/hold_box.toml"))
        .unwrap()
}

/// A two-row log with every column 0.5 except the ones given (`(column, [row0, row1])`).
fn log_with(overrides: &[(&str, [&str; 2])]) -> String {
    let mut s = COLUMNS.join(",") + "\n";
    for (k, t) in ["0", "0.1"].iter().enumerate() {
        let row: Vec<String> = COLUMNS
            .iter()
            .map(|c| {
                if let Some((_, v)) = overrides.iter().find(|(n, _)| n == c) {
                    return v[k].to_string();
                }
                match *c {
                    "t_s" => t.to_string(),
                    "payloads" => "box".into(),
                    "barrier_clamped" => "000000".into(),
                    _ => "0.5".into(),
                }
            })
            .collect();
        s += &row.join(",");
        s.push('\n');
    }
    s
}

fn replay_of(text: &str) -> Replay {
    let s = hold_box();
    let records = read_csv(text, "t.csv").unwrap().records;
    let mut r = Replay::empty(&s.run_info(), Vec::new(), DEFAULT_TABLE_SIZE_M);
    for rec in records {
        r.push(rec).unwrap();
    }
    r
}

#[test]
fn reference_log_of_the_helper_replays() {
    let r = replay_of(&log_with(&[]));
    let f = r.frame_at(0.05).unwrap();
    f.validate(&r.scene).unwrap();
}

/// Cause: `log::read_csv` checks the sign of the thrusts only; a log with a negative
/// bound (`b_x_m < 0`) is accepted and then every frame fails `FrameDesc::validate`
/// (`frame.bound_m ... must not be negative`), so `render` refuses it only at the first
/// frame and the viewer cannot show it. Fix in `src/log.rs`: refuse negative `b_*` and
/// `bd_*` cells like negative thrusts.
#[test]
fn negative_bound_in_log_is_refused_by_the_reader() {
    let text = log_with(&[("b_x_m", ["0.5", "-0.1"])]);
    let e = read_csv(&text, "t.csv").unwrap_err().to_string();
    assert!(e.contains("b_x_m") && e.contains("-0.1"), "{e}");
}

/// Cause: `log::read_csv` accepts any finite `mass_kg`; the replay divides the impulse
/// by it, so 0 or a denormal 5e-324 kg makes the HUD show `delta-V inf m/s` (NaN after a
/// zero-thrust row) and a negative mass a negative delta-V. Fix in `src/log.rs`: refuse a
/// `mass_kg` below a physical minimum (e.g. 1e-6 kg), not only `<= 0`.
#[test]
fn degenerate_mass_in_log_is_refused_by_the_reader() {
    for m in ["0", "-2", "5e-324"] {
        let text = log_with(&[("mass_kg", ["5.2", m])]);
        let e = read_csv(&text, "t.csv").unwrap_err().to_string();
        assert!(e.contains("mass_kg") && e.contains(m), "{e}");
    }
}

/// Cause: `Replay::frame_times` collects `floor((t1 - t0) fps) + 1` times into a Vec;
/// a log whose `t_s` jumps to 1e300 makes that `usize::MAX` (a "capacity overflow"
/// panic in `render`), and one spanning 1e10 s asks for 3e11 frames (an allocation
/// abort). Fix in `crates/slider-render/src/replay.rs`: refuse (or cap) frame counts above a limit
/// with a message naming the time range and fps, before allocating.
#[test]
fn huge_time_range_in_log_does_not_panic_the_renderer() {
    let text = log_with(&[("t_s", ["0", "1e300"])]);
    let Ok(records) = read_csv(&text, "t.csv").map(|r| r.records) else {
        return; // refused by the reader: fine too
    };
    let s = hold_box();
    let mut r = Replay::empty(&s.run_info(), Vec::new(), DEFAULT_TABLE_SIZE_M);
    for rec in records {
        r.push(rec).unwrap();
    }
    let n = catch_unwind(AssertUnwindSafe(|| r.frame_times(30.0, None, None).len()));
    assert!(
        matches!(n, Ok(n) if n <= 10_000_000),
        "frame_times panicked or asked for too many frames"
    );
}

/// Cause: `Replay::frame_at` interpolates poses as `a + (b - a) u`; two finite rows at
/// -1e308 and 1e308 overflow `b - a` to infinity, so the frame between them is not
/// finite and `FrameDesc::validate` refuses it. Fix in `crates/slider-render/src/replay.rs`
/// `lerp_pose`: `a * (1 - u) + b * u` (finite for finite ends and u in [0, 1]), or refuse
/// such magnitudes in the reader. The reader now refuses them (`|x| <= 1000 m`); the
/// replay is still checked with the records pushed directly.
#[test]
fn huge_opposite_poses_in_log_interpolate_finitely() {
    let text = log_with(&[("x_m", ["-1e308", "1e308"])]);
    let e = read_csv(&text, "t.csv").unwrap_err().to_string();
    assert!(
        e.contains("x_m") && e.contains("-1e308") && e.contains("line 2"),
        "{e}"
    );
    let mut records = read_csv(&log_with(&[]), "t.csv").unwrap().records;
    records[0].pose[0] = -1e308;
    records[1].pose[0] = 1e308;
    let s = hold_box();
    let mut r = Replay::empty(&s.run_info(), Vec::new(), DEFAULT_TABLE_SIZE_M);
    for rec in records {
        r.push(rec).unwrap();
    }
    let f = r.frame_at(0.05).unwrap();
    f.validate(&r.scene).unwrap();
}

/// Cause (fuzz finding): `log::read_csv` accepted any finite, increasing `t_s`, so a
/// log whose time column ramps to 1e300 was read and then asked the renderer for 8.7e302
/// video frames; likewise any finite position, speed, mass or thrust. Fix in
/// `crates/slider-core/src/log.rs`: every time, length, angle, rate, mass and force
/// column has a physical range (`MAX_LOG_DURATION_S` = 7 days, `MAX_LOG_POSITION_M`,
/// ...; README, log format), and the error names the column, the line and the value.
#[test]
fn log_time_ramping_to_1e300_is_refused_by_the_reader() {
    let text = log_with(&[("t_s", ["0", "1e300"])]);
    let e = read_csv(&text, "t.csv").unwrap_err().to_string();
    assert!(
        e.contains("t_s") && e.contains("1e300") && e.contains("line 3") && e.contains("604800"),
        "{e}"
    );
    // a ramp: every row after 7 days is refused at the first of them
    let mut s = COLUMNS.join(",") + "\n";
    let mut t = 1.0f64;
    let mut line = 1;
    let mut first_bad = None;
    while t < 1e300 {
        line += 1;
        if t > slider_twin::log::MAX_LOG_DURATION_S && first_bad.is_none() {
            first_bad = Some((line, t));
        }
        let row: Vec<String> = COLUMNS
            .iter()
            .map(|c| match *c {
                "t_s" => format!("{t}"),
                "payloads" => "box".into(),
                "barrier_clamped" => "000000".into(),
                _ => "0.5".into(),
            })
            .collect();
        s += &row.join(",");
        s.push('\n');
        t *= 1e10;
    }
    let (line, t) = first_bad.unwrap();
    assert_eq!((line, t), (3, 1e10));
    let e = read_csv(&s, "t.csv").unwrap_err().to_string();
    assert!(
        e.contains(&format!("line {line}")) && e.contains("10000000000"),
        "{e}"
    );
    // the longest accepted log still fits the renderer's frame limit at 30 fps
    let ok = log_with(&[("t_s", ["0", "604800"])]);
    let records = read_csv(&ok, "t.csv").unwrap().records;
    let hb = hold_box();
    let mut r = Replay::empty(&hb.run_info(), Vec::new(), DEFAULT_TABLE_SIZE_M);
    for rec in records {
        r.push(rec).unwrap();
    }
    assert_eq!(r.time_range(), (0.0, 604800.0));
}

#[test]
fn payload_mounted_1e308_m_away_is_refused() {
    // Cause: a payload's mounting point was only checked to be finite, so
    // `position_in_body_m = [1e308, 0]` was accepted and the run stopped at tick 0 with a
    // non-finite velocity (found with FUZZ_SEED=424242). Masses, sizes and offsets now
    // have physical ranges, and the error names the key and the value.
    let s = hold_box();
    let text = s.text.replace(
        "position_in_body_m = [0.10, 0.08]",
        "position_in_body_m = [1e308, 0.0]",
    );
    assert_ne!(text, s.text, "the fixture's box is at (0.10, 0.08)");
    let at = Some(Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/hold_box.toml"));
    let e = Scenario::from_str_at(&text, at.as_deref())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("payloads[0].position_in_body_m[0]") && e.contains("1e308"),
        "{e}"
    );
    for (from, to, key) in [
        ("mass_kg = 0.7", "mass_kg = 1e300", "payloads[0].mass_kg"),
        (
            "size_m = [0.20, 0.12]",
            "size_m = [0.20, 3.0]",
            "payloads[0].shape.size_m[1]",
        ),
    ] {
        let t = s.text.replacen(from, to, 1);
        assert_ne!(t, s.text, "{from}");
        let e = Scenario::from_str_at(&t, at.as_deref())
            .unwrap_err()
            .to_string();
        assert!(e.contains(key), "{e}");
    }
    // The largest accepted values run without a non-finite value.
    let t = s
        .text
        .replace(
            "position_in_body_m = [0.10, 0.08]",
            "position_in_body_m = [2.0, -2.0]",
        )
        .replacen("mass_kg = 0.7", "mass_kg = 100.0", 1)
        .replace("duration_s = 60.0", "duration_s = 2.0")
        .replace("peak_after_s = 15.0", "peak_after_s = 1.0");
    let big = Scenario::from_str_at(&t, at.as_deref()).unwrap();
    slider_twin::run::run(&big, |_, _| {}).unwrap();
}
