//! The flatness analyses of a model file (`[flat]`, `[reference]`, `[tracking]`), returning
//! typed, serialisable outcomes; [`crate::claims::flat`] turns them into claims and figures.
//!
//! - [`inversion_outcome`]: the model's flat map ([`Prolongation`]) sampled at output jets.
//!   Sampling: `z = (x, u, kept input derivatives)` is drawn uniformly with `x` in the model's
//!   sampling box, `u` in `u_e + [-1, 1]`, derivatives in `[-1, 1]`; its output jet `Y = F(z)` is
//!   a point of the box of output jets reported (`jet_low`, `jet_high`). At each, the Jacobian is
//!   regular when `sigma_min / sigma_max > RANK_REL_TOL`, and Newton from a start perturbed by
//!   1 % of the box recovers `(x, u)` (a round trip of the inversion).
//! - [`parametrization_outcome`]: a claimed `x = phi(Y, Y', ...)`, `u = psi(...)` substituted into
//!   the dynamics along the Taylor polynomial of each sampled jet (exact derivatives by jets), and
//!   into the prolonged equations (a second method that must agree); where it fails, Newton on
//!   the prolonged equations started at the claimed value gives the model's value.
//! - [`reference_outcome`]: the reference's derivatives by jets, its inversion on a grid by
//!   continuation, the singular times (local minima of `sigma_min` along the branch that reach
//!   `RANK_REL_TOL`, refined by golden section, ends included, none merged; multiplicity = the
//!   order of vanishing of the determinant of the square prolonged Jacobian, from its ratio at
//!   two distances), and an open-loop replay
//!   of the reference inputs with the crate's integrator.
//! - [`tracking_outcome`]: the closed loop with the law, from each initial error.

use nalgebra::DMatrix;
use num_dual::Dual64;
use serde::Serialize;

use super::FlatError;
use super::inversion::{NoConvergence, Prolongation, RANK_REL_TOL, Solution, generic_point};
use super::jet::Jet;
use super::roots::{Root, RootOptions, find_roots};
use super::tracking::{jacobian_of, simulate};
use crate::expr::{Expr, Tape};
use crate::model_file::flat::{
    FlatSpec, MAX_DERIVATIVE, Parametrization, ReferenceSpec, TrackingSpec,
};
use crate::rng::Rng;
use crate::scalar::Scalar;
use crate::system::{Dynamics, System};

/// A claimed parametrization holds at a sample when every state's residual
/// `|x'_j - f_j| / max(|x'_j|, |f_j|, s_j)` is below this (`s_j` the RMS of `f_j` over the
/// samples): the two sides are exact up to rounding of a few hundred operations (~1e-13).
pub const PARAM_TOL: f64 = 1e-8;
/// Relative perturbation of the Newton start in the round trip of [`inversion_outcome`], times
/// the sample's `sigma_min / sigma_max` (at most 1): the local inverse is defined on a ball whose
/// radius is proportional to the smallest singular value of the prolonged Jacobian
/// (Newton-Kantorovich), so a start perturbed in proportion to it stays in the basin of the
/// local inverse being checked. A fixed perturbation near the singular set lets Newton reach
/// another exact preimage (the kinematic car's `phi + pi`, `theta + 2 pi`), which says nothing
/// about local invertibility.
pub const ROUND_TRIP_PERTURBATION: f64 = 0.01;
/// Round trips are run where `sigma_min / sigma_max` exceeds this: closer to the singular set
/// the recovered values carry an error of about (residual / sigma), above [`ROUND_TRIP_TOL`],
/// and Newton may reach another preimage (the local inverse is what is claimed).
pub const ROUND_TRIP_MIN_SIGMA: f64 = 1e-4;
/// A round trip recovers `(x, u)` when each differs from the sampled one by at most this
/// fraction of (|value| + box width).
pub const ROUND_TRIP_TOL: f64 = 1e-6;
/// `flat.inversion` holds when at most this fraction of the samples is singular: the singular
/// set has measure zero, so a sample is classed singular only inside the tolerance band around
/// it (for the unicycle, |v| below about 1e-4 of the box); a larger fraction means a singular
/// region.
pub const SINGULAR_FRACTION_MAX: f64 = 0.01;
/// Tracking converges when every run's final error (scaled norm) is at most this fraction of
/// its initial error.
pub const CONVERGE_RATIO: f64 = 0.05;
/// A run has left the reference when its scaled error exceeds this multiple of its initial one.
pub const LEAVE_FACTOR: f64 = 10.0;
/// Smallest initial error norm the ratios are taken against (scaled units): a zero initial
/// error (a replay with feedback) is judged against this floor, far above integration error
/// (rtol 1e-9) and far below any error a user sets.
pub const MIN_ERROR_NORM: f64 = 1e-6;

/// Names of the unknowns of a prolongation: states, inputs, then `u_d<l>`.
pub fn unknown_names(sys: &System, p: &Prolongation) -> Vec<String> {
    let mut v: Vec<String> = sys.states.iter().chain(&sys.inputs).cloned().collect();
    v.extend(
        p.kept_derivatives()
            .iter()
            .map(|(l, j)| format!("{}_d{l}", sys.inputs[*j])),
    );
    v
}

/// Output-jet names `X, Y, X_d1, ...` up to `order`.
pub fn jet_labels(names: &[String], order: usize) -> Vec<String> {
    let mut v = Vec::new();
    for k in 0..=order {
        for n in names {
            v.push(if k == 0 {
                n.clone()
            } else {
                format!("{n}_d{k}")
            });
        }
    }
    v
}

/// What [`inversion_outcome`] found.
#[derive(Clone, Debug, Serialize)]
pub struct InversionOutcome {
    /// Output derivatives used: `y^(0..=order)`.
    pub order: usize,
    pub unknowns: Vec<String>,
    pub samples: usize,
    /// Samples with a non-finite jet or Jacobian (outside the model's domain), not counted.
    pub non_finite: usize,
    pub singular: usize,
    pub singular_fraction: f64,
    pub min_sigma_rel: f64,
    pub median_sigma_rel: f64,
    /// Regular samples where Newton from the perturbed start did not return `(x, u)`.
    pub round_trip_failures: usize,
    pub jet_low: Vec<f64>,
    pub jet_high: Vec<f64>,
    pub rank_rel_tol: f64,
}

