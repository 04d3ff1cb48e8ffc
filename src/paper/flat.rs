//! Sections 5-6 of the paper: the flat parametrization of (15), the deviation Jacobian (11),
//! the law (12)-(14), the reference inputs (16), the Remark's yaw torque and the reference (17).
//!
//! Every printed formula is transcribed in `crate::models::x4_flyer::tracking::printed` and
//! compared with what the toolkit derives from the model `crate::models::x4_flyer::translational`
//! (and `planar` for the yaw) by AD, root finding and simulation.
//!
//! Numbers the paper leaves open, chosen here and stated in every claim's evidence:
//! `p_d = 2 m`, `T_f = 10 s`, gains `k1 = 2 s^-1`, `k2 = 1 s^-2` on both axes (double pole at
//! -1 for the exact linearization), regularization `delta = 0.02 N`, yaw gains `k1 = k2 = 4`,
//! and four initial errors (symmetric, antisymmetric, x only, y with a velocity error).

use nalgebra::DMatrix;
use serde_json::{Value, json};

use crate::config::RunConfig;
use crate::flat::flatmap::{check_flat_map, singular_points};
use crate::flat::reference::{PolynomialReference, RationalPointToPoint, Reference, derivatives};
use crate::flat::roots::Root;
use crate::flat::tracking::{eigenvalues, input_jacobian, spectral_abscissa, wrap_angle};
use crate::models::x4_flyer::tracking::{
    Branch, ESCAPE_ERROR_M, FlyerFlatMap, Gains, Law, PrintedFlatMap, ReferenceInputs, Run,
    Tracker, YawGains, lateral_bump_reference, min_thrust, printed, root_options, simulate_tracker,
    simulate_yaw_loop,
};
use crate::models::x4_flyer::{Translational, X4Params};
use crate::results::{
    Analysis, Block, Claim, Figure, Inline, LinePlot, Part, Plot, Series, SeriesStyle, Verdict,
    display, para, text,
};
use crate::rng::Rng;

/// AD results are exact up to rounding: 1e-10 (relative to the entries, which are O(1) to
/// O(|u|) on the sampled box) is ~1e6 ulps, far below any printed-vs-model discrepancy that
/// matters (those are O(1)).
const AD_TOL: f64 = 1e-10;
/// A correct flat map substituted into the model leaves rounding only (~1e-15 relative); a
/// wrong one leaves O(1). 1e-8 separates the two with margins of many orders.
const SUBSTITUTION_TOL: f64 = 1e-8;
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
const K1: f64 = 2.0;
const K2: f64 = 1.0;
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
    let bump_h = best_bump(&p, cfg)?;
    let bump = lateral_bump_reference(P_D, T_F, bump_h.0)?;
    let model_map = FlyerFlatMap {
        params: p,
        branch: Branch::Atan2 { sign: 1.0 },
    };
    let sing17 = singular_points(&model_map, &r17, &root_options())?;
    let sing_printed = singular_points(&PrintedFlatMap { sign: 1.0 }, &r17, &root_options())?;

    let mut part = Part::default();
    part.claims.push(jacobian_claim(&p, &samples));
    part.claims.push(invertible_claim(&p, &samples));
    part.claims.push(inverse_claim(&p, &samples));
    part.claims
        .push(reference_inputs_claim(&p, &r17, &bump, cfg)?);
    let (stable, runs17) = tracking_stable_claim(&p, &r17, &sing17, cfg)?;
    part.claims.push(stable);
    part.claims.push(yaw_claim(&p, &r17, &bump, cfg)?);
    part.claims.push(boundary_claim()?);
    part.claims.push(regular_claim(&p, &sing17, &sing_printed)?);
    let (analysis, figures) = corrected_analysis(
        &p,
        &r17,
        &sing17,
        &sing_printed,
        &bump,
        bump_h,
        &runs17,
        cfg,
    )?;
    part.analyses.push(analysis);
    part.figures.extend(figures);
    Ok(part)
}

// ----- flat.jacobian ------------------------------------------------------------------------

fn jacobian_claim(p: &X4Params, samples: &[(f64, f64)]) -> Claim {
    let mut c = claim(
        "flat.jacobian",
        "Sec. 5, (11)",
        "Near the reference, the deviations obey m (Delta x'', Delta y'') = M (Delta u, Delta psi) with M the 2x2 matrix printed in (11).",
    );
    let swap = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]);
    let (mut d, mut d_swap, mut scale) = (0.0_f64, 0.0_f64, 0.0_f64);
    for &(u, psi) in samples {
        let jm = model_matrix(p, u, psi);
        let pm = arr2(printed::jacobian_11(u, psi));
        d = d.max((&pm - &jm).amax());
        d_swap = d_swap.max((&pm - &swap * &jm).amax());
        scale = scale.max(jm.amax());
    }
    let tol = AD_TOL * scale.max(1.0);
    let example = model_matrix(p, 1.0, 0.3);
    c.verdict = if d <= tol {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "Jacobian of m*(x'', y'') of model (15) in (u, psi) by forward AD at {} sampled (u, psi) (a 13x25 grid over u in [-3, 3] N, psi in [-pi, pi], plus seeded uniform points in [-5, 5] x [-pi, pi]), compared entrywise with the matrix printed in (11); tolerance {tol:.1e}.",
        samples.len()
    );
    c.evidence = json!({
        "samples": samples.len(),
        "max_abs_diff": num(d),
        "max_abs_diff_rows_swapped": num(d_swap),
        "tolerance": tol,
        "model_matrix_at_u1_psi0.3": mat_json(&example),
        "printed_matrix_at_u1_psi0.3": mat_json(&arr2(printed::jacobian_11(1.0, 0.3))),
    });
    if c.verdict == Verdict::Fails {
        c.correction = Some(if d_swap <= tol {
            "From m x'' = u sin psi, m y'' = u cos psi: M = [[sin psi, u cos psi], [cos psi, -u sin psi]], i.e. the printed matrix with its rows swapped (the printed matrix is the Jacobian of m x'' = u cos psi, m y'' = u sin psi).".into()
        } else {
            "From m x'' = u sin psi, m y'' = u cos psi: M = [[sin psi, u cos psi], [cos psi, -u sin psi]].".into()
        });
    }
    c.details = vec![
        para("The model (15) gives, by AD in (u, psi):"),
        display(
            r"m\begin{pmatrix} \ddot{\Delta x} \\ \ddot{\Delta y} \end{pmatrix} = \begin{pmatrix} \sin\psi^r & u^r\cos\psi^r \\ \cos\psi^r & -u^r\sin\psi^r \end{pmatrix}\begin{pmatrix} \Delta u \\ \Delta\psi \end{pmatrix}",
        ),
        Block::Para(vec![
            text(format!(
                "Largest entrywise difference from the printed (11) over the samples: {}; ",
                fmt(d)
            )),
            text(format!("with the model's rows swapped: {}.", fmt(d_swap))),
        ]),
    ];
    c
}

// ----- flat.invertible ----------------------------------------------------------------------

fn invertible_claim(p: &X4Params, samples: &[(f64, f64)]) -> Claim {
    let mut c = claim(
        "flat.invertible",
        "Sec. 5",
        "The matrix in (11) is invertible if and only if u^r != 0.",
    );
    // For both matrices: singular value decomposition at every sample; "singular" means
    // sigma_min <= AD_TOL * sigma_max.
    let mut bad_printed = 0usize;
    let mut bad_model = 0usize;
    let (mut det_p_vs_u, mut det_m_vs_u) = (0.0_f64, 0.0_f64);
    let mut min_ratio = f64::INFINITY;
    let mut zero_u = 0usize;
    for &(u, psi) in samples {
        let pm = arr2(printed::jacobian_11(u, psi));
        let jm = model_matrix(p, u, psi);
        det_p_vs_u = det_p_vs_u.max((pm.determinant() - u).abs());
        det_m_vs_u = det_m_vs_u.max((jm.determinant() + u).abs());
        let u_zero = u.abs() <= 0.0;
        if u_zero {
            zero_u += 1;
        }
        for (m, bad) in [(&pm, &mut bad_printed), (&jm, &mut bad_model)] {
            let sv = m.singular_values();
            let (smax, smin) = (sv.max(), sv.min());
            let singular = smin <= AD_TOL * smax;
            if singular != u_zero {
                *bad += 1;
            }
            if !u_zero {
                min_ratio = min_ratio.min(smin / u.abs().min(1.0));
            }
        }
    }
    c.verdict = if bad_printed == 0 && bad_model == 0 && zero_u > 0 {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "Singular values of the printed matrix (11) and of the model's AD matrix at {} sampled (u, psi), {} of them with u = 0; singular means sigma_min <= {AD_TOL:.0e} sigma_max. The claim holds when singularity coincides with u = 0 at every sample, for both matrices.",
        samples.len(),
        zero_u
    );
    c.evidence = json!({
        "samples": samples.len(),
        "samples_with_u_zero": zero_u,
        "mismatches_printed": bad_printed,
        "mismatches_model": bad_model,
        "max_abs_det_printed_minus_u": num(det_p_vs_u),
        "max_abs_det_model_plus_u": num(det_m_vs_u),
        "min_sigma_min_over_min_abs_u_1": num(min_ratio),
    });
    c.details = vec![para(format!(
        "det of the printed matrix = u (max deviation {}), det of the model's = -u (max deviation {}); the singular values are 1 and |u| (smallest sigma_min / min(|u|, 1) seen: {}). Both are singular exactly at u = 0.",
        fmt(det_p_vs_u),
        fmt(det_m_vs_u),
        fmt(min_ratio)
    ))];
    c
}

