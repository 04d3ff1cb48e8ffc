//! Regions of attraction of polynomial systems `x' = f(x)`, `f(0) = 0`, by SOS programming.
//!
//! **Level of a fixed V** ([`max_level`]). With `m` large enough for the degrees to match, the
//! SOS program
//!
//! `maximize rho  s.t.  (x^T x)^m (V - rho) - s V' is SOS,  s is SOS`
//!
//! is linear in `(rho, s)`. Any feasible point proves: for `x != 0` with `V(x) < rho`,
//! `s(x) (-V'(x)) >= (x^T x)^m (rho - V(x)) > 0`, hence `V'(x) < 0`. With `V` positive definite
//! (checked exactly) every sublevel set `{V <= c}`, `c < rho`, is then a compact invariant set
//! that is attracted to the origin: an inner estimate of the region of attraction.
//!
//! The solver's `rho` is never reported. It is rounded down to a dyadic `rho_q`; a second
//! SDP with `rho = rho_q` fixed maximizes the smallest eigenvalue of both Gram matrices (so that
//! the answer is interior); the multiplier's Gram matrix is rounded and checked PSD exactly,
//! which defines an exact `s`; the polynomial `(x^T x)^m (V - rho_q) - s V'` is then formed
//! exactly and its Gram matrix rounded, projected exactly and checked PSD exactly
//! ([`super::sos::validate_gram`]). If anything fails the level is backed off and the check
//! repeated; only a level that passed is reported.
//!
//! **Search of V** ([`search`]): V-s iteration from the quadratic Lyapunov function of the
//! linearization ([`super::linear`]): alternately the level (and multiplier `s`) for fixed `V`,
//! and a new `V` for fixed `s` and level, minimizing the integral of `V` over the unit box (to
//! enlarge the sublevel set) subject to the same SOS condition and `V - eps x^T x` SOS.

use super::exact::{self, Q, QMat};
use super::linear::{self, LinearOutcome};
use super::poly::{Mono, Poly, monomials};
use super::sdp::{LinExpr, Sdp, SdpStatus};
use super::sos::{self, Gram, LinPoly};
use crate::config::RunConfig;
use crate::results::{Claim, Verdict, display, para};
use nalgebra::DMatrix;
use num_traits::{One, Signed, ToPrimitive, Zero};
use serde_json::json;
use std::time::Instant;

/// What the `[roa]` section of a model file asks for.
#[derive(Clone, Debug)]
pub struct RoaSpec {
    /// A fixed candidate V (in the model's state coordinates); `None`: search one.
    pub lyapunov: Option<Poly>,
    /// Degree of the searched V (even, at least 2).
    pub lyapunov_degree: u32,
    /// Degree of the SOS multiplier s (even).
    pub multiplier_degree: u32,
    /// The equilibrium (default: the origin); the analysis runs in `x - equilibrium`.
    pub equilibrium: Vec<f64>,
}

/// Upper bound on the level in the SDP (keeps it bounded for globally decreasing V; a
/// level this large is reported as found, after validation).
pub const RHO_CAP: f64 = 1e6;
/// Relative back-offs of the level tried in turn until validation succeeds.
pub const BACKOFFS: [f64; 8] = [1e-7, 1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 0.1, 0.3];
/// Grid of the rounded level: `2^-30`.
pub const LEVEL_BITS: u32 = 30;

/// A validated level certificate.
#[derive(Clone, Debug)]
pub struct LevelCertificate {
    /// The exact V (in shifted coordinates).
    pub v: Poly,
    /// The validated level (exact), and as `f64` (exact: a multiple of `2^-30`).
    pub level: Q,
    pub level_f64: f64,
    /// The solver's level before rounding and back-off (not a certificate).
    pub solver_level: f64,
    /// The relative back-off that validated.
    pub backoff: f64,
    /// The exact multiplier s.
    pub multiplier: Poly,
    /// The exponent m of `(x^T x)^m`.
    pub m: u32,
    /// Sizes of the Gram matrices (main, multiplier).
    pub gram_sizes: (usize, usize),
    /// Smallest pivot of the exact LDL^T of the main Gram matrix.
    pub min_pivot: f64,
    /// Largest change of a Gram entry by the exact projection.
    pub projection_change: f64,
    pub timing: Timing,
}

