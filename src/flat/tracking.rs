//! Model-derived ingredients of flatness-based tracking laws: input Jacobians by forward AD,
//! a damped (regularized) inverse for passing through singular points, linearization of a
//! closed loop about a reference, eigenvalues, and a simulation front end.

use nalgebra::{DMatrix, SVector};
use num_dual::Dual64;

use super::FlatError;
use crate::scalar::Scalar;
use crate::sim::{Options, solve_final};
use crate::system::Dynamics;

/// `d f / d u` of a model at `(x, u)`, by forward AD (one dual pass per input).
pub fn input_jacobian<D: Dynamics>(model: &D, x: &[f64], u: &[f64]) -> DMatrix<f64> {
    let n = model.n_states();
    let mut j = DMatrix::zeros(n, u.len());
    let xd: Vec<Dual64> = x.iter().map(|v| Dual64::from_re(*v)).collect();
    for k in 0..u.len() {
        let ud: Vec<Dual64> = u
            .iter()
            .enumerate()
            .map(|(i, v)| {
                if i == k {
                    Dual64::from_re(*v).derivative()
                } else {
                    Dual64::from_re(*v)
                }
            })
            .collect();
        let f = model.eval(&xd, &ud);
        for (i, fi) in f.iter().enumerate() {
            j[(i, k)] = fi.eps;
        }
    }
    j
}

/// `d F / d z` at `z` for any map written over [`Scalar`], by forward AD.
pub fn jacobian_of<F>(f: F, z: &[f64]) -> DMatrix<f64>
where
    F: Fn(&[Dual64]) -> Vec<Dual64>,
{
    let mut cols = Vec::with_capacity(z.len());
    for k in 0..z.len() {
        let zd: Vec<Dual64> = z
            .iter()
            .enumerate()
            .map(|(i, v)| {
                if i == k {
                    Dual64::from_re(*v).derivative()
                } else {
                    Dual64::from_re(*v)
                }
            })
            .collect();
        cols.push(f(&zd).iter().map(|d| d.eps).collect::<Vec<f64>>());
    }
    let rows = cols.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows, z.len(), |i, k| cols[k][i])
}

/// The damped least-squares inverse `A^T (A A^T + delta^2 I)^{-1}`: equal to `A^{-1}` for
/// `delta = 0` and invertible `A`; along a singular direction of `A` (singular value `s`) it
/// acts as `s / (s^2 + delta^2)` instead of `1 / s`, so it stays bounded (by `1 / (2 delta)`)
/// through singular points. Returns `None` only when `A A^T + delta^2 I` is singular (i.e.
/// `delta = 0` and `A` rank deficient).
pub fn damped_inverse(a: &DMatrix<f64>, delta: f64) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let g = a * a.transpose() + DMatrix::identity(n, n) * (delta * delta);
    g.try_inverse().map(|gi| a.transpose() * gi)
}

/// Eigenvalues `(re, im)` of a square matrix, sorted by decreasing real part.
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<(f64, f64)> {
    let mut ev: Vec<(f64, f64)> = a
        .complex_eigenvalues()
        .iter()
        .map(|c| (c.re, c.im))
        .collect();
    ev.sort_by(|p, q| q.0.total_cmp(&p.0).then(q.1.total_cmp(&p.1)));
    ev
}

/// Largest real part of the eigenvalues (the spectral abscissa).
pub fn spectral_abscissa(a: &DMatrix<f64>) -> f64 {
    eigenvalues(a).first().map_or(f64::NEG_INFINITY, |e| e.0)
}

/// Tolerances for the tracking simulations: relative 1e-9 and absolute 1e-11 (m, rad) keep the
/// integration error far below the smallest tracking errors reported (~1e-6 m).
pub const SIM_RTOL: f64 = 1e-9;
pub const SIM_ATOL: f64 = 1e-11;

/// Solution of `x' = rhs(t, x)` from `x(t_out[0]) = x0`, reported at the times `t_out`
/// (increasing), by the crate's adaptive Dormand-Prince 5(4) ([`crate::sim`]), tolerances
/// [`SIM_RTOL`], [`SIM_ATOL`] and steps at most `h_max` (so that short features of the field,
/// such as a regularized singular time, are not stepped over). The integration runs from one
/// output time to the next and stops early, after the first output state for which
/// `stop(t, x)` is true (a run that has left the region of interest); the result then holds
/// fewer states than `t_out`.
///
/// # Errors
/// [`FlatError::Simulation`] when the integrator fails (non-finite field, step underflow),
/// [`FlatError::Dimension`] for no output times or a wrong state length.
pub fn simulate<const N: usize>(
    rhs: &dyn Fn(f64, &[f64]) -> Vec<f64>,
    x0: &[f64],
    t_out: &[f64],
    h_max: f64,
    stop: &dyn Fn(f64, &[f64]) -> bool,
) -> Result<Vec<Vec<f64>>, FlatError> {
    if t_out.is_empty() || x0.len() != N {
        return Err(FlatError::Dimension(format!(
            "{} output times, state of length {} (expected {N})",
            t_out.len(),
            x0.len()
        )));
    }
    let f = |t: f64, x: &SVector<f64, N>| {
        let v = rhs(t, x.as_slice());
        SVector::<f64, N>::from_fn(|i, _| v.get(i).copied().unwrap_or(f64::NAN))
    };
    let opts = Options {
        rtol: SIM_RTOL,
        atol: SIM_ATOL,
        h_max,
        dense: false,
        ..Default::default()
    };
    let mut x = SVector::<f64, N>::from_column_slice(x0);
    let mut out = vec![x0.to_vec()];
    if stop(t_out[0], x0) {
        return Ok(out);
    }
    for w in t_out.windows(2) {
        let (xn, _) = solve_final(f, w[0], x, w[1], &opts)
            .map_err(|e| FlatError::Simulation(e.to_string()))?;
        x = xn;
        out.push(x.as_slice().to_vec());
        if stop(w[1], x.as_slice()) {
            break;
        }
    }
    Ok(out)
}

/// `(Delta_x, Delta_x')` errors: the Euclidean norm of a slice.
pub fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

/// Wrap an angle to `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = 2.0 * std::f64::consts::PI;
    let r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r - two_pi
    } else {
        r
    }
}

/// Wrap a [`Scalar`] angle difference by the multiple of `2 pi` that wraps its value.
pub fn wrap_scalar<S: Scalar>(a: &S) -> S {
    let v = a.value();
    a.clone() - S::cst(v - wrap_angle(v))
}
