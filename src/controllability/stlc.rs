//! Sussmann's sufficient condition for small-time local controllability, and the single-input
//! second-order necessary condition, on bracket *values* at the equilibrium.
//!
//! Conventions (Sussmann, "A general theorem on local controllability", SIAM J. Control Optim.
//! 25 (1987)). For `x' = f0(x) + sum_i u_i f_i(x)` with `f0(x_e) = 0`, a bracket `B` has a
//! degree `d_0(B)` in `f0` and `d_i(B)` in each `f_i`. `B` is *bad* when `d_0` is odd and every
//! `d_i` is even, *good* otherwise. For `theta in [0, 1]` its weighted degree is
//! `theta d_0 + sum_i d_i`. The symmetrization `beta(B)` sums `B` over all permutations of the
//! control labels. If the Lie algebra has full rank at `x_e` and for some `theta` every bad
//! `beta(B)(x_e)` is a linear combination of good brackets of lower weighted degree, the system
//! is STLC at `x_e`.
//!
//! Finite check. Every bracket is a combination of P. Hall basis elements of the same
//! multi-degree, and parity classes are multi-degree properties, so it suffices to test bad
//! Hall elements. Only Hall elements up to total degree `D` are enumerated, so the check is
//! complete only if the good enumerated brackets of weighted degree below `c*(theta, D)` span
//! `R^n`, where `c*` is the smallest weighted degree of a bad multi-degree of total degree
//! `> D` (those bad brackets are then neutralized automatically). [`sussmann`] checks exactly
//! this and reports the level used.

use super::quadratic::definite_combination;
use nalgebra::DMatrix;

/// Relative threshold for the span tests on bracket values: a singular value (or a
/// projection residual) below `SPAN_RTOL * scale` counts as zero, with `scale` the largest norm
/// of the bracket values at `x_e`.
///
/// Justification: the values come from exact symbolic brackets evaluated in `f64`; their error
/// is a few ulps times the size of the formula (well below `1e-12` relative for brackets up to
/// degree 6 of textbook-sized models). `1e-8` keeps four orders of magnitude above that, and
/// the evidence reports how far the deciding numbers are from the cut.
pub const SPAN_RTOL: f64 = 1e-8;

/// One bracket evaluated at the equilibrium.
#[derive(Clone, Debug)]
pub struct BracketValue {
    /// E.g. `[f1,[f1,f0]]`.
    pub label: String,
    /// Degree in each generator: index 0 is the drift `f0`, `1..=m` the input fields.
    pub degree: Vec<usize>,
    /// `B(x_e)`.
    pub value: Vec<f64>,
    /// `beta(B)(x_e)`, the sum over permutations of the control labels (equal to `value` for a
    /// single input; `None` means not computed, and `value` is used, which is more demanding).
    pub symmetrized: Option<Vec<f64>>,
}

impl BracketValue {
    pub fn total_degree(&self) -> usize {
        self.degree.iter().sum()
    }
    pub fn is_bad(&self) -> bool {
        is_bad(&self.degree)
    }
    pub fn weighted_degree(&self, theta: f64) -> f64 {
        weighted_degree(&self.degree, theta)
    }
}

/// Bad: odd degree in the drift, even degree in every input field.
pub fn is_bad(degree: &[usize]) -> bool {
    !degree.is_empty() && degree[0] % 2 == 1 && degree[1..].iter().all(|d| d % 2 == 0)
}

/// `theta d_0 + sum_i d_i`.
pub fn weighted_degree(degree: &[usize], theta: f64) -> f64 {
    theta * degree[0] as f64 + degree[1..].iter().sum::<usize>() as f64
}

/// Smallest weighted degree of a bad multi-degree of total degree above `max_degree`
/// (bad brackets need `d_0` odd and `sum d_i` even and at least 2; `f0` itself is the only
/// bad bracket with no input field, and it vanishes at an equilibrium).
pub fn unenumerated_bad_level(theta: f64, max_degree: usize) -> f64 {
    let mut best = f64::INFINITY;
    let top = max_degree + 3;
    for d0 in (1..=top).step_by(2) {
        for dc in (2..=top).step_by(2) {
            if d0 + dc > max_degree {
                best = best.min(theta * d0 as f64 + dc as f64);
            }
        }
    }
    best
}

/// Does `v` lie in the span of `basis`?
#[derive(Clone, Debug)]
pub struct SpanTest {
    /// Numerical rank of the basis.
    pub rank: usize,
    /// `|v - P v|` with `P` the orthogonal projector on the numerical span.
    pub residual: f64,
    /// The residual relative to the scale (compare with [`SPAN_RTOL`]).
    pub residual_rel: f64,
    pub in_span: bool,
}

