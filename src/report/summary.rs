//! The few lines `verify` prints on stdout at the end of a run, as `cargo test` does: one line
//! per claim that did not hold (its id, verdict and the one-line correction or reason), the
//! counts, the folder written and the wall time.

use std::path::Path;
use std::time::Duration;

use crate::results::{RunResults, Verdict};

/// The end-of-run summary (several lines, each ending in a newline).
pub fn summary(r: &RunResults, out_dir: &Path, wall: Duration) -> String {
    let mut s = String::new();
    for c in r.claims.iter().filter(|c| c.verdict != Verdict::Holds) {
        let reason = super::doc::reason(c)
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        s += &format!("{:<12} {}: {reason}\n", c.verdict.as_str(), c.id);
    }
    s += &format!("{}: {}\n", r.subject, super::doc::verdict_sentence(r));
    s += &format!(
        "report written to {} (report.pdf, report.md, results.json, {} figures) in {}\n",
        out_dir.display(),
        r.figures.len(),
        wall_time(wall)
    );
    s
}

/// `9.3 s`, `2 min 05 s`.
pub fn wall_time(d: Duration) -> String {
    let t = d.as_secs_f64();
    if t < 60.0 {
        format!("{t:.1} s")
    } else {
        let m = (t / 60.0).floor();
        format!("{m:.0} min {:02.0} s", (t - 60.0 * m).floor())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn times_read_naturally() {
        assert_eq!(wall_time(Duration::from_millis(9340)), "9.3 s");
        assert_eq!(wall_time(Duration::from_secs(125)), "2 min 05 s");
    }
}
