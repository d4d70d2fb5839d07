//! Export then import gives back the same log numbers, column by column. The log is made
//! by hand (every column different, heading crossing +pi, a measurement that lags and
//! repeats, payloads attached and detached, three gains), written by slider-core's
//! writer, exported to MCAP and imported again.
//!
//! Tolerances, from the formats: times go through integer nanoseconds (`t_s`,
//! `meas_t_s`: 0.5 ns); headings through a quaternion and back (`sin`, `cos`, `atan2`,
//! then unwrapping: 1e-12 rad); velocities through the body-frame twist of
//! `nav_msgs/Odometry` (a rotation and its inverse: 1e-12); every other number is an f64
//! carried bit for bit (tolerance 0).

mod common;

use slider_core::log::{COLUMNS, LogRow, write_log};
use slider_core::msg::*;
use slider_record::{ImportMap, export_mcap, import, write_run_dir};

fn row(k: usize) -> LogRow {
    let t = k as f64 * 0.1;
    let kf = k as f64;
    // measurement captured every other tick, 50 ms before it
    let mk = (k / 2 * 2) as f64;
    let theta = 3.0 + 0.05 * kf;
    let payloads = match k {
        10..=29 => "box",
        30..=34 => "box+disk",
        _ => "none",
    };
    LogRow {
        t_s: t,
        state: PlantState {
            t_s: t,
            pose_in_world: Vec3::new(0.1 + 0.01 * kf, -0.2 + 0.003 * kf * kf, theta),
            vel_in_world: Vec3::new(0.01, 0.006 * kf, 0.5),
            mass_kg: 4.5 + if k >= 10 { 0.7 } else { 0.0 },
            izz_com_kgm2: 0.1 + 1e-3 * kf,
            com_in_body_m: [0.001 * kf, -0.002],
        },
        reference: Reference {
            t_s: t,
            pose_in_world: Vec3::new(0.5, -0.25 * kf / 40.0, 2.9 + 0.04 * kf),
            vel_in_world: Vec3::zeros(),
            acc_in_world: Vec3::zeros(),
        },
        measurement: Measurement {
            t_s: mk * 0.1 - 0.05,
            pose_in_world: Vec3::new(0.1 + 0.01 * mk + 1e-4, -0.2, 3.0 + 0.05 * mk),
            vel_in_world: Vec3::new(-0.02, 0.03, 0.45 + 0.001 * mk),
        },
        error: TrackingError {
            e: Vec3::new(1e-3 * kf, -2e-3, 0.01),
            ed: Vec3::new(0.1, -0.1 * kf, 0.2),
        },
        bounds: BoundsNow {
            b: Vec3::new(0.7 - 0.01 * kf, 0.6, 1.2),
            b_dot: Vec3::zeros(),
            bd: Vec3::new(0.5, 0.5, 0.8 + 1e-3 * kf),
            bd_dot: Vec3::zeros(),
        },
        control: ControlOutput {
            tau_in_world: Vec3::new(1e-3 * kf, -0.25, 0.0125),
            gains: [Some(1.5 + kf), Some(2.0), Some(1e8), None, None, None],
            barrier_clamped: [
                k.is_multiple_of(3),
                false,
                true,
                false,
                k.is_multiple_of(5),
                false,
            ],
        },
        cmd: ThrustCmd {
            // every thruster and tick different, inside [0, 0.7] N
            thrust_n: std::array::from_fn(|l| 0.01 * (l + 1) as f64 + 0.001 * kf),
            wrench_achieved_in_body: Vec3::new(0.3, -0.1 * kf, 0.01),
            saturated: k.is_multiple_of(4),
            path: AllocPath::ActiveSet,
            solver_failures: (k % 3) as u32,
        },
        delivered: Delivered {
            thrust_n: std::array::from_fn(|l| {
                if (l + k).is_multiple_of(3) {
                    0.7
                } else {
                    0.07 * l as f64
                }
            }),
            wrench_in_body: Vec3::new(0.2, 0.1, -0.01 * kf),
        },
        payloads: payloads.into(),
    }
}

fn cells(path: &std::path::Path) -> Vec<Vec<String>> {
    let mut r = csv::Reader::from_path(path).unwrap();
    let h: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(h, COLUMNS);
    r.records()
        .map(|x| x.unwrap().iter().map(String::from).collect())
        .collect()
}

