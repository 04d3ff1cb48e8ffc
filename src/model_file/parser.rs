//! The expression language of model files: a recursive-descent parser into [`Tree`].
//!
//! Grammar (lowest precedence first; `^` binds tighter than unary minus, so `-x^2 = -(x^2)`,
//! and is right-associative, so `a^b^c = a^(b^c)`; its exponent may carry a sign, `x^-1`):
//!
//! ```text
//! expr    := sum (('<' | '<=' | '>' | '>=') sum)?     (comparisons do not chain)
//! sum     := product (('+' | '-') product)*
//! product := unary (('*' | '/') unary)*
//! unary   := '-' unary | power
//! power   := primary ('^' unary)?
//! primary := number | name | function '(' expr (',' expr)* ')' | '(' expr ')'
//! ```
//!
//! A comparison is 1 where it holds and 0 elsewhere; `if(c, a, b)` is `a` where `c != 0`, else
//! `b` (format version 2). `der(e)` (the total time derivative along a closed loop) is only
//! accepted by [`parse_tree_v2`] with `allow_der`.

use std::fmt;
use std::ops::Range;

use super::lexer::{Tok, Token, lex};
use super::tree::{FUNCS, Tree, func_from_name};

/// The deepest expression tree the parser builds. A sum or product of `k` terms is `k` levels
/// deep, so this admits equations of several hundred terms; the bound keeps every recursive
/// walk of the tree (evaluation, printing, conversion, differentiation downstream) far from the
/// stack limit of a 2 MiB thread, whatever the input.
pub const MAX_DEPTH: usize = 1000;

/// The deepest nesting of parentheses, function calls, unary minus and powers, bounded before
/// the recursive descent recurses (each level costs several stack frames of the parser).
/// Hand-written equations nest a few levels; generated ones rarely beyond a few dozen.
pub const MAX_NESTING: usize = 200;

/// A syntax or name error inside one expression.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{message} (column {column})")]
pub struct ExprError {
    /// What is wrong, one sentence, no position.
    pub message: String,
    /// Byte range of the offending text in the expression.
    pub span: Range<usize>,
    /// 1-based column (in characters) of the start of the offending text.
    pub column: usize,
}

impl ExprError {
    pub(crate) fn new(src: &str, span: Range<usize>, message: String) -> Self {
        let start = span.start.min(src.len());
        let column = src.get(..start).map_or(start, |s| s.chars().count()) + 1;
        ExprError {
            message,
            span,
            column,
        }
    }
}

/// Largest product of the integer exponents along nested powers (`(x^a)^b` is `x^(a b)`).
/// The symbolic engine merges nested integer powers by multiplying their `i32` exponents; this
/// bound keeps that product far from overflow, and is far beyond any model's degree.
pub const MAX_COMBINED_EXPONENT: f64 = 1e6;

/// The largest product of `|integer exponent|` along a root-to-leaf path (in `f64`, so it
/// cannot overflow). `pow(a, n)` with an integer constant `n` counts too: the engine folds it
/// into an integer power.
fn combined_exponent(t: &Tree) -> f64 {
    let inner = t
        .children()
        .into_iter()
        .map(combined_exponent)
        .fold(1.0, f64::max);
    let own = match t {
        Tree::Powi(_, n) => f64::from(n.unsigned_abs()).max(1.0),
        Tree::Pow(_, b) => {
            integer_constant(b).map_or(1.0, |n| f64::from(n.unsigned_abs()).max(1.0))
        }
        _ => 1.0,
    };
    own * inner
}

/// Names an expression may use: variables (index = position) and constant parameters.
#[derive(Clone, Debug, Default)]
pub struct Scope {
    /// Variable names; `Var(i)` is `vars[i]`.
    pub vars: Vec<String>,
    /// Named constants substituted by value.
    pub params: Vec<(String, f64)>,
}

impl Scope {
    /// A scope of variables only.
    pub fn of_vars(names: &[String]) -> Self {
        Scope {
            vars: names.to_vec(),
            params: Vec::new(),
        }
    }

