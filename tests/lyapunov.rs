//! Lyapunov certificates: linear systems (property tests), gain boxes, and regions of
//! attraction on problems from the literature with independently known levels.

use nalgebra::DMatrix;
use nlcheck::config::RunConfig;
use nlcheck::lyapunov::exact::Q;
use nlcheck::lyapunov::linear::{self, LinearOutcome};
use nlcheck::lyapunov::poly::Poly;
use nlcheck::lyapunov::roa::{self, LevelOutcome, RoaSpec};
use nlcheck::results::Verdict;
use num_traits::{One, ToPrimitive};
use proptest::prelude::*;

fn q(v: i64) -> Q {
    Q::from_integer(v.into())
}

/// `sum c x^e` from small integer data.
fn poly(n: usize, terms: &[(&[u32], i64)]) -> Poly {
    let mut p = Poly::zero(n);
    for (e, c) in terms {
        p.add_term(e.to_vec(), q(*c));
    }
    p
}

fn level_of(out: &LevelOutcome) -> &roa::LevelCertificate {
    match out {
        LevelOutcome::Validated(c) => c,
        LevelOutcome::Inconclusive(why) => panic!("no validated level: {why}"),
    }
}

/// Reversed Van der Pol: x1' = -x2, x2' = x1 + (x1^2 - 1) x2.
fn vdp_reversed() -> Vec<Poly> {
    vec![
        poly(2, &[(&[0, 1], -1)]),
        poly(2, &[(&[1, 0], 1), (&[0, 1], -1), (&[2, 1], 1)]),
    ]
}

/// V of the linearization: A^T P + P A = -I with A = [[0, -1], [1, -1]] gives
/// P = [[3/2, -1/2], [-1/2, 1]] (solved by hand), V = 3/2 x1^2 - x1 x2 + x2^2.
fn vdp_v() -> Poly {
    let mut v = poly(2, &[(&[1, 1], -1), (&[0, 2], 1)]);
    v.add_term(vec![2, 0], Q::new(3.into(), 2.into()));
    v
}

/// The exact optimal level of a quadratic V for a field `A x + g(x)`, g cubic homogeneous, in
/// the plane, by a second method: on the ray `x = r u(theta)`, `V' = -r^2 |u|^2... ` vanishes at
/// `r^2 = -q(theta)/c(theta)` where `c > 0`, and the level is the minimum of `V` over those
/// points. Dense grid plus golden-section refinement of the best cell.
fn ray_level(f: &[Poly], v: &Poly) -> f64 {
    let vd = v.lie(f);
    let q2 = vd.homogeneous_part(2);
    let c4 = vd.homogeneous_part(4);
    assert!(
        (&(&q2 + &c4) - &vd).is_zero(),
        "V' must be quadratic + quartic"
    );
    let level = |th: f64| {
        let u = [th.cos(), th.sin()];
        let (qv, cv) = (q2.eval(&u), c4.eval(&u));
        if cv <= 0.0 {
            f64::INFINITY
        } else {
            -qv / cv * v.eval(&u)
        }
    };
    let n = 200_000;
    let (mut best, mut arg) = (f64::INFINITY, 0.0);
    for k in 0..n {
        let th = std::f64::consts::PI * k as f64 / n as f64;
        let l = level(th);
        if l < best {
            best = l;
            arg = th;
        }
    }
    let h = std::f64::consts::PI / n as f64;
    let (mut a, mut b) = (arg - h, arg + h);
    for _ in 0..100 {
        let m1 = a + (b - a) * 0.381_966;
        let m2 = a + (b - a) * 0.618_034;
        if level(m1) < level(m2) {
            b = m2
        } else {
            a = m1
        }
    }
    best.min(level(0.5 * (a + b)))
}

