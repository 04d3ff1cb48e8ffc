//! The accessibility rank at many sampled states, fast.
//!
//! Strategy (all exact up to the stated tolerances, nothing is skipped):
//! 1. the Lie algebra is grown by generations at probe states, keeping only rank-raising
//!    brackets, until it spans `R^n` or is closed ([`super::closure::grow`]); a closed algebra of
//!    generic rank below `n` proves that the rank condition fails everywhere;
//! 2. at a probe, `n` spanning brackets are chosen greedily from every bracket evaluated (the
//!    drift last) and compiled on their own;
//! 3. at every sampled state, the smallest singular value of those `n` scaled, normalised
//!    brackets is computed (Gram matrix + Laguerre, see [`super::rank::lambda_min_spd`]). Adding
//!    columns never decreases the smallest singular value of a wide matrix's row space, so full
//!    rank of the subset proves full rank of the distribution;
//! 4. where the subset is (near) singular, the state is decided again with the P. Hall basis up to
//!    the degree bound ([`super::closure::PointRanker`]): the spanning set picked at the probes is
//!    never the last word at a state where it is deficient;
//! 5. a state where a bracket is not finite is counted and reported, never decomposed.
//!
//! Ranks are decided on scaled values ([`super::closure::Scaling`]), so that they do not depend
//! on the units of states and inputs.

use super::bracket::{BracketSet, Field};
use super::closure::{
    Closure, ClosureOptions, ClosureStatus, PointRanker, ZERO_SCALED_TOL, default_max_degree, grow,
};
use super::rank::{RANK_TOL, SigmaWorkspace, greedy_span, normalize_columns, sigma_min_square};
use super::words::Word;
use crate::parallel;
use crate::rng::{Rng, kronecker_alphas};

#[derive(Clone, Debug)]
pub struct AccessibilityOptions {
    /// Highest bracket degree considered (generic growth and deepening at deficient states).
    pub max_degree: usize,
    /// Cap on the number of P. Hall words evaluated at a deficient state.
    pub max_words: usize,
    /// Number of sampled states.
    pub samples: usize,
    /// Probe states used for the generic rank and the spanning brackets.
    pub probes: usize,
    pub seed: u64,
}

impl Default for AccessibilityOptions {
    fn default() -> Self {
        AccessibilityOptions {
            max_degree: 8,
            max_words: super::closure::DEEP_WORD_BUDGET,
            samples: 100_000,
            probes: 16,
            seed: 0,
        }
    }
}

impl AccessibilityOptions {
    /// The defaults for a system of `n` states ([`default_max_degree`]).
    pub fn for_states(n: usize) -> Self {
        AccessibilityOptions {
            max_degree: default_max_degree(n),
            ..Default::default()
        }
    }
}

/// At most this many states that the fast path leaves undecided are kept for the deep pass (the
/// rest are counted as undecided, which can only make the verdict `inconclusive`).
pub const DEEP_STATE_CAP: usize = 20_000;

