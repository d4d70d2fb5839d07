//! `slider-twin control SCENARIO --ros`: one of the twin's controllers (the scenario's, or
//! BLF, ASMC, PD by choice) as a ROS 2 node that drives a table, or a bridge. Each tick it
//! takes the measured odometry (`/slider/odom`: pose and body-frame twist), forms the
//! reference, bounds and error of the scenario at the tick's time, runs the controller
//! and the allocation ([`slider_sim::sim::decide`], the loop's own code) and publishes
//! the eight thrusts on `/slider/thrust_cmd` (reliable); the table's (or bridge's) PWM
//! turns them into valve pulses.
//!
//! Ticks: [`ClockMode::Lockstep`] runs one tick per odometry message (against `bridge
//! --clock lockstep`), [`ClockMode::Realtime`] one tick per control period of wall time on
//! the latest odometry (a motion capture faster than the control rate). It ends after
//! the scenario's ticks, or when no odometry came for the pose timeout (then the run is
//! incomplete). Output: a run directory as an imported recording has it: `log.csv`
//! (through the one log writer) whose true-state and measured columns both hold what
//! the node measured, and whose delivered thrusts are the commanded ones (the node cannot
//! see the valves); `metrics.json`, `scenario.toml`. Limits: thrusts only (valve states
//! would need the PWM's per-step timing on the wire); the payload stays unknown
//! (`payloads` is `none`, the mass the nominal platform's).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use slider_core::log::{LogError, LogRow, LogWriter};
use slider_core::metrics::Metrics;
use slider_core::msg::{Delivered, Measurement, PlantState, Vec3};
use slider_core::scenario::Scenario;
use slider_record::ros::{Float64MultiArray, MultiArrayLayout, Odometry, topic, type_name as ty};
use slider_sim::session::Interrupt;
use slider_sim::sim::{Pipeline, SimError, control_input, decide};

use crate::bridge::ClockMode;
use crate::dds::{self, Dds, DdsConfig, DdsError, Pub, Sub};

/// The node's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConfig {
    /// One tick per odometry message, or per control period.
    pub clock: ClockMode,
    /// Domain ID and network.
    pub dds: DdsConfig,
    /// How long to wait for the table (a publisher of `/slider/odom`) before the first
    /// tick (s).
    pub wait_peer_s: f64,
    /// No odometry for this long (s, wall time) after the first: the node stops.
    pub pose_timeout_s: f64,
}

/// Why the node could not run or stopped.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// The DDS side failed.
    #[error(transparent)]
    Dds(#[from] DdsError),
    /// The scenario's stages could not be built.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Writing `log.csv` failed.
    #[error(transparent)]
    Log(#[from] LogError),
    /// A file of the run directory could not be written.
    #[error("cannot write {path}: {reason}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The system's message.
        reason: String,
    },
}

/// How the node's run ended.
pub struct NodeOutcome {
    /// The rows it logged.
    pub rows: Vec<LogRow>,
    /// Their metrics (`complete` when every tick of the scenario ran).
    pub metrics: Metrics,
    /// Odometry messages that could not be decoded or held a non-finite value (skipped).
    pub refused_odometry: usize,
}

fn write(path: &Path, text: &str) -> Result<(), NodeError> {
    std::fs::write(path, text).map_err(|e| NodeError::Write {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })
}

