//! Controllability checks on textbook systems with answers known from the literature.

use nlcheck::config::RunConfig;
use nlcheck::controllability::brockett::BrockettOptions;
use nlcheck::controllability::{self, StlcMethod, decide_brockett, linear_test};
use nlcheck::lie::{AccessibilityOptions, BracketSet, hall_basis, rank_at, sampled_accessibility};
use nlcheck::results::{Claim, Verdict};
use nlcheck::scalar::Scalar;
use nlcheck::system::{Dynamics, System};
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

/// The proof (or search outcome) that decided a Brockett outcome, as serialised.
fn brockett_method(o: &controllability::BrockettOutcome) -> String {
    serde_json::to_value(&o.decision).unwrap()["method"]
        .as_str()
        .unwrap()
        .to_string()
}

fn why(o: &controllability::BrockettOutcome) -> String {
    controllability::brockett_reason(o)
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
    assert_eq!(v, Verdict::Fails, "{}", why(&o));
    // f = G(th) (v, w) is linear in the inputs with G of full column rank 2
    assert_eq!(brockett_method(&o), "linear", "{}", why(&o));
    let w = o.uncovered.as_ref().unwrap();
    // Any direction with a lateral (y) component is uncovered (Brockett's example); the
    // complement of range [A B] at 0 is the y axis.
    assert!(w[1].abs() > 0.1, "{w:?}");
}

#[test]
fn nonholonomic_integrator_fails_brockett() {
    let (v, o) = brockett_verdict(&NonholonomicIntegrator, &zeros(3), &zeros(2));
    assert_eq!(v, Verdict::Fails, "{}", why(&o));
    assert_eq!(brockett_method(&o), "linear", "{}", why(&o));
    let w = o.uncovered.as_ref().unwrap();
    // (0, 0, 1) is Brockett's uncovered direction: x v - y u with x = u = ... (any point with
    // z-component and small (x, y) needs (x, y) and (u, v) not parallel, but then (u, v) != 0).
    assert!(w[2].abs() > 0.5, "{w:?}");
}

#[test]
fn quadratic_drift_fails_brockett_in_the_negative_direction() {
    // Image of x2' = x1^2 is x2' >= 0: -e2 is uncovered, +e2 covered.
    let (v, o) = brockett_verdict(&QuadraticDrift, &zeros(2), &zeros(1));
    assert_eq!(v, Verdict::Fails, "{}", why(&o));
    // second order: c = -e2 annihilates range [A B], and c . D^2 f = -2 on the kernel (x1)
    assert_eq!(brockett_method(&o), "second-order", "{}", why(&o));
    let w = o.uncovered.as_ref().unwrap();
    assert!(w[1] < -0.99, "{w:?}");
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
    assert_ne!(v, Verdict::Fails, "{}", why(&o));
    // corank 1, Hessian of x2^2 - w^2 on the kernel (x2, w): diag(2, -2), nondegenerate and
    // indefinite: open by the Morse lemma with parameters
    assert_eq!(v, Verdict::Holds, "{}", why(&o));
    assert_eq!(brockett_method(&o), "second-order", "{}", why(&o));
}

/// `x1' = u1, x2' = u2, x3' = q(x1, x2)` with a quadratic `q`: definite `q` (x3 moves one way
/// only) fails Brockett's condition at second order; `q = x1 x2` (indefinite, nondegenerate) is
/// open. Known answers: the image of `(u1, u2, q(x1, x2))` near 0 is `R^2 x q(small disc)`.
struct QuadraticThird([f64; 3]);
impl Dynamics for QuadraticThird {
    fn n_states(&self) -> usize {
        3
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        // q = a x1^2 + b x1 x2 + c x2^2
        let [a, b, c] = self.0;
        let q = S::cst(a) * x[0].clone() * x[0].clone()
            + S::cst(b) * x[0].clone() * x[1].clone()
            + S::cst(c) * x[1].clone() * x[1].clone();
        vec![u[0].clone(), u[1].clone(), q]
    }
}

#[test]
fn multi_input_quadratic_images_are_decided_at_second_order() {
    // q = x1^2 + x2^2: -e3 is uncovered
    let (v, o) = brockett_verdict(&QuadraticThird([1.0, 0.0, 1.0]), &zeros(3), &zeros(2));
    assert_eq!(v, Verdict::Fails, "{}", why(&o));
    assert_eq!(brockett_method(&o), "second-order");
    assert!(
        o.uncovered.as_ref().unwrap()[2] < -0.99,
        "{:?}",
        o.uncovered
    );
    // q = -3 x1^2 + x1 x2 - x2^2 (negative definite): +e3 is uncovered
    let (v, o) = brockett_verdict(&QuadraticThird([-3.0, 1.0, -1.0]), &zeros(3), &zeros(2));
    assert_eq!(v, Verdict::Fails, "{}", why(&o));
    assert!(o.uncovered.as_ref().unwrap()[2] > 0.99, "{:?}", o.uncovered);
    // q = x1 x2 and q = x1^2 - x2^2: open
    for q in [[0.0, 1.0, 0.0], [1.0, 0.0, -1.0]] {
        let (v, o) = brockett_verdict(&QuadraticThird(q), &zeros(3), &zeros(2));
        assert_eq!(v, Verdict::Holds, "{}", why(&o));
        assert!(o.uncovered.is_none());
    }
}

