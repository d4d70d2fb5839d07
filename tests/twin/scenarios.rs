//! Every shipped scenario loads and runs; every class of bad input is refused with a
//! message naming the key and the value, before anything runs.

use std::path::Path;

use slider_twin::scenario::Scenario;

const TRACKING: &str = "tests/fixtures/base/tracking.toml";
const SHIPPED: &[&str] = &[
    "assets/scenarios/hold_noload.toml",
    "assets/scenarios/hold_box.toml",
    "assets/scenarios/hold_disk.toml",
    "assets/scenarios/tracking.toml",
];

fn tracking_text() -> String {
    std::fs::read_to_string(TRACKING).unwrap()
}

/// Loads modified tracking text and builds its stages; returns the error message (panics
/// if both succeed).
fn refused(text: &str) -> String {
    match Scenario::from_str_at(text, Some(Path::new(TRACKING)))
        .and_then(|s| slider_twin::sim::check(&s))
    {
        Ok(_) => panic!("scenario was accepted but should be refused:\n{text}"),
        Err(e) => e.to_string(),
    }
}

fn replace_once(text: &str, from: &str, to: &str) -> String {
    assert_eq!(
        text.matches(from).count(),
        1,
        "`{from}` must occur once in the fixture"
    );
    text.replacen(from, to, 1)
}

fn assert_names(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(
            msg.contains(p),
            "error message should contain `{p}`:\n{msg}"
        );
    }
}

#[test]
fn every_shipped_scenario_loads_and_runs_a_few_seconds() {
    for path in SHIPPED {
        let mut s = Scenario::load(Path::new(path)).unwrap_or_else(|e| panic!("{path}: {e}"));
        s.file.duration_s = 2.0;
        let r = slider_twin::run::run(&s, |_, _| {}).unwrap_or_else(|e| panic!("{path}: {e}"));
        assert_eq!(r.rows.len(), 20, "{path}: 2 s at 10 Hz");
    }
}

#[test]
fn unknown_keys_are_refused() {
    let t = tracking_text();
    assert_names(
        &refused(&format!("colour = \"red\"\n{t}")),
        &["unknown field", "colour"],
    );
    let msg = refused(&replace_once(
        &t,
        "[timing]\n",
        "[timing]\nphysics_hz = 200\n",
    ));
    assert_names(&msg, &["unknown field", "physics_hz"]);
    let msg = refused(&replace_once(&t, "[blf]\n", "[blf]\ngamma = 1.0\n"));
    assert_names(&msg, &["unknown field", "gamma"]);
}

#[test]
fn missing_keys_are_refused() {
    let t = tracking_text();
    assert_names(
        &refused(&replace_once(&t, "duration_s = 180.0\n", "")),
        &["missing field", "duration_s"],
    );
    let msg = refused(&replace_once(&t, "control_period_s = 0.1 ", "# "));
    assert_names(&msg, &["missing field", "control_period_s"]);
    assert_names(
        &refused(&replace_once(&t, "eps = 0.01 ", "# ")),
        &["missing field", "eps"],
    );
}