// ----- flat.inverse -------------------------------------------------------------------------

fn inverse_claim(p: &X4Params, samples: &[(f64, f64)]) -> Claim {
    let mut c = claim(
        "flat.inverse",
        "Sec. 5, (12)-(13)",
        "Feedback (12) turns the deviation dynamics into Delta x'' = nu_x, Delta y'' = nu_y (13).",
    );
    let m = p.mass_kg;
    let id = DMatrix::<f64>::identity(2, 2);
    let (mut inv_printed, mut vs_model_inverse, mut to_13, mut to_13_printed) =
        (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    let mut corrected_res = 0.0_f64;
    let mut product_first: Option<DMatrix<f64>> = None;
    let mut product_var = 0.0_f64;
    let mut n = 0usize;
    for &(u, psi) in samples {
        if u.abs() < 1e-3 {
            continue;
        }
        n += 1;
        let l = arr2(printed::law_12(1.0 / u, psi));
        let pm = arr2(printed::jacobian_11(u, psi));
        let jm = model_matrix(p, u, psi);
        let jinv = jm
            .clone()
            .try_inverse()
            .unwrap_or_else(|| DMatrix::from_element(2, 2, f64::NAN));
        inv_printed = inv_printed.max((&l * &pm - &id).amax());
        vs_model_inverse = vs_model_inverse.max((&l - &jinv * m).amax());
        // deviation dynamics under (12): Delta'' = (1/m) M L nu; (13) needs (1/m) M L = I
        let prod = &jm * &l;
        to_13 = to_13.max((&prod / m - &id).amax());
        to_13_printed = to_13_printed.max((&pm * &l / m - &id).amax());
        corrected_res = corrected_res.max((&jm * (&jinv * m) / m - &id).amax());
        match &product_first {
            None => product_first = Some(prod),
            Some(f) => product_var = product_var.max((&prod - f).amax()),
        }
    }
    let prod = product_first.unwrap_or_else(|| DMatrix::zeros(2, 2));
    c.verdict = if to_13 <= AD_TOL {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "At {n} sampled (u, psi) with |u| >= 1e-3: the product (1/m) M L of the model's AD matrix M with the printed (12) L must be the identity for (13); also compared: L against the inverse of the printed (11), against m times the inverse of the model's M, and (1/m) (11) L. Tolerance {AD_TOL:.0e}."
    );
    c.evidence = json!({
        "samples": n,
        "max_abs_L_times_printed11_minus_I": num(inv_printed),
        "max_abs_L_minus_m_model_inverse": num(vs_model_inverse),
        "max_abs_model_product_over_m_minus_I": num(to_13),
        "max_abs_printed_product_over_m_minus_I": num(to_13_printed),
        "model_times_12": mat_json(&prod),
        "model_times_12_max_variation": num(product_var),
        "corrected_law_residual": num(corrected_res),
    });
    let swap_like = (prod.clone() - DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0])).amax()
        <= AD_TOL
        && product_var <= AD_TOL;
    if c.verdict == Verdict::Fails {
        c.correction = Some(format!(
            "On the model, M (12) = {}{}; (13) needs M (12) = m I. The law (Delta u, Delta psi) = m M^-1 nu = m [[sin psi, cos psi], [cos psi / u, -sin psi / u]] nu does give (13) (residual {}). Against its own printed (11), (12) is {} (residual of (12)(11) - I: {}){}.",
            if swap_like {
                "[[0, 1], [1, 0]] at every sample (a constant matrix), so (12) gives m Delta x'' = nu_y, m Delta y'' = nu_x: the axes are crossed".to_string()
            } else {
                format!(
                    "{:?} at the first sample (largest variation over the samples {})",
                    prod.as_slice(),
                    fmt(product_var)
                )
            },
            "",
            fmt(corrected_res),
            if inv_printed <= AD_TOL {
                "the inverse"
            } else {
                "not the inverse"
            },
            fmt(inv_printed),
            if to_13_printed > AD_TOL {
                format!(
                    ", and (1/m) (11) (12) - I reaches {} (the factor m is missing: Delta'' = nu / m)",
                    fmt(to_13_printed)
                )
            } else {
                String::new()
            }
        ));
    }
    c.details = Vec::new();
    if swap_like {
        c.details.extend(vec![
        para("With M the model's matrix of flat.jacobian and L the printed (12):"),
            display(
                r"M\,L = \begin{pmatrix} \sin\psi & u\cos\psi \\ \cos\psi & -u\sin\psi \end{pmatrix}\frac{1}{u}\begin{pmatrix} u\cos\psi & u\sin\psi \\ -\sin\psi & \cos\psi \end{pmatrix} = \begin{pmatrix} 0 & 1 \\ 1 & 0 \end{pmatrix}",
            ),
            para(format!(
                "computed by AD at {n} samples (largest deviation of (1/m) M L from I: {}, variation of M L over the samples: {}). The deviation dynamics under (12) are therefore m Delta x'' = nu_y, m Delta y'' = nu_x: with (14) the x error is driven by the y error and vice versa, and the characteristic polynomial s^4 - (k1x k1y s^2 + (k1x k2y + k1y k2x) s + k2x k2y)/m^2 has no s^3 term and a negative constant term, so it has a root with positive real part for every choice of positive gains (see flat.tracking-stable).",
                fmt(to_13),
                fmt(product_var)
            )),
        ]);
    } else {
        c.details.push(para(format!(
            "M (12) computed by AD at {n} samples: {:?} at the first (largest deviation of (1/m) M L from I: {}, variation over the samples: {}).",
            prod.as_slice(),
            fmt(to_13),
            fmt(product_var)
        )));
    }
    c.details.extend(vec![
        display(
            r"\begin{pmatrix} \Delta u \\ \Delta\psi \end{pmatrix} = m\,M^{-1}\nu = m\begin{pmatrix} \sin\psi^r & \cos\psi^r \\ \frac{\cos\psi^r}{u^r} & -\frac{\sin\psi^r}{u^r} \end{pmatrix}\begin{pmatrix} \nu_x \\ \nu_y \end{pmatrix}",
        ),
        para("is the inverse that gives (13) on the model (used by the corrected law)."),
    ]);
    c
}

// ----- flat.reference-inputs ----------------------------------------------------------------

fn reference_inputs_claim<R: Reference>(
    p: &X4Params,
    r17: &RationalPointToPoint,
    bump: &R,
    cfg: &RunConfig,
) -> crate::Result<Claim> {
    let mut c = claim(
        "flat.reference-inputs",
        "Sec. 5, Prop. (16)",
        "The reference inputs are u^r = +-sqrt((x^r')^2 + (y^r')^2) and psi^r = arctan(x^r' / y^r').",
    );
    let model = Translational(*p);
    let n = cfg.pick(400, 100);
    let mut rows = Vec::new();
    let mut printed_min = f64::INFINITY;
    let mut model_max = 0.0_f64;
    let mut ev = serde_json::Map::new();
    #[allow(clippy::too_many_arguments, reason = "local helper, called twice")]
    fn one<R: Reference>(
        model: &Translational,
        p: &X4Params,
        r: &R,
        tag: &str,
        n: usize,
        rows: &mut Vec<Vec<Vec<Inline>>>,
        ev: &mut serde_json::Map<String, Value>,
        printed_min: &mut f64,
        model_max: &mut f64,
    ) -> crate::Result<()> {
        let opts = root_options();
        for (name, key, sign) in [
            ("printed (16), +", "plus", 1.0),
            ("printed (16), -", "minus", -1.0),
        ] {
            let chk = check_flat_map(model, &PrintedFlatMap { sign }, r, n, &opts)?;
            *printed_min = printed_min.min(chk.max_residual);
            ev.insert(format!("printed_{key}_{tag}"), num(chk.max_residual));
            rows.push(row(vec![
                name.into(),
                tag.into(),
                fmt(chk.max_residual),
                chk.non_finite_times.len().to_string(),
            ]));
        }
        for (bname, branch) in [
            ("model, u > 0", Branch::Atan2 { sign: 1.0 }),
            ("model, u < 0", Branch::Atan2 { sign: -1.0 }),
            ("model, arctan branch", Branch::Arctan),
        ] {
            let chk = check_flat_map(model, &FlyerFlatMap { params: *p, branch }, r, n, &opts)?;
            *model_max = model_max.max(chk.max_residual);
            rows.push(row(vec![
                bname.into(),
                tag.into(),
                fmt(chk.max_residual),
                chk.non_finite_times.len().to_string(),
            ]));
        }
        Ok(())
    }
    one(
        &model,
        p,
        r17,
        "r17",
        n,
        &mut rows,
        &mut ev,
        &mut printed_min,
        &mut model_max,
    )?;
    one(
        &model,
        p,
        bump,
        "bump",
        n,
        &mut rows,
        &mut ev,
        &mut printed_min,
        &mut model_max,
    )?;
    // Value comparison along (17): the printed psi^r against the model's arctan branch.
    let (mut dpsi, mut du) = (0.0_f64, 0.0_f64);
    for i in 1..n {
        let t = T_F * i as f64 / n as f64;
        let d = derivatives(r17, t, 2);
        let (up, pp) = printed::reference_inputs_16(d[0][1], d[1][1], 1.0);
        if d[1][2].abs() > 1e-9 {
            let pm = (d[0][2] / d[1][2]).atan();
            dpsi = dpsi.max((pp - pm).abs());
            du = du.max((up.abs() - p.mass_kg * (d[0][2].powi(2) + d[1][2].powi(2)).sqrt()).abs());
        }
    }
    c.verdict = if printed_min <= SUBSTITUTION_TOL {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "Each candidate map from (x^r, y^r) and its derivatives to (x, x', y, y', u, psi) is substituted into model (15) at {} evenly spaced times of [0, T_f] along (17) (p_d = {P_D} m, T_f = {T_F} s) and along a curved point-to-point polynomial reference; derivatives are exact (Taylor jets). Residual = max relative |x' - f(x, u)|; tolerance {SUBSTITUTION_TOL:.0e}.",
        n + 1
    );
    ev.insert("samples".into(), json!(n + 1));
    ev.insert("max_residual_model_maps".into(), num(model_max));
    ev.insert("min_residual_printed".into(), num(printed_min));
    ev.insert("r17_max_abs_psi_printed_minus_model".into(), num(dpsi));
    ev.insert("r17_max_abs_abs_u_printed_minus_model".into(), num(du));
    ev.insert("p_d".into(), json!(P_D));
    ev.insert("t_f".into(), json!(T_F));
    c.evidence = Value::Object(ev);
    if c.verdict == Verdict::Fails {
        c.correction = Some(format!(
            "From m x'' = u sin psi, m y'' = u cos psi: u^r = s m sqrt((x^r'')^2 + (y^r'')^2), psi^r = atan2(s x^r'', s y^r'') with the same sign s = +-1, or equivalently psi^r = arctan(x^r''/y^r''), u^r = m y^r'' / cos psi^r (residual {} on both references). The printed u^r, psi^r use first derivatives and omit m. Along (17), where x^r = y^r, the printed psi^r {} the arctan branch (max difference {}); |u^r| differs by up to {} N.",
            fmt(model_max),
            if dpsi <= AD_TOL {
                "coincides with"
            } else {
                "differs from"
            },
            fmt(dpsi),
            fmt(du)
        ));
    }
    c.details = vec![
        display(
            r"u^r = \pm m\sqrt{(\ddot x^r)^2 + (\ddot y^r)^2},\qquad \psi^r = \arctan\frac{\ddot x^r}{\ddot y^r}",
        ),
        para(
            "Substitution residuals (non-finite: sampled times where the map is undefined, e.g. 0/0 in the arctan branch at the singular time of (17)):",
        ),
        Block::Table {
            header: vec![
                "map".into(),
                "reference".into(),
                "max residual".into(),
                "non-finite times".into(),
            ],
            rows,
        },
    ];
    Ok(c)
}

