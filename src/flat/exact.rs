//! Exact (input-output linearizing) tracking through the model: static feedback linearization
//! of `x' = f(x, u)` by outputs `y = h(x)`, derived symbolically from the model's expressions.
//!
//! For each output the **relative degree** `k_i` is the smallest `k` such that the `k`-th Lie
//! derivative `L_f^k h_i` (the `k`-th time derivative of `h_i` along `f`, built symbolically,
//! [`crate::flat::inversion`]'s total derivative without input derivatives) depends on an input.
//! Static linearization needs:
//!
//! - one output per input (`p = m`), and every `k_i` found up to
//!   [`MAX_DERIVATIVE`];
//! - a regular **decoupling matrix** `B(x, u) = d (L^k h) / du` (`m x m`) at a generic point
//!   (`sigma_min / sigma_max > RANK_REL_TOL` after equilibration, at one of
//!   [`GENERIC_POINTS`] random points of the sampling box);
//! - `sum_i k_i = n`: the coordinates `xi = (h_i, L h_i, .., L^{k_i - 1} h_i)_i` are then
//!   local coordinates of the state space and no zero dynamics is left.
//!
//! Otherwise [`ExactLaw::new`] returns an [`ExactError`] that names the condition: such a
//! system may still be flat, but tracking it exactly needs a dynamic extension (the prolonged
//! inversion of [`crate::flat::inversion::Prolongation`]).
//!
//! The law: with the gains `c_ij` of the error dynamics `e_i^(k_i) + sum_j c_ij e_i^(j) = 0`,
//! `v_i = y_ri^(k_i) - sum_j c_ij (L^j h_i(x) - y_ri^(j))`, and `u` solves
//! `L^{k_i} h_i(x, u) = v_i` ([`ExactLaw::input`]) by Newton with the exact Jacobian `B`
//! (symbolic, compiled), started at the reference input: the root found is the branch nearest
//! the reference. Newton stops at a relative residual [`NEWTON_REL_TOL`] within
//! [`NEWTON_MAX_ITER`] iterations; where `B` is singular or Newton stalls, a damped
//! least-squares (Levenberg-Marquardt) iteration ([`LM_MAX_ITER`], [`LM_MU0`]) returns the best
//! iterate and says that it did not converge. The closed loop then has exactly linear error
//! dynamics in `xi`; its linearization about the reference ([`ExactLaw::linearization`],
//! implicit function theorem on `G(x, u) = L^k h(x, u) - v(x)`, exact derivatives) is
//! `A = T^{-1} (C T - T')` with `T = d xi / dx` along the reference and `C` the block
//! companion matrix of the gains ([`ExactLaw::companion`]): `T A T^{-1} = C` wherever `T` is
//! constant along the reference (linear outputs of a chain of integrators, the reference at
//! rest).
//!
//! ```
//! use nlcheck::expr::Expr;
//! use nlcheck::flat::exact::ExactLaw;
//! use nlcheck::system::System;
//! // x1' = x2, x2' = u, output x1: relative degree 2, error dynamics e'' + 2 e' + e = 0.
//! let v = Expr::vars(0, 3);
//! let sys = System::new("chain", vec!["x1".into(), "x2".into()], vec!["u".into()],
//!                       vec![v[1].clone(), v[2].clone()]);
//! let law = ExactLaw::new(&sys, &[v[0].clone()], &[vec![1.0, 2.0]]).unwrap();
//! assert_eq!(law.degrees(), &[2]);
//! // At x = (1, 0) with the reference at rest at 0: u = -1 * 1 - 2 * 0.
//! let out = law.input(0.0, &[1.0, 0.0], &[0.0, 0.0, 0.0], &[0.0]);
//! assert!(out.converged && (out.u[0] + 1.0).abs() < 1e-12);
//! ```

use nalgebra::{DMatrix, DVector};

use super::FlatError;
use super::inversion::{
    GENERIC_POINTS, Prolongation, RANK_REL_TOL, equilibrate, eval_matrix, generic_point,
    jacobian_tape, total_derivative,
};
use super::model::{
    LawAtReference, ReferenceOutcome, TrackingOutcome, reference_at, reference_jet,
    tracking_outcome_with,
};
use super::tracking::damped_inverse;
use crate::expr::{Expr, Tape};
use crate::model_file::flat::{MAX_DERIVATIVE, ReferenceSpec};
use crate::rng::Rng;
use crate::system::{Dynamics, System};

