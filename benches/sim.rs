//! One period of the full closed loop (3)+(5) at eps = 0.1 (the reference: scipy's
//! solve_ivp DOP853, rtol 1e-9, atol 1e-12, about 3 ms).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::SVector;
use nlcheck::models::x4_flyer::{X4Params, tv_law::TvLaw};
use nlcheck::sim::{Method, Options, solve_final};
use std::hint::black_box;

fn one_period(c: &mut Criterion) {
    let law = TvLaw {
        params: X4Params::default(),
        k1: 2.0,
        k2: 2.0,
        eps: 0.1,
    };
    let x0 = SVector::<f64, 6>::new(0.3, -0.2, 0.5, 0.1, 0.2, 0.4);
    for (name, method) in [("dop853", Method::Dop853), ("dopri5", Method::Dopri5)] {
        let o = Options {
            method,
            rtol: 1e-9,
            atol: 1e-12,
            ..Default::default()
        };
        c.bench_function(
            &format!("full loop one period eps=0.1 {name} rtol1e-9 atol1e-12"),
            |b| {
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
            },
        );
    }
    c.bench_function("closed-loop field evaluation", |b| {
        b.iter(|| law.closed_loop(black_box(0.123), &black_box(x0)))
    });
}

criterion_group!(benches, one_period);
criterion_main!(benches);
