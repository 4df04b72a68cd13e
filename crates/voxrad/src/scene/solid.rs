//! Solids: voxel inputs (MagicaVoxel models, labelled volumes) as dense label grids.
//!
//! A solid is already voxels; what the solver needs from it is its *surface*: the solid
//! voxels a line can reach, with a normal estimated on the digital surface. The extraction
//! lives with the solid so that the voxeliser only merges its result with the triangles'.

use std::borrow::Cow;
use std::collections::HashMap;

use glam::DVec3;
use rayon::prelude::*;

use crate::base::limits::MAX_CELLS;
use crate::geom::grid::Grid;
use crate::{Error, Result};

/// A dense grid of labels: cell `(i, j, k)` covers
/// `origin + voxel_size * [i, i+1] x [j, j+1] x [k, k+1]` and holds `labels[(k * dims[1] +
/// j) * dims[0] + i]` (x fastest). Label 0 is empty; label `l > 0` is solid, of scene
/// material `materials[l]` (`materials[0]` is unused).
#[derive(Clone, Debug, PartialEq)]
pub struct Solid {
    /// World position of cell `(0, 0, 0)`'s lowest corner.
    pub origin: DVec3,
    /// Edge of one cell, scene units.
    pub voxel_size: f64,
    /// Cells along x, y and z.
    pub dims: [u32; 3],
    /// One label a cell, x fastest: 0 empty, `l > 0` solid.
    pub labels: Vec<u16>,
    /// Scene material of each label (`materials[0]` unused).
    pub materials: Vec<u32>,
}

impl Solid {
    /// A solid of the label grid `labels` (x fastest, `dims` cells of `voxel_size` from
    /// `origin`) whose label `l > 0` is of scene material `material(l)`, or empty where
    /// that is `None`. Labels of one material share one solid label, numbered in label
    /// order, so that a segmentation's many labels cost one table entry per material.
    pub fn from_labels(
        origin: DVec3,
        voxel_size: f64,
        dims: [u32; 3],
        labels: &[u16],
        material: impl Fn(u16) -> Option<u32>,
    ) -> Solid {
        let mut compact = vec![0u16; 1 << 16];
        let mut materials = vec![u32::MAX];
        let mut by_material: HashMap<u32, u16> = HashMap::new();
        for l in 1..=u16::MAX {
            if let Some(m) = material(l) {
                compact[l as usize] = *by_material.entry(m).or_insert_with(|| {
                    materials.push(m);
                    (materials.len() - 1) as u16
                });
            }
        }
        Solid {
            origin,
            voxel_size,
            dims,
            labels: labels.iter().map(|&l| compact[l as usize]).collect(),
            materials,
        }
    }

    /// Index of cell `p` in `labels`.
    pub fn index(&self, p: [u32; 3]) -> usize {
        (p[2] as usize * self.dims[1] as usize + p[1] as usize) * self.dims[0] as usize
            + p[0] as usize
    }

    /// The label of cell `p`; 0 outside the grid.
    pub fn label(&self, p: [i64; 3]) -> u16 {
        if (0..3).any(|a| p[a] < 0 || p[a] >= self.dims[a] as i64) {
            return 0;
        }
        self.labels[self.index(p.map(|c| c as u32))]
    }

