//! From a run (its log rows and its [`RunInfo`]) to what the renderer draws: one
//! [`SceneStatic`] for the run and a [`FrameDesc`] at any time.
//!
//! Inputs: `log.csv` rows ([`LogRecord`]) and the [`RunInfo`] of the scenario the run
//! recorded (platform, payload shapes, steady-state bound, names); a run directory is read
//! by `slider_core::rundir`, never here. Outputs: plain frame descriptions; nothing
//! here knows the GPU, rapier or winit. Poses between two log rows are interpolated
//! linearly (heading the short way round), so a 30 fps video of a 10 Hz log moves
//! smoothly; thrusts, bounds and payloads are the row's (they are constant over a tick).
//! The desired path is the log's own `x_des_m, y_des_m`, so a converted log of a real
//! experiment replays without the trajectory generator.
//!
//! With contacts (`[table]`, `[[free_payloads]]`): the table is drawn at `[table]`'s size
//! with its walls, the free payloads at their `payloads.csv` poses (interpolated as the
//! Slider's, latch state of the tick), the docking interface on the Slider, and each
//! `events.csv` event as a marker for [`MARKER_S`] after it, placed from the tick at or
//! before the event (so within one control period of where it happened). A held free
//! payload in the log's `payloads` column colours the trail as a scheduled one does.

use std::path::{Path, PathBuf};

use crate::frame::{
    ContactFrame, ContactMarker, ContactScene, DockingGeom, FrameDesc, FreePayloadDraw, LatchDraw,
    MarkerKind, PayloadGeom, PayloadShape, SceneStatic, ThrusterGeom, TrailPoint,
};
use crate::offscreen::{Offscreen, OffscreenError};
use crate::video::{BackgroundSink, FrameSink, VideoError, VideoFormat, open_sink, write_png};
use slider_core::contact::{
    ContactEvent, ContactKind, DockState, PayloadPoses, SLIDER_NAME, TableEdges,
};
use slider_core::control::wrap_angle;
use slider_core::log::{LogRecord, LogRow};
use slider_core::rundir::{RunDir, RunDirError, RunInfo, read_run_dir};

/// Most frames one video may have (about 93 hours at 30 fps).
pub const MAX_VIDEO_FRAMES: usize = 10_000_000;

/// Intervals of the converged part of a run at whose ends an overview draws a dotted
/// steady-state bound circle ([`Replay::overview_rho_ss_centres`]).
pub const OVERVIEW_RHO_SS_INTERVALS: usize = 12;

/// A position bound counts as converged, for the overview, once `b_x <= 1.1 rho_ss`.
pub const OVERVIEW_CONVERGED: f64 = 1.1;

/// Table size drawn when nothing else is said (m): the LTU table is a few metres across.
pub const DEFAULT_TABLE_SIZE_M: [f64; 2] = [4.0, 4.0];

/// How long a contact event's marker is shown after it (s).
pub const MARKER_S: f64 = 1.0;

/// Why a run directory cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The run directory cannot be read.
    #[error("{0}")]
    RunDir(#[from] RunDirError),
    /// A row names a payload the scenario does not declare.
    #[error(
        "log payload `{name}` at t = {t_s} s is not a payload of the scenario (it declares {known:?})"
    )]
    UnknownPayload {
        /// The payload named.
        name: String,
        /// Time of the row (s).
        t_s: f64,
        /// The scenario's payloads.
        known: Vec<String>,
    },
}

/// A run ready to be drawn at any time; rows can also be pushed one by one while a
/// simulation runs ([`Replay::push`]).
pub struct Replay {
    /// What does not change during the run.
    pub scene: SceneStatic,
    /// The log rows, in time order.
    pub records: Vec<LogRecord>,
    /// Per record: indices of the attached payloads.
    attached: Vec<Vec<usize>>,
    /// Per record: load phase (0 unloaded, k = payload k attached; the last declared wins).
    phase: Vec<u8>,
    /// Per record: delta-V spent before the record's tick (m/s).
    delta_v_before: Vec<f64>,
    /// The scheduled payloads' names, then the free payloads'.
    payload_names: Vec<String>,
    /// How many of `payload_names` are scheduled payloads.
    n_scheduled: usize,
    /// The free payloads at each tick's start (`payloads.csv`), in time order.
    free_poses: Vec<PayloadPoses>,
    /// Contact event markers: time (s), place (world, m), kind.
    markers: Vec<(f64, [f64; 2], MarkerKind)>,
    /// The docking interface (point and unit direction, body frame).
    docking: Option<DockingGeom>,
    /// Half the table's size (m), for placing wall hits.
    table_half_m: [f64; 2],
    /// Mass for logs without `mass_kg` (kg), and the nominal tick for the last row (s).
    platform_mass_kg: f64,
    tick_s: f64,
}

