//! Computed objects against which a printed formula is judged: symbolic Jacobians of a model
//! (from the symbolic engine [`crate::expr`]), symbolic determinants, adjugates and inverses of
//! small matrices, the input that a model row affine in it requires, their LaTeX and plain
//! forms, and the matrices that decoupled second-order error dynamics must have.
//!
//! Nothing here knows a particular system: a paper's printed formula is data elsewhere, and the
//! model comes in as expressions (a model written over [`crate::scalar::Scalar`] evaluated on
//! [`Expr`] variables).

use nalgebra::DMatrix;

use crate::expr::{Expr, Tape};

/// A small matrix of expressions, row-major.
pub type ExprMatrix = Vec<Vec<Expr>>;

/// `d f[rows[i]] / d Var(vars[j])`, symbolically.
pub fn symbolic_jacobian(f: &[Expr], rows: &[usize], vars: &[usize]) -> ExprMatrix {
    rows.iter()
        .map(|&r| vars.iter().map(|&v| f[r].diff(v)).collect())
        .collect()
}

/// `c * m`, entrywise.
pub fn scaled(m: &[Vec<Expr>], c: Expr) -> ExprMatrix {
    m.iter()
        .map(|row| row.iter().map(|e| c.clone() * e.clone()).collect())
        .collect()
}

fn minor(m: &[Vec<Expr>], skip_row: usize, skip_col: usize) -> ExprMatrix {
    m.iter()
        .enumerate()
        .filter(|(i, _)| *i != skip_row)
        .map(|(_, row)| {
            row.iter()
                .enumerate()
                .filter(|(j, _)| *j != skip_col)
                .map(|(_, e)| e.clone())
                .collect()
        })
        .collect()
}

/// Determinant by cofactor expansion along the first row (meant for the 2x2 to 4x4 matrices
/// of printed formulas; the cost grows as n!). The empty matrix has determinant 1.
pub fn determinant(m: &[Vec<Expr>]) -> Expr {
    match m.len() {
        0 => Expr::cst(1.0),
        1 => m[0][0].clone(),
        n => (0..n).fold(Expr::zero(), |acc, j| {
            let term = m[0][j].clone() * determinant(&minor(m, 0, j));
            if j % 2 == 0 { acc + term } else { acc - term }
        }),
    }
}

/// The adjugate (transposed cofactor matrix): `m adj(m) = det(m) I`.
pub fn adjugate(m: &[Vec<Expr>]) -> ExprMatrix {
    let n = m.len();
    if n == 1 {
        return vec![vec![Expr::cst(1.0)]];
    }
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| {
                    let c = determinant(&minor(m, j, i));
                    if (i + j) % 2 == 0 { c } else { -c }
                })
                .collect()
        })
        .collect()
}

/// The symbolic inverse `adj(m) / det(m)` with its determinant.
pub fn inverse(m: &[Vec<Expr>]) -> (ExprMatrix, Expr) {
    let det = determinant(m);
    let inv = adjugate(m)
        .into_iter()
        .map(|row| row.into_iter().map(|e| e / det.clone()).collect())
        .collect();
    (inv, det)
}

/// The product `a b` of two matrices of expressions.
pub fn product(a: &[Vec<Expr>], b: &[Vec<Expr>]) -> ExprMatrix {
    a.iter()
        .map(|row| {
            (0..b.first().map_or(0, Vec::len))
                .map(|j| {
                    row.iter()
                        .zip(b)
                        .fold(Expr::zero(), |acc, (e, bk)| acc + e.clone() * bk[j].clone())
                })
                .collect()
        })
        .collect()
}

/// The transpose of a matrix of expressions.
pub fn transpose(m: &[Vec<Expr>]) -> ExprMatrix {
    (0..m.first().map_or(0, Vec::len))
        .map(|j| m.iter().map(|row| row[j].clone()).collect())
        .collect()
}

/// The damped least-squares inverse `m^T (m m^T + delta^2 I)^-1` (the symbolic counterpart of
/// [`crate::flat::tracking::damped_inverse`]); for `delta <= 0` the inverse `adj(m) / det(m)`.
pub fn damped_inverse(m: &[Vec<Expr>], delta: f64) -> ExprMatrix {
    if delta <= 0.0 {
        return inverse(m).0;
    }
    let mt = transpose(m);
    let mut g = product(m, &mt);
    for (i, row) in g.iter_mut().enumerate() {
        row[i] = row[i].clone() + Expr::cst(delta * delta);
    }
    product(&mt, &inverse(&g).0)
}

