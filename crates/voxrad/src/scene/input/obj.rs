//! OBJ meshes with their MTL materials. tobj builds the faces (quads and n-gons are
//! triangulated); we check what it would trust (indices, numbers) first, with line
//! numbers, and parse MTL files ourselves because tobj's MTL parser panics on short
//! colour lines.
//!
//! Read: `v` positions, `vt` texture coordinates (for lightmaps) and `f` faces by group
//! and `usemtl`; from MTL files, `newmtl`,
//! `Kd` (linear reflectance, each channel below 1) and `Ke` (radiance; emission is
//! pi x Ke). A missing or unreadable MTL is an error unless the scene sets the
//! object's `material`, in which case it is a warning.

use std::cell::{Cell, RefCell};
use std::io::{self, BufRead, Read};
use std::path::Path;

use glam::DVec3;

use super::{MeshData, MeshTriangle, input_error};
use crate::base::check::{check_point, to_rgb};
use crate::scene::Material;
use crate::{Error, Result};

/// What to do with the MTL files an OBJ names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MtlMode {
    /// Read them: their materials are the faces' materials.
    Load,
    /// The scene overrides the material: only check that they can be read, with a
    /// warning when not.
    Check,
    /// Ignore them (parsing from memory).
    Skip,
}

/// Reads an OBJ from memory without its MTL files (faces have no material);
/// `name` names it in errors.
pub fn parse(bytes: &[u8], name: &str) -> Result<MeshData> {
    let mut warnings = Vec::new();
    let obj = parse_obj(bytes, name, None, MtlMode::Skip, &mut warnings)
        .map_err(|e| Error::input(e.replace(['\n', '\r'], " ")))?;
    Ok(to_mesh(obj, warnings))
}

/// Reads the OBJ at `path`, and its MTL files as `mtl` says (relative to its folder).
pub fn load(path: &Path, mtl: MtlMode) -> Result<MeshData> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| input_error(&shown, format!("cannot read OBJ file: {e}")))?;
    let folder = path.parent().unwrap_or(Path::new(""));
    let mut warnings = Vec::new();
    let obj = parse_obj(&bytes, &shown, Some(folder), mtl, &mut warnings)
        .map_err(|e| Error::input(e.replace(['\n', '\r'], " ")))?;
    Ok(to_mesh(obj, warnings))
}

fn to_mesh(obj: ObjData, warnings: Vec<String>) -> MeshData {
    let mut out = MeshData {
        materials: obj.materials,
        warnings,
        ..MeshData::default()
    };
    // One part per material (or, without one, per group name): a lightmap each.
    let mut parts: Vec<(Option<usize>, String)> = Vec::new();
    for group in obj.groups {
        let key = match group.material {
            Some(k) => (Some(k), String::new()),
            None => (None, group.name.clone()),
        };
        let part = match parts.iter().position(|p| *p == key) {
            Some(p) => p,
            None => {
                parts.push(key);
                parts.len() - 1
            }
        } as u32;
        let material = group.material.and_then(|k| u32::try_from(k).ok());
        if material.is_none() && out.no_material.is_none() && !group.triangles.is_empty() {
            out.no_material = Some(format!(
                "faces of group {:?} have no material (no `usemtl`, or it names a material \
                 missing from the MTL)",
                group.name
            ));
        }
        let uvs = group.uvs.map(Vec::into_iter);
        let mut uvs = uvs.into_iter().flatten();
        out.triangles
            .extend(group.triangles.into_iter().map(|vertices| MeshTriangle {
                vertices,
                material,
                two_sided: false,
                part,
                uv: uvs.next(),
            }));
    }
    out.parts = parts
        .into_iter()
        .map(|(material, group)| match material {
            Some(k) => out.materials.get(k).map_or(group, |m| m.name.clone()),
            None => group,
        })
        .collect();
    out
}

/// Triangles of one OBJ group that share a material.
struct ObjGroup {
    name: String,
    /// Index into [`ObjData::materials`], if the faces have a known material.
    material: Option<usize>,
    triangles: Vec<[DVec3; 3]>,
    /// Per triangle, its corners' texture coordinates (`v` flipped to glTF's convention),
    /// when every face of the group has them.
    uvs: Option<Vec<[[f32; 2]; 3]>>,
}

struct ObjData {
    groups: Vec<ObjGroup>,
    materials: Vec<Material>,
}

