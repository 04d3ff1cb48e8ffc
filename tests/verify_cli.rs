//! The `verify` binary end to end: exit statuses, outputs, determinism, and the generic checks
//! on textbook model files with known answers.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn verify(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_verify"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run verify")
}

fn tmp(name: &str) -> PathBuf {
    let p = std::env::temp_dir().join(format!("nlcheck-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    p
}

fn results(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).expect("results.json"))
        .expect("json")
}

fn verdicts(r: &serde_json::Value) -> Vec<(String, String)> {
    r["claims"]
        .as_array()
        .expect("claims")
        .iter()
        .map(|c| {
            (
                c["id"].as_str().unwrap().to_string(),
                c["verdict"].as_str().unwrap().to_string(),
            )
        })
        .collect()
}

fn verdict(r: &serde_json::Value, id: &str) -> String {
    verdicts(r)
        .into_iter()
        .find(|(i, _)| i == id)
        .unwrap_or_else(|| panic!("claim {id} missing"))
        .1
}

/// `verify --model FILE --quick` into a fresh folder: exit 0, then its results.json (the folder
/// is removed).
fn run_model(model: &str, name: &str) -> serde_json::Value {
    let out = tmp(name);
    let o = verify(&["--model", model, "--quick", "--out", out.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{model}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = results(&out);
    let _ = std::fs::remove_dir_all(&out);
    r
}

#[test]
fn help_exits_zero_and_unknown_option_exits_two() {
    let h = verify(&["--help"]);
    assert_eq!(h.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&h.stdout).contains("--model"));
    let bad = verify(&["--no-such-option"]);
    assert_eq!(bad.status.code(), Some(2));
    let bad = verify(&["--seed", "minus-one"]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn unicycle_gets_its_textbook_verdicts() {
    let r = run_model("models/unicycle.toml", "unicycle");
    assert_eq!(r["subject"], "unicycle");
    assert_eq!(r["schema"], 1);
    // Bloch, Nonholonomic Mechanics and Control: accessible everywhere, STLC (driftless, Chow),
    // linearization uncontrollable, Brockett's condition fails.
    assert_eq!(verdict(&r, "accessibility"), "holds");
    assert_eq!(verdict(&r, "accessibility.equilibrium"), "holds");
    assert_eq!(verdict(&r, "linearization.controllable"), "fails");
    assert_eq!(verdict(&r, "stlc"), "holds");
    assert_eq!(verdict(&r, "brockett"), "fails");
    let acc = &r["claims"][0]["evidence"];
    for key in ["samples", "min_rank", "full_rank_fraction", "max_depth"] {
        assert!(acc.get(key).is_some(), "accessibility evidence lacks {key}");
    }
}

#[test]
fn double_integrator_is_linearly_controllable() {
    let r = run_model("models/double-integrator.toml", "dint");
    assert_eq!(verdict(&r, "linearization.controllable"), "holds");
    assert_eq!(verdict(&r, "stlc"), "holds");
    assert_eq!(verdict(&r, "brockett"), "holds");
}

#[test]
fn bad_model_files_exit_two_and_write_nothing() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/bad");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .expect("fixtures")
        .map(|e| e.expect("entry").path())
        .collect();
    files.sort();
    assert!(files.len() >= 10);
    for f in files {
        let out = tmp("bad");
        let o = verify(&[
            "--model",
            f.to_str().unwrap(),
            "--quick",
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{}: {err}", f.display());
        assert!(
            err.contains(f.file_name().unwrap().to_str().unwrap()),
            "{}: message must name the file: {err}",
            f.display()
        );
        assert!(!out.exists(), "{}: no output may be written", f.display());
    }
}

#[test]
fn missing_model_file_exits_two() {
    let o = verify(&[
        "--model",
        "models/no-such-file.toml",
        "--quick",
        "--out",
        tmp("missing").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no-such-file.toml"));
}

#[test]
fn same_seed_gives_the_same_bytes() {
    let (a, b) = (tmp("det-a"), tmp("det-b"));
    for d in [&a, &b] {
        let o = verify(&[
            "--model",
            "models/x4-augmented.toml",
            "--quick",
            "--seed",
            "7",
            "--out",
            d.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0));
    }
    let ra = std::fs::read(a.join("results.json")).unwrap();
    let rb = std::fs::read(b.join("results.json")).unwrap();
    assert!(
        ra == rb,
        "results.json differs between two runs with the same seed"
    );
    assert!(results(&a)["seed"] == 7);
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn paper_run_gives_every_claim_a_verdict() {
    let out = tmp("paper");
    let o = verify(&["--quick", "--out", out.to_str().unwrap()]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r = results(&out);
    assert_eq!(r["subject"], "x4-bidirectional-flyer");
    // every id of spec/claims.md
    let ids = [
        "lie.brackets",
        "lie.rank",
        "lie.stlc",
        "brockett.not-stabilizable",
        "brockett.witness",
        "tv.continuous",
        "tv.linearization",
        "tv.decomposition",
        "tv.homogeneous",
        "tv.zero-mean",
        "tv.averaged",
        "tv.averaged-hurwitz",
        "tv.stabilizes",
        "flat.jacobian",
        "flat.invertible",
        "flat.inverse",
        "flat.reference-inputs",
        "flat.tracking-stable",
        "flat.yaw-reference",
        "plan.boundary",
        "plan.regular",
    ];
    let got: Vec<String> = verdicts(&r)
        .into_iter()
        .map(|(i, v)| {
            assert!(
                ["holds", "fails", "inconclusive"].contains(&v.as_str()),
                "{i}: {v}"
            );
            i
        })
        .collect();
    for id in ids {
        assert!(
            got.iter().any(|g| g == id),
            "claim {id} missing from results.json"
        );
    }
    for c in r["claims"].as_array().unwrap() {
        if c["verdict"] == "fails" {
            assert!(
                c["correction"].is_string(),
                "{}: a failed claim carries its correction",
                c["id"]
            );
        }
    }
    for key in ["samples", "min_rank", "min_sigma_min"] {
        assert!(
            r["claims"][1]["evidence"].get(key).is_some(),
            "lie.rank evidence lacks {key}"
        );
    }
    assert!(out.join("report.pdf").exists() && out.join("report.md").exists());
    let _ = std::fs::remove_dir_all(&out);
}
