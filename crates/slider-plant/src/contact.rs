//! The table as a physical place: free payloads as rapier bodies of their own, the table's
//! edges as fixed colliders, pick-up by contact at the Slider's docking interface, the
//! latch (a rapier fixed joint, then one rigid body) and its release, and the events they
//! produce ([`slider_core::contact`]).
//!
//! # What one physics step does (with contacts on)
//! Before rapier steps: the table's Coulomb friction acts on each free payload that has a
//! `friction_coefficient` (the centre's speed falls by `mu g dt`, the spin by
//! `mu m g r_eff dt / I`, each stopping at zero, never reversing; `r_eff` is `2 r / 3` for a
//! disk, exact for pure spin, and that of the disk of the same area for a box; the
//! coupling of spin and slide is ignored), and every body's velocity is recorded. After the
//! step, in a fixed order (latches due to lock, then pairs Slider-payload, payload-payload,
//! body-wall, then the table area):
//! - Two bodies *touch* when parry's distance between their shapes is at most
//!   [`TOUCH_M`]; a touching pair is apart again once the distance exceeds [`APART_M`]
//!   (hysteresis, so one impact is one event). Each start of touching is one event.
//! - A payload that starts touching the Slider with its surface within
//!   `capture_distance_m` of the docking point is a capture attempt. It latches if, in
//!   addition, the direction from the docking point to its centre is within
//!   `capture_angle_deg` of the interface's direction and its speed relative to the
//!   Slider's velocity field at its centre, *just before the step*, is at most
//!   `capture_speed_mps`: a `capture` event, and a rapier fixed joint (contacts between
//!   the two disabled) holds it where it is. Otherwise a `capture_failed` event naming
//!   the tolerance(s) broken, and the contact solver bounces it (its restitution). One
//!   docking interface holds one payload; attempts while it is busy are plain contacts.
//! - `latch_time_s` after the capture (rounded up to whole steps; 0: in the same step) the
//!   latch locks: the payload's body is replaced by a collider on the Slider's body at
//!   the relative pose it then has (the same collider and mass properties as a scheduled
//!   payload mounted there), and the merged body gets the total linear momentum and the
//!   total angular momentum about the world origin of the two bodies just before, so the
//!   lock itself conserves both exactly. The `latch` event's impulse is the payload's
//!   momentum change from just before contact to the lock.
//! - A release ([`Plant::release`]) turns the payload back into a free body at its
//!   current pose with the Slider's velocity field there (the Slider keeps its velocity
//!   field; the momentum of both is conserved); the pair counts as touching until it is
//!   apart, so it is not captured again at once.
//! - Walls: a body starting to touch a wall is an `edge_hit` with its speed just before
//!   the step. The table area: a body whose centre of mass goes from on the table to off
//!   it is a `leave_table` with its speed (with `edges = "open"` nothing stops it).
//!
//! # Limits
//! Contacts use rapier's solver with [`crate::SOLVER_SUBSTEPS`] substeps and its default
//! contact softness and friction (0.5): fine for impacts of two bodies, not for stacks.
//! Disturbances and thrusters act on the Slider's body only. The twin does not model a
//! fall off an open edge. Walls are [`WALL_THICKNESS_M`] thick: no body crosses one in a
//! step at the scenario's speeds and steps (10 m/s x 0.1 s).

use std::collections::BTreeMap;

use rapier2d::parry::query;
use rapier2d::prelude::{
    ColliderBuilder, ColliderHandle, FixedJointBuilder, PhysicsWorld, Pose, RigidBodyBuilder,
    RigidBodyHandle, Vector,
};

use slider_core::config::ConfigError;
use slider_core::contact::{
    ContactEvent, ContactKind, DockingSpec, FreePayloadSpec, SLIDER_NAME, TableConfig, TableEdges,
};
use slider_core::disturbance::STANDARD_GRAVITY_MPS2;
use slider_core::payload::PayloadShape;

use crate::{Plant, omega_cross, payload_collider};

