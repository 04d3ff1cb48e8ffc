//! Proofs about the image of `F(z) = f(x, u)` near `z_e = (x_e, u_e)` when `DF(z_e) = [A B]`
//! is rank-deficient: the certificates that decide Brockett's condition. (The direction search
//! of [`super::brockett`] only gathers evidence: a local solver that finds no preimage proves
//! nothing.) Everything here runs on the scaled system of [`super::brockett::ScaledSystem`],
//! so ranks and definiteness are decided on data of unit scale.
//!
//! Only the variables that `F` depends on (symbolically) take part: `F` is constant along the
//! others, so they change neither the image nor any argument below.
//!
//! 1. **Linear structure** ([`linear_structure`]): `F` is linear and homogeneous in a set `V`
//!    of variables about `z_e`, `F(y, v) = M(y) (v - v_e)`, shown symbolically
//!    (`d^2 F / dv dv' = 0` for all `v, v'` in `V` and `F(y, v_e) = 0` fold to zero), and
//!    `M(y_e)` has full column rank `k < n`. Full column rank is open, so near `y_e` the range of
//!    `M(y)` is a `k`-dimensional subspace depending continuously on `y`; a direction `w` outside
//!    the range of `M(y_e)` (the complement of the range of `[A B]`, which equals it) keeps a
//!    positive distance from it, and no multiple `eps w`, `eps != 0`, is in `F(N)` for a small
//!    neighbourhood `N`. Driftless systems `G(x) u` and the flyer's `(alpha sin beta, alpha cos
//!    beta)` are of this kind.
//! 2. **Second order** ([`second_order`]): `K = ker DF(z_e)`, `C` the left kernel. On the
//!    manifold `S = {z : P F(z) = 0}` (`P` the projection onto the range of `DF(z_e)`, regular
//!    with tangent `K` at `z_e`), `F` takes values in `C`, and for `c` in `C` the function
//!    `c . F` on `S` has a critical point at `z_e` with Hessian `H_c = c . D^2F(z_e)` restricted
//!    to `K` (the curvature of `S` enters through `DF`, which `c` annihilates). If `H_c` is
//!    negative definite, `c . F < 0` on `S` near `z_e` except at `z_e`; a target `eps c`,
//!    `eps > 0`, would need `z` in `S` with `c . F(z) = eps |c|^2 > 0`: it is not in the image
//!    (Brockett's condition **fails**). If `C` has dimension 1 and `H_c` is nondegenerate and
//!    indefinite, the Morse lemma with parameters (the level sets of `P F` near `z_e` carry
//!    nondegenerate indefinite critical points whose values tend to 0) shows that `F` is open
//!    at `z_e` (the condition **holds**).
//!
//! 3. **Odd order** ([`odd_order`], corank 1): with `c` spanning the left kernel, solve
//!    `P F(z_e + t xi + W eta(t)) = 0` for `eta` as a power series (chord iterations on Taylor
//!    jets; `xi` in `K`, `W` a basis of the complement of `K`), and expand `g(t) = c . F` along
//!    that curve in `S`. If its leading coefficient is of odd order `k`, `g(+-r) = +-kappa r^k +
//!    o(r^k)` have opposite signs for every small `r`; on the nearby level sets `P F = a` (which
//!    are connected manifolds near `z_e`, implicit function theorem) the same holds by continuity,
//!    and the intermediate value theorem gives a preimage of every `(a, s)` with `|s| <
//!    |kappa| r^k / 2`: the image of every neighbourhood covers a neighbourhood of 0 (**holds**;
//!    `x' = u, y' = x^3` is the textbook case).
//!
//! Anything else is left to the direction search, whose outcome is reported as evidence and
//! decides nothing.

use nalgebra::DMatrix;

use super::brockett::range_complement;
use super::linear::{RANK_RTOL, rank_test};
use super::quadratic::{Definite, definite_combination, sorted_eigenvalues};
use crate::expr::{Expr, Tape};
use crate::flat::jet::Jet;
use crate::scalar::Scalar;

/// Relative margin for definiteness: eigenvalues of the (scaled) second-order forms must exceed
/// `QUADRATIC_RTOL` times the largest entry of the Hessians. The Hessians are exact symbolic
/// second derivatives evaluated in floating point (errors of a few ulps of the terms), and the
/// eigenvalues of a symmetric matrix move by at most the norm of a perturbation (Weyl), so a
/// margin eight orders above rounding cannot be produced by rounding.
pub const QUADRATIC_RTOL: f64 = 1e-8;

/// Seed of the random combinations tried by the second-order test (fixed: the test is part of
/// the decision, and the same model must give the same bytes).
const SECOND_ORDER_SEED: u64 = 0x0b0c_2e77;

