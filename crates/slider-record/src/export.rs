//! `export`: a run directory (twin or imported) as an MCAP file with the interface topics
//! of [`crate::ros::topic`], CDR-encoded, schemas as `ros2msg` text, so Foxglove,
//! PlotJuggler and rosbags open it. One message per log row on each topic (payload
//! events only where the attached set changes), log and publish time `t_s` in ns.
//!
//! Inputs: `log.csv` (checked by `read_log`, then read column by column). Output: the
//! file, the same bytes for the same log (no compression, no wall clock). Limits: the
//! valves are derived (`thr > 0`); `/slider/thrust_cmd` comes from the `cmd_thr*` columns
//! and is left out for a log written before they were added.

use std::collections::BTreeMap;
use std::io::{Cursor, Write};
use std::path::Path;

use slider_core::log::{CMD_THRUST_COLUMNS, LogReadError, read_log};

use crate::cdr::Cdr;
use crate::ros::{
    Float64MultiArray, Header, MultiArrayLayout, Odometry, Pose, PoseStamped, StringMsg, Time,
    UInt8MultiArray, Vector3, Wrench, WrenchStamped, schema_text, topic, type_name as ty,
};

/// Why a run cannot be exported.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The run's `log.csv` cannot be read.
    #[error(transparent)]
    Log(#[from] LogReadError),
    /// The log lacks a documented column.
    #[error("log {path}: missing column `{column}` (export needs every documented column)")]
    MissingColumn {
        /// The log file.
        path: String,
        /// The column's name.
        column: String,
    },
    /// A numeric cell does not parse.
    #[error("log {path}, line {line}: `{column}` = {value:?} is not a number")]
    BadCell {
        /// The log file.
        path: String,
        /// The line of the file (1-based, the header is line 1).
        line: u64,
        /// The column's name.
        column: String,
        /// The cell as written.
        value: String,
    },
    /// A time (`t_s` or `meas_t_s`) is not finite or beyond a ROS `Time`'s `int32` seconds.
    #[error("log {path}: `t_s` = {t_s} s cannot be a ROS time")]
    Time {
        /// The log file.
        path: String,
        /// The time (s).
        t_s: f64,
    },
    /// The MCAP writer failed; its message.
    #[error("MCAP writer: {0}")]
    Mcap(String),
    /// The MCAP file cannot be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The output file.
        path: String,
        /// The I/O error.
        reason: String,
    },
}

/// One log row, every column by name (text cells as text).
struct Row {
    num: BTreeMap<&'static str, f64>,
    payloads: String,
    clamped: String,
}

fn read_rows(log: &Path) -> Result<Vec<Row>, ExportError> {
    // the documented checks (ranges, order) first
    read_log(log)?;
    let shown = log.display().to_string();
    let text = std::fs::read_to_string(log).map_err(|e| LogReadError::Read {
        path: shown.clone(),
        reason: e.to_string(),
    })?;
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .from_reader(text.as_bytes());
    let headers = rdr
        .headers()
        .map_err(|e| LogReadError::Read {
            path: shown.clone(),
            reason: e.to_string(),
        })?
        .clone();
    let mut idx = BTreeMap::new();
    let has = |c: &str| headers.iter().any(|h| h.trim() == c);
    // the allocator's thrusts: all eight or none (a log from before they were logged)
    let cmd_thrusts = CMD_THRUST_COLUMNS.iter().any(|c| has(c));
    for c in slider_core::log::COLUMNS {
        if !cmd_thrusts && CMD_THRUST_COLUMNS.contains(c) {
            continue;
        }
        let i = headers.iter().position(|h| h.trim() == *c).ok_or_else(|| {
            ExportError::MissingColumn {
                path: shown.clone(),
                column: (*c).into(),
            }
        })?;
        idx.insert(*c, i);
    }
    let mut out = Vec::new();
    for rec in rdr.records() {
        let Ok(rec) = rec else { break };
        let line = rec.position().map(|p| p.line()).unwrap_or(0);
        let cell = |c: &str| rec.get(idx[c]).unwrap_or("").trim().to_string();
        if rec.len() < headers.len() {
            // the truncated last line read_log dropped
            break;
        }
        let mut num = BTreeMap::new();
        for c in idx.keys() {
            if matches!(*c, "payloads" | "barrier_clamped") {
                continue;
            }
            let s = cell(c);
            if s.is_empty() && c.starts_with("gain") {
                continue;
            }
            let v: f64 = s.parse().map_err(|_| ExportError::BadCell {
                path: shown.clone(),
                line,
                column: (*c).into(),
                value: s.clone(),
            })?;
            num.insert(*c, v);
        }
        out.push(Row {
            num,
            payloads: cell("payloads"),
            clamped: cell("barrier_clamped"),
        });
    }
    Ok(out)
}

