//! Disturbances: what the world does to the Slider besides its thrusters (the `d` of
//! Eq. 1): a table that is not quite level (tilted, or uneven), drag of the air bearings,
//! pushes, and the paper's "modelling uncertainties": constant force and torque biases
//! and slowly varying random ones (Ornstein-Uhlenbeck).
//!
//! # Inputs and outputs
//! [`Disturbances::update`] is called once per physics step, at its start, with the true
//! [`PlantState`] (pose and velocity of the body origin, mass, `Izz` about the centre of
//! mass, centre of mass in the body frame). It returns a [`DisturbanceWrench`]: the total
//! disturbance reduced to the current centre of mass, a world-frame force (N) and a torque
//! about the centre of mass (N m), each the average over the step. The plant applies it
//! as the impulse `wrench * dt` before the step, like the thruster impulses
//! (`slider_plant::Plant::apply_wrench_for_step`). The random parts draw from streams of
//! the scenario seed given to [`Disturbances::new`]. The stage never sees rapier.
//!
//! # The model
//! - **Tilt** (`tilt_rad = [alpha_x, alpha_y]`): gravity's in-plane component on a
//!   tilted table, `m g (sin alpha_x, sin alpha_y)` in the world frame with the current
//!   total mass `m` (payloads included) and `g` = [`STANDARD_GRAVITY_MPS2`], at the centre
//!   of mass (so it has no torque about it). Positive `alpha_x` means the table descends
//!   towards world +X. For a tilt about one axis `alpha` is the table's slope angle; with
//!   both nonzero the two components are as given (exact to first order in the angles).
//!   Angles rather than a force, because the force on a tilted table scales with the mass
//!   the Slider carries.
//! - **Drag** (`linear_drag_n_s_per_m = c`, `angular_drag_n_m_s_per_rad = c_w`): viscous
//!   drag of the air film, `-c v_c` at the centre of mass (`v_c` its velocity) and a torque
//!   `-c_w omega`. Each is applied as the exact impulse of that drag alone over the step,
//!   `J = m v_c (exp(-c dt / m) - 1)` and `L = I_c omega (exp(-c_w dt / I_c) - 1)`, so a
//!   free body's speed decays exactly as `exp(-t c / m)` (time constant `m / c`) and its
//!   rate as `exp(-t c_w / I_c)`, for any step (no overshoot, no sign flip).
//! - **Pushes** (`[[disturbances.pushes]]`): a constant world-frame force `force_n` from
//!   `at_s` for `duration_s`, applied at the body point `point_in_body_m` (body frame,
//!   from the body origin; rotated with the body at each step). Each physics step gets
//!   the force times the fraction of the step that overlaps the pulse (overlaps below
//!   `1e-9` of a step count as none), so the total impulse is `F duration_s` whatever the
//!   alignment and a free body's velocity changes by exactly `F duration_s / m`. The force
//!   is reduced to the centre of mass with its moment `(p - c) x F`. Overlapping pushes
//!   add.
//! - **Biases** (`force_bias_in_body_n = [fx, fy]`, `torque_bias_nm`): a constant force in
//!   the body frame at the body origin (rotated with the heading at each step, reduced to
//!   the centre of mass with its moment, as a push) and a constant torque.
//! - **Random force and torque** (`[disturbances.force_ou]` with `std_n = [sx, sy]`,
//!   `[disturbances.torque_ou]` with `std_nm`, each with `correlation_time_s = T`):
//!   Ornstein-Uhlenbeck processes, stationary std `s` and autocorrelation
//!   `s^2 exp(-|lag| / T)`, each force axis independent. Exact discretisation per physics
//!   step: `x_0 = s z_0` (the stationary distribution), `x_{k+1} = x_k e^{-dt/T} +
//!   s sqrt(1 - e^{-2 dt/T}) z_{k+1}`, `z` standard normals from the process's own stream
//!   ([`Stream::TorqueOu`], [`Stream::ForceOu`]: one, resp. two (x then y), per step,
//!   drawn whatever the std). The value over step `k` is `x_k`, the state at the start of
//!   the step (held over the step). The force is in the body frame at the body origin,
//!   like the force bias.
//! - **Uneven table** (`[[disturbances.table_waves]]` with `amplitude_m = A`,
//!   `wavelength_m = lambda`, `direction_rad = psi`, `phase_rad = phi`): the table's
//!   height `h(x, y) = sum_k A_k sin(2 pi (x cos psi_k + y sin psi_k) / lambda_k + phi_k)`
//!   (world frame); the force is the in-plane gravity on the local slope, `-m g grad h`,
//!   at the centre of mass, evaluated at the centre of mass's position at the start of
//!   the step (current total mass; first order in the slope, as the tilt, so it adds to
//!   a tilt as slopes add). No torque about the centre of mass (the slope is taken at one
//!   point, not over the footprint).
//!
//! # Assumptions and limits
//! - Each part uses the state at the start of the step (operator splitting with the
//!   thrusters and with each other); rapier then integrates the step.
//! - A part that is absent (or zero, for the biases) adds nothing, not even a zero: the
//!   run is then bit for bit what it was without the key.
//! - Validation: `|alpha| <= 0.1 rad` (a "small tilt": 0.1 rad already accelerates at
//!   0.98 m/s^2, three times what the thrusters can give the unloaded Slider), drag
//!   coefficients in [0, 1000], pushes with `|F| <= 100 N`, the point within 10 m of the
//!   body origin, `duration_s > 0`, inside the run (checked by the scenario). Biases and
//!   random stds: force `|fx|, |fy| <= 10 N` (seven times a thruster pair), torque
//!   `|tau| <= 1 N m` (2.5 times all four thrusters' torque); stds at least 0; correlation
//!   times in [1e-3, 1e4] s. Table waves: at most [`MAX_TABLE_WAVES`], amplitude in
//!   [0, 1e-3] m (a millimetre of unevenness is already a steep table: 1 mm over 0.1 m is
//!   a slope of 0.06), wavelength in [0.01, 100] m, `|direction_rad|, |phase_rad| <= 2 pi`.

