//! # dense-lapack: the BLAS/LAPACK routines Clarabel's PSD cone calls, in Rust
//!
//! Clarabel 0.11 reaches dense linear algebra through the `blas`/`lapack` FFI crates, which
//! declare the Fortran symbols (`dgemm_`, `dsyevr_`, ...) and leave it to `blas-src` /
//! `lapack-src` to link a library that defines them. This crate defines them itself, in Rust,
//! so the project builds with `cargo build` alone: no system BLAS, no Fortran compiler, no
//! download. The stand-in crates `crates/blas-src` and `crates/lapack-src` (patched in by the
//! root `Cargo.toml`) make Clarabel link this crate.
//!
//! Exactly the routines Clarabel calls are provided, in single and double precision:
//!
//! | BLAS | LAPACK |
//! |---|---|
//! | `?gemm`, `?gemv`, `?symv`, `?syrk`, `?syr2k` | `?syevr`, `?potrf`, `?potrs`, `?gesv`, `?gesdd`, `?gesvd` |
//!
//! Conventions are LAPACK's: column-major storage with leading dimensions, Fortran character
//! flags (`b'N'`, `b'T'`, `b'U'`, `b'L'`, case-insensitive), 1-based pivot indices, `info < 0`
//! naming the first invalid argument (`-k` for the k-th), `info > 0` for a numerical failure, and
//! the workspace query `lwork = -1` (also `liwork = -1` for `?syevr`), which writes the workspace
//! size into `work[0]` (and `iwork[0]`) and computes nothing. Clarabel relies on the query: it
//! calls once with `-1`, resizes its buffers to the returned sizes, and calls again. The sizes
//! returned are LAPACK's documented minima, and a real call with a smaller workspace is refused
//! as LAPACK refuses it, although these implementations allocate their own scratch memory.
//!
//! What is not implemented returns an error instead of a wrong answer: `?gesdd` with
//! `jobz = 'A'` or `'O'`, `?gesvd` with `'A'` or `'O'`. A BLAS routine given an invalid argument
//! prints the reference BLAS `xerbla` message and poisons its output with NaN where the
//! output's extent is known (BLAS has no `info`; silently returning would hand back an
//! unchanged output as if it were the result). Nothing aborts: the reference `xerbla` calls
//! `abort`, which no `catch_unwind` can catch, and input must never reach such a path. A
//! negative dimension or leading dimension is an argument error (`info < 0`), never a wrapped
//! `usize`.
//!
//! The eigen and singular value decompositions run on **faer** 0.24 (in `f64`; the `s` routines
//! widen and round back): `self_adjoint_eigen` / `self_adjoint_eigenvalues` and `thin_svd` /
//! `singular_values`, whose iterations are bounded and report non-convergence as an error
//! (`info > 0` here). Non-finite input is refused before any iteration with `info > 0` (by all
//! decompositions: `?syevr`, `?gesdd`, `?gesvd`, `?potrf`, `?gesv`): nalgebra's eigensolver and
//! SVD, used before, have no iteration bound and could loop on NaN. The level-3 products stay
//! the loops written out here (Clarabel's blocks are small; see `benches/lyapunov.rs`).
//!
//! The safe, slice-based functions in [`routines`] are what the exported symbols call, and what
//! the tests exercise against reference results.

#![allow(clippy::too_many_arguments)]

pub mod routines;

mod ffi;

pub use routines::Real;
