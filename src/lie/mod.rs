//! Lie brackets of any depth, P. Hall bases, and the accessibility rank.
//!
//! **Sign convention.** For vector fields `f, g` on R^n,
//! `[f, g](x) = Dg(x) f(x) − Df(x) g(x)`,
//! where `Df` is the Jacobian matrix of `f`. (Some texts use the opposite sign; brackets of
//! odd total number of bracket operations then differ in sign, which never changes a span.)
//! Generators are numbered `f0` (the drift, taken about the equilibrium input) and `f1 .. fm`
//! (the input fields).
//!
//! Brackets are derived symbolically on [`crate::expr::Expr`] trees (any depth, chosen at run
//! time) and compiled once into a [`crate::expr::Tape`] with common subexpressions shared, then
//! evaluated at many states. Tests cross-check them against nested num-dual duals and central
//! finite differences.

pub mod bracket;
pub mod checks;
pub mod closure;
pub mod rank;
pub mod sampled;
pub mod words;

pub use bracket::{BracketEngine, BracketSet, Field, jacobian, lie_bracket};
pub use closure::{
    Closure, ClosureOptions, ClosureStatus, PointAccess, PointRanker, Scaling, grow,
};
pub use rank::{PointRank, RANK_TOL, rank_at};
pub use sampled::{AccessibilityOptions, AccessibilityReport, sampled_accessibility};
pub use words::{Word, hall_basis, parse_word, witt_dimension};