/// `F` is linear and homogeneous in `vars` about `z_e`, with `M(y_e)` of full column rank.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LinearStructure {
    /// Indices into `x ++ u`.
    pub vars: Vec<usize>,
    /// Rank of `M(y_e) = dF/dv` (scaled) = `vars.len()`.
    pub rank: usize,
    /// Its smallest singular value relative to the largest.
    pub sigma_min_rel: f64,
}

/// What the second-order test shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SecondOrderKind {
    /// `H_c` definite: `eps c` (the sign that `c . F` never takes on `S`) is not in the image.
    Definite,
    /// Corank 1 and `H_c` nondegenerate indefinite: `F` is open at `z_e`.
    Indefinite,
}

/// The second-order certificate.
#[derive(Clone, Debug, serde::Serialize)]
pub struct SecondOrder {
    pub kind: SecondOrderKind,
    /// The covector `c` in scaled coordinates (unit length); for [`SecondOrderKind::Definite`]
    /// with the sign for which `H_c` is negative definite, so `eps c`, `eps > 0`, is uncovered.
    pub covector: Vec<f64>,
    /// Eigenvalues of `H_c` on `K`, ascending, in scaled units.
    pub eigenvalues: Vec<f64>,
    /// Smallest `|eigenvalue|` relative to the largest Hessian entry.
    pub margin_rel: f64,
    /// Dimension of `K` (over the variables `F` depends on).
    pub kernel_dim: usize,
    pub tried: usize,
}

/// The variables some component of `f` depends on (symbolically).
pub fn used_vars(f: &[Expr], nz: usize) -> Vec<usize> {
    (0..nz)
        .filter(|&v| f.iter().any(|e| e.depends_on(v)))
        .collect()
}

/// Test 1 (module docs). `f` are the scaled dynamics as expressions in `x ++ u`, `z_e` the
/// scaled equilibrium, `n` the number of states; inputs are tried first, then states.
pub fn linear_structure(f: &[Expr], z_e: &[f64], n: usize) -> Option<LinearStructure> {
    let used = used_vars(f, z_e.len());
    let order = used
        .iter()
        .filter(|&&v| v >= n)
        .chain(used.iter().filter(|&&v| v < n))
        .copied();
    let mut vars: Vec<usize> = Vec::new();
    let mut columns: Vec<Vec<Expr>> = Vec::new();
    for v in order {
        let dv: Vec<Expr> = f.iter().map(|e| e.diff(v)).collect();
        let linear = |w: &usize| !dv.iter().any(|e| e.depends_on(*w));
        if linear(&v) && vars.iter().all(linear) {
            vars.push(v);
            columns.push(dv);
        }
    }
    if vars.is_empty() {
        return None;
    }
    let at_ve: Vec<(usize, Expr)> = vars.iter().map(|&v| (v, Expr::cst(z_e[v]))).collect();
    if !f.iter().all(|e| e.substitute(&at_ve).is_zero()) {
        return None;
    }
    let m = DMatrix::from_fn(f.len(), vars.len(), |i, j| columns[j][i].eval(z_e));
    let rt = rank_test(&m, RANK_RTOL);
    (rt.rank == vars.len() && rt.rank < f.len()).then_some(LinearStructure {
        vars,
        rank: rt.rank,
        sigma_min_rel: rt.smallest_kept_rel,
    })
}

/// An orthonormal basis (columns) of the kernel of `j` (`n x k`): the complement of the range
/// of `j^T` ([`range_complement`], the same rank cut as every other decision here).
fn kernel(j: &DMatrix<f64>) -> DMatrix<f64> {
    let cols: Vec<nalgebra::DVector<f64>> = range_complement(&j.transpose())
        .into_iter()
        .map(nalgebra::DVector::from_vec)
        .collect();
    if cols.is_empty() {
        return DMatrix::zeros(j.ncols(), 0);
    }
    DMatrix::from_columns(&cols)
}

/// What both higher-order tests need at `z_e`, computed once: the variables `F` depends on, the
/// symbolic gradients over them, the (finite) Jacobian `J` and an orthonormal basis `K` of its
/// kernel.
pub struct Local {
    used: Vec<usize>,
    grads: Vec<Vec<Expr>>,
    j: DMatrix<f64>,
    k: DMatrix<f64>,
}

