//! Sum-of-squares constraints on Clarabel's PSD cone, and their exact validation.
//!
//! A polynomial `p` is SOS if `p = z^T Q z` for a vector of monomials `z` and some `Q >= 0`
//! (the Gram matrix). In an SOS program the coefficients of `p` are affine in the decision
//! variables ([`LinPoly`]); [`add_sos`] adds a PSD Gram variable and one equality per monomial
//! of `z z^T`. Gram variables are block diagonal by the sign symmetries of the problem
//! ([`super::symmetry`]: entries between classes would only multiply into monomials the
//! problem cannot have), which shrinks the solver's dense blocks; validation always checks the
//! whole matrix. The basis `z` is reduced with the Newton polytope ([`newton_basis`]): only
//! monomials `a` with `2a` in the convex hull of `p`'s support can appear (an LP per candidate,
//! solved with Clarabel; a candidate is dropped only when the LP is reported infeasible).
//!
//! Validation ([`validate_gram`]) never trusts the solver: the Gram matrix is rounded to
//! dyadic rationals, projected **exactly** onto the affine space `{Q : z^T Q z = p}` (for a
//! fixed exact `p`; the constraints for distinct monomials involve disjoint entries of `Q`, so
//! the orthogonal projection spreads each monomial's residual evenly over its entries), and
//! checked PSD by exact LDL^T. Success proves `p >= 0` everywhere.

use super::exact::{self, Definiteness, Q, QMat};
use super::poly::{Mono, Poly, monomials};
use super::sdp::{LinExpr, Sdp, SdpStatus, SymVar};
use super::symmetry::SignSymmetry;
use nalgebra::DMatrix;
use num_traits::{ToPrimitive, Zero};
use std::collections::BTreeMap;

/// A polynomial whose coefficients are affine expressions in the decision variables.
pub type LinPoly = BTreeMap<Mono, LinExpr>;

/// A constant polynomial as a [`LinPoly`] (coefficients rounded to `f64` for the solver).
pub fn lin_const(p: &Poly) -> LinPoly {
    p.terms()
        .iter()
        .map(|(e, c)| (e.clone(), LinExpr::constant(c.to_f64().unwrap_or(f64::NAN))))
        .collect()
}

/// `a += c b`.
pub fn lin_add(a: &mut LinPoly, b: &LinPoly, c: f64) {
    for (e, v) in b {
        a.entry(e.clone()).or_default().add_scaled(v, c);
    }
}

/// `a * p` for a constant polynomial `p`.
pub fn lin_mul(a: &LinPoly, p: &Poly) -> LinPoly {
    let mut out = LinPoly::new();
    for (e1, v) in a {
        for (e2, c) in p.terms() {
            let e: Mono = e1.iter().zip(e2).map(|(x, y)| x + y).collect();
            out.entry(e)
                .or_default()
                .add_scaled(v, c.to_f64().unwrap_or(f64::NAN));
        }
    }
    out
}

/// The monomials of `p` that can be nonzero.
pub fn lin_support(p: &LinPoly) -> Vec<Mono> {
    p.iter()
        .filter(|(_, v)| v.constant != 0.0 || v.terms.values().any(|c| *c != 0.0))
        .map(|(e, _)| e.clone())
        .collect()
}

fn add_mono(a: &[u32], b: &[u32]) -> Mono {
    a.iter().zip(b).map(|(x, y)| x + y).collect()
}

/// Ordered index pairs `(i, j)` of `z` grouped by the monomial `z_i z_j`.
pub fn gram_pairs(basis: &[Mono]) -> BTreeMap<Mono, Vec<(usize, usize)>> {
    let mut g: BTreeMap<Mono, Vec<(usize, usize)>> = BTreeMap::new();
    for i in 0..basis.len() {
        for j in 0..basis.len() {
            g.entry(add_mono(&basis[i], &basis[j]))
                .or_default()
                .push((i, j));
        }
    }
    g
}

/// What is subtracted from the diagonal of each Gram block before it is constrained PSD.
#[derive(Clone, Copy, Debug)]
pub enum Diagonal {
    /// `Q >= 0`.
    Zero,
    /// `Q >= margin I`.
    Margin(f64),
    /// `Q >= t I` for the scalar variable `t`.
    Var(usize),
}