    fn lookup(&self, name: &str) -> Option<Tree> {
        if let Some(i) = self.vars.iter().position(|v| v == name) {
            return Some(Tree::Var(i));
        }
        if let Some((_, v)) = self.params.iter().find(|(p, _)| p == name) {
            return Some(Tree::Const(*v));
        }
        match name {
            "pi" => Some(Tree::Const(std::f64::consts::PI)),
            "e" => Some(Tree::Const(std::f64::consts::E)),
            _ => None,
        }
    }

    /// Every name that resolves, for suggestions.
    fn all_names(&self) -> Vec<&str> {
        // (placeholders that no expression can write, like the slot of an undeclared time,
        // are not names)
        let mut v: Vec<&str> = self
            .vars
            .iter()
            .map(String::as_str)
            .filter(|v| is_identifier(v))
            .collect();
        v.extend(self.params.iter().map(|(p, _)| p.as_str()));
        v.extend(["pi", "e"]);
        v
    }
}

/// The names reserved by the language (constants and functions): not usable as state, input
/// or parameter names.
pub fn is_reserved(name: &str) -> bool {
    name == "pi"
        || name == "e"
        || name == "pow"
        || name == "atan2"
        || name == "if"
        || name == "der"
        || func_from_name(name).is_some()
}

/// Whether `name` is an identifier of the language: an ASCII letter or `_`, then letters,
/// digits or `_`.
pub fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Parse `src` in `scope`.
///
/// # Errors
/// Any lexical, syntax or name error, with its column.
pub fn parse_tree(src: &str, scope: &Scope) -> Result<Tree, ExprError> {
    parse_tree_v2(src, scope, false)
}

/// Parse `src` in `scope`; with `allow_der`, `der(e)` is accepted (a [`Tree::Der`] node).
///
/// # Errors
/// Any lexical, syntax or name error, with its column.
pub fn parse_tree_v2(src: &str, scope: &Scope, allow_der: bool) -> Result<Tree, ExprError> {
    let tokens = lex(src)?;
    let mut p = Parser {
        src,
        tokens,
        pos: 0,
        scope,
        nesting: 0,
        allow_der,
    };
    if matches!(p.peek().tok, Tok::End) {
        return Err(ExprError::new(
            src,
            0..src.len(),
            "the expression is empty".into(),
        ));
    }
    let (tree, _) = p.comparison()?;
    let t = p.peek().clone();
    match t.tok {
        Tok::End => {
            let e = combined_exponent(&tree);
            if e > MAX_COMBINED_EXPONENT {
                return Err(p.err(
                    0..src.len(),
                    format!(
                        "integer exponents multiply to {e:e} along nested powers, above the limit {MAX_COMBINED_EXPONENT:e}"
                    ),
                ));
            }
            Ok(tree)
        }
        Tok::RParen => Err(p.err(t.span, "unbalanced parentheses: this ')' closes nothing".into())),
        other => Err(p.err(
            t.span,
            format!(
                "expected an operator or the end of the expression, found {} (there is no implicit multiplication)",
                other.describe()
            ),
        )),
    }
}

/// Levenshtein distance, for "did you mean".
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != *cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}

/// The candidate closest to `name`, if it is close enough to be a plausible typo.
pub(crate) fn closest<'a>(name: &str, candidates: &[&'a str]) -> Option<&'a str> {
    let lower = name.to_ascii_lowercase();
    candidates
        .iter()
        .map(|c| (edit_distance(&lower, &c.to_ascii_lowercase()), *c))
        .min()
        .filter(|(d, c)| *d <= (c.chars().count().max(name.chars().count()) / 2).max(1))
        .map(|(_, c)| c)
}

struct Parser<'a> {
    src: &'a str,
    tokens: Vec<Token>,
    pos: usize,
    scope: &'a Scope,
    /// Current recursion depth of the descent, bounded by [`MAX_NESTING`] before recursing.
    nesting: usize,
    /// Whether `der(...)` is allowed.
    allow_der: bool,
}

