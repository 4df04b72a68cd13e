//! The lightmaps' GLB: every part's triangles with their lightmap coordinates, each part
//! a mesh whose material shows its lightmap PNG as emission.
//!
//! The convention (docs/game-engines.md): the PNG is the material's `emissiveTexture` on
//! `TEXCOORD_0` (the lightmap's coordinates, so that every importer reads them; repeated
//! as `TEXCOORD_1`, the set engines take for lightmaps), `emissiveFactor` 1, and a black, fully rough, non-metallic base colour,
//! so that an engine's own lights add nearly nothing: the baked light is shown as it is.
//! Core glTF 2.0, no extension: importers map `emissiveTexture` to their emission input
//! (Blender's Principled BSDF, Godot's StandardMaterial3D), and the PNG's display colours
//! never exceed 1, so `KHR_materials_emissive_strength` is not needed. The textures are
//! referenced by relative URI, the PNGs beside the GLB, so a re-exposed PNG shows
//! without writing the GLB again.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;

use gltf_json::material::{
    AlphaMode, EmissiveFactor, Material, PbrBaseColorFactor, PbrMetallicRoughness, StrengthFactor,
};
use gltf_json::mesh::{Mesh, Mode, Primitive, Semantic};
use gltf_json::texture::{Info, MagFilter, MinFilter, Sampler, Texture, WrappingMode};
use gltf_json::validation::Checked::Valid;
use gltf_json::{image, scene};

use crate::base::error::{Error, Result};
use crate::output::gltf::{Builder, GltfKind, bounds, write_glb};
use crate::output::lightmap::map::Lightmap;
use crate::scene::Scene;

/// Write the GLB of `lightmaps` (of `scene`) to `path`; its textures are
/// `<stem>.png` beside it.
pub(crate) fn write_lightmap_glb(path: &Path, scene: &Scene, lightmaps: &[Lightmap]) -> Result<()> {
    let failed = |e: String| Error::Other(format!("{}: glTF encoding failed: {e}", path.display()));
    let mut doc = Builder::new();
    // Bilinear, not mipmapped: a mipmap would blend islands more than the dilation
    // covers. Clamped: a lightmap does not repeat.
    let sampler = doc.root.push(Sampler {
        mag_filter: Some(Valid(MagFilter::Linear)),
        min_filter: Some(Valid(MinFilter::Linear)),
        name: None,
        wrap_s: Valid(WrappingMode::ClampToEdge),
        wrap_t: Valid(WrappingMode::ClampToEdge),
        extensions: None,
        extras: Default::default(),
    });
    let mut nodes = Vec::with_capacity(lightmaps.len());
    for lightmap in lightmaps {
        let vertices = Vertices::of(scene, lightmap).map_err(failed)?;
        let image = doc.root.push(image::Image {
            buffer_view: None,
            mime_type: None,
            name: Some(lightmap.stem.clone()),
            uri: Some(format!("{}.png", lightmap.stem)),
            extensions: None,
            extras: Default::default(),
        });
        let texture = doc.root.push(Texture {
            name: Some(lightmap.stem.clone()),
            sampler: Some(sampler),
            source: image,
            extensions: None,
            extras: Default::default(),
        });
        let material = doc.root.push(Material {
            alpha_mode: Valid(AlphaMode::Opaque),
            double_sided: vertices.two_sided,
            name: Some(lightmap.name.clone()),
            pbr_metallic_roughness: PbrMetallicRoughness {
                base_color_factor: PbrBaseColorFactor([0.0, 0.0, 0.0, 1.0]),
                metallic_factor: StrengthFactor(0.0),
                roughness_factor: StrengthFactor(1.0),
                ..Default::default()
            },
            emissive_texture: Some(Info {
                index: texture,
                tex_coord: 0,
                extensions: None,
                extras: Default::default(),
            }),
            emissive_factor: EmissiveFactor([1.0; 3]),
            ..Default::default()
        });
        let mut attributes = BTreeMap::new();
        let box_ = bounds(&vertices.positions);
        let positions = doc.vec3s(&vertices.positions, "positions", box_);
        attributes.insert(Valid(Semantic::Positions), positions);
        let normals = doc.vec3s(&vertices.normals, "normals", None);
        attributes.insert(Valid(Semantic::Normals), normals);
        let uvs = doc.vec2s(&vertices.uvs, "lightmap coordinates");
        attributes.insert(Valid(Semantic::TexCoords(0)), uvs);
        // The same coordinates as the second set too, which importers make the
        // lightmap channel (Godot's UV2, Unity's uv2), for materials of one's own.
        attributes.insert(Valid(Semantic::TexCoords(1)), uvs);
        let indices = doc.indices(&vertices.indices);
        let mesh = doc.root.push(Mesh {
            extensions: None,
            extras: Default::default(),
            name: Some(lightmap.name.clone()),
            primitives: vec![Primitive {
                attributes,
                extensions: None,
                extras: Default::default(),
                indices: Some(indices),
                material: Some(material),
                mode: Valid(Mode::Triangles),
                targets: None,
            }],
            weights: None,
        });
        nodes.push(doc.root.push(scene::Node {
            mesh: Some(mesh),
            name: Some(lightmap.name.clone()),
            ..Default::default()
        }));
    }
    let root_scene = doc.root.push(scene::Scene {
        extensions: None,
        extras: Default::default(),
        name: Some("voxrad lightmaps".into()),
        nodes,
    });
    doc.root.scene = Some(root_scene);
    let (root, bin) = doc.finish(GltfKind::Glb);
    let json = root.to_vec().map_err(|e| failed(e.to_string()))?;
    write_glb(path, &json, &bin)
}

/// A part's triangles as indexed vertices, corners with the same position, normal and
/// lightmap coordinate welded.
struct Vertices {
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    uvs: Vec<[f32; 2]>,
    indices: Vec<u32>,
    /// Whether any of its triangles is lit on both sides.
    two_sided: bool,
}

impl Vertices {
    fn of(scene: &Scene, lightmap: &Lightmap) -> std::result::Result<Vertices, String> {
        let mut out = Vertices {
            positions: Vec::new(),
            normals: Vec::new(),
            uvs: Vec::new(),
            indices: Vec::with_capacity(3 * lightmap.triangles.len()),
            two_sided: false,
        };
        let mut index: HashMap<[u32; 8], u32> = HashMap::new();
        for (&t, uv) in lightmap.triangles.iter().zip(&lightmap.uvs) {
            let triangle = scene
                .triangles
                .get(t as usize)
                .ok_or_else(|| format!("{}: triangle {t} is not in the scene", lightmap.name))?;
            out.two_sided |= triangle.two_sided;
            let normal = triangle.cross().normalize_or_zero().as_vec3().to_array();
            for (corner, uv) in triangle.vertices.iter().zip(uv) {
                let position = corner.as_vec3().to_array();
                let bits = |x: &[f32]| x.iter().map(|f| f.to_bits()).collect::<Vec<_>>();
                let key: [u32; 8] = [bits(&position), bits(&normal), bits(uv)]
                    .concat()
                    .try_into()
                    .map_err(|_| "bad vertex key".to_string())?;
                let next = out.positions.len() as u32;
                let k = *index.entry(key).or_insert_with(|| {
                    out.positions.push(position);
                    out.normals.push(normal);
                    out.uvs.push(*uv);
                    next
                });
                out.indices.push(k);
            }
        }
        Ok(out)
    }
}
