//! Region of attraction of the reversed Van der Pol oscillator with the quadratic V of its
//! linearization and multiplier degree 4: solve time, validation time and level found (printed
//! once before the timed runs), then criterion timings of the whole validated computation
//! (Drake's RegionOfAttraction with Clarabel, fixed V, takes 7.4 ms per call on this kind of
//! machine, unvalidated), of the degree-6 V search (target: under 2 s), and of the linear
//! certificate of the averaged system (9).

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use nlcheck::lyapunov::exact::Q;
use nlcheck::lyapunov::linear;
use nlcheck::lyapunov::poly::Poly;
use nlcheck::lyapunov::roa::{self, LevelOutcome};

fn q(v: i64) -> Q {
    Q::from_integer(v.into())
}

fn vdp() -> (Vec<Poly>, Poly) {
    let mut f1 = Poly::zero(2);
    f1.add_term(vec![0, 1], q(-1));
    let mut f2 = Poly::zero(2);
    f2.add_term(vec![1, 0], q(1));
    f2.add_term(vec![0, 1], q(-1));
    f2.add_term(vec![2, 1], q(1));
    let mut v = Poly::zero(2);
    v.add_term(vec![2, 0], Q::new(3.into(), 2.into()));
    v.add_term(vec![1, 1], q(-1));
    v.add_term(vec![0, 2], q(1));
    (vec![f1, f2], v)
}

fn bench(c: &mut Criterion) {
    let (f, v) = vdp();
    if let Ok(LevelOutcome::Validated(cert)) = roa::max_level(&f, &v, 4) {
        eprintln!(
            "vdp-reversed, quadratic V, multiplier degree 4: level {} (solver {}), solve {:.4} s, validation {:.4} s, Gram sizes {:?}",
            cert.level_f64,
            cert.solver_level,
            cert.timing.solve,
            cert.timing.validate,
            cert.gram_sizes
        );
    }
    let mut g = c.benchmark_group("lyapunov");
    g.sample_size(20);
    g.bench_function("roa/vdp-reversed/quadratic-V/multiplier-4", |b| {
        b.iter(|| roa::max_level(&f, &v, 4))
    });
    // The V search of degree 6 (continued from degrees 2 and 4), multipliers of degree 6.
    if let Ok(Ok(gr)) = nlcheck::lyapunov::grow::grow(&f, 6, 6, roa::SEARCH_ITERATIONS) {
        eprintln!(
            "vdp-reversed, searched V of degree 6: certified area {:.4} ({}), {} validated steps; {}",
            gr.volume.value,
            gr.volume.method,
            gr.history.len(),
            gr.stop
        );
    }
    g.sample_size(10);
    g.bench_function("roa/vdp-reversed/search-degree-6/multiplier-6", |b| {
        b.iter(|| nlcheck::lyapunov::grow::grow(&f, 6, 6, roa::SEARCH_ITERATIONS))
    });
    g.sample_size(20);
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            0., 1., 0., 0., -2., -2., 0., 0., 0., 0., 0., 1., 0., 0., -2., -2.,
        ],
    );
    g.bench_function("linear/averaged-9/certify", |b| {
        b.iter(|| linear::certify(&a, 0.0))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
