//! Open-loop replay of recorded valve commands through the twin's plant (the rapier body
//! of `slider-plant`, the disturbance stage of `slider-core`), one window at a time.
//!
//! Inputs: a [`Recording`], the parameter [`Values`], a window of rows `[k0, k1)` and the
//! true state `[x, y, theta, vx, vy, omega]` of the body origin at the window's first row
//! time. Output: the pose the motion capture would report at each row of the window, the
//! simulated pose at `t_k - latency_s` (linear interpolation between physics steps;
//! before the window start, extrapolated with the initial velocity).
//!
//! The model, per physics step `[s, s + dt)` of the recording's `timing.physics_dt_s`:
//! - valve `l` of row `k` is commanded open over `[t_k, t_k + f_l (t_k+1 - t_k))`
//!   (left-aligned, as the twin's PWM); adjoining commands merge; each commanded pulse
//!   `[a, b)` opens the valve over `[a + open_delay_s, b + close_delay_s)` (empty when
//!   that is not positive; overlapping results merge), the rule of
//!   `slider_core::actuation::thrusters` but with continuous delays (the twin rounds them
//!   to physics steps), so that the residual is smooth in the delays;
//! - the delivered thrust over the step is `factor_l thrust_max_n` times the open part
//!   of the step (exact impulse), applied with `Plant::step_thrust`;
//! - the disturbance stage adds the table tilt, the force and torque biases and the
//!   scenario's drag and table waves (its random processes and pushes are not replayed:
//!   their draws are not in a recording);
//! - payloads attach and detach at the first step at or after the row at which the
//!   log's `payloads` column changes; a centre-of-mass offset `c` is a disk of half the
//!   platform's mass at `2 c` (radius 1 cm), the platform's own inertia reduced so that
//!   the total inertia about the body origin stays `izz_kgm2`.

// Numeric code indexes parallel fixed-size arrays; index loops say that more plainly.
#![allow(clippy::needless_range_loop)]

use slider_core::disturbance::{DisturbanceConfig, Disturbances};
use slider_core::msg::N_THRUSTERS;
use slider_core::payload::{InitialState, PayloadShape, PayloadSpec};
use slider_core::platform::Platform;
use slider_core::scenario::Scenario;
use slider_plant::Plant;

use crate::IdentError;
use crate::params::Values;
use crate::recording::{COM_BALLAST, Recording};

/// Radius of the centre-of-mass ballast disk (m).
pub const BALLAST_RADIUS_M: f64 = 0.01;

/// Each thruster's commanded open intervals `[a, b)` (s), sorted and merged.
pub type Pulses = [Vec<(f64, f64)>; N_THRUSTERS];

/// The commanded pulses of the whole recording.
pub fn commanded_pulses(rec: &Recording) -> Pulses {
    let mut out: Pulses = Default::default();
    for k in 0..rec.len() {
        let t0 = rec.t_s[k];
        let span = rec.row_end_s(k) - t0;
        for l in 0..N_THRUSTERS {
            let f = rec.valve_fraction[k][l];
            if f <= 0.0 {
                continue;
            }
            let (a, b) = (t0, t0 + f * span);
            match out[l].last_mut() {
                Some(last) if a <= last.1 + 1e-12 => last.1 = last.1.max(b),
                _ => out[l].push((a, b)),
            }
        }
    }
    out
}

/// The valve-open intervals for these delays.
pub fn delayed_pulses(cmd: &Pulses, open_delay_s: f64, close_delay_s: f64) -> Pulses {
    let mut out: Pulses = Default::default();
    for l in 0..N_THRUSTERS {
        for &(a, b) in &cmd[l] {
            let (a, b) = (a + open_delay_s, b + close_delay_s);
            if b <= a {
                continue;
            }
            match out[l].last_mut() {
                Some(last) if a <= last.1 => last.1 = last.1.max(b),
                _ => out[l].push((a, b)),
            }
        }
    }
    out
}