impl Replay {
    /// Loads `dir/log.csv` and `dir/scenario.toml` ([`read_run_dir`]).
    pub fn load(dir: &Path) -> Result<Self, ReplayError> {
        Self::of_run(read_run_dir(dir)?)
    }

    /// A replay of rows read back, drawing the log's own desired path, with the run's
    /// free payload poses and contact events.
    pub fn of_run(run: RunDir) -> Result<Self, ReplayError> {
        let path = run
            .records
            .iter()
            .map(|r| [r.pose_des[0], r.pose_des[1]])
            .collect();
        let mut replay = Self::empty(&run.info, path, DEFAULT_TABLE_SIZE_M);
        let mut poses = run.payload_poses.into_iter().peekable();
        for r in run.records {
            let t = r.t_s;
            replay.push(r)?;
            while let Some(p) = poses.next_if(|p| p.t_s <= t) {
                replay.push_free_payloads(p);
            }
        }
        replay.push_events(&run.events);
        Ok(replay)
    }

    /// A replay with no rows yet, for a run, drawing `desired_path_m` as the path; the
    /// table is `info.table`'s size when the scenario has one, else `table_size_m`.
    pub fn empty(info: &RunInfo, desired_path_m: Vec<[f64; 2]>, table_size_m: [f64; 2]) -> Self {
        let p = &info.platform;
        let thrusters = (0..p.thrusters.len())
            .map(|l| ThrusterGeom {
                pos_in_body_m: p.thrusters[l].position_in_body_m,
                force_dir_in_body: p.direction_in_body(l),
            })
            .collect();
        let payloads = info
            .payloads
            .iter()
            .enumerate()
            .map(|(k, q)| PayloadGeom {
                name: format!("{} ({} kg)", q.name, q.mass_kg),
                shape: match q.shape {
                    slider_core::payload::PayloadShape::Box { size_m } => {
                        PayloadShape::Box { size_m }
                    }
                    slider_core::payload::PayloadShape::Disk { radius_m } => {
                        PayloadShape::Disk { radius_m }
                    }
                },
                pos_in_body_m: q.position_in_body_m,
                angle_in_body_rad: q.angle_rad,
                colour_index: (k + 1).min(u8::MAX as usize) as u8,
            })
            .collect();
        let geom =
            |name: String, shape: slider_core::payload::PayloadShape, colour: usize| PayloadGeom {
                name,
                shape: match shape {
                    slider_core::payload::PayloadShape::Box { size_m } => {
                        PayloadShape::Box { size_m }
                    }
                    slider_core::payload::PayloadShape::Disk { radius_m } => {
                        PayloadShape::Disk { radius_m }
                    }
                },
                pos_in_body_m: [0.0; 2],
                angle_in_body_rad: 0.0,
                colour_index: colour.min(u8::MAX as usize) as u8,
            };
        let n_scheduled = info.payloads.len();
        let docking = info.docking.as_ref().map(|d| DockingGeom {
            point_in_body_m: d.point_in_body_m,
            direction_in_body: d.direction_in_body(),
        });
        let contact = ContactScene {
            walls: info
                .table
                .as_ref()
                .is_some_and(|t| t.edges == TableEdges::Walls),
            free_payloads: info
                .free_payloads
                .iter()
                .enumerate()
                .map(|(k, q)| {
                    geom(
                        format!("{} ({} kg, free)", q.name, q.mass_kg),
                        q.shape.clone(),
                        n_scheduled + k + 1,
                    )
                })
                .collect(),
            docking,
        };
        let table_size_m = info.table.as_ref().map_or(table_size_m, |t| t.size_m);
        let scene = SceneStatic {
            table_size_m,
            footprint_m: p.footprint_m,
            thrusters,
            payloads,
            desired_path_m,
            rho_ss_m: info.rho_ss_m,
            controller_name: info.controller_name.clone(),
            scenario_name: info.scenario_name.clone(),
            thrust_max_n: p.thrust_max_n,
            contact,
        };
        Replay {
            scene,
            records: Vec::new(),
            attached: Vec::new(),
            phase: Vec::new(),
            delta_v_before: Vec::new(),
            payload_names: (info.payloads.iter().map(|q| q.name.clone()))
                .chain(info.free_payloads.iter().map(|q| q.name.clone()))
                .collect(),
            n_scheduled,
            free_poses: Vec::new(),
            markers: Vec::new(),
            docking,
            table_half_m: table_size_m.map(|v| v / 2.0),
            platform_mass_kg: p.mass_kg,
            tick_s: info.control_period_s,
        }
    }

