//! Solids: voxel inputs (MagicaVoxel models, labelled volumes) as dense label grids.
//!
//! A solid is already voxels; what the solver needs from it is its *surface*: the solid
//! voxels a line can reach, with a normal estimated on the digital surface. The extraction
//! lives with the solid so that the voxeliser only merges its result with the triangles'.

use glam::DVec3;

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
}
