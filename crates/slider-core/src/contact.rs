//! The table and the things on it as a scenario and a platform file describe them, and the
//! contact events a run produces: payloads resting on the table as free bodies
//! (`[[free_payloads]]`), the table's size and edges (`[table]`), the Slider's docking
//! interface (`[docking]` in the platform file), scheduled releases (`[[releases]]`), and
//! the `events.csv` rows and `metrics.json` counts of contacts, captures, releases and
//! table edges.
//!
//! Plain data, checked here; the plant (`slider-plant`, the only crate that touches rapier)
//! builds the bodies and colliders and detects the events, the run session writes them.
//!
//! Limits: the table is a rectangle centred on the world origin (the paper's inertial frame
//! has its origin at the table centre); one docking interface per platform, holding one
//! payload at a time.

use serde::Deserialize;

use crate::config::{ConfigError, check};
use crate::limits::{MAX_DURATION_S, MAX_HEADING_RAD, MAX_POSITION_M, MAX_SPEED_MPS};
use crate::log::LogRow;
use crate::payload::{PayloadShape, validate_mass_and_shape};

/// Largest table side (m): the 200 m square every position must lie in.
pub const MAX_TABLE_SIZE_M: f64 = 2.0 * MAX_POSITION_M;
/// Largest Coulomb friction coefficient of a free payload on the table: rubber on steel
/// is about 1; 2 is beyond any dry pair.
pub const MAX_FRICTION_COEFFICIENT: f64 = 2.0;
/// Largest capture tolerance in distance (m): the 0.4 m footprint.
pub const MAX_CAPTURE_DISTANCE_M: f64 = 0.4;
/// Largest capture speed tolerance (m/s), as the initial speeds.
pub const MAX_CAPTURE_SPEED_MPS: f64 = MAX_SPEED_MPS;
/// Longest latch closing time (s): a relay-driven latch closes in well under a second.
pub const MAX_LATCH_TIME_S: f64 = 10.0;
/// Largest stiffness of a compliant capture (N/m): 1e6 N/m moves 0.7 kg by a micrometre
/// under its own 0.7 N thrust, as rigid as a steel latch; beyond it the joint is fixed.
pub const MAX_CAPTURE_STIFFNESS_N_PER_M: f64 = 1e6;
/// Largest damping of a compliant capture (N s/m): critical damping of a 100 kg payload
/// on the stiffest spring is 2e4 N s/m.
pub const MAX_CAPTURE_DAMPING_N_S_PER_M: f64 = 1e5;
/// The Slider's name in `events.csv`.
pub const SLIDER_NAME: &str = "slider";

/// How the table's edges behave.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum TableEdges {
    /// Each edge is a wall (a fixed collider): bodies bounce off it, each hit is logged.
    #[default]
    Walls,
    /// No walls: a body whose centre of mass crosses an edge would fall off the real
    /// table; the twin logs it and goes on as if the table extended.
    Open,
}

/// `[table]`: the table's size and edges. Absent: unbounded, no edges (as before).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableConfig {
    /// `[length along X, width along Y]` (m), centred on the world origin.
    pub size_m: [f64; 2],
    /// `walls` (default) or `open`.
    #[serde(default)]
    pub edges: TableEdges,
    /// Restitution of the walls (rapier's coefficient, combined with a body's by the
    /// average); default 0: a perfectly inelastic normal impact.
    #[serde(default)]
    pub restitution: f64,
}

impl TableConfig {
    /// Sides in (0, 200] m, restitution in [0, 1]; keys under `table`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (i, v) in self.size_m.iter().enumerate() {
            check::positive_at_most(&format!("table.size_m[{i}]"), *v, MAX_TABLE_SIZE_M, "m")?;
        }
        check::within("table.restitution", self.restitution, 0.0, 1.0, "")
    }

    /// Whether a world point (m) is on the table (edges included).
    pub fn contains(&self, p_in_world_m: [f64; 2]) -> bool {
        (0..2).all(|i| p_in_world_m[i].abs() <= self.size_m[i] / 2.0)
    }
}

