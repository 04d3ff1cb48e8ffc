//! The model's own flat map: states and inputs recovered from flat outputs and their
//! derivatives by Newton on the prolonged equations.
//!
//! For a system `x' = f(x, u)` (n states, m inputs) and outputs `y = h(x)` (m of them), the
//! prolonged equations of order `K` are
//!
//! ```text
//! y^(k) = D^k h,  k = 0..=K,    D e = sum_i (de/dx_i) f_i(x, u) + sum_{l,j} (de/du_j^(l)) u_j^(l+1)
//! ```
//!
//! in the unknowns `z = (x, u, u', ..., u^(K-1))`, built **symbolically** ([`crate::expr`]) so that
//! their Jacobian is exact. The order `K` is *found*: the smallest `K` for which, at a generic
//! point, the Jacobian `J = [A | B]` (`A`: columns of `x` and `u`, `B`: of the input
//! derivatives) has full row rank `m (K + 1)` (the output jets are free: the outputs are
//! differentially independent) and `rank J = n + m + rank B` (no direction of `(x, u)` lies in
//! its kernel: the output jets determine `x` and `u`). A maximal set of columns of `B`
//! independent modulo `A` is then kept (greedy, highest derivative first), which makes the
//! system square: the [`Prolongation`] has as many unknowns as equations, and its inversion at an
//! output jet is ordinary Newton ([`Prolongation::solve`]). Input derivatives not kept do not
//! influence the output jets up to order `K` (modulo the kept ones) and are fixed at 0.
//!
//! Regularity is decided on the Jacobian after a fixed diagonal equilibration (rows and columns
//! scaled to unit 2-norm, alternately, [`EQUILIBRATION_ROUNDS`] times): rescaling a state or
//! input by a constant factor rescales a column of `J`, rescaling an output a block of rows,
//! and equilibration removes both, so the decision (`sigma_min / sigma_max` against
//! [`RANK_REL_TOL`]) does not depend on units. The *signed* quantity
//! [`Prolongation::det_scaled`] (the determinant of the square Jacobian with the scaling fixed
//! once at a generic point) is smooth along a smooth branch of solutions and vanishes exactly at
//! its singular points; its roots in time are the singular times of a reference
//! ([`crate::flat::model`]).
//!
//! ```
//! use nlcheck::expr::Expr;
//! use nlcheck::flat::inversion::Prolongation;
//! use nlcheck::scalar::Scalar;
//! use nlcheck::system::System;
//! // Unicycle x' = v cos(theta), y' = v sin(theta), theta' = omega; outputs (x, y).
//! let v = Expr::vars(0, 5);
//! let f = vec![v[3].clone() * v[2].cos(), v[3].clone() * v[2].sin(), v[4].clone()];
//! let sys = System::new("unicycle", vec!["x".into(), "y".into(), "theta".into()],
//!                       vec!["v".into(), "omega".into()], f);
//! let p = Prolongation::new(&sys, &[v[0].clone(), v[1].clone()], 0).unwrap();
//! assert_eq!(p.order(), 2); // (x, y, x', y', x'', y'') determine (x, y, theta, v, omega)
//! // Output jet of a run with theta = 0.3, v = 2, omega = 0.5, v' = 0: y_i^(k), k = 0..=2.
//! let z = [1.0, -1.0, 0.3, 2.0, 0.5, 0.0];
//! let jet = p.forward(&z);
//! let sol = p.solve(&jet, &[0.0, 0.0, 0.0, 1.0, 0.0, 0.0]).unwrap();
//! assert!((sol.z[2] - 0.3).abs() < 1e-10 && (sol.z[3] - 2.0).abs() < 1e-10);
//! ```

use nalgebra::{DMatrix, DVector};

use crate::expr::{Expr, Tape};
use crate::rng::Rng;
use crate::system::System;

/// Relative size (to the largest singular value, after equilibration) below which a singular
/// value counts as zero. The Jacobian is exact up to rounding (~1e-15 relative); 1e-8
/// (about `sqrt(f64::EPSILON)`) is the classical threshold separating rounding from genuine
/// small singular values, and a sampled jet is classed singular only within that relative
/// distance of the singular set.
pub const RANK_REL_TOL: f64 = 1e-8;
/// Rounds of alternate row/column 2-norm equilibration (Sinkhorn-Knopp on `|J|^2`): the scaling
/// converges geometrically; 12 rounds bring it within a few percent, far inside the margin of
/// the rank tolerance.
pub const EQUILIBRATION_ROUNDS: usize = 12;
/// Newton stops when every equation's residual is below this fraction of the magnitude of its
/// terms (`|Y_i| + sum_j |J_ij z_j|`): relative, so independent of units; 1e-11 is a thousand
/// times the rounding of the equations' evaluation.
pub const NEWTON_REL_TOL: f64 = 1e-11;
/// Newton iterations before giving up.
pub const NEWTON_MAX_ITER: usize = 60;
/// Random generic points tried when deciding the order (the rank of an analytic matrix is
/// maximal on an open dense set, so full rank at one point shows the generic rank; several
/// points guard against hitting the singular set).
pub const GENERIC_POINTS: usize = 6;

