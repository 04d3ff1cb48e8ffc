//! Exact rational arithmetic for validating certificates: rounding floating-point solver
//! output to short rationals, and deciding positive (semi)definiteness exactly by symmetric
//! Gaussian elimination (an LDL^T factorization, carried out fraction-free in `BigInt` on each
//! block of the nonzero pattern scaled to integers).
//!
//! Every `f64` is a dyadic rational, so a system matrix given in `f64` converts exactly
//! ([`exact`]); a solver's answer is rounded to a grid `2^-bits` ([`round_dyadic`]) so that the
//! exact arithmetic stays small.

use nalgebra::DMatrix;
use num_bigint::BigInt;
use num_integer::Integer;
use num_rational::BigRational;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// Exact rational numbers.
pub type Q = BigRational;

/// A dense square matrix of rationals, row-major `m[i][j]`.
pub type QMat = Vec<Vec<Q>>;

/// The exact value of a finite `f64` (`None` for NaN or infinity).
pub fn exact(x: f64) -> Option<Q> {
    BigRational::from_float(x)
}

/// `x` rounded to the nearest multiple of `2^-bits` (`None` for NaN or infinity).
pub fn round_dyadic(x: f64, bits: u32) -> Option<Q> {
    if !x.is_finite() {
        return None;
    }
    let scale = 2f64.powi(bits as i32);
    let n = exact((x * scale).round())?;
    Some(n / Q::from_integer(BigInt::one() << bits))
}

/// Exact conversion of a matrix (`None` if an entry is not finite).
pub fn exact_matrix(m: &DMatrix<f64>) -> Option<QMat> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| exact(m[(i, j)])).collect())
        .collect()
}

/// A symmetric matrix rounded to `2^-bits` (the upper triangle is read and mirrored).
pub fn round_symmetric(m: &DMatrix<f64>, bits: u32) -> Option<QMat> {
    let n = m.nrows();
    let mut out = vec![vec![Q::zero(); n]; n];
    for i in 0..n {
        for j in i..n {
            let v = round_dyadic(m[(i.min(j), i.max(j))], bits)?;
            out[i][j] = v.clone();
            out[j][i] = v;
        }
    }
    Some(out)
}

/// `a * b` for square rational matrices.
pub fn mul(a: &QMat, b: &QMat) -> QMat {
    let n = a.len();
    let k = b.len();
    let m = if k == 0 { 0 } else { b[0].len() };
    let mut c = vec![vec![Q::zero(); m]; n];
    for i in 0..n {
        for l in 0..k {
            if a[i][l].is_zero() {
                continue;
            }
            for j in 0..m {
                c[i][j] += &a[i][l] * &b[l][j];
            }
        }
    }
    c
}

/// The transpose.
pub fn transpose(a: &QMat) -> QMat {
    let n = a.len();
    let m = if n == 0 { 0 } else { a[0].len() };
    (0..m)
        .map(|j| (0..n).map(|i| a[i][j].clone()).collect())
        .collect()
}

/// `A^T P + P A`, exactly.
pub fn lyapunov(a: &QMat, p: &QMat) -> QMat {
    let l = mul(&transpose(a), p);
    let r = mul(p, a);
    l.iter()
        .zip(&r)
        .map(|(x, y)| x.iter().zip(y).map(|(u, v)| u + v).collect())
        .collect()
}

/// `sa a + sb b` entrywise.
pub fn lincomb(sa: &Q, a: &QMat, sb: &Q, b: &QMat) -> QMat {
    a.iter()
        .zip(b)
        .map(|(x, y)| x.iter().zip(y).map(|(u, v)| sa * u + sb * v).collect())
        .collect()
}

/// The outcome of an exact definiteness test.
#[derive(Clone, Debug, PartialEq)]
pub struct Definiteness {
    /// Every pivot of the elimination was positive (the matrix is positive definite).
    pub positive_definite: bool,
    /// The matrix is positive semidefinite.
    pub positive_semidefinite: bool,
    /// The smallest pivot met (as `f64`, for the report); for a PD matrix this is
    /// `min_k det(M_k) / det(M_{k-1})` over the pivot order used.
    pub min_pivot: f64,
}

