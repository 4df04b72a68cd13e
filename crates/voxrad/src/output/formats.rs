//! The output formats, chosen by a file's extension.

use std::path::Path;

use crate::base::error::{Error, Result};

/// Kinds of file `voxrad solve -o` writes, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VoxelFormat {
    /// PLY point cloud, one vertex per lit side ([`write_ply`](crate::output::ply::write_ply)).
    Ply,
    /// MagicaVoxel ([`write_vox`](crate::output::vox::write_vox)).
    Vox,
    /// Binary glTF ([`write_gltf`](crate::output::gltf::write_gltf)).
    Glb,
    /// glTF JSON with the buffer embedded as a `data:` URI ([`write_gltf`](crate::output::gltf::write_gltf)).
    Gltf,
}

impl VoxelFormat {
    /// The format named by `path`'s extension (case-insensitive); an input error naming
    /// the accepted ones otherwise.
    pub fn from_path(path: &Path) -> Result<VoxelFormat> {
        match extension(path).as_deref() {
            Some("ply") => Ok(VoxelFormat::Ply),
            Some("vox") => Ok(VoxelFormat::Vox),
            Some("glb") => Ok(VoxelFormat::Glb),
            Some("gltf") => Ok(VoxelFormat::Gltf),
            _ => Err(Error::input(format!(
                "{}: unknown output format: use .ply, .vox, .glb or .gltf",
                path.display()
            ))),
        }
    }
}

/// Kinds of file a baked mesh is written as, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    /// Binary PLY with float radiosity and uchar display colour per vertex.
    Ply,
    /// A binary glTF (`.glb`).
    Glb,
    /// A glTF JSON file (`.gltf`) with its buffer embedded.
    Gltf,
}

impl MeshFormat {
    /// The format named by `path`'s extension; an input error otherwise.
    pub fn from_path(path: &Path) -> Result<MeshFormat> {
        match extension(path).as_deref() {
            Some("ply") => Ok(MeshFormat::Ply),
            Some("glb") => Ok(MeshFormat::Glb),
            Some("gltf") => Ok(MeshFormat::Gltf),
            _ => Err(Error::input(format!(
                "{}: unknown baked mesh format: use .ply, .glb or .gltf",
                path.display()
            ))),
        }
    }
}

fn extension(path: &Path) -> Option<String> {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_by_extension() {
        assert_eq!(
            VoxelFormat::from_path(Path::new("a/b.VOX")).unwrap(),
            VoxelFormat::Vox
        );
        assert_eq!(
            VoxelFormat::from_path(Path::new("b.gltf")).unwrap(),
            VoxelFormat::Gltf
        );
        let err = VoxelFormat::from_path(Path::new("b.obj")).unwrap_err();
        assert!(err.is_input() && err.to_string().contains(".vox"), "{err}");
        assert!(VoxelFormat::from_path(Path::new("noext")).is_err());
        assert_eq!(
            MeshFormat::from_path(Path::new("m.glb")).unwrap(),
            MeshFormat::Glb
        );
        assert!(MeshFormat::from_path(Path::new("m.vox")).is_err());
    }
}