/// Falsification of a level: sampled states with V < level must have V' < 0.
fn assert_decreasing_below(f: &[Poly], v: &Poly, level: f64, seed: u64) {
    let vd = v.lie(f);
    let mut rng = nlcheck::rng::Rng::new(seed, 7);
    let n = f.len();
    let mut checked = 0;
    for _ in 0..20_000 {
        let x: Vec<f64> = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
        let vx = v.eval(&x);
        if vx < level && x.iter().any(|c| c.abs() > 1e-3) {
            checked += 1;
            assert!(
                vd.eval(&x) < 0.0,
                "V' >= 0 at {x:?} with V = {vx} < level {level}"
            );
        }
    }
    assert!(
        checked > 100,
        "too few samples inside the level set ({checked})"
    );
}

#[test]
fn scalar_cubic_level_is_exactly_sound_and_close() {
    // x' = -x + x^3, V = x^2: V' = -2x^2 (1 - x^2) < 0 iff 0 < |x| < 1, so the true level is 1.
    // Falsifier: the solver's optimum sits at 1 within its tolerance, possibly above it; the
    // reported level must be <= 1 in exact arithmetic.
    let f = vec![poly(1, &[(&[1], -1), (&[3], 1)])];
    let v = poly(1, &[(&[2], 1)]);
    let out = roa::max_level(&f, &v, 2).unwrap();
    let c = level_of(&out);
    eprintln!(
        "scalar cubic: solver {} reported {}",
        c.solver_level, c.level_f64
    );
    assert!(
        c.level <= Q::one(),
        "level {} above the true limit 1",
        c.level
    );
    assert!(c.level_f64 > 0.999, "level {} not close to 1", c.level_f64);
}

#[test]
fn decoupled_cubic_pair_with_known_region() {
    // x_i' = -x_i + x_i^3: the exact region of attraction is the open square (-1, 1)^2; the
    // largest disc {x1^2 + x2^2 < rho} inside it, and the level of V = |x|^2, is rho = 1.
    let f = vec![
        poly(2, &[(&[1, 0], -1), (&[3, 0], 1)]),
        poly(2, &[(&[0, 1], -1), (&[0, 3], 1)]),
    ];
    let v = poly(2, &[(&[2, 0], 1), (&[0, 2], 1)]);
    let out = roa::max_level(&f, &v, 2).unwrap();
    let c = level_of(&out);
    eprintln!(
        "decoupled: solver {} reported {}",
        c.solver_level, c.level_f64
    );
    assert!(c.level <= Q::one());
    assert!(c.level_f64 > 0.99, "{}", c.level_f64);
    assert!((ray_level(&f, &v) - 1.0).abs() < 1e-9);
}

#[test]
fn reversed_van_der_pol_quadratic_v() {
    let f = vdp_reversed();
    let v = vdp_v();
    // The linearization's P is what the hand solution says.
    let a = roa::linear_part(&f);
    let p = DMatrix::from_row_slice(2, 2, &[1.5, -0.5, -0.5, 1.0]);
    assert!((a.transpose() * &p + &p * &a + DMatrix::identity(2, 2)).amax() < 1e-15);
    let truth = ray_level(&f, &v);
    let out = roa::max_level(&f, &v, 4).unwrap();
    let c = level_of(&out);
    eprintln!(
        "vdp: true {truth} solver {} reported {} (m {}, grams {:?}, solve {:.4}s, validate {:.4}s)",
        c.solver_level, c.level_f64, c.m, c.gram_sizes, c.timing.solve, c.timing.validate
    );
    assert!(
        c.level_f64 <= truth,
        "level {} above the true limit {truth}",
        c.level_f64
    );
    assert!(
        c.level_f64 > 0.97 * truth,
        "level {} far below {truth}",
        c.level_f64
    );
    assert_decreasing_below(&f, &v, c.level_f64, 1);
}

#[test]
fn searched_v_for_van_der_pol_is_validated_and_sound() {
    let f = vdp_reversed();
    let spec = RoaSpec {
        lyapunov: None,
        lyapunov_degree: 2,
        multiplier_degree: 4,
        equilibrium: vec![],
    };
    let rep = roa::roa(
        &f,
        &spec,
        &RunConfig {
            quick: true,
            ..RunConfig::default()
        },
    )
    .unwrap();
    let c = level_of(&rep.outcome);
    eprintln!(
        "search: levels {:?} final {} V {:?}",
        rep.search_levels, c.level_f64, rep.v
    );
    assert!(rep.positivity.is_ok());
    assert_decreasing_below(&f, &rep.v, c.level_f64, 2);
}