    /// Appends one row (time must increase; the log reader already checks that).
    pub fn push(&mut self, r: LogRecord) -> Result<(), ReplayError> {
        let mut on = Vec::new();
        for n in &r.payloads {
            match self.payload_names.iter().position(|m| m == n) {
                Some(i) => on.push(i),
                None => {
                    return Err(ReplayError::UnknownPayload {
                        name: n.clone(),
                        t_s: r.t_s,
                        known: self.payload_names.clone(),
                    });
                }
            }
        }
        // delta-V of the previous row, now that its tick length is known
        let dv = match self.records.last() {
            Some(prev) => {
                let k = self.records.len() - 1;
                self.delta_v_before[k]
                    + prev.thrust_n.iter().sum::<f64>() * (r.t_s - prev.t_s)
                        / prev.mass_kg.unwrap_or(self.platform_mass_kg)
            }
            None => 0.0,
        };
        self.phase.push(
            on.iter()
                .map(|i| (i + 1).min(u8::MAX as usize) as u8)
                .max()
                .unwrap_or(0),
        );
        self.attached.push(on);
        self.delta_v_before.push(dv);
        self.records.push(r);
        Ok(())
    }

    /// Appends the free payloads at one tick's start (a `payloads.csv` tick); times must
    /// not decrease. Names not of the scenario's free payloads are not drawn (the run
    /// directory reader refuses them).
    pub fn push_free_payloads(&mut self, poses: PayloadPoses) {
        if self.free_poses.last().is_some_and(|l| poses.t_s < l.t_s) {
            return;
        }
        self.free_poses.push(poses);
    }

    /// Adds markers for contact events (an `events.csv`'s, or a live run's new ones),
    /// placed from the tick at or before each (module doc); `release_ignored` has none.
    pub fn push_events(&mut self, events: &[ContactEvent]) {
        for e in events {
            let kind = match e.kind {
                ContactKind::Capture | ContactKind::Latch => MarkerKind::Capture,
                ContactKind::CaptureFailed => MarkerKind::CaptureFailed,
                ContactKind::Contact | ContactKind::EdgeHit | ContactKind::LeaveTable => {
                    MarkerKind::Contact
                }
                ContactKind::Release => MarkerKind::Release,
                ContactKind::ReleaseIgnored => continue,
            };
            if let Some(at) = self.event_place(e)
                && at.iter().all(|v| v.is_finite())
            {
                self.markers.push((e.t_s, at, kind));
            }
        }
    }

