//! Printing expressions: plain text in the model-file language, and LaTeX for the report.

use super::{Expr, Func, Node};

/// Precedence: 1 sum, 2 product/negation, 3 power, 4 atom.
fn prec(e: &Expr) -> u8 {
    match e.node() {
        Node::Cmp(..) => 0,
        Node::Add(..) | Node::Sub(..) => 1,
        Node::Mul(..) | Node::Div(..) | Node::Neg(_) => 2,
        Node::Const(c) if *c < 0.0 => 2,
        Node::Powi(..) | Node::Pow(..) => 3,
        _ => 4,
    }
}

fn var_name(i: usize, names: &[String]) -> String {
    names.get(i).cloned().unwrap_or_else(|| format!("v{i}"))
}

/// Shortest round-tripping decimal form of a constant.
pub(crate) fn number(c: f64) -> String {
    if c.fract() == 0.0 && c.abs() < 1e15 {
        format!("{}", c as i64)
    } else {
        format!("{c:?}")
    }
}

/// `c = p/q` with a small denominator, if exactly so.
fn small_fraction(c: f64) -> Option<(i64, i64)> {
    (2..=12).find_map(|q| {
        let p = c * q as f64;
        (p.fract() == 0.0 && p.abs() < 1e6).then_some((p as i64, q))
    })
}

pub(crate) fn plain(e: &Expr, names: &[String]) -> String {
    let wrap = |x: &Expr, min: u8| {
        let s = plain(x, names);
        if prec(x) < min { format!("({s})") } else { s }
    };
    match e.node() {
        Node::Const(c) => number(*c),
        Node::Var(i) => var_name(*i, names),
        Node::Add(a, b) => format!("{} + {}", plain(a, names), wrap(b, 2)),
        Node::Sub(a, b) => format!("{} - {}", plain(a, names), wrap(b, 2)),
        Node::Mul(a, b) => format!("{}*{}", wrap(a, 2), wrap(b, 3)),
        Node::Div(a, b) => format!("{}/{}", wrap(a, 2), wrap(b, 3)),
        Node::Neg(a) => format!("-{}", wrap(a, 3)),
        Node::Powi(a, n) => {
            if *n < 0 {
                format!("{}^({})", wrap(a, 4), n)
            } else {
                format!("{}^{}", wrap(a, 4), n)
            }
        }
        Node::Pow(a, b) => format!("{}^({})", wrap(a, 4), plain(b, names)),
        Node::Func(f, a) => format!("{}({})", f.name(), plain(a, names)),
        Node::Atan2(y, x) => format!("atan2({}, {})", plain(y, names), plain(x, names)),
        Node::Cmp(op, a, b) => format!("{} {} {}", plain(a, names), op.symbol(), plain(b, names)),
        Node::If(c, a, b) => format!(
            "if({}, {}, {})",
            plain(c, names),
            plain(a, names),
            plain(b, names)
        ),
    }
}

fn paren(s: String) -> String {
    format!("\\left({s}\\right)")
}

pub(crate) fn latex(e: &Expr, names: &[String]) -> String {
    let wrap = |x: &Expr, min: u8| {
        let s = latex(x, names);
        if prec(x) < min { paren(s) } else { s }
    };
    match e.node() {
        Node::Const(c) => match small_fraction(*c) {
            Some((p, q)) if c.fract() != 0.0 => {
                if p < 0 {
                    format!("-\\frac{{{}}}{{{q}}}", -p)
                } else {
                    format!("\\frac{{{p}}}{{{q}}}")
                }
            }
            _ => number(*c),
        },
        Node::Var(i) => var_name(*i, names),
        Node::Add(a, b) => format!("{} + {}", latex(a, names), wrap(b, 2)),
        Node::Sub(a, b) => format!("{} - {}", latex(a, names), wrap(b, 2)),
        Node::Mul(a, b) => {
            let sep = if matches!(b.node(), Node::Const(_)) {
                " \\cdot "
            } else {
                " "
            };
            format!("{}{sep}{}", wrap(a, 2), wrap(b, 2))
        }
        Node::Div(a, b) => format!("\\frac{{{}}}{{{}}}", latex(a, names), latex(b, names)),
        Node::Neg(a) => format!("-{}", wrap(a, 2)),
        Node::Powi(a, n) => {
            if *n < 0 {
                let inner = Expr::powi(a.clone(), -n);
                format!("\\frac{{1}}{{{}}}", latex(&inner, names))
            } else if let Node::Func(f, arg) = a.node() {
                if matches!(f, Func::Sqrt | Func::Abs) {
                    format!("{{{}}}^{{{n}}}", latex(a, names))
                } else {
                    format!("\\{}^{{{n}}}{}", f.name(), func_arg(arg, names))
                }
            } else {
                format!("{{{}}}^{{{n}}}", wrap(a, 4))
            }
        }
        Node::Pow(a, b) => format!("{{{}}}^{{{}}}", wrap(a, 4), latex(b, names)),
        Node::Func(f, a) => match f {
            Func::Sqrt => format!("\\sqrt{{{}}}", latex(a, names)),
            Func::Abs => format!("\\left|{}\\right|", latex(a, names)),
            Func::Asin | Func::Acos | Func::Atan => {
                format!("\\arc{}{}", &f.name()[1..], func_arg(a, names))
            }
            _ => format!("\\{}{}", f.name(), func_arg(a, names)),
        },
        Node::Atan2(y, x) => {
            format!(
                "\\operatorname{{atan2}}\\left({}, {}\\right)",
                latex(y, names),
                latex(x, names)
            )
        }
        Node::Cmp(op, a, b) => {
            format!("{} {} {}", latex(a, names), op.latex(), latex(b, names))
        }
        Node::If(c, a, b) => format!(
            "\\begin{{cases}} {} & \\text{{if }} {} \\\\ {} & \\text{{otherwise}} \\end{{cases}}",
            latex(a, names),
            latex(c, names),
            latex(b, names)
        ),
    }
}

fn func_arg(a: &Expr, names: &[String]) -> String {
    let s = latex(a, names);
    if prec(a) == 4 {
        format!(" {s}")
    } else {
        paren(s)
    }
}
