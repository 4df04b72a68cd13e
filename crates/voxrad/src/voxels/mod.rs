//! The voxels layer: the voxel model, and how a scene becomes one. Triangles are
//! voxelised conservatively, so that no line passes a surface without meeting one of its
//! voxels; solids' surfaces are extracted on the grid; where surfaces meet, edge and
//! backing voxels show their neighbours' light.

pub(crate) mod claims;
pub(crate) mod edges;
pub mod estimate;
pub(crate) mod free_rim;
pub mod grid;
pub(crate) mod grid_triangle;
pub mod model;
pub(crate) mod planes;
pub(crate) mod proxies;
pub(crate) mod smooth_surface;
pub(crate) mod solid_surface;
pub(crate) mod triangles;
pub mod voxelize;

pub use estimate::estimate_voxels;
pub use grid::scene_grid;
pub use model::{EdgeSurface, FreeRim, SideMaterials, Voxel, VoxelScene};
pub use voxelize::voxelize;
