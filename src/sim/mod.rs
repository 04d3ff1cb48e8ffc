//! ODE integration: adaptive embedded Runge-Kutta pairs with error control, dense output and
//! step statistics, generic over the scalar.
//!
//! Two methods (Hairer, Norsett, Wanner, *Solving ODEs I*, Sec. II.4-II.6):
//! - [`Method::Dopri5`]: Dormand-Prince 5(4), 7 stages (FSAL), fourth-order dense output.
//! - [`Method::Dop853`]: Dormand-Prince 8(5,3), 12 stages (FSAL), seventh-order dense output
//!   (3 extra stages per step, only when dense output is recorded).
//!
//! The state is an `nalgebra::SVector<T, N>` with `T: RealField + Copy`: `f64`, or any num-dual
//! dual type, so that sensitivities of the solution come out of the same integration by forward
//! AD. Time is a plain `f64`. Step control (error norm, step-size choice) uses only the real
//! parts (`nalgebra::convert_unchecked::<T, f64>`), so a dual integration takes exactly the mesh
//! of the `f64` one and its derivative parts are the derivatives of the discrete solution.
//!
//! Error norm: the RMS over components of `err_i / (atol + rtol * max(|x_i|, |x_new,i|))`
//! (Hairer's; scipy's `solve_ivp` uses the same), a step is accepted when it is `<= 1`.
//! Integration runs forward only (`t1 >= t0`).
//!
//! Submodules: [`growth`] (asymptotic growth rate of a homogeneous period map by renormalised
//! iteration), [`poincare`] (period maps, dilations, contraction over the unit sphere of a
//! dilation), [`floquet`] (Floquet multipliers of linear periodic systems by short-interval
//! factors and periodic QR, with Liouville's check), [`tableau`] (the coefficients).
//!
//! # Examples
//!
//! ```
//! use nalgebra::SVector;
//! use nlcheck::sim::{solve, Options, Method};
//!
//! // x'' = -x, x(0) = 1, x'(0) = 0: x(t) = cos t.
//! let f = |_t: f64, x: &SVector<f64, 2>| SVector::<f64, 2>::new(x[1], -x[0]);
//! let opts = Options { rtol: 1e-10, atol: 1e-12, method: Method::Dop853, ..Default::default() };
//! let sol = solve(f, 0.0, SVector::<f64, 2>::new(1.0, 0.0), 10.0, &opts).unwrap();
//! assert!((sol.last()[0] - 10f64.cos()).abs() < 1e-8);
//! assert!((sol.at(2.5).unwrap()[0] - 2.5f64.cos()).abs() < 1e-8); // dense output
//! println!("{} steps, {} rejected, {} evaluations", sol.stats.steps, sol.stats.rejected, sol.stats.evals);
//! ```
//!
//! Sensitivities by dual numbers: seed a parameter (here the frequency) in the field.
//!
//! ```
//! use nalgebra::SVector;
//! use num_dual::Dual64;
//! use nlcheck::sim::{solve_final, Options};
//!
//! let w = Dual64::new(2.0, 1.0); // d/dw
//! let f = move |_t: f64, x: &SVector<Dual64, 2>| SVector::<Dual64, 2>::new(x[1], -w * w * x[0]);
//! let x0 = SVector::<Dual64, 2>::new(Dual64::from(1.0), Dual64::from(0.0));
//! let (x, _stats) = solve_final(f, 0.0, x0, 1.0, &Options::default()).unwrap();
//! // x(t) = cos(w t): dx/dw = -t sin(w t)
//! assert!((x[0].eps - (-(2.0f64).sin())).abs() < 1e-6);
//! ```

pub mod floquet;
pub mod growth;
pub mod poincare;
pub mod tableau;

use nalgebra::{RealField, SVector};
use thiserror::Error;

use tableau::*;

/// The embedded Runge-Kutta pair to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// Dormand-Prince 5(4).
    #[default]
    Dopri5,
    /// Dormand-Prince 8(5,3) (Hairer's DOP853).
    Dop853,
}

