//! The analysis `tracking.exact` of a model file whose `[tracking]` section gives `exact` gains:
//! the exact linearizing law derived from the model ([`crate::flat::exact`]) simulated from the
//! section's initial errors, its defect and linearization along the reference, or why the
//! system needs a dynamic extension. Every sentence is built from a computed value.

use serde_json::{Value, json};

use super::flat::with_runs;
use crate::flat::FlatError;
use crate::flat::exact::{ExactError, ExactLaw, exact_law_at_reference, exact_tracking_outcome};
use crate::flat::inversion::Prolongation;
use crate::flat::model::{
    CONVERGE_RATIO, LawAtReference, ReferenceOutcome, TrackingOutcome, TrackingRun,
};
use crate::flat::tracking::spectral_abscissa;
use crate::model_file::ModelFile;
use crate::model_file::flat::{FlatSections, ReferenceSpec};
use crate::results::pretty::num;
use crate::results::{Analysis, para};
use crate::system::{Dynamics, System};

/// The law's reference inputs reproduce the model's: `|f_j(x_r, law(x_r)) - f_j(x_r, u_r)|`
/// below this relative to the largest `|f_j(x_r, u_r)|` over the grid, for every state `j`, is
/// a zero defect (Newton stops at a relative residual of 1e-12; 1e-8 leaves room for its
/// conditioning).
const DEFECT_RTOL: f64 = 1e-8;

/// `tracking.exact`, or `None` without `[tracking] exact`.
///
/// # Errors
/// [`crate::Error::Input`] when the gains do not match the outputs' relative degrees (naming
/// the file and key).
pub fn exact_analysis(
    model: &ModelFile,
    sec: &FlatSections,
    p: &Prolongation,
    r: &ReferenceSpec,
    ro: &ReferenceOutcome,
) -> crate::Result<Option<(Analysis, Option<TrackingOutcome>)>> {
    let Some(tr) = &sec.tracking else {
        return Ok(None);
    };
    let Some(gains) = &tr.exact else {
        return Ok(None);
    };
    let sys = &model.system;
    let law = match ExactLaw::new(sys, &sec.flat.outputs, gains) {
        Ok(l) => l,
        Err(FlatError::Exact(e @ (ExactError::GainCount { .. } | ExactError::Gains { .. }))) => {
            return Err(crate::Error::Input(format!(
                "{}: [tracking] exact: {e}",
                model.path
            )));
        }
        Err(e) => return Ok(Some((not_linearizable(&e), None))),
    };
    let o = exact_tracking_outcome(sys, p, r, &law, &tr.initial_errors, ro);
    let at = exact_law_at_reference(sys, p, r, &law, ro);
    let defect = relative_defect(sys, ro, &at);
    let abscissa: Vec<f64> = at
        .iter()
        .filter(|a| a.jacobian.iter().all(|v| v.is_finite()))
        .map(|a| spectral_abscissa(&a.jacobian))
        .collect();
    Ok(Some((summary(&law, gains, &o, defect, &abscissa), Some(o))))
}

/// The largest defect of the law at the reference, per state relative to the largest
/// `|f_j(x_r, u_r)|` over the grid (unit-invariant: each state in its own unit); a state whose
/// derivative vanishes all along the reference is measured absolutely.
fn relative_defect(sys: &System, ro: &ReferenceOutcome, at: &[LawAtReference]) -> f64 {
    let n = sys.n();
    let scale: Vec<f64> = ro
        .states
        .iter()
        .zip(&ro.inputs)
        .fold(vec![0.0; n], |s, (x, u)| {
            let f = sys.eval(x, u);
            s.iter().zip(&f).map(|(a, b)| a.max(b.abs())).collect()
        });
    at.iter()
        .flat_map(|a| a.defect.iter().zip(&scale))
        .map(|(d, s)| if *s > 0.0 { d.abs() / s } else { d.abs() })
        .fold(0.0, f64::max)
}

fn not_linearizable(e: &FlatError) -> Analysis {
    Analysis {
        id: "tracking.exact".into(),
        summary: format!("No exact linearizing law from these outputs: {e}."),
        evidence: json!({"error": e.to_string(), "relative_degrees": Value::Null}),
        details: vec![para(format!(
            "The exact (input-output linearizing) law needs one output per input, a relative degree for each, a decoupling matrix of full rank and relative degrees that sum to the number of states. Here: {e}."
        ))],
    }
}

fn summary(
    law: &ExactLaw,
    gains: &[Vec<f64>],
    o: &TrackingOutcome,
    defect: f64,
    abscissa: &[f64],
) -> Analysis {
    let conv: Vec<bool> = o.runs.iter().map(TrackingRun::converged).collect();
    let n_conv = conv.iter().filter(|c| **c).count();
    let worst = abscissa.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let defect_words = if defect <= DEFECT_RTOL {
        "reproduces the reference inputs"
    } else {
        "does not reproduce the reference inputs"
    };
    let summary = format!(
        "The exact linearizing law derived from the model (relative degrees {:?}) {defect_words} (largest relative defect {}); {n_conv} of {} runs end below {CONVERGE_RATIO} of their initial error; the spectral abscissa of its linearization along the reference is at most {} (over {} grid times where it is defined).",
        law.degrees(),
        num(defect),
        o.runs.len(),
        num(worst),
        abscissa.len()
    );
    let mut details = vec![para(format!(
        "Law: the inputs solve L_f^k h(x, u) = y_r^(k) - sum_j c_j (L_f^j h(x) - y_r^(j)) per output (Newton from the reference inputs, the exact decoupling matrix), so that each output error obeys e^(k) + c_(k-1) e^(k-1) + ... + c_0 e = 0 with the gains {gains:?}. {summary}"
    ))];
    for (k, r) in o.runs.iter().enumerate() {
        details.push(para(format!(
            "Run {k}: scaled error {} at the start, {} at the end{}.",
            num(r.initial_norm),
            num(r.final_norm),
            r.left_at.as_ref().map_or(String::new(), |(t, _)| format!(
                "; it leaves the reference at t = {}",
                num(*t)
            ))
        )));
    }
    Analysis {
        id: "tracking.exact".into(),
        summary,
        evidence: with_runs(
            json!({
                "relative_degrees": law.degrees(),
                "gains": gains,
                "converged": conv,
                "max_relative_defect": defect,
                "max_spectral_abscissa": if worst.is_finite() { json!(worst) } else { Value::Null },
            }),
            o,
        ),
        details,
    }
}
