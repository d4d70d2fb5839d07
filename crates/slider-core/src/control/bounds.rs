//! The time-varying error bounds of Eq. (6):
//! `b_i(t) = (rho_0i - rho_ssi) exp(-alpha_i t) + rho_ssi` and the same shape for the
//! rate bounds `b_di`, with their time derivatives (used by Eqs. 9-10 and the chi terms).

use serde::Deserialize;

use crate::msg::{BoundsNow, Vec3};

/// Parameters of Eq. (6), per state `[x, y, theta]`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoundsConfig {
    /// `rho_0i`: initial position/heading bounds `[m, m, rad]`.
    pub rho0: [f64; 3],
    /// `rho_ssi`: steady-state bounds `[m, m, rad]`.
    pub rho_ss: [f64; 3],
    /// `alpha_i`: convergence rates (1/s).
    pub alpha: [f64; 3],
    /// `rho_0di`: initial rate bounds `[m/s, m/s, rad/s]`.
    pub rho0_d: [f64; 3],
    /// `rho_ssdi`: steady-state rate bounds `[m/s, m/s, rad/s]`.
    pub rho_ss_d: [f64; 3],
    /// `alpha_di`: convergence rates of the rate bounds (1/s).
    pub alpha_d: [f64; 3],
}

impl BoundsConfig {
    /// The bounds and their derivatives at time `t_s` since the start of the run.
    pub fn at(&self, t_s: f64) -> BoundsNow {
        let mut out = BoundsNow {
            b: Vec3::zeros(),
            b_dot: Vec3::zeros(),
            bd: Vec3::zeros(),
            bd_dot: Vec3::zeros(),
        };
        for i in 0..3 {
            let ea = (-self.alpha[i] * t_s).exp();
            out.b[i] = (self.rho0[i] - self.rho_ss[i]) * ea + self.rho_ss[i];
            out.b_dot[i] = -self.alpha[i] * (self.rho0[i] - self.rho_ss[i]) * ea;
            let ed = (-self.alpha_d[i] * t_s).exp();
            out.bd[i] = (self.rho0_d[i] - self.rho_ss_d[i]) * ed + self.rho_ss_d[i];
            out.bd_dot[i] = -self.alpha_d[i] * (self.rho0_d[i] - self.rho_ss_d[i]) * ed;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_follow_eq6() {
        let c = BoundsConfig {
            rho0: [0.7, 0.7, 1.2],
            rho_ss: [0.07, 0.07, 0.4],
            alpha: [0.1; 3],
            rho0_d: [0.5, 0.5, 0.8],
            rho_ss_d: [0.15, 0.15, 0.25],
            alpha_d: [0.1; 3],
        };
        let b0 = c.at(0.0);
        assert_eq!(b0.b, Vec3::new(0.7, 0.7, 1.2));
        assert_eq!(b0.bd, Vec3::new(0.5, 0.5, 0.8));
        // At t = 10 s, exp(-1) = 0.36787944117
        let b = c.at(10.0);
        assert!((b.b.x - (0.63 * 0.367_879_441_171_442_3 + 0.07)).abs() < 1e-12);
        assert!((b.b_dot.x - (-0.1 * 0.63 * 0.367_879_441_171_442_3)).abs() < 1e-12);
        assert!((b.bd.z - (0.55 * 0.367_879_441_171_442_3 + 0.25)).abs() < 1e-12);
        // d/dt of b_d: -alpha_d (rho0_d - rho_ss_d) exp(-alpha_d t) = -0.1 x 0.35 x e^-1
        assert!((b.bd_dot.x - (-0.1 * 0.35 * 0.367_879_441_171_442_3)).abs() < 1e-12);
        assert!((b.bd_dot.z - (-0.1 * 0.55 * 0.367_879_441_171_442_3)).abs() < 1e-12);
        // and both derivatives are those of the bounds (central differences)
        let h = 1e-5;
        let (lo, hi) = (c.at(10.0 - h), c.at(10.0 + h));
        for i in 0..3 {
            assert!(((hi.b[i] - lo.b[i]) / (2.0 * h) - b.b_dot[i]).abs() < 1e-8);
            assert!(((hi.bd[i] - lo.bd[i]) / (2.0 * h) - b.bd_dot[i]).abs() < 1e-8);
        }
        // Far in the future the bounds are the steady-state ones.
        let inf = c.at(1e4);
        assert!((inf.b.y - 0.07).abs() < 1e-12 && inf.b_dot.y.abs() < 1e-12);
    }
}