/// Numerical span of `vectors` (each of length `n`): an orthonormal basis of the directions with
/// singular value above `SPAN_RTOL * scale`, and the smallest kept / largest dropped singular
/// value relative to `scale`.
pub fn span_basis(vectors: &[&[f64]], n: usize, scale: f64) -> (Vec<Vec<f64>>, f64, f64) {
    // Non-finite values are never decomposed (the callers reject them before deciding).
    if vectors.is_empty()
        || n == 0
        || !(scale > 0.0 && scale.is_finite())
        || vectors.iter().any(|v| v.iter().any(|a| !a.is_finite()))
    {
        return (vec![], f64::INFINITY, 0.0);
    }
    let k = vectors.len();
    let cols = k.max(n);
    let mut m = DMatrix::zeros(n, cols);
    for (j, v) in vectors.iter().enumerate() {
        for i in 0..n {
            m[(i, j)] = v[i];
        }
    }
    let svd = m.svd(true, false);
    let u = svd.u.expect("requested U");
    let tol = SPAN_RTOL * scale;
    let mut kept = Vec::new();
    let (mut smallest_kept, mut largest_dropped) = (f64::INFINITY, 0.0_f64);
    for (idx, &s) in svd.singular_values.iter().enumerate() {
        if s > tol {
            kept.push(u.column(idx).iter().copied().collect());
            smallest_kept = smallest_kept.min(s / scale);
        } else {
            largest_dropped = largest_dropped.max(s / scale);
        }
    }
    (kept, smallest_kept, largest_dropped)
}

/// Test `v` against an orthonormal basis.
pub fn in_span(basis: &[Vec<f64>], v: &[f64], scale: f64) -> SpanTest {
    let mut r = v.to_vec();
    for q in basis {
        let c: f64 = q.iter().zip(v).map(|(a, b)| a * b).sum();
        for i in 0..r.len() {
            r[i] -= c * q[i];
        }
    }
    let residual = r.iter().map(|a| a * a).sum::<f64>().sqrt();
    let residual_rel = if scale > 0.0 { residual / scale } else { 0.0 };
    SpanTest {
        rank: basis.len(),
        residual,
        residual_rel,
        in_span: residual_rel <= SPAN_RTOL,
    }
}

/// Scale of a set of bracket values: the largest norm (1 if all vanish).
pub fn scale_of(brackets: &[BracketValue]) -> f64 {
    let s = brackets
        .iter()
        .map(|b| b.value.iter().map(|a| a * a).sum::<f64>().sqrt())
        .fold(0.0, f64::max);
    if s > 0.0 { s } else { 1.0 }
}

/// Rank of all bracket values (the Lie algebra rank at `x_e` up to the enumerated degree).
pub fn lie_rank(brackets: &[BracketValue], n: usize, scale: f64) -> (usize, f64, f64) {
    let vs: Vec<&[f64]> = brackets.iter().map(|b| b.value.as_slice()).collect();
    let (basis, kept, dropped) = span_basis(&vs, n, scale);
    (basis.len(), kept, dropped)
}

/// One bad bracket checked against the good ones.
#[derive(Clone, Debug)]
pub struct BadCheck {
    pub label: String,
    pub degree: Vec<usize>,
    pub weighted_degree: f64,
    /// Rank of the good brackets of lower weighted degree.
    pub good_rank: usize,
    pub test: SpanTest,
}

/// Sussmann's condition at one `theta`.
#[derive(Clone, Debug)]
pub struct SussmannAtTheta {
    pub theta: f64,
    /// Bad multi-degrees not enumerated start at this weighted degree.
    pub level: f64,
    /// Rank of the good enumerated brackets of weighted degree below `level`.
    pub good_rank_below_level: usize,
    /// Smallest kept singular value of that set, relative to the scale (how clearly full).
    pub good_sigma_min_rel: f64,
    pub checks: Vec<BadCheck>,
    /// Every bad bracket neutralized and the good brackets below `level` span `R^n`.
    pub holds: bool,
    /// The first bad bracket (in enumeration order) that is not neutralized.
    pub first_failure: Option<usize>,
    /// Largest relative residual among neutralized bad brackets (how close to the cut).
    pub worst_neutralized_rel: f64,
}

