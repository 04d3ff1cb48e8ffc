//! Lyapunov analyses of the averaged closed loop (Sec. 4): `lyapunov.averaged` (a validated
//! quadratic certificate for (9)) and `gain-region.averaged` (the constants 2 of the law (5)
//! made parameters: the exact stability region of the averaged system and the boxes certified
//! by SDP).
//!
//! The averaged system is derived here from the model, not copied from (9): the closed loop (7)
//! is the model (3) ([`crate::models::x4_flyer::augmented`]) with `alpha = alpha_d`, to first
//! order in `beta` at `beta = 0` (the small-angle step from (3) to (6); the first-order term is
//! taken by a dual number), with `beta = beta_d`, the law being the one written in
//! [`crate::models::x4_flyer::tv_law`] (with its constants made parameters). It is averaged over one period of `t/eps` by
//! the trapezoidal rule, and its matrix is read off at the unit vectors; linearity is checked at
//! random states.

use crate::config::RunConfig;
use crate::lyapunov::gain::{self, MultiAffine};
use crate::lyapunov::linear::{self, QuadraticCertificate};
use crate::models::x4_flyer::X4Params;
use crate::models::x4_flyer::tv_law::TvLaw;
use crate::results::{
    Analysis, Block, Figure, Part, Plot, RegionKind, RegionPlot, Series, SeriesStyle, display,
    math, para, text,
};
use crate::rng::Rng;
use nalgebra::{DMatrix, SVector};
use serde_json::json;

