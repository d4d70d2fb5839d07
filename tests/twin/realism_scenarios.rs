//! The realism tables of a scenario: off by default (a scenario without them runs
//! exactly as before, and the same tables written out with neutral values, which do run
//! through the models, give the same bytes), and every new key with a bad value refused
//! with its key and value.

// Parallel fixed-size arrays (x, y, theta; eight thrusters) read more plainly with index
// loops, as in the library.

use crate::common;
use std::path::Path;

use slider_twin::log::write_csv;
use slider_twin::run::with_controller;
use slider_twin::scenario::Scenario;
use slider_twin::session::RunSession;

const TRACKING: &str = "tests/fixtures/base/tracking.toml";

fn tracking_text() -> String {
    common::without_measurement(&std::fs::read_to_string(TRACKING).unwrap())
}

/// The tracking fixture with `extra` appended, loaded and its stages built.
fn load(extra: &str) -> Result<Scenario, String> {
    let s = Scenario::from_str_at(
        &format!("{}\n{extra}", tracking_text()),
        Some(Path::new(TRACKING)),
    )
    .map_err(|e| e.to_string())?;
    slider_twin::sim::check(&s).map_err(|e| e.to_string())?;
    Ok(s)
}

fn csv_of(s: &Scenario) -> (Vec<u8>, RunSession<'static>) {
    let mut session = RunSession::new(s).unwrap();
    session.run_to_end().unwrap();
    assert!(session.stopped().is_none());
    let mut bytes = Vec::new();
    write_csv(&mut bytes, session.rows()).unwrap();
    (bytes, session)
}

/// Every new key, written out with its neutral value.
const ZEROED: &str = r#"
[measurement]
noise_std = [0.0, 0.0, 0.0]
rate_hz = 200.0
latency_s = 0.0
jitter_s = 0.0
jitter = "gaussian"
drop_probability = 0.0
velocity = "true"

[actuators]
thrust_scatter_rel_std = 0.0
thrust_factors = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
open_delay_s = 0.0
close_delay_s = 0.0
rise_time_constant_s = 0.0
fall_time_constant_s = 0.0
faults = []

[disturbances]
tilt_rad = [0.0, 0.0]
linear_drag_n_s_per_m = 0.0
angular_drag_n_m_s_per_rad = 0.0
pushes = []
"#;

#[test]
fn defaults_off_neutral_tables_run_the_models_and_give_the_same_bytes() {
    let plain = load("").unwrap();
    for kind in [
        slider_twin::control::ControllerKind::Blf,
        slider_twin::control::ControllerKind::Asmc,
    ] {
        let (reference, sim0) = csv_of(&with_controller(&plain, kind));
        let sim0 = sim0.sim();
        assert!(sim0.motion_capture().is_none() && sim0.actuators().is_none());
        for extra in [ZEROED, "[measurement]\n[actuators]\n[disturbances]\n"] {
            let s = with_controller(&load(extra).unwrap(), kind);
            let (bytes, session) = csv_of(&s);
            let sim = session.sim();
            // The models really ran: the motion capture took a sample every physics step.
            let mocap = sim
                .motion_capture()
                .expect("[measurement] builds the model");
            assert_eq!(mocap.stats().captured, 180 * 200);
            assert_eq!(mocap.stats().accepted, 180 * 200);
            assert!(sim.actuators().is_some());
            assert!(
                bytes == reference,
                "{kind:?}: neutral tables changed the log"
            );
        }
        // ... and a tiny nonzero parameter in each table does change it.
        for tiny in [
            "[measurement]\nnoise_std = [1e-9, 0.0, 0.0]\n",
            "[actuators]\nthrust_factors = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.999999]\n",
            "[disturbances]\nlinear_drag_n_s_per_m = 1e-6\n",
        ] {
            let (bytes, _) = csv_of(&with_controller(&load(tiny).unwrap(), kind));
            assert!(bytes != reference, "{tiny} changed nothing");
        }
    }
}

