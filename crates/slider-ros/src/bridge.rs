//! `slider-twin bridge`: the twin as a stand-in for the table on ROS 2. Each control tick
//! it publishes what the motion capture measured (the scenario's measurement model), the
//! reference and the bounds, and runs the tick on the command a ROS 2 controller sent
//! (thrusts, valve states or a body wrench, through [`Pipeline::commanded`]); payload
//! events attach or detach payloads. The run is a normal run session
//! ([`RunSession`]): `log.csv`, `metrics.json`, `scenario.toml`, plus `bridge.json`
//! (counters, latency, tick rate) and `bridge_events.csv` (each refusal, timeout, late
//! tick, payload event).
//!
//! Clocks: [`ClockMode::Lockstep`] publishes `/clock` and runs one tick per command
//! received (the tick's command is the first valid one after its pose); no command within
//! the timeout (wall time) runs the tick with every valve closed, so a dead peer cannot
//! hang the bridge. [`ClockMode::Realtime`] paces ticks by the wall clock: tick `k`'s pose
//! goes out at `t0 + k T`, and at `t0 + (k+1) T` tick `k` runs on the latest valid
//! command (held), or with every valve closed when that command is older than the
//! timeout; a tick processed more than a tenth of a period after its time is late
//! (counted, logged). Limits: the pose is the measurement the controller would see at
//! the tick (one sample per tick, stamped with its capture time), not every motion-capture
//! sample; wall-clock figures in `bridge.json` differ from run to run, `log.csv` does not
//! for the same commands.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::Serialize;
use slider_core::msg::ControlInput;
use slider_core::scenario::Scenario;
use slider_record::ros::{
    Clock, Float64MultiArray, Header, MultiArrayLayout, Odometry, Pose, PoseStamped, StringMsg,
    Time, UInt8MultiArray, WrenchStamped, topic, type_name as ty,
};
use slider_sim::commanded::{Command, CommandSlot};
use slider_sim::session::{
    Interrupt, ManualInput, ManualKind, RunOutcome, RunSession, SessionError,
};
use slider_sim::sim::{Pipeline, SimError};

use crate::command::{self, Refusal, ValveTiming};
use crate::dds::{self, Dds, DdsConfig, DdsError, Pub, Sub};

/// How the bridge's ticks follow time.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClockMode {
    /// Paced by the wall clock.
    Realtime,
    /// One tick per command; `/clock` published.
    Lockstep,
}

impl ClockMode {
    /// `realtime` / `lockstep`.
    pub fn as_str(self) -> &'static str {
        match self {
            ClockMode::Realtime => "realtime",
            ClockMode::Lockstep => "lockstep",
        }
    }
}

/// The bridge's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeConfig {
    /// The clock.
    pub clock: ClockMode,
    /// Domain ID and network.
    pub dds: DdsConfig,
    /// No valid command for this long (s, wall time): every valve closed.
    pub command_timeout_s: f64,
    /// How long to wait for a peer before the first tick (s).
    pub wait_peer_s: f64,
}

/// Why the bridge could not run.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// A setting out of range.
    #[error("{what} = {value} ({rule})")]
    Config {
        /// The setting.
        what: &'static str,
        /// Its value.
        value: f64,
        /// The rule.
        rule: &'static str,
    },
    /// The DDS side failed.
    #[error(transparent)]
    Dds(#[from] DdsError),
    /// The run session failed (pipeline, files).
    #[error(transparent)]
    Session(#[from] SessionError),
    /// `bridge.json` or `bridge_events.csv` could not be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The system's message.
        reason: String,
    },
}

/// The counters and figures written to `bridge.json`.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct BridgeStats {
    /// `realtime` or `lockstep`.
    pub clock: String,
    /// Ticks run.
    pub ticks: usize,
    /// Ticks run on a command received (lockstep: its own; realtime: the latest held).
    pub commanded_ticks: usize,
    /// Ticks run with every valve closed because no valid command came within the timeout.
    pub timeout_ticks: usize,
    /// Times the bridge went into timeout (a run of timed-out ticks counts once).
    pub timeouts: usize,
    /// Messages refused (never applied), by topic.
    pub refused: std::collections::BTreeMap<String, usize>,
    /// Payload events applied.
    pub payload_events: usize,
    /// Realtime: ticks processed more than a tenth of a period after their time.
    pub late_ticks: usize,
    /// Wall time from publishing a tick's odometry to its command received (lockstep:
    /// and the tick run), ms: median, 99th percentile, maximum, samples.
    pub latency_ms: Option<Latency>,
    /// Lockstep: ticks per second of wall time, first pose to last tick.
    pub ticks_per_s: Option<f64>,
}