fn box_widths(sys: &System, p: &Prolongation) -> Vec<f64> {
    (0..p.dim())
        .map(|k| {
            if k < sys.n() {
                (sys.sample_high[k] - sys.sample_low[k]).max(0.0)
            } else {
                2.0
            }
        })
        .collect()
}

/// Sample the flat map of `p` at `samples` output jets (see the module docs).
pub fn inversion_outcome(
    sys: &System,
    p: &Prolongation,
    samples: usize,
    seed: u64,
) -> InversionOutcome {
    let mut rng = Rng::new(seed ^ 0x1a7e_5eed, 21);
    let widths = box_widths(sys, p);
    let d = p.dim();
    let (n, m) = (sys.n(), sys.m());
    let mut low = vec![f64::INFINITY; d];
    let mut high = vec![f64::NEG_INFINITY; d];
    let mut sigmas = Vec::with_capacity(samples);
    let (mut non_finite, mut singular, mut failures) = (0, 0, 0);
    for _ in 0..samples {
        let z = p.random_unknowns(sys, &mut rng);
        let y = p.forward(&z);
        let sigma = p.sigma_rel(&z);
        if !y.iter().all(|v| v.is_finite()) || !sigma.is_finite() {
            non_finite += 1;
            continue;
        }
        for k in 0..d {
            low[k] = low[k].min(y[k]);
            high[k] = high[k].max(y[k]);
        }
        sigmas.push(sigma);
        if sigma <= RANK_REL_TOL {
            singular += 1;
            continue;
        }
        if sigma <= ROUND_TRIP_MIN_SIGMA {
            continue;
        }
        let start: Vec<f64> = (0..d)
            .map(|k| {
                z[k] + ROUND_TRIP_PERTURBATION
                    * sigma.min(1.0)
                    * rng.range(-1.0, 1.0)
                    * (z[k].abs() + widths[k])
            })
            .collect();
        let ok = p.solve(&y, &start).is_ok_and(|s| {
            (0..n + m).all(|k| (s.z[k] - z[k]).abs() <= ROUND_TRIP_TOL * (z[k].abs() + widths[k]))
        });
        if !ok {
            failures += 1;
        }
    }
    let counted = sigmas.len();
    sigmas.sort_by(f64::total_cmp);
    InversionOutcome {
        order: p.order(),
        unknowns: unknown_names(sys, p),
        samples: counted,
        non_finite,
        singular,
        singular_fraction: if counted > 0 {
            singular as f64 / counted as f64
        } else {
            1.0
        },
        min_sigma_rel: sigmas.first().copied().unwrap_or(0.0),
        median_sigma_rel: sigmas.get(counted / 2).copied().unwrap_or(0.0),
        round_trip_failures: failures,
        jet_low: low
            .iter()
            .map(|v| if v.is_finite() { *v } else { 0.0 })
            .collect(),
        jet_high: high
            .iter()
            .map(|v| if v.is_finite() { *v } else { 0.0 })
            .collect(),
        rank_rel_tol: RANK_REL_TOL,
    }
}

/// What [`parametrization_outcome`] found.
#[derive(Clone, Debug, Serialize)]
pub struct ParametrizationOutcome {
    pub samples: usize,
    /// Samples where the claimed formulas are not finite (their singular set).
    pub non_finite: usize,
    /// Largest substitution residual (see [`PARAM_TOL`]), its state and sample.
    pub max_residual: f64,
    pub worst_state: String,
    /// Per state, the largest residual.
    pub state_residuals: Vec<f64>,
    /// Largest relative residual of the prolonged equations at the claimed values (second
    /// method).
    pub prolonged_max_residual: f64,
    /// The output jet (`jet_names`) where the residual is largest.
    pub worst_jet: Vec<f64>,
    pub jet_names: Vec<String>,
    /// At the worst jet: the claimed `(x, u)` and the model's `(x, u)` by Newton on the
    /// prolonged equations started at the claim (`None` when it did not converge).
    pub claimed: Vec<f64>,
    pub model: Option<Vec<f64>>,
    pub names: Vec<String>,
    pub tol: f64,
}

/// The Taylor polynomials `y_i(t) = sum_k Y_i^(k) t^k / k!` of a jet (index `k * p + i`).
fn jet_polys(y: &[f64], p: usize, order: usize) -> Vec<Jet> {
    (0..p)
        .map(|i| {
            let mut fact = 1.0;
            Jet::from_coeffs(
                (0..=order)
                    .map(|k| {
                        if k > 0 {
                            fact *= k as f64;
                        }
                        y[k * p + i] / fact
                    })
                    .collect(),
            )
        })
        .collect()
}

/// The jet variables `Var(k * p + i)` (k-th derivative of output i) for expressions of the
/// `[flat]` section, from the output polynomials (higher orders than available are 0).
fn jet_variables(polys: &[Jet]) -> Vec<Jet> {
    let p = polys.len();
    let mut vars = Vec::with_capacity((MAX_DERIVATIVE + 1) * p);
    let mut cur: Vec<Jet> = polys.to_vec();
    for _ in 0..=MAX_DERIVATIVE {
        vars.extend(cur.iter().cloned());
        cur = cur.iter().map(Jet::derivative).collect();
    }
    vars
}

/// The output jet `y[k * m + i] = y_i^(k)(0)`, `k = 0..=order`, of the solution of
/// `x' = f(x, u(t))` from `x(0) = z[..n]` with the input polynomial of derivatives
/// `u_j^(l)(0) = z[n + l m + j]` (`l < order`): Taylor-mode integration (Picard iteration on
/// jets, one exact order per pass), no symbolic prolongation needed at high orders.
pub fn output_jet(sys: &System, h: &Tape, z: &[f64], order: usize) -> Vec<f64> {
    let (n, m) = (sys.n(), sys.m());
    let u: Vec<Jet> = (0..m)
        .map(|j| {
            let mut fact = 1.0;
            Jet::from_coeffs(
                (0..order.max(1))
                    .map(|l| {
                        if l > 0 {
                            fact *= l as f64;
                        }
                        z.get(n + l * m + j).copied().unwrap_or(0.0) / fact
                    })
                    .collect(),
            )
        })
        .collect();
    let mut x: Vec<Jet> = (0..n).map(|i| Jet::constant(z[i], 0)).collect();
    for _ in 0..order {
        let f = sys.eval(&x, &u);
        x = f
            .iter()
            .zip(&z[..n])
            .map(|(fi, x0)| fi.truncated(order.saturating_sub(1)).integral(*x0))
            .collect();
    }
    let ys = h.eval::<Jet>(&x);
    let mut y = vec![0.0; m * (order + 1)];
    for (i, yi) in ys.iter().enumerate() {
        for k in 0..=order {
            y[k * m + i] = yi.deriv(k);
        }
    }
    y
}

