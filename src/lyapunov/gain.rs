//! Gain-region certification for parameter-dependent linear systems.
//!
//! A family `A(k)` that is **multi-affine** in the parameters `k` (affine in each `k_i` when
//! the others are fixed; `A0 + sum_i k_i A_i` is the affine special case, products of distinct
//! parameters are allowed) has, for fixed `P` and `x`, a Lyapunov derivative
//! `x^T (A(k)^T P + P A(k)) x` that is multi-affine in `k`, so its maximum over a box is taken at
//! a vertex. A common `P > 0` with `A(v)^T P + P A(v) < 0` at every vertex `v` therefore
//! certifies exponential stability of every `A(k)` in the box. Validation is exact: `A(v)` is
//! computed in rational arithmetic from the family's coefficients and the vertex.
//!
//! [`subdivide`] covers a parameter rectangle with certified boxes adaptively, and
//! [`routh_hurwitz`] decides stability of a single rational matrix exactly (characteristic
//! polynomial by Faddeev-LeVerrier, then the Routh array), for the exact region to compare with.

use super::exact::{self, Q, QMat};
use super::linear::{LinearOutcome, certify_exact};
use crate::results::RegionKind;
use nalgebra::DMatrix;
use num_traits::{One, Signed, ToPrimitive, Zero};

/// `A(k) = A0 + sum_S C_S prod_{i in S} k_i` over subsets `S` of the parameters.
#[derive(Clone, Debug)]
pub struct MultiAffine {
    pub n_params: usize,
    pub a0: DMatrix<f64>,
    /// `(S, C_S)`: the parameter indices (distinct, ascending) and the coefficient matrix.
    pub terms: Vec<(Vec<usize>, DMatrix<f64>)>,
}

impl MultiAffine {
    /// The affine family `A0 + sum_i k_i A_i`.
    pub fn affine(a0: DMatrix<f64>, ai: Vec<DMatrix<f64>>) -> Self {
        let n_params = ai.len();
        MultiAffine {
            n_params,
            a0,
            terms: ai
                .into_iter()
                .enumerate()
                .map(|(i, m)| (vec![i], m))
                .collect(),
        }
    }

    /// The multi-affine interpolant of `f` on the unit cube: `C_S = sum_{T subset S}
    /// (-1)^{|S|-|T|} f(1_T)` (Moebius inversion). Exact for a multi-affine `f` (up to the
    /// rounding of `f`); check with [`MultiAffine::max_residual`].
    pub fn interpolate(n_params: usize, f: impl Fn(&[f64]) -> DMatrix<f64>) -> Self {
        let corners: Vec<DMatrix<f64>> = (0..1usize << n_params)
            .map(|mask| {
                let k: Vec<f64> = (0..n_params)
                    .map(|i| if mask >> i & 1 == 1 { 1.0 } else { 0.0 })
                    .collect();
                f(&k)
            })
            .collect();
        let a0 = corners[0].clone();
        let mut terms = vec![];
        for s in 1..1usize << n_params {
            let mut c = DMatrix::zeros(a0.nrows(), a0.ncols());
            let mut t = s;
            loop {
                let sign = if (s.count_ones() - t.count_ones()) % 2 == 0 {
                    1.0
                } else {
                    -1.0
                };
                c += &corners[t] * sign;
                if t == 0 {
                    break;
                }
                t = (t - 1) & s;
            }
            if c.iter().any(|v| *v != 0.0) {
                terms.push(((0..n_params).filter(|i| s >> i & 1 == 1).collect(), c));
            }
        }
        MultiAffine {
            n_params,
            a0,
            terms,
        }
    }

    /// `A(k)` in floating point.
    pub fn eval(&self, k: &[f64]) -> DMatrix<f64> {
        let mut a = self.a0.clone();
        for (s, c) in &self.terms {
            let w: f64 = s.iter().map(|&i| k[i]).product();
            a += c * w;
        }
        a
    }

    /// `A(k)` exactly, for rational `k` (`None` if a coefficient is not finite).
    pub fn eval_exact(&self, k: &[Q]) -> Option<QMat> {
        let mut a = exact::exact_matrix(&self.a0)?;
        for (s, c) in &self.terms {
            let mut w = Q::one();
            for &i in s {
                w *= &k[i];
            }
            let cq = exact::exact_matrix(c)?;
            for (ra, rc) in a.iter_mut().zip(&cq) {
                for (x, y) in ra.iter_mut().zip(rc) {
                    *x += &w * y;
                }
            }
        }
        Some(a)
    }

