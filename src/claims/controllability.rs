//! Claims of the generic controllability checks: `accessibility`, `accessibility.equilibrium`
//! (and, through [`crate::controllability`], `linearization.controllable`, `stlc`, `brockett`),
//! built from the typed outcomes of the decisions.

use serde_json::{Value, json};

use crate::controllability::brockett::{self, DirectionKind};
use crate::controllability::image::SecondOrderKind;
use crate::controllability::stlc::{self, BracketValue};
use crate::controllability::{
    BrockettDecision, BrockettOutcome, LinearTest, StlcMethod, StlcOutcome, StlcReason, fmt_vec,
    linear,
};
use crate::results::{Block, math, text};

use crate::lie::ClosureStatus;
use crate::lie::checks::{
    AccessDecision, AccessibilityOutcomes, EquilibriumOutcome, SampledOutcome,
};
use crate::lie::closure::ZERO_SCALED_TOL;
use crate::lie::{RANK_TOL, Word};
use crate::results::{Claim, Verdict, para};
use crate::system::{NotAffine, System};

fn statement(id: &str) -> &'static str {
    match id {
        "accessibility" => {
            "The Lie algebra rank condition (full rank n of the accessibility distribution) holds at every sampled state."
        }
        _ => "The accessibility distribution has full rank n at the equilibrium.",
    }
}

fn not_affine_claim(id: &str, e: &NotAffine) -> Claim {
    Claim {
        id: id.into(),
        source: "model file".into(),
        statement: statement(id).into(),
        verdict: Verdict::Inconclusive,
        method: format!(
            "Not decided: {e}. The bracket tests need f(x, u) = f0(x) + sum_i u_i f_i(x). Standard remedy: put an integrator on `{}` (make it a state, with a new input as its derivative), as the paper does in (3).",
            e.input
        ),
        evidence: json!({ "not_affine_in": e.input, "component": e.component }),
        correction: None,
        details: vec![],
    }
}

fn words(ws: &[Word]) -> Vec<String> {
    ws.iter().map(|w| w.to_string()).collect()
}

/// The sentence that says why a verdict is what it is.
fn decision_text(d: &AccessDecision, n: usize, where_: &str) -> String {
    match d {
        AccessDecision::FullRank => format!("full rank {n} {where_}"),
        AccessDecision::Closed { generic_rank } => format!(
            "the Lie algebra is closed: every bracket of the next generation lies, at generic probe states, in the span of \
             the kept brackets, so the whole Lie algebra has rank at most {generic_rank} < {n} at every state (a closed \
             algebra, not a depth bound)"
        ),
        AccessDecision::Bound {
            rank,
            max_degree,
            budget_hit,
            states,
        } => format!(
            "rank {rank} < {n} reached {where_} ({states} state(s)) with brackets up to degree {max_degree}{}; the algebra was \
             not shown to be closed, so deeper brackets may complete it: raise the bound with `--max-degree N`",
            if *budget_hit {
                " (the P. Hall basis was cut by its word budget)"
            } else {
                ""
            }
        ),
        AccessDecision::NonFinite {
            word,
            state,
            states,
        } => format!(
            "the bracket {word} is not finite at {states} state(s), first at {state:?} (the model is not smooth there); \
             no rank was computed at such states"
        ),
    }
}

