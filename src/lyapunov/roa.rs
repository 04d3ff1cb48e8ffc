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
//! The solver's status never decides: whatever it reports, its point is a candidate that is
//! rounded and validated exactly; when no back-off of its level validates, levels are bisected
//! (only certified levels count), and the outcome is inconclusive only when nothing validates.
//! Problems are conditioned first ([`super::scale`]: states to the unit box of the region,
//! V and the field normalised, by powers of two, so nothing is approximated).
//!
//! **Search of V** ([`super::grow`]): a V-s iteration from the Lyapunov-equation solution of
//! the linearization that grows the certified region, degree by degree.

use super::exact::{self, Q, QMat};
use super::poly::{Mono, Poly, monomials};
use super::scale::{self, Scaling};
use super::sdp::{LinExpr, Sdp};
use super::sos::{self, Diagonal, Gram};
use super::symmetry::SignSymmetry;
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
    /// Number of sign symmetries of V and the field (the identity included) whose classes
    /// split the solver's Gram matrices into blocks ([`super::symmetry`]).
    pub sign_symmetries: u64,
    /// Smallest pivot of the exact LDL^T of the main Gram matrix.
    pub min_pivot: f64,
    /// Largest change of a Gram entry by the exact projection.
    pub projection_change: f64,
    pub timing: Timing,
    /// The conditioning used (the multiplier and `m` refer to the scaled coordinates).
    pub scaling: Scaling,
    /// The status of the solver's level SDP (the certificate never depends on it).
    pub solver_status: String,
    /// Bisection steps taken (0: a back-off of the solver's level validated).
    pub bisection_steps: usize,
}

/// Wall-clock times (s) (for benchmarks; never in `results.json`).
#[derive(Clone, Copy, Debug, Default)]
pub struct Timing {
    pub solve: f64,
    pub validate: f64,
}

/// The outcome of [`max_level`].
// One value per level search, never stored in bulk: boxing the certificate would buy nothing.
#[allow(clippy::large_enum_variant)]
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

/// Smallest eigenvalue kept by the Gram matrices of the level-maximising SDP, so that its
/// own point survives rounding and exact projection (validated directly, without a second
/// solve). In the conditioned coordinates (V about 1 at the level, coefficients about 1) this
/// costs a relative level of the same order; solver residuals are about 1e-8.
pub const LEVEL_GRAM_MARGIN: f64 = 1e-6;