/// The platform and payload list a replay uses for `values` (payloads: the scenario's
/// without a ballast, then the ballast when `values.with_com`).
pub fn mass_model(s: &Scenario, v: &Values) -> Result<(Platform, Vec<PayloadSpec>), IdentError> {
    let mut platform = s.platform.clone();
    let mut payloads: Vec<PayloadSpec> = s
        .file
        .payloads
        .iter()
        .filter(|p| p.name != COM_BALLAST)
        .cloned()
        .collect();
    platform.mass_kg = v.mass_kg;
    platform.izz_kgm2 = v.izz_kgm2;
    if v.with_com {
        let mb = 0.5 * v.mass_kg;
        let pos = [2.0 * v.com_m[0], 2.0 * v.com_m[1]];
        let own =
            mb * (0.5 * BALLAST_RADIUS_M * BALLAST_RADIUS_M + pos[0] * pos[0] + pos[1] * pos[1]);
        platform.mass_kg = v.mass_kg - mb;
        platform.izz_kgm2 = v.izz_kgm2 - own;
        if platform.izz_kgm2.is_nan() || platform.izz_kgm2 <= 0.0 {
            return Err(IdentError::Model {
                what: format!(
                    "a centre-of-mass offset of ({}, {}) m needs more inertia than izz_kgm2 = {} kg m^2",
                    v.com_m[0], v.com_m[1], v.izz_kgm2
                ),
            });
        }
        payloads.push(PayloadSpec {
            name: COM_BALLAST.into(),
            mass_kg: mb,
            shape: PayloadShape::Disk {
                radius_m: BALLAST_RADIUS_M,
            },
            position_in_body_m: pos,
            angle_rad: 0.0,
        });
    }
    Ok((platform, payloads))
}

/// The deterministic disturbances of the replay: the scenario's drag and table waves
/// with the tilt and biases of `values` (`None` when all are zero).
pub fn disturbance_config(s: &Scenario, v: &Values) -> Option<DisturbanceConfig> {
    let base = s.file.disturbances.clone().unwrap_or_default();
    let cfg = DisturbanceConfig {
        tilt_rad: v.tilt_rad,
        force_bias_in_body_n: v.force_bias_in_body_n,
        torque_bias_nm: v.torque_bias_nm,
        force_ou: None,
        torque_ou: None,
        pushes: Vec::new(),
        ..base
    };
    (cfg != DisturbanceConfig::default()).then_some(cfg)
}

/// What a replay of one parameter set needs, built once and shared by its windows.
pub struct Replay<'a> {
    /// The recording replayed.
    pub rec: &'a Recording,
    /// The parameter values of this replay.
    pub values: Values,
    platform: Platform,
    payloads: Vec<PayloadSpec>,
    dist: Option<DisturbanceConfig>,
    pulses: Pulses,
}

impl<'a> Replay<'a> {
    /// The mass model, platform and disturbances of `values` for `rec`, with the commanded
    /// pulses `cmd`; fails when the values make no valid platform ([`IdentError::Model`]).
    pub fn new(rec: &'a Recording, cmd: &Pulses, values: &Values) -> Result<Self, IdentError> {
        let (platform, payloads) = mass_model(&rec.scenario, values)?;
        platform.validate().map_err(|e| IdentError::Model {
            what: e.to_string(),
        })?;
        Ok(Replay {
            rec,
            values: values.clone(),
            platform,
            payloads,
            dist: disturbance_config(&rec.scenario, values),
            pulses: delayed_pulses(cmd, values.open_delay_s, values.close_delay_s),
        })
    }

