//! The flyer's Sections 5-6 through the generic flat path ([`crate::flat::model`]): model (15)
//! as a [`System`] with the flat outputs `(x, y)`, and the printed data of [`super::printed`]
//! parsed into the specs that a model file's `[flat]`, `[reference]` and `[tracking]` sections
//! give. The corrected law is built here from computed objects only: the symbolic engine's
//! Jacobian of (15) in `(u, psi)` and its symbolic (damped) inverse.

use super::printed;
use crate::expr::Expr;
use crate::flat::compare::{damped_inverse, square_of_root, symbolic_jacobian};
use crate::flat::inversion::Prolongation;
use crate::flat::model::{ReferenceOutcome, reference_outcome, roots_along};
use crate::flat::reference::PolynomialReference;
use crate::flat::roots::Root;
use crate::model_file::flat::{
    FlatSpec, Parametrization, ReferenceSpec, TrackingSpec, jet_names, tracking_scope_names,
    used_order,
};
use crate::model_file::{parse_expression, to_source};
use crate::models::x4_flyer::tracking::root_options;
use crate::models::x4_flyer::{PLANAR_INPUTS, PLANAR_STATES, X4Params, planar, translational};
use crate::system::System;

/// A tracking spec of `law` in `scope` (the states' offsets padded with zeros to `n`).
fn tracking_spec(
    scope: &[String],
    n: usize,
    p: usize,
    law: Vec<Expr>,
    errors: &[[f64; 4]],
) -> TrackingSpec {
    TrackingSpec {
        order: used_order(&law, n + 1, p),
        text: law.iter().map(|e| to_source(e, scope)).collect(),
        law,
        exact: None,
        initial_errors: errors
            .iter()
            .map(|e| {
                let mut v = e.to_vec();
                v.resize(n, 0.0);
                v
            })
            .collect(),
    }
}

/// `<input i>_r` in a tracking scope (the reference inputs are its last `m` variables).
fn input_ref(sys: &System, scope: &[String], i: usize) -> Expr {
    Expr::var(scope.len() - sys.m() + i)
}

/// `<state i>_r` in a tracking scope.
fn state_ref(sys: &System, scope: &[String], i: usize) -> Expr {
    Expr::var(scope.len() - sys.m() - sys.n() + i)
}

/// `base_i + (J^+ nu)_i` for the two variables `vars` (indices into states then inputs) that
/// set `(x'', y'')`: `J = d(x1', y1')/d(vars)` of the model by the symbolic
/// engine, evaluated at the reference (`<state>_r`, `<input>_r` of `scope`), `J^+` its
/// symbolic damped inverse with `damping` (the inverse for 0), `nu` of (14) at `(k1, k2)`.
fn corrected_increments(
    sys: &System,
    scope: &[String],
    vars: [usize; 2],
    damping: f64,
    (k1, k2): (f64, f64),
    base: [Expr; 2],
) -> crate::Result<Vec<Expr>> {
    let (n, m) = (sys.n(), sys.m());
    let rows = [1, 3];
    let j = symbolic_jacobian(&sys.f, &rows, &vars);
    let jinv = damped_inverse(&j, damping);
    let at_ref: Vec<(usize, Expr)> = (0..n)
        .map(|i| (i, state_ref(sys, scope, i)))
        .chain((0..m).map(|i| (n + i, input_ref(sys, scope, i))))
        .collect();
    let params = [("k1", k1), ("k2", k2)];
    let nu = printed::nu_14()
        .iter()
        .map(|t| parse(t, scope, &params))
        .collect::<crate::Result<Vec<_>>>()?;
    Ok(jinv
        .iter()
        .zip(base)
        .map(|(row, b)| {
            row.iter().zip(&nu).fold(b, |acc, (g, nu_k)| {
                acc + g.substitute(&at_ref) * nu_k.clone()
            })
        })
        .collect())
}

