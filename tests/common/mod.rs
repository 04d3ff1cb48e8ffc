//! Shared test helpers: tolerances, random fields, closeness checks.
#![allow(dead_code)]

use nlcheck::expr::Expr;
use nlcheck::scalar::Scalar;
use proptest::prelude::*;

/// Agreement of two exact derivative methods (symbolic vs AD): rounding of O(10) operations.
pub const TOL_AD: f64 = 1e-11;
/// Central differences with step h ~ 1e-5 have truncation O(h^2) ~ 1e-10 times third
/// derivatives and rounding O(eps/h) ~ 1e-11 times values: 1e-6 relative is safe for our fields.
pub const TOL_FD: f64 = 1e-6;

/// `|a - b| <= tol * (1 + max |.|)` entrywise, naming the first failing entry.
pub fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    let scale = 1.0 + a.iter().chain(b).fold(0.0_f64, |m, v| m.max(v.abs()));
    for (i, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= tol * scale,
            "{what}: entry {i}: {x} vs {y} (tol {tol}, scale {scale})"
        );
    }
}

/// A random smooth field on R^3 built from a small dictionary of polynomial and trigonometric
/// terms: each component is `sum_k c_k term_k(x)`.
pub fn field_from(coeffs: &[f64]) -> Vec<Expr> {
    let x: Vec<Expr> = Expr::vars(0, 3);
    let terms = |x: &[Expr]| -> Vec<Expr> {
        vec![
            Expr::cst(1.0),
            x[0].clone(),
            x[1].clone(),
            x[2].clone(),
            x[0].clone() * x[1].clone(),
            x[2].clone() * x[2].clone(),
            x[0].sin(),
            x[1].cos() * x[2].clone(),
            (x[0].clone() - x[2].clone()).exp(),
        ]
    };
    let t = terms(&x);
    (0..3)
        .map(|c| {
            t.iter().enumerate().fold(Expr::zero(), |acc, (k, term)| {
                Expr::add(
                    acc,
                    Expr::mul(Expr::cst(coeffs[c * t.len() + k]), term.clone()),
                )
            })
        })
        .collect()
}

pub const FIELD_COEFFS: usize = 27;

pub fn coeffs() -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(-1.0f64..1.0, FIELD_COEFFS)
}

pub fn state3() -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(-1.0f64..1.0, 3)
}

pub fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}