#[test]
fn without_a_measurement_model_the_controller_sees_the_truth() {
    let r = slider_twin::run::run(&load("").unwrap(), |_, _| {}).unwrap();
    for row in &r.rows {
        assert_eq!(row.measurement.pose_in_world, row.state.pose_in_world);
        assert_eq!(row.measurement.vel_in_world, row.state.vel_in_world);
        assert!((row.measurement.t_s - row.t_s).abs() < 1e-9);
    }
}

#[test]
fn the_log_has_the_measured_columns_after_the_existing_ones() {
    let cols = slider_twin::log::COLUMNS;
    let at = cols.iter().position(|c| *c == "barrier_clamped").unwrap();
    assert_eq!(
        &cols[at + 1..],
        &[
            "meas_t_s",
            "meas_x_m",
            "meas_y_m",
            "meas_theta_rad",
            "meas_vx_mps",
            "meas_vy_mps",
            "meas_omega_radps",
            "cmd_thr1",
            "cmd_thr2",
            "cmd_thr3",
            "cmd_thr4",
            "cmd_thr5",
            "cmd_thr6",
            "cmd_thr7",
            "cmd_thr8"
        ]
    );
    let s = load("[measurement]\nlatency_s = 0.3\nnoise_std = [0.01, 0.01, 0.01]\n").unwrap();
    let mut s = s;
    s.file.duration_s = 2.0;
    s.file.metrics.peak_after_s = 0.0;
    let r = slider_twin::run::run(&s, |_, _| {}).unwrap();
    let mut bytes = Vec::new();
    write_csv(&mut bytes, &r.rows).unwrap();
    let text = String::from_utf8(bytes).unwrap();
    let back = slider_twin::log::read_csv(&text, "t.csv").unwrap().records;
    assert_eq!(back.len(), 20);
    let row = text.lines().nth(10).unwrap();
    let fields: Vec<&str> = row.split(',').collect();
    assert_eq!(fields.len(), cols.len());
    let m = &r.rows[9].measurement;
    assert_eq!(fields[at + 1].parse::<f64>().unwrap(), m.t_s);
    assert_eq!(fields[at + 2].parse::<f64>().unwrap(), m.pose_in_world.x);
    assert_eq!(fields[at + 7].parse::<f64>().unwrap(), m.vel_in_world.z);
    // Row 9 is at 0.9 s; with 0.3 s latency its sample was captured at 0.6 s.
    assert!((m.t_s - 0.6).abs() < 1e-12);
}

fn refused(extra: &str) -> String {
    match load(extra) {
        Ok(_) => panic!("accepted but should be refused:\n{extra}"),
        Err(e) => e,
    }
}

fn assert_refused(extra: &str, parts: &[&str]) {
    let msg = refused(extra);
    for p in parts {
        assert!(
            msg.contains(p),
            "`{p}` missing from the error:\n{msg}\nfor:\n{extra}"
        );
    }
}

#[test]
fn bad_measurement_values_are_refused_with_key_and_value() {
    let m = |body: &str| format!("[measurement]\n{body}\n");
    for (body, parts) in [
        (
            "noise_std = [0.0, -0.1, 0.0]",
            &["measurement.noise_std[1]", "-0.1"][..],
        ),
        (
            "noise_std = [0.0, 0.0, 2.0]",
            &["measurement.noise_std[2]", "2"],
        ),
        ("rate_hz = 300.0", &["measurement.rate_hz", "300", "200"]),
        ("rate_hz = 0.0", &["measurement.rate_hz", "= 0"]),
        ("latency_s = -0.01", &["measurement.latency_s", "-0.01"]),
        ("latency_s = 11.0", &["measurement.latency_s", "11"]),
        ("jitter_s = 20.0", &["measurement.jitter_s", "20"]),
        ("jitter = \"cauchy\"", &["cauchy", "uniform", "gaussian"]),
        (
            "drop_probability = 1.5",
            &["measurement.drop_probability", "1.5"],
        ),
        ("velocity = \"estimated\"", &["estimated", "differentiated"]),
        (
            "velocity = \"differentiated\"",
            &["measurement.velocity_cutoff_hz", "missing"],
        ),
        (
            "velocity = \"differentiated\"\nvelocity_cutoff_hz = 0.0",
            &["measurement.velocity_cutoff_hz", "= 0"],
        ),
        (
            "velocity_cutoff_hz = 5.0",
            &["measurement.velocity_cutoff_hz", "5"],
        ),
        ("latency_s = nan", &["measurement.latency_s", "NaN"]),
        ("latency = 0.1", &["unknown field", "latency"]),
    ] {
        assert_refused(&m(body), parts);
    }
}

