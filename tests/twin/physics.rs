//! The plant against hand-computed rigid-body physics.
//!
//! Every expected value here comes from the platform numbers of docs/platform.md (4.528 kg,
//! 0.1092 kg m^2, 0.7 N thrusters at a 0.14 m arm) and Newton-Euler, never from the
//! plant's own output. Where a value depends on the discrete integrator the test states
//! which one (module doc of `slider_twin::plant`):
//!
//! ```text
//! v_{k+1} = v_k + J_k / m,  omega_{k+1} = omega_k + L_k / I_c,       (impulse first)
//! c_{k+1} = c_k + v_{k+1} dt,  theta_{k+1} = theta_k + n atan(omega_{k+1} dt / n)
//! ```
//!
//! with the thrust direction taken at `theta_k`, the heading at the start of the step.

use slider_twin::msg::{N_THRUSTERS, PlantState, ValveState};
use slider_twin::plant::{InitialState, PayloadShape, PayloadSpec, Plant, SOLVER_SUBSTEPS};
use slider_twin::platform::Platform;

/// Unloaded mass (kg), docs/platform.md.
const M0: f64 = 4.528;
/// Unloaded Izz about the body origin (kg m^2), docs/platform.md.
const I0: f64 = 0.1092;
/// Thrust of one thruster (N).
const F: f64 = 0.7;
/// Moment arm of every thruster (m): 0.098 N m per thruster.
const ARM: f64 = 0.14;
/// Physics step (s).
const DT: f64 = 0.01;

/// Valves with the thrusters named by their labels T1..T8 (1-based) open.
fn open(thrusters: &[usize]) -> ValveState {
    let mut v = [false; N_THRUSTERS];
    for &t in thrusters {
        v[t - 1] = true;
    }
    v
}

fn plant(payloads: &[PayloadSpec], pose: [f64; 3], velocity: [f64; 3], dt: f64) -> Plant {
    Plant::new(
        &Platform::ltu_slider(),
        payloads,
        &InitialState { pose, velocity },
        dt,
    )
    .unwrap()
}

fn rotate(theta: f64, v: [f64; 2]) -> [f64; 2] {
    let (s, c) = theta.sin_cos();
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// rapier's heading update for one step at the post-impulse rate `omega`.
fn heading_step(theta: f64, omega: f64, dt: f64) -> f64 {
    let n = SOLVER_SUBSTEPS as f64;
    theta + n * (omega * dt / n).atan()
}

/// 0.7 kg box (0.2 m x 0.1 m) mounted 0.12 m to the left of the body origin (off the
/// Z_B axis, as payload 1 of the paper).
fn box_payload() -> PayloadSpec {
    PayloadSpec {
        name: "box".into(),
        mass_kg: 0.7,
        shape: PayloadShape::Box { size_m: [0.2, 0.1] },
        position_in_body_m: [0.0, 0.12],
        angle_rad: 0.3,
    }
}

/// 5 kg disk of radius 0.15 m on the Z_B axis (payload 2 of the paper).
fn disk_payload() -> PayloadSpec {
    PayloadSpec {
        name: "disk".into(),
        mass_kg: 5.0,
        shape: PayloadShape::Disk { radius_m: 0.15 },
        position_in_body_m: [0.0, 0.0],
        angle_rad: 0.0,
    }
}

/// Hand-computed mass properties of the box on the unloaded Slider:
/// `(M, c_y, I about the combined centre of mass)`.
fn box_on_slider() -> (f64, f64, f64) {
    let m = M0 + 0.7;
    let cy = 0.7 * 0.12 / m;
    let i_box_own = 0.7 * (0.2f64.powi(2) + 0.1f64.powi(2)) / 12.0;
    let i = I0 + M0 * cy * cy + i_box_own + 0.7 * (0.12 - cy).powi(2);
    (m, cy, i)
}

/// World position and velocity of the centre of mass, from the reported origin state and
/// a centre of mass `c_b` in the body frame given by the test.
fn com_of(s: &PlantState, c_b: [f64; 2]) -> ([f64; 2], [f64; 2]) {
    let theta = s.pose_in_world[2];
    let r = rotate(theta, c_b);
    let omega = s.vel_in_world[2];
    let c = [s.pose_in_world[0] + r[0], s.pose_in_world[1] + r[1]];
    // v_c = v_o + omega x (c - o)
    let v = [
        s.vel_in_world[0] - omega * r[1],
        s.vel_in_world[1] + omega * r[0],
    ];
    (c, v)
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol,
        "{what}: {a} vs {b} (diff {:e}, tol {tol:e})",
        a - b
    );
}

