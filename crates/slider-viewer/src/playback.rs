//! What the viewer shows when: the view time, play/pause, speed, stepping and scrubbing,
//! and for a live run the simulation behind it. No window and no GPU here, so it is
//! tested on its own.
//!
//! Replay: the rows of a run directory; the view time moves over them.
//!
//! Live: a [`Sim`](slider_sim::sim::Sim) computes rows as the view time needs them. The view time `t_s` is the
//! accumulator: each displayed frame adds its wall-clock time times the speed, and control
//! ticks (each the fixed physics steps of one control period) run until the log reaches
//! `t_s` (one row past it, so the pose between two rows can be interpolated). A frame
//! that arrives late only runs more ticks in one go; a tick never sees the wall clock, so
//! the rows are those of `slider-twin run` whatever the frame rate. When ticking cannot
//! keep up within a frame's compute budget the view waits for the simulation (shown as
//! "sim behind") rather than skipping ticks. Stepping back in a live run moves through
//! the rows computed so far; the simulation itself is never rewound (restart `r` starts a
//! new run). Payload keys and pushes act on the simulation's present, at the next tick it
//! computes, and move the view back to the newest row first.
//!
//! The live run's directory (`log.csv`, `scenario.toml`, `metrics.json`, written with the
//! same functions as `slider-twin run`, plus `inputs.csv` when anything was done by hand)
//! is streamed by the one run session: `scenario.toml` at the start, `log.csv` as rows
//! come, `metrics.json` and `inputs.csv` when the run ends and, if it changed since, when
//! the viewer quits (`"complete": false` for a run that had not reached its end).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use slider_core::log::LogRow;
use slider_core::scenario::Scenario;
use slider_render::frame::{FrameDesc, SceneStatic, body_to_world};
use slider_render::replay::{DEFAULT_TABLE_SIZE_M, Replay, record_of};
use slider_sim::session::{RunSession, SessionError};

/// Playback speeds the faster/slower keys step through.
pub const SPEEDS: [f64; 9] = [0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 50.0];
/// Slowest and fastest playback speed.
pub const SPEED_RANGE: (f64, f64) = (0.1, 50.0);
/// A frame longer than this (s of wall clock) advances the view by this much only, so a
/// stall (the window being dragged, a debugger) does not jump the picture.
pub const MAX_FRAME_S: f64 = 0.25;
/// Impulse of a mouse push per metre of drag (N s / m); see [`PUSH_MAX_N_S`].
pub const PUSH_N_S_PER_M: f64 = 0.5;
/// Largest mouse push (N s): 0.25 N s changes the unloaded Slider's speed by ~5.5 cm/s.
pub const PUSH_MAX_N_S: f64 = 0.25;

const EPS_S: f64 = 1e-9;

pub use slider_sim::session::{ManualInput, ManualKind, inputs_csv};

/// A live run: its session streams the run directory.
struct Live {
    session: RunSession<'static>,
    /// `metrics.json` and `inputs.csv` hold the run as it is now.
    saved: bool,
    out_dir: PathBuf,
    /// Contact events already handed to the replay.
    events_seen: usize,
}

impl Live {
    fn stopped(&self) -> Option<String> {
        self.session.stopped().map(|s| s.to_string())
    }
}

/// A live run's state for the status line.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveStatus {
    /// Ticks computed so far.
    pub ticks: usize,
    /// Ticks of the whole run.
    pub n_ticks: usize,
    /// The run reached its last tick.
    pub done: bool,
    /// Manual inputs (payload keys, pushes) so far.
    pub manual_inputs: usize,
    /// Why the run stopped early, if it did.
    pub stopped: Option<String>,
}

/// Everything the status line and the timeline show.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// View time (s).
    pub t_s: f64,
    /// Playing, not paused.
    pub playing: bool,
    /// Playback speed (view seconds per wall second).
    pub speed: f64,
    /// Extent of the timeline (s): the log's, or a live run's whole duration.
    pub span_s: (f64, f64),
    /// Rows exist up to here (s).
    pub known_until_s: f64,
    /// The last frame waited for the simulation.
    pub behind: bool,
    /// The live run's state; `None` for a replay.
    pub live: Option<LiveStatus>,
}

/// The view time and what it runs over.
pub struct Playback {
    replay: Replay,
    live: Option<Live>,
    t_s: f64,
    playing: bool,
    speed: f64,
    behind: bool,
    notices: Vec<String>,
}

