//! `vox` and `volume` objects: voxel inputs read into solids.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;
use toml::Spanned;

use super::schema::RawObject;
use super::source::Src;
use crate::base::check::check_point;
use crate::base::colour::srgb_to_linear;
use crate::base::error::{Error, Result};
use crate::base::limits::{MAX_COORDINATE, MIN_VOXEL_SIZE};
use crate::scene::input::volume::{Dtype, Volume, parse_npy, parse_raw};
use crate::scene::input::vox::{VoxFile, VoxVolume};
use crate::scene::model::Scene;
use crate::scene::solid::Solid;

impl Src<'_> {
    /// Loads a `vox` or `volume` object into a [`Solid`] (see `docs/scene-format.md`).
    pub(super) fn solid(
        &self,
        i: usize,
        o: &RawObject,
        material: Option<u32>,
        by_name: &HashMap<String, u32>,
        scene: &mut Scene,
    ) -> Result<()> {
        let field = |f: &str| format!("objects[{i}].{f}");
        let path_field = o
            .path
            .as_ref()
            .ok_or_else(|| self.err(o.kind.span(), &field("path"), "missing (required)"))?;
        let (voxel_size, translate) = self.placement(i, o)?;
        let here = |msg: String| self.err(path_field.span(), &field("path"), msg);
        let folder = self.file.parent().unwrap_or(Path::new(""));
        let path = folder.join(path_field.get_ref());
        let shown = path.display().to_string();
        let bytes = std::fs::read(&path).map_err(|e| here(format!("{shown}: cannot read: {e}")))?;
        let solid = if o.kind.get_ref() == "vox" {
            let file = VoxFile::read(&bytes, &shown).map_err(|e| here(e.to_string()))?;
            let frame = self.frame(i, o, &file)?;
            let vox = file.volume(frame).map_err(|e| here(e.to_string()))?;
            vox_solid(vox, &shown, material, scene, (voxel_size, translate))
        } else {
            let volume = self.volume(i, o, &bytes, &shown)?;
            let (to_material, default) = self.label_materials(i, o, by_name)?;
            let solid =
                Solid::from_labels(translate, voxel_size, volume.dims, &volume.labels, |l| {
                    to_material.get(&l).copied().or(default)
                });
            if solid.labels.iter().all(|&l| l == 0) {
                return Err(here(format!(
                    "{shown}: no voxel has a label listed in objects[{i}].labels"
                )));
            }
            solid
        };
        let (lo, hi) = solid.bounds();
        for p in [lo, hi] {
            check_point(p).map_err(|e| here(format!("{shown}: placed corner {e}")))?;
        }
        scene.solids.push(solid);
        scene
            .solid_names
            .push(format!("{}: objects[{i}] ({shown})", self.file.display()));
        Ok(())
    }

    /// The object's `voxel_size` (1 by default) and `translate` (none by default).
    fn placement(&self, i: usize, o: &RawObject) -> Result<(f64, DVec3)> {
        let field = |f: &str| format!("objects[{i}].{f}");
        let voxel_size = match &o.voxel_size {
            Some(v) => {
                let x = match v.get_ref() {
                    toml::Value::Float(x) => *x,
                    toml::Value::Integer(n) => *n as f64,
                    _ => {
                        return Err(self.err(
                            v.span(),
                            &field("voxel_size"),
                            "must be one number (voxels are cubes)",
                        ));
                    }
                };
                if !(x.is_finite() && x > 0.0 && x <= MAX_COORDINATE) {
                    return Err(self.err(
                        v.span(),
                        &field("voxel_size"),
                        format!(
                            "must be a finite number > 0 and at most {MAX_COORDINATE:e}, got {x:e}"
                        ),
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
        // A voxel the coordinates cannot resolve gives a solid with no usable extent
        // (and, downstream, a camera that cannot look at it).
        let least = MIN_VOXEL_SIZE * translate.abs().max_element().max(1.0);
        if voxel_size < least {
            let span = o.voxel_size.as_ref().map_or(o.kind.span(), Spanned::span);
            return Err(self.err(
                span,
                &field("voxel_size"),
                format!(
                    "too small: {voxel_size:e}, the placed solid would have no usable extent \
                     (at least {least:e}: {MIN_VOXEL_SIZE:e} times the largest of 1 and |translate|)"
                ),
            ));
        }
        Ok((voxel_size, translate))
    }

    /// A `vox` object's `frame` (0 by default), checked against the file's frames.
    fn frame(&self, i: usize, o: &RawObject, file: &VoxFile) -> Result<u32> {
        let Some(f) = &o.frame else {
            return Ok(0);
        };
        let frames = file.frames();
        let n = *f.get_ref();
        match u32::try_from(n) {
            Ok(n) if n < frames => Ok(n),
            _ => {
                let path = o.path.as_ref().map_or("", |p| p.get_ref().as_str());
                Err(self.err(
                    f.span(),
                    &format!("objects[{i}].frame"),
                    format!(
                        "{path} has {frames} animation frame{} (0 to {}), not frame {n}",
                        if frames == 1 { "" } else { "s" },
                        frames - 1
                    ),
                ))
            }
        }
    }

    /// A `volume` object's label grid: an `.npy` file, or a raw one of the object's `dims`
    /// and `dtype`.
    fn volume(&self, i: usize, o: &RawObject, bytes: &[u8], shown: &str) -> Result<Volume> {
        let field = |f: &str| format!("objects[{i}].{f}");
        let parsed = match (&o.dims, &o.dtype) {
            (None, None) => parse_npy(bytes, shown),
            (Some(d), Some(t)) => {
                let dims = d.get_ref().map(|x| x.max(0) as u64);
                if d.get_ref().iter().any(|&x| x <= 0) {
                    return Err(self.err(d.span(), &field("dims"), "each must be at least 1"));
                }
                let dtype = Dtype::from_name(t.get_ref()).ok_or_else(|| {
                    self.err(
                        t.span(),
                        &field("dtype"),
                        format!(
                            "unknown dtype {:?} (expected u8, u16le or u16be)",
                            t.get_ref()
                        ),
                    )
                })?;
                parse_raw(bytes, dims, dtype, shown)
            }
            _ => {
                return Err(self.err(
                    o.kind.span(),
                    &field("dims"),
                    "a raw volume needs both `dims` and `dtype` (an .npy file neither)",
                ));
            }
        };
        parsed.map_err(|e| {
            let span = o.path.as_ref().map_or(o.kind.span(), Spanned::span);
            self.err(span, &field("path"), e.to_string())
        })
    }

    /// A `volume` object's `labels` table: the material of each listed label, and of
    /// every other label with `default`.
    fn label_materials(
        &self,
        i: usize,
        o: &RawObject,
        by_name: &HashMap<String, u32>,
    ) -> Result<(HashMap<u16, u32>, Option<u32>)> {
        let field = |f: &str| format!("objects[{i}].{f}");
        let table = o.labels.as_ref().ok_or_else(|| {
            self.err(
                o.kind.span(),
                &field("labels"),
                "missing: map labels to materials, e.g. labels = { 1 = \"bone\" }",
            )
        })?;
        let mut to_material: HashMap<u16, u32> = HashMap::new();
        let mut default = None;
        let mut seen: HashMap<u16, String> = HashMap::new();
        let mut keys: Vec<_> = table.get_ref().iter().collect();
        keys.sort_by(|a, b| a.0.cmp(b.0));
        for (key, name) in keys {
            let bad = |msg: String| -> Error {
                self.err(name.span(), &field(&format!("labels.{key}")), msg)
            };
            let m = *by_name
                .get(name.get_ref())
                .ok_or_else(|| bad(format!("unknown material {:?}", name.get_ref())))?;
            if key == "default" {
                default = Some(m);
                continue;
            }
            match key.parse::<u16>() {
                Ok(l) if l > 0 => {
                    if let Some(other) = seen.insert(l, key.clone()) {
                        return Err(bad(format!(
                            "label {l} is listed twice (keys {other:?} and {key:?})"
                        )));
                    }
                    to_material.insert(l, m);
                }
                _ => {
                    return Err(bad(
                        "keys must be labels 1 to 65535 or `default` (label 0 is empty)".into(),
                    ));
                }
            }
        }
        Ok((to_material, default))
    }
}

/// A MagicaVoxel model as a solid placed by `(voxel_size, translate)`: every palette
/// entry it uses becomes a scene material (sRGB colour to linear reflectance, emission
/// from its `MATL`), unless `material` overrides them all.
fn vox_solid(
    vox: VoxVolume,
    shown: &str,
    material: Option<u32>,
    scene: &mut Scene,
    (voxel_size, translate): (f64, DVec3),
) -> Solid {
    let mut materials = vec![u32::MAX; vox.colours.len()];
    let mut used = vec![false; vox.colours.len()];
    for &l in &vox.labels {
        used[l as usize] = true;
    }
    for l in 1..materials.len() {
        if !used[l] {
            continue;
        }
        materials[l] = match material {
            Some(m) => m,
            None => {
                let rgb = [0, 1, 2].map(|c| srgb_to_linear(vox.colours[l][c]));
                let e = vox.emission[l];
                scene.add_material(
                    &format!("{shown}#{l}"),
                    rgb.map(|c| c.min(0.99)),
                    rgb.map(|c| std::f32::consts::PI * c * e),
                )
            }
        };
    }
    let min = DVec3::new(vox.min[0] as f64, vox.min[1] as f64, vox.min[2] as f64);
    Solid {
        origin: translate + min * voxel_size,
        voxel_size,
        dims: vox.dims,
        labels: vox.labels,
        materials,
    }
}