use serde::Deserialize;

use crate::config::{ConfigError, check};
use crate::msg::{DisturbanceWrench, PlantState};
use crate::random::{StdNormal, Stream, stream_rng};

/// Standard gravity (m/s^2) used for the table tilt.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;
/// Largest tilt angle (rad) accepted.
pub const MAX_TILT_RAD: f64 = 0.1;
/// Largest drag coefficient accepted (N s/m or N m s/rad).
pub const MAX_DRAG: f64 = 1000.0;
/// Largest push force component accepted (N).
pub const MAX_PUSH_N: f64 = 100.0;
/// Largest distance of a push point from the body origin per axis (m).
pub const MAX_PUSH_POINT_M: f64 = 10.0;
/// Largest force bias or random force std per axis (N).
pub const MAX_FORCE_DISTURBANCE_N: f64 = 10.0;
/// Largest torque bias or random torque std (N m).
pub const MAX_TORQUE_DISTURBANCE_NM: f64 = 1.0;
/// Correlation times accepted for the random disturbances (s).
pub const CORRELATION_TIME_RANGE_S: (f64, f64) = (1e-3, 1e4);
/// Largest table-wave amplitude (m).
pub const MAX_WAVE_AMPLITUDE_M: f64 = 1e-3;
/// Table-wave wavelengths accepted (m).
pub const WAVELENGTH_RANGE_M: (f64, f64) = (0.01, 100.0);
/// Largest number of table waves.
pub const MAX_TABLE_WAVES: usize = 64;

/// `[disturbances.force_ou]`: a random body-frame force at the body origin.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceOuSpec {
    /// Stationary standard deviation `[sx N, sy N]`, body axes.
    pub std_n: [f64; 2],
    /// Correlation time `T` (s): autocorrelation `s^2 exp(-|lag| / T)`.
    pub correlation_time_s: f64,
}

/// `[disturbances.torque_ou]`: a random torque.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TorqueOuSpec {
    /// Stationary standard deviation (N m).
    pub std_nm: f64,
    /// Correlation time `T` (s).
    pub correlation_time_s: f64,
}

/// One sinusoidal component of the table's height map (`[[disturbances.table_waves]]`).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableWave {
    /// Height amplitude `A` (m).
    pub amplitude_m: f64,
    /// Wavelength `lambda` (m).
    pub wavelength_m: f64,
    /// Direction of the wave vector from world X, counter-clockwise (rad).
    #[serde(default)]
    pub direction_rad: f64,
    /// Phase `phi` (rad).
    #[serde(default)]
    pub phase_rad: f64,
}

