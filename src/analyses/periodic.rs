//! Analyses of closed loops `x' = F(x, t; p)` ([`ClosedLoop`]): the equilibrium, the
//! linearization of a time-invariant loop, the average of a periodic loop, Floquet
//! multipliers, the stability threshold in `small`, and gain regions. Each returns a typed,
//! serialisable outcome; [`crate::claims::periodic`] turns them into claims and prose.

use std::cell::RefCell;
use std::collections::BTreeMap;

use nalgebra::{DMatrix, SMatrix};
use num_dual::Dual64;
use serde::{Deserialize, Serialize};

use crate::analyses::homogeneous::SWEEP_REL_TOL;
use crate::closed_loop::{ClosedLoop, MAX_STATES};
use crate::config::RunConfig;
use crate::lyapunov::exact;
use crate::lyapunov::gain::{self, MultiAffine};
use crate::results::RegionKind;
use crate::sim::floquet::{FloquetOptions, floquet_joint};

/// Relative tolerance of the closed-loop equilibrium check: that of the model file
/// ([`crate::model_file::EQUILIBRIUM_REL_TOL`], justified there), applied at every sampled time.
pub const EQUILIBRIUM_REL_TOL: f64 = crate::model_file::EQUILIBRIUM_REL_TOL;
/// Sampled times per period for the equilibrium check (time-invariant loops: one).
pub const EQUILIBRIUM_TIMES: usize = 64;
/// Span of the equilibrium check of a time-varying loop without a period.
pub const APERIODIC_SPAN: f64 = 10.0;
/// Probe distance (relative to `max(1, |x_e|)`) of the differentiability test.
pub const JAC_PROBE: f64 = 1e-6;
/// The Jacobian counts as continuous at `x_e` when it moves by at most this (relative to
/// `max(1, |J|)`) over [`JAC_PROBE`]: a C^2 field moves by about `JAC_PROBE |F''|`, a thousand
/// times less; a non-smooth field (homogeneous of degree 1, a kink) by O(1).
pub const JAC_CONT_TOL: f64 = 1e-3;
/// Trapezoidal nodes per period of the average (doubled once to measure the quadrature error;
/// the rule is spectrally exact for smooth periodic integrands).
pub const AVERAGE_NODES: usize = 64;
/// Multipliers with `|log |mu|| <= UNIT_CIRCLE_TOL` count as on the unit circle: the Floquet
/// factors are integrated with rtol 1e-12 over 32 sub-intervals, so computed moduli of exact
/// unit multipliers are within about 1e-10; 1e-7 leaves a thousandfold margin.
pub const UNIT_CIRCLE_TOL: f64 = 1e-7;
/// Bisection steps of the threshold between two grid points (relative width 2^-30).
pub const THRESHOLD_BISECTIONS: usize = 30;
/// Bisection steps of the threshold by the homogeneous growth rate: a bracket of 2^-8 of a grid
/// cell, finer than the growth rate's own resolution near 0 (its tolerance 1e-4 per period).
pub const HOMOGENEOUS_BISECTIONS: usize = 8;
/// Relative residual below which the Jacobian is accepted as multi-affine in the gains (its
/// interpolant from the 2^d vertices reproduces it at every grid point up to rounding).
pub const MULTI_AFFINE_TOL: f64 = 1e-9;

fn pairs(z: &[nalgebra::Complex<f64>]) -> Vec<[f64; 2]> {
    z.iter().map(|c| [c.re, c.im]).collect()
}

fn rows(a: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..a.nrows())
        .map(|i| a.row(i).iter().copied().collect())
        .collect()
}

/// Times at which a property "at every time" is sampled: one period, or [`APERIODIC_SPAN`].
pub fn sample_times(cl: &ClosedLoop, p: &[f64], count: usize) -> Vec<f64> {
    if !cl.time_varying() {
        return vec![0.0];
    }
    let span = cl.period_at(p).unwrap_or(APERIODIC_SPAN);
    (0..count).map(|k| span * k as f64 / count as f64).collect()
}

/// `closed-loop.equilibrium`: the residual of `F(x_e, t)` at sampled times.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct EquilibriumOutcome {
    /// Largest `|F_i(x_e, t)|` over components and times.
    pub max_residual: f64,
    /// The largest ratio `|F_i| / scale_i` (scale: the largest intermediate value).
    pub max_relative: f64,
    pub worst_time: f64,
    pub times: usize,
    pub holds: bool,
}

/// See [`EquilibriumOutcome`].
pub fn equilibrium(cl: &ClosedLoop) -> EquilibriumOutcome {
    let times = sample_times(cl, &cl.nominal, EQUILIBRIUM_TIMES);
    let mut out = EquilibriumOutcome {
        times: times.len(),
        holds: true,
        ..Default::default()
    };
    for &t in &times {
        let mut vars = cl.x_eq.clone();
        vars.push(t);
        vars.extend_from_slice(&cl.nominal);
        let (res, scale) = crate::model_file::expr_residuals(&cl.field, &vars);
        for (r, s) in res.iter().zip(&scale) {
            let ok = r.is_finite() && s.is_finite() && r.abs() <= EQUILIBRIUM_REL_TOL * s;
            let rel = if r.abs() == 0.0 { 0.0 } else { r.abs() / s };
            let rel = if rel.is_finite() { rel } else { f64::MAX };
            if !ok {
                out.holds = false;
            }
            if rel > out.max_relative || !r.is_finite() {
                out.max_relative = rel;
                out.worst_time = t;
            }
            let a = if r.is_finite() { r.abs() } else { f64::MAX };
            out.max_residual = out.max_residual.max(a);
        }
    }
    out
}