#[test]
fn bad_actuator_values_are_refused_with_key_and_value() {
    let a = |body: &str| format!("[actuators]\n{body}\n");
    let fault = |body: &str| format!("[actuators]\n[[actuators.faults]]\n{body}\n");
    let ok = "thruster = 3\nat_s = 10.0\nkind = \"stuck-closed\"\nallocation_knows = true";
    assert!(load(&fault(ok)).is_ok());
    for (text, parts) in [
        (
            a("thrust_scatter_rel_std = 0.6"),
            &["actuators.thrust_scatter_rel_std", "0.6"][..],
        ),
        (
            a("thrust_scatter_rel_std = -0.1"),
            &["actuators.thrust_scatter_rel_std", "-0.1"],
        ),
        (
            a("thrust_factors = [1.0, 1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0]"),
            &["actuators.thrust_factors[2]", "-1"],
        ),
        (
            a("thrust_factors = [1.0, 1.0, 1.0]"),
            &["thrust_factors", "3"],
        ),
        (
            a(
                "thrust_scatter_rel_std = 0.1\nthrust_factors = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0]",
            ),
            &["actuators.thrust_scatter_rel_std", "0.1", "thrust_factors"],
        ),
        (
            a("open_delay_s = -0.01"),
            &["actuators.open_delay_s", "-0.01"],
        ),
        (
            a("close_delay_s = 12.0"),
            &["actuators.close_delay_s", "12"],
        ),
        (
            a("rise_time_constant_s = -1.0"),
            &["actuators.rise_time_constant_s", "-1"],
        ),
        (
            a("fall_time_constant_s = 20.0"),
            &["actuators.fall_time_constant_s", "20"],
        ),
        (
            a("valve_delay_s = 0.1"),
            &["unknown field", "valve_delay_s"],
        ),
        (
            fault(&ok.replace("thruster = 3", "thruster = 9")),
            &["actuators.faults[0].thruster", "9"],
        ),
        (
            fault(&ok.replace("thruster = 3", "thruster = 0")),
            &["actuators.faults[0].thruster", "0"],
        ),
        (
            fault(&ok.replace("at_s = 10.0", "at_s = -1.0")),
            &["actuators.faults[0].at_s", "-1"],
        ),
        (
            fault(&ok.replace("at_s = 10.0", "at_s = 180.0")),
            &["actuators.faults[0].at_s", "180"],
        ),
        (
            fault(&format!("{ok}\nuntil_s = 5.0")),
            &["actuators.faults[0].until_s", "5", "later than"],
        ),
        (
            fault(&format!("{ok}\nuntil_s = 200.0")),
            &["actuators.faults[0].until_s", "200"],
        ),
        (
            fault(&ok.replace("stuck-closed", "exploded")),
            &["exploded", "stuck-closed", "stuck-open", "degraded"],
        ),
        (
            fault(&ok.replace("stuck-closed", "degraded")),
            &["actuators.faults[0].fraction", "missing"],
        ),
        (
            fault(&format!(
                "{}\nfraction = 1.5",
                ok.replace("stuck-closed", "degraded")
            )),
            &["actuators.faults[0].fraction", "1.5"],
        ),
        (
            fault(&format!("{ok}\nfraction = 0.5")),
            &["actuators.faults[0].fraction", "0.5", "degraded"],
        ),
        (
            fault(&ok.replace("\nallocation_knows = true", "")),
            &["missing field", "allocation_knows"],
        ),
        (
            fault(&format!("{ok}\ncolour = 1")),
            &["unknown field", "colour"],
        ),
        (
            format!(
                "[actuators]\n[[actuators.faults]]\n{ok}\n[[actuators.faults]]\n{}\n",
                ok.replace("at_s = 10.0", "at_s = 50.0")
            ),
            &["actuators.faults[1].at_s", "50", "faults[0]"],
        ),
    ] {
        assert_refused(&text, parts);
    }
    // Sequential faults of one thruster are fine.
    let two = format!(
        "[actuators]\n[[actuators.faults]]\n{ok}\nuntil_s = 20.0\n[[actuators.faults]]\n{}\n",
        ok.replace("at_s = 10.0", "at_s = 20.0")
    );
    assert!(load(&two).is_ok(), "{:?}", load(&two).err());
}