#[test]
fn zero_or_negative_masses_inertia_thrust_are_refused() {
    let t = tracking_text();
    let msg = refused(&replace_once(&t, "mass_kg = 0.7", "mass_kg = 0.0"));
    assert_names(&msg, &["payloads[0].mass_kg", "0"]);
    let msg = refused(&replace_once(&t, "mass_kg = 5.0", "mass_kg = -5.0"));
    assert_names(&msg, &["payloads[1].mass_kg", "-5"]);
    // An inline platform with bad numbers.
    let platform = std::fs::read_to_string("assets/platform/slider.toml").unwrap();
    let inline = |p: &str| {
        let body = t.replace("platform = \"../../../assets/platform/slider.toml\"\n", "");
        // Put the platform table last so its [[thrusters]] do not swallow other keys.
        let p = p.replace("[[thrusters]]", "[[platform.thrusters]]");
        let (head, thrusters) = p.split_once("[[platform.thrusters]]").unwrap();
        format!("{body}\n[platform]\n{head}\n[[platform.thrusters]]{thrusters}")
    };
    // Sanity: the inline form of the good platform loads.
    Scenario::from_str_at(&inline(&platform), Some(Path::new(TRACKING)))
        .expect("inline platform loads");
    let msg = refused(&inline(&replace_once(
        &platform,
        "mass_kg = 4.528",
        "mass_kg = -4.528",
    )));
    assert_names(&msg, &["mass_kg", "-4.528"]);
    let msg = refused(&inline(&replace_once(
        &platform,
        "izz_kgm2 = 0.1092",
        "izz_kgm2 = 0.0",
    )));
    assert_names(&msg, &["izz_kgm2", "0"]);
    let msg = refused(&inline(&replace_once(
        &platform,
        "thrust_max_n = 0.7",
        "thrust_max_n = 0.0",
    )));
    assert_names(&msg, &["thrust_max_n", "0"]);
}

#[test]
fn zero_or_negative_rates_and_periods_are_refused() {
    let t = tracking_text();
    let cases = [
        (
            "physics_dt_s = 0.005",
            "physics_dt_s = 0.0",
            "timing.physics_dt_s",
            "0",
        ),
        (
            "control_period_s = 0.1",
            "control_period_s = -0.1",
            "timing.control_period_s",
            "-0.1",
        ),
        (
            "\nperiod_s = 0.1 ",
            "\nperiod_s = 0.0 ",
            "pwm.period_s",
            "0",
        ),
        ("duration_s = 180.0", "duration_s = 0.0", "duration_s", "0"),
        (
            "alpha = [0.05, 0.05, 0.05]",
            "alpha = [0.05, -0.05, 0.05]",
            "bounds.alpha[1]",
            "-0.05",
        ),
        (
            "period_s = 60.0",
            "period_s = -60.0",
            "reference.period_s",
            "-60",
        ),
    ];
    for (from, to, key, value) in cases {
        assert_names(&refused(&replace_once(&t, from, to)), &[key, value]);
    }
    // A control period that is not a whole number of physics steps.
    let msg = refused(&replace_once(
        &t,
        "control_period_s = 0.1",
        "control_period_s = 0.1234",
    ));
    assert_names(
        &msg,
        &["timing.control_period_s", "0.1234", "integer multiple"],
    );
    // Gains are positive.
    let msg = refused(&replace_once(
        &t,
        "eta = [0.1, 0.1, 0.1, 0.1, 0.1, 0.1]",
        "eta = [0.1, 0.1, 0.1, 0.0, 0.1, 0.1]",
    ));
    assert_names(&msg, &["blf.eta[3]", "0"]);
}

#[test]
fn min_on_time_longer_than_pwm_period_is_refused() {
    let msg = refused(&replace_once(
        &tracking_text(),
        "min_on_time_s = 0.01",
        "min_on_time_s = 0.2",
    ));
    assert_names(&msg, &["pwm.min_on_time_s", "0.2", "pwm.period_s = 0.1"]);
}

#[test]
fn non_finite_numbers_are_refused() {
    let t = tracking_text();
    let msg = refused(&replace_once(&t, "eps = 1e8 ", "eps = nan "));
    assert_names(&msg, &["blf.eps", "NaN", "finite"]);
    let msg = refused(&replace_once(&t, "radius_m = 0.6", "radius_m = inf"));
    assert_names(&msg, &["reference.radius_m", "inf", "finite"]);
    let msg = refused(&replace_once(
        &t,
        "rho_ss = [0.07, 0.07, 0.4]",
        "rho_ss = [0.07, -inf, 0.4]",
    ));
    assert_names(&msg, &["bounds.rho_ss[1]", "-inf"]);
}