/// `[[free_payloads]]`: a payload resting (or moving) on the table as a body of its own.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FreePayloadSpec {
    /// Unique among all payloads (scheduled and free).
    pub name: String,
    /// Mass (kg), uniform density.
    pub mass_kg: f64,
    /// Its shape, as a scheduled payload's.
    pub shape: PayloadShape,
    /// `[x m, y m, theta rad]` of its centre, world frame, at t = 0.
    pub pose: [f64; 3],
    /// `[vx m/s, vy m/s, omega rad/s]` of its centre at t = 0; default at rest.
    #[serde(default)]
    pub velocity: [f64; 3],
    /// Coulomb friction coefficient with the table; 0 (default): on its own air bearing,
    /// frictionless. Otherwise the table decelerates its centre by `mu g` against its
    /// velocity and its spin by the torque `mu m g r_eff` (module doc of the plant).
    #[serde(default)]
    pub friction_coefficient: f64,
    /// Restitution of its collider (rapier's, combined by the average); default 0.
    #[serde(default)]
    pub restitution: f64,
}

impl FreePayloadSpec {
    /// Mass and shape as for a scheduled payload, the pose and velocity within the
    /// scenario's ranges, friction in [0, 2], restitution in [0, 1]; keys
    /// `free_payloads[k].field`.
    pub fn validate(&self, k: usize) -> Result<(), ConfigError> {
        let key = |f: &str| format!("free_payloads[{k}].{f}");
        validate_mass_and_shape(&format!("free_payloads[{k}]"), self.mass_kg, &self.shape)?;
        for i in 0..2 {
            check::magnitude_at_most(
                &key(&format!("pose[{i}]")),
                self.pose[i],
                MAX_POSITION_M,
                "m",
            )?;
            check::magnitude_at_most(
                &key(&format!("velocity[{i}]")),
                self.velocity[i],
                MAX_SPEED_MPS,
                "m/s",
            )?;
        }
        check::magnitude_at_most(&key("pose[2]"), self.pose[2], MAX_HEADING_RAD, "rad")?;
        check::magnitude_at_most(
            &key("velocity[2]"),
            self.velocity[2],
            crate::limits::MAX_RATE_RADPS,
            "rad/s",
        )?;
        check::within(
            &key("friction_coefficient"),
            self.friction_coefficient,
            0.0,
            MAX_FRICTION_COEFFICIENT,
            "",
        )?;
        check::within(&key("restitution"), self.restitution, 0.0, 1.0, "")
    }
}

/// `[docking]` of a platform file: the Slider's docking interface and when it captures.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DockingSpec {
    /// The interface's point, body frame (m); normally on the footprint's edge.
    pub point_in_body_m: [f64; 2],
    /// The direction it faces, counter-clockwise from X_B (deg).
    pub direction_deg: f64,
    /// Capture tolerance in distance: the payload's surface at most this far from the
    /// point (m).
    pub capture_distance_m: f64,
    /// Capture tolerance in angle: the direction from the point to the payload's centre
    /// at most this far from the interface's direction (deg).
    pub capture_angle_deg: f64,
    /// Capture tolerance in relative speed: the payload's velocity relative to the
    /// Slider's at the payload's centre, just before contact, at most this (m/s).
    pub capture_speed_mps: f64,
    /// Time the latch takes to lock (s): from the capture the payload is held by a rapier
    /// fixed joint; after this time it is rigidly part of the Slider's body. 0: locked at
    /// once.
    #[serde(default)]
    pub latch_time_s: f64,
    /// A compliant capture: while the latch closes (`latch_time_s`, which must then be
    /// positive) the payload is held by a spring of this stiffness (N/m) on each axis at
    /// its captured place instead of a fixed joint (rotation stays locked); fixed once
    /// locked. Absent (default): the fixed joint. Needs `capture_damping_n_s_per_m`.
    #[serde(default)]
    pub capture_stiffness_n_per_m: Option<f64>,
    /// The damping (N s/m) of the compliant capture's spring on each axis.
    #[serde(default)]
    pub capture_damping_n_s_per_m: Option<f64>,
}

