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
use crate::flat::flatmap::singular_points;
use crate::flat::reference::{PolynomialReference, RationalPointToPoint, Reference, derivatives};
use crate::flat::roots::Root;
use crate::flat::tracking::{eigenvalues, input_jacobian, spectral_abscissa, wrap_angle};
use crate::models::x4_flyer::tracking::{
    Branch, FlyerFlatMap, Gains, Law, PrintedFlatMap, RefPoint, ReferenceInputs, Run, Tracker,
    YawGains, lateral_bump_reference, root_options, simulate_tracker,
};
use crate::models::x4_flyer::{Translational, X4Params, planar, translational};
use crate::results::{
    Analysis, Block, Claim, Figure, Inline, LinePlot, Part, Plot, Series, SeriesStyle, Verdict,
    display, para, text,
};
use crate::rng::Rng;

mod generic;
mod printed;

use crate::flat::model::{
    LEAVE_FACTOR, LawAtReference, PARAM_TOL, ParametrizationOutcome, ReferenceOutcome,
    SingularTime, TrackingOutcome, TrackingRun, jet_labels, law_at_reference, padded_jet,
    parametrization_outcome, reference_jet, tracking_outcome,
};
use crate::model_file::flat::{Parametrization, ReferenceSpec, TrackingSpec};
use crate::models::x4_flyer::tracking::unwrap;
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

/// Largest integration step (s): T_f / 500, well below the width (~2 delta / |u^r'|, about
/// 0.3 s at delta = 0.02 N) of the window around a singular time where the regularized law
/// changes fast, so that the adaptive step cannot jump over it.
const H_MAX: f64 = 0.02;
const P_D: f64 = 2.0;
const T_F: f64 = 10.0;
/// The gain pair of [`GAIN_SET`] used for the simulations and figures.
const CHOSEN: usize = 1;
const K1: f64 = GAIN_SET[CHOSEN].0;
const K2: f64 = GAIN_SET[CHOSEN].1;
const DELTA: f64 = 0.02;
const YAW: YawGains = YawGains { k1: 4.0, k2: 4.0 };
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
    let sing_printed = singular_points(&PrintedFlatMap { sign: 1.0 }, &r17, &root_options())?;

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
        sing: &sing17,
        sing_printed: &sing_printed,
        bump: &bump,
        claim16: g.parametrization_16(1.0)?,
        bump_h,
        l17: &l17,
        lbump: &lbump,
        yaw: &yaw_refs,
    };
    let (analysis, figures) = corrected_analysis(&setup, &runs17, cfg)?;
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

// ----- flat.jacobian ------------------------------------------------------------------------

/// Largest entrywise differences over the samples: printed (11) vs AD, printed vs AD with rows
/// swapped, symbolic vs AD; and the largest AD entry.
struct JacobianDiffs {
    printed: f64,
    printed_rows_swapped: f64,
    symbolic: f64,
    scale: f64,
}

fn jacobian_diffs(p: &X4Params, samples: &[(f64, f64)], sym: &CompiledMatrix) -> JacobianDiffs {
    let swap = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]);
    let mut d = JacobianDiffs {
        printed: 0.0,
        printed_rows_swapped: 0.0,
        symbolic: 0.0,
        scale: 0.0,
    };
    for &(u, psi) in samples {
        let jm = model_matrix(p, u, psi);
        let pm = arr2(printed::jacobian_11(u, psi));
        d.printed = d.printed.max((&pm - &jm).amax());
        d.printed_rows_swapped = d.printed_rows_swapped.max((&pm - &swap * &jm).amax());
        d.symbolic = d.symbolic.max((sym.eval(&at_inputs(u, psi)) - &jm).amax());
        d.scale = d.scale.max(jm.amax());
    }
    d
}

fn jacobian_claim(p: &X4Params, samples: &[(f64, f64)]) -> Claim {
    let mut c = claim(
        "flat.jacobian",
        "Sec. 5, (11)",
        "Near the reference, the deviations obey m (Delta x'', Delta y'') = M (Delta u, Delta psi) with M the 2x2 matrix printed in (11).",
    );
    let sym = symbolic_m();
    let d = jacobian_diffs(p, samples, &CompiledMatrix::new(&sym));
    let tol = AD_TOL * d.scale.max(1.0);
    c.verdict = if d.printed <= tol {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "Jacobian of m*(x'', y'') of model (15) in (u, psi) by forward AD at {} sampled (u, psi) (a 13x25 grid over u in [-3, 3] N, psi in [-pi, pi], plus seeded uniform points in [-5, 5] x [-pi, pi]), compared entrywise with the matrix printed in (11); tolerance {tol:.1e}. Second method: the symbolic engine's Jacobian of the same model, evaluated at the same samples.",
        samples.len()
    );
    c.evidence = json!({
        "samples": samples.len(),
        "max_abs_diff": num(d.printed),
        "max_abs_diff_rows_swapped": num(d.printed_rows_swapped),
        "max_abs_symbolic_minus_ad": num(d.symbolic),
        "tolerance": tol,
        "model_matrix_at_u1_psi0.3": mat_json(&model_matrix(p, 1.0, 0.3)),
        "printed_matrix_at_u1_psi0.3": mat_json(&arr2(printed::jacobian_11(1.0, 0.3))),
        "model_matrix_symbolic": plain_matrix(&sym, &names15(false)),
    });
    if c.verdict == Verdict::Fails && d.symbolic <= tol {
        c.correction = Some(format!(
            "From model (15) (symbolic engine, equal to the AD matrix to {}): M = {}{}.",
            crate::results::pretty::num(d.symbolic),
            plain_matrix(&sym, &names15(false)),
            if d.printed_rows_swapped <= tol {
                format!(
                    ", the printed matrix with its rows swapped (they agree to {})",
                    crate::results::pretty::num(d.printed_rows_swapped)
                )
            } else {
                String::new()
            }
        ));
    }
    c.details = vec![
        para("The model (15) gives, by the symbolic engine (checked against AD):"),
        display(format!(
            r"m\begin{{pmatrix}} \ddot{{\Delta x}} \\ \ddot{{\Delta y}} \end{{pmatrix}} = {}\begin{{pmatrix}} \Delta u \\ \Delta\psi \end{{pmatrix}}",
            latex_matrix(&sym, &names15(true))
        )),
        para(format!(
            "Largest entrywise difference from the printed (11) over the samples: {}; with the model's rows swapped: {}; symbolic against AD: {}.",
            fmt(d.printed),
            fmt(d.printed_rows_swapped),
            fmt(d.symbolic)
        )),
    ];
    c
}

// ----- flat.invertible ----------------------------------------------------------------------

/// Per matrix (printed, model): samples where "singular" (sigma_min <= AD_TOL sigma_max)
/// disagrees with u = 0; the largest |det - u| (printed) and |det + u| (model); the smallest
/// sigma_min / min(|u|, 1) over u != 0; the number of samples with u = 0.
struct Invertibility {
    bad_printed: usize,
    bad_model: usize,
    det_printed_minus_u: f64,
    det_model_plus_u: f64,
    min_ratio: f64,
    zero_u: usize,
}

fn invertibility(p: &X4Params, samples: &[(f64, f64)]) -> Invertibility {
    let mut r = Invertibility {
        bad_printed: 0,
        bad_model: 0,
        det_printed_minus_u: 0.0,
        det_model_plus_u: 0.0,
        min_ratio: f64::INFINITY,
        zero_u: 0,
    };
    for &(u, psi) in samples {
        let pm = arr2(printed::jacobian_11(u, psi));
        let jm = model_matrix(p, u, psi);
        r.det_printed_minus_u = r.det_printed_minus_u.max((pm.determinant() - u).abs());
        r.det_model_plus_u = r.det_model_plus_u.max((jm.determinant() + u).abs());
        let u_zero = u.abs() <= 0.0;
        r.zero_u += usize::from(u_zero);
        for (m, printed) in [(&pm, true), (&jm, false)] {
            let sv = m.singular_values();
            if (sv.min() <= AD_TOL * sv.max()) != u_zero {
                if printed {
                    r.bad_printed += 1;
                } else {
                    r.bad_model += 1;
                }
            }
            if !u_zero {
                r.min_ratio = r.min_ratio.min(sv.min() / u.abs().min(1.0));
            }
        }
    }
    r
}

fn invertible_claim(p: &X4Params, samples: &[(f64, f64)]) -> Claim {
    let mut c = claim(
        "flat.invertible",
        "Sec. 5",
        "The matrix in (11) is invertible if and only if u^r != 0.",
    );
    let r = invertibility(p, samples);
    let coincide = r.bad_printed == 0 && r.bad_model == 0 && r.zero_u > 0;
    c.verdict = if coincide {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "Singular values of the printed matrix (11) and of the model's AD matrix at {} sampled (u, psi), {} of them with u = 0; singular means sigma_min <= {AD_TOL:.0e} sigma_max. The claim holds when singularity coincides with u = 0 at every sample, for both matrices.",
        samples.len(),
        r.zero_u
    );
    c.evidence = json!({
        "samples": samples.len(),
        "samples_with_u_zero": r.zero_u,
        "mismatches_printed": r.bad_printed,
        "mismatches_model": r.bad_model,
        "max_abs_det_printed_minus_u": num(r.det_printed_minus_u),
        "max_abs_det_model_plus_u": num(r.det_model_plus_u),
        "min_sigma_min_over_min_abs_u_1": num(r.min_ratio),
    });
    c.details = vec![para(format!(
        "Largest |det - u| of the printed matrix: {}; largest |det + u| of the model's: {}; smallest sigma_min / min(|u|, 1) over the samples with u != 0: {}. Samples where singularity and u = 0 disagree: {} (printed), {} (model){}.",
        fmt(r.det_printed_minus_u),
        fmt(r.det_model_plus_u),
        fmt(r.min_ratio),
        r.bad_printed,
        r.bad_model,
        if coincide {
            ": both matrices are singular exactly at the sampled u = 0"
        } else {
            ""
        }
    ))];
    c
}

// ----- flat.inverse -------------------------------------------------------------------------

/// The products that decide (12)-(13), over the samples with |u| >= 1e-3.
struct InverseProducts {
    n: usize,
    /// `|(12)(11) - I|`: is (12) the inverse of the printed (11)?
    printed_inverse: f64,
    /// `|(12) - m M^-1|` with the numeric inverse of the AD matrix.
    vs_model_inverse: f64,
    /// `|(1/m) M (12) - I|`: does (12) give (13) on the model?
    to_13: f64,
    /// `|(1/m) (11)(12) - I|`.
    to_13_printed: f64,
    /// `|(1/m) M L* - I|` with `L* = m M_sym^-1` from the symbolic engine and `M` by AD.
    corrected: f64,
    /// `M (12)` at the first sample, and its largest variation over the samples.
    product: DMatrix<f64>,
    product_variation: f64,
}

fn inverse_products(
    p: &X4Params,
    samples: &[(f64, f64)],
    corrected: &CompiledMatrix,
) -> InverseProducts {
    let m = p.mass_kg;
    let id = DMatrix::<f64>::identity(2, 2);
    let mut r = InverseProducts {
        n: 0,
        printed_inverse: 0.0,
        vs_model_inverse: 0.0,
        to_13: 0.0,
        to_13_printed: 0.0,
        corrected: 0.0,
        product: DMatrix::zeros(2, 2),
        product_variation: 0.0,
    };
    for &(u, psi) in samples.iter().filter(|s| s.0.abs() >= 1e-3) {
        let l = arr2(printed::law_12(1.0 / u, psi));
        let pm = arr2(printed::jacobian_11(u, psi));
        let jm = model_matrix(p, u, psi);
        let jinv = jm
            .clone()
            .try_inverse()
            .unwrap_or_else(|| DMatrix::from_element(2, 2, f64::NAN));
        r.printed_inverse = r.printed_inverse.max((&l * &pm - &id).amax());
        r.vs_model_inverse = r.vs_model_inverse.max((&l - &jinv * m).amax());
        let prod = &jm * &l;
        r.to_13 = r.to_13.max((&prod / m - &id).amax());
        r.to_13_printed = r.to_13_printed.max((&pm * &l / m - &id).amax());
        let lc = corrected.eval(&at_inputs(u, psi)) * m;
        r.corrected = r.corrected.max((&jm * lc / m - &id).amax());
        if r.n == 0 {
            r.product = prod;
        } else {
            r.product_variation = r.product_variation.max((&prod - &r.product).amax());
        }
        r.n += 1;
    }
    r
}

fn inverse_claim(p: &X4Params, samples: &[(f64, f64)]) -> Claim {
    let mut c = claim(
        "flat.inverse",
        "Sec. 5, (12)-(13)",
        "Feedback (12) turns the deviation dynamics into Delta x'' = nu_x, Delta y'' = nu_y (13).",
    );
    let sym = symbolic_m();
    let (inv, det) = symbolic_inverse(&sym);
    let r = inverse_products(p, samples, &CompiledMatrix::new(&inv));
    c.verdict = if r.to_13 <= AD_TOL {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "At {} sampled (u, psi) with |u| >= 1e-3: the product (1/m) M L of the model's AD matrix M with the printed (12) L must be the identity for (13); also compared: L against the inverse of the printed (11), against m times the inverse of the model's M, and (1/m) (11) L. The corrected law m M^-1 is the symbolic engine's inverse of the symbolic M, checked against the AD M. Tolerance {AD_TOL:.0e}.",
        r.n
    );
    c.evidence = json!({
        "samples": r.n,
        "max_abs_L_times_printed11_minus_I": num(r.printed_inverse),
        "max_abs_L_minus_m_model_inverse": num(r.vs_model_inverse),
        "max_abs_model_product_over_m_minus_I": num(r.to_13),
        "max_abs_printed_product_over_m_minus_I": num(r.to_13_printed),
        "model_times_12": mat_json(&r.product),
        "model_times_12_max_variation": num(r.product_variation),
        "corrected_law_residual": num(r.corrected),
        "corrected_law_symbolic": format!("m * {}", plain_matrix(&inv, &names15(false))),
    });
    let crossed = crossed_axes(&r);
    if c.verdict == Verdict::Fails {
        c.correction = Some(inverse_correction(&r, crossed, &det));
    }
    c.details = inverse_details(&r, crossed, &sym, &det);
    c
}

/// Whether `M (12)` is the constant exchange matrix (computed: deviation and variation within
/// [`AD_TOL`]), so that (12) crosses the axes.
fn crossed_axes(r: &InverseProducts) -> bool {
    let exchange = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]);
    (&r.product - exchange).amax() <= AD_TOL && r.product_variation <= AD_TOL
}

