//! Options of one `verify` run, shared by every check.

/// What the command line chose.
#[derive(Clone, Debug)]
pub struct RunConfig {
    /// Every random choice is drawn from this seed.
    pub seed: u64,
    /// CI-sized sample counts and grids (verdicts must not change, only the evidence thins).
    pub quick: bool,
    /// Number of sampled states for the sampled checks.
    pub samples: usize,
    /// Show progress bars on stderr (only when stderr is a terminal).
    pub progress: bool,
    /// Highest Lie bracket degree of the bracket checks (`--max-degree`); `None`: the default
    /// of each check (`crate::lie::closure::default_max_degree`).
    pub max_degree: Option<usize>,
}

impl Default for RunConfig {
    fn default() -> Self {
        RunConfig {
            seed: 0,
            quick: false,
            samples: 100_000,
            progress: false,
            max_degree: None,
        }
    }
}

impl RunConfig {
    /// `full` normally, `quick` under `--quick`.
    pub fn pick<T>(&self, full: T, quick: T) -> T {
        if self.quick { quick } else { full }
    }
}