/// A latency distribution (ms).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Latency {
    /// Median (ms).
    pub median: f64,
    /// 99th percentile, nearest rank (ms).
    pub p99: f64,
    /// Maximum (ms).
    pub max: f64,
    /// Samples.
    pub n: usize,
}

impl Latency {
    /// Median, nearest-rank 99th percentile and maximum of `samples_ms`; `None` if empty.
    pub fn of(samples_ms: &[f64]) -> Option<Latency> {
        if samples_ms.is_empty() {
            return None;
        }
        let mut s = samples_ms.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let rank = |p: f64| s[((p * n as f64).ceil() as usize).clamp(1, n) - 1];
        let median = if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        };
        Some(Latency {
            median,
            p99: rank(0.99),
            max: s[n - 1],
            n,
        })
    }
}

/// What a bridged run gives back: the session's outcome and the bridge's figures.
pub struct BridgeOutcome {
    /// Rows, metrics, why it stopped, the run directory.
    pub run: RunOutcome,
    /// The counters and figures (also in `bridge.json`).
    pub stats: BridgeStats,
    /// Every latency sample of [`BridgeStats::latency_ms`] (ms), in tick order, for
    /// percentiles over several runs (the bridge benchmark).
    pub latencies_ms: Vec<f64>,
    /// Wall time from the first pose published to the last tick run (s): the time of the
    /// ticks, without the wait for a peer.
    pub ticks_wall_s: f64,
}

/// The bridge's DDS endpoints.
struct Endpoints {
    pose: Pub<PoseStamped>,
    odom: Pub<Odometry>,
    reference: Pub<PoseStamped>,
    bounds: Pub<Float64MultiArray>,
    clock: Pub<Clock>,
    thrust: Sub<Float64MultiArray>,
    valves: Sub<UInt8MultiArray>,
    wrench: Sub<WrenchStamped>,
    payload: Sub<StringMsg>,
}

/// One thing taken from the readers.
enum Incoming {
    Command(Command),
    Payload(command::PayloadEvent, String),
    Refused(Refusal),
}

impl Endpoints {
    fn new(dds: &mut Dds) -> Result<Self, DdsError> {
        let s = dds::sensor_qos;
        let c = dds::command_qos;
        Ok(Self {
            pose: dds.publisher(topic::POSE, ty::POSE_STAMPED, s())?,
            odom: dds.publisher(topic::ODOM, ty::ODOMETRY, s())?,
            reference: dds.publisher(topic::REFERENCE, ty::POSE_STAMPED, s())?,
            bounds: dds.publisher(topic::BOUNDS, ty::FLOAT64_ARRAY, s())?,
            clock: dds.publisher(topic::CLOCK, ty::CLOCK, s())?,
            thrust: dds.subscription(topic::THRUST_CMD, ty::FLOAT64_ARRAY, c())?,
            valves: dds.subscription(topic::VALVES, ty::UINT8_ARRAY, c())?,
            wrench: dds.subscription(topic::WRENCH_CMD, ty::WRENCH_STAMPED, c())?,
            payload: dds.subscription(topic::PAYLOAD, ty::STRING, c())?,
        })
    }

    /// The next message of any reader (payload events first), checked.
    fn take(
        &self,
        valve_timing: &ValveTiming,
        payloads: &[&str],
        free_payloads: &[&str],
    ) -> Option<Incoming> {
        let thrust_max_n = valve_timing.thrust_max_n;
        fn undecodable(topic: &'static str, reason: String) -> Incoming {
            Incoming::Refused(Refusal::Undecodable { topic, reason })
        }
        let checked = |r: Result<Command, Refusal>| match r {
            Ok(c) => Incoming::Command(c),
            Err(e) => Incoming::Refused(e),
        };
        if let Some(m) = self.payload.take() {
            let t = self.payload.topic();
            return Some(match m {
                Ok(m) => match command::payload(t, &m.data, payloads, free_payloads) {
                    Ok(ev) => Incoming::Payload(ev, m.data),
                    Err(e) => Incoming::Refused(e),
                },
                Err(e) => undecodable(t, e),
            });
        }
        if let Some(m) = self.thrust.take() {
            let t = self.thrust.topic();
            return Some(match m {
                Ok(m) => checked(command::thrusts(t, &m, thrust_max_n)),
                Err(e) => undecodable(t, e),
            });
        }
        if let Some(m) = self.valves.take() {
            let t = self.valves.topic();
            return Some(match m {
                Ok(m) => checked(command::valves(t, &m, valve_timing)),
                Err(e) => undecodable(t, e),
            });
        }
        if let Some(m) = self.wrench.take() {
            let t = self.wrench.topic();
            return Some(match m {
                Ok(m) => checked(command::wrench(t, &m)),
                Err(e) => undecodable(t, e),
            });
        }
        None
    }