/// Two shapes at most this far apart (m) touch: a millimetre, a fifth of rapier's
/// allowed penetration (5 mm), so a resting contact always counts and a gap one can see
/// does not.
pub const TOUCH_M: f64 = 1e-3;
/// A touching pair is apart again beyond this distance (m): rapier's allowed penetration.
pub const APART_M: f64 = 5e-3;
/// Thickness of each wall collider (m).
pub const WALL_THICKNESS_M: f64 = 1.0;
/// The wall names in `events.csv`, world frame (X east, Y north).
pub const WALL_NAMES: [&str; 4] = ["edge_east", "edge_west", "edge_north", "edge_south"];

/// Where a free payload is.
#[derive(Debug, Clone, Copy)]
enum FreeState {
    /// A body of its own on the table.
    Free {
        body: RigidBodyHandle,
        collider: ColliderHandle,
    },
    /// Captured: held by a fixed joint, locked at `lock_step`.
    Capturing {
        body: RigidBodyHandle,
        collider: ColliderHandle,
        lock_step: u64,
        /// Its centre's velocity just before the contact (m/s, world).
        v_before: Vector,
    },
    /// Part of the Slider's body.
    Latched { collider: ColliderHandle },
}

/// One free payload.
#[derive(Debug, Clone)]
struct FreeBody {
    spec: FreePayloadSpec,
    state: FreeState,
}

/// A body's velocity and centre of mass just before a step.
#[derive(Debug, Clone, Copy)]
struct Pre {
    com: Vector,
    v: Vector,
    omega: f64,
}

/// Free payloads, walls, the docking interface, the touching pairs and the events.
pub(crate) struct ContactWorld {
    table: Option<TableConfig>,
    walls: Vec<ColliderHandle>,
    docking: Option<DockingSpec>,
    free: Vec<FreeBody>,
    /// Touching now, per pair of names.
    touching: BTreeMap<(String, String), bool>,
    /// Centre of mass off the table, per body name.
    off_table: BTreeMap<String, bool>,
    /// Before the step: the Slider's, then each free body's (None when latched).
    pre_slider: Option<Pre>,
    pre_free: Vec<Option<Pre>>,
    events: Vec<ContactEvent>,
}

/// The pose and state of one free payload now, for drawing.
#[derive(Debug, Clone, PartialEq)]
pub struct FreePayloadPose {
    /// Its name.
    pub name: String,
    /// `[x m, y m, theta rad]` of its centre, world frame.
    pub pose_in_world: [f64; 3],
    /// Held by the docking interface (capturing or latched).
    pub docked: bool,
}

fn free_body_builder(pose: Pose, v: Vector, omega: f64) -> RigidBodyBuilder {
    RigidBodyBuilder::dynamic()
        .pose(pose)
        .linvel(v)
        .angvel(omega)
        .linear_damping(0.0)
        .angular_damping(0.0)
        .gravity_scale(0.0)
        .can_sleep(false)
        .ccd_enabled(false)
        .allow_fast_rotation(true)
}

fn free_collider(p: &FreePayloadSpec) -> ColliderBuilder {
    payload_collider(&p.shape, p.mass_kg, Pose::IDENTITY).restitution(p.restitution)
}

/// World pose of a collider (its parent's pose times its relative pose, or its own).
fn collider_pose(world: &PhysicsWorld, h: ColliderHandle) -> Pose {
    let c = &world.colliders[h];
    match (c.parent(), c.position_wrt_parent()) {
        (Some(b), Some(rel)) => *world.bodies[b].position() * *rel,
        _ => *c.position(),
    }
}

fn distance(world: &PhysicsWorld, a: ColliderHandle, b: ColliderHandle) -> f64 {
    let (pa, pb) = (collider_pose(world, a), collider_pose(world, b));
    query::distance(
        &pa,
        world.colliders[a].shape(),
        &pb,
        world.colliders[b].shape(),
    )
    .map(|d| d.distance)
    // Every pair here is of cuboids and balls, which parry supports.
    .expect("parry measures cuboids and balls")
}

/// Effective friction radius (m) of a uniform shape in pure spin on the table.
fn friction_radius_m(shape: &PayloadShape) -> f64 {
    match shape {
        PayloadShape::Disk { radius_m } => 2.0 * radius_m / 3.0,
        PayloadShape::Box { size_m: [a, b] } => 2.0 * (a * b / std::f64::consts::PI).sqrt() / 3.0,
    }
}

