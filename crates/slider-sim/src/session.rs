//! The run session: one lifecycle for every front end (`run`, `compare`, sweeps, the
//! report, the calibration, the live viewer).
//!
//! A [`RunSession`] owns the pipeline ([`Sim`]), the rows so far, the manual inputs of a
//! live run and a list of [`Observer`]s (a renderer, a progress bar, a Python or ROS 2
//! front end). With a run directory it streams `log.csv` as rows are produced (buffered,
//! flushed at least once per [`FLUSH_EVERY`] of wall time and at the end) and writes the
//! resolved `scenario.toml` before the first tick; [`RunSession::finish`] writes
//! `metrics.json` (with the controller's counters) and `inputs.csv` when there are manual
//! inputs.
//!
//! A run that stops early (an [`Interrupt`] from SIGINT or SIGTERM, a stage error, a
//! non-finite value, an observer's error, a panic caught here) keeps every row it had:
//! `log.csv` holds them, `metrics.json` says `"complete": false` and the reason, and
//! [`RunOutcome::stop`] says why. Nothing is lost except the tick that failed.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use slider_core::contact::{
    ContactEvent, ContactMetrics, PayloadPoses, contact_metrics, events_csv, payloads_csv,
};
use slider_core::log::{LOG_FLUSH_INTERVAL, LogError, LogRow, LogWriter};
use slider_core::metrics::Metrics;
use slider_core::scenario::Scenario;

use crate::run::metrics_of;
use crate::sim::{Pipeline, Sim, SimError};

/// The log is flushed to disk at least this often (wall time) while a run streams.
pub const FLUSH_EVERY: Duration = LOG_FLUSH_INTERVAL;

/// Something done by hand to a live run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ManualKind {
    /// Payload `k` (scenario order) attached.
    Attach(usize),
    /// Payload `k` detached.
    Detach(usize),
    /// An impulse applied at a point.
    Push {
        /// World frame (N s).
        impulse_n_s: [f64; 2],
        /// Where it acts, world frame (m).
        point_in_world_m: [f64; 2],
    },
    /// An impulse applied at a point of free payload `payload` (`[[free_payloads]]` order).
    PushFree {
        /// The free payload.
        payload: usize,
        /// World frame (N s).
        impulse_n_s: [f64; 2],
        /// Where it acts, world frame (m).
        point_in_world_m: [f64; 2],
    },
    /// The latch holding free payload `k` opened by hand.
    Release(usize),
}

/// A manual input and the control tick it acted before.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ManualInput {
    /// Index of the first tick that felt it; `t_s = tick * control period`.
    pub tick: usize,
    /// Its time (s).
    pub t_s: f64,
    /// What was done.
    pub kind: ManualKind,
}

/// `inputs.csv`: one row per manual input, header first; `payload_names` are the
/// scheduled payloads', `free_names` the free payloads' (a push on a free payload names
/// it, a push on the Slider has no name).
pub fn inputs_csv(inputs: &[ManualInput], payload_names: &[&str], free_names: &[&str]) -> String {
    let mut s =
        String::from("t_s,tick,action,payload,impulse_x_ns,impulse_y_ns,point_x_m,point_y_m\n");
    for i in inputs {
        let name = |k: usize| payload_names.get(k).copied().unwrap_or("?").to_string();
        let free_name = |k: usize| free_names.get(k).copied().unwrap_or("?").to_string();
        let line = match i.kind {
            ManualKind::Attach(k) => format!("{},{},attach,{},,,,", i.t_s, i.tick, name(k)),
            ManualKind::Detach(k) => format!("{},{},detach,{},,,,", i.t_s, i.tick, name(k)),
            ManualKind::Push {
                impulse_n_s: [ix, iy],
                point_in_world_m: [px, py],
            } => format!("{},{},push,,{ix},{iy},{px},{py}", i.t_s, i.tick),
            ManualKind::PushFree {
                payload,
                impulse_n_s: [ix, iy],
                point_in_world_m: [px, py],
            } => format!(
                "{},{},push,{},{ix},{iy},{px},{py}",
                i.t_s,
                i.tick,
                free_name(payload)
            ),
            ManualKind::Release(k) => format!("{},{},release,{},,,,", i.t_s, i.tick, free_name(k)),
        };
        s.push_str(&line);
        s.push('\n');
    }
    s
}

