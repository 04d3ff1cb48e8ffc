//! Tokens of the expression language. Spans are byte ranges into the expression string.

use std::ops::Range;

use super::parser::ExprError;

/// One token of an expression.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Tok {
    Num(f64),
    Ident(String),
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    LParen,
    RParen,
    Comma,
    /// A comparison operator.
    Cmp(crate::expr::CmpOp),
    End,
}

impl Tok {
    /// How the token is named in an error message.
    pub(crate) fn describe(&self) -> String {
        match self {
            Tok::Num(_) => "a number".into(),
            Tok::Ident(s) => format!("the name '{s}'"),
            Tok::Plus => "'+'".into(),
            Tok::Minus => "'-'".into(),
            Tok::Star => "'*'".into(),
            Tok::Slash => "'/'".into(),
            Tok::Caret => "'^'".into(),
            Tok::LParen => "'('".into(),
            Tok::RParen => "')'".into(),
            Tok::Comma => "','".into(),
            Tok::Cmp(op) => format!("'{}'", op.symbol()),
            Tok::End => "the end of the expression".into(),
        }
    }
}

/// A token and where it is.
#[derive(Clone, Debug)]
pub(crate) struct Token {
    pub tok: Tok,
    pub span: Range<usize>,
}

/// Split `src` into tokens, ending with [`Tok::End`].
pub(crate) fn lex(src: &str) -> Result<Vec<Token>, ExprError> {
    let bytes = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let c = bytes[i];
        let start = i;
        let single = match c {
            b' ' | b'\t' | b'\n' | b'\r' => {
                i += 1;
                continue;
            }
            b'+' => Some(Tok::Plus),
            b'-' => Some(Tok::Minus),
            b'*' => Some(Tok::Star),
            b'/' => Some(Tok::Slash),
            b'^' => Some(Tok::Caret),
            b'(' => Some(Tok::LParen),
            b')' => Some(Tok::RParen),
            b',' => Some(Tok::Comma),
            _ => None,
        };
        if c == b'<' || c == b'>' {
            let eq = bytes.get(i + 1) == Some(&b'=');
            let op = match (c, eq) {
                (b'<', false) => crate::expr::CmpOp::Lt,
                (b'<', true) => crate::expr::CmpOp::Le,
                (_, false) => crate::expr::CmpOp::Gt,
                (_, true) => crate::expr::CmpOp::Ge,
            };
            i += if eq { 2 } else { 1 };
            out.push(Token {
                tok: Tok::Cmp(op),
                span: start..i,
            });
            continue;
        }
        if let Some(tok) = single {
            i += 1;
            out.push(Token {
                tok,
                span: start..i,
            });
            continue;
        }
        if c.is_ascii_digit() || c == b'.' {
            i = lex_number(src, start)?;
            let text = &src[start..i];
            let value: f64 = text
                .parse()
                .map_err(|_| ExprError::new(src, start..i, format!("malformed number '{text}'")))?;
            if !value.is_finite() {
                return Err(ExprError::new(
                    src,
                    start..i,
                    format!("the number '{text}' is not finite in double precision"),
                ));
            }
            out.push(Token {
                tok: Tok::Num(value),
                span: start..i,
            });
            continue;
        }
        if c.is_ascii_alphabetic() || c == b'_' {
            while i < bytes.len() && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_') {
                i += 1;
            }
            out.push(Token {
                tok: Tok::Ident(src[start..i].to_string()),
                span: start..i,
            });
            continue;
        }
        // Anything else, possibly a multi-byte character: report it whole.
        let ch = src[start..].chars().next().unwrap_or('?');
        let end = start + ch.len_utf8();
        let hint = match ch {
            '[' | ']' | '{' | '}' => " (only round parentheses group)",
            '=' | '!' => " (comparisons are < <= > >=; there is no equality test or assignment)",
            _ => "",
        };
        return Err(ExprError::new(
            src,
            start..end,
            format!("unexpected character '{}'{hint}", ch.escape_default()),
        ));
    }
    out.push(Token {
        tok: Tok::End,
        span: bytes.len()..bytes.len(),
    });
    Ok(out)
}

/// The end of the number starting at `start`: `digits [. digits] [(e|E) [+|-] digits]` or
/// `. digits [...]`.
fn lex_number(src: &str, start: usize) -> Result<usize, ExprError> {
    let b = src.as_bytes();
    let digits = |mut i: usize| {
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        i
    };
    let mut i = digits(start);
    let int_digits = i - start;
    let mut frac_digits = 0;
    if i < b.len() && b[i] == b'.' {
        let j = digits(i + 1);
        frac_digits = j - i - 1;
        i = j;
    }
    if int_digits + frac_digits == 0 {
        return Err(ExprError::new(
            src,
            start..i,
            "a '.' that is not part of a number".into(),
        ));
    }
    if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
        let mut j = i + 1;
        if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
            j += 1;
        }
        let k = digits(j);
        if k == j {
            return Err(ExprError::new(
                src,
                start..k.max(i + 1),
                format!(
                    "malformed number '{}': an exponent needs digits (and there is no implicit multiplication: write 2*e)",
                    &src[start..k.max(i + 1)]
                ),
            ));
        }
        i = k;
    }
    if i < b.len() && (b[i].is_ascii_alphabetic() || b[i] == b'_' || b[i] == b'.') {
        return Err(ExprError::new(
            src,
            start..i + 1,
            format!(
                "a number directly followed by '{}' (there is no implicit multiplication: write 2*x)",
                b[i] as char
            ),
        ));
    }
    Ok(i)
}