/// The evidence of a sampled accessibility check.
#[derive(Clone, Debug)]
pub struct AccessibilityReport {
    /// The generic Lie algebra.
    pub closure: Closure,
    /// Sampled states (0 when the closure alone decided: generic rank below `n`).
    pub samples: usize,
    pub min_rank: usize,
    pub full_rank_count: usize,
    /// Highest bracket degree that was needed (the degree of the spanning brackets, or of the
    /// deep set where a state needed it).
    pub max_degree_needed: usize,
    /// Degree up to which brackets were generated.
    pub degree_generated: usize,
    pub words_generated: usize,
    /// The spanning brackets used on the fast path.
    pub spanning: Vec<Word>,
    /// Smallest normalised sigma_min seen, and where.
    pub min_sigma_min: f64,
    pub argmin_state: Vec<f64>,
    /// States decided by the fast path.
    pub fast_path: usize,
    /// States decided by the P. Hall basis up to the degree bound.
    pub deepened: usize,
    /// States still of deficient rank after deepening (or beyond [`DEEP_STATE_CAP`]).
    pub deficient: usize,
    /// A state of deficient rank, if any.
    pub deficient_state: Option<Vec<f64>>,
    /// The word budget cut the P. Hall basis at a deficient state.
    pub budget_hit: bool,
    /// States where a bracket value was not finite, the first of them and the bracket.
    pub nonfinite: usize,
    pub nonfinite_state: Option<Vec<f64>>,
    pub nonfinite_word: Option<String>,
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
    min_sigma: (f64, usize),
    fast: usize,
    undecided: Vec<usize>,
    overflow: usize,
    nonfinite: Option<usize>,
    nonfinite_count: usize,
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
/// other than the drift itself in order, then the drift `f0` only if still needed (the drift
/// varies with the state and is often nearly parallel to other brackets, which would make the
/// fast path's margin needlessly thin).
fn preferred_span(set: &BracketSet, c: &Closure, x: &[f64], n: usize) -> Option<Vec<usize>> {
    let mut order: Vec<usize> = (0..set.len())
        .filter(|&j| set.words[j] != Word::Gen(0))
        .collect();
    order.extend((0..set.len()).filter(|&j| set.words[j] == Word::Gen(0)));
    let k = set.len();
    let mut all = vec![0.0; n * k];
    let mut regs = Vec::new();
    set.eval_into(x, &mut regs, &mut all);
    if all.iter().any(|a| !a.is_finite()) {
        return None;
    }
    c.scaling.apply_block(&set.words, &mut all);
    normalize_columns(&mut all, n);
    let cols: Vec<f64> = order
        .iter()
        .flat_map(|&j| all[j * n..(j + 1) * n].iter().copied())
        .collect();
    let kept = greedy_span(&cols, n, k);
    (kept.len() == n).then(|| kept.into_iter().map(|i| order[i]).collect())
}

/// The accessibility rank over sampled states of the box `[low, high]`.
pub fn sampled_accessibility(
    generators: &[Field],
    low: &[f64],
    high: &[f64],
    opts: &AccessibilityOptions,
) -> AccessibilityReport {
    let n = low.len();
    let closure = grow(
        generators,
        low,
        high,
        &ClosureOptions {
            max_degree: opts.max_degree,
            probes: opts.probes,
            seed: opts.seed,
            ideal: false,
        },
    );
    let pool = BracketSet::new(generators, &closure.pool);
    let spanning_idx = if closure.generic_rank == n {
        closure
            .probes
            .iter()
            .find_map(|p| preferred_span(&pool, &closure, p, n))
    } else {
        None
    };
    let fast: Option<BracketSet> = spanning_idx.as_ref().map(|idx| {
        BracketSet::new(
            generators,
            &idx.iter()
                .map(|&j| pool.words[j].clone())
                .collect::<Vec<_>>(),
        )
    });
    let mut ranker = PointRanker::new(generators, closure, opts.max_words);
    let sampler = StateSampler::new(low, high, opts.seed);
    // A closed algebra of generic rank below n decides every state: nothing to sample.
    let samples =
        if ranker.closure.status == ClosureStatus::Closed && ranker.closure.generic_rank < n {
            0
        } else {
            opts.samples
        };
    let fast_degree = fast
        .as_ref()
        .map_or(0, |f| f.words.iter().map(Word::degree).max().unwrap_or(0));
    // per-entry scale factors of the fast set's columns
    let factors: Vec<f64> = fast.as_ref().map_or_else(Vec::new, |f| {
        f.words
            .iter()
            .flat_map(|w| {
                let c = ranker.closure.scaling.word_weight(w);
                ranker.closure.scaling.state.iter().map(move |s| c / s)
            })
            .collect()
    });

    let init = || Acc {
        full: 0,
        min_sigma: (f64::INFINITY, usize::MAX),
        fast: 0,
        undecided: Vec::new(),
        overflow: 0,
        nonfinite: None,
        nonfinite_count: 0,
    };
    let chunks = parallel::fold_chunks(samples, init, |acc: &mut Acc, i| {
        thread_local! {
            static WS: std::cell::RefCell<Scratch> = Default::default();
        }
        WS.with(|ws| {
            let (x, regs, cols, sw) = &mut *ws.borrow_mut();
            x.resize(n, 0.0);
            sampler.point_into(i, x);
            if let Some(f) = &fast {
                cols.resize(n * n, 0.0);
                f.eval_into(x, regs, cols);
                if cols.iter().any(|a| !a.is_finite()) {
                    acc.nonfinite_count += 1;
                    if acc.nonfinite.is_none_or(|d| i < d) {
                        acc.nonfinite = Some(i);
                    }
                    return;
                }
                cols.iter_mut().zip(&factors).for_each(|(a, f)| *a *= f);
                for c in cols.chunks_mut(n) {
                    if c.iter().map(|a| a * a).sum::<f64>().sqrt() <= ZERO_SCALED_TOL {
                        c.iter_mut().for_each(|a| *a = 0.0);
                    }
                }
                normalize_columns(cols, n);
                let s = sigma_min_square(cols, n, sw);
                if s > RANK_TOL {
                    acc.full += 1;
                    acc.fast += 1;
                    if lower(s, i, acc.min_sigma) {
                        acc.min_sigma = (s, i);
                    }
                    return;
                }
            }
            if acc.undecided.len() < DEEP_STATE_CAP {
                acc.undecided.push(i);
            } else {
                acc.overflow += 1;
            }
        });
    });
    let mut total = init();
    for c in chunks {
        total.full += c.full;
        total.fast += c.fast;
        total.overflow += c.overflow;
        total.nonfinite_count += c.nonfinite_count;
        if lower(c.min_sigma.0, c.min_sigma.1, total.min_sigma) {
            total.min_sigma = c.min_sigma;
        }
        total.undecided.extend(c.undecided);
        if let Some(d) = c.nonfinite {
            total.nonfinite = Some(total.nonfinite.map_or(d, |t: usize| t.min(d)));
        }
    }
    total.undecided.sort_unstable();
    let overflow = total.overflow + total.undecided.len().saturating_sub(DEEP_STATE_CAP);
    total.undecided.truncate(DEEP_STATE_CAP);

    // Deep pass at the states the fast path left undecided.
    let mut min_rank = if total.fast > 0 { n } else { usize::MAX };
    let mut max_degree = if total.fast > 0 { fast_degree } else { 0 };
    let (mut deepened, mut deficient) = (0, overflow);
    let mut deficient_state = None;
    let mut nonfinite_word = None;
    let mut budget_hit = false;
    if !total.undecided.is_empty() {
        ranker.prepare_deep();
        let ranks = parallel::map(total.undecided.len(), |k| {
            ranker.rank_at(&sampler.point(total.undecided[k]))
        });
        for (&i, r) in total.undecided.iter().zip(&ranks) {
            if let Some(w) = &r.nonfinite {
                total.nonfinite_count += 1;
                if total.nonfinite.is_none_or(|d| i < d) {
                    total.nonfinite = Some(i);
                    nonfinite_word = Some(w.clone());
                }
                continue;
            }
            budget_hit |= r.budget_hit;
            min_rank = min_rank.min(r.rank);
            max_degree = max_degree.max(r.degree);
            let s = if r.rank == n {
                r.sigma_min
            } else {
                r.largest_rejected
            };
            if lower(s, i, total.min_sigma) {
                total.min_sigma = (s, i);
            }
            if r.rank == n {
                total.full += 1;
                deepened += 1;
            } else {
                deficient += 1;
                if deficient_state.is_none() {
                    deficient_state = Some(sampler.point(i));
                }
            }
        }
    }
    if overflow > 0 {
        min_rank = min_rank.min(n.saturating_sub(1));
    }
    if nonfinite_word.is_none() && total.nonfinite.is_some() {
        nonfinite_word = fast.as_ref().and_then(|f| {
            let v = f.eval(&sampler.point(total.nonfinite.unwrap_or(0)));
            v.iter()
                .position(|c| c.iter().any(|a| !a.is_finite()))
                .map(|k| f.words[k].to_string())
        });
    }
    let closure = ranker.closure;
    AccessibilityReport {
        samples,
        min_rank: if samples == 0 {
            closure.generic_rank
        } else if min_rank == usize::MAX {
            0
        } else {
            min_rank
        },
        full_rank_count: total.full,
        max_degree_needed: if samples == 0 {
            closure.degree
        } else {
            max_degree
        },
        degree_generated: closure.degree,
        words_generated: closure.pool.len(),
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
        deepened,
        deficient,
        deficient_state,
        budget_hit,
        nonfinite: total.nonfinite_count,
        nonfinite_state: total.nonfinite.map(|i| sampler.point(i)),
        nonfinite_word,
        closure,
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