fn inverse_correction(r: &InverseProducts, crossed: bool, det: &Expr) -> String {
    let product = if crossed {
        format!(
            "[[0, 1], [1, 0]] at every sample (largest deviation {}), so (12) gives m Delta x'' = nu_y, m Delta y'' = nu_x: the axes are crossed",
            fmt((&r.product - DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0])).amax())
        )
    } else {
        format!(
            "{:?} at the first sample (largest variation over the samples {})",
            r.product.as_slice(),
            fmt(r.product_variation)
        )
    };
    let missing_m = if r.to_13_printed > AD_TOL {
        format!(", and (1/m) (11) (12) - I reaches {}", fmt(r.to_13_printed))
    } else {
        String::new()
    };
    format!(
        "On the model, M (12) = {product}; (13) needs M (12) = m I. The law (Delta u, Delta psi) = m M^-1 nu, with M^-1 = adj(M) / det(M) from the symbolic engine (det(M) = {}), gives (13) on the model's AD matrix (largest |(1/m) M m M^-1 - I|: {}). Against its own printed (11), (12) is {} (residual of (12)(11) - I: {}){missing_m}.",
        det.to_plain(&names15(false)),
        fmt(r.corrected),
        if r.printed_inverse <= AD_TOL {
            "the inverse"
        } else {
            "not the inverse"
        },
        fmt(r.printed_inverse),
    )
}

fn inverse_details(r: &InverseProducts, crossed: bool, sym: &ExprMatrix, det: &Expr) -> Vec<Block> {
    let mut out = vec![para(format!(
        "With M the model's matrix of flat.jacobian and L the printed (12), M L computed by AD at {} samples is {:?} at the first (largest deviation of (1/m) M L from I: {}, variation over the samples: {}){}.",
        r.n,
        r.product.as_slice(),
        fmt(r.to_13),
        fmt(r.product_variation),
        if crossed {
            "; it is the exchange matrix, so under (12) the x error is driven by nu_y and the y error by nu_x (flat.tracking-stable linearizes the result)"
        } else {
            ""
        }
    ))];
    out.push(para(
        "The inverse that gives (13) on the model, from the symbolic engine (used by the corrected law):",
    ));
    out.push(display(format!(
        r"\begin{{pmatrix}} \Delta u \\ \Delta\psi \end{{pmatrix}} = m\,M^{{-1}}\nu,\qquad M^{{-1}} = \frac{{1}}{{{}}}{}",
        det.to_latex(&names15(true)),
        latex_matrix(&adjugate(sym), &names15(true))
    )));
    out.push(para(format!(
        "Largest |(1/m) M m M^-1 - I| with M by AD and M^-1 symbolic: {}.",
        fmt(r.corrected)
    )));
    out
}

// ----- flat.reference-inputs ----------------------------------------------------------------

/// The printed (16) with each sign of its `+-` through the generic substitution check.
struct Printed16 {
    /// `(sign, claim, outcome)` for `+` and `-`.
    signs: [(f64, Parametrization, ParametrizationOutcome); 2],
}

impl Printed16 {
    fn new(g: &Flyer, cfg: &RunConfig) -> crate::Result<Self> {
        let samples = crate::claims::flat::sample_count(cfg);
        let check = |s: f64| -> crate::Result<(f64, Parametrization, ParametrizationOutcome)> {
            let claim = g.parametrization_16(s)?;
            let o = parametrization_outcome(&g.sys, &g.spec, &claim, &g.pro, samples, cfg.seed);
            Ok((s, claim, o))
        };
        Ok(Printed16 {
            signs: [check(1.0)?, check(-1.0)?],
        })
    }
    /// The sign the statement is judged by: the one with the smaller largest residual.
    fn best(&self) -> &(f64, Parametrization, ParametrizationOutcome) {
        let [a, b] = &self.signs;
        if b.2.max_residual < a.2.max_residual {
            b
        } else {
            a
        }
    }
}

/// The claimed inputs along a reference at `times` (exact jets of the reference).
fn claimed_inputs(claim: &Parametrization, r: &ReferenceSpec, times: &[f64]) -> Vec<Vec<f64>> {
    let (tape, ct) = (Tape::compile(&r.outputs), Tape::compile(&claim.inputs));
    let p = r.outputs.len();
    times
        .iter()
        .map(|t| ct.eval::<f64>(&padded_jet(&reference_jet(&tape, *t, claim.order), p)))
        .collect()
}

/// Along a reference on the generic grid: the largest `| |u^r| - |u_g| |` of the claimed
/// inputs against the model's inversion `u_g` (N), the largest difference of `psi^r` modulo pi
/// (rad; the model's branches `(u, psi)`, `(-u, psi + pi)` give the same forces), and the
/// number of grid times where the claim is finite.
fn claim_vs_inversion(
    claim: &Parametrization,
    r: &ReferenceSpec,
    o: &ReferenceOutcome,
) -> (f64, f64, usize) {
    let (mut du, mut dpsi, mut finite) = (0.0_f64, 0.0_f64, 0);
    for (up, ug) in claimed_inputs(claim, r, &o.times).iter().zip(&o.inputs) {
        if up.iter().all(|v| v.is_finite()) {
            finite += 1;
            du = du.max((up[0].abs() - ug[0].abs()).abs());
            dpsi = dpsi.max(wrap_angle(2.0 * (up[1] - ug[1])).abs() / 2.0);
        }
    }
    (du, dpsi, finite)
}

/// The prolonged equations of the model's flat map, `label = expression`, by the symbolic
/// engine (plain or LaTeX).
fn prolonged_equations(g: &Flyer, latex: bool) -> Vec<String> {
    let (sys, k) = (&g.sys, g.pro.order());
    let base: Vec<String> = if latex {
        ["x", r"\dot x", "y", r"\dot y", "u", r"\psi"]
            .iter()
            .map(|s| s.to_string())
            .collect()
    } else {
        sys.states.iter().chain(&sys.inputs).cloned().collect()
    };
    let mut names: Vec<String> = base[..sys.n()].to_vec();
    for l in 0..k.max(1) {
        names.extend(base[sys.n()..].iter().map(|u| match (l, latex) {
            (0, _) => u.clone(),
            (_, true) => format!("{u}^{{({l})}}"),
            (_, false) => format!("{u}_d{l}"),
        }));
    }
    let p = g.spec.names.len();
    jet_labels(&g.spec.names, k)
        .iter()
        .zip(g.pro.equations())
        .enumerate()
        .map(|(i, (label, e))| {
            if latex {
                let (order, name) = (i / p, &g.spec.names[i % p]);
                format!("{name}^{{({order})}} = {}", e.to_latex(&names))
            } else {
                format!("{label} = {}", e.to_plain(&names))
            }
        })
        .collect()
}

fn reference_inputs_claim(
    g: &Flyer,
    r17: &ReferenceSpec,
    o17: &ReferenceOutcome,
    cfg: &RunConfig,
) -> crate::Result<Claim> {
    let mut c = claim(
        "flat.reference-inputs",
        "Sec. 5, Prop. (16)",
        "The reference inputs are u^r = +-sqrt((x^r')^2 + (y^r')^2) and psi^r = arctan(x^r' / y^r').",
    );
    let pr = Printed16::new(g, cfg)?;
    let (sign, claim16, best) = pr.best();
    c.verdict = if best.samples == best.non_finite {
        Verdict::Inconclusive
    } else if best.max_residual > PARAM_TOL {
        Verdict::Fails
    } else {
        Verdict::Holds
    };
    let (du, dpsi, compared) = claim_vs_inversion(claim16, r17, o17);
    c.method = format!(
        "The generic check flat.parametrization of a model file, on model (15) with the flat outputs (x, y) and the printed (16) as the claimed parametrization (expressions parsed from the printed text): at {} sampled output jets, each jet's Taylor polynomial is put into (16) (exact derivatives by Taylor jets) and x' of the claimed states is compared with f(x, u) of the claimed states and inputs, per state relative; holds when every residual is at most {PARAM_TOL:e}. Second method: the residual of the prolonged equations at the claimed values. The statement gives one formula for every reference, so its +- is read as one sign for all jets: both signs are checked on the same jets and the claim is judged by the better one (here {}). The model's flat map is the generic inversion (Newton on the prolonged equations of (x, y), order {} found from the model); along (17) (p_d = {P_D} m, T_f = {T_F} s) (16) is compared with it on the {} grid times where (16) is finite (psi^r modulo pi).",
        best.samples,
        if *sign > 0.0 { "+" } else { "-" },
        g.pro.order(),
        compared
    );
    c.evidence = reference_inputs_evidence(&pr, g, (du, dpsi, compared));
    if c.verdict == Verdict::Fails {
        c.correction = Some(reference_inputs_correction(g, &pr, (du, dpsi)));
    }
    c.details = reference_inputs_details(g, &pr);
    Ok(c)
}

fn reference_inputs_evidence(pr: &Printed16, g: &Flyer, (du, dpsi, n): (f64, f64, usize)) -> Value {
    let (sign, claim16, o) = pr.best();
    json!({
        "samples": o.samples, "non_finite": o.non_finite, "tol": o.tol,
        "max_residual": num(o.max_residual),
        "required_printed_residual": num(o.max_residual),
        "sign": sign,
        "max_residual_plus": num(pr.signs[0].2.max_residual),
        "max_residual_minus": num(pr.signs[1].2.max_residual),
        "worst_state": o.worst_state, "state_residuals": o.state_residuals,
        "prolonged_max_residual": num(o.prolonged_max_residual),
        "worst_jet": o.worst_jet, "jet_names": o.jet_names,
        "claimed_at_worst": o.claimed, "model_at_worst": o.model,
        "model_order": g.pro.order(), "claimed_order": claim16.order,
        "prolonged_equations": prolonged_equations(g, false),
        "p_d": P_D, "t_f": T_F,
        "r17_max_abs_abs_u_printed_minus_model": num(du),
        "r17_max_abs_psi_printed_minus_model": num(dpsi),
        "r17_times_compared": n,
    })
}

