//! A controller written outside the twin, run in the same pipeline, log and metrics.
//!
//! `cargo run --example custom_controller [scenario.toml] [out_dir]`
//!
//! The law: a PD whose force is capped at `f_max` per world axis (a "saturated PD"), with
//! its gains chosen by hand. It implements [`Controller`]: it gets the errors and bounds
//! in the world frame and returns the world-frame wrench; the pipeline rotates it to the
//! body frame, allocates it to the eight thrusters, modulates, steps the plant and logs.

use std::path::PathBuf;

use slider_twin::control::Controller;
use slider_twin::control::blf::bound_violations;
use slider_twin::msg::{ControlInput, ControlOutput, N_GAINS, Vec3};
use slider_twin::scenario::Scenario;
use slider_twin::session::RunSession;
use slider_twin::sim::Pipeline;

/// `tau_i = clamp(-kp_i e_i - kd_i ed_i, -cap_i, cap_i)` per world axis.
struct SaturatedPd {
    /// N/m, N/m, N m/rad.
    kp: Vec3,
    /// N s/m, N s/m, N m s/rad.
    kd: Vec3,
    /// N, N, N m.
    cap: Vec3,
}

impl Controller for SaturatedPd {
    fn name(&self) -> &'static str {
        "saturated-pd"
    }
    fn reset(&mut self) {}
    fn update(&mut self, input: &ControlInput) -> ControlOutput {
        let e = &input.error;
        let raw = -self.kp.component_mul(&e.e) - self.kd.component_mul(&e.ed);
        let tau_in_world = Vec3::from_fn(|i, _| raw[i].clamp(-self.cap[i], self.cap[i]));
        ControlOutput {
            tau_in_world,
            // a fixed-gain law has no adaptive gain to log
            gains: [None; N_GAINS],
            barrier_clamped: bound_violations(e, &input.bounds),
        }
    }
    fn invalid_input_count(&self) -> u64 {
        0
    }
}

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = args.next().map(PathBuf::from).unwrap_or_else(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenarios/hold_noload.toml")
    });
    let out = args
        .next()
        .map(PathBuf::from)
        .unwrap_or_else(|| std::env::temp_dir().join("slider-custom-controller"));
    let mut scenario = Scenario::load(&path)?;
    scenario.file.duration_s = 20.0;
    let controller = SaturatedPd {
        kp: Vec3::new(8.0, 8.0, 0.4),
        kd: Vec3::new(12.0, 12.0, 0.3),
        cap: Vec3::new(0.8, 0.8, 0.15),
    };
    let pipeline = Pipeline::build(&scenario)?.with_controller(Box::new(controller));
    let mut session = RunSession::to_dir_from(&scenario, pipeline, &out)?;
    // tick by tick: the state, the measurement and the log row of each tick
    while session.step()? {
        let row = session.rows().last().expect("a row per step");
        if session.rows().len() % 50 == 0 {
            println!(
                "t = {:5.1} s  true x = {:+.3} m  measured x = {:+.3} m  tau_x = {:+.3} N",
                row.t_s,
                row.state.pose_in_world.x,
                row.measurement.pose_in_world.x,
                row.control.tau_in_world.x
            );
        }
    }
    let outcome = session.finish()?;
    let m = &outcome.metrics;
    println!(
        "{}: rms x {:.4} m, y {:.4} m, theta {:.4} rad, delta-V {:.3} m/s; run directory {}",
        m.controller,
        m.rms.x,
        m.rms.y,
        m.rms.theta,
        m.delta_v_mps,
        out.display()
    );
    Ok(())
}
