//! Hooks into a long solve: where it resumes from, and what it calls after each step.

use std::sync::atomic::AtomicBool;

use crate::base::error::Result;
use crate::transport::state::SolverState;

/// What [`SolveHooks::on_state`] calls.
pub type OnState<'a> = dyn FnMut(&SolverState) -> Result<()> + 'a;

/// Hooks into a long solve (see [`solve_with`]). The default continues nothing and
/// watches nothing.
#[derive(Default)]
pub struct SolveHooks<'a> {
    /// Continue from this state instead of B(0) = E. It must come from a solve of the
    /// same scene with the same directions and `conserve` ([`crate::transport::checkpoint`] checks
    /// that for a saved one); only its sizes and counts are checked here.
    pub resume: Option<SolverState>,
    /// Called with the state after the balancing passes (with `conserve`) and after every
    /// bounce, e.g. to save a checkpoint. An error stops the solve and is returned.
    pub on_state: Option<&'a mut OnState<'a>>,
    /// Set from any thread to stop the solve: it returns [`Error::Cancelled`](crate::Error::Cancelled)
    /// within a fraction of one pass (the flag is polled after each direction pair and
    /// each voxel's shadow rays).
    pub cancel: Option<&'a AtomicBool>,
}
