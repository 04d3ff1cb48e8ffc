//! Controllability at an equilibrium: the linear (Kalman) test, small-time local
//! controllability (STLC) by Sussmann's sufficient condition and known necessary conditions,
//! and Brockett's necessary condition for continuous static stabilization.
//!
//! An equilibrium is a pair `(x_e, u_e)` with `f(x_e, u_e) = 0`; with `u_e != 0` the drift of
//! the control-affine form is `f0 + sum_i u_e,i f_i`, so that brackets are taken about the field
//! that actually vanishes at `x_e`, and "small time, small inputs" means inputs near `u_e`.
//!
//! Sign convention for brackets (shared with [`crate::lie`]): `[f, g] = Dg f - Df g`.
//!
//! The decisions are made on plain numbers ([`linear`], [`stlc`], [`brockett`]) and turned into
//! [`Claim`]s here; every threshold is a named constant and the evidence says how close each
//! decision was.
//!
//! **`fails` only with a proof.** `stlc` fails only when (a) the Lie algebra at `x_e` is
//! deficient *and* closed at generic points ([`crate::lie::closure`]), or the system has no
//! inputs; or (b) a second-order necessary condition is violated: for one input,
//! `[f1,[f1,f0]](x_e)` outside `span{ad_f0^k f1 (x_e)}` (Sussmann 1983; Hermes 1982); for `m`
//! inputs, a covector `lambda` annihilating `span{ad_f0^k f_i (x_e)}` for which the quadratic
//! form `u -> sum_ij u_i u_j lambda . [f_i,[f0,f_j]](x_e)` is definite (Sussmann 1987, Prop.
//! 6.3; Bianchini and Stefani 1986; Coron, *Control and Nonlinearity*, AMS 2007, Sec. 3.4;
//! [`stlc::second_order_multi_input`]). A degree or word bound reached is `inconclusive`, with
//! the rank reached and `--max-degree` to raise it. `linearization.controllable` fails when the
//! controllable subspace, computed by the orthogonal staircase, is a proper subspace.
//!
//! **Units do not change verdicts.** Every decision is taken in scaled coordinates: each state
//! divided by the half-width of the sampling box (the model's own scale for it), each input by
//! the factor that gives its column of the scaled `B` unit norm, and (for bracket tests) each
//! generator by its largest scaled norm at probe states ([`crate::lie::Scaling`]). Linear
//! controllability is the staircase on the balanced pair `(D^-1 A D, D^-1 B C)`
//! ([`linear::balanced`]), never powers of `A`; Brockett's search runs on the scaled system
//! ([`brockett::ScaledSystem`]), so its balls and its cover are relative to each coordinate's
//! scale; Sussmann's spans and the second-order forms use scaled brackets. Rescaling states,
//! inputs, box and equilibrium by constant factors (the tests use 1e-3..1e3) leaves every scaled
//! quantity unchanged up to rounding, hence every verdict. The one input that has no scale of
//! its own is an input whose column of `B` vanishes at `x_e` (then its scale is 1).

pub mod brockett;
pub mod image;
pub mod linear;
pub mod quadratic;
pub mod stlc;

use crate::config::RunConfig;
use crate::lie::closure::{
    ClosureOptions, ClosureStatus, PointRanker, Scaling, default_max_degree,
};
use crate::lie::{BracketSet, Word, hall_basis};
use crate::results::{Claim, Verdict};
use crate::system::{Dynamics, NotAffine, System};

use brockett::{BrockettOptions, BrockettSearch};

pub use crate::claims::controllability::{
    brockett_claim, brockett_evidence, brockett_reason, greedy_spanning, linear_claim, stlc_claim,
    stlc_reason,
};
use linear::{Linearization, RankTest};
use stlc::{BracketValue, SussmannResult};

/// `(x_e, u_e)` is accepted as an equilibrium when
/// `|f(x_e, u_e)|_inf <= EQ_TOL * (1 + |x_e|_inf + |u_e|_inf)`. Exact equilibria evaluate to rounding level (~1e-15); `1e-9` accepts
/// equilibria typed to about nine significant digits and rejects anything that is visibly not
/// one.
pub const EQ_TOL: f64 = 1e-9;

/// Default degree of the P. Hall basis for the bracket tests on small models (Sussmann's test
/// needs the bad brackets of degree 3 and 5 for the classical examples).
pub const DEFAULT_MAX_DEGREE: usize = 5;

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |a, b| a.max(b.abs()))
}

/// A number for report text: plain for moderate magnitudes, scientific otherwise.
pub fn fmt_num(a: f64) -> String {
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e4).contains(&a.abs()) {
        let s = format!("{a:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{a:.6e}")
    }
}

/// A vector for report text.
pub fn fmt_vec(v: &[f64]) -> String {
    let parts: Vec<String> = v.iter().map(|&a| fmt_num(a)).collect();
    format!("({})", parts.join(", "))
}

