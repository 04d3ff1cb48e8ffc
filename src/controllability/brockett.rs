//! Brockett's necessary condition, decided numerically: does the image of every small
//! neighbourhood of `z_e = (x_e, u_e)` under `F(z) = f(x, u)` cover a neighbourhood of `0`?
//!
//! If `[A B] = DF(z_e)` has rank `n` the answer is yes (open mapping). Otherwise we look for
//! an uncovered direction: for unit directions `w` (the complement of the range of `[A B]`,
//! the coordinate axes and a low-discrepancy set on the sphere) and shrinking radii `r`, we
//! minimize `|F(z) - eps w|` over the ball `|z - z_e| <= r` with `eps = kappa r` by a projected
//! Levenberg-Marquardt iteration with AD Jacobians from several starting points. A direction
//! is *covered* at radius `r` when a preimage is found (for `eps = kappa r` or one of the
//! smaller `eps` down to `kappa r^k`, which admits images that grow like `r^2`, `r^3`, ...); it is a
//! *witness* when the relative residual `min |F(z) - eps w| / eps` stays above
//! [`WITNESS_RHO`] for every radius and every `eps` tried. A found preimage proves coverage;
//! a witness is numerical evidence (a local solver from many starts found nothing better).

use nalgebra::{DMatrix, DVector};

use super::linear::{RANK_RTOL, jacobian_z};
use crate::rng::{Rng, halton};
use crate::system::Dynamics;

/// A target `t` counts as reached when `|F(z) - t| <= COVER_RTOL |t|`. Levenberg-Marquardt
/// converges quadratically at a regular preimage (to ~1e-12 relative); `1e-6` also accepts
/// the slower convergence at singular preimages, while an uncovered target keeps a residual
/// that is a fixed fraction of `|t|` (at least [`WITNESS_RHO`]).
pub const COVER_RTOL: f64 = 1e-6;

/// A direction is a witness when the relative residual stays at or above this for every radius
/// and every `eps` tried: the nearest image point misses `eps w` by at least 1% of `eps`,
/// four orders of magnitude above [`COVER_RTOL`], so the two outcomes cannot be confused.
pub const WITNESS_RHO: f64 = 1e-2;

/// Smallest `eps` ever tried: below it the residuals approach the rounding of `f` near `z_e`.
pub const EPS_FLOOR: f64 = 1e-12;

/// Search sizes. `Default` is the full run; [`BrockettOptions::quick`] the CI run.
#[derive(Clone, Debug)]
pub struct BrockettOptions {
    /// Low-discrepancy directions on the sphere (besides the structural ones and the axes).
    pub directions: usize,
    /// Shrinking radii of the neighbourhood of `z_e` (in the units of the state and input).
    pub radii: Vec<f64>,
    /// The first `eps` at radius `r` is `kappa * r`.
    pub kappa: f64,
    /// Further `eps` at the same radius: multiplied by `eps_step` each time, down to
    /// `kappa * r^poly_order` (and [`EPS_FLOOR`]), so that images growing like `r^2 .. r^k`
    /// (quadratic, cubic, ... terms of `f`) are found before a direction is called uncovered.
    pub eps_step: f64,
    pub poly_order: i32,
    /// Starting points of the local solver per target.
    pub starts: usize,
    /// Levenberg-Marquardt iterations per start.
    pub max_iter: usize,
}

impl Default for BrockettOptions {
    fn default() -> Self {
        BrockettOptions {
            directions: 192,
            radii: vec![1e-1, 3e-2, 1e-2, 3e-3],
            kappa: 0.1,
            eps_step: 1e-2,
            poly_order: 4,
            starts: 8,
            max_iter: 40,
        }
    }
}

impl BrockettOptions {
    pub fn quick() -> Self {
        BrockettOptions {
            directions: 40,
            radii: vec![1e-1, 1e-2, 3e-3],
            starts: 4,
            max_iter: 30,
            ..Default::default()
        }
    }

    /// The `eps` values tried at radius `r`, decreasing.
    pub fn eps_schedule(&self, r: f64) -> Vec<f64> {
        let first = self.kappa * r;
        let last = (self.kappa * r.powi(self.poly_order))
            .max(EPS_FLOOR)
            .min(first);
        let mut out = vec![first];
        let mut e = first * self.eps_step;
        while e > last * (1.0 + 1e-9) {
            out.push(e);
            e *= self.eps_step;
        }
        if last < first * (1.0 - 1e-9) {
            out.push(last);
        }
        out
    }
}