/// An observer's refusal to go on (a renderer that cannot write a frame, say).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{observer}: {message}")]
pub struct ObserverError {
    /// Which observer (`render`, `progress`, ...).
    pub observer: String,
    /// What went wrong.
    pub message: String,
}

impl ObserverError {
    /// An error of `observer` saying `message`.
    pub fn new(observer: impl Into<String>, message: impl ToString) -> Self {
        Self {
            observer: observer.into(),
            message: message.to_string(),
        }
    }
}

/// How far a run is: rows so far and rows in the whole run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Progress {
    /// Rows so far (this one included).
    pub done: usize,
    /// Rows in the whole run.
    pub total: usize,
}

/// Watches a run row by row; an error stops the run (the rows so far are kept).
pub trait Observer {
    /// Called after each row is produced (and written, with a run directory).
    fn on_row(&mut self, row: &LogRow, progress: Progress) -> Result<(), ObserverError>;
}

impl<F: FnMut(&LogRow, Progress) -> Result<(), ObserverError>> Observer for F {
    fn on_row(&mut self, row: &LogRow, progress: Progress) -> Result<(), ObserverError> {
        self(row, progress)
    }
}

/// A stop request another thread (a signal handler) can set; the session checks it
/// before every tick. Holds the signal number (0: none).
#[derive(Debug, Clone, Default)]
pub struct Interrupt(Arc<AtomicUsize>);

impl Interrupt {
    /// No stop requested yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The flag a signal handler sets to the signal number
    /// (`signal_hook::flag::register_usize(SIGINT, flag, SIGINT as usize)`).
    pub fn flag(&self) -> Arc<AtomicUsize> {
        self.0.clone()
    }

    /// Requests a stop as if `signal` had arrived.
    pub fn request(&self, signal: i32) {
        self.0.store(signal.max(1) as usize, Ordering::SeqCst);
    }

    /// The signal that asked for a stop, if any.
    pub fn requested(&self) -> Option<i32> {
        match self.0.load(Ordering::SeqCst) {
            0 => None,
            s => Some(s as i32),
        }
    }
}

/// `SIGINT` / `SIGTERM` / `signal N`.
pub fn signal_name(signal: i32) -> String {
    match signal {
        2 => "SIGINT".into(),
        15 => "SIGTERM".into(),
        s => format!("signal {s}"),
    }
}