    /// Publishes a tick's clock (lockstep), reference, bounds, pose and odometry.
    fn publish(&self, input: &ControlInput, clock: bool) -> Result<(), DdsError> {
        let m = &input.measurement;
        let tick_time = Time::from_s(input.t_s).unwrap_or_default();
        // the capture time of the sample (its stamp), as in a recording's `meas_t_s`
        let stamp = Time::from_s(m.t_s).unwrap_or_default();
        let pose = [m.pose_in_world.x, m.pose_in_world.y, m.pose_in_world.z];
        let vel = [m.vel_in_world.x, m.vel_in_world.y, m.vel_in_world.z];
        let r = &input.reference.pose_in_world;
        let b = &input.bounds;
        if clock {
            self.clock.send(Clock { clock: tick_time })?;
        }
        self.reference.send(PoseStamped {
            header: header(tick_time, "world"),
            pose: Pose::planar([r.x, r.y, r.z]),
        })?;
        self.bounds.send(Float64MultiArray {
            layout: MultiArrayLayout::one("bounds", 6),
            data: vec![b.b.x, b.b.y, b.b.z, b.bd.x, b.bd.y, b.bd.z],
        })?;
        self.pose.send(PoseStamped {
            header: header(stamp, "world"),
            pose: Pose::planar(pose),
        })?;
        self.odom.send(Odometry::planar(stamp, pose, vel))
    }

    fn register(&mut self, polls: &dds::PollSet) -> Result<(), DdsError> {
        self.thrust.register(polls, 1)?;
        self.valves.register(polls, 2)?;
        self.wrench.register(polls, 3)?;
        self.payload.register(polls, 4)
    }
}

fn header(stamp: Time, frame: &str) -> Header {
    Header {
        stamp,
        frame_id: frame.into(),
    }
}

/// The bridge's running state: the session, the command slot, counters, the events log.
struct Bridge<'a> {
    session: RunSession<'a>,
    slot: CommandSlot,
    stats: BridgeStats,
    events: String,
    valve_timing: ValveTiming,
    payload_names: Vec<String>,
    /// `[[free_payloads]]` names, for `release NAME`.
    free_payload_names: Vec<String>,
    in_timeout: bool,
    latencies_ms: Vec<f64>,
}

impl Bridge<'_> {
    fn tick_and_t(&self) -> (usize, f64) {
        let k = self.session.rows().len();
        (
            k,
            k as f64 * self.session.scenario().file.timing.control_period_s,
        )
    }

    fn event(&mut self, what: &str, detail: &str) {
        let (k, t) = self.tick_and_t();
        let detail = detail.replace('"', "'");
        let _ = writeln!(self.events, "{k},{t},{what},\"{detail}\"");
    }

    /// Handles one incoming message; returns the command if it is one.
    fn handle(&mut self, m: Incoming) -> Option<Command> {
        match m {
            Incoming::Command(c) => Some(c),
            Incoming::Refused(r) => {
                *self.stats.refused.entry(r.topic().to_string()).or_default() += 1;
                self.event("refused", &r.to_string());
                None
            }
            Incoming::Payload(ev, text) => {
                use command::PayloadEvent as E;
                let (tick, t_s) = self.tick_and_t();
                let kind = match ev {
                    E::Attach(k) | E::Detach(k) => {
                        let on = matches!(ev, E::Attach(_));
                        self.session.sim_mut().set_payload(k, on);
                        Some(if on {
                            ManualKind::Attach(k)
                        } else {
                            ManualKind::Detach(k)
                        })
                    }
                    // recorded when the latch was closed (an ignored one is in events.csv)
                    E::Release(k) => self
                        .session
                        .sim_mut()
                        .release(k)
                        .then_some(ManualKind::Release(k)),
                };
                if let Some(kind) = kind {
                    self.session.record_input(ManualInput { tick, t_s, kind });
                }
                self.stats.payload_events += 1;
                self.event("payload", &text);
                None
            }
        }
    }

    /// Runs one tick on `cmd` (`None`: timed out, every valve closed). `Ok(false)` once
    /// the run has ended.
    fn run_tick(&mut self, cmd: Option<Command>) -> Result<bool, SessionError> {
        match cmd {
            Some(c) => {
                if self.in_timeout {
                    self.event("command", "commands again");
                }
                self.in_timeout = false;
                self.stats.commanded_ticks += 1;
                self.slot.set(c);
            }
            None => {
                if !self.in_timeout {
                    self.stats.timeouts += 1;
                    self.event("timeout", "no valid command: every valve closed");
                }
                self.in_timeout = true;
                self.stats.timeout_ticks += 1;
                self.slot.set(Command::ALL_OFF);
            }
        }
        loop {
            match self.session.step() {
                Ok(more) => {
                    self.stats.ticks = self.session.rows().len();
                    return Ok(more);
                }
                // the external controller never fails; a retry is what the session asks
                Err(SessionError::Sim(SimError::Controller { .. })) => continue,
                Err(e) => return Err(e),
            }
        }
    }
}