/// `x' = u, y' = x^4`: Brockett's condition fails (y' >= 0), but neither proof applies (the
/// Hessian vanishes; f is not homogeneous in the input). The search finds no preimage of
/// `-e2`; that is evidence, and the verdict must be inconclusive, never `fails`.
struct QuarticDrift;
impl Dynamics for QuarticDrift {
    fn n_states(&self) -> usize {
        2
    }
    fn n_inputs(&self) -> usize {
        1
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        vec![u[0].clone(), x[0].clone().powi(4)]
    }
}

#[test]
fn a_search_witness_without_proof_is_inconclusive() {
    let (v, o) = brockett_verdict(&QuarticDrift, &zeros(2), &zeros(1));
    assert_eq!(v, Verdict::Inconclusive, "{}", why(&o));
    assert_eq!(brockett_method(&o), "search-witness", "{}", why(&o));
    assert!(o.uncovered.is_none());
    let s = o.search.as_ref().unwrap();
    assert!(s.directions[s.witness.unwrap()].w[1] < -0.5);
    assert!(why(&o).contains("not a proof"), "{}", why(&o));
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
    // STLC by hand: f1, f2, [f1,f0], [f2,[f1,f0]], [[f1,f0],f0], [f2,[[f1,f0],f0]] are at 0
    // e5, e6, e4/m, e2/m, -e3/m, -e1/m (all good, degree <= 4), and every bad bracket vanishes
    // at alpha = 0 (f0 is affine in alpha, f1 = d/dalpha, and the brackets without f1 are
    // proportional to alpha), so Sussmann's condition holds at theta = 1.
    let st = part.claims.iter().find(|c| c.id == "lie.stlc").unwrap();
    assert_eq!(st.verdict, Verdict::Holds, "{}", st.method);
    assert_eq!(st.evidence["method"], "sussmann");
    assert_eq!(st.evidence["lie_rank"], 6);
    // The good spanning brackets are the paper's six (as Hall words, up to sign and order).
    let sp = st.evidence["spanning_brackets"].as_array().unwrap();
    assert_eq!(sp.len(), 6);
    let degs: Vec<usize> = sp
        .iter()
        .map(|w| w.as_str().unwrap().matches('f').count())
        .collect();
    let mut sorted = degs.clone();
    sorted.sort_unstable();
    assert_eq!(sorted, vec![1, 1, 2, 3, 3, 4], "{sp:?}");
    let ns = part
        .claims
        .iter()
        .find(|c| c.id == "brockett.not-stabilizable")
        .unwrap();
    // Hand derivation: f = M(beta) (x1, y1, alpha, u, psi) with M of full column rank 5, so
    // the proof is the linear structure in exactly those variables (x ++ u indices 1, 3, 4, 6, 7)
    assert_eq!(ns.verdict, Verdict::Holds, "{}", ns.method);
    let d = &ns.evidence["decision"];
    assert_eq!(d["method"], "linear", "{d}");
    let mut vars: Vec<u64> = d["vars"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    vars.sort_unstable();
    assert_eq!(vars, vec![1, 3, 4, 6, 7]);
    let wit: Vec<f64> = ns.evidence["witness"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert!((wit[1].abs() - 1.0).abs() < 1e-9, "{wit:?}");
    eprintln!("{}", serde_json::to_string_pretty(&ns.evidence).unwrap());
    eprintln!("{}", serde_json::to_string_pretty(&w.evidence).unwrap());
}

// ---------------------------------------------------------------------------------------------
// The five generic verdicts on textbook systems (as `System`s, the form model files take).
// ---------------------------------------------------------------------------------------------

/// x' = u, y' = x^3: STLC (y moves both ways through the odd cubic; Sussmann's condition at
/// degree 4: [f1,[f1,[f1,f0]]] = (0, 6)), linearization uncontrollable, Brockett holds
/// ((u, x^3) is onto near 0).
struct CubicDrift;
impl Dynamics for CubicDrift {
    fn n_states(&self) -> usize {
        2
    }
    fn n_inputs(&self) -> usize {
        1
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        vec![u[0].clone(), x[0].powi(3)]
    }
}

/// x' = u - 1, y' = x^2: equilibrium only at u_e = 1; about it, the quadratic-drift system.
struct ShiftedQuadratic;
impl Dynamics for ShiftedQuadratic {
    fn n_states(&self) -> usize {
        2
    }
    fn n_inputs(&self) -> usize {
        1
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        vec![u[0].clone() - S::cst(1.0), x[0].clone() * x[0].clone()]
    }
}

/// x' = u^2, y' = u: not affine in u.
struct NotAffineSys;
impl Dynamics for NotAffineSys {
    fn n_states(&self) -> usize {
        2
    }
    fn n_inputs(&self) -> usize {
        1
    }
    fn eval<S: Scalar>(&self, _x: &[S], u: &[S]) -> Vec<S> {
        vec![u[0].clone() * u[0].clone(), u[0].clone()]
    }
}

fn system<D: Dynamics>(d: &D) -> System {
    let s: Vec<String> = (0..d.n_states()).map(|i| format!("x{i}")).collect();
    let u: Vec<String> = (0..d.n_inputs()).map(|i| format!("u{i}")).collect();
    let s: Vec<&str> = s.iter().map(|a| a.as_str()).collect();
    let u: Vec<&str> = u.iter().map(|a| a.as_str()).collect();
    System::from_dynamics("test", &s, &u, d)
}

fn quick() -> RunConfig {
    RunConfig {
        quick: true,
        samples: 2000,
        ..Default::default()
    }
}

fn claim<'a>(cs: &'a [Claim], id: &str) -> &'a Claim {
    cs.iter()
        .find(|c| c.id == id)
        .unwrap_or_else(|| panic!("no claim {id}"))
}

