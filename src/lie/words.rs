//! Bracket words and the P. Hall basis of the free Lie algebra.

use std::cmp::Ordering;
use std::fmt;
use std::sync::Arc;

/// A bracket word over generators `0..g` (generator 0 is the drift `f0`, generator `i` the
/// input field `f_i`). Cheap to clone.
#[derive(Clone, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Word {
    Gen(usize),
    Br(Arc<Word>, Arc<Word>),
}

impl Word {
    pub fn generator(i: usize) -> Word {
        Word::Gen(i)
    }
    /// Alias of [`Word::generator`].
    pub fn gen_(i: usize) -> Word {
        Word::Gen(i)
    }
    /// The bracket `[a, b]`.
    pub fn br(a: Word, b: Word) -> Word {
        Word::Br(Arc::new(a), Arc::new(b))
    }
    /// Total degree (number of generators).
    pub fn degree(&self) -> usize {
        match self {
            Word::Gen(_) => 1,
            Word::Br(a, b) => a.degree() + b.degree(),
        }
    }
    /// Number of occurrences of generator `g`.
    pub fn degree_in(&self, g: usize) -> usize {
        match self {
            Word::Gen(i) => usize::from(*i == g),
            Word::Br(a, b) => a.degree_in(g) + b.degree_in(g),
        }
    }
    /// Nesting depth (0 for a generator).
    pub fn depth(&self) -> usize {
        match self {
            Word::Gen(_) => 0,
            Word::Br(a, b) => 1 + a.depth().max(b.depth()),
        }
    }
    /// LaTeX form, e.g. `[f_1, [f_1, f_0]]`.
    pub fn to_latex(&self) -> String {
        match self {
            Word::Gen(i) => format!("f_{{{i}}}"),
            Word::Br(a, b) => format!("[{}, {}]", a.to_latex(), b.to_latex()),
        }
    }
}

impl fmt::Display for Word {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Word::Gen(i) => write!(f, "f{i}"),
            Word::Br(a, b) => write!(f, "[{a},{b}]"),
        }
    }
}

impl fmt::Debug for Word {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

/// Parse the plain form `[f1,[f1,f0]]` (spaces allowed).
pub fn parse_word(s: &str) -> Option<Word> {
    fn go(s: &[u8], i: &mut usize) -> Option<Word> {
        while *i < s.len() && s[*i] == b' ' {
            *i += 1;
        }
        match s.get(*i)? {
            b'f' => {
                *i += 1;
                let start = *i;
                while *i < s.len() && s[*i].is_ascii_digit() {
                    *i += 1;
                }
                std::str::from_utf8(&s[start..*i])
                    .ok()?
                    .parse()
                    .ok()
                    .map(Word::Gen)
            }
            b'[' => {
                *i += 1;
                let a = go(s, i)?;
                while *i < s.len() && s[*i] == b' ' {
                    *i += 1;
                }
                if s.get(*i) != Some(&b',') {
                    return None;
                }
                *i += 1;
                let b = go(s, i)?;
                while *i < s.len() && s[*i] == b' ' {
                    *i += 1;
                }
                if s.get(*i) != Some(&b']') {
                    return None;
                }
                *i += 1;
                Some(Word::br(a, b))
            }
            _ => None,
        }
    }
    let mut i = 0;
    let w = go(s.as_bytes(), &mut i)?;
    (s[i..].trim().is_empty()).then_some(w)
}

/// The P. Hall basis over `n_gens` generators up to `max_degree`, in the convention of Murray,
/// Li and Sastry (A Mathematical Introduction to Robotic Manipulation, Sec. 7.2):
/// generators `f0 < f1 < ...`; words ordered by degree, then by the order of generation; and
/// `[A, B]` is a basis element iff `A < B` and either `B` is a generator or `B = [C, D]` with
/// `C <= A`. The number of elements of each degree is given by Witt's formula
/// ([`witt_dimension`]), which the tests check.
pub fn hall_basis(n_gens: usize, max_degree: usize) -> Vec<Word> {
    let mut basis: Vec<Word> = (0..n_gens).map(Word::Gen).collect();
    if max_degree == 0 {
        return Vec::new();
    }
    // index of each word in the order; for the C <= A test
    let pos = |basis: &[Word], w: &Word| basis.iter().position(|x| x == w);
    let mut by_degree: Vec<(usize, usize)> = vec![(0, 0), (0, n_gens)]; // [start, end) per degree
    for d in 2..=max_degree {
        let start = basis.len();
        for da in 1..d {
            let db = d - da;
            let (a0, a1) = by_degree[da];
            let (b0, b1) = by_degree[db];
            for ia in a0..a1 {
                for ib in b0..b1 {
                    if ia >= ib {
                        continue; // need A < B
                    }
                    let (a, b) = (&basis[ia], &basis[ib]);
                    let ok = match b {
                        Word::Gen(_) => true,
                        Word::Br(c, _) => pos(&basis, c).is_some_and(|ic| ic <= ia),
                    };
                    if ok {
                        basis.push(Word::br(a.clone(), b.clone()));
                    }
                }
            }
        }
        let end = basis.len();
        by_degree.push((start, end));
    }
    basis
}

/// Witt's formula: the dimension of the degree-`d` part of the free Lie algebra on `k`
/// generators, `(1/d) sum_{e | d} mu(e) k^(d/e)`.
pub fn witt_dimension(k: usize, d: usize) -> usize {
    fn mobius(mut n: usize) -> i64 {
        let mut r = 1;
        let mut p = 2;
        while p * p <= n {
            if n.is_multiple_of(p) {
                n /= p;
                if n.is_multiple_of(p) {
                    return 0;
                }
                r = -r;
            }
            p += 1;
        }
        if n > 1 { -r } else { r }
    }
    let s: i64 = (1..=d)
        .filter(|e| d.is_multiple_of(*e))
        .map(|e| mobius(e) * (k as i64).pow((d / e) as u32))
        .sum();
    (s / d as i64) as usize
}

/// Order of words by degree first (used to sort candidate spanning sets).
pub fn by_degree(a: &Word, b: &Word) -> Ordering {
    a.degree().cmp(&b.degree())
}
