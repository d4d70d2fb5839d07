//! The parameters `identify` can fit: their documented names, units, nominal values (read
//! from the recording's scenario), the scale the optimiser works in, and how a value
//! vector becomes the physical values of a replay ([`Values`]).
//!
//! Names (`--params` takes any subset, comma separated; `thrust_factors` stands for all
//! eight, `com` for both offsets, `force_bias` for both axes, `tilt` for both angles):
//!
//! | name | unit | meaning | nominal |
//! |---|---|---|---|
//! | `mass_kg` | kg | unloaded total mass of the platform | `platform.mass_kg` |
//! | `izz_kgm2` | kg m^2 | unloaded inertia about the body origin | `platform.izz_kgm2` |
//! | `com_x_m`, `com_y_m` | m | unloaded centre of mass in the body frame | 0 |
//! | `thrust_factor_1` ... `_8` | - | delivered / nominal thrust of each valve | `[actuators] thrust_factors`, else 1 |
//! | `open_delay_s`, `close_delay_s` | s | valve delays (continuous, not rounded to steps) | `[actuators]`, else 0 |
//! | `latency_s` | s | pose stamps late against the commands (motion capture and link) | `[measurement] latency_s`, else 0 |
//! | `force_bias_x_n`, `force_bias_y_n` | N | body-frame force at the body origin | `[disturbances]`, else 0 |
//! | `torque_bias_nm` | N m | constant torque | `[disturbances]`, else 0 |
//! | `tilt_x_rad`, `tilt_y_rad` | rad | table tilt (in-plane gravity `m g sin alpha`) | `[disturbances]`, else 0 |

use slider_core::msg::N_THRUSTERS;
use slider_core::scenario::Scenario;

use crate::IdentError;

/// One identifiable parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Param {
    /// `mass_kg`: unloaded total mass of the platform (kg).
    MassKg,
    /// `izz_kgm2`: unloaded inertia about the body origin (kg m^2).
    IzzKgm2,
    /// `com_x_m`: unloaded centre of mass, body x (m).
    ComXM,
    /// `com_y_m`: unloaded centre of mass, body y (m).
    ComYM,
    /// Thruster index 0..8 (T1..T8).
    ThrustFactor(usize),
    /// `open_delay_s`: valve opening delay (s).
    OpenDelayS,
    /// `close_delay_s`: valve closing delay (s).
    CloseDelayS,
    /// `latency_s`: how late pose stamps are against the commands (s).
    LatencyS,
    /// `force_bias_x_n`: constant body-frame force at the body origin, x (N).
    ForceBiasXN,
    /// `force_bias_y_n`: constant body-frame force at the body origin, y (N).
    ForceBiasYN,
    /// `torque_bias_nm`: constant torque (N m).
    TorqueBiasNm,
    /// `tilt_x_rad`: table tilt `alpha_x` (rad): in-plane gravity `m g sin alpha_x` along world x.
    TiltXRad,
    /// `tilt_y_rad`: table tilt `alpha_y` (rad): in-plane gravity `m g sin alpha_y` along world y.
    TiltYRad,
}

impl Param {
    /// Every parameter in the documented order.
    pub fn all() -> Vec<Param> {
        let mut v = vec![Param::MassKg, Param::IzzKgm2, Param::ComXM, Param::ComYM];
        v.extend((0..N_THRUSTERS).map(Param::ThrustFactor));
        v.extend([
            Param::OpenDelayS,
            Param::CloseDelayS,
            Param::LatencyS,
            Param::ForceBiasXN,
            Param::ForceBiasYN,
            Param::TorqueBiasNm,
            Param::TiltXRad,
            Param::TiltYRad,
        ]);
        v
    }

    /// The documented name.
    pub fn name(&self) -> String {
        match self {
            Param::MassKg => "mass_kg".into(),
            Param::IzzKgm2 => "izz_kgm2".into(),
            Param::ComXM => "com_x_m".into(),
            Param::ComYM => "com_y_m".into(),
            Param::ThrustFactor(l) => format!("thrust_factor_{}", l + 1),
            Param::OpenDelayS => "open_delay_s".into(),
            Param::CloseDelayS => "close_delay_s".into(),
            Param::LatencyS => "latency_s".into(),
            Param::ForceBiasXN => "force_bias_x_n".into(),
            Param::ForceBiasYN => "force_bias_y_n".into(),
            Param::TorqueBiasNm => "torque_bias_nm".into(),
            Param::TiltXRad => "tilt_x_rad".into(),
            Param::TiltYRad => "tilt_y_rad".into(),
        }
    }

