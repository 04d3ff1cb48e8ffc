//! Tracking of a reference `(x^r, y^r)` by the flyer's translational model (15), Sec. 5 of the
//! paper, where the generic flat path (`crate::flat::model`) does not reach: the hand-derived
//! flat map (a second method for the singular times of the generic inversion), the yaw-torque
//! loop of the Remark on model (2) and the exact flat inverse. The printed laws and the
//! corrected law go through the generic path (`crate::paper::flat`); the printed (16) as a
//! candidate map ([`PrintedFlatMap`]) remains for the roots of its `u^r`. Everything here is
//! derived from [`super::translational`] / [`super::planar`] by AD.

use nalgebra::DMatrix;

use super::{X4Params, planar, translational};
use crate::flat::FlatError;
use crate::flat::flatmap::FlatMap;
use crate::flat::jet::Jet;
use crate::flat::reference::{PolynomialReference, Reference, derivatives, jets};
use crate::flat::roots::{Root, RootOptions};
use crate::flat::tracking::{damped_inverse, input_jacobian, jacobian_of, simulate, wrap_angle};
use crate::scalar::Scalar;

/// Gains of (14): `nu = -k1 Delta' - k2 Delta` per axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    pub k1x: f64,
    pub k2x: f64,
    pub k1y: f64,
    pub k2y: f64,
}

impl Gains {
    /// The same `(k1, k2)` on both axes.
    pub fn uniform(k1: f64, k2: f64) -> Self {
        Gains {
            k1x: k1,
            k2x: k2,
            k1y: k1,
            k2y: k2,
        }
    }
}

/// The flat map of (15) derived from the model: `m x'' = u sin psi`, `m y'' = u cos psi` give
/// `u = s m sqrt(x''^2 + y''^2)` and `psi = atan2(s x'', s y'')` for either sign `s`, or the
/// arctan branch `psi = arctan(x''/y'')`, `u = m y'' / cos psi`. States `(x, x', y, y')`, inputs
/// `(u, psi)`. Singular where `x''^2 + y''^2 = 0` (the arctan branch also where `y'' = 0`).
#[derive(Clone, Copy, Debug)]
pub struct FlyerFlatMap {
    pub params: X4Params,
    pub branch: Branch,
}

/// Which solution `(u, psi)` of `u (sin psi, cos psi) = m a` the map takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Branch {
    /// `u = sign m |a|`, `psi = atan2(sign a_x, sign a_y)`.
    Atan2 { sign: f64 },
    /// `psi = arctan(a_x / a_y)` in `(-pi/2, pi/2)`, `u = m a_y / cos psi` (signed).
    Arctan,
}

impl FlyerFlatMap {
    /// `(u, psi)` from the reference acceleration `(x'', y'')`, over any scalar: jets for the
    /// substitution check, [`crate::expr::Expr`] for printing the formula that was checked.
    pub fn inputs_of_acceleration<S: Scalar>(&self, ax: S, ay: S) -> (S, S) {
        let m = S::cst(self.params.mass_kg);
        match self.branch {
            Branch::Atan2 { sign } => {
                let s = S::cst(sign);
                let u = s.clone() * m * (ax.clone() * ax.clone() + ay.clone() * ay.clone()).sqrt();
                (u, (s.clone() * ax).atan2(&(s * ay)))
            }
            Branch::Arctan => {
                let psi = (ax / ay.clone()).atan();
                (m * ay / psi.cos(), psi)
            }
        }
    }
}

impl FlatMap for FlyerFlatMap {
    fn n_outputs(&self) -> usize {
        2
    }
    fn order(&self) -> usize {
        2
    }
    fn map(&self, y: &[Jet]) -> (Vec<Jet>, Vec<Jet>) {
        let (xd, yd) = (y[0].derivative(), y[1].derivative());
        let (ax, ay) = (xd.derivative(), yd.derivative());
        let (u, psi) = self.inputs_of_acceleration(ax, ay);
        (vec![y[0].clone(), xd, y[1].clone(), yd], vec![u, psi])
    }
    fn regularity(&self, y: &[Jet]) -> Jet {
        let ax = y[0].derivative().derivative();
        let ay = y[1].derivative().derivative();
        ax.clone() * ax + ay.clone() * ay
    }
}

/// The printed parametrization (16) as a candidate flat map (to be checked by substitution):
/// `u = sign sqrt(x'^2 + y'^2)`, `psi = arctan(x'/y')`. Singular where `x'^2 + y'^2 = 0`.
#[derive(Clone, Copy, Debug)]
pub struct PrintedFlatMap {
    pub sign: f64,
}