fn reference_inputs_correction(g: &Flyer, pr: &Printed16, (du, dpsi): (f64, f64)) -> String {
    let (sign, claim16, o) = pr.best();
    let jets = o
        .jet_names
        .iter()
        .zip(&o.worst_jet)
        .map(|(n, v)| format!("{n} = {}", fmt(*v)))
        .collect::<Vec<_>>()
        .join(", ");
    let values = |v: &[f64]| {
        o.names
            .iter()
            .zip(v)
            .skip(g.sys.n())
            .map(|(n, x)| format!("{n} = {}", fmt(*x)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let at_worst = o.model.as_ref().map_or_else(
        || " Newton from the printed value did not converge at the worst jet, so no model value is given there.".to_string(),
        |m| format!(
            " At the jet where (16) with sign {} is worst ({jets}; residual {} in {}'), the model's inversion gives {} where (16) gives {}.",
            if *sign > 0.0 { "+" } else { "-" },
            fmt(o.max_residual),
            o.worst_state,
            values(m),
            values(&o.claimed)
        ),
    );
    format!(
        "The reference inputs are the model's flat map, computed from (15) alone (Newton on the prolonged equations of the outputs (x, y)): it needs the output derivatives up to order {} (the printed (16) uses order {}), and (u^r, psi^r) solve {} (symbolic engine).{at_worst} Along (17) the printed |u^r| differs from the model's by up to {} N and psi^r (modulo pi) by up to {} rad.",
        g.pro.order(),
        claim16.order,
        prolonged_equations(g, false).join(", "),
        fmt(du),
        fmt(dpsi)
    )
}

fn reference_inputs_details(g: &Flyer, pr: &Printed16) -> Vec<Block> {
    let rows = pr
        .signs
        .iter()
        .map(|(s, _, o)| {
            row(vec![
                if *s > 0.0 { "+" } else { "-" }.to_string(),
                fmt(o.max_residual),
                o.worst_state.clone(),
                fmt(o.prolonged_max_residual),
                format!("{} of {}", o.non_finite, o.samples),
            ])
        })
        .collect();
    vec![
        para(
            "The model's flat map solves the prolonged equations (symbolic engine, from model (15)):",
        ),
        display(prolonged_equations(g, true).join(r",\quad ")),
        para("The printed (16) by substitution at the sampled output jets, per sign of its +-:"),
        Block::Table {
            header: vec![
                "sign".into(),
                "max residual".into(),
                "worst state".into(),
                "prolonged residual".into(),
                "non-finite jets".into(),
            ],
            rows,
        },
    ]
}

// ----- flat.tracking-stable -----------------------------------------------------------------

/// The two numbers a sentence about a linearization scan rests on.
fn scan_numbers(sc: &Scan) -> String {
    format!(
        "defect {} m/s^2, spectral abscissa up to {} 1/s",
        fmt(sc.defect),
        fmt(sc.abscissa_max)
    )
}

/// The linearized error dynamics of a law at zero error over the reference grid.
#[derive(Clone, Copy, Debug)]
struct Scan {
    /// Largest and smallest spectral abscissa over the times.
    abscissa_max: f64,
    abscissa_min: f64,
    /// Largest defect `|e'|` at zero error (Euclidean norm over the states).
    defect: f64,
    /// Largest entry variation of `A(t)` from its first value.
    variation: f64,
    /// Largest `|trace A(t)|`.
    trace_abs_max: f64,
    /// Largest `det A(t)` (the product of its eigenvalues).
    det_max: f64,
    /// Largest entrywise `|A(t) - target|`, when a target matrix is given.
    vs_target: f64,
    /// Times scanned, and times skipped because `A(t)` is not finite there (forward AD
    /// through a square root at 0: the printed `u^r` at rest).
    times: usize,
    non_finite: usize,
}

/// Scan a law's [`LawAtReference`] values, skipping `window` around the times in `skip`;
/// `target` is a matrix that `A(t)` is compared with.
fn scan(at: &[LawAtReference], skip: &[f64], window: f64, target: Option<&DMatrix<f64>>) -> Scan {
    let mut s = Scan {
        abscissa_max: f64::NEG_INFINITY,
        abscissa_min: f64::INFINITY,
        defect: 0.0,
        variation: 0.0,
        trace_abs_max: 0.0,
        det_max: f64::NEG_INFINITY,
        vs_target: 0.0,
        times: 0,
        non_finite: 0,
    };
    let mut first: Option<&DMatrix<f64>> = None;
    for l in at {
        if skip.iter().any(|k| (k - l.t).abs() < window) {
            continue;
        }
        let a = &l.jacobian;
        if !a.iter().all(|v| v.is_finite()) {
            s.non_finite += 1;
            continue;
        }
        let ab = spectral_abscissa(a);
        s.times += 1;
        s.abscissa_max = s.abscissa_max.max(ab);
        s.abscissa_min = s.abscissa_min.min(ab);
        s.defect = s
            .defect
            .max(l.defect.iter().map(|d| d * d).sum::<f64>().sqrt());
        s.trace_abs_max = s.trace_abs_max.max(a.trace().abs());
        s.det_max = s.det_max.max(a.clone().determinant());
        if let Some(tg) = target {
            s.vs_target = s.vs_target.max((a - tg).amax());
        }
        match first {
            None => first = Some(a),
            Some(f) => s.variation = s.variation.max((a - f).amax()),
        }
    }
    s
}

/// The laws of Sec. 5 on the generic path along (17) (the reference, its grid inversion and
/// singular times).
struct Laws<'a> {
    g: &'a Flyer,
    spec: &'a ReferenceSpec,
    out: &'a ReferenceOutcome,
    mass: f64,
}

impl Laws<'_> {
    fn printed(&self, ff: Feedforward, gains: (f64, f64, f64)) -> crate::Result<TrackingSpec> {
        self.g.printed_law(ff, gains, &initial_errors())
    }
    fn corrected(&self, gains: (f64, f64, f64)) -> crate::Result<TrackingSpec> {
        self.g.corrected_law(gains, self.mass, &initial_errors())
    }
    fn at_reference(&self, law: &TrackingSpec) -> Vec<LawAtReference> {
        law_at_reference(&self.g.sys, &self.g.pro, self.spec, law, self.out)
    }
    fn simulate(&self, law: &TrackingSpec) -> TrackingOutcome {
        tracking_outcome(&self.g.sys, &self.g.pro, self.spec, law, self.out)
    }
    fn singular(&self) -> Vec<f64> {
        self.out.singular_times.iter().map(|s| s.t).collect()
    }
}

fn initial_errors() -> Vec<[f64; 4]> {
    INITIAL_ERRORS.iter().map(|e| e.1).collect()
}

/// Per gain pair: the printed law's scan, the scan of (12)+(14) with the model's u^r, psi^r,
/// and the corrected law's (exact inverse) compared with the decoupled error dynamics.
struct GainScan {
    k1: f64,
    k2: f64,
    printed: Scan,
    printed12: Scan,
    corrected: Scan,
}

/// Half-width of the window around the singular times skipped in the scans of the laws that
/// divide by the model's `u^r` (which vanishes there): 5 % of T_f, a choice stated in the
/// method; the scans describe the linearization away from the singular times.
const SKIP_WINDOW: f64 = 0.05 * T_F;

fn gain_scans(laws: &Laws<'_>) -> crate::Result<Vec<GainScan>> {
    let sing = laws.singular();
    GAIN_SET
        .iter()
        .map(|&(k1, k2)| {
            let target = second_order_error_matrix(&[(k1, k2), (k1, k2)]);
            let pr = laws.printed(Feedforward::Printed16, (k1, k2, DELTA))?;
            let p12 = laws.printed(Feedforward::Model, (k1, k2, DELTA))?;
            let cr = laws.corrected((k1, k2, 0.0))?;
            let printed = scan(&laws.at_reference(&pr), &[], 0.0, None);
            let printed12 = scan(&laws.at_reference(&p12), &sing, SKIP_WINDOW, None);
            let corrected = scan(&laws.at_reference(&cr), &sing, SKIP_WINDOW, Some(&target));
            Ok(GainScan {
                k1,
                k2,
                printed,
                printed12,
                corrected,
            })
        })
        .collect()
}

/// The printed law's defect for each `(p_d, T_f)` of [`PLANS`] at the chosen gains.
fn plan_defects(g: &Flyer, plans: &[Plan], mass: f64) -> crate::Result<Vec<Value>> {
    let mut out = Vec::new();
    for pl in plans {
        let spec = g.reference_17(pl.pd, pl.tf)?;
        let laws = Laws {
            g,
            spec: &spec,
            out: &pl.out,
            mass,
        };
        let law = laws.printed(Feedforward::Printed16, (K1, K2, DELTA))?;
        let sc = scan(&laws.at_reference(&law), &[], 0.0, None);
        out.push(json!({"p_d": pl.pd, "t_f": pl.tf, "printed_law_reference_defect": num(sc.defect), "printed_law_abscissa_max": num(sc.abscissa_max)}));
    }
    Ok(out)
}

fn model_flat_map(p: &X4Params) -> FlyerFlatMap {
    FlyerFlatMap {
        params: *p,
        branch: Branch::Atan2 { sign: 1.0 },
    }
}

fn initial_norm(e0: [f64; 4]) -> f64 {
    (e0[0] * e0[0] + e0[2] * e0[2]).sqrt()
}

/// A run counts as converging when it stayed near the reference and ended with a tenth of its
/// initial position error.
fn converged(run: &Run, e0: [f64; 4]) -> bool {
    run.escaped_at.is_none() && run.final_error() < 0.1 * initial_norm(e0)
}

/// Where a generic run holds the yaw `psi`: an input of (15), or a state of (1)-(2).
#[derive(Clone, Copy)]
enum Yaw {
    Input(usize),
    State(usize),
}

/// The `(applied, reference)` yaw of a generic run at grid index `i`.
fn yaw_at(tr: &TrackingRun, o: &ReferenceOutcome, i: usize, yaw: Yaw) -> (f64, f64) {
    match yaw {
        Yaw::Input(j) => (tr.inputs[i][j], o.inputs[i][j]),
        Yaw::State(j) => (tr.states[i][j], o.states[i][j]),
    }
}

/// A generic tracking run as a [`Run`] of the flyer (position error, applied yaw) for the
/// tables and figures.
fn run_of(tr: &TrackingRun, o: &ReferenceOutcome, label: &str, yaw: Yaw) -> Run {
    let k = tr.states.len().min(o.times.len());
    let (mut psi, mut psir) = (Vec::new(), Vec::new());
    let mut run = Run {
        label: label.into(),
        times: o.times[..k].to_vec(),
        states: Vec::new(),
        psi: Vec::new(),
        psi_ref: Vec::new(),
        error: Vec::new(),
        max_dpsi: 0.0,
        escaped_at: tr.left_at.as_ref().map(|(t, _)| *t),
    };
    for i in 0..k {
        let (s, r) = (&tr.states[i], &o.states[i]);
        run.states.push([s[0], s[1], s[2], s[3]]);
        run.error
            .push(((s[0] - r[0]).powi(2) + (s[2] - r[2]).powi(2)).sqrt());
        let (p, pr) = yaw_at(tr, o, i, yaw);
        run.max_dpsi = run.max_dpsi.max(wrap_angle(p - pr).abs());
        psi.push(p);
        psir.push(pr);
    }
    // the inversion's psi^r is defined modulo 2 pi (Newton from a generic start): shift both
    // series by the multiple of 2 pi that brings psi^r(0) into (-pi, pi]
    let shift = psir.first().map_or(0.0, |p| p - wrap_angle(*p));
    run.psi = unwrap(&psi).iter().map(|p| p - shift).collect();
    run.psi_ref = unwrap(&psir).iter().map(|p| p - shift).collect();
    run
}

fn runs_of(o: &TrackingOutcome, r: &ReferenceOutcome, tag: &str) -> Vec<Run> {
    o.runs
        .iter()
        .zip(INITIAL_ERRORS)
        .map(|(run, (name, _))| run_of(run, r, &format!("{tag}, {name}"), Yaw::Input(1)))
        .collect()
}

fn tracking_stable_claim(laws: &Laws<'_>, plans: &[Plan]) -> crate::Result<(Claim, Vec<Run>)> {
    let mut c = claim(
        "flat.tracking-stable",
        "Sec. 5, Prop. (15)-(16)",
        "System (15) under u = u^r + Delta u, psi = psi^r + Delta psi, with (12) and (14) and positive gains, is locally asymptotically stable about the reference.",
    );
    let scans = gain_scans(laws)?;
    let chosen = laws.printed(Feedforward::Printed16, (K1, K2, DELTA))?;
    let runs = runs_of(&laws.simulate(&chosen), laws.out, "printed");
    // The paper asks for "the appropriate choice" of gains: some positive pair must make the
    // reference a solution of the printed closed loop with a Hurwitz linearization, and the
    // simulations at that pair must converge.
    let best_defect = scans
        .iter()
        .map(|g| g.printed.defect)
        .fold(f64::INFINITY, f64::min);
    let candidate = scans
        .iter()
        .find(|g| g.printed.defect <= DEFECT_TOL && g.printed.abscissa_max < -HURWITZ_MARGIN);
    c.verdict = match candidate {
        None if best_defect > DEFECT_TOL => Verdict::Fails,
        None => Verdict::Inconclusive,
        Some(g) => {
            let law = laws.printed(Feedforward::Printed16, (g.k1, g.k2, DELTA))?;
            let rs = runs_of(&laws.simulate(&law), laws.out, "printed");
            if rs
                .iter()
                .zip(INITIAL_ERRORS)
                .all(|(r, (_, e0))| converged(r, e0))
            {
                Verdict::Holds
            } else {
                Verdict::Inconclusive
            }
        }
    };
    c.method = tracking_method(laws, &chosen);
    let plans = plan_defects(laws.g, plans, laws.mass)?;
    c.evidence = tracking_evidence(&scans, &runs, plans.clone());
    if c.verdict == Verdict::Fails {
        let corrected = laws.corrected((K1, K2, 0.0))?;
        c.correction = Some(tracking_correction(&scans, &corrected.text));
    }
    c.details = tracking_details(&scans, &runs, &plans);
    Ok((c, runs))
}

fn tracking_method(laws: &Laws<'_>, chosen: &TrackingSpec) -> String {
    format!(
        "The printed law as data, (16) for u^r, psi^r (psi^r extended at rest by its limit arctan(x^r''/y^r'')), (12) with 1/u^r regularized as u^r/((u^r)^2 + delta^2), delta = {DELTA} N, and (14), written as a [tracking] law of a model file (at (k1, k2) = ({K1}, {K2}): u = {}, psi = {}), on model (15) along (17) (p_d = {P_D} m, T_f = {T_F} s) through the generic path: the reference inverted by the model's flat map on a grid of {} cells, the law at zero error at every grid time (defect |f(x_r, law) - x_r'| and the Jacobian A(t) of the error dynamics by forward AD through the law's and the model's expressions), for each of {} positive gain pairs (k1, k2) on both axes. The paper asks for an appropriate choice of gains, so the statement requires one pair: for it the reference must solve the closed loop (defect within {DEFECT_TOL:.0e} m/s^2 at every time) and A(t) must be Hurwitz at every time where it is finite (margin {HURWITZ_MARGIN:.0e}; the times where forward AD through the printed sqrt at rest is not finite are counted in the evidence); then the generic tracking simulations (tracking.converges of a model file) from {} initial errors at that pair decide. Fails when the defect exceeds the tolerance for every pair tried (the evidence shows its spread over the pairs: at zero error nu = 0, so it cannot depend on the gains). Explanations, not used for the verdict: (12)+(14) with the model's u^r, psi^r and the corrected law (times within {SKIP_WINDOW} s of the singular times skipped), and the printed law simulated at ({K1}, {K2}).",
        chosen.text[0],
        chosen.text[1],
        laws.out.times.len().saturating_sub(1),
        GAIN_SET.len(),
        INITIAL_ERRORS.len(),
    )
}

fn tracking_evidence(scans: &[GainScan], runs: &[Run], plans: Vec<Value>) -> Value {
    let chosen = scans.get(CHOSEN);
    let gains: Vec<Value> = scans.iter().map(|g| json!({"k1": g.k1, "k2": g.k2, "printed_law_defect": num(g.printed.defect), "printed_law_times_scanned": g.printed.times, "printed_law_times_not_finite": g.printed.non_finite, "printed12_abscissa_min": num(g.printed12.abscissa_min), "printed12_abscissa_max": num(g.printed12.abscissa_max), "printed12_defect": num(g.printed12.defect), "printed12_matrix_variation": num(g.printed12.variation), "printed12_max_abs_trace": num(g.printed12.trace_abs_max), "printed12_max_det": num(g.printed12.det_max), "corrected_abscissa_max": num(g.corrected.abscissa_max), "corrected_defect": num(g.corrected.defect), "corrected_minus_decoupled": num(g.corrected.vs_target)})).collect();
    let sims: Vec<Value> = runs.iter().zip(INITIAL_ERRORS).map(|(r, (_, e0))| json!({"initial_error": e0.to_vec(), "max_error": num(r.max_error()), "final_error": num(r.final_error()), "escaped_at": r.escaped_at.map_or(Value::Null, num)})).collect();
    let defects = scans.iter().map(|g| g.printed.defect);
    let (dmin, dmax) = defects.fold((f64::INFINITY, 0.0_f64), |(a, b), d| (a.min(d), b.max(d)));
    json!({
        "p_d": P_D, "t_f": T_F, "k1": K1, "k2": K2, "delta": DELTA,
        "printed_law_reference_defect": num(chosen.map_or(f64::NAN, |g| g.printed.defect)),
        "printed_law_defect_min_over_gains": num(dmin),
        "printed_law_defect_spread_over_gains": num(dmax - dmin),
        "plan_dependence": plans,
        "printed_law_abscissa_min": num(chosen.map_or(f64::NAN, |g| g.printed.abscissa_min)),
        "printed_law_abscissa_max": num(chosen.map_or(f64::NAN, |g| g.printed.abscissa_max)),
        "gain_pairs": gains,
        "gain_pairs_unstable": scans.iter().filter(|g| g.printed12.abscissa_min > HURWITZ_MARGIN).count(),
        "printed12_max_abs_trace": num(scans.iter().map(|g| g.printed12.trace_abs_max).fold(0.0, f64::max)),
        "printed_law_simulations": sims,
    })
}

/// The decoupled error dynamics of the corrected law hold when its linearization equals the
/// matrix of Delta'' = -k1 Delta' - k2 Delta per axis within AD rounding (relative to the gains).
fn corrected_decoupled(g: &GainScan) -> bool {
    g.corrected.vs_target <= AD_TOL * g.k1.max(g.k2).max(1.0) && g.corrected.defect <= DEFECT_TOL
}

fn tracking_correction(scans: &[GainScan], corrected: &[String]) -> String {
    let defect = scans
        .iter()
        .map(|g| g.printed.defect)
        .fold(f64::INFINITY, f64::min);
    let unstable = scans
        .iter()
        .filter(|g| g.printed12.abscissa_min > HURWITZ_MARGIN)
        .count();
    let smallest = scans
        .iter()
        .map(|g| g.printed12.abscissa_min)
        .fold(f64::INFINITY, f64::min);
    let mut out = format!(
        "Not with the printed formulas: for none of the {} gain pairs is the reference a solution of the printed closed loop (smallest defect {} m/s^2; the printed (16) is checked against the model's flat map in flat.reference-inputs). With the model's u^r, psi^r instead, (12)+(14) leaves a linearization with positive spectral abscissa at every time for {unstable} of the {} pairs (smallest {}).",
        scans.len(),
        fmt(defect),
        scans.len(),
        fmt(smallest)
    );
    if scans.iter().all(corrected_decoupled) {
        let worst = scans
            .iter()
            .map(|g| g.corrected.vs_target)
            .fold(0.0, f64::max);
        let chosen = scans.get(CHOSEN);
        out.push_str(&format!(
            " With the model's u^r, psi^r and (Delta u, Delta psi) = m M^-1 nu (flat.inverse), built by the symbolic engine (at ({K1}, {K2}): u = {}, psi = {}), the linearized error dynamics equal Delta'' = -k1 Delta' - k2 Delta on each axis for every pair (largest entrywise difference {}, away from the singular times where u^r = 0; see tracking.corrected){}.",
            corrected.first().map_or("", String::as_str),
            corrected.get(1).map_or("", String::as_str),
            fmt(worst),
            chosen.map_or(String::new(), |g| format!(
                "; spectral abscissa {} 1/s at ({K1}, {K2})",
                fmt(g.corrected.abscissa_max)
            ))
        ));
    }
    out
}

fn tracking_details(scans: &[GainScan], runs: &[Run], plans: &[Value]) -> Vec<Block> {
    let chosen = scans.get(CHOSEN);
    let gain_rows = scans
        .iter()
        .map(|g| {
            row(vec![
                format!("({}, {})", g.k1, g.k2),
                fmt(g.printed.defect),
                fmt(g.printed12.abscissa_min),
                fmt(g.printed12.abscissa_max),
                fmt(g.corrected.abscissa_max),
                fmt(g.corrected.vs_target),
            ])
        })
        .collect();
    let sim_rows = runs
        .iter()
        .zip(INITIAL_ERRORS)
        .map(|(run, (name, e0))| {
            row(vec![
                name.into(),
                fmt(initial_norm(e0)),
                fmt(run.max_error()),
                final_label(run),
            ])
        })
        .collect();
    let mut out = vec![
        para(format!(
            "(a) Printed law at ({K1}, {K2}): defect {} m/s^2 at zero error; linearization with spectral abscissa in [{}, {}] 1/s. For the (p_d [m], T_f [s]) pairs {}, the defects are {} m/s^2.",
            fmt(chosen.map_or(f64::NAN, |g| g.printed.defect)),
            fmt(chosen.map_or(f64::NAN, |g| g.printed.abscissa_min)),
            fmt(chosen.map_or(f64::NAN, |g| g.printed.abscissa_max)),
            PLANS
                .iter()
                .map(|(a, b)| format!("({a}, {b})"))
                .collect::<Vec<_>>()
                .join(", "),
            plans
                .iter()
                .map(|v| fmt(v["printed_law_reference_defect"]
                    .as_f64()
                    .unwrap_or(f64::NAN)))
                .collect::<Vec<_>>()
                .join(", ")
        )),
        para(
            "(b) Per gain pair (k1, k2): the printed law's defect (m/s^2), the spectral abscissa (1/s) of (12)+(14) with the model's u^r, psi^r, and the corrected law's spectral abscissa and largest difference from the matrix of Delta'' = -k1 Delta' - k2 Delta:",
        ),
        Block::Table {
            header: vec![
                "(k1, k2)".into(),
                "printed, defect".into(),
                "(12), min over t".into(),
                "(12), max over t".into(),
                "corrected, max over t".into(),
                "corrected - decoupled".into(),
            ],
            rows: gain_rows,
        },
    ];
    out.extend(trace_sentence(scans));
    out.push(para(format!(
        "(c) Printed law simulated on the model by the generic tracking path (position error, m; a run is stopped where it leaves the reference: its error, scaled per state, exceeds {LEAVE_FACTOR} times the initial one):"
    )));
    out.push(Block::Table {
        header: vec![
            "initial error".into(),
            "|e(0)|".into(),
            "max |e|".into(),
            "|e(T_f)|".into(),
        ],
        rows: sim_rows,
    });
    out
}

/// What the trace and determinant of (12)+(14)'s linearization show, only as far as computed.
fn trace_sentence(scans: &[GainScan]) -> Option<Block> {
    let trace = scans
        .iter()
        .map(|g| g.printed12.trace_abs_max)
        .fold(0.0, f64::max);
    let det = scans
        .iter()
        .map(|g| g.printed12.det_max)
        .fold(f64::NEG_INFINITY, f64::max);
    let trace_zero = trace <= AD_TOL * GAIN_SET.iter().map(|g| g.0.max(g.1)).fold(1.0, f64::max);
    if !trace_zero {
        return None;
    }
    Some(para(format!(
        "Under (12)+(14) with the model's u^r, psi^r, |trace A(t)| is at most {} over all gain pairs and times: the eigenvalues sum to zero{}.",
        fmt(trace),
        if det < 0.0 {
            format!(
                ", and det A(t) (their product) is negative (at most {}), so at every time and for every pair there is a real positive eigenvalue",
                fmt(det)
            )
        } else {
            format!("; det A(t) reaches {}", fmt(det))
        }
    )))
}

// ----- flat.yaw-reference -------------------------------------------------------------------

/// Variables of model (1)-(2) as expressions: states `Var(0..8)`, inputs `(u, v, tau)` =
/// `Var(8..11)`, and `Var(11)` for the derivative that the yaw-rate row must match.
const YAW_TARGET: usize = 11;

/// `tau^r` from the yaw rows of model (1)-(2), by the symbolic engine: when the `psi` row is the
/// integrator `psi' = w` (checked), `w = psi^r'` along the reference and the `w` row, solved for
/// `tau` (affine in it, checked), must give `w' = psi^r''` (= `Var(YAW_TARGET)`).
fn model_yaw_torque(p: &X4Params) -> Option<Expr> {
    let v = Expr::vars(0, YAW_TARGET + 1);
    let f = planar(p, &v[..8], &v[8..11]);
    if !is_integrator_of(&f[6], 7) {
        return None;
    }
    solve_affine(&f[7], 10, v[YAW_TARGET].clone())
}

/// The same solve on the printed (10): `psi' = tau` solved for `tau` at `psi' = psi^r'`.
fn printed_yaw_torque() -> Option<Expr> {
    let row = printed::yaw_equation_10(Expr::var(0));
    solve_affine(&row, 0, Expr::var(1))
}

fn yaw_names(latex: bool) -> Vec<String> {
    let mut n: Vec<String> = crate::models::x4_flyer::PLANAR_STATES
        .iter()
        .chain(&crate::models::x4_flyer::PLANAR_INPUTS)
        .map(|s| s.to_string())
        .collect();
    n.push(if latex { r"\ddot\psi^r" } else { "psi^r''" }.into());
    n
}

/// The symbolic `tau^r` evaluated along a reference point (state of (2) from the reference,
/// `u = u^r`, `v = m g`).
fn yaw_vars(p: &X4Params, r: &RefPoint) -> Vec<f64> {
    let s = r.state;
    vec![
        s[0],
        s[1],
        s[2],
        s[3],
        0.0,
        0.0,
        r.psi,
        r.psi_dot,
        r.u,
        p.mass_kg * p.gravity,
        0.0,
        r.psi_ddot,
    ]
}

/// Second method: the full model (1)-(2) integrated under `u = u^r`, `v = m g` and a torque
/// law from the reference state, max `|psi - psi^r|` over `[0, T_f]`.
fn yaw_replay<R: Reference>(
    p: &X4Params,
    inputs: &ReferenceInputs<'_, R>,
    torque: &dyn Fn(&RefPoint) -> f64,
) -> crate::Result<f64> {
    let tf = inputs.reference.t_final();
    let rhs = |t: f64, s: &[f64]| {
        let r = inputs.at(t);
        planar(p, s, &[r.u, p.mass_kg * p.gravity, torque(&r)])
    };
    let r0 = inputs.at(0.0);
    let x0 = [
        r0.state[0],
        r0.state[1],
        r0.state[2],
        r0.state[3],
        0.0,
        0.0,
        r0.psi,
        r0.psi_dot,
    ];
    let times: Vec<f64> = (0..=200).map(|i| tf * i as f64 / 200.0).collect();
    let xs = crate::flat::tracking::simulate::<8>(&rhs, &x0, &times, H_MAX, &|_, _| false)?;
    let refs = crate::models::x4_flyer::tracking::unwrap(
        &times.iter().map(|t| inputs.at(*t).psi).collect::<Vec<_>>(),
    );
    Ok(xs
        .iter()
        .zip(&refs)
        .map(|(x, r)| (x[6] - r).abs())
        .fold(0.0, f64::max))
}

/// The two references of `flat.yaw-reference`: (17) and the curved bump (psi^r varies), as
/// hand-derived references and as the specs of the generic path.
struct YawRefs<'a> {
    r17: &'a RationalPointToPoint,
    bump: &'a PolynomialReference,
    spec17: &'a ReferenceSpec,
    /// The generic path on (1)-(2) and its outcomes along (17) and the bump.
    planar: &'a Planar,
    planar17: ReferenceOutcome,
    planar_bump: ReferenceOutcome,
}