/// Model (15) with its flat outputs and their prolongation (the model's own flat map).
pub struct Flyer {
    pub sys: System,
    pub spec: FlatSpec,
    pub pro: Prolongation,
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// Parse `src` over `names` and the parameters `params` (substituted by their values).
fn parse(src: &str, names: &[String], params: &[(&str, f64)]) -> crate::Result<Expr> {
    let mut all = names.to_vec();
    all.extend(params.iter().map(|(n, _)| n.to_string()));
    let e = parse_expression(src, &all).map_err(|e| {
        crate::Error::Internal(format!("the printed formula {src:?} does not parse: {e}"))
    })?;
    let subs: Vec<(usize, Expr)> = params
        .iter()
        .enumerate()
        .map(|(i, (_, v))| (names.len() + i, Expr::cst(*v)))
        .collect();
    Ok(e.substitute(&subs))
}

impl Flyer {
    /// Model (15) at `p`, outputs `(x, y)`, the prolongation found from the model.
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when no prolongation is found.
    pub fn new(p: &X4Params, seed: u64) -> crate::Result<Self> {
        let v = Expr::vars(0, 6);
        let sys = System::new(
            "x4-translational",
            strings(&["x", "x1", "y", "y1"]),
            strings(&["u", "psi"]),
            translational(p, &v[..4], &v[4..]),
        );
        let outputs = vec![v[0].clone(), v[2].clone()];
        let pro = Prolongation::new(&sys, &outputs, seed)
            .map_err(|e| crate::Error::Internal(format!("the flat outputs (x, y) of (15): {e}")))?;
        let spec = FlatSpec {
            names: strings(&["X", "Y"]),
            outputs,
            parametrization: None,
            output_text: strings(&["x", "y"]),
        };
        Ok(Flyer { sys, spec, pro })
    }

    /// The printed (16) with the sign `s` of its `+-`.
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when the printed data does not parse.
    pub fn parametrization_16(&self, s: f64) -> crate::Result<Parametrization> {
        let names = jet_names(&self.spec.names, "");
        let sign = [(printed::SIGN_16, s)];
        let states = printed::STATES_16
            .iter()
            .map(|t| parse(t, &names, &sign))
            .collect::<crate::Result<Vec<_>>>()?;
        let inputs = printed::INPUTS_16
            .iter()
            .map(|t| parse(t, &names, &sign))
            .collect::<crate::Result<Vec<_>>>()?;
        let all: Vec<Expr> = states.iter().chain(&inputs).cloned().collect();
        Ok(Parametrization {
            order: used_order(&all, 0, self.spec.names.len()),
            state_text: strings(&printed::STATES_16),
            input_text: printed::INPUTS_16
                .iter()
                .map(|t| t.replace(printed::SIGN_16, if s > 0.0 { "" } else { "-" }))
                .map(|t| t.replace("*sqrt", "sqrt"))
                .collect(),
            states,
            inputs,
        })
    }

    /// The zeros of the printed `u^r` of (16) along `r`, as zeros of its square: the printed
    /// `u^r = s sqrt(a)` is rewritten `s^2 a` by the symbolic engine ([`square_of_root`]), which
    /// is smooth where `u^r` is not, so each root of `u^r` appears with twice its multiplicity.
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when the printed `u^r` is not of that form or is not finite
    /// along `r`.
    pub fn printed_u_roots(&self, r: &ReferenceSpec) -> crate::Result<Vec<Root>> {
        let p16 = self.parametrization_16(1.0)?;
        let sq = p16.inputs.first().and_then(square_of_root).ok_or_else(|| {
            crate::Error::Internal(
                "the printed u^r of (16) is not a constant times a square root".into(),
            )
        })?;
        Ok(roots_along(&sq, self.spec.names.len(), r, &root_options())?)
    }

    /// The printed (17) for `(p_d, T_f)` on both outputs, horizon `[0, T_f]`.
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when the printed data does not parse.
    pub fn reference_17(&self, pd: f64, tf: f64) -> crate::Result<ReferenceSpec> {
        let e = parse(
            printed::REFERENCE_17,
            &strings(&["t"]),
            &[("pd", pd), ("Tf", tf)],
        )?;
        Ok(ReferenceSpec {
            outputs: vec![e.clone(), e],
            horizon: (0.0, tf),
            text: vec![printed::REFERENCE_17.to_string(); 2],
            time: "t".into(),
        })
    }