/// Check a claimed parametrization at `samples` sampled output jets.
pub fn parametrization_outcome(
    sys: &System,
    spec: &FlatSpec,
    claim: &Parametrization,
    p: &Prolongation,
    samples: usize,
    seed: u64,
) -> ParametrizationOutcome {
    let (n, m) = (sys.n(), sys.m());
    let kept = p.kept_derivatives();
    let kmax = kept.iter().map(|(l, _)| *l).max().unwrap_or(0);
    // Output jets to the order the claim needs plus one (for x'), and enough for the
    // prolonged check of the kept input derivatives.
    let order = (claim.order + kmax.max(1)).max(p.order());
    let h_tape = Tape::compile(&spec.outputs);
    let claim_tape = Tape::compile(
        &claim
            .states
            .iter()
            .chain(&claim.inputs)
            .cloned()
            .collect::<Vec<Expr>>(),
    );
    let mut rng = Rng::new(seed ^ 0x9a7a_3e72, 22);
    let points: Vec<Vec<f64>> = (0..samples)
        .map(|_| generic_point(sys, order, &mut rng))
        .collect();
    // s_j: RMS of f_j over the samples' own states and inputs.
    let mut rms = vec![0.0; n];
    for z in &points {
        let f = sys.eval(&z[..n], &z[n..n + m]);
        for j in 0..n {
            rms[j] += f[j] * f[j] / samples as f64;
        }
    }
    let rms: Vec<f64> = rms.iter().map(|v| v.sqrt()).collect();
    let mut out = ParametrizationOutcome {
        samples,
        non_finite: 0,
        max_residual: 0.0,
        worst_state: String::new(),
        state_residuals: vec![0.0; n],
        prolonged_max_residual: 0.0,
        worst_jet: Vec::new(),
        jet_names: jet_labels(&spec.names, p.order()),
        claimed: Vec::new(),
        model: None,
        names: sys.states.iter().chain(&sys.inputs).cloned().collect(),
        tol: PARAM_TOL,
    };
    let mut first = true;
    for z in &points {
        let y = output_jet(sys, &h_tape, z, order);
        if !y.iter().all(|v| v.is_finite()) {
            out.non_finite += 1;
            continue;
        }
        let vars = jet_variables(&jet_polys(&y, m, order));
        let xu = claim_tape.eval::<Jet>(&vars);
        let x0: Vec<f64> = xu[..n].iter().map(Jet::value).collect();
        let u0: Vec<f64> = xu[n..].iter().map(Jet::value).collect();
        let f = sys.eval(&x0, &u0);
        let dx: Vec<f64> = xu[..n].iter().map(|j| j.deriv(1)).collect();
        if !(f
            .iter()
            .chain(&dx)
            .chain(&x0)
            .chain(&u0)
            .all(|v| v.is_finite()))
        {
            out.non_finite += 1;
            continue;
        }
        let mut worst_here = 0.0_f64;
        let mut worst_j = 0;
        for j in 0..n {
            let s = dx[j].abs().max(f[j].abs()).max(rms[j]);
            let r = if s > 0.0 {
                (dx[j] - f[j]).abs() / s
            } else {
                0.0
            };
            out.state_residuals[j] = out.state_residuals[j].max(r);
            if r > worst_here {
                worst_here = r;
                worst_j = j;
            }
        }
        // Second method: the prolonged equations at the claimed (x, u, kept derivatives).
        let mut zc: Vec<f64> = x0.iter().chain(&u0).copied().collect();
        zc.extend(kept.iter().map(|(l, j)| xu[n + j].deriv(*l)));
        let yk = &y[..p.dim()];
        let fz = p.forward(&zc);
        let pr = p.rel_residual(&fz, yk, &p.jacobian(&zc), &zc);
        if pr.is_finite() {
            out.prolonged_max_residual = out.prolonged_max_residual.max(pr);
        }
        if first || worst_here > out.max_residual {
            first = false;
            out.max_residual = out.max_residual.max(worst_here);
            out.worst_state = sys.states[worst_j].clone();
            out.worst_jet = yk.to_vec();
            out.claimed = zc[..n + m].to_vec();
            out.model = p.solve(yk, &zc).ok().map(|s| s.z[..n + m].to_vec());
        }
    }
    out
}

/// One singular time of the inversion along a reference.
#[derive(Clone, Debug, Serialize)]
pub struct SingularTime {
    pub t: f64,
    /// Order of vanishing of the determinant of the square prolonged Jacobian along the
    /// reference (rounded), and the estimate it was rounded from (log2 of the ratio of |det| at
    /// distances h/4 and h/8). For the unicycle det = v^2, so a simple zero of the speed is a
    /// singular time of multiplicity 2.
    pub multiplicity: usize,
    pub order_estimate: f64,
    pub sigma_rel: f64,
    /// At an end of the horizon.
    pub at_end: bool,
}

/// Derivatives of the reference at both ends.
#[derive(Clone, Debug, Serialize)]
pub struct Boundary {
    /// `start[i][k]` = `y_i^(k)(t0)`, `k = 0..=order`.
    pub start: Vec<Vec<f64>>,
    pub end: Vec<Vec<f64>>,
    pub t0: f64,
    pub t1: f64,
}

/// The open-loop replay of the reference inputs.
#[derive(Clone, Debug, Serialize)]
pub struct Replay {
    /// Largest `|x_j(t) - x_r,j(t)|` scaled by the span of `x_r,j` over the horizon (or 1 for
    /// a state constant within the inversion's resolution), and where.
    pub max_residual: f64,
    pub worst_t: f64,
    pub worst_state: String,
    /// Time reached (the horizon's end unless the integration failed).
    pub t_reached: f64,
    pub error: Option<String>,
}

