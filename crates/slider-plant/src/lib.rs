//! The plant: the Slider as one rapier2d rigid body on a frictionless table.
//! The only module that imports rapier.
//!
//! # What it does
//! One dynamic rigid body (f64 throughout) on a horizontal table: zero gravity, no linear
//! or angular damping, never asleep, no CCD, no speed caps, one fixed physics step
//! `physics_dt_s`. Its own collider is the footprint ([`Platform::footprint_m`], a
//! cuboid) carrying the unloaded mass and `Izz` with its centre of mass at the body
//! origin (set explicitly, not derived from a density). The body origin is the unloaded
//! centre of gravity, the point the motion capture reports.
//!
//! # Inputs and outputs
//! - [`Plant::step`] takes the eight valve states of one physics step and returns each
//!   thruster's delivered thrust (N): `thrust_max_n` for an open valve, 0 for a closed one.
//! - [`Plant::attach`] / [`Plant::detach`] put a payload on / take it off (a real
//!   collider with mass parented to the body); [`Plant::attach_arriving`] puts one on
//!   that arrives moving relative to the Slider.
//! - The thruster geometry is the [`Platform`] it is built with: the sim passes the
//!   as-built one ([`slider_core::actuation::thrusters::Actuators::as_built`]: misaligned
//!   directions, moved points) while allocation keeps the nominal.
//! - [`Plant::step_thrust`] is the same step with any thrust per thruster (N), what an
//!   actuator model ([`slider_core::actuation::thrusters`]) delivers.
//! - [`Plant::apply_impulse_in_world`] is an external push (the `d` of Eq. 1), and
//!   [`Plant::apply_wrench_for_step`] a disturbance force and torque held for one step
//!   ([`disturbance`](slider_core::disturbance): tilt, drag, pushes).
//! - [`Plant::state`] returns the body *origin's* pose and velocity in the world frame,
//!   the total mass, `Izz` about the current centre of mass and that centre of mass in
//!   the body frame.
//!
//! # Impulse timing within a step (the discrete integrator)
//! Thrust is applied as an impulse `J = T_max dt` per open thruster, added to the body's
//! velocity *before* rapier steps, with the thrust direction rotated into the world frame
//! by the orientation at the start of the step. Rapier then integrates the position with
//! the updated velocity (semi-implicit Euler). With `n` = [`SOLVER_SUBSTEPS`] and no
//! contacts (there is nothing to touch) one step is exactly
//!
//! ```text
//! v_{k+1}     = v_k + R(theta_k) J_body / m            (centre-of-mass velocity)
//! omega_{k+1} = omega_k + L_k / I_c                    (L_k: angular impulse about the CoM)
//! c_{k+1}     = c_k + v_{k+1} dt                       (centre of mass, world)
//! theta_{k+1} = theta_k + n atan(omega_{k+1} dt / n)   (rotation about the CoM)
//! ```
//!
//! The `atan` is rapier's linearised rotation update (`cos/sin` advanced to first order,
//! then renormalised), a relative rate error of `(omega dt / n)^2 / 3`. So a thrust held
//! for `N` steps (`t = N dt`) changes the velocity by exactly `F t / m` and moves the
//! centre of mass by `F dt^2 N (N + 1) / (2 m) = a t^2 / 2 + a t dt / 2`: the position
//! leads the continuous solution by `a t dt / 2`, the known O(dt) error of the scheme.
//!
//! The impulses of the open thrusters are summed in the body frame into one linear
//! impulse and one angular impulse about the current centre of mass (`r x J` with `r`
//! from the CoM to the thruster); this is exactly what rapier's `apply_impulse_at_point`
//! at each thruster's world point would do, but symmetric pairs (T3 + T5, T2 + T6 ...)
//! cancel bit for bit instead of to rounding.
//!
//! # Payloads and momentum
//! [`Plant::attach`] inserts the payload's collider with the body as parent, with the
//! mass properties of a uniform shape about its own centre (box `m (a^2 + b^2) / 12`,
//! disk `m r^2 / 2`) at its mounted pose; rapier's mass, centre of mass and inertia are
//! recomputed immediately (not one step late). Rapier stores the velocity of the centre of
//! mass, so moving the centre of mass would otherwise change the velocity of every other
//! point. The choice made here: the payload is set down on the moving Slider with the
//! Slider's own velocity at that spot, so the rigid velocity field is unchanged: omega is
//! kept and the new centre of mass gets the velocity the old field had there, which keeps
//! the body-origin velocity continuous. (Linear and angular momentum then jump by what
//! the payload brings with it.) [`Plant::detach`] is the mirror image: the payload leaves
//! with the field's velocity at its position, the Slider keeps its velocity field, and the
//! momentum of the Slider plus the departing payload is conserved.
//! [`Plant::attach_arriving`] models a payload that docks moving at `v_rel` relative to
//! that field: after the attach, the impulse `m_p v_rel` at the payload's centre, so the
//! momentum of Slider plus arriving payload is conserved (a perfectly inelastic docking;
//! the jolt turns the Slider when the payload is off-centre).
//!
//! [`Plant::with_contacts`] adds the table's walls, payloads resting on the table as
//! bodies of their own and the docking interface that picks them up by contact, then
//! locks them into the Slider's body exactly as [`Plant::attach`] mounts a scheduled one
//! (the module `contact`'s doc says how; [`Plant::take_contact_events`] gives the
//! events, [`Plant::release`] opens the latch).
//!
//! Attaching an attached payload, detaching a detached one, or naming an index beyond
//! the payload list is ignored (the scenario validation prevents all three);
//! [`Plant::try_attach`] and [`Plant::try_detach`] report them as errors instead.
//!
//! # Correspondence with the paper (Section 2)
//! - Eq. (1), `M q'' + d = tau`: rapier integrates Newton-Euler for the rigid body about
//!   its centre of mass. Unloaded (centre of mass at the body origin) this is Eq. (1) with
//!   `M = diag(m, m, Izz)` and `d` = the external pushes. With an off-centre payload the
//!   body-origin coordinates also see the coupling the paper lumps into its unknowns
//!   (Assumption 1): a pure body force then produces a torque about the new centre of mass.
//! - Eqs. (2)-(3): thruster forces are rotated from the body into the world frame by the
//!   body's orientation at the start of each step.
//! - Eq. (4), torque row corrected to `r_x sin(beta) - r_y cos(beta)` (docs/platform.md): the
//!   moment of each thruster is `r x F` about the *current* centre of mass, which is the
//!   corrected Eq. (4) when unloaded.
//!
//! # Assumptions and limits
//! - Payloads are mounted rigidly. Without [`Plant::with_contacts`] the table is unbounded
//!   (no walls, no contacts, nothing else in the world); with it, free payloads, the
//!   table's edges and pick-up by contact are the `contact` module's. On its
//!   own the plant has no drag and a level table, and [`Plant::step`]'s thrust is ideal:
//!   full `thrust_max_n` for every step a valve is open, no rise time, no plume
//!   interaction. Tilt, an uneven table, drag, pushes, biases and random force and torque
//!   come from [`disturbance`](slider_core::disturbance), thrust scatter, valve delays, rise and fall, leakage and
//!   faults from [`slider_core::actuation::thrusters`]; the motion
//!   capture ([`mocap`](slider_core::mocap)) reads [`Plant::state`].
//! - The heading is continuous: after each step it is rapier's angle (in (-pi, pi]) plus
//!   the multiple of 2 pi closest to the previous value. That is exact while one step
//!   turns the body by less than pi, which rapier's update guarantees with one substep
//!   (`atan(omega dt) < pi / 2`).
//! - The rotation update is accurate while `|omega| dt / n << 1` (see above); at the
//!   Slider's rates (`|omega| <= 1 rad/s`, `dt <= 10 ms`) the rate error is below 4e-5.
//! - Rapier's `ColliderSet::remove` updates the body's mass only at the next step; the
//!   plant recomputes it at once, so an attach or detach is in force for the very next
//!   impulse.
//! - Non-finite pushes are ignored, so no NaN ever enters the world.

