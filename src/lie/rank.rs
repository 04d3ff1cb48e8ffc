//! Rank of the accessibility distribution at sampled states.
//!
//! At a state `x` the accessibility distribution is spanned by the values of all brackets of the
//! generators. The rank is decided on *column-normalised* bracket values (each bracket vector
//! divided by its Euclidean norm), so that the decision does not depend on the units or the
//! degree of the brackets: the smallest singular value of a set of unit columns is a
//! dimensionless measure (between 0 and 1) of how far they are from dependent.

use nalgebra::DMatrix;

use super::bracket::BracketSet;

/// A normalised singular value below this counts as zero. The compiled brackets are exact up to
/// rounding, a few units of 1e-16 relative per term for the short programs that brackets
/// compile to, so noise singular values stay below ~1e-13; 1e-8 leaves five orders of margin,
/// while any genuine independence is resolved down to 1e-8.
pub const RANK_TOL: f64 = 1e-8;

/// A bracket vector whose norm is at most this times `max(1, largest bracket norm at the state)`
/// is treated as the zero vector (it is at the level of rounding of the terms that produced it).
pub const ZERO_COLUMN_TOL: f64 = 1e-13;

/// Below this normalised sigma_min the fast Gram route hands over to a full SVD (the Gram matrix
/// squares the condition number, so tiny singular values need the direct route).
const GRAM_TRUST: f64 = 1e-4;

/// Singular values of the `n x k` matrix whose columns are `cols` (column-major), descending.
pub fn singular_values(cols: &[f64], n: usize, k: usize) -> Vec<f64> {
    if n == 0 || k == 0 {
        return Vec::new();
    }
    if cols.iter().any(|v| !v.is_finite()) {
        // never decomposed: callers check finiteness first and report such states; all zero
        // here can only lower a rank (never raise it)
        return vec![0.0; n.min(k)];
    }
    let m = DMatrix::from_column_slice(n, k, cols);
    let mut s: Vec<f64> = m.singular_values().iter().copied().collect();
    s.sort_by(|a, b| b.total_cmp(a));
    s
}

/// Normalise each column of `cols` (`n` rows) in place; returns the largest column norm.
/// Columns at rounding level (see [`ZERO_COLUMN_TOL`]) are set to zero.
pub fn normalize_columns(cols: &mut [f64], n: usize) -> f64 {
    let mut scale = 1.0_f64;
    let mut largest = 0.0_f64;
    for c in cols.chunks(n) {
        let nrm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
        scale = scale.max(nrm);
        largest = largest.max(nrm);
    }
    for c in cols.chunks_mut(n) {
        let nrm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
        if nrm <= ZERO_COLUMN_TOL * scale || !nrm.is_finite() {
            c.iter_mut().for_each(|v| *v = 0.0);
        } else {
            let inv = 1.0 / nrm;
            c.iter_mut().for_each(|v| *v *= inv);
        }
    }
    largest
}

/// Workspace for the fast smallest-singular-value routine of square matrices.
#[derive(Clone, Debug, Default)]
pub struct SigmaWorkspace {
    gram: Vec<f64>,
    l: Vec<f64>,
    linv: Vec<f64>,
}

/// Cholesky of `a - shift I` (`n x n`, row-major, symmetric) into `l` (lower); false if not
/// positive definite.
fn cholesky_shifted(a: &[f64], shift: f64, n: usize, l: &mut [f64]) -> bool {
    for i in 0..n {
        for j in 0..=i {
            let mut s = a[i * n + j] - if i == j { shift } else { 0.0 };
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            if i == j {
                if s.is_nan() || s <= 0.0 {
                    return false;
                }
                l[i * n + i] = s.sqrt();
            } else {
                l[i * n + j] = s / l[j * n + j];
            }
        }
    }
    true
}