/// Whether the field is differentiable at `x_e` (finite Jacobian that is continuous there at
/// the sampled times); `Err` says where it is not.
///
/// # Errors
/// The time and direction at which the Jacobian is not finite or jumps.
pub fn differentiable_at_eq(cl: &ClosedLoop, p: &[f64]) -> Result<(), String> {
    let n = cl.n();
    let scale = cl.x_eq.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
    let d = JAC_PROBE * scale;
    for t in sample_times(cl, p, 8) {
        let j0 = cl.jacobian(&cl.x_eq, t, p);
        if !j0.iter().all(|v| v.is_finite()) {
            return Err(format!("dF/dx is not finite at x_e (t = {t:.4})"));
        }
        let size = j0.amax().max(1.0);
        // the coordinate directions, both signs, and the diagonal
        let mut dirs: Vec<Vec<f64>> = Vec::new();
        for i in 0..n {
            for s in [1.0, -1.0] {
                let mut v = vec![0.0; n];
                v[i] = s;
                dirs.push(v);
            }
        }
        dirs.push(
            (0..n)
                .map(|i| if i % 2 == 0 { 1.0 } else { -0.5 })
                .collect(),
        );
        for v in dirs {
            let x: Vec<f64> = cl.x_eq.iter().zip(&v).map(|(a, b)| a + d * b).collect();
            let j1 = cl.jacobian(&x, t, p);
            let jump = (&j1 - &j0).amax();
            if jump.is_nan() || jump > JAC_CONT_TOL * size {
                return Err(format!(
                    "dF/dx is not continuous at x_e: it changes by {jump:.3e} over a step of {d:.1e} along {v:?} at t = {t:.4}"
                ));
            }
        }
    }
    Ok(())
}

/// The spectrum of a matrix, and the exact Routh-Hurwitz decision on it (the `f64` entries
/// taken as exact rationals).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Spectrum {
    pub a: Vec<Vec<f64>>,
    pub eigenvalues: Vec<[f64; 2]>,
    pub spectral_abscissa: f64,
    /// Routh-Hurwitz, in exact arithmetic.
    pub hurwitz: bool,
}

/// See [`Spectrum`].
pub fn spectrum(a: &DMatrix<f64>) -> Spectrum {
    let ev = a.complex_eigenvalues();
    let abscissa = ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    Spectrum {
        a: rows(a),
        eigenvalues: pairs(ev.as_slice()),
        spectral_abscissa: abscissa,
        hurwitz: exact_hurwitz(a),
    }
}

/// Routh-Hurwitz of the `f64` matrix taken exactly (false for a non-finite entry).
pub fn exact_hurwitz(a: &DMatrix<f64>) -> bool {
    let n = a.nrows();
    let q: Option<Vec<Vec<exact::Q>>> = (0..n)
        .map(|i| (0..n).map(|j| exact::exact(a[(i, j)])).collect())
        .collect();
    q.is_some_and(|q| gain::routh_hurwitz(&q))
}

/// `linearization.stable` of a time-invariant loop: the Jacobian at `x_e`.
///
/// # Errors
/// The field is not differentiable at `x_e`.
pub fn linearization(cl: &ClosedLoop, p: &[f64]) -> Result<Spectrum, String> {
    differentiable_at_eq(cl, p)?;
    Ok(spectrum(&cl.jacobian(&cl.x_eq, 0.0, p)))
}

/// `averaged.hurwitz`: the linearization of the time average of the field at `x_e`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct AveragedOutcome {
    pub spectrum: Spectrum,
    pub nodes: usize,
    /// Largest change of the averaged Jacobian from `nodes` to `2 nodes` trapezoidal nodes.
    pub quadrature_change: f64,
    /// How the Jacobian of the average was obtained.
    pub how: String,
}

/// The Jacobian of the averaged field `(1/T) sum_k F(x, t_k)` at `x`, by forward AD through
/// the tape (exact derivatives of the quadrature).
fn averaged_jacobian(
    cl: &ClosedLoop,
    x: &[f64],
    p: &[f64],
    period: f64,
    nodes: usize,
) -> DMatrix<f64> {
    let n = cl.n();
    let mut a = DMatrix::zeros(n, n);
    let pd: Vec<Dual64> = p.iter().map(|&v| Dual64::from(v)).collect();
    for j in 0..n {
        let xd: Vec<Dual64> = (0..n)
            .map(|i| Dual64::new(x[i], if i == j { 1.0 } else { 0.0 }))
            .collect();
        for k in 0..nodes {
            let t = Dual64::from(period * k as f64 / nodes as f64);
            let f = cl.eval(&xd, t, &pd);
            for i in 0..n {
                a[(i, j)] += f[i].eps / nodes as f64;
            }
        }
    }
    a
}

