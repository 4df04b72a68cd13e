//! The fast pass: every direction pair's lines swept slice by slice with a line table.
//!
//! Per direction pair, the voxels are walked slice by slice along the dominant axis (the
//! [`order`](crate::geom::order) module), so every line's voxels come in line order. A table
//! indexed by line key holds the last voxel met on each line; the voxel's predecessor is
//! its table entry. Walking the slices one way gathers `-sigma`, the other way `+sigma`.
//! Nothing is stored per direction, nothing is sorted per direction.

use std::ops::Range;

use rayon::prelude::*;

use crate::base::error::Result;
use crate::geom::directions::{Direction, DirectionSet};
use crate::geom::lines::LineFrame;
use crate::geom::order::{Orders, SliceOrder};
use crate::transport::prepared::{NONE, Prepared};
use crate::transport::progress::Ticker;
use crate::transport::sums::{Mode, PassSums};

mod entry;
mod memory;
mod pair;
mod record;
mod scatter;
mod visits;

use entry::Entry;
use memory::{Shared, huge_vec};
use pair::{Groups, PairSweep};
use record::{Record, arrange, record_flags};
use scatter::Sweeper;
use visits::Visits;

/// The fast solver's state across passes: the slice counts and rows, the compact voxel
/// records, the links along runs, and the workers of the scatter passes. Each gather's
/// worker makes its own line table, one block of lines long.
///
/// Its first gather measures what does not change between passes (the escape and dark
/// weights, the sky's light) and hands them over in its sums; later gathers hand over
/// only the gathered light, and their callers keep the first's (see [`PassSums`]).
pub(crate) struct LineSweep<'d> {
    /// Per axis, the number of slices. Each gather makes the slice order of an axis
    /// again when it lays the records out in it (a counting sort, a few milliseconds
    /// against the axis's sweeps), rather than hold three orders through the solve.
    slices: [usize; 3],
    /// The three slice orders, for the scatter passes (`conserve`) only, made by the
    /// first.
    scatter_orders: Option<Orders>,
    /// Per axis: `rows[axis][t * (dims_e + 1) + x]` is the position in that axis's slice
    /// order of the first voxel of slice `t` whose coordinate on the frame's `e` axis is at
    /// least `x`, so a block of lines finds its voxels in each slice in O(1).
    rows: [Vec<u32>; 3],
    dims: [u32; 3],
    pairs: &'d [Direction],
    /// The voxels' records, in the slice order of the axis whose pairs are being swept.
    records: Vec<Record>,
    /// Per voxel of the scene, its record's flags.
    flags: Vec<u16>,
    /// Per voxel, the previous voxel of its run on its line (see [`PairSweep`]).
    links: Vec<u32>,
    /// Whether the first gather has measured the escape and dark weights and the sky.
    measured: bool,
    offsets: Vec<(i64, i64)>,
    /// With several light groups: per side, the colours each shows and gathers this pass.
    group_sent: Vec<[f32; 3]>,
    group_light: Vec<[f32; 3]>,
    /// Scatter passes (balancing with `conserve`) sweep chunks of this many pairs, one a
    /// worker at a time.
    chunk: usize,
    workers: Vec<Sweeper>,
    /// Whether plain voxels take the fast tier (always, but in the tests that compare
    /// the tiers).
    fast_tier: bool,
    /// Receiver visits of the gathers so far: all of them, and those the fast tier
    /// served whole.
    visits: Visits,
}

/// Rows of lines (consecutive first keys) per block. A block's lines sweep a slab of the
/// scene this many voxels thick, whose voxels' data stay in cache between a voxel's visit
/// and its successor's on the same line: blocks are the cache tiles. Fixed, so that
/// results do not depend on the thread count.
pub(crate) const BLOCK_ROWS: i64 = 4;