impl FlatMap for PrintedFlatMap {
    fn n_outputs(&self) -> usize {
        2
    }
    fn order(&self) -> usize {
        1
    }
    fn map(&self, y: &[Jet]) -> (Vec<Jet>, Vec<Jet>) {
        let (xd, yd) = (y[0].derivative(), y[1].derivative());
        let u = Jet::cst(self.sign) * (xd.clone() * xd.clone() + yd.clone() * yd.clone()).sqrt();
        let psi = (xd.clone() / yd.clone()).atan();
        (vec![y[0].clone(), xd, y[1].clone(), yd], vec![u, psi])
    }
    fn regularity(&self, y: &[Jet]) -> Jet {
        let (xd, yd) = (y[0].derivative(), y[1].derivative());
        xd.clone() * xd + yd.clone() * yd
    }
}

/// Reference inputs along a reference on the continuous branch: the sign of `u^r` flips at each
/// singular time where `u^r` has odd multiplicity, so that `psi^r` stays continuous.
#[derive(Clone, Debug)]
pub struct ReferenceInputs<'a, R: Reference> {
    pub params: X4Params,
    pub reference: &'a R,
    /// Times where `u^r` changes sign (odd-multiplicity roots of `u^r`).
    pub flips: Vec<f64>,
}

/// Reference quantities at one time.
#[derive(Clone, Copy, Debug)]
pub struct RefPoint {
    /// `(x, x', y, y')` of the reference.
    pub state: [f64; 4],
    /// `(x'', y'')`.
    pub accel: [f64; 2],
    pub u: f64,
    pub psi: f64,
    pub psi_dot: f64,
    pub psi_ddot: f64,
}

/// Relative offset used to evaluate `psi^r` next to (not at) a singular time, where
/// `atan2(0, 0)` carries no information: the branch is continuous, so its one-sided limit is
/// its value; 1e-9 T_f is far below any time scale of the reference.
const SINGULAR_OFFSET: f64 = 1e-9;

impl<'a, R: Reference> ReferenceInputs<'a, R> {
    /// The continuous branch, from the singular times found by root finding (`u^r` has
    /// multiplicity half that of `x''^2 + y''^2`).
    pub fn new(params: X4Params, reference: &'a R, singular: &[Root]) -> Self {
        let flips = singular
            .iter()
            .filter(|r| (r.multiplicity / 2) % 2 == 1 && r.t > 0.0 && r.t < reference.t_final())
            .map(|r| r.t)
            .collect();
        ReferenceInputs {
            params,
            reference,
            flips,
        }
    }

    fn sign_at(&self, t: f64) -> f64 {
        if self.flips.iter().filter(|f| **f < t).count() % 2 == 0 {
            1.0
        } else {
            -1.0
        }
    }

    /// Reference state, inputs and yaw derivatives at `t`.
    pub fn at(&self, t: f64) -> RefPoint {
        let d = derivatives(self.reference, t, 2);
        let (ax, ay) = (d[0][2], d[1][2]);
        let s = self.sign_at(t);
        let mut tp = t;
        let scale = self.reference.t_final();
        if self
            .flips
            .iter()
            .any(|f| (f - t).abs() <= SINGULAR_OFFSET * scale)
        {
            tp = t - 2.0 * SINGULAR_OFFSET * scale;
        }
        // psi^r and its two derivatives from the jet of atan2(s x'', s y'') (order 2 in t).
        let y = jets(self.reference, tp, 4);
        let jx = Jet::cst(s) * y[0].derivative().derivative();
        let jy = Jet::cst(s) * y[1].derivative().derivative();
        let psi = jx.atan2(&jy);
        RefPoint {
            state: [d[0][0], d[0][1], d[1][0], d[1][1]],
            accel: [ax, ay],
            u: s * self.params.mass_kg * (ax * ax + ay * ay).sqrt(),
            psi: psi.value(),
            psi_dot: psi.deriv(1),
            psi_ddot: psi.deriv(2),
        }
    }
}