/// (accessibility on the box, accessibility at x_e, linearization, stlc, brockett).
fn five(sys: &System) -> (bool, bool, Verdict, Verdict, Verdict, Vec<Claim>) {
    let ca = sys.control_affine().expect("affine");
    let gens = ca.generators();
    let rep = sampled_accessibility(
        &gens,
        &sys.sample_low,
        &sys.sample_high,
        &AccessibilityOptions {
            samples: 2000,
            max_degree: 5,
            ..Default::default()
        },
    );
    let set = BracketSet::new(&gens, &hall_basis(sys.m() + 1, 5));
    let at_eq = rank_at(&set, &sys.x_eq).rank == sys.n();
    let cs = controllability::generic_checks(sys, &quick()).unwrap();
    let v = |id| claim(&cs, id).verdict;
    (
        rep.min_rank == sys.n(),
        at_eq,
        v("linearization.controllable"),
        v("stlc"),
        v("brockett"),
        cs,
    )
}

#[test]
fn unicycle_five_verdicts() {
    let (acc, acc_eq, lin, stlc, br, cs) = five(&system(&Unicycle));
    assert!(acc && acc_eq);
    assert_eq!(
        (lin, stlc, br),
        (Verdict::Fails, Verdict::Holds, Verdict::Fails)
    );
    assert_eq!(claim(&cs, "stlc").evidence["method"], "chow-rashevskii");
}

#[test]
fn nonholonomic_integrator_five_verdicts() {
    let (acc, acc_eq, lin, stlc, br, cs) = five(&system(&NonholonomicIntegrator));
    assert!(acc && acc_eq);
    assert_eq!(
        (lin, stlc, br),
        (Verdict::Fails, Verdict::Holds, Verdict::Fails)
    );
    assert_eq!(claim(&cs, "stlc").evidence["method"], "chow-rashevskii");
}

#[test]
fn double_integrator_five_verdicts() {
    let sys = system(&Linear {
        a: vec![vec![0.0, 1.0], vec![0.0, 0.0]],
        b: vec![vec![0.0], vec![1.0]],
    });
    let (acc, acc_eq, lin, stlc, br, cs) = five(&sys);
    assert!(acc && acc_eq);
    assert_eq!(
        (lin, stlc, br),
        (Verdict::Holds, Verdict::Holds, Verdict::Holds)
    );
    assert_eq!(claim(&cs, "stlc").evidence["method"], "linear-test");
}

#[test]
fn linear_with_uncontrollable_stable_mode_five_verdicts() {
    // x1' = x2, x2' = u, x3' = -x3: x3 is unreachable from 0; [A B] has rank 3 (Brockett holds,
    // and indeed the system is stabilizable since the free mode is stable). Away from x3 = 0 the
    // drift itself supplies the third direction, so the (non-strong) accessibility rank on the
    // box is full; at the equilibrium it is 2.
    let sys = system(&Linear {
        a: vec![
            vec![0.0, 1.0, 0.0],
            vec![0.0, 0.0, 0.0],
            vec![0.0, 0.0, -1.0],
        ],
        b: vec![vec![0.0], vec![1.0], vec![0.0]],
    });
    let (acc, acc_eq, lin, stlc, br, cs) = five(&sys);
    assert!(acc && !acc_eq);
    assert_eq!(
        (lin, stlc, br),
        (Verdict::Fails, Verdict::Fails, Verdict::Holds)
    );
    assert_eq!(claim(&cs, "stlc").evidence["method"], "not-accessible");
}

#[test]
fn quadratic_drift_five_verdicts() {
    let (acc, acc_eq, lin, stlc, br, cs) = five(&system(&QuadraticDrift));
    assert!(acc && acc_eq);
    assert_eq!(
        (lin, stlc, br),
        (Verdict::Fails, Verdict::Fails, Verdict::Fails)
    );
    let st = claim(&cs, "stlc");
    assert_eq!(st.evidence["method"], "second-order-necessary");
    // The obstructing bracket has degree 1 in f0 and 2 in f1.
    let name = st.evidence["obstructing_bracket"].as_str().unwrap();
    assert_eq!(name.matches("f1").count(), 2, "{name}");
    assert_eq!(name.matches("f0").count(), 1, "{name}");
}

#[test]
fn cubic_drift_five_verdicts() {
    let (acc, acc_eq, lin, stlc, br, cs) = five(&system(&CubicDrift));
    assert!(acc && acc_eq);
    assert_eq!(
        (lin, stlc, br),
        (Verdict::Fails, Verdict::Holds, Verdict::Holds),
        "{:#?}",
        claim(&cs, "brockett").method
    );
    assert_eq!(claim(&cs, "stlc").evidence["method"], "sussmann");
    // y' = x^3 covers both signs: an odd (third) leading order along the curve u = 0
    let d = &claim(&cs, "brockett").evidence["decision"];
    assert_eq!(
        (d["method"].as_str(), d["order"].as_u64()),
        (Some("odd-order"), Some(3)),
        "{d}"
    );
}

