//! Floquet multipliers of linear periodic systems `x' = A(t) x`, `A(t + T) = A(t)`.
//!
//! The monodromy matrix `M = Phi(t0 + T, t0)` is the product `Phi_m ... Phi_1` of the transition
//! matrices of `m` short sub-intervals, each integrated from the identity (so that each factor
//! is well conditioned and accurate relative to its own size). Its eigenvalues, the Floquet
//! multipliers, are then obtained without ever forming the product: a periodic QR
//! (simultaneous) iteration `Phi_k Q_{k-1} = Q_k R_k` over several sweeps brings the product
//! to block upper-triangular form `Q_0^T M Q_0 = C R_m ... R_1` with `C = Q_0^T Q_m` block
//! diagonal (1x1 blocks for real multipliers, 2x2 for complex pairs of equal modulus); the
//! multipliers are those of the diagonal blocks, kept as `(log |mu|, arg mu)` so that
//! multipliers like `e^{-1000}` are represented exactly. Liouville's formula `prod mu_i =
//! exp(int_0^T tr A)` is the independent check ([`FloquetReport::liouville_defect`]).
//!
//! The naive method (one integration over the whole period, then eigenvalues of `M`) is
//! [`naive_monodromy`]; on stiff or strongly contracting systems it loses every digit of the
//! small multipliers, which the tests show.

use nalgebra::{Complex, DMatrix, SMatrix, SVector};

use super::{Method, Options, SimError, Stats, solve_final};

/// The transition matrix over `[ta, tb]` (columns integrated from the unit vectors).
///
/// # Errors
/// As [`super::solve`].
pub fn transition<const N: usize>(
    a: &impl Fn(f64) -> SMatrix<f64, N, N>,
    ta: f64,
    tb: f64,
    opts: &Options,
) -> Result<(SMatrix<f64, N, N>, Stats), SimError> {
    let mut phi = SMatrix::<f64, N, N>::zeros();
    let mut stats = Stats::default();
    for j in 0..N {
        let e = SVector::<f64, N>::from_fn(|i, _| if i == j { 1.0 } else { 0.0 });
        let (x, st) = solve_final(|t, x: &SVector<f64, N>| a(t) * x, ta, e, tb, opts)?;
        phi.set_column(j, &x);
        stats += st;
    }
    Ok((phi, stats))
}

/// The monodromy matrix by one integration over the whole period (the naive method).
///
/// # Errors
/// As [`super::solve`].
pub fn naive_monodromy<const N: usize>(
    a: &impl Fn(f64) -> SMatrix<f64, N, N>,
    t0: f64,
    period: f64,
    opts: &Options,
) -> Result<SMatrix<f64, N, N>, SimError> {
    Ok(transition(a, t0, t0 + period, opts)?.0)
}

/// The transition matrix over `[ta, tb]` by one integration of the matrix equation
/// `Phi' = A(t) Phi`, `Phi(ta) = I` (state: the `NN = N * N` entries, column-major): all columns
/// on one mesh, so `A` is evaluated once per stage instead of once per column and stage. The
/// error norm is the RMS over all `N^2` entries instead of over each column's `N`, so one
/// column's RMS error may reach `sqrt(N)` times the tolerance (at most 2.9 for `N <= 8`).
///
/// # Errors
/// As [`super::solve`].
///
/// # Panics
/// If `NN != N * N`.
pub fn transition_joint<const N: usize, const NN: usize>(
    a: &impl Fn(f64) -> SMatrix<f64, N, N>,
    ta: f64,
    tb: f64,
    opts: &Options,
) -> Result<(SMatrix<f64, N, N>, Stats), SimError> {
    assert_eq!(
        NN,
        N * N,
        "the state of the matrix equation has N^2 entries"
    );
    let f = |t: f64, y: &SVector<f64, NN>| {
        let phi = SMatrix::<f64, N, N>::from_column_slice(y.as_slice());
        SVector::<f64, NN>::from_column_slice((a(t) * phi).as_slice())
    };
    let id = SMatrix::<f64, N, N>::identity();
    let (y, st) = solve_final(
        f,
        ta,
        SVector::<f64, NN>::from_column_slice(id.as_slice()),
        tb,
        opts,
    )?;
    Ok((SMatrix::<f64, N, N>::from_column_slice(y.as_slice()), st))
}

