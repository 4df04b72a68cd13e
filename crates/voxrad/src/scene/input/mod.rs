//! The readers of the files a scene names: meshes for `[[objects]] type = "mesh"` (OBJ +
//! MTL, PLY, glTF 2.0 / GLB) and voxel inputs for `vox` and `volume` objects (MagicaVoxel
//! `.vox`, labelled volumes as `.npy` or raw).
//!
//! Every mesh reader turns one file into a [`MeshData`]: triangles in the file's own
//! coordinates, each with an index into the file's own materials (or none, when the
//! file carries no colour for it; materials are converted to linear reflectance in
//! [0, [`MAX_REFLECTANCE`]] and emitted radiosity, pi x radiance), plus the things it
//! fell back on as warnings. The scene compiler then scales, translates, overrides and
//! interns the materials. The voxel readers give label grids. Each reader has a bytes-level `parse` entry point, so that fuzzers
//! and tests can drive it without files; errors are [`crate::Error::Input`] and name
//! the file on one line.
//!
//! The readers treat their input as hostile: declared sizes are checked against the
//! bytes actually present before anything is allocated for them, coordinates must be
//! finite, and indices must point inside their arrays.

use std::collections::HashMap;

use glam::DVec3;

use crate::Error;
use crate::scene::Material;

pub mod gltf;
pub mod obj;
pub mod ply;
pub mod volume;
pub mod vox;

/// Largest reflectance a reader produces from a colour: a perfectly white texel
/// would otherwise make a lossless surface, which the solver refuses.
pub const MAX_REFLECTANCE: f32 = 0.99;

/// One triangle of a mesh file, in the file's coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshTriangle {
    /// The corners, in the file's coordinates.
    pub vertices: [DVec3; 3],
    /// Index into [`MeshData::materials`]; `None` when the file gives the face no
    /// material (the scene's `material` must then be set).
    pub material: Option<u32>,
    /// Lit on both sides, as the file asks (glTF `doubleSided`); the scene's
    /// `two_sided` can only add to it.
    pub two_sided: bool,
    /// Index into [`MeshData::parts`]: the part of the file (an OBJ material or group, a
    /// glTF material) the face belongs to, which gets a lightmap of its own.
    pub part: u32,
    /// The corners' texture coordinates, in glTF's convention (origin at the top left,
    /// `v` down), when the file gives them: what a lightmap is laid out on.
    pub uv: Option<[[f32; 2]; 3]>,
}

/// What a reader got out of one mesh file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Every face, triangulated.
    pub triangles: Vec<MeshTriangle>,
    /// The file's materials, which the triangles index.
    pub materials: Vec<Material>,
    /// Things the reader skipped or fell back on, one line each.
    pub warnings: Vec<String>,
    /// Why some triangles have no material, for the error when none is set on the
    /// scene side (e.g. `the PLY has no vertex colours`).
    pub no_material: Option<String>,
    /// The names of the file's parts, which [`MeshTriangle::part`] indexes (a reader that
    /// gives none has one part, the whole file).
    pub parts: Vec<String>,
}

/// A one-line input error `name: msg` (see [`Error::input`]).
pub(crate) fn input_error(name: &str, msg: impl std::fmt::Display) -> Error {
    Error::input(format!("{name}: {msg}"))
}

#[cfg(test)]
mod tests {
    /// Regression: a garbage PLY header put raw NUL and escape bytes into the error line.
    #[test]
    fn errors_escape_control_characters() {
        let e = super::input_error("f.ply", "bad line \u{0}\u{1b}[31mred\nnext");
        let msg = e.to_string();
        assert!(!msg.chars().any(char::is_control), "{msg:?}");
        assert!(msg.contains("\\u{1b}[31mred next"), "{msg}");
        let e = super::ply::parse(
            b"ply\nformat ascii 1.0\n\x00\x1b[2Jjunk\nend_header\n",
            "g.ply",
        )
        .unwrap_err();
        assert!(!e.to_string().chars().any(char::is_control), "{e:?}");
    }
}

/// A reflectance from a quantised colour, capped at [`MAX_REFLECTANCE`].
pub(crate) fn reflectance_of(q: [u8; 3]) -> [f32; 3] {
    q.map(|v| (f32::from(v) / 255.0).min(MAX_REFLECTANCE))
}

/// Materials made up from per-face colours: one per distinct key, so that many
/// faces share few materials.
#[derive(Default)]
pub(crate) struct Palette<K> {
    index: HashMap<K, u32>,
    pub materials: Vec<Material>,
}

impl<K: std::hash::Hash + Eq> Palette<K> {
    /// The index of the material for `key`, made by `make` the first time.
    pub fn get(&mut self, key: K, make: impl FnOnce() -> Material) -> u32 {
        if let Some(&k) = self.index.get(&key) {
            return k;
        }
        let k = u32::try_from(self.materials.len()).unwrap_or(u32::MAX);
        self.materials.push(make());
        self.index.insert(key, k);
        k
    }
}

/// Whether a vertex is finite and inside the coordinate range scenes accept.
pub(crate) fn check_vertex(
    name: &str,
    what: impl std::fmt::Display,
    p: DVec3,
) -> crate::Result<()> {
    crate::base::check::check_point(p).map_err(|e| input_error(name, format!("{what} {e}")))
}

/// The last path component of `name`, for naming made-up materials.
pub(crate) fn file_label(name: &str) -> &str {
    name.rsplit(['/', '\\']).next().unwrap_or(name)
}

/// Runs a third-party parser with a panic backstop: a panic on hostile input
/// becomes an input error naming the file.
pub(crate) fn guarded<T>(
    name: &str,
    what: &str,
    f: impl FnOnce() -> crate::Result<T>,
) -> crate::Result<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(_) => Err(input_error(
            name,
            format!("the {what} reader failed on this file"),
        )),
    }
}
