//! The parsed form of an expression: a plain tree with the same shape as [`Node`] (no
//! simplification, so that printing and error reporting see exactly what was written),
//! evaluated over any [`Scalar`] and converted to the symbolic [`Expr`].

use crate::expr::{CmpOp, Expr, Func, Node};
use crate::scalar::Scalar;

/// Every one-argument function of the language, in the order of the spec.
pub const FUNCS: [Func; 13] = [
    Func::Sin,
    Func::Cos,
    Func::Tan,
    Func::Asin,
    Func::Acos,
    Func::Atan,
    Func::Sinh,
    Func::Cosh,
    Func::Tanh,
    Func::Exp,
    Func::Ln,
    Func::Sqrt,
    Func::Abs,
];

/// The one-argument function called `name`.
pub fn func_from_name(name: &str) -> Option<Func> {
    FUNCS.into_iter().find(|f| f.name() == name)
}

/// A leaf handed to the callback of [`Tree::to_expr_map`].
#[derive(Clone, Copy, Debug)]
pub enum Leaf<'t> {
    Var(usize),
    /// The argument of `der(...)`.
    Der(&'t Tree),
}

/// A parsed expression. Parameters, `pi` and `e` are already constants; `Var(i)` indexes the
/// variables of the scope it was parsed in (states, then inputs, in a model file).
///
/// `Powi` is `^` with an integer-valued constant exponent; `Pow` is `pow(a, b)` or any other
/// `^`.
#[derive(Clone, Debug, PartialEq)]
pub enum Tree {
    Const(f64),
    Var(usize),
    Add(Box<Tree>, Box<Tree>),
    Sub(Box<Tree>, Box<Tree>),
    Mul(Box<Tree>, Box<Tree>),
    Div(Box<Tree>, Box<Tree>),
    Neg(Box<Tree>),
    Powi(Box<Tree>, i32),
    Pow(Box<Tree>, Box<Tree>),
    Func(Func, Box<Tree>),
    /// `atan2(y, x)`.
    Atan2(Box<Tree>, Box<Tree>),
    /// `a < b`, `a <= b`, `a > b`, `a >= b` (1 or 0).
    Cmp(CmpOp, Box<Tree>, Box<Tree>),
    /// `if(c, a, b)`.
    If(Box<Tree>, Box<Tree>, Box<Tree>),
    /// `der(e)`: the total time derivative along a closed loop (format version 2). Only
    /// [`super::parser::parse_tree_v2`] produces it; its meaning needs the closed loop, so
    /// [`Tree::eval`] and [`Tree::to_expr`] give NaN for it (use
    /// `Tree::to_expr_with`).
    Der(Box<Tree>),
}

impl Tree {
    /// Evaluate with `vars[i]` for `Var(i)`; a variable out of range evaluates to NaN.
    pub fn eval<S: Scalar>(&self, vars: &[S]) -> S {
        match self {
            Tree::Const(c) => S::cst(*c),
            Tree::Var(i) => vars.get(*i).cloned().unwrap_or_else(|| S::cst(f64::NAN)),
            Tree::Add(a, b) => a.eval(vars) + b.eval(vars),
            Tree::Sub(a, b) => a.eval(vars) - b.eval(vars),
            Tree::Mul(a, b) => a.eval(vars) * b.eval(vars),
            Tree::Div(a, b) => a.eval(vars) / b.eval(vars),
            Tree::Neg(a) => -a.eval(vars),
            Tree::Powi(a, n) => a.eval(vars).powi(*n),
            Tree::Pow(a, b) => a.eval(vars).pow(&b.eval(vars)),
            Tree::Func(f, a) => f.apply(&a.eval(vars)),
            Tree::Atan2(a, b) => a.eval(vars).atan2(&b.eval(vars)),
            Tree::Cmp(op, a, b) => S::compare(*op, &a.eval(vars), &b.eval(vars)),
            Tree::If(c, a, b) => S::select(&c.eval(vars), a.eval(vars), b.eval(vars)),
            Tree::Der(_) => S::cst(f64::NAN),
        }
    }

