//! Sections 5-6 of the paper: the flat parametrization of (15), the deviation Jacobian (11),
//! the law (12)-(14), the reference inputs (16), the Remark's yaw torque and the reference (17).
//!
//! Every printed formula is data in `printed` (expression strings in the model-file language
//! where the generic path takes them) and is compared with what the toolkit derives from the
//! model `crate::models::x4_flyer::translational` (and `planar` for the yaw) by AD, the
//! symbolic engine, root finding and simulation. Sections 5-6 go through the generic flat path
//! of a model file ([`crate::flat::model`], wired in `generic`): the substitution check of
//! (16), the reference analysis of (17), and the tracking simulations.
//!
//! Numbers the paper leaves open, chosen here and stated in every claim's evidence:
//! `p_d = 2 m`, `T_f = 10 s`, gains `k1 = 2 s^-1`, `k2 = 1 s^-2` on both axes (double pole at
//! -1 for the exact linearization), regularization `delta = 0.02 N`, yaw gains `k1 = k2 = 4`,
//! and four initial errors (symmetric, antisymmetric, x only, y with a velocity error).

use nalgebra::DMatrix;
use serde_json::{Value, json};

use crate::config::RunConfig;
use crate::expr::{Expr, Tape};
use crate::flat::compare::{
    CompiledMatrix, ExprMatrix, adjugate, inverse as symbolic_inverse, is_integrator_of,
    latex_matrix, plain_matrix, second_order_error_matrix, solve_affine, symbolic_jacobian,
};
use crate::flat::exact::{ExactLaw, exact_law_at_reference, exact_tracking_outcome};
use crate::flat::flatmap::singular_points;
use crate::flat::reference::{PolynomialReference, RationalPointToPoint, Reference, derivatives};
use crate::flat::roots::Root;
use crate::flat::tracking::{eigenvalues, input_jacobian, spectral_abscissa, wrap_angle};
use crate::models::x4_flyer::tracking::{
    Branch, FlyerFlatMap, RefPoint, ReferenceInputs, lateral_bump_reference, root_options,
};
use crate::models::x4_flyer::{Translational, X4Params, planar, translational};
use crate::results::{
    Analysis, Block, Claim, Figure, Inline, LinePlot, Part, Plot, Series, SeriesStyle, Verdict,
    display, para, text,
};
use crate::rng::Rng;

mod corrected;
mod generic;
mod jacobian;
mod plan;
mod printed;
mod reference_inputs;
mod run;
mod stable;
mod yaw;

use corrected::*;
use jacobian::*;
use plan::*;
use reference_inputs::*;
use run::{Run, unwrap};
use stable::*;
use yaw::*;

use crate::flat::model::{
    LEAVE_FACTOR, LawAtReference, PARAM_TOL, ParametrizationOutcome, ReferenceOutcome,
    SingularTime, TrackingOutcome, TrackingRun, jet_labels, law_at_reference, padded_jet,
    parametrization_outcome, reference_jet, tracking_outcome,
};
use crate::model_file::flat::{Parametrization, ReferenceSpec, TrackingSpec};
use generic::{Flyer, Planar};
use printed::Feedforward;

/// Two singular times (of the hand-derived flat map's `u^r` and of the generic inversion's
/// prolonged Jacobian) are the same root when they differ by less than this fraction of `T_f`:
/// both are located to machine precision by bisection on exact jets, so 1e-6 leaves room only
/// for the conditioning of a multiple root.
const SINGULAR_AGREE_RTOL: f64 = 1e-6;

/// AD results are exact up to rounding: 1e-10 (relative to the entries, which are O(1) to
/// O(|u|) on the sampled box) is ~1e6 ulps, far below any printed-vs-model discrepancy that
/// matters (those are O(1)).
const AD_TOL: f64 = 1e-10;
/// The reference is a solution of a closed loop when the error dynamics vanish at zero error;
/// 1e-9 (m/s^2) is far above the rounding of the evaluation.
const DEFECT_TOL: f64 = 1e-9;
/// Spectral abscissa below which a linearization counts as Hurwitz: strictly negative with a
/// margin above eigenvalue rounding (~1e-12 for these 4x4 matrices).
const HURWITZ_MARGIN: f64 = 1e-8;