/// Grid points of a generic reference outcome where the inversion is regular (not failed, and
/// `sigma_rel` above the round-trip floor of the generic path): `tau^r` is defined there.
fn regular_points(o: &ReferenceOutcome) -> Vec<usize> {
    (0..o.times.len())
        .filter(|&i| {
            o.sigma_rel[i] >= crate::flat::model::ROUND_TRIP_MIN_SIGMA
                && !o.failed_times.contains(&o.times[i])
        })
        .collect()
}

/// What [`yaw_generic`] found along one reference.
struct YawFound {
    /// Largest `|tau^r - w^r|` (the Remark says `tau^r = psi^r'`, and `w = psi'` in the model).
    printed: f64,
    /// The same, each difference times `sigma_rel` at its point (see [`yaw_generic`]).
    printed_scaled: f64,
    /// Largest `|tau^r|`, `|w^r|`.
    scale: f64,
    /// Largest `|tau^r - tau_sym|` times `sigma_rel`, against the symbolic engine's torque on
    /// the hand-derived reference inputs (the second method).
    second_scaled: f64,
    points: usize,
}

/// Along a generic outcome of (1)-(2), over its regular grid points ([`YawFound`]). The
/// inversion solves the prolonged equations to a relative residual; its error in the unknowns
/// is that residual amplified by up to `1 / sigma_rel` (the inverse conditioning of the
/// prolonged Jacobian), so differences are compared after multiplying by `sigma_rel`: near a
/// singular time the tolerance widens as the inversion's own accuracy does.
fn yaw_generic<R: Reference>(
    p: &X4Params,
    o: &ReferenceOutcome,
    hand: &ReferenceInputs<'_, R>,
    tau: &Tape,
) -> YawFound {
    let pts = regular_points(o);
    let mut f = YawFound {
        printed: 0.0,
        printed_scaled: 0.0,
        scale: 0.0,
        second_scaled: 0.0,
        points: pts.len(),
    };
    for &i in &pts {
        let (tau_r, w_r, sigma) = (o.inputs[i][2], o.states[i][7], o.sigma_rel[i].min(1.0));
        f.printed = f.printed.max((tau_r - w_r).abs());
        f.printed_scaled = f.printed_scaled.max((tau_r - w_r).abs() * sigma);
        f.scale = f.scale.max(tau_r.abs()).max(w_r.abs());
        let sym = tau.eval(&yaw_vars(p, &hand.at(o.times[i])))[0];
        f.second_scaled = f.second_scaled.max((tau_r - sym).abs() * sigma);
    }
    f
}