    /// World-space bounds `(min, max)` of the grid.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let d = DVec3::new(
            self.dims[0] as f64,
            self.dims[1] as f64,
            self.dims[2] as f64,
        );
        (self.origin, self.origin + d * self.voxel_size)
    }

    /// This solid on `grid`: itself when it lies on the grid's lattice (same voxel size,
    /// origin on a grid corner), else resampled; with the grid position of its cell
    /// `(0, 0, 0)`.
    ///
    /// Resampling keeps every solid cell: a thin wall must not open, or light leaks
    /// through it. Downsampling (grid cells larger than the solid's) is conservative: an
    /// output cell is solid when it overlaps any solid input cell (with positive volume),
    /// of the label most of those cells carry (ties: the lowest label). Any 26-path of
    /// empty output cells then runs through empty input cells, so a solid that is closed
    /// at its own resolution stays closed. Upsampling takes the label at each output
    /// cell's centre (every input cell holds one), and each solid input cell marks the
    /// output cell holding its centre should rounding have missed it. Both cost
    /// O(input cells + output cells).
    pub fn placed_on(&self, grid: &Grid) -> Result<(Cow<'_, Solid>, [i64; 3])> {
        let h = grid.voxel_size;
        let steps = (self.origin - grid.origin) / h;
        let on_lattice = (self.voxel_size - h).abs() <= 1e-9 * h
            && (steps - steps.round()).abs().max_element() < 1e-6;
        if on_lattice {
            let o = steps.round();
            return Ok((Cow::Borrowed(self), [o.x as i64, o.y as i64, o.z as i64]));
        }
        let (min, max) = self.bounds();
        let lo = grid.to_grid(min).floor().max(DVec3::ZERO);
        let hi = grid.to_grid(max).ceil();
        let dims = [0, 1, 2].map(|a| (hi[a].min(grid.dims[a] as f64) - lo[a]).max(0.0) as u64);
        let cells = dims.iter().product::<u64>();
        if cells > MAX_CELLS {
            return Err(Error::input(format!(
                "resampled to {dims:?} voxels ({cells} cells), more than {MAX_CELLS}; \
                 use a lower resolution"
            )));
        }
        let [dx, dy, dz] = dims.map(|d| d as u32);
        let origin = grid.origin + lo * h;
        let labels = if self.voxel_size < h {
            self.gather_overlaps(origin, h, [dx, dy, dz])
        } else {
            self.sample_centres(origin, h, [dx, dy, dz])
        };
        let solid = Solid {
            origin,
            voxel_size: h,
            dims: [dx, dy, dz],
            labels,
            materials: self.materials.clone(),
        };
        Ok((Cow::Owned(solid), [lo.x as i64, lo.y as i64, lo.z as i64]))
    }

    /// Downsampling: each output cell (of size `h`, from `origin`) takes the majority label
    /// of the solid input cells it overlaps, 0 if none.
    fn gather_overlaps(&self, origin: DVec3, h: f64, dims: [u32; 3]) -> Vec<u16> {
        // Per axis, the input cells each output cell overlaps by more than a rounding
        // sliver (cells that only touch it do not count: an aligned 2:1 downsampling must
        // not thicken walls).
        let ranges = |a: usize| -> Vec<(usize, usize)> {
            let n = self.dims[a] as f64;
            (0..dims[a])
                .map(|i| {
                    let t = |x: f64| (origin[a] + x * h - self.origin[a]) / self.voxel_size;
                    let q0 = (t(i as f64) + 1e-7).floor().clamp(0.0, n);
                    let q1 = (t(i as f64 + 1.0) - 1e-7).ceil().clamp(0.0, n);
                    (q0 as usize, (q1 as usize).max(q0 as usize))
                })
                .collect()
        };
        let (rx, ry, rz) = (ranges(0), ranges(1), ranges(2));
        let (nx, ny) = (self.dims[0] as usize, self.dims[1] as usize);
        let nlabels = self.materials.len().max(1);
        let slab = dims[0] as usize * dims[1] as usize;
        let mut labels = vec![0u16; slab * dims[2] as usize];
        labels
            .par_chunks_mut(slab.max(1))
            .zip(rz.par_iter())
            .for_each_init(
                || (vec![0u32; nlabels], Vec::new()),
                |(counts, touched), (out, &(z0, z1))| {
                    for (j, &(y0, y1)) in ry.iter().enumerate() {
                        for (i, &(x0, x1)) in rx.iter().enumerate() {
                            for z in z0..z1 {
                                for y in y0..y1 {
                                    let row = (z * ny + y) * nx;
                                    for &l in &self.labels[row + x0..row + x1] {
                                        if l != 0 {
                                            let l = usize::from(l).min(nlabels - 1);
                                            if counts[l] == 0 {
                                                touched.push(l);
                                            }
                                            counts[l] += 1;
                                        }
                                    }
                                }
                            }
                            let mut best = (0u32, 0usize);
                            for &l in touched.iter() {
                                let c = counts[l];
                                if c > best.0 || (c == best.0 && l < best.1) {
                                    best = (c, l);
                                }
                                counts[l] = 0;
                            }
                            touched.clear();
                            out[j * dims[0] as usize + i] = best.1 as u16;
                        }
                    }
                },
            );
        labels
    }

    /// Upsampling: each output cell takes the label at its centre; then every solid input
    /// cell makes sure the output cell holding its own centre is solid.
    fn sample_centres(&self, origin: DVec3, h: f64, dims: [u32; 3]) -> Vec<u16> {
        let [dx, dy, dz] = dims;
        let mut labels = Vec::with_capacity(dx as usize * dy as usize * dz as usize);
        for k in 0..dz {
            for j in 0..dy {
                for i in 0..dx {
                    let c = origin + (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * h;
                    let q = ((c - self.origin) / self.voxel_size).floor();
                    labels.push(self.label([q.x as i64, q.y as i64, q.z as i64]));
                }
            }
        }
        for z in 0..self.dims[2] {
            for y in 0..self.dims[1] {
                for x in 0..self.dims[0] {
                    let l = self.labels[self.index([x, y, z])];
                    if l == 0 {
                        continue;
                    }
                    let c = self.origin
                        + (DVec3::new(x as f64, y as f64, z as f64) + 0.5) * self.voxel_size;
                    let q = ((c - origin) / h).floor();
                    if (0..3).all(|a| q[a] >= 0.0 && q[a] < dims[a] as f64) {
                        let at = (q.z as usize * dy as usize + q.y as usize) * dx as usize
                            + q.x as usize;
                        if labels[at] == 0 {
                            labels[at] = l;
                        }
                    }
                }
            }
        }
        labels
    }
}
