//! The one search every tuned or fitted parameter goes through: a full-factorial grid,
//! evenly spaced in log10 over each parameter's range, evaluated in parallel, then
//! Nelder-Mead (argmin) in log10 space started from the best grid point; the best point
//! is rounded to `significant_digits` and evaluated again, and that is the result.
//!
//! Inputs: the parameters' ranges (positive numbers; searched in log10), the options and a
//! cost function. Output: the best point, every grid point with its cost, the number of
//! evaluations, and whether Nelder-Mead met its tolerance before its iteration cap.
//!
//! The Nelder-Mead points are clamped into the ranges before the cost is evaluated, so
//! the search never leaves them. A non-finite cost counts as [`FAILED_COST`]. The grid is
//! evaluated with rayon in index order and the best is the first lowest, so the search is
//! deterministic for a deterministic cost.

use argmin::core::{CostFunction, Error as ArgminError, Executor, State, TerminationStatus};
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;

/// The cost given to a point whose cost is not a finite number (a failed run).
pub const FAILED_COST: f64 = 1e6;

/// One searched parameter: a positive range, searched in log10.
#[derive(Debug, Clone, PartialEq)]
pub struct LogRange {
    /// Lower end, positive.
    pub lo: f64,
    /// Upper end, at least `lo`.
    pub hi: f64,
}

/// How the search runs.
#[derive(Debug, Clone, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SearchOptions {
    /// Grid points per decade of each range (the range's ends are grid points).
    pub grid_per_decade: f64,
    /// Nelder-Mead iteration cap.
    pub max_iterations: u64,
    /// Nelder-Mead stops when the standard deviation of the costs at the simplex's
    /// vertices is below this.
    pub cost_sd_tolerance: f64,
    /// Size of the initial simplex's edges, in decades.
    pub initial_step_decades: f64,
    /// The best point is rounded to this many significant digits (kept inside the
    /// ranges) and evaluated again; that point and its cost are the result.
    #[serde(default = "default_digits")]
    pub significant_digits: u32,
}

fn default_digits() -> u32 {
    3
}

/// `x` rounded to `digits` significant digits.
pub fn round_significant(x: f64, digits: u32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = x.abs().log10().floor() as i32 - (digits as i32 - 1);
    // Through the decimal text, so that the value is the shortest number with those digits.
    let scaled = (x / 10f64.powi(e)).round();
    format!("{scaled}e{e}").parse().unwrap_or(x)
}

/// A point and its cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluated {
    /// The point, one value per parameter.
    pub x: Vec<f64>,
    /// Its cost.
    pub cost: f64,
}

/// What the search found.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    /// The best point, rounded to `significant_digits`, and its cost.
    pub best: Evaluated,
    /// Every grid point in grid order (last parameter fastest).
    pub grid: Vec<Evaluated>,
    /// Cost evaluations, grid included.
    pub evaluations: usize,
    /// Nelder-Mead iterations.
    pub iterations: u64,
    /// Nelder-Mead met `cost_sd_tolerance` before `max_iterations`.
    pub converged: bool,
}

/// A bad search set-up.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SearchError {
    /// An option or range is out of its rule.
    #[error("search: `{key}` = {value} must be {what}")]
    Invalid {
        /// The option or range.
        key: String,
        /// Its value.
        value: String,
        /// What it must be.
        what: String,
    },
    /// argmin's Nelder-Mead returned an error; its message.
    #[error("search: Nelder-Mead failed: {0}")]
    Solver(String),
}

fn invalid(key: &str, value: f64, what: &str) -> SearchError {
    SearchError::Invalid {
        key: key.into(),
        value: value.to_string(),
        what: what.into(),
    }
}

impl SearchOptions {
    /// Checks every option.
    pub fn validate(&self) -> Result<(), SearchError> {
        if !(self.grid_per_decade.is_finite()
            && self.grid_per_decade > 0.0
            && self.grid_per_decade <= 20.0)
        {
            return Err(invalid(
                "grid_per_decade",
                self.grid_per_decade,
                "in (0, 20]",
            ));
        }
        if self.max_iterations > 10_000 {
            return Err(invalid(
                "max_iterations",
                self.max_iterations as f64,
                "at most 10000",
            ));
        }
        if !(self.cost_sd_tolerance.is_finite() && self.cost_sd_tolerance > 0.0) {
            return Err(invalid(
                "cost_sd_tolerance",
                self.cost_sd_tolerance,
                "a finite number greater than zero",
            ));
        }
        if !(1..=15).contains(&self.significant_digits) {
            return Err(invalid(
                "significant_digits",
                self.significant_digits as f64,
                "in 1..=15",
            ));
        }
        if !(self.initial_step_decades.is_finite()
            && self.initial_step_decades > 0.0
            && self.initial_step_decades <= 5.0)
        {
            return Err(invalid(
                "initial_step_decades",
                self.initial_step_decades,
                "in (0, 5]",
            ));
        }
        Ok(())
    }
}

