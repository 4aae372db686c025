//! Progress of long work on stderr: a bar on a terminal, and a one-line update every few
//! seconds otherwise (a CI log, `2> run.log`), so that a ten-minute run is never silent.

use std::io::IsTerminal;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressStyle};

use super::out::errln;

/// Seconds between two progress lines when stderr is not a terminal.
const LINE_EVERY: Duration = Duration::from_secs(5);

/// Counts work done; safe to share between threads.
pub(super) struct Progress {
    /// The terminal bar (hidden when stderr is not a terminal).
    bar: ProgressBar,
    /// Set when stderr is not a terminal: when the last line was printed.
    last_line: Option<Mutex<Instant>>,
    every: Duration,
    start: Instant,
    done: AtomicU64,
    len: AtomicU64,
    /// What is being done, e.g. "eval edges wavelet".
    what: String,
    /// What one unit is, e.g. "images".
    unit: &'static str,
}

impl Progress {
    /// Progress over `len` units of `unit` (plural), labelled `what`.
    pub(super) fn new(len: u64, what: &str, unit: &'static str) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let bar = if terminal {
            ProgressBar::new(len)
        } else {
            ProgressBar::hidden()
        };
        // The template is a literal known to be valid; the default style is the fallback.
        let template =
            format!("{{prefix}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{elapsed}} {{msg}}");
        if let Ok(style) = ProgressStyle::with_template(&template) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(what.to_string());
        // A hidden knob for the tests: lines at every unit instead of every 5 s.
        let every = std::env::var("WAVEGATE_PROGRESS_EVERY")
            .ok()
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|s| s.is_finite() && *s >= 0.0)
            .map_or(LINE_EVERY, Duration::from_secs_f64);
        let start = Instant::now();
        Progress {
            bar,
            last_line: (!terminal).then(|| Mutex::new(start)),
            every,
            start,
            done: AtomicU64::new(0),
            len: AtomicU64::new(len),
            what: what.to_string(),
            unit,
        }
    }

    /// `n` more units done.
    pub(super) fn inc(&self, n: u64) {
        self.bar.inc(n);
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        self.line(done);
    }

    /// `done` of `len` units done (for work that learns its length as it goes).
    pub(super) fn set_position(&self, done: u64, len: u64) {
        self.bar.set_length(len);
        self.bar.set_position(done);
        self.len.store(len, Ordering::Relaxed);
        self.done.store(done, Ordering::Relaxed);
        self.line(done);
    }

    /// Prints the progress line when stderr is not a terminal and its interval has passed.
    fn line(&self, done: u64) {
        let Some(last) = &self.last_line else { return };
        // A poisoned lock only means another thread panicked while printing: skip the line.
        let Ok(mut last) = last.lock() else { return };
        let now = Instant::now();
        if now.duration_since(*last) < self.every {
            return;
        }
        *last = now;
        let len = self.len.load(Ordering::Relaxed);
        let elapsed = now.duration_since(self.start).as_secs_f64();
        let left = if done > 0 && done < len {
            let rest = elapsed / done as f64 * (len - done) as f64;
            format!(", about {rest:.0} s left")
        } else {
            String::new()
        };
        errln!(
            "{}: {done}/{len} {} ({:.0}%), {elapsed:.0} s{left}",
            self.what,
            self.unit,
            100.0 * done as f64 / len.max(1) as f64
        );
    }

    /// Shows `msg` beside the bar (the person being enrolled, for example).
    pub(super) fn set_message(&self, msg: &str) {
        self.bar.set_message(msg.to_string());
    }

    /// Runs `f` (which prints on stderr) with the bar out of the way.
    pub(super) fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.bar.suspend(f)
    }

    /// Removes the bar.
    pub(super) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
