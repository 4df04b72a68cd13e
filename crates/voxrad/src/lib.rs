//! voxrad: global diffuse illumination of voxel scenes by *discrete radiosity*.
//!
//! The method (Chatelier & Malgouyres, DGCI 2005) and the data flow, one module a concept:
//!
//! ```text
//! scene (TOML, meshes)  ->  voxelize  ->  VoxelScene  ->  solver (directions, lines, order)  ->  Solution
//!                                                                                        ->  render, io
//! ```
//!
//! * [`scene`]: the scene description, parsed and validated, compiled to triangles.
//! * [`input`]: mesh file readers (OBJ + MTL, PLY, glTF / GLB) behind `type = "mesh"`.
//! * [`voxelize`]: conservative, leak-free voxelisation of the triangles into surface voxels.
//! * [`input`]: voxel inputs (MagicaVoxel `.vox`, labelled volumes) read into [`solid`]s,
//!   whose surfaces [`surface`] extracts on the voxel grid.
//! * [`directions`]: the discrete sphere of directions and their direction factors.
//! * [`lines`]: the partition of space into 3D naive discrete lines, one per direction.
//! * [`order`]: slice orders that list every line's voxels in order without sorting.
//! * [`solver`]: Jacobi iterations (bounces); each pass walks the lines (module `sweep`:
//!   one walk per direction pair, parallel over blocks of lines). [`reference`] is the
//!   brute-force oracle.
//! * [`render`]: ray-cast images of a solution, voxel by voxel; [`smooth`]: images drawn
//!   on the scene's triangles with radiosity interpolated from the voxels; [`display`]:
//!   exposure, tone curve and sRGB for every display colour; [`falsecolour`]: the
//!   irradiance view with its colour bar; [`io`]: PLY, stats and atomic file output;
//!   [`export`]: baked outputs for other tools (MagicaVoxel, glTF, baked meshes, NumPy).
//! * [`checkpoint`]: the solver state saved between bounces, to stop and resume long solves.

pub mod bvh;
pub mod checkpoint;
pub mod direct;
pub mod directions;
pub mod display;
pub mod error;
pub mod export;
pub mod falsecolour;
pub mod input;
pub mod io;
pub mod lines;
pub mod order;
pub mod probe;
pub mod reference;
pub mod render;
pub mod scene;
pub mod smooth;
pub mod solid;
pub mod solver;
pub mod surface;
mod sweep;
pub mod voxelize;

pub use error::{Error, Result};