impl Playback {
    /// Replays a loaded run from its first row.
    pub fn replay(replay: Replay) -> Self {
        let (t0, _) = replay.time_range();
        Self {
            replay,
            live: None,
            t_s: t0,
            playing: true,
            speed: 1.0,
            behind: false,
            notices: Vec::new(),
        }
    }

    /// Starts a live run of `scenario` (its first tick is computed at once); its run
    /// directory goes to `out_dir` (`scenario.toml` at once, `log.csv` as rows come,
    /// `metrics.json` and `inputs.csv` when the run ends or the viewer quits).
    pub fn live(scenario: Scenario, out_dir: PathBuf) -> Result<Self, SessionError> {
        let session = RunSession::to_dir(&scenario, &out_dir)?;
        let replay = Replay::empty(
            &scenario.run_info(),
            scenario.desired_path_m(),
            DEFAULT_TABLE_SIZE_M,
        );
        let mut p = Self {
            replay,
            live: Some(Live {
                session,
                saved: false,
                out_dir,
                events_seen: 0,
            }),
            t_s: 0.0,
            playing: true,
            speed: 1.0,
            behind: false,
            notices: Vec::new(),
        };
        p.tick_live();
        Ok(p)
    }

    /// The rows so far, as the renderer reads them.
    pub fn rows(&self) -> &Replay {
        &self.replay
    }
    /// A live run, not a replay.
    pub fn is_live(&self) -> bool {
        self.live.is_some()
    }
    /// What does not change during the run.
    pub fn scene(&self) -> &SceneStatic {
        &self.replay.scene
    }
    /// Rows of the live run so far (empty for a replay).
    pub fn live_rows(&self) -> &[LogRow] {
        self.live.as_ref().map_or(&[], |l| l.session.rows())
    }
    /// Manual inputs of the live run so far.
    pub fn manual_inputs(&self) -> &[ManualInput] {
        self.live.as_ref().map_or(&[], |l| l.session.inputs())
    }
    /// Where a live run's directory is written.
    pub fn live_out_dir(&self) -> Option<&Path> {
        self.live.as_ref().map(|l| l.out_dir.as_path())
    }
    /// View time (s).
    pub fn t_s(&self) -> f64 {
        self.t_s
    }
    /// Playing, not paused.
    pub fn playing(&self) -> bool {
        self.playing
    }
    /// Playback speed (view seconds per wall second).
    pub fn speed(&self) -> f64 {
        self.speed
    }
    /// Messages for the user since the last call (run ended, log written, ...).
    pub fn take_notices(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notices)
    }

    /// The frame at the view time.
    pub fn frame(&self) -> Option<FrameDesc> {
        self.replay.frame_at(self.t_s)
    }

    /// Time of the newest row (s).
    pub fn known_until(&self) -> f64 {
        self.replay.time_range().1
    }

    fn start_time(&self) -> f64 {
        self.replay.time_range().0
    }

    /// The timeline's extent (s).
    pub fn span(&self) -> (f64, f64) {
        match &self.live {
            Some(l) => {
                let tc = l.session.scenario().file.timing.control_period_s;
                let last = l.session.sim().n_ticks().saturating_sub(1) as f64 * tc;
                (0.0, last.max(self.known_until()))
            }
            None => self.replay.time_range(),
        }
    }

    /// No more rows will come (a replay; a live run that ended or stopped).
    pub fn finished(&self) -> bool {
        match &self.live {
            Some(l) => l.session.ended(),
            None => true,
        }
    }

    /// Playback stands at the end of a finished run.
    pub fn at_end(&self) -> bool {
        self.finished() && self.t_s >= self.known_until() - EPS_S
    }

    /// What the status line and the timeline show now.
    pub fn status(&self) -> Status {
        Status {
            t_s: self.t_s,
            playing: self.playing,
            speed: self.speed,
            span_s: self.span(),
            known_until_s: self.known_until(),
            behind: self.behind,
            live: self.live.as_ref().map(|l| LiveStatus {
                ticks: l.session.rows().len(),
                n_ticks: l.session.sim().n_ticks(),
                done: l.session.sim().done(),
                manual_inputs: l.session.inputs().len(),
                stopped: l.stopped(),
            }),
        }
    }

    /// One control tick of a live run; false when there is none to run.
    fn tick_live(&mut self) -> bool {
        let Some(l) = self.live.as_mut() else {
            return false;
        };
        if l.session.ended() {
            return false;
        }
        let before = l.session.rows().len();
        if let Err(e) = l.session.step() {
            self.notices.push(format!("error: {e}"));
        }
        l.saved = false;
        if let Some(row) = l.session.rows().get(before) {
            if let Err(e) = self.replay.push(record_of(row)) {
                l.session.end(e.to_string());
            }
            if let Some(p) = l.session.payload_poses().get(before) {
                self.replay.push_free_payloads(p.clone());
            }
        }
        let events = l.session.sim().contact_events();
        self.replay.push_events(&events[l.events_seen..]);
        l.events_seen = events.len();
        let ended = l.session.ended();
        if let Some(why) = l.stopped() {
            self.notices.push(format!("simulation stopped: {why}"));
        } else if ended {
            let n = l.session.rows().len();
            self.notices.push(format!(
                "live run finished: {} ticks, {:.2} s",
                n,
                n as f64 * l.session.scenario().file.timing.control_period_s
            ));
        }
        if ended {
            self.save_notice();
        }
        true
    }

    /// Runs ticks until the log reaches `t_s` or `budget` is spent; true if it got there.
    fn compute_until(&mut self, t_s: f64, budget: Duration) -> bool {
        let start = Instant::now();
        while self.known_until() < t_s - EPS_S {
            if !self.tick_live() {
                return false;
            }
            if start.elapsed() > budget {
                return self.known_until() >= t_s - EPS_S;
            }
        }
        true
    }

    /// Advances the view by `wall_dt_s` of wall clock times the speed (when playing),
    /// running live ticks for at most `budget` of compute.
    pub fn advance(&mut self, wall_dt_s: f64, budget: Duration) {
        self.behind = false;
        if !self.playing {
            return;
        }
        let target = self.t_s + wall_dt_s.clamp(0.0, MAX_FRAME_S) * self.speed;
        if self.live.is_some() {
            self.compute_until(target, budget);
        }
        let end = self.known_until();
        if target >= end {
            self.t_s = end;
            if self.finished() {
                self.playing = false;
            } else {
                self.behind = target > end + EPS_S;
            }
        } else {
            self.t_s = target;
        }
    }

    /// Space: play or pause; at the end of a finished run, play again from the start.
    pub fn toggle_play(&mut self) {
        if !self.playing && self.at_end() {
            self.t_s = self.start_time();
            self.playing = true;
        } else {
            self.playing = !self.playing;
        }
    }

    /// Plays (`true`) or pauses.
    pub fn set_playing(&mut self, on: bool) {
        self.playing = on;
    }

    /// One row forward (a live run at its newest row computes the next tick) or back;
    /// pauses first.
    pub fn step(&mut self, forward: bool) {
        self.playing = false;
        let recs = &self.replay.records;
        if forward {
            let i = recs.partition_point(|r| r.t_s <= self.t_s + EPS_S);
            match recs.get(i) {
                Some(r) => self.t_s = r.t_s,
                None => {
                    if self.tick_live() {
                        self.t_s = self.known_until();
                    }
                }
            }
        } else {
            let i = recs.partition_point(|r| r.t_s < self.t_s - EPS_S);
            if i > 0 {
                self.t_s = recs[i - 1].t_s;
            }
        }
    }

    /// Moves the view by `dt_s` (a live run computes ahead as needed, within `budget`).
    pub fn jump(&mut self, dt_s: f64, budget: Duration) {
        let target = self.t_s + dt_s;
        if dt_s > 0.0 && self.live.is_some() {
            self.compute_until(target, budget);
        }
        self.t_s = target.clamp(self.start_time(), self.known_until());
    }

    /// Puts the view at `t_s`, clamped to the rows there are (a live run is not computed
    /// ahead by scrubbing).
    pub fn seek(&mut self, t_s: f64) {
        if t_s.is_finite() {
            self.t_s = t_s.clamp(self.start_time(), self.known_until());
        }
    }

    /// To the first row.
    pub fn to_start(&mut self) {
        self.t_s = self.start_time();
    }

    /// To the last row (a live run: the newest computed one).
    pub fn to_end(&mut self) {
        self.t_s = self.known_until();
    }

    /// Sets the speed, clamped to the speed range; a non-finite speed is ignored.
    pub fn set_speed(&mut self, speed: f64) {
        if speed.is_finite() {
            self.speed = speed.clamp(SPEED_RANGE.0, SPEED_RANGE.1);
        }
    }

    /// The next faster of the preset speeds (at most the fastest).
    pub fn faster(&mut self) {
        let s = SPEEDS
            .iter()
            .copied()
            .find(|s| *s > self.speed * (1.0 + 1e-9))
            .unwrap_or(SPEED_RANGE.1);
        self.set_speed(s);
    }

    /// The next slower of the preset speeds (at least the slowest).
    pub fn slower(&mut self) {
        let s = SPEEDS
            .iter()
            .rev()
            .copied()
            .find(|s| *s < self.speed * (1.0 - 1e-9))
            .unwrap_or(SPEED_RANGE.0);
        self.set_speed(s);
    }

    /// Back to the start; a live run starts over with a new simulation into the same run
    /// directory (the run so far is dropped and its files are overwritten).
    pub fn restart(&mut self) -> Result<(), SessionError> {
        if let Some(l) = self.live.take() {
            let fresh = Self::live(l.session.scenario().clone(), l.out_dir)?;
            let (playing, speed) = (self.playing, self.speed);
            *self = fresh;
            self.playing = playing;
            self.speed = speed;
        } else {
            self.t_s = self.start_time();
        }
        Ok(())
    }

    /// Number of payloads the scene declares.
    pub fn payload_count(&self) -> usize {
        self.replay.scene.payloads.len()
    }
}

