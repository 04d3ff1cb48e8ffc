//! Deterministic data parallelism on std threads: results come back in index order, so a
//! reduction over them gives the same bytes whatever the number of threads.

/// Number of worker threads (the machine's cores, at most 16).
pub fn threads() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
        .min(16)
}

/// `(0..n).map(f)` computed on all cores, in order.
pub fn map<T, F>(n: usize, f: F) -> Vec<T>
where
    T: Send,
    F: Fn(usize) -> T + Sync,
{
    let t = threads().min(n.max(1));
    if t <= 1 || n < 2 {
        return (0..n).map(f).collect();
    }
    let chunk = n.div_ceil(t);
    let f = &f;
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..t)
            .map(|k| {
                let lo = (k * chunk).min(n);
                let hi = ((k + 1) * chunk).min(n);
                s.spawn(move || (lo..hi).map(f).collect::<Vec<T>>())
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().expect("worker thread panicked"))
            .collect()
    })
}

/// Process `0..n` in contiguous chunks, one per thread, and return one accumulator per chunk in
/// order: `init()` then `step(&mut acc, i)` for each `i` of the chunk. Chunk boundaries depend on
/// the thread count, so `step` must be order-insensitive in its result (a min with ties broken
/// by index, a count, a sum of integers) for the outcome to be deterministic.
pub fn fold_chunks<A, I, S>(n: usize, init: I, step: S) -> Vec<A>
where
    A: Send,
    I: Fn() -> A + Sync,
    S: Fn(&mut A, usize) + Sync,
{
    let t = threads().min(n.max(1));
    let chunk = n.div_ceil(t.max(1)).max(1);
    let (init, step) = (&init, &step);
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..t)
            .map(|k| {
                let lo = (k * chunk).min(n);
                let hi = ((k + 1) * chunk).min(n);
                s.spawn(move || {
                    let mut acc = init();
                    for i in lo..hi {
                        step(&mut acc, i);
                    }
                    acc
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("worker thread panicked"))
            .collect()
    })
}
