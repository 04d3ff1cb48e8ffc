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
    // a non-finite matrix is never decomposed: rank 0, no singular values
    let mut sv: Vec<f64> = if m.nrows() == 0 || m.ncols() == 0 || m.iter().any(|v| !v.is_finite()) {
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

/// Kalman rank test of `(A, B)`: the dimension of the controllable subspace by the orthogonal
/// staircase ([`staircase`]) on the balanced pair (kept under this name; no powers of `A` are
/// formed).
#[expect(non_snake_case, reason = "control-theory notation")]
pub fn kalman_rank(A: &DMatrix<f64>, B: &DMatrix<f64>) -> RankTest {
    staircase(A, B, RANK_RTOL).test
}

/// The controllable subspace of `(A, B)` by the orthogonal staircase (Van Dooren 1981; Paige
/// 1981): `Q_1` = range of `B`, then `Q_{k+1}` = the part of `A Q_k` orthogonal to
/// `Q_1 .. Q_k`, each block's rank decided by an SVD. Only orthogonal transformations are
/// applied, so the rank decisions are backward stable, unlike the rank of
/// `[B, AB, ..., A^{n-1} B]`, whose columns grow or shrink like powers of `A`. A singular
/// value counts as zero below `rtol` times the norm of the block's source (`|B|` for the
/// first block, `|A|` after), so a constant rescaling of `A` or `B` changes no decision.
#[derive(Clone, Debug)]
pub struct Staircase {
    /// Orthonormal basis of the controllable subspace (columns).
    pub basis: Vec<Vec<f64>>,
    /// Sizes of the staircase blocks.
    pub blocks: Vec<usize>,
    /// `rank` = dimension of the controllable subspace; the singular values are those of every
    /// block, relative to the block's source norm.
    pub test: RankTest,
}

#[expect(non_snake_case, reason = "control-theory notation")]
pub fn staircase(A: &DMatrix<f64>, B: &DMatrix<f64>, rtol: f64) -> Staircase {
    let n = A.nrows();
    let (na, nb) = (A.norm(), B.norm());
    let mut basis: Vec<DVectorF> = Vec::new();
    let mut blocks = Vec::new();
    let mut all_sv = Vec::new();
    let (mut smallest_kept, mut largest_dropped) = (1.0_f64, 0.0_f64);
    let mut src = B.clone();
    let mut src_norm = nb;
    while basis.len() < n && src.ncols() > 0 && src_norm > 0.0 {
        // project out the basis found so far (twice, for orthogonality to rounding)
        for _ in 0..2 {
            for q in &basis {
                for j in 0..src.ncols() {
                    let c = q.dot(&src.column(j));
                    let mut col = src.column_mut(j);
                    col.axpy(-c, q, 1.0);
                }
            }
        }
        let cols = src.ncols().max(n);
        let mut m = DMatrix::zeros(n, cols);
        m.columns_mut(0, src.ncols()).copy_from(&src);
        let svd = m.svd(true, false);
        let Some(u) = svd.u else { break };
        let mut new: Vec<DVectorF> = Vec::new();
        for (k, &s) in svd.singular_values.iter().enumerate() {
            let rel = s / src_norm;
            all_sv.push(rel);
            if rel > rtol && basis.len() + new.len() < n {
                smallest_kept = smallest_kept.min(rel);
                new.push(u.column(k).into_owned());
            } else {
                largest_dropped = largest_dropped.max(rel);
            }
        }
        if new.is_empty() {
            break;
        }
        blocks.push(new.len());
        let mut next = DMatrix::zeros(n, new.len());
        for (j, q) in new.iter().enumerate() {
            next.set_column(j, &(A * q));
        }
        basis.extend(new);
        src = next;
        src_norm = na;
    }
    all_sv.sort_by(|a, b| b.total_cmp(a));
    let rank = basis.len();
    Staircase {
        basis: basis.iter().map(|q| q.iter().copied().collect()).collect(),
        blocks,
        test: RankTest {
            rank,
            singular_values: all_sv,
            threshold: rtol,
            smallest_kept_rel: if rank > 0 { smallest_kept } else { 1.0 },
            largest_dropped_rel: largest_dropped,
        },
    }
}

type DVectorF = nalgebra::DVector<f64>;

/// `(D^-1 A D, D^-1 B C)` with `D = diag(state_scale)` and `C` scaling each column of
/// `D^-1 B` to unit norm: the pair in the model's own units (a state divided by its scale), so
/// that rescaling states (with their scale) and inputs leaves it unchanged.
#[expect(non_snake_case, reason = "control-theory notation")]
pub fn balanced(
    A: &DMatrix<f64>,
    B: &DMatrix<f64>,
    state_scale: &[f64],
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = A.nrows();
    let mut a = A.clone();
    let mut b = B.clone();
    for i in 0..n {
        for j in 0..n {
            a[(i, j)] *= state_scale[j] / state_scale[i];
        }
        for j in 0..b.ncols() {
            b[(i, j)] /= state_scale[i];
        }
    }
    for j in 0..b.ncols() {
        let c = b.column(j).norm();
        if c > 0.0 {
            b.column_mut(j).scale_mut(1.0 / c);
        }
    }
    (a, b)
}

/// Rank of `[A B]` (the Jacobian of `(x, u) -> f(x, u)`), normalized as a whole (call it on the
/// [`balanced`] pair for unit invariance).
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