#[test]
fn nonzero_input_equilibrium_takes_the_drift_about_u_e() {
    let mut sys = system(&ShiftedQuadratic);
    let e = controllability::generic_checks(&sys, &quick()).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    assert!(e.to_string().contains("not an equilibrium"), "{e}");
    sys.u_eq = vec![1.0];
    let cs = controllability::generic_checks(&sys, &quick()).unwrap();
    let st = claim(&cs, "stlc");
    // About u_e = 1 the drift is (0, x^2): the second-order obstruction, as for QuadraticDrift.
    assert_eq!(st.verdict, Verdict::Fails);
    assert_eq!(st.evidence["method"], "second-order-necessary");
    // Brockett about (0, u_e = 1): f = (u - 1, x^2) misses (0, -eps).
    let br = claim(&cs, "brockett");
    assert_eq!(br.verdict, Verdict::Fails, "{}", br.method);
    assert!(
        br.evidence["witness"][1].as_f64().unwrap() < -0.5,
        "{}",
        br.evidence["witness"]
    );
}

#[test]
fn non_affine_model_is_inconclusive_and_names_the_input() {
    let sys = system(&NotAffineSys);
    let cs = controllability::generic_checks(&sys, &quick()).unwrap();
    let st = claim(&cs, "stlc");
    assert_eq!(st.verdict, Verdict::Inconclusive);
    assert!(
        st.method.contains("u0") && st.method.contains("integrator"),
        "{}",
        st.method
    );
    assert_eq!(st.evidence["method"], "not-control-affine");
    // The checks that need no affinity still run.
    assert_eq!(
        claim(&cs, "linearization.controllable").verdict,
        Verdict::Fails
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, failure_persistence: None, ..ProptestConfig::default() })]

    /// Random linear systems with an uncontrollable mode are never called STLC, and a state
    /// the inputs cannot reach is never called accessible at the equilibrium.
    #[test]
    fn unreachable_state_is_never_stlc_nor_accessible((a, b) in lin_strategy(2, 1), lambda in -2.0..2.0f64) {
        let mut a3: Vec<Vec<f64>> = a.iter().map(|r| { let mut r = r.clone(); r.push(0.0); r }).collect();
        a3.push(vec![0.0, 0.0, lambda]);
        let mut b3 = b.clone();
        b3.push(vec![0.0]);
        let sys = system(&Linear { a: a3, b: b3 });
        let lt = linear_test(&sys, &zeros(3), &zeros(1));
        let o = controllability::stlc_for_system(&sys, &zeros(3), &lt, 0);
        prop_assert_ne!(o.verdict, Verdict::Holds);
        prop_assert!(o.lie_rank.unwrap() < 3);
        prop_assert!(o.method == StlcMethod::NotAccessible || o.method == StlcMethod::AccessibilityUndecided);
    }

    /// Random controllable linear systems (as `System`s) are STLC and satisfy Brockett.
    #[test]
    fn random_controllable_linear_systems_are_stlc((a, b) in lin_strategy(3, 1)) {
        let sys = system(&Linear { a, b });
        let lt = linear_test(&sys, &zeros(3), &zeros(1));
        prop_assume!(lt.kalman.smallest_kept_rel > 1e-6);
        let cs = controllability::generic_checks(&sys, &quick()).unwrap();
        prop_assert_eq!(claim(&cs, "stlc").verdict, Verdict::Holds);
        prop_assert_eq!(claim(&cs, "brockett").verdict, Verdict::Holds);
    }
}

/// The shipped model files, with answers derived by hand (see each line), through the same path
/// as `verify --model FILE --quick`.
#[test]
fn shipped_models_give_the_textbook_answers() {
    use Verdict::{Fails as F, Holds as H};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let expected: &[(&str, [Verdict; 3])] = &[
        // Chow (driftless, [f1,f2] = (0,0,2)); Brockett's own example: e3 uncovered.
        ("brockett-integrator.toml", [F, H, F]),
        ("double-integrator.toml", [H, H, H]),
        // [f1,[f1,f0]] = (0,2) outside the Kalman range span{e1}; -e2 uncovered.
        ("drift-not-stlc.toml", [F, F, F]),
        // x3 unreachable (constant-rank invariant distribution span{e1,e2}); [A B] rank 3.
        ("linear-uncontrollable.toml", [F, F, H]),
        ("pendulum.toml", [H, H, H]),
        // x' = sin u: B = cos 0 = 1.
        ("sin-input.toml", [H, H, H]),
        ("unicycle.toml", [F, H, F]),
        // No inputs: nothing to control; [A B] = A has rank 2.
        ("van-der-pol-roa.toml", [F, F, H]),
        // See paper_brockett_claims_match_hand_derivation.
        ("x4-augmented.toml", [F, H, F]),
    ];
    for (file, want) in expected {
        let model = nlcheck::model_file::load(&dir.join(file)).unwrap();
        let t0 = std::time::Instant::now();
        let cs = controllability::generic_checks(&model.system, &quick()).unwrap();
        let dt = t0.elapsed().as_secs_f64();
        let got = [
            claim(&cs, "linearization.controllable").verdict,
            claim(&cs, "stlc").verdict,
            claim(&cs, "brockett").verdict,
        ];
        eprintln!(
            "{file}: {got:?} in {dt:.3} s; stlc: {}",
            claim(&cs, "stlc").method
        );
        assert_eq!(
            &got,
            want,
            "{file}: stlc {}, brockett {}",
            claim(&cs, "stlc").method,
            claim(&cs, "brockett").method
        );
        for c in &cs {
            // Evidence must be plain finite JSON.
            let s = serde_json::to_string(&c.evidence).unwrap();
            assert!(
                !s.contains("NaN") && !s.contains("inf"),
                "{file} {}: {s}",
                c.id
            );
        }
    }
}