/// A force pulse.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PushSpec {
    /// Start (s).
    pub at_s: f64,
    /// Length (s), > 0.
    pub duration_s: f64,
    /// Force `[fx N, fy N]`, world frame.
    pub force_n: [f64; 2],
    /// Point of application `[x m, y m]`, body frame, from the body origin.
    #[serde(default)]
    pub point_in_body_m: [f64; 2],
}

/// `[disturbances]`. Every key is optional; the defaults are no disturbance.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceConfig {
    /// Table tilt `[alpha_x rad, alpha_y rad]`: the in-plane gravity is
    /// `m g (sin alpha_x, sin alpha_y)`, world frame.
    #[serde(default)]
    pub tilt_rad: [f64; 2],
    /// Linear drag coefficient `c` (N s/m) against the centre of mass's velocity.
    #[serde(default)]
    pub linear_drag_n_s_per_m: f64,
    /// Angular drag coefficient `c_w` (N m s/rad) against the rotation rate.
    #[serde(default)]
    pub angular_drag_n_m_s_per_rad: f64,
    /// Force pulses.
    #[serde(default)]
    pub pushes: Vec<PushSpec>,
    /// Constant force `[fx N, fy N]`, body frame, at the body origin.
    #[serde(default)]
    pub force_bias_in_body_n: [f64; 2],
    /// Constant torque (N m), counter-clockwise positive.
    #[serde(default)]
    pub torque_bias_nm: f64,
    /// Random (Ornstein-Uhlenbeck) body-frame force at the body origin.
    #[serde(default)]
    pub force_ou: Option<ForceOuSpec>,
    /// Random (Ornstein-Uhlenbeck) torque.
    #[serde(default)]
    pub torque_ou: Option<TorqueOuSpec>,
    /// The uneven table's height map, a sum of sinusoids.
    #[serde(default)]
    pub table_waves: Vec<TableWave>,
}

