//! The exact (input-output linearizing) law derived from a model ([`nlcheck::flat::exact`]):
//! relative degrees, the law's input against hand formulas, the linearized error dynamics
//! against the companion matrices of the gains, the typed errors of systems that need a dynamic
//! extension, and closed-loop tracking runs.

use nalgebra::DMatrix;
use nlcheck::expr::Expr;
use nlcheck::flat::FlatError;
use nlcheck::flat::exact::{ExactError, ExactLaw, exact_law_at_reference, exact_tracking_outcome};
use nlcheck::flat::inversion::Prolongation;
use nlcheck::flat::model::{CONVERGE_RATIO, reference_outcome};
use nlcheck::model_file::flat::ReferenceSpec;
use nlcheck::models::x4_flyer::{X4Params, translational};
use nlcheck::rng::Rng;
use nlcheck::scalar::Scalar;
use nlcheck::system::System;

fn names(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// `x1' = x2`, `x2' = u`.
fn chain() -> System {
    let v = Expr::vars(0, 3);
    System::new(
        "chain",
        names(&["x1", "x2"]),
        names(&["u"]),
        vec![v[1].clone(), v[2].clone()],
    )
}

/// Model (15) of the flyer: states `(x, x1, y, y1)`, inputs `(u, psi)`.
fn flyer(p: &X4Params) -> System {
    let v = Expr::vars(0, 6);
    System::new(
        "x4-translational",
        names(&["x", "x1", "y", "y1"]),
        names(&["u", "psi"]),
        translational(p, &v[..4], &v[4..]),
    )
}

fn max_diff(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    assert_eq!(a.shape(), b.shape());
    (a - b).iter().fold(0.0_f64, |m, v| m.max(v.abs()))
}

/// `T A T^{-1}` (the linearization in the linearizing coordinates).
fn in_coordinates(law: &ExactLaw, a: &DMatrix<f64>, x: &[f64]) -> DMatrix<f64> {
    let t = law.coordinates_jacobian(x);
    let ti = t.clone().try_inverse().expect("T regular");
    t * a * ti
}

#[test]
fn chain_linearization_is_the_companion_matrix() {
    let sys = chain();
    let law = ExactLaw::new(&sys, &[Expr::var(0)], &[vec![1.0, 2.0]]).unwrap();
    assert_eq!(law.degrees(), &[2]);
    let want = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, -2.0]);
    assert!(max_diff(&law.companion(), &want) == 0.0);
    let mut rng = Rng::new(0xc4a1, 0);
    for _ in 0..10 {
        let x: Vec<f64> = (0..2).map(|_| rng.range(-3.0, 3.0)).collect();
        let u = [rng.range(-3.0, 3.0)];
        let y: Vec<f64> = (0..3).map(|_| rng.range(-3.0, 3.0)).collect();
        let a = law.linearization(rng.uniform(), &x, &u, &y);
        assert!(max_diff(&a, &want) <= 1e-12, "{a}");
    }
    // The input: v = y'' - 1 (x1 - y) - 2 (x2 - y').
    let out = law.input(0.0, &[0.5, -1.0], &[0.2, 0.3, 1.5], &[0.0]);
    let hand = 1.5 - (0.5 - 0.2) - 2.0 * (-1.0 - 0.3);
    assert!(out.converged && !out.damped, "{out:?}");
    assert!((out.u[0] - hand).abs() <= 1e-12, "{out:?} vs {hand}");
}

/// The nearest to `guess` of `atan2(ax, ay) + j pi`, and `u = m (ax sin psi + ay cos psi)`:
/// the solutions of `u (sin psi, cos psi) = m a` derived by hand.
fn hand_flyer_input(m: f64, ax: f64, ay: f64, guess: f64) -> (f64, f64) {
    let pi = std::f64::consts::PI;
    let base = ax.atan2(ay);
    let j = ((guess - base) / pi).round();
    let psi = base + j * pi;
    (m * (ax * psi.sin() + ay * psi.cos()), psi)
}