    /// Where an event is drawn (module doc), from the tick at or before it.
    fn event_place(&self, e: &ContactEvent) -> Option<[f64; 2]> {
        let r = self.records.get(self.index_at(e.t_s))?;
        let slider = r.pose;
        let centre = |name: &str| -> Option<[f64; 2]> {
            if name == SLIDER_NAME {
                return Some([slider[0], slider[1]]);
            }
            let j = self
                .free_poses
                .partition_point(|p| p.t_s <= e.t_s)
                .saturating_sub(1);
            let p = self
                .free_poses
                .get(j)?
                .poses
                .iter()
                .find(|p| p.name == name)?;
            Some([p.pose_in_world[0], p.pose_in_world[1]])
        };
        let dock = || {
            self.docking
                .map(|d| crate::frame::body_to_world(slider, d.point_in_body_m))
        };
        match e.kind {
            ContactKind::Capture
            | ContactKind::CaptureFailed
            | ContactKind::Latch
            | ContactKind::Release
            | ContactKind::ReleaseIgnored => dock().or_else(|| centre(&e.body)),
            ContactKind::Contact => {
                let (a, b) = (centre(&e.body)?, centre(&e.other)?);
                Some([(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0])
            }
            ContactKind::EdgeHit => {
                let c = centre(&e.body)?;
                let [a, b] = self.table_half_m;
                Some(match e.other.as_str() {
                    "edge_east" => [a, c[1]],
                    "edge_west" => [-a, c[1]],
                    "edge_north" => [c[0], b],
                    "edge_south" => [c[0], -b],
                    _ => c,
                })
            }
            ContactKind::LeaveTable => centre(&e.body),
        }
    }

    /// The free payloads and the markers at time `t_s`.
    fn contact_at(&self, t_s: f64) -> ContactFrame {
        let mut out = ContactFrame::default();
        if !self.free_poses.is_empty() {
            let j = self
                .free_poses
                .partition_point(|p| p.t_s <= t_s)
                .saturating_sub(1);
            let now = &self.free_poses[j];
            let next = self.free_poses.get(j + 1).filter(|n| n.t_s > now.t_s);
            for p in &now.poses {
                let Some(index) = self.payload_names[self.n_scheduled..]
                    .iter()
                    .position(|n| *n == p.name)
                else {
                    continue;
                };
                let pose = match next.and_then(|n| n.poses.iter().find(|q| q.name == p.name)) {
                    Some(q) if t_s > now.t_s => {
                        let u = ((t_s - now.t_s) / (next.expect("found").t_s - now.t_s))
                            .clamp(0.0, 1.0);
                        lerp_pose(p.pose_in_world, q.pose_in_world, u)
                    }
                    _ => p.pose_in_world,
                };
                out.free_payloads.push(FreePayloadDraw {
                    index,
                    pose_in_world: pose,
                    latch: match p.state {
                        DockState::Free => LatchDraw::Free,
                        DockState::Capturing => LatchDraw::Capturing,
                        DockState::Latched => LatchDraw::Latched,
                    },
                });
            }
        }
        for &(t_e, at, kind) in &self.markers {
            let age = (t_s - t_e) / MARKER_S;
            if (0.0..=1.0).contains(&age) {
                out.markers.push(ContactMarker {
                    pos_in_world_m: at,
                    kind,
                    age,
                });
            }
        }
        out
    }

    /// Delta-V spent over the whole log (m/s).
    pub fn delta_v_total(&self) -> f64 {
        match self.records.last() {
            Some(r) => {
                let k = self.records.len() - 1;
                self.delta_v_before[k]
                    + r.thrust_n.iter().sum::<f64>() * self.tick_s
                        / r.mass_kg.unwrap_or(self.platform_mass_kg)
            }
            None => 0.0,
        }
    }

    /// Delta-V spent up to `t_s` (m/s; clamped to the log, 0 before the first row), the
    /// number the HUD shows: every row before, plus the row open at `t_s` for the part of
    /// its tick gone by. At the last row it is [`Replay::delta_v_total`] less that row's
    /// own tick.
    pub fn delta_v_at(&self, t_s: f64) -> f64 {
        if self.records.is_empty() {
            return 0.0;
        }
        let (t0, t1) = self.time_range();
        let t = t_s.clamp(t0, t1);
        let k = self.index_at(t);
        let r = &self.records[k];
        let tick = self
            .records
            .get(k + 1)
            .map(|n| n.t_s - r.t_s)
            .unwrap_or(self.tick_s);
        let mass = r.mass_kg.unwrap_or(self.platform_mass_kg);
        self.delta_v_before[k] + r.thrust_n.iter().sum::<f64>() * (t - r.t_s).min(tick) / mass
    }

    /// The scenario's payload names, in declaration order (payload k is load phase k + 1):
    /// the scheduled payloads', then the free payloads' (a held free payload is in the
    /// log's `payloads` column).
    pub fn payload_names(&self) -> &[String] {
        &self.payload_names
    }

    /// What the scope panels' header says at `t_s` (clamped to the log): load, mass and
    /// delta-V so far, as the scene's HUD does.
    pub fn hud_at(&self, t_s: f64) -> crate::scopes::HudText {
        let (t0, t1) = self.time_range();
        let t = t_s.clamp(t0, t1);
        let (load, mass_kg) = match self.records.get(self.index_at(t)) {
            Some(r) => (
                if r.payloads.is_empty() {
                    "none".to_string()
                } else {
                    r.payloads.join(" + ")
                },
                r.mass_kg.unwrap_or(self.platform_mass_kg),
            ),
            None => ("none".to_string(), self.platform_mass_kg),
        };
        crate::scopes::HudText {
            scenario: self.scene.scenario_name.clone(),
            t_s: t,
            load,
            mass_kg,
            delta_v_mps: self.delta_v_at(t),
        }
    }

    /// First and last log times (s); `(0, 0)` before the first row.
    pub fn time_range(&self) -> (f64, f64) {
        match (self.records.first(), self.records.last()) {
            (Some(a), Some(b)) => (a.t_s, b.t_s),
            _ => (0.0, 0.0),
        }
    }

    /// Index of the last record at or before `t_s` (the first one before the log starts).
    pub fn index_at(&self, t_s: f64) -> usize {
        self.records
            .partition_point(|r| r.t_s <= t_s)
            .saturating_sub(1)
    }

    /// The frame at time `t_s` (clamped to the log); `None` before the first row.
    pub fn frame_at(&self, t_s: f64) -> Option<FrameDesc> {
        if self.records.is_empty() {
            return None;
        }
        let (t0, t1) = self.time_range();
        let t = t_s.clamp(t0, t1);
        let k = self.index_at(t);
        let r = &self.records[k];
        let (pose, pose_des) = match self.records.get(k + 1) {
            Some(n) if n.t_s > r.t_s => {
                let u = (t - r.t_s) / (n.t_s - r.t_s);
                (
                    lerp_pose(r.pose, n.pose, u),
                    lerp_pose(r.pose_des, n.pose_des, u),
                )
            }
            _ => (r.pose, r.pose_des),
        };
        let mut trail: Vec<TrailPoint> = self.records[..=k]
            .iter()
            .zip(&self.phase)
            .map(|(q, ph)| TrailPoint {
                pos_in_world_m: [q.pose[0], q.pose[1]],
                phase: *ph,
            })
            .collect();
        trail.push(TrailPoint {
            pos_in_world_m: [pose[0], pose[1]],
            phase: self.phase[k],
        });
        let violated = r.e[0].abs() >= r.b[0] || r.e[1].abs() >= r.b[1];
        let mass = r.mass_kg.unwrap_or(self.platform_mass_kg);
        let load = if self.attached[k].is_empty() {
            "none".to_string()
        } else {
            self.attached[k]
                .iter()
                .map(|i| self.payload_names[*i].clone())
                .collect::<Vec<_>>()
                .join(" + ")
        };
        let dv = self.delta_v_at(t);
        let mark = |e: f64, b: f64| if e.abs() >= b { "  OUT" } else { "" };
        let hud_lines = vec![
            format!("load      {load}"),
            format!("mass      {mass:.3} kg"),
            format!(
                "e_x   {:+.3} m   |b| {:.3}{}",
                r.e[0],
                r.b[0],
                mark(r.e[0], r.b[0])
            ),
            format!(
                "e_y   {:+.3} m   |b| {:.3}{}",
                r.e[1],
                r.b[1],
                mark(r.e[1], r.b[1])
            ),
            format!(
                "e_th  {:+.3} rad |b| {:.3}{}",
                r.e[2],
                r.b[2],
                mark(r.e[2], r.b[2])
            ),
            format!(
                "ed_x  {:+.3} m/s |b| {:.3}{}",
                r.ed[0],
                r.bd[0],
                mark(r.ed[0], r.bd[0])
            ),
            format!(
                "ed_y  {:+.3} m/s |b| {:.3}{}",
                r.ed[1],
                r.bd[1],
                mark(r.ed[1], r.bd[1])
            ),
            format!(
                "ed_th {:+.3} r/s |b| {:.3}{}",
                r.ed[2],
                r.bd[2],
                mark(r.ed[2], r.bd[2])
            ),
            format!("delta-V   {dv:.3} m/s"),
        ];
        Some(FrameDesc {
            t_s: t,
            pose_in_world: pose,
            desired_pose_in_world: pose_des,
            trail,
            bound_m: r.b[0],
            bound_violated: violated,
            rho_ss_centres_in_world_m: Vec::new(),
            thrust_n: r.thrust_n.to_vec(),
            // A held free payload is drawn at its own logged pose, not at a mount.
            attached_payloads: (self.attached[k].iter().copied())
                .filter(|i| *i < self.n_scheduled)
                .collect(),
            hud_lines,
            contact: self.contact_at(t),
        })
    }

    /// Where an overview draws the dotted steady-state bound circle besides the desired
    /// position at the end, as the paper's Fig. 11 draws several along the desired path:
    /// at the desired position of [`OVERVIEW_RHO_SS_INTERVALS`] + 1 evenly spaced times
    /// from the first row whose position bound `b_x` has converged (is at most
    /// [`OVERVIEW_CONVERGED`] times `rho_ss`) to the last row, skipping a centre within
    /// `rho_ss` of one already placed or of the last desired position (a lap the path
    /// repeats, or a hold). Empty when the bound never converges in the log (a short run)
    /// or `rho_ss` is 0.
    ///
    /// Chosen so: before convergence `rho_ss` is not what bounds the error, so circles
    /// there would mislead; 12 intervals give a circle every 30 degrees of a circle that the
    /// converged part of the run goes round once, and for the tracking experiment (one lap
    /// per 60 s, converged from about 90 s to 180 s) one every 45 degrees.
    pub fn overview_rho_ss_centres(&self) -> Vec<[f64; 2]> {
        let rho = self.scene.rho_ss_m;
        let Some(first) = self
            .records
            .iter()
            .position(|r| r.b[0] <= OVERVIEW_CONVERGED * rho)
        else {
            return Vec::new();
        };
        if rho <= 0.0 {
            return Vec::new();
        }
        let (t0, t1) = (self.records[first].t_s, self.time_range().1);
        let at = |t: f64| {
            let k = self.index_at(t);
            let r = &self.records[k];
            match self.records.get(k + 1) {
                Some(n) if n.t_s > r.t_s => {
                    let u = ((t - r.t_s) / (n.t_s - r.t_s)).clamp(0.0, 1.0);
                    let p = lerp_pose(r.pose_des, n.pose_des, u);
                    [p[0], p[1]]
                }
                _ => [r.pose_des[0], r.pose_des[1]],
            }
        };
        let mut placed = vec![at(t1)];
        for k in 0..=OVERVIEW_RHO_SS_INTERVALS {
            let t = t0 + (t1 - t0) * k as f64 / OVERVIEW_RHO_SS_INTERVALS as f64;
            let c = at(t);
            if placed
                .iter()
                .all(|q| (q[0] - c[0]).hypot(q[1] - c[1]) >= rho)
            {
                placed.push(c);
            }
        }
        placed.remove(0);
        placed
    }

    /// Frame times from `from_s` to `to_s` (both clamped to the log) at `fps`.
    pub fn frame_times(&self, fps: f64, from_s: Option<f64>, to_s: Option<f64>) -> Vec<f64> {
        let (t0, t1) = self.time_range();
        let a = from_s.unwrap_or(t0).clamp(t0, t1);
        let b = to_s.unwrap_or(t1).clamp(a, t1);
        // counted in f64 so a huge range cannot overflow; capped (the CLI refuses first)
        let n = (((b - a) * fps).floor() + 1.0).min(MAX_VIDEO_FRAMES as f64) as usize;
        (0..n).map(|i| a + i as f64 / fps).collect()
    }
}

/// Linear blend written as `a (1 - u) + b u`, finite for any finite ends (the form
/// `a + (b - a) u` overflows for ends of opposite sign near the f64 range); the heading
/// goes the short way round when its difference is finite.
fn lerp_pose(a: [f64; 3], b: [f64; 3], u: f64) -> [f64; 3] {
    let mix = |x: f64, y: f64| x * (1.0 - u) + y * u;
    let d = b[2] - a[2];
    let theta = if d.is_finite() {
        a[2] + wrap_angle(d) * u
    } else {
        mix(a[2], b[2])
    };
    [mix(a[0], b[0]), mix(a[1], b[1]), theta]
}

/// The log record of a simulation row (what `log.csv` would read back as).
pub fn record_of(row: &LogRow) -> LogRecord {
    let v = |x: &slider_core::msg::Vec3| [x.x, x.y, x.z];
    LogRecord {
        t_s: row.t_s,
        pose: v(&row.state.pose_in_world),
        vel: v(&row.state.vel_in_world),
        pose_des: v(&row.reference.pose_in_world),
        e: v(&row.error.e),
        ed: v(&row.error.ed),
        b: v(&row.bounds.b),
        bd: v(&row.bounds.bd),
        tau: v(&row.control.tau_in_world),
        wrench_body: v(&row.delivered.wrench_in_body),
        thrust_n: row.delivered.thrust_n,
        gains: row.control.gains,
        mass_kg: Some(row.state.mass_kg),
        payloads: if row.payloads == "none" {
            Vec::new()
        } else {
            row.payloads.split('+').map(str::to_string).collect()
        },
    }
}

/// What a render job makes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Output {
    /// A sequence of frames at `fps`: numbered PNGs, an animated PNG or an MP4.
    Frames(VideoFormat),
    /// One PNG at a time (s).
    Still(f64),
    /// One PNG of the whole run: path, trail coloured by load phase, final pose.
    Overview,
}