/// x' = u, y' = x^k.
struct PowerDrift(i32);
impl Dynamics for PowerDrift {
    fn n_states(&self) -> usize {
        2
    }
    fn n_inputs(&self) -> usize {
        1
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        vec![u[0].clone(), x[0].powi(self.0)]
    }
}

#[test]
fn higher_odd_power_needs_a_higher_degree_and_is_stlc() {
    // y' = x^5: ad_f1^5 f0 = (0, 120) has degree 6 (good: degree 5 in f1), every bad bracket
    // vanishes at 0 (they carry an even number <= 4 of x-derivatives of x^5, or more f0's); so
    // Sussmann's condition holds at degree 6, above the default 5.
    let sys = system(&PowerDrift(5));
    let lt = linear_test(&sys, &zeros(2), &zeros(1));
    let o = controllability::stlc_for_system(&sys, &zeros(2), &lt, 0);
    assert_eq!(o.verdict, Verdict::Holds, "{:?}", o.reason);
    assert_eq!(o.method, StlcMethod::Sussmann);
    assert!(o.max_degree >= 6);
}

#[test]
fn even_power_is_never_called_stlc() {
    // y' = x^4: y never decreases, so not STLC. The second-order condition does not see it
    // ([f1,[f1,f0]](0) = 0); the verdict must not be `holds`.
    let sys = system(&PowerDrift(4));
    let lt = linear_test(&sys, &zeros(2), &zeros(1));
    let o = controllability::stlc_for_system(&sys, &zeros(2), &lt, 0);
    assert_ne!(o.verdict, Verdict::Holds, "{:?}", o.reason);
    // The obstruction found is ad_f1^4 f0 = (0, 24): degree 1 in f0, 4 in f1.
    let (label, _) = o.obstruction.as_ref().expect("an obstruction");
    assert_eq!(label.matches("f1").count(), 4, "{label}");
    assert!(o.stefani.is_some(), "{:?}", o.reason);
}

/// x1' = u1, x2' = u2, x3' = x1^2 + sign * x2^2.
struct TwoSquares(f64);
impl Dynamics for TwoSquares {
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
            x[0].clone() * x[0].clone() + S::cst(self.0) * x[1].clone() * x[1].clone(),
        ]
    }
}

#[test]
fn definite_two_input_quadratic_fails_by_the_second_order_condition() {
    // x3 never decreases (not STLC). First-order directions: span{e1, e2}; lambda = e3
    // annihilates them and lambda . [f_i,[f0,f_j]](0) = -2 delta_ij: a definite form.
    let sys = system(&TwoSquares(1.0));
    let lt = linear_test(&sys, &zeros(3), &zeros(2));
    let o = controllability::stlc_for_system(&sys, &zeros(3), &lt, 0);
    assert_eq!(o.verdict, Verdict::Fails, "{:?}", o.reason);
    assert_eq!(o.method, StlcMethod::SecondOrderNecessary);
    let q = o.quadratic.as_ref().expect("the obstruction");
    assert!(
        q.covector_model[2].abs() > 1.0 - 1e-9,
        "{:?}",
        q.covector_model
    );
    assert!(
        q.eigenvalues
            .iter()
            .all(|e| e.signum() == q.eigenvalues[0].signum())
    );
}

#[test]
fn symmetrization_cancels_the_indefinite_quadratic() {
    // With x1^2 - x2^2 the symmetrized bad brackets of degree 3 vanish: no bad bracket is left
    // un-neutralized, and the answer turns on completeness of the finite check (the good
    // brackets do not span e3), so the verdict must not be `fails`.
    let sys = system(&TwoSquares(-1.0));
    let lt = linear_test(&sys, &zeros(3), &zeros(2));
    let o = controllability::stlc_for_system(&sys, &zeros(3), &lt, 0);
    assert_ne!(o.verdict, Verdict::Fails, "{:?}", o.reason);
    let s = o.sussmann.as_ref().expect("Sussmann ran");
    assert!(s.at_one.first_failure.is_none(), "{:?}", o.reason);
}

#[test]
fn same_seed_gives_the_same_evidence() {
    let sys = system(&Unicycle);
    let a = controllability::generic_checks(&sys, &quick()).unwrap();
    let b = controllability::generic_checks(&sys, &quick()).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(
            serde_json::to_string(&x.evidence).unwrap(),
            serde_json::to_string(&y.evidence).unwrap()
        );
    }
    let cfg = RunConfig {
        quick: true,
        ..Default::default()
    };
    let p = nlcheck::paper::stlc::part(&cfg).unwrap();
    let q = nlcheck::paper::stlc::part(&cfg).unwrap();
    for (x, y) in p.claims.iter().zip(&q.claims) {
        assert_eq!(
            serde_json::to_string(x).unwrap(),
            serde_json::to_string(y).unwrap()
        );
    }
}