#![warn(missing_docs)]
// Numeric code indexes parallel fixed-size arrays; index loops say that more plainly.
#![allow(clippy::needless_range_loop)]

mod contact;
pub use contact::{APART_M, TOUCH_M, WALL_NAMES, WALL_THICKNESS_M};
pub use slider_core::contact::FreePayloadPose;

use rapier2d::prelude::{
    ColliderBuilder, ColliderHandle, IntegrationParameters, MassProperties, PhysicsWorld, Pose,
    RigidBodyBuilder, RigidBodyHandle, Rotation, Vector,
};

use slider_core::config::{ConfigError, check};
use slider_core::msg::{DisturbanceWrench, N_THRUSTERS, PlantState, ValveState, Vec3};
pub use slider_core::payload::{InitialState, PayloadShape, PayloadSpec};
use slider_core::platform::Platform;

/// Number of rapier solver substeps per physics step (`num_solver_iterations`). There are
/// no contacts to converge, so substeps would only shrink the linearised-rotation error
/// (see the module doc) at a cost in time; one is enough at the Slider's rates.
pub const SOLVER_SUBSTEPS: usize = 1;

/// Why the plant refused an operation.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PlantError {
    /// A payload operation that does not apply (see [`Plant::try_attach`]).
    #[error("plant: payload {index} ({name}) {what}")]
    Payload {
        /// The payload's index in the scenario's `[[payloads]]`.
        index: usize,
        /// Its name (empty when the index does not exist).
        name: String,
        /// What does not apply (`does not exist (2 payloads)`, `is already attached`).
        what: String,
    },
}

