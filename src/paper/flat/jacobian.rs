//! `flat.jacobian`, `flat.invertible` and `flat.inverse`: the deviation Jacobian (11) of model (15), its determinant and the inverse used by (12), against the symbolic engine and AD.

use super::*;

/// Largest entrywise differences over the samples: printed (11) vs AD, printed vs AD with rows
/// swapped, symbolic vs AD; and the largest AD entry.
pub(super) struct JacobianDiffs {
    pub(super) printed: f64,
    pub(super) printed_rows_swapped: f64,
    pub(super) symbolic: f64,
    pub(super) scale: f64,
}

pub(super) fn jacobian_diffs(
    p: &X4Params,
    samples: &[(f64, f64)],
    sym: &CompiledMatrix,
) -> JacobianDiffs {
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

pub(super) fn jacobian_claim(p: &X4Params, samples: &[(f64, f64)]) -> Claim {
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

/// Per matrix (printed, model): samples where "singular" (sigma_min <= AD_TOL sigma_max)
/// disagrees with u = 0; the largest |det - u| (printed) and |det + u| (model); the smallest
/// sigma_min / min(|u|, 1) over u != 0; the number of samples with u = 0.
pub(super) struct Invertibility {
    pub(super) bad_printed: usize,
    pub(super) bad_model: usize,
    pub(super) det_printed_minus_u: f64,
    pub(super) det_model_plus_u: f64,
    pub(super) min_ratio: f64,
    pub(super) zero_u: usize,
}

pub(super) fn invertibility(p: &X4Params, samples: &[(f64, f64)]) -> Invertibility {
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

pub(super) fn invertible_claim(p: &X4Params, samples: &[(f64, f64)]) -> Claim {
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

/// The products that decide (12)-(13), over the samples with |u| >= 1e-3.
pub(super) struct InverseProducts {
    pub(super) n: usize,
    /// `|(12)(11) - I|`: is (12) the inverse of the printed (11)?
    pub(super) printed_inverse: f64,
    /// `|(12) - m M^-1|` with the numeric inverse of the AD matrix.
    pub(super) vs_model_inverse: f64,
    /// `|(1/m) M (12) - I|`: does (12) give (13) on the model?
    pub(super) to_13: f64,
    /// `|(1/m) (11)(12) - I|`.
    pub(super) to_13_printed: f64,
    /// `|(1/m) M L* - I|` with `L* = m M_sym^-1` from the symbolic engine and `M` by AD.
    pub(super) corrected: f64,
    /// `M (12)` at the first sample, and its largest variation over the samples.
    pub(super) product: DMatrix<f64>,
    pub(super) product_variation: f64,
}

pub(super) fn inverse_products(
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

pub(super) fn inverse_claim(p: &X4Params, samples: &[(f64, f64)]) -> Claim {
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
pub(super) fn crossed_axes(r: &InverseProducts) -> bool {
    let exchange = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 1.0, 0.0]);
    (&r.product - exchange).amax() <= AD_TOL && r.product_variation <= AD_TOL
}

pub(super) fn inverse_correction(r: &InverseProducts, crossed: bool, det: &Expr) -> String {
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

pub(super) fn inverse_details(
    r: &InverseProducts,
    crossed: bool,
    sym: &ExprMatrix,
    det: &Expr,
) -> Vec<Block> {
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