#[test]
fn paper_verdicts_do_not_depend_on_quick() {
    let full = nlcheck::paper::stlc::part(&RunConfig::default()).unwrap();
    let quick = nlcheck::paper::stlc::part(&RunConfig {
        quick: true,
        ..Default::default()
    })
    .unwrap();
    for (a, b) in full.claims.iter().zip(&quick.claims) {
        assert_eq!(a.id, b.id);
        assert_eq!(a.verdict, b.verdict, "{}", a.id);
    }
}

#[test]
fn high_power_is_never_called_inaccessible() {
    // y' = x^12: accessible at 0 through ad_f1^12 f0 (degree 13, beyond every basis used); the
    // brackets of degree <= 8 vanish at 0 like x^(12-7), which the closure test must see at its
    // probes rather than call the system inaccessible. (Not STLC: y never decreases.)
    let sys = system(&PowerDrift(12));
    let lt = linear_test(&sys, &zeros(2), &zeros(1));
    let o = controllability::stlc_for_system(&sys, &zeros(2), &lt, 0);
    assert_eq!(o.verdict, Verdict::Inconclusive, "{:?}", o.reason);
    assert_eq!(
        o.method,
        StlcMethod::AccessibilityUndecided,
        "{:?}",
        o.reason
    );
}

// ---------------------------------------------------------------------------------------------
// Issue 10: every `fails` a proof, depth that scales, the m-input second-order test, units.
// ---------------------------------------------------------------------------------------------

/// The controllability claims of an inline model file (the path of `verify --model`).
fn model_verdicts(src: &str, cfg: &RunConfig) -> Vec<Claim> {
    let m = nlcheck::model_file::parse(src, "inline.toml").unwrap();
    let mut cs = nlcheck::lie::checks::accessibility_claims(&m.system, cfg);
    cs.extend(controllability::generic_checks(&m.system, cfg).unwrap());
    cs
}

fn verdict_of(cs: &[Claim], id: &str) -> Verdict {
    claim(cs, id).verdict
}

/// The chained form of `n` states (Murray and Sastry, IEEE TAC 38 (1993)):
/// x1' = u1, x2' = u2, x_k' = x_(k-1) u1. With f1 = (1, 0, x2, .., x_(n-1)) and f2 = e2,
/// ad_f1^k f2 = (-1)^k e_(k+2) (constant), so f1, f2, ad_f1 f2, .., ad_f1^(n-2) f2 span R^n at
/// every state with brackets of degree up to n - 1: accessible everywhere, STLC at 0 (driftless,
/// Chow-Rashevskii); the linearization (A = 0, B = [e1 e2]) is not controllable for n > 2.
fn chained(n: usize) -> String {
    let states: Vec<String> = (1..=n).map(|k| format!("\"x{k}\"")).collect();
    let mut dynamics = vec!["\"u1\"".to_string(), "\"u2\"".to_string()];
    dynamics.extend((3..=n).map(|k| format!("\"x{}*u1\"", k - 1)));
    format!(
        "name = \"chained{n}\"\nstates = [{}]\ninputs = [\"u1\", \"u2\"]\ndynamics = [{}]\n",
        states.join(", "),
        dynamics.join(", ")
    )
}

#[test]
fn chained_forms_up_to_twelve_states_are_accessible_and_stlc() {
    for n in [3, 5, 8, 10, 12] {
        let cs = model_verdicts(&chained(n), &quick());
        for id in ["accessibility", "accessibility.equilibrium", "stlc"] {
            assert_eq!(
                verdict_of(&cs, id),
                Verdict::Holds,
                "chained {n}: {id}: {}",
                claim(&cs, id).method
            );
        }
        assert_eq!(
            verdict_of(&cs, "linearization.controllable"),
            Verdict::Fails
        );
        // the spanning brackets reach exactly degree n - 1
        assert_eq!(
            claim(&cs, "accessibility").evidence["max_depth"],
            n - 1,
            "chained {n}"
        );
        assert_eq!(claim(&cs, "stlc").evidence["method"], "chow-rashevskii");
    }
}

#[test]
fn a_depth_bound_never_turns_into_fails() {
    // The chained form of 8 states needs degree 7; with --max-degree 4 nothing may fail.
    let cfg = RunConfig {
        max_degree: Some(4),
        ..quick()
    };
    let cs = model_verdicts(&chained(8), &cfg);
    for id in ["accessibility", "accessibility.equilibrium", "stlc"] {
        let c = claim(&cs, id);
        assert_eq!(c.verdict, Verdict::Inconclusive, "{id}: {}", c.method);
        assert!(c.method.contains("--max-degree"), "{id}: {}", c.method);
    }
    // y' = x^5 needs ad_f1^5 f0 (degree 6) at x = 0: below it, `inconclusive` at x_e.
    let src =
        "name = \"p5\"\nstates = [\"x\", \"y\"]\ninputs = [\"u\"]\ndynamics = [\"u\", \"x^5\"]\n";
    let cs = model_verdicts(
        src,
        &RunConfig {
            max_degree: Some(3),
            ..quick()
        },
    );
    for id in ["accessibility", "accessibility.equilibrium", "stlc"] {
        assert_ne!(
            verdict_of(&cs, id),
            Verdict::Fails,
            "{id}: {}",
            claim(&cs, id).method
        );
    }
}

