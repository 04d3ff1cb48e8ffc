//! Closed loops from model files (format version 2): known answers derived independently of
//! the code (closed-form Floquet exponents, Liouville, Routh-Hurwitz regions), and the paper's
//! loop from its model file against the Rust law.

use std::f64::consts::PI;
use std::path::Path;

use nalgebra::{DMatrix, SMatrix};
use nlcheck::analyses::periodic::{
    self as an, GainFamily, UNIT_CIRCLE_TOL, averaged, equilibrium, floquet_at, gain_region,
    linearization,
};
use nlcheck::closed_loop::ClosedLoop;
use nlcheck::config::RunConfig;
use nlcheck::expr::Expr;
use nlcheck::model_file::load;
use nlcheck::results::Verdict;
use proptest::prelude::*;

fn model(name: &str) -> ClosedLoop {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{name}.toml"));
    let m = load(&p).unwrap_or_else(|e| panic!("{name}: {e}"));
    ClosedLoop::from_model(&m).expect("a version-2 model")
}

fn quick() -> RunConfig {
    RunConfig {
        quick: true,
        ..Default::default()
    }
}

/// `x' = A(t) x` for a constant-coefficient builder `a(t_expr)` of expression entries.
fn linear_loop(n: usize, a: impl Fn(&Expr) -> Vec<Vec<Expr>>, period: f64) -> ClosedLoop {
    let t = Expr::var(n);
    let m = a(&t);
    let field: Vec<Expr> = (0..n)
        .map(|i| {
            (0..n).fold(Expr::zero(), |acc, j| {
                Expr::add(acc, Expr::mul(m[i][j].clone(), Expr::var(j)))
            })
        })
        .collect();
    let mut cl = ClosedLoop::new(
        "linear",
        (0..n).map(|i| format!("x{i}")).collect(),
        vec![],
        vec![],
        field,
        vec![0.0; n],
    );
    cl.period = Some(Expr::cst(period));
    cl
}

fn sorted_logs(z: &[[f64; 2]]) -> Vec<f64> {
    let mut v: Vec<f64> = z.iter().map(|m| m[0]).collect();
    v.sort_by(|a, b| b.total_cmp(a));
    v
}

#[test]
fn markus_yamabe_multipliers_are_the_closed_form_ones() {
    let cl = model("markus-yamabe");
    assert!(equilibrium(&cl).holds);
    let f = floquet_at(&cl, &cl.nominal).unwrap();
    // x(t) = e^{t/2}(-cos t, sin t): multiplier -e^{pi/2}; Liouville gives -e^{-pi} for the other.
    let logs = sorted_logs(&f.log_multipliers);
    assert!((logs[0] - PI / 2.0).abs() < 1e-8, "{logs:?}");
    assert!((logs[1] + PI).abs() < 1e-8, "{logs:?}");
    assert!(
        (f.multipliers[0][0] + (PI / 2.0).exp()).abs() < 1e-6,
        "{:?}",
        f.multipliers
    );
    // the frozen matrix is Hurwitz at every time, and so is the average ...
    let a = averaged(&cl, &cl.nominal).unwrap();
    let want = [[-0.25, 1.0], [-1.0, -0.25]];
    for (row, want_row) in a.spectrum.a.iter().zip(&want) {
        for (v, w) in row.iter().zip(want_row) {
            assert!((v - w).abs() < 1e-12, "{:?}", a.spectrum.a);
        }
    }
    assert!(a.spectrum.hurwitz);
    // ... yet the loop is unstable at eps = 1, stable for small eps: a threshold in range.
    let t = an::threshold(&cl, &quick()).unwrap();
    let e0 = t.eps0_estimate.expect("stability is lost in range");
    assert!(e0 > 0.05 && e0 <= 1.0, "{e0}");
    let [lo, hi] = t.bracket.unwrap();
    let rate = |e: f64| {
        floquet_at(&cl, &cl.params_with(0, e))
            .unwrap()
            .log_spectral_radius
    };
    assert!(rate(lo) < 0.0 && rate(hi) >= -UNIT_CIRCLE_TOL, "{lo} {hi}");
}

