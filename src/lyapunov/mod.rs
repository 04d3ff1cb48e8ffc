//! Lyapunov certificates by semidefinite programming, validated independently of the solver.
//!
//! - [`svec`]: Clarabel's packing of symmetric matrices (upper triangle by columns, off-diagonal
//!   entries times sqrt 2).
//! - [`sdp`]: LMIs in symmetric matrix variables, solved with Clarabel.
pub mod exact;
pub mod gain;
pub mod linear;
pub mod model;
pub mod poly;
pub mod roa;
pub mod sdp;
pub mod sos;
pub mod svec;