// ----- flat.tracking-stable -----------------------------------------------------------------

fn trackers<'a>(
    p: &X4Params,
    r: &'a RationalPointToPoint,
    sing: &[Root],
    law: Law,
    gains: Gains,
    delta: f64,
) -> Tracker<'a, RationalPointToPoint> {
    Tracker {
        inputs: ReferenceInputs::new(*p, r, sing),
        law,
        gains,
        delta,
    }
}

/// Spectral abscissa range and defect of the error linearization over a time grid.
/// `(max, min)` spectral abscissa, largest defect, largest entry variation of the matrix over
/// time, and largest |trace|, of the error linearization over a time grid (skipping `window`
/// around the times in `skip`).
fn linearization_scan<R: Reference>(
    tr: &Tracker<'_, R>,
    n: usize,
    skip: &[f64],
    window: f64,
) -> (f64, f64, f64, f64, f64) {
    let tf = tr.inputs.reference.t_final();
    let mut trace = 0.0_f64;
    let (mut amax, mut amin, mut defect, mut var) =
        (f64::NEG_INFINITY, f64::INFINITY, 0.0_f64, 0.0_f64);
    let mut first: Option<DMatrix<f64>> = None;
    for i in 1..n {
        let t = tf * i as f64 / n as f64;
        if skip.iter().any(|s| (s - t).abs() < window) {
            continue;
        }
        let (a, d) = tr.error_linearization(t);
        let s = spectral_abscissa(&a);
        trace = trace.max(a.trace().abs());
        amax = amax.max(s);
        amin = amin.min(s);
        defect = defect.max(d);
        match &first {
            None => first = Some(a),
            Some(f) => var = var.max((&a - f).amax()),
        }
    }
    (amax, amin, defect, var, trace)
}

fn tracking_stable_claim(
    p: &X4Params,
    r17: &RationalPointToPoint,
    sing: &[Root],
    cfg: &RunConfig,
) -> crate::Result<(Claim, Vec<Run>)> {
    let mut c = claim(
        "flat.tracking-stable",
        "Sec. 5, Prop. (15)-(16)",
        "System (15) under u = u^r + Delta u, psi = psi^r + Delta psi, with (12) and (14) and positive gains, is locally asymptotically stable about the reference.",
    );
    let n = cfg.pick(200, 50);
    let sing_t: Vec<f64> = sing.iter().map(|r| r.t).collect();
    let window = 0.05 * T_F;
    let printed_tr = trackers(p, r17, sing, Law::Printed, Gains::uniform(K1, K2), DELTA);
    let (pa_max, pa_min, p_defect, _, _) = linearization_scan(&printed_tr, n, &[], 0.0);
    // Dependence of the printed law's defect on (p_d, T_f).
    let mut plan_defects = Vec::new();
    for (pd, tf) in PLANS {
        let r = RationalPointToPoint {
            target: vec![pd, pd],
            t_final_s: tf,
        };
        let s = singular_points(
            &FlyerFlatMap {
                params: *p,
                branch: Branch::Atan2 { sign: 1.0 },
            },
            &r,
            &root_options(),
        )?;
        let tr = trackers(p, &r, &s, Law::Printed, Gains::uniform(K1, K2), DELTA);
        let (amax, _, d, _, _) = linearization_scan(&tr, n, &[], 0.0);
        plan_defects.push(json!({"p_d": pd, "t_f": tf, "printed_law_reference_defect": num(d), "printed_law_abscissa_max": num(amax)}));
    }
    let mut gain_rows = Vec::new();
    let mut unstable = 0usize;
    let mut ev_gains = Vec::new();
    let mut trace_max = 0.0_f64;
    for (k1, k2) in GAIN_SET {
        let tr = trackers(
            p,
            r17,
            sing,
            Law::PrintedGainModelFeedforward,
            Gains::uniform(k1, k2),
            DELTA,
        );
        let (amax, amin, defect, var, trace) = linearization_scan(&tr, n, &sing_t, window);
        trace_max = trace_max.max(trace);
        let ctr = trackers(p, r17, sing, Law::Corrected, Gains::uniform(k1, k2), 0.0);
        let (cmax, _, cdef, _, _) = linearization_scan(&ctr, n, &sing_t, window);
        if amin > HURWITZ_MARGIN {
            unstable += 1;
        }
        ev_gains.push(json!({"k1": k1, "k2": k2, "printed12_abscissa_min": num(amin), "printed12_abscissa_max": num(amax), "printed12_defect": num(defect), "printed12_matrix_variation": num(var), "corrected_abscissa_max": num(cmax), "corrected_defect": num(cdef)}));
        gain_rows.push(row(vec![
            format!("({k1}, {k2})"),
            fmt(amin),
            fmt(amax),
            fmt(cmax),
        ]));
    }
    // Simulation of the printed law from each initial error.
    let sims: Vec<crate::Result<Run>> = crate::parallel::map(INITIAL_ERRORS.len(), |i| {
        let (name, e0) = INITIAL_ERRORS[i];
        Ok(simulate_tracker(
            &printed_tr,
            e0,
            cfg.pick(500, 200),
            H_MAX,
            &format!("printed, {name}"),
        )?)
    });
    let runs: Vec<Run> = sims.into_iter().collect::<crate::Result<_>>()?;
    let mut sim_rows = Vec::new();
    let mut ev_sims = Vec::new();
    for (run, (name, e0)) in runs.iter().zip(INITIAL_ERRORS) {
        let n0 = (e0[0] * e0[0] + e0[2] * e0[2]).sqrt();
        sim_rows.push(row(vec![
            name.into(),
            fmt(n0),
            fmt(run.max_error()),
            final_label(run),
        ]));
        ev_sims.push(json!({"initial_error": e0.to_vec(), "max_error": num(run.max_error()), "final_error": num(run.final_error()), "escaped_at": run.escaped_at.map_or(Value::Null, num)}));
    }
    let all_unstable = unstable == GAIN_SET.len();
    let sims_converge = runs.iter().zip(INITIAL_ERRORS).all(|(r, (_, e0))| {
        r.escaped_at.is_none() && r.final_error() < 0.1 * (e0[0] * e0[0] + e0[2] * e0[2]).sqrt()
    });
    c.verdict = if p_defect > DEFECT_TOL || all_unstable {
        Verdict::Fails
    } else if unstable < GAIN_SET.len() && sims_converge {
        Verdict::Holds
    } else {
        Verdict::Inconclusive
    };
    c.method = format!(
        "Error dynamics e = s - s^r of model (15) in closed loop, linearized by AD at {n} times of (0, T_f) along (17) (p_d = {P_D} m, T_f = {T_F} s): (a) with the law exactly as printed ((16), (12), (14), 1/u^r regularized with delta = {DELTA} N where (16)'s u^r vanishes), the defect |e'| at e = 0 says whether the reference solves the closed loop; (b) with (12), (14) and the model's own u^r, psi^r, the spectral abscissa of the linearization for {} positive gain pairs (times within {window} s of the singular times skipped); (c) simulation of the printed law from {} initial errors (Dormand-Prince 5(4), {} output times). Hurwitz margin {HURWITZ_MARGIN:.0e}, defect tolerance {DEFECT_TOL:.0e}.",
        GAIN_SET.len(),
        INITIAL_ERRORS.len(),
        cfg.pick(500, 200)
    );
    c.evidence = json!({
        "p_d": P_D, "t_f": T_F, "k1": K1, "k2": K2, "delta": DELTA,
        "printed_law_reference_defect": num(p_defect),
        "plan_dependence": plan_defects.clone(),
        "printed_law_abscissa_min": num(pa_min),
        "printed_law_abscissa_max": num(pa_max),
        "gain_pairs": ev_gains,
        "gain_pairs_unstable": unstable,
        "printed12_max_abs_trace": num(trace_max),
        "printed_law_simulations": ev_sims,
    });
    if c.verdict == Verdict::Fails {
        c.correction = Some(format!(
            "Not with the printed formulas: the reference is not a solution of the printed closed loop (defect {} m/s^2, since (16) is not the model's flat map), and even with the model's u^r, psi^r the law (12)+(14) couples the axes crosswise (flat.inverse), leaving a linearization with spectral abscissa >= {} for all {} positive gain pairs tried. With the model's u^r, psi^r and (Delta u, Delta psi) = m M^-1 nu the linearized error dynamics are Delta'' = -k1 Delta' - k2 Delta on each axis (spectral abscissa {} at the chosen gains), except at the singular times where u^r = 0 (see tracking.corrected).",
            fmt(p_defect),
            fmt(ev_gains
                .iter()
                .filter_map(|g| g["printed12_abscissa_min"].as_f64())
                .fold(f64::INFINITY, f64::min)),
            GAIN_SET.len(),
            fmt(ev_gains[1]["corrected_abscissa_max"]
                .as_f64()
                .unwrap_or(f64::NAN))
        ));
    }
    c.details = vec![
        para(format!(
            "(a) Printed law: the error at zero error is not stationary (defect {} m/s^2); its linearization has spectral abscissa in [{}, {}] 1/s. For the (p_d [m], T_f [s]) pairs {}, the defects are {} m/s^2 (the other claims of this section do not depend on p_d, T_f).",
            fmt(p_defect),
            fmt(pa_min),
            fmt(pa_max),
            PLANS
                .iter()
                .map(|(a, b)| format!("({a}, {b})"))
                .collect::<Vec<_>>()
                .join(", "),
            plan_defects
                .iter()
                .map(|v| fmt(v["printed_law_reference_defect"]
                    .as_f64()
                    .unwrap_or(f64::NAN)))
                .collect::<Vec<_>>()
                .join(", ")
        )),
        para(
            "(b) Spectral abscissa (1/s) of the linearized error dynamics, per gain pair (k1, k2):",
        ),
        para(format!(
            "The trace of the linearization under (12) is {} at most over all gain pairs and times: the eigenvalues sum to zero, so unless all lie on the imaginary axis one has a positive real part, whatever the gains.",
            fmt(trace_max)
        )),
        Block::Table {
            header: vec![
                "(k1, k2)".into(),
                "printed (12), min over t".into(),
                "printed (12), max over t".into(),
                "corrected, max over t".into(),
            ],
            rows: gain_rows,
        },
        para("(c) Printed law simulated on the model (position error, m):"),
        Block::Table {
            header: vec![
                "initial error".into(),
                "|e(0)|".into(),
                "max |e|".into(),
                "|e(T_f)|".into(),
            ],
            rows: sim_rows,
        },
    ];
    Ok((c, runs))
}