#[test]
fn export_then_import_gives_back_the_log() {
    let dir = tempfile::tempdir().unwrap();
    let run = dir.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    let rows: Vec<LogRow> = (0..40).map(row).collect();
    write_log(&run.join("log.csv"), &rows).unwrap();
    let bag = dir.path().join("run.mcap");
    export_mcap(&run, &bag).unwrap();
    // deterministic: the same bytes twice
    let again = dir.path().join("again.mcap");
    export_mcap(&run, &again).unwrap();
    assert_eq!(std::fs::read(&bag).unwrap(), std::fs::read(&again).unwrap());

    let imp = import(&bag, &ImportMap::default(), &common::base()).unwrap();
    assert!(imp.report.warnings.is_empty(), "{:?}", imp.report.warnings);
    let out = dir.path().join("imported");
    write_run_dir(&out, &imp).unwrap();
    let a = cells(&run.join("log.csv"));
    let b = cells(&out.join("log.csv"));
    assert_eq!(a.len(), b.len());
    for (k, (ra, rb)) in a.iter().zip(&b).enumerate() {
        for (c, name) in COLUMNS.iter().enumerate() {
            let (x, y) = (&ra[c], &rb[c]);
            let tol = match *name {
                "t_s" | "meas_t_s" => 0.5e-9 + 1e-15,
                "theta_rad" | "meas_theta_rad" | "theta_des_rad" => 1e-12,
                "vx_mps" | "vy_mps" | "omega_radps" | "meas_vx_mps" | "meas_vy_mps"
                | "meas_omega_radps" => 1e-12,
                _ => 0.0,
            };
            match (x.parse::<f64>(), y.parse::<f64>()) {
                (Ok(p), Ok(q)) if !matches!(*name, "payloads" | "barrier_clamped") => assert!(
                    (p - q).abs() <= tol,
                    "row {k} column {name}: {x} exported, {y} imported (tolerance {tol})"
                ),
                _ => assert_eq!(x, y, "row {k} column {name}"),
            }
        }
    }
    // the scenario describes the recording: ten-hertz ticks, the payload schedule
    let s = &imp.scenario.file;
    assert_eq!(s.timing.control_period_s, 0.1);
    assert_eq!(s.duration_s, 4.0);
    let ev: Vec<(String, f64, Option<f64>)> = s
        .events
        .iter()
        .map(|e| (e.payload.clone(), e.attach_s, e.detach_s))
        .collect();
    assert_eq!(ev.len(), 2);
    assert_eq!(ev[0].0, "box");
    assert!((ev[0].1 - 1.0).abs() < 1e-9 && (ev[0].2.unwrap() - 3.5).abs() < 1e-9);
    assert_eq!(ev[1].0, "disk");
    assert!((ev[1].1 - 3.0).abs() < 1e-9 && (ev[1].2.unwrap() - 3.5).abs() < 1e-9);
    // the scenario follows the recorded reference: one point per reference message at
    // its stamp (no two alike here, so none dropped), the same numbers as the log's
    match &s.reference {
        slider_core::scenario::ReferenceSpec::Recorded { points } => {
            assert_eq!(points.len(), 40);
            for (k, p) in points.iter().enumerate() {
                let r = row(k);
                assert!(
                    (p[0] - r.t_s).abs() <= 0.5e-9 + 1e-15,
                    "point {k} time {}",
                    p[0]
                );
                assert_eq!(p[1], r.reference.pose_in_world.x, "point {k} x");
                assert_eq!(p[2], r.reference.pose_in_world.y, "point {k} y");
                assert!(
                    (p[3] - r.reference.pose_in_world.z).abs() < 1e-12,
                    "point {k} heading"
                );
            }
        }
        other => panic!("the imported scenario's reference is {other:?}, not recorded"),
    }
    // the run directory reads back as any run's
    let rd = slider_core::rundir::read_run_dir(&out).unwrap();
    assert_eq!(rd.records.len(), 40);
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("import.json")).unwrap()).unwrap();
    assert_eq!(report["rows"], 40);
    assert_eq!(report["sources"]["true"], "/slider/true_odom");
    assert_eq!(report["sources"]["measured"], "/slider/odom");
}

/// A log written before the allocator's thrusts were logged (no `cmd_thr*` columns)
/// still exports: every topic but `/slider/thrust_cmd`, whose channel is left out, and
/// the other messages are the same bytes as the full log's.
#[test]
fn a_log_without_allocator_thrusts_exports_without_thrust_cmd() {
    let dir = tempfile::tempdir().unwrap();
    let rows: Vec<LogRow> = (0..12).map(row).collect();
    let full = dir.path().join("full");
    let old = dir.path().join("old");
    std::fs::create_dir_all(&full).unwrap();
    std::fs::create_dir_all(&old).unwrap();
    write_log(&full.join("log.csv"), &rows).unwrap();
    let n_old = COLUMNS.len() - slider_core::log::CMD_THRUST_COLUMNS.len();
    let text = std::fs::read_to_string(full.join("log.csv")).unwrap();
    let cut: String = text
        .lines()
        .map(|l| l.split(',').take(n_old).collect::<Vec<_>>().join(",") + "\n")
        .collect();
    std::fs::write(old.join("log.csv"), cut).unwrap();
    let read = |run: &std::path::Path| {
        let bag = run.join("x.mcap");
        export_mcap(run, &bag).unwrap();
        let bytes = std::fs::read(&bag).unwrap();
        let mut topics: Vec<(String, Vec<u8>)> = Vec::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            topics.push((m.channel.topic.clone(), m.data.to_vec()));
        }
        topics
    };
    let (a, b) = (read(&full), read(&old));
    let cmd: Vec<&(String, Vec<u8>)> = a.iter().filter(|m| m.0 == "/slider/thrust_cmd").collect();
    assert_eq!(cmd.len(), 12);
    assert!(b.iter().all(|m| m.0 != "/slider/thrust_cmd"));
    let rest: Vec<&(String, Vec<u8>)> = a.iter().filter(|m| m.0 != "/slider/thrust_cmd").collect();
    assert_eq!(rest.len(), b.len());
    for (x, y) in rest.iter().zip(&b) {
        assert_eq!(*x, y);
    }
}
