//! Sublevel sets `{V < level}` as regions of the state space: their area or volume, their
//! boundary curves (marching squares), and simulations of the field (fixed-step RK4) for
//! figures of certified sets against the true region of attraction.
//!
//! Nothing here certifies: volumes are estimates of the certified set (exact only for a
//! quadratic V), curves are drawn from grids, and the true region comes from simulation.

use super::poly::Poly;
use num_traits::ToPrimitive;

/// A polynomial compiled to `f64` for fast evaluation.
#[derive(Clone, Debug)]
pub struct FastPoly {
    terms: Vec<(Vec<u32>, f64)>,
}

impl FastPoly {
    pub fn new(p: &Poly) -> Self {
        FastPoly {
            terms: p
                .terms()
                .iter()
                .map(|(e, c)| (e.clone(), c.to_f64().unwrap_or(f64::NAN)))
                .collect(),
        }
    }
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.terms
            .iter()
            .map(|(e, c)| {
                let mut t = *c;
                for (&k, &xi) in e.iter().zip(x) {
                    if k > 0 {
                        t *= xi.powi(k as i32);
                    }
                }
                t
            })
            .sum()
    }
    /// Coefficients in `x_0` of the polynomial with `x_1.. = rest` fixed (for rows of grids).
    pub fn in_first(&self, rest: &[f64]) -> Vec<f64> {
        let deg = self.terms.iter().map(|(e, _)| e[0]).max().unwrap_or(0) as usize;
        let mut a = vec![0.0; deg + 1];
        for (e, c) in &self.terms {
            let mut t = *c;
            for (&k, &xi) in e[1..].iter().zip(rest) {
                if k > 0 {
                    t *= xi.powi(k as i32);
                }
            }
            a[e[0] as usize] += t;
        }
        a
    }
}

/// Grid cell centres of `b` (`k` per axis) with `v < level`, row by row along the first axis:
/// each row's polynomial in `x_0` is formed once and evaluated by Horner's rule.
fn grid_count(fv: &FastPoly, level: f64, b: &[(f64, f64)], k: usize) -> usize {
    let n = b.len();
    let centre =
        |axis: usize, c: usize| b[axis].0 + (c as f64 + 0.5) / k as f64 * (b[axis].1 - b[axis].0);
    let xs: Vec<f64> = (0..k).map(|c| centre(0, c)).collect();
    let mut rest = vec![0.0; n - 1];
    let mut count = 0;
    for row in 0..k.pow(n as u32 - 1) {
        let mut r = row;
        for (axis, x) in rest.iter_mut().enumerate() {
            *x = centre(axis + 1, r % k);
            r /= k;
        }
        let a = fv.in_first(&rest);
        count += xs
            .iter()
            .filter(|&&x| a.iter().rev().fold(0.0, |acc, &c| acc * x + c) < level)
            .count();
    }
    count
}

/// An estimate of the area (2-D) or volume of `{V < level}`, and how it was obtained.
#[derive(Clone, Debug, PartialEq)]
pub struct Volume {
    pub value: f64,
    pub method: String,
    /// Half-open box `[lo, hi]` that contains the set (grid and Monte Carlo estimates).
    pub bounds: Vec<(f64, f64)>,
}

/// Grid points per axis for 2-D areas; the error is about the perimeter times a cell width.
pub const GRID_2D: usize = 500;
/// Grid points per axis in 3-D.
pub const GRID_3D: usize = 90;
/// Monte Carlo samples beyond 3-D.
pub const MC_SAMPLES: usize = 400_000;

/// The box containing `{V < level}`: ray crossings of `V = level`, widened until no point
/// sampled on the faces lies inside the set (at most a few doublings).
pub fn bounding_box(v: &Poly, level: f64) -> Option<Vec<(f64, f64)>> {
    let n = v.n_vars();
    let fv = FastPoly::new(v);
    let dirs = super::scale::directions(n, 720.max(400 * n));
    let mut lo = vec![0.0f64; n];
    let mut hi = vec![0.0f64; n];
    let scale = v
        .homogeneous_part(2)
        .terms()
        .values()
        .map(|c| c.to_f64().unwrap_or(0.0).abs())
        .fold(0.0, f64::max)
        .max(1e-300);
    let r_max = 1e6 * (level.abs() / scale).sqrt().max(1.0);
    let vr = super::scale::RayPoly::new(v);
    for u in &dirs {
        let mut a = vr.along(u);
        a[0] -= level;
        let r = super::scale::first_nonnegative(&a, r_max * 1e-12, r_max)?;
        for ((l, h), ui) in lo.iter_mut().zip(hi.iter_mut()).zip(u) {
            *l = l.min(r * ui);
            *h = h.max(r * ui);
        }
    }
    let mut b: Vec<(f64, f64)> = lo
        .iter()
        .zip(&hi)
        .map(|(&l, &h)| {
            let pad = 0.05 * (h - l);
            (l - pad, h + pad)
        })
        .collect();
    for _ in 0..6 {
        if !face_inside(&fv, level, &b) {
            return Some(b);
        }
        b = b
            .iter()
            .map(|&(l, h)| (l - 0.5 * (h - l), h + 0.5 * (h - l)))
            .collect();
    }
    None
}