/// The grid of one range: `n + 1` points evenly spaced in log10 from `lo` to `hi`, with
/// `n = max(1, round(decades * per_decade))` (a single point when `lo == hi`).
pub fn log_grid(r: &LogRange, per_decade: f64) -> Vec<f64> {
    let (a, b) = (r.lo.log10(), r.hi.log10());
    if a == b {
        return vec![r.lo];
    }
    let n = ((b - a) * per_decade).round().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            if k == 0 {
                r.lo
            } else if k == n {
                r.hi
            } else {
                10f64.powf(a + (b - a) * k as f64 / n as f64)
            }
        })
        .collect()
}

fn finite_or_failed(c: f64) -> f64 {
    if c.is_finite() { c } else { FAILED_COST }
}

#[derive(Clone)]
struct LogProblem<'a> {
    lo: Vec<f64>,
    hi: Vec<f64>,
    log_lo: Vec<f64>,
    log_hi: Vec<f64>,
    cost: &'a (dyn Fn(&[f64]) -> f64 + Sync),
    count: &'a std::sync::atomic::AtomicUsize,
}

impl LogProblem<'_> {
    /// The point of log10 coordinates `u`, clamped into the ranges (an end is the range's
    /// own number, not a power of ten rounded).
    fn point(&self, u: &[f64]) -> Vec<f64> {
        u.iter()
            .enumerate()
            .map(|(d, &v)| {
                let (lo, hi) = (self.log_lo[d], self.log_hi[d]);
                if v.is_nan() || v <= lo {
                    self.lo[d]
                } else if v >= hi {
                    self.hi[d]
                } else {
                    10f64.powf(v)
                }
            })
            .collect()
    }
}

impl CostFunction for LogProblem<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, u: &Self::Param) -> Result<f64, ArgminError> {
        self.count
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok(finite_or_failed((self.cost)(&self.point(u))))
    }
}

/// `best` rounded to the significant digits (inside the ranges) and its cost there; the
/// second value is the number of evaluations made (0 when rounding changed nothing).
fn rounded(
    best: Evaluated,
    ranges: &[LogRange],
    opts: &SearchOptions,
    cost: &(dyn Fn(&[f64]) -> f64 + Sync),
) -> (Evaluated, usize) {
    let x: Vec<f64> = best
        .x
        .iter()
        .zip(ranges)
        .map(|(&v, r)| round_significant(v, opts.significant_digits).clamp(r.lo, r.hi))
        .collect();
    if x == best.x {
        return (best, 0);
    }
    let c = finite_or_failed(cost(&x));
    (Evaluated { x, cost: c }, 1)
}

