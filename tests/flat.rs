//! Tests of the flatness tools on systems with known answers: exact derivatives (jets) against
//! closed forms and against num-dual, root finding on functions with known roots, flat maps of
//! textbook flat systems checked by substitution, and the flyer's corrected tracking law.

use nlcheck::flat::FlatError;
use nlcheck::flat::flatmap::{FlatMap, check_flat_map};
use nlcheck::flat::jet::Jet;
use nlcheck::flat::reference::{PolynomialReference, RationalPointToPoint, Reference, derivatives};
use nlcheck::flat::roots::{RootOptions, find_roots};
use nlcheck::flat::tracking::damped_inverse;
use nlcheck::models::x4_flyer::X4Params;
use nlcheck::models::x4_flyer::tracking::{
    Branch, FlyerFlatMap, ReferenceInputs, lateral_bump_reference,
};
use nlcheck::scalar::Scalar;
use nlcheck::system::Dynamics;
use num_dual::{Dual2_64, Dual3_64};

/// Jet arithmetic is exact up to rounding: relative 1e-12 leaves ~1e4 ulps for accumulated
/// rounding in recurrences of order <= 8.
const AD_TOL: f64 = 1e-12;

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * 1.0_f64.max(a.abs()).max(b.abs())
}

#[test]
fn jet_derivatives_of_a_polynomial_match_closed_form() {
    // p(t) = 3 - 2t + 5t^3 - t^5
    let p =
        |t: &Jet| Jet::cst(3.0) - Jet::cst(2.0) * t.clone() + Jet::cst(5.0) * t.powi(3) - t.powi(5);
    for &t in &[-1.3, 0.0, 0.7, 2.1] {
        let d = p(&Jet::variable(t, 7)).derivatives();
        let want = [
            3.0 - 2.0 * t + 5.0 * t.powi(3) - t.powi(5),
            -2.0 + 15.0 * t * t - 5.0 * t.powi(4),
            30.0 * t - 20.0 * t.powi(3),
            30.0 - 60.0 * t * t,
            -120.0 * t,
            -120.0,
            0.0,
            0.0,
        ];
        for k in 0..8 {
            assert!(
                close(d[k], want[k], AD_TOL),
                "t={t} k={k}: {} vs {}",
                d[k],
                want[k]
            );
        }
    }
}

/// A composite function over any scalar, touching every elementary function of the jet.
fn composite<S: Scalar>(t: &S) -> S {
    let a = t.sin() * t.exp() + t.cos().powi(2) / (S::cst(2.0) + t.clone() * t.clone());
    let b = (S::cst(1.5) + t.clone()).ln() + (S::cst(2.0) + t.clone()).sqrt() - t.atan();
    let c =
        (t.clone() * S::cst(0.3)).asin() + (t.clone() * S::cst(0.2)).acos() + t.tanh() + t.sinh()
            - t.cosh();
    let d = t.atan2(&(S::cst(1.0) + t.clone() * t.clone()))
        + (S::cst(2.0) + t.clone()).pow(&S::cst(1.7))
        + t.tan();
    a * b + c - d
}

#[test]
fn jet_matches_num_dual_on_elementary_functions() {
    for &t in &[-0.8, -0.1, 0.0, 0.45, 1.2] {
        let j = composite(&Jet::variable(t, 3));
        let d = composite(&Dual3_64::from_re(t).derivative());
        let want = [d.re, d.v1, d.v2, d.v3];
        for (k, w) in want.iter().enumerate() {
            assert!(
                close(j.deriv(k), *w, AD_TOL),
                "t={t} k={k}: {} vs {w}",
                j.deriv(k)
            );
        }
    }
}