/// Newton stops when every equation `L^{k_i} h_i(x, u) = v_i` holds to this fraction of the
/// magnitude of its terms (`|v_i| + |L^{k_i} h_i| + sum_j |B_ij u_j|`): relative, so independent
/// of units; the equations are exact up to the rounding of their evaluation (a few ulps times
/// the depth of the expression, ~1e-15 for a model's Lie derivatives), and 1e-12 leaves a
/// thousandfold margin above it while Newton's quadratic convergence makes the last step land
/// far below it.
pub const NEWTON_REL_TOL: f64 = 1e-12;
/// Newton iterations before the damped iteration takes over: from the reference input (the
/// start of every call) Newton converges quadratically in a handful of steps; 50 leaves room for
/// the step halvings far from the root.
pub const NEWTON_MAX_ITER: usize = 50;
/// Halvings of a Newton step that does not decrease `|G|`: 2^-30 ~ 1e-9 of the step, below which
/// the direction carries no information and the damped iteration is used instead.
pub const LINE_SEARCH_HALVINGS: usize = 30;
/// Iterations of the damped least-squares iteration (singular decoupling matrix, or Newton
/// stalled): it converges linearly at worst; 200 iterations reach its fixed point (the best
/// iterate is returned either way).
pub const LM_MAX_ITER: usize = 200;
/// Initial damping `mu` of the step `-(B^T B + mu I)^{-1} B^T G`, relative to `|B|_F^2`: 1e-3
/// makes the first step close to Gauss-Newton where `B` is well conditioned, while directions
/// with singular values below `sqrt(mu)` are damped (the step has the smallest norm among the
/// near-minimizers).
pub const LM_MU0: f64 = 1e-3;
/// The damping is divided by this after an accepted step and multiplied by it after a rejected
/// one (the classical Marquardt update).
pub const LM_FACTOR: f64 = 10.0;
/// The damped iteration stops when `mu` exceeds this multiple of `|B|_F^2`: the step is then
/// below 1e-12 of the Gauss-Newton step, no further decrease is representable.
pub const LM_MU_MAX: f64 = 1e12;
/// A Lie derivative whose symbolic form contains an input counts as depending on it only when
/// `|d L^k h / du_j| (1 + |u_j|)` exceeds this fraction of `1 + |L^k h|` at one of the generic
/// points: symbolic dependence may cancel identically (`sin^2 + cos^2`), leaving derivatives at
/// the rounding level (~1e-15), far below 1e-10.
pub const DEPENDENCE_REL_TOL: f64 = 1e-10;
/// Seed of the generic points where input dependence and the decoupling matrix are checked:
/// fixed, so that a system always gets the same decision.
const GENERIC_SEED: u64 = 0xe7ac_71a7;

/// Why a system with given outputs is not statically input-output linearizable, or the gains
/// do not fit.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ExactError {
    #[error(
        "{outputs} outputs for {inputs} inputs: exact (input-output) linearization needs one output per input"
    )]
    Count { outputs: usize, inputs: usize },
    #[error(
        "output {output} has no relative degree up to {max}: none of its first {max} derivatives along the dynamics depends on an input; a dynamic extension (the prolonged inversion) would be needed"
    )]
    NoRelativeDegree { output: usize, max: usize },
    #[error(
        "the decoupling matrix d(L_f^k h)/du of the outputs (relative degrees {degrees:?}) has rank {rank} < {inputs} at {points} random points: the system is not statically input-output linearizable by these outputs; a dynamic extension (the prolonged inversion) would be needed"
    )]
    SingularDecoupling {
        degrees: Vec<usize>,
        rank: usize,
        inputs: usize,
        points: usize,
    },
    #[error(
        "the relative degrees {degrees:?} sum to {sum}, not to the {states} states: static feedback linearization needs sum = n (a smaller sum leaves zero dynamics); a dynamic extension (the prolonged inversion) would be needed"
    )]
    ZeroDynamics {
        degrees: Vec<usize>,
        sum: usize,
        states: usize,
    },
    #[error("gains are given for {found} outputs, the law has {outputs}")]
    GainCount { found: usize, outputs: usize },
    #[error(
        "output {output} has relative degree {degree}: its error dynamics needs {degree} gains c_0 .. c_(k-1), {found} given"
    )]
    Gains {
        output: usize,
        degree: usize,
        found: usize,
    },
}

