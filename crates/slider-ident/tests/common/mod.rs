//! Recordings made for the tests: a closed-loop twin run of a perturbed scenario (the
//! "real" Slider), written as `slider-twin import` would write a bag of it: the measured
//! pose (motion capture with noise and latency, stamped on arrival) in the pose columns,
//! velocities by central differences, the commanded valve states as open fractions
//! (`thr_l`), and the *nominal* scenario, which is all identification is told.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use slider_core::actuation::pwm::Pwm;
use slider_core::log::write_log;
use slider_core::msg::N_THRUSTERS;
use slider_core::scenario::Scenario;

pub fn tracking_path() -> PathBuf {
    // From the crate's own tests and from the root package's (tests/recordings_cli.rs).
    let here = Path::new(env!("CARGO_MANIFEST_DIR"));
    let root = here.join("assets/scenarios/tracking.toml");
    if root.is_file() {
        root
    } else {
        here.join("../../assets/scenarios/tracking.toml")
    }
}

/// The nominal scenario: tracking for `duration_s`, no payload events, no measurement,
/// disturbance or actuator model.
pub fn nominal_table(duration_s: f64) -> toml::Table {
    let mut t: toml::Table =
        toml::from_str(&std::fs::read_to_string(tracking_path()).unwrap()).unwrap();
    t.insert("duration_s".into(), toml::Value::Float(duration_s));
    t.insert("name".into(), toml::Value::String("recorded".into()));
    t.remove("events");
    t.remove("measurement");
    t.remove("disturbances");
    t.remove("actuators");
    t
}

pub fn scenario_of(t: &toml::Table) -> Scenario {
    Scenario::from_str_at(&toml::to_string(t).unwrap(), Some(&tracking_path())).unwrap()
}

/// The perturbation the test applies to the real Slider.
#[derive(Debug, Clone)]
pub struct Truth {
    pub mass_scale: f64,
    pub thrust_factors: [f64; N_THRUSTERS],
    pub latency_s: f64,
    pub torque_bias_nm: f64,
    pub noise_std: [f64; 3],
    pub seed: u64,
}

pub fn truth_table(nominal: &toml::Table, truth: &Truth) -> toml::Table {
    let s = scenario_of(nominal);
    let mut t: toml::Table = toml::from_str(&s.resolved_toml()).unwrap();
    let p = t.get_mut("platform").unwrap().as_table_mut().unwrap();
    let m = p["mass_kg"].as_float().unwrap();
    p.insert("mass_kg".into(), toml::Value::Float(m * truth.mass_scale));
    let arr = |v: &[f64]| toml::Value::Array(v.iter().map(|x| toml::Value::Float(*x)).collect());
    let mut act = toml::Table::new();
    act.insert("thrust_factors".into(), arr(&truth.thrust_factors));
    t.insert("actuators".into(), toml::Value::Table(act));
    let mut meas = toml::Table::new();
    meas.insert("latency_s".into(), toml::Value::Float(truth.latency_s));
    meas.insert("noise_std".into(), arr(&truth.noise_std));
    t.insert("measurement".into(), toml::Value::Table(meas));
    let mut dist = toml::Table::new();
    dist.insert(
        "torque_bias_nm".into(),
        toml::Value::Float(truth.torque_bias_nm),
    );
    t.insert("disturbances".into(), toml::Value::Table(dist));
    t.insert("seed".into(), toml::Value::Integer(truth.seed as i64));
    t
}

/// Runs the real Slider and writes the recording's run directory in `dir`.
pub fn make_recording(dir: &Path, duration_s: f64, truth: &Truth) {
    let nominal_t = nominal_table(duration_s);
    let nominal = scenario_of(&nominal_t);
    let real = Scenario::from_str_at(
        &toml::to_string(&truth_table(&nominal_t, truth)).unwrap(),
        None,
    )
    .unwrap();
    let rows = slider_sim::run::run(&real, |_, _| {}).unwrap().rows;
    let f = &real.file;
    let tmax = real.platform.thrust_max_n;
    let n = real.steps_per_tick();
    let mut pwm = Pwm::new(&f.pwm, f.timing.physics_dt_s, tmax).unwrap();
    let meas: Vec<[f64; 3]> = rows
        .iter()
        .map(|r| {
            let p = r.measurement.pose_in_world;
            [p.x, p.y, p.z]
        })
        .collect();
    let t: Vec<f64> = rows.iter().map(|r| r.t_s).collect();
    let mut out = Vec::with_capacity(rows.len());
    for (k, r) in rows.iter().enumerate() {
        let mut open = [0usize; N_THRUSTERS];
        for _ in 0..n {
            let v = pwm.step(&r.cmd);
            for l in 0..N_THRUSTERS {
                open[l] += v[l] as usize;
            }
        }
        let (a, b) = (k.saturating_sub(1), (k + 1).min(rows.len() - 1));
        let vel: [f64; 3] = std::array::from_fn(|i| (meas[b][i] - meas[a][i]) / (t[b] - t[a]));
        let mut row = r.clone();
        row.state.pose_in_world = meas[k].into();
        row.state.vel_in_world = vel.into();
        row.delivered.thrust_n = open.map(|o| o as f64 / n as f64 * tmax);
        row.measurement.t_s = r.t_s;
        out.push(row);
    }
    std::fs::create_dir_all(dir).unwrap();
    write_log(&dir.join("log.csv"), &out).unwrap();
    std::fs::write(dir.join("scenario.toml"), nominal.resolved_toml()).unwrap();
}