/// Wall-clock times (s) (for benchmarks; never in `results.json`).
#[derive(Clone, Copy, Debug, Default)]
pub struct Timing {
    pub solve: f64,
    pub validate: f64,
}

/// The outcome of [`max_level`].
#[derive(Clone, Debug)]
pub enum LevelOutcome {
    Validated(LevelCertificate),
    /// No validated level, with the reason (solver status, validation failures).
    Inconclusive(String),
}

enum Rho {
    Maximize,
    /// Fixed level; maximize the smallest eigenvalue of the Gram matrices.
    Centre(f64),
}

struct LevelSdp {
    sdp: Sdp,
    rho: Option<usize>,
    s: Gram,
    p: Gram,
}

fn gram_with_margin(sdp: &mut Sdp, basis: Vec<Mono>, t: Option<usize>) -> Gram {
    let var = sdp.sym(basis.len());
    let mut e = var.expr();
    if let Some(t) = t {
        for i in 0..basis.len() {
            e.get_mut(i, i).add_term(t, -1.0);
        }
    }
    sdp.psd(&e);
    Gram { basis, var }
}

fn constrain_equal(sdp: &mut Sdp, p: &LinPoly, g: &Gram) {
    for (e, q) in &g.poly() {
        let pe = p.get(e).cloned().unwrap_or_default();
        sdp.eq(&pe - q);
    }
}

/// `(x^T x)^m`.
fn xxm(n: usize, m: u32) -> Poly {
    Poly::norm2(n).pow(m)
}

/// The exponent m that lets `(x^T x)^m V` dominate `s V'` at infinity.
fn choose_m(v: &Poly, vd: &Poly, mult_deg: u32) -> u32 {
    let top = mult_deg + vd.degree();
    top.saturating_sub(v.degree()).div_ceil(2).max(1)
}

fn build_level_sdp(
    v: &Poly,
    vd: &Poly,
    mult_deg: u32,
    m: u32,
    rho: Rho,
) -> Result<LevelSdp, String> {
    let n = v.n_vars();
    let mut sdp = Sdp::new();
    let (rho_var, t) = match rho {
        Rho::Maximize => (Some(sdp.scalar_index()), None),
        Rho::Centre(_) => (None, Some(sdp.scalar_index())),
    };
    let s = gram_with_margin(&mut sdp, monomials(n, 0, mult_deg / 2), t);
    let w = xxm(n, m);
    let mut p = sos::lin_const(&w.mul(v));
    match rho {
        Rho::Maximize => {
            let r = rho_var.expect("rho variable");
            for (e, c) in w.terms() {
                p.entry(e.clone())
                    .or_default()
                    .add_term(r, -c.to_f64().unwrap_or(f64::NAN));
            }
        }
        Rho::Centre(r0) => sos::lin_add(&mut p, &sos::lin_const(&w), -r0),
    }
    sos::lin_add(&mut p, &sos::lin_mul(&s.poly(), vd), -1.0);
    let support = sos::lin_support(&p);
    let basis = sos::newton_basis(n, &support);
    let pairs = sos::gram_pairs(&basis);
    if let Some(e) = support.iter().find(|e| !pairs.contains_key(*e)) {
        return Err(format!(
            "monomial {e:?} of the SOS condition is outside its Newton basis"
        ));
    }
    let g = gram_with_margin(&mut sdp, basis, t);
    constrain_equal(&mut sdp, &p, &g);
    match (rho_var, t) {
        (Some(r), _) => {
            sdp.nonneg(&LinExpr::constant(RHO_CAP) - &LinExpr::var(r));
            sdp.minimize(LinExpr::var(r).scaled(-1.0));
        }
        (None, Some(t)) => {
            sdp.nonneg(&LinExpr::constant(1.0) - &LinExpr::var(t));
            sdp.minimize(LinExpr::var(t).scaled(-1.0));
        }
        _ => unreachable!("one of rho and t is a variable"),
    }
    Ok(LevelSdp {
        sdp,
        rho: rho_var,
        s,
        p: g,
    })
}

/// `floor(x * 2^bits) / 2^bits`, exactly.
fn floor_dyadic(x: f64, bits: u32) -> Option<Q> {
    let scale = 2f64.powi(bits as i32);
    let k = exact::exact((x * scale).floor())?;
    Some(k / Q::from_integer(num_bigint::BigInt::one() << bits))
}

