//! The accessibility rank at many sampled states, fast.
//!
//! Strategy (all exact up to the stated tolerances, nothing is skipped):
//! 1. brackets are added degree by degree (P. Hall basis) until the rank is `n` at a set of probe
//!    states, or the maximum degree is reached;
//! 2. at the first probe of full rank, `n` spanning brackets are chosen greedily (lowest degree
//!    first) and compiled on their own;
//! 3. at every sampled state, the smallest singular value of those `n` normalised brackets is
//!    computed (Gram matrix + Laguerre, see [`super::rank::lambda_min_spd`]). Adding columns never
//!    decreases the smallest singular value of a wide matrix's row space, so full rank of the
//!    subset proves full rank of the distribution; where the subset is (near) singular the state
//!    is decided by a full SVD of every bracket up to the maximum degree.

use super::bracket::{BracketSet, Field};
use super::rank::{
    RANK_TOL, SigmaWorkspace, greedy_span, normalize_columns, rank_at, sigma_min_square,
};
use super::words::{Word, hall_basis};
use crate::parallel;
use crate::rng::{Rng, kronecker_alphas};

#[derive(Clone, Debug)]
pub struct AccessibilityOptions {
    /// Highest bracket degree considered.
    pub max_degree: usize,
    /// Cap on the number of Hall words (the basis grows exponentially with the degree).
    pub max_words: usize,
    /// Number of sampled states.
    pub samples: usize,
    /// Probe states used to pick the degree and the spanning brackets.
    pub probes: usize,
    pub seed: u64,
}

impl Default for AccessibilityOptions {
    fn default() -> Self {
        AccessibilityOptions {
            max_degree: 6,
            max_words: 400,
            samples: 100_000,
            probes: 16,
            seed: 0,
        }
    }
}

/// The evidence of a sampled accessibility check.
#[derive(Clone, Debug)]
pub struct AccessibilityReport {
    pub samples: usize,
    pub min_rank: usize,
    pub full_rank_count: usize,
    /// Highest bracket degree that was needed (the degree of the spanning brackets, or of the
    /// full set where a state needed it).
    pub max_degree_needed: usize,
    /// Degree up to which brackets were generated.
    pub degree_generated: usize,
    pub words_generated: usize,
    /// The spanning brackets used on the fast path.
    pub spanning: Vec<Word>,
    /// Smallest normalised sigma_min seen (of the spanning brackets on the fast path, or of the
    /// full set where the fast path did not decide), and where.
    pub min_sigma_min: f64,
    pub argmin_state: Vec<f64>,
    /// States decided by the fast path.
    pub fast_path: usize,
    /// A state of deficient rank, if any.
    pub deficient_state: Option<Vec<f64>>,
}

impl AccessibilityReport {
    pub fn full_rank_fraction(&self) -> f64 {
        if self.samples == 0 {
            0.0
        } else {
            self.full_rank_count as f64 / self.samples as f64
        }
    }
}

/// Per-thread buffers: state, registers, bracket columns, sigma workspace.
type Scratch = (Vec<f64>, Vec<f64>, Vec<f64>, SigmaWorkspace);

/// `(s, i)` is smaller than `best` (ties broken by the sample index, for determinism).
fn lower(s: f64, i: usize, best: (f64, usize)) -> bool {
    s.total_cmp(&best.0).then(i.cmp(&best.1)).is_lt()
}

#[derive(Clone)]
struct Acc {
    full: usize,
    min_rank: usize,
    min_sigma: (f64, usize),
    max_degree: usize,
    fast: usize,
    deficient: Option<usize>,
}

/// Sampled states: a shifted Kronecker sequence in the box `[low, high]`.
pub struct StateSampler {
    low: Vec<f64>,
    width: Vec<f64>,
    alpha: Vec<f64>,
    shift: Vec<f64>,
}

impl StateSampler {
    pub fn new(low: &[f64], high: &[f64], seed: u64) -> StateSampler {
        let n = low.len();
        let mut rng = Rng::new(seed, 0xacce55);
        StateSampler {
            low: low.to_vec(),
            width: low.iter().zip(high).map(|(l, h)| h - l).collect(),
            alpha: kronecker_alphas(n),
            shift: (0..n).map(|_| rng.uniform()).collect(),
        }
    }
    #[inline]
    pub fn point_into(&self, i: usize, out: &mut [f64]) {
        for (j, o) in out.iter_mut().enumerate() {
            let t = (self.shift[j] + (i as f64 + 1.0) * self.alpha[j]).fract();
            *o = self.low[j] + self.width[j] * t;
        }
    }
    pub fn point(&self, i: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.low.len()];
        self.point_into(i, &mut v);
        v
    }
}