/// Exact test of positive (semi)definiteness of a symmetric rational matrix, by symmetric
/// elimination: pick a remaining index with positive diagonal as pivot and take the Schur
/// complement (congruence keeps the inertia). A negative diagonal means not PSD; a zero diagonal
/// with a nonzero entry in its row means not PSD; a zero row is dropped (PSD, not PD). The
/// matrix is only read through its entries `m[i][j]`; it must be symmetric.
///
/// The matrix is first split into the blocks of its nonzero pattern (connected components:
/// after a symmetric permutation it is block diagonal, and it is PSD/PD iff every block is);
/// each block is scaled by the lcm of its denominators to integers and eliminated
/// fraction-free (`definiteness_integer`), so no rational is ever normalised.
pub fn definiteness(m: &QMat) -> Definiteness {
    let mut out = Definiteness {
        positive_definite: true,
        positive_semidefinite: true,
        min_pivot: f64::INFINITY,
    };
    for block in components(m) {
        let d = definiteness_integer(integer_block(m, &block));
        out.min_pivot = out.min_pivot.min(d.min_pivot);
        out.positive_definite &= d.positive_definite;
        if !d.positive_semidefinite {
            out.positive_definite = false;
            out.positive_semidefinite = false;
            break;
        }
    }
    if !out.min_pivot.is_finite() {
        out.min_pivot = 0.0;
    }
    out
}

/// The index sets of the connected components of the graph of nonzero entries of `m`.
fn components(m: &QMat) -> Vec<Vec<usize>> {
    let n = m.len();
    let mut seen = vec![false; n];
    let mut out = vec![];
    for start in 0..n {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let (mut block, mut stack) = (vec![], vec![start]);
        while let Some(i) = stack.pop() {
            block.push(i);
            for j in 0..n {
                let linked = !m[i][j].is_zero() || !m[j][i].is_zero();
                if linked && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            }
        }
        block.sort_unstable();
        out.push(block);
    }
    out
}

/// The principal submatrix on `idx` times the (positive) lcm of its denominators: an integer
/// matrix with the same inertia; the lcm is returned with it (pivots are reported unscaled).
fn integer_block(m: &QMat, idx: &[usize]) -> (Vec<Vec<BigInt>>, BigInt) {
    let mut l = BigInt::one();
    for &i in idx {
        for &j in idx {
            l = l.lcm(m[i][j].denom());
        }
    }
    let a = idx
        .iter()
        .map(|&i| idx.iter().map(|&j| (&m[i][j] * &l).to_integer()).collect())
        .collect();
    (a, l)
}

/// Fraction-free (Bareiss) symmetric elimination of an integer matrix `a` (scaled by `l > 0`
/// from the rational one). After pivots `k_1..k_t` the working entry `(i, j)` is the minor on
/// rows `{k_1..k_t, i}` and columns `{k_1..k_t, j}`, which is the Schur complement entry times
/// the last pivot (positive): signs and zeros are those of [`definiteness`]'s Schur
/// complements, and the divisions by the previous pivot are exact. The LDL^T pivot of step t is
/// `a_kk / (prev l)`; the smallest is found by cross-multiplication and converted once, so
/// `min_pivot` is the same `f64` as the rational elimination's.
fn definiteness_integer((mut a, l): (Vec<Vec<BigInt>>, BigInt)) -> Definiteness {
    let mut alive: Vec<usize> = (0..a.len()).collect();
    let mut pd = true;
    let mut prev = BigInt::one();
    // The smallest pivot so far as (numerator, denominator > 0).
    let mut smallest: Option<(BigInt, BigInt)> = None;
    // All pivots met are positive: a matrix found not PSD reports min(that, 0) = 0.
    let not_psd = || Definiteness {
        positive_definite: false,
        positive_semidefinite: false,
        min_pivot: 0.0,
    };
    while !alive.is_empty() {
        if alive.iter().any(|&i| a[i][i].is_negative()) {
            return not_psd();
        }
        let zero_rows: Vec<usize> = alive
            .iter()
            .copied()
            .filter(|&i| a[i][i].is_zero())
            .collect();
        if !zero_rows.is_empty() {
            if zero_rows
                .iter()
                .any(|&i| alive.iter().any(|&j| !a[i][j].is_zero()))
            {
                return not_psd();
            }
            alive.retain(|i| !zero_rows.contains(i));
            pd = false;
            continue;
        }
        // Pivot on the largest diagonal (the same order as the rational elimination: all
        // working diagonals carry the same positive factor).
        let k = pop_largest_diagonal(&mut alive, &a);
        let piv = a[k][k].clone();
        let den = &prev * &l;
        if smallest.as_ref().is_none_or(|(n, d)| &piv * d < n * &den) {
            smallest = Some((piv.clone(), den));
        }
        bareiss_step(&mut a, &alive, k, &piv, &prev);
        prev = piv;
    }
    let exact_min = smallest.map_or(f64::INFINITY, |(n, d)| Q::new(n, d).to_f64().unwrap_or(0.0));
    Definiteness {
        positive_definite: pd,
        positive_semidefinite: true,
        min_pivot: if pd { exact_min } else { exact_min.min(0.0) },
    }
}

