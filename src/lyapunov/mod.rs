//! Lyapunov certificates by semidefinite programming, validated independently of the solver.
//!
//! - [`svec`]: Clarabel's packing of symmetric matrices (upper triangle by columns, off-diagonal
//!   entries times sqrt 2).
//! - [`sdp`]: LMIs in symmetric matrix variables, solved with Clarabel; any status other than
//!   solved is reported as such and must become `inconclusive`.
//! - [`exact`]: rational arithmetic (`num-rational`/`num-bigint`), dyadic rounding and exact
//!   positive (semi)definiteness by symmetric elimination (LDL^T).
//! - [`linear`]: quadratic certificates `A^T P + P A + 2 alpha P < 0` for `x' = A x`, with the
//!   decay rate by bisection; validated exactly.
//! - [`gain`]: multi-affine parameter families, vertex certificates for boxes, adaptive
//!   subdivision, the exact (Routh-Hurwitz) stability region.
//! - [`poly`], [`sos`]: exact polynomials, SOS constraints (Gram matrices on the PSD cone,
//!   Newton-polytope bases), exact Gram validation (rounding, exact projection, LDL^T).
//! - [`roa`]: regions of attraction: the validated level of a fixed V (multiplier `s` on `V'`,
//!   an S-procedure), the V-s search, and the `lyapunov.roa` claim; [`model`] converts model
//!   files' expressions to polynomials.
//!
//! The solver never certifies anything: every reported certificate has passed a check in exact
//! rational arithmetic, and what fails the check is reported as inconclusive (or backed off).
//!
//! The build is hermetic: Clarabel's dense linear algebra comes from `crates/dense-lapack`
//! (Rust), patched in for `blas-src`/`lapack-src` (see the root `Cargo.toml`).
pub mod exact;
pub mod figure;
pub mod gain;
pub mod grow;
pub mod interval_gain;
pub mod linear;
pub mod model;
pub mod poly;
pub mod region;
pub mod roa;
pub mod scale;
pub mod sdp;
pub mod sos;
pub mod svec;
pub mod symmetry;