#[test]
fn bad_disturbance_values_are_refused_with_key_and_value() {
    let d = |body: &str| format!("[disturbances]\n{body}\n");
    let push = |body: &str| format!("[disturbances]\n[[disturbances.pushes]]\n{body}\n");
    let ok = "at_s = 10.0\nduration_s = 0.5\nforce_n = [1.0, 0.0]\npoint_in_body_m = [0.0, 0.1]";
    assert!(load(&push(ok)).is_ok());
    for (text, parts) in [
        (
            d("tilt_rad = [0.2, 0.0]"),
            &["disturbances.tilt_rad[0]", "0.2"][..],
        ),
        (
            d("tilt_rad = [0.0, -0.5]"),
            &["disturbances.tilt_rad[1]", "-0.5"],
        ),
        (
            d("linear_drag_n_s_per_m = -1.0"),
            &["disturbances.linear_drag_n_s_per_m", "-1"],
        ),
        (
            d("angular_drag_n_m_s_per_rad = 5000.0"),
            &["disturbances.angular_drag_n_m_s_per_rad", "5000"],
        ),
        (
            d("angular_drag_n_m_s_per_rad = inf"),
            &["disturbances.angular_drag_n_m_s_per_rad", "inf"],
        ),
        (
            d("tilt_force_n = [1.0, 0.0]"),
            &["unknown field", "tilt_force_n"],
        ),
        (
            push(&ok.replace("at_s = 10.0", "at_s = -1.0")),
            &["disturbances.pushes[0].at_s", "-1"],
        ),
        (
            push(&ok.replace("at_s = 10.0", "at_s = 180.0")),
            &["disturbances.pushes[0].at_s", "180"],
        ),
        (
            push(&ok.replace("duration_s = 0.5", "duration_s = 0.0")),
            &["disturbances.pushes[0].duration_s", "= 0"],
        ),
        (
            push(&ok.replace("at_s = 10.0", "at_s = 179.8")),
            &[
                "disturbances.pushes[0].duration_s",
                "0.5",
                "ends inside the run",
            ],
        ),
        (
            push(&ok.replace("[1.0, 0.0]", "[1.0, 1000.0]")),
            &["disturbances.pushes[0].force_n[1]", "1000"],
        ),
        (
            push(&ok.replace("[0.0, 0.1]", "[20.0, 0.1]")),
            &["disturbances.pushes[0].point_in_body_m[0]", "20"],
        ),
        (
            push(&ok.replace("duration_s = 0.5\n", "")),
            &["missing field", "duration_s"],
        ),
        (
            push(&format!("{ok}\nimpulse = 1.0")),
            &["unknown field", "impulse"],
        ),
    ] {
        assert_refused(&text, parts);
    }
}

/// All imperfections on at once, realistic magnitudes.
const REALISTIC: &str = r#"
[measurement]
noise_std = [0.001, 0.001, 0.002]
rate_hz = 100.0
latency_s = 0.05
jitter_s = 0.02
jitter = "gaussian"
drop_probability = 0.05
velocity = "differentiated"
velocity_cutoff_hz = 5.0

[actuators]
thrust_scatter_rel_std = 0.05
open_delay_s = 0.01
close_delay_s = 0.005
rise_time_constant_s = 0.01
fall_time_constant_s = 0.008