#[test]
fn pure_force_pair_t3_t5_gives_f_t_over_m_and_no_rotation() {
    // T3 + T5 both push +X_B at y = -0.14 and +0.14: 1.4 N, torques cancel.
    // Heading 0.5 rad, so the push must come out along (cos 0.5, sin 0.5) in the world.
    let theta0 = 0.5;
    let mut p = plant(&[], [1.0, -2.0, theta0], [0.0; 3], DT);
    let n = 100; // t = 1 s
    for _ in 0..n {
        let delivered = p.step(&open(&[3, 5]));
        assert_eq!(delivered, [0.0, 0.0, F, 0.0, F, 0.0, 0.0, 0.0]);
    }
    let s = p.state();
    let t = n as f64 * DT;
    let a = 2.0 * F / M0;
    let dir = rotate(theta0, [1.0, 0.0]);
    close(s.vel_in_world[0], a * t * dir[0], 1e-12, "vx = F t / m");
    close(s.vel_in_world[1], a * t * dir[1], 1e-12, "vy = F t / m");
    assert_eq!(s.vel_in_world[2], 0.0, "no rotation rate");
    close(s.pose_in_world[2], theta0, 1e-12, "heading unchanged");
    // Impulse first, then position: x_N = a dt^2 N (N + 1) / 2 exactly ...
    let d_discrete = a * DT * DT * (n * (n + 1)) as f64 / 2.0;
    close(
        s.pose_in_world[0],
        1.0 + d_discrete * dir[0],
        1e-12,
        "x discrete",
    );
    close(
        s.pose_in_world[1],
        -2.0 + d_discrete * dir[1],
        1e-12,
        "y discrete",
    );
    // ... which leads the continuous a t^2 / 2 by a t dt / 2 (the scheme's O(dt) error).
    let d_exact = 0.5 * a * t * t;
    close(d_discrete - d_exact, 0.5 * a * t * DT, 1e-12, "O(dt) lead");
    close(s.t_s, t, 1e-12, "time");
}

#[test]
fn single_thruster_t2_accelerates_and_spins_by_tau_over_i() {
    // T2 at (0.14, -0.14) pushes +Y_B: 0.7 N and tau = 0.14 * 0.7 = 0.098 N m.
    let mut p = plant(&[], [0.0; 3], [0.0; 3], DT);
    let n = 50; // t = 0.5 s
    // Discrete prediction: impulse along the heading at the step start.
    let (mut theta, mut omega, mut v, mut x) = (0.0f64, 0.0f64, [0.0f64; 2], [0.0f64; 2]);
    for _ in 0..n {
        p.step(&open(&[2]));
        let j = rotate(theta, [0.0, F * DT]);
        v = [v[0] + j[0] / M0, v[1] + j[1] / M0];
        omega += ARM * F * DT / I0;
        theta = heading_step(theta, omega, DT);
        x = [x[0] + v[0] * DT, x[1] + v[1] * DT];
    }
    let s = p.state();
    let t = n as f64 * DT;
    let tau = ARM * F;
    close(tau, 0.098, 1e-15, "tau");
    close(s.vel_in_world[2], tau * t / I0, 1e-12, "omega = tau t / I");
    close(
        s.pose_in_world[2],
        theta,
        1e-12,
        "theta (discrete integrator)",
    );
    close(s.vel_in_world[0], v[0], 1e-12, "vx (discrete)");
    close(s.vel_in_world[1], v[1], 1e-12, "vy (discrete)");
    close(s.pose_in_world[0], x[0], 1e-12, "x (discrete)");
    close(s.pose_in_world[1], x[1], 1e-12, "y (discrete)");
    // Continuous-time view: theta = alpha t^2 / 2 up to the integrator's alpha t dt / 2
    // lead (plus the atan's O((omega dt)^3) per step, far smaller).
    let alpha = tau / I0;
    close(
        s.pose_in_world[2],
        0.5 * alpha * t * t,
        0.5 * alpha * t * DT + 1e-9,
        "alpha t^2 / 2",
    );
    // |dv| = F t / m up to the turning of the thrust direction (cos of at most theta).
    let dv = s.vel_in_world[0].hypot(s.vel_in_world[1]);
    let ft_m = F * t / M0;
    assert!(
        dv <= ft_m * (1.0 + 1e-12) && dv >= ft_m * theta.cos(),
        "{dv} vs {ft_m}"
    );
}

