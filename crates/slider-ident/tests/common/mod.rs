//! Recordings made for the tests: a closed-loop twin run of a perturbed scenario (the
//! "real" Slider), written as a ROS 2 bag in MCAP storage (the `mcap` crate's writer,
//! CDR by slider-record's encoder) as the lab's stack would record it: the measured pose
//! (motion capture with noise and latency, stamped on arrival) on `/slider/pose` at
//! each control tick, the reference on `/slider/reference`, and the valve states on
//! `/slider/valves` each time one switches (at physics-step times, each message valid
//! until the next); then imported by `slider_record::import` with the *nominal*
//! scenario, which is all identification is told, into a run directory.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use std::collections::BTreeMap;

use slider_core::actuation::pwm::Pwm;
use slider_core::msg::N_THRUSTERS;
use slider_core::scenario::Scenario;
use slider_record::cdr::Cdr;
use slider_record::ros::{
    Header, MultiArrayLayout, Pose, PoseStamped, Time, UInt8MultiArray, schema_text, topic,
    type_name as ty,
};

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

impl Truth {
    /// The nominal Slider (nothing perturbed) measured with `noise_std`, seeded.
    pub fn nominal(noise_std: [f64; 3], seed: u64) -> Self {
        Self {
            mass_scale: 1.0,
            thrust_factors: [1.0; N_THRUSTERS],
            latency_s: 0.0,
            torque_bias_nm: 0.0,
            noise_std,
            seed,
        }
    }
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

/// Runs the real Slider, records it as the bag `<dir>.mcap` and imports that into the
/// run directory `dir`.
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
    let dt = f.timing.physics_dt_s;
    let n = real.steps_per_tick();
    let mut pwm = Pwm::new(&f.pwm, dt, real.platform.thrust_max_n).unwrap();
    // the recording's clock starts at 1 s; times in integer nanoseconds
    let ns = |t_s: f64| 1_000_000_000 + (t_s * 1e9).round() as u64;
    let mut msgs: Vec<(&str, &str, u64, Vec<u8>)> = Vec::new();
    let pose = |t: u64, p: slider_core::msg::Vec3| {
        PoseStamped {
            header: Header {
                stamp: Time::from_ns(t as i64).unwrap(),
                frame_id: "world".into(),
            },
            pose: Pose::planar([p.x, p.y, p.z]),
        }
        .to_cdr()
    };
    let mut last_valves: Option<Vec<u8>> = None;
    for (k, r) in rows.iter().enumerate() {
        let t = ns(r.t_s);
        msgs.push((
            topic::POSE,
            ty::POSE_STAMPED,
            t,
            pose(t, r.measurement.pose_in_world),
        ));
        msgs.push((
            topic::REFERENCE,
            ty::POSE_STAMPED,
            t,
            pose(t, r.reference.pose_in_world),
        ));
        for j in 0..n {
            let v: Vec<u8> = pwm.step(&r.cmd).iter().map(|o| u8::from(*o)).collect();
            if last_valves.as_ref() != Some(&v) {
                let at = ns((k * n + j) as f64 * dt);
                let msg = UInt8MultiArray {
                    layout: MultiArrayLayout::one("valve", N_THRUSTERS),
                    data: v.clone(),
                }
                .to_cdr();
                msgs.push((topic::VALVES, ty::UINT8_ARRAY, at, msg));
                last_valves = Some(v);
            }
        }
    }
    msgs.sort_by_key(|m| m.2);
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .profile("ros2")
        .create(std::io::Cursor::new(Vec::new()))
        .unwrap();
    let mut channels: BTreeMap<&str, u16> = BTreeMap::new();
    for (seq, (topic, type_name, t, data)) in msgs.iter().enumerate() {
        let id = match channels.get(topic) {
            Some(id) => *id,
            None => {
                let text = schema_text(type_name).unwrap();
                let sc = w.add_schema(type_name, "ros2msg", text.as_bytes()).unwrap();
                let id = w.add_channel(sc, topic, "cdr", &BTreeMap::new()).unwrap();
                channels.insert(topic, id);
                id
            }
        };
        let header = mcap::records::MessageHeader {
            channel_id: id,
            sequence: seq as u32,
            log_time: *t,
            publish_time: *t,
        };
        w.write_to_known_channel(&header, data).unwrap();
    }
    w.finish().unwrap();
    let bag = dir.with_extension("mcap");
    std::fs::write(&bag, w.into_inner().into_inner()).unwrap();
    let imported =
        slider_record::import(&bag, &slider_record::ImportMap::default(), &nominal).unwrap();
    assert!(
        imported.report.warnings.is_empty(),
        "{:?}",
        imported.report.warnings
    );
    slider_record::write_run_dir(dir, &imported).unwrap();
}
