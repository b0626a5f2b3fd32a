//! A progress bar for trials that run in parallel: one line on stderr, redrawn in place as
//! trials finish, when stderr is a terminal (logs and pipes get only the per-size lines).

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Counts finished trials of one batch and draws `label [####    ] k/K  t s`.
pub struct Progress {
    label: String,
    total: usize,
    done: AtomicUsize,
    start: Instant,
    draw: bool,
}

/// Characters of the bar.
const WIDTH: usize = 30;

impl Progress {
    /// A bar for `total` trials.
    pub fn new(label: impl Into<String>, total: usize) -> Self {
        Progress {
            label: label.into(),
            total,
            done: AtomicUsize::new(0),
            start: Instant::now(),
            draw: std::io::stderr().is_terminal(),
        }
    }

    /// One more trial finished.
    pub fn tick(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if self.draw {
            let filled = WIDTH * done / self.total.max(1);
            let _ = write!(
                std::io::stderr().lock(),
                "\r{} [{}{}] {done}/{} {:.1} s",
                self.label,
                "#".repeat(filled),
                " ".repeat(WIDTH - filled),
                self.total,
                self.start.elapsed().as_secs_f64()
            );
        }
    }

    /// Clears the bar's line, so the next line starts at the margin.
    pub fn finish(&self) {
        if self.draw {
            let _ = write!(std::io::stderr().lock(), "\r\x1b[2K");
        }
    }

    /// Seconds since the bar started.
    pub fn elapsed(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }
}
