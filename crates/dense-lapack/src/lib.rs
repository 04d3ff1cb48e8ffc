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
//! prints the reference BLAS `xerbla` message and aborts (BLAS has no `info`; silently returning
//! would hand back an unchanged output as if it were the result).
//!
//! The eigen and singular value decompositions use nalgebra's `SymmetricEigen` (implicit QR) and
//! `SVD` (Golub-Kahan); everything else is written out here.
//!
//! The safe, slice-based functions in [`routines`] are what the exported symbols call, and what
//! the tests exercise against reference results.

#![allow(clippy::too_many_arguments)]

pub mod routines;

mod ffi;

pub use routines::Real;
