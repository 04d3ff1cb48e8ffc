//! The scalar abstraction every model is written over.
//!
//! A model is written once, as a function generic over [`Scalar`], and then evaluated over
//! `f64` (numbers), num-dual dual numbers (forward-mode derivatives, any nesting) and
//! [`crate::expr::Expr`] (symbolic expression trees, from which brackets, Jacobians and
//! typeset formulas are derived).

use std::fmt::Debug;
use std::ops::{Add, Div, Mul, Neg, Sub};

use num_dual::DualNum;

use crate::expr::CmpOp;

/// Arithmetic and elementary functions shared by `f64`, dual numbers and expression trees.
pub trait Scalar:
    Clone
    + Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// A constant.
    fn cst(c: f64) -> Self;
    /// The value (the real part of a dual number; the numeric value of a constant expression,
    /// `NaN` for a non-constant expression).
    fn value(&self) -> f64;
    fn sin(&self) -> Self;
    fn cos(&self) -> Self;
    fn tan(&self) -> Self;
    fn asin(&self) -> Self;
    fn acos(&self) -> Self;
    fn atan(&self) -> Self;
    /// `atan2(self, x)`: the angle of the point `(x, self)`.
    fn atan2(&self, x: &Self) -> Self;
    fn sinh(&self) -> Self;
    fn cosh(&self) -> Self;
    fn tanh(&self) -> Self;
    fn exp(&self) -> Self;
    fn ln(&self) -> Self;
    fn sqrt(&self) -> Self;
    fn abs(&self) -> Self;
    fn powi(&self, n: i32) -> Self;
    /// `self^p` for a general exponent.
    fn pow(&self, p: &Self) -> Self;
    /// `a op b` as 1 or 0, decided on the values (the real parts of duals and jets: a
    /// comparison is piecewise constant, so its derivatives are 0).
    fn compare(op: CmpOp, a: &Self, b: &Self) -> Self {
        Self::cst(if op.holds(a.value(), b.value()) {
            1.0
        } else {
            0.0
        })
    }
    /// `if(c, a, b)`: `a` where the value of `c` is nonzero, else `b` (NaN for a NaN
    /// condition); the derivatives are those of the branch taken.
    fn select(c: &Self, a: Self, b: Self) -> Self {
        let v = c.value();
        if v.is_nan() {
            Self::cst(f64::NAN)
        } else if v != 0.0 {
            a
        } else {
            b
        }
    }
}

impl<T> Scalar for T
where
    T: DualNum<Primitive = f64> + Copy,
{
    fn cst(c: f64) -> Self {
        T::from(c)
    }
    fn value(&self) -> f64 {
        self.re()
    }
    fn sin(&self) -> Self {
        DualNum::sin(self)
    }
    fn cos(&self) -> Self {
        DualNum::cos(self)
    }
    fn tan(&self) -> Self {
        DualNum::tan(self)
    }
    fn asin(&self) -> Self {
        DualNum::asin(self)
    }
    fn acos(&self) -> Self {
        DualNum::acos(self)
    }
    fn atan(&self) -> Self {
        DualNum::atan(self)
    }
    fn atan2(&self, x: &Self) -> Self {
        DualNum::atan2(self, *x)
    }
    fn sinh(&self) -> Self {
        DualNum::sinh(self)
    }
    fn cosh(&self) -> Self {
        DualNum::cosh(self)
    }
    fn tanh(&self) -> Self {
        DualNum::tanh(self)
    }
    fn exp(&self) -> Self {
        DualNum::exp(self)
    }
    fn ln(&self) -> Self {
        DualNum::ln(self)
    }
    fn sqrt(&self) -> Self {
        DualNum::sqrt(self)
    }
    fn abs(&self) -> Self {
        num_traits::Signed::abs(self)
    }
    fn powi(&self, n: i32) -> Self {
        DualNum::powi(self, n)
    }
    fn pow(&self, p: &Self) -> Self {
        DualNum::powd(self, *p)
    }
}