/// An exact linearizing tracking law of a system (see the module docs).
#[derive(Clone, Debug)]
pub struct ExactLaw {
    n: usize,
    m: usize,
    degrees: Vec<usize>,
    gains: Vec<Vec<f64>>,
    /// Index in `xi` of `h_i` (its block is `offsets[i] .. offsets[i] + k_i`).
    offsets: Vec<usize>,
    /// `xi(x)`: `L^j h_i`, `j < k_i`, output by output (n expressions in the states).
    coords: Tape,
    /// `d xi / dx`, row-major `n x n`.
    coords_dx: Tape,
    /// `L^{k_i} h_i(x, u)`, in `x ++ u`.
    top: Tape,
    /// `d L^k h / d(x, u)`, row-major `m x (n + m)`.
    top_dxu: Tape,
    /// `d f / d(x, u)`, row-major `n x (n + m)`.
    f_dxu: Tape,
}

/// The law's input at one state.
#[derive(Clone, Debug, PartialEq)]
pub struct ExactInput {
    /// The solution (or the best iterate when not converged); finite unless the start was not.
    pub u: Vec<f64>,
    /// The relative residual reached [`NEWTON_REL_TOL`].
    pub converged: bool,
    /// Largest relative residual of the equations at `u` (infinite where they are not finite).
    pub residual: f64,
    /// Newton plus damped iterations used.
    pub iterations: usize,
    /// The damped iteration was needed (singular decoupling matrix or Newton stalled).
    pub damped: bool,
}

/// The Lie derivatives `L^0 h .. L^{k-1} h` and `L^k h` of one output, `k` its relative degree.
fn relative_degree(sys: &System, h: &Expr, points: &[Vec<f64>]) -> Option<(Vec<Expr>, Expr)> {
    let (n, m) = (sys.n(), sys.m());
    let mut lower = Vec::new();
    let mut e = h.clone();
    for _ in 0..=MAX_DERIVATIVE {
        if depends_on_input(&e, n, m, points) {
            return Some((lower, e));
        }
        let next = total_derivative(&e, &sys.f, n, m, 0);
        lower.push(e);
        e = next;
    }
    None
}

/// The relative degrees, the coordinates `L^j h_i` (`j < k_i`, output by output) and the
/// `L^{k_i} h_i` of all outputs.
type LieDerivatives = (Vec<usize>, Vec<Expr>, Vec<Expr>);

fn lie_derivatives(
    sys: &System,
    outputs: &[Expr],
    points: &[Vec<f64>],
) -> Result<LieDerivatives, ExactError> {
    let mut lower: Vec<Expr> = Vec::new();
    let mut top: Vec<Expr> = Vec::new();
    let mut degrees = Vec::new();
    for (i, h) in outputs.iter().enumerate() {
        let (lo, tp) = relative_degree(sys, h, points).ok_or(ExactError::NoRelativeDegree {
            output: i,
            max: MAX_DERIVATIVE,
        })?;
        degrees.push(lo.len());
        lower.extend(lo);
        top.push(tp);
    }
    Ok((degrees, lower, top))
}

/// Whether `e` (in `x ++ u`) depends on an input: symbolically, and numerically at one of
/// `points` (see [`DEPENDENCE_REL_TOL`]).
fn depends_on_input(e: &Expr, n: usize, m: usize, points: &[Vec<f64>]) -> bool {
    if !(0..m).any(|j| e.depends_on(n + j)) {
        return false;
    }
    let mut exprs: Vec<Expr> = (0..m).map(|j| e.diff(n + j)).collect();
    exprs.push(e.clone());
    let tape = Tape::compile(&exprs);
    points.iter().any(|p| {
        let d = tape.eval::<f64>(p);
        let scale = 1.0 + d[m].abs();
        (0..m).any(|j| {
            let s = d[j].abs() * (1.0 + p[n + j].abs());
            s.is_finite() && s > DEPENDENCE_REL_TOL * scale
        })
    })
}

