//! The exported Fortran symbols (`dgemm_`, `ssyevr_`, ...): pointer arguments turned into
//! slices of the lengths the reference routines read or write, then handed to
//! [`crate::routines`].
//!
//! # Safety
//! These functions are called by the `blas`/`lapack` FFI crates with Fortran's calling
//! convention: every argument by pointer, arrays column-major with the stated leading dimension.
//! The caller guarantees what LAPACK's documentation requires of the array lengths.

use crate::routines::{self, SvdJob, SvdOut, SyevrOut};
use std::os::raw::{c_char, c_int};

/// A column-major matrix `rows x cols` with leading dimension `ld`, as a slice.
///
/// # Safety
/// `p` must point to at least `ld * (cols - 1) + rows` valid elements when `rows, cols > 0`.
unsafe fn mat<'a, T>(p: *const T, ld: c_int, rows: usize, cols: usize) -> &'a [T] {
    if rows == 0 || cols == 0 || p.is_null() {
        return &[];
    }
    // SAFETY: guaranteed by the caller (LAPACK's array-size requirements).
    unsafe { std::slice::from_raw_parts(p, ld.max(1) as usize * (cols - 1) + rows) }
}

/// # Safety
/// As [`mat`], for a writable array.
unsafe fn mat_mut<'a, T>(p: *mut T, ld: c_int, rows: usize, cols: usize) -> &'a mut [T] {
    if rows == 0 || cols == 0 || p.is_null() {
        return &mut [];
    }
    // SAFETY: guaranteed by the caller (LAPACK's array-size requirements).
    unsafe { std::slice::from_raw_parts_mut(p, ld.max(1) as usize * (cols - 1) + rows) }
}

/// A strided vector of `len` elements with increment `inc`.
///
/// # Safety
/// `p` must point to at least `(len - 1) |inc| + 1` valid elements when `len > 0`.
unsafe fn vec_ref<'a, T>(p: *const T, len: usize, inc: c_int) -> &'a [T] {
    if len == 0 || inc == 0 || p.is_null() {
        return &[];
    }
    // SAFETY: guaranteed by the caller (BLAS's vector-size requirements).
    unsafe { std::slice::from_raw_parts(p, (len - 1) * inc.unsigned_abs() as usize + 1) }
}

/// # Safety
/// As [`vec_ref`], for a writable vector.
unsafe fn vec_mut<'a, T>(p: *mut T, len: usize, inc: c_int) -> &'a mut [T] {
    if len == 0 || inc == 0 || p.is_null() {
        return &mut [];
    }
    // SAFETY: guaranteed by the caller (BLAS's vector-size requirements).
    unsafe { std::slice::from_raw_parts_mut(p, (len - 1) * inc.unsigned_abs() as usize + 1) }
}

/// A dimension argument: negative values map to `None` (an invalid argument).
fn dim(v: c_int) -> Option<usize> {
    usize::try_from(v).ok()
}

/// BLAS has no `info`: an invalid argument is reported as the reference `xerbla` reports it
/// (on stderr). The process is **not** aborted (no abort may be reachable from input): the
/// caller's output is poisoned with NaN where its extent is known ([`poison_mat`],
/// [`poison_vec`]), so that an untouched output is never mistaken for a result; a solver then
/// sees non-finite numbers and reports a numerical failure.
fn xerbla(name: &str, arg: i32) {
    eprintln!(" ** On entry to {name} parameter number {arg} had an illegal value");
}

/// A leading dimension: negative is invalid (`None`, then refused by the routine's check as
/// an argument error), never a wrapped `usize`.
fn ld_of(v: c_int) -> usize {
    dim(v).unwrap_or(0)
}

/// NaN into the `rows x cols` output with leading dimension `ld`, if that extent is valid.
fn poison_mat<T: crate::Real>(c: &mut [T], rows: usize, cols: usize, ld: usize) {
    if ld < rows.max(1) || c.len() < ld * cols.saturating_sub(1) + rows {
        return;
    }
    for j in 0..cols {
        for i in 0..rows {
            c[i + j * ld] = T::narrow(f64::NAN);
        }
    }
}

/// NaN into the strided output vector (its slice already has the extent of `len` and `inc`).
fn poison_vec<T: crate::Real>(y: &mut [T], inc: c_int) {
    if inc == 0 {
        return;
    }
    for v in y.iter_mut().step_by(inc.unsigned_abs() as usize) {
        *v = T::narrow(f64::NAN);
    }
}