impl DockingSpec {
    /// The ranges: point within the platform's size, angle tolerance in (0, 180] deg,
    /// distance in (0, 0.4] m, speed in (0, 10] m/s, latch time in [0, 10] s. Keys are
    /// the platform file's (`docking.capture_speed_mps`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        use crate::limits::{MAX_DIRECTION_DEG, MAX_PLATFORM_SIZE_M};
        for (i, v) in self.point_in_body_m.iter().enumerate() {
            check::magnitude_at_most(
                &format!("docking.point_in_body_m[{i}]"),
                *v,
                MAX_PLATFORM_SIZE_M,
                "m",
            )?;
        }
        check::magnitude_at_most(
            "docking.direction_deg",
            self.direction_deg,
            MAX_DIRECTION_DEG,
            "deg",
        )?;
        check::positive_at_most(
            "docking.capture_distance_m",
            self.capture_distance_m,
            MAX_CAPTURE_DISTANCE_M,
            "m",
        )?;
        check::positive_at_most(
            "docking.capture_angle_deg",
            self.capture_angle_deg,
            180.0,
            "deg",
        )?;
        check::positive_at_most(
            "docking.capture_speed_mps",
            self.capture_speed_mps,
            MAX_CAPTURE_SPEED_MPS,
            "m/s",
        )?;
        check::within(
            "docking.latch_time_s",
            self.latch_time_s,
            0.0,
            MAX_LATCH_TIME_S,
            "s",
        )?;
        match (
            self.capture_stiffness_n_per_m,
            self.capture_damping_n_s_per_m,
        ) {
            (None, None) => Ok(()),
            (Some(k), Some(c)) => {
                check::positive_at_most(
                    "docking.capture_stiffness_n_per_m",
                    k,
                    MAX_CAPTURE_STIFFNESS_N_PER_M,
                    "N/m",
                )?;
                check::within(
                    "docking.capture_damping_n_s_per_m",
                    c,
                    0.0,
                    MAX_CAPTURE_DAMPING_N_S_PER_M,
                    "N s/m",
                )?;
                if self.latch_time_s > 0.0 {
                    Ok(())
                } else {
                    Err(ConfigError::number(
                        "docking.latch_time_s",
                        self.latch_time_s,
                        "positive with a compliant capture (capture_stiffness_n_per_m)",
                    ))
                }
            }
            (Some(k), None) => Err(ConfigError::number(
                "docking.capture_damping_n_s_per_m",
                k,
                "given with capture_stiffness_n_per_m (absent; the stiffness is shown)",
            )),
            (None, Some(c)) => Err(ConfigError::number(
                "docking.capture_stiffness_n_per_m",
                c,
                "given with capture_damping_n_s_per_m (absent; the damping is shown)",
            )),
        }
    }

    /// The compliant capture's `(stiffness N/m, damping N s/m)`, if it has one.
    pub fn compliance(&self) -> Option<(f64, f64)> {
        self.capture_stiffness_n_per_m
            .zip(self.capture_damping_n_s_per_m)
    }

    /// The interface's unit direction, body frame.
    pub fn direction_in_body(&self) -> [f64; 2] {
        let a = self.direction_deg.to_radians();
        [a.cos(), a.sin()]
    }

    /// The platform file's `[docking]` table.
    pub fn to_toml(&self) -> toml::Table {
        use toml::Value as V;
        let mut t = toml::Table::new();
        let [px, py] = self.point_in_body_m;
        t.insert(
            "point_in_body_m".into(),
            V::Array(vec![V::Float(px), V::Float(py)]),
        );
        t.insert("direction_deg".into(), V::Float(self.direction_deg));
        t.insert(
            "capture_distance_m".into(),
            V::Float(self.capture_distance_m),
        );
        t.insert("capture_angle_deg".into(), V::Float(self.capture_angle_deg));
        t.insert("capture_speed_mps".into(), V::Float(self.capture_speed_mps));
        t.insert("latch_time_s".into(), V::Float(self.latch_time_s));
        if let Some((k, c)) = self.compliance() {
            t.insert("capture_stiffness_n_per_m".into(), V::Float(k));
            t.insert("capture_damping_n_s_per_m".into(), V::Float(c));
        }
        t
    }
}

/// `[[releases]]`: open the latch holding a payload at a time.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReleaseEvent {
    /// Name of a free payload.
    pub payload: String,
    /// When (s); acts at the first physics step at or after it. A payload not latched
    /// then is not released (the event is logged as `release_ignored`).
    pub at_s: f64,
}

impl ReleaseEvent {
    /// Inside the run `[0, duration_s)`; keys `releases[k].at_s`.
    pub fn validate(&self, k: usize, duration_s: f64) -> Result<(), ConfigError> {
        if !(self.at_s >= 0.0 && self.at_s < duration_s.min(MAX_DURATION_S)) {
            return Err(ConfigError::number(
                format!("releases[{k}].at_s"),
                self.at_s,
                format!("inside the run [0, duration_s = {duration_s})"),
            ));
        }
        Ok(())
    }
}