/// The smallest eigenvalue of a symmetric positive definite `n x n` matrix (row-major) by
/// Laguerre's method on `det(A - lambda I)` from `lambda = 0`. For a polynomial with only real
/// roots, Laguerre's iterates started left of the smallest root increase monotonically towards
/// it, so every iterate is a lower bound; `(A - lambda I)^{-1}` from a Cholesky factor gives
/// `p'/p = -tr R` and `-(p'/p)' = tr R^2` exactly. Returns `None` when `A` is not positive
/// definite.
pub fn lambda_min_spd(a: &[f64], n: usize, ws: &mut SigmaWorkspace) -> Option<f64> {
    ws.l.resize(n * n, 0.0);
    ws.linv.resize(n * n, 0.0);
    let nf = n as f64;
    let mut lambda = 0.0_f64;
    if !cholesky_shifted(a, lambda, n, &mut ws.l) {
        return None;
    }
    for _ in 0..60 {
        // Linv = L^{-1} (lower triangular)
        let (l, linv) = (&ws.l, &mut ws.linv);
        for j in 0..n {
            for i in 0..n {
                linv[i * n + j] = 0.0;
            }
            linv[j * n + j] = 1.0 / l[j * n + j];
            for i in j + 1..n {
                let mut s = 0.0;
                for k in j..i {
                    s += l[i * n + k] * linv[k * n + j];
                }
                linv[i * n + j] = -s / l[i * n + i];
            }
        }
        // R = Linv^T Linv; tr R = |Linv|_F^2; tr R^2 = |R|_F^2
        let mut tr = 0.0;
        for v in linv.iter() {
            tr += v * v;
        }
        let mut tr2 = 0.0;
        for i in 0..n {
            for j in 0..n {
                let mut s = 0.0;
                for k in i.max(j)..n {
                    s += linv[k * n + i] * linv[k * n + j];
                }
                tr2 += s * s;
            }
        }
        let g = -tr;
        let h = tr2;
        let disc = ((nf - 1.0) * (nf * h - g * g)).max(0.0).sqrt();
        let step = nf / (g - disc); // negative: lambda moves right
        let next = lambda - step;
        if next.is_nan() || next <= lambda {
            break;
        }
        let converged = (next - lambda) <= 1e-15 * next.abs();
        if !cholesky_shifted(a, next, n, &mut ws.l) {
            // `next` is at the root (exactly, for a multiple root) or past it by rounding: the
            // root lies in (lambda, next]. The largest certified point below `next` bounds it.
            return Some(certified_below(a, n, lambda, next, ws));
        }
        lambda = next;
        if converged {
            break;
        }
    }
    Some(lambda)
}

/// The largest `t` in `[lo, hi)` found for which `a - t I` is positive definite, knowing that it
/// is so at `lo`: first just below `hi` (relative gaps 1e-15 .. 1e-4), then by bisection.
fn certified_below(a: &[f64], n: usize, lo: f64, hi: f64, ws: &mut SigmaWorkspace) -> f64 {
    for delta in [1e-15, 1e-13, 1e-11, 1e-9, 1e-7, 1e-5] {
        let t = hi * (1.0 - delta);
        if t > lo && cholesky_shifted(a, t, n, &mut ws.l) {
            return t;
        }
    }
    let (mut lo, mut hi) = (lo, hi);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if cholesky_shifted(a, mid, n, &mut ws.l) {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * hi {
            break;
        }
    }
    lo
}

/// The smallest singular value of the square `n x n` matrix with unit columns `cols`
/// (column-major): via the Gram matrix and [`lambda_min_spd`] when well conditioned, else by a
/// full SVD.
pub fn sigma_min_square(cols: &[f64], n: usize, ws: &mut SigmaWorkspace) -> f64 {
    if let Some(fast) = gram_lambda_min_fixed(cols, n) {
        return match fast {
            Some(l) if l.sqrt() >= GRAM_TRUST => l.sqrt(),
            _ => singular_values(cols, n, n).last().copied().unwrap_or(0.0),
        };
    }
    ws.gram.resize(n * n, 0.0);
    for i in 0..n {
        for j in 0..=i {
            let mut s = 0.0;
            for r in 0..n {
                s += cols[i * n + r] * cols[j * n + r];
            }
            ws.gram[i * n + j] = s;
            ws.gram[j * n + i] = s;
        }
    }
    let gram = std::mem::take(&mut ws.gram);
    let fast = lambda_min_spd(&gram, n, ws);
    ws.gram = gram;
    match fast {
        Some(l) if l.sqrt() >= GRAM_TRUST => l.sqrt(),
        _ => singular_values(cols, n, n).last().copied().unwrap_or(0.0),
    }
}