impl DisturbanceConfig {
    /// Checks every key (errors name `disturbances.<key>` and the value). The run-relative
    /// check (a push starts inside the run) is the scenario's.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let bad = |key: String, v: f64, what: String| Err(ConfigError::number(key, v, what));
        for (i, &a) in self.tilt_rad.iter().enumerate() {
            if !(a.is_finite() && a.abs() <= MAX_TILT_RAD) {
                return bad(
                    format!("disturbances.tilt_rad[{i}]"),
                    a,
                    format!("a small angle, |angle| <= {MAX_TILT_RAD} rad"),
                );
            }
        }
        for (key, c) in [
            ("linear_drag_n_s_per_m", self.linear_drag_n_s_per_m),
            (
                "angular_drag_n_m_s_per_rad",
                self.angular_drag_n_m_s_per_rad,
            ),
        ] {
            if !(c.is_finite() && (0.0..=MAX_DRAG).contains(&c)) {
                return bad(
                    format!("disturbances.{key}"),
                    c,
                    format!("in [0, {MAX_DRAG}]"),
                );
            }
        }
        for (k, p) in self.pushes.iter().enumerate() {
            let key = |f: &str| format!("disturbances.pushes[{k}].{f}");
            if !(p.at_s.is_finite() && p.at_s >= 0.0) {
                return bad(key("at_s"), p.at_s, "zero or more".into());
            }
            if !(p.duration_s.is_finite() && p.duration_s > 0.0) {
                return bad(key("duration_s"), p.duration_s, "greater than zero".into());
            }
            for (i, &f) in p.force_n.iter().enumerate() {
                if !(f.is_finite() && f.abs() <= MAX_PUSH_N) {
                    return bad(
                        key(&format!("force_n[{i}]")),
                        f,
                        format!("at most {MAX_PUSH_N} N in magnitude"),
                    );
                }
            }
            for (i, &x) in p.point_in_body_m.iter().enumerate() {
                if !(x.is_finite() && x.abs() <= MAX_PUSH_POINT_M) {
                    return bad(
                        key(&format!("point_in_body_m[{i}]")),
                        x,
                        format!("at most {MAX_PUSH_POINT_M} m in magnitude"),
                    );
                }
            }
        }
        for (i, &f) in self.force_bias_in_body_n.iter().enumerate() {
            if !(f.is_finite() && f.abs() <= MAX_FORCE_DISTURBANCE_N) {
                return bad(
                    format!("disturbances.force_bias_in_body_n[{i}]"),
                    f,
                    format!("at most {MAX_FORCE_DISTURBANCE_N} N in magnitude"),
                );
            }
        }
        let tb = self.torque_bias_nm;
        if !(tb.is_finite() && tb.abs() <= MAX_TORQUE_DISTURBANCE_NM) {
            return bad(
                "disturbances.torque_bias_nm".into(),
                tb,
                format!("at most {MAX_TORQUE_DISTURBANCE_NM} N m in magnitude"),
            );
        }
        let (t_lo, t_hi) = CORRELATION_TIME_RANGE_S;
        let check_ou = |table: &str, stds: &[(String, f64)], max: f64, unit: &str, t: f64| {
            for (key, sd) in stds {
                if !(sd.is_finite() && (0.0..=max).contains(sd)) {
                    return bad(
                        format!("disturbances.{table}.{key}"),
                        *sd,
                        format!("in [0, {max}] {unit}"),
                    );
                }
            }
            if !(t.is_finite() && (t_lo..=t_hi).contains(&t)) {
                return bad(
                    format!("disturbances.{table}.correlation_time_s"),
                    t,
                    format!("in [{t_lo}, {t_hi}] s"),
                );
            }
            Ok(())
        };
        if let Some(ou) = &self.force_ou {
            let stds = [
                ("std_n[0]".to_string(), ou.std_n[0]),
                ("std_n[1]".to_string(), ou.std_n[1]),
            ];
            check_ou(
                "force_ou",
                &stds,
                MAX_FORCE_DISTURBANCE_N,
                "N",
                ou.correlation_time_s,
            )?;
        }
        if let Some(ou) = &self.torque_ou {
            let stds = [("std_nm".to_string(), ou.std_nm)];
            check_ou(
                "torque_ou",
                &stds,
                MAX_TORQUE_DISTURBANCE_NM,
                "N m",
                ou.correlation_time_s,
            )?;
        }
        if self.table_waves.len() > MAX_TABLE_WAVES {
            return Err(ConfigError::new(
                "disturbances.table_waves",
                format!("{} entries", self.table_waves.len()),
                format!("at most {MAX_TABLE_WAVES} entries"),
            ));
        }
        let (l_lo, l_hi) = WAVELENGTH_RANGE_M;
        let tau = std::f64::consts::TAU;
        for (k, w) in self.table_waves.iter().enumerate() {
            let key = |f: &str| format!("disturbances.table_waves[{k}].{f}");
            if !(w.amplitude_m.is_finite() && (0.0..=MAX_WAVE_AMPLITUDE_M).contains(&w.amplitude_m))
            {
                return bad(
                    key("amplitude_m"),
                    w.amplitude_m,
                    format!("in [0, {MAX_WAVE_AMPLITUDE_M}] m"),
                );
            }
            if !(w.wavelength_m.is_finite() && (l_lo..=l_hi).contains(&w.wavelength_m)) {
                return bad(
                    key("wavelength_m"),
                    w.wavelength_m,
                    format!("in [{l_lo}, {l_hi}] m"),
                );
            }
            for (f, a) in [
                ("direction_rad", w.direction_rad),
                ("phase_rad", w.phase_rad),
            ] {
                if !(a.is_finite() && a.abs() <= tau) {
                    return bad(key(f), a, "an angle with |angle| <= 2 pi".into());
                }
            }
        }
        Ok(())
    }
}

/// An Ornstein-Uhlenbeck process, exact per step (module doc), on its own random stream.
#[derive(Debug, Clone)]
struct OuProcess<const N: usize> {
    std: [f64; N],
    /// `e^{-dt/T}`.
    decay: f64,
    /// `sqrt(1 - e^{-2 dt/T})`.
    innovation: f64,
    seed: u64,
    stream: Stream,
    rng: rand_chacha::ChaCha8Rng,
    normal: StdNormal,
    /// State of the last step (`None` before the first).
    x: Option<[f64; N]>,
}