/// A payload key or a push that was not done (the viewer shows it as a notice).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Refused {
    /// A payload key in a replay.
    #[error("payload keys act on live runs only (this is a replay)")]
    PayloadInReplay,
    /// A push in a replay.
    #[error("pushes act on live runs only (this is a replay)")]
    PushInReplay,
    /// `number` is 1-based, as the keys are.
    #[error("no payload {number} (the scenario declares {declared})")]
    NoPayload {
        /// The payload asked (1-based).
        number: usize,
        /// Payloads the scenario declares.
        declared: usize,
    },
    /// The live run has ended.
    #[error("the run has ended (r restarts it)")]
    Ended,
    /// The push's impulse is not finite.
    #[error("push ignored: not a finite impulse")]
    NotFinite,
    /// A release in a replay.
    #[error("releases act on live runs only (this is a replay)")]
    ReleaseInReplay,
    /// Nothing is latched.
    #[error("no free payload is held by the docking interface")]
    NothingLatched,
}

impl Playback {
    /// Live runs: attaches payload `i` if it is off, detaches it if on; a message either
    /// way (an error for a replay or an unknown payload).
    pub fn toggle_payload(&mut self, i: usize) -> Result<String, Refused> {
        let n = self.payload_count();
        let Some(l) = self.live.as_mut() else {
            return Err(Refused::PayloadInReplay);
        };
        if i >= n {
            return Err(Refused::NoPayload {
                number: i + 1,
                declared: n,
            });
        }
        if l.session.ended() {
            return Err(Refused::Ended);
        }
        let on = !l.session.sim_mut().attached()[i];
        l.session.sim_mut().set_payload(i, on);
        let tick = l.session.rows().len();
        let t_s = tick as f64 * l.session.scenario().file.timing.control_period_s;
        l.session.record_input(ManualInput {
            tick,
            t_s,
            kind: if on {
                ManualKind::Attach(i)
            } else {
                ManualKind::Detach(i)
            },
        });
        l.saved = false;
        let name = l.session.scenario().file.payloads[i].name.clone();
        self.t_s = self.known_until();
        Ok(format!(
            "{name} {} by hand at t = {t_s:.2} s",
            if on { "attached" } else { "detached" }
        ))
    }

