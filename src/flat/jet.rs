//! Univariate truncated Taylor polynomials ("jets") of run-time order.
//!
//! A [`Jet`] holds the Taylor coefficients `c[k] = f^(k)(t0) / k!` of a function of one
//! variable at a point, up to a truncation order chosen at run time. Arithmetic and the
//! elementary functions propagate these coefficients exactly (up to floating-point rounding) by
//! the classical recurrences of Taylor-mode automatic differentiation, so a reference trajectory
//! written once over [`crate::scalar::Scalar`] gives its derivatives of any order, never by
//! finite differences.
//!
//! Conventions:
//! - the truncation order of a result is the largest order of its operands (a constant made by
//!   [`Scalar::cst`] has order 0 and broadcasts);
//! - [`Jet::derivative`] differentiates the jet (order drops by one), [`Jet::derivatives`]
//!   returns `f^(k)(t0)` (factorials applied);
//! - functions whose derivative has a closed form in the function itself (`atan`, `asin`,
//!   `acos`, `atan2`) are computed as `f(a) = f(a0) + integral of f'(a) a'`, on jets one order
//!   lower, which is exact for truncated series.
//!
//! Non-smooth points (`abs` at 0, `sqrt` at 0, `ln` at 0) give non-finite coefficients, which
//! callers detect with [`Jet::is_finite`].

use std::ops::{Add, Div, Mul, Neg, Sub};

use crate::scalar::Scalar;

/// A truncated Taylor series `sum_k c[k] (t - t0)^k`, `k = 0..=order`.
#[derive(Clone, Debug, PartialEq)]
pub struct Jet {
    c: Vec<f64>,
}

impl Jet {
    /// A jet from its Taylor coefficients (`c[k] = f^(k)/k!`). An empty vector is the constant 0.
    pub fn from_coeffs(c: Vec<f64>) -> Self {
        if c.is_empty() {
            Jet { c: vec![0.0] }
        } else {
            Jet { c }
        }
    }

    /// The constant `v` as a jet of the given order (all higher coefficients zero).
    pub fn constant(v: f64, order: usize) -> Self {
        let mut c = vec![0.0; order + 1];
        c[0] = v;
        Jet { c }
    }

    /// The independent variable `t` at `t0`, truncated at `order` (`order >= 1` to carry a
    /// derivative).
    pub fn variable(t0: f64, order: usize) -> Self {
        let mut c = vec![0.0; order + 1];
        c[0] = t0;
        if order >= 1 {
            c[1] = 1.0;
        }
        Jet { c }
    }

    /// Truncation order.
    pub fn order(&self) -> usize {
        self.c.len() - 1
    }

    /// Taylor coefficients.
    pub fn coeffs(&self) -> &[f64] {
        &self.c
    }

    /// Coefficient `k` (0 beyond the order).
    pub fn coeff(&self, k: usize) -> f64 {
        self.c.get(k).copied().unwrap_or(0.0)
    }

    /// `f^(k)(t0)`, the k-th derivative (0 beyond the order, which callers must avoid by
    /// choosing the order).
    pub fn deriv(&self, k: usize) -> f64 {
        self.coeff(k) * factorial(k)
    }

    /// All derivatives `f^(k)(t0)`, `k = 0..=order`.
    pub fn derivatives(&self) -> Vec<f64> {
        (0..self.c.len()).map(|k| self.deriv(k)).collect()
    }

    /// The jet of `f'`: one order lower (a constant jet stays the constant 0).
    pub fn derivative(&self) -> Jet {
        if self.c.len() <= 1 {
            return Jet { c: vec![0.0] };
        }
        Jet {
            c: (1..self.c.len()).map(|k| k as f64 * self.c[k]).collect(),
        }
    }

    /// The jet of `F` with `F' = self` and `F(t0) = c0`: one order higher.
    pub fn integral(&self, c0: f64) -> Jet {
        let mut c = Vec::with_capacity(self.c.len() + 1);
        c.push(c0);
        c.extend(self.c.iter().enumerate().map(|(k, v)| v / (k + 1) as f64));
        Jet { c }
    }

