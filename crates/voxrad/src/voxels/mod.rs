//! The voxels layer: the voxel model, and how a scene becomes one (triangles voxelised
//! conservatively, solids' surfaces extracted).

pub mod claims;
pub mod edges;
pub mod estimate;
pub mod grid;
pub mod grid_triangle;
pub mod model;
pub mod planes;
pub mod proxies;
pub mod smooth_surface;
pub mod solid_surface;
pub mod triangles;
pub mod voxelize;
