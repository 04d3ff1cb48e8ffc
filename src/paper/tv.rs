//! Sec. 4 of the paper: the time-varying law (5), its reduced loop (7), the decomposition (8),
//! the averaged system (9), and the conclusion that (5) stabilizes (3). Also the claim that (6)
//! is the linearization of (3).
//!
//! Every check derives from the model ([`crate::models::x4_flyer::augmented`] and the law of
//! [`crate::models::x4_flyer::tv_law`]); what the paper prints is transcribed in [`printed`]
//! and only compared.
//!
//! Numbers the paper leaves open, chosen here (and varied by the `gain-region.tv` analysis):
//! gains `k1 = k2 = 2`, `eps = 0.1` for the figures, `m = 2 kg`.

use nalgebra::{DMatrix, SMatrix, SVector};
use num_dual::Dual64;
use serde_json::{Value, json};

use crate::results::pretty::p;

use crate::analyses::homogeneous::{
    self, Contraction, ContractionBound, GROWTH_TOL, HomogeneousGrowth,
};
use crate::analyses::periodic::{self as an, RateCell, ThresholdOutcome};
use crate::averaging::phase::{Laurent, phase_coefficients};
use crate::averaging::{self, check_decomposition, homogeneity_degree, hurwitz_report};
use crate::closed_loop::ClosedLoop;
use crate::config::RunConfig;
use crate::expr::{Expr, Tape};
use crate::models::x4_flyer::tv_law::{LawConstants, PHASE_VAR, TvLaw};
use crate::models::x4_flyer::{X4Params, augmented};
use crate::results::{
    Analysis, Block, Claim, Figure, Heatmap, Inline, LinePlot, Part, Plot, Series, SeriesStyle,
    Verdict, display, math, para, text,
};
use crate::rng::Rng;
use crate::sim::{Method, Options, solve};

/// What the paper prints in Sec. 4, transcribed as hypotheses (never used as an oracle).
pub mod printed {
    use nalgebra::SVector;

    /// Eq. (6) as printed: `x1' = alpha beta / m`, `y1' = alpha / m` (a field of `(X, U)`).
    pub fn eq6(m: f64, x: &[f64; 6], u: &[f64; 2]) -> [f64; 6] {
        [x[1], x[4] * x[5] / m, x[3], x[4] / m, u[0], u[1]]
    }
    fn rho(x: &SVector<f64, 4>) -> f64 {
        x.norm()
    }
    /// (7) as printed: `x' = x1`, `x1' = alpha_d beta_d / m`, `y' = y1`, `y1' = alpha_d / m`,
    /// with `alpha_d = 2 m rho sin(t/eps) - 2 m (y + y1)`, `beta_d = -2 sin(t/eps) (x + x1) / rho`
    /// of (5) as printed (`beta_d = 0` at `rho = 0`).
    pub fn eq7(m: f64, eps: f64, x: &SVector<f64, 4>, t: f64) -> SVector<f64, 4> {
        let (r, s) = (rho(x), (t / eps).sin());
        let alpha_d = 2.0 * m * r * s - 2.0 * m * (x[2] + x[3]);
        let beta_d = if r > 0.0 {
            -2.0 * s * (x[0] + x[1]) / r
        } else {
            0.0
        };
        SVector::<f64, 4>::new(x[1], alpha_d * beta_d / m, x[3], alpha_d / m)
    }
    /// `h0` of (8).
    pub fn h0(x: &SVector<f64, 4>) -> SVector<f64, 4> {
        SVector::<f64, 4>::new(x[1], -2.0 * (x[0] + x[1]), x[3], -2.0 * (x[2] + x[3]))
    }
    /// `h1` of (8), with its fourth component `2 / rho(X)` as printed.
    pub fn h1(x: &SVector<f64, 4>) -> SVector<f64, 4> {
        SVector::<f64, 4>::new(
            0.0,
            4.0 / rho(x) * (x[0] + x[1]) * (x[2] + x[3]),
            0.0,
            2.0 / rho(x),
        )
    }
    /// `h2` of (8).
    pub fn h2(x: &SVector<f64, 4>) -> SVector<f64, 4> {
        SVector::<f64, 4>::new(0.0, -4.0 * (x[0] + x[1]), 0.0, 0.0)
    }
    /// `g1(t) = sin t`.
    pub fn g1(t: f64) -> f64 {
        t.sin()
    }
    /// `g2(t) = sin^2 t - 1/2`.
    pub fn g2(t: f64) -> f64 {
        t.sin().powi(2) - 0.5
    }
    /// The averaged system (9): `x' = x1, x1' = -2(x + x1), y' = y1, y1' = -2(y + y1)`.
    pub fn eq9(x: &SVector<f64, 4>) -> SVector<f64, 4> {
        h0(x)
    }
}

const POS: [&str; 4] = ["x", "x1", "y", "y1"];
const FULL: [&str; 6] = ["x", "x1", "y", "y1", "alpha", "beta"];

/// Gains and period used where the paper gives none.
const K1: f64 = 2.0;
const K2: f64 = 2.0;
const EPS: f64 = 0.1;
/// Tolerances of the figures' and contraction integrations (those of the issue's benchmark).
const RTOL: f64 = 1e-9;
const ATOL: f64 = 1e-12;
/// Agreement of two evaluations of the same formula in floating point (a few ulps of O(10)
/// values).
const FORMULA_TOL: f64 = 1e-10;
/// Homogeneity residual accepted (relative): rounding only, the identity is exact.
const HOMOG_TOL: f64 = 1e-9;
/// A mean of a zero-mean trigonometric polynomial by a 64-node trapezoid is exact up to rounding.
const MEAN_TOL: f64 = 1e-13;
/// Hurwitz margin: eigenvalue real parts `< -1e-9` etc.
const HURWITZ_MARGIN: f64 = 1e-9;
/// Time covered by the `N` periods of a contraction estimate (the error dynamics of rate
/// `min(k1, k2)` decay by `e^{-k T_H}`; `T_H = 10 s` covers the slowest sampled gain 0.25 by a
/// factor 12), and at least 4 periods.
const HORIZON_S: f64 = 10.0;
/// A component counts as converged when its largest value over the last period is below this
/// fraction of the initial size (the other components contracted by far more).
const CONVERGED_FRACTION: f64 = 1e-2;

fn fin(v: f64) -> Value {
    if v.is_finite() { json!(v) } else { Value::Null }
}
fn fins(v: &[f64]) -> Value {
    Value::Array(v.iter().map(|&a| fin(a)).collect())
}

fn law(k1: f64, k2: f64, eps: f64) -> TvLaw {
    TvLaw {
        params: X4Params::default(),
        k1,
        k2,
        eps,
    }
}

fn opts() -> Options {
    Options {
        method: Method::Dop853,
        rtol: RTOL,
        atol: ATOL,
        ..Default::default()
    }
}

/// Periods `N` of a contraction estimate: they cover `max(HORIZON_S, 10 / min(k1, k2))` seconds,
/// so that the tracking errors (rate `min(k1, k2)`) have decayed by `e^{-10}` over the horizon
/// and the measured factor reflects the asymptotic contraction, not the transient.
fn periods_for(eps: f64, k_min: f64) -> usize {
    let horizon = HORIZON_S.max(10.0 / k_min);
    ((horizon / (2.0 * std::f64::consts::PI * eps)).ceil() as usize).max(4)
}

fn random_pos(rng: &mut Rng, n: usize) -> Vec<SVector<f64, 4>> {
    (0..n)
        .map(|_| SVector::<f64, 4>::from_fn(|_, _| rng.range(-2.0, 2.0)))
        .collect()
}

fn claim(
    id: &str,
    source: &str,
    statement: &str,
    verdict: Verdict,
    method: String,
    evidence: Value,
) -> Claim {
    Claim {
        id: id.into(),
        source: source.into(),
        statement: statement.into(),
        verdict,
        method,
        evidence,
        correction: None,
        details: vec![],
    }
}

/// The claims and analyses of Sec. 4.
pub fn part(cfg: &RunConfig) -> crate::Result<Part> {
    let mut p = Part::default();
    p.claims.push(linearization(cfg));
    p.claims.push(continuous(cfg));
    p.claims.push(decomposition(cfg));
    p.claims.push(homogeneous(cfg));
    p.claims.push(zero_mean());
    p.claims.push(averaged(cfg)?);
    p.claims.push(averaged_hurwitz(cfg)?);
    let (c, figs) = stabilizes(cfg)?;
    p.claims.push(c);
    p.figures.extend(figs);
    let (a, figs) = gain_region(cfg)?;
    p.analyses.push(a);
    p.figures.extend(figs);
    p.figures.extend(figures_3_4()?);
    Ok(p)
}

// ---------------------------------------------------------------------------------------------

/// Jacobian of (3) at the origin with respect to `(X, U)` by forward AD.
fn jacobian_at_origin(par: &X4Params) -> (SMatrix<f64, 6, 6>, SMatrix<f64, 6, 2>) {
    let mut a = SMatrix::<f64, 6, 6>::zeros();
    let mut b = SMatrix::<f64, 6, 2>::zeros();
    for j in 0..8 {
        let z: Vec<Dual64> = (0..8)
            .map(|i| Dual64::new(0.0, if i == j { 1.0 } else { 0.0 }))
            .collect();
        let f = augmented(par, &z[..6], &z[6..]);
        for i in 0..6 {
            if j < 6 {
                a[(i, j)] = f[i].eps;
            } else {
                b[(i, j - 6)] = f[i].eps;
            }
        }
    }
    (a, b)
}

