//! Averaging of periodic vector fields, decomposition and homogeneity checks, and Hurwitz tests
//! of the averaged linear system.
//!
//! Conventions.
//! - The average of a `T`-periodic field is `h_avg(x) = (1/T) int_0^T h(x, t) dt`, computed by
//!   the trapezoidal rule on `n` equispaced nodes ([`average`]). For smooth periodic integrands the
//!   rule converges spectrally (faster than any power of `1/n`; geometrically for analytic ones,
//!   Trefethen and Weideman, SIAM Review 56, 2014); [`average_convergence`] measures it.
//! - A dilation with weights `r` acts as `delta_lambda(x)_i = lambda^{r_i} x_i` (weight 0: the
//!   component is not scaled). A field `f` is homogeneous of degree `d` when
//!   `f_i(delta_lambda x) = lambda^{d + r_i} f_i(x)` for all `x`, `lambda > 0` (Kawski's
//!   convention: degree 0 means the flow commutes with the dilation).

pub mod hurwitz;
pub mod phase;

pub use hurwitz::{
    HurwitzReport, LyapunovSolution, char_poly, hurwitz_report, routh_hurwitz, solve_lyapunov,
};

use nalgebra::SVector;
use thiserror::Error;

/// Why an averaging computation could not run.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum AveragingError {
    #[error("bad argument: {0}")]
    BadArgument(String),
    #[error("the field is not finite at the sample {index}")]
    NonFinite { index: usize },
}

impl From<AveragingError> for crate::Error {
    fn from(e: AveragingError) -> Self {
        crate::Error::Internal(e.to_string())
    }
}

/// `(1/T) int_0^T h(t) dt` by the trapezoidal rule with `n` nodes (for a periodic integrand the
/// end-point nodes coincide, so it is the mean over `t_k = k T / n`).
///
/// # Errors
/// `n == 0`, a non-positive period, or a non-finite value.
pub fn average<const N: usize>(
    h: impl Fn(f64) -> SVector<f64, N>,
    period: f64,
    n: usize,
) -> Result<SVector<f64, N>, AveragingError> {
    if n == 0 || !(period.is_finite() && period > 0.0) {
        return Err(AveragingError::BadArgument(format!(
            "n = {n}, period = {period}"
        )));
    }
    let mut s = SVector::<f64, N>::zeros();
    for k in 0..n {
        let v = h(period * k as f64 / n as f64);
        if !v.iter().all(|a| a.is_finite()) {
            return Err(AveragingError::NonFinite { index: k });
        }
        s += v;
    }
    Ok(s / n as f64)
}

/// The error of the `n`-node average against the `reference_n`-node one, for each `n` in `ns`
/// (max-norm over components): the evidence that the quadrature is exact enough.
///
/// # Errors
/// As [`average`].
pub fn average_convergence<const N: usize>(
    h: impl Fn(f64) -> SVector<f64, N>,
    period: f64,
    ns: &[usize],
    reference_n: usize,
) -> Result<Vec<(usize, f64)>, AveragingError> {
    let reference = average(&h, period, reference_n)?;
    ns.iter()
        .map(|&n| Ok((n, (average(&h, period, n)? - reference).amax())))
        .collect()
}

/// A claimed decomposition `h(x, t) = h0(x) + sum_i g_i(t) h_i(x)`, checked against the field.
#[derive(Clone, Debug)]
pub struct DecompositionReport {
    /// Largest absolute difference per component, over all samples.
    pub max_abs_diff: Vec<f64>,
    /// Largest relative difference per component (`|diff| / (|h_i| + 1)`).
    pub max_rel_diff: Vec<f64>,
    /// Sample (state index, time) of the largest difference per component.
    pub worst: Vec<(usize, f64)>,
    pub samples: usize,
}