/// See [`AveragedOutcome`]. Where `F` is differentiable at `x_e` the Jacobian of the average
/// is the average of the Jacobian; where it is not (a homogeneous field with `1/|x|` terms),
/// the average may still be: it is evaluated at `2n` points at distance `h` around `x_e` for
/// two `h`, and accepted only if all agree.
///
/// # Errors
/// No period, or the averaged field is not differentiable at `x_e` either.
pub fn averaged(cl: &ClosedLoop, p: &[f64]) -> Result<AveragedOutcome, String> {
    let period = cl.period_at(p).ok_or("the loop has no period")?;
    let nodes = AVERAGE_NODES;
    let (a, a2, how) = if differentiable_at_eq(cl, p).is_ok() {
        (
            averaged_jacobian(cl, &cl.x_eq, p, period, nodes),
            averaged_jacobian(cl, &cl.x_eq, p, period, 2 * nodes),
            "the average over one period of dF/dx at x_e (forward AD through the compiled field)"
                .to_string(),
        )
    } else {
        let n = cl.n();
        let scale = cl.x_eq.iter().fold(1.0_f64, |m, x| m.max(x.abs()));
        let mut mats = Vec::new();
        for h in [1e-3 * scale, 1e-5 * scale] {
            for i in 0..n {
                for s in [1.0, -1.0] {
                    let mut x = cl.x_eq.clone();
                    x[i] += s * h;
                    mats.push(averaged_jacobian(cl, &x, p, period, nodes));
                }
            }
        }
        let a = mats[0].clone();
        let spread = mats.iter().map(|m| (m - &a).amax()).fold(0.0, f64::max);
        if spread.is_nan() || spread > JAC_CONT_TOL * a.amax().max(1.0) {
            return Err(format!(
                "F is not differentiable at x_e and neither is its average: the Jacobian of the average varies by {spread:.3e} around x_e"
            ));
        }
        let mut x = cl.x_eq.clone();
        x[0] += 1e-3 * scale;
        (
            a,
            averaged_jacobian(cl, &x, p, period, 2 * nodes),
            format!(
                "F is not differentiable at x_e; the Jacobian of its average (forward AD through the compiled field) is the same at {} points at distances 1e-3 and 1e-5 around x_e (spread {spread:.2e})",
                mats.len()
            ),
        )
    };
    Ok(AveragedOutcome {
        quadrature_change: (&a2 - &a).amax(),
        spectrum: spectrum(&a),
        nodes,
        how,
    })
}

/// Floquet multipliers of the linearization at `x_e` over one period.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FloquetOutcome {
    pub period: f64,
    pub multipliers: Vec<[f64; 2]>,
    /// `(log |mu|, arg mu)`, decreasing modulus.
    pub log_multipliers: Vec<[f64; 2]>,
    pub spectral_radius: f64,
    pub log_spectral_radius: f64,
    /// `|sum log |mu| - int tr A|` (Liouville).
    pub liouville_defect: f64,
    pub off_block: f64,
}

/// The periodic QR counts as converged when the transformation `C = Q_0^T Q_m` is block diagonal
/// to this (entries of an orthogonal matrix, at most 1) and the multipliers satisfy Liouville's
/// identity `sum log|mu| = int_0^T tr A` to this (log units). The iteration runs until the
/// block part is below `sim::floquet::SWEEP_CONVERGED` (1e-13), and the integration is at rtol
/// 1e-12, so a converged result leaves both near 1e-12; an unconverged block part of size `d`
/// moves the multipliers by about `d`, so 1e-9 keeps them well inside the unit-circle tolerance
/// (1e-7) and the tests' 1e-8.
pub const FLOQUET_CONVERGED_TOL: f64 = 1e-9;

impl FloquetOutcome {
    /// Did the periodic QR converge ([`FLOQUET_CONVERGED_TOL`])? A NaN defect (no check) is not.
    pub fn converged(&self) -> bool {
        self.off_block <= FLOQUET_CONVERGED_TOL && self.liouville_defect <= FLOQUET_CONVERGED_TOL
    }
}

