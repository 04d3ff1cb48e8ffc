//! A LaTeX-subset to Typst-math converter for the formulas in report text.
//!
//! The supported subset is what the paper's formulas and the toolkit's details use:
//! `\frac{a}{b}`, `^{..}`, `_{..}`, function names (`\sin`, `\cos`, `\tan`, `\arctan`, `\exp`,
//! `\ln`, `\log`, `\det`, `\max`, `\min`, ...), `\sqrt{..}`, Greek letters, accents (`\dot`,
//! `\ddot`, `\hat`, `\bar`, `\tilde`, `\vec`), the environments `aligned`, `pmatrix`,
//! `bmatrix`, `vmatrix`, `matrix` and `cases`, `\left( .. \right)`, relations and operators
//! (`\cdot \times \le \ge \ne \to \in \pm \mp \infty \partial \nabla \approx \sim`, ...),
//! spacing (`\quad`, `\qquad`, `\,`, `\;`), `\mathrm{..}`, `\text{..}`, `\operatorname{..}`,
//! `\mathbb{..}`, `\mathbf{..}`, `\mathcal{..}`, `\mathfrak{..}`, brackets `[f_1, f_0]` and
//! multi-line formulas with `\\` and `&`.
//!
//! Anything else is an error ([`LatexError`]): the PDF renderer then falls back to showing the
//! LaTeX source verbatim, and the tests require every formula of a run to convert.

use std::fmt;

/// Why a formula could not be converted.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LatexError {
    /// The formula as given.
    pub source: String,
    /// What went wrong (e.g. `unknown command \foo`).
    pub message: String,
}

impl fmt::Display for LatexError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "cannot typeset `{}`: {}", self.source, self.message)
    }
}

impl std::error::Error for LatexError {}

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    /// `\name` (letters) or `\c` for a single non-letter `c`.
    Cmd(String),
    Char(char),
    Open,
    Close,
}

fn tokenize(s: &str) -> Result<Vec<Tok>, String> {
    let chars: Vec<char> = s.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < chars.len() {
        let c = chars[i];
        match c {
            '\\' => {
                i += 1;
                let Some(&n) = chars.get(i) else {
                    return Err("a lone backslash at the end".into());
                };
                if n.is_ascii_alphabetic() {
                    let start = i;
                    while i < chars.len() && chars[i].is_ascii_alphabetic() {
                        i += 1;
                    }
                    out.push(Tok::Cmd(chars[start..i].iter().collect()));
                    continue;
                }
                out.push(Tok::Cmd(n.to_string()));
            }
            '{' => out.push(Tok::Open),
            '}' => out.push(Tok::Close),
            c => out.push(Tok::Char(c)),
        }
        i += 1;
    }
    Ok(out)
}

