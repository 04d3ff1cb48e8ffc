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
        let buf = RefCell::new((Vec::new(), vec![0.0; N]));
        let f = |t: f64, x: &SVector<f64, N>| {
            let mut b = buf.borrow_mut();
            let (regs, o) = &mut *b;
            cl.eval_f64(x.as_slice(), t, p, regs, o);
            SVector::<f64, N>::from_column_slice(o)
        };
        crate::sim::poincare::period_map(f, 0.0, period, SVector::<f64, N>::from_column_slice(x0), &opts)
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
    let (opts, count) = growth_options(cfg, rel_tol);
    let zero_box = vec![0.0; w.len()];
    let starts = growth::sphere_starts(w, &zero_box, count, &mut Rng::new(cfg.seed, GROWTH_STREAM));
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
