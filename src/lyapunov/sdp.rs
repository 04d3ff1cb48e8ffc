//! A small modelling layer for semidefinite programs, solved with Clarabel.
//!
//! Variables are scalars; a symmetric matrix variable is a block of scalars (its upper
//! triangle). Constraints are stated on affine expressions: [`LinExpr`] (scalar) and
//! [`SymExpr`] (symmetric matrix whose entries are [`LinExpr`]s), so callers write
//! `sdp.psd(&(p.expr() - SymExpr::identity(n, margin)))` and never compute an index. The
//! packing into Clarabel's `PSDTriangleConeT` is [`crate::lyapunov::svec`]'s.
//!
//! A solver answer is a floating-point vector, never a certificate: callers validate it (see
//! [`crate::lyapunov::exact`]). [`SdpStatus::Solved`] is the only status callers may treat as a
//! solution; every other status must become `inconclusive`.

use super::svec::{svec_index, svec_len, svec_scale};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::DMatrix;
use std::collections::BTreeMap;

/// An affine scalar expression `constant + sum coef_k x_k`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LinExpr {
    pub terms: BTreeMap<usize, f64>,
    pub constant: f64,
}

impl LinExpr {
    /// The constant `c`.
    pub fn constant(c: f64) -> Self {
        LinExpr {
            terms: BTreeMap::new(),
            constant: c,
        }
    }
    /// The variable `x_k`.
    pub fn var(k: usize) -> Self {
        let mut e = LinExpr::default();
        e.terms.insert(k, 1.0);
        e
    }
    /// `self += c x_k`.
    pub fn add_term(&mut self, k: usize, c: f64) {
        *self.terms.entry(k).or_insert(0.0) += c;
    }
    /// `self += c other`.
    pub fn add_scaled(&mut self, other: &LinExpr, c: f64) {
        for (&k, &v) in &other.terms {
            self.add_term(k, c * v);
        }
        self.constant += c * other.constant;
    }
    /// `c self`.
    pub fn scaled(&self, c: f64) -> LinExpr {
        let mut e = LinExpr::default();
        e.add_scaled(self, c);
        e
    }
    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.constant + self.terms.iter().map(|(&k, &c)| c * x[k]).sum::<f64>()
    }
}

impl std::ops::Add<&LinExpr> for &LinExpr {
    type Output = LinExpr;
    fn add(self, rhs: &LinExpr) -> LinExpr {
        let mut e = self.clone();
        e.add_scaled(rhs, 1.0);
        e
    }
}

impl std::ops::Sub<&LinExpr> for &LinExpr {
    type Output = LinExpr;
    fn sub(self, rhs: &LinExpr) -> LinExpr {
        let mut e = self.clone();
        e.add_scaled(rhs, -1.0);
        e
    }
}

/// An affine symmetric-matrix expression; entries are stored for `i <= j`.
#[derive(Clone, Debug, PartialEq)]
pub struct SymExpr {
    n: usize,
    upper: Vec<LinExpr>,
}

