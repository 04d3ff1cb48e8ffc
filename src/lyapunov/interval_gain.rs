//! Certified gain boxes for families `A(k)` that are **not** multi-affine in the gains: interval
//! matrices with vertex certificates.
//!
//! Over a box of gains, an enclosure `[A_lo, A_hi]` of every entry of `A(k)` (interval
//! arithmetic on the symbolic entries, [`crate::expr::interval`]) contains every `A(k)` of the
//! box. The Lyapunov derivative `x^T (A^T P + P A) x` is affine in each entry of `A`, so for
//! fixed `P` and `x` its maximum over the entry box is taken at a vertex: a common `P > 0` with
//! `A_v^T P + P A_v < 0` at every vertex `A_v` of the entry box (each varying entry at one of its
//! two bounds) certifies every `A(k)` in the gain box. The vertices are validated exactly
//! ([`certify_exact`], rational arithmetic), so the certificate does not rest on the solver. Only
//! entries that vary over the box count; boxes whose entry box has more than [`MAX_VERTICES`]
//! vertices are left undecided.

use nalgebra::DMatrix;

use super::exact::{self, QMat};
use super::gain::{Subdivision, routh_hurwitz, subdivide_with};
use super::linear::{LinearOutcome, certify_exact};

/// Most vertices of an entry box (2^8: eight entries varying): each is a constraint of one SDP.
pub const MAX_VERTICES: usize = 256;

/// A family known through an enclosure over boxes and its value at points.
pub trait IntervalFamily {
    /// Entrywise bounds of `A(k)` over the gain box `[lo, hi]`, `None` where not finite.
    fn enclose(&self, lo: &[f64], hi: &[f64]) -> Option<(DMatrix<f64>, DMatrix<f64>)>;
    /// `A(k)` at a point, `None` where not finite.
    fn at(&self, k: &[f64]) -> Option<DMatrix<f64>>;
}

fn to_exact(m: &DMatrix<f64>) -> Option<QMat> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| exact::exact(m[(i, j)])).collect())
        .collect()
}

fn hurwitz_at(fam: &impl IntervalFamily, k: &[f64]) -> bool {
    fam.at(k)
        .and_then(|a| to_exact(&a))
        .is_some_and(|q| routh_hurwitz(&q))
}

/// Try to certify every matrix between `lo` and `hi` (entrywise) with one validated `P`.
/// `Ok(false)` when not certified or when the entry box has too many vertices.
///
/// # Errors
/// As [`certify_exact`].
pub fn certify_entry_box(lo: &DMatrix<f64>, hi: &DMatrix<f64>) -> crate::Result<bool> {
    let varying: Vec<(usize, usize)> = (0..lo.nrows())
        .flat_map(|i| (0..lo.ncols()).map(move |j| (i, j)))
        .filter(|&(i, j)| lo[(i, j)] < hi[(i, j)])
        .collect();
    if varying.len() >= usize::BITS as usize || 1usize << varying.len() > MAX_VERTICES {
        return Ok(false);
    }
    let mut mats = Vec::new();
    let mut exact_mats = Vec::new();
    for mask in 0..1usize << varying.len() {
        let mut a = lo.clone();
        for (b, &(i, j)) in varying.iter().enumerate() {
            if mask >> b & 1 == 1 {
                a[(i, j)] = hi[(i, j)];
            }
        }
        let Some(q) = to_exact(&a) else {
            return Ok(false);
        };
        mats.push(a);
        exact_mats.push(q);
    }
    Ok(matches!(
        certify_exact(&mats, &exact_mats, 0.0)?,
        LinearOutcome::Certified(_)
    ))
}

/// Cover `[lo, hi]` by boxes as [`super::gain::subdivide`] does ([`subdivide_with`]), with the
/// interval-vertex certificate.
///
/// # Errors
/// As [`certify_entry_box`].
pub fn subdivide_interval(
    fam: &impl IntervalFamily,
    lo: &[f64],
    hi: &[f64],
    max_depth: usize,
) -> crate::Result<Subdivision> {
    subdivide_with(
        lo,
        hi,
        max_depth,
        |p| hurwitz_at(fam, p),
        |l, h| match fam.enclose(l, h) {
            Some((a_lo, a_hi)) => certify_entry_box(&a_lo, &a_hi),
            None => Ok(false),
        },
    )
}
