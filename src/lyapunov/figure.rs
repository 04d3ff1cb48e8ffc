//! Figures of certified regions of attraction (2 and 3 states): the certified set's boundary
//! `{V = level}`, the boundary of the true region where it can be computed, and simulated
//! trajectories from inside. 2-D: the true boundary by backward integration from the certified
//! boundary (it approaches an unstable limit cycle, if one bounds the region), else by a grid
//! of forward simulations. 3-D: the sections by the coordinate planes through the equilibrium.

use super::poly::Poly;
use super::region::{self, FastPoly};
use crate::results::{Figure, LinePlot, Plot, Series, SeriesStyle};

/// Grid for the certified contour (per axis).
const CONTOUR_GRID: usize = 241;
/// Grid of simulations for the true region when no cycle is found (per axis).
const SIM_GRID_2D: usize = 41;
const SIM_GRID_3D: usize = 25;
/// Trajectories drawn from inside the certified set.
const TRAJECTORIES: usize = 6;

/// A characteristic rate of the field on the box: the largest `|f(x)| / |x|` on sampled
/// points, for the step size and horizons of the simulations.
fn rate(f: &[FastPoly], b: &[(f64, f64)]) -> f64 {
    let n = b.len();
    let mut best: f64 = 1e-9;
    let zero = vec![0.0; n];
    for k in 0..200u64 {
        let t = crate::rng::halton(k, n, &zero);
        let x: Vec<f64> = (0..n).map(|i| b[i].0 + t[i] * (b[i].1 - b[i].0)).collect();
        let r = x.iter().map(|c| c * c).sum::<f64>().sqrt();
        if r > 0.0 {
            let fx = f.iter().map(|p| p.eval(&x).powi(2)).sum::<f64>().sqrt();
            best = best.max(fx / r);
        }
    }
    best
}

struct Ctx {
    f: Vec<FastPoly>,
    h: f64,
    size: f64,
}

impl Ctx {
    fn sim(&self, x0: &[f64], sign: f64, t: f64) -> Vec<Vec<f64>> {
        region::rk4(
            &self.f,
            x0,
            sign,
            self.h,
            t,
            50.0 * self.size,
            1e-6 * self.size,
        )
    }
    fn converges(&self, x0: &[f64], t: f64) -> bool {
        let tr = self.sim(x0, 1.0, t);
        let last = tr.last().expect("at least the start");
        last.iter().map(|c| c * c).sum::<f64>().sqrt() < 1e-3 * self.size
    }
}

fn grid(lo: f64, hi: f64, k: usize) -> Vec<f64> {
    (0..k)
        .map(|i| lo + (hi - lo) * i as f64 / (k - 1) as f64)
        .collect()
}

fn longest(mut c: Vec<Vec<(f64, f64)>>) -> Vec<(f64, f64)> {
    c.sort_by_key(|l| std::cmp::Reverse(l.len()));
    c.into_iter().next().unwrap_or_default()
}

/// Backward integration from `x0`: the last full turn around the origin if the orbit stays
/// bounded and closes up (an unstable limit cycle), else `None`.
fn backward_cycle(ctx: &Ctx, x0: &[f64], t: f64) -> Option<Vec<(f64, f64)>> {
    let tr = ctx.sim(x0, -1.0, t);
    let end = tr.last()?;
    let r_end = end.iter().map(|c| c * c).sum::<f64>().sqrt();
    if !r_end.is_finite() || r_end > 20.0 * ctx.size || r_end < 1e-3 * ctx.size {
        return None;
    }
    let mut wind = 0.0f64;
    let mut k = tr.len() - 1;
    while k > 0 && wind.abs() < 2.0 * std::f64::consts::PI {
        let (a, b) = (&tr[k], &tr[k - 1]);
        let d = b[1].atan2(b[0]) - a[1].atan2(a[0]);
        let d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
            - std::f64::consts::PI;
        wind += d;
        k -= 1;
    }
    if wind.abs() < 2.0 * std::f64::consts::PI {
        return None;
    }
    let gap = ((tr[k][0] - end[0]).powi(2) + (tr[k][1] - end[1]).powi(2)).sqrt();
    if gap > 1e-3 * ctx.size {
        return None;
    }
    let step = ((tr.len() - k) / 1500).max(1);
    Some(tr[k..].iter().step_by(step).map(|p| (p[0], p[1])).collect())
}

