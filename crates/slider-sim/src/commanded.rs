//! A twin commanded from outside the pipeline, tick by tick: the Python package's
//! `"wrench"` and `"duties"` twins and environments, and the ROS 2 bridge.
//!
//! [`Pipeline::commanded`] puts a controller named `external` and an allocator in front of
//! the scenario's own; both read a shared [`CommandSlot`] that the front end sets before
//! each tick ([`Command`]). Everything downstream (PWM, valve model, plant, log, metrics)
//! is the scenario's. Inputs: the command in the slot when the tick runs; outputs: the
//! usual log row. Limits: thrust and duty commands are clamped to the thrust limits in
//! use (`[0, T_max]`, or narrower once a fault the allocation is told of acts); a front
//! end that must refuse bad values checks them before it sets the slot.

use std::sync::{Arc, Mutex};

use slider_core::actuation::allocation::{AllocError, ThrustAllocator};
use slider_core::control::Controller;
use slider_core::control::blf::bound_violations;
use slider_core::msg::{
    AllocPath, ControlInput, ControlOutput, N_GAINS, N_THRUSTERS, ThrustCmd, Vec3,
};
use slider_core::platform::Platform;

use crate::sim::Pipeline;

/// What a front end commands for the next tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// A world-frame wrench `[N, N, N m]`: rotated to the body frame at the measured
    /// heading (Eq. 2), then the scenario's allocation and PWM.
    WrenchInWorld(Vec3),
    /// A body-frame wrench `[N, N, N m]`: the scenario's allocation and PWM run on it as
    /// given (no rotation round trip).
    WrenchInBody(Vec3),
    /// Eight thrusts (N) before PWM, each clamped to its limits in use; allocation
    /// bypassed.
    ThrustN([f64; N_THRUSTERS]),
    /// Eight duties: thrust `d_l T_max` (N), then as [`Command::ThrustN`].
    Duties([f64; N_THRUSTERS]),
}

impl Command {
    /// Every valve closed for the tick (thrusts of zero).
    pub const ALL_OFF: Command = Command::ThrustN([0.0; N_THRUSTERS]);

    /// The thrusts this command gives directly (N, before any limit), `None` for a
    /// wrench.
    fn thrust_n(&self, thrust_max_n: f64) -> Option<[f64; N_THRUSTERS]> {
        match *self {
            Command::ThrustN(t) => Some(t),
            Command::Duties(d) => Some(d.map(|x| x * thrust_max_n)),
            Command::WrenchInWorld(_) | Command::WrenchInBody(_) => None,
        }
    }
}

/// The command the next tick of a commanded pipeline uses; cloned handles share it.
#[derive(Debug, Clone)]
pub struct CommandSlot(Arc<Mutex<Command>>);

impl CommandSlot {
    /// A slot holding `initial` until it is set.
    pub fn new(initial: Command) -> Self {
        Self(Arc::new(Mutex::new(initial)))
    }
    /// The command for every later tick, until set again.
    pub fn set(&self, command: Command) {
        *self.0.lock().expect("command slot not poisoned") = command;
    }
    /// The command in the slot now.
    pub fn get(&self) -> Command {
        *self.0.lock().expect("command slot not poisoned")
    }
}

/// The controller of a commanded pipeline: the world wrench of the command in the slot
/// (for thrusts and duties, the wrench of the commanded thrusts on the nominal platform,
/// at the measured heading); `barrier_clamped` reports the bound violations.
struct External {
    slot: CommandSlot,
    platform: Platform,
}

impl Controller for External {
    fn name(&self) -> &'static str {
        "external"
    }
    fn reset(&mut self) {}
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let c = self.slot.get();
        let body_to_world = |w: Vec3| {
            let (s, co) = input.measurement.pose_in_world.z.sin_cos();
            Vec3::new(co * w.x - s * w.y, s * w.x + co * w.y, w.z)
        };
        let tau_in_world = match (c, c.thrust_n(self.platform.thrust_max_n)) {
            (Command::WrenchInWorld(w), _) => w,
            (Command::WrenchInBody(w), _) => body_to_world(w),
            (_, Some(thr)) => body_to_world(self.platform.wrench_in_body(&thr)),
            (_, None) => unreachable!("only wrenches have no thrusts"),
        };
        ControlOutput {
            tau_in_world,
            gains: [None; N_GAINS],
            barrier_clamped: bound_violations(&input.error, &input.bounds),
        }
    }
    fn invalid_input_count(&self) -> u64 {
        0
    }
}

/// The allocator of a commanded pipeline: thrusts and duties pass (clamped to the limits
/// in use), a body wrench goes to the scenario's allocator as commanded, a world wrench
/// as rotated by the pipeline.
struct ExternalAllocator {
    slot: CommandSlot,
    inner: Box<dyn ThrustAllocator>,
    platform: Platform,
    limits: [(f64, f64); N_THRUSTERS],
}

impl ThrustAllocator for ExternalAllocator {
    fn allocate(&mut self, wrench_in_body: &Vec3) -> ThrustCmd {
        let c = self.slot.get();
        match (c, c.thrust_n(self.platform.thrust_max_n)) {
            (_, Some(t)) => {
                let thrust_n: [f64; N_THRUSTERS] = std::array::from_fn(|l| {
                    let (lo, hi) = self.limits[l];
                    t[l].clamp(lo, hi)
                });
                ThrustCmd {
                    thrust_n,
                    wrench_achieved_in_body: self.platform.wrench_in_body(&thrust_n),
                    saturated: false,
                    path: AllocPath::User,
                    solver_failures: 0,
                }
            }
            (Command::WrenchInBody(w), None) => self.inner.allocate(&w),
            (_, None) => self.inner.allocate(wrench_in_body),
        }
    }
    fn set_thrust_limits(&mut self, limits: &[(f64, f64); N_THRUSTERS]) -> Result<(), AllocError> {
        self.inner.set_thrust_limits(limits)?;
        self.limits = *limits;
        Ok(())
    }
    fn nominal_thrust_limits(&self) -> [(f64, f64); N_THRUSTERS] {
        self.inner.nominal_thrust_limits()
    }
}

