//! The generic accessibility checks of `verify --model`: `accessibility` and
//! `accessibility.equilibrium`.

use serde_json::json;

use super::rank::{RANK_TOL, rank_at};
use super::sampled::{AccessibilityOptions, sampled_accessibility};
use super::{BracketSet, hall_basis};
use crate::config::RunConfig;
use crate::results::{Claim, Verdict, para};
use crate::system::{NotAffine, System};

/// Default highest bracket degree for model files: deep enough for the textbook systems
/// (the nonholonomic integrator needs 2, the paper's system 3, chained forms of n states n-1),
/// bounded so that the Hall basis stays small (`max_words`).
pub fn default_max_degree(n: usize) -> usize {
    (n + 1).clamp(4, 7)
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

fn statement(id: &str) -> &'static str {
    match id {
        "accessibility" => {
            "The Lie algebra rank condition (full rank n of the accessibility distribution) holds at every sampled state."
        }
        _ => "The accessibility distribution has full rank n at the equilibrium.",
    }
}

/// `accessibility` and `accessibility.equilibrium` for a model.
pub fn accessibility_claims(sys: &System, cfg: &RunConfig) -> Vec<Claim> {
    let ca = match sys.control_affine() {
        Ok(ca) => ca,
        Err(e) => {
            return vec![
                not_affine_claim("accessibility", &e),
                not_affine_claim("accessibility.equilibrium", &e),
            ];
        }
    };
    let n = sys.n();
    let gens = ca.generators();
    let max_degree = default_max_degree(n);
    let opts = AccessibilityOptions {
        max_degree,
        samples: cfg.samples,
        seed: cfg.seed,
        ..Default::default()
    };
    let r = sampled_accessibility(&gens, &sys.sample_low, &sys.sample_high, &opts);
    let verdict = if r.samples > 0 && r.full_rank_count == r.samples {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let sampled = Claim {
        id: "accessibility".into(),
        source: "model file".into(),
        statement: statement("accessibility").into(),
        verdict,
        method: format!(
            "Brackets of a P. Hall basis over f0..f{} derived symbolically, added by degree up to {} (reached degree {}, {} words); rank at {} low-discrepancy states of the sampling box on unit-normalised bracket columns, threshold {:e}; {} states decided by {} spanning brackets, the rest by a full SVD.",
            gens.len() - 1,
            max_degree,
            r.degree_generated,
            r.words_generated,
            r.samples,
            RANK_TOL,
            r.fast_path,
            r.spanning.len()
        ),
        evidence: json!({
            "samples": r.samples, "min_rank": r.min_rank, "full_rank_fraction": r.full_rank_fraction(),
            "max_depth": r.max_degree_needed, "degree_generated": r.degree_generated,
            "min_sigma_min": r.min_sigma_min, "argmin_state": r.argmin_state,
            "spanning_brackets": r.spanning.iter().map(|w| w.to_string()).collect::<Vec<_>>(),
            "deficient_state": r.deficient_state, "rank_tolerance": RANK_TOL,
            "box_low": sys.sample_low, "box_high": sys.sample_high,
        }),
        correction: None,
        details: vec![para(format!(
            "Full rank at {} of {} sampled states; smallest normalised sigma_min {:.3e}.",
            r.full_rank_count, r.samples, r.min_sigma_min
        ))],
    };
    // at the equilibrium: degree by degree
    let mut degree = 1;
    let mut set = BracketSet::new(&gens, &hall_basis(gens.len(), 1));
    let mut pr = rank_at(&set, &sys.x_eq);
    while pr.rank < n && degree < max_degree {
        degree += 1;
        let mut words = hall_basis(gens.len(), degree);
        words.truncate(opts.max_words);
        set = BracketSet::new(&gens, &words);
        pr = rank_at(&set, &sys.x_eq);
    }
    let used: Vec<String> = pr
        .spanning
        .iter()
        .map(|&j| set.words[j].to_string())
        .collect();
    let eq = Claim {
        id: "accessibility.equilibrium".into(),
        source: "model file".into(),
        statement: statement("accessibility.equilibrium").into(),
        verdict: if pr.rank == n {
            Verdict::Holds
        } else {
            Verdict::Fails
        },
        method: format!(
            "Rank of the P. Hall brackets up to degree {degree} at x_e (drift about u_e), on unit-normalised columns, threshold {RANK_TOL:e}."
        ),
        evidence: json!({
            "rank": pr.rank, "n": n, "sigma_min": pr.sigma_min, "largest_rejected_sigma": pr.largest_rejected,
            "brackets": used, "degree": degree, "x_e": sys.x_eq, "u_e": sys.u_eq,
        }),
        correction: None,
        details: vec![],
    };
    vec![sampled, eq]
}
