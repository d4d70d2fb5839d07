//! The table as a physical place: pick-up by contact, the latch, the table's edges.
//! Every expected value is computed here from the geometry and Newton's laws.

use slider_core::contact::{
    ContactEvent, ContactKind, DockingSpec, FreePayloadSpec, TableConfig, TableEdges,
};
use slider_core::payload::{InitialState, PayloadShape, PayloadSpec};
use slider_core::platform::Platform;
use slider_plant::{Plant, TOUCH_M};

const DT: f64 = 0.005;
/// Slider's unloaded mass and inertia (assets/platform/slider.toml).
const M_S: f64 = 4.528;
const I_S: f64 = 0.1092;
const M_P: f64 = 0.7;
/// The payload box's side (m).
const SIDE: f64 = 0.1;
/// The gap between the Slider's front face (x = 0.2 m from its centre) and the box at t = 0.
const GAP: f64 = 0.02;
/// The box's centre is this far to the left (+Y_B) of the docking axis (m).
const Y_OFF: f64 = 0.03;
/// The Slider starts this far north of the world origin (so its angular momentum about
/// the origin is not zero).
const Y0: f64 = 0.1;

fn dock(latch_time_s: f64) -> DockingSpec {
    DockingSpec {
        point_in_body_m: [0.2, 0.0],
        direction_deg: 0.0,
        capture_distance_m: 0.05,
        capture_angle_deg: 45.0,
        capture_speed_mps: 0.1,
        latch_time_s,
        capture_stiffness_n_per_m: None,
        capture_damping_n_s_per_m: None,
    }
}

fn free_box() -> FreePayloadSpec {
    FreePayloadSpec {
        name: "box".into(),
        mass_kg: M_P,
        shape: PayloadShape::Box {
            size_m: [SIDE, SIDE],
        },
        pose: [0.2 + GAP + SIDE / 2.0, Y0 + Y_OFF, 0.0],
        velocity: [0.0; 3],
        friction_coefficient: 0.0,
        restitution: 0.0,
    }
}

/// The Slider drifting east at `v` m/s towards the resting box, thrusters off.
fn approach(v: f64, latch_time_s: f64) -> Plant {
    let init = InitialState {
        pose: [0.0, Y0, 0.0],
        velocity: [v, 0.0, 0.0],
    };
    Plant::new(&Platform::ltu_slider(), &[], &init, DT)
        .unwrap()
        .with_contacts(None, &[free_box()], Some(&dock(latch_time_s)))
        .unwrap()
}

fn run(plant: &mut Plant, seconds: f64) -> Vec<ContactEvent> {
    let mut events = Vec::new();
    for _ in 0..(seconds / DT).round() as usize {
        plant.step_free();
        events.extend(plant.take_contact_events());
    }
    events
}

fn of(events: &[ContactEvent], kind: ContactKind) -> Vec<&ContactEvent> {
    events.iter().filter(|e| e.kind == kind).collect()
}

#[test]
fn momentum_is_conserved_through_a_capture_with_thrusters_off() {
    let v = 0.05;
    let mut plant = approach(v, 0.1);
    // Before: the Slider alone moves; p = m v, L about the origin = m (c x v) = -m y0 v.
    let (p0, l0) = plant.momentum_in_world();
    assert!((p0[0] - M_S * v).abs() < 1e-15 && p0[1] == 0.0);
    assert!((l0 + M_S * Y0 * v).abs() < 1e-15, "{l0}");
    let events = run(&mut plant, 2.0);
    assert_eq!(of(&events, ContactKind::Latch).len(), 1, "{events:?}");
    // After: one rigid body.
    let (p1, l1) = plant.momentum_in_world();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(p1[0], p0[0]) < 1e-9, "{p1:?} vs {p0:?}");
    assert!(p1[1].abs() < 1e-9 * p0[0], "{p1:?}");
    // The same from the merged body's state: M v_c and I_c omega + M c x v_c.
    let s = plant.state();
    let (o, th) = (s.pose_in_world, s.pose_in_world.z);
    let [cbx, cby] = s.com_in_body_m;
    let c = [
        o.x + th.cos() * cbx - th.sin() * cby,
        o.y + th.sin() * cbx + th.cos() * cby,
    ];
    let w = s.vel_in_world.z;
    let vc = [
        s.vel_in_world.x - w * (c[1] - o.y),
        s.vel_in_world.y + w * (c[0] - o.x),
    ];
    assert!(rel(s.mass_kg * vc[0], p0[0]) < 1e-9);
    let l_state = s.izz_com_kgm2 * w + s.mass_kg * (c[0] * vc[1] - c[1] * vc[0]);
    assert!((l_state - l1).abs() < 1e-12);
    // Angular momentum about the origin: rapier applies each contact and joint impulse
    // to both bodies with lever arms to one world point (the solver contact's point; the
    // fixed joint's two anchors coincide when it is inserted, its frame 1 being the
    // relative pose), so they cancel but for rounding (1e-16 relative per operation over
    // the ~30 steps of contact and joint) and the anchors' drift under the joint's
    // correction times the impulse it carries (~0.035 N s): 1e-9 N m s allows a drift of
    // 3e-8 m. The lock itself conserves it exactly by construction. Measured: 2.1e-12.
    let err = (l1 - l0).abs();
    eprintln!("angular momentum: before {l0}, after {l1}, error {err:e} N m s");
    assert!(err < 1e-9, "{err:e}");
    // The rotation the off-centre capture causes, and the linear momentum's share.
    assert!(w.abs() > 0.0);
}

