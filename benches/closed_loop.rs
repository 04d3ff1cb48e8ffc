//! The paper's loop (3)+(5) from its model file (models/x4-tv-loop.toml, compiled tape)
//! against the hand-written Rust law: one period at eps = 0.1 (target: within 3x of the Rust
//! law), and the Floquet multipliers of a 6-state periodic loop (target: under 1 ms).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::SVector;
use nlcheck::analyses::periodic::floquet_at;
use nlcheck::closed_loop::ClosedLoop;
use nlcheck::model_file::load;
use nlcheck::models::x4_flyer::{X4Params, tv_law::TvLaw};
use nlcheck::sim::{Method, Options, solve_final};

fn x4_file() -> ClosedLoop {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/x4-tv-loop.toml");
    ClosedLoop::from_model(&load(&p).expect("model")).expect("version 2")
}

fn one_period(c: &mut Criterion) {
    let law = TvLaw {
        params: X4Params::default(),
        k1: 2.0,
        k2: 2.0,
        eps: 0.1,
    };
    let cl = x4_file();
    let x0 = SVector::<f64, 6>::new(0.3, -0.2, 0.5, 0.1, 0.2, 0.4);
    let o = Options {
        method: Method::Dop853,
        rtol: 1e-9,
        atol: 1e-12,
        ..Default::default()
    };
    c.bench_function("x4 loop one period eps=0.1 dop853: Rust law", |b| {
        b.iter(|| {
            solve_final(
                |t, x: &SVector<f64, 6>| law.closed_loop(t, x),
                0.0,
                black_box(x0),
                law.period(),
                &o,
            )
            .unwrap()
        })
    });
    let p = cl.nominal.clone();
    let period = cl.period_at(&p).unwrap();
    c.bench_function("x4 loop one period eps=0.1 dop853: model-file tape", |b| {
        let (mut regs, mut out) = (Vec::new(), [0.0; 6]);
        b.iter(|| {
            solve_final(
                |t, x: &SVector<f64, 6>| {
                    cl.eval_f64(x.as_slice(), t, &p, &mut regs, &mut out);
                    SVector::<f64, 6>::from_column_slice(&out)
                },
                0.0,
                black_box(x0),
                period,
                &o,
            )
            .unwrap()
        })
    });
}

/// Three coupled damped Mathieu oscillators (6 states, smooth, period 2 pi).
fn floquet(c: &mut Criterion) {
    let cl = nlcheck::closed_loop::coupled_mathieu3();
    c.bench_function("floquet multipliers 6-state periodic loop", |b| {
        b.iter(|| floquet_at(black_box(&cl), &[]).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = one_period, floquet
}
criterion_main!(benches);
