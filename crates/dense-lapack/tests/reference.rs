//! Each routine against reference results (hand-checked values, the test data of Clarabel's own
//! BLAS wrappers, and reconstruction identities), through the exported Fortran symbols exactly as
//! the `blas`/`lapack` crates call them, including the workspace-query conventions Clarabel
//! relies on.

use std::os::raw::{c_char, c_int};

// Link the crate that defines the symbols declared below.
use dense_lapack as _;

unsafe extern "C" {
    fn dgemm_(
        ta: *const c_char,
        tb: *const c_char,
        m: *const c_int,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        b: *const f64,
        ldb: *const c_int,
        beta: *const f64,
        c: *mut f64,
        ldc: *const c_int,
    );
    fn sgemm_(
        ta: *const c_char,
        tb: *const c_char,
        m: *const c_int,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f32,
        a: *const f32,
        lda: *const c_int,
        b: *const f32,
        ldb: *const c_int,
        beta: *const f32,
        c: *mut f32,
        ldc: *const c_int,
    );
    fn dgemv_(
        t: *const c_char,
        m: *const c_int,
        n: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        x: *const f64,
        incx: *const c_int,
        beta: *const f64,
        y: *mut f64,
        incy: *const c_int,
    );
    fn dsymv_(
        u: *const c_char,
        n: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        x: *const f64,
        incx: *const c_int,
        beta: *const f64,
        y: *mut f64,
        incy: *const c_int,
    );
    fn dsyrk_(
        u: *const c_char,
        t: *const c_char,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        beta: *const f64,
        c: *mut f64,
        ldc: *const c_int,
    );
    fn dsyr2k_(
        u: *const c_char,
        t: *const c_char,
        n: *const c_int,
        k: *const c_int,
        alpha: *const f64,
        a: *const f64,
        lda: *const c_int,
        b: *const f64,
        ldb: *const c_int,
        beta: *const f64,
        c: *mut f64,
        ldc: *const c_int,
    );
    fn dpotrf_(u: *const c_char, n: *const c_int, a: *mut f64, lda: *const c_int, info: *mut c_int);
    fn dpotrs_(
        u: *const c_char,
        n: *const c_int,
        nrhs: *const c_int,
        a: *const f64,
        lda: *const c_int,
        b: *mut f64,
        ldb: *const c_int,
        info: *mut c_int,
    );
    fn dgesv_(
        n: *const c_int,
        nrhs: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        ipiv: *mut c_int,
        b: *mut f64,
        ldb: *const c_int,
        info: *mut c_int,
    );
    fn dsyevr_(
        jobz: *const c_char,
        range: *const c_char,
        uplo: *const c_char,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        vl: *const f64,
        vu: *const f64,
        il: *const c_int,
        iu: *const c_int,
        abstol: *const f64,
        m: *mut c_int,
        w: *mut f64,
        z: *mut f64,
        ldz: *const c_int,
        isuppz: *mut c_int,
        work: *mut f64,
        lwork: *const c_int,
        iwork: *mut c_int,
        liwork: *const c_int,
        info: *mut c_int,
    );
    fn ssyevr_(
        jobz: *const c_char,
        range: *const c_char,
        uplo: *const c_char,
        n: *const c_int,
        a: *mut f32,
        lda: *const c_int,
        vl: *const f32,
        vu: *const f32,
        il: *const c_int,
        iu: *const c_int,
        abstol: *const f32,
        m: *mut c_int,
        w: *mut f32,
        z: *mut f32,
        ldz: *const c_int,
        isuppz: *mut c_int,
        work: *mut f32,
        lwork: *const c_int,
        iwork: *mut c_int,
        liwork: *const c_int,
        info: *mut c_int,
    );
    fn dgesdd_(
        jobz: *const c_char,
        m: *const c_int,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        s: *mut f64,
        u: *mut f64,
        ldu: *const c_int,
        vt: *mut f64,
        ldvt: *const c_int,
        work: *mut f64,
        lwork: *const c_int,
        iwork: *mut c_int,
        info: *mut c_int,
    );
    fn dgesvd_(
        jobu: *const c_char,
        jobvt: *const c_char,
        m: *const c_int,
        n: *const c_int,
        a: *mut f64,
        lda: *const c_int,
        s: *mut f64,
        u: *mut f64,
        ldu: *const c_int,
        vt: *mut f64,
        ldvt: *const c_int,
        work: *mut f64,
        lwork: *const c_int,
        info: *mut c_int,
    );
}

