//! The `tracking.corrected` analysis: the law rebuilt from computed objects, the Remark's yaw loop and the exact flat inverse, simulated on the generic tracking path, with their figures.

use super::*;

/// `min |u^r|` of the model's inversion over the grid of a generic reference outcome (N).
pub(super) fn min_abs_u(o: &ReferenceOutcome) -> f64 {
    o.inputs
        .iter()
        .map(|u| u[0].abs())
        .fold(f64::INFINITY, f64::min)
}

/// Choose the lateral bump height (m) from 16 candidates up to 2 p_d by `min |u^r|` of the
/// generic inversion along each.
pub(super) fn best_bump(
    g: &Flyer,
    grid: usize,
    seed: u64,
) -> crate::Result<(f64, Vec<(f64, f64)>)> {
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
pub(super) fn final_label(run: &Run) -> String {
    match run.escaped_at {
        Some(t) => format!("left at t = {} s", fmt(t)),
        None => fmt(run.final_error()),
    }
}

pub(super) fn err_series(run: &Run, label: &str, style: SeriesStyle) -> Series {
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

pub(super) fn path_series(run: &Run, label: &str, style: SeriesStyle) -> Series {
    Series {
        label: label.into(),
        points: run.states.iter().map(|s| (s[0], s[2])).collect(),
        style,
    }
}

/// The references and laws of `tracking.corrected`.
pub(super) struct Setup<'a, R: Reference> {
    pub(super) p: X4Params,
    pub(super) r17: &'a RationalPointToPoint,
    pub(super) sing_printed: &'a [Root],
    pub(super) bump: &'a R,
    /// The printed (16) with the sign `+`, for the figure of `u^r`.
    pub(super) claim16: Parametrization,
    pub(super) bump_h: (f64, Vec<(f64, f64)>),
    /// The generic path along (17) and along the curved reference.
    pub(super) l17: &'a Laws<'a>,
    pub(super) lbump: &'a Laws<'a>,
    /// The generic path on (1)-(2), for the Remark's yaw loop.
    pub(super) yaw: &'a YawRefs<'a>,
}

/// The exact law derived from (15) and its flat outputs ([`ExactLaw`]: relative degrees,
/// decoupling matrix and Newton on the branch of the reference inputs) with the error dynamics
/// `e'' + k1 e' + k2 e = 0` on both axes.
pub(super) fn exact_law(laws: &Laws<'_>) -> crate::Result<ExactLaw> {
    let gains = vec![vec![K2, K1]; laws.g.spec.outputs.len()];
    Ok(ExactLaw::new(&laws.g.sys, &laws.g.spec.outputs, &gains)?)
}

/// The exact law simulated by the generic tracking path from each of [`INITIAL_ERRORS`].
pub(super) fn exact_sim(laws: &Laws<'_>) -> crate::Result<Vec<Run>> {
    let law = exact_law(laws)?;
    let errors: Vec<Vec<f64>> = initial_errors().iter().map(|e| e.to_vec()).collect();
    let o = exact_tracking_outcome(&laws.g.sys, &laws.g.pro, laws.spec, &law, &errors, laws.out);
    Ok(runs_of(&o, laws.out))
}

/// The corrected law (symbolic engine, [`Flyer::corrected_law`]) simulated by the generic
/// tracking path from `errors`.
pub(super) fn corrected_sim(
    laws: &Laws<'_>,
    gains: (f64, f64, f64),
    errors: &[[f64; 4]],
) -> crate::Result<Vec<Run>> {
    let law = laws.g.corrected_law(gains, laws.mass, errors)?;
    let o = laws.simulate(&law);
    Ok(o.runs
        .iter()
        .map(|run| run_of(run, laws.out, Yaw::Input(1)))
        .collect())
}

/// The Remark's yaw loop ([`Planar::yaw_loop_law`]) along (17), simulated by the generic
/// tracking path on (1)-(2) from `errors`.
pub(super) fn yaw_sim<R: Reference>(
    s: &Setup<'_, R>,
    errors: &[[f64; 4]],
) -> crate::Result<Vec<Run>> {
    let y = s.yaw;
    let law = y
        .planar
        .yaw_loop_law((K1, K2, DELTA), YAW, s.p.mass_kg, errors)?;
    let spec = Planar::spec(y.spec17);
    let o = tracking_outcome(&y.planar.sys, &y.planar.pro, &spec, &law, &y.planar17);
    Ok(o.runs
        .iter()
        .map(|run| run_of(run, &y.planar17, Yaw::State(6)))
        .collect())
}

/// The runs from each initial error: printed, corrected, the Remark's yaw loop and the exact
/// flat inverse on (17), and the corrected law on the curved reference.
pub(super) struct Runs<'a> {
    pub(super) printed: &'a [Run],
    pub(super) corr: Vec<Run>,
    pub(super) yaw: Vec<Run>,
    pub(super) finv: Vec<Run>,
    pub(super) onbump: Vec<Run>,
}