/// Runs `scenario` as a bridged run into `out`: builds the pipeline (a bad scenario
/// creates nothing), sets up DDS, waits for a peer, then ticks until the scenario's end
/// (or a stop). Writes the run directory, `bridge.json` and `bridge_events.csv`.
pub fn run_bridge(
    scenario: &Scenario,
    out: &Path,
    cfg: &BridgeConfig,
    interrupt: Interrupt,
) -> Result<BridgeOutcome, BridgeError> {
    if !(cfg.command_timeout_s.is_finite() && cfg.command_timeout_s > 0.0) {
        return Err(BridgeError::Config {
            what: "--command-timeout-s",
            value: cfg.command_timeout_s,
            rule: "finite, above 0 s",
        });
    }
    if !(cfg.wait_peer_s.is_finite() && cfg.wait_peer_s >= 0.0) {
        return Err(BridgeError::Config {
            what: "--wait-peer-s",
            value: cfg.wait_peer_s,
            rule: "finite, at least 0 s",
        });
    }
    let slot = CommandSlot::new(Command::ALL_OFF);
    let pipeline = Pipeline::build(scenario).map_err(|e| SessionError::Sim(e.into()))?;
    let valve_timing = ValveTiming {
        thrust_max_n: scenario.platform.thrust_max_n,
        steps_per_tick: scenario.steps_per_tick(),
        pwm_period_steps: pipeline.pwm.period_steps() as usize,
    };
    let pipeline = pipeline.commanded(&slot, &scenario.platform);
    let mut dds = Dds::new(cfg.dds, "twin")?;
    let mut ep = Endpoints::new(&mut dds)?;
    let mut polls = dds::PollSet::new()?;
    ep.register(&polls)?;
    dds.wait_for_peer(
        &[topic::POSE, topic::ODOM],
        &[topic::THRUST_CMD, topic::VALVES, topic::WRENCH_CMD],
        Duration::from_secs_f64(cfg.wait_peer_s),
        Duration::from_millis(500),
    )?;
    let session =
        RunSession::to_dir_from(scenario, pipeline, out)?.interruptible(interrupt.clone());
    let mut b = Bridge {
        session,
        slot,
        stats: BridgeStats {
            clock: cfg.clock.as_str().into(),
            ..BridgeStats::default()
        },
        events: String::from("tick,t_s,event,detail\n"),
        valve_timing,
        payload_names: scenario
            .file
            .payloads
            .iter()
            .map(|p| p.name.clone())
            .collect(),
        free_payload_names: scenario
            .file
            .free_payloads
            .iter()
            .map(|p| p.name.clone())
            .collect(),
        in_timeout: false,
        latencies_ms: Vec::new(),
    };
    let timeout = Duration::from_secs_f64(cfg.command_timeout_s);
    let started = Instant::now();
    match cfg.clock {
        ClockMode::Lockstep => lockstep(&mut b, &ep, &mut polls, timeout, &interrupt)?,
        ClockMode::Realtime => realtime(&mut b, &ep, &mut polls, timeout, &interrupt)?,
    }
    let wall_s = started.elapsed().as_secs_f64();
    b.stats.latency_ms = Latency::of(&b.latencies_ms);
    if cfg.clock == ClockMode::Lockstep && wall_s > 0.0 {
        b.stats.ticks_per_s = Some(b.stats.ticks as f64 / wall_s);
    }
    let Bridge {
        session,
        stats,
        events,
        latencies_ms,
        ..
    } = b;
    let run = session.finish()?;
    let write = |name: &str, text: &str| {
        let path = out.join(name);
        std::fs::write(&path, text).map_err(|e| BridgeError::Write {
            path: path.clone(),
            reason: e.to_string(),
        })
    };
    let json = serde_json::to_string_pretty(&stats).expect("plain numbers and strings") + "\n";
    write("bridge.json", &json)?;
    write("bridge_events.csv", &events)?;
    Ok(BridgeOutcome {
        run,
        stats,
        latencies_ms,
        ticks_wall_s: wall_s,
    })
}

