//! Flat inversion at one output jet (PVTOL, 6 states, order 4: a 10 x 10 Newton solve), and a
//! whole model-file run with `[flat]`, `[reference]` and `[tracking]` (the chain file, quick).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

use nlcheck::config::RunConfig;
use nlcheck::flat::inversion::Prolongation;
use nlcheck::generic::verify_model;
use nlcheck::model_file::load;
use nlcheck::rng::Rng;

fn bench_inversion(c: &mut Criterion) {
    let model = load(std::path::Path::new("models/pvtol-flat.toml")).expect("model");
    let spec = model.flat.as_ref().expect("[flat]");
    let p = Prolongation::new(&model.system, &spec.flat.outputs, 0).expect("prolongation");
    let mut rng = Rng::new(7, 0);
    let z = p.random_unknowns(&model.system, &mut rng);
    let jet = p.forward(&z);
    // A warm start 1 % off, as along a reference (continuation from the previous time).
    let start: Vec<f64> = z.iter().map(|v| v * 1.01 + 1e-3).collect();
    c.bench_function("flat_inversion_pvtol_one_jet", |b| {
        b.iter(|| {
            p.solve(black_box(&jet), black_box(&start))
                .expect("converges")
        })
    });
}

fn bench_model_run(c: &mut Criterion) {
    let model = load(std::path::Path::new("models/chain-flat.toml")).expect("model");
    let cfg = RunConfig {
        quick: true,
        samples: 200,
        ..RunConfig::default()
    };
    let mut g = c.benchmark_group("flat_model_run");
    g.sample_size(10);
    g.bench_function("chain_flat_reference_tracking", |b| {
        b.iter(|| verify_model(black_box(&model), &cfg).expect("run"))
    });
    g.finish();
}

criterion_group!(benches, bench_inversion, bench_model_run);
criterion_main!(benches);
