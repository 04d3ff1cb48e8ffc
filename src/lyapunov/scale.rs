//! Conditioning of region-of-attraction problems: states scaled to the unit box of the region
//! searched, V and the field normalised, all by powers of two (so the scaled problem is the
//! original one *exactly*, and a certificate of one is a certificate of the other).
//!
//! With `x_i = 2^{k_i} y_i`, `f~_i(y) = 2^{-k_i - t} f_i(D y)` and `V~(y) = 2^{-v} V(D y)`:
//! `V(x) < rho` iff `V~(y) < 2^{-v} rho`, and `V'(x) = 2^{v + t} V~'(y)` has the sign of the
//! scaled derivative (time is rescaled by the positive constant `2^t`). So a validated level
//! `rho~` of `V~` for `f~` is the validated level `2^v rho~` of `V` for `f`.
//!
//! The exponents come from a numerical ray estimate ([`ray_estimate`]): along sampled
//! directions `u`, the first `r > 0` where `V'(r u) >= 0`; the smallest `V` there estimates
//! (from above) the largest level; the box of `{V <= estimate}` along the rays gives `k_i`. The
//! estimate only conditions the problem; it never enters a certificate.

use super::exact::Q;
use super::poly::Poly;
use num_bigint::BigInt;
use num_traits::{One, ToPrimitive};

/// Powers of two that map the problem to the unit box (see the module documentation).
#[derive(Clone, Debug, PartialEq, Eq, Default)]
pub struct Scaling {
    /// `x_i = 2^{state[i]} y_i`.
    pub state: Vec<i32>,
    /// `V = 2^{v} V~`.
    pub v: i32,
    /// `f~ = 2^{-time} D^{-1} f(D y)` (time rescaled by `2^time`).
    pub time: i32,
}

/// `2^k` exactly.
pub fn pow2(k: i32) -> Q {
    let m = BigInt::one() << k.unsigned_abs();
    if k >= 0 {
        Q::from_integer(m)
    } else {
        Q::new(BigInt::one(), m)
    }
}

/// `p(D y)` with `D = diag(2^{k_i})`: the coefficient of `y^e` is `c_e 2^{sum k_i e_i}`.
fn substitute(p: &Poly, k: &[i32]) -> Poly {
    let mut out = Poly::zero(p.n_vars());
    for (e, c) in p.terms() {
        let s: i32 = e.iter().zip(k).map(|(&ei, &ki)| ei as i32 * ki).sum();
        out.add_term(e.clone(), c * pow2(s));
    }
    out
}

impl Scaling {
    /// No scaling.
    pub fn identity(n: usize) -> Self {
        Scaling {
            state: vec![0; n],
            v: 0,
            time: 0,
        }
    }
    /// The scaled field `f~`.
    pub fn field(&self, f: &[Poly]) -> Vec<Poly> {
        f.iter()
            .enumerate()
            .map(|(i, fi)| substitute(fi, &self.state).scale(&pow2(-self.state[i] - self.time)))
            .collect()
    }
    /// The scaled `V~(y) = 2^{-v} V(D y)`.
    pub fn v(&self, v: &Poly) -> Poly {
        substitute(v, &self.state).scale(&pow2(-self.v))
    }
    /// Back to the original coordinates: `V(x) = 2^v V~(D^{-1} x)`.
    pub fn v_original(&self, vt: &Poly) -> Poly {
        let inv: Vec<i32> = self.state.iter().map(|k| -k).collect();
        substitute(vt, &inv).scale(&pow2(self.v))
    }
    /// A level of `V~` as a level of `V`.
    pub fn level_original(&self, rho: &Q) -> Q {
        rho * pow2(self.v)
    }
    /// A level of `V` as a level of `V~`.
    pub fn level_scaled(&self, rho: &Q) -> Q {
        rho * pow2(-self.v)
    }
    /// A point `y` in the original coordinates `x = D y`.
    pub fn point_original(&self, y: &[f64]) -> Vec<f64> {
        y.iter()
            .zip(&self.state)
            .map(|(&v, &k)| v * 2f64.powi(k))
            .collect()
    }
    /// Volume factor `det D`.
    pub fn volume_factor(&self) -> f64 {
        2f64.powi(self.state.iter().sum())
    }
    /// For the evidence.
    pub fn to_json(&self, names: &[String]) -> serde_json::Value {
        serde_json::json!({
            "state_scale": self.state.iter().map(|k| 2f64.powi(*k)).collect::<Vec<_>>(),
            "states": names,
            "v_scale": 2f64.powi(self.v),
            "time_scale": 2f64.powi(self.time),
            "how": "x_i = state_scale_i * y_i, V = v_scale * V~(y), f~ = f(D y) / (D time_scale); powers of two, so the scaled problem is the original one exactly; the exponents come from a ray estimate of the level (conditioning only)",
        })
    }
}