// ----- flat.yaw-reference -------------------------------------------------------------------

fn yaw_claim<R: Reference>(
    p: &X4Params,
    r17: &RationalPointToPoint,
    bump: &R,
    cfg: &RunConfig,
) -> crate::Result<Claim> {
    let mut c = claim(
        "flat.yaw-reference",
        "Sec. 5, Remark",
        "From the reference path, tau_psi^r = psi^r' (first derivative).",
    );
    let n = cfg.pick(400, 100);
    let opts = root_options();
    let sb = singular_points(
        &FlyerFlatMap {
            params: *p,
            branch: Branch::Atan2 { sign: 1.0 },
        },
        bump,
        &opts,
    )?;
    let s17 = singular_points(
        &FlyerFlatMap {
            params: *p,
            branch: Branch::Atan2 { sign: 1.0 },
        },
        r17,
        &opts,
    )?;
    let ib = ReferenceInputs::new(*p, bump, &sb);
    let i17 = ReferenceInputs::new(*p, r17, &s17);
    let psi17_0 = i17.at(0.0).psi;
    let mut psi17_var = 0.0_f64;
    let (mut res_b, mut res_b_model, mut res_17, mut scale) = (0.0_f64, 0.0_f64, 0.0_f64, 0.0_f64);
    for i in 0..=n {
        let t = T_F * i as f64 / n as f64;
        let rb = ib.at(t);
        res_b = res_b.max(yaw_residual_abs(
            rb.psi_ddot,
            printed::yaw_torque_reference(rb.psi_dot, rb.psi_ddot),
        ));
        res_b_model = res_b_model.max(yaw_residual_abs(rb.psi_ddot, rb.psi_ddot));
        scale = scale.max(rb.psi_ddot.abs()).max(rb.psi_dot.abs());
        let r = i17.at(t);
        psi17_var = psi17_var.max(wrap_angle(r.psi - psi17_0).abs());
        res_17 = res_17.max(yaw_residual_abs(
            r.psi_ddot,
            printed::yaw_torque_reference(r.psi_dot, r.psi_ddot),
        ));
    }
    // Second method: integrate the model's yaw dynamics psi'' = tau from psi^r(0), psi^r'(0)
    // under each candidate torque and compare with psi^r at T_f.
    let yaw_sim = |use_printed: bool| -> crate::Result<f64> {
        let rhs = |t: f64, s: &[f64]| {
            let r = ib.at(t);
            let tau = if use_printed {
                printed::yaw_torque_reference(r.psi_dot, r.psi_ddot)
            } else {
                r.psi_ddot
            };
            vec![s[1], tau]
        };
        let r0 = ib.at(0.0);
        let times: Vec<f64> = (0..=200).map(|i| T_F * i as f64 / 200.0).collect();
        let xs = crate::flat::tracking::simulate::<2>(
            &rhs,
            &[r0.psi, r0.psi_dot],
            &times,
            H_MAX,
            &|_, _| false,
        )?;
        let psis: Vec<f64> = xs.iter().map(|s| s[0]).collect();
        let refs: Vec<f64> = crate::models::x4_flyer::tracking::unwrap(
            &times.iter().map(|t| ib.at(*t).psi).collect::<Vec<_>>(),
        );
        Ok(psis
            .iter()
            .zip(&refs)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max))
    };
    let (sim_printed, sim_model) = (yaw_sim(true)?, yaw_sim(false)?);
    let tol = AD_TOL * scale.max(1.0);
    c.verdict = if res_b <= tol && res_17 <= tol {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "The model's yaw dynamics (1)-(2) are psi'' = tau_psi. With psi = psi^r(t), psi' = psi^r'(t) and tau = psi^r' (the Remark), the residual psi^r'' - tau is evaluated with exact jets at {} times along the curved point-to-point reference (psi^r varies) and along (17); second method: psi'' = tau integrated from psi^r(0), psi^r'(0) under each torque (Dormand-Prince 5(4)), max |psi - psi^r| over [0, T_f]. Tolerance {tol:.1e}.",
        n + 1
    );
    c.evidence = json!({
        "max_residual_printed_bump": num(res_b),
        "max_residual_psi_ddot_bump": num(res_b_model),
        "max_residual_printed_r17": num(res_17),
        "sim_max_yaw_error_printed": num(sim_printed),
        "sim_max_yaw_error_psi_ddot": num(sim_model),
        "tolerance": tol,
        "r17_psi_r_variation": num(psi17_var),
    });
    if c.verdict == Verdict::Fails {
        c.correction = Some(format!(
            "For the model's yaw dynamics psi'' = tau_psi of (1)-(2), tau_psi^r = psi^r'' (residual {}; a yaw integrated under it follows psi^r to {} rad, under psi^r' it drifts by {} rad). tau^r = psi^r' is right only for the first-order yaw psi' = tau_psi printed in (10), which contradicts (1); and only tau^r = psi^r'' makes the Remark's closed loop Delta psi'' + k1 Delta psi' + k2 Delta psi = 0 follow. Along (17) psi^r varies by {} rad at most, and the two torques differ by {} at most.",
            fmt(res_b_model),
            fmt(sim_model),
            fmt(sim_printed),
            fmt(psi17_var),
            fmt(res_17)
        ));
    }
    c.details = vec![
        display(
            r"\ddot\psi = \tau_\psi \;\Rightarrow\; \tau_\psi^r = \ddot\psi^r,\qquad \ddot{\Delta\psi} = \tau_\psi - \ddot\psi^r",
        ),
        para(format!(
            "Along the curved reference: |psi^r'' - psi^r'| up to {} rad/s^2; integrated yaw error under tau = psi^r': {} rad, under tau = psi^r'': {} rad. Along (17): residual {}, psi^r within {} rad of psi^r(0) = {} rad (so (17) cannot tell the two formulas apart).",
            fmt(res_b),
            fmt(sim_printed),
            fmt(sim_model),
            fmt(res_17),
            fmt(psi17_var),
            fmt(psi17_0)
        )),
    ];
    Ok(c)
}

