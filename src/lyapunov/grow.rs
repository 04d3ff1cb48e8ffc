//! A Lyapunov-function search that grows the certified region (V-s iteration, in the spirit of
//! Jarvis-Wloszek, Topcu, Packard and Seiler), on the conditioned problem ([`super::scale`]).
//!
//! Start: `V0 = x^T P x` with `A^T P + P A = -I`, `A = Df(0)` (the Lyapunov equation of the
//! linearization). Each iteration alternates
//!
//! 1. **level step** (fixed V): the validated level `rho` and multiplier `s` of
//!    `roa::level_in` (solver point rounded and checked exactly; back-off, bisection);
//! 2. **V step** (fixed `s`): with `V` normalised to level 1 (so `s` is unchanged: see
//!    `v_step`), a new V of degree `d` with
//!    `(x^T x)^m (V - 1) - s V'` SOS, `V - eps x^T x` SOS, and its quadratic part `V2` bounded
//!    below by a fraction of the start: `V2 >= alpha P0` and `-(A^T V2 + V2 A) >= alpha I0`
//!    (`P0`, `I0` the normalised start's), so the decrease stays strict at the origin and the
//!    level problem well posed; the objective, the integral of V over the box of the region
//!    searched, pushes V down and the sublevel set out. V ranges over the polynomials
//!    invariant under the sign symmetries of the field and the start ([`super::symmetry`]):
//!    the step's data are invariant, so averaging any solution over the symmetries gives an
//!    invariant one with the same objective; nothing is lost and the SDP is smaller.
//!
//! The area/volume of each validated set is estimated ([`super::region::volume`]); the search
//! stops when it grows by less than [`GROWTH_TOL`]. Degrees are continued: the search of
//! degree `d` starts from the best V of degree `d - 2` (feasible for degree `d`), and the best
//! certificate over all degrees is kept, so the region never shrinks with the degree.

use super::exact::{self, Q};
use super::poly::{Poly, monomials};
use super::region;
use super::roa::{self, LevelCertificate, LevelOutcome};
use super::scale::{self, Scaling};
use super::sdp::{LinExpr, Sdp, SdpStatus, SymExpr};
use super::sos::{self, LinPoly};
use super::symmetry::SignSymmetry;
use nalgebra::DMatrix;
use num_traits::{ToPrimitive, Zero};

/// Relative growth of the certified volume below which the iteration stops.
pub const GROWTH_TOL: f64 = 2e-3;
/// Fraction of the start's quadratic part (and of its decrease) that V keeps.
pub const ALPHA: f64 = 0.02;
/// Positivity margin of the V step, relative to the start's smallest eigenvalue.
const EPS_REL: f64 = 1e-3;
/// The objective box is this many times the box of the start's certified set.
const BOX_WIDEN: f64 = 1.6;

/// One validated step of the search (volumes in the original coordinates).
#[derive(Clone, Debug)]
pub struct Step {
    pub degree: u32,
    pub iteration: usize,
    pub level: f64,
    pub volume: f64,
}

/// The search's result.
#[derive(Clone, Debug)]
pub struct Grown {
    /// The best certificate (V and level in the original coordinates).
    pub best: LevelCertificate,
    pub volume: region::Volume,
    pub history: Vec<Step>,
    pub scaling: Scaling,
    /// Why the last degree's iteration stopped.
    pub stop: String,
}

/// `A^T P + P A = -I` by the Kronecker form (small n), `None` if singular or not finite.
pub fn lyapunov_equation(a: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let id = DMatrix::<f64>::identity(n, n);
    let at = a.transpose();
    let k = id.kronecker(&at) + at.kronecker(&id);
    let rhs = -DMatrix::<f64>::identity(n, n);
    let sol = k
        .lu()
        .solve(&nalgebra::DVector::from_column_slice(rhs.as_slice()))?;
    let p = DMatrix::from_column_slice(n, n, sol.as_slice());
    let p = (&p + p.transpose()) * 0.5;
    p.iter().all(|x| x.is_finite()).then_some(p)
}

fn quadratic(p: &DMatrix<f64>) -> Option<Poly> {
    let n = p.nrows();
    let mut v = Poly::zero(n);
    for i in 0..n {
        for j in 0..n {
            let mut e = vec![0; n];
            e[i] += 1;
            e[j] += 1;
            v.add_term(e, exact::round_dyadic(p[(i, j)], roa::LEVEL_BITS)?);
        }
    }
    Some(v)
}

/// Quadratic part of `v` as a symmetric matrix.
fn quad_matrix(v: &Poly) -> DMatrix<f64> {
    let n = v.n_vars();
    let mut m = DMatrix::zeros(n, n);
    for (e, c) in v.homogeneous_part(2).terms() {
        let idx: Vec<usize> = (0..n)
            .flat_map(|i| std::iter::repeat_n(i, e[i] as usize))
            .collect();
        let c = c.to_f64().unwrap_or(f64::NAN);
        if idx[0] == idx[1] {
            m[(idx[0], idx[0])] += c;
        } else {
            m[(idx[0], idx[1])] += 0.5 * c;
            m[(idx[1], idx[0])] += 0.5 * c;
        }
    }
    m
}

