//! A progress bar on stderr for the library's [`Progress`] reports.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use voxrad::transport::progress::Progress;

/// Work shorter than this shows no bar: a flash of a bar is noise.
const SHOW_AFTER: Duration = Duration::from_secs(1);

/// How often a shown bar is redrawn between reports.
const TICK: Duration = Duration::from_millis(500);

/// An indicatif bar fed by the solver, hidden until the run has lasted [`SHOW_AFTER`].
///
/// `ProgressBar` is `Sync`, so one `Bar` can take reports from every worker thread.
pub struct Bar {
    bar: ProgressBar,
    start: Instant,
    shown: AtomicBool,
}

impl Bar {
    /// A hidden bar labelled `message`; `start` is when the user started waiting.
    pub fn new(message: &'static str, start: Instant) -> Self {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        let style = ProgressStyle::with_template(
            "{msg} [{elapsed_precise}] {wide_bar} {percent:>3}% ETA {eta}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> ");
        bar.set_style(style);
        bar.set_message(message);
        Bar {
            bar,
            start,
            shown: AtomicBool::new(false),
        }
    }

    /// Remove the bar from the terminal (the summary line replaces it).
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Progress for Bar {
    fn report(&self, done: u64, total: u64) {
        if self.bar.length() != Some(total) {
            self.bar.set_length(total);
        }
        self.bar.set_position(done);
        if !self.shown.load(Ordering::Relaxed)
            && self.start.elapsed() >= SHOW_AFTER
            && !self.shown.swap(true, Ordering::Relaxed)
        {
            // indicatif itself draws nothing when stderr is not a terminal.
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
            // Reports come a few seconds apart on big scenes (one per chunk of
            // directions): redraw in between so the elapsed time and ETA stay live.
            self.bar.enable_steady_tick(TICK);
        }
    }
}
