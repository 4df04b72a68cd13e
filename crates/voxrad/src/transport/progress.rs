//! Progress of a long solve, reported in units of work, and the flag that stops it.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::base::error::{Error, Result};

/// Progress reports: `done` of `total` units of work.
pub trait Progress: Sync {
    /// `done` of `total` units of work are done; called from any thread, often.
    fn report(&self, done: u64, total: u64);
}

/// No progress reporting.
pub struct NoProgress;
impl Progress for NoProgress {
    fn report(&self, _: u64, _: u64) {}
}

/// What each step of a solve's work calls: it reports the units done and, when the
/// solve is to stop, says so. Steps are small (one direction pair of a pass, one voxel's
/// shadow rays), so a solve stops within a fraction of one pass.
pub(crate) struct Ticker<'a> {
    done: &'a (dyn Fn(u64) + Sync),
    cancel: Option<&'a AtomicBool>,
}

impl<'a> Ticker<'a> {
    pub(crate) fn new(done: &'a (dyn Fn(u64) + Sync), cancel: Option<&'a AtomicBool>) -> Self {
        Ticker { done, cancel }
    }

    /// A ticker that reports nothing and never stops.
    pub(crate) fn silent() -> Ticker<'static> {
        Ticker {
            done: &|_| {},
            cancel: None,
        }
    }

    /// `units` more are done; [`Error::Cancelled`] when the solve is to stop.
    #[inline]
    pub(crate) fn tick(&self, units: u64) -> Result<()> {
        (self.done)(units);
        match self.cancel {
            Some(flag) if flag.load(Ordering::Relaxed) => Err(Error::Cancelled),
            _ => Ok(()),
        }
    }
}
