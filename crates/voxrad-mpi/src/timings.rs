//! Where a rank's time went in a shared solve, and every rank's, for `--stats`.

use std::time::Duration;

use mpi::traits::*;
use voxrad::output::stats::{ClusterStats, RankSeconds};

use crate::comm::Comm;

/// Where one rank's time went.
#[derive(Clone, Copy, Debug, Default)]
pub struct Timings {
    /// Sweeping its own pairs and shooting its own shadow rays (and the iteration's work
    /// between passes).
    pub compute: Duration,
    /// Waiting at a pass's end for the slowest rank.
    pub wait: Duration,
    /// Moving and adding the sums, once every rank is there.
    pub communicate: Duration,
}

/// Every rank's `own` timings, in rank order, on every rank (a collective).
pub(crate) fn gather(comm: &Comm, own: Timings) -> ClusterStats {
    let ranks = comm.size();
    let own = [own.compute, own.wait, own.communicate].map(|d| d.as_secs_f64());
    let mut all = vec![0f64; 3 * ranks];
    comm.get().all_gather_into(&own[..], &mut all[..]);
    ClusterStats {
        ranks,
        per_rank: all
            .chunks_exact(3)
            .map(|c| RankSeconds {
                compute: c[0],
                wait: c[1],
                communicate: c[2],
            })
            .collect(),
    }
}
