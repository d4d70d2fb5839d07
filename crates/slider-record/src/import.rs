//! `import`: a recording (rosbag2 MCAP or SQLite, or CSV/TSV) to a run directory in the
//! twin's log format, so `render`, `view` and `report` use it unchanged.
//!
//! Inputs: the recording, an [`ImportMap`], a base [`Scenario`] (platform, payloads,
//! bounds, controller). Stages: decode each role's topic into time-stamped samples
//! ([`Recording`]), then [`assemble`] one log row per sample of the row topic (the first
//! present of true odometry, true pose, odometry, pose, TF). Every other topic is sampled
//! and held: a row takes the latest message received (bag log time) at or before the
//! row's message. Outputs: `log.csv`, `metrics.json`, `scenario.toml`, `import.json`
//! (roles, filled and unfilled columns, warnings). The README's "ROS 2 interface" states
//! every rule (times, velocities, what fills each column).
//!
//! Limits: planar only (yaw of any quaternion, z ignored); one row topic; valves give
//! delivered thrust only with ideal valves (`T_max` while open).

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use serde::Serialize;
use slider_core::control::wrap_angle;
use slider_core::log::{LogRow, MAX_LOG_DURATION_S};
use slider_core::msg::{
    AllocPath, BoundsNow, ControlOutput, Delivered, Measurement, N_GAINS, N_THRUSTERS, PlantState,
    ThrustCmd, TrackingError, Vec3,
};
use slider_core::scenario::{Scenario, ScenarioError};

use crate::bag::{Bag, BagError, read_bag};
use crate::cdr::{Cdr, CdrError};
use crate::map::{ImportMap, MapError};
use crate::ros::{
    Float32MultiArray, Float64MultiArray, Odometry, PoseStamped, StringMsg, TfMessage,
    TransformStamped, UInt8MultiArray, WrenchStamped, type_name as ty,
};

/// Why a recording cannot be imported.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The recording cannot be read as a bag.
    #[error(transparent)]
    Bag(#[from] BagError),
    /// The map file is refused.
    #[error(transparent)]
    Map(#[from] MapError),
    /// The base scenario, or the imported scenario built from it, is refused.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// No topic gives the pose.
    #[error(
        "no pose topic: none of {tried} is in the recording (its topics: {available}); name yours in the map file's [topics] or [tf]"
    )]
    MissingTopic {
        /// The pose topics looked for.
        tried: String,
        /// The recording's topics.
        available: String,
    },
    /// A role's topic has a message type that role cannot take.
    #[error("topic {topic}: type {found}, but its role `{role}` takes {expected}")]
    WrongType {
        /// The topic.
        topic: String,
        /// The role (`pose`, `thrust_cmd`, ...).
        role: &'static str,
        /// The topic's type name.
        found: String,
        /// The type names the role takes.
        expected: String,
    },
    /// A message's CDR bytes do not decode as its type.
    #[error("topic {topic}, message {index}: cannot decode {type_name}: {source}")]
    Decode {
        /// The topic.
        topic: String,
        /// The message's index on its topic (from 0).
        index: usize,
        /// The type it was decoded as.
        type_name: String,
        /// What is wrong with the bytes.
        #[source]
        source: CdrError,
    },
    /// An array message has the wrong number of elements for its role.
    #[error("topic {topic}, message {index}: {len} elements, expected {expected}")]
    ArrayLength {
        /// The topic.
        topic: String,
        /// The message's index on its topic (from 0).
        index: usize,
        /// Elements it has.
        len: usize,
        /// Elements the role takes (`8`, `8 or 9`, `at most 6`).
        expected: String,
    },
    /// A decoded number is beyond its physical range (often a wrong length unit).
    #[error("topic {topic}, message {index}: {what} = {value} is out of range ({rule})")]
    OutOfRange {
        /// The topic.
        topic: String,
        /// The message's index on its topic (from 0).
        index: usize,
        /// Which number, with its unit (`vx (m/s)`).
        what: &'static str,
        /// The number.
        value: f64,
        /// The range it must be in.
        rule: &'static str,
    },
    /// A payload event is not `attach NAME`/`detach NAME` or names no payload of the base
    /// scenario.
    #[error("{source_name}, message {index}: {problem}")]
    Payload {
        /// The topic or map file it came from.
        source_name: String,
        /// The message's index (from 0).
        index: usize,
        /// What is wrong.
        problem: String,
    },
    /// Every message of the row topic was dropped (the warnings say why).
    #[error("topic {topic}: no usable message (all {total} dropped, see the warnings)")]
    NoRows {
        /// The row topic (or CSV file).
        topic: String,
        /// Messages it had.
        total: usize,
    },
    /// A CSV recording lacks a column the map names.
    #[error("CSV {path}: missing column `{column}` (header: {header})")]
    MissingColumn {
        /// The CSV file.
        path: String,
        /// The column's name.
        column: String,
        /// The file's header, as read.
        header: String,
    },
    /// A CSV file cannot be read, or a line does not parse.
    #[error("CSV {path}, line {line}: {reason}")]
    Csv {
        /// The CSV file.
        path: String,
        /// The line (1-based; 0 when the file cannot be read at all).
        line: u64,
        /// What is wrong.
        reason: String,
    },
    /// A file of the run directory cannot be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: String,
        /// The I/O error.
        reason: String,
    },
    /// The written log does not read back.
    #[error("the imported log does not read back (a bug or a value beyond the log's ranges): {0}")]
    ReadBack(slider_core::log::LogReadError),
}

/// What an import tolerated; each names where (topic or file, message index or line).
#[derive(Debug, Clone, PartialEq, Serialize, thiserror::Error)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ImportWarning {
    /// Messages dropped from a topic (`reason`: duplicate stamp, out of order, non-finite
    /// value, before time zero, beyond 7 days).
    #[error(
        "{source_name}: dropped {count} message(s) ({reason}), the first at index {first_index}"
    )]
    Dropped {
        /// The topic or CSV file.
        source_name: String,
        /// Why they were dropped.
        reason: &'static str,
        /// Messages dropped for this reason.
        count: usize,
        /// Index of the first one.
        first_index: usize,
    },
    /// Two consecutive rows further apart than `time.max_gap_s`: no rows in between.
    #[error(
        "{source_name}: gap of {gap_s} s between message {before_index} (t = {from_s} s) and the next row (t = {to_s} s)"
    )]
    Gap {
        /// The topic or CSV file of the rows.
        source_name: String,
        /// Index of the message before the gap.
        before_index: usize,
        /// Log time of the row before the gap (s).
        from_s: f64,
        /// Log time of the row after it (s).
        to_s: f64,
        /// The gap (s).
        gap_s: f64,
    },
    /// The file ends mid-record: what came before was imported.
    #[error("{file}: cut short after {messages_read} message(s) ({reason}); imported those")]
    Truncated {
        /// The file cut short.
        file: String,
        /// Messages read before the cut.
        messages_read: usize,
        /// The reader's error at the cut.
        reason: String,
    },
    /// The run is longer than a scenario may be; `scenario.toml` covers its start.
    #[error(
        "the recording lasts {log_s} s; scenario.toml's duration_s is capped at {scenario_s} s (the log holds every row)"
    )]
    ScenarioCapped {
        /// The recording's length (s).
        log_s: f64,
        /// The `duration_s` written (s).
        scenario_s: f64,
    },
    /// A base-scenario bound was widened so the recording's first error is inside it.
    #[error(
        "bounds.{key}[{axis}] raised from {from} to {to} so the recording's initial error fits"
    )]
    BoundRaised {
        /// The bound's key under `[bounds]` (`rho0`, `rho0_d`).
        key: &'static str,
        /// The axis: 0 x, 1 y, 2 theta.
        axis: usize,
        /// The base scenario's value (m, m, rad or their rates).
        from: f64,
        /// The value written (same unit).
        to: f64,
    },
}

/// `(attach, payload name)` of a payload event.
pub type PayloadCommand = (bool, String);

/// A decoded message of one role.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample<T> {
    /// Its own time (header stamp, else log time), ns on the recording's clock.
    pub t_ns: i64,
    /// When it was received (bag log time, ns; the line for CSV): the hold key.
    pub key: i64,
    /// Index of the message on its topic (0-based) or CSV line (1-based).
    pub index: usize,
    /// The decoded value.
    pub v: T,
}

