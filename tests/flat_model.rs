//! Flat outputs, references and tracking from model files (`[flat]`, `[reference]`,
//! `[tracking]`): systems whose flat maps were derived by hand, each with a correct and a
//! deliberately wrong parametrization; references with known singular times; tracking laws with
//! Hurwitz and non-Hurwitz error dynamics; misuse errors.

use nlcheck::config::RunConfig;
use nlcheck::generic::verify_model;
use nlcheck::model_file::parse;
use nlcheck::results::{RunResults, Verdict};
use serde_json::Value;

fn cfg() -> RunConfig {
    RunConfig {
        quick: true,
        samples: 200,
        ..RunConfig::default()
    }
}

fn run(src: &str) -> RunResults {
    let model = parse(src, "test.toml").expect("valid model");
    verify_model(&model, &cfg()).expect("run")
}

fn claim<'a>(r: &'a RunResults, id: &str) -> &'a nlcheck::results::Claim {
    r.claims
        .iter()
        .find(|c| c.id == id)
        .unwrap_or_else(|| panic!("no claim {id}"))
}

fn singular_times(r: &RunResults) -> Vec<(f64, u64)> {
    let a = r
        .analyses
        .iter()
        .find(|a| a.id == "reference")
        .expect("reference analysis");
    a.evidence["singular_times"]
        .as_array()
        .expect("array")
        .iter()
        .map(|s| {
            (
                s["t"].as_f64().unwrap(),
                s["multiplicity"].as_u64().unwrap(),
            )
        })
        .collect()
}

const UNICYCLE: &str = r#"
name = "unicycle"
states = ["x", "y", "theta"]
inputs = ["v", "omega"]
time = "t"
dynamics = ["v*cos(theta)", "v*sin(theta)", "omega"]
[sampling]
low = [-1.0, -1.0, -3.0]
high = [1.0, 1.0, 3.0]
[flat]
names = ["X", "Y"]
outputs = ["x", "y"]
states = ["X", "Y", "atan2(Y_d1, X_d1)"]
inputs = ["sqrt(X_d1^2 + Y_d1^2)", "OMEGA"]
"#;

/// omega = theta' = (X' Y'' - Y' X'') / (X'^2 + Y'^2), by hand.
const OMEGA: &str = "(X_d1*Y_d2 - Y_d1*X_d2)/(X_d1^2 + Y_d1^2)";

#[test]
fn unicycle_inversion_and_parametrization() {
    let r = run(&UNICYCLE.replace("OMEGA", OMEGA));
    let inv = claim(&r, "flat.inversion");
    assert_eq!(inv.verdict, Verdict::Holds, "{}", inv.method);
    assert_eq!(inv.evidence["order"], 2);
    assert_eq!(inv.evidence["singular_fraction"].as_f64(), Some(0.0));
    let par = claim(&r, "flat.parametrization");
    assert_eq!(par.verdict, Verdict::Holds, "{:?}", par.evidence);
    assert!(par.evidence["max_residual"].as_f64().unwrap() < 1e-10);
    assert!(par.evidence["prolonged_max_residual"].as_f64().unwrap() < 1e-9);
}

#[test]
fn unicycle_wrong_parametrization_fails_with_computed_correction() {
    // Sign error in omega.
    let wrong = "(Y_d1*X_d2 - X_d1*Y_d2)/(X_d1^2 + Y_d1^2)";
    let r = run(&UNICYCLE.replace("OMEGA", wrong));
    let par = claim(&r, "flat.parametrization");
    assert_eq!(par.verdict, Verdict::Fails);
    assert_eq!(par.evidence["worst_state"], "theta");
    assert!(par.evidence["max_residual"].as_f64().unwrap() > 0.1);
    // The model's value at the worst jet is the hand-derived omega, not the claimed one.
    let jet: Vec<f64> = serde_json::from_value(par.evidence["worst_jet"].clone()).unwrap();
    let model: Vec<f64> = serde_json::from_value(par.evidence["model_at_worst"].clone()).unwrap();
    let (x1, y1, x2, y2) = (jet[2], jet[3], jet[4], jet[5]);
    let omega = (x1 * y2 - y1 * x2) / (x1 * x1 + y1 * y1);
    assert!(
        (model[4] - omega).abs() < 1e-8 * (1.0 + omega.abs()),
        "{model:?} vs {omega}"
    );
    assert!(par.correction.as_deref().unwrap().contains("omega = "));
}