fn yaw_residual_abs(psi_ddot: f64, tau: f64) -> f64 {
    crate::models::x4_flyer::tracking::yaw_residual(psi_ddot, tau).abs()
}

// ----- plan.boundary ------------------------------------------------------------------------

fn boundary_claim() -> crate::Result<Claim> {
    let mut c = claim(
        "plan.boundary",
        "Sec. 6, (17)",
        "Reference (17) satisfies x^r(0) = 0, x^r(T_f) = p_d, x^r'(0) = x^r'(T_f) = 0 and x^r''(0) = x^r''(T_f) = 0 (same for y^r).",
    );
    let r = RationalPointToPoint {
        target: vec![P_D, P_D],
        t_final_s: T_F,
    };
    let (d0, d1) = (derivatives(&r, 0.0, 2), derivatives(&r, T_F, 2));
    let mut rows = Vec::new();
    let mut violated = Vec::new();
    for (k, v0, v1) in printed::BOUNDARY_17 {
        for (axis, name) in [(0usize, "x"), (1, "y")] {
            let scale = P_D / T_F.powi(k as i32);
            let (g0, g1) = (d0[axis][k], d1[axis][k]);
            let (w0, w1) = (v0 * P_D, v1 * P_D);
            let ok0 = (g0 - w0).abs() <= AD_TOL * scale.max(1.0);
            let ok1 = (g1 - w1).abs() <= AD_TOL * scale.max(1.0);
            if !ok0 {
                violated.push(format!("{name}^({k})(0)"));
            }
            if !ok1 {
                violated.push(format!("{name}^({k})(T_f)"));
            }
            rows.push(row(vec![
                format!("{name}^({k})"),
                fmt(g0),
                fmt(w0),
                fmt(g1),
                fmt(w1),
            ]));
        }
    }
    let mut dep = Vec::new();
    let mut dep_rows = Vec::new();
    for (pd, tf) in PLANS {
        let r = RationalPointToPoint {
            target: vec![pd, pd],
            t_final_s: tf,
        };
        let (a, b) = (derivatives(&r, 0.0, 2), derivatives(&r, tf, 2));
        dep.push(json!({"p_d": pd, "t_f": tf, "xddot_0": num(a[0][2]), "xddot_tf": num(b[0][2]), "xdot_0": num(a[0][1]), "xdot_tf": num(b[0][1])}));
        dep_rows.push(row(vec![
            format!("{pd}"),
            format!("{tf}"),
            fmt(a[0][2]),
            fmt(b[0][2]),
            fmt(2.0 * pd / (tf * tf)),
        ]));
    }
    // The quintic with all six conditions, for the correction.
    let z = vec![0.0, 0.0, 0.0];
    let q = PolynomialReference::hermite(T_F, std::slice::from_ref(&z), &[vec![P_D, 0.0, 0.0]])?;
    let (q0, q1) = (derivatives(&q, 0.0, 2), derivatives(&q, T_F, 2));
    let qerr = (0..3)
        .map(|k| {
            (q0[0][k] - 0.0)
                .abs()
                .max((q1[0][k] - if k == 0 { P_D } else { 0.0 }).abs())
        })
        .fold(0.0, f64::max);
    c.verdict = if violated.is_empty() {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "Exact derivatives (Taylor jets) of (17) at t = 0 and t = T_f up to order 2 for p_d = {P_D} m, T_f = {T_F} s, compared with the printed conditions (tolerance {AD_TOL:.0e} times p_d / T_f^k); repeated for {} (p_d, T_f) pairs.",
        PLANS.len()
    );
    c.evidence = json!({
        "p_d": P_D, "t_f": T_F,
        "xddot_0": num(d0[0][2]), "xddot_tf": num(d1[0][2]),
        "yddot_0": num(d0[1][2]), "yddot_tf": num(d1[1][2]),
        "xdot_0": num(d0[0][1]), "xdot_tf": num(d1[0][1]),
        "x_0": num(d0[0][0]), "x_tf": num(d1[0][0]),
        "violated": violated.clone(),
        "dependence": dep,
        "quintic_max_boundary_error": num(qerr),
    });
    if c.verdict == Verdict::Fails {
        c.correction = Some(format!(
            "(17) meets the position and velocity conditions but x^r''(0) = y^r''(0) = 2 p_d / T_f^2 = {} m/s^2 and x^r''(T_f) = -2 p_d / T_f^2 = {} m/s^2, nonzero for every p_d != 0. The quintic p_d (10 tau^3 - 15 tau^4 + 6 tau^5), tau = t / T_f, meets all six conditions (max error {}).",
            fmt(d0[0][2]),
            fmt(d1[0][2]),
            fmt(qerr)
        ));
    }
    c.details = vec![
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
        para("Dependence on (p_d, T_f): x^r''(0) and x^r''(T_f) against 2 p_d / T_f^2:"),
        Block::Table {
            header: vec![
                "p_d [m]".into(),
                "T_f [s]".into(),
                "x''(0)".into(),
                "x''(T_f)".into(),
                "2 p_d / T_f^2".into(),
            ],
            rows: dep_rows,
        },
    ];
    Ok(c)
}

// ----- plan.regular -------------------------------------------------------------------------

fn roots_json(r: &[Root], halve: bool) -> Value {
    Value::Array(
        r.iter()
            .map(|x| json!({"t": num(x.t), "multiplicity": if halve { x.multiplicity / 2 } else { x.multiplicity }}))
            .collect(),
    )
}