/// The factors over `m` equal sub-intervals of one period, each from `tr(ta, tb)`.
fn factors_by<const N: usize>(
    tr: impl Fn(f64, f64) -> Result<(SMatrix<f64, N, N>, Stats), SimError>,
    t0: f64,
    period: f64,
    m: usize,
) -> Result<(Vec<SMatrix<f64, N, N>>, Stats), SimError> {
    let m = m.max(1);
    let mut stats = Stats::default();
    let mut out = Vec::with_capacity(m);
    for k in 0..m {
        let ta = t0 + period * k as f64 / m as f64;
        let tb = t0 + period * (k + 1) as f64 / m as f64;
        let (phi, st) = tr(ta, tb)?;
        stats += st;
        out.push(phi);
    }
    Ok((out, stats))
}

/// The factors `Phi_1, ..., Phi_m` over `m` equal sub-intervals of one period.
///
/// # Errors
/// As [`super::solve`].
pub fn monodromy_factors<const N: usize>(
    a: &impl Fn(f64) -> SMatrix<f64, N, N>,
    t0: f64,
    period: f64,
    m: usize,
    opts: &Options,
) -> Result<(Vec<SMatrix<f64, N, N>>, Stats), SimError> {
    factors_by(|ta, tb| transition(a, ta, tb, opts), t0, period, m)
}

/// Floquet multipliers as `(log |mu|, arg mu)`, with the checks.
#[derive(Clone, Debug)]
pub struct FloquetReport {
    /// `(log |mu|, arg mu)`, sorted by decreasing modulus.
    pub log_multipliers: Vec<(f64, f64)>,
    /// `sum log |mu_i|`.
    pub log_abs_det: f64,
    /// `int_0^T tr A(t) dt` (Gauss-Legendre per sub-interval), when supplied.
    pub trace_integral: Option<f64>,
    /// `|sum log |mu_i| - int tr A|`: Liouville's check.
    pub liouville_defect: Option<f64>,
    /// Largest entry of `C = Q_0^T Q_m` outside its diagonal blocks (the convergence of the
    /// periodic QR iteration; small means converged).
    pub off_block: f64,
    pub sweeps: usize,
}

impl FloquetReport {
    /// The multipliers as complex numbers (may underflow to 0 for very small ones).
    pub fn multipliers(&self) -> Vec<Complex<f64>> {
        self.log_multipliers
            .iter()
            .map(|&(l, a)| Complex::from_polar(l.exp(), a))
            .collect()
    }
    /// Largest modulus (the spectral radius).
    pub fn spectral_radius(&self) -> f64 {
        self.log_multipliers.first().map_or(0.0, |m| m.0.exp())
    }
}

/// QR with a non-negative diagonal of R: Householder reflections on the stack (`N <= 8`: no
/// allocation, loops of known length over the columns), then the signs fixed.
fn qr_pos<const N: usize>(z: SMatrix<f64, N, N>) -> (SMatrix<f64, N, N>, SMatrix<f64, N, N>) {
    // column-major: r[j][i] is entry (i, j)
    let mut r = z.data.0;
    let mut q = SMatrix::<f64, N, N>::identity().data.0;
    for k in 0..N.saturating_sub(1) {
        reflect_column(&mut r, &mut q, k);
    }
    for i in 0..N {
        if r[i][i] < 0.0 {
            for col in &mut r {
                col[i] = -col[i];
            }
            for x in &mut q[i] {
                *x = -*x;
            }
        }
    }
    let m = |c: [[f64; N]; N]| SMatrix::<f64, N, N>::from_data(nalgebra::ArrayStorage(c));
    (m(q), m(r))
}

/// One Householder step on column-major arrays: `H = I - 2 v v^T` zeroes `r[k][k+1..]`;
/// `r <- H r`, `q <- q H`.
fn reflect_column<const N: usize>(r: &mut [[f64; N]; N], q: &mut [[f64; N]; N], k: usize) {
    let x = &r[k];
    let norm = x[k..].iter().map(|a| a * a).sum::<f64>().sqrt();
    if norm == 0.0 {
        return;
    }
    // alpha = -sign(x_k) |x| avoids cancellation in v_k = x_k - alpha
    let alpha = if x[k] >= 0.0 { -norm } else { norm };
    let mut v = [0.0; N];
    v[k..].copy_from_slice(&x[k..]);
    v[k] -= alpha;
    let vn = v[k..].iter().map(|a| a * a).sum::<f64>().sqrt();
    for a in &mut v[k..] {
        *a /= vn;
    }
    for col in &mut r[k + 1..] {
        let d = 2.0
            * v[k..]
                .iter()
                .zip(&col[k..])
                .map(|(a, b)| a * b)
                .sum::<f64>();
        for (c, vi) in col[k..].iter_mut().zip(&v[k..]) {
            *c -= d * vi;
        }
    }
    r[k][k] = alpha;
    r[k][k + 1..].fill(0.0);
    // q <- q H: row i of q changes by -2 (q_i . v) v^T
    let mut d = [0.0; N];
    for (j, col) in q.iter().enumerate().skip(k) {
        for (di, c) in d.iter_mut().zip(col) {
            *di += c * v[j];
        }
    }
    for (j, col) in q.iter_mut().enumerate().skip(k) {
        for (c, di) in col.iter_mut().zip(&d) {
            *c -= 2.0 * di * v[j];
        }
    }
}