#[test]
fn reference_singular_at_both_ends() {
    let src = format!(
        "{}\n[reference]\noutputs = [\"3*t^2 - 2*t^3\", \"(3*t^2 - 2*t^3)/2\"]\nhorizon = [0.0, 1.0]\n",
        UNICYCLE.replace("OMEGA", OMEGA)
    );
    let r = run(&src);
    let st = singular_times(&r);
    // v = (sqrt 5 / 2) 6 t (1 - t): simple zeros at both ends, none inside. The prolonged
    // Jacobian is block triangular with blocks [[-v s, c], [v c, s]] for (theta, v) and
    // (omega, v'), so det = v^2: multiplicity 2 at each end.
    assert_eq!(st.len(), 2, "{st:?}");
    assert!(st[0].0.abs() < 1e-9 && st[0].1 == 2, "{st:?}");
    assert!((st[1].0 - 1.0).abs() < 1e-9 && st[1].1 == 2, "{st:?}");
    let a = r.analyses.iter().find(|a| a.id == "reference").unwrap();
    // X''(0) = 6, X''(1) = -6 (boundary derivatives).
    let b = &a.evidence["boundary"];
    assert!((b["start"][0][2].as_f64().unwrap() - 6.0).abs() < 1e-12);
    assert!((b["end"][0][2].as_f64().unwrap() + 6.0).abs() < 1e-12);
    // Open-loop replay stays on the reference (no feedback, 1 s).
    let replay = a.evidence["replay"]["max_residual"].as_f64().unwrap();
    assert!(replay < 1e-3, "{}", a.evidence);
    assert!(r.figures.iter().any(|f| f.name == "reference-outputs"));
}

#[test]
fn reference_double_root_inside() {
    // X = (t - 1/2)^3 + 0: v = X' = 3 (t - 1/2)^2, a double zero at t = 1/2 only.
    let src = format!(
        "{}\n[reference]\noutputs = [\"(t - 0.5)^3\", \"0\"]\nhorizon = [0.0, 1.0]\n",
        UNICYCLE.replace("OMEGA", OMEGA)
    );
    let r = run(&src);
    let st = singular_times(&r);
    assert_eq!(st.len(), 1, "{st:?}");
    assert!((st[0].0 - 0.5).abs() < 1e-4, "{st:?}");
    // det = v^2 = 9 (t - 1/2)^4.
    assert_eq!(st[0].1, 4, "{st:?}");
}

#[test]
fn two_close_singular_times_are_not_merged() {
    // X' = (t - 0.5)(t - 0.508): two simple zeros 0.008 apart, between one and two cells of the
    // quick grid (1/200): both reported.
    let src = format!(
        "{}\n[reference]\noutputs = [\"t^3/3 - 1.008*t^2/2 + 0.254*t\", \"0\"]\nhorizon = [0.0, 1.0]\n",
        UNICYCLE.replace("OMEGA", OMEGA)
    );
    let r = run(&src);
    let st = singular_times(&r);
    assert_eq!(st.len(), 2, "{st:?}");
    assert!((st[0].0 - 0.5).abs() < 1e-6 && st[0].1 == 2, "{st:?}");
    assert!((st[1].0 - 0.508).abs() < 1e-6 && st[1].1 == 2, "{st:?}");
}

#[test]
fn kinematic_car_model_file() {
    let model =
        nlcheck::model_file::load(std::path::Path::new("models/kinematic-car-flat.toml")).unwrap();
    let r = verify_model(&model, &cfg()).unwrap();
    let inv = claim(&r, "flat.inversion");
    // By hand: the map is regular wherever v != 0, and Newton started near a sample (in
    // proportion to sigma_min) returns to it; other exact preimages (phi + pi, theta + 2 pi)
    // are not round-trip failures.
    assert_eq!(inv.verdict, Verdict::Holds, "{}", inv.evidence);
    assert_eq!(inv.evidence["round_trip_failures"], 0, "{}", inv.evidence);
    assert_eq!(inv.evidence["order"], 2);
    assert_eq!(inv.evidence["singular_fraction"].as_f64(), Some(0.0));
    let par = claim(&r, "flat.parametrization");
    assert_eq!(par.verdict, Verdict::Holds, "{}", par.evidence);
    let st = singular_times(&r);
    assert_eq!(st.len(), 2, "{st:?}");
    assert!(st[0].0.abs() < 1e-9 && (st[1].0 - 1.0).abs() < 1e-9);
}