/// Why the prolongation could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum InversionError {
    #[error("{outputs} outputs for {inputs} inputs: flat outputs have one component per input")]
    Count { outputs: usize, inputs: usize },
    #[error(
        "the outputs' derivatives are not independent: at {points} random points the prolonged Jacobian of order {order} has rank {rank} < {rows}, so the outputs satisfy a differential relation and are not flat"
    )]
    Dependent {
        order: usize,
        rank: usize,
        rows: usize,
        points: usize,
    },
    #[error(
        "up to order {max_order} the outputs and their derivatives do not determine the states and inputs (the kernel of the prolonged Jacobian always meets the (x, u) directions, at {points} random points)"
    )]
    NotFound { max_order: usize, points: usize },
    #[error("the output jet has {found} entries, expected {expected}")]
    Jet { found: usize, expected: usize },
}

/// The square prolonged equations of a system and its outputs (see the module docs).
#[derive(Clone, Debug)]
pub struct Prolongation {
    n: usize,
    m: usize,
    order: usize,
    /// Variable index (in the layout `x`, `u^(0)`, `u^(1)`, ...) of each unknown.
    unknowns: Vec<usize>,
    /// Equation `k * m + i` is `y_i^(k)`, in the variables of the layout.
    equations: Vec<Expr>,
    /// Compiled equations in the unknowns.
    f_tape: Tape,
    /// Compiled Jacobian (row-major, `rows x rows`) in the unknowns.
    j_tape: Tape,
    row_scale: Vec<f64>,
    col_scale: Vec<f64>,
    /// The generic point where the scaling was fixed (unknowns).
    generic: Vec<f64>,
}

/// One inversion.
#[derive(Clone, Debug)]
pub struct Solution {
    /// The unknowns: `x` (first n), `u` (next m), then the kept input derivatives.
    pub z: Vec<f64>,
    /// Largest relative residual of the equations (see [`NEWTON_REL_TOL`]).
    pub residual: f64,
    pub iterations: usize,
}

/// Newton did not converge.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "Newton on the prolonged equations did not converge (relative residual {residual:e} after {iterations} iterations)"
)]
pub struct NoConvergence {
    pub residual: f64,
    pub iterations: usize,
}

/// Layout index of `u_j^(l)`.
fn u_index(n: usize, m: usize, l: usize, j: usize) -> usize {
    n + l * m + j
}

/// `D e` with input derivatives up to `u^(top)` available (`u^(top)` must not occur in `e`).
pub(super) fn total_derivative(e: &Expr, f: &[Expr], n: usize, m: usize, top: usize) -> Expr {
    let mut d = Expr::zero();
    for (i, fi) in f.iter().enumerate() {
        let p = e.diff(i);
        if !p.is_zero() {
            d = Expr::add(d, Expr::mul(p, fi.clone()));
        }
    }
    for l in 0..top {
        for j in 0..m {
            let p = e.diff(u_index(n, m, l, j));
            if !p.is_zero() {
                d = Expr::add(d, Expr::mul(p, Expr::var(u_index(n, m, l + 1, j))));
            }
        }
    }
    d
}

/// The prolonged output equations `y^(0..=order)` (index `k * p + i`) in the layout
/// `x, u^(0), ..., u^(order-1)` (there is always at least `u^(0)`).
pub fn prolonged_outputs(sys: &System, outputs: &[Expr], order: usize) -> Vec<Expr> {
    let (n, m) = (sys.n(), sys.m());
    let mut eqs: Vec<Expr> = outputs.to_vec();
    let mut last: Vec<Expr> = outputs.to_vec();
    for k in 1..=order {
        last = last
            .iter()
            .map(|e| total_derivative(e, &sys.f, n, m, k - 1))
            .collect();
        eqs.extend(last.iter().cloned());
    }
    eqs
}