fn time(t_s: f64) -> Option<(Time, u64)> {
    let t = Time::from_s(t_s)?;
    Some((t, u64::try_from(t.as_ns()).unwrap_or(0)))
}

fn header(stamp: Time, frame: &str) -> Header {
    Header {
        stamp,
        frame_id: frame.into(),
    }
}

fn f64_array(label: &str, data: Vec<f64>) -> Vec<u8> {
    Float64MultiArray {
        layout: MultiArrayLayout::one(label, data.len()),
        data,
    }
    .to_cdr()
}

fn odom(stamp: Time, p: [f64; 3], v_world: [f64; 3]) -> Vec<u8> {
    Odometry::planar(stamp, p, v_world).to_cdr()
}

fn wrench(stamp: Time, frame: &str, w: [f64; 3]) -> Vec<u8> {
    WrenchStamped {
        header: header(stamp, frame),
        wrench: Wrench {
            force: Vector3 {
                x: w[0],
                y: w[1],
                z: 0.0,
            },
            torque: Vector3 {
                x: 0.0,
                y: 0.0,
                z: w[2],
            },
        },
    }
    .to_cdr()
}

/// The topics [`export_mcap`] writes, in channel order, with their types
/// ([`topic::THRUST_CMD`] only for a log with the `cmd_thr*` columns).
pub const EXPORTED: &[(&str, &str)] = &[
    (topic::TRUE_POSE, ty::POSE_STAMPED),
    (topic::TRUE_ODOM, ty::ODOMETRY),
    (topic::POSE, ty::POSE_STAMPED),
    (topic::ODOM, ty::ODOMETRY),
    (topic::REFERENCE, ty::POSE_STAMPED),
    (topic::THRUST_CMD, ty::FLOAT64_ARRAY),
    (topic::THRUST, ty::FLOAT64_ARRAY),
    (topic::VALVES, ty::UINT8_ARRAY),
    (topic::WRENCH_CMD, ty::WRENCH_STAMPED),
    (topic::TAU, ty::WRENCH_STAMPED),
    (topic::WRENCH, ty::WRENCH_STAMPED),
    (topic::BOUNDS, ty::FLOAT64_ARRAY),
    (topic::ERRORS, ty::FLOAT64_ARRAY),
    (topic::GAINS, ty::FLOAT64_ARRAY),
    (topic::MASS, ty::FLOAT64_ARRAY),
    (topic::STATUS, ty::UINT8_ARRAY),
    (topic::PAYLOAD, ty::STRING),
];