fn yaw_claim(p: &X4Params, refs: &YawRefs<'_>, cfg: &RunConfig) -> crate::Result<Claim> {
    let mut c = claim(
        "flat.yaw-reference",
        "Sec. 5, Remark",
        "From the reference path, tau_psi^r = psi^r' (first derivative).",
    );
    let Some(tau) = model_yaw_torque(p) else {
        c.method = "The yaw rows of model (1)-(2) are not an integrator psi' = w followed by a row affine in tau_psi, so tau_psi^r cannot be solved for in closed form.".into();
        return Ok(c);
    };
    let (ob, o17) = (&refs.planar_bump, &refs.planar17);
    let opts = root_options();
    let (sb, s17) = (
        singular_points(&model_flat_map(p), refs.bump, &opts)?,
        singular_points(&model_flat_map(p), refs.r17, &opts)?,
    );
    let (ib, i17) = (
        ReferenceInputs::new(*p, refs.bump, &sb),
        ReferenceInputs::new(*p, refs.r17, &s17),
    );
    let tape = Tape::compile(std::slice::from_ref(&tau));
    let (fb, f17) = (
        yaw_generic(p, ob, &ib, &tape),
        yaw_generic(p, o17, &i17, &tape),
    );
    let (res_b, res_17) = (fb.printed, f17.printed);
    let (pts_b, pts_17) = (fb.points, f17.points);
    let second = fb.second_scaled.max(f17.second_scaled);
    let psi17 = regular_points(o17)
        .iter()
        .map(|&i| o17.states[i][6])
        .collect::<Vec<_>>();
    let psi17_var = psi17
        .iter()
        .map(|v| wrap_angle(v - psi17.first().copied().unwrap_or(0.0)).abs())
        .fold(0.0, f64::max);
    let n = cfg.pick(400, 100);
    let sim_printed = yaw_replay(p, &ib, &|r| {
        printed::yaw_torque_reference(r.psi_dot, r.psi_ddot)
    })?;
    let sim_model = yaw_replay(p, &ib, &|r| tape.eval(&yaw_vars(p, r))[0])?;
    let tol = AD_TOL * fb.scale.max(f17.scale).max(1.0);
    let agree = second <= tol;
    c.verdict = match (agree, fb.printed_scaled.max(f17.printed_scaled) <= tol) {
        (false, _) => Verdict::Inconclusive,
        (true, true) => Verdict::Holds,
        (true, false) => Verdict::Fails,
    };
    c.method = format!(
        "The generic flat path on model (1)-(2) with the flat outputs (x, y, z) (the prolonged equations inverted by Newton with exact jets, orders found from the model): along the curved point-to-point reference (psi^r varies) and along (17), both at z^r = 0, it gives the states, among them w^r = psi^r' (the model's psi row is psi' = w), and the torque tau_psi^r the model needs. The Remark's tau = psi^r' is compared with that tau_psi^r at the {pts_b} and {pts_17} regular grid points of the two references (sigma_rel >= {:.0e}), each difference times sigma_rel at its point (the inversion's accuracy degrades like 1 / sigma_rel near a singular time); tolerance {tol:.1e}. Second method, which must agree (else inconclusive): the symbolic engine's torque from the yaw rows of (1)-(2) (w' = psi^r'' solved for tau_psi) evaluated on the hand-derived reference inputs (largest scaled difference {:.1e}). Third, as evidence: the model integrated from the reference state under u = u^r, v = m g and each torque (Dormand-Prince 5(4)), max |psi - psi^r| over [0, T_f] on the curved reference, against {n} grid points.",
        crate::flat::model::ROUND_TRIP_MIN_SIGMA,
        second
    );
    c.evidence = json!({
        "max_residual_printed_bump": num(res_b),
        "max_residual_printed_r17": num(res_17),
        "regular_points_bump": pts_b,
        "regular_points_r17": pts_17,
        "max_scaled_generic_minus_symbolic_torque": num(second),
        "max_scaled_residual_printed": num(fb.printed_scaled.max(f17.printed_scaled)),
        "sim_max_yaw_error_printed": num(sim_printed),
        "sim_max_yaw_error_model": num(sim_model),
        "tolerance": tol,
        "r17_psi_r_variation": num(psi17_var),
        "tau_r_model": tau.to_plain(&yaw_names(false)),
        "tau_r_from_printed_10": printed_yaw_torque().map_or(Value::Null, |e| json!(e.to_plain(&["tau_psi".into(), "psi^r'".into()]))),
        "inversion_order_planar": refs.planar.pro.order(),
    });
    if c.verdict == Verdict::Fails {
        c.correction = Some(yaw_correction(
            &tau,
            res_b,
            sim_model,
            sim_printed,
            psi17_var,
            res_17,
        ));
    }
    c.details = vec![
        para("The torque that model (1)-(2) requires along a reference, from the symbolic engine:"),
        display(format!(r"\tau_\psi^r = {}", tau.to_latex(&yaw_names(true)))),
        para(format!(
            "Along the curved reference, from the generic inversion of (1)-(2): |tau_psi^r - psi^r'| up to {} rad/s^2; the model integrated under tau = psi^r' leaves psi^r by {} rad, under the model's tau_psi^r by {} rad. Along (17): difference {}, psi^r within {} rad of its first regular value.",
            fmt(res_b),
            fmt(sim_printed),
            fmt(sim_model),
            fmt(res_17),
            fmt(psi17_var),
        )),
    ];
    Ok(c)
}

fn yaw_correction(
    tau: &Expr,
    res_b: f64,
    sim_model: f64,
    sim_printed: f64,
    psi17_var: f64,
    res_17: f64,
) -> String {
    let from_10 = printed_yaw_torque()
        .map(|e| format!(" The same solve on the printed first-order yaw row psi' = tau_psi of (10) gives tau_psi^r = {}, the Remark's formula: (10) and model (1)-(2) differ in the order of the yaw equation.", e.to_plain(&["tau_psi".into(), "psi^r'".into()])))
        .unwrap_or_default();
    format!(
        "Model (1)-(2) requires tau_psi^r = {} (symbolic engine). It differs from psi^r' by up to {} rad/s^2 along the curved reference; the model integrated under it follows psi^r to {} rad, under psi^r' it drifts by {} rad.{from_10} Along (17) psi^r varies by {} rad at most and the two torques differ by {} at most{}.",
        tau.to_plain(&yaw_names(false)),
        fmt(res_b),
        fmt(sim_model),
        fmt(sim_printed),
        fmt(psi17_var),
        fmt(res_17),
        if res_17 <= AD_TOL {
            ", so (17) cannot tell them apart"
        } else {
            ""
        }
    )
}

// ----- plan.boundary ------------------------------------------------------------------------

/// Reference (17) for one `(p_d, T_f)` through the generic path.
struct Plan {
    pd: f64,
    tf: f64,
    out: ReferenceOutcome,
}

fn plans(g: &Flyer, grid: usize, seed: u64) -> crate::Result<Vec<Plan>> {
    PLANS
        .iter()
        .map(|&(pd, tf)| {
            let out = g.reference(&g.reference_17(pd, tf)?, grid, seed)?;
            Ok(Plan { pd, tf, out })
        })
        .collect()
}

/// One printed boundary condition of (17) against the reference's exact derivative.
struct Condition {
    /// The derivative, e.g. `x^(2)`, and the condition, e.g. `x^(2)(T_f)`.
    derivative: String,
    name: String,
    got: f64,
    printed: f64,
    met: bool,
}

/// `y_axis^(k)` at the start or end of a generic reference outcome.
fn boundary_value(o: &ReferenceOutcome, end: bool, axis: usize, k: usize) -> crate::Result<f64> {
    let b = if end {
        &o.boundary.end
    } else {
        &o.boundary.start
    };
    b.get(axis).and_then(|d| d.get(k)).copied().ok_or_else(|| {
        crate::Error::Internal(format!(
            "the generic reference outcome has no derivative of order {k} of output {axis}"
        ))
    })
}

fn boundary_conditions(o: &ReferenceOutcome, pd: f64, tf: f64) -> crate::Result<Vec<Condition>> {
    let mut out = Vec::new();
    for (k, v0, v1) in printed::BOUNDARY_17 {
        let tol = AD_TOL * (pd / tf.powi(k as i32)).max(1.0);
        for (axis, name) in [(0usize, "x"), (1, "y")] {
            for (at, end, v) in [("0", false, v0), ("T_f", true, v1)] {
                let (got, printed) = (boundary_value(o, end, axis, k)?, v * pd);
                out.push(Condition {
                    derivative: format!("{name}^({k})"),
                    name: format!("{name}^({k})({at})"),
                    got,
                    printed,
                    met: (got - printed).abs() <= tol,
                });
            }
        }
    }
    Ok(out)
}

/// The quintic of least degree meeting all six printed conditions of one axis, its largest
/// boundary error, and its coefficients in tau = t / T_f divided by p_d.
fn quintic_alternative() -> crate::Result<(f64, String)> {
    let z = vec![0.0, 0.0, 0.0];
    let q = PolynomialReference::hermite(T_F, std::slice::from_ref(&z), &[vec![P_D, 0.0, 0.0]])?;
    let (q0, q1) = (derivatives(&q, 0.0, 2), derivatives(&q, T_F, 2));
    let err = (0..3)
        .map(|k| {
            q0[0][k]
                .abs()
                .max((q1[0][k] - if k == 0 { P_D } else { 0.0 }).abs())
        })
        .fold(0.0, f64::max);
    let tau = Expr::var(0);
    let poly = q.coeffs[0]
        .iter()
        .enumerate()
        .fold(Expr::zero(), |acc, (k, c)| {
            // shown to 9 decimals: the solve leaves rounding in the last digits
            let c = (c / P_D * 1e9).round() / 1e9;
            let term = Expr::powi(tau.clone(), k as i32);
            if c < 0.0 {
                acc - Expr::cst(-c) * term
            } else {
                acc + Expr::cst(c) * term
            }
        });
    Ok((err, poly.to_plain(&["tau".into()])))
}

fn boundary_claim(o17: &ReferenceOutcome, plans: &[Plan]) -> crate::Result<Claim> {
    let mut c = claim(
        "plan.boundary",
        "Sec. 6, (17)",
        "Reference (17) satisfies x^r(0) = 0, x^r(T_f) = p_d, x^r'(0) = x^r'(T_f) = 0 and x^r''(0) = x^r''(T_f) = 0 (same for y^r).",
    );
    let conds = boundary_conditions(o17, P_D, T_F)?;
    let violated: Vec<String> = conds
        .iter()
        .filter(|k| !k.met)
        .map(|k| k.name.clone())
        .collect();
    let (dep, dep_rows) = boundary_dependence(plans)?;
    let (qerr, quintic) = quintic_alternative()?;
    c.verdict = if violated.is_empty() {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "The boundary derivatives of the generic reference analysis (the [reference] analysis of a model file: exact derivatives of (17) by Taylor jets at t = 0 and t = T_f, up to the order {} of the model's flat map) for p_d = {P_D} m, T_f = {T_F} s, compared with the printed conditions (tolerance {AD_TOL:.0e} times max(1, p_d / T_f^k)); repeated for {} (p_d, T_f) pairs.",
        o17.boundary
            .start
            .first()
            .map_or(0, |d| d.len().saturating_sub(1)),
        PLANS.len()
    );
    let v = |end: bool, axis: usize, k: usize| boundary_value(o17, end, axis, k).map(num);
    c.evidence = json!({
        "p_d": P_D, "t_f": T_F,
        "xddot_0": v(false, 0, 2)?, "xddot_tf": v(true, 0, 2)?,
        "yddot_0": v(false, 1, 2)?, "yddot_tf": v(true, 1, 2)?,
        "xdot_0": v(false, 0, 1)?, "xdot_tf": v(true, 0, 1)?,
        "x_0": v(false, 0, 0)?, "x_tf": v(true, 0, 0)?,
        "violated": violated.clone(),
        "dependence": dep,
        "quintic_max_boundary_error": num(qerr),
    });
    if c.verdict == Verdict::Fails {
        c.correction = Some(boundary_correction(&conds, &quintic, qerr));
    }
    c.details = boundary_details(&conds, dep_rows);
    Ok(c)
}

fn boundary_correction(conds: &[Condition], quintic: &str, qerr: f64) -> String {
    let met: Vec<String> = conds
        .iter()
        .filter(|k| k.met)
        .map(|k| k.name.clone())
        .collect();
    let bad: Vec<String> = conds
        .iter()
        .filter(|k| !k.met)
        .map(|k| format!("{} = {} (printed {})", k.name, fmt(k.got), fmt(k.printed)))
        .collect();
    format!(
        "(17) meets {} but not {} (m/s^k). The polynomial of least degree with all six conditions per axis, p_d ({quintic}) with tau = t / T_f (Hermite interpolation), meets them to {}.",
        if met.is_empty() {
            "none of the conditions".to_string()
        } else {
            met.join(", ")
        },
        bad.join(", "),
        fmt(qerr)
    )
}

fn boundary_details(conds: &[Condition], dep_rows: Vec<Vec<Vec<Inline>>>) -> Vec<Block> {
    let rows = conds
        .chunks(2)
        .map(|w| {
            row(vec![
                w[0].derivative.clone(),
                fmt(w[0].got),
                fmt(w[0].printed),
                fmt(w[1].got),
                fmt(w[1].printed),
            ])
        })
        .collect();
    vec![
        Block::Table {
            header: vec![
                "derivative".into(),
                "at 0".into(),
                "printed at 0".into(),
                "at T_f".into(),
                "printed at T_f".into(),
            ],
            rows,
        },
        para("Dependence on (p_d, T_f): x^r''(0) and x^r''(T_f), and x^r''(0) T_f^2 / p_d:"),
        Block::Table {
            header: vec![
                "p_d [m]".into(),
                "T_f [s]".into(),
                "x''(0)".into(),
                "x''(T_f)".into(),
                "x''(0) T_f^2 / p_d".into(),
            ],
            rows: dep_rows,
        },
    ]
}

/// Table rows of the report.
type Rows = Vec<Vec<Vec<Inline>>>;

fn boundary_dependence(plans: &[Plan]) -> crate::Result<(Vec<Value>, Rows)> {
    let mut dep = Vec::new();
    let mut rows = Vec::new();
    for pl in plans {
        let v = |end: bool, k: usize| boundary_value(&pl.out, end, 0, k);
        let (a, b) = (v(false, 2)?, v(true, 2)?);
        dep.push(json!({"p_d": pl.pd, "t_f": pl.tf, "xddot_0": num(a), "xddot_tf": num(b), "xdot_0": num(v(false, 1)?), "xdot_tf": num(v(true, 1)?)}));
        rows.push(row(vec![
            format!("{}", pl.pd),
            format!("{}", pl.tf),
            fmt(a),
            fmt(b),
            fmt(a * pl.tf * pl.tf / pl.pd),
        ]));
    }
    Ok((dep, rows))
}

// ----- plan.regular -------------------------------------------------------------------------

fn roots_json(r: &[Root], halve: bool) -> Value {
    Value::Array(
        r.iter()
            .map(|x| json!({"t": num(x.t), "multiplicity": if halve { x.multiplicity / 2 } else { x.multiplicity }}))
            .collect(),
    )
}