/// The largest validated level of a fixed `v` for `x' = f(x)` with multiplier degree
/// `mult_deg` (see the module documentation).
///
/// # Errors
/// Only internal failures of the solver setup.
pub fn max_level(f: &[Poly], v: &Poly, mult_deg: u32) -> crate::Result<LevelOutcome> {
    let mult_deg = mult_deg - mult_deg % 2;
    let vd = v.lie(f);
    let m = choose_m(v, &vd, mult_deg);
    let t0 = Instant::now();
    let lvl = match build_level_sdp(v, &vd, mult_deg, m, Rho::Maximize) {
        Ok(l) => l,
        Err(why) => return Ok(LevelOutcome::Inconclusive(why)),
    };
    let sol = lvl.sdp.solve().map_err(crate::Error::Internal)?;
    let mut solve = t0.elapsed().as_secs_f64();
    if sol.status != SdpStatus::Solved {
        return Ok(LevelOutcome::Inconclusive(format!(
            "level SDP: solver status {:?}",
            sol.status
        )));
    }
    let rho_star = sol.x[lvl.rho.expect("rho variable")];
    if rho_star.is_nan() || rho_star <= 0.0 {
        return Ok(LevelOutcome::Inconclusive(format!(
            "level SDP gives no positive level (rho = {rho_star:e})"
        )));
    }
    let n = v.n_vars();
    let w = xxm(n, m);
    let mut validate = 0.0;
    let mut failures = vec![];
    for &b in &BACKOFFS {
        let Some(rho_q) = floor_dyadic(rho_star * (1.0 - b), LEVEL_BITS) else {
            break;
        };
        if !rho_q.is_positive() {
            break;
        }
        let rho_f = rho_q.to_f64().unwrap_or(f64::NAN);
        let t1 = Instant::now();
        let centre = match build_level_sdp(v, &vd, mult_deg, m, Rho::Centre(rho_f)) {
            Ok(c) => c,
            Err(why) => return Ok(LevelOutcome::Inconclusive(why)),
        };
        let csol = centre.sdp.solve().map_err(crate::Error::Internal)?;
        solve += t1.elapsed().as_secs_f64();
        if csol.status != SdpStatus::Solved {
            failures.push(format!(
                "back-off {b:e}: centring SDP status {:?}",
                csol.status
            ));
            continue;
        }
        let t2 = Instant::now();
        let checked = validate_level(v, &vd, &w, &rho_q, &centre, &csol.x);
        validate += t2.elapsed().as_secs_f64();
        match checked {
            Ok((s_exact, cert)) => {
                return Ok(LevelOutcome::Validated(LevelCertificate {
                    v: v.clone(),
                    level: rho_q,
                    level_f64: rho_f,
                    solver_level: rho_star,
                    backoff: b,
                    multiplier: s_exact,
                    m,
                    gram_sizes: (centre.p.basis.len(), centre.s.basis.len()),
                    min_pivot: cert.definiteness.min_pivot,
                    projection_change: cert.projection_change,
                    timing: Timing { solve, validate },
                }));
            }
            Err(why) => failures.push(format!("back-off {b:e}: {why}")),
        }
    }
    Ok(LevelOutcome::Inconclusive(format!(
        "no level passed exact validation (solver level {rho_star:.6}): {}",
        failures.join("; ")
    )))
}

/// Try to certify one given level `rho` exactly (no back-off): the centring SDP at `rho`,
/// then the exact validation of [`max_level`]. `Ok(Err(why))` when it does not validate; a
/// level above the true limit can never validate, whatever the solver says.
///
/// # Errors
/// Only internal failures of the solver setup.
pub fn certify_level(
    f: &[Poly],
    v: &Poly,
    mult_deg: u32,
    rho: &Q,
) -> crate::Result<Result<Poly, String>> {
    let mult_deg = mult_deg - mult_deg % 2;
    let vd = v.lie(f);
    let m = choose_m(v, &vd, mult_deg);
    let rho_f = rho.to_f64().unwrap_or(f64::NAN);
    let centre = match build_level_sdp(v, &vd, mult_deg, m, Rho::Centre(rho_f)) {
        Ok(c) => c,
        Err(why) => return Ok(Err(why)),
    };
    let sol = centre.sdp.solve().map_err(crate::Error::Internal)?;
    if sol.status != SdpStatus::Solved {
        return Ok(Err(format!("centring SDP status {:?}", sol.status)));
    }
    let w = xxm(v.n_vars(), m);
    Ok(validate_level(v, &vd, &w, rho, &centre, &sol.x).map(|(s, _)| s))
}

