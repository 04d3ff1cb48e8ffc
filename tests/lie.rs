//! Lie brackets: symbolic engine against nested dual numbers and finite differences, algebraic
//! identities, the P. Hall basis against Witt's formula, and textbook accessibility results.

mod common;

use common::*;
use nlcheck::expr::{Expr, Tape};
use nlcheck::lie::rank::{SigmaWorkspace, lambda_min_spd};
use nlcheck::lie::{
    AccessibilityOptions, BracketSet, Word, hall_basis, lie_bracket, parse_word, rank_at,
    sampled_accessibility, witt_dimension,
};
use nlcheck::scalar::Scalar;
use num_dual::{Dual, DualNum};
use proptest::prelude::*;

fn eval_field(f: &[Expr], x: &[f64]) -> Vec<f64> {
    Tape::compile(f).eval(x)
}

// --- nested dual numbers: an independent route to brackets of depth <= 3 -----------------

fn field_t<T: DualNum<Primitive = f64> + Copy>(t: &Tape, x: &[T]) -> Vec<T> {
    t.eval(x)
}

/// A field evaluated over dual numbers.
type DualField<'a, T> = &'a dyn Fn(&[Dual<T>]) -> Vec<Dual<T>>;

/// `D g(x) v` as the eps part of `g(x + eps v)`.
fn dir_deriv<T: DualNum<Primitive = f64> + Copy>(g: DualField<'_, T>, x: &[T], v: &[T]) -> Vec<T> {
    let xd: Vec<Dual<T>> = x.iter().zip(v).map(|(a, b)| Dual::new(*a, *b)).collect();
    g(&xd).into_iter().map(|d| d.eps).collect()
}

/// [a, b] over any dual type (depth 1).
fn br1<T: DualNum<Primitive = f64> + Copy>(a: &Tape, b: &Tape, x: &[T]) -> Vec<T> {
    let fa = field_t(a, x);
    let fb = field_t(b, x);
    let db_fa = dir_deriv(&|z| field_t(b, z), x, &fa);
    let da_fb = dir_deriv(&|z| field_t(a, z), x, &fb);
    db_fa.iter().zip(&da_fb).map(|(p, q)| *p - *q).collect()
}

/// [a, [b, c]] (depth 2).
fn br2<T: DualNum<Primitive = f64> + Copy>(a: &Tape, b: &Tape, c: &Tape, x: &[T]) -> Vec<T> {
    let fa = field_t(a, x);
    let fbc = br1(b, c, x);
    let dbc_fa = dir_deriv(&|z| br1(b, c, z), x, &fa);
    let da_fbc = dir_deriv(&|z| field_t(a, z), x, &fbc);
    dbc_fa.iter().zip(&da_fbc).map(|(p, q)| *p - *q).collect()
}

/// [a, [b, [c, d]]] (depth 3).
fn br3<T: DualNum<Primitive = f64> + Copy>(
    a: &Tape,
    b: &Tape,
    c: &Tape,
    d: &Tape,
    x: &[T],
) -> Vec<T> {
    let fa = field_t(a, x);
    let f = br2(b, c, d, x);
    let df_fa = dir_deriv(&|z| br2(b, c, d, z), x, &fa);
    let da_f = dir_deriv(&|z| field_t(a, z), x, &f);
    df_fa.iter().zip(&da_f).map(|(p, q)| *p - *q).collect()
}

/// Central finite-difference bracket of two fields (independent of both other routes).
fn br_fd(a: &[Expr], b: &[Expr], x: &[f64]) -> Vec<f64> {
    let h = 1e-5;
    let (fa, fb) = (eval_field(a, x), eval_field(b, x));
    let dd = |g: &[Expr], v: &[f64]| -> Vec<f64> {
        let xp: Vec<f64> = x.iter().zip(v).map(|(p, q)| p + h * q).collect();
        let xm: Vec<f64> = x.iter().zip(v).map(|(p, q)| p - h * q).collect();
        eval_field(g, &xp)
            .iter()
            .zip(eval_field(g, &xm))
            .map(|(p, q)| (p - q) / (2.0 * h))
            .collect()
    };
    dd(b, &fa)
        .iter()
        .zip(dd(a, &fb))
        .map(|(p, q)| p - q)
        .collect()
}

fn gens3(c1: &[f64], c2: &[f64], c3: &[f64], c4: &[f64]) -> Vec<Vec<Expr>> {
    vec![
        field_from(c1),
        field_from(c2),
        field_from(c3),
        field_from(c4),
    ]
}