#[test]
fn kinematic_car_verdicts_do_not_depend_on_units() {
    // Positions in km instead of m: states, outputs, sampling box and reference rescaled.
    let src = std::fs::read_to_string("models/kinematic-car-flat.toml").unwrap();
    let scaled = src
        .replace("\"v*cos(theta)\"", "\"v*cos(theta)/1000\"")
        .replace("\"v*sin(theta)\"", "\"v*sin(theta)/1000\"")
        .replace("low  = [-1.0, -1.0,", "low  = [-1e-3, -1e-3,")
        .replace("high = [ 1.0,  1.0,", "high = [ 1e-3,  1e-3,")
        .replace(
            "\"sqrt(X_d1^2 + Y_d1^2)\"",
            "\"1000*sqrt(X_d1^2 + Y_d1^2)\"",
        )
        .replace(
            "\"atan(L*(X_d1*Y_d2 - Y_d1*X_d2)/(X_d1^2 + Y_d1^2)^1.5)\"",
            "\"atan(L*(X_d1*Y_d2 - Y_d1*X_d2)/(1000*(X_d1^2 + Y_d1^2)^1.5))\"",
        )
        .replace(
            "[\"3*t^2 - 2*t^3\", \"(3*t^2 - 2*t^3)/2\"]",
            "[\"(3*t^2 - 2*t^3)/1000\", \"(3*t^2 - 2*t^3)/2000\"]",
        );
    let a = run(&scaled);
    let b = verify_model(
        &nlcheck::model_file::load(std::path::Path::new("models/kinematic-car-flat.toml")).unwrap(),
        &cfg(),
    )
    .unwrap();
    for id in ["flat.inversion", "flat.parametrization"] {
        assert_eq!(claim(&a, id).verdict, claim(&b, id).verdict, "{id}");
    }
    let (sa, sb) = (singular_times(&a), singular_times(&b));
    assert_eq!(sa.len(), sb.len());
}

const PVTOL_WRONG_U1: &str =
    "sqrt(X_d2^2 + (Z_d2 + g)^2) + eps*((X_d2*Z_d3 - X_d3*(Z_d2 + g))/(X_d2^2 + (Z_d2 + g)^2))^2";

#[test]
fn pvtol_huygens_outputs() {
    let model = nlcheck::model_file::load(std::path::Path::new("models/pvtol-flat.toml")).unwrap();
    let r = verify_model(&model, &cfg()).unwrap();
    let inv = claim(&r, "flat.inversion");
    assert_eq!(inv.verdict, Verdict::Holds, "{}", inv.method);
    assert_eq!(inv.evidence["order"], 4);
    let par = claim(&r, "flat.parametrization");
    assert_eq!(par.verdict, Verdict::Holds, "{:?}", par.evidence);
    let a = r.analyses.iter().find(|a| a.id == "reference").unwrap();
    assert!(singular_times(&r).is_empty(), "{}", a.evidence);
}

#[test]
fn pvtol_wrong_thrust_fails() {
    let src = std::fs::read_to_string("models/pvtol-flat.toml").unwrap();
    assert!(src.contains(PVTOL_WRONG_U1));
    // Drop the centripetal term eps theta'^2 of the thrust.
    let wrong = src.replace(PVTOL_WRONG_U1, "sqrt(X_d2^2 + (Z_d2 + g)^2)");
    let r = run(&wrong);
    let par = claim(&r, "flat.parametrization");
    assert_eq!(par.verdict, Verdict::Fails);
    let w = par.evidence["worst_state"].as_str().unwrap();
    assert!(w == "xd" || w == "zd", "{w}");
}

#[test]
fn chain_tracking_hurwitz_converges() {
    let model = nlcheck::model_file::load(std::path::Path::new("models/chain-flat.toml")).unwrap();
    let r = verify_model(&model, &cfg()).unwrap();
    let inv = claim(&r, "flat.inversion");
    assert_eq!(inv.verdict, Verdict::Holds, "{}", inv.evidence);
    assert_eq!(inv.evidence["order"], 3);
    assert_eq!(claim(&r, "flat.parametrization").verdict, Verdict::Holds);
    assert!(singular_times(&r).is_empty());
    let a = r.analyses.iter().find(|a| a.id == "reference").unwrap();
    // Y'''(0) = 60 / T^3 with T = 5.
    assert!((a.evidence["boundary"]["start"][0][3].as_f64().unwrap() - 0.48).abs() < 1e-12);
    let t = claim(&r, "tracking.converges");
    assert_eq!(t.verdict, Verdict::Holds, "{:?}", t.evidence);
    // e1 decays at least like exp(-t) (slowest pole -1): after 5 s below 0.1 * e^-5 * (a few).
    let fe: Vec<Vec<f64>> = serde_json::from_value(t.evidence["final_errors"].clone()).unwrap();
    assert!(
        fe[0][0].abs() < 0.1 * 3.0 * (-5.0_f64).exp() * 10.0,
        "{fe:?}"
    );
    assert!(r.figures.iter().any(|f| f.name == "tracking-errors"));
}

