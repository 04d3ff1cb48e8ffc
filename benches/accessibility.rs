//! Per-state cost of the sampled accessibility rank on system (3) (the paper's flyer): the
//! figure behind the README's performance table.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use nlcheck::lie::{AccessibilityOptions, sampled_accessibility};
use nlcheck::models::x4_flyer::{AUGMENTED_INPUTS, AUGMENTED_STATES, Augmented};
use nlcheck::system::System;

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
    for samples in [1_000usize, 100_000] {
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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