impl SymExpr {
    /// The n x n zero matrix.
    pub fn zeros(n: usize) -> Self {
        SymExpr {
            n,
            upper: vec![LinExpr::default(); svec_len(n)],
        }
    }
    /// `c I`.
    pub fn identity(n: usize, c: f64) -> Self {
        let mut e = SymExpr::zeros(n);
        for i in 0..n {
            e.upper[svec_index(i, i)].constant = c;
        }
        e
    }
    /// The constant matrix `m` (its symmetric part).
    pub fn constant(m: &DMatrix<f64>) -> Self {
        let n = m.nrows();
        let mut e = SymExpr::zeros(n);
        for j in 0..n {
            for i in 0..=j {
                e.upper[svec_index(i, j)].constant = 0.5 * (m[(i, j)] + m[(j, i)]);
            }
        }
        e
    }
    /// Dimension n.
    pub fn dim(&self) -> usize {
        self.n
    }
    /// Entry `(i, j)` (either order).
    pub fn get(&self, i: usize, j: usize) -> &LinExpr {
        &self.upper[svec_index(i, j)]
    }
    /// Mutable entry `(i, j)` (either order; both are the same entry).
    pub fn get_mut(&mut self, i: usize, j: usize) -> &mut LinExpr {
        &mut self.upper[svec_index(i, j)]
    }
    /// `self + c other`.
    pub fn plus_scaled(&self, other: &SymExpr, c: f64) -> SymExpr {
        assert_eq!(self.n, other.n, "SymExpr dimensions differ");
        let mut e = self.clone();
        for (a, b) in e.upper.iter_mut().zip(&other.upper) {
            a.add_scaled(b, c);
        }
        e
    }
    /// `c self`.
    pub fn scaled(&self, c: f64) -> SymExpr {
        SymExpr::zeros(self.n).plus_scaled(self, c)
    }
    /// `A^T S + S A` for a constant square `A` (the Lyapunov operator).
    pub fn lyapunov(&self, a: &DMatrix<f64>) -> SymExpr {
        let n = self.n;
        let mut e = SymExpr::zeros(n);
        for j in 0..n {
            for i in 0..=j {
                let entry = &mut e.upper[svec_index(i, j)];
                for k in 0..n {
                    // (A^T S)_ij = sum_k A_ki S_kj,  (S A)_ij = sum_k S_ik A_kj
                    if a[(k, i)] != 0.0 {
                        entry.add_scaled(self.get(k, j), a[(k, i)]);
                    }
                    if a[(k, j)] != 0.0 {
                        entry.add_scaled(self.get(i, k), a[(k, j)]);
                    }
                }
            }
        }
        e
    }
    /// The value at `x`.
    pub fn eval(&self, x: &[f64]) -> DMatrix<f64> {
        DMatrix::from_fn(self.n, self.n, |i, j| self.get(i, j).eval(x))
    }
}

impl std::ops::Add<&SymExpr> for &SymExpr {
    type Output = SymExpr;
    fn add(self, rhs: &SymExpr) -> SymExpr {
        self.plus_scaled(rhs, 1.0)
    }
}

impl std::ops::Sub<&SymExpr> for &SymExpr {
    type Output = SymExpr;
    fn sub(self, rhs: &SymExpr) -> SymExpr {
        self.plus_scaled(rhs, -1.0)
    }
}

/// A symmetric matrix variable: n(n+1)/2 consecutive scalar variables (its upper triangle).
#[derive(Clone, Debug)]
pub struct SymVar {
    n: usize,
    first: usize,
}

impl SymVar {
    /// Dimension n.
    pub fn dim(&self) -> usize {
        self.n
    }
    /// Index of the scalar variable holding entry `(i, j)`.
    pub fn var_index(&self, i: usize, j: usize) -> usize {
        self.first + svec_index(i, j)
    }
    /// The matrix as an expression.
    pub fn expr(&self) -> SymExpr {
        let mut e = SymExpr::zeros(self.n);
        for j in 0..self.n {
            for i in 0..=j {
                *e.get_mut(i, j) = LinExpr::var(self.var_index(i, j));
            }
        }
        e
    }
    /// Its value in a solution vector `x`.
    pub fn value(&self, x: &[f64]) -> DMatrix<f64> {
        DMatrix::from_fn(self.n, self.n, |i, j| x[self.var_index(i, j)])
    }
}

/// Outcome of a solve.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SdpStatus {
    /// Clarabel reports `Solved` (to its default tolerances).
    Solved,
    /// Clarabel reports primal infeasibility: no point satisfies the constraints (a numerical
    /// statement, not a proof).
    Infeasible,
    /// Anything else (reduced accuracy, iteration limit, numerical error, unbounded...), named.
    Other(String),
}

/// A solver answer.
#[derive(Clone, Debug)]
pub struct SdpSolution {
    pub status: SdpStatus,
    /// The primal point (meaningful only for [`SdpStatus::Solved`]).
    pub x: Vec<f64>,
    pub objective: f64,
    pub iterations: u32,
    /// Clarabel's own solve time (s).
    pub solve_time: f64,
}