    /// Largest entry of `|A(k) - f(k)|` over the given parameter points.
    pub fn max_residual(&self, f: impl Fn(&[f64]) -> DMatrix<f64>, points: &[Vec<f64>]) -> f64 {
        points
            .iter()
            .map(|k| (self.eval(k) - f(k)).amax())
            .fold(0.0, f64::max)
    }
}

/// The vertices of the box `[lo, hi]`.
pub fn vertices(lo: &[f64], hi: &[f64]) -> Vec<Vec<f64>> {
    let p = lo.len();
    (0..1usize << p)
        .map(|mask| {
            (0..p)
                .map(|i| if mask >> i & 1 == 1 { hi[i] } else { lo[i] })
                .collect()
        })
        .collect()
}

/// Try to certify the whole box `[lo, hi]` with one quadratic certificate (validated exactly
/// at every vertex).
///
/// # Errors
/// As [`certify_exact`], or a non-finite bound.
pub fn certify_box(fam: &MultiAffine, lo: &[f64], hi: &[f64]) -> crate::Result<LinearOutcome> {
    let verts = vertices(lo, hi);
    let mats: Vec<DMatrix<f64>> = verts.iter().map(|v| fam.eval(v)).collect();
    let mut exact_mats = vec![];
    for v in &verts {
        let vq: Vec<Q> = v
            .iter()
            .map(|&x| exact::exact(x))
            .collect::<Option<_>>()
            .ok_or_else(|| crate::Error::Input("box bound not finite".into()))?;
        exact_mats.push(
            fam.eval_exact(&vq)
                .ok_or_else(|| crate::Error::Input("family not finite".into()))?,
        );
    }
    certify_exact(&mats, &exact_mats, 0.0)
}

/// Coefficients `c_0..c_{n-1}` of the characteristic polynomial
/// `det(sI - A) = s^n + c_{n-1} s^{n-1} + ... + c_0`, exactly (Faddeev-LeVerrier).
pub fn char_poly(a: &QMat) -> Vec<Q> {
    let n = a.len();
    let mut c = vec![Q::zero(); n + 1];
    c[n] = Q::one();
    let mut m: QMat = vec![vec![Q::zero(); n]; n];
    for k in 1..=n {
        // M_k = A M_{k-1} + c_{n-k+1} I
        let mut mk = exact::mul(a, &m);
        for (i, row) in mk.iter_mut().enumerate() {
            row[i] += &c[n - k + 1];
        }
        let am = exact::mul(a, &mk);
        let tr: Q = (0..n).map(|i| am[i][i].clone()).sum();
        c[n - k] = -tr / Q::from_integer((k as i64).into());
        m = mk;
    }
    c.truncate(n);
    c
}

/// Is every eigenvalue of the rational matrix `a` in the open left half-plane? Decided exactly
/// by the Routh array of its characteristic polynomial (strict stability needs every entry of
/// the first column positive; a zero entry means a root on or to the right of the axis).
pub fn routh_hurwitz(a: &QMat) -> bool {
    let n = a.len();
    if n == 0 {
        return true;
    }
    let c = char_poly(a);
    // Coefficients a_n..a_0 from the highest degree down.
    let mut coef: Vec<Q> = vec![Q::one()];
    coef.extend(c.iter().rev().cloned());
    let row = |start: usize| -> Vec<Q> { coef.iter().skip(start).step_by(2).cloned().collect() };
    let (mut r0, mut r1) = (row(0), row(1));
    let width = r0.len();
    r0.resize(width, Q::zero());
    r1.resize(width, Q::zero());
    for _ in 0..n {
        if !r1[0].is_positive() {
            return false;
        }
        let mut r2 = vec![Q::zero(); width];
        for j in 0..width - 1 {
            r2[j] = (&r1[0] * &r0[j + 1] - &r0[0] * &r1[j + 1]) / &r1[0];
        }
        r0 = r1;
        r1 = r2;
    }
    true
}

/// [`routh_hurwitz`] of the family at a floating-point parameter (taken exactly).
pub fn stable_at(fam: &MultiAffine, k: &[f64]) -> bool {
    let kq: Option<Vec<Q>> = k.iter().map(|&x| exact::exact(x)).collect();
    kq.and_then(|kq| fam.eval_exact(&kq))
        .map(|a| routh_hurwitz(&a))
        .unwrap_or(false)
}