/// Greedy choice of spanning columns, in the given order (brackets sorted by degree): a column
/// is kept when its component orthogonal to the kept ones has norm above [`RANK_TOL`]
/// (modified Gram-Schmidt, twice). `cols` must have unit or zero columns. Returns the indices.
pub fn greedy_span(cols: &[f64], n: usize, k: usize) -> Vec<usize> {
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut kept = Vec::new();
    for j in 0..k {
        if basis.len() == n {
            break;
        }
        let mut v = cols[j * n..(j + 1) * n].to_vec();
        for _ in 0..2 {
            for b in &basis {
                let d: f64 = b.iter().zip(&v).map(|(a, c)| a * c).sum();
                v.iter_mut().zip(b).for_each(|(c, a)| *c -= d * a);
            }
        }
        let nrm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if nrm > RANK_TOL {
            v.iter_mut().for_each(|a| *a /= nrm);
            basis.push(v);
            kept.push(j);
        }
    }
    kept
}

/// Numerical rank and the rank decision's margin at one state.
#[derive(Clone, Debug, PartialEq)]
pub struct PointRank {
    /// Rank of the normalised bracket columns (singular values above [`RANK_TOL`]).
    pub rank: usize,
    /// The smallest normalised singular value of the chosen spanning columns (0 if none).
    pub sigma_min: f64,
    /// The largest normalised singular value that was still counted as zero (0 if none).
    pub largest_rejected: f64,
    /// Indices (into the bracket set) of the spanning columns chosen.
    pub spanning: Vec<usize>,
    /// The highest degree among the spanning columns.
    pub degree: usize,
}

/// Rank of the accessibility distribution at `x`, from the brackets of `set` (which should be
/// ordered by degree), by SVD of the normalised columns.
pub fn rank_at(set: &BracketSet, x: &[f64]) -> PointRank {
    let n = set.n();
    let k = set.len();
    let mut cols = vec![0.0; n * k];
    let mut regs = Vec::new();
    set.eval_into(x, &mut regs, &mut cols);
    normalize_columns(&mut cols, n);
    let sv = singular_values(&cols, n, k);
    let rank = sv.iter().filter(|s| **s > RANK_TOL).count();
    let largest_rejected = sv.iter().copied().find(|s| *s <= RANK_TOL).unwrap_or(0.0);
    let spanning = greedy_span(&cols, n, k);
    let sub: Vec<f64> = spanning
        .iter()
        .flat_map(|&j| cols[j * n..(j + 1) * n].iter().copied())
        .collect();
    let sigma_min = if spanning.is_empty() {
        0.0
    } else {
        singular_values(&sub, n, spanning.len())
            .last()
            .copied()
            .unwrap_or(0.0)
    };
    let degree = spanning
        .iter()
        .map(|&j| set.words[j].degree())
        .max()
        .unwrap_or(0);
    PointRank {
        rank,
        sigma_min,
        largest_rejected,
        spanning,
        degree,
    }
}

/// Smallest singular value of a square matrix with arbitrary columns (column-major), by the
/// Gram route when it is trustworthy relative to the matrix scale, else by SVD.
pub fn singular_values_square_fast(cols: &[f64], n: usize, ws: &mut SigmaWorkspace) -> f64 {
    let scale = cols.iter().map(|v| v * v).sum::<f64>().sqrt();
    if scale == 0.0 {
        return 0.0;
    }
    let unit: Vec<f64> = cols.iter().map(|v| v / scale).collect();
    // sigma_min_square's Gram path needs no unit columns, only a sensible scale
    scale * sigma_min_square(&unit, n, ws)
}

/// Numerical rank of `n x k` normalised columns (singular values above [`RANK_TOL`]).
pub fn numeric_rank(cols: &[f64], n: usize, k: usize) -> usize {
    singular_values(cols, n, k)
        .iter()
        .filter(|s| **s > RANK_TOL)
        .count()
}