/// Coefficients `a_k` of the univariate polynomial `r -> p(r u)`.
pub fn along_ray(p: &Poly, u: &[f64]) -> Vec<f64> {
    RayPoly::new(p).along(u)
}

/// A polynomial with its coefficients converted to `f64` once, for many rays.
pub struct RayPoly {
    degree: usize,
    terms: Vec<(Vec<u32>, usize, f64)>,
}

impl RayPoly {
    pub fn new(p: &Poly) -> Self {
        let terms = p
            .terms()
            .iter()
            .map(|(e, c)| {
                let d = e.iter().sum::<u32>() as usize;
                (e.clone(), d, c.to_f64().unwrap_or(f64::NAN))
            })
            .collect();
        RayPoly {
            degree: p.degree() as usize,
            terms,
        }
    }
    /// Coefficients `a_k` of `r -> p(r u)`.
    pub fn along(&self, u: &[f64]) -> Vec<f64> {
        let mut a = vec![0.0; self.degree + 1];
        for (e, d, c) in &self.terms {
            let m: f64 = e.iter().zip(u).map(|(&k, &x)| x.powi(k as i32)).product();
            a[*d] += c * m;
        }
        a
    }
}

fn horner(a: &[f64], r: f64) -> f64 {
    a.iter().rev().fold(0.0, |acc, &c| acc * r + c)
}

/// A radius below which `p(r) < 0` is certain for `p` with a negative lowest coefficient
/// `a_d`: only the positive higher coefficients can raise `p`, and with `K` of them each
/// `a_k r^(k-d) <= |a_d| / (2K)` below `min_k (|a_d| / (2K a_k))^(1/(k-d))`, so
/// `p(r) <= -|a_d| r^d / 2`. `None` when the lowest coefficient is not negative; infinity when
/// no higher coefficient is positive (then `p < 0` on all of `r > 0`).
fn certainly_negative_below(a: &[f64]) -> Option<f64> {
    let d = a.iter().position(|&c| c != 0.0)?;
    if a[d] >= 0.0 || a.iter().any(|c| c.is_nan()) {
        return None;
    }
    let k_terms = a[d + 1..].iter().filter(|&&c| c > 0.0).count() as f64;
    Some(
        a[d + 1..]
            .iter()
            .enumerate()
            .filter(|(_, c)| **c > 0.0)
            .map(|(j, c)| (a[d].abs() / (2.0 * k_terms * c)).powf(1.0 / (j + 1) as f64))
            .fold(f64::INFINITY, f64::min),
    )
}

/// The crossing in a bracket `lo < hi` with `p(lo) < 0 <= p(hi)`, to relative width
/// [`RAY_REL_TOL`]: Illinois steps (false position, halving the value kept twice in a row), a
/// bisection whenever two steps did not halve the bracket. Returns the upper end (`p >= 0`).
fn refine(a: &[f64], (mut x0, mut f0): (f64, f64), (mut x1, mut f1): (f64, f64)) -> f64 {
    let (mut side, mut width_before) = (0i8, f64::INFINITY);
    let mut steps = 0u32;
    while x1 - x0 > RAY_REL_TOL * x1 {
        let width = x1 - x0;
        let secant = x1 - f1 * width / (f1 - f0);
        let bisect = steps % 2 == 1 && width > 0.5 * width_before;
        let m = if !bisect && secant > x0 && secant < x1 {
            secant
        } else {
            0.5 * (x0 + x1)
        };
        if steps % 2 == 1 {
            width_before = width;
        }
        steps += 1;
        let fm = horner(a, m);
        if fm >= 0.0 {
            (x1, f1) = (m, fm);
            if side == 1 {
                f0 *= 0.5;
            }
            side = 1;
        } else {
            (x0, f0) = (m, fm);
            if side == -1 {
                f1 *= 0.5;
            }
            side = -1;
        }
    }
    x1
}