/// Check Sussmann's condition at `theta` on the bracket values (Hall basis order).
pub fn sussmann_at(
    brackets: &[BracketValue],
    n: usize,
    max_degree: usize,
    theta: f64,
    scale: f64,
) -> SussmannAtTheta {
    let level = unenumerated_bad_level(theta, max_degree);
    let good: Vec<&BracketValue> = brackets.iter().filter(|b| !b.is_bad()).collect();
    let tie = 1e-9;
    let below: Vec<&[f64]> = good
        .iter()
        .filter(|b| b.weighted_degree(theta) < level - tie)
        .map(|b| b.value.as_slice())
        .collect();
    let (basis_level, sig_level, _) = span_basis(&below, n, scale);
    let mut checks = Vec::new();
    let mut first_failure = None;
    let mut worst = 0.0_f64;
    for b in brackets.iter().filter(|b| b.is_bad()) {
        let wd = b.weighted_degree(theta);
        let lower: Vec<&[f64]> = good
            .iter()
            .filter(|g| g.weighted_degree(theta) < wd - tie)
            .map(|g| g.value.as_slice())
            .collect();
        let (basis, _, _) = span_basis(&lower, n, scale);
        let v = b.symmetrized.as_deref().unwrap_or(&b.value);
        let test = in_span(&basis, v, scale);
        if test.in_span {
            worst = worst.max(test.residual_rel);
        } else if first_failure.is_none() {
            first_failure = Some(checks.len());
        }
        checks.push(BadCheck {
            label: b.label.clone(),
            degree: b.degree.clone(),
            weighted_degree: wd,
            good_rank: basis.len(),
            test,
        });
    }
    let holds = first_failure.is_none() && basis_level.len() == n;
    SussmannAtTheta {
        theta,
        level,
        good_rank_below_level: basis_level.len(),
        good_sigma_min_rel: if basis_level.is_empty() {
            0.0
        } else {
            sig_level
        },
        checks,
        holds,
        first_failure,
        worst_neutralized_rel: worst,
    }
}

/// The `theta` values at which the outcome can change (breakpoints where two multi-degrees
/// exchange order, including the unenumerated level), their midpoints, and the ends; `1`
/// first (Sussmann's original condition), then descending.
pub fn theta_candidates(brackets: &[BracketValue], max_degree: usize) -> Vec<f64> {
    let mut degs: Vec<(usize, usize)> = brackets
        .iter()
        .map(|b| (b.degree[0], b.degree[1..].iter().sum::<usize>()))
        .collect();
    // Representative unenumerated bad multi-degrees.
    for d0 in (1..=max_degree + 3).step_by(2) {
        for dc in (2..=max_degree + 3).step_by(2) {
            if d0 + dc > max_degree {
                degs.push((d0, dc));
            }
        }
    }
    degs.sort_unstable();
    degs.dedup();
    let mut pts = vec![0.0, 1.0];
    for (i, &(a0, ac)) in degs.iter().enumerate() {
        for &(b0, bc) in &degs[i + 1..] {
            if a0 != b0 {
                let t = (bc as f64 - ac as f64) / (a0 as f64 - b0 as f64);
                if (0.0..=1.0).contains(&t) {
                    pts.push(t);
                }
            }
        }
    }
    pts.sort_by(|a, b| b.total_cmp(a));
    pts.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    let mut out = vec![1.0];
    for w in pts.windows(2) {
        out.push(0.5 * (w[0] + w[1]));
        out.push(w[1]);
    }
    out.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    out
}

/// Sussmann's condition, at `theta = 1` first and then over the `theta` candidates in `[0, 1]`.
#[derive(Clone, Debug)]
pub struct SussmannResult {
    /// The outcome at `theta = 1`.
    pub at_one: SussmannAtTheta,
    /// The first `theta` that succeeds, if any (may be `at_one`).
    pub success: Option<SussmannAtTheta>,
    pub thetas_tried: usize,
}

pub fn sussmann(
    brackets: &[BracketValue],
    n: usize,
    max_degree: usize,
    scale: f64,
) -> SussmannResult {
    let cands = theta_candidates(brackets, max_degree);
    let at_one = sussmann_at(brackets, n, max_degree, 1.0, scale);
    if at_one.holds {
        return SussmannResult {
            success: Some(at_one.clone()),
            at_one,
            thetas_tried: 1,
        };
    }
    let mut tried = 1;
    for &t in cands.iter().skip(1) {
        tried += 1;
        let r = sussmann_at(brackets, n, max_degree, t, scale);
        if r.holds {
            return SussmannResult {
                at_one,
                success: Some(r),
                thetas_tried: tried,
            };
        }
    }
    SussmannResult {
        at_one,
        success: None,
        thetas_tried: tried,
    }
}