fn regular_claim(p: &X4Params, sing: &[Root], sing_printed: &[Root]) -> crate::Result<Claim> {
    let mut c = claim(
        "plan.regular",
        "Sec. 5-6",
        "Reference (17) is a regular trajectory: u^r != 0 along it, as (11)-(12) require.",
    );
    let opts = root_options();
    let map = FlyerFlatMap {
        params: *p,
        branch: Branch::Atan2 { sign: 1.0 },
    };
    let mut dep = Vec::new();
    let mut dep_rows = Vec::new();
    let (mut with_sing, mut at_half) = (0usize, 0usize);
    for (pd, tf) in PLANS {
        let r = RationalPointToPoint {
            target: vec![pd, pd],
            t_final_s: tf,
        };
        let s = singular_points(&map, &r, &opts)?;
        let sp = singular_points(&PrintedFlatMap { sign: 1.0 }, &r, &opts)?;
        if !s.is_empty() {
            with_sing += 1;
            if s.iter().all(|x| (x.t - 0.5 * tf).abs() <= 1e-9 * tf) {
                at_half += 1;
            }
        }
        dep.push(json!({"p_d": pd, "t_f": tf, "singular_times": s.iter().map(|x| num(x.t)).collect::<Vec<_>>(), "singular_times_printed": sp.iter().map(|x| num(x.t)).collect::<Vec<_>>()}));
        let show = |v: &[Root]| {
            v.iter()
                .map(|x| format!("{} (multiplicity {})", fmt(x.t), x.multiplicity / 2))
                .collect::<Vec<_>>()
                .join(", ")
        };
        dep_rows.push(row(vec![
            format!("{pd}"),
            format!("{tf}"),
            show(&s),
            show(&sp),
        ]));
    }
    let r17 = RationalPointToPoint {
        target: vec![P_D, P_D],
        t_final_s: T_F,
    };
    let inputs = ReferenceInputs::new(*p, &r17, sing);
    let psi0 = inputs.at(0.0).psi;
    let psi_var = (0..=400)
        .map(|k| wrap_angle(inputs.at(T_F * k as f64 / 400.0).psi - psi0).abs())
        .fold(0.0, f64::max);
    c.verdict = if sing.is_empty() {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    c.method = format!(
        "u^r from the model's flat map vanishes exactly where (x^r'')^2 + (y^r'')^2 = 0; its roots on [0, T_f] are found by bracketing on a grid of {} cells (sign changes of the function and of its exact derivative, bisection to machine precision), with multiplicity from exact jets; the multiplicity of u^r is half that of its square. Same for the printed u^r = sqrt((x^r')^2 + (y^r')^2). p_d = {P_D} m, T_f = {T_F} s, and {} other (p_d, T_f) pairs.",
        opts.grid,
        PLANS.len() - 1
    );
    c.evidence = json!({
        "p_d": P_D, "t_f": T_F,
        "singular_times": sing.iter().map(|x| num(x.t)).collect::<Vec<_>>(),
        "singular_multiplicities": sing.iter().map(|x| x.multiplicity / 2).collect::<Vec<_>>(),
        "singular_times_printed": sing_printed.iter().map(|x| num(x.t)).collect::<Vec<_>>(),
        "singular_multiplicities_printed": sing_printed.iter().map(|x| x.multiplicity / 2).collect::<Vec<_>>(),
        "roots_of_square": roots_json(sing, false),
        "dependence": dep,
    });
    if c.verdict == Verdict::Fails {
        c.correction = Some(format!(
            "Along (17) the model's u^r vanishes at t = {} s (multiplicity {}; {}), {} of the {} (p_d, T_f) pairs tried have singular times, {} of them only at T_f/2; on the continuous branch psi^r stays within {} rad of {} rad. The printed u^r vanishes at {}. On any straight rest-to-rest path the acceleration must reverse (Rolle's theorem on x^r'), so u^r must vanish; a reference that leaves the line can keep u^r away from zero (tracking.corrected).",
            sing.iter().map(|x| fmt(x.t)).collect::<Vec<_>>().join(", "),
            sing.iter()
                .map(|x| (x.multiplicity / 2).to_string())
                .collect::<Vec<_>>()
                .join(", "),
            if sing.iter().all(|x| (x.multiplicity / 2) % 2 == 1) {
                "odd: u^r changes sign there"
            } else {
                "some of even multiplicity: u^r touches zero"
            },
            with_sing,
            PLANS.len(),
            at_half,
            fmt(psi_var),
            fmt(psi0),
            sing_printed
                .iter()
                .map(|x| format!("{} s", fmt(x.t)))
                .collect::<Vec<_>>()
                .join(" and ")
        ));
    }
    // The usual alternatives with the same endpoints, for comparison.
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
    let (bh, _) = best_bump(
        p,
        &RunConfig {
            quick: true,
            ..Default::default()
        },
    )?;
    let bump = lateral_bump_reference(P_D, T_F, bh)?;
    let mut alt_rows = Vec::new();
    let mut alt_ev = Vec::new();
    let show = |v: &[Root]| {
        if v.is_empty() {
            "none".to_string()
        } else {
            v.iter()
                .map(|x| format!("{} (multiplicity {})", fmt(x.t), x.multiplicity / 2))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    for (name, s) in [
        (
            "cubic rest-to-rest, diagonal",
            singular_points(&map, &cubic, &opts)?,
        ),
        (
            "quintic rest-to-rest, diagonal",
            singular_points(&map, &quintic, &opts)?,
        ),
        (
            "quintic + lateral bump",
            singular_points(&map, &bump, &opts)?,
        ),
    ] {
        alt_ev.push(json!({"reference": name, "singular_times": s.iter().map(|x| num(x.t)).collect::<Vec<_>>(), "multiplicities": s.iter().map(|x| x.multiplicity / 2).collect::<Vec<_>>()}));
        alt_rows.push(row(vec![name.into(), show(&s)]));
    }
    if let Value::Object(m) = &mut c.evidence {
        m.insert("alternatives".into(), Value::Array(alt_ev));
    }
    c.details = vec![
        para("Singular times (s) with the multiplicity of u^r, per (p_d, T_f):"),
        Block::Table {
            header: vec![
                "p_d [m]".into(),
                "T_f [s]".into(),
                "model u^r = 0".into(),
                "printed u^r = 0".into(),
            ],
            rows: dep_rows,
        },
        para(format!(
            "Usual alternatives from (0, 0) to (p_d, p_d) = ({P_D}, {P_D}) m in T_f = {T_F} s, singular times of the model's u^r (s, multiplicity):"
        )),
        Block::Table {
            header: vec!["reference".into(), "u^r = 0".into()],
            rows: alt_rows,
        },
        Block::Figure("flat-ur".into()),
    ];
    Ok(c)
}

// ----- tracking.corrected -------------------------------------------------------------------

/// Choose the lateral bump height (m) from 16 candidates up to 2 p_d by min |u^r|.
fn best_bump(p: &X4Params, cfg: &RunConfig) -> crate::Result<(f64, Vec<(f64, f64)>)> {
    let n = cfg.pick(2000, 400);
    let mut table = Vec::new();
    for k in 1..=16 {
        let h = 0.125 * k as f64 * P_D;
        let r = lateral_bump_reference(P_D, T_F, h)?;
        table.push((h, min_thrust(p, &r, n)));
    }
    // min |u^r| saturates once the bump dominates (it is then bounded by the diagonal part at
    // the zeros of the bump's acceleration): take the smallest height within 1 % of the best.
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
        Some(t) => format!("left (|e| > {ESCAPE_ERROR_M} m at t = {} s)", fmt(t)),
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

#[allow(
    clippy::too_many_arguments,
    reason = "one call site, the pieces of one analysis"
)]
fn corrected_analysis<R: Reference>(
    p: &X4Params,
    r17: &RationalPointToPoint,
    sing: &[Root],
    sing_printed: &[Root],
    bump: &R,
    bump_h: (f64, Vec<(f64, f64)>),
    printed_runs: &[Run],
    cfg: &RunConfig,
) -> crate::Result<(Analysis, Vec<Figure>)> {
    let n_out = cfg.pick(500, 200);
    let gains = Gains::uniform(K1, K2);
    let corrected = trackers(p, r17, sing, Law::Corrected, gains, DELTA);
    let sb = singular_points(
        &FlyerFlatMap {
            params: *p,
            branch: Branch::Atan2 { sign: 1.0 },
        },
        bump,
        &root_options(),
    )?;
    let bump_tr = Tracker {
        inputs: ReferenceInputs::new(*p, bump, &sb),
        law: Law::Corrected,
        gains,
        delta: 0.0,
    };
    // Runs: corrected on (17), yaw loop on (17), corrected on the bump reference.
    let ne = INITIAL_ERRORS.len();
    let flat_inv = trackers(p, r17, sing, Law::FlatInverse, gains, DELTA);
    let jobs: Vec<crate::Result<Run>> = crate::parallel::map(4 * ne, |j| {
        let (name, e0) = INITIAL_ERRORS[j % ne];
        Ok(match j / ne {
            0 => simulate_tracker(&corrected, e0, n_out, H_MAX, &format!("corrected, {name}"))?,
            1 => simulate_yaw_loop(
                &corrected,
                YAW,
                e0,
                n_out,
                H_MAX,
                &format!("yaw loop, {name}"),
            )?,
            2 => simulate_tracker(
                &flat_inv,
                e0,
                n_out,
                H_MAX,
                &format!("flat inverse, {name}"),
            )?,
            _ => simulate_tracker(
                &bump_tr,
                e0,
                n_out,
                H_MAX,
                &format!("corrected on bump ref., {name}"),
            )?,
        })
    });
    let runs: Vec<Run> = jobs.into_iter().collect::<crate::Result<_>>()?;
    let (corr, yaw, finv, onbump) = (
        &runs[..ne],
        &runs[ne..2 * ne],
        &runs[2 * ne..3 * ne],
        &runs[3 * ne..],
    );

    let mut rows = Vec::new();
    let mut ev_runs = Vec::new();
    for (i, (name, e0)) in INITIAL_ERRORS.iter().enumerate() {
        for (law, run) in [
            ("printed", &printed_runs[i]),
            ("corrected", &corr[i]),
            ("yaw loop (Remark)", &yaw[i]),
            ("exact flat inverse", &finv[i]),
            ("corrected, bump ref.", &onbump[i]),
        ] {
            rows.push(row(vec![
                name.to_string(),
                law.into(),
                fmt(run.max_error()),
                final_label(run),
                fmt(run.max_dpsi),
                fmt(run.max_yaw_rate()),
            ]));
            ev_runs.push(json!({"initial_error": e0.to_vec(), "law": law, "max_error": num(run.max_error()), "final_error": num(run.final_error()), "escaped_at": run.escaped_at.map_or(Value::Null, num), "max_abs_dpsi": num(run.max_dpsi), "max_yaw_rate": num(run.max_yaw_rate())}));
        }
    }
    // Dependence on delta (antisymmetric error, (17)) and on the gains (bump reference).
    let e_asym = INITIAL_ERRORS[1].1;
    let delta_runs: Vec<crate::Result<Run>> = crate::parallel::map(DELTAS.len(), |i| {
        let tr = trackers(p, r17, sing, Law::Corrected, gains, DELTAS[i]);
        Ok(simulate_tracker(&tr, e_asym, n_out, H_MAX, "delta")?)
    });
    let mut delta_rows = Vec::new();
    let mut ev_delta = Vec::new();
    for (d, run) in DELTAS.iter().zip(delta_runs) {
        let run = run?;
        delta_rows.push(row(vec![
            fmt(*d),
            fmt(1.0 / (2.0 * d)),
            fmt(run.max_error()),
            final_label(&run),
            fmt(run.max_dpsi),
        ]));
        ev_delta.push(json!({"delta": d, "max_error": num(run.max_error()), "final_error": num(run.final_error()), "escaped_at": run.escaped_at.map_or(Value::Null, num), "max_abs_dpsi": num(run.max_dpsi)}));
    }
    let gain_runs: Vec<crate::Result<(Run, Run)>> = crate::parallel::map(GAIN_SET.len(), |i| {
        let g = Gains::uniform(GAIN_SET[i].0, GAIN_SET[i].1);
        let a = Tracker {
            inputs: ReferenceInputs::new(*p, bump, &sb),
            law: Law::Corrected,
            gains: g,
            delta: 0.0,
        };
        let b = trackers(p, r17, sing, Law::Corrected, g, DELTA);
        Ok((
            simulate_tracker(&a, e_asym, n_out, H_MAX, "gains")?,
            simulate_tracker(&b, e_asym, n_out, H_MAX, "gains")?,
        ))
    });
    let mut gain_rows = Vec::new();
    let mut ev_gain = Vec::new();
    for ((k1, k2), pair) in GAIN_SET.iter().zip(gain_runs) {
        let (a, b) = pair?;
        gain_rows.push(row(vec![
            format!("({k1}, {k2})"),
            final_label(&a),
            fmt(b.max_error()),
            final_label(&b),
        ]));
        ev_gain.push(json!({"k1": k1, "k2": k2, "bump_final_error": num(a.final_error()), "bump_escaped_at": a.escaped_at.map_or(Value::Null, num), "r17_max_error": num(b.max_error()), "r17_final_error": num(b.final_error()), "r17_escaped_at": b.escaped_at.map_or(Value::Null, num)}));
    }
    // Linearization of the corrected law away from the singular time.
    let sing_t: Vec<f64> = sing.iter().map(|r| r.t).collect();
    let (cmax, cmin, cdef, _, _) =
        linearization_scan(&corrected, cfg.pick(200, 50), &sing_t, 0.05 * T_F);
    let (bmax, _, bdef, _, _) = linearization_scan(&bump_tr, cfg.pick(200, 50), &[], 0.0);
    let ev_lin = eigenvalues(&corrected.error_linearization(0.3 * T_F).0);
    let min_u_bump = min_thrust(p, bump, cfg.pick(4000, 1000));

    let finals = |runs: &[Run]| runs.iter().map(final_label).collect::<Vec<_>>().join(", ");
    let recovered = |runs: &[Run]| {
        runs.iter()
            .zip(INITIAL_ERRORS)
            .filter(|(r, (_, e0))| {
                r.escaped_at.is_none()
                    && r.final_error() < 0.1 * (e0[0] * e0[0] + e0[2] * e0[2]).sqrt()
            })
            .count()
    };
    let max_u17 = (0..=400)
        .map(|k| {
            ReferenceInputs::new(*p, r17, sing)
                .at(T_F * k as f64 / 400.0)
                .u
                .abs()
        })
        .fold(0.0, f64::max);
    let summary = format!(
        "Along (17) (p_d = {P_D} m, T_f = {T_F} s) u^r vanishes at t = {} s. The law rebuilt from the model (flat map u^r = s m |(x^r'', y^r'')|, psi^r = atan2; (Delta u, Delta psi) = m M^+ nu with the AD Jacobian M, damped inverse delta = {DELTA} N) has zero defect and a Hurwitz linearization (spectral abscissa {} 1/s) away from it; from the {} initial errors its final errors are [{}] m ({} of {} reduced tenfold). The Remark's yaw loop: [{}] m ({} reduced; it leaves the error transverse to the thrust uncorrected). Exact inversion through the flat map: [{}] m ({} reduced, yaw rate up to {} rad/s). Along a curved reference with the same endpoints (lateral bump h = {} m, min |u^r| = {} N, no singular time) the corrected law with the exact inverse gives [{}] m.",
        sing_t
            .iter()
            .map(|t| fmt(*t))
            .collect::<Vec<_>>()
            .join(", "),
        fmt(cmax),
        INITIAL_ERRORS.len(),
        finals(corr),
        recovered(corr),
        INITIAL_ERRORS.len(),
        finals(yaw),
        recovered(yaw),
        finals(finv),
        recovered(finv),
        fmt(finv.iter().map(Run::max_yaw_rate).fold(0.0, f64::max)),
        fmt(bump_h.0),
        fmt(min_u_bump),
        finals(onbump)
    );
    let evidence = json!({
        "p_d": P_D, "t_f": T_F, "k1": K1, "k2": K2, "delta": DELTA, "yaw_k1": YAW.k1, "yaw_k2": YAW.k2, "mass": p.mass_kg,
        "initial_errors": INITIAL_ERRORS.iter().map(|(n, e)| json!({"name": n, "error": e.to_vec()})).collect::<Vec<_>>(),
        "singular_times": sing_t.iter().map(|t| num(*t)).collect::<Vec<_>>(),
        "singular_times_printed": sing_printed.iter().map(|r| num(r.t)).collect::<Vec<_>>(),
        "corrected_abscissa_max": num(cmax), "corrected_abscissa_min": num(cmin), "corrected_defect": num(cdef),
        "corrected_eigenvalues_at_0.3tf": ev_lin.iter().map(|e| json!([num(e.0), num(e.1)])).collect::<Vec<_>>(),
        "bump_height": bump_h.0,
        "bump_height_table": bump_h.1.iter().map(|(h, m)| json!({"h": h, "min_abs_u_r": num(*m)})).collect::<Vec<_>>(),
        "bump_min_abs_u_r": num(min_u_bump),
        "bump_abscissa_max": num(bmax), "bump_defect": num(bdef),
        "bump_singular_times": sb.iter().map(|r| num(r.t)).collect::<Vec<_>>(),
        "runs": ev_runs,
        "r17_max_abs_u_r": num(max_u17),
        "delta_dependence": ev_delta,
        "gain_dependence": ev_gain,
        "integrator": format!("Dormand-Prince 5(4) (crate::sim), rtol {:.0e}, atol {:.0e}, steps <= {H_MAX} s, {} output times over [0, T_f]", crate::flat::tracking::SIM_RTOL, crate::flat::tracking::SIM_ATOL, n_out + 1),
    });
    let details = vec![
        para(format!(
            "Numbers used: m = {} kg, p_d = {P_D} m, T_f = {T_F} s, gains k1 = {K1}, k2 = {K2} on both axes, regularization delta = {DELTA} N (the corrected law's inverse is the damped inverse M^T (M M^T + delta^2 I)^-1, which equals M^-1 where |u^r| >> delta; its gain on Delta psi, sigma/(sigma^2 + delta^2) for the singular value sigma ~ |u^r|, is at most 1/(2 delta), reached where |u^r| = delta, and falls to 0 where u^r = 0), yaw-loop gains k1 = {}, k2 = {}. Initial errors (Dx, Dx', Dy, Dy') are listed in the table.",
            p.mass_kg, YAW.k1, YAW.k2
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
            rows,
        },
        para(format!(
            "The Jacobian-based law is a linearization about the reference: it needs m |nu| << |u^r|, and along (17) |u^r| never exceeds {} N (a reference acceleration of {} m/s^2), so errors of a few centimetres already leave its linear range near the singular time; an initial error that is not reduced tenfold at T_f in the table has left it. The exact flat inverse needs no linearization (its error dynamics are exactly Delta'' = nu), at the price of yaw jumps where the commanded acceleration passes through zero (largest yaw rate in the table).",
            fmt(max_u17),
            fmt(max_u17 / p.mass_kg)
        )),
        para(
            "Near the singular time the corrected law's Delta psi = m (cos psi^r nu_x - sin psi^r nu_y) / u^r diverges unless the error is along the thrust direction (the symmetric error is, the antisymmetric one is transverse). The damped inverse passes through it; its cost grows with delta (the transverse error is uncorrected while |u^r| < delta) and its peak yaw demand grows as delta shrinks:",
        ),
        Block::Table {
            header: vec![
                "delta [N]".into(),
                "max gain 1/(2 delta)".into(),
                "max |e|".into(),
                "|e(T_f)|".into(),
                "max |Delta psi|".into(),
            ],
            rows: delta_rows,
        },
        para(
            "The yaw-torque loop of the Remark (yaw as a state of model (2), tau = psi^r'' - k1 Delta psi' - k2 Delta psi) drives psi to psi^r, so no yaw is left for the transverse error: along (17) the antisymmetric error is never corrected (the cost of that way through the singularity), while the symmetric one is.",
        ),
        para(format!(
            "A reference with the same endpoints and rest at both ends that avoids the singularity: the quintic rest-to-rest profile along the diagonal plus a lateral bump h 16 tau^2 (1 - tau)^2 along (1, -1)/sqrt 2; the height is chosen to maximize min |u^r| (h = {} m gives {} N; table in the evidence). No singular time is found along it, and the exact inverse (delta = 0) tracks it (spectral abscissa {} 1/s, defect {}).",
            fmt(bump_h.0),
            fmt(min_u_bump),
            fmt(bmax),
            fmt(bdef)
        )),
        para("Dependence on the gains (antisymmetric initial error):"),
        Block::Table {
            header: vec![
                "(k1, k2)".into(),
                "bump ref. |e(T_f)|".into(),
                "(17) max |e|".into(),
                "(17) |e(T_f)|".into(),
            ],
            rows: gain_rows,
        },
        Block::Figure("fig5-tracking-path".into()),
        Block::Figure("fig6-yaw".into()),
        Block::Figure("flat-tracking-error".into()),
        Block::Figure("flat-ur".into()),
    ];
    let figures = figures(
        p,
        r17,
        bump,
        sing,
        sing_printed,
        printed_runs,
        corr,
        yaw,
        finv,
        onbump,
        cfg,
    );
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

#[allow(
    clippy::too_many_arguments,
    reason = "one call site, the pieces of one analysis"
)]
fn figures<R: Reference>(
    p: &X4Params,
    r17: &RationalPointToPoint,
    bump: &R,
    sing: &[Root],
    sing_printed: &[Root],
    printed_runs: &[Run],
    corr: &[Run],
    yaw: &[Run],
    finv: &[Run],
    onbump: &[Run],
    cfg: &RunConfig,
) -> Vec<Figure> {
    let i = 1; // antisymmetric initial error: the case that exposes the singularity
    let ref_path = |r: &dyn Fn(f64) -> (f64, f64)| Series {
        label: "reference".into(),
        points: (0..=200).map(|k| r(T_F * k as f64 / 200.0)).collect(),
        style: SeriesStyle::Dashed,
    };
    let p17 = ref_path(&|t| {
        let d = derivatives(r17, t, 0);
        (d[0][0], d[1][0])
    });
    let pb = ref_path(&|t| {
        let d = derivatives(bump, t, 0);
        (d[0][0], d[1][0])
    });
    let vl: Vec<(f64, String)> = sing.iter().map(|r| (r.t, "u^r = 0".to_string())).collect();
    let fig5 = Figure {
        name: "fig5-tracking-path".into(),
        caption: format!(
            "Toolkit's Fig. 5: path in the x-y plane from the antisymmetric initial error {:?}, p_d = {P_D} m, T_f = {T_F} s. Top: reference (17) with the corrected law, the Remark's yaw loop and the exact flat inverse; middle: the printed law (it leaves the reference); bottom: the corrected law on the curved reference with the same endpoints.",
            INITIAL_ERRORS[i].1
        ),
        plot: Plot::Panels(vec![
            LinePlot {
                title: "(17): corrected law, yaw loop, flat inverse".into(),
                x_label: "x [m]".into(),
                y_label: "y [m]".into(),
                series: vec![
                    p17.clone(),
                    path_series(&corr[i], "corrected", SeriesStyle::Line),
                    path_series(&yaw[i], "yaw loop (Remark)", SeriesStyle::Line),
                    path_series(&finv[i], "exact flat inverse", SeriesStyle::Dashed),
                ],
                equal_aspect: true,
                ..Default::default()
            },
            LinePlot {
                title: "(17): printed law".into(),
                x_label: "x [m]".into(),
                y_label: "y [m]".into(),
                series: vec![
                    p17,
                    path_series(&printed_runs[i], "printed", SeriesStyle::Line),
                ],
                equal_aspect: true,
                ..Default::default()
            },
            LinePlot {
                title: "curved reference: corrected law".into(),
                x_label: "x [m]".into(),
                y_label: "y [m]".into(),
                series: vec![pb, path_series(&onbump[i], "corrected", SeriesStyle::Line)],
                equal_aspect: true,
                ..Default::default()
            },
        ]),
    };
    let psi_series = |run: &Run, label: &str| Series {
        label: label.into(),
        points: run
            .times
            .iter()
            .zip(&run.psi)
            .map(|(t, v)| (*t, *v))
            .collect(),
        style: SeriesStyle::Line,
    };
    let psir_series = |run: &Run| Series {
        label: "psi^r".into(),
        points: run
            .times
            .iter()
            .zip(&run.psi_ref)
            .map(|(t, v)| (*t, *v))
            .collect(),
        style: SeriesStyle::Dashed,
    };
    let fig6 = Figure {
        name: "fig6-yaw".into(),
        caption: "Toolkit's Fig. 6: yaw psi and reference psi^r against time (antisymmetric initial error). Top: (17) (psi^r = pi/4), corrected law (damped inverse) and yaw loop; bottom: curved reference, corrected law.".into(),
        plot: Plot::Panels(vec![
            LinePlot {
                title: "(17)".into(),
                x_label: "t [s]".into(),
                y_label: "psi [rad]".into(),
                series: vec![psir_series(&corr[i]), psi_series(&corr[i], "corrected"), psi_series(&yaw[i], "yaw loop (Remark)"), psi_series(&finv[i], "exact flat inverse")],
                vlines: vl.clone(),
                ..Default::default()
            },
            LinePlot {
                title: "curved reference".into(),
                x_label: "t [s]".into(),
                y_label: "psi [rad]".into(),
                series: vec![psir_series(&onbump[i]), psi_series(&onbump[i], "corrected")],
                ..Default::default()
            },
        ]),
    };
    let styles = [
        SeriesStyle::Line,
        SeriesStyle::Dashed,
        SeriesStyle::Line,
        SeriesStyle::Dashed,
    ];
    let panel = |title: &str, runs: &[Run], log: bool, vlines: Vec<(f64, String)>| LinePlot {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: "|e| [m]".into(),
        series: runs
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let mut s = err_series(r, INITIAL_ERRORS[k].0, styles[k % 4]);
                if log {
                    s.points.retain(|pt| pt.1 > 0.0);
                }
                s
            })
            .collect(),
        vlines,
        log_y: log,
        ..Default::default()
    };
    let fig_err = Figure {
        name: "flat-tracking-error".into(),
        caption: format!(
            "Position tracking error against time, p_d = {P_D} m, T_f = {T_F} s, gains ({K1}, {K2}), delta = {DELTA} N, one curve per initial error."
        ),
        plot: Plot::Panels(vec![
            panel("printed law on (17)", printed_runs, true, vl.clone()),
            panel("corrected law on (17)", corr, true, vl.clone()),
            panel("yaw loop (Remark) on (17)", yaw, true, vl.clone()),
            panel("exact flat inverse on (17)", finv, true, vl.clone()),
            panel(
                "corrected law on the curved reference",
                onbump,
                true,
                Vec::new(),
            ),
        ]),
    };
    let n = cfg.pick(400, 200);
    let inputs17 = ReferenceInputs::new(*p, r17, sing);
    let sbump = Vec::<Root>::new();
    let inputs_b = ReferenceInputs::new(*p, bump, &sbump);
    let ur = |f: &dyn Fn(f64) -> f64, label: &str, style| Series {
        label: label.into(),
        points: (0..=n)
            .map(|k| {
                let t = T_F * k as f64 / n as f64;
                (t, f(t))
            })
            .collect(),
        style,
    };
    let mut vl_all = vl.clone();
    vl_all.extend(
        sing_printed
            .iter()
            .map(|r| (r.t, "printed u^r = 0".to_string())),
    );
    let fig_u = Figure {
        name: "flat-ur".into(),
        caption: format!(
            "Reference thrust u^r against time, p_d = {P_D} m, T_f = {T_F} s: the model's (continuous branch, sign change at the singular time), the printed (16), and the model's along the curved reference; vertical lines at the singular times found by root finding."
        ),
        plot: Plot::Lines(LinePlot {
            title: "u^r".into(),
            x_label: "t [s]".into(),
            y_label: "u^r [N]".into(),
            series: vec![
                ur(&|t| inputs17.at(t).u, "model, (17)", SeriesStyle::Line),
                ur(
                    &|t| {
                        let d = derivatives(r17, t, 1);
                        printed::reference_inputs_16(d[0][1], d[1][1], 1.0).0
                    },
                    "printed (16), (17)",
                    SeriesStyle::Dashed,
                ),
                ur(
                    &|t| inputs_b.at(t).u,
                    "model, curved reference",
                    SeriesStyle::Line,
                ),
            ],
            vlines: vl_all,
            ..Default::default()
        }),
    };
    vec![fig5, fig6, fig_err, fig_u]
}