/// A Gram matrix variable on a basis, block diagonal: one symmetric variable per block of
/// basis positions (entries between blocks are zero).
#[derive(Clone, Debug)]
pub struct Gram {
    pub basis: Vec<Mono>,
    blocks: Vec<(Vec<usize>, SymVar)>,
}

impl Gram {
    /// A new Gram variable with the given blocks (a partition of the basis positions), each
    /// block PSD after `diag` is taken off its diagonal.
    pub fn new(sdp: &mut Sdp, basis: Vec<Mono>, blocks: Vec<Vec<usize>>, diag: Diagonal) -> Gram {
        let blocks: Vec<(Vec<usize>, SymVar)> = blocks
            .into_iter()
            .filter(|b| !b.is_empty())
            .map(|b| {
                let var = sdp.sym(b.len());
                let mut e = var.expr();
                for i in 0..b.len() {
                    match diag {
                        Diagonal::Zero => {}
                        Diagonal::Margin(c) => e.get_mut(i, i).constant -= c,
                        Diagonal::Var(t) => e.get_mut(i, i).add_term(t, -1.0),
                    }
                }
                sdp.psd(&e);
                (b, var)
            })
            .collect();
        Gram { basis, blocks }
    }
    /// Sizes of the blocks.
    pub fn block_sizes(&self) -> Vec<usize> {
        self.blocks.iter().map(|(b, _)| b.len()).collect()
    }
    /// `z^T Q z` as a [`LinPoly`].
    pub fn poly(&self) -> LinPoly {
        let mut out = LinPoly::new();
        for (b, var) in &self.blocks {
            for (ii, &i) in b.iter().enumerate() {
                for (jj, &j) in b.iter().enumerate() {
                    out.entry(add_mono(&self.basis[i], &self.basis[j]))
                        .or_default()
                        .add_term(var.var_index(ii, jj), 1.0);
                }
            }
        }
        out
    }
    /// The solver's Gram matrix on the whole basis (zero between blocks).
    pub fn value(&self, x: &[f64]) -> DMatrix<f64> {
        let n = self.basis.len();
        let mut m = DMatrix::zeros(n, n);
        for (b, var) in &self.blocks {
            let v = var.value(x);
            for (ii, &i) in b.iter().enumerate() {
                for (jj, &j) in b.iter().enumerate() {
                    m[(i, j)] = v[(ii, jj)];
                }
            }
        }
        m
    }
}

/// A new SOS polynomial `z^T Q z`, `Q >= 0`, on the given basis (one block).
pub fn sos_poly(sdp: &mut Sdp, basis: Vec<Mono>) -> Gram {
    let all = vec![(0..basis.len()).collect()];
    Gram::new(sdp, basis, all, Diagonal::Zero)
}

/// Constrain `p` to be SOS on `basis`: a Gram variable `Q >= diag`, block diagonal by the
/// classes of `sym` ([`SignSymmetry::none`] for one block), and `coeff(p) = coeff(z^T Q z)`
/// for every monomial. Returns the Gram variable, or the monomials of `p` that the blocks
/// cannot represent (then the constraints are not added; the Gram variable may be).
pub fn add_sos(
    sdp: &mut Sdp,
    p: &LinPoly,
    basis: Vec<Mono>,
    sym: &SignSymmetry,
    diag: Diagonal,
) -> Result<Gram, Vec<Mono>> {
    let blocks = sym.blocks(&basis);
    let g = Gram::new(sdp, basis, blocks, diag);
    constrain_equal(sdp, p, &g)?;
    Ok(g)
}

/// `coeff(p) = coeff(z^T Q z)` for every monomial; `Err` with the monomials of `p` that the
/// Gram variable cannot represent (nothing is added then).
pub fn constrain_equal(sdp: &mut Sdp, p: &LinPoly, g: &Gram) -> Result<(), Vec<Mono>> {
    let zqz = g.poly();
    let missing: Vec<Mono> = lin_support(p)
        .into_iter()
        .filter(|e| !zqz.contains_key(e))
        .collect();
    if !missing.is_empty() {
        return Err(missing);
    }
    for (e, q) in &zqz {
        let pe = p.get(e).cloned().unwrap_or_default();
        sdp.eq(&pe - q);
    }
    Ok(())
}