fn validate_level(
    v: &Poly,
    vd: &Poly,
    w: &Poly,
    rho_q: &Q,
    centre: &LevelSdp,
    x: &[f64],
) -> Result<(Poly, sos::GramCertificate), String> {
    let n = v.n_vars();
    let qs = exact::round_symmetric(&centre.s.value(x), sos::GRAM_BITS).ok_or("non-finite s")?;
    if !exact::definiteness(&qs).positive_semidefinite {
        return Err("rounded multiplier Gram matrix is not PSD (exact LDL^T)".into());
    }
    let s = sos::gram_to_poly(n, &centre.s.basis, &qs);
    let level_part = w.mul(&(v - &Poly::constant(n, rho_q.clone())));
    let p = &level_part - &s.mul(vd);
    let cert = sos::validate_gram(&p, &centre.p.basis, &centre.p.value(x))?;
    Ok((s, cert))
}

/// Is the quadratic form (or polynomial) `v` positive definite? Exactly: for a quadratic form
/// its matrix by LDL^T; otherwise `v - eps x^T x` proven SOS for a small dyadic `eps`.
pub fn positive_definite(v: &Poly) -> Result<String, String> {
    let n = v.n_vars();
    if v.terms().keys().any(|e| e.iter().sum::<u32>() < 2) {
        return Err(
            "V has constant or linear terms: V(0) = 0 with a minimum there is required".into(),
        );
    }
    if v.degree() == 2 {
        let mut m: QMat = vec![vec![Q::zero(); n]; n];
        let half = Q::new(1.into(), 2.into());
        for (e, c) in v.terms() {
            let idx: Vec<usize> = (0..n)
                .flat_map(|i| std::iter::repeat_n(i, e[i] as usize))
                .collect();
            if idx[0] == idx[1] {
                m[idx[0]][idx[0]] += c;
            } else {
                m[idx[0]][idx[1]] += c * &half;
                m[idx[1]][idx[0]] += c * &half;
            }
        }
        return if exact::definiteness(&m).positive_definite {
            Ok("quadratic form, matrix positive definite by exact LDL^T".into())
        } else {
            Err("V is a quadratic form that is not positive definite (exact LDL^T)".into())
        };
    }
    for bits in [10u32, 20, 30] {
        let eps = Q::new(1.into(), num_bigint::BigInt::one() << bits);
        let p = v - &Poly::norm2(n).scale(&eps);
        if sos::prove_sos(&p).is_ok() {
            return Ok(format!(
                "V - 2^-{bits} x^T x proven SOS (exact Gram validation)"
            ));
        }
    }
    Err("could not prove V positive definite".into())
}

/// Number of V-s iterations of [`search`] (each two SDPs).
pub const SEARCH_ITERATIONS: usize = 4;
/// Margin of positivity in the V step: `V - eps x^T x` SOS.
const V_STEP_EPS: f64 = 1e-6;

/// The linear part `A = Df(0)` of a polynomial field.
pub fn linear_part(f: &[Poly]) -> DMatrix<f64> {
    let n = f.len();
    DMatrix::from_fn(n, n, |i, j| {
        let mut e = vec![0; n];
        e[j] = 1;
        f[i].coeff(&e).to_f64().unwrap_or(f64::NAN)
    })
}