/// Sinkhorn-Knopp equilibration: `(row, col)` scales with `diag(row) J diag(col)` of unit
/// row and column 2-norms (approximately; zero rows and columns keep scale 1).
pub fn equilibrate(j: &DMatrix<f64>) -> (Vec<f64>, Vec<f64>) {
    let (r, c) = (j.nrows(), j.ncols());
    let mut row = vec![1.0; r];
    let mut col = vec![1.0; c];
    for _ in 0..EQUILIBRATION_ROUNDS {
        for (i, ri) in row.iter_mut().enumerate() {
            let s: f64 = (0..c).map(|k| (j[(i, k)] * *ri * col[k]).powi(2)).sum();
            if s > 0.0 && s.is_finite() {
                *ri /= s.sqrt();
            }
        }
        for (k, ck) in col.iter_mut().enumerate() {
            let s: f64 = (0..r).map(|i| (j[(i, k)] * row[i] * *ck).powi(2)).sum();
            if s > 0.0 && s.is_finite() {
                *ck /= s.sqrt();
            }
        }
    }
    (row, col)
}

/// Numerical rank (singular values above [`RANK_REL_TOL`] times the largest).
fn rank(a: &DMatrix<f64>) -> usize {
    if a.ncols() == 0 || a.nrows() == 0 {
        return 0;
    }
    let s = a.clone().singular_values();
    let top = s.max();
    if !(top > 0.0 && top.is_finite()) {
        return 0;
    }
    s.iter().filter(|v| **v > RANK_REL_TOL * top).count()
}

fn scaled(j: &DMatrix<f64>, row: &[f64], col: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(j.nrows(), j.ncols(), |i, k| j[(i, k)] * row[i] * col[k])
}

/// A random point of the layout `x, u^(0), ..., u^(top-1)`: `x` in the sampling box, `u` in
/// `u_e + [-1, 1]`, derivatives in `[-1, 1]`.
pub fn generic_point(sys: &System, top: usize, rng: &mut Rng) -> Vec<f64> {
    let (n, m) = (sys.n(), sys.m());
    let mut z: Vec<f64> = (0..n)
        .map(|i| rng.range(sys.sample_low[i], sys.sample_high[i]))
        .collect();
    for l in 0..top.max(1) {
        for j in 0..m {
            let c = if l == 0 { sys.u_eq[j] } else { 0.0 };
            z.push(c + rng.range(-1.0, 1.0));
        }
    }
    z
}

/// The Jacobian of `eqs` (rows) in the given variables (columns), compiled row-major.
pub(super) fn jacobian_tape(eqs: &[Expr], vars: &[usize]) -> Tape {
    let cols: Vec<Expr> = eqs
        .iter()
        .flat_map(|e| vars.iter().map(move |&v| e.diff(v)))
        .collect();
    Tape::compile(&cols)
}

pub(super) fn eval_matrix(tape: &Tape, rows: usize, cols: usize, point: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, &tape.eval::<f64>(point))
}

impl Prolongation {
    /// Build the square prolonged equations of the smallest order that determines `x` and `u`
    /// (`outputs` in the states `Var(0..n)`), searching orders `0..=n + 1`; `seed` draws the
    /// generic points.
    ///
    /// # Errors
    /// [`InversionError::Count`] unless there are m outputs; [`InversionError::Dependent`] when
    /// the output jets are constrained; [`InversionError::NotFound`] when no order up to
    /// `n + 1` determines the states and inputs.
    pub fn new(sys: &System, outputs: &[Expr], seed: u64) -> Result<Self, InversionError> {
        let (n, m) = (sys.n(), sys.m());
        if outputs.len() != m || m == 0 {
            return Err(InversionError::Count {
                outputs: outputs.len(),
                inputs: m,
            });
        }
        let max_order = n + 1;
        let mut rng = Rng::new(seed ^ 0xf1a7_1a7e, 12);
        for order in 0..=max_order {
            let eqs = prolonged_outputs(sys, outputs, order);
            let top = order.max(1);
            let all: Vec<usize> = (0..n + m * top).collect();
            let rows = eqs.len();
            let jt = jacobian_tape(&eqs, &all);
            let mut dependent = 0;
            for _ in 0..GENERIC_POINTS {
                let point = generic_point(sys, top, &mut rng);
                let j = eval_matrix(&jt, rows, all.len(), &point);
                if !j.iter().all(|v| v.is_finite()) {
                    continue;
                }
                let (rs, cs) = equilibrate(&j);
                let js = scaled(&j, &rs, &cs);
                let rank_j = rank(&js);
                if rank_j < rows {
                    dependent += 1;
                    continue;
                }
                let b = js.columns(n + m, js.ncols() - n - m).into_owned();
                if rank_j != n + m + rank(&b) {
                    continue;
                }
                if let Some(p) = Self::square(sys, &eqs, order, &point, &js) {
                    return Ok(p);
                }
            }
            if dependent == GENERIC_POINTS {
                let point = generic_point(sys, top, &mut rng);
                let j = eval_matrix(&jt, rows, all.len(), &point);
                let (rs, cs) = equilibrate(&j);
                return Err(InversionError::Dependent {
                    order,
                    rank: rank(&scaled(&j, &rs, &cs)),
                    rows,
                    points: GENERIC_POINTS,
                });
            }
        }
        Err(InversionError::NotFound {
            max_order,
            points: GENERIC_POINTS,
        })
    }

