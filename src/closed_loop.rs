//! Closed loops `x' = F(x, t; p)`: one type for every time-varying (or time-invariant) loop.
//!
//! A [`ClosedLoop`] holds the field as symbolic expressions in the layout
//! `Var(0..n)` = states, `Var(n)` = time, `Var(n + 1 + k)` = parameter `k`, compiled once to a
//! [`Tape`] (and its state Jacobian to a second tape), so that it evaluates over any
//! [`Scalar`] (numbers, duals, expressions) and fast over `f64`. It is built from a model
//! file with the format-version-2 sections ([`ClosedLoop::from_model`]: the dynamics with the
//! feedback law substituted and the definitions inlined, `der(...)` derived symbolically), or
//! from expressions written in Rust ([`ClosedLoop::new`]).
//!
//! The parameters stay variables: the nominal values are those of the file, and the analyses
//! of [`crate::analyses::periodic`] sweep `small` and the gains by passing other values.
//! Integration needs a compile-time dimension (the integrators of [`crate::sim`] work on
//! `SVector<f64, N>`); [`with_dim!`](crate::with_dim) dispatches a runtime `n` up to
//! [`MAX_STATES`].

use nalgebra::{DMatrix, SVector};

use crate::expr::{Expr, Tape};
use crate::model_file::{GainRange, ModelFile};
use crate::scalar::Scalar;

/// Most states of a closed loop that the integrating analyses handle (one instance of the
/// integrators per dimension is compiled).
pub const MAX_STATES: usize = 8;

/// `x' = F(x, t; p)` (see the module docs).
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    pub name: String,
    pub states: Vec<String>,
    /// The name of time (`t` when the loop comes from Rust or a file without `time`).
    pub time: String,
    pub params: Vec<String>,
    /// The nominal parameter values.
    pub nominal: Vec<f64>,
    /// `F_i` in the layout of the module docs.
    pub field: Vec<Expr>,
    /// The equilibrium `x_e` to analyse.
    pub x_eq: Vec<f64>,
    /// The period, an expression in the parameters (same layout), if periodic.
    pub period: Option<Expr>,
    /// Index of the `small` parameter (fast time `t / small`).
    pub small: Option<usize>,
    /// Interval of `small` for the threshold sweep.
    pub range: Option<(f64, f64)>,
    /// Given dilation weights.
    pub weights: Option<Vec<f64>>,
    /// Initial states for the simulations in the report.
    pub initial: Vec<Vec<f64>>,
    /// Gain boxes (`[gains]`).
    pub gains: Vec<GainRange>,
    tape: Tape,
    /// `dF_i/dx_j`, row-major.
    jacobian: Vec<Expr>,
    jac_tape: Tape,
}

impl ClosedLoop {
    /// A loop from its field (layout of the module docs), equilibrium and parameters.
    pub fn new(
        name: impl Into<String>,
        states: Vec<String>,
        params: Vec<String>,
        nominal: Vec<f64>,
        field: Vec<Expr>,
        x_eq: Vec<f64>,
    ) -> ClosedLoop {
        let n = states.len();
        let mut memo = vec![std::collections::HashMap::new(); n];
        let jacobian: Vec<Expr> = field
            .iter()
            .flat_map(|fi| {
                (0..n)
                    .map(|j| fi.diff_memo(j, &mut memo[j]))
                    .collect::<Vec<_>>()
            })
            .collect();
        ClosedLoop {
            name: name.into(),
            states,
            time: "t".into(),
            params,
            nominal,
            tape: Tape::compile(&field),
            jac_tape: Tape::compile(&jacobian),
            field,
            jacobian,
            x_eq,
            period: None,
            small: None,
            range: None,
            weights: None,
            initial: Vec::new(),
            gains: Vec::new(),
        }
    }

    /// The closed loop of a model file with format-version-2 sections (`None` for a file
    /// without them).
    pub fn from_model(model: &ModelFile) -> Option<ClosedLoop> {
        let spec = model.loop_spec.as_ref()?;
        let sys = &model.system;
        let mut cl = ClosedLoop::new(
            sys.name.clone(),
            sys.states.clone(),
            spec.params.clone(),
            spec.nominal.clone(),
            spec.field.clone(),
            sys.x_eq.clone(),
        );
        if let Some(t) = &spec.time {
            cl.time.clone_from(t);
        }
        if let Some(p) = &spec.periodic {
            cl.period = Some(p.period.clone());
            cl.small = p.small;
            cl.range = p.range;
            cl.weights.clone_from(&p.weights);
            cl.initial.clone_from(&p.initial);
        }
        cl.gains.clone_from(&spec.gains);
        Some(cl)
    }

    pub fn n(&self) -> usize {
        self.states.len()
    }

    /// Whether `F` depends on time.
    pub fn time_varying(&self) -> bool {
        let n = self.n();
        self.field.iter().any(|e| e.depends_on(n))
    }

    /// The variables `(x, t, p)` of the tapes.
    fn vars<S: Scalar>(&self, x: &[S], t: S, p: &[S]) -> Vec<S> {
        let mut v = Vec::with_capacity(x.len() + 1 + p.len());
        v.extend_from_slice(x);
        v.push(t);
        v.extend_from_slice(p);
        v
    }

    /// `F(x, t; p)` over any scalar.
    pub fn eval<S: Scalar>(&self, x: &[S], t: S, p: &[S]) -> Vec<S> {
        self.tape.eval(&self.vars(x, t, p))
    }