/// `sigma_min / sigma_max` of the equilibrated matrix (0 where it is not finite).
fn sigma_rel(b: &DMatrix<f64>) -> f64 {
    if !b.iter().all(|v| v.is_finite()) || b.is_empty() {
        return 0.0;
    }
    let (r, c) = equilibrate(b);
    let s =
        DMatrix::from_fn(b.nrows(), b.ncols(), |i, k| b[(i, k)] * r[i] * c[k]).singular_values();
    let top = s.max();
    if top > 0.0 { s.min() / top } else { 0.0 }
}

/// Numerical rank of `b` (singular values above [`RANK_REL_TOL`] times the largest).
fn rank(b: &DMatrix<f64>) -> usize {
    if !b.iter().all(|v| v.is_finite()) || b.is_empty() {
        return 0;
    }
    let s = b.clone().singular_values();
    let top = s.max();
    s.iter()
        .filter(|v| **v > RANK_REL_TOL * top && top > 0.0)
        .count()
}

impl ExactLaw {
    /// The law of `sys` for the outputs `h_i(x)` (expressions in the states `Var(0..n)`, as
    /// `FlatSpec.outputs`) with the gains `gains[i] = (c_i0, .., c_i,k_i-1)`.
    ///
    /// # Errors
    /// [`FlatError::Exact`] with the condition of the module docs that fails, or the gains that
    /// do not match the relative degrees.
    pub fn new(sys: &System, outputs: &[Expr], gains: &[Vec<f64>]) -> Result<ExactLaw, FlatError> {
        let (n, m) = (sys.n(), sys.m());
        if outputs.len() != m || m == 0 {
            return Err(ExactError::Count {
                outputs: outputs.len(),
                inputs: m,
            }
            .into());
        }
        let mut rng = Rng::new(GENERIC_SEED, 0);
        let points: Vec<Vec<f64>> = (0..GENERIC_POINTS)
            .map(|_| generic_point(sys, 1, &mut rng))
            .collect();
        let (degrees, lower, top) = lie_derivatives(sys, outputs, &points)?;
        let xu: Vec<usize> = (0..n + m).collect();
        let top_dxu = jacobian_tape(&top, &xu);
        check_decoupling(&top_dxu, &degrees, n, m, &points)?;
        let sum: usize = degrees.iter().sum();
        if sum != n {
            return Err(ExactError::ZeroDynamics {
                degrees,
                sum,
                states: n,
            }
            .into());
        }
        check_gains(&degrees, gains)?;
        let offsets = degrees
            .iter()
            .scan(0, |acc, k| {
                let o = *acc;
                *acc += k;
                Some(o)
            })
            .collect();
        Ok(ExactLaw {
            n,
            m,
            offsets,
            gains: gains.to_vec(),
            coords_dx: jacobian_tape(&lower, &xu[..n]),
            coords: Tape::compile(&lower),
            top: Tape::compile(&top),
            top_dxu,
            f_dxu: jacobian_tape(&sys.f, &xu),
            degrees,
        })
    }

    /// The relative degrees `k_i`.
    pub fn degrees(&self) -> &[usize] {
        &self.degrees
    }

    /// The gains `c_ij`.
    pub fn gains(&self) -> &[Vec<f64>] {
        &self.gains
    }

    /// The largest relative degree: the reference jets must hold `y_r^(0..=max_degree)`.
    pub fn max_degree(&self) -> usize {
        self.degrees.iter().copied().max().unwrap_or(0)
    }

    /// The linearizing coordinates `xi(x) = (L^j h_i(x))`, output by output, `j < k_i`.
    pub fn coordinates(&self, x: &[f64]) -> Vec<f64> {
        self.coords.eval::<f64>(&self.padded(x))
    }

    /// `T = d xi / dx` at `x` (`n x n`, exact).
    pub fn coordinates_jacobian(&self, x: &[f64]) -> DMatrix<f64> {
        eval_matrix(&self.coords_dx, self.n, self.n, &self.padded(x))
    }