#[test]
fn periodic_change_of_coordinates_gives_exp_t_eig_b() {
    // x = R(w t) y with y' = B y: x' = (R B R^T + w J) x, J = [[0, -1], [1, 0]]; over
    // T = 2 pi / w, R(T) = I so the monodromy is exp(T B).
    let b = [[-0.3, 2.0], [-0.5, -0.7]];
    let w = 1.7;
    let tp = 2.0 * PI / w;
    let cl = linear_loop(
        2,
        |t| {
            let c = Expr::func(nlcheck::expr::Func::Cos, Expr::mul(Expr::cst(w), t.clone()));
            let s = Expr::func(nlcheck::expr::Func::Sin, Expr::mul(Expr::cst(w), t.clone()));
            let r = [[c.clone(), Expr::neg(s.clone())], [s.clone(), c.clone()]];
            let mut m = vec![vec![Expr::zero(); 2]; 2];
            for i in 0..2 {
                for j in 0..2 {
                    // (R B R^T)_ij = sum_kl R_ik B_kl R_jl
                    let mut acc = Expr::zero();
                    for k in 0..2 {
                        for l in 0..2 {
                            acc = Expr::add(
                                acc,
                                Expr::mul(
                                    Expr::mul(r[i][k].clone(), Expr::cst(b[k][l])),
                                    r[j][l].clone(),
                                ),
                            );
                        }
                    }
                    m[i][j] = acc;
                }
            }
            m[0][1] = Expr::sub(m[0][1].clone(), Expr::cst(w));
            m[1][0] = Expr::add(m[1][0].clone(), Expr::cst(w));
            m
        },
        tp,
    );
    let f = floquet_at(&cl, &[]).unwrap();
    let bm = DMatrix::from_row_slice(2, 2, &[b[0][0], b[0][1], b[1][0], b[1][1]]);
    let mut want: Vec<f64> = bm.complex_eigenvalues().iter().map(|z| tp * z.re).collect();
    want.sort_by(|a, b| b.total_cmp(a));
    let got = sorted_logs(&f.log_multipliers);
    for (g, w) in got.iter().zip(&want) {
        assert!((g - w).abs() < 1e-8, "{got:?} vs {want:?}");
    }
}

#[test]
fn mathieu_chart_points() {
    let cl = model("mathieu");
    let at = |delta: f64, q: f64, c: f64| {
        let p = vec![delta, q, c];
        floquet_at(&cl, &p).unwrap()
    };
    // Inside the first resonance tongue (|delta - 1/4| < q/2, first order): unstable.
    assert!(at(0.25, 0.5, 0.05).log_spectral_radius > 0.05);
    // Undamped, inside a stability region: multipliers on the unit circle (not asymptotic).
    let f = at(0.5, 0.1, 0.0);
    assert!(
        f.log_spectral_radius.abs() < 1e-8,
        "{}",
        f.log_spectral_radius
    );
    // Damped there: a complex pair whose moduli are both exp(-pi c) (Liouville: product
    // exp(-2 pi c)).
    let f = at(0.5, 0.1, 0.1);
    for m in &f.log_multipliers {
        assert!((m[0] + PI * 0.1).abs() < 1e-8, "{:?}", f.log_multipliers);
    }
}

#[test]
fn mathieu_periodic_stable_verdicts() {
    let mut cl = model("mathieu");
    let part = nlcheck::claims::periodic::closed_loop_part(&cl, &quick()).unwrap();
    let stable = part
        .claims
        .iter()
        .find(|c| c.id == "periodic.stable")
        .unwrap();
    assert_eq!(stable.verdict, Verdict::Fails, "{}", stable.method);
    // multipliers on the unit circle are not asymptotic stability
    cl.nominal = vec![0.5, 0.1, 0.0];
    cl.gains.clear();
    let part = nlcheck::claims::periodic::closed_loop_part(&cl, &quick()).unwrap();
    let stable = part
        .claims
        .iter()
        .find(|c| c.id == "periodic.stable")
        .unwrap();
    assert_eq!(stable.verdict, Verdict::Fails);
    cl.nominal = vec![0.5, 0.1, 0.1];
    let part = nlcheck::claims::periodic::closed_loop_part(&cl, &quick()).unwrap();
    let stable = part
        .claims
        .iter()
        .find(|c| c.id == "periodic.stable")
        .unwrap();
    assert_eq!(stable.verdict, Verdict::Holds);
}

