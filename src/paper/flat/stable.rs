//! `flat.tracking-stable`: the printed law (12)-(14) along (17) on the generic tracking path, its linearization scans and simulations.

use super::*;

/// The two numbers a sentence about a linearization scan rests on.
pub(super) fn scan_numbers(sc: &Scan) -> String {
    format!(
        "defect {} m/s^2, spectral abscissa up to {} 1/s",
        fmt(sc.defect),
        fmt(sc.abscissa_max)
    )
}

/// The linearized error dynamics of a law at zero error over the reference grid.
#[derive(Clone, Copy, Debug)]
pub(super) struct Scan {
    /// Largest and smallest spectral abscissa over the times.
    pub(super) abscissa_max: f64,
    pub(super) abscissa_min: f64,
    /// Largest defect `|e'|` at zero error (Euclidean norm over the states).
    pub(super) defect: f64,
    /// Largest entry variation of `A(t)` from its first value.
    pub(super) variation: f64,
    /// Largest `|trace A(t)|`.
    pub(super) trace_abs_max: f64,
    /// Largest `det A(t)` (the product of its eigenvalues).
    pub(super) det_max: f64,
    /// Largest entrywise `|A(t) - target|`, when a target matrix is given.
    pub(super) vs_target: f64,
    /// Times scanned, and times skipped because `A(t)` is not finite there (forward AD
    /// through a square root at 0: the printed `u^r` at rest).
    pub(super) times: usize,
    pub(super) non_finite: usize,
}

/// Scan a law's [`LawAtReference`] values, skipping `window` around the times in `skip`;
/// `target` is a matrix that `A(t)` is compared with.
pub(super) fn scan(
    at: &[LawAtReference],
    skip: &[f64],
    window: f64,
    target: Option<&DMatrix<f64>>,
) -> Scan {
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
pub(super) struct Laws<'a> {
    pub(super) g: &'a Flyer,
    pub(super) spec: &'a ReferenceSpec,
    pub(super) out: &'a ReferenceOutcome,
    pub(super) mass: f64,
}

impl Laws<'_> {
    pub(super) fn printed(
        &self,
        ff: Feedforward,
        gains: (f64, f64, f64),
    ) -> crate::Result<TrackingSpec> {
        self.g.printed_law(ff, gains, &initial_errors())
    }
    pub(super) fn corrected(&self, gains: (f64, f64, f64)) -> crate::Result<TrackingSpec> {
        self.g.corrected_law(gains, self.mass, &initial_errors())
    }
    pub(super) fn at_reference(&self, law: &TrackingSpec) -> Vec<LawAtReference> {
        law_at_reference(&self.g.sys, &self.g.pro, self.spec, law, self.out)
    }
    pub(super) fn simulate(&self, law: &TrackingSpec) -> TrackingOutcome {
        tracking_outcome(&self.g.sys, &self.g.pro, self.spec, law, self.out)
    }
    pub(super) fn singular(&self) -> Vec<f64> {
        self.out.singular_times.iter().map(|s| s.t).collect()
    }
}

pub(super) fn initial_errors() -> Vec<[f64; 4]> {
    INITIAL_ERRORS.iter().map(|e| e.1).collect()
}

/// Per gain pair: the printed law's scan, the scan of (12)+(14) with the model's u^r, psi^r,
/// and the corrected law's (exact inverse) compared with the decoupled error dynamics.
pub(super) struct GainScan {
    pub(super) k1: f64,
    pub(super) k2: f64,
    pub(super) printed: Scan,
    pub(super) printed12: Scan,
    pub(super) corrected: Scan,
}

/// Half-width of the window around the singular times skipped in the scans of the laws that
/// divide by the model's `u^r` (which vanishes there): 5 % of T_f, a choice stated in the
/// method; the scans describe the linearization away from the singular times.
pub(super) const SKIP_WINDOW: f64 = 0.05 * T_F;

