//! Quadratic Lyapunov certificates for linear systems `x' = A x`.
//!
//! The SDP (Clarabel) looks for `P` with `P >= I` and `-(A^T P + P A + 2 alpha P) >= I`
//! (homogeneous, so the unit margins only fix the scale), minimizing `tr P`. Its answer is then
//! rounded to dyadic rationals and checked **exactly**: `P > 0` and
//! `-(A^T P + P A + 2 alpha P) > 0` by rational LDL^T ([`super::exact::definiteness`]), with `A`
//! taken exactly as the `f64` matrix given. Only a validated `P` is a certificate; it proves
//! `V = x^T P x` decays with `V' <= -2 alpha V`, i.e. every eigenvalue of `A` has real part
//! `< -alpha`.

use super::exact::{self, Q, QMat};
use super::sdp::{LinExpr, Sdp, SdpStatus, SymExpr};
use nalgebra::DMatrix;
use std::time::Instant;

/// Grid of the rounding of the solver's `P`: `2^-30` (about 1e-9), far below the unit margins
/// of the SDP, so a sound solver answer survives rounding, and short enough for fast rationals.
pub const ROUND_BITS: u32 = 30;

/// A validated quadratic certificate.
#[derive(Clone, Debug)]
pub struct QuadraticCertificate {
    /// The rational `P`, as `f64` for reporting (each entry is a multiple of `2^-ROUND_BITS`,
    /// exactly representable).
    pub p: DMatrix<f64>,
    /// The rational `P` that was validated.
    pub p_exact: QMat,
    /// The decay rate `alpha` validated: `A^T P + P A + 2 alpha P < 0`.
    pub decay: f64,
    /// Smallest pivot of the exact LDL^T of `P` and of `-(A^T P + P A + 2 alpha P)`.
    pub min_pivot_p: f64,
    pub min_pivot_lyap: f64,
    /// Solver and validation times (s), solver iterations.
    pub solve_time: f64,
    pub validate_time: f64,
    pub iterations: u32,
}

/// The answer to "is there a quadratic certificate?".
#[derive(Clone, Debug)]
pub enum LinearOutcome {
    /// Found and validated exactly.
    Certified(QuadraticCertificate),
    /// No certificate: the solver did not solve, or its answer failed exact validation.
    Inconclusive(String),
}

impl LinearOutcome {
    pub fn certificate(&self) -> Option<&QuadraticCertificate> {
        match self {
            LinearOutcome::Certified(c) => Some(c),
            LinearOutcome::Inconclusive(_) => None,
        }
    }
}

/// Exact check of `P > 0` and `-(A^T P + P A + 2 alpha P) > 0` for each `A` of `mats` (given
/// exactly). Returns the smallest pivots, or why it failed.
pub fn validate_common(mats: &[QMat], p: &QMat, alpha: &Q) -> Result<(f64, f64), String> {
    let dp = exact::definiteness(p);
    if !dp.positive_definite {
        return Err("the rounded P is not positive definite (exact LDL^T)".into());
    }
    let mut min_l = f64::INFINITY;
    let two_alpha = alpha + alpha;
    let minus_one = -Q::from_integer(1.into());
    for (i, a) in mats.iter().enumerate() {
        let l = exact::lyapunov(a, p);
        // -(L + 2 alpha P)
        let m = exact::lincomb(&minus_one, &l, &(-&two_alpha), p);
        let d = exact::definiteness(&m);
        if !d.positive_definite {
            return Err(format!(
                "-(A^T P + P A + 2 alpha P) is not positive definite (exact LDL^T) for matrix {i}"
            ));
        }
        min_l = min_l.min(d.min_pivot);
    }
    Ok((dp.min_pivot, min_l))
}

/// Find and validate a common quadratic certificate for every matrix of `mats` with decay
/// rate `alpha >= 0` (one matrix: an ordinary Lyapunov certificate). The matrices are taken
/// exactly as the `f64` values given.
///
/// # Errors
/// Only if Clarabel refuses to set up the problem (an internal failure) or a matrix has a
/// non-finite entry.
pub fn certify_common(mats: &[DMatrix<f64>], alpha: f64) -> crate::Result<LinearOutcome> {
    let exact_mats: Vec<QMat> = mats
        .iter()
        .map(exact::exact_matrix)
        .collect::<Option<_>>()
        .ok_or_else(|| crate::Error::Input("certify: non-finite matrix entry".into()))?;
    certify_exact(mats, &exact_mats, alpha)
}