/// The boundary of the set of grid points whose forward simulation converges.
fn simulated_boundary(
    ctx: &Ctx,
    xs: &[f64],
    ys: &[f64],
    point: impl Fn(f64, f64) -> Vec<f64>,
    t: f64,
) -> Vec<Vec<(f64, f64)>> {
    let z: Vec<Vec<f64>> = ys
        .iter()
        .map(|&y| {
            xs.iter()
                .map(|&x| {
                    if ctx.converges(&point(x, y), t) {
                        1.0
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    region::contours(xs, ys, &z, 0.5)
}

/// Points on `curve` at equal index spacing, pulled towards the origin until inside the set.
fn starts(curve: &[(f64, f64)], inside: impl Fn(f64, f64) -> bool) -> Vec<(f64, f64)> {
    if curve.len() < TRAJECTORIES {
        return vec![];
    }
    (0..TRAJECTORIES)
        .filter_map(|k| {
            let (x, y) = curve[k * curve.len() / TRAJECTORIES];
            [0.97, 0.9, 0.8, 0.6]
                .into_iter()
                .map(|s| (s * x, s * y))
                .find(|&(a, b)| inside(a, b))
        })
        .collect()
}

/// The figure for a certified set `{v < level}` of `x' = f(x)` (coordinates shifted to the
/// equilibrium `eq`; axes in the model's coordinates). `None` outside 2 and 3 states.
pub fn roa_figure(
    f: &[Poly],
    v: &Poly,
    level: f64,
    eq: &[f64],
    names: &[String],
    title: &str,
) -> Option<Figure> {
    let n = f.len();
    if !(2..=3).contains(&n) {
        return None;
    }
    let b = region::bounding_box(v, level)?;
    let size = b.iter().map(|(l, h)| h - l).fold(0.0, f64::max);
    let fast: Vec<FastPoly> = f.iter().map(FastPoly::new).collect();
    let lam = rate(&fast, &b);
    let ctx = Ctx {
        f: fast,
        h: 0.01 / lam,
        size,
    };
    let fv = FastPoly::new(v);
    let planes: Vec<(usize, usize)> = if n == 2 {
        vec![(0, 1)]
    } else {
        vec![(0, 1), (0, 2), (1, 2)]
    };
    let mut panels = vec![];
    for &(i, j) in &planes {
        let embed = |a: f64, c: f64| {
            let mut x = vec![0.0; n];
            x[i] = a;
            x[j] = c;
            x
        };
        let pad = |(l, h): (f64, f64)| (l - 0.6 * (h - l), h + 0.6 * (h - l));
        let (bx, by) = (pad(b[i]), pad(b[j]));
        let xs = grid(bx.0, bx.1, CONTOUR_GRID);
        let ys = grid(by.0, by.1, CONTOUR_GRID);
        let z: Vec<Vec<f64>> = ys
            .iter()
            .map(|&y| xs.iter().map(|&x| fv.eval(&embed(x, y))).collect())
            .collect();
        let cert = longest(region::contours(&xs, &ys, &z, level));
        let shiftp = |(a, c): (f64, f64)| (a + eq[i], c + eq[j]);
        let mut series = vec![Series {
            label: format!("certified: V = {level:.4}"),
            points: cert.iter().copied().map(shiftp).collect(),
            style: SeriesStyle::Line,
        }];
        // The true region's boundary.
        let far = cert
            .iter()
            .copied()
            .max_by(|p, q| (p.0.hypot(p.1)).total_cmp(&q.0.hypot(q.1)));
        let cycle = if n == 2 {
            far.and_then(|p| backward_cycle(&ctx, &[p.0, p.1], 400.0 / lam))
        } else {
            None
        };
        match cycle {
            Some(c) => series.push(Series {
                label: "true region boundary (backward integration: unstable limit cycle)".into(),
                points: c.into_iter().map(shiftp).collect(),
                style: SeriesStyle::Dashed,
            }),
            None => {
                let k = if n == 2 { SIM_GRID_2D } else { SIM_GRID_3D };
                let (gx, gy) = (grid(bx.0, bx.1, k), grid(by.0, by.1, k));
                let curves = simulated_boundary(&ctx, &gx, &gy, embed, 60.0 / lam);
                for (m, c) in curves.into_iter().enumerate() {
                    series.push(Series {
                        label: if m == 0 {
                            format!("true region boundary (grid of {k}x{k} simulations)")
                        } else {
                            String::new()
                        },
                        points: c.into_iter().map(shiftp).collect(),
                        style: SeriesStyle::Dashed,
                    });
                }
            }
        }
        let inside = |a: f64, c: f64| fv.eval(&embed(a, c)) < level;
        for (m, (a, c)) in starts(&cert, inside).into_iter().enumerate() {
            let tr = ctx.sim(&embed(a, c), 1.0, 30.0 / lam);
            series.push(Series {
                label: if m == 0 {
                    if n == 2 {
                        "trajectories from inside".into()
                    } else {
                        "trajectories from inside (projected)".into()
                    }
                } else {
                    String::new()
                },
                points: tr
                    .iter()
                    .step_by((tr.len() / 1500).max(1))
                    .map(|x| (x[i] + eq[i], x[j] + eq[j]))
                    .collect(),
                style: SeriesStyle::Line,
            });
        }
        let section = if n == 3 {
            let k = 3 - i - j;
            format!(" (section {} = {})", names[k], eq[k])
        } else {
            String::new()
        };
        panels.push(LinePlot {
            title: format!("{title}{section}"),
            x_label: names[i].clone(),
            y_label: names[j].clone(),
            series,
            equal_aspect: true,
            ..LinePlot::default()
        });
    }
    let plot = if panels.len() == 1 {
        Plot::Lines(panels.remove(0))
    } else {
        Plot::Panels(panels)
    };
    Some(Figure {
        name: "roa-region".into(),
        caption: format!(
            "Certified region of attraction {{V < {level:.4}}} (solid), the boundary of the true region (dashed; how it was computed is in the legend) and simulated trajectories from inside (RK4, step {:.2e})",
            ctx.h
        ),
        plot,
    })
}
