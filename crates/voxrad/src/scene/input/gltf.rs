//! glTF 2.0 meshes, `.gltf` (JSON) or `.glb` (binary), read with the `gltf` crate
//! for the document; buffers and images are fetched here, so that this module
//! decides what may be read.
//!
//! Read: the default scene (else scene 0, else every root node) with node
//! transforms (matrix or TRS, parent then child); primitives of mode triangles,
//! triangle strip and triangle fan, indexed or not (other modes are skipped with a
//! warning). A node mirrored by its transform keeps its faces' front side.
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
//! or with more than [`MAX_INSTANCES`] node instances.

use std::collections::HashMap;
use std::io::Read;
use std::path::{Component, Path};

use glam::{DMat4, DVec3};
use gltf::accessor::Accessor;
use gltf::mesh::Mode;
use gltf::texture::WrappingMode;

use super::{MeshData, MeshMaterial, MeshTriangle, Palette, input_error};
use crate::Result;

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

/// What an accessor is read as.
#[derive(Clone, Copy, Debug)]
enum Kind {
    Positions,
    Indices,
    TexCoords,
}

/// A decoded texture: RGB8 texels, sRGB.
struct Texture {
    width: usize,
    height: usize,
    rgb: Vec<u8>,
}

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

    /// The bytes of a URI: `data:` (base64) or a file inside the glTF's folder, at
    /// most `limit` bytes of it.
    fn fetch(&self, uri: &str, limit: u64, what: &str) -> Result<Vec<u8>> {
        if let Some(rest) = uri.strip_prefix("data:") {
            let (meta, payload) = rest
                .split_once(',')
                .ok_or_else(|| self.err(format!("{what}: malformed data URI")))?;
            if !meta.ends_with(";base64") {
                return Err(self.err(format!("{what}: only base64 data URIs are supported")));
            }
            return base64(payload)
                .ok_or_else(|| self.err(format!("{what}: bad base64 in data URI")));
        }
        let shown: String = uri.chars().take(200).collect();
        let refuse = |why: &str| self.err(format!("{what}: URI {shown:?} {why}"));
        let Some(folder) = self.folder else {
            return Err(refuse(
                "is external, and this glTF is read without a folder",
            ));
        };
        let decoded = percent_decode(uri).ok_or_else(|| refuse("is not a valid relative URI"))?;
        if decoded.contains(':') || decoded.starts_with(['/', '\\']) {
            return Err(refuse(
                "is absolute (only files in the glTF's own folder are read)",
            ));
        }
        let rel = Path::new(&decoded);
        if rel
            .components()
            .any(|c| matches!(c, Component::RootDir | Component::Prefix(_)))
        {
            return Err(refuse(
                "is absolute (only files in the glTF's own folder are read)",
            ));
        }
        // `..` may not climb above the folder, whatever exists on disk.
        let mut depth = 0usize;
        for c in rel.components() {
            match c {
                Component::Normal(_) => depth += 1,
                Component::ParentDir if depth == 0 => {
                    return Err(refuse("points outside the glTF's own folder"));
                }
                Component::ParentDir => depth -= 1,
                _ => {}
            }
        }
        let base = folder
            .canonicalize()
            .map_err(|e| self.err(format!("{what}: cannot resolve the glTF's folder: {e}")))?;
        let target = base
            .join(rel)
            .canonicalize()
            .map_err(|e| refuse(&format!("cannot be read: {e}")))?;
        if !target.starts_with(&base) {
            return Err(refuse("points outside the glTF's own folder"));
        }
        let file =
            std::fs::File::open(&target).map_err(|e| refuse(&format!("cannot be read: {e}")))?;
        let mut data = Vec::new();
        file.take(limit.min(MAX_FILE_BYTES))
            .read_to_end(&mut data)
            .map_err(|e| refuse(&format!("cannot be read: {e}")))?;
        Ok(data)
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

    /// Checks that an accessor's declared extent lies inside its view and buffer,
    /// before the crate's reader (whose arithmetic is unchecked) sees it.
    fn check_accessor(&self, a: &Accessor, what: &str, kind: Kind) -> Result<()> {
        let bad = |m: &str| self.err(format!("{what}: accessor {}: {m}", a.index()));
        use gltf::accessor::{DataType as D, Dimensions};
        let ok = match kind {
            Kind::Positions => a.data_type() == D::F32 && a.dimensions() == Dimensions::Vec3,
            Kind::Indices => {
                matches!(a.data_type(), D::U8 | D::U16 | D::U32)
                    && a.dimensions() == Dimensions::Scalar
            }
            Kind::TexCoords => {
                matches!(a.data_type(), D::U8 | D::U16 | D::F32)
                    && a.dimensions() == Dimensions::Vec2
            }
        };
        if !ok {
            return Err(bad(&format!(
                "has the wrong type for {kind:?} ({:?} {:?})",
                a.data_type(),
                a.dimensions()
            )));
        }
        if a.sparse().is_some() {
            return Err(bad("sparse accessors are not supported"));
        }
        let view = a.view().ok_or_else(|| bad("has no bufferView"))?;
        let data_len = self.buffers.get(view.buffer().index()).map_or(0, Vec::len) as u64;
        let view_end = (view.offset() as u64).checked_add(view.length() as u64);
        if view_end.is_none_or(|e| e > data_len) {
            return Err(bad("its bufferView lies outside its buffer"));
        }
        if a.count() == 0 {
            return Err(bad("is empty"));
        }
        let size = a.size() as u64;
        let stride = view.stride().map_or(size, |s| s as u64);
        let end = (a.count() as u64 - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(size))
            .and_then(|x| x.checked_add(a.offset() as u64));
        if stride < size || end.is_none_or(|e| e > view.length() as u64) {
            return Err(bad("lies outside its bufferView"));
        }
        Ok(())
    }

    fn primitive(&mut self, mesh: &gltf::Mesh, p: &gltf::Primitive, world: &DMat4) -> Result<()> {
        let what = format!("mesh {} primitive {}", mesh.index(), p.index());
        let mode = p.mode();
        if !matches!(
            mode,
            Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
        ) {
            self.warn(format!(
                "{what}: mode {mode:?} skipped (only triangles are read)"
            ));
            return Ok(());
        }
        let positions_acc = p
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| self.err(format!("{what}: no POSITION attribute")))?;
        self.check_accessor(&positions_acc, &what, Kind::Positions)?;
        if let Some(a) = p.indices() {
            self.check_accessor(&a, &what, Kind::Indices)?;
        }
        let material = p.material();
        let base_tex = material.pbr_metallic_roughness().base_color_texture();
        let emissive_tex = material.emissive_texture();
        for info in [&base_tex, &emissive_tex].into_iter().flatten() {
            if let Some(a) = p.get(&gltf::Semantic::TexCoords(info.tex_coord())) {
                self.check_accessor(&a, &what, Kind::TexCoords)?;
            }
        }

        let buffers = &self.buffers;
        let reader = p.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
        let positions: Vec<[f32; 3]> = reader
            .read_positions()
            .ok_or_else(|| self.err(format!("{what}: POSITION cannot be read")))?
            .collect();
        let n = positions.len();
        let indices: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..u32::try_from(n).unwrap_or(u32::MAX)).collect(),
        };
        let uv = |info: &Option<gltf::texture::Info>| -> Option<Vec<[f32; 2]>> {
            let set = info.as_ref()?.tex_coord();
            Some(reader.read_tex_coords(set)?.into_f32().collect())
        };
        let (base_uv, emissive_uv) = (uv(&base_tex), uv(&emissive_tex));

        let mut points = Vec::with_capacity(n);
        for (k, q) in positions.iter().enumerate() {
            let local = DVec3::from_array(q.map(f64::from));
            if !local.is_finite() {
                return Err(self.err(format!("{what}: vertex {k} is not finite: {local}")));
            }
            let p = world.transform_point3(local);
            super::check_vertex(
                self.name,
                format_args!("{what}: vertex {k} (transformed)"),
                p,
            )?;
            points.push(p);
        }
        for (k, &i) in indices.iter().enumerate() {
            if i as usize >= n {
                return Err(self.err(format!("{what}: index {k} is {i}, past the {n} vertices")));
            }
        }
        let corners: Vec<[u32; 3]> = match mode {
            Mode::Triangles => indices
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect(),
            Mode::TriangleStrip => (0..indices.len().saturating_sub(2))
                .map(|i| {
                    let (a, b, c) = (indices[i], indices[i + 1], indices[i + 2]);
                    if i % 2 == 0 { [a, b, c] } else { [b, a, c] }
                })
                .collect(),
            _ => (1..indices.len().saturating_sub(1))
                .map(|i| [indices[0], indices[i], indices[i + 1]])
                .collect(),
        };
        if self.out.triangles.len() + corners.len() > MAX_TRIANGLES {
            return Err(self.err(format!("more than {MAX_TRIANGLES} triangles")));
        }

        // Material constants.
        let has_material = material.index().is_some();
        let factor = material.pbr_metallic_roughness().base_color_factor();
        let strength = material.emissive_strength().unwrap_or(1.0);
        let radiance = material
            .emissive_factor()
            .map(|x| f64::from(x) * f64::from(strength));
        if radiance.iter().any(|x| !x.is_finite() || *x < 0.0) || !strength.is_finite() {
            return Err(self.err(format!("{what}: emission is not a finite number >= 0")));
        }
        let base = match (&base_tex, &base_uv) {
            (Some(info), Some(uv)) => {
                Some((self.texture(info.texture(), &what)?, info.texture(), uv))
            }
            (Some(info), None) => {
                self.warn(format!(
                    "{what}: no TEXCOORD_{} for its base-colour texture; factor used alone",
                    info.tex_coord()
                ));
                None
            }
            _ => None,
        };
        let emissive = match (&emissive_tex, &emissive_uv) {
            (Some(info), Some(uv)) if radiance.iter().any(|&x| x > 0.0) => {
                Some((self.texture(info.texture(), &what)?, info.texture(), uv))
            }
            (Some(info), None) => {
                self.warn(format!(
                    "{what}: no TEXCOORD_{} for its emissive texture; factor used alone",
                    info.tex_coord()
                ));
                None
            }
            _ => None,
        };
        for (_, _, uv) in [&base, &emissive].into_iter().flatten() {
            if uv.len() < n {
                return Err(self.err(format!("{what}: fewer texture coordinates than vertices")));
            }
        }
        let label = super::file_label(self.name);
        let mat_name = match (material.index(), material.name()) {
            (_, Some(s)) if !s.is_empty() => s.to_string(),
            (Some(k), _) => format!("material{k}"),
            (None, _) => String::new(),
        };
        let two_sided = material.double_sided();
        let flip = world.determinant() < 0.0;

        for c in corners {
            let mut v = c.map(|i| points[i as usize]);
            if flip {
                v.swap(1, 2);
            }
            let m = if has_material {
                let avg = |tex: &Option<(usize, gltf::Texture, &Vec<[f32; 2]>)>| -> [f32; 3] {
                    match tex {
                        Some((t, texture, uv)) => {
                            let s = texture.sampler();
                            let uvs = c.map(|i| uv[i as usize]);
                            self.average(&self.textures[t], uvs, s.wrap_s(), s.wrap_t())
                        }
                        None => [1.0; 3],
                    }
                };
                let b = avg(&base);
                let refl = crate::base::colour::to_8bit(std::array::from_fn(|k| factor[k] * b[k]));
                let e = crate::base::colour::to_8bit(avg(&emissive));
                let emission: [f32; 3] = std::array::from_fn(|k| {
                    (std::f64::consts::PI * radiance[k] * f64::from(e[k]) / 255.0) as f32
                });
                if emission.iter().any(|x| !x.is_finite()) {
                    return Err(self.err(format!("{what}: emission overflows")));
                }
                let key = (
                    material.index(),
                    refl,
                    emission.map(f32::to_bits),
                    two_sided,
                );
                let textured = base.is_some() || emissive.is_some();
                Some(self.palette.get(key, || MeshMaterial {
                    name: if textured {
                        format!(
                            "{label}#{mat_name}#{:02x}{:02x}{:02x}",
                            refl[0], refl[1], refl[2]
                        )
                    } else {
                        format!("{label}#{mat_name}")
                    },
                    reflectance: super::reflectance_of(refl),
                    emission,
                }))
            } else {
                None
            };
            self.out.triangles.push(MeshTriangle {
                vertices: v,
                material: m,
                two_sided,
            });
        }
        if !has_material && self.out.no_material.is_none() {
            self.out.no_material = Some(format!("{what} has no material"));
        }
        Ok(())
    }

    /// The texture of a glTF texture's image, decoded once; its key in `textures`.
    fn texture(&mut self, texture: gltf::Texture, what: &str) -> Result<usize> {
        let image = texture.source();
        let i = image.index();
        if self.textures.contains_key(&i) {
            return Ok(i);
        }
        let what = format!("{what}: image {i}");
        // The crate's `Image::source` unwraps these; validation does not check them.
        let json = self.doc.as_json().images.get(i);
        match json.map(|j| {
            (
                j.buffer_view.is_some(),
                j.uri.is_some(),
                j.mime_type.is_some(),
            )
        }) {
            Some((true, _, true)) | Some((false, true, _)) => {}
            _ => {
                return Err(self.err(format!(
                    "{what}: needs a uri, or a bufferView with a mimeType"
                )));
            }
        }
        let bytes: Vec<u8> = match image.source() {
            gltf::image::Source::View { view, .. } => {
                let data = self.buffers.get(view.buffer().index());
                let end = view.offset().checked_add(view.length());
                end.and_then(|e| data?.get(view.offset()..e))
                    .ok_or_else(|| self.err(format!("{what}: bufferView outside its buffer")))?
                    .to_vec()
            }
            gltf::image::Source::Uri { uri, .. } => self.fetch(uri, MAX_IMAGE_BYTES, &what)?,
        };
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_TEXTURE_SIDE);
        limits.max_image_height = Some(MAX_TEXTURE_SIDE);
        limits.max_alloc = Some(MAX_IMAGE_BYTES.saturating_sub(self.texture_bytes));
        let mut decoder = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| self.err(format!("{what}: {e}")))?;
        decoder.limits(limits);
        let decoded = decoder
            .decode()
            .map_err(|e| {
                self.err(format!(
                    "{what}: cannot decode (PNG and JPEG are read): {e}"
                ))
            })?
            .into_rgb8();
        let (width, height) = (decoded.width() as usize, decoded.height() as usize);
        self.texture_bytes += decoded.as_raw().len() as u64;
        if width == 0 || height == 0 {
            return Err(self.err(format!("{what}: empty image")));
        }
        self.textures.insert(
            i,
            Texture {
                width,
                height,
                rgb: decoded.into_raw(),
            },
        );
        Ok(i)
    }

    /// The linear colour of `tex` averaged over a triangle with these texture
    /// coordinates: nine samples, the centroids of its 3 x 3 subdivision.
    fn average(
        &self,
        tex: &Texture,
        uv: [[f32; 2]; 3],
        ws: WrappingMode,
        wt: WrappingMode,
    ) -> [f32; 3] {
        const N: usize = 3;
        let mut sum = [0.0f32; 3];
        let mut count = 0.0f32;
        let mut sample = |a: f32, b: f32| {
            let at = |k: usize| (1.0 - a - b) * uv[0][k] + a * uv[1][k] + b * uv[2][k];
            let x = texel(wrap(at(0), ws), tex.width);
            let y = texel(wrap(at(1), wt), tex.height);
            let o = 3 * (y * tex.width + x);
            for (k, s) in sum.iter_mut().enumerate() {
                *s += self.srgb[tex.rgb[o + k] as usize];
            }
            count += 1.0;
        };
        let n = N as f32;
        for i in 0..N {
            for j in 0..N - i {
                sample((i as f32 + 1.0 / 3.0) / n, (j as f32 + 1.0 / 3.0) / n);
                if i + j + 1 < N {
                    sample((i as f32 + 2.0 / 3.0) / n, (j as f32 + 2.0 / 3.0) / n);
                }
            }
        }
        sum.map(|s| s / count)
    }
}