/// Does a point sampled on a face of the box lie in `{V < level}`?
fn face_inside(fv: &FastPoly, level: f64, b: &[(f64, f64)]) -> bool {
    let n = b.len();
    let k: usize = if n <= 2 { 400 } else { 40 };
    let mut x = vec![0.0; n];
    for axis in 0..n {
        for side in [b[axis].0, b[axis].1] {
            let others: Vec<usize> = (0..n).filter(|&i| i != axis).collect();
            let total = k.pow(others.len().min(2) as u32);
            for idx in 0..total {
                x[axis] = side;
                let mut r = idx;
                for (j, &o) in others.iter().enumerate() {
                    let t = if j < 2 {
                        let c = r % k;
                        r /= k;
                        (c as f64 + 0.5) / k as f64
                    } else {
                        0.5
                    };
                    x[o] = b[o].0 + t * (b[o].1 - b[o].0);
                }
                if fv.eval(&x) < level {
                    return true;
                }
            }
        }
    }
    false
}

/// Area or volume of `{V < level}`: exact for a quadratic form, else a grid (2-D, 3-D) or
/// seeded Monte Carlo count over [`bounding_box`].
pub fn volume(v: &Poly, level: f64) -> Option<Volume> {
    let n = v.n_vars();
    if let Some(q) = super::roa::quadratic_volume(v, level) {
        return Some(Volume {
            value: q,
            method: "exact: omega_n level^(n/2) / sqrt(det P) for V = x^T P x".into(),
            bounds: vec![],
        });
    }
    let b = bounding_box(v, level)?;
    let fv = FastPoly::new(v);
    let box_vol: f64 = b.iter().map(|(l, h)| h - l).product();
    let (inside, total, method) = match n {
        1..=3 => {
            let k = match n {
                1 => 100_000,
                2 => GRID_2D,
                _ => GRID_3D,
            };
            let total = k.pow(n as u32);
            let count = grid_count(&fv, level, &b, k);
            (
                count,
                total,
                format!(
                    "grid: fraction of the {k}^{n} cell centres of a box containing the set (checked on its faces) that lie in it"
                ),
            )
        }
        _ => {
            let mut rng = crate::rng::Rng::new(0x0001_0AEA, n as u64);
            let mut count = 0usize;
            let mut x = vec![0.0; n];
            for _ in 0..MC_SAMPLES {
                for (xi, bi) in x.iter_mut().zip(&b) {
                    *xi = rng.range(bi.0, bi.1);
                }
                if fv.eval(&x) < level {
                    count += 1;
                }
            }
            (
                count,
                MC_SAMPLES,
                format!(
                    "Monte Carlo: {MC_SAMPLES} seeded uniform samples of a box containing the set"
                ),
            )
        }
    };
    Some(Volume {
        value: box_vol * inside as f64 / total as f64,
        method,
        bounds: b,
    })
}

/// The level curves `z = level` of a grid `z[iy][ix]` at `(x[ix], y[iy])`, as polylines
/// (marching squares; saddle cells decided by the cell mean). Closed curves repeat their
/// first point at the end.
pub fn contours(x: &[f64], y: &[f64], z: &[Vec<f64>], level: f64) -> Vec<Vec<(f64, f64)>> {
    use std::collections::HashMap;
    let (nx, ny) = (x.len(), y.len());
    // Edge ids: horizontal (ix, iy)-(ix+1, iy) = 2 (iy nx + ix); vertical (ix, iy)-(ix, iy+1)
    // = 2 (iy nx + ix) + 1.
    let h = |ix: usize, iy: usize| 2 * (iy * nx + ix);
    let vt = |ix: usize, iy: usize| 2 * (iy * nx + ix) + 1;
    let mut point: HashMap<usize, (f64, f64)> = HashMap::new();
    let mut cross = |id: usize, p: (f64, f64, f64), q: (f64, f64, f64)| {
        let t = (level - p.2) / (q.2 - p.2);
        point
            .entry(id)
            .or_insert((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)));
        id
    };
    let mut segs: Vec<(usize, usize)> = vec![];
    for iy in 0..ny.saturating_sub(1) {
        for ix in 0..nx.saturating_sub(1) {
            let c = [
                (x[ix], y[iy], z[iy][ix]),
                (x[ix + 1], y[iy], z[iy][ix + 1]),
                (x[ix + 1], y[iy + 1], z[iy + 1][ix + 1]),
                (x[ix], y[iy + 1], z[iy + 1][ix]),
            ];
            if c.iter().any(|p| !p.2.is_finite()) {
                continue;
            }
            let ids = [h(ix, iy), vt(ix + 1, iy), h(ix, iy + 1), vt(ix, iy)];
            let mut e = vec![];
            for k in 0..4 {
                let (p, q) = (c[k], c[(k + 1) % 4]);
                if (p.2 < level) != (q.2 < level) {
                    e.push((k, cross(ids[k], p, q)));
                }
            }
            match e.len() {
                2 => segs.push((e[0].1, e[1].1)),
                4 => {
                    let mean = c.iter().map(|p| p.2).sum::<f64>() / 4.0;
                    let c0_below = c[0].2 < level;
                    // Pair edges around corner 0 when the centre differs from it.
                    if (mean < level) != c0_below {
                        segs.push((e[3].1, e[0].1));
                        segs.push((e[1].1, e[2].1));
                    } else {
                        segs.push((e[0].1, e[1].1));
                        segs.push((e[2].1, e[3].1));
                    }
                }
                _ => {}
            }
        }
    }
    chain(&segs, &point)
}