    /// The optimiser works in `(value - nominal) / scale`: a typical size of the parameter's
    /// uncertainty, so that every unknown is of order one. The finite-difference step is
    /// [`crate::fit::FD_STEP`] of this scale.
    pub fn scale(&self, nominal: f64) -> f64 {
        match self {
            Param::MassKg | Param::IzzKgm2 => 0.1 * nominal.abs().max(1e-6),
            Param::ComXM | Param::ComYM => 0.01,
            Param::ThrustFactor(_) => 0.05,
            Param::OpenDelayS | Param::CloseDelayS | Param::LatencyS => 0.01,
            Param::ForceBiasXN | Param::ForceBiasYN => 0.01,
            Param::TorqueBiasNm => 0.005,
            Param::TiltXRad | Param::TiltYRad => 1e-3,
        }
    }

    /// The physical range a value must stay in (the optimiser's values are clamped into
    /// it before a replay; the fitted scenario must validate).
    pub fn range(&self, nominal: f64) -> (f64, f64) {
        match self {
            Param::MassKg | Param::IzzKgm2 => (0.2 * nominal, 5.0 * nominal),
            Param::ComXM | Param::ComYM => (-0.05, 0.05),
            Param::ThrustFactor(_) => (0.0, slider_core::actuation::thrusters::MAX_THRUST_FACTOR),
            Param::OpenDelayS | Param::CloseDelayS | Param::LatencyS => (0.0, 0.5),
            Param::ForceBiasXN | Param::ForceBiasYN => (-1.0, 1.0),
            Param::TorqueBiasNm => (-0.5, 0.5),
            Param::TiltXRad | Param::TiltYRad => (-0.05, 0.05),
        }
    }

    /// The nominal value in `scenario` (see the module table).
    pub fn nominal(&self, s: &Scenario) -> f64 {
        let f = &s.file;
        let act = f.actuators.as_ref();
        let dist = f.disturbances.as_ref();
        match self {
            Param::MassKg => s.platform.mass_kg,
            Param::IzzKgm2 => s.platform.izz_kgm2,
            Param::ComXM | Param::ComYM => 0.0,
            Param::ThrustFactor(l) => act.and_then(|a| a.thrust_factors).map_or(1.0, |t| t[*l]),
            Param::OpenDelayS => act.map_or(0.0, |a| a.open_delay_s),
            Param::CloseDelayS => act.map_or(0.0, |a| a.close_delay_s),
            Param::LatencyS => f.measurement.as_ref().map_or(0.0, |m| m.latency_s),
            Param::ForceBiasXN => dist.map_or(0.0, |d| d.force_bias_in_body_n[0]),
            Param::ForceBiasYN => dist.map_or(0.0, |d| d.force_bias_in_body_n[1]),
            Param::TorqueBiasNm => dist.map_or(0.0, |d| d.torque_bias_nm),
            Param::TiltXRad => dist.map_or(0.0, |d| d.tilt_rad[0]),
            Param::TiltYRad => dist.map_or(0.0, |d| d.tilt_rad[1]),
        }
    }
}

/// Parses `--params`: names of the module table, comma separated, group names allowed;
/// duplicates are merged and the result is in the documented order.
pub fn parse_list(list: &str) -> Result<Vec<Param>, IdentError> {
    let all = Param::all();
    let mut out: Vec<Param> = Vec::new();
    for raw in list.split(',') {
        let name = raw.trim();
        if name.is_empty() {
            continue;
        }
        let group: Vec<Param> = match name {
            "thrust_factors" => (0..N_THRUSTERS).map(Param::ThrustFactor).collect(),
            "com" => vec![Param::ComXM, Param::ComYM],
            "force_bias" => vec![Param::ForceBiasXN, Param::ForceBiasYN],
            "tilt" => vec![Param::TiltXRad, Param::TiltYRad],
            _ => match all.iter().find(|p| p.name() == name) {
                Some(p) => vec![*p],
                None => {
                    return Err(IdentError::UnknownParam {
                        name: name.to_string(),
                        known: known_names(),
                    });
                }
            },
        };
        for p in group {
            if !out.contains(&p) {
                out.push(p);
            }
        }
    }
    if out.is_empty() {
        return Err(IdentError::UnknownParam {
            name: list.to_string(),
            known: known_names(),
        });
    }
    out.sort();
    Ok(out)
}

fn known_names() -> String {
    let mut v: Vec<String> = Param::all().iter().map(|p| p.name()).collect();
    v.extend(["thrust_factors", "com", "force_bias", "tilt"].map(String::from));
    v.join(", ")
}

