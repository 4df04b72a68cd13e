//! A line table's entry: what the sweep remembers of each line between slices.

use super::record::{CONVEX, PASSABLE, SLOW};
use crate::transport::prepared::NONE;

/// One line-table entry: the last voxel of the run met last on the line, the last voxel
/// before that run (what the run sees back), the last voxel before the run that one ends
/// (what is seen past it, where it leaves part of the line uncovered), and the run's first
/// voxel where lines may pass part of it (`NONE` otherwise: the common case needs no read
/// of its record), and the same of the run before. Whether the last voxel is on a convex
/// edge saves another read. The first voxels of the last run and of the run before end
/// the walks back along those runs, so only a voxel that continues a run writes its link.
#[derive(Clone, Copy)]
pub(super) struct Entry {
    pub(super) stamp: u32,
    pub(super) plane: u32,
    pub(super) first: u32,
    pub(super) last: u32,
    pub(super) before: u32,
    pub(super) past: u32,
    /// The first voxel of the run that `before` ends, where lines may pass part of it.
    pub(super) before_first: u32,
    /// The first voxel of the run that `last` ends, and of the run that `before` ends,
    /// whatever they are (`NONE` with no such run).
    pub(super) start: u32,
    pub(super) before_start: u32,
    pub(super) last_convex: bool,
    /// Whether every voxel of the run that `last` ends is plain (none of the
    /// [`SLOW`] flags): the sweep's fast tier then serves the run's looks.
    pub(super) run_plain: bool,
}

impl Entry {
    pub(super) const EMPTY: Entry = Entry {
        stamp: 0,
        plane: 0,
        first: NONE,
        last: NONE,
        before: NONE,
        past: NONE,
        before_first: NONE,
        start: NONE,
        before_start: NONE,
        last_convex: false,
        run_plain: false,
    };

    /// A line's entry once voxel `i` of plane `plane` and record flags `flags` starts a
    /// run on it, after the run of this entry (none when `self` is from another sweep).
    #[inline]
    pub(super) fn after(&self, stamp: u32, plane: u32, i: u32, flags: u16) -> Entry {
        let (before, past, before_first, before_start) = if self.stamp == stamp {
            (self.last, self.before, self.first, self.start)
        } else {
            (NONE, NONE, NONE, NONE)
        };
        Entry {
            stamp,
            plane,
            first: if flags & PASSABLE != 0 { i } else { NONE },
            last: i,
            before,
            past,
            before_first,
            start: i,
            before_start,
            last_convex: flags & CONVEX != 0,
            run_plain: flags & SLOW == 0,
        }
    }

    /// Meet voxel `i` of plane `plane` and record flags `flags` on this line in sweep
    /// `stamp`: returns the voxel it
    /// sees back along the line (the last one before its run) and the one seen past that,
    /// either `NONE`. `linked(last)` tells whether `i` continues the run of the line's last
    /// voxel though of another plane.
    #[inline]
    pub(super) fn step(
        &mut self,
        stamp: u32,
        plane: u32,
        i: u32,
        flags: u16,
        linked: impl FnOnce(u32) -> bool,
    ) -> (u32, u32) {
        if self.stamp == stamp && (self.plane == plane || linked(self.last)) {
            self.plane = plane;
            self.last = i;
            return (self.before, self.past);
        }
        *self = self.after(stamp, plane, i, flags);
        (self.before, self.past)
    }
}
