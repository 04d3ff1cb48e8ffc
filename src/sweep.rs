//! Grid sweeps: every list of independent cells goes through [`map_cells`] (the shared
//! contract of the sweep API; branch i14 owns the sharding implementation).

use crate::config::RunConfig;

/// Evaluate the `n` independent cells of the sweep named `id` (unique within a run). Cell `i`
/// depends only on `i` and the run's inputs.
pub fn map_cells<T, F>(cfg: &RunConfig, id: &str, n: usize, f: F) -> Vec<T>
where
    T: serde::Serialize + serde::de::DeserializeOwned + Default + Clone + Send,
    F: Fn(usize) -> T + Sync,
{
    let _ = (cfg, id);
    crate::parallel::map(n, f)
}