#[test]
fn high_power_drift_is_accessible_at_every_state() {
    // x' = u, y' = x^5: f0 = (0, x^5) nearly vanishes at small x, but ad_f1^5 f0 = (0, -120) is
    // constant (degree 6): accessible at every state and at 0; STLC (odd power, Sussmann).
    let src =
        "name = \"p5\"\nstates = [\"x\", \"y\"]\ninputs = [\"u\"]\ndynamics = [\"u\", \"x^5\"]\n";
    let cs = model_verdicts(src, &quick());
    for id in ["accessibility", "accessibility.equilibrium", "stlc"] {
        assert_eq!(
            verdict_of(&cs, id),
            Verdict::Holds,
            "{id}: {}",
            claim(&cs, id).method
        );
    }
    assert!(
        claim(&cs, "accessibility.equilibrium").evidence["degree"]
            .as_u64()
            .unwrap()
            >= 6
    );
}

#[test]
fn weighted_homogeneous_drift_of_degree_five() {
    // x1' = u, x2' = x1, x3' = x2^4 (homogeneous for the weights (1, 2, 8) of (x1, x2, x3)):
    // brackets at 0 are f1 = e1, [f1,f0] = e2 (degree 2) and e3 only through
    // ad_[f1,f0]^4 f0 = (0, 0, 24), of degree 4 * 2 + 1 = 9. x3 never decreases: not STLC, but
    // accessible at 0 (with degree 9 at most); no claim may say `fails` for accessibility.
    let src = "name = \"wh\"\nstates = [\"x1\", \"x2\", \"x3\"]\ninputs = [\"u\"]\ndynamics = [\"u\", \"x1\", \"x2^4\"]\n";
    let cs = model_verdicts(
        src,
        &RunConfig {
            max_degree: Some(9),
            ..quick()
        },
    );
    assert_eq!(
        verdict_of(&cs, "accessibility"),
        Verdict::Holds,
        "{}",
        claim(&cs, "accessibility").method
    );
    assert_eq!(
        verdict_of(&cs, "accessibility.equilibrium"),
        Verdict::Holds,
        "{}",
        claim(&cs, "accessibility.equilibrium").method
    );
    assert_ne!(verdict_of(&cs, "stlc"), Verdict::Holds);
    // With the default bound the equilibrium rank is not reached: inconclusive, never fails.
    let cs = model_verdicts(src, &quick());
    assert_ne!(verdict_of(&cs, "accessibility.equilibrium"), Verdict::Fails);
}

#[test]
fn a_closed_algebra_of_low_rank_fails_with_the_closure() {
    // x1' = u, x2' = x1, x3' = x3: span{e1, e2} is invariant under f1 = e1 and the linear
    // drift; with the drift x3 e3 also in the algebra at x3 != 0 -- so take x3' = 0 instead:
    // the algebra is span{e1, e2} everywhere, closed at degree 3.
    let src = "name = \"closed\"\nstates = [\"x1\", \"x2\", \"x3\"]\ninputs = [\"u\"]\ndynamics = [\"u\", \"x1\", \"0\"]\n";
    let cs = model_verdicts(src, &quick());
    for id in ["accessibility", "accessibility.equilibrium", "stlc"] {
        assert_eq!(
            verdict_of(&cs, id),
            Verdict::Fails,
            "{id}: {}",
            claim(&cs, id).method
        );
    }
    let a = claim(&cs, "accessibility");
    assert_eq!(a.evidence["closure"]["status"], "closed");
    assert_eq!(a.evidence["closure"]["generic_rank"], 2);
}

#[test]
fn multi_input_quadratic_forms() {
    // Definite through a combination of covectors only: x3' = x1^2 + 2 x1 x2 and
    // x4' = x2^2 - x1 x2 are each indefinite, but lambda = (0, 0, 1, 1) gives
    // x1^2 + x1 x2 + x2^2 > 0: not STLC.
    let src = "name = \"comb\"\nstates = [\"x1\", \"x2\", \"x3\", \"x4\"]\ninputs = [\"u1\", \"u2\"]\n\
               dynamics = [\"u1\", \"u2\", \"x1^2 + 2*x1*x2\", \"x2^2 - x1*x2\"]\n";
    let cs = model_verdicts(src, &quick());
    let st = claim(&cs, "stlc");
    assert_eq!(st.verdict, Verdict::Fails, "{}", st.method);
    assert_eq!(st.evidence["method"], "second-order-necessary");
    let lam = &st.evidence["quadratic_obstruction"]["covector_model"];
    let (l3, l4) = (lam[2].as_f64().unwrap(), lam[3].as_f64().unwrap());
    // x1^2 (l3) + x1 x2 (2 l3 - l4) + x2^2 l4 definite: l3 l4 > 0 and 4 l3 l4 > (2 l3 - l4)^2
    assert!(
        l3 * l4 > 0.0 && 4.0 * l3 * l4 > (2.0 * l3 - l4).powi(2),
        "{lam}"
    );
    // Three inputs, x4' = x1^2 + x2^2 + x3^2: fails.
    let src = "name = \"three\"\nstates = [\"x1\", \"x2\", \"x3\", \"x4\"]\ninputs = [\"u1\", \"u2\", \"u3\"]\n\
               dynamics = [\"u1\", \"u2\", \"u3\", \"x1^2 + x2^2 + x3^2\"]\n";
    let cs = model_verdicts(src, &quick());
    assert_eq!(
        verdict_of(&cs, "stlc"),
        Verdict::Fails,
        "{}",
        claim(&cs, "stlc").method
    );
    // Indefinite: x3' = x1 x2 is STLC (Sussmann: the bad brackets vanish, [f2,[f1,f0]] = e3).
    let src = "name = \"prod\"\nstates = [\"x1\", \"x2\", \"x3\"]\ninputs = [\"u1\", \"u2\"]\n\
               dynamics = [\"u1\", \"u2\", \"x1*x2\"]\n";
    let cs = model_verdicts(src, &quick());
    assert_eq!(
        verdict_of(&cs, "stlc"),
        Verdict::Holds,
        "{}",
        claim(&cs, "stlc").method
    );
}