#[test]
fn reference_17_derivatives_match_closed_form_and_dual() {
    let (p, tf) = (2.0, 10.0);
    let r = RationalPointToPoint {
        target: vec![p, p],
        t_final_s: tf,
    };
    // closed forms: x = p t^2 / D, D = 2t^2 - 2 T t + T^2, x' = p (2 t D - t^2 D') / D^2
    for &t in &[0.0, 1.3, 5.0, 7.7, 10.0] {
        let d = derivatives(&r, t, 2);
        let dd = 2.0 * t * t - 2.0 * tf * t + tf * tf;
        let ddp = 4.0 * t - 2.0 * tf;
        let x = p * t * t / dd;
        let xp = p * (2.0 * t * dd - t * t * ddp) / (dd * dd);
        assert!(
            close(d[0][0], x, AD_TOL) && close(d[0][1], xp, AD_TOL),
            "t={t}"
        );
        // second derivative against num-dual (an independent AD)
        let dual = r.eval(&Dual2_64::from_re(t).derivative());
        assert!(
            close(d[1][2], dual[1].v2, AD_TOL),
            "t={t}: {} vs {}",
            d[1][2],
            dual[1].v2
        );
    }
    // hand-derived values: x''(0) = 2p/T^2, x''(T) = -2p/T^2, x'(T/2) = 2p/T, x''(T/2) = 0
    let d0 = derivatives(&r, 0.0, 2);
    let dt = derivatives(&r, tf, 2);
    let dm = derivatives(&r, tf / 2.0, 2);
    assert!(close(d0[0][2], 2.0 * p / (tf * tf), AD_TOL));
    assert!(close(dt[0][2], -2.0 * p / (tf * tf), AD_TOL));
    assert!(close(dm[0][1], 2.0 * p / tf, AD_TOL));
    assert!(dm[0][2].abs() <= AD_TOL);
}

#[test]
fn hermite_quintic_is_the_classical_profile() {
    let z = vec![0.0, 0.0, 0.0];
    let r = PolynomialReference::hermite(1.0, std::slice::from_ref(&z), &[vec![1.0, 0.0, 0.0]])
        .expect("valid");
    let want = [0.0, 0.0, 0.0, 10.0, -15.0, 6.0];
    for (c, w) in r.coeffs[0].iter().zip(want) {
        assert!(close(*c, w, 1e-10), "{:?}", r.coeffs[0]);
    }
    // boundary conditions with a non-unit final time and non-zero data
    let r = PolynomialReference::hermite(3.0, &[vec![1.0, -2.0, 0.5]], &[vec![4.0, 1.0, -1.0]])
        .expect("valid");
    let (a, b) = (derivatives(&r, 0.0, 2), derivatives(&r, 3.0, 2));
    for (got, want) in a[0]
        .iter()
        .chain(&b[0])
        .zip([1.0, -2.0, 0.5, 4.0, 1.0, -1.0])
    {
        assert!(close(*got, want, 1e-10), "{got} vs {want}");
    }
    assert!(matches!(
        PolynomialReference::hermite(0.0, std::slice::from_ref(&z), std::slice::from_ref(&z)),
        Err(FlatError::BadReference(_))
    ));
}

fn roots_of(f: &dyn Fn(&Jet) -> Jet, a: f64, b: f64) -> Vec<(f64, usize)> {
    find_roots(f, a, b, &RootOptions::default())
        .expect("roots")
        .iter()
        .map(|r| (r.t, r.multiplicity))
        .collect()
}

/// Root location tolerance: simple and (via f') double roots are bisected to f64 resolution;
/// 1e-9 leaves room for the conditioning of the polynomial near the root.
const ROOT_TOL: f64 = 1e-9;

fn assert_roots(got: &[(f64, usize)], want: &[(f64, usize)]) {
    assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            (g.0 - w.0).abs() <= ROOT_TOL && g.1 == w.1,
            "{got:?} vs {want:?}"
        );
    }
}