/// Geometry of one thruster as the plant uses it.
#[derive(Debug, Clone, Copy)]
struct Thruster {
    /// Unit force direction, body frame.
    dir_in_body: Vector,
    /// Point of application, body frame (m).
    pos_in_body_m: Vector,
}

/// The Slider in its rapier world. Build it with [`Plant::new`].
pub struct Plant {
    world: PhysicsWorld,
    body: RigidBodyHandle,
    payloads: Vec<PayloadSpec>,
    /// `Some` while attached.
    payload_colliders: Vec<Option<ColliderHandle>>,
    attached: Vec<bool>,
    thrusters: [Thruster; N_THRUSTERS],
    thrust_max_n: f64,
    dt_s: f64,
    n_steps: u64,
    /// Continuous heading (rad), re-derived from rapier's rotation after every step.
    theta_rad: f64,
    /// Per thruster, the angular impulse about the current centre of mass of one step at
    /// full thrust (N m s); recomputed whenever the centre of mass moves.
    ang_impulse_n_m_s: [f64; N_THRUSTERS],
    /// The table, free payloads and docking interface ([`Plant::with_contacts`]); `None`:
    /// nothing to touch, the plant of the module doc.
    contacts: Option<Box<contact::ContactWorld>>,
}

/// A payload's collider at `pose` (relative to its parent, or in the world): the shape
/// with the mass properties of a uniform body about its own centre, set explicitly.
fn payload_collider(shape: &PayloadShape, mass_kg: f64, pose: Pose) -> ColliderBuilder {
    match shape {
        PayloadShape::Box { size_m: [a, b] } => ColliderBuilder::cuboid(a / 2.0, b / 2.0),
        PayloadShape::Disk { radius_m } => ColliderBuilder::ball(*radius_m),
    }
    .position(pose)
    .mass_properties(MassProperties::new(
        Vector::ZERO,
        mass_kg,
        shape.izz_own_kgm2(mass_kg),
    ))
}

/// `omega x r` in the plane (rad/s x m = m/s).
fn omega_cross(omega: f64, r: Vector) -> Vector {
    omega * r.perp()
}

