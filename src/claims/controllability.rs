//! Claims of the generic controllability checks: `accessibility`, `accessibility.equilibrium`
//! (and, through [`crate::controllability`], `linearization.controllable`, `stlc`, `brockett`),
//! built from the typed outcomes of the decisions.

use serde_json::{Value, json};

use crate::controllability::brockett::{self, DirectionKind};
use crate::controllability::stlc::{self, BracketValue};
use crate::controllability::{
    BrockettOutcome, LinearTest, StlcMethod, StlcOutcome, fmt_vec, linear,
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