/// A texture coordinate brought into [0, 1] by a wrap mode (NaN counts as 0).
fn wrap(u: f32, mode: WrappingMode) -> f32 {
    let u = if u.is_finite() { u } else { 0.0 };
    match mode {
        WrappingMode::ClampToEdge => u.clamp(0.0, 1.0),
        WrappingMode::Repeat => u - u.floor(),
        WrappingMode::MirroredRepeat => {
            let t = u - 2.0 * (u / 2.0).floor();
            if t > 1.0 { 2.0 - t } else { t }
        }
    }
}

/// The texel holding coordinate `u` in [0, 1] of a row `size` texels long.
fn texel(u: f32, size: usize) -> usize {
    ((u * size as f32) as usize).min(size - 1)
}

/// `%xx` escapes decoded; `None` if malformed or not UTF-8.
fn percent_decode(s: &str) -> Option<String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Standard base64 (padding optional, no whitespace); `None` if malformed.
fn base64(s: &str) -> Option<Vec<u8>> {
    let s = s.trim_end_matches('=');
    let mut out = Vec::with_capacity(s.len() / 4 * 3 + 3);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in s.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

/// Small glTF files built in memory, for tests here and in the scene compiler.
#[cfg(test)]
pub(crate) mod testdata {
    use serde_json::{Value, json};

    /// A 2 x 2 PNG: left column white, right column black.
    pub fn png() -> Vec<u8> {
        let px = [255, 255, 255, 0, 0, 0, 255, 255, 255, 0, 0, 0];
        let img = image::RgbImage::from_raw(2, 2, px.to_vec()).unwrap();
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Png).unwrap();
        out.into_inner()
    }

    /// The binary buffer: a unit quad's positions (0), texture coordinates (48),
    /// u16 indices (80), then the PNG (92).
    pub fn bin() -> Vec<u8> {
        let mut b = Vec::new();
        for p in [[0f32, 0., 0.], [1., 0., 0.], [1., 1., 0.], [0., 1., 0.]] {
            p.iter().for_each(|x| b.extend(x.to_le_bytes()));
        }
        for t in [[0f32, 0.], [1., 0.], [1., 1.], [0., 1.]] {
            t.iter().for_each(|x| b.extend(x.to_le_bytes()));
        }
        for i in [0u16, 1, 2, 0, 2, 3] {
            b.extend(i.to_le_bytes());
        }
        b.extend(png());
        b
    }

    /// The document: a parent node with a translation matrix (10, 0, 0) above a
    /// child scaled by 2 holding the quad; a textured, emissive, double-sided
    /// material. `buffer_uri` none means the GLB chunk; `image_uri` none means the
    /// PNG in the buffer.
    pub fn doc(buffer_uri: Option<&str>, image_uri: Option<&str>, buffer_len: usize) -> Value {
        let png_len = png().len();
        let mut buffer = json!({ "byteLength": buffer_len });
        if let Some(u) = buffer_uri {
            buffer["uri"] = json!(u);
        }
        let image = match image_uri {
            Some(u) => json!({ "uri": u }),
            None => json!({ "bufferView": 3, "mimeType": "image/png" }),
        };
        json!({
            "asset": { "version": "2.0" },
            "extensionsUsed": ["KHR_materials_emissive_strength"],
            "scene": 0,
            "scenes": [{ "nodes": [0] }],
            "nodes": [
                { "children": [1],
                  "matrix": [1,0,0,0, 0,1,0,0, 0,0,1,0, 10,0,0,1] },
                { "mesh": 0, "scale": [2, 2, 2] }
            ],
            "meshes": [{ "primitives": [{
                "attributes": { "POSITION": 0, "TEXCOORD_0": 1 },
                "indices": 2, "material": 0 }] }],
            "materials": [{
                "name": "glow",
                "pbrMetallicRoughness": {
                    "baseColorFactor": [0.5, 1, 1, 1],
                    "baseColorTexture": { "index": 0 } },
                "emissiveFactor": [1, 0.5, 0],
                "extensions": { "KHR_materials_emissive_strength": { "emissiveStrength": 4 } },
                "doubleSided": true }],
            "textures": [{ "source": 0, "sampler": 0 }],
            "samplers": [{ "wrapS": 33071, "wrapT": 33071 }],
            "images": [image],
            "buffers": [buffer],
            "bufferViews": [
                { "buffer": 0, "byteOffset": 0, "byteLength": 48 },
                { "buffer": 0, "byteOffset": 48, "byteLength": 32 },
                { "buffer": 0, "byteOffset": 80, "byteLength": 12 },
                { "buffer": 0, "byteOffset": 92, "byteLength": png_len }
            ],
            "accessors": [
                { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
                  "min": [0, 0, 0], "max": [1, 1, 0] },
                { "bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2" },
                { "bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR" }
            ]
        })
    }

    /// A GLB of `doc` with `bin` as its binary chunk.
    pub fn glb(doc: &Value, bin: &[u8]) -> Vec<u8> {
        let mut json = serde_json::to_vec(doc).unwrap();
        while !json.len().is_multiple_of(4) {
            json.push(b' ');
        }
        let mut bin = bin.to_vec();
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let total = 12 + 8 + json.len() + 8 + bin.len();
        let mut out = b"glTF".to_vec();
        for x in [2, total as u32, json.len() as u32, 0x4E4F_534A] {
            out.extend(x.to_le_bytes());
        }
        out.extend(json);
        for x in [bin.len() as u32, 0x004E_4942] {
            out.extend(x.to_le_bytes());
        }
        out.extend(bin);
        out
    }

    /// The whole thing as one GLB.
    pub fn quad_glb() -> Vec<u8> {
        let bin = bin();
        glb(&doc(None, None, bin.len()), &bin)
    }
}