[[actuators.faults]]
thruster = 3
at_s = 120.0
kind = "degraded"
fraction = 0.5
allocation_knows = false

[disturbances]
tilt_rad = [0.001, -0.0005]
linear_drag_n_s_per_m = 0.05
angular_drag_n_m_s_per_rad = 0.001

[[disturbances.pushes]]
at_s = 60.0
duration_s = 0.3
force_n = [1.0, 0.5]
point_in_body_m = [0.2, 0.0]
"#;

#[test]
fn a_run_with_every_imperfection_is_deterministic() {
    let s = load(REALISTIC).unwrap();
    let (a, _) = csv_of(&s);
    let (b, _) = csv_of(&s);
    assert!(a == b, "two runs of one scenario differ");
    // Another seed draws other noise, jitter, drops and scatter.
    let mut other = s.clone();
    other.file.seed = 2;
    let (c, _) = csv_of(&other);
    assert!(a != c);
}

#[test]
fn the_largest_validated_values_run_to_the_end_without_a_non_finite_value() {
    for extra in [
        "[measurement]\nnoise_std = [1.0, 1.0, 1.0]\nvelocity = \"differentiated\"\nvelocity_cutoff_hz = 1e6\nlatency_s = 10.0\njitter_s = 10.0\njitter = \"gaussian\"\ndrop_probability = 0.9\n",
        "[measurement]\ndrop_probability = 1.0\n[actuators]\nthrust_factors = [2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0, 2.0]\n",
        "[actuators]\nthrust_scatter_rel_std = 0.5\nopen_delay_s = 10.0\nclose_delay_s = 10.0\nrise_time_constant_s = 10.0\nfall_time_constant_s = 10.0\n",
        "[disturbances]\ntilt_rad = [0.1, -0.1]\nlinear_drag_n_s_per_m = 1000.0\nangular_drag_n_m_s_per_rad = 1000.0\n[[disturbances.pushes]]\nat_s = 0.0\nduration_s = 180.0\nforce_n = [100.0, -100.0]\npoint_in_body_m = [10.0, -10.0]\n",
        "[disturbances]\ntilt_rad = [0.1, -0.1]\n[[disturbances.pushes]]\nat_s = 0.0\nduration_s = 180.0\nforce_n = [100.0, -100.0]\npoint_in_body_m = [10.0, -10.0]\n",
    ] {
        for kind in [
            slider_twin::control::ControllerKind::Blf,
            slider_twin::control::ControllerKind::Asmc,
        ] {
            let s = with_controller(&load(extra).unwrap(), kind);
            let mut session = RunSession::new(&s).unwrap();
            session.run_to_end().unwrap();
            assert!(
                session.stopped().is_none(),
                "{kind:?} {extra}: {:?}",
                session.stopped()
            );
            assert_eq!(session.rows().len(), 1800);
        }
    }
}

#[test]
fn delays_are_bounded_in_physics_steps_too() {
    // 10 s at a 10 us step would be 1e6 steps of history: refused, with key and value.
    use slider_twin::actuation::thrusters::{ActuatorConfig, Actuators};
    use slider_twin::mocap::{MeasurementConfig, MotionCapture};
    let m = MeasurementConfig {
        latency_s: 10.0,
        ..Default::default()
    };
    let e = MotionCapture::new(&m, 1e-5, 1).unwrap_err().to_string();
    assert!(
        e.contains("measurement.latency_s") && e.contains("10"),
        "{e}"
    );
    assert!(MotionCapture::new(&m, 0.005, 1).is_ok());
    let a = ActuatorConfig {
        close_delay_s: 10.0,
        ..Default::default()
    };
    let e = Actuators::new(&a, 0.7, 1e-5, 1).unwrap_err().to_string();
    assert!(
        e.contains("actuators.close_delay_s") && e.contains("10"),
        "{e}"
    );
    assert!(Actuators::new(&a, 0.7, 0.005, 1).is_ok());
}
