//! Lyapunov analyses of the averaged closed loop (Sec. 4): `lyapunov.averaged` (a validated
//! quadratic certificate for (9)) and `gain-region.averaged` (the constants 2 of the law (5)
//! made parameters: the exact stability region of the averaged system and the boxes certified
//! by SDP).
//!
//! Both run on one closed loop, [`averaged_loop`]: the reduced loop (7) derived from model (3)
//! and law (5) ([`crate::models::x4_flyer::tv_law::TvLaw::reduced_loop`]: `alpha = alpha_d`, to
//! first order in `beta` at 0, `beta = beta_d`) with the law's constants as parameters. The
//! averaged matrix comes from the generic `averaged.hurwitz` analysis
//! ([`crate::analyses::periodic::averaged`]), the region from the generic `gain-region` analysis
//! of an averaged loop; what is printed, (9), is only compared.

use crate::analyses::periodic::{self as an, GainFamily};
use crate::closed_loop::ClosedLoop;
use crate::config::RunConfig;
use crate::lyapunov::linear::{self, QuadraticCertificate};
use crate::model_file::GainRange;
use crate::models::x4_flyer::X4Params;
use crate::models::x4_flyer::tv_law::TvLaw;
use crate::results::{
    Analysis, Block, Figure, Part, Plot, RegionKind, RegionPlot, Series, SeriesStyle, display,
    math, para, text,
};
use crate::rng::Rng;
use nalgebra::DMatrix;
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

/// The reduced loop (7) with the constants `(A, K, B)` of law (5) as parameters
/// ([`TvLaw::reduced_loop`], small angle) and gains `A`, `B` over `[-3, 5]` each (`K` stays 2):
/// the loop the generic `averaged.hurwitz` and `gain-region` analyses take. `eps` does not
/// enter the average (the field depends on time only through `t/eps`).
pub fn averaged_loop(p: &X4Params) -> ClosedLoop {
    let law = TvLaw {
        params: *p,
        k1: 0.0,
        k2: 0.0,
        eps: 1.0,
    };
    let mut cl = law.reduced_loop(true);
    let (lo, hi) = GAIN_BOX;
    cl.gains = ["A", "B"]
        .iter()
        .zip([1, 3])
        .map(|(n, param)| GainRange {
            name: n.to_string(),
            param,
            low: lo,
            high: hi,
        })
        .collect();
    cl
}

/// The range of each of the gains `A`, `B` of `gain-region.averaged`.
const GAIN_BOX: (f64, f64) = (-3.0, 5.0);

/// The average over one period of the loop's field at `x` (trapezoidal rule, `nodes` nodes).
fn averaged_field(cl: &ClosedLoop, p: &[f64], x: &[f64], nodes: usize) -> Vec<f64> {
    let period = cl.period_at(p).unwrap_or(f64::NAN);
    let (mut regs, mut out) = (Vec::new(), vec![0.0; cl.n()]);
    let mut acc = vec![0.0; cl.n()];
    for k in 0..nodes {
        cl.eval_f64(x, period * k as f64 / nodes as f64, p, &mut regs, &mut out);
        for (a, o) in acc.iter_mut().zip(&out) {
            *a += o / nodes as f64;
        }
    }
    acc
}

/// The matrix of the average at the origin by the generic `averaged.hurwitz` analysis, and
/// the largest deviation `|f(X) - A X|` of the averaged field at `samples` random unit states
/// (0 for a linear field up to rounding).
///
/// # Errors
/// The generic analysis found no Jacobian of the average.
pub fn averaged_matrix(
    cl: &ClosedLoop,
    p: &[f64],
    rng: &mut Rng,
    samples: usize,
) -> crate::Result<(DMatrix<f64>, f64)> {
    let avg = an::averaged(cl, p).map_err(crate::Error::Internal)?;
    let n = cl.n();
    let a = DMatrix::from_fn(n, n, |i, j| avg.spectrum.a[i][j]);
    let mut worst: f64 = 0.0;
    for _ in 0..samples {
        let v = rng.unit_vector(n);
        let f = averaged_field(cl, p, &v, avg.nodes);
        let ax = &a * nalgebra::DVector::from_column_slice(&v);
        let dev = (0..n).map(|i| (f[i] - ax[i]).abs()).fold(0.0, f64::max);
        worst = worst.max(dev);
    }
    Ok((a, worst))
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
    let (a, fig) = gain_region(&p, cfg)?;
    part.analyses.push(a);
    part.figures.push(fig);
    Ok(part)
}