#[test]
fn routh_hurwitz_region_of_the_linear_loop() {
    let cl = model("linear-gains");
    let g = gain_region(&cl, GainFamily::TimeInvariant, &RunConfig::default())
        .unwrap()
        .unwrap();
    assert!(g.certified, "{}", g.method);
    // closed form: k0 > 0 and k1 > k0
    let inside = |k0: f64, k1: f64| k0 > 0.0 && k1 > k0;
    for b in &g.boxes {
        let (l0, l1, h0, h1) = (b.low["k0"], b.low["k1"], b.high["k0"], b.high["k1"]);
        for (k0, k1) in [(l0, l1), (l0, h1), (h0, l1), (h0, h1)] {
            assert!(k0 >= 0.0 && k1 >= k0, "box {b:?} leaves the region");
        }
        assert!(inside(0.5 * (l0 + h0), 0.5 * (l1 + h1)));
    }
    // the region is 2/3 of [0, 4] x [0, 6]; the certified boxes cover most of it
    assert!(
        g.certified_fraction > 0.5 && g.certified_fraction < 2.0 / 3.0,
        "{}",
        g.certified_fraction
    );
    // the exact grid agrees with the closed form away from the boundary
    let pts: Vec<(f64, f64)> = g.axes[0]
        .iter()
        .flat_map(|&a| g.axes[1].iter().map(move |&b| (a, b)))
        .collect();
    for ((k0, k1), c) in pts.iter().zip(&g.cells) {
        // grid points on the boundary lines k0 = 0 and k1 = k0 are left out (the closed form
        // is not strict there)
        if k0.abs() > 1e-12 && (k0 - k1).abs() > 1e-12 {
            assert_eq!(c.stable, Some(inside(*k0, *k1)), "({k0}, {k1})");
        }
    }
}

/// A family that is not multi-affine (k2 enters squared): the certified boxes come from interval
/// matrices with vertex certificates; by hand the region is k1 > 0 and |k2| > 1, two thirds of
/// [0.1, 2] x [0, 3]. Every certified box must lie inside it (a box reaching k2 <= 1 would
/// certify an unstable or critical loop) and together they must cover most of it.
#[test]
fn interval_certificates_for_a_non_multi_affine_family() {
    let cl = model("nonaffine-gains");
    let g = gain_region(&cl, GainFamily::TimeInvariant, &RunConfig::default())
        .unwrap()
        .unwrap();
    assert!(g.certified, "{}", g.method);
    assert!(g.method.contains("interval"), "{}", g.method);
    assert!(!g.boxes.is_empty());
    for b in &g.boxes {
        assert!(
            b.low["k1"] > 0.0 && b.low["k2"] > 1.0,
            "box {b:?} leaves the region"
        );
    }
    assert!(
        g.certified_fraction > 0.55 && g.certified_fraction < 2.0 / 3.0,
        "{}",
        g.certified_fraction
    );
    // the affine family still takes the gain-vertex path
    let lin = gain_region(
        &model("linear-gains"),
        GainFamily::TimeInvariant,
        &RunConfig::default(),
    )
    .unwrap()
    .unwrap();
    assert!(lin.method.contains("is multi-affine"), "{}", lin.method);
}

/// An averaged family that is not multi-affine (k1 enters squared): boxes certified by the
/// interval enclosure of the exact average; by hand the averaged region is k1^2 > 1, k2 > 0,
/// 4/9 of [0, 3] x [-1, 2] (models/averaged-nonaffine-gains.toml). Every certified box must lie
/// inside it and together they must cover most of it; the grid fraction is the hand count.
#[test]
fn interval_certificates_for_a_non_multi_affine_averaged_family() {
    let cl = model("averaged-nonaffine-gains");
    let g = gain_region(&cl, GainFamily::Averaged, &RunConfig::default())
        .unwrap()
        .unwrap();
    assert!(g.certified, "{}", g.method);
    assert!(g.method.contains("exact average"), "{}", g.method);
    for b in &g.boxes {
        assert!(
            b.low["k1"] > 1.0 && b.low["k2"] > 0.0,
            "box {b:?} leaves the region"
        );
    }
    assert!(
        g.certified_fraction > 0.3 && g.certified_fraction < 4.0 / 9.0,
        "{}",
        g.certified_fraction
    );
    // the averaged matrix at a grid point against the hand average
    let p = cl.params_with_gains(&[2.0, 1.0]);
    let a = an::averaged(&cl, &p).unwrap();
    let want = [[0.0, 1.0], [-3.0, -1.5]];
    for (row, w) in a.spectrum.a.iter().zip(want) {
        for (v, w) in row.iter().zip(w) {
            assert!((v - w).abs() < 1e-12, "{:?}", a.spectrum.a);
        }
    }
}