/// What happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ContactKind {
    /// Two bodies started touching (not a capture attempt, not an edge).
    Contact,
    /// A payload touched the Slider near its docking interface inside every tolerance:
    /// the latch closes (a rapier fixed joint).
    Capture,
    /// A payload touched the Slider near its docking interface outside a tolerance
    /// (`detail` says which): no latch, it bounces.
    CaptureFailed,
    /// The latch locked: the payload is now part of the Slider's body.
    Latch,
    /// The latch opened: the payload is a free body again.
    Release,
    /// A release asked for a payload that was not latched.
    ReleaseIgnored,
    /// A body touched a wall of the table.
    EdgeHit,
    /// A body's centre of mass crossed the table's edge outwards.
    LeaveTable,
}

impl ContactKind {
    /// Its name in `events.csv`.
    pub fn as_str(&self) -> &'static str {
        match self {
            ContactKind::Contact => "contact",
            ContactKind::Capture => "capture",
            ContactKind::CaptureFailed => "capture_failed",
            ContactKind::Latch => "latch",
            ContactKind::Release => "release",
            ContactKind::ReleaseIgnored => "release_ignored",
            ContactKind::EdgeHit => "edge_hit",
            ContactKind::LeaveTable => "leave_table",
        }
    }
}

/// One row of `events.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct ContactEvent {
    /// End of the physics step it was detected in (s).
    pub t_s: f64,
    /// What happened.
    pub kind: ContactKind,
    /// The body it happened to (`slider` or a payload's name).
    pub body: String,
    /// The other body (`slider`, a payload, `edge_east`/`edge_west`/`edge_north`/
    /// `edge_south`), or empty.
    pub other: String,
    /// For contacts, captures and edges: the speed of `body` relative to `other` just
    /// before the step (m/s); for a table exit: the speed of the centre of mass.
    pub speed_mps: f64,
    /// The magnitude of the momentum change of `body` over the step (contacts, edges,
    /// captures), or over the whole capture to the lock (latch) (N s).
    pub impulse_n_s: f64,
    /// Why a capture failed, or empty.
    pub detail: String,
}

/// The header of `events.csv`.
pub const EVENTS_HEADER: &str = "t_s,event,body,other,speed_mps,impulse_n_s,detail";

/// `events.csv`: header, then one line per event in the order they happened. Numbers in
/// Rust's shortest round-trip form.
pub fn events_csv(events: &[ContactEvent]) -> String {
    let mut s = String::from(EVENTS_HEADER);
    s.push('\n');
    for e in events {
        s += &format!(
            "{},{},{},{},{},{},{}\n",
            e.t_s,
            e.kind.as_str(),
            e.body,
            e.other,
            e.speed_mps,
            e.impulse_n_s,
            e.detail
        );
    }
    s
}

/// Where a free payload is, as `payloads.csv` writes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DockState {
    /// A body of its own on the table.
    Free,
    /// Captured, held by the latch's joint, not yet locked.
    Capturing,
    /// Locked: part of the Slider's body.
    Latched,
}

impl DockState {
    /// Its name in `payloads.csv`: `free`, `capturing`, `latched`.
    pub fn as_str(&self) -> &'static str {
        match self {
            DockState::Free => "free",
            DockState::Capturing => "capturing",
            DockState::Latched => "latched",
        }
    }

    /// The state named `s` in `payloads.csv`.
    pub fn parse(s: &str) -> Option<DockState> {
        match s {
            "free" => Some(DockState::Free),
            "capturing" => Some(DockState::Capturing),
            "latched" => Some(DockState::Latched),
            _ => None,
        }
    }

    /// Held by the docking interface (capturing or latched).
    pub fn docked(&self) -> bool {
        !matches!(self, DockState::Free)
    }
}

/// The pose and state of one free payload at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct FreePayloadPose {
    /// Its name (`[[free_payloads]]`).
    pub name: String,
    /// `[x m, y m, theta rad]` of its centre, world frame.
    pub pose_in_world: [f64; 3],
    /// Free, capturing or latched.
    pub state: DockState,
}

impl FreePayloadPose {
    /// Held by the docking interface (capturing or latched).
    pub fn docked(&self) -> bool {
        self.state.docked()
    }
}

/// The free payloads at the start of one control tick (one `log.csv` row).
#[derive(Debug, Clone, PartialEq)]
pub struct PayloadPoses {
    /// The tick's time (s), the `t_s` of its `log.csv` row.
    pub t_s: f64,
    /// Every free payload, in `[[free_payloads]]` order.
    pub poses: Vec<FreePayloadPose>,
}

/// The header of `payloads.csv`, version 1. Later versions may only append columns, so a
/// reader of version 1 reads them (it ignores further columns).
pub const PAYLOADS_HEADER: &str = "t_s,payload,x_m,y_m,theta_rad,state";