/// One box of a subdivision.
#[derive(Clone, Debug)]
pub struct RegionBox {
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    /// `Certified`: one validated certificate covers the box. `Rejected`: every vertex and the
    /// centre is exactly non-Hurwitz (Routh-Hurwitz). `Undecided`: neither, at the finest level.
    pub kind: RegionKind,
}

/// The result of [`subdivide`].
#[derive(Clone, Debug)]
pub struct Subdivision {
    pub boxes: Vec<RegionBox>,
    /// Number of SDPs solved.
    pub sdps: usize,
    /// Fraction of the rectangle's volume in certified boxes.
    pub certified_fraction: f64,
}

fn volume(lo: &[f64], hi: &[f64]) -> f64 {
    lo.iter().zip(hi).map(|(a, b)| b - a).product()
}

/// Cover `[lo, hi]` by boxes: certify a box with one validated certificate, reject it if all
/// its vertices and its centre are exactly unstable, else halve it along every axis, down to
/// `max_depth` halvings.
///
/// # Errors
/// As [`certify_box`].
pub fn subdivide(
    fam: &MultiAffine,
    lo: &[f64],
    hi: &[f64],
    max_depth: usize,
) -> crate::Result<Subdivision> {
    subdivide_with(
        lo,
        hi,
        max_depth,
        |p| stable_at(fam, p),
        |l, h| {
            Ok(matches!(
                certify_box(fam, l, h)?,
                LinearOutcome::Certified(_)
            ))
        },
    )
}

/// The adaptive cover shared by every box certificate: a box whose vertices and centre are all
/// exactly non-Hurwitz (`stable` false at each) is rejected; one whose vertices and centre are
/// all Hurwitz is offered to `certify` (one SDP); otherwise, or when not certified, it is halved
/// along every axis, down to `max_depth` halvings, and left undecided at the finest level.
///
/// # Errors
/// Those of `certify`.
pub fn subdivide_with(
    lo: &[f64],
    hi: &[f64],
    max_depth: usize,
    stable: impl Fn(&[f64]) -> bool,
    mut certify: impl FnMut(&[f64], &[f64]) -> crate::Result<bool>,
) -> crate::Result<Subdivision> {
    let mut stack = vec![(lo.to_vec(), hi.to_vec(), 0usize)];
    let mut boxes = vec![];
    let mut sdps = 0;
    let total = volume(lo, hi);
    let mut certified = 0.0;
    while let Some((l, h, depth)) = stack.pop() {
        let centre: Vec<f64> = l.iter().zip(&h).map(|(a, b)| 0.5 * (a + b)).collect();
        let mut pts = vertices(&l, &h);
        pts.push(centre.clone());
        let n_stable = pts.iter().filter(|p| stable(p)).count();
        let kind = if n_stable == 0 {
            Some(RegionKind::Rejected)
        } else if n_stable == pts.len() {
            sdps += 1;
            certify(&l, &h)?.then_some(RegionKind::Certified)
        } else {
            None
        };
        match kind {
            Some(k) => {
                if k == RegionKind::Certified {
                    certified += volume(&l, &h);
                }
                boxes.push(RegionBox {
                    lo: l,
                    hi: h,
                    kind: k,
                });
            }
            None if depth >= max_depth => boxes.push(RegionBox {
                lo: l,
                hi: h,
                kind: RegionKind::Undecided,
            }),
            None => {
                for mask in 0..1usize << l.len() {
                    let (mut cl, mut ch) = (l.clone(), h.clone());
                    for i in 0..l.len() {
                        if mask >> i & 1 == 1 {
                            cl[i] = centre[i];
                        } else {
                            ch[i] = centre[i];
                        }
                    }
                    stack.push((cl, ch, depth + 1));
                }
            }
        }
    }
    boxes.sort_by(|a, b| a.lo.partial_cmp(&b.lo).unwrap_or(std::cmp::Ordering::Equal));
    Ok(Subdivision {
        boxes,
        sdps,
        certified_fraction: certified / total,
    })
}