#[test]
fn flyer_input_matches_the_hand_inverse_on_the_nearest_branch() {
    let p = X4Params::default();
    let sys = flyer(&p);
    let outputs = [Expr::var(0), Expr::var(2)];
    let (k1, k2) = (3.0, 2.0);
    let law = ExactLaw::new(&sys, &outputs, &[vec![k2, k1], vec![k2, k1]]).unwrap();
    assert_eq!(law.degrees(), &[2, 2]);
    let mut rng = Rng::new(0xf1e7, 1);
    let mut branches = [0, 0];
    for _ in 0..200 {
        // reference jet (x_r, y_r, x_r', y_r', x_r'', y_r''), |a_r| in [2, 10]
        let (r_a, th) = (rng.range(2.0, 10.0), rng.range(-3.1, 3.1));
        let mut y: Vec<f64> = (0..4).map(|_| rng.range(-2.0, 2.0)).collect();
        y.extend([r_a * th.sin(), r_a * th.cos()]);
        let e: Vec<f64> = (0..4).map(|_| rng.range(-0.2, 0.2)).collect();
        let x = [y[0] + e[0], y[2] + e[1], y[1] + e[2], y[3] + e[3]];
        // reference inputs on either branch, yaw shifted by a multiple of 2 pi
        let s = if rng.uniform() < 0.5 { 1.0 } else { -1.0 };
        let turns = (rng.range(-2.0, 2.0)).round() * 2.0 * std::f64::consts::PI;
        let guess = [s * p.mass_kg * r_a, (s * y[4]).atan2(s * y[5]) + turns];
        let ax = y[4] - k1 * e[1] - k2 * e[0];
        let ay = y[5] - k1 * e[3] - k2 * e[2];
        let (u, psi) = hand_flyer_input(p.mass_kg, ax, ay, guess[1]);
        let out = law.input(0.0, &x, &y, &guess);
        assert!(out.converged, "{out:?}");
        assert!(
            (out.u[0] - u).abs() <= 1e-10 * (1.0 + u.abs()),
            "{out:?} vs {u}"
        );
        assert!((out.u[1] - psi).abs() <= 1e-10, "{out:?} vs {psi}");
        assert!((out.u[1] - guess[1]).abs() < 0.5 * std::f64::consts::PI);
        branches[usize::from(u < 0.0)] += 1;
    }
    assert!(branches[0] > 20 && branches[1] > 20, "{branches:?}");
}

#[test]
fn flyer_linearization_is_block_diagonal() {
    let p = X4Params::default();
    let sys = flyer(&p);
    let outputs = [Expr::var(0), Expr::var(2)];
    let (k1, k2) = (1.7, 0.8);
    let law = ExactLaw::new(&sys, &outputs, &[vec![k2, k1], vec![k2, k1]]).unwrap();
    let blk = [0.0, 1.0, -k2, -k1];
    let want = DMatrix::from_fn(4, 4, |i, j| {
        if i / 2 == j / 2 {
            blk[2 * (i % 2) + j % 2]
        } else {
            0.0
        }
    });
    assert!(max_diff(&law.companion(), &want) == 0.0);
    let mut rng = Rng::new(0xb10c, 2);
    for _ in 0..20 {
        let xr: Vec<f64> = (0..4).map(|_| rng.range(-2.0, 2.0)).collect();
        let ur = [rng.range(2.0, 20.0), rng.range(-3.0, 3.0)];
        let a = law.linearization(0.0, &xr, &ur, &[]);
        assert!(max_diff(&a, &want) <= 1e-12, "{a}");
    }
}