/// `payloads.csv` (version 1): header, then per control tick one line per free payload
/// (in `[[free_payloads]]` order) with its pose at the tick's start and its state.
/// Numbers in Rust's shortest round-trip form, as `log.csv`'s.
pub fn payloads_csv(ticks: &[PayloadPoses]) -> Vec<u8> {
    let mut out = Vec::with_capacity(64 * ticks.len().max(1));
    out.extend_from_slice(PAYLOADS_HEADER.as_bytes());
    out.push(b'\n');
    for t in ticks {
        for p in &t.poses {
            crate::log::push_f64(&mut out, t.t_s);
            out.push(b',');
            out.extend_from_slice(p.name.as_bytes());
            for v in p.pose_in_world {
                out.push(b',');
                crate::log::push_f64(&mut out, v);
            }
            out.push(b',');
            out.extend_from_slice(p.state.as_str().as_bytes());
            out.push(b'\n');
        }
    }
    out
}

/// What is wrong with a `payloads.csv` or an `events.csv`.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ContactFileError {
    /// The file cannot be read.
    #[error("cannot read {path}: {reason}")]
    Read {
        /// The file.
        path: String,
        /// The system's message.
        reason: String,
    },
    /// The header is not the one this version writes (or one it extends).
    #[error("{path}: header {found:?} is not {expected:?} (or that followed by further columns)")]
    Header {
        /// The file.
        path: String,
        /// The header found.
        found: String,
        /// The header expected.
        expected: &'static str,
    },
    /// A cell is missing, not a number, out of range or not a known name.
    #[error("{path}, line {line}: column `{column}` = {value:?} must be {what}")]
    BadValue {
        /// The file.
        path: String,
        /// The line (1-based, the header is line 1).
        line: u64,
        /// The column's name.
        column: &'static str,
        /// The cell as written.
        value: String,
        /// What it must be.
        what: String,
    },
}

/// Reads a `payloads.csv` ([`payloads_csv`]): lines of one time make one
/// [`PayloadPoses`]; times must not decrease; positions within
/// [`crate::log::MAX_LOG_POSITION_M`], headings within [`crate::log::MAX_LOG_ANGLE_RAD`],
/// states `free`, `capturing` or `latched`. `path` names the file in errors.
pub fn read_payloads_csv(text: &str, path: &str) -> Result<Vec<PayloadPoses>, ContactFileError> {
    use crate::log::{MAX_LOG_ANGLE_RAD, MAX_LOG_DURATION_S, MAX_LOG_POSITION_M};
    let mut lines = text.lines();
    let header = lines.next().unwrap_or("");
    check_header(header, PAYLOADS_HEADER, path)?;
    let mut out: Vec<PayloadPoses> = Vec::new();
    for (i, line) in lines.enumerate() {
        let line_no = i as u64 + 2;
        let cells: Vec<&str> = line.split(',').collect();
        let cell = |c: usize, column: &'static str| -> Result<&str, ContactFileError> {
            cells
                .get(c)
                .copied()
                .ok_or_else(|| ContactFileError::BadValue {
                    path: path.into(),
                    line: line_no,
                    column,
                    value: String::new(),
                    what: "present".into(),
                })
        };
        let num = |c: usize, column: &'static str, max: f64, unit: &str| {
            let v = cell(c, column)?;
            match v.parse::<f64>() {
                Ok(x) if x.is_finite() && x.abs() <= max => Ok(x),
                _ => Err(ContactFileError::BadValue {
                    path: path.into(),
                    line: line_no,
                    column,
                    value: v.into(),
                    what: format!("a number within [-{max}, {max}] {unit}"),
                }),
            }
        };
        let t_s = num(0, "t_s", MAX_LOG_DURATION_S, "s")?;
        let name = cell(1, "payload")?;
        let pose_in_world = [
            num(2, "x_m", MAX_LOG_POSITION_M, "m")?,
            num(3, "y_m", MAX_LOG_POSITION_M, "m")?,
            num(4, "theta_rad", MAX_LOG_ANGLE_RAD, "rad")?,
        ];
        let st = cell(5, "state")?;
        let state = DockState::parse(st).ok_or_else(|| ContactFileError::BadValue {
            path: path.into(),
            line: line_no,
            column: "state",
            value: st.into(),
            what: "free, capturing or latched".into(),
        })?;
        let pose = FreePayloadPose {
            name: name.to_string(),
            pose_in_world,
            state,
        };
        match out.last_mut() {
            Some(last) if last.t_s == t_s => last.poses.push(pose),
            Some(last) if t_s < last.t_s => {
                return Err(ContactFileError::BadValue {
                    path: path.into(),
                    line: line_no,
                    column: "t_s",
                    value: cells[0].into(),
                    what: format!("at least the previous line's {}", last.t_s),
                });
            }
            _ => out.push(PayloadPoses {
                t_s,
                poses: vec![pose],
            }),
        }
    }
    Ok(out)
}