#[test]
fn a_capture_too_fast_bounces_is_counted_and_does_not_latch() {
    let v = 0.3;
    let mut plant = approach(v, 0.1);
    let events = run(&mut plant, 1.0);
    let failed = of(&events, ContactKind::CaptureFailed);
    assert_eq!(failed.len(), 1, "{events:?}");
    assert!(failed[0].detail.contains("speed"), "{}", failed[0].detail);
    assert!(
        (failed[0].speed_mps - v).abs() < 1e-12,
        "{}",
        failed[0].speed_mps
    );
    assert!(of(&events, ContactKind::Capture).is_empty());
    assert!(plant.docked_names().is_empty());
    assert!((plant.state().mass_kg - M_S).abs() < 1e-12);
    // Perfectly inelastic normal impact of two free bodies: the box leaves at least as
    // fast as the Slider's centre goes on, and momentum is the Slider's alone before.
    let (p, _) = plant.momentum_in_world();
    assert!((p[0] - M_S * v).abs() < 1e-9 * M_S * v, "{p:?}");
    let poses = plant.free_payload_poses();
    assert!(!poses[0].docked());
}

#[test]
fn a_capture_inside_tolerance_latches_within_the_latch_time() {
    let v = 0.05;
    let latch = 0.1;
    let mut plant = approach(v, latch);
    let events = run(&mut plant, 1.0);
    let capture = of(&events, ContactKind::Capture);
    assert_eq!(capture.len(), 1, "{events:?}");
    // Touching: the gap is at most TOUCH_M, first at the end of the step after
    // (GAP - TOUCH_M) / v.
    let t_touch = (GAP - TOUCH_M) / v;
    let t = capture[0].t_s;
    assert!(
        t >= t_touch - 1e-9 && t <= t_touch + DT + 1e-9,
        "{t} vs {t_touch}"
    );
    assert!((capture[0].speed_mps - v).abs() < 1e-12);
    let lock = of(&events, ContactKind::Latch);
    assert_eq!(lock.len(), 1);
    // The latch locks latch_time_s (20 steps) after the capture.
    assert!((lock[0].t_s - (t + latch)).abs() < 1e-9, "{}", lock[0].t_s);
    assert_eq!(plant.docked_names(), vec!["box"]);
    // The impulse: the box went from rest to the common velocity.
    assert!(lock[0].impulse_n_s > 0.0 && lock[0].impulse_n_s < M_P * v);
}

#[test]
fn the_latched_mass_properties_equal_the_scheduled_attachment_at_the_same_place() {
    let mut plant = approach(0.05, 0.0);
    let events = run(&mut plant, 1.0);
    assert_eq!(of(&events, ContactKind::Latch).len(), 1, "{events:?}");
    let s = plant.state();
    let pose = &plant.free_payload_poses()[0];
    assert!(pose.docked());
    // The box's pose in the body frame.
    let (o, th) = (s.pose_in_world, s.pose_in_world.z);
    let [px, py, pth] = pose.pose_in_world;
    let (dx, dy) = (px - o.x, py - o.y);
    let r = [
        th.cos() * dx + th.sin() * dy,
        -th.sin() * dx + th.cos() * dy,
    ];
    let scheduled = PayloadSpec {
        name: "box".into(),
        mass_kg: M_P,
        shape: PayloadShape::Box {
            size_m: [SIDE, SIDE],
        },
        position_in_body_m: r,
        angle_rad: pth - th,
    };
    let rest = InitialState {
        pose: [0.0; 3],
        velocity: [0.0; 3],
    };
    let mut other = Plant::new(&Platform::ltu_slider(), &[scheduled], &rest, DT).unwrap();
    other.attach(0);
    let q = other.state();
    assert!((s.mass_kg - q.mass_kg).abs() < 1e-9);
    assert!((s.izz_com_kgm2 - q.izz_com_kgm2).abs() < 1e-9);
    for i in 0..2 {
        assert!((s.com_in_body_m[i] - q.com_in_body_m[i]).abs() < 1e-9);
    }
    // And by hand: M = m_s + m_p, c = m_p r / M, I_c = I_s + m_s |c|^2 + I_p + m_p |r - c|^2.
    let m = M_S + M_P;
    let c = [M_P * r[0] / m, M_P * r[1] / m];
    let i_p = M_P * 2.0 * SIDE * SIDE / 12.0;
    let sq = |a: f64, b: f64| a * a + b * b;
    let izz = I_S + M_S * sq(c[0], c[1]) + i_p + M_P * sq(r[0] - c[0], r[1] - c[1]);
    assert!((s.mass_kg - m).abs() < 1e-9);
    assert!(
        (s.izz_com_kgm2 - izz).abs() < 1e-9,
        "{} vs {izz}",
        s.izz_com_kgm2
    );
    assert!((s.com_in_body_m[0] - c[0]).abs() < 1e-9 && (s.com_in_body_m[1] - c[1]).abs() < 1e-9);
    // Where it latched: against the front face, its centre Y_OFF to the left.
    assert!((r[0] - (0.2 + SIDE / 2.0)).abs() < 6e-3, "{r:?}");
}