#[cfg(test)]
mod tests {
    use super::testdata::*;
    use super::*;

    fn err(bytes: &[u8], folder: Option<&Path>) -> String {
        let e = parse(bytes, folder, "t.glb").unwrap_err();
        assert!(e.is_input(), "{e:?}");
        let msg = e.to_string();
        assert!(msg.starts_with("t.glb: "), "{msg}");
        assert!(!msg.contains("reader failed"), "the reader panicked: {msg}");
        assert!(!msg.contains('\n'), "{msg}");
        msg
    }

    fn check_quad(m: &MeshData) {
        assert_eq!(m.triangles.len(), 2);
        let v = m.triangles[0].vertices;
        assert_eq!(
            v,
            [[10., 0., 0.], [12., 0., 0.], [12., 2., 0.]].map(DVec3::from_array)
        );
        assert!(m.triangles.iter().all(|t| t.two_sided));
        // Emission is pi x factor x strength.
        let pi = std::f64::consts::PI;
        for t in &m.triangles {
            let mat = &m.materials[t.material.unwrap() as usize];
            assert_eq!(mat.emission, [4.0 * pi, 2.0 * pi, 0.0].map(|x| x as f32));
            assert!(mat.name.starts_with("t.glb#glow#"), "{}", mat.name);
        }
        // The texture is white left, black right: each triangle averages the part
        // it covers, and the two halves make up the whole.
        let refl = |k: usize| m.materials[m.triangles[k].material.unwrap() as usize].reflectance;
        let (a, b) = (refl(0), refl(1));
        assert!(0.0 < a[1] && a[1] < b[1] && b[1] < 1.0, "{a:?} {b:?}");
        assert!((a[1] + b[1] - 1.0).abs() <= 2.0 / 255.0, "{a:?} {b:?}");
        assert!((a[0] - 0.5 * a[1]).abs() <= 1.0 / 255.0, "{a:?}");
        assert_eq!(a[1], a[2]);
    }