impl<'d> LineSweep<'d> {
    /// The sweep of `prep`'s voxels on a grid of `dims`. Its parallel blocks rely on the
    /// voxels being sorted by position inside the grid and on 16-bit coordinates. A
    /// [`VoxelScene`](crate::voxels::model::VoxelScene) keeps them so behind private
    /// fields; being unsafe to get wrong, it is checked anyway (O(N)).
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
        let inside = prep
            .voxels
            .iter()
            .all(|v| (0..3).all(|a| v.pos[a] < dims[a]));
        let sorted = prep.voxels.windows(2).all(|w| w[0].pos < w[1].pos);
        if !inside || !sorted {
            return Err(crate::Error::input(
                "voxel scene: voxels must lie inside the grid, sorted by position, one per cell",
            ));
        }
        Ok(Self::checked(prep, dims, dirs))
    }

    fn checked(prep: &Prepared, dims: [u32; 3], dirs: &'d DirectionSet) -> LineSweep<'d> {
        let chunk = dirs.pairs.len().div_ceil(64).max(1);
        let rows = [0, 1, 2].map(|d| slice_rows(&slice_order(prep, dims, d), prep, dims, d));
        LineSweep {
            slices: dims.map(|n| n as usize),
            scatter_orders: None,
            rows,
            dims,
            pairs: &dirs.pairs,
            records: huge_vec(prep.voxels.len(), Record::default()),
            flags: record_flags(prep),
            links: huge_vec(prep.voxels.len(), NONE),
            measured: false,
            offsets: Vec::new(),
            group_sent: Vec::new(),
            group_light: Vec::new(),
            chunk,
            workers: Vec::new(),
            fast_tier: true,
            visits: Visits::default(),
        }
    }

    /// One pass over the direction pairs `share` (indices into the set's pairs; all of
    /// them but for a worker of a cluster), ticking `ticker` after each unit of work, one unit a
    /// direction pair; it stops with [`Error::Cancelled`](crate::Error::Cancelled) when the ticker says so.
    ///
    /// The result does not depend on the number of threads: a gather splits each direction's
    /// lines into a fixed number of blocks that write disjoint receivers and adds the
    /// directions in order; a scatter splits directions into a fixed number of chunks whose
    /// sums are added in a fixed order.
    pub fn pass(
        &mut self,
        prep: &Prepared,
        share: Range<usize>,
        mode: Mode,
        ticker: &Ticker,
    ) -> Result<PassSums> {
        let all: &'d [Direction] = self.pairs;
        let pairs = &all[share];
        match mode {
            Mode::Gather(values) => self.gather(prep, pairs, values, ticker),
            Mode::Scatter(_) => self.scatter(prep, pairs, mode, ticker),
        }
    }

    /// The gathers' receiver visits so far, and those the fast tier served whole.
    pub fn visits(&self) -> [u64; 2] {
        self.visits.counts()
    }

    fn scatter(
        &mut self,
        prep: &Prepared,
        pairs: &[Direction],
        mode: Mode,
        ticker: &Ticker,
    ) -> Result<PassSums> {
        let chunks: Vec<&[Direction]> = pairs.chunks(self.chunk).collect();
        if self.workers.is_empty() {
            // Only `conserve` scatters: the workers' sums are allocated when it does.
            let workers = rayon::current_num_threads().max(1).min(chunks.len().max(1));
            self.workers = (0..workers)
                .map(|_| Sweeper::new(self.links.len() * 2))
                .collect();
        }
        let mut total = PassSums::new(2 * prep.voxels.len());
        let dims = self.dims;
        let orders = &*self.scatter_orders.get_or_insert_with(|| Orders {
            by_axis: [0, 1, 2].map(|d| slice_order(prep, dims, d)),
        });
        for wave in chunks.chunks(self.workers.len().max(1)) {
            self.workers[..wave.len()]
                .par_iter_mut()
                .zip(wave.par_iter())
                .for_each(|(sweeper, dirs)| {
                    sweeper.sums.clear();
                    for d in dirs.iter() {
                        sweeper.pair(prep, orders, dims, d, mode);
                    }
                });
            ticker.tick(wave.iter().map(|dirs| dirs.len() as u64).sum())?;
            // Fixed order of addition: independent of the thread count.
            for sweeper in &self.workers[..wave.len()] {
                total.add_all(&sweeper.sums);
            }
        }
        Ok(total)
    }

    fn gather(
        &mut self,
        prep: &Prepared,
        pairs: &[Direction],
        values: &[[f32; 3]],
        ticker: &Ticker,
    ) -> Result<PassSums> {
        // Several groups' colours do not fit the record: they travel beside it.
        let g = prep.groups;
        if g > 1 {
            let owner = |i: usize| match prep.proxy[i] {
                NONE => i,
                p => p as usize,
            };
            self.group_sent.clear();
            self.group_sent
                .extend((0..2 * prep.voxels.len() * g).map(|kg| {
                    let (k, group) = (kg / g, kg % g);
                    values[(2 * owner(k / 2) + k % 2) * g + group]
                }));
            self.group_light.clear();
            self.group_light.resize(2 * prep.voxels.len() * g, [0.0; 3]);
        }
        // Each pass gathers into a new array, which its sums take with no copy.
        let measure = !self.measured;
        let sides = 2 * prep.voxels.len();
        let mut out = Gathered {
            light: match g {
                1 => huge_vec(sides, [0.0f32; 3]),
                _ => Vec::new(),
            },
            // What the first gather measures, per side, handed over in its sums as they
            // are: no conversion adds to the peak.
            dark: match measure {
                true => huge_vec(prep.voxels.len(), [0.0f32; 2]),
                false => Vec::new(),
            },
            escape: match measure {
                true => huge_vec(prep.voxels.len(), [0.0f32; 2]),
                false => Vec::new(),
            },
            sky: match prep.sky {
                Some(_) if measure => vec![[0.0f32; 3]; sides],
                _ => Vec::new(),
            },
        };
        // The pairs of each axis in turn, with the records in that axis's slice order: a
        // slice's receivers are then a stream, and the voxels its lines met before lie in
        // the block's parts of the slices behind. Within an axis, pairs keep their order.
        let frames: Vec<LineFrame> = pairs.iter().map(|d| LineFrame::new(d.v)).collect();
        for axis in 0..3 {
            if frames.iter().all(|f| f.d != axis) {
                continue;
            }
            let order = slice_order(prep, self.dims, axis).voxels;
            let shown = (g == 1).then_some(values);
            arrange(&mut self.records, prep, &self.flags, &order, shown);
            drop(order);
            for (d, &frame) in pairs.iter().zip(&frames).filter(|(_, f)| f.d == axis) {
                self.gather_pair(prep, d, frame, values, measure, &mut out);
                ticker.tick(1)?;
            }
        }
        let Gathered {
            light,
            dark,
            escape,
            sky,
        } = out;
        let acc = if g == 1 {
            light
        } else {
            std::mem::take(&mut self.group_light)
        };
        self.measured = true;
        Ok(PassSums {
            acc,
            col: Vec::new(), // only scatters collect
            escape: escape.into_flattened(),
            dark: dark.into_flattened(),
            sky,
        })
    }

    /// Gather pair `d` (of frame `frame`) into `out`, the records being in the slice order
    /// of the frame's axis.
    fn gather_pair(
        &mut self,
        prep: &Prepared,
        d: &Direction,
        frame: LineFrame,
        values: &[[f32; 3]],
        measure: bool,
        out: &mut Gathered,
    ) {
        let g = prep.groups;
        let ((e0, e1), (f0, f1)) = frame.key_range(self.dims);
        let (rows, width) = (e1 - e0, (f1 - f0) as usize);
        // The shear of every slice, once for all blocks (two divisions a slice).
        let slices = self.slices[frame.d];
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
            sky: Shared(if out.sky.is_empty() {
                std::ptr::null_mut()
            } else {
                out.sky.as_mut_ptr()
            }),
            offsets: &self.offsets,
            prep,
            values,
            records: &self.records,
            slices,
            rows: &self.rows[frame.d],
            dims_e: self.dims[frame.e] as i64,
            frame,
            width,
            unit: d.unit.as_vec3(),
            weight: (d.factor / std::f64::consts::PI) as f32,
            light: Shared(out.light.as_mut_ptr()),
            fast_tier: self.fast_tier,
            visits: &self.visits,
            links: Shared(self.links.as_mut_ptr()),
            dark: Shared(out.dark.as_mut_ptr()),
            escape: Shared(out.escape.as_mut_ptr()),
            groups: (g > 1).then(|| Groups {
                count: g,
                sent: &self.group_sent,
                values,
                light: Shared(self.group_light.as_mut_ptr()),
            }),
        };
        let blocks = (rows + BLOCK_ROWS - 1) / BLOCK_ROWS;
        // Each worker's line table holds one block's rows: small enough to stay in
        // cache, and no table the size of the grid's cross-section. A block's stamp,
        // its index plus one, tells its entries from those of the worker's blocks
        // before (a fresh table's are 0).
        let block_table = || vec![Entry::EMPTY; BLOCK_ROWS as usize * width];
        (0..blocks)
            .into_par_iter()
            .for_each_init(block_table, |table, b| {
                let lines = (b * BLOCK_ROWS, ((b + 1) * BLOCK_ROWS).min(rows));
                let stamp = b as u32 + 1;
                if measure {
                    sweep.block::<true>(lines, stamp, table);
                } else {
                    sweep.block::<false>(lines, stamp, table);
                }
            });
    }
}