/// The periodic QR stops once the transformation of a sweep is block diagonal to this: the
/// multipliers then carry an error of the same order, far below every tolerance they meet.
pub const SWEEP_CONVERGED: f64 = 1e-13;

/// It also stops when the off-block part shrinks by less than this factor per sweep (measured
/// over `RATE_WINDOW` = 5 sweeps): convergence would take hundreds of sweeps (multipliers of nearly
/// equal modulus), and the report says it did not converge.
pub const SLOW_RATE: f64 = 0.95;
const RATE_WINDOW: usize = 5;

/// Sweeps always run before the convergence test: in the first sweeps the transformation `C`
/// can look block diagonal by accident (a large rotation is read as a 2x2 block), and 40 sweeps
/// settle the block structure whenever the moduli are well separated.
pub const MIN_SWEEPS: usize = 40;

/// Blocks (1x1, or 2x2 where the subdiagonal of `C` is a genuine rotation) and the largest entry
/// of `C` outside them.
fn blocks_of<const N: usize>(c: &SMatrix<f64, N, N>) -> (Vec<(usize, usize)>, f64) {
    const BLOCK_TOL: f64 = 1e-6; // a rotation angle above this is a genuine 2x2 block
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < N {
        if i + 1 < N && c[(i + 1, i)].abs() > BLOCK_TOL {
            blocks.push((i, 2));
            i += 2;
        } else {
            blocks.push((i, 1));
            i += 1;
        }
    }
    let mut off_block = 0.0f64;
    for r in 0..N {
        for col in 0..N {
            let inside = blocks
                .iter()
                .any(|&(s, w)| r >= s && r < s + w && col >= s && col < s + w);
            if !inside {
                off_block = off_block.max(c[(r, col)].abs());
            }
        }
    }
    (blocks, off_block)
}

/// Floquet multipliers from the factors, by periodic QR iteration: at most `sweeps` sweeps (at
/// least 1), stopping after [`MIN_SWEEPS`] when converged ([`SWEEP_CONVERGED`]) or too slow to
/// converge ([`SLOW_RATE`]). `trace_integral` is `int tr A` for the Liouville check, if known.
pub fn multipliers_from_factors<const N: usize>(
    factors: &[SMatrix<f64, N, N>],
    sweeps: usize,
    trace_integral: Option<f64>,
) -> FloquetReport {
    let max_sweeps = sweeps.max(1);
    let mut q = SMatrix::<f64, N, N>::identity();
    let mut rs: Vec<SMatrix<f64, N, N>> = Vec::with_capacity(factors.len());
    let mut history: Vec<f64> = Vec::new();
    let (mut c, mut blocks, mut off_block) = (q, Vec::new(), f64::INFINITY);
    let mut sweeps = 0;
    while sweeps < max_sweeps {
        let q_start = q;
        rs.clear();
        for phi in factors {
            let (qn, r) = qr_pos(phi * q);
            q = qn;
            rs.push(r);
        }
        sweeps += 1;
        c = q_start.transpose() * q;
        (blocks, off_block) = blocks_of(&c);
        history.push(off_block);
        let slow = history.len() > RATE_WINDOW && {
            let old = history[history.len() - 1 - RATE_WINDOW];
            old > 0.0 && (off_block / old).powf(1.0 / RATE_WINDOW as f64) > SLOW_RATE
        };
        if sweeps >= MIN_SWEEPS && (off_block <= SWEEP_CONVERGED || slow) {
            break;
        }
    }
    let mut mults = Vec::new();
    for &(s, w) in &blocks {
        if w == 1 {
            let l: f64 = rs.iter().map(|r| r[(s, s)].ln()).sum();
            let arg = if c[(s, s)] < 0.0 {
                std::f64::consts::PI
            } else {
                0.0
            };
            mults.push((l, arg));
        } else {
            // product of the 2x2 diagonal blocks of the R_k, renormalised as we go
            let mut t = nalgebra::Matrix2::<f64>::identity();
            let mut log_scale = 0.0;
            for r in &rs {
                let b = nalgebra::Matrix2::new(r[(s, s)], r[(s, s + 1)], 0.0, r[(s + 1, s + 1)]);
                t = b * t;
                let nrm = t.amax();
                if nrm > 0.0 {
                    t /= nrm;
                    log_scale += nrm.ln();
                }
            }
            let g =
                nalgebra::Matrix2::new(c[(s, s)], c[(s, s + 1)], c[(s + 1, s)], c[(s + 1, s + 1)]);
            let bm = g * t;
            for z in bm.complex_eigenvalues().iter() {
                mults.push((log_scale + z.norm().ln(), z.im.atan2(z.re)));
            }
        }
    }
    mults.sort_by(|a, b| b.0.total_cmp(&a.0));
    let log_abs_det: f64 = mults.iter().map(|m| m.0).sum();
    FloquetReport {
        liouville_defect: trace_integral.map(|ti| (log_abs_det - ti).abs()),
        log_multipliers: mults,
        log_abs_det,
        trace_integral,
        off_block,
        sweeps,
    }
}