/// The input `Var(input)` that makes row `f_row` of a model equal `target`, when the row is
/// affine in that input (its second symbolic derivative folds to zero and its first does not):
/// `(target - f_row|_{input = 0}) / (d f_row / d input)`. `None` when the row is not affine in
/// the input or does not depend on it.
pub fn solve_affine(f_row: &Expr, input: usize, target: Expr) -> Option<Expr> {
    let slope = f_row.diff(input);
    if slope.is_zero() || !slope.diff(input).is_zero() {
        return None;
    }
    let offset = f_row.substitute(&[(input, Expr::zero())]);
    Some((target - offset) / slope)
}

/// Whether row `f_row` is exactly the variable `Var(v)` (an integrator `x_i' = x_v`): its
/// derivative in `v` folds to 1 and it vanishes when `v` is set to 0.
pub fn is_integrator_of(f_row: &Expr, v: usize) -> bool {
    f_row.diff(v).as_const() == Some(1.0) && f_row.substitute(&[(v, Expr::zero())]).is_zero()
}

/// A matrix of expressions compiled once and evaluated at many points.
pub struct CompiledMatrix {
    tape: Tape,
    rows: usize,
    cols: usize,
}

impl CompiledMatrix {
    pub fn new(m: &[Vec<Expr>]) -> Self {
        let flat: Vec<Expr> = m.iter().flatten().cloned().collect();
        CompiledMatrix {
            tape: Tape::compile(&flat),
            rows: m.len(),
            cols: m.first().map_or(0, Vec::len),
        }
    }
    /// The matrix at `vars` (every variable the expressions use must be given).
    pub fn eval(&self, vars: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(self.rows, self.cols, &self.tape.eval(vars))
    }
}

/// `\begin{pmatrix} .. \end{pmatrix}` of the entries' LaTeX forms.
pub fn latex_matrix(m: &[Vec<Expr>], names: &[String]) -> String {
    let rows: Vec<String> = m
        .iter()
        .map(|row| {
            row.iter()
                .map(|e| e.to_latex(names))
                .collect::<Vec<_>>()
                .join(" & ")
        })
        .collect();
    format!(
        "\\begin{{pmatrix}} {} \\end{{pmatrix}}",
        rows.join(" \\\\ ")
    )
}

/// `[[a, b], [c, d]]` of the entries' plain forms.
pub fn plain_matrix(m: &[Vec<Expr>], names: &[String]) -> String {
    let rows: Vec<String> = m
        .iter()
        .map(|row| {
            let cells: Vec<String> = row.iter().map(|e| e.to_plain(names)).collect();
            format!("[{}]", cells.join(", "))
        })
        .collect();
    format!("[{}]", rows.join(", "))
}

/// The state matrix of decoupled error dynamics `e_i'' = -k1_i e_i' - k2_i e_i`, state ordered
/// `(e_1, e_1', e_2, e_2', ...)`, one `(k1_i, k2_i)` per axis.
pub fn second_order_error_matrix(gains: &[(f64, f64)]) -> DMatrix<f64> {
    let n = 2 * gains.len();
    let mut a = DMatrix::zeros(n, n);
    for (i, (k1, k2)) in gains.iter().enumerate() {
        a[(2 * i, 2 * i + 1)] = 1.0;
        a[(2 * i + 1, 2 * i)] = -k2;
        a[(2 * i + 1, 2 * i + 1)] = -k1;
    }
    a
}

/// Coefficients `c_0..c_n` of the characteristic polynomial `det(s I - a) = sum c_k s^k`
/// (`c_n = 1`), by the Faddeev-LeVerrier recursion.
pub fn characteristic_polynomial(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut c = vec![0.0; n + 1];
    c[n] = 1.0;
    let mut m = DMatrix::<f64>::zeros(n, n);
    for k in 1..=n {
        m = a * &m + DMatrix::identity(n, n) * c[n + 1 - k];
        c[n - k] = -(a * &m).trace() / k as f64;
    }
    c
}

