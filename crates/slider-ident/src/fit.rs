//! The fit: multiple shooting over windows, Levenberg-Marquardt (the
//! `levenberg-marquardt` crate, MINPACK's algorithm), finite-difference Jacobian,
//! identifiability from the Jacobian, standard errors and correlations at the optimum.
//!
//! Unknowns: the asked parameters (in units of [`Param::scale`], from their nominal
//! values) and, per window, the true state at its first row (offsets from the measured
//! pose in 1 mm / 1 mrad and from the logged velocity in 1 cm/s / 0.01 rad/s). Residual:
//! per row, measured minus replayed pose, the heading difference wrapped to (-pi, pi],
//! divided by [`SIGMA_POS_M`] and [`SIGMA_THETA_RAD`]. Jacobian: forward differences with
//! the step [`FD_STEP`] in those units (a global parameter re-simulates every window, a
//! window state only its window); the windows run in parallel (rayon).
//!
//! Identifiability: the Jacobian's global columns with the window states eliminated (the
//! Schur complement `S` of `J^T J`), normalised to unit diagonal; an eigenvalue below
//! [`RANK_TOL`]^2 of the largest (a singular value below `RANK_TOL` of the largest) is a
//! direction the recording cannot see. The parameters with a component above 0.1 in it
//! are reported unidentifiable, held at their nominal values and left out of the fit
//! (scaling mass, inertia, the eight thrust factors and the biases alike gives the same
//! motion: that set always has such a direction).
//!
//! Standard errors: `sigma^2 S^-1` at the optimum with `sigma^2 = RSS / (m - n)` (all
//! unknowns counted), in physical units; the correlation matrix is its normalised form.

use std::cell::RefCell;

use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra34::storage::Owned;
use nalgebra34::{DMatrix, DVector, Dyn, SymmetricEigen};
use rayon::prelude::*;

use slider_core::control::wrap_angle;

use crate::IdentError;
use crate::params::{Param, Values};
use crate::recording::Recording;
use crate::replay::{Pulses, Replay, commanded_pulses};

/// Residual scale of a position (m).
pub const SIGMA_POS_M: f64 = 1e-3;
/// Residual scale of a heading (rad).
pub const SIGMA_THETA_RAD: f64 = 2e-3;
/// Finite-difference step in the optimiser's units (a thousandth of a parameter's scale).
pub const FD_STEP: f64 = 1e-3;
/// Smallest singular value, relative to the largest, of the normalised reduced Jacobian
/// that counts as seen.
pub const RANK_TOL: f64 = 1e-4;
/// Default window length (s).
pub const DEFAULT_WINDOW_S: f64 = 3.0;
/// Scales of a window's initial-state unknowns: pose (m, m, rad), velocity (m/s, m/s, rad/s).
const STATE_SCALE: [f64; 6] = [1e-3, 1e-3, 1e-3, 1e-2, 1e-2, 1e-2];

/// What to fit and how.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The parameters to fit, in the documented order ([`crate::parse_list`]).
    pub params: Vec<Param>,
    /// Window length (s), at least two rows and within [0.5, 30] s.
    pub window_s: f64,
}

/// Where the fit is, for a progress bar: `done` of `total` simulations of the whole
/// recording (an estimate: the optimiser decides how many it needs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// What is being computed: `identifiability`, `fit` or `standard errors`.
    pub stage: &'static str,
    /// Simulations done so far.
    pub done: usize,
    /// Simulations the fit is expected to need.
    pub total: usize,
}

/// A direction of the parameters the recording cannot see.
#[derive(Debug, Clone, PartialEq)]
pub struct NullDirection {
    /// Singular value relative to the largest.
    pub singular_value_ratio: f64,
    /// The parameters in it with their components (unit vector in the normalised units).
    pub components: Vec<(Param, f64)>,
}

/// One fitted parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// The parameter.
    pub param: Param,
    /// Its value in the recording's scenario (its unit: the parameter's name's suffix).
    pub nominal: f64,
    /// The fitted value (same unit).
    pub value: f64,
    /// Its standard error from the Gauss-Newton covariance at the fit (same unit).
    pub std_error: f64,
}

