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

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn every_run_ends_with_a_summary_on_stdout() {
    let out = tmp("summary");
    let o = verify(&[
        "--model",
        "models/unicycle.toml",
        "--quick",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s = stdout(&o);
    let r = results(&out);
    // one line per claim that does not hold, with its id; then the counts, the folder, the time
    let not_holding: Vec<(String, String)> = verdicts(&r)
        .into_iter()
        .filter(|(_, v)| v != "holds")
        .collect();
    assert!(!not_holding.is_empty());
    let lines: Vec<&str> = s.lines().collect();
    assert_eq!(lines.len(), not_holding.len() + 2, "{s}");
    for ((id, v), line) in not_holding.iter().zip(&lines) {
        assert!(
            line.starts_with(v.as_str()) && line.contains(&format!(" {id}: ")),
            "{line}"
        );
    }
    let n = |v: &str| verdicts(&r).iter().filter(|(_, x)| x == v).count();
    let counts = format!(
        "unicycle: {} claims: {} hold, {} fail, {} inconclusive",
        verdicts(&r).len(),
        n("holds"),
        n("fails"),
        n("inconclusive")
    );
    assert!(lines[lines.len() - 2].starts_with(&counts), "{s}");
    let last = lines[lines.len() - 1];
    assert!(
        last.starts_with(&format!("report written to {}", out.display())) && last.ends_with(" s"),
        "{last}"
    );
    // no progress on stdout (and none on stderr either: it is not a terminal here)
    assert!(!s.contains('\r') && stderr(&o).is_empty(), "{}", stderr(&o));

    // --quiet: nothing; --json: results.json itself
    let q = verify(&[
        "--model",
        "models/double-integrator.toml",
        "--quick",
        "--quiet",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(q.status.code(), Some(0));
    assert!(q.stdout.is_empty(), "{}", stdout(&q));
    let j = verify(&[
        "--model",
        "models/double-integrator.toml",
        "--quick",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(j.status.code(), Some(0));
    assert_eq!(j.stdout, std::fs::read(out.join("results.json")).unwrap());
    assert_eq!(results(&out)["subject"], "double-integrator");
    let both = verify(&["--quiet", "--json"]);
    assert_eq!(both.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&out);
}

/// Entries of `dir` whose names start with `.` (staging folders left behind).
fn hidden_entries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn output_paths_that_cannot_be_written_exit_two_naming_the_path() {
    let base = tmp("paths");
    std::fs::create_dir_all(&base).unwrap();
    let file = base.join("a-file");
    std::fs::write(&file, "x").unwrap();
    // a file where the folder should be, or where its parent should be: refused before the run
    for out in [file.clone(), file.join("sub")] {
        let o = verify(&[
            "--model",
            "models/unicycle.toml",
            "--quick",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(file.to_str().unwrap()) && stderr(&o).contains("not a folder"),
            "{}",
            stderr(&o)
        );
        assert!(o.stdout.is_empty());
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
    // a place nobody can write, root included
    let o = verify(&[
        "--model",
        "models/double-integrator.toml",
        "--quick",
        "--out",
        "/proc/nlcheck-nope",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("/proc/"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&base);
}

/// Runs `verify ARGS` under a file-size limit of `kib` KiB, with SIGXFSZ ignored so that a
/// write beyond it fails with EFBIG ("file too large"), as a full disk fails a write.
fn verify_with_file_limit(kib: u32, args: &[&str]) -> Output {
    let quoted: Vec<String> = args.iter().map(|a| format!("'{a}'")).collect();
    Command::new("bash")
        .arg("-c")
        .arg(format!(
            "ulimit -f {kib} && trap '' XFSZ && exec '{}' {}",
            env!("CARGO_BIN_EXE_verify"),
            quoted.join(" ")
        ))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run bash")
}

#[test]
fn a_failed_write_leaves_the_previous_report_intact() {
    let base = tmp("intact");
    let out = base.join("report");
    let run = |seed: &str| {
        [
            "--model",
            "models/double-integrator.toml",
            "--quick",
            "--seed",
            seed,
            "--out",
            out.to_str().unwrap(),
        ]
        .map(String::from)
    };
    let a: Vec<String> = run("1").to_vec();
    let o = verify(&a.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let before: Vec<(PathBuf, Vec<u8>)> = ["results.json", "report.md", "report.pdf"]
        .iter()
        .map(|f| (out.join(f), std::fs::read(out.join(f)).unwrap()))
        .collect();
    let figures_before = std::fs::read_dir(out.join("figures")).unwrap().count();
    assert!(
        before.iter().any(|(_, b)| b.len() > 32 * 1024),
        "some output must exceed the file-size limit below"
    );
    // "disk full": a 32 KiB file-size limit, which stops root as well
    let b: Vec<String> = run("2").to_vec();
    let o = verify_with_file_limit(32, &b.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("cannot write") && err.contains(base.to_str().unwrap()),
        "{err}"
    );
    let unchanged = |what: &str| {
        for (p, bytes) in &before {
            assert!(
                &std::fs::read(p).unwrap() == bytes,
                "{what}: {} changed",
                p.display()
            );
        }
        assert_eq!(
            std::fs::read_dir(out.join("figures")).unwrap().count(),
            figures_before
        );
        assert!(
            hidden_entries(&base).is_empty(),
            "{what}: staging left behind"
        );
    };
    unchanged("file-size limit");
    // a read-only folder: permission bits do not stop root, so this part needs another user
    use std::os::unix::fs::{MetadataExt, PermissionsExt};
    let root = std::fs::metadata("/proc/self").unwrap().uid() == 0;
    if root {
        eprintln!("skipped the read-only folder case: running as root, which writes anyway");
    } else {
        std::fs::set_permissions(&base, std::fs::Permissions::from_mode(0o555)).unwrap();
        let o = verify(&b.iter().map(String::as_str).collect::<Vec<_>>());
        std::fs::set_permissions(&base, std::fs::Permissions::from_mode(0o755)).unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(base.to_str().unwrap()),
            "{}",
            stderr(&o)
        );
        unchanged("read-only folder");
    }
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn merged_shards_give_the_unsplit_run_byte_for_byte() {
    let base = tmp("shards");
    let out = base.join("report");
    let parts = base.join("parts");
    let out_s = out.to_str().unwrap();
    let o = verify(&["--quick", "--seed", "3", "--out", out_s]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let single = base.join("single");
    std::fs::rename(&out, &single).unwrap();
    let n = 3;
    let mut files = vec![];
    for k in 0..n {
        let shard = format!("{k}/{n}");
        let o = verify(&[
            "--quick",
            "--seed",
            "3",
            "--shard",
            &shard,
            "--out",
            parts.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let f = parts.join(format!("shard-{k}-of-{n}.json"));
        let part: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
        assert_eq!(part["shard"]["k"], k);
        assert_eq!(part["run"]["config"]["seed"], 3);
        let tv = part["sweeps"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["id"] == "gain-region.tv/grids")
            .expect("the paper's gain-region.tv sweep is sharded");
        let cells = tv["cells"].as_u64().unwrap() as usize;
        assert_eq!(tv["computed"], (k..cells).step_by(n).count());
        files.push(f.to_str().unwrap().to_string());
    }
    assert!(!out.exists(), "a shard run writes no report");
    // in any order of the parts
    let mut args = vec![
        "merge",
        files[2].as_str(),
        files[0].as_str(),
        files[1].as_str(),
    ];
    args.extend(["--out", out_s]);
    let o = verify(&args);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for f in ["results.json", "report.md", "report.pdf"] {
        assert!(
            std::fs::read(out.join(f)).unwrap() == std::fs::read(single.join(f)).unwrap(),
            "{f} of the merged run differs from the unsplit run"
        );
    }
    assert!(stdout(&o).contains("x4-bidirectional-flyer: "));
    // parts that do not make a run are refused, naming what is wrong
    let o = verify(&[
        "merge",
        files[0].as_str(),
        files[1].as_str(),
        "--out",
        out_s,
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("missing: 2/3"), "{}", stderr(&o));
    let o = verify(&[
        "merge",
        files[0].as_str(),
        files[1].as_str(),
        files[1].as_str(),
        "--out",
        out_s,
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("given twice"), "{}", stderr(&o));
    // a part of another run (here: another seed) does not belong
    let mut p0: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&files[0]).unwrap()).unwrap();
    p0["run"]["config"]["seed"] = 4.into();
    let f4 = base.join("other-seed.json");
    std::fs::write(&f4, serde_json::to_string(&p0).unwrap()).unwrap();
    let o = verify(&[
        "merge",
        f4.to_str().unwrap(),
        files[1].as_str(),
        files[2].as_str(),
        "--out",
        out_s,
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("different runs"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&base);
}
