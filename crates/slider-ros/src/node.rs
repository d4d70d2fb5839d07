//! `slider-twin control SCENARIO --ros`: one of the twin's controllers (the scenario's, or
//! BLF, ASMC, PD by choice) as a ROS 2 node that drives a table, or a bridge. Each tick it
//! takes the measured odometry (`/slider/odom`: pose and body-frame twist), forms the
//! reference, bounds and error of the scenario at the tick's time, runs the controller
//! and the allocation ([`slider_sim::sim::decide`], the loop's own code) and publishes
//! (reliable) either the eight thrusts on `/slider/thrust_cmd` ([`Publish::Thrusts`]:
//! the table's or bridge's PWM makes the pulses) or, [`Publish::Valves`], the valve
//! states of the scenario's own PWM stage ([`slider_core::actuation::pwm::Pwm`]) on
//! `/slider/valves`, eight per physics step of the tick.
//!
//! Ticks: [`ClockMode::Lockstep`] runs one tick per odometry message (against `bridge
//! --clock lockstep`), [`ClockMode::Realtime`] one tick per control period of wall time on
//! the latest odometry (a motion capture faster than the control rate). Valve states go
//! out as one message per tick holding the tick's steps (rows of eight, steps by valves)
//! with either clock: the receiver plays them at its physics step, as the bridge does
//! (eight states sent one per step at wall time would leave the bridge holding the last
//! of them for its whole tick). It ends after the scenario's
//! ticks, or when no odometry came for the pose timeout (then the run is incomplete).
//! Output: a run directory as an imported recording has it: `log.csv` (through the one
//! log writer) whose true-state and measured columns both hold what the node measured,
//! and whose delivered thrusts are the commanded ones (thrusts; the node cannot see the
//! valves) or the average of the valve states it sent at `T_max` per open valve
//! (valves: the valve model of the table is not the node's); `metrics.json`,
//! `scenario.toml`. Limits: the payload stays unknown (`payloads` is `none`, the mass
//! the nominal platform's).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use slider_core::log::{LogError, LogRow, LogWriter};
use slider_core::metrics::Metrics;
use slider_core::msg::{Delivered, Measurement, N_THRUSTERS, PlantState, ValveState, Vec3};
use slider_core::scenario::Scenario;
use slider_record::ros::{
    Float64MultiArray, MultiArrayDimension, MultiArrayLayout, Odometry, UInt8MultiArray, topic,
    type_name as ty,
};
use slider_sim::session::Interrupt;
use slider_sim::sim::{Pipeline, SimError, control_input, decide};

use crate::bridge::ClockMode;
use crate::dds::{self, Dds, DdsConfig, DdsError, Pub, Sub};

/// What the node publishes each tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Publish {
    /// The allocated thrusts on `/slider/thrust_cmd` (the receiver's PWM makes pulses).
    Thrusts,
    /// The valve states of the scenario's PWM on `/slider/valves`: one message per tick,
    /// eight states per physics step.
    Valves,
}

impl Publish {
    /// `thrusts` / `valves`.
    pub fn as_str(self) -> &'static str {
        match self {
            Publish::Thrusts => "thrusts",
            Publish::Valves => "valves",
        }
    }
}

/// The node's command writer.
enum Output {
    Thrusts(Pub<Float64MultiArray>),
    Valves(Pub<UInt8MultiArray>),
}

