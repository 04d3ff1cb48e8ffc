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
//! - [`TvLaw::reduced_small_angle`]: the paper's (7), `x1' = alpha_d beta_d / m`,
//!   `y1' = alpha_d / m` (the small-angle approximation `sin b = b`, `cos b = 1`).
//!
//! Since `e_alpha = alpha - alpha_d` obeys `e_alpha' = u - alpha_d' = -k1 e_alpha` exactly (and
//! `e_beta' = -k2 e_beta`), the full loop is the exact reduced loop driven by exponentially
//! decaying errors.

use nalgebra::SVector;
use num_dual::{Dual, DualNum};

use super::{X4Params, augmented};

/// Law (5) with its gains `k1`, `k2` and its period parameter `eps` (period `2 pi eps`).
#[derive(Clone, Copy, Debug)]
pub struct TvLaw {
    pub params: X4Params,
    pub k1: f64,
    pub k2: f64,
    pub eps: f64,
}

impl TvLaw {
    /// The closed-loop period `2 pi eps`.
    pub fn period(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.eps
    }

    /// `(alpha_d, beta_d)` of (5) at the position-velocity `p = (x, x1, y, y1)` and time `t`
    /// (generic, so that `t` may carry a derivative). See the module docs for `rho = 0`.
    pub fn desired<S: DualNum<Primitive = f64> + Copy>(&self, p: &[S; 4], t: S) -> (S, S) {
        let m = self.params.mass_kg;
        let [x, x1, y, y1] = *p;
        let s = (t / self.eps).sin();
        let rho2 = x * x + x1 * x1 + y * y + y1 * y1;
        if rho2.re() <= 0.0 {
            // Convention at rho = 0 (module docs): rho = 0, beta_d = 0, with zero derivatives.
            return ((y + y1) * (-2.0 * m), S::zero());
        }
        let rho = rho2.sqrt();
        let alpha_d = rho * s * (2.0 * m) - (y + y1) * (2.0 * m);
        let beta_d = -(s * (x + x1)) * 2.0 / rho;
        (alpha_d, beta_d)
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

    /// The paper's reduced loop (7): `x1' = alpha_d beta_d / m`, `y1' = alpha_d / m` (the
    /// small-angle approximation of [`TvLaw::reduced_true`]).
    pub fn reduced_small_angle<T: DualNum<Primitive = f64> + Copy>(
        &self,
        t: f64,
        p: &SVector<T, 4>,
    ) -> SVector<T, 4> {
        let m = self.params.mass_kg;
        let pa: [T; 4] = (*p).into();
        let (ad, bd) = self.desired(&pa, T::from(t));
        SVector::<T, 4>::new(pa[1], ad * bd / m, pa[3], ad / m)
    }
}