    /// Truncate (or zero-extend) to `order`.
    pub fn truncated(&self, order: usize) -> Jet {
        let mut c = self.c.clone();
        c.resize(order + 1, 0.0);
        Jet { c }
    }

    /// All coefficients finite.
    pub fn is_finite(&self) -> bool {
        self.c.iter().all(|v| v.is_finite())
    }

    fn len_with(&self, other: &Jet) -> usize {
        self.c.len().max(other.c.len())
    }

    /// `f(self)` where `f(a0) = f0` and `f'(a)` is given as a jet `df` of order `order-1`:
    /// the chain rule integrated, exact for truncated series.
    fn compose_by_derivative(&self, f0: f64, df: impl FnOnce(&Jet) -> Jet) -> Jet {
        let n = self.order();
        if n == 0 {
            return Jet { c: vec![f0] };
        }
        let lower = self.truncated(n - 1);
        let d = df(&lower) * self.derivative();
        d.truncated(n - 1).integral(f0)
    }

    /// Joint `(sin, cos)` by the coupled recurrences.
    fn sin_cos(&self) -> (Jet, Jet) {
        let n = self.c.len();
        let mut s = vec![0.0; n];
        let mut co = vec![0.0; n];
        s[0] = self.c[0].sin();
        co[0] = self.c[0].cos();
        for k in 1..n {
            let (mut ss, mut cc) = (0.0, 0.0);
            for j in 1..=k {
                let ja = j as f64 * self.c[j];
                ss += ja * co[k - j];
                cc -= ja * s[k - j];
            }
            s[k] = ss / k as f64;
            co[k] = cc / k as f64;
        }
        (Jet { c: s }, Jet { c: co })
    }

    /// Joint `(sinh, cosh)`.
    fn sinh_cosh(&self) -> (Jet, Jet) {
        let n = self.c.len();
        let mut s = vec![0.0; n];
        let mut co = vec![0.0; n];
        s[0] = self.c[0].sinh();
        co[0] = self.c[0].cosh();
        for k in 1..n {
            let (mut ss, mut cc) = (0.0, 0.0);
            for j in 1..=k {
                let ja = j as f64 * self.c[j];
                ss += ja * co[k - j];
                cc += ja * s[k - j];
            }
            s[k] = ss / k as f64;
            co[k] = cc / k as f64;
        }
        (Jet { c: s }, Jet { c: co })
    }
}

fn factorial(k: usize) -> f64 {
    (1..=k).fold(1.0, |a, i| a * i as f64)
}

impl Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        let n = self.len_with(&o);
        Jet {
            c: (0..n).map(|k| self.coeff(k) + o.coeff(k)).collect(),
        }
    }
}

impl Sub for Jet {
    type Output = Jet;
    fn sub(self, o: Jet) -> Jet {
        let n = self.len_with(&o);
        Jet {
            c: (0..n).map(|k| self.coeff(k) - o.coeff(k)).collect(),
        }
    }
}

impl Neg for Jet {
    type Output = Jet;
    fn neg(self) -> Jet {
        Jet {
            c: self.c.iter().map(|v| -v).collect(),
        }
    }
}

impl Mul for Jet {
    type Output = Jet;
    fn mul(self, o: Jet) -> Jet {
        let n = self.len_with(&o);
        let c = (0..n)
            .map(|k| (0..=k).map(|j| self.coeff(j) * o.coeff(k - j)).sum())
            .collect();
        Jet { c }
    }
}

impl Div for Jet {
    type Output = Jet;
    fn div(self, o: Jet) -> Jet {
        let n = self.len_with(&o);
        let b0 = o.coeff(0);
        let mut q = vec![0.0; n];
        for k in 0..n {
            let mut acc = self.coeff(k);
            for j in 1..=k {
                acc -= o.coeff(j) * q[k - j];
            }
            q[k] = acc / b0;
        }
        Jet { c: q }
    }
}