/// Roots of a squared quantity, with the multiplicity of the quantity (half).
fn show_roots(v: &[Root]) -> String {
    if v.is_empty() {
        return "none".into();
    }
    v.iter()
        .map(|x| format!("{} s (multiplicity {})", fmt(x.t), x.multiplicity / 2))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Singular times of the generic inversion, with the multiplicity of the zero of the
/// determinant of the prolonged Jacobian.
fn show_singular(v: &[SingularTime]) -> String {
    if v.is_empty() {
        return "none".into();
    }
    v.iter()
        .map(|x| format!("{} s (multiplicity {} of det)", fmt(x.t), x.multiplicity))
        .collect::<Vec<_>>()
        .join(", ")
}

fn times_json(v: &[SingularTime]) -> Value {
    json!(v.iter().map(|x| num(x.t)).collect::<Vec<_>>())
}

/// Do the generic inversion and the hand-derived flat map find the same singular times?
fn singular_agree(generic: &[SingularTime], hand: &[Root], tf: f64) -> bool {
    generic.len() == hand.len()
        && generic
            .iter()
            .zip(hand)
            .all(|(a, b)| (a.t - b.t).abs() <= SINGULAR_AGREE_RTOL * tf)
}

/// At each singular time, the model's `u^r` on the grid cells on either side (N): the sign
/// tells whether the continuation's `u^r` changes sign there.
fn u_either_side(o: &ReferenceOutcome, s: &SingularTime) -> (Option<f64>, Option<f64>) {
    let h = o.times.get(1).map_or(0.0, |t1| t1 - o.times[0]);
    let before = o.times.iter().rposition(|t| *t < s.t - 0.5 * h);
    let after = o.times.iter().position(|t| *t > s.t + 0.5 * h);
    (
        before.map(|i| o.inputs[i][0]),
        after.map(|i| o.inputs[i][0]),
    )
}

/// Evidence rows, table rows, plans with singular times, plans with them only at T_f/2.
type RegularDependence = (Vec<Value>, Vec<Vec<Vec<Inline>>>, usize, usize);

/// Singular times of the generic inversion and of the printed u^r for each `(p_d, T_f)` of
/// [`PLANS`]; how many plans have singular times, and how many only at T_f/2.
fn regular_dependence(plans: &[Plan]) -> crate::Result<RegularDependence> {
    let opts = root_options();
    let (mut dep, mut rows) = (Vec::new(), Vec::new());
    let (mut with_sing, mut at_half) = (0usize, 0usize);
    for pl in plans {
        let r = RationalPointToPoint {
            target: vec![pl.pd, pl.pd],
            t_final_s: pl.tf,
        };
        let s = &pl.out.singular_times;
        let sp = singular_points(&PrintedFlatMap { sign: 1.0 }, &r, &opts)?;
        if !s.is_empty() {
            with_sing += 1;
            at_half += usize::from(
                s.iter()
                    .all(|x| (x.t - 0.5 * pl.tf).abs() <= SINGULAR_AGREE_RTOL * pl.tf),
            );
        }
        dep.push(json!({"p_d": pl.pd, "t_f": pl.tf, "singular_times": times_json(s), "singular_times_printed": sp.iter().map(|x| num(x.t)).collect::<Vec<_>>()}));
        rows.push(row(vec![
            format!("{}", pl.pd),
            format!("{}", pl.tf),
            show_singular(s),
            show_roots(&sp),
        ]));
    }
    Ok((dep, rows, with_sing, at_half))
}

/// Singular times of the generic inversion along the usual alternatives with the same
/// endpoints.
fn regular_alternatives(
    g: &Flyer,
    bump: &PolynomialReference,
    grid: usize,
    seed: u64,
) -> crate::Result<Vec<(&'static str, Vec<SingularTime>)>> {
    let z = vec![0.0, 0.0, 0.0];
    let quintic = PolynomialReference::hermite(
        T_F,
        &[z.clone(), z.clone()],
        &[vec![P_D, 0.0, 0.0], vec![P_D, 0.0, 0.0]],
    )?;
    let cubic = PolynomialReference::hermite(
        T_F,
        &[vec![0.0, 0.0], vec![0.0, 0.0]],
        &[vec![P_D, 0.0], vec![P_D, 0.0]],
    )?;
    let sing = |r: &PolynomialReference| -> crate::Result<Vec<SingularTime>> {
        Ok(g.reference(&Flyer::polynomial_reference(r), grid, seed)?
            .singular_times)
    };
    Ok(vec![
        ("cubic rest-to-rest, diagonal", sing(&cubic)?),
        ("quintic rest-to-rest, diagonal", sing(&quintic)?),
        ("quintic + lateral bump", sing(bump)?),
    ])
}

/// What `plan.regular` rests on: the generic path along (17) and the hand-derived flat map's
/// roots (second method).
struct Regular<'a> {
    o17: &'a ReferenceOutcome,
    hand: &'a [Root],
    printed: &'a [Root],
}

fn regular_claim(
    g: &Flyer,
    reg: &Regular<'_>,
    plans: &[Plan],
    bump: &PolynomialReference,
    cfg: &RunConfig,
) -> crate::Result<Claim> {
    let mut c = claim(
        "plan.regular",
        "Sec. 5-6",
        "Reference (17) is a regular trajectory: u^r != 0 along it, as (11)-(12) require.",
    );
    let sing = &reg.o17.singular_times;
    let (dep, dep_rows, with_sing, at_half) = regular_dependence(plans)?;
    let alternatives = regular_alternatives(g, bump, reg.o17.times.len() - 1, cfg.seed)?;
    let agree = singular_agree(sing, reg.hand, T_F);
    c.verdict = if !agree {
        Verdict::Inconclusive
    } else if sing.is_empty() {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "The generic reference analysis of a model file ([reference]) on model (15) with the flat outputs (x, y) and (17) (p_d = {P_D} m, T_f = {T_F} s), and {} other (p_d, T_f) pairs: the model's flat map by Newton on the prolonged equations along the reference on a grid of {} cells, singular where the prolonged Jacobian is (local minima of sigma_min / sigma_max that reach {:.0e}, refined by golden section, ends included; multiplicity of the zero of its determinant); found: {}. Second method, which must agree (else the verdict is left open): the roots on [0, T_f] of x^r''^2 + y^r''^2, where the hand-derived flat map u^r = m sqrt(x^r''^2 + y^r''^2) vanishes, by bracketing on a grid of {} cells and bisection on exact jets (multiplicity of u^r half that of its square): {}; {}. The printed u^r = sqrt((x^r')^2 + (y^r')^2) is treated the same way.",
        PLANS.len() - 1,
        reg.o17.times.len().saturating_sub(1),
        crate::flat::inversion::RANK_REL_TOL,
        show_singular(sing),
        root_options().grid,
        show_roots(reg.hand),
        if agree {
            "the two methods agree"
        } else {
            "the two methods disagree, so the verdict is left open"
        }
    );
    let sides: Vec<Value> = sing
        .iter()
        .map(|s| {
            let (a, b) = u_either_side(reg.o17, s);
            json!({"t": num(s.t), "u_before": a.map_or(Value::Null, num), "u_after": b.map_or(Value::Null, num)})
        })
        .collect();
    c.evidence = json!({
        "p_d": P_D, "t_f": T_F,
        "singular_times": times_json(sing),
        "singular_multiplicities": sing.iter().map(|x| x.multiplicity).collect::<Vec<_>>(),
        "singular_times_generic": times_json(sing),
        "singular_multiplicities_generic": sing.iter().map(|x| x.multiplicity).collect::<Vec<_>>(),
        "singular_times_hand_derived": reg.hand.iter().map(|x| num(x.t)).collect::<Vec<_>>(),
        "singular_multiplicities_hand_derived": reg.hand.iter().map(|x| x.multiplicity / 2).collect::<Vec<_>>(),
        "methods_agree": agree,
        "u_r_either_side": sides,
        "singular_times_printed": reg.printed.iter().map(|x| num(x.t)).collect::<Vec<_>>(),
        "singular_multiplicities_printed": reg.printed.iter().map(|x| x.multiplicity / 2).collect::<Vec<_>>(),
        "roots_of_square": roots_json(reg.hand, false),
        "dependence": dep,
        "alternatives": alternatives.iter().map(|(name, s)| json!({"reference": name, "singular_times": times_json(s), "multiplicities": s.iter().map(|x| x.multiplicity).collect::<Vec<_>>()})).collect::<Vec<_>>(),
    });
    if c.verdict == Verdict::Fails {
        c.correction = Some(regular_correction(reg, (with_sing, at_half), &alternatives));
    }
    c.details = regular_details(dep_rows, &alternatives);
    Ok(c)
}

fn regular_details(
    dep_rows: Vec<Vec<Vec<Inline>>>,
    alternatives: &[(&str, Vec<SingularTime>)],
) -> Vec<Block> {
    let alt_rows = alternatives
        .iter()
        .map(|(name, s)| row(vec![name.to_string(), show_singular(s)]))
        .collect();
    vec![
        para("Singular times (s) of the model's inversion and of the printed u^r, per (p_d, T_f):"),
        Block::Table {
            header: vec![
                "p_d [m]".into(),
                "T_f [s]".into(),
                "model (generic inversion)".into(),
                "printed u^r = 0".into(),
            ],
            rows: dep_rows,
        },
        para(format!(
            "Usual alternatives from (0, 0) to (p_d, p_d) = ({P_D}, {P_D}) m in T_f = {T_F} s, singular times of the model's inversion:"
        )),
        Block::Table {
            header: vec!["reference".into(), "singular times".into()],
            rows: alt_rows,
        },
        Block::Figure("flat-ur".into()),
    ]
}

/// What the grid values either side of each singular time show about the sign of `u^r`.
fn sign_sentence(o: &ReferenceOutcome) -> String {
    o.singular_times
        .iter()
        .map(|s| match u_either_side(o, s) {
            (Some(a), Some(b)) => format!(
                "at {} s u^r goes from {} N to {} N on the neighbouring grid cells ({})",
                fmt(s.t),
                fmt(a),
                fmt(b),
                if a * b < 0.0 {
                    "it changes sign"
                } else {
                    "it keeps its sign"
                }
            ),
            _ => format!("{} s is at an end of the horizon", fmt(s.t)),
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn regular_correction(
    reg: &Regular<'_>,
    (with_sing, at_half): (usize, usize),
    alternatives: &[(&str, Vec<SingularTime>)],
) -> String {
    let regular: Vec<&str> = alternatives
        .iter()
        .filter(|a| a.1.is_empty())
        .map(|a| a.0)
        .collect();
    let singular: Vec<String> = alternatives
        .iter()
        .filter(|a| !a.1.is_empty())
        .map(|a| format!("{} ({})", a.0, show_singular(&a.1)))
        .collect();
    format!(
        "Along (17) the model's inversion is singular at t = {} (u^r = 0: the hand-derived map's roots {}); {}. {with_sing} of the {} (p_d, T_f) pairs tried have singular times, {at_half} of them only at T_f/2. The printed u^r vanishes at {}. Of the other references with the same endpoints, {} {}.",
        show_singular(&reg.o17.singular_times),
        show_roots(reg.hand),
        sign_sentence(reg.o17),
        PLANS.len(),
        show_roots(reg.printed),
        if singular.is_empty() {
            "none is singular".to_string()
        } else {
            format!("{} are singular too", singular.join(", "))
        },
        if regular.is_empty() {
            "and none is regular".to_string()
        } else {
            format!(
                "and {} has no singular time (tracking.corrected uses it)",
                regular.join(", ")
            )
        }
    )
}

// ----- tracking.corrected -------------------------------------------------------------------

/// `min |u^r|` of the model's inversion over the grid of a generic reference outcome (N).
fn min_abs_u(o: &ReferenceOutcome) -> f64 {
    o.inputs
        .iter()
        .map(|u| u[0].abs())
        .fold(f64::INFINITY, f64::min)
}

/// Choose the lateral bump height (m) from 16 candidates up to 2 p_d by `min |u^r|` of the
/// generic inversion along each.
fn best_bump(g: &Flyer, grid: usize, seed: u64) -> crate::Result<(f64, Vec<(f64, f64)>)> {
    let mut table = Vec::new();
    for k in 1..=16 {
        let h = 0.125 * k as f64 * P_D;
        let r = Flyer::polynomial_reference(&lateral_bump_reference(P_D, T_F, h)?);
        table.push((h, min_abs_u(&g.reference(&r, grid, seed)?)));
    }
    // min |u^r| levels off as the bump grows: take the smallest height within 1 % of the best.
    let top = table.iter().fold(f64::NEG_INFINITY, |m, e| m.max(e.1));
    let h = table
        .iter()
        .find(|e| e.1 >= 0.99 * top)
        .map_or(P_D, |e| e.0);
    Ok((h, table))
}

/// `|e(T_f)|`, or the escape time for a run stopped when it left the reference.
fn final_label(run: &Run) -> String {
    match run.escaped_at {
        Some(t) => format!("left at t = {} s", fmt(t)),
        None => fmt(run.final_error()),
    }
}

fn err_series(run: &Run, label: &str, style: SeriesStyle) -> Series {
    Series {
        label: label.into(),
        points: run
            .times
            .iter()
            .zip(&run.error)
            .map(|(t, e)| (*t, *e))
            .collect(),
        style,
    }
}

fn path_series(run: &Run, label: &str, style: SeriesStyle) -> Series {
    Series {
        label: label.into(),
        points: run.states.iter().map(|s| (s[0], s[2])).collect(),
        style,
    }
}

/// The references and laws of `tracking.corrected`.
struct Setup<'a, R: Reference> {
    p: X4Params,
    r17: &'a RationalPointToPoint,
    sing: &'a [Root],
    sing_printed: &'a [Root],
    bump: &'a R,
    /// The printed (16) with the sign `+`, for the figure of `u^r`.
    claim16: Parametrization,
    bump_h: (f64, Vec<(f64, f64)>),
    /// The generic path along (17) and along the curved reference.
    l17: &'a Laws<'a>,
    lbump: &'a Laws<'a>,
    /// The generic path on (1)-(2), for the Remark's yaw loop.
    yaw: &'a YawRefs<'a>,
}

impl<'a, R: Reference> Setup<'a, R> {
    fn on17(&self, law: Law, gains: Gains, delta: f64) -> Tracker<'a, RationalPointToPoint> {
        Tracker {
            inputs: ReferenceInputs::new(self.p, self.r17, self.sing),
            law,
            gains,
            delta,
        }
    }
}

/// The corrected law (symbolic engine, [`Flyer::corrected_law`]) simulated by the generic
/// tracking path from `errors`.
fn corrected_sim(
    laws: &Laws<'_>,
    gains: (f64, f64, f64),
    errors: &[[f64; 4]],
    tag: &str,
) -> crate::Result<Vec<Run>> {
    let law = laws.g.corrected_law(gains, laws.mass, errors)?;
    let o = laws.simulate(&law);
    Ok(o.runs
        .iter()
        .map(|run| run_of(run, laws.out, tag, Yaw::Input(1)))
        .collect())
}

/// The Remark's yaw loop ([`Planar::yaw_loop_law`]) along (17), simulated by the generic
/// tracking path on (1)-(2) from `errors`.
fn yaw_sim<R: Reference>(s: &Setup<'_, R>, errors: &[[f64; 4]]) -> crate::Result<Vec<Run>> {
    let y = s.yaw;
    let law = y
        .planar
        .yaw_loop_law((K1, K2, DELTA), (YAW.k1, YAW.k2), s.p.mass_kg, errors)?;
    let spec = Planar::spec(y.spec17);
    let o = tracking_outcome(&y.planar.sys, &y.planar.pro, &spec, &law, &y.planar17);
    Ok(o.runs
        .iter()
        .zip(INITIAL_ERRORS)
        .map(|(run, (name, _))| {
            run_of(
                run,
                &y.planar17,
                &format!("yaw loop, {name}"),
                Yaw::State(6),
            )
        })
        .collect())
}

/// The runs from each initial error: printed, corrected, the Remark's yaw loop and the exact
/// flat inverse on (17), and the corrected law on the curved reference.
struct Runs<'a> {
    printed: &'a [Run],
    corr: Vec<Run>,
    yaw: Vec<Run>,
    finv: Vec<Run>,
    onbump: Vec<Run>,
}