#[test]
fn initial_error_outside_its_initial_bound_is_refused() {
    let t = tracking_text();
    // circle starts at (0.6, 0): x = -0.2 gives |e_x(0)| = 0.8 > rho0 = 0.7
    let msg = refused(&replace_once(
        &t,
        "pose = [0.35, -0.15, 0.4]",
        "pose = [-0.20, -0.15, 0.4]",
    ));
    assert_names(
        &msg,
        &[
            "initial.pose[0]",
            "-0.2",
            "0.800000",
            "rho0[0] = 0.7",
            "Eq. 6a",
        ],
    );
    let msg = refused(&replace_once(
        &t,
        "pose = [0.35, -0.15, 0.4]",
        "pose = [0.35, -0.15, 1.3]",
    ));
    assert_names(&msg, &["initial.pose[2]", "1.3"]);
    // circle's initial velocity is (0, 0.0628): vy = 0.6 gives |de_y| = 0.537 > 0.5
    let msg = refused(&replace_once(
        &t,
        "velocity = [0.0, 0.0, 0.0]",
        "velocity = [0.0, 0.6, 0.0]",
    ));
    assert_names(
        &msg,
        &["initial.velocity[1]", "0.6", "rho0_d[1] = 0.5", "Eq. 6b"],
    );
}

#[test]
fn payload_events_that_overlap_or_leave_the_run_are_refused() {
    let t = tracking_text();
    let extra = "\n[[events]]\npayload = \"box\"\nattach_s = 80.0\ndetach_s = 95.0\n";
    let msg = refused(&format!("{t}{extra}"));
    assert_names(&msg, &["events[2].attach_s", "80", "events[0]", "box"]);
    // Same payload, not overlapping: accepted.
    let ok = format!("{t}\n[[events]]\npayload = \"box\"\nattach_s = 160.0\ndetach_s = 170.0\n");
    Scenario::from_str_at(&ok, Some(Path::new(TRACKING)))
        .expect("disjoint events of one payload are fine");
    let msg = refused(&replace_once(&t, "detach_s = 150.0", "detach_s = 200.0"));
    assert_names(&msg, &["events[1].detach_s", "200", "duration_s = 180"]);
    let msg = refused(&replace_once(&t, "attach_s = 40.0", "attach_s = -1.0"));
    assert_names(&msg, &["events[0].attach_s", "-1"]);
    let msg = refused(&replace_once(&t, "detach_s = 87.0", "detach_s = 30.0"));
    assert_names(&msg, &["events[0].detach_s", "30", "later than"]);
    let msg = refused(&replace_once(
        &t,
        "payload = \"disk\"",
        "payload = \"crate\"",
    ));
    assert_names(&msg, &["events[1].payload", "crate", "box", "disk"]);
}

/// Regression: an event whose attach and detach fall on the same physics step
/// used to leave the payload on for the rest of the run (detach ran first, then attach).
#[test]
fn same_step_attach_and_detach_is_refused() {
    let t = tracking_text();
    // dt = 0.005 s: 40.001 s and 40.004 s both act at step 8001
    let msg = refused(&replace_once(
        &t,
        "attach_s = 40.0\ndetach_s = 87.0",
        "attach_s = 40.001\ndetach_s = 40.004",
    ));
    assert_names(
        &msg,
        &["events[0].detach_s", "40.004", "at least one physics step"],
    );
}

#[test]
fn durations_must_be_whole_ticks_and_bounded() {
    let t = tracking_text();
    let msg = refused(&replace_once(
        &t,
        "duration_s = 180.0",
        "duration_s = 180.06",
    ));
    assert_names(
        &msg,
        &["duration_s", "180.06", "whole number of control periods"],
    );
    let msg = refused(&replace_once(&t, "duration_s = 180.0", "duration_s = 1e17"));
    assert_names(&msg, &["duration_s", "1e17", "at most 3600 s"]);
    // an hour at 1 kHz control is 3.6e6 ticks, beyond the tick limit
    let fast = replace_once(&t, "duration_s = 180.0", "duration_s = 3600.0");
    let fast = replace_once(&fast, "physics_dt_s = 0.005", "physics_dt_s = 0.001");
    let fast = replace_once(&fast, "control_period_s = 0.1", "control_period_s = 0.001");
    let msg = refused(&fast);
    assert_names(
        &msg,
        &["duration_s", "3600.0", "at most 1000000 control ticks"],
    );
    // peaks after the start of the last tick would cover nothing
    let msg = refused(&replace_once(
        &t,
        "peak_after_s = 15.0",
        "peak_after_s = 179.95",
    ));
    assert_names(&msg, &["metrics.peak_after_s", "179.95", "179.9"]);
}