/// MCAP bytes of the run whose `log.csv` is `log`.
pub fn export_mcap_bytes(log: &Path) -> Result<Vec<u8>, ExportError> {
    let rows = read_rows(log)?;
    let shown = log.display().to_string();
    let mcap_err = |e: mcap::McapError| ExportError::Mcap(e.to_string());
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .profile("ros2")
        .library("slider-twin export")
        .create(Cursor::new(Vec::new()))
        .map_err(mcap_err)?;
    let mut channels = BTreeMap::new();
    let mut schemas = BTreeMap::new();
    let cmd_thrusts = rows
        .first()
        .is_some_and(|r| r.num.contains_key(CMD_THRUST_COLUMNS[0]));
    for (name, type_name) in EXPORTED {
        if *name == topic::THRUST_CMD && !cmd_thrusts {
            continue;
        }
        let sid = match schemas.get(type_name) {
            Some(s) => *s,
            None => {
                let text = schema_text(type_name).unwrap_or_default();
                let s = w
                    .add_schema(type_name, "ros2msg", text.as_bytes())
                    .map_err(mcap_err)?;
                schemas.insert(*type_name, s);
                s
            }
        };
        let cid = w
            .add_channel(sid, name, "cdr", &BTreeMap::new())
            .map_err(mcap_err)?;
        channels.insert(*name, (cid, 0u32));
    }
    let mut attached: Vec<String> = Vec::new();
    for r in &rows {
        let n = |c: &str| r.num.get(c).copied().unwrap_or(0.0);
        let tri = |a: &str, b: &str, c: &str| [n(a), n(b), n(c)];
        let t_s = n("t_s");
        let (stamp, log_ns) = time(t_s).ok_or(ExportError::Time {
            path: shown.clone(),
            t_s,
        })?;
        let meas_t = n("meas_t_s");
        let (meas_stamp, _) = time(meas_t).ok_or(ExportError::Time {
            path: shown.clone(),
            t_s: meas_t,
        })?;
        let pose = tri("x_m", "y_m", "theta_rad");
        let vel = tri("vx_mps", "vy_mps", "omega_radps");
        let mpose = tri("meas_x_m", "meas_y_m", "meas_theta_rad");
        let mvel = tri("meas_vx_mps", "meas_vy_mps", "meas_omega_radps");
        let thr: Vec<f64> = (1..=8).map(|l| n(&format!("thr{l}"))).collect();
        let gains: Vec<f64> = (1..=6)
            .map_while(|j| r.num.get(format!("gain{j}").as_str()).copied())
            .collect();
        let clamped: Vec<u8> = r.clamped.bytes().map(|b| u8::from(b == b'1')).collect();
        let mut status = vec![
            u8::from(n("alloc_saturated") != 0.0),
            n("alloc_failures").clamp(0.0, 255.0) as u8,
        ];
        status.extend(clamped.iter().copied().chain(std::iter::repeat(0)).take(6));
        let mut msgs: Vec<(&str, Vec<u8>)> = vec![
            (
                topic::TRUE_POSE,
                PoseStamped {
                    header: header(stamp, "world"),
                    pose: Pose::planar(pose),
                }
                .to_cdr(),
            ),
            (topic::TRUE_ODOM, odom(stamp, pose, vel)),
            (
                topic::POSE,
                PoseStamped {
                    header: header(meas_stamp, "world"),
                    pose: Pose::planar(mpose),
                }
                .to_cdr(),
            ),
            (topic::ODOM, odom(meas_stamp, mpose, mvel)),
            (
                topic::REFERENCE,
                PoseStamped {
                    header: header(stamp, "world"),
                    pose: Pose::planar(tri("x_des_m", "y_des_m", "theta_des_rad")),
                }
                .to_cdr(),
            ),
            (topic::THRUST, f64_array("thruster", thr.clone())),
        ];
        if cmd_thrusts {
            let cmd: Vec<f64> = CMD_THRUST_COLUMNS.iter().map(|c| n(c)).collect();
            msgs.push((topic::THRUST_CMD, f64_array("thruster", cmd)));
        }
        msgs.extend([
            (
                topic::VALVES,
                UInt8MultiArray {
                    layout: MultiArrayLayout::one("valve", 8),
                    data: thr.iter().map(|t| u8::from(*t > 0.0)).collect(),
                }
                .to_cdr(),
            ),
            (
                topic::WRENCH_CMD,
                wrench(stamp, "body", tri("cmd_fx_body_n", "cmd_fy_body_n", "cmd_tz_body_nm")),
            ),
            (
                topic::TAU,
                wrench(stamp, "world", tri("tau_x_n", "tau_y_n", "tau_theta_nm")),
            ),
            (
                topic::WRENCH,
                wrench(stamp, "body", tri("fx_body_n", "fy_body_n", "tz_body_nm")),
            ),
            (
                topic::BOUNDS,
                f64_array(
                    "b_x,b_y,b_theta,bd_x,bd_y,bd_theta",
                    [
                        "b_x_m",
                        "b_y_m",
                        "b_theta_rad",
                        "bd_x_mps",
                        "bd_y_mps",
                        "bd_theta_radps",
                    ]
                    .iter()
                    .map(|c| n(c))
                    .collect(),
                ),
            ),
            (
                topic::ERRORS,
                f64_array(
                    "e_x,e_y,e_theta,ed_x,ed_y,ed_theta",
                    [
                        "e_x_m",
                        "e_y_m",
                        "e_theta_rad",
                        "ed_x_mps",
                        "ed_y_mps",
                        "ed_theta_radps",
                    ]
                    .iter()
                    .map(|c| n(c))
                    .collect(),
                ),
            ),
            (topic::GAINS, f64_array("gain", gains)),
            (
                topic::MASS,
                f64_array(
                    "mass_kg,izz_com_kgm2,com_x_body_m,com_y_body_m",
                    vec![
                        n("mass_kg"),
                        n("izz_com_kgm2"),
                        n("com_x_body_m"),
                        n("com_y_body_m"),
                    ],
                ),
            ),
            (
                topic::STATUS,
                UInt8MultiArray {
                    layout: MultiArrayLayout::one(
                        "alloc_saturated,alloc_failures,clamped_e_x,clamped_e_y,clamped_e_theta,clamped_ed_x,clamped_ed_y,clamped_ed_theta",
                        8,
                    ),
                    data: status,
                }
                .to_cdr(),
            ),
        ]);
        let now: Vec<String> = if r.payloads.is_empty() || r.payloads == "none" {
            Vec::new()
        } else {
            r.payloads
                .split('+')
                .map(|s| s.trim().to_string())
                .collect()
        };
        for gone in attached.iter().filter(|a| !now.contains(a)) {
            msgs.push((
                topic::PAYLOAD,
                StringMsg {
                    data: format!("detach {gone}"),
                }
                .to_cdr(),
            ));
        }
        for new in now.iter().filter(|a| !attached.contains(a)) {
            msgs.push((
                topic::PAYLOAD,
                StringMsg {
                    data: format!("attach {new}"),
                }
                .to_cdr(),
            ));
        }
        attached = now;
        for (name, data) in msgs {
            let (cid, seq) = channels
                .get_mut(name)
                .expect("every exported topic has a channel");
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: *cid,
                    sequence: *seq,
                    log_time: log_ns,
                    publish_time: log_ns,
                },
                &data,
            )
            .map_err(mcap_err)?;
            *seq += 1;
        }
    }
    w.finish().map_err(mcap_err)?;
    Ok(w.into_inner().into_inner())
}

/// Writes the MCAP file of the run directory `run_dir` to `out`.
pub fn export_mcap(run_dir: &Path, out: &Path) -> Result<(), ExportError> {
    let bytes = export_mcap_bytes(&run_dir.join("log.csv"))?;
    let err = |e: std::io::Error| ExportError::Write {
        path: out.display().to_string(),
        reason: e.to_string(),
    };
    if let Some(p) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(p).map_err(err)?;
    }
    let mut f = std::fs::File::create(out).map_err(err)?;
    f.write_all(&bytes).map_err(err)?;
    Ok(())
}
