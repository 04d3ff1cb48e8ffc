//! Multivariate polynomials with exact rational coefficients.
//!
//! A monomial is its exponent vector (`Vec<u32>`, one entry per variable); a polynomial maps
//! monomials to nonzero [`Q`] coefficients. `f64` inputs convert exactly (every finite `f64` is
//! a dyadic rational), so a polynomial model given in floating point is represented exactly.

use super::exact::{self, Q};
use num_traits::{One, Signed, ToPrimitive, Zero};
use std::collections::BTreeMap;

/// An exponent vector.
pub type Mono = Vec<u32>;

/// A polynomial in `n` variables with exact rational coefficients.
#[derive(Clone, Debug, PartialEq)]
pub struct Poly {
    n: usize,
    terms: BTreeMap<Mono, Q>,
}

impl Poly {
    /// The zero polynomial in `n` variables.
    pub fn zero(n: usize) -> Self {
        Poly {
            n,
            terms: BTreeMap::new(),
        }
    }
    /// The constant `c`.
    pub fn constant(n: usize, c: Q) -> Self {
        let mut p = Poly::zero(n);
        p.add_term(vec![0; n], c);
        p
    }
    /// The variable `x_i`.
    pub fn var(n: usize, i: usize) -> Self {
        let mut e = vec![0; n];
        e[i] = 1;
        let mut p = Poly::zero(n);
        p.add_term(e, Q::one());
        p
    }
    /// The monomial `x^e` times `c`.
    pub fn monomial(e: Mono, c: Q) -> Self {
        let mut p = Poly::zero(e.len());
        p.add_term(e, c);
        p
    }
    /// `sum c_k x^{e_k}` from `f64` coefficients, exactly (`None` if one is not finite).
    pub fn from_f64_terms(n: usize, terms: &[(Mono, f64)]) -> Option<Self> {
        let mut p = Poly::zero(n);
        for (e, c) in terms {
            p.add_term(e.clone(), exact::exact(*c)?);
        }
        Some(p)
    }
    /// Number of variables.
    pub fn n_vars(&self) -> usize {
        self.n
    }
    /// The nonzero terms.
    pub fn terms(&self) -> &BTreeMap<Mono, Q> {
        &self.terms
    }
    /// Coefficient of `x^e`.
    pub fn coeff(&self, e: &[u32]) -> Q {
        self.terms.get(e).cloned().unwrap_or_else(Q::zero)
    }
    /// `self += c x^e`.
    pub fn add_term(&mut self, e: Mono, c: Q) {
        assert_eq!(
            e.len(),
            self.n,
            "monomial has the wrong number of variables"
        );
        if c.is_zero() {
            return;
        }
        let entry = self.terms.entry(e.clone()).or_insert_with(Q::zero);
        *entry += c;
        if entry.is_zero() {
            self.terms.remove(&e);
        }
    }
    pub fn is_zero(&self) -> bool {
        self.terms.is_empty()
    }
    /// Total degree (0 for the zero polynomial).
    pub fn degree(&self) -> u32 {
        self.terms.keys().map(|e| e.iter().sum()).max().unwrap_or(0)
    }
    /// Lowest total degree of a term (0 for the zero polynomial).
    pub fn min_degree(&self) -> u32 {
        self.terms.keys().map(|e| e.iter().sum()).min().unwrap_or(0)
    }
    /// `c self`.
    pub fn scale(&self, c: &Q) -> Poly {
        let mut p = Poly::zero(self.n);
        for (e, v) in &self.terms {
            p.add_term(e.clone(), v * c);
        }
        p
    }
    /// `self * other`.
    pub fn mul(&self, other: &Poly) -> Poly {
        let mut p = Poly::zero(self.n);
        for (e1, c1) in &self.terms {
            for (e2, c2) in &other.terms {
                let e: Mono = e1.iter().zip(e2).map(|(a, b)| a + b).collect();
                p.add_term(e, c1 * c2);
            }
        }
        p
    }
    /// `self^k`.
    pub fn pow(&self, k: u32) -> Poly {
        let mut p = Poly::constant(self.n, Q::one());
        for _ in 0..k {
            p = p.mul(self);
        }
        p
    }
    /// `d self / d x_i`.
    pub fn deriv(&self, i: usize) -> Poly {
        let mut p = Poly::zero(self.n);
        for (e, c) in &self.terms {
            if e[i] > 0 {
                let mut d = e.clone();
                d[i] -= 1;
                p.add_term(d, c * Q::from_integer(e[i].into()));
            }
        }
        p
    }
    /// The Lie derivative `grad(self) . f` along the vector field `f`.
    pub fn lie(&self, f: &[Poly]) -> Poly {
        let mut p = Poly::zero(self.n);
        for (i, fi) in f.iter().enumerate() {
            p = &p + &self.deriv(i).mul(fi);
        }
        p
    }
    /// The value at `x` (in `f64`).
    pub fn eval(&self, x: &[f64]) -> f64 {
        self.terms
            .iter()
            .map(|(e, c)| {
                c.to_f64().unwrap_or(f64::NAN)
                    * e.iter()
                        .zip(x)
                        .map(|(&k, &v)| v.powi(k as i32))
                        .product::<f64>()
            })
            .sum()
    }
    /// The homogeneous part of degree `d`.
    pub fn homogeneous_part(&self, d: u32) -> Poly {
        let mut p = Poly::zero(self.n);
        for (e, c) in &self.terms {
            if e.iter().sum::<u32>() == d {
                p.add_term(e.clone(), c.clone());
            }
        }
        p
    }
    /// `x^T x = sum x_i^2`.
    pub fn norm2(n: usize) -> Poly {
        let mut p = Poly::zero(n);
        for i in 0..n {
            let mut e = vec![0; n];
            e[i] = 2;
            p.add_term(e, Q::one());
        }
        p
    }
    /// A readable form in the given variable names, coefficients as decimals (for reports;
    /// the exact coefficients are in [`Poly::terms`]).
    pub fn to_string_with(&self, names: &[String]) -> String {
        if self.terms.is_empty() {
            return "0".into();
        }
        let mut out = String::new();
        // Highest degree first reads better.
        let mut ts: Vec<(&Mono, &Q)> = self.terms.iter().collect();
        ts.sort_by_key(|(e, _)| std::cmp::Reverse(e.iter().sum::<u32>()));
        for (k, (e, c)) in ts.into_iter().enumerate() {
            let v = c.to_f64().unwrap_or(f64::NAN);
            if k == 0 {
                if c.is_negative() {
                    out.push('-');
                }
            } else {
                out.push_str(if c.is_negative() { " - " } else { " + " });
            }
            let mag = v.abs();
            let mono: Vec<String> = e
                .iter()
                .enumerate()
                .filter(|(_, p)| **p > 0)
                .map(|(i, p)| {
                    let name = names.get(i).cloned().unwrap_or_else(|| format!("x{i}"));
                    if *p == 1 { name } else { format!("{name}^{p}") }
                })
                .collect();
            if mono.is_empty() {
                out.push_str(&format!("{mag}"));
            } else if c.abs().is_one() {
                out.push_str(&mono.join("*"));
            } else {
                out.push_str(&format!("{mag}*{}", mono.join("*")));
            }
        }
        out
    }
}

