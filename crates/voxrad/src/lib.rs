//! voxrad: global diffuse illumination of voxel scenes by *discrete radiosity*
//! (Chatelier & Malgouyres, DGCI 2005).
//!
//! A scene is voxelised conservatively; for each direction of a discrete sphere, space is
//! partitioned into 3D naive discrete lines, swept slice by slice with no sorting and no
//! stored visibility; consecutive voxels of a line exchange light, and one Jacobi
//! iteration per bounce gives the radiosity of every voxel side, in O(N) memory.
//!
//! The crate is in layers, data flowing one way (docs/architecture.md is the map):
//!
//! ```text
//! base → geom → scene → voxels → transport → output → pipeline
//! ```
//!
//! * [`base`]: errors, limits, checks, colour encodings, files written all or nothing.
//! * [`geom`]: directions, discrete lines, slice orders, triangles, the grid, a BVH.
//! * [`scene`]: what is lit: materials, triangles, solids, sky, sun, camera; scene
//!   files; the readers of mesh and voxel files.
//! * [`voxels`]: the voxel model and the voxelisation.
//! * [`transport`]: the solve: options, the line sweep, direct light, the sun, the
//!   iterations, checkpoints, the reference oracle, and how workers share a solve.
//! * [`output`]: images, exports, probes, arrays, statistics.
//! * [`pipeline`]: scene → voxels → solution → outputs, as the CLI, the Python package
//!   and the cluster driver run it.
//!
//! The items most programs need are re-exported here:
//!
//! ```
//! use voxrad::{Scene, SolveOptions, voxelize, solve, NoProgress};
//!
//! // Two opposed unit squares one apart: the receiver's irradiance is the form factor.
//! let scene = Scene::builtin("plates").unwrap();
//! let voxels = voxelize(&scene, 32)?;
//! let solution = solve(&voxels, &SolveOptions::new(2000, 1), &NoProgress)?;
//! let arrays = voxrad::SideArrays::new(&voxels, &solution);
//! assert_eq!(arrays.len(), arrays.irradiance.len());
//! # Ok::<(), voxrad::Error>(())
//! ```

#![warn(missing_docs)]

pub mod base;
pub mod geom;
pub mod output;
pub mod pipeline;
pub mod scene;
pub mod transport;
pub mod voxels;

pub use base::{Error, Result};
pub use geom::{Direction, DirectionSet, Grid, Triangle};
pub use output::{
    Background, DenseGrid, Display, Image, ImageOptions, ImageSize, Look, Probe, ProbeValue,
    SideArrays, SideField, ToneCurve, render_image,
};
pub use pipeline::{Hooks, Request, Solved};
pub use scene::{Camera, Material, Scene, Settings, Sky, Sun};
pub use transport::{
    NoProgress, PassSums, Progress, Scheme, Solution, SolveHooks, SolveOptions, SolverState,
    WorkShare, checkpoint, solve, solve_with,
};
pub use voxels::{VoxelScene, voxelize};
