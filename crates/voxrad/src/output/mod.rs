pub mod baked_mesh;
pub mod display;
pub mod falsecolour;
pub mod formats;
pub mod gltf;
pub mod image_files;
pub mod lookup;
pub mod mesh;
pub mod npy;
pub mod palette;
pub mod ply;
pub mod probe;
pub mod render;
pub mod smooth;
pub mod stats;
#[cfg(test)]
pub(crate) mod testing;
pub mod vox;