/// Compares `h(x, t)` with `claimed(x, t)` at every state of `states` and time of `times`.
pub fn check_decomposition<const N: usize>(
    h: impl Fn(&SVector<f64, N>, f64) -> SVector<f64, N>,
    claimed: impl Fn(&SVector<f64, N>, f64) -> SVector<f64, N>,
    states: &[SVector<f64, N>],
    times: &[f64],
) -> DecompositionReport {
    let mut rep = DecompositionReport {
        max_abs_diff: vec![0.0; N],
        max_rel_diff: vec![0.0; N],
        worst: vec![(0, 0.0); N],
        samples: states.len() * times.len(),
    };
    for (i, x) in states.iter().enumerate() {
        for &t in times {
            let (a, b) = (h(x, t), claimed(x, t));
            for c in 0..N {
                let d = (a[c] - b[c]).abs();
                let d = if d.is_finite() { d } else { f64::MAX };
                if d > rep.max_abs_diff[c] {
                    rep.max_abs_diff[c] = d;
                    rep.worst[c] = (i, t);
                }
                rep.max_rel_diff[c] = rep.max_rel_diff[c].max(d / (a[c].abs() + 1.0));
            }
        }
    }
    rep
}

/// The mean `(1/T) int_0^T g` of a scalar periodic function (trapezoidal rule, `n` nodes).
///
/// # Errors
/// As [`average`].
pub fn mean(g: impl Fn(f64) -> f64, period: f64, n: usize) -> Result<f64, AveragingError> {
    Ok(average(|t| SVector::<f64, 1>::new(g(t)), period, n)?[0])
}

/// Largest `|g(t + T) - g(t)|` over `n` sampled `t` in `[0, T)`: the periodicity check.
pub fn periodicity_defect(g: impl Fn(f64) -> f64, period: f64, n: usize) -> f64 {
    (0..n.max(1))
        .map(|k| {
            let t = period * (k as f64 + 0.37) / n.max(1) as f64;
            (g(t + period) - g(t)).abs()
        })
        .fold(0.0, f64::max)
}

/// What [`homogeneity_degree`] found.
#[derive(Clone, Debug)]
pub struct HomogeneityReport {
    /// The degree estimated from the samples (median of the per-sample estimates).
    pub degree: f64,
    /// Spread of the per-sample estimates (max - min).
    pub spread: f64,
    /// Largest relative residual `|f_i(delta x) - lambda^{d + r_i} f_i(x)| / (|lambda^{d+r_i}
    /// f_i(x)| + floor)` at the estimated degree.
    pub max_residual: f64,
    /// Sample (state index, lambda) of the largest residual.
    pub worst: (usize, f64),
    /// Number of (state, lambda, component) triples that entered the estimate.
    pub used: usize,
}

/// Applies the dilation with `weights` and factor `lambda` to `x`.
pub fn dilate<const N: usize>(
    weights: &[f64; N],
    lambda: f64,
    x: &SVector<f64, N>,
) -> SVector<f64, N> {
    SVector::<f64, N>::from_fn(|i, _| lambda.powf(weights[i]) * x[i])
}