/// The node's settings.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConfig {
    /// One tick per odometry message, or per control period.
    pub clock: ClockMode,
    /// Thrusts or valve states.
    pub publish: Publish,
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
        mut pwm,
        ..
    } = Pipeline::build(scenario).map_err(SimError::from)?;
    let mut dds = Dds::new(cfg.dds, "control")?;
    let mut odom: Sub<Odometry> = dds.subscription(topic::ODOM, ty::ODOMETRY, dds::sensor_qos())?;
    let (output, command_topic) = match cfg.publish {
        Publish::Thrusts => (
            Output::Thrusts(dds.publisher(
                topic::THRUST_CMD,
                ty::FLOAT64_ARRAY,
                dds::command_qos(),
            )?),
            topic::THRUST_CMD,
        ),
        Publish::Valves => (
            Output::Valves(dds.publisher(topic::VALVES, ty::UINT8_ARRAY, dds::command_qos())?),
            topic::VALVES,
        ),
    };
    let mut polls = dds::PollSet::new()?;
    odom.register(&polls, 1)?;
    dds.wait_for_peer(
        &[command_topic],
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
    let steps_per_tick = scenario.steps_per_tick();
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
        let delivered = match &output {
            Output::Thrusts(w) => {
                w.send(Float64MultiArray {
                    layout: MultiArrayLayout::one("thrusters", N_THRUSTERS),
                    data: cmd.thrust_n.to_vec(),
                })?;
                Delivered {
                    thrust_n: cmd.thrust_n,
                    wrench_in_body: cmd.wrench_achieved_in_body,
                }
            }
            Output::Valves(w) => {
                let steps: Vec<ValveState> = (0..steps_per_tick).map(|_| pwm.step(&cmd)).collect();
                w.send(valve_rows(&steps))?;
                let thrust_n = open_average_n(&steps, p.thrust_max_n);
                Delivered {
                    thrust_n,
                    wrench_in_body: p.wrench_in_body(&thrust_n),
                }
            }
        };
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
            delivered,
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

/// Valve states as `/slider/valves` carries them: eight 0/1 per step, steps by valves
/// (one step: the plain eight-element form).
fn valve_rows(steps: &[ValveState]) -> UInt8MultiArray {
    let n = steps.len();
    let layout = if n == 1 {
        MultiArrayLayout::one("valves", N_THRUSTERS)
    } else {
        let dim = |label: &str, size: usize, stride: usize| MultiArrayDimension {
            label: label.into(),
            size: size as u32,
            stride: stride as u32,
        };
        MultiArrayLayout {
            dim: vec![
                dim("steps", n, n * N_THRUSTERS),
                dim("valves", N_THRUSTERS, N_THRUSTERS),
            ],
            data_offset: 0,
        }
    };
    UInt8MultiArray {
        layout,
        data: steps.iter().flatten().map(|&o| u8::from(o)).collect(),
    }
}

/// The thrust of `steps` averaged over them (N): `T_max` per open valve and step.
fn open_average_n(steps: &[ValveState], thrust_max_n: f64) -> [f64; N_THRUSTERS] {
    std::array::from_fn(|l| {
        let open = steps.iter().filter(|v| v[l]).count();
        open as f64 * thrust_max_n / steps.len() as f64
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn valve_rows_are_steps_by_valves_and_their_average_counts_open_steps() {
        let mut a = [false; N_THRUSTERS];
        a[2] = true;
        let steps = [a, [true; N_THRUSTERS], [false; N_THRUSTERS], a];
        let m = valve_rows(&steps);
        assert_eq!(&m.data[..8], &[0, 0, 1, 0, 0, 0, 0, 0]);
        assert_eq!(&m.data[8..16], &[1; 8]);
        assert_eq!(&m.data[16..24], &[0; 8]);
        assert_eq!(m.data.len(), 32);
        let d = &m.layout.dim;
        assert_eq!(
            (d[0].label.as_str(), d[0].size, d[0].stride),
            ("steps", 4, 32)
        );
        assert_eq!(
            (d[1].label.as_str(), d[1].size, d[1].stride),
            ("valves", 8, 8)
        );
        // one step: the plain eight states
        assert_eq!(
            valve_rows(&steps[..1]).layout,
            MultiArrayLayout::one("valves", 8)
        );
        // valve 2 open 3 of 4 steps, the others 1 of 4, at 0.7 N
        let avg = open_average_n(&steps, 0.7);
        assert_eq!(avg[2], 0.7 * 3.0 / 4.0);
        assert_eq!(avg[0], 0.7 / 4.0);
    }
}