/// Parses an OBJ; errors read `name[:line]: message`. MTL files are looked up in
/// `folder` (none: not read).
fn parse_obj(
    bytes: &[u8],
    shown: &str,
    folder: Option<&Path>,
    mode: MtlMode,
    warnings: &mut Vec<String>,
) -> std::result::Result<ObjData, String> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let valid = e.valid_up_to();
        let line = 1 + bytes[..valid].iter().filter(|&&b| b == b'\n').count();
        format!("{shown}:{line}: not UTF-8 text")
    })?;
    prescan_obj(text).map_err(|(line, msg)| format!("{shown}:{line}: {msg}"))?;

    let line = Cell::new(0);
    let mtl_error = RefCell::new(None);
    let materials = RefCell::new(Vec::new());
    let warned = RefCell::new(Vec::new());
    let loader = |mtl: &Path| -> tobj::MTLLoadResult {
        let none = || Ok((Vec::new(), Default::default()));
        let Some(folder) = folder else {
            return none();
        };
        let mtl_path = folder.join(mtl);
        if mode == MtlMode::Skip {
            return none();
        }
        if mode == MtlMode::Check {
            if let Err(e) = std::fs::File::open(&mtl_path) {
                warned.borrow_mut().push(format!(
                    "{shown}:{}: mtllib: cannot read MTL file {}: {e}; the scene's `material` \
                     is used instead",
                    line.get(),
                    mtl_path.display()
                ));
            }
            return none();
        }
        match load_mtl(&mtl_path) {
            Ok(list) => {
                // tobj offsets these indices by the materials it already holds,
                // which are exactly ours, so indices agree.
                // Later duplicates win, as in tobj's own reader.
                let map = list
                    .iter()
                    .enumerate()
                    .map(|(k, m)| (m.name.clone(), k))
                    .collect();
                let stubs = list
                    .iter()
                    .map(|m| tobj::Material {
                        name: m.name.clone(),
                        ..Default::default()
                    })
                    .collect();
                materials.borrow_mut().extend(list);
                Ok((stubs, map))
            }
            Err(msg) => {
                *mtl_error.borrow_mut() = Some(format!("{shown}:{}: mtllib: {msg}", line.get()));
                Err(tobj::LoadError::GenericFailure)
            }
        }
    };
    // Other tobj features add fields, so keep the struct update.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    let mut reader = LineReader {
        rest: text.as_bytes(),
        at_line_start: true,
        line: &line,
    };
    // The prescan rules out the inputs known to make tobj panic; this is the backstop.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut reader, &options, loader)
    }));
    if let Some(msg) = mtl_error.into_inner() {
        return Err(msg);
    }
    warnings.extend(warned.into_inner());
    let models = match result {
        Err(_) => return Err(format!("{shown}: the OBJ reader failed on this file")),
        // Index errors surface when a group ends, not on their own line.
        Ok(Err(
            e @ (tobj::LoadError::FaceVertexOutOfBounds
            | tobj::LoadError::FaceTexCoordOutOfBounds
            | tobj::LoadError::FaceNormalOutOfBounds
            | tobj::LoadError::FaceColorOutOfBounds
            | tobj::LoadError::InvalidPolygon),
        )) => return Err(format!("{shown}: {e}")),
        Ok(Err(e)) => return Err(format!("{shown}:{}: {e}", line.get())),
        Ok(Ok((models, _))) => models,
    };

    Ok(ObjData {
        groups: groups_of(models, shown)?,
        materials: materials.into_inner(),
    })
}