/// What [`reference_outcome`] found.
#[derive(Clone, Debug, Serialize)]
pub struct ReferenceOutcome {
    pub boundary: Boundary,
    pub singular_times: Vec<SingularTime>,
    pub times: Vec<f64>,
    /// Reference outputs `y_r(t)` on the grid.
    pub outputs: Vec<Vec<f64>>,
    /// `x_r(t)`, `u_r(t)` on the grid (`NaN`-free: failed points repeat the last solution and
    /// are listed in `failed_times`).
    pub states: Vec<Vec<f64>>,
    pub inputs: Vec<Vec<f64>>,
    pub failed_times: Vec<f64>,
    pub sigma_rel: Vec<f64>,
    pub replay: Replay,
    /// Per state, the inversion's error bound (median over the grid of
    /// [`Prolongation::resolution`]): a span of `x_r,j` below [`SPAN_RESOLUTION_FACTOR`] times
    /// this is rounding, and the state counts as constant in the error norms.
    #[serde(skip)]
    pub resolution: Vec<f64>,
    /// The full unknowns on the grid (for warm starts; not serialised).
    #[serde(skip)]
    pub unknowns: Vec<Vec<f64>>,
}

/// Reference output jets at `t`: `y[k * p + i] = y_i^(k)(t)`, `k = 0..=order`.
pub fn reference_jet(tape: &Tape, t: f64, order: usize) -> Vec<f64> {
    let js = tape.eval::<Jet>(&[Jet::variable(t, order)]);
    let p = js.len();
    let mut y = vec![0.0; p * (order + 1)];
    for (i, j) in js.iter().enumerate() {
        for k in 0..=order {
            y[k * p + i] = j.deriv(k);
        }
    }
    y
}

/// The zeros over the reference's horizon of `e`, an expression in an output jet (`p`
/// outputs, variable `k * p + i` = `y_i^(k)`, the layout of `[flat]` names), evaluated along the
/// reference by exact jets: times and multiplicities ([`find_roots`]).
///
/// # Errors
/// As [`find_roots`] (`e` not finite somewhere on the grid, or identically zero).
pub fn roots_along(
    e: &Expr,
    p: usize,
    r: &ReferenceSpec,
    opts: &RootOptions,
) -> Result<Vec<Root>, FlatError> {
    let d = crate::model_file::flat::used_order(std::slice::from_ref(e), 0, p);
    let (rt, et) = (
        Tape::compile(&r.outputs),
        Tape::compile(std::slice::from_ref(e)),
    );
    let g = |tj: &Jet| -> Jet {
        let k = tj.order();
        let ys = rt.eval::<Jet>(&[Jet::variable(tj.value(), k + d)]);
        let mut vars = vec![Jet::constant(0.0, k); (MAX_DERIVATIVE + 1) * p];
        for (i, y) in ys.iter().enumerate() {
            let mut yj = y.clone();
            for j in 0..=d {
                vars[j * p + i] = yj.truncated(k);
                yj = yj.derivative();
            }
        }
        et.eval::<Jet>(&vars).swap_remove(0)
    };
    find_roots(&g, r.horizon.0, r.horizon.1, opts)
}

/// The reference inversion at `t`, warm-started from the regular grid solutions bracketing `t`,
/// interpolated (see [`reference_at`]).
pub fn invert_at(
    p: &Prolongation,
    tape: &Tape,
    times: &[f64],
    unknowns: &[Vec<f64>],
    sigma: &[f64],
    t: f64,
) -> Result<Solution, NoConvergence> {
    let y = reference_jet(tape, t, p.order());
    p.solve(&y, &interpolated(times, unknowns, sigma, t).2)
}

/// A Newton solution at `t` counts as the continuation's branch when it lies within this many
/// times the gap between the two bracketing grid solutions of their interpolation (in the
/// prolongation's equilibrated units, [`Prolongation::scaled_gap`]), plus [`BRANCH_ABS`].
pub const BRANCH_FACTOR: f64 = 4.0;
/// Absolute part of the branch test, in equilibrated units (O(1) at the generic point): far
/// above Newton's accuracy, far below the distance to another branch.
pub const BRANCH_ABS: f64 = 1e-6;

/// The reference unknowns at `t` on the continuation's branch, for a law: Newton from the grid
/// solutions interpolated at `t`, kept when it stays on the branch ([`BRANCH_FACTOR`]), else the
/// interpolation itself. Near a singular time Newton can reach another branch (e.g. a yaw turned
/// by pi with the thrust reversed) or a point the jet does not determine, and a law fed by it
/// jumps; grid points where the prolonged Jacobian is singular (`sigma_rel <= RANK_REL_TOL`)
/// are skipped in the interpolation for the same reason.
pub fn reference_at(p: &Prolongation, tape: &Tape, o: &ReferenceOutcome, t: f64) -> Vec<f64> {
    let (a, b, guess) = interpolated(&o.times, &o.unknowns, &o.sigma_rel, t);
    let spread = p.scaled_gap(&o.unknowns[a], &o.unknowns[b]);
    match p.solve(&reference_jet(tape, t, p.order()), &guess) {
        Ok(s) if p.scaled_gap(&s.z, &guess) <= BRANCH_FACTOR * spread + BRANCH_ABS => s.z,
        _ => guess,
    }
}

