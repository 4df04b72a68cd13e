//! The scene layer: what is lit and how, as the user describes it. Materials, triangles,
//! voxel solids, sky, sun, camera and settings; the TOML scene files; the built-in
//! scenes; and the readers of the mesh and voxel files a scene names.
//!
//! See `docs/scene-format.md` for the file format. Built-in scenes (`cornell`, `furnace`,
//! `plates`) are addressable by name wherever a path is accepted.

mod build;
pub mod builtin;
pub mod camera;
pub mod groups;
pub mod input;
pub mod light;
pub mod material;
pub mod mesh_part;
pub mod model;
pub mod solid;
pub mod toml;

pub use camera::Camera;
pub use groups::{LightGroup, LightGroups};
pub use light::{Sky, Sun};
pub use material::Material;
pub use mesh_part::MeshPart;
pub use model::{Scene, Settings};
