//! The output layer: everything made from a solution. Images (the voxel and the smooth
//! look, tone curves, false colour), the lit voxels and baked meshes in the formats other
//! tools read (PLY, MagicaVoxel, glTF, NumPy), probes at given points, per-side arrays
//! and run statistics.

pub mod arrays;
pub mod background;
pub mod baked_mesh;
pub(crate) mod camera;
pub mod display;
pub mod falsecolour;
pub mod formats;
pub mod gltf;
pub mod image;
pub mod image_files;
pub mod lightmap;
pub(crate) mod lookup;
pub mod mesh;
pub mod npy;
pub(crate) mod palette;
pub mod ply;
pub mod probe;
pub mod render;
pub mod stats;
pub(crate) mod surface_values;
#[cfg(test)]
pub(crate) mod testing;
pub(crate) mod triangle_look;
pub mod vox;
pub mod voxel_look;

pub use arrays::{DenseGrid, SideArrays, SideField};
pub use background::Background;
pub use display::{Display, ToneCurve};
pub use image::{Image, ImageSize};
pub use probe::{Probe, ProbeValue};
pub use render::{ImageOptions, Look, render_image};
pub use stats::Stats;
