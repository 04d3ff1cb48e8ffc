//! The flyer's translational model (15) by hand, as second methods for the generic flat path
//! (`crate::flat::model`, `crate::flat::exact`), which runs every law of Sections 5-6: the
//! hand-derived flat map and reference inputs (checked against the generic inversion's
//! singular times and torque) and a curved reference with the same endpoints as (17).

use super::X4Params;
use crate::flat::FlatError;
use crate::flat::flatmap::FlatMap;
use crate::flat::jet::Jet;
use crate::flat::reference::{PolynomialReference, Reference, derivatives, jets};
use crate::flat::roots::{Root, RootOptions};
use crate::scalar::Scalar;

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
