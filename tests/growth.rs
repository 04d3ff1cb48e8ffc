//! The renormalised-iteration growth rate against known answers: linear maps of known spectral
//! radius (real and complex dominant eigenvalues, non-normal), homogeneous maps conjugate to a
//! linear one by a dilation-compatible change of coordinates (same rate), a weight-0 component
//! carried along, the per-time rate, and the input errors.

use nalgebra::{DMatrix, DVector};
use nlcheck::rng::Rng;
use nlcheck::sim::growth::{
    GrowthError, GrowthOptions, dilate, growth_rate, homogeneous_norm, sphere_starts,
};

type Never = std::convert::Infallible;

/// `S D S^-1` with `D` block-diagonal: a rotation-scaling `r R(theta)` and real entries.
fn conjugated(r: f64, theta: f64, reals: &[f64]) -> DMatrix<f64> {
    let n = 2 + reals.len();
    let mut d = DMatrix::<f64>::zeros(n, n);
    d[(0, 0)] = r * theta.cos();
    d[(0, 1)] = -r * theta.sin();
    d[(1, 0)] = r * theta.sin();
    d[(1, 1)] = r * theta.cos();
    for (k, &l) in reals.iter().enumerate() {
        d[(2 + k, 2 + k)] = l;
    }
    // a fixed, well-conditioned but far from orthogonal S
    let s = DMatrix::<f64>::from_fn(n, n, |i, j| {
        if i == j {
            2.0
        } else {
            ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.5
        }
    });
    let si = s.clone().try_inverse().expect("S invertible");
    &s * d * si
}

fn linear_map(a: DMatrix<f64>) -> impl Fn(&[f64]) -> Result<Vec<f64>, Never> + Sync {
    move |x: &[f64]| {
        Ok((&a * DVector::from_column_slice(x))
            .iter()
            .copied()
            .collect())
    }
}

fn starts(weights: &[f64], n: usize, seed: u64) -> Vec<Vec<f64>> {
    let zero_box = vec![1.0; weights.len()];
    sphere_starts(weights, &zero_box, n, &mut Rng::new(seed, 1))
}

/// The estimate of a converged run is accurate to a few `tol` (two estimates a quarter of the
/// run apart agree to `tol`; both converge like O(1/k^2)).
const ACCURACY: f64 = 5e-4;

#[test]
fn linear_real_dominant_eigenvalue() {
    // eigenvalues 0.5 e^{+-0.7 i}, 0.8, -0.3: spectral radius 0.8
    let a = conjugated(0.5, 0.7, &[0.8, -0.3]);
    let w = [1.0; 4];
    let out = growth_rate(
        linear_map(a),
        &w,
        2.0,
        &starts(&w, 5, 3),
        &GrowthOptions::default(),
    )
    .unwrap();
    assert!(out.converged, "{out:?}");
    assert!(
        (out.rate_per_period - 0.8f64.ln()).abs() < ACCURACY,
        "{out:?}"
    );
    assert!((out.rate_per_time - 0.8f64.ln() / 2.0).abs() < ACCURACY / 2.0);
    assert!(out.spread < 2.0 * ACCURACY, "{}", out.spread);
    assert_eq!(out.starts.len(), 5);
}

#[test]
fn linear_complex_dominant_pair_growing() {
    // dominant pair 1.05 e^{+-1.3 i} (non-normal after conjugation): log r_j oscillates, the
    // rate must still converge to ln 1.05 > 0
    let a = conjugated(1.05, 1.3, &[0.9, 0.2]);
    let w = [1.0; 4];
    let out = growth_rate(
        linear_map(a),
        &w,
        1.0,
        &starts(&w, 4, 5),
        &GrowthOptions::default(),
    )
    .unwrap();
    assert!(out.converged, "{out:?}");
    assert!(
        (out.rate_per_period - 1.05f64.ln()).abs() < ACCURACY,
        "{} vs {}",
        out.rate_per_period,
        1.05f64.ln()
    );
}