/// Errors of a render job.
#[derive(Debug, thiserror::Error)]
pub enum RenderJobError {
    /// No GPU, or a frame could not be drawn or read back.
    #[error("{0}")]
    Offscreen(#[from] OffscreenError),
    /// A frame file or video could not be written.
    #[error("{0}")]
    Video(#[from] VideoError),
    /// The run could not be read.
    #[error("{0}")]
    Replay(#[from] ReplayError),
    /// The log has no row to draw; the message says which.
    #[error("nothing to render: {0}")]
    Empty(String),
}

/// Where the frames of `format` go inside `out_dir`.
pub fn output_path(out_dir: &Path, output: Output) -> PathBuf {
    match output {
        Output::Frames(VideoFormat::PngSequence) => out_dir.join("frames"),
        Output::Frames(VideoFormat::Apng) => out_dir.join("replay.apng"),
        Output::Frames(VideoFormat::Mp4) => out_dir.join("replay.mp4"),
        Output::Still(t) => out_dir.join(format!("still_{t:08.2}s.png")),
        Output::Overview => out_dir.join("overview.png"),
    }
}

/// Renders `times` of a replay into a frame sink; `progress(done, total)` after each
/// frame. Encoding runs on its own thread while the next frame renders. Returns the
/// number of frames written.
pub fn render_frames(
    replay: &Replay,
    offscreen: &mut Offscreen,
    format: VideoFormat,
    path: &Path,
    fps: f64,
    times: &[f64],
    mut progress: impl FnMut(usize, usize),
) -> Result<u32, RenderJobError> {
    if times.is_empty() || replay.records.is_empty() {
        return Err(RenderJobError::Empty(format!(
            "no frame times in the log for {}",
            path.display()
        )));
    }
    let (w, h) = (offscreen.options.width, offscreen.options.height);
    let sink = open_sink(format, path, w, h, fps, times.len() as u32)?;
    let mut sink: Box<dyn FrameSink> = Box::new(BackgroundSink::new(sink, 3));
    let mut buf = Vec::new();
    for (i, t) in times.iter().enumerate() {
        let frame = replay.frame_at(*t).expect("replay has rows");
        if offscreen.render_rgba_pipelined(&replay.scene, &frame, &mut buf)? {
            buf = sink.write_frame_owned(std::mem::take(&mut buf))?;
        }
        progress(i + 1, times.len());
    }
    if offscreen.finish_pipeline(&mut buf)? {
        sink.write_frame_owned(buf)?;
    }
    Ok(sink.finish()?)
}

/// Renders one PNG at time `t_s`.
pub fn render_still(
    replay: &Replay,
    offscreen: &mut Offscreen,
    t_s: f64,
    path: &Path,
) -> Result<(), RenderJobError> {
    let frame = replay
        .frame_at(t_s)
        .ok_or_else(|| RenderJobError::Empty("the log has no rows".into()))?;
    let mut buf = Vec::new();
    offscreen.render_rgba(&replay.scene, &frame, &mut buf)?;
    write_png(
        path,
        offscreen.options.width,
        offscreen.options.height,
        &buf,
    )?;
    Ok(())
}

/// Renders one PNG of the whole run, like the paper's Fig. 11: the desired path, the
/// whole trail coloured by load phase, the dotted steady-state bound along the desired
/// path once the bound has converged ([`Replay::overview_rho_ss_centres`]), the final
/// pose and bound, with a summary instead of the live HUD and no plumes.
pub fn render_overview(
    replay: &Replay,
    offscreen: &mut Offscreen,
    path: &Path,
) -> Result<(), RenderJobError> {
    let (_, t1) = replay.time_range();
    let mut frame = replay
        .frame_at(t1)
        .ok_or_else(|| RenderJobError::Empty("the log has no rows".into()))?;
    frame.thrust_n.iter_mut().for_each(|t| *t = 0.0);
    let n = replay.records.len();
    let out_rate_ticks = |i: usize| {
        replay
            .records
            .iter()
            .filter(|r| r.ed[i].abs() >= r.bd[i])
            .count()
    };
    let out_ticks = |i: usize| {
        replay
            .records
            .iter()
            .filter(|r| r.e[i].abs() >= r.b[i])
            .count()
    };
    let rms =
        |i: usize| (replay.records.iter().map(|r| r.e[i] * r.e[i]).sum::<f64>() / n as f64).sqrt();
    // load phases: start times of each change of attached payloads
    let mut phases = Vec::new();
    for k in 0..n {
        if k == 0 || replay.attached[k] != replay.attached[k - 1] {
            let names: Vec<String> = replay.attached[k]
                .iter()
                .map(|i| replay.payload_names[*i].clone())
                .collect();
            phases.push(format!(
                "{} s {}",
                (replay.records[k].t_s * 10.0).round() / 10.0,
                if names.is_empty() {
                    "none".into()
                } else {
                    names.join("+")
                }
            ));
        }
    }
    let mut hud = vec![
        format!("whole run, {:.1} s", t1 - replay.records[0].t_s),
        format!("RMS e_x {:.3} m, e_y {:.3} m", rms(0), rms(1)),
        format!("RMS e_th {:.3} rad", rms(2)),
        "ticks out of b(t):".to_string(),
        format!(
            "  x {}, y {}, th {}",
            out_ticks(0),
            out_ticks(1),
            out_ticks(2)
        ),
        "ticks out of bd(t):".to_string(),
        format!(
            "  x {}, y {}, th {}",
            out_rate_ticks(0),
            out_rate_ticks(1),
            out_rate_ticks(2)
        ),
        format!("delta-V {:.2} m/s", replay.delta_v_total()),
        "loads:".to_string(),
    ];
    hud.extend(phases.into_iter().map(|p| format!("  from {p}")));
    frame.hud_lines = hud;
    frame.rho_ss_centres_in_world_m = replay.overview_rho_ss_centres();
    let mut opts = offscreen.options;
    opts.layers.plumes = false;
    let saved = offscreen.options;
    offscreen.set_options(opts)?;
    let mut buf = Vec::new();
    let res = offscreen.render_rgba(&replay.scene, &frame, &mut buf);
    offscreen.set_options(saved)?;
    res?;
    write_png(path, opts.width, opts.height, &buf)?;
    Ok(())
}
