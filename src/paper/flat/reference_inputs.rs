//! `flat.reference-inputs`: the printed (16) substituted into (15) along (17) on the generic path, against the generic inversion.

use super::*;

/// The printed (16) with each sign of its `+-` through the generic substitution check.
pub(super) struct Printed16 {
    /// `(sign, claim, outcome)` for `+` and `-`.
    pub(super) signs: [(f64, Parametrization, ParametrizationOutcome); 2],
}

impl Printed16 {
    pub(super) fn new(g: &Flyer, cfg: &RunConfig) -> crate::Result<Self> {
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
    pub(super) fn best(&self) -> &(f64, Parametrization, ParametrizationOutcome) {
        let [a, b] = &self.signs;
        if b.2.max_residual < a.2.max_residual {
            b
        } else {
            a
        }
    }
}

/// The claimed inputs along a reference at `times` (exact jets of the reference).
pub(super) fn claimed_inputs(
    claim: &Parametrization,
    r: &ReferenceSpec,
    times: &[f64],
) -> Vec<Vec<f64>> {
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
pub(super) fn claim_vs_inversion(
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
pub(super) fn prolonged_equations(g: &Flyer, latex: bool) -> Vec<String> {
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

pub(super) fn reference_inputs_claim(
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

pub(super) fn reference_inputs_evidence(
    pr: &Printed16,
    g: &Flyer,
    (du, dpsi, n): (f64, f64, usize),
) -> Value {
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

pub(super) fn reference_inputs_correction(
    g: &Flyer,
    pr: &Printed16,
    (du, dpsi): (f64, f64),
) -> String {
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

pub(super) fn reference_inputs_details(g: &Flyer, pr: &Printed16) -> Vec<Block> {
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