/// V-s search of a Lyapunov function of degree `deg` (see the module documentation). Returns
/// the final V (exact, coefficients rounded to dyadic rationals) and the solver's level
/// after each iteration, or why it could not start.
///
/// # Errors
/// Only internal failures of the solver setup.
pub fn search(
    f: &[Poly],
    deg: u32,
    mult_deg: u32,
    iterations: usize,
) -> crate::Result<Result<(Poly, Vec<f64>), String>> {
    let n = f.len();
    let a = linear_part(f);
    let LinearOutcome::Certified(c) = linear::certify(&a, 0.0)? else {
        return Ok(Err(
            "the linearization has no validated quadratic Lyapunov function".into(),
        ));
    };
    let scale = c.p.trace();
    let mut v = Poly::zero(n);
    for i in 0..n {
        for j in 0..n {
            let mut e = vec![0; n];
            e[i] += 1;
            e[j] += 1;
            v.add_term(e, exact::exact(c.p[(i, j)] / scale).unwrap_or_else(Q::zero));
        }
    }
    let mult_deg = mult_deg - mult_deg % 2;
    let deg = deg.max(2) - deg.max(2) % 2;
    let mut history = vec![];
    for _ in 0..iterations {
        // Level step.
        let vd = v.lie(f);
        let m = choose_m(&v, &vd, mult_deg);
        let Ok(lvl) = build_level_sdp(&v, &vd, mult_deg, m, Rho::Maximize) else {
            break;
        };
        let sol = lvl.sdp.solve().map_err(crate::Error::Internal)?;
        if sol.status != SdpStatus::Solved {
            break;
        }
        let rho = sol.x[lvl.rho.expect("rho variable")];
        history.push(rho);
        let qs = exact::round_symmetric(&lvl.s.value(&sol.x), sos::GRAM_BITS);
        let Some(qs) = qs else { break };
        let s = sos::gram_to_poly(n, &lvl.s.basis, &qs);
        // V step with s and rho fixed.
        match v_step(f, &s, rho, deg, m)? {
            Some(nv) => v = nv,
            None => break,
        }
    }
    Ok(Ok((v, history)))
}

fn v_step(f: &[Poly], s: &Poly, rho: f64, deg: u32, m: u32) -> crate::Result<Option<Poly>> {
    let n = f.len();
    let mut sdp = Sdp::new();
    let monos = monomials(n, 2, deg);
    let coef: Vec<usize> = monos.iter().map(|_| sdp.scalar_index()).collect();
    let mut v_lin = LinPoly::new();
    let mut vd_lin = LinPoly::new();
    for (e, &k) in monos.iter().zip(&coef) {
        v_lin.entry(e.clone()).or_default().add_term(k, 1.0);
        let lie = Poly::monomial(e.clone(), Q::one()).lie(f);
        for (e2, c) in lie.terms() {
            vd_lin
                .entry(e2.clone())
                .or_default()
                .add_term(k, c.to_f64().unwrap_or(f64::NAN));
        }
    }
    let w = xxm(n, m);
    let mut p = sos::lin_mul(&v_lin, &w);
    sos::lin_add(&mut p, &sos::lin_const(&w), -rho);
    sos::lin_add(&mut p, &sos::lin_mul(&vd_lin, s), -1.0);
    let basis = sos::newton_basis(n, &sos::lin_support(&p));
    if sos::add_sos(&mut sdp, &p, basis).is_err() {
        return Ok(None);
    }
    let mut pos = v_lin.clone();
    sos::lin_add(&mut pos, &sos::lin_const(&Poly::norm2(n)), -V_STEP_EPS);
    if sos::add_sos(&mut sdp, &pos, monomials(n, 1, deg / 2)).is_err() {
        return Ok(None);
    }
    // Minimize the integral of V over [-1, 1]^n: prod_i 2/(e_i + 1) for even exponents.
    let mut obj = LinExpr::default();
    for (e, &k) in monos.iter().zip(&coef) {
        if e.iter().all(|p| p % 2 == 0) {
            obj.add_term(k, e.iter().map(|&p| 2.0 / (p as f64 + 1.0)).product());
        }
    }
    sdp.minimize(obj);
    let sol = sdp.solve().map_err(crate::Error::Internal)?;
    if sol.status != SdpStatus::Solved {
        return Ok(None);
    }
    let mut v = Poly::zero(n);
    for (e, &k) in monos.iter().zip(&coef) {
        let Some(c) = exact::round_dyadic(sol.x[k], LEVEL_BITS) else {
            return Ok(None);
        };
        v.add_term(e.clone(), c);
    }
    Ok(Some(v))
}

/// `p(x + e)`: the polynomial in coordinates centred at `e`.
pub fn shift(p: &Poly, e: &[f64]) -> Option<Poly> {
    let n = p.n_vars();
    let lin: Vec<Poly> = (0..n)
        .map(|i| Some(&Poly::var(n, i) + &Poly::constant(n, exact::exact(e[i])?)))
        .collect::<Option<_>>()?;
    let mut out = Poly::zero(n);
    for (mono, c) in p.terms() {
        let mut t = Poly::constant(n, c.clone());
        for (i, &k) in mono.iter().enumerate() {
            t = t.mul(&lin[i].pow(k));
        }
        out = &out + &t;
    }
    Some(out)
}