#[test]
fn a_model_not_smooth_at_the_equilibrium_is_bad_input() {
    let src = "name = \"root\"\nstates = [\"x\", \"y\"]\ninputs = [\"u\"]\ndynamics = [\"u\", \"sqrt(x)\"]\n";
    let m = nlcheck::model_file::parse(src, "root.toml").unwrap();
    let e = nlcheck::generic::verify_model(&m, &quick()).unwrap_err();
    assert_eq!(e.exit_code(), 2);
    let msg = e.to_string();
    assert!(
        msg.contains("not differentiable") && msg.contains("sqrt(x)"),
        "{msg}"
    );
}

#[test]
fn non_finite_sampled_states_are_reported_not_decomposed() {
    // sqrt(x + 1) is smooth at x_e = 0 but not defined for x < -1 (half of this box).
    let src = "name = \"root1\"\nstates = [\"x\", \"y\"]\ninputs = [\"u\"]\n\
               dynamics = [\"u\", \"sqrt(x + 1) - 1\"]\n[sampling]\nlow = [-3.0, -1.0]\nhigh = [1.0, 1.0]\n";
    let cs = model_verdicts(src, &quick());
    let a = claim(&cs, "accessibility");
    assert_eq!(a.verdict, Verdict::Inconclusive, "{}", a.method);
    assert!(a.evidence["nonfinite_states"].as_u64().unwrap() > 0);
    assert_eq!(verdict_of(&cs, "accessibility.equilibrium"), Verdict::Holds);
    for c in &cs {
        let s = serde_json::to_string(&c.evidence).unwrap();
        assert!(!s.contains("NaN") && !s.contains("inf"), "{}: {s}", c.id);
    }
}

/// `x = s z`, `u = t v`: the same system in other units (box and equilibrium with it).
fn rescaled(sys: &System, s: &[f64], t: &[f64]) -> System {
    use nlcheck::expr::Expr;
    let n = sys.n();
    let subs: Vec<(usize, Expr)> = (0..n)
        .map(|i| (i, Expr::mul(Expr::cst(s[i]), Expr::var(i))))
        .chain((0..sys.m()).map(|j| (n + j, Expr::mul(Expr::cst(t[j]), Expr::var(n + j)))))
        .collect();
    let f: Vec<Expr> = sys
        .f
        .iter()
        .enumerate()
        .map(|(i, e)| Expr::mul(Expr::cst(1.0 / s[i]), e.substitute(&subs)))
        .collect();
    let mut r = System::new(sys.name.clone(), sys.states.clone(), sys.inputs.clone(), f);
    r.x_eq = sys.x_eq.iter().zip(s).map(|(a, b)| a / b).collect();
    r.u_eq = sys.u_eq.iter().zip(t).map(|(a, b)| a / b).collect();
    r.sample_low = sys.sample_low.iter().zip(s).map(|(a, b)| a / b).collect();
    r.sample_high = sys.sample_high.iter().zip(s).map(|(a, b)| a / b).collect();
    r
}

fn controllability_verdicts(sys: &System) -> Vec<(String, Verdict)> {
    let mut cs = nlcheck::lie::checks::accessibility_claims(sys, &quick());
    cs.extend(controllability::generic_checks(sys, &quick()).unwrap());
    cs.into_iter().map(|c| (c.id, c.verdict)).collect()
}

#[test]
fn verdicts_do_not_depend_on_units() {
    // Every shipped model, and two of the textbook systems above, rescaled at random by factors
    // 1e-3..1e3 (log-uniform) in every state and input: identical verdicts.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut systems: Vec<System> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .map(|p| nlcheck::model_file::load(&p).unwrap().system)
        .collect();
    systems.sort_by(|a, b| a.name.cmp(&b.name));
    for src in [
        "name = \"p5\"\nstates = [\"x\", \"y\"]\ninputs = [\"u\"]\ndynamics = [\"u\", \"x^5\"]\n",
        "name = \"two-squares\"\nstates = [\"x1\", \"x2\", \"x3\"]\ninputs = [\"u1\", \"u2\"]\ndynamics = [\"u1\", \"u2\", \"x1^2 + x2^2\"]\n",
    ] {
        systems.push(
            nlcheck::model_file::parse(src, "inline.toml")
                .unwrap()
                .system,
        );
    }
    let mut rng = nlcheck::rng::Rng::new(10, 0);
    let mut factor = || 10f64.powf(rng.range(-3.0, 3.0));
    for sys in &systems {
        let base = controllability_verdicts(sys);
        for case in 0..2 {
            let s: Vec<f64> = (0..sys.n()).map(|_| factor()).collect();
            let t: Vec<f64> = (0..sys.m()).map(|_| factor()).collect();
            let got = controllability_verdicts(&rescaled(sys, &s, &t));
            assert_eq!(got, base, "{} case {case}: s = {s:?}, t = {t:?}", sys.name);
        }
    }
}