#[test]
fn chain_tracking_non_hurwitz_fails() {
    let src = std::fs::read_to_string("models/chain-flat.toml").unwrap();
    // e''' + 9 e'' + 26 e' - 24 e = 0 has a positive real root (negative constant term).
    let bad = src.replace("- 24*(x1 - x1_r)", "+ 24*(x1 - x1_r)");
    assert_ne!(bad, src);
    let r = run(&bad);
    let t = claim(&r, "tracking.converges");
    assert_eq!(t.verdict, Verdict::Fails, "{:?}", t.evidence);
    assert!(t.correction.is_some());
}

#[test]
fn flat_outputs_that_are_not_flat() {
    // Unicycle with outputs (x, theta): theta' = omega, x' = v cos theta: flat too (v from x').
    // Outputs (theta, theta): dependent; the inversion fails.
    let src = UNICYCLE
        .replace(
            "outputs = [\"x\", \"y\"]",
            "outputs = [\"theta\", \"2*theta\"]",
        )
        .replace("OMEGA", OMEGA);
    let r = run(&src);
    assert_eq!(claim(&r, "flat.inversion").verdict, Verdict::Fails);
}

fn err(src: &str) -> String {
    parse(src, "m.toml").unwrap_err().to_string()
}

#[test]
fn misuse_is_reported_with_position() {
    let base = UNICYCLE.replace("OMEGA", OMEGA);
    let no_flat = "name = \"a\"\nstates = [\"x\"]\ninputs = [\"u\"]\ndynamics = [\"u\"]\n[reference]\noutputs = [\"0\"]\nhorizon = [0.0, 1.0]\n";
    assert!(err(no_flat).contains("needs a [flat]"), "{}", err(no_flat));
    let no_ref =
        format!("{base}\n[tracking]\nlaw = [\"0\", \"0\"]\ninitial_errors = [[0.0, 0.0, 0.0]]\n");
    assert!(
        err(&no_ref).contains("needs a [reference]"),
        "{}",
        err(&no_ref)
    );
    let count = base.replace("outputs = [\"x\", \"y\"]", "outputs = [\"x\"]");
    let e = err(&count);
    assert!(
        e.contains("flat.outputs") && e.contains("expected 2"),
        "{e}"
    );
    let unknown = base.replace("\"atan2(Y_d1, X_d1)\"", "\"atan2(Y_d1, W_d1)\"");
    let e = err(&unknown);
    assert!(
        e.starts_with("m.toml:") && e.contains("flat.states[2]") && e.contains("W_d1"),
        "{e}"
    );
    let horizon = format!("{base}\n[reference]\noutputs = [\"t\", \"0\"]\nhorizon = [1.0, 1.0]\n");
    let e = err(&horizon);
    assert!(
        e.contains("reference.horizon") && e.contains("start < end"),
        "{e}"
    );
    let no_time = format!(
        "{}\n[reference]\noutputs = [\"1\", \"0\"]\nhorizon = [0.0, 1.0]\n",
        base.replace("time = \"t\"\n", "")
    );
    assert!(
        err(&no_time).contains("time = \\\"t\\\"") || err(&no_time).contains("time ="),
        "{}",
        err(&no_time)
    );
    let law = format!(
        "{base}\n[reference]\noutputs = [\"t\", \"0\"]\nhorizon = [0.0, 1.0]\n[tracking]\nlaw = [\"v_r + q\", \"omega_r\"]\ninitial_errors = [[0.0, 0.0, 0.0]]\n"
    );
    let e = err(&law);
    assert!(e.contains("tracking.law[0]") && e.contains("'q'"), "{e}");
    let errs = format!(
        "{base}\n[reference]\noutputs = [\"t\", \"0\"]\nhorizon = [0.0, 1.0]\n[tracking]\nlaw = [\"v_r\", \"omega_r\"]\ninitial_errors = [[0.0, 0.0]]\n"
    );
    let e = err(&errs);
    assert!(
        e.contains("tracking.initial_errors[0]") && e.contains("expected 3"),
        "{e}"
    );
    let half = base.replace(
        "inputs = [\"sqrt(X_d1^2 + Y_d1^2)\", \"(X_d1*Y_d2 - Y_d1*X_d2)/(X_d1^2 + Y_d1^2)\"]\n",
        "",
    );
    let e = err(&half);
    assert!(e.contains("both 'states' and 'inputs'"), "{e}");
    let clash = base.replace("names = [\"X\", \"Y\"]", "names = [\"x\", \"Y\"]");
    assert!(err(&clash).contains("flat.names[0]"), "{}", err(&clash));
}