impl<const N: usize> OuProcess<N> {
    fn new(std: [f64; N], correlation_time_s: f64, dt_s: f64, seed: u64, stream: Stream) -> Self {
        let r = dt_s / correlation_time_s;
        Self {
            std,
            decay: (-r).exp(),
            // 1 - e^{-2r} without cancellation for small r.
            innovation: (-(-2.0 * r).exp_m1()).sqrt(),
            seed,
            stream,
            rng: stream_rng(seed, stream),
            normal: StdNormal::new(),
            x: None,
        }
    }

    fn reset(&mut self) {
        *self = Self {
            rng: stream_rng(self.seed, self.stream),
            normal: StdNormal::new(),
            x: None,
            ..self.clone()
        };
    }

    /// The state `x_k` for the next step `k`: `N` normals drawn, in axis order.
    fn next(&mut self) -> [f64; N] {
        let mut x = [0.0; N];
        for (i, xi) in x.iter_mut().enumerate() {
            let z = self.normal.sample(&mut self.rng);
            *xi = match self.x {
                None => self.std[i] * z,
                Some(prev) => prev[i] * self.decay + self.std[i] * self.innovation * z,
            };
        }
        self.x = Some(x);
        x
    }
}

/// A table wave ready to evaluate: `A k`, `k = 2 pi / lambda`, the direction, the phase.
#[derive(Debug, Clone, Copy)]
struct Wave {
    slope_amplitude: f64,
    wavenumber_per_m: f64,
    dir: [f64; 2],
    phase_rad: f64,
}

/// The disturbance stage. Build with [`Disturbances::new`].
#[derive(Debug, Clone)]
pub struct Disturbances {
    cfg: DisturbanceConfig,
    dt_s: f64,
    /// `g (sin alpha_x, sin alpha_y)` (m/s^2).
    tilt_accel_mps2: [f64; 2],
    force_ou: Option<OuProcess<2>>,
    torque_ou: Option<OuProcess<1>>,
    waves: Vec<Wave>,
    /// Index of the next physics step.
    step: u64,
}

impl Disturbances {
    /// Validates `cfg` for this physics step; the random parts draw from their streams of
    /// `seed` ([`crate::random`]).
    pub fn new(cfg: &DisturbanceConfig, physics_dt_s: f64, seed: u64) -> Result<Self, ConfigError> {
        check::positive("timing.physics_dt_s", physics_dt_s)?;
        cfg.validate()?;
        Ok(Self {
            cfg: cfg.clone(),
            dt_s: physics_dt_s,
            tilt_accel_mps2: cfg.tilt_rad.map(|a| STANDARD_GRAVITY_MPS2 * a.sin()),
            force_ou: cfg.force_ou.as_ref().map(|o| {
                OuProcess::new(
                    o.std_n,
                    o.correlation_time_s,
                    physics_dt_s,
                    seed,
                    Stream::ForceOu,
                )
            }),
            torque_ou: cfg.torque_ou.as_ref().map(|o| {
                OuProcess::new(
                    [o.std_nm],
                    o.correlation_time_s,
                    physics_dt_s,
                    seed,
                    Stream::TorqueOu,
                )
            }),
            waves: cfg
                .table_waves
                .iter()
                .map(|w| {
                    let k = std::f64::consts::TAU / w.wavelength_m;
                    let (s, c) = w.direction_rad.sin_cos();
                    Wave {
                        slope_amplitude: w.amplitude_m * k,
                        wavenumber_per_m: k,
                        dir: [c, s],
                        phase_rad: w.phase_rad,
                    }
                })
                .collect(),
            step: 0,
        })
    }

    /// Back to before the first step (the random processes restart from their seeds).
    pub fn reset(&mut self) {
        self.step = 0;
        if let Some(o) = self.force_ou.as_mut() {
            o.reset();
        }
        if let Some(o) = self.torque_ou.as_mut() {
            o.reset();
        }
    }

    /// The table's slope `grad h = (dh/dx, dh/dy)` (m/m) at the world point `p` (m), from
    /// `[[disturbances.table_waves]]`; zero without waves.
    pub fn table_slope(&self, p: [f64; 2]) -> [f64; 2] {
        let mut g = [0.0f64; 2];
        for w in &self.waves {
            let arg = w.wavenumber_per_m * (p[0] * w.dir[0] + p[1] * w.dir[1]) + w.phase_rad;
            let d = w.slope_amplitude * arg.cos();
            g[0] += d * w.dir[0];
            g[1] += d * w.dir[1];
        }
        g
    }