/// The single-input second-order necessary condition (Sussmann 1983; Hermes 1982): if
/// `[f1,[f1,f0]](x_e)` is not in the span of `{ad_f0^k f1 (x_e)}`, the system is not STLC.
/// At an equilibrium `ad_f0^k f1 (x_e) = (-A)^k b` exactly, so the span is the controllable
/// subspace of `(A, b)`; `first_order` is an orthonormal basis of it (or any spanning vectors
/// of unit size), `scale` the scale of the bracket values.
pub fn second_order_single_input(
    bracket: &[f64],
    first_order: &[Vec<f64>],
    scale: f64,
) -> SpanTest {
    let n = bracket.len();
    let vs: Vec<&[f64]> = first_order.iter().map(|v| v.as_slice()).collect();
    let (basis, _, _) = span_basis(&vs, n, 1.0);
    in_span(&basis, bracket, scale)
}

/// A covector and the definite quadratic form that obstruct STLC at second order.
#[derive(Clone, Debug, serde::Serialize)]
pub struct QuadraticObstruction {
    /// The covector in scaled coordinates (unit length) and in model coordinates (unit length).
    pub covector: Vec<f64>,
    pub covector_model: Vec<f64>,
    /// The symmetric `m x m` form `Q_ij = lambda . (B_ij + B_ji) / 2`, `B_ij = [f_i,[f0,f_j]](x_e)`
    /// (scaled units).
    pub form: Vec<Vec<f64>>,
    pub eigenvalues: Vec<f64>,
    pub positive: bool,
    /// Smallest `|eigenvalue|` relative to the bracket scale.
    pub margin_rel: f64,
    /// Candidate covectors tried.
    pub tried: usize,
}

