//! Lightmaps: the solution baked into textures on a mesh's own texture coordinates, for
//! game engines, one per part of each mesh file (an OBJ material, a glTF material).
//!
//! A part whose file gives it texture coordinates in `[0, 1]` that do not overlap is
//! laid out on them (glTF `TEXCOORD_1`, the set engines keep for lightmaps, else
//! `TEXCOORD_0`; OBJ `vt`); any other part gets a generated atlas ([`atlas`]). Each texel
//! on an island is read where it lies on its triangle the way the smooth render reads the
//! solution there ([`crate::output::surface_values`]): the voxels of the same surface
//! interpolated, and the small emitters' direct light recomputed at the texel's point by
//! shadow rays when the solve gathered it that way. Texels that only touch a triangle are
//! read at its nearest point ([`raster`]), and the islands are then dilated
//! [`DILATION`] texels ([`dilate`]) so that bilinear filtering shows no dark seams.
//!
//! Laying out and reading are apart ([`LightmapLayout`], [`LightmapLayout::fill`]), so
//! that any per-point values can be baked on the same layout, not only a solution's.

mod atlas;
mod dilate;
mod files;
mod gltf;
mod map;
mod raster;

use glam::DVec3;
use rayon::prelude::*;

use crate::base::error::{Error, Result};
use crate::base::limits::{MAX_LIGHTMAP_SIZE, MIN_LIGHTMAP_SIZE};
use crate::output::lookup::SurfaceHit;
use crate::output::surface_values::SurfaceValues;
use crate::output::triangle_look::PIXEL_RAYS;
use crate::scene::{MeshPart, Scene};
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

pub use dilate::Texel;
pub use files::{GLB_NAME, write_lightmaps};
pub use map::{Lightmap, LightmapQuantity};

/// The shape of the lightmaps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct LightmapOptions {
    /// Texels a side: a part on its file's coordinates gets `size` x `size`; a generated
    /// atlas at most that, cropped to what its charts use.
    pub size: u32,
    /// What the texels hold.
    pub quantity: LightmapQuantity,
}

impl Default for LightmapOptions {
    fn default() -> Self {
        LightmapOptions {
            size: DEFAULT_LIGHTMAP_SIZE,
            quantity: LightmapQuantity::Radiosity,
        }
    }
}

/// Texels a side unless asked for.
pub const DEFAULT_LIGHTMAP_SIZE: u32 = 512;
/// The smallest and largest lightmap sides accepted (from [`crate::base::limits`]).
pub const LIGHTMAP_SIZES: std::ops::RangeInclusive<u32> = MIN_LIGHTMAP_SIZE..=MAX_LIGHTMAP_SIZE;
/// Texels the islands are grown by; generated atlases keep their charts this far apart
/// from each other's grown edges.
pub const DILATION: u8 = 3;

/// Share of a part's island texels that may be claimed by two of its triangles before
/// its file's coordinates are taken for overlapping (a texture atlas mirrored or reused)
/// and an atlas is generated instead.
const MAX_OVERLAP: f64 = 0.01;

/// One part's lightmap laid out, before any light is read.
pub struct LightmapLayout {
    name: String,
    stem: String,
    triangles: Vec<u32>,
    uvs: Vec<[[f32; 2]; 3]>,
    generated: bool,
    coverage: raster::Coverage,
}

/// Lay out a lightmap for every mesh part of `scene`; the second value lists the parts
/// whose file coordinates could not be used, and why (an atlas was generated for each).
pub fn lay_out(
    scene: &Scene,
    options: &LightmapOptions,
) -> Result<(Vec<LightmapLayout>, Vec<String>)> {
    if !LIGHTMAP_SIZES.contains(&options.size) {
        return Err(Error::input(format!(
            "--lightmap-size: must be between {} and {}, got {}",
            LIGHTMAP_SIZES.start(),
            LIGHTMAP_SIZES.end(),
            options.size
        )));
    }
    if scene.mesh_parts.is_empty() {
        return Err(Error::input(format!(
            "--lightmap: {} has no mesh objects to bake lightmaps on (quads, boxes and \
             voxel solids have no texture coordinates; use --baked-mesh for vertex colours)",
            scene.name
        )));
    }
    let mut notes = Vec::new();
    let mut stems: Vec<String> = Vec::new();
    let mut layouts = Vec::with_capacity(scene.mesh_parts.len());
    for part in &scene.mesh_parts {
        let generate = || atlas::generated_layout(scene, part, options.size, DILATION.into());
        let mut layout = match atlas::file_layout(part, options.size) {
            Ok(layout) => layout,
            Err(why) => {
                if part.uvs.is_some() {
                    notes.push(format!(
                        "{}: {why}; a lightmap atlas was generated",
                        part.name
                    ));
                }
                generate()?
            }
        };
        let mut coverage = raster::rasterise(&layout.uvs, layout.width, layout.height);
        let covered = coverage.covered();
        if !layout.generated && coverage.overlapped as f64 > MAX_OVERLAP * covered as f64 {
            notes.push(format!(
                "{}: its texture coordinates overlap ({} of {covered} texels are on two \
                 triangles); a lightmap atlas was generated",
                part.name, coverage.overlapped
            ));
            layout = generate()?;
            coverage = raster::rasterise(&layout.uvs, layout.width, layout.height);
        }
        layouts.push(LightmapLayout {
            name: part.name.clone(),
            stem: unique_stem(part, &mut stems),
            triangles: part.triangles.clone(),
            uvs: layout.uvs,
            generated: layout.generated,
            coverage,
        });
    }
    Ok((layouts, notes))
}