    /// The decoupling matrix `B = d (L^k h) / du` at `(x, u)` (`m x m`, exact).
    pub fn decoupling(&self, x: &[f64], u: &[f64]) -> DMatrix<f64> {
        let g = self.top_jacobian(x, u);
        g.columns(self.n, self.m).into_owned()
    }

    /// The block-diagonal companion matrix `C` of the error dynamics in `xi`: block `i` has ones
    /// on the superdiagonal and last row `(-c_i0, .., -c_i,k_i-1)`.
    pub fn companion(&self) -> DMatrix<f64> {
        let mut c = DMatrix::zeros(self.n, self.n);
        for (i, (&o, &k)) in self.offsets.iter().zip(&self.degrees).enumerate() {
            for j in 0..k {
                if j + 1 < k {
                    c[(o + j, o + j + 1)] = 1.0;
                }
                c[(o + k - 1, o + j)] = -self.gains[i][j];
            }
        }
        c
    }

    /// `x` followed by `m` zeros: every tape is evaluated in the layout `x ++ u`.
    fn padded(&self, x: &[f64]) -> Vec<f64> {
        let mut v: Vec<f64> = x.iter().take(self.n).copied().collect();
        v.resize(self.n + self.m, 0.0);
        v
    }

    fn xu(&self, x: &[f64], u: &[f64]) -> Vec<f64> {
        let mut v = self.padded(x);
        for (d, s) in v[self.n..].iter_mut().zip(u) {
            *d = *s;
        }
        v
    }

    fn top_jacobian(&self, x: &[f64], u: &[f64]) -> DMatrix<f64> {
        eval_matrix(&self.top_dxu, self.m, self.n + self.m, &self.xu(x, u))
    }

    /// `v_i = y_ri^(k_i) - sum_j c_ij (L^j h_i(x) - y_ri^(j))`; entries of `yr` beyond its
    /// length count as 0 (as [`crate::flat::model::padded_jet`]).
    pub fn virtual_input(&self, x: &[f64], yr: &[f64]) -> Vec<f64> {
        let xi = self.coordinates(x);
        let m = self.m;
        (0..m)
            .map(|i| {
                let y = |j: usize| yr.get(j * m + i).copied().unwrap_or(0.0);
                let k = self.degrees[i];
                let fb: f64 = (0..k)
                    .map(|j| self.gains[i][j] * (xi[self.offsets[i] + j] - y(j)))
                    .sum();
                y(k) - fb
            })
            .collect()
    }
}

/// The decoupling matrix has full rank at one of the generic points.
fn check_decoupling(
    top_dxu: &Tape,
    degrees: &[usize],
    n: usize,
    m: usize,
    points: &[Vec<f64>],
) -> Result<(), ExactError> {
    let mut best = 0;
    for p in points {
        let b = eval_matrix(top_dxu, m, n + m, p).columns(n, m).into_owned();
        if sigma_rel(&b) > RANK_REL_TOL {
            return Ok(());
        }
        best = best.max(rank(&b));
    }
    Err(ExactError::SingularDecoupling {
        degrees: degrees.to_vec(),
        rank: best,
        inputs: m,
        points: points.len(),
    })
}

fn check_gains(degrees: &[usize], gains: &[Vec<f64>]) -> Result<(), ExactError> {
    if gains.len() != degrees.len() {
        return Err(ExactError::GainCount {
            found: gains.len(),
            outputs: degrees.len(),
        });
    }
    for (i, (k, g)) in degrees.iter().zip(gains).enumerate() {
        if g.len() != *k {
            return Err(ExactError::Gains {
                output: i,
                degree: *k,
                found: g.len(),
            });
        }
    }
    Ok(())
}

/// `G = L^k h(x, u) - v`, the decoupling matrix `B` and the largest relative residual.
struct Residual {
    g: DVector<f64>,
    b: DMatrix<f64>,
    rel: f64,
    norm: f64,
}