/// Monomials `a` with `2a` in the convex hull of `support` (the half Newton polytope), among
/// those of total degree between half the lowest and half the highest degree of the support.
pub fn newton_basis(n: usize, support: &[Mono]) -> Vec<Mono> {
    if support.is_empty() {
        return vec![];
    }
    let deg = |e: &Mono| e.iter().sum::<u32>();
    let lo = support.iter().map(deg).min().unwrap_or(0).div_ceil(2);
    let hi = support.iter().map(deg).max().unwrap_or(0) / 2;
    let max_i: Vec<u32> = (0..n)
        .map(|i| support.iter().map(|e| e[i]).max().unwrap_or(0))
        .collect();
    let min_i: Vec<u32> = (0..n)
        .map(|i| support.iter().map(|e| e[i]).min().unwrap_or(0))
        .collect();
    monomials(n, lo, hi)
        .into_iter()
        .filter(|a| (0..n).all(|i| 2 * a[i] <= max_i[i] && 2 * a[i] >= min_i[i]))
        .filter(|a| {
            let two_a: Mono = a.iter().map(|v| 2 * v).collect();
            support.contains(&two_a) || in_hull(&two_a, support)
        })
        .collect()
}

/// Is `point` in the convex hull of `pts`? An LP feasibility problem; `true` unless the solver
/// reports infeasibility (keeping a monomial is always safe).
fn in_hull(point: &[u32], pts: &[Mono]) -> bool {
    let mut sdp = Sdp::new();
    let lam: Vec<usize> = pts.iter().map(|_| sdp.scalar_index()).collect();
    for &l in &lam {
        sdp.nonneg(LinExpr::var(l));
    }
    let mut sum = LinExpr::constant(-1.0);
    for &l in &lam {
        sum.add_term(l, 1.0);
    }
    sdp.eq(sum);
    for i in 0..point.len() {
        let mut row = LinExpr::constant(-(point[i] as f64));
        for (k, &l) in lam.iter().enumerate() {
            row.add_term(l, pts[k][i] as f64);
        }
        sdp.eq(row);
    }
    !matches!(sdp.solve().map(|s| s.status), Ok(SdpStatus::Infeasible))
}

/// Grid of the rounding of Gram matrices before projection: `2^-40`; the projection then
/// corrects what rounding (and the solver's residual) left.
pub const GRAM_BITS: u32 = 40;

/// The exact Gram certificate of an SOS polynomial.
#[derive(Clone, Debug)]
pub struct GramCertificate {
    pub gram: QMat,
    pub definiteness: Definiteness,
    /// Largest entry change made by the exact projection (as `f64`).
    pub projection_change: f64,
}

/// Prove `p >= 0` from a floating-point Gram matrix `q` on `basis`: round, project exactly onto
/// `z^T Q z = p`, check PSD exactly.
pub fn validate_gram(
    p: &Poly,
    basis: &[Mono],
    q: &DMatrix<f64>,
) -> Result<GramCertificate, String> {
    let n = basis.len();
    let pairs = gram_pairs(basis);
    if let Some(e) = p.terms().keys().find(|e| !pairs.contains_key(*e)) {
        return Err(format!("monomial {e:?} of p is outside the Gram basis"));
    }
    let sym = (q + q.transpose()) * 0.5;
    let mut g = exact::round_symmetric(&sym, GRAM_BITS).ok_or("non-finite Gram matrix")?;
    let mut change: f64 = 0.0;
    for (e, ps) in &pairs {
        let sum: Q = ps.iter().map(|&(i, j)| g[i][j].clone()).sum();
        let resid = p.coeff(e) - sum;
        if resid.is_zero() {
            continue;
        }
        let corr = resid / Q::from_integer((ps.len() as i64).into());
        change = change.max(corr.to_f64().unwrap_or(f64::INFINITY).abs());
        for &(i, j) in ps {
            g[i][j] += &corr;
        }
    }
    debug_assert!((0..n).all(|i| (0..n).all(|j| g[i][j] == g[j][i])));
    let d = exact::definiteness(&g);
    if !d.positive_semidefinite {
        return Err(format!(
            "projected Gram matrix is not PSD (exact LDL^T; projection changed entries by up to {change:.2e})"
        ));
    }
    Ok(GramCertificate {
        gram: g,
        definiteness: d,
        projection_change: change,
    })
}