/// Why a run stopped before its scenario's end.
#[derive(Debug, thiserror::Error)]
pub enum Stop {
    /// SIGINT or SIGTERM ([`Interrupt`]).
    #[error("interrupted by {}", signal_name(*signal))]
    Interrupted {
        /// The signal number.
        signal: i32,
    },
    /// A stage refused to go on (a non-finite value, say).
    #[error("{0}")]
    Stage(#[from] SimError),
    /// An observer's error.
    #[error("{0}")]
    Observer(ObserverError),
    /// A panic in the pipeline or an observer, caught.
    #[error("panic in the pipeline at tick {tick}: {message}")]
    Panic {
        /// 0-based control tick.
        tick: usize,
        /// The panic's message.
        message: String,
    },
    /// A live run ended by its front end (the viewer's window closed, say).
    #[error("{0}")]
    Ended(String),
}

/// Why a session could not write its run directory.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    /// The pipeline could not be built, or a user's controller failed at a tick
    /// ([`SimError::Controller`], after which the session goes on with the same tick).
    #[error("{0}")]
    Sim(#[from] SimError),
    /// Writing `log.csv` failed.
    #[error("{0}")]
    Log(#[from] LogError),
    /// Creating, writing or removing a file of the run directory failed.
    #[error("cannot {what} {path}: {reason}")]
    Io {
        /// `create`, `write`, `remove stale`.
        what: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The system's message.
        reason: String,
    },
}

fn io_error(what: &'static str, path: &Path, e: impl ToString) -> SessionError {
    SessionError::Io {
        what,
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// A run directory being written.
struct RunDirOut {
    dir: PathBuf,
    log: LogWriter,
}

/// How a session ended.
pub struct RunOutcome {
    /// Every row produced, in order.
    pub rows: Vec<LogRow>,
    /// Metrics of the rows there are (`complete` says whether the run reached its end).
    pub metrics: Metrics,
    /// `None`: the run reached its end.
    pub stop: Option<Stop>,
    /// The run directory written, if any.
    pub dir: Option<PathBuf>,
    /// The contact events (`events.csv`), empty for a run without contacts.
    pub contact_events: Vec<ContactEvent>,
    /// The `contacts` object of `metrics.json`, for a run with a table or free payloads.
    pub contacts: Option<ContactMetrics>,
    /// The free payloads at each tick's start (`payloads.csv`), empty without them.
    pub payload_poses: Vec<PayloadPoses>,
}

/// One run of one scenario, from the first tick to its files.
pub struct RunSession<'a> {
    scenario: Scenario,
    sim: Sim,
    rows: Vec<LogRow>,
    /// Per row, the free payloads at its tick's start (none without free payloads).
    payload_poses: Vec<PayloadPoses>,
    inputs: Vec<ManualInput>,
    stop: Option<Stop>,
    out: Option<RunDirOut>,
    observers: Vec<Box<dyn Observer + 'a>>,
    interrupt: Option<Interrupt>,
}

impl<'a> RunSession<'a> {
    /// A session in memory (no files).
    pub fn new(scenario: &Scenario) -> Result<Self, SessionError> {
        Ok(Self::from_pipeline(
            scenario,
            Pipeline::build(scenario).map_err(SimError::from)?,
        ))
    }

    /// A session in memory on stages already built (with a user's controller or
    /// allocator: [`Pipeline::with_controller`], [`Pipeline::with_allocator`]).
    pub fn from_pipeline(scenario: &Scenario, pipeline: Pipeline) -> Self {
        Self {
            scenario: scenario.clone(),
            sim: Sim::with(scenario, pipeline),
            rows: Vec::new(),
            payload_poses: Vec::new(),
            inputs: Vec::new(),
            stop: None,
            out: None,
            observers: Vec::new(),
            interrupt: None,
        }
    }

    /// A session writing the run directory `dir`: the pipeline is built first (a bad
    /// scenario creates nothing), then `dir`, `scenario.toml` and the header of `log.csv`
    /// are written before the first tick; a stale `metrics.json` or `inputs.csv` of an
    /// earlier run in `dir` is removed.
    pub fn to_dir(scenario: &Scenario, dir: &Path) -> Result<Self, SessionError> {
        let pipeline = Pipeline::build(scenario).map_err(SimError::from)?;
        Self::to_dir_from(scenario, pipeline, dir)
    }

    /// [`RunSession::to_dir`] on stages already built.
    pub fn to_dir_from(
        scenario: &Scenario,
        pipeline: Pipeline,
        dir: &Path,
    ) -> Result<Self, SessionError> {
        let mut s = Self::from_pipeline(scenario, pipeline);
        std::fs::create_dir_all(dir).map_err(|e| io_error("create", dir, e))?;
        let scen = dir.join("scenario.toml");
        std::fs::write(&scen, scenario.resolved_toml()).map_err(|e| io_error("write", &scen, e))?;
        for stale in ["metrics.json", "inputs.csv", "events.csv", "payloads.csv"] {
            let p = dir.join(stale);
            if p.exists() {
                std::fs::remove_file(&p).map_err(|e| io_error("remove stale", &p, e))?;
            }
        }
        s.out = Some(RunDirOut {
            dir: dir.to_path_buf(),
            log: LogWriter::create(&dir.join("log.csv"))?,
        });
        Ok(s)
    }

    /// Adds an observer, called after every row in the order added.
    pub fn observe(mut self, o: impl Observer + 'a) -> Self {
        self.observers.push(Box::new(o));
        self
    }

    /// Stops the run at the next tick once `interrupt` is set.
    pub fn interruptible(mut self, interrupt: Interrupt) -> Self {
        self.interrupt = Some(interrupt);
        self
    }

    /// The scenario run.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The pipeline (state, limits, payloads now).
    pub fn sim(&self) -> &Sim {
        &self.sim
    }

    /// The pipeline, for a live front end's hand inputs; record them with
    /// [`RunSession::record_input`].
    pub fn sim_mut(&mut self) -> &mut Sim {
        &mut self.sim
    }

    /// The rows so far.
    pub fn rows(&self) -> &[LogRow] {
        &self.rows
    }

    /// The manual inputs recorded so far.
    pub fn inputs(&self) -> &[ManualInput] {
        &self.inputs
    }

    /// Records a manual input (written to `inputs.csv`).
    pub fn record_input(&mut self, input: ManualInput) {
        self.inputs.push(input);
    }

    /// Why the run stopped early, if it did.
    pub fn stopped(&self) -> Option<&Stop> {
        self.stop.as_ref()
    }

    /// No more rows will come: the run reached its end or stopped.
    pub fn ended(&self) -> bool {
        self.sim.done() || self.stop.is_some()
    }

    /// Ends a live run from outside (the viewer's window closed before the end).
    pub fn end(&mut self, why: impl Into<String>) {
        if !self.ended() {
            self.stop = Some(Stop::Ended(why.into()));
        }
    }

    /// One control tick; `Ok(false)` once the run has ended (reached its end or stopped;
    /// see [`RunSession::stopped`]). An error is either an I/O failure writing the log,
    /// after which the run is stopped too, or a user's controller that failed
    /// ([`SimError::Controller`] in [`SessionError::Sim`]): then no row was produced, the
    /// run is not stopped and the next call retries the same tick.
    pub fn step(&mut self) -> Result<bool, SessionError> {
        if self.ended() {
            return Ok(false);
        }
        if let Some(sig) = self.interrupt.as_ref().and_then(|i| i.requested()) {
            self.stop = Some(Stop::Interrupted { signal: sig });
            return Ok(false);
        }
        let tick = self.rows.len();
        let row = match catch_unwind(AssertUnwindSafe(|| self.sim.tick())) {
            Ok(Ok(row)) => row,
            Ok(Err(e @ SimError::Controller { .. })) => return Err(e.into()),
            Ok(Err(e)) => {
                self.stop = Some(Stop::Stage(e));
                return Ok(false);
            }
            Err(p) => {
                self.stop = Some(Stop::Panic {
                    tick,
                    message: panic_message(&*p),
                });
                return Ok(false);
            }
        };
        if let Some(out) = self.out.as_mut()
            && let Err(e) = out.log.write_row(&row)
        {
            self.stop = Some(Stop::Ended(e.to_string()));
            return Err(e.into());
        }
        let progress = Progress {
            done: tick + 1,
            total: self.sim.n_ticks(),
        };
        if !self.scenario.file.free_payloads.is_empty() {
            self.payload_poses.push(PayloadPoses {
                t_s: row.t_s,
                poses: self.sim.tick_free_payloads().to_vec(),
            });
        }
        self.rows.push(row);
        let row = self.rows.last().expect("just pushed");
        for o in &mut self.observers {
            match catch_unwind(AssertUnwindSafe(|| o.on_row(row, progress))) {
                Ok(Ok(())) => {}
                Ok(Err(e)) => {
                    self.stop = Some(Stop::Observer(e));
                    return Ok(false);
                }
                Err(p) => {
                    self.stop = Some(Stop::Panic {
                        tick,
                        message: format!("in an observer: {}", panic_message(&*p)),
                    });
                    return Ok(false);
                }
            }
        }
        Ok(!self.ended())
    }

    /// Runs every remaining tick (until the end or a stop).
    pub fn run_to_end(&mut self) -> Result<(), SessionError> {
        while self.step()? {}
        Ok(())
    }

    /// The metrics of the rows so far, with the controller's counters and whether the run
    /// is complete.
    pub fn metrics(&self) -> Metrics {
        let mut m = metrics_of(&self.scenario, &self.rows);
        m.controller = self.sim.controller_name().to_string();
        m.controller_invalid_inputs = Some(self.sim.controller_invalid_inputs());
        m.complete = self.sim.done() && self.stop.is_none();
        m.stop_reason = match (&self.stop, m.complete) {
            (Some(s), _) => Some(s.to_string()),
            (None, false) => Some(format!(
                "in progress: {} of {} ticks",
                self.rows.len(),
                self.sim.n_ticks()
            )),
            (None, true) => None,
        };
        m
    }

    /// The contact counts and the error peaks after each capture so far, for a scenario
    /// with a table or free payloads ([`Scenario::has_contacts`]); `None` otherwise.
    pub fn contact_metrics(&self) -> Option<ContactMetrics> {
        self.scenario
            .has_contacts()
            .then(|| contact_metrics(self.sim.contact_events(), &self.rows))
    }

    /// The free payloads at each tick's start so far (`payloads.csv`).
    pub fn payload_poses(&self) -> &[PayloadPoses] {
        &self.payload_poses
    }

    /// Writes `events.csv` (with contacts) and `payloads.csv` (with free payloads) in
    /// `dir`, or removes a stale one of a run without them.
    fn write_events(&self, dir: &Path) -> Result<(), SessionError> {
        let epath = dir.join("events.csv");
        if self.scenario.has_contacts() {
            std::fs::write(&epath, events_csv(self.sim.contact_events()))
                .map_err(|e| io_error("write", &epath, e))?;
        } else if epath.exists() {
            std::fs::remove_file(&epath).map_err(|e| io_error("remove stale", &epath, e))?;
        }
        let ppath = dir.join("payloads.csv");
        if !self.scenario.file.free_payloads.is_empty() {
            std::fs::write(&ppath, payloads_csv(&self.payload_poses))
                .map_err(|e| io_error("write", &ppath, e))?;
        } else if ppath.exists() {
            std::fs::remove_file(&ppath).map_err(|e| io_error("remove stale", &ppath, e))?;
        }
        Ok(())
    }

    /// Writes the run directory as it is now (flushes `log.csv`, writes `metrics.json`,
    /// `inputs.csv` and, with contacts, `events.csv`) without ending the session: a live
    /// front end saves this way.
    pub fn save(&mut self) -> Result<(), SessionError> {
        let metrics = self.metrics();
        let contacts = self.contact_metrics();
        if let Some(out) = &self.out {
            let dir = out.dir.clone();
            self.write_events(&dir)?;
        }
        let names: Vec<String> = self
            .scenario
            .file
            .payloads
            .iter()
            .map(|p| p.name.clone())
            .collect();
        let free: Vec<String> = (self.scenario.file.free_payloads.iter())
            .map(|p| p.name.clone())
            .collect();
        let Some(out) = self.out.as_mut() else {
            return Ok(());
        };
        out.log.flush()?;
        let mpath = out.dir.join("metrics.json");
        std::fs::write(&mpath, metrics.to_json_with(contacts.as_ref()))
            .map_err(|e| io_error("write", &mpath, e))?;
        let ipath = out.dir.join("inputs.csv");
        if self.inputs.is_empty() {
            if ipath.exists() {
                std::fs::remove_file(&ipath).map_err(|e| io_error("remove stale", &ipath, e))?;
            }
        } else {
            let names: Vec<&str> = names.iter().map(String::as_str).collect();
            let free_names: Vec<&str> = free.iter().map(String::as_str).collect();
            std::fs::write(&ipath, inputs_csv(&self.inputs, &names, &free_names))
                .map_err(|e| io_error("write", &ipath, e))?;
        }
        Ok(())
    }

    /// Writes the run as it is now to the run directory `dir`, the files a session
    /// created with [`RunSession::to_dir`] writes (`scenario.toml`, `log.csv`,
    /// `metrics.json`, `inputs.csv` when there are manual inputs; a stale `inputs.csv`
    /// is removed), byte for byte: for a front end that runs in memory and saves at the
    /// end (the Python package).
    pub fn write_dir(&self, dir: &Path) -> Result<(), SessionError> {
        std::fs::create_dir_all(dir).map_err(|e| io_error("create", dir, e))?;
        let scen = dir.join("scenario.toml");
        std::fs::write(&scen, self.scenario.resolved_toml())
            .map_err(|e| io_error("write", &scen, e))?;
        slider_core::log::write_log(&dir.join("log.csv"), &self.rows)?;
        let mpath = dir.join("metrics.json");
        let contacts = self.contact_metrics();
        std::fs::write(&mpath, self.metrics().to_json_with(contacts.as_ref()))
            .map_err(|e| io_error("write", &mpath, e))?;
        self.write_events(dir)?;
        let ipath = dir.join("inputs.csv");
        if self.inputs.is_empty() {
            if ipath.exists() {
                std::fs::remove_file(&ipath).map_err(|e| io_error("remove stale", &ipath, e))?;
            }
        } else {
            let names: Vec<&str> = (self.scenario.file.payloads.iter())
                .map(|p| p.name.as_str())
                .collect();
            let free_names: Vec<&str> = (self.scenario.file.free_payloads.iter())
                .map(|p| p.name.as_str())
                .collect();
            std::fs::write(&ipath, inputs_csv(&self.inputs, &names, &free_names))
                .map_err(|e| io_error("write", &ipath, e))?;
        }
        Ok(())
    }

    /// Ends the session: writes the run directory ([`RunSession::save`]) and returns the
    /// rows, the metrics and why it stopped.
    pub fn finish(mut self) -> Result<RunOutcome, SessionError> {
        self.save()?;
        let dir = match self.out.take() {
            Some(out) => {
                out.log.finish()?;
                Some(out.dir)
            }
            None => None,
        };
        Ok(RunOutcome {
            contacts: self.contact_metrics(),
            contact_events: self.sim.contact_events().to_vec(),
            payload_poses: std::mem::take(&mut self.payload_poses),
            metrics: self.metrics(),
            rows: self.rows,
            stop: self.stop,
            dir,
        })
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slider_core::log::read_log;

    fn scenario(duration_s: f64) -> Scenario {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/fixtures/base/hold_noload.toml"
        ));
        let mut s = Scenario::load(path).unwrap();
        s.file.duration_s = duration_s;
        s.file.metrics.peak_after_s = 0.0;
        s
    }

    fn metrics_json(dir: &Path) -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap()
    }

    #[test]
    fn a_complete_run_writes_the_same_log_as_in_memory_and_says_complete() {
        let s = scenario(2.0);
        let dir = tempfile::tempdir().unwrap();
        let mut session = RunSession::to_dir(&s, dir.path()).unwrap();
        session.run_to_end().unwrap();
        let out = session.finish().unwrap();
        assert!(out.stop.is_none());
        // 2 s of 0.1 s ticks.
        assert_eq!(out.rows.len(), 20);
        let mut mem = RunSession::new(&s).unwrap();
        mem.run_to_end().unwrap();
        let mem = mem.finish().unwrap();
        let mut want = Vec::new();
        slider_core::log::write_csv(&mut want, &mem.rows).unwrap();
        assert_eq!(std::fs::read(dir.path().join("log.csv")).unwrap(), want);
        let m = metrics_json(dir.path());
        assert_eq!(m["complete"], true);
        assert_eq!(m["stop_reason"], serde_json::Value::Null);
        assert_eq!(m["ticks"], 20);
        assert!(dir.path().join("scenario.toml").is_file());
    }

    #[test]
    fn an_interrupt_keeps_the_rows_so_far_and_says_incomplete() {
        let s = scenario(10.0);
        let dir = tempfile::tempdir().unwrap();
        let interrupt = Interrupt::new();
        let i2 = interrupt.clone();
        // Rows 1..=7 come; the request arrives while row 7 is observed.
        let mut session = RunSession::to_dir(&s, dir.path())
            .unwrap()
            .interruptible(interrupt)
            .observe(move |_: &LogRow, p: Progress| {
                if p.done == 7 {
                    i2.request(15);
                }
                Ok(())
            });
        session.run_to_end().unwrap();
        let out = session.finish().unwrap();
        assert!(matches!(out.stop, Some(Stop::Interrupted { signal: 15 })));
        assert_eq!(out.rows.len(), 7);
        let back = read_log(&dir.path().join("log.csv")).unwrap().records;
        assert_eq!(back.len(), 7);
        assert!((back[6].t_s - 0.6).abs() < 1e-12, "{}", back[6].t_s);
        let m = metrics_json(dir.path());
        assert_eq!(m["complete"], false);
        assert_eq!(m["stop_reason"], "interrupted by SIGTERM");
        assert_eq!(m["ticks"], 7);
    }

    #[test]
    fn a_panic_or_an_observer_error_stops_the_run_and_keeps_the_rows() {
        let s = scenario(10.0);
        for panics in [true, false] {
            let dir = tempfile::tempdir().unwrap();
            let mut session = RunSession::to_dir(&s, dir.path()).unwrap().observe(
                move |_: &LogRow, p: Progress| {
                    if p.done == 4 {
                        if panics {
                            panic!("observer bug");
                        }
                        return Err(ObserverError::new("render", "disk full"));
                    }
                    Ok(())
                },
            );
            session.run_to_end().unwrap();
            let out = session.finish().unwrap();
            // The row was written before its observers saw it.
            assert_eq!(out.rows.len(), 4);
            assert_eq!(
                read_log(&dir.path().join("log.csv")).unwrap().records.len(),
                4
            );
            let m = metrics_json(dir.path());
            assert_eq!(m["complete"], false);
            let reason = m["stop_reason"].as_str().unwrap().to_string();
            if panics {
                assert!(matches!(out.stop, Some(Stop::Panic { tick: 3, .. })));
                assert!(reason.contains("observer bug"), "{reason}");
            } else {
                assert!(matches!(out.stop, Some(Stop::Observer(_))));
                assert_eq!(reason, "render: disk full");
            }
        }
    }

    #[test]
    fn the_log_reaches_the_disk_within_a_second_of_wall_time() {
        let s = scenario(10.0);
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("log.csv");
        let log2 = log.clone();
        let seen = std::rc::Rc::new(std::cell::Cell::new(0usize));
        let seen2 = seen.clone();
        let mut session =
            RunSession::to_dir(&s, dir.path())
                .unwrap()
                .observe(move |_: &LogRow, p: Progress| {
                    if p.done == 3 {
                        // Longer than FLUSH_EVERY: the next row's write flushes rows 1-4.
                        std::thread::sleep(FLUSH_EVERY + Duration::from_millis(100));
                    }
                    if p.done == 5 {
                        let text = std::fs::read_to_string(&log2).unwrap();
                        seen2.set(text.lines().count() - 1);
                    }
                    Ok(())
                });
        session.run_to_end().unwrap();
        session.finish().unwrap();
        // Rows 1-4 were on disk while the run was at row 5 (a few kB, far below the
        // BufWriter's capacity, so only the timed flush can have put them there).
        assert!(seen.get() >= 4, "{} rows on disk", seen.get());
    }

    #[test]
    fn inputs_csv_lists_each_manual_input() {
        let inputs = [
            ManualInput {
                tick: 3,
                t_s: 0.3,
                kind: ManualKind::Attach(1),
            },
            ManualInput {
                tick: 5,
                t_s: 0.5,
                kind: ManualKind::Push {
                    impulse_n_s: [0.25, -0.5],
                    point_in_world_m: [1.0, 2.0],
                },
            },
        ];
        assert_eq!(
            inputs_csv(&inputs, &["a", "b"], &[]),
            "t_s,tick,action,payload,impulse_x_ns,impulse_y_ns,point_x_m,point_y_m\n\
             0.3,3,attach,b,,,,\n\
             0.5,5,push,,0.25,-0.5,1,2\n"
        );
    }
}
