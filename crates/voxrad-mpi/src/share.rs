//! [`MpiShare`]: each rank's contiguous share of the direction pairs and of the voxels,
//! the ranks' sums added by MPI, and the agreement before any work.

use std::ops::Range;
use std::time::Instant;

use mpi::collective::SystemOperation;
use mpi::traits::*;
use voxrad::output::stats::ClusterStats;
use voxrad::transport::checkpoint::Fingerprint;
use voxrad::transport::hooks::WorkShare;
use voxrad::transport::sums::PassSums;
use voxrad::{Error, Result};

use crate::agreement::{self, Agreement, Verdict};
use crate::comm::Comm;
use crate::timings::{self, Timings};

/// Elements per MPI call. MPI counts are C ints (2³¹ at most), and the mpi crate has no
/// MPI_IN_PLACE, so each call needs a receive buffer of its size: 2²⁴ floats (64 MiB)
/// keeps both small while a call still moves enough to run at the network's bandwidth.
const CHUNK: usize = 1 << 24;

/// This rank's part of a solve shared by every rank of a communicator: give it to
/// [`pipeline::solve`](voxrad::pipeline::solve) as `Hooks::share` on every rank.
pub struct MpiShare {
    comm: Comm,
    rank: usize,
    ranks: usize,
    agreement: Agreement,
    /// Rank 0's receive buffer for one chunk.
    scratch: Vec<f32>,
    /// When this rank's last exchange ended (its compute since is its own).
    since: Instant,
    timings: Timings,
}

impl MpiShare {
    /// A share of the solves run on `comm`.
    pub fn new(comm: Comm) -> MpiShare {
        MpiShare {
            rank: comm.rank(),
            ranks: comm.size(),
            comm,
            agreement: Agreement::Pending,
            scratch: Vec::new(),
            since: Instant::now(),
            timings: Timings::default(),
        }
    }

    /// This rank.
    pub fn rank(&self) -> usize {
        self.rank
    }

    /// How many ranks share the solve.
    pub fn ranks(&self) -> usize {
        self.ranks
    }

    /// The communicator the solve runs on.
    pub fn comm(&self) -> &Comm {
        &self.comm
    }

    /// Where this rank stands in the agreement before the solve's work.
    pub fn agreement(&self) -> Agreement {
        self.agreement
    }

    /// This rank's timings so far.
    pub fn timings(&self) -> Timings {
        self.timings
    }

    /// Every rank's timings, in rank order (a collective: called by every rank after
    /// the solve), for `--stats`.
    pub fn gather_timings(&self) -> ClusterStats {
        timings::gather(&self.comm, self.timings)
    }

    /// This rank has failed with exit code `code` before the agreement (a bad argument,
    /// a scene that does not load, an error of the pipeline before its agreement): it
    /// takes part in the agreement with that status, so that no rank waits for it, and
    /// learns which rank reports the job's error. Past the agreement it only returns
    /// where this rank stands, communicating nothing.
    pub fn withdraw(&mut self, code: u8) -> Agreement {
        if self.agreement != Agreement::Pending {
            return self.agreement;
        }
        let all = agreement::exchange(&self.comm, agreement::failed(code));
        self.agreement = match agreement::verdict(&all) {
            Verdict::Failed { first, code } => Agreement::Stopped {
                reporter: first,
                code,
            },
            // Not reached: this rank's own record is a failure.
            _ => Agreement::Stopped {
                reporter: self.rank,
                code: code.max(1),
            },
        };
        self.agreement
    }

    /// `data` replaced by its sum over the ranks, the same bits on every rank: reduced to
    /// rank 0 and broadcast from there (an all-reduce would likely, but not by the
    /// standard, give every rank the same bits; the solve's iteration, its tolerance
    /// test included, must take the same path on every rank).
    fn sum(&mut self, data: &mut [f32]) {
        let comm = self.comm.get();
        let root = comm.process_at_rank(0);
        for chunk in data.chunks_mut(CHUNK) {
            if self.rank == 0 {
                self.scratch.clear();
                self.scratch.resize(chunk.len(), 0.0);
                root.reduce_into_root(&chunk[..], &mut self.scratch[..], SystemOperation::sum());
                chunk.copy_from_slice(&self.scratch);
            } else {
                root.reduce_into(&chunk[..], SystemOperation::sum());
            }
            root.broadcast_into(chunk);
        }
    }

