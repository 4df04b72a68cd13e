//! The fast pass: every direction pair's lines swept slice by slice with a line table.
//!
//! Per direction pair, the voxels are walked slice by slice along the dominant axis (the
//! [`order`](crate::geom::order) module), so every line's voxels come in line order. A table
//! indexed by line key holds the last voxel met on each line; the voxel's predecessor is
//! its table entry. Walking the slices one way gathers `-sigma`, the other way `+sigma`.
//! Nothing is stored per direction, nothing is sorted per direction.

use glam::Vec3;
use rayon::prelude::*;

use crate::geom::directions::{Direction, DirectionSet};
use crate::geom::lines::LineFrame;
use crate::geom::order::Orders;
use crate::transport::prepared::{NONE, Prepared};
use crate::transport::sums::{Mode, PassSums};

/// The fast solver's state across passes: slice orders, the compact voxel records, the
/// shared line table, and the fallback workers of the scatter passes.
pub(crate) struct LineSweep<'d> {
    orders: Orders,
    /// Per axis: `rows[axis][t * (dims_e + 1) + x]` is the position in that axis's slice
    /// order of the first voxel of slice `t` whose coordinate on the frame's `e` axis is at
    /// least `x`, so a block of lines finds its voxels in each slice in O(1).
    rows: [Vec<u32>; 3],
    dims: [u32; 3],
    pairs: &'d [Direction],
    records: Vec<Record>,
    sides: Vec<Sides>,
    /// Per voxel, once measured; the first gather measures it into `measuring`.
    geometry: Option<Vec<Geometry>>,
    measuring: Vec<Geometry>,
    /// Per voxel and side, the sky's light through the escaping directions (weighted as a
    /// gather weighs a voxel's radiosity), measured with the geometry; empty without a sky.
    sky: Vec<[[f32; 3]; 2]>,
    table: Vec<Entry>,
    stamp: u32,
    offsets: Vec<(i64, i64)>,
    /// Scatter passes (balancing with `conserve`) keep the per-worker chunked sweep.
    chunks: Vec<&'d [Direction]>,
    workers: Vec<Sweeper>,
}

/// Rows of lines (consecutive first keys) per block. A block's lines sweep a slab of the
/// scene this many voxels thick, whose voxels' data stay in cache between a voxel's visit
/// and its successor's on the same line: blocks are the cache tiles. Fixed, so that
/// results do not depend on the thread count.
const BLOCK_ROWS: i64 = 4;