impl Scalar for Jet {
    fn cst(c: f64) -> Self {
        Jet { c: vec![c] }
    }
    fn value(&self) -> f64 {
        self.c[0]
    }
    fn sin(&self) -> Self {
        self.sin_cos().0
    }
    fn cos(&self) -> Self {
        self.sin_cos().1
    }
    fn tan(&self) -> Self {
        let (s, c) = self.sin_cos();
        s / c
    }
    fn asin(&self) -> Self {
        // asin' = 1 / sqrt(1 - a^2)
        self.compose_by_derivative(self.c[0].asin(), |a| {
            Jet::cst(1.0) / (Jet::cst(1.0) - a.clone() * a.clone()).sqrt()
        })
    }
    fn acos(&self) -> Self {
        self.compose_by_derivative(self.c[0].acos(), |a| {
            -(Jet::cst(1.0) / (Jet::cst(1.0) - a.clone() * a.clone()).sqrt())
        })
    }
    fn atan(&self) -> Self {
        self.compose_by_derivative(self.c[0].atan(), |a| {
            Jet::cst(1.0) / (Jet::cst(1.0) + a.clone() * a.clone())
        })
    }
    fn atan2(&self, x: &Self) -> Self {
        // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
        let y = self;
        let n = y.len_with(x);
        let v0 = y.c[0].atan2(x.c[0]);
        if n == 1 {
            return Jet { c: vec![v0] };
        }
        let (yl, xl) = (y.truncated(n - 2), x.truncated(n - 2));
        let (dy, dx) = (
            y.truncated(n - 1).derivative(),
            x.truncated(n - 1).derivative(),
        );
        let num = xl.clone() * dy - yl.clone() * dx;
        let den = xl.clone() * xl + yl.clone() * yl;
        (num / den).truncated(n - 2).integral(v0)
    }
    fn sinh(&self) -> Self {
        self.sinh_cosh().0
    }
    fn cosh(&self) -> Self {
        self.sinh_cosh().1
    }
    fn tanh(&self) -> Self {
        let (s, c) = self.sinh_cosh();
        s / c
    }
    fn exp(&self) -> Self {
        let n = self.c.len();
        let mut e = vec![0.0; n];
        e[0] = self.c[0].exp();
        for k in 1..n {
            let acc: f64 = (1..=k).map(|j| j as f64 * self.c[j] * e[k - j]).sum();
            e[k] = acc / k as f64;
        }
        Jet { c: e }
    }
    fn ln(&self) -> Self {
        let n = self.c.len();
        let a0 = self.c[0];
        let mut l = vec![0.0; n];
        l[0] = a0.ln();
        for k in 1..n {
            let acc: f64 = (1..k).map(|j| j as f64 * l[j] * self.c[k - j]).sum();
            l[k] = (self.c[k] - acc / k as f64) / a0;
        }
        Jet { c: l }
    }
    fn sqrt(&self) -> Self {
        let n = self.c.len();
        let mut r = vec![0.0; n];
        r[0] = self.c[0].sqrt();
        for k in 1..n {
            let acc: f64 = (1..k).map(|j| r[j] * r[k - j]).sum();
            r[k] = (self.c[k] - acc) / (2.0 * r[0]);
        }
        Jet { c: r }
    }
    fn abs(&self) -> Self {
        if self.c[0] < 0.0 {
            -self.clone()
        } else {
            self.clone()
        }
    }
    fn powi(&self, n: i32) -> Self {
        if n < 0 {
            return Jet::cst(1.0) / self.powi(-n);
        }
        let mut result = Jet::constant(1.0, self.order());
        let mut base = self.clone();
        let mut e = n as u32;
        while e > 0 {
            if e & 1 == 1 {
                result = result * base.clone();
            }
            e >>= 1;
            if e > 0 {
                base = base.clone() * base;
            }
        }
        result
    }
    fn pow(&self, p: &Self) -> Self {
        (p.clone() * self.ln()).exp()
    }
}