    #[test]
    fn glb_quad_with_texture_transforms_and_emission() {
        let m = parse(&quad_glb(), None, "t.glb").unwrap();
        check_quad(&m);
        assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    }

    #[test]
    fn gltf_with_external_and_data_uris() {
        let dir = tempfile::tempdir().unwrap();
        let bin = bin();
        std::fs::write(dir.path().join("quad data.bin"), &bin).unwrap();
        std::fs::write(dir.path().join("tex.png"), png()).unwrap();
        let doc = doc(Some("quad%20data.bin"), Some("./tex.png"), bin.len());
        let m = parse(doc.to_string().as_bytes(), Some(dir.path()), "t.glb").unwrap();
        check_quad(&m);
        // Embedded as base64 data URIs, no folder needed.
        let b64 = |b: &[u8]| {
            const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
            let mut s = String::new();
            for c in b.chunks(3) {
                let n = c
                    .iter()
                    .enumerate()
                    .fold(0u32, |n, (k, &x)| n | u32::from(x) << (16 - 8 * k));
                for k in 0..=c.len() {
                    s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
                }
            }
            s
        };
        assert_eq!(base64(&b64(b"hello!?")).unwrap(), b"hello!?");
        let uri = format!("data:application/octet-stream;base64,{}", b64(&bin));
        let m = parse(doc_with(&uri, bin.len()).as_bytes(), None, "t.glb").unwrap();
        check_quad(&m);
    }

