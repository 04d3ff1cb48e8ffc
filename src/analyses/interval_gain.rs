//! The gain region of a time-invariant loop whose linearization is not multi-affine in the gains:
//! boxes certified by interval matrices with vertex certificates
//! ([`crate::lyapunov::interval_gain`]), the enclosure taken by interval arithmetic on the
//! symbolic Jacobian of the loop at `x_e`.

use nalgebra::DMatrix;

use crate::closed_loop::ClosedLoop;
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
        let mut vars: Vec<Interval> = cl.x_eq.iter().map(|&x| Interval::point(x)).collect();
        vars.push(Interval::point(0.0));
        vars.extend(cl.nominal.iter().map(|&v| Interval::point(v)));
        for (g, (l, h)) in cl.gains.iter().zip(lo.iter().zip(hi)) {
            vars[n + 1 + g.param] = Interval::new(*l, *h);
        }
        let e: Vec<Interval> = cl
            .jacobian_exprs()
            .iter()
            .map(|x| x.eval::<Interval>(&vars))
            .collect();
        if e.iter().any(|i| !(i.lo.is_finite() && i.hi.is_finite())) {
            return None;
        }
        Some((
            DMatrix::from_fn(n, n, |i, j| e[i * n + j].lo),
            DMatrix::from_fn(n, n, |i, j| e[i * n + j].hi),
        ))
    }

    fn at(&self, k: &[f64]) -> Option<DMatrix<f64>> {
        let a = self
            .cl
            .jacobian(&self.cl.x_eq, 0.0, &self.cl.params_with_gains(k));
        a.iter().all(|v| v.is_finite()).then_some(a)
    }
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