impl Method {
    /// Order of the propagated solution.
    pub fn order(self) -> u32 {
        match self {
            Method::Dopri5 => 5,
            Method::Dop853 => 8,
        }
    }
    /// Exponent of the step-size controller `h_new = h * safety * err^(-1/(q+1))`, with `q` the
    /// order of the error estimator (4 for DOPRI5; 7 for DOP853, whose estimate is eighth-order
    /// accurate through the 5/3 blend).
    fn control_exponent(self) -> f64 {
        match self {
            Method::Dopri5 => 1.0 / 5.0,
            Method::Dop853 => 1.0 / 8.0,
        }
    }
}

/// Integration options. `Default`: DOPRI5, `rtol = 1e-6`, `atol = 1e-9`, automatic initial step,
/// no step bound, at most 1,000,000 steps, dense output recorded.
#[derive(Clone, Debug)]
pub struct Options {
    pub method: Method,
    /// Relative tolerance (per component).
    pub rtol: f64,
    /// Absolute tolerance (per component).
    pub atol: f64,
    /// Initial step; `None` chooses it automatically (Hairer's `hinit`).
    pub h0: Option<f64>,
    /// Largest step allowed.
    pub h_max: f64,
    /// Fixed step size: no error control, every step has this size (the last one is shortened
    /// to land on `t1`). For convergence-order tests and reference solutions.
    pub fixed_step: Option<f64>,
    /// Attempted steps (accepted plus rejected) before giving up.
    pub max_steps: usize,
    /// Record the dense output (needed by [`Solution::at`]).
    pub dense: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            method: Method::Dopri5,
            rtol: 1e-6,
            atol: 1e-9,
            h0: None,
            h_max: f64::INFINITY,
            fixed_step: None,
            max_steps: 1_000_000,
            dense: true,
        }
    }
}

impl Options {
    /// Checks the options; called by every solver on entry.
    ///
    /// # Errors
    /// [`SimError::BadOptions`] for non-positive or non-finite tolerances or steps.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |what: &str, v: f64| Err(SimError::BadOptions(format!("{what} = {v}")));
        if !(self.rtol.is_finite() && self.rtol >= 0.0) {
            return bad("rtol", self.rtol);
        }
        if !(self.atol.is_finite() && self.atol >= 0.0) {
            return bad("atol", self.atol);
        }
        if self.rtol <= 0.0 && self.atol <= 0.0 && self.fixed_step.is_none() {
            return Err(SimError::BadOptions("rtol and atol are both zero".into()));
        }
        if let Some(h) = self.h0
            && !(h.is_finite() && h > 0.0)
        {
            return bad("h0", h);
        }
        if let Some(h) = self.fixed_step
            && !(h.is_finite() && h > 0.0)
        {
            return bad("fixed_step", h);
        }
        if self.h_max.is_nan() || self.h_max <= 0.0 {
            return bad("h_max", self.h_max);
        }
        Ok(())
    }
}

/// Step statistics of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub steps: usize,
    /// Rejected step attempts.
    pub rejected: usize,
    /// Evaluations of the field.
    pub evals: usize,
}

impl std::ops::AddAssign for Stats {
    fn add_assign(&mut self, o: Stats) {
        self.steps += o.steps;
        self.rejected += o.rejected;
        self.evals += o.evals;
    }
}

/// Why an integration failed.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum SimError {
    #[error("bad integration options: {0}")]
    BadOptions(String),
    #[error("integration interval [{t0}, {t1}] is not forward and finite")]
    BadInterval { t0: f64, t1: f64 },
    #[error("initial state is not finite")]
    NonFiniteInitial,
    #[error("the field is not finite at t = {t}")]
    NonFinite { t: f64 },
    #[error("step size {h} too small at t = {t} (stiff or singular field)")]
    StepTooSmall { t: f64, h: f64 },
    #[error("more than {max_steps} steps before t = {t}")]
    MaxSteps { t: f64, max_steps: usize },
    #[error("time {t} outside the solution interval [{t0}, {t1}]")]
    OutOfRange { t: f64, t0: f64, t1: f64 },
    #[error("no dense output was recorded (Options::dense = false)")]
    NoDenseOutput,
    #[error("{0}")]
    Other(String),
}

