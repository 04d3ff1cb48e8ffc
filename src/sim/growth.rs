//! The asymptotic growth rate of a homogeneous period map by renormalised iteration.
//!
//! Let `P` be a map of `R^n` that commutes with a dilation `delta_lambda(x)_i = lambda^{w_i} x_i`
//! (`w_i >= 0`), `P(delta_lambda x) = delta_lambda P(x)`: the period map of a `T`-periodic field
//! that is homogeneous of degree 0 for those weights (see [`crate::averaging`] and
//! [`super::poincare`]). Then `|P^k(x)|_delta` (the homogeneous norm of
//! [`super::poincare::Dilation`], which only reads the components of positive weight) grows or
//! decays like `e^{k L}`, where `L` is the **asymptotic growth rate** per period: for a linear
//! map `L = ln` of its spectral radius; for a homogeneous one the top Lyapunov exponent of the
//! projective (sphere) dynamics. The origin (of the positive-weight components) is globally
//! asymptotically stable exactly when `L < 0` (for the starts that see the top rate).
//!
//! Iterating `P` directly under- or overflows; instead each period is followed by a
//! renormalisation back to the unit sphere, which is exact because `P` commutes with the
//! dilation: with `x_0` on the sphere, `y_k = P(x_{k-1})`, `r_k = |y_k|_delta`,
//! `x_k = delta_{1/r_k}(y_k)`, one has `|P^k(x_0)|_delta = r_1 r_2 ... r_k`, so
//! `L = lim (1/k) sum_j ln r_j`. Components of weight 0 are carried along unscaled.
//!
//! The estimate after `k` periods discards the transient and smooths oscillations: it is the
//! Hann-weighted mean of `ln r_j` over the second half `j in [k/2, k)` (weights
//! `sin^2(pi (j - k/2 + 1/2) / (k/2))`). A rotation in the dominant part (a complex pair, as in
//! a damped oscillator) makes `ln r_j` oscillate with bounded partial sums; a plain mean then
//! errs by `O(1/k)`, the Hann mean (zero weight and slope at both ends, two summations by
//! parts) by `O(1/k^2)`. The run is declared **converged** when the estimate over `[k/2, k)`
//! and the one over `[3k/8, 3k/4)` (the estimate a quarter of the periods earlier) differ by
//! at most `tol` per period (or `rel_tol` times the magnitude of the estimate, if that is
//! larger) at two successive checks (made every `k/64` periods).
//! Several starts are run (in parallel, each independently, so the result does not depend on
//! the number of threads); the reported rate is the largest over them (the top exponent is what
//! a generic start sees; a start in an invariant subspace can only see less), with the spread
//! `max - min` beside it.
//!
//! The routine is generic: `P` is any closure on slices (an ODE integration over one period, a
//! linear map, ...).

use serde::Serialize;
use thiserror::Error;

/// Iteration limits and the convergence tolerance.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct GrowthOptions {
    /// Never declare convergence before this many periods (at least 8, so each window holds
    /// at least three periods).
    pub min_periods: usize,
    /// Stop here, converged or not.
    pub max_periods: usize,
    /// Agreement of the estimates over `[3k/8, 3k/4)` and `[k/2, k)` (per period) that counts
    /// as converged.
    pub tol: f64,
    /// Relative agreement that also counts as converged: the estimates differ by at most
    /// `rel_tol` times the magnitude of the rate (0: the absolute `tol` alone decides). For
    /// callers that need a large rate to a few digits only (its sign, a plotted curve).
    pub rel_tol: f64,
}

impl Default for GrowthOptions {
    /// 64 to 4096 periods, `tol = 1e-4` per period (a rate of 0.01 per period is then resolved
    /// to 1 %).
    fn default() -> Self {
        GrowthOptions {
            min_periods: 64,
            max_periods: 4096,
            tol: 1e-4,
            rel_tol: 0.0,
        }
    }
}

/// One start's iteration.
#[derive(Clone, Debug, Serialize)]
pub struct StartGrowth {
    /// Estimated `L` per period (Hann mean of `ln r_j` over the second half of the periods run);
    /// `-inf` (serialised as null) when the map sent the point to the origin.
    pub rate_per_period: f64,
    /// Periods iterated.
    pub periods: usize,
    pub converged: bool,
    /// `|estimate over [3k/8, 3k/4) - estimate over [k/2, k)|` at the end (the convergence
    /// measure).
    pub gap: f64,
    /// The renormalised point after the last period (on the unit sphere).
    pub final_point: Vec<f64>,
}