    /// A polynomial reference (coefficients in `tau = t / T_f`) as expressions in time.
    pub fn polynomial_reference(r: &PolynomialReference) -> ReferenceSpec {
        let tau = Expr::var(0) / Expr::cst(r.t_final_s);
        let outputs: Vec<Expr> = r
            .coeffs
            .iter()
            .map(|c| {
                c.iter().enumerate().fold(Expr::zero(), |acc, (k, ck)| {
                    acc + Expr::cst(*ck) * Expr::powi(tau.clone(), k as i32)
                })
            })
            .collect();
        let names = strings(&["t"]);
        ReferenceSpec {
            text: outputs.iter().map(|e| to_source(e, &names)).collect(),
            outputs,
            horizon: (0.0, r.t_final_s),
            time: "t".into(),
        }
    }

    /// The generic reference analysis on `grid` cells.
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when the reference cannot be inverted.
    pub fn reference(
        &self,
        r: &ReferenceSpec,
        grid: usize,
        seed: u64,
    ) -> crate::Result<ReferenceOutcome> {
        reference_outcome(&self.sys, &self.pro, r, grid, seed).map_err(|e| {
            crate::Error::Internal(format!("a reference of (15) through the generic path: {e}"))
        })
    }

    /// Variable names of a tracking law on (15).
    pub fn law_scope(&self) -> Vec<String> {
        tracking_scope_names(&self.sys.states, &self.sys.inputs, &self.spec.names, "t")
    }

    fn tracking(&self, law: Vec<Expr>, errors: &[[f64; 4]]) -> TrackingSpec {
        tracking_spec(
            &self.law_scope(),
            self.sys.n(),
            self.spec.names.len(),
            law,
            errors,
        )
    }

    /// A printed law (expression strings of [`printed::law_12_14`]) at the gains `(k1, k2)`
    /// and regularization `delta`.
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when the printed data does not parse.
    pub fn printed_law(
        &self,
        ff: printed::Feedforward,
        (k1, k2, delta): (f64, f64, f64),
        errors: &[[f64; 4]],
    ) -> crate::Result<TrackingSpec> {
        let params = [("k1", k1), ("k2", k2), ("delta", delta)];
        let scope = self.law_scope();
        let law = printed::law_12_14(ff)
            .iter()
            .map(|t| parse(t, &scope, &params))
            .collect::<crate::Result<Vec<_>>>()?;
        Ok(self.tracking(law, errors))
    }

