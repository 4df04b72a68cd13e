//! The agreement before a shared solve's first pass: one status record a rank, exchanged
//! once by every rank, and what they say.

use voxrad::Error;
use voxrad::transport::checkpoint::Fingerprint;

use crate::comm::Comm;

/// Words of one rank's record: its status, then its fingerprint's hash, voxels,
/// directions, conserve and groups.
pub(crate) const RECORD: usize = 6;

/// The status of a rank ready to solve; any other is the exit code of its error.
const READY: u64 = 0;

/// Where this rank stands in the agreement that precedes a shared solve's work.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Agreement {
    /// Not taken part yet: a rank that fails now must still do so
    /// ([`MpiShare::withdraw`](crate::MpiShare::withdraw)), or the others wait for it.
    Pending,
    /// Every rank was ready on the same voxel scene, and the shared solve went on. A
    /// rank failing before the solve's end can only abort the job.
    Agreed,
    /// The job stopped before any work, and every rank knows: rank `reporter` reports the
    /// error (its own), and every rank ends with `code` (2 bad input, 1 anything else).
    Stopped {
        /// The rank whose error is the job's: the first failing one, or rank 0 when the
        /// ranks' scenes differ.
        reporter: usize,
        /// The job's exit code.
        code: u8,
    },
}

/// What every rank's record says, the same on every rank.
#[derive(Debug, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// All ready, on the same voxel scene.
    Ready,
    /// Rank `first` (the first by rank) failed, with exit code `code`.
    Failed { first: usize, code: u8 },
    /// All ready, but these ranks' scenes differ from rank 0's.
    Differ(Vec<usize>),
}

/// This rank's record: ready on `fingerprint`, or failed with `err`.
pub(crate) fn record(own: Result<&Fingerprint, &Error>) -> [u64; RECORD] {
    match own {
        Ok(fp) => [
            READY,
            fp.hash,
            fp.voxels,
            u64::from(fp.directions),
            u64::from(fp.conserve),
            u64::from(fp.groups),
        ],
        Err(err) => failed(if err.is_input() { 2 } else { 1 }),
    }
}

/// The record of a rank that failed with exit code `code` (0 counts as 1: it is not an
/// error's code).
pub(crate) fn failed(code: u8) -> [u64; RECORD] {
    let mut record = [0; RECORD];
    record[0] = u64::from(code.max(1));
    record
}

/// Every rank's record, in rank order, on every rank (a collective).
pub(crate) fn exchange(comm: &Comm, own: [u64; RECORD]) -> Vec<[u64; RECORD]> {
    use mpi::traits::*;
    let mut all = vec![0u64; RECORD * comm.size()];
    comm.get().all_gather_into(&own[..], &mut all[..]);
    all.chunks_exact(RECORD)
        .map(|c| c.try_into().expect("records of RECORD words"))
        .collect()
}

/// What the records `all` (in rank order) say.
pub(crate) fn verdict(all: &[[u64; RECORD]]) -> Verdict {
    if let Some(first) = all.iter().position(|r| r[0] != READY) {
        let code = u8::try_from(all[first][0]).unwrap_or(1);
        return Verdict::Failed { first, code };
    }
    let differ: Vec<usize> = (1..all.len()).filter(|&r| all[r] != all[0]).collect();
    match differ.is_empty() {
        true => Verdict::Ready,
        false => Verdict::Differ(differ),
    }
}

#[cfg(test)]
mod tests {
    use super::{RECORD, Verdict, failed, verdict};

    fn ready(hash: u64) -> [u64; RECORD] {
        [0, hash, 10, 100, 0, 1]
    }

    #[test]
    fn the_first_failing_rank_reports_with_its_code() {
        let all = [ready(7), failed(2), failed(1)];
        assert_eq!(verdict(&all), Verdict::Failed { first: 1, code: 2 });
        assert_eq!(verdict(&[failed(0)]), Verdict::Failed { first: 0, code: 1 });
    }

    #[test]
    fn ranks_whose_scene_differs_are_named() {
        assert_eq!(verdict(&[ready(7), ready(7)]), Verdict::Ready);
        assert_eq!(
            verdict(&[ready(7), ready(8), ready(7), ready(9)]),
            Verdict::Differ(vec![1, 3])
        );
    }
}