    /// Live runs: opens the latch holding a free payload (the one docked now), as a
    /// `[[releases]]` entry does, at the simulation's present; recorded in `inputs.csv`.
    pub fn release_latch(&mut self) -> Result<String, Refused> {
        let Some(l) = self.live.as_mut() else {
            return Err(Refused::ReleaseInReplay);
        };
        if l.session.ended() {
            return Err(Refused::Ended);
        }
        let Some(k) = l
            .session
            .sim()
            .free_payloads()
            .iter()
            .position(|p| p.docked())
        else {
            return Err(Refused::NothingLatched);
        };
        l.session.sim_mut().release(k);
        let tick = l.session.rows().len();
        let t_s = tick as f64 * l.session.scenario().file.timing.control_period_s;
        l.session.record_input(ManualInput {
            tick,
            t_s,
            kind: ManualKind::Release(k),
        });
        l.saved = false;
        let name = l.session.scenario().file.free_payloads[k].name.clone();
        let events = l.session.sim().contact_events();
        self.replay.push_events(&events[l.events_seen..]);
        l.events_seen = events.len();
        self.t_s = self.known_until();
        Ok(format!("{name} released by hand at t = {t_s:.2} s"))
    }

    /// The live run a push with these numbers may act on: refused in a replay, after the
    /// run's end, or with a number that is not finite.
    fn live_for_push(
        &mut self,
        impulse_n_s: [f64; 2],
        point_m: [f64; 2],
    ) -> Result<&mut Live, Refused> {
        let Some(l) = self.live.as_mut() else {
            return Err(Refused::PushInReplay);
        };
        if l.session.ended() {
            return Err(Refused::Ended);
        }
        if !impulse_n_s.iter().chain(&point_m).all(|v| v.is_finite()) {
            return Err(Refused::NotFinite);
        }
        Ok(l)
    }

