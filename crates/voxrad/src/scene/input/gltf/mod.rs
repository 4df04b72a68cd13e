//! glTF 2.0 meshes, `.gltf` (JSON) or `.glb` (binary), read with the `gltf` crate
//! for the document; buffers and images are fetched here, so that this module
//! decides what may be read.
//!
//! Read: the default scene (else scene 0, else every root node) with node
//! transforms (matrix or TRS, parent then child); primitives of mode triangles,
//! triangle strip and triangle fan, indexed or not (other modes are skipped with a
//! warning). A node mirrored by its transform keeps its faces' front side.
//!
//! Texture coordinates for lightmaps: `TEXCOORD_1`, else `TEXCOORD_0`; one part (one
//! lightmap) per glTF material.
//!
//! Colours, per triangle: reflectance = `baseColorFactor` x the base-colour texture
//! averaged over the triangle (nine samples on a barycentric grid, sRGB to linear,
//! the sampler's wrap modes), capped at [`super::MAX_REFLECTANCE`]; emission = pi x
//! `emissiveFactor` x `KHR_materials_emissive_strength` x the emissive texture's
//! average (glTF emission is radiance). Both are rounded to 8 bits a channel (the
//! texture averages) and each distinct pair is one material. `doubleSided` makes
//! the faces two-sided. A primitive without a material has none: the scene must
//! set `material`.
//!
//! Refused: external URIs that are absolute or resolve outside the glTF file's own
//! folder (after `..` and symlinks), buffers shorter than their `byteLength`,
//! accessors outside their views, sparse accessors, indices past the vertex count,
//! non-finite positions, images over [`MAX_TEXTURE_SIDE`] a side or
//! [`MAX_IMAGE_BYTES`] decoded, node hierarchies deeper than [`MAX_DEPTH`] (cycles)

use std::collections::HashMap;
use std::path::Path;

use glam::DMat4;

use super::{MeshData, Palette, input_error};
use crate::base::error::Result;

mod accessors;
mod primitive;
#[cfg(test)]
pub(crate) mod testdata;
#[cfg(test)]
mod tests;
mod texture;
mod uri;

/// Deepest node hierarchy accepted (deeper ones are taken for cycles).
pub const MAX_DEPTH: usize = 64;
/// Most node instances a scene may expand to (a node reused under many parents counts
/// once per use).
pub const MAX_INSTANCES: usize = 100_000;
/// Most triangles one glTF file may expand to.
pub const MAX_TRIANGLES: usize = 50_000_000;
/// Largest texture side, in pixels.
pub const MAX_TEXTURE_SIDE: u32 = 16384;
/// Largest decoded size of one texture and of all of them, in bytes.
pub const MAX_IMAGE_BYTES: u64 = 512 << 20;
/// Largest external buffer file read (image files: [`MAX_IMAGE_BYTES`]).
pub const MAX_FILE_BYTES: u64 = 2 << 30;

/// Reads a glTF or GLB file from memory. External URIs are resolved in `folder`
/// (with `None`, only embedded data can be read); `name` names it in errors.
pub fn parse(bytes: &[u8], folder: Option<&Path>, name: &str) -> Result<MeshData> {
    super::guarded(name, "glTF", || Reader::new(bytes, folder, name)?.read())
}

/// Reads the glTF or GLB file at `path`; external files come from its folder.
pub fn load(path: &Path) -> Result<MeshData> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| input_error(&name, format!("cannot read glTF file: {e}")))?;
    let folder = path.parent().map(|p| {
        if p.as_os_str().is_empty() {
            Path::new(".")
        } else {
            p
        }
    });
    parse(&bytes, folder, &name)
}

/// One made-up material: the glTF material, quantised reflectance, emission bits,
/// two-sidedness.
type MaterialKey = (Option<usize>, [u8; 3], [u32; 3], bool);

/// A decoded texture: RGB8 texels, sRGB.
struct Texture {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

/// A glTF document being read: its buffers, its decoded textures, and the mesh so far.
struct Reader<'a> {
    name: &'a str,
    folder: Option<&'a Path>,
    doc: gltf::Document,
    buffers: Vec<Vec<u8>>,
    textures: HashMap<usize, Texture>,
    texture_bytes: u64,
    srgb: [f32; 256],
    out: MeshData,
    palette: Palette<MaterialKey>,
    /// The glTF material of each of [`MeshData::parts`].
    parts: Vec<Option<usize>>,
}