fn gram_with_margin(sdp: &mut Sdp, basis: Vec<Mono>, t: Option<usize>, sym: &SignSymmetry) -> Gram {
    let diag = match t {
        Some(t) => Diagonal::Var(t),
        None => Diagonal::Margin(LEVEL_GRAM_MARGIN),
    };
    let blocks = sym.blocks(&basis);
    Gram::new(sdp, basis, blocks, diag)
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
    sym: &SignSymmetry,
) -> Result<LevelSdp, String> {
    let n = v.n_vars();
    let mut sdp = Sdp::new();
    let (rho_var, t) = match rho {
        Rho::Maximize => (Some(sdp.scalar_index()), None),
        Rho::Centre(_) => (None, Some(sdp.scalar_index())),
    };
    let s = gram_with_margin(&mut sdp, monomials(n, 0, mult_deg / 2), t, sym);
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
    let g = gram_with_margin(&mut sdp, basis, t, sym);
    if let Err(missing) = sos::constrain_equal(&mut sdp, &p, &g) {
        return Err(format!(
            "monomials {missing:?} of the SOS condition are outside its Newton basis"
        ));
    }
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

/// Relative back-offs of the solver's level tried before bisection.
pub const FAST_BACKOFFS: [f64; 4] = [1e-7, 1e-5, 1e-3, 1e-2];
/// Bisection steps on certified levels when no back-off of the solver's level validates.
pub const BISECTION_STEPS: usize = 14;
/// Bisection stops when the bracket is this tight (relative): a level within 0.1 % of the
/// largest certifiable one is as good as the solver's own accuracy on hard instances.
pub const BISECTION_REL_TOL: f64 = 1e-3;

/// The largest validated level of a fixed `v` for `x' = f(x)` with multiplier degree
/// `mult_deg` (see the module documentation). The problem is first conditioned
/// ([`super::scale::choose`]); the certificate is exact in the original coordinates.
///
/// # Errors
/// Only internal failures of the solver setup.
pub fn max_level(f: &[Poly], v: &Poly, mult_deg: u32) -> crate::Result<LevelOutcome> {
    let sc = scale::choose(f, v, 1.0);
    max_level_scaled(f, v, mult_deg, &sc)
}

/// [`max_level`] with a given scaling.
///
/// # Errors
/// Only internal failures of the solver setup.
pub fn max_level_scaled(
    f: &[Poly],
    v: &Poly,
    mult_deg: u32,
    sc: &Scaling,
) -> crate::Result<LevelOutcome> {
    let (ft, vt) = (sc.field(f), sc.v(v));
    Ok(match level_in(&ft, &vt, mult_deg)? {
        LevelOutcome::Validated(mut c) => {
            c.v = v.clone();
            c.level = sc.level_original(&c.level);
            c.level_f64 = c.level.to_f64().unwrap_or(f64::NAN);
            c.solver_level *= 2f64.powi(sc.v);
            c.scaling = sc.clone();
            LevelOutcome::Validated(c)
        }
        other => other,
    })
}

/// The validated level in the given (already conditioned) coordinates: the solver's level and
/// its back-offs, then bisection on certified levels. Whatever the solver's status, its point
/// is only a candidate: exact validation decides.
pub(crate) fn level_in(f: &[Poly], v: &Poly, mult_deg: u32) -> crate::Result<LevelOutcome> {
    let mult_deg = mult_deg - mult_deg % 2;
    let vd = v.lie(f);
    let m = choose_m(v, &vd, mult_deg);
    let t0 = Instant::now();
    let sym = SignSymmetry::of(&[v], f);
    let lvl = match build_level_sdp(v, &vd, mult_deg, m, Rho::Maximize, &sym) {
        Ok(l) => l,
        Err(why) => return Ok(LevelOutcome::Inconclusive(why)),
    };
    let sol = lvl.sdp.solve().map_err(crate::Error::Internal)?;
    let mut timing = Timing {
        solve: t0.elapsed().as_secs_f64(),
        validate: 0.0,
    };
    let status = format!("{:?}", sol.status);
    let rho_star = sol.x[lvl.rho.expect("rho variable")];
    let w = xxm(v.n_vars(), m);
    let mut failures = vec![];
    let ctx = LevelCtx {
        v,
        sym,
        vd: &vd,
        w: &w,
        mult_deg,
        m,
    };
    let attempt = |rho_q: &Q, timing: &mut Timing| ctx.attempt(rho_q, timing);
    let found = |rho_q: Q, rho_f: f64, s: Poly, cert: sos::GramCertificate, backoff, steps| {
        LevelCertificate {
            v: v.clone(),
            level: rho_q,
            level_f64: rho_f,
            solver_level: rho_star,
            backoff,
            multiplier: s,
            m,
            gram_sizes: (cert.gram.len(), ctx.s_basis().len()),
            sign_symmetries: ctx.sym.order(),
            min_pivot: cert.definiteness.min_pivot,
            projection_change: cert.projection_change,
            timing: Timing::default(),
            scaling: Scaling::identity(v.n_vars()),
            solver_status: status.clone(),
            bisection_steps: steps,
        }
    };
    let finite = rho_star.is_finite() && rho_star > 0.0;
    if finite {
        // The maximising point itself (its Gram matrices keep a margin): no second solve.
        if let Some(rho_q) = floor_dyadic(rho_star, LEVEL_BITS).filter(|q| q.is_positive())
            && sol.x.iter().all(|x| x.is_finite())
        {
            let t2 = Instant::now();
            let direct = validate_level(v, &vd, &w, &rho_q, &lvl, &sol.x);
            timing.validate += t2.elapsed().as_secs_f64();
            match direct {
                Ok((s, cert)) => {
                    let rf = rho_q.to_f64().unwrap_or(f64::NAN);
                    let mut c = found(rho_q, rf, s, cert, 0.0, 0);
                    c.timing = timing;
                    return Ok(LevelOutcome::Validated(c));
                }
                Err(why) => failures.push(format!("solver point: {why}")),
            }
        }
        for &b in &FAST_BACKOFFS {
            let Some(rho_q) = floor_dyadic(rho_star * (1.0 - b), LEVEL_BITS) else {
                break;
            };
            if !rho_q.is_positive() {
                break;
            }
            match attempt(&rho_q, &mut timing) {
                Ok((s, cert)) => {
                    let rf = rho_q.to_f64().unwrap_or(f64::NAN);
                    let mut c = found(rho_q, rf, s, cert, b, 0);
                    c.timing = timing;
                    return Ok(LevelOutcome::Validated(c));
                }
                Err(why) => failures.push(format!("back-off {b:e}: {why}")),
            }
        }
    }
    // Bisection on certified levels below the smallest level tried (or below the ray
    // estimate, an upper bound of the true level along sampled rays, if the solver gave none).
    let mut hi = if finite {
        rho_star * (1.0 - FAST_BACKOFFS[FAST_BACKOFFS.len() - 1])
    } else {
        match scale::ray_estimate(f, v) {
            Some((l, _)) if l.is_finite() => l,
            _ => {
                return Ok(LevelOutcome::Inconclusive(format!(
                    "level SDP: solver status {status}, no level (rho = {rho_star:e}) and no finite ray estimate to bisect below"
                )));
            }
        }
    };
    let mut best: Option<LevelCertificate> = None;
    for step in 1..=BISECTION_STEPS {
        let lo = best.as_ref().map_or(0.0, |c| c.level_f64);
        let mid = if best.is_some() {
            0.5 * (lo + hi)
        } else {
            0.5 * hi
        };
        let Some(rho_q) = floor_dyadic(mid, LEVEL_BITS).filter(|q| q.is_positive()) else {
            break;
        };
        match attempt(&rho_q, &mut timing) {
            Ok((s, cert)) => {
                let rf = rho_q.to_f64().unwrap_or(f64::NAN);
                best = Some(found(rho_q, rf, s, cert, 1.0 - rf / rho_star.max(rf), step));
            }
            Err(why) => {
                if best.is_none() && step == BISECTION_STEPS {
                    failures.push(format!("bisection down to {mid:.3e}: {why}"));
                }
                hi = mid;
            }
        }
        if let Some(c) = &best
            && hi - c.level_f64 <= BISECTION_REL_TOL * hi
        {
            break;
        }
    }
    if let Some(mut c) = best {
        c.timing = timing;
        return Ok(LevelOutcome::Validated(c));
    }
    Ok(LevelOutcome::Inconclusive(format!(
        "no level passed exact validation (solver status {status}, solver level {rho_star:.6}): {}",
        failures.join("; ")
    )))
}

struct LevelCtx<'a> {
    v: &'a Poly,
    /// The sign symmetries of V and the field (Gram blocks).
    sym: SignSymmetry,
    vd: &'a Poly,
    w: &'a Poly,
    mult_deg: u32,
    m: u32,
}

