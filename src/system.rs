//! Shared vocabulary: a system `x' = f(x, u)` and its control-affine structure.

use crate::scalar::Scalar;

/// A system `x' = f(x, u)` that can be evaluated over any [`Scalar`]: `f64` for numbers,
/// num-dual duals for derivatives (Jacobians by forward AD), [`crate::expr::Expr`] for formulas.
pub trait Dynamics: Sync {
    fn n_states(&self) -> usize;
    fn n_inputs(&self) -> usize;
    /// `f(x, u)`; `x.len() == n_states()`, `u.len() == n_inputs()`.
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S>;
}

