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

pub mod brockett;
pub mod linear;
pub mod stlc;

use serde_json::{Value, json};

use crate::config::RunConfig;
use crate::lie::{BracketSet, Word, hall_basis};
use crate::results::{Block, Claim, Verdict, math, para, text};
use crate::system::{Dynamics, NotAffine, System};

use brockett::{BrockettOptions, BrockettSearch, DirectionKind};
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
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Linear test
// ---------------------------------------------------------------------------------------------

/// The linear test at an equilibrium.
#[derive(Clone, Debug)]
pub struct LinearTest {
    pub lin: Linearization,
    pub kalman: RankTest,
    /// Rank of `[A B]`.
    pub jacobian: RankTest,
    pub controllable: bool,
}

pub fn linear_test<D: Dynamics + ?Sized>(sys: &D, x_e: &[f64], u_e: &[f64]) -> LinearTest {
    let lin = linear::linearize(sys, x_e, u_e);
    let kalman = linear::kalman_rank(&lin.A, &lin.B);
    let jacobian = linear::jacobian_rank(&lin.A, &lin.B);
    let controllable = kalman.rank == sys.n_states();
    LinearTest {
        lin,
        kalman,
        jacobian,
        controllable,
    }
}

/// The `linearization.controllable` claim.
pub fn linear_claim(t: &LinearTest, n: usize) -> Claim {
    let verdict = if t.controllable {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let method = format!(
        "Jacobians A = df/dx, B = df/du at the equilibrium by forward AD; Kalman rank of [B, AB, ..., A^(n-1)B] \
         (A, B normalized) with singular values below {:.0e} of the largest counted as zero.",
        linear::RANK_RTOL
    );
    let evidence = json!({
        "rank": t.kalman.rank,
        "n": n,
        "A": linear::rows(&t.lin.A),
        "B": linear::rows(&t.lin.B),
        "singular_values": t.kalman.singular_values,
        "rank_rtol": linear::RANK_RTOL,
        "smallest_kept_rel": t.kalman.smallest_kept_rel,
        "largest_dropped_rel": t.kalman.largest_dropped_rel,
    });
    let mut details = vec![Block::Para(vec![
        text("The Kalman matrix "),
        math(r"\begin{pmatrix} B & AB & \cdots & A^{n-1}B \end{pmatrix}"),
        text(format!(
            " has numerical rank {} of n = {}. Smallest singular value counted as non-zero: {:.3e} of the largest; \
             largest counted as zero: {:.3e} (cut at {:.0e}).",
            t.kalman.rank,
            n,
            t.kalman.smallest_kept_rel,
            t.kalman.largest_dropped_rel,
            linear::RANK_RTOL
        )),
    ])];
    if t.controllable {
        details.push(para("Linear controllability implies small-time local controllability of the nonlinear system."));
    }
    Claim {
        id: "linearization.controllable".into(),
        source: "generic check".into(),
        statement: "The Jacobian linearization at the equilibrium is controllable (Kalman rank n)."
            .into(),
        verdict,
        method,
        evidence,
        correction: (!t.controllable).then(|| {
            format!(
                "The linearization at the equilibrium has Kalman rank {} < {n}: its uncontrollable subspace has \
                 dimension {}.",
                t.kalman.rank,
                n - t.kalman.rank
            )
        }),
        details,
    }
}

// ---------------------------------------------------------------------------------------------
// STLC
// ---------------------------------------------------------------------------------------------

/// Bracket data for the STLC decision, independent of how the brackets were computed.
pub struct BracketInputs<'a> {
    /// Number of input fields `m` (generators are `0 = f0` and `1..=m`).
    pub m: usize,
    /// Degree of the P. Hall basis enumerated.
    pub max_degree: usize,
    /// The basis words' labels and multi-degrees, in basis order (by degree).
    pub labels: Vec<String>,
    pub degrees: Vec<Vec<usize>>,
    /// Values of the basis brackets at any state.
    pub eval: &'a (dyn Fn(&[f64]) -> Vec<Vec<f64>> + Sync),
    /// `beta(B)(x_e)` per basis word (sum over permutations of the control labels), where
    /// computed.
    pub symmetrized: Vec<Option<Vec<f64>>>,
    /// The drift about `u_e` vanishes identically near `x_e`.
    pub driftless: bool,
    /// States near `x_e` at which to test whether a rank-deficient bracket distribution is
    /// closed (constant rank, top degree adds nothing).
    pub probes: Vec<Vec<f64>>,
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

/// The closure test for a rank-deficient distribution: at each probe the rank of the brackets
/// of degree `< D` and `<= D`.
#[derive(Clone, Debug)]
pub struct ClosureTest {
    pub rank_at_xe: usize,
    pub ranks_lower: Vec<usize>,
    pub ranks_full: Vec<usize>,
    pub closed: bool,
}

/// Everything the STLC decision used.
#[derive(Clone, Debug)]
pub struct StlcOutcome {
    pub verdict: Verdict,
    pub method: StlcMethod,
    pub reason: String,
    pub max_degree: usize,
    pub lie_rank: Option<usize>,
    pub lie_sigma_min_rel: Option<f64>,
    pub scale: f64,
    pub closure: Option<ClosureTest>,
    pub sussmann: Option<SussmannResult>,
    /// Label and the span test of the obstructing or first unneutralized bracket.
    pub obstruction: Option<(String, stlc::SpanTest)>,
    pub brackets: Vec<BracketValue>,
}

/// A bracket value with norm below `ZERO_COLUMN_RTOL` times the largest at that state counts
/// as zero in the closure test; the others are normalized to unit length, so that a direction
/// that is small but present near `x_e` (e.g. `7 x^6` next to `1`) still raises the rank. The
/// brackets are exact formulas evaluated in `f64`: a column that vanishes identically evaluates
/// to exactly zero or to rounding (~1e-16 relative), three orders below the cut.
pub const ZERO_COLUMN_RTOL: f64 = 1e-13;

/// Rank of the normalized, non-negligible columns `idx` of `vals` (used by the closure test,
/// where sensitivity makes the test more conservative).
fn rank_normalized(vals: &[Vec<f64>], idx: impl Iterator<Item = usize>, n: usize) -> usize {
    let norms: Vec<f64> = vals
        .iter()
        .map(|w| w.iter().map(|a| a * a).sum::<f64>().sqrt())
        .collect();
    let top = norms.iter().copied().fold(0.0, f64::max);
    let cols: Vec<Vec<f64>> = idx
        .filter(|&k| norms[k] > ZERO_COLUMN_RTOL * top && norms[k] > 0.0)
        .map(|k| vals[k].iter().map(|a| a / norms[k]).collect())
        .collect();
    let vs: Vec<&[f64]> = cols.iter().map(|c| c.as_slice()).collect();
    stlc::span_basis(&vs, n, 1.0).0.len()
}

/// Decide STLC at `x_e` in the order of the issue: accessibility, linear test, Chow, Sussmann,
/// necessary conditions, else inconclusive.
pub fn decide_stlc(
    n: usize,
    x_e: &[f64],
    linear: &LinearTest,
    brackets: Result<&BracketInputs<'_>, String>,
) -> StlcOutcome {
    let b = match brackets {
        Err(reason) => {
            let (verdict, method, reason) = if linear.controllable {
                (
                    Verdict::Holds,
                    StlcMethod::Linear,
                    "the linearization is controllable".to_string(),
                )
            } else {
                (Verdict::Inconclusive, StlcMethod::NotAffine, reason)
            };
            return StlcOutcome {
                verdict,
                method,
                reason,
                max_degree: 0,
                lie_rank: None,
                lie_sigma_min_rel: None,
                scale: 0.0,
                closure: None,
                sussmann: None,
                obstruction: None,
                brackets: vec![],
            };
        }
        Ok(b) => b,
    };
    let vals = (b.eval)(x_e);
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
    let scale = stlc::scale_of(&brackets);
    let (rank, sig_kept, _) = stlc::lie_rank(&brackets, n, scale);
    let mut out = StlcOutcome {
        verdict: Verdict::Inconclusive,
        method: StlcMethod::Undecided,
        reason: String::new(),
        max_degree: b.max_degree,
        lie_rank: Some(rank),
        lie_sigma_min_rel: Some(if rank > 0 { sig_kept } else { 0.0 }),
        scale,
        closure: None,
        sussmann: None,
        obstruction: None,
        brackets: brackets.clone(),
    };
    // 1. Accessibility.
    if rank < n {
        // The strong accessibility distribution: words with at least one input field (the drift
        // itself vanishes at x_e, and L(x_e) = L0(x_e) there).
        let with_input = |k: usize| b.degrees[k][1..].iter().sum::<usize>() > 0;
        let lower: Vec<usize> = (0..b.degrees.len())
            .filter(|&k| with_input(k) && b.degrees[k].iter().sum::<usize>() < b.max_degree)
            .collect();
        let all: Vec<usize> = (0..b.degrees.len()).filter(|&k| with_input(k)).collect();
        let mut ranks_lower = Vec::new();
        let mut ranks_full = Vec::new();
        for p in std::iter::once(x_e.to_vec()).chain(b.probes.iter().cloned()) {
            let v = (b.eval)(&p);
            ranks_lower.push(rank_normalized(&v, lower.iter().copied(), n));
            ranks_full.push(rank_normalized(&v, all.iter().copied(), n));
        }
        let closed = b.max_degree >= 2 && ranks_lower.iter().chain(&ranks_full).all(|&r| r == rank);
        out.closure = Some(ClosureTest {
            rank_at_xe: rank,
            ranks_lower,
            ranks_full,
            closed,
        });
        if b.m == 0 {
            out.verdict = Verdict::Fails;
            out.method = StlcMethod::NotAccessible;
            out.reason = format!(
                "the system has no inputs: from x_e, where f vanishes, only x_e itself is reachable (n = {n} > 0)"
            );
        } else if closed {
            out.verdict = Verdict::Fails;
            out.method = StlcMethod::NotAccessible;
            out.reason = format!(
                "the brackets up to degree {} span only {} of {} dimensions at x_e; near x_e the distribution of the brackets \
                 containing an input field has constant rank {} and those of degree {} add nothing, so it is invariant under \
                 every generator and contains the strong accessibility algebra, which at x_e (where f0 = 0) is the whole \
                 Lie algebra: the system is not accessible from x_e (analytic case), hence not STLC",
                b.max_degree, rank, n, rank, b.max_degree
            );
        } else {
            out.method = StlcMethod::AccessibilityUndecided;
            out.reason = format!(
                "the brackets up to degree {} span only {} of {} dimensions at x_e, but the rank is not constant near x_e \
                 or still grows with the degree, so brackets of higher degree may complete it",
                b.max_degree, rank, n
            );
        }
        return out;
    }
    // 2. Linear test.
    if linear.controllable {
        out.verdict = Verdict::Holds;
        out.method = StlcMethod::Linear;
        out.reason = "the Jacobian linearization is controllable, which implies STLC".into();
        return out;
    }
    // 3. Chow-Rashevskii.
    if b.driftless {
        out.verdict = Verdict::Holds;
        out.method = StlcMethod::Chow;
        out.reason = format!(
            "the drift vanishes near x_e and the brackets up to degree {} have full rank {} at x_e (Chow-Rashevskii)",
            b.max_degree, n
        );
        return out;
    }
    // 4. Sussmann.
    let s = stlc::sussmann(&brackets, n, b.max_degree, scale);
    if let Some(ok) = &s.success {
        out.verdict = Verdict::Holds;
        out.method = StlcMethod::Sussmann;
        out.reason = format!(
            "Sussmann's condition holds with theta = {:.4}: every bad bracket of the P. Hall basis up to degree {} is, at \
             x_e, in the span of good brackets of lower weighted degree, and the good brackets of weighted degree below {} \
             span R^{}",
            ok.theta, b.max_degree, ok.level, n
        );
        out.sussmann = Some(s);
        return out;
    }
    // 5. Necessary condition (single input, second order).
    if b.m == 1
        && let Some(k) = brackets.iter().position(|bv| bv.degree == [1, 2])
    {
        let kal = linear::kalman_matrix(&linear.lin.A, &linear.lin.B);
        let cols: Vec<Vec<f64>> = (0..kal.ncols())
            .map(|j| kal.column(j).iter().copied().collect())
            .collect();
        // Kalman columns are normalized; the span test only needs their directions.
        let t = stlc::second_order_single_input(&brackets[k].value, &cols, scale);
        if !t.in_span {
            out.verdict = Verdict::Fails;
            out.method = StlcMethod::SecondOrderNecessary;
            out.reason = format!(
                "{}(x_e) is not in the span of {{ad_f0^k f1 (x_e)}} (the Kalman range): relative residual {:.3e} > {:.0e}; \
                 by the single-input second-order necessary condition (Sussmann 1983) the system is not STLC",
                brackets[k].label,
                t.residual_rel,
                stlc::SPAN_RTOL
            );
            out.obstruction = Some((brackets[k].label.clone(), t));
            out.sussmann = Some(s);
            return out;
        }
    }
    // 6. Undecided.
    let first = s.at_one.first_failure.map(|i| s.at_one.checks[i].clone());
    out.reason = match &first {
        Some(c) => format!(
            "the bad bracket {} (degree {:?}) could not be neutralized by good brackets of lower degree at any theta tried \
             ({} values in [0, 1]); no known necessary condition is violated",
            c.label, c.degree, s.thetas_tried
        ),
        None => format!(
            "every enumerated bad bracket is neutralized, but the good brackets of weighted degree below the first \
             unenumerated bad level span only {} of {} dimensions, so the bad brackets beyond degree {} are not covered \
             by the finite check (Sussmann's condition may still hold; it is not established)",
            s.at_one.good_rank_below_level, n, b.max_degree
        ),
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
                out.reason.push_str(&format!(
                    ". Note: {}(x_e) is not in the span of the enumerated brackets (degree <= {}) with at most {} \
                     occurrences of f1 (relative residual {:.3e}); by Stefani's necessary condition this indicates that \
                     the system is not STLC, but the span of all such brackets (any number of f0) was not enumerated, \
                     so the verdict stays inconclusive",
                    brackets[j].label,
                    b.max_degree,
                    2 * k - 1,
                    t.residual_rel
                ));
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

/// The `stlc` claim from an outcome.
/// A spanning set chosen greedily in basis order (lowest degree first) from the good brackets
/// at `x_e` (from all brackets when `good_only` is false): the brackets an expert would cite.
pub fn greedy_spanning(
    brackets: &[BracketValue],
    n: usize,
    scale: f64,
    good_only: bool,
) -> Vec<usize> {
    let mut chosen: Vec<usize> = Vec::new();
    for (k, b) in brackets.iter().enumerate() {
        if (good_only && b.is_bad()) || chosen.len() == n {
            continue;
        }
        let vs: Vec<&[f64]> = chosen
            .iter()
            .map(|&j| brackets[j].value.as_slice())
            .collect();
        let (basis, _, _) = stlc::span_basis(&vs, n, scale);
        if !stlc::in_span(&basis, &b.value, scale).in_span {
            chosen.push(k);
        }
    }
    chosen
}

pub fn stlc_claim(o: &StlcOutcome, n: usize) -> Claim {
    let sus = o.sussmann.as_ref();
    let spanning: Vec<String> =
        greedy_spanning(&o.brackets, n, o.scale, o.method == StlcMethod::Sussmann)
            .into_iter()
            .map(|k| o.brackets[k].label.clone())
            .collect();
    let evidence = json!({
        "spanning_brackets": spanning,
        "method": o.method.as_str(),
        "max_degree": o.max_degree,
        "lie_rank": o.lie_rank,
        "lie_sigma_min_rel": o.lie_sigma_min_rel,
        "n": n,
        "bracket_scale": o.scale,
        "span_rtol": stlc::SPAN_RTOL,
        "hall_basis_size": o.brackets.len(),
        "bad_brackets": o.brackets.iter().filter(|b| b.is_bad()).count(),
        "theta": sus.and_then(|s| s.success.as_ref()).map(|a| a.theta),
        "thetas_tried": sus.map(|s| s.thetas_tried),
        "worst_neutralized_rel": sus.and_then(|s| s.success.as_ref()).map(|a| a.worst_neutralized_rel),
        "good_sigma_min_rel": sus.and_then(|s| s.success.as_ref().or(Some(&s.at_one))).map(|a| a.good_sigma_min_rel),
        "obstructing_bracket": o.obstruction.as_ref().map(|(l, _)| l.clone()),
        "obstruction_residual_rel": o.obstruction.as_ref().map(|(_, t)| t.residual_rel),
        "closure": o.closure.as_ref().map(|c| json!({
            "rank_at_xe": c.rank_at_xe, "ranks_lower_degree": c.ranks_lower, "ranks_full": c.ranks_full, "closed": c.closed
        })),
    });
    let mut details = vec![para(format!(
        "Decision: {} ({}).",
        o.verdict.as_str(),
        o.reason
    ))];
    if !spanning.is_empty() {
        details.push(para(format!(
            "{} brackets chosen in order of degree that are independent at x_e: {}.",
            if o.method == StlcMethod::Sussmann {
                "Good"
            } else {
                "Lie"
            },
            spanning.join(", ")
        )));
    }
    if let Some(s) = sus {
        let at = s.success.as_ref().unwrap_or(&s.at_one);
        let rows: Vec<Vec<Vec<crate::results::Inline>>> = at
            .checks
            .iter()
            .filter(|c| c.degree.iter().sum::<usize>() > 1)
            .take(24)
            .map(|c| {
                vec![
                    vec![text(c.label.clone())],
                    vec![text(format!("{:?}", c.degree))],
                    vec![text(format!("{:.3}", c.weighted_degree))],
                    vec![text(c.good_rank.to_string())],
                    vec![text(format!("{:.2e}", c.test.residual_rel))],
                    vec![text(if c.test.in_span {
                        "neutralized"
                    } else {
                        "not neutralized"
                    })],
                ]
            })
            .collect();
        if !rows.is_empty() {
            details.push(para(format!(
                "Bad brackets of the P. Hall basis up to degree {} at theta = {:.4} (relative residual of the projection \
                 on the good brackets of lower weighted degree; the cut is {:.0e}):",
                o.max_degree,
                at.theta,
                stlc::SPAN_RTOL
            )));
            details.push(Block::Table {
                header: vec![
                    "bracket".into(),
                    "degree (f0, f1, ...)".into(),
                    "weighted degree".into(),
                    "rank of lower good".into(),
                    "residual".into(),
                    "".into(),
                ],
                rows,
            });
        }
    }
    Claim {
        id: "stlc".into(),
        source: "generic check".into(),
        statement: "The system is small-time locally controllable at the equilibrium.".into(),
        verdict: o.verdict,
        method: format!("{}: {}.", o.method.as_str(), o.reason),
        evidence,
        correction: (o.verdict == Verdict::Fails).then(|| {
            format!(
                "The system is not small-time locally controllable at the equilibrium ({}).",
                o.reason
            )
        }),
        details,
    }
}

// ---------------------------------------------------------------------------------------------
// Brockett
// ---------------------------------------------------------------------------------------------

/// Outcome of Brockett's test.
#[derive(Clone, Debug)]
pub struct BrockettOutcome {
    pub verdict: Verdict,
    pub reason: String,
    pub jacobian: RankTest,
    pub complement: Vec<Vec<f64>>,
    pub search: Option<BrockettSearch>,
    pub options: BrockettOptions,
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
    let mut jac = nalgebra::DMatrix::zeros(n, n + sys.n_inputs());
    jac.columns_mut(0, n).copy_from(&linear.lin.A);
    jac.columns_mut(n, sys.n_inputs()).copy_from(&linear.lin.B);
    let complement = brockett::range_complement(&jac);
    if linear.jacobian.rank == n {
        return BrockettOutcome {
            verdict: Verdict::Holds,
            reason: format!(
                "[A B] has full rank {n} (smallest singular value {:.3e} of the largest), so (x, u) -> f(x, u) is open at \
                 the equilibrium and the image of every neighbourhood covers a neighbourhood of 0",
                linear.jacobian.smallest_kept_rel
            ),
            jacobian: linear.jacobian.clone(),
            complement,
            search: None,
            options: opts.clone(),
        };
    }
    let z_e: Vec<f64> = x_e.iter().chain(u_e).copied().collect();
    let dirs = brockett::directions(n, &complement, opts.directions, seed);
    let s = brockett::search(sys, &z_e, dirs, opts, seed);
    let (verdict, reason) = if let Some(w) = s.witness {
        let d = &s.directions[w];
        (
            Verdict::Fails,
            format!(
                "[A B] has rank {} < {n}; the direction w = {} ({}) is not covered: for every radius r tried the nearest \
                 image point of the ball |z - z_e| <= r misses eps w by at least {:.3} eps (eps from {} r down to {} r^{})",
                linear.jacobian.rank,
                fmt_vec(&d.w),
                d.kind.as_str(),
                d.min_relative(),
                opts.kappa,
                opts.kappa,
                opts.poly_order
            ),
        )
    } else if s.n_unresolved == 0 {
        (
            Verdict::Holds,
            format!(
                "[A B] has rank {} < {n}, but every one of the {} directions tested has a preimage in every ball tried \
                 (numerical; directions sampled, not proved)",
                linear.jacobian.rank,
                s.directions.len()
            ),
        )
    } else {
        (
            Verdict::Inconclusive,
            format!(
                "[A B] has rank {} < {n}; {} of {} directions were covered, none stayed uncovered at every radius \
                 ({} unresolved)",
                linear.jacobian.rank,
                s.n_covered,
                s.directions.len(),
                s.n_unresolved
            ),
        )
    };
    BrockettOutcome {
        verdict,
        reason,
        jacobian: linear.jacobian.clone(),
        complement,
        search: Some(s),
        options: opts.clone(),
    }
}

/// Evidence of a Brockett outcome (shared by the generic check and the paper's claims).
pub fn brockett_evidence(o: &BrockettOutcome) -> Value {
    let s = o.search.as_ref();
    let witness = s.and_then(|s| s.witness.map(|w| &s.directions[w]));
    let covered_examples: Vec<Value> = s
        .map(|s| {
            s.directions
                .iter()
                .filter(|d| d.covered())
                .take(5)
                .map(|d| {
                    let last = d.per_radius.last().expect("radii");
                    let p = last.preimage.as_ref().expect("covered");
                    json!({
                        "direction": d.w, "radius": last.radius, "eps": last.eps.last(),
                        "preimage": p.z, "relative_residual": p.relative,
                    })
                })
                .collect()
        })
        .unwrap_or_default();
    json!({
        "jacobian_rank": o.jacobian.rank,
        "jacobian_singular_values": o.jacobian.singular_values,
        "range_complement": o.complement,
        "witness": witness.map(|d| d.w.clone()),
        "witness_kind": witness.map(|d| d.kind.as_str()),
        "witness_min_relative_residual": witness.map(|d| d.min_relative()),
        "residuals": witness.map(|d| d.per_radius.iter().map(|r| json!({
            "radius": r.radius, "eps": r.eps, "relative_residual": r.relative
        })).collect::<Vec<_>>()),
        "radii": o.options.radii,
        "kappa": o.options.kappa,
        "eps_step": o.options.eps_step,
        "eps_poly_order": o.options.poly_order,
        "directions_tested": s.map(|s| s.directions.len()),
        "directions_structural": s.map(|s| s.directions.iter().filter(|d| d.kind == DirectionKind::Structural).count()),
        "directions_covered": s.map(|s| s.n_covered),
        "directions_uncovered": s.map(|s| s.n_witness),
        "directions_unresolved": s.map(|s| s.n_unresolved),
        "starts": o.options.starts,
        "max_iter": o.options.max_iter,
        "solver_runs": s.map(|s| s.solver_runs),
        "f_evaluations": s.map(|s| s.evaluations),
        "cover_rtol": brockett::COVER_RTOL,
        "witness_rho": brockett::WITNESS_RHO,
        "covered_examples": covered_examples,
    })
}

/// The `brockett` claim.
pub fn brockett_claim(o: &BrockettOutcome) -> Claim {
    let mut details = vec![para(format!(
        "Decision: {} ({}).",
        o.verdict.as_str(),
        o.reason
    ))];
    if let Some(s) = &o.search
        && let Some(w) = s.witness
    {
        let d = &s.directions[w];
        let rows = d
            .per_radius
            .iter()
            .map(|r| {
                vec![
                    vec![text(format!("{:.0e}", r.radius))],
                    vec![text(
                        r.eps
                            .iter()
                            .map(|e| format!("{e:.0e}"))
                            .collect::<Vec<_>>()
                            .join(", "),
                    )],
                    vec![text(
                        r.relative
                            .iter()
                            .map(|e| format!("{e:.3}"))
                            .collect::<Vec<_>>()
                            .join(", "),
                    )],
                ]
            })
            .collect();
        details.push(para(
            "Relative residual min |f(z) - eps w| / eps over the ball, per radius and eps:",
        ));
        details.push(Block::Table {
            header: vec!["r".into(), "eps".into(), "relative residual".into()],
            rows,
        });
    }
    Claim {
        id: "brockett".into(),
        source: "generic check".into(),
        statement: "Brockett's necessary condition for continuous static stabilization holds at the equilibrium: the image \
                    of every neighbourhood of (x_e, u_e) under (x, u) -> f(x, u) covers a neighbourhood of 0."
            .into(),
        verdict: o.verdict,
        method: format!(
            "Rank of [A B] by AD; if deficient, projected Levenberg-Marquardt from {} starts on min |f(z) - eps w| over \
             shrinking balls for structural, axis and low-discrepancy directions: {}.",
            o.options.starts, o.reason
        ),
        evidence: brockett_evidence(o),
        correction: match (o.verdict, o.search.as_ref().and_then(|s| s.witness.map(|w| &s.directions[w]))) {
            (Verdict::Fails, Some(d)) => Some(format!(
                "Brockett's condition fails: small multiples of w = {} are not in the image of small neighbourhoods of \
                 the equilibrium, so no continuous static feedback makes it asymptotically stable.",
                fmt_vec(&d.w)
            )),
            _ => None,
        },
        details,
    }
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

/// Probes for the closure test are at these distances, relative to the half-width of the
/// sampling box, from `x_e`: near `x_e`, and far enough that a rank change of a polynomial
/// distribution of high order (`x^k`, whose brackets vanish like `x^(k-D)`) shows above the
/// zero-column cut. More probes can only make the test more conservative.
pub const PROBE_REL: [f64; 3] = [1e-2, 1e-1, 5e-1];
/// Number of probe directions (each at every distance of [`PROBE_REL`]).
pub const PROBES: usize = 8;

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

/// Probe states near `x_e` for the closure test (deterministic).
pub fn probes(sys: &System, x_e: &[f64], seed: u64) -> Vec<Vec<f64>> {
    let n = sys.n();
    let mut rng = crate::rng::Rng::new(seed, 0x9B0E);
    let mut out = Vec::new();
    for _ in 0..PROBES {
        let d = rng.unit_vector(n);
        for rel in PROBE_REL {
            out.push(
                (0..n)
                    .map(|i| x_e[i] + rel * 0.5 * (sys.sample_high[i] - sys.sample_low[i]) * d[i])
                    .collect(),
            );
        }
    }
    out
}

/// Decide STLC for a [`System`] at `(x_e, u_e)` (the control-affine split is taken about the
/// system's `u_eq`, which must be `u_e`).
pub fn stlc_for_system(sys: &System, x_e: &[f64], linear: &LinearTest, seed: u64) -> StlcOutcome {
    let d0 = choose_max_degree(sys.m() + 1);
    let cap = degree_within_budget(sys.m() + 1, MAX_DEGREE_CAP);
    let mut out = stlc_at_degree(sys, x_e, linear, seed, d0);
    let mut d = d0;
    while d < cap
        && matches!(
            out.method,
            StlcMethod::Undecided | StlcMethod::AccessibilityUndecided
        )
    {
        d += 1;
        out = stlc_at_degree(sys, x_e, linear, seed, d);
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
    let n = sys.n();
    match system_brackets(sys, Some(max_degree)) {
        Err(e) => decide_stlc(
            n,
            x_e,
            linear,
            Err(format!(
                "{e}; the bracket tests need dynamics affine in the inputs. Standard remedy: add an integrator on `{}` \
                 (make it a state and its derivative the new input), as the paper does in (3)",
                e.input
            )),
        ),
        Ok(sb) => {
            let pr = probes(sys, x_e, seed);
            let drift_tape = crate::expr::Tape::compile(&sb.drift);
            let driftless = sb.drift.iter().all(|e| e.is_zero())
                || std::iter::once(x_e.to_vec())
                    .chain(pr.iter().cloned())
                    .all(|p| {
                        // Exactly zero at x_e and at every probe (an analytic drift that vanishes
                        // at generic nearby points vanishes identically near x_e).
                        drift_tape
                            .eval(&p)
                            .iter()
                            .all(|v| v.abs() <= f64::EPSILON * (1.0 + inf_norm(&p)))
                    });
            let symmetrized: Vec<Option<Vec<f64>>> = match &sb.sym_set {
                None => vec![None; sb.set.len()],
                Some(ss) => {
                    let vals = ss.eval(x_e);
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
            let eval = |x: &[f64]| sb.set.eval(x);
            let inputs = BracketInputs {
                m: sb.m,
                max_degree: sb.max_degree,
                labels: sb.set.words.iter().map(|w| w.to_string()).collect(),
                degrees: sb
                    .set
                    .words
                    .iter()
                    .map(|w| (0..=sb.m).map(|g| w.degree_in(g)).collect())
                    .collect(),
                eval: &eval,
                symmetrized,
                driftless,
                probes: pr,
            };
            decide_stlc(n, x_e, linear, Ok(&inputs))
        }
    }
}

/// Check that `(x_e, u_e)` is an equilibrium of `sys`.
///
/// # Errors
/// [`crate::Error::Input`] naming the system and the residual.
pub fn check_equilibrium(sys: &System, x_e: &[f64], u_e: &[f64]) -> crate::Result<()> {
    check_equilibrium_of(sys, x_e, u_e).map_err(|e| match e {
        crate::Error::Input(msg) => crate::Error::Input(format!("model `{}`: {msg}", sys.name)),
        other => other,
    })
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
    let lt = linear_test(sys, &x_e, &u_e);
    let st = stlc_for_system(sys, &x_e, &lt, cfg.seed);
    let opts = brockett_options(cfg);
    let br = decide_brockett(sys, &x_e, &u_e, &lt, &opts, cfg.seed);
    Ok(vec![
        linear_claim(&lt, n),
        stlc_claim(&st, n),
        brockett_claim(&br),
    ])
}
