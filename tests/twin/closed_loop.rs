//! Closed-loop runs of the shipped scenarios: position holding reaches the steady-state
//! bounds of section 5.1 with every load, the tracking scenario runs to the end with both
//! controllers, and a run is bit-for-bit deterministic.

use std::path::Path;

use slider_twin::control::ControllerKind;
use slider_twin::log::write_csv;
use slider_twin::run::{run, with_controller};
use slider_twin::scenario::Scenario;

fn load(p: &str) -> Scenario {
    Scenario::load(Path::new(p)).unwrap()
}

#[test]
fn position_holding_settles_inside_steady_state_bounds_with_every_load() {
    // Section 5.1: rho_ss = 0.07 m (x, y) and 0.4 rad; all three loads settle.
    for path in [
        "assets/scenarios/hold_noload.toml",
        "assets/scenarios/hold_box.toml",
        "assets/scenarios/hold_disk.toml",
    ] {
        let s = load(path);
        let r = run(&s, |_, _| {}).unwrap();
        let m = &r.metrics;
        let last = r.rows.last().unwrap();
        assert!(
            last.error.e.x.abs() < 0.07 && last.error.e.y.abs() < 0.07,
            "{path}: final error {:?}",
            last.error.e
        );
        assert!(
            last.error.e.z.abs() < 0.4,
            "{path}: final heading error {}",
            last.error.e.z
        );
        for (name, t) in [
            ("x", m.settle_time_s.x),
            ("y", m.settle_time_s.y),
            ("theta", m.settle_time_s.theta),
        ] {
            let t = t.unwrap_or_else(|| {
                panic!("{path}: {name} never settled inside its steady-state bound")
            });
            assert!(
                t < 0.75 * s.file.duration_s,
                "{path}: {name} settled only at {t} s"
            );
        }
        println!(
            "{path}: settle x {:?} y {:?} theta {:?}, rms {:?}, dv {:.3}",
            m.settle_time_s.x, m.settle_time_s.y, m.settle_time_s.theta, m.rms, m.delta_v_mps
        );
    }
}

#[test]
fn tracking_runs_to_the_end_with_both_controllers_and_finite_values() {
    let s = load("assets/scenarios/tracking.toml");
    for kind in [ControllerKind::Blf, ControllerKind::Asmc] {
        let r = run(&with_controller(&s, kind), |_, _| {}).unwrap();
        assert_eq!(r.rows.len(), 1800, "180 s at 10 Hz");
        assert!(r.rows.iter().all(|row| row.first_non_finite().is_none()));
        // The payload schedule of section 5.2 shows in the logged mass.
        let mass_at = |t: f64| {
            r.rows
                .iter()
                .find(|row| (row.t_s - t).abs() < 1e-9)
                .unwrap()
                .state
                .mass_kg
        };
        assert!((mass_at(30.0) - 4.528).abs() < 1e-12);
        assert!((mass_at(50.0) - 5.228).abs() < 1e-12);
        assert!((mass_at(90.0) - 4.528).abs() < 1e-12);
        assert!((mass_at(120.0) - 9.528).abs() < 1e-12);
        assert!((mass_at(170.0) - 4.528).abs() < 1e-12);
        let m = &r.metrics;
        assert!(m.delta_v_mps.is_finite() && m.delta_v_mps > 0.0);
        println!("{}", m.table());
    }
}

#[test]
fn same_scenario_same_bytes() {
    let mut s = load("assets/scenarios/tracking.toml");
    s.file.duration_s = 60.0;
    let bytes = || {
        let r = run(&s, |_, _| {}).unwrap();
        let mut out = Vec::new();
        write_csv(&mut out, &r.rows).unwrap();
        (out, r.metrics.to_json())
    };
    let (a, ma) = bytes();
    let (b, mb) = bytes();
    assert!(a.len() > 10_000);
    assert!(a == b, "two runs of the same scenario wrote different logs");
    assert_eq!(ma, mb);
}