    /// Keep `x`, `u` and a maximal set of input-derivative columns independent of the kept
    /// ones (greedy), then compile.
    fn square(
        sys: &System,
        eqs: &[Expr],
        order: usize,
        point: &[f64],
        js: &DMatrix<f64>,
    ) -> Option<Self> {
        let (n, m) = (sys.n(), sys.m());
        let mut keep: Vec<usize> = (0..n + m).collect();
        let mut extra: Vec<usize> = Vec::new();
        let mut r = rank(&js.columns(0, n + m).into_owned());
        // Highest derivatives first: the top derivative of an input that reaches the jets enters
        // linearly (through the decoupling coefficients), while a lower one may enter only through
        // a combination that also holds a higher one (PVTOL: u1'' - 2 eps theta' u2'), whose
        // choice would add a spurious singular set (theta' = 0).
        for c in (n + m..js.ncols()).rev() {
            if keep.len() + extra.len() == eqs.len() {
                break;
            }
            let mut trial = keep.clone();
            trial.extend(extra.iter().copied());
            trial.push(c);
            let sub = DMatrix::from_fn(js.nrows(), trial.len(), |i, k| js[(i, trial[k])]);
            let rt = rank(&sub);
            if rt > r {
                extra.push(c);
                r = rt;
            }
        }
        extra.sort_unstable();
        keep.extend(extra);
        if keep.len() != eqs.len() {
            return None;
        }
        // Unknowns not kept are fixed at 0: substitute them away.
        let top = order.max(1);
        let dropped: Vec<(usize, Expr)> = (n + m..n + m * top)
            .filter(|v| !keep.contains(v))
            .map(|v| (v, Expr::zero()))
            .collect();
        let eqs: Vec<Expr> = eqs.iter().map(|e| e.substitute(&dropped)).collect();
        // Renumber the kept variables 0..N.
        let renum: Vec<(usize, Expr)> = keep
            .iter()
            .enumerate()
            .map(|(k, &v)| (v, Expr::var(k)))
            .collect();
        let local: Vec<Expr> = eqs.iter().map(|e| e.substitute(&renum)).collect();
        let nk = keep.len();
        let jac: Vec<Expr> = local
            .iter()
            .flat_map(|e| (0..nk).map(move |k| e.diff(k)))
            .collect();
        let generic: Vec<f64> = keep.iter().map(|&v| point[v]).collect();
        let j_tape = Tape::compile(&jac);
        let jg = DMatrix::from_row_slice(nk, nk, &j_tape.eval::<f64>(&generic));
        let (row_scale, col_scale) = equilibrate(&jg);
        Some(Prolongation {
            n,
            m,
            order,
            unknowns: keep,
            equations: eqs,
            f_tape: Tape::compile(&local),
            j_tape,
            row_scale,
            col_scale,
            generic,
        })
    }

    /// The number of output derivatives used: `y^(0..=order)`.
    pub fn order(&self) -> usize {
        self.order
    }
    pub fn n_states(&self) -> usize {
        self.n
    }
    pub fn n_inputs(&self) -> usize {
        self.m
    }
    /// Number of unknowns (= equations = `m (order + 1)`).
    pub fn dim(&self) -> usize {
        self.unknowns.len()
    }
    /// The kept input derivatives, as `(l, j)`: `u_j^(l)`, in the order of the unknowns after
    /// `x` and `u`.
    pub fn kept_derivatives(&self) -> Vec<(usize, usize)> {
        self.unknowns[self.n + self.m..]
            .iter()
            .map(|&v| ((v - self.n) / self.m, (v - self.n) % self.m))
            .collect()
    }
    /// The prolonged equations in the layout variables (`Var(k * m + i)` ... see
    /// [`prolonged_outputs`]; variables not kept are already 0).
    pub fn equations(&self) -> &[Expr] {
        &self.equations
    }
    /// A generic point (unknowns) where the scaling was fixed.
    pub fn generic_point(&self) -> &[f64] {
        &self.generic
    }