/// The hand-written laws that the generic tracking path (`crate::flat::model`) does not cover:
/// the AD-Jacobian law inside the Remark's yaw loop, and the exact flat inverse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// Model-derived `u^r`, `psi^r`, and `(Du, Dpsi) = m J^+ nu` with `J` the AD Jacobian of (15)
    /// in `(u, psi)` and `J^+` its damped inverse (exact inverse for `delta = 0`).
    Corrected,
    /// Exact inversion through the model's flat map (beyond the paper): with the desired
    /// acceleration `a_d = (x^r'', y^r'') + nu`, take `(u, psi)` with
    /// `u (sin psi, cos psi) = m a_d` on the branch whose `psi` is within `pi/2` of `psi^r`. The
    /// error dynamics are then exactly `Delta'' = nu` (no linearization); `psi` jumps where
    /// `a_d` passes through zero off the thrust axis.
    FlatInverse,
}

impl Law {
    pub fn name(self) -> &'static str {
        match self {
            Law::Corrected => "corrected (model Jacobian + flat map)",
            Law::FlatInverse => "exact flat inverse",
        }
    }
}

/// A tracking controller for (15) along a reference.
#[derive(Clone, Debug)]
pub struct Tracker<'a, R: Reference> {
    pub inputs: ReferenceInputs<'a, R>,
    pub law: Law,
    pub gains: Gains,
    /// Regularization `delta` of the inverse (in N, the unit of the singular value `|u^r|`).
    pub delta: f64,
}

impl<'a, R: Reference> Tracker<'a, R> {
    /// The 2x2 deviation matrix `M` of the model, `m (Dx'', Dy'') = M (Du, Dpsi)`, by AD.
    pub fn model_deviation_matrix(&self, r: &RefPoint) -> DMatrix<f64> {
        let p = self.inputs.params;
        let j = input_jacobian(&super::Translational(p), &r.state, &[r.u, r.psi]);
        DMatrix::from_fn(2, 2, |i, k| p.mass_kg * j[(2 * i + 1, k)])
    }

    /// The control `(u, psi)` at time `t` and state `(x, x', y, y')`, generic over the scalar so
    /// the closed loop can be linearized by AD.
    pub fn control<S: Scalar>(&self, t: f64, s: &[S]) -> (S, S) {
        let r = self.inputs.at(t);
        let g = &self.gains;
        let e: Vec<S> = (0..4).map(|i| s[i].clone() - S::cst(r.state[i])).collect();
        let nx = S::cst(-g.k1x) * e[1].clone() - S::cst(g.k2x) * e[0].clone();
        let ny = S::cst(-g.k1y) * e[3].clone() - S::cst(g.k2y) * e[2].clone();
        if self.law == Law::FlatInverse {
            let m = S::cst(self.inputs.params.mass_kg);
            let (ax, ay) = (S::cst(r.accel[0]) + nx, S::cst(r.accel[1]) + ny);
            let mut psi = ax.atan2(&ay);
            if wrap_angle(psi.value() - r.psi).abs() > 0.5 * std::f64::consts::PI {
                psi = (-ax.clone()).atan2(&(-ay.clone()));
            }
            let u = m * (ax * psi.sin() + ay * psi.cos());
            return (u, psi);
        }
        let m = self.model_deviation_matrix(&r);
        let k = damped_inverse(&m, self.delta)
            .unwrap_or_else(|| DMatrix::from_element(2, 2, f64::NAN))
            * self.inputs.params.mass_kg;
        let du = S::cst(k[(0, 0)]) * nx.clone() + S::cst(k[(0, 1)]) * ny.clone();
        let dpsi = S::cst(k[(1, 0)]) * nx + S::cst(k[(1, 1)]) * ny;
        (S::cst(r.u) + du, S::cst(r.psi) + dpsi)
    }

    /// Closed-loop right-hand side of (15).
    pub fn rhs<S: Scalar>(&self, t: f64, s: &[S]) -> Vec<S> {
        let (u, psi) = self.control(t, s);
        translational(&self.inputs.params, s, &[u, psi])
    }