impl Plant {
    /// Builds the world with the body at `initial` and every payload detached.
    ///
    /// Errors name the offending key and value: `timing.physics_dt_s`, `initial.pose[2]`,
    /// `payloads[1].mass_kg`, `platform.mass_kg` ...
    pub fn new(
        platform: &Platform,
        payloads: &[PayloadSpec],
        initial: &InitialState,
        physics_dt_s: f64,
    ) -> Result<Self, ConfigError> {
        platform.validate().map_err(|e| e.under("platform"))?;
        check::positive("timing.physics_dt_s", physics_dt_s)?;
        for (i, v) in initial.pose.iter().enumerate() {
            check::finite(&format!("initial.pose[{i}]"), *v)?;
        }
        for (i, v) in initial.velocity.iter().enumerate() {
            check::finite(&format!("initial.velocity[{i}]"), *v)?;
        }
        for (k, p) in payloads.iter().enumerate() {
            slider_core::payload::validate_payload(k, p)?;
        }

        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters = IntegrationParameters {
            dt: physics_dt_s,
            num_solver_iterations: SOLVER_SUBSTEPS,
            // No CCD at all (also none of rapier's automatic CCD of fast bodies).
            max_ccd_substeps: 0,
            // No speed cap: the physics decides.
            normalized_max_linear_velocity: f64::MAX,
            ..IntegrationParameters::default()
        };

        let [x, y, theta] = initial.pose;
        let [vx, vy, omega] = initial.velocity;
        let body = RigidBodyBuilder::dynamic()
            .pose(Pose::new(Vector::new(x, y), theta))
            // Unloaded: the centre of mass is the body origin, so its velocity is the
            // origin's.
            .linvel(Vector::new(vx, vy))
            .angvel(omega)
            .linear_damping(0.0)
            .angular_damping(0.0)
            .gravity_scale(0.0)
            .can_sleep(false)
            .ccd_enabled(false)
            .allow_fast_rotation(true)
            .build();
        let footprint =
            ColliderBuilder::cuboid(platform.footprint_m[0] / 2.0, platform.footprint_m[1] / 2.0)
                .mass_properties(MassProperties::new(
                    Vector::ZERO,
                    platform.mass_kg,
                    platform.izz_kgm2,
                ))
                .build();
        let (body, _) = world.insert(body, footprint);

        let thrusters = std::array::from_fn(|l| {
            let [dx, dy] = platform.direction_in_body(l);
            let [px, py] = platform.thrusters[l].position_in_body_m;
            Thruster {
                dir_in_body: Vector::new(dx, dy),
                pos_in_body_m: Vector::new(px, py),
            }
        });
        let mut plant = Plant {
            world,
            body,
            payloads: payloads.to_vec(),
            payload_colliders: vec![None; payloads.len()],
            attached: vec![false; payloads.len()],
            thrusters,
            thrust_max_n: platform.thrust_max_n,
            dt_s: physics_dt_s,
            n_steps: 0,
            theta_rad: theta,
            ang_impulse_n_m_s: [0.0; N_THRUSTERS],
            contacts: None,
        };
        plant.update_thruster_moments();
        Ok(plant)
    }

    /// The body origin's pose and velocity (world frame), mass properties now.
    pub fn state(&self) -> PlantState {
        let rb = &self.world.bodies[self.body];
        let origin = rb.translation();
        let v = rb.velocity_at_point(origin);
        let mp = &rb.mass_properties().local_mprops;
        PlantState {
            t_s: self.t_s(),
            pose_in_world: Vec3::new(origin.x, origin.y, self.theta_rad),
            vel_in_world: Vec3::new(v.x, v.y, rb.angvel()),
            mass_kg: mp.mass(),
            izz_com_kgm2: mp.principal_inertia(),
            com_in_body_m: [mp.local_com.x, mp.local_com.y],
        }
    }

    /// Simulation time (s): number of steps times the physics step.
    pub fn t_s(&self) -> f64 {
        self.n_steps as f64 * self.dt_s
    }

    /// The fixed physics step (s).
    pub fn physics_dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The payload descriptions, in the order `attach` indexes them.
    pub fn payloads(&self) -> &[PayloadSpec] {
        &self.payloads
    }