    /// The output jet `[y_0, .., y_{m-1}, y_0', ...]` (index `k * m + i`) of the unknowns `z`.
    pub fn forward(&self, z: &[f64]) -> Vec<f64> {
        self.f_tape.eval::<f64>(z)
    }

    /// The Jacobian of [`Prolongation::forward`] at `z`.
    pub fn jacobian(&self, z: &[f64]) -> DMatrix<f64> {
        let d = self.dim();
        DMatrix::from_row_slice(d, d, &self.j_tape.eval::<f64>(z))
    }

    /// `sigma_min / sigma_max` of the Jacobian at `z` with the scaling fixed at the generic
    /// point (unit-invariant: a change of units is a diagonal scaling, which the fixed
    /// equilibration absorbs; a scaling recomputed at `z` would hide a column that vanishes
    /// as a whole at a singular point).
    pub fn sigma_rel(&self, z: &[f64]) -> f64 {
        let j = self.jacobian(z);
        if !j.iter().all(|v| v.is_finite()) {
            return 0.0;
        }
        let s = scaled(&j, &self.row_scale, &self.col_scale).singular_values();
        let top = s.max();
        if top > 0.0 { s.min() / top } else { 0.0 }
    }

    /// Per unknown, the first-order bound on its error that the solver's stopping rule leaves:
    /// a solution of [`Prolongation::solve`] has `|F_i(z) - Y_i| <= NEWTON_REL_TOL s_i` (`s_i`
    /// the denominator of [`Prolongation::rel_residual`]), so `|dz_j| <= sum_i |J^-1_ji|
    /// NEWTON_REL_TOL s_i`. Unit-consistent (each entry in the unknown's own unit); infinite
    /// where the Jacobian is singular.
    pub fn resolution(&self, jet: &[f64], z: &[f64]) -> Vec<f64> {
        let j = self.jacobian(z);
        let d = self.dim();
        let Some(inv) = j
            .clone()
            .try_inverse()
            .filter(|a| a.iter().all(|v| v.is_finite()))
        else {
            return vec![f64::INFINITY; d];
        };
        let s: Vec<f64> = (0..d)
            .map(|i| {
                let terms: f64 = (0..d).map(|k| (j[(i, k)] * z[k]).abs()).sum();
                jet.get(i).map_or(0.0, |y| y.abs()) + terms + 1.0 / self.row_scale[i]
            })
            .collect();
        (0..d)
            .map(|r| {
                (0..d)
                    .map(|i| inv[(r, i)].abs() * NEWTON_REL_TOL * s[i])
                    .sum()
            })
            .collect()
    }

    /// Largest `|a_k - b_k|` in the equilibrated units of the unknowns (each divided by its
    /// column scale at the generic point): unit-invariant.
    pub fn scaled_gap(&self, a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .zip(&self.col_scale)
            .map(|((x, y), c)| (x - y).abs() / c)
            .fold(0.0, f64::max)
    }

    /// Regular at `z`: `sigma_rel(z) > RANK_REL_TOL`.
    pub fn is_regular(&self, z: &[f64]) -> bool {
        self.sigma_rel(z) > RANK_REL_TOL
    }

    /// The determinant of the Jacobian at `z` with the scaling fixed at the generic point:
    /// smooth along a smooth branch of solutions, zero exactly where the Jacobian is singular.
    pub fn det_scaled(&self, z: &[f64]) -> f64 {
        scaled(&self.jacobian(z), &self.row_scale, &self.col_scale).determinant()
    }

    /// Largest relative residual `|F_i(z) - Y_i| / (|Y_i| + sum_j |J_ij z_j| + 1/r_i)` (`fz = F(z)`,
    /// `j` the Jacobian at `z`).
    pub fn rel_residual(&self, fz: &[f64], jet: &[f64], j: &DMatrix<f64>, z: &[f64]) -> f64 {
        let rows: Vec<f64> = (0..j.nrows())
            .flat_map(|i| (0..j.ncols()).map(move |k| j[(i, k)]))
            .collect();
        self.rel_residual_rows(fz, jet, &rows, z)
    }