/// `int_{t0}^{t0+T} tr A(t) dt` by 5-point Gauss-Legendre on `m` sub-intervals.
pub fn trace_integral<const N: usize>(
    a: &impl Fn(f64) -> SMatrix<f64, N, N>,
    t0: f64,
    period: f64,
    m: usize,
) -> f64 {
    const X: [f64; 5] = [
        0.0,
        -0.538_469_310_105_683,
        0.538_469_310_105_683,
        -0.906_179_845_938_664,
        0.906_179_845_938_664,
    ];
    const W: [f64; 5] = [
        0.568_888_888_888_889,
        0.478_628_670_499_366,
        0.478_628_670_499_366,
        0.236_926_885_056_189,
        0.236_926_885_056_189,
    ];
    let m = m.max(1);
    let h = period / m as f64;
    let mut s = 0.0;
    for k in 0..m {
        let mid = t0 + (k as f64 + 0.5) * h;
        for (x, w) in X.iter().zip(W) {
            s += w * 0.5 * h * a(mid + 0.5 * h * x).trace();
        }
    }
    s
}

/// Options for [`floquet`].
#[derive(Clone, Debug)]
pub struct FloquetOptions {
    /// Sub-intervals per period.
    pub intervals: usize,
    /// Most periodic QR sweeps ([`multipliers_from_factors`] stops earlier when converged).
    pub sweeps: usize,
    pub ode: Options,
}

impl Default for FloquetOptions {
    fn default() -> Self {
        FloquetOptions {
            intervals: 32,
            sweeps: 400,
            ode: Options {
                method: Method::Dop853,
                rtol: 1e-12,
                atol: 1e-14,
                ..Default::default()
            },
        }
    }
}

/// Floquet multipliers of `x' = A(t) x` with period `period`: short-interval factors, periodic
/// QR, Liouville check.
///
/// # Errors
/// As [`super::solve`].
pub fn floquet<const N: usize>(
    a: &impl Fn(f64) -> SMatrix<f64, N, N>,
    t0: f64,
    period: f64,
    opts: &FloquetOptions,
) -> Result<FloquetReport, SimError> {
    let (factors, _) = monodromy_factors(a, t0, period, opts.intervals, &opts.ode)?;
    let ti = trace_integral(a, t0, period, opts.intervals * 4);
    Ok(multipliers_from_factors(&factors, opts.sweeps, Some(ti)))
}

/// [`floquet`] with each factor from one integration of the matrix equation
/// ([`transition_joint`], `NN = N * N`): the same method, a sixth of the evaluations of `A`
/// for `N = 6`.
///
/// # Errors
/// As [`super::solve`].
pub fn floquet_joint<const N: usize, const NN: usize>(
    a: &impl Fn(f64) -> SMatrix<f64, N, N>,
    t0: f64,
    period: f64,
    opts: &FloquetOptions,
) -> Result<FloquetReport, SimError> {
    let tr = |ta, tb| transition_joint::<N, NN>(a, ta, tb, &opts.ode);
    let (factors, _) = factors_by(tr, t0, period, opts.intervals)?;
    let ti = trace_integral(a, t0, period, opts.intervals * 4);
    Ok(multipliers_from_factors(&factors, opts.sweeps, Some(ti)))
}

/// Eigenvalues of a monodromy matrix as `(log |mu|, arg mu)` (for the naive method).
pub fn log_multipliers_of<const N: usize>(m: &SMatrix<f64, N, N>) -> Vec<(f64, f64)> {
    let d = DMatrix::<f64>::from_column_slice(N, N, m.as_slice());
    let mut v: Vec<(f64, f64)> = d
        .complex_eigenvalues()
        .iter()
        .map(|z| (z.norm().ln(), z.im.atan2(z.re)))
        .collect();
    v.sort_by(|a, b| b.0.total_cmp(&a.0));
    v
}