/// The best point found for one target.
#[derive(Clone, Debug)]
pub struct Preimage {
    /// `(x, u)`.
    pub z: Vec<f64>,
    /// `|F(z) - t|`.
    pub residual: f64,
    /// `|F(z) - t| / |t|`.
    pub relative: f64,
    /// `|z - z_e|`.
    pub distance: f64,
}

/// What happened to one direction at one radius.
#[derive(Clone, Debug)]
pub struct RadiusResult {
    pub radius: f64,
    /// The `eps` values tried, in order, and the relative residual of each.
    pub eps: Vec<f64>,
    pub relative: Vec<f64>,
    /// The preimage when covered.
    pub preimage: Option<Preimage>,
}

impl RadiusResult {
    pub fn covered(&self) -> bool {
        self.preimage.is_some()
    }
    pub fn min_relative(&self) -> f64 {
        self.relative.iter().copied().fold(f64::INFINITY, f64::min)
    }
}

/// Origin of a tested direction.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DirectionKind {
    /// Orthogonal to the range of `[A B]`.
    Structural,
    /// `+-` a coordinate axis.
    Axis,
    /// Low-discrepancy point on the sphere.
    Sampled,
}

impl DirectionKind {
    pub fn as_str(self) -> &'static str {
        match self {
            DirectionKind::Structural => "complement of range [A B]",
            DirectionKind::Axis => "coordinate axis",
            DirectionKind::Sampled => "low-discrepancy sample",
        }
    }
}

#[derive(Clone, Debug)]
pub struct DirectionResult {
    pub w: Vec<f64>,
    pub kind: DirectionKind,
    pub per_radius: Vec<RadiusResult>,
}

impl DirectionResult {
    pub fn covered(&self) -> bool {
        self.per_radius.iter().all(|r| r.covered())
    }
    /// Smallest relative residual over every radius and every eps.
    pub fn min_relative(&self) -> f64 {
        self.per_radius
            .iter()
            .map(|r| r.min_relative())
            .fold(f64::INFINITY, f64::min)
    }
    pub fn witness(&self) -> bool {
        !self.per_radius.is_empty()
            && self.per_radius.iter().all(|r| !r.covered())
            && self.min_relative() >= WITNESS_RHO
    }
}

/// Outcome of the search.
#[derive(Clone, Debug)]
pub struct BrockettSearch {
    pub directions: Vec<DirectionResult>,
    /// Index of the chosen witness (the one with the largest minimal relative residual).
    pub witness: Option<usize>,
    pub n_covered: usize,
    pub n_witness: usize,
    pub n_unresolved: usize,
    /// Local-solver runs and `f` evaluations (Jacobian columns count one each).
    pub solver_runs: usize,
    pub evaluations: usize,
}

/// Unit directions to test: structural ones first, then the axes, then low-discrepancy points.
pub fn directions(
    n: usize,
    complement: &[Vec<f64>],
    count: usize,
    seed: u64,
) -> Vec<(Vec<f64>, DirectionKind)> {
    let mut out = Vec::new();
    for c in complement {
        out.push((c.clone(), DirectionKind::Structural));
        out.push((c.iter().map(|v| -v).collect(), DirectionKind::Structural));
    }
    for i in 0..n {
        for s in [1.0, -1.0] {
            let mut e = vec![0.0; n];
            e[i] = s;
            out.push((e, DirectionKind::Axis));
        }
    }
    // Halton points in [0,1)^(2k) mapped to Gaussians by Box-Muller, normalized.
    let k = n.div_ceil(2);
    let mut rng = Rng::new(seed, 0xB0C);
    let shift: Vec<f64> = (0..2 * k).map(|_| rng.uniform()).collect();
    let mut idx = 1u64;
    while out.len() < 2 * complement.len() + 2 * n + count {
        let h = halton(idx, 2 * k, &shift);
        idx += 1;
        let mut g = Vec::with_capacity(2 * k);
        for j in 0..k {
            let rad = (-2.0 * (1.0 - h[2 * j]).ln()).sqrt();
            let ang = 2.0 * std::f64::consts::PI * h[2 * j + 1];
            g.push(rad * ang.cos());
            g.push(rad * ang.sin());
        }
        g.truncate(n);
        let norm = g.iter().map(|a| a * a).sum::<f64>().sqrt();
        if norm > 1e-9 {
            out.push((
                g.into_iter().map(|a| a / norm).collect(),
                DirectionKind::Sampled,
            ));
        }
    }
    out
}