/// Search V of degree `deg` (continued from degree 2) with multipliers of degree `mult_deg`,
/// at most `iterations` V steps per degree. `Ok(Err(why))` if it cannot start.
///
/// # Errors
/// Only internal failures of the solver setup.
pub fn grow(
    f: &[Poly],
    deg: u32,
    mult_deg: u32,
    iterations: usize,
) -> crate::Result<Result<Grown, String>> {
    let a = roa::linear_part(f);
    if !matches!(
        super::linear::certify(&a, 0.0)?,
        super::linear::LinearOutcome::Certified(_)
    ) {
        return Ok(Err(
            "the linearization has no validated quadratic Lyapunov function (not Hurwitz?)".into(),
        ));
    }
    let Some(v0) = lyapunov_equation(&a).and_then(|p| quadratic(&p)) else {
        return Ok(Err(
            "the Lyapunov equation of the linearization has no solution".into(),
        ));
    };
    let sc = scale::choose(f, &v0, BOX_WIDEN);
    let ft = sc.field(f);
    let mut v = sc.v(&v0);
    let mut history = vec![];
    let cert = match roa::level_in(&ft, &v, mult_deg)? {
        LevelOutcome::Validated(c) => c,
        LevelOutcome::Inconclusive(why) => {
            return Ok(Err(format!("no validated level of the start V0: {why}")));
        }
    };
    let vol_of = |c: &LevelCertificate| {
        region::volume(&c.v, c.level_f64).map(|vo| (vo.value * sc.volume_factor(), vo))
    };
    let Some((vol0, _)) = vol_of(&cert) else {
        return Ok(Err("the start's certified set has no bounded box".into()));
    };
    history.push(Step {
        degree: 2,
        iteration: 0,
        level: cert.level_f64,
        volume: vol0,
    });
    // Bounds of the V step, from the normalised start.
    let l0 = cert.level_f64;
    let p0 = quad_matrix(&v) / l0;
    let at = roa::linear_part(&ft);
    let i0 = -(at.transpose() * &p0 + &p0 * &at);
    let eps = EPS_REL * p0.symmetric_eigenvalues().min();
    let objective_box: Vec<f64> = region::bounding_box(&v, l0)
        .map(|b| {
            b.iter()
                .map(|(lo, hi)| BOX_WIDEN * 0.5 * (hi - lo))
                .collect()
        })
        .unwrap_or_else(|| vec![1.0; f.len()]);
    let bounds = Bounds {
        sym: SignSymmetry::of(&[&v], &ft),
        p0,
        i0,
        eps,
        half: objective_box,
    };
    let mut best = (cert.clone(), vol0);
    let mut current = cert;
    let mut stop = String::new();
    let deg = deg.max(2) - deg.max(2) % 2;
    let mut d = 2;
    while d <= deg {
        stop = format!("degree {d}: iteration limit {iterations}");
        for it in 1..=iterations {
            let next = match v_step(&ft, &current, d, &bounds)? {
                Ok(nv) => nv,
                Err(why) => {
                    stop = format!("degree {d}: V step: {why}");
                    break;
                }
            };
            let c = match roa::level_in(&ft, &next, mult_deg)? {
                LevelOutcome::Validated(c) => c,
                LevelOutcome::Inconclusive(why) => {
                    stop = format!("degree {d}: no validated level of the new V: {why}");
                    break;
                }
            };
            let Some((vol, _)) = vol_of(&c) else {
                stop = format!("degree {d}: the new set has no bounded box");
                break;
            };
            history.push(Step {
                degree: d,
                iteration: it,
                level: c.level_f64,
                volume: vol,
            });
            let grew = vol > best.1 * (1.0 + GROWTH_TOL);
            if vol > best.1 {
                best = (c.clone(), vol);
            }
            current = c;
            if !grew {
                stop = format!(
                    "degree {d}: volume grew by less than {GROWTH_TOL:e} (relative) at iteration {it}"
                );
                break;
            }
        }
        // The next degree starts from the best so far.
        current = best.0.clone();
        d += 2;
    }
    v = best.0.v.clone();
    let (_, vol) = vol_of(&best.0).expect("volume of the best set was computed");
    let mut out = best.0;
    out.v = sc.v_original(&v);
    out.level = sc.level_original(&out.level);
    out.level_f64 = out.level.to_f64().unwrap_or(f64::NAN);
    out.solver_level *= 2f64.powi(sc.v);
    out.scaling = sc.clone();
    let volume = region::Volume {
        value: best.1,
        method: format!("{} (in the scaled coordinates, times det D)", vol.method),
        bounds: vol
            .bounds
            .iter()
            .zip(&sc.state)
            .map(|(&(l, h), &k)| (l * 2f64.powi(k), h * 2f64.powi(k)))
            .collect(),
    };
    Ok(Ok(Grown {
        best: out,
        volume,
        history,
        scaling: sc,
        stop,
    }))
}

