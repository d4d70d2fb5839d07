//! The simulation loop: one control tick is
//! `measure -> reference -> bounds -> error -> control -> rotate (Eq. 2) -> allocate ->
//! (per physics step: payload events -> [motion capture] -> [disturbances] -> PWM ->
//! [valve model] -> thrusters -> rapier step) -> log row`.
//!
//! The bracketed stages exist only when the scenario has their table (`[measurement]`,
//! `[disturbances]`, `[actuators]`); without them the controller sees the true state at
//! the tick, nothing disturbs the body and an open valve gives exactly `T_max`, the ideal
//! twin. With `[actuators]` the plant and the delivered wrench use the as-built thruster
//! geometry, allocation the nominal one. The motion capture and the disturbances see the
//! true state at the start of every physics step (after that step's payload events,
//! an arriving payload's impulse included); the controller gets the measurement
//! held at the tick's first step. Before each allocation the thrust limits of the faults
//! allocation is told of (at that step) are passed to the allocator when they changed.
//!
//! Fixed steps, integer step counting and no wall-clock input, so the same scenario gives
//! the same bytes. The loop stops with [`SimError::NonFinite`] (keeping the rows so far)
//! if any value of a row is not finite, so no NaN or infinity reaches a log.

use slider_core::actuation::allocation::{AllocError, Allocator, ThrustAllocator};
use slider_core::actuation::pwm::Pwm;
use slider_core::actuation::thrusters::Actuators;
use slider_core::config::ConfigError;
use slider_core::contact::{ContactEvent, FreePayloadPose};
use slider_core::control::asmc::Asmc;
use slider_core::control::blf::Blf;
use slider_core::control::pd::Pd;
use slider_core::control::{
    Controller, ControllerError, ControllerKind, tracking_error, wrench_world_to_body,
};
use slider_core::disturbance::Disturbances;
use slider_core::log::LogRow;
use slider_core::mocap::MotionCapture;
use slider_core::msg::{
    ControlInput, ControlOutput, Delivered, Measurement, N_THRUSTERS, PlantState, ThrustCmd,
    ThrustLimits,
};
use slider_core::platform::Platform;
use slider_core::scenario::{Scenario, ScenarioError};
use slider_plant::Plant;

/// One payload event in physics steps.
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepEvent {
    step: u64,
    payload: usize,
    attach: bool,
    /// `events[].arrival_velocity_in_body_mps` of an attach.
    arrival_velocity_in_body_mps: Option<[f64; 2]>,
}

/// A run in progress. Build it with [`Sim::new`] (or [`Sim::with`] on a built
/// [`Pipeline`]), then [`Sim::tick`] (a whole run goes through [`crate::session::RunSession`]).
pub struct Sim {
    scenario: Scenario,
    /// The platform the plant and the delivered wrench use: the scenario's, changed by the
    /// `[actuators]` geometry errors ([`Actuators::as_built`]); allocation keeps the nominal.
    as_built: slider_core::platform::Platform,
    plant: Plant,
    controller: Box<dyn Controller>,
    allocator: Box<dyn ThrustAllocator>,
    pwm: Pwm,
    /// `[measurement]`, `[actuators]`, `[disturbances]`: `None` when the table is absent.
    mocap: Option<MotionCapture>,
    actuators: Option<Actuators>,
    disturbances: Option<Disturbances>,
    /// The limits the allocator plans with now.
    limits_in_use: ThrustLimits,
    events: Vec<StepEvent>,
    next_event: usize,
    tick: usize,
    n_ticks: usize,
    steps_per_tick: usize,
    /// The next tick's events applied and its state measured ([`Sim::observe`], or a
    /// tick whose controller failed, [`SimError::Controller`]): the next [`Sim::tick`]
    /// goes on from here.
    pending: Option<(PlantState, Measurement, String)>,
    /// `[[releases]]` in physics steps: (step, free payload), in time order.
    releases: Vec<(u64, usize)>,
    next_release: usize,
    /// Contact events so far ([`slider_core::contact`]).
    contact_events: Vec<ContactEvent>,
    /// The free payloads when the next tick was measured, and at the start of the last
    /// tick done (`payloads.csv`); empty without free payloads.
    free_at_measure: Vec<FreePayloadPose>,
    free_at_tick: Vec<FreePayloadPose>,
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A logged value was NaN or infinite; the run stops there.
    #[error(
        "non-finite value in column `{column}` at t = {t_s} s (tick {tick}); the run was stopped there"
    )]
    NonFinite {
        /// 0-based control tick.
        tick: usize,
        /// Its time (s).
        t_s: f64,
        /// The log column ([`slider_core::log::COLUMNS`]).
        column: &'static str,
    },
    /// The scenario's stages could not be built ([`Pipeline::build`]).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The allocator refused the thrust limits of a fault it was told of (a bug: the
    /// valve model only gives limits in `[0, T_max]`).
    #[error("at tick {tick}: {source}")]
    Limits {
        /// 0-based control tick.
        tick: usize,
        /// The allocator's refusal.
        #[source]
        source: AllocError,
    },
    /// A user's controller failed ([`Controller::try_update`]): nothing of the tick
    /// downstream of the controller ran, so the next [`Sim::tick`] retries the same tick
    /// (same measurement), and the run goes on as if it had not failed.
    #[error("at tick {tick}: {source}")]
    Controller {
        /// 0-based control tick.
        tick: usize,
        /// The controller's error.
        #[source]
        source: ControllerError,
    },
}

