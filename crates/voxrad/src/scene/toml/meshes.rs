//! `mesh` objects: triangle files read, transformed and their materials interned.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;

use super::schema::RawObject;
use super::source::Src;
use crate::base::check::check_point;
use crate::base::error::Result;
use crate::base::limits::MAX_COORDINATE;
use crate::geom::triangle::is_degenerate;
use crate::scene::input;
use crate::scene::mesh_part::MeshPart;
use crate::scene::model::Scene;

impl Src<'_> {
    /// Loads a `mesh` object's file (OBJ with its MTL unless the material is
    /// overridden, PLY, glTF or GLB), by its extension.
    pub(super) fn mesh(
        &self,
        i: usize,
        o: &RawObject,
        material: Option<u32>,
        names: &mut HashMap<String, u32>,
        scene: &mut Scene,
    ) -> Result<()> {
        let field = |f: &str| format!("objects[{i}].{f}");
        let path_field = o
            .path
            .as_ref()
            .ok_or_else(|| self.err(o.kind.span(), &field("path"), "missing (required)"))?;
        let scale = match &o.scale {
            Some(s) => {
                let x = *s.get_ref();
                if !(x.is_finite() && x > 0.0 && x <= MAX_COORDINATE) {
                    return Err(self.err(
                        s.span(),
                        &field("scale"),
                        format!("must be a finite number > 0, got {x}"),
                    ));
                }
                x
            }
            None => 1.0,
        };
        let translate = match &o.translate {
            Some(t) => self.vec3(t, &field("translate"))?,
            None => DVec3::ZERO,
        };
        let here = |msg: String| self.err(path_field.span(), &field("path"), msg);
        let folder = self.file.parent().unwrap_or(Path::new(""));
        let mesh_path = folder.join(path_field.get_ref());
        let shown = mesh_path.display();
        let ext = mesh_path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let loaded = match ext.as_deref() {
            Some("obj") => {
                let mtl = if material.is_some() {
                    input::obj::MtlMode::Check
                } else {
                    input::obj::MtlMode::Load
                };
                input::obj::load(&mesh_path, mtl)
            }
            Some("ply") => input::ply::load(&mesh_path),
            Some("gltf" | "glb") => input::gltf::load(&mesh_path),
            _ => {
                return Err(here(format!(
                    "{shown}: unknown mesh format (expected a .obj, .ply, .gltf or .glb file)"
                )));
            }
        };
        let mesh = loaded.map_err(|e| here(e.to_string()))?;
        for w in &mesh.warnings {
            let line = self.line_of(path_field.span().start);
            scene.warnings.push(crate::base::one_line(&format!(
                "{}:{line}: {}: {w}",
                self.file.display(),
                field("path")
            )));
        }

        // The file's materials become scene materials, once each per mesh file.
        let mut local: HashMap<u32, u32> = HashMap::new();
        let before = scene.triangles.len();
        let label = input::file_label(path_field.get_ref());
        let mut parts: Vec<MeshPart> = mesh
            .parts
            .iter()
            .map(|name| MeshPart {
                // A file of one part names its lightmap alone (`cube.obj`).
                name: match mesh.parts.len() {
                    1 => label.to_string(),
                    _ => format!("{label}#{name}"),
                },
                object: i,
                triangles: Vec::new(),
                uvs: Some(Vec::new()),
            })
            .collect();
        for tri in &mesh.triangles {
            let t = tri.vertices.map(|p| p * scale + translate);
            for p in t {
                check_point(p).map_err(|e| here(format!("{shown}: transformed vertex {e}")))?;
            }
            // Zero-area faces are common in real meshes and carry no light: drop them.
            if is_degenerate(&t) {
                continue;
            }
            let m = match (material, tri.material) {
                (Some(m), _) => m,
                (None, Some(k)) => match local.get(&k) {
                    Some(&m) => m,
                    None => {
                        let mm = mesh
                            .materials
                            .get(k as usize)
                            .ok_or_else(|| here(format!("{shown}: bad material index")))?;
                        let m = intern_material(scene, names, mm);
                        local.insert(k, m);
                        m
                    }
                },
                (None, None) => {
                    let why = mesh
                        .no_material
                        .as_deref()
                        .unwrap_or("faces have no material");
                    return Err(here(format!("{shown}: {why}; set objects[{i}].material")));
                }
            };
            // The object's `two_sided`, when set, wins over the file's.
            let sides = o.two_sided.as_ref().map_or(tri.two_sided, |b| *b.get_ref());
            if let Some(part) = parts.get_mut(tri.part as usize) {
                part.triangles.push(scene.triangles.len() as u32);
                // A part is textured when every one of its faces is.
                part.uvs = match (part.uvs.take(), tri.uv) {
                    (Some(mut uvs), Some(uv)) => {
                        uvs.push(uv);
                        Some(uvs)
                    }
                    _ => None,
                };
            }
            scene.add_triangle(t, m, sides);
        }
        if scene.triangles.len() == before {
            return Err(here(format!("{shown}: the mesh has no faces with area")));
        }
        scene
            .mesh_parts
            .extend(parts.into_iter().filter(|p| !p.triangles.is_empty()));
        Ok(())
    }
}

/// Adds a mesh file's material to the scene under its own name, reusing an equal
/// material of that name; a clash with a different one gets a `#2`, `#3`... suffix.
fn intern_material(
    scene: &mut Scene,
    names: &mut HashMap<String, u32>,
    m: &crate::scene::Material,
) -> u32 {
    let mut candidate = m.name.clone();
    let mut n = 1;
    loop {
        match names.get(&candidate) {
            Some(&k) => {
                let same = scene.materials.get(k as usize).is_some_and(|old| {
                    old.reflectance == m.reflectance && old.emission == m.emission
                });
                if same {
                    return k;
                }
                n += 1;
                candidate = format!("{}#{n}", m.name);
            }
            None => {
                let k = scene.add_material(&candidate, m.reflectance, m.emission);
                names.insert(candidate, k);
                return k;
            }
        }
    }
}