/// `n` spanning brackets at `x`, preferring the strong accessibility algebra: every bracket
/// other than the drift itself in degree order, then the drift `f0` only if still needed (the
/// drift varies with the state and is often nearly parallel to other brackets, which would
/// make the fast path's margin needlessly thin).
fn preferred_span(set: &BracketSet, x: &[f64], n: usize) -> Option<Vec<usize>> {
    let mut order: Vec<usize> = (0..set.len())
        .filter(|&j| set.words[j] != Word::Gen(0))
        .collect();
    order.extend((0..set.len()).filter(|&j| set.words[j] == Word::Gen(0)));
    let k = set.len();
    let mut all = vec![0.0; n * k];
    let mut regs = Vec::new();
    set.eval_into(x, &mut regs, &mut all);
    normalize_columns(&mut all, n);
    let cols: Vec<f64> = order
        .iter()
        .flat_map(|&j| all[j * n..(j + 1) * n].iter().copied())
        .collect();
    let kept = greedy_span(&cols, n, k);
    (kept.len() == n).then(|| kept.into_iter().map(|i| order[i]).collect())
}

/// Words of the Hall basis up to `degree`, at most `max_words`.
fn words_upto(n_gens: usize, degree: usize, max_words: usize) -> Vec<Word> {
    let mut w = hall_basis(n_gens, degree);
    w.truncate(max_words);
    w
}

/// The accessibility rank over sampled states of the box `[low, high]`.
pub fn sampled_accessibility(
    generators: &[Field],
    low: &[f64],
    high: &[f64],
    opts: &AccessibilityOptions,
) -> AccessibilityReport {
    let n = low.len();
    let sampler = StateSampler::new(low, high, opts.seed);
    let probe_sampler = StateSampler::new(low, high, opts.seed ^ 0x9e37);
    let probes: Vec<Vec<f64>> = (0..opts.probes.max(1))
        .map(|i| probe_sampler.point(i))
        .collect();

    // 1. degree by degree until full rank at every probe
    let mut degree = 1;
    let mut set = BracketSet::new(generators, &words_upto(generators.len(), 1, opts.max_words));
    loop {
        let all_full = probes.iter().all(|p| rank_at(&set, p).rank == n);
        if all_full || degree >= opts.max_degree {
            break;
        }
        degree += 1;
        let words = words_upto(generators.len(), degree, opts.max_words);
        if words.len() == set.len() {
            break; // capped
        }
        set = BracketSet::new(generators, &words);
    }

    // 2. spanning brackets at the first full-rank probe
    let spanning_idx = probes.iter().find_map(|p| preferred_span(&set, p, n));
    let fast: Option<BracketSet> = spanning_idx.as_ref().map(|idx| {
        BracketSet::new(
            generators,
            &idx.iter()
                .map(|&j| set.words[j].clone())
                .collect::<Vec<_>>(),
        )
    });
    let fast_degree = fast
        .as_ref()
        .map_or(0, |f| f.words.iter().map(Word::degree).max().unwrap_or(0));

    // 3. every sample
    let init = || Acc {
        full: 0,
        min_rank: usize::MAX,
        min_sigma: (f64::INFINITY, usize::MAX),
        max_degree: 0,
        fast: 0,
        deficient: None,
    };
    let chunks = parallel::fold_chunks(opts.samples, init, |acc: &mut Acc, i| {
        thread_local! {
            static WS: std::cell::RefCell<Scratch> = Default::default();
        }
        WS.with(|ws| {
            let (x, regs, cols, sw) = &mut *ws.borrow_mut();
            x.resize(n, 0.0);
            sampler.point_into(i, x);
            let mut decided = false;
            if let Some(f) = &fast {
                cols.resize(n * n, 0.0);
                f.eval_into(x, regs, cols);
                normalize_columns(cols, n);
                let s = sigma_min_square(cols, n, sw);
                if s > RANK_TOL {
                    acc.full += 1;
                    acc.fast += 1;
                    acc.min_rank = acc.min_rank.min(n);
                    acc.max_degree = acc.max_degree.max(fast_degree);
                    if lower(s, i, acc.min_sigma) {
                        acc.min_sigma = (s, i);
                    }
                    decided = true;
                }
            }
            if !decided {
                let r = rank_at(&set, x);
                if r.rank == n {
                    acc.full += 1;
                } else if acc.deficient.is_none_or(|d| i < d) {
                    acc.deficient = Some(i);
                }
                acc.min_rank = acc.min_rank.min(r.rank);
                acc.max_degree = acc.max_degree.max(r.degree);
                let s = if r.rank == n {
                    r.sigma_min
                } else {
                    r.largest_rejected
                };
                if lower(s, i, acc.min_sigma) {
                    acc.min_sigma = (s, i);
                }
            }
        });
    });
    let mut total = init();
    for c in chunks {
        total.full += c.full;
        total.fast += c.fast;
        total.min_rank = total.min_rank.min(c.min_rank);
        total.max_degree = total.max_degree.max(c.max_degree);
        if lower(c.min_sigma.0, c.min_sigma.1, total.min_sigma) {
            total.min_sigma = c.min_sigma;
        }
        if let Some(d) = c.deficient {
            total.deficient = Some(total.deficient.map_or(d, |t: usize| t.min(d)));
        }
    }
    AccessibilityReport {
        samples: opts.samples,
        min_rank: if opts.samples == 0 { 0 } else { total.min_rank },
        full_rank_count: total.full,
        max_degree_needed: total.max_degree,
        degree_generated: degree,
        words_generated: set.len(),
        spanning: fast.map(|f| f.words).unwrap_or_default(),
        min_sigma_min: if total.min_sigma.0.is_finite() {
            total.min_sigma.0
        } else {
            0.0
        },
        argmin_state: if total.min_sigma.1 == usize::MAX {
            Vec::new()
        } else {
            sampler.point(total.min_sigma.1)
        },
        fast_path: total.fast,
        deficient_state: total.deficient.map(|i| sampler.point(i)),
    }
}