/// Floquet multipliers of `x' = dF/dx(x_e, t) x` (robust monodromy of [`crate::sim::floquet`]).
///
/// # Errors
/// No period, not differentiable at `x_e`, too many states, or the integration failed.
pub fn floquet_at(cl: &ClosedLoop, p: &[f64]) -> Result<FloquetOutcome, String> {
    let period = cl.period_at(p).ok_or("the loop has no period")?;
    if !(period.is_finite() && period > 0.0) {
        return Err(format!("the period is {period} at these parameters"));
    }
    differentiable_at_eq(cl, p)?;
    let opts = FloquetOptions::default();
    let n = cl.n();
    let report = crate::with_dim!(n, N => {
        let buf = RefCell::new((Vec::new(), vec![0.0; N * N]));
        let a = |t: f64| {
            let mut b = buf.borrow_mut();
            let (regs, out) = &mut *b;
            cl.jacobian_f64(&cl.x_eq, t, p, regs, out);
            SMatrix::<f64, N, N>::from_row_slice(out)
        };
        const NN: usize = N * N;
        floquet_joint::<N, NN>(&a, 0.0, period, &opts).map_err(|e| e.to_string())?
    }, _ => return Err(format!("{n} states: the integrating analyses handle at most {MAX_STATES}")));
    let lm: Vec<[f64; 2]> = report
        .log_multipliers
        .iter()
        .map(|&(l, a)| [l, a])
        .collect();
    Ok(FloquetOutcome {
        period,
        multipliers: pairs(&report.multipliers()),
        log_spectral_radius: lm.first().map_or(f64::NEG_INFINITY, |m| m[0]),
        spectral_radius: report.spectral_radius(),
        log_multipliers: lm,
        liouville_defect: report.liouville_defect.unwrap_or(f64::NAN),
        off_block: report.off_block,
    })
}

/// One cell of the threshold sweep.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct RateCell {
    /// `log` of the spectral radius of the monodromy (the asymptotic growth rate per period),
    /// or, where the loop is not differentiable at `x_e`, the converged growth rate of its
    /// homogeneous period map.
    pub log_radius: Option<f64>,
    pub error: Option<String>,
    /// The rate is that of the homogeneous period map ([`super::homogeneous`]).
    #[serde(default)]
    pub homogeneous: bool,
}

/// `periodic.threshold`: where the asymptotic growth rate crosses zero in `small`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ThresholdOutcome {
    pub small: String,
    pub range: [f64; 2],
    pub grid: Vec<f64>,
    pub cells: Vec<RateCell>,
    /// The smallest `small` in `range` where asymptotic stability is lost (bisected between
    /// grid points), `None` if stable on the whole grid.
    pub eps0_estimate: Option<f64>,
    /// The final bisection bracket.
    pub bracket: Option<[f64; 2]>,
    /// The largest `small` below which a finite-horizon argument shows contraction
    /// ([`super::homogeneous::contraction_bound`], for loops analysed by their homogeneous
    /// period map; `None` for Floquet radii, which decide the threshold themselves).
    pub lower_bound: Option<f64>,
    /// How the lower bound was found, with its bracket and sample.
    #[serde(default)]
    pub lower_bound_detail: Option<super::homogeneous::ContractionBound>,
    pub method: String,
}

fn log_space(lo: f64, hi: f64, k: usize) -> Vec<f64> {
    if k < 2 || hi <= lo {
        return vec![lo];
    }
    let log = lo > 0.0 && hi / lo >= 20.0;
    (0..k)
        .map(|i| {
            let s = i as f64 / (k - 1) as f64;
            if log {
                (lo.ln() + s * (hi.ln() - lo.ln())).exp()
            } else {
                lo + s * (hi - lo)
            }
        })
        .collect()
}

fn rate(cl: &ClosedLoop, k: usize, v: f64, hw: Option<&[f64]>, cfg: &RunConfig) -> RateCell {
    let p = cl.params_with(k, v);
    match (floquet_at(cl, &p), hw) {
        (Ok(f), _) if f.converged() => RateCell {
            log_radius: Some(f.log_spectral_radius),
            ..Default::default()
        },
        (Ok(f), _) => RateCell {
            error: Some(format!(
                "the periodic QR did not converge (off-block {:.1e}, Liouville defect {:.1e})",
                f.off_block, f.liouville_defect
            )),
            ..Default::default()
        },
        (Err(e), None) => RateCell {
            error: Some(e),
            ..Default::default()
        },
        (Err(_), Some(w)) => match super::homogeneous::growth_at(cl, &p, w, cfg, SWEEP_REL_TOL) {
            Ok(g) if g.sign_settled() => RateCell {
                log_radius: Some(g.rate_per_period),
                error: None,
                homogeneous: true,
            },
            Ok(g) => RateCell {
                error: Some(format!(
                    "the homogeneous growth iteration did not settle the sign of the rate in {} periods (rate {:.3e}, last disagreement {:.1e} per period)",
                    g.periods, g.rate_per_period, g.gap
                )),
                homogeneous: true,
                ..Default::default()
            },
            Err(e) => RateCell {
                error: Some(e),
                homogeneous: true,
                ..Default::default()
            },
        },
    }
}

/// Stability lost: the growth rate is not below the tolerance of its method (the unit circle's
/// for Floquet radii, the convergence tolerance of the growth iteration otherwise).
fn lost(c: &RateCell) -> Option<bool> {
    let tol = if c.homogeneous {
        super::homogeneous::GROWTH_TOL
    } else {
        UNIT_CIRCLE_TOL
    };
    c.log_radius.map(|l| l >= -tol)
}

