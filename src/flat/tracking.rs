//! Model-derived ingredients of flatness-based tracking laws: input Jacobians by forward AD,
//! a damped (regularized) inverse for passing through singular points, linearization of a
//! closed loop about a reference, eigenvalues, and a simulation front end.

use nalgebra::{DMatrix, DVector};
use num_dual::Dual64;

use super::FlatError;
use crate::scalar::Scalar;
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

/// Solution of `x' = rhs(t, x)` from `x(t_out[0]) = x0`, reported at the times `t_out`
/// (increasing).
///
/// TEMPORARY: a fixed-step classical RK4 with `steps_per_interval` steps between outputs, to be
/// replaced by the crate's integrator (`crate::sim`) once it lands.
///
/// # Errors
/// [`FlatError::Simulation`] when the state becomes non-finite, [`FlatError::Dimension`] for
/// fewer than one output time.
pub fn simulate(
    rhs: &dyn Fn(f64, &[f64]) -> Vec<f64>,
    x0: &[f64],
    t_out: &[f64],
    steps_per_interval: usize,
) -> Result<Vec<Vec<f64>>, FlatError> {
    if t_out.is_empty() {
        return Err(FlatError::Dimension("no output times".into()));
    }
    let n = steps_per_interval.max(1);
    let mut x = DVector::from_column_slice(x0);
    let mut out = vec![x0.to_vec()];
    for w in t_out.windows(2) {
        let h = (w[1] - w[0]) / n as f64;
        for s in 0..n {
            let t = w[0] + h * s as f64;
            let f = |t: f64, x: &DVector<f64>| DVector::from_vec(rhs(t, x.as_slice()));
            let k1 = f(t, &x);
            let k2 = f(t + 0.5 * h, &(&x + &k1 * (0.5 * h)));
            let k3 = f(t + 0.5 * h, &(&x + &k2 * (0.5 * h)));
            let k4 = f(t + h, &(&x + &k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        if !x.iter().all(|v| v.is_finite()) {
            return Err(FlatError::Simulation(format!(
                "state not finite at t = {}",
                w[1]
            )));
        }
        out.push(x.as_slice().to_vec());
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