    /// The configuration it was built with.
    pub fn config(&self) -> &DisturbanceConfig {
        &self.cfg
    }

    /// One physics step: the average disturbance over it, given the true state at its
    /// start (see the module doc).
    pub fn update(&mut self, s: &PlantState) -> DisturbanceWrench {
        let dt = self.dt_s;
        let t0 = self.step as f64 * dt;
        self.step += 1;
        let m = s.mass_kg;
        let (sin_t, cos_t) = s.pose_in_world.z.sin_cos();
        let rot = |p: [f64; 2]| [cos_t * p[0] - sin_t * p[1], sin_t * p[0] + cos_t * p[1]];
        let c_rel = rot(s.com_in_body_m); // origin -> centre of mass, world frame
        let omega = s.vel_in_world.z;
        let mut f = [0.0f64; 2];
        let mut torque = 0.0f64;

        // Tilt: at the centre of mass.
        for i in 0..2 {
            f[i] += m * self.tilt_accel_mps2[i];
        }
        // Linear drag: exact impulse of -c v_c over the step, at the centre of mass.
        let c = self.cfg.linear_drag_n_s_per_m;
        if c > 0.0 && m > 0.0 {
            // v_c = v_origin + omega x (c - origin)
            let v_c = [
                s.vel_in_world.x - omega * c_rel[1],
                s.vel_in_world.y + omega * c_rel[0],
            ];
            let factor = (-c * dt / m).exp_m1(); // exp(-c dt / m) - 1, in (-1, 0]
            for i in 0..2 {
                f[i] += m * v_c[i] * factor / dt;
            }
        }
        // Angular drag: exact angular impulse of -c_w omega over the step.
        let cw = self.cfg.angular_drag_n_m_s_per_rad;
        let izz = s.izz_com_kgm2;
        if cw > 0.0 && izz > 0.0 {
            torque += izz * omega * (-cw * dt / izz).exp_m1() / dt;
        }
        // Pushes: the overlapping fraction of this step, reduced to the centre of mass.
        let t1 = t0 + dt;
        for p in &self.cfg.pushes {
            let overlap = (t1.min(p.at_s + p.duration_s) - t0.max(p.at_s)).max(0.0);
            if overlap <= 1e-9 * dt {
                continue;
            }
            let share = overlap / dt;
            let fp = [p.force_n[0] * share, p.force_n[1] * share];
            let r_rel = rot(p.point_in_body_m);
            // r = point - centre of mass (world frame)
            let r = [r_rel[0] - c_rel[0], r_rel[1] - c_rel[1]];
            f[0] += fp[0];
            f[1] += fp[1];
            torque += r[0] * fp[1] - r[1] * fp[0];
        }
        // Body-frame force at the body origin: the bias plus the random force's state at
        // the start of the step; reduced to the centre of mass with its moment.
        let bias = self.cfg.force_bias_in_body_n;
        let mut body_force = None;
        if bias != [0.0, 0.0] {
            body_force = Some(bias);
        }
        if let Some(ou) = self.force_ou.as_mut() {
            let x = ou.next();
            let b = body_force.unwrap_or([0.0, 0.0]);
            body_force = Some([b[0] + x[0], b[1] + x[1]]);
        }
        if let Some(fb) = body_force {
            let fw = rot(fb);
            // r = body origin - centre of mass (world frame)
            f[0] += fw[0];
            f[1] += fw[1];
            torque += -c_rel[0] * fw[1] + c_rel[1] * fw[0];
        }
        // Torque: the bias plus the random torque's state at the start of the step.
        if self.cfg.torque_bias_nm != 0.0 {
            torque += self.cfg.torque_bias_nm;
        }
        if let Some(ou) = self.torque_ou.as_mut() {
            torque += ou.next()[0];
        }
        // Uneven table: -m g grad h at the centre of mass's position now.
        if !self.waves.is_empty() {
            let p = [s.pose_in_world.x + c_rel[0], s.pose_in_world.y + c_rel[1]];
            let slope = self.table_slope(p);
            for i in 0..2 {
                f[i] -= m * STANDARD_GRAVITY_MPS2 * slope[i];
            }
        }
        DisturbanceWrench {
            force_in_world_n: [f[0], f[1]],
            torque_about_com_nm: torque,
        }
    }
}