/// See [`ThresholdOutcome`] (Floquet spectral radius of the linearization; loops that are not
/// differentiable at `x_e` get cells with an error).
pub fn threshold(cl: &ClosedLoop, cfg: &RunConfig) -> Option<ThresholdOutcome> {
    let k = cl.small?;
    let (lo, hi) = cl.range?;
    let grid = log_space(lo, hi, cfg.pick(41, 13));
    let id = format!("periodic.threshold/{}", cl.params[k]);
    // Where the loop is not differentiable at x_e, the homogeneous period map (if the field is
    // homogeneous of degree 0) gives the rate instead.
    let h = homogeneity(cl, &cl.nominal, cfg.seed);
    let hw = super::homogeneous::degree_zero_weights(&h);
    let cells: Vec<RateCell> =
        crate::sweep::map_cells(cfg, &id, grid.len(), |i| rate(cl, k, grid[i], hw, cfg));
    let mut out = ThresholdOutcome {
        small: cl.params[k].clone(),
        range: [lo, hi],
        method: "spectral radius of the monodromy of the linearization at x_e (Floquet multipliers by periodic QR of 32 short-interval transition matrices, Liouville check), on a grid of `small`; at the first grid point where it is >= 1 (log radius >= -1e-7) the crossing is bisected against the previous grid point".into(),
        ..Default::default()
    };
    let homogeneous = cells.iter().any(|c| c.homogeneous);
    if homogeneous {
        out.method = format!(
            "the loop is not differentiable at x_e, so no Floquet radius: the asymptotic growth rate of its homogeneous period map per period (weights {:?}, degree 0; renormalised iteration, the largest rate over the random starts on the unit sphere of the homogeneous norm, components of weight 0 carried along; converged when the running estimates agree to {:.0e} per period or to {:.0} % of the rate, whichever is larger; a cell counts when the iteration converged or its rate exceeds 10 times the last disagreement of its running estimates), on a grid of `small`; at the first grid point where it is >= -{:.0e} the crossing is bisected ({HOMOGENEOUS_BISECTIONS} steps) against the previous grid point",
            hw.unwrap_or_default(),
            super::homogeneous::GROWTH_TOL,
            100.0 * SWEEP_REL_TOL,
            super::homogeneous::GROWTH_TOL
        );
    }
    let first_lost = cells.iter().position(|c| lost(c) == Some(true));
    let all_known_before =
        first_lost.is_some_and(|i| cells[..i].iter().all(|c| lost(c) == Some(false)));
    match first_lost {
        Some(0) => {
            out.eps0_estimate = Some(grid[0]);
            out.bracket = Some([grid[0], grid[0]]);
        }
        Some(i) if all_known_before => {
            let (mut a, mut b) = (grid[i - 1], grid[i]);
            // a growth iteration costs hundreds of periods, a Floquet radius one
            let steps = if homogeneous {
                HOMOGENEOUS_BISECTIONS
            } else {
                THRESHOLD_BISECTIONS
            };
            for _ in 0..steps {
                let mid = 0.5 * (a + b);
                match lost(&rate(cl, k, mid, hw, cfg)) {
                    Some(true) => b = mid,
                    Some(false) => a = mid,
                    None => break,
                }
            }
            out.eps0_estimate = Some(0.5 * (a + b));
            out.bracket = Some([a, b]);
        }
        _ => {}
    }
    if let (true, Some(w)) = (homogeneous, hw) {
        let b = super::homogeneous::contraction_bound(cl, k, (lo, hi), w, cfg);
        out.lower_bound = b.bound;
        out.lower_bound_detail = Some(b);
    }
    out.grid = grid;
    out.cells = cells;
    Some(out)
}

/// Whether every cell of the sweep was decided (no cell lacks a growth rate).
pub fn threshold_complete(t: &ThresholdOutcome) -> bool {
    t.cells.iter().all(|c| c.log_radius.is_some())
}

/// A certified box of gains.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct GainBox {
    pub low: BTreeMap<String, f64>,
    pub high: BTreeMap<String, f64>,
}

/// One grid cell of a gain region.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct GainCell {
    /// Spectral abscissa (time-invariant or averaged) or log spectral radius (periodic).
    pub value: Option<f64>,
    /// Stable at this point (exact Routh-Hurwitz; for periodic loops an estimate).
    pub stable: Option<bool>,
}

/// Which family a gain region is computed on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum GainFamily {
    /// The linearization of a time-invariant loop.
    #[default]
    TimeInvariant,
    /// The linearization of the averaged loop.
    Averaged,
    /// Floquet radii of a periodic loop (an estimate).
    Periodic,
}

/// `gain-region`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct GainRegionOutcome {
    pub family: GainFamily,
    pub names: Vec<String>,
    pub low: Vec<f64>,
    pub high: Vec<f64>,
    /// Grid axes (log-spaced where `high / low >= 20` and `low > 0`).
    pub axes: Vec<Vec<f64>>,
    /// Whether each axis is log-spaced.
    pub log_axes: Vec<bool>,
    /// Row-major over the axes (last axis fastest).
    pub cells: Vec<GainCell>,
    pub stable_fraction: f64,
    pub boxes: Vec<GainBox>,
    /// Boxes neither certified nor rejected by the subdivision, and rejected boxes.
    pub undecided: Vec<GainBox>,
    pub rejected: Vec<GainBox>,
    pub certified_fraction: f64,
    pub certified: bool,
    pub method: String,
    /// For two gains and a multi-affine family: points of the exact stability boundary
    /// (bisected on Routh-Hurwitz along lines of the gain box).
    #[serde(default)]
    pub boundary: Vec<[f64; 2]>,
}