fn corrected_runs<'a, R: Reference>(
    s: &Setup<'_, R>,
    printed: &'a [Run],
    cfg: &RunConfig,
) -> crate::Result<Runs<'a>> {
    let n_out = cfg.pick(500, 200);
    let gains = Gains::uniform(K1, K2);
    let flat_inv = s.on17(Law::FlatInverse, gains, DELTA);
    let ne = INITIAL_ERRORS.len();
    let errors = initial_errors();
    let jobs: Vec<crate::Result<Vec<Run>>> = crate::parallel::map(ne + 3, |j| {
        if j == ne + 2 {
            return yaw_sim(s, &errors);
        }
        if j == ne {
            return corrected_sim(s.l17, (K1, K2, DELTA), &errors, "corrected");
        }
        if j == ne + 1 {
            return corrected_sim(s.lbump, (K1, K2, 0.0), &errors, "corrected on bump ref.");
        }
        let (name, e0) = INITIAL_ERRORS[j];
        Ok(vec![simulate_tracker(
            &flat_inv,
            e0,
            n_out,
            H_MAX,
            &format!("flat inverse, {name}"),
        )?])
    });
    let mut runs: Vec<Vec<Run>> = jobs.into_iter().collect::<crate::Result<_>>()?;
    let yaw = runs.pop().unwrap_or_default();
    let onbump = runs.pop().unwrap_or_default();
    let corr = runs.pop().unwrap_or_default();
    let finv = runs.into_iter().flatten().collect::<Vec<Run>>();
    Ok(Runs {
        printed,
        corr,
        yaw,
        finv,
        onbump,
    })
}

impl Runs<'_> {
    fn laws(&self, i: usize) -> [(&'static str, &Run); 5] {
        [
            ("printed", &self.printed[i]),
            ("corrected", &self.corr[i]),
            ("yaw loop (Remark)", &self.yaw[i]),
            ("exact flat inverse", &self.finv[i]),
            ("corrected, bump ref.", &self.onbump[i]),
        ]
    }
    fn table(&self) -> (Vec<Vec<Vec<Inline>>>, Vec<Value>) {
        let (mut rows, mut ev) = (Vec::new(), Vec::new());
        for (i, (name, e0)) in INITIAL_ERRORS.iter().enumerate() {
            for (law, run) in self.laws(i) {
                rows.push(row(vec![
                    name.to_string(),
                    law.into(),
                    fmt(run.max_error()),
                    final_label(run),
                    fmt(run.max_dpsi),
                    fmt(run.max_yaw_rate()),
                ]));
                ev.push(json!({"initial_error": e0.to_vec(), "law": law, "max_error": num(run.max_error()), "final_error": num(run.final_error()), "escaped_at": run.escaped_at.map_or(Value::Null, num), "max_abs_dpsi": num(run.max_dpsi), "max_yaw_rate": num(run.max_yaw_rate())}));
            }
        }
        (rows, ev)
    }
}

fn finals(runs: &[Run]) -> String {
    runs.iter().map(final_label).collect::<Vec<_>>().join(", ")
}

/// The initial errors (names) from which a run converged.
fn recovered(runs: &[Run]) -> Vec<&'static str> {
    runs.iter()
        .zip(INITIAL_ERRORS)
        .filter(|(r, (_, e0))| converged(r, *e0))
        .map(|(_, (n, _))| n)
        .collect()
}

/// Dependence on delta of the corrected law on (17) from the antisymmetric error.
fn delta_dependence<R: Reference>(s: &Setup<'_, R>) -> crate::Result<Vec<Run>> {
    let e_asym = INITIAL_ERRORS[1].1;
    let runs: Vec<crate::Result<Vec<Run>>> = crate::parallel::map(DELTAS.len(), |i| {
        corrected_sim(s.l17, (K1, K2, DELTAS[i]), &[e_asym], "delta")
    });
    Ok(runs
        .into_iter()
        .collect::<crate::Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect())
}

/// Dependence on the gains of the corrected law on the curved reference and on (17), from the
/// antisymmetric error.
fn gain_dependence<R: Reference>(s: &Setup<'_, R>) -> crate::Result<Vec<(Run, Run)>> {
    let e_asym = INITIAL_ERRORS[1].1;
    let runs: Vec<crate::Result<Option<(Run, Run)>>> = crate::parallel::map(GAIN_SET.len(), |i| {
        let (k1, k2) = GAIN_SET[i];
        let a = corrected_sim(s.lbump, (k1, k2, 0.0), &[e_asym], "gains")?;
        let b = corrected_sim(s.l17, (k1, k2, DELTA), &[e_asym], "gains")?;
        Ok(a.into_iter().zip(b).next())
    });
    Ok(runs
        .into_iter()
        .collect::<crate::Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect())
}

/// `Some(true)` when `v` increases, `Some(false)` when it decreases (weakly, over all entries),
/// `None` otherwise.
fn monotone(v: &[f64]) -> Option<bool> {
    if v.windows(2).all(|w| w[1] >= w[0]) {
        Some(true)
    } else if v.windows(2).all(|w| w[1] <= w[0]) {
        Some(false)
    } else {
        None
    }
}

/// Scans of the corrected law on (17) (away from its singular times), the exact flat inverse
/// on (17), and the corrected law on the curved reference, against the decoupled dynamics.
struct Linearizations {
    corrected: Scan,
    flat_inverse: Scan,
    bump: Scan,
    eigenvalues: Vec<(f64, f64)>,
}

fn linearizations<R: Reference>(
    s: &Setup<'_, R>,
    cfg: &RunConfig,
) -> crate::Result<Linearizations> {
    let g = Gains::uniform(K1, K2);
    let target = second_order_error_matrix(&[(K1, K2), (K1, K2)]);
    let sing_t = s.l17.singular();
    let corrected = s.l17.at_reference(&s.l17.corrected((K1, K2, DELTA))?);
    let bump = s.lbump.at_reference(&s.lbump.corrected((K1, K2, 0.0))?);
    let at = |t: f64| {
        corrected
            .iter()
            .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
            .map(|l| eigenvalues(&l.jacobian))
            .unwrap_or_default()
    };
    Ok(Linearizations {
        corrected: scan(&corrected, &sing_t, SKIP_WINDOW, Some(&target)),
        flat_inverse: linearization_scan(
            &s.on17(Law::FlatInverse, g, DELTA),
            cfg.pick(200, 50),
            &sing_t,
            SKIP_WINDOW,
            Some(&target),
        ),
        bump: scan(&bump, &[], 0.0, Some(&target)),
        eigenvalues: at(0.3 * T_F),
    })
}

/// The exact flat inverse's linearization `A(t)` (the hand-written [`Law::FlatInverse`]) at
/// `n - 1` interior times of `(0, T_f)`, skipping `window` around the times in `skip`.
fn linearization_scan<R: Reference>(
    tr: &Tracker<'_, R>,
    n: usize,
    skip: &[f64],
    window: f64,
    target: Option<&DMatrix<f64>>,
) -> Scan {
    let tf = tr.inputs.reference.t_final();
    let at: Vec<LawAtReference> = (1..n)
        .map(|i| tf * i as f64 / n as f64)
        .map(|t| {
            let (jacobian, d) = tr.error_linearization(t);
            LawAtReference {
                t,
                defect: vec![d],
                jacobian,
            }
        })
        .collect();
    scan(&at, skip, window, target)
}

/// Largest |derivative of order 1, 2| of a reference at its two ends, and the largest
/// endpoint error against (0, 0) and (p_d, p_d).
fn rest_at_ends<R: Reference>(r: &R) -> (f64, f64) {
    let (a, b) = (derivatives(r, 0.0, 2), derivatives(r, r.t_final(), 2));
    let mut rest = 0.0_f64;
    let mut ends = 0.0_f64;
    for i in 0..r.dim() {
        rest = rest
            .max(a[i][1].abs())
            .max(a[i][2].abs())
            .max(b[i][1].abs())
            .max(b[i][2].abs());
        ends = ends.max(a[i][0].abs()).max((b[i][0] - P_D).abs());
    }
    (rest, ends)
}

fn is_hurwitz_solution(sc: &Scan) -> bool {
    sc.defect <= DEFECT_TOL && sc.abscissa_max < -HURWITZ_MARGIN
}

fn summary<R: Reference>(
    s: &Setup<'_, R>,
    runs: &Runs<'_>,
    lin: &Linearizations,
    min_u_bump: f64,
) -> String {
    let law = if is_hurwitz_solution(&lin.corrected) {
        format!(
            "has the reference as a solution and a Hurwitz linearization away from it ({})",
            scan_numbers(&lin.corrected)
        )
    } else {
        format!(
            "does not have the reference as a solution with a Hurwitz linearization ({})",
            scan_numbers(&lin.corrected)
        )
    };
    let count = |r: &[Run]| {
        format!(
            "{} of {} reduced tenfold",
            recovered(r).len(),
            INITIAL_ERRORS.len()
        )
    };
    format!(
        "Along (17) (p_d = {P_D} m, T_f = {T_F} s) the model's inversion is singular (u^r = 0) at t = {}. The law rebuilt from the model (the model's flat map for u^r, psi^r; (Delta u, Delta psi) = m M^+ nu with M the symbolic engine's Jacobian of (15) and M^+ its symbolic damped inverse, delta = {DELTA} N; simulated by the generic tracking path) {law}; from the {} initial errors its final errors are [{}] m ({}). The Remark's yaw loop with the model's tau_psi^r: [{}] m ({}). Exact inversion through the flat map: [{}] m ({}, yaw rate up to {} rad/s). Along a curved reference with the same endpoints (lateral bump h = {} m, min |u^r| = {} N, singular times: {}) the corrected law with the exact inverse gives [{}] m.",
        show_singular(&s.l17.out.singular_times),
        INITIAL_ERRORS.len(),
        finals(&runs.corr),
        count(&runs.corr),
        finals(&runs.yaw),
        count(&runs.yaw),
        finals(&runs.finv),
        count(&runs.finv),
        fmt(runs.finv.iter().map(Run::max_yaw_rate).fold(0.0, f64::max)),
        fmt(s.bump_h.0),
        fmt(min_u_bump),
        show_singular(&s.lbump.out.singular_times),
        finals(&runs.onbump)
    )
}

fn corrected_analysis<R: Reference>(
    s: &Setup<'_, R>,
    printed_runs: &[Run],
    cfg: &RunConfig,
) -> crate::Result<(Analysis, Vec<Figure>)> {
    let runs = corrected_runs(s, printed_runs, cfg)?;
    let deltas = delta_dependence(s)?;
    let gains = gain_dependence(s)?;
    let lin = linearizations(s, cfg)?;
    let min_u_bump = min_abs_u(s.lbump.out);
    let max_u17 = s
        .l17
        .out
        .inputs
        .iter()
        .map(|u| u[0].abs())
        .fold(0.0, f64::max);
    let (table_rows, ev_runs) = runs.table();
    let summary = summary(s, &runs, &lin, min_u_bump);
    let evidence = corrected_evidence(
        s,
        &lin,
        ev_runs,
        &deltas,
        &gains,
        (min_u_bump, max_u17),
        cfg,
    );
    let mut details = vec![
        para(format!(
            "Numbers used: m = {} kg, p_d = {P_D} m, T_f = {T_F} s, gains k1 = {K1}, k2 = {K2} on both axes, regularization delta = {DELTA} N (the corrected law's inverse is the damped inverse M^T (M M^T + delta^2 I)^-1, which equals M^-1 for delta = 0; along a singular direction with singular value sigma it acts as sigma/(sigma^2 + delta^2) <= 1/(2 delta) instead of 1/sigma), yaw-loop gains k1 = {}, k2 = {}. Initial errors (Dx, Dx', Dy, Dy') are listed in the table.",
            s.p.mass_kg, YAW.k1, YAW.k2
        )),
        para(
            "Position error (m) and largest yaw deviation |psi - psi^r| (rad) per law and initial error:",
        ),
        Block::Table {
            header: vec![
                "initial error".into(),
                "law".into(),
                "max |e|".into(),
                "|e(T_f)|".into(),
                "max |Delta psi|".into(),
                "max |psi'| [rad/s]".into(),
            ],
            rows: table_rows,
        },
    ];
    details.extend(law_paragraphs(s, &runs, &lin, max_u17));
    details.extend(delta_blocks(&deltas));
    details.extend(bump_blocks(s, &lin, &gains, min_u_bump));
    let figures = figures(s, &runs);
    Ok((
        Analysis {
            id: "tracking.corrected".into(),
            summary,
            evidence,
            details,
        },
        figures,
    ))
}