#[test]
fn start_in_invariant_subspace_sees_less_and_max_is_reported() {
    // diag(0.9, 0.5): a start on the second axis sees ln 0.5, a generic start ln 0.9
    let a = DMatrix::<f64>::from_diagonal(&DVector::from_vec(vec![0.9, 0.5]));
    let w = [1.0, 1.0];
    let s = vec![vec![0.0, 1.0], vec![0.6, 0.8]];
    let out = growth_rate(linear_map(a), &w, 1.0, &s, &GrowthOptions::default()).unwrap();
    assert!((out.starts[0].rate_per_period - 0.5f64.ln()).abs() < 1e-12);
    assert!((out.rate_per_period - 0.9f64.ln()).abs() < ACCURACY);
    assert!((out.spread - (0.9f64.ln() - 0.5f64.ln())).abs() < ACCURACY);
}

/// `Phi(z) = (z1, sign(z2)|z2|^2 + c z1^2, sign(z3)|z3|^{1/2}, theta)` intertwines the standard
/// dilation of `z in R^3` with weights `(1, 2, 1/2)`, and carries a weight-0 angle `theta`
/// along. `P = Phi o A o Phi^-1` (with `theta -> theta/2 + sin(z1/|z|)`, bounded) commutes with
/// the weighted dilation, and `|P^k(x)|_delta` is equivalent to `|A^k z|`: the same rate.
#[test]
fn homogeneous_conjugate_of_linear_has_its_rate() {
    const C: f64 = 0.7;
    let w = [1.0, 2.0, 0.5, 0.0];
    let a = conjugated(0.95, 0.4, &[0.6]);
    let phi = |z: &DVector<f64>, theta: f64| -> Vec<f64> {
        vec![
            z[0],
            z[1].signum() * z[1] * z[1] + C * z[0] * z[0],
            z[2].signum() * z[2].abs().sqrt(),
            theta,
        ]
    };
    let phi_inv = |x: &[f64]| -> (DVector<f64>, f64) {
        let z1 = x[0];
        let v = x[1] - C * z1 * z1;
        let z2 = v.signum() * v.abs().sqrt();
        let z3 = x[2].signum() * x[2] * x[2];
        (DVector::from_vec(vec![z1, z2, z3]), x[3])
    };
    let map = |x: &[f64]| -> Result<Vec<f64>, Never> {
        let (z, th) = phi_inv(x);
        let zn = &a * &z;
        let th_n = 0.5 * th + (z[0] / z.norm()).sin();
        Ok(phi(&zn, th_n))
    };
    // homogeneity of the constructed map itself (so the test exercises what it claims)
    let x = vec![0.3, -0.2, 0.5, 1.1];
    let lam = 3.7;
    let lhs = map(&dilate(&w, lam, &x)).unwrap();
    let rhs = dilate(&w, lam, &map(&x).unwrap());
    for (l, r) in lhs.iter().zip(&rhs) {
        assert!((l - r).abs() < 1e-12 * (1.0 + r.abs()), "{lhs:?} {rhs:?}");
    }
    assert!(
        (homogeneous_norm(&w, &dilate(&w, lam, &x)) - lam * homogeneous_norm(&w, &x)).abs() < 1e-12
    );

    let out = growth_rate(map, &w, 0.5, &starts(&w, 6, 9), &GrowthOptions::default()).unwrap();
    assert!(out.converged, "{out:?}");
    assert!(
        (out.rate_per_period - 0.95f64.ln()).abs() < ACCURACY,
        "{} vs {}",
        out.rate_per_period,
        0.95f64.ln()
    );
    // the weight-0 component stayed bounded and unscaled
    for s in &out.starts {
        assert!(s.final_point[3].abs() < 3.0);
        assert!((homogeneous_norm(&w, &s.final_point) - 1.0).abs() < 1e-12);
    }
}

#[test]
fn nilpotent_map_collapses_to_minus_infinity() {
    let a = DMatrix::<f64>::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
    let w = [1.0, 1.0];
    let out = growth_rate(
        linear_map(a),
        &w,
        1.0,
        &[vec![0.3, 0.4]],
        &GrowthOptions::default(),
    )
    .unwrap();
    assert!(out.rate_per_period.is_infinite() && out.rate_per_period < 0.0);
    assert_eq!(out.starts[0].periods, 2);
}