#[test]
fn evidence_is_plain_json() {
    let model = nlcheck::model_file::load(std::path::Path::new("models/chain-flat.toml")).unwrap();
    let r = verify_model(&model, &cfg()).unwrap();
    let s = serde_json::to_string(&r.claims).unwrap();
    let v: Value = serde_json::from_str(&s).unwrap();
    assert!(v.is_array());
    for id in [
        "flat.inversion",
        "flat.parametrization",
        "tracking.converges",
    ] {
        assert!(r.claims.iter().any(|c| c.id == id), "{id}");
    }
}

#[test]
fn roots_closer_than_two_cells_are_both_reported() {
    use nlcheck::flat::jet::Jet;
    use nlcheck::flat::roots::{RootOptions, find_roots};
    use nlcheck::scalar::Scalar;
    let c = Jet::cst;
    // grid 2000 on [0, 4]: cells of 0.002; the roots are 0.003 apart (between one and two cells).
    let f = |t: &Jet| (t.clone() - c(1.0005)) * (t.clone() - c(1.0035)) * (t.clone() - c(3.0));
    let r = find_roots(&f, 0.0, 4.0, &RootOptions::default()).unwrap();
    let ts: Vec<f64> = r.iter().map(|r| r.t).collect();
    assert_eq!(ts.len(), 3, "{ts:?}");
    assert!(
        (ts[0] - 1.0005).abs() < 1e-9 && (ts[1] - 1.0035).abs() < 1e-9,
        "{ts:?}"
    );
}