/// The grid solutions at the regular grid times bracketing `t` (`sigma_rel > RANK_REL_TOL`),
/// interpolated linearly at `t`; the one regular side when the other has none (at a singular
/// end the grid solution is not determined by the jet), the grid time at `t` when none is.
fn interpolated(
    times: &[f64],
    unknowns: &[Vec<f64>],
    sigma: &[f64],
    t: f64,
) -> (usize, usize, Vec<f64>) {
    let g = times.len();
    let j = times.partition_point(|s| *s < t).min(g - 1);
    let regular = |k: usize| sigma.get(k).is_some_and(|s| *s > RANK_REL_TOL);
    let a = (0..=j).rev().find(|&k| times[k] <= t && regular(k));
    let b = (j..g).find(|&k| regular(k));
    let (a, b) = match (a, b) {
        (Some(a), Some(b)) => (a, b),
        (Some(a), None) => (a, a),
        (None, Some(b)) => (b, b),
        (None, None) => (j, j),
    };
    let w = if times[b] > times[a] {
        ((t - times[a]) / (times[b] - times[a])).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let z = unknowns[a]
        .iter()
        .zip(&unknowns[b])
        .map(|(x, y)| x + w * (y - x))
        .collect();
    (a, b, z)
}

pub(super) fn nearest(times: &[f64], t: f64) -> usize {
    let i = times.partition_point(|s| *s < t);
    if i == 0 {
        0
    } else if i >= times.len() {
        times.len() - 1
    } else if (times[i] - t).abs() < (t - times[i - 1]).abs() {
        i
    } else {
        i - 1
    }
}

/// Random starts tried for the first point of a continuation.
const CONTINUATION_STARTS: usize = 20;

/// The regular solution at the output jet `y`, among those Newton reaches from the generic point
/// and [`CONTINUATION_STARTS`] random starts, nearest the centre of the sampling box (states at
/// the box's midpoints, inputs at `u_e`, derivatives at 0; distances in box widths, so
/// unit-invariant). A model that depends on an angle only through its sine and cosine has a
/// solution every 2 pi; the first one Newton finds can lie many periods away.
fn start_near_centre(sys: &System, p: &Prolongation, y: &[f64], rng: &mut Rng) -> Option<Vec<f64>> {
    let (n, m) = (sys.n(), sys.m());
    let widths = box_widths(sys, p);
    let centre: Vec<f64> = (0..p.dim())
        .map(|k| match k {
            k if k < n => 0.5 * (sys.sample_low[k] + sys.sample_high[k]),
            k if k < n + m => sys.u_eq[k - n],
            _ => 0.0,
        })
        .collect();
    let dist = |z: &[f64]| -> f64 {
        z.iter()
            .zip(&centre)
            .zip(&widths)
            .map(|((a, c), w)| ((a - c) / if *w > 0.0 { *w } else { 1.0 }).powi(2))
            .sum()
    };
    let mut starts = vec![p.generic_point().to_vec()];
    starts.extend((0..CONTINUATION_STARTS).map(|_| p.random_unknowns(sys, rng)));
    starts
        .iter()
        .filter_map(|s| p.solve(y, s).ok())
        .filter(|s| p.sigma_rel(&s.z) > RANK_REL_TOL)
        .map(|s| s.z)
        .min_by(|a, b| dist(a).total_cmp(&dist(b)))
}

/// Continuation of the inversion along the grid from a regular start; `(unknowns, failed)`.
fn continuation(
    sys: &System,
    p: &Prolongation,
    tape: &Tape,
    times: &[f64],
    seed: u64,
) -> Result<(Vec<Vec<f64>>, Vec<bool>), FlatError> {
    let mut rng = Rng::new(seed ^ 0x00c0_471e, 23);
    let g = times.len();
    // A regular start: the first grid time (from the middle outwards) where a multistart
    // converges to a regular point (the one nearest the sampling box's centre).
    let order: Vec<usize> = (0..g).map(|k| (g / 2 + k) % g).collect();
    let mut start = None;
    for &i in order.iter().take(g.min(50)) {
        let y = reference_jet(tape, times[i], p.order());
        if let Some(z) = start_near_centre(sys, p, &y, &mut rng) {
            start = Some((i, z));
            break;
        }
    }
    let Some((i0, z0)) = start else {
        return Err(FlatError::BadReference(
            "the inversion converges nowhere along the reference (tried 50 grid times with 20 starts each)".into(),
        ));
    };
    let mut zs = vec![z0.clone(); g];
    let mut failed = vec![false; g];
    for dir in [1_isize, -1] {
        let mut prev = z0.clone();
        let mut prev2: Option<Vec<f64>> = None;
        let mut i = i0 as isize + dir;
        while i >= 0 && (i as usize) < g {
            let iu = i as usize;
            let y = reference_jet(tape, times[iu], p.order());
            let guess: Vec<f64> = match &prev2 {
                Some(q) => prev.iter().zip(q).map(|(a, b)| 2.0 * a - b).collect(),
                None => prev.clone(),
            };
            let sol = p.solve(&y, &guess).or_else(|_| p.solve(&y, &prev));
            match sol {
                Ok(s) => {
                    prev2 = Some(prev.clone());
                    prev = s.z.clone();
                    zs[iu] = s.z;
                }
                Err(_) => {
                    failed[iu] = true;
                    zs[iu] = prev.clone();
                    prev2 = None;
                }
            }
            i += dir;
        }
    }
    Ok((zs, failed))
}

/// Golden-section minimum of `g` on `[a, b]`: `(t, g(t))`.
fn golden_min(g: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
    let r = 0.5 * (5.0_f64.sqrt() - 1.0);
    let mut c = b - r * (b - a);
    let mut d = a + r * (b - a);
    let (mut gc, mut gd) = (g(c), g(d));
    for _ in 0..80 {
        if gc < gd {
            b = d;
            d = c;
            gd = gc;
            c = b - r * (b - a);
            gc = g(c);
        } else {
            a = c;
            c = d;
            gc = gd;
            d = a + r * (b - a);
            gd = g(d);
        }
    }
    if gc < gd { (c, gc) } else { (d, gd) }
}

/// Singular times from `sigma_min` on the grid (see the module docs).
fn singular_times(
    sigma_at: &dyn Fn(f64) -> f64,
    det_at: &dyn Fn(f64) -> f64,
    times: &[f64],
    sig: &[f64],
) -> Vec<SingularTime> {
    let g = times.len();
    let h = times[1] - times[0];
    let (t0, t1) = (times[0], times[g - 1]);
    let mut found: Vec<SingularTime> = Vec::new();
    let order_at = |ts: f64, dir: f64| -> f64 {
        let (d1, d2) = (h / 4.0, h / 8.0);
        let (s1, s2) = (det_at(ts + dir * d1), det_at(ts + dir * d2));
        if s1 > 0.0 && s2 > 0.0 {
            (s1 / s2).ln() / 2.0_f64.ln()
        } else {
            f64::NAN
        }
    };
    let mut push = |t: f64, s: f64, at_end: bool| {
        let est = if at_end {
            order_at(t, if t <= t0 { 1.0 } else { -1.0 })
        } else {
            0.5 * (order_at(t, 1.0) + order_at(t, -1.0))
        };
        found.push(SingularTime {
            t,
            multiplicity: if est.is_finite() {
                est.round().max(1.0) as usize
            } else {
                1
            },
            order_estimate: if est.is_finite() { est } else { 0.0 },
            sigma_rel: s,
            at_end,
        });
    };
    // Ends.
    if sig[0] <= RANK_REL_TOL {
        push(t0, sig[0], true);
    } else if sig[1] > sig[0] {
        let (t, s) = golden_min(sigma_at, t0, t0 + h);
        if s <= RANK_REL_TOL {
            push(if t - t0 < 1e-6 * h { t0 } else { t }, s, t - t0 < 1e-6 * h);
        }
    }
    for i in 1..g - 1 {
        if sig[i] <= sig[i - 1] && sig[i] < sig[i + 1] {
            let (t, s) = golden_min(sigma_at, times[i - 1], times[i + 1]);
            if s <= RANK_REL_TOL {
                push(t, s, false);
            }
        }
    }
    if sig[g - 1] <= RANK_REL_TOL {
        push(t1, sig[g - 1], true);
    } else if sig[g - 2] > sig[g - 1] {
        let (t, s) = golden_min(sigma_at, t1 - h, t1);
        if s <= RANK_REL_TOL {
            push(if t1 - t < 1e-6 * h { t1 } else { t }, s, t1 - t < 1e-6 * h);
        }
    }
    // The same minimum found from two neighbouring cells (identical to rounding) once.
    found.sort_by(|a, b| a.t.total_cmp(&b.t));
    found.dedup_by(|a, b| (a.t - b.t).abs() <= 1e-9 * (t1 - t0));
    found
}

/// Integrate `x' = rhs(t, x)` for any state length (the crate's Dormand-Prince 5(4) at
/// fixed-size vectors, dispatched on the length).
///
/// # Errors
/// As [`simulate`]; more than 16 states is a [`FlatError::Dimension`].
pub fn simulate_any(
    rhs: &dyn Fn(f64, &[f64]) -> Vec<f64>,
    x0: &[f64],
    t_out: &[f64],
    h_max: f64,
    stop: &dyn Fn(f64, &[f64]) -> bool,
) -> Result<Vec<Vec<f64>>, FlatError> {
    macro_rules! dispatch {
        ($($n:literal),*) => {
            match x0.len() {
                $($n => simulate::<$n>(rhs, x0, t_out, h_max, stop),)*
                k => Err(FlatError::Dimension(format!("simulation of {k} states (at most 16)"))),
            }
        };
    }
    dispatch!(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16)
}

/// A state's reference varies when its span over the grid exceeds this many times its
/// resolution (the inversion's error bound, [`ReferenceOutcome::resolution`]); below, the span
/// is rounding left by the solver, and the state counts as constant.
pub const SPAN_RESOLUTION_FACTOR: f64 = 10.0;

/// Per-state scale: the span of `x_r,j` over the grid, or 1 where it is constant (a span
/// within [`SPAN_RESOLUTION_FACTOR`] times the resolution `res_j`).
fn spans(states: &[Vec<f64>], n: usize, res: &[f64]) -> Vec<f64> {
    (0..n)
        .map(|j| {
            let (lo, hi) = states
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x[j]), b.max(x[j]))
                });
            let floor = SPAN_RESOLUTION_FACTOR * res.get(j).copied().unwrap_or(0.0);
            if hi - lo > floor { hi - lo } else { 1.0 }
        })
        .collect()
}