/// Largest integration step (s) of the open-loop yaw replay (flat.yaw-reference's third
/// method): T_f / 500, a cap so that the adaptive step samples the torque densely near the
/// singular time; the replay's drift is evidence only, never decided on.
const H_MAX: f64 = 0.02;
const P_D: f64 = 2.0;
const T_F: f64 = 10.0;
/// The gain pair of [`GAIN_SET`] used for the simulations and figures.
const CHOSEN: usize = 1;
const K1: f64 = GAIN_SET[CHOSEN].0;
const K2: f64 = GAIN_SET[CHOSEN].1;
const DELTA: f64 = 0.02;
/// Gains `(k1, k2)` of the Remark's yaw loop.
const YAW: (f64, f64) = (4.0, 4.0);
/// Initial errors `(Dx, Dx', Dy, Dy')` (m, m/s).
const INITIAL_ERRORS: [(&str, [f64; 4]); 4] = [
    ("symmetric (0.1, 0.1)", [0.1, 0.0, 0.1, 0.0]),
    ("antisymmetric (0.1, -0.1)", [0.1, 0.0, -0.1, 0.0]),
    ("x only (0.2, 0)", [0.2, 0.0, 0.0, 0.0]),
    ("y and y' (0, 0.1; 0.05 m/s)", [0.0, 0.0, 0.1, 0.05]),
];
/// `(p_d, T_f)` pairs for the dependence tables.
const PLANS: [(f64, f64); 4] = [(1.0, 5.0), (2.0, 10.0), (5.0, 10.0), (10.0, 20.0)];
/// Gain pairs `(k1, k2)` for the dependence tables.
const GAIN_SET: [(f64, f64); 4] = [(1.0, 0.25), (2.0, 1.0), (4.0, 4.0), (0.5, 2.0)];
/// Regularizations for the dependence table (N).
const DELTAS: [f64; 4] = [0.005, 0.02, 0.08, 0.3];

/// Finite number or null (evidence must hold finite numbers only).
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn mat_json(m: &DMatrix<f64>) -> Value {
    Value::Array(
        (0..m.nrows())
            .map(|i| Value::Array((0..m.ncols()).map(|j| num(m[(i, j)])).collect()))
            .collect(),
    )
}

fn arr2(a: [[f64; 2]; 2]) -> DMatrix<f64> {
    DMatrix::from_row_slice(2, 2, &[a[0][0], a[0][1], a[1][0], a[1][1]])
}