/// tobj's models as groups of triangles, each vertex checked.
fn groups_of(models: Vec<tobj::Model>, shown: &str) -> std::result::Result<Vec<ObjGroup>, String> {
    let mut groups = Vec::new();
    for model in models {
        let mesh = &model.mesh;
        let vertex = |k: u32| -> Option<DVec3> {
            let start = usize::try_from(k).ok()?.checked_mul(3)?;
            let s = mesh.positions.get(start..start.checked_add(3)?)?;
            Some(DVec3::new(s[0].into(), s[1].into(), s[2].into()))
        };
        let mut triangles = Vec::with_capacity(mesh.indices.len() / 3);
        // tobj gives one texture coordinate per vertex only when every face has them.
        let uv = |k: u32| -> Option<[f32; 2]> {
            let start = usize::try_from(k).ok()?.checked_mul(2)?;
            let s = mesh.texcoords.get(start..start.checked_add(2)?)?;
            Some([s[0], 1.0 - s[1]])
        };
        let textured =
            !mesh.texcoords.is_empty() && mesh.texcoords.len() / 2 == mesh.positions.len() / 3;
        let mut uvs = Vec::new();
        for face in mesh.indices.chunks_exact(3) {
            let (Some(a), Some(b), Some(c)) = (vertex(face[0]), vertex(face[1]), vertex(face[2]))
            else {
                return Err(format!(
                    "{shown}: group {:?}: face vertex index out of range",
                    model.name
                ));
            };
            for p in [a, b, c] {
                check_point(p).map_err(|e| format!("{shown}: vertex {e}"))?;
            }
            triangles.push([a, b, c]);
            if textured {
                let corners = [uv(face[0]), uv(face[1]), uv(face[2])];
                let Some(corners) = corners.into_iter().collect::<Option<Vec<_>>>() else {
                    return Err(format!(
                        "{shown}: group {:?}: texture coordinate index out of range",
                        model.name
                    ));
                };
                if corners.iter().flatten().any(|x| !x.is_finite()) {
                    return Err(format!(
                        "{shown}: group {:?}: vt: texture coordinate is not a finite number",
                        model.name
                    ));
                }
                uvs.push([corners[0], corners[1], corners[2]]);
            }
        }
        groups.push(ObjGroup {
            name: model.name,
            material: mesh.material_id,
            triangles,
            uvs: textured.then_some(uvs),
        });
    }
    Ok(groups)
}

/// Checks vertex numbers and face indices line by line, the way tobj reads them
/// (relative indices count back from the vertices read so far).
fn prescan_obj(text: &str) -> std::result::Result<(), (usize, String)> {
    let mut counts = [0usize; 3]; // v, vt, vn
    for (k, line) in text.lines().enumerate() {
        let at = |msg: String| (k + 1, msg);
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => {
                let nums: Vec<&str> = words.collect();
                let xyz: Vec<f32> = nums.iter().take(3).filter_map(|w| w.parse().ok()).collect();
                if xyz.len() < 3 {
                    return Err(at("v: expected three numbers".into()));
                }
                // `v x y z w` divides by w.
                let w = match nums.len() {
                    4 => nums[3].parse::<f32>().ok().unwrap_or(1.0),
                    _ => 1.0,
                };
                if !xyz.iter().all(|&x| (x / w).is_finite()) {
                    return Err(at("v: coordinate is not a finite number".into()));
                }
                counts[0] += 1;
            }
            Some("vt") => counts[1] += 1,
            Some("vn") => counts[2] += 1,
            Some("f") => {
                for vertex in words {
                    check_face_vertex(vertex, counts).map_err(at)?;
                }
            }
            _ => {}
        }
    }
    Ok(())
}

fn check_face_vertex(vertex: &str, counts: [usize; 3]) -> std::result::Result<(), String> {
    const WHAT: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    for (j, part) in vertex.split('/').enumerate() {
        let (Some(what), Some(&count)) = (WHAT.get(j), counts.get(j)) else {
            return Err(format!("f: malformed face vertex {vertex:?}"));
        };
        if part.is_empty() && j > 0 {
            continue;
        }
        let x: i64 = part
            .parse()
            .map_err(|_| format!("f: malformed face vertex {vertex:?}"))?;
        // tobj ignores texture and normal indices when the file has none.
        if j > 0 && count == 0 {
            continue;
        }
        let ok = match x {
            0 => false,
            x if x > 0 => usize::try_from(x).is_ok_and(|x| x <= count),
            x => usize::try_from(x.unsigned_abs()).is_ok_and(|x| x <= count),
        };
        if !ok {
            return Err(format!(
                "f: {what} index {x} is out of range ({count} defined before this line)"
            ));
        }
    }
    Ok(())
}

/// A `BufRead` that hands out one line at a time and counts the lines it has
/// started, so that tobj's errors can be given a line number.
struct LineReader<'a> {
    rest: &'a [u8],
    at_line_start: bool,
    line: &'a Cell<usize>,
}

impl Read for LineReader<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let chunk = self.fill_buf()?;
        let n = chunk.len().min(buf.len());
        buf[..n].copy_from_slice(&chunk[..n]);
        self.consume(n);
        Ok(n)
    }
}

impl BufRead for LineReader<'_> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        let end = self
            .rest
            .iter()
            .position(|&b| b == b'\n')
            .map_or(self.rest.len(), |i| i + 1);
        Ok(&self.rest[..end])
    }

    fn consume(&mut self, amt: usize) {
        let (done, rest) = self.rest.split_at(amt.min(self.rest.len()));
        if !done.is_empty() {
            if self.at_line_start {
                self.line.set(self.line.get() + 1);
            }
            self.at_line_start = done.ends_with(b"\n");
        }
        self.rest = rest;
    }
}

