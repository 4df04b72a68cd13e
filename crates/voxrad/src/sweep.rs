//! The fast pass: every direction pair's lines swept slice by slice with a line table.
//!
//! Per direction pair, the voxels are walked slice by slice along the dominant axis (the
//! [`order`](crate::order) module), so every line's voxels come in line order. A table
//! indexed by line key holds the last voxel met on each line; the voxel's predecessor is
//! its table entry. Walking the slices one way gathers `-sigma`, the other way `+sigma`.
//! Nothing is stored per direction, nothing is sorted per direction.

use glam::Vec3;
use rayon::prelude::*;

use crate::directions::{Direction, DirectionSet};
use crate::lines::LineFrame;
use crate::order::Orders;
use crate::solver::{Mode, NONE, PassSums, Prepared};

/// The fast solver's state across passes: slice orders, direction chunks, workers.
pub(crate) struct LineSweep<'d> {
    orders: Orders,
    dims: [u32; 3],
    chunks: Vec<&'d [Direction]>,
    workers: Vec<Sweeper>,
    sides: usize,
}

impl<'d> LineSweep<'d> {
    pub fn new(prep: &Prepared, dims: [u32; 3], dirs: &'d DirectionSet) -> LineSweep<'d> {
        let sides = 2 * prep.pos.len();
        let chunk = dirs.pairs.len().div_ceil(64).max(1);
        let chunks: Vec<&[Direction]> = dirs.pairs.chunks(chunk).collect();
        let workers = rayon::current_num_threads().max(1).min(chunks.len());
        LineSweep {
            orders: Orders::new(&prep.pos, dims),
            dims,
            chunks,
            workers: (0..workers).map(|_| Sweeper::new(sides)).collect(),
            sides,
        }
    }

    /// Units of progress one pass reports.
    pub fn work_per_pass(&self) -> u64 {
        self.chunks.len() as u64
    }

    /// One pass over every direction; `done(units)` after each unit of work.
    ///
    /// The result does not depend on the number of threads: directions are split into a
    /// fixed number of chunks whose sums are added in a fixed order.
    pub fn pass(&mut self, prep: &Prepared, mode: Mode, done: &(dyn Fn(u64) + Sync)) -> PassSums {
        let mut total = PassSums::new(self.sides);
        let (orders, dims) = (&self.orders, self.dims);
        for wave in self.chunks.chunks(self.workers.len()) {
            self.workers[..wave.len()]
                .par_iter_mut()
                .zip(wave.par_iter())
                .for_each(|(sweeper, dirs)| {
                    sweeper.sums.clear();
                    for d in dirs.iter() {
                        sweeper.pair(prep, orders, dims, d, mode);
                    }
                    done(1);
                });
            // Fixed order of addition: independent of the thread count.
            for sweeper in &self.workers[..wave.len()] {
                total.add_all(&sweeper.sums);
            }
        }
        total
    }
}

/// One line-table entry: the last voxel met on the line and, for receivers coplanar with
/// it, the last voxel before the current run of that plane.
#[derive(Clone, Copy)]
struct Entry {
    stamp: u32,
    plane: u32,
    last: u32,
    before: u32,
}

/// A worker's state: its line table and its share of a pass's sums.
struct Sweeper {
    table: Vec<Entry>,
    stamp: u32,
    sums: PassSums,
}

impl Sweeper {
    fn new(sides: usize) -> Sweeper {
        Sweeper {
            table: Vec::new(),
            stamp: 0,
            sums: PassSums::new(sides),
        }
    }

    /// Sweep both members of direction pair `d`.
    fn pair(
        &mut self,
        prep: &Prepared,
        orders: &Orders,
        dims: [u32; 3],
        d: &Direction,
        mode: Mode,
    ) {
        let frame = LineFrame::new(d.v);
        let unit = d.unit.as_vec3();
        let weight = (d.factor / std::f64::consts::PI) as f32;
        // Ascending slices meet the voxels in +sigma order: each sees back along -sigma.
        self.sweep(prep, orders, dims, &frame, -unit, weight, true, mode);
        self.sweep(prep, orders, dims, &frame, unit, weight, false, mode);
    }

    #[allow(clippy::too_many_arguments)]
    fn sweep(
        &mut self,
        prep: &Prepared,
        orders: &Orders,
        dims: [u32; 3],
        frame: &LineFrame,
        view: Vec3,
        weight: f32,
        ascending: bool,
        mode: Mode,
    ) {
        let ((e0, e1), (f0, f1)) = frame.key_range(dims);
        let width = (f1 - f0) as usize;
        let size = (e1 - e0) as usize * width;
        if self.table.len() < size {
            self.table.resize(
                size,
                Entry {
                    stamp: 0,
                    plane: 0,
                    last: NONE,
                    before: NONE,
                },
            );
        }
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.table.iter_mut().for_each(|e| e.stamp = 0);
            self.stamp = 1;
        }
        let stamp = self.stamp;
        let light = -view;
        let order = &orders.by_axis[frame.d];
        let slices = order.slices();
        for step in 0..slices {
            let t = if ascending { step } else { slices - 1 - step };
            let (oe, of) = frame.offset(t as i64);
            for &i in order.slice(t) {
                let i = i as usize;
                let p = prep.pos[i];
                let ke = (p[frame.e] as i64 - oe - e0) as usize;
                let kf = (p[frame.f] as i64 - of - f0) as usize;
                let entry = &mut self.table[ke * width + kf];
                let plane = prep.plane[i];
                let seen = if entry.stamp != stamp {
                    *entry = Entry {
                        stamp,
                        plane,
                        last: i as u32,
                        before: NONE,
                    };
                    NONE
                } else {
                    let seen = if entry.plane == plane {
                        entry.before
                    } else {
                        entry.last
                    };
                    if entry.plane != plane {
                        entry.before = entry.last;
                        entry.plane = plane;
                    }
                    entry.last = i as u32;
                    seen
                };
                let Some((side, cos)) = prep.receiving(i, view) else {
                    continue;
                };
                let seen = (seen != NONE).then(|| prep.seen(seen as usize, light, i, side));
                self.sums.add(2 * i + side, seen, cos * weight, mode);
            }
        }
    }
}