fn pair_key(a: &str, b: &str) -> (String, String) {
    (a.to_string(), b.to_string())
}

impl Plant {
    /// Puts the table, the free payloads and the docking interface into the world (a
    /// plant without them has no contacts at all, exactly as before). Errors name the
    /// key and value (`table.size_m[0]`, `free_payloads[1].mass_kg`,
    /// `docking.capture_speed_mps`).
    pub fn with_contacts(
        mut self,
        table: Option<&TableConfig>,
        free: &[FreePayloadSpec],
        docking: Option<&DockingSpec>,
    ) -> Result<Self, ConfigError> {
        if let Some(t) = table {
            t.validate()?;
        }
        for (k, p) in free.iter().enumerate() {
            p.validate(k)?;
        }
        if let Some(d) = docking {
            d.validate()?;
        }
        let mut walls = Vec::new();
        if let Some(t) = table.filter(|t| t.edges == TableEdges::Walls) {
            let [a, b] = t.size_m.map(|s| s / 2.0);
            let h = WALL_THICKNESS_M / 2.0;
            // east, west, north, south; the east and west walls cover the corners.
            for (cx, cy, hx, hy) in [
                (a + h, 0.0, h, b + WALL_THICKNESS_M),
                (-a - h, 0.0, h, b + WALL_THICKNESS_M),
                (0.0, b + h, a, h),
                (0.0, -b - h, a, h),
            ] {
                let c = ColliderBuilder::cuboid(hx, hy)
                    .position(Pose::new(Vector::new(cx, cy), 0.0))
                    .restitution(t.restitution)
                    .build();
                walls.push(self.world.insert_collider(c, None));
            }
        }
        let mut bodies = Vec::new();
        for p in free {
            let [x, y, th] = p.pose;
            let [vx, vy, om] = p.velocity;
            let (body, collider) = self.world.insert(
                free_body_builder(Pose::new(Vector::new(x, y), th), Vector::new(vx, vy), om)
                    .build(),
                free_collider(p).build(),
            );
            bodies.push(FreeBody {
                spec: p.clone(),
                state: FreeState::Free { body, collider },
            });
        }
        let mut cw = ContactWorld {
            table: table.cloned(),
            walls,
            docking: docking.cloned(),
            pre_free: vec![None; bodies.len()],
            free: bodies,
            touching: BTreeMap::new(),
            off_table: BTreeMap::new(),
            pre_slider: None,
            events: Vec::new(),
        };
        // Who is off the table and who touches whom at t = 0 (no events for those).
        let world = &self.world;
        if let Some(t) = &cw.table {
            let c = world.bodies[self.body].center_of_mass();
            cw.off_table
                .insert(SLIDER_NAME.into(), !t.contains([c.x, c.y]));
            for f in &cw.free {
                if let FreeState::Free { body, .. } = f.state {
                    let c = world.bodies[body].center_of_mass();
                    cw.off_table
                        .insert(f.spec.name.clone(), !t.contains([c.x, c.y]));
                }
            }
        }
        for (a, b, ca, cb) in self.pairs(&cw) {
            let d = self.min_distance(&ca, &cb);
            cw.touching.insert(pair_key(&a, &b), d <= TOUCH_M);
        }
        self.contacts = Some(Box::new(cw));
        Ok(self)
    }

    /// The events since the last call, in the order they happened.
    pub fn take_contact_events(&mut self) -> Vec<ContactEvent> {
        self.contacts
            .as_mut()
            .map(|c| std::mem::take(&mut c.events))
            .unwrap_or_default()
    }

    /// The free payloads now: pose and whether docked (empty without contacts).
    pub fn free_payload_poses(&self) -> Vec<FreePayloadPose> {
        let Some(cw) = &self.contacts else {
            return Vec::new();
        };
        cw.free
            .iter()
            .map(|f| {
                let (h, docked) = match f.state {
                    FreeState::Free { collider, .. } => (collider, false),
                    FreeState::Capturing { collider, .. } => (collider, true),
                    FreeState::Latched { collider } => (collider, true),
                };
                let p = collider_pose(&self.world, h);
                let th = p.rotation.angle();
                FreePayloadPose {
                    name: f.spec.name.clone(),
                    pose_in_world: [p.translation.x, p.translation.y, th],
                    docked,
                }
            })
            .collect()
    }