    /// Account the time since the last exchange as compute, wait for every rank, and
    /// time `exchange` as communication.
    fn timed<T>(&mut self, exchange: impl FnOnce(&mut Self) -> T) -> T {
        let t = Instant::now();
        self.timings.compute += t - self.since;
        self.comm.get().barrier();
        let t2 = Instant::now();
        self.timings.wait += t2 - t;
        let out = exchange(self);
        self.since = Instant::now();
        // What follows the last exchange (the iteration's own work) is compute too.
        self.timings.communicate += self.since - t2;
        out
    }
}

/// Rank `rank`'s contiguous part of `n` items, of `ranks` parts in rank order: every
/// direction pair visits every voxel once, so equal counts are equal work; voxels differ
/// more, but shadow rays are a small part of a solve.
pub fn part(rank: usize, ranks: usize, n: usize) -> Range<usize> {
    let at = |r: usize| (n as u128 * r as u128 / ranks as u128) as usize;
    at(rank)..at(rank + 1)
}

impl WorkShare for MpiShare {
    fn pairs(&self, pairs: usize) -> Range<usize> {
        part(self.rank, self.ranks, pairs)
    }

    fn voxels(&self, voxels: usize) -> Range<usize> {
        part(self.rank, self.ranks, voxels)
    }

    fn combine(&mut self, mut own: PassSums) -> Result<PassSums> {
        // Every rank's arrays have the same lengths: the same voxels (the agreement
        // checked it) and the same pass.
        self.timed(|share| {
            for array in own.arrays_mut() {
                share.sum(array);
            }
        });
        Ok(own)
    }

    fn combine_direct(&mut self, mut own: Vec<[f32; 3]>) -> Result<Vec<[f32; 3]>> {
        // Each side's value is one rank's, zero on the others: the sum is exact.
        self.timed(|share| share.sum(own.as_flattened_mut()));
        Ok(own)
    }

    fn agree(&mut self, own: std::result::Result<&Fingerprint, &Error>) -> Result<()> {
        let all = agreement::exchange(&self.comm, agreement::record(own));
        self.since = Instant::now();
        match agreement::verdict(&all) {
            Verdict::Ready => {
                self.agreement = Agreement::Agreed;
                Ok(())
            }
            Verdict::Failed { first, code } => {
                // A failed rank returns its own error; the others this one.
                self.agreement = Agreement::Stopped {
                    reporter: first,
                    code,
                };
                let message = format!(
                    "cluster: rank {first} failed before the solve (its own error says why)"
                );
                Err(match code {
                    2 => Error::input(message),
                    _ => Error::Other(message),
                })
            }
            Verdict::Differ(ranks) => {
                // Rank 0 reports it.
                self.agreement = Agreement::Stopped {
                    reporter: 0,
                    code: 2,
                };
                let (fp0, voxels) = (all[0][1], all[0][2]);
                let ranks: Vec<String> = ranks.iter().map(usize::to_string).collect();
                Err(Error::input(format!(
                    "cluster: the voxel scene of rank {} differs from rank 0's ({voxels} \
                     voxels, fingerprint {fp0:016x}): every rank must load the same scene \
                     with the same flags and files",
                    ranks.join(", ")
                )))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::part;

    #[test]
    fn parts_cover_the_items_in_rank_order() {
        for n in [0, 1, 5, 100, 7501] {
            for ranks in 1..=7 {
                let parts: Vec<_> = (0..ranks).map(|r| part(r, ranks, n)).collect();
                assert_eq!(parts[0].start, 0);
                assert_eq!(parts[ranks - 1].end, n);
                for w in parts.windows(2) {
                    assert_eq!(w[0].end, w[1].start);
                }
                assert!(parts.iter().all(|p| p.len() <= n.div_ceil(ranks)));
            }
        }
    }
}