impl Local {
    /// `None` when `F` depends on no variable, `J` is not finite, or its kernel is trivial.
    pub fn at(f: &[Expr], z_e: &[f64]) -> Option<Local> {
        let used = used_vars(f, z_e.len());
        if used.is_empty() {
            return None;
        }
        let grads: Vec<Vec<Expr>> = f
            .iter()
            .map(|e| used.iter().map(|&v| e.diff(v)).collect())
            .collect();
        let j = DMatrix::from_fn(f.len(), used.len(), |i, a| grads[i][a].eval(z_e));
        if j.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let k = kernel(&j);
        (k.ncols() > 0).then_some(Local { used, grads, j, k })
    }
}

/// Test 2 (module docs). `f`, `z_e` as in [`linear_structure`], `local` their [`Local`];
/// `complement` an orthonormal basis of the left kernel of `DF(z_e)` (scaled).
pub fn second_order(
    f: &[Expr],
    z_e: &[f64],
    local: &Local,
    complement: &[Vec<f64>],
) -> Option<SecondOrder> {
    let Local { used, grads, k, .. } = local;
    if complement.is_empty() {
        return None;
    }
    let hess: Vec<DMatrix<f64>> = grads
        .iter()
        .map(|g| DMatrix::from_fn(used.len(), used.len(), |a, b| g[a].diff(used[b]).eval(z_e)))
        .collect();
    if hess.iter().flat_map(|h| h.iter()).any(|v| !v.is_finite()) {
        return None;
    }
    let scale = hess
        .iter()
        .flat_map(|h| h.iter())
        .fold(0.0_f64, |a, v| a.max(v.abs()));
    if scale == 0.0 {
        return None;
    }
    let forms: Vec<DMatrix<f64>> = complement
        .iter()
        .map(|c| {
            let h = hess
                .iter()
                .zip(c)
                .fold(DMatrix::zeros(used.len(), used.len()), |acc, (h, ci)| {
                    acc + h * *ci
                });
            k.transpose() * h * k / scale
        })
        .collect();
    let certificate = |d: Definite, kind| {
        let sign = if d.positive { -1.0 } else { 1.0 };
        let covector: Vec<f64> = (0..f.len())
            .map(|i| {
                sign * (0..complement.len())
                    .map(|q| d.coefficients[q] * complement[q][i])
                    .sum::<f64>()
            })
            .collect();
        let nc = covector.iter().map(|a| a * a).sum::<f64>().sqrt();
        let mut eigenvalues: Vec<f64> = d.eigenvalues.iter().map(|e| e * sign * scale).collect();
        eigenvalues.sort_by(|a, b| a.total_cmp(b));
        SecondOrder {
            kind,
            covector: covector.iter().map(|a| a / nc).collect(),
            eigenvalues,
            margin_rel: d.margin,
            kernel_dim: k.ncols(),
            tried: d.tried,
        }
    };
    if let Some(d) = definite_combination(&forms, QUADRATIC_RTOL, SECOND_ORDER_SEED) {
        return Some(certificate(d, SecondOrderKind::Definite));
    }
    indefinite(&forms, complement.len()).map(|d| certificate(d, SecondOrderKind::Indefinite))
}

/// Corank 1: the single form, when nondegenerate (every `|eigenvalue|` above the margin) with
/// both signs.
fn indefinite(forms: &[DMatrix<f64>], corank: usize) -> Option<Definite> {
    if corank != 1 {
        return None;
    }
    let q = &forms[0];
    let ev = sorted_eigenvalues(q);
    let margin = ev.iter().fold(f64::INFINITY, |a, e| a.min(e.abs()));
    let mixed = ev[0] < 0.0 && ev[ev.len() - 1] > 0.0;
    (mixed && margin > QUADRATIC_RTOL).then(|| Definite {
        coefficients: vec![1.0],
        form: (0..q.nrows())
            .map(|i| (0..q.ncols()).map(|j| q[(i, j)]).collect())
            .collect(),
        eigenvalues: ev,
        positive: false,
        margin,
        tried: 1,
    })
}

/// Order of the Taylor expansion of `c . F` along curves in `S` by [`odd_order`].
pub const JET_ORDER: usize = 7;

/// A Taylor coefficient of `g` counts as zero below `JET_RTOL` times the largest entry of the
/// (scaled, unit-sized) Jacobian: the recurrences are exact up to rounding of the terms, so a
/// nonzero coefficient that small cannot be told from rounding, and lower coefficients that do
/// not clear it are treated as absent (the decision is as sharp as a rank decision).
pub const JET_RTOL: f64 = 1e-8;

/// Directions in `K` tried by [`odd_order`] besides its basis.
const ODD_ORDER_DIRECTIONS: usize = 16;

