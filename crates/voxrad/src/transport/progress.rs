//! Progress of a long solve, reported in units of work.

/// Progress reports: `done` of `total` units of work.
pub trait Progress: Sync {
    fn report(&self, done: u64, total: u64);
}

/// No progress reporting.
pub struct NoProgress;
impl Progress for NoProgress {
    fn report(&self, _: u64, _: u64) {}
}
