//! Claims, evidence and prose of a closed loop `x' = F(x, t; p)` from a model file, written
//! from the typed outcomes of [`crate::analyses::periodic`] (ids and evidence keys of
//! `spec/results-format.md`, "Checks on a model file with the version-2 sections").

use serde_json::{Value, json};

use crate::analyses::homogeneous as hom;
use crate::analyses::periodic::{
    self as an, AveragedOutcome, EquilibriumOutcome, FloquetOutcome, GainFamily, GainRegionOutcome,
    Spectrum, ThresholdOutcome, UNIT_CIRCLE_TOL,
};
use crate::closed_loop::ClosedLoop;
use crate::config::RunConfig;
use crate::lyapunov::linear::{self, DecayBisection};
use crate::results::pretty::num;
use crate::results::{
    Analysis, Block, Claim, Figure, Heatmap, LinePlot, Part, Plot, RegionKind, RegionPlot, Series,
    SeriesStyle, Verdict, para,
};

const SOURCE: &str = "model file";

fn claim(
    id: &str,
    statement: String,
    verdict: Verdict,
    method: String,
    evidence: Value,
    details: Vec<Block>,
) -> Claim {
    Claim {
        id: id.into(),
        source: SOURCE.into(),
        statement,
        verdict,
        method,
        evidence,
        correction: None,
        details,
    }
}

fn inconclusive(id: &str, statement: String, why: &str) -> Claim {
    claim(
        id,
        statement,
        Verdict::Inconclusive,
        why.to_string(),
        json!({ "reason": why }),
        vec![para(why.to_string())],
    )
}

fn at_eq(cl: &ClosedLoop) -> String {
    let xs: Vec<String> = cl.x_eq.iter().map(|v| num(*v)).collect();
    format!("x_e = ({})", xs.join(", "))
}

/// Every claim, analysis and figure of a closed loop.
///
/// # Errors
/// Internal errors of the SDP layer.
pub fn closed_loop_part(cl: &ClosedLoop, cfg: &RunConfig) -> crate::Result<Part> {
    let mut part = Part::default();
    let eq = an::equilibrium(cl);
    part.claims.push(equilibrium_claim(cl, &eq));
    let p = cl.nominal.clone();
    let blocked = (!eq.holds).then_some("x_e is not an equilibrium of the closed loop at every time (closed-loop.equilibrium fails), so its stability is not defined");
    if !cl.time_varying() {
        let st = "The Jacobian of the closed loop at the equilibrium is Hurwitz.".to_string();
        match (blocked, an::linearization(cl, &p)) {
            (Some(why), _) => part.claims.push(inconclusive("linearization.stable", st, why)),
            (None, Err(why)) => part.claims.push(inconclusive(
                "linearization.stable",
                st,
                &format!("the closed-loop field is not differentiable at x_e: {why}; no linearization exists"),
            )),
            (None, Ok(s)) => {
                part.claims.push(spectrum_claim("linearization.stable", st, &s, cl, "the Jacobian dF/dx at x_e (symbolic derivative of the closed-loop field)"));
                if s.hurwitz {
                    part.claims.push(lyapunov_claim(&s, "the linearization")?);
                }
            }
        }
    }
    if cl.period.is_some() && cl.small.is_some() && cl.time_varying() {
        let st = "The time average of the closed-loop field over one period has a Hurwitz linearization at the equilibrium.".to_string();
        match (blocked, an::averaged(cl, &p)) {
            (Some(why), _) => part.claims.push(inconclusive("averaged.hurwitz", st, why)),
            (None, Err(why)) => part.claims.push(inconclusive("averaged.hurwitz", st, &why)),
            (None, Ok(a)) => {
                part.claims.push(averaged_claim(st, &a, cl));
                if a.spectrum.hurwitz {
                    part.claims
                        .push(lyapunov_claim(&a.spectrum, "the averaged linearization")?);
                }
            }
        }
    }
    if cl.period.is_some() {
        let h = an::homogeneity(cl, &p, cfg.seed);
        part.claims.push(homogeneous_claim(cl, &h));
        part.claims.push(match blocked {
            Some(why) => inconclusive("periodic.stable", stable_statement(cl), why),
            None => stable_claim(cl, &p, &h, cfg),
        });
        if blocked.is_none()
            && let Ok(f) = an::floquet_at(cl, &p)
        {
            part.figures.push(multiplier_figure(cl, &f));
        }
        if blocked.is_none()
            && let Some(t) = an::threshold(cl, cfg)
        {
            part.analyses.push(threshold_analysis(&t));
            part.figures.push(threshold_figure(cl, &t));
        }
    }
    if !cl.gains.is_empty() && blocked.is_none() {
        let family = if !cl.time_varying() {
            GainFamily::TimeInvariant
        } else if cl.small.is_some() {
            GainFamily::Averaged
        } else {
            GainFamily::Periodic
        };
        if let Some(g) = an::gain_region(cl, family, cfg)? {
            part.analyses.push(gain_analysis(&g));
            part.figures.extend(gain_figures(cl, &g));
        }
    }
    if !cl.initial.is_empty() {
        part.figures.push(simulation_figure(cl, &p));
    }
    Ok(part)
}