    /// The corrected law from computed objects: the model's reference inputs `u_r`, `psi_r`
    /// plus `J^+ nu` with `J = d(x'', y'')/d(u, psi)` of (15) by the symbolic engine at the
    /// reference, `J^+` its symbolic damped inverse (the inverse for `delta = 0`; `delta` in N
    /// as for `M = m J`, so `J` is damped with `delta / m`), and `nu` of (14).
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when the printed (14) does not parse.
    pub fn corrected_law(
        &self,
        (k1, k2, delta): (f64, f64, f64),
        mass: f64,
        errors: &[[f64; 4]],
    ) -> crate::Result<TrackingSpec> {
        let n = self.sys.n();
        let scope = self.law_scope();
        let base = [0, 1].map(|i| input_ref(&self.sys, &scope, i));
        let law =
            corrected_increments(&self.sys, &scope, [n, n + 1], delta / mass, (k1, k2), base)?;
        Ok(self.tracking(law, errors))
    }
}

/// Model (1)-(2) with the flat outputs `(x, y, z)` and their prolongation: the generic inversion
/// gives the yaw `psi^r`, its rate `w^r` and the torque `tau_psi^r` that the model needs along
/// a reference of the position (the Remark's claim is judged against it).
pub struct Planar {
    pub sys: System,
    pub pro: Prolongation,
}

/// The yaw-torque loop around the model's `tau_psi^r` (the Remark's loop, with our PD gains
/// `ky1`, `ky2`; the yaw error wrapped to `(-pi, pi]` by `atan2`), in the tracking scope of
/// [`Planar`].
const YAW_LOOP: &str = "tau_psi_r - ky1*(w - w_r) - ky2*atan2(sin(psi - psi_r), cos(psi - psi_r))";
/// The lift of the yaw loop: the model's `v^r` (which holds `z^r = 0`).
const YAW_LIFT: &str = "v_r";

impl Planar {
    /// Model (1)-(2) at `p`, outputs `(x, y, z)`.
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when no prolongation is found.
    pub fn new(p: &X4Params, seed: u64) -> crate::Result<Self> {
        let v = Expr::vars(0, 11);
        let sys = System::new(
            "x4-planar",
            strings(&PLANAR_STATES),
            strings(&PLANAR_INPUTS),
            planar(p, &v[..8], &v[8..]),
        );
        let outputs = vec![v[0].clone(), v[2].clone(), v[4].clone()];
        let pro = Prolongation::new(&sys, &outputs, seed).map_err(|e| {
            crate::Error::Internal(format!("the flat outputs (x, y, z) of (1)-(2): {e}"))
        })?;
        Ok(Planar { sys, pro })
    }

    /// The planar reference `xy` (outputs x, y) at constant height `z^r = 0`.
    pub fn spec(xy: &ReferenceSpec) -> ReferenceSpec {
        let mut r = xy.clone();
        r.outputs.push(Expr::zero());
        r.text.push("0".into());
        r
    }

    /// Variable names of a tracking law on (1)-(2) (flat outputs `X, Y, Z`).
    pub fn law_scope(&self) -> Vec<String> {
        let names = strings(&["X", "Y", "Z"]);
        tracking_scope_names(&self.sys.states, &self.sys.inputs, &names, "t")
    }

    /// The Remark's yaw loop on (1)-(2): thrust `u = u_r + (J^+ nu)_u` as in
    /// [`Flyer::corrected_law`] (`J` of the `x1`, `y1` rows in `(u, psi)`, damped with
    /// `delta / mass`), lift `v = v_r`, torque [`YAW_LOOP`] at the yaw gains `(ky1, ky2)`;
    /// `errors` are `(Dx, Dx', Dy, Dy')`, the other states start on the reference.
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when the law's data does not parse.
    pub fn yaw_loop_law(
        &self,
        (k1, k2, delta): (f64, f64, f64),
        yaw: (f64, f64),
        mass: f64,
        errors: &[[f64; 4]],
    ) -> crate::Result<TrackingSpec> {
        let scope = self.law_scope();
        let (n, psi) = (self.sys.n(), 6);
        let base = [input_ref(&self.sys, &scope, 0), Expr::zero()];
        let inc = corrected_increments(&self.sys, &scope, [n, psi], delta / mass, (k1, k2), base)?;
        let params = [("ky1", yaw.0), ("ky2", yaw.1)];
        let law = vec![
            inc[0].clone(),
            parse(YAW_LIFT, &scope, &[])?,
            parse(YAW_LOOP, &scope, &params)?,
        ];
        Ok(tracking_spec(&scope, n, 3, law, errors))
    }

    /// The generic reference analysis of the planar reference `xy` (outputs x, y) at constant
    /// height `z^r = 0`, on `grid` cells.
    ///
    /// # Errors
    /// [`crate::Error::Internal`] when the reference cannot be inverted.
    pub fn reference(
        &self,
        xy: &ReferenceSpec,
        grid: usize,
        seed: u64,
    ) -> crate::Result<ReferenceOutcome> {
        reference_outcome(&self.sys, &self.pro, &Planar::spec(xy), grid, seed).map_err(|e| {
            crate::Error::Internal(format!(
                "a reference of (1)-(2) through the generic path: {e}"
            ))
        })
    }
}
