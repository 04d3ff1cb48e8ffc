//! `plan.boundary` and `plan.regular`: the boundary conditions of (17) and the singular times along it, from the generic reference analysis.

use super::*;

/// Reference (17) for one `(p_d, T_f)` through the generic path.
pub(super) struct Plan {
    pub(super) pd: f64,
    pub(super) tf: f64,
    pub(super) spec: ReferenceSpec,
    pub(super) out: ReferenceOutcome,
}

pub(super) fn plans(g: &Flyer, grid: usize, seed: u64) -> crate::Result<Vec<Plan>> {
    PLANS
        .iter()
        .map(|&(pd, tf)| {
            let spec = g.reference_17(pd, tf)?;
            let out = g.reference(&spec, grid, seed)?;
            Ok(Plan { pd, tf, spec, out })
        })
        .collect()
}

/// One printed boundary condition of (17) against the reference's exact derivative.
pub(super) struct Condition {
    /// The derivative, e.g. `x^(2)`, and the condition, e.g. `x^(2)(T_f)`.
    pub(super) derivative: String,
    pub(super) name: String,
    pub(super) got: f64,
    pub(super) printed: f64,
    pub(super) met: bool,
}

/// `y_axis^(k)` at the start or end of a generic reference outcome.
pub(super) fn boundary_value(
    o: &ReferenceOutcome,
    end: bool,
    axis: usize,
    k: usize,
) -> crate::Result<f64> {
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

pub(super) fn boundary_conditions(
    o: &ReferenceOutcome,
    pd: f64,
    tf: f64,
) -> crate::Result<Vec<Condition>> {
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
pub(super) fn quintic_alternative() -> crate::Result<(f64, String)> {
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

pub(super) fn boundary_claim(o17: &ReferenceOutcome, plans: &[Plan]) -> crate::Result<Claim> {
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

pub(super) fn boundary_correction(conds: &[Condition], quintic: &str, qerr: f64) -> String {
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

pub(super) fn boundary_details(conds: &[Condition], dep_rows: Vec<Vec<Vec<Inline>>>) -> Vec<Block> {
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
pub(super) type Rows = Vec<Vec<Vec<Inline>>>;

pub(super) fn boundary_dependence(plans: &[Plan]) -> crate::Result<(Vec<Value>, Rows)> {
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

pub(super) fn roots_json(r: &[Root], halve: bool) -> Value {
    Value::Array(
        r.iter()
            .map(|x| json!({"t": num(x.t), "multiplicity": if halve { x.multiplicity / 2 } else { x.multiplicity }}))
            .collect(),
    )
}

/// Roots of a squared quantity, with the multiplicity of the quantity (half).
pub(super) fn show_roots(v: &[Root]) -> String {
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
pub(super) fn show_singular(v: &[SingularTime]) -> String {
    if v.is_empty() {
        return "none".into();
    }
    v.iter()
        .map(|x| format!("{} s (multiplicity {} of det)", fmt(x.t), x.multiplicity))
        .collect::<Vec<_>>()
        .join(", ")
}

pub(super) fn times_json(v: &[SingularTime]) -> Value {
    json!(v.iter().map(|x| num(x.t)).collect::<Vec<_>>())
}

/// Do the generic inversion and the hand-derived flat map find the same singular times?
pub(super) fn singular_agree(generic: &[SingularTime], hand: &[Root], tf: f64) -> bool {
    generic.len() == hand.len()
        && generic
            .iter()
            .zip(hand)
            .all(|(a, b)| (a.t - b.t).abs() <= SINGULAR_AGREE_RTOL * tf)
}

/// At each singular time, the model's `u^r` on the grid cells on either side (N): the sign
/// tells whether the continuation's `u^r` changes sign there.
pub(super) fn u_either_side(o: &ReferenceOutcome, s: &SingularTime) -> (Option<f64>, Option<f64>) {
    let h = o.times.get(1).map_or(0.0, |t1| t1 - o.times[0]);
    let before = o.times.iter().rposition(|t| *t < s.t - 0.5 * h);
    let after = o.times.iter().position(|t| *t > s.t + 0.5 * h);
    (
        before.map(|i| o.inputs[i][0]),
        after.map(|i| o.inputs[i][0]),
    )
}

/// Evidence rows, table rows, plans with singular times, plans with them only at T_f/2.
pub(super) type RegularDependence = (Vec<Value>, Vec<Vec<Vec<Inline>>>, usize, usize);

/// Singular times of the generic inversion and of the printed u^r for each `(p_d, T_f)` of
/// [`PLANS`]; how many plans have singular times, and how many only at T_f/2.
pub(super) fn regular_dependence(g: &Flyer, plans: &[Plan]) -> crate::Result<RegularDependence> {
    let (mut dep, mut rows) = (Vec::new(), Vec::new());
    let (mut with_sing, mut at_half) = (0usize, 0usize);
    for pl in plans {
        let s = &pl.out.singular_times;
        let sp = g.printed_u_roots(&pl.spec)?;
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
pub(super) fn regular_alternatives(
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
pub(super) struct Regular<'a> {
    pub(super) o17: &'a ReferenceOutcome,
    pub(super) hand: &'a [Root],
    pub(super) printed: &'a [Root],
}

pub(super) fn regular_claim(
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
    let (dep, dep_rows, with_sing, at_half) = regular_dependence(g, plans)?;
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

pub(super) fn regular_details(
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
pub(super) fn sign_sentence(o: &ReferenceOutcome) -> String {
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

pub(super) fn regular_correction(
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
