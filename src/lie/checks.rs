//! The generic accessibility decisions of `verify --model`: `accessibility` (every sampled
//! state) and `accessibility.equilibrium` (at `x_e`). They return typed outcomes; the claims and
//! their wording are built in [`crate::claims::controllability`].
//!
//! `fails` is returned only with the closure proof of [`super::closure`]: the Lie algebra grown by
//! generations is closed at generic points and its rank is below `n`. A degree or word bound
//! reached, a deficient state after deepening, or a non-finite bracket gives `inconclusive`.

use super::closure::{ClosureStatus, PointAccess, PointRanker, default_max_degree};
use super::sampled::{AccessibilityOptions, AccessibilityReport, sampled_accessibility};
use crate::config::RunConfig;
use crate::results::{Claim, Verdict};
use crate::system::{NotAffine, System};

/// Default highest bracket degree for model files ([`default_max_degree`], or `--max-degree`).
pub fn max_degree_for(n: usize, cfg: &RunConfig) -> usize {
    cfg.max_degree.unwrap_or_else(|| default_max_degree(n))
}

/// Why an accessibility verdict is what it is.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case", tag = "kind")]
pub enum AccessDecision {
    /// Full rank at every state tested.
    FullRank,
    /// The Lie algebra is closed at generic points with generic rank below `n`: a proof.
    Closed { generic_rank: usize },
    /// Rank below `n` somewhere, with the bound that stopped the search.
    Bound {
        rank: usize,
        max_degree: usize,
        budget_hit: bool,
        states: usize,
    },
    /// A bracket value was not finite (at `states` states, the first at `state`).
    NonFinite {
        word: String,
        state: Vec<f64>,
        states: usize,
    },
}

/// The `accessibility` outcome.
#[derive(Clone, Debug)]
pub struct SampledOutcome {
    pub verdict: Verdict,
    pub decision: AccessDecision,
    pub report: AccessibilityReport,
    pub max_degree: usize,
}

/// The `accessibility.equilibrium` outcome.
#[derive(Clone, Debug)]
pub struct EquilibriumOutcome {
    pub verdict: Verdict,
    pub decision: AccessDecision,
    pub point: PointAccess,
    pub generic_rank: usize,
    pub closure_status: ClosureStatus,
    pub max_degree: usize,
}

/// Both accessibility outcomes, or the reason they could not be computed.
#[derive(Clone, Debug)]
pub enum AccessibilityOutcomes {
    NotAffine(NotAffine),
    Decided(Box<(SampledOutcome, EquilibriumOutcome)>),
}

/// Verdict of the sampled check from its report.
fn sampled_decision(
    r: &AccessibilityReport,
    n: usize,
    max_degree: usize,
) -> (Verdict, AccessDecision) {
    let c = &r.closure;
    if c.status == ClosureStatus::Closed && c.generic_rank < n {
        return (
            Verdict::Fails,
            AccessDecision::Closed {
                generic_rank: c.generic_rank,
            },
        );
    }
    if r.nonfinite > 0 || c.status == ClosureStatus::NonFinite {
        let (word, state) = c.nonfinite_probes.first().cloned().unwrap_or_default();
        return (
            Verdict::Inconclusive,
            AccessDecision::NonFinite {
                word: r.nonfinite_word.clone().unwrap_or(word),
                state: r.nonfinite_state.clone().unwrap_or(state),
                states: r.nonfinite,
            },
        );
    }
    if r.samples > 0 && r.full_rank_count == r.samples {
        return (Verdict::Holds, AccessDecision::FullRank);
    }
    (
        Verdict::Inconclusive,
        AccessDecision::Bound {
            rank: if r.samples == 0 {
                c.generic_rank
            } else {
                r.min_rank
            },
            max_degree,
            budget_hit: r.budget_hit,
            states: r.deficient,
        },
    )
}

/// Verdict at the equilibrium from the deepened rank there and the generic closure.
pub fn equilibrium_decision(
    p: &PointAccess,
    status: ClosureStatus,
    generic_rank: usize,
    n: usize,
    max_degree: usize,
    x_e: &[f64],
) -> (Verdict, AccessDecision) {
    if let Some(w) = &p.nonfinite {
        return (
            Verdict::Inconclusive,
            AccessDecision::NonFinite {
                word: w.clone(),
                state: x_e.to_vec(),
                states: 1,
            },
        );
    }
    if p.rank == n {
        return (Verdict::Holds, AccessDecision::FullRank);
    }
    if status == ClosureStatus::Closed && generic_rank < n {
        return (Verdict::Fails, AccessDecision::Closed { generic_rank });
    }
    (
        Verdict::Inconclusive,
        AccessDecision::Bound {
            rank: p.rank,
            max_degree,
            budget_hit: p.budget_hit,
            states: 1,
        },
    )
}

/// Decide `accessibility` and `accessibility.equilibrium` for a model.
pub fn accessibility_outcomes(sys: &System, cfg: &RunConfig) -> AccessibilityOutcomes {
    let ca = match sys.control_affine() {
        Ok(ca) => ca,
        Err(e) => return AccessibilityOutcomes::NotAffine(e),
    };
    let n = sys.n();
    let gens = ca.generators();
    let max_degree = max_degree_for(n, cfg);
    let opts = AccessibilityOptions {
        max_degree,
        samples: cfg.samples,
        seed: cfg.seed,
        ..Default::default()
    };
    let r = sampled_accessibility(&gens, &sys.sample_low, &sys.sample_high, &opts);
    let (verdict, decision) = sampled_decision(&r, n, max_degree);
    let mut ranker = PointRanker::new(&gens, r.closure.clone(), opts.max_words);
    let p = ranker.rank_at_deepened(&sys.x_eq);
    let (ev, ed) = equilibrium_decision(
        &p,
        r.closure.status,
        r.closure.generic_rank,
        n,
        max_degree,
        &sys.x_eq,
    );
    let eq = EquilibriumOutcome {
        verdict: ev,
        decision: ed,
        point: p,
        generic_rank: r.closure.generic_rank,
        closure_status: r.closure.status,
        max_degree,
    };
    let sampled = SampledOutcome {
        verdict,
        decision,
        report: r,
        max_degree,
    };
    AccessibilityOutcomes::Decided(Box::new((sampled, eq)))
}

/// `accessibility` and `accessibility.equilibrium` for a model, as claims.
pub fn accessibility_claims(sys: &System, cfg: &RunConfig) -> Vec<Claim> {
    crate::claims::controllability::accessibility_claims(sys, &accessibility_outcomes(sys, cfg))
}