fn equilibrium_claim(cl: &ClosedLoop, eq: &EquilibriumOutcome) -> Claim {
    let verdict = if eq.holds {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let when = if eq.times > 1 {
        format!(
            "at {} times equally spaced over {}",
            eq.times,
            if cl.period.is_some() {
                "one period"
            } else {
                "[0, 10)"
            }
        )
    } else {
        "(the loop does not depend on time)".to_string()
    };
    let text = format!(
        "|F(x_e, t)| is at most {} {when}; the largest residual relative to the largest intermediate value of its evaluation is {} (tolerance {:.0e}){}.",
        num(eq.max_residual),
        num(eq.max_relative),
        an::EQUILIBRIUM_REL_TOL,
        if eq.holds {
            String::new()
        } else {
            format!(", worst at t = {}", num(eq.worst_time))
        }
    );
    claim(
        "closed-loop.equilibrium",
        format!("{} is an equilibrium of the closed loop at every time.", at_eq(cl)),
        verdict,
        "F(x_e, t) evaluated from the compiled closed-loop field at sampled times; a component passes if |F_i| <= 1e-9 times the largest intermediate value of its evaluation (the rounding scale)".into(),
        json!({
            "max_residual": eq.max_residual,
            "max_relative_residual": eq.max_relative,
            "times": eq.times,
            "worst_time": eq.worst_time,
            "tolerance": an::EQUILIBRIUM_REL_TOL,
        }),
        vec![para(text)],
    )
}

fn spectrum_text(s: &Spectrum) -> String {
    let ev: Vec<String> = s.eigenvalues.iter().map(|z| complex(*z)).collect();
    format!(
        "Eigenvalues: {}; spectral abscissa {}. The Routh-Hurwitz test, in exact rational arithmetic on the matrix as computed, says {}.",
        ev.join(", "),
        num(s.spectral_abscissa),
        if s.hurwitz { "Hurwitz" } else { "not Hurwitz" }
    )
}

fn spectrum_claim(
    id: &str,
    statement: String,
    s: &Spectrum,
    _cl: &ClosedLoop,
    what: &str,
) -> Claim {
    let verdict = if s.hurwitz {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    claim(
        id,
        statement,
        verdict,
        format!("{what}; exact Routh-Hurwitz test on it, eigenvalues for the evidence"),
        json!({
            "A": s.a,
            "eigenvalues": s.eigenvalues,
            "spectral_abscissa": s.spectral_abscissa,
            "routh_hurwitz": s.hurwitz,
        }),
        vec![para(spectrum_text(s))],
    )
}

/// Relative distance of the spectral abscissa of a computed average from 0 below which its sign
/// is not trusted: the average and its AD Jacobian carry errors of order 1e-9 of the entries and
/// more (a double zero eigenvalue moves by the square root of a perturbation).
const CRITICAL_REL: f64 = 1e-6;

fn averaged_claim(statement: String, a: &AveragedOutcome, cl: &ClosedLoop) -> Claim {
    let mut c = spectrum_claim(
        "averaged.hurwitz",
        statement,
        &a.spectrum,
        cl,
        &format!(
            "A_avg: {}, trapezoidal rule with {} nodes per period (spectrally exact for smooth periodic integrands; change with {} nodes: {:.1e})",
            a.how,
            a.nodes,
            2 * a.nodes,
            a.quadrature_change
        ),
    );
    // The average is computed (quadrature, and AD through the field): an eigenvalue within
    // rounding of the imaginary axis cannot be placed on either side of it.
    let scale = a
        .spectrum
        .a
        .iter()
        .flatten()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if c.verdict == Verdict::Fails && a.spectrum.spectral_abscissa.abs() <= CRITICAL_REL * scale {
        c.verdict = Verdict::Inconclusive;
        c.method = format!(
            "{}; the spectral abscissa {:.1e} is within {CRITICAL_REL:.0e} of the largest entry of the computed average: an eigenvalue lies on the imaginary axis to within the accuracy of the computation (a critical case the average cannot decide)",
            c.method, a.spectrum.spectral_abscissa
        );
    }
    if let Value::Object(m) = &mut c.evidence {
        m.insert("A_avg".into(), json!(a.spectrum.a));
        m.insert("nodes".into(), json!(a.nodes));
        m.insert("quadrature_change".into(), json!(a.quadrature_change));
    }
    c
}

fn lyapunov_claim(s: &Spectrum, what: &str) -> crate::Result<Claim> {
    let a = nalgebra::DMatrix::from_fn(s.a.len(), s.a.len(), |i, j| s.a[i][j]);
    let st = format!("A quadratic Lyapunov function certifies {what}.");
    let method = "SDP (Clarabel) for P, rounded to dyadic rationals and validated exactly: P > 0 and -(A^T P + P A + 2 decay P) > 0 by rational LDL^T; decay bisected".to_string();
    Ok(match linear::best_decay(&a)? {
        Some(DecayBisection {
            best, failed_above, ..
        }) => claim(
            "lyapunov.quadratic",
            st,
            Verdict::Holds,
            method,
            json!({
                "P": (0..best.p.nrows()).map(|i| best.p.row(i).iter().copied().collect::<Vec<_>>()).collect::<Vec<_>>(),
                "decay": best.decay,
                "decay_failed_above": failed_above,
                "min_pivot_P": best.min_pivot_p,
                "min_pivot_lyapunov": best.min_pivot_lyap,
            }),
            vec![para(format!(
                "V = x^T P x with the validated rational P decays at rate 2*{} along {what} (no certificate found at {}).",
                num(best.decay),
                num(failed_above)
            ))],
        ),
        None => inconclusive(
            "lyapunov.quadratic",
            st,
            "the SDP answer did not validate exactly, so there is no certificate; a solver with more precision would decide",
        ),
    })
}

fn stable_statement(cl: &ClosedLoop) -> String {
    format!(
        "{} is asymptotically stable for the periodic closed loop at the parameters of the file.",
        at_eq(cl)
    )
}

fn linear_field(cl: &ClosedLoop) -> bool {
    let n = cl.n();
    cl.jacobian_exprs()
        .iter()
        .all(|e| (0..n).all(|i| !e.depends_on(i)))
}

fn stable_claim(cl: &ClosedLoop, p: &[f64], h: &an::HomogeneityOutcome, cfg: &RunConfig) -> Claim {
    let st = stable_statement(cl);
    match an::floquet_at(cl, p) {
        Err(why) => match hom::degree_zero_weights(h) {
            None => inconclusive(
                "periodic.stable",
                st,
                &format!(
                    "no Floquet multipliers: {why}; and the field is not homogeneous of degree 0 for a dilation (periodic.homogeneous), so the homogeneous Poincare map does not decide either"
                ),
            ),
            Some(w) => match hom::growth_at(cl, p, w, cfg, 0.0) {
                Err(e) => inconclusive(
                    "periodic.stable",
                    st,
                    &format!(
                        "no Floquet multipliers: {why}; the homogeneous growth iteration failed: {e}"
                    ),
                ),
                Ok(g) => growth_claim(cl, st, &why, &g),
            },
        },
        Ok(f) => floquet_claim(st, &f, linear_field(cl)),
    }
}

/// `periodic.stable` from the growth rate of the homogeneous period map: a negative converged
/// rate with every weight positive shows exponential decay from every small start; a positive
/// one a trajectory that grows from arbitrarily small starts (by the dilation); anything else,
/// or components of weight 0 (not covered by the dilation argument), is inconclusive.
fn growth_claim(
    cl: &ClosedLoop,
    st: String,
    why_not_floquet: &str,
    g: &hom::HomogeneousGrowth,
) -> Claim {
    let zero: Vec<&str> = g
        .weights
        .iter()
        .zip(&cl.states)
        .filter(|(w, _)| **w <= 0.0)
        .map(|(_, s)| s.as_str())
        .collect();
    let r = g.rate_per_period;
    let decided = g.converged && r.abs() > g.spread.max(hom::GROWTH_TOL);
    let (verdict, why) = if !decided {
        (
            Verdict::Inconclusive,
            format!(
                "the growth rate {} per period is not separated from 0 by its spread over the starts {} (or the iteration did not converge)",
                num(r),
                num(g.spread)
            ),
        )
    } else if r > 0.0 {
        (
            Verdict::Fails,
            format!(
                "the homogeneous period map grows at {} per period on the components of positive weight: by the dilation, trajectories from arbitrarily small starts grow, so x_e is not asymptotically stable",
                num(r)
            ),
        )
    } else if zero.is_empty() {
        (
            Verdict::Holds,
            format!(
                "the homogeneous period map contracts at {} per period ({} per unit time) from every sampled start: by the dilation the same holds at every scale, so x_e is locally exponentially stable in the homogeneous norm",
                num(r),
                num(g.rate_per_time)
            ),
        )
    } else {
        (
            Verdict::Inconclusive,
            format!(
                "the components of positive weight contract at {} per period, but {} have weight 0, which the dilation argument does not cover",
                num(r),
                zero.join(", ")
            ),
        )
    };
    let fin = |v: f64| if v.is_finite() { json!(v) } else { Value::Null };
    claim(
        "periodic.stable",
        st,
        verdict,
        format!(
            "no Floquet multipliers ({why_not_floquet}); instead the asymptotic growth rate of the homogeneous period map (weights {:?}, degree 0): renormalised iteration from {} random starts on the unit sphere of the homogeneous norm, DOP853 rtol 1e-10, up to {} periods, converged when the running estimates agree to {:.0e} per period",
            g.weights,
            g.starts,
            g.periods,
            hom::GROWTH_TOL
        ),
        json!({
            "weights": g.weights,
            "growth_rate_per_period": fin(r),
            "growth_rate_per_time": fin(g.rate_per_time),
            "spread": fin(g.spread),
            "periods": g.periods,
            "starts": g.starts,
            "converged": g.converged,
            "spectral_radius": Value::Null,
        }),
        vec![para(format!("So {why}."))],
    )
}

fn floquet_claim(st: String, f: &FloquetOutcome, linear: bool) -> Claim {
    let l = f.log_spectral_radius;
    let converged = f.converged();
    let (verdict, why) = if !converged {
        (
            Verdict::Inconclusive,
            format!(
                "the periodic QR iteration did not converge (off-block {:.1e}, Liouville defect {:.1e}, both must be <= {:.0e}; multipliers of nearly equal size converge slowly), so the multipliers are not established: more sweeps or a direct eigen-decomposition of the monodromy would decide it",
                f.off_block,
                f.liouville_defect,
                an::FLOQUET_CONVERGED_TOL
            ),
        )
    } else if l < -UNIT_CIRCLE_TOL {
        (Verdict::Holds, "every Floquet multiplier lies strictly inside the unit circle: the linearization is exponentially stable, hence x_e is locally exponentially stable".to_string())
    } else if l > UNIT_CIRCLE_TOL {
        (Verdict::Fails, "a Floquet multiplier lies outside the unit circle: the linearization has a growing solution, and x_e is unstable (Lyapunov's first method for periodic systems)".to_string())
    } else if linear {
        (Verdict::Fails, "the largest multiplier lies on the unit circle and the loop is linear: its solutions do not tend to zero, so x_e is stable at best, not asymptotically stable".to_string())
    } else {
        (Verdict::Inconclusive, "the largest multiplier lies on the unit circle (critical case): the linearization decides nothing about the nonlinear loop".to_string())
    };
    let mults: Vec<String> = f.multipliers.iter().map(|z| complex(*z)).collect();
    claim(
        "periodic.stable",
        st,
        verdict,
        format!(
            "Floquet multipliers of x' = dF/dx(x_e, t) x over the period {} (periodic QR of 32 short-interval transition matrices, Dop853 rtol 1e-12; |log|mu|| <= {UNIT_CIRCLE_TOL:.0e} counts as on the unit circle)",
            num(f.period)
        ),
        json!({
            "spectral_radius": f.spectral_radius,
            "log_spectral_radius": f.log_spectral_radius,
            "floquet_multipliers": f.multipliers,
            "log_multipliers": f.log_multipliers,
            "liouville_defect": f.liouville_defect,
            "off_block": f.off_block,
            "converged": converged,
            "period": f.period,
        }),
        vec![para(format!(
            "Multipliers: {}; spectral radius {} (log {}); Liouville check |sum log|mu| - int tr A| = {:.1e}. So {why}.",
            mults.join(", "),
            num(f.spectral_radius),
            num(l),
            f.liouville_defect
        ))],
    )
}

/// What the rate of a threshold sweep is: a Floquet radius, or the growth of the homogeneous
/// period map where the loop is not differentiable at x_e.
fn rate_name(t: &ThresholdOutcome) -> &'static str {
    if t.cells.iter().any(|c| c.homogeneous) {
        "growth rate of the homogeneous period map"
    } else {
        "log spectral radius of the monodromy"
    }
}

/// A complex number `[re, im]` as `a + bi`.
fn complex(z: [f64; 2]) -> String {
    format!(
        "{} {} {}i",
        num(z[0]),
        if z[1] < 0.0 { "-" } else { "+" },
        num(z[1].abs())
    )
}

fn threshold_analysis(t: &ThresholdOutcome) -> Analysis {
    let complete = an::threshold_complete(t);
    let summary = match (t.eps0_estimate, complete) {
        (Some(e), _) => format!(
            "The asymptotic growth rate ({}) crosses zero at {} = {} (bracket [{}, {}]): stability is lost there.",
            rate_name(t),
            t.small,
            num(e),
            num(t.bracket.map_or(e, |b| b[0])),
            num(t.bracket.map_or(e, |b| b[1]))
        ),
        (None, true) => format!(
            "The loop is asymptotically stable at every {} of the grid over [{}, {}]: no threshold in range.",
            t.small,
            num(t.range[0]),
            num(t.range[1])
        ),
        (None, false) => {
            let why = t
                .cells
                .iter()
                .find_map(|c| c.error.clone())
                .unwrap_or_default();
            format!("No threshold could be computed: {why}.")
        }
    };
    let curve: Vec<Value> = t
        .grid
        .iter()
        .zip(&t.cells)
        .map(|(x, c)| json!([x, c.log_radius]))
        .collect();
    Analysis {
        id: "periodic.threshold".into(),
        summary: summary.clone(),
        evidence: json!({
            "small": t.small,
            "range": t.range,
            "eps0_estimate": t.eps0_estimate,
            "bracket": t.bracket,
            "lower_bound": t.lower_bound,
            "lower_bound_detail": t.lower_bound_detail,
            "method": t.method,
            "growth_rate_curve": curve,
        }),
        details: vec![
            para(summary),
            para(format!("Method: {}.", t.method)),
            para(lower_bound_text(t)),
        ],
    }
}

/// The finite-horizon lower bound in words, from its computed detail.
fn lower_bound_text(t: &ThresholdOutcome) -> String {
    let Some(d) = &t.lower_bound_detail else {
        return "No finite-horizon lower bound: the Floquet radius decides the threshold.".into();
    };
    match d.bound {
        Some(b) => format!(
            "Finite-horizon lower bound: {} = {} (bracket [{}, {}]), the largest value found by bisection at which the worst ratio |P^N z| / |z| over {} Halton points of the unit sphere (components of weight 0 uniform in [-b, b], b = {} from one period of the loop) is below 1, N periods covering {} time units. Sampled and bisected: an estimate of the bound.",
            t.small,
            num(b),
            num(d.bracket.map_or(b, |r| r[0])),
            num(d.bracket.map_or(b, |r| r[1])),
            d.points,
            d.zero_box
                .iter()
                .map(|v| num(*v))
                .collect::<Vec<_>>()
                .join(", "),
            num(d.horizon)
        ),
        None => format!(
            "No finite-horizon lower bound: {}.",
            d.reason.as_deref().unwrap_or("not computed")
        ),
    }
}

fn gain_analysis(g: &GainRegionOutcome) -> Analysis {
    let summary = if g.certified {
        format!(
            "{} certified box(es) cover {:.1}% of the gain box; {:.1}% of the grid points are stable (exact Routh-Hurwitz).",
            g.boxes.len(),
            100.0 * g.certified_fraction,
            100.0 * g.stable_fraction
        )
    } else if g.family == GainFamily::Periodic {
        format!(
            "Estimate (not certified): {:.1}% of the grid points have all Floquet multipliers inside the unit circle.",
            100.0 * g.stable_fraction
        )
    } else {
        format!(
            "No box is certified (see method); {:.1}% of the grid points are stable (exact Routh-Hurwitz).",
            100.0 * g.stable_fraction
        )
    };
    Analysis {
        id: "gain-region".into(),
        summary: summary.clone(),
        evidence: json!({
            "gains": g.names,
            "low": g.low,
            "high": g.high,
            "family": g.family,
            "boxes": g.boxes,
            "certified_fraction": g.certified_fraction,
            "method": g.method,
            "stable_fraction": g.stable_fraction,
            "grid_axes": g.axes,
            "grid_stable": g.cells.iter().map(|c| c.stable).collect::<Vec<_>>(),
            "estimate": !g.certified,
        }),
        details: vec![para(summary), para(format!("Method: {}.", g.method))],
    }
}

fn homogeneous_claim(cl: &ClosedLoop, h: &an::HomogeneityOutcome) -> Claim {
    let ok = h.max_residual <= an::HOMOGENEITY_TOL;
    let verdict = match (ok, h.searched) {
        (true, _) => Verdict::Holds,
        (false, false) => Verdict::Fails,
        (false, true) => Verdict::Inconclusive,
    };
    let w = h
        .weights
        .as_ref()
        .map(|w| w.iter().map(|v| num(*v)).collect::<Vec<_>>().join(", "));
    let text = match (ok, h.searched) {
        (true, s) => format!(
            "F(x_e + L(x - x_e), t) = lambda^d L F(x, t) with L = diag(lambda^r), r = ({}){}, degree d = {}, at {} sampled states and times for lambda = 1/2 and 2: largest relative residual {:.1e}.",
            w.unwrap_or_default(),
            if s {
                " (found by search over r_i in {0, 1, 2})"
            } else {
                " (as given)"
            },
            num(h.degree.unwrap_or(f64::NAN)),
            h.samples,
            h.max_residual
        ),
        (false, false) => format!(
            "With the given weights ({}) the homogeneity identity fails: relative residual {:.3e} at the median degree of the samples (a homogeneous field gives the same degree at every sample).",
            w.unwrap_or_default(),
            h.max_residual
        ),
        (false, true) => format!(
            "No weights in {{0, 1, 2}}^n make the field homogeneous at the samples (best residual {:.3e}); other weights were not tried.",
            h.max_residual
        ),
    };
    claim(
        "periodic.homogeneous",
        format!(
            "The closed-loop field of {} is homogeneous with respect to a dilation about x_e.",
            cl.name
        ),
        verdict,
        format!(
            "ratios |F_i(dilated x)| / |F_i(x)| at 24 seeded states in x_e + [-1, 1]^n and times over one period give the degree (median); the identity is then checked at every sample, relative tolerance {:.0e}",
            an::HOMOGENEITY_TOL
        ),
        json!({
            "weights": h.weights,
            "degree": h.degree,
            "max_residual": if h.max_residual.is_finite() { json!(h.max_residual) } else { Value::Null },
            "searched": h.searched,
            "samples": h.samples,
        }),
        vec![para(text)],
    )
}

fn slug(cl: &ClosedLoop) -> String {
    cl.name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect()
}

fn simulation_figure(cl: &ClosedLoop, p: &[f64]) -> Figure {
    let n = cl.n();
    let trajs: Vec<an::Trajectory> = cl
        .initial
        .iter()
        .map(|x0| an::simulate(cl, p, x0))
        .collect();
    let panels = (0..n)
        .map(|i| LinePlot {
            title: format!("{}(t)", cl.states[i]),
            x_label: format!("{} (time units of the model)", cl.time),
            y_label: cl.states[i].clone(),
            series: trajs
                .iter()
                .enumerate()
                .map(|(k, tr)| Series {
                    label: format!("initial state {}", k + 1),
                    points: tr.t.iter().zip(&tr.x).map(|(t, x)| (*t, x[i])).collect(),
                    style: SeriesStyle::Line,
                })
                .collect(),
            ..Default::default()
        })
        .collect();
    let failed: Vec<String> = trajs.iter().filter_map(|t| t.error.clone()).collect();
    Figure {
        name: format!("{}-simulations", slug(cl)),
        caption: format!(
            "Closed loop simulated from the initial states of [periodic] over {} {} (DOP853, rtol 1e-9){}.",
            an::SIMULATED_PERIODS,
            if cl.period.is_some() {
                "periods"
            } else {
                "time units"
            },
            if failed.is_empty() {
                String::new()
            } else {
                format!("; integration stopped: {}", failed.join("; "))
            }
        ),
        plot: Plot::Panels(panels),
    }
}

fn multiplier_figure(cl: &ClosedLoop, f: &FloquetOutcome) -> Figure {
    let circle: Vec<(f64, f64)> = (0..=256)
        .map(|k| {
            let a = 2.0 * std::f64::consts::PI * k as f64 / 256.0;
            (a.cos(), a.sin())
        })
        .collect();
    Figure {
        name: format!("{}-floquet", slug(cl)),
        caption: format!(
            "Floquet multipliers of the linearization at x_e over one period (T = {}) against the unit circle; spectral radius {}.",
            num(f.period),
            num(f.spectral_radius)
        ),
        plot: Plot::Lines(LinePlot {
            title: "Floquet multipliers".into(),
            x_label: "Re mu".into(),
            y_label: "Im mu".into(),
            series: vec![
                Series {
                    label: "unit circle".into(),
                    points: circle,
                    style: SeriesStyle::Dashed,
                },
                Series {
                    label: "multipliers".into(),
                    points: f.multipliers.iter().map(|z| (z[0], z[1])).collect(),
                    style: SeriesStyle::Points,
                },
            ],
            equal_aspect: true,
            ..Default::default()
        }),
    }
}

fn threshold_figure(cl: &ClosedLoop, t: &ThresholdOutcome) -> Figure {
    let pts: Vec<(f64, f64)> = t
        .grid
        .iter()
        .zip(&t.cells)
        .filter_map(|(x, c)| c.log_radius.map(|l| (*x, l)))
        .collect();
    let mut vlines = Vec::new();
    if let Some(e) = t.eps0_estimate {
        vlines.push((e, format!("{} = {}", t.small, num(e))));
    }
    if let Some(b) = t.lower_bound {
        vlines.push((b, format!("lower bound {}", num(b))));
    }
    Figure {
        name: format!("{}-threshold", slug(cl)),
        caption: format!(
            "Asymptotic growth rate per period ({}) against {}; stability is lost where it crosses 0.",
            rate_name(t),
            t.small
        ),
        plot: Plot::Lines(LinePlot {
            title: format!("growth rate against {}", t.small),
            x_label: t.small.clone(),
            y_label: "growth rate per period".into(),
            series: vec![
                Series {
                    label: if rate_name(t).starts_with("log") {
                        "log rho(M)"
                    } else {
                        "homogeneous growth rate"
                    }
                    .into(),
                    points: pts,
                    style: SeriesStyle::Line,
                },
                Series {
                    label: "0 (stability boundary)".into(),
                    points: vec![(t.range[0], 0.0), (t.range[1], 0.0)],
                    style: SeriesStyle::Dashed,
                },
            ],
            vlines,
            ..Default::default()
        }),
    }
}

fn axis(g: &GainRegionOutcome, i: usize) -> (Vec<f64>, String) {
    if g.log_axes[i] {
        (
            g.axes[i].iter().map(|v| v.log10()).collect(),
            format!("log10 {}", g.names[i]),
        )
    } else {
        (g.axes[i].clone(), g.names[i].clone())
    }
}

fn gain_figures(cl: &ClosedLoop, g: &GainRegionOutcome) -> Vec<Figure> {
    let value = if g.family == GainFamily::Periodic {
        "log spectral radius"
    } else {
        "spectral abscissa"
    };
    match g.names.len() {
        1 => {
            let (x, xl) = axis(g, 0);
            let pts = x
                .iter()
                .zip(&g.cells)
                .filter_map(|(x, c)| c.value.map(|v| (*x, v)))
                .collect();
            vec![Figure {
                name: format!("{}-gain-region", slug(cl)),
                caption: format!(
                    "{value} of the {} family against {} (stable below 0).",
                    family_word(g),
                    g.names[0]
                ),
                plot: Plot::Lines(LinePlot {
                    title: "gain region".into(),
                    x_label: xl,
                    y_label: value.into(),
                    series: vec![Series {
                        label: value.into(),
                        points: pts,
                        style: SeriesStyle::Line,
                    }],
                    ..Default::default()
                }),
            }]
        }
        2 => {
            let (x, xl) = axis(g, 0);
            let (y, yl) = axis(g, 1);
            let ny = y.len();
            // cells are row-major with the last axis fastest: cell (ix, iy) at ix * ny + iy
            let z: Vec<Vec<f64>> = (0..ny)
                .map(|iy| {
                    (0..x.len())
                        .map(|ix| g.cells[ix * ny + iy].value.unwrap_or(f64::NAN))
                        .collect()
                })
                .collect();
            let mut figs = vec![Figure {
                name: format!("{}-gain-map", slug(cl)),
                caption: format!(
                    "{value} of the {} family on the gain grid; the level 0 is the stability boundary{}.",
                    family_word(g),
                    if g.certified {
                        ""
                    } else {
                        " (an estimate between grid points)"
                    }
                ),
                plot: Plot::Heatmap(Heatmap {
                    title: "gain region".into(),
                    x_label: xl.clone(),
                    y_label: yl.clone(),
                    z_label: value.into(),
                    x,
                    y,
                    z,
                    level: Some(0.0),
                }),
            }];
            if g.certified {
                let tr = |v: f64, i: usize| {
                    if g.log_axes[i] {
                        v.max(f64::MIN_POSITIVE).log10()
                    } else {
                        v
                    }
                };
                let mut boxes = Vec::new();
                for (list, kind) in [
                    (&g.boxes, RegionKind::Certified),
                    (&g.rejected, RegionKind::Rejected),
                    (&g.undecided, RegionKind::Undecided),
                ] {
                    for b in list {
                        let (a, c) = (&g.names[0], &g.names[1]);
                        boxes.push((
                            tr(b.low[a], 0),
                            tr(b.high[a], 0),
                            tr(b.low[c], 1),
                            tr(b.high[c], 1),
                            kind,
                        ));
                    }
                }
                figs.push(Figure {
                    name: format!("{}-gain-boxes", slug(cl)),
                    caption: format!("Certified boxes (one exactly validated quadratic Lyapunov function per box), rejected boxes (every vertex and the centre exactly unstable) and undecided ones; certified fraction {:.1}%.", 100.0 * g.certified_fraction),
                    plot: Plot::Regions(RegionPlot { title: "certified gain boxes".into(), x_label: xl, y_label: yl, boxes, curves: vec![] }),
                });
            }
            figs
        }
        _ => vec![],
    }
}

fn family_word(g: &GainRegionOutcome) -> &'static str {
    match g.family {
        GainFamily::TimeInvariant => "linearized",
        GainFamily::Averaged => "averaged linearized",
        GainFamily::Periodic => "periodic (Floquet)",
    }
}