    /// Live runs: an impulse (N s, world frame) at a point of free payload `k` (m, world
    /// frame, where the payload is at the simulation's present), before the next tick.
    pub fn push_free_payload(
        &mut self,
        k: usize,
        impulse_n_s: [f64; 2],
        point_in_world_m: [f64; 2],
    ) -> Result<String, Refused> {
        let l = self.live_for_push(impulse_n_s, point_in_world_m)?;
        if !l
            .session
            .sim_mut()
            .push_free_payload(k, impulse_n_s, point_in_world_m)
        {
            return Err(Refused::NoPayload {
                number: k + 1,
                declared: l.session.scenario().file.free_payloads.len(),
            });
        }
        let tick = l.session.rows().len();
        let t_s = tick as f64 * l.session.scenario().file.timing.control_period_s;
        l.session.record_input(ManualInput {
            tick,
            t_s,
            kind: ManualKind::PushFree {
                payload: k,
                impulse_n_s,
                point_in_world_m,
            },
        });
        l.saved = false;
        let name = l.session.scenario().file.free_payloads[k].name.clone();
        self.t_s = self.known_until();
        Ok(format!(
            "push of ({:+.3}, {:+.3}) N s on {name} at t = {t_s:.2} s",
            impulse_n_s[0], impulse_n_s[1]
        ))
    }

    /// Live runs: where free payload `k` is at the simulation's present (world pose),
    /// `None` in a replay or without it.
    pub fn free_payload_now(&self, k: usize) -> Option<[f64; 3]> {
        let l = self.live.as_ref()?;
        l.session
            .sim()
            .free_payloads()
            .get(k)
            .map(|p| p.pose_in_world)
    }

    /// Live runs: an impulse (N s, world frame) at a point of the body (m, body frame),
    /// before the next tick (where that point is at the simulation's present).
    pub fn push(
        &mut self,
        impulse_n_s: [f64; 2],
        point_in_body_m: [f64; 2],
    ) -> Result<String, Refused> {
        let l = self.live_for_push(impulse_n_s, point_in_body_m)?;
        let st = l.session.sim_mut().plant_state().pose_in_world;
        let point_in_world_m = body_to_world([st.x, st.y, st.z], point_in_body_m);
        l.session.sim_mut().push(impulse_n_s, point_in_world_m);
        let tick = l.session.rows().len();
        let t_s = tick as f64 * l.session.scenario().file.timing.control_period_s;
        l.session.record_input(ManualInput {
            tick,
            t_s,
            kind: ManualKind::Push {
                impulse_n_s,
                point_in_world_m,
            },
        });
        l.saved = false;
        self.t_s = self.known_until();
        Ok(format!(
            "push of ({:+.3}, {:+.3}) N s at t = {t_s:.2} s",
            impulse_n_s[0], impulse_n_s[1]
        ))
    }

    fn save_notice(&mut self) {
        match self.save_live() {
            Ok(Some(msg)) => self.notices.push(msg),
            Ok(None) => {}
            Err(e) => self.notices.push(format!("error: {e}")),
        }
    }