fn grid_points(axes: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let mut pts = vec![vec![]];
    for ax in axes {
        pts = pts
            .into_iter()
            .flat_map(|p: Vec<f64>| {
                ax.iter().map(move |&v| {
                    let mut q = p.clone();
                    q.push(v);
                    q
                })
            })
            .collect();
    }
    pts
}

/// See [`GainRegionOutcome`]: the exact Routh-Hurwitz grid of the linearization (or of the
/// averaged linearization), plus boxes covered by vertex certificates where the family is
/// multi-affine in the gains; for a periodic loop without averaging, a grid of Floquet radii,
/// an estimate.
///
/// # Errors
/// Certification errors of the SDP layer.
pub fn gain_region(
    cl: &ClosedLoop,
    family: GainFamily,
    cfg: &RunConfig,
) -> crate::Result<Option<GainRegionOutcome>> {
    if cl.gains.is_empty() {
        return Ok(None);
    }
    let d = cl.gains.len();
    let names: Vec<String> = cl.gains.iter().map(|g| g.name.clone()).collect();
    let low: Vec<f64> = cl.gains.iter().map(|g| g.low).collect();
    let high: Vec<f64> = cl.gains.iter().map(|g| g.high).collect();
    let per_axis = match d {
        1 => cfg.pick(65, 17),
        2 => cfg.pick(25, 9),
        _ => cfg.pick(9, 5),
    };
    let axes: Vec<Vec<f64>> = (0..d)
        .map(|i| log_space(low[i], high[i], per_axis))
        .collect();
    let log_axes = (0..d)
        .map(|i| low[i] > 0.0 && high[i] / low[i] >= 20.0)
        .collect();
    let pts = grid_points(&axes);
    let params_at = |k: &[f64]| cl.params_with_gains(k);
    let matrix = |k: &[f64]| -> Option<DMatrix<f64>> {
        let p = params_at(k);
        match family {
            GainFamily::TimeInvariant => linearization(cl, &p).ok().map(|s| to_matrix(&s.a)),
            GainFamily::Averaged => averaged(cl, &p).ok().map(|o| to_matrix(&o.spectrum.a)),
            GainFamily::Periodic => None,
        }
    };
    let id = format!("gain-region/{}", names.join("-"));
    let cells: Vec<GainCell> = crate::sweep::map_cells(cfg, &id, pts.len(), |i| {
        if family == GainFamily::Periodic {
            let r = floquet_at(cl, &params_at(&pts[i]))
                .ok()
                .filter(FloquetOutcome::converged);
            return GainCell {
                value: r.as_ref().map(|f| f.log_spectral_radius),
                stable: r.map(|f| f.log_spectral_radius < -UNIT_CIRCLE_TOL),
            };
        }
        match matrix(&pts[i]) {
            Some(a) => {
                let s = spectrum(&a);
                GainCell {
                    value: Some(s.spectral_abscissa),
                    stable: Some(s.hurwitz),
                }
            }
            None => GainCell::default(),
        }
    });
    let stable_fraction =
        cells.iter().filter(|c| c.stable == Some(true)).count() as f64 / cells.len().max(1) as f64;
    let mut out = GainRegionOutcome {
        family,
        names: names.clone(),
        low: low.clone(),
        high: high.clone(),
        axes,
        log_axes,
        cells,
        stable_fraction,
        ..Default::default()
    };
    if family == GainFamily::Periodic {
        out.method = "estimate: log spectral radius of the Floquet multipliers of the linearization at x_e on a grid of the gains; nothing is certified between grid points".into();
        return Ok(Some(out));
    }
    // Certified boxes where the family is multi-affine in the gains.
    let fam = MultiAffine::interpolate(d, |k| {
        matrix(k).unwrap_or_else(|| DMatrix::from_element(cl.n(), cl.n(), f64::NAN))
    });
    let residual = pts
        .iter()
        .filter_map(|k| matrix(k).map(|a| (fam.eval(k) - &a).amax() / a.amax().max(1.0)))
        .fold(
            0.0_f64,
            |m, r| if r.is_nan() { f64::INFINITY } else { m.max(r) },
        );
    let what = match family {
        GainFamily::TimeInvariant => "the linearization at x_e",
        _ => "the averaged linearization at x_e (computed by the trapezoidal rule)",
    };
    if residual <= MULTI_AFFINE_TOL && fam.a0.iter().all(|v| v.is_finite()) {
        let depth = cfg.pick(5, 3);
        let sub = gain::subdivide(&fam, &low, &high, depth)?;
        push_boxes(&mut out, &names, &sub);
        if d == 2 {
            let lines = cfg.pick(64, 16);
            out.boundary =
                gain::boundary_points(&fam, [low[0], low[1]], [high[0], high[1]], lines, 30)
                    .into_iter()
                    .map(|(a, b)| [a, b])
                    .collect();
        }
        out.method = format!(
            "{what} is multi-affine in the gains (its interpolant from the 2^{d} vertices of the gain box reproduces it at all {} grid points, relative residual {residual:.1e}); a box is certified by one quadratic Lyapunov matrix P validated exactly (rational arithmetic) at every vertex of the box, which covers the whole box because the Lyapunov derivative is multi-affine in the gains; boxes are halved up to {depth} times; the grid is decided exactly by Routh-Hurwitz",
            pts.len()
        );
    } else if family == GainFamily::TimeInvariant {
        let depth = cfg.pick(5, 3);
        let sub = super::interval_gain::interval_boxes(cl, &low, &high, depth)?;
        push_boxes(&mut out, &names, &sub);
        out.method = format!(
            "{what} is not multi-affine in the gains (vertex interpolation residual {residual:.1e}), so gain-vertex certificates would not be sound; instead each box of gains gets an enclosure of every entry of the linearization by interval arithmetic (outward rounding) on its symbolic Jacobian, and is certified by one quadratic Lyapunov matrix P validated exactly (rational arithmetic) at every vertex of that interval matrix (the Lyapunov derivative is affine in each entry); boxes are halved up to {depth} times ({} SDPs); the grid is decided exactly by Routh-Hurwitz",
            sub.sdps
        );
    } else if differentiable_at_eq(cl, &cl.nominal).is_ok() {
        let depth = cfg.pick(5, 3);
        let sub = super::interval_gain::averaged_interval_boxes(cl, &low, &high, depth)?;
        push_boxes(&mut out, &names, &sub);
        out.method = format!(
            "{what} is not multi-affine in the gains (vertex interpolation residual {residual:.1e}), so gain-vertex certificates would not be sound; instead each box of gains gets an enclosure of every entry of the exact average of dF/dx at x_e (not of a quadrature): one period cut into {} slices, on each the symbolic Jacobian evaluated in interval arithmetic (outward rounding) over the slice's times and the box's gains, the slice enclosures summed; the box is certified by one quadratic Lyapunov matrix P validated exactly (rational arithmetic) at every vertex of that interval matrix; boxes are halved up to {depth} times ({} SDPs); the grid is decided exactly by Routh-Hurwitz on the trapezoidal average",
            super::interval_gain::AVERAGE_SLICES,
            sub.sdps
        );
    } else {
        out.method = format!(
            "{what} is not multi-affine in the gains (vertex interpolation residual {residual:.1e}), and the field is not differentiable at x_e, so its Jacobian has no enclosure there and no box is certified; the grid is decided exactly by Routh-Hurwitz at each grid point only"
        );
    }
    Ok(Some(out))
}