/// The asymptotic growth rate over several starts.
#[derive(Clone, Debug, Serialize)]
pub struct GrowthOutcome {
    /// Largest per-period rate over the starts.
    pub rate_per_period: f64,
    /// `rate_per_period / period`.
    pub rate_per_time: f64,
    pub period: f64,
    /// Largest number of periods any start used.
    pub periods: usize,
    /// `max - min` of the starts' rates (0 for one start).
    pub spread: f64,
    /// Every start converged.
    pub converged: bool,
    pub starts: Vec<StartGrowth>,
}

/// Why the iteration could not run.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum GrowthError<E> {
    #[error("the dilation weights must be finite and >= 0, with at least one > 0 (got {0:?})")]
    BadWeights(Vec<f64>),
    #[error("start {start} has {got} components, the weights {expected}")]
    Dimension {
        start: usize,
        got: usize,
        expected: usize,
    },
    #[error("start {0} is at the origin of the positive-weight components (no direction)")]
    ZeroStart(usize),
    #[error("no starts given")]
    NoStarts,
    #[error("the period must be finite and > 0 (got {0})")]
    BadPeriod(f64),
    #[error("bad growth options: {0}")]
    BadOptions(String),
    #[error("the period map failed at start {start}, period {period}: {error}")]
    Map {
        start: usize,
        period: usize,
        error: E,
    },
    #[error(
        "the period map returned a non-finite or wrongly sized point at start {start}, period {period}"
    )]
    NonFinite { start: usize, period: usize },
}

/// The homogeneous norm `(sum_{w_i > 0} |x_i|^{2/w_i})^{1/2}`.
pub fn homogeneous_norm(weights: &[f64], x: &[f64]) -> f64 {
    weights
        .iter()
        .zip(x)
        .filter(|(w, _)| **w > 0.0)
        .map(|(w, v)| v.abs().powf(2.0 / w))
        .sum::<f64>()
        .sqrt()
}

/// `delta_lambda(x)`: component `i` times `lambda^{w_i}`.
pub fn dilate(weights: &[f64], lambda: f64, x: &[f64]) -> Vec<f64> {
    weights
        .iter()
        .zip(x)
        .map(|(w, v)| if *w > 0.0 { lambda.powf(*w) * v } else { *v })
        .collect()
}

fn check_inputs<E>(
    weights: &[f64],
    period: f64,
    starts: &[Vec<f64>],
    opts: &GrowthOptions,
) -> Result<(), GrowthError<E>> {
    if weights.iter().any(|w| !w.is_finite() || *w < 0.0) || !weights.iter().any(|w| *w > 0.0) {
        return Err(GrowthError::BadWeights(weights.to_vec()));
    }
    if !(period.is_finite() && period > 0.0) {
        return Err(GrowthError::BadPeriod(period));
    }
    let rel_ok = opts.rel_tol.is_finite() && opts.rel_tol >= 0.0;
    if !(opts.tol.is_finite() && opts.tol > 0.0 && rel_ok) || opts.min_periods < 8 {
        return Err(GrowthError::BadOptions(format!(
            "tol = {} (must be > 0), rel_tol = {} (must be >= 0), min_periods = {} (must be >= 8)",
            opts.tol, opts.rel_tol, opts.min_periods
        )));
    }
    if opts.max_periods < opts.min_periods {
        return Err(GrowthError::BadOptions(format!(
            "max_periods = {} < min_periods = {}",
            opts.max_periods, opts.min_periods
        )));
    }
    if starts.is_empty() {
        return Err(GrowthError::NoStarts);
    }
    for (i, s) in starts.iter().enumerate() {
        if s.len() != weights.len() {
            return Err(GrowthError::Dimension {
                start: i,
                got: s.len(),
                expected: weights.len(),
            });
        }
        let r = homogeneous_norm(weights, s);
        if !(r.is_finite() && r > 0.0) {
            return Err(GrowthError::ZeroStart(i));
        }
    }
    Ok(())
}

/// Hann-weighted mean of `logs[a..b]` (see the module docs).
fn hann_mean(logs: &[f64], a: usize, b: usize) -> f64 {
    let n = (b - a) as f64;
    let (mut num, mut den) = (0.0, 0.0);
    for (j, v) in logs[a..b].iter().enumerate() {
        let w = (std::f64::consts::PI * (j as f64 + 0.5) / n).sin().powi(2);
        num += w * v;
        den += w;
    }
    num / den
}