/// Builds the controller a scenario (or an override) names, without checking its gains
/// ([`Pipeline::build`] checks them).
pub fn make_controller(s: &Scenario, kind: ControllerKind) -> Box<dyn Controller> {
    match kind {
        ControllerKind::Blf => Box::new(Blf::new(s.file.blf.clone())),
        ControllerKind::Asmc => Box::new(Asmc::new(s.file.asmc.clone())),
        ControllerKind::Pd => Box::new(Pd::new(&s.file.pd, &s.platform)),
    }
}

/// Every stage of a scenario, each built once: building is validating. [`Pipeline::build`]
/// returns the first value a stage refuses, with the scenario's path; [`Sim::with`] runs
/// the result.
pub struct Pipeline {
    /// The platform the plant and the delivered wrench use: the scenario's, changed by the
    /// `[actuators]` geometry errors ([`Actuators::as_built`]); allocation keeps the nominal.
    pub as_built: Platform,
    /// The rapier body with its payloads.
    pub plant: Plant,
    /// The scenario's `controller`, or a user's ([`Pipeline::with_controller`]).
    pub controller: Box<dyn Controller>,
    /// The scenario's `[allocation]` QP ([`Allocator`]), or a user's
    /// ([`Pipeline::with_allocator`]).
    pub allocator: Box<dyn ThrustAllocator>,
    /// The PWM modulator of `[pwm]`.
    pub pwm: Pwm,
    /// `[measurement]`: the motion capture; `None` when the table is absent.
    pub mocap: Option<MotionCapture>,
    /// `[actuators]`: the valve model; `None` when the table is absent.
    pub actuators: Option<Actuators>,
    /// `[disturbances]`; `None` when the table is absent.
    pub disturbances: Option<Disturbances>,
    /// The payload events in physics steps, in the order they act.
    events: Vec<StepEvent>,
    /// `[[releases]]` in physics steps, in the order they act.
    releases: Vec<(u64, usize)>,
}