    /// One physics step with these valves open; returns each thruster's delivered thrust
    /// during the step (N).
    ///
    /// The open thrusters' impulses (`thrust_max_n * dt` each, along their directions
    /// rotated by the current heading, at their points) land on the velocity at the start
    /// of the step, before rapier integrates the position (module doc). The ideal valve:
    /// [`Plant::step_thrust`] with `thrust_max_n` for an open valve and 0 for a closed one.
    pub fn step(&mut self, valves: &ValveState) -> [f64; N_THRUSTERS] {
        let thrust = valves.map(|open| if open { self.thrust_max_n } else { 0.0 });
        self.step_thrust(&thrust)
    }

    /// One physics step with each thruster delivering `thrust_n[l]` (N) over the whole
    /// step (an actuator model's step average, see [`slider_core::actuation::thrusters`]);
    /// returns the thrusts applied. Each nonzero thrust gives the impulse
    /// `thrust_n[l] * dt` along the thruster's direction at its point, exactly as an open
    /// valve does in [`Plant::step`] (an open valve is the case `thrust_n[l] =
    /// thrust_max_n`, bit for bit). A non-finite or negative entry counts as 0.
    pub fn step_thrust(&mut self, thrust_n: &[f64; N_THRUSTERS]) -> [f64; N_THRUSTERS] {
        let mut delivered = [0.0; N_THRUSTERS];
        let mut impulse_in_body = Vector::ZERO;
        let mut ang_impulse = 0.0;
        for l in 0..N_THRUSTERS {
            let t = thrust_n[l];
            if t.is_finite() && t > 0.0 {
                delivered[l] = t;
                impulse_in_body += (t * self.dt_s) * self.thrusters[l].dir_in_body;
                // ang_impulse_n_m_s is the full-thrust (thrust_max_n) step's moment.
                ang_impulse += self.ang_impulse_n_m_s[l] * (t / self.thrust_max_n);
            }
        }
        // All valves closed: no impulse, and no mutable access to the body either (any
        // mutable access makes rapier rebuild its solver caches for the step; the body
        // never sleeps, so the wake-up flag of a zero impulse changes nothing).
        if delivered.iter().any(|t| *t > 0.0) {
            let rb = &mut self.world.bodies[self.body];
            let impulse_in_world = rb.rotation().transform_vector(impulse_in_body);
            rb.apply_impulse(impulse_in_world, true);
            rb.apply_torque_impulse(ang_impulse, true);
        }
        self.step_free();
        delivered
    }

    /// Advance one physics step with nothing applied (the benchmark floor).
    pub fn step_free(&mut self) {
        self.contacts_before_step();
        self.world.step();
        self.n_steps += 1;
        self.unwrap_heading();
        self.contacts_after_step();
    }

    /// Puts payload `payload` on (ignored if it is on already or does not exist).
    pub fn attach(&mut self, payload: usize) {
        let _ = self.try_attach(payload);
    }

    /// Takes payload `payload` off (ignored if it is off already or does not exist).
    pub fn detach(&mut self, payload: usize) {
        let _ = self.try_detach(payload);
    }

    /// [`Plant::attach`] that says why nothing happened.
    pub fn try_attach(&mut self, payload: usize) -> Result<(), PlantError> {
        self.check_payload(payload, false)?;
        let p = &self.payloads[payload];
        let [px, py] = p.position_in_body_m;
        let collider = payload_collider(
            &p.shape,
            p.mass_kg,
            Pose::new(Vector::new(px, py), p.angle_rad),
        )
        .build();
        self.change_mass(
            |world, body| {
                Some(
                    world
                        .colliders
                        .insert_with_parent(collider, body, &mut world.bodies),
                )
            },
            payload,
        );
        Ok(())
    }