/// An orthonormal basis of the complement of the range of `J` (left singular vectors whose
/// singular values fall below the [`RANK_RTOL`] cut).
pub fn range_complement(j: &DMatrix<f64>) -> Vec<Vec<f64>> {
    let n = j.nrows();
    if n == 0 {
        return vec![];
    }
    // Pad J to at least n columns so that the SVD returns a full n x n U.
    let cols = j.ncols().max(n);
    let mut jp = DMatrix::zeros(n, cols);
    jp.columns_mut(0, j.ncols()).copy_from(j);
    let svd = jp.svd(true, false);
    let u = svd.u.expect("requested U");
    let smax = svd.singular_values.iter().copied().fold(0.0, f64::max);
    (0..n)
        .filter(|&k| svd.singular_values[k] <= RANK_RTOL * smax || smax == 0.0)
        .map(|k| {
            let mut v: Vec<f64> = u.column(k).iter().copied().collect();
            // Fix the sign for determinism: largest entry positive.
            let (imax, _) = v.iter().enumerate().fold((0, 0.0), |acc, (i, a)| {
                if a.abs() > acc.1 + 1e-12 {
                    (i, a.abs())
                } else {
                    acc
                }
            });
            if v[imax] < 0.0 {
                v.iter_mut().for_each(|a| *a = -*a);
            }
            v
        })
        .collect()
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|a| a * a).sum::<f64>().sqrt()
}

fn project_ball(z: &mut [f64], center: &[f64], r: f64) {
    let d: Vec<f64> = z.iter().zip(center).map(|(a, c)| a - c).collect();
    let nd = norm(&d);
    if nd > r {
        for i in 0..z.len() {
            z[i] = center[i] + d[i] * (r / nd);
        }
    }
}

fn eval_z<D: Dynamics + ?Sized>(sys: &D, z: &[f64]) -> Vec<f64> {
    let n = sys.n_states();
    sys.eval(&z[..n], &z[n..])
}

/// Minimize `|F(z) - t|` over `|z - z_e| <= r` from `z0` by projected Levenberg-Marquardt.
/// Returns the best point and the number of `f` evaluations used.
fn local_solve<D: Dynamics + ?Sized>(
    sys: &D,
    z_e: &[f64],
    r: f64,
    t: &[f64],
    z0: &[f64],
    max_iter: usize,
    stop: f64,
) -> (Vec<f64>, f64, usize) {
    let n = sys.n_states();
    let mut z = z0.to_vec();
    project_ball(&mut z, z_e, r);
    let mut evals = 0;
    let (fz, mut jac) = jacobian_z(sys, &z);
    evals += z.len();
    let mut res: Vec<f64> = fz.iter().zip(t).map(|(a, b)| a - b).collect();
    let mut rn = norm(&res);
    // Marquardt scaling on the dual (n x n) system: (J J^T + lambda diag(J J^T)) y = res, so
    // that rows of very different size (a cubic term next to a linear one) both take
    // Newton-sized steps.
    let mut lambda = 1e-3;
    for _ in 0..max_iter {
        if rn <= stop {
            break;
        }
        let jjt = &jac * jac.transpose();
        let floor = 1e-20 * (jjt.trace() + 1e-300);
        let mut sys_m = jjt.clone();
        for i in 0..n {
            sys_m[(i, i)] += lambda * (jjt[(i, i)] + floor);
        }
        let rv = DVector::from_column_slice(&res);
        let Some(ch) = sys_m.cholesky() else {
            lambda *= 10.0;
            if lambda > 1e16 {
                break;
            }
            continue;
        };
        let y = ch.solve(&rv);
        let delta = -(jac.transpose() * y);
        let mut zc: Vec<f64> = z.iter().zip(delta.iter()).map(|(a, d)| a + d).collect();
        project_ball(&mut zc, z_e, r);
        let fc = eval_z(sys, &zc);
        evals += 1;
        let resc: Vec<f64> = fc.iter().zip(t).map(|(a, b)| a - b).collect();
        let rnc = norm(&resc);
        if rnc.is_finite() && rnc < rn {
            z = zc;
            res = resc;
            rn = rnc;
            lambda = (lambda / 3.0).max(1e-12);
            let (_, jn) = jacobian_z(sys, &z);
            evals += z.len();
            jac = jn;
        } else {
            lambda *= 5.0;
            if lambda > 1e16 {
                break;
            }
        }
    }
    (z, rn, evals)
}

