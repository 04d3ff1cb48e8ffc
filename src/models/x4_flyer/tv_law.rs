//! The time-varying law (5) of Sec. 4 and the closed loops built from it, written once.
//!
//! Law (5), Mlayeh-Beji-Abichou, with `rho = sqrt(x^2 + x1^2 + y^2 + y1^2)` and `s = sin(t/eps)`:
//!
//! ```text
//! alpha_d = 2 m rho s - 2 m (y + y1)
//! beta_d  = -2 s (x + x1) / rho
//! u   = -k1 (alpha - alpha_d) + d/dt alpha_d
//! psi = -k2 (beta  - beta_d)  + d/dt beta_d
//! ```
//!
//! The derivatives `d/dt alpha_d`, `d/dt beta_d` are the exact total time derivatives along the
//! flow of (3): `alpha_d` is evaluated over a dual number whose derivative part is the
//! velocity `(x1, x1', y1, y1', 1)` of its arguments `(x, x1, y, y1, t)`, where `x1'`, `y1'`
//! come from the model (3) itself (they do not depend on the inputs, so there is no algebraic
//! loop; a test checks that by AD). No finite differences.
//!
//! # At rho = 0
//! `beta_d` has no limit at `rho = 0` when `sin(t/eps) != 0`: along the direction `e` of the
//! position-velocity space it tends to `-2 s (e_x + e_x1) / |e|`, any value in
//! `[-2 sqrt 2 |s|, 2 sqrt 2 |s|]` (claim `tv.continuous`). The law here uses the convention
//! `beta_d = 0`, `d/dt beta_d = 0`, `rho = 0`, `d/dt rho = 0` at `rho = 0` exactly (the limit along the
//! directions with `x + x1 = 0`). `alpha_d` is continuous there (`-2 m (y + y1)`, which is `0` at
//! the origin). Note also that `d/dt beta_d` contains `(x1' + ...)/rho` with `x1' = alpha sin
//! beta / m`: it is unbounded near `rho = 0` unless `alpha` is small too.
//!
//! # Closed loops
//! - [`TvLaw::closed_loop`]: the full six-state system (3) under (5).
//! - [`TvLaw::reduced_true`]: (3) with `alpha = alpha_d`, `beta = beta_d` substituted (the
//!   exact reduced loop, `x1' = alpha_d sin(beta_d)/m`, `y1' = alpha_d cos(beta_d)/m`).
//! - [`TvLaw::reduced_small_angle`]: model (3) to first order in `beta` at 0 (the small-angle
//!   step), then `alpha = alpha_d`, `beta = beta_d`: what the paper's (7) should be (it reads
//!   the model; the printed (7) is compared with it in `paper::tv`).
//! - [`TvLaw::reduced_symbolic`]: the same two reduced loops as expressions (model (3) over
//!   [`Expr`], the law substituted), in `(x, x1, y, y1)` and the phase `s = sin(t/eps)`.
//!
//! The law is written once, [`TvLaw::desired_at_phase`], generic over the scalar and with its
//! three constants 2 as [`LawConstants`] (made parameters by `gain-region.averaged`).
//!
//! Since `e_alpha = alpha - alpha_d` obeys `e_alpha' = u - alpha_d' = -k1 e_alpha` exactly (and
//! `e_beta' = -k2 e_beta`), the full loop is the exact reduced loop driven by exponentially
//! decaying errors.

use nalgebra::SVector;
use num_dual::{Dual, DualNum};

use super::{X4Params, augmented};
use crate::closed_loop::ClosedLoop;
use crate::expr::{CmpOp, Expr};
use crate::scalar::Scalar;

/// The three constants of (5), `alpha_d = A m rho s - K m (y + y1)`,
/// `beta_d = -B s (x + x1) / rho`: the law prints `A = K = B = 2` ([`LawConstants::LAW_5`]);
/// other values are the generalized law that `gain-region.averaged` varies.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LawConstants {
    /// `A`, the dither amplitude of `alpha_d`.
    pub amplitude: f64,
    /// `K`, the feedback on `y + y1` in `alpha_d`.
    pub feedback: f64,
    /// `B`, the constant of `beta_d`.
    pub beta_gain: f64,
}

impl LawConstants {
    /// The constants of law (5) as written.
    pub const LAW_5: LawConstants = LawConstants {
        amplitude: 2.0,
        feedback: 2.0,
        beta_gain: 2.0,
    };
}

impl Default for LawConstants {
    fn default() -> Self {
        LawConstants::LAW_5
    }
}