/// Lightmaps of `solution` (of `scene`, voxelised as `voxels`) holding `quantity`, on
/// `layouts`.
pub fn bake_lightmaps(
    scene: &Scene,
    voxels: &VoxelScene,
    solution: &Solution,
    layouts: &[LightmapLayout],
    quantity: LightmapQuantity,
) -> Vec<Lightmap> {
    let values = SurfaceValues::new(scene, voxels, solution);
    let traced = values.bvh().traced_indices(scene.triangles.len());
    // As many shadow rays as a pixel of the smooth look spends.
    let rays = (PIXEL_RAYS.saturating_mul(solution.shadow_rays))
        .clamp(1, crate::base::limits::MAX_SHADOW_RAYS);
    let mut offset = 0;
    layouts
        .iter()
        .map(|layout| {
            let read = |triangle: u32, point: DVec3, key: usize| -> Option<[f32; 3]> {
                let b = traced.get(triangle as usize).copied().flatten()? as usize;
                let hit = SurfaceHit {
                    triangle: b,
                    t: 0.0,
                    point,
                    facing: values.bvh().triangles[b].normal,
                };
                let (radiosity, irradiance) = values.at(&hit, (offset + key, rays))?;
                Some(match quantity {
                    LightmapQuantity::Radiosity => radiosity,
                    LightmapQuantity::Irradiance => irradiance,
                })
            };
            let lightmap = layout.fill(scene, &read);
            offset += lightmap.texels.len();
            lightmap
        })
        .collect()
}

impl LightmapLayout {
    /// Texels across and down.
    pub fn size(&self) -> (u32, u32) {
        (self.coverage.width, self.coverage.height)
    }

    /// The lightmap of the values `read(triangle, point, key)` gives at each island
    /// texel's point of the scene's triangle `triangle` (`key`: the texel's index, to
    /// seed any sampling), `None` where it has none; then dilated.
    pub fn fill(
        &self,
        scene: &Scene,
        read: &(dyn Fn(u32, DVec3, usize) -> Option<[f32; 3]> + Sync),
    ) -> Lightmap {
        let values: Vec<Option<[f32; 3]>> = (self.coverage.texels.par_iter().enumerate())
            .map(|(k, texel)| {
                let texel = texel.as_ref()?;
                let triangle = *self.triangles.get(texel.triangle as usize)?;
                let corners = scene.triangles.get(triangle as usize)?.vertices;
                let w = texel.weights;
                let point = corners[0] * w[0] + corners[1] * w[1] + corners[2] * w[2];
                read(triangle, point, k)
            })
            .collect();
        let unmatched = (self.coverage.texels.iter().zip(&values))
            .filter(|(t, v)| t.is_some() && v.is_none())
            .count();
        let mut kinds: Vec<Texel> = values
            .iter()
            .map(|v| {
                if v.is_some() {
                    Texel::Island
                } else {
                    Texel::Empty
                }
            })
            .collect();
        let mut texels: Vec<[f32; 3]> = values.iter().map(|v| v.unwrap_or([0.0; 3])).collect();
        let (width, height) = self.size();
        dilate::dilate(&mut texels, &mut kinds, width as usize, DILATION);
        Lightmap {
            name: self.name.clone(),
            stem: self.stem.clone(),
            width,
            height,
            texels,
            kinds,
            triangles: self.triangles.clone(),
            uvs: self.uvs.clone(),
            generated: self.generated,
            unmatched,
        }
    }
}

/// A file stem for `part`'s lightmap, `<file stem>-<part>` with anything but letters,
/// digits, `-`, `_` and `.` replaced by `_`, made unique among `taken` (which it joins).
fn unique_stem(part: &MeshPart, taken: &mut Vec<String>) -> String {
    let (file, rest) = part.name.split_once('#').unwrap_or((&part.name, ""));
    let file = std::path::Path::new(file)
        .file_stem()
        .map_or_else(|| file.to_string(), |s| s.to_string_lossy().into_owned());
    let clean = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || "-_.".contains(c) {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    let base = match rest {
        "" => clean(&file),
        rest => format!("{}-{}", clean(&file), clean(rest)),
    };
    let mut stem = base.clone();
    let mut n = 1;
    // Case apart: file systems that ignore case would take two for one.
    while taken.iter().any(|t| t.eq_ignore_ascii_case(&stem)) {
        n += 1;
        stem = format!("{base}-{n}");
    }
    taken.push(stem.clone());
    stem
}