/// `a_ij <- (piv a_ij - a_ik a_kj) / prev` on the alive indices (upper triangle, mirrored).
fn bareiss_step(a: &mut [Vec<BigInt>], alive: &[usize], k: usize, piv: &BigInt, prev: &BigInt) {
    let row: Vec<BigInt> = alive.iter().map(|&j| a[k][j].clone()).collect();
    for (ii, &i) in alive.iter().enumerate() {
        for (jj, &j) in alive.iter().enumerate().skip(ii) {
            let mut x = piv * &a[i][j];
            if !row[ii].is_zero() && !row[jj].is_zero() {
                x -= &row[ii] * &row[jj];
            }
            if !prev.is_one() {
                debug_assert!((&x % prev).is_zero(), "Bareiss division must be exact");
                x /= prev;
            }
            a[i][j] = x.clone();
            a[j][i] = x;
        }
    }
}

/// Remove from `alive` (non-empty) the index with the largest diagonal entry of `a`, and return
/// it: the pivot order of both eliminations.
fn pop_largest_diagonal<T: Ord>(alive: &mut Vec<usize>, a: &[Vec<T>]) -> usize {
    let (pos, &k) = alive
        .iter()
        .enumerate()
        .max_by(|x, y| a[*x.1][*x.1].cmp(&a[*y.1][*y.1]))
        .expect("alive is non-empty");
    alive.remove(pos);
    k
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The previous elimination in `BigRational` (normalising every entry): the oracle the
    /// fraction-free one is compared with.
    /// Exact test of positive (semi)definiteness of a symmetric rational matrix, by symmetric
    /// elimination: pick a remaining index with positive diagonal as pivot and take the Schur
    /// complement (congruence keeps the inertia). A negative diagonal means not PSD; a zero diagonal
    /// with a nonzero entry in its row means not PSD; a zero row is dropped (PSD, not PD). The
    /// matrix is only read through its entries `m[i][j]`; it must be symmetric.
    fn definiteness_rational(m: &QMat) -> Definiteness {
        let n = m.len();
        let mut a: QMat = m.clone();
        let mut alive: Vec<usize> = (0..n).collect();
        let mut pd = true;
        let mut min_pivot = f64::INFINITY;
        let not_psd = |min_pivot: f64| Definiteness {
            positive_definite: false,
            positive_semidefinite: false,
            min_pivot: min_pivot.min(0.0),
        };
        while !alive.is_empty() {
            // A negative diagonal entry: not PSD.
            if alive.iter().any(|&i| a[i][i].is_negative()) {
                return not_psd(min_pivot);
            }
            // Zero diagonal: its row must vanish; then drop it.
            let mut dropped = false;
            for pos in (0..alive.len()).rev() {
                let i = alive[pos];
                if a[i][i].is_zero() {
                    if alive.iter().any(|&j| !a[i][j].is_zero()) {
                        return not_psd(min_pivot);
                    }
                    alive.remove(pos);
                    pd = false;
                    min_pivot = min_pivot.min(0.0);
                    dropped = true;
                }
            }
            if dropped {
                continue;
            }
            // Pivot on the largest diagonal (any positive one would do; the largest keeps the
            // numbers tame).
            let k = pop_largest_diagonal(&mut alive, &a);
            let piv = a[k][k].clone();
            min_pivot = min_pivot.min(piv.to_f64().unwrap_or(0.0));
            let row: Vec<Q> = alive.iter().map(|&j| a[k][j].clone()).collect();
            for (ii, &i) in alive.iter().enumerate() {
                if row[ii].is_zero() {
                    continue;
                }
                let f = &row[ii] / &piv;
                for (jj, &j) in alive.iter().enumerate() {
                    if !row[jj].is_zero() {
                        let d = &f * &row[jj];
                        a[i][j] -= d;
                    }
                }
            }
        }
        Definiteness {
            positive_definite: pd,
            positive_semidefinite: true,
            min_pivot: if min_pivot.is_finite() {
                min_pivot
            } else {
                0.0
            },
        }
    }

    fn q(v: i64) -> Q {
        Q::from_integer(BigInt::from(v))
    }

    fn qm(rows: &[&[i64]]) -> QMat {
        rows.iter()
            .map(|r| r.iter().map(|&v| q(v)).collect())
            .collect()
    }

    #[test]
    fn definiteness_of_textbook_matrices() {
        // Sylvester: leading minors 2, 3, 4 > 0.
        let pd = qm(&[&[2, -1, 0], &[-1, 2, -1], &[0, -1, 2]]);
        assert!(definiteness(&pd).positive_definite);
        // Rank one: PSD, not PD.
        let psd = qm(&[&[1, 2], &[2, 4]]);
        let d = definiteness(&psd);
        assert!(d.positive_semidefinite && !d.positive_definite);
        // Indefinite: det < 0.
        let ind = qm(&[&[1, 2], &[2, 1]]);
        assert!(!definiteness(&ind).positive_semidefinite);
        // Zero diagonal with a nonzero off-diagonal: indefinite.
        let z = qm(&[&[0, 1], &[1, 5]]);
        assert!(!definiteness(&z).positive_semidefinite);
        // A zero row is fine for PSD.
        let zr = qm(&[&[0, 0], &[0, 5]]);
        let d = definiteness(&zr);
        assert!(d.positive_semidefinite && !d.positive_definite);
    }

    #[test]
    fn tiny_margins_are_decided_exactly() {
        // [[1, 1], [1, 1 + 2^-60]]: PD with determinant 2^-60, invisible to f64 eigenvalues of
        // nearby matrices; and [[1, 1], [1, 1 - 2^-60]] is indefinite.
        let eps = Q::new(BigInt::one(), BigInt::one() << 60);
        let a = vec![vec![q(1), q(1)], vec![q(1), q(1) + &eps]];
        assert!(definiteness(&a).positive_definite);
        let b = vec![vec![q(1), q(1)], vec![q(1), q(1) - &eps]];
        assert!(!definiteness(&b).positive_semidefinite);
    }

    /// Random symmetric rational matrices `B^T D B` (D diagonal with some zero or negative
    /// entries, B with dyadic and thirds entries), some with a block pattern: the fraction-free
    /// block elimination agrees with the rational one on PD, PSD and the smallest pivot.
    #[test]
    fn fraction_free_agrees_with_the_rational_elimination() {
        let mut rng = crate::rng::Rng::new(0xBA2E155, 3);
        let mut kinds = [0usize; 3];
        for case in 0..300 {
            let n = 1 + case % 7;
            let r = |rng: &mut crate::rng::Rng| {
                let k = (rng.range(-8.0, 8.0)).round() as i64;
                Q::new(
                    k.into(),
                    if rng.range(0.0, 1.0) < 0.5 {
                        3.into()
                    } else {
                        64.into()
                    },
                )
            };
            let b: QMat = (0..n)
                .map(|_| (0..n).map(|_| r(&mut rng)).collect())
                .collect();
            let d: Vec<Q> = (0..n)
                .map(|i| match (case + i) % 5 {
                    0 => Q::zero(),
                    1 if case % 3 == 0 => q(-1),
                    _ => r(&mut rng).abs(),
                })
                .collect();
            let mut m = vec![vec![Q::zero(); n]; n];
            for i in 0..n {
                for j in 0..n {
                    for k in 0..n {
                        m[i][j] += &b[k][i] * &d[k] * &b[k][j];
                    }
                }
            }
            if case % 4 == 1 && n > 2 {
                // Two blocks, interleaved: zero the entries between odd and even indices.
                for (i, row) in m.iter_mut().enumerate() {
                    for (j, x) in row.iter_mut().enumerate() {
                        if (i + j) % 2 == 1 {
                            *x = Q::zero();
                        }
                    }
                }
            }
            let (fast, slow) = (definiteness(&m), definiteness_rational(&m));
            kinds[usize::from(slow.positive_semidefinite) + usize::from(slow.positive_definite)] +=
                1;
            assert_eq!(
                fast.positive_definite, slow.positive_definite,
                "case {case}: {m:?}"
            );
            assert_eq!(
                fast.positive_semidefinite, slow.positive_semidefinite,
                "case {case}"
            );
            if slow.positive_semidefinite {
                // The same pivots (blocks in another order), the same exact conversion.
                assert_eq!(
                    fast.min_pivot.to_bits(),
                    slow.min_pivot.to_bits(),
                    "case {case}: {} vs {}",
                    fast.min_pivot,
                    slow.min_pivot
                );
            }
        }
        // Indefinite, PSD but singular, and PD matrices were all met.
        assert!(kinds.iter().all(|&k| k >= 20), "{kinds:?}");
    }

    #[test]
    fn rounding_is_to_the_grid() {
        let r = round_dyadic(0.1, 10).unwrap();
        assert_eq!(r, Q::new(BigInt::from(102), BigInt::from(1024)));
        assert!(round_dyadic(f64::NAN, 10).is_none());
        assert_eq!(
            exact(0.5).unwrap(),
            Q::new(BigInt::from(1), BigInt::from(2))
        );
    }
}