/// Relative width at which the refinement of [`first_nonnegative`] stops (a grid cell is 4.7 %
/// wide): its results only choose powers of two ([`choose`]) and boxes padded by 5 %
/// ([`super::region::bounding_box`]), so 1e-13 is far below anything they can resolve while
/// staying above the f64 resolution of the root (2.2e-16), where halving would stall.
pub const RAY_REL_TOL: f64 = 1e-13;

/// The smallest `r` in `(0, r_max]` with `p(r) >= 0` for a univariate `p` negative just above
/// 0 (`None` if there is none on the log grid), refined in its grid cell (`refine`). The grid points below
/// the radius of `certainly_negative_below` are skipped (they cannot be the answer).
pub fn first_nonnegative(a: &[f64], r_min: f64, r_max: f64) -> Option<f64> {
    const STEPS: usize = 600;
    let ratio = (r_max / r_min).powf(1.0 / STEPS as f64);
    let skip = match certainly_negative_below(a) {
        Some(r) if r >= r_max => return None,
        Some(r) if r > r_min => ((r / r_min).ln() / ratio.ln())
            .floor()
            .clamp(0.0, STEPS as f64),
        _ => 0.0,
    } as usize;
    let mut lo = r_min * ratio.powi(skip as i32);
    for _ in skip..STEPS {
        let hi = lo * ratio;
        let f_hi = horner(a, hi);
        if f_hi >= 0.0 {
            return Some(refine(a, (lo, horner(a, lo)), (hi, f_hi)));
        }
        lo = hi;
    }
    None
}

/// Unit directions for ray searches: a uniform circle in 2-D, `±1` in 1-D, seeded random unit
/// vectors otherwise (deterministic).
pub fn directions(n: usize, count: usize) -> Vec<Vec<f64>> {
    match n {
        1 => vec![vec![1.0], vec![-1.0]],
        2 => (0..count)
            .map(|k| {
                let t = 2.0 * std::f64::consts::PI * k as f64 / count as f64;
                vec![t.cos(), t.sin()]
            })
            .collect(),
        _ => {
            let mut rng = crate::rng::Rng::new(0x5CA1E, n as u64);
            (0..count).map(|_| rng.unit_vector(n)).collect()
        }
    }
}

/// Ray estimate of the largest level of `v` with `V' < 0` below it: `(level, box half-widths
/// of {V <= level} along the rays)`. The level is `inf` when no ray meets `V' >= 0`; then the
/// box is that of `{V <= 1}`. `None` if `v` does not grow along some ray (not positive
/// definite, or not finite).
pub fn ray_estimate(f: &[Poly], v: &Poly) -> Option<(f64, Vec<f64>)> {
    let n = v.n_vars();
    let (vr, vdr) = (RayPoly::new(v), RayPoly::new(&v.lie(f)));
    let dirs = directions(n, 720.max(400 * n));
    let scale = coefficient_scale(v);
    let (r_min, r_max) = (1e-6 * scale, 1e6 * scale);
    let mut level = f64::INFINITY;
    for u in &dirs {
        let a = vdr.along(u);
        if let Some(r) = first_nonnegative(&a, r_min, r_max) {
            level = level.min(horner(&vr.along(u), r));
        }
    }
    if level.is_nan() || level <= 0.0 {
        return None;
    }
    let target = if level.is_finite() { level } else { 1.0 };
    let mut ext = vec![0.0f64; n];
    for u in &dirs {
        let mut a = vr.along(u);
        a[0] -= target;
        let r = first_nonnegative(&a, r_min, r_max)?;
        for (e, ui) in ext.iter_mut().zip(u) {
            *e = e.max((r * ui).abs());
        }
    }
    Some((level, ext))
}

