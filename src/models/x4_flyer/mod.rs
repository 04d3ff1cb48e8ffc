//! The X4-bidirectional flyer of Mlayeh, Beji and Abichou, "Yaw-based Control of a
//! X4-bidirectional Flyer Planar Motion": the one place where its equations are written down.
//!
//! Everything here is the *model* (what the paper's equations of motion say). What the paper
//! *prints* as consequences of the model (its brackets, (6), (8), (9), (11), (12), (16)...) is
//! transcribed beside the checks that compare it with what the toolkit derives, never here.

use crate::scalar::Scalar;

pub mod tracking;

/// Physical constants of the flyer.
#[derive(Clone, Copy, Debug)]
pub struct X4Params {
    /// Total mass `m` (Sec. 6: 2 kg).
    pub mass_kg: f64,
    /// Gravity `g` in m/s^2.
    pub gravity: f64,
}

impl Default for X4Params {
    fn default() -> Self {
        X4Params {
            mass_kg: 2.0,
            gravity: 9.81,
        }
    }
}

/// State names of system (2): `(x, x1, y, y1, z, z1, psi, w)`.
pub const PLANAR_STATES: [&str; 8] = ["x", "x1", "y", "y1", "z", "z1", "psi", "w"];
/// Input names of system (2): `(u, v, tau_psi)`.
pub const PLANAR_INPUTS: [&str; 3] = ["u", "v", "tau_psi"];

/// Eqs. (1)-(2): `m x'' = u sin psi`, `m y'' = u cos psi`, `m z'' = m g - v`, `psi'' = tau_psi`,
/// in first-order form with state `(x, x1, y, y1, z, z1, psi, w)` and input `(u, v, tau_psi)`.
pub fn planar<S: Scalar>(p: &X4Params, x: &[S], u: &[S]) -> Vec<S> {
    let m = S::cst(p.mass_kg);
    let (psi, w) = (x[6].clone(), x[7].clone());
    let (thrust, lift, torque) = (u[0].clone(), u[1].clone(), u[2].clone());
    vec![
        x[1].clone(),
        thrust.clone() * psi.sin() / m.clone(),
        x[3].clone(),
        thrust * psi.cos() / m.clone(),
        x[5].clone(),
        S::cst(p.gravity) - lift / m,
        w,
        torque,
    ]
}

/// State names of the augmented system (3): `X = (x, x1, y, y1, alpha, beta)`.
pub const AUGMENTED_STATES: [&str; 6] = ["x", "x1", "y", "y1", "alpha", "beta"];
/// Input names of the augmented system (3): `U = (u, psi)`.
pub const AUGMENTED_INPUTS: [&str; 2] = ["u", "psi"];

/// Eq. (3): the planar part of (2) with an integrator on each input,
/// `alpha' = u`, `beta' = psi`, and `x1' = alpha sin(beta) / m`, `y1' = alpha cos(beta) / m`.
pub fn augmented<S: Scalar>(p: &X4Params, x: &[S], u: &[S]) -> Vec<S> {
    let m = S::cst(p.mass_kg);
    let (alpha, beta) = (x[4].clone(), x[5].clone());
    vec![
        x[1].clone(),
        alpha.clone() * beta.sin() / m.clone(),
        x[3].clone(),
        alpha * beta.cos() / m,
        u[0].clone(),
        u[1].clone(),
    ]
}

/// Eq. (15): the planar translational part driven directly by `(u, psi)`, state
/// `(x, x1, y, y1)`: `m x'' = u sin psi`, `m y'' = u cos psi`.
pub fn translational<S: Scalar>(p: &X4Params, x: &[S], u: &[S]) -> Vec<S> {
    let m = S::cst(p.mass_kg);
    vec![
        x[1].clone(),
        u[0].clone() * u[1].sin() / m.clone(),
        x[3].clone(),
        u[0].clone() * u[1].cos() / m,
    ]
}

/// System (3) as a [`Dynamics`](crate::system::Dynamics): state `(x, x1, y, y1, alpha, beta)`, input `(u, psi)`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Augmented(pub X4Params);

impl crate::system::Dynamics for Augmented {
    fn n_states(&self) -> usize {
        6
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        augmented(&self.0, x, u)
    }
}

/// System (2) as a [`Dynamics`](crate::system::Dynamics): state `(x, x1, y, y1, z, z1, psi, w)`, input `(u, v, tau_psi)`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Planar(pub X4Params);

impl crate::system::Dynamics for Planar {
    fn n_states(&self) -> usize {
        8
    }
    fn n_inputs(&self) -> usize {
        3
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        planar(&self.0, x, u)
    }
}

/// System (15) as a [`Dynamics`](crate::system::Dynamics): state `(x, x1, y, y1)`, input `(u, psi)`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Translational(pub X4Params);

impl crate::system::Dynamics for Translational {
    fn n_states(&self) -> usize {
        4
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        translational(&self.0, x, u)
    }
}
pub mod tv_law;