#[test]
fn roots_with_known_multiplicities() {
    let c = Jet::cst;
    // three simple roots
    let f = |t: &Jet| (t.clone() - c(1.0)) * (t.clone() - c(2.0)) * (t.clone() - c(3.0));
    assert_roots(&roots_of(&f, 0.0, 4.0), &[(1.0, 1), (2.0, 1), (3.0, 1)]);
    // a double root (no sign change) and a simple one
    let f = |t: &Jet| (t.clone() - c(1.5)).powi(2) * (t.clone() - c(3.2));
    assert_roots(&roots_of(&f, 0.0, 4.0), &[(1.5, 2), (3.2, 1)]);
    // triple and quadruple roots (exactly representable)
    let f = |t: &Jet| (t.clone() - c(0.5)).powi(3);
    let got = roots_of(&f, 0.0, 1.0);
    assert_eq!(got.len(), 1);
    assert!((got[0].0 - 0.5).abs() <= 1e-6 && got[0].1 == 3, "{got:?}");
    let f = |t: &Jet| (t.clone() - c(0.25)).powi(4) + c(0.0);
    let got = roots_of(&f, 0.0, 1.0);
    assert!(
        got.len() == 1 && got[0].1 == 4 && (got[0].0 - 0.25).abs() <= 1e-6,
        "{got:?}"
    );
    // roots at the ends of the interval: t^2 at 0 (double), sin at 0 and pi
    let f = |t: &Jet| t.clone() * t.clone() * (t.clone() + c(1.0));
    assert_roots(&roots_of(&f, 0.0, 1.0), &[(0.0, 2)]);
    let f = |t: &Jet| t.sin();
    let pi = std::f64::consts::PI;
    assert_roots(
        &roots_of(&f, 0.0, 3.0 * pi),
        &[(0.0, 1), (pi, 1), (2.0 * pi, 1), (3.0 * pi, 1)],
    );
    // sin^2: double roots without any sign change
    let f = |t: &Jet| t.sin() * t.sin() + c(0.0);
    assert_roots(&roots_of(&f, 0.5, 7.0), &[(pi, 2), (2.0 * pi, 2)]);
    // no roots
    let f = |t: &Jet| t.clone() * t.clone() + c(1.0);
    assert!(roots_of(&f, -2.0, 2.0).is_empty());
    // bad input is an error, not a panic
    assert!(matches!(
        find_roots(&f, 1.0, 0.0, &RootOptions::default()),
        Err(FlatError::BadInterval { .. })
    ));
    let z = |_: &Jet| c(0.0);
    assert!(matches!(
        find_roots(&z, 0.0, 1.0, &RootOptions::default()),
        Err(FlatError::IdenticallyZero { .. })
    ));
}

// ----- textbook flat systems --------------------------------------------------------------

/// Kinematic car: x' = v cos th, y' = v sin th, th' = v tan(phi) / L; inputs (v, phi).
struct Car {
    wheelbase: f64,
}
impl Dynamics for Car {
    fn n_states(&self) -> usize {
        3
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        let v = u[0].clone();
        vec![
            v.clone() * x[2].cos(),
            v.clone() * x[2].sin(),
            v * u[1].tan() / S::cst(self.wheelbase),
        ]
    }
}
/// The textbook flat map of the car from (x, y): th = atan2(y', x'), v = |(x', y')|,
/// phi = atan(L th' / v); `swap` gives a wrong candidate (th = atan2(x', y')).
struct CarMap {
    wheelbase: f64,
    swap: bool,
}
impl FlatMap for CarMap {
    fn n_outputs(&self) -> usize {
        2
    }
    fn order(&self) -> usize {
        2
    }
    fn map(&self, y: &[Jet]) -> (Vec<Jet>, Vec<Jet>) {
        let (xd, yd) = (y[0].derivative(), y[1].derivative());
        let th = if self.swap {
            xd.atan2(&yd)
        } else {
            yd.atan2(&xd)
        };
        let v = (xd.clone() * xd + yd.clone() * yd).sqrt();
        let phi = (Jet::cst(self.wheelbase) * th.derivative() / v.clone()).atan();
        (vec![y[0].clone(), y[1].clone(), th], vec![v, phi])
    }
    fn regularity(&self, y: &[Jet]) -> Jet {
        let (xd, yd) = (y[0].derivative(), y[1].derivative());
        xd.clone() * xd + yd.clone() * yd
    }
}