/// A length scale of `v`: `1/sqrt` of its largest quadratic coefficient (1 without one).
fn coefficient_scale(v: &Poly) -> f64 {
    let q = v
        .homogeneous_part(2)
        .terms()
        .values()
        .map(|c| c.to_f64().unwrap_or(0.0).abs())
        .fold(0.0, f64::max);
    if q > 0.0 && q.is_finite() {
        1.0 / q.sqrt()
    } else {
        1.0
    }
}

fn exponent(x: f64) -> i32 {
    if x > 0.0 && x.is_finite() {
        x.log2().round().clamp(-60.0, 60.0) as i32
    } else {
        0
    }
}

/// The scaling for `v` and `f`: states to the box of the estimated region times `widen`
/// (1 for a fixed V; larger for a search that grows the region), V to level about 1, the field
/// to coefficients of about 1.
pub fn choose(f: &[Poly], v: &Poly, widen: f64) -> Scaling {
    let n = v.n_vars();
    let Some((level, ext)) = ray_estimate(f, v) else {
        return Scaling::identity(n);
    };
    let state: Vec<i32> = ext.iter().map(|&e| exponent(e * widen)).collect();
    let mut s = Scaling {
        state,
        v: 0,
        time: 0,
    };
    let vt = s.v(v);
    // V~ at the estimated level should be about 1 (or its coefficients, if unbounded).
    s.v = if level.is_finite() {
        exponent(level)
    } else {
        exponent(max_coeff(&vt))
    };
    let ft = s.field(f);
    s.time = exponent(ft.iter().map(max_coeff).fold(0.0, f64::max));
    s
}

fn max_coeff(p: &Poly) -> f64 {
    p.terms()
        .values()
        .map(|c| c.to_f64().unwrap_or(0.0).abs())
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaling_round_trips_exactly() {
        let (x, y) = (Poly::var(2, 0), Poly::var(2, 1));
        let v = &x.mul(&x).scale(&Q::from_integer(3.into())) + &x.mul(&y);
        let s = Scaling {
            state: vec![3, -2],
            v: 5,
            time: -1,
        };
        assert_eq!(s.v_original(&s.v(&v)), v);
        let rho = Q::new(7.into(), 3.into());
        assert_eq!(s.level_scaled(&s.level_original(&rho)), rho);
    }

    #[test]
    fn first_nonnegative_finds_simple_and_flat_crossings() {
        // r^2 - 2 (simple root sqrt 2) to the named relative width; (r - 1)^3 (flat: false
        // position alone would crawl) to the width where f64 evaluation of a triple root is
        // noise, eps^(1/3) = 6e-6; -1 - r^2 has no crossing. Always from the p >= 0 side.
        let cases: [(&[f64], f64, f64); 2] = [
            (
                &[-2.0, 0.0, 1.0],
                std::f64::consts::SQRT_2,
                2.0 * RAY_REL_TOL,
            ),
            (&[-1.0, 3.0, -3.0, 1.0], 1.0, 1e-5),
        ];
        for (a, root, tol) in cases {
            let r = first_nonnegative(a, 1e-6, 1e6).unwrap();
            assert!(horner(a, r) >= 0.0 && (r - root).abs() <= tol * root, "{r}");
        }
        assert!(first_nonnegative(&[-1.0, 0.0, -1.0], 1e-6, 1e6).is_none());
    }

    #[test]
    fn ray_estimate_of_the_scalar_cubic() {
        // x' = -x + x^3, V = x^2: level 1, box half-width 1.
        let x = Poly::var(1, 0);
        let f = vec![&x.pow(3) - &x];
        let (l, e) = ray_estimate(&f, &x.mul(&x)).unwrap();
        assert!(
            (l - 1.0).abs() < 1e-9 && (e[0] - 1.0).abs() < 1e-9,
            "{l} {e:?}"
        );
    }
}