fn check_header(found: &str, expected: &'static str, path: &str) -> Result<(), ContactFileError> {
    let ok = found == expected
        || found
            .strip_prefix(expected)
            .is_some_and(|rest| rest.starts_with(','));
    if ok {
        Ok(())
    } else {
        Err(ContactFileError::Header {
            path: path.into(),
            found: found.into(),
            expected,
        })
    }
}

/// Reads an `events.csv` ([`events_csv`]); the `detail` cell is the rest of the line.
/// `path` names the file in errors.
pub fn read_events_csv(text: &str, path: &str) -> Result<Vec<ContactEvent>, ContactFileError> {
    use crate::log::MAX_LOG_DURATION_S;
    const KINDS: [ContactKind; 8] = [
        ContactKind::Contact,
        ContactKind::Capture,
        ContactKind::CaptureFailed,
        ContactKind::Latch,
        ContactKind::Release,
        ContactKind::ReleaseIgnored,
        ContactKind::EdgeHit,
        ContactKind::LeaveTable,
    ];
    let mut lines = text.lines();
    check_header(lines.next().unwrap_or(""), EVENTS_HEADER, path)?;
    let mut out = Vec::new();
    for (i, line) in lines.enumerate() {
        let line_no = i as u64 + 2;
        let cells: Vec<&str> = line.splitn(7, ',').collect();
        let bad = |column: &'static str, value: &str, what: &str| ContactFileError::BadValue {
            path: path.into(),
            line: line_no,
            column,
            value: value.into(),
            what: what.into(),
        };
        if cells.len() < 7 {
            return Err(bad("detail", line, "present (7 cells)"));
        }
        let num = |c: usize, column: &'static str, max: f64| match cells[c].parse::<f64>() {
            Ok(x) if x.is_finite() && (0.0..=max).contains(&x) => Ok(x),
            _ => Err(bad(
                column,
                cells[c],
                &format!("a number within [0, {max}]"),
            )),
        };
        let kind = KINDS
            .into_iter()
            .find(|k| k.as_str() == cells[1])
            .ok_or_else(|| bad("event", cells[1], "an event kind of events.csv"))?;
        out.push(ContactEvent {
            t_s: num(0, "t_s", MAX_LOG_DURATION_S)?,
            kind,
            body: cells[2].to_string(),
            other: cells[3].to_string(),
            speed_mps: num(4, "speed_mps", crate::log::MAX_LOG_SPEED_MPS)?,
            impulse_n_s: num(5, "impulse_n_s", 1e6)?,
            detail: cells[6].to_string(),
        });
    }
    Ok(out)
}

/// The tracking errors in the second after one capture.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct AfterCapture {
    /// Time of the capture (s).
    pub t_s: f64,
    /// The payload captured.
    pub payload: String,
    /// The payload's momentum change from just before contact to the lock (N s), or
    /// `None` when the run ended before the latch locked.
    pub impulse_n_s: Option<f64>,
    /// Largest `hypot(e_x, e_y)` over the ticks in `[t_s, t_s + 1 s)` (m).
    pub peak_position_error_m: f64,
    /// Largest `|e_theta|` over the same ticks (rad).
    pub peak_heading_error_rad: f64,
}

/// The `contacts` object of `metrics.json` (present when the scenario has a table or
/// free payloads).
#[derive(Debug, Clone, PartialEq, serde::Serialize, Default)]
pub struct ContactMetrics {
    /// `contact` events.
    pub contacts: usize,
    /// Successful captures.
    pub captures: usize,
    /// Failed capture attempts.
    pub failed_captures: usize,
    /// Latches locked.
    pub latches: usize,
    /// Releases done.
    pub releases: usize,
    /// Hits on a wall of the table.
    pub edge_hits: usize,
    /// Times a body's centre of mass left the table.
    pub table_exits: usize,
    /// Per capture, the impulse and the error peaks in the second after it.
    pub after_capture: Vec<AfterCapture>,
}

