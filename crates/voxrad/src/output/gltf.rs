//! Meshes as glTF 2.0, binary (GLB) or JSON with an embedded buffer: one mesh, one
//! primitive, with POSITION, NORMAL, COLOR_0 (linear display colours) and `_RADIOSITY`
//! (float RGB, W/m²), u32 indices and an unlit material, as the lighting is baked.

use std::collections::BTreeMap;
use std::path::Path;

use base64::Engine as _;
use gltf_json::accessor::{ComponentType, GenericComponentType, Type};
use gltf_json::buffer::Target;
use gltf_json::validation::{Checked::Valid, USize64};
use gltf_json::{Accessor, Index, Root, buffer, material, mesh as gmesh, scene};

use crate::base::error::{Error, Result};
use crate::base::files::write_atomic;
use crate::output::display::{Display, linear_colour};
use crate::output::lookup::check_solution;
use crate::output::mesh::{Mesh, voxel_surface};
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// Whether glTF output is binary (GLB) or JSON with an embedded buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GltfKind {
    /// Binary glTF: the JSON and the buffer in one file.
    Glb,
    /// A `.gltf` JSON file whose buffer is embedded as a base64 `data:` URI.
    Json,
}

/// Write the voxel surface ([`voxel_surface`]) as glTF.
pub fn write_gltf(
    path: &Path,
    scene: &VoxelScene,
    solution: &Solution,
    kind: GltfKind,
    display: &Display,
) -> Result<()> {
    check_solution(path, scene, solution)?;
    let mesh = voxel_surface(scene, solution);
    write_mesh_gltf(path, &mesh, kind, display, false)
}

/// Write `mesh` as glTF 2.0, its colours [`linear_colour`]s through `display`;
/// `double_sided` for surfaces seen from both sides.
pub fn write_mesh_gltf(
    path: &Path,
    mesh: &Mesh,
    kind: GltfKind,
    display: &Display,
    double_sided: bool,
) -> Result<()> {
    let failed = |e: String| Error::Other(format!("{}: glTF encoding failed: {e}", path.display()));
    let colours: Vec<[f32; 3]> = mesh
        .radiosity
        .iter()
        .map(|b| linear_colour(*b, display))
        .collect();
    let (root, bin) = document(mesh, &colours, double_sided, kind).map_err(failed)?;
    let json = root.to_vec().map_err(|e| failed(e.to_string()))?;
    match kind {
        GltfKind::Json => write_atomic(path, |w| {
            w.write_all(&json)?;
            w.write_all(b"\n")
        }),
        GltfKind::Glb => write_glb(path, &json, &bin),
    }
}

/// A GLB container: the header, the JSON chunk and the binary chunk, each padded to four
/// bytes.
pub(crate) fn write_glb(path: &Path, json: &[u8], bin: &[u8]) -> Result<()> {
    let json_pad = json.len().next_multiple_of(4) - json.len();
    let bin_pad = bin.len().next_multiple_of(4) - bin.len();
    let total = 12 + 8 + json.len() + json_pad + 8 + bin.len() + bin_pad;
    let total = u32::try_from(total).map_err(|_| {
        Error::Other(format!(
            "{}: mesh too large for GLB (over 4 GiB)",
            path.display()
        ))
    })?;
    write_atomic(path, |w| {
        w.write_all(b"glTF")?;
        w.write_all(&2u32.to_le_bytes())?;
        w.write_all(&total.to_le_bytes())?;
        w.write_all(&((json.len() + json_pad) as u32).to_le_bytes())?;
        w.write_all(b"JSON")?;
        w.write_all(json)?;
        w.write_all(&b"    "[..json_pad])?;
        w.write_all(&((bin.len() + bin_pad) as u32).to_le_bytes())?;
        w.write_all(b"BIN\0")?;
        w.write_all(bin)?;
        w.write_all(&[0u8; 3][..bin_pad])
    })
}