    fn doc_with(buffer_uri: &str, len: usize) -> String {
        doc(Some(buffer_uri), None, len).to_string()
    }

    #[test]
    fn refuses_uris_outside_the_folder() {
        let root = tempfile::tempdir().unwrap();
        let dir = root.path().join("model");
        std::fs::create_dir(&dir).unwrap();
        let bin = bin();
        std::fs::write(root.path().join("secret.bin"), &bin).unwrap();
        let abs = root.path().join("secret.bin").display().to_string();
        for uri in [
            "../secret.bin",
            "sub/../../secret.bin",
            &abs,
            "file:///etc/passwd",
            "%2e%2e/secret.bin",
        ] {
            let msg = err(doc_with(uri, bin.len()).as_bytes(), Some(&dir));
            assert!(msg.contains("buffer 0: URI"), "{msg}");
            assert!(msg.contains("outside") || msg.contains("absolute"), "{msg}");
        }
        // A symlink inside the folder that leads outside it.
        #[cfg(unix)]
        {
            std::os::unix::fs::symlink(root.path().join("secret.bin"), dir.join("link.bin"))
                .unwrap();
            let msg = err(doc_with("link.bin", bin.len()).as_bytes(), Some(&dir));
            assert!(msg.contains("outside"), "{msg}");
        }
        // Parsed from memory, nothing external is read.
        std::fs::write(dir.join("ok.bin"), &bin).unwrap();
        assert!(
            parse(
                doc_with("ok.bin", bin.len()).as_bytes(),
                Some(&dir),
                "t.glb"
            )
            .is_ok()
        );
        err(doc_with("ok.bin", bin.len()).as_bytes(), None);
    }