/// Planar quadrotor (PVTOL without coupling): x'' = -u1 sin th, y'' = u1 cos th - g, th'' = u2.
struct Pvtol;
const G: f64 = 9.81;
impl Dynamics for Pvtol {
    fn n_states(&self) -> usize {
        6
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        vec![
            x[1].clone(),
            -(u[0].clone() * x[4].sin()),
            x[3].clone(),
            u[0].clone() * x[4].cos() - S::cst(G),
            x[5].clone(),
            u[1].clone(),
        ]
    }
}
struct PvtolMap;
impl FlatMap for PvtolMap {
    fn n_outputs(&self) -> usize {
        2
    }
    fn order(&self) -> usize {
        4
    }
    fn map(&self, y: &[Jet]) -> (Vec<Jet>, Vec<Jet>) {
        let (xd, yd) = (y[0].derivative(), y[1].derivative());
        let (ax, ay) = (xd.derivative(), yd.derivative() + Jet::cst(G));
        let th = (-ax.clone()).atan2(&ay);
        let u1 = (ax.clone() * ax + ay.clone() * ay).sqrt();
        let w = th.derivative();
        let u2 = w.derivative();
        (
            vec![y[0].clone(), xd, y[1].clone(), yd, th, w],
            vec![u1, u2],
        )
    }
    fn regularity(&self, y: &[Jet]) -> Jet {
        let ax = y[0].derivative().derivative();
        let ay = y[1].derivative().derivative() + Jet::cst(G);
        ax.clone() * ax + ay.clone() * ay
    }
}

/// A smooth curved reference: x = 3 sin(0.4 t) + t, y = 2 cos(0.3 t) + 0.5 t.
struct Wiggle;
impl Reference for Wiggle {
    fn dim(&self) -> usize {
        2
    }
    fn t_final(&self) -> f64 {
        8.0
    }
    fn eval<S: Scalar>(&self, t: &S) -> Vec<S> {
        vec![
            S::cst(3.0) * (t.clone() * S::cst(0.4)).sin() + t.clone(),
            S::cst(2.0) * (t.clone() * S::cst(0.3)).cos() + S::cst(0.5) * t.clone(),
        ]
    }
}

/// A correct flat map leaves only rounding in the residual; 1e-10 relative is far above it and
/// far below the O(1) residual of a wrong map.
const SUBSTITUTION_TOL: f64 = 1e-10;

#[test]
fn textbook_flat_maps_pass_substitution_and_a_wrong_one_fails() {
    let opts = RootOptions::default();
    let car = Car { wheelbase: 0.5 };
    let ok = check_flat_map(
        &car,
        &CarMap {
            wheelbase: 0.5,
            swap: false,
        },
        &Wiggle,
        200,
        &opts,
    )
    .expect("check");
    assert!(
        ok.max_residual <= SUBSTITUTION_TOL && ok.non_finite_times.is_empty(),
        "{}",
        ok.max_residual
    );
    let bad = check_flat_map(
        &car,
        &CarMap {
            wheelbase: 0.5,
            swap: true,
        },
        &Wiggle,
        200,
        &opts,
    )
    .expect("check");
    assert!(bad.max_residual > 1e-2, "{}", bad.max_residual);
    let q = check_flat_map(&Pvtol, &PvtolMap, &Wiggle, 200, &opts).expect("check");
    assert!(q.max_residual <= SUBSTITUTION_TOL, "{}", q.max_residual);
    // a rest-to-rest straight quintic: the car's map is singular at both ends (v = 0, v^2 has a
    // root of multiplicity 4 since x' ~ t^2)
    let z = vec![0.0, 0.0, 0.0];
    let line = PolynomialReference::hermite(
        2.0,
        &[z.clone(), z.clone()],
        &[vec![1.0, 0.0, 0.0], vec![0.5, 0.0, 0.0]],
    )
    .expect("valid");
    let s = check_flat_map(
        &car,
        &CarMap {
            wheelbase: 0.5,
            swap: false,
        },
        &line,
        50,
        &opts,
    )
    .expect("check");
    let found: Vec<(f64, usize)> = s.singular.iter().map(|r| (r.t, r.multiplicity)).collect();
    assert_eq!(found.len(), 2, "{found:?}");
    assert!(
        found[0].0.abs() <= 1e-9
            && found[0].1 == 4
            && (found[1].0 - 2.0).abs() <= 1e-9
            && found[1].1 == 4,
        "{found:?}"
    );
}