#[test]
fn nonlinear_coordinates_conjugate_to_the_companion_at_rest() {
    // x1' = x2 + x1^2, x2' = (1 + x1^2) u: xi = (x1, x2 + x1^2) is not the state; at rest
    // (x2 = -x1^2, u = 0) T is constant along the reference and T A T^{-1} = C.
    let v = Expr::vars(0, 3);
    let f = vec![
        v[1].clone() + v[0].powi(2),
        (Expr::cst(1.0) + v[0].powi(2)) * v[2].clone(),
    ];
    let sys = System::new("quadratic", names(&["x1", "x2"]), names(&["u"]), f);
    let law = ExactLaw::new(&sys, &[v[0].clone()], &[vec![2.0, 3.0]]).unwrap();
    for x1 in [-1.3, 0.0, 0.4, 2.0] {
        let xr = [x1, -x1 * x1];
        let yr = [x1, 0.0, 0.0];
        let out = law.input(0.0, &xr, &yr, &[0.3]);
        assert!(out.converged && out.u[0].abs() <= 1e-12, "{out:?}");
        let a = law.linearization(0.0, &xr, &out.u, &yr);
        let c = in_coordinates(&law, &a, &xr);
        assert!(max_diff(&c, &law.companion()) <= 1e-12, "{c}");
    }
}

fn unicycle() -> System {
    let v = Expr::vars(0, 5);
    let f = vec![
        v[3].clone() * v[2].cos(),
        v[3].clone() * v[2].sin(),
        v[4].clone(),
    ];
    System::new(
        "unicycle",
        names(&["x", "y", "theta"]),
        names(&["v", "omega"]),
        f,
    )
}

fn exact_error(r: Result<ExactLaw, FlatError>) -> ExactError {
    match r {
        Err(FlatError::Exact(e)) => e,
        other => panic!("expected an exact-linearization error, got {other:?}"),
    }
}

#[test]
fn unicycle_needs_a_dynamic_extension() {
    let sys = unicycle();
    let outputs = [Expr::var(0), Expr::var(1)];
    let e = exact_error(ExactLaw::new(&sys, &outputs, &[vec![1.0], vec![1.0]]));
    assert!(
        matches!(e, ExactError::SingularDecoupling { ref degrees, rank: 1, inputs: 2, .. } if degrees == &[1, 1]),
        "{e:?}"
    );
    assert!(e.to_string().contains("dynamic extension"), "{e}");
    // The prolonged inversion does handle it (the unicycle is flat).
    assert!(Prolongation::new(&sys, &outputs, 0).is_ok());
}

#[test]
fn typed_errors_name_the_failing_condition() {
    let v = Expr::vars(0, 3);
    // x1' = u, x2' = -x2: output x1 has degree 1 < n = 2 (zero dynamics x2).
    let zd = System::new(
        "zero-dynamics",
        names(&["x1", "x2"]),
        names(&["u"]),
        vec![v[2].clone(), -v[1].clone()],
    );
    let e = exact_error(ExactLaw::new(&zd, &[v[0].clone()], &[vec![1.0]]));
    assert_eq!(
        e,
        ExactError::ZeroDynamics {
            degrees: vec![1],
            sum: 1,
            states: 2
        }
    );
    assert!(e.to_string().contains("dynamic extension"));
    // Output x2 never sees the input.
    let e = exact_error(ExactLaw::new(&zd, &[v[1].clone()], &[vec![1.0]]));
    assert!(
        matches!(e, ExactError::NoRelativeDegree { output: 0, .. }),
        "{e:?}"
    );
    // Symbolic dependence that cancels: x1' = x2 + sin(u)^2 + cos(u)^2 - 1, x2' = u.
    let one = v[2].sin().powi(2) + v[2].cos().powi(2) - Expr::cst(1.0);
    let cancel = System::new(
        "cancel",
        names(&["x1", "x2"]),
        names(&["u"]),
        vec![v[1].clone() + one, v[2].clone()],
    );
    let law = ExactLaw::new(&cancel, &[v[0].clone()], &[vec![1.0, 2.0]]).unwrap();
    assert_eq!(law.degrees(), &[2]);
    // Gains that do not match the degrees, and a wrong output count.
    let sys = chain();
    let e = exact_error(ExactLaw::new(&sys, &[v[0].clone()], &[vec![1.0]]));
    assert_eq!(
        e,
        ExactError::Gains {
            output: 0,
            degree: 2,
            found: 1
        }
    );
    let e = exact_error(ExactLaw::new(&sys, &[v[0].clone()], &[]));
    assert!(matches!(
        e,
        ExactError::GainCount {
            found: 0,
            outputs: 1
        }
    ));
    let e = exact_error(ExactLaw::new(&sys, &[v[0].clone(), v[1].clone()], &[]));
    assert!(matches!(
        e,
        ExactError::Count {
            outputs: 2,
            inputs: 1
        }
    ));
}