#[test]
fn a_release_frees_the_payload_with_the_sliders_velocity_there() {
    let mut plant = approach(0.05, 0.0);
    run(&mut plant, 1.0);
    let (p0, l0) = plant.momentum_in_world();
    let m0 = plant.state().mass_kg;
    assert!(plant.release(0));
    assert!(!plant.release(0));
    let events = plant.take_contact_events();
    assert_eq!(events[0].kind, ContactKind::Release);
    assert_eq!(events[1].kind, ContactKind::ReleaseIgnored);
    let (p1, l1) = plant.momentum_in_world();
    assert!((p1[0] - p0[0]).abs() < 1e-12 && (p1[1] - p0[1]).abs() < 1e-12);
    assert!((l1 - l0).abs() < 1e-12, "{l0} {l1}");
    assert!((plant.state().mass_kg - (m0 - M_P)).abs() < 1e-12);
    assert!(plant.docked_names().is_empty());
    // No capture again while they still touch.
    let events = run(&mut plant, 0.2);
    assert!(of(&events, ContactKind::Capture).is_empty(), "{events:?}");
}

fn drifting(x0: f64, v: f64, edges: TableEdges) -> Plant {
    let init = InitialState {
        pose: [x0, 0.0, 0.0],
        velocity: [v, 0.0, 0.0],
    };
    let table = TableConfig {
        size_m: [2.0, 3.0],
        edges,
        restitution: 0.0,
    };
    Plant::new(&Platform::ltu_slider(), &[], &init, DT)
        .unwrap()
        .with_contacts(Some(&table), &[], None)
        .unwrap()
}

#[test]
fn leaving_the_table_is_detected_at_the_step_the_centre_crosses_the_edge() {
    let (x0, v) = (0.0123, 0.2);
    let mut plant = drifting(x0, v, TableEdges::Open);
    let events = run(&mut plant, 6.0);
    let left = of(&events, ContactKind::LeaveTable);
    assert_eq!(left.len(), 1, "{events:?}");
    // The centre reaches x = 1 m at (1 - x0) / v = 4.9385 s; detected at the end of the
    // first step past it.
    let t_cross = (1.0 - x0) / v;
    let t = left[0].t_s;
    assert!(t > t_cross && t <= t_cross + DT + 1e-12, "{t} vs {t_cross}");
    assert!((left[0].speed_mps - v).abs() < 1e-12);
    assert_eq!(left[0].body, "slider");
}

#[test]
fn hitting_a_wall_is_detected_when_the_footprint_reaches_it() {
    let (x0, v) = (0.0123, 0.2);
    let mut plant = drifting(x0, v, TableEdges::Walls);
    let events = run(&mut plant, 6.0);
    let hits = of(&events, ContactKind::EdgeHit);
    assert_eq!(hits.len(), 1, "{events:?}");
    // The front face (0.2 m ahead of the centre) is within TOUCH_M of the east wall at
    // x = 1 m from (1 - 0.2 - x0 - TOUCH_M) / v on.
    let t_touch = (0.8 - x0 - TOUCH_M) / v;
    let t = hits[0].t_s;
    assert!(
        t >= t_touch - 1e-9 && t <= t_touch + DT + 1e-9,
        "{t} vs {t_touch}"
    );
    assert_eq!(hits[0].other, "edge_east");
    assert!((hits[0].speed_mps - v).abs() < 1e-12);
    // Perfectly inelastic wall: the Slider stops and stays on the table.
    assert!(
        plant.state().vel_in_world.x.abs() < 1e-3,
        "{}",
        plant.state().vel_in_world.x
    );
    assert!(of(&events, ContactKind::LeaveTable).is_empty());
}

