//! The voxel grid: where voxel `(i, j, k)` lies in the scene.

use glam::DVec3;

use crate::base::error::{Error, Result};
use crate::base::limits::MAX_RESOLUTION;

/// Empty voxels kept around the scene bounds, so backings and lines near the boundary fit.
pub const MARGIN: u32 = 2;

/// The voxel grid: voxel `(i, j, k)` covers `origin + voxel_size * [i, i+1] x [j, j+1] x [k, k+1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// World position of the grid's corner: voxel `(0, 0, 0)`'s lowest corner.
    pub origin: DVec3,
    /// Edge of one voxel, scene units.
    pub voxel_size: f64,
    /// Voxels along x, y and z.
    pub dims: [u32; 3],
}

impl Grid {
    /// A grid with `resolution` voxels across the longest side of `[min, max]`, placed so
    /// that the bounds' faces pass through voxel centres (a wall on the bounds is one voxel
    /// thick rather than two).
    pub fn for_bounds(min: DVec3, max: DVec3, resolution: u32) -> Result<Grid> {
        if resolution == 0 || resolution > MAX_RESOLUTION {
            return Err(Error::input(format!(
                "resolution: must be in 1..={MAX_RESOLUTION}, got {resolution}"
            )));
        }
        let extent = max - min;
        let longest = extent.max_element();
        if !(longest.is_finite() && longest > 0.0) {
            return Err(Error::input(
                "scene: has no extent (no geometry, or all of it in one point)",
            ));
        }
        let voxel_size = longest / resolution as f64;
        let origin = min - (MARGIN as f64 + 0.5) * voxel_size;
        let dims = [0, 1, 2].map(|a| {
            let last = ((max[a] - origin[a]) / voxel_size).floor() as u32;
            last + MARGIN + 1
        });
        Ok(Grid {
            origin,
            voxel_size,
            dims,
        })
    }

    /// World position of the centre of voxel `p`.
    pub fn center(&self, p: [u32; 3]) -> DVec3 {
        self.origin + (DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) + 0.5) * self.voxel_size
    }

    /// World point to continuous grid coordinates (voxel `i` spans `[i, i+1]`).
    pub fn to_grid(&self, p: DVec3) -> DVec3 {
        (p - self.origin) / self.voxel_size
    }

    /// Whether integer position `p` is a voxel of the grid.
    pub fn contains(&self, p: [i64; 3]) -> bool {
        (0..3).all(|a| p[a] >= 0 && p[a] < self.dims[a] as i64)
    }
}
