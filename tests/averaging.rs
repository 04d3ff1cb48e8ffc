//! Averaging, decomposition, homogeneity and Hurwitz tests on fields with known answers.

use nalgebra::{DMatrix, SVector};
use nlcheck::averaging::*;

type V2 = SVector<f64, 2>;

#[test]
fn average_of_known_fields() {
    // h(x, t) = (x1 + sin^2 t, -x0 cos^2 t + cos t): average (x1 + 1/2, -x0 / 2)
    let x = V2::new(0.7, -1.3);
    let h = |t: f64| V2::new(x[1] + t.sin().powi(2), -x[0] * t.cos().powi(2) + t.cos());
    let a = average(h, 2.0 * std::f64::consts::PI, 16).unwrap();
    assert!((a[0] - (x[1] + 0.5)).abs() < 1e-14 && (a[1] + x[0] / 2.0).abs() < 1e-14);
}

#[test]
fn trapezoid_converges_spectrally_on_smooth_periodic_integrand() {
    // exp(cos t) / (2 pi) integrates to I0(1) = 1.2660658777520082
    let i0 = 1.266_065_877_752_008_4;
    let h = |t: f64| SVector::<f64, 1>::new(t.cos().exp());
    let conv = average_convergence(h, 2.0 * std::f64::consts::PI, &[2, 4, 8, 16], 64).unwrap();
    let errs: Vec<f64> = [2usize, 4, 8, 16]
        .iter()
        .map(|&n| (average(h, 2.0 * std::f64::consts::PI, n).unwrap()[0] - i0).abs())
        .collect();
    // error drops faster than any power: from n=4 to n=8 by more than 1e4 (2^p with p > 13)
    assert!(errs[1] / errs[2] > 1e4, "{errs:?}");
    assert!(errs[3] < 1e-14, "{errs:?}");
    assert!(conv[2].1 < 1e-6 && conv[3].1 < 1e-14, "{conv:?}");
    // a non-smooth integrand |sin t| converges only algebraically (O(1/n^2)): the contrast
    let g = |t: f64| SVector::<f64, 1>::new(t.sin().abs());
    let e = |n| {
        (average(g, 2.0 * std::f64::consts::PI, n).unwrap()[0] - 2.0 / std::f64::consts::PI).abs()
    };
    assert!(e(33) > 1e-5);
}

#[test]
fn decomposition_check_finds_the_wrong_component() {
    let h = |x: &V2, t: f64| V2::new(x[1] + t.sin() * x[0], -x[0] + t.cos());
    let right = |x: &V2, t: f64| V2::new(x[1] + t.sin() * x[0], -x[0] + t.cos());
    let wrong = |x: &V2, t: f64| V2::new(x[1] + t.sin() * x[0], -x[0] + 2.0 * t.cos());
    let states = [V2::new(1.0, 2.0), V2::new(-0.5, 0.3)];
    let times = [0.0, 0.5, 1.0, 2.0];
    let r = check_decomposition(h, right, &states, &times);
    assert!(r.max_abs_diff.iter().all(|&d| d < 1e-15));
    let w = check_decomposition(h, wrong, &states, &times);
    assert!(w.max_abs_diff[0] < 1e-15 && w.max_abs_diff[1] > 0.5);
}

#[test]
fn zero_mean_and_periodicity() {
    let p = 2.0 * std::f64::consts::PI;
    assert!(mean(|t| t.sin().powi(2) - 0.5, p, 8).unwrap().abs() < 1e-15);
    assert!((mean(|t| t.sin().powi(2), p, 8).unwrap() - 0.5).abs() < 1e-15);
    assert!(periodicity_defect(|t| t.sin(), p, 10) < 1e-14);
    assert!(periodicity_defect(|t| (t / 2.0).sin(), p, 10) > 0.1);
}