pub(super) fn gain_scans(laws: &Laws<'_>) -> crate::Result<Vec<GainScan>> {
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
pub(super) fn plan_defects(g: &Flyer, plans: &[Plan], mass: f64) -> crate::Result<Vec<Value>> {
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

pub(super) fn model_flat_map(p: &X4Params) -> FlyerFlatMap {
    FlyerFlatMap {
        params: *p,
        branch: Branch::Atan2 { sign: 1.0 },
    }
}

pub(super) fn initial_norm(e0: [f64; 4]) -> f64 {
    (e0[0] * e0[0] + e0[2] * e0[2]).sqrt()
}

/// A run counts as converging when it stayed near the reference and ended with a tenth of its
/// initial position error.
pub(super) fn converged(run: &Run, e0: [f64; 4]) -> bool {
    run.escaped_at.is_none() && run.final_error() < 0.1 * initial_norm(e0)
}

/// Where a generic run holds the yaw `psi`: an input of (15), or a state of (1)-(2).
#[derive(Clone, Copy)]
pub(super) enum Yaw {
    Input(usize),
    State(usize),
}

/// The `(applied, reference)` yaw of a generic run at grid index `i`.
pub(super) fn yaw_at(tr: &TrackingRun, o: &ReferenceOutcome, i: usize, yaw: Yaw) -> (f64, f64) {
    match yaw {
        Yaw::Input(j) => (tr.inputs[i][j], o.inputs[i][j]),
        Yaw::State(j) => (tr.states[i][j], o.states[i][j]),
    }
}

/// A generic tracking run as a [`Run`] of the flyer (position error, applied yaw) for the
/// tables and figures.
pub(super) fn run_of(tr: &TrackingRun, o: &ReferenceOutcome, yaw: Yaw) -> Run {
    let k = tr.states.len().min(o.times.len());
    let (mut psi, mut psir) = (Vec::new(), Vec::new());
    let mut run = Run {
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

pub(super) fn runs_of(o: &TrackingOutcome, r: &ReferenceOutcome) -> Vec<Run> {
    o.runs
        .iter()
        .map(|run| run_of(run, r, Yaw::Input(1)))
        .collect()
}

pub(super) fn tracking_stable_claim(
    laws: &Laws<'_>,
    plans: &[Plan],
) -> crate::Result<(Claim, Vec<Run>)> {
    let mut c = claim(
        "flat.tracking-stable",
        "Sec. 5, Prop. (15)-(16)",
        "System (15) under u = u^r + Delta u, psi = psi^r + Delta psi, with (12) and (14) and positive gains, is locally asymptotically stable about the reference.",
    );
    let scans = gain_scans(laws)?;
    let chosen = laws.printed(Feedforward::Printed16, (K1, K2, DELTA))?;
    let runs = runs_of(&laws.simulate(&chosen), laws.out);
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
            let rs = runs_of(&laws.simulate(&law), laws.out);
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

pub(super) fn tracking_method(laws: &Laws<'_>, chosen: &TrackingSpec) -> String {
    format!(
        "The printed law as data, (16) for u^r, psi^r (psi^r extended at rest by its limit arctan(x^r''/y^r'')), (12) with 1/u^r regularized as u^r/((u^r)^2 + delta^2), delta = {DELTA} N, and (14), written as a [tracking] law of a model file (at (k1, k2) = ({K1}, {K2}): u = {}, psi = {}), on model (15) along (17) (p_d = {P_D} m, T_f = {T_F} s) through the generic path: the reference inverted by the model's flat map on a grid of {} cells, the law at zero error at every grid time (defect |f(x_r, law) - x_r'| and the Jacobian A(t) of the error dynamics by forward AD through the law's and the model's expressions), for each of {} positive gain pairs (k1, k2) on both axes. The paper asks for an appropriate choice of gains, so the statement requires one pair: for it the reference must solve the closed loop (defect within {DEFECT_TOL:.0e} m/s^2 at every time) and A(t) must be Hurwitz at every time where it is finite (margin {HURWITZ_MARGIN:.0e}; the times where forward AD through the printed sqrt at rest is not finite are counted in the evidence); then the generic tracking simulations (tracking.converges of a model file) from {} initial errors at that pair decide. Fails when the defect exceeds the tolerance for every pair tried (the evidence shows its spread over the pairs: at zero error nu = 0, so it cannot depend on the gains). Explanations, not used for the verdict: (12)+(14) with the model's u^r, psi^r and the corrected law (times within {SKIP_WINDOW} s of the singular times skipped), and the printed law simulated at ({K1}, {K2}).",
        chosen.text[0],
        chosen.text[1],
        laws.out.times.len().saturating_sub(1),
        GAIN_SET.len(),
        INITIAL_ERRORS.len(),
    )
}

pub(super) fn tracking_evidence(scans: &[GainScan], runs: &[Run], plans: Vec<Value>) -> Value {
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
pub(super) fn corrected_decoupled(g: &GainScan) -> bool {
    g.corrected.vs_target <= AD_TOL * g.k1.max(g.k2).max(1.0) && g.corrected.defect <= DEFECT_TOL
}

pub(super) fn tracking_correction(scans: &[GainScan], corrected: &[String]) -> String {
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

pub(super) fn tracking_details(scans: &[GainScan], runs: &[Run], plans: &[Value]) -> Vec<Block> {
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
pub(super) fn trace_sentence(scans: &[GainScan]) -> Option<Block> {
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
