//! Flatness and tracking: exact derivatives of reference trajectories ([`jet`], [`reference`](mod@reference)),
//! robust root finding with multiplicities ([`roots`]), checking a candidate flat
//! parametrization by substitution into a model ([`flatmap`]), model-derived tools for
//! tracking laws built on it ([`tracking`]), and the exact (input-output linearizing) tracking
//! law of a statically linearizable model ([`exact`]).
//!
//! Nothing here knows a particular system; the flyer's laws live in
//! `crate::models::x4_flyer::tracking`.

pub mod compare;
pub mod exact;
pub mod flatmap;
pub mod inversion;
pub mod jet;
pub mod model;
pub mod reference;
pub mod roots;
pub mod tracking;

use thiserror::Error;

/// Errors of the flatness tools (bad input, or a function that cannot be evaluated).
#[derive(Debug, Error, Clone, PartialEq)]
pub enum FlatError {
    #[error("invalid interval [{a}, {b}] for root finding")]
    BadInterval { a: f64, b: f64 },
    #[error("function is not finite at t = {t}")]
    NonFinite { t: f64 },
    #[error("function vanishes identically on [{a}, {b}]")]
    IdenticallyZero { a: f64, b: f64 },
    #[error("invalid reference: {0}")]
    BadReference(String),
    #[error("dimension mismatch: {0}")]
    Dimension(String),
    #[error("simulation failed: {0}")]
    Simulation(String),
    #[error("exact linearization: {0}")]
    Exact(#[from] exact::ExactError),
}

impl From<FlatError> for crate::Error {
    fn from(e: FlatError) -> Self {
        match e {
            FlatError::BadReference(_)
            | FlatError::BadInterval { .. }
            | FlatError::Dimension(_)
            | FlatError::Exact(_) => crate::Error::Input(e.to_string()),
            _ => crate::Error::Internal(e.to_string()),
        }
    }
}