    /// Total linear momentum (N s, world) and angular momentum about the world origin
    /// (N m s) of the Slider's body and every free payload's own body: `sum m v_c` and
    /// `sum I_c omega + m c x v_c`.
    pub fn momentum_in_world(&self) -> ([f64; 2], f64) {
        let mut p = Vector::ZERO;
        let mut l = 0.0;
        let mut add = |rb: &rapier2d::prelude::RigidBody| {
            let m = rb.mass();
            let i = rb.mass_properties().local_mprops.principal_inertia();
            let (c, v) = (rb.center_of_mass(), rb.linvel());
            p += m * v;
            l += i * rb.angvel() + m * c.perp_dot(v);
        };
        add(&self.world.bodies[self.body]);
        for f in self.contacts.iter().flat_map(|c| c.free.iter()) {
            if let FreeState::Free { body, .. } | FreeState::Capturing { body, .. } = f.state {
                add(&self.world.bodies[body]);
            }
        }
        ([p.x, p.y], l)
    }

    /// Names of the free payloads held by the docking interface (capturing or latched).
    pub fn docked_names(&self) -> Vec<&str> {
        self.contacts
            .iter()
            .flat_map(|c| c.free.iter())
            .filter(|f| !matches!(f.state, FreeState::Free { .. }))
            .map(|f| f.spec.name.as_str())
            .collect()
    }

    /// Opens the latch holding free payload `k` (scenario order of `[[free_payloads]]`):
    /// it becomes a free body again (module doc). `false` if it is not held (with a
    /// `release_ignored` event) or does not exist.
    pub fn release(&mut self, k: usize) -> bool {
        let Some(mut cw) = self.contacts.take() else {
            return false;
        };
        let done = self.release_in(&mut cw, k);
        self.contacts = Some(cw);
        done
    }

    fn release_in(&mut self, cw: &mut ContactWorld, k: usize) -> bool {
        let t_s = self.t_s();
        let Some(f) = cw.free.get(k) else {
            return false;
        };
        let name = f.spec.name.clone();
        let state = f.state;
        let ignored = |cw: &mut ContactWorld| {
            cw.events.push(ContactEvent {
                t_s,
                kind: ContactKind::ReleaseIgnored,
                body: name.clone(),
                other: SLIDER_NAME.into(),
                speed_mps: 0.0,
                impulse_n_s: 0.0,
                detail: "not latched".into(),
            });
            false
        };
        // A payload still closing its latch is locked first, then released.
        if let FreeState::Capturing { .. } = state {
            self.lock(cw, k);
        }
        let FreeState::Latched { collider } = cw.free[k].state else {
            return ignored(cw);
        };
        let pose = collider_pose(&self.world, collider);
        let rb = &self.world.bodies[self.body];
        let v_field = rb.velocity_at_point(pose.translation);
        let omega = rb.angvel();
        self.change_mass_with(|world, _| {
            world.remove_collider(collider);
            None
        });
        let spec = cw.free[k].spec.clone();
        let (body, collider) = self.world.insert(
            free_body_builder(pose, v_field, omega).build(),
            free_collider(&spec).build(),
        );
        cw.free[k].state = FreeState::Free { body, collider };
        cw.touching.insert(pair_key(SLIDER_NAME, &spec.name), true);
        cw.events.push(ContactEvent {
            t_s,
            kind: ContactKind::Release,
            body: spec.name,
            other: SLIDER_NAME.into(),
            speed_mps: 0.0,
            impulse_n_s: 0.0,
            detail: String::new(),
        });
        true
    }