    /// Writes a live run's directory if it changed since it was last written (the
    /// session flushes `log.csv` and writes `metrics.json`, with `"complete": false` for a
    /// run that has not reached its end, and `inputs.csv`); returns what was written
    /// (`None`: a replay, or nothing new).
    pub fn save_live(&mut self) -> Result<Option<String>, SessionError> {
        let Some(l) = self.live.as_mut() else {
            return Ok(None);
        };
        if l.saved {
            return Ok(None);
        }
        l.session.save()?;
        l.saved = true;
        let tc = l.session.scenario().file.timing.control_period_s;
        let what = if l.session.sim().done() {
            "live run".to_string()
        } else {
            format!(
                "partial live run ({:.2} of {:.2} s)",
                l.session.rows().len() as f64 * tc,
                l.session.sim().n_ticks() as f64 * tc
            )
        };
        let n_inputs = l.session.inputs().len();
        let hand = if n_inputs == 0 {
            String::new()
        } else {
            format!(
                ", {n_inputs} manual inputs in inputs.csv (the log differs from `slider-twin run`)"
            )
        };
        Ok(Some(format!(
            "wrote {what} to {}{hand}",
            l.out_dir.display()
        )))
    }
}

/// The impulse (N s) of a mouse push dragged by `drag_in_world_m` (m):
/// [`PUSH_N_S_PER_M`] per metre, at most [`PUSH_MAX_N_S`].
pub fn push_impulse(drag_in_world_m: [f64; 2]) -> [f64; 2] {
    let [dx, dy] = drag_in_world_m;
    let raw = [dx * PUSH_N_S_PER_M, dy * PUSH_N_S_PER_M];
    let n = raw[0].hypot(raw[1]);
    if n > PUSH_MAX_N_S {
        [raw[0] * PUSH_MAX_N_S / n, raw[1] * PUSH_MAX_N_S / n]
    } else {
        raw
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slider_core::log::write_csv;

    fn short(duration_s: f64) -> Scenario {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/fixtures/base/hold_noload.toml"
        ));
        let text = std::fs::read_to_string(path)
            .unwrap()
            .replace("duration_s = 60.0", &format!("duration_s = {duration_s}"))
            .replace("peak_after_s = 15.0", "peak_after_s = 0.5");
        Scenario::from_str_at(&text, Some(path)).unwrap()
    }

    fn csv(rows: &[LogRow]) -> Vec<u8> {
        let mut v = Vec::new();
        write_csv(&mut v, rows).unwrap();
        v
    }

    #[test]
    fn live_rows_do_not_depend_on_frame_times_or_budgets() {
        let s = short(3.0);
        let reference = slider_sim::run::run(&s, |_, _| {}).unwrap().rows;
        let dir = tempfile::tempdir().unwrap();
        // Irregular frames, tiny compute budgets, speed changes, pauses and steps.
        let mut p = Playback::live(s.clone(), dir.path().join("a")).unwrap();
        let dts = [0.016, 0.3, 0.0, 0.001, 0.05, 1.7, 0.016, 0.033];
        let mut k = 0;
        while !p.at_end() {
            let dt = dts[k % dts.len()];
            let budget = Duration::from_micros(if k % 3 == 0 { 1 } else { 20_000 });
            p.set_speed([1.0, 50.0, 0.1, 7.0][k % 4]);
            p.advance(dt, budget);
            if k % 11 == 5 {
                p.step(true);
                p.step(false);
                p.set_playing(true);
            }
            k += 1;
            assert!(k < 100_000, "playback never reached the end");
        }
        assert_eq!(csv(p.live_rows()), csv(&reference));
        // The directory is written at the end, as `run` would write it.
        let out = dir.path().join("b");
        slider_sim::run::run_to_dir(&s, &out, |_, _| {}).unwrap();
        for f in ["log.csv", "metrics.json", "scenario.toml"] {
            assert_eq!(
                std::fs::read(dir.path().join("a").join(f)).unwrap(),
                std::fs::read(out.join(f)).unwrap(),
                "{f}"
            );
        }
        assert!(!dir.path().join("a/inputs.csv").exists());
    }

    #[test]
    fn steps_move_one_row_and_live_back_stays_in_history() {
        let s = short(2.0);
        let tc = s.file.timing.control_period_s;
        let dir = tempfile::tempdir().unwrap();
        let mut p = Playback::live(s, dir.path().to_path_buf()).unwrap();
        assert_eq!(p.live_rows().len(), 1);
        p.step(true);
        assert!(!p.playing());
        assert_eq!(
            p.live_rows().len(),
            2,
            "stepping at the newest row computes one tick"
        );
        assert!((p.t_s() - tc).abs() < 1e-12);
        p.step(false);
        p.step(false);
        assert_eq!(p.t_s(), 0.0, "back stops at the first row");
        assert_eq!(p.live_rows().len(), 2, "the simulation is not rewound");
        p.step(true);
        assert_eq!(
            p.live_rows().len(),
            2,
            "forward inside history computes nothing"
        );
        // Between two rows, forward goes to the next row and back to the one before.
        p.seek(0.5 * tc);
        p.step(true);
        assert!((p.t_s() - tc).abs() < 1e-12);
        p.seek(0.5 * tc);
        p.step(false);
        assert_eq!(p.t_s(), 0.0);
        // Scrubbing does not compute ahead.
        p.seek(100.0);
        assert!((p.t_s() - tc).abs() < 1e-12);
    }

    #[test]
    fn speeds_step_and_clamp() {
        let s = short(1.0);
        let dir = tempfile::tempdir().unwrap();
        let mut p = Playback::live(s, dir.path().to_path_buf()).unwrap();
        assert_eq!(p.speed(), 1.0);
        p.faster();
        assert_eq!(p.speed(), 2.0);
        for _ in 0..20 {
            p.faster();
        }
        assert_eq!(p.speed(), 50.0);
        for _ in 0..20 {
            p.slower();
        }
        assert_eq!(p.speed(), 0.1);
        p.set_speed(3.0);
        p.slower();
        assert_eq!(p.speed(), 2.0);
        p.set_speed(1e9);
        assert_eq!(p.speed(), 50.0);
    }

    #[test]
    fn manual_inputs_change_the_run_and_are_recorded() {
        let s = short(2.0);
        let dir = tempfile::tempdir().unwrap();
        let mut p = Playback::live(s.clone(), dir.path().to_path_buf()).unwrap();
        assert!(p.toggle_payload(0).is_err(), "hold_noload has no payloads");
        let msg = p.push(push_impulse([10.0, 0.0]), [0.0, 0.0]).unwrap();
        assert!(msg.contains("+0.250"), "{msg}");
        while !p.at_end() {
            p.advance(0.1, Duration::from_secs(1));
            p.set_speed(50.0);
        }
        let reference = slider_sim::run::run(&s, |_, _| {}).unwrap().rows;
        assert_ne!(csv(p.live_rows()), csv(&reference));
        let inputs = std::fs::read_to_string(dir.path().join("inputs.csv")).unwrap();
        // At the body origin, wherever the first tick left it.
        assert!(
            inputs
                .lines()
                .nth(1)
                .unwrap()
                .starts_with("0.1,1,push,,0.25,0,0.4"),
            "{inputs}"
        );
        // Restart: a fresh run, no inputs.
        p.restart().unwrap();
        assert_eq!(p.live_rows().len(), 1);
        assert!(p.manual_inputs().is_empty());
    }

    #[test]
    fn replay_plays_to_the_end_and_space_starts_over() {
        let s = short(1.0);
        let dir = tempfile::tempdir().unwrap();
        slider_sim::run::run_to_dir(&s, dir.path(), |_, _| {}).unwrap();
        let mut p = Playback::replay(Replay::load(dir.path()).unwrap());
        assert!(!p.is_live() && p.playing());
        p.set_speed(10.0);
        p.advance(0.2, Duration::ZERO);
        assert!(p.at_end() && !p.playing());
        assert!((p.t_s() - 0.9).abs() < 1e-9);
        p.toggle_play();
        assert!(p.playing() && p.t_s() == 0.0);
        assert!(p.push([0.1, 0.0], [0.0, 0.0]).is_err());
    }

    #[test]
    fn push_is_proportional_then_capped() {
        let i = push_impulse([0.2, -0.1]);
        assert!((i[0] - 0.1).abs() < 1e-12 && (i[1] + 0.05).abs() < 1e-12);
        let i = push_impulse([3.0, 4.0]);
        assert!((i[0].hypot(i[1]) - PUSH_MAX_N_S).abs() < 1e-12);
        assert!((i[0] / i[1] - 0.75).abs() < 1e-12);
    }
}