/// Grid, then Nelder-Mead, then rounding (see the module doc). `cost` must be safe to call from
/// several threads at once.
pub fn search(
    ranges: &[LogRange],
    opts: &SearchOptions,
    cost: &(dyn Fn(&[f64]) -> f64 + Sync),
) -> Result<SearchResult, SearchError> {
    opts.validate()?;
    if ranges.is_empty() {
        return Err(invalid("parameters", 0.0, "at least one parameter"));
    }
    for (i, r) in ranges.iter().enumerate() {
        if !(r.lo.is_finite() && r.lo > 0.0) {
            return Err(invalid(
                &format!("parameters[{i}].lo"),
                r.lo,
                "a finite number greater than zero",
            ));
        }
        if !(r.hi.is_finite() && r.hi >= r.lo) {
            return Err(invalid(
                &format!("parameters[{i}].hi"),
                r.hi,
                "finite and at least `lo`",
            ));
        }
    }
    // The full-factorial grid, last parameter fastest.
    let axes: Vec<Vec<f64>> = ranges
        .iter()
        .map(|r| log_grid(r, opts.grid_per_decade))
        .collect();
    let total: usize = axes.iter().map(Vec::len).product();
    if total > 100_000 {
        return Err(invalid("grid points", total as f64, "at most 100000"));
    }
    let points: Vec<Vec<f64>> = (0..total)
        .map(|mut k| {
            let mut x = vec![0.0; axes.len()];
            for (d, axis) in axes.iter().enumerate().rev() {
                x[d] = axis[k % axis.len()];
                k /= axis.len();
            }
            x
        })
        .collect();
    let grid: Vec<Evaluated> = points
        .into_par_iter()
        .map(|x| {
            let c = finite_or_failed(cost(&x));
            Evaluated { x, cost: c }
        })
        .collect();
    let mut best = grid[0].clone();
    for g in &grid[1..] {
        if g.cost < best.cost {
            best = g.clone();
        }
    }
    let count = std::sync::atomic::AtomicUsize::new(0);
    let problem = LogProblem {
        lo: ranges.iter().map(|r| r.lo).collect(),
        hi: ranges.iter().map(|r| r.hi).collect(),
        log_lo: ranges.iter().map(|r| r.lo.log10()).collect(),
        log_hi: ranges.iter().map(|r| r.hi.log10()).collect(),
        cost,
        count: &count,
    };
    // A range of one point has nothing to refine.
    let free: Vec<usize> = (0..ranges.len())
        .filter(|&d| problem.log_hi[d] > problem.log_lo[d])
        .collect();
    if free.is_empty() || opts.max_iterations == 0 {
        let (best, extra) = rounded(best, ranges, opts, cost);
        return Ok(SearchResult {
            best,
            evaluations: grid.len() + extra,
            grid,
            iterations: 0,
            converged: free.is_empty(),
        });
    }
    let u0: Vec<f64> = best.x.iter().map(|v| v.log10()).collect();
    let mut simplex = vec![u0.clone()];
    for &d in &free {
        let mut u = u0.clone();
        let step = opts.initial_step_decades;
        // Step inwards when the best grid point is at the top of its range.
        u[d] = if u0[d] + step <= problem.log_hi[d] {
            u0[d] + step
        } else {
            u0[d] - step
        };
        simplex.push(u);
    }
    // Parameters without room stay where the grid put them (their coordinate never
    // moves: every vertex has the same value).
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(opts.cost_sd_tolerance)
        .map_err(|e| SearchError::Solver(e.to_string()))?;
    let res = Executor::new(problem.clone(), solver)
        .configure(|s| s.max_iters(opts.max_iterations))
        .run()
        .map_err(|e| SearchError::Solver(e.to_string()))?;
    let state = res.state();
    let converged = matches!(
        state.get_termination_status(),
        TerminationStatus::Terminated(argmin::core::TerminationReason::SolverConverged)
    );
    let iterations = state.get_iter();
    let nm_best = state.get_best_param().map(|u| Evaluated {
        x: problem.point(u),
        cost: state.get_best_cost(),
    });
    let evaluations = grid.len() + count.load(std::sync::atomic::Ordering::Relaxed);
    if let Some(b) = nm_best
        && b.cost < best.cost
    {
        best = b;
    }
    let (best, extra) = rounded(best, ranges, opts, cost);
    Ok(SearchResult {
        best,
        grid,
        evaluations: evaluations + extra,
        iterations,
        converged,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts() -> SearchOptions {
        SearchOptions {
            grid_per_decade: 1.0,
            max_iterations: 200,
            cost_sd_tolerance: 1e-12,
            initial_step_decades: 0.5,
            significant_digits: 15,
        }
    }

    #[test]
    fn log_grid_has_its_ends_and_even_log_spacing() {
        let g = log_grid(&LogRange { lo: 1e-3, hi: 1e10 }, 1.0);
        assert_eq!(g.len(), 14);
        assert_eq!(g[0], 1e-3);
        assert_eq!(g[13], 1e10);
        for w in g.windows(2) {
            assert!((w[1].log10() - w[0].log10() - 1.0).abs() < 1e-12);
        }
        assert_eq!(log_grid(&LogRange { lo: 2.0, hi: 2.0 }, 3.0), vec![2.0]);
    }

    #[test]
    fn finds_a_known_optimum_off_the_grid() {
        // (log10 x - 3.3)^2: the minimum is at x = 10^3.3 = 1995.26, between grid points
        // 1e3 and 1e4; Nelder-Mead must reach it to 1e-4 decades.
        let f = |x: &[f64]| (x[0].log10() - 3.3).powi(2);
        let r = search(&[LogRange { lo: 1e-3, hi: 1e10 }], &opts(), &f).unwrap();
        assert!(r.converged);
        assert!((r.best.x[0].log10() - 3.3).abs() < 1e-4, "{:?}", r.best);
        assert_eq!(r.grid.len(), 14);
        assert!(r.evaluations > 14);
    }

    #[test]
    fn finds_a_known_optimum_in_two_dimensions_and_respects_the_ranges() {
        // Minimum of (log x - log 0.7)^2 + 2 (log y - log 4)^2 at (0.7, 4); a second case
        // whose unconstrained minimum (y = 1e3) lies outside the range ends at its edge.
        let f = |x: &[f64]| {
            (x[0].log10() - 0.7f64.log10()).powi(2) + 2.0 * (x[1].log10() - 4f64.log10()).powi(2)
        };
        let ranges = [
            LogRange { lo: 0.1, hi: 10.0 },
            LogRange { lo: 0.1, hi: 10.0 },
        ];
        let r = search(&ranges, &opts(), &f).unwrap();
        assert!((r.best.x[0] / 0.7 - 1.0).abs() < 1e-3, "{:?}", r.best);
        assert!((r.best.x[1] / 4.0 - 1.0).abs() < 1e-3, "{:?}", r.best);
        let g = |x: &[f64]| (x[1].log10() - 3.0).powi(2) + (x[0].log10()).powi(2);
        let r = search(&ranges, &opts(), &g).unwrap();
        assert!(
            r.best.x[1] <= 10.0 && (r.best.x[1] - 10.0).abs() < 1e-6,
            "{:?}",
            r.best
        );
    }

    #[test]
    fn a_failed_cost_never_wins_and_a_capped_search_says_it_did_not_converge() {
        let f = |x: &[f64]| if x[0] < 1.0 { f64::NAN } else { x[0] };
        let r = search(
            &[LogRange {
                lo: 0.01,
                hi: 100.0,
            }],
            &opts(),
            &f,
        )
        .unwrap();
        assert!((r.best.x[0] - 1.0).abs() < 1e-3, "{:?}", r.best);
        assert!(r.grid.iter().any(|g| g.cost == FAILED_COST));
        let capped = SearchOptions {
            max_iterations: 1,
            ..opts()
        };
        let r = search(
            &[LogRange { lo: 1e-3, hi: 1e10 }],
            &capped,
            &|x: &[f64]| (x[0].log10() - 3.3).powi(2),
        )
        .unwrap();
        assert!(!r.converged);
    }

    #[test]
    fn the_result_is_rounded_and_evaluated_there() {
        // 10^3.3 = 1995.26...; with 3 significant digits the result is 2.00e3 exactly and
        // the cost is the function's value there, (log10 2000 - 3.3)^2 = 1.0615e-6.
        let f = |x: &[f64]| (x[0].log10() - 3.3).powi(2);
        let o = SearchOptions {
            significant_digits: 3,
            ..opts()
        };
        let r = search(&[LogRange { lo: 1e-3, hi: 1e10 }], &o, &f).unwrap();
        assert_eq!(r.best.x, vec![2000.0]);
        assert!((r.best.cost - (2000f64.log10() - 3.3).powi(2)).abs() < 1e-15);
        assert_eq!(round_significant(0.004999999999999999, 3), 0.005);
        assert_eq!(round_significant(3148088080.4845037, 3), 3.15e9);
        assert_eq!(round_significant(-0.012345, 2), -0.012);
    }

    #[test]
    fn bad_set_ups_name_the_option() {
        let f = |_: &[f64]| 0.0;
        let e = search(&[LogRange { lo: 0.0, hi: 1.0 }], &opts(), &f).unwrap_err();
        assert!(e.to_string().contains("parameters[0].lo"), "{e}");
        let bad = SearchOptions {
            grid_per_decade: 0.0,
            ..opts()
        };
        let e = search(&[LogRange { lo: 1.0, hi: 2.0 }], &bad, &f).unwrap_err();
        assert!(e.to_string().contains("grid_per_decade"), "{e}");
    }
}