#[test]
fn backstepping_law_with_der_and_its_linearization() {
    let cl = model("backstepping");
    // F2 = u = -k (x2 + x1 + x1^2) + (-1 - 2 x1)(x2 + x1^2), derived by der(phi)
    for &(x1, x2) in &[(0.3, -0.2), (-1.1, 0.7), (2.0, 0.5)] {
        let f = cl.eval(&[x1, x2], 0.0, &cl.nominal);
        let k = cl.nominal[0];
        let want = -k * (x2 + x1 + x1 * x1) + (-1.0 - 2.0 * x1) * (x2 + x1 * x1);
        assert!((f[1] - want).abs() < 1e-12, "{} vs {want}", f[1]);
    }
    let s = linearization(&cl, &cl.nominal).unwrap();
    let mut re: Vec<f64> = s.eigenvalues.iter().map(|z| z[0]).collect();
    re.sort_by(f64::total_cmp);
    assert!(
        (re[0] + 3.0).abs() < 1e-12 && (re[1] + 1.0).abs() < 1e-12,
        "{re:?}"
    );
    assert!(s.hurwitz);
    // the gain region: Hurwitz iff k > 0 (eigenvalues -1, -k)
    let g = gain_region(&cl, GainFamily::TimeInvariant, &quick())
        .unwrap()
        .unwrap();
    assert!(g.certified);
    for b in &g.boxes {
        assert!(b.low["k"] >= 0.0, "{b:?}");
    }
    assert!(g.certified_fraction > 0.6 && g.certified_fraction <= 5.0 / 6.0 + 1e-12);
}

#[test]
fn algebraic_loop_is_an_error_naming_it() {
    let src = r#"
name = "loop"
states = ["x"]
inputs = ["u"]
dynamics = ["u"]
[definitions]
r = "x^2"
[feedback]
law = ["-x - der(r)"]
"#;
    let e = nlcheck::model_file::parse(src, "loop.toml").unwrap_err();
    assert_eq!(e.exit_code(), 2);
    let m = e.to_string();
    assert!(m.starts_with("loop.toml:9:"), "{m}");
    assert!(
        m.contains("algebraic loop") && m.contains("feedback.law[0]") && m.contains("dynamics[0]"),
        "{m}"
    );
}

#[test]
fn x4_loop_from_the_file_equals_the_rust_law() {
    use nlcheck::models::x4_flyer::X4Params;
    use nlcheck::models::x4_flyer::tv_law::TvLaw;
    let cl = model("x4-tv-loop");
    let law = TvLaw {
        params: X4Params::default(),
        k1: 2.0,
        k2: 2.0,
        eps: 0.1,
    };
    let pts: [[f64; 6]; 4] = [
        [0.3, -0.2, 0.5, 0.1, 0.4, -0.3],
        [-1.0, 0.7, 0.2, -0.4, -0.2, 1.1],
        [0.0, 0.0, 0.0, 0.0, 0.3, 0.2],
        [1e-3, 0.0, -2e-3, 1e-3, 0.0, 0.0],
    ];
    for x in pts {
        for t in [0.0, 0.037, 0.2, 1.3] {
            let f = cl.eval(&x, t, &cl.nominal);
            let r = law.closed_loop(t, &SMatrix::<f64, 6, 1>::from_column_slice(&x));
            for i in 0..6 {
                assert!(
                    (f[i] - r[i]).abs() <= 1e-12 * (1.0 + r[i].abs()),
                    "x = {x:?}, t = {t}, component {i}: file {} vs Rust {}",
                    f[i],
                    r[i]
                );
            }
        }
    }
    assert!(equilibrium(&cl).holds);
    // not differentiable at the origin (beta_d has no limit there): no Floquet multipliers
    assert!(an::differentiable_at_eq(&cl, &cl.nominal).is_err());
}

