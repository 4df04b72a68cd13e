//! How many voxels a scene will make, known before voxelising it.

use crate::base::error::Result;
use crate::scene::Scene;
use crate::voxels::grid::scene_grid;

/// About how many surface voxels [`voxelize`](crate::voxels::voxelize::voxelize) makes of `scene` at `resolution`, without
/// voxelising: to refuse a run too big for memory before the big allocations.
///
/// A plane of area `A` with unit normal `n` crosses about `A |n|_1 / h^2` closed voxel
/// cubes of edge `h` (one layer seen along its dominant axis, thickened by its tilt); a
/// two-sided surface shares its voxels. The backings and edges where surfaces meet, and
/// triangles smaller than a voxel, add some: the cornell box at resolutions 128 to 580 has
/// 5 to 15 % more voxels than this. Capped at the grid's size.
pub fn estimate_voxels(scene: &Scene, resolution: u32) -> Result<u64> {
    let grid = scene_grid(scene, resolution)?;
    let h2 = grid.voxel_size * grid.voxel_size;
    // A solid's surface voxels are its 26-boundary cells (counted, O(cells)), in
    // proportion to the area: resampled by a factor k, about k^2 as many.
    let solid_voxels: f64 = scene
        .solids
        .iter()
        .map(|s| {
            let k = s.voxel_size / grid.voxel_size;
            crate::voxels::solid_surface::count_boundary(s) as f64 * k * k
        })
        .sum();
    let voxels: f64 = scene
        .triangles
        .iter()
        .map(|t| {
            let c = t.cross();
            let l1 = c.x.abs() + c.y.abs() + c.z.abs();
            // |cross| is twice the area, and its L1 over L2 norm is |n|_1: so the area
            // times |n|_1 is half the cross product's L1 norm.
            0.5 * l1 / h2
        })
        .sum();
    let cells = grid.dims.iter().map(|&d| d as f64).product::<f64>();
    Ok((voxels + solid_voxels).min(cells).ceil() as u64)
}