/// Law (5) with its gains `k1`, `k2` and its period parameter `eps` (period `2 pi eps`).
#[derive(Clone, Copy, Debug)]
pub struct TvLaw {
    pub params: X4Params,
    pub k1: f64,
    pub k2: f64,
    pub eps: f64,
}

/// Variable index of the phase `s = sin(t/eps)` in the symbolic reduced loops
/// ([`TvLaw::reduced_symbolic`]); `0..4` are `(x, x1, y, y1)`.
pub const PHASE_VAR: usize = 4;

impl TvLaw {
    /// The closed-loop period `2 pi eps`.
    pub fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.eps
    }

    /// The phase `s = sin(t/eps)`: law (5) depends on time only through it.
    pub fn phase<S: Scalar>(&self, t: S) -> S {
        (t / S::cst(self.eps)).sin()
    }

    /// `(alpha_d, beta_d)` of the law with constants `c` at the position-velocity
    /// `p = (x, x1, y, y1)` and phase `s` (any scalar: numbers, duals, expressions). The one
    /// place where the law is written. See the module docs for `rho = 0` (written with
    /// [`Scalar::compare`] and [`Scalar::select`]: an expression keeps both branches as
    /// `if(rho^2 > 0, ..)`, as the model file `models/x4-tv-loop.toml` does).
    pub fn desired_at_phase<S: Scalar>(&self, c: &LawConstants, p: &[S; 4], s: S) -> (S, S) {
        let k = [c.amplitude, c.feedback, c.beta_gain].map(S::cst);
        self.desired_with_constants(&k, p, s)
    }

    /// [`TvLaw::desired_at_phase`] with the constants `(A, K, B)` themselves scalars (so that
    /// they can be variables of an expression: parameters of a [`ClosedLoop`]).
    pub fn desired_with_constants<S: Scalar>(&self, k: &[S; 3], p: &[S; 4], s: S) -> (S, S) {
        let m = S::cst(self.params.mass_kg);
        let [amp, fb, bg] = k.clone();
        let [x, x1, y, y1] = p.clone();
        let rho2 = x.clone() * x.clone()
            + x1.clone() * x1.clone()
            + y.clone() * y.clone()
            + y1.clone() * y1.clone();
        // the convention at rho = 0 (module docs) as a branch of the expression, so that the
        // symbolic closed loop ([`TvLaw::closed_loop_system`]) carries it too
        let positive = S::compare(CmpOp::Gt, &rho2, &S::cst(0.0));
        let rho = S::select(&positive, rho2.sqrt(), S::cst(0.0));
        let alpha_d = rho.clone() * s.clone() * amp * m.clone() - (y + y1) * fb * m;
        let beta_d = S::select(&positive, -(s * (x + x1)) * bg / rho, S::cst(0.0));
        (alpha_d, beta_d)
    }

    /// `(alpha_d, beta_d)` of (5) at the position-velocity `p = (x, x1, y, y1)` and time `t`
    /// (generic, so that `t` may carry a derivative). See the module docs for `rho = 0`.
    pub fn desired<S: Scalar>(&self, p: &[S; 4], t: S) -> (S, S) {
        self.desired_at_phase(&LawConstants::LAW_5, p, self.phase(t))
    }

    /// `(alpha_d, beta_d, d/dt alpha_d, d/dt beta_d)` at the full state `X` and time `t`, the
    /// derivatives taken exactly along the flow of (3) by forward AD.
    pub fn desired_with_rates<T: DualNum<Primitive = f64> + Copy>(
        &self,
        t: f64,
        x: &[T; 6],
    ) -> [T; 4] {
        // velocity of (x, x1, y, y1) from the model (3); it does not depend on the input
        let zero = [T::zero(), T::zero()];
        let f = augmented(&self.params, &x[..], &zero[..]);
        let p: [Dual<T>; 4] = std::array::from_fn(|i| Dual::new(x[i], f[i]));
        let td = Dual::new(T::from(t), T::one());
        let (a, b) = self.desired(&p, td);
        [a.re, b.re, a.eps, b.eps]
    }

    /// The inputs `(u, psi)` of (5) at state `X`, time `t`.
    pub fn control<T: DualNum<Primitive = f64> + Copy>(&self, t: f64, x: &[T; 6]) -> [T; 2] {
        let [ad, bd, ad_dot, bd_dot] = self.desired_with_rates(t, x);
        let u = -(x[4] - ad) * self.k1 + ad_dot;
        let psi = -(x[5] - bd) * self.k2 + bd_dot;
        [u, psi]
    }

    /// The full closed loop: system (3) under law (5), state `(x, x1, y, y1, alpha, beta)`.
    pub fn closed_loop<T: DualNum<Primitive = f64> + Copy>(
        &self,
        t: f64,
        x: &SVector<T, 6>,
    ) -> SVector<T, 6> {
        let xa: [T; 6] = (*x).into();
        let u = self.control(t, &xa);
        let f = augmented(&self.params, &xa[..], &u[..]);
        SVector::<T, 6>::from_iterator(f)
    }

    /// The full closed loop (3)+(5) as a [`ClosedLoop`] (states `(x, x1, y, y1, alpha, beta)`,
    /// time `t`, parameters `(k1, k2, eps)` at this law's values), for the generic analyses of
    /// [`crate::analyses::periodic`]. The same law [`TvLaw::desired_at_phase`] over [`Expr`];
    /// `d/dt alpha_d`, `d/dt beta_d` are total derivatives along the flow of (3) by symbolic
    /// differentiation (where [`TvLaw::closed_loop`] takes them by AD: two methods, compared
    /// in the tests). Period `2 pi eps`, `small = eps` over `[0.05, 1]` (the interval of the
    /// paper's threshold sweep), dilation weights `(1, 1, 1, 1, 1, 0)` (beta_d is of degree 0).
    pub fn closed_loop_system(&self) -> ClosedLoop {
        let x = Expr::vars(0, 6);
        let (t, k1, k2, eps) = (Expr::var(6), Expr::var(7), Expr::var(8), Expr::var(9));
        let p: [Expr; 4] = std::array::from_fn(|i| x[i].clone());
        let (ad, bd) = self.desired_at_phase(&LawConstants::LAW_5, &p, (t / eps.clone()).sin());
        // the velocity of (x, x1, y, y1) under (3) does not depend on the inputs
        let zero = [Expr::zero(), Expr::zero()];
        let f0 = augmented(&self.params, &x, &zero);
        let der = |e: &Expr| (0..4).fold(e.diff(6), |acc, i| acc + e.diff(i) * f0[i].clone());
        let u = -(k1 * (x[4].clone() - ad.clone())) + der(&ad);
        let psi = -(k2 * (x[5].clone() - bd.clone())) + der(&bd);
        let field = augmented(&self.params, &x, &[u, psi]);
        let names = ["x", "x1", "y", "y1", "alpha", "beta"];
        let mut cl = ClosedLoop::new(
            "x4 closed loop (3)+(5)",
            names.iter().map(|s| s.to_string()).collect(),
            vec!["k1".into(), "k2".into(), "eps".into()],
            vec![self.k1, self.k2, self.eps],
            field,
            vec![0.0; 6],
        );
        cl.period = Some(Expr::cst(2.0 * std::f64::consts::PI) * eps);
        cl.small = Some(2);
        cl.range = Some((0.05, 1.0));
        cl.weights = Some(vec![1.0, 1.0, 1.0, 1.0, 1.0, 0.0]);
        cl
    }

    /// A reduced loop (alpha = alpha_d, beta = beta_d; the small-angle (7) or with the true sin,
    /// cos of (3)) as a 4-state [`ClosedLoop`]: states `(x, x1, y, y1)`, parameters
    /// `(eps, A, K, B)` (the constants of [`LawConstants`] as variables, nominal
    /// [`LawConstants::LAW_5`] and this law's `eps`), the phase of
    /// [`TvLaw::reduced_symbolic_with`] replaced by `sin(t/eps)`, period `2 pi eps`, dilation
    /// weights `(1, 1, 1, 1)`. Only the regular branch (`rho > 0`) is kept (see
    /// [`TvLaw::reduced_symbolic`]).
    pub fn reduced_loop(&self, small_angle: bool) -> ClosedLoop {
        // a 4-state loop: Var(4) is time, Var(5..9) the parameters (eps, A, K, B)
        let k = [Expr::var(6), Expr::var(7), Expr::var(8)];
        let e = self.reduced_symbolic_with(&k, small_angle);
        let s = (Expr::var(4) / Expr::var(5)).sin();
        // simultaneous: the phase variable is Var(4), which is time in the loop
        let field = e
            .iter()
            .map(|f| f.substitute(&[(PHASE_VAR, s.clone())]))
            .collect();
        let c = LawConstants::LAW_5;
        let name = if small_angle {
            "reduced loop (7), small angle"
        } else {
            "exact reduced loop"
        };
        let mut cl = ClosedLoop::new(
            name,
            ["x", "x1", "y", "y1"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            ["eps", "A", "K", "B"]
                .iter()
                .map(|s| s.to_string())
                .collect(),
            vec![self.eps, c.amplitude, c.feedback, c.beta_gain],
            field,
            vec![0.0; 4],
        );
        cl.period = Some(Expr::cst(2.0 * std::f64::consts::PI) * Expr::var(5));
        cl.small = Some(0);
        cl.weights = Some(vec![1.0; 4]);
        cl
    }

    /// The exact reduced loop: (3) with `alpha = alpha_d`, `beta = beta_d` (true sin, cos).
    pub fn reduced_true<T: DualNum<Primitive = f64> + Copy>(
        &self,
        t: f64,
        p: &SVector<T, 4>,
    ) -> SVector<T, 4> {
        let pa: [T; 4] = (*p).into();
        let (ad, bd) = self.desired(&pa, T::from(t));
        let xa = [pa[0], pa[1], pa[2], pa[3], ad, bd];
        let zero = [T::zero(), T::zero()];
        let f = augmented(&self.params, &xa[..], &zero[..]);
        SVector::<T, 4>::new(f[0], f[1], f[2], f[3])
    }

    /// The small-angle reduced loop: model (3) to first order in `beta` at `beta = 0` (value
    /// plus `beta` times the `beta`-derivative, taken by a nested dual number), with
    /// `alpha = alpha_d`, `beta = beta_d` of the law with constants `c` at phase `s`. This reads
    /// the model; the paper's (7) is compared with it, not used.
    pub fn reduced_small_angle_at_phase<T: DualNum<Primitive = f64> + Copy>(
        &self,
        c: &LawConstants,
        p: &SVector<T, 4>,
        s: T,
    ) -> SVector<T, 4> {
        let pa: [T; 4] = (*p).into();
        let (ad, bd) = self.desired_at_phase(c, &pa, s);
        let lift = |v: T| Dual::new(v, T::zero());
        let xa = [
            lift(pa[0]),
            lift(pa[1]),
            lift(pa[2]),
            lift(pa[3]),
            lift(ad),
            Dual::new(T::zero(), T::one()),
        ];
        let zero = [lift(T::zero()), lift(T::zero())];
        let f = augmented(&self.params, &xa[..], &zero[..]);
        SVector::<T, 4>::from_fn(|i, _| f[i].re + bd * f[i].eps)
    }

    /// [`TvLaw::reduced_small_angle_at_phase`] of law (5) at time `t`.
    pub fn reduced_small_angle<T: DualNum<Primitive = f64> + Copy>(
        &self,
        t: f64,
        p: &SVector<T, 4>,
    ) -> SVector<T, 4> {
        self.reduced_small_angle_at_phase(&LawConstants::LAW_5, p, T::from(self.phase(t)))
    }

    /// The reduced loops as expressions, derived symbolically: model (3) evaluated over
    /// [`Expr`] at the state `(x, x1, y, y1, alpha, beta)`, to first order in `beta` at
    /// `beta = 0` by symbolic differentiation when `small_angle`, then `alpha := alpha_d`,
    /// `beta := beta_d` of the law with constants `c` substituted. Variables of the result:
    /// `0..4` = `(x, x1, y, y1)`, [`PHASE_VAR`] = the phase `s = sin(t/eps)`. On `rho > 0`:
    /// the convention at `rho = 0` is dropped
    /// ([`Expr::substitute_where_conditions_hold`]), so that the phase coefficients and their
    /// canonical forms are those of the regular part.
    pub fn reduced_symbolic(&self, c: &LawConstants, small_angle: bool) -> Vec<Expr> {
        let k = [c.amplitude, c.feedback, c.beta_gain].map(Expr::cst);
        self.reduced_symbolic_with(&k, small_angle)
    }

    /// [`TvLaw::reduced_symbolic`] with the constants `(A, K, B)` as expressions (e.g.
    /// variables, to make them parameters of a closed loop).
    pub fn reduced_symbolic_with(&self, k: &[Expr; 3], small_angle: bool) -> Vec<Expr> {
        let xs = Expr::vars(0, 6);
        let zero = [Expr::zero(), Expr::zero()];
        let f = augmented(&self.params, &xs, &zero);
        let beta0 = [(5, Expr::zero())];
        let p: [Expr; 4] = std::array::from_fn(Expr::var);
        let (ad, bd) = self.desired_with_constants(k, &p, Expr::var(PHASE_VAR));
        let (ad, bd) = (
            ad.substitute_where_conditions_hold(&[]),
            bd.substitute_where_conditions_hold(&[]),
        );
        f[..4]
            .iter()
            .map(|fi| {
                let model = if small_angle {
                    fi.substitute(&beta0) + Expr::var(5) * fi.diff(5).substitute(&beta0)
                } else {
                    fi.clone()
                };
                // simultaneous substitution: the phase variable inside alpha_d, beta_d is not
                // the alpha of the model
                model.substitute(&[(4, ad.clone()), (5, bd.clone())])
            })
            .collect()
    }
}