    /// Attaches payload `payload` arriving with the velocity `v_rel_in_body_mps` (m/s, body
    /// frame) relative to the Slider's velocity at the payload's centre: perfectly
    /// inelastic docking. After [`Plant::attach`] (which gives the payload the Slider's
    /// velocity there) the combined body gets the impulse `m_p R(theta) v_rel` at the
    /// payload's centre, so the linear and angular momentum of Slider plus arriving payload
    /// are conserved. Ignored like `attach`, and a non-finite velocity adds nothing.
    pub fn attach_arriving(&mut self, payload: usize, v_rel_in_body_mps: [f64; 2]) {
        if self.try_attach(payload).is_err() || !v_rel_in_body_mps.iter().all(|v| v.is_finite()) {
            return;
        }
        let p = &self.payloads[payload];
        let m = p.mass_kg;
        let rb = &mut self.world.bodies[self.body];
        let rot = *rb.rotation();
        let impulse = rot.transform_vector(Vector::from(v_rel_in_body_mps) * m);
        let point = rb.translation() + rot.transform_vector(Vector::from(p.position_in_body_m));
        rb.apply_impulse_at_point(impulse, point, true);
    }

    /// [`Plant::detach`] that says why nothing happened.
    pub fn try_detach(&mut self, payload: usize) -> Result<(), PlantError> {
        self.check_payload(payload, true)?;
        let handle = self.payload_colliders[payload];
        self.change_mass(
            |world, _| {
                if let Some(h) = handle {
                    world.remove_collider(h);
                }
                None
            },
            payload,
        );
        Ok(())
    }

    /// Which payloads are on (same order as the payload list).
    pub fn attached(&self) -> &[bool] {
        &self.attached
    }

    /// A disturbance for the next physics step (see [`slider_core::disturbance`]): the
    /// impulse `force_in_world_n * dt` at the current centre of mass and the angular
    /// impulse `torque_about_com_nm * dt`, added to the velocity before the step like the
    /// thruster impulses. Call it before [`Plant::step`] / [`Plant::step_thrust`]. Ignored
    /// if any component is not finite.
    pub fn apply_wrench_for_step(&mut self, w: &DisturbanceWrench) {
        let [fx, fy] = w.force_in_world_n;
        let tz = w.torque_about_com_nm;
        if ![fx, fy, tz].iter().all(|v| v.is_finite()) {
            return;
        }
        let dt = self.dt_s;
        let rb = &mut self.world.bodies[self.body];
        // Both are no-ops for a zero argument.
        rb.apply_impulse(Vector::new(fx * dt, fy * dt), true);
        rb.apply_torque_impulse(tz * dt, true);
    }

    /// An external impulse (N s) at a world point (m), e.g. a push. It changes the
    /// velocity at once, so it acts in the next step like a thruster impulse. Ignored if
    /// any component is not finite.
    pub fn apply_impulse_in_world(&mut self, impulse_n_s: [f64; 2], point_in_world_m: [f64; 2]) {
        if impulse_n_s
            .iter()
            .chain(&point_in_world_m)
            .any(|v| !v.is_finite())
        {
            return;
        }
        let rb = &mut self.world.bodies[self.body];
        rb.apply_impulse_at_point(
            Vector::from(impulse_n_s),
            Vector::from(point_in_world_m),
            true,
        );
    }

    fn check_payload(&self, payload: usize, want_attached: bool) -> Result<(), PlantError> {
        let Some(p) = self.payloads.get(payload) else {
            return Err(PlantError::Payload {
                index: payload,
                name: String::new(),
                what: format!("does not exist ({} payloads)", self.payloads.len()),
            });
        };
        if self.attached[payload] != want_attached {
            let what = if want_attached {
                "is not attached"
            } else {
                "is already attached"
            };
            return Err(PlantError::Payload {
                index: payload,
                name: p.name.clone(),
                what: what.into(),
            });
        }
        Ok(())
    }