/// Best preimage of `t` in the ball `|z - z_e| <= r` from `starts` starting points: `z_e`, the
/// linearized guess, then random points in the ball (seeded by `stream`).
#[expect(clippy::too_many_arguments, reason = "one search problem")]
pub fn search_preimage<D: Dynamics + ?Sized>(
    sys: &D,
    z_e: &[f64],
    r: f64,
    t: &[f64],
    starts: usize,
    max_iter: usize,
    seed: u64,
    stream: u64,
) -> (Preimage, usize, usize) {
    let nz = z_e.len();
    let tn = norm(t).max(f64::MIN_POSITIVE);
    let stop = COVER_RTOL * tn * 1e-3;
    let mut rng = Rng::new(seed, stream);
    let mut best: Option<(Vec<f64>, f64)> = None;
    let (mut evals, mut runs) = (0, 0);
    for s in 0..starts.max(1) {
        let z0: Vec<f64> = match s {
            0 => z_e.to_vec(),
            1 => {
                // z_e + J^+ (t - F(z_e)), clipped to the ball by the solver.
                let (f0, j) = jacobian_z(sys, z_e);
                evals += nz;
                let rhs = DVector::from_iterator(t.len(), t.iter().zip(&f0).map(|(a, b)| a - b));
                match j.clone().pseudo_inverse(1e-12) {
                    Ok(p) => z_e
                        .iter()
                        .zip((p * rhs).iter())
                        .map(|(a, d)| a + d)
                        .collect(),
                    Err(_) => z_e.to_vec(),
                }
            }
            _ => {
                let dir = rng.unit_vector(nz);
                let rad = r * rng.uniform().powf(1.0 / nz as f64);
                z_e.iter().zip(&dir).map(|(c, d)| c + rad * d).collect()
            }
        };
        let (z, rn, e) = local_solve(sys, z_e, r, t, &z0, max_iter, stop);
        evals += e;
        runs += 1;
        if best.as_ref().is_none_or(|b| rn < b.1) {
            best = Some((z, rn));
        }
        if rn <= stop {
            break;
        }
    }
    let (z, rn) = best.expect("at least one start");
    let distance = norm(&z.iter().zip(z_e).map(|(a, b)| a - b).collect::<Vec<_>>());
    (
        Preimage {
            z,
            residual: rn,
            relative: rn / tn,
            distance,
        },
        runs,
        evals,
    )
}

/// Run the direction search (in parallel over directions, deterministic).
pub fn search<D: Dynamics + ?Sized>(
    sys: &D,
    z_e: &[f64],
    dirs: Vec<(Vec<f64>, DirectionKind)>,
    opts: &BrockettOptions,
    seed: u64,
) -> BrockettSearch {
    let f_e = eval_z(sys, z_e);
    let per_dir: Vec<(DirectionResult, usize, usize)> = crate::parallel::map(dirs.len(), |d| {
        let (w, kind) = &dirs[d];
        let mut runs = 0;
        let mut evals = 0;
        let mut per_radius = Vec::new();
        for (ri, &r) in opts.radii.iter().enumerate() {
            let mut eps_list = Vec::new();
            let mut rel_list = Vec::new();
            let mut pre = None;
            for (si, eps) in opts.eps_schedule(r).into_iter().enumerate() {
                // Target f(z) = f_e + eps w (f_e = 0 at an equilibrium, kept for generality).
                let t: Vec<f64> = f_e.iter().zip(w).map(|(a, b)| a + eps * b).collect();
                let stream = ((d as u64) << 16) ^ ((ri as u64) << 8) ^ si as u64;
                let (p, ru, ev) =
                    search_preimage(sys, z_e, r, &t, opts.starts, opts.max_iter, seed, stream);
                runs += ru;
                evals += ev;
                // Relative to eps (the distance of the target from f_e).
                let rel = p.residual / eps;
                eps_list.push(eps);
                rel_list.push(rel);
                if rel <= COVER_RTOL {
                    pre = Some(p);
                    break;
                }
            }
            per_radius.push(RadiusResult {
                radius: r,
                eps: eps_list,
                relative: rel_list,
                preimage: pre,
            });
        }
        (
            DirectionResult {
                w: w.clone(),
                kind: *kind,
                per_radius,
            },
            runs,
            evals,
        )
    });
    let mut directions = Vec::with_capacity(per_dir.len());
    let (mut runs, mut evals) = (0, 0);
    for (d, r, e) in per_dir {
        directions.push(d);
        runs += r;
        evals += e;
    }
    let n_covered = directions.iter().filter(|d| d.covered()).count();
    let n_witness = directions.iter().filter(|d| d.witness()).count();
    let mut witness: Option<usize> = None;
    for (i, d) in directions.iter().enumerate() {
        if d.witness()
            && witness
                .is_none_or(|j| d.min_relative() > directions[j].min_relative() * (1.0 + 1e-2))
        {
            witness = Some(i);
        }
    }
    BrockettSearch {
        n_unresolved: directions.len() - n_covered - n_witness,
        directions,
        witness,
        n_covered,
        n_witness,
        solver_runs: runs,
        evaluations: evals,
    }
}

