//! The random streams of a run: every stochastic part of the twin draws from its own
//! ChaCha8 stream of the scenario's `seed`, so a run is reproducible from its scenario
//! alone and switching one imperfection on or off never changes the draws of another.
//!
//! Each source gets `ChaCha8Rng::seed_from_u64(seed)` with `set_stream(k)`, `k` its
//! [`Stream`] number below (stream 0 is left unused). Within a stream the draws are taken
//! in a fixed, documented order, and a source draws its numbers whether or not the
//! parameter that uses them is zero (for example the motion capture draws three normals
//! per sample even with zero noise), so that changing one parameter of a source does not
//! shift the draws of its other parameters.
//!
//! Gaussian numbers come from the Box-Muller transform written out in [`StdNormal`]
//! (no extra dependency), which is exact and always finite: `|z| <= sqrt(-2 ln 2^-53)`
//! (about 8.57).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The independent random streams of a run, by source.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Motion-capture pose noise: three standard normals per sample (x, y, theta), for
    /// every sample in capture order, dropped ones included.
    MocapNoise = 1,
    /// Motion-capture latency jitter: one number per sample (a uniform in [0, 1) or one
    /// standard normal, by jitter kind), every sample in capture order.
    MocapJitter = 2,
    /// Motion-capture dropped samples: one uniform in [0, 1) per sample, every sample in
    /// capture order.
    MocapDrop = 3,
    /// Thruster force scatter: eight standard normals, T1 to T8, once per run.
    ThrustScatter = 4,
    /// Ornstein-Uhlenbeck disturbance torque (`[disturbances.torque_ou]`): one standard
    /// normal per physics step, step 0 first (it starts the process), whatever `std_nm`.
    TorqueOu = 5,
    /// Ornstein-Uhlenbeck disturbance force (`[disturbances.force_ou]`): two standard
    /// normals per physics step (body x, then body y), step 0 first, whatever `std_n`.
    ForceOu = 6,
    /// Thruster misalignment (`actuators.misalignment_std_rad`): eight standard normals,
    /// T1 to T8, once per run, whatever the std.
    Misalignment = 7,
}

/// The generator of `stream` for a run with this `seed`.
pub fn stream_rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream as u64);
    rng
}

/// Standard normal numbers by the Box-Muller transform: two uniforms `u1 in (0, 1]`,
/// `u2 in [0, 1)` give `sqrt(-2 ln u1) (cos 2 pi u2, sin 2 pi u2)`; the sine half is kept
/// for the next call.
#[derive(Debug, Clone, Default)]
pub struct StdNormal {
    spare: Option<f64>,
}

impl StdNormal {
    /// A generator with no spare draw.
    pub fn new() -> Self {
        Self { spare: None }
    }

    /// One draw from N(0, 1); finite.
    pub fn sample(&mut self, rng: &mut ChaCha8Rng) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        let u1 = 1.0 - rng.random::<f64>(); // (0, 1]
        let u2 = rng.random::<f64>();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// A uniform draw in [0, 1).
pub fn uniform01(rng: &mut ChaCha8Rng) -> f64 {
    rng.random::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_and_repeat() {
        let a: Vec<f64> = {
            let mut r = stream_rng(7, Stream::MocapNoise);
            (0..4).map(|_| uniform01(&mut r)).collect()
        };
        let b: Vec<f64> = {
            let mut r = stream_rng(7, Stream::MocapNoise);
            (0..4).map(|_| uniform01(&mut r)).collect()
        };
        let c: Vec<f64> = {
            let mut r = stream_rng(7, Stream::MocapDrop);
            (0..4).map(|_| uniform01(&mut r)).collect()
        };
        assert_eq!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn box_muller_moments() {
        // 200 000 draws: the sample mean has std 1/sqrt(n) = 0.0022 and the sample variance
        // std sqrt(2/n) = 0.0032; 5 sigma bounds.
        let mut rng = stream_rng(1, Stream::ThrustScatter);
        let mut g = StdNormal::new();
        let n = 200_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let z = g.sample(&mut rng);
            assert!(z.is_finite());
            s1 += z;
            s2 += z * z;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 5.0 * 0.0023, "mean {mean}");
        assert!((var - 1.0).abs() < 5.0 * 0.0032, "var {var}");
    }
}