/// What the paper prints.
pub mod printed {
    /// The constants of the law (5): `alpha_d = A m rho sin(t/eps) - K m (y + y1)`,
    /// `beta_d = -B sin(t/eps) (x + x1) / rho` with `A = K = B = 2`.
    pub const AMPLITUDE: f64 = 2.0;
    pub const FEEDBACK: f64 = 2.0;
    pub const BETA_GAIN: f64 = 2.0;
    /// The averaged system (9) as a matrix in `(x, x1, y, y1)`.
    pub const AVERAGED_9: [[f64; 4]; 4] = [
        [0.0, 1.0, 0.0, 0.0],
        [-2.0, -2.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [0.0, 0.0, -2.0, -2.0],
    ];
}

/// Constants of the generalized law: `(A, K, B)` as in [`printed`] (the law's own type).
pub use crate::models::x4_flyer::tv_law::LawConstants;

/// Trapezoidal nodes per period. The integrand is a trigonometric polynomial in `t/eps` of
/// degree 2 (products of `sin`), for which the rule with N > 2 nodes is exact; 64 leaves a wide
/// margin and costs nothing.
const AVERAGING_NODES: usize = 64;

/// The closed loop (7) at state `(x, x1, y, y1)` and phase `tau = t/eps`: the law (5) with
/// constants `c`, written once in [`TvLaw`], substituted into model (3) to first order in beta
/// ([`TvLaw::reduced_small_angle_at_phase`]). The gains `k1`, `k2` do not enter the reduced loop
/// and `eps` only through the phase, which is given here.
pub fn closed_loop_7(p: &X4Params, c: &LawConstants, s: &[f64; 4], tau: f64) -> [f64; 4] {
    let law = TvLaw {
        params: *p,
        k1: 0.0,
        k2: 0.0,
        eps: 1.0,
    };
    let h =
        law.reduced_small_angle_at_phase(c, &SVector::<f64, 4>::from_column_slice(s), tau.sin());
    [h[0], h[1], h[2], h[3]]
}

/// The average over one period of [`closed_loop_7`].
pub fn averaged_field(p: &X4Params, c: &LawConstants, s: &[f64; 4]) -> [f64; 4] {
    let mut acc = [0.0; 4];
    for k in 0..AVERAGING_NODES {
        let tau = 2.0 * std::f64::consts::PI * k as f64 / AVERAGING_NODES as f64;
        let h = closed_loop_7(p, c, s, tau);
        for i in 0..4 {
            acc[i] += h[i] / AVERAGING_NODES as f64;
        }
    }
    acc
}

/// The matrix of the averaged field (columns: the field at the unit vectors), and the largest
/// relative deviation `|f(X) - A X| / |X|` at `samples` random states (0 for a linear field).
pub fn averaged_matrix(
    p: &X4Params,
    c: &LawConstants,
    rng: &mut Rng,
    samples: usize,
) -> (DMatrix<f64>, f64) {
    let mut a = DMatrix::zeros(4, 4);
    for j in 0..4 {
        let mut e = [0.0; 4];
        e[j] = 1.0;
        let col = averaged_field(p, c, &e);
        for i in 0..4 {
            a[(i, j)] = col[i];
        }
    }
    let mut worst: f64 = 0.0;
    for _ in 0..samples {
        let v = rng.unit_vector(4);
        let s = [v[0], v[1], v[2], v[3]];
        let f = averaged_field(p, c, &s);
        let ax = &a * nalgebra::DVector::from_column_slice(&s);
        let dev = (0..4).map(|i| (f[i] - ax[i]).abs()).fold(0.0, f64::max);
        worst = worst.max(dev);
    }
    (a, worst)
}

/// Linearity of the averaged field: deviations up to a few hundred ulps of the O(10) entries
/// come from summing 64 rounded samples; anything larger means the average is not linear.
const LINEARITY_TOL: f64 = 1e-12;

fn matrix_json(m: &DMatrix<f64>) -> serde_json::Value {
    json!(
        (0..m.nrows())
            .map(|i| (0..m.ncols()).map(|j| m[(i, j)]).collect::<Vec<_>>())
            .collect::<Vec<_>>()
    )
}

fn matrix_latex(m: &DMatrix<f64>) -> String {
    let rows: Vec<String> = (0..m.nrows())
        .map(|i| {
            (0..m.ncols())
                .map(|j| fmt_num(m[(i, j)]))
                .collect::<Vec<_>>()
                .join(" & ")
        })
        .collect();
    format!(
        "\\begin{{pmatrix}} {} \\end{{pmatrix}}",
        rows.join(" \\\\ ")
    )
}

fn fmt_num(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e6 {
        format!("{}", v as i64)
    } else {
        format!("{v:.5}")
    }
}

/// The analyses of this area.
///
/// # Errors
/// Internal failures of the SDP solver setup.
pub fn part(cfg: &RunConfig) -> crate::Result<Part> {
    let mut part = Part::default();
    let p = X4Params::default();
    let mut rng = Rng::new(cfg.seed, 0x1a9_0001);
    part.analyses.push(averaged_certificate(&p, cfg, &mut rng)?);
    let (an, fig) = gain_region(&p, cfg, &mut rng)?;
    part.analyses.push(an);
    part.figures.push(fig);
    Ok(part)
}

fn averaged_certificate(p: &X4Params, cfg: &RunConfig, rng: &mut Rng) -> crate::Result<Analysis> {
    let c = LawConstants::LAW_5;
    let samples = cfg.pick(200, 20);
    let (a, lin_dev) = averaged_matrix(p, &c, rng, samples);
    let a9 = DMatrix::from_fn(4, 4, |i, j| printed::AVERAGED_9[i][j]);
    let dev_9 = (&a - &a9).amax();
    let eig = a.complex_eigenvalues();
    let abscissa = eig.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max);
    let linear = lin_dev <= LINEARITY_TOL;
    let outcome = if linear {
        linear::best_decay(&a)?
    } else {
        None
    };
    // The printed (9) itself (integer matrix, exact), for comparison.
    let printed_cert = linear::certify(&a9, 0.0)?;
    let mut evidence = json!({
        "A_derived": matrix_json(&a),
        "A_printed_9": matrix_json(&a9),
        "max_abs_derived_minus_printed": dev_9,
        "linearity_samples": samples,
        "linearity_max_deviation": lin_dev,
        "spectral_abscissa_numeric": abscissa,
        "validation": "P rounded to multiples of 2^-30; P > 0 and -(A^T P + P A + 2 a P) > 0 proved by exact rational LDL^T",
        "printed_9_certified": printed_cert.certificate().is_some(),
    });
    if let Some(pc) = printed_cert.certificate() {
        evidence["P_printed_9"] = matrix_json(&pc.p);
    }
    let mut details = vec![
        para(
            "The averaged system is derived from model (3): alpha = alpha_d, beta to first order at 0 \
             (the step from (3) to (6)), beta = beta_d, averaged over one period of t/eps \
             (trapezoidal rule, exact for this trigonometric polynomial). Its matrix:",
        ),
        display(format!("\\bar A = {}", matrix_latex(&a))),
        Block::Para(vec![
            text(format!(
                "Largest entrywise difference from the printed (9): {dev_9:.2e}; "
            )),
            text(format!(
                "deviation from linearity at {samples} random unit states: {lin_dev:.2e}."
            )),
        ]),
    ];
    let summary;
    match &outcome {
        Some(b) => {
            let QuadraticCertificate {
                p: pm,
                decay,
                min_pivot_p,
                min_pivot_lyap,
                ..
            } = &b.best;
            evidence["P"] = matrix_json(pm);
            evidence["decay_rate"] = json!(decay);
            evidence["decay_rate_failed_above"] = json!(b.failed_above);
            evidence["bisection_steps"] = json!(b.steps);
            evidence["min_pivot_P"] = json!(min_pivot_p);
            evidence["min_pivot_lyapunov"] = json!(min_pivot_lyap);
            evidence["validated"] = json!(true);
            summary = format!(
                "validated quadratic certificate V = x^T P x for the averaged system: \
                 V' <= -2 a V with a = {decay:.4} (exact rational check); numeric spectral abscissa {abscissa:.4}"
            );
            details.push(para(
                "A quadratic Lyapunov function found by SDP (Clarabel) and validated in exact \
                 rational arithmetic:",
            ));
            details.push(display(format!("P = {}", matrix_latex(pm))));
            details.push(Block::Para(vec![
                text("It proves "),
                math("\\bar A^T P + P \\bar A + 2 a P \\prec 0"),
                text(format!(
                    " with a = {decay:.4} (bisection; {} failed), so every solution of the averaged \
                     system decays like e^(-a t). The numeric spectral abscissa is {abscissa:.4}.",
                    fmt_num(b.failed_above)
                )),
            ]));
        }
        None => {
            evidence["validated"] = json!(false);
            summary = if linear {
                "inconclusive: no validated quadratic certificate for the averaged system".into()
            } else {
                "inconclusive: the averaged field is not linear, no quadratic certificate attempted"
                    .into()
            };
            details.push(para(summary.clone()));
        }
    }
    Ok(Analysis {
        id: "lyapunov.averaged".into(),
        summary,
        evidence,
        details,
    })
}