/// The paper's Sections 5-6 as a model file (`models/x4-flat.toml`) through the generic path give
/// the paper run's numbers: the same singular time of (17) and the same boundary acceleration
/// (both computed independently: the paper part from the hand-derived flat map, the file from the
/// inversion of the prolonged equations), the printed (16) rejected by substitution, and, by hand,
/// the flat outputs (x, y) need their second derivatives (order 2).
#[test]
fn paper_sections_5_6_from_the_model_file_match_the_paper_run() {
    let model = nlcheck::model_file::load(std::path::Path::new("models/x4-flat.toml")).unwrap();
    let r = verify_model(&model, &cfg()).unwrap();
    let inv = claim(&r, "flat.inversion");
    assert_eq!(inv.verdict, Verdict::Holds, "{}", inv.evidence);
    assert_eq!(inv.evidence["order"], 2);
    assert_eq!(claim(&r, "flat.parametrization").verdict, Verdict::Fails);
    let paper = nlcheck::paper::flat::part(&cfg()).unwrap();
    let pc = |id: &str| paper.claims.iter().find(|c| c.id == id).unwrap();
    let paper_sing: Vec<f64> = pc("plan.regular").evidence["singular_times"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let st = singular_times(&r);
    assert_eq!(st.len(), paper_sing.len(), "{st:?} vs {paper_sing:?}");
    for ((t, mult), tp) in st.iter().zip(&paper_sing) {
        assert!((t - tp).abs() < 1e-6, "{t} vs {tp}");
        // det of the prolonged Jacobian is proportional to u: a simple zero of u^r
        assert_eq!(*mult, 1);
    }
    let reference = r.analyses.iter().find(|a| a.id == "reference").unwrap();
    let xdd0 = reference.evidence["boundary"]["start"][0][2]
        .as_f64()
        .unwrap();
    let paper_xdd0 = pc("plan.boundary").evidence["xddot_0"].as_f64().unwrap();
    assert!((xdd0 - paper_xdd0).abs() < 1e-12, "{xdd0} vs {paper_xdd0}");
    assert!(
        pc("plan.regular").evidence["methods_agree"]
            .as_bool()
            .unwrap()
    );
}

/// The printed law (12)+(14) with the model's reference inputs, as a `[tracking]` law, on model
/// (15): by hand, M (12) is the exchange matrix, so m Dx'' = nu_y, m Dy'' = nu_x and the
/// characteristic polynomial is s^4 - (k1x k1y s^2 + (k1x k2y + k1y k2x) s + k2x k2y) / m^2.
/// The generic linearization of the law at zero error (forward AD through the law's and the
/// model's expressions) must have exactly these roots, and zero defect (the law reduces to the
/// reference inputs at zero error); different gains per axis tell the axes apart.
#[test]
fn printed_gain_on_the_model_has_the_hand_derived_spectrum_on_the_generic_path() {
    use nlcheck::flat::inversion::Prolongation;
    use nlcheck::flat::model::{law_at_reference, reference_outcome, tracking_outcome};
    use nlcheck::flat::tracking::{eigenvalues, spectral_abscissa};
    let src = std::fs::read_to_string("models/x4-flat.toml").unwrap();
    let law = r#"law = [
  "u_r + cos(psi_r)*(-2*(x1 - X_r_d1) - 1*(x - X_r)) + sin(psi_r)*(-1.5*(y1 - Y_r_d1) - 0.7*(y - Y_r))",
  "psi_r + (-sin(psi_r)*(-2*(x1 - X_r_d1) - 1*(x - X_r)) + cos(psi_r)*(-1.5*(y1 - Y_r_d1) - 0.7*(y - Y_r)))/u_r",
]
initial_errors"#;
    let a = src.find("law = [").unwrap();
    let b = src.find("initial_errors").unwrap();
    let src = format!("{}{law}{}", &src[..a], &src[b + "initial_errors".len()..]);
    let model = parse(&src, "x4-axes.toml").expect("valid model");
    let sec = model.flat.as_ref().unwrap();
    let sys = &model.system;
    let p = Prolongation::new(sys, &sec.flat.outputs, 0).unwrap();
    let (r, tr) = (
        sec.reference.as_ref().unwrap(),
        sec.tracking.as_ref().unwrap(),
    );
    let o = reference_outcome(sys, &p, r, 400, 0).unwrap();
    let at = law_at_reference(sys, &p, r, tr, &o);
    let l = at
        .iter()
        .find(|l| (l.t - 3.3).abs() < 1e-9)
        .expect("grid time 3.3");
    assert!(l.defect.iter().all(|d| d.abs() <= 1e-12), "{:?}", l.defect);
    let (k1x, k2x, k1y, k2y, m2) = (2.0, 1.0, 1.5, 0.7, 4.0);
    let comp = nalgebra::DMatrix::from_row_slice(
        4,
        4,
        &[
            0.0,
            1.0,
            0.0,
            0.0, //
            0.0,
            0.0,
            1.0,
            0.0, //
            0.0,
            0.0,
            0.0,
            1.0, //
            k2x * k2y / m2,
            (k1x * k2y + k1y * k2x) / m2,
            k1x * k1y / m2,
            0.0,
        ],
    );
    let (got, want) = (eigenvalues(&l.jacobian), eigenvalues(&comp));
    for (g, w) in got.iter().zip(&want) {
        assert!(
            (g.0 - w.0).abs() <= 1e-8 && (g.1 - w.1).abs() <= 1e-8,
            "{got:?} vs {want:?}"
        );
    }
    assert!(spectral_abscissa(&l.jacobian) > 0.0);
    // and the simulated errors grow (the test can fail): no run ends below its initial error
    let to = tracking_outcome(sys, &p, r, tr, &o);
    assert!(to.runs.iter().all(|run| run.final_norm > run.initial_norm));
}

/// A planar flyer with the yaw as a state (`psi'' = tau`) along a straight line: `psi_r` is
/// constant and `w_r = 0`, so their spans over the grid are the inversion's rounding. The yaw
/// loop keeps psi on psi_r to rounding and the thrust-axis error converges (the exact error
/// dynamics along the thrust axis are `e'' = -2 e' - e`, by hand). Before the spans were floored
/// by the inversion's resolution, the rounding-sized span made the yaw's 1e-12 error count as
/// leaving the reference.
const YAW_FLYER: &str = r#"
name = "yaw-flyer"
states = ["x", "x1", "y", "y1", "psi", "w"]
inputs = ["u", "tau"]
time = "t"
dynamics = ["x1", "u*sin(psi)", "y1", "u*cos(psi)", "w", "tau"]
[sampling]
low = [-1.0, -1.0, -1.0, -1.0, 0.2, -1.0]
high = [1.0, 1.0, 1.0, 1.0, 1.2, 1.0]
[flat]
names = ["X", "Y"]
outputs = ["x", "y"]
[reference]
outputs = ["2*t^2/(t^2 + (10 - t)^2)", "2*t^2/(t^2 + (10 - t)^2)"]
horizon = [0.0, 10.0]
[tracking]
law = ["u_r + sin(psi_r)*(-2*(x1 - X_r_d1) - (x - X_r)) + cos(psi_r)*(-2*(y1 - Y_r_d1) - (y - Y_r))",
       "tau_r - 4*(w - w_r) - 4*atan2(sin(psi - psi_r), cos(psi - psi_r))"]