/// The boxes of a subdivision, by kind, with the certified fraction.
fn push_boxes(out: &mut GainRegionOutcome, names: &[String], sub: &gain::Subdivision) {
    for b in &sub.boxes {
        let gb = GainBox {
            low: names.iter().cloned().zip(b.lo.iter().copied()).collect(),
            high: names.iter().cloned().zip(b.hi.iter().copied()).collect(),
        };
        match b.kind {
            RegionKind::Certified => out.boxes.push(gb),
            RegionKind::Rejected => out.rejected.push(gb),
            RegionKind::Undecided => out.undecided.push(gb),
        }
    }
    out.certified_fraction = sub.certified_fraction;
    out.certified = true;
}

fn to_matrix(a: &[Vec<f64>]) -> DMatrix<f64> {
    let n = a.len();
    DMatrix::from_fn(n, n, |i, j| a[i][j])
}

/// Relative residual of the homogeneity identity accepted as exact: evaluation rounding of
/// the two sides is a few ulps of the terms, far below this.
pub const HOMOGENEITY_TOL: f64 = 1e-9;
/// Weights tried per state when `weights` is not given.
pub const WEIGHT_CANDIDATES: [f64; 3] = [0.0, 1.0, 2.0];
const HOMOGENEITY_LAMBDAS: [f64; 2] = [0.5, 2.0];

/// `periodic.homogeneous`: `F(x_e + L (x - x_e), t) = lambda^d L F(x, t)` with
/// `L = diag(lambda^w_i)`, at sampled states and times.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct HomogeneityOutcome {
    pub weights: Option<Vec<f64>>,
    pub degree: Option<f64>,
    pub max_residual: f64,
    /// The weights were searched over [`WEIGHT_CANDIDATES`] (not given in the file).
    pub searched: bool,
    pub samples: usize,
}