#[test]
fn a_written_log_reads_back_to_the_same_numbers() {
    // Every column is checked by its header name against the row it came from (a writer
    // that put `bd` under `b_x_m` fails here), and every field of the reader's record
    // against the row (a reader that swapped two columns fails too).
    let mut s = load("assets/scenarios/tracking.toml");
    s.file.duration_s = 45.0; // the box goes on at 40 s
    let r = run(&s, |_, _| {}).unwrap();
    let mut out = Vec::new();
    write_csv(&mut out, &r.rows).unwrap();
    let text = std::str::from_utf8(&out).unwrap();

    let mut csv = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = csv.headers().unwrap().iter().map(String::from).collect();
    let records: Vec<csv::StringRecord> = csv.records().map(|r| r.unwrap()).collect();
    assert_eq!(records.len(), r.rows.len());
    for (row, rec) in r.rows.iter().zip(&records) {
        let cell = |name: &str| -> &str {
            let k = header
                .iter()
                .position(|h| h == name)
                .unwrap_or_else(|| panic!("no column {name}"));
            &rec[k]
        };
        let num =
            |name: &str| -> f64 { cell(name).parse().unwrap_or_else(|e| panic!("{name}: {e}")) };
        let v3 = |names: [&str; 3], v: &slider_twin::msg::Vec3| {
            for (n, x) in names.iter().zip(v.iter()) {
                assert_eq!(
                    num(n).to_bits(),
                    x.to_bits(),
                    "column {n} at t = {}",
                    row.t_s
                );
            }
        };
        assert_eq!(num("t_s"), row.t_s);
        v3(["x_m", "y_m", "theta_rad"], &row.state.pose_in_world);
        v3(["vx_mps", "vy_mps", "omega_radps"], &row.state.vel_in_world);
        v3(
            ["x_des_m", "y_des_m", "theta_des_rad"],
            &row.reference.pose_in_world,
        );
        v3(["e_x_m", "e_y_m", "e_theta_rad"], &row.error.e);
        v3(["ed_x_mps", "ed_y_mps", "ed_theta_radps"], &row.error.ed);
        v3(["b_x_m", "b_y_m", "b_theta_rad"], &row.bounds.b);
        v3(["bd_x_mps", "bd_y_mps", "bd_theta_radps"], &row.bounds.bd);
        v3(
            ["tau_x_n", "tau_y_n", "tau_theta_nm"],
            &row.control.tau_in_world,
        );
        v3(
            ["fx_body_n", "fy_body_n", "tz_body_nm"],
            &row.delivered.wrench_in_body,
        );
        v3(
            ["cmd_fx_body_n", "cmd_fy_body_n", "cmd_tz_body_nm"],
            &row.cmd.wrench_achieved_in_body,
        );
        v3(
            ["meas_x_m", "meas_y_m", "meas_theta_rad"],
            &row.measurement.pose_in_world,
        );
        v3(
            ["meas_vx_mps", "meas_vy_mps", "meas_omega_radps"],
            &row.measurement.vel_in_world,
        );
        assert_eq!(num("meas_t_s"), row.measurement.t_s);
        for l in 0..8 {
            assert_eq!(num(&format!("thr{}", l + 1)), row.delivered.thrust_n[l]);
            assert_eq!(num(&format!("cmd_thr{}", l + 1)), row.cmd.thrust_n[l]);
        }
        for j in 0..6 {
            let c = cell(&format!("gain{}", j + 1));
            match row.control.gains[j] {
                Some(g) => assert_eq!(c.parse::<f64>().unwrap(), g),
                None => assert_eq!(c, ""),
            }
        }
        assert_eq!(num("mass_kg"), row.state.mass_kg);
        assert_eq!(num("izz_com_kgm2"), row.state.izz_com_kgm2);
        assert_eq!(num("com_x_body_m"), row.state.com_in_body_m[0]);
        assert_eq!(num("com_y_body_m"), row.state.com_in_body_m[1]);
        assert_eq!(cell("payloads"), row.payloads);
        assert_eq!(
            cell("alloc_saturated"),
            if row.cmd.saturated { "1" } else { "0" }
        );
        assert_eq!(num("alloc_failures") as u32, row.cmd.solver_failures);
        let clamped: String = row
            .control
            .barrier_clamped
            .iter()
            .map(|c| if *c { '1' } else { '0' })
            .collect();
        assert_eq!(cell("barrier_clamped"), clamped);
    }
    // No column the test does not know of: a new column must be added here.
    assert_eq!(header.len(), 68, "{header:?}");

    let back = slider_twin::log::read_csv(text, "mem").unwrap().records;
    assert_eq!(back.len(), r.rows.len());
    for (a, b) in r.rows.iter().zip(&back) {
        assert_eq!(a.t_s, b.t_s);
        assert_eq!(a.state.pose_in_world.as_slice(), &b.pose[..]);
        assert_eq!(a.state.vel_in_world.as_slice(), &b.vel[..]);
        assert_eq!(a.reference.pose_in_world.as_slice(), &b.pose_des[..]);
        assert_eq!(a.error.e.as_slice(), &b.e[..]);
        assert_eq!(a.error.ed.as_slice(), &b.ed[..]);
        assert_eq!(a.bounds.b.as_slice(), &b.b[..]);
        assert_eq!(a.bounds.bd.as_slice(), &b.bd[..]);
        assert_eq!(a.control.tau_in_world.as_slice(), &b.tau[..]);
        assert_eq!(a.delivered.wrench_in_body.as_slice(), &b.wrench_body[..]);
        assert_eq!(a.delivered.thrust_n, b.thrust_n);
        assert_eq!(a.control.gains, b.gains);
        assert_eq!(Some(a.state.mass_kg), b.mass_kg);
        let names: Vec<String> = if a.payloads == "none" {
            vec![]
        } else {
            a.payloads.split('+').map(String::from).collect()
        };
        assert_eq!(names, b.payloads);
    }
    assert_eq!(back.last().unwrap().payloads, vec!["box".to_string()]);
    assert!(back.first().unwrap().payloads.is_empty());
}