impl From<SimError> for crate::Error {
    fn from(e: SimError) -> Self {
        match e {
            SimError::BadOptions(_) | SimError::BadInterval { .. } | SimError::NonFiniteInitial => {
                crate::Error::Input(e.to_string())
            }
            _ => crate::Error::Internal(e.to_string()),
        }
    }
}

/// The real part of a scalar (the value itself for `f64`).
#[inline(always)]
pub fn re<T: RealField + Copy>(x: T) -> f64 {
    nalgebra::convert_unchecked::<T, f64>(x)
}

/// A constant as a scalar.
#[inline(always)]
pub fn cst<T: RealField + Copy>(x: f64) -> T {
    nalgebra::convert::<f64, T>(x)
}

/// One step's dense-output polynomial.
#[derive(Clone, Debug)]
struct Segment<T: RealField + Copy, const N: usize> {
    t0: f64,
    h: f64,
    coef: Vec<SVector<T, N>>,
}

/// The result of [`solve`]: the accepted mesh, the states there, the dense output and the
/// statistics.
#[derive(Clone, Debug)]
pub struct Solution<T: RealField + Copy, const N: usize> {
    /// Accepted mesh points, `t[0] = t0`, last `= t1`.
    pub t: Vec<f64>,
    /// States at the mesh points.
    pub x: Vec<SVector<T, N>>,
    pub stats: Stats,
    method: Method,
    segments: Vec<Segment<T, N>>,
}

impl<T: RealField + Copy, const N: usize> Solution<T, N> {
    /// The final state `x(t1)`.
    pub fn last(&self) -> SVector<T, N> {
        *self
            .x
            .last()
            .expect("a solution has at least its initial point")
    }

    /// The state at any `t` in `[t0, t1]`, from the dense output (fourth order for DOPRI5,
    /// seventh for DOP853).
    ///
    /// # Errors
    /// [`SimError::OutOfRange`] outside the interval, [`SimError::NoDenseOutput`] when the
    /// integration did not record it.
    pub fn at(&self, t: f64) -> Result<SVector<T, N>, SimError> {
        let (t0, t1) = (self.t[0], *self.t.last().expect("nonempty"));
        if !(t >= t0 && t <= t1) {
            return Err(SimError::OutOfRange { t, t0, t1 });
        }
        if self.t.len() == 1 {
            return Ok(self.x[0]);
        }
        if self.segments.is_empty() {
            return Err(SimError::NoDenseOutput);
        }
        // segment k covers [t[k], t[k+1]]
        let k = self
            .t
            .partition_point(|&s| s <= t)
            .saturating_sub(1)
            .min(self.segments.len() - 1);
        let seg = &self.segments[k];
        let th = (t - seg.t0) / seg.h;
        Ok(eval_segment(self.method, seg, th))
    }

    /// States on an equispaced grid of `n >= 2` times from `t0` to `t1` (dense output).
    ///
    /// # Errors
    /// As [`Solution::at`].
    pub fn sample(&self, n: usize) -> Result<Vec<(f64, SVector<T, N>)>, SimError> {
        let (t0, t1) = (self.t[0], *self.t.last().expect("nonempty"));
        let n = n.max(2);
        (0..n)
            .map(|i| {
                let t = if i + 1 == n {
                    t1
                } else {
                    t0 + (t1 - t0) * i as f64 / (n - 1) as f64
                };
                self.at(t).map(|x| (t, x))
            })
            .collect()
    }
}