/// Re-exported for callers that want the chosen numbers.
pub fn chosen_numbers() -> Value {
    json!({"p_d": P_D, "t_f": T_F, "k1": K1, "k2": K2, "delta": DELTA, "yaw_k1": YAW.k1, "yaw_k2": YAW.k2})
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn part_runs_quick_and_has_all_ids() {
        let cfg = RunConfig {
            quick: true,
            samples: 200,
            ..Default::default()
        };
        let part = part(&cfg).expect("part");
        let ids: Vec<&str> = part.claims.iter().map(|c| c.id.as_str()).collect();
        for id in [
            "flat.jacobian",
            "flat.invertible",
            "flat.inverse",
            "flat.reference-inputs",
            "flat.tracking-stable",
            "flat.yaw-reference",
            "plan.boundary",
            "plan.regular",
        ] {
            assert!(ids.contains(&id), "{id} missing");
        }
        assert_eq!(part.analyses[0].id, "tracking.corrected");
        let s = serde_json::to_string(&part.claims).expect("json");
        let again = serde_json::to_string(&super::part(&cfg).expect("part").claims).expect("json");
        assert_eq!(s, again, "results must be deterministic");
        assert!(!s.contains("NaN") && !s.contains("inf"));
        for c in &part.claims {
            eprintln!(
                "{} {:?}: {}\nMETHOD: {}\nCORRECTION: {:?}",
                c.id, c.verdict, c.evidence, c.method, c.correction
            );
        }
        eprintln!("{}", part.analyses[0].summary);
        for f in &part.figures {
            let panels = match &f.plot {
                Plot::Lines(l) => vec![l.clone()],
                Plot::Panels(v) => v.clone(),
                _ => vec![],
            };
            for l in panels {
                for s in &l.series {
                    let (xs, ys): (Vec<f64>, Vec<f64>) = s.points.iter().copied().unzip();
                    let mm = |v: &[f64]| {
                        (
                            v.iter().copied().fold(f64::INFINITY, f64::min),
                            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                        )
                    };
                    assert!(
                        s.points.iter().all(|p| p.0.is_finite() && p.1.is_finite()),
                        "{} {}",
                        f.name,
                        s.label
                    );
                    eprintln!(
                        "{} | {} | {}: n={} x={:?} y={:?}",
                        f.name,
                        l.title,
                        s.label,
                        s.points.len(),
                        mm(&xs),
                        mm(&ys)
                    );
                }
            }
        }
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