#[test]
fn table_friction_stops_a_sliding_payload_at_the_coulomb_distance() {
    let mut p = free_box();
    p.pose = [1.0, 1.0, 0.0];
    p.velocity = [0.3, 0.0, 0.0];
    p.friction_coefficient = 0.1;
    let rest = InitialState {
        pose: [0.0; 3],
        velocity: [0.0; 3],
    };
    let mut plant = Plant::new(&Platform::ltu_slider(), &[], &rest, DT)
        .unwrap()
        .with_contacts(None, &[p], None)
        .unwrap();
    run(&mut plant, 2.0);
    // Uniform deceleration mu g: stops after v / (mu g) = 0.306 s, having gone
    // v^2 / (2 mu g) = 45.9 mm (plus the scheme's half step of travel, v dt / 2).
    let a = 0.1 * 9.80665;
    let d = 0.3 * 0.3 / (2.0 * a);
    let x = plant.free_payload_poses()[0].pose_in_world[0];
    assert!(((x - 1.0) - d).abs() < 0.3 * DT, "{} vs {d}", x - 1.0);
}

/// The largest momentum change of the box in one step over `seconds` (N s), from its
/// positions alone: `m |x(n+1) - 2 x(n) + x(n-1)| / dt`.
fn peak_step_impulse(plant: &mut Plant, seconds: f64) -> (f64, Vec<ContactEvent>) {
    let mut events = Vec::new();
    let mut xs: Vec<[f64; 2]> = Vec::new();
    for _ in 0..(seconds / DT).round() as usize {
        let p = plant.free_payload_poses()[0].pose_in_world;
        xs.push([p[0], p[1]]);
        plant.step_free();
        events.extend(plant.take_contact_events());
    }
    let peak = xs
        .windows(3)
        .map(|w| {
            let a = [
                w[2][0] - 2.0 * w[1][0] + w[0][0],
                w[2][1] - 2.0 * w[1][1] + w[0][1],
            ];
            M_P * a[0].hypot(a[1]) / DT
        })
        .fold(0.0, f64::max);
    (peak, events)
}

#[test]
fn a_compliant_capture_spreads_the_impulse_and_conserves_linear_momentum() {
    let v = 0.05;
    let rigid_peak = peak_step_impulse(&mut approach(v, 0.5), 2.0).0;
    // 50 N/m and 5 N s/m on the 0.61 kg reduced mass: 9 rad/s, damping ratio 0.45.
    let compliant = DockingSpec {
        capture_stiffness_n_per_m: Some(50.0),
        capture_damping_n_s_per_m: Some(5.0),
        ..dock(0.5)
    };
    let init = InitialState {
        pose: [0.0, Y0, 0.0],
        velocity: [v, 0.0, 0.0],
    };
    let mut plant = Plant::new(&Platform::ltu_slider(), &[], &init, DT)
        .unwrap()
        .with_contacts(None, &[free_box()], Some(&compliant))
        .unwrap();
    let (p0, l0) = plant.momentum_in_world();
    let (peak, events) = peak_step_impulse(&mut plant, 2.0);
    assert_eq!(of(&events, ContactKind::Capture).len(), 1, "{events:?}");
    assert_eq!(of(&events, ContactKind::Latch).len(), 1, "{events:?}");
    // The whole momentum exchange, m_p times the box's change of velocity to the common
    // one (4.528 / 5.228 of 0.05 m/s: 0.030 N s), in one step when rigid.
    let exchange = M_P * v * M_S / (M_S + M_P);
    eprintln!(
        "peak impulse in one step: rigid {rigid_peak:e}, compliant {peak:e} N s; exchange {exchange:e}"
    );
    assert!(rigid_peak > 0.5 * exchange, "{rigid_peak:e}");
    assert!(peak < 0.2 * rigid_peak, "{peak:e} vs {rigid_peak:e}");
    let (p1, l1) = plant.momentum_in_world();
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(p1[0], p0[0]) < 1e-9, "{p1:?} vs {p0:?}");
    assert!(p1[1].abs() < 1e-9 * p0[0], "{p1:?}");
    // Angular momentum about the origin, to the rigid capture's tolerance (its test
    // above): the spring's equal and opposite impulses act at the two anchors, which
    // separate by the spring's stretch (millimetres), and the locked rotation's couple
    // takes up the difference, so it is conserved but for rounding. Measured: 5.3e-11.
    let err = (l1 - l0).abs();
    eprintln!("angular momentum: before {l0}, after {l1}, error {err:e} N m s");
    assert!(err < 1e-9, "{err:e}");
}