impl<'d> LineSweep<'d> {
    /// The sweep of `prep`'s voxels on a grid of `dims`. Its parallel blocks rely on the
    /// voxels being sorted by position inside the grid and on 16-bit coordinates; a
    /// [`VoxelScene`](crate::voxels::model::VoxelScene) is made so, but its fields are public,
    /// so this is checked (O(N)) rather than assumed.
    pub fn new(
        prep: &Prepared,
        dims: [u32; 3],
        dirs: &'d DirectionSet,
    ) -> crate::Result<LineSweep<'d>> {
        if dims.iter().any(|&d| d > u32::from(u16::MAX)) {
            return Err(crate::Error::input(format!(
                "voxel scene: grid {dims:?} is larger than 65535 voxels on a side"
            )));
        }
        let inside = prep.pos.iter().all(|p| (0..3).all(|a| p[a] < dims[a]));
        let sorted = prep.pos.windows(2).all(|w| w[0] < w[1]);
        if !inside || !sorted {
            return Err(crate::Error::input(
                "voxel scene: voxels must lie inside the grid, sorted by position, one per cell",
            ));
        }
        Ok(Self::checked(prep, dims, dirs))
    }

    fn checked(prep: &Prepared, dims: [u32; 3], dirs: &'d DirectionSet) -> LineSweep<'d> {
        let chunk = dirs.pairs.len().div_ceil(64).max(1);
        let chunks: Vec<&[Direction]> = dirs.pairs.chunks(chunk).collect();
        let orders = Orders::new(&prep.pos, dims);
        let rows = [0, 1, 2].map(|d| slice_rows(&orders.by_axis[d], &prep.pos, dims, d));
        LineSweep {
            orders,
            rows,
            dims,
            pairs: &dirs.pairs,
            records: records(prep),
            sides: huge_vec(prep.pos.len(), Sides::default()),
            geometry: None,
            measuring: Vec::new(),
            sky: Vec::new(),
            table: huge_vec(table_size(&dirs.pairs, dims), Entry::EMPTY),
            stamp: 0,
            offsets: Vec::new(),
            chunks,
            workers: Vec::new(),
        }
    }

    /// One pass over every direction; `done(units)` after each unit of work, one unit a
    /// direction pair.
    ///
    /// The result does not depend on the number of threads: a gather splits each direction's
    /// lines into a fixed number of blocks that write disjoint receivers and adds the
    /// directions in order; a scatter splits directions into a fixed number of chunks whose
    /// sums are added in a fixed order.
    pub fn pass(&mut self, prep: &Prepared, mode: Mode, done: &(dyn Fn(u64) + Sync)) -> PassSums {
        match mode {
            Mode::Gather(values) => self.gather(prep, values, done),
            Mode::Scatter(_) => self.scatter(prep, mode, done),
        }
    }

    fn scatter(&mut self, prep: &Prepared, mode: Mode, done: &(dyn Fn(u64) + Sync)) -> PassSums {
        if self.workers.is_empty() {
            // Only `conserve` scatters: the workers' sums are allocated when it does.
            let workers = rayon::current_num_threads().max(1).min(self.chunks.len());
            self.workers = (0..workers)
                .map(|_| Sweeper::new(self.sides.len() * 2))
                .collect();
        }
        let mut total = PassSums::new(2 * prep.pos.len());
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
                    done(dirs.len() as u64);
                });
            // Fixed order of addition: independent of the thread count.
            for sweeper in &self.workers[..wave.len()] {
                total.add_all(&sweeper.sums);
            }
        }
        total
    }

    fn gather(
        &mut self,
        prep: &Prepared,
        values: &[[f32; 3]],
        done: &(dyn Fn(u64) + Sync),
    ) -> PassSums {
        // What each voxel shows this pass travels with its record (a backing voxel shows
        // its surface's), so a receiver reads one cache line of the voxel it sees.
        self.records.par_iter_mut().enumerate().for_each(|(i, r)| {
            let owner = if prep.proxy[i] == NONE {
                i
            } else {
                prep.proxy[i] as usize
            };
            r.sent = [values[2 * owner], values[2 * owner + 1]];
        });
        self.sides
            .par_iter_mut()
            .for_each(|s| *s = Sides::default());
        let measure = self.geometry.is_none();
        if measure {
            self.measuring = vec![Geometry::default(); prep.pos.len()];
            if prep.sky.is_some() {
                self.sky = vec![[[0.0; 3]; 2]; prep.pos.len()];
            }
        }
        for d in self.pairs {
            let frame = LineFrame::new(d.v);
            let ((e0, e1), (f0, f1)) = frame.key_range(self.dims);
            let (rows, width) = (e1 - e0, (f1 - f0) as usize);
            let size = rows as usize * width;
            debug_assert!(self.table.len() >= size);
            let stamp = self.next_stamp();
            // The shear of every slice, once for all blocks (two divisions a slice).
            let slices = self.orders.by_axis[frame.d].slices();
            self.offsets.clear();
            self.offsets.extend((0..slices as i64).map(|t| {
                let (oe, of) = frame.offset(t);
                (oe + e0, of + f0)
            }));
            // A gather weighs what it sees by its radiosity, pi x radiance.
            let sky_seen = |towards: glam::DVec3| {
                prep.sky.map_or([0.0; 3], |s| {
                    s.radiance(towards).map(|c| c * std::f32::consts::PI)
                })
            };
            let sweep = PairSweep {
                sky_ahead: sky_seen(d.unit),
                sky_back: sky_seen(-d.unit),
                sky: Shared(if measure && prep.sky.is_some() {
                    self.sky.as_mut_ptr()
                } else {
                    std::ptr::null_mut()
                }),
                offsets: &self.offsets,
                prep,
                values,
                records: &self.records,
                order: &self.orders.by_axis[frame.d],
                rows: &self.rows[frame.d],
                dims_e: self.dims[frame.e] as i64,
                frame,
                width,
                unit: d.unit.as_vec3(),
                weight: (d.factor / std::f64::consts::PI) as f32,
                table: Shared(self.table.as_mut_ptr()),
                sides: Shared(self.sides.as_mut_ptr()),
                geometry: Shared(self.measuring.as_mut_ptr()),
            };
            let blocks = (rows + BLOCK_ROWS - 1) / BLOCK_ROWS;
            (0..blocks).into_par_iter().for_each(|b| {
                let lines = (b * BLOCK_ROWS, ((b + 1) * BLOCK_ROWS).min(rows));
                if measure {
                    sweep.block::<true>(lines, stamp);
                } else {
                    sweep.block::<false>(lines, stamp);
                }
            });
            done(1);
        }
        if measure {
            self.geometry = Some(std::mem::take(&mut self.measuring));
        }
        let geometry = self.geometry.as_deref().unwrap_or_default();
        let sides = 2 * prep.pos.len();
        let mut sums = PassSums {
            acc: vec![[0.0; 3]; sides],
            col: Vec::new(), // only scatters collect
            escape: vec![0.0; sides],
            dark: vec![0.0; sides],
            sky: self.sky.iter().flatten().copied().collect(),
        };
        for (i, (s, g)) in self.sides.iter().zip(geometry).enumerate() {
            for side in 0..2 {
                let k = 2 * i + side;
                sums.acc[k] = s.light[side];
                sums.dark[k] = g.dark[side];
                sums.escape[k] = g.escape[side];
            }
        }
        sums
    }

    fn next_stamp(&mut self) -> u32 {
        self.stamp = self.stamp.wrapping_add(1);
        if self.stamp == 0 {
            self.table.iter_mut().for_each(|e| e.stamp = 0);
            self.stamp = 1;
        }
        self.stamp
    }
}