/// Per state, the median over the grid of the inversion's error bound
/// ([`Prolongation::resolution`]); the median, since the bound grows without limit at a
/// singular time.
fn state_resolution(p: &Prolongation, jets: &[Vec<f64>], zs: &[Vec<f64>], n: usize) -> Vec<f64> {
    let per: Vec<Vec<f64>> = jets
        .iter()
        .zip(zs)
        .map(|(y, z)| p.resolution(y, z))
        .collect();
    (0..n)
        .map(|j| {
            let mut v: Vec<f64> = per.iter().map(|r| r[j]).collect();
            v.sort_by(f64::total_cmp);
            v.get(v.len() / 2).copied().unwrap_or(0.0)
        })
        .collect()
}

/// The reference analysis (see the module docs); `grid` cells on the horizon.
///
/// # Errors
/// [`FlatError::BadReference`] when the reference is not finite on the grid or the inversion
/// converges nowhere along it.
pub fn reference_outcome(
    sys: &System,
    p: &Prolongation,
    r: &ReferenceSpec,
    grid: usize,
    seed: u64,
) -> Result<ReferenceOutcome, FlatError> {
    let (n, m) = (sys.n(), sys.m());
    let tape = Tape::compile(&r.outputs);
    let (t0, t1) = r.horizon;
    let g = grid.max(8);
    let times: Vec<f64> = (0..=g)
        .map(|i| {
            if i == g {
                t1
            } else {
                t0 + (t1 - t0) * i as f64 / g as f64
            }
        })
        .collect();
    let jets: Vec<Vec<f64>> = times
        .iter()
        .map(|t| reference_jet(&tape, *t, p.order()))
        .collect();
    if let Some(i) = jets.iter().position(|y| !y.iter().all(|v| v.is_finite())) {
        return Err(FlatError::BadReference(format!(
            "the reference or one of its first {} derivatives is not finite at t = {}",
            p.order(),
            times[i]
        )));
    }
    let (zs, failed) = continuation(sys, p, &tape, &times, seed)?;
    let sig: Vec<f64> = zs.iter().map(|z| p.sigma_rel(z)).collect();
    let sigma_at = |t: f64| -> f64 {
        match invert_at(p, &tape, &times, &zs, &sig, t) {
            Ok(s) => p.sigma_rel(&s.z),
            Err(_) => 0.0,
        }
    };
    let mut sig_grid = sig.clone();
    for (i, f) in failed.iter().enumerate() {
        if *f {
            sig_grid[i] = 0.0;
        }
    }
    let det_at = |t: f64| -> f64 {
        match invert_at(p, &tape, &times, &zs, &sig, t) {
            Ok(s) => p.det_scaled(&s.z).abs(),
            Err(_) => 0.0,
        }
    };
    let singular = singular_times(&sigma_at, &det_at, &times, &sig_grid);
    let bnd = |t: f64| -> Vec<Vec<f64>> {
        let y = reference_jet(&tape, t, p.order());
        (0..m)
            .map(|i| (0..=p.order()).map(|k| y[k * m + i]).collect())
            .collect()
    };
    let states: Vec<Vec<f64>> = zs.iter().map(|z| z[..n].to_vec()).collect();
    let inputs: Vec<Vec<f64>> = zs.iter().map(|z| z[n..n + m].to_vec()).collect();
    let resolution = state_resolution(p, &jets, &zs, n);
    let replay = replay(sys, p, &tape, (&times, &zs, &sig), &states, &resolution);
    Ok(ReferenceOutcome {
        boundary: Boundary {
            start: bnd(t0),
            end: bnd(t1),
            t0,
            t1,
        },
        singular_times: singular,
        outputs: jets.iter().map(|y| y[..m].to_vec()).collect(),
        failed_times: times
            .iter()
            .zip(&failed)
            .filter(|(_, f)| **f)
            .map(|(t, _)| *t)
            .collect(),
        times,
        states,
        inputs,
        sigma_rel: sig,
        replay,
        resolution,
        unknowns: zs,
    })
}

