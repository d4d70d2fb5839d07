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
        )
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
        };
        let e = d.validate().unwrap_err();
        assert_eq!(e.key, "docking.capture_speed_mps");
        assert_eq!(e.value, "0.0");
    }
}
