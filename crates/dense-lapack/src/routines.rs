//! Safe, slice-based BLAS/LAPACK routines with the reference semantics (column-major, leading
//! dimensions, Fortran flags). Matrices are `&[T]` of length at least `ld * (cols - 1) + rows`.
//!
//! Each function returns `Err(k)` when its k-th argument (1-based, in the Fortran argument order)
//! is invalid, as the reference `xerbla` reports it; LAPACK routines return `Ok(info)` with
//! `info > 0` for numerical failures as LAPACK defines them.

use nalgebra::RealField;

/// The scalar types provided: `f32` (the `s` routines) and `f64` (the `d` routines).
pub trait Real: RealField + Copy {
    /// The value as an `f64` (for workspace sizes written into `work[0]`).
    fn from_count(n: usize) -> Self;
    /// Widening to `f64` (the decompositions run in `f64` on faer).
    fn widen(self) -> f64;
    /// Narrowing from `f64` (rounding to nearest).
    fn narrow(x: f64) -> Self;
}
impl Real for f32 {
    fn from_count(n: usize) -> Self {
        n as f32
    }
    fn widen(self) -> f64 {
        f64::from(self)
    }
    fn narrow(x: f64) -> Self {
        x as f32
    }
}
impl Real for f64 {
    fn from_count(n: usize) -> Self {
        n as f64
    }
    fn widen(self) -> f64 {
        self
    }
    fn narrow(x: f64) -> Self {
        x
    }
}

/// Argument error: the 1-based position of the first invalid argument.
pub type ArgError = i32;

fn upper(c: u8) -> u8 {
    c.to_ascii_uppercase()
}

fn is_trans(c: u8) -> Option<bool> {
    match upper(c) {
        b'N' => Some(false),
        b'T' | b'C' => Some(true),
        _ => None,
    }
}

fn is_upper(c: u8) -> Option<bool> {
    match upper(c) {
        b'U' => Some(true),
        b'L' => Some(false),
        _ => None,
    }
}

/// Index of element `i` (0-based) of a strided vector of length `len`, as BLAS defines it for
/// negative increments (the vector then starts at the far end).
fn vidx(i: usize, len: usize, inc: i32) -> usize {
    if inc > 0 {
        i * inc as usize
    } else {
        (len - 1 - i) * inc.unsigned_abs() as usize
    }
}

fn check_ld(ld: usize, rows: usize) -> bool {
    ld >= rows.max(1)
}

/// The BLAS update `c := alpha s + beta c`, where `beta = 0` overwrites `c` without reading it
/// (so NaN or garbage in an output buffer does not propagate, as the reference BLAS specifies).
#[inline]
fn blas_update<T: Real>(c: &mut T, alpha: T, s: T, beta: T) {
    *c = if beta == T::zero() {
        alpha * s
    } else {
        alpha * s + beta * *c
    };
}

/// `C := alpha op(A) op(B) + beta C`, `op(A)` m x k, `op(B)` k x n.
pub fn gemm<T: Real>(
    transa: u8,
    transb: u8,
    m: usize,
    n: usize,
    k: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    b: &[T],
    ldb: usize,
    beta: T,
    c: &mut [T],
    ldc: usize,
) -> Result<(), ArgError> {
    let ta = is_trans(transa).ok_or(1)?;
    let tb = is_trans(transb).ok_or(2)?;
    if !check_ld(lda, if ta { k } else { m }) {
        return Err(8);
    }
    if !check_ld(ldb, if tb { n } else { k }) {
        return Err(10);
    }
    if !check_ld(ldc, m) {
        return Err(13);
    }
    if m == 0 || n == 0 {
        return Ok(());
    }
    let opa = |i: usize, l: usize| if ta { a[l + i * lda] } else { a[i + l * lda] };
    let opb = |l: usize, j: usize| if tb { b[j + l * ldb] } else { b[l + j * ldb] };
    for j in 0..n {
        for i in 0..m {
            let mut s = T::zero();
            if alpha != T::zero() {
                for l in 0..k {
                    s += opa(i, l) * opb(l, j);
                }
            }
            let cij = &mut c[i + j * ldc];
            blas_update(cij, alpha, s, beta);
        }
    }
    Ok(())
}