/// Agreement for results computed in a different order than the reference (a few ulps of the
/// magnitudes involved, which are at most ~100 here).
const TOL: f64 = 1e-12;

fn ch(c: u8) -> c_char {
    c as c_char
}

/// Column-major data of a row-major literal.
fn colmajor(rows: usize, cols: usize, row_major: &[f64]) -> Vec<f64> {
    let mut v = vec![0.0; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            v[i + j * rows] = row_major[i * cols + j];
        }
    }
    v
}

fn close(a: &[f64], b: &[f64], tol: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol)
}

/// A deterministic pseudo-random sequence in [-1, 1] (xorshift), enough for test matrices.
fn rand_vec(len: usize, seed: u64) -> Vec<f64> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    (0..len)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect()
}

fn naive_mul(m: usize, n: usize, k: usize, a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut c = vec![0.0; m * n];
    for j in 0..n {
        for i in 0..m {
            c[i + j * m] = (0..k).map(|l| a[i + l * m] * b[l + j * k]).sum();
        }
    }
    c
}

fn transpose(rows: usize, cols: usize, a: &[f64]) -> Vec<f64> {
    let mut t = vec![0.0; rows * cols];
    for i in 0..rows {
        for j in 0..cols {
            t[j + i * cols] = a[i + j * rows];
        }
    }
    t
}

#[test]
fn gemm_reference_values_and_all_transposes() {
    // Clarabel's gemm test: A 2x3, B 3x4, C = A B + C.
    let (m, n, k) = (2, 4, 3);
    let a = [1.0, 4.0, 2.0, 5.0, 3.0, 6.0];
    let b = [
        1.0, 5.0, 9.0, 2.0, 6.0, 10.0, 3.0, 7.0, 11.0, 4.0, 8.0, 12.0,
    ];
    let mut c = vec![2.0, 7.0, 6.0, 2.0, 0.0, 7.0, 4.0, 2.0];
    unsafe {
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &m,
            &n,
            &k,
            &1.0,
            a.as_ptr(),
            &m,
            b.as_ptr(),
            &k,
            &1.0,
            c.as_mut_ptr(),
            &m,
        );
    }
    assert_eq!(c, [40.0, 90.0, 50.0, 100.0, 50.0, 120.0, 60.0, 130.0]);
    // C (4x2) = B^T A^T.
    let mut c = vec![0.0; 8];
    unsafe {
        dgemm_(
            &ch(b'T'),
            &ch(b'T'),
            &n,
            &m,
            &k,
            &1.0,
            b.as_ptr(),
            &k,
            a.as_ptr(),
            &m,
            &0.0,
            c.as_mut_ptr(),
            &n,
        );
    }
    assert_eq!(c, [38.0, 44.0, 50.0, 56.0, 83.0, 98.0, 113.0, 128.0]);

    // Every transpose combination, with padded leading dimensions, against a naive product;
    // beta = 0 must ignore NaN in C (the reference BLAS does not read C then).
    let (m, n, k) = (3usize, 5usize, 4usize);
    let a = rand_vec(m * k, 1);
    let b = rand_vec(k * n, 2);
    let want = naive_mul(m, n, k, &a, &b);
    for (ta, tb) in [(b'N', b'N'), (b'T', b'N'), (b'N', b'T'), (b'T', b'T')] {
        let (ar, ac, asrc) = if ta == b'T' {
            (k, m, transpose(m, k, &a))
        } else {
            (m, k, a.clone())
        };
        let (br, bc, bsrc) = if tb == b'T' {
            (n, k, transpose(k, n, &b))
        } else {
            (k, n, b.clone())
        };
        let (lda, ldb, ldc) = (ar + 2, br + 1, m + 3);
        let mut ap = vec![f64::NAN; lda * ac];
        for j in 0..ac {
            ap[j * lda..j * lda + ar].copy_from_slice(&asrc[j * ar..j * ar + ar]);
        }
        let mut bp = vec![f64::NAN; ldb * bc];
        for j in 0..bc {
            bp[j * ldb..j * ldb + br].copy_from_slice(&bsrc[j * br..j * br + br]);
        }
        let mut cp = vec![f64::NAN; ldc * n];
        let (mi, ni, ki, ldai, ldbi, ldci) = (
            m as c_int,
            n as c_int,
            k as c_int,
            lda as c_int,
            ldb as c_int,
            ldc as c_int,
        );
        unsafe {
            dgemm_(
                &ch(ta),
                &ch(tb),
                &mi,
                &ni,
                &ki,
                &2.0,
                ap.as_ptr(),
                &ldai,
                bp.as_ptr(),
                &ldbi,
                &0.0,
                cp.as_mut_ptr(),
                &ldci,
            );
        }
        for j in 0..n {
            for i in 0..m {
                assert!(
                    (cp[i + j * ldc] - 2.0 * want[i + j * m]).abs() < TOL,
                    "{ta} {tb}"
                );
            }
            // Padding rows are untouched.
            assert!(cp[m + j * ldc].is_nan());
        }
    }
}

