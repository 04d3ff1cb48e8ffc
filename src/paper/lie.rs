//! Sec. 3 of the paper: the Lie brackets of (4) and the rank of B(X).

use serde_json::json;

use crate::config::RunConfig;
use crate::lie::sampled::{StateSampler, sampled_fixed_set};
use crate::lie::{BracketSet, Word, parse_word};
use crate::models::x4_flyer::{AUGMENTED_INPUTS, AUGMENTED_STATES, Augmented, X4Params};
use crate::results::{Block, Claim, Part, Verdict, display, math, para, text};
use crate::system::System;

/// What the paper prints (Sec. 3, proof of the Proposition), transcribed. These are the
/// hypotheses under test, never used as an oracle.
pub mod printed {
    /// A printed vector as a function of the state `X` and the mass `m`.
    pub type PrintedField = fn(&[f64], f64) -> Vec<f64>;

    /// The four brackets as printed, as functions of the state `X` and the mass `m`.
    pub fn brackets() -> Vec<(&'static str, &'static str, PrintedField)> {
        vec![
            (
                "[f1,f0]",
                r"(0, \frac{1}{m}\sin\beta, 0, \frac{1}{m}\cos\beta, 0, 0)^T",
                |x, m| vec![0.0, x[5].sin() / m, 0.0, x[5].cos() / m, 0.0, 0.0],
            ),
            (
                "[f2,[f1,f0]]",
                r"(0, \frac{1}{m}\cos\beta, 0, -\frac{1}{m}\sin\beta, 0, 0)^T",
                |x, m| vec![0.0, x[5].cos() / m, 0.0, -x[5].sin() / m, 0.0, 0.0],
            ),
            (
                "[[f1,f0],f0]",
                r"(\frac{1}{m}\sin\beta, 0, \frac{1}{m}\cos\beta, 0, 0, 0)^T",
                |x, m| vec![x[5].sin() / m, 0.0, x[5].cos() / m, 0.0, 0.0, 0.0],
            ),
            (
                "[f2,[[f1,f0],f0]]",
                r"(\frac{1}{m}\cos\beta, 0, -\frac{1}{m}\sin\beta, 0, 0, 0)^T",
                |x, m| vec![x[5].cos() / m, 0.0, -x[5].sin() / m, 0.0, 0.0, 0.0],
            ),
        ]
    }
    /// The six vectors whose span B(X) the paper claims to have dimension 6 at every X.
    pub const RANK_SET: [&str; 6] = [
        "f1",
        "f2",
        "[f1,f0]",
        "[f2,[f1,f0]]",
        "[[f1,f0],f0]",
        "[f2,[[f1,f0],f0]]",
    ];
}

/// Two exact closed forms evaluated in floating point agree to a few ulps of the terms
/// (here terms of size <= 1/m); 1e-12 absolute leaves four orders of margin.
const BRACKET_TOL: f64 = 1e-12;

/// The sampling box for "every X in R^6": positions and velocities in [-10, 10], the thrust
/// state alpha in [-50, 50], the angle beta over a full turn [-pi, pi].
fn sampling_box() -> (Vec<f64>, Vec<f64>) {
    let pi = std::f64::consts::PI;
    (
        vec![-10.0, -10.0, -10.0, -10.0, -50.0, -pi],
        vec![10.0, 10.0, 10.0, 10.0, 50.0, pi],
    )
}

/// State names in LaTeX, for formulas.
pub fn latex_states() -> Vec<String> {
    ["x", "x_1", "y", "y_1", r"\alpha", r"\beta"]
        .iter()
        .map(|s| s.to_string())
        .collect()
}

/// System (3) as a symbolic system, for a mass.
pub fn system(mass_kg: f64) -> System {
    let p = X4Params {
        mass_kg,
        ..Default::default()
    };
    System::from_dynamics(
        "x4-augmented",
        &AUGMENTED_STATES,
        &AUGMENTED_INPUTS,
        &Augmented(p),
    )
}

fn word(s: &str) -> crate::Result<Word> {
    parse_word(s).ok_or_else(|| crate::Error::Internal(format!("bad bracket word {s}")))
}

