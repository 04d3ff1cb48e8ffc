//! The homogeneous Poincare map of a periodic closed loop that is not differentiable at `x_e`
//! (the case Floquet theory does not cover, as for the paper's loop (3)+(5)).
//!
//! When the field is homogeneous of degree 0 for a dilation `delta_lambda` about `x_e` (weights
//! `w`), its period map `P` commutes with the dilation: `P(delta_lambda z) = delta_lambda P(z)`.
//! The asymptotic growth rate of `P`, the mean of `log |P(z)|_w` per period along the
//! renormalised iteration ([`crate::sim::growth`]), then decides local behaviour at every scale
//! at once: a negative rate means trajectories from small starts shrink exponentially on the
//! components of positive weight, a positive one that a trajectory from an arbitrarily small start
//! (dilate the start) grows.

use std::cell::RefCell;

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::analyses::periodic::{HOMOGENEITY_TOL, HomogeneityOutcome};
use crate::closed_loop::{ClosedLoop, MAX_STATES};
use crate::config::RunConfig;
use crate::rng::Rng;
use crate::sim::growth::{self, GrowthOptions};
use crate::sim::poincare::{Dilation, contraction, sphere_points};

/// Agreement of the running estimates that counts as converged, per period: the same as the
/// paper's growth iteration (a rate of 0.01 per period is resolved to 1 %).
pub const GROWTH_TOL: f64 = 1e-4;

/// An unconverged rate still has a settled sign when it is this many times larger than the
/// last disagreement of its running estimates (the estimates move by less than a tenth of the
/// rate between the last two checks).
pub const SIGN_SETTLED: f64 = 10.0;

/// RNG stream of the growth starts (distinct from the other streams of a model run).
const GROWTH_STREAM: u64 = 0x6772_6f77;

/// The growth rate of the homogeneous period map at one parameter point.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct HomogeneousGrowth {
    /// Dilation weights used (one per state).
    pub weights: Vec<f64>,
    /// The largest rate over the starts, per period (`log` of the growth factor).
    pub rate_per_period: f64,
    /// The same per unit of time.
    pub rate_per_time: f64,
    /// Spread of the rates over the starts, per period.
    pub spread: f64,
    pub periods: usize,
    pub starts: usize,
    pub converged: bool,
    /// The largest last disagreement of the running estimates over the starts, per period (the
    /// iteration's own uncertainty; [`GrowthOptions::tol`] bounds it where converged).
    pub gap: f64,
}

impl HomogeneousGrowth {
    /// Whether the sign of the rate is settled: converged, or the rate exceeds
    /// [`SIGN_SETTLED`] times the iteration's remaining uncertainty (the threshold needs the
    /// sign only).
    pub fn sign_settled(&self) -> bool {
        self.rate_per_period.is_finite()
            && (self.converged || self.rate_per_period.abs() > SIGN_SETTLED * self.gap)
    }
}

/// Relative convergence tolerance of the growth rates of a threshold sweep
/// ([`crate::analyses::periodic::threshold`]): a cell's iteration also stops when its running
/// estimates agree to 1 % of the rate (besides [`GROWTH_TOL`] per period). The sweep needs the
/// sign of each rate: agreement to 1 % is ten times stricter than the [`SIGN_SETTLED`] test
/// that already accepts an unconverged cell, while the rates near 0 that place the threshold
/// (`|rate| <= 1e-2`) still converge to [`GROWTH_TOL`], so the bisection takes the same
/// steps. Large rates far from the threshold, whose running estimates keep oscillating by
/// about 1e-3 per period for hundreds of periods, then stop after 64 to 200 periods instead of
/// running to the cap. Their values (the plotted curve) are estimates of that accuracy: on
/// the paper's loop (models/x4-tv-loop.toml) they lie within 0.085 per period, 9.4 % (at the
/// smallest eps, where the run to the 1200-period cap did not converge either), of the values
/// of the full runs, all on the same side of 0 (all below -0.28).
pub const SWEEP_REL_TOL: f64 = 1e-2;

/// Periods and starts: 64 to 1200 periods (600 with `--quick`), 8 starts (4 with `--quick`);
/// convergence to [`GROWTH_TOL`] per period, or also to `rel_tol` of the rate.
pub fn growth_options(cfg: &RunConfig, rel_tol: f64) -> (GrowthOptions, usize) {
    let opts = GrowthOptions {
        min_periods: 64,
        max_periods: cfg.pick(1200, 600),
        tol: GROWTH_TOL,
        rel_tol,
    };
    (opts, cfg.pick(8, 4))
}

/// The random starts on the unit sphere of the weights `w` (components of weight 0 at `x_e`),
/// as many as [`growth_options`] gives, from the run's seed: the growth iteration's and the
/// contraction box's.
fn growth_starts(w: &[f64], cfg: &RunConfig) -> Vec<Vec<f64>> {
    let (_, count) = growth_options(cfg, 0.0);
    let zero_box = vec![0.0; w.len()];
    growth::sphere_starts(w, &zero_box, count, &mut Rng::new(cfg.seed, GROWTH_STREAM))
}