type Parsed = Result<(Tree, usize), ExprError>;

impl Parser<'_> {
    fn peek(&self) -> &Token {
        // `lex` always ends with `End`, and `bump` never moves past it.
        &self.tokens[self.pos.min(self.tokens.len() - 1)]
    }

    fn bump(&mut self) -> Token {
        let t = self.peek().clone();
        if self.pos + 1 < self.tokens.len() {
            self.pos += 1;
        }
        t
    }

    fn err(&self, span: Range<usize>, message: String) -> ExprError {
        ExprError::new(self.src, span, message)
    }

    fn node(&self, depth: usize, span: Range<usize>, t: Tree) -> Parsed {
        if depth > MAX_DEPTH {
            return Err(self.err(
                span,
                format!("the expression is too deep (its tree has more than {MAX_DEPTH} levels; split long sums or products with parentheses)"),
            ));
        }
        Ok((t, depth))
    }

    /// Recurse into `f` one level deeper, refusing beyond [`MAX_NESTING`] (before the stack
    /// grows, so that `((((...` of any length is an error, not a stack overflow).
    fn deeper(&mut self, span: Range<usize>, f: impl FnOnce(&mut Self) -> Parsed) -> Parsed {
        if self.nesting >= MAX_NESTING {
            return Err(self.err(
                span,
                format!("the expression is nested too deeply (more than {MAX_NESTING} levels of parentheses, calls, signs or powers)"),
            ));
        }
        self.nesting += 1;
        let r = f(self);
        self.nesting -= 1;
        r
    }

    fn comparison(&mut self) -> Parsed {
        let start = self.peek().span.start;
        let (lhs, dl) = self.sum()?;
        let Tok::Cmp(op) = self.peek().tok.clone() else {
            return Ok((lhs, dl));
        };
        let op_tok = self.bump();
        self.expect_operand(&op_tok)?;
        let (rhs, dr) = self.sum()?;
        if let Tok::Cmp(_) = self.peek().tok {
            let t = self.peek().clone();
            return Err(self.err(
                t.span,
                "comparisons do not chain: write if(a < b, if(b < c, 1, 0), 0) or split the condition".into(),
            ));
        }
        let end = self.peek().span.start;
        self.node(
            1 + dl.max(dr),
            start..end,
            Tree::Cmp(op, lhs.into(), rhs.into()),
        )
    }

    fn sum(&mut self) -> Parsed {
        let start = self.peek().span.start;
        let (mut acc, mut d) = self.product()?;
        loop {
            let op = self.peek().tok.clone();
            if !matches!(op, Tok::Plus | Tok::Minus) {
                return Ok((acc, d));
            }
            let op_tok = self.bump();
            self.expect_operand(&op_tok)?;
            let (rhs, dr) = self.product()?;
            let t = if op == Tok::Plus {
                Tree::Add(acc.into(), rhs.into())
            } else {
                Tree::Sub(acc.into(), rhs.into())
            };
            let end = self.peek().span.start;
            (acc, d) = self.node(1 + d.max(dr), start..end, t)?;
        }
    }

    fn product(&mut self) -> Parsed {
        let start = self.peek().span.start;
        let (mut acc, mut d) = self.unary()?;
        loop {
            let op = self.peek().tok.clone();
            if !matches!(op, Tok::Star | Tok::Slash) {
                return Ok((acc, d));
            }
            let op_tok = self.bump();
            self.expect_operand(&op_tok)?;
            let (rhs, dr) = self.unary()?;
            let t = if op == Tok::Star {
                Tree::Mul(acc.into(), rhs.into())
            } else {
                Tree::Div(acc.into(), rhs.into())
            };
            let end = self.peek().span.start;
            (acc, d) = self.node(1 + d.max(dr), start..end, t)?;
        }
    }

    /// After a binary operator: a clear message for `x +` and `x + * y`.
    fn expect_operand(&self, op: &Token) -> Result<(), ExprError> {
        let next = self.peek();
        match next.tok {
            Tok::End => Err(self.err(
                op.span.clone(),
                format!(
                    "the operator {} has no right operand (trailing operator)",
                    op.tok.describe()
                ),
            )),
            Tok::Plus
            | Tok::Star
            | Tok::Slash
            | Tok::Caret
            | Tok::RParen
            | Tok::Comma
            | Tok::Cmp(_) => Err(self.err(
                next.span.clone(),
                format!(
                    "expected an operand after {}, found {}",
                    op.tok.describe(),
                    next.tok.describe()
                ),
            )),
            _ => Ok(()),
        }
    }

    fn unary(&mut self) -> Parsed {
        if self.peek().tok == Tok::Minus {
            let op = self.bump();
            self.expect_operand(&op)?;
            let (inner, d) = self.deeper(op.span.clone(), Self::unary)?;
            let end = self.peek().span.start;
            return self.node(d + 1, op.span.start..end, Tree::Neg(inner.into()));
        }
        self.power()
    }

    fn power(&mut self) -> Parsed {
        let start = self.peek().span.start;
        let (base, db) = self.primary()?;
        if self.peek().tok != Tok::Caret {
            return Ok((base, db));
        }
        let op = self.bump();
        self.expect_operand(&op)?;
        let (exp, de) = self.deeper(op.span.clone(), Self::unary)?;
        let end = self.peek().span.start;
        let t = match integer_constant(&exp) {
            Some(n) => Tree::Powi(base.into(), n),
            None => Tree::Pow(base.into(), exp.into()),
        };
        self.node(1 + db.max(de), start..end, t)
    }

    fn primary(&mut self) -> Parsed {
        let t = self.bump();
        match t.tok {
            Tok::Num(v) => Ok((Tree::Const(v), 1)),
            Tok::LParen => {
                let (inner, d) = self.deeper(t.span.clone(), Self::comparison)?;
                let close = self.peek().clone();
                match close.tok {
                    Tok::RParen => {
                        self.bump();
                        // Parentheses count as a level, so that `((((x))))` cannot nest unboundedly.
                        self.node(d + 1, t.span.start..close.span.end, inner)
                            .map(|(tree, _)| (tree, d))
                    }
                    Tok::End => Err(self.err(
                        t.span,
                        "unbalanced parentheses: this '(' is never closed".into(),
                    )),
                    other => Err(self.err(
                        close.span,
                        format!("expected ')' or an operator, found {}", other.describe()),
                    )),
                }
            }
            Tok::Ident(name) => {
                if self.peek().tok == Tok::LParen {
                    return self.call(&name, t.span);
                }
                if let Some(tree) = self.scope.lookup(&name) {
                    return Ok((tree, 1));
                }
                if is_function_name(&name) {
                    return Err(
                        self.err(t.span, format!("'{name}' is a function: write {name}(...)"))
                    );
                }
                let names = self.scope.all_names();
                let hint = match closest(&name, &names) {
                    Some(c) => format!("; did you mean '{c}'?"),
                    None => String::new(),
                };
                Err(self.err(
                    t.span,
                    format!(
                        "unknown name '{name}'{hint} (known names: {})",
                        names.join(", ")
                    ),
                ))
            }
            Tok::End => Err(self.err(
                t.span,
                "the expression ends where an operand was expected".into(),
            )),
            Tok::RParen => Err(self.err(
                t.span,
                "expected an operand, found ')' (empty or unbalanced parentheses)".into(),
            )),
            other => Err(self.err(
                t.span,
                format!("expected an operand, found {}", other.describe()),
            )),
        }
    }

    fn call(&mut self, name: &str, name_span: Range<usize>) -> Parsed {
        let arity = match name {
            "atan2" | "pow" => 2,
            "if" => 3,
            "der" if self.allow_der => 1,
            "der" => {
                return Err(self.err(
                    name_span,
                    "der(...) is not allowed here (only in [definitions], dynamics and [feedback] laws of a file with format version 2 sections)".into(),
                ));
            }
            _ if func_from_name(name).is_some() => 1,
            _ => {
                let mut funcs: Vec<&str> = FUNCS.iter().map(|f| f.name()).collect();
                funcs.extend(["atan2", "pow", "if"]);
                if self.allow_der {
                    funcs.push("der");
                }
                let hint = match closest(name, &funcs) {
                    Some(c) => format!("; did you mean '{c}'?"),
                    None => String::new(),
                };
                let what = if self.scope.lookup(name).is_some() {
                    format!(
                        " ('{name}' is a value, not a function; there is no implicit multiplication)"
                    )
                } else {
                    String::new()
                };
                return Err(self.err(
                    name_span,
                    format!(
                        "unknown function '{name}'{}{hint} (functions: {})",
                        what,
                        funcs.join(", ")
                    ),
                ));
            }
        };
        let open = self.bump(); // '('
        let mut args = Vec::new();
        let mut depth = 0;
        if self.peek().tok == Tok::RParen {
            let close = self.bump();
            return Err(self.err(
                name_span.start..close.span.end,
                format!("wrong number of arguments: {name} takes {arity}, got 0"),
            ));
        }
        loop {
            let (a, d) = self.deeper(name_span.clone(), Self::comparison)?;
            depth = depth.max(d);
            args.push(a);
            let t = self.peek().clone();
            match t.tok {
                Tok::Comma => {
                    self.bump();
                }
                Tok::RParen => {
                    self.bump();
                    if args.len() != arity {
                        return Err(self.err(
                            name_span.start..t.span.end,
                            format!(
                                "wrong number of arguments: {name} takes {arity}, got {}",
                                args.len()
                            ),
                        ));
                    }
                    let end = t.span.end;
                    let mut it = args.into_iter();
                    let (a, b, c) = (it.next(), it.next(), it.next());
                    if let ("if", Some(a), Some(b), Some(c)) = (name, a.clone(), b.clone(), c) {
                        let tree = Tree::If(a.into(), b.into(), c.into());
                        return self.node(depth + 1, name_span.start..end, tree);
                    }
                    if let ("der", Some(a)) = (name, a.clone()) {
                        return self.node(depth + 1, name_span.start..end, Tree::Der(a.into()));
                    }
                    let tree = match (name, a, b) {
                        ("atan2", Some(a), Some(b)) => Tree::Atan2(a.into(), b.into()),
                        ("pow", Some(a), Some(b)) => Tree::Pow(a.into(), b.into()),
                        (_, Some(a), None) => match func_from_name(name) {
                            Some(f) => Tree::Func(f, a.into()),
                            None => {
                                return Err(
                                    self.err(name_span, format!("unknown function '{name}'"))
                                );
                            }
                        },
                        _ => {
                            return Err(
                                self.err(name_span, format!("wrong number of arguments to {name}"))
                            );
                        }
                    };
                    return self.node(depth + 1, name_span.start..end, tree);
                }
                Tok::End => {
                    return Err(self.err(
                        open.span,
                        format!("unbalanced parentheses: the '(' of {name}(...) is never closed"),
                    ));
                }
                other => {
                    return Err(self.err(
                        t.span,
                        format!(
                            "expected ',' or ')' in the arguments of {name}, found {}",
                            other.describe()
                        ),
                    ));
                }
            }
        }
    }
}

fn is_function_name(name: &str) -> bool {
    matches!(name, "atan2" | "pow" | "if" | "der") || func_from_name(name).is_some()
}

/// The value of a variable-free tree, if it is an integer in `i32` range (then `^` becomes
/// `powi`).
pub(crate) fn integer_constant(t: &Tree) -> Option<i32> {
    if t.has_vars() {
        return None;
    }
    let v = t.eval::<f64>(&[]);
    if v.is_finite() && v.fract().abs() < f64::EPSILON && v.abs() <= f64::from(i32::MAX) {
        // In range and integral: the conversion is exact.
        Some(v as i32)
    } else {
        None
    }
}

impl fmt::Display for Tree {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&super::print::tree_to_source(self, &[]))
    }
}