fn corrected_evidence<R: Reference>(
    s: &Setup<'_, R>,
    lin: &Linearizations,
    ev_runs: Vec<Value>,
    deltas: &[Run],
    gains: &[(Run, Run)],
    (min_u_bump, max_u17): (f64, f64),
    cfg: &RunConfig,
) -> Value {
    let ev_delta: Vec<Value> = DELTAS.iter().zip(deltas).map(|(d, run)| json!({"delta": d, "max_error": num(run.max_error()), "final_error": num(run.final_error()), "escaped_at": run.escaped_at.map_or(Value::Null, num), "max_abs_dpsi": num(run.max_dpsi)})).collect();
    let ev_gain: Vec<Value> = GAIN_SET.iter().zip(gains).map(|((k1, k2), (a, b))| json!({"k1": k1, "k2": k2, "bump_final_error": num(a.final_error()), "bump_escaped_at": a.escaped_at.map_or(Value::Null, num), "r17_max_error": num(b.max_error()), "r17_final_error": num(b.final_error()), "r17_escaped_at": b.escaped_at.map_or(Value::Null, num)})).collect();
    let (rest, ends) = rest_at_ends(s.bump);
    json!({
        "p_d": P_D, "t_f": T_F, "k1": K1, "k2": K2, "delta": DELTA, "yaw_k1": YAW.k1, "yaw_k2": YAW.k2, "mass": s.p.mass_kg,
        "initial_errors": INITIAL_ERRORS.iter().map(|(n, e)| json!({"name": n, "error": e.to_vec()})).collect::<Vec<_>>(),
        "singular_times": times_json(&s.l17.out.singular_times),
        "singular_times_printed": s.sing_printed.iter().map(|r| num(r.t)).collect::<Vec<_>>(),
        "corrected_abscissa_max": num(lin.corrected.abscissa_max), "corrected_abscissa_min": num(lin.corrected.abscissa_min), "corrected_defect": num(lin.corrected.defect),
        "corrected_minus_decoupled": num(lin.corrected.vs_target),
        "flat_inverse_minus_decoupled": num(lin.flat_inverse.vs_target),
        "corrected_eigenvalues_at_0.3tf": lin.eigenvalues.iter().map(|e| json!([num(e.0), num(e.1)])).collect::<Vec<_>>(),
        "bump_height": s.bump_h.0,
        "bump_height_table": s.bump_h.1.iter().map(|(h, m)| json!({"h": h, "min_abs_u_r": num(*m)})).collect::<Vec<_>>(),
        "bump_min_abs_u_r": num(min_u_bump),
        "bump_abscissa_max": num(lin.bump.abscissa_max), "bump_defect": num(lin.bump.defect),
        "bump_singular_times": times_json(&s.lbump.out.singular_times),
        "bump_max_abs_end_derivative": num(rest), "bump_max_endpoint_error": num(ends),
        "runs": ev_runs,
        "r17_max_abs_u_r": num(max_u17),
        "delta_dependence": ev_delta,
        "gain_dependence": ev_gain,
        "integrator": format!("Dormand-Prince 5(4) (crate::sim), rtol {:.0e}, atol {:.0e}; the printed and corrected laws and the yaw loop (on (1)-(2)) by the generic tracking path at the {} times of the reference grid (steps <= one grid cell); the exact flat inverse with steps <= {H_MAX} s at {} output times over [0, T_f]", crate::flat::tracking::SIM_RTOL, crate::flat::tracking::SIM_ATOL, s.l17.out.times.len(), cfg.pick(500, 200) + 1),
    })
}

fn law_paragraphs<R: Reference>(
    s: &Setup<'_, R>,
    runs: &Runs<'_>,
    lin: &Linearizations,
    max_u17: f64,
) -> Vec<Block> {
    let (_, det) = symbolic_inverse(&symbolic_m());
    let det_at_zero = det.eval(&at_inputs(0.0, 0.3));
    let yaw_dpsi = runs.yaw.iter().map(|r| r.max_dpsi).fold(0.0, f64::max);
    let list = |v: Vec<&str>| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.join("; ")
        }
    };
    vec![
        para(format!(
            "The Jacobian-based law uses the linearization about the reference; along (17) |u^r| never exceeds {} N (a reference acceleration of {} m/s^2), and it vanishes at the singular times. Converged (tenfold reduction, never left the reference): {}. The exact flat inverse, whose linearization equals Delta'' = -k1 Delta' - k2 Delta to {} away from the singular times, converged from: {} (largest yaw rate {} rad/s).",
            fmt(max_u17),
            fmt(max_u17 / s.p.mass_kg),
            list(recovered(&runs.corr)),
            fmt(lin.flat_inverse.vs_target),
            list(recovered(&runs.finv)),
            fmt(runs.finv.iter().map(Run::max_yaw_rate).fold(0.0, f64::max)),
        )),
        para(format!(
            "The corrected gain m M^-1 (flat.inverse) has det(M) = {} in its denominator, {} at u = 0. The Remark's yaw-torque loop (yaw as a state of model (2), tau = tau_psi^r - k1 Delta psi' - k2 Delta psi with the model's tau_psi^r of flat.yaw-reference) keeps psi within {} rad of psi^r; it converged from: {}.",
            det.to_plain(&names15(false)),
            fmt(det_at_zero),
            fmt(yaw_dpsi),
            list(recovered(&runs.yaw)),
        )),
    ]
}

fn delta_blocks(deltas: &[Run]) -> Vec<Block> {
    let rows = DELTAS
        .iter()
        .zip(deltas)
        .map(|(d, run)| {
            row(vec![
                fmt(*d),
                fmt(1.0 / (2.0 * d)),
                fmt(run.max_error()),
                final_label(run),
                fmt(run.max_dpsi),
            ])
        })
        .collect();
    let trend = |v: Vec<f64>, what: &str| match monotone(&v) {
        Some(true) => format!("{what} grows with delta"),
        Some(false) => format!("{what} shrinks as delta grows"),
        None => format!("{what} is not monotone in delta"),
    };
    vec![
        para(format!(
            "Dependence on delta (antisymmetric initial error, (17)): {}; {}.",
            trend(
                deltas.iter().map(Run::final_error).collect(),
                "the final error"
            ),
            trend(
                deltas.iter().map(|r| r.max_dpsi).collect(),
                "the largest yaw deviation"
            ),
        )),
        Block::Table {
            header: vec![
                "delta [N]".into(),
                "max gain 1/(2 delta)".into(),
                "max |e|".into(),
                "|e(T_f)|".into(),
                "max |Delta psi|".into(),
            ],
            rows,
        },
    ]
}

fn bump_blocks<R: Reference>(
    s: &Setup<'_, R>,
    lin: &Linearizations,
    gains: &[(Run, Run)],
    min_u_bump: f64,
) -> Vec<Block> {
    let (rest, ends) = rest_at_ends(s.bump);
    let rows = GAIN_SET
        .iter()
        .zip(gains)
        .map(|((k1, k2), (a, b))| {
            row(vec![
                format!("({k1}, {k2})"),
                final_label(a),
                fmt(b.max_error()),
                final_label(b),
            ])
        })
        .collect();
    let tracked = if s.lbump.out.singular_times.is_empty() && is_hurwitz_solution(&lin.bump) {
        format!(
            "No singular time is found along it, and with the exact inverse (delta = 0) it is a solution of the closed loop with a Hurwitz linearization ({}).",
            scan_numbers(&lin.bump)
        )
    } else {
        format!(
            "Singular times along it: {}; {}.",
            show_singular(&s.lbump.out.singular_times),
            scan_numbers(&lin.bump)
        )
    };
    vec![
        para(format!(
            "A reference with the same endpoints (largest endpoint error {}, largest first or second derivative at the ends {}): the quintic rest-to-rest profile along the diagonal plus a lateral bump h 16 tau^2 (1 - tau)^2 along (1, -1)/sqrt 2; the height is the smallest of 16 candidates up to 2 p_d whose min |u^r| is within 1 % of the best (h = {} m gives {} N; table in the evidence). {tracked}",
            fmt(ends),
            fmt(rest),
            fmt(s.bump_h.0),
            fmt(min_u_bump)
        )),
        para("Dependence on the gains (antisymmetric initial error):"),
        Block::Table {
            header: vec![
                "(k1, k2)".into(),
                "bump ref. |e(T_f)|".into(),
                "(17) max |e|".into(),
                "(17) |e(T_f)|".into(),
            ],
            rows,
        },
        Block::Figure("fig5-tracking-path".into()),
        Block::Figure("fig6-yaw".into()),
        Block::Figure("flat-tracking-error".into()),
        Block::Figure("flat-ur".into()),
    ]
}

/// The antisymmetric initial error: the case that exposes the singularity.
const SHOWN: usize = 1;

fn figures<R: Reference>(s: &Setup<'_, R>, runs: &Runs<'_>) -> Vec<Figure> {
    let vl: Vec<(f64, String)> = s
        .l17
        .singular()
        .into_iter()
        .map(|t| (t, "u^r = 0".to_string()))
        .collect();
    vec![
        fig_path(s, runs),
        fig_yaw(s, runs, &vl),
        fig_error(runs, &vl),
        fig_thrust(s, &vl),
    ]
}

fn ref_path<R: Reference + ?Sized>(r: &R) -> Series {
    Series {
        label: "reference".into(),
        points: (0..=200)
            .map(|k| {
                let d = derivatives(r, r.t_final() * k as f64 / 200.0, 0);
                (d[0][0], d[1][0])
            })
            .collect(),
        style: SeriesStyle::Dashed,
    }
}

fn xy_panel(title: &str, series: Vec<Series>) -> LinePlot {
    LinePlot {
        title: title.into(),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        series,
        equal_aspect: true,
        ..Default::default()
    }
}

fn fig_path<R: Reference>(s: &Setup<'_, R>, runs: &Runs<'_>) -> Figure {
    let i = SHOWN;
    let p17 = ref_path(s.r17);
    Figure {
        name: "fig5-tracking-path".into(),
        caption: format!(
            "Toolkit's Fig. 5: path in the x-y plane from the antisymmetric initial error {:?}, p_d = {P_D} m, T_f = {T_F} s. Top: reference (17) with the corrected law, the Remark's yaw loop and the exact flat inverse; middle: the printed law; bottom: the corrected law on the curved reference with the same endpoints.",
            INITIAL_ERRORS[i].1
        ),
        plot: Plot::Panels(vec![
            xy_panel(
                "(17): corrected law, yaw loop, flat inverse",
                vec![
                    p17.clone(),
                    path_series(&runs.corr[i], "corrected", SeriesStyle::Line),
                    path_series(&runs.yaw[i], "yaw loop (Remark)", SeriesStyle::Line),
                    path_series(&runs.finv[i], "exact flat inverse", SeriesStyle::Dashed),
                ],
            ),
            xy_panel(
                "(17): printed law",
                vec![
                    p17,
                    path_series(&runs.printed[i], "printed", SeriesStyle::Line),
                ],
            ),
            xy_panel(
                "curved reference: corrected law",
                vec![
                    ref_path(s.bump),
                    path_series(&runs.onbump[i], "corrected", SeriesStyle::Line),
                ],
            ),
        ]),
    }
}

fn time_series(times: &[f64], v: &[f64], label: &str, style: SeriesStyle) -> Series {
    Series {
        label: label.into(),
        points: times.iter().zip(v).map(|(t, v)| (*t, *v)).collect(),
        style,
    }
}

fn fig_yaw<R: Reference>(s: &Setup<'_, R>, runs: &Runs<'_>, vl: &[(f64, String)]) -> Figure {
    let i = SHOWN;
    let psi = |run: &Run, label: &str| time_series(&run.times, &run.psi, label, SeriesStyle::Line);
    let psir = |run: &Run| time_series(&run.times, &run.psi_ref, "psi^r", SeriesStyle::Dashed);
    let psi0 = s.l17.out.inputs.first().map_or(0.0, |u| wrap_angle(u[1]));
    Figure {
        name: "fig6-yaw".into(),
        caption: format!(
            "Toolkit's Fig. 6: yaw psi and reference psi^r against time (antisymmetric initial error). Top: (17) (psi^r(0) = {} rad), corrected law (damped inverse), yaw loop and exact flat inverse; bottom: curved reference, corrected law.",
            fmt(psi0)
        ),
        plot: Plot::Panels(vec![
            LinePlot {
                title: "(17)".into(),
                x_label: "t [s]".into(),
                y_label: "psi [rad]".into(),
                series: vec![
                    psir(&runs.corr[i]),
                    psi(&runs.corr[i], "corrected"),
                    psi(&runs.yaw[i], "yaw loop (Remark)"),
                    psi(&runs.finv[i], "exact flat inverse"),
                ],
                vlines: vl.to_vec(),
                ..Default::default()
            },
            LinePlot {
                title: "curved reference".into(),
                x_label: "t [s]".into(),
                y_label: "psi [rad]".into(),
                series: vec![psir(&runs.onbump[i]), psi(&runs.onbump[i], "corrected")],
                ..Default::default()
            },
        ]),
    }
}

fn error_panel(title: &str, runs: &[Run], vlines: Vec<(f64, String)>) -> LinePlot {
    let styles = [SeriesStyle::Line, SeriesStyle::Dashed];
    LinePlot {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: "|e| [m]".into(),
        series: runs
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let mut s = err_series(r, INITIAL_ERRORS[k].0, styles[k % 2]);
                s.points.retain(|pt| pt.1 > 0.0);
                s
            })
            .collect(),
        vlines,
        log_y: true,
        ..Default::default()
    }
}

fn fig_error(runs: &Runs<'_>, vl: &[(f64, String)]) -> Figure {
    Figure {
        name: "flat-tracking-error".into(),
        caption: format!(
            "Position tracking error against time, p_d = {P_D} m, T_f = {T_F} s, gains ({K1}, {K2}), delta = {DELTA} N, one curve per initial error."
        ),
        plot: Plot::Panels(vec![
            error_panel("printed law on (17)", runs.printed, vl.to_vec()),
            error_panel("corrected law on (17)", &runs.corr, vl.to_vec()),
            error_panel("yaw loop (Remark) on (17)", &runs.yaw, vl.to_vec()),
            error_panel("exact flat inverse on (17)", &runs.finv, vl.to_vec()),
            error_panel(
                "corrected law on the curved reference",
                &runs.onbump,
                Vec::new(),
            ),
        ]),
    }
}

fn fig_thrust<R: Reference>(s: &Setup<'_, R>, vl: &[(f64, String)]) -> Figure {
    let series = |o: &ReferenceOutcome, label: &str, style| Series {
        label: label.into(),
        points: o
            .times
            .iter()
            .zip(&o.inputs)
            .map(|(t, u)| (*t, u[0]))
            .collect(),
        style,
    };
    let o17 = s.l17.out;
    let printed_u = Series {
        label: "printed (16), (17)".into(),
        points: o17
            .times
            .iter()
            .zip(claimed_inputs(&s.claim16, s.l17.spec, &o17.times))
            .map(|(t, u)| (*t, u[0]))
            .filter(|p| p.1.is_finite())
            .collect(),
        style: SeriesStyle::Dashed,
    };
    let mut vlines = vl.to_vec();
    vlines.extend(
        s.sing_printed
            .iter()
            .map(|r| (r.t, "printed u^r = 0".to_string())),
    );
    Figure {
        name: "flat-ur".into(),
        caption: format!(
            "Reference thrust u^r against time, p_d = {P_D} m, T_f = {T_F} s: the model's (the generic inversion, continued along the grid), the printed (16), and the model's along the curved reference; vertical lines at the singular times."
        ),
        plot: Plot::Lines(LinePlot {
            title: "u^r".into(),
            x_label: "t [s]".into(),
            y_label: "u^r [N]".into(),
            series: vec![
                series(o17, "model, (17)", SeriesStyle::Line),
                printed_u,
                series(s.lbump.out, "model, curved reference", SeriesStyle::Line),
            ],
            vlines,
            ..Default::default()
        }),
    }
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