/// Reads an MTL file: `newmtl`, `Kd` (reflectance) and `Ke` (radiance; emission
/// is pi x Ke). Errors read `mtl-path[:line]: message`.
fn load_mtl(path: &Path) -> std::result::Result<Vec<Material>, String> {
    let shown = path.display();
    let text =
        std::fs::read_to_string(path).map_err(|e| format!("{shown}: cannot read MTL file: {e}"))?;
    let mut out: Vec<Material> = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let at = |msg: String| format!("{shown}:{}: {msg}", k + 1);
        let line = line.trim();
        let mut words = line.split_whitespace();
        let Some(key) = words.next() else { continue };
        match key {
            "newmtl" => {
                let name = line["newmtl".len()..].trim();
                if name.is_empty() {
                    return Err(at("newmtl: missing material name".into()));
                }
                // Missing Kd / Ke mean black / no emission.
                out.push(Material {
                    name: name.to_string(),
                    reflectance: [0.0; 3],
                    emission: [0.0; 3],
                });
            }
            "Kd" | "Ke" => {
                let Some(m) = out.last_mut() else {
                    return Err(at(format!("{key}: before any newmtl")));
                };
                let c = mtl_colour(words).map_err(|e| at(format!("{key}: {e}")))?;
                // Checked as written (not after scaling), so the message shows the file's
                // numbers.
                let checked = to_rgb(c, true).map_err(|e| at(format!("{key}: {e}")))?;
                if key == "Kd" {
                    // `Kd 1 1 1` is common in real files; a lossless surface is not
                    // physical, so it is capped like every other reader's colours.
                    m.reflectance = checked.map(|x| x.min(super::MAX_REFLECTANCE));
                } else {
                    let e = c.map(|x| x * std::f64::consts::PI);
                    m.emission = to_rgb(e, true).map_err(|e| at(format!("Ke: {e}")))?;
                }
            }
            _ => {}
        }
    }
    Ok(out)
}

/// `r g b`, or a single grey value, up to a trailing `#` comment.
fn mtl_colour<'a>(words: impl Iterator<Item = &'a str>) -> std::result::Result<[f64; 3], String> {
    let words: Vec<&str> = words.take_while(|w| !w.starts_with('#')).collect();
    let nums: Vec<f64> = words
        .iter()
        .map(|w| w.parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("expected numbers, got {:?}", words.join(" ")))?;
    match nums[..] {
        [g] => Ok([g; 3]),
        [r, g, b] => Ok([r, g, b]),
        _ => Err(format!("expected 1 or 3 numbers, got {}", nums.len())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_from_memory_without_mtl() {
        let m = parse(
            b"mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 2 0\nusemtl a\nf 1 2 3 4 5\n",
            "t.obj",
        )
        .unwrap();
        // The pentagon is triangulated; no MTL was read, so there is no material.
        assert_eq!(m.triangles.len(), 3);
        assert!(m.triangles.iter().all(|t| t.material.is_none()));
        assert!(m.no_material.is_some() && m.warnings.is_empty());
        for bad in [
            &b"v 0 0 0\nf 1 2 3\n"[..],
            b"v 0 0 nan\n",
            b"\xff",
            b"f 0 0 0\n",
        ] {
            let e = parse(bad, "t.obj").unwrap_err();
            assert!(e.is_input() && e.to_string().starts_with("t.obj:"), "{e}");
        }
    }

    #[test]
    fn texture_coordinates_and_parts_for_lightmaps() {
        // Group `a` has coordinates (a quad, two triangles), group `b` none.
        let m = parse(
            b"v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 0.25\n\
              g a\nf 1/1 2/2 3/3 4/4\ng b\nf 1 2 3\n",
            "t.obj",
        )
        .unwrap();
        assert_eq!(m.parts, ["a", "b"]);
        let parts: Vec<u32> = m.triangles.iter().map(|t| t.part).collect();
        assert_eq!(parts, [0, 0, 1]);
        // v is flipped to image rows from the top: vt (0, 0.25) is (0, 0.75).
        let uv = m.triangles[0].uv.unwrap();
        assert_eq!(uv[0], [0.0, 1.0]);
        let all: Vec<[f32; 2]> = m.triangles[..2]
            .iter()
            .flat_map(|t| t.uv.unwrap())
            .collect();
        assert!(all.contains(&[0.0, 0.75]), "{all:?}");
        assert_eq!(m.triangles[2].uv, None);
    }
}