/// The glTF document of `mesh` and its binary buffer (embedded as a `data:` URI for
/// [`GltfKind::Json`]).
fn document(
    mesh: &Mesh,
    colours: &[[f32; 3]],
    double_sided: bool,
    kind: GltfKind,
) -> std::result::Result<(Root, Vec<u8>), String> {
    let n = mesh.positions.len();
    if mesh.normals.len() != n || mesh.radiosity.len() != n || colours.len() != n {
        return Err("vertex arrays differ in length".into());
    }
    let mut doc = Builder::new();
    let mut attributes = BTreeMap::new();
    for (semantic, data, name, bounds) in [
        (
            gmesh::Semantic::Positions,
            &mesh.positions[..],
            "positions",
            bounds(&mesh.positions),
        ),
        (gmesh::Semantic::Normals, &mesh.normals[..], "normals", None),
        (gmesh::Semantic::Colors(0), colours, "colours", None),
        (
            gmesh::Semantic::Extras("RADIOSITY".into()),
            &mesh.radiosity[..],
            "radiosity",
            None,
        ),
    ] {
        attributes.insert(Valid(semantic), doc.vec3s(data, name, bounds));
    }
    let indices = doc.indices(&mesh.indices);
    let material = doc.unlit_material(double_sided);
    doc.single_mesh_scene(gmesh::Primitive {
        attributes,
        extensions: None,
        extras: Default::default(),
        indices: Some(indices),
        material: Some(material),
        mode: Valid(gmesh::Mode::Triangles),
        targets: None,
    });
    Ok(doc.finish(kind))
}

/// The bounding box of `points`, which glTF requires of positions; `None` when empty.
pub(crate) fn bounds(points: &[[f32; 3]]) -> Option<([f32; 3], [f32; 3])> {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    (!points.is_empty()).then_some((lo, hi))
}

/// A glTF document being built over one binary buffer.
pub(crate) struct Builder {
    pub(crate) root: Root,
    bin: Vec<u8>,
}

impl Builder {
    pub(crate) fn new() -> Builder {
        let mut root = Root::default();
        root.asset.generator = Some(format!("voxrad {}", env!("CARGO_PKG_VERSION")));
        Builder {
            root,
            bin: Vec::new(),
        }
    }