pub(super) fn corrected_runs<'a, R: Reference>(
    s: &Setup<'_, R>,
    printed: &'a [Run],
) -> crate::Result<Runs<'a>> {
    let errors = initial_errors();
    let jobs: Vec<crate::Result<Vec<Run>>> = crate::parallel::map(4, |j| match j {
        0 => exact_sim(s.l17),
        1 => corrected_sim(s.l17, (K1, K2, DELTA), &errors),
        2 => corrected_sim(s.lbump, (K1, K2, 0.0), &errors),
        _ => yaw_sim(s, &errors),
    });
    let mut runs: Vec<Vec<Run>> = jobs.into_iter().collect::<crate::Result<_>>()?;
    let yaw = runs.pop().unwrap_or_default();
    let onbump = runs.pop().unwrap_or_default();
    let corr = runs.pop().unwrap_or_default();
    let finv = runs.pop().unwrap_or_default();
    Ok(Runs {
        printed,
        corr,
        yaw,
        finv,
        onbump,
    })
}

impl Runs<'_> {
    pub(super) fn laws(&self, i: usize) -> [(&'static str, &Run); 5] {
        [
            ("printed", &self.printed[i]),
            ("corrected", &self.corr[i]),
            ("yaw loop (Remark)", &self.yaw[i]),
            ("exact flat inverse", &self.finv[i]),
            ("corrected, bump ref.", &self.onbump[i]),
        ]
    }
    pub(super) fn table(&self) -> (Vec<Vec<Vec<Inline>>>, Vec<Value>) {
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

pub(super) fn finals(runs: &[Run]) -> String {
    runs.iter().map(final_label).collect::<Vec<_>>().join(", ")
}

/// The initial errors (names) from which a run converged.
pub(super) fn recovered(runs: &[Run]) -> Vec<&'static str> {
    runs.iter()
        .zip(INITIAL_ERRORS)
        .filter(|(r, (_, e0))| converged(r, *e0))
        .map(|(_, (n, _))| n)
        .collect()
}

/// Dependence on delta of the corrected law on (17) from the antisymmetric error.
pub(super) fn delta_dependence<R: Reference>(s: &Setup<'_, R>) -> crate::Result<Vec<Run>> {
    let e_asym = INITIAL_ERRORS[1].1;
    let runs: Vec<crate::Result<Vec<Run>>> = crate::parallel::map(DELTAS.len(), |i| {
        corrected_sim(s.l17, (K1, K2, DELTAS[i]), &[e_asym])
    });
    flatten_ok(runs)
}

/// The items of parallel jobs, in order, or the first job's error.
pub(super) fn flatten_ok<I: IntoIterator>(
    jobs: Vec<crate::Result<I>>,
) -> crate::Result<Vec<I::Item>> {
    Ok(jobs
        .into_iter()
        .collect::<crate::Result<Vec<_>>>()?
        .into_iter()
        .flatten()
        .collect())
}

/// Dependence on the gains of the corrected law on the curved reference and on (17), from the
/// antisymmetric error.
pub(super) fn gain_dependence<R: Reference>(s: &Setup<'_, R>) -> crate::Result<Vec<(Run, Run)>> {
    let e_asym = INITIAL_ERRORS[1].1;
    let runs: Vec<crate::Result<Option<(Run, Run)>>> = crate::parallel::map(GAIN_SET.len(), |i| {
        let (k1, k2) = GAIN_SET[i];
        let a = corrected_sim(s.lbump, (k1, k2, 0.0), &[e_asym])?;
        let b = corrected_sim(s.l17, (k1, k2, DELTA), &[e_asym])?;
        Ok(a.into_iter().zip(b).next())
    });
    flatten_ok(runs)
}

/// `Some(true)` when `v` increases, `Some(false)` when it decreases (weakly, over all entries),
/// `None` otherwise.
pub(super) fn monotone(v: &[f64]) -> Option<bool> {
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
pub(super) struct Linearizations {
    pub(super) corrected: Scan,
    pub(super) flat_inverse: Scan,
    pub(super) bump: Scan,
    pub(super) eigenvalues: Vec<(f64, f64)>,
}

pub(super) fn linearizations<R: Reference>(s: &Setup<'_, R>) -> crate::Result<Linearizations> {
    let target = second_order_error_matrix(&[(K1, K2), (K1, K2)]);
    let sing_t = s.l17.singular();
    let corrected = s.l17.at_reference(&s.l17.corrected((K1, K2, DELTA))?);
    let bump = s.lbump.at_reference(&s.lbump.corrected((K1, K2, 0.0))?);
    let l = s.l17;
    let exact = exact_law_at_reference(&l.g.sys, &l.g.pro, l.spec, &exact_law(l)?, l.out);
    let at = |t: f64| {
        corrected
            .iter()
            .min_by(|a, b| (a.t - t).abs().total_cmp(&(b.t - t).abs()))
            .map(|l| eigenvalues(&l.jacobian))
            .unwrap_or_default()
    };
    Ok(Linearizations {
        corrected: scan(&corrected, &sing_t, SKIP_WINDOW, Some(&target)),
        flat_inverse: scan(&exact, &sing_t, SKIP_WINDOW, Some(&target)),
        bump: scan(&bump, &[], 0.0, Some(&target)),
        eigenvalues: at(0.3 * T_F),
    })
}

/// Largest |derivative of order 1, 2| of a reference at its two ends, and the largest
/// endpoint error against (0, 0) and (p_d, p_d).
pub(super) fn rest_at_ends<R: Reference>(r: &R) -> (f64, f64) {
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

pub(super) fn is_hurwitz_solution(sc: &Scan) -> bool {
    sc.defect <= DEFECT_TOL && sc.abscissa_max < -HURWITZ_MARGIN
}

pub(super) fn summary<R: Reference>(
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
        "Along (17) (p_d = {P_D} m, T_f = {T_F} s) the model's inversion is singular (u^r = 0) at t = {}. The law rebuilt from the model (the model's flat map for u^r, psi^r; (Delta u, Delta psi) = m M^+ nu with M the symbolic engine's Jacobian of (15) and M^+ its symbolic damped inverse, delta = {DELTA} N; simulated by the generic tracking path) {law}; from the {} initial errors its final errors are [{}] m ({}). The Remark's yaw loop with the model's tau_psi^r: [{}] m ({}). The exact linearizing law derived from (15) (relative degrees and decoupling matrix by the symbolic engine, Newton from the reference inputs): [{}] m ({}, yaw rate up to {} rad/s). Along a curved reference with the same endpoints (lateral bump h = {} m, min |u^r| = {} N, singular times: {}) the corrected law with the exact inverse gives [{}] m.",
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

pub(super) fn corrected_analysis<R: Reference>(
    s: &Setup<'_, R>,
    printed_runs: &[Run],
) -> crate::Result<(Analysis, Vec<Figure>)> {
    let runs = corrected_runs(s, printed_runs)?;
    let deltas = delta_dependence(s)?;
    let gains = gain_dependence(s)?;
    let lin = linearizations(s)?;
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
    let evidence = corrected_evidence(s, &lin, ev_runs, &deltas, &gains, (min_u_bump, max_u17));
    let mut details = vec![
        para(format!(
            "Numbers used: m = {} kg, p_d = {P_D} m, T_f = {T_F} s, gains k1 = {K1}, k2 = {K2} on both axes, regularization delta = {DELTA} N (the corrected law's inverse is the damped inverse M^T (M M^T + delta^2 I)^-1, which equals M^-1 for delta = 0; along a singular direction with singular value sigma it acts as sigma/(sigma^2 + delta^2) <= 1/(2 delta) instead of 1/sigma), yaw-loop gains k1 = {}, k2 = {}. Initial errors (Dx, Dx', Dy, Dy') are listed in the table.",
            s.p.mass_kg, YAW.0, YAW.1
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

pub(super) fn corrected_evidence<R: Reference>(
    s: &Setup<'_, R>,
    lin: &Linearizations,
    ev_runs: Vec<Value>,
    deltas: &[Run],
    gains: &[(Run, Run)],
    (min_u_bump, max_u17): (f64, f64),
) -> Value {
    let ev_delta: Vec<Value> = DELTAS.iter().zip(deltas).map(|(d, run)| json!({"delta": d, "max_error": num(run.max_error()), "final_error": num(run.final_error()), "escaped_at": run.escaped_at.map_or(Value::Null, num), "max_abs_dpsi": num(run.max_dpsi)})).collect();
    let ev_gain: Vec<Value> = GAIN_SET.iter().zip(gains).map(|((k1, k2), (a, b))| json!({"k1": k1, "k2": k2, "bump_final_error": num(a.final_error()), "bump_escaped_at": a.escaped_at.map_or(Value::Null, num), "r17_max_error": num(b.max_error()), "r17_final_error": num(b.final_error()), "r17_escaped_at": b.escaped_at.map_or(Value::Null, num)})).collect();
    let (rest, ends) = rest_at_ends(s.bump);
    json!({
        "p_d": P_D, "t_f": T_F, "k1": K1, "k2": K2, "delta": DELTA, "yaw_k1": YAW.0, "yaw_k2": YAW.1, "mass": s.p.mass_kg,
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
        "integrator": format!("Dormand-Prince 5(4) (crate::sim), rtol {:.0e}, atol {:.0e}; every law (printed, corrected, exact flat inverse on (15); the yaw loop on (1)-(2)) by the generic tracking path at the {} times of the reference grid (steps <= one grid cell)", crate::flat::tracking::SIM_RTOL, crate::flat::tracking::SIM_ATOL, s.l17.out.times.len()),
    })
}

pub(super) fn law_paragraphs<R: Reference>(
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

pub(super) fn delta_blocks(deltas: &[Run]) -> Vec<Block> {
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

pub(super) fn bump_blocks<R: Reference>(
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
pub(super) const SHOWN: usize = 1;

pub(super) fn figures<R: Reference>(s: &Setup<'_, R>, runs: &Runs<'_>) -> Vec<Figure> {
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

pub(super) fn ref_path<R: Reference + ?Sized>(r: &R) -> Series {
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

pub(super) fn xy_panel(title: &str, series: Vec<Series>) -> LinePlot {
    LinePlot {
        title: title.into(),
        x_label: "x [m]".into(),
        y_label: "y [m]".into(),
        series,
        equal_aspect: true,
        ..Default::default()
    }
}

pub(super) fn fig_path<R: Reference>(s: &Setup<'_, R>, runs: &Runs<'_>) -> Figure {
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

pub(super) fn time_series(times: &[f64], v: &[f64], label: &str, style: SeriesStyle) -> Series {
    Series {
        label: label.into(),
        points: times.iter().zip(v).map(|(t, v)| (*t, *v)).collect(),
        style,
    }
}

pub(super) fn fig_yaw<R: Reference>(
    s: &Setup<'_, R>,
    runs: &Runs<'_>,
    vl: &[(f64, String)],
) -> Figure {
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

pub(super) fn error_panel(title: &str, runs: &[Run], vlines: Vec<(f64, String)>) -> LinePlot {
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

pub(super) fn fig_error(runs: &Runs<'_>, vl: &[(f64, String)]) -> Figure {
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

pub(super) fn fig_thrust<R: Reference>(s: &Setup<'_, R>, vl: &[(f64, String)]) -> Figure {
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