    /// Before rapier steps: table friction on the free payloads, velocities recorded.
    pub(crate) fn contacts_before_step(&mut self) {
        let Some(mut cw) = self.contacts.take() else {
            return;
        };
        let dt = self.dt_s;
        for (k, f) in cw.free.iter().enumerate() {
            let body = match f.state {
                FreeState::Free { body, .. } => body,
                FreeState::Capturing { body, .. } => body,
                FreeState::Latched { .. } => {
                    cw.pre_free[k] = None;
                    continue;
                }
            };
            let mu = f.spec.friction_coefficient;
            if mu > 0.0 && matches!(f.state, FreeState::Free { .. }) {
                let rb = &mut self.world.bodies[body];
                let v = rb.linvel();
                let speed = v.length();
                if speed > 0.0 {
                    let dv = (mu * STANDARD_GRAVITY_MPS2 * dt).min(speed);
                    rb.set_linvel(v * (1.0 - dv / speed), true);
                }
                let om = rb.angvel();
                if om != 0.0 {
                    let m = f.spec.mass_kg;
                    let i = f.spec.shape.izz_own_kgm2(m);
                    let dom =
                        (mu * m * STANDARD_GRAVITY_MPS2 * friction_radius_m(&f.spec.shape) * dt
                            / i)
                            .min(om.abs());
                    rb.set_angvel(om - dom * om.signum(), true);
                }
            }
            let rb = &self.world.bodies[body];
            cw.pre_free[k] = Some(Pre {
                com: rb.center_of_mass(),
                v: rb.linvel(),
                omega: rb.angvel(),
            });
        }
        let rb = &self.world.bodies[self.body];
        cw.pre_slider = Some(Pre {
            com: rb.center_of_mass(),
            v: rb.linvel(),
            omega: rb.angvel(),
        });
        self.contacts = Some(cw);
    }

    /// After rapier stepped: locks due, touching pairs, the table area (module doc).
    pub(crate) fn contacts_after_step(&mut self) {
        let Some(mut cw) = self.contacts.take() else {
            return;
        };
        let step = self.n_steps;
        for k in 0..cw.free.len() {
            if let FreeState::Capturing { lock_step, .. } = cw.free[k].state
                && lock_step <= step
            {
                self.lock(&mut cw, k);
            }
        }
        for (a, b, ca, cb) in self.pairs(&cw) {
            // A lock earlier in this loop may have removed a payload's own collider.
            if ca
                .iter()
                .chain(&cb)
                .any(|h| self.world.colliders.get(*h).is_none())
            {
                continue;
            }
            let d = self.min_distance(&ca, &cb);
            let key = pair_key(&a, &b);
            let was = cw.touching.get(&key).copied().unwrap_or(false);
            let now = if was { d <= APART_M } else { d <= TOUCH_M };
            cw.touching.insert(key, now);
            if now && !was {
                self.on_touch(&mut cw, &a, &b);
            }
        }
        if let Some(t) = cw.table.clone() {
            let t_s = self.t_s();
            let mut bodies = vec![(SLIDER_NAME.to_string(), self.body)];
            for f in &cw.free {
                match f.state {
                    FreeState::Free { body, .. } | FreeState::Capturing { body, .. } => {
                        bodies.push((f.spec.name.clone(), body))
                    }
                    FreeState::Latched { .. } => {}
                }
            }
            for (name, body) in bodies {
                let rb = &self.world.bodies[body];
                let c = rb.center_of_mass();
                let off = !t.contains([c.x, c.y]);
                let was = cw.off_table.insert(name.clone(), off).unwrap_or(false);
                if off && !was {
                    cw.events.push(ContactEvent {
                        t_s,
                        kind: ContactKind::LeaveTable,
                        body: name,
                        other: String::new(),
                        speed_mps: rb.linvel().length(),
                        impulse_n_s: 0.0,
                        detail: String::new(),
                    });
                }
            }
        }
        self.contacts = Some(cw);
    }

