//! One-period (Poincare) maps of `T`-periodic systems and their contraction over the unit sphere
//! of a dilation.
//!
//! If the field is homogeneous of degree 0 with respect to a dilation `delta_lambda` (see
//! [`crate::averaging`]), the period map `P` commutes with it, `P(delta_lambda x) =
//! delta_lambda P(x)`, so the worst ratio `|P^N(x)|_delta / |x|_delta` over the unit sphere
//! decides global exponential stability of the components of positive weight: if it is `q < 1`,
//! `|P^{kN}(x)| <= q^k |x|` for every `x`. Components of weight 0 are not scaled; they are
//! sampled over a box and must be checked separately (they may stay bounded without
//! converging).

use nalgebra::{RealField, SVector};

use super::{Options, SimError, Stats, solve_final};
use crate::rng::halton;

/// `x(t0 + period)` from `x(t0) = x0`.
///
/// # Errors
/// As [`super::solve`].
pub fn period_map<T, const N: usize, F>(
    f: F,
    t0: f64,
    period: f64,
    x0: SVector<T, N>,
    opts: &Options,
) -> Result<(SVector<T, N>, Stats), SimError>
where
    T: RealField + Copy,
    F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
{
    solve_final(f, t0, x0, t0 + period, opts)
}

/// `P^n(x0)`: `n` periods from `t0` (one integration over `[t0, t0 + n T]`).
///
/// # Errors
/// As [`super::solve`].
pub fn iterate_map<T, const N: usize, F>(
    f: F,
    t0: f64,
    period: f64,
    n: usize,
    x0: SVector<T, N>,
    opts: &Options,
) -> Result<(SVector<T, N>, Stats), SimError>
where
    T: RealField + Copy,
    F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
{
    solve_final(f, t0, x0, t0 + period * n as f64, opts)
}

/// A dilation `delta_lambda(x)_i = lambda^{w_i} x_i` with its homogeneous norm
/// `|x|_delta = (sum_{w_i > 0} |x_i|^{2 / w_i})^{1/2}` (Euclidean when every positive weight is
/// 1; weight-0 components do not enter).
#[derive(Clone, Copy, Debug)]
pub struct Dilation<const N: usize> {
    pub weights: [f64; N],
}

impl<const N: usize> Dilation<N> {
    pub fn apply(&self, lambda: f64, x: &SVector<f64, N>) -> SVector<f64, N> {
        SVector::<f64, N>::from_fn(|i, _| lambda.powf(self.weights[i]) * x[i])
    }
    pub fn norm(&self, x: &SVector<f64, N>) -> f64 {
        let mut s = 0.0;
        for i in 0..N {
            if self.weights[i] > 0.0 {
                s += x[i].abs().powf(2.0 / self.weights[i]);
            }
        }
        s.sqrt()
    }
    /// Indices of the scaled components.
    pub fn scaled(&self) -> Vec<usize> {
        (0..N).filter(|&i| self.weights[i] > 0.0).collect()
    }
}

/// Well-spread points on the unit sphere of `dil`: the scaled components from a Halton sequence
/// in the cube `[-1,1]^k`, kept inside the shell `0.2 < r <= 1` and projected radially (radial
/// projection of a uniform ball is uniform on the sphere), mapped through the homogeneous
/// norm; each weight-0 component `i` uniform in `[-box[i], box[i]]` from further Halton
/// coordinates. `shift` is a Cranley-Patterson rotation (from the run's seed).
pub fn sphere_points<const N: usize>(
    dil: &Dilation<N>,
    n: usize,
    zero_box: &[f64; N],
    shift: &[f64],
) -> Vec<SVector<f64, N>> {
    let scaled = dil.scaled();
    let k = scaled.len();
    let zeros: Vec<usize> = (0..N).filter(|&i| dil.weights[i] <= 0.0).collect();
    let dim = k + zeros.len();
    let mut out = Vec::with_capacity(n);
    let mut idx = 1u64;
    while out.len() < n && idx < 1000 * n as u64 + 1000 {
        let u = halton(idx, dim, shift);
        idx += 1;
        let v: Vec<f64> = u[..k].iter().map(|a| 2.0 * a - 1.0).collect();
        let r = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if !(r > 0.2 && r <= 1.0) {
            continue;
        }
        let mut x = SVector::<f64, N>::zeros();
        for (j, &i) in scaled.iter().enumerate() {
            // Euclidean unit vector -> homogeneous unit sphere: |x_i|^{2/w_i} = v_j^2
            let e = v[j] / r;
            x[i] = e.signum() * e.abs().powf(dil.weights[i]);
        }
        for (j, &i) in zeros.iter().enumerate() {
            x[i] = (2.0 * u[k + j] - 1.0) * zero_box[i];
        }
        out.push(x);
    }
    out
}

/// The contraction of `P^N` over a set of sphere points.
#[derive(Clone, Debug)]
pub struct ContractionReport {
    /// `max_x |P^N(x)|_delta / |x|_delta` over the points.
    pub worst_ratio: f64,
    /// `worst_ratio^(1/N)`: the worst contraction factor per period.
    pub factor_per_period: f64,
    /// The sphere point attaining `worst_ratio`.
    pub worst_point: Vec<f64>,
    /// Per component, the largest `|P^N(x)_i|` over the points.
    pub max_abs_final: Vec<f64>,
    pub periods: usize,
    pub points: usize,
    pub stats: Stats,
}

/// Evaluates the worst contraction of `N` periods over `points` (in parallel, deterministic).
/// `make_field` builds the field for one worker (so that fields with internal state work).
///
/// # Errors
/// The first integration failure (a diverging trajectory is *not* an error when it stays
/// finite; a non-finite one is).
pub fn contraction<const N: usize, F, M>(
    make_field: M,
    t0: f64,
    period: f64,
    periods: usize,
    dil: &Dilation<N>,
    points: &[SVector<f64, N>],
    opts: &Options,
) -> Result<ContractionReport, SimError>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    M: Fn() -> F + Sync,
{
    let res = crate::parallel::map(points.len(), |i| {
        let x0 = points[i];
        iterate_map(make_field(), t0, period, periods, x0, opts)
            .map(|(x, st)| (dil.norm(&x) / dil.norm(&x0), x, st))
    });
    let mut rep = ContractionReport {
        worst_ratio: 0.0,
        factor_per_period: 0.0,
        worst_point: vec![],
        max_abs_final: vec![0.0; N],
        periods,
        points: points.len(),
        stats: Stats::default(),
    };
    for (i, r) in res.into_iter().enumerate() {
        let (ratio, x, st) = r?;
        rep.stats += st;
        if ratio > rep.worst_ratio || rep.worst_point.is_empty() {
            rep.worst_ratio = ratio;
            rep.worst_point = points[i].iter().copied().collect();
        }
        for c in 0..N {
            rep.max_abs_final[c] = rep.max_abs_final[c].max(x[c].abs());
        }
    }
    rep.factor_per_period = rep.worst_ratio.powf(1.0 / periods.max(1) as f64);
    Ok(rep)
}