impl Pipeline {
    /// Builds every stage from `scenario` (its scenario-level rules were checked by
    /// [`Scenario::load`]): the valve model, the plant on the as-built platform, the
    /// allocator, the PWM, the motion capture, the disturbances and the controller. All
    /// three controller tables are checked, whichever is used, so a sweep or the viewer
    /// can switch to any of them. The first refused value is [`ScenarioError::Invalid`]
    /// naming the scenario key and the value.
    pub fn build(scenario: &Scenario) -> Result<Self, ScenarioError> {
        let f = &scenario.file;
        let dt = f.timing.physics_dt_s;
        let refuse = |e: ConfigError| scenario.refuse(e);
        let actuators = f
            .actuators
            .as_ref()
            .map(|a| Actuators::new(a, scenario.platform.thrust_max_n, dt, f.seed))
            .transpose()
            .map_err(refuse)?;
        let as_built = actuators.as_ref().map_or_else(
            || scenario.platform.clone(),
            |a| a.as_built(&scenario.platform),
        );
        let mut plant = Plant::new(&as_built, &f.payloads, &f.initial, dt).map_err(refuse)?;
        if scenario.has_contacts() {
            plant = plant
                .with_contacts(
                    f.table.as_ref(),
                    &f.free_payloads,
                    scenario.docking.as_ref(),
                )
                .map_err(refuse)?;
        }
        let allocator = Allocator::new(&scenario.platform, &f.allocation).map_err(|e| match e {
            AllocError::Config(e) => scenario.refuse(e),
            other => ScenarioError::Allocation {
                path: scenario.shown(),
                source: other,
            },
        })?;
        let pwm = Pwm::new(&f.pwm, dt, scenario.platform.thrust_max_n).map_err(refuse)?;
        let mocap = f
            .measurement
            .as_ref()
            .map(|m| MotionCapture::new(m, dt, f.seed))
            .transpose()
            .map_err(refuse)?;
        let disturbances = f
            .disturbances
            .as_ref()
            .map(|d| Disturbances::new(d, dt, f.seed))
            .transpose()
            .map_err(refuse)?;
        f.blf.validate().map_err(refuse)?;
        f.asmc.validate().map_err(refuse)?;
        f.pd.validate().map_err(refuse)?;
        let controller = make_controller(scenario, f.controller);
        let events = step_events(scenario).map_err(refuse)?;
        let mut releases: Vec<(u64, usize)> = f
            .releases
            .iter()
            .filter_map(|r| {
                let k = f.free_payloads.iter().position(|p| p.name == r.payload)?;
                Some(((r.at_s / dt - 1e-9).ceil().max(0.0) as u64, k))
            })
            .collect();
        releases.sort();
        Ok(Pipeline {
            releases,
            as_built,
            plant,
            controller,
            allocator: Box::new(allocator),
            pwm,
            mocap,
            actuators,
            disturbances,
            events,
        })
    }
}

impl Pipeline {
    /// The same pipeline with `controller` in place of the scenario's: its wrench goes
    /// through the same rotation, allocation, PWM, plant, log and metrics. The log's
    /// columns are the same; `gain1..6` hold what it reports in `gains`.
    pub fn with_controller(mut self, controller: Box<dyn Controller>) -> Self {
        self.controller = controller;
        self
    }

    /// The same pipeline with `allocator` in place of the scenario's `[allocation]` QP.
    pub fn with_allocator(mut self, allocator: Box<dyn ThrustAllocator>) -> Self {
        self.allocator = allocator;
        self
    }

    /// The same pipeline with its allocator wrapped by `wrap` (the commanded pipeline's).
    pub(crate) fn map_allocator(
        mut self,
        wrap: impl FnOnce(Box<dyn ThrustAllocator>) -> Box<dyn ThrustAllocator>,
    ) -> Self {
        self.allocator = wrap(self.allocator);
        self
    }
}

/// Builds every stage of `scenario` and drops them: `Ok` exactly when [`Sim::new`]
/// accepts it. For callers that only need to know that a scenario runs (sweep cases,
/// calibration, the report, the CLI before it creates a run directory).
pub fn check(scenario: &Scenario) -> Result<(), ScenarioError> {
    Pipeline::build(scenario).map(drop)
}

/// The payload events in physics steps: detach before attach at the same step, then by
/// payload, a fixed, documented order.
fn step_events(scenario: &Scenario) -> Result<Vec<StepEvent>, ConfigError> {
    let f = &scenario.file;
    let dt = f.timing.physics_dt_s;
    let mut events = Vec::new();
    for (k, ev) in f.events.iter().enumerate() {
        let payload = f
            .payloads
            .iter()
            .position(|p| p.name == ev.payload)
            .ok_or_else(|| {
                ConfigError::new(
                    format!("events[{k}].payload"),
                    format!("{:?}", ev.payload),
                    "one of the declared payloads",
                )
            })?;
        let to_step = |t: f64| (t / dt - 1e-9).ceil().max(0.0) as u64;
        events.push(StepEvent {
            step: to_step(ev.attach_s),
            payload,
            attach: true,
            arrival_velocity_in_body_mps: ev.arrival_velocity_in_body_mps,
        });
        if let Some(d) = ev.detach_s {
            events.push(StepEvent {
                step: to_step(d),
                payload,
                attach: false,
                arrival_velocity_in_body_mps: None,
            });
        }
    }
    events.sort_by_key(|e| (e.step, e.attach, e.payload));
    Ok(events)
}