    /// The pairs to watch now, in a fixed order, each with the colliders of either side:
    /// Slider-payload, payload-payload, body-wall.
    #[allow(clippy::type_complexity)]
    fn pairs(
        &self,
        cw: &ContactWorld,
    ) -> Vec<(String, String, Vec<ColliderHandle>, Vec<ColliderHandle>)> {
        let slider: Vec<ColliderHandle> = self.world.bodies[self.body].colliders().to_vec();
        let mut own: Vec<(String, ColliderHandle, bool)> = Vec::new();
        for f in &cw.free {
            match f.state {
                FreeState::Free { collider, .. } => own.push((f.spec.name.clone(), collider, true)),
                FreeState::Capturing { collider, .. } => {
                    own.push((f.spec.name.clone(), collider, false))
                }
                FreeState::Latched { .. } => {}
            }
        }
        let mut out = Vec::new();
        for (n, c, free) in &own {
            // A payload in its joint touches the Slider by construction.
            if *free {
                out.push((SLIDER_NAME.to_string(), n.clone(), slider.clone(), vec![*c]));
            }
        }
        for i in 0..own.len() {
            for j in i + 1..own.len() {
                out.push((
                    own[i].0.clone(),
                    own[j].0.clone(),
                    vec![own[i].1],
                    vec![own[j].1],
                ));
            }
        }
        for (w, name) in cw.walls.iter().zip(WALL_NAMES) {
            out.push((
                SLIDER_NAME.to_string(),
                name.to_string(),
                slider.clone(),
                vec![*w],
            ));
            for (n, c, _) in &own {
                out.push((n.clone(), name.to_string(), vec![*c], vec![*w]));
            }
        }
        out
    }

    fn min_distance(&self, a: &[ColliderHandle], b: &[ColliderHandle]) -> f64 {
        let mut d = f64::INFINITY;
        for &ca in a {
            for &cb in b {
                d = d.min(distance(&self.world, ca, cb));
            }
        }
        d
    }

    /// The pre-step state of a body by name, its body handle and mass.
    fn pre_of(&self, cw: &ContactWorld, name: &str) -> Option<(Pre, RigidBodyHandle, f64)> {
        if name == SLIDER_NAME {
            let rb = &self.world.bodies[self.body];
            return cw.pre_slider.map(|p| (p, self.body, rb.mass()));
        }
        let k = cw.free.iter().position(|f| f.spec.name == name)?;
        let body = match cw.free[k].state {
            FreeState::Free { body, .. } | FreeState::Capturing { body, .. } => body,
            FreeState::Latched { .. } => return None,
        };
        cw.pre_free[k].map(|p| (p, body, cw.free[k].spec.mass_kg))
    }

    /// A pair started touching: a capture attempt, an edge hit or a contact.
    fn on_touch(&mut self, cw: &mut ContactWorld, a: &str, b: &str) {
        let t_s = self.t_s();
        let Some((pa, body_a, m_a)) = self.pre_of(cw, a) else {
            return;
        };
        let rb_a = &self.world.bodies[body_a];
        let impulse_a = m_a * (rb_a.linvel() - pa.v).length();
        let wall = WALL_NAMES.contains(&b);
        let event = |kind, speed_mps, impulse_n_s, detail: String| ContactEvent {
            t_s,
            kind,
            body: a.to_string(),
            other: b.to_string(),
            speed_mps,
            impulse_n_s,
            detail,
        };
        if wall {
            cw.events.push(event(
                ContactKind::EdgeHit,
                pa.v.length(),
                impulse_a,
                String::new(),
            ));
            return;
        }
        let Some((pb, body_b, m_b)) = self.pre_of(cw, b) else {
            return;
        };
        // b's velocity relative to a's rigid velocity field at b's centre, before the step.
        let v_rel = pb.v - (pa.v + omega_cross(pa.omega, pb.com - pa.com));
        let impulse_b = m_b * (self.world.bodies[body_b].linvel() - pb.v).length();
        if a == SLIDER_NAME
            && let Some(d) = cw.docking.clone()
            && !cw
                .free
                .iter()
                .any(|f| !matches!(f.state, FreeState::Free { .. }))
        {
            let k = cw
                .free
                .iter()
                .position(|f| f.spec.name == b)
                .expect("a payload of the pair");
            let FreeState::Free { collider, body } = cw.free[k].state else {
                return;
            };
            let slider_pose = *self.world.bodies[self.body].position();
            let dock = slider_pose.transform_point(Vector::from(d.point_in_body_m));
            let pose = collider_pose(&self.world, collider);
            let surface = self.world.colliders[collider]
                .shape()
                .distance_to_point(&pose, dock, true);
            if surface <= d.capture_distance_m {
                let dir = slider_pose
                    .rotation
                    .transform_vector(Vector::from(d.direction_in_body()));
                let to_centre = pose.translation - dock;
                let angle_deg = dir
                    .perp_dot(to_centre)
                    .atan2(dir.dot(to_centre))
                    .abs()
                    .to_degrees();
                let speed = v_rel.length();
                let mut broken = Vec::new();
                if angle_deg > d.capture_angle_deg {
                    broken.push(format!(
                        "angle {angle_deg:.3} deg > {} deg",
                        d.capture_angle_deg
                    ));
                }
                if speed > d.capture_speed_mps {
                    broken.push(format!(
                        "speed {speed:.4} m/s > {} m/s",
                        d.capture_speed_mps
                    ));
                }
                if !broken.is_empty() {
                    cw.events.push(ContactEvent {
                        body: b.to_string(),
                        other: a.to_string(),
                        ..event(
                            ContactKind::CaptureFailed,
                            speed,
                            impulse_b,
                            broken.join("; "),
                        )
                    });
                    return;
                }
                cw.events.push(ContactEvent {
                    body: b.to_string(),
                    other: a.to_string(),
                    ..event(ContactKind::Capture, speed, impulse_b, String::new())
                });
                let rel = slider_pose.inv_mul(&pose);
                let joint = FixedJointBuilder::new()
                    .local_frame1(rel)
                    .local_frame2(Pose::IDENTITY)
                    .contacts_enabled(false);
                // Removed with the payload's body when the latch locks.
                self.world.insert_impulse_joint(self.body, body, joint);
                let steps = (d.latch_time_s / self.dt_s - 1e-9).ceil().max(0.0) as u64;
                cw.free[k].state = FreeState::Capturing {
                    body,
                    collider,
                    lock_step: self.n_steps + steps,
                    v_before: pb.v,
                };
                if steps == 0 {
                    self.lock(cw, k);
                }
                return;
            }
        }
        cw.events.push(event(
            ContactKind::Contact,
            v_rel.length(),
            impulse_a,
            String::new(),
        ));
    }