macro_rules! blas_exports {
    ($T:ty, $gemm:ident, $gemv:ident, $symv:ident, $syrk:ident, $syr2k:ident) => {
        /// BLAS `?gemm`.
        ///
        /// # Safety
        /// Fortran calling convention; arrays as the reference BLAS requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gemm(
            transa: *const c_char,
            transb: *const c_char,
            m: *const c_int,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            b: *const $T,
            ldb: *const c_int,
            beta: *const $T,
            c: *mut $T,
            ldc: *const c_int,
        ) {
            let name = stringify!($gemm);
            // SAFETY: scalar arguments are valid pointers (Fortran convention).
            unsafe {
                let (ta, tb) = (*transa as u8, *transb as u8);
                let Some(m) = dim(*m) else {
                    return xerbla(name, 3);
                };
                let Some(n) = dim(*n) else {
                    return xerbla(name, 4);
                };
                let Some(k) = dim(*k) else {
                    return xerbla(name, 5);
                };
                let tra = !matches!(ta.to_ascii_uppercase(), b'N');
                let trb = !matches!(tb.to_ascii_uppercase(), b'N');
                let a = if tra {
                    mat(a, *lda, k, m)
                } else {
                    mat(a, *lda, m, k)
                };
                let b = if trb {
                    mat(b, *ldb, n, k)
                } else {
                    mat(b, *ldb, k, n)
                };
                let c = mat_mut(c, *ldc, m, n);
                let (lda, ldb, ldc) = (ld_of(*lda), ld_of(*ldb), ld_of(*ldc));
                if let Err(e) =
                    routines::gemm(ta, tb, m, n, k, *alpha, a, lda, b, ldb, *beta, c, ldc)
                {
                    xerbla(name, e);
                    poison_mat(c, m, n, ldc);
                }
            }
        }

        /// BLAS `?gemv`.
        ///
        /// # Safety
        /// Fortran calling convention; arrays as the reference BLAS requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gemv(
            trans: *const c_char,
            m: *const c_int,
            n: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            x: *const $T,
            incx: *const c_int,
            beta: *const $T,
            y: *mut $T,
            incy: *const c_int,
        ) {
            let name = stringify!($gemv);
            // SAFETY: scalar arguments are valid pointers (Fortran convention).
            unsafe {
                let t = *trans as u8;
                let Some(m) = dim(*m) else {
                    return xerbla(name, 2);
                };
                let Some(n) = dim(*n) else {
                    return xerbla(name, 3);
                };
                let tr = !matches!(t.to_ascii_uppercase(), b'N');
                let (lx, ly) = if tr { (m, n) } else { (n, m) };
                let a = mat(a, *lda, m, n);
                let x = vec_ref(x, lx, *incx);
                let y = vec_mut(y, ly, *incy);
                if let Err(e) =
                    routines::gemv(t, m, n, *alpha, a, ld_of(*lda), x, *incx, *beta, y, *incy)
                {
                    xerbla(name, e);
                    poison_vec(y, *incy);
                }
            }
        }

        /// BLAS `?symv`.
        ///
        /// # Safety
        /// Fortran calling convention; arrays as the reference BLAS requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $symv(
            uplo: *const c_char,
            n: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            x: *const $T,
            incx: *const c_int,
            beta: *const $T,
            y: *mut $T,
            incy: *const c_int,
        ) {
            let name = stringify!($symv);
            // SAFETY: scalar arguments are valid pointers (Fortran convention).
            unsafe {
                let Some(n) = dim(*n) else {
                    return xerbla(name, 2);
                };
                let a = mat(a, *lda, n, n);
                let x = vec_ref(x, n, *incx);
                let y = vec_mut(y, n, *incy);
                let u = *uplo as u8;
                if let Err(e) =
                    routines::symv(u, n, *alpha, a, ld_of(*lda), x, *incx, *beta, y, *incy)
                {
                    xerbla(name, e);
                    poison_vec(y, *incy);
                }
            }
        }

        /// BLAS `?syrk`.
        ///
        /// # Safety
        /// Fortran calling convention; arrays as the reference BLAS requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $syrk(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            beta: *const $T,
            c: *mut $T,
            ldc: *const c_int,
        ) {
            let name = stringify!($syrk);
            // SAFETY: scalar arguments are valid pointers (Fortran convention).
            unsafe {
                let (u, t) = (*uplo as u8, *trans as u8);
                let Some(n) = dim(*n) else {
                    return xerbla(name, 3);
                };
                let Some(k) = dim(*k) else {
                    return xerbla(name, 4);
                };
                let tr = !matches!(t.to_ascii_uppercase(), b'N');
                let a = if tr {
                    mat(a, *lda, k, n)
                } else {
                    mat(a, *lda, n, k)
                };
                let c = mat_mut(c, *ldc, n, n);
                let (lda, ldc) = (ld_of(*lda), ld_of(*ldc));
                if let Err(e) = routines::syrk(u, t, n, k, *alpha, a, lda, *beta, c, ldc) {
                    xerbla(name, e);
                    poison_mat(c, n, n, ldc);
                }
            }
        }

        /// BLAS `?syr2k`.
        ///
        /// # Safety
        /// Fortran calling convention; arrays as the reference BLAS requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $syr2k(
            uplo: *const c_char,
            trans: *const c_char,
            n: *const c_int,
            k: *const c_int,
            alpha: *const $T,
            a: *const $T,
            lda: *const c_int,
            b: *const $T,
            ldb: *const c_int,
            beta: *const $T,
            c: *mut $T,
            ldc: *const c_int,
        ) {
            let name = stringify!($syr2k);
            // SAFETY: scalar arguments are valid pointers (Fortran convention).
            unsafe {
                let (u, t) = (*uplo as u8, *trans as u8);
                let Some(n) = dim(*n) else {
                    return xerbla(name, 3);
                };
                let Some(k) = dim(*k) else {
                    return xerbla(name, 4);
                };
                let tr = !matches!(t.to_ascii_uppercase(), b'N');
                let (r, c_) = if tr { (k, n) } else { (n, k) };
                let a = mat(a, *lda, r, c_);
                let b = mat(b, *ldb, r, c_);
                let c = mat_mut(c, *ldc, n, n);
                let (lda, ldb, ldc) = (ld_of(*lda), ld_of(*ldb), ld_of(*ldc));
                if let Err(e) = routines::syr2k(u, t, n, k, *alpha, a, lda, b, ldb, *beta, c, ldc) {
                    xerbla(name, e);
                    poison_mat(c, n, n, ldc);
                }
            }
        }
    };
}

