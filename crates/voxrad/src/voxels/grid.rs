//! The grid a scene is voxelised on.

use crate::base::error::Result;
use crate::geom::grid::{Grid, MARGIN};
use crate::scene::Scene;

/// The grid [`voxelize`](crate::voxels::voxelize::voxelize) uses for `scene` at
/// `resolution`. With solids on one lattice (see [`Scene::solid_lattice`]) and
/// `resolution` their native one ([`Scene::native_resolution`]), the grid is that lattice:
/// same voxel size, origin on a lattice point, an empty margin around the bounds.
/// Otherwise [`Grid::for_bounds`], and solids are resampled.
pub fn scene_grid(scene: &Scene, resolution: u32) -> Result<Grid> {
    let (min, max) = scene.bounds();
    match scene.solid_lattice() {
        Some((h, anchor)) if scene.native_resolution() == Some(resolution) => {
            let lo = ((min - anchor) / h).floor() - MARGIN as f64;
            let origin = anchor + lo * h;
            let dims = [0, 1, 2].map(|a| {
                let cells = ((max[a] - origin[a]) / h - 1e-9).ceil().max(1.0);
                cells as u32 + MARGIN
            });
            Ok(Grid {
                origin,
                voxel_size: h,
                dims,
            })
        }
        _ => Grid::for_bounds(min, max, resolution),
    }
}
