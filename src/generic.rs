//! `verify --model FILE`: the generic checks of `spec/results-format.md` on any system.

use crate::config::RunConfig;
use crate::model_file::ModelFile;
use crate::results::{Part, RunResults, Tool};

/// Run every generic check on a loaded model file.
pub fn verify_model(model: &ModelFile, cfg: &RunConfig) -> crate::Result<RunResults> {
    let sys = &model.system;
    crate::controllability::check_equilibrium(sys, &sys.x_eq, &sys.u_eq)?;
    let mut part = Part::default();
    part.claims
        .extend(crate::lie::checks::accessibility_claims(sys, cfg));
    part.claims
        .extend(crate::controllability::generic_checks(sys, cfg)?);
    part.claims
        .extend(crate::lyapunov::model::roa_claim_for_model(model, cfg)?);
    part.extend(crate::claims::flat::flat_part(model, cfg)?);
    Ok(RunResults {
        schema: 1,
        tool: Tool::default(),
        subject: sys.name.clone(),
        seed: cfg.seed,
        quick: cfg.quick,
        claims: part.claims,
        analyses: part.analyses,
        figures: part.figures,
        command: String::new(),
        description: sys.description.clone(),
    })
}
