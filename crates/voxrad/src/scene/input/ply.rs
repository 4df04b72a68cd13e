//! PLY meshes (ASCII, binary little- and big-endian), read with `ply-rs-bw`.
//!
//! Read: the `vertex` element's `x y z` (any numeric type) and optional colour
//! `red green blue` (`uchar` 0-255 taken as sRGB, or `float`/`double` 0-1 taken as
//! linear), and the `face` element's `vertex_indices` (or `vertex_index`) lists of
//! any length, fan-triangulated. Other elements and properties are skipped.
//!
//! A face's reflectance is the average of its vertices' colours, capped at
//! [`super::MAX_REFLECTANCE`] and rounded to 8 bits a channel; each distinct colour
//! is one material named `<file>#rrggbb`. Without colours, faces have no material
//! and the scene must set one. PLY has no emission.
//!
//! The header's element counts are not trusted: before any payload is read, the
//! counts times the smallest record size must fit in the bytes (binary) or lines
//! (ASCII) after the header, so a tiny file that claims 2^31 vertices fails at once.

use std::io::Cursor;

use glam::DVec3;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    ElementDef, Encoding, Header, Property, PropertyAccess, PropertyAccessResult, PropertyType,
    ScalarType,
};

use super::{MeshData, MeshTriangle, Palette, check_vertex, input_error};
use crate::Result;
use crate::scene::Material;

/// Reads a PLY file from memory; `name` names it in errors and material names.
pub fn parse(bytes: &[u8], name: &str) -> Result<MeshData> {
    super::guarded(name, "PLY", || parse_inner(bytes, name))
}

/// Reads the PLY file at `path`.
pub fn load(path: &std::path::Path) -> Result<MeshData> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| input_error(&name, format!("cannot read PLY file: {e}")))?;
    parse(&bytes, &name)
}

#[derive(Default)]
struct Vertex {
    p: [f64; 3],
    /// Linear colour channels, as they were set.
    rgb: [Option<f32>; 3],
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Vertex::default()
    }

    fn set_property(&mut self, key: &str, property: Property) -> PropertyAccessResult {
        let axis = match key {
            "x" => Some(0),
            "y" => Some(1),
            "z" => Some(2),
            _ => None,
        };
        if let Some(a) = axis {
            return match scalar(&property) {
                Some(v) => {
                    self.p[a] = v;
                    PropertyAccessResult::Set
                }
                None => PropertyAccessResult::UnsupportedType,
            };
        }
        let channel = match key {
            "red" => 0,
            "green" => 1,
            "blue" => 2,
            _ => return PropertyAccessResult::Ignored,
        };
        self.rgb[channel] = match property {
            Property::UChar(v) => Some(crate::base::colour::srgb_to_linear(v)),
            Property::Float(v) => Some(v),
            Property::Double(v) => Some(v as f32),
            // Other colour encodings are not read.
            _ => return PropertyAccessResult::Ignored,
        };
        PropertyAccessResult::Set
    }
}

#[derive(Default)]
struct Face {
    indices: Option<Vec<i64>>,
}

impl PropertyAccess for Face {
    fn new() -> Self {
        Face::default()
    }

    fn set_property(&mut self, key: &str, property: Property) -> PropertyAccessResult {
        if key != "vertex_indices" && key != "vertex_index" {
            return PropertyAccessResult::Ignored;
        }
        let list: Vec<i64> = match property {
            Property::ListChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListInt(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUInt(v) => v.into_iter().map(i64::from).collect(),
            _ => return PropertyAccessResult::UnsupportedType,
        };
        self.indices = Some(list);
        PropertyAccessResult::Set
    }
}

/// An element read only to get past it.
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Char(v) => v.into(),
        Property::UChar(v) => v.into(),
        Property::Short(v) => v.into(),
        Property::UShort(v) => v.into(),
        Property::Int(v) => v.into(),
        Property::UInt(v) => v.into(),
        Property::Float(v) => v.into(),
        Property::Double(v) => v,
        _ => return None,
    })
}