    /// A buffer view of `bytes`, appended to the buffer.
    fn view(&mut self, bytes: &[u8], target: Target) -> Index<buffer::View> {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: Some(Valid(target)),
            extensions: None,
            extras: Default::default(),
        })
    }

    /// A vertex attribute of float triples, in a view of its own.
    pub(crate) fn vec3s(
        &mut self,
        data: &[[f32; 3]],
        name: &str,
        bounds: Option<([f32; 3], [f32; 3])>,
    ) -> Index<Accessor> {
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|a| a.iter().flat_map(|f| f.to_le_bytes()))
            .collect();
        let view = self.view(&bytes, Target::ArrayBuffer);
        self.root.push(Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.len()),
            component_type: Valid(GenericComponentType(ComponentType::F32)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(Type::Vec3),
            min: bounds.map(|b| serde_json::json!(b.0)),
            max: bounds.map(|b| serde_json::json!(b.1)),
            name: Some(name.into()),
            normalized: false,
            sparse: None,
        })
    }

    /// A vertex attribute of float pairs (texture coordinates), in a view of its own.
    pub(crate) fn vec2s(&mut self, data: &[[f32; 2]], name: &str) -> Index<Accessor> {
        let bytes: Vec<u8> = data
            .iter()
            .flat_map(|a| a.iter().flat_map(|f| f.to_le_bytes()))
            .collect();
        let view = self.view(&bytes, Target::ArrayBuffer);
        self.root.push(Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.len()),
            component_type: Valid(GenericComponentType(ComponentType::F32)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(Type::Vec2),
            min: None,
            max: None,
            name: Some(name.into()),
            normalized: false,
            sparse: None,
        })
    }

    /// Triangle indices as u32 scalars.
    pub(crate) fn indices(&mut self, indices: &[u32]) -> Index<Accessor> {
        let bytes: Vec<u8> = indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, Target::ElementArrayBuffer);
        self.root.push(Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(indices.len()),
            component_type: Valid(GenericComponentType(ComponentType::U32)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(Type::Scalar),
            min: None,
            max: None,
            name: Some("indices".into()),
            normalized: false,
            sparse: None,
        })
    }

    /// An unlit material (`KHR_materials_unlit`): viewers show the baked colours as they
    /// are, without lighting them again.
    fn unlit_material(&mut self, double_sided: bool) -> Index<material::Material> {
        let material = self.root.push(material::Material {
            double_sided,
            name: Some("baked".into()),
            // The update is needed where another crate turns on more material extensions.
            #[allow(clippy::needless_update)]
            extensions: Some(gltf_json::extensions::material::Material {
                unlit: Some(gltf_json::extensions::material::Unlit {}),
                ..Default::default()
            }),
            ..Default::default()
        });
        self.root.extensions_used.push("KHR_materials_unlit".into());
        material
    }

    /// One mesh of one primitive, on one node of the default scene.
    fn single_mesh_scene(&mut self, primitive: gmesh::Primitive) {
        let mesh = self.root.push(gmesh::Mesh {
            extensions: None,
            extras: Default::default(),
            name: Some("voxrad".into()),
            primitives: vec![primitive],
            weights: None,
        });
        let node = self.root.push(scene::Node {
            mesh: Some(mesh),
            name: Some("voxrad".into()),
            ..Default::default()
        });
        let scene = self.root.push(scene::Scene {
            extensions: None,
            extras: Default::default(),
            name: Some("voxrad".into()),
            nodes: vec![node],
        });
        self.root.scene = Some(scene);
    }

    /// The document with its buffer declared: in the GLB's binary chunk, or embedded.
    pub(crate) fn finish(mut self, kind: GltfKind) -> (Root, Vec<u8>) {
        let uri = match kind {
            GltfKind::Glb => None,
            GltfKind::Json => Some(format!(
                "data:application/octet-stream;base64,{}",
                base64::engine::general_purpose::STANDARD.encode(&self.bin)
            )),
        };
        self.root.push(buffer::Buffer {
            byte_length: USize64::from(self.bin.len()),
            name: None,
            uri,
            extensions: None,
            extras: Default::default(),
        });
        (self.root, self.bin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::testing::scene_of;
    use glam::Vec3;

    #[test]
    fn gltf_faces_of_a_small_scene() {
        // Two neighbours (10 exposed faces) and one voxel alone (6).
        let (scene, solution) = scene_of([4, 4, 4], &[[0, 0, 0], [1, 0, 0], [3, 3, 3]]);
        let dir = tempfile::tempdir().unwrap();
        for (name, kind) in [("s.glb", GltfKind::Glb), ("s.gltf", GltfKind::Json)] {
            let path = dir.path().join(name);
            write_gltf(&path, &scene, &solution, kind, &Display::default()).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            if kind == GltfKind::Glb {
                assert_eq!(&bytes[..4], b"glTF");
                assert_eq!(bytes.len() % 4, 0);
            }
            let (doc, buffers, _) = gltf::import_slice(&bytes).unwrap();
            assert_eq!(doc.meshes().count(), 1);
            let mesh = doc.meshes().next().unwrap();
            let prim = mesh.primitives().next().unwrap();
            let reader = prim.reader(|b| Some(&buffers[b.index()]));
            let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
            let colours: Vec<[f32; 3]> = reader.read_colors(0).unwrap().into_rgb_f32().collect();
            let normals: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
            let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
            assert_eq!(positions.len(), 16 * 4);
            assert_eq!(colours.len(), positions.len());
            assert_eq!(normals.len(), positions.len());
            assert_eq!(indices.len(), 16 * 6);
            assert!(indices.iter().all(|&i| (i as usize) < positions.len()));
            // Inside the grid: origin (-1, 2, 0), 4 voxels of 0.5.
            for p in &positions {
                assert!((-1.0..=1.0).contains(&p[0]), "{p:?}");
                assert!((2.0..=4.0).contains(&p[1]), "{p:?}");
                assert!((0.0..=2.0).contains(&p[2]), "{p:?}");
            }
            // Every triangle winds counter-clockwise around its normal.
            for t in indices.chunks(3) {
                let [a, b, c] = [0, 1, 2].map(|k| Vec3::from(positions[t[k] as usize]));
                let n = Vec3::from(normals[t[0] as usize]);
                assert!((b - a).cross(c - a).dot(n) > 0.0);
            }
            // The top face of voxel 2 (radiosity 2) is lit, its bottom (back side) black.
            let top = (0..positions.len())
                .find(|&k| normals[k] == [0.0, 1.0, 0.0] && positions[k][1] == 4.0)
                .unwrap();
            let expected = 2.0 / std::f32::consts::PI;
            assert!(
                (colours[top][0] - expected).abs() < 1e-6,
                "{:?}",
                colours[top]
            );
            let bottom = (0..positions.len())
                .find(|&k| normals[k] == [0.0, -1.0, 0.0] && positions[k][1] == 3.5)
                .unwrap();
            assert_eq!(colours[bottom], [0.0; 3]);
        }
    }
}