/// The physical values of every parameter for one replay (the nominal ones except those
/// being fitted).
#[derive(Debug, Clone, PartialEq)]
pub struct Values {
    /// Unloaded total mass (kg).
    pub mass_kg: f64,
    /// Unloaded inertia about the body origin (kg m^2).
    pub izz_kgm2: f64,
    /// Unloaded centre of mass in the body frame (m).
    pub com_m: [f64; 2],
    /// Delivered over nominal thrust, T1 to T8.
    pub thrust_factors: [f64; N_THRUSTERS],
    /// Valve opening delay (s).
    pub open_delay_s: f64,
    /// Valve closing delay (s).
    pub close_delay_s: f64,
    /// Pose stamp latency against the commands (s).
    pub latency_s: f64,
    /// Constant body-frame force at the body origin (N).
    pub force_bias_in_body_n: [f64; 2],
    /// Constant torque (N m).
    pub torque_bias_nm: f64,
    /// Table tilt `[alpha_x, alpha_y]` (rad), as `disturbances.tilt_rad`.
    pub tilt_rad: [f64; 2],
    /// Whether the centre-of-mass ballast is modelled (the offset is fitted or nonzero).
    pub with_com: bool,
}

impl Values {
    /// The nominal values of `scenario`.
    pub fn nominal(s: &Scenario) -> Values {
        let mut v = Values {
            mass_kg: 0.0,
            izz_kgm2: 0.0,
            com_m: [0.0; 2],
            thrust_factors: [1.0; N_THRUSTERS],
            open_delay_s: 0.0,
            close_delay_s: 0.0,
            latency_s: 0.0,
            force_bias_in_body_n: [0.0; 2],
            torque_bias_nm: 0.0,
            tilt_rad: [0.0; 2],
            with_com: false,
        };
        for p in Param::all() {
            v.set(p, p.nominal(s));
        }
        // A fitted scenario carries a centre-of-mass offset as a ballast payload
        // (crate::replay::mass_model): fold it back into mass, inertia and offset.
        if let Some(b) = s
            .file
            .payloads
            .iter()
            .find(|p| p.name == crate::recording::COM_BALLAST)
        {
            let [px, py] = b.position_in_body_m;
            let r = match b.shape {
                slider_core::payload::PayloadShape::Disk { radius_m } => radius_m,
                slider_core::payload::PayloadShape::Box { .. } => 0.0,
            };
            let total = v.mass_kg + b.mass_kg;
            v.izz_kgm2 += b.mass_kg * (0.5 * r * r + px * px + py * py);
            v.com_m = [b.mass_kg * px / total, b.mass_kg * py / total];
            v.mass_kg = total;
            v.with_com = true;
        }
        v
    }

    /// The value of `p`.
    pub fn get(&self, p: Param) -> f64 {
        match p {
            Param::MassKg => self.mass_kg,
            Param::IzzKgm2 => self.izz_kgm2,
            Param::ComXM => self.com_m[0],
            Param::ComYM => self.com_m[1],
            Param::ThrustFactor(l) => self.thrust_factors[l],
            Param::OpenDelayS => self.open_delay_s,
            Param::CloseDelayS => self.close_delay_s,
            Param::LatencyS => self.latency_s,
            Param::ForceBiasXN => self.force_bias_in_body_n[0],
            Param::ForceBiasYN => self.force_bias_in_body_n[1],
            Param::TorqueBiasNm => self.torque_bias_nm,
            Param::TiltXRad => self.tilt_rad[0],
            Param::TiltYRad => self.tilt_rad[1],
        }
    }

    /// Sets `p` to `v` (unchecked; the fit clamps into [`Param::range`] first).
    pub fn set(&mut self, p: Param, v: f64) {
        match p {
            Param::MassKg => self.mass_kg = v,
            Param::IzzKgm2 => self.izz_kgm2 = v,
            Param::ComXM => self.com_m[0] = v,
            Param::ComYM => self.com_m[1] = v,
            Param::ThrustFactor(l) => self.thrust_factors[l] = v,
            Param::OpenDelayS => self.open_delay_s = v,
            Param::CloseDelayS => self.close_delay_s = v,
            Param::LatencyS => self.latency_s = v,
            Param::ForceBiasXN => self.force_bias_in_body_n[0] = v,
            Param::ForceBiasYN => self.force_bias_in_body_n[1] = v,
            Param::TorqueBiasNm => self.torque_bias_nm = v,
            Param::TiltXRad => self.tilt_rad[0] = v,
            Param::TiltYRad => self.tilt_rad[1] = v,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_groups_and_errors() {
        let p = parse_list("latency_s, mass_kg,thrust_factors,mass_kg").unwrap();
        assert_eq!(p.len(), 10);
        assert_eq!(p[0], Param::MassKg);
        assert_eq!(*p.last().unwrap(), Param::LatencyS);
        let e = parse_list("mass,izz_kgm2").unwrap_err();
        assert!(e.to_string().contains("`mass`") && e.to_string().contains("mass_kg"));
        assert!(parse_list(" , ").is_err());
        for p in Param::all() {
            assert_eq!(parse_list(&p.name()).unwrap(), vec![p]);
        }
    }
}