impl LevelCtx<'_> {
    fn s_basis(&self) -> Vec<Mono> {
        monomials(self.v.n_vars(), 0, self.mult_deg / 2)
    }
    /// The centring SDP at `rho_q` and exact validation of its point, whatever its status.
    fn attempt(
        &self,
        rho_q: &Q,
        timing: &mut Timing,
    ) -> Result<(Poly, sos::GramCertificate), String> {
        let rho_f = rho_q.to_f64().unwrap_or(f64::NAN);
        let t1 = Instant::now();
        let centre = build_level_sdp(
            self.v,
            self.vd,
            self.mult_deg,
            self.m,
            Rho::Centre(rho_f),
            &self.sym,
        )?;
        let csol = centre
            .sdp
            .solve()
            .map_err(|e| format!("centring SDP setup: {e}"))?;
        timing.solve += t1.elapsed().as_secs_f64();
        if csol.x.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "centring SDP status {:?}, non-finite point",
                csol.status
            ));
        }
        let t2 = Instant::now();
        let r = validate_level(self.v, self.vd, self.w, rho_q, &centre, &csol.x)
            .map_err(|e| format!("{e} (centring SDP status {:?})", csol.status));
        timing.validate += t2.elapsed().as_secs_f64();
        r
    }
}

/// Try to certify one given level `rho` exactly (no back-off): the centring SDP at `rho`
/// (in the coordinates of [`max_level`]'s scaling), then the exact validation. `Ok(Err(why))`
/// when it does not validate; a level above the true limit can never validate, whatever the
/// solver says.
///
/// # Errors
/// Only internal failures of the solver setup.
pub fn certify_level(
    f: &[Poly],
    v: &Poly,
    mult_deg: u32,
    rho: &Q,
) -> crate::Result<Result<Poly, String>> {
    let sc = scale::choose(f, v, 1.0);
    let (f, v) = (sc.field(f), sc.v(v));
    let rho = sc.level_scaled(rho);
    let mult_deg = mult_deg - mult_deg % 2;
    let vd = v.lie(&f);
    let m = choose_m(&v, &vd, mult_deg);
    let w = xxm(v.n_vars(), m);
    let ctx = LevelCtx {
        sym: SignSymmetry::of(&[&v], &f),
        v: &v,
        vd: &vd,
        w: &w,
        mult_deg,
        m,
    };
    Ok(ctx.attempt(&rho, &mut Timing::default()).map(|(s, _)| s))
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

/// Number of V steps of the search ([`super::grow`]) per degree (full run; quick runs use
/// [`SEARCH_ITERATIONS_QUICK`]).
pub const SEARCH_ITERATIONS: usize = 30;
pub const SEARCH_ITERATIONS_QUICK: usize = 8;

/// The linear part `A = Df(0)` of a polynomial field.
pub fn linear_part(f: &[Poly]) -> DMatrix<f64> {
    let n = f.len();
    DMatrix::from_fn(n, n, |i, j| {
        let mut e = vec![0; n];
        e[j] = 1;
        f[i].coeff(&e).to_f64().unwrap_or(f64::NAN)
    })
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
    /// The search's validated steps (degree, iteration, level, volume) and why it stopped.
    pub search_history: Vec<super::grow::Step>,
    pub search_stop: String,
    pub positivity: Result<String, String>,
    pub outcome: LevelOutcome,
    /// Area/volume of the certified set (with how it was computed).
    pub volume: Option<super::region::Volume>,
    /// The field in the analysis coordinates (shifted to the equilibrium).
    pub field: Vec<Poly>,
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
            search_history: vec![],
            search_stop: String::new(),
            volume: None,
            field: f,
            positivity: Err("not analysed".into()),
            outcome: LevelOutcome::Inconclusive(format!(
                "the equilibrium is not exactly an equilibrium of the polynomial field (component {i} is {c:e} there)"
            )),
        });
    }
    match &spec.lyapunov {
        Some(v) => {
            if v.n_vars() != n {
                return Err(crate::Error::Input(
                    "[roa]: lyapunov has the wrong number of variables".into(),
                ));
            }
            let v = shift(v, &eq).ok_or_else(bad)?;
            let positivity = positive_definite(&v);
            let outcome = if positivity.is_ok() {
                max_level(&f, &v, spec.multiplier_degree)?
            } else {
                LevelOutcome::Inconclusive("V is not proven positive definite".into())
            };
            let volume = match &outcome {
                LevelOutcome::Validated(c) => super::region::volume(&v, c.level_f64),
                LevelOutcome::Inconclusive(_) => None,
            };
            Ok(RoaReport {
                v,
                searched: false,
                search_levels: vec![],
                search_history: vec![],
                search_stop: String::new(),
                positivity,
                outcome,
                volume,
                field: f,
            })
        }
        None => {
            let iters = cfg.pick(SEARCH_ITERATIONS, SEARCH_ITERATIONS_QUICK);
            let grown = super::grow::grow(&f, spec.lyapunov_degree, spec.multiplier_degree, iters)?;
            let g = match grown {
                Ok(g) => g,
                Err(why) => {
                    return Ok(RoaReport {
                        v: Poly::zero(n),
                        searched: true,
                        search_levels: vec![],
                        search_history: vec![],
                        search_stop: why.clone(),
                        positivity: Err("not analysed".into()),
                        outcome: LevelOutcome::Inconclusive(why),
                        volume: None,
                        field: f,
                    });
                }
            };
            let v = g.best.v.clone();
            let positivity = positive_definite(&v);
            let outcome = if positivity.is_ok() {
                LevelOutcome::Validated(g.best)
            } else {
                LevelOutcome::Inconclusive("the searched V is not proven positive definite".into())
            };
            Ok(RoaReport {
                v,
                searched: true,
                search_levels: g.history.iter().map(|s| s.level).collect(),
                search_history: g.history,
                search_stop: g.stop,
                positivity,
                outcome,
                volume: Some(g.volume),
                field: f,
            })
        }
    }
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
    Ok(claim_of(&rep, states, spec))
}