/// The exact polynomial `z^T Q z` of a rational Gram matrix.
pub fn gram_to_poly(n_vars: usize, basis: &[Mono], g: &QMat) -> Poly {
    let mut p = Poly::zero(n_vars);
    for i in 0..basis.len() {
        for j in 0..basis.len() {
            p.add_term(add_mono(&basis[i], &basis[j]), g[i][j].clone());
        }
    }
    p
}

/// Prove that a fixed exact polynomial is SOS: an SDP maximizing the smallest eigenvalue of
/// the Gram matrix (an interior point survives rounding), then [`validate_gram`].
pub fn prove_sos(p: &Poly) -> Result<GramCertificate, String> {
    let n = p.n_vars();
    let support: Vec<Mono> = p.terms().keys().cloned().collect();
    let basis = newton_basis(n, &support);
    let mut sdp = Sdp::new();
    let t = sdp.scalar_index();
    let sym = SignSymmetry::of(&[p], &[]);
    let blocks = sym.blocks(&basis);
    let g = Gram::new(&mut sdp, basis.clone(), blocks, Diagonal::Var(t));
    if let Err(missing) = constrain_equal(&mut sdp, &lin_const(p), &g) {
        return Err(format!(
            "monomials {missing:?} cannot be represented: p is not SOS"
        ));
    }
    // t <= 1 keeps the problem bounded.
    sdp.nonneg(&LinExpr::constant(1.0) - &LinExpr::var(t));
    sdp.minimize(LinExpr::var(t).scaled(-1.0));
    let sol = sdp.solve()?;
    if sol.status != SdpStatus::Solved {
        return Err(format!("solver status {:?}", sol.status));
    }
    validate_gram(p, &basis, &g.value(&sol.x))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn newton_polytope_drops_impossible_monomials() {
        // p = x^4 y^2 + x^2 y^4 + 1 (Motzkin-like support): half polytope has 1, x y, x^2 y, x y^2.
        let sup = vec![vec![4, 2], vec![2, 4], vec![0, 0]];
        let b = newton_basis(2, &sup);
        assert!(b.contains(&vec![2, 1]) && b.contains(&vec![1, 2]) && b.contains(&vec![0, 0]));
        assert!(b.contains(&vec![1, 1]));
        assert!(!b.contains(&vec![2, 0]) && !b.contains(&vec![0, 2]) && !b.contains(&vec![1, 0]));
    }

    #[test]
    fn proves_a_sos_and_refuses_a_negative_polynomial() {
        // (x - y)^2 + x^4: SOS. x^2 - y^2: not nonnegative.
        let (x, y) = (Poly::var(2, 0), Poly::var(2, 1));
        let d = &x - &y;
        let p = &d.mul(&d) + &x.pow(4);
        let c = prove_sos(&p).expect("SOS");
        assert!(c.definiteness.positive_semidefinite);
        let back = gram_to_poly(
            2,
            &newton_basis(2, &p.terms().keys().cloned().collect::<Vec<_>>()),
            &c.gram,
        );
        assert_eq!(back, p);
        let bad = &x.mul(&x) - &y.mul(&y);
        assert!(prove_sos(&bad).is_err());
    }

    #[test]
    fn motzkin_is_not_certified() {
        // The Motzkin polynomial is nonnegative but not SOS: validation must fail, not err
        // towards success.
        let m = Poly::from_f64_terms(
            2,
            &[
                (vec![4, 2], 1.0),
                (vec![2, 4], 1.0),
                (vec![2, 2], -3.0),
                (vec![0, 0], 1.0),
            ],
        )
        .unwrap();
        assert!(prove_sos(&m).is_err());
    }
}
