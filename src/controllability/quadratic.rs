//! Definite combinations of symmetric forms: given forms `Q_1 .. Q_p` (one per basis covector of
//! some annihilator), find coefficients `c` for which `sum_k c_k Q_k` is definite. Both
//! second-order tests use it: STLC's (the forms are `lambda . [f_i,[f0,f_j]](x_e)` on the
//! inputs) and Brockett's (the Hessian of `c . f` on the kernel of `Df(z_e)`,
//! [`super::image`]).
//!
//! A definite combination found is a certificate; not finding one decides nothing (the
//! candidates are the basis covectors and, when `p > 1`, [`QUADRATIC_CANDIDATES`] seeded
//! pseudo-random unit vectors), so more candidates can only find more certificates.

use nalgebra::DMatrix;

/// Number of pseudo-random combinations tried besides the basis covectors.
pub const QUADRATIC_CANDIDATES: usize = 64;

/// A definite combination.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Definite {
    /// Unit coefficients `c` of the combination.
    pub coefficients: Vec<f64>,
    /// The combined form `sum_k c_k Q_k`.
    pub form: Vec<Vec<f64>>,
    /// Its eigenvalues, ascending.
    pub eigenvalues: Vec<f64>,
    pub positive: bool,
    /// Smallest `|eigenvalue|` (in the units of the forms).
    pub margin: f64,
    /// Candidate combinations tried.
    pub tried: usize,
}

/// Eigenvalues of a symmetric matrix, ascending.
pub fn sorted_eigenvalues(q: &DMatrix<f64>) -> Vec<f64> {
    let mut ev: Vec<f64> = q
        .clone()
        .symmetric_eigen()
        .eigenvalues
        .iter()
        .copied()
        .collect();
    ev.sort_by(|a, b| a.total_cmp(b));
    ev
}

/// The combination with the largest margin above `tol` among the candidates, if any. Every
/// form must be finite and symmetric of one size; `seed` fixes the random candidates.
pub fn definite_combination(forms: &[DMatrix<f64>], tol: f64, seed: u64) -> Option<Definite> {
    let p = forms.len();
    let d = forms.first()?.nrows();
    if d == 0 || forms.iter().any(|q| q.iter().any(|v| !v.is_finite())) {
        return None;
    }
    let mut cands: Vec<Vec<f64>> = (0..p)
        .map(|k| (0..p).map(|j| if j == k { 1.0 } else { 0.0 }).collect())
        .collect();
    let mut rng = crate::rng::Rng::new(seed, p as u64);
    cands.extend((0..if p > 1 { QUADRATIC_CANDIDATES } else { 0 }).map(|_| rng.unit_vector(p)));
    let tried = cands.len();
    let mut best: Option<Definite> = None;
    for c in cands {
        let mut q = DMatrix::zeros(d, d);
        for (ck, qk) in c.iter().zip(forms) {
            q += qk * *ck;
        }
        let q = (&q + q.transpose()) * 0.5;
        let ev = sorted_eigenvalues(&q);
        let (lo, hi) = (ev[0], ev[d - 1]);
        let (positive, margin) = if lo > tol {
            (true, lo)
        } else if hi < -tol {
            (false, -hi)
        } else {
            continue;
        };
        if best.as_ref().is_none_or(|b| margin > b.margin) {
            best = Some(Definite {
                coefficients: c,
                form: (0..d)
                    .map(|i| (0..d).map(|j| q[(i, j)]).collect())
                    .collect(),
                eigenvalues: ev,
                positive,
                margin,
                tried,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_definite_combination_of_two_indefinite_forms() {
        // Q1 = diag(1, -1), Q2 = diag(1, 3): Q1 + Q2 = diag(2, 2) is definite, Q1 alone is not.
        let q1 = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
        let q2 = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 3.0]);
        let d = definite_combination(&[q1.clone(), q2], 1e-9, 3).expect("definite");
        assert!(d.positive);
        assert!(d.margin > 0.0 && d.eigenvalues[0] > 0.0);
        // x3' = x1 x2 type: a single indefinite form has no definite combination
        let q = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]);
        assert!(definite_combination(&[q], 1e-9, 3).is_none());
        assert!(definite_combination(&[q1 * f64::NAN], 1e-9, 3).is_none());
    }
}