/// `f` in scaled coordinates: `x = D_x x~`, `u = D_u u~`, `f~ = D_x^-1 f`. The search runs on
/// this system so that the balls and the cover are measured relative to each coordinate's scale
/// (the sampling box for states; for inputs, the factor that gives each column of the scaled
/// `B` unit norm), which makes the outcome independent of the units of states and inputs.
pub struct ScaledSystem<'a, D: ?Sized> {
    pub sys: &'a D,
    pub x_scale: Vec<f64>,
    pub u_scale: Vec<f64>,
}

impl<D: Dynamics + ?Sized> Dynamics for ScaledSystem<'_, D> {
    fn n_states(&self) -> usize {
        self.sys.n_states()
    }
    fn n_inputs(&self) -> usize {
        self.sys.n_inputs()
    }
    fn eval<S: crate::scalar::Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        let xs: Vec<S> = x
            .iter()
            .zip(&self.x_scale)
            .map(|(a, s)| a.clone() * S::cst(*s))
            .collect();
        let us: Vec<S> = u
            .iter()
            .zip(&self.u_scale)
            .map(|(a, s)| a.clone() * S::cst(*s))
            .collect();
        self.sys
            .eval(&xs, &us)
            .into_iter()
            .zip(&self.x_scale)
            .map(|(f, s)| f * S::cst(1.0 / *s))
            .collect()
    }
}

impl<D: ?Sized> ScaledSystem<'_, D> {
    /// A scaled point `(x~, u~)` in model units.
    pub fn to_model(&self, z: &[f64]) -> Vec<f64> {
        z.iter()
            .zip(self.x_scale.iter().chain(&self.u_scale))
            .map(|(a, s)| a * s)
            .collect()
    }
    /// A scaled image direction `w~` as a unit direction of `f` in model units (`D_x w~`).
    pub fn direction_to_model(&self, w: &[f64]) -> Vec<f64> {
        let v: Vec<f64> = w.iter().zip(&self.x_scale).map(|(a, s)| a * s).collect();
        let nv = norm(&v).max(f64::MIN_POSITIVE);
        v.iter().map(|a| a / nv).collect()
    }
    /// A scaled covector-like direction (orthogonal complement) in model units (`D_x^-1 c`).
    pub fn complement_to_model(&self, c: &[f64]) -> Vec<f64> {
        let v: Vec<f64> = c.iter().zip(&self.x_scale).map(|(a, s)| a / s).collect();
        let nv = norm(&v).max(f64::MIN_POSITIVE);
        v.iter().map(|a| a / nv).collect()
    }
}

/// Map a search done on a [`ScaledSystem`] back to model units: directions and preimages
/// (relative residuals are scale-free and stay).
pub fn search_to_model<D: ?Sized>(s: &mut BrockettSearch, sc: &ScaledSystem<'_, D>) {
    for d in &mut s.directions {
        d.w = sc.direction_to_model(&d.w);
        for r in &mut d.per_radius {
            if let Some(p) = &mut r.preimage {
                p.z = sc.to_model(&p.z);
            }
        }
    }
}

/// Is the point `t` in the image of the ball of radius `r` around `z_e`?
#[derive(Clone, Debug)]
pub struct PointTest {
    pub target: Vec<f64>,
    pub radius: f64,
    pub preimage: Preimage,
    pub in_image: bool,
}

/// Test specific target points, each in the ball of radius `|t| / kappa` (the same proportion
/// as the direction search), and report the best preimage.
pub fn test_points<D: Dynamics + ?Sized>(
    sys: &D,
    z_e: &[f64],
    targets: &[Vec<f64>],
    opts: &BrockettOptions,
    seed: u64,
) -> Vec<PointTest> {
    crate::parallel::map(targets.len(), |k| {
        let t = &targets[k];
        let r = norm(t) / opts.kappa;
        let (p, _, _) = search_preimage(
            sys,
            z_e,
            r,
            t,
            opts.starts.max(4),
            opts.max_iter.max(40),
            seed,
            0xF00 + k as u64,
        );
        let in_image = p.relative <= COVER_RTOL;
        PointTest {
            target: t.clone(),
            radius: r,
            preimage: p,
            in_image,
        }
    })
}
