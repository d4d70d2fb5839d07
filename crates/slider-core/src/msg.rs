//! The messages that flow between the stages of one control period.
//!
//! ```text
//! plant --PlantState--> measure --Measurement--> reference/bounds/error --ControlInput-->
//! controller --ControlOutput--> (rotate, Eq. 2) --wrench_in_body--> allocate --ThrustCmd-->
//! modulate (PWM) --ValveState--> plant (impulses) --Delivered--> log
//! ```
//!
//! Every stage reads one of these and writes another; a log row is all of them for one
//! control tick. Conventions used everywhere:
//! - world frame: X east, Y north, Z up, origin at the centre of the table;
//! - body frame: X_B forward, Y_B left, Z_B up, origin at the centre of gravity of the
//!   *unloaded* Slider (the point the motion capture reports, even with a payload on);
//! - angles counter-clockwise positive (the paper's Table 1 "CW" label is an erratum);
//! - 3-vectors of generalised coordinates are `[x (m), y (m), theta (rad)]` and their
//!   rates `[m/s, m/s, rad/s]`; wrenches are `[f_x (N), f_y (N), tau_z (N m)]`.

use nalgebra::Vector3;

/// `[x, y, theta]`-shaped vector; units are given by the field that holds it.
pub type Vec3 = Vector3<f64>;

/// Number of thrusters on the Slider (Table 1).
pub const N_THRUSTERS: usize = 8;

/// Number of adaptive gains the log has room for (BLF has six, ASMC three).
pub const N_GAINS: usize = 6;

/// True state of the body origin, as the plant knows it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantState {
    /// Simulation time (s).
    pub t_s: f64,
    /// `[x m, y m, theta rad]` of the body origin in the world frame; theta is continuous
    /// (not wrapped), so it counts whole turns.
    pub pose_in_world: Vec3,
    /// `[vx m/s, vy m/s, omega rad/s]`: velocity of the body origin (not of the centre of
    /// mass) in the world frame.
    pub vel_in_world: Vec3,
    /// Total mass with the attached payloads (kg).
    pub mass_kg: f64,
    /// Moment of inertia about the current centre of mass (kg m^2).
    pub izz_com_kgm2: f64,
    /// Current centre of mass in the body frame (m).
    pub com_in_body_m: [f64; 2],
}

/// What the controller is told about the Slider (motion capture).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time the sample describes (s).
    pub t_s: f64,
    /// `[x m, y m, theta rad]` of the body origin in the world frame.
    pub pose_in_world: Vec3,
    /// `[vx m/s, vy m/s, omega rad/s]` of the body origin in the world frame.
    pub vel_in_world: Vec3,
}

/// Desired trajectory at one instant (Assumption 2: smooth and bounded).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reference {
    /// Time (s) of the instant.
    pub t_s: f64,
    /// `q_des`: `[x m, y m, theta rad]`.
    pub pose_in_world: Vec3,
    /// `dq_des/dt`: `[m/s, m/s, rad/s]`.
    pub vel_in_world: Vec3,
    /// `d2q_des/dt2`: `[m/s^2, m/s^2, rad/s^2]`.
    pub acc_in_world: Vec3,
}

/// The time-varying error bounds of Eq. (6) and their time derivatives at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundsNow {
    /// `b_i(t)`, Eq. (6a): `[m, m, rad]`.
    pub b: Vec3,
    /// `db_i/dt`: `[m/s, m/s, rad/s]` (negative while the bound shrinks).
    pub b_dot: Vec3,
    /// `b_di(t)`, Eq. (6b): `[m/s, m/s, rad/s]`.
    pub bd: Vec3,
    /// `db_di/dt`: `[m/s^2, m/s^2, rad/s^2]`.
    pub bd_dot: Vec3,
}

/// Tracking errors in the world frame, `e = q - q_des`, heading wrapped to (-pi, pi].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingError {
    /// `e`: `[m, m, rad]`.
    pub e: Vec3,
    /// `de/dt`: `[m/s, m/s, rad/s]`.
    pub ed: Vec3,
}

/// Everything a controller may use at one control tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlInput {
    /// Time since the start of the run (s); the bounds are functions of it.
    pub t_s: f64,
    /// Control period (s): the step used to integrate adaptive laws.
    pub dt_s: f64,
    /// The state the controller sees (world frame).
    pub measurement: Measurement,
    /// The desired pose, velocity and acceleration at `t_s` (world frame).
    pub reference: Reference,
    /// Tracking errors of the measurement against the reference (world frame).
    pub error: TrackingError,
    /// The bounds of Eq. (6) at `t_s` and their time derivatives.
    pub bounds: BoundsNow,
}

/// What a controller decided at one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// `tau`: the commanded wrench in the world frame `[f_x N, f_y N, tau_z N m]`, Eq. (15).
    pub tau_in_world: Vec3,
    /// Adaptive gains used for this command (before this tick's adaptation step);
    /// `None` where the controller has fewer gains.
    pub gains: [Option<f64>; N_GAINS],
    /// Per state `[e_x, e_y, e_theta, ed_x, ed_y, ed_theta]`: true where the true error was
    /// at or beyond its bound (|e| >= b). The BLF evaluates its barrier terms at an error
    /// clamped to `(1 - barrier_margin) b` from that margin on, so they stay finite.
    pub barrier_clamped: [bool; 6],
}

/// Which solver answered an allocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AllocPath {
    /// The fast exact active-set solver (its KKT conditions were checked).
    ActiveSet,
    /// clarabel, the reference interior-point solver.
    Clarabel,
    /// Every solver failed: all thrusters off.
    FallbackAllOff,
    /// A user's allocator (`ThrustAllocator`), not the shipped QP.
    User,
}

/// Output of thrust allocation, Eqs. (17)-(19).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThrustCmd {
    /// Continuous thrust per thruster, `0 <= T_l <= T_max` (N).
    pub thrust_n: [f64; N_THRUSTERS],
    /// `W T`: the body wrench these thrusts produce `[N, N, N m]`.
    pub wrench_achieved_in_body: Vec3,
    /// True when the commanded wrench was not achievable and the best achievable one
    /// (weighted least squares) was returned instead.
    pub saturated: bool,
    /// Which solver produced `thrust_n`.
    pub path: AllocPath,
    /// Number of solver answers other than "solved" met on the way (counted, never hidden).
    pub solver_failures: u32,
}

/// Valve states for one physics step: `true` = open (thrusting `T_max`).
pub type ValveState = [bool; N_THRUSTERS];

/// What the thrusters actually delivered over one control tick, averaged over it
/// (impulse divided by the tick length).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delivered {
    /// Average thrust per thruster (N).
    pub thrust_n: [f64; N_THRUSTERS],
    /// Average body wrench about the body origin `[N, N, N m]`.
    pub wrench_in_body: Vec3,
}

/// The external disturbance of one physics step (table tilt and unevenness, air-bearing
/// drag, pushes, biases, random force and torque),
/// reduced to the current centre of mass and averaged over the step; the plant applies it
/// as the impulse `force dt` at the centre of mass and the angular impulse `torque dt`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DisturbanceWrench {
    /// Force `[fx N, fy N]`, world frame, acting at the centre of mass.
    pub force_in_world_n: [f64; 2],
    /// Torque about the centre of mass (N m), counter-clockwise positive.
    pub torque_about_com_nm: f64,
}

/// Per-thruster bounds `(lo N, hi N)` the allocator plans with, `0 <= lo <= hi <= T_max`
/// (nominally `(0, T_max)`; changed when a thruster fault becomes known).
pub type ThrustLimits = [(f64, f64); N_THRUSTERS];
