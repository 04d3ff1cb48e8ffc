//! Per-state cost of the sampled accessibility rank on system (3) (the paper's flyer): the
//! figure behind the README's performance table; and the whole generic-closure check of the
//! 10-state chained form (degree-9 brackets).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nlcheck::expr::Expr;
use nlcheck::lie::{AccessibilityOptions, sampled_accessibility};
use nlcheck::models::x4_flyer::{AUGMENTED_INPUTS, AUGMENTED_STATES, Augmented};
use nlcheck::system::System;

/// The chained form x1' = u1, x2' = u2, x_k' = x_(k-1) u1: generators (f0 = 0, f1, f2).
fn chained(n: usize) -> Vec<Vec<Expr>> {
    let mut f1 = vec![Expr::cst(1.0), Expr::zero()];
    f1.extend((3..=n).map(|k| Expr::var(k - 2)));
    let mut f2 = vec![Expr::zero(), Expr::cst(1.0)];
    f2.extend((3..=n).map(|_| Expr::zero()));
    vec![vec![Expr::zero(); n], f1, f2]
}

fn bench(c: &mut Criterion) {
    let sys = System::from_dynamics(
        "x4",
        &AUGMENTED_STATES,
        &AUGMENTED_INPUTS,
        &Augmented::default(),
    );
    let gens = sys.control_affine().expect("affine").generators();
    let low = vec![-10.0, -10.0, -10.0, -10.0, -50.0, -std::f64::consts::PI];
    let high: Vec<f64> = low.iter().map(|v: &f64| -v).collect();
    let mut g = c.benchmark_group("accessibility");
    for samples in [1_000usize, 100_000, 1_000_000] {
        let opts = AccessibilityOptions {
            samples,
            max_degree: 6,
            ..Default::default()
        };
        g.throughput(Throughput::Elements(samples as u64));
        g.sample_size(10);
        g.bench_function(format!("x4-augmented/{samples}-states"), |b| {
            b.iter(|| sampled_accessibility(&gens, &low, &high, &opts))
        });
    }
    let n = 10;
    let cg = chained(n);
    for samples in [1_000usize, 100_000] {
        let opts = AccessibilityOptions {
            samples,
            ..AccessibilityOptions::for_states(n)
        };
        g.throughput(Throughput::Elements(samples as u64));
        g.bench_function(format!("chained-10/{samples}-states"), |b| {
            b.iter(|| sampled_accessibility(&cg, &[-1.0; 10], &[1.0; 10], &opts))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