#[test]
fn torque_couple_t2_t6_spins_without_translating() {
    // T2 (+Y_B at (0.14, -0.14)) + T6 (-Y_B at (-0.14, 0.14)): forces cancel,
    // tau = 2 * 0.098 = 0.196 N m.
    let mut p = plant(&[], [0.3, 0.4, -1.0], [0.0; 3], DT);
    let n = 80;
    let mut theta = -1.0f64;
    let mut omega = 0.0f64;
    for _ in 0..n {
        p.step(&open(&[2, 6]));
        omega += 0.196 * DT / 0.1092;
        theta = heading_step(theta, omega, DT);
    }
    let s = p.state();
    let t = n as f64 * DT;
    close(
        s.vel_in_world[2],
        0.196 * t / 0.1092,
        1e-12,
        "omega = 0.196 t / 0.1092",
    );
    close(s.pose_in_world[2], theta, 1e-12, "theta (discrete)");
    // The unloaded centre of mass is the origin: it must not move at all.
    assert_eq!([s.vel_in_world[0], s.vel_in_world[1]], [0.0, 0.0]);
    close(s.pose_in_world[0], 0.3, 1e-15, "x");
    close(s.pose_in_world[1], 0.4, 1e-15, "y");
}

#[test]
fn all_eight_open_is_a_null_wrench_even_with_an_offset_load() {
    // The eight forces sum to zero, so their moment is the same about any point: zero.
    let mut p = plant(&[box_payload()], [0.0; 3], [0.0; 3], DT);
    p.attach(0);
    for _ in 0..50 {
        p.step(&[true; N_THRUSTERS]);
    }
    let s = p.state();
    for k in 0..3 {
        close(s.vel_in_world[k], 0.0, 1e-15, "velocity");
        close(s.pose_in_world[k], 0.0, 1e-15, "pose");
    }
}