#[test]
fn unconverged_run_is_flagged() {
    // identity-like map with a slow drift of the rate: with max_periods = min_periods and an
    // impossible tolerance the run must say it did not converge
    let a = conjugated(1.0, 0.001, &[0.999]);
    let w = [1.0; 3];
    let opts = GrowthOptions {
        min_periods: 8,
        max_periods: 8,
        tol: 1e-300,
        rel_tol: 0.0,
    };
    let out = growth_rate(linear_map(a), &w, 1.0, &starts(&w, 2, 1), &opts).unwrap();
    assert!(!out.converged);
    assert_eq!(out.periods, 8);
}

#[test]
fn input_errors_are_typed() {
    let a = DMatrix::<f64>::identity(2, 2);
    let o = GrowthOptions::default();
    let e = growth_rate(
        linear_map(a.clone()),
        &[0.0, 0.0],
        1.0,
        &[vec![1.0, 0.0]],
        &o,
    );
    assert!(matches!(e, Err(GrowthError::BadWeights(_))));
    let e = growth_rate(
        linear_map(a.clone()),
        &[1.0, 1.0],
        0.0,
        &[vec![1.0, 0.0]],
        &o,
    );
    assert!(matches!(e, Err(GrowthError::BadPeriod(_))));
    let e = growth_rate(
        linear_map(a.clone()),
        &[1.0, 1.0],
        1.0,
        &[vec![0.0, 0.0]],
        &o,
    );
    assert!(matches!(e, Err(GrowthError::ZeroStart(0))));
    let e = growth_rate(linear_map(a.clone()), &[1.0, 1.0], 1.0, &[vec![1.0]], &o);
    assert!(matches!(e, Err(GrowthError::Dimension { .. })));
    let e = growth_rate(linear_map(a), &[1.0, 1.0], 1.0, &[], &o);
    assert!(matches!(e, Err(GrowthError::NoStarts)));
    let bad = |_: &[f64]| -> Result<Vec<f64>, String> { Err("diverged".into()) };
    let e = growth_rate(bad, &[1.0, 1.0], 1.0, &[vec![1.0, 0.0]], &o);
    assert_eq!(
        e.unwrap_err().to_string(),
        "the period map failed at start 0, period 1: diverged"
    );
    let nan = |_: &[f64]| -> Result<Vec<f64>, String> { Ok(vec![f64::NAN, 0.0]) };
    let e = growth_rate(nan, &[1.0, 1.0], 1.0, &[vec![1.0, 0.0]], &o);
    assert!(matches!(
        e,
        Err(GrowthError::NonFinite {
            start: 0,
            period: 1
        })
    ));
}

/// A relative tolerance stops a large rate no later than the absolute one, converged, with an
/// estimate within the relative accuracy asked (a few times `rel_tol` of the rate); a negative
/// or non-finite one is an input error.
#[test]
fn relative_tolerance_stops_large_rates_early() {
    // dominant pair 0.3 e^{+-1.3 i}: rate ln 0.3 = -1.2, log r_j oscillating
    let a = conjugated(0.3, 1.3, &[0.1]);
    let w = [1.0; 3];
    let st = starts(&w, 3, 5);
    let abs = GrowthOptions::default();
    let rel = GrowthOptions {
        rel_tol: 1e-2,
        ..abs
    };
    let full = growth_rate(linear_map(a.clone()), &w, 1.0, &st, &abs).unwrap();
    let quick = growth_rate(linear_map(a.clone()), &w, 1.0, &st, &rel).unwrap();
    assert!(
        quick.converged && quick.periods <= full.periods,
        "{quick:?} {full:?}"
    );
    let want = 0.3f64.ln();
    assert!(
        (quick.rate_per_period - want).abs() < 5e-2 * want.abs(),
        "{quick:?}"
    );
    for bad in [-1e-3, f64::NAN] {
        let o = GrowthOptions {
            rel_tol: bad,
            ..abs
        };
        let r = growth_rate(linear_map(a.clone()), &w, 1.0, &st, &o);
        assert!(matches!(r, Err(GrowthError::BadOptions(_))), "{bad}");
    }
}
