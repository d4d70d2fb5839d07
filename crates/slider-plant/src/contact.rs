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
//!   the two disabled) holds it where it is; with a compliant capture
//!   ([`DockingSpec::compliance`]) a joint with rotation locked and a spring-damper
//!   (rapier's force-based position motor) on each axis pulling it back to that place. Otherwise a `capture_failed` event naming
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

use rapier2d::parry::query;
use rapier2d::prelude::{
    ColliderBuilder, ColliderHandle, FixedJointBuilder, GenericJointBuilder, JointAxesMask,
    JointAxis, MotorModel, PhysicsWorld, Pose, RigidBodyBuilder, RigidBodyHandle, Vector,
};

use slider_core::config::ConfigError;
use slider_core::contact::{
    ContactEvent, ContactKind, DockState, DockingSpec, FreePayloadPose, FreePayloadSpec,
    SLIDER_NAME, TableConfig, TableEdges,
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

/// One side of a watched pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Who {
    /// The Slider's body (every collider on it).
    Slider,
    /// Free payload `k` (its own collider).
    Free(usize),
    /// Wall `k` of [`WALL_NAMES`].
    Wall(usize),
}

impl Who {
    /// Dense index: the Slider 0, free payloads 1..=n, then the walls.
    fn id(self, n_free: usize) -> usize {
        match self {
            Who::Slider => 0,
            Who::Free(k) => 1 + k,
            Who::Wall(k) => 1 + n_free + k,
        }
    }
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
    /// Touching now, per pair of bodies: `touching[a * n_ids + b]` ([`Who::id`]).
    touching: Vec<bool>,
    /// Centre of mass off the table, per body: the Slider, then each free payload.
    off_table: Vec<bool>,
    /// The pairs to watch this step (a buffer kept to spare an allocation per step).
    pairs: Vec<(Who, Who)>,
    /// The Slider's colliders when the pairs were collected.
    slider_colliders: Vec<ColliderHandle>,
    /// Before the step: the Slider's, then each free body's (None when latched).
    pre_slider: Option<Pre>,
    pre_free: Vec<Option<Pre>>,
    events: Vec<ContactEvent>,
}

impl ContactWorld {
    /// Index of the pair `(a, b)` in `touching`.
    fn pair_index(&self, a: Who, b: Who) -> usize {
        let (n_free, n_ids) = (self.free.len(), 1 + self.free.len() + WALL_NAMES.len());
        a.id(n_free) * n_ids + b.id(n_free)
    }