impl ExactLaw {
    fn residual(&self, x: &[f64], v: &[f64], u: &[f64]) -> Residual {
        let xu = self.xu(x, u);
        let top = self.top.eval::<f64>(&xu);
        let b = self.top_jacobian(x, u).columns(self.n, self.m).into_owned();
        let g = DVector::from_fn(self.m, |i, _| top[i] - v[i]);
        let rel = (0..self.m)
            .map(|i| {
                let terms: f64 = (0..self.m).map(|j| (b[(i, j)] * u[j]).abs()).sum();
                let den = v[i].abs() + top[i].abs() + terms;
                if den > 0.0 {
                    g[i].abs() / den
                } else {
                    g[i].abs()
                }
            })
            .fold(0.0_f64, |a, r| {
                if r.is_finite() {
                    a.max(r)
                } else {
                    f64::INFINITY
                }
            });
        let norm = g.norm();
        Residual {
            g,
            b,
            rel,
            norm: if norm.is_finite() {
                norm
            } else {
                f64::INFINITY
            },
        }
    }

    /// The law's input at state `x` and time `t` (unused by the autonomous model; the law's
    /// time dependence is in `yr`): `v` from the reference output jet `yr` (`y_ri^(k)` at
    /// `k * m + i`, up to [`ExactLaw::max_degree`]), then `L^k h(x, u) = v` solved from
    /// `ur_guess` (the reference input, which selects the branch nearest the reference) by
    /// Newton, and by the damped iteration where Newton fails (see the module docs).
    pub fn input(&self, _t: f64, x: &[f64], yr: &[f64], ur_guess: &[f64]) -> ExactInput {
        let v = self.virtual_input(x, yr);
        let mut u: Vec<f64> = (0..self.m)
            .map(|j| ur_guess.get(j).copied().unwrap_or(0.0))
            .collect();
        let mut r = self.residual(x, &v, &u);
        let mut iterations = 0;
        while iterations < NEWTON_MAX_ITER && r.rel > NEWTON_REL_TOL {
            match self.newton_step(x, &v, &u, &r) {
                Some((un, rn)) => (u, r) = (un, rn),
                None => break,
            }
            iterations += 1;
        }
        let damped = r.rel > NEWTON_REL_TOL;
        if damped {
            let (it, un, rn) = self.damped(x, &v, u, r);
            iterations += it;
            (u, r) = (un, rn);
        }
        ExactInput {
            u,
            converged: r.rel <= NEWTON_REL_TOL,
            residual: r.rel,
            iterations,
            damped,
        }
    }

    /// One Newton step with step halving on `|G|`; `None` when `B` is singular or no halving
    /// decreases `|G|`.
    fn newton_step(
        &self,
        x: &[f64],
        v: &[f64],
        u: &[f64],
        r: &Residual,
    ) -> Option<(Vec<f64>, Residual)> {
        let step = r.b.clone().lu().solve(&r.g)?;
        if !step.iter().all(|s| s.is_finite()) {
            return None;
        }
        let mut lambda = 1.0;
        for _ in 0..=LINE_SEARCH_HALVINGS {
            let un: Vec<f64> = u.iter().zip(&step).map(|(a, s)| a - lambda * s).collect();
            let rn = self.residual(x, v, &un);
            if rn.norm < r.norm || rn.rel <= NEWTON_REL_TOL {
                return Some((un, rn));
            }
            lambda *= 0.5;
        }
        None
    }

    /// The damped least-squares iteration from `u`: `(iterations, best u, its residual)`.
    fn damped(
        &self,
        x: &[f64],
        v: &[f64],
        mut u: Vec<f64>,
        mut r: Residual,
    ) -> (usize, Vec<f64>, Residual) {
        let scale = r.b.norm_squared();
        let scale = if scale.is_finite() && scale > 0.0 {
            scale
        } else {
            1.0
        };
        let mut mu = LM_MU0 * scale;
        let mut it = 0;
        while it < LM_MAX_ITER && r.rel > NEWTON_REL_TOL && mu <= LM_MU_MAX * scale {
            it += 1;
            let Some(step) = damped_inverse(&r.b, mu.sqrt()).map(|d| d * &r.g) else {
                mu *= LM_FACTOR;
                continue;
            };
            let un: Vec<f64> = u.iter().zip(&step).map(|(a, s)| a - s).collect();
            let rn = self.residual(x, v, &un);
            if rn.norm < r.norm {
                (u, r) = (un, rn);
                mu /= LM_FACTOR;
            } else {
                mu *= LM_FACTOR;
            }
        }
        (it, u, r)
    }