/// The claims `lie.brackets` and `lie.rank`.
pub fn part(cfg: &RunConfig) -> crate::Result<Part> {
    Ok(Part {
        claims: vec![brackets_claim(cfg)?, rank_claim(cfg)?],
        ..Default::default()
    })
}

fn latex_field(f: &[crate::expr::Expr]) -> String {
    let names = latex_states();
    format!(
        "\\left({}\\right)^T",
        f.iter()
            .map(|e| e.to_latex(&names))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

fn brackets_claim(cfg: &RunConfig) -> crate::Result<Claim> {
    let masses = [2.0, 3.5];
    let samples = cfg.pick(2000, 200);
    let (low, high) = sampling_box();
    let sampler = StateSampler::new(&low, &high, cfg.seed ^ 0xb7ac);
    let printed = printed::brackets();
    let words: Vec<Word> = printed
        .iter()
        .map(|(w, _, _)| word(w))
        .collect::<crate::Result<_>>()?;
    // max |derived - printed| per bracket, per convention, over states and masses
    let mut diff_a = [0.0_f64; 4];
    let mut diff_b = [0.0_f64; 4];
    let mut derived_latex = Vec::new();
    for (mi, &m) in masses.iter().enumerate() {
        let sys = system(m);
        let ca = sys
            .control_affine()
            .map_err(|e| crate::Error::Internal(e.to_string()))?;
        let set = BracketSet::new(&ca.generators(), &words);
        if mi == 0 {
            derived_latex = (0..words.len())
                .map(|k| latex_field(set.formula(k)))
                .collect();
        }
        for i in 0..samples {
            let x = sampler.point(i);
            let vals = set.eval(&x);
            for (k, (_, _, f)) in printed.iter().enumerate() {
                let p = f(&x, m);
                // convention B, [f, g] = Df g - Dg f, flips the sign once per bracket operation
                let sign_b = if words[k].depth() % 2 == 1 { -1.0 } else { 1.0 };
                for (d, q) in vals[k].iter().zip(&p) {
                    diff_a[k] = diff_a[k].max((d - q).abs());
                    diff_b[k] = diff_b[k].max((sign_b * d - q).abs());
                }
            }
        }
    }
    let ok_a = diff_a.iter().all(|d| *d <= BRACKET_TOL);
    let ok_b = diff_b.iter().all(|d| *d <= BRACKET_TOL);
    let verdict = if ok_a || ok_b {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let convention = match (ok_a, ok_b) {
        (true, _) => "[f,g] = Dg f - Df g",
        (false, true) => "[f,g] = Df g - Dg f",
        _ => "neither",
    };
    let per: Vec<_> = printed
        .iter()
        .enumerate()
        .map(|(k, (w, _, _))| {
            json!({ "bracket": w, "max_abs_diff_dg_f_minus_df_g": diff_a[k], "max_abs_diff_df_g_minus_dg_f": diff_b[k],
                    "agrees_dg_f_minus_df_g": diff_a[k] <= BRACKET_TOL, "agrees_df_g_minus_dg_f": diff_b[k] <= BRACKET_TOL })
        })
        .collect();
    let mismatched: Vec<String> = printed
        .iter()
        .enumerate()
        .filter(|(k, _)| diff_a[*k] > BRACKET_TOL && diff_b[*k] > BRACKET_TOL)
        .map(|(_, (w, _, _))| w.to_string())
        .collect();
    let method = format!(
        "Derived the four brackets symbolically from f0, f1, f2 of (4), which the toolkit splits off the model (3) itself; evaluated derived and printed vectors at {samples} low-discrepancy states of the box x, x1, y, y1 in [-10, 10], alpha in [-50, 50], beta in [-pi, pi], for m = 2 kg and m = 3.5 kg (the printed formulas are in m), under both sign conventions; tolerance {BRACKET_TOL:e} absolute. The paper's vectors match the convention {convention}."
    );
    let mut details = vec![
        Block::Para(vec![
            text("Sign convention of the toolkit: "),
            math(r"[f, g] = \frac{\partial g}{\partial X} f - \frac{\partial f}{\partial X} g"),
            text(
                ". The opposite convention flips the sign of brackets with an odd number of bracket operations.",
            ),
        ]),
        para("Derived from the model (m = 2 kg), against the paper's printed vectors:"),
    ];
    for (k, (w, p, _)) in printed.iter().enumerate() {
        details.push(display(format!(
            "{} = {}",
            words[k].to_latex(),
            derived_latex[k]
        )));
        details.push(Block::Para(vec![
            text(format!("printed ({w}): ")),
            math(p.to_string()),
        ]));
    }
    let correction = (verdict == Verdict::Fails).then(|| {
        format!("The printed brackets {} do not match the model under either sign convention; the derived ones are shown in the report.", mismatched.join(", "))
    });
    Ok(Claim {
        id: "lie.brackets".into(),
        source: "Sec. 3, proof".into(),
        statement: "For f0, f1, f2 of (4), the four brackets [f1,f0], [f2,[f1,f0]], [[f1,f0],f0], [f2,[[f1,f0],f0]] are the vectors printed in the proof.".into(),
        verdict,
        method,
        evidence: json!({ "samples": samples, "masses_kg": masses, "tolerance": BRACKET_TOL, "convention": convention, "brackets": per }),
        correction,
        details,
    })
}

fn rank_claim(cfg: &RunConfig) -> crate::Result<Claim> {
    let sys = system(X4Params::default().mass_kg);
    let ca = sys
        .control_affine()
        .map_err(|e| crate::Error::Internal(e.to_string()))?;
    let words: Vec<Word> = printed::RANK_SET
        .iter()
        .map(|w| word(w))
        .collect::<crate::Result<_>>()?;
    let set = BracketSet::new(&ca.generators(), &words);
    let (low, high) = sampling_box();
    let sampler = StateSampler::new(&low, &high, cfg.seed ^ 0x4a4c);
    let r = sampled_fixed_set(&set, &sampler, cfg.samples);
    // which state variables the six vectors depend on (symbolically)
    let used: Vec<&str> = (0..6)
        .filter(|&v| (0..set.len()).any(|k| set.formula(k).iter().any(|e| e.depends_on(v))))
        .map(|v| AUGMENTED_STATES[v])
        .collect();
    let verdict = if r.min_rank == 6 && r.full_rank_count == r.samples && r.samples > 0 {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let method = format!(
        "Evaluated the six named vector fields (derived symbolically, m = 2 kg) at {} low-discrepancy states of the box x, x1, y, y1 in [-10, 10], alpha in [-50, 50], beta in [-pi, pi]; rank decided on unit-normalised columns with threshold {:e}; sigma_min is that of the raw 6x6 matrix. The fields depend symbolically only on ({}), so the box covers {}.",
        r.samples,
        crate::lie::RANK_TOL,
        used.join(", "),
        if used == ["beta"] {
            "every value they take (a full period of beta)"
        } else {
            "a bounded part of R^6 only"
        }
    );
    let details = vec![
        para("The six fields named by the paper, derived from the model:"),
        display(
            (0..set.len())
                .map(|k| format!("{} &= {}", words[k].to_latex(), latex_field(set.formula(k))))
                .collect::<Vec<_>>()
                .join(r" \\ "),
        ),
        Block::Para(vec![text(format!(
            "Over {} states the smallest rank is {}; the smallest singular value of the 6x6 matrix is {:.6} at worst and {:.6} at best.",
            r.samples, r.min_rank, r.min_sigma_min, r.max_sigma_min
        ))]),
    ];
    Ok(Claim {
        id: "lie.rank".into(),
        source: "Sec. 3, proof".into(),
        statement: "The span B(X) of {f1, f2, [f1,f0], [f2,[f1,f0]], [[f1,f0],f0], [f2,[[f1,f0],f0]]} has dimension 6 at every X in R^6 (strong accessibility).".into(),
        verdict,
        method,
        evidence: json!({
            "samples": r.samples, "min_rank": r.min_rank, "min_sigma_min": r.min_sigma_min, "max_sigma_min": r.max_sigma_min,
            "full_rank_fraction": r.full_rank_count as f64 / r.samples.max(1) as f64,
            "argmin_state": r.argmin_state, "depends_on": used, "rank_tolerance": crate::lie::RANK_TOL,
            "box_low": low, "box_high": high,
        }),
        correction: (verdict == Verdict::Fails).then(|| "B(X) loses rank at the states given in the evidence.".to_string()),
        details,
    })
}
