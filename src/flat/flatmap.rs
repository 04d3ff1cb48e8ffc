//! Candidate flat parametrizations, checked by substitution.
//!
//! A [`FlatMap`] maps the flat outputs, given as jets in time (so that it may use any of their
//! derivatives, and differentiate its own intermediate results), to the states and inputs.
//! [`check_flat_map`] substitutes it into a model along a reference: with `x(t) = phi(y, y', ...)`
//! and `u(t) = phi_u(y, y', ...)`, the model residual `x'(t) - f(x(t), u(t))` must vanish at every
//! sampled time. `x'(t)` comes from the jet of `x(t)` (exact differentiation), never from finite
//! differences. The map's singular set is reported as the roots of its regularity function along
//! the reference.

use super::FlatError;
use super::jet::Jet;
use super::reference::{Reference, jets};
use super::roots::{Root, RootOptions, find_roots};
use crate::scalar::Scalar;
use crate::system::Dynamics;

/// A candidate map from flat outputs (and their derivatives) to states and inputs.
pub trait FlatMap: Sync {
    fn n_outputs(&self) -> usize;
    /// The highest derivative of the outputs that [`FlatMap::map`] needs for the states and
    /// inputs (counting internal differentiation). The outputs are passed with one more order so
    /// that the states carry their first derivative.
    fn order(&self) -> usize;
    /// States and inputs as jets in time, from the output jets `y` (each of order at least
    /// `order() + 1`).
    fn map(&self, y: &[Jet]) -> (Vec<Jet>, Vec<Jet>);
    /// A smooth function of the outputs whose zeros are the singular points of the map (where
    /// it is undefined or not invertible), as a jet in time.
    fn regularity(&self, y: &[Jet]) -> Jet;
}

/// What [`check_flat_map`] found.
#[derive(Clone, Debug)]
pub struct FlatCheck {
    /// Sampled times.
    pub times: Vec<f64>,
    /// Max over states of `|x'_j - f_j(x, u)| / max(1, |x'_j|, |f_j|)` at each sampled time
    /// (`NaN` where the map is not finite).
    pub residuals: Vec<f64>,
    /// Largest finite residual, and where.
    pub max_residual: f64,
    pub worst_t: f64,
    /// Sampled times where the map produced non-finite values (singular points hit exactly).
    pub non_finite_times: Vec<f64>,
    /// Roots of the regularity function along the reference on `[0, T_f]`.
    pub singular: Vec<Root>,
}

/// Substitute `map` into `model` along `reference` at `samples + 1` evenly spaced times of
/// `[0, T_f]`, and locate the map's singular points.
///
/// # Errors
/// [`FlatError::Dimension`] when the map's output count differs from the reference's, or the
/// map's states/inputs do not match the model; root-finding errors from
/// [`crate::flat::roots::find_roots`].
pub fn check_flat_map<D, F, R>(
    model: &D,
    map: &F,
    reference: &R,
    samples: usize,
    roots: &RootOptions,
) -> Result<FlatCheck, FlatError>
where
    D: Dynamics,
    F: FlatMap,
    R: Reference,
{
    if map.n_outputs() != reference.dim() {
        return Err(FlatError::Dimension(format!(
            "flat map has {} outputs, reference {}",
            map.n_outputs(),
            reference.dim()
        )));
    }
    let tf = reference.t_final();
    let samples = samples.max(1);
    let mut out = FlatCheck {
        times: Vec::with_capacity(samples + 1),
        residuals: Vec::with_capacity(samples + 1),
        max_residual: 0.0,
        worst_t: 0.0,
        non_finite_times: Vec::new(),
        singular: Vec::new(),
    };
    for i in 0..=samples {
        let t = tf * i as f64 / samples as f64;
        let y = jets(reference, t, map.order() + 1);
        let (x, u) = map.map(&y);
        if x.len() != model.n_states() || u.len() != model.n_inputs() {
            return Err(FlatError::Dimension(format!(
                "flat map gives {} states and {} inputs, model has {} and {}",
                x.len(),
                u.len(),
                model.n_states(),
                model.n_inputs()
            )));
        }
        let xv: Vec<f64> = x.iter().map(Scalar::value).collect();
        let uv: Vec<f64> = u.iter().map(Scalar::value).collect();
        let f = model.eval(&xv, &uv);
        let mut res = 0.0_f64;
        let mut finite = true;
        for (xj, fj) in x.iter().zip(&f) {
            let dx = xj.deriv(1);
            if !(dx.is_finite() && fj.is_finite()) {
                finite = false;
                break;
            }
            res = res.max((dx - fj).abs() / 1.0_f64.max(dx.abs()).max(fj.abs()));
        }
        out.times.push(t);
        if finite {
            out.residuals.push(res);
            if res > out.max_residual {
                out.max_residual = res;
                out.worst_t = t;
            }
        } else {
            out.residuals.push(f64::NAN);
            out.non_finite_times.push(t);
        }
    }
    out.singular = singular_points(map, reference, roots)?;
    Ok(out)
}

/// Roots of the map's regularity function along the reference on `[0, T_f]`.
///
/// # Errors
/// As [`find_roots`].
pub fn singular_points<F: FlatMap, R: Reference>(
    map: &F,
    reference: &R,
    roots: &RootOptions,
) -> Result<Vec<Root>, FlatError> {
    let g = |tj: &Jet| {
        let k = tj.order();
        let y = jets(reference, tj.value(), k + map.order());
        map.regularity(&y).truncated(k)
    };
    find_roots(&g, 0.0, reference.t_final(), roots)
}