/// Everything [`roa`] found (the claim is built from it).
#[derive(Clone, Debug)]
pub struct RoaReport {
    pub v: Poly,
    pub searched: bool,
    pub search_levels: Vec<f64>,
    pub positivity: Result<String, String>,
    pub outcome: LevelOutcome,
}

/// Run the `[roa]` analysis on polynomial dynamics (state coordinates of the model).
///
/// # Errors
/// Bad input (wrong counts, non-finite numbers, a V that is not zero at the equilibrium) is
/// [`crate::Error::Input`]; solver setup failures are internal.
pub fn roa(dynamics: &[Poly], spec: &RoaSpec, cfg: &RunConfig) -> crate::Result<RoaReport> {
    let n = dynamics.len();
    if n == 0 || dynamics.iter().any(|p| p.n_vars() != n) {
        return Err(crate::Error::Input(
            "[roa]: dynamics must be n polynomials in n states".into(),
        ));
    }
    let eq = if spec.equilibrium.is_empty() {
        vec![0.0; n]
    } else {
        spec.equilibrium.clone()
    };
    if eq.len() != n {
        return Err(crate::Error::Input(
            "[roa]: equilibrium has the wrong length".into(),
        ));
    }
    let bad = || crate::Error::Input("[roa]: non-finite equilibrium".into());
    let f: Vec<Poly> = dynamics
        .iter()
        .map(|p| shift(p, &eq).ok_or_else(bad))
        .collect::<Result<_, _>>()?;
    if let Some(i) = f.iter().position(|p| !p.coeff(&vec![0; n]).is_zero()) {
        let c = f[i].coeff(&vec![0; n]).to_f64().unwrap_or(f64::NAN);
        return Ok(RoaReport {
            v: Poly::zero(n),
            searched: false,
            search_levels: vec![],
            positivity: Err("not analysed".into()),
            outcome: LevelOutcome::Inconclusive(format!(
                "the equilibrium is not exactly an equilibrium of the polynomial field (component {i} is {c:e} there)"
            )),
        });
    }
    let (v, searched, search_levels) = match &spec.lyapunov {
        Some(v) => {
            if v.n_vars() != n {
                return Err(crate::Error::Input(
                    "[roa]: lyapunov has the wrong number of variables".into(),
                ));
            }
            (shift(v, &eq).ok_or_else(bad)?, false, vec![])
        }
        None => {
            let iters = cfg.pick(SEARCH_ITERATIONS, 2);
            match search(&f, spec.lyapunov_degree, spec.multiplier_degree, iters)? {
                Ok((v, h)) => (v, true, h),
                Err(why) => {
                    return Ok(RoaReport {
                        v: Poly::zero(n),
                        searched: true,
                        search_levels: vec![],
                        positivity: Err("not analysed".into()),
                        outcome: LevelOutcome::Inconclusive(why),
                    });
                }
            }
        }
    };
    let positivity = positive_definite(&v);
    let outcome = if positivity.is_ok() {
        max_level(&f, &v, spec.multiplier_degree)?
    } else {
        LevelOutcome::Inconclusive("V is not proven positive definite".into())
    };
    Ok(RoaReport {
        v,
        searched,
        search_levels,
        positivity,
        outcome,
    })
}

fn shifted_names(states: &[String], eq: &[f64]) -> Vec<String> {
    states
        .iter()
        .zip(eq)
        .map(|(s, &e)| {
            if e == 0.0 {
                s.clone()
            } else {
                format!("({s} - {e})")
            }
        })
        .collect()
}

/// Volume of `{x^T P x < level}` for a quadratic form `v = x^T P x` (`None` otherwise):
/// `omega_n level^(n/2) / sqrt(det P)`, `omega_n` the volume of the unit ball.
pub fn quadratic_volume(v: &Poly, level: f64) -> Option<f64> {
    let n = v.n_vars();
    if v.is_zero() || v.terms().keys().any(|e| e.iter().sum::<u32>() != 2) {
        return None;
    }
    let mut p = DMatrix::<f64>::zeros(n, n);
    for (e, c) in v.terms() {
        let idx: Vec<usize> = (0..n)
            .flat_map(|i| std::iter::repeat_n(i, e[i] as usize))
            .collect();
        let c = c.to_f64()?;
        if idx[0] == idx[1] {
            p[(idx[0], idx[0])] += c;
        } else {
            p[(idx[0], idx[1])] += 0.5 * c;
            p[(idx[1], idx[0])] += 0.5 * c;
        }
    }
    let det = p.determinant();
    if det <= 0.0 {
        return None;
    }
    let even = n.is_multiple_of(2);
    let mut omega = if even { 1.0 } else { 2.0 };
    let mut k = if even { 2 } else { 3 };
    while k <= n {
        omega *= 2.0 * std::f64::consts::PI / k as f64;
        k += 2;
    }
    Some(omega * level.powf(n as f64 / 2.0) / det.sqrt())
}