initial_errors = [[0.1, 0.0, 0.1, 0.0, 0.0, 0.0]]
"#;

#[test]
fn states_constant_to_rounding_do_not_count_as_leaving() {
    let r = run(YAW_FLYER);
    let t = claim(&r, "tracking.converges");
    assert_eq!(t.verdict, Verdict::Holds, "{}", t.evidence);
    let fe: Vec<Vec<f64>> = serde_json::from_value(t.evidence["final_errors"].clone()).unwrap();
    // e(10) of e'' + 2 e' + e = 0 from e(0) = 0.1, e'(0) = 0: 0.1 (1 + 10) e^-10 = 5.0e-5.
    let hand = 0.1 * 11.0 * (-10.0_f64).exp();
    assert!((fe[0][0] - hand).abs() < 1e-3 * hand, "{fe:?} vs {hand}");
    assert!(fe[0][4].abs() < 1e-9, "{fe:?}");
}

fn analysis<'a>(r: &'a RunResults, id: &str) -> &'a nlcheck::results::Analysis {
    r.analyses
        .iter()
        .find(|a| a.id == id)
        .unwrap_or_else(|| panic!("no analysis {id}"))
}

/// Two methods that must agree: on the chain of integrators the `[tracking]` law and the exact
/// law derived from the model have the same error dynamics (poles -2, -3, -4), so the same final
/// errors; on model (15) the exact law's error on each axis is (e0 + (e0' + e0) t) e^-t by hand
/// (gains k1 = 2, k2 = 1), through the reference's singular time.
#[test]
fn exact_law_from_model_files_agrees_with_the_expression_law_and_the_hand_solution() {
    let load = |f: &str| nlcheck::model_file::load(std::path::Path::new(f)).unwrap();
    let r = verify_model(&load("models/chain-flat.toml"), &cfg()).unwrap();
    let ex = analysis(&r, "tracking.exact");
    assert_eq!(ex.evidence["relative_degrees"], serde_json::json!([3]));
    let fe = |v: &Value| -> Vec<Vec<f64>> { serde_json::from_value(v.clone()).unwrap() };
    let (a, b) = (
        fe(&ex.evidence["final_errors"]),
        fe(&claim(&r, "tracking.converges").evidence["final_errors"]),
    );
    for (x, y) in a.iter().flatten().zip(b.iter().flatten()) {
        assert!((x - y).abs() <= 1e-6 * y.abs().max(1e-6), "{a:?} vs {b:?}");
    }
    assert!(r.figures.iter().any(|f| f.name == "tracking-exact-errors"));
    let r = verify_model(&load("models/x4-flat.toml"), &cfg()).unwrap();
    let ex = analysis(&r, "tracking.exact");
    let a = fe(&ex.evidence["final_errors"]);
    let t = 10.0_f64;
    for (got, e0) in a
        .iter()
        .zip([[0.05, 0.0, 0.05, 0.0], [-0.05, 0.0, 0.02, 0.0]])
    {
        for axis in [0, 2] {
            let (e, ed) = (e0[axis], e0[axis + 1]);
            let want = (e + (ed + e) * t) * (-t).exp();
            assert!(
                (got[axis] - want).abs() <= 1e-3 * want.abs(),
                "{got:?} vs {want}"
            );
        }
    }
    assert_eq!(ex.evidence["converged"], serde_json::json!([true, true]));
}

#[test]
fn exact_law_needs_a_static_linearization_and_matching_gains() {
    let tracked = format!(
        "{}\n[reference]\noutputs = [\"t\", \"t^2\"]\nhorizon = [0.0, 1.0]\n[tracking]\nlaw = [\"v_r\", \"omega_r\"]\ninitial_errors = [[0.01, 0.0, 0.0]]\nexact = [[1.0], [1.0]]\n",
        UNICYCLE.replace("OMEGA", OMEGA)
    );
    let r = run(&tracked);
    let ex = analysis(&r, "tracking.exact");
    let e = ex.evidence["error"].as_str().unwrap();
    assert!(e.contains("dynamic extension"), "{e}");
    assert!(ex.evidence["relative_degrees"].is_null());
    // Gains that do not match the relative degree: an input error naming the key.
    let src = std::fs::read_to_string("models/chain-flat.toml").unwrap();
    let bad = src.replace("exact = [[24.0, 26.0, 9.0]]", "exact = [[24.0, 26.0]]");
    assert_ne!(bad, src);
    let model = parse(&bad, "chain.toml").unwrap();
    let msg = verify_model(&model, &cfg()).unwrap_err().to_string();
    assert!(
        msg.contains("chain.toml") && msg.contains("[tracking] exact"),
        "{msg}"
    );
    assert!(msg.contains("relative degree 3"), "{msg}");
    // One list per flat output, checked where the file is read (line and column).
    let bad = src.replace("exact = [[24.0, 26.0, 9.0]]", "exact = [[24.0], [1.0]]");
    let msg = parse(&bad, "chain.toml").unwrap_err().to_string();
    let line = msg.split(':').nth(1).and_then(|l| l.parse::<usize>().ok());
    assert!(msg.contains("tracking.exact") && line.is_some(), "{msg}");
}