impl Sim {
    /// Builds every stage of `scenario` once ([`Pipeline::build`]) and starts the run.
    pub fn new(scenario: &Scenario) -> Result<Self, SimError> {
        Ok(Sim::with(scenario, Pipeline::build(scenario)?))
    }

    /// Starts a run of `scenario` on the stages `pipeline` built from it.
    pub fn with(scenario: &Scenario, pipeline: Pipeline) -> Self {
        let Pipeline {
            as_built,
            plant,
            controller,
            allocator,
            pwm,
            mocap,
            actuators,
            disturbances,
            events,
            releases,
        } = pipeline;
        Sim {
            limits_in_use: allocator.nominal_thrust_limits(),
            controller,
            scenario: scenario.clone(),
            as_built,
            plant,
            allocator,
            pwm,
            mocap,
            actuators,
            disturbances,
            events,
            next_event: 0,
            releases,
            next_release: 0,
            contact_events: Vec::new(),
            free_at_measure: Vec::new(),
            free_at_tick: Vec::new(),
            pending: None,
            tick: 0,
            n_ticks: scenario.n_ticks(),
            steps_per_tick: scenario.steps_per_tick(),
        }
    }

    /// The scenario this run follows.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }
    /// Control ticks in the whole run (`duration_s / control_period_s`).
    pub fn n_ticks(&self) -> usize {
        self.n_ticks
    }
    /// Control ticks done so far (the index of the next one).
    pub fn ticks_done(&self) -> usize {
        self.tick
    }
    /// Every tick of the run is done.
    pub fn done(&self) -> bool {
        self.tick >= self.n_ticks
    }
    /// [`Controller::name`] of the controller in use.
    pub fn controller_name(&self) -> &'static str {
        self.controller.name()
    }
    /// The true state now.
    pub fn plant_state(&self) -> PlantState {
        self.plant.state()
    }
    /// The motion-capture stage, if the scenario has `[measurement]`.
    pub fn motion_capture(&self) -> Option<&MotionCapture> {
        self.mocap.as_ref()
    }
    /// The valve model, if the scenario has `[actuators]`.
    pub fn actuators(&self) -> Option<&Actuators> {
        self.actuators.as_ref()
    }
    /// The limits the allocator plans with now.
    pub fn thrust_limits(&self) -> ThrustLimits {
        self.limits_in_use
    }
    /// Which payloads are on now (scenario order).
    pub fn attached(&self) -> Vec<bool> {
        self.plant.attached().to_vec()
    }

    /// Attaches or detaches a payload now (interactive use); ignored if already so.
    pub fn set_payload(&mut self, payload: usize, on: bool) {
        if payload < self.plant.attached().len() && self.plant.attached()[payload] != on {
            if on {
                self.plant.attach(payload)
            } else {
                self.plant.detach(payload)
            }
        }
    }

    /// Opens the latch holding free payload `k` (order of `[[free_payloads]]`) now
    /// (interactive use, a front end's command); `false` if it was not held.
    pub fn release(&mut self, k: usize) -> bool {
        let done = self.plant.release(k);
        self.contact_events.extend(self.plant.take_contact_events());
        done
    }

    /// The free payloads now (pose, docked), for drawing; empty without any.
    pub fn free_payloads(&self) -> Vec<FreePayloadPose> {
        self.plant.free_payload_poses()
    }

    /// The free payloads at the start of the last tick [`Sim::tick`] returned (when its
    /// row's state was measured), in `[[free_payloads]]` order: a `payloads.csv` line
    /// each. Empty before the first tick and without free payloads.
    pub fn tick_free_payloads(&self) -> &[FreePayloadPose] {
        &self.free_at_tick
    }

    /// Pushes free payload `k` (order of `[[free_payloads]]`) with an impulse (N s,
    /// world) at a world point (m) before the next step (a push by hand in the viewer);
    /// `false` if there is no such payload or a value is not finite.
    pub fn push_free_payload(
        &mut self,
        k: usize,
        impulse_n_s: [f64; 2],
        point_in_world_m: [f64; 2],
    ) -> bool {
        self.plant
            .push_free_payload(k, impulse_n_s, point_in_world_m)
    }

    /// The contact events so far (`events.csv`), in the order they happened.
    pub fn contact_events(&self) -> &[ContactEvent] {
        &self.contact_events
    }

    /// Applies an external impulse (N s) at a world point (m) before the next step.
    pub fn push(&mut self, impulse_n_s: [f64; 2], point_in_world_m: [f64; 2]) {
        self.plant
            .apply_impulse_in_world(impulse_n_s, point_in_world_m);
    }

    /// Ticks so far whose controller input was not usable (see
    /// [`Controller::invalid_input_count`]); 0 in any sound run.
    pub fn controller_invalid_inputs(&self) -> u64 {
        self.controller.invalid_input_count()
    }

    /// The controller's input at the next tick, without running it: the tick's payload
    /// events are applied and the state measured now (once: the next [`Sim::tick`] uses
    /// this measurement, so observing changes nothing of the run). For front ends that
    /// decide outside the pipeline (a Gymnasium agent). After the last tick it measures
    /// the final state (with the reference and bounds at the end time).
    pub fn observe(&mut self) -> ControlInput {
        let (_, measurement, _) = self.measured();
        control_input(&self.scenario, self.tick, measurement)
    }

    /// The next tick's events applied and its state measured, once.
    fn measured(&mut self) -> (PlantState, Measurement, String) {
        if let Some(p) = &self.pending {
            return p.clone();
        }
        let p = self.measure_now();
        self.pending = Some(p.clone());
        p
    }

    /// Applies the events due at the next tick's first step and measures the state.
    fn measure_now(&mut self) -> (PlantState, Measurement, String) {
        let first_step = (self.tick * self.steps_per_tick) as u64;
        // Events due at this tick's first step happen before it is measured.
        self.apply_events(first_step);
        let payloads = self.attached_names();
        self.free_at_measure = self.plant.free_payload_poses();
        // measure: the motion-capture model, or the true body-origin state now
        let state = self.plant.state();
        let measurement = match self.mocap.as_mut() {
            Some(m) => m.update(&state),
            None => Measurement {
                t_s: state.t_s,
                pose_in_world: state.pose_in_world,
                vel_in_world: state.vel_in_world,
            },
        };
        (state, measurement, payloads)
    }

    /// One control tick and the physics steps of its period; returns its log row.
    pub fn tick(&mut self) -> Result<LogRow, SimError> {
        let k = self.tick;
        let first_step = (k * self.steps_per_tick) as u64;
        let (state, measurement, payloads) = match self.pending.take() {
            Some(p) => p,
            None => self.measure_now(),
        };
        let f = &self.scenario.file;
        let tc = f.timing.control_period_s;
        let dt = f.timing.physics_dt_s;
        // reference, bounds, error
        let input = control_input(&self.scenario, k, measurement);
        let ControlInput {
            t_s,
            reference,
            error,
            bounds,
            ..
        } = input;
        // the limits of the faults allocation knows of now
        if let Some(a) = &self.actuators {
            let limits = a.allocation_limits(first_step);
            if limits != self.limits_in_use {
                self.allocator
                    .set_thrust_limits(&limits)
                    .map_err(|source| SimError::Limits { tick: k, source })?;
                self.limits_in_use = limits;
            }
        }
        // control, rotate, allocate
        let (out, cmd) = match decide(&mut *self.controller, &mut *self.allocator, &input) {
            Ok(decided) => decided,
            Err(source) => {
                self.pending = Some((state, measurement, payloads));
                return Err(SimError::Controller { tick: k, source });
            }
        };
        // modulate and actuate, step by step
        let mut impulse = [0.0f64; N_THRUSTERS];
        for j in 0..self.steps_per_tick {
            let step = first_step + j as u64;
            let step_state = if j > 0 {
                apply_due_events(&mut self.plant, &self.events, &mut self.next_event, step);
                self.apply_due_releases(step);
                if self.mocap.is_some() || self.disturbances.is_some() {
                    let s = self.plant.state();
                    if let Some(m) = self.mocap.as_mut() {
                        m.update(&s);
                    }
                    Some(s)
                } else {
                    None
                }
            } else {
                Some(state)
            };
            if let (Some(d), Some(s)) = (self.disturbances.as_mut(), step_state) {
                let w = d.update(&s);
                self.plant.apply_wrench_for_step(&w);
            }
            let valves = self.pwm.step(&cmd);
            let thrust = match self.actuators.as_mut() {
                Some(a) => {
                    let delivered = a.update(&valves);
                    self.plant.step_thrust(&delivered)
                }
                None => self.plant.step(&valves),
            };
            for l in 0..N_THRUSTERS {
                impulse[l] += thrust[l] * dt;
            }
        }
        self.contact_events.extend(self.plant.take_contact_events());
        let avg = impulse.map(|i| i / tc);
        let delivered = Delivered {
            thrust_n: avg,
            wrench_in_body: self.as_built.wrench_in_body(&avg),
        };
        let row = LogRow {
            t_s,
            state,
            reference,
            measurement,
            error,
            bounds,
            control: out,
            cmd,
            delivered,
            payloads,
        };
        if let Some(column) = row.first_non_finite() {
            return Err(SimError::NonFinite {
                tick: k,
                t_s,
                column,
            });
        }
        self.tick += 1;
        self.free_at_tick = std::mem::take(&mut self.free_at_measure);
        Ok(row)
    }

    /// Names of the attached payloads joined by `+`, or `none`.
    fn attached_names(&self) -> String {
        let names: Vec<&str> = self
            .plant
            .attached()
            .iter()
            .zip(&self.scenario.file.payloads)
            .filter(|(on, _)| **on)
            .map(|(_, p)| p.name.as_str())
            .chain(self.plant.docked_names())
            .collect();
        if names.is_empty() {
            "none".into()
        } else {
            names.join("+")
        }
    }

    fn apply_events(&mut self, step: u64) {
        apply_due_events(&mut self.plant, &self.events, &mut self.next_event, step);
        self.apply_due_releases(step);
        self.contact_events.extend(self.plant.take_contact_events());
    }

    /// Applies every `[[releases]]` entry due at or before `step`.
    fn apply_due_releases(&mut self, step: u64) {
        while let Some(&(at, k)) = self.releases.get(self.next_release) {
            if at > step {
                break;
            }
            self.plant.release(k);
            self.next_release += 1;
        }
    }
}