/// One period of the closed loop at parameters `p` from `x0` (DOP853, rtol 1e-10, atol 1e-13).
fn period_map(cl: &ClosedLoop, p: &[f64], period: f64, x0: &[f64]) -> Result<Vec<f64>, String> {
    let opts = crate::sim::Options {
        method: crate::sim::Method::Dop853,
        rtol: 1e-10,
        atol: 1e-13,
        dense: false,
        ..Default::default()
    };
    let n = cl.n();
    crate::with_dim!(n, N => {
        crate::sim::poincare::period_map(cl.field::<N>(p), 0.0, period, SVector::<f64, N>::from_column_slice(x0), &opts)
            .map(|(y, _)| y.as_slice().to_vec())
            .map_err(|e| e.to_string())
    }, _ => Err(format!("{n} states: the integrating analyses handle at most {MAX_STATES}")))
}

/// The asymptotic growth rate of the period map at parameters `p`, in coordinates `z = x - x_e`
/// with dilation weights `w` (components of weight 0 start at `x_e` and are carried along),
/// converged to [`GROWTH_TOL`] (`rel_tol` 0) or also to `rel_tol` of the rate
/// ([`growth_options`]).
///
/// # Errors
/// No period, or an integration or input error of the iteration.
pub fn growth_at(
    cl: &ClosedLoop,
    p: &[f64],
    w: &[f64],
    cfg: &RunConfig,
    rel_tol: f64,
) -> Result<HomogeneousGrowth, String> {
    let period = cl.period_at(p).ok_or("the loop has no period")?;
    if !(period.is_finite() && period > 0.0) {
        return Err(format!("the period is {period} at these parameters"));
    }
    let (opts, _) = growth_options(cfg, rel_tol);
    let starts = growth_starts(w, cfg);
    let xe = &cl.x_eq;
    let map = |z: &[f64]| {
        let x: Vec<f64> = z.iter().zip(xe).map(|(a, b)| a + b).collect();
        period_map(cl, p, period, &x).map(|y| y.iter().zip(xe).map(|(a, b)| a - b).collect())
    };
    let g = growth::growth_rate(map, w, period, &starts, &opts).map_err(|e| e.to_string())?;
    Ok(HomogeneousGrowth {
        weights: w.to_vec(),
        rate_per_period: g.rate_per_period,
        rate_per_time: g.rate_per_time,
        spread: g.spread,
        periods: g.periods,
        starts: starts.len(),
        converged: g.converged,
        gap: g.starts.iter().map(|s| s.gap).fold(0.0, f64::max),
    })
}

/// The dilation weights of a field found homogeneous of degree 0 (the degree for which the
/// period map commutes with the dilation), if any weight is positive.
pub fn degree_zero_weights(h: &HomogeneityOutcome) -> Option<&[f64]> {
    let w = h.weights.as_deref()?;
    let d = h.degree?;
    let degree_zero = d.abs() <= HOMOGENEITY_TOL;
    (h.max_residual <= HOMOGENEITY_TOL && degree_zero && w.iter().any(|&v| v > 0.0)).then_some(w)
}

/// Time covered by the `N` periods of a finite-horizon contraction test (at least
/// [`CONTRACTION_MIN_PERIODS`]): long enough that the transients of the loop's fast parts
/// (tracking errors of rate 1 or more per unit of time decay by `e^{-10}`) are gone and the
/// worst ratio reflects the contraction of the period map itself.
pub const CONTRACTION_HORIZON: f64 = 10.0;
/// Fewest periods of a contraction test.
pub const CONTRACTION_MIN_PERIODS: usize = 4;
/// RNG stream of the Halton shift of the contraction test's sphere points.
const CONTRACTION_STREAM: u64 = 0x636f_6e74;

/// A finite-horizon lower bound of the threshold: the largest `small` in `range` at which
/// `|P^N z|_w < |z|_w` at every point of a Halton sample of the unit sphere of the homogeneous
/// norm, by bisection (it assumes, as any bisection does, that contraction holds below one
/// value and fails above). Components of weight 0 are not scaled by the dilation: they are
/// sampled uniformly in `[-b_i, b_i]` about `x_e`, `b_i` the largest `|x_i - x_e,i|` reached over
/// one period at the nominal parameters from random starts on the sphere (the range that the
/// loop itself drives them over). Sampled, so an estimate of the bound, not a certificate.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ContractionBound {
    pub bound: Option<f64>,
    /// The last bisection bracket (contracting, not contracting).
    pub bracket: Option<[f64; 2]>,
    pub points: usize,
    /// Half-widths of the sampled box of the weight-0 components (0 for the scaled ones).
    pub zero_box: Vec<f64>,
    pub horizon: f64,
    /// The worst ratio `|P^N z|_w / |z|_w` at the values tried, in order.
    pub tried: Vec<[f64; 2]>,
    /// Why there is no bound.
    pub reason: Option<String>,
}