fn averaged_certificate(p: &X4Params, cfg: &RunConfig, rng: &mut Rng) -> crate::Result<Analysis> {
    let cl = averaged_loop(p);
    let samples = cfg.pick(200, 20);
    let (a, lin_dev) = averaged_matrix(&cl, &cl.nominal, rng, samples)?;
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
             (trapezoidal rule, exact for this trigonometric polynomial) by the generic \
             averaged.hurwitz analysis of that closed loop. Its matrix:",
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

fn gain_region(p: &X4Params, cfg: &RunConfig) -> crate::Result<(Analysis, Figure)> {
    let cl = averaged_loop(p);
    let g = an::gain_region(&cl, GainFamily::Averaged, cfg)?
        .ok_or_else(|| crate::Error::Internal("the averaged loop has gains".into()))?;
    let feedback = cl.nominal[2];
    let (lo, hi) = GAIN_BOX;
    let kind_boxes =
        |v: &[an::GainBox], kind: RegionKind| -> Vec<(f64, f64, f64, f64, RegionKind)> {
            v.iter()
                .map(|b| (b.low["A"], b.high["A"], b.low["B"], b.high["B"], kind))
                .collect()
        };
    let mut boxes = kind_boxes(&g.boxes, RegionKind::Certified);
    boxes.extend(kind_boxes(&g.rejected, RegionKind::Rejected));
    boxes.extend(kind_boxes(&g.undecided, RegionKind::Undecided));
    let paper_constants_certified = g.boxes.iter().any(|b| {
        (b.low["A"]..=b.high["A"]).contains(&printed::AMPLITUDE)
            && (b.low["B"]..=b.high["B"]).contains(&printed::BETA_GAIN)
    });
    let evidence = json!({
        "parameters": ["A (amplitude constant of alpha_d)", "B (constant of beta_d)"],
        "fixed": { "K (feedback constant of alpha_d)": feedback },
        "rectangle": { "low": [lo, lo], "high": [hi, hi] },
        "method": g.method,
        "boxes_certified": g.boxes.len(),
        "boxes_rejected": g.rejected.len(),
        "boxes_undecided": g.undecided.len(),
        "boxes": g.boxes,
        "certified_fraction": g.certified_fraction,
        "exact_grid_points": g.cells.len(),
        "exact_stable_fraction": g.stable_fraction,
        "boundary_points": g.boundary.len(),
        "paper_constants_certified": paper_constants_certified,
    });
    let summary = format!(
        "averaged law with constants (A, K={feedback}, B) in place of 2: {:.1}% of [{lo}, {hi}]^2 \
         certified by common quadratic Lyapunov functions on {} boxes; exact (Routh-Hurwitz) \
         stable fraction on a grid of {} points {:.1}%",
        100.0 * g.certified_fraction,
        g.boxes.len(),
        g.cells.len(),
        100.0 * g.stable_fraction
    );
    let fig_name = "gain-region-averaged".to_string();
    let details = vec![
        para(
            "The three constants 2 of the law (5) become A (dither amplitude in alpha_d), K \
             (feedback on y + y1 in alpha_d) and B (in beta_d); K stays 2. The reduced loop (7) with \
             these constants as parameters goes through the generic gain-region analysis of an \
             averaged loop:",
        ),
        display(
            "\\alpha_d = A m \\rho \\sin(t/\\varepsilon) - K m (y + y_1), \\quad \\beta_d = -B \\frac{\\sin(t/\\varepsilon)}{\\rho}(x + x_1)",
        ),
        para(format!("Method: {}.", g.method)),
        para(
            "Boxes are halved until certified, until every vertex and the centre is exactly \
             unstable (rejected), or down to the finest level (undecided). Boxes touching the exact \
             boundary can never be certified: a certificate needs strict stability on the closed box.",
        ),
        Block::Figure(fig_name.clone()),
    ];
    let plot = RegionPlot {
        title: "Averaged system: certified gain boxes and exact stability boundary".into(),
        x_label: "A (amplitude constant) [-]".into(),
        y_label: "B (beta_d constant) [-]".into(),
        boxes,
        curves: vec![
            Series {
                label: "exact boundary (Routh-Hurwitz)".into(),
                points: g.boundary.iter().map(|b| (b[0], b[1])).collect(),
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
        caption: "Boxes of (A, B) certified by one exactly validated quadratic Lyapunov function each \
             (green), rejected (all vertices and centre exactly unstable) or undecided at the finest \
             level; points: the exact boundary of the averaged system's stability region."
            .into(),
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
        let mut cl = averaged_loop(&X4Params::default());
        cl.nominal = vec![1.0, 3.0, 1.5, 0.5];
        let mut rng = Rng::new(1, 0);
        let (a, dev) = averaged_matrix(&cl, &cl.nominal, &mut rng, 20).unwrap();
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
        // Exact region (hand derivation): A B > 0 (two quadrants of [-3,5]^2, 34/64 of its
        // area). The quick grid is -3, -2, ..., 5 on each axis: 3 x 3 + 5 x 5 = 34 of its 81
        // points have A B > 0 (the axes A = 0, B = 0 are on the boundary, not stable).
        let f = region["exact_stable_fraction"].as_f64().unwrap();
        assert!((f - 34.0 / 81.0).abs() < 1e-12, "{f}");
    }
}