/// The generic claim `lyapunov.roa` for a polynomial model.
///
/// # Errors
/// As [`roa`].
pub fn roa_claim(
    dynamics: &[Poly],
    states: &[String],
    spec: &RoaSpec,
    cfg: &RunConfig,
) -> crate::Result<Claim> {
    let rep = roa(dynamics, spec, cfg)?;
    let n = dynamics.len();
    let eq = if spec.equilibrium.is_empty() {
        vec![0.0; n]
    } else {
        spec.equilibrium.clone()
    };
    let names = shifted_names(states, &eq);
    let v_str = rep.v.to_string_with(&names);
    let v_terms: Vec<serde_json::Value> = rep
        .v
        .terms()
        .iter()
        .map(|(e, c)| json!({ "exponents": e, "coefficient": c.to_f64().unwrap_or(0.0), "exact": c.to_string() }))
        .collect();
    let mut evidence = json!({
        "V": v_str,
        "V_terms": v_terms,
        "V_searched": rep.searched,
        "search_levels": rep.search_levels,
        "multiplier_degree": spec.multiplier_degree,
        "lyapunov_degree": rep.v.degree(),
        "positivity": match &rep.positivity { Ok(s) | Err(s) => s.clone() },
    });
    let (verdict, method, details) = match &rep.outcome {
        LevelOutcome::Validated(c) => {
            evidence["level"] = json!(c.level_f64);
            if let Some(vol) = quadratic_volume(&rep.v, c.level_f64) {
                evidence["region_volume"] = json!(vol);
            }
            evidence["level_exact"] = json!(c.level.to_string());
            evidence["solver_level"] = json!(c.solver_level);
            evidence["backoff"] = json!(c.backoff);
            evidence["m"] = json!(c.m);
            evidence["gram_sizes"] = json!([c.gram_sizes.0, c.gram_sizes.1]);
            evidence["min_pivot"] = json!(c.min_pivot);
            evidence["projection_change"] = json!(c.projection_change);
            evidence["validation"] = json!(
                "exact: multiplier Gram rounded to 2^-40 and PSD by rational LDL^T; main Gram rounded, projected exactly onto the SOS identity, PSD by rational LDL^T"
            );
            let method = format!(
                "SOS program (Clarabel): maximize rho with (x^T x)^{} (V - rho) - s V' and s SOS; \
                 level rounded down and backed off by {:e}, then validated exactly",
                c.m, c.backoff
            );
            let details = vec![
                para(format!(
                    "Every state x != 0 with V(x) < {} satisfies V'(x) < 0, so each sublevel set {{V <= c}}, c < {}, lies in the region of attraction. V = {v_str}.",
                    c.level_f64, c.level_f64
                )),
                display(format!(
                    "(x^T x)^{{{}}}\\,(V - \\rho) - s\\,\\dot V \\text{{ SOS}}, \\quad s \\text{{ SOS}}, \\quad \\rho = {}",
                    c.m, c.level_f64
                )),
                para(format!(
                    "The solver's level was {:.8}; the reported level is the largest rounded-down value that passed exact validation (back-off {:e}).",
                    c.solver_level, c.backoff
                )),
            ];
            (Verdict::Holds, method, details)
        }
        LevelOutcome::Inconclusive(why) => {
            evidence["level"] = serde_json::Value::Null;
            evidence["validation"] = json!(format!("failed: {why}"));
            (
                Verdict::Inconclusive,
                format!("no validated level: {why}"),
                vec![para(why.clone())],
            )
        }
    };
    Ok(Claim {
        id: "lyapunov.roa".into(),
        source: "model file [roa]".into(),
        statement:
            "a validated inner estimate {V <= level} of the region of attraction of the equilibrium"
                .into(),
        verdict,
        method,
        evidence,
        correction: None,
        details,
    })
}