    /// [`Prolongation::rel_residual`] with the Jacobian row-major in a slice.
    fn rel_residual_rows(&self, fz: &[f64], jet: &[f64], j: &[f64], z: &[f64]) -> f64 {
        let d = z.len();
        (0..fz.len())
            .map(|i| {
                let terms: f64 = (0..d).map(|k| (j[i * d + k] * z[k]).abs()).sum();
                // 1 / row_scale: the size of the equation's change for a unit (equilibrated) move
                // of the unknowns, in the equation's own units, so that a row whose terms all
                // vanish at z (a zero derivative) is not judged against rounding alone.
                let s = jet[i].abs() + terms + 1.0 / self.row_scale[i];
                let r = (fz[i] - jet[i]).abs();
                if s > 0.0 { r / s } else { r }
            })
            .fold(0.0, f64::max)
    }

    /// Newton (with backtracking on the scaled residual, and a least-squares step where the
    /// Jacobian is singular) from `guess` to the unknowns whose output jet is `jet`.
    ///
    /// # Errors
    /// [`NoConvergence`] when the residual stays above [`NEWTON_REL_TOL`]; a jet of the wrong
    /// length is reported the same way (residual infinite).
    pub fn solve(&self, jet: &[f64], guess: &[f64]) -> Result<Solution, NoConvergence> {
        let d = self.dim();
        if jet.len() != d || guess.len() != d {
            return Err(NoConvergence {
                residual: f64::INFINITY,
                iterations: 0,
            });
        }
        let mut z = guess.to_vec();
        let norm = |fz: &[f64]| -> f64 {
            (0..d)
                .map(|i| ((fz[i] - jet[i]) * self.row_scale[i]).powi(2))
                .sum::<f64>()
        };
        // caller-free buffers: one register file, the values at z and at a trial, the Jacobian
        let mut regs = Vec::new();
        let (mut fz, mut ft, mut jv) = (vec![0.0; d], vec![0.0; d], vec![0.0; d * d]);
        let mut trial = vec![0.0; d];
        self.f_tape.eval_f64(&z, &mut regs, &mut fz);
        let mut res = f64::INFINITY;
        for it in 0..NEWTON_MAX_ITER {
            self.j_tape.eval_f64(&z, &mut regs, &mut jv);
            if !(fz.iter().all(|v| v.is_finite()) && jv.iter().all(|v| v.is_finite())) {
                break;
            }
            res = self.rel_residual_rows(&fz, jet, &jv, &z);
            if res <= NEWTON_REL_TOL {
                return Ok(Solution {
                    z,
                    residual: res,
                    iterations: it,
                });
            }
            let j = DMatrix::from_row_slice(d, d, &jv);
            let rhs = DVector::from_fn(d, |i, _| (jet[i] - fz[i]) * self.row_scale[i]);
            let js = || scaled(&j, &self.row_scale, &self.col_scale);
            let step = match js().lu().solve(&rhs) {
                Some(s) if s.iter().all(|v| v.is_finite()) => s,
                _ => js()
                    .svd(true, true)
                    .solve(&rhs, RANK_REL_TOL)
                    .unwrap_or_else(|_| DVector::zeros(d)),
            };
            let n0 = norm(&fz);
            let mut lambda = 1.0;
            let mut accepted = false;
            for _ in 0..30 {
                for k in 0..d {
                    trial[k] = z[k] + lambda * step[k] * self.col_scale[k];
                }
                self.f_tape.eval_f64(&trial, &mut regs, &mut ft);
                let nt = norm(&ft);
                if nt.is_finite() && nt < n0 {
                    std::mem::swap(&mut z, &mut trial);
                    std::mem::swap(&mut fz, &mut ft);
                    accepted = true;
                    break;
                }
                lambda *= 0.5;
            }
            if !accepted {
                break;
            }
        }
        let j = self.jacobian(&z);
        let last = self.rel_residual(&fz, jet, &j, &z);
        if last <= NEWTON_REL_TOL {
            return Ok(Solution {
                z,
                residual: last,
                iterations: NEWTON_MAX_ITER,
            });
        }
        Err(NoConvergence {
            residual: if last.is_finite() { last } else { res },
            iterations: NEWTON_MAX_ITER,
        })
    }

    /// A random point of the unknowns (see [`generic_point`]).
    pub fn random_unknowns(&self, sys: &System, rng: &mut Rng) -> Vec<f64> {
        let p = generic_point(sys, self.order.max(1), rng);
        self.unknowns.iter().map(|&v| p[v]).collect()
    }
}