/// The m-input second-order necessary condition at an equilibrium (Sussmann 1987, Prop. 6.3;
/// Bianchini and Stefani 1986; Coron, *Control and Nonlinearity*, 2007, Sec. 3.4): let `lambda`
/// annihilate every first-order direction `ad_f0^k f_i (x_e)`. If the quadratic form
/// `u -> sum_ij u_i u_j lambda . [f_i,[f0,f_j]](x_e)` is definite, then `lambda . (x(t) - x_e)`
/// has one sign for every small control at second order and the system is not STLC. An
/// indefinite form (e.g. `x3' = x1 x2`) decides nothing: Sussmann's condition may then hold.
///
/// `quadratic[i][j]` is `[f_(i+1),[f0,f_(j+1)]](x_e)` in scaled coordinates, `first_order` an
/// orthonormal basis of the first-order span there. Returns the obstruction with the largest
/// margin found, if any.
pub fn second_order_multi_input(
    quadratic: &[Vec<Vec<f64>>],
    first_order: &[Vec<f64>],
    n: usize,
    scale: f64,
    state_scale: &[f64],
) -> Option<QuadraticObstruction> {
    let m = quadratic.len();
    if m == 0 || quadratic.iter().flatten().flatten().any(|v| !v.is_finite()) {
        return None;
    }
    // orthonormal basis of the annihilator (complement of the first-order span)
    let mut comp: Vec<Vec<f64>> = Vec::new();
    for k in 0..n {
        let mut v = vec![0.0; n];
        v[k] = 1.0;
        for _ in 0..2 {
            for q in first_order.iter().chain(comp.iter()) {
                let d: f64 = q.iter().zip(&v).map(|(a, b)| a * b).sum();
                v.iter_mut().zip(q).for_each(|(c, a)| *c -= d * a);
            }
        }
        let nv = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        if nv > 1e-6 {
            comp.push(v.iter().map(|a| a / nv).collect());
        }
        if comp.len() + first_order.len() >= n {
            break;
        }
    }
    let p = comp.len();
    if p == 0 {
        return None;
    }
    let forms: Vec<DMatrix<f64>> = comp
        .iter()
        .map(|ck| {
            let dot = |v: &[f64]| -> f64 { v.iter().zip(ck).map(|(a, b)| a * b).sum() };
            DMatrix::from_fn(m, m, |i, j| {
                0.5 * (dot(&quadratic[i][j]) + dot(&quadratic[j][i]))
            })
        })
        .collect();
    let d = definite_combination(&forms, SPAN_RTOL * scale, 0x005e_c00d)?;
    let lambda: Vec<f64> = (0..n)
        .map(|i| (0..p).map(|k| d.coefficients[k] * comp[k][i]).sum())
        .collect();
    let model: Vec<f64> = lambda.iter().zip(state_scale).map(|(l, s)| l / s).collect();
    let nm = model
        .iter()
        .map(|a| a * a)
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    Some(QuadraticObstruction {
        covector: lambda,
        covector_model: model.iter().map(|a| a / nm).collect(),
        form: d.form,
        eigenvalues: d.eigenvalues,
        positive: d.positive,
        margin_rel: d.margin / scale,
        tried: d.tried,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bv(label: &str, degree: &[usize], value: &[f64]) -> BracketValue {
        BracketValue {
            label: label.into(),
            degree: degree.to_vec(),
            value: value.to_vec(),
            symmetrized: None,
        }
    }

    #[test]
    fn bad_classification_follows_parity() {
        assert!(is_bad(&[1, 0]));
        assert!(is_bad(&[1, 2]));
        assert!(is_bad(&[3, 2, 0]));
        assert!(!is_bad(&[1, 1]));
        assert!(!is_bad(&[2, 2]));
        assert!(!is_bad(&[1, 2, 1]));
    }

    #[test]
    fn unenumerated_level_at_theta_one_is_next_degree() {
        // Total degree D + 1 or D + 2 (parity): D = 5 -> smallest bad total 6 = 1 + ... no:
        // d0 odd, dc even >= 2, d0 + dc odd, so the first bad total above 5 is 7.
        assert!((unenumerated_bad_level(1.0, 5) - 7.0).abs() < 1e-12);
        assert!((unenumerated_bad_level(1.0, 4) - 5.0).abs() < 1e-12);
        // theta = 0: a bracket with d_c = 2 and many drifts is never enumerated.
        assert!((unenumerated_bad_level(0.0, 5) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn double_integrator_like_values_pass() {
        // x1' = x2, x2' = u: f1 = e2, [f1,f0] = -e1 (degree 2, good); the bad [f1,[f1,f0]] = 0.
        let b = vec![
            bv("f0", &[1, 0], &[0.0, 0.0]),
            bv("f1", &[0, 1], &[0.0, 1.0]),
            bv("[f1,f0]", &[1, 1], &[-1.0, 0.0]),
            bv("[f1,[f1,f0]]", &[1, 2], &[0.0, 0.0]),
        ];
        let r = sussmann(&b, 2, 3, 1.0);
        assert!(r.at_one.holds);
    }

    #[test]
    fn unneutralized_bad_bracket_is_reported() {
        // x1' = u, x2' = x1^2: [f1,[f1,f0]] = (0, 2) not in span{f1 = e1, [f1,f0] = 0}.
        let b = vec![
            bv("f0", &[1, 0], &[0.0, 0.0]),
            bv("f1", &[0, 1], &[1.0, 0.0]),
            bv("[f1,f0]", &[1, 1], &[0.0, 0.0]),
            bv("[f1,[f1,f0]]", &[1, 2], &[0.0, 2.0]),
        ];
        let r = sussmann(&b, 2, 3, 2.0);
        assert!(r.success.is_none());
        let f = r.at_one.first_failure.expect("a failure");
        assert_eq!(r.at_one.checks[f].label, "[f1,[f1,f0]]");
        let t = second_order_single_input(&[0.0, 2.0], &[vec![1.0, 0.0], vec![0.0, 0.0]], 2.0);
        assert!(!t.in_span);
    }

    #[test]
    fn theta_candidates_start_at_one_and_stay_in_range() {
        let b = vec![
            bv("f1", &[0, 1], &[1.0]),
            bv("[f1,[f1,f0]]", &[1, 2], &[0.0]),
        ];
        let c = theta_candidates(&b, 5);
        assert!((c[0] - 1.0).abs() < 1e-15);
        assert!(c.iter().all(|t| (0.0..=1.0).contains(t)));
    }

    #[test]
    fn theta_search_finds_a_weight_below_one() {
        // The bad (1,2) bracket is matched only by the good (3,1) bracket, which has higher
        // total degree (4 > 3) but lower weighted degree for theta < 1/2 (3 theta + 1 < theta + 2).
        let b = vec![
            bv("f0", &[1, 0], &[0.0, 0.0]),
            bv("f1", &[0, 1], &[1.0, 0.0]),
            bv("B", &[1, 2], &[0.0, 1.0]),
            bv("C", &[3, 1], &[0.0, 1.0]),
        ];
        let r = sussmann(&b, 2, 4, 1.0);
        assert!(!r.at_one.holds);
        let ok = r.success.expect("some theta works");
        assert!(ok.theta < 0.5, "{}", ok.theta);
        assert!(ok.theta > 0.0);
    }
}
