//! Sec. 3-4 of the paper: small-time local controllability of system (3)/(4) at the
//! equilibrium, and Brockett's condition (Proposition 1 and its proof).
//!
//! Everything here is derived from [`crate::models::x4_flyer::Augmented`]; what the paper
//! prints is transcribed in [`printed`] and compared with what is derived.

use serde_json::json;

use crate::config::RunConfig;
use crate::controllability::{self, BrockettOutcome, brockett, fmt_num, fmt_vec};
use crate::models::x4_flyer::{AUGMENTED_INPUTS, AUGMENTED_STATES, Augmented, X4Params};
use crate::results::{
    Block, Claim, Figure, LinePlot, Part, Plot, Series, SeriesStyle, Verdict, math, para, text,
};
use crate::system::System;

/// What the paper prints (Sec. 3-4), transcribed; hypotheses, never oracles.
pub mod printed {
    /// The equilibrium of system (3) the paper speaks of: `X = 0`, `U = 0` ("near the
    /// equilibrium"; Sec. 4 calls it the origin).
    pub const EQUILIBRIUM_STATE: [f64; 6] = [0.0; 6];
    pub const EQUILIBRIUM_INPUT: [f64; 2] = [0.0; 2];
    /// Proof of Proposition 1: the points `X_c = (0, 0, 0, 0, 0, eps)`, `eps != 0`, "are not part
    /// of the image set". The direction of these points in `R^6`.
    pub const WITNESS_DIRECTION: [f64; 6] = [0.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    /// Sec. 3 Proposition: "the system (3) is STLC near the equilibrium" (Sussmann's sense).
    pub const STLC_CLAIM: &str = "System (3)/(4) is small-time locally controllable at the equilibrium, in Sussmann's sense.";
}

/// Name of the figure of relative residuals.
pub const FIGURE: &str = "brockett-residuals";

/// The values of `eps` at which the paper's points are tested.
pub const WITNESS_EPS: [f64; 6] = [1e-2, -1e-2, 1e-3, -1e-3, 1e-4, -1e-4];

fn names(z: &[f64]) -> String {
    AUGMENTED_STATES
        .iter()
        .chain(AUGMENTED_INPUTS.iter())
        .zip(z)
        .map(|(n, v)| format!("{n} = {}", fmt_num(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The claims of this area of the paper.
pub fn part(cfg: &RunConfig) -> crate::Result<Part> {
    let sys = Augmented(X4Params::default());
    let x_e = printed::EQUILIBRIUM_STATE.to_vec();
    let u_e = printed::EQUILIBRIUM_INPUT.to_vec();
    controllability::check_equilibrium_of(&sys, &x_e, &u_e)?;
    let lt = controllability::linear_test(&sys, &x_e, &u_e);
    let opts = controllability::brockett_options(cfg);
    let owned = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let b = controllability::decide_brockett(&sys, &x_e, &u_e, &lt, &opts, cfg.seed)
        .with_names(&owned(&AUGMENTED_STATES), &owned(&AUGMENTED_INPUTS));
    let z_e: Vec<f64> = x_e.iter().chain(&u_e).copied().collect();
    let targets: Vec<Vec<f64>> = WITNESS_EPS
        .iter()
        .map(|&e| printed::WITNESS_DIRECTION.iter().map(|w| w * e).collect())
        .collect();
    let tests = brockett::test_points(&sys, &z_e, &targets, &opts, cfg.seed);
    let mut part = Part::default();
    part.claims.push(lie_stlc(&sys, &x_e, &lt, cfg.seed));
    part.claims.push(not_stabilizable(&b, &tests));
    part.claims.push(witness(&b, &tests, &opts));
    part.figures.push(residual_figure(&b, &tests));
    Ok(part)
}

fn lie_stlc(model: &Augmented, x_e: &[f64], lt: &controllability::LinearTest, seed: u64) -> Claim {
    let sys = System::from_dynamics("x4-augmented", &AUGMENTED_STATES, &AUGMENTED_INPUTS, model);
    let o = controllability::stlc_for_system(&sys, x_e, lt, seed);
    let generic = controllability::stlc_claim(&o, sys.n());
    let mut details = vec![Block::Para(vec![
        text("System (3) in the form (4), "),
        math(r"\dot X = f_0(X) + u f_1(X) + \psi f_2(X)"),
        text(format!(
            ", at the equilibrium X = 0, U = 0. Linearization: Kalman rank {} of 6 (so the linear test {}). \
             Brackets of the P. Hall basis on (f0, f1, f2) up to degree {} were derived symbolically from the model \
             and evaluated at X = 0: rank {} of 6.",
            lt.kalman.rank,
            if lt.controllable {
                "decides"
            } else {
                "does not decide"
            },
            o.max_degree,
            o.lie_rank.map_or("-".to_string(), |r| r.to_string()),
        )),
    ])];
    details.extend(generic.details);
    Claim {
        id: "lie.stlc".into(),
        source: "Sec. 3, Proposition".into(),
        statement: printed::STLC_CLAIM.into(),
        verdict: o.verdict,
        method: generic.method,
        evidence: generic.evidence,
        correction: None,
        details,
    }
}

fn not_stabilizable(b: &BrockettOutcome, tests: &[brockett::PointTest]) -> Claim {
    let verdict = match b.verdict {
        Verdict::Fails => Verdict::Holds,
        Verdict::Holds => Verdict::Fails,
        Verdict::Inconclusive => Verdict::Inconclusive,
    };
    let mut details = vec![
        para(
            "Brockett (1983): if x' = f(x, u) is locally asymptotically stabilizable at (x_e, u_e) by a continuous static \
             feedback, the image of every neighbourhood of (x_e, u_e) under (x, u) -> f(x, u) contains a neighbourhood of 0. \
             The claim holds exactly when that condition fails.",
        ),
        para(format!(
            "Brockett's condition for system (3) at X = 0, U = 0: {} ({}).",
            b.verdict.as_str(),
            controllability::brockett_reason(b)
        )),
    ];
    details.extend(
        controllability::brockett_claim(b)
            .details
            .into_iter()
            .skip(1),
    );
    let n_in = tests.iter().filter(|t| t.in_image).count();
    details.push(para(format!(
        "The proof in the paper rests on the points (0,0,0,0,0,eps); {n_in} of the {} tested are in the image \
         (claim brockett.witness). The verdict here rests on the decision above, not on those points.",
        tests.len()
    )));
    details.push(Block::Figure(FIGURE.into()));
    Claim {
        id: "brockett.not-stabilizable".into(),
        source: "Sec. 4, Proposition 1".into(),
        statement: "System (3) cannot be stabilized by a static continuous (smooth) feedback law: Brockett's necessary \
                    condition fails."
            .into(),
        verdict,
        method: format!(
            "Brockett's condition decided on the model (a proof from its structure, its second-order form or an odd \
             leading order; the direction search is evidence): {}.",
            controllability::brockett_reason(b)
        ),
        evidence: controllability::brockett_evidence(b),
        correction: match verdict {
            Verdict::Fails => Some(
                "Brockett's necessary condition holds at the equilibrium, so it does not rule out continuous static \
                 stabilization."
                    .into(),
            ),
            _ => None,
        },
        details,
    }
}

fn witness(
    b: &BrockettOutcome,
    tests: &[brockett::PointTest],
    opts: &brockett::BrockettOptions,
) -> Claim {
    let n_in = tests.iter().filter(|t| t.in_image).count();
    // The direction proved uncovered, with the search's residuals for it when it was searched.
    let uncovered = b.uncovered.as_ref();
    let searched = uncovered.and_then(|w| {
        b.search.as_ref()?.directions.iter().find(|d| {
            d.w.iter()
                .zip(w)
                .map(|(a, c)| (a - c).abs())
                .fold(0.0, f64::max)
                < 1e-9
        })
    });
    let verdict = if n_in > 0 {
        Verdict::Fails
    } else if tests
        .iter()
        .all(|t| t.preimage.relative >= brockett::WITNESS_RHO)
    {
        Verdict::Holds
    } else {
        Verdict::Inconclusive
    };
    let rows = tests
        .iter()
        .map(|t| {
            vec![
                vec![text(format!("{:.0e}", t.target[5]))],
                vec![text(format!("{:.0e}", t.radius))],
                vec![text(if t.in_image {
                    names(&t.preimage.z)
                } else {
                    "none found".into()
                })],
                vec![text(format!("{:.2e}", t.preimage.relative))],
                vec![text(format!("{:.3e}", t.preimage.distance))],
            ]
        })
        .collect();
    let mut details = vec![
        Block::Para(vec![
            text("The paper's points "),
            math(r"X_c = (0, 0, 0, 0, 0, \varepsilon)"),
            text(format!(
                " were each searched for a preimage (X, U) in the ball of radius |eps| / {} about the equilibrium \
                 (projected Levenberg-Marquardt, AD Jacobians, several starts). {} of {} are in the image.",
                opts.kappa,
                n_in,
                tests.len()
            )),
        ]),
        Block::Table {
            header: vec![
                "eps".into(),
                "ball radius".into(),
                "preimage (X, U)".into(),
                "relative residual".into(),
                "|z - z_e|".into(),
            ],
            rows,
        },
    ];
    if n_in > 0 {
        details.push(Block::Para(vec![
            text("In system (3) the last component of f is the input psi itself, so "),
            math(r"\dot\beta = \psi = \varepsilon"),
            text(
                " is reached with every other state and input at zero, from a point at distance |eps| from the equilibrium: \
                 these points are in the image of every neighbourhood.",
            ),
        ]));
    }
    let correction = if verdict == Verdict::Fails {
        Some(match uncovered {
            Some(w) => format!(
                "The points (0,0,0,0,0,eps) are in the image (preimage at distance |eps| from the equilibrium). Brockett's \
                 condition fails in another direction: small multiples of w = {}{} are not in the image of small \
                 neighbourhoods ({}{}).",
                fmt_vec(w),
                axis_name(w).map_or(String::new(), |a| format!(" (the {a}' component of f)")),
                controllability::brockett_reason(b),
                searched.map_or(String::new(), |d| format!(
                    "; the search's relative miss is at least {:.3}",
                    d.min_relative()
                ))
            ),
            None => {
                "The points (0,0,0,0,0,eps) are in the image; no uncovered direction was found."
                    .into()
            }
        })
    } else {
        None
    };
    let method = format!(
        "Preimage search for the paper's points at eps in {:?} (balls of radius |eps|/{}), and the direction search of the \
         Brockett test for an uncovered direction.",
        WITNESS_EPS, opts.kappa
    );
    Claim {
        id: "brockett.witness".into(),
        source: "Sec. 4, proof of Prop. 1".into(),
        statement: "The points X_c = (0,0,0,0,0,eps), eps != 0, near the origin are not in the image of (X,U) -> f(X,U) \
                    for (X,U) near the equilibrium."
            .into(),
        verdict,
        method,
        evidence: json!({
            "uncovered_direction": uncovered,
            "uncovered_min_relative_residual": searched.map(|d| d.min_relative()),
            "paper_points": tests.iter().map(|t| json!({
                "eps": t.target[5],
                "radius": t.radius,
                "in_image": t.in_image,
                "preimage": t.preimage.z,
                "relative_residual": t.preimage.relative,
                "preimage_distance": t.preimage.distance,
            })).collect::<Vec<_>>(),
            "points_in_image": n_in,
            "points_tested": tests.len(),
            "cover_rtol": brockett::COVER_RTOL,
        }),
        correction,
        details,
    }
}

/// The state whose axis `w` is (up to sign), if it is one.
fn axis_name(w: &[f64]) -> Option<&'static str> {
    let (i, big) =
        w.iter().enumerate().fold(
            (0, 0.0_f64),
            |a, (i, v)| if v.abs() > a.1 { (i, v.abs()) } else { a },
        );
    (big > 1.0 - 1e-9).then(|| AUGMENTED_STATES[i])
}

/// Relative residual per radius: the witness direction (smallest over its eps) and the paper's
/// points (at radius |eps| / kappa).
fn residual_figure(b: &BrockettOutcome, tests: &[brockett::PointTest]) -> Figure {
    let mut series = Vec::new();
    if let Some(s) = &b.search
        && let Some(w) = s.witness
    {
        let d = &s.directions[w];
        series.push(Series {
            label: format!("uncovered direction {}", fmt_vec(&d.w)),
            points: d
                .per_radius
                .iter()
                .map(|r| (r.radius.log10(), r.min_relative().max(1e-16).log10()))
                .collect(),
            style: SeriesStyle::Line,
        });
    }
    let mut pts: Vec<(f64, f64)> = tests
        .iter()
        .filter(|t| t.target[5] > 0.0)
        .map(|t| (t.radius.log10(), t.preimage.relative.max(1e-16).log10()))
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    series.push(Series {
        label: "paper's points (0,0,0,0,0,eps)".into(),
        points: pts,
        style: SeriesStyle::Points,
    });
    Figure {
        name: FIGURE.into(),
        caption: "Brockett test for system (3): smallest relative miss |f(z) - t| / |t| of a target t over the ball of \
                  radius r about the equilibrium (log10 scale; -16 stands for an exact hit)."
            .into(),
        plot: Plot::Lines(LinePlot {
            title: "Is the target in the image of the ball?".into(),
            x_label: "log10 r [-]".into(),
            y_label: "log10 relative miss [-]".into(),
            series,
            ..Default::default()
        }),
    }
}
