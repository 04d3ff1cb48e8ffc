//! Hermetic stand-in for the crates.io `lapack-src` crate, patched in by the root `Cargo.toml`.
//!
//! `lapack-src` normally only makes the linker pull in a system library. Here the routines come
//! from [`dense_lapack`], which defines them in Rust under their Fortran names, so building needs
//! no system library, no compiler other than rustc and no download.

pub use dense_lapack;
