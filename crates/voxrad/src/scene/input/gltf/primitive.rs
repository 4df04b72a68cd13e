//! One primitive of a mesh: its triangles in world coordinates, each with the made-up
//! material of its base colour and emission (averaged over its texture footprint).

use glam::{DMat4, DVec3};
use gltf::mesh::Mode;

use super::accessors::Kind;
use super::{MAX_TRIANGLES, Reader};
use crate::base::colour::to_8bit;
use crate::base::error::Result;
use crate::scene::Material;
use crate::scene::input::MeshTriangle;

/// A texture a primitive is coloured by: its key among the decoded textures, the glTF
/// texture (for its sampler), and the primitive's texture coordinates for it.
type Textured<'t> = Option<(usize, gltf::Texture<'t>, Vec<[f32; 2]>)>;

/// What a primitive's material gives each of its triangles.
struct Surface<'t> {
    /// The glTF material's index; `None` for a primitive without one.
    index: Option<usize>,
    factor: [f32; 4],
    /// Emitted radiance, `emissiveFactor` times the emissive strength.
    radiance: [f64; 3],
    base: Textured<'t>,
    emissive: Textured<'t>,
    name: String,
    two_sided: bool,
}

impl Reader<'_> {
    /// Reads primitive `p` of `mesh`, placed by the node transform `world`.
    pub(super) fn primitive(
        &mut self,
        mesh: &gltf::Mesh,
        p: &gltf::Primitive,
        world: &DMat4,
    ) -> Result<()> {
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
        let (points, corners) = self.geometry(p, &what, world)?;
        let surface = self.surface(p, &what, points.len())?;
        let lightmap_uvs = self.lightmap_uvs(p, &what, points.len());
        let part = self.part(&surface);
        let flip = world.determinant() < 0.0;
        for c in corners {
            let mut v = c.map(|i| points[i as usize]);
            let mut uv = lightmap_uvs.as_ref().map(|uv| c.map(|i| uv[i as usize]));
            if flip {
                v.swap(1, 2);
                if let Some(uv) = &mut uv {
                    uv.swap(1, 2);
                }
            }
            let material = match surface.index.is_some() {
                true => Some(self.material(&surface, c, &what)?),
                false => None,
            };
            self.out.triangles.push(MeshTriangle {
                vertices: v,
                material,
                two_sided: surface.two_sided,
                part,
                uv,
            });
        }
        if surface.index.is_none() && self.out.no_material.is_none() {
            self.out.no_material = Some(format!("{what} has no material"));
        }
        Ok(())
    }

    /// The part a primitive's triangles belong to: one per glTF material (and one for
    /// primitives without a material), named after it.
    fn part(&mut self, surface: &Surface) -> u32 {
        let k = match self.parts.iter().position(|&m| m == surface.index) {
            Some(k) => k,
            None => {
                self.parts.push(surface.index);
                let name = match surface.index {
                    Some(_) => surface.name.clone(),
                    None => "no material".to_string(),
                };
                self.out.parts.push(name);
                self.parts.len() - 1
            }
        };
        u32::try_from(k).unwrap_or(u32::MAX)
    }

    /// The texture coordinates a lightmap is laid out on, one per vertex: `TEXCOORD_1`,
    /// the set engines keep for lightmaps, else `TEXCOORD_0`; `None` without either. A
    /// set that cannot be read, or holds a non-finite number, is left out with a warning
    /// (the part then gets a generated atlas): a scene that loaded before still loads.
    fn lightmap_uvs(
        &mut self,
        p: &gltf::Primitive,
        what: &str,
        vertices: usize,
    ) -> Option<Vec<[f32; 2]>> {
        let set = [1, 0]
            .into_iter()
            .find(|&s| p.get(&gltf::Semantic::TexCoords(s)).is_some())?;
        let accessor = p.get(&gltf::Semantic::TexCoords(set))?;
        let read = match self.check_accessor(&accessor, what, Kind::TexCoords) {
            Ok(()) => {
                let buffers = &self.buffers;
                let reader = p.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
                reader
                    .read_tex_coords(set)
                    .map(|uv| uv.into_f32().collect::<Vec<[f32; 2]>>())
            }
            Err(_) => None,
        };
        match read {
            Some(uv) if uv.len() >= vertices && uv.iter().flatten().all(|x| x.is_finite()) => {
                Some(uv)
            }
            _ => {
                self.warn(format!(
                    "{what}: TEXCOORD_{set} cannot be read as one finite coordinate per \
                     vertex; not used for lightmaps"
                ));
                None
            }
        }
    }

    /// The primitive's vertices in world coordinates, and its triangles' corners (indices
    /// into them), strips and fans unrolled.
    fn geometry(
        &self,
        p: &gltf::Primitive,
        what: &str,
        world: &DMat4,
    ) -> Result<(Vec<DVec3>, Vec<[u32; 3]>)> {
        let positions_acc = p
            .get(&gltf::Semantic::Positions)
            .ok_or_else(|| self.err(format!("{what}: no POSITION attribute")))?;
        self.check_accessor(&positions_acc, what, Kind::Positions)?;
        if let Some(a) = p.indices() {
            self.check_accessor(&a, what, Kind::Indices)?;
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
        let mut points = Vec::with_capacity(n);
        for (k, q) in positions.iter().enumerate() {
            let local = DVec3::from_array(q.map(f64::from));
            if !local.is_finite() {
                return Err(self.err(format!("{what}: vertex {k} is not finite: {local}")));
            }
            let p = world.transform_point3(local);
            super::super::check_vertex(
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
        let corners: Vec<[u32; 3]> = match p.mode() {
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
        Ok((points, corners))
    }

    /// The primitive's material: its constants, and its base-colour and emissive
    /// textures decoded with the primitive's coordinates for them (`vertices` of them).
    fn surface<'t>(
        &mut self,
        p: &gltf::Primitive<'t>,
        what: &str,
        vertices: usize,
    ) -> Result<Surface<'t>> {
        let material = p.material();
        let base_tex = material.pbr_metallic_roughness().base_color_texture();
        let emissive_tex = material.emissive_texture();
        for info in [&base_tex, &emissive_tex].into_iter().flatten() {
            if let Some(a) = p.get(&gltf::Semantic::TexCoords(info.tex_coord())) {
                self.check_accessor(&a, what, Kind::TexCoords)?;
            }
        }
        let (base_uv, emissive_uv) = {
            let buffers = &self.buffers;
            let reader = p.reader(|b| buffers.get(b.index()).map(Vec::as_slice));
            let uv = |info: &Option<gltf::texture::Info>| -> Option<Vec<[f32; 2]>> {
                let set = info.as_ref()?.tex_coord();
                Some(reader.read_tex_coords(set)?.into_f32().collect())
            };
            (uv(&base_tex), uv(&emissive_tex))
        };
        let strength = material.emissive_strength().unwrap_or(1.0);
        let radiance = material
            .emissive_factor()
            .map(|x| f64::from(x) * f64::from(strength));
        if radiance.iter().any(|x| !x.is_finite() || *x < 0.0) || !strength.is_finite() {
            return Err(self.err(format!("{what}: emission is not a finite number >= 0")));
        }
        let base = match (base_tex, base_uv) {
            (Some(info), Some(uv)) => {
                Some((self.texture(info.texture(), what)?, info.texture(), uv))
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
        let emissive = match (emissive_tex, emissive_uv) {
            (Some(info), Some(uv)) if radiance.iter().any(|&x| x > 0.0) => {
                Some((self.texture(info.texture(), what)?, info.texture(), uv))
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
            if uv.len() < vertices {
                return Err(self.err(format!("{what}: fewer texture coordinates than vertices")));
            }
        }
        let name = match (material.index(), material.name()) {
            (_, Some(s)) if !s.is_empty() => s.to_string(),
            (Some(k), _) => format!("material{k}"),
            (None, _) => String::new(),
        };
        Ok(Surface {
            index: material.index(),
            factor: material.pbr_metallic_roughness().base_color_factor(),
            radiance,
            base,
            emissive,
            name,
            two_sided: material.double_sided(),
        })
    }

    /// The made-up material of the triangle of corners `c` on `surface`: reflectance and
    /// emission averaged over its texture footprints, rounded to 8 bits a channel, one
    /// material per distinct result.
    fn material(&mut self, surface: &Surface, c: [u32; 3], what: &str) -> Result<u32> {
        let avg = |tex: &Textured| -> [f32; 3] {
            match tex {
                Some((t, texture, uv)) => {
                    let s = texture.sampler();
                    let uvs = c.map(|i| uv[i as usize]);
                    self.average(&self.textures[t], uvs, s.wrap_s(), s.wrap_t())
                }
                None => [1.0; 3],
            }
        };
        let b = avg(&surface.base);
        let refl = to_8bit(std::array::from_fn(|k| surface.factor[k] * b[k]));
        let e = to_8bit(avg(&surface.emissive));
        let emission: [f32; 3] = std::array::from_fn(|k| {
            (std::f64::consts::PI * surface.radiance[k] * f64::from(e[k]) / 255.0) as f32
        });
        if emission.iter().any(|x| !x.is_finite()) {
            return Err(self.err(format!("{what}: emission overflows")));
        }
        let key = (
            surface.index,
            refl,
            emission.map(f32::to_bits),
            surface.two_sided,
        );
        let textured = surface.base.is_some() || surface.emissive.is_some();
        let label = super::super::file_label(self.name);
        let mat_name = &surface.name;
        Ok(self.palette.get(key, || Material {
            name: if textured {
                format!(
                    "{label}#{mat_name}#{:02x}{:02x}{:02x}",
                    refl[0], refl[1], refl[2]
                )
            } else {
                format!("{label}#{mat_name}")
            },
            reflectance: super::super::reflectance_of(refl),
            emission,
        }))
    }
}