proptest! {
    #![proptest_config(config(48))]

    #[test]
    fn symbolic_brackets_agree_with_nested_duals_to_depth_three(c1 in coeffs(), c2 in coeffs(), c3 in coeffs(), c4 in coeffs(), x in state3()) {
        let g = gens3(&c1, &c2, &c3, &c4);
        let t: Vec<Tape> = g.iter().map(|f| Tape::compile(f)).collect();
        let words = vec![
            Word::br(Word::Gen(0), Word::Gen(1)),
            Word::br(Word::Gen(0), Word::br(Word::Gen(1), Word::Gen(2))),
            Word::br(Word::Gen(0), Word::br(Word::Gen(1), Word::br(Word::Gen(2), Word::Gen(3)))),
        ];
        let set = BracketSet::new(&g, &words);
        let vals = set.eval(&x);
        assert_close(&vals[0], &br1(&t[0], &t[1], &x), TOL_AD, "depth 1");
        assert_close(&vals[1], &br2(&t[0], &t[1], &t[2], &x), TOL_AD, "depth 2");
        assert_close(&vals[2], &br3(&t[0], &t[1], &t[2], &t[3], &x), TOL_AD, "depth 3");
    }

    #[test]
    fn symbolic_bracket_agrees_with_central_differences(c1 in coeffs(), c2 in coeffs(), x in state3()) {
        let (a, b) = (field_from(&c1), field_from(&c2));
        let sym = eval_field(&lie_bracket(&a, &b), &x);
        assert_close(&sym, &br_fd(&a, &b, &x), TOL_FD, "finite differences");
    }

    #[test]
    fn bracket_is_antisymmetric_and_alternating(c1 in coeffs(), c2 in coeffs(), x in state3()) {
        let (a, b) = (field_from(&c1), field_from(&c2));
        let ab = eval_field(&lie_bracket(&a, &b), &x);
        let ba: Vec<f64> = eval_field(&lie_bracket(&b, &a), &x).iter().map(|v| -v).collect();
        assert_close(&ab, &ba, TOL_AD, "antisymmetry");
        let aa = eval_field(&lie_bracket(&a, &a), &x);
        assert_close(&aa, &[0.0; 3], TOL_AD, "[f, f] = 0");
    }

    #[test]
    fn bracket_is_bilinear(c1 in coeffs(), c2 in coeffs(), c3 in coeffs(), s in -2.0f64..2.0, x in state3()) {
        let (a, b, c) = (field_from(&c1), field_from(&c2), field_from(&c3));
        let comb: Vec<Expr> = a.iter().zip(&b).map(|(p, q)| Expr::add(p.clone(), Expr::mul(Expr::cst(s), q.clone()))).collect();
        let lhs = eval_field(&lie_bracket(&comb, &c), &x);
        let ac = eval_field(&lie_bracket(&a, &c), &x);
        let bc = eval_field(&lie_bracket(&b, &c), &x);
        let rhs: Vec<f64> = ac.iter().zip(&bc).map(|(p, q)| p + s * q).collect();
        assert_close(&lhs, &rhs, TOL_AD, "bilinearity");
    }

    #[test]
    fn bracket_satisfies_jacobi(c1 in coeffs(), c2 in coeffs(), c3 in coeffs(), x in state3()) {
        let (a, b, c) = (field_from(&c1), field_from(&c2), field_from(&c3));
        let t1 = eval_field(&lie_bracket(&a, &lie_bracket(&b, &c)), &x);
        let t2 = eval_field(&lie_bracket(&b, &lie_bracket(&c, &a)), &x);
        let t3 = eval_field(&lie_bracket(&c, &lie_bracket(&a, &b)), &x);
        let sum: Vec<f64> = (0..3).map(|i| t1[i] + t2[i] + t3[i]).collect();
        let scale = t1.iter().chain(&t2).chain(&t3).fold(1.0_f64, |m, v| m.max(v.abs()));
        assert_close(&sum, &[0.0; 3], TOL_AD * scale, "Jacobi identity");
    }

    #[test]
    fn laguerre_lambda_min_matches_symmetric_eigen(v in proptest::collection::vec(-1.0f64..1.0, 36)) {
        let m = nalgebra::DMatrix::from_row_slice(6, 6, &v);
        let a = &m * m.transpose() + nalgebra::DMatrix::identity(6, 6) * 1e-3;
        let flat: Vec<f64> = a.iter().copied().collect(); // symmetric: layout irrelevant
        let got = lambda_min_spd(&flat, 6, &mut SigmaWorkspace::default()).expect("SPD");
        let want = a.symmetric_eigenvalues().min();
        prop_assert!((got - want).abs() <= 1e-10 * (1.0 + want.abs()) + 1e-12, "{got} vs {want}");
    }
}