/// Converts a LaTeX-subset formula into Typst math markup (without the surrounding `$`).
///
/// # Errors
/// [`LatexError`] for unknown commands or environments and unbalanced groups.
///
/// # Examples
/// ```
/// use nlcheck::report::latex_to_typst;
/// assert_eq!(latex_to_typst(r"\frac{1}{m}\sin\beta").unwrap(), "frac(1, m) sin beta");
/// ```
pub fn latex_to_typst(src: &str) -> Result<String, LatexError> {
    let err = |message: String| LatexError {
        source: src.to_string(),
        message,
    };
    let toks = tokenize(src).map_err(err)?;
    let mut p = Parser { toks, pos: 0 };
    let body = p.seq(Ctx::Top).map_err(err)?;
    if p.pos < p.toks.len() {
        return Err(err(format!("unexpected {:?}", p.toks[p.pos])));
    }
    Ok(body)
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Ctx {
    /// The whole formula (rows split by `\\` become Typst line breaks).
    Top,
    /// Inside `{ .. }`.
    Group,
    /// Inside a matrix-like environment: `&` separates cells, `\\` rows.
    Matrix,
    /// Inside `aligned`: like Top, but ended by `\end`.
    Aligned,
    /// Inside `\left .. \right`.
    LeftRight,
}

struct Parser {
    toks: Vec<Tok>,
    pos: usize,
}

/// Output builder: joins atoms with single spaces, attaches scripts directly.
#[derive(Default)]
struct Out {
    s: String,
}

impl Out {
    fn atom(&mut self, a: &str) {
        if a.is_empty() {
            return;
        }
        let tight = self.s.ends_with(['(', '[', ' ', '\n']) && !self.s.ends_with("\\(")
            || a.starts_with([')', ']', ',', ';']);
        if !self.s.is_empty() && !tight {
            self.s.push(' ');
        }
        self.s.push_str(a);
    }
    fn script(&mut self, op: char, arg: &str) {
        // A script with no base (e.g. `^t` at the start) needs an empty base in Typst.
        if self.s.is_empty() || self.s.ends_with([' ', '\n', '(']) {
            self.s.push_str("zws");
        }
        self.s.push(op);
        self.s.push_str(arg);
    }
    fn raw(&mut self, r: &str) {
        self.s.push_str(r);
    }
}

/// Wraps a script argument: single atoms go bare, anything else in parentheses (which Typst
/// removes for script arguments).
fn script_arg(a: &str) -> String {
    let simple = !a.is_empty()
        && (a
            .chars()
            .all(|c| c.is_ascii_alphanumeric() && !a.starts_with(char::is_numeric))
            || a.chars().all(|c| c.is_ascii_digit())
            || a.chars().count() == 1);
    if simple {
        a.to_string()
    } else {
        format!("({a})")
    }
}

/// Function arguments in Typst math are separated by `,` (and `;` in matrices): commas at
/// the top level of an argument become literal text so they do not split it.
fn protect(arg: &str) -> String {
    let mut out = String::with_capacity(arg.len());
    let mut depth = 0i32;
    let mut in_str = false;
    let mut prev = '\0';
    for c in arg.chars() {
        match c {
            '"' if prev != '\\' => in_str = !in_str,
            '(' | '[' if !in_str && prev != '\\' => depth += 1,
            ')' | ']' if !in_str && prev != '\\' => depth -= 1,
            ',' | ';' if !in_str && depth <= 0 => {
                out.push_str(if c == ',' { "#\",\"" } else { "#\";\"" });
                prev = c;
                continue;
            }
            _ => {}
        }
        out.push(c);
        prev = c;
    }
    out
}

fn typst_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn greek(name: &str) -> Option<&'static str> {
    Some(match name {
        "alpha" => "alpha",
        "beta" => "beta",
        "gamma" => "gamma",
        "delta" => "delta",
        "epsilon" => "epsilon.alt",
        "varepsilon" => "epsilon",
        "zeta" => "zeta",
        "eta" => "eta",
        "theta" => "theta",
        "vartheta" => "theta.alt",
        "iota" => "iota",
        "kappa" => "kappa",
        "lambda" => "lambda",
        "mu" => "mu",
        "nu" => "nu",
        "xi" => "xi",
        "pi" => "pi",
        "varpi" => "pi.alt",
        "rho" => "rho",
        "varrho" => "rho.alt",
        "sigma" => "sigma",
        "varsigma" => "sigma.alt",
        "tau" => "tau",
        "upsilon" => "upsilon",
        "phi" => "phi.alt",
        "varphi" => "phi",
        "chi" => "chi",
        "psi" => "psi",
        "omega" => "omega",
        "Gamma" => "Gamma",
        "Delta" => "Delta",
        "Theta" => "Theta",
        "Lambda" => "Lambda",
        "Xi" => "Xi",
        "Pi" => "Pi",
        "Sigma" => "Sigma",
        "Upsilon" => "Upsilon",
        "Phi" => "Phi",
        "Psi" => "Psi",
        "Omega" => "Omega",
        _ => return None,
    })
}