/// Points of the exact stability boundary of a two-parameter family in `[lo, hi]`: along
/// `lines` horizontal and vertical lines, every change of the Routh-Hurwitz verdict between
/// neighbouring grid points, located by bisection to `bisect` steps.
pub fn boundary_points(
    fam: &MultiAffine,
    lo: [f64; 2],
    hi: [f64; 2],
    lines: usize,
    bisect: usize,
) -> Vec<(f64, f64)> {
    let mut pts = vec![];
    let at = |axis: usize, t: f64, s: f64| if axis == 0 { [t, s] } else { [s, t] };
    for axis in 0..2 {
        let other = 1 - axis;
        for li in 0..=lines {
            let s = lo[other] + (hi[other] - lo[other]) * li as f64 / lines as f64;
            let mut prev_t = lo[axis];
            let mut prev = stable_at(fam, &at(axis, prev_t, s));
            for gi in 1..=lines {
                let t = lo[axis] + (hi[axis] - lo[axis]) * gi as f64 / lines as f64;
                let cur = stable_at(fam, &at(axis, t, s));
                if cur != prev {
                    let (mut a, mut b) = (prev_t, t);
                    for _ in 0..bisect {
                        let m = 0.5 * (a + b);
                        if stable_at(fam, &at(axis, m, s)) == prev {
                            a = m;
                        } else {
                            b = m;
                        }
                    }
                    let p = at(axis, 0.5 * (a + b), s);
                    pts.push((p[0], p[1]));
                }
                prev = cur;
                prev_t = t;
            }
        }
    }
    pts
}

/// `f64` of a rational (for reports).
pub fn to_f64(q: &Q) -> f64 {
    q.to_f64().unwrap_or(f64::NAN)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn qm(a: &DMatrix<f64>) -> QMat {
        exact::exact_matrix(a).unwrap()
    }

    #[test]
    fn routh_hurwitz_on_known_matrices() {
        // Companion of (s+1)(s+2)(s+3) = s^3 + 6 s^2 + 11 s + 6: stable.
        let a = DMatrix::from_row_slice(3, 3, &[0., 1., 0., 0., 0., 1., -6., -11., -6.]);
        assert!(routh_hurwitz(&qm(&a)));
        let c = char_poly(&qm(&a));
        assert_eq!(
            c.iter().map(to_f64).collect::<Vec<_>>(),
            vec![6.0, 11.0, 6.0]
        );
        // s^3 + s^2 + s + 1 = (s+1)(s^2+1): roots on the axis, not strictly stable.
        let b = DMatrix::from_row_slice(3, 3, &[0., 1., 0., 0., 0., 1., -1., -1., -1.]);
        assert!(!routh_hurwitz(&qm(&b)));
        // Eigenvalue +1e-9.
        let d = DMatrix::from_row_slice(2, 2, &[1e-9, 5.0, 0.0, -1.0]);
        assert!(!routh_hurwitz(&qm(&d)));
    }

    #[test]
    fn interpolation_recovers_a_bilinear_family() {
        // A(k) = [[0, 1], [-k0 k1, -k1]]: bilinear (stable iff k0 k1 > 0 and k1 > 0).
        let f = |k: &[f64]| DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -k[0] * k[1], -k[1]]);
        let fam = MultiAffine::interpolate(2, f);
        let pts = vec![vec![0.3, -2.0], vec![4.0, 1.5]];
        assert!(fam.max_residual(f, &pts) < 1e-14);
        assert!(stable_at(&fam, &[1.0, 1.0]) && !stable_at(&fam, &[-1.0, 1.0]));
        // A small box inside the stable quadrant is certified; one straddling k0 = 0 is not.
        let ok = certify_box(&fam, &[1.0, 1.0], &[1.5, 1.5]).unwrap();
        assert!(ok.certificate().is_some(), "{ok:?}");
        let bad = certify_box(&fam, &[-0.5, 0.5], &[2.0, 2.0]).unwrap();
        assert!(bad.certificate().is_none());
    }

    #[test]
    fn every_certified_box_is_exactly_stable_on_a_grid() {
        let f = |k: &[f64]| DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -k[0] * k[1], -k[1]]);
        let fam = MultiAffine::interpolate(2, f);
        let sub = subdivide(&fam, &[-1.0, -1.0], &[3.0, 3.0], 3).unwrap();
        assert!(sub.certified_fraction > 0.2, "{}", sub.certified_fraction);
        for b in sub.boxes.iter().filter(|b| b.kind == RegionKind::Certified) {
            for i in 0..=4 {
                for j in 0..=4 {
                    let k = [
                        b.lo[0] + (b.hi[0] - b.lo[0]) * i as f64 / 4.0,
                        b.lo[1] + (b.hi[1] - b.lo[1]) * j as f64 / 4.0,
                    ];
                    assert!(
                        stable_at(&fam, &k),
                        "certified box {b:?} contains unstable {k:?}"
                    );
                }
            }
        }
    }
}