/// The paper's loop as a `ClosedLoop` built in Rust (law (5) over expressions, d/dt by symbolic
/// differentiation) against the same law with d/dt by AD, and against the shipped file, at
/// other gains and eps too (the parameters stay variables), including rho = 0 exactly.
#[test]
fn x4_loop_from_rust_expressions_equals_the_ad_law_and_the_file() {
    use nlcheck::models::x4_flyer::X4Params;
    use nlcheck::models::x4_flyer::tv_law::TvLaw;
    let file = model("x4-tv-loop");
    let pts: [[f64; 6]; 4] = [
        [0.3, -0.2, 0.5, 0.1, 0.4, -0.3],
        [-1.0, 0.7, 0.2, -0.4, -0.2, 1.1],
        [0.0, 0.0, 0.0, 0.0, 0.3, 0.2],
        [1e-3, 0.0, -2e-3, 1e-3, 0.0, 0.0],
    ];
    for (k1, k2, eps) in [(2.0, 2.0, 0.1), (0.5, 3.0, 0.37)] {
        let law = TvLaw {
            params: X4Params::default(),
            k1,
            k2,
            eps,
        };
        let cl = law.closed_loop_system();
        assert_eq!(cl.params, ["k1", "k2", "eps"]);
        let pf = [2.0, k1, k2, eps]; // the file's (m, k1, k2, eps)
        assert_eq!(file.params, ["m", "k1", "k2", "eps"]);
        assert_eq!(
            cl.period_at(&cl.nominal),
            Some(2.0 * std::f64::consts::PI * eps)
        );
        for x in pts {
            for t in [0.0, 0.037, 0.2, 1.3] {
                let f = cl.eval(&x, t, &cl.nominal);
                let g = file.eval(&x, t, &pf);
                let r = law.closed_loop(t, &SMatrix::<f64, 6, 1>::from_column_slice(&x));
                for i in 0..6 {
                    let tol = 1e-12 * (1.0 + r[i].abs());
                    assert!(
                        (f[i] - r[i]).abs() <= tol,
                        "{x:?} {t} [{i}]: {} vs AD {}",
                        f[i],
                        r[i]
                    );
                    assert!(
                        (f[i] - g[i]).abs() <= tol,
                        "{x:?} {t} [{i}]: {} vs file {}",
                        f[i],
                        g[i]
                    );
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn constant_hurwitz_matrix_gives_exp_t_eig(
        e in proptest::array::uniform4(-2.0f64..2.0), shift in 0.1f64..2.0, tp in 0.3f64..4.0, c in 0.2f64..5.0,
    ) {
        // A = M - (|M| + shift) I is Hurwitz
        let m = DMatrix::from_row_slice(2, 2, &e);
        let a = &m - DMatrix::identity(2, 2) * (m.norm() + shift);
        let cl = linear_loop(2, |_| (0..2).map(|i| (0..2).map(|j| Expr::cst(a[(i, j)])).collect()).collect(), tp);
        let f = floquet_at(&cl, &[]).unwrap();
        let mut want: Vec<f64> = a.complex_eigenvalues().iter().map(|z| tp * z.re).collect();
        want.sort_by(|x, y| y.total_cmp(x));
        let got = sorted_logs(&f.log_multipliers);
        for (g, w) in got.iter().zip(&want) {
            prop_assert!((g - w).abs() < 1e-8 * (1.0 + w.abs()), "{:?} vs {:?}", got, want);
        }
        // rescaling time: x' = c A x over T / c has the same multipliers, exponents times c
        let ac = &a * c;
        let cl2 = linear_loop(2, |_| (0..2).map(|i| (0..2).map(|j| Expr::cst(ac[(i, j)])).collect()).collect(), tp / c);
        let f2 = floquet_at(&cl2, &[]).unwrap();
        let got2 = sorted_logs(&f2.log_multipliers);
        for (g, g2) in got.iter().zip(&got2) {
            prop_assert!((g - g2).abs() < 1e-8 * (1.0 + g.abs()));
            // exponent = log|mu| / T: the second is c times the first
            prop_assert!((g2 / (tp / c) - c * g / tp).abs() < 1e-7 * (1.0 + (c * g / tp).abs()));
        }
    }
}

/// Three damped, coupled Mathieu oscillators (the Floquet bench's loop): by hand,
/// tr A = -0.3, so Liouville's identity gives sum log|mu| = -0.3 * 2 pi for the exact multipliers.
/// Its multipliers are of nearly equal size, where the periodic QR converges slowly: the outcome
/// must say it converged only when the multipliers satisfy that identity (checked here against
/// the hand-derived trace, not the code's own integral).
#[test]
fn floquet_convergence_is_checked_against_liouville() {
    let cl = nlcheck::closed_loop::coupled_mathieu3();
    let fl = floquet_at(&cl, &[]).unwrap();
    let sum: f64 = fl.multipliers.iter().map(|z| z[0].hypot(z[1]).ln()).sum();
    let defect = (sum + 0.3 * 2.0 * PI).abs();
    if fl.converged() {
        assert!(
            defect <= an::FLOQUET_CONVERGED_TOL,
            "converged, but defect {defect}"
        );
    } else {
        assert!(
            defect > an::FLOQUET_CONVERGED_TOL || fl.off_block > an::FLOQUET_CONVERGED_TOL,
            "not converged, but defect {defect} and off-block {}",
            fl.off_block
        );
    }
}

/// Multipliers of nearly equal modulus (a case the property test found: exp(-0.603) and
/// exp(-1.005), ratio 0.67 per QR sweep): the periodic QR must run until converged, not stop at a
/// fixed number of sweeps, and then match exp(T eig A) to 1e-10.
#[test]
fn close_moduli_converge_to_the_exact_multipliers() {
    let e = [
        -1.3747757276851744,
        -0.3424587109325783,
        0.4403906735948321,
        0.0,
    ];
    let m = DMatrix::from_row_slice(2, 2, &e);
    let a: DMatrix<f64> = &m - DMatrix::<f64>::identity(2, 2) * (m.norm() + 0.1);
    let tp = 0.3541797439561246;
    let cl = linear_loop(
        2,
        |_| {
            (0..2)
                .map(|i| (0..2).map(|j| Expr::cst(a[(i, j)])).collect())
                .collect()
        },
        tp,
    );
    let f = floquet_at(&cl, &[]).unwrap();
    assert!(f.converged(), "off-block {}", f.off_block);
    let mut want: Vec<f64> = a.complex_eigenvalues().iter().map(|z| tp * z.re).collect();
    want.sort_by(|x, y| y.total_cmp(x));
    for (g, w) in sorted_logs(&f.log_multipliers).iter().zip(&want) {
        assert!((g - w).abs() < 1e-10 * (1.0 + w.abs()), "{g} vs {w}");
    }
}

/// The paper's loop as the shipped file and as built in Rust go through the same threshold
/// analysis to the same eps0 and finite-horizon lower bound (the paper run takes both from
/// the Rust loop, a model-file run from the file).
#[test]
fn x4_loop_threshold_is_the_same_from_the_file_and_from_rust() {
    use nlcheck::models::x4_flyer::X4Params;
    use nlcheck::models::x4_flyer::tv_law::TvLaw;
    let cfg = quick();
    let file = model("x4-tv-loop");
    let rust = TvLaw {
        params: X4Params::default(),
        k1: 2.0,
        k2: 2.0,
        eps: 0.1,
    }
    .closed_loop_system();
    let a = an::threshold(&file, &cfg).expect("the file has small and range");
    let b = an::threshold(&rust, &cfg).expect("the Rust loop has small and range");
    let (ea, eb) = (
        a.eps0_estimate.expect("eps0 in range"),
        b.eps0_estimate.expect("eps0 in range"),
    );
    assert!((ea - eb).abs() <= 1e-6 * ea, "eps0: file {ea}, Rust {eb}");
    let (la, lb) = (
        a.lower_bound.expect("a lower bound"),
        b.lower_bound.expect("a lower bound"),
    );
    assert!(
        (la - lb).abs() <= 1e-6 * la,
        "lower bound: file {la}, Rust {lb}"
    );
    // the finite-horizon bound lies below the asymptotic threshold
    assert!(la < ea, "lower bound {la} vs eps0 {ea}");
    // beta (weight 0) gets the box it sweeps in one period. By hand from (5): the starts have
    // beta = 0 = beta_d(t = 0) (sin 0 = 0), and e = beta - beta_d obeys e' = -k2 e, so beta =
    // beta_d exactly and |beta| <= 2 |x + x1| / rho <= 2 sqrt 2
    let zb = &a.lower_bound_detail.as_ref().expect("detail").zero_box;
    assert!(zb[..5].iter().all(|&v| v == 0.0), "{zb:?}");
    assert!(
        zb[5] > 0.5 && zb[5] <= 2.0 * 2f64.sqrt() * (1.0 + 1e-6),
        "{zb:?}"
    );
}