/// Fixed-size versions of the Gram/Laguerre routine, so that the compiler unrolls the loops and
/// drops bounds checks for the small `n` of sampled checks.
#[allow(
    clippy::needless_range_loop,
    reason = "index notation mirrors the matrix formulas"
)]
mod fixed {
    #[inline(always)]
    fn chol<const N: usize>(a: &[[f64; N]; N], shift: f64, l: &mut [[f64; N]; N]) -> bool {
        for i in 0..N {
            for j in 0..=i {
                let mut s = a[i][j] - if i == j { shift } else { 0.0 };
                for k in 0..j {
                    s -= l[i][k] * l[j][k];
                }
                if i == j {
                    if s.is_nan() || s <= 0.0 {
                        return false;
                    }
                    l[i][i] = s.sqrt();
                } else {
                    l[i][j] = s / l[j][j];
                }
            }
        }
        true
    }

    fn certified_below<const N: usize>(
        a: &[[f64; N]; N],
        lo: f64,
        hi: f64,
        l: &mut [[f64; N]; N],
    ) -> f64 {
        for delta in [1e-15, 1e-13, 1e-11, 1e-9, 1e-7, 1e-5] {
            let t = hi * (1.0 - delta);
            if t > lo && chol(a, t, l) {
                return t;
            }
        }
        let (mut lo, mut hi) = (lo, hi);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if chol(a, mid, l) {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo <= 1e-15 * hi {
                break;
            }
        }
        lo
    }

    /// See [`super::lambda_min_spd`]; same algorithm on fixed-size arrays.
    pub fn lambda_min<const N: usize>(a: &[[f64; N]; N]) -> Option<f64> {
        let mut l = [[0.0; N]; N];
        let nf = N as f64;
        let mut lambda = 0.0_f64;
        if !chol(a, lambda, &mut l) {
            return None;
        }
        for _ in 0..60 {
            let mut linv = [[0.0; N]; N];
            for j in 0..N {
                linv[j][j] = 1.0 / l[j][j];
                for i in j + 1..N {
                    let mut s = 0.0;
                    for k in j..i {
                        s += l[i][k] * linv[k][j];
                    }
                    linv[i][j] = -s / l[i][i];
                }
            }
            let mut tr = 0.0;
            for row in &linv {
                for v in row {
                    tr += v * v;
                }
            }
            let mut tr2 = 0.0;
            for i in 0..N {
                for j in 0..=i {
                    let mut s = 0.0;
                    for k in i..N {
                        s += linv[k][i] * linv[k][j];
                    }
                    tr2 += if i == j { s * s } else { 2.0 * s * s };
                }
            }
            let g = -tr;
            let disc = ((nf - 1.0) * (nf * tr2 - g * g)).max(0.0).sqrt();
            let next = lambda - nf / (g - disc);
            if next.is_nan() || next <= lambda {
                break;
            }
            let converged = (next - lambda) <= 1e-15 * next.abs();
            if !chol(a, next, &mut l) {
                return Some(certified_below(a, lambda, next, &mut l));
            }
            lambda = next;
            if converged {
                break;
            }
        }
        Some(lambda)
    }

    /// Gram matrix of `N` columns of length `N` (column-major slice) and its smallest eigenvalue.
    pub fn gram_lambda_min<const N: usize>(cols: &[f64]) -> Option<f64> {
        let mut g = [[0.0; N]; N];
        for i in 0..N {
            for j in 0..=i {
                let mut s = 0.0;
                for r in 0..N {
                    s += cols[i * N + r] * cols[j * N + r];
                }
                g[i][j] = s;
                g[j][i] = s;
            }
        }
        lambda_min(&g)
    }
}

/// `lambda_min` of the Gram matrix of `n` unit columns, on fixed-size arrays for `n <= 8`.
fn gram_lambda_min_fixed(cols: &[f64], n: usize) -> Option<Option<f64>> {
    Some(match n {
        1 => fixed::gram_lambda_min::<1>(cols),
        2 => fixed::gram_lambda_min::<2>(cols),
        3 => fixed::gram_lambda_min::<3>(cols),
        4 => fixed::gram_lambda_min::<4>(cols),
        5 => fixed::gram_lambda_min::<5>(cols),
        6 => fixed::gram_lambda_min::<6>(cols),
        7 => fixed::gram_lambda_min::<7>(cols),
        8 => fixed::gram_lambda_min::<8>(cols),
        _ => return None,
    })
}