/// A semidefinite program under construction.
#[derive(Clone, Debug, Default)]
pub struct Sdp {
    n_vars: usize,
    eqs: Vec<LinExpr>,
    nonneg: Vec<LinExpr>,
    psd: Vec<SymExpr>,
    objective: LinExpr,
}

/// Clarabel's iteration cap for our problems (its default is 200; small problems take 10-40).
const MAX_ITER: u32 = 200;

impl Sdp {
    pub fn new() -> Self {
        Sdp::default()
    }
    /// Number of scalar variables so far.
    pub fn n_vars(&self) -> usize {
        self.n_vars
    }
    /// A new scalar variable.
    pub fn scalar(&mut self) -> LinExpr {
        self.n_vars += 1;
        LinExpr::var(self.n_vars - 1)
    }
    /// Index of a new scalar variable.
    pub fn scalar_index(&mut self) -> usize {
        self.n_vars += 1;
        self.n_vars - 1
    }
    /// A new n x n symmetric matrix variable (unconstrained until constraints mention it).
    pub fn sym(&mut self, n: usize) -> SymVar {
        let v = SymVar {
            n,
            first: self.n_vars,
        };
        self.n_vars += svec_len(n);
        v
    }
    /// A new n x n symmetric matrix variable constrained PSD (a Gram matrix).
    pub fn psd_var(&mut self, n: usize) -> SymVar {
        let v = self.sym(n);
        self.psd(&v.expr());
        v
    }
    /// `e = 0`.
    pub fn eq(&mut self, e: LinExpr) {
        self.eqs.push(e);
    }
    /// `e >= 0`.
    pub fn nonneg(&mut self, e: LinExpr) {
        self.nonneg.push(e);
    }
    /// `s` is positive semidefinite.
    pub fn psd(&mut self, s: &SymExpr) {
        self.psd.push(s.clone());
    }
    /// Minimize `e` (the default objective is 0: a feasibility problem).
    pub fn minimize(&mut self, e: LinExpr) {
        self.objective = e;
    }

