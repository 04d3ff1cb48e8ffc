//! Sign symmetries of SOS programs, used to split Gram matrices into blocks.
//!
//! A sign symmetry is a vector `sigma` in `{-1, 1}^n` with `V(sigma x) = V(x)` for the given
//! invariant polynomials and `f(sigma x) = sigma f(x)` for the field (so `V'` is invariant
//! too). Writing `sigma = (-1)^s` with `s` in `GF(2)^n`, a monomial `x^e` is invariant iff
//! `s . e = 0 (mod 2)`, and `f_i(sigma x) = sigma_i f_i(x)` iff `s . (e + u_i) = 0` for every
//! monomial `x^e` of `f_i`: the symmetries are the null space of the `GF(2)` matrix whose rows
//! are these parity vectors (their span `R`). Two monomials `a`, `b` transform alike under
//! every symmetry iff `a - b mod 2` lies in `R`: their *class* is the parity vector reduced
//! modulo `R`, and `x^a x^b` is invariant iff `a` and `b` have the same class.
//!
//! Why this loses nothing (Gatermann and Parrilo; Löfberg's sign-symmetry reduction): if an
//! invariant `p` is `z^T Q z`, averaging over the group gives `p = z^T Q' z` with `Q'` the
//! block-diagonal part of `Q` (entries between classes cancel), PSD when `Q` is; and a convex
//! program whose data are invariant has an invariant solution (the group average of any
//! solution). It never enters a certificate: the exact validation checks the full Gram matrix
//! whatever its structure.

use super::poly::{Mono, Poly};

/// The span `R` of the parity vectors (a `GF(2)` echelon basis, bit `i` for variable `i`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SignSymmetry {
    n: usize,
    /// Echelon rows: each row's highest set bit is its pivot, distinct across rows.
    rows: Vec<u64>,
}

fn parity(e: &[u32]) -> u64 {
    e.iter()
        .enumerate()
        .filter(|(_, k)| *k % 2 == 1)
        .fold(0, |m, (i, _)| m | (1 << i))
}

impl SignSymmetry {
    /// No symmetry used: `R` is everything, every monomial has class 0.
    pub fn none(n: usize) -> Self {
        SignSymmetry {
            n,
            rows: (0..n.min(64)).map(|i| 1u64 << i).collect(),
        }
    }

    /// The sign symmetries of the `invariant` polynomials and the `field` (see the module
    /// documentation). More than 64 variables: none.
    pub fn of(invariant: &[&Poly], field: &[Poly]) -> Self {
        let n = invariant.first().map(|p| p.n_vars()).unwrap_or(field.len());
        let mut s = SignSymmetry { n, rows: vec![] };
        if n > 64 {
            return SignSymmetry::none(n);
        }
        for p in invariant {
            for e in p.terms().keys() {
                s.insert(parity(e));
            }
        }
        for (i, fi) in field.iter().enumerate() {
            for e in fi.terms().keys() {
                s.insert(parity(e) ^ (1 << i));
            }
        }
        s
    }

    fn reduce(&self, mut v: u64) -> u64 {
        for &r in &self.rows {
            let pivot = 63 - r.leading_zeros();
            if v >> pivot & 1 == 1 {
                v ^= r;
            }
        }
        v
    }

    fn insert(&mut self, v: u64) {
        let v = self.reduce(v);
        if v == 0 {
            return;
        }
        // Keep the rows sorted by decreasing pivot so that one pass reduces.
        let pivot = 63 - v.leading_zeros();
        for r in &mut self.rows {
            if *r >> pivot & 1 == 1 {
                *r ^= v;
            }
        }
        self.rows.push(v);
        self.rows
            .sort_unstable_by_key(|r| std::cmp::Reverse(63 - r.leading_zeros()));
    }

    /// The class of `x^e` (0: invariant).
    pub fn class(&self, e: &[u32]) -> u64 {
        self.reduce(parity(e))
    }

    /// Is `x^e` invariant under every symmetry?
    pub fn invariant(&self, e: &[u32]) -> bool {
        self.class(e) == 0
    }

    /// Number of sign symmetries (the identity included): `2^(n - rank R)`.
    pub fn order(&self) -> u64 {
        1u64 << (self.n.min(64) - self.rows.len()).min(63)
    }

    /// Positions in `basis` grouped by class (classes in order of first appearance).
    pub fn blocks(&self, basis: &[Mono]) -> Vec<Vec<usize>> {
        let mut classes: Vec<(u64, Vec<usize>)> = vec![];
        for (k, e) in basis.iter().enumerate() {
            let c = self.class(e);
            match classes.iter_mut().find(|(cc, _)| *cc == c) {
                Some((_, v)) => v.push(k),
                None => classes.push((c, vec![k])),
            }
        }
        classes.into_iter().map(|(_, v)| v).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::lyapunov::exact::Q;

    fn mono(e: &[u32]) -> Poly {
        Poly::monomial(e.to_vec(), Q::from_integer(1.into()))
    }

    #[test]
    fn reversed_van_der_pol_is_odd() {
        // x1' = -x2, x2' = x1 - x2 + x1^2 x2 and V quadratic: only x -> -x.
        let f = vec![
            mono(&[0, 1]),
            &(&mono(&[1, 0]) - &mono(&[0, 1])) + &mono(&[2, 1]),
        ];
        let v = &(&mono(&[2, 0]) + &mono(&[1, 1])) + &mono(&[0, 2]);
        let s = SignSymmetry::of(&[&v], &f);
        assert_eq!(s.order(), 2);
        assert!(s.invariant(&[1, 1]) && s.invariant(&[4, 0]) && !s.invariant(&[2, 1]));
        assert_eq!(s.class(&[1, 0]), s.class(&[0, 3]));
        let basis = crate::lyapunov::poly::monomials(2, 0, 2);
        let b = s.blocks(&basis);
        assert_eq!(b, vec![vec![0, 3, 4, 5], vec![1, 2]]);
    }

    #[test]
    fn decoupled_field_has_each_sign_and_none_is_one_block() {
        // x1' = -x1 + x1^3, x2' = -x2, V = x1^2 + x2^2: both signs separately (order 4).
        let f = vec![&mono(&[3, 0]) - &mono(&[1, 0]), mono(&[0, 1])];
        let v = &mono(&[2, 0]) + &mono(&[0, 2]);
        let s = SignSymmetry::of(&[&v], &f);
        assert_eq!(s.order(), 4);
        assert!(!s.invariant(&[1, 1]));
        // A cross term x1 x2 in V leaves only x -> -x.
        let v2 = &v + &mono(&[1, 1]);
        assert_eq!(SignSymmetry::of(&[&v2], &f).order(), 2);
        // x2^2 in f1 keeps only x2 -> -x2; with x1^2 in f2 as well, nothing is left.
        let g = vec![&f[0] + &mono(&[0, 2]), f[1].clone()];
        let sg = SignSymmetry::of(&[&v], &g);
        assert_eq!(sg.order(), 2);
        assert!(sg.invariant(&[1, 0]) && !sg.invariant(&[0, 1]));
        let h = vec![g[0].clone(), &g[1] + &mono(&[2, 0])];
        assert_eq!(SignSymmetry::of(&[&v], &h).order(), 1);
        let basis = crate::lyapunov::poly::monomials(2, 0, 3);
        assert_eq!(SignSymmetry::none(2).blocks(&basis).len(), 1);
    }
}
