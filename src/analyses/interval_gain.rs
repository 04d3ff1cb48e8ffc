//! The gain region of a time-invariant or averaged loop whose (averaged) linearization is not
//! multi-affine in the gains: boxes certified by interval matrices with vertex certificates
//! ([`crate::lyapunov::interval_gain`]), the enclosure taken by interval arithmetic on the
//! symbolic Jacobian of the loop at `x_e`.
//!
//! For an averaged loop the enclosure is of the exact average, not of a quadrature:
//! `(1/T) int_0^T J(x_e, t; k) dt = int_0^1 J(x_e, T tau; k) d tau`, and on each of
//! [`AVERAGE_SLICES`] slices `[tau_j, tau_(j+1)]` the integrand lies in the interval evaluation of
//! `J` at `t in [T] [tau_j, tau_(j+1)]` (`[T]` the enclosure of the period over the gain box), so
//! the sum of the slice enclosures over `AVERAGE_SLICES` contains the average for every gain of
//! the box (a Riemann-sum enclosure; its width shrinks like `1 / AVERAGE_SLICES`).

use nalgebra::DMatrix;

use crate::closed_loop::ClosedLoop;
use crate::expr::Tape;
use crate::expr::interval::Interval;
use crate::lyapunov::gain::Subdivision;
use crate::lyapunov::interval_gain::{IntervalFamily, subdivide_interval};

/// The linearization at `x_e` of a time-invariant loop, as a function of the gains.
pub struct LoopFamily<'a> {
    pub cl: &'a ClosedLoop,
}

impl IntervalFamily for LoopFamily<'_> {
    fn enclose(&self, lo: &[f64], hi: &[f64]) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
        let cl = self.cl;
        let n = cl.n();
        // layout: states, time, parameters (module docs of crate::closed_loop)
        let vars = interval_vars(cl, Interval::point(0.0), lo, hi);
        bounds(&cl.jacobian_tape().eval::<Interval>(&vars), n)
    }

    fn at(&self, k: &[f64]) -> Option<DMatrix<f64>> {
        let a = self
            .cl
            .jacobian(&self.cl.x_eq, 0.0, &self.cl.params_with_gains(k));
        a.iter().all(|v| v.is_finite()).then_some(a)
    }
}

/// Slices of one period in the enclosure of the average (module docs): the width of a slice's
/// enclosure is about `T / 512` times the largest time derivative of the Jacobian entry, small
/// against the margins of the boxes that can be certified, at 512 interval evaluations of the
/// Jacobian per box.
pub const AVERAGE_SLICES: usize = 512;

/// The entrywise bounds of an `n x n` interval matrix (row-major), `None` where not finite.
fn bounds(e: &[Interval], n: usize) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
    if e.iter().any(|i| !(i.lo.is_finite() && i.hi.is_finite())) {
        return None;
    }
    Some((
        DMatrix::from_fn(n, n, |i, j| e[i * n + j].lo),
        DMatrix::from_fn(n, n, |i, j| e[i * n + j].hi),
    ))
}

/// The variables `(x_e, t, p)` with the gains of `cl` as the intervals `[lo, hi]`.
fn interval_vars(cl: &ClosedLoop, t: Interval, lo: &[f64], hi: &[f64]) -> Vec<Interval> {
    let n = cl.n();
    let mut vars: Vec<Interval> = cl.x_eq.iter().map(|&x| Interval::point(x)).collect();
    vars.push(t);
    vars.extend(cl.nominal.iter().map(|&v| Interval::point(v)));
    for (g, (l, h)) in cl.gains.iter().zip(lo.iter().zip(hi)) {
        vars[n + 1 + g.param] = Interval::new(*l, *h);
    }
    vars
}

/// The Jacobian of the average at `x_e` of a periodic loop, as a function of the gains (module
/// docs).
pub struct AveragedFamily<'a> {
    pub cl: &'a ClosedLoop,
}

impl IntervalFamily for AveragedFamily<'_> {
    fn enclose(&self, lo: &[f64], hi: &[f64]) -> Option<(DMatrix<f64>, DMatrix<f64>)> {
        let cl = self.cl;
        let n = cl.n();
        let period = Tape::compile(std::slice::from_ref(cl.period.as_ref()?));
        let t_box = period.eval::<Interval>(&interval_vars(cl, Interval::point(0.0), lo, hi))[0];
        if !(t_box.lo > 0.0 && t_box.hi.is_finite()) {
            return None;
        }
        let slices = AVERAGE_SLICES as f64;
        let mut sum = vec![Interval::point(0.0); n * n];
        for j in 0..AVERAGE_SLICES {
            let tau = Interval::new(j as f64 / slices, (j + 1) as f64 / slices);
            let vars = interval_vars(cl, t_box * tau, lo, hi);
            for (s, e) in sum
                .iter_mut()
                .zip(cl.jacobian_tape().eval::<Interval>(&vars))
            {
                *s = *s + e;
            }
        }
        let e: Vec<Interval> = sum
            .into_iter()
            .map(|s| s / Interval::point(slices))
            .collect();
        bounds(&e, n)
    }

    fn at(&self, k: &[f64]) -> Option<DMatrix<f64>> {
        let a = super::periodic::averaged(self.cl, &self.cl.params_with_gains(k)).ok()?;
        let n = self.cl.n();
        let m = DMatrix::from_fn(n, n, |i, j| a.spectrum.a[i][j]);
        m.iter().all(|v| v.is_finite()).then_some(m)
    }
}

/// Subdivide the gain box `[low, high]` of the averaged loop `cl` down to `depth` halvings.
///
/// # Errors
/// As [`subdivide_interval`].
pub fn averaged_interval_boxes(
    cl: &ClosedLoop,
    low: &[f64],
    high: &[f64],
    depth: usize,
) -> crate::Result<Subdivision> {
    subdivide_interval(&AveragedFamily { cl }, low, high, depth)
}

/// Subdivide the gain box `[low, high]` of `cl` down to `depth` halvings.
///
/// # Errors
/// As [`subdivide_interval`].
pub fn interval_boxes(
    cl: &ClosedLoop,
    low: &[f64],
    high: &[f64],
    depth: usize,
) -> crate::Result<Subdivision> {
    subdivide_interval(&LoopFamily { cl }, low, high, depth)
}
