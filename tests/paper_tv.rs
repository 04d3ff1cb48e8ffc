//! Sec. 4 through the model: the symbolic reduced loops derived from model (3) and law (5)
//! agree with the numeric ones (dual numbers), the phase coefficients and canonical forms
//! against hand derivations, and the lyap.rs loop is the same law.

// The exact comparisons below compare copied state components and small integers, which no
// arithmetic rounds.
#![allow(clippy::float_cmp)]

use nalgebra::SVector;
use nlcheck::averaging::phase::{Laurent, phase_coefficients};
use nlcheck::expr::{Expr, Tape};
use nlcheck::models::x4_flyer::X4Params;
use nlcheck::models::x4_flyer::tv_law::{LawConstants, PHASE_VAR, TvLaw};
use nlcheck::rng::Rng;

fn law() -> TvLaw {
    TvLaw {
        params: X4Params::default(),
        k1: 2.0,
        k2: 3.0,
        eps: 0.1,
    }
}

/// Two evaluations of the same field in floating point (different operation orders).
const AGREE: f64 = 1e-12;

#[test]
fn symbolic_reduced_loops_agree_with_dual_ones() {
    let l = law();
    let c = LawConstants {
        amplitude: 1.5,
        feedback: 0.7,
        beta_gain: -2.5,
    };
    let small = Tape::compile(&l.reduced_symbolic(&c, true));
    let exact = Tape::compile(&l.reduced_symbolic(&LawConstants::LAW_5, false));
    let mut rng = Rng::new(5, 0);
    for _ in 0..100 {
        let x = SVector::<f64, 4>::from_fn(|_, _| rng.range(-2.0, 2.0));
        let t = rng.range(0.0, l.period());
        let s = l.phase(t);
        let mut v: Vec<f64> = x.iter().copied().collect();
        v.push(s);
        let a = small.eval(&v);
        let b = l.reduced_small_angle_at_phase(&c, &x, s);
        let e = exact.eval(&v);
        let f = l.reduced_true(t, &x);
        for i in 0..4 {
            assert!(
                (a[i] - b[i]).abs() < AGREE * (1.0 + b[i].abs()),
                "{a:?} {b:?}"
            );
            assert!(
                (e[i] - f[i]).abs() < AGREE * (1.0 + f[i].abs()),
                "{e:?} {f:?}"
            );
        }
    }
}

#[test]
fn lyap_closed_loop_is_the_law_of_tv_law() {
    // paper::lyap's (7) at phase tau equals the law's small-angle loop at s = sin(tau), and
    // by hand: y1' = A rho s - K (y + y1), x1' = (A rho s - K(y+y1)) (-B s (x + x1) / rho)
    let p = X4Params::default();
    let st = [0.3, -0.4, 1.2, 0.0];
    let tau = 0.7f64;
    // parameters (eps, A, K, B); with eps = 1 the phase is t
    let cl = nlcheck::paper::lyap::averaged_loop(&p);
    let h = cl.eval(&st, tau, &[1.0, 3.0, 1.5, 0.5]);
    let rho = 0.5f64.hypot(1.2);
    let s = tau.sin();
    let y1dot = 3.0 * rho * s - 1.5 * 1.2;
    assert!((h[3] - y1dot).abs() < AGREE);
    assert!((h[1] - y1dot * (-0.5 * s * (0.3 - 0.4) / rho)).abs() < AGREE);
    assert_eq!(h[0], -0.4);
    assert_eq!(h[2], 0.0);
}

#[test]
fn phase_coefficients_of_a_quadratic() {
    // h = 3 + 2 s x + s^2 y (x = var 0, y = var 1, s = var 2): c = (3, 2x, y), third derivative 0
    let (x, y, s) = (Expr::var(0), Expr::var(1), Expr::var(2));
    let h = Expr::cst(3.0) + Expr::cst(2.0) * s.clone() * x.clone() + s.clone() * s.clone() * y;
    let (c, rest) = phase_coefficients(&[h], 2, 2);
    let at = [0.7f64, -1.3, 0.4];
    assert_eq!(c[0][0].eval::<f64>(&at), 3.0);
    assert!((c[0][1].eval::<f64>(&at) - 1.4).abs() < AGREE);
    assert!((c[0][2].eval::<f64>(&at) + 1.3).abs() < AGREE);
    assert_eq!(rest[0].eval::<f64>(&at), 0.0);
}

#[test]
fn derived_h1_in_canonical_form_is_the_hand_derivation() {
    // hand: h1 = B (the s-coefficient) = (0, 4 (x + x1)(y + y1) / rho, 0, 2 rho) for m = 2
    let l = law();
    let h = l.reduced_symbolic(&LawConstants::LAW_5, true);
    let (c, _) = phase_coefficients(&h, PHASE_VAR, 2);
    let v = Expr::vars(0, 4);
    let sq = |e: &Expr| e.clone() * e.clone();
    let rho = nlcheck::scalar::Scalar::sqrt(&(sq(&v[0]) + sq(&v[1]) + sq(&v[2]) + sq(&v[3])));
    let names: Vec<String> = ["x", "x1", "y", "y1", "rho"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let forms: Vec<Expr> = c
        .iter()
        .map(|ci| {
            Laurent::from_expr(&ci[1], 5, &[(rho.clone(), 4)])
                .expect("a Laurent polynomial in (x, x1, y, y1, rho)")
                .to_expr()
        })
        .collect();
    assert_eq!(forms[0].to_plain(&names), "0");
    assert_eq!(forms[2].to_plain(&names), "0");
    assert_eq!(forms[3].to_plain(&names), "2*rho");
    let mut rng = Rng::new(7, 0);
    for _ in 0..20 {
        let p: Vec<f64> = (0..4).map(|_| rng.range(-2.0, 2.0)).collect();
        let r = p.iter().map(|a| a * a).sum::<f64>().sqrt();
        let mut at = p.clone();
        at.push(r);
        let want = 4.0 * (p[0] + p[1]) * (p[2] + p[3]) / r;
        assert!((forms[1].eval(&at) - want).abs() < AGREE * (1.0 + want.abs()));
    }
}

#[test]
fn laurent_refuses_what_it_cannot_expand() {
    let x = Expr::var(0);
    let e = Expr::cst(1.0) / (x.clone() + Expr::cst(1.0));
    assert!(Laurent::from_expr(&e, 1, &[]).is_none());
    let e = nlcheck::scalar::Scalar::sin(&x);
    assert!(Laurent::from_expr(&e, 1, &[]).is_none());
    // 6 x^2 y / (3 x) = 2 x y
    let y = Expr::var(1);
    let e = Expr::cst(6.0) * x.clone() * x.clone() * y / (Expr::cst(3.0) * x);
    let l = Laurent::from_expr(&e, 2, &[]).unwrap();
    assert_eq!(l.terms.len(), 1);
    assert_eq!(l.eval(&[1.5, 2.0]), 6.0);
}