fn samples() -> Vec<V2> {
    (0..12)
        .map(|k| V2::new((k as f64 * 0.7).sin() + 0.1, (k as f64 * 1.3).cos() - 0.2))
        .collect()
}

#[test]
fn homogeneity_of_known_degree() {
    let lambdas = [0.1, 0.5, 3.0, 20.0];
    // f = (x1, -x0^3) is homogeneous of degree 1 for weights (1, 2): f1(dx) = l^2 x1 = l^{1+1},
    // f2 = -l^3 x0^3 = l^{1+2}
    let f = |x: &V2| V2::new(x[1], -x[0].powi(3));
    let r = homogeneity_degree(f, &[1.0, 2.0], &samples(), &lambdas, 1e-12).unwrap();
    assert!(
        (r.degree - 1.0).abs() < 1e-10 && r.max_residual < 1e-10,
        "{r:?}"
    );
    // degree 0 for weights (1,1): a linear field
    let g = |x: &V2| V2::new(x[1], -2.0 * x[0] - 3.0 * x[1]);
    let r = homogeneity_degree(g, &[1.0, 1.0], &samples(), &lambdas, 1e-12).unwrap();
    assert!(r.degree.abs() < 1e-10 && r.max_residual < 1e-10);
    // degree 0 with a weight-0 component: (x0 sin(x1), x0 * 0 + cos x1 - 1)
    let k = |x: &V2| V2::new(x[0] * x[1].sin(), x[1].cos() - 1.0);
    let r = homogeneity_degree(k, &[1.0, 0.0], &samples(), &lambdas, 1e-12).unwrap();
    assert!(r.degree.abs() < 1e-10 && r.max_residual < 1e-10, "{r:?}");
    let found = find_weights(
        k,
        &[0.0, 1.0, 2.0],
        1.0,
        0.0,
        &samples(),
        &lambdas,
        1e-12,
        1e-9,
    );
    assert_eq!(found, vec![[1.0, 0.0]]);
}

#[test]
fn non_homogeneous_fields_are_detected() {
    let lambdas = [0.1, 0.5, 3.0, 20.0];
    // Van der Pol: x1' = -x0 + (1 - x0^2) x1 mixes degrees 0 and 2
    let f = |x: &V2| V2::new(x[1], -x[0] + (1.0 - x[0] * x[0]) * x[1]);
    let r = homogeneity_degree(f, &[1.0, 1.0], &samples(), &lambdas, 1e-12).unwrap();
    assert!(r.max_residual > 0.1 && r.spread > 0.1, "{r:?}");
    let found = find_weights(
        f,
        &[0.0, 0.5, 1.0, 2.0],
        1.0,
        0.0,
        &samples(),
        &lambdas,
        1e-12,
        1e-9,
    );
    assert!(found.is_empty());
}

#[test]
fn hurwitz_three_methods_agree() {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -2.0]);
    let r = hurwitz_report(&a, 1e-9);
    assert!(r.hurwitz() && r.consistent(), "{r:?}");
    assert!((r.max_real_part + 1.0).abs() < 1e-12);
    assert!((r.char_poly[1] - 2.0).abs() < 1e-12 && (r.char_poly[2] - 2.0).abs() < 1e-12);
    // Lyapunov with Q = I: P = [[1.25, 0.25], [0.25, 0.375]] (by hand)
    let p = &r.lyapunov.as_ref().unwrap().p;
    assert!(
        (p[(0, 0)] - 1.25).abs() < 1e-12
            && (p[(0, 1)] - 0.25).abs() < 1e-12
            && (p[(1, 1)] - 0.375).abs() < 1e-12
    );
    // an unstable one: s^3 + s^2 + s + 2 (minor a1 a2 - a3 = -1 < 0)
    let c = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -2.0, -1.0, -1.0]);
    let r = hurwitz_report(&c, 1e-9);
    assert!(!r.hurwitz() && r.consistent(), "{r:?}");
    assert!(r.hurwitz_minors[1] < 0.0);
}
