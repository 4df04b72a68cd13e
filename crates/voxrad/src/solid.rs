//! Solids: voxel inputs (MagicaVoxel models, labelled volumes) as dense label grids.
//!
//! A solid is already voxels; what the solver needs from it is its *surface*: the solid
//! voxels a line can reach, with a normal estimated on the digital surface. The extraction
//! lives with the solid so that the voxeliser only merges its result with the triangles'.

use std::borrow::Cow;

use glam::DVec3;

use crate::voxelize::Grid;
use crate::{Error, Result};

/// Most cells a solid may hold (2 GiB of labels): loaders and resampling refuse more
/// before allocating.
pub const MAX_CELLS: u64 = 1 << 30;

/// A dense grid of labels: cell `(i, j, k)` covers
/// `origin + voxel_size * [i, i+1] x [j, j+1] x [k, k+1]` and holds `labels[(k * dims[1] +
/// j) * dims[0] + i]` (x fastest). Label 0 is empty; label `l > 0` is solid, of scene
/// material `materials[l]` (`materials[0]` is unused).
#[derive(Clone, Debug, PartialEq)]
pub struct Solid {
    pub origin: DVec3,
    pub voxel_size: f64,
    pub dims: [u32; 3],
    pub labels: Vec<u16>,
    pub materials: Vec<u32>,
}

impl Solid {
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
    /// origin on a grid corner), else resampled by nearest cell at the grid's cell
    /// centres; with the grid position of its cell `(0, 0, 0)`.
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
                "solid: resampled to {dims:?} voxels ({cells} cells), more than {MAX_CELLS}; \
                 use a lower resolution"
            )));
        }
        let [dx, dy, dz] = dims.map(|d| d as u32);
        let mut labels = Vec::with_capacity(cells as usize);
        for k in 0..dz {
            for j in 0..dy {
                for i in 0..dx {
                    let c = grid.center([lo.x as u32 + i, lo.y as u32 + j, lo.z as u32 + k]);
                    let q = ((c - self.origin) / self.voxel_size).floor();
                    labels.push(self.label([q.x as i64, q.y as i64, q.z as i64]));
                }
            }
        }
        let solid = Solid {
            origin: grid.origin + lo * h,
            voxel_size: h,
            dims: [dx, dy, dz],
            labels,
            materials: self.materials.clone(),
        };
        Ok((Cow::Owned(solid), [lo.x as i64, lo.y as i64, lo.z as i64]))
    }
}