fn gain_region(p: &X4Params, cfg: &RunConfig, rng: &mut Rng) -> crate::Result<(Analysis, Figure)> {
    let feedback = printed::FEEDBACK;
    let matrix_at = |k: &[f64]| {
        let c = LawConstants {
            amplitude: k[0],
            feedback,
            beta_gain: k[1],
        };
        // no linearity samples are drawn (0 of them): the generator is never used
        let mut unused = Rng::new(cfg.seed, 0x1a9_0002);
        averaged_matrix(p, &c, &mut unused, 0).0
    };
    let fam = MultiAffine::interpolate(2, matrix_at);
    let (lo, hi) = ([-3.0, -3.0], [5.0, 5.0]);
    let test_pts: Vec<Vec<f64>> = (0..cfg.pick(50, 10))
        .map(|_| vec![rng.range(lo[0], hi[0]), rng.range(lo[1], hi[1])])
        .collect();
    let fit_residual = fam.max_residual(matrix_at, &test_pts);
    // Six halvings resolve the boundary strip to 1/64 of the rectangle (about 9 s); five to
    // 1/32 (about 4 s).
    let depth = cfg.pick(5, 4);
    let sub = gain::subdivide(&fam, &lo, &hi, depth)?;
    let boundary = gain::boundary_points(&fam, lo, hi, cfg.pick(64, 16), 30);
    let grid = cfg.pick(81, 21);
    let cells: Vec<bool> =
        crate::sweep::map_cells(cfg, "gain-region.averaged/exact-grid", grid * grid, |c| {
            let (i, j) = (c / grid, c % grid);
            let k = [
                lo[0] + (hi[0] - lo[0]) * i as f64 / (grid - 1) as f64,
                lo[1] + (hi[1] - lo[1]) * j as f64 / (grid - 1) as f64,
            ];
            gain::stable_at(&fam, &k)
        });
    let stable = cells.iter().filter(|&&s| s).count();
    let count = |kind: RegionKind| sub.boxes.iter().filter(|b| b.kind == kind).count();
    let evidence = json!({
        "parameters": ["A (amplitude constant of alpha_d)", "B (constant of beta_d)"],
        "fixed": { "K (feedback constant of alpha_d)": feedback },
        "rectangle": { "low": lo, "high": hi },
        "multiaffine_fit_max_residual": fit_residual,
        "max_depth": depth,
        "sdps_solved": sub.sdps,
        "boxes_certified": count(RegionKind::Certified),
        "boxes_rejected": count(RegionKind::Rejected),
        "boxes_undecided": count(RegionKind::Undecided),
        "certified_fraction": sub.certified_fraction,
        "exact_grid_points": grid * grid,
        "exact_stable_fraction": stable as f64 / (grid * grid) as f64,
        "boundary_points": boundary.len(),
        "paper_constants_certified": sub.boxes.iter().any(|b| b.kind == RegionKind::Certified
            && b.lo[0] <= printed::AMPLITUDE && printed::AMPLITUDE <= b.hi[0]
            && b.lo[1] <= printed::BETA_GAIN && printed::BETA_GAIN <= b.hi[1]),
    });
    let summary = format!(
        "averaged law with constants (A, K={feedback}, B) in place of 2: {:.1}% of [{}, {}]^2 \
         certified by common quadratic Lyapunov functions on {} boxes; exact (Routh-Hurwitz) \
         stable fraction on a {grid}x{grid} grid {:.1}%",
        100.0 * sub.certified_fraction,
        lo[0],
        hi[0],
        count(RegionKind::Certified),
        100.0 * stable as f64 / (grid * grid) as f64
    );
    let fig_name = "gain-region-averaged".to_string();
    let details = vec![
        para(
            "The three constants 2 of the law (5) become A (dither amplitude in alpha_d), K \
             (feedback on y + y1 in alpha_d) and B (in beta_d); K stays 2. The averaged matrix \
             depends multi-affinely on (A, B) (a product A B appears), interpolated on the unit \
             square and checked at random parameters.",
        ),
        display(
            "\\alpha_d = A m \\rho \\sin(t/\\varepsilon) - K m (y + y_1), \\quad \\beta_d = -B \\frac{\\sin(t/\\varepsilon)}{\\rho}(x + x_1)",
        ),
        para(
            "For multi-affine dependence the Lyapunov derivative is multi-affine in the parameters for \
             fixed P and x, so a common P, validated exactly at the four vertices, certifies the \
             whole box. Boxes are halved until certified, until every vertex and the centre is \
             exactly unstable (rejected), or down to the finest level (undecided). Boxes touching the \
             exact boundary can never be certified: a certificate needs strict stability on the \
             closed box.",
        ),
        Block::Figure(fig_name.clone()),
    ];
    let plot = RegionPlot {
        title: "Averaged system: certified gain boxes and exact stability boundary".into(),
        x_label: "A (amplitude constant) [-]".into(),
        y_label: "B (beta_d constant) [-]".into(),
        boxes: sub
            .boxes
            .iter()
            .map(|b| (b.lo[0], b.hi[0], b.lo[1], b.hi[1], b.kind))
            .collect(),
        curves: vec![
            Series {
                label: "exact boundary (Routh-Hurwitz)".into(),
                points: boundary,
                style: SeriesStyle::Points,
            },
            Series {
                label: "paper's constants (2, 2)".into(),
                points: vec![(printed::AMPLITUDE, printed::BETA_GAIN)],
                style: SeriesStyle::Points,
            },
        ],
    };
    let fig = Figure {
        name: fig_name,
        caption: format!(
            "Boxes of (A, B) certified by one exactly validated quadratic Lyapunov function each \
             (green), rejected (all vertices and centre exactly unstable) or undecided after {depth} \
             halvings; points: the exact boundary of the averaged system's stability region."
        ),
        plot: Plot::Regions(plot),
    };
    Ok((
        Analysis {
            id: "gain-region.averaged".into(),
            summary,
            evidence,
            details,
        },
        fig,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_averaged_matrix_is_linear_and_block_diagonal() {
        // Hand derivation: sin^2 averages to 1/2, sin to 0, so the x-block is
        // [[0,1],[-A B/2, -A B/2]] and the y-block [[0,1],[-K,-K]].
        let c = LawConstants {
            amplitude: 3.0,
            feedback: 1.5,
            beta_gain: 0.5,
        };
        let mut rng = Rng::new(1, 0);
        let (a, dev) = averaged_matrix(&X4Params::default(), &c, &mut rng, 20);
        assert!(dev < LINEARITY_TOL, "{dev}");
        let want = DMatrix::from_row_slice(
            4,
            4,
            &[
                0., 1., 0., 0., -0.75, -0.75, 0., 0., 0., 0., 0., 1., 0., 0., -1.5, -1.5,
            ],
        );
        assert!((&a - &want).amax() < 1e-13, "{a}");
    }

    #[test]
    fn part_runs_quick() {
        let cfg = RunConfig {
            quick: true,
            ..RunConfig::default()
        };
        let part = part(&cfg).unwrap();
        assert_eq!(part.analyses.len(), 2);
        let ev = &part.analyses[0].evidence;
        assert_eq!(ev["validated"], json!(true));
        let region = &part.analyses[1].evidence;
        assert!(region["certified_fraction"].as_f64().unwrap() > 0.2);
        // Exact region (hand derivation): A B > 0, i.e. two quadrants of [-3,5]^2: 34/64 of it.
        let f = region["exact_stable_fraction"].as_f64().unwrap();
        assert!((f - 34.0 / 64.0).abs() < 0.1, "{f}");
    }
}