    /// Solve with Clarabel. `Err` only for a problem Clarabel refuses to set up (a bug of the
    /// caller's construction); every solver outcome is an `Ok` with its status.
    pub fn solve(&self) -> Result<SdpSolution, String> {
        let n = self.n_vars;
        let (mut ri, mut ci, mut vals, mut b) = (vec![], vec![], vec![], vec![]);
        let mut row = 0usize;
        // A row stating `s = e.constant + e.terms . x` in a cone: A = -terms, b = constant.
        let mut push = |e: &LinExpr, scale: f64, row: usize, b: &mut Vec<f64>| {
            for (&k, &c) in &e.terms {
                if c != 0.0 {
                    ri.push(row);
                    ci.push(k);
                    vals.push(-c * scale);
                }
            }
            b.push(e.constant * scale);
        };
        let mut cones = vec![];
        if !self.eqs.is_empty() {
            for e in &self.eqs {
                push(e, 1.0, row, &mut b);
                row += 1;
            }
            cones.push(SupportedConeT::ZeroConeT(self.eqs.len()));
        }
        if !self.nonneg.is_empty() {
            for e in &self.nonneg {
                push(e, 1.0, row, &mut b);
                row += 1;
            }
            cones.push(SupportedConeT::NonnegativeConeT(self.nonneg.len()));
        }
        for s in &self.psd {
            let d = s.dim();
            for j in 0..d {
                for i in 0..=j {
                    push(
                        s.get(i, j),
                        svec_scale(i, j),
                        row + svec_index(i, j),
                        &mut b,
                    );
                }
            }
            row += svec_len(d);
            cones.push(SupportedConeT::PSDTriangleConeT(d));
        }
        let a = CscMatrix::new_from_triplets(row, n, ri, ci, vals);
        let p = CscMatrix::zeros((n, n));
        let mut q = vec![0.0; n];
        for (&k, &c) in &self.objective.terms {
            q[k] += c;
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(MAX_ITER)
            .build()
            .map_err(|e| format!("Clarabel settings: {e}"))?;
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings)
            .map_err(|e| format!("Clarabel setup: {e}"))?;
        solver.solve();
        let sol = &solver.solution;
        let status = match sol.status {
            SolverStatus::Solved => SdpStatus::Solved,
            SolverStatus::PrimalInfeasible => SdpStatus::Infeasible,
            other => SdpStatus::Other(format!("{other:?}")),
        };
        Ok(SdpSolution {
            status,
            x: sol.x.clone(),
            objective: sol.obj_val + self.objective.constant,
            iterations: sol.iterations,
            solve_time: sol.solve_time,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tiny Lyapunov SDP of DEPENDENCIES.md 2.6: minimize tr P subject to P - I >= 0 and
    /// -(A^T P + P A) - I >= 0 with A = [[0, 1], [-2, -2]]. The optimum there is tr P = 3.031407.
    /// Independently: at the optimum -(A^T P + P A) - I is singular, a check that needs no
    /// recorded number.
    #[test]
    fn tiny_lyapunov_sdp_end_to_end() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -2.0]);
        let mut sdp = Sdp::new();
        let p = sdp.sym(2);
        let pe = p.expr();
        sdp.psd(&(&pe - &SymExpr::identity(2, 1.0)));
        sdp.psd(&(&pe.lyapunov(&a).scaled(-1.0) - &SymExpr::identity(2, 1.0)));
        sdp.minimize(&LinExpr::var(p.var_index(0, 0)) + &LinExpr::var(p.var_index(1, 1)));
        let sol = sdp.solve().unwrap();
        assert_eq!(sol.status, SdpStatus::Solved);
        let pv = p.value(&sol.x);
        // Solver tolerance: Clarabel's default gap tolerances are 1e-8 relative.
        assert!(
            (pv.trace() - 3.031407).abs() < 1e-5,
            "tr P = {}",
            pv.trace()
        );
        assert!((pv[(0, 1)] - 0.37853399).abs() < 1e-5);
        let l = -(a.transpose() * &pv + &pv * &a);
        let e = l.symmetric_eigenvalues();
        assert!((e.min() - 1.0).abs() < 1e-6, "{e}");
    }

    /// A 4x4 block exercises the LAPACK path (Clarabel handles n <= 3 in closed form).
    #[test]
    fn four_by_four_block_uses_lapack_path() {
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.0, 1.0, 0.0, 0.0, -2.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, -3.0, -1.0,
            ],
        );
        let mut sdp = Sdp::new();
        let p = sdp.sym(4);
        let pe = p.expr();
        sdp.psd(&(&pe - &SymExpr::identity(4, 1.0)));
        sdp.psd(&(&pe.lyapunov(&a).scaled(-1.0) - &SymExpr::identity(4, 1.0)));
        let mut tr = LinExpr::default();
        for i in 0..4 {
            tr.add_term(p.var_index(i, i), 1.0);
        }
        sdp.minimize(tr);
        let sol = sdp.solve().unwrap();
        assert_eq!(sol.status, SdpStatus::Solved);
        let pv = p.value(&sol.x);
        // The problem is block diagonal: its first block is the 2x2 problem above.
        assert!((pv[(0, 0)] + pv[(1, 1)] - 3.031407).abs() < 1e-5);
        assert!(pv[(0, 2)].abs() < 1e-6);
    }

    #[test]
    fn infeasible_lmi_is_not_solved() {
        // P >= I and P <= 0 at once.
        let mut sdp = Sdp::new();
        let p = sdp.sym(4);
        sdp.psd(&(&p.expr() - &SymExpr::identity(4, 1.0)));
        sdp.psd(&p.expr().scaled(-1.0));
        let sol = sdp.solve().unwrap();
        assert_ne!(sol.status, SdpStatus::Solved);
    }
}