impl<'a> Reader<'a> {
    fn new(bytes: &[u8], folder: Option<&'a Path>, name: &'a str) -> Result<Reader<'a>> {
        let invalid = |e: gltf::Error| input_error(name, format!("not a valid glTF file: {e}"));
        let gltf = gltf::Gltf::from_slice_without_validation(bytes).map_err(invalid)?;
        let json = gltf.document.into_json();
        // The crate's validation indexes POSITION accessors before checking them.
        for (m, mesh) in json.meshes.iter().enumerate() {
            for (p, primitive) in mesh.primitives.iter().enumerate() {
                if primitive
                    .attributes
                    .values()
                    .any(|a| a.value() >= json.accessors.len())
                {
                    return Err(input_error(
                        name,
                        format!("mesh {m} primitive {p}: attribute accessor out of range"),
                    ));
                }
            }
        }
        let doc = gltf::Document::from_json(json).map_err(invalid)?;
        let mut reader = Reader {
            name,
            folder,
            doc,
            buffers: Vec::new(),
            textures: HashMap::new(),
            texture_bytes: 0,
            srgb: crate::base::colour::srgb_to_linear_table(),
            out: MeshData::default(),
            palette: Palette::default(),
            parts: Vec::new(),
        };
        let mut blob = gltf.blob;
        for buffer in reader.doc.buffers() {
            let i = buffer.index();
            let want = buffer.length();
            let mut data = match buffer.source() {
                gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                    input_error(
                        name,
                        format!("buffer {i} refers to a GLB binary chunk there is not"),
                    )
                })?,
                gltf::buffer::Source::Uri(uri) => {
                    reader.fetch(uri, want as u64, &format!("buffer {i}"))?
                }
            };
            if data.len() < want {
                return Err(input_error(
                    name,
                    format!(
                        "buffer {i} holds {} bytes, fewer than its byteLength {want}",
                        data.len()
                    ),
                ));
            }
            data.truncate(want);
            reader.buffers.push(data);
        }
        Ok(reader)
    }

    fn err(&self, msg: impl std::fmt::Display) -> crate::Error {
        input_error(self.name, msg)
    }

    fn warn(&mut self, msg: String) {
        const MAX_WARNINGS: usize = 20;
        let w = &mut self.out.warnings;
        if w.len() == MAX_WARNINGS {
            w.push("(further warnings about this file are not shown)".to_string());
        } else if w.len() < MAX_WARNINGS && !w.contains(&msg) {
            w.push(msg);
        }
    }

    fn read(mut self) -> Result<MeshData> {
        let doc = self.doc.clone();
        let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
            Some(scene) => scene.nodes().collect(),
            None => {
                let mut child = vec![false; doc.nodes().len()];
                for n in doc.nodes() {
                    for c in n.children() {
                        child[c.index()] = true;
                    }
                }
                doc.nodes().filter(|n| !child[n.index()]).collect()
            }
        };
        let mut stack: Vec<(gltf::Node, DMat4, usize)> = roots
            .into_iter()
            .rev()
            .map(|n| (n, DMat4::IDENTITY, 0))
            .collect();
        let mut instances = 0usize;
        while let Some((node, parent, depth)) = stack.pop() {
            if depth >= MAX_DEPTH {
                return Err(self.err(format!(
                    "node {} is nested more than {MAX_DEPTH} deep (a cycle?)",
                    node.index()
                )));
            }
            instances += 1;
            if instances > MAX_INSTANCES {
                return Err(self.err(format!(
                    "the scene expands to more than {MAX_INSTANCES} node instances"
                )));
            }
            let local =
                DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(f64::from)));
            let world = parent * local;
            if !world.is_finite() {
                return Err(self.err(format!("node {}: transform is not finite", node.index())));
            }
            if let Some(mesh) = node.mesh() {
                for primitive in mesh.primitives() {
                    self.primitive(&mesh, &primitive, &world)?;
                }
            }
            for c in node.children() {
                stack.push((c, world, depth + 1));
            }
        }
        self.out.materials = std::mem::take(&mut self.palette.materials);
        Ok(self.out)
    }
}
