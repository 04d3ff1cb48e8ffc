//! Reference trajectories `t -> y^r(t)` written once over [`Scalar`], so that evaluating them on
//! a [`Jet`] gives their derivatives of any order exactly (and on num-dual types a second,
//! independent set of derivatives for tests).

use nalgebra::{DMatrix, DVector};

use super::FlatError;
use super::jet::Jet;
use crate::scalar::Scalar;

/// A smooth reference trajectory of a flat output of dimension [`Reference::dim`], defined on
/// `[0, t_final]` (and beyond, where its formula allows).
pub trait Reference: Sync {
    fn dim(&self) -> usize;
    /// Final time `T_f` in seconds.
    fn t_final(&self) -> f64;
    /// The reference at time `t`, one component per output.
    fn eval<S: Scalar>(&self, t: &S) -> Vec<S>;
}

/// The jets (Taylor coefficients in `t`) of every component at `t0`, truncated at `order`.
pub fn jets<R: Reference + ?Sized>(r: &R, t0: f64, order: usize) -> Vec<Jet> {
    r.eval(&Jet::variable(t0, order))
}

/// `derivatives(r, t0, k)[i][j]` is `d^j y_i / dt^j (t0)` for `j = 0..=k`, exactly (Taylor
/// mode AD on the reference's own formula).
pub fn derivatives<R: Reference + ?Sized>(r: &R, t0: f64, order: usize) -> Vec<Vec<f64>> {
    jets(r, t0, order).iter().map(Jet::derivatives).collect()
}

/// Eq. (17) of the flyer paper, in general form: `y_i(t) = p_i t^2 / (t^2 + (T_f - t)^2)`.
#[derive(Clone, Debug)]
pub struct RationalPointToPoint {
    /// Final position of each output (`p_d`).
    pub target: Vec<f64>,
    pub t_final_s: f64,
}

impl Reference for RationalPointToPoint {
    fn dim(&self) -> usize {
        self.target.len()
    }
    fn t_final(&self) -> f64 {
        self.t_final_s
    }
    fn eval<S: Scalar>(&self, t: &S) -> Vec<S> {
        let tf = S::cst(self.t_final_s);
        let t2 = t.clone() * t.clone();
        let rest = tf - t.clone();
        let s = t2.clone() / (t2 + rest.clone() * rest);
        self.target.iter().map(|p| S::cst(*p) * s.clone()).collect()
    }
}

/// A polynomial reference, one polynomial per output in the normalised time `tau = t / T_f`:
/// `y_i(t) = sum_k coeffs[i][k] tau^k`.
#[derive(Clone, Debug)]
pub struct PolynomialReference {
    pub coeffs: Vec<Vec<f64>>,
    pub t_final_s: f64,
}

impl PolynomialReference {
    /// The polynomial of least degree meeting Hermite boundary conditions: `start[i][j]` is
    /// `d^j y_i/dt^j (0)` and `end[i][j]` is `d^j y_i/dt^j (T_f)`, `j = 0..k` (the same `k` for
    /// both ends and every output). Degree `2k - 1`. With `k = 3` and zero derivatives this is
    /// the classical quintic rest-to-rest profile.
    ///
    /// # Errors
    /// [`FlatError::BadReference`] when the lists are empty, of different lengths, or
    /// `t_final <= 0`.
    pub fn hermite(
        t_final_s: f64,
        start: &[Vec<f64>],
        end: &[Vec<f64>],
    ) -> Result<Self, FlatError> {
        if !(t_final_s > 0.0 && t_final_s.is_finite()) {
            return Err(FlatError::BadReference(format!(
                "final time {t_final_s} is not positive"
            )));
        }
        if start.is_empty() || start.len() != end.len() {
            return Err(FlatError::BadReference(
                "start and end conditions differ in dimension".into(),
            ));
        }
        let k = start[0].len();
        if k == 0 || start.iter().chain(end).any(|c| c.len() != k) {
            return Err(FlatError::BadReference(
                "every output needs the same number of conditions".into(),
            ));
        }
        let n = 2 * k;
        // Row j (j < k): j-th derivative at tau = 0; row k + j: at tau = 1. In tau,
        // d^j/dt^j = T_f^{-j} d^j/dtau^j, so the tau-derivative must equal T_f^j times the t one.
        let mut a = DMatrix::<f64>::zeros(n, n);
        for j in 0..k {
            for p in j..n {
                let falling: f64 = (0..j).map(|i| (p - i) as f64).product();
                if p == j {
                    a[(j, p)] = falling;
                }
                a[(k + j, p)] = falling;
            }
        }
        let lu = a.lu();
        let mut coeffs = Vec::with_capacity(start.len());
        for (s, e) in start.iter().zip(end) {
            let b = DVector::from_iterator(
                n,
                s.iter()
                    .chain(e)
                    .enumerate()
                    .map(|(r, v)| v * t_final_s.powi((r % k) as i32)),
            );
            let c = lu
                .solve(&b)
                .ok_or_else(|| FlatError::BadReference("Hermite system is singular".into()))?;
            coeffs.push(c.iter().copied().collect());
        }
        Ok(PolynomialReference { coeffs, t_final_s })
    }

    /// Component-wise sum `self + scale * other` (same `T_f`).
    ///
    /// # Errors
    /// [`FlatError::BadReference`] when dimensions or final times differ.
    pub fn plus(&self, other: &PolynomialReference, scale: f64) -> Result<Self, FlatError> {
        if self.coeffs.len() != other.coeffs.len() || (self.t_final_s - other.t_final_s).abs() > 0.0
        {
            return Err(FlatError::BadReference(
                "sum of references with different shapes".into(),
            ));
        }
        let coeffs = self
            .coeffs
            .iter()
            .zip(&other.coeffs)
            .map(|(a, b)| {
                let n = a.len().max(b.len());
                (0..n)
                    .map(|k| {
                        a.get(k).copied().unwrap_or(0.0) + scale * b.get(k).copied().unwrap_or(0.0)
                    })
                    .collect()
            })
            .collect();
        Ok(PolynomialReference {
            coeffs,
            t_final_s: self.t_final_s,
        })
    }
}

impl Reference for PolynomialReference {
    fn dim(&self) -> usize {
        self.coeffs.len()
    }
    fn t_final(&self) -> f64 {
        self.t_final_s
    }
    fn eval<S: Scalar>(&self, t: &S) -> Vec<S> {
        let tau = t.clone() / S::cst(self.t_final_s);
        self.coeffs
            .iter()
            .map(|c| {
                c.iter()
                    .rev()
                    .fold(S::cst(0.0), |acc, ck| acc * tau.clone() + S::cst(*ck))
            })
            .collect()
    }
}