#[test]
fn off_centre_payload_turns_a_pure_force_pulse() {
    // Box 0.7 kg at (0, 0.12): the combined centre of mass moves to (0, c_y) and the
    // 1.4 N of T3 + T5 (whose line of action is y = 0 in the body) now has a lever arm
    // c_y about it: tau = 1.4 c_y (counter-clockwise: the push passes below the CoM).
    let (m, cy, i_c) = box_on_slider();
    let tau = 2.0 * F * cy;
    // The same, written thruster by thruster: r x F about the CoM.
    let tau_t3 = -(-ARM - cy) * F;
    let tau_t5 = -(ARM - cy) * F;
    close(tau_t3 + tau_t5, tau, 1e-15, "torque about the CoM");

    let mut p = plant(&[box_payload()], [0.0; 3], [0.0; 3], DT);
    p.attach(0);
    let s0 = p.state();
    close(s0.mass_kg, m, 1e-12, "mass");
    close(s0.com_in_body_m[1], cy, 1e-12, "c_y");
    close(
        s0.izz_com_kgm2,
        i_c,
        1e-12,
        "I about the CoM (parallel axis)",
    );

    let n = 20; // a 0.2 s pulse
    let (mut theta, mut omega, mut v_c) = (0.0f64, 0.0f64, [0.0f64; 2]);
    for _ in 0..n {
        p.step(&open(&[3, 5]));
        let j = rotate(theta, [2.0 * F * DT, 0.0]);
        v_c = [v_c[0] + j[0] / m, v_c[1] + j[1] / m];
        omega += tau * DT / i_c;
        theta = heading_step(theta, omega, DT);
    }
    let t = n as f64 * DT;
    let s = p.state();
    close(
        s.vel_in_world[2],
        tau * t / i_c,
        1e-12,
        "omega = tau t / I_c",
    );
    assert!(
        s.vel_in_world[2] > 0.02,
        "a pure-force command now turns the body"
    );
    close(s.pose_in_world[2], theta, 1e-12, "theta (discrete)");
    let (_, v) = com_of(&s, [0.0, cy]);
    close(v[0], v_c[0], 1e-12, "v_com x");
    close(v[1], v_c[1], 1e-12, "v_com y");

    // Unloaded, the same pulse does not turn it at all.
    let mut q = plant(&[box_payload()], [0.0; 3], [0.0; 3], DT);
    for _ in 0..n {
        q.step(&open(&[3, 5]));
    }
    assert_eq!(q.state().vel_in_world[2], 0.0);
}

#[test]
fn momentum_is_conserved_with_thrusters_off() {
    // Drifting and spinning, with the off-axis box on; 10000 free steps (100 s, ~80 rad).
    let (m, cy, i_c) = box_on_slider();
    let mut p = plant(&[box_payload()], [0.2, -0.1, 0.4], [0.1, -0.05, 0.8], DT);
    p.attach(0);
    let momenta = |s: &PlantState| {
        let (c, v) = com_of(s, [0.0, cy]);
        let l = i_c * s.vel_in_world[2] + m * (c[0] * v[1] - c[1] * v[0]);
        ([m * v[0], m * v[1]], l, c)
    };
    let (p0, l0, c0) = momenta(&p.state());
    let n = 10_000;
    for k in 0..n {
        if k % 2 == 0 {
            p.step(&[false; N_THRUSTERS]);
        } else {
            p.step_free();
        }
    }
    let s = p.state();
    let (p1, l1, c1) = momenta(&s);
    close(p1[0], p0[0], 1e-12, "p_x");
    close(p1[1], p0[1], 1e-12, "p_y");
    close(l1, l0, 1e-12, "L_z about the world origin");
    // The centre of mass drifts in a straight line at constant speed.
    let t = n as f64 * DT;
    close(c1[0], c0[0] + p0[0] / m * t, 1e-9, "c_x");
    close(c1[1], c0[1] + p0[1] / m * t, 1e-9, "c_y");
    assert!(
        s.pose_in_world[2] > 60.0,
        "theta is continuous: {}",
        s.pose_in_world[2]
    );
}