#[test]
fn roa_claim_carries_the_evidence_keys() {
    let f = vdp_reversed();
    let spec = RoaSpec {
        lyapunov: Some(vdp_v()),
        lyapunov_degree: 2,
        multiplier_degree: 4,
        equilibrium: vec![],
    };
    let names = vec!["x1".to_string(), "x2".to_string()];
    let claim = roa::roa_claim(&f, &names, &spec, &RunConfig::default()).unwrap();
    assert_eq!(claim.id, "lyapunov.roa");
    assert_eq!(claim.verdict, Verdict::Holds);
    for key in ["V", "level", "validation"] {
        assert!(!claim.evidence[key].is_null(), "missing {key}");
    }
    eprintln!("{}", claim.evidence);
}

#[test]
fn shifted_equilibrium_gives_the_same_level() {
    // x' = -(x - 1) + (x - 1)^3 about x_e = 1 is the scalar cubic.
    let x = Poly::var(1, 0);
    let d = &x - &Poly::constant(1, q(1));
    let f = vec![&d.pow(3) - &d];
    let spec = RoaSpec {
        lyapunov: Some(d.mul(&d)),
        lyapunov_degree: 2,
        multiplier_degree: 2,
        equilibrium: vec![1.0],
    };
    let rep = roa::roa(&f, &spec, &RunConfig::default()).unwrap();
    let c = level_of(&rep.outcome);
    assert!(c.level <= Q::one() && c.level_f64 > 0.999);
}

#[test]
fn unstable_origin_gets_no_level() {
    // x' = x + x^3 with V = x^2: V' > 0 everywhere except 0; nothing may be certified.
    let f = vec![poly(1, &[(&[1], 1), (&[3], 1)])];
    let v = poly(1, &[(&[2], 1)]);
    assert!(matches!(
        roa::max_level(&f, &v, 2).unwrap(),
        LevelOutcome::Inconclusive(_)
    ));
}

// ---------------------------------------------------------------------------------------------
// Linear systems: property tests.
// ---------------------------------------------------------------------------------------------

fn spectral_abscissa(a: &DMatrix<f64>) -> f64 {
    a.complex_eigenvalues()
        .iter()
        .map(|z| z.re)
        .fold(f64::NEG_INFINITY, f64::max)
}

fn matrix(n: usize, vals: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |i, j| vals[i * n + j])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// A random matrix shifted to spectral abscissa -0.05 (numerically; the true abscissa of
    /// the f64 matrix is within ~1e-13 of it) is certified, and the certificate is validated.
    #[test]
    fn hurwitz_matrices_are_certified(n in 2usize..6, vals in prop::collection::vec(-2.0f64..2.0, 25)) {
        let m = matrix(n, &vals);
        let a = &m - DMatrix::identity(n, n) * (spectral_abscissa(&m) + 0.05);
        let out = linear::certify(&a, 0.0).unwrap();
        let c = out.certificate();
        prop_assert!(c.is_some(), "not certified: {:?}", out);
        prop_assert!(c.unwrap().min_pivot_lyap > 0.0);
    }

    /// Matrices with an eigenvalue of real part >= 0 are never certified: shifted to abscissa
    /// +1e-9 (well above the ~1e-13 error of the shift), or exactly 0 / +1e-9 on the diagonal
    /// of a triangular matrix conjugated by a permutation (exact in f64).
    #[test]
    fn unstable_matrices_are_never_certified(n in 2usize..6, vals in prop::collection::vec(-2.0f64..2.0, 25), perm in 0usize..120, zero in any::<bool>()) {
        let m = matrix(n, &vals);
        let a = &m - DMatrix::identity(n, n) * (spectral_abscissa(&m) - 1e-9);
        prop_assert!(linear::certify(&a, 0.0).unwrap().certificate().is_none());
        // Triangular with diagonal (-1, -1, ..., 0 or 1e-9), then P^T T P.
        let mut t = DMatrix::from_fn(n, n, |i, j| if i < j { vals[i * n + j] } else if i == j { -1.0 } else { 0.0 });
        t[(n - 1, n - 1)] = if zero { 0.0 } else { 1e-9 };
        let mut idx: Vec<usize> = (0..n).collect();
        let mut k = perm;
        for i in (1..n).rev() { idx.swap(i, k % (i + 1)); k /= i + 1; }
        let b = DMatrix::from_fn(n, n, |i, j| t[(idx[i], idx[j])]);
        let out = linear::certify(&b, 0.0).unwrap();
        prop_assert!(matches!(out, LinearOutcome::Inconclusive(_)));
    }
}

