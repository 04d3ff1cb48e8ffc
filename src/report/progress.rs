//! A progress bar on stderr: counts, rate and ETA, drawn only when asked for and when stderr is
//! a terminal (so CI logs and redirected runs stay quiet).
//!
//! ```
//! use nlcheck::report::progress::Progress;
//! let p = Progress::new("sampling states", 1000, false); // disabled: draws nothing
//! for _ in 0..10 { p.inc(100); }
//! p.finish();
//! ```
//!
//! `Progress` is `Sync` (atomics and a mutex), so it can be shared by reference with the
//! workers of [`crate::parallel`].

use std::io::{IsTerminal, Write};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Redraw at most this often: a faster refresh only costs terminal bandwidth.
const REDRAW_EVERY: Duration = Duration::from_millis(100);
/// Width of the bar in characters.
const BAR_WIDTH: usize = 30;

/// A progress bar for `total` units of work.
pub struct Progress {
    label: String,
    total: u64,
    done: AtomicU64,
    active: bool,
    finished: AtomicBool,
    start: Instant,
    last_draw: Mutex<Option<Instant>>,
}

impl Progress {
    /// A bar that draws on stderr only if `enabled` and stderr is a terminal.
    pub fn new(label: impl Into<String>, total: u64, enabled: bool) -> Self {
        Progress {
            label: label.into(),
            total,
            done: AtomicU64::new(0),
            active: enabled && std::io::stderr().is_terminal(),
            finished: AtomicBool::new(false),
            start: Instant::now(),
            last_draw: Mutex::new(None),
        }
    }

    /// Whether this bar draws anything.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Units done so far.
    pub fn position(&self) -> u64 {
        self.done.load(Ordering::Relaxed)
    }

    /// Records `n` more units of work.
    pub fn inc(&self, n: u64) {
        let done = self.done.fetch_add(n, Ordering::Relaxed).saturating_add(n);
        if !self.active {
            return;
        }
        let now = Instant::now();
        let Ok(mut last) = self.last_draw.lock() else {
            return;
        };
        if last.is_some_and(|t| now.duration_since(t) < REDRAW_EVERY) && done < self.total {
            return;
        }
        *last = Some(now);
        self.draw(done, false);
    }

    /// Ends the bar (draws the final state and a newline). Called again, or on drop, it does
    /// nothing more.
    pub fn finish(&self) {
        if self.finished.swap(true, Ordering::Relaxed) || !self.active {
            return;
        }
        self.draw(self.position(), true);
    }

    fn draw(&self, done: u64, last: bool) {
        let line = render_line(&self.label, done, self.total, self.start.elapsed(), last);
        let mut err = std::io::stderr().lock();
        // Progress output is best effort: a closed stderr must not fail the run.
        let _ = write!(err, "\r\x1b[2K{line}");
        if last {
            let _ = writeln!(err);
        }
        let _ = err.flush();
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.finish();
    }
}

fn format_duration(d: Duration) -> String {
    let s = d.as_secs();
    if s >= 3600 {
        format!("{}h{:02}m", s / 3600, (s % 3600) / 60)
    } else if s >= 60 {
        format!("{}m{:02}s", s / 60, s % 60)
    } else {
        format!("{s}s")
    }
}

/// One line of the bar, e.g. `sampling [#####.....] 500/1000 (50%) 2s, ETA 2s`.
pub fn render_line(label: &str, done: u64, total: u64, elapsed: Duration, last: bool) -> String {
    let frac = if total == 0 {
        1.0
    } else {
        (done as f64 / total as f64).min(1.0)
    };
    let filled = (frac * BAR_WIDTH as f64).round() as usize;
    let bar: String = "#".repeat(filled) + &".".repeat(BAR_WIDTH - filled);
    let timing = if last {
        format!("done in {}", format_duration(elapsed))
    } else if done == 0 {
        "ETA --".to_string()
    } else {
        let rest = elapsed.as_secs_f64() * (total.saturating_sub(done)) as f64 / done as f64;
        format!(
            "{} elapsed, ETA {}",
            format_duration(elapsed),
            format_duration(Duration::from_secs_f64(rest))
        )
    };
    format!(
        "{label} [{bar}] {done}/{total} ({:.0}%) {timing}",
        frac * 100.0
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_shows_counts_and_eta() {
        let l = render_line("states", 250, 1000, Duration::from_secs(10), false);
        assert!(l.starts_with("states ["), "{l}");
        assert!(l.contains("250/1000 (25%)"), "{l}");
        assert!(l.contains("ETA 30s"), "{l}");
        let l = render_line("states", 1000, 1000, Duration::from_secs(75), true);
        assert!(l.contains("done in 1m15s"), "{l}");
    }

    #[test]
    fn disabled_bar_counts_silently() {
        let p = Progress::new("x", 10, false);
        assert!(!p.is_active());
        p.inc(3);
        p.inc(4);
        assert_eq!(p.position(), 7);
        p.finish();
    }
}