#[test]
fn attach_and_detach_give_hand_computed_mass_and_keep_the_origin_motion() {
    let mut p = plant(
        &[disk_payload(), box_payload()],
        [0.5, 0.2, 1.0],
        [0.2, 0.1, 0.5],
        DT,
    );
    let continuity = |before: &PlantState, after: &PlantState, what: &str| {
        assert_eq!(
            before.pose_in_world, after.pose_in_world,
            "{what}: pose continuous"
        );
        for k in 0..3 {
            close(after.vel_in_world[k], before.vel_in_world[k], 1e-14, what);
        }
    };
    for _ in 0..10 {
        p.step_free();
    }

    // Disk on the axis: m = 9.528 kg, I = 0.1092 + 5 * 0.15^2 / 2 = 0.16545, c = 0.
    let before = p.state();
    p.attach(0);
    let after = p.state();
    continuity(&before, &after, "attach disk");
    close(after.mass_kg, 9.528, 1e-12, "mass with disk");
    close(after.izz_com_kgm2, 0.16545, 1e-12, "I with disk");
    close(
        after.com_in_body_m[0].hypot(after.com_in_body_m[1]),
        0.0,
        1e-15,
        "CoM with disk",
    );
    assert_eq!(p.attached(), &[true, false]);
    for _ in 0..10 {
        p.step_free();
    }

    // Box off the axis as well: M = 10.228 kg, c_y = 0.084 / 10.228.
    let m = M0 + 5.0 + 0.7;
    let cy = 0.7 * 0.12 / m;
    let i = I0
        + 5.0 * 0.15 * 0.15 / 2.0
        + 0.7 * (0.04 + 0.01) / 12.0
        + (M0 + 5.0) * cy * cy
        + 0.7 * (0.12 - cy).powi(2);
    let before = p.state();
    p.attach(1);
    let after = p.state();
    continuity(&before, &after, "attach box");
    close(after.mass_kg, 10.228, 1e-12, "mass with both");
    close(after.com_in_body_m[0], 0.0, 1e-15, "c_x with both");
    close(after.com_in_body_m[1], cy, 1e-12, "c_y with both");
    close(after.izz_com_kgm2, i, 1e-12, "I with both");
    for _ in 0..10 {
        p.step_free();
    }

    // Off again, in the paper's order: box, then disk.
    let before = p.state();
    p.detach(1);
    let after = p.state();
    continuity(&before, &after, "detach box");
    close(after.mass_kg, 9.528, 1e-12, "mass after box off");
    close(after.izz_com_kgm2, 0.16545, 1e-12, "I after box off");
    close(after.com_in_body_m[1], 0.0, 1e-15, "CoM after box off");
    for _ in 0..10 {
        p.step_free();
    }
    let before = p.state();
    p.detach(0);
    let after = p.state();
    continuity(&before, &after, "detach disk");
    close(after.mass_kg, M0, 1e-12, "unloaded mass");
    close(after.izz_com_kgm2, I0, 1e-12, "unloaded I");
    assert_eq!(p.attached(), &[false, false]);
}

#[test]
fn mass_change_takes_effect_in_the_very_next_step() {
    // Attach the disk and fire T3 + T5 in the same step: the impulse must already see
    // 9.528 kg (not 4.528 kg, as it would if the mass were updated one step late).
    let mut p = plant(&[disk_payload()], [0.0; 3], [0.0; 3], DT);
    p.attach(0);
    p.step(&open(&[3, 5]));
    close(
        p.state().vel_in_world[0],
        2.0 * F * DT / 9.528,
        1e-15,
        "dv with the disk on",
    );
    p.detach(0);
    p.step(&open(&[3, 5]));
    close(
        p.state().vel_in_world[0],
        2.0 * F * DT / 9.528 + 2.0 * F * DT / M0,
        1e-15,
        "dv with the disk off",
    );
}