/// A pose sample: `[x m, y m, theta rad]` (theta unwrapped along the series) and, from
/// odometry, the world-frame velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseSample {
    /// `[x m, y m, theta rad]`, world frame.
    pub pose: [f64; 3],
    /// `[vx m/s, vy m/s, omega rad/s]` in the world frame, from odometry only.
    pub vel: Option<[f64; 3]>,
}

/// A recording decoded into roles (what [`assemble`] turns into rows).
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// Shown in messages: topic name or CSV path.
    pub row_source: String,
    /// The pose series that gives the log's rows.
    pub rows: Vec<Sample<PoseSample>>,
    /// The rows are the true state (`true_pose`/`true_odom`), with a separate measured
    /// series; false: the rows are the measurement and the true state is set to it.
    pub rows_are_true: bool,
    /// The measured pose when the rows are the true state.
    pub measured: Option<Vec<Sample<PoseSample>>>,
    /// Desired pose `[x m, y m, theta rad]`.
    pub reference: Option<Vec<Sample<[f64; 3]>>>,
    /// Commanded thrusts (N), T1 to T8.
    pub thrust_cmd: Option<Vec<Sample<[f64; N_THRUSTERS]>>>,
    /// Delivered thrusts (N), T1 to T8.
    pub thrust: Option<Vec<Sample<[f64; N_THRUSTERS]>>>,
    /// Valve states, T1 to T8 (open: true).
    pub valves: Option<Vec<Sample<[bool; N_THRUSTERS]>>>,
    /// Allocated body wrench `[fx N, fy N, tz N m]`.
    pub wrench_cmd: Option<Vec<Sample<[f64; 3]>>>,
    /// Controller's world-frame command `[tau_x N, tau_y N, tau_theta N m]`.
    pub tau: Option<Vec<Sample<[f64; 3]>>>,
    /// Delivered body wrench `[fx N, fy N, tz N m]`.
    pub wrench: Option<Vec<Sample<[f64; 3]>>>,
    /// `(attach, name)`.
    pub payload: Option<(String, Vec<Sample<PayloadCommand>>)>,
    /// `[b_x, b_y, b_theta, bd_x, bd_y, bd_theta]` (m, m, rad, m/s, m/s, rad/s).
    pub bounds: Option<Vec<Sample<[f64; 6]>>>,
    /// `[e_x, e_y, e_theta, ed_x, ed_y, ed_theta]` (same units).
    pub errors: Option<Vec<Sample<[f64; 6]>>>,
    /// Adaptive gains in use, at most six.
    pub gains: Option<Vec<Sample<Vec<f64>>>>,
    /// `[mass_kg, izz_com_kgm2, com_x_body_m, com_y_body_m]`.
    pub mass: Option<Vec<Sample<[f64; 4]>>>,
    /// `[alloc_saturated, alloc_failures, barrier_clamped x 6]`.
    pub status: Option<Vec<Sample<[u8; 8]>>>,
    /// Role -> topic (or column) it was read from.
    pub sources: BTreeMap<&'static str, String>,
    /// What decoding tolerated.
    pub warnings: Vec<ImportWarning>,
}

/// One decoded message of any interface type.
enum Msg {
    Pose(PoseStamped),
    Odom(Odometry),
    Tf(TfMessage),
    TfOne(TransformStamped),
    F64(Vec<f64>),
    U8(Vec<u8>),
    Wrench(WrenchStamped),
    Text(String),
}

fn decode(type_name: &str, data: &[u8]) -> Result<Msg, CdrError> {
    Ok(match type_name {
        ty::POSE_STAMPED => Msg::Pose(PoseStamped::from_cdr(data)?),
        ty::ODOMETRY => Msg::Odom(Odometry::from_cdr(data)?),
        ty::TF_MESSAGE => Msg::Tf(TfMessage::from_cdr(data)?),
        ty::TRANSFORM_STAMPED => Msg::TfOne(TransformStamped::from_cdr(data)?),
        ty::FLOAT64_ARRAY => Msg::F64(Float64MultiArray::from_cdr(data)?.data),
        ty::FLOAT32_ARRAY => Msg::F64(
            Float32MultiArray::from_cdr(data)?
                .data
                .into_iter()
                .map(f64::from)
                .collect(),
        ),
        ty::UINT8_ARRAY | ty::BYTE_ARRAY => Msg::U8(UInt8MultiArray::from_cdr(data)?.data),
        ty::WRENCH_STAMPED => Msg::Wrench(WrenchStamped::from_cdr(data)?),
        ty::STRING => Msg::Text(StringMsg::from_cdr(data)?.data),
        _ => unreachable!("types are checked against the role first"),
    })
}

const POSE_TYPES: &[&str] = &[ty::POSE_STAMPED, ty::ODOMETRY, ty::TRANSFORM_STAMPED];
const F64_TYPES: &[&str] = &[ty::FLOAT64_ARRAY, ty::FLOAT32_ARRAY];
const U8_TYPES: &[&str] = &[ty::UINT8_ARRAY, ty::BYTE_ARRAY];

/// Decodes every message of `topic` (if the bag has it), checking its type against the
/// role's; `f` turns a message into a sample value, `Ok(None)` drops it as non-finite.
#[allow(clippy::type_complexity)]
fn role<T>(
    bag: &Bag,
    role: &'static str,
    topic: &str,
    types: &[&str],
    use_log_time: bool,
    drops: &mut Vec<ImportWarning>,
    mut f: impl FnMut(Msg, usize) -> Result<Option<(Option<i64>, T)>, ImportError>,
) -> Result<Option<Vec<Sample<T>>>, ImportError> {
    let Some(ti) = bag.topic(topic) else {
        return Ok(None);
    };
    let t = &bag.topics[ti];
    if !types.contains(&t.type_name.as_str()) {
        return Err(ImportError::WrongType {
            topic: topic.into(),
            role,
            found: t.type_name.clone(),
            expected: types.join(" or "),
        });
    }
    let mut out = Vec::new();
    let mut bad = (0usize, 0usize);
    for (index, m) in bag.messages.iter().filter(|m| m.topic == ti).enumerate() {
        let msg = decode(&t.type_name, &m.data).map_err(|source| ImportError::Decode {
            topic: topic.into(),
            index,
            type_name: t.type_name.clone(),
            source,
        })?;
        match f(msg, index)? {
            Some((stamp, v)) => out.push(Sample {
                t_ns: if use_log_time {
                    m.log_time_ns
                } else {
                    stamp.unwrap_or(m.log_time_ns)
                },
                key: m.log_time_ns,
                index,
                v,
            }),
            None => {
                if bad.0 == 0 {
                    bad.1 = index;
                }
                bad.0 += 1;
            }
        }
    }
    if bad.0 > 0 {
        drops.push(ImportWarning::Dropped {
            source_name: topic.into(),
            reason: "non-finite value",
            count: bad.0,
            first_index: bad.1,
        });
    }
    // a topic none of whose messages is usable is treated as absent
    if out.is_empty() {
        return Ok(None);
    }
    // hold by receive time
    out.sort_by_key(|s| s.key);
    Ok(Some(out))
}

fn finite(xs: &[f64]) -> bool {
    xs.iter().all(|x| x.is_finite())
}

/// Positions beyond this (m) are refused (the log's own limit).
const MAX_POSITION_M: f64 = slider_core::log::MAX_LOG_POSITION_M;
const MAX_SPEED_MPS: f64 = slider_core::log::MAX_LOG_SPEED_MPS;

fn check_pose(topic: &str, index: usize, p: &PoseSample) -> Result<(), ImportError> {
    for (k, what) in [(0, "x (m)"), (1, "y (m)")] {
        if p.pose[k].abs() > MAX_POSITION_M {
            return Err(ImportError::OutOfRange {
                topic: topic.into(),
                index,
                what,
                value: p.pose[k],
                rule: "at most 1000 m from the origin; a length unit? see [units]",
            });
        }
    }
    if let Some(v) = p.vel
        && let Some(k) = (0..2).find(|k| v[*k].abs() > MAX_SPEED_MPS)
    {
        return Err(ImportError::OutOfRange {
            topic: topic.into(),
            index,
            what: if k == 0 { "vx (m/s)" } else { "vy (m/s)" },
            value: v[k],
            rule: "at most 100 m/s",
        });
    }
    Ok(())
}