#[test]
fn sgemm_single_precision() {
    let a = [1.0f32, 4.0, 2.0, 5.0, 3.0, 6.0];
    let b = [
        1.0f32, 5.0, 9.0, 2.0, 6.0, 10.0, 3.0, 7.0, 11.0, 4.0, 8.0, 12.0,
    ];
    let mut c = vec![2.0f32, 7.0, 6.0, 2.0, 0.0, 7.0, 4.0, 2.0];
    let (m, n, k) = (2, 4, 3);
    unsafe {
        sgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &m,
            &n,
            &k,
            &1.0,
            a.as_ptr(),
            &m,
            b.as_ptr(),
            &k,
            &1.0,
            c.as_mut_ptr(),
            &m,
        );
    }
    assert_eq!(c, [40.0, 90.0, 50.0, 100.0, 50.0, 120.0, 60.0, 130.0]);
}

#[test]
fn gemv_reference_values_and_negative_increment() {
    let a = colmajor(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let (m, n, one) = (2, 3, 1);
    let x = [1.0, 2.0, 3.0];
    let mut y = [-1.0, -2.0];
    unsafe {
        dgemv_(
            &ch(b'N'),
            &m,
            &n,
            &2.0,
            a.as_ptr(),
            &m,
            x.as_ptr(),
            &one,
            &3.0,
            y.as_mut_ptr(),
            &one,
        );
    }
    assert_eq!(y, [25.0, 58.0]);
    let x = [1.0, 2.0];
    let mut y = [-1.0, -2.0, -3.0];
    unsafe {
        dgemv_(
            &ch(b'T'),
            &m,
            &n,
            &2.0,
            a.as_ptr(),
            &m,
            x.as_ptr(),
            &one,
            &3.0,
            y.as_mut_ptr(),
            &one,
        );
    }
    assert_eq!(y, [15.0, 18.0, 21.0]);
    // incx = -1 reverses x: A [3, 2, 1]^T = [10, 28]; incy = 2 writes every other entry.
    let x = [1.0, 2.0, 3.0];
    let mut y = [0.0, 9.0, 0.0];
    let (minus, two) = (-1, 2);
    unsafe {
        dgemv_(
            &ch(b'N'),
            &m,
            &n,
            &1.0,
            a.as_ptr(),
            &m,
            x.as_ptr(),
            &minus,
            &0.0,
            y.as_mut_ptr(),
            &two,
        );
    }
    assert_eq!(y, [10.0, 9.0, 28.0]);
}

#[test]
fn symv_reads_only_its_triangle() {
    // Clarabel's symv test; the unused triangle holds garbage that must not be read.
    let up = colmajor(3, 3, &[1.0, 2.0, 4.0, 99.0, 3.0, 5.0, 99.0, 99.0, 6.0]);
    let lo = colmajor(3, 3, &[1.0, 99.0, 99.0, 2.0, 3.0, 99.0, 4.0, 5.0, 6.0]);
    let (n, one) = (3, 1);
    for (u, a) in [(b'U', up), (b'L', lo)] {
        let x = [1.0, -2.0, 3.0];
        let mut y = [-4.0, -1.0, 3.0];
        unsafe {
            dsymv_(
                &ch(u),
                &n,
                &2.0,
                a.as_ptr(),
                &n,
                x.as_ptr(),
                &one,
                &3.0,
                y.as_mut_ptr(),
                &one,
            );
        }
        assert_eq!(y, [6.0, 19.0, 33.0]);
    }
}

#[test]
fn syrk_and_syr2k_reference_values() {
    // Clarabel's syrk test: C = A A^T (upper), and C = 2 A^T A + C (upper, C = ones).
    let a = colmajor(2, 3, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let (two, three) = (2, 3);
    let mut c = vec![0.0; 4];
    unsafe {
        dsyrk_(
            &ch(b'U'),
            &ch(b'N'),
            &two,
            &three,
            &1.0,
            a.as_ptr(),
            &two,
            &0.0,
            c.as_mut_ptr(),
            &two,
        );
    }
    assert_eq!(c, colmajor(2, 2, &[14.0, 32.0, 0.0, 77.0]));
    let mut c = vec![1.0; 9];
    unsafe {
        dsyrk_(
            &ch(b'U'),
            &ch(b'T'),
            &three,
            &two,
            &2.0,
            a.as_ptr(),
            &two,
            &1.0,
            c.as_mut_ptr(),
            &three,
        );
    }
    assert_eq!(
        c,
        colmajor(3, 3, &[35.0, 45.0, 55.0, 1.0, 59.0, 73.0, 1.0, 1.0, 91.0])
    );
    // Lower triangle variant: the mirror image.
    let mut c = vec![1.0; 9];
    unsafe {
        dsyrk_(
            &ch(b'L'),
            &ch(b'T'),
            &three,
            &two,
            &2.0,
            a.as_ptr(),
            &two,
            &1.0,
            c.as_mut_ptr(),
            &three,
        );
    }
    assert_eq!(
        c,
        colmajor(3, 3, &[35.0, 1.0, 1.0, 45.0, 59.0, 1.0, 55.0, 73.0, 91.0])
    );

    // Clarabel's syr2k test: C = 2 (A B^T + B A^T) + I, upper.
    let a = colmajor(3, 2, &[1.0, -5.0, -4.0, 3.0, 2.0, 6.0]);
    let b = colmajor(3, 2, &[4.0, 5.0, 2.0, -2.0, -3.0, -2.0]);
    let mut c = colmajor(3, 3, &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    unsafe {
        dsyr2k_(
            &ch(b'U'),
            &ch(b'N'),
            &three,
            &two,
            &2.0,
            a.as_ptr(),
            &three,
            b.as_ptr(),
            &three,
            &1.0,
            c.as_mut_ptr(),
            &three,
        );
    }
    assert_eq!(
        c,
        colmajor(
            3,
            3,
            &[-83.0, 22.0, 90.0, 0.0, -55.0, -4.0, 0.0, 0.0, -71.0]
        )
    );
}

#[test]
fn potrf_potrs_reference_and_failure_index() {
    // S = L L^T with L = [[2,0,0],[-1,sqrt 11,0],[2, 2/sqrt 11, ...]]; check against Clarabel's
    // 3x3 data: S X = B with X known.
    let s = colmajor(3, 3, &[8.0, -2.0, 4.0, -2.0, 12.0, 2.0, 4.0, 2.0, 6.0]);
    let x = colmajor(3, 2, &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    let b0 = colmajor(3, 2, &[22.0, 32.0, 44.0, 56.0, 40.0, 52.0]);
    let (n, two) = (3, 2);
    for uplo in [b'L', b'U'] {
        let mut f = s.clone();
        // Garbage in the other triangle must survive untouched.
        for j in 0..3 {
            for i in 0..3 {
                if (uplo == b'L' && i < j) || (uplo == b'U' && i > j) {
                    f[i + j * 3] = 77.0;
                }
            }
        }
        let mut info = -99;
        unsafe { dpotrf_(&ch(uplo), &n, f.as_mut_ptr(), &n, &mut info) };
        assert_eq!(info, 0);
        // First column of L (or row of U): sqrt 8, -2/sqrt 8, 4/sqrt 8.
        let r8 = 8f64.sqrt();
        let l10 = if uplo == b'L' { f[1] } else { f[3] };
        assert!((f[0] - r8).abs() < TOL && (l10 + 2.0 / r8).abs() < TOL);
        for j in 0..3 {
            for i in 0..3 {
                if (uplo == b'L' && i < j) || (uplo == b'U' && i > j) {
                    assert_eq!(f[i + j * 3], 77.0);
                }
            }
        }
        let mut b = b0.clone();
        unsafe {
            dpotrs_(
                &ch(uplo),
                &n,
                &two,
                f.as_ptr(),
                &n,
                b.as_mut_ptr(),
                &n,
                &mut info,
            )
        };
        assert_eq!(info, 0);
        assert!(close(&b, &x, TOL), "{b:?}");
    }
    // Not positive definite at the second leading minor: info = 2.
    let mut f = colmajor(3, 3, &[1.0, 2.0, 0.0, 2.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    let mut info = 0;
    unsafe { dpotrf_(&ch(b'L'), &n, f.as_mut_ptr(), &n, &mut info) };
    assert_eq!(info, 2);
    // An invalid uplo is argument 1.
    unsafe { dpotrf_(&ch(b'X'), &n, f.as_mut_ptr(), &n, &mut info) };
    assert_eq!(info, -1);
}

#[test]
fn gesv_reference_pivots_and_singularity() {
    // Clarabel's LU test: exact solution.
    let mut a = colmajor(3, 3, &[3.0, 2.0, 4.0, 2.0, 0.0, 2.0, 4.0, 2.0, 3.0]);
    let mut b = colmajor(3, 2, &[-5.0, 13.0, -2.0, 4.0, -2.0, 9.0]);
    let (n, two) = (3, 2);
    let mut ipiv = [0; 3];
    let mut info = -1;
    unsafe {
        dgesv_(
            &n,
            &two,
            a.as_mut_ptr(),
            &n,
            ipiv.as_mut_ptr(),
            b.as_mut_ptr(),
            &n,
            &mut info,
        )
    };
    assert_eq!(info, 0);
    assert!(
        close(&b, &colmajor(3, 2, &[1.0, -1.0, 0.0, 2.0, -2.0, 3.0]), TOL),
        "{b:?}"
    );
    // Partial pivoting picks |4| in column 1 (row 3, 1-based).
    assert_eq!(ipiv[0], 3);
    // A singular matrix: info > 0.
    let mut a = colmajor(2, 2, &[1.0, 2.0, 2.0, 4.0]);
    let mut b = vec![1.0, 1.0];
    let (n, one) = (2, 1);
    let mut ipiv = [0; 2];
    unsafe {
        dgesv_(
            &n,
            &one,
            a.as_mut_ptr(),
            &n,
            ipiv.as_mut_ptr(),
            b.as_mut_ptr(),
            &n,
            &mut info,
        )
    };
    assert_eq!(info, 2);
}

/// `?syevr` called exactly as Clarabel calls it: a query with lwork = liwork = -1 into
/// one-element buffers, then resizing to `work[0]`, `iwork[0]`, then the real call.
fn syevr_like_clarabel(a: &[f64], n: usize, jobz: u8) -> (Vec<f64>, Vec<f64>) {
    let ni = n as c_int;
    let mut a = a.to_vec();
    let mut w = vec![0.0; n];
    let mut z = vec![0.0; n * n];
    let mut isuppz = vec![0; 2 * n];
    let mut work = vec![1.0];
    let mut iwork = vec![1];
    let (mut lwork, mut liwork) = (-1, -1);
    let mut m = 0;
    let mut info = 0;
    for i in 0..2 {
        unsafe {
            dsyevr_(
                &ch(jobz),
                &ch(b'A'),
                &ch(b'U'),
                &ni,
                a.as_mut_ptr(),
                &ni,
                &0.0,
                &0.0,
                &0,
                &0,
                &-1.0,
                &mut m,
                w.as_mut_ptr(),
                z.as_mut_ptr(),
                &ni,
                isuppz.as_mut_ptr(),
                work.as_mut_ptr(),
                &lwork,
                iwork.as_mut_ptr(),
                &liwork,
                &mut info,
            );
        }
        assert_eq!(info, 0);
        if i == 0 {
            // LAPACK's documented minima: lwork >= max(1, 26 n), liwork >= max(1, 10 n).
            assert!(work[0] >= (26 * n) as f64 && iwork[0] >= (10 * n) as c_int);
            lwork = work[0] as c_int;
            liwork = iwork[0];
            work.resize(lwork as usize, 0.0);
            iwork.resize(liwork as usize, 0);
        }
    }
    assert_eq!(m, n as c_int);
    (w, z)
}

#[test]
fn syevr_reference_eigenvalues_vectors_and_workspace() {
    // Clarabel's eigen test (lower triangle garbage: only the upper one is read).
    let s = colmajor(
        4,
        4,
        &[
            3.0, 2.0, 4.0, 0.0, 2.0, 0.0, 2.0, 0.0, 4.0, 2.0, 3.0, 0.0, 0.0, 0.0, 0.0, 9.0,
        ],
    );
    let mut garbage = s.clone();
    for j in 0..4 {
        for i in j + 1..4 {
            garbage[i + j * 4] = -50.0;
        }
    }
    let (w, _) = syevr_like_clarabel(&garbage, 4, b'N');
    assert!(close(&w, &[-1.0, -1.0, 8.0, 9.0], 1e-12), "{w:?}");
    let (w, z) = syevr_like_clarabel(&garbage, 4, b'V');
    // S = Z diag(w) Z^T and Z^T Z = I.
    for i in 0..4 {
        for j in 0..4 {
            let r: f64 = (0..4).map(|k| z[i + k * 4] * w[k] * z[j + k * 4]).sum();
            assert!((r - s[i + j * 4]).abs() < 1e-12);
            let o: f64 = (0..4).map(|k| z[k + i * 4] * z[k + j * 4]).sum();
            assert!((o - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
        }
    }
    // A real call with too small a workspace is refused as LAPACK refuses it (argument 18).
    let (n, small) = (4, 4);
    let mut a = s.clone();
    let (mut w, mut z) = (vec![0.0; 4], vec![0.0; 16]);
    let (mut isuppz, mut work, mut iwork) = (vec![0; 8], vec![0.0; 4], vec![0; 40]);
    let (mut m, mut info, liwork) = (0, 0, 40);
    unsafe {
        dsyevr_(
            &ch(b'V'),
            &ch(b'A'),
            &ch(b'U'),
            &n,
            a.as_mut_ptr(),
            &n,
            &0.0,
            &0.0,
            &0,
            &0,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &n,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &small,
            iwork.as_mut_ptr(),
            &liwork,
            &mut info,
        );
    }
    assert_eq!(info, -18);
    // range = I: the two largest (indices 3..4).
    let mut work = vec![0.0; 104];
    let mut a = s.clone();
    let lwork = 104;
    unsafe {
        dsyevr_(
            &ch(b'N'),
            &ch(b'I'),
            &ch(b'U'),
            &n,
            a.as_mut_ptr(),
            &n,
            &0.0,
            &0.0,
            &3,
            &4,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &n,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &liwork,
            &mut info,
        );
    }
    assert_eq!((info, m), (0, 2));
    assert!(close(&w[..2], &[8.0, 9.0], 1e-12));
    // range = V: eigenvalues in (0, 8.5].
    let mut a = s.clone();
    unsafe {
        dsyevr_(
            &ch(b'N'),
            &ch(b'V'),
            &ch(b'U'),
            &n,
            a.as_mut_ptr(),
            &n,
            &0.0,
            &8.5,
            &0,
            &0,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &n,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &liwork,
            &mut info,
        );
    }
    assert_eq!((info, m), (0, 1));
    assert!((w[0] - 8.0).abs() < 1e-12);
}

#[test]
fn ssyevr_single_precision() {
    let s: Vec<f32> = [2.0f32, 1.0, 1.0, 2.0].to_vec();
    let n = 2;
    let mut a = s.clone();
    let (mut w, mut z) = (vec![0f32; 2], vec![0f32; 4]);
    let (mut isuppz, mut work, mut iwork) = (vec![0; 4], vec![0f32; 52], vec![0; 20]);
    let (mut m, mut info, lwork, liwork) = (0, 0, 52, 20);
    unsafe {
        ssyevr_(
            &ch(b'V'),
            &ch(b'A'),
            &ch(b'L'),
            &n,
            a.as_mut_ptr(),
            &n,
            &0.0,
            &0.0,
            &0,
            &0,
            &-1.0,
            &mut m,
            w.as_mut_ptr(),
            z.as_mut_ptr(),
            &n,
            isuppz.as_mut_ptr(),
            work.as_mut_ptr(),
            &lwork,
            iwork.as_mut_ptr(),
            &liwork,
            &mut info,
        );
    }
    assert_eq!(info, 0);
    assert!((w[0] - 1.0).abs() < 1e-6 && (w[1] - 3.0).abs() < 1e-6);
}

/// `?gesdd`/`?gesvd` with job 'S', called as Clarabel calls them (query, resize, call).
fn svd_like_clarabel(a: &[f64], m: usize, n: usize, dd: bool) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let k = m.min(n);
    let (mi, ni, ki) = (m as c_int, n as c_int, k as c_int);
    let mut a = a.to_vec();
    let (mut s, mut u, mut vt) = (vec![0.0; k], vec![0.0; m * k], vec![0.0; k * n]);
    let mut work = vec![1.0];
    let mut iwork = vec![0; 8 * k];
    let mut lwork = -1;
    let mut info = 0;
    for i in 0..2 {
        unsafe {
            if dd {
                dgesdd_(
                    &ch(b'S'),
                    &mi,
                    &ni,
                    a.as_mut_ptr(),
                    &mi,
                    s.as_mut_ptr(),
                    u.as_mut_ptr(),
                    &mi,
                    vt.as_mut_ptr(),
                    &ki,
                    work.as_mut_ptr(),
                    &lwork,
                    iwork.as_mut_ptr(),
                    &mut info,
                );
            } else {
                dgesvd_(
                    &ch(b'S'),
                    &ch(b'S'),
                    &mi,
                    &ni,
                    a.as_mut_ptr(),
                    &mi,
                    s.as_mut_ptr(),
                    u.as_mut_ptr(),
                    &mi,
                    vt.as_mut_ptr(),
                    &ki,
                    work.as_mut_ptr(),
                    &lwork,
                    &mut info,
                );
            }
        }
        assert_eq!(info, 0);
        if i == 0 {
            lwork = work[0] as c_int;
            assert!(lwork as usize >= 3 * k + m.max(n));
            work.resize(lwork as usize, 0.0);
        }
    }
    (s, u, vt)
}

#[test]
fn gesdd_gesvd_reference_and_reconstruction() {
    // [[3, 0], [4, 5]] has singular values sqrt 45 and sqrt 5 (A^T A = [[25,20],[20,25]]).
    let a = colmajor(2, 2, &[3.0, 0.0, 4.0, 5.0]);
    for dd in [true, false] {
        let (s, _, _) = svd_like_clarabel(&a, 2, 2, dd);
        assert!(close(&s, &[45f64.sqrt(), 5f64.sqrt()], 1e-12), "{s:?}");
    }
    // Rectangular, both shapes: A = U diag(s) V^T, s descending, U^T U = I.
    for (m, n) in [(6, 4), (4, 6), (5, 5)] {
        let a = rand_vec(m * n, (m * 10 + n) as u64);
        for dd in [true, false] {
            let k = m.min(n);
            let (s, u, vt) = svd_like_clarabel(&a, m, n, dd);
            assert!(s.windows(2).all(|p| p[0] >= p[1]));
            for i in 0..m {
                for j in 0..n {
                    let r: f64 = (0..k).map(|l| u[i + l * m] * s[l] * vt[l + j * k]).sum();
                    assert!((r - a[i + j * m]).abs() < 1e-12);
                }
            }
            for i in 0..k {
                for j in 0..k {
                    let o: f64 = (0..m).map(|r| u[r + i * m] * u[r + j * m]).sum();
                    assert!((o - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
                }
            }
        }
    }
    // jobz = 'A' is not implemented: refused (info = -1), never a wrong answer.
    let (m, mut info) = (2, 0);
    let mut a = a.clone();
    let (mut s, mut u, mut vt, mut work, mut iwork) = (
        vec![0.0; 2],
        vec![0.0; 4],
        vec![0.0; 4],
        vec![0.0; 100],
        vec![0; 16],
    );
    unsafe {
        dgesdd_(
            &ch(b'A'),
            &m,
            &m,
            a.as_mut_ptr(),
            &m,
            s.as_mut_ptr(),
            u.as_mut_ptr(),
            &m,
            vt.as_mut_ptr(),
            &m,
            work.as_mut_ptr(),
            &100,
            iwork.as_mut_ptr(),
            &mut info,
        );
    }
    assert_eq!(info, -1);
}

/// Non-finite input: every decomposition returns `info > 0` at once (no iteration on NaN, no
/// hang, no abort).
#[test]
fn non_finite_input_fails_the_decompositions() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let n = 4usize;
        let ni = n as c_int;
        let mut a = vec![0.0; n * n];
        for i in 0..n {
            a[i + i * n] = 2.0;
        }
        a[1 + 2 * n] = bad;
        a[2 + n] = bad;
        // syevr (both jobs), with adequate workspace.
        for jobz in [b'V', b'N'] {
            let mut aa = a.clone();
            let (mut w, mut z, mut isuppz) = (vec![0.0; n], vec![0.0; n * n], vec![0; 2 * n]);
            let (mut work, mut iwork) = (vec![0.0; 26 * n], vec![0; 10 * n]);
            let (lwork, liwork) = ((26 * n) as c_int, (10 * n) as c_int);
            let (mut m, mut info) = (0, 0);
            unsafe {
                dsyevr_(
                    &ch(jobz),
                    &ch(b'A'),
                    &ch(b'U'),
                    &ni,
                    aa.as_mut_ptr(),
                    &ni,
                    &0.0,
                    &0.0,
                    &0,
                    &0,
                    &-1.0,
                    &mut m,
                    w.as_mut_ptr(),
                    z.as_mut_ptr(),
                    &ni,
                    isuppz.as_mut_ptr(),
                    work.as_mut_ptr(),
                    &lwork,
                    iwork.as_mut_ptr(),
                    &liwork,
                    &mut info,
                );
            }
            assert!(info > 0, "dsyevr {jobz} with {bad}: info {info}");
        }
        // gesdd / gesvd.
        let mut aa = a.clone();
        let (mut s, mut u, mut vt) = (vec![0.0; n], vec![0.0; n * n], vec![0.0; n * n]);
        let mut work = vec![0.0; 1000];
        let mut iwork = vec![0; 8 * n];
        let mut info = 0;
        unsafe {
            dgesdd_(
                &ch(b'S'),
                &ni,
                &ni,
                aa.as_mut_ptr(),
                &ni,
                s.as_mut_ptr(),
                u.as_mut_ptr(),
                &ni,
                vt.as_mut_ptr(),
                &ni,
                work.as_mut_ptr(),
                &1000,
                iwork.as_mut_ptr(),
                &mut info,
            );
        }
        assert!(info > 0, "dgesdd with {bad}: info {info}");
        let mut aa = a.clone();
        info = 0;
        unsafe {
            dgesvd_(
                &ch(b'N'),
                &ch(b'N'),
                &ni,
                &ni,
                aa.as_mut_ptr(),
                &ni,
                s.as_mut_ptr(),
                u.as_mut_ptr(),
                &ni,
                vt.as_mut_ptr(),
                &ni,
                work.as_mut_ptr(),
                &1000,
                &mut info,
            );
        }
        assert!(info > 0, "dgesvd with {bad}: info {info}");
        // potrf and gesv.
        let mut aa = a.clone();
        unsafe { dpotrf_(&ch(b'L'), &ni, aa.as_mut_ptr(), &ni, &mut info) };
        assert!(info > 0, "dpotrf with {bad}: info {info}");
        let mut aa = a.clone();
        let mut ipiv = vec![0; n];
        let mut b = vec![1.0; n];
        unsafe {
            dgesv_(
                &ni,
                &1,
                aa.as_mut_ptr(),
                &ni,
                ipiv.as_mut_ptr(),
                b.as_mut_ptr(),
                &ni,
                &mut info,
            )
        };
        assert!(info > 0, "dgesv with {bad}: info {info}");
    }
}

/// Negative dimensions and leading dimensions are argument errors (`info < 0` in LAPACK; in
/// BLAS a message and a NaN-poisoned output where its extent is known), never a wrapped usize,
/// a panic or an abort.
#[test]
fn negative_dimensions_are_argument_errors() {
    let n = 3usize;
    let ni = n as c_int;
    let mut a = vec![1.0; n * n];
    let mut info = 0;
    unsafe { dpotrf_(&ch(b'L'), &-1, a.as_mut_ptr(), &ni, &mut info) };
    assert_eq!(info, -2);
    unsafe { dpotrf_(&ch(b'L'), &ni, a.as_mut_ptr(), &-3, &mut info) };
    assert_eq!(info, -4);
    let mut ipiv = vec![0; n];
    let mut b = vec![1.0; n];
    unsafe {
        dgesv_(
            &ni,
            &1,
            a.as_mut_ptr(),
            &-3,
            ipiv.as_mut_ptr(),
            b.as_mut_ptr(),
            &ni,
            &mut info,
        )
    };
    assert_eq!(info, -4);
    // BLAS: a negative leading dimension of A; C (valid extent) comes back NaN, not untouched.
    let (x, y) = (vec![1.0; n * n], vec![1.0; n * n]);
    let mut c = vec![7.0; n * n];
    unsafe {
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &ni,
            &ni,
            &ni,
            &1.0,
            x.as_ptr(),
            &-3,
            y.as_ptr(),
            &ni,
            &0.0,
            c.as_mut_ptr(),
            &ni,
        );
    }
    assert!(c.iter().all(|v| v.is_nan()), "{c:?}");
    // A negative m: nothing is written (the extent is unknown), and the process survives.
    let mut c = vec![7.0; n * n];
    unsafe {
        dgemm_(
            &ch(b'N'),
            &ch(b'N'),
            &-1,
            &ni,
            &ni,
            &1.0,
            x.as_ptr(),
            &ni,
            y.as_ptr(),
            &ni,
            &0.0,
            c.as_mut_ptr(),
            &ni,
        );
    }
    assert!(c.iter().all(|v| *v == 7.0));
}