struct Bounds {
    /// The sign symmetries of the field and the start: V is searched among invariant
    /// polynomials and the Gram matrices are split by class ([`super::symmetry`]).
    sym: SignSymmetry,
    p0: DMatrix<f64>,
    i0: DMatrix<f64>,
    eps: f64,
    half: Vec<f64>,
}

/// The V step: V normalised to level 1. If `(x^T x)^m (V - rho) - s V'` is SOS then so is
/// `(x^T x)^m (V/rho - 1) - s (V/rho)'` (divide by rho): the same `s` serves the normalised V.
fn v_step(
    f: &[Poly],
    cur: &LevelCertificate,
    deg: u32,
    b: &Bounds,
) -> crate::Result<Result<Poly, String>> {
    let n = f.len();
    let s = &cur.multiplier;
    let m = cur.m;
    let mut sdp = Sdp::new();
    let monos: Vec<_> = monomials(n, 2, deg)
        .into_iter()
        .filter(|e| b.sym.invariant(e))
        .collect();
    let coef: Vec<usize> = monos.iter().map(|_| sdp.scalar_index()).collect();
    let mut v_lin = LinPoly::new();
    let mut vd_lin = LinPoly::new();
    for (e, &k) in monos.iter().zip(&coef) {
        v_lin.entry(e.clone()).or_default().add_term(k, 1.0);
        let lie = Poly::monomial(e.clone(), Q::from_integer(1.into())).lie(f);
        for (e2, c) in lie.terms() {
            vd_lin
                .entry(e2.clone())
                .or_default()
                .add_term(k, c.to_f64().unwrap_or(f64::NAN));
        }
    }
    let w = Poly::norm2(n).pow(m);
    let mut p = sos::lin_mul(&v_lin, &w);
    sos::lin_add(&mut p, &sos::lin_const(&w), -1.0);
    sos::lin_add(&mut p, &sos::lin_mul(&vd_lin, s), -1.0);
    let basis = sos::newton_basis(n, &sos::lin_support(&p));
    // The margin of the level SDP: the new V at level 1 with the same s is then a strictly
    // feasible point of the next level step (without it the V step ends on the boundary and
    // the level SDP with its margin is infeasible, leaving only bisection).
    let margin = sos::Diagonal::Margin(roa::LEVEL_GRAM_MARGIN);
    if let Err(missing) = sos::add_sos(&mut sdp, &p, basis, &b.sym, margin) {
        return Ok(Err(format!(
            "monomials {missing:?} outside the Newton basis"
        )));
    }
    let mut pos = v_lin.clone();
    sos::lin_add(&mut pos, &sos::lin_const(&Poly::norm2(n)), -b.eps);
    let basis = monomials(n, 1, deg / 2);
    if let Err(missing) = sos::add_sos(&mut sdp, &pos, basis, &b.sym, sos::Diagonal::Zero) {
        return Ok(Err(format!(
            "positivity: monomials {missing:?} outside the basis"
        )));
    }
    // Quadratic part V2 (symmetric) in the coefficient variables.
    let mut v2 = SymExpr::zeros(n);
    for (e, &k) in monos.iter().zip(&coef) {
        if e.iter().sum::<u32>() != 2 {
            continue;
        }
        let idx: Vec<usize> = (0..n)
            .flat_map(|i| std::iter::repeat_n(i, e[i] as usize))
            .collect();
        let c = if idx[0] == idx[1] { 1.0 } else { 0.5 };
        v2.get_mut(idx[0], idx[1]).add_term(k, c);
    }
    let a = roa::linear_part(f);
    sdp.psd(&(&v2 - &SymExpr::constant(&(&b.p0 * ALPHA))));
    sdp.psd(&(&v2.lyapunov(&a).scaled(-1.0) - &SymExpr::constant(&(&b.i0 * ALPHA))));
    // Minimise the integral of V over the box prod [-h_i, h_i] (relative to its volume):
    // the mean of y^e is prod h_i^{e_i} / (e_i + 1) for even exponents, 0 otherwise.
    let mut obj = LinExpr::default();
    for (e, &k) in monos.iter().zip(&coef) {
        if e.iter().all(|p| p % 2 == 0) {
            let mean: f64 = e
                .iter()
                .zip(&b.half)
                .map(|(&p, &h)| h.powi(p as i32) / (p as f64 + 1.0))
                .product();
            obj.add_term(k, mean);
        }
    }
    sdp.minimize(obj);
    let sol = sdp.solve().map_err(crate::Error::Internal)?;
    if sol.x.iter().any(|x| !x.is_finite()) {
        return Ok(Err(format!(
            "solver status {:?}, non-finite point",
            sol.status
        )));
    }
    if matches!(sol.status, SdpStatus::Infeasible) {
        return Ok(Err("reported infeasible".into()));
    }
    let mut v = Poly::zero(n);
    for (e, &k) in monos.iter().zip(&coef) {
        let Some(c) = exact::round_dyadic(sol.x[k], roa::LEVEL_BITS) else {
            return Ok(Err("non-finite coefficient".into()));
        };
        if !c.is_zero() {
            v.add_term(e.clone(), c);
        }
    }
    Ok(Ok(v))
}
