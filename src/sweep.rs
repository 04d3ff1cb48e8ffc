//! One entry point for grid sweeps (gain-region grids, threshold sweeps): every list of
//! independent cells is evaluated through [`map_cells`], so that a run can be split into shards
//! and merged (issue 14 owns the sharded implementation; this is the plain one).

use crate::config::RunConfig;

/// Evaluate the `n` independent cells of the sweep named `id` (unique within a run, e.g.
/// "gain-region.tv/k-eps"). Cell `i` must depend only on `i` and the run's inputs (seed,
/// options, model), never on evaluation order or on other cells (derive any RNG stream from
/// `i`). Under `--shard K/N` only this shard's cells are computed, the others are
/// `T::default()`; their values are recorded for `verify merge`, which replays the run with
/// every cell taken from the shards.
pub fn map_cells<T, F>(cfg: &RunConfig, id: &str, n: usize, f: F) -> Vec<T>
where
    T: serde::Serialize + serde::de::DeserializeOwned + Default + Clone + Send,
    F: Fn(usize) -> T + Sync,
{
    let _ = (cfg, id);
    crate::parallel::map(n, f)
}