    /// `(Jacobian of the error dynamics at zero error, defect)` at time `t`: the error
    /// `e = s - s^r` obeys `e' = F(t, e)`; `A = dF/de (t, 0)` by AD and `defect = |F(t, 0)|`
    /// (zero iff the reference is a solution of the closed loop).
    pub fn error_linearization(&self, t: f64) -> (DMatrix<f64>, f64) {
        let r = self.inputs.at(t);
        let sr = r.state;
        let a = jacobian_of(
            |e| {
                let s: Vec<_> = (0..4).map(|i| e[i] + sr[i]).collect();
                self.rhs(t, &s)
            },
            &[0.0; 4],
        );
        let f0 = self.rhs(t, &sr);
        let sr_dot = [sr[1], r.accel[0], sr[3], r.accel[1]];
        let defect = (0..4)
            .map(|i| (f0[i] - sr_dot[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        (a, defect)
    }
}

/// Gains of the yaw-torque loop of the Remark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct YawGains {
    pub k1: f64,
    pub k2: f64,
}

/// One simulated run.
#[derive(Clone, Debug)]
pub struct Run {
    pub label: String,
    pub times: Vec<f64>,
    /// `(x, x', y, y')` at each time.
    pub states: Vec<[f64; 4]>,
    /// Applied yaw `psi` (input of (15), or state of (2)) and reference `psi^r`, unwrapped.
    pub psi: Vec<f64>,
    pub psi_ref: Vec<f64>,
    /// Position error `|(x - x^r, y - y^r)|`.
    pub error: Vec<f64>,
    /// Largest `|psi - psi^r|` (wrapped), rad.
    pub max_dpsi: f64,
    /// Time at which the position error first exceeded [`ESCAPE_ERROR_M`] (the run is then
    /// stopped there), if it did.
    pub escaped_at: Option<f64>,
}

/// Position error (m) beyond which a run counts as having left the reference and is stopped:
/// 1 m is half the distance p_d = 2 m that the paper's manoeuvre covers, far outside any local
/// analysis.
pub const ESCAPE_ERROR_M: f64 = 1.0;

impl Run {
    /// Largest yaw rate `|psi(t_k+1) - psi(t_k)| / (t_k+1 - t_k)` between reported times
    /// (rad/s): what a real yaw loop would have to deliver.
    pub fn max_yaw_rate(&self) -> f64 {
        self.psi
            .windows(2)
            .zip(self.times.windows(2))
            .map(|(p, t)| (p[1] - p[0]).abs() / (t[1] - t[0]))
            .fold(0.0, f64::max)
    }
}

impl Run {
    pub fn max_error(&self) -> f64 {
        self.error.iter().fold(0.0, |m, e| m.max(*e))
    }
    pub fn final_error(&self) -> f64 {
        self.error.last().copied().unwrap_or(f64::NAN)
    }
}

fn position_error<R: Reference>(tr: &Tracker<'_, R>, t: f64, s: &[f64]) -> f64 {
    let r = tr.inputs.at(t);
    ((s[0] - r.state[0]).powi(2) + (s[2] - r.state[2]).powi(2)).sqrt()
}

/// A [`Run`] from simulated states at `times` (possibly cut short by an escape): positions,
/// tracking error, yaw `psi_of(t, state)` against `psi^r`, and the escape time.
fn collect_run<R: Reference>(
    tr: &Tracker<'_, R>,
    label: &str,
    times: &[f64],
    xs: &[Vec<f64>],
    psi_of: impl Fn(f64, &[f64]) -> f64,
) -> Run {
    let mut run = Run {
        label: label.into(),
        times: times.to_vec(),
        states: Vec::new(),
        psi: Vec::new(),
        psi_ref: Vec::new(),
        error: Vec::new(),
        max_dpsi: 0.0,
        escaped_at: None,
    };
    let (mut psi, mut psir) = (Vec::new(), Vec::new());
    for (t, s) in times.iter().zip(xs) {
        let r = tr.inputs.at(*t);
        let p = psi_of(*t, s);
        run.states.push([s[0], s[1], s[2], s[3]]);
        run.error.push(position_error(tr, *t, s));
        run.max_dpsi = run.max_dpsi.max(wrap_angle(p - r.psi).abs());
        psi.push(p);
        psir.push(r.psi);
    }
    run.psi = unwrap(&psi);
    run.psi_ref = unwrap(&psir);
    run.times.truncate(run.states.len());
    if run.error.last().is_some_and(|e| *e > ESCAPE_ERROR_M) {
        run.escaped_at = run.times.last().copied();
    }
    run
}

/// Unwrap a sequence of angles (remove 2 pi jumps).
pub fn unwrap(a: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len());
    for (i, v) in a.iter().enumerate() {
        if i == 0 {
            out.push(*v);
        } else {
            let prev: f64 = out[i - 1];
            out.push(prev + wrap_angle(v - prev));
        }
    }
    out
}

/// Simulate the tracker on (15) from `s^r(0) + e0` over `[0, T_f]`, reporting at `n_out + 1`
/// times; integration steps are at most `h_max` seconds.
///
/// # Errors
/// [`FlatError::Simulation`] when the state leaves the finite numbers.
pub fn simulate_tracker<R: Reference>(
    tr: &Tracker<'_, R>,
    e0: [f64; 4],
    n_out: usize,
    h_max: f64,
    label: &str,
) -> Result<Run, FlatError> {
    let tf = tr.inputs.reference.t_final();
    let times: Vec<f64> = (0..=n_out).map(|i| tf * i as f64 / n_out as f64).collect();
    let r0 = tr.inputs.at(0.0);
    let x0: Vec<f64> = (0..4).map(|i| r0.state[i] + e0[i]).collect();
    let rhs = |t: f64, s: &[f64]| tr.rhs(t, s);
    let stop = |t: f64, s: &[f64]| position_error(tr, t, s) > ESCAPE_ERROR_M;
    let xs = simulate::<4>(&rhs, &x0, &times, h_max, &stop)?;
    Ok(collect_run(tr, label, &times, &xs, |t, s| {
        tr.control(t, s).1
    }))
}

/// The Remark's yaw-torque loop on model (2) (yaw as a state, `psi'' = tau_psi`): thrust
/// `u = u^r + Du` with `Du` from the corrected law, and
/// `tau = tau^r - k1 (psi' - psi^r') - k2 (psi - psi^r)` with `tau^r = tau_ref(reference point)`
/// (the caller derives it from the model). The lift `v = m g` holds the altitude. Same
/// reporting as [`simulate_tracker`].
///
/// # Errors
/// As [`simulate_tracker`].
pub fn simulate_yaw_loop<R: Reference>(
    tr: &Tracker<'_, R>,
    yaw: YawGains,
    tau_ref: &(dyn Fn(&RefPoint) -> f64 + Sync),
    e0: [f64; 4],
    n_out: usize,
    h_max: f64,
    label: &str,
) -> Result<Run, FlatError> {
    let p = tr.inputs.params;
    let tf = tr.inputs.reference.t_final();
    let times: Vec<f64> = (0..=n_out).map(|i| tf * i as f64 / n_out as f64).collect();
    let r0 = tr.inputs.at(0.0);
    let mut x0: Vec<f64> = (0..4).map(|i| r0.state[i] + e0[i]).collect();
    x0.extend([r0.psi, r0.psi_dot]);
    let rhs = |t: f64, s: &[f64]| {
        let r = tr.inputs.at(t);
        let (u, _) = tr.control(t, &s[..4]);
        let tau = tau_ref(&r) - yaw.k1 * (s[5] - r.psi_dot) - yaw.k2 * wrap_angle(s[4] - r.psi);
        let full = [s[0], s[1], s[2], s[3], 0.0, 0.0, s[4], s[5]];
        let f = planar(&p, &full, &[u, p.mass_kg * p.gravity, tau]);
        vec![f[0], f[1], f[2], f[3], f[6], f[7]]
    };
    let stop = |t: f64, s: &[f64]| position_error(tr, t, s) > ESCAPE_ERROR_M;
    let xs = simulate::<6>(&rhs, &x0, &times, h_max, &stop)?;
    Ok(collect_run(tr, label, &times, &xs, |_, s| s[4]))
}

/// A point-to-point reference from `(0, 0)` to `(p_d, p_d)` in `T_f`, at rest at both ends,
/// that leaves the straight line: the quintic rest-to-rest profile along the diagonal plus a
/// lateral bump `h 16 tau^2 (1 - tau)^2` along `(1, -1)/sqrt 2`. On a straight line the
/// acceleration must reverse (Rolle on `x'`), so `u^r` must vanish; the bump keeps the
/// acceleration vector away from zero when its zeros (tau = 1/2 -+ sqrt 3/6) avoid those of
/// the diagonal one (tau = 0, 1/2, 1).
///
/// # Errors
/// [`FlatError::BadReference`] for a non-positive `t_final`.
pub fn lateral_bump_reference(
    p_d: f64,
    t_final_s: f64,
    h: f64,
) -> Result<PolynomialReference, FlatError> {
    let z = vec![0.0, 0.0, 0.0];
    let line = PolynomialReference::hermite(
        t_final_s,
        &[z.clone(), z.clone()],
        &[vec![p_d, 0.0, 0.0], vec![p_d, 0.0, 0.0]],
    )?;
    let c = std::f64::consts::FRAC_1_SQRT_2 * 16.0;
    let bump = PolynomialReference {
        coeffs: vec![
            vec![0.0, 0.0, c, -2.0 * c, c],
            vec![0.0, 0.0, -c, 2.0 * c, -c],
        ],
        t_final_s,
    };
    line.plus(&bump, h)
}

/// Options for the singular-time search of the flyer's references.
pub fn root_options() -> RootOptions {
    RootOptions::default()
}
