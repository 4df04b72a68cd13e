//! How many receiver visits a sweep made, and how many its fast tier served whole.

use std::sync::atomic::{AtomicU64, Ordering};

/// Counts of a sweep's receiver visits, which its blocks of lines add to once each.
#[derive(Default)]
pub(super) struct Visits {
    all: AtomicU64,
    fast: AtomicU64,
}

impl Visits {
    /// A block met `all` receivers, of which the fast tier served `fast` whole.
    pub(super) fn add(&self, all: u64, fast: u64) {
        self.all.fetch_add(all, Ordering::Relaxed);
        self.fast.fetch_add(fast, Ordering::Relaxed);
    }

    /// All visits so far, and those served fast.
    pub(super) fn counts(&self) -> [u64; 2] {
        [&self.all, &self.fast].map(|c| c.load(Ordering::Relaxed))
    }
}