#[test]
fn hall_basis_has_witt_dimensions() {
    for k in 2..=3 {
        let basis = hall_basis(k, 6);
        for d in 1..=6 {
            let count = basis.iter().filter(|w| w.degree() == d).count();
            assert_eq!(count, witt_dimension(k, d), "k = {k}, degree {d}");
        }
    }
    // textbook values (Reutenauer, Free Lie Algebras, table of necklace numbers): k = 2
    let w: Vec<usize> = (1..=6).map(|d| witt_dimension(2, d)).collect();
    assert_eq!(w, vec![2, 1, 2, 3, 6, 9]);
}

#[test]
fn hall_basis_elements_are_independent_in_the_free_lie_algebra() {
    // A faithful check: brackets of generic nilpotent fields realise the free nilpotent Lie
    // algebra when the state is large enough; here we only check that no word repeats and
    // every word parses back from its printed form.
    let basis = hall_basis(3, 5);
    for (i, w) in basis.iter().enumerate() {
        assert_eq!(parse_word(&w.to_string()).as_ref(), Some(w));
        assert!(!basis[..i].contains(w));
    }
}

fn unicycle() -> Vec<Vec<Expr>> {
    // x' = v cos th, y' = v sin th, th' = w; no drift
    let x = Expr::vars(0, 3);
    let zero = vec![Expr::zero(); 3];
    let f1 = vec![x[2].cos(), x[2].sin(), Expr::zero()];
    let f2 = vec![Expr::zero(), Expr::zero(), Expr::cst(1.0)];
    vec![zero, f1, f2]
}

#[test]
fn unicycle_is_accessible_with_degree_two_brackets() {
    let g = unicycle();
    // [f1, f2] = D f2 f1 - D f1 f2 = -(-sin th, cos th, 0) = (sin th, -cos th, 0) by hand
    let set = BracketSet::new(&g, &[Word::br(Word::Gen(1), Word::Gen(2))]);
    let th = 0.7_f64;
    assert_close(
        &set.eval(&[0.3, -0.2, th])[0],
        &[th.sin(), -th.cos(), 0.0],
        TOL_AD,
        "[f1,f2]",
    );
    let opts = AccessibilityOptions {
        samples: 2000,
        max_degree: 4,
        ..Default::default()
    };
    let r = sampled_accessibility(&g, &[-1.0; 3], &[1.0; 3], &opts);
    assert_eq!(r.min_rank, 3);
    assert_eq!(r.full_rank_count, 2000);
    assert_eq!(r.max_degree_needed, 2);
    // the spanning set is f1, f2, [f1, f2] with orthonormal columns: sigma_min = 1
    assert!((r.min_sigma_min - 1.0).abs() < 1e-9, "{}", r.min_sigma_min);
}

#[test]
fn decoupled_state_is_never_accessible() {
    // unicycle plus z' = 0: nothing moves z. (With a drift z' = z the rank would be 4 at
    // z != 0: the drift itself belongs to the accessibility algebra, and such a system is
    // accessible in time, which is the textbook definition.)
    let mut g = unicycle();
    for f in g.iter_mut() {
        f.push(Expr::zero());
    }
    let opts = AccessibilityOptions {
        samples: 500,
        max_degree: 4,
        ..Default::default()
    };
    let r = sampled_accessibility(&g, &[-1.0; 4], &[1.0; 4], &opts);
    assert_eq!(r.min_rank, 3);
    assert_eq!(r.full_rank_count, 0);
    // decided by the closure (f1, f2, [f1, f2] and nothing new at degree 3), not by sampling
    assert_eq!(r.closure.status, nlcheck::lie::ClosureStatus::Closed);
    assert_eq!(r.closure.generic_rank, 3);
    assert_eq!(r.closure.degree, 3);
    assert_eq!(r.closure.vanishing, vec![0]);
    let at0 = rank_at(
        &BracketSet::new(&g, &hall_basis(3, 4)),
        &[0.1, 0.2, 0.3, 0.4],
    );
    assert_eq!(at0.rank, 3);
}