impl std::ops::Add<&Poly> for &Poly {
    type Output = Poly;
    fn add(self, rhs: &Poly) -> Poly {
        let mut p = self.clone();
        for (e, c) in &rhs.terms {
            p.add_term(e.clone(), c.clone());
        }
        p
    }
}

impl std::ops::Sub<&Poly> for &Poly {
    type Output = Poly;
    fn sub(self, rhs: &Poly) -> Poly {
        let mut p = self.clone();
        for (e, c) in &rhs.terms {
            p.add_term(e.clone(), -c.clone());
        }
        p
    }
}

/// All monomials in `n` variables with total degree in `lo..=hi`, graded (lowest degree
/// first), lexicographic within a degree.
pub fn monomials(n: usize, lo: u32, hi: u32) -> Vec<Mono> {
    let mut out = vec![];
    for d in lo..=hi {
        let mut cur = vec![0u32; n];
        fill(n, 0, d, &mut cur, &mut out);
    }
    out
}

fn fill(n: usize, i: usize, left: u32, cur: &mut Vec<u32>, out: &mut Vec<Mono>) {
    if n == 0 {
        if left == 0 {
            out.push(vec![]);
        }
        return;
    }
    if i == n - 1 {
        cur[i] = left;
        out.push(cur.clone());
        return;
    }
    for k in (0..=left).rev() {
        cur[i] = k;
        fill(n, i + 1, left - k, cur, out);
    }
    cur[i] = 0;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn q(v: i64) -> Q {
        Q::from_integer(v.into())
    }

    #[test]
    fn arithmetic_and_lie_derivative() {
        // V = x^2 + y^2, f = (-x + x^3, -y): V' = -2x^2 + 2x^4 - 2y^2.
        let (x, y) = (Poly::var(2, 0), Poly::var(2, 1));
        let v = &x.mul(&x) + &y.mul(&y);
        let f = vec![&x.pow(3) - &x, y.scale(&q(-1))];
        let vd = v.lie(&f);
        let want = Poly::from_f64_terms(
            2,
            &[(vec![2, 0], -2.0), (vec![4, 0], 2.0), (vec![0, 2], -2.0)],
        )
        .unwrap();
        assert_eq!(vd, want);
        assert_eq!(vd.degree(), 4);
        assert_eq!(vd.min_degree(), 2);
        assert!((vd.eval(&[0.5, 1.0]) - (-0.5 + 0.125 - 2.0)).abs() < 1e-15);
        assert!((&v - &v).is_zero());
    }

    #[test]
    fn monomial_counts() {
        // C(n + d, d) monomials of degree <= d.
        assert_eq!(monomials(2, 0, 2).len(), 6);
        assert_eq!(monomials(3, 0, 2).len(), 10);
        assert_eq!(monomials(2, 1, 4).len(), 14);
        assert_eq!(monomials(1, 0, 3), vec![vec![0], vec![1], vec![2], vec![3]]);
    }
}