#[test]
fn singular_decoupling_gives_a_finite_best_iterate() {
    let p = X4Params::default();
    let sys = flyer(&p);
    let outputs = [Expr::var(0), Expr::var(2)];
    let law = ExactLaw::new(&sys, &outputs, &[vec![1.0, 1.0], vec![1.0, 1.0]]).unwrap();
    // Guess u = 0: the decoupling matrix (sin psi, u cos psi; cos psi, -u sin psi) / m is
    // singular there, Newton cannot start, the damped iteration finds the root.
    let y = [0.0, 0.0, 0.0, 0.0, 3.0, 4.0];
    let out = law.input(0.0, &[0.0; 4], &y, &[0.0, 0.2]);
    assert!(out.damped && out.converged, "{out:?}");
    let (u, psi) = (out.u[0], out.u[1]);
    assert!((u * psi.sin() - 6.0).abs() < 1e-9 && (u * psi.cos() - 8.0).abs() < 1e-9);
    // A non-finite start is reported, not hidden.
    let out = law.input(0.0, &[0.0; 4], &y, &[f64::NAN, 0.0]);
    assert!(!out.converged && out.residual.is_infinite(), "{out:?}");
}

fn sine_reference(t1: f64) -> ReferenceSpec {
    ReferenceSpec {
        outputs: vec![Expr::var(0).sin()],
        horizon: (0.0, t1),
        text: vec!["sin(t)".into()],
        time: "t".into(),
    }
}

#[test]
fn exact_tracking_of_the_chain_converges() {
    let sys = chain();
    let outputs = [Expr::var(0)];
    let p = Prolongation::new(&sys, &outputs, 0).unwrap();
    let r = sine_reference(10.0);
    let reference = reference_outcome(&sys, &p, &r, 200, 0).unwrap();
    let law = ExactLaw::new(&sys, &outputs, &[vec![1.0, 2.0]]).unwrap();
    let errors = [vec![0.5, -0.3], vec![-0.2, 0.4], vec![0.0, 0.0]];
    let out = exact_tracking_outcome(&sys, &p, &r, &law, &errors, &reference);
    for run in &out.runs {
        assert!(run.left_at.is_none() && run.error.is_none(), "{run:?}");
        let ratio = run.final_norm / run.initial_norm.max(1e-6);
        assert!(ratio < CONVERGE_RATIO, "{ratio} {run:?}");
    }
    let at = exact_law_at_reference(&sys, &p, &r, &law, &reference);
    assert_eq!(at.len(), reference.times.len());
    for l in &at {
        assert!(l.defect.iter().all(|d| d.abs() <= 1e-9), "{l:?}");
        assert!(max_diff(&l.jacobian, &law.companion()) <= 1e-12);
    }
}

