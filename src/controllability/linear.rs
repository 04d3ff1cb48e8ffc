//! The linear test: Jacobian linearization at an equilibrium by forward AD, and the Kalman rank.

use nalgebra::DMatrix;
use num_dual::Dual64;

use crate::system::Dynamics;

/// Relative rank threshold for the Kalman matrix and for `[A B]`: a singular value counts as
/// zero when it is below `RANK_RTOL * sigma_max` of the (normalized) matrix.
///
/// Justification: `A` and `B` come from forward AD, exact up to rounding (relative error a few
/// ulps, ~1e-16); the Kalman matrix of the normalized pair (`|A| = |B| = 1`) is a product of at
/// most `n - 1` such factors, so rounding stays below ~`n * 1e-15`. `1e-9` leaves six orders of
/// magnitude above rounding, and a system whose distance to uncontrollability is below `1e-9`
/// of its scale is uncontrollable for every practical purpose (its model coefficients are not
/// known to nine digits). The evidence reports the singular values on both sides of the cut.
pub const RANK_RTOL: f64 = 1e-9;

/// `f(x, u)` and its Jacobians `A = df/dx`, `B = df/du` at one point.
#[derive(Clone, Debug)]
#[expect(non_snake_case, reason = "control-theory notation")]
pub struct Linearization {
    pub f: Vec<f64>,
    pub A: DMatrix<f64>,
    pub B: DMatrix<f64>,
}

/// The Jacobian of `z = (x, u) -> f(x, u)` at `z` (`n x (n + m)`), by forward AD (one dual
/// evaluation per column), together with the value `f(z)`.
pub fn jacobian_z<D: Dynamics + ?Sized>(sys: &D, z: &[f64]) -> (Vec<f64>, DMatrix<f64>) {
    let (n, m) = (sys.n_states(), sys.n_inputs());
    let nz = n + m;
    let mut jac = DMatrix::zeros(n, nz);
    let mut value = vec![0.0; n];
    let mut zd: Vec<Dual64> = z.iter().map(|&v| Dual64::from_re(v)).collect();
    for j in 0..nz {
        zd[j].eps = 1.0;
        let out = sys.eval(&zd[..n], &zd[n..]);
        for i in 0..n {
            jac[(i, j)] = out[i].eps;
            if j == 0 {
                value[i] = out[i].re;
            }
        }
        zd[j].eps = 0.0;
    }
    if nz == 0 {
        let out = sys.eval::<f64>(&[], &[]);
        value = out;
    }
    (value, jac)
}

/// `f`, `A`, `B` at `(x, u)`.
pub fn linearize<D: Dynamics + ?Sized>(sys: &D, x: &[f64], u: &[f64]) -> Linearization {
    let n = sys.n_states();
    let z: Vec<f64> = x.iter().chain(u.iter()).copied().collect();
    let (f, j) = jacobian_z(sys, &z);
    let a = j.columns(0, n).into_owned();
    let b = j.columns(n, sys.n_inputs()).into_owned();
    Linearization { f, A: a, B: b }
}

/// A numerical rank with the singular values on both sides of the cut.
#[derive(Clone, Debug)]
pub struct RankTest {
    pub rank: usize,
    /// All singular values, descending, of the matrix as tested (after normalization).
    pub singular_values: Vec<f64>,
    /// The cut: singular values below it count as zero.
    pub threshold: f64,
    /// Smallest singular value counted as non-zero, relative to the largest (1 when rank 0).
    pub smallest_kept_rel: f64,
    /// Largest singular value counted as zero, relative to the largest (0 when full rank).
    pub largest_dropped_rel: f64,
}

/// Numerical rank of `m` with the relative threshold `rtol`.
pub fn rank_test(m: &DMatrix<f64>, rtol: f64) -> RankTest {
    let mut sv: Vec<f64> = if m.nrows() == 0 || m.ncols() == 0 {
        vec![]
    } else {
        m.singular_values().iter().copied().collect()
    };
    sv.sort_by(|a, b| b.total_cmp(a));
    let smax = sv.first().copied().unwrap_or(0.0);
    let threshold = rtol * smax;
    let rank = if smax > 0.0 {
        sv.iter().filter(|&&s| s > threshold).count()
    } else {
        0
    };
    let rel = |s: f64| if smax > 0.0 { s / smax } else { 0.0 };
    RankTest {
        rank,
        smallest_kept_rel: if rank > 0 { rel(sv[rank - 1]) } else { 1.0 },
        largest_dropped_rel: sv.get(rank).map(|&s| rel(s)).unwrap_or(0.0),
        singular_values: sv,
        threshold,
    }
}

/// The Kalman controllability matrix `[B, AB, ..., A^{n-1} B]` of the normalized pair
/// `(A / |A|, B / |B|)` (normalizing scales the column blocks and leaves the rank unchanged,
/// but keeps powers of a large or small `A` from swamping the threshold).
#[expect(non_snake_case, reason = "control-theory notation")]
pub fn kalman_matrix(A: &DMatrix<f64>, B: &DMatrix<f64>) -> DMatrix<f64> {
    let n = A.nrows();
    let m = B.ncols();
    let na = A.norm();
    let nb = B.norm();
    let a = if na > 0.0 { A / na } else { A.clone() };
    let b = if nb > 0.0 { B / nb } else { B.clone() };
    let mut k = DMatrix::zeros(n, n * m);
    let mut blk = b;
    for i in 0..n {
        k.columns_mut(i * m, m).copy_from(&blk);
        blk = &a * &blk;
    }
    k
}

/// Kalman rank test of `(A, B)`.
#[expect(non_snake_case, reason = "control-theory notation")]
pub fn kalman_rank(A: &DMatrix<f64>, B: &DMatrix<f64>) -> RankTest {
    rank_test(&kalman_matrix(A, B), RANK_RTOL)
}

/// Rank of `[A B]` (the Jacobian of `(x, u) -> f(x, u)`), each block normalized.
#[expect(non_snake_case, reason = "control-theory notation")]
pub fn jacobian_rank(A: &DMatrix<f64>, B: &DMatrix<f64>) -> RankTest {
    let n = A.nrows();
    let m = B.ncols();
    let mut j = DMatrix::zeros(n, n + m);
    j.columns_mut(0, n).copy_from(A);
    j.columns_mut(n, m).copy_from(B);
    let s = j.norm();
    if s > 0.0 {
        j /= s;
    }
    rank_test(&j, RANK_RTOL)
}

/// Matrix as nested rows (for JSON evidence).
pub fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect())
        .collect()
}
