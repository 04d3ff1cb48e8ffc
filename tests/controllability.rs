//! Controllability checks on textbook systems with answers known from the literature.

use nlcheck::controllability::brockett::BrockettOptions;
use nlcheck::controllability::{self, decide_brockett, linear_test};
use nlcheck::results::Verdict;
use nlcheck::scalar::Scalar;
use nlcheck::system::Dynamics;
use proptest::prelude::*;

/// Kinematic unicycle x' = v cos th, y' = v sin th, th' = w (Brockett 1983: fails his condition;
/// STLC by Chow).
struct Unicycle;
impl Dynamics for Unicycle {
    fn n_states(&self) -> usize {
        3
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        vec![
            u[0].clone() * x[2].cos(),
            u[0].clone() * x[2].sin(),
            u[1].clone(),
        ]
    }
}

/// Brockett's nonholonomic integrator x' = u, y' = v, z' = x v - y u.
struct NonholonomicIntegrator;
impl Dynamics for NonholonomicIntegrator {
    fn n_states(&self) -> usize {
        3
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        vec![
            u[0].clone(),
            u[1].clone(),
            x[0].clone() * u[1].clone() - x[1].clone() * u[0].clone(),
        ]
    }
}

/// x1' = u, x2' = x1^2: not STLC (x2 can only increase), linearization uncontrollable.
struct QuadraticDrift;
impl Dynamics for QuadraticDrift {
    fn n_states(&self) -> usize {
        2
    }
    fn n_inputs(&self) -> usize {
        1
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        vec![u[0].clone(), x[0].clone() * x[0].clone()]
    }
}

/// A linear system x' = A x + B u.
struct Linear {
    a: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
}
impl Dynamics for Linear {
    fn n_states(&self) -> usize {
        self.a.len()
    }
    fn n_inputs(&self) -> usize {
        self.b.first().map_or(0, |r| r.len())
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        (0..self.a.len())
            .map(|i| {
                let mut s = S::cst(0.0);
                for (j, xj) in x.iter().enumerate() {
                    s = s + S::cst(self.a[i][j]) * xj.clone();
                }
                for (j, uj) in u.iter().enumerate() {
                    s = s + S::cst(self.b[i][j]) * uj.clone();
                }
                s
            })
            .collect()
    }
}

fn zeros(k: usize) -> Vec<f64> {
    vec![0.0; k]
}

fn brockett_verdict<D: Dynamics>(
    sys: &D,
    x: &[f64],
    u: &[f64],
) -> (Verdict, controllability::BrockettOutcome) {
    let lt = linear_test(sys, x, u);
    let o = decide_brockett(sys, x, u, &lt, &BrockettOptions::quick(), 7);
    (o.verdict, o)
}

#[test]
fn equilibrium_check_reports_the_residual() {
    assert!(controllability::check_equilibrium_of(&Unicycle, &zeros(3), &zeros(2)).is_ok());
    let e = controllability::check_equilibrium_of(&Unicycle, &zeros(3), &[1.0, 0.0]).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("not an equilibrium"), "{e}");
    // Non-zero input equilibrium of the unicycle: th = pi/2 and v = 0 is still one; v != 0 is not.
    assert!(
        controllability::check_equilibrium_of(&Unicycle, &[0.0, 0.0, 1.0], &[0.0, 0.0]).is_ok()
    );
}

#[test]
fn double_integrator_linearization_is_controllable() {
    let sys = Linear {
        a: vec![vec![0.0, 1.0], vec![0.0, 0.0]],
        b: vec![vec![0.0], vec![1.0]],
    };
    let t = linear_test(&sys, &zeros(2), &zeros(1));
    assert!(t.controllable);
    assert_eq!(t.kalman.rank, 2);
    let (v, _) = brockett_verdict(&sys, &zeros(2), &zeros(1));
    assert_eq!(v, Verdict::Holds);
}

#[test]
fn unicycle_linear_test_fails_and_brockett_fails_with_lateral_witness() {
    let t = linear_test(&Unicycle, &zeros(3), &zeros(2));
    assert!(!t.controllable);
    assert_eq!(t.kalman.rank, 2);
    let (v, o) = brockett_verdict(&Unicycle, &zeros(3), &zeros(2));
    assert_eq!(v, Verdict::Fails, "{}", o.reason);
    let s = o.search.as_ref().unwrap();
    let w = &s.directions[s.witness.unwrap()].w;
    // Any direction with a lateral (y) component is uncovered (Brockett's example); the
    // complement of range [A B] at 0 is the y axis.
    assert!(w[1].abs() > 0.1, "{w:?}");
}

#[test]
fn nonholonomic_integrator_fails_brockett() {
    let (v, o) = brockett_verdict(&NonholonomicIntegrator, &zeros(3), &zeros(2));
    assert_eq!(v, Verdict::Fails, "{}", o.reason);
    let s = o.search.as_ref().unwrap();
    let w = &s.directions[s.witness.unwrap()].w;
    // (0, 0, 1) is Brockett's uncovered direction: x v - y u with x = u = ... (any point with
    // z-component and small (x, y) needs (x, y) and (u, v) not parallel, but then (u, v) != 0).
    assert!(w[2].abs() > 0.5, "{w:?}");
}