/// `roots_along` on the chain's reference `Y = 10 s^3 - 15 s^4 + 6 s^5`, `s = t / 5`: by hand
/// `Y' = 30 s^2 (1 - s)^2 / 5` vanishes at both ends with multiplicity 2 and nowhere inside,
/// and `Y'' = 60 s (1 - s) (1 - 2 s) / 25` has simple zeros at 0, 2.5 and 5.
#[test]
fn roots_along_a_reference_have_the_hand_derived_times_and_multiplicities() {
    use nlcheck::expr::Expr;
    use nlcheck::flat::model::roots_along;
    use nlcheck::flat::roots::RootOptions;
    let model = nlcheck::model_file::load(std::path::Path::new("models/chain-flat.toml")).unwrap();
    let r = model.flat.as_ref().unwrap().reference.clone().unwrap();
    let got = |k: usize| -> Vec<(f64, usize)> {
        roots_along(&Expr::var(k), 1, &r, &RootOptions::default())
            .unwrap()
            .iter()
            .map(|x| (x.t, x.multiplicity))
            .collect()
    };
    let close = |a: &[(f64, usize)], b: &[(f64, usize)]| {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x.0 - y.0).abs() < 1e-8 && x.1 == y.1)
    };
    let d1 = got(1);
    assert!(close(&d1, &[(0.0, 2), (5.0, 2)]), "{d1:?}");
    let d2 = got(2);
    assert!(close(&d2, &[(0.0, 1), (2.5, 1), (5.0, 1)]), "{d2:?}");
}

/// `tracking.exact` on model (15) with positions in mm instead of m (states, sampling box,
/// reference, initial errors and the law's nu rescaled): the relative degrees, the runs'
/// convergence and the zero defect are the same, and so is `tracking.converges`.
#[test]
fn exact_law_analysis_does_not_depend_on_units() {
    let src = std::fs::read_to_string("models/x4-flat.toml").unwrap();
    let nu_x = "(-k1*(x1 - X_r_d1) - k2*(x - X_r))";
    let nu_y = "(-k1*(y1 - Y_r_d1) - k2*(y - Y_r))";
    let scaled = src
        .replace("\"u*sin(psi)/m\"", "\"1000*u*sin(psi)/m\"")
        .replace("\"u*cos(psi)/m\"", "\"1000*u*cos(psi)/m\"")
        .replace(
            "low  = [-1.0, -1.0, -1.0, -1.0]",
            "low  = [-1e3, -1e3, -1e3, -1e3]",
        )
        .replace(
            "high = [ 1.0,  1.0,  1.0,  1.0]",
            "high = [ 1e3,  1e3,  1e3,  1e3]",
        )
        .replace("pd = 2.0", "pd = 2000.0")
        .replace(
            "[[0.05, 0.0, 0.05, 0.0], [-0.05, 0.0, 0.02, 0.0]]",
            "[[50.0, 0.0, 50.0, 0.0], [-50.0, 0.0, 20.0, 0.0]]",
        )
        .replace(nu_x, &format!("{nu_x}/1000"))
        .replace(nu_y, &format!("{nu_y}/1000"));
    assert_ne!(scaled, src);
    let a = run(&scaled);
    let b = verify_model(
        &nlcheck::model_file::load(std::path::Path::new("models/x4-flat.toml")).unwrap(),
        &cfg(),
    )
    .unwrap();
    let (ea, eb) = (
        &analysis(&a, "tracking.exact").evidence,
        &analysis(&b, "tracking.exact").evidence,
    );
    assert_eq!(ea["relative_degrees"], eb["relative_degrees"]);
    assert_eq!(ea["converged"], eb["converged"]);
    for e in [ea, eb] {
        let d = e["max_relative_defect"].as_f64().unwrap();
        assert!(d <= 1e-8, "{e}");
    }
    assert_eq!(
        claim(&a, "tracking.converges").verdict,
        claim(&b, "tracking.converges").verdict
    );
}