fn one_start<E, F>(
    map: &F,
    weights: &[f64],
    index: usize,
    start: &[f64],
    opts: &GrowthOptions,
) -> Result<StartGrowth, GrowthError<E>>
where
    F: Fn(&[f64]) -> Result<Vec<f64>, E>,
{
    let r0 = homogeneous_norm(weights, start);
    let mut x = dilate(weights, 1.0 / r0, start);
    let mut logs: Vec<f64> = Vec::with_capacity(opts.max_periods);
    let (mut gap, mut converged, mut agreed) = (f64::INFINITY, false, false);
    for k in 1..=opts.max_periods {
        let y = map(&x).map_err(|error| GrowthError::Map {
            start: index,
            period: k,
            error,
        })?;
        if y.len() != x.len() || y.iter().any(|v| !v.is_finite()) {
            return Err(GrowthError::NonFinite {
                start: index,
                period: k,
            });
        }
        let r = homogeneous_norm(weights, &y);
        if r <= f64::MIN_POSITIVE {
            // the map sent the point to the origin (e.g. a nilpotent linear map): rate -inf
            return Ok(StartGrowth {
                rate_per_period: f64::NEG_INFINITY,
                periods: k,
                converged: true,
                gap: 0.0,
                final_point: y,
            });
        }
        logs.push(r.ln());
        x = dilate(weights, 1.0 / r, &y);
        // the check costs O(k): made every k/64 periods, so the whole run stays O(k)
        if k >= opts.min_periods && (k % (k / 64).max(1) == 0 || k == opts.max_periods) {
            let rate = hann_mean(&logs, k / 2, k);
            gap = (hann_mean(&logs, 3 * k / 8, 3 * k / 4) - rate).abs();
            // two successive checks must agree, so that a transient crossing the estimate
            // once does not stop the run
            if gap <= opts.tol.max(opts.rel_tol * rate.abs()) {
                if agreed {
                    converged = true;
                    break;
                }
                agreed = true;
            } else {
                agreed = false;
            }
        }
    }
    let k = logs.len();
    Ok(StartGrowth {
        rate_per_period: hann_mean(&logs, k / 2, k),
        periods: k,
        converged,
        gap,
        final_point: x,
    })
}

/// The asymptotic growth rate of the homogeneous period map `map` (period `period` in time
/// units) for the dilation `weights`, from each of `starts` (any nonzero points; they are first
/// renormalised onto the unit sphere). See the module docs.
///
/// # Errors
/// [`GrowthError`]: bad weights, period, options or starts, or the first failure of `map`
/// (reported with its start and period).
pub fn growth_rate<E, F>(
    map: F,
    weights: &[f64],
    period: f64,
    starts: &[Vec<f64>],
    opts: &GrowthOptions,
) -> Result<GrowthOutcome, GrowthError<E>>
where
    E: Send,
    F: Fn(&[f64]) -> Result<Vec<f64>, E> + Sync,
{
    check_inputs::<E>(weights, period, starts, opts)?;
    let runs = crate::parallel::map(starts.len(), |i| {
        one_start(&map, weights, i, &starts[i], opts)
    });
    let runs: Vec<StartGrowth> = runs.into_iter().collect::<Result<_, _>>()?;
    let max = runs
        .iter()
        .map(|s| s.rate_per_period)
        .fold(f64::NEG_INFINITY, f64::max);
    let min = runs
        .iter()
        .map(|s| s.rate_per_period)
        .fold(f64::INFINITY, f64::min);
    let spread = if max.total_cmp(&min).is_eq() {
        0.0
    } else {
        max - min
    };
    Ok(GrowthOutcome {
        rate_per_period: max,
        rate_per_time: max / period,
        period,
        periods: runs.iter().map(|s| s.periods).max().unwrap_or(0),
        spread,
        converged: runs.iter().all(|s| s.converged),
        starts: runs,
    })
}

/// `n` starts spread over the unit sphere of the dilation, drawn from `rng`: Gaussian
/// directions of the positive-weight components mapped to the homogeneous sphere
/// (`x_i = sign(e_i) |e_i|^{w_i}` of a Euclidean unit vector `e`), each weight-0 component `i`
/// uniform in `[-zero_box[i], zero_box[i]]` (entries of `zero_box` at positive weights are
/// ignored).
pub fn sphere_starts(
    weights: &[f64],
    zero_box: &[f64],
    n: usize,
    rng: &mut crate::rng::Rng,
) -> Vec<Vec<f64>> {
    let pos: Vec<usize> = (0..weights.len()).filter(|&i| weights[i] > 0.0).collect();
    (0..n)
        .map(|_| {
            let e = rng.unit_vector(pos.len());
            let mut x = vec![0.0; weights.len()];
            for (i, xi) in x.iter_mut().enumerate() {
                if weights[i] <= 0.0 {
                    let b = zero_box.get(i).copied().unwrap_or(0.0);
                    *xi = rng.range(-b, b);
                }
            }
            for (j, &i) in pos.iter().enumerate() {
                x[i] = e[j].signum() * e[j].abs().powf(weights[i]);
            }
            x
        })
        .collect()
}