fn scalar_size(t: &ScalarType) -> u64 {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

/// Smallest encoded size of one record of `e` in a binary file (lists empty).
fn min_record_size(e: &ElementDef) -> u64 {
    e.properties
        .values()
        .map(|p| match &p.data_type {
            PropertyType::Scalar(t) => scalar_size(t),
            PropertyType::List(count, _) => scalar_size(count),
        })
        .sum()
}

/// Checks the header's counts against the payload actually present.
fn check_counts(header: &Header, payload: &[u8], name: &str) -> Result<()> {
    let mut need: u64 = 0;
    for e in header.elements.values() {
        let count = e.count as u64;
        let size = match header.encoding {
            // One line per record.
            Encoding::Ascii => 1,
            _ => min_record_size(e),
        };
        if size == 0 && count > 0 {
            return Err(input_error(
                name,
                format!(
                    "element {:?} has no properties but a count of {count}",
                    e.name
                ),
            ));
        }
        need = count
            .checked_mul(size)
            .and_then(|n| need.checked_add(n))
            .ok_or_else(|| input_error(name, "element counts overflow"))?;
    }
    let (have, unit) = match header.encoding {
        Encoding::Ascii => (payload.split(|&b| b == b'\n').count() as u64, "lines"),
        _ => (payload.len() as u64, "bytes"),
    };
    if need > have {
        return Err(input_error(
            name,
            format!(
                "the header declares more data than the file holds (at least {need} {unit} \
                 needed, {have} present): truncated, or the counts are wrong"
            ),
        ));
    }
    Ok(())
}

fn parse_inner(bytes: &[u8], name: &str) -> Result<MeshData> {
    let bad = |what: &str, e: ply_rs_bw::parser::ParseError| {
        input_error(name, format!("{what}: {}", e.to_string().trim()))
    };
    if !bytes.starts_with(b"ply") {
        return Err(input_error(name, "not a PLY file (no `ply` magic line)"));
    }
    let mut reader = Reader::new(Cursor::new(bytes));
    let header = Parser::<Skip>::new()
        .read_header(&mut reader)
        .map_err(|e| bad("bad PLY header", e))?;
    let start = usize::try_from(reader.get_ref().position()).unwrap_or(usize::MAX);
    check_counts(&header, bytes.get(start..).unwrap_or(&[]), name)?;

    let vertex_def = header.elements.get("vertex");
    let face_def = header.elements.get("face");
    let (Some(vertex_def), Some(face_def)) = (vertex_def, face_def) else {
        return Err(input_error(
            name,
            "a PLY mesh needs `vertex` and `face` elements",
        ));
    };
    for axis in ["x", "y", "z"] {
        if !vertex_def.properties.contains_key(axis) {
            return Err(input_error(
                name,
                format!("vertex has no `{axis}` property"),
            ));
        }
    }
    let has_colour = ["red", "green", "blue"]
        .iter()
        .all(|c| vertex_def.properties.contains_key(*c));
    if !face_def.properties.contains_key("vertex_indices")
        && !face_def.properties.contains_key("vertex_index")
    {
        return Err(input_error(name, "face has no `vertex_indices` list"));
    }

    let mut vertices = Vec::new();
    let mut faces = Vec::new();
    for (key, def) in &header.elements {
        let what = format!("element {key:?}");
        match key.as_str() {
            "vertex" => {
                vertices = Parser::<Vertex>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(|e| bad(&what, e))?;
            }
            "face" => {
                faces = Parser::<Face>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(|e| bad(&what, e))?;
            }
            _ => {
                Parser::<Skip>::new()
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(|e| bad(&what, e))?;
            }
        }
    }

    let mut points = Vec::with_capacity(vertices.len());
    for (k, v) in vertices.iter().enumerate() {
        let p = DVec3::from_array(v.p);
        check_vertex(name, format_args!("vertex {k}"), p)?;
        points.push(p);
    }
    let mut palette: Palette<[u8; 3]> = Palette::default();
    let label = super::file_label(name);
    let mut triangles = Vec::new();
    for (f, face) in faces.iter().enumerate() {
        let Some(list) = &face.indices else {
            return Err(input_error(name, format!("face {f} has no vertex list")));
        };
        let mut idx = Vec::with_capacity(list.len());
        for &i in list {
            let k = usize::try_from(i)
                .ok()
                .filter(|&k| k < points.len())
                .ok_or_else(|| {
                    input_error(
                        name,
                        format!(
                            "face {f}: vertex index {i} is out of range ({} vertices)",
                            points.len()
                        ),
                    )
                })?;
            idx.push(k);
        }
        if idx.len() < 3 {
            continue;
        }
        let material = if has_colour {
            let mut sum = [0.0f64; 3];
            for &k in &idx {
                for (c, s) in sum.iter_mut().enumerate() {
                    let x = vertices[k].rgb[c].unwrap_or(0.0);
                    if !x.is_finite() {
                        return Err(input_error(
                            name,
                            format!("vertex {k}: colour is not a finite number"),
                        ));
                    }
                    *s += f64::from(x);
                }
            }
            let avg = sum.map(|s| (s / idx.len() as f64) as f32);
            let q = crate::base::colour::to_8bit(avg);
            Some(palette.get(q, || Material {
                name: format!("{label}#{:02x}{:02x}{:02x}", q[0], q[1], q[2]),
                reflectance: super::reflectance_of(q),
                emission: [0.0; 3],
            }))
        } else {
            None
        };
        for j in 1..idx.len() - 1 {
            triangles.push(MeshTriangle {
                vertices: [points[idx[0]], points[idx[j]], points[idx[j + 1]]],
                material,
                two_sided: false,
                // A PLY is one part, without texture coordinates.
                part: 0,
                uv: None,
            });
        }
    }
    Ok(MeshData {
        triangles,
        materials: palette.materials,
        warnings: Vec::new(),
        no_material: (!has_colour).then(|| "the PLY has no vertex colours".to_string()),
        parts: vec![label.to_string()],
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const ASCII: &str = "ply\nformat ascii 1.0\ncomment test\nelement vertex 4\n\
        property float x\nproperty float y\nproperty float z\n\
        property uchar red\nproperty uchar green\nproperty uchar blue\n\
        element face 1\nproperty list uchar int vertex_indices\nend_header\n\
        0 0 0 255 0 0\n1 0 0 255 0 0\n1 1 0 255 0 0\n0 1 0 255 0 0\n4 0 1 2 3\n";

    fn binary(big: bool, vertex_count: u32, colours: bool) -> Vec<u8> {
        let fmt = if big {
            "binary_big_endian"
        } else {
            "binary_little_endian"
        };
        let colour = if colours {
            "property float red\nproperty float green\nproperty float blue\n"
        } else {
            ""
        };
        let mut out = format!(
            "ply\nformat {fmt} 1.0\nelement vertex {vertex_count}\nproperty double x\n\
             property double y\nproperty double z\n{colour}element face 1\n\
             property list uchar uint vertex_index\nend_header\n"
        )
        .into_bytes();
        let f64b = |x: f64| {
            if big {
                x.to_be_bytes()
            } else {
                x.to_le_bytes()
            }
        };
        let f32b = |x: f32| {
            if big {
                x.to_be_bytes()
            } else {
                x.to_le_bytes()
            }
        };
        let u32b = |x: u32| {
            if big {
                x.to_be_bytes()
            } else {
                x.to_le_bytes()
            }
        };
        for p in [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]] {
            for x in p {
                out.extend(f64b(x));
            }
            if colours {
                for c in [0.25f32, 0.5, 1.0] {
                    out.extend(f32b(c));
                }
            }
        }
        out.push(3);
        for i in [0, 1, 2] {
            out.extend(u32b(i));
        }
        out
    }

    fn err(bytes: &[u8]) -> String {
        let e = parse(bytes, "t.ply").unwrap_err();
        assert!(e.is_input(), "{e:?}");
        let msg = e.to_string();
        assert!(msg.starts_with("t.ply: "), "{msg}");
        assert!(!msg.contains("reader failed"), "the reader panicked: {msg}");
        assert!(!msg.contains('\n'), "{msg}");
        msg
    }

    #[test]
    fn ascii_quad_with_srgb_colours() {
        let m = parse(ASCII.as_bytes(), "dir/q.ply").unwrap();
        assert_eq!(m.triangles.len(), 2);
        assert_eq!(m.materials.len(), 1);
        assert_eq!(m.materials[0].name, "q.ply#ff0000");
        assert_eq!(m.materials[0].reflectance, [0.99, 0.0, 0.0]);
        assert!(m.triangles.iter().all(|t| t.material == Some(0)));
        assert_eq!(m.triangles[1].vertices[2], DVec3::new(0.0, 1.0, 0.0));
        assert!(m.no_material.is_none());
    }

    #[test]
    fn binary_both_endians_with_linear_colours() {
        for big in [false, true] {
            let m = parse(&binary(big, 3, true), "b.ply").unwrap();
            assert_eq!(m.triangles.len(), 1);
            assert_eq!(m.triangles[0].vertices[1], DVec3::new(2.0, 0.0, 0.0));
            let r = m.materials[0].reflectance;
            assert_eq!(r, [64.0 / 255.0, 128.0 / 255.0, 0.99]);
            let m = parse(&binary(big, 3, false), "b.ply").unwrap();
            assert_eq!(m.triangles[0].material, None);
            assert!(m.no_material.is_some());
        }
    }

    #[test]
    fn corrupted_bytes_never_panic() {
        // Deterministic byte flips, mostly digit for digit so the header stays
        // readable: any outcome but a panic.
        let mut x: u64 = 0x2545_F491_4F6C_DD1D;
        for good in [
            ASCII.as_bytes().to_vec(),
            binary(false, 3, true),
            binary(true, 3, false),
        ] {
            for _ in 0..10_000 {
                let mut b = good.clone();
                for _ in 0..1 + (x % 3) {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    let at = (x % b.len() as u64) as usize;
                    if b[at].is_ascii_digit() && !x.is_multiple_of(8) {
                        b[at] = b'0' + ((x >> 32) % 10) as u8;
                    } else if x.is_multiple_of(3) {
                        b[at] = (x >> 32) as u8;
                    }
                }
                if let Err(e) = parse(&b, "t.ply") {
                    let msg = e.to_string();
                    assert!(e.is_input() && msg.starts_with("t.ply: "), "{msg}");
                    assert!(!msg.contains("reader failed"), "the reader panicked: {msg}");
                }
            }
        }
    }

    #[test]
    fn rejects_hostile_files() {
        // Header counts larger than the file, binary and ASCII.
        let msg = err(&binary(false, 1 << 31, false));
        assert!(msg.contains("declares more data"), "{msg}");
        let lie = ASCII.replace("element vertex 4", "element vertex 2147483648");
        assert!(err(lie.as_bytes()).contains("declares more data"));
        // Truncated anywhere, and garbage.
        for bytes in [ASCII.as_bytes().to_vec(), binary(true, 3, true)] {
            for cut in 0..bytes.len() {
                if bytes[cut..].iter().all(u8::is_ascii_whitespace) {
                    continue;
                }
                if let Err(e) = parse(&bytes[..cut], "t.ply") {
                    let msg = e.to_string();
                    assert!(e.is_input() && msg.starts_with("t.ply: "), "{msg}");
                    assert!(!msg.contains("reader failed"), "the reader panicked: {msg}");
                } else {
                    panic!("a PLY cut at {cut} parsed");
                }
            }
        }
        err(b"\x00\xffgarbage");
        err(b"ply\nformat ascii 1.0\nelement vertex 1\nend_header\n\n");
        err(b"ply\nformat binary_little_endian 1.0\nelement x 99999999\nend_header\n");
        // Index past the vertex count, negative index.
        let msg = err(ASCII.replace("4 0 1 2 3", "4 0 1 2 4").as_bytes());
        assert!(msg.contains("face 0: vertex index 4"), "{msg}");
        let ints = ASCII.replace("4 0 1 2 3", "3 0 -1 2");
        assert!(err(ints.as_bytes()).contains("face 0"));
        // Non-finite coordinates.
        // (The ASCII grammar refuses `nan` itself; 1e39 overflows a float to inf.)
        err(ASCII.replace("1 1 0 255", "1 nan 0 255").as_bytes());
        let msg = err(ASCII.replace("1 1 0 255", "1 1e39 0 255").as_bytes());
        assert!(msg.contains("vertex 2"), "{msg}");
        let mut b = binary(false, 3, false);
        let at = b.len() - 13 - 8;
        b[at..at + 8].copy_from_slice(&f64::INFINITY.to_le_bytes());
        assert!(err(&b).contains("vertex 2"));
    }
}