/// `y := alpha op(A) x + beta y`, A m x n.
pub fn gemv<T: Real>(
    trans: u8,
    m: usize,
    n: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    x: &[T],
    incx: i32,
    beta: T,
    y: &mut [T],
    incy: i32,
) -> Result<(), ArgError> {
    let t = is_trans(trans).ok_or(1)?;
    if !check_ld(lda, m) {
        return Err(6);
    }
    if incx == 0 {
        return Err(8);
    }
    if incy == 0 {
        return Err(11);
    }
    let (lenx, leny) = if t { (m, n) } else { (n, m) };
    if m == 0 || n == 0 {
        return Ok(());
    }
    for i in 0..leny {
        let mut s = T::zero();
        for l in 0..lenx {
            let aij = if t { a[l + i * lda] } else { a[i + l * lda] };
            s += aij * x[vidx(l, lenx, incx)];
        }
        let yi = &mut y[vidx(i, leny, incy)];
        blas_update(yi, alpha, s, beta);
    }
    Ok(())
}

/// The symmetric matrix stored in the `up` (or lower) triangle of `a`.
fn sym<T: Real>(a: &[T], lda: usize, up: bool, i: usize, j: usize) -> T {
    let (r, c) = if (i <= j) == up { (i, j) } else { (j, i) };
    a[r + c * lda]
}

/// `y := alpha A x + beta y`, A symmetric n x n, only the `uplo` triangle referenced.
pub fn symv<T: Real>(
    uplo: u8,
    n: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    x: &[T],
    incx: i32,
    beta: T,
    y: &mut [T],
    incy: i32,
) -> Result<(), ArgError> {
    let up = is_upper(uplo).ok_or(1)?;
    if !check_ld(lda, n) {
        return Err(5);
    }
    if incx == 0 {
        return Err(7);
    }
    if incy == 0 {
        return Err(10);
    }
    for i in 0..n {
        let mut s = T::zero();
        for l in 0..n {
            s += sym(a, lda, up, i, l) * x[vidx(l, n, incx)];
        }
        let yi = &mut y[vidx(i, n, incy)];
        blas_update(yi, alpha, s, beta);
    }
    Ok(())
}

/// Is `(i, j)` in the `up` (or lower) triangle?
fn in_tri(up: bool, i: usize, j: usize) -> bool {
    if up { i <= j } else { i >= j }
}

/// `C := alpha A A^T + beta C` (trans = N, A n x k) or `alpha A^T A + beta C` (trans = T,
/// A k x n); only the `uplo` triangle of C is written.
pub fn syrk<T: Real>(
    uplo: u8,
    trans: u8,
    n: usize,
    k: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    beta: T,
    c: &mut [T],
    ldc: usize,
) -> Result<(), ArgError> {
    let up = is_upper(uplo).ok_or(1)?;
    let t = is_trans(trans).ok_or(2)?;
    if !check_ld(lda, if t { k } else { n }) {
        return Err(7);
    }
    if !check_ld(ldc, n) {
        return Err(10);
    }
    let at = |i: usize, l: usize| if t { a[l + i * lda] } else { a[i + l * lda] };
    for j in 0..n {
        for i in 0..n {
            if !in_tri(up, i, j) {
                continue;
            }
            let mut s = T::zero();
            for l in 0..k {
                s += at(i, l) * at(j, l);
            }
            let cij = &mut c[i + j * ldc];
            blas_update(cij, alpha, s, beta);
        }
    }
    Ok(())
}

/// `C := alpha (A B^T + B A^T) + beta C` (trans = N, A and B n x k) or
/// `alpha (A^T B + B^T A) + beta C` (trans = T, k x n); only the `uplo` triangle of C is written.
pub fn syr2k<T: Real>(
    uplo: u8,
    trans: u8,
    n: usize,
    k: usize,
    alpha: T,
    a: &[T],
    lda: usize,
    b: &[T],
    ldb: usize,
    beta: T,
    c: &mut [T],
    ldc: usize,
) -> Result<(), ArgError> {
    let up = is_upper(uplo).ok_or(1)?;
    let t = is_trans(trans).ok_or(2)?;
    let rows = if t { k } else { n };
    if !check_ld(lda, rows) {
        return Err(7);
    }
    if !check_ld(ldb, rows) {
        return Err(9);
    }
    if !check_ld(ldc, n) {
        return Err(12);
    }
    let at = |i: usize, l: usize| if t { a[l + i * lda] } else { a[i + l * lda] };
    let bt = |i: usize, l: usize| if t { b[l + i * ldb] } else { b[i + l * ldb] };
    for j in 0..n {
        for i in 0..n {
            if !in_tri(up, i, j) {
                continue;
            }
            let mut s = T::zero();
            for l in 0..k {
                s += at(i, l) * bt(j, l) + bt(i, l) * at(j, l);
            }
            let cij = &mut c[i + j * ldc];
            blas_update(cij, alpha, s, beta);
        }
    }
    Ok(())
}