/// As [`certify_common`], but validating against the exact matrices `exact_mats` (for
/// matrices that are rational expressions, such as a parameter family at a box vertex); the
/// `f64` matrices `mats` only feed the solver.
///
/// # Errors
/// As [`certify_common`].
pub fn certify_exact(
    mats: &[DMatrix<f64>],
    exact_mats: &[QMat],
    alpha: f64,
) -> crate::Result<LinearOutcome> {
    let n = mats.first().map(|a| a.nrows()).unwrap_or(0);
    if n == 0
        || mats.len() != exact_mats.len()
        || mats.iter().any(|a| a.nrows() != n || a.ncols() != n)
    {
        return Err(crate::Error::Input(
            "certify: matrices must be square, same size".into(),
        ));
    }
    let alpha_q = exact::exact(alpha)
        .ok_or_else(|| crate::Error::Input("certify: alpha not finite".into()))?;
    let mut sdp = Sdp::new();
    let p = sdp.sym(n);
    let pe = p.expr();
    sdp.psd(&(&pe - &SymExpr::identity(n, 1.0)));
    for a in mats {
        let decay = pe.lyapunov(a).plus_scaled(&pe, 2.0 * alpha);
        sdp.psd(&(&decay.scaled(-1.0) - &SymExpr::identity(n, 1.0)));
    }
    let mut tr = LinExpr::default();
    for i in 0..n {
        tr.add_term(p.var_index(i, i), 1.0);
    }
    sdp.minimize(tr);
    let sol = sdp.solve().map_err(crate::Error::Internal)?;
    if sol.status != SdpStatus::Solved {
        return Ok(LinearOutcome::Inconclusive(format!(
            "solver status {:?}",
            sol.status
        )));
    }
    let t0 = Instant::now();
    let pv = p.value(&sol.x);
    let Some(pq) = exact::round_symmetric(&pv, ROUND_BITS) else {
        return Ok(LinearOutcome::Inconclusive(
            "solver returned a non-finite P".into(),
        ));
    };
    let checked = validate_common(exact_mats, &pq, &alpha_q);
    let validate_time = t0.elapsed().as_secs_f64();
    match checked {
        Err(why) => Ok(LinearOutcome::Inconclusive(format!(
            "validation failed: {why}"
        ))),
        Ok((min_pivot_p, min_pivot_lyap)) => {
            let p_f = DMatrix::from_fn(n, n, |i, j| {
                num_traits::ToPrimitive::to_f64(&pq[i][j]).unwrap_or(f64::NAN)
            });
            Ok(LinearOutcome::Certified(QuadraticCertificate {
                p: p_f,
                p_exact: pq,
                decay: alpha,
                min_pivot_p,
                min_pivot_lyap,
                solve_time: sol.solve_time,
                validate_time,
                iterations: sol.iterations,
            }))
        }
    }
}

/// A quadratic certificate for one matrix with decay rate `alpha`.
///
/// # Errors
/// See [`certify_common`].
pub fn certify(a: &DMatrix<f64>, alpha: f64) -> crate::Result<LinearOutcome> {
    certify_common(std::slice::from_ref(a), alpha)
}

/// The result of the decay-rate bisection.
#[derive(Clone, Debug)]
pub struct DecayBisection {
    /// The certificate with the largest validated decay rate.
    pub best: QuadraticCertificate,
    /// The smallest decay rate tried that could not be certified (an upper end of the bracket
    /// the bisection stopped at; not a proof that no larger rate exists).
    pub failed_above: f64,
    pub steps: usize,
}

/// Relative width at which the decay-rate bisection stops.
pub const DECAY_REL_TOL: f64 = 1e-3;
/// Cap on bisection steps (each one SDP).
const MAX_DECAY_STEPS: usize = 40;

/// The largest decay rate `alpha` with a validated certificate, by bisection over
/// `[0, |A|_F]` (no certificate can exceed `|A|_F`, which bounds every |eigenvalue|).
/// `None` if not even `alpha = 0` can be certified.
///
/// # Errors
/// See [`certify_common`].
pub fn best_decay(a: &DMatrix<f64>) -> crate::Result<Option<DecayBisection>> {
    let LinearOutcome::Certified(mut best) = certify(a, 0.0)? else {
        return Ok(None);
    };
    let mut hi = a.norm();
    let mut lo = 0.0;
    let mut steps = 0;
    while hi - lo > DECAY_REL_TOL * hi.max(1e-12) && steps < MAX_DECAY_STEPS {
        let mid = 0.5 * (lo + hi);
        steps += 1;
        match certify(a, mid)? {
            LinearOutcome::Certified(c) => {
                lo = mid;
                best = c;
            }
            LinearOutcome::Inconclusive(_) => hi = mid,
        }
    }
    Ok(Some(DecayBisection {
        best,
        failed_above: hi,
        steps,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn certifies_a_hurwitz_matrix_and_validates_exactly() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -2.0]);
        let c = certify(&a, 0.0).unwrap();
        let c = c.certificate().expect("certified");
        assert!(c.min_pivot_p > 0.0 && c.min_pivot_lyap > 0.0);
    }

    #[test]
    fn refuses_an_unstable_matrix() {
        // Eigenvalues 1e-9 and -1: nothing may be certified.
        let a = DMatrix::from_row_slice(2, 2, &[1e-9, 1.0, 0.0, -1.0]);
        assert!(certify(&a, 0.0).unwrap().certificate().is_none());
    }

    #[test]
    fn decay_rate_matches_the_spectral_abscissa() {
        // Eigenvalues -1 +- i: the best quadratic decay rate is 1 (for a normal-izable 2x2 the
        // supremum equals minus the spectral abscissa); bisection must get below and close to it.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -2.0]);
        let b = best_decay(&a).unwrap().expect("certified");
        assert!(
            b.best.decay < 1.0 && b.best.decay > 0.95,
            "decay {}",
            b.best.decay
        );
    }
}