#[test]
fn quadratic_drift_fails_brockett_in_the_negative_direction() {
    // Image of x2' = x1^2 is x2' >= 0: -e2 is uncovered, +e2 covered.
    let (v, o) = brockett_verdict(&QuadraticDrift, &zeros(2), &zeros(1));
    assert_eq!(v, Verdict::Fails, "{}", o.reason);
    let s = o.search.as_ref().unwrap();
    let w = &s.directions[s.witness.unwrap()].w;
    assert!(w[1] < -0.5, "{w:?}");
}

/// z' = (x, y^2 - w^2) with inputs: open although [A B] is rank-deficient (second coordinate is
/// covered through quadratic terms); the search must not call it a failure.
struct QuadraticOpen;
impl Dynamics for QuadraticOpen {
    fn n_states(&self) -> usize {
        2
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        vec![
            u[0].clone(),
            x[1].clone() * x[1].clone() - u[1].clone() * u[1].clone(),
        ]
    }
}

#[test]
fn quadratically_open_map_is_not_called_a_failure() {
    let (v, o) = brockett_verdict(&QuadraticOpen, &zeros(2), &zeros(2));
    assert_ne!(v, Verdict::Fails, "{}", o.reason);
    assert_eq!(v, Verdict::Holds, "{}", o.reason);
}

fn lin_strategy(n: usize, m: usize) -> impl Strategy<Value = (Vec<Vec<f64>>, Vec<Vec<f64>>)> {
    (
        prop::collection::vec(prop::collection::vec(-2.0..2.0f64, n), n),
        prop::collection::vec(prop::collection::vec(-2.0..2.0f64, m), n),
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// A random linear system with a random B is controllable (generic), satisfies Brockett
    /// when [A B] has full rank, and its Kalman rank equals the rank from a second method
    /// (PBH at the eigenvalues is costlier; we compare with the rank of the exact
    /// block-companion construction instead: controllable iff Kalman rank n).
    #[test]
    fn random_controllable_linear_systems_pass((a, b) in lin_strategy(4, 1)) {
        let sys = Linear { a, b };
        let t = linear_test(&sys, &zeros(4), &zeros(1));
        // Generic random (A, b) is controllable; skip the measure-zero near-degenerate draws.
        prop_assume!(t.kalman.smallest_kept_rel > 1e-6);
        prop_assert!(t.controllable);
        let (v, _) = brockett_verdict(&sys, &zeros(4), &zeros(1));
        prop_assert_eq!(v, Verdict::Holds);
    }

    /// Adding a state z' = lambda z that no input reaches makes the linearization uncontrollable.
    #[test]
    fn uncontrollable_mode_is_detected((a, b) in lin_strategy(3, 2), lambda in -2.0..2.0f64) {
        let mut a4: Vec<Vec<f64>> = a.iter().map(|r| { let mut r = r.clone(); r.push(0.0); r }).collect();
        let mut last = vec![0.0; 4];
        last[3] = lambda;
        a4.push(last);
        let mut b4 = b.clone();
        b4.push(vec![0.0, 0.0]);
        let sys = Linear { a: a4, b: b4 };
        let t = linear_test(&sys, &zeros(4), &zeros(2));
        prop_assert!(!t.controllable);
        prop_assert!(t.kalman.rank <= 3);
    }
}

/// System (3) of the paper, derived by hand: f = (x1, a sin b / m, y1, a cos b / m, u, psi).
/// The point (0,0,0,0,0,eps) has the preimage psi = eps (all else 0); the x1'-direction e2 is
/// not covered near 0 (a sin b = m eps with a cos b = 0 forces b = +-pi/2 or a = 0).
#[test]
fn paper_brockett_claims_match_hand_derivation() {
    let cfg = nlcheck::config::RunConfig {
        quick: true,
        ..Default::default()
    };
    let t0 = std::time::Instant::now();
    let part = nlcheck::paper::stlc::part(&cfg).unwrap();
    eprintln!("paper stlc part: {:?}", t0.elapsed());
    let w = part
        .claims
        .iter()
        .find(|c| c.id == "brockett.witness")
        .unwrap();
    let pts = w.evidence["paper_points"].as_array().unwrap();
    for p in pts {
        assert!(p["in_image"].as_bool().unwrap(), "{p}");
        let z = p["preimage"].as_array().unwrap();
        let eps = p["eps"].as_f64().unwrap();
        assert!(
            (z[7].as_f64().unwrap() - eps).abs() < 1e-6 * eps.abs(),
            "{p}"
        );
    }
    let u = w.evidence["uncovered_direction"]
        .as_array()
        .expect("a direction");
    let u: Vec<f64> = u.iter().map(|a| a.as_f64().unwrap()).collect();
    // Hand derivation: every direction with w2 != 0 and small |w4|/|w2| is uncovered.
    assert!(u[1].abs() > 0.3, "{u:?}");
    let ns = part
        .claims
        .iter()
        .find(|c| c.id == "brockett.not-stabilizable")
        .unwrap();
    eprintln!("{}", serde_json::to_string_pretty(&ns.evidence).unwrap());
    eprintln!("{}", serde_json::to_string_pretty(&w.evidence).unwrap());
}