fn linearization(cfg: &RunConfig) -> Claim {
    let par = X4Params::default();
    let m = par.mass_kg;
    let (a, b) = jacobian_at_origin(&par);
    // Jacobian of the printed (6) at the origin, also by AD-free exact evaluation: (6) is
    // polynomial, so compare fields at sampled (X, U) instead.
    let mut rng = Rng::new(cfg.seed, 61);
    let mut max_diff = [0.0f64; 6];
    let mut jac6_max = [0.0f64; 6]; // max |(6) - (3)| relative, to show (6) is a Taylor model
    for _ in 0..200 {
        let x: [f64; 6] = std::array::from_fn(|_| rng.range(-1.0, 1.0));
        let u: [f64; 2] = std::array::from_fn(|_| rng.range(-1.0, 1.0));
        let lin = a * SVector::<f64, 6>::from_column_slice(&x)
            + b * SVector::<f64, 2>::from_column_slice(&u);
        let p6 = printed::eq6(m, &x, &u);
        let f3 = augmented(&par, &x, &u);
        for i in 0..6 {
            max_diff[i] = max_diff[i].max((p6[i] - lin[i]).abs());
            jac6_max[i] = jac6_max[i].max((p6[i] - f3[i]).abs());
        }
    }
    let differing: Vec<&str> = (0..6)
        .filter(|&i| max_diff[i] > FORMULA_TOL)
        .map(|i| FULL[i])
        .collect();
    // controllability of the true linearization
    let ad = DMatrix::<f64>::from_column_slice(6, 6, a.as_slice());
    let bd = DMatrix::<f64>::from_column_slice(6, 2, b.as_slice());
    let mut kal = DMatrix::<f64>::zeros(6, 12);
    let mut blk = bd.clone();
    for k in 0..6 {
        kal.view_mut((0, 2 * k), (6, 2)).copy_from(&blk);
        blk = &ad * &blk;
    }
    let rank = kal.rank(1e-9);
    let verdict = if differing.is_empty() {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let rows_a: Vec<Value> = (0..6)
        .map(|i| json!((0..6).map(|j| a[(i, j)]).collect::<Vec<_>>()))
        .collect();
    let rows_b: Vec<Value> = (0..6)
        .map(|i| json!((0..2).map(|j| b[(i, j)]).collect::<Vec<_>>()))
        .collect();
    let mut c = claim(
        "tv.linearization",
        "Sec. 4, (6)",
        "(6) is the linearized model of (3) at the origin.",
        verdict,
        "Jacobian of (3) at X = 0, U = 0 by forward AD (dual numbers); the printed (6) compared with the linear \
         field A X + B U at 200 sampled (X, U) in [-1, 1]^8, component by component; Kalman rank of (A, B)."
            .into(),
        json!({
            "A": rows_a, "B": rows_b,
            "max_abs_diff_printed_vs_linear": fins(&max_diff),
            "differing_components": differing,
            "max_abs_diff_printed_vs_nonlinear": fins(&jac6_max),
            "kalman_rank": rank,
            "samples": 200,
        }),
    );
    // the linearization as equations, read off the computed A, B
    const INPUTS: [&str; 2] = ["u", "psi"];
    const INPUTS_TEX: [&str; 2] = ["u", r"\psi"];
    const STATES_TEX: [&str; 6] = ["x", "x_1", "y", "y_1", r"\alpha", r"\beta"];
    let equation = |i: usize, tex: bool| -> String {
        let mut terms = Vec::new();
        let names = |j: usize| {
            if tex {
                if j < 6 {
                    STATES_TEX[j]
                } else {
                    INPUTS_TEX[j - 6]
                }
            } else if j < 6 {
                FULL[j]
            } else {
                INPUTS[j - 6]
            }
        };
        for j in 0..8 {
            let c = if j < 6 { a[(i, j)] } else { b[(i, j - 6)] };
            if c.abs() > FORMULA_TOL {
                let coef = if (c - 1.0).abs() <= FORMULA_TOL {
                    String::new()
                } else if (c + 1.0).abs() <= FORMULA_TOL {
                    "-".into()
                } else {
                    format!("{} ", p(&c))
                };
                terms.push(format!("{coef}{}", names(j)));
            }
        }
        let rhs = if terms.is_empty() {
            "0".to_string()
        } else {
            terms.join(" + ").replace("+ -", "- ")
        };
        if tex {
            format!(r"\dot {} = {rhs}", STATES_TEX[i])
        } else {
            format!("{}' = {rhs}", FULL[i])
        }
    };
    let linear_text: Vec<String> = (0..6).map(|i| equation(i, false)).collect();
    let linear_tex: Vec<String> = (0..6).map(|i| equation(i, true)).collect();
    if verdict == Verdict::Fails {
        c.correction = Some(format!(
            "The Jacobian linearization of (3) at the origin (m = {m} kg) is {} (Kalman rank {rank} of 6). \
             The printed (6) differs in the component(s) {}: there it is not the linear field A X + B U (largest \
             deviation over the samples {}).",
            linear_text.join(", "),
            differing.join(", "),
            p(&differing
                .iter()
                .map(|d| max_diff[FULL.iter().position(|f| f == d).unwrap_or(0)])
                .fold(0.0_f64, f64::max)),
        ));
    }
    c.details = vec![
        para(format!(
            "The Jacobian of (3) at the origin, by forward AD (m = {m} kg), gives the linear system"
        )),
        display(linear_tex.join(r",\quad ")),
        para(format!(
            "Components where the printed (6) differs from it: {}. Kalman rank of (A, B): {rank}.",
            if differing.is_empty() {
                "none".to_string()
            } else {
                differing.join(", ")
            }
        )),
    ];
    c
}

// ---------------------------------------------------------------------------------------------

fn continuous(cfg: &RunConfig) -> Claim {
    let l = law(K1, K2, EPS);
    let mut rng = Rng::new(cfg.seed, 62);
    let n_dir = cfg.pick(24, 8);
    let radii = [1e-2, 1e-4, 1e-6, 1e-8];
    // times: s = sin(t/eps) = 1 (beta_d term) and s = 0 (only d/dt beta_d term)
    let times = [EPS * std::f64::consts::FRAC_PI_2, 0.0];
    let mut limits_beta_d = vec![];
    let mut limits_psi = vec![];
    let mut limits_u = vec![];
    let mut max_alpha_d_over_r = 0.0f64;
    let mut settle = 0.0f64;
    for &t in &times {
        let (mut bmin, mut bmax, mut pmin, mut pmax, mut umax) =
            (f64::MAX, f64::MIN, f64::MAX, f64::MIN, 0.0f64);
        for _ in 0..n_dir {
            let e: Vec<f64> = rng.unit_vector(6);
            let at = |r: f64| {
                let x: [f64; 6] = std::array::from_fn(|i| r * e[i]);
                let d = l.desired_with_rates(t, &x);
                let c = l.control(t, &x);
                (d[0], d[1], c[0], c[1])
            };
            let vals: Vec<_> = radii.iter().map(|&r| at(r)).collect();
            for (k, v) in vals.iter().enumerate() {
                max_alpha_d_over_r = max_alpha_d_over_r.max(v.0.abs() / radii[k]);
            }
            let (a, b) = (vals[2], vals[3]);
            settle = settle.max((a.1 - b.1).abs()).max((a.3 - b.3).abs());
            bmin = bmin.min(b.1);
            bmax = bmax.max(b.1);
            pmin = pmin.min(b.3);
            pmax = pmax.max(b.3);
            umax = umax.max(b.2.abs());
        }
        limits_beta_d.push((bmin, bmax));
        limits_psi.push((pmin, pmax));
        limits_u.push(umax);
    }
    // unboundedness of psi along the curve X = (r^3, 0, 0, 0, r, r) (alpha >> rho)
    let curve: Vec<(f64, f64)> = [1e-1, 1e-2, 1e-3, 1e-4]
        .iter()
        .map(|&r| {
            let x = [r * r * r, 0.0, 0.0, 0.0, r, r];
            (r, l.control(times[0], &x)[1])
        })
        .collect();
    // The law is continuous at the origin iff all directions give the same limit (the value at 0).
    const SPREAD_TOL: f64 = 1e-6; // limits settled to 1e-6 between r = 1e-6 and 1e-8
    let beta_spread = limits_beta_d.iter().map(|p| p.1 - p.0).fold(0.0, f64::max);
    let psi_spread = limits_psi.iter().map(|p| p.1 - p.0).fold(0.0, f64::max);
    let settled = settle < SPREAD_TOL * 10.0;
    let verdict = if !settled {
        Verdict::Inconclusive
    } else if beta_spread > SPREAD_TOL || psi_spread > SPREAD_TOL {
        Verdict::Fails
    } else {
        Verdict::Holds
    };
    let mut c = claim(
        "tv.continuous",
        "Sec. 4, Prop. 2",
        "(5) is a continuous time-varying feedback law.",
        verdict,
        format!(
            "The law (alpha_d, beta_d, u, psi) evaluated along X = r e for {n_dir} random unit directions e of R^6 \
             (seeded), r = 1e-2 ... 1e-8, at t = eps pi/2 (sin = 1) and t = 0 (sin = 0), eps = {EPS}, k1 = {K1}, \
             k2 = {K2}; the limits are read at r = 1e-8 (settled to {settle:.1e}). Continuity at the origin needs one \
             common limit; the spread of the limits over directions is reported."
        ),
        json!({
            "directions": n_dir,
            "radii": radii,
            "times": times,
            "beta_d_limit_range": limits_beta_d.iter().map(|p| json!([fin(p.0), fin(p.1)])).collect::<Vec<_>>(),
            "psi_limit_range": limits_psi.iter().map(|p| json!([fin(p.0), fin(p.1)])).collect::<Vec<_>>(),
            "u_limit_max_abs": fins(&limits_u),
            "max_abs_alpha_d_over_r": fin(max_alpha_d_over_r),
            "psi_along_r3_r_r": curve.iter().map(|p| json!([p.0, fin(p.1)])).collect::<Vec<_>>(),
            "settle": fin(settle),
            "convention_at_rho_0": "beta_d = 0, d/dt beta_d = 0, rho = 0 (the limit along x + x1 = 0)",
        }),
    );
    if verdict == Verdict::Fails {
        c.correction = Some(format!(
            "alpha_d and u are continuous (|alpha_d| / |X| is at most {max_alpha_d_over_r:.2} over the sampled directions near 0; 2 m (1 + sqrt 2) bounds it by the triangle inequality), but beta_d = -2 sin(t/eps)(x+x1)/rho \
             has direction-dependent limits at rho = 0 (range {:.3} .. {:.3} at sin = 1, bounded by 2 sqrt 2), and psi has \
             direction-dependent limits at every t (range {:.3} .. {:.3} at t = 0) and is unbounded near the origin \
             (along (r^3,0,0,0,r,r): |psi| = {:.3e} at r = 1e-4). (5) is continuous on rho > 0 only; no value at rho = 0 \
             makes it continuous.",
            limits_beta_d[0].0,
            limits_beta_d[0].1,
            limits_psi[1].0,
            limits_psi[1].1,
            curve[3].1.abs()
        ));
    }
    c.details = vec![
        Block::Para(vec![
            text("Along the ray "),
            math(r"X = r e"),
            text(" the quotient "),
            math(r"\frac{x + x_1}{\rho}"),
            text(" is constant, so "),
            math(r"\beta_d"),
            text(" keeps the direction-dependent value "),
            math(r"-2\sin(t/\varepsilon)\frac{e_x + e_{x_1}}{|e_{pos}|}"),
            text(
                " as r tends to 0. The law defines beta_d = 0 at rho = 0 (documented convention).",
            ),
        ]),
        para(format!(
            "Limits of beta_d over directions at sin = 1: [{:.4}, {:.4}]; of psi at t = 0: [{:.4}, {:.4}].",
            limits_beta_d[0].0, limits_beta_d[0].1, limits_psi[1].0, limits_psi[1].1
        )),
    ];
    c
}

// ---------------------------------------------------------------------------------------------

/// The reduced loop (7) derived from model (3) and law (5): model (3) over [`Expr`], to first
/// order in beta at 0, with `alpha = alpha_d`, `beta = beta_d` substituted
/// ([`TvLaw::reduced_symbolic`]); variables `(x, x1, y, y1, s)`, `s = sin(t/eps)`; compiled
/// once to a tape.
struct Derived7 {
    exprs: Vec<Expr>,
    tape: Tape,
    law: TvLaw,
}

impl Derived7 {
    fn new(l: &TvLaw) -> Self {
        let exprs = l.reduced_symbolic(&LawConstants::LAW_5, true);
        let tape = Tape::compile(&exprs);
        Derived7 {
            exprs,
            tape,
            law: *l,
        }
    }
    /// The field at `(x, t)`, over any scalar.
    fn eval<S: crate::scalar::Scalar + nalgebra::Scalar>(
        &self,
        t: f64,
        x: &SVector<S, 4>,
    ) -> SVector<S, 4> {
        let mut v: Vec<S> = x.iter().cloned().collect();
        v.push(S::cst(self.law.phase(t)));
        SVector::<S, 4>::from_vec(self.tape.eval(&v))
    }
}

/// Names of the canonical forms: `(x, x1, y, y1)` and the atom `rho` (index 4).
const NAMES_PLAIN: [&str; 5] = ["x", "x1", "y", "y1", "rho"];
const NAMES_TEX: [&str; 5] = ["x", "x_1", "y", "y_1", r"\rho"];

/// `rho = sqrt(x^2 + x1^2 + y^2 + y1^2)` as the law builds it (the atom of the canonical forms).
fn rho_expr() -> Expr {
    let v = Expr::vars(0, 4);
    let sq = |e: &Expr| e.clone() * e.clone();
    crate::scalar::Scalar::sqrt(&(sq(&v[0]) + sq(&v[1]) + sq(&v[2]) + sq(&v[3])))
}

/// The canonical form of a derived coefficient (a Laurent polynomial in `(x, x1, y, y1, rho)`),
/// or the expression itself when it leaves that class.
fn canonical(e: &Expr) -> Expr {
    Laurent::from_expr(e, 5, &[(rho_expr(), 4)]).map_or_else(|| e.clone(), |l| l.to_expr())
}

fn names(tex: bool) -> Vec<String> {
    let n = if tex { NAMES_TEX } else { NAMES_PLAIN };
    n.iter().map(|s| s.to_string()).collect()
}

/// A column vector of expressions, in LaTeX or plain text.
fn vector_text(v: &[Expr], tex: bool) -> String {
    let parts: Vec<String> = v
        .iter()
        .map(|e| {
            if tex {
                e.to_latex(&names(true))
            } else {
                e.to_plain(&names(false))
            }
        })
        .collect();
    if tex {
        format!(r"\begin{{pmatrix}} {} \end{{pmatrix}}", parts.join(r" \\ "))
    } else {
        format!("({})", parts.join(", "))
    }
}

/// The derived parts `h0, h1, h2` of (8) (with `g1 = sin`, `g2 = sin^2 - 1/2`) from the
/// `s`-coefficients `c0 + s c1 + s^2 c2` of the derived (7): `h0 = c0 + c2 / 2`, `h1 = c1`,
/// `h2 = c2`, in canonical form; and the third `s`-derivatives (zero iff degree <= 2).
fn derived_parts(d7: &Derived7) -> ([Vec<Expr>; 3], Vec<Expr>) {
    let (c, rest) = phase_coefficients(&d7.exprs, PHASE_VAR, 2);
    let h0 = c
        .iter()
        .map(|ci| canonical(&(ci[0].clone() + Expr::cst(0.5) * ci[2].clone())))
        .collect();
    let h1 = c.iter().map(|ci| canonical(&ci[1])).collect();
    let h2 = c.iter().map(|ci| canonical(&ci[2])).collect();
    ([h0, h1, h2], rest)
}

fn decomposition(cfg: &RunConfig) -> Claim {
    let l = law(K1, K2, EPS);
    let d7 = Derived7::new(&l);
    let m = l.params.mass_kg;
    let mut rng = Rng::new(cfg.seed, 63);
    let states = random_pos(&mut rng, cfg.pick(500, 50));
    let times: Vec<f64> = (0..cfg.pick(40, 10))
        .map(|_| rng.range(0.0, l.period()))
        .collect();
    let field = |x: &SVector<f64, 4>, t: f64| d7.eval(t, x);
    // the printed (7) against the derived loop
    let mut diff7 = [0.0f64; 4];
    for x in &states {
        for &t in &times {
            let d = printed::eq7(m, l.eps, x, t) - field(x, t);
            for i in 0..4 {
                diff7[i] = diff7[i].max(d[i].abs());
            }
        }
    }
    let claimed = |x: &SVector<f64, 4>, t: f64| {
        let tau = t / l.eps;
        printed::h0(x) + printed::h1(x) * printed::g1(tau) + printed::h2(x) * printed::g2(tau)
    };
    let whole = check_decomposition(field, claimed, &states, &times);
    let (parts, rest) = derived_parts(&d7);
    // the canonical parts are in (x, x1, y, y1, rho); the third s-derivatives in (x, .., s)
    let all: Vec<Expr> = parts.iter().flatten().cloned().collect();
    let tape = Tape::compile(&all);
    let rest_tape = Tape::compile(&rest);
    // the canonical forms against the raw derived coefficients (the canonicaliser is checked)
    let (raw_c, _) = phase_coefficients(&d7.exprs, PHASE_VAR, 2);
    let raw: Vec<Expr> = raw_c.iter().map(|c| c[1].clone()).collect();
    let raw_tape = Tape::compile(&raw);
    let mut part_diff = [[0.0f64; 4]; 3];
    let (mut structure_residual, mut cubic, mut canonical_residual) = (0.0f64, 0.0f64, 0.0f64);
    for x in &states {
        let mut v: Vec<f64> = x.iter().copied().collect();
        v.push(x.norm());
        let vals = tape.eval(&v);
        let h = |k: usize| SVector::<f64, 4>::from_fn(|i, _| vals[4 * k + i]);
        let pr = [printed::h0(x), printed::h1(x), printed::h2(x)];
        for k in 0..3 {
            for i in 0..4 {
                part_diff[k][i] = part_diff[k][i].max((h(k)[i] - pr[k][i]).abs());
            }
        }
        let raw1 = raw_tape.eval(&v);
        let h1 = h(1);
        for (i, r) in raw1.iter().enumerate().take(4) {
            canonical_residual = canonical_residual.max((r - h1[i]).abs());
        }
        for &t in &times {
            let tau = t / l.eps;
            let recon = h(0) + h(1) * printed::g1(tau) + h(2) * printed::g2(tau);
            structure_residual = structure_residual.max((recon - field(x, t)).amax());
            v[4] = l.phase(t);
            let r = rest_tape.eval(&v);
            cubic = cubic.max(r.iter().fold(0.0f64, |a, b| a.max(b.abs())));
        }
    }
    // the exact reduced loop (true sin, cos of (3)): is it of degree <= 2 in s?
    let true_loop = l.reduced_symbolic(&LawConstants::LAW_5, false);
    let (_, rest_true) = phase_coefficients(&true_loop, PHASE_VAR, 2);
    let rest_true_tape = Tape::compile(&rest_true);
    let cubic_true = states
        .iter()
        .zip(&times)
        .map(|(x, &t)| {
            let mut v: Vec<f64> = x.iter().copied().collect();
            v.push(l.phase(t));
            rest_true_tape
                .eval(&v)
                .iter()
                .fold(0.0f64, |a, b| a.max(b.abs()))
        })
        .fold(0.0, f64::max);
    let pnames = ["h0", "h1", "h2"];
    let mut differing = vec![];
    for k in 0..3 {
        for i in 0..4 {
            if part_diff[k][i] > FORMULA_TOL * 10.0 {
                differing.push(format!("{}[{}] ({})", pnames[k], i + 1, POS[i]));
            }
        }
    }
    let differing7: Vec<&str> = (0..4)
        .filter(|&i| diff7[i] > FORMULA_TOL * 10.0)
        .map(|i| POS[i])
        .collect();
    let structure_ok = structure_residual < FORMULA_TOL * 10.0 && cubic < FORMULA_TOL * 10.0;
    let whole_ok = whole.max_abs_diff.iter().all(|&d| d < FORMULA_TOL * 10.0);
    let verdict = if !structure_ok {
        Verdict::Inconclusive
    } else if whole_ok && differing.is_empty() {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let texts: Vec<String> = parts.iter().map(|h| vector_text(h, false)).collect();
    let mut c = claim(
        "tv.decomposition",
        "Sec. 4, (7)-(8)",
        "With alpha = alpha_d, beta = beta_d the closed loop (7) equals h0(X) + g1(t/eps) h1(X) + g2(t/eps) h2(X), \
         with h0, h1, h2, g1, g2 exactly as printed in (8).",
        verdict,
        format!(
            "The loop (7) is derived symbolically from model (3) and law (5): (3) over expressions, to first order in beta at \
             beta = 0 (symbolic derivative), alpha = alpha_d and beta = beta_d of (5) substituted, with s = sin(t/eps) as a \
             variable. Its s-coefficients c_k = (1/k!) d^k h/ds^k at s = 0 give h0 = c0 + c2/2, h1 = c1, h2 = c2; the third \
             s-derivative vanishes at every sample (largest {cubic:.1e}), and the reconstruction from the parts matches the \
             field (residual {structure_residual:.1e}). The printed (7), the printed sum (8) and each printed part are compared \
             with the derived ones component by component at {} states in [-2, 2]^4 and {} times.",
            states.len(),
            times.len()
        ),
        json!({
            "states": states.len(), "times": times.len(), "eps": EPS,
            "max_abs_diff_printed_7": fins(&diff7),
            "differing_components_7": differing7,
            "max_abs_diff_sum": fins(&whole.max_abs_diff),
            "max_abs_diff_h0": fins(&part_diff[0]), "max_abs_diff_h1": fins(&part_diff[1]), "max_abs_diff_h2": fins(&part_diff[2]),
            "differing_components": differing,
            "structure_residual": fin(structure_residual),
            "third_phase_derivative_max": fin(cubic),
            "third_phase_derivative_max_true_loop": fin(cubic_true),
            "derived_h0": texts[0], "derived_h1": texts[1], "derived_h2": texts[2],
            "canonical_form_residual_h1": fin(canonical_residual),
        }),
    );
    if verdict == Verdict::Fails {
        let wrong: Vec<String> = (0..3)
            .filter(|&k| differing.iter().any(|d| d.starts_with(pnames[k])))
            .map(|k| format!("{} = {}", pnames[k], texts[k]))
            .collect();
        let right: Vec<&str> = (0..3)
            .filter(|&k| !differing.iter().any(|d| d.starts_with(pnames[k])))
            .map(|k| pnames[k])
            .collect();
        c.correction = Some(format!(
            "The decomposition holds with g1 = sin, g2 = sin^2 - 1/2{}, but {} (derived from (3) and (5); differing from the \
             printed parts in {}).{}",
            if right.is_empty() {
                String::new()
            } else {
                format!(" and {} as printed", right.join(", "))
            },
            wrong.join(", "),
            differing.join(", "),
            if cubic_true > FORMULA_TOL * 10.0 {
                format!(
                    " It is the decomposition of the small-angle loop (7): the exact reduced loop with the sin, cos of (3) is \
                     not of degree 2 in sin(t/eps) (third derivative in it up to {cubic_true:.2e}), so not a sum of this form."
                )
            } else {
                String::new()
            }
        ));
    }
    c.details = vec![
        para(format!(
            "The printed (7) against the loop derived from (3) and (5): largest differences {} (x, x1, y, y1). The parts of the \
             derived loop (rho = |(x, x1, y, y1)|):",
            p(&diff7)
        )),
        display(format!(
            r"h_0 = {},\quad h_1 = {},\quad h_2 = {}",
            vector_text(&parts[0], true),
            vector_text(&parts[1], true),
            vector_text(&parts[2], true)
        )),
        para(format!(
            "Components differing from the printed (8): {}.",
            if differing.is_empty() {
                "none".to_string()
            } else {
                differing.join(", ")
            }
        )),
    ];
    c
}

// ---------------------------------------------------------------------------------------------

fn homogeneous(cfg: &RunConfig) -> Claim {
    let l = law(K1, K2, EPS);
    let d7 = Derived7::new(&l);
    let mut rng = Rng::new(cfg.seed, 64);
    let states = random_pos(&mut rng, cfg.pick(200, 30));
    let lambdas = [1e-3, 0.1, 0.5, 2.0, 10.0, 1e3];
    let times: Vec<f64> = (0..cfg.pick(8, 3))
        .map(|_| rng.range(0.0, l.period()))
        .collect();
    let w4 = [1.0; 4];
    const FLOOR: f64 = 1e-12; // components below this (exact zeros) do not enter the estimate
    let mut worst = 0.0f64;
    let mut degrees = vec![];
    for &t in &times {
        let r = homogeneity_degree(|x| d7.eval(t, x), &w4, &states, &lambdas, FLOOR);
        if let Ok(r) = r {
            worst = worst.max(r.max_residual);
            degrees.push(r.degree);
        }
    }
    // the full loop and the true-sin reduced loop: weights searched by the generic
    // periodic.homogeneous (no weights given)
    let searched = |mut c: ClosedLoop| {
        c.weights = None;
        let h = an::homogeneity(&c, &c.nominal, cfg.seed);
        (homogeneous::degree_zero_weights(&h).map(<[f64]>::to_vec), h)
    };
    let (found6, h6) = searched(full_loop());
    let (found_true, h_true) = searched(reduced_loop(false));
    let t_full = 0.37 * l.period();
    // the printed decomposition field (with 2/rho) is not homogeneous of degree 0
    let printed_field = |x: &SVector<f64, 4>| {
        let tau = t_full / l.eps;
        printed::h0(x) + printed::h1(x) * printed::g1(tau) + printed::h2(x) * printed::g2(tau)
    };
    let pr = homogeneity_degree(printed_field, &w4, &states, &lambdas, FLOOR).ok();
    let ok = !degrees.is_empty() && worst < HOMOG_TOL && degrees.iter().all(|d| d.abs() < 1e-9);
    let verdict = if degrees.is_empty() {
        Verdict::Inconclusive
    } else if ok {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let mut c = claim(
        "tv.homogeneous",
        "Sec. 4",
        "The closed-loop field h of (7) is homogeneous of degree zero with respect to the dilation \
         delta_lambda(X,t) = (lambda x, lambda x1, lambda y, lambda y1, t).",
        verdict,
        format!(
            "The field of (7) derived from (3) and (5) (tv.decomposition): h_i(delta_lambda X, t) compared with lambda^(0 + 1) h_i(X, t) at {} states in [-2,2]^4, {} times and lambda in {}; \
             the degree is estimated from log ratios (median) and the residual checked at it (tolerance {HOMOG_TOL:e}). \
             Weights of the full 6-state loop (3)+(5) and of the exact (true sin/cos) reduced loop are searched over \
             {{0,1,2}}^n by the generic periodic.homogeneous analysis (degree 0 required).",
            states.len(),
            times.len(),
            p(&lambdas)
        ),
        json!({
            "states": states.len(), "times": times.len(), "lambdas": lambdas,
            "degrees_found": fins(&degrees), "max_residual": fin(worst),
            "full_loop_weights_found": found6,
            "full_loop_homogeneity": h6,
            "true_reduced_weights_found": found_true,
            "true_reduced_homogeneity": h_true,
            "printed_field_degree": pr.as_ref().map(|r| fin(r.degree)).unwrap_or(Value::Null),
            "printed_field_spread": pr.as_ref().map(|r| fin(r.spread)).unwrap_or(Value::Null),
            "printed_field_residual": pr.as_ref().map(|r| fin(r.max_residual)).unwrap_or(Value::Null),
        }),
    );
    if verdict == Verdict::Fails {
        c.correction = Some(format!(
            "The field of (7) is not homogeneous of degree 0 for these weights: degrees found {degrees:?}, largest relative \
             residual {worst:.2e}; weight vectors in {{0,1,2}}^6 that make the full loop homogeneous of degree 0: {found6:?}."
        ));
    }
    c.details = vec![para(format!(
        "Degree found for (7): {} (residual {worst:.1e}). Full loop (x, x1, y, y1, alpha, beta): weights found {} \
         (beta has weight 0: it is not scaled, and beta_d is of degree 0). The printed decomposition with 2/rho in h1 gives \
         degree estimates spreading over {:.3}: it is not homogeneous.",
        p(&degrees.first().copied()),
        p(&found6),
        pr.as_ref().map_or(f64::NAN, |r| r.spread)
    ))];
    c
}

// ---------------------------------------------------------------------------------------------

fn zero_mean() -> Claim {
    let p = 2.0 * std::f64::consts::PI;
    let n = 64;
    let m1 = averaging::mean(printed::g1, p, n).unwrap_or(f64::NAN);
    let m2 = averaging::mean(printed::g2, p, n).unwrap_or(f64::NAN);
    let m1b = averaging::mean(printed::g1, p, 2 * n).unwrap_or(f64::NAN);
    let m2b = averaging::mean(printed::g2, p, 2 * n).unwrap_or(f64::NAN);
    let per1 = averaging::periodicity_defect(printed::g1, p, 100);
    let per2 = averaging::periodicity_defect(printed::g2, p, 100);
    // continuity: largest jump between neighbours on a fine grid vs the Lipschitz bound 1 * h
    let h = p / 10_000.0;
    let jump = (0..10_000)
        .map(|k| {
            let t = k as f64 * h;
            (printed::g1(t + h) - printed::g1(t))
                .abs()
                .max((printed::g2(t + h) - printed::g2(t)).abs())
        })
        .fold(0.0, f64::max);
    let ok = [m1, m2, m1b, m2b, per1, per2]
        .iter()
        .all(|v| v.abs() < MEAN_TOL)
        && jump <= 1.01 * h;
    let mut c = claim(
        "tv.zero-mean",
        "Sec. 4",
        "g1 and g2 are continuous, 2*pi-periodic, with zero mean over a period.",
        if ok { Verdict::Holds } else { Verdict::Fails },
        "Means by the trapezoidal rule with 64 and 128 nodes (exact for trigonometric polynomials of degree < 64), \
         periodicity g(t + 2 pi) - g(t) at 100 times, and the largest jump on a grid of 10,000 steps against the \
         Lipschitz bound (|g'| <= 1)."
            .into(),
        json!({"mean_g1": fin(m1), "mean_g2": fin(m2), "mean_g1_128": fin(m1b), "mean_g2_128": fin(m2b),
               "periodicity_defect_g1": fin(per1), "periodicity_defect_g2": fin(per2), "max_jump": fin(jump), "grid_step": h}),
    );
    if !ok {
        c.correction = Some(format!(
            "Computed: mean g1 = {m1:.3e}, mean g2 = {m2:.3e}, periodicity defects {per1:.1e}, {per2:.1e}, largest jump \
             {jump:.2e} on a grid of step {h:.2e}."
        ));
    }
    c.details = vec![para(format!("Means: g1 {m1:.1e}, g2 {m2:.1e}."))];
    c
}

// ---------------------------------------------------------------------------------------------

fn averaged(cfg: &RunConfig) -> crate::Result<Claim> {
    let l = law(K1, K2, EPS);
    let d7 = Derived7::new(&l);
    let mut rng = Rng::new(cfg.seed, 66);
    let states = random_pos(&mut rng, cfg.pick(300, 40));
    let n = 64;
    let mut diff = [0.0f64; 4];
    let mut diff_true = [0.0f64; 4];
    for x in &states {
        let avg = averaging::average(|t| d7.eval(t, x), l.period(), n)?;
        let avg_true = averaging::average(|t| l.reduced_true(t, x), l.period(), n)?;
        let p9 = printed::eq9(x);
        for i in 0..4 {
            diff[i] = diff[i].max((avg[i] - p9[i]).abs());
            diff_true[i] = diff_true[i].max((avg_true[i] - p9[i]).abs());
        }
    }
    // quadrature convergence at one state: spectral for the smooth periodic integrand
    let x0 = states[0];
    let conv = averaging::average_convergence(
        |t| l.reduced_true(t, &x0),
        l.period(),
        &[4, 8, 16, 32, 64],
        512,
    )?;
    let ok = diff.iter().all(|&d| d < FORMULA_TOL * 10.0);
    let mut c = claim(
        "tv.averaged",
        "Sec. 4, (9)",
        "The averaged system of (7)-(8) is (9).",
        if ok { Verdict::Holds } else { Verdict::Fails },
        format!(
            "The average (1/T) int_0^T h(X, t) dt of the field of (7) (derived from (3) and (5) as in tv.decomposition, not from \
             the printed (7) or (8)) by the \
             trapezoidal rule with {n} nodes (exact: the integrand is a trigonometric polynomial of degree 2 in t/eps) at {} \
             states in [-2,2]^4, compared with (9). Also the average of the exact loop (true sin, cos).",
            states.len()
        ),
        json!({
            "states": states.len(), "nodes": n,
            "max_abs_diff": fins(&diff),
            "max_abs_diff_true_sin_loop": fins(&diff_true),
            "quadrature_convergence_true_loop": conv.iter().map(|p| json!([p.0, fin(p.1)])).collect::<Vec<_>>(),
        }),
    );
    if !ok {
        c.correction = Some(format!(
            "The computed average of the field of (7) differs from (9) by up to {} (per component x, x1, y, y1).",
            p(&diff)
        ));
    }
    c.details = vec![para(format!(
        "Largest difference from (9): {}. The exact reduced loop with the true sin(beta_d), cos(beta_d) averages to a \
         different, nonlinear (Bessel-function) field: differences up to {}. Trapezoid convergence on it (nodes, error): {}.",
        p(&diff),
        p(&diff_true),
        p(&conv)
    ))];
    Ok(c)
}

fn averaged_hurwitz(cfg: &RunConfig) -> crate::Result<Claim> {
    let l = law(K1, K2, EPS);
    let d7 = Derived7::new(&l);
    // Jacobian of the *computed* average by AD, at two states (the average is linear iff equal)
    let avg_jac = |x: &SVector<f64, 4>| -> crate::Result<DMatrix<f64>> {
        let mut j = DMatrix::<f64>::zeros(4, 4);
        for c in 0..4 {
            let xd = SVector::<Dual64, 4>::from_fn(|i, _| {
                Dual64::new(x[i], if i == c { 1.0 } else { 0.0 })
            });
            let n = 64;
            let mut s = SVector::<Dual64, 4>::zeros();
            for k in 0..n {
                s += d7.eval(l.period() * k as f64 / n as f64, &xd);
            }
            for r in 0..4 {
                j[(r, c)] = s[r].eps / n as f64;
            }
        }
        Ok(j)
    };
    // the generic averaged.hurwitz analysis on the reduced loop (7): the Jacobian of the
    // average at the origin (the loop is not differentiable there, so evaluated around it)
    let red7 = reduced_loop(true);
    let generic = an::averaged(&red7, &red7.nominal);
    let Ok(avg) = &generic else {
        let why = generic.err().unwrap_or_default();
        return Ok(claim(
            "tv.averaged-hurwitz",
            "Sec. 4",
            "The origin of the averaged system (9) is exponentially stable.",
            Verdict::Inconclusive,
            format!(
                "The generic averaged.hurwitz analysis of the reduced loop (7) found no Jacobian of the average: {why}."
            ),
            json!({ "error": why }),
        ));
    };
    let a1 = DMatrix::from_fn(4, 4, |i, j| avg.spectrum.a[i][j]);
    // second method: the Jacobian of the average by AD at a random state (equal iff linear)
    let mut rng = Rng::new(cfg.seed, 67);
    let xs = random_pos(&mut rng, 1);
    let a2 = avg_jac(&xs[0])?;
    let lin_defect = (&a1 - &a2).amax();
    let rep = hurwitz_report(&a1, HURWITZ_MARGIN);
    let a9 = DMatrix::from_fn(4, 4, |i, j| {
        let e = SVector::<f64, 4>::from_fn(|k, _| if k == j { 1.0 } else { 0.0 });
        printed::eq9(&e)[i]
    });
    let vs9 = (&a1 - &a9).amax();
    let verdict = if !rep.consistent() || lin_defect > 1e-9 || avg.spectrum.hurwitz != rep.hurwitz()
    {
        Verdict::Inconclusive
    } else if rep.hurwitz() {
        Verdict::Holds
    } else {
        Verdict::Fails
    };
    let lyap = rep.lyapunov.as_ref();
    let correction = (verdict == Verdict::Fails).then(|| {
        format!(
            "The averaged matrix is not Hurwitz: eigenvalues {}, Hurwitz minors {}.",
            rep.eigenvalues
                .iter()
                .map(|&(re, im)| if im.abs() <= FORMULA_TOL {
                    p(&re)
                } else {
                    format!(
                        "{} {} {}i",
                        p(&re),
                        if im < 0.0 { "-" } else { "+" },
                        p(&im.abs())
                    )
                })
                .collect::<Vec<_>>()
                .join(", "),
            p(&rep.hurwitz_minors)
        )
    });
    let mut c = claim(
        "tv.averaged-hurwitz",
        "Sec. 4",
        "The origin of the averaged system (9) is exponentially stable.",
        verdict,
        format!(
            "The matrix of the average of (7) (derived from (3) and (5)) at the origin by the generic averaged.hurwitz analysis \
             ({}; {} trapezoidal nodes, change with twice the nodes {:.1e}), compared with the Jacobian of the average by AD at a \
             random state (equal iff the average is linear), then three independent tests: eigenvalues (Schur), Routh-Hurwitz \
             minors of the characteristic polynomial (Faddeev-LeVerrier, and exactly in the generic analysis), and the Lyapunov \
             equation A^T P + P A = -I (Kronecker LU) with its residual and lambda_min(P).",
            avg.how, avg.nodes, avg.quadrature_change
        ),
        json!({
            "A": (0..4).map(|i| json!((0..4).map(|j| a1[(i, j)]).collect::<Vec<_>>())).collect::<Vec<_>>(),
            "linearity_defect": fin(lin_defect),
            "generic_averaged": avg,
            "max_abs_diff_vs_eq9": fin(vs9),
            "eigenvalues": rep.eigenvalues.iter().map(|z| json!([fin(z.0), fin(z.1)])).collect::<Vec<_>>(),
            "max_real_part": fin(rep.max_real_part),
            "char_poly": fins(&rep.char_poly),
            "hurwitz_minors": fins(&rep.hurwitz_minors),
            "lyapunov_residual": lyap.map(|l| fin(l.residual)).unwrap_or(Value::Null),
            "lyapunov_min_eig_p": lyap.map(|l| fin(l.min_eig_p)).unwrap_or(Value::Null),
            "by_eigenvalues": rep.by_eigenvalues, "by_routh_hurwitz": rep.by_routh_hurwitz, "by_lyapunov": rep.by_lyapunov,
        }),
    );
    c.correction = correction;
    c.details = vec![
        para(format!(
            "Eigenvalues {}; characteristic polynomial {}; Hurwitz minors {}; Lyapunov residual {:.1e}.",
            rep.eigenvalues
                .iter()
                .map(|&(re, im)| if im.abs() <= FORMULA_TOL {
                    p(&re)
                } else {
                    format!(
                        "{} {} {}i",
                        p(&re),
                        if im < 0.0 { "-" } else { "+" },
                        p(&im.abs())
                    )
                })
                .collect::<Vec<_>>()
                .join(", "),
            p(&rep.char_poly),
            p(&rep.hurwitz_minors),
            lyap.map_or(f64::NAN, |l| l.residual)
        )),
        para(
            "This is the averaged system of the small-angle loop (7). Exponential stability of the average implies that of \
             the time-varying loop only for eps small enough; tv.stabilizes measures that on the real loop.",
        ),
    ];
    Ok(c)
}

// ---------------------------------------------------------------------------------------------

/// The full loop (3)+(5) as a [`ClosedLoop`] (parameters `(k1, k2, eps)`, nominal
/// `(K1, K2, EPS)`): every simulation of this section runs on it, and the generic analyses of
/// [`crate::analyses::periodic`] and [`crate::analyses::homogeneous`] take it as they take the
/// loop of a model file (`models/x4-tv-loop.toml` is the same loop; a test compares them).
fn full_loop() -> ClosedLoop {
    law(K1, K2, EPS).closed_loop_system()
}

/// A reduced loop of (3)+(5) as a 4-state [`ClosedLoop`] ([`TvLaw::reduced_loop`]; parameters
/// `(eps, A, K, B)`).
fn reduced_loop(small_angle: bool) -> ClosedLoop {
    law(K1, K2, EPS).reduced_loop(small_angle)
}

/// Time covered by a contraction test at gains with smallest `k_min` (see [`periods_for`]).
fn horizon(k_min: f64) -> f64 {
    HORIZON_S.max(10.0 / k_min)
}

/// The worst contraction of `cl` at parameters `p` over `n_pts` Halton points of its unit
/// sphere (weights of the loop, weight-0 components in `[-zb, zb]`), by the generic test
/// [`homogeneous::worst_ratio`].
fn factor(
    cl: &ClosedLoop,
    p: &[f64],
    zb: &[f64],
    n_pts: usize,
    seed: u64,
    k_min: f64,
) -> Option<Contraction> {
    let w = cl.weights.as_deref()?;
    homogeneous::worst_ratio(cl, p, w, zb, n_pts, seed, horizon(k_min)).ok()
}

/// What one long simulation shows over its last period (the per-component convergence check,
/// over the whole period, not only at the stroboscopic times).
struct LastPeriod {
    /// Largest |x_i| over the last period.
    amp: Vec<f64>,
    /// Largest |u|, |psi| there.
    inputs: [f64; 2],
    /// Largest |beta - beta_d| there.
    beta_tracking: f64,
    /// |X_i| at the final stroboscopic time `t = N 2 pi eps`.
    strobe: Vec<f64>,
}

fn last_period(cl: &ClosedLoop, x0: SVector<f64, 6>, periods: usize) -> crate::Result<LastPeriod> {
    let l = law(K1, K2, EPS);
    let t1 = l.period() * periods as f64;
    let sol = solve(cl.field::<6>(&cl.nominal), 0.0, x0, t1, &opts())?;
    let mut out = LastPeriod {
        amp: vec![0.0; 6],
        inputs: [0.0; 2],
        beta_tracking: 0.0,
        strobe: sol.last().iter().map(|v| v.abs()).collect(),
    };
    for k in 0..=200 {
        let t = (t1 - l.period() + l.period() * k as f64 / 200.0).min(t1);
        let x = sol.at(t)?;
        let xa: [f64; 6] = x.into();
        // the inputs and beta_d of the law (5), by its AD form
        let u = l.control(t, &xa);
        let d = l.desired_with_rates(t, &xa);
        for i in 0..6 {
            out.amp[i] = out.amp[i].max(x[i].abs());
        }
        out.inputs[0] = out.inputs[0].max(u[0].abs());
        out.inputs[1] = out.inputs[1].max(u[1].abs());
        out.beta_tracking = out.beta_tracking.max((xa[5] - d[1]).abs());
    }
    Ok(out)
}

/// Largest `|beta_d(delta_lambda p, t) - beta_d(p, t)|` over sampled `(p, t)` and `lambdas`:
/// 0 up to rounding when `beta_d` is homogeneous of degree 0.
fn beta_d_degree0_residual(l: &TvLaw, cfg: &RunConfig, lambdas: &[f64]) -> (f64, usize) {
    let mut rng = Rng::new(cfg.seed, 72);
    let states = random_pos(&mut rng, cfg.pick(100, 20));
    let mut worst = 0.0f64;
    for x in &states {
        let t = rng.range(0.0, l.period());
        let p: [f64; 4] = (*x).into();
        let b = l.desired(&p, t).1;
        for &lam in lambdas {
            let q = p.map(|v| lam * v);
            worst = worst.max((l.desired(&q, t).1 - b).abs());
        }
    }
    (worst, states.len())
}

/// The growth rate per unit of time of a threshold cell (its rate per period over the period
/// `2 pi eps`).
fn rate_per_time(eps: f64, c: &RateCell) -> Option<f64> {
    c.log_radius.map(|r| r / (2.0 * std::f64::consts::PI * eps))
}

/// The generic analyses of the full loop that `tv.stabilizes` rests on.
struct Generic {
    cl: ClosedLoop,
    /// `periodic.threshold` (growth rate of the homogeneous period map, its finite-horizon
    /// lower bound).
    thr: Option<ThresholdOutcome>,
    /// The dilation weights found (`periodic.homogeneous`, degree 0).
    weights: Option<Vec<f64>>,
    /// The growth rate at the nominal `(K1, K2, EPS)`, converged to its tolerance.
    nominal: Option<Result<HomogeneousGrowth, String>>,
}

impl Generic {
    fn new(cfg: &RunConfig) -> Self {
        let mut g = Generic::loop_only(cfg);
        g.thr = an::threshold(&g.cl, cfg);
        g.nominal = g
            .weights
            .as_ref()
            .map(|w| homogeneous::growth_at(&g.cl, &g.cl.nominal, w, cfg, 0.0));
        g
    }
    /// The loop and its dilation weights only (no threshold sweep, no growth rate).
    fn loop_only(cfg: &RunConfig) -> Self {
        let cl = full_loop();
        let h = an::homogeneity(&cl, &cl.nominal, cfg.seed);
        let weights = homogeneous::degree_zero_weights(&h).map(<[f64]>::to_vec);
        Generic {
            cl,
            thr: None,
            weights,
            nominal: None,
        }
    }
    fn bound(&self) -> Option<&ContractionBound> {
        self.thr.as_ref()?.lower_bound_detail.as_ref()
    }
    /// The box of the weight-0 components: the lower bound's, else computed the same way
    /// ([`homogeneous::zero_component_box`]); zero without weights.
    fn zero_box(&self, cfg: &RunConfig) -> Vec<f64> {
        if let Some(b) = self.bound().filter(|b| b.zero_box.len() == 6) {
            return b.zero_box.clone();
        }
        self.weights
            .as_ref()
            .and_then(|w| homogeneous::zero_component_box(&self.cl, w, cfg).ok())
            .unwrap_or_else(|| vec![0.0; 6])
    }
    fn nominal_rate(&self) -> Option<&HomogeneousGrowth> {
        self.nominal
            .as_ref()?
            .as_ref()
            .ok()
            .filter(|g| g.sign_settled())
    }
}

/// What the generic analyses found about the loop's structure: homogeneity (degree 0, the
/// weights) and differentiability at the origin (Floquet multipliers or not).
fn structure_words(g: &Generic) -> String {
    let hom = match &g.weights {
        Some(w) => format!(
            "periodic.homogeneous confirms that it is homogeneous of degree 0 for the weights {} (tv.homogeneous), so its \
             period map P commutes with the dilation",
            p(w)
        ),
        None => "periodic.homogeneous does not confirm homogeneity of degree 0".to_string(),
    };
    let diff = match an::differentiable_at_eq(&g.cl, &g.cl.nominal) {
        Ok(()) => "it is differentiable at 0".to_string(),
        Err(why) => format!("it has no Floquet multipliers: {why}"),
    };
    format!("{hom}; {diff}")
}

fn stabilizes(cfg: &RunConfig) -> crate::Result<(Claim, Vec<Figure>)> {
    let g = Generic::new(cfg);
    let cl = &g.cl;
    let red = [reduced_loop(false), reduced_loop(true)];
    let n_pts = cfg.pick(96, 16);
    let zb = g.zero_box(cfg);
    let k_min = K1.min(K2);
    // contraction against eps at the nominal gains: the full loop and the two reduced loops
    let eps_grid: Vec<f64> = if cfg.quick {
        vec![0.05, 0.1, 0.2, 0.4, 0.8]
    } else {
        vec![
            0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0,
        ]
    };
    let cells = crate::sweep::map_cells(
        cfg,
        "tv.stabilizes/contraction-vs-eps",
        eps_grid.len(),
        |i| {
            let e = eps_grid[i];
            let f = |c: &ClosedLoop, p: &[f64], zb: &[f64]| {
                factor(c, p, zb, n_pts, cfg.seed, k_min).map(|r| r.factor_per_period)
            };
            let r = |c: &ClosedLoop| f(c, &c.params_with(0, e), &[0.0; 4]);
            (f(cl, &[K1, K2, e], &zb), r(&red[0]), r(&red[1]))
        },
    );
    let full: Vec<Option<f64>> = cells.iter().map(|c| c.0).collect();
    let red_true: Vec<Option<f64>> = cells.iter().map(|c| c.1).collect();
    let red_small: Vec<Option<f64>> = cells.iter().map(|c| c.2).collect();
    let eps0 = g.thr.as_ref().and_then(|t| t.eps0_estimate);
    let eps0_lower = g.bound().and_then(|b| b.bound);
    let nominal = factor(cl, &cl.nominal, &zb, n_pts, cfg.seed, k_min);
    // independent check of the bound: a 4 times denser, differently shifted sphere sample just
    // below and above it (5 % margins)
    let bound_check = eps0_lower.map(|e| {
        let at = |v: f64| {
            factor(
                cl,
                &[K1, K2, v],
                &zb,
                4 * n_pts,
                cfg.seed ^ 0x0de5_e000,
                k_min,
            )
            .map(|r| r.factor_per_period)
        };
        (at(0.95 * e), at(1.05 * e))
    });
    // per-component check from a small initial state at the nominal eps
    let x0 = SVector::<f64, 6>::new(1e-3, 0.0, -1e-3, 0.0, 0.0, 0.0);
    let periods = periods_for(EPS, k_min) * 2;
    let last = last_period(cl, x0, periods)?;
    let amp = last.amp.clone();
    // the same from a 1000 times smaller initial state (the weight-0 component is not scaled
    // by the dilation; its amplitude shows whether it shrinks with the state)
    let last_small = last_period(cl, x0 * 1e-3, periods)?;
    let lambdas = [1e-3, 1e3];
    let (beta_d_residual, beta_d_samples) =
        beta_d_degree0_residual(&law(K1, K2, EPS), cfg, &lambdas);
    // the gains' role: factor per period at eps nominal for k1 = k2 = k
    let gain_ks = [0.1, 0.25, 1.0, 4.0, 16.0];
    let gain_scan: Vec<Option<f64>> =
        crate::sweep::map_cells(cfg, "tv.stabilizes/gain-scan", gain_ks.len(), |i| {
            let k = gain_ks[i];
            factor(cl, &[k, k, EPS], &zb, n_pts, cfg.seed, k).map(|r| r.factor_per_period)
        });
    let all_gains_contract = gain_scan.iter().all(|g| g.is_some_and(|f| f < 1.0));
    let w = g.weights.clone().unwrap_or_default();
    let size0 = x0
        .iter()
        .zip(&w)
        .filter(|(_, w)| **w > 0.0)
        .map(|(x, w)| x.abs().powf(2.0 / w))
        .sum::<f64>()
        .sqrt();
    let converged: Vec<bool> = (0..6)
        .map(|i| {
            if w.get(i).is_some_and(|&w| w > 0.0) {
                amp[i] < CONVERGED_FRACTION * size0
            } else {
                amp[i] < CONVERGED_FRACTION
            }
        })
        .collect();
    let not_converging: Vec<&str> = (0..6).filter(|&i| !converged[i]).map(|i| FULL[i]).collect();
    // two methods on the positive-weight part at the nominal eps: the asymptotic rate and the
    // finite-horizon contraction; they must agree
    let by_rate = g.nominal_rate().map(|r| r.rate_per_period < 0.0);
    let by_contraction = nominal.as_ref().map(|r| r.worst_ratio < 1.0);
    let pos_stable = match (by_rate, by_contraction) {
        (Some(a), Some(b)) if a == b => Some(a),
        _ => None,
    };
    let verdict = match (pos_stable, not_converging.is_empty()) {
        (Some(true), true) => Verdict::Holds,
        // a component that keeps an amplitude of order 1 from arbitrarily small states: the
        // origin is not asymptotically stable at this eps
        (Some(true), false) => Verdict::Fails,
        _ => Verdict::Inconclusive,
    };
    let nominal_factor = nominal.as_ref().map(|r| r.factor_per_period);
    let nominal_rate = g.nominal_rate().map(|r| r.rate_per_time);
    let (gopts, n_starts) = homogeneous::growth_options(cfg, 0.0);
    let mut c = claim(
        "tv.stabilizes",
        "Sec. 4, Prop. 2",
        "For suitable k1, k2 > 0 there is eps0 such that for every eps in (0, eps0) and large enough k1, k2, feedback (5) \
         locally exponentially stabilizes system (3).",
        verdict,
        format!(
            "The full closed loop (3)+(5), built as a closed-loop system from model (3) and law (5) (the same loop as \
             models/x4-tv-loop.toml), goes through the generic analyses that a model file's loop gets. {}. eps0 \
             (periodic.threshold): {}. Lower bound: {}. At eps = {EPS}: {} ({n_starts} starts, at most {} periods) and, as a \
             second method, the worst ratio |P^N X| / |X| over {n_pts} Halton points on the sphere (the weight-0 beta \
             uniform in the lower bound's box), N periods covering max({HORIZON_S} s, 10 / min(k1, k2)); the two must agree. \
             k1 = {K1}, k2 = {K2}. Every component is then checked over the whole last of {periods} periods from \
             X0 = (1e-3, 0, -1e-3, 0, 0, 0) at eps = {EPS}, not only at the stroboscopic times.",
            structure_words(&g),
            g.thr.as_ref().map_or("not computed", |t| t.method.as_str()),
            g.bound().map_or("not computed".to_string(), |b| format!(
                "the largest eps found by bisection at which N periods covering {} time units contract every one of {} sphere points (beta in [-{}, {}], the range that one period drives it through)",
                b.horizon,
                b.points,
                p(&b.zero_box.get(5)),
                p(&b.zero_box.get(5))
            )),
            match (g.nominal_rate(), g.nominal.as_ref()) {
                (Some(r), _) if r.converged => format!("the growth rate converged to {GROWTH_TOL:e} per period"),
                (Some(_), _) => "the growth rate's sign settled without converging".to_string(),
                (None, Some(Err(e))) => format!("the growth rate failed: {e}"),
                (None, _) => "no settled growth rate".to_string(),
            },
            gopts.max_periods
        ),
        json!({
            "eps0_estimate": eps0.map(fin).unwrap_or(Value::Null),
            "eps0_bracket": g.thr.as_ref().and_then(|t| t.bracket),
            "eps0_reason_none": g.thr.as_ref().and_then(|t| t.cells.iter().find_map(|c| c.error.clone())),
            "threshold_method": g.thr.as_ref().map(|t| t.method.clone()),
            "growth_scan_eps": g.thr.as_ref().map(|t| t.grid.clone()),
            "growth_scan_rate_per_period": g.thr.as_ref().map(|t| t.cells.iter().map(|c| c.log_radius.map(fin)).collect::<Vec<_>>()),
            "growth_starts": n_starts,
            "growth_tol_per_period": GROWTH_TOL,
            "growth_max_periods": gopts.max_periods,
            "growth_nominal": g.nominal.as_ref().map(|r| match r { Ok(g) => json!(g), Err(e) => json!({"error": e}) }),
            "weights_found": g.weights,
        }),
    );
    let more = json!({
            "eps0_lower_bound": eps0_lower.map(fin).unwrap_or(Value::Null),
            "eps0_lower_bound_detail": g.bound(),
            "eps0_lower_bound_check_dense_sphere_points": 4 * n_pts,
            "eps0_lower_bound_check_factor_at_0.95": bound_check.and_then(|c| c.0).map(fin).unwrap_or(Value::Null),
            "eps0_lower_bound_check_factor_at_1.05": bound_check.and_then(|c| c.1).map(fin).unwrap_or(Value::Null),
            "k1": K1, "k2": K2, "eps_nominal": EPS,
            "sphere_points": n_pts, "zero_box": zb, "horizon_s": horizon(k_min),
            "factor_per_period_nominal": nominal_factor.map(fin).unwrap_or(Value::Null),
            "worst_point_nominal": nominal.as_ref().map(|r| fins(&r.worst_point)).unwrap_or(Value::Null),
            "periods_nominal": nominal.as_ref().map(|r| r.periods),
            "eps_grid": eps_grid,
            "factor_full": full.iter().map(|v| v.map(fin).unwrap_or(Value::Null)).collect::<Vec<_>>(),
            "factor_reduced_true": red_true.iter().map(|v| v.map(fin).unwrap_or(Value::Null)).collect::<Vec<_>>(),
            "factor_reduced_small_angle": red_small.iter().map(|v| v.map(fin).unwrap_or(Value::Null)).collect::<Vec<_>>(),
            "last_period_max_abs": fins(&amp),
            "last_period_max_abs_scaled_1e-3": fins(&last_small.amp),
            "last_period_max_abs_u_psi": fins(&last.inputs),
            "last_period_max_abs_beta_minus_beta_d": fin(last.beta_tracking),
            "final_strobe_abs": fins(&last.strobe),
            "beta_d_degree0_residual": fin(beta_d_residual),
            "beta_d_degree0_samples": beta_d_samples,
            "beta_d_degree0_lambdas": lambdas,
            "gain_scan_k": gain_ks,
            "gain_scan_factor": gain_scan.iter().map(|g| g.map(fin).unwrap_or(Value::Null)).collect::<Vec<_>>(),
            "all_sampled_gains_contract": all_gains_contract,
            "initial_size": size0,
            "components_not_converging": not_converging,
    });
    if let (Some(ev), Value::Object(m)) = (c.evidence.as_object_mut(), more) {
        ev.extend(m);
    }
    if verdict == Verdict::Fails {
        c.correction = Some(stabilizes_correction(&StabilizesFacts {
            eps0,
            eps0_lower,
            nominal_factor,
            nominal_rate,
            not_converging: &not_converging,
            last: &last,
            last_small: &last_small,
            size0,
            beta_d_residual,
            lambdas: &lambdas,
            gain_ks: &gain_ks,
            all_gains_contract,
        }));
    }
    let figs = stabilizes_figures(
        &eps_grid,
        &full,
        &red_true,
        &red_small,
        g.thr.as_ref(),
        eps0_lower,
    );
    c.details = vec![
        para(format!(
            "eps0 (asymptotic growth rate of the period map reaching 0): {}; finite-horizon lower bound {}. Growth rate at \
             eps = {EPS}: {} per second; worst factor per period over N periods there: {}, worst sphere point {}.",
            p(&eps0),
            p(&eps0_lower),
            p(&nominal_rate),
            p(&nominal_factor),
            p(&nominal.as_ref().map(|r| r.worst_point.clone()))
        )),
        Block::Para(vec![
            text("Per-component check over the last period: largest |x_i| "),
            Inline::Code(
                amp.iter()
                    .map(|a| format!("{a:.3e}"))
                    .collect::<Vec<_>>()
                    .join(", "),
            ),
            text(format!(
                " from an initial state of size {size0:.1e}; not converging: {}.",
                if not_converging.is_empty() {
                    "none".to_string()
                } else {
                    not_converging.join(", ")
                }
            )),
        ]),
        para(format!(
            "Largest |u|, |psi| over the last period: {:.2e}, {:.2e} (Fig. 4).",
            last.inputs[0], last.inputs[1]
        )),
        Block::Figure(figs[1].name.clone()),
        Block::Figure(figs[0].name.clone()),
        Block::Figure("fig3-tv-states".into()),
        Block::Figure("fig4-tv-inputs".into()),
    ];
    Ok((c, figs))
}

/// The computed values the correction of `tv.stabilizes` is written from.
struct StabilizesFacts<'a> {
    eps0: Option<f64>,
    eps0_lower: Option<f64>,
    nominal_factor: Option<f64>,
    nominal_rate: Option<f64>,
    not_converging: &'a [&'a str],
    last: &'a LastPeriod,
    last_small: &'a LastPeriod,
    size0: f64,
    beta_d_residual: f64,
    lambdas: &'a [f64],
    gain_ks: &'a [f64],
    all_gains_contract: bool,
}

/// The corrected statement: each sentence states what a computed value shows, and only when
/// it shows it.
fn stabilizes_correction(f: &StabilizesFacts) -> String {
    let mut s = format!(
        "With k1 = k2 = {K1}: the components (x, x1, y, y1, alpha) converge to 0 exponentially at eps = {EPS} (growth rate \
         {} per second, worst factor {} per period); the growth rate reaches 0 at eps0 = {} (finite-horizon lower bound {}). \
         But {} does not converge: from an initial state of size {:.1e} its largest value over the last period is {}.",
        p(&f.nominal_rate),
        p(&f.nominal_factor),
        p(&f.eps0),
        p(&f.eps0_lower),
        f.not_converging.join(", "),
        f.size0,
        f.not_converging
            .iter()
            .map(|n| format!(
                "{n}: {:.3}",
                f.last.amp[FULL.iter().position(|m| m == n).unwrap_or(0)]
            ))
            .collect::<Vec<_>>()
            .join(", "),
    );
    if f.not_converging.contains(&"beta") {
        let (b, bs) = (f.last.amp[5], f.last_small.amp[5]);
        // beta follows beta_d when the tracking error is small against beta itself
        if f.last.beta_tracking < CONVERGED_FRACTION * b {
            s += &format!(
                " beta follows beta_d of (5) (largest |beta - beta_d| over that period {:.1e}).",
                f.last.beta_tracking
            );
        }
        if f.beta_d_residual < HOMOG_TOL {
            s += &format!(
                " beta_d is homogeneous of degree 0 in (x, x1, y, y1) (unchanged, up to {:.1e}, when the state is scaled by {}), \
                 so it does not shrink with the state.",
                f.beta_d_residual,
                p(&f.lambdas)
            );
        }
        s += &format!(
            " From a 1000 times smaller initial state the largest |beta| over the last period is {bs:.3} ({:.3} times the \
             former); at the final stroboscopic time t = N 2 pi eps, |beta| = {:.1e}.",
            bs / b,
            f.last.strobe[5]
        );
        s += " So (5) does not stabilize the origin of (3) at this eps; it stabilizes (x, x1, y, y1, alpha).";
    }
    s += &format!(
        " At eps = {EPS}, {} of k1 = k2 in {} give a worst factor per period below 1; see gain-region.tv.",
        if f.all_gains_contract {
            "all"
        } else {
            "not all"
        },
        p(&f.gain_ks)
    );
    s
}

fn stabilizes_figures(
    eps_grid: &[f64],
    full: &[Option<f64>],
    red_true: &[Option<f64>],
    red_small: &[Option<f64>],
    thr: Option<&ThresholdOutcome>,
    eps0_lower: Option<f64>,
) -> Vec<Figure> {
    let series = |label: &str, v: &[Option<f64>], style| Series {
        label: label.into(),
        points: eps_grid
            .iter()
            .zip(v)
            .filter_map(|(&e, f)| f.map(|f| (e, f)))
            .collect(),
        style,
    };
    let (e_first, e_last) = (eps_grid[0], *eps_grid.last().unwrap_or(&1.0));
    let contraction = Figure {
        name: "tv-contraction-vs-eps".into(),
        caption: format!(
            "Worst contraction factor per period over N periods on the unit sphere against eps (k1 = k2 = {K1}): the full \
             loop (3)+(5), the exact reduced loop and the small-angle reduced loop (7). Below 1: contraction over the horizon \
             (a finite-horizon test; its threshold is the lower bound of eps0)."
        ),
        plot: Plot::Lines(LinePlot {
            title: "Contraction factor per period".into(),
            x_label: "eps [s]".into(),
            y_label: "factor per period [-]".into(),
            series: vec![
                series("full loop (3)+(5)", full, SeriesStyle::Line),
                series("reduced, true sin/cos", red_true, SeriesStyle::Dashed),
                series("reduced (7), small angle", red_small, SeriesStyle::Points),
                Series {
                    label: "1".into(),
                    points: vec![(e_first, 1.0), (e_last, 1.0)],
                    style: SeriesStyle::Dashed,
                },
            ],
            vlines: eps0_lower
                .map(|e| vec![(e, "lower bound".to_string())])
                .unwrap_or_default(),
            log_y: true,
            equal_aspect: false,
        }),
    };
    // the threshold sweep's own grid, with the bisection's last bracket as its zero marker
    let rates: Vec<(f64, f64)> = thr.map_or_else(Vec::new, |t| {
        t.grid
            .iter()
            .zip(&t.cells)
            .filter_map(|(&e, c)| rate_per_time(e, c).map(|r| (e, r)))
            .collect()
    });
    let growth = Figure {
        name: "tv-growth-vs-eps".into(),
        caption: format!(
            "Asymptotic growth rate per second of the period map of the full loop (3)+(5) on (x, x1, y, y1, alpha) against \
             eps (k1 = k2 = {K1}), by renormalised iteration (largest over the starts), on the grid of the generic \
             periodic.threshold sweep. Below 0: exponential stability of those components; eps0 where it reaches 0 (bisected)."
        ),
        plot: Plot::Lines(LinePlot {
            title: "Asymptotic growth rate".into(),
            x_label: "eps [s]".into(),
            y_label: "growth rate [1/s]".into(),
            series: vec![
                Series {
                    label: "full loop (3)+(5)".into(),
                    points: rates,
                    style: SeriesStyle::Line,
                },
                Series {
                    label: "0".into(),
                    points: vec![(e_first, 0.0), (e_last, 0.0)],
                    style: SeriesStyle::Dashed,
                },
            ],
            vlines: thr
                .and_then(|t| t.eps0_estimate)
                .map(|e| vec![(e, "eps0".to_string())])
                .unwrap_or_default(),
            log_y: false,
            equal_aspect: false,
        }),
    };
    vec![contraction, growth]
}

// ---------------------------------------------------------------------------------------------

fn gain_region(cfg: &RunConfig) -> crate::Result<(Analysis, Vec<Figure>)> {
    let n_pts = cfg.pick(48, 6);
    let g = Generic::loop_only(cfg);
    let zb = g.zero_box(cfg);
    let ks: Vec<f64> = if cfg.quick {
        vec![0.25, 1.0, 4.0]
    } else {
        vec![0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0]
    };
    let eps_grid: Vec<f64> = if cfg.quick {
        vec![0.1, 0.4, 0.8]
    } else {
        vec![
            0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6, 0.65, 0.7, 0.8, 1.0,
        ]
    };
    let eps_fixed = 0.4;
    // jobs: (k1, k2, eps) for both planes, flattened for the parallel map
    let mut cells: Vec<(f64, f64, f64)> = vec![];
    for &e in &eps_grid {
        for &k in &ks {
            cells.push((k, k, e));
        }
    }
    let n_plane1 = cells.len();
    for &k2 in &ks {
        for &k1 in &ks {
            cells.push((k1, k2, eps_fixed));
        }
    }
    // one sweep cell per grid cell: the worst ratio over the sphere points, as a factor per
    // period (None when an integration fails, then shown as infinite: not contracting)
    let factors: Vec<Option<f64>> =
        crate::sweep::map_cells(cfg, "gain-region.tv/grids", cells.len(), |c| {
            let (k1, k2, e) = cells[c];
            factor(
                &g.cl,
                &[k1, k2, e],
                &zb,
                n_pts,
                cfg.seed ^ 0x6a1e,
                k1.min(k2),
            )
            .map(|r| r.factor_per_period)
        });
    let factors: Vec<f64> = factors
        .into_iter()
        .map(|f| f.unwrap_or(f64::INFINITY))
        .collect();
    const CAP: f64 = 3.0; // colour range of the heatmaps
    let z1: Vec<Vec<f64>> = (0..eps_grid.len())
        .map(|ie| {
            (0..ks.len())
                .map(|ik| factors[ie * ks.len() + ik].min(CAP))
                .collect()
        })
        .collect();
    let z2: Vec<Vec<f64>> = (0..ks.len())
        .map(|i2| {
            (0..ks.len())
                .map(|i1| factors[n_plane1 + i2 * ks.len() + i1].min(CAP))
                .collect()
        })
        .collect();
    let stable1 = factors[..n_plane1].iter().filter(|&&f| f < 1.0).count();
    let stable2 = factors[n_plane1..].iter().filter(|&&f| f < 1.0).count();
    // per k the largest stable eps of the grid
    let eps_max_by_k: Vec<Value> = (0..ks.len())
        .map(|ik| {
            let m = (0..eps_grid.len())
                .filter(|&ie| factors[ie * ks.len() + ik] < 1.0)
                .map(|ie| eps_grid[ie])
                .fold(f64::NAN, f64::max);
            fin(m)
        })
        .collect();
    let figs = vec![
        Figure {
            name: "gain-region-tv-k-eps".into(),
            caption: format!(
                "Worst contraction factor per period of the full loop (3)+(5) over the (k1 = k2 = k, eps) grid ({n_pts} sphere \
                 points per cell, capped at {CAP}); the level 1 is the stability boundary."
            ),
            plot: Plot::Heatmap(Heatmap {
                title: "gain-region.tv: k1 = k2 = k".into(),
                x_label: "k [1/s]".into(),
                y_label: "eps [s]".into(),
                z_label: "factor per period [-]".into(),
                x: ks.clone(),
                y: eps_grid.clone(),
                z: z1.clone(),
                level: Some(1.0),
            }),
        },
        Figure {
            name: "gain-region-tv-k1-k2".into(),
            caption: format!(
                "Worst contraction factor per period of the full loop over the (k1, k2) grid at eps = {eps_fixed} ({n_pts} sphere \
                 points per cell); level 1 is the stability boundary."
            ),
            plot: Plot::Heatmap(Heatmap {
                title: format!("gain-region.tv: eps = {eps_fixed}"),
                x_label: "k1 [1/s]".into(),
                y_label: "k2 [1/s]".into(),
                z_label: "factor per period [-]".into(),
                x: ks.clone(),
                y: ks.clone(),
                z: z2.clone(),
                level: Some(1.0),
            }),
        },
    ];
    let a = Analysis {
        id: "gain-region.tv".into(),
        summary: format!(
            "Contraction of the one-period map of the full loop (3)+(5) over gains and eps: {stable1} of {n_plane1} (k, eps) cells \
             and {stable2} of {} (k1, k2) cells at eps = {eps_fixed} contract; largest contracting eps of the grid per k \
             (k = {}): {}.",
            ks.len() * ks.len(),
            p(&ks),
            eps_max_by_k
                .iter()
                .map(|v| v.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
        evidence: json!({
            "k_grid": ks, "eps_grid": eps_grid, "eps_fixed": eps_fixed,
            "sphere_points": n_pts, "sphere": "Halton points on the unit sphere of (x, x1, y, y1, alpha), beta uniform in [-b, b] (zero_box)",
            "zero_box": zb,
            "periods_rule": "N covers max(10 s, 10 / min(k1, k2)) and at least 4 periods",
            "factor_k_eps": z1.iter().map(|r| fins(r)).collect::<Vec<_>>(),
            "factor_k1_k2": z2.iter().map(|r| fins(r)).collect::<Vec<_>>(),
            "cap": CAP,
            "largest_contracting_eps_by_k": eps_max_by_k,
        }),
        details: vec![
            para(
                "Each cell: the worst ratio |P^N X| / |X| over the sphere points, as a factor per period (capped for the colour scale).",
            ),
            Block::Figure("gain-region-tv-k-eps".into()),
            Block::Figure("gain-region-tv-k1-k2".into()),
        ],
    };
    Ok((a, figs))
}

// ---------------------------------------------------------------------------------------------

fn figures_3_4() -> crate::Result<Vec<Figure>> {
    let l = law(K1, K2, EPS);
    let cl = full_loop();
    let x0 = SVector::<f64, 6>::new(1.0, 0.0, 1.0, 0.0, 0.0, 0.0);
    let t1 = 15.0;
    let sol = solve(cl.field::<6>(&cl.nominal), 0.0, x0, t1, &opts())?;
    let samples = sol.sample(3001)?;
    let comp = |i: usize| -> Vec<(f64, f64)> { samples.iter().map(|(t, x)| (*t, x[i])).collect() };
    let inputs: Vec<(f64, [f64; 2])> = samples
        .iter()
        .map(|(t, x)| {
            let xa: [f64; 6] = (*x).into();
            (*t, l.control(*t, &xa))
        })
        .collect();
    let line = |label: &str, pts: Vec<(f64, f64)>| Series {
        label: label.into(),
        points: pts,
        style: SeriesStyle::Line,
    };
    let panel = |title: &str, y: &str, series: Vec<Series>| LinePlot {
        title: title.into(),
        x_label: "t [s]".into(),
        y_label: y.into(),
        series,
        ..Default::default()
    };
    let cap = format!(
        "from X0 = (x, x1, y, y1, alpha, beta) = (1 m, 0, 1 m, 0, 0, 0), k1 = k2 = {K1}, eps = {EPS}, m = 2 kg, DOP853 rtol {RTOL:e}"
    );
    Ok(vec![
        Figure {
            name: "fig3-tv-states".into(),
            caption: format!(
                "Toolkit's Fig. 3: states of the full loop (3)+(5) against time {cap}."
            ),
            plot: Plot::Panels(vec![
                panel(
                    "positions",
                    "position [m]",
                    vec![line("x", comp(0)), line("y", comp(2))],
                ),
                panel(
                    "velocities",
                    "velocity [m/s]",
                    vec![line("x1", comp(1)), line("y1", comp(3))],
                ),
                panel("alpha", "alpha [N]", vec![line("alpha", comp(4))]),
                panel("beta", "beta [rad]", vec![line("beta", comp(5))]),
            ]),
        },
        Figure {
            name: "fig4-tv-inputs".into(),
            caption: format!(
                "Toolkit's Fig. 4: the inputs u and psi of (5) along the trajectory of Fig. 3, {cap}."
            ),
            plot: Plot::Panels(vec![
                panel(
                    "u",
                    "u [N/s]",
                    vec![line("u", inputs.iter().map(|(t, u)| (*t, u[0])).collect())],
                ),
                panel(
                    "psi",
                    "psi [rad/s]",
                    vec![line(
                        "psi",
                        inputs.iter().map(|(t, u)| (*t, u[1])).collect(),
                    )],
                ),
            ]),
        },
    ])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quick(seed: u64) -> RunConfig {
        RunConfig {
            seed,
            quick: true,
            ..RunConfig::default()
        }
    }

    #[test]
    fn linearization_samples_follow_the_seed() {
        let a = linearization(&quick(0));
        let b = linearization(&quick(1));
        let key = "max_abs_diff_printed_vs_nonlinear";
        assert_ne!(a.evidence[key], b.evidence[key]);
        assert_eq!(a.verdict, b.verdict);
        assert_eq!(linearization(&quick(1)).evidence, b.evidence);
    }

    #[test]
    fn decomposition_correction_is_the_derived_h1() {
        let c = decomposition(&quick(0));
        // by hand: h1 = (0, 4 (x + x1)(y + y1)/rho, 0, 2 rho), printed with 2/rho: only h1[4]
        assert_eq!(c.verdict, Verdict::Fails, "{:?}", c.evidence);
        assert_eq!(c.evidence["differing_components"], json!(["h1[4] (y1)"]));
        assert_eq!(c.evidence["differing_components_7"], json!([]));
        let h1 = c.evidence["derived_h1"].as_str().unwrap();
        assert!(h1.ends_with(", 0, 2*rho)"), "{h1}");
        let corr = c.correction.unwrap();
        assert!(corr.contains(h1), "{corr}");
        assert!(c.evidence["canonical_form_residual_h1"].as_f64().unwrap() < 1e-12);
        // the exact reduced loop is not of degree 2 in sin(t/eps)
        assert!(
            c.evidence["third_phase_derivative_max_true_loop"]
                .as_f64()
                .unwrap()
                > 1e-3
        );
    }
}