blas_exports!(f64, dgemm_, dgemv_, dsymv_, dsyrk_, dsyr2k_);
blas_exports!(f32, sgemm_, sgemv_, ssymv_, ssyrk_, ssyr2k_);

/// `info` for an argument error (`-k`) or a result.
fn info_of(r: Result<i32, i32>) -> c_int {
    match r {
        Ok(i) => i,
        Err(k) => -k,
    }
}

fn svd_job(c: u8) -> Option<SvdJob> {
    match c.to_ascii_uppercase() {
        b'S' => Some(SvdJob::Thin),
        b'N' => Some(SvdJob::None),
        _ => None,
    }
}

macro_rules! lapack_exports {
    ($T:ty, $syevr:ident, $potrf:ident, $potrs:ident, $gesv:ident, $gesdd:ident, $gesvd:ident) => {
        /// LAPACK `?syevr` (all three ranges; `abstol` ignored).
        ///
        /// # Safety
        /// Fortran calling convention; arrays as LAPACK requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $syevr(
            jobz: *const c_char,
            range: *const c_char,
            uplo: *const c_char,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            vl: *const $T,
            vu: *const $T,
            il: *const c_int,
            iu: *const c_int,
            _abstol: *const $T,
            m: *mut c_int,
            w: *mut $T,
            z: *mut $T,
            ldz: *const c_int,
            isuppz: *mut c_int,
            work: *mut $T,
            lwork: *const c_int,
            iwork: *mut c_int,
            liwork: *const c_int,
            info: *mut c_int,
        ) {
            // SAFETY: Fortran convention; array sizes as LAPACK documents them.
            unsafe {
                let Some(nn) = dim(*n) else {
                    *info = -4;
                    return;
                };
                let query = *lwork == -1 || *liwork == -1;
                let wantz = matches!((*jobz as u8).to_ascii_uppercase(), b'V');
                let ldz_u = dim(*ldz).unwrap_or(0);
                let out = SyevrOut {
                    m: &mut *m,
                    w: if query {
                        &mut []
                    } else {
                        mat_mut(w, nn as c_int, nn, 1)
                    },
                    z: if wantz && !query {
                        mat_mut(z, *ldz, nn, nn)
                    } else {
                        &mut []
                    },
                    ldz: if wantz { ldz_u } else { nn.max(1) },
                    isuppz: if wantz && !query {
                        mat_mut(isuppz, (2 * nn) as c_int, 2 * nn, 1)
                    } else {
                        &mut []
                    },
                    work: std::slice::from_raw_parts_mut(work, 1),
                    lwork: *lwork,
                    iwork: std::slice::from_raw_parts_mut(iwork, 1),
                    liwork: *liwork,
                };
                let a = mat_mut(a, *lda, nn, nn);
                let r = routines::syevr(
                    *jobz as u8,
                    *range as u8,
                    *uplo as u8,
                    nn,
                    a,
                    dim(*lda).unwrap_or(0),
                    *vl,
                    *vu,
                    *il,
                    *iu,
                    out,
                );
                *info = info_of(r);
            }
        }

        /// LAPACK `?potrf`.
        ///
        /// # Safety
        /// Fortran calling convention; arrays as LAPACK requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $potrf(
            uplo: *const c_char,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            info: *mut c_int,
        ) {
            // SAFETY: Fortran convention; array sizes as LAPACK documents them.
            unsafe {
                let Some(nn) = dim(*n) else {
                    *info = -2;
                    return;
                };
                let a = mat_mut(a, *lda, nn, nn);
                *info = info_of(routines::potrf(*uplo as u8, nn, a, dim(*lda).unwrap_or(0)));
            }
        }

        /// LAPACK `?potrs`.
        ///
        /// # Safety
        /// Fortran calling convention; arrays as LAPACK requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $potrs(
            uplo: *const c_char,
            n: *const c_int,
            nrhs: *const c_int,
            a: *const $T,
            lda: *const c_int,
            b: *mut $T,
            ldb: *const c_int,
            info: *mut c_int,
        ) {
            // SAFETY: Fortran convention; array sizes as LAPACK documents them.
            unsafe {
                let Some(nn) = dim(*n) else {
                    *info = -2;
                    return;
                };
                let Some(nr) = dim(*nrhs) else {
                    *info = -3;
                    return;
                };
                let a = mat(a, *lda, nn, nn);
                let b = mat_mut(b, *ldb, nn, nr);
                let (lda, ldb) = (dim(*lda).unwrap_or(0), dim(*ldb).unwrap_or(0));
                *info = info_of(routines::potrs(*uplo as u8, nn, nr, a, lda, b, ldb));
            }
        }

        /// LAPACK `?gesv`.
        ///
        /// # Safety
        /// Fortran calling convention; arrays as LAPACK requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gesv(
            n: *const c_int,
            nrhs: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            ipiv: *mut c_int,
            b: *mut $T,
            ldb: *const c_int,
            info: *mut c_int,
        ) {
            // SAFETY: Fortran convention; array sizes as LAPACK documents them.
            unsafe {
                let Some(nn) = dim(*n) else {
                    *info = -1;
                    return;
                };
                let Some(nr) = dim(*nrhs) else {
                    *info = -2;
                    return;
                };
                let a = mat_mut(a, *lda, nn, nn);
                let ipiv = mat_mut(ipiv, nn as c_int, nn, 1);
                let b = mat_mut(b, *ldb, nn, nr);
                let (lda, ldb) = (dim(*lda).unwrap_or(0), dim(*ldb).unwrap_or(0));
                *info = info_of(routines::gesv(nn, nr, a, lda, ipiv, b, ldb));
            }
        }

        /// LAPACK `?gesdd` (`jobz` = `S` or `N`; `A` and `O` are refused with `info = -1`).
        ///
        /// # Safety
        /// Fortran calling convention; arrays as LAPACK requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gesdd(
            jobz: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            s: *mut $T,
            u: *mut $T,
            ldu: *const c_int,
            vt: *mut $T,
            ldvt: *const c_int,
            work: *mut $T,
            lwork: *const c_int,
            _iwork: *mut c_int,
            info: *mut c_int,
        ) {
            // SAFETY: Fortran convention; array sizes as LAPACK documents them.
            unsafe {
                *info = svd_call(
                    svd_job(*jobz as u8).ok_or(1),
                    (m, n, a, lda, s, u, ldu, vt, ldvt, work, lwork),
                    |job, mm, nn| routines::gesdd_workspace(job, mm, nn),
                    12,
                );
            }
        }

        /// LAPACK `?gesvd` (`jobu`, `jobvt` = `S` or `N`, both the same; `A` and `O` are
        /// refused).
        ///
        /// # Safety
        /// Fortran calling convention; arrays as LAPACK requires.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $gesvd(
            jobu: *const c_char,
            jobvt: *const c_char,
            m: *const c_int,
            n: *const c_int,
            a: *mut $T,
            lda: *const c_int,
            s: *mut $T,
            u: *mut $T,
            ldu: *const c_int,
            vt: *mut $T,
            ldvt: *const c_int,
            work: *mut $T,
            lwork: *const c_int,
            info: *mut c_int,
        ) {
            // SAFETY: Fortran convention; array sizes as LAPACK documents them.
            unsafe {
                let ju = svd_job(*jobu as u8).ok_or(1);
                let jv = svd_job(*jobvt as u8).ok_or(2);
                let job = match (ju, jv) {
                    (Ok(a), Ok(b)) if a == b => Ok(a),
                    (Err(e), _) | (_, Err(e)) => Err(e),
                    _ => Err(2),
                };
                *info = svd_call(
                    job,
                    (m, n, a, lda, s, u, ldu, vt, ldvt, work, lwork),
                    |_, mm, nn| routines::gesvd_workspace(mm, nn),
                    13,
                );
            }
        }
    };
}