/// Storage index of factor element `(i, j)`, `i >= j`, of the lower factor L (`up = false`) or
/// of its transpose U = L^T (`up = true`).
fn fidx(up: bool, i: usize, j: usize, lda: usize) -> usize {
    if up { j + i * lda } else { i + j * lda }
}

/// Cholesky factorization `A = L L^T` (`uplo = L`, into the lower triangle) or `A = U^T U`
/// (`uplo = U`, into the upper triangle); the other triangle is neither read nor written.
/// `Ok(k > 0)`: the leading minor of order k is not positive definite.
pub fn potrf<T: Real>(uplo: u8, n: usize, a: &mut [T], lda: usize) -> Result<i32, ArgError> {
    let up = is_upper(uplo).ok_or(1)?;
    if !check_ld(lda, n) {
        return Err(4);
    }
    for j in 0..n {
        let mut d = a[fidx(up, j, j, lda)];
        for l in 0..j {
            let v = a[fidx(up, j, l, lda)];
            d -= v * v;
        }
        // Not positive, or NaN/inf (LAPACK tests DISNAN): the minor is not positive definite.
        if d <= T::zero() || !d.is_finite() {
            a[fidx(up, j, j, lda)] = d;
            return Ok(j as i32 + 1);
        }
        let djj = d.sqrt();
        a[fidx(up, j, j, lda)] = djj;
        for i in j + 1..n {
            let mut s = a[fidx(up, i, j, lda)];
            for l in 0..j {
                s -= a[fidx(up, i, l, lda)] * a[fidx(up, j, l, lda)];
            }
            a[fidx(up, i, j, lda)] = s / djj;
        }
    }
    Ok(0)
}

/// Solve `A X = B` with the factor from [`potrf`] (same `uplo`); B (n x nrhs) is overwritten.
pub fn potrs<T: Real>(
    uplo: u8,
    n: usize,
    nrhs: usize,
    a: &[T],
    lda: usize,
    b: &mut [T],
    ldb: usize,
) -> Result<i32, ArgError> {
    let up = is_upper(uplo).ok_or(1)?;
    if !check_ld(lda, n) {
        return Err(5);
    }
    if !check_ld(ldb, n) {
        return Err(7);
    }
    for c in 0..nrhs {
        let col = &mut b[c * ldb..c * ldb + n];
        // L y = b
        for i in 0..n {
            let mut s = col[i];
            for l in 0..i {
                s -= a[fidx(up, i, l, lda)] * col[l];
            }
            col[i] = s / a[fidx(up, i, i, lda)];
        }
        // L^T x = y
        for i in (0..n).rev() {
            let mut s = col[i];
            for l in i + 1..n {
                s -= a[fidx(up, l, i, lda)] * col[l];
            }
            col[i] = s / a[fidx(up, i, i, lda)];
        }
    }
    Ok(0)
}