fn fmt(x: f64) -> String {
    if x == 0.0 || (1e-3..1e4).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

fn row(cells: Vec<String>) -> Vec<Vec<Inline>> {
    cells.into_iter().map(|c| vec![text(c)]).collect()
}

fn claim(id: &str, source: &str, statement: &str) -> Claim {
    Claim {
        id: id.into(),
        source: source.into(),
        statement: statement.into(),
        verdict: Verdict::Inconclusive,
        method: String::new(),
        evidence: json!({}),
        correction: None,
        details: Vec::new(),
    }
}

/// The model's deviation matrix `M` with `m (Dx'', Dy'') = M (Du, Dpsi)` at `(u, psi)`, by AD.
fn model_matrix(p: &X4Params, u: f64, psi: f64) -> DMatrix<f64> {
    let j = input_jacobian(&Translational(*p), &[0.0; 4], &[u, psi]);
    DMatrix::from_fn(2, 2, |i, k| p.mass_kg * j[(2 * i + 1, k)])
}

/// Sampled `(u, psi)`: a grid (including u = 0) plus seeded random points.
fn input_samples(cfg: &RunConfig) -> Vec<(f64, f64)> {
    let mut s = Vec::new();
    for i in 0..=12 {
        for k in 0..=24 {
            s.push((
                -3.0 + 0.5 * i as f64,
                -std::f64::consts::PI + std::f64::consts::PI * k as f64 / 12.0,
            ));
        }
    }
    let mut rng = Rng::new(cfg.seed, 0x0f1a);
    for _ in 0..cfg.pick(cfg.samples.min(20_000), 500) {
        s.push((
            rng.range(-5.0, 5.0),
            rng.range(-std::f64::consts::PI, std::f64::consts::PI),
        ));
    }
    s
}

/// The eight claims of Secs. 5-6, the `tracking.corrected` analysis and the figures.
pub fn part(cfg: &RunConfig) -> crate::Result<Part> {
    let p = X4Params::default();
    let samples = input_samples(cfg);
    let r17 = RationalPointToPoint {
        target: vec![P_D, P_D],
        t_final_s: T_F,
    };
    let g = Flyer::new(&p, cfg.seed)?;
    let grid = cfg.pick(400, 200);
    let spec17 = g.reference_17(P_D, T_F)?;
    let o17 = g.reference(&spec17, grid, cfg.seed)?;
    let plans = plans(&g, grid, cfg.seed)?;
    let bump_h = best_bump(&g, grid, cfg.seed)?;
    let bump = lateral_bump_reference(P_D, T_F, bump_h.0)?;
    let model_map = model_flat_map(&p);
    let sing17 = singular_points(&model_map, &r17, &root_options())?;
    let sing_printed = g.printed_u_roots(&spec17)?;

    let mut part = Part::default();
    part.claims.push(jacobian_claim(&p, &samples));
    part.claims.push(invertible_claim(&p, &samples));
    part.claims.push(inverse_claim(&p, &samples));
    part.claims
        .push(reference_inputs_claim(&g, &spec17, &o17, cfg)?);
    let l17 = Laws {
        g: &g,
        spec: &spec17,
        out: &o17,
        mass: p.mass_kg,
    };
    let spec_bump = Flyer::polynomial_reference(&bump);
    let o_bump = g.reference(&spec_bump, grid, cfg.seed)?;
    let lbump = Laws {
        g: &g,
        spec: &spec_bump,
        out: &o_bump,
        mass: p.mass_kg,
    };
    let (stable, runs17) = tracking_stable_claim(&l17, &plans)?;
    part.claims.push(stable);
    let planar = Planar::new(&p, cfg.seed)?;
    let yaw_refs = YawRefs {
        r17: &r17,
        sing17: &sing17,
        bump: &bump,
        spec17: &spec17,
        planar17: planar.reference(&spec17, grid, cfg.seed)?,
        planar_bump: planar.reference(&spec_bump, grid, cfg.seed)?,
        planar: &planar,
    };
    part.claims.push(yaw_claim(&p, &yaw_refs, cfg)?);
    part.claims.push(boundary_claim(&o17, &plans)?);
    let reg = Regular {
        o17: &o17,
        hand: &sing17,
        printed: &sing_printed,
    };
    part.claims
        .push(regular_claim(&g, &reg, &plans, &bump, cfg)?);
    let setup = Setup {
        p,
        r17: &r17,
        sing_printed: &sing_printed,
        bump: &bump,
        claim16: g.parametrization_16(1.0)?,
        bump_h,
        l17: &l17,
        lbump: &lbump,
        yaw: &yaw_refs,
    };
    let (analysis, figures) = corrected_analysis(&setup, &runs17)?;
    part.analyses.push(analysis);
    part.figures.extend(figures);
    Ok(part)
}

// ----- the model as expressions -------------------------------------------------------------

/// Model (15) over symbols: states `(x, x', y, y')` = `Var(0..4)`, inputs `(u, psi)` =
/// `Var(4)`, `Var(5)`.
fn model15_expr(p: &X4Params) -> Vec<Expr> {
    let v = Expr::vars(0, 6);
    translational(p, &v[..4], &v[4..])
}

fn names15(latex: bool) -> Vec<String> {
    let n: [&str; 6] = if latex {
        ["x", r"\dot x", "y", r"\dot y", "u^r", r"\psi^r"]
    } else {
        ["x", "x'", "y", "y'", "u", "psi"]
    };
    n.iter().map(|s| s.to_string()).collect()
}

/// The model's `M` of `m (Dx'', Dy'') = M (Du, Dpsi)`, by the symbolic engine: the Jacobian of
/// `(x'', y'')` of (15) in `(u, psi)` for unit mass (`m` times the Jacobian at mass `m`; the
/// claims compare it with the AD matrix at the model's own mass, so a model where `M` depends on
/// `m` would show up there).
fn symbolic_m() -> ExprMatrix {
    let unit = X4Params {
        mass_kg: 1.0,
        ..X4Params::default()
    };
    symbolic_jacobian(&model15_expr(&unit), &[1, 3], &[4, 5])
}

/// The variables `(x, x', y, y', u, psi)` at which the symbolic matrices are evaluated.
fn at_inputs(u: f64, psi: f64) -> [f64; 6] {
    [0.0, 0.0, 0.0, 0.0, u, psi]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn figure_refs(blocks: &[Block]) -> Vec<String> {
        blocks
            .iter()
            .filter_map(|b| match b {
                Block::Figure(n) => Some(n.clone()),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn part_runs_quick_and_is_complete() {
        let cfg = RunConfig {
            quick: true,
            samples: 200,
            ..Default::default()
        };
        let part = part(&cfg).expect("part");
        let ids: Vec<&str> = part.claims.iter().map(|c| c.id.as_str()).collect();
        assert_eq!(
            ids,
            [
                "flat.jacobian",
                "flat.invertible",
                "flat.inverse",
                "flat.reference-inputs",
                "flat.tracking-stable",
                "flat.yaw-reference",
                "plan.boundary",
                "plan.regular",
            ]
        );
        assert_eq!(part.analyses[0].id, "tracking.corrected");
        let s = serde_json::to_string(&part.claims).expect("json");
        let again = serde_json::to_string(&super::part(&cfg).expect("part").claims).expect("json");
        assert_eq!(s, again, "results must be deterministic");
        assert!(!s.contains("NaN") && !s.contains("inf"));
        let names: Vec<&str> = part.figures.iter().map(|f| f.name.as_str()).collect();
        for c in &part.claims {
            assert!(!c.method.is_empty(), "{}: no method", c.id);
            assert_eq!(
                c.verdict == Verdict::Fails,
                c.correction.is_some(),
                "{}: a failed claim carries its computed correction, others none",
                c.id
            );
        }
        let refs = part.claims.iter().flat_map(|c| figure_refs(&c.details));
        for r in refs.chain(figure_refs(&part.analyses[0].details)) {
            assert!(
                names.contains(&r.as_str()),
                "figure {r} referenced but not made"
            );
        }
        for f in &part.figures {
            let panels = match &f.plot {
                Plot::Lines(l) => vec![l.clone()],
                Plot::Panels(v) => v.clone(),
                _ => vec![],
            };
            for l in panels {
                for s in &l.series {
                    assert!(!s.points.is_empty(), "{} {}: empty", f.name, s.label);
                    assert!(
                        s.points.iter().all(|p| p.0.is_finite() && p.1.is_finite()),
                        "{} {}",
                        f.name,
                        s.label
                    );
                }
            }
        }
    }

    /// The printed formulas as data mean what the paper prints: (16) at a jet is
    /// (+-sqrt(x'^2 + y'^2), arctan(x'/y')) and uses first derivatives only; (17) is
    /// p_d t^2 / (t^2 + (T_f - t)^2); the printed law at zero error is (16) itself, and one
    /// unit of position error on x moves u by -k2 cos(psi^r) (from (12) and (14), by hand).
    #[test]
    fn printed_data_parses_to_the_printed_formulas() {
        let g = Flyer::new(&X4Params::default(), 0).expect("flyer");
        let (xd, yd) = (0.3, -0.7);
        let mut jet = vec![0.0; 2 * (crate::model_file::flat::MAX_DERIVATIVE + 1)];
        jet[2] = xd;
        jet[3] = yd;
        for s in [1.0, -1.0] {
            let c = g.parametrization_16(s).expect("(16)");
            assert_eq!(c.order, 1);
            let u = Tape::compile(&c.inputs).eval::<f64>(&jet);
            assert!((u[0] - s * (xd * xd + yd * yd).sqrt()).abs() < 1e-15);
            assert!((u[1] - (xd / yd).atan()).abs() < 1e-15);
        }
        let r = g.reference_17(2.0, 10.0).expect("(17)");
        let t = 3.0_f64;
        let want = 2.0 * t * t / (t * t + (10.0 - t).powi(2));
        assert!((r.outputs[0].eval(&[t]) - want).abs() < 1e-15);
        let law = g
            .printed_law(Feedforward::Printed16, (2.0, 1.0, 0.0), &[[0.0; 4]])
            .expect("law");
        let scope = g.law_scope();
        let mut vars = vec![0.0; scope.len()];
        let at = |n: &str| scope.iter().position(|s| s == n).expect("name");
        // zero error: the states are the reference's (x = X_r = 0, x' = X_r', ...)
        for (a, b, v) in [("X_r_d1", "x1", xd), ("Y_r_d1", "y1", yd)] {
            vars[at(a)] = v;
            vars[at(b)] = v;
        }
        let tape = Tape::compile(&law.law);
        let u0 = tape.eval::<f64>(&vars);
        assert!((u0[0] - (xd * xd + yd * yd).sqrt()).abs() < 1e-15);
        assert!((u0[1] - (xd / yd).atan()).abs() < 1e-15);
        vars[at("x")] = 1.0;
        let u1 = tape.eval::<f64>(&vars);
        assert!((u1[0] - u0[0] + (xd / yd).atan().cos()).abs() < 1e-14);
    }

    #[test]
    fn quick_and_full_verdicts_agree() {
        let t = std::time::Instant::now();
        let cfg = RunConfig::default();
        let part = part(&cfg).expect("part");
        eprintln!("full part: {:?}, {} claims", t.elapsed(), part.claims.len());
        let quick = super::part(&RunConfig {
            quick: true,
            ..Default::default()
        })
        .expect("quick part");
        for (a, b) in part.claims.iter().zip(&quick.claims) {
            eprintln!("{}: full {:?}, quick {:?}", a.id, a.verdict, b.verdict);
            assert_eq!(
                a.verdict, b.verdict,
                "{}: --quick must not change the verdict",
                a.id
            );
        }
    }
}
