//! Shared vocabulary: a system `x' = f(x, u)` and its control-affine structure.

use crate::scalar::Scalar;

/// A system `x' = f(x, u)` that can be evaluated over any [`Scalar`]: `f64` for numbers,
/// num-dual duals for derivatives (Jacobians by forward AD), [`crate::expr::Expr`] for formulas.
pub trait Dynamics: Sync {
    fn n_states(&self) -> usize;
    fn n_inputs(&self) -> usize;
    /// `f(x, u)`; `x.len() == n_states()`, `u.len() == n_inputs()`.
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S>;
}

use crate::expr::{Expr, Tape};

/// A system `x' = f(x, u)` given by expressions in the states `Var(0..n)` and inputs
/// `Var(n..n+m)`: the form every model (Rust or model file) is brought into.
#[derive(Clone, Debug)]
pub struct System {
    pub name: String,
    pub description: String,
    pub states: Vec<String>,
    pub inputs: Vec<String>,
    pub f: Vec<Expr>,
    pub x_eq: Vec<f64>,
    pub u_eq: Vec<f64>,
    pub sample_low: Vec<f64>,
    pub sample_high: Vec<f64>,
    tape: Tape,
}

/// The dynamics are not affine in an input.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "the dynamics are not affine in the input `{input}` (d^2 f / d {input}^2 or a cross term is not zero, e.g. component {component})"
)]
pub struct NotAffine {
    pub input: String,
    pub component: usize,
}

/// `f(x, u) = drift(x) + sum_i (u_i - u_e,i) fields[i](x)`: the drift is taken about the
/// equilibrium input, `drift = f0 + sum_i u_e,i f_i`, so that brackets are about the right field.
#[derive(Clone, Debug)]
pub struct ControlAffine {
    /// Expressions in the states only.
    pub drift: Vec<Expr>,
    /// `f_1 .. f_m`, expressions in the states only.
    pub fields: Vec<Vec<Expr>>,
}

impl ControlAffine {
    /// The generators `f0, f1, ..., fm` in bracket order (0 = drift).
    pub fn generators(&self) -> Vec<Vec<Expr>> {
        std::iter::once(self.drift.clone())
            .chain(self.fields.iter().cloned())
            .collect()
    }
}

/// Points where affinity is checked numerically, besides the symbolic test.
const AFFINE_CHECK_POINTS: usize = 16;
/// Relative size below which a second derivative in the inputs counts as zero: the values are
/// evaluated second derivatives of compiled expressions, exact up to a few ulps of the terms.
const AFFINE_REL_TOL: f64 = 1e-10;

impl System {
    /// A system from its expressions. The default equilibrium is the origin and the default
    /// sampling box is `[-1, 1]` per state (as in `spec/model-format.md`).
    pub fn new(
        name: impl Into<String>,
        states: Vec<String>,
        inputs: Vec<String>,
        f: Vec<Expr>,
    ) -> System {
        let n = states.len();
        let m = inputs.len();
        let tape = Tape::compile(&f);
        System {
            name: name.into(),
            description: String::new(),
            states,
            inputs,
            f,
            x_eq: vec![0.0; n],
            u_eq: vec![0.0; m],
            sample_low: vec![-1.0; n],
            sample_high: vec![1.0; n],
            tape,
        }
    }

    /// A system from a generic Rust model function (evaluated over expressions once).
    pub fn from_dynamics<D: Dynamics>(
        name: impl Into<String>,
        states: &[&str],
        inputs: &[&str],
        d: &D,
    ) -> System {
        let n = d.n_states();
        let m = d.n_inputs();
        assert_eq!(states.len(), n, "state names");
        assert_eq!(inputs.len(), m, "input names");
        let x = Expr::vars(0, n);
        let u = Expr::vars(n, m);
        let f = d.eval(&x, &u);
        System::new(
            name,
            states.iter().map(|s| s.to_string()).collect(),
            inputs.iter().map(|s| s.to_string()).collect(),
            f,
        )
    }

    pub fn n(&self) -> usize {
        self.states.len()
    }
    pub fn m(&self) -> usize {
        self.inputs.len()
    }

    /// The compiled dynamics (inputs `x ++ u`).
    pub fn tape(&self) -> &Tape {
        &self.tape
    }

    /// `|f(x_e, u_e)|_inf` and the residual vector.
    pub fn equilibrium_residual(&self) -> Vec<f64> {
        self.eval(&self.x_eq, &self.u_eq)
    }

    /// Split `f` into drift and input fields, checking affinity symbolically and at sampled
    /// points of the sampling box (inputs drawn in `[-1, 1]` around `u_e`).
    pub fn control_affine(&self) -> Result<ControlAffine, NotAffine> {
        let (n, m) = (self.n(), self.m());
        // f_i = df/du_i; affinity: every d f_i / d u_j == 0
        let fields: Vec<Vec<Expr>> = (0..m)
            .map(|j| self.f.iter().map(|fk| fk.diff(n + j)).collect())
            .collect();
        let mut rng = crate::rng::Rng::new(0x5eed_aff1, 0);
        for (j, fj) in fields.iter().enumerate() {
            for (k, e) in fj.iter().enumerate() {
                if (0..m).any(|l| e.depends_on(n + l)) {
                    // symbolic dependence may still cancel (e.g. sin^2 + cos^2): check numerically
                    let tape = Tape::compile(&(0..m).map(|l| e.diff(n + l)).collect::<Vec<_>>());
                    let scale_tape = Tape::compile(std::slice::from_ref(&self.f[k]));
                    for _ in 0..AFFINE_CHECK_POINTS {
                        let mut v: Vec<f64> = (0..n)
                            .map(|i| rng.range(self.sample_low[i], self.sample_high[i]))
                            .collect();
                        v.extend((0..m).map(|l| self.u_eq[l] + rng.range(-1.0, 1.0)));
                        let d2 = tape.eval(&v);
                        let scale = 1.0 + scale_tape.eval(&v)[0].abs() + e.eval(&v).abs();
                        if d2
                            .iter()
                            .any(|d| d.is_nan() || d.abs() > AFFINE_REL_TOL * scale)
                        {
                            return Err(NotAffine {
                                input: self.inputs[j].clone(),
                                component: k,
                            });
                        }
                    }
                }
            }
        }
        // remove the input variables: fields at u = u_e (they do not depend on u), drift = f(x, u_e)
        let at_ue: Vec<(usize, Expr)> = (0..m).map(|j| (n + j, Expr::cst(self.u_eq[j]))).collect();
        let drift = self.f.iter().map(|e| e.substitute(&at_ue)).collect();
        let fields = fields
            .into_iter()
            .map(|fj| fj.into_iter().map(|e| e.substitute(&at_ue)).collect())
            .collect();
        Ok(ControlAffine { drift, fields })
    }
}

impl Dynamics for System {
    fn n_states(&self) -> usize {
        self.n()
    }
    fn n_inputs(&self) -> usize {
        self.m()
    }
    fn eval<S: Scalar>(&self, x: &[S], u: &[S]) -> Vec<S> {
        let vars: Vec<S> = x.iter().chain(u).cloned().collect();
        self.tape.eval(&vars)
    }
}