fn sampled_claim(o: &SampledOutcome, sys: &System) -> Claim {
    let r = &o.report;
    let c = &r.closure;
    let n = sys.n();
    let method = format!(
        "Lie algebra grown by generations from the non-vanishing generators (vanishing: {:?}), keeping only brackets that \
         raise the rank at {} probe states (closure status {}, generic rank {}, degree {} of at most {}, {} brackets \
         evaluated); rank at {} low-discrepancy states of the sampling box on scaled (state / box half-width, generator / \
         its scale), unit-normalised bracket columns, threshold {:e}; {} states decided by {} spanning brackets, {} by the \
         P. Hall basis up to degree {}. Decision: {}.",
        c.vanishing,
        c.probes.len(),
        c.status.as_str(),
        c.generic_rank,
        c.degree,
        o.max_degree,
        c.pool.len(),
        r.samples,
        RANK_TOL,
        r.fast_path,
        r.spanning.len(),
        r.deepened,
        o.max_degree,
        decision_text(&o.decision, n, "at every sampled state"),
    );
    Claim {
        id: "accessibility".into(),
        source: "model file".into(),
        statement: statement("accessibility").into(),
        verdict: o.verdict,
        method,
        evidence: json!({
            "samples": r.samples, "min_rank": r.min_rank, "full_rank_fraction": r.full_rank_fraction(),
            "max_depth": r.max_degree_needed, "degree_generated": r.degree_generated,
            "max_degree": o.max_degree,
            "min_sigma_min": r.min_sigma_min, "argmin_state": r.argmin_state,
            "spanning_brackets": words(&r.spanning),
            "deficient_state": r.deficient_state, "deficient_states": r.deficient,
            "deepened_states": r.deepened,
            "rank_tolerance": RANK_TOL, "zero_column_tolerance": ZERO_SCALED_TOL,
            "box_low": sys.sample_low, "box_high": sys.sample_high,
            "closure": {
                "status": c.status, "generic_rank": c.generic_rank, "kept": words(&c.kept),
                "degree": c.degree, "vanishing_generators": c.vanishing, "probes": c.probes.len(),
            },
            "scaling": c.scaling,
            "nonfinite_states": r.nonfinite, "nonfinite_state": r.nonfinite_state, "nonfinite_bracket": r.nonfinite_word,
            "decision": o.decision,
        }),
        correction: (o.verdict == Verdict::Fails).then(|| {
            format!(
                "The accessibility rank condition fails everywhere: the Lie algebra of the system is closed with rank {} < {n}.",
                c.generic_rank
            )
        }),
        details: vec![para(format!(
            "Full rank at {} of {} sampled states; smallest normalised sigma_min {:.3e}.",
            r.full_rank_count, r.samples, r.min_sigma_min
        ))],
    }
}

fn equilibrium_claim(o: &EquilibriumOutcome, sys: &System) -> Claim {
    let n = sys.n();
    let p = &o.point;
    Claim {
        id: "accessibility.equilibrium".into(),
        source: "model file".into(),
        statement: statement("accessibility.equilibrium").into(),
        verdict: o.verdict,
        method: format!(
            "Rank at x_e (drift about u_e) of the generic rank-raising brackets{}, on scaled, unit-normalised columns, \
             threshold {RANK_TOL:e}. Decision: {}.",
            if p.deepened {
                format!(", deepened with the P. Hall basis up to degree {}", o.max_degree)
            } else {
                String::new()
            },
            decision_text(&o.decision, n, "at x_e")
        ),
        evidence: json!({
            "rank": p.rank, "n": n, "sigma_min": p.sigma_min, "largest_rejected_sigma": p.largest_rejected,
            "brackets": words(&p.spanning), "degree": p.degree, "max_degree": o.max_degree,
            "deepened": p.deepened, "generic_rank": o.generic_rank, "closure_status": o.closure_status,
            "x_e": sys.x_eq, "u_e": sys.u_eq, "decision": o.decision,
        }),
        correction: (o.verdict == Verdict::Fails).then(|| {
            format!(
                "The accessibility distribution has rank at most {} < {n} everywhere (closed Lie algebra), in particular at x_e.",
                o.generic_rank
            )
        }),
        details: vec![],
    }
}

/// `accessibility` and `accessibility.equilibrium` claims.
pub fn accessibility_claims(sys: &System, o: &AccessibilityOutcomes) -> Vec<Claim> {
    match o {
        AccessibilityOutcomes::NotAffine(e) => vec![
            not_affine_claim("accessibility", e),
            not_affine_claim("accessibility.equilibrium", e),
        ],
        AccessibilityOutcomes::Decided(b) => {
            vec![sampled_claim(&b.0, sys), equilibrium_claim(&b.1, sys)]
        }
    }
}

// ---------------------------------------------------------------------------------------------
// linearization.controllable, stlc, brockett
// ---------------------------------------------------------------------------------------------