/// Solve `A X = B` by LU with partial pivoting (`?getrf` + `?getrs`). On exit A holds the unit
/// lower L and U, `ipiv` the 1-based row interchanges, B the solution. `Ok(k > 0)`: U(k,k) is
/// exactly zero and no solution was computed.
pub fn gesv<T: Real>(
    n: usize,
    nrhs: usize,
    a: &mut [T],
    lda: usize,
    ipiv: &mut [i32],
    b: &mut [T],
    ldb: usize,
) -> Result<i32, ArgError> {
    if !check_ld(lda, n) {
        return Err(4);
    }
    if !check_ld(ldb, n) {
        return Err(7);
    }
    // Non-finite input: no factorization (info = the first column holding one).
    if let Some(j) = (0..n).find(|&j| (0..n).any(|i| !a[i + j * lda].is_finite())) {
        return Ok(j as i32 + 1);
    }
    let mut info = 0;
    for j in 0..n {
        let mut p = j;
        for i in j + 1..n {
            if a[i + j * lda].abs() > a[p + j * lda].abs() {
                p = i;
            }
        }
        ipiv[j] = p as i32 + 1;
        if a[p + j * lda] == T::zero() {
            if info == 0 {
                info = j as i32 + 1;
            }
            continue;
        }
        if p != j {
            for c in 0..n {
                a.swap(j + c * lda, p + c * lda);
            }
        }
        let piv = a[j + j * lda];
        for i in j + 1..n {
            a[i + j * lda] /= piv;
        }
        for c in j + 1..n {
            let ajc = a[j + c * lda];
            if ajc != T::zero() {
                for i in j + 1..n {
                    let lij = a[i + j * lda];
                    a[i + c * lda] -= lij * ajc;
                }
            }
        }
    }
    if info != 0 {
        return Ok(info);
    }
    for c in 0..nrhs {
        let col = &mut b[c * ldb..c * ldb + n];
        for (j, &p) in ipiv.iter().enumerate().take(n) {
            col.swap(j, p as usize - 1);
        }
        for i in 0..n {
            let mut s = col[i];
            for l in 0..i {
                s -= a[i + l * lda] * col[l];
            }
            col[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = col[i];
            for l in i + 1..n {
                s -= a[i + l * lda] * col[l];
            }
            col[i] = s / a[i + i * lda];
        }
    }
    Ok(0)
}

/// Minimal `lwork` and `liwork` of `?syevr` (LAPACK: max(1, 26n) and max(1, 10n)).
pub fn syevr_workspace(n: usize) -> (usize, usize) {
    ((26 * n).max(1), (10 * n).max(1))
}

/// Outputs of [`syevr`].
pub struct SyevrOut<'a, T> {
    /// Number of eigenvalues found.
    pub m: &'a mut i32,
    /// Eigenvalues, ascending (first `m` entries).
    pub w: &'a mut [T],
    /// Eigenvectors as columns (n x m, leading dimension `ldz`); only touched if `jobz = V`.
    pub z: &'a mut [T],
    pub ldz: usize,
    /// Support of each eigenvector (1-based first and last nonzero row); full support here.
    pub isuppz: &'a mut [i32],
    pub work: &'a mut [T],
    pub lwork: i32,
    pub iwork: &'a mut [i32],
    pub liwork: i32,
}

/// Eigenvalues (and, with `jobz = V`, eigenvectors) of the symmetric matrix in the `uplo`
/// triangle of `a`: all of them (`range = A`), those in `(vl, vu]` (`range = V`) or those with
/// 1-based indices `il..=iu` (`range = I`). `abstol` is accepted and ignored (faer's solver
/// runs to full precision). With `lwork = -1` or `liwork = -1` only the workspace sizes are
/// written into `work[0]` and `iwork[0]`.
pub fn syevr<T: Real>(
    jobz: u8,
    range: u8,
    uplo: u8,
    n: usize,
    a: &mut [T],
    lda: usize,
    vl: T,
    vu: T,
    il: i32,
    iu: i32,
    out: SyevrOut<'_, T>,
) -> Result<i32, ArgError> {
    let wantz = match upper(jobz) {
        b'V' => true,
        b'N' => false,
        _ => return Err(1),
    };
    let rng = upper(range);
    if !matches!(rng, b'A' | b'V' | b'I') {
        return Err(2);
    }
    let up = is_upper(uplo).ok_or(3)?;
    if !check_ld(lda, n) {
        return Err(6);
    }
    if rng == b'V' && n > 0 && vl >= vu {
        return Err(8);
    }
    if rng == b'I' && (il < 1 || il as usize > n.max(1)) {
        return Err(9);
    }
    if rng == b'I' && (iu < il.min(n as i32) || iu as usize > n) {
        return Err(10);
    }
    if wantz && out.ldz < n.max(1) {
        return Err(15);
    }
    let (lw, liw) = syevr_workspace(n);
    if out.lwork == -1 || out.liwork == -1 {
        out.work[0] = T::from_count(lw);
        out.iwork[0] = liw as i32;
        return Ok(0);
    }
    if (out.lwork as i64) < lw as i64 {
        return Err(18);
    }
    if (out.liwork as i64) < liw as i64 {
        return Err(20);
    }
    // Non-finite input: the decomposition fails (LAPACK's info > 0), before any iteration.
    let s = faer::Mat::<f64>::from_fn(n, n, |i, j| sym(a, lda, up, i, j).widen());
    if (0..n).any(|j| (0..n).any(|i| !s[(i, j)].is_finite())) {
        return Ok(1);
    }
    // faer's self-adjoint eigensolver (tridiagonalisation + divide and conquer / QR with an
    // iteration bound): ascending eigenvalues, or an error on non-convergence.
    let (values, vectors): (Vec<f64>, Option<faer::Mat<f64>>) = if wantz {
        match s.self_adjoint_eigen(faer::Side::Lower) {
            Ok(e) => (
                (0..n).map(|i| e.S().column_vector()[i]).collect(),
                Some(e.U().to_owned()),
            ),
            Err(_) => return Ok(1),
        }
    } else {
        match s.self_adjoint_eigenvalues(faer::Side::Lower) {
            Ok(v) => (v, None),
            Err(_) => return Ok(1),
        }
    };
    if values.iter().any(|x| !x.is_finite()) {
        return Ok(1);
    }
    let eigenvalues: Vec<T> = values.iter().map(|&x| T::narrow(x)).collect();
    let order: Vec<usize> = (0..n).collect();
    let chosen: Vec<usize> = match rng {
        b'A' => order,
        b'V' => order
            .into_iter()
            .filter(|&i| eigenvalues[i] > vl && eigenvalues[i] <= vu)
            .collect(),
        _ => order[il as usize - 1..iu as usize].to_vec(),
    };
    *out.m = chosen.len() as i32;
    for (c, &i) in chosen.iter().enumerate() {
        out.w[c] = eigenvalues[i];
        if let Some(u) = &vectors {
            for r in 0..n {
                out.z[r + c * out.ldz] = T::narrow(u[(r, i)]);
            }
            if out.isuppz.len() >= 2 * c + 2 {
                out.isuppz[2 * c] = 1;
                out.isuppz[2 * c + 1] = n as i32;
            }
        }
    }
    Ok(0)
}

