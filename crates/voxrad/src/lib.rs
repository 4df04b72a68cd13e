//! voxrad: global diffuse illumination of voxel scenes by *discrete radiosity*.

pub mod base;
pub mod geom;
pub mod output;
pub mod pipeline;
pub mod scene;
pub mod transport;
pub mod voxels;

pub use base::error::{Error, Result};