/// Entries of the largest line table the directions need: one per line meeting the grid.
fn table_size(pairs: &[Direction], dims: [u32; 3]) -> usize {
    pairs
        .iter()
        .map(|d| {
            let ((e0, e1), (f0, f1)) = LineFrame::new(d.v).key_range(dims);
            ((e1 - e0) * (f1 - f0)) as usize
        })
        .max()
        .unwrap_or(0)
}

/// Per slice of `order` (axis `d`), where each row of the frame's `e` axis starts.
fn slice_rows(
    order: &crate::geom::order::SliceOrder,
    pos: &[[u32; 3]],
    dims: [u32; 3],
    d: usize,
) -> Vec<u32> {
    let e = if d == 0 { 1 } else { 0 };
    let len_e = dims[e] as usize;
    let mut rows = vec![0u32; order.slices() * (len_e + 1)];
    for t in 0..order.slices() {
        let start = order.starts[t] as usize;
        let slice = order.slice(t);
        let row = &mut rows[t * (len_e + 1)..(t + 1) * (len_e + 1)];
        // Voxels are sorted by (x, y, z) and the slice order is stable, so within a slice
        // they come sorted by their coordinate on `e`, the most significant one left.
        let mut j = 0;
        for (x, r) in row.iter_mut().enumerate() {
            while j < slice.len() && (pos[slice[j] as usize][e] as usize) < x {
                j += 1;
            }
            *r = (start + j) as u32;
        }
    }
    rows
}

/// Per line of the largest direction's partition, what a line table holds.
pub(crate) const BYTES_PER_LINE: usize = std::mem::size_of::<Entry>();

/// Per voxel, what a gather pass holds: a record, sums, and the geometry weights.
pub(crate) const BYTES_PER_VOXEL: usize =
    std::mem::size_of::<Record>() + std::mem::size_of::<Sides>() + std::mem::size_of::<Geometry>();