#[test]
fn flyer_flat_map_from_the_model_passes_substitution_on_both_signs() {
    let p = X4Params::default();
    let opts = RootOptions::default();
    let model = nlcheck::models::x4_flyer::Translational(p);
    for branch in [
        Branch::Atan2 { sign: 1.0 },
        Branch::Atan2 { sign: -1.0 },
        Branch::Arctan,
    ] {
        let c = check_flat_map(
            &model,
            &FlyerFlatMap { params: p, branch },
            &Wiggle,
            200,
            &opts,
        )
        .expect("check");
        assert!(
            c.max_residual <= SUBSTITUTION_TOL,
            "{branch:?}: {}",
            c.max_residual
        );
    }
}

#[test]
fn damped_inverse_is_the_inverse_without_damping() {
    let a = nalgebra::DMatrix::from_row_slice(2, 2, &[0.3, 1.2, -0.7, 0.4]);
    let i = damped_inverse(&a, 0.0).expect("invertible") * &a;
    assert!((i - nalgebra::DMatrix::<f64>::identity(2, 2)).amax() <= AD_TOL);
    let s = nalgebra::DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
    let d = damped_inverse(&s, 0.1).expect("damped");
    assert!(d.amax() <= 1.0 + AD_TOL);
}

/// The corrected law converges on the model from small errors. With k1 = 2, k2 = 1 the exact
/// linearization gives each axis e(t) = (e0 + (e0' + e0) t) e^{-t}, i.e. |e(T_f)| =
/// 11 e^{-10} |e0| = 5.0e-4 |e0| at T_f = 10 s from a pure position error, and no overshoot.
/// The nonlinear remainder is second order in |e0| = 0.07 m, so we allow twice the linear bound
/// at T_f and 10 % above |e0| along the way. The reference is the lateral-bump one, along which
/// u^r stays away from zero (delta = 0: the exact inverse).
/// The hand-derived flat map of (15) is singular along (17) once, at T_f / 2 where the
/// acceleration reverses: x''^2 + y''^2 has a double root there (the exact law's runs through it
/// are in tests/exact_law.rs).
#[test]
fn hand_flat_map_is_singular_once_along_17() {
    let p = X4Params::default();
    let r = RationalPointToPoint {
        target: vec![2.0, 2.0],
        t_final_s: 10.0,
    };
    let map = FlyerFlatMap {
        params: p,
        branch: Branch::Atan2 { sign: 1.0 },
    };
    let sing =
        nlcheck::flat::flatmap::singular_points(&map, &r, &RootOptions::default()).expect("roots");
    assert_eq!(sing.len(), 1);
    assert!((sing[0].t - 5.0).abs() <= ROOT_TOL && sing[0].multiplicity == 2);
}

