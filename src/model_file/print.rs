//! Printing a [`Tree`] back to the expression language, with the fewest parentheses the
//! grammar of [`super::parser`] needs.

use super::parser::integer_constant;
use super::tree::Tree;

/// Binding strength of how a subtree is printed (higher binds tighter).
const CMP: u8 = 0;
const SUM: u8 = 1;
const PRODUCT: u8 = 2;
const UNARY: u8 = 3;
const POWER: u8 = 4;
const PRIMARY: u8 = 5;

/// Source text of `t`, naming `Var(i)` as `names[i]` (or `_v{i}` when `names` is too short).
/// Parsing the result in a scope with the same variable names gives a tree with the same
/// values (and the same shape, except that a negative constant comes back as a negation).
pub fn tree_to_source(t: &Tree, names: &[String]) -> String {
    print(t, names).0
}

fn number(c: f64) -> (String, u8) {
    if c.is_nan() {
        // Not `0/0`: `Expr::div` folds `0/x` to 0.
        return ("sqrt(-1)".into(), PRIMARY);
    }
    if c.is_infinite() {
        // Not `1/0`: `Expr::div` keeps that as a division node, not the constant.
        return if c > 0.0 {
            ("exp(1000)".into(), PRIMARY)
        } else {
            ("-exp(1000)".into(), UNARY)
        };
    }
    if c.to_bits() == std::f64::consts::PI.to_bits() {
        return ("pi".into(), PRIMARY);
    }
    if c.to_bits() == std::f64::consts::E.to_bits() {
        return ("e".into(), PRIMARY);
    }
    let a = c.abs();
    let digits = if a == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{a}")
    } else {
        format!("{a:e}")
    };
    if c.is_sign_negative() {
        (format!("-{digits}"), UNARY)
    } else {
        (digits, PRIMARY)
    }
}

fn wrap(s: (String, u8), min: u8) -> String {
    if s.1 >= min {
        s.0
    } else {
        format!("({})", s.0)
    }
}

fn print(t: &Tree, names: &[String]) -> (String, u8) {
    let p = |x: &Tree, min: u8| wrap(print(x, names), min);
    match t {
        Tree::Const(c) => number(*c),
        Tree::Var(i) => (
            names.get(*i).cloned().unwrap_or_else(|| format!("_v{i}")),
            PRIMARY,
        ),
        Tree::Add(a, b) => (format!("{} + {}", p(a, SUM), p(b, PRODUCT)), SUM),
        Tree::Sub(a, b) => (format!("{} - {}", p(a, SUM), p(b, PRODUCT)), SUM),
        Tree::Mul(a, b) => (format!("{}*{}", p(a, PRODUCT), p(b, UNARY)), PRODUCT),
        Tree::Div(a, b) => (format!("{}/{}", p(a, PRODUCT), p(b, UNARY)), PRODUCT),
        Tree::Neg(a) => (format!("-{}", p(a, UNARY)), UNARY),
        Tree::Powi(a, n) => (format!("{}^{n}", p(a, PRIMARY)), POWER),
        Tree::Pow(a, b) => {
            if integer_constant(b).is_some() {
                // `a^2` would parse back as `Powi`: keep the general power explicit.
                (format!("pow({}, {})", p(a, SUM), p(b, SUM)), PRIMARY)
            } else {
                (format!("{}^{}", p(a, PRIMARY), p(b, UNARY)), POWER)
            }
        }
        Tree::Func(f, a) => (format!("{}({})", f.name(), p(a, SUM)), PRIMARY),
        Tree::Atan2(a, b) => (format!("atan2({}, {})", p(a, SUM), p(b, SUM)), PRIMARY),
        Tree::Cmp(op, a, b) => (format!("{} {} {}", p(a, SUM), op.symbol(), p(b, SUM)), CMP),
        Tree::If(c, a, b) => (
            format!("if({}, {}, {})", p(c, CMP), p(a, CMP), p(b, CMP)),
            PRIMARY,
        ),
        Tree::Der(a) => (format!("der({})", p(a, CMP)), PRIMARY),
    }
}