/// The open-loop replay of the reference inputs; `grid` is `(times, unknowns, sigma_rel)`.
fn replay(
    sys: &System,
    p: &Prolongation,
    tape: &Tape,
    (times, zs, sigma): (&[f64], &[Vec<f64>], &[f64]),
    states: &[Vec<f64>],
    resolution: &[f64],
) -> Replay {
    let (n, m) = (sys.n(), sys.m());
    let rhs = |t: f64, x: &[f64]| -> Vec<f64> {
        match invert_at(p, tape, times, zs, sigma, t) {
            Ok(s) => sys.eval(x, &s.z[n..n + m]),
            Err(_) => {
                let i = nearest(times, t);
                sys.eval(x, &zs[i][n..n + m])
            }
        }
    };
    let h = times[1] - times[0];
    let run = simulate_any(&rhs, &states[0], times, h, &|_: f64, x: &[f64]| {
        !x.iter().all(|v| v.is_finite())
    });
    let sc = spans(states, n, resolution);
    match run {
        Ok(xs) => {
            let mut out = Replay {
                max_residual: 0.0,
                worst_t: times[0],
                worst_state: sys.states[0].clone(),
                t_reached: times[xs.len() - 1],
                error: None,
            };
            for (k, x) in xs.iter().enumerate() {
                for j in 0..n {
                    let r = (x[j] - states[k][j]).abs() / sc[j];
                    if r > out.max_residual || !r.is_finite() {
                        out.max_residual = if r.is_finite() { r } else { f64::MAX };
                        out.worst_t = times[k];
                        out.worst_state = sys.states[j].clone();
                    }
                }
            }
            out
        }
        Err(e) => Replay {
            max_residual: 0.0,
            worst_t: times[0],
            worst_state: String::new(),
            t_reached: times[0],
            error: Some(e.to_string()),
        },
    }
}

/// The variables of a tracking law (the layout of
/// [`crate::model_file::flat::tracking_scope_names`]): the states `x`, time, the reference
/// output jet `y` (`p` outputs, padded with zeros to [`MAX_DERIVATIVE`]), and the reference
/// states and inputs `zr = (x_r, u_r)`.
pub fn law_variables<S: Scalar>(x: &[S], t: f64, y: &[f64], zr: &[f64], p: usize) -> Vec<S> {
    let mut vars: Vec<S> = x.to_vec();
    vars.push(S::cst(t));
    vars.extend(padded_jet(y, p).into_iter().map(S::cst));
    vars.extend(zr.iter().map(|v| S::cst(*v)));
    vars
}

/// An output jet `y` of `p` outputs (index `k * p + i`) padded with zeros to the
/// [`MAX_DERIVATIVE`] derivatives that `[flat]` and `[tracking]` expressions may name.
pub fn padded_jet(y: &[f64], p: usize) -> Vec<f64> {
    let mut v = vec![0.0; (MAX_DERIVATIVE + 1) * p];
    let len = y.len().min(v.len());
    v[..len].copy_from_slice(&y[..len]);
    v
}

/// A tracking law at zero error along the reference, at one grid time.
#[derive(Clone, Debug)]
pub struct LawAtReference {
    pub t: f64,
    /// `f(x_r, law(x_r)) - f(x_r, u_r)` per state: zero iff the reference solves the closed
    /// loop at `t` (`f(x_r, u_r) = x_r'` by the inversion).
    pub defect: Vec<f64>,
    /// `A(t) = d/de f(x_r + e, law(x_r + e)) at e = 0` (forward AD through the law's and the
    /// model's expressions): the linearized error dynamics `e' = A(t) e`.
    pub jacobian: DMatrix<f64>,
}

/// The law of `tr` at zero error at every grid time of `reference` (the reference inputs of
/// the grid inversion, no Newton solve): defect and linearized error dynamics.
pub fn law_at_reference(
    sys: &System,
    p: &Prolongation,
    r: &ReferenceSpec,
    tr: &TrackingSpec,
    reference: &ReferenceOutcome,
) -> Vec<LawAtReference> {
    let (n, m) = (sys.n(), sys.m());
    let ref_tape = Tape::compile(&r.outputs);
    let law = Tape::compile(&tr.law);
    let jorder = tr.order.max(p.order());
    reference
        .times
        .iter()
        .zip(&reference.unknowns)
        .map(|(&t, z)| {
            let y = reference_jet(&ref_tape, t, jorder);
            let zr = &z[..n + m];
            let xr = &z[..n];
            let u = law.eval::<f64>(&law_variables(xr, t, &y, zr, m));
            let f = sys.eval(xr, &u);
            let fr = sys.eval(xr, &z[n..n + m]);
            let jacobian = jacobian_of(
                |e: &[Dual64]| {
                    let x: Vec<Dual64> = e.iter().zip(xr).map(|(a, b)| *a + *b).collect();
                    let u = law.eval::<Dual64>(&law_variables(&x, t, &y, zr, m));
                    sys.eval(&x, &u)
                },
                &vec![0.0; n],
            );
            LawAtReference {
                t,
                defect: f.iter().zip(&fr).map(|(a, b)| a - b).collect(),
                jacobian,
            }
        })
        .collect()
}

/// One tracking run.
#[derive(Clone, Debug, Serialize)]
pub struct TrackingRun {
    pub initial_error: Vec<f64>,
    /// `x(T) - x_r(T)` at the last time reached.
    pub final_error: Vec<f64>,
    /// Scaled error norm at the start and the last time reached.
    pub initial_norm: f64,
    pub final_norm: f64,
    /// Where a run leaves the reference (scaled error above `LEAVE_FACTOR` times the initial,
    /// a non-finite state, or a failed integration): time and state.
    pub left_at: Option<(f64, Vec<f64>)>,
    pub error: Option<String>,
    /// `(t, scaled error norm)` for the figure.
    #[serde(skip)]
    pub history: Vec<(f64, f64)>,
    /// The simulated states and the law's inputs at the grid times reached (for figures).
    #[serde(skip)]
    pub states: Vec<Vec<f64>>,
    #[serde(skip)]
    pub inputs: Vec<Vec<f64>>,
}