    #[test]
    fn refuses_hostile_files() {
        let good = quad_glb();
        for cut in (0..good.len()).step_by(5) {
            err(&good[..cut], None);
        }
        err(b"glTF\x02\x00\x00\x00garbage", None);
        err(b"{\"asset\": 12}", None);
        err(b"\xff\xfe\x00", None);
        // A buffer shorter than its byteLength, in the GLB and in a file; a lying
        // size must not be allocated.
        let bin = bin();
        for len in [bin.len() + 4096, 1 << 40] {
            let msg = err(&glb(&doc(None, None, len), &bin), None);
            assert!(
                msg.contains("byteLength") || msg.contains("buffer"),
                "{msg}"
            );
        }
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("short.bin"), &bin[..40]).unwrap();
        let msg = err(
            doc_with("short.bin", bin.len()).as_bytes(),
            Some(dir.path()),
        );
        assert!(msg.contains("fewer than its byteLength"), "{msg}");
        // Non-finite positions.
        for bad in [f32::NAN, f32::INFINITY] {
            let mut b = bin.clone();
            b[16..20].copy_from_slice(&bad.to_le_bytes());
            let msg = err(&glb(&doc(None, None, b.len()), &b), None);
            assert!(msg.contains("vertex 1 is not finite"), "{msg}");
        }
        // An index past the vertices.
        let mut b = bin.clone();
        b[84..86].copy_from_slice(&9u16.to_le_bytes());
        let msg = err(&glb(&doc(None, None, b.len()), &b), None);
        assert!(msg.contains("index 2 is 9"), "{msg}");
        // An accessor running past its view.
        let mut d = doc(None, None, bin.len());
        d["accessors"][2]["count"] = serde_json::json!(600);
        err(&glb(&d, &bin), None);
        // A node cycle.
        let mut d = doc(None, None, bin.len());
        d["nodes"][1]["children"] = serde_json::json!([0]);
        err(&glb(&d, &bin), None);
        // A texture that is not an image.
        let mut b = bin.clone();
        b[92..100].copy_from_slice(b"notapng!");
        let msg = err(&glb(&doc(None, None, b.len()), &b), None);
        assert!(msg.contains("image 0"), "{msg}");
    }

    #[test]
    fn corrupted_bytes_never_panic() {
        // Deterministic byte flips of a good GLB: any outcome but a panic.
        let good = quad_glb();
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        for _ in 0..20_000 {
            let mut b = good.clone();
            for _ in 0..1 + (x % 4) {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                let at = (x % b.len() as u64) as usize;
                if b[at].is_ascii_digit() && !x.is_multiple_of(8) {
                    // Mostly keep the JSON valid, to reach the checks behind it.
                    b[at] = b'0' + ((x >> 32) % 10) as u8;
                } else if x.is_multiple_of(3) {
                    b[at] = (x >> 32) as u8;
                }
            }
            if let Err(e) = parse(&b, None, "t.glb") {
                let msg = e.to_string();
                assert!(e.is_input() && msg.starts_with("t.glb: "), "{msg}");
                assert!(!msg.contains("reader failed"), "the reader panicked: {msg}");
            }
        }
    }

    #[test]
    fn strips_fans_and_skipped_modes() {
        let bin = bin();
        for (mode, n, warned) in [(5, 2, false), (6, 2, false), (1, 0, true)] {
            let mut d = doc(None, None, bin.len());
            d["meshes"][0]["primitives"][0]["mode"] = serde_json::json!(mode);
            d["meshes"][0]["primitives"][0]["indices"] = serde_json::Value::Null;
            let m = parse(&glb(&d, &bin), None, "t.glb").unwrap();
            assert_eq!(m.triangles.len(), n, "mode {mode}");
            assert_eq!(!m.warnings.is_empty(), warned);
            if mode == 6 {
                // The fan around vertex 0 is the quad, facing +z.
                assert_eq!(m.triangles[1].vertices[2], DVec3::new(10.0, 2.0, 0.0));
            }
        }
        // A mirroring transform keeps the front side where the file had it.
        let mut d = doc(None, None, bin.len());
        d["nodes"][1]["scale"] = serde_json::json!([-2, 2, 2]);
        let m = parse(&glb(&d, &bin), None, "t.glb").unwrap();
        let t = m.triangles[0].vertices;
        assert!((t[1] - t[0]).cross(t[2] - t[0]).z > 0.0);
        // No material: the scene has to give one.
        let mut d = doc(None, None, bin.len());
        d["meshes"][0]["primitives"][0]["material"] = serde_json::Value::Null;
        let m = parse(&glb(&d, &bin), None, "t.glb").unwrap();
        assert!(m.triangles.iter().all(|t| t.material.is_none()) && m.no_material.is_some());
    }
}
