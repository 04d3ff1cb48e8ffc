//! `verify`: check a paper's claims, or any model file, and write the report.
//!
//! Exit status: 0 when the run completed (whatever the verdicts), 2 for bad input (a model
//! file, an option, a point), 1 for an internal failure.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Parser;
use nlcheck::config::RunConfig;

/// Where the report goes unless `--out` says otherwise.
const DEFAULT_OUT: &str = "reports";

/// Checks the claims of a nonlinear-control paper by computation (Lie brackets, STLC,
/// Brockett's condition, averaging, SDP Lyapunov certificates, flatness) and writes
/// results.json, report.md, report.pdf and figures.
#[derive(Parser, Debug)]
#[command(name = "verify", version, about, long_about = None)]
struct Cli {
    /// Output folder.
    #[arg(long, value_name = "DIR", default_value = DEFAULT_OUT)]
    out: PathBuf,
    /// CI-sized sample counts and grids (the verdicts do not change, the evidence thins).
    #[arg(long)]
    quick: bool,
    /// Seed of every random choice; the same seed gives byte-identical results.json.
    #[arg(long, value_name = "N", default_value_t = 0)]
    seed: u64,
    /// Analyse the system of a TOML model file (spec/model-format.md) instead of the paper.
    #[arg(long, value_name = "FILE.toml")]
    model: Option<PathBuf>,
    /// Number of sampled states for the sampled checks [default: 100000, 10000 with --quick].
    #[arg(long, value_name = "N")]
    samples: Option<usize>,
    /// Highest Lie bracket degree of the bracket checks [default: max(n + 1, 8) for n states].
    #[arg(long, value_name = "N")]
    max_degree: Option<usize>,
}

fn command_line(cli: &Cli) -> String {
    let mut s = String::from("cargo run --release --bin verify --");
    if let Some(m) = &cli.model {
        s += &format!(" --model {}", m.display());
    }
    if cli.quick {
        s += " --quick";
    }
    s += &format!(" --seed {}", cli.seed);
    if let Some(n) = cli.samples {
        s += &format!(" --samples {n}");
    }
    if let Some(d) = cli.max_degree {
        s += &format!(" --max-degree {d}");
    }
    if cli.out != std::path::Path::new(DEFAULT_OUT) {
        s += &format!(" --out {}", cli.out.display());
    }
    s
}

fn run(cli: &Cli) -> nlcheck::Result<()> {
    let samples = cli
        .samples
        .unwrap_or(if cli.quick { 10_000 } else { 100_000 });
    if samples == 0 {
        return Err(nlcheck::Error::Input("--samples must be at least 1".into()));
    }
    if cli.max_degree == Some(0) {
        return Err(nlcheck::Error::Input(
            "--max-degree must be at least 1".into(),
        ));
    }
    let cfg = RunConfig {
        seed: cli.seed,
        quick: cli.quick,
        samples,
        progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
        max_degree: cli.max_degree,
    };
    let mut results = match &cli.model {
        Some(path) => {
            let model = nlcheck::model_file::load(path)?;
            nlcheck::generic::verify_model(&model, &cfg)?
        }
        None => nlcheck::paper::verify(&cfg)?,
    };
    results.command = command_line(cli);
    nlcheck::report::write_outputs(&results, &cli.out)
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match std::panic::catch_unwind(|| run(&cli)) {
        Ok(Ok(())) => ExitCode::SUCCESS,
        Ok(Err(e)) => {
            eprintln!("verify: {e}");
            ExitCode::from(e.exit_code())
        }
        Err(_) => {
            eprintln!(
                "verify: internal error (a panic); please report it with the command line above"
            );
            ExitCode::from(1)
        }
    }
}