/// Runs the scenario's controller as a ROS 2 node into the run directory `out`.
pub fn run_control(
    scenario: &Scenario,
    out: &Path,
    cfg: &NodeConfig,
    interrupt: Interrupt,
) -> Result<NodeOutcome, NodeError> {
    let Pipeline {
        mut controller,
        mut allocator,
        ..
    } = Pipeline::build(scenario).map_err(SimError::from)?;
    let mut dds = Dds::new(cfg.dds, "control")?;
    let mut odom: Sub<Odometry> = dds.subscription(topic::ODOM, ty::ODOMETRY, dds::sensor_qos())?;
    let thrust: Pub<Float64MultiArray> =
        dds.publisher(topic::THRUST_CMD, ty::FLOAT64_ARRAY, dds::command_qos())?;
    let mut polls = dds::PollSet::new().map_err(|e| DdsError::Create {
        what: "poll".into(),
        reason: e.to_string(),
    })?;
    odom.register(&polls.poll, 1)
        .map_err(|e| DdsError::Create {
            what: "poll registration".into(),
            reason: e.to_string(),
        })?;
    dds.wait_for_peer(
        &[topic::THRUST_CMD],
        &[topic::ODOM],
        Duration::from_secs_f64(cfg.wait_peer_s.max(0.0)),
        Duration::from_millis(200),
    )?;

    std::fs::create_dir_all(out).map_err(|e| NodeError::Write {
        path: out.to_path_buf(),
        reason: e.to_string(),
    })?;
    write(&out.join("scenario.toml"), &scenario.resolved_toml())?;
    let mut log = LogWriter::create(&out.join("log.csv"))?;
    let f = &scenario.file;
    let tc = f.timing.control_period_s;
    let n_ticks = scenario.n_ticks();
    let p = &scenario.platform;
    let pose_timeout = Duration::from_secs_f64(cfg.pose_timeout_s.max(0.0));
    let mut rows = Vec::with_capacity(n_ticks);
    let mut refused = 0usize;
    let mut stop: Option<String> = None;
    let mut last_pose = Instant::now();
    let t0 = Instant::now();
    while rows.len() < n_ticks {
        if let Some(sig) = interrupt.requested() {
            stop = Some(format!(
                "interrupted by {}",
                slider_sim::session::signal_name(sig)
            ));
            break;
        }
        let k = rows.len();
        // the odometry of this tick: the next message (lockstep) or the latest at its time
        let due = match cfg.clock {
            ClockMode::Lockstep => None,
            ClockMode::Realtime => Some(t0 + Duration::from_secs_f64(tc) * k as u32),
        };
        let mut latest: Option<Measurement> = None;
        loop {
            while let Some(m) = odom.take() {
                match m.ok().and_then(|o| measurement(&o)) {
                    Some(meas) => {
                        latest = Some(meas);
                        last_pose = Instant::now();
                        if due.is_none() {
                            break;
                        }
                    }
                    None => refused += 1,
                }
            }
            let now = Instant::now();
            let ready = match due {
                None => latest.is_some(),
                Some(d) => now >= d && latest.is_some(),
            };
            if ready || interrupt.requested().is_some() {
                break;
            }
            if now.duration_since(last_pose) > pose_timeout {
                stop = Some(format!(
                    "no odometry on {} for {} s",
                    topic::ODOM,
                    cfg.pose_timeout_s
                ));
                break;
            }
            let wake = (now + Duration::from_millis(50))
                .min(due.unwrap_or(now + Duration::from_millis(50)));
            polls.wait(wake.max(now + Duration::from_micros(100)));
        }
        if stop.is_some() {
            break;
        }
        let Some(meas) = latest else { continue };
        let input = control_input(scenario, k, meas);
        let (control, cmd) = match decide(&mut *controller, &mut *allocator, &input) {
            Ok(d) => d,
            Err(e) => {
                stop = Some(e.to_string());
                break;
            }
        };
        thrust.send(Float64MultiArray {
            layout: MultiArrayLayout::one("thrusters", 8),
            data: cmd.thrust_n.to_vec(),
        })?;
        let row = LogRow {
            t_s: input.t_s,
            state: PlantState {
                t_s: meas.t_s,
                pose_in_world: meas.pose_in_world,
                vel_in_world: meas.vel_in_world,
                mass_kg: p.mass_kg,
                izz_com_kgm2: p.izz_kgm2,
                com_in_body_m: [0.0, 0.0],
            },
            reference: input.reference,
            measurement: meas,
            error: input.error,
            bounds: input.bounds,
            control,
            cmd,
            delivered: Delivered {
                thrust_n: cmd.thrust_n,
                wrench_in_body: cmd.wrench_achieved_in_body,
            },
            payloads: "none".into(),
        };
        if let Some(column) = row.first_non_finite() {
            stop = Some(format!(
                "non-finite value in column `{column}` at t = {} s",
                input.t_s
            ));
            break;
        }
        log.write_row(&row)?;
        rows.push(row);
    }
    log.finish()?;
    let mut metrics = slider_sim::run::metrics_of(scenario, &rows);
    metrics.controller = controller.name().to_string();
    metrics.controller_invalid_inputs = Some(controller.invalid_input_count());
    metrics.complete = rows.len() == n_ticks && stop.is_none();
    metrics.stop_reason = stop;
    write(&out.join("metrics.json"), &metrics.to_json())?;
    Ok(NodeOutcome {
        rows,
        metrics,
        refused_odometry: refused,
    })
}

/// The measurement an odometry message carries (stamp, pose, world velocity); `None`
/// when a value is not finite.
fn measurement(o: &Odometry) -> Option<Measurement> {
    let (p, v) = o.planar_state();
    let t_s = o.header.stamp.as_ns() as f64 * 1e-9;
    let all = [t_s, p[0], p[1], p[2], v[0], v[1], v[2]];
    all.iter().all(|x| x.is_finite()).then(|| Measurement {
        t_s,
        pose_in_world: Vec3::new(p[0], p[1], p[2]),
        vel_in_world: Vec3::new(v[0], v[1], v[2]),
    })
}