/// Check that `(x_e, u_e)` is an equilibrium of `sys` (any [`Dynamics`]).
///
/// # Errors
/// [`crate::Error::Input`] with the residual when the lengths are wrong or `f(x_e, u_e) != 0`.
pub fn check_equilibrium_of<D: Dynamics + ?Sized>(
    sys: &D,
    x_e: &[f64],
    u_e: &[f64],
) -> crate::Result<()> {
    if x_e.len() != sys.n_states() || u_e.len() != sys.n_inputs() {
        return Err(crate::Error::Input(format!(
            "equilibrium has {} states and {} inputs, the system has {} and {}",
            x_e.len(),
            u_e.len(),
            sys.n_states(),
            sys.n_inputs()
        )));
    }
    if x_e.iter().chain(u_e).any(|a| !a.is_finite()) {
        return Err(crate::Error::Input(
            "equilibrium has a non-finite entry".into(),
        ));
    }
    let f = sys.eval(x_e, u_e);
    let res = inf_norm(&f);
    let tol = EQ_TOL * (1.0 + inf_norm(x_e) + inf_norm(u_e));
    if res.is_nan() || res > tol {
        return Err(crate::Error::Input(format!(
            "(x_e, u_e) = ({}, {}) is not an equilibrium: f(x_e, u_e) = {} (max |f_i| = {res:.3e} > tolerance {tol:.1e})",
            fmt_vec(x_e),
            fmt_vec(u_e),
            fmt_vec(&f)
        )));
    }
    let lin = linear::linearize(sys, x_e, u_e);
    if let Some((i, j)) = nonfinite_jacobian(&lin) {
        let n = sys.n_states();
        let v = if j < n {
            lin.A[(i, j)]
        } else {
            lin.B[(i, j - n)]
        };
        let var = if j < n {
            format!("state {}", j + 1)
        } else {
            format!("input {}", j - n + 1)
        };
        return Err(crate::Error::Input(format!(
            "the dynamics are not differentiable at the equilibrium: d f_{} / d ({var}) = {v} at (x_e, u_e) = ({}, {}); \
             the linear, bracket and Brockett tests need a model that is smooth at x_e",
            i + 1,
            fmt_vec(x_e),
            fmt_vec(u_e)
        )));
    }
    Ok(())
}