/// What a gather pass writes, by the scene's voxel index: the light per side (with a
/// single light group), and with the first gather the dark and escape weights and the
/// sky's light per side (when there is a sky), as [`PassSums`] holds them.
struct Gathered {
    light: Vec<[f32; 3]>,
    dark: Vec<[f32; 2]>,
    escape: Vec<[f32; 2]>,
    sky: Vec<[f32; 3]>,
}

/// The slice order of `prep`'s voxels along axis `d` of a grid of `dims`.
fn slice_order(prep: &Prepared, dims: [u32; 3], d: usize) -> SliceOrder {
    SliceOrder::by_slice(prep.voxels.len(), dims[d], |i| prep.voxels[i].pos[d])
}

/// Per slice of `order` (axis `d`), where each row of the frame's `e` axis starts.
fn slice_rows(order: &SliceOrder, prep: &Prepared, dims: [u32; 3], d: usize) -> Vec<u32> {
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
            while j < slice.len() && (prep.voxels[slice[j] as usize].pos[e] as usize) < x {
                j += 1;
            }
            *r = (start + j) as u32;
        }
    }
    rows
}

/// Per line, what a line table holds.
pub(crate) const BYTES_PER_LINE: usize = std::mem::size_of::<Entry>();

/// Per voxel, what a gather pass holds: a record, a link, its record's flags and its two
/// sides' light.
pub(crate) const BYTES_PER_VOXEL: usize = std::mem::size_of::<Record>()
    + std::mem::size_of::<u32>()
    + std::mem::size_of::<u16>()
    + 2 * std::mem::size_of::<[f32; 3]>();

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::scene::Scene;
    use crate::transport::progress::Ticker;
    use crate::voxels::voxelize::voxelize;

    /// A UV sphere of `rings` x `2 rings` quads, for a curved mesh's voxels.
    fn add_sphere(scene: &mut Scene, centre: DVec3, radius: f64, rings: usize, m: u32) {
        let mut vertices = Vec::new();
        for a in 0..=rings {
            for b in 0..2 * rings {
                let (theta, phi) = (
                    std::f64::consts::PI * a as f64 / rings as f64,
                    std::f64::consts::PI * b as f64 / rings as f64,
                );
                let d = DVec3::new(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                );
                vertices.push(centre + radius * d);
            }
        }
        let at = |a: usize, b: usize| a * 2 * rings + b % (2 * rings);
        let mut faces = Vec::new();
        for a in 0..rings {
            for b in 0..2 * rings {
                let (p, q, r, s) = (at(a, b), at(a + 1, b), at(a + 1, b + 1), at(a, b + 1));
                if a > 0 {
                    faces.push([p, q, s]);
                }
                if a + 1 < rings {
                    faces.push([q, r, s]);
                }
            }
        }
        scene.add_mesh(&vertices, &faces, m, false).unwrap();
    }

    /// Two gathers (the measuring one, then a later one) over every pair of `dirs`, with
    /// the fast tier or without it.
    fn gathers(prep: &Prepared, dims: [u32; 3], dirs: &DirectionSet, fast: bool) -> [PassSums; 2] {
        let values: Vec<[f32; 3]> = (0..2 * prep.voxels.len())
            .map(|k| {
                [
                    0.1 + (k % 7) as f32 * 0.13,
                    0.2 + (k % 5) as f32 * 0.11,
                    0.3,
                ]
            })
            .collect();
        let mut sweep = LineSweep::new(prep, dims, dirs).unwrap();
        sweep.fast_tier = fast;
        let all = 0..dirs.pairs.len();
        let mut pass = || {
            let mode = Mode::Gather(&values);
            sweep
                .pass(prep, all.clone(), mode, &Ticker::silent())
                .unwrap()
        };
        let sums = [pass(), pass()];
        let [visits, served] = sweep.visits();
        assert_eq!(visits, 2 * (dirs.pairs.len() * prep.voxels.len()) as u64);
        assert_eq!(served > 0, fast, "{served} of {visits} visits served fast");
        sums
    }

    /// The fast tier gives bit for bit what the exact rules give: on the Cornell box
    /// (edges, convex corners, the open front's rims, backings), on a curved mesh beside a
    /// free-standing quad under a sky (curved runs, free rims, escaping light), and with a
    /// distance-limited occlusion (whose measuring pass keeps the slow tier).
    #[test]
    fn fast_tier_agrees_bit_for_bit_with_the_exact_rules() {
        let cornell = Scene::builtin("cornell").unwrap();
        let mut curved = Scene::new("sphere and quad");
        let m = curved.add_material("white", [0.6; 3], [0.0; 3]);
        add_sphere(&mut curved, DVec3::new(0.5, 0.5, 0.45), 0.3, 12, m);
        let quad = [[0.05, 0.05], [0.95, 0.05], [0.95, 0.95], [0.05, 0.95]];
        curved.add_quad(quad.map(|[x, y]| DVec3::new(x, y, 0.1)), m, true);
        curved.sky = Some(crate::scene::Sky::new([0.9, 0.8, 0.7], [0.3; 3], DVec3::Z).unwrap());
        // The rare records' data read from the scene: partly covered voxels (the slow
        // tier's), and the backs of two-sided ones (the free quad's).
        let (mut partial, mut two_sided) = (0, 0);
        for (scene, resolution, reach) in [
            (&cornell, 40, None),
            (&curved, 48, None),
            (&cornell, 32, Some(4.0)),
        ] {
            let vs = voxelize(scene, resolution).unwrap();
            let dirs = DirectionSet::with_at_least(80);
            let mut prep = Prepared::new(&vs, &dirs);
            prep.ao_reach = reach;
            let flags = record_flags(&prep);
            partial += flags.iter().filter(|&&f| f & record::PARTIAL != 0).count();
            two_sided += flags
                .iter()
                .filter(|&&f| f & record::TWO_SIDED != 0)
                .count();
            let dims = vs.grid().dims;
            let fast = gathers(&prep, dims, &dirs, true);
            let exact = gathers(&prep, dims, &dirs, false);
            for (f, e) in fast.iter().zip(&exact) {
                let bits =
                    |v: &[[f32; 3]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
                let bits1 = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert!(
                    bits(&f.acc) == bits(&e.acc),
                    "{}: gathered light",
                    scene.name
                );
                assert!(
                    bits1(&f.escape) == bits1(&e.escape),
                    "{}: escape",
                    scene.name
                );
                assert!(bits1(&f.dark) == bits1(&e.dark), "{}: dark", scene.name);
                assert!(bits(&f.sky) == bits(&e.sky), "{}: sky", scene.name);
            }
            assert!(fast[0].acc.iter().flatten().any(|&x| x > 0.0));
            assert_eq!(
                fast[0].sky.is_empty(),
                scene.sky.is_none(),
                "{}",
                scene.name
            );
        }
        assert!(
            partial > 0 && two_sided > 0,
            "{partial} partial, {two_sided} two-sided"
        );
    }
}
