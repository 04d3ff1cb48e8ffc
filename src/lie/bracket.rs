//! Symbolic Lie brackets of vector fields given as expressions, compiled for fast evaluation.

use std::collections::HashMap;

use super::words::Word;
use crate::expr::{Expr, Tape};

/// A vector field: one expression per state, in the state variables `Var(0..n)`.
pub type Field = Vec<Expr>;

/// The Jacobian `D f` (rows = components, columns = states).
pub fn jacobian(f: &[Expr], n: usize) -> Vec<Vec<Expr>> {
    let mut memos: Vec<HashMap<usize, Expr>> = (0..n).map(|_| HashMap::new()).collect();
    f.iter()
        .map(|fi| (0..n).map(|j| fi.diff_memo(j, &mut memos[j])).collect())
        .collect()
}

/// `D g · v`, the derivative of `g` along `v`.
fn along(jac_g: &[Vec<Expr>], v: &[Expr]) -> Field {
    jac_g
        .iter()
        .map(|row| {
            row.iter().zip(v).fold(Expr::zero(), |acc, (d, vj)| {
                Expr::add(acc, Expr::mul(d.clone(), vj.clone()))
            })
        })
        .collect()
}

/// The Lie bracket with the sign convention of this crate: `[f, g] = Dg·f − Df·g`.
pub fn lie_bracket(f: &[Expr], g: &[Expr]) -> Field {
    let n = f.len();
    let (jf, jg) = (jacobian(f, n), jacobian(g, n));
    along(&jg, f)
        .into_iter()
        .zip(along(&jf, g))
        .map(|(a, b)| Expr::sub(a, b))
        .collect()
}

/// The symbolic fields of a set of words over given generators, with memoised sub-brackets
/// and Jacobians.
pub struct BracketEngine {
    n: usize,
    fields: HashMap<Word, Field>,
    jacobians: HashMap<Word, Vec<Vec<Expr>>>,
}

impl BracketEngine {
    /// `generators[0]` is the drift, `generators[i]` the input field `f_i`; every field has the
    /// same number `n` of components, in the state variables.
    pub fn new(generators: &[Field]) -> BracketEngine {
        let n = generators.first().map_or(0, |g| g.len());
        let fields = generators
            .iter()
            .enumerate()
            .map(|(i, g)| (Word::Gen(i), g.clone()))
            .collect();
        BracketEngine {
            n,
            fields,
            jacobians: HashMap::new(),
        }
    }

    fn jac(&mut self, w: &Word) -> Vec<Vec<Expr>> {
        if let Some(j) = self.jacobians.get(w) {
            return j.clone();
        }
        let f = self.field(w);
        let j = jacobian(&f, self.n);
        self.jacobians.insert(w.clone(), j.clone());
        j
    }

    /// The field of word `w` (computed once).
    pub fn field(&mut self, w: &Word) -> Field {
        if let Some(f) = self.fields.get(w) {
            return f.clone();
        }
        let Word::Br(a, b) = w else {
            panic!("word {w} uses a generator that was not given");
        };
        let (fa, fb) = (self.field(a), self.field(b));
        let (ja, jb) = (self.jac(a), self.jac(b));
        let r: Field = along(&jb, &fa)
            .into_iter()
            .zip(along(&ja, &fb))
            .map(|(x, y)| Expr::sub(x, y))
            .collect();
        self.fields.insert(w.clone(), r.clone());
        r
    }
}

/// The brackets of a list of words, derived symbolically once and compiled into one
/// [`Tape`] with common subexpressions shared.
#[derive(Clone, Debug)]
pub struct BracketSet {
    pub words: Vec<Word>,
    formulas: Vec<Field>,
    tape: Tape,
    n: usize,
}

impl BracketSet {
    pub fn new(generators: &[Field], words: &[Word]) -> BracketSet {
        let mut engine = BracketEngine::new(generators);
        let formulas: Vec<Field> = words.iter().map(|w| engine.field(w)).collect();
        let n = generators.first().map_or(0, |g| g.len());
        let flat: Vec<Expr> = formulas.iter().flatten().cloned().collect();
        BracketSet {
            words: words.to_vec(),
            formulas,
            tape: Tape::compile(&flat),
            n,
        }
    }

    /// The brackets of `words` from a caller-owned engine (its memoised sub-brackets and
    /// Jacobians are reused across calls, e.g. generation by generation).
    pub fn with_engine(engine: &mut BracketEngine, words: &[Word], n: usize) -> BracketSet {
        let formulas: Vec<Field> = words.iter().map(|w| engine.field(w)).collect();
        let flat: Vec<Expr> = formulas.iter().flatten().cloned().collect();
        BracketSet {
            words: words.to_vec(),
            formulas,
            tape: Tape::compile(&flat),
            n,
        }
    }

    /// Number of states.
    pub fn n(&self) -> usize {
        self.n
    }
    pub fn len(&self) -> usize {
        self.words.len()
    }
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }
    /// The symbolic field of word `k`.
    pub fn formula(&self, k: usize) -> &[Expr] {
        &self.formulas[k]
    }
    /// Size of the compiled program.
    pub fn tape_len(&self) -> usize {
        self.tape.len()
    }

    /// One vector per word, at state `x`.
    pub fn eval(&self, x: &[f64]) -> Vec<Vec<f64>> {
        let mut flat = vec![0.0; self.n * self.words.len()];
        let mut regs = Vec::new();
        self.eval_into(x, &mut regs, &mut flat);
        flat.chunks(self.n.max(1)).map(|c| c.to_vec()).collect()
    }

    /// The fast path: all brackets at `x` into `out` (word-major: `out[k*n + i]` is component
    /// `i` of word `k`), with a caller-owned register file.
    #[inline]
    pub fn eval_into(&self, x: &[f64], regs: &mut Vec<f64>, out: &mut [f64]) {
        self.tape.eval_f64(x, regs, out);
    }
}