/// The result of [`identify`].
#[derive(Debug, Clone)]
pub struct Identification {
    /// The parameters asked for.
    pub asked: Vec<Param>,
    /// The fitted ones (asked and identifiable).
    pub estimates: Vec<Estimate>,
    /// Asked but not identifiable, held at the nominal value.
    pub unidentifiable: Vec<(Param, f64)>,
    /// The directions the recording cannot see, at the nominal point.
    pub null_directions: Vec<NullDirection>,
    /// Singular values of the normalised reduced Jacobian at the nominal point (asked
    /// parameters, documented order), relative to the largest.
    pub singular_values: Vec<f64>,
    /// Correlation matrix of the fitted parameters (order of `estimates`).
    pub correlation: Vec<Vec<f64>>,
    /// Every parameter's nominal value.
    pub nominal: Values,
    /// The values after the fit (nominal where not fitted).
    pub fitted: Values,
    /// The shooting windows, rows `[k0, k1)`.
    pub windows: Vec<(usize, usize)>,
    /// Window length asked (s).
    pub window_s: f64,
    /// Per row, measured minus replayed `[x m, y m, theta rad]` at the start and at the end.
    pub residual_before: Vec<[f64; 3]>,
    /// The same after the fit.
    pub residual_after: Vec<[f64; 3]>,
    /// RMS of `residual_before` per component (m, m, rad).
    pub rms_before: [f64; 3],
    /// RMS of `residual_after` per component (m, m, rad).
    pub rms_after: [f64; 3],
    /// Levenberg-Marquardt's termination status.
    pub termination: String,
    /// Residual evaluations the optimiser made.
    pub evaluations: usize,
}

/// The measured state at each window's first row.
fn measured_starts(rec: &Recording, windows: &[(usize, usize)]) -> Vec<[f64; 6]> {
    windows
        .iter()
        .map(|&(k0, _)| {
            let (p, v) = (rec.pose[k0], rec.vel[k0]);
            [p[0], p[1], p[2], v[0], v[1], v[2]]
        })
        .collect()
}

struct Setup<'a> {
    rec: &'a Recording,
    cmd: Pulses,
    windows: Vec<(usize, usize)>,
    starts: Vec<[f64; 6]>,
    nominal: Values,
    free: Vec<Param>,
    scales: Vec<f64>,
}

impl Setup<'_> {
    fn n_global(&self) -> usize {
        self.free.len()
    }
    fn n_unknowns(&self) -> usize {
        self.free.len() + 6 * self.windows.len()
    }
    fn n_residuals(&self) -> usize {
        3 * self.rec.len()
    }

    fn values(&self, x: &DVector<f64>) -> Values {
        let mut v = self.nominal.clone();
        for (i, p) in self.free.iter().enumerate() {
            let nom = self.nominal.get(*p);
            let (lo, hi) = p.range(nom);
            v.set(*p, (nom + x[i] * self.scales[i]).clamp(lo, hi));
        }
        if self
            .free
            .iter()
            .any(|p| matches!(p, Param::ComXM | Param::ComYM))
        {
            v.with_com = true;
        }
        v
    }

    fn start(&self, x: &DVector<f64>, w: usize) -> [f64; 6] {
        let g = self.n_global();
        std::array::from_fn(|i| self.starts[w][i] + x[g + 6 * w + i] * STATE_SCALE[i])
    }

    /// Weighted residuals of window `w`.
    fn window_residual(
        &self,
        replay: &Replay,
        w: usize,
        init: &[f64; 6],
    ) -> Result<Vec<f64>, IdentError> {
        let (k0, k1) = self.windows[w];
        let pred = replay.window(k0, k1, init)?;
        let mut r = Vec::with_capacity(3 * (k1 - k0));
        for (i, p) in pred.iter().enumerate() {
            let m = self.rec.pose[k0 + i];
            r.push((m[0] - p[0]) / SIGMA_POS_M);
            r.push((m[1] - p[1]) / SIGMA_POS_M);
            r.push(wrap_angle(m[2] - p[2]) / SIGMA_THETA_RAD);
        }
        Ok(r)
    }

    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, IdentError> {
        let values = self.values(x);
        let replay = Replay::new(self.rec, &self.cmd, &values)?;
        let parts: Result<Vec<Vec<f64>>, IdentError> = (0..self.windows.len())
            .into_par_iter()
            .map(|w| self.window_residual(&replay, w, &self.start(x, w)))
            .collect();
        Ok(DVector::from_iterator(
            self.n_residuals(),
            parts?.into_iter().flatten(),
        ))
    }

    fn jacobian(&self, x: &DVector<f64>, r0: &DVector<f64>) -> Result<DMatrix<f64>, IdentError> {
        let (m, n, g) = (self.n_residuals(), self.n_unknowns(), self.n_global());
        let mut jac = DMatrix::zeros(m, n);
        for i in 0..g {
            let mut xi = x.clone();
            xi[i] += FD_STEP;
            let ri = self.residuals(&xi)?;
            jac.set_column(i, &((ri - r0) / FD_STEP));
        }
        let values = self.values(x);
        let replay = Replay::new(self.rec, &self.cmd, &values)?;
        let blocks: Result<Vec<Vec<Vec<f64>>>, IdentError> = (0..self.windows.len())
            .into_par_iter()
            .map(|w| {
                let base = self.start(x, w);
                (0..6)
                    .map(|i| {
                        let mut s = base;
                        s[i] += FD_STEP * STATE_SCALE[i];
                        self.window_residual(&replay, w, &s)
                    })
                    .collect()
            })
            .collect();
        for (w, cols) in blocks?.into_iter().enumerate() {
            let row0 = 3 * self.windows[w].0;
            for (i, col) in cols.into_iter().enumerate() {
                for (k, v) in col.into_iter().enumerate() {
                    jac[(row0 + k, g + 6 * w + i)] = (v - r0[row0 + k]) / FD_STEP;
                }
            }
        }
        Ok(jac)
    }

    /// The Schur complement of `J^T J` on the global unknowns (window states eliminated).
    fn reduced_normal(&self, jac: &DMatrix<f64>) -> DMatrix<f64> {
        let g = self.n_global();
        let jg = jac.columns(0, g);
        let mut s = jg.transpose() * jg;
        for (w, &(k0, k1)) in self.windows.iter().enumerate() {
            let rows = 3 * (k1 - k0);
            let jw = jac.view((3 * k0, g + 6 * w), (rows, 6));
            let jgw = jac.view((3 * k0, 0), (rows, g));
            let nww = jw.transpose() * jw;
            let ngw = jgw.transpose() * jw;
            if let Some(inv) = nww.clone().try_inverse() {
                s -= &ngw * inv * ngw.transpose();
            } else {
                let pinv = nww
                    .pseudo_inverse(1e-12)
                    .unwrap_or_else(|_| DMatrix::zeros(6, 6));
                s -= &ngw * pinv * ngw.transpose();
            }
        }
        s
    }
}