    /// Adds or removes a collider (`edit` returns the new handle of `payload`, if any),
    /// recomputes the mass properties now and restores the velocity field (module doc).
    fn change_mass(
        &mut self,
        edit: impl FnOnce(&mut PhysicsWorld, RigidBodyHandle) -> Option<ColliderHandle>,
        payload: usize,
    ) {
        let handle = self.change_mass_with(edit);
        self.payload_colliders[payload] = handle;
        self.attached[payload] = handle.is_some();
    }

    /// Adds or removes a collider of the Slider's body (`edit` returns the new one, if
    /// any), recomputes the mass properties now and restores the velocity field.
    fn change_mass_with(
        &mut self,
        edit: impl FnOnce(&mut PhysicsWorld, RigidBodyHandle) -> Option<ColliderHandle>,
    ) -> Option<ColliderHandle> {
        let rb = &self.world.bodies[self.body];
        let origin = rb.translation();
        let v_origin = rb.velocity_at_point(origin);
        let omega = rb.angvel();

        let handle = edit(&mut self.world, self.body);

        let world = &mut self.world;
        let rb = &mut world.bodies[self.body];
        rb.recompute_mass_properties_from_colliders(&world.colliders);
        // rapier's linvel is the centre of mass's: give the new centre of mass the velocity
        // the unchanged rigid field has there.
        let com = rb.center_of_mass();
        rb.set_linvel(v_origin + omega_cross(omega, com - origin), true);
        self.update_thruster_moments();
        handle
    }

    /// Recomputes each thruster's full-step angular impulse about the current centre of
    /// mass: `(r_l - c) x d_l * thrust_max * dt`, body frame (rotation-invariant in 2D).
    fn update_thruster_moments(&mut self) {
        let c = self.world.bodies[self.body].local_center_of_mass();
        let j = self.thrust_max_n * self.dt_s;
        for (l, t) in self.thrusters.iter().enumerate() {
            self.ang_impulse_n_m_s[l] = (t.pos_in_body_m - c).perp_dot(t.dir_in_body) * j;
        }
    }