fn eval_segment<T: RealField + Copy, const N: usize>(
    method: Method,
    seg: &Segment<T, N>,
    th: f64,
) -> SVector<T, N> {
    let c = &seg.coef;
    match method {
        Method::Dopri5 => {
            // y = r1 + th (r2 + (1-th) (r3 + th (r4 + (1-th) r5)))
            let (a, b): (T, T) = (cst(th), cst(1.0 - th));
            c[0] + (c[1] + (c[2] + (c[3] + c[4] * b) * a) * b) * a
        }
        Method::Dop853 => {
            // y = y_old + x(F0 + (1-x)(F1 + x(F2 + (1-x)(F3 + ...))))
            let (a, b): (T, T) = (cst(th), cst(1.0 - th));
            let mut y = SVector::<T, N>::zeros();
            for (i, f) in c[1..].iter().rev().enumerate() {
                y += f;
                y *= if i % 2 == 0 { a } else { b };
            }
            y + c[0]
        }
    }
}

#[inline(always)]
fn err_norm<T: RealField + Copy, const N: usize>(
    e: &SVector<T, N>,
    x0: &SVector<T, N>,
    x1: &SVector<T, N>,
    rtol: f64,
    atol: f64,
) -> f64 {
    if N == 0 {
        return 0.0;
    }
    let mut s = 0.0;
    for i in 0..N {
        let sc = atol + rtol * re(x0[i]).abs().max(re(x1[i]).abs());
        let r = re(e[i]) / sc;
        s += r * r;
    }
    (s / N as f64).sqrt()
}

fn all_finite<T: RealField + Copy, const N: usize>(x: &SVector<T, N>) -> bool {
    x.iter().all(|v| re(*v).is_finite())
}

/// `x + h * sum_j a_j k_j` over a sparse row.
#[inline(always)]
fn combine<T: RealField + Copy, const N: usize>(
    x: &SVector<T, N>,
    h: f64,
    row: &[(usize, f64)],
    k: &[SVector<T, N>],
) -> SVector<T, N> {
    let mut y = *x;
    for &(j, a) in row {
        y += k[j] * cst::<T>(h * a);
    }
    y
}

/// One attempted step: the new state, the field there (FSAL), the error norm, and the stages.
struct Attempt<T: RealField + Copy, const N: usize> {
    x_new: SVector<T, N>,
    err: f64,
}

/// Stage storage big enough for either method (16 for DOP853 with dense output).
type Stages<T, const N: usize> = [SVector<T, N>; 16];

#[expect(clippy::too_many_arguments, reason = "internal stepper plumbing")]
fn attempt<T, const N: usize, F>(
    method: Method,
    f: &mut F,
    t: f64,
    x: &SVector<T, N>,
    h: f64,
    k: &mut Stages<T, N>,
    opts: &Options,
    evals: &mut usize,
) -> Attempt<T, N>
where
    T: RealField + Copy,
    F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
{
    match method {
        Method::Dopri5 => {
            for s in 1..6 {
                let xs = combine(x, h, DP5_A[s], &k[..]);
                k[s] = f(t + DP5_C[s] * h, &xs);
            }
            let x_new = combine(x, h, DP5_A[6], &k[..]);
            k[6] = f(t + h, &x_new);
            *evals += 6;
            let mut e = SVector::<T, N>::zeros();
            for &(j, w) in &DP5_E {
                e += k[j] * cst::<T>(h * w);
            }
            let err = err_norm(&e, x, &x_new, opts.rtol, opts.atol);
            Attempt { x_new, err }
        }
        Method::Dop853 => {
            for s in 1..12 {
                let xs = combine(x, h, DOP853_A[s], &k[..]);
                k[s] = f(t + DOP853_C[s] * h, &xs);
            }
            let x_new = combine(x, h, DOP853_A[12], &k[..]);
            k[12] = f(t + h, &x_new);
            *evals += 12;
            // err3 = sum b_i k_i - sum bhat3_i k_i ; err5 = sum e5_i k_i (both without h)
            let mut e3 = SVector::<T, N>::zeros();
            for &(j, w) in DOP853_A[12] {
                e3 += k[j] * cst::<T>(w);
            }
            for &(j, w) in &DOP853_BHAT3 {
                e3 -= k[j] * cst::<T>(w);
            }
            let mut e5 = SVector::<T, N>::zeros();
            for &(j, w) in &DOP853_E5 {
                e5 += k[j] * cst::<T>(w);
            }
            let (mut s3, mut s5) = (0.0, 0.0);
            for i in 0..N {
                let sc = opts.atol + opts.rtol * re(x[i]).abs().max(re(x_new[i]).abs());
                let (a3, a5) = (re(e3[i]) / sc, re(e5[i]) / sc);
                s3 += a3 * a3;
                s5 += a5 * a5;
            }
            let err = if s5 <= 0.0 && s3 <= 0.0 {
                0.0
            } else {
                h.abs() * s5 / ((s5 + 0.01 * s3) * N as f64).sqrt()
            };
            Attempt { x_new, err }
        }
    }
}