/// Estimates the homogeneity degree of `f` with respect to the dilation `weights`, from the
/// sampled `states` and scale factors `lambdas` (each `> 0`, `!= 1`), and the residual of the
/// homogeneity identity at that degree. Components with `|f_i(x)| <= floor` do not enter the
/// estimate (their residual is still checked, absolutely, against `floor`).
///
/// # Errors
/// No usable sample, or a bad `lambda`.
pub fn homogeneity_degree<const N: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
    weights: &[f64; N],
    states: &[SVector<f64, N>],
    lambdas: &[f64],
    floor: f64,
) -> Result<HomogeneityReport, AveragingError> {
    if lambdas
        .iter()
        .any(|&l| !(l > 0.0 && l.is_finite() && (l - 1.0).abs() > 1e-3))
    {
        return Err(AveragingError::BadArgument(
            "each lambda must be positive and away from 1".into(),
        ));
    }
    let mut est = Vec::new();
    let mut pairs = Vec::new();
    for (i, x) in states.iter().enumerate() {
        let fx = f(x);
        for &l in lambdas {
            let fl = f(&dilate(weights, l, x));
            for c in 0..N {
                if fx[c].abs() > floor
                    && fl[c].abs() > 0.0
                    && fx[c].is_finite()
                    && fl[c].is_finite()
                {
                    est.push((fl[c].abs() / fx[c].abs()).ln() / l.ln() - weights[c]);
                }
            }
            pairs.push((i, l, fx, fl));
        }
    }
    if est.is_empty() {
        return Err(AveragingError::BadArgument(
            "no sample with a nonzero field".into(),
        ));
    }
    let used = est.len();
    est.sort_by(f64::total_cmp);
    let degree = est[used / 2];
    let spread = est[used - 1] - est[0];
    let mut max_residual = 0.0f64;
    let mut worst = (0, lambdas[0]);
    for (i, l, fx, fl) in pairs {
        for c in 0..N {
            let want = l.powf(degree + weights[c]) * fx[c];
            let r = (fl[c] - want).abs() / (want.abs() + floor);
            let r = if r.is_finite() { r } else { f64::MAX };
            if r > max_residual {
                max_residual = r;
                worst = (i, l);
            }
        }
    }
    Ok(HomogeneityReport {
        degree,
        spread,
        max_residual,
        worst,
        used,
    })
}

/// Searches the weight vectors of `candidates` (each component's weight from the list, the
/// first component's weight fixed to `first`) for which `f` is homogeneous of degree
/// `degree` up to `tol` at the samples: the weights are *found*, not assumed.
#[expect(
    clippy::too_many_arguments,
    reason = "a search over plain inputs; a struct would only rename them"
)]
pub fn find_weights<const N: usize>(
    f: impl Fn(&SVector<f64, N>) -> SVector<f64, N>,
    candidates: &[f64],
    first: f64,
    degree: f64,
    states: &[SVector<f64, N>],
    lambdas: &[f64],
    floor: f64,
    tol: f64,
) -> Vec<[f64; N]> {
    let k = candidates.len();
    let total = k.pow(N.saturating_sub(1) as u32);
    let mut found = Vec::new();
    'cand: for code in 0..total {
        let mut w = [first; N];
        let mut c = code;
        for wi in w.iter_mut().skip(1) {
            *wi = candidates[c % k];
            c /= k;
        }
        for x in states {
            let fx = f(x);
            for &l in lambdas {
                let fl = f(&dilate(&w, l, x));
                for i in 0..N {
                    let want = l.powf(degree + w[i]) * fx[i];
                    let ok = (fl[i] - want).abs() <= tol * (want.abs() + floor); // false for NaN
                    if !ok {
                        continue 'cand;
                    }
                }
            }
        }
        found.push(w);
    }
    found
}

/// Largest `x` in `[lo, hi]` with `pred(x)` true, by bisection, assuming `pred` holds below a
/// threshold and fails above it (`pred(lo)` must hold). Returns `(x, bracket width, calls)`;
/// `x = hi` if `pred(hi)` already holds.
///
/// # Errors
/// The predicate's own error, or `pred(lo)` false.
pub fn bisect_threshold<E>(
    lo: f64,
    hi: f64,
    iters: usize,
    mut pred: impl FnMut(f64) -> Result<bool, E>,
) -> Result<Result<(f64, f64), String>, E> {
    if !pred(lo)? {
        return Ok(Err(format!(
            "the property fails already at the lower end {lo}"
        )));
    }
    if pred(hi)? {
        return Ok(Ok((hi, 0.0)));
    }
    let (mut a, mut b) = (lo, hi);
    for _ in 0..iters {
        let mid = 0.5 * (a + b);
        if pred(mid)? {
            a = mid;
        } else {
            b = mid;
        }
    }
    Ok(Ok((a, b - a)))
}