    /// Re-derives the continuous heading from rapier's rotation: the multiple of 2 pi that
    /// puts it closest to the previous value.
    fn unwrap_heading(&mut self) {
        let rotation: &Rotation = self.world.bodies[self.body].rotation();
        let wrapped = rotation.angle();
        let turns = ((self.theta_rad - wrapped) / std::f64::consts::TAU).round();
        self.theta_rad = wrapped + turns * std::f64::consts::TAU;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rest() -> InitialState {
        InitialState {
            pose: [0.0; 3],
            velocity: [0.0; 3],
        }
    }

    fn disk() -> PayloadSpec {
        PayloadSpec {
            name: "disk".into(),
            mass_kg: 5.0,
            shape: PayloadShape::Disk { radius_m: 0.15 },
            position_in_body_m: [0.0, 0.0],
            angle_rad: 0.0,
        }
    }

    #[test]
    fn plant_is_send() {
        fn send<T: Send>() {}
        send::<Plant>();
    }

    #[test]
    fn unloaded_mass_properties_are_the_platform_ones() {
        let p = Platform::ltu_slider();
        let s = Plant::new(&p, &[], &rest(), 0.01).unwrap().state();
        assert!((s.mass_kg - 4.528).abs() < 1e-12);
        assert!((s.izz_com_kgm2 - 0.1092).abs() < 1e-12);
        assert_eq!(s.com_in_body_m, [0.0, 0.0]);
        assert_eq!(s.t_s, 0.0);
    }

    #[test]
    fn bad_inputs_name_key_and_value() {
        let p = Platform::ltu_slider();
        let mut bad = disk();
        bad.mass_kg = -1.0;
        let err = Plant::new(&p, &[disk(), bad], &rest(), 0.01).err().unwrap();
        assert_eq!(
            err,
            ConfigError::new(
                "payloads[1].mass_kg",
                "-1.0",
                "a finite number greater than zero"
            )
        );
        assert!(err.to_string().contains("payloads[1].mass_kg") && err.to_string().contains("-1"));

        for dt in [0.0, -0.1, f64::NAN, f64::INFINITY] {
            let e = Plant::new(&p, &[], &rest(), dt).err().unwrap();
            assert!(
                matches!(e, ConfigError { ref key, .. } if key == "timing.physics_dt_s"),
                "{e}"
            );
        }
        let mut r = disk();
        r.shape = PayloadShape::Disk { radius_m: 0.0 };
        let e = Plant::new(&p, &[r], &rest(), 0.01).err().unwrap();
        assert!(matches!(e, ConfigError { ref key, .. } if key == "payloads[0].shape.radius_m"));
        let mut b = disk();
        b.shape = PayloadShape::Box {
            size_m: [0.2, f64::NAN],
        };
        let e = Plant::new(&p, &[b], &rest(), 0.01).err().unwrap();
        assert!(matches!(e, ConfigError { ref key, .. } if key == "payloads[0].shape.size_m[1]"));
        let mut q = disk();
        q.position_in_body_m = [0.0, f64::INFINITY];
        let e = Plant::new(&p, &[q], &rest(), 0.01).err().unwrap();
        assert!(
            matches!(e, ConfigError { ref key, .. } if key == "payloads[0].position_in_body_m[1]")
        );
        let init = InitialState {
            pose: [0.0, 0.0, f64::NAN],
            velocity: [0.0; 3],
        };
        let e = Plant::new(&p, &[], &init, 0.01).err().unwrap();
        assert!(matches!(e, ConfigError { ref key, .. } if key == "initial.pose[2]"));
        let mut plat = p.clone();
        plat.izz_kgm2 = 0.0;
        let e = Plant::new(&plat, &[], &rest(), 0.01).err().unwrap();
        assert!(matches!(e, ConfigError { ref key, .. } if key == "platform.izz_kgm2"));
    }

    #[test]
    fn double_attach_and_detach_are_ignored_or_reported() {
        let p = Platform::ltu_slider();
        let mut plant = Plant::new(&p, &[disk()], &rest(), 0.01).unwrap();
        assert!(plant.try_detach(0).is_err());
        plant.attach(0);
        plant.attach(0);
        assert!(matches!(
            plant.try_attach(0),
            Err(PlantError::Payload { index: 0, .. })
        ));
        assert!((plant.state().mass_kg - 9.528).abs() < 1e-12);
        assert!(plant.try_attach(3).is_err());
        plant.detach(0);
        plant.detach(0);
        plant.detach(7);
        assert_eq!(plant.attached(), &[false]);
        assert!((plant.state().mass_kg - 4.528).abs() < 1e-12);
    }

    #[test]
    fn heading_is_unwrapped_and_time_counts_steps() {
        let p = Platform::ltu_slider();
        let init = InitialState {
            pose: [0.0, 0.0, 7.0],
            velocity: [0.0, 0.0, -2.0],
        };
        let mut plant = Plant::new(&p, &[], &init, 0.01).unwrap();
        assert_eq!(plant.state().pose_in_world[2], 7.0);
        for _ in 0..1000 {
            plant.step_free();
        }
        let s = plant.state();
        // 1000 steps of atan(-0.02) each (SOLVER_SUBSTEPS = 1).
        let expected = 7.0
            + 1000.0 * (-2.0f64 * 0.01 / SOLVER_SUBSTEPS as f64).atan() * SOLVER_SUBSTEPS as f64;
        assert!(
            (s.pose_in_world[2] - expected).abs() < 1e-9,
            "{} vs {expected}",
            s.pose_in_world[2]
        );
        assert!((s.t_s - 10.0).abs() < 1e-12);
    }

    #[test]
    fn non_finite_push_is_ignored() {
        let p = Platform::ltu_slider();
        let mut plant = Plant::new(&p, &[], &rest(), 0.01).unwrap();
        plant.apply_impulse_in_world([f64::NAN, 0.0], [0.0, 0.0]);
        plant.apply_impulse_in_world([1.0, 0.0], [f64::INFINITY, 0.0]);
        plant.step_free();
        assert_eq!(plant.state().vel_in_world, Vec3::zeros());
    }
}