    /// The linearized error dynamics `A = df/dx + df/du du/dx` at `(x_r, u_r)`, with
    /// `du/dx = -B^{-1} (d L^k h / dx + K d xi / dx)` (implicit function theorem on
    /// `G(x, u) = L^k h(x, u) - v(x)`, `K` the gains in the layout of `xi`), all derivatives
    /// exact. `t` and `yr` do not enter (`dv/dx` does not depend on the reference). Where `B` is
    /// singular at `(x_r, u_r)` the implicit function theorem does not apply and every entry is
    /// NaN. See the module docs for its relation to [`ExactLaw::companion`].
    pub fn linearization(&self, _t: f64, xr: &[f64], ur: &[f64], _yr: &[f64]) -> DMatrix<f64> {
        let (n, m) = (self.n, self.m);
        let gj = self.top_jacobian(xr, ur);
        let t = self.coordinates_jacobian(xr);
        let mut gx = gj.columns(0, n).into_owned();
        for i in 0..m {
            for j in 0..self.degrees[i] {
                let row = t.row(self.offsets[i] + j) * self.gains[i][j];
                let updated = gx.row(i) + row;
                gx.set_row(i, &updated);
            }
        }
        let b = gj.columns(n, m).into_owned();
        let Some(dudx) = b.lu().solve(&gx) else {
            return DMatrix::from_element(n, n, f64::NAN);
        };
        let fj = eval_matrix(&self.f_dxu, n, n + m, &self.xu(xr, ur));
        fj.columns(0, n).into_owned() - fj.columns(n, m) * dudx
    }
}

/// Simulate the closed loop with the exact law from each initial error (the runs, scales and
/// stop rule of [`tracking_outcome_with`]): at each evaluation the reference inversion at `t`
/// gives the guess `u_r` and the reference jet its derivatives up to the law's relative
/// degrees. Where the law's solve does not converge the best iterate is applied.
pub fn exact_tracking_outcome(
    sys: &System,
    p: &Prolongation,
    r: &ReferenceSpec,
    law: &ExactLaw,
    initial_errors: &[Vec<f64>],
    reference: &ReferenceOutcome,
) -> TrackingOutcome {
    let (n, m) = (sys.n(), sys.m());
    let tape = Tape::compile(&r.outputs);
    let jorder = law.max_degree().max(p.order());
    let input = |x: &[f64], t: f64| -> Vec<f64> {
        let zr = reference_at(p, &tape, reference, t);
        let y = reference_jet(&tape, t, jorder);
        law.input(t, x, &y, &zr[n..n + m]).u
    };
    tracking_outcome_with(sys, reference, initial_errors, &input)
}

/// The exact law at zero error at every grid time of `reference` (as
/// [`crate::flat::model::law_at_reference`]): the defect `f(x_r, law(x_r)) - f(x_r, u_r)` and
/// the linearized error dynamics [`ExactLaw::linearization`] at `(x_r, law(x_r))`.
pub fn exact_law_at_reference(
    sys: &System,
    p: &Prolongation,
    r: &ReferenceSpec,
    law: &ExactLaw,
    reference: &ReferenceOutcome,
) -> Vec<LawAtReference> {
    let (n, m) = (sys.n(), sys.m());
    let tape = Tape::compile(&r.outputs);
    let jorder = law.max_degree().max(p.order());
    reference
        .times
        .iter()
        .zip(&reference.unknowns)
        .map(|(&t, z)| {
            let y = reference_jet(&tape, t, jorder);
            let (xr, ur) = (&z[..n], &z[n..n + m]);
            let u = law.input(t, xr, &y, ur).u;
            let f = sys.eval(xr, &u);
            let fr = sys.eval(xr, ur);
            LawAtReference {
                t,
                defect: f.iter().zip(&fr).map(|(a, b)| a - b).collect(),
                jacobian: law.linearization(t, xr, &u, &y),
            }
        })
        .collect()
}
