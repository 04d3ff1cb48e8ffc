//! One tracking run of the flyer as the tables and figures of Sections 5-6 show it (position
//! error, applied and reference yaw), converted from a generic [`crate::flat::model::TrackingRun`].

use crate::flat::tracking::wrap_angle;

/// One simulated run.
#[derive(Clone, Debug)]
pub(super) struct Run {
    pub(super) times: Vec<f64>,
    /// `(x, x', y, y')` at each time.
    pub(super) states: Vec<[f64; 4]>,
    /// Applied yaw `psi` (input of (15), or state of (2)) and reference `psi^r`, unwrapped.
    pub(super) psi: Vec<f64>,
    pub(super) psi_ref: Vec<f64>,
    /// Position error `|(x - x^r, y - y^r)|`.
    pub(super) error: Vec<f64>,
    /// Largest `|psi - psi^r|` (wrapped), rad.
    pub(super) max_dpsi: f64,
    /// Time at which the generic run left the reference (its scaled error exceeded
    /// `LEAVE_FACTOR` times the initial one, and it was stopped there), if it did.
    pub(super) escaped_at: Option<f64>,
}

impl Run {
    /// Largest yaw rate `|psi(t_k+1) - psi(t_k)| / (t_k+1 - t_k)` between reported times
    /// (rad/s): what a real yaw loop would have to deliver.
    pub(super) fn max_yaw_rate(&self) -> f64 {
        self.psi
            .windows(2)
            .zip(self.times.windows(2))
            .map(|(p, t)| (p[1] - p[0]).abs() / (t[1] - t[0]))
            .fold(0.0, f64::max)
    }
}

impl Run {
    pub(super) fn max_error(&self) -> f64 {
        self.error.iter().fold(0.0, |m, e| m.max(*e))
    }
    pub(super) fn final_error(&self) -> f64 {
        self.error.last().copied().unwrap_or(f64::NAN)
    }
}

/// Unwrap a sequence of angles (remove 2 pi jumps).
pub(super) fn unwrap(a: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len());
    for (i, v) in a.iter().enumerate() {
        if i == 0 {
            out.push(*v);
        } else {
            let prev: f64 = out[i - 1];
            out.push(prev + wrap_angle(v - prev));
        }
    }
    out
}