#[test]
fn exact_tracking_of_the_flyer_converges() {
    let p = X4Params::default();
    let sys = flyer(&p);
    let outputs = [Expr::var(0), Expr::var(2)];
    let pro = Prolongation::new(&sys, &outputs, 0).unwrap();
    // A circle: the acceleration never vanishes.
    let t = Expr::var(0);
    let r = ReferenceSpec {
        outputs: vec![Expr::cst(2.0) * t.cos(), Expr::cst(2.0) * t.sin()],
        horizon: (0.0, 8.0),
        text: vec!["2 cos(t)".into(), "2 sin(t)".into()],
        time: "t".into(),
    };
    let reference = reference_outcome(&sys, &pro, &r, 160, 0).unwrap();
    let law = ExactLaw::new(&sys, &outputs, &[vec![4.0, 4.0], vec![4.0, 4.0]]).unwrap();
    let errors = [vec![0.1, 0.0, -0.1, 0.05], vec![-0.05, 0.1, 0.0, 0.0]];
    let out = exact_tracking_outcome(&sys, &pro, &r, &law, &errors, &reference);
    for run in &out.runs {
        assert!(run.left_at.is_none() && run.error.is_none(), "{run:?}");
        assert!(
            run.final_norm / run.initial_norm < CONVERGE_RATIO,
            "{run:?}"
        );
    }
    for l in exact_law_at_reference(&sys, &pro, &r, &law, &reference) {
        assert!(l.defect.iter().all(|d| d.abs() <= 1e-9), "{l:?}");
        assert!(max_diff(&l.jacobian, &law.companion()) <= 1e-10);
    }
}

/// Reference (17), `p_d tau^2 / (tau^2 + (1 - tau)^2)` with `tau = t / T_f` on both axes: its
/// acceleration vanishes at `T_f / 2`, where `u_r = 0` and the decoupling matrix at the
/// reference input is singular.
fn reference_17(pd: f64, tf: f64) -> ReferenceSpec {
    let tau = Expr::var(0) / Expr::cst(tf);
    let one_minus = Expr::cst(1.0) - tau.clone();
    let e = Expr::cst(pd) * tau.powi(2) / (tau.powi(2) + one_minus.powi(2));
    ReferenceSpec {
        outputs: vec![e.clone(), e],
        horizon: (0.0, tf),
        text: vec!["(17)".into(); 2],
        time: "t".into(),
    }
}

/// As the hand-written flat inverse (tests/flat.rs), the generic exact law makes the error
/// dynamics exactly `e'' = -k1 e' - k2 e` through the singular time of (17): with k1 = 2,
/// k2 = 1 each axis follows `e(t) = (e0 + (e0' + e0) t) e^{-t}`; the reference states are
/// taken from the reference's jets (the grid inversion fails at the singular time). The
/// integrator runs at rtol 1e-9, atol 1e-11 on states of size ~2 m: 1e-7 m bounds its error.
#[test]
fn exact_law_gives_linear_error_dynamics_through_the_singular_time() {
    use nlcheck::expr::Tape;
    use nlcheck::flat::model::reference_jet;
    let p = X4Params::default();
    let sys = flyer(&p);
    let outputs = [Expr::var(0), Expr::var(2)];
    let pro = Prolongation::new(&sys, &outputs, 0).unwrap();
    let r = reference_17(2.0, 10.0);
    let reference = reference_outcome(&sys, &pro, &r, 100, 0).unwrap();
    assert!(
        reference
            .singular_times
            .iter()
            .any(|s| (s.t - 5.0).abs() < 1e-6),
        "{:?}",
        reference.singular_times
    );
    let law = ExactLaw::new(&sys, &outputs, &[vec![1.0, 2.0], vec![1.0, 2.0]]).unwrap();
    let e0 = vec![0.1, 0.02, -0.1, 0.05];
    let out = exact_tracking_outcome(&sys, &pro, &r, &law, std::slice::from_ref(&e0), &reference);
    let run = &out.runs[0];
    assert!(run.left_at.is_none() && run.error.is_none(), "{run:?}");
    let tape = Tape::compile(&r.outputs);
    for ((t, s), ur) in reference
        .times
        .iter()
        .zip(&run.states)
        .zip(&reference.inputs)
    {
        let y = reference_jet(&tape, *t, 2);
        let at = law.input(*t, s, &y, ur);
        assert!(at.converged, "t={t}: {at:?}");
        for (axis, (e, ed)) in [(0, (e0[0], e0[1])), (2, (e0[2], e0[3]))] {
            let want = (e + (ed + e) * t) * (-t).exp();
            let got = s[axis] - y[axis / 2];
            assert!(
                (got - want).abs() <= 1e-7,
                "t={t} axis={axis}: {got} vs {want}"
            );
        }
    }
}