/// The odd-order certificate of coverage.
#[derive(Clone, Debug, serde::Serialize)]
pub struct OddOrder {
    /// The direction `xi` in the kernel of `DF(z_e)` (scaled, over the variables `F` depends on,
    /// indexed as `x ++ u`).
    pub direction: Vec<f64>,
    /// The leading order `k` (odd) of `g(t) = c . F` along the curve, and its coefficient
    /// relative to the Jacobian scale.
    pub order: usize,
    pub coefficient_rel: f64,
    /// The covector `c` (scaled, unit).
    pub covector: Vec<f64>,
}

/// Test 3 (module docs): corank 1 only. `local` is the [`Local`] of `f` at `z_e`.
pub fn odd_order(
    f: &[Expr],
    z_e: &[f64],
    local: &Local,
    complement: &[Vec<f64>],
) -> Option<OddOrder> {
    let Local { used, j, k, .. } = local;
    let [c] = complement else { return None };
    let scale = j.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
    let w = kernel(&k.transpose());
    if scale == 0.0 {
        return None;
    }
    let jw_pinv = (j * &w).pseudo_inverse(RANK_RTOL).ok()?;
    let tape = Tape::compile(f);
    let mut rng = crate::rng::Rng::new(SECOND_ORDER_SEED, k.ncols() as u64);
    let dirs = (0..k.ncols())
        .map(|i| {
            (0..k.ncols())
                .map(|q| if q == i { 1.0 } else { 0.0 })
                .collect::<Vec<f64>>()
        })
        .chain((0..ODD_ORDER_DIRECTIONS).map(|_| rng.unit_vector(k.ncols())));
    for d in dirs {
        let xi: Vec<f64> = (0..used.len())
            .map(|a| (0..k.ncols()).map(|q| k[(a, q)] * d[q]).sum())
            .collect();
        let g = along_curve(&tape, z_e, used, &xi, &w, &jw_pinv, c)?;
        let lead = (1..=JET_ORDER).find(|&q| g.coeff(q).abs() > JET_RTOL * scale);
        if let Some(q) = lead.filter(|q| q % 2 == 1) {
            let mut direction = vec![0.0; z_e.len()];
            used.iter().zip(&xi).for_each(|(&v, x)| direction[v] = *x);
            return Some(OddOrder {
                direction,
                order: q,
                coefficient_rel: g.coeff(q) / scale,
                covector: c.clone(),
            });
        }
    }
    None
}

/// `g(t) = c . F(z(t))` on the curve `z(t) = z_e + t xi + W eta(t)` with `P F(z(t)) = 0` to
/// order [`JET_ORDER`] (each chord step with the constant `(J W)^+` gains one order).
fn along_curve(
    tape: &Tape,
    z_e: &[f64],
    used: &[usize],
    xi: &[f64],
    w: &DMatrix<f64>,
    jw_pinv: &DMatrix<f64>,
    c: &[f64],
) -> Option<Jet> {
    let mut eta = vec![Jet::constant(0.0, JET_ORDER); w.ncols()];
    let eval = |eta: &[Jet]| {
        let mut z: Vec<Jet> = z_e.iter().map(|&v| Jet::constant(v, JET_ORDER)).collect();
        for (a, &v) in used.iter().enumerate() {
            let mut lin = vec![0.0; JET_ORDER + 1];
            lin[0] = z_e[v];
            lin[1] = xi[a];
            let mut zv = Jet::from_coeffs(lin);
            for (q, e) in eta.iter().enumerate() {
                zv = zv + e.clone() * Jet::cst(w[(a, q)]);
            }
            z[v] = zv;
        }
        tape.eval(&z)
    };
    for _ in 0..=JET_ORDER {
        let fz = eval(&eta);
        if fz.iter().any(|e| !e.is_finite()) {
            return None;
        }
        let g = dot_jets(&fz, c);
        // P F = F - c g, coefficient by coefficient; eta -= (J W)^+ P F
        for order in 0..=JET_ORDER {
            let pf: Vec<f64> = fz
                .iter()
                .zip(c)
                .map(|(e, ci)| e.coeff(order) - ci * g.coeff(order))
                .collect();
            let step = jw_pinv * nalgebra::DVector::from_vec(pf);
            for (q, e) in eta.iter_mut().enumerate() {
                let mut cs = e.coeffs().to_vec();
                cs.resize(JET_ORDER + 1, 0.0);
                cs[order] -= step[q];
                *e = Jet::from_coeffs(cs);
            }
        }
    }
    let fz = eval(&eta);
    Some(dot_jets(&fz, c))
}

fn dot_jets(v: &[Jet], c: &[f64]) -> Jet {
    v.iter()
        .zip(c)
        .fold(Jet::constant(0.0, JET_ORDER), |acc, (e, ci)| {
            acc + e.clone() * Jet::cst(*ci)
        })
}
