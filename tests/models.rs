//! The paper's system is defined twice, in Rust and as a model file: both paths must agree, in
//! the dynamics and in the derived brackets.

use nlcheck::lie::{BracketSet, hall_basis};
use nlcheck::model_file;
use nlcheck::models::x4_flyer::{AUGMENTED_INPUTS, AUGMENTED_STATES, Augmented};
use nlcheck::rng::Rng;
use nlcheck::system::{Dynamics, System};

#[test]
fn x4_model_file_equals_the_rust_model() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("models/x4-augmented.toml");
    let file = model_file::load(&path)
        .expect("the shipped model loads")
        .system;
    let rust = System::from_dynamics(
        "x4",
        &AUGMENTED_STATES,
        &AUGMENTED_INPUTS,
        &Augmented::default(),
    );
    assert_eq!(file.states, rust.states);
    assert_eq!(file.inputs, rust.inputs);
    let words = hall_basis(3, 4);
    let bf = BracketSet::new(&file.control_affine().unwrap().generators(), &words);
    let br = BracketSet::new(&rust.control_affine().unwrap().generators(), &words);
    let mut rng = Rng::new(11, 0);
    for _ in 0..200 {
        let x: Vec<f64> = (0..6).map(|_| rng.range(-3.0, 3.0)).collect();
        let u: Vec<f64> = (0..2).map(|_| rng.range(-3.0, 3.0)).collect();
        let (ff, fr) = (file.eval(&x, &u), rust.eval(&x, &u));
        for (a, b) in ff.iter().zip(&fr) {
            assert!(
                (a - b).abs() <= 1e-14 * (1.0 + a.abs()),
                "dynamics differ at {x:?}: {a} vs {b}"
            );
        }
        for (va, vb) in bf.eval(&x).iter().zip(br.eval(&x)) {
            for (a, b) in va.iter().zip(&vb) {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
                    "brackets differ at {x:?}"
                );
            }
        }
    }
}
