//! Hurwitz tests of a linear system `x' = A x`: eigenvalues, the Routh-Hurwitz criterion on
//! the characteristic polynomial, and the Lyapunov equation `A^T P + P A = -Q` with its
//! residual. Three independent methods that must agree.

use nalgebra::{DMatrix, DVector};

/// Coefficients `[1, c1, ..., cn]` of `det(s I - A) = s^n + c1 s^{n-1} + ... + cn`
/// (Faddeev-LeVerrier).
pub fn char_poly(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut c = vec![1.0];
    let mut m = DMatrix::<f64>::zeros(n, n);
    let id = DMatrix::<f64>::identity(n, n);
    for k in 1..=n {
        m = a * &m + &id * c[k - 1];
        let ck = -(a * &m).trace() / k as f64;
        c.push(ck);
    }
    c
}

/// Routh-Hurwitz: the leading principal minors of the Hurwitz matrix of the monic polynomial
/// `coeffs = [1, c1, ..., cn]`; all positive iff every root has negative real part.
pub fn routh_hurwitz(coeffs: &[f64]) -> Vec<f64> {
    let n = coeffs.len().saturating_sub(1);
    let c = |i: isize| -> f64 {
        if i < 0 || i as usize > n {
            0.0
        } else {
            coeffs[i as usize]
        }
    };
    let h = DMatrix::<f64>::from_fn(n, n, |i, j| c(2 * j as isize - i as isize + 1));
    (1..=n)
        .map(|k| h.view((0, 0), (k, k)).into_owned().determinant())
        .collect()
}

/// The solution of `A^T P + P A = -Q` and its residual.
#[derive(Clone, Debug)]
pub struct LyapunovSolution {
    pub p: DMatrix<f64>,
    /// `max |A^T P + P A + Q|`.
    pub residual: f64,
    /// Smallest eigenvalue of the symmetric part of `P`.
    pub min_eig_p: f64,
}

/// Solves `A^T P + P A = -Q` by the Kronecker form `(I (x) A^T + A^T (x) I) vec P = -vec Q` with
/// LU (fine for n up to about 10). `None` when the operator is singular (`A` has eigenvalues
/// `l_i + l_j = 0`).
pub fn solve_lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Option<LyapunovSolution> {
    let n = a.nrows();
    let at = a.transpose();
    let id = DMatrix::<f64>::identity(n, n);
    let k = id.kronecker(&at) + at.kronecker(&id);
    let rhs = -DVector::<f64>::from_column_slice(q.as_slice());
    let v = k.lu().solve(&rhs)?;
    let p = DMatrix::<f64>::from_column_slice(n, n, v.as_slice());
    let res = (&at * &p + &p * a + q).amax();
    let sym = (&p + p.transpose()) * 0.5;
    let min_eig_p = sym.symmetric_eigenvalues().min();
    Some(LyapunovSolution {
        p,
        residual: res,
        min_eig_p,
    })
}

/// The three Hurwitz tests of `A`.
#[derive(Clone, Debug)]
pub struct HurwitzReport {
    /// Eigenvalues `(re, im)`.
    pub eigenvalues: Vec<(f64, f64)>,
    pub max_real_part: f64,
    pub char_poly: Vec<f64>,
    /// Leading principal minors of the Hurwitz matrix.
    pub hurwitz_minors: Vec<f64>,
    /// The Lyapunov solution for `Q = I`, if the equation is solvable.
    pub lyapunov: Option<LyapunovSolution>,
    /// Verdict of each method: eigenvalues, Routh-Hurwitz, Lyapunov (`P > 0`).
    pub by_eigenvalues: bool,
    pub by_routh_hurwitz: bool,
    pub by_lyapunov: bool,
}

impl HurwitzReport {
    /// All three methods agree that `A` is Hurwitz.
    pub fn hurwitz(&self) -> bool {
        self.by_eigenvalues && self.by_routh_hurwitz && self.by_lyapunov
    }
    /// The three methods agree with each other.
    pub fn consistent(&self) -> bool {
        self.by_eigenvalues == self.by_routh_hurwitz && self.by_eigenvalues == self.by_lyapunov
    }
}

/// Runs the three tests; `margin` is the strictness (a real part must be `< -margin`, a minor
/// `> margin`, `lambda_min(P) > margin` with a residual below `sqrt(margin)`).
pub fn hurwitz_report(a: &DMatrix<f64>, margin: f64) -> HurwitzReport {
    let ev = a.complex_eigenvalues();
    let eigenvalues: Vec<(f64, f64)> = ev.iter().map(|z| (z.re, z.im)).collect();
    let max_real_part = eigenvalues
        .iter()
        .map(|z| z.0)
        .fold(f64::NEG_INFINITY, f64::max);
    let cp = char_poly(a);
    let minors = routh_hurwitz(&cp);
    let n = a.nrows();
    let lyap = solve_lyapunov(a, &DMatrix::<f64>::identity(n, n));
    let by_lyapunov = lyap
        .as_ref()
        .is_some_and(|l| l.min_eig_p > margin && l.residual < margin.sqrt());
    HurwitzReport {
        by_eigenvalues: max_real_part < -margin,
        by_routh_hurwitz: cp.iter().skip(1).all(|&c| c > margin)
            && minors.iter().all(|&m| m > margin),
        by_lyapunov,
        eigenvalues,
        max_real_part,
        char_poly: cp,
        hurwitz_minors: minors,
        lyapunov: lyap,
    }
}