/// Normalised eigen-analysis of a reduced normal matrix: (singular values relative to
/// the largest, descending; the null directions below [`RANK_TOL`]).
fn rank_analysis(s: &DMatrix<f64>, free: &[Param]) -> (Vec<f64>, Vec<NullDirection>) {
    let n = s.nrows();
    if n == 0 {
        return (Vec::new(), Vec::new());
    }
    let d: Vec<f64> = (0..n).map(|i| 1.0 / s[(i, i)].max(1e-300).sqrt()).collect();
    let c = DMatrix::from_fn(n, n, |i, j| s[(i, j)] * d[i] * d[j]);
    let eig = SymmetricEigen::new(c);
    let lmax = eig
        .eigenvalues
        .iter()
        .cloned()
        .fold(0.0, f64::max)
        .max(1e-300);
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|a, b| eig.eigenvalues[*b].total_cmp(&eig.eigenvalues[*a]));
    let svs: Vec<f64> = order
        .iter()
        .map(|&i| (eig.eigenvalues[i].max(0.0) / lmax).sqrt())
        .collect();
    let mut nulls = Vec::new();
    for &i in &order {
        let ratio = (eig.eigenvalues[i].max(0.0) / lmax).sqrt();
        if ratio < RANK_TOL {
            let v = eig.eigenvectors.column(i);
            let components = (0..n)
                .filter(|&j| v[j].abs() > 0.1)
                .map(|j| (free[j], v[j]))
                .collect();
            nulls.push(NullDirection {
                singular_value_ratio: ratio,
                components,
            });
        }
    }
    (svs, nulls)
}

fn rows_of(r: &DVector<f64>) -> Vec<[f64; 3]> {
    r.as_slice()
        .chunks(3)
        .map(|c| {
            [
                c[0] * SIGMA_POS_M,
                c[1] * SIGMA_POS_M,
                c[2] * SIGMA_THETA_RAD,
            ]
        })
        .collect()
}

/// RMS of each component of rows.
pub fn rms(rows: &[[f64; 3]]) -> [f64; 3] {
    let n = rows.len().max(1) as f64;
    std::array::from_fn(|i| (rows.iter().map(|r| r[i] * r[i]).sum::<f64>() / n).sqrt())
}

struct Problem<'a, 'b> {
    setup: &'b Setup<'a>,
    x: DVector<f64>,
    cache: RefCell<Option<DVector<f64>>>,
    error: RefCell<Option<IdentError>>,
    progress: RefCell<&'b mut dyn FnMut(Progress)>,
    sims: RefCell<usize>,
    total: usize,
}

