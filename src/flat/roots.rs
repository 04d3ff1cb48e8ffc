//! Robust bracketing root finding of a smooth scalar function on an interval, with
//! multiplicities.
//!
//! The function is given over [`Jet`] so that its derivatives are exact. The method:
//! 1. sample `f` and `f'` on a uniform grid of the whole interval;
//! 2. every sign change of `f` (or exact zero at a grid point) brackets a root of odd
//!    multiplicity; every sign change of `f'` on a cell where `f` keeps its sign brackets a
//!    stationary point, which is a root of even multiplicity when `|f|` there is below
//!    tolerance; an end of the interval where `|f|` is below tolerance is a candidate too;
//! 3. each candidate is refined by bisection, and its multiplicity `m` is the largest `m` such
//!    that `f^(m-1)` has a root there (refined by bisection on `f^(m-1)`, a simple root) at which
//!    `f, ..., f^(m-1)` all vanish to tolerance.
//!
//! Candidates that refine to the same root are reported once: two roots are merged only when
//! `|f|` stays below tolerance at the midpoint between them (indistinguishable at this
//! tolerance), never merely because they are close. Limitation: two simple roots inside one
//! grid cell give no sign change on the grid and are seen only through the stationary point
//! between them; choose `grid` finer than the smallest root separation of interest. Bisection
//! never leaves its bracket, so a reported root lies inside the interval.

use super::FlatError;
use super::jet::Jet;
use crate::scalar::Scalar;

/// Options of [`find_roots`].
#[derive(Clone, Copy, Debug)]
pub struct RootOptions {
    /// Number of grid cells over the interval.
    pub grid: usize,
    /// Relative tolerance on |f| (relative to max |f| on the grid) for a point to count as a
    /// root: 1e-9 is far above the rounding of the functions we use (~1e-15 relative) and far
    /// below any non-root value that matters.
    pub f_tol: f64,
    /// Relative tolerance (to `max|f|`, with the derivative `f^(j)` scaled by `L^j`, `L` the
    /// interval length) below which a derivative counts as zero when deciding the multiplicity.
    pub deriv_tol: f64,
    /// Largest multiplicity examined.
    pub max_multiplicity: usize,
}

impl Default for RootOptions {
    fn default() -> Self {
        RootOptions {
            grid: 2000,
            f_tol: 1e-9,
            deriv_tol: 1e-7,
            max_multiplicity: 6,
        }
    }
}

/// One root.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Root {
    pub t: f64,
    pub multiplicity: usize,
    /// `|f(t)|` at the reported root.
    pub residual: f64,
}

/// All roots of `f` in `[a, b]`, sorted, with multiplicities.
///
/// # Errors
/// [`FlatError::BadInterval`] for `a >= b` or a non-finite bound or `grid == 0`;
/// [`FlatError::NonFinite`] when `f` is not finite somewhere on the grid;
/// [`FlatError::IdenticallyZero`] when `f` vanishes on the whole grid.
pub fn find_roots(
    f: &dyn Fn(&Jet) -> Jet,
    a: f64,
    b: f64,
    opts: &RootOptions,
) -> Result<Vec<Root>, FlatError> {
    if !(a < b && a.is_finite() && b.is_finite()) || opts.grid == 0 {
        return Err(FlatError::BadInterval { a, b });
    }
    let n = opts.grid;
    let h = (b - a) / n as f64;
    let ts: Vec<f64> = (0..=n)
        .map(|i| if i == n { b } else { a + h * i as f64 })
        .collect();
    let mut fv = Vec::with_capacity(n + 1);
    let mut dv = Vec::with_capacity(n + 1);
    for &t in &ts {
        let j = f(&Jet::variable(t, 1));
        let (v, d) = (j.value(), j.deriv(1));
        if !(v.is_finite() && d.is_finite()) {
            return Err(FlatError::NonFinite { t });
        }
        fv.push(v);
        dv.push(d);
    }
    let scale = fv.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    if scale <= 0.0 {
        return Err(FlatError::IdenticallyZero { a, b });
    }
    let ftol = opts.f_tol * scale;
    let value = |t: f64| f(&Jet::constant(t, 0)).value();
    let deriv_k = |t: f64, k: usize| f(&Jet::variable(t, k)).deriv(k);

    let mut candidates = Vec::new();
    // Roots at the ends of the interval (where no sign change can be seen).
    for i in [0, n] {
        if fv[i].abs() <= ftol {
            candidates.push(ts[i]);
        }
    }
    for i in 0..n {
        if fv[i] == 0.0 || fv[i] * fv[i + 1] < 0.0 {
            candidates.push(bisect(&value, ts[i], ts[i + 1]));
        } else if dv[i] * dv[i + 1] < 0.0 {
            let t = bisect(&|t| deriv_k(t, 1), ts[i], ts[i + 1]);
            if value(t).abs() <= ftol {
                candidates.push(t);
            }
        }
    }
    candidates.sort_by(f64::total_cmp);

    let len = b - a;
    let mut roots: Vec<Root> = Vec::new();
    for t0 in candidates {
        // Multiplicity: the largest m with f^(m-1) having a root near t0 where all lower
        // derivatives vanish to tolerance.
        let mut best = Root {
            t: t0,
            multiplicity: 1,
            residual: value(t0).abs(),
        };
        for m in (1..=opts.max_multiplicity).rev() {
            let g = |t: f64| deriv_k(t, m - 1);
            let (lo, hi) = ((t0 - h).max(a), (t0 + h).min(b));
            let (glo, ghi) = (g(lo), g(hi));
            let tm = if glo * ghi < 0.0 {
                bisect(&g, lo, hi)
            } else {
                // No sign change of f^(m-1) (m-1 even root, or a root at an end): keep t0.
                t0
            };
            let jet = f(&Jet::variable(tm, m));
            let vanish = (0..m)
                .all(|j| jet.deriv(j).abs() * len.powi(j as i32) <= opts.deriv_tol * scale)
                && jet.value().abs() <= ftol;
            if vanish {
                best = Root {
                    t: tm,
                    multiplicity: m,
                    residual: jet.value().abs(),
                };
                break;
            }
        }
        // The same root reached from two candidates (e.g. an end and the adjacent cell): merged
        // only when |f| stays below tolerance between them, so that two distinct roots closer
        // than a grid cell (with f away from zero between them) are both kept.
        if roots.last().is_some_and(|r| {
            (r.t - best.t).abs() <= 2.0 * h && value(0.5 * (r.t + best.t)).abs() <= ftol
        }) {
            let last = roots.last_mut().expect("checked non-empty");
            if best.multiplicity > last.multiplicity {
                *last = best;
            }
            continue;
        }
        roots.push(best);
    }
    Ok(roots)
}

/// Bisection on a bracket with `g(lo) g(hi) <= 0`, to the resolution of `f64`.
fn bisect(g: &dyn Fn(f64) -> f64, mut lo: f64, mut hi: f64) -> f64 {
    let mut glo = g(lo);
    if glo == 0.0 {
        return lo;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        let gm = g(mid);
        if gm == 0.0 {
            return mid;
        }
        if (gm < 0.0) == (glo < 0.0) {
            lo = mid;
            glo = gm;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