/// Counts the events and takes the error peaks of `rows` in the second after each capture.
pub fn contact_metrics(events: &[ContactEvent], rows: &[LogRow]) -> ContactMetrics {
    let count = |k: ContactKind| events.iter().filter(|e| e.kind == k).count();
    let after_capture = events
        .iter()
        .filter(|e| e.kind == ContactKind::Capture)
        .map(|c| {
            let mut pos: f64 = 0.0;
            let mut head: f64 = 0.0;
            for r in rows
                .iter()
                .filter(|r| r.t_s >= c.t_s - 1e-9 && r.t_s < c.t_s + 1.0 - 1e-9)
            {
                pos = pos.max(r.error.e.x.hypot(r.error.e.y));
                head = head.max(r.error.e.z.abs());
            }
            let impulse_n_s = events
                .iter()
                .find(|l| l.kind == ContactKind::Latch && l.body == c.body && l.t_s >= c.t_s)
                .map(|l| l.impulse_n_s);
            AfterCapture {
                t_s: c.t_s,
                payload: c.body.clone(),
                impulse_n_s,
                peak_position_error_m: pos,
                peak_heading_error_rad: head,
            }
        })
        .collect();
    ContactMetrics {
        contacts: count(ContactKind::Contact),
        captures: count(ContactKind::Capture),
        failed_captures: count(ContactKind::CaptureFailed),
        latches: count(ContactKind::Latch),
        releases: count(ContactKind::Release),
        edge_hits: count(ContactKind::EdgeHit),
        table_exits: count(ContactKind::LeaveTable),
        after_capture,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn events_csv_has_a_header_and_one_line_per_event() {
        let e = ContactEvent {
            t_s: 1.25,
            kind: ContactKind::CaptureFailed,
            body: "box".into(),
            other: SLIDER_NAME.into(),
            speed_mps: 0.5,
            impulse_n_s: 0.1,
            detail: "speed".into(),
        };
        assert_eq!(
            events_csv(&[e]),
            "t_s,event,body,other,speed_mps,impulse_n_s,detail\n1.25,capture_failed,box,slider,0.5,0.1,speed\n"
        );
    }

    fn poses_fixture() -> Vec<PayloadPoses> {
        let pose = |name: &str, p: [f64; 3], state| FreePayloadPose {
            name: name.into(),
            pose_in_world: p,
            state,
        };
        vec![
            PayloadPoses {
                t_s: 0.0,
                poses: vec![
                    pose("box", [0.5, -0.0, 1e-300], DockState::Free),
                    pose("disk", [-1.0, -1.0, -7.25], DockState::Free),
                ],
            },
            PayloadPoses {
                t_s: 0.1,
                poses: vec![
                    pose(
                        "box",
                        [0.1 + 0.2, 2.0f64.sqrt(), 6.5e9 / 1e10],
                        DockState::Capturing,
                    ),
                    pose("disk", [-999.9999999999999, 1e-7, 3.0], DockState::Latched),
                ],
            },
        ]
    }

    #[test]
    fn payloads_csv_round_trips_every_field_bit_for_bit() {
        let ticks = poses_fixture();
        let text = String::from_utf8(payloads_csv(&ticks)).unwrap();
        assert!(text.starts_with("t_s,payload,x_m,y_m,theta_rad,state\n0,box,0.5,-0,0.000"));
        assert_eq!(text.lines().count(), 1 + 4);
        let back = read_payloads_csv(&text, "payloads.csv").unwrap();
        assert_eq!(back.len(), 2);
        for (a, b) in ticks.iter().zip(&back) {
            assert_eq!(a.t_s.to_bits(), b.t_s.to_bits());
            for (p, q) in a.poses.iter().zip(&b.poses) {
                assert_eq!(p.name, q.name);
                assert_eq!(p.state, q.state);
                for i in 0..3 {
                    assert_eq!(p.pose_in_world[i].to_bits(), q.pose_in_world[i].to_bits());
                }
            }
        }
        assert_eq!(back, ticks);
        // A later version's appended column is ignored.
        let extended = text.replacen("state\n", "state,v_mps\n", 1);
        assert_eq!(read_payloads_csv(&extended, "p").unwrap(), ticks);
    }

    #[test]
    fn bad_payloads_and_events_files_name_line_column_and_value() {
        let e = read_payloads_csv("t_s,name\n", "p.csv").unwrap_err();
        assert!(matches!(e, ContactFileError::Header { .. }), "{e}");
        let e = read_payloads_csv(&format!("{PAYLOADS_HEADER}\n0,box,1,2,3,docked\n"), "p.csv")
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "p.csv, line 2: column `state` = \"docked\" must be free, capturing or latched"
        );
        let e = read_payloads_csv(&format!("{PAYLOADS_HEADER}\n0,box,NaN,2,3,free\n"), "p.csv")
            .unwrap_err();
        assert!(
            matches!(
                e,
                ContactFileError::BadValue {
                    column: "x_m",
                    line: 2,
                    ..
                }
            ),
            "{e}"
        );
        let e = read_payloads_csv(
            &format!("{PAYLOADS_HEADER}\n1,box,0,0,0,free\n0.5,box,0,0,0,free\n"),
            "p.csv",
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                ContactFileError::BadValue {
                    column: "t_s",
                    line: 3,
                    ..
                }
            ),
            "{e}"
        );
        let e = read_events_csv(
            &format!("{EVENTS_HEADER}\n1,hug,box,slider,0,0,\n"),
            "e.csv",
        )
        .unwrap_err();
        assert!(
            matches!(
                e,
                ContactFileError::BadValue {
                    column: "event",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn events_csv_reads_back_what_it_wrote() {
        let events = vec![
            ContactEvent {
                t_s: 24.255,
                kind: ContactKind::Capture,
                body: "box".into(),
                other: SLIDER_NAME.into(),
                speed_mps: 0.02009717314487633,
                impulse_n_s: 0.0,
                detail: String::new(),
            },
            ContactEvent {
                t_s: 30.0,
                kind: ContactKind::CaptureFailed,
                body: "disk".into(),
                other: SLIDER_NAME.into(),
                speed_mps: 0.5,
                impulse_n_s: 0.125,
                detail: "angle 50.000 deg > 45 deg; speed 0.5000 m/s > 0.1 m/s".into(),
            },
            ContactEvent {
                t_s: 31.5,
                kind: ContactKind::EdgeHit,
                body: SLIDER_NAME.into(),
                other: "edge_west".into(),
                speed_mps: 0.2,
                impulse_n_s: 1.1,
                detail: String::new(),
            },
        ];
        let back = read_events_csv(&events_csv(&events), "events.csv").unwrap();
        assert_eq!(back, events);
    }

    #[test]
    fn table_and_docking_ranges_name_the_key() {
        let t = TableConfig {
            size_m: [4.0, -1.0],
            edges: TableEdges::Walls,
            restitution: 0.0,
        };
        assert_eq!(t.validate().unwrap_err().key, "table.size_m[1]");
        let d = DockingSpec {
            point_in_body_m: [0.2, 0.0],
            direction_deg: 0.0,
            capture_distance_m: 0.02,
            capture_angle_deg: 20.0,
            capture_speed_mps: 0.0,
            latch_time_s: 0.1,
            capture_stiffness_n_per_m: None,
            capture_damping_n_s_per_m: None,
        };
        let e = d.validate().unwrap_err();
        assert_eq!(e.key, "docking.capture_speed_mps");
        assert_eq!(e.value, "0.0");
        let ok = DockingSpec {
            capture_speed_mps: 0.1,
            ..d
        };
        ok.validate().unwrap();
        let compliant = |k: Option<f64>, c: Option<f64>, latch: f64| DockingSpec {
            capture_stiffness_n_per_m: k,
            capture_damping_n_s_per_m: c,
            latch_time_s: latch,
            ..ok.clone()
        };
        compliant(Some(200.0), Some(5.0), 0.5).validate().unwrap();
        for (spec, key, value) in [
            (
                compliant(Some(-1.0), Some(5.0), 0.5),
                "docking.capture_stiffness_n_per_m",
                "-1.0",
            ),
            (
                compliant(Some(2e6), Some(5.0), 0.5),
                "docking.capture_stiffness_n_per_m",
                "2000000.0",
            ),
            (
                compliant(Some(200.0), Some(-2.0), 0.5),
                "docking.capture_damping_n_s_per_m",
                "-2.0",
            ),
            (
                compliant(Some(200.0), None, 0.5),
                "docking.capture_damping_n_s_per_m",
                "200.0",
            ),
            (
                compliant(None, Some(5.0), 0.5),
                "docking.capture_stiffness_n_per_m",
                "5.0",
            ),
            (
                compliant(Some(200.0), Some(5.0), 0.0),
                "docking.latch_time_s",
                "0.0",
            ),
        ] {
            let e = spec.validate().unwrap_err();
            assert_eq!((e.key.as_str(), e.value.as_str()), (key, value), "{e}");
        }
    }
}