const TWO_SIDED: u16 = 1;
/// A backing voxel: it stands for (and shows) a surface voxel; it does not receive.
const BACKING: u16 = 2;
/// Where surfaces meet: what it shows depends on the viewer, see [`Prepared::seen`].
const EDGE: u16 = 4;
/// On a convex edge: runs join it to its faces' voxels ([`Prepared::edge_linked`]), and
/// lines may pass part of it and see what lies past ([`Shown::passing`]).
///
/// [`Shown::passing`]: crate::transport::shown::Shown::passing
const CONVEX: u16 = 8;

/// Everything a gather reads about a voxel, in one cache line.
#[derive(Clone, Copy, Default)]
#[repr(C, align(64))]
struct Record {
    pos: [u16; 3],
    flags: u16,
    plane: u32,
    normal: Vec3,
    coverage: f32,
    /// The voxel's curved smooth surface, or `NONE`.
    smooth: u32,
    /// Signed distance from the centre to each side's plane (see `Prepared::side_height`).
    height: [f32; 2],
    /// The radiosity of the sides it shows, this pass.
    sent: [[f32; 3]; 2],
}

fn records(prep: &Prepared) -> Vec<Record> {
    let mut records = huge_vec(prep.pos.len(), Record::default());
    records.par_iter_mut().enumerate().for_each(|(i, record)| {
        *record = {
            let mut flags = 0;
            if prep.two_sided[i] {
                flags |= TWO_SIDED;
            }
            if prep.proxy[i] != NONE {
                flags |= BACKING;
            }
            if prep.edge[i] != NONE {
                flags |= EDGE;
            }
            if prep.silhouette(i).is_some() {
                flags |= CONVEX;
            }
            Record {
                // Grid sides are at most MAX_RESOLUTION plus margins: they fit 16 bits.
                pos: prep.pos[i].map(|c| c as u16),
                flags,
                plane: prep.plane[i],
                normal: prep.normal[i],
                coverage: prep.coverage[i],
                smooth: prep.smooth[i],
                height: [prep.side_height[2 * i], prep.side_height[2 * i + 1]],
                sent: [[0.0; 3]; 2],
            }
        }
    });
    records
}

/// A voxel's gathered light, both sides, and its link on its line: what one look writes,
/// in half a cache line.
#[derive(Clone, Copy)]
#[repr(C, align(32))]
struct Sides {
    light: [[f32; 3]; 2],
    /// The previous voxel of its run of one plane on its line, this direction.
    link: u32,
}

impl Default for Sides {
    fn default() -> Sides {
        Sides {
            light: [[0.0; 3]; 2],
            link: NONE,
        }
    }
}

/// What does not change between passes, per side: the weight of the directions in which a
/// black back or an uncovered part of a line is seen (`dark`), and of those through which
/// nothing is seen (`escape`). Measured by the first gather.
#[derive(Clone, Copy, Default)]
struct Geometry {
    dark: [f32; 2],
    escape: [f32; 2],
}

/// A pointer shared by the blocks of one direction, each writing only its own elements.
#[derive(Clone, Copy)]
struct Shared<T>(*mut T);
// SAFETY: see `Shared::at`: blocks write disjoint elements.
unsafe impl<T> Sync for Shared<T> {}
unsafe impl<T> Send for Shared<T> {}

impl<T> Shared<T> {
    /// # Safety
    /// `i` is in bounds and no other thread accesses element `i` meanwhile.
    #[inline]
    #[allow(clippy::mut_from_ref)]
    unsafe fn at(&self, i: usize) -> &mut T {
        unsafe { &mut *self.0.add(i) }
    }
}

/// One direction pair's gather, split into blocks of lines.
///
/// A block owns the lines whose first key lies in its range: the table entries of those
/// lines, and the sums of the voxels on them (a receiver gathers only into its own sums),
/// so blocks never write the same element and run in parallel.
struct PairSweep<'a> {
    /// Per slice: the shear plus the key range's origin, per key component.
    offsets: &'a [(i64, i64)],
    prep: &'a Prepared,
    values: &'a [[f32; 3]],
    records: &'a [Record],
    order: &'a crate::geom::order::SliceOrder,
    rows: &'a [u32],
    dims_e: i64,
    frame: LineFrame,
    width: usize,
    unit: Vec3,
    weight: f32,
    table: Shared<Entry>,
    sides: Shared<Sides>,
    /// Where the first gather measures the [`Geometry`].
    geometry: Shared<Geometry>,
    /// What a gather along `+sigma` (`-sigma`) sees of the sky when nothing is in the way.
    sky_ahead: [f32; 3],
    sky_back: [f32; 3],
    /// Where the first gather measures the sky's light; null when it does not.
    sky: Shared<[[f32; 3]; 2]>,
}