    /// Locks the latch of capturing payload `k`: one rigid body, momentum kept exactly.
    fn lock(&mut self, cw: &mut ContactWorld, k: usize) {
        let FreeState::Capturing { body, v_before, .. } = cw.free[k].state else {
            return;
        };
        let spec = cw.free[k].spec.clone();
        let (p_total, l_total, rel) = {
            let s = &self.world.bodies[self.body];
            let p = &self.world.bodies[body];
            let momentum = |rb: &rapier2d::prelude::RigidBody| {
                let m = rb.mass();
                let i = rb.mass_properties().local_mprops.principal_inertia();
                let (c, v) = (rb.center_of_mass(), rb.linvel());
                (m * v, i * rb.angvel() + m * c.perp_dot(v))
            };
            let (ps, ls) = momentum(s);
            let (pp, lp) = momentum(p);
            (ps + pp, ls + lp, s.position().inv_mul(p.position()))
        };
        self.world.remove_body(body);
        let collider = self.change_mass_with(|world, slider| {
            let c = payload_collider(&spec.shape, spec.mass_kg, rel).build();
            Some(
                world
                    .colliders
                    .insert_with_parent(c, slider, &mut world.bodies),
            )
        });
        let rb = &mut self.world.bodies[self.body];
        let m = rb.mass();
        let i = rb.mass_properties().local_mprops.principal_inertia();
        let c = rb.center_of_mass();
        let v = p_total / m;
        rb.set_linvel(v, true);
        rb.set_angvel((l_total - m * c.perp_dot(v)) / i, true);
        self.update_thruster_moments();
        let rb = &self.world.bodies[self.body];
        let v_after = rb.velocity_at_point(rb.position().transform_point(rel.translation));
        cw.free[k].state = FreeState::Latched {
            collider: collider.expect("a collider was inserted"),
        };
        cw.events.push(ContactEvent {
            t_s: self.t_s(),
            kind: ContactKind::Latch,
            body: spec.name.clone(),
            other: SLIDER_NAME.into(),
            speed_mps: 0.0,
            impulse_n_s: spec.mass_kg * (v_after - v_before).length(),
            detail: String::new(),
        });
    }
}