    /// The name of a body in `events.csv`.
    fn name(&self, w: Who) -> &str {
        match w {
            Who::Slider => SLIDER_NAME,
            Who::Free(k) => &self.free[k].spec.name,
            Who::Wall(k) => WALL_NAMES[k],
        }
    }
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

/// Effective friction radius (m) of a uniform shape in pure spin on the table.
fn friction_radius_m(shape: &PayloadShape) -> f64 {
    match shape {
        PayloadShape::Disk { radius_m } => 2.0 * radius_m / 3.0,
        PayloadShape::Box { size_m: [a, b] } => 2.0 * (a * b / std::f64::consts::PI).sqrt() / 3.0,
    }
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
        let n_free = bodies.len();
        let n_ids = 1 + n_free + WALL_NAMES.len();
        let mut cw = ContactWorld {
            table: table.cloned(),
            walls,
            docking: docking.cloned(),
            pre_free: vec![None; bodies.len()],
            free: bodies,
            touching: vec![false; n_ids * n_ids],
            off_table: vec![false; 1 + n_free],
            pairs: Vec::new(),
            slider_colliders: Vec::new(),
            pre_slider: None,
            events: Vec::new(),
        };
        // Who is off the table and who touches whom at t = 0 (no events for those).
        let world = &self.world;
        if let Some(t) = &cw.table {
            let c = world.bodies[self.body].center_of_mass();
            cw.off_table[0] = !t.contains([c.x, c.y]);
            for (k, f) in cw.free.iter().enumerate() {
                if let FreeState::Free { body, .. } = f.state {
                    let c = world.bodies[body].center_of_mass();
                    cw.off_table[1 + k] = !t.contains([c.x, c.y]);
                }
            }
        }
        self.collect_pairs(&mut cw);
        for i in 0..cw.pairs.len() {
            let (a, b) = cw.pairs[i];
            let touching = self.within(&cw, a, b, TOUCH_M);
            let key = cw.pair_index(a, b);
            cw.touching[key] = touching;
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

    /// The free payloads now, in `[[free_payloads]]` order: pose and state (empty without
    /// contacts).
    pub fn free_payload_poses(&self) -> Vec<FreePayloadPose> {
        let Some(cw) = &self.contacts else {
            return Vec::new();
        };
        cw.free
            .iter()
            .map(|f| {
                let (h, state) = match f.state {
                    FreeState::Free { collider, .. } => (collider, DockState::Free),
                    FreeState::Capturing { collider, .. } => (collider, DockState::Capturing),
                    FreeState::Latched { collider } => (collider, DockState::Latched),
                };
                let p = collider_pose(&self.world, h);
                let th = p.rotation.angle();
                FreePayloadPose {
                    name: f.spec.name.clone(),
                    pose_in_world: [p.translation.x, p.translation.y, th],
                    state,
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

    /// An external impulse (N s, world) at a world point (m) on free payload `k` (a push
    /// by hand): on its own body when it is free or in the latch's joint, on the
    /// Slider's body (which then holds it) when latched. `false` if there is no such
    /// payload or a value is not finite.
    pub fn push_free_payload(
        &mut self,
        k: usize,
        impulse_n_s: [f64; 2],
        point_in_world_m: [f64; 2],
    ) -> bool {
        if impulse_n_s
            .iter()
            .chain(&point_in_world_m)
            .any(|v| !v.is_finite())
        {
            return false;
        }
        let Some(f) = self.contacts.as_ref().and_then(|c| c.free.get(k)) else {
            return false;
        };
        match f.state {
            FreeState::Free { body, .. } | FreeState::Capturing { body, .. } => {
                self.world.bodies[body].apply_impulse_at_point(
                    Vector::from(impulse_n_s),
                    Vector::from(point_in_world_m),
                    true,
                );
            }
            FreeState::Latched { .. } => self.apply_impulse_in_world(impulse_n_s, point_in_world_m),
        }
        true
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
        let key = cw.pair_index(Who::Slider, Who::Free(k));
        cw.touching[key] = true;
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
        self.collect_pairs(&mut cw);
        for i in 0..cw.pairs.len() {
            let (a, b) = cw.pairs[i];
            // A lock earlier in this loop may have removed a payload's own collider.
            if [a, b].iter().any(|w| {
                matches!(*w, Who::Free(k) if !matches!(cw.free[k].state, FreeState::Free { .. } | FreeState::Capturing { .. }))
            }) {
                continue;
            }
            let key = cw.pair_index(a, b);
            let was = cw.touching[key];
            let now = self.within(&cw, a, b, if was { APART_M } else { TOUCH_M });
            cw.touching[key] = now;
            if now && !was {
                let (na, nb) = (cw.name(a).to_string(), cw.name(b).to_string());
                self.on_touch(&mut cw, &na, &nb);
            }
        }
        if let Some(t) = &cw.table {
            let t_s = self.t_s();
            for id in 0..=cw.free.len() {
                let body = match id {
                    0 => self.body,
                    _ => match cw.free[id - 1].state {
                        FreeState::Free { body, .. } | FreeState::Capturing { body, .. } => body,
                        FreeState::Latched { .. } => continue,
                    },
                };
                let rb = &self.world.bodies[body];
                let c = rb.center_of_mass();
                let off = !t.contains([c.x, c.y]);
                let was = std::mem::replace(&mut cw.off_table[id], off);
                if off && !was {
                    let name = match id {
                        0 => SLIDER_NAME.to_string(),
                        _ => cw.free[id - 1].spec.name.clone(),
                    };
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

    /// The pairs to watch now into `cw.pairs`, in a fixed order: Slider-payload (free
    /// ones: a payload in its joint touches the Slider by construction), payload-payload,
    /// then per wall the Slider and each payload not latched.
    fn collect_pairs(&self, cw: &mut ContactWorld) {
        let mut pairs = std::mem::take(&mut cw.pairs);
        pairs.clear();
        let own = |k: &usize| !matches!(cw.free[*k].state, FreeState::Latched { .. });
        let n = cw.free.len();
        for k in (0..n).filter(own) {
            if matches!(cw.free[k].state, FreeState::Free { .. }) {
                pairs.push((Who::Slider, Who::Free(k)));
            }
        }
        for i in (0..n).filter(own) {
            for j in (i + 1..n).filter(own) {
                pairs.push((Who::Free(i), Who::Free(j)));
            }
        }
        for w in 0..cw.walls.len() {
            pairs.push((Who::Slider, Who::Wall(w)));
            for k in (0..n).filter(own) {
                pairs.push((Who::Free(k), Who::Wall(w)));
            }
        }
        cw.pairs = pairs;
        cw.slider_colliders.clear();
        let slider = self.world.bodies[self.body].colliders();
        cw.slider_colliders.extend_from_slice(slider);
    }

    /// The colliders of one side of a pair: the Slider's as they were when the pairs
    /// were collected, a payload's own, a wall.
    fn side(cw: &ContactWorld, w: Who) -> &[ColliderHandle] {
        match w {
            Who::Slider => &cw.slider_colliders,
            Who::Free(k) => match &cw.free[k].state {
                FreeState::Free { collider, .. }
                | FreeState::Capturing { collider, .. }
                | FreeState::Latched { collider } => std::slice::from_ref(collider),
            },
            Who::Wall(k) => std::slice::from_ref(&cw.walls[k]),
        }
    }

    /// Whether the shapes of `a` and `b` are at most `limit_m` apart (parry's distance
    /// between the closest pair of their colliders). A pair of colliders whose bounding
    /// boxes are farther apart than that is not measured: the boxes hold the shapes, so
    /// the answer is the same.
    fn within(&self, cw: &ContactWorld, a: Who, b: Who, limit_m: f64) -> bool {
        // Boxes widened by far more than their rounding error.
        let margin = limit_m + 1e-9;
        let mut d = f64::INFINITY;
        for &x in Self::side(cw, a) {
            let (px, sx) = (
                collider_pose(&self.world, x),
                self.world.colliders[x].shape(),
            );
            let bx = sx.compute_aabb(&px);
            for &y in Self::side(cw, b) {
                let (py, sy) = (
                    collider_pose(&self.world, y),
                    self.world.colliders[y].shape(),
                );
                let by = sy.compute_aabb(&py);
                let gap_x = (bx.mins.x - by.maxs.x).max(by.mins.x - bx.maxs.x);
                let gap_y = (bx.mins.y - by.maxs.y).max(by.mins.y - bx.maxs.y);
                if gap_x > margin || gap_y > margin {
                    continue;
                }
                let dxy = query::distance(&px, sx, &py, sy)
                    .map(|d| d.distance)
                    // Every pair here is of cuboids and balls, which parry supports.
                    .expect("parry measures cuboids and balls");
                d = d.min(dxy);
            }
        }
        d <= limit_m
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
                // Removed with the payload's body when the latch locks.
                match d.compliance() {
                    None => {
                        let joint = FixedJointBuilder::new()
                            .local_frame1(rel)
                            .local_frame2(Pose::IDENTITY)
                            .contacts_enabled(false);
                        self.world.insert_impulse_joint(self.body, body, joint);
                    }
                    Some((k, c)) => {
                        // Rotation locked; each axis a spring-damper (absolute forces:
                        // rapier's force-based motor model) to the captured place.
                        let mut joint = GenericJointBuilder::new(JointAxesMask::ANG_X)
                            .local_frame1(rel)
                            .local_frame2(Pose::IDENTITY)
                            .contacts_enabled(false);
                        for axis in [JointAxis::LinX, JointAxis::LinY] {
                            joint = joint
                                .motor_model(axis, MotorModel::ForceBased)
                                .motor_position(axis, 0.0, k, c);
                        }
                        self.world.insert_impulse_joint(self.body, body, joint);
                    }
                }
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