/// The controller's input at control tick `tick` of `scenario` for `measurement`: the
/// reference, the bounds and the tracking error at the tick's time `tick * T`.
pub fn control_input(scenario: &Scenario, tick: usize, measurement: Measurement) -> ControlInput {
    let f = &scenario.file;
    let t_s = tick as f64 * f.timing.control_period_s;
    let reference = f.reference.at(t_s);
    ControlInput {
        t_s,
        dt_s: f.timing.control_period_s,
        measurement,
        reference,
        error: tracking_error(&measurement, &reference),
        bounds: f.bounds.at(t_s),
    }
}

/// One tick's decision: the controller's output for `input`, its world wrench rotated to
/// the body frame at the measured heading (Eq. 2) and allocated to thrusts; the
/// controller is told whether the allocation saturated. A controller's error leaves the
/// allocator untouched. The loop ([`Sim::tick`]) and the ROS 2 control node share it.
pub fn decide(
    controller: &mut dyn Controller,
    allocator: &mut dyn ThrustAllocator,
    input: &ControlInput,
) -> Result<(ControlOutput, ThrustCmd), ControllerError> {
    let out = controller.try_update(input)?;
    let wrench_in_body = wrench_world_to_body(input.measurement.pose_in_world.z, &out.tau_in_world);
    let cmd = allocator.allocate(&wrench_in_body);
    controller.allocation_feedback(cmd.saturated);
    Ok((out, cmd))
}

/// Applies every event due at or before `step`, in order; attaching an attached payload
/// (or detaching a detached one) cannot happen with the scenario's events (they may not
/// overlap) and is ignored.
fn apply_due_events(plant: &mut Plant, events: &[StepEvent], next: &mut usize, step: u64) {
    while let Some(ev) = events.get(*next).copied() {
        if ev.step > step {
            break;
        }
        if ev.attach {
            match ev.arrival_velocity_in_body_mps {
                Some(v) => plant.attach_arriving(ev.payload, v),
                None => plant.attach(ev.payload),
            }
        } else {
            plant.detach(ev.payload)
        }
        *next += 1;
    }
}