/// Rotates a body-frame planar vector into the world by `theta`.
fn rot(theta: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

fn pose_role(
    bag: &Bag,
    role_name: &'static str,
    topic: &str,
    map: &ImportMap,
    length_m: f64,
    drops: &mut Vec<ImportWarning>,
) -> Result<Option<Vec<Sample<PoseSample>>>, ImportError> {
    let use_log = map.time.source == "log";
    let child = map.tf.child_frame.clone();
    let parent = map.tf.parent_frame.clone();
    let types: Vec<&str> = if role_name == "tf" {
        vec![ty::TF_MESSAGE, ty::TRANSFORM_STAMPED]
    } else {
        POSE_TYPES.to_vec()
    };
    let pick_tf = |t: &TransformStamped| {
        child.as_deref().is_none_or(|c| t.child_frame_id == c)
            && parent.as_deref().is_none_or(|p| t.header.frame_id == p)
    };
    let mut samples = role(bag, role_name, topic, &types, use_log, drops, |m, index| {
        let (stamp, pose, vel) = match m {
            Msg::Pose(p) => (p.header.stamp.as_ns(), p.pose.xy_yaw(), None),
            Msg::Odom(o) => {
                // REP 105: the twist is in the child (body) frame
                let (p, v) = o.planar_state();
                (o.header.stamp.as_ns(), p, Some(v))
            }
            Msg::TfOne(t) if pick_tf(&t) => (
                t.header.stamp.as_ns(),
                [
                    t.transform.translation.x,
                    t.transform.translation.y,
                    t.transform.rotation.yaw_rad(),
                ],
                None,
            ),
            Msg::Tf(tf) => match tf.transforms.iter().find(|t| pick_tf(t)) {
                Some(t) => (
                    t.header.stamp.as_ns(),
                    [
                        t.transform.translation.x,
                        t.transform.translation.y,
                        t.transform.rotation.yaw_rad(),
                    ],
                    None,
                ),
                // a TF message about other frames: not a sample of this role
                None => return Ok(None),
            },
            _ => return Ok(None),
        };
        let all: Vec<f64> = pose.iter().chain(vel.iter().flatten()).copied().collect();
        if !finite(&all) {
            return Ok(None);
        }
        let s = PoseSample {
            pose: [pose[0] * length_m, pose[1] * length_m, pose[2]],
            vel: vel.map(|v| [v[0] * length_m, v[1] * length_m, v[2]]),
        };
        check_pose(topic, index, &s)?;
        Ok(Some((Some(stamp), s)))
    })?;
    if role_name == "tf"
        && let Some(s) = &samples
    {
        // TF messages about other frames are not drops
        drops.retain(
            |w| !matches!(w, ImportWarning::Dropped { source_name, .. } if source_name == topic),
        );
        if s.is_empty() {
            samples = None;
        }
    }
    Ok(samples)
}

fn array_role<const N: usize>(
    bag: &Bag,
    role_name: &'static str,
    topic: &str,
    map: &ImportMap,
    drops: &mut Vec<ImportWarning>,
) -> Result<Option<Vec<Sample<[f64; N]>>>, ImportError> {
    let use_log = map.time.source == "log";
    role(
        bag,
        role_name,
        topic,
        F64_TYPES,
        use_log,
        drops,
        |m, index| {
            let Msg::F64(d) = m else { return Ok(None) };
            if d.len() != N {
                return Err(ImportError::ArrayLength {
                    topic: topic.into(),
                    index,
                    len: d.len(),
                    expected: N.to_string(),
                });
            }
            if !finite(&d) {
                return Ok(None);
            }
            let mut a = [0.0; N];
            a.copy_from_slice(&d);
            Ok(Some((None, a)))
        },
    )
}

fn wrench_role(
    bag: &Bag,
    role_name: &'static str,
    topic: &str,
    map: &ImportMap,
    drops: &mut Vec<ImportWarning>,
) -> Result<Option<Vec<Sample<[f64; 3]>>>, ImportError> {
    let use_log = map.time.source == "log";
    role(
        bag,
        role_name,
        topic,
        &[ty::WRENCH_STAMPED],
        use_log,
        drops,
        |m, _| {
            let Msg::Wrench(w) = m else { return Ok(None) };
            let v = [w.wrench.force.x, w.wrench.force.y, w.wrench.torque.z];
            if !finite(&v) {
                return Ok(None);
            }
            Ok(Some((Some(w.header.stamp.as_ns()), v)))
        },
    )
}

fn thrust_check(topic: &str, s: &[Sample<[f64; N_THRUSTERS]>]) -> Result<(), ImportError> {
    for x in s {
        if let Some(v) = x.v.iter().find(|v| !(0.0..=1000.0).contains(*v)) {
            return Err(ImportError::OutOfRange {
                topic: topic.into(),
                index: x.index,
                what: "thrust (N)",
                value: *v,
                rule: "in [0, 1000] N",
            });
        }
    }
    Ok(())
}

/// Decodes a bag into roles by the map's topic names.
pub fn decode_bag(bag: &Bag, map: &ImportMap) -> Result<Recording, ImportError> {
    let length_m = map.units.length_m().map_err(|error| MapError::Invalid {
        path: "<map>".into(),
        error,
    })?;
    let t = &map.topics;
    let mut rec = Recording::default();
    let mut w = Vec::new();
    for c in &bag.cuts {
        w.push(ImportWarning::Truncated {
            file: c.file.clone(),
            messages_read: c.messages_read,
            reason: c.reason.clone(),
        });
    }
    let true_odom = pose_role(bag, "true_odom", &t.true_odom, map, length_m, &mut w)?;
    let true_pose = pose_role(bag, "true_pose", &t.true_pose, map, length_m, &mut w)?;
    let odom = pose_role(bag, "odom", &t.odom, map, length_m, &mut w)?;
    let pose = pose_role(bag, "pose", &t.pose, map, length_m, &mut w)?;
    let tf = if map.tf.child_frame.is_some() {
        pose_role(bag, "tf", &t.tf, map, length_m, &mut w)?
    } else {
        None
    };
    let truth = [(true_odom, &t.true_odom), (true_pose, &t.true_pose)]
        .into_iter()
        .find_map(|(s, n)| s.map(|s| (s, n.clone())));
    let measured = [(odom, &t.odom), (pose, &t.pose), (tf, &t.tf)]
        .into_iter()
        .find_map(|(s, n)| s.map(|s| (s, n.clone())));
    match (truth, measured) {
        (Some((rows, rn)), meas) => {
            rec.rows = rows;
            rec.row_source = rn.clone();
            rec.rows_are_true = true;
            rec.sources.insert("true", rn);
            if let Some((m, mn)) = meas {
                rec.measured = Some(m);
                rec.sources.insert("measured", mn);
            }
        }
        (None, Some((rows, rn))) => {
            rec.rows = rows;
            rec.row_source = rn.clone();
            rec.sources.insert("measured", rn);
        }
        (None, None) => {
            let mut tried = vec![
                t.true_odom.clone(),
                t.true_pose.clone(),
                t.odom.clone(),
                t.pose.clone(),
            ];
            if let Some(c) = &map.tf.child_frame {
                tried.push(format!("{} (child {c})", t.tf));
            }
            return Err(ImportError::MissingTopic {
                tried: tried.join(", "),
                available: bag
                    .topics
                    .iter()
                    .map(|t| format!("{} [{}]", t.name, t.type_name))
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        }
    }
    let use_log = map.time.source == "log";
    rec.reference = role(
        bag,
        "reference",
        &t.reference,
        POSE_TYPES,
        use_log,
        &mut w,
        |m, index| {
            let (stamp, p) = match m {
                Msg::Pose(p) => (p.header.stamp.as_ns(), p.pose.xy_yaw()),
                Msg::Odom(o) => (o.header.stamp.as_ns(), o.pose.pose.xy_yaw()),
                Msg::TfOne(t) => (
                    t.header.stamp.as_ns(),
                    [
                        t.transform.translation.x,
                        t.transform.translation.y,
                        t.transform.rotation.yaw_rad(),
                    ],
                ),
                _ => return Ok(None),
            };
            if !finite(&p) {
                return Ok(None);
            }
            let s = PoseSample {
                pose: [p[0] * length_m, p[1] * length_m, p[2]],
                vel: None,
            };
            check_pose(&t.reference, index, &s)?;
            Ok(Some((Some(stamp), s.pose)))
        },
    )?;
    rec.thrust_cmd = array_role::<N_THRUSTERS>(bag, "thrust_cmd", &t.thrust_cmd, map, &mut w)?;
    rec.thrust = array_role::<N_THRUSTERS>(bag, "thrust", &t.thrust, map, &mut w)?;
    for (s, n) in [(&rec.thrust_cmd, &t.thrust_cmd), (&rec.thrust, &t.thrust)] {
        if let Some(s) = s {
            thrust_check(n, s)?;
        }
    }
    let lead = usize::from(map.valves.leading_air_bearing);
    rec.valves = role(
        bag,
        "valves",
        &t.valves,
        U8_TYPES,
        use_log,
        &mut w,
        |m, index| {
            let Msg::U8(d) = m else { return Ok(None) };
            if d.len() != N_THRUSTERS + lead {
                return Err(ImportError::ArrayLength {
                    topic: t.valves.clone(),
                    index,
                    len: d.len(),
                    expected: if lead == 1 {
                        "9 (air bearing first, then 8 valves: [valves] leading_air_bearing = true)"
                            .into()
                    } else {
                        "8 (or 9 with [valves] leading_air_bearing = true)".into()
                    },
                });
            }
            let mut v = [false; N_THRUSTERS];
            for l in 0..N_THRUSTERS {
                v[l] = d[l + lead] != 0;
            }
            Ok(Some((None, v)))
        },
    )?;
    rec.wrench_cmd = wrench_role(bag, "wrench_cmd", &t.wrench_cmd, map, &mut w)?;
    rec.tau = wrench_role(bag, "tau", &t.tau, map, &mut w)?;
    rec.wrench = wrench_role(bag, "wrench", &t.wrench, map, &mut w)?;
    rec.bounds = array_role::<6>(bag, "bounds", &t.bounds, map, &mut w)?;
    rec.errors = array_role::<6>(bag, "errors", &t.errors, map, &mut w)?;
    rec.mass = array_role::<4>(bag, "mass", &t.mass, map, &mut w)?;
    rec.gains = role(
        bag,
        "gains",
        &t.gains,
        F64_TYPES,
        use_log,
        &mut w,
        |m, index| {
            let Msg::F64(d) = m else { return Ok(None) };
            if d.len() > N_GAINS {
                return Err(ImportError::ArrayLength {
                    topic: t.gains.clone(),
                    index,
                    len: d.len(),
                    expected: "at most 6".into(),
                });
            }
            Ok(finite(&d).then_some((None, d)))
        },
    )?;
    rec.status = role(
        bag,
        "status",
        &t.status,
        U8_TYPES,
        use_log,
        &mut w,
        |m, index| {
            let Msg::U8(d) = m else { return Ok(None) };
            let a: [u8; 8] = d
                .as_slice()
                .try_into()
                .map_err(|_| ImportError::ArrayLength {
                    topic: t.status.clone(),
                    index,
                    len: d.len(),
                    expected: "8".into(),
                })?;
            Ok(Some((None, a)))
        },
    )?;
    let payload = role(
        bag,
        "payload",
        &t.payload,
        &[ty::STRING],
        use_log,
        &mut w,
        |m, index| {
            let Msg::Text(s) = m else { return Ok(None) };
            parse_payload_command(&s)
                .map(|v| Some((None, v)))
                .ok_or_else(|| ImportError::Payload {
                    source_name: format!("topic {}", t.payload),
                    index,
                    problem: format!("{s:?} is not `attach NAME` or `detach NAME`"),
                })
        },
    )?;
    rec.payload = payload.map(|p| (format!("topic {}", t.payload), p));
    for (name, present, topic) in [
        ("reference", rec.reference.is_some(), &t.reference),
        ("thrust_cmd", rec.thrust_cmd.is_some(), &t.thrust_cmd),
        ("thrust", rec.thrust.is_some(), &t.thrust),
        ("valves", rec.valves.is_some(), &t.valves),
        ("wrench_cmd", rec.wrench_cmd.is_some(), &t.wrench_cmd),
        ("tau", rec.tau.is_some(), &t.tau),
        ("wrench", rec.wrench.is_some(), &t.wrench),
        ("bounds", rec.bounds.is_some(), &t.bounds),
        ("errors", rec.errors.is_some(), &t.errors),
        ("gains", rec.gains.is_some(), &t.gains),
        ("mass", rec.mass.is_some(), &t.mass),
        ("status", rec.status.is_some(), &t.status),
        ("payload", rec.payload.is_some(), &t.payload),
    ] {
        if present {
            rec.sources.insert(name, topic.clone());
        }
    }
    rec.warnings = w;
    Ok(rec)
}

/// `attach NAME` / `detach NAME` -> `(attach, name)`.
pub fn parse_payload_command(s: &str) -> Option<(bool, String)> {
    let mut it = s.split_whitespace();
    let attach = match it.next()? {
        "attach" => true,
        "detach" => false,
        _ => return None,
    };
    let name = it.next()?;
    it.next().is_none().then(|| (attach, name.to_string()))
}

/// The result of an import, before it is written.
#[derive(Debug, Clone)]
pub struct Imported {
    /// The log rows.
    pub rows: Vec<LogRow>,
    /// The scenario of the imported run, derived from the base scenario.
    pub scenario: Scenario,
    /// Its `scenario.toml` text.
    pub scenario_toml: String,
    /// `metrics.json` of the rows.
    pub metrics_json: String,
    /// `import.json`.
    pub report: ImportReport,
}

/// `import.json`: where each role came from, which log columns were filled from the
/// recording, which were derived or left at their documented placeholder, and every
/// warning.
#[derive(Debug, Clone, Serialize)]
pub struct ImportReport {
    /// The recording's path, as given.
    pub recording: String,
    /// `rosbag2 MCAP`, `rosbag2 SQLite`, `rosbag2 directory`, `CSV` or `TSV`.
    pub format: String,
    /// Log rows written.
    pub rows: usize,
    /// Control period of `scenario.toml` (s): the median row step, in whole physics steps.
    pub row_period_s: f64,
    /// Recording time (ns on its clock) that is `t_s = time.offset_s` in the log.
    pub time_zero_ns: i64,
    /// Role -> topic (or column) it was read from.
    pub sources: BTreeMap<&'static str, String>,
    /// Column group -> how it was filled (`recorded TOPIC`, `derived: RULE`, `placeholder: VALUE`).
    pub columns: BTreeMap<&'static str, String>,
    /// Every warning.
    pub warnings: Vec<ImportWarning>,
    /// The warnings as one line each.
    pub warning_text: Vec<String>,
}

fn median_step_s(t: &[f64]) -> f64 {
    let mut d: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    if d.is_empty() {
        return 0.1;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// Central differences of a series (one-sided at its ends; zero for one sample).
fn differentiate(t: &[f64], p: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let n = t.len();
    (0..n)
        .map(|k| {
            if n < 2 {
                return [0.0; 3];
            }
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let dt = t[b] - t[a];
            let mut v = [0.0; 3];
            if dt.is_nan() || dt <= 0.0 {
                return v;
            }
            for i in 0..3 {
                v[i] = (p[b][i] - p[a][i]) / dt;
            }
            v
        })
        .collect()
}

/// The samples of a recorded reference as the scenario's `recorded` points `[t, x, y,
/// theta]`: in time order (a later duplicate stamp replaces the earlier), headings
/// unwrapped, samples before time zero folded into one at t = 0 (the latest of them, if
/// no sample is at 0), and the inside samples of exact holds dropped (the interpolation
/// is flat there either way, so the reference is the same and the file short).
fn recorded_points(mut samples: Vec<(f64, [f64; 3])>) -> Vec<[f64; 4]> {
    samples.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut dedup: Vec<(f64, [f64; 3])> = Vec::with_capacity(samples.len());
    for s in samples {
        match dedup.last_mut() {
            Some(last) if last.0 == s.0 => *last = s,
            _ => dedup.push(s),
        }
    }
    let mut poses: Vec<[f64; 3]> = dedup.iter().map(|s| s.1).collect();
    unwrap(&mut poses);
    let before = dedup.iter().take_while(|s| s.0 < 0.0).count();
    let start = if before > 0 && dedup.get(before).is_none_or(|s| s.0 > 0.0) {
        before - 1
    } else {
        before
    };
    let pts: Vec<[f64; 4]> = (start..dedup.len())
        .map(|k| {
            let p = poses[k];
            [dedup[k].0.max(0.0), p[0], p[1], p[2]]
        })
        .collect();
    let same = |a: &[f64; 4], b: &[f64; 4]| a[1..] == b[1..];
    let mut out: Vec<[f64; 4]> = Vec::with_capacity(pts.len());
    for k in 0..pts.len() {
        let inside_hold =
            k > 0 && k + 1 < pts.len() && same(&pts[k - 1], &pts[k]) && same(&pts[k], &pts[k + 1]);
        if !inside_hold {
            out.push(pts[k]);
        }
    }
    out
}

/// Unwraps headings in place along a series (each step taken as the shortest turn).
fn unwrap(poses: &mut [[f64; 3]]) {
    for k in 1..poses.len() {
        let prev = poses[k - 1][2];
        poses[k][2] = prev + wrap_angle(poses[k][2] - prev);
    }
}

/// Index of the latest sample with `key <= k`.
fn held<T>(s: &[Sample<T>], key: i64) -> Option<usize> {
    s.partition_point(|x| x.key <= key).checked_sub(1)
}

fn held_v<T: Clone>(s: &Option<Vec<Sample<T>>>, key: i64) -> Option<T> {
    let s = s.as_ref()?;
    held(s, key).map(|i| s[i].v.clone())
}

/// Keeps row samples with strictly increasing time, warns about the rest and about gaps.
fn clean_rows(rec: &mut Recording, max_gap_s: f64) -> Result<(), ImportError> {
    let total = rec.rows.len();
    let mut kept: Vec<Sample<PoseSample>> = Vec::with_capacity(total);
    let mut dup = (0usize, 0usize);
    let mut back = (0usize, 0usize);
    for s in std::mem::take(&mut rec.rows) {
        match kept.last() {
            Some(p) if s.t_ns == p.t_ns => {
                if dup.0 == 0 {
                    dup.1 = s.index;
                }
                dup.0 += 1;
            }
            Some(p) if s.t_ns < p.t_ns => {
                if back.0 == 0 {
                    back.1 = s.index;
                }
                back.0 += 1;
            }
            _ => kept.push(s),
        }
    }
    for (c, reason) in [
        (dup, "duplicate stamp"),
        (back, "out of order: stamp before the previous row's"),
    ] {
        if c.0 > 0 {
            rec.warnings.push(ImportWarning::Dropped {
                source_name: rec.row_source.clone(),
                reason,
                count: c.0,
                first_index: c.1,
            });
        }
    }
    if kept.is_empty() {
        return Err(ImportError::NoRows {
            topic: rec.row_source.clone(),
            total,
        });
    }
    let t0 = kept[0].t_ns;
    let beyond = kept
        .iter()
        .position(|s| s.t_ns.saturating_sub(t0) as f64 / 1e9 > MAX_LOG_DURATION_S - 3600.0);
    if let Some(b) = beyond {
        rec.warnings.push(ImportWarning::Dropped {
            source_name: rec.row_source.clone(),
            reason: "beyond 7 days after the first row (a clock jump?)",
            count: kept.len() - b,
            first_index: kept[b].index,
        });
        kept.truncate(b);
    }
    for w in kept.windows(2) {
        let gap = w[1].t_ns.saturating_sub(w[0].t_ns) as f64 / 1e9;
        if gap > max_gap_s {
            rec.warnings.push(ImportWarning::Gap {
                source_name: rec.row_source.clone(),
                before_index: w[0].index,
                from_s: w[0].t_ns.saturating_sub(t0) as f64 / 1e9,
                to_s: w[1].t_ns.saturating_sub(t0) as f64 / 1e9,
                gap_s: gap,
            });
        }
    }
    rec.rows = kept;
    Ok(())
}

/// Mass, inertia about the centre of mass and centre of mass (body frame) of the
/// platform with `attached` payloads (parallel-axis theorem; the unloaded centre of mass
/// is the body origin).
fn mass_properties(s: &Scenario, attached: &[String]) -> (f64, f64, [f64; 2]) {
    let p = &s.platform;
    let mut m = p.mass_kg;
    let mut first = [0.0; 2];
    let mut izz_origin = p.izz_kgm2;
    for name in attached {
        if let Some(q) = s.file.payloads.iter().find(|q| &q.name == name) {
            let [x, y] = q.position_in_body_m;
            m += q.mass_kg;
            first[0] += q.mass_kg * x;
            first[1] += q.mass_kg * y;
            izz_origin += q.shape.izz_own_kgm2(q.mass_kg) + q.mass_kg * (x * x + y * y);
        }
    }
    let com = [first[0] / m, first[1] / m];
    (m, izz_origin - m * (com[0] * com[0] + com[1] * com[1]), com)
}

/// Builds the rows, the scenario and the report. `recording`/`format` only label the
/// report.
pub fn assemble(
    mut rec: Recording,
    map: &ImportMap,
    base: &Scenario,
    recording: &str,
    format: &str,
) -> Result<Imported, ImportError> {
    clean_rows(&mut rec, map.time.max_gap_s)?;
    let t0 = rec.rows[0].t_ns;
    let off = map.time.offset_s;
    let secs = |ns: i64| ns.saturating_sub(t0) as f64 / 1e9 + off;
    // rows before time zero (a negative offset)
    let before = rec.rows.iter().take_while(|s| secs(s.t_ns) < 0.0).count();
    if before > 0 {
        rec.warnings.push(ImportWarning::Dropped {
            source_name: rec.row_source.clone(),
            reason: "before time zero (time.offset_s < 0)",
            count: before,
            first_index: rec.rows[0].index,
        });
        rec.rows.drain(..before);
        if rec.rows.is_empty() {
            return Err(ImportError::NoRows {
                topic: rec.row_source.clone(),
                total: before,
            });
        }
    }
    let n = rec.rows.len();
    let t: Vec<f64> = rec.rows.iter().map(|s| secs(s.t_ns)).collect();
    let mut poses: Vec<[f64; 3]> = rec.rows.iter().map(|s| s.v.pose).collect();
    unwrap(&mut poses);
    let fd = differentiate(&t, &poses);
    let vel: Vec<[f64; 3]> = (0..n).map(|k| rec.rows[k].v.vel.unwrap_or(fd[k])).collect();
    let mut columns: BTreeMap<&'static str, String> = BTreeMap::new();
    let src = |r: &str| rec.sources.get(r).cloned().unwrap_or_default();
    let row_is_odom = rec.rows.iter().all(|s| s.v.vel.is_some());
    let vel_rule = if row_is_odom {
        format!(
            "recorded {} (twist, body frame rotated to the world)",
            rec.row_source
        )
    } else {
        "derived: central difference of the row poses (one-sided at the ends)".to_string()
    };
    columns.insert(
        "t_s",
        format!(
            "recorded {}: stamp minus the first row's, plus time.offset_s",
            rec.row_source
        ),
    );
    if rec.rows_are_true {
        columns.insert("x_m y_m theta_rad", format!("recorded {}", rec.row_source));
        columns.insert("vx_mps vy_mps omega_radps", vel_rule.clone());
    } else {
        columns.insert(
            "x_m y_m theta_rad",
            format!(
                "recorded {} (the measurement; a recording has no true state)",
                rec.row_source
            ),
        );
        columns.insert("vx_mps vy_mps omega_radps", vel_rule.clone());
    }

    // measured series: unwrapped, velocities from twist or differences on its own times
    let measured = rec.measured.take().map(|mut m| {
        let mt: Vec<f64> = m.iter().map(|s| secs(s.t_ns)).collect();
        let mut mp: Vec<[f64; 3]> = m.iter().map(|s| s.v.pose).collect();
        unwrap(&mut mp);
        let mv = differentiate(&mt, &mp);
        for (k, s) in m.iter_mut().enumerate() {
            s.v.pose = mp[k];
            s.v.vel = Some(s.v.vel.unwrap_or(mv[k]));
        }
        m
    });
    if measured.is_some() {
        columns.insert(
            "meas_*",
            format!("recorded {} (sampled and held; meas_t_s its stamp; velocities from its twist or central differences)", src("measured")),
        );
    } else {
        columns.insert(
            "meas_*",
            "the row's pose and velocity (meas_t_s = t_s)".into(),
        );
    }

    // reference: recorded (the scenario's `recorded` kind, written below) or the scenario's
    let reference: Option<Vec<[f64; 4]>> = rec
        .reference
        .take()
        .map(|r| recorded_points(r.iter().map(|s| (secs(s.t_ns), s.v)).collect()));

    // payload events: recorded, else the map's
    let mut events: Vec<(f64, bool, String, String, usize)> = Vec::new(); // (t_s or key, attach, name, source, index)
    let payload_keys: Option<Vec<(i64, bool, String)>> = rec
        .payload
        .as_ref()
        .map(|(_, p)| p.iter().map(|s| (s.key, s.v.0, s.v.1.clone())).collect());
    if let Some((source, p)) = &rec.payload {
        for s in p {
            events.push((secs(s.t_ns), s.v.0, s.v.1.clone(), source.clone(), s.index));
        }
    } else {
        for (k, e) in map.payload_events.iter().enumerate() {
            events.push((
                e.at_s,
                e.action == "attach",
                e.payload.clone(),
                "map file payload_events".into(),
                k,
            ));
        }
    }
    for (_, _, name, source, index) in &events {
        if !base.file.payloads.iter().any(|p| &p.name == name) {
            return Err(ImportError::Payload {
                source_name: source.clone(),
                index: *index,
                problem: format!(
                    "payload `{name}` is not one of the scenario's [[payloads]] ({})",
                    base.file
                        .payloads
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            });
        }
    }
    columns.insert(
        "payloads mass_kg izz_com_kgm2 com_*",
        match (&rec.payload, &rec.mass) {
            (_, Some(_)) => format!("payloads from the events; mass columns recorded {}", src("mass")),
            (Some((s, _)), None) => format!("{s} (held); mass columns derived: platform plus attached payloads, parallel-axis theorem"),
            (None, None) if !events.is_empty() => "the map file's payload_events; mass columns derived: platform plus attached payloads".into(),
            _ => "placeholder: none attached; the platform's mass and inertia".into(),
        },
    );

    // scenario.toml
    let tick = {
        let dt = base.file.timing.physics_dt_s;
        let steps = (median_step_s(&t) / dt)
            .round()
            .clamp(1.0, (1.0 / dt).floor());
        steps * dt
    };
    let (scenario_text, scenario) = scenario_for(
        base,
        map,
        recording,
        &t,
        tick,
        poses[0],
        vel[0],
        reference.as_deref(),
        &events,
        &mut rec.warnings,
    )?;
    let sf = &scenario.file;
    if reference.is_none() {
        columns.insert(
            "x_des_m y_des_m theta_des_rad",
            "placeholder: the scenario's [reference] at t_s".into(),
        );
    } else {
        columns.insert(
            "x_des_m y_des_m theta_des_rad",
            format!(
                "recorded {} (the scenario's `recorded` reference at t_s: the samples at their stamps, heading unwrapped, joined by monotone cubics; rates and accelerations of the cubics)",
                src("reference")
            ),
        );
    }

    let platform = &scenario.platform;
    let mut rows = Vec::with_capacity(n);
    let mut attached: Vec<String> = Vec::new();
    let mut ev_sorted = events.clone();
    ev_sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut next_ev = 0usize;
    for k in 0..n {
        let key = rec.rows[k].key;
        let t_s = t[k];
        // payloads: recorded events held by receive time, map events by t_s
        if let Some(p) = &payload_keys {
            attached.clear();
            for (_, attach, name) in p.iter().take_while(|e| e.0 <= key) {
                attached.retain(|a| a != name);
                if *attach {
                    attached.push(name.clone());
                }
            }
        } else {
            while next_ev < ev_sorted.len() && ev_sorted[next_ev].0 <= t_s + 1e-12 {
                let (_, attach, name, _, _) = &ev_sorted[next_ev];
                attached.retain(|a| a != name);
                if *attach {
                    attached.push(name.clone());
                }
                next_ev += 1;
            }
        }
        let (mass_kg, izz, com) = match held_v(&rec.mass, key) {
            Some(m) => (m[0], m[1], [m[2], m[3]]),
            None => mass_properties(&scenario, &attached),
        };
        let state = PlantState {
            t_s,
            pose_in_world: Vec3::from(poses[k]),
            vel_in_world: Vec3::from(vel[k]),
            mass_kg,
            izz_com_kgm2: izz,
            com_in_body_m: com,
        };
        let meas = match measured.as_ref().and_then(|m| held(m, key).map(|i| &m[i])) {
            Some(s) => Measurement {
                t_s: secs(s.t_ns),
                pose_in_world: Vec3::from(s.v.pose),
                vel_in_world: Vec3::from(s.v.vel.unwrap_or([0.0; 3])),
            },
            None => Measurement {
                t_s,
                pose_in_world: state.pose_in_world,
                vel_in_world: state.vel_in_world,
            },
        };
        let reference_now = sf.reference.at(t_s);
        let error = match held_v(&rec.errors, key) {
            Some(e) => TrackingError {
                e: Vec3::new(e[0], e[1], e[2]),
                ed: Vec3::new(e[3], e[4], e[5]),
            },
            None => {
                let mut e = meas.pose_in_world - reference_now.pose_in_world;
                e.z = wrap_angle(e.z);
                TrackingError {
                    e,
                    ed: meas.vel_in_world - reference_now.vel_in_world,
                }
            }
        };
        let bounds = match held_v(&rec.bounds, key) {
            Some(b) => BoundsNow {
                b: Vec3::new(b[0], b[1], b[2]),
                b_dot: Vec3::zeros(),
                bd: Vec3::new(b[3], b[4], b[5]),
                bd_dot: Vec3::zeros(),
            },
            None => sf.bounds.at(t_s),
        };
        // delivered thrust: recorded, else the valves' open fraction of the row interval
        // times T_max, else the commanded thrust, else zero
        let t_next = if k + 1 < n { t[k + 1] } else { t_s + tick };
        let thrust_n = if let Some(th) = held_v(&rec.thrust, key) {
            th
        } else if let Some(v) = &rec.valves {
            valve_duty(v, &secs, t_s, t_next).map(|d| d * platform.thrust_max_n)
        } else {
            held_v(&rec.thrust_cmd, key).unwrap_or([0.0; N_THRUSTERS])
        };
        let delivered_wrench = match held_v(&rec.wrench, key) {
            Some(w) => Vec3::from(w),
            None => platform.wrench_in_body(&thrust_n),
        };
        let cmd_wrench = match held_v(&rec.wrench_cmd, key) {
            Some(w) => Vec3::from(w),
            None => match held_v(&rec.thrust_cmd, key) {
                Some(c) => platform.wrench_in_body(&c),
                None => Vec3::zeros(),
            },
        };
        let tau = match held_v(&rec.tau, key) {
            Some(w) => Vec3::from(w),
            None => {
                let f = rot(meas.pose_in_world.z, [cmd_wrench.x, cmd_wrench.y]);
                Vec3::new(f[0], f[1], cmd_wrench.z)
            }
        };
        let mut gains = [None; N_GAINS];
        if let Some(g) = held_v(&rec.gains, key) {
            for (j, x) in g.iter().enumerate() {
                gains[j] = Some(*x);
            }
        }
        let (saturated, failures, clamped) = match held_v(&rec.status, key) {
            Some(s) => (
                s[0] != 0,
                u32::from(s[1]),
                std::array::from_fn(|i| s[2 + i] != 0),
            ),
            None => {
                let e = [
                    error.e.x, error.e.y, error.e.z, error.ed.x, error.ed.y, error.ed.z,
                ];
                let b = [
                    bounds.b.x,
                    bounds.b.y,
                    bounds.b.z,
                    bounds.bd.x,
                    bounds.bd.y,
                    bounds.bd.z,
                ];
                (false, 0, std::array::from_fn(|i| e[i].abs() >= b[i]))
            }
        };
        let payloads = if attached.is_empty() {
            "none".to_string()
        } else {
            attached.join("+")
        };
        rows.push(LogRow {
            t_s,
            state,
            reference: reference_now,
            measurement: meas,
            error,
            bounds,
            control: ControlOutput {
                tau_in_world: tau,
                gains,
                barrier_clamped: clamped,
            },
            cmd: ThrustCmd {
                thrust_n: held_v(&rec.thrust_cmd, key).unwrap_or([0.0; N_THRUSTERS]),
                wrench_achieved_in_body: cmd_wrench,
                saturated,
                path: AllocPath::ActiveSet,
                solver_failures: failures,
            },
            delivered: Delivered {
                thrust_n,
                wrench_in_body: delivered_wrench,
            },
            payloads,
        });
    }
    let rec_src = |r: &str, derived: &str| match rec.sources.get(r) {
        Some(s) => format!("recorded {s} (held)"),
        None => derived.to_string(),
    };
    columns.insert("e_* ed_*", rec_src("errors", "derived: measured minus reference, heading wrapped; rates: measured velocity minus the reference's (central differences of a recorded reference)"));
    columns.insert(
        "b_* bd_*",
        rec_src("bounds", "derived: the scenario's [bounds] (Eq. 6) at t_s"),
    );
    columns.insert(
        "thr1..thr8",
        match (&rec.thrust, &rec.valves, &rec.thrust_cmd) {
            (Some(_), _, _) => format!("recorded {} (held)", src("thrust")),
            (None, Some(_), _) => format!(
                "derived from {}: open fraction of the row interval times thrust_max_n",
                src("valves")
            ),
            (None, None, Some(_)) => format!(
                "recorded {} (the commanded thrust, held, as the delivered estimate)",
                src("thrust_cmd")
            ),
            _ => "placeholder: 0 (nothing recorded)".into(),
        },
    );
    columns.insert(
        "fx_body_n fy_body_n tz_body_nm",
        rec_src("wrench", "derived: W times thr1..thr8"),
    );
    columns.insert(
        "cmd_fx_body_n cmd_fy_body_n cmd_tz_body_nm",
        match (&rec.wrench_cmd, &rec.thrust_cmd) {
            (Some(_), _) => format!("recorded {} (held)", src("wrench_cmd")),
            (None, Some(_)) => format!("derived: W times {}", src("thrust_cmd")),
            _ => "placeholder: 0 (nothing recorded)".into(),
        },
    );
    columns.insert(
        "tau_x_n tau_y_n tau_theta_nm",
        rec_src(
            "tau",
            "derived: cmd_* rotated to the world by the measured heading (0 when cmd_* is)",
        ),
    );
    columns.insert("gain1..gain6", rec_src("gains", "placeholder: empty"));
    columns.insert(
        "alloc_saturated alloc_failures barrier_clamped",
        rec_src(
            "status",
            "placeholder 0, 0; barrier_clamped derived: |e| >= b per state",
        ),
    );

    // the log must read back as any run's
    let mut buf = Vec::new();
    slider_core::log::write_csv(&mut buf, &rows).map_err(|e| ImportError::Write {
        path: "log.csv".into(),
        reason: e.to_string(),
    })?;
    if let Some(c) = rows.iter().find_map(|r| r.first_non_finite()) {
        return Err(ImportError::Write {
            path: "log.csv".into(),
            reason: format!("non-finite `{c}` (a bug: every input is checked)"),
        });
    }
    slider_core::log::read_csv(&String::from_utf8_lossy(&buf), "log.csv")
        .map_err(ImportError::ReadBack)?;

    let controller = sf.controller.as_str().to_uppercase();
    let metrics = slider_core::metrics::compute(
        &sf.name,
        &controller,
        &rows,
        tick,
        sf.metrics.peak_after_s,
        sf.bounds.rho_ss,
    );
    let warning_text = rec.warnings.iter().map(|w| w.to_string()).collect();
    let report = ImportReport {
        recording: recording.into(),
        format: format.into(),
        rows: rows.len(),
        row_period_s: tick,
        time_zero_ns: t0,
        sources: rec.sources.clone(),
        columns,
        warnings: rec.warnings.clone(),
        warning_text,
    };
    Ok(Imported {
        rows,
        scenario,
        scenario_toml: scenario_text,
        metrics_json: metrics.to_json(),
        report,
    })
}

/// Per-valve open fraction of `[a, b)`: each message holds until the next (closed before
/// the first).
fn valve_duty(
    v: &[Sample<[bool; N_THRUSTERS]>],
    secs: &impl Fn(i64) -> f64,
    a: f64,
    b: f64,
) -> [f64; N_THRUSTERS] {
    let mut out = [0.0; N_THRUSTERS];
    let len = b - a;
    if len <= 0.0 {
        return out;
    }
    // valve messages by their own time
    let start = v.partition_point(|s| secs(s.t_ns) <= a);
    let mut state = if start > 0 {
        v[start - 1].v
    } else {
        [false; N_THRUSTERS]
    };
    let mut from = a;
    for s in v[start..].iter() {
        let ts = secs(s.t_ns);
        if ts >= b {
            break;
        }
        for l in 0..N_THRUSTERS {
            if state[l] {
                out[l] += ts - from;
            }
        }
        from = ts;
        state = s.v;
    }
    for l in 0..N_THRUSTERS {
        if state[l] {
            out[l] += b - from;
        }
        out[l] = (out[l] / len).clamp(0.0, 1.0);
    }
    out
}

/// `name` reduced to what a scenario name may hold.
fn clean_name(s: &str) -> String {
    let n: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .collect();
    let n = n.trim_start_matches('.');
    if n.is_empty() || n == "none" {
        "imported".into()
    } else {
        n.to_string()
    }
}

#[allow(clippy::too_many_arguments)]
fn scenario_for(
    base: &Scenario,
    map: &ImportMap,
    recording: &str,
    t: &[f64],
    tick: f64,
    pose0: [f64; 3],
    vel0: [f64; 3],
    recorded: Option<&[[f64; 4]]>,
    events: &[(f64, bool, String, String, usize)],
    warnings: &mut Vec<ImportWarning>,
) -> Result<(String, Scenario), ImportError> {
    use toml::Value as V;
    let mut table: toml::Table =
        toml::from_str(&base.resolved_toml()).map_err(|e| ScenarioError::Parse {
            path: base.shown(),
            reason: e.to_string(),
        })?;
    let arr = |a: &[f64]| V::Array(a.iter().map(|x| V::Float(*x)).collect());
    let stem = Path::new(recording)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("imported");
    let name = clean_name(map.name.as_deref().unwrap_or(stem));
    table.insert("name".into(), V::String(name));
    table.insert(
        "description".into(),
        V::String(format!(
            "imported from {recording} by slider-twin import (see import.json)"
        )),
    );
    if let Some(c) = &map.controller {
        table.insert("controller".into(), V::String(c.clone()));
    }
    let last = t.last().copied().unwrap_or(0.0);
    let log_s = t.len() as f64 * tick;
    let max_ticks = (3600.0 / tick).floor().min(1e6);
    let ticks = (t.len() as f64).clamp(1.0, max_ticks);
    let duration = ticks * tick;
    if ticks < t.len() as f64 {
        warnings.push(ImportWarning::ScenarioCapped {
            log_s: log_s.max(last),
            scenario_s: duration,
        });
    }
    table.insert("duration_s".into(), V::Float(duration));
    // peaks are taken after `peak_after_s`, which must lie inside the run
    let peak = base.file.metrics.peak_after_s.min((ticks - 1.0) * tick);
    let mut metrics = toml::Table::new();
    metrics.insert("peak_after_s".into(), V::Float(peak));
    table.insert("metrics".into(), V::Table(metrics));
    if let Some(V::Table(timing)) = table.get_mut("timing") {
        timing.insert("control_period_s".into(), V::Float(tick));
    }
    if let Some(V::Table(pwm)) = table.get_mut("pwm") {
        let min_on = pwm
            .get("min_on_time_s")
            .and_then(V::as_float)
            .unwrap_or(0.0);
        pwm.insert("period_s".into(), V::Float(tick));
        pwm.insert("min_on_time_s".into(), V::Float(min_on.min(tick)));
    }
    let clamp3 =
        |p: [f64; 3], m: f64, a: f64| [p[0].clamp(-m, m), p[1].clamp(-m, m), p[2].clamp(-a, a)];
    let pose0 = clamp3(pose0, 100.0, 1000.0);
    let vel0 = clamp3(vel0, 10.0, 10.0);
    let mut initial = toml::Table::new();
    initial.insert("pose".into(), arr(&pose0));
    initial.insert("velocity".into(), arr(&vel0));
    table.insert("initial".into(), V::Table(initial));
    if let Some(points) = recorded {
        let mut rt = toml::Table::new();
        rt.insert("kind".into(), V::String("recorded".into()));
        rt.insert(
            "points".into(),
            V::Array(points.iter().map(|p| arr(p)).collect()),
        );
        table.insert("reference".into(), V::Table(rt));
    }
    let ref0 = recorded.map(|p| [p[0][1], p[0][2], p[0][3]]);
    // payload events: intervals of each payload
    let mut ev_tables = Vec::new();
    let mut open: BTreeMap<String, f64> = BTreeMap::new();
    let mut sorted: Vec<_> = events.iter().collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let clamp_t = |x: f64| x.clamp(0.0, duration);
    for (at, attach, name, _, _) in sorted {
        if *attach {
            open.entry(name.clone()).or_insert(clamp_t(*at));
        } else if let Some(a) = open.remove(name) {
            let mut e = toml::Table::new();
            e.insert("payload".into(), V::String(name.clone()));
            e.insert("attach_s".into(), V::Float(a));
            e.insert("detach_s".into(), V::Float(clamp_t(*at)));
            ev_tables.push(V::Table(e));
        }
    }
    for (name, a) in open {
        let mut e = toml::Table::new();
        e.insert("payload".into(), V::String(name));
        e.insert("attach_s".into(), V::Float(a));
        ev_tables.push(V::Table(e));
    }
    ev_tables.sort_by(|a, b| {
        let k = |v: &V| v.get("attach_s").and_then(V::as_float).unwrap_or(0.0);
        k(a).total_cmp(&k(b))
    });
    table.insert("events".into(), V::Array(ev_tables));
    // the first error must lie inside rho0 / rho0_d: widen the base bounds if not
    let reference0 = match ref0 {
        Some(r) => (r, [0.0; 3]),
        None => {
            let r = base.file.reference.at(0.0);
            (
                [r.pose_in_world.x, r.pose_in_world.y, r.pose_in_world.z],
                [r.vel_in_world.x, r.vel_in_world.y, r.vel_in_world.z],
            )
        }
    };
    if let Some(V::Table(b)) = table.get_mut("bounds") {
        for (key, q, r, caps) in [
            ("rho0", pose0, reference0.0, [100.0, 100.0, 2.0 * PI]),
            ("rho0_d", vel0, reference0.1, [10.0, 10.0, 10.0]),
        ] {
            let Some(V::Array(a)) = b.get_mut(key) else {
                continue;
            };
            for i in 0..3.min(a.len()) {
                let mut e = q[i] - r[i];
                if i == 2 && key == "rho0" {
                    e = wrap_angle(e);
                }
                let cur = a[i].as_float().unwrap_or(0.0);
                if e.abs() >= cur {
                    let to = (2.0 * e.abs()).min(caps[i]);
                    warnings.push(ImportWarning::BoundRaised {
                        key,
                        axis: i,
                        from: cur,
                        to,
                    });
                    a[i] = V::Float(to);
                }
            }
        }
    }
    let text = toml::to_string(&table).map_err(|e| ScenarioError::Parse {
        path: base.shown(),
        reason: e.to_string(),
    })?;
    let s = Scenario::from_str_at(&text, Some(Path::new("scenario.toml")))?;
    Ok((text, s))
}

/// The kind of recording at `path`.
pub fn format_of(path: &Path) -> &'static str {
    if path.is_dir() {
        return "rosbag2 directory";
    }
    match path.extension().and_then(|e| e.to_str()) {
        Some("mcap") => "rosbag2 MCAP",
        Some("db3") => "rosbag2 SQLite",
        Some("csv") => "CSV",
        Some("tsv") => "TSV",
        _ => "unknown",
    }
}

/// Imports `recording` (bag, bag directory, CSV/TSV) into memory.
pub fn import(recording: &Path, map: &ImportMap, base: &Scenario) -> Result<Imported, ImportError> {
    let shown = recording.display().to_string();
    let format = format_of(recording);
    let rec = match format {
        "CSV" | "TSV" => crate::csv_in::decode_csv(recording, map)?,
        _ => {
            let bag = read_bag(recording)?;
            decode_bag(&bag, map)?
        }
    };
    assemble(rec, map, base, &shown, format)
}

/// Writes `log.csv`, `metrics.json`, `scenario.toml` and `import.json` into `out`
/// (created if needed); returns the paths written.
pub fn write_run_dir(out: &Path, imp: &Imported) -> Result<Vec<PathBuf>, ImportError> {
    let err = |p: &Path, e: &dyn std::fmt::Display| ImportError::Write {
        path: p.display().to_string(),
        reason: e.to_string(),
    };
    std::fs::create_dir_all(out).map_err(|e| err(out, &e))?;
    let log = out.join("log.csv");
    slider_core::log::write_log(&log, &imp.rows).map_err(|e| err(&log, &e))?;
    let mut written = vec![log];
    let report = serde_json::to_string_pretty(&imp.report).map_err(|e| err(out, &e))? + "\n";
    for (name, text) in [
        ("scenario.toml", imp.scenario_toml.as_str()),
        ("metrics.json", imp.metrics_json.as_str()),
        ("import.json", report.as_str()),
    ] {
        let p = out.join(name);
        std::fs::write(&p, text).map_err(|e| err(&p, &e))?;
        written.push(p);
    }
    Ok(written)
}

#[cfg(test)]
mod tests {
    use super::recorded_points;

    #[test]
    fn recorded_points_sort_fold_unwrap_and_drop_holds() {
        let pi = std::f64::consts::PI;
        let pts = recorded_points(vec![
            (0.3, [1.0, 0.0, 0.0]),
            (-0.2, [5.0, 5.0, 0.0]),
            (-0.1, [0.5, 0.0, 0.0]),
            (0.1, [1.0, 0.0, 0.0]),
            (0.2, [1.0, 0.0, 0.0]),
            (0.2, [1.0, 0.0, 0.0]),
            (0.4, [1.0, 0.0, pi - 0.1]),
            (0.5, [1.0, 0.0, -pi + 0.1]),
        ]);
        // -0.2 s dropped, -0.1 s folded to 0 (no sample at 0), 0.2 s inside the hold
        // 0.1-0.3 s dropped (the duplicate stamp too), heading unwrapped across pi
        assert_eq!(
            pts,
            vec![
                [0.0, 0.5, 0.0, 0.0],
                [0.1, 1.0, 0.0, 0.0],
                [0.3, 1.0, 0.0, 0.0],
                [0.4, 1.0, 0.0, pi - 0.1],
                [0.5, 1.0, 0.0, pi - 0.1 + 0.2],
            ]
        );
        // a sample at 0 keeps its place; earlier ones go
        let pts = recorded_points(vec![(-0.1, [9.0, 0.0, 0.0]), (0.0, [1.0, 0.0, 0.0])]);
        assert_eq!(pts, vec![[0.0, 1.0, 0.0, 0.0]]);
    }
}
