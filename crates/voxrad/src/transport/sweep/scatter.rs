//! The scatter passes' sweep (balancing with `conserve`): one worker per chunk of
//! directions, each with its own line table and sums.

use glam::Vec3;

use super::entry::Entry;
use super::record::CURVED;
use crate::geom::directions::Direction;
use crate::geom::lines::LineFrame;
use crate::geom::order::Orders;
use crate::transport::prepared::{NONE, Prepared};
use crate::transport::sums::{Mode, PassSums};

/// A worker's state: its line table and its share of a pass's sums.
pub(super) struct Sweeper {
    pub(super) table: Vec<Entry>,
    pub(super) stamp: u32,
    pub(super) sums: PassSums,
}

impl Sweeper {
    pub(super) fn new(sides: usize) -> Sweeper {
        Sweeper {
            table: Vec::new(),
            stamp: 0,
            sums: PassSums::new(sides),
        }
    }

    /// Sweep both members of direction pair `d`.
    pub(super) fn pair(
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
            self.table.resize(size, Entry::EMPTY);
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
                let p = prep.pos(i);
                let ke = (p[frame.e] as i64 - oe - e0) as usize;
                let kf = (p[frame.f] as i64 - of - f0) as usize;
                let linked = |last: u32| prep.linked(last as usize, i, frame.d);
                // Only a curved voxel's run needs its first voxel kept (see `pair`).
                let flags = if prep.curved[i] { CURVED } else { 0 };
                let entry = &mut self.table[ke * width + kf];
                let (seen, past) = entry.step(stamp, prep.plane(i), i as u32, flags, linked);
                let (far, own_end) = (entry.before_first, entry.first);
                let Some((side, cos)) = prep.receiving(i, view) else {
                    continue;
                };
                if own_end != NONE && prep.curved[i] {
                    // Its own run's far end back along the view, and the line leaving it.
                    let step = if ascending { -1 } else { 1 };
                    let exit = frame.next(prep.pos(own_end as usize).map(i64::from), step);
                    let exit_empty = seen == NONE || prep.pos(seen as usize).map(i64::from) != exit;
                    if prep.own_turns_back(i, side, own_end as usize, exit, exit_empty) {
                        let own = Some(prep.own_shown(own_end as usize, side));
                        self.sums.add_near(2 * i + side, own, cos * weight, mode);
                        continue;
                    }
                }
                let shown = |q: u32| (q != NONE).then(|| prep.seen(q as usize, light, i, side));
                let mut near = shown(seen);
                if let Some(Some(s)) = near {
                    if s.past > 0.0 && prep.curved[seen as usize] {
                        // The seen run lies back along the view; `past` is met past it.
                        let q = seen as usize;
                        let front = prep.curved_front(
                            q,
                            light,
                            prep.receiver_offset(q, i, side),
                            prep.same_smooth(i, q),
                        );
                        let closed = far == NONE || {
                            let step = if ascending { -1 } else { 1 };
                            let exit = frame.next(prep.pos(far as usize).map(i64::from), step);
                            let exit_empty =
                                past == NONE || prep.pos(past as usize).map(i64::from) != exit;
                            prep.curved_closed(q, far as usize, exit, exit_empty, front)
                        };
                        if closed {
                            near = Some(Some(prep.close_shown(s, q, front)));
                        }
                    }
                }
                let w_past = self.sums.add_near(2 * i + side, near, cos * weight, mode);
                if w_past > 0.0 {
                    let beyond =
                        (past != NONE).then(|| prep.seen_last(past as usize, light, i, side));
                    self.sums.add(2 * i + side, beyond, w_past, mode);
                }
            }
        }
    }
}