#[test]
fn names_used_in_paths_and_logs_are_plain() {
    let t = tracking_text();
    let msg = refused(&replace_once(
        &t,
        "name = \"tracking\"",
        "name = \"../../etc\"",
    ));
    assert_names(&msg, &["`name`", "../../etc", "plain name"]);
    let msg = refused(&replace_once(&t, "name = \"tracking\"", "name = \"\""));
    assert_names(&msg, &["`name`", "\"\""]);
    let msg = refused(
        &replace_once(&t, "name = \"box\"", "name = \"box+lid\"")
            .replace("payload = \"box\"", "payload = \"box+lid\""),
    );
    assert_names(&msg, &["payloads[0].name", "box+lid"]);
    let msg = refused(
        &replace_once(&t, "name = \"disk\"", "name = \"none\"")
            .replace("payload = \"disk\"", "payload = \"none\""),
    );
    assert_names(&msg, &["payloads[1].name", "none"]);
}

/// Regression: a bad key inside an inline platform table used to give serde's
/// "did not match any variant of untagged enum" without the key.
#[test]
fn inline_platform_errors_name_the_key() {
    let t = tracking_text().replace("platform = \"../../../assets/platform/slider.toml\"\n", "");
    let platform = std::fs::read_to_string("assets/platform/slider.toml").unwrap();
    let inline = |p: &str| {
        let p = p.replace("[[thrusters]]", "[[platform.thrusters]]");
        let (head, thrusters) = p.split_once("[[platform.thrusters]]").unwrap();
        format!("{t}\n[platform]\n{head}\n[[platform.thrusters]]{thrusters}")
    };
    let msg = refused(&inline(
        &platform.replace("thrust_max_n = 0.7", "thrust_max_n = 0.7\nvalve_count = 8"),
    ));
    assert_names(&msg, &["inline [platform]", "unknown field", "valve_count"]);
    let msg = refused(&inline(&platform.replace("izz_kgm2 = 0.1092\n", "")));
    assert_names(&msg, &["inline [platform]", "missing field", "izz_kgm2"]);
    let msg = refused(&t.replace("seed = 1\n", "seed = 1\nplatform = 7\n"));
    assert_names(&msg, &["platform", "a path (a string) or an inline table"]);
}

/// Regression: a platform name with a control character made the resolved
/// scenario.toml unparsable (debug-formatted strings are not TOML).
#[test]
fn resolved_scenario_survives_odd_platform_names() {
    let t = tracking_text().replace("platform = \"../../../assets/platform/slider.toml\"\n", "");
    let platform = std::fs::read_to_string("assets/platform/slider.toml")
        .unwrap()
        .replace(
            "name = \"LTU Slider\"",
            "name = \"LTU \\u007f Slider \\\"2\\\" \\u0000\"",
        )
        .replace("[[thrusters]]", "[[platform.thrusters]]");
    let (head, thrusters) = platform.split_once("[[platform.thrusters]]").unwrap();
    let text = format!("{t}\n[platform]\n{head}\n[[platform.thrusters]]{thrusters}");
    let s = Scenario::from_str_at(&text, Some(Path::new(TRACKING))).unwrap();
    let again = Scenario::from_str_at(&s.resolved_toml(), None).unwrap();
    assert_eq!(again.platform, s.platform);
    assert!(again.platform.name.contains('\u{7f}'));
}