/// `e^2` without its square root when `e = c sqrt(a)` or `sqrt(a)` (`c` constant, nonzero):
/// `c^2 a`, smooth where `e` is not (at `a = 0`), with the same zeros as `e` (each of twice the
/// multiplicity); `None` for any other form.
pub fn square_of_root(e: &Expr) -> Option<Expr> {
    use crate::expr::{Func, Node};
    let root = |x: &Expr| match x.node() {
        Node::Func(Func::Sqrt, a) => Some(a.clone()),
        _ => None,
    };
    let scaled = |c: &Expr, r: &Expr| -> Option<Expr> {
        let c = c.as_const().filter(|v| *v != 0.0)?;
        root(r).map(|a| Expr::cst(c * c) * a)
    };
    match e.node() {
        Node::Func(Func::Sqrt, a) => Some(a.clone()),
        Node::Mul(x, y) => scaled(x, y).or_else(|| scaled(y, x)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scalar::Scalar;

    fn v(i: usize) -> Expr {
        Expr::var(i)
    }

    #[test]
    fn inverse_of_a_rotation_scaled_matrix_is_the_numeric_inverse() {
        // [[cos a, -r sin a], [sin a, r cos a]] at a = 0.4, r = 1.7 (det = r)
        let m = vec![
            vec![v(0).cos(), -(v(1) * v(0).sin())],
            vec![v(0).sin(), v(1) * v(0).cos()],
        ];
        let (inv, det) = inverse(&m);
        let at = [0.4, 1.7];
        assert!((det.eval(&at) - 1.7).abs() < 1e-14);
        let prod = CompiledMatrix::new(&m).eval(&at) * CompiledMatrix::new(&inv).eval(&at);
        assert!((prod - DMatrix::<f64>::identity(2, 2)).amax() < 1e-14);
    }

    /// The symbolic damped inverse equals the numeric one of `crate::flat::tracking` at a
    /// point (both are `m^T (m m^T + delta^2 I)^-1`), also at a singular matrix, where it stays
    /// bounded by `1 / (2 delta)`; without damping it is the inverse.
    #[test]
    fn symbolic_damped_inverse_matches_the_numeric_one() {
        let m = vec![
            vec![v(0).cos(), -(v(1) * v(0).sin())],
            vec![v(0).sin(), v(1) * v(0).cos()],
        ];
        for (at, delta) in [([0.4, 1.7], 0.3), ([0.4, 0.0], 0.3), ([1.1, -0.6], 0.0)] {
            let num = CompiledMatrix::new(&m).eval(&at);
            let want = crate::flat::tracking::damped_inverse(&num, delta).expect("inverse");
            let got = CompiledMatrix::new(&damped_inverse(&m, delta)).eval(&at);
            assert!((&got - &want).amax() < 1e-14, "{got} vs {want}");
            if delta > 0.0 {
                assert!(got.amax() <= 1.0 / (2.0 * delta) + 1e-14);
            }
        }
        let t = transpose(&m);
        assert!(t[0][1].ptr_eq(&m[1][0]) && t[1][0].ptr_eq(&m[0][1]));
    }

    #[test]
    fn affine_solve_inverts_an_affine_row_and_refuses_a_nonlinear_one() {
        // x' = 3 + 2 u  =>  u = (t - 3) / 2
        let row = Expr::cst(3.0) + Expr::cst(2.0) * v(1);
        let u = solve_affine(&row, 1, v(2)).expect("affine");
        assert!((u.eval(&[0.0, 0.0, 7.0]) - 2.0).abs() < 1e-15);
        let nonlinear = v(1) * v(1);
        assert!(solve_affine(&nonlinear, 1, v(2)).is_none());
        assert!(solve_affine(&v(0), 1, v(2)).is_none());
        assert!(is_integrator_of(&v(3), 3));
        assert!(!is_integrator_of(&(v(3) + v(0)), 3));
    }

    #[test]
    fn characteristic_polynomial_of_a_companion_matrix() {
        // s^2 + 3 s + 2 from its companion matrix [[0, 1], [-2, -3]]
        let a = second_order_error_matrix(&[(3.0, 2.0)]);
        let c = characteristic_polynomial(&a);
        assert!(
            (c[0] - 2.0).abs() < 1e-14 && (c[1] - 3.0).abs() < 1e-14 && (c[2] - 1.0).abs() < 1e-15
        );
        let d = determinant(&[vec![v(0), v(1)], vec![v(2), v(3)]]);
        assert!((d.eval(&[1.0, 2.0, 3.0, 4.0]) + 2.0).abs() < 1e-15);
    }

    #[test]
    fn square_of_root_removes_the_root_only_for_c_sqrt_a() {
        let (x, y) = (Expr::var(0), Expr::var(1));
        let q = x.clone() * x.clone() + y.clone() * y.clone();
        let e = Expr::cst(-3.0) * q.clone().sqrt();
        let sq = square_of_root(&e).expect("c sqrt(a)");
        let at = [0.7, -1.3];
        let want = 9.0 * (0.7_f64 * 0.7 + 1.3 * 1.3);
        assert!((Tape::compile(&[sq]).eval::<f64>(&at)[0] - want).abs() < 1e-12);
        assert!(square_of_root(&(x.clone() * y.clone().sqrt())).is_none());
        assert!(square_of_root(&(Expr::cst(0.0) * y.sqrt())).is_none());
        assert!(square_of_root(&q).is_none());
    }
}