/// The `linearization.controllable` claim.
pub fn linear_claim(t: &LinearTest, n: usize) -> Claim {
    let verdict = if t.controllable {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let method = format!(
        "Jacobians A = df/dx, B = df/du at the equilibrium by forward AD, balanced (states divided by the sampling \
         box's half-widths, input columns normalized); dimension of the controllable subspace by the orthogonal \
         staircase (blocks {:?}), with singular values below {:.0e} of each block's source norm counted as zero.",
        t.staircase.blocks,
        linear::RANK_RTOL
    );
    let evidence = json!({
        "rank": t.kalman.rank,
        "n": n,
        "A": linear::rows(&t.lin.A),
        "B": linear::rows(&t.lin.B),
        "singular_values": t.kalman.singular_values,
        "rank_rtol": linear::RANK_RTOL,
        "state_scale": t.state_scale,
        "staircase_blocks": t.staircase.blocks,
        "smallest_kept_rel": t.kalman.smallest_kept_rel,
        "largest_dropped_rel": t.kalman.largest_dropped_rel,
    });
    let mut details = vec![Block::Para(vec![
        text("The controllable subspace, the range of "),
        math(r"\begin{pmatrix} B & AB & \cdots & A^{n-1}B \end{pmatrix}"),
        text(format!(
            " computed by the orthogonal staircase, has dimension {} of n = {}. Smallest singular value counted as \
             non-zero: {:.3e} of its block's source; largest counted as zero: {:.3e} (cut at {:.0e}).",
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
            "rank_at_xe": c.rank, "generic_rank": c.generic_rank, "status": c.status,
            "closed": c.status == ClosureStatus::Closed, "brackets_at_xe": c.spanning, "degree": c.degree,
            "max_degree": c.max_degree, "deepened": c.deepened, "nonfinite_bracket": c.nonfinite,
        })),
        "quadratic_obstruction": o.quadratic,
        "decision": o.reason,
        "stefani": o.stefani,
    });
    let reason = stlc_reason(o, n);
    let mut details = vec![para(format!(
        "Decision: {} ({reason}).",
        o.verdict.as_str()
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
        method: format!("{}: {reason}.", o.method.as_str()),
        evidence,
        correction: (o.verdict == Verdict::Fails).then(|| {
            format!(
                "The system is not small-time locally controllable at the equilibrium ({reason})."
            )
        }),
        details,
    }
}

/// The sentence that says what decided an STLC outcome, written only from its typed reason.
pub fn stlc_reason(o: &StlcOutcome, n: usize) -> String {
    let mut out = match &o.reason {
        StlcReason::NotAffine { detail } => detail.clone(),
        StlcReason::NonFiniteBracket { label } => format!(
            "the bracket {label} is not finite at x_e (the model is not smooth enough there for the bracket tests)"
        ),
        StlcReason::NonFiniteAccess { label } => format!(
            "the bracket {label} is not finite at x_e (the model is not smooth there), so the rank of the Lie algebra at \
             x_e is not decided"
        ),
        StlcReason::NoInputs => format!(
            "the system has no inputs: from x_e, where f vanishes, only x_e itself is reachable (n = {n} > 0)"
        ),
        StlcReason::ClosedDeficient {
            generic_rank,
            spanning,
        } => format!(
            "the Lie algebra is closed with generic rank {generic_rank} < {n}: every bracket of the next generation of the \
             kept brackets ({}) lies in their span at generic probe states, so the accessibility distribution has rank at \
             most {generic_rank} at every state (analytic case); the system is not accessible from x_e, hence not STLC",
            spanning.join(", ")
        ),
        StlcReason::DepthBound {
            rank,
            generic_rank,
            status,
            max_degree,
        } => format!(
            "the brackets span only {rank} of {n} dimensions at x_e (generic rank {generic_rank}, closure status {}, \
             brackets up to degree {max_degree} at x_e); the algebra was not shown to be closed, so brackets of higher \
             degree may complete it: raise the bound with `--max-degree N`",
            status.as_str()
        ),
        StlcReason::Linear => "the Jacobian linearization is controllable, which implies STLC".into(),
        StlcReason::Chow { spanning } => format!(
            "the drift vanishes identically and the brackets {} have full rank {n} at x_e (Chow-Rashevskii)",
            spanning.join(", ")
        ),
        StlcReason::Sussmann { theta, level } => format!(
            "Sussmann's condition holds with theta = {theta:.4}: every bad bracket of the P. Hall basis up to degree {} \
             is, at x_e, in the span of good brackets of lower weighted degree, and the good brackets of weighted degree \
             below {level} span R^{n}",
            o.max_degree
        ),
        StlcReason::SecondOrderSingle {
            label,
            residual_rel,
        } => format!(
            "{label}(x_e) is not in the span of {{ad_f0^k f1 (x_e)}} (the controllable subspace of the linearization): \
             relative residual {residual_rel:.3e} > {:.0e}; by the single-input second-order necessary condition \
             (Sussmann 1983; Coron, Control and Nonlinearity, Sec. 3.4) the system is not STLC",
            stlc::SPAN_RTOL
        ),
        StlcReason::SecondOrderMulti => o.quadratic.as_ref().map_or_else(String::new, |q| {
            format!(
                "the covector lambda = {} (model coordinates) annihilates every first-order direction ad_f0^k f_i (x_e), \
                 and the quadratic form u -> sum_ij u_i u_j lambda . [f_i,[f0,f_j]](x_e) is {} (eigenvalues {} in scaled \
                 units, smallest |eigenvalue| {:.3e} of the bracket scale > {:.0e}): the component lambda . x can move in \
                 one direction only at second order, so by the second-order necessary condition (Sussmann 1987, Prop. \
                 6.3; Bianchini-Stefani 1986; Coron, Control and Nonlinearity, Sec. 3.4) the system is not STLC",
                fmt_vec(&q.covector_model),
                if q.positive {
                    "positive definite"
                } else {
                    "negative definite"
                },
                fmt_vec(&q.eigenvalues),
                q.margin_rel,
                stlc::SPAN_RTOL
            )
        }),
        StlcReason::BadNotNeutralized {
            label,
            degree,
            thetas_tried,
        } => format!(
            "the bad bracket {label} (degree {degree:?}) could not be neutralized by good brackets of lower degree at any \
             theta tried ({thetas_tried} values in [0, 1]); no known necessary condition is violated"
        ),
        StlcReason::GoodRankShort {
            good_rank,
            max_degree,
        } => format!(
            "every enumerated bad bracket is neutralized, but the good brackets of weighted degree below the first \
             unenumerated bad level span only {good_rank} of {n} dimensions, so the bad brackets beyond degree \
             {max_degree} are not covered by the finite check (Sussmann's condition may still hold; it is not established)"
        ),
    };
    if let Some(t) = &o.stefani {
        out.push_str(&format!(
            ". Note: {}(x_e) is not in the span of the enumerated brackets (degree <= {}) with at most {} occurrences of \
             f1 (relative residual {:.3e}); by Stefani's necessary condition this indicates that the system is not STLC, \
             but the span of all such brackets (any number of f0) was not enumerated, so the verdict stays inconclusive",
            t.label, t.max_degree, t.occurrences, t.residual_rel
        ));
    }
    out
}

/// The sentence that says what decided a Brockett outcome, written only from its decision.
pub fn brockett_reason(o: &BrockettOutcome) -> String {
    let n = o.n_states;
    let names = |vars: &[usize]| {
        vars.iter()
            .map(|&v| o.names.get(v).cloned().unwrap_or_else(|| format!("z{v}")))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let w = || o.uncovered.as_deref().map(fmt_vec).unwrap_or_default();
    match &o.decision {
        BrockettDecision::FullRank {
            rank,
            sigma_min_rel,
        } => format!(
            "[A B] has full rank {rank} (smallest singular value {sigma_min_rel:.3e} of the largest), so (x, u) -> f(x, u) \
             is open at the equilibrium and the image of every neighbourhood covers a neighbourhood of 0"
        ),
        BrockettDecision::Linear(l) => format!(
            "f is linear and homogeneous in ({}) about the equilibrium (shown symbolically), f = M(y) (v - v_e), and M has \
             full column rank {} < {n} there (smallest singular value {:.3e} of the largest, scaled); near the equilibrium \
             every value of f lies in the range of M(y), a {}-dimensional subspace that moves continuously with y, so the \
             direction w = {} outside the range of [A B] = [0 M] keeps a positive distance from it: no eps w, eps != 0, is \
             in the image of a small neighbourhood",
            names(&l.vars),
            l.rank,
            l.sigma_min_rel,
            l.rank,
            w()
        ),
        BrockettDecision::SecondOrder(q) => {
            let c = o.covector.as_deref().map(fmt_vec).unwrap_or_default();
            match q.kind {
                SecondOrderKind::Definite => format!(
                    "[A B] has rank {} < {n}; the covector c = {c} annihilates its range, and the Hessian of c . f at the \
                     equilibrium on the kernel of [A B] (dimension {}) is negative definite (eigenvalues {}, scaled; margin \
                     {:.3e} of the largest second derivative): on the manifold where the components of f in the range of \
                     [A B] vanish, c . f has a strict maximum 0 at the equilibrium, so eps w with w = {} and eps > 0 is not \
                     in the image of a small neighbourhood",
                    o.jacobian.rank,
                    q.kernel_dim,
                    fmt_vec(&q.eigenvalues),
                    q.margin_rel,
                    w()
                ),
                SecondOrderKind::Indefinite => format!(
                    "[A B] has rank {} = {n} - 1; on the kernel of [A B] (dimension {}) the Hessian of c . f, c = {c} the \
                     covector annihilating its range, is nondegenerate and indefinite (eigenvalues {}, scaled; margin {:.3e}): \
                     by the Morse lemma with parameters the map is open at the equilibrium and covers a neighbourhood of 0",
                    o.jacobian.rank,
                    q.kernel_dim,
                    fmt_vec(&q.eigenvalues),
                    q.margin_rel
                ),
            }
        }
        BrockettDecision::OddOrder(q) => format!(
            "[A B] has rank {} = {n} - 1; along a curve through the equilibrium on which the components of f in the range \
             of [A B] vanish (tangent {} in the kernel, scaled), c . f with c = {} has leading Taylor term of odd order {} \
             (coefficient {:.3e} of the Jacobian scale), so it takes both signs on every small neighbourhood, also on the \
             nearby level sets, and the image of every neighbourhood covers a neighbourhood of 0",
            o.jacobian.rank,
            fmt_vec(&q.direction),
            o.covector.as_deref().map(fmt_vec).unwrap_or_default(),
            q.order,
            q.coefficient_rel
        ),
        BrockettDecision::SearchWitness { rank } => {
            let d = o
                .search
                .as_ref()
                .and_then(|s| s.witness.map(|i| &s.directions[i]));
            format!(
                "[A B] has rank {rank} < {n}, and no proof applies (f is not linear and homogeneous in variables with a \
                 full-rank coefficient, no second-order form on the kernel is definite, and no odd leading order was \
                 found); the local search found no \
                 preimage of eps w for w = {} ({}) in any ball tried (relative miss at least {:.3}), which is evidence that \
                 the condition fails, not a proof: an argument at higher order would decide it",
                d.map(|d| fmt_vec(&d.w)).unwrap_or_default(),
                d.map_or("", |d| d.kind.as_str()),
                d.map_or(f64::NAN, |d| d.min_relative())
            )
        }
        BrockettDecision::SearchCovered { rank, directions } => format!(
            "[A B] has rank {rank} < {n}, and no proof applies; every one of the {directions} directions searched has a \
             preimage in every ball tried, which is evidence that the condition holds, not a proof (directions are \
             sampled): an argument at higher order would decide it"
        ),
        BrockettDecision::SearchUnresolved {
            rank,
            covered,
            directions,
            unresolved,
        } => format!(
            "[A B] has rank {rank} < {n}, and no proof applies; {covered} of {directions} directions were covered and \
             {unresolved} stayed unresolved by the search"
        ),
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
        "decision": o.decision,
        "witness": o.uncovered,
        "covector": o.covector,
        "search_witness": witness.map(|d| d.w.clone()),
        "search_witness_kind": witness.map(|d| d.kind.as_str()),
        "search_witness_min_relative_residual": witness.map(|d| d.min_relative()),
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
    let reason = brockett_reason(o);
    let mut details = vec![para(format!(
        "Decision: {} ({reason}).",
        o.verdict.as_str()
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
            "Rank of [A B] by AD; if deficient, a proof from the structure of f (linear and homogeneous in some variables \
             with a full-rank coefficient, shown symbolically), from the second-order form of f on the kernel of [A B] or \
             from an odd leading order along a curve (corank 1), \
             and as evidence a projected Levenberg-Marquardt search from {} starts on min |f(z) - eps w| over shrinking \
             balls for structural, axis and low-discrepancy directions: {reason}.",
            o.options.starts
        ),
        evidence: brockett_evidence(o),
        correction: match (o.verdict, &o.uncovered) {
            (Verdict::Fails, Some(w)) => Some(format!(
                "Brockett's condition fails: small positive multiples of w = {} are not in the image of small \
                 neighbourhoods of the equilibrium, so no continuous static feedback makes it asymptotically stable.",
                fmt_vec(w)
            )),
            _ => None,
        },
        details,
    }
}
