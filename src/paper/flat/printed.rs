//! What Sections 5-6 print, as data: the parametrization (16), the reference (17) with its
//! boundary conditions, and the tracking law (12) + (14) + (16), written as expression strings
//! in the model-file language (the language of `models/x4-flat.toml`) and parsed by the crate's
//! parser ([`crate::model_file::parse_expression`]). Hypotheses to check, never oracles.
//!
//! Jet names: `X`, `Y` are the flat outputs `(x, y)` and `X_d1`, `Y_d1`, ... their derivatives;
//! in a law, `X_r`, `X_r_d1`, ... are the reference outputs and `u_r`, `psi_r` the reference
//! inputs of the model's inversion ([`crate::model_file::flat::tracking_scope_names`]).

/// (16) for the states: `(x, x', y, y') = (X, X', Y, Y')`.
pub const STATES_16: [&str; 4] = ["X", "X_d1", "Y", "Y_d1"];
/// (16) for the inputs: `u^r = s sqrt(X'^2 + Y'^2)` with the printed `+-` as `s`, and
/// `psi^r = arctan(X' / Y')`.
pub const INPUTS_16: [&str; 2] = ["s*sqrt(X_d1^2 + Y_d1^2)", "atan(X_d1/Y_d1)"];
/// The name of the printed `+-` in [`INPUTS_16`].
pub const SIGN_16: &str = "s";

/// (17) for both outputs, in time `t` with the parameters `pd` (p_d) and `Tf` (T_f).
pub const REFERENCE_17: &str = "pd*t^2/(t^2 + (Tf - t)^2)";
/// The boundary conditions printed under (17): `(order, value at 0, value at T_f)`, the value
/// a multiple of `p_d`.
pub const BOUNDARY_17: [(usize, f64, f64); 3] = [(0, 0.0, 1.0), (1, 0.0, 0.0), (2, 0.0, 0.0)];

/// (16) along the reference, as the law uses it: `u^r`.
const LAW_U_16: &str = "sqrt(X_r_d1^2 + Y_r_d1^2)";
/// (16) along the reference: `psi^r = arctan(X_r' / Y_r')`, extended where `X_r' = Y_r' = 0`
/// (at rest, both ends of (17)) by its limit `arctan(X_r'' / Y_r'')` (l'Hopital), the one
/// value that makes it continuous there.
const LAW_PSI_16: &str = "if(X_r_d1^2 + Y_r_d1^2 > 0, atan(X_r_d1/Y_r_d1), atan(X_r_d2/Y_r_d2))";
/// (14): `nu = -k1 Delta' - k2 Delta` on each axis.
const NU_X: &str = "(-k1*(x1 - X_r_d1) - k2*(x - X_r))";
const NU_Y: &str = "(-k1*(y1 - Y_r_d1) - k2*(y - Y_r))";
/// (12): `Delta u = cos(psi^r) nu_x + sin(psi^r) nu_y`,
/// `Delta psi = (-sin(psi^r) nu_x + cos(psi^r) nu_y) / u^r`, with `1/u^r` written `{RECIP}`.
const LAW_12: [&str; 2] = [
    "{U} + cos({P})*{NUX} + sin({P})*{NUY}",
    "{P} + (-sin({P})*{NUX} + cos({P})*{NUY})*{RECIP}",
];
/// `1/u^r` regularized as `u^r / ((u^r)^2 + delta^2)` (the printed `1/u^r` for `delta = 0`).
const RECIP: &str = "({U})/(({U})^2 + delta^2)";

/// The feed-forward of a law: the printed (16) or the model's reference inputs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Feedforward {
    /// `u^r`, `psi^r` of (16), as printed.
    Printed16,
    /// `u_r`, `psi_r` of the model's inversion (isolates what (12) does).
    Model,
}

/// The law (12) + (14) with the feed-forward `ff`, as two expression strings in the tracking
/// scope and the parameters `k1`, `k2`, `delta`.
pub fn law_12_14(ff: Feedforward) -> [String; 2] {
    let (u, p) = match ff {
        Feedforward::Printed16 => (LAW_U_16, LAW_PSI_16),
        Feedforward::Model => ("u_r", "psi_r"),
    };
    let recip = RECIP.replace("{U}", u);
    LAW_12.map(|l| {
        l.replace("{RECIP}", &recip)
            .replace("{U}", u)
            .replace("{P}", p)
            .replace("{NUX}", NU_X)
            .replace("{NUY}", NU_Y)
    })
}

/// (14) as the two strings `nu_x`, `nu_y` (for laws built from computed gains).
pub fn nu_14() -> [&'static str; 2] {
    [NU_X, NU_Y]
}

/// The matrix of (11): `m (Dx'', Dy'') = M (Du, Dpsi)`,
/// `M = [[cos psi, -u sin psi], [sin psi, u cos psi]]`.
pub fn jacobian_11(u: f64, psi: f64) -> [[f64; 2]; 2] {
    [[psi.cos(), -u * psi.sin()], [psi.sin(), u * psi.cos()]]
}

/// The matrix of (12): `(Du, Dpsi) = L (nu_x, nu_y)`,
/// `L = (1/u) [[u cos psi, u sin psi], [-sin psi, cos psi]]`, with `1/u` as `recip_u`.
pub fn law_12(recip_u: f64, psi: f64) -> [[f64; 2]; 2] {
    [
        [psi.cos(), psi.sin()],
        [-psi.sin() * recip_u, psi.cos() * recip_u],
    ]
}

/// Remark: `tau_psi^r = psi^r'` (first derivative).
pub fn yaw_torque_reference(psi_r_dot: f64, _psi_r_ddot: f64) -> f64 {
    psi_r_dot
}

/// The yaw row of (10), `psi' = tau_psi` (first order), as the right-hand side of `psi'`.
pub fn yaw_equation_10<S: crate::scalar::Scalar>(tau: S) -> S {
    tau
}