impl Pipeline {
    /// The same pipeline commanded from outside through `slot` ([`Command`]): the
    /// controller becomes `external` (as `metrics.json` names it) and the allocator
    /// passes thrusts and duties on, or allocates a commanded wrench with the pipeline's
    /// allocator. `platform` is the nominal one (the scenario's) that turns thrusts into
    /// the logged command wrench.
    pub fn commanded(self, slot: &CommandSlot, platform: &Platform) -> Self {
        self.with_controller(Box::new(External {
            slot: slot.clone(),
            platform: platform.clone(),
        }))
        .map_allocator(|inner| {
            Box::new(ExternalAllocator {
                slot: slot.clone(),
                limits: inner.nominal_thrust_limits(),
                inner,
                platform: platform.clone(),
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::session::RunSession;
    use slider_core::actuation::allocation::Allocator;
    use slider_core::scenario::Scenario;
    use std::path::Path;

    fn scenario() -> Scenario {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tests/fixtures/base/hold_noload.toml"
        ));
        let mut s = Scenario::load(path).unwrap();
        s.file.duration_s = 1.0;
        s
    }

    fn session(s: &Scenario, slot: &CommandSlot) -> RunSession<'static> {
        let p = Pipeline::build(s).unwrap().commanded(slot, &s.platform);
        RunSession::from_pipeline(s, p)
    }

    #[test]
    fn one_full_thrust_for_one_tick_is_delivered_for_the_whole_tick_and_nothing_else() {
        let s = scenario();
        let t_max = s.platform.thrust_max_n;
        let slot = CommandSlot::new(Command::ALL_OFF);
        let mut run = session(&s, &slot);
        // thruster 3 at T_max (a full PWM period: the valve open every step), the rest
        // asked for more than T_max or less than 0: clamped to the limits [0, T_max]
        let mut t = [0.0; N_THRUSTERS];
        t[2] = t_max;
        t[5] = -0.3;
        slot.set(Command::ThrustN(t));
        assert!(run.step().unwrap());
        let row = &run.rows()[0];
        assert_eq!(row.cmd.thrust_n, t.map(|x| x.max(0.0)));
        for l in 0..N_THRUSTERS {
            // the impulse of 20 steps of 5 ms over the 0.1 s tick
            assert!(
                (row.delivered.thrust_n[l] - t[l].max(0.0)).abs() < 1e-12,
                "{l}"
            );
        }
        assert_eq!(row.cmd.path, AllocPath::User);
        // T3 pushes +X_B at (-0.14, -0.14): tau_z = r_x F_y - r_y F_x = 0.14 T_max
        let w = row.cmd.wrench_achieved_in_body;
        assert!((w.x - t_max).abs() < 1e-12 && w.y.abs() < 1e-12, "{w}");
        assert!((w.z - 0.14 * t_max).abs() < 1e-12, "{w}");
        // every valve closed for the next tick
        slot.set(Command::ALL_OFF);
        assert!(run.step().unwrap());
        assert_eq!(run.rows()[1].delivered.thrust_n, [0.0; N_THRUSTERS]);
        assert_eq!(run.metrics().controller, "external");
    }

    #[test]
    fn a_body_wrench_is_allocated_by_the_scenarios_allocator_as_given() {
        let s = scenario();
        let slot = CommandSlot::new(Command::ALL_OFF);
        let mut run = session(&s, &slot);
        let w = Vec3::new(0.3, -0.2, 0.05);
        slot.set(Command::WrenchInBody(w));
        run.step().unwrap();
        let row = &run.rows()[0];
        let mut alone = Allocator::new(&s.platform, &s.file.allocation).unwrap();
        assert_eq!(row.cmd, alone.allocate(&w));
        // the logged world wrench is the body wrench turned by the measured heading
        let th = row.measurement.pose_in_world.z;
        let tau = row.control.tau_in_world;
        assert!((tau.x - (th.cos() * w.x - th.sin() * w.y)).abs() < 1e-15);
        assert!((tau.y - (th.sin() * w.x + th.cos() * w.y)).abs() < 1e-15);
        assert_eq!(tau.z, w.z);
    }

    #[test]
    fn duties_are_thrusts_of_t_max_times_the_duty() {
        let s = scenario();
        let t_max = s.platform.thrust_max_n;
        let slot = CommandSlot::new(Command::ALL_OFF);
        let mut run = session(&s, &slot);
        let mut d = [0.0; N_THRUSTERS];
        d[0] = 0.5;
        d[7] = 1.0;
        slot.set(Command::Duties(d));
        run.step().unwrap();
        let row = &run.rows()[0];
        assert_eq!(row.cmd.thrust_n[0], 0.5 * t_max);
        assert_eq!(row.cmd.thrust_n[7], t_max);
        // 0.05 s of a 0.1 s period at 5 ms steps: 10 of 20 steps open
        assert!((row.delivered.thrust_n[0] - 0.5 * t_max).abs() < 1e-12);
        assert!((row.delivered.thrust_n[7] - t_max).abs() < 1e-12);
    }
}