    /// The symbolic expression (built with [`Expr`]'s folding constructors); `der(e)` becomes
    /// NaN (see [`Tree::Der`]).
    pub fn to_expr(&self) -> Expr {
        self.to_expr_map(&mut |leaf| {
            Ok::<_, ()>(match leaf {
                Leaf::Var(i) => Expr::var(i),
                Leaf::Der(_) => Expr::cst(f64::NAN),
            })
        })
        .unwrap_or_else(|()| Expr::cst(f64::NAN))
    }

    /// The symbolic expression, with `leaf(Leaf::Var(i))` for `Var(i)` and
    /// `leaf(Leaf::Der(e))` for `der(e)` (either may fail, e.g. on an algebraic loop).
    ///
    /// # Errors
    /// The first error of `leaf`.
    pub fn to_expr_map<E>(
        &self,
        leaf: &mut dyn FnMut(Leaf<'_>) -> Result<Expr, E>,
    ) -> Result<Expr, E> {
        macro_rules! b {
            ($t:expr) => {
                $t.to_expr_map(leaf)?
            };
        }
        Ok(match self {
            Tree::Const(c) => Expr::cst(*c),
            Tree::Var(i) => leaf(Leaf::Var(*i))?,
            Tree::Add(x, y) => Expr::add(b!(x), b!(y)),
            Tree::Sub(x, y) => Expr::sub(b!(x), b!(y)),
            Tree::Mul(x, y) => Expr::mul(b!(x), b!(y)),
            Tree::Div(x, y) => Expr::div(b!(x), b!(y)),
            Tree::Neg(x) => Expr::neg(b!(x)),
            Tree::Powi(x, n) => Expr::powi(b!(x), *n),
            Tree::Pow(x, y) => Expr::pow(b!(x), b!(y)),
            Tree::Func(f, x) => Expr::func(*f, b!(x)),
            Tree::Atan2(y, x) => Expr::atan2(b!(y), b!(x)),
            Tree::Cmp(op, x, y) => Expr::cmp(*op, b!(x), b!(y)),
            Tree::If(c, x, y) => Expr::if_(b!(c), b!(x), b!(y)),
            Tree::Der(x) => leaf(Leaf::Der(x.as_ref()))?,
        })
    }

    /// The tree of a symbolic expression (shared sub-graphs are expanded).
    pub fn from_expr(e: &Expr) -> Tree {
        let b = |e: &Expr| Box::new(Tree::from_expr(e));
        match e.node() {
            Node::Const(c) => Tree::Const(*c),
            Node::Var(i) => Tree::Var(*i),
            Node::Add(x, y) => Tree::Add(b(x), b(y)),
            Node::Sub(x, y) => Tree::Sub(b(x), b(y)),
            Node::Mul(x, y) => Tree::Mul(b(x), b(y)),
            Node::Div(x, y) => Tree::Div(b(x), b(y)),
            Node::Neg(x) => Tree::Neg(b(x)),
            Node::Powi(x, n) => Tree::Powi(b(x), *n),
            Node::Pow(x, y) => Tree::Pow(b(x), b(y)),
            Node::Func(f, x) => Tree::Func(*f, b(x)),
            Node::Atan2(y, x) => Tree::Atan2(b(y), b(x)),
            Node::Cmp(op, x, y) => Tree::Cmp(*op, b(x), b(y)),
            Node::If(c, x, y) => Tree::If(b(c), b(x), b(y)),
        }
    }

    /// The direct subtrees.
    pub fn children(&self) -> Vec<&Tree> {
        match self {
            Tree::Const(_) | Tree::Var(_) => vec![],
            Tree::Neg(a) | Tree::Powi(a, _) | Tree::Func(_, a) | Tree::Der(a) => vec![a],
            Tree::Add(a, b)
            | Tree::Sub(a, b)
            | Tree::Mul(a, b)
            | Tree::Div(a, b)
            | Tree::Pow(a, b)
            | Tree::Cmp(_, a, b)
            | Tree::Atan2(a, b) => vec![a, b],
            Tree::If(c, a, b) => vec![c, a, b],
        }
    }

    /// Whether any `Var` occurs.
    pub fn has_vars(&self) -> bool {
        matches!(self, Tree::Var(_)) || self.children().into_iter().any(Tree::has_vars)
    }

    /// Whether `Var(i)` occurs.
    pub fn uses_var(&self, i: usize) -> bool {
        matches!(self, Tree::Var(j) if *j == i)
            || self.children().into_iter().any(|c| c.uses_var(i))
    }

    /// The largest `|value|` of any subexpression (leaves included) at `vars`: the scale of the
    /// absolute rounding error of evaluating the tree in floating point. NaN if any
    /// subexpression is not finite.
    pub fn magnitude(&self, vars: &[f64]) -> f64 {
        let own = self.eval::<f64>(vars).abs();
        self.children()
            .into_iter()
            .map(|c| c.magnitude(vars))
            .fold(own, |m, c| {
                if m.is_nan() || c.is_nan() {
                    f64::NAN
                } else {
                    m.max(c)
                }
            })
    }
}

/// Whether `e` is a polynomial in its variables: built from `+ - *`, `^` with a non-negative
/// integer constant exponent, `/` by a nonzero constant, constants and variables (states and
/// inputs alike; parameters are constants). A variable-free subexpression counts as a
/// constant whatever it contains (`sin(pi/4)`), provided its value is finite.
pub fn is_polynomial(e: &Expr) -> bool {
    non_polynomial_part(&Tree::from_expr(e)).is_none()
}

/// An upper bound on the total degree of a polynomial expression (exact unless terms
/// cancel); `None` if it is not a polynomial ([`is_polynomial`]).
pub fn polynomial_degree(e: &Expr) -> Option<u32> {
    tree_polynomial_degree(&Tree::from_expr(e))
}

/// The outermost subtree that keeps `t` from being a polynomial ([`is_polynomial`]), if any
/// (for error messages).
pub fn non_polynomial_part(t: &Tree) -> Option<&Tree> {
    if !t.has_vars() {
        return if t.eval::<f64>(&[]).is_finite() {
            None
        } else {
            Some(t)
        };
    }
    match t {
        Tree::Const(_) | Tree::Var(_) => None,
        Tree::Add(a, b) | Tree::Sub(a, b) | Tree::Mul(a, b) => {
            non_polynomial_part(a).or_else(|| non_polynomial_part(b))
        }
        Tree::Neg(a) => non_polynomial_part(a),
        Tree::Powi(a, n) if *n >= 0 => non_polynomial_part(a),
        Tree::Div(a, b) if !b.has_vars() => {
            let d = b.eval::<f64>(&[]);
            if d.is_finite() && d.abs() > 0.0 {
                non_polynomial_part(a)
            } else {
                Some(t)
            }
        }
        Tree::Pow(a, b) if !b.has_vars() => {
            // `pow(x, 2)` is polynomial too.
            match super::parser::integer_constant(b) {
                Some(n) if n >= 0 => non_polynomial_part(a),
                _ => Some(t),
            }
        }
        _ => Some(t),
    }
}

/// An upper bound on the total degree of a polynomial tree (exact unless terms cancel);
/// `None` if the tree is not polynomial.
pub fn tree_polynomial_degree(t: &Tree) -> Option<u32> {
    if non_polynomial_part(t).is_some() {
        return None;
    }
    Some(degree_bound(t))
}

fn degree_bound(t: &Tree) -> u32 {
    if !t.has_vars() {
        return 0;
    }
    match t {
        Tree::Var(_) => 1,
        Tree::Add(a, b) | Tree::Sub(a, b) => degree_bound(a).max(degree_bound(b)),
        Tree::Mul(a, b) => degree_bound(a).saturating_add(degree_bound(b)),
        Tree::Neg(a) | Tree::Div(a, _) => degree_bound(a),
        Tree::Powi(a, n) => degree_bound(a).saturating_mul(n.unsigned_abs()),
        Tree::Pow(a, b) => {
            let n = super::parser::integer_constant(b).unwrap_or(0);
            degree_bound(a).saturating_mul(n.unsigned_abs())
        }
        _ => 0,
    }
}