impl TrackingRun {
    /// The run stayed near the reference and ended below [`CONVERGE_RATIO`] of its initial
    /// error norm (at least [`MIN_ERROR_NORM`]).
    pub fn converged(&self) -> bool {
        self.left_at.is_none()
            && self.final_norm <= CONVERGE_RATIO * self.initial_norm.max(MIN_ERROR_NORM)
    }
}

/// What [`tracking_outcome`] found.
#[derive(Clone, Debug, Serialize)]
pub struct TrackingOutcome {
    pub runs: Vec<TrackingRun>,
    /// Per state, the scale of the error norm.
    pub scales: Vec<f64>,
    pub converge_ratio: f64,
    pub leave_factor: f64,
}

/// Simulate the closed loop with the tracking law from each initial error.
pub fn tracking_outcome(
    sys: &System,
    p: &Prolongation,
    r: &ReferenceSpec,
    tr: &TrackingSpec,
    reference: &ReferenceOutcome,
) -> TrackingOutcome {
    let (n, m) = (sys.n(), sys.m());
    let ref_tape = Tape::compile(&r.outputs);
    let law = Tape::compile(&tr.law);
    let jorder = tr.order.max(p.order());
    let law_input = |x: &[f64], t: f64| -> Vec<f64> {
        let zr = reference_at(p, &ref_tape, reference, t);
        let y = reference_jet(&ref_tape, t, jorder);
        law.eval::<f64>(&law_variables(x, t, &y, &zr[..n + m], m))
    };
    tracking_outcome_with(sys, reference, &tr.initial_errors, &law_input)
}

/// Per-state scale of the error norm: the largest initial error of the state (at least 1e-3 of
/// the span of `x_r,j`), or the span where no run perturbs it.
fn error_scales(reference: &ReferenceOutcome, initial_errors: &[Vec<f64>], n: usize) -> Vec<f64> {
    let sp = spans(&reference.states, n, &reference.resolution);
    (0..n)
        .map(|j| {
            let e = initial_errors
                .iter()
                .fold(0.0_f64, |a, e| a.max(e[j].abs()));
            if e > 0.0 { e.max(sp[j] * 1e-3) } else { sp[j] }
        })
        .collect()
}

/// Simulate the closed loop `x' = f(x, law(x, t))` from `x_r(t0) + e0` for each initial error
/// `e0` (of length n), on the grid of `reference`; a run stops where it leaves the reference
/// (scaled error above [`LEAVE_FACTOR`] times the initial one, or not finite). The law is any
/// closure of the state and time: the expressions of a `[tracking]` section
/// ([`tracking_outcome`]), or the exact linearizing law
/// ([`crate::flat::exact::exact_tracking_outcome`]).
pub fn tracking_outcome_with(
    sys: &System,
    reference: &ReferenceOutcome,
    initial_errors: &[Vec<f64>],
    law: &dyn Fn(&[f64], f64) -> Vec<f64>,
) -> TrackingOutcome {
    let n = sys.n();
    let rhs = |t: f64, x: &[f64]| -> Vec<f64> { sys.eval(x, &law(x, t)) };
    let scales = error_scales(reference, initial_errors, n);
    let norm = |e: &[f64]| -> f64 {
        e.iter()
            .zip(&scales)
            .map(|(v, s)| (v / s).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let runs = initial_errors
        .iter()
        .map(|e0| tracking_run(reference, e0, &rhs, law, &norm))
        .collect();
    TrackingOutcome {
        runs,
        scales,
        converge_ratio: CONVERGE_RATIO,
        leave_factor: LEAVE_FACTOR,
    }
}

/// `x - x_r` at grid index `k`.
fn error_at(reference: &ReferenceOutcome, k: usize, x: &[f64]) -> Vec<f64> {
    x.iter()
        .zip(&reference.states[k])
        .map(|(a, b)| a - b)
        .collect()
}

/// One run of [`tracking_outcome_with`] from the initial error `e0`.
fn tracking_run(
    reference: &ReferenceOutcome,
    e0: &[f64],
    rhs: &dyn Fn(f64, &[f64]) -> Vec<f64>,
    law: &dyn Fn(&[f64], f64) -> Vec<f64>,
    norm: &dyn Fn(&[f64]) -> f64,
) -> TrackingRun {
    let times = &reference.times;
    let h = times[1] - times[0];
    let x0: Vec<f64> = reference.states[0]
        .iter()
        .zip(e0)
        .map(|(a, b)| a + b)
        .collect();
    let n0 = norm(e0);
    let stop = |t: f64, x: &[f64]| -> bool {
        let en = norm(&error_at(reference, nearest(times, t), x));
        !en.is_finite() || en > LEAVE_FACTOR * n0.max(MIN_ERROR_NORM)
    };
    let (xs, error) = match simulate_any(rhs, &x0, times, h, &stop) {
        Ok(xs) => (xs, None),
        Err(e) => (vec![x0.clone()], Some(e.to_string())),
    };
    let history: Vec<(f64, f64)> = xs
        .iter()
        .enumerate()
        .map(|(k, x)| (times[k], norm(&error_at(reference, k, x))))
        .collect();
    let k = xs.len() - 1;
    let final_error = error_at(reference, k, &xs[k]);
    let final_norm = norm(&final_error);
    let inputs: Vec<Vec<f64>> = xs
        .iter()
        .enumerate()
        .map(|(k, x)| law(x, times[k]))
        .collect();
    let left = error.is_some() || k + 1 < times.len();
    let finite = |v: &f64| if v.is_finite() { *v } else { f64::MAX };
    TrackingRun {
        initial_error: e0.to_vec(),
        final_norm: finite(&final_norm),
        final_error: final_error.iter().map(finite).collect(),
        initial_norm: n0,
        left_at: left.then(|| (times[k], xs[k].iter().map(finite).collect())),
        error,
        history,
        states: xs,
        inputs,
    }
}