impl Problem<'_, '_> {
    fn tick(&self, n: usize, stage: &'static str) {
        let mut s = self.sims.borrow_mut();
        *s += n;
        let done = (*s).min(self.total);
        (self.progress.borrow_mut())(Progress {
            stage,
            done,
            total: self.total,
        });
    }
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_, '_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, x: &DVector<f64>) {
        self.x.copy_from(x);
        *self.cache.borrow_mut() = None;
    }

    fn params(&self) -> DVector<f64> {
        self.x.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        if let Some(r) = self.cache.borrow().as_ref() {
            return Some(r.clone());
        }
        self.tick(1, "fit");
        match self.setup.residuals(&self.x) {
            Ok(r) => {
                *self.cache.borrow_mut() = Some(r.clone());
                Some(r)
            }
            Err(e) => {
                *self.error.borrow_mut() = Some(e);
                None
            }
        }
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let r0 = self.residuals()?;
        self.tick(self.setup.n_global() + 6, "fit");
        match self.setup.jacobian(&self.x, &r0) {
            Ok(j) => Some(j),
            Err(e) => {
                *self.error.borrow_mut() = Some(e);
                None
            }
        }
    }
}

/// Levenberg-Marquardt from the nominal point (all unknowns zero).
fn minimise(
    setup: &Setup,
    progress: &mut dyn FnMut(Progress),
    sims: &mut usize,
    total: usize,
) -> Result<(DVector<f64>, String, usize), IdentError> {
    let problem = Problem {
        setup,
        x: DVector::zeros(setup.n_unknowns()),
        cache: RefCell::new(None),
        error: RefCell::new(None),
        progress: RefCell::new(progress),
        sims: RefCell::new(*sims),
        total,
    };
    let lm = LevenbergMarquardt::new()
        .with_ftol(1e-8)
        .with_xtol(1e-8)
        .with_patience(1);
    let (problem, report) = lm.minimize(problem);
    if let Some(e) = problem.error.into_inner() {
        return Err(e);
    }
    if report.termination.was_usage_issue() {
        return Err(IdentError::Optimiser {
            what: format!("{:?}", report.termination),
        });
    }
    *sims = problem.sims.into_inner();
    Ok((
        problem.x,
        format!("{:?}", report.termination),
        report.number_of_evaluations,
    ))
}

/// How well the twin with `values` can follow the recording: every window's initial
/// state fitted (the same multiple shooting as [`identify`], no parameter free), then
/// per row measured minus replayed pose. The fair comparison of two parameter sets: each
/// gets its best window starts, so the noise of the measured starts does not count.
pub fn tracking_residuals(
    rec: &Recording,
    values: &Values,
    window_s: f64,
) -> Result<Vec<[f64; 3]>, IdentError> {
    let windows = rec.windows(window_s);
    let setup = Setup {
        rec,
        cmd: commanded_pulses(rec),
        starts: measured_starts(rec, &windows),
        windows,
        nominal: values.clone(),
        free: Vec::new(),
        scales: Vec::new(),
    };
    let mut sims = 0;
    let (x, _, _) = minimise(&setup, &mut |_| {}, &mut sims, 1)?;
    Ok(rows_of(&setup.residuals(&x)?))
}