/// Which singular vectors to compute.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub enum SvdJob {
    /// The first min(m, n) columns of U (rows of V^T): LAPACK's `S`.
    Thin,
    /// None: LAPACK's `N`.
    None,
}

/// Minimal `lwork` of `?gesdd` (LAPACK's documented bounds, for the supported jobs).
pub fn gesdd_workspace(job: SvdJob, m: usize, n: usize) -> usize {
    let (mn, mx) = (m.min(n), m.max(n));
    match job {
        SvdJob::None => 3 * mn + mx.max(7 * mn),
        SvdJob::Thin => 3 * mn + mx.max(4 * mn * mn + 4 * mn),
    }
    .max(1)
}

/// Minimal `lwork` of `?gesvd` (LAPACK: max(1, 3 min(m,n) + max(m,n), 5 min(m,n))).
pub fn gesvd_workspace(m: usize, n: usize) -> usize {
    let (mn, mx) = (m.min(n), m.max(n));
    (3 * mn + mx).max(5 * mn).max(1)
}

/// Outputs of [`svd`].
pub struct SvdOut<'a, T> {
    /// Singular values, descending (min(m, n)).
    pub s: &'a mut [T],
    /// U, m x min(m, n), leading dimension `ldu` (written for [`SvdJob::Thin`]).
    pub u: &'a mut [T],
    pub ldu: usize,
    /// V^T, min(m, n) x n, leading dimension `ldvt` (written for [`SvdJob::Thin`]).
    pub vt: &'a mut [T],
    pub ldvt: usize,
}

/// Singular value decomposition `A = U diag(s) V^T` of the m x n matrix `a`, the computation
/// behind both `?gesdd` and `?gesvd`. `Ok(1)`: the iteration did not converge.
pub fn svd<T: Real>(
    job: SvdJob,
    m: usize,
    n: usize,
    a: &[T],
    lda: usize,
    out: SvdOut<'_, T>,
) -> Result<i32, ArgError> {
    let k = m.min(n);
    if k == 0 {
        return Ok(0);
    }
    let mat = faer::Mat::<f64>::from_fn(m, n, |i, j| a[i + j * lda].widen());
    // Non-finite input: the decomposition fails (info > 0) before any iteration.
    if (0..n).any(|j| (0..m).any(|i| !mat[(i, j)].is_finite())) {
        return Ok(1);
    }
    if job == SvdJob::None {
        let Ok(sv) = mat.singular_values() else {
            return Ok(1);
        };
        if sv.iter().any(|x| !x.is_finite()) {
            return Ok(1);
        }
        for (c, &x) in sv.iter().enumerate().take(k) {
            out.s[c] = T::narrow(x);
        }
        return Ok(0);
    }
    // faer's thin SVD: singular values nonnegative, non-increasing.
    let Ok(svd) = mat.thin_svd() else {
        return Ok(1);
    };
    let (u, v, sv) = (svd.U(), svd.V(), svd.S().column_vector());
    for c in 0..k {
        if !sv[c].is_finite() {
            return Ok(1);
        }
        out.s[c] = T::narrow(sv[c]);
        for r in 0..m {
            out.u[r + c * out.ldu] = T::narrow(u[(r, c)]);
        }
        for col in 0..n {
            out.vt[c + col * out.ldvt] = T::narrow(v[(col, c)]);
        }
    }
    Ok(0)
}