impl PairSweep<'_> {
    /// Sweep the lines whose first key lies in `lines`, slices ascending: every voxel looks
    /// back (along `-sigma`) at the last voxel before its run (of one plane, or
    /// [linked](Prepared::linked) through a curved surface or a convex edge), and the
    /// voxels of the run it ends look ahead (along `+sigma`) at it. Where the voxel seen
    /// leaves part of the line passing a convex edge's outline, that part looks on: back
    /// at the voxel before the seen one's run, ahead (deferred until the next run comes)
    /// at the next run. One walk serves both members of the pair, as in the seed:
    /// consecutive voxels of a line exchange light.
    fn block<const MEASURE: bool>(&self, lines: (i64, i64), stamp: u32) {
        let slices = self.order.slices();
        let stride = self.dims_e as usize + 1;
        let back = -self.unit;
        for t in 0..slices {
            let (shift, shift_f) = self.offsets[t];
            let lo = (lines.0 + shift).clamp(0, self.dims_e) as usize;
            let hi = (lines.1 + shift).clamp(0, self.dims_e) as usize;
            let row = &self.rows[t * stride..];
            let run = &self.order.voxels[row[lo] as usize..row[hi] as usize];
            for (j, &i) in run.iter().enumerate() {
                // Receivers of the slice are scattered in memory for two of the three axes:
                // ask for them early.
                if let Some(&next) = run.get(j + PREFETCH) {
                    prefetch(&self.records[next as usize]);
                    prefetch(self.sides.0.wrapping_add(next as usize));
                }
                let r = &self.records[i as usize];
                let ke = (r.pos[self.frame.e] as i64 - shift) as usize;
                let kf = (r.pos[self.frame.f] as i64 - shift_f) as usize;
                // SAFETY: line `(ke, kf)` belongs to this block (ke in `lines`), inside the
                // table the pass sized for this frame; voxel `i` lies on it.
                let (entry, link) = unsafe {
                    (
                        self.table.at(ke * self.width + kf),
                        &mut self.sides.at(i as usize).link,
                    )
                };
                *link = NONE;
                if entry.stamp != stamp {
                    *entry = entry.after(stamp, r.plane, i, r.flags);
                    self.look::<MEASURE>(i, back, NONE, 1.0, false);
                } else if entry.plane == r.plane
                    || (r.smooth != NONE && self.smooth_linked(entry.last, r))
                    || ((r.flags & CONVEX != 0 || entry.last_convex)
                        && self
                            .prep
                            .edge_linked(entry.last as usize, i as usize, self.frame.d))
                {
                    // A grazing line crossing its own plane again, its own curved
                    // surface's next voxel, or a convex edge and its faces' voxels:
                    // passed through.
                    *link = entry.last;
                    entry.last = i;
                    entry.last_convex = r.flags & CONVEX != 0;
                    entry.plane = r.plane;
                    self.look_through::<MEASURE>(i, back, entry.before, entry.past);
                } else {
                    // The run met last looks ahead at `i`; what it leaves uncovered of
                    // the line is seen past it when the next run comes.
                    self.run_looks::<MEASURE>(entry.last, i, 1.0, None);
                    // The run before it saw this run's first voxel: where that voxel
                    // leaves the line uncovered, it sees `i`.
                    self.run_looks::<MEASURE>(entry.before, i, 0.0, Some(entry.first));
                    self.look_through::<MEASURE>(i, back, entry.last, entry.before);
                    *entry = entry.after(stamp, r.plane, i, r.flags);
                }
            }
        }
        if !MEASURE {
            return;
        }
        // The last run of each line looks ahead at nothing, and so does what the run
        // before it sees past it.
        for ke in lines.0 as usize..lines.1 as usize {
            for kf in 0..self.width {
                // SAFETY: this block's rows of the table.
                let entry = unsafe { self.table.at(ke * self.width + kf) };
                if entry.stamp != stamp {
                    continue;
                }
                self.run_looks::<MEASURE>(entry.last, NONE, 1.0, None);
                self.run_looks::<MEASURE>(entry.before, NONE, 0.0, Some(entry.first));
            }
        }
    }

    /// Every voxel of the run that ends at `last` (none for `NONE`) looks ahead at `seen`:
    /// with weight `through` when `through_voxel` is `None` (the look's uncovered part
    /// waits for the next run), else with the part of its line that voxel, the next run's
    /// first, left uncovered (and what `seen` leaves uncovered is dark); `Some(NONE)`
    /// when that first voxel covers every line through it, and nothing is looked at.
    #[inline(always)]
    fn run_looks<const MEASURE: bool>(
        &self,
        last: u32,
        seen: u32,
        through: f32,
        through_voxel: Option<u32>,
    ) {
        if through_voxel == Some(NONE) {
            return; // the first voxel covers every line through it
        }
        let ahead = self.unit;
        let mut k = last;
        while k != NONE {
            match through_voxel {
                None => {
                    self.look::<MEASURE>(k, ahead, seen, through, true);
                }
                Some(q) => {
                    let t = self.uncovered(k, ahead, q);
                    if t > 0.0 {
                        self.look::<MEASURE>(k, ahead, seen, t, false);
                    }
                }
            }
            // SAFETY: `k` lies on this block's line.
            k = unsafe { self.sides.at(k as usize).link };
        }
    }

    /// Voxel `i` looks along `view` at `seen` and, through the part of the line `seen`
    /// leaves uncovered, at `past`.
    #[inline(always)]
    fn look_through<const MEASURE: bool>(&self, i: u32, view: Vec3, seen: u32, past: u32) {
        let t = self.look::<MEASURE>(i, view, seen, 1.0, true);
        if t > 0.0 {
            self.look::<MEASURE>(i, view, past, t, false);
        }
    }

    /// Whether record `r`, met next on a line, continues the run of the line's last voxel
    /// `last` on one curved smooth surface (see [`crate::voxels::smooth_surface::smooth_link`]).
    #[inline]
    fn smooth_linked(&self, last: u32, r: &Record) -> bool {
        let q = &self.records[last as usize];
        let d = self.frame.d;
        crate::voxels::smooth_surface::smooth_link(
            (q.smooth, q.pos[d] as u32, q.normal),
            (r.smooth, r.pos[d] as u32, r.normal),
        )
    }

    /// What receiver `i` sees of voxel `seen` (not `NONE`) along `view`: its receiving
    /// side and cosine, and the radiosity, coverage and part seeing past that `seen`
    /// shows it (`None`: black). `None` when `i` does not receive (a backing voxel, or
    /// `view` in its plane).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn sight(
        &self,
        i: u32,
        view: Vec3,
        seen: u32,
    ) -> Option<(usize, f32, Option<([f32; 3], f32, f32)>)> {
        let r = &self.records[i as usize];
        if r.flags & BACKING != 0 {
            return None; // a backing voxel takes its surface's light
        }
        let c = r.normal.dot(view);
        let (side, cos) = if c > 0.0 {
            (0, c)
        } else if c < 0.0 {
            (1, -c)
        } else {
            return None;
        };
        if seen == NONE {
            return Some((side, cos, None));
        }
        let q = &self.records[seen as usize];
        let light = -view;
        let shown = if q.flags & EDGE != 0 {
            let black_back = side == 1 && r.flags & TWO_SIDED == 0;
            self.prep
                .seen_from(seen as usize, light, surface_point(r, side, q), black_back)
                .map(|shown| (shown.radiosity(self.values), shown.cover, shown.past))
        } else {
            seen_plain(r, side, q, light).map(|(v, cover)| (v, cover, 0.0))
        };
        Some((side, cos, shown))
    }

    /// The part of receiver `i`'s line along `view` that voxel `q` leaves uncovered.
    #[inline]
    fn uncovered(&self, i: u32, view: Vec3, q: u32) -> f32 {
        match self.sight(i, view, q) {
            Some((_, _, Some((_, _, past)))) => past,
            _ => 0.0,
        }
    }

    /// Voxel `i`, on one of this block's lines, gathers along `view` from voxel `seen`
    /// (`NONE`: nothing is seen, the light escapes), with `through` of the line's weight.
    /// Returns the weight of the part of the line that `seen` leaves uncovered when
    /// `passes` (the caller looks past it), else counts that part dark and returns 0.
    #[inline(always)]
    fn look<const MEASURE: bool>(
        &self,
        i: u32,
        view: Vec3,
        seen: u32,
        through: f32,
        passes: bool,
    ) -> f32 {
        let Some((side, cos, shown)) = self.sight(i, view, seen) else {
            return 0.0;
        };
        let w = cos * self.weight * through;
        // SAFETY: voxel `i` lies on a line of this block.
        let (sums, geometry) = unsafe { (self.sides.at(i as usize), self.geometry.0) };
        // SAFETY: as `sums`; only dereferenced while measuring, when it is allocated.
        let geometry = || unsafe { &mut *geometry.add(i as usize) };
        if seen == NONE {
            if MEASURE {
                geometry().escape[side] += w;
                if !self.sky.0.is_null() {
                    let sky = if view.dot(self.unit) > 0.0 {
                        self.sky_ahead
                    } else {
                        self.sky_back
                    };
                    // SAFETY: as `sums`; non-null only while measuring with a sky.
                    let a = unsafe { &mut self.sky.at(i as usize)[side] };
                    for c in 0..3 {
                        a[c] += sky[c] * w;
                    }
                }
            }
            return 0.0;
        }
        match shown {
            None => {
                if MEASURE {
                    geometry().dark[side] += w;
                }
                0.0
            }
            Some((v, cover, past)) => {
                // As in `PassSums::add_near`: of the uncovered part, `past` sees past
                // `seen` and the rest is dark.
                let a = &mut sums.light[side];
                a[0] += v[0] * w * cover;
                a[1] += v[1] * w * cover;
                a[2] += v[2] * w * cover;
                let passed = if passes { past } else { 0.0 };
                if MEASURE {
                    geometry().dark[side] += w * (1.0 - cover - passed).max(0.0);
                }
                through * passed
            }
        }
    }
}