#[expect(clippy::too_many_arguments, reason = "internal stepper plumbing")]
fn dense_segment<T, const N: usize, F>(
    method: Method,
    f: &mut F,
    t: f64,
    x: &SVector<T, N>,
    x_new: &SVector<T, N>,
    h: f64,
    k: &mut Stages<T, N>,
    evals: &mut usize,
) -> Segment<T, N>
where
    T: RealField + Copy,
    F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
{
    let hh: T = cst(h);
    match method {
        Method::Dopri5 => {
            let r2 = x_new - x;
            let r3 = k[0] * hh - r2;
            let r4 = r2 - k[6] * hh - r3;
            let mut r5 = SVector::<T, N>::zeros();
            for &(j, w) in &DP5_D {
                r5 += k[j] * cst::<T>(h * w);
            }
            Segment {
                t0: t,
                h,
                coef: vec![*x, r2, r3, r4, r5],
            }
        }
        Method::Dop853 => {
            for s in 13..16 {
                let xs = combine(x, h, DOP853_A[s], &k[..]);
                k[s] = f(t + DOP853_C[s] * h, &xs);
            }
            *evals += 3;
            let dy = x_new - x;
            let mut coef = vec![
                *x,
                dy,
                k[0] * hh - dy,
                dy * cst::<T>(2.0) - (k[12] + k[0]) * hh,
            ];
            for row in DOP853_D {
                let mut r = SVector::<T, N>::zeros();
                for &(j, w) in row {
                    r += k[j] * cst::<T>(h * w);
                }
                coef.push(r);
            }
            Segment { t0: t, h, coef }
        }
    }
}

/// Hairer's `hinit`: a first step from the size of the state, the field and its change.
#[expect(clippy::too_many_arguments, reason = "internal stepper plumbing")]
fn initial_step<T, const N: usize, F>(
    method: Method,
    f: &mut F,
    t0: f64,
    x0: &SVector<T, N>,
    f0: &SVector<T, N>,
    span: f64,
    opts: &Options,
    evals: &mut usize,
) -> f64
where
    T: RealField + Copy,
    F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
{
    let n = N.max(1) as f64;
    let (mut d0, mut d1) = (0.0f64, 0.0f64);
    for i in 0..N {
        let sc = opts.atol + opts.rtol * re(x0[i]).abs();
        d0 += (re(x0[i]) / sc).powi(2);
        d1 += (re(f0[i]) / sc).powi(2);
    }
    let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
    let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
        1e-6
    } else {
        0.01 * d0 / d1
    };
    h0 = h0.min(span).min(opts.h_max);
    let x1 = x0 + f0 * cst::<T>(h0);
    let f1 = f(t0 + h0, &x1);
    *evals += 1;
    let mut d2 = 0.0f64;
    for i in 0..N {
        let sc = opts.atol + opts.rtol * re(x0[i]).abs();
        d2 += ((re(f1[i]) - re(f0[i])) / sc).powi(2);
    }
    let d2 = (d2 / n).sqrt() / h0;
    let dm = d1.max(d2);
    let h1 = if dm <= 1e-15 {
        (h0 * 1e-3).max(1e-6)
    } else {
        (0.01 / dm).powf(1.0 / method.order() as f64)
    };
    let h = (100.0 * h0).min(h1).min(span).min(opts.h_max);
    if h.is_finite() && h > 0.0 {
        h
    } else {
        span.min(opts.h_max).min(1e-6)
    }
}