fn symbol(name: &str) -> Option<&'static str> {
    Some(match name {
        "cdot" => "dot.op",
        "times" => "times",
        "le" | "leq" => "<=",
        "ge" | "geq" => ">=",
        "ne" | "neq" => "!=",
        "to" | "rightarrow" => "->",
        "leftarrow" | "gets" => "<-",
        "Rightarrow" | "implies" => "=>",
        "Leftarrow" => "arrow.l.double",
        "Leftrightarrow" | "iff" => "<=>",
        "leftrightarrow" => "<->",
        "mapsto" => "arrow.r.bar",
        "in" => "in",
        "notin" => "in.not",
        "subset" => "subset",
        "subseteq" => "subset.eq",
        "cup" => "union",
        "cap" => "inter",
        "pm" => "plus.minus",
        "mp" => "minus.plus",
        "infty" => "infinity",
        "partial" => "partial",
        "nabla" => "nabla",
        "approx" => "approx",
        "sim" => "tilde.op",
        "simeq" => "tilde.eq",
        "equiv" => "equiv",
        "propto" => "prop",
        "ll" => "<<",
        "gg" => ">>",
        "succ" => "succ",
        "prec" => "prec",
        "succeq" => "succ.eq",
        "preceq" => "prec.eq",
        "forall" => "forall",
        "exists" => "exists",
        "circ" => "compose",
        "star" => "star.op",
        "ast" => "ast.op",
        "dagger" => "dagger",
        "top" => "top",
        "perp" => "perp",
        "parallel" => "parallel",
        "mid" => "mid",
        "ldots" | "dots" => "...",
        "cdots" => "dots.c",
        "vdots" => "dots.v",
        "ddots" => "dots.down",
        "sum" => "sum",
        "prod" => "product",
        "int" => "integral",
        "oint" => "integral.cont",
        "quad" => "quad",
        "qquad" => "wide",
        "langle" => "chevron.l",
        "rangle" => "chevron.r",
        "lVert" | "rVert" | "Vert" => "‖",
        "lvert" | "rvert" | "vert" => "|",
        "emptyset" | "varnothing" => "emptyset",
        "ell" => "ell",
        "hbar" => "ħ",
        "neg" | "lnot" => "not",
        "wedge" | "land" => "and",
        "vee" | "lor" => "or",
        "setminus" => "without",
        "colon" => "colon",
        "deg" => "deg",
        _ => return None,
    })
}

/// Function-like operator names that Typst knows as upright operators.
fn operator(name: &str) -> Option<&'static str> {
    Some(match name {
        "sin" => "sin",
        "cos" => "cos",
        "tan" => "tan",
        "cot" => "cot",
        "sec" => "sec",
        "csc" => "csc",
        "arcsin" => "arcsin",
        "arccos" => "arccos",
        "arctan" => "arctan",
        "sinh" => "sinh",
        "cosh" => "cosh",
        "tanh" => "tanh",
        "exp" => "exp",
        "ln" => "ln",
        "log" => "log",
        "lg" => "lg",
        "det" => "det",
        "dim" => "dim",
        "ker" => "ker",
        "max" => "max",
        "min" => "min",
        "sup" => "sup",
        "inf" => "inf",
        "lim" => "lim",
        "liminf" => "liminf",
        "limsup" => "limsup",
        "arg" => "arg",
        "gcd" => "gcd",
        "Pr" => "Pr",
        "tr" => "tr",
        "mod" => "mod",
        _ => return None,
    })
}

fn accent(name: &str) -> Option<&'static str> {
    Some(match name {
        "dot" => "dot",
        "ddot" => "dot.double",
        "dddot" => "dot.triple",
        "hat" | "widehat" => "hat",
        "bar" => "macron",
        "overline" => "overline",
        "underline" => "underline",
        "tilde" | "widetilde" => "tilde",
        "vec" => "arrow",
        "check" => "caron",
        "breve" => "breve",
        _ => return None,
    })
}