/// `n` copies of `value`, backed by huge pages where the kernel can. A look reads voxels
/// all over the scene: with 4 KiB pages nearly every one is a TLB miss once the data
/// outgrow the few megabytes the TLB covers. The advice is given before the pages are
/// first touched, when the kernel can still choose.
fn huge_vec<T: Clone>(n: usize, value: T) -> Vec<T> {
    let mut v = Vec::with_capacity(n);
    #[cfg(target_os = "linux")]
    {
        const HUGE: usize = 2 << 20;
        let start = v.as_mut_ptr() as usize;
        let end = start + n * std::mem::size_of::<T>();
        let (from, to) = (start.next_multiple_of(HUGE), end / HUGE * HUGE);
        if to > from {
            // SAFETY: advice on memory this slice owns; it changes no contents.
            unsafe {
                libc::madvise(from as *mut libc::c_void, to - from, libc::MADV_HUGEPAGE);
            }
        }
    }
    v.resize(n, value);
    v
}

/// How many receivers ahead to prefetch.
const PREFETCH: usize = 16;

#[inline(always)]
fn prefetch<T>(p: *const T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is a hint; it never faults, whatever the address.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>(p as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

/// Where receiver side `(p, p_side)` stands (its centre moved onto its plane) relative to
/// voxel `q`'s centre, voxels: what decides the side of `q` it sees.
#[inline]
fn surface_point(p: &Record, p_side: usize, q: &Record) -> Vec3 {
    let n_p = if p_side == 0 { p.normal } else { -p.normal };
    Vec3::new(
        p.pos[0] as f32 - q.pos[0] as f32,
        p.pos[1] as f32 - q.pos[1] as f32,
        p.pos[2] as f32 - q.pos[2] as f32,
    ) - n_p * p.height[p_side]
}

/// [`Prepared::seen`] for a voxel `q` on one plane, from its record: the radiosity it shows
/// receiver side `(p, p_side)` and its coverage; `None` for a black back.
#[inline]
fn seen_plain(p: &Record, p_side: usize, q: &Record, light: Vec3) -> Option<([f32; 3], f32)> {
    let two_sided = p.flags & TWO_SIDED != 0;
    if p_side == 1 && !two_sided && q.flags & BACKING != 0 {
        return None;
    }
    let c = q.normal.dot(surface_point(p, p_side, q)) + q.height[0];
    let facing = if c == 0.0 { q.normal.dot(light) } else { c };
    let side = if facing >= 0.0 {
        0
    } else if q.flags & TWO_SIDED != 0 {
        1
    } else {
        return None;
    };
    Some((q.sent[side], q.coverage))
}

/// One line-table entry: the last voxel of the run met last on the line, the last voxel
/// before that run (what the run sees back), the last voxel before the run that one ends
/// (what is seen past it, where it leaves part of the line uncovered), and the run's first
/// voxel where lines may pass part of it (`NONE` otherwise: the common case needs no read
/// of its record). Whether the last voxel is on a convex edge saves another.
#[derive(Clone, Copy)]
struct Entry {
    stamp: u32,
    plane: u32,
    first: u32,
    last: u32,
    before: u32,
    past: u32,
    last_convex: bool,
}

impl Entry {
    const EMPTY: Entry = Entry {
        stamp: 0,
        plane: 0,
        first: NONE,
        last: NONE,
        before: NONE,
        past: NONE,
        last_convex: false,
    };

    /// A line's entry once voxel `i` of plane `plane` and record flags `flags` starts a
    /// run on it, after the run of this entry (none when `self` is from another sweep).
    #[inline]
    fn after(&self, stamp: u32, plane: u32, i: u32, flags: u16) -> Entry {
        let (before, past) = if self.stamp == stamp {
            (self.last, self.before)
        } else {
            (NONE, NONE)
        };
        Entry {
            stamp,
            plane,
            first: if flags & CONVEX != 0 { i } else { NONE },
            last: i,
            before,
            past,
            last_convex: flags & CONVEX != 0,
        }
    }

    /// Meet voxel `i` of plane `plane` on this line in sweep `stamp`: returns the voxel it
    /// sees back along the line (the last one before its run) and the one seen past that,
    /// either `NONE`. `linked(last)` tells whether `i` continues the run of the line's last
    /// voxel though of another plane.
    #[inline]
    fn step(
        &mut self,
        stamp: u32,
        plane: u32,
        i: u32,
        linked: impl FnOnce(u32) -> bool,
    ) -> (u32, u32) {
        if self.stamp == stamp && (self.plane == plane || linked(self.last)) {
            self.plane = plane;
            self.last = i;
            return (self.before, self.past);
        }
        *self = self.after(stamp, plane, i, 0);
        (self.before, self.past)
    }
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
                let p = prep.pos[i];
                let ke = (p[frame.e] as i64 - oe - e0) as usize;
                let kf = (p[frame.f] as i64 - of - f0) as usize;
                let linked = |last: u32| prep.linked(last as usize, i, frame.d);
                let (seen, past) =
                    self.table[ke * width + kf].step(stamp, prep.plane[i], i as u32, linked);
                let Some((side, cos)) = prep.receiving(i, view) else {
                    continue;
                };
                let shown = |q: u32| (q != NONE).then(|| prep.seen(q as usize, light, i, side));
                let w_past = self
                    .sums
                    .add_near(2 * i + side, shown(seen), cos * weight, mode);
                if w_past > 0.0 {
                    self.sums.add(2 * i + side, shown(past), w_past, mode);
                }
            }
        }
    }
}