/// The core loop; `rec` receives `(t, x, segment)` of each accepted step when dense output is
/// wanted, `mesh` each accepted `(t, x)`.
fn integrate<T, const N: usize, F>(
    mut f: F,
    t0: f64,
    x0: SVector<T, N>,
    t1: f64,
    opts: &Options,
    mut mesh: Option<&mut Vec<(f64, SVector<T, N>)>>,
    mut dense: Option<&mut Vec<Segment<T, N>>>,
) -> Result<(SVector<T, N>, Stats), SimError>
where
    T: RealField + Copy,
    F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
{
    opts.validate()?;
    if !(t0.is_finite() && t1.is_finite() && t1 >= t0) {
        return Err(SimError::BadInterval { t0, t1 });
    }
    if !all_finite(&x0) {
        return Err(SimError::NonFiniteInitial);
    }
    let method = opts.method;
    let mut stats = Stats::default();
    if let Some(m) = mesh.as_deref_mut() {
        m.push((t0, x0));
    }
    let span = t1 - t0;
    if span <= 0.0 {
        return Ok((x0, stats));
    }
    let mut k: Stages<T, N> = [SVector::<T, N>::zeros(); 16];
    let (mut t, mut x) = (t0, x0);
    k[0] = f(t, &x);
    stats.evals += 1;
    if !all_finite(&k[0]) {
        return Err(SimError::NonFinite { t });
    }
    let fsal = match method {
        Method::Dopri5 => 6,
        Method::Dop853 => 12,
    };
    let mut h = match (opts.fixed_step, opts.h0) {
        (Some(h), _) => h,
        (None, Some(h)) => h,
        (None, None) => initial_step(method, &mut f, t0, &x0, &k[0], span, opts, &mut stats.evals),
    }
    .min(opts.h_max);
    let expo = method.control_exponent();
    const SAFETY: f64 = 0.9;
    const MIN_FACTOR: f64 = 0.2;
    const MAX_FACTOR: f64 = 10.0;
    let mut last_rejected = false;
    loop {
        if stats.steps + stats.rejected >= opts.max_steps {
            return Err(SimError::MaxSteps {
                t,
                max_steps: opts.max_steps,
            });
        }
        let h_min = 10.0 * f64::EPSILON * t.abs().max(span);
        if h < h_min {
            return Err(SimError::StepTooSmall { t, h });
        }
        // land exactly on t1 (and avoid a sliver of a last step)
        let last = t + 1.01 * h >= t1;
        if last {
            h = t1 - t;
        }
        let a = attempt(method, &mut f, t, &x, h, &mut k, opts, &mut stats.evals);
        let ok = opts.fixed_step.is_some() || a.err <= 1.0;
        if ok {
            if !all_finite(&a.x_new) || !all_finite(&k[fsal]) {
                if opts.fixed_step.is_some() {
                    return Err(SimError::NonFinite { t: t + h });
                }
                h *= MIN_FACTOR;
                stats.rejected += 1;
                last_rejected = true;
                continue;
            }
            if let Some(d) = dense.as_deref_mut() {
                d.push(dense_segment(
                    method,
                    &mut f,
                    t,
                    &x,
                    &a.x_new,
                    h,
                    &mut k,
                    &mut stats.evals,
                ));
            }
            t = if last { t1 } else { t + h };
            x = a.x_new;
            k[0] = k[fsal];
            stats.steps += 1;
            if let Some(m) = mesh.as_deref_mut() {
                m.push((t, x));
            }
            if last {
                return Ok((x, stats));
            }
            if let Some(hf) = opts.fixed_step {
                h = hf;
                continue;
            }
            let mut fac = if a.err <= 0.0 {
                MAX_FACTOR
            } else {
                (SAFETY * a.err.powf(-expo)).clamp(MIN_FACTOR, MAX_FACTOR)
            };
            if last_rejected {
                fac = fac.min(1.0);
            }
            last_rejected = false;
            h = (h * fac).min(opts.h_max);
        } else {
            let fac = if a.err.is_finite() {
                (SAFETY * a.err.powf(-expo)).clamp(MIN_FACTOR, 1.0)
            } else {
                MIN_FACTOR
            };
            h *= fac;
            stats.rejected += 1;
            last_rejected = true;
        }
    }
}