// The paper's qualitative shape (BLF inside its bounds, ASMC outside, BLF better) is not
// a test: the controllers are tuned by the written protocol of `slider-twin calibrate`,
// and whether the twin then has the paper's shape is a finding the report prints
// (Conclusions), not something a test may require. The protocol itself is tested in
// tests/calibration.rs and src/calibrate/.

#[test]
fn the_remedy_bounds_the_gains_that_the_papers_law_lets_grow_under_saturation() {
    // The Remedy demo of the report: eps = 0.5 saturates the allocator on almost every
    // tick; with the paper's law K_5 grows past 1e7, with freeze_on_saturation it stays
    // at least 100 times lower, and the remedy is off unless asked for.
    // The pre-calibration tracking scenario (no disturbances), so that recalibrating the
    // shipped one does not change this test.
    let s = load("tests/fixtures/base/tracking.toml");
    let mut table: toml::Table = toml::from_str(&s.text).unwrap();
    let blf = table["blf"].as_table_mut().unwrap();
    blf.insert("eps".into(), toml::Value::Float(0.5));
    let text = toml::to_string(&table).unwrap();
    let at = Some(Path::new("tests/fixtures/base/tracking.toml"));
    let paper = Scenario::from_str_at(&text, at).unwrap();
    let blf = table["blf"].as_table_mut().unwrap();
    blf.insert(
        "remedy".into(),
        toml::Value::String("freeze_on_saturation".into()),
    );
    let fixed = Scenario::from_str_at(&toml::to_string(&table).unwrap(), at).unwrap();
    assert_eq!(
        paper.file.blf.remedy,
        slider_twin::control::blf::Remedy::None
    );
    let gmax = |s: &Scenario| {
        let m = run(s, |_, _| {}).unwrap().metrics;
        assert!(
            m.allocation.saturated_ticks > 1500,
            "{}",
            m.allocation.saturated_ticks
        );
        m.gains_max.iter().map(|g| g.unwrap()).fold(0.0, f64::max)
    };
    let (g_paper, g_fixed) = (gmax(&paper), gmax(&fixed));
    assert!(g_paper > 1e7, "paper's law: largest gain {g_paper:e}");
    assert!(
        g_fixed * 100.0 < g_paper,
        "remedy: {g_fixed:e} vs {g_paper:e}"
    );
}

#[test]
fn metrics_carry_the_controllers_invalid_input_count_only_when_it_is_known() {
    // A sound run counts 0 unusable controller inputs; metrics recomputed from a log
    // cannot know the count and say so (None, `null` in metrics.json).
    let s = load("assets/scenarios/hold_box.toml");
    let r = run(&s, |_, _| {}).unwrap();
    assert_eq!(r.metrics.controller_invalid_inputs, Some(0));
    assert!(
        r.metrics
            .to_json()
            .contains("\"controller_invalid_inputs\": 0")
    );
    let again = slider_twin::run::metrics_of(&s, &r.rows);
    assert_eq!(again.controller_invalid_inputs, None);
    assert!(
        again
            .to_json()
            .contains("\"controller_invalid_inputs\": null")
    );
}

#[test]
fn the_fixture_log_re_simulates_to_the_same_bytes_in_another_process() {
    // Determinism across processes (not only within one): the committed render fixture was
    // written by `slider-twin run tests/fixtures/short_run/source.toml`; running that
    // command again in a child process must give the same bytes for every file. A change
    // that alters the physics, the controller or the log format fails here (and then the
    // fixture and the goldens must be regenerated on purpose, see source.toml).
    let dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slider-twin"))
        .args([
            "run",
            "tests/fixtures/short_run/source.toml",
            "--out",
            dir.path().to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in ["log.csv", "metrics.json", "scenario.toml"] {
        let a = std::fs::read(dir.path().join(f)).unwrap();
        let b = std::fs::read(Path::new("tests/fixtures/short_run").join(f)).unwrap();
        assert!(a == b, "{f} differs from the committed fixture");
    }
}
