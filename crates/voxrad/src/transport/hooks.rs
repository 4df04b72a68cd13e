//! Hooks into a long solve: where it resumes from, what it calls after each step, the flag
//! that stops it, and how its work is shared among the workers of a cluster.

use std::ops::Range;
use std::sync::atomic::AtomicBool;

use crate::base::error::{Error, Result};
use crate::transport::checkpoint::Fingerprint;
use crate::transport::state::SolverState;
use crate::transport::sums::PassSums;

/// What [`SolveHooks::on_state`] calls.
pub type OnState<'a> = dyn FnMut(&SolverState) -> Result<()> + 'a;

/// Hooks into a long solve (see [`solve_with`](crate::transport::solve::solve_with)).
/// The default continues nothing, watches nothing and does all the work here.
#[derive(Default)]
pub struct SolveHooks<'a> {
    /// Continue from this state instead of B(0) = E. It must come from a solve of the
    /// same scene with the same directions and `conserve` ([`crate::transport::checkpoint`]
    /// checks that for a saved one); only its sizes and counts are checked here.
    pub resume: Option<SolverState>,
    /// Called with the state after the balancing passes (with `conserve`) and after every
    /// bounce, e.g. to save a checkpoint. An error stops the solve and is returned.
    pub on_state: Option<&'a mut OnState<'a>>,
    /// Set from any thread to stop the solve: it returns [`Error::Cancelled`](crate::Error::Cancelled)
    /// within a fraction of one pass (the flag is polled after each direction pair and
    /// each voxel's shadow rays).
    pub cancel: Option<&'a AtomicBool>,
    /// This solve's part in a solve shared by several workers; `None` does it all here.
    pub share: Option<&'a mut dyn WorkShare>,
}

/// How one solve's work is shared by several workers (the ranks of a cluster), each
/// running the same solve of the same voxel scene in step.
///
/// Every pass over the directions is a sum over direction pairs, and every pair's part
/// is independent of the others: each worker sweeps its own pairs, and [`combine`]
/// makes the pass's whole sums from every worker's. The direct light's shadow rays are
/// shared by voxels the same way. Everything else (the iteration, the checkpoints) is
/// computed identically by every worker from the combined sums.
///
/// The sums of a pass over pairs `a..c` are those over `a..b` plus those over `b..c`, to
/// float rounding: a combiner that adds the workers' sums in a fixed order (rank order)
/// gives every worker the same result, run after run, and a result that differs from
/// one worker's by rounding only.
///
/// [`combine`]: WorkShare::combine
pub trait WorkShare {
    /// This worker's direction pairs of a pass over `pairs` of them: indices into the
    /// direction set's pairs ([`DirectionSet::pairs`](crate::geom::directions::DirectionSet)).
    fn pairs(&self, pairs: usize) -> Range<usize>;
    /// This worker's voxels, whose shadow rays towards small emitters it shoots: indices
    /// into the voxel scene's voxels.
    fn voxels(&self, voxels: usize) -> Range<usize>;
    /// The whole pass's sums from this worker's own: called by every worker in step, it
    /// must give every worker the same sums.
    fn combine(&mut self, own: PassSums) -> Result<PassSums>;
    /// The whole direct light per side from this worker's own (zero outside its voxels),
    /// as [`combine`](WorkShare::combine).
    fn combine_direct(&mut self, own: Vec<[f32; 3]>) -> Result<Vec<[f32; 3]>>;
    /// Called once by every worker before any work ([`pipeline::solve`] does, after
    /// voxelising): this worker's voxel scene's fingerprint, or the error that stops it.
    /// It must return an error on every worker that is ready when another has failed or
    /// when the fingerprints differ (workers of different scenes would add up nonsense);
    /// a worker that has failed returns its own error whatever this returns. The default
    /// trusts the workers to agree.
    ///
    /// [`pipeline::solve`]: crate::pipeline::solve
    fn agree(&mut self, own: std::result::Result<&Fingerprint, &Error>) -> Result<()> {
        let _ = own;
        Ok(())
    }
}