/// The pointer arguments shared by `?gesdd` and `?gesvd`.
type SvdArgs<T> = (
    *const c_int,
    *const c_int,
    *mut T,
    *const c_int,
    *mut T,
    *mut T,
    *const c_int,
    *mut T,
    *const c_int,
    *mut T,
    *const c_int,
);

/// Shared body of `?gesdd`/`?gesvd`: argument checks, workspace query, decomposition.
///
/// # Safety
/// Fortran convention; array sizes as LAPACK documents them.
unsafe fn svd_call<T: crate::Real>(
    job: Result<SvdJob, i32>,
    args: SvdArgs<T>,
    min_work: impl Fn(SvdJob, usize, usize) -> usize,
    lwork_arg: i32,
) -> c_int {
    let (m, n, a, lda, s, u, ldu, vt, ldvt, work, lwork) = args;
    // The argument numbers below are gesdd's; gesvd's are one higher after `jobz`.
    let shift = if lwork_arg == 13 { 1 } else { 0 };
    // SAFETY: Fortran convention; array sizes as LAPACK documents them.
    unsafe {
        let job = match job {
            Ok(j) => j,
            Err(k) => return -k,
        };
        let Some(mm) = dim(*m) else {
            return -(2 + shift);
        };
        let Some(nn) = dim(*n) else {
            return -(3 + shift);
        };
        let k = mm.min(nn);
        if dim(*lda).unwrap_or(0) < mm.max(1) {
            return -(5 + shift);
        }
        let thin = job == SvdJob::Thin;
        if thin && dim(*ldu).unwrap_or(0) < mm.max(1) {
            return -(8 + shift);
        }
        if thin && dim(*ldvt).unwrap_or(0) < k.max(1) {
            return -(10 + shift);
        }
        let need = min_work(job, mm, nn);
        if *lwork == -1 {
            *work = T::from_count(need);
            return 0;
        }
        if (*lwork as i64) < need as i64 {
            return -lwork_arg;
        }
        let a = mat(a, *lda, mm, nn);
        let out = SvdOut {
            s: mat_mut(s, k as c_int, k, 1),
            u: if thin {
                mat_mut(u, *ldu, mm, k)
            } else {
                &mut []
            },
            ldu: dim(*ldu).unwrap_or(1),
            vt: if thin {
                mat_mut(vt, *ldvt, k, nn)
            } else {
                &mut []
            },
            ldvt: dim(*ldvt).unwrap_or(1),
        };
        info_of(routines::svd(job, mm, nn, a, dim(*lda).unwrap_or(1), out))
    }
}

lapack_exports!(f64, dsyevr_, dpotrf_, dpotrs_, dgesv_, dgesdd_, dgesvd_);
lapack_exports!(f32, ssyevr_, spotrf_, spotrs_, sgesv_, sgesdd_, sgesvd_);