/// The evidence of a fixed set of `n` brackets checked at sampled states.
#[derive(Clone, Debug)]
pub struct FixedSetReport {
    pub samples: usize,
    pub min_rank: usize,
    pub full_rank_count: usize,
    /// Smallest singular value of the raw (unnormalised) `n x n` matrix seen, and where.
    pub min_sigma_min: f64,
    pub argmin_state: Vec<f64>,
    /// Largest raw smallest singular value seen.
    pub max_sigma_min: f64,
}

/// Rank (decided on normalised columns, [`RANK_TOL`]) and raw smallest singular value of the
/// square matrix whose columns are the `n` brackets of `set`, at `samples` states of the box.
pub fn sampled_fixed_set(
    set: &BracketSet,
    sampler: &StateSampler,
    samples: usize,
) -> FixedSetReport {
    let n = set.n();
    assert_eq!(set.len(), n, "a fixed set needs n brackets");
    #[derive(Clone)]
    struct A {
        full: usize,
        min_rank: usize,
        min: (f64, usize),
        max: f64,
    }
    let init = || A {
        full: 0,
        min_rank: usize::MAX,
        min: (f64::INFINITY, usize::MAX),
        max: 0.0,
    };
    let chunks = parallel::fold_chunks(samples, init, |acc: &mut A, i| {
        thread_local! {
            static WS: std::cell::RefCell<Scratch> = Default::default();
        }
        WS.with(|ws| {
            let (x, regs, cols, sw) = &mut *ws.borrow_mut();
            x.resize(n, 0.0);
            sampler.point_into(i, x);
            cols.resize(n * n, 0.0);
            set.eval_into(x, regs, cols);
            let raw = crate::lie::rank::singular_values_square_fast(cols, n, sw);
            normalize_columns(cols, n);
            let s_norm = sigma_min_square(cols, n, sw);
            let rank = if s_norm > RANK_TOL {
                n
            } else {
                crate::lie::rank::numeric_rank(cols, n, n)
            };
            if rank == n {
                acc.full += 1;
            }
            acc.min_rank = acc.min_rank.min(rank);
            if lower(raw, i, acc.min) {
                acc.min = (raw, i);
            }
            acc.max = acc.max.max(raw);
        });
    });
    let mut t = init();
    for c in chunks {
        t.full += c.full;
        t.min_rank = t.min_rank.min(c.min_rank);
        if lower(c.min.0, c.min.1, t.min) {
            t.min = c.min;
        }
        t.max = t.max.max(c.max);
    }
    FixedSetReport {
        samples,
        min_rank: if samples == 0 { 0 } else { t.min_rank },
        full_rank_count: t.full,
        min_sigma_min: if t.min.0.is_finite() { t.min.0 } else { 0.0 },
        argmin_state: if t.min.1 == usize::MAX {
            Vec::new()
        } else {
            sampler.point(t.min.1)
        },
        max_sigma_min: t.max,
    }
}