/// The half-widths of the weight-0 components' box ([`ContractionBound`]).
///
/// # Errors
/// No period or an integration failure.
pub fn zero_component_box(cl: &ClosedLoop, w: &[f64], cfg: &RunConfig) -> Result<Vec<f64>, String> {
    let period = cl.period_at(&cl.nominal).ok_or("the loop has no period")?;
    let starts = growth_starts(w, cfg);
    let mut b = vec![0.0f64; w.len()];
    for z in &starts {
        let x0: Vec<f64> = z.iter().zip(&cl.x_eq).map(|(a, e)| a + e).collect();
        let tr = super::periodic::simulate_for(cl, &cl.nominal, &x0, period);
        if let Some(e) = tr.error {
            return Err(e);
        }
        for x in &tr.x {
            for i in (0..w.len()).filter(|&i| w[i] <= 0.0) {
                b[i] = b[i].max((x[i] - cl.x_eq[i]).abs());
            }
        }
    }
    Ok(b)
}

/// A finite-horizon contraction test at one parameter point.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Contraction {
    /// `max |P^N z|_w / |z|_w` over the sphere points.
    pub worst_ratio: f64,
    /// `worst_ratio^(1/N)`.
    pub factor_per_period: f64,
    /// The sphere point (in `z = x - x_e`) attaining it.
    pub worst_point: Vec<f64>,
    pub periods: usize,
}

/// The worst ratio over `N` periods (covering `horizon` time units, at least
/// [`CONTRACTION_MIN_PERIODS`]) at parameters `p`, over `n_pts` Halton points of the unit
/// sphere of the weights `w` (components of weight 0 uniform in `[-zero_box_i, zero_box_i]`),
/// the Halton sequence shifted by the run's seed.
///
/// # Errors
/// No period, too many states, or an integration failure.
pub fn worst_ratio(
    cl: &ClosedLoop,
    p: &[f64],
    w: &[f64],
    zero_box: &[f64],
    n_pts: usize,
    seed: u64,
    horizon: f64,
) -> Result<Contraction, String> {
    let period = cl.period_at(p).ok_or("the loop has no period")?;
    let periods = ((horizon / period).ceil() as usize).max(CONTRACTION_MIN_PERIODS);
    let opts = super::periodic::simulation_options();
    let n = cl.n();
    let mut rng = Rng::new(seed, CONTRACTION_STREAM);
    let shift: Vec<f64> = (0..n).map(|_| rng.uniform()).collect();
    crate::with_dim!(n, N => {
        let dil = Dilation::<N> { weights: std::array::from_fn(|i| w[i]) };
        let zb: [f64; N] = std::array::from_fn(|i| zero_box[i]);
        let xe = SVector::<f64, N>::from_column_slice(&cl.x_eq);
        let pts = sphere_points(&dil, n_pts, &zb, &shift);
        let make = || {
            let mut f = cl.field::<N>(p);
            move |t: f64, z: &SVector<f64, N>| f(t, &(z + xe))
        };
        contraction(make, 0.0, period, periods, &dil, &pts, &opts)
            .map(|r| Contraction {
                worst_ratio: r.worst_ratio,
                factor_per_period: r.factor_per_period,
                worst_point: r.worst_point,
                periods,
            })
            .map_err(|e| e.to_string())
    }, _ => Err(format!("{n} states: the integrating analyses handle at most {MAX_STATES}")))
}

/// See [`ContractionBound`]: parameter `k` (the `small` of the loop) bisected in `range`
/// (12 steps, 6 with `--quick`) on `cfg.pick(96, 16)` sphere points.
pub fn contraction_bound(
    cl: &ClosedLoop,
    k: usize,
    range: (f64, f64),
    w: &[f64],
    cfg: &RunConfig,
) -> ContractionBound {
    let n_pts = cfg.pick(96, 16);
    let mut out = ContractionBound {
        points: n_pts,
        horizon: CONTRACTION_HORIZON,
        ..Default::default()
    };
    let zero_box = match zero_component_box(cl, w, cfg) {
        Ok(b) => b,
        Err(e) => {
            out.reason = Some(e);
            return out;
        }
    };
    let tried = RefCell::new(Vec::new());
    let contracts = |v: f64| -> Result<bool, String> {
        let r = worst_ratio(
            cl,
            &cl.params_with(k, v),
            w,
            &zero_box,
            n_pts,
            cfg.seed,
            CONTRACTION_HORIZON,
        )?
        .worst_ratio;
        tried.borrow_mut().push([v, r]);
        Ok(r < 1.0)
    };
    match crate::averaging::bisect_threshold(range.0, range.1, cfg.pick(12, 6), contracts) {
        Ok(Ok((a, width))) => {
            out.bound = Some(a);
            out.bracket = Some([a, a + width]);
        }
        Ok(Err(e)) | Err(e) => out.reason = Some(e),
    }
    out.zero_box = zero_box;
    out.tried = tried.into_inner();
    out
}