    /// The predicted measured poses of rows `k0..k1` from the true state `init` at
    /// `t_k0` (see the module doc).
    pub fn window(
        &self,
        k0: usize,
        k1: usize,
        init: &[f64; 6],
    ) -> Result<Vec<[f64; 3]>, IdentError> {
        let rec = self.rec;
        let f = &rec.scenario.file;
        let dt = f.timing.physics_dt_s;
        let t0 = rec.t_s[k0];
        let lat = self.values.latency_s;
        let initial = InitialState {
            pose: [init[0], init[1], init[2]],
            velocity: [init[3], init[4], init[5]],
        };
        let mut plant = Plant::new(&self.platform, &self.payloads, &initial, dt).map_err(|e| {
            IdentError::Model {
                what: e.to_string(),
            }
        })?;
        let n_rec = rec.attached[k0].len();
        if self.values.with_com {
            plant.attach(n_rec);
        }
        for (j, on) in rec.attached[k0].iter().enumerate() {
            if *on {
                plant.attach(j);
            }
        }
        let mut dist = match &self.dist {
            Some(c) => Some(
                Disturbances::new(c, dt, f.seed).map_err(|e| IdentError::Model {
                    what: e.to_string(),
                })?,
            ),
            None => None,
        };
        let tmax = self.platform.thrust_max_n;
        let horizon = rec.t_s[k1 - 1] - lat - t0;
        let n_steps = if horizon > 0.0 {
            (horizon / dt).ceil() as usize + 1
        } else {
            0
        };
        let mut poses: Vec<[f64; 3]> = Vec::with_capacity(n_steps + 1);
        poses.push(initial.pose);
        let mut ptr = [0usize; N_THRUSTERS];
        for l in 0..N_THRUSTERS {
            ptr[l] = self.pulses[l].partition_point(|p| p.1 <= t0);
        }
        let mut next_row = k0 + 1;
        for j in 0..n_steps {
            let s0 = t0 + j as f64 * dt;
            let s1 = s0 + dt;
            while next_row < k1 && rec.t_s[next_row] <= s0 + 1e-9 * dt {
                let (before, now) = (&rec.attached[next_row - 1], &rec.attached[next_row]);
                for p in 0..n_rec {
                    if now[p] && !before[p] {
                        plant.attach(p);
                    } else if before[p] && !now[p] {
                        plant.detach(p);
                    }
                }
                next_row += 1;
            }
            if let Some(d) = dist.as_mut() {
                let w = d.update(&plant.state());
                plant.apply_wrench_for_step(&w);
            }
            let mut thrust = [0.0; N_THRUSTERS];
            for l in 0..N_THRUSTERS {
                let ps = &self.pulses[l];
                while ptr[l] < ps.len() && ps[ptr[l]].1 <= s0 {
                    ptr[l] += 1;
                }
                let mut open = 0.0;
                let mut i = ptr[l];
                while i < ps.len() && ps[i].0 < s1 {
                    open += ps[i].1.min(s1) - ps[i].0.max(s0);
                    i += 1;
                }
                thrust[l] = self.values.thrust_factors[l] * tmax * (open / dt).clamp(0.0, 1.0);
            }
            plant.step_thrust(&thrust);
            let s = plant.state();
            poses.push([s.pose_in_world.x, s.pose_in_world.y, s.pose_in_world.z]);
        }
        let mut out = Vec::with_capacity(k1 - k0);
        for k in k0..k1 {
            let tau = rec.t_s[k] - lat - t0;
            let p = if tau <= 0.0 || poses.len() < 2 {
                [
                    init[0] + init[3] * tau,
                    init[1] + init[4] * tau,
                    init[2] + init[5] * tau,
                ]
            } else {
                let x = tau / dt;
                let j = (x.floor() as usize).min(poses.len() - 2);
                let a = x - j as f64;
                let (p0, p1) = (poses[j], poses[j + 1]);
                [
                    p0[0] + a * (p1[0] - p0[0]),
                    p0[1] + a * (p1[1] - p0[1]),
                    p0[2] + a * (p1[2] - p0[2]),
                ]
            };
            if !p.iter().all(|v| v.is_finite()) {
                return Err(IdentError::Model {
                    what: format!("the replay diverged at row {k} (t = {} s)", rec.t_s[k]),
                });
            }
            out.push(p);
        }
        Ok(out)
    }
}