/// The `lyapunov.roa` claim of a finished analysis.
pub fn claim_of(rep: &RoaReport, states: &[String], spec: &RoaSpec) -> Claim {
    let n = rep.field.len();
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
    if rep.searched {
        evidence["search_history"] = json!(rep
            .search_history
            .iter()
            .map(|s| json!({"degree": s.degree, "iteration": s.iteration, "level_scaled": s.level, "volume": s.volume}))
            .collect::<Vec<_>>());
        evidence["search_stop"] = json!(rep.search_stop);
    }
    if let Some(vol) = &rep.volume {
        evidence["volume"] = json!(vol.value);
        evidence["volume_method"] = json!(vol.method);
    }
    let (verdict, method, details) = match &rep.outcome {
        LevelOutcome::Validated(c) => {
            evidence["level"] = json!(c.level_f64);
            if let Some(vol) = quadratic_volume(&rep.v, c.level_f64) {
                evidence["region_volume"] = json!(vol);
            }
            evidence["scaling"] = c.scaling.to_json(&names);
            evidence["solver_status"] = json!(c.solver_status);
            evidence["bisection_steps"] = json!(c.bisection_steps);
            evidence["level_exact"] = json!(c.level.to_string());
            evidence["solver_level"] = json!(c.solver_level);
            evidence["backoff"] = json!(c.backoff);
            evidence["m"] = json!(c.m);
            evidence["gram_sizes"] = json!([c.gram_sizes.0, c.gram_sizes.1]);
            evidence["sign_symmetries"] = json!(c.sign_symmetries);
            evidence["min_pivot"] = json!(c.min_pivot);
            evidence["projection_change"] = json!(c.projection_change);
            evidence["validation"] = json!(
                "exact: multiplier Gram rounded to 2^-40 and PSD by exact (fraction-free) LDL^T; main Gram rounded, projected exactly onto the SOS identity, PSD by exact LDL^T; whole matrices are checked, whatever block structure the solver was given"
            );
            let how = if c.bisection_steps > 0 {
                format!(
                    "found by bisection on certified levels ({} steps)",
                    c.bisection_steps
                )
            } else if c.backoff == 0.0 {
                "the solver's point validated directly".to_string()
            } else {
                format!("backed off by {:e}", c.backoff)
            };
            let method = format!(
                "SOS program (Clarabel, status {}): maximize rho with (x^T x)^{} (V - rho) - s V' and s SOS, \
                 in states scaled to the unit box of the region by powers of two; level rounded down, {how}, then validated exactly",
                c.solver_status, c.m
            );
            let mut details = vec![
                para(format!(
                    "Every state x != 0 with V(x) < {} satisfies V'(x) < 0, so each sublevel set {{V <= c}}, c < {}, lies in the region of attraction. V = {v_str}.",
                    c.level_f64, c.level_f64
                )),
                display(format!(
                    "(x^T x)^{{{}}}\\,(V - \\rho) - s\\,\\dot V \\text{{ SOS}}, \\quad s \\text{{ SOS}}, \\quad \\rho = {}",
                    c.m, c.level_f64
                )),
                para(format!(
                    "The solver's level was {:.8} (status {}); the reported level is the largest rounded-down value that passed exact validation ({how}).",
                    c.solver_level, c.solver_status
                )),
            ];
            if let Some(vol) = &rep.volume {
                details.push(para(format!(
                    "The certified set has {} {:.4} ({}).",
                    if n == 2 { "area" } else { "volume" },
                    vol.value,
                    vol.method
                )));
            }
            if rep.searched && !rep.search_history.is_empty() {
                let steps: Vec<String> = rep
                    .search_history
                    .iter()
                    .map(|s| format!("degree {} step {}: {:.4}", s.degree, s.iteration, s.volume))
                    .collect();
                details.push(para(format!(
                    "V was searched (V-s iteration from the Lyapunov-equation solution of the linearization, degree by degree); certified {} after each validated step: {}. Stopped: {}.",
                    if n == 2 { "area" } else { "volume" },
                    steps.join(", "),
                    rep.search_stop
                )));
            }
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
    Claim {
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
    }
}