#[test]
fn validated_p_is_exact_rational() {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -2.0]);
    let out = linear::certify(&a, 0.0).unwrap();
    let c = out.certificate().unwrap();
    // Each entry of P is a multiple of 2^-30.
    for row in &c.p_exact {
        for e in row {
            let scaled = e * Q::from_integer(num_bigint::BigInt::one() << 30);
            assert!(scaled.is_integer());
            assert!(scaled.to_f64().is_some());
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Model files with a [roa] section.
// ---------------------------------------------------------------------------------------------

fn model_path(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(name)
}

#[test]
fn vdp_model_file_gives_the_validated_level() {
    let model = nlcheck::model_file::load(&model_path("vdp-reversed.toml")).unwrap();
    let t = std::time::Instant::now();
    let claim = nlcheck::lyapunov::model::roa_claim_for_model(&model, &RunConfig::default())
        .unwrap()
        .expect("[roa] section");
    eprintln!("vdp model: {:?}", t.elapsed());
    assert_eq!(claim.verdict, Verdict::Holds);
    let level = claim.evidence["level"].as_f64().unwrap();
    assert!(level <= 2.304_477_565 && level > 2.30, "{level}");
}

#[test]
fn model_files_with_roa_sections_verify() {
    for (name, truth) in [
        ("cubic-pair.toml", Some(1.0)),
        ("vdp-reversed-search.toml", None),
    ] {
        let model = nlcheck::model_file::load(&model_path(name)).unwrap();
        let cfg = RunConfig {
            quick: true,
            ..RunConfig::default()
        };
        let claim = nlcheck::lyapunov::model::roa_claim_for_model(&model, &cfg)
            .unwrap()
            .unwrap();
        assert_eq!(claim.verdict, Verdict::Holds, "{name}: {}", claim.method);
        if let Some(t) = truth {
            let level = claim.evidence["level"].as_f64().unwrap();
            assert!(level <= t && level > 0.99 * t, "{name}: {level}");
        }
    }
}

#[test]
fn non_polynomial_dynamics_are_refused() {
    use nlcheck::expr::Expr;
    use nlcheck::scalar::Scalar;
    // sin(x0) is not a polynomial: the conversion refuses it (the model-file parser refuses
    // such a [roa] section with exit status 2 before this).
    let e = Expr::var(0).sin();
    assert!(nlcheck::lyapunov::model::poly_from_expr(&e, 1, &[]).is_err());
    let src = "name = \"p\"\nstates = [\"x\"]\ninputs = []\ndynamics = [\"-sin(x)\"]\n[roa]\nmultiplier_degree = 2\n";
    let err = nlcheck::model_file::parse(src, "p.toml").unwrap_err();
    assert_eq!(err.exit_code(), 2);
}

#[test]
fn falsifier_solver_level_above_the_truth_never_validates() {
    // For x' = -x + x^3, V = x^2 the true limit is exactly 1, and Clarabel's optimum lands a
    // little above it (1.0000000007 with 0.11.1): taken as a certificate it would be wrong.
    // Forcing exact validation at that level (rounded up to a dyadic) must fail; a level just
    // below 1 validates.
    let f = vec![poly(1, &[(&[1], -1), (&[3], 1)])];
    let v = poly(1, &[(&[2], 1)]);
    let c = match roa::max_level(&f, &v, 2).unwrap() {
        LevelOutcome::Validated(c) => c,
        LevelOutcome::Inconclusive(w) => panic!("{w}"),
    };
    let above = Q::one() + Q::new(num_bigint::BigInt::one(), num_bigint::BigInt::one() << 30);
    let raw = nlcheck::lyapunov::exact::round_dyadic(c.solver_level, 30).unwrap();
    let forced = if raw > Q::one() { raw } else { above };
    assert!(roa::certify_level(&f, &v, 2, &forced).unwrap().is_err());
    let below = Q::new(999.into(), 1000.into());
    assert!(roa::certify_level(&f, &v, 2, &below).unwrap().is_ok());
    // Same for reversed Van der Pol: a level 1e-6 above the ray computation's limit fails.
    let truth = ray_level(&vdp_reversed(), &vdp_v());
    let over = nlcheck::lyapunov::exact::round_dyadic(truth + 1e-6, 30).unwrap();
    assert!(
        roa::certify_level(&vdp_reversed(), &vdp_v(), 4, &over)
            .unwrap()
            .is_err()
    );
}

// ---------------------------------------------------------------------------------------------
// Conditioning, any solver status, the growing V search (issue 13).
// ---------------------------------------------------------------------------------------------

/// `p` compiled to f64 terms (test-side evaluator, shares nothing with the library's).
fn compile(p: &Poly) -> Vec<(Vec<u32>, f64)> {
    p.terms()
        .iter()
        .map(|(e, c)| (e.clone(), c.to_f64().unwrap()))
        .collect()
}

fn ev(t: &[(Vec<u32>, f64)], x: &[f64]) -> f64 {
    t.iter()
        .map(|(e, c)| {
            c * e
                .iter()
                .zip(x)
                .map(|(&k, &v)| v.powi(k as i32))
                .product::<f64>()
        })
        .sum()
}

/// The true level of a V for a planar field by rays, for any degrees: on each ray, the first
/// radius where `V'` turns non-negative (log scan from `r_lo`, then bisection); the level is
/// the least V there. Dense angles, then golden-section refinement around the best one.
fn ray_level_general(f: &[Poly], v: &Poly, r_lo: f64, r_hi: f64) -> f64 {
    let (vt, vdt) = (compile(v), compile(&v.lie(f)));
    let on_ray = |th: f64| {
        let u = [th.cos(), th.sin()];
        let at = |r: f64| ev(&vdt, &[r * u[0], r * u[1]]);
        let steps = 3000;
        let ratio = (r_hi / r_lo).powf(1.0 / steps as f64);
        let mut r = r_lo;
        for _ in 0..steps {
            let r2 = r * ratio;
            if at(r2) >= 0.0 {
                let (mut a, mut b) = (r, r2);
                for _ in 0..80 {
                    let m = 0.5 * (a + b);
                    if at(m) >= 0.0 { b = m } else { a = m }
                }
                return ev(&vt, &[b * u[0], b * u[1]]);
            }
            r = r2;
        }
        f64::INFINITY
    };
    let n = 4000;
    let (mut best, mut arg) = (f64::INFINITY, 0.0);
    for k in 0..n {
        let th = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
        let l = on_ray(th);
        if l < best {
            best = l;
            arg = th;
        }
    }
    let h = 2.0 * std::f64::consts::PI / n as f64;
    let (mut a, mut b) = (arg - h, arg + h);
    for _ in 0..60 {
        let m1 = a + (b - a) * 0.381_966;
        let m2 = a + (b - a) * 0.618_034;
        if on_ray(m1) < on_ray(m2) {
            b = m2
        } else {
            a = m1
        }
    }
    best.min(on_ray(0.5 * (a + b)))
}

#[test]
fn general_ray_level_agrees_with_the_quadratic_one() {
    let (f, v) = (vdp_reversed(), vdp_v());
    let a = ray_level(&f, &v);
    let b = ray_level_general(&f, &v, 1e-3, 100.0);
    assert!((a - b).abs() < 1e-7 * a, "{a} vs {b}");
}

/// Independent check of a certificate: V' < 0 at sampled states of `{V < level}` in the box.
fn sampled_decrease(f: &[Poly], v: &Poly, level: f64, half: f64, seed: u64) -> usize {
    let (vt, vdt) = (compile(v), compile(&v.lie(f)));
    let mut rng = nlcheck::rng::Rng::new(seed, 11);
    let n = f.len();
    let mut inside = 0;
    for _ in 0..40_000 {
        let x: Vec<f64> = (0..n).map(|_| rng.range(-half, half)).collect();
        let vx = ev(&vt, &x);
        if vx < level && x.iter().any(|c| c.abs() > 1e-3 * half) {
            inside += 1;
            assert!(ev(&vdt, &x) < 0.0, "V' >= 0 at {x:?}, V = {vx} < {level}");
        }
    }
    inside
}

/// Degree-7 dynamics with coefficients in the tens: x1' = -10 x1 + 20 x2 + 40 x1^7 + 30 x1 x2^6,
/// x2' = -20 x1 - 10 x2 + 60 x2^7 + 20 x1^6 x2, V = x1^2 + x2^2 (V' = -20 |x|^2 + degree-8
/// terms). The level is known by rays only.
fn large_coefficients() -> (Vec<Poly>, Poly) {
    let f = vec![
        poly(
            2,
            &[(&[1, 0], -10), (&[0, 1], 20), (&[7, 0], 40), (&[1, 6], 30)],
        ),
        poly(
            2,
            &[(&[1, 0], -20), (&[0, 1], -10), (&[0, 7], 60), (&[6, 1], 20)],
        ),
    ];
    (f, poly(2, &[(&[2, 0], 1), (&[0, 2], 1)]))
}

#[test]
fn large_coefficient_degree_seven_level_is_sound_and_close() {
    let (f, v) = large_coefficients();
    let truth = ray_level_general(&f, &v, 1e-4, 10.0);
    let c = level_of(&roa::max_level(&f, &v, 2).unwrap()).clone();
    eprintln!(
        "degree 7: truth {truth} level {} (solver {} {}, bisection {}, scaling {:?})",
        c.level_f64, c.solver_level, c.solver_status, c.bisection_steps, c.scaling
    );
    assert!(
        c.level_f64 <= truth,
        "certified {} above the truth {truth}",
        c.level_f64
    );
    assert!(
        c.level_f64 > 0.95 * truth,
        "certified {} far below {truth}",
        c.level_f64
    );
    assert!(sampled_decrease(&f, &v, c.level_f64, 1.0, 5) > 100);
}

#[test]
fn falsifier_small_true_level() {
    // x_i' = -x_i + 100 x_i^3, V = |x|^2: V' = -2 sum x_i^2 (1 - 100 x_i^2) and the true level
    // is exactly 1/100 (on the axes). A certified level above 1/100 fails the test.
    let f = vec![
        poly(2, &[(&[1, 0], -1), (&[3, 0], 100)]),
        poly(2, &[(&[0, 1], -1), (&[0, 3], 100)]),
    ];
    let v = poly(2, &[(&[2, 0], 1), (&[0, 2], 1)]);
    let c = level_of(&roa::max_level(&f, &v, 2).unwrap()).clone();
    let truth = Q::new(1.into(), 100.into());
    eprintln!("small level: {} ({})", c.level_f64, c.solver_status);
    assert!(c.level <= truth, "certified {} above 1/100", c.level);
    assert!(c.level_f64 > 0.0099, "{}", c.level_f64);
    let over = &truth * Q::new(1_000_001.into(), 1_000_000.into());
    assert!(roa::certify_level(&f, &v, 2, &over).unwrap().is_err());
    assert!((ray_level_general(&f, &v, 1e-5, 1.0) - 0.01).abs() < 1e-9);
}

#[test]
fn units_do_not_change_the_validated_level() {
    // x -> 1000 x (and 1e-3 x): the level of the transformed V must be the same number (up
    // to the bisection/back-off tolerance), the verdict the same.
    let (f, v) = (vdp_reversed(), vdp_v());
    let base = level_of(&roa::max_level(&f, &v, 4).unwrap()).level_f64;
    for k in [10i32, -10] {
        // x = 2^k z: f_z(z) = 2^-k f(2^k z), V_z(z) = V(2^k z).
        let sc = nlcheck::lyapunov::scale::Scaling {
            state: vec![k, k],
            v: 0,
            time: 0,
        };
        let (fz, vz) = (sc.field(&f), sc.v(&v));
        let c = level_of(&roa::max_level(&fz, &vz, 4).unwrap()).level_f64;
        assert!((c - base).abs() < 1e-3 * base, "2^{k}: {c} vs {base}");
    }
}

/// The area enclosed by the limit cycle of the reversed Van der Pol oscillator: the stable
/// cycle of x1' = x2, x2' = -x1 + (1 - x1^2) x2 (time reversed), by RK4 and the shoelace rule.
fn vdp_cycle_area() -> f64 {
    let g = |x: [f64; 2]| [x[1], -x[0] + (1.0 - x[0] * x[0]) * x[1]];
    let step = |x: [f64; 2], h: f64| {
        let k1 = g(x);
        let k2 = g([x[0] + 0.5 * h * k1[0], x[1] + 0.5 * h * k1[1]]);
        let k3 = g([x[0] + 0.5 * h * k2[0], x[1] + 0.5 * h * k2[1]]);
        let k4 = g([x[0] + h * k3[0], x[1] + h * k3[1]]);
        [
            x[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            x[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        ]
    };
    let h = 1e-4;
    let mut x = [2.0, 0.0];
    for _ in 0..(60.0 / h) as usize {
        x = step(x, h);
    }
    // One turn: from an upward crossing of x2 = 0 to the next.
    while !(x[1] < 0.0 && step(x, h)[1] >= 0.0) {
        x = step(x, h);
    }
    x = step(x, h);
    let start = x;
    let mut area = 0.0;
    let mut prev = x;
    loop {
        x = step(x, h);
        area += prev[0] * x[1] - x[0] * prev[1];
        if prev[1] < 0.0 && x[1] >= 0.0 && x[0] * start[0] > 0.0 {
            break;
        }
        prev = x;
    }
    (0.5 * area).abs()
}

fn grown(deg: u32, mult: u32) -> roa::RoaReport {
    let spec = RoaSpec {
        lyapunov: None,
        lyapunov_degree: deg,
        multiplier_degree: mult,
        equilibrium: vec![],
    };
    roa::roa(&vdp_reversed(), &spec, &RunConfig::default()).unwrap()
}

#[test]
fn vdp_region_grows_with_the_degree_of_v() {
    let truth = vdp_cycle_area();
    assert!((truth - 13.72).abs() < 0.01, "cycle area {truth}");
    let mut prev = 0.0;
    let mut areas = vec![];
    for (deg, mult) in [(2, 4), (4, 4), (6, 6)] {
        let t = std::time::Instant::now();
        let rep = grown(deg, mult);
        let c = level_of(&rep.outcome).clone();
        let vol = rep.volume.clone().expect("volume").value;
        eprintln!(
            "degree {deg}: level {} area {vol:.3} ({:.1}% of {truth:.3}) in {:?}; stop: {}; history {:?}",
            c.level_f64,
            100.0 * vol / truth,
            t.elapsed(),
            rep.search_stop,
            rep.search_history
        );
        assert!(rep.positivity.is_ok());
        assert!(sampled_decrease(&vdp_reversed(), &rep.v, c.level_f64, 3.0, deg as u64) > 100);
        assert!(vol >= prev, "degree {deg}: area {vol} below {prev}");
        assert!(vol < truth, "certified area {vol} above the true {truth}");
        prev = vol;
        areas.push(vol);
    }
    assert!(areas[1] > areas[0] * 1.05, "{areas:?}");
    assert!(
        areas[2] > 0.75 * truth,
        "degree 6 certifies {:.1}%",
        100.0 * areas[2] / truth
    );
}