/// The next message before `deadline` (`None`: none came).
fn next(
    b: &mut Bridge,
    ep: &Endpoints,
    polls: &mut dds::PollSet,
    deadline: Instant,
) -> Option<Incoming> {
    let names: Vec<&str> = b.payload_names.iter().map(String::as_str).collect();
    let free: Vec<&str> = b.free_payload_names.iter().map(String::as_str).collect();
    loop {
        if let Some(m) = ep.take(&b.valve_timing, &names, &free) {
            return Some(m);
        }
        if Instant::now() >= deadline {
            return None;
        }
        polls.wait(deadline.min(Instant::now() + Duration::from_millis(50)));
    }
}

fn lockstep(
    b: &mut Bridge,
    ep: &Endpoints,
    polls: &mut dds::PollSet,
    timeout: Duration,
    interrupt: &Interrupt,
) -> Result<(), BridgeError> {
    while !b.session.ended() {
        let input = b.session.sim_mut().observe();
        ep.publish(&input, true)?;
        let sent = Instant::now();
        let deadline = sent + timeout;
        let mut cmd = None;
        while interrupt.requested().is_none() {
            let Some(m) = next(
                b,
                ep,
                polls,
                deadline.min(Instant::now() + Duration::from_millis(100)),
            ) else {
                if Instant::now() >= deadline {
                    break;
                }
                continue;
            };
            if let Some(c) = b.handle(m) {
                cmd = Some(c);
                break;
            }
        }
        if interrupt.requested().is_some() {
            // the session records the stop at its next step
            b.session.step()?;
            break;
        }
        let got = cmd.is_some();
        b.run_tick(cmd)?;
        if got {
            b.latencies_ms.push(sent.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(())
}

fn realtime(
    b: &mut Bridge,
    ep: &Endpoints,
    polls: &mut dds::PollSet,
    timeout: Duration,
    interrupt: &Interrupt,
) -> Result<(), BridgeError> {
    let tc = b.session.scenario().file.timing.control_period_s;
    let period = Duration::from_secs_f64(tc);
    let t0 = Instant::now();
    let mut latest: Option<(Command, Instant)> = None;
    let mut k: u32 = 0;
    loop {
        // tick k's time: run tick k-1, then publish tick k's pose
        let due = t0 + period * k;
        let late_by = Instant::now().saturating_duration_since(due);
        if k > 0 {
            if late_by > period / 10 {
                b.stats.late_ticks += 1;
                b.event(
                    "late",
                    &format!("{:.3} ms after its time", late_by.as_secs_f64() * 1e3),
                );
            }
            let fresh = latest
                .filter(|(_, at)| at.elapsed() <= timeout)
                .map(|(c, _)| c);
            if !b.run_tick(fresh)? {
                break;
            }
        }
        if interrupt.requested().is_some() {
            // the session records the stop at its next step
            b.session.step()?;
            break;
        }
        if b.session.ended() {
            break;
        }
        let input = b.session.sim_mut().observe();
        ep.publish(&input, false)?;
        let sent = Instant::now();
        let mut answered = false;
        k += 1;
        let next_due = t0 + period * k;
        while let Some(m) = next(b, ep, polls, next_due) {
            if let Some(c) = b.handle(m) {
                let now = Instant::now();
                if !answered {
                    b.latencies_ms
                        .push(now.duration_since(sent).as_secs_f64() * 1e3);
                    answered = true;
                }
                latest = Some((c, now));
            }
        }
    }
    Ok(())
}