    /// `F(x, t; p)` over `f64` into `out`, with a caller-owned register file `regs` (no
    /// allocation once it has grown; `x`, `t`, `p` go straight into it).
    pub fn eval_f64(&self, x: &[f64], t: f64, p: &[f64], regs: &mut Vec<f64>, out: &mut [f64]) {
        self.tape.eval_f64_parts(&[x, &[t], p], regs, out);
    }

    /// `F(., .; p)` as a field for the integrators of [`crate::sim`] (`N` the number of states),
    /// with its own register file.
    pub fn field<'a, const N: usize>(
        &'a self,
        p: &'a [f64],
    ) -> impl FnMut(f64, &SVector<f64, N>) -> SVector<f64, N> + 'a {
        let (mut regs, mut out) = (Vec::new(), [0.0; N]);
        move |t, x| {
            self.eval_f64(x.as_slice(), t, p, &mut regs, &mut out);
            SVector::<f64, N>::from(out)
        }
    }

    /// `dF/dx (x, t; p)` over `f64` into `out` (row-major, `n * n`), with a caller-owned
    /// register file.
    pub fn jacobian_f64(&self, x: &[f64], t: f64, p: &[f64], regs: &mut Vec<f64>, out: &mut [f64]) {
        self.jac_tape.eval_f64_parts(&[x, &[t], p], regs, out);
    }

    /// The state Jacobian `dF/dx (x, t; p)` from the symbolic derivative.
    pub fn jacobian(&self, x: &[f64], t: f64, p: &[f64]) -> DMatrix<f64> {
        let n = self.n();
        let mut out = vec![0.0; n * n];
        self.jacobian_f64(x, t, p, &mut Vec::new(), &mut out);
        DMatrix::from_row_slice(n, n, &out)
    }

    /// The symbolic Jacobian entries, row-major.
    pub fn jacobian_exprs(&self) -> &[Expr] {
        &self.jacobian
    }

    /// The period at parameters `p`, if periodic.
    pub fn period_at(&self, p: &[f64]) -> Option<f64> {
        let e = self.period.as_ref()?;
        let n = self.n();
        let mut v = vec![0.0; n + 1];
        v.extend_from_slice(p);
        Some(Tape::compile(std::slice::from_ref(e)).eval::<f64>(&v)[0])
    }

    /// The nominal parameters with parameter `k` set to `v`.
    pub fn params_with(&self, k: usize, v: f64) -> Vec<f64> {
        let mut p = self.nominal.clone();
        p[k] = v;
        p
    }

    /// The nominal parameters with the gains of `[gains]` set to `k` (in their order).
    pub fn params_with_gains(&self, k: &[f64]) -> Vec<f64> {
        let mut p = self.nominal.clone();
        for (g, v) in self.gains.iter().zip(k) {
            p[g.param] = *v;
        }
        p
    }

    /// The tape of the Jacobian (row-major), variables `(x, t, p)`.
    pub fn jacobian_tape(&self) -> &Tape {
        &self.jac_tape
    }

    /// The tape of the field (for benchmarks and callers with their own integrators).
    pub fn tape(&self) -> &Tape {
        &self.tape
    }
}

/// Run `$body` with the const `$N` equal to the runtime `$n` (`1..=`[`MAX_STATES`]); `$else`
/// otherwise.
#[macro_export]
macro_rules! with_dim {
    ($n:expr, $N:ident => $body:expr, _ => $else:expr) => {
        match $n {
            1 => {
                const $N: usize = 1;
                $body
            }
            2 => {
                const $N: usize = 2;
                $body
            }
            3 => {
                const $N: usize = 3;
                $body
            }
            4 => {
                const $N: usize = 4;
                $body
            }
            5 => {
                const $N: usize = 5;
                $body
            }
            6 => {
                const $N: usize = 6;
                $body
            }
            7 => {
                const $N: usize = 7;
                $body
            }
            8 => {
                const $N: usize = 8;
                $body
            }
            _ => $else,
        }
    };
}

/// Three damped, coupled Mathieu oscillators, `x_k'' = -0.1 x_k' - (0.5 + 0.2 k + 0.3 cos t) x_k -
/// 0.05 x_(k+1)` (period `2 pi`, no parameters): the 6-state periodic loop of the Floquet bench
/// and tests (`tr A = -0.3`, so Liouville gives `sum log|mu| = -0.6 pi`; its multipliers are of
/// nearly equal size).
pub fn coupled_mathieu3() -> ClosedLoop {
    use crate::expr::Func;
    let t = Expr::var(6);
    let mut f = Vec::new();
    for k in 0..3 {
        let (x, v) = (Expr::var(2 * k), Expr::var(2 * k + 1));
        let other = Expr::var((2 * k + 2) % 6);
        f.push(v.clone());
        let stiff = Expr::add(
            Expr::cst(0.5 + 0.2 * k as f64),
            Expr::mul(Expr::cst(0.3), Expr::func(Func::Cos, t.clone())),
        );
        f.push(Expr::sub(
            Expr::sub(Expr::mul(Expr::cst(-0.1), v), Expr::mul(stiff, x)),
            Expr::mul(Expr::cst(0.05), other),
        ));
    }
    let mut cl = ClosedLoop::new(
        "mathieu3",
        (0..6).map(|i| format!("x{i}")).collect(),
        vec![],
        vec![],
        f,
        vec![0.0; 6],
    );
    cl.period = Some(Expr::cst(2.0 * std::f64::consts::PI));
    cl
}