fn homogeneity_residual(
    cl: &ClosedLoop,
    p: &[f64],
    w: &[f64],
    pts: &[(Vec<f64>, f64)],
) -> (Option<f64>, f64) {
    let n = cl.n();
    let dil = |x: &[f64], l: f64| -> Vec<f64> {
        (0..n)
            .map(|i| cl.x_eq[i] + l.powf(w[i]) * (x[i] - cl.x_eq[i]))
            .collect()
    };
    let mut est = Vec::new();
    let mut vals = Vec::new();
    let mut big = 0.0_f64;
    for (x, t) in pts {
        let fx = cl.eval(x, *t, p);
        for &l in &HOMOGENEITY_LAMBDAS {
            let fl = cl.eval(&dil(x, l), *t, p);
            for i in 0..n {
                big = big.max(fx[i].abs()).max(fl[i].abs());
                if fx[i].abs() > 0.0 && fl[i].abs() > 0.0 {
                    est.push((fl[i].abs() / fx[i].abs()).ln() / l.ln() - w[i]);
                }
            }
            vals.push((fx.clone(), fl, l));
        }
    }
    if est.is_empty() || !big.is_finite() {
        return (None, f64::INFINITY);
    }
    est.sort_by(f64::total_cmp);
    let d = est[est.len() / 2];
    let floor = 1e-12 * big;
    let mut worst = 0.0_f64;
    for (fx, fl, l) in &vals {
        for i in 0..n {
            let want = l.powf(d + w[i]) * fx[i];
            let r = (fl[i] - want).abs() / (want.abs() + floor);
            worst = worst.max(if r.is_finite() { r } else { f64::INFINITY });
        }
    }
    (Some(d), worst)
}

/// See [`HomogeneityOutcome`]; states in `x_e + [-1, 1]^n` and times over one period, from
/// the run's seed.
pub fn homogeneity(cl: &ClosedLoop, p: &[f64], seed: u64) -> HomogeneityOutcome {
    let n = cl.n();
    let mut rng = crate::rng::Rng::new(seed, 0x686f_6d6f);
    let period = cl.period_at(p).unwrap_or(1.0);
    let pts: Vec<(Vec<f64>, f64)> = (0..24)
        .map(|_| {
            let x = (0..n).map(|i| cl.x_eq[i] + rng.range(-1.0, 1.0)).collect();
            (x, rng.range(0.0, period))
        })
        .collect();
    let check = |w: &[f64]| homogeneity_residual(cl, p, w, &pts);
    if let Some(w) = &cl.weights {
        let (d, r) = check(w);
        return HomogeneityOutcome {
            weights: Some(w.clone()),
            degree: d,
            max_residual: r,
            searched: false,
            samples: pts.len(),
        };
    }
    let k = WEIGHT_CANDIDATES.len();
    let mut best = HomogeneityOutcome {
        searched: true,
        samples: pts.len(),
        max_residual: f64::INFINITY,
        ..Default::default()
    };
    for code in 0..k.pow(n as u32) {
        let mut c = code;
        let w: Vec<f64> = (0..n)
            .map(|_| {
                let v = WEIGHT_CANDIDATES[c % k];
                c /= k;
                v
            })
            .collect();
        if w.iter().all(|v| *v == 0.0) {
            continue;
        }
        let (d, r) = check(&w);
        if r < best.max_residual {
            best.weights = Some(w);
            best.degree = d;
            best.max_residual = r;
            if r <= HOMOGENEITY_TOL {
                break;
            }
        }
    }
    best
}

/// Periods simulated from each initial state (time units when the loop has no period).
pub const SIMULATED_PERIODS: f64 = 20.0;

/// A simulated trajectory `(t, x(t))` at the accepted mesh points.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Trajectory {
    pub x0: Vec<f64>,
    pub t: Vec<f64>,
    pub x: Vec<Vec<f64>>,
    pub error: Option<String>,
}

/// Simulate from `x0` over [`SIMULATED_PERIODS`] periods (DOP853, rtol 1e-9, atol 1e-12).
pub fn simulate(cl: &ClosedLoop, p: &[f64], x0: &[f64]) -> Trajectory {
    simulate_for(
        cl,
        p,
        x0,
        SIMULATED_PERIODS * cl.period_at(p).unwrap_or(1.0),
    )
}

/// The integrator of the simulations and contraction tests: DOP853, rtol 1e-9, atol 1e-12
/// (the tolerances of the paper's figures; states of order 1).
pub fn simulation_options() -> crate::sim::Options {
    crate::sim::Options {
        method: crate::sim::Method::Dop853,
        rtol: 1e-9,
        atol: 1e-12,
        dense: false,
        ..Default::default()
    }
}

/// Simulate from `x0` over `[0, t1]` ([`simulation_options`]).
pub fn simulate_for(cl: &ClosedLoop, p: &[f64], x0: &[f64], t1: f64) -> Trajectory {
    let opts = simulation_options();
    let n = cl.n();
    let mut out = Trajectory {
        x0: x0.to_vec(),
        ..Default::default()
    };
    let r: Result<(Vec<f64>, Vec<Vec<f64>>), String> = crate::with_dim!(n, N => {
        let x0v = nalgebra::SVector::<f64, N>::from_column_slice(x0);
        crate::sim::solve(cl.field::<N>(p), 0.0, x0v, t1, &opts)
            .map(|s| (s.t.clone(), s.x.iter().map(|v| v.iter().copied().collect()).collect()))
            .map_err(|e| e.to_string())
    }, _ => Err(format!("{n} states: at most {MAX_STATES}")));
    match r {
        Ok((t, x)) => {
            out.t = t;
            out.x = x;
        }
        Err(e) => out.error = Some(e),
    }
    out
}
