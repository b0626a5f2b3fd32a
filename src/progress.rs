//! Progress of long runs, and stopping them: a bar for work that runs in parallel (trials,
//! bootstrap resamples), one line on stderr redrawn in place as units finish when stderr is
//! a terminal; and a process-wide interrupt flag that a Ctrl-C handler sets and long loops
//! poll ([`check`]), so a run stops between units with [`Error::Interrupted`] and writes
//! nothing half-done.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use crate::error::{Error, Result};

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Asks every long loop to stop at its next check (safe to call from a signal handler);
/// returns whether an interrupt was already pending.
pub fn interrupt() -> bool {
    INTERRUPTED.swap(true, Ordering::SeqCst)
}

/// [`Error::Interrupted`] once [`interrupt`] was called.
///
/// # Errors
/// [`Error::Interrupted`] after an interrupt.
pub fn check() -> Result<()> {
    if INTERRUPTED.load(Ordering::Relaxed) {
        Err(Error::Interrupted)
    } else {
        Ok(())
    }
}

/// Counts finished units of one batch and draws `label [####    ] k/K  t s`.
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
    /// A bar for `total` units.
    pub fn new(label: impl Into<String>, total: usize) -> Self {
        Progress {
            label: label.into(),
            total,
            done: AtomicUsize::new(0),
            start: Instant::now(),
            draw: std::io::stderr().is_terminal(),
        }
    }

    /// One more unit finished.
    pub fn tick(&self) {
        self.advance(1);
    }

    /// `n` more units finished.
    pub fn advance(&self, n: usize) {
        let done = self.done.fetch_add(n, Ordering::Relaxed) + n;
        let filled = WIDTH * done / self.total.max(1);
        // Redraw when the bar grows (or at each of a few units), not for every unit.
        let grew = filled > WIDTH * (done - n) / self.total.max(1) || self.total <= 2 * WIDTH;
        if self.draw && grew {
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