/// Integrates `x' = f(t, x)` from `(t0, x0)` to `t1 >= t0`, recording the mesh and (if
/// `opts.dense`) the dense output.
///
/// # Errors
/// [`SimError`] for bad options or interval, a non-finite field, a step size that underflows,
/// or more than `opts.max_steps` steps.
pub fn solve<T, const N: usize, F>(
    f: F,
    t0: f64,
    x0: SVector<T, N>,
    t1: f64,
    opts: &Options,
) -> Result<Solution<T, N>, SimError>
where
    T: RealField + Copy,
    F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
{
    let mut mesh = Vec::new();
    let mut segs = Vec::new();
    let dense = if opts.dense { Some(&mut segs) } else { None };
    let (_, stats) = integrate(f, t0, x0, t1, opts, Some(&mut mesh), dense)?;
    let (t, x) = mesh.into_iter().unzip();
    Ok(Solution {
        t,
        x,
        stats,
        method: opts.method,
        segments: segs,
    })
}

/// Integrates like [`solve`] but keeps only the final state (no allocation): the fast path for
/// Poincare maps and shooting.
///
/// # Errors
/// As [`solve`].
pub fn solve_final<T, const N: usize, F>(
    f: F,
    t0: f64,
    x0: SVector<T, N>,
    t1: f64,
    opts: &Options,
) -> Result<(SVector<T, N>, Stats), SimError>
where
    T: RealField + Copy,
    F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
{
    integrate(f, t0, x0, t1, opts, None, None)
}

/// Dormand-Prince 5(4) with the given tolerances (a shorthand for [`solve`] with
/// [`Method::Dopri5`]).
#[derive(Clone, Copy, Debug)]
pub struct Dopri5 {
    pub rtol: f64,
    pub atol: f64,
}

/// Dormand-Prince 8(5,3) with the given tolerances (a shorthand for [`solve`] with
/// [`Method::Dop853`]).
#[derive(Clone, Copy, Debug)]
pub struct Dop853 {
    pub rtol: f64,
    pub atol: f64,
}

macro_rules! shorthand {
    ($ty:ident, $m:expr) => {
        impl $ty {
            /// The [`Options`] this shorthand stands for.
            pub fn options(&self) -> Options {
                Options {
                    method: $m,
                    rtol: self.rtol,
                    atol: self.atol,
                    ..Default::default()
                }
            }
            /// See [`solve`].
            ///
            /// # Errors
            /// As [`solve`].
            pub fn solve<T, const N: usize, F>(
                &self,
                f: F,
                t0: f64,
                x0: SVector<T, N>,
                t1: f64,
            ) -> Result<Solution<T, N>, SimError>
            where
                T: RealField + Copy,
                F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
            {
                solve(f, t0, x0, t1, &self.options())
            }
            /// See [`solve_final`].
            ///
            /// # Errors
            /// As [`solve`].
            pub fn solve_final<T, const N: usize, F>(
                &self,
                f: F,
                t0: f64,
                x0: SVector<T, N>,
                t1: f64,
            ) -> Result<(SVector<T, N>, Stats), SimError>
            where
                T: RealField + Copy,
                F: FnMut(f64, &SVector<T, N>) -> SVector<T, N>,
            {
                solve_final(f, t0, x0, t1, &self.options())
            }
        }
    };
}
shorthand!(Dopri5, Method::Dopri5);
shorthand!(Dop853, Method::Dop853);