/// Fits `opts.params` to `rec` (module doc). `progress` is called after each simulation
/// batch.
pub fn identify(
    rec: &Recording,
    opts: &Options,
    progress: &mut dyn FnMut(Progress),
) -> Result<Identification, IdentError> {
    if !(opts.window_s.is_finite() && (0.5..=30.0).contains(&opts.window_s)) {
        return Err(IdentError::BadOption {
            what: format!("--window = {} s must be within [0.5, 30] s", opts.window_s),
        });
    }
    let windows = rec.windows(opts.window_s);
    let nominal = Values::nominal(&rec.scenario);
    let mut setup = Setup {
        rec,
        cmd: commanded_pulses(rec),
        starts: measured_starts(rec, &windows),
        windows,
        nominal: nominal.clone(),
        free: opts.params.clone(),
        scales: opts
            .params
            .iter()
            .map(|p| p.scale(nominal.get(*p)))
            .collect(),
    };
    if setup.n_residuals() <= setup.n_unknowns() {
        return Err(IdentError::TooShort {
            rows: rec.len(),
            need: setup.n_unknowns() / 3 + 1,
        });
    }
    let n_g = setup.n_global();
    // The optimiser rarely needs more than ~12 Jacobians; the bar's total is that estimate.
    let total = 1 + 12 * (n_g + 7) + 2 * (n_g + 7);
    let mut sims = 0usize;
    let report =
        |stage: &'static str, n: usize, sims: &mut usize, progress: &mut dyn FnMut(Progress)| {
            *sims += n;
            progress(Progress {
                stage,
                done: (*sims).min(total),
                total,
            });
        };

    // Identifiability at the nominal point.
    let x0 = DVector::zeros(setup.n_unknowns());
    let r_before = setup.residuals(&x0)?;
    let j0 = setup.jacobian(&x0, &r_before)?;
    report("identifiability", n_g + 7, &mut sims, progress);
    let s0 = setup.reduced_normal(&j0);
    let (singular_values, null_directions) = rank_analysis(&s0, &setup.free);
    let mut held: Vec<Param> = Vec::new();
    for nd in &null_directions {
        for (p, _) in &nd.components {
            if !held.contains(p) {
                held.push(*p);
            }
        }
    }
    held.sort();
    let unidentifiable: Vec<(Param, f64)> = held.iter().map(|p| (*p, nominal.get(*p))).collect();
    let keep: Vec<usize> = (0..n_g)
        .filter(|i| !held.contains(&setup.free[*i]))
        .collect();
    setup.free = keep.iter().map(|&i| setup.free[i]).collect();
    setup.scales = keep.iter().map(|&i| setup.scales[i]).collect();

    // The fit.
    let (x, termination, evaluations) = minimise(&setup, progress, &mut sims, total)?;
    let r_after = setup.residuals(&x)?;
    let j1 = setup.jacobian(&x, &r_after)?;
    report("standard errors", setup.n_global() + 7, &mut sims, progress);
    let s1 = setup.reduced_normal(&j1);
    let dof = (setup.n_residuals() - setup.n_unknowns()).max(1) as f64;
    let sigma2 = r_after.norm_squared() / dof;
    let g = setup.n_global();
    let cov = if g > 0 {
        s1.clone()
            .try_inverse()
            .or_else(|| s1.pseudo_inverse(1e-14).ok())
            .unwrap_or_else(|| DMatrix::zeros(g, g))
            * sigma2
    } else {
        DMatrix::zeros(0, 0)
    };
    let fitted = setup.values(&x);
    let estimates = setup
        .free
        .iter()
        .enumerate()
        .map(|(i, p)| Estimate {
            param: *p,
            nominal: nominal.get(*p),
            value: fitted.get(*p),
            std_error: cov[(i, i)].max(0.0).sqrt() * setup.scales[i],
        })
        .collect();
    let correlation = (0..g)
        .map(|i| {
            (0..g)
                .map(|j| {
                    let d = (cov[(i, i)] * cov[(j, j)]).sqrt();
                    if d > 0.0 && d.is_finite() {
                        (cov[(i, j)] / d).clamp(-1.0, 1.0)
                    } else if i == j {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    let residual_before = rows_of(&r_before);
    let residual_after = rows_of(&r_after);
    Ok(Identification {
        asked: opts.params.clone(),
        estimates,
        unidentifiable,
        null_directions,
        singular_values,
        correlation,
        nominal,
        fitted,
        windows: setup.windows.clone(),
        window_s: opts.window_s,
        rms_before: rms(&residual_before),
        rms_after: rms(&residual_after),
        residual_before,
        residual_after,
        termination,
        evaluations,
    })
}

/// Open-loop replay error of `values` in windows from the *measured* states (no state
/// fitted): per row, measured minus replayed pose. The same rule for any two parameter
/// sets, so their RMS can be compared.
pub fn replay_residuals(
    rec: &Recording,
    values: &Values,
    window_s: f64,
) -> Result<Vec<[f64; 3]>, IdentError> {
    let windows = rec.windows(window_s);
    let starts = measured_starts(rec, &windows);
    let cmd = commanded_pulses(rec);
    let replay = Replay::new(rec, &cmd, values)?;
    let parts: Result<Vec<Vec<[f64; 3]>>, IdentError> = windows
        .par_iter()
        .zip(&starts)
        .map(|(&(k0, k1), s)| {
            let pred = replay.window(k0, k1, s)?;
            Ok(pred
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let m = rec.pose[k0 + i];
                    [m[0] - p[0], m[1] - p[1], wrap_angle(m[2] - p[2])]
                })
                .collect())
        })
        .collect();
    Ok(parts?.into_iter().flatten().collect())
}
