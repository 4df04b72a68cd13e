//! The TOML schema, as parsed before validation. Fields that need semantic checks are
//! `Spanned` so that errors can name their line.

use std::collections::HashMap;
use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawScene {
    pub(super) voxels: Option<RawVoxels>,
    pub(super) solver: Option<RawSolver>,
    #[serde(default)]
    pub(super) materials: Vec<Spanned<RawMaterial>>,
    #[serde(default)]
    pub(super) objects: Vec<Spanned<RawObject>>,
    pub(super) camera: Option<Spanned<RawCamera>>,
    pub(super) sky: Option<Spanned<RawSky>>,
    pub(super) sun: Option<Spanned<RawSun>>,
    #[serde(default)]
    pub(super) lights: Vec<Spanned<RawLights>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawLights {
    pub(super) name: Spanned<String>,
    pub(super) materials: Spanned<Vec<Spanned<String>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSky {
    pub(super) radiance: Option<Spanned<[f64; 3]>>,
    pub(super) zenith: Option<Spanned<[f64; 3]>>,
    pub(super) horizon: Option<Spanned<[f64; 3]>>,
    pub(super) up: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSun {
    pub(super) direction: Spanned<[f64; 3]>,
    pub(super) irradiance: Spanned<f64>,
    #[serde(alias = "color")]
    pub(super) colour: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawVoxels {
    pub(super) resolution: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawSolver {
    pub(super) directions: Option<Spanned<i64>>,
    pub(super) bounces: Option<Spanned<i64>>,
    pub(super) conserve: Option<bool>,
    pub(super) later_directions: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMaterial {
    pub(super) name: Spanned<String>,
    pub(super) reflectance: Spanned<[f64; 3]>,
    pub(super) emission: Option<Spanned<[f64; 3]>>,
}

/// One `[[objects]]` entry. A flat struct rather than a tagged enum: serde's
/// internally tagged enums buffer their input, which loses the spans.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawObject {
    #[serde(rename = "type")]
    pub(super) kind: Spanned<String>,
    pub(super) vertices: Option<Spanned<Vec<Spanned<[f64; 3]>>>>,
    pub(super) material: Option<Spanned<String>>,
    pub(super) two_sided: Option<Spanned<bool>>,
    pub(super) min: Option<Spanned<[f64; 3]>>,
    pub(super) max: Option<Spanned<[f64; 3]>>,
    pub(super) path: Option<Spanned<String>>,
    pub(super) scale: Option<Spanned<f64>>,
    pub(super) translate: Option<Spanned<[f64; 3]>>,
    pub(super) voxel_size: Option<Spanned<toml::Value>>,
    pub(super) labels: Option<Spanned<HashMap<String, Spanned<String>>>>,
    pub(super) dims: Option<Spanned<[i64; 3]>>,
    pub(super) dtype: Option<Spanned<String>>,
    pub(super) frame: Option<Spanned<i64>>,
}

impl RawObject {
    /// The optional fields that are present, with their spans.
    pub(super) fn present(&self) -> Vec<(&'static str, Range<usize>)> {
        let mut out = Vec::new();
        let mut add = |name, span: Option<Range<usize>>| {
            if let Some(span) = span {
                out.push((name, span));
            }
        };
        add("vertices", self.vertices.as_ref().map(Spanned::span));
        add("material", self.material.as_ref().map(Spanned::span));
        add("two_sided", self.two_sided.as_ref().map(Spanned::span));
        add("min", self.min.as_ref().map(Spanned::span));
        add("max", self.max.as_ref().map(Spanned::span));
        add("path", self.path.as_ref().map(Spanned::span));
        add("scale", self.scale.as_ref().map(Spanned::span));
        add("translate", self.translate.as_ref().map(Spanned::span));
        add("voxel_size", self.voxel_size.as_ref().map(Spanned::span));
        add("labels", self.labels.as_ref().map(Spanned::span));
        add("dims", self.dims.as_ref().map(Spanned::span));
        add("dtype", self.dtype.as_ref().map(Spanned::span));
        add("frame", self.frame.as_ref().map(Spanned::span));
        out
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawCamera {
    pub(super) position: Option<Spanned<[f64; 3]>>,
    pub(super) look_at: Option<Spanned<[f64; 3]>>,
    pub(super) up: Option<Spanned<[f64; 3]>>,
    pub(super) fov: Option<Spanned<f64>>,
    pub(super) width: Option<Spanned<i64>>,
    pub(super) height: Option<Spanned<i64>>,
}
