//! [`WorkShare`] over MPI: each rank's contiguous share of the direction pairs and of
//! the voxels, the ranks' sums added by MPI, and the agreement before any work.

use std::ops::Range;
use std::time::{Duration, Instant};

use mpi::collective::SystemOperation;
use mpi::traits::*;
use voxrad::output::stats::{ClusterStats, RankSeconds};
use voxrad::transport::checkpoint::Fingerprint;
use voxrad::transport::hooks::WorkShare;
use voxrad::transport::sums::PassSums;
use voxrad::{Error, Result};

use super::{Place, READY, exchange, quiet, stop_together, world};

/// Words of one rank's agreement record: its status, then its fingerprint's hash, voxels,
/// directions, conserve and groups.
pub(crate) const RECORD: usize = 6;

/// Elements per MPI call. MPI counts are C ints (2³¹ at most), and the mpi crate has no
/// MPI_IN_PLACE, so each call needs a receive buffer of its size: 2²⁴ floats (64 MiB)
/// keeps both small while a call still moves enough to run at the network's bandwidth.
const CHUNK: usize = 1 << 24;

/// Where a rank's time went, for `--stats`.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Timings {
    /// Sweeping its own pairs and shooting its own shadow rays.
    pub(crate) compute: Duration,
    /// Waiting at a pass's end for the slowest rank.
    pub(crate) wait: Duration,
    /// Moving and adding the sums, once every rank is there.
    pub(crate) communicate: Duration,
}

/// This rank's part of a solve shared by every rank of the job.
pub(crate) struct MpiShare {
    place: Place,
    /// Rank 0's receive buffer for one chunk.
    scratch: Vec<f32>,
    /// When this rank's last exchange ended (its compute since is its own).
    since: Instant,
    pub(crate) timings: Timings,
}

impl MpiShare {
    /// Every rank's timings, gathered on every rank (a collective: called by all after
    /// the solve), for rank 0's `--stats`.
    pub(crate) fn gather_timings(&self) -> ClusterStats {
        let t = self.timings;
        let own = [t.compute, t.wait, t.communicate].map(|d| d.as_secs_f64());
        let mut all = vec![0f64; 3 * self.place.ranks];
        world().all_gather_into(&own[..], &mut all[..]);
        ClusterStats {
            ranks: self.place.ranks,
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

    pub(crate) fn new(place: Place) -> MpiShare {
        MpiShare {
            place,
            scratch: Vec::new(),
            since: Instant::now(),
            timings: Timings::default(),
        }
    }

    /// `data` replaced by its sum over the ranks, the same bits on every rank: reduced to
    /// rank 0 and broadcast from there (an all-reduce would likely, but not by the
    /// standard, give every rank the same bits; the solve's iteration, its tolerance
    /// test included, must take the same path on every rank).
    fn sum(&mut self, data: &mut [f32]) {
        let world = world();
        let root = world.process_at_rank(0);
        for chunk in data.chunks_mut(CHUNK) {
            if self.place.rank == 0 {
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
        world().barrier();
        let t2 = Instant::now();
        self.timings.wait += t2 - t;
        let out = exchange(self);
        self.since = Instant::now();
        // What follows the last exchange (the iteration's own work) is compute too.
        self.timings.communicate += self.since - t2;
        out
    }
}

/// Rank `rank`'s contiguous part of `n` items: every direction pair visits every voxel
/// once, so equal counts are equal work; voxels differ more, but shadow rays are a small
/// part of a solve.
pub(crate) fn part(rank: usize, ranks: usize, n: usize) -> Range<usize> {
    let at = |r: usize| (n as u128 * r as u128 / ranks as u128) as usize;
    at(rank)..at(rank + 1)
}

impl WorkShare for MpiShare {
    fn pairs(&self, pairs: usize) -> Range<usize> {
        part(self.place.rank, self.place.ranks, pairs)
    }

    fn voxels(&self, voxels: usize) -> Range<usize> {
        part(self.place.rank, self.place.ranks, voxels)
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
        let record = match own {
            Ok(fp) => [
                READY,
                fp.hash,
                fp.voxels,
                u64::from(fp.directions),
                u64::from(fp.conserve),
                u64::from(fp.groups),
            ],
            Err(err) => {
                let mut record = [0; RECORD];
                record[0] = if err.is_input() { 2 } else { 1 };
                record
            }
        };
        let all = exchange(record);
        self.since = Instant::now();
        if let Some(first) = all.iter().position(|r| r[0] != READY) {
            stop_together();
            // The first failing rank reports its own error; the others exit with its code.
            if first != self.place.rank {
                quiet(u8::try_from(all[first][0]).unwrap_or(1));
            }
            return Err(Error::Other(format!("rank {first} failed")));
        }
        let differ: Vec<String> = (1..all.len())
            .filter(|&r| all[r] != all[0])
            .map(|r| r.to_string())
            .collect();
        if differ.is_empty() {
            return Ok(());
        }
        stop_together();
        if self.place.rank != 0 {
            quiet(2);
        }
        let (fp0, voxels) = (all[0][1], all[0][2]);
        Err(Error::input(format!(
            "cluster: the voxel scene of rank {} differs from rank 0's ({voxels} voxels, \
             fingerprint {fp0:016x}): every rank must load the same scene with the same \
             flags and files",
            differ.join(", ")
        )))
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