fn chain(
    segs: &[(usize, usize)],
    point: &std::collections::HashMap<usize, (f64, f64)>,
) -> Vec<Vec<(f64, f64)>> {
    use std::collections::HashMap;
    let mut adj: HashMap<usize, Vec<usize>> = HashMap::new();
    for (k, &(a, b)) in segs.iter().enumerate() {
        adj.entry(a).or_default().push(k);
        adj.entry(b).or_default().push(k);
    }
    let mut used = vec![false; segs.len()];
    let mut out = vec![];
    // Open curves first (start at an end of degree one), then closed ones.
    let mut starts: Vec<usize> = adj
        .iter()
        .filter(|(_, v)| v.len() == 1)
        .map(|(&k, _)| k)
        .collect();
    starts.sort_unstable();
    let mut all: Vec<usize> = segs.iter().map(|s| s.0).collect();
    all.sort_unstable();
    starts.extend(all);
    for s in starts {
        let mut cur = s;
        let mut line = vec![point[&cur]];
        while let Some(&k) = adj[&cur].iter().find(|&&k| !used[k]) {
            used[k] = true;
            cur = if segs[k].0 == cur {
                segs[k].1
            } else {
                segs[k].0
            };
            line.push(point[&cur]);
        }
        if line.len() > 1 {
            out.push(line);
        }
    }
    out
}

/// Fixed-step classical Runge-Kutta for `x' = sign f(x)` from `x0` over `[0, t_end]`; stops
/// early when `|x|` exceeds `escape` or falls below `settle`. Returns the points.
pub fn rk4(
    f: &[FastPoly],
    x0: &[f64],
    sign: f64,
    h: f64,
    t_end: f64,
    escape: f64,
    settle: f64,
) -> Vec<Vec<f64>> {
    let n = x0.len();
    let field = |x: &[f64]| -> Vec<f64> { f.iter().map(|p| sign * p.eval(x)).collect() };
    let mut x = x0.to_vec();
    let mut out = vec![x.clone()];
    let steps = (t_end / h).ceil() as usize;
    for _ in 0..steps {
        let k1 = field(&x);
        let x2: Vec<f64> = (0..n).map(|i| x[i] + 0.5 * h * k1[i]).collect();
        let k2 = field(&x2);
        let x3: Vec<f64> = (0..n).map(|i| x[i] + 0.5 * h * k2[i]).collect();
        let k3 = field(&x3);
        let x4: Vec<f64> = (0..n).map(|i| x[i] + h * k3[i]).collect();
        let k4 = field(&x4);
        for (i, xi) in x.iter_mut().enumerate() {
            *xi += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        out.push(x.clone());
        let r = x.iter().map(|c| c * c).sum::<f64>().sqrt();
        if !r.is_finite() || r > escape || r < settle {
            break;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disc_area_and_contour() {
        // V = x^2 + y^2 + x^4 (not quadratic, so the grid is used); level 1.
        let (x, y) = (Poly::var(2, 0), Poly::var(2, 1));
        let v = &(&x.mul(&x) + &y.mul(&y)) + &x.pow(4);
        let vol = volume(&v, 1.0).unwrap();
        // Area of {r^2 + r^4 cos^4 < 1} = int_0^{2pi} r(th)^2 / 2 dth, r(th)^2 the positive
        // root of c^4 s^2 + s - 1 = 0 (s = r^2); by a 1-D quadrature here.
        let m = 20_000;
        let exact: f64 = (0..m)
            .map(|k| {
                let th = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / m as f64;
                let a = th.cos().powi(4);
                let s = if a < 1e-12 {
                    1.0
                } else {
                    (-1.0 + (1.0 + 4.0 * a).sqrt()) / (2.0 * a)
                };
                0.5 * s * 2.0 * std::f64::consts::PI / m as f64
            })
            .sum();
        assert!(
            (vol.value - exact).abs() < 2e-3 * exact,
            "{} vs {exact}",
            vol.value
        );
        let g: Vec<f64> = (0..101).map(|k| -1.2 + 2.4 * k as f64 / 100.0).collect();
        let fv = FastPoly::new(&v);
        let z: Vec<Vec<f64>> = g
            .iter()
            .map(|&yy| g.iter().map(|&xx| fv.eval(&[xx, yy])).collect())
            .collect();
        let c = contours(&g, &g, &z, 1.0);
        assert_eq!(c.len(), 1);
        let line = &c[0];
        assert_eq!(line.first(), line.last(), "closed");
        for p in line {
            assert!((fv.eval(&[p.0, p.1]) - 1.0).abs() < 0.05);
        }
    }
}
