//! `flat.yaw-reference`: the Remark's yaw torque against the generic inversion of model (1)-(2).

use super::*;

/// Variables of model (1)-(2) as expressions: states `Var(0..8)`, inputs `(u, v, tau)` =
/// `Var(8..11)`, and `Var(11)` for the derivative that the yaw-rate row must match.
pub(super) const YAW_TARGET: usize = 11;

/// `tau^r` from the yaw rows of model (1)-(2), by the symbolic engine: when the `psi` row is the
/// integrator `psi' = w` (checked), `w = psi^r'` along the reference and the `w` row, solved for
/// `tau` (affine in it, checked), must give `w' = psi^r''` (= `Var(YAW_TARGET)`).
pub(super) fn model_yaw_torque(p: &X4Params) -> Option<Expr> {
    let v = Expr::vars(0, YAW_TARGET + 1);
    let f = planar(p, &v[..8], &v[8..11]);
    if !is_integrator_of(&f[6], 7) {
        return None;
    }
    solve_affine(&f[7], 10, v[YAW_TARGET].clone())
}

/// The same solve on the printed (10): `psi' = tau` solved for `tau` at `psi' = psi^r'`.
pub(super) fn printed_yaw_torque() -> Option<Expr> {
    let row = printed::yaw_equation_10(Expr::var(0));
    solve_affine(&row, 0, Expr::var(1))
}

pub(super) fn yaw_names(latex: bool) -> Vec<String> {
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
pub(super) fn yaw_vars(p: &X4Params, r: &RefPoint) -> Vec<f64> {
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
pub(super) fn yaw_replay<R: Reference>(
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
    let refs = unwrap(&times.iter().map(|t| inputs.at(*t).psi).collect::<Vec<_>>());
    Ok(xs
        .iter()
        .zip(&refs)
        .map(|(x, r)| (x[6] - r).abs())
        .fold(0.0, f64::max))
}

/// The two references of `flat.yaw-reference`: (17) and the curved bump (psi^r varies), as
/// hand-derived references and as the specs of the generic path.
pub(super) struct YawRefs<'a> {
    pub(super) r17: &'a RationalPointToPoint,
    /// The hand-derived flat map's roots along (17).
    pub(super) sing17: &'a [Root],
    pub(super) bump: &'a PolynomialReference,
    pub(super) spec17: &'a ReferenceSpec,
    /// The generic path on (1)-(2) and its outcomes along (17) and the bump.
    pub(super) planar: &'a Planar,
    pub(super) planar17: ReferenceOutcome,
    pub(super) planar_bump: ReferenceOutcome,
}

/// Grid points of a generic reference outcome where the inversion is regular (not failed, and
/// `sigma_rel` above the round-trip floor of the generic path): `tau^r` is defined there.
pub(super) fn regular_points(o: &ReferenceOutcome) -> Vec<usize> {
    (0..o.times.len())
        .filter(|&i| {
            o.sigma_rel[i] >= crate::flat::model::ROUND_TRIP_MIN_SIGMA
                && !o.failed_times.contains(&o.times[i])
        })
        .collect()
}

/// What [`yaw_generic`] found along one reference.
pub(super) struct YawFound {
    /// Largest `|tau^r - w^r|` (the Remark says `tau^r = psi^r'`, and `w = psi'` in the model).
    pub(super) printed: f64,
    /// The same, each difference times `sigma_rel` at its point (see [`yaw_generic`]).
    pub(super) printed_scaled: f64,
    /// Largest `|tau^r|`, `|w^r|`.
    pub(super) scale: f64,
    /// Largest `|tau^r - tau_sym|` times `sigma_rel`, against the symbolic engine's torque on
    /// the hand-derived reference inputs (the second method).
    pub(super) second_scaled: f64,
    pub(super) points: usize,
}

/// Along a generic outcome of (1)-(2), over its regular grid points ([`YawFound`]). The
/// inversion solves the prolonged equations to a relative residual; its error in the unknowns
/// is that residual amplified by up to `1 / sigma_rel` (the inverse conditioning of the
/// prolonged Jacobian), so differences are compared after multiplying by `sigma_rel`: near a
/// singular time the tolerance widens as the inversion's own accuracy does.
pub(super) fn yaw_generic<R: Reference>(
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

pub(super) fn yaw_claim(p: &X4Params, refs: &YawRefs<'_>, cfg: &RunConfig) -> crate::Result<Claim> {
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
    let sb = singular_points(&model_flat_map(p), refs.bump, &opts)?;
    let (ib, i17) = (
        ReferenceInputs::new(*p, refs.bump, &sb),
        ReferenceInputs::new(*p, refs.r17, refs.sing17),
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

pub(super) fn yaw_correction(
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