fn delimiter(t: &Tok) -> Result<&'static str, String> {
    Ok(match t {
        Tok::Char('(') => "(",
        Tok::Char(')') => ")",
        Tok::Char('[') => "[",
        Tok::Char(']') => "]",
        Tok::Char('|') => "|",
        Tok::Char('.') => "",
        Tok::Cmd(c) if c == "{" => "\\{",
        Tok::Cmd(c) if c == "}" => "\\}",
        Tok::Cmd(c) if c == "|" => "||",
        Tok::Cmd(c) if c == "langle" => "chevron.l",
        Tok::Cmd(c) if c == "rangle" => "chevron.r",
        Tok::Cmd(c) if c == "lVert" || c == "rVert" => "||",
        Tok::Cmd(c) if c == "lvert" || c == "rvert" => "|",
        t => return Err(format!("unsupported delimiter {t:?}")),
    })
}

impl Parser {
    fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos)
    }

    fn next(&mut self) -> Option<Tok> {
        let t = self.toks.get(self.pos).cloned();
        self.pos += 1;
        t
    }

    fn skip_spaces(&mut self) {
        while matches!(self.peek(), Some(Tok::Char(c)) if c.is_whitespace()) {
            self.pos += 1;
        }
    }

    /// A mandatory argument: `{...}` or a single token.
    fn arg(&mut self) -> Result<String, String> {
        self.skip_spaces();
        match self.peek() {
            Some(Tok::Open) => {
                self.pos += 1;
                let s = self.seq(Ctx::Group)?;
                self.expect_close()?;
                Ok(s)
            }
            Some(_) => {
                let mut out = Out::default();
                self.item(&mut out, Ctx::Group)?;
                Ok(out.s)
            }
            None => Err("missing argument".into()),
        }
    }

    /// The raw text of a `{...}` argument (for `\text`, `\operatorname`, environment names).
    fn text_arg(&mut self) -> Result<String, String> {
        self.skip_spaces();
        if self.next() != Some(Tok::Open) {
            return Err("expected `{`".into());
        }
        let mut s = String::new();
        let mut depth = 0;
        loop {
            match self.next() {
                Some(Tok::Open) => {
                    depth += 1;
                    s.push('{');
                }
                Some(Tok::Close) if depth == 0 => return Ok(s),
                Some(Tok::Close) => {
                    depth -= 1;
                    s.push('}');
                }
                Some(Tok::Char(c)) => s.push(c),
                Some(Tok::Cmd(c)) if c.len() == 1 => s.push_str(&c),
                Some(Tok::Cmd(c)) if c == "quad" || c == "qquad" => s.push(' '),
                Some(Tok::Cmd(c)) => return Err(format!("command \\{c} inside text")),
                None => return Err("unclosed `{`".into()),
            }
        }
    }

    fn expect_close(&mut self) -> Result<(), String> {
        match self.next() {
            Some(Tok::Close) => Ok(()),
            t => Err(format!("expected `}}`, found {t:?}")),
        }
    }

    /// A sequence until the end of the context. Leaves the terminator unconsumed.
    fn seq(&mut self, ctx: Ctx) -> Result<String, String> {
        let mut out = Out::default();
        loop {
            match self.peek() {
                None => {
                    return match ctx {
                        Ctx::Top => Ok(out.s),
                        Ctx::Group => Err("unclosed `{`".into()),
                        Ctx::LeftRight => Err("\\left without \\right".into()),
                        _ => Err("unclosed environment".into()),
                    };
                }
                Some(Tok::Close) => {
                    return if ctx == Ctx::Group {
                        Ok(out.s)
                    } else {
                        Err("unbalanced `}`".into())
                    };
                }
                Some(Tok::Cmd(c)) if c == "end" => {
                    return if matches!(ctx, Ctx::Matrix | Ctx::Aligned) {
                        Ok(out.s)
                    } else {
                        Err("\\end without \\begin".into())
                    };
                }
                Some(Tok::Cmd(c)) if c == "right" => {
                    return if ctx == Ctx::LeftRight {
                        Ok(out.s)
                    } else {
                        Err("\\right without \\left".into())
                    };
                }
                Some(Tok::Char('&')) if ctx == Ctx::Matrix => return Ok(out.s),
                Some(Tok::Cmd(c)) if c == "\\" && ctx == Ctx::Matrix => return Ok(out.s),
                _ => self.item(&mut out, ctx)?,
            }
        }
    }

    /// One item (atom with its scripts) appended to `out`.
    fn item(&mut self, out: &mut Out, ctx: Ctx) -> Result<(), String> {
        let Some(t) = self.next() else {
            return Err("unexpected end".into());
        };
        match t {
            Tok::Char(c) if c.is_whitespace() => {}
            Tok::Char(c @ ('_' | '^')) => {
                let a = self.arg()?;
                out.script(c, &script_arg(&a));
            }
            Tok::Char('\'') => out.raw("'"),
            Tok::Char('&') => match ctx {
                Ctx::Top | Ctx::Aligned | Ctx::Group => out.atom("&"),
                _ => return Err("`&` outside an environment".into()),
            },
            Tok::Char(c) if c.is_ascii_alphabetic() => out.atom(&c.to_string()),
            Tok::Char(c) if c.is_ascii_digit() || c == '.' => {
                // Keep numbers together: `12.5` stays one atom.
                let mut num = c.to_string();
                while let Some(Tok::Char(d)) = self.peek() {
                    if d.is_ascii_digit() || (*d == '.' && !num.contains('.')) {
                        num.push(*d);
                        self.pos += 1;
                    } else {
                        break;
                    }
                }
                out.atom(&num);
            }
            Tok::Char(c) => {
                let s = match c {
                    '+' | '-' | '=' | '<' | '>' | '(' | ')' | '[' | ']' | ',' | ';' | ':' | '!'
                    | '|' | '?' => c.to_string(),
                    // A bare `/` would make a Typst fraction.
                    '/' => "\\/".into(),
                    '*' => "ast.op".into(),
                    '~' => "space.nobreak".into(),
                    '"' => "\\\"".into(),
                    '#' | '$' | '%' => return Err(format!("unsupported character `{c}`")),
                    c if c.is_alphabetic() => c.to_string(),
                    c => format!("\\u{{{:x}}}", c as u32),
                };
                out.atom(&s);
            }
            Tok::Open => {
                let s = self.seq(Ctx::Group)?;
                self.expect_close()?;
                // A LaTeX group is invisible: parentheses-free grouping in Typst.
                out.atom(if s.is_empty() { "zws" } else { &s });
            }
            Tok::Close => return Err("unbalanced `}`".into()),
            Tok::Cmd(c) => self.command(&c, out, ctx)?,
        }
        Ok(())
    }

    fn command(&mut self, c: &str, out: &mut Out, ctx: Ctx) -> Result<(), String> {
        if let Some(g) = greek(c).or_else(|| symbol(c)).or_else(|| operator(c)) {
            out.atom(g);
            return Ok(());
        }
        if let Some(a) = accent(c) {
            let x = self.arg()?;
            out.atom(&format!("{a}({})", protect(&x)));
            return Ok(());
        }
        match c {
            "frac" | "dfrac" | "tfrac" => {
                let a = self.arg()?;
                let b = self.arg()?;
                out.atom(&format!("frac({}, {})", protect(&a), protect(&b)));
            }
            "sqrt" => {
                self.skip_spaces();
                if self.peek() == Some(&Tok::Char('[')) {
                    self.pos += 1;
                    let mut n = Out::default();
                    while self.peek() != Some(&Tok::Char(']')) {
                        if self.peek().is_none() {
                            return Err("unclosed `[` in \\sqrt".into());
                        }
                        self.item(&mut n, Ctx::Group)?;
                    }
                    self.pos += 1;
                    let x = self.arg()?;
                    out.atom(&format!("root({}, {})", protect(&n.s), protect(&x)));
                } else {
                    let x = self.arg()?;
                    out.atom(&format!("sqrt({})", protect(&x)));
                }
            }
            "text" | "textrm" | "mbox" | "textit" | "textbf" => {
                let t = self.text_arg()?;
                let s = typst_string(&t);
                out.atom(&match c {
                    "textit" => format!("italic({s})"),
                    "textbf" => format!("bold({s})"),
                    _ => s,
                });
            }
            "operatorname" => {
                let t = self.text_arg()?;
                out.atom(&format!("op({})", typst_string(&t)));
            }
            "mathrm" | "mathbf" | "mathit" | "mathsf" | "mathtt" | "mathcal" | "mathfrak"
            | "mathbb" | "boldsymbol" => {
                let x = self.arg()?;
                let f = match c {
                    "mathrm" => "upright",
                    "mathbf" | "boldsymbol" => "bold",
                    "mathit" => "italic",
                    "mathsf" => "sans",
                    "mathtt" => "mono",
                    "mathcal" => "cal",
                    "mathfrak" => "frak",
                    _ => "bb",
                };
                let known_bb = ["R", "C", "N", "Z", "Q"];
                if f == "bb" && known_bb.contains(&x.as_str()) {
                    out.atom(&format!("{x}{x}"));
                } else if f == "upright" && x.split(' ').count() > 1 && !x.contains('(') {
                    // `\mathrm{rank}`: a word, not a product of letters.
                    out.atom(&typst_string(&x.replace(' ', "")));
                } else {
                    out.atom(&format!("{f}({})", protect(&x)));
                }
            }
            "left" => {
                self.skip_spaces();
                let d = self.next().ok_or("\\left at the end")?;
                let open = delimiter(&d)?;
                let inner = self.seq(Ctx::LeftRight)?;
                self.pos += 1; // \right
                self.skip_spaces();
                let d = self.next().ok_or("\\right at the end")?;
                let close = delimiter(&d)?;
                let inner = if inner.is_empty() {
                    "zws".to_string()
                } else if matches!(open, "(" | "[") {
                    inner
                } else {
                    protect(&inner)
                };
                out.atom(&format!("lr({open} {inner} {close})"));
            }
            "big" | "Big" | "bigg" | "Bigg" | "bigl" | "bigr" | "Bigl" | "Bigr" => {}
            "begin" => {
                let env = self.text_arg()?;
                self.environment(&env, out)?;
            }
            "\\" => match ctx {
                Ctx::Top | Ctx::Aligned => out.raw(" \\\n"),
                _ => return Err("`\\\\` outside a multi-line context".into()),
            },
            "," | ":" | ">" => out.atom("thin"),
            ";" => out.atom("med"),
            "!" => {}
            " " => out.atom("space"),
            "{" => out.atom("\\{"),
            "}" => out.atom("\\}"),
            "|" => out.atom("‖"),
            "%" | "#" | "$" | "&" | "_" => out.atom(&format!("\\{c}")),
            "displaystyle" | "textstyle" | "limits" | "nolimits" => {}
            _ => return Err(format!("unknown command \\{c}")),
        }
        Ok(())
    }

    fn environment(&mut self, env: &str, out: &mut Out) -> Result<(), String> {
        match env {
            "aligned" | "align" | "align*" | "gathered" | "split" => {
                let s = self.seq(Ctx::Aligned)?;
                self.end(env)?;
                out.atom(&s);
            }
            "pmatrix" | "bmatrix" | "vmatrix" | "Vmatrix" | "matrix" | "cases" => {
                let mut rows: Vec<Vec<String>> = vec![vec![]];
                loop {
                    let cell = self.seq(Ctx::Matrix)?;
                    rows.last_mut()
                        .ok_or("empty matrix")?
                        .push(cell.trim().to_string());
                    match self.next() {
                        Some(Tok::Char('&')) => {}
                        Some(Tok::Cmd(c)) if c == "\\" => rows.push(vec![]),
                        Some(Tok::Cmd(c)) if c == "end" => break,
                        t => return Err(format!("unexpected {t:?} in {env}")),
                    }
                }
                self.pos -= 1;
                self.end(env)?;
                // A trailing `\\` leaves an empty last row.
                if rows.len() > 1 && rows.last().is_some_and(|r| r.iter().all(String::is_empty)) {
                    rows.pop();
                }
                let cell = |c: &String| {
                    if c.is_empty() {
                        "zws".to_string()
                    } else {
                        protect(c)
                    }
                };
                if env == "cases" {
                    let items: Vec<String> = rows
                        .iter()
                        .map(|r| r.iter().map(cell).collect::<Vec<_>>().join(" & "))
                        .collect();
                    out.atom(&format!("cases({})", items.join(", ")));
                } else {
                    let delim = match env {
                        "pmatrix" => "",
                        "bmatrix" => "delim: \"[\", ",
                        "vmatrix" => "delim: \"|\", ",
                        "Vmatrix" => "delim: \"||\", ",
                        _ => "delim: #none, ",
                    };
                    let body: Vec<String> = rows
                        .iter()
                        .map(|r| r.iter().map(cell).collect::<Vec<_>>().join(", "))
                        .collect();
                    out.atom(&format!("mat({delim}{})", body.join("; ")));
                }
            }
            _ => return Err(format!("unknown environment {env}")),
        }
        Ok(())
    }

    fn end(&mut self, env: &str) -> Result<(), String> {
        match self.next() {
            Some(Tok::Cmd(c)) if c == "end" => {}
            t => return Err(format!("expected \\end{{{env}}}, found {t:?}")),
        }
        let name = self.text_arg()?;
        if name == env {
            Ok(())
        } else {
            Err(format!("\\begin{{{env}}} ended by \\end{{{name}}}"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(s: &str) -> String {
        latex_to_typst(s).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn fractions_functions_and_greek() {
        assert_eq!(
            t(r"\frac{1}{m}\alpha\sin(\beta)"),
            "frac(1, m) alpha sin (beta)"
        );
        assert_eq!(t(r"\sqrt{x^2 + y^2}"), "sqrt(x^2 + y^2)");
        assert_eq!(t(r"\dot{x}_1 = \ddot{y}"), "dot(x)_1 = dot.double(y)");
        assert_eq!(
            t(r"\varepsilon \epsilon \phi"),
            "epsilon epsilon.alt phi.alt"
        );
        assert_eq!(t("a/b"), "a \\/ b");
        assert_eq!(t(r"\frac{a, b}{c}"), "frac(a#\",\" b, c)");
        assert_eq!(t(r"\frac{f(x, y)}{2}"), "frac(f (x, y), 2)");
    }

    #[test]
    fn scripts_get_parentheses_when_needed() {
        assert_eq!(t("x^{ab}"), "x^(a b)");
        assert_eq!(t("k_1^x"), "k_1^x");
        assert_eq!(t(r"\tau_\psi^r"), "tau_psi^r");
        assert_eq!(t("x_{12}"), "x_12");
        assert_eq!(t("e^{-t}"), "e^(- t)");
    }

    #[test]
    fn matrices_and_delimiters() {
        assert_eq!(t(r"\begin{pmatrix} a \\ b \end{pmatrix}"), "mat(a; b)");
        assert_eq!(
            t(r"\begin{pmatrix} a & b \\ c & d \end{pmatrix}"),
            "mat(a, b; c, d)"
        );
        assert_eq!(
            t(r"\left(\frac{t}{\varepsilon}\right)"),
            "lr(( frac(t, epsilon) ))"
        );
        assert_eq!(t(r"\{f_1\}"), "\\{ f_1 \\}");
    }

    #[test]
    fn text_and_words() {
        assert_eq!(t(r"\text{span}\{x\}"), "\"span\" \\{ x \\}");
        assert_eq!(t(r"\operatorname{rank} A"), "op(\"rank\") A");
        assert_eq!(t(r"\mathbb{R}^6"), "RR^6");
        assert_eq!(t(r"\mathrm{d}t"), "upright(d) t");
    }

    #[test]
    fn multi_line_aligned() {
        let s = t(r"\begin{aligned} a &= b \\ c &= d \end{aligned}");
        assert_eq!(s, "a & = b \\\nc & = d");
    }

    #[test]
    fn unknown_commands_and_bad_groups_are_errors() {
        assert!(latex_to_typst(r"\foo x").is_err());
        assert!(latex_to_typst(r"\frac{1}{").is_err());
        assert!(latex_to_typst(r"a}").is_err());
        assert!(latex_to_typst(r"\begin{tabular}x\end{tabular}").is_err());
        assert!(latex_to_typst(r"\left( x").is_err());
    }
}