#[test]
fn state_reports_the_body_origin_not_the_centre_of_mass() {
    // Spinning at 1 rad/s with the off-axis box: the CoM sits c_y = 0.016 m from the
    // origin, so the two velocities differ by omega c_y = 0.016 m/s.
    let (_, cy, _) = box_on_slider();
    let mut p = plant(&[box_payload()], [0.0, 0.0, 0.2], [0.1, 0.0, 1.0], DT);
    p.attach(0);
    let mut states = vec![p.state()];
    for _ in 0..30 {
        p.step_free();
        states.push(p.state());
    }
    for k in 1..states.len() - 1 {
        let s = &states[k];
        let (c_prev, _) = com_of(&states[k - 1], [0.0, cy]);
        let (c, _) = com_of(s, [0.0, cy]);
        let (c_next, _) = com_of(&states[k + 1], [0.0, cy]);
        // The CoM moves in a straight line, so this is its exact velocity.
        let v_com = [(c_next[0] - c[0]) / DT, (c_next[1] - c[1]) / DT];
        close(
            v_com[0],
            (c[0] - c_prev[0]) / DT,
            1e-12,
            "CoM moves uniformly",
        );
        let omega = s.vel_in_world[2];
        let o = [s.pose_in_world[0], s.pose_in_world[1]];
        // v_origin = v_com + omega x (origin - com)
        let expected = [
            v_com[0] - omega * (o[1] - c[1]),
            v_com[1] + omega * (o[0] - c[0]),
        ];
        close(s.vel_in_world[0], expected[0], 1e-12, "v_origin x");
        close(s.vel_in_world[1], expected[1], 1e-12, "v_origin y");
        let gap = (s.vel_in_world[0] - v_com[0]).hypot(s.vel_in_world[1] - v_com[1]);
        close(
            gap,
            omega * cy,
            1e-12,
            "origin and CoM velocities differ by omega c_y",
        );
        // The reported pose is the origin's too: its central difference is the reported
        // velocity to O(dt^2) (about 1e-6 here), far below the 0.016 m/s gap.
        let (a, b) = (&states[k - 1], &states[k + 1]);
        for i in 0..2 {
            let fd = (b.pose_in_world[i] - a.pose_in_world[i]) / (2.0 * DT);
            close(
                fd,
                s.vel_in_world[i],
                2e-6,
                "central difference of the origin",
            );
        }
    }
}

#[test]
fn an_external_push_acts_about_the_centre_of_mass() {
    // 0.05 N s along +Y at the world point (0.2, 0) of the unloaded body at the origin:
    // dv = J / m, d omega = (r x J) / I = 0.2 * 0.05 / 0.1092.
    let mut p = plant(&[], [0.0; 3], [0.0; 3], DT);
    p.apply_impulse_in_world([0.0, 0.05], [0.2, 0.0]);
    let s = p.state();
    close(s.vel_in_world[1], 0.05 / M0, 1e-15, "dv");
    close(s.vel_in_world[2], 0.2 * 0.05 / I0, 1e-15, "d omega");
    p.step_free();
    let s1 = p.state();
    close(
        s1.vel_in_world[2],
        s.vel_in_world[2],
        1e-15,
        "no force persists",
    );
    close(
        s1.vel_in_world[1],
        s.vel_in_world[1],
        1e-15,
        "no force persists",
    );
}

#[test]
fn step_with_all_valves_closed_is_step_free() {
    let mut a = plant(&[box_payload()], [0.1, 0.2, 0.3], [0.01, 0.02, 0.3], DT);
    let mut b = plant(&[box_payload()], [0.1, 0.2, 0.3], [0.01, 0.02, 0.3], DT);
    a.attach(0);
    b.attach(0);
    for _ in 0..100 {
        assert_eq!(a.step(&[false; N_THRUSTERS]), [0.0; N_THRUSTERS]);
        b.step_free();
    }
    assert_eq!(a.state(), b.state());
}

#[test]
fn long_bang_bang_run_stays_finite() {
    // Fast switching, payload changes and pushes for 60 s of a 1 ms step: nothing may go
    // non-finite and the bookkeeping must stay consistent.
    let mut p = plant(&[disk_payload(), box_payload()], [0.0; 3], [0.0; 3], 0.001);
    for k in 0..60_000usize {
        let mut v = [false; N_THRUSTERS];
        for (l, x) in v.iter_mut().enumerate() {
            *x = (k / 7 + l * 3) % 5 < 2;
        }
        p.step(&v);
        match k {
            10_000 => p.attach(1),
            20_000 => p.attach(0),
            30_000 => p.detach(1),
            40_000 => p.detach(0),
            _ => {}
        }
        if k % 997 == 0 {
            p.apply_impulse_in_world([0.01, -0.02], [0.3, 0.1]);
        }
    }
    let s = p.state();
    let all = s.pose_in_world.iter().chain(s.vel_in_world.iter());
    assert!(all.copied().all(f64::is_finite), "{s:?}");
    close(s.mass_kg, M0, 1e-12, "unloaded at the end");
    close(s.t_s, 60.0, 1e-9, "time");
}