/// The smallest subterm of `e` whose derivative in variable `var` is not finite at `point`
/// (variables `x ++ u`), e.g. `sqrt(x)` at `x = 0`.
pub fn nonsmooth_term(e: &crate::expr::Expr, var: usize, point: &[f64]) -> crate::expr::Expr {
    use num_dual::Dual64;
    let vars: Vec<Dual64> = point
        .iter()
        .enumerate()
        .map(|(k, &v)| {
            if k == var {
                Dual64::new(v, 1.0)
            } else {
                Dual64::from_re(v)
            }
        })
        .collect();
    let bad = |t: &crate::expr::Expr| {
        let d = t.eval(&vars);
        !(d.re.is_finite() && d.eps.is_finite())
    };
    let mut cur = e.clone();
    loop {
        let children = cur.children();
        match children.into_iter().find(|c| bad(c)) {
            Some(c) => cur = c,
            None => return cur,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Linear test
// ---------------------------------------------------------------------------------------------

/// The linear test at an equilibrium.
#[derive(Clone, Debug)]
pub struct LinearTest {
    /// `f`, `A`, `B` in the model's units.
    pub lin: Linearization,
    /// The state scale the decisions were taken in (the sampling box's half-widths for a model
    /// file, 1 for a bare [`Dynamics`]).
    pub state_scale: Vec<f64>,
    /// Dimension of the controllable subspace of the balanced pair ([`linear::balanced`]) by
    /// the orthogonal staircase.
    pub kalman: RankTest,
    /// The staircase (basis of the controllable subspace in scaled coordinates).
    pub staircase: linear::Staircase,
    /// Rank of the balanced `[A B]`.
    pub jacobian: RankTest,
    pub controllable: bool,
}

/// [`linear_test_scaled`] with unit state scales.
pub fn linear_test<D: Dynamics + ?Sized>(sys: &D, x_e: &[f64], u_e: &[f64]) -> LinearTest {
    linear_test_scaled(sys, x_e, u_e, &vec![1.0; sys.n_states()])
}

/// The linear test with the states measured in units of `state_scale` (see [`linear::balanced`]).
pub fn linear_test_scaled<D: Dynamics + ?Sized>(
    sys: &D,
    x_e: &[f64],
    u_e: &[f64],
    state_scale: &[f64],
) -> LinearTest {
    let lin = linear::linearize(sys, x_e, u_e);
    let (a, b) = linear::balanced(&lin.A, &lin.B, state_scale);
    let finite = a.iter().chain(b.iter()).all(|v| v.is_finite());
    let staircase = if finite {
        linear::staircase(&a, &b, linear::RANK_RTOL)
    } else {
        // Never decomposed: check_equilibrium rejects such points before any decision.
        linear::Staircase {
            basis: vec![],
            blocks: vec![],
            test: linear::rank_test(&nalgebra::DMatrix::zeros(0, 0), linear::RANK_RTOL),
        }
    };
    let jacobian = if finite {
        linear::jacobian_rank(&a, &b)
    } else {
        linear::rank_test(&nalgebra::DMatrix::zeros(0, 0), linear::RANK_RTOL)
    };
    let controllable = finite && staircase.test.rank == sys.n_states();
    LinearTest {
        lin,
        state_scale: state_scale.to_vec(),
        kalman: staircase.test.clone(),
        staircase,
        jacobian,
        controllable,
    }
}

/// The first non-finite entry of the Jacobian `[A B]`: `(equation, variable)` with the variable
/// numbered over `x ++ u`.
pub fn nonfinite_jacobian(lin: &Linearization) -> Option<(usize, usize)> {
    let n = lin.A.nrows();
    for i in 0..n {
        for j in 0..n + lin.B.ncols() {
            let v = if j < n {
                lin.A[(i, j)]
            } else {
                lin.B[(i, j - n)]
            };
            if !v.is_finite() {
                return Some((i, j));
            }
        }
    }
    None
}

// ---------------------------------------------------------------------------------------------
// STLC
// ---------------------------------------------------------------------------------------------

/// Bracket data for the STLC decision, independent of how the brackets were computed.
pub struct BracketInputs {
    /// Number of input fields `m` (generators are `0 = f0` and `1..=m`).
    pub m: usize,
    /// Degree of the P. Hall basis enumerated.
    pub max_degree: usize,
    /// The basis words' labels and multi-degrees, in basis order (by degree).
    pub labels: Vec<String>,
    pub degrees: Vec<Vec<usize>>,
    /// Scaled values ([`crate::lie::Scaling`]) of the basis brackets at `x_e`.
    pub values: Vec<Vec<f64>>,
    /// Scaled `beta(B)(x_e)` per basis word (sum over permutations of the control labels),
    /// where computed.
    pub symmetrized: Vec<Option<Vec<f64>>>,
    /// The drift about `u_e` vanishes identically.
    pub driftless: bool,
    /// The rank of the Lie algebra at `x_e` from the generic closure, deepened.
    pub access: XeAccess,
    /// Orthonormal basis (scaled coordinates) of the first-order directions
    /// `span{ad_f0^k f_i (x_e)}` (the controllable subspace of the linearization).
    pub first_order: Vec<Vec<f64>>,
    /// Scaled `[f_i, [f0, f_j]](x_e)`, `i, j = 1..m` (row-major `m x m`), for the second-order
    /// necessary condition.
    pub quadratic: Vec<Vec<Vec<f64>>>,
    /// The state scale of the scaled coordinates (to report covectors in model units).
    pub state_scale: Vec<f64>,
}

/// The Lie algebra at `x_e`: the generic closure ([`crate::lie::closure`]) and the deepened
/// rank there.
#[derive(Clone, Debug, serde::Serialize)]
pub struct XeAccess {
    pub rank: usize,
    pub generic_rank: usize,
    pub status: ClosureStatus,
    pub spanning: Vec<String>,
    pub degree: usize,
    pub max_degree: usize,
    pub deepened: bool,
    pub nonfinite: Option<String>,
    /// The drift vanishes identically (symbolically or exactly at every probe).
    pub status_vanishing_drift: bool,
}

/// How the STLC question was decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StlcMethod {
    NotAccessible,
    Linear,
    Chow,
    Sussmann,
    SecondOrderNecessary,
    Undecided,
    NotAffine,
    AccessibilityUndecided,
}

impl StlcMethod {
    pub fn as_str(self) -> &'static str {
        match self {
            StlcMethod::NotAccessible => "not-accessible",
            StlcMethod::Linear => "linear-test",
            StlcMethod::Chow => "chow-rashevskii",
            StlcMethod::Sussmann => "sussmann",
            StlcMethod::SecondOrderNecessary => "second-order-necessary",
            StlcMethod::Undecided => "undecided",
            StlcMethod::NotAffine => "not-control-affine",
            StlcMethod::AccessibilityUndecided => "accessibility-undecided",
        }
    }
}

/// Why the STLC decision came out as it did (the prose is written from it in [`crate::claims`]).
#[derive(Clone, Debug, serde::Serialize)]
#[serde(tag = "reason", rename_all = "kebab-case")]
pub enum StlcReason {
    /// The model is not control-affine, so no bracket test applies.
    NotAffine { detail: String },
    /// A bracket value at `x_e` is not finite.
    NonFiniteBracket { label: String },
    /// A bracket of the closure is not finite at `x_e`: the rank there is not decided.
    NonFiniteAccess { label: String },
    /// No inputs: only `x_e` is reachable.
    NoInputs,
    /// The Lie algebra is closed with generic rank below `n`.
    ClosedDeficient {
        generic_rank: usize,
        spanning: Vec<String>,
    },
    /// Rank below `n` at `x_e` with the algebra not shown closed: a depth bound.
    DepthBound {
        rank: usize,
        generic_rank: usize,
        status: ClosureStatus,
        max_degree: usize,
    },
    /// The Jacobian linearization is controllable.
    Linear,
    /// Driftless with full rank at `x_e`.
    Chow { spanning: Vec<String> },
    /// Sussmann's condition at `theta`; good brackets of weighted degree below `level` span.
    Sussmann { theta: f64, level: f64 },
    /// One input: `[f1,[f1,f0]](x_e)` outside the first-order span.
    SecondOrderSingle { label: String, residual_rel: f64 },
    /// `m` inputs: a definite second-order form ([`StlcOutcome::quadratic`]).
    SecondOrderMulti,
    /// A bad bracket not neutralized at any `theta` tried.
    BadNotNeutralized {
        label: String,
        degree: Vec<usize>,
        thetas_tried: usize,
    },
    /// Every enumerated bad bracket neutralized, but the good brackets below the first
    /// unenumerated bad level span only `good_rank` dimensions.
    GoodRankShort { good_rank: usize, max_degree: usize },
}

/// Stefani's higher even-order condition seen violated within the enumerated span.
#[derive(Clone, Debug, serde::Serialize)]
pub struct StefaniNote {
    pub label: String,
    pub max_degree: usize,
    pub occurrences: usize,
    pub residual_rel: f64,
}

/// Everything the STLC decision used.
#[derive(Clone, Debug)]
pub struct StlcOutcome {
    pub verdict: Verdict,
    pub method: StlcMethod,
    pub reason: StlcReason,
    /// A higher even-order bracket outside the enumerated span (Stefani's condition), reported
    /// with an undecided outcome.
    pub stefani: Option<StefaniNote>,
    pub max_degree: usize,
    pub lie_rank: Option<usize>,
    pub lie_sigma_min_rel: Option<f64>,
    pub scale: f64,
    pub closure: Option<XeAccess>,
    pub sussmann: Option<SussmannResult>,
    /// The m-input second-order obstruction, when it decided.
    pub quadratic: Option<stlc::QuadraticObstruction>,
    /// Label and the span test of the obstructing or first unneutralized bracket.
    pub obstruction: Option<(String, stlc::SpanTest)>,
    pub brackets: Vec<BracketValue>,
}

/// Decide STLC at `x_e` in the order of the issue: accessibility, linear test, Chow, Sussmann,
/// necessary conditions, else inconclusive. (`_x_e` names the point; the bracket values in
/// `brackets` are already taken there.)
pub fn decide_stlc(
    n: usize,
    _x_e: &[f64],
    linear: &LinearTest,
    brackets: Result<&BracketInputs, String>,
) -> StlcOutcome {
    let b = match brackets {
        Err(reason) => {
            let (verdict, method, reason) = if linear.controllable {
                (Verdict::Holds, StlcMethod::Linear, StlcReason::Linear)
            } else {
                (
                    Verdict::Inconclusive,
                    StlcMethod::NotAffine,
                    StlcReason::NotAffine { detail: reason },
                )
            };
            return StlcOutcome {
                verdict,
                method,
                reason,
                stefani: None,
                max_degree: 0,
                lie_rank: None,
                lie_sigma_min_rel: None,
                scale: 0.0,
                closure: None,
                sussmann: None,
                quadratic: None,
                obstruction: None,
                brackets: vec![],
            };
        }
        Ok(b) => b,
    };
    let vals = &b.values;
    let mut brackets: Vec<BracketValue> = (0..vals.len())
        .map(|k| BracketValue {
            label: b.labels[k].clone(),
            degree: b.degrees[k].clone(),
            value: vals[k].clone(),
            symmetrized: b.symmetrized.get(k).cloned().flatten(),
        })
        .collect();
    // The drift vanishes at the equilibrium: store an exact zero for it so that rounding in
    // its evaluation does not enter the span tests.
    for bv in &mut brackets {
        if bv.total_degree() == 1 && bv.degree[0] == 1 {
            bv.value.iter_mut().for_each(|a| *a = 0.0);
            bv.symmetrized = None;
        }
    }
    if let Some(bv) = brackets.iter().find(|bv| {
        bv.value
            .iter()
            .chain(bv.symmetrized.iter().flatten())
            .any(|a| !a.is_finite())
    }) {
        return StlcOutcome {
            verdict: Verdict::Inconclusive,
            method: StlcMethod::AccessibilityUndecided,
            reason: StlcReason::NonFiniteBracket {
                label: bv.label.clone(),
            },
            stefani: None,
            max_degree: b.max_degree,
            lie_rank: None,
            lie_sigma_min_rel: None,
            scale: 0.0,
            closure: Some(b.access.clone()),
            sussmann: None,
            quadratic: None,
            obstruction: None,
            brackets: vec![],
        };
    }
    let scale = stlc::scale_of(&brackets);
    let (hall_rank, sig_kept, _) = stlc::lie_rank(&brackets, n, scale);
    let rank = hall_rank.max(b.access.rank);
    let mut out = StlcOutcome {
        verdict: Verdict::Inconclusive,
        method: StlcMethod::Undecided,
        reason: StlcReason::GoodRankShort {
            good_rank: 0,
            max_degree: b.max_degree,
        },
        stefani: None,
        max_degree: b.max_degree,
        lie_rank: Some(rank),
        lie_sigma_min_rel: Some(if hall_rank > 0 { sig_kept } else { 0.0 }),
        scale,
        closure: Some(b.access.clone()),
        sussmann: None,
        quadratic: None,
        obstruction: None,
        brackets: brackets.clone(),
    };
    // 1. Accessibility.
    if let Some(w) = &b.access.nonfinite {
        out.method = StlcMethod::AccessibilityUndecided;
        out.reason = StlcReason::NonFiniteAccess { label: w.clone() };
        return out;
    }
    if rank < n {
        let acc = &b.access;
        if b.m == 0 {
            out.verdict = Verdict::Fails;
            out.method = StlcMethod::NotAccessible;
            out.reason = StlcReason::NoInputs;
        } else if acc.status == ClosureStatus::Closed && acc.generic_rank < n {
            out.verdict = Verdict::Fails;
            out.method = StlcMethod::NotAccessible;
            out.reason = StlcReason::ClosedDeficient {
                generic_rank: acc.generic_rank,
                spanning: acc.spanning.clone(),
            };
        } else {
            out.method = StlcMethod::AccessibilityUndecided;
            out.reason = StlcReason::DepthBound {
                rank,
                generic_rank: acc.generic_rank,
                status: acc.status,
                max_degree: acc.max_degree,
            };
        }
        return out;
    }
    // 2. Linear test.
    if linear.controllable {
        out.verdict = Verdict::Holds;
        out.method = StlcMethod::Linear;
        out.reason = StlcReason::Linear;
        return out;
    }
    // 3. Chow-Rashevskii.
    if b.driftless {
        out.verdict = Verdict::Holds;
        out.method = StlcMethod::Chow;
        out.reason = StlcReason::Chow {
            spanning: b.access.spanning.clone(),
        };
        return out;
    }
    // 4. Sussmann.
    let s = stlc::sussmann(&brackets, n, b.max_degree, scale);
    if let Some(ok) = &s.success {
        out.verdict = Verdict::Holds;
        out.method = StlcMethod::Sussmann;
        out.reason = StlcReason::Sussmann {
            theta: ok.theta,
            level: ok.level,
        };
        out.sussmann = Some(s);
        return out;
    }
    // 5. Necessary condition (second order).
    if b.m == 1
        && let Some(k) = brackets.iter().position(|bv| bv.degree == [1, 2])
    {
        let t = stlc::second_order_single_input(&brackets[k].value, &b.first_order, scale);
        if !t.in_span {
            out.verdict = Verdict::Fails;
            out.method = StlcMethod::SecondOrderNecessary;
            out.reason = StlcReason::SecondOrderSingle {
                label: brackets[k].label.clone(),
                residual_rel: t.residual_rel,
            };
            out.obstruction = Some((brackets[k].label.clone(), t));
            out.sussmann = Some(s);
            return out;
        }
    }
    if b.m >= 2
        && let Some(q) =
            stlc::second_order_multi_input(&b.quadratic, &b.first_order, n, scale, &b.state_scale)
    {
        out.verdict = Verdict::Fails;
        out.method = StlcMethod::SecondOrderNecessary;
        out.reason = StlcReason::SecondOrderMulti;
        out.quadratic = Some(q);
        out.sussmann = Some(s);
        return out;
    }
    // 6. Undecided.
    let first = s.at_one.first_failure.map(|i| s.at_one.checks[i].clone());
    out.reason = match &first {
        Some(c) => StlcReason::BadNotNeutralized {
            label: c.label.clone(),
            degree: c.degree.clone(),
            thetas_tried: s.thetas_tried,
        },
        None => StlcReason::GoodRankShort {
            good_rank: s.at_one.good_rank_below_level,
            max_degree: b.max_degree,
        },
    };
    // Higher even orders (Stefani 1986): if STLC, ad_f1^(2k) f0 (x_e) lies in the span of the
    // brackets with at most 2k - 1 occurrences of f1 (any number of f0). That span is only
    // enumerated up to the basis degree, so a violation here is reported, not concluded.
    if b.m == 1 {
        for k in 2..=(b.max_degree.saturating_sub(1) / 2) {
            let Some(j) = brackets.iter().position(|bv| bv.degree == [1, 2 * k]) else {
                continue;
            };
            let lower: Vec<&[f64]> = brackets
                .iter()
                .filter(|bv| bv.degree[1] < 2 * k)
                .map(|bv| bv.value.as_slice())
                .collect();
            let (basis, _, _) = stlc::span_basis(&lower, n, scale);
            let t = stlc::in_span(&basis, &brackets[j].value, scale);
            if !t.in_span {
                out.stefani = Some(StefaniNote {
                    label: brackets[j].label.clone(),
                    max_degree: b.max_degree,
                    occurrences: 2 * k - 1,
                    residual_rel: t.residual_rel,
                });
                break;
            }
        }
    }
    if let Some(c) = first {
        out.obstruction = Some((c.label, c.test));
    }
    out.sussmann = Some(s);
    out
}

// ---------------------------------------------------------------------------------------------
// Brockett
// ---------------------------------------------------------------------------------------------

/// What decided Brockett's condition (the prose is written from it in [`crate::claims`]).
#[derive(Clone, Debug, serde::Serialize)]
#[serde(tag = "method", rename_all = "kebab-case")]
pub enum BrockettDecision {
    /// `[A B]` has full rank `n`: `f` is open at the equilibrium (holds).
    FullRank { rank: usize, sigma_min_rel: f64 },
    /// `f` is linear and homogeneous in some variables with a coefficient matrix of full column
    /// rank below `n` ([`image::linear_structure`]; fails).
    Linear(image::LinearStructure),
    /// The second-order test ([`image::second_order`]): fails when definite, holds when
    /// indefinite at corank 1.
    SecondOrder(image::SecondOrder),
    /// Corank 1 and `c . f` of odd leading order along a curve where the other components
    /// vanish ([`image::odd_order`]; holds).
    OddOrder(image::OddOrder),
    /// No proof; the direction search found a direction without preimage (inconclusive).
    SearchWitness { rank: usize },
    /// No proof; every direction searched has a preimage in every ball tried (inconclusive).
    SearchCovered { rank: usize, directions: usize },
    /// No proof, and the search left directions unresolved (inconclusive).
    SearchUnresolved {
        rank: usize,
        covered: usize,
        directions: usize,
        unresolved: usize,
    },
}

impl BrockettDecision {
    pub fn verdict(&self) -> Verdict {
        match self {
            BrockettDecision::FullRank { .. } => Verdict::Holds,
            BrockettDecision::Linear(_) => Verdict::Fails,
            BrockettDecision::OddOrder(_) => Verdict::Holds,
            BrockettDecision::SecondOrder(s) => match s.kind {
                image::SecondOrderKind::Definite => Verdict::Fails,
                image::SecondOrderKind::Indefinite => Verdict::Holds,
            },
            _ => Verdict::Inconclusive,
        }
    }
}

/// Outcome of Brockett's test.
#[derive(Clone, Debug)]
pub struct BrockettOutcome {
    pub verdict: Verdict,
    pub decision: BrockettDecision,
    pub n_states: usize,
    /// Names of `x ++ u` for the prose (`x1 .. u1 ..` unless the caller sets them).
    pub names: Vec<String>,
    pub jacobian: RankTest,
    pub complement: Vec<Vec<f64>>,
    /// A unit direction (model units) proved uncovered: no small multiple `eps w`, `eps > 0`, is
    /// in the image of a small neighbourhood. `None` unless the verdict is `fails`.
    pub uncovered: Option<Vec<f64>>,
    /// The covector of a second-order certificate, in model units (unit length).
    pub covector: Option<Vec<f64>>,
    pub search: Option<BrockettSearch>,
    pub options: BrockettOptions,
}

impl BrockettOutcome {
    /// The outcome with the variable names of `x ++ u` used in the prose.
    pub fn with_names(mut self, states: &[String], inputs: &[String]) -> Self {
        self.names = states.iter().chain(inputs).cloned().collect();
        self
    }
}

/// `-0.0` printed as `0` (a sign of zero is rounding, not information).
fn positive_zero(v: Vec<f64>) -> Vec<f64> {
    v.into_iter().map(|a| a + 0.0).collect()
}

fn default_names(n: usize, m: usize) -> Vec<String> {
    (1..=n)
        .map(|i| format!("x{i}"))
        .chain((1..=m).map(|j| format!("u{j}")))
        .collect()
}

pub fn brockett_options(cfg: &RunConfig) -> BrockettOptions {
    if cfg.quick {
        BrockettOptions::quick()
    } else {
        BrockettOptions::default()
    }
}

/// Decide Brockett's condition at `(x_e, u_e)`.
pub fn decide_brockett<D: Dynamics + ?Sized>(
    sys: &D,
    x_e: &[f64],
    u_e: &[f64],
    linear: &LinearTest,
    opts: &BrockettOptions,
    seed: u64,
) -> BrockettOutcome {
    let n = sys.n_states();
    let m = sys.n_inputs();
    let (a, b) = linear::balanced(&linear.lin.A, &linear.lin.B, &linear.state_scale);
    let u_scale: Vec<f64> = (0..m)
        .map(|j| {
            let c: f64 = (0..n)
                .map(|i| (linear.lin.B[(i, j)] / linear.state_scale[i]).powi(2))
                .sum::<f64>()
                .sqrt();
            if c.is_finite() && c > 0.0 {
                1.0 / c
            } else {
                1.0
            }
        })
        .collect();
    let sc = brockett::ScaledSystem {
        sys,
        x_scale: linear.state_scale.clone(),
        u_scale,
    };
    let mut jac = nalgebra::DMatrix::zeros(n, n + m);
    jac.columns_mut(0, n).copy_from(&a);
    jac.columns_mut(n, m).copy_from(&b);
    let complement_scaled = if jac.iter().all(|v| v.is_finite()) {
        brockett::range_complement(&jac)
    } else {
        vec![]
    };
    let complement: Vec<Vec<f64>> = complement_scaled
        .iter()
        .map(|c| sc.complement_to_model(c))
        .collect();
    let mut out = BrockettOutcome {
        verdict: Verdict::Holds,
        decision: BrockettDecision::FullRank {
            rank: n,
            sigma_min_rel: linear.jacobian.smallest_kept_rel,
        },
        n_states: n,
        names: default_names(n, m),
        jacobian: linear.jacobian.clone(),
        complement,
        uncovered: None,
        covector: None,
        search: None,
        options: opts.clone(),
    };
    if linear.jacobian.rank == n {
        return out;
    }
    // The proofs and the search run in scaled coordinates (balls and cover relative to each
    // coordinate's scale); directions and preimages are mapped back to model units.
    let z_e: Vec<f64> = x_e
        .iter()
        .zip(&sc.x_scale)
        .map(|(a, s)| a / s)
        .chain(u_e.iter().zip(&sc.u_scale).map(|(a, s)| a / s))
        .collect();
    let f_sym = sc.eval(
        &crate::expr::Expr::vars(0, n),
        &crate::expr::Expr::vars(n, m),
    );
    let dirs = brockett::directions(n, &complement_scaled, opts.directions, seed);
    let mut s = brockett::search(&sc, &z_e, dirs, opts, seed);
    brockett::search_to_model(&mut s, &sc);
    let rank = linear.jacobian.rank;
    let local = image::Local::at(&f_sym, &z_e);
    out.decision = if let Some(l) = image::linear_structure(&f_sym, &z_e, n)
        .filter(|l| l.rank == rank && !complement_scaled.is_empty())
    {
        out.uncovered = Some(positive_zero(sc.direction_to_model(&complement_scaled[0])));
        BrockettDecision::Linear(l)
    } else if let Some(q) = local
        .as_ref()
        .and_then(|l| image::second_order(&f_sym, &z_e, l, &complement_scaled))
    {
        if q.kind == image::SecondOrderKind::Definite {
            out.uncovered = Some(positive_zero(sc.direction_to_model(&q.covector)));
        }
        out.covector = Some(positive_zero(sc.complement_to_model(&q.covector)));
        BrockettDecision::SecondOrder(q)
    } else if let Some(q) = local
        .as_ref()
        .and_then(|l| image::odd_order(&f_sym, &z_e, l, &complement_scaled))
    {
        out.covector = Some(positive_zero(sc.complement_to_model(&q.covector)));
        BrockettDecision::OddOrder(q)
    } else if s.witness.is_some() {
        BrockettDecision::SearchWitness { rank }
    } else if s.n_unresolved == 0 {
        BrockettDecision::SearchCovered {
            rank,
            directions: s.directions.len(),
        }
    } else {
        BrockettDecision::SearchUnresolved {
            rank,
            covered: s.n_covered,
            directions: s.directions.len(),
            unresolved: s.n_unresolved,
        }
    };
    out.verdict = out.decision.verdict();
    out.search = Some(s);
    out
}

// ---------------------------------------------------------------------------------------------
// Wiring to the symbolic brackets of a `System`
// ---------------------------------------------------------------------------------------------

/// Largest P. Hall basis (number of words) enumerated for the bracket tests: the degree is the
/// largest `<= DEFAULT_MAX_DEGREE` whose basis stays within this budget (80 words for two
/// inputs at degree 5, 294 for three).
pub const HALL_BUDGET: usize = 400;

/// Symmetrize bad brackets over permutations of the inputs only up to this many inputs
/// (`m!` permuted words each); beyond it the unsymmetrized value is tested, which is more
/// demanding and therefore still sound.
pub const MAX_SYMMETRIZED_INPUTS: usize = 4;

/// When the decision at the default degree is undecided, the degree is raised one step at a
/// time up to this (within [`HALL_BUDGET`]): e.g. `x' = u, y' = x^k` needs degree `k + 1`.
pub const MAX_DEGREE_CAP: usize = 8;

/// The largest degree `<= cap` whose P. Hall basis on `n_gens` generators fits [`HALL_BUDGET`]
/// (at least 1).
pub fn degree_within_budget(n_gens: usize, cap: usize) -> usize {
    let mut d = 1;
    for cand in 2..=cap {
        if hall_basis(n_gens, cand).len() <= HALL_BUDGET {
            d = cand;
        } else {
            break;
        }
    }
    d
}

/// The default degree of the P. Hall basis for `n_gens` generators.
pub fn choose_max_degree(n_gens: usize) -> usize {
    degree_within_budget(n_gens, DEFAULT_MAX_DEGREE)
}

fn permute_word(w: &Word, perm: &[usize]) -> Word {
    match w {
        Word::Gen(0) => Word::Gen(0),
        Word::Gen(i) => Word::Gen(perm[i - 1] + 1),
        Word::Br(a, b) => Word::br(permute_word(a, perm), permute_word(b, perm)),
    }
}

fn permutations(m: usize) -> Vec<Vec<usize>> {
    if m == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for p in permutations(m - 1) {
        for pos in 0..=p.len() {
            let mut q = p.clone();
            q.insert(pos, m - 1);
            out.push(q);
        }
    }
    out
}

/// Symbolic brackets of a system at its control-affine split.
pub struct SystemBrackets {
    pub max_degree: usize,
    pub m: usize,
    pub set: BracketSet,
    /// Permuted words of the bad basis words, and for each basis word the indices (into
    /// `sym_set`) to sum for `beta(B)`.
    pub sym_set: Option<BracketSet>,
    pub sym_index: Vec<Option<Vec<usize>>>,
    pub drift: Vec<crate::expr::Expr>,
}

/// Build the P. Hall basis brackets of `sys` up to `max_degree` (or [`choose_max_degree`]).
///
/// # Errors
/// The [`NotAffine`] input when the dynamics are not affine in the inputs.
pub fn system_brackets(
    sys: &System,
    max_degree: Option<usize>,
) -> Result<SystemBrackets, NotAffine> {
    let ca = sys.control_affine()?;
    let m = sys.m();
    let d = max_degree.unwrap_or_else(|| choose_max_degree(m + 1));
    let words = hall_basis(m + 1, d);
    let gens = ca.generators();
    let set = BracketSet::new(&gens, &words);
    let mut sym_index = vec![None; words.len()];
    let mut sym_set = None;
    if (2..=MAX_SYMMETRIZED_INPUTS).contains(&m) {
        let perms = permutations(m);
        let mut sym_words: Vec<Word> = Vec::new();
        let mut index: std::collections::HashMap<Word, usize> = std::collections::HashMap::new();
        for (k, w) in words.iter().enumerate() {
            let deg: Vec<usize> = (0..=m).map(|g| w.degree_in(g)).collect();
            if w.degree() < 2 || !stlc::is_bad(&deg) {
                continue;
            }
            let idx: Vec<usize> = perms
                .iter()
                .map(|p| {
                    let pw = permute_word(w, p);
                    let next = sym_words.len();
                    *index.entry(pw.clone()).or_insert_with(|| {
                        sym_words.push(pw);
                        next
                    })
                })
                .collect();
            sym_index[k] = Some(idx);
        }
        if !sym_words.is_empty() {
            sym_set = Some(BracketSet::new(&gens, &sym_words));
        }
    }
    Ok(SystemBrackets {
        max_degree: d,
        m,
        set,
        sym_set,
        sym_index,
        drift: ca.drift,
    })
}

/// The generic Lie algebra of `sys` ([`crate::lie::closure`]) and the deepened rank at `x_e`.
pub fn access_at(
    sys: &System,
    x_e: &[f64],
    seed: u64,
    max_degree: Option<usize>,
) -> Option<(XeAccess, Scaling)> {
    let ca = sys.control_affine().ok()?;
    let gens = ca.generators();
    let max_degree = max_degree.unwrap_or_else(|| default_max_degree(sys.n()));
    let grow = |ideal: bool| {
        crate::lie::grow(
            &gens,
            &sys.sample_low,
            &sys.sample_high,
            &ClosureOptions {
                max_degree,
                probes: crate::lie::closure::DEFAULT_PROBES,
                seed,
                ideal,
            },
        )
    };
    let c = grow(false);
    let scaling = c.scaling.clone();
    let (mut status, mut generic_rank) = (c.status, c.generic_rank);
    let vanishing_drift = c.vanishing.contains(&0);
    let mut ranker = PointRanker::new(&gens, c, crate::lie::closure::DEEP_WORD_BUDGET);
    let p = ranker.rank_at_deepened(x_e);
    if p.rank < sys.n() && status != ClosureStatus::Closed {
        // At the equilibrium L(x_e) = L0(x_e): the ideal of the input fields may be closed
        // of low rank even where the drift raises the generic rank of L.
        let i = grow(true);
        if i.status == ClosureStatus::Closed && i.generic_rank < sys.n() {
            (status, generic_rank) = (i.status, i.generic_rank);
        }
    }
    Some((
        XeAccess {
            rank: p.rank,
            generic_rank,
            status,
            spanning: p.spanning.iter().map(|w| w.to_string()).collect(),
            degree: p.degree,
            max_degree,
            deepened: p.deepened,
            nonfinite: p.nonfinite,
            status_vanishing_drift: vanishing_drift,
        },
        scaling,
    ))
}

/// Decide STLC for a [`System`] at `(x_e, u_e)` (the control-affine split is taken about the
/// system's `u_eq`, which must be `u_e`), with the default degree bounds.
pub fn stlc_for_system(sys: &System, x_e: &[f64], linear: &LinearTest, seed: u64) -> StlcOutcome {
    stlc_for_system_with(sys, x_e, linear, seed, None)
}

/// [`stlc_for_system`] with a bound on the bracket degree (`--max-degree`): it bounds the generic
/// closure and the P. Hall basis of Sussmann's test.
pub fn stlc_for_system_with(
    sys: &System,
    x_e: &[f64],
    linear: &LinearTest,
    seed: u64,
    max_degree: Option<usize>,
) -> StlcOutcome {
    let access = access_at(sys, x_e, seed, max_degree);
    let hall_cap = max_degree.unwrap_or(MAX_DEGREE_CAP);
    let cap = degree_within_budget(sys.m() + 1, hall_cap);
    let d0 = choose_max_degree(sys.m() + 1).min(cap);
    let mut out = stlc_at_degree_with(sys, x_e, linear, d0, access.as_ref());
    let mut d = d0;
    while d < cap
        && matches!(
            out.method,
            StlcMethod::Undecided | StlcMethod::AccessibilityUndecided
        )
    {
        d += 1;
        out = stlc_at_degree_with(sys, x_e, linear, d, access.as_ref());
    }
    out
}

/// [`stlc_for_system`] with the P. Hall basis up to `max_degree`.
pub fn stlc_at_degree(
    sys: &System,
    x_e: &[f64],
    linear: &LinearTest,
    seed: u64,
    max_degree: usize,
) -> StlcOutcome {
    let access = access_at(sys, x_e, seed, None);
    stlc_at_degree_with(sys, x_e, linear, max_degree, access.as_ref())
}

/// Scaled values of `set` at `x`.
fn scaled_values(set: &BracketSet, scaling: &Scaling, x: &[f64]) -> Vec<Vec<f64>> {
    let mut vals = set.eval(x);
    for (w, v) in set.words.iter().zip(&mut vals) {
        scaling.apply(w, v);
    }
    vals
}

fn stlc_at_degree_with(
    sys: &System,
    x_e: &[f64],
    linear: &LinearTest,
    max_degree: usize,
    access: Option<&(XeAccess, Scaling)>,
) -> StlcOutcome {
    let n = sys.n();
    let sb = match system_brackets(sys, Some(max_degree)) {
        Err(e) => {
            return decide_stlc(
                n,
                x_e,
                linear,
                Err(format!(
                    "{e}; the bracket tests need dynamics affine in the inputs. Standard remedy: add an integrator on `{}` \
                     (make it a state and its derivative the new input), as the paper does in (3)",
                    e.input
                )),
            );
        }
        Ok(sb) => sb,
    };
    let Some((acc, scaling)) = access else {
        return decide_stlc(
            n,
            x_e,
            linear,
            Err("the control-affine split failed".into()),
        );
    };
    let values = scaled_values(&sb.set, scaling, x_e);
    let symmetrized: Vec<Option<Vec<f64>>> = match &sb.sym_set {
        None => vec![None; sb.set.len()],
        Some(ss) => {
            let vals = scaled_values(ss, scaling, x_e);
            sb.sym_index
                .iter()
                .map(|o| {
                    o.as_ref().map(|idx| {
                        let mut acc = vec![0.0; n];
                        for &i in idx {
                            for c in 0..n {
                                acc[c] += vals[i][c];
                            }
                        }
                        acc
                    })
                })
                .collect()
        }
    };
    let m = sb.m;
    let gens = sys
        .control_affine()
        .map(|c| c.generators())
        .unwrap_or_default();
    let quad_words: Vec<Word> = (1..=m)
        .flat_map(|i| {
            (1..=m).map(move |j| Word::br(Word::Gen(i), Word::br(Word::Gen(0), Word::Gen(j))))
        })
        .collect();
    let quadratic: Vec<Vec<Vec<f64>>> = if m >= 2 {
        let qv = scaled_values(&BracketSet::new(&gens, &quad_words), scaling, x_e);
        qv.chunks(m).map(|r| r.to_vec()).collect()
    } else {
        vec![]
    };
    let (a, b) = linear::balanced(&linear.lin.A, &linear.lin.B, &scaling.state);
    let first_order = if a.iter().chain(b.iter()).all(|v| v.is_finite()) {
        linear::staircase(&a, &b, linear::RANK_RTOL).basis
    } else {
        vec![]
    };
    let inputs = BracketInputs {
        m,
        max_degree: sb.max_degree,
        labels: sb.set.words.iter().map(|w| w.to_string()).collect(),
        degrees: sb
            .set
            .words
            .iter()
            .map(|w| (0..=m).map(|g| w.degree_in(g)).collect())
            .collect(),
        values,
        symmetrized,
        driftless: sb.drift.iter().all(|e| e.is_zero()) || acc.status_vanishing_drift,
        access: acc.clone(),
        first_order,
        quadratic,
        state_scale: scaling.state.clone(),
    };
    decide_stlc(n, x_e, linear, Ok(&inputs))
}

/// Check that `(x_e, u_e)` is an equilibrium of `sys`.
///
/// # Errors
/// [`crate::Error::Input`] naming the system and the residual.
pub fn check_equilibrium(sys: &System, x_e: &[f64], u_e: &[f64]) -> crate::Result<()> {
    check_equilibrium_of(sys, x_e, u_e).map_err(|e| match e {
        crate::Error::Input(msg) => crate::Error::Input(format!(
            "model `{}`: {msg}{}",
            sys.name,
            term_note(sys, x_e, u_e)
        )),
        other => other,
    })
}

/// For a Jacobian that is not finite at `(x_e, u_e)`: the equation and the term responsible,
/// in the model's own notation.
fn term_note(sys: &System, x_e: &[f64], u_e: &[f64]) -> String {
    let lin = linear::linearize(sys, x_e, u_e);
    let Some((i, j)) = nonfinite_jacobian(&lin) else {
        return String::new();
    };
    let names: Vec<String> = sys.states.iter().chain(&sys.inputs).cloned().collect();
    let point: Vec<f64> = x_e.iter().chain(u_e).copied().collect();
    let term = nonsmooth_term(&sys.f[i], j, &point);
    format!(
        " (equation {} `{}` for {}', term `{}`, with respect to `{}`)",
        i + 1,
        crate::model_file::to_source(&sys.f[i], &names),
        sys.states[i],
        crate::model_file::to_source(&term, &names),
        names[j]
    )
}

/// The generic checks of a model file at its equilibrium: `linearization.controllable`,
/// `stlc`, `brockett`.
///
/// # Errors
/// [`crate::Error::Input`] when `(x_eq, u_eq)` is not an equilibrium.
pub fn generic_checks(sys: &System, cfg: &RunConfig) -> crate::Result<Vec<Claim>> {
    let (x_e, u_e) = (sys.x_eq.clone(), sys.u_eq.clone());
    check_equilibrium(sys, &x_e, &u_e)?;
    let n = sys.n();
    let scale = Scaling::state_scale(&sys.sample_low, &sys.sample_high);
    let lt = linear_test_scaled(sys, &x_e, &u_e, &scale);
    let st = stlc_for_system_with(sys, &x_e, &lt, cfg.seed, cfg.max_degree);
    let opts = brockett_options(cfg);
    let br =
        decide_brockett(sys, &x_e, &u_e, &lt, &opts, cfg.seed).with_names(&sys.states, &sys.inputs);
    Ok(vec![
        linear_claim(&lt, n),
        stlc_claim(&st, n),
        brockett_claim(&br),
    ])
}