/// The paper's Sections 5-6 through `nlcheck::paper::flat`, against values derived by hand from
/// model (1)-(2)/(15): the model's M is (11) with its rows swapped; (12) on the model gives the
/// exchange matrix; psi'' = tau_psi gives tau_psi^r = psi^r'', so the Remark's residual is
/// max |psi^r'' - psi^r'| (recomputed here from the reference's jets); the exact inverse gives
/// Delta'' = -k1 Delta' - k2 Delta; (17) has x''(0) = 2 p_d / T_f^2 and, by its symmetry about
/// T_f / 2, x''(T_f / 2) = 0 as its only singular time.
#[test]
fn paper_flat_claims_match_hand_derivations() {
    let cfg = nlcheck::config::RunConfig {
        quick: true,
        samples: 200,
        ..Default::default()
    };
    let part = nlcheck::paper::flat::part(&cfg).expect("part");
    let claim = |id: &str| {
        part.claims
            .iter()
            .find(|c| c.id == id)
            .unwrap_or_else(|| panic!("{id} missing"))
    };
    let ev = |id: &str, key: &str| {
        claim(id).evidence[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{id}.{key}"))
    };
    assert!(ev("flat.jacobian", "max_abs_diff_rows_swapped") <= AD_TOL);
    assert!(ev("flat.jacobian", "max_abs_symbolic_minus_ad") <= AD_TOL);
    assert!(ev("flat.jacobian", "max_abs_diff") >= 1.0);
    let prod = &claim("flat.inverse").evidence["model_times_12"];
    for (i, j, want) in [(0, 0, 0.0), (0, 1, 1.0), (1, 0, 1.0), (1, 1, 0.0)] {
        let got = prod[i][j].as_f64().expect("entry");
        assert!((got - want).abs() <= AD_TOL, "M (12) [{i}][{j}] = {got}");
    }
    assert!(ev("flat.inverse", "corrected_law_residual") <= AD_TOL);

    // the Remark's residual against max |psi^r'' - psi^r'| along the same curved reference
    let h = part.analyses[0].evidence["bump_height"]
        .as_f64()
        .expect("bump height");
    let p = X4Params::default();
    let bump = lateral_bump_reference(2.0, 10.0, h).expect("reference");
    let inputs = ReferenceInputs::new(p, &bump, &[]);
    let n = 100; // the quick run's sample count
    let want = (0..=n)
        .map(|i| {
            let r = inputs.at(10.0 * i as f64 / n as f64);
            (r.psi_ddot - r.psi_dot).abs()
        })
        .fold(0.0, f64::max);
    let got = ev("flat.yaw-reference", "max_residual_printed_bump");
    assert!(close(got, want, 1e-9), "{got} vs {want}");
    assert!(
        want > 0.1,
        "the curved reference must tell the torques apart"
    );
    assert!(ev("flat.yaw-reference", "sim_max_yaw_error_model") <= 1e-8);

    for g in claim("flat.tracking-stable").evidence["gain_pairs"]
        .as_array()
        .expect("gain pairs")
    {
        assert!(g["corrected_minus_decoupled"].as_f64().expect("diff") <= 1e-9);
    }
    assert!(close(
        ev("plan.boundary", "xddot_0"),
        2.0 * 2.0 / 100.0,
        AD_TOL
    ));
    assert!(close(
        ev("plan.boundary", "xddot_tf"),
        -2.0 * 2.0 / 100.0,
        AD_TOL
    ));
    let sing = claim("plan.regular").evidence["singular_times"]
        .as_array()
        .expect("times")
        .clone();
    assert_eq!(sing.len(), 1);
    assert!((sing[0].as_f64().expect("t") - 5.0).abs() <= 1e-9);
    use nlcheck::results::Verdict::{Fails, Holds};
    for (id, want) in [
        ("flat.jacobian", Fails),
        ("flat.invertible", Holds),
        ("flat.inverse", Fails),
        ("flat.reference-inputs", Fails),
        ("flat.tracking-stable", Fails),
        ("flat.yaw-reference", Fails),
        ("plan.boundary", Fails),
        ("plan.regular", Fails),
    ] {
        assert_eq!(claim(id).verdict, want, "{id}");
    }
}
