//! The scene: materials, surfaces, camera and settings, parsed from TOML and compiled
//! to a flat list of triangles (the only geometry the voxeliser sees).
//!
//! See `docs/scene-format.md` for the file format. Built-in scenes (`cornell`, `furnace`,
//! `plates`) are addressable by name wherever a path is accepted.

use std::collections::HashMap;
use std::fmt::Display;
use std::io;
use std::ops::Range;
use std::path::Path;

use glam::DVec3;
use serde::Deserialize;
use toml::Spanned;

pub mod input;
pub mod solid;

use crate::base::check::{check_point, to_rgb};
use crate::base::limits::{
    MAX_BOUNCES, MAX_COORDINATE, MAX_DIRECTIONS, MAX_IMAGE_SIDE, MAX_RESOLUTION, MIN_VOXEL_SIZE,
};
pub use crate::geom::triangle::Triangle;
use crate::geom::triangle::is_degenerate;
use crate::scene::solid::Solid;
use crate::{Error, Result};

/// A diffuse material. `emission` is emitted radiosity (exitance, W/m^2), i.e. pi x radiance.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub name: String,
    /// Linear RGB diffuse reflectance, each channel in [0, 1).
    pub reflectance: [f32; 3],
    /// Emitted radiosity (exitance), linear RGB.
    pub emission: [f32; 3],
}

/// A pinhole camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub position: DVec3,
    pub look_at: DVec3,
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub fov_deg: f64,
    pub width: u32,
    pub height: u32,
}

/// Discretisation and solver settings (`[voxels]` and `[solver]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Voxels along the longest side of the scene bounds.
    pub resolution: u32,
    /// At least this many directions of the discrete sphere.
    pub directions: u32,
    /// Jacobi iterations; B(0) = E.
    pub bounces: u32,
    /// Conserve energy exactly (`[solver] conserve`, `--conserve`).
    pub conserve: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            resolution: 128,
            directions: 4000,
            bounces: 8,
            conserve: false,
        }
    }
}

/// A parsed, validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The name it was loaded by (built-in name or file path), for messages.
    pub name: String,
    pub materials: Vec<Material>,
    pub triangles: Vec<Triangle>,
    /// Voxel inputs (MagicaVoxel models, labelled volumes): solids whose surface is
    /// extracted on the voxel grid rather than voxelised from triangles.
    pub solids: Vec<Solid>,
    /// Where each solid came from, for messages (`scene.toml: objects[2]`), index for
    /// index with `solids`; solids added without one are named `solids[i]`.
    pub solid_names: Vec<String>,
    /// Light arriving from outside the scene along every direction that leaves it.
    pub sky: Option<Sky>,
    /// A directional light with exact hard shadows.
    pub sun: Option<Sun>,
    /// Things the loader fell back on (a missing MTL, say), for the front end to show.
    pub warnings: Vec<String>,
    pub camera: Camera,
    pub settings: Settings,
}

/// Radiance of the sky, linear RGB, W/(m^2 sr): `horizon` on the horizon and below it,
/// blending linearly in the sine of the elevation to `zenith` straight up (`up`). A
/// uniform sky has `zenith == horizon`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sky {
    pub zenith: [f32; 3],
    pub horizon: [f32; 3],
    /// Unit vector towards the zenith.
    pub up: DVec3,
}

impl Sky {
    /// Radiance arriving along `towards_sky` (unit, from the scene out to the sky).
    pub fn radiance(&self, towards_sky: DVec3) -> [f32; 3] {
        let t = towards_sky.dot(self.up).max(0.0) as f32;
        [0, 1, 2].map(|c| self.horizon[c] + (self.zenith[c] - self.horizon[c]) * t)
    }
}

/// A directional light: `irradiance` (W/m^2, linear RGB, colour included) on a surface
/// facing it, arriving from unit direction `direction` (from the scene towards the sun).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sun {
    pub direction: DVec3,
    pub irradiance: [f32; 3],
}

impl Settings {
    /// Checks every value against its range, e.g. after command-line overrides.
    /// The message names the setting (`resolution`, `directions`, `bounces`).
    pub fn check(&self) -> Result<()> {
        let checks = [
            ("resolution", self.resolution, 1, MAX_RESOLUTION),
            ("directions", self.directions, 1, MAX_DIRECTIONS),
            ("bounces", self.bounces, 0, MAX_BOUNCES),
        ];
        for (name, value, lo, hi) in checks {
            if !(lo..=hi).contains(&value) {
                return Err(Error::input(format!(
                    "{name}: must be between {lo} and {hi}, got {value}"
                )));
            }
        }
        Ok(())
    }
}

impl Camera {
    /// The default camera: 40 degrees vertical field of view, 512 x 512, on the -z
    /// side of the box `min..max`, looking at its centre along +z, far enough back
    /// for the box's x-y extent to fit the view.
    pub fn looking_at_box(min: DVec3, max: DVec3) -> Camera {
        Camera::framing(min, max, 40.0)
    }

    fn framing(min: DVec3, max: DVec3, fov_deg: f64) -> Camera {
        let centre = (min + max) * 0.5;
        let half = (max - min) * 0.5;
        let dist = half.x.max(half.y) / (fov_deg.to_radians() * 0.5).tan() * 1.1;
        // A flat or empty box still gets a usable camera.
        let dist = if dist.is_finite() && dist > 0.0 {
            dist
        } else {
            1.0
        };
        Camera {
            position: DVec3::new(centre.x, centre.y, min.z - dist),
            look_at: centre,
            up: DVec3::Y,
            fov_deg,
            width: 512,
            height: 512,
        }
    }
}

/// Built-in scenes: name, description, TOML text.
const BUILTINS: [(&str, &str, &str); 3] = [
    (
        "cornell",
        "the Cornell box from Cornell's published measurements (millimetres)",
        include_str!("../../scenes/cornell.toml"),
    ),
    (
        "furnace",
        "closed unit cube, every wall emits 1 and reflects 0.5 (exact B = 2)",
        include_str!("../../scenes/furnace.toml"),
    ),
    (
        "plates",
        "two opposed unit squares one apart, black; receiver irradiance = form factor",
        include_str!("../../scenes/plates.toml"),
    ),
];

const BUILTIN_NAMES: [(&str, &str); 3] = [
    (BUILTINS[0].0, BUILTINS[0].1),
    (BUILTINS[1].0, BUILTINS[1].1),
    (BUILTINS[2].0, BUILTINS[2].1),
];

impl Scene {
    /// Loads a built-in scene by name, or else the scene file at path `spec`.
    pub fn load(spec: &str) -> Result<Scene> {
        if let Some(scene) = Scene::builtin(spec) {
            return Ok(scene);
        }
        let path = Path::new(spec);
        let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
            // The user named a wrong file: their input, not an I/O failure.
            io::ErrorKind::NotFound
            | io::ErrorKind::IsADirectory
            | io::ErrorKind::InvalidData
            | io::ErrorKind::PermissionDenied => Error::input(format!(
                "{spec}: cannot read scene file: {e} (built-in scenes: {})",
                BUILTIN_NAMES.map(|(n, _)| n).join(", ")
            )),
            _ => Error::io(path, e),
        })?;
        let mut scene = Scene::from_toml_str(&text, path)?;
        scene.name = spec.to_string();
        Ok(scene)
    }

    /// Parses and validates scene TOML. `path` names the file in messages, and
    /// relative mesh paths are resolved against its folder.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Scene> {
        let src = Src { file: path, text };
        let raw: RawScene = toml::from_str(text).map_err(|e| src.toml_error(&e))?;
        let mut scene = Scene::new(&path.display().to_string());
        scene.settings = src.settings(&raw)?;
        let by_name = src.materials(&raw.materials, &mut scene)?;
        let mut names = by_name.clone();
        for (i, object) in raw.objects.iter().enumerate() {
            src.object(i, object, &by_name, &mut names, &mut scene)?;
        }
        if scene.triangles.is_empty() && scene.solids.is_empty() {
            return Err(src.err(0..0, "objects", "the scene has no surfaces"));
        }
        // Without `[voxels] resolution`, solids are solved on their own lattice.
        let explicit = raw.voxels.as_ref().is_some_and(|v| v.resolution.is_some());
        if let Some(native) = scene.native_resolution().filter(|_| !explicit) {
            scene.settings.resolution = native.min(MAX_RESOLUTION);
            if native > MAX_RESOLUTION {
                scene.warnings.push(format!(
                    "the solids span {native} voxels, more than {MAX_RESOLUTION}: resampled"
                ));
            }
        }
        scene.camera = src.camera(raw.camera.as_ref(), &scene)?;
        if let Some(sky) = &raw.sky {
            scene.sky = Some(src.sky(sky, scene.camera.up)?);
        }
        if let Some(sun) = &raw.sun {
            scene.sun = Some(src.sun(sun.get_ref())?);
        }
        Ok(scene)
    }

    /// A built-in scene by name (see [`Scene::builtin_names`]).
    pub fn builtin(name: &str) -> Option<Scene> {
        let (_, _, text) = BUILTINS.iter().find(|(n, _, _)| *n == name)?;
        // The embedded files are tested to parse; failing here is a bug in this crate.
        let scene = Scene::from_toml_str(text, Path::new(name))
            .unwrap_or_else(|e| panic!("built-in scene {name} is invalid: {e}"));
        Some(scene)
    }

    /// Names and one-line descriptions of the built-in scenes.
    pub fn builtin_names() -> &'static [(&'static str, &'static str)] {
        &BUILTIN_NAMES
    }

    /// Axis-aligned bounds `(min, max)` of all triangles and solids; `(0, 0)` when there
    /// are none.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let solid_corners = self.solids.iter().flat_map(|s| {
            let (lo, hi) = s.bounds();
            [lo, hi]
        });
        let mut points = self
            .triangles
            .iter()
            .flat_map(|t| t.vertices)
            .chain(solid_corners);
        let Some(first) = points.next() else {
            return (DVec3::ZERO, DVec3::ZERO);
        };
        points.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p)))
    }

    /// The common voxel size and a lattice point of the scene's solids, when they share one
    /// lattice (same voxel size, origins a whole number of voxels apart); `None` otherwise or
    /// without solids.
    pub fn solid_lattice(&self) -> Option<(f64, DVec3)> {
        let first = self.solids.first()?;
        let h = first.voxel_size;
        let aligned = self.solids.iter().all(|s| {
            let steps = (s.origin - first.origin) / h;
            (s.voxel_size - h).abs() <= 1e-9 * h
                && (steps - steps.round()).abs().max_element() < 1e-6
        });
        aligned.then_some((h, first.origin))
    }

    /// The resolution at which the grid is the solids' own lattice: the scene's longest extent
    /// in solid voxels. `None` without solids, or when they are on different lattices.
    pub fn native_resolution(&self) -> Option<u32> {
        let (h, _) = self.solid_lattice()?;
        let (min, max) = self.bounds();
        let cells = ((max - min).max_element() / h - 1e-9).ceil().max(1.0);
        Some(cells.min(u32::MAX as f64) as u32)
    }

    /// An empty scene: no materials or triangles, default settings, and a camera
    /// looking at the unit cube.
    pub fn new(name: &str) -> Scene {
        Scene {
            name: name.to_string(),
            materials: Vec::new(),
            triangles: Vec::new(),
            solids: Vec::new(),
            solid_names: Vec::new(),
            sky: None,
            sun: None,
            warnings: Vec::new(),
            camera: Camera::looking_at_box(DVec3::ZERO, DVec3::ONE),
            settings: Settings::default(),
        }
    }

    /// Adds a material and returns its index. Values are not checked here.
    pub fn add_material(&mut self, name: &str, reflectance: [f32; 3], emission: [f32; 3]) -> u32 {
        self.materials.push(Material {
            name: name.to_string(),
            reflectance,
            emission,
        });
        index_u32(self.materials.len() - 1)
    }

    /// Adds a planar convex quad as triangles `v0 v1 v2` and `v0 v2 v3`; its lit
    /// side is where `(v1 - v0) x (v2 - v0)` points.
    pub fn add_quad(&mut self, v: [DVec3; 4], material: u32, two_sided: bool) {
        self.add_triangle([v[0], v[1], v[2]], material, two_sided);
        self.add_triangle([v[0], v[2], v[3]], material, two_sided);
    }

    /// Adds one triangle; its lit side is where `(v1 - v0) x (v2 - v0)` points.
    pub fn add_triangle(&mut self, v: [DVec3; 3], material: u32, two_sided: bool) {
        self.triangles.push(Triangle {
            vertices: v,
            material,
            two_sided,
        });
    }

    /// Adds the six faces of the axis-aligned box `min..max` (12 one-sided
    /// triangles), each lit on the outside.
    pub fn add_box(&mut self, min: DVec3, max: DVec3, material: u32) {
        for axis in 0..3 {
            // (axis, u, v) is a cyclic permutation, so e_u x e_v = +e_axis.
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            for at_max in [false, true] {
                let corner = |cu: bool, cv: bool| {
                    let mut p = DVec3::ZERO;
                    p[axis] = if at_max { max[axis] } else { min[axis] };
                    p[u] = if cu { max[u] } else { min[u] };
                    p[v] = if cv { max[v] } else { min[v] };
                    p
                };
                let (a, b, c, d) = (
                    corner(false, false),
                    corner(true, false),
                    corner(true, true),
                    corner(false, true),
                );
                // a b c d turns around +axis; reverse it on the min side.
                let quad = if at_max { [a, b, c, d] } else { [a, d, c, b] };
                self.add_quad(quad, material, false);
            }
        }
    }
}

fn index_u32(i: usize) -> u32 {
    // Material counts are bounded by the input size, far below 2^32.
    u32::try_from(i).unwrap_or(u32::MAX)
}

// ---------------------------------------------------------------------------
// The TOML schema, as parsed before validation. Fields that need semantic checks
// are `Spanned` so that errors can name their line.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    voxels: Option<RawVoxels>,
    solver: Option<RawSolver>,
    #[serde(default)]
    materials: Vec<Spanned<RawMaterial>>,
    #[serde(default)]
    objects: Vec<Spanned<RawObject>>,
    camera: Option<Spanned<RawCamera>>,
    sky: Option<Spanned<RawSky>>,
    sun: Option<Spanned<RawSun>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSky {
    radiance: Option<Spanned<[f64; 3]>>,
    zenith: Option<Spanned<[f64; 3]>>,
    horizon: Option<Spanned<[f64; 3]>>,
    up: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSun {
    direction: Spanned<[f64; 3]>,
    irradiance: Spanned<f64>,
    #[serde(alias = "color")]
    colour: Option<Spanned<[f64; 3]>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVoxels {
    resolution: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSolver {
    directions: Option<Spanned<i64>>,
    bounces: Option<Spanned<i64>>,
    conserve: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMaterial {
    name: Spanned<String>,
    reflectance: Spanned<[f64; 3]>,
    emission: Option<Spanned<[f64; 3]>>,
}

/// One `[[objects]]` entry. A flat struct rather than a tagged enum: serde's
/// internally tagged enums buffer their input, which loses the spans.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObject {
    #[serde(rename = "type")]
    kind: Spanned<String>,
    vertices: Option<Spanned<Vec<Spanned<[f64; 3]>>>>,
    material: Option<Spanned<String>>,
    two_sided: Option<Spanned<bool>>,
    min: Option<Spanned<[f64; 3]>>,
    max: Option<Spanned<[f64; 3]>>,
    path: Option<Spanned<String>>,
    scale: Option<Spanned<f64>>,
    translate: Option<Spanned<[f64; 3]>>,
    voxel_size: Option<Spanned<toml::Value>>,
    labels: Option<Spanned<HashMap<String, Spanned<String>>>>,
    dims: Option<Spanned<[i64; 3]>>,
    dtype: Option<Spanned<String>>,
}

impl RawObject {
    /// The optional fields that are present, with their spans.
    fn present(&self) -> Vec<(&'static str, Range<usize>)> {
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
        out
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    position: Option<Spanned<[f64; 3]>>,
    look_at: Option<Spanned<[f64; 3]>>,
    up: Option<Spanned<[f64; 3]>>,
    fov: Option<Spanned<f64>>,
    width: Option<Spanned<i64>>,
    height: Option<Spanned<i64>>,
}

// ---------------------------------------------------------------------------
// Validation and compilation to triangles.

/// The scene text being compiled, for turning spans into `file:line: field: message`.
struct Src<'a> {
    file: &'a Path,
    text: &'a str,
}

impl Src<'_> {
    fn line_of(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        1 + self.text.as_bytes()[..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
    }

    fn err(&self, span: Range<usize>, field: &str, msg: impl Display) -> Error {
        Error::input(format!(
            "{}:{}: {field}: {msg}",
            self.file.display(),
            self.line_of(span.start)
        ))
    }

    fn toml_error(&self, e: &toml::de::Error) -> Error {
        let line = e.span().map_or(1, |s| self.line_of(s.start));
        // The key path is only rendered when the error has no input attached.
        let mut bare = e.clone();
        bare.set_input(None);
        let rendered = bare.to_string();
        let keys = rendered
            .lines()
            .find_map(|l| l.strip_prefix("in `")?.strip_suffix('`'));
        let keys = keys.map(|k| self.index_array_key(k, line));
        let file = self.file.display();
        let msg = e.message();
        Error::input(match keys {
            Some(keys) => format!("{file}:{line}: {keys}: {msg}"),
            None => format!("{file}:{line}: {msg}"),
        })
    }

    /// toml's key paths omit array indices: turn `objects.material` into
    /// `objects[2].material` by counting `[[objects]]` headers up to `line`.
    fn index_array_key(&self, keys: &str, line: usize) -> String {
        let (first, rest) = keys.split_once('.').unwrap_or((keys, ""));
        if first != "objects" && first != "materials" {
            return keys.to_string();
        }
        let header = format!("[[{first}]]");
        let count = self
            .text
            .lines()
            .take(line)
            .filter(|l| l.trim() == header)
            .count();
        match (count, rest) {
            (0, _) => keys.to_string(),
            (n, "") => format!("{first}[{}]", n - 1),
            (n, rest) => format!("{first}[{}].{rest}", n - 1),
        }
    }

    fn int(&self, v: &Spanned<i64>, field: &str, lo: u32, hi: u32) -> Result<u32> {
        let x = *v.get_ref();
        match u32::try_from(x) {
            Ok(x) if (lo..=hi).contains(&x) => Ok(x),
            _ => Err(self.err(
                v.span(),
                field,
                format!("must be between {lo} and {hi}, got {x}"),
            )),
        }
    }

    /// A point or vector: every component finite and within `MAX_COORDINATE`.
    fn vec3(&self, v: &Spanned<[f64; 3]>, field: &str) -> Result<DVec3> {
        let p = DVec3::from_array(*v.get_ref());
        check_point(p).map_err(|m| self.err(v.span(), field, m))?;
        Ok(p)
    }

    /// A unit vector from a nonzero one.
    fn direction(&self, v: &Spanned<[f64; 3]>, field: &str) -> Result<DVec3> {
        let d = self.vec3(v, field)?;
        let unit = d.normalize_or_zero();
        if unit == DVec3::ZERO || !unit.is_finite() {
            return Err(self.err(v.span(), field, "must be a nonzero vector"));
        }
        Ok(unit)
    }

    fn radiance(&self, v: &Spanned<[f64; 3]>, field: &str) -> Result<[f32; 3]> {
        to_rgb(*v.get_ref(), true).map_err(|m| self.err(v.span(), field, m))
    }

    fn sky(&self, raw: &Spanned<RawSky>, camera_up: DVec3) -> Result<Sky> {
        let r = raw.get_ref();
        let up = match &r.up {
            Some(u) => self.direction(u, "sky.up")?,
            None => camera_up.normalize(),
        };
        match (&r.radiance, &r.zenith, &r.horizon) {
            (Some(l), None, None) => {
                let l = self.radiance(l, "sky.radiance")?;
                Ok(Sky {
                    zenith: l,
                    horizon: l,
                    up,
                })
            }
            (None, Some(z), Some(h)) => Ok(Sky {
                zenith: self.radiance(z, "sky.zenith")?,
                horizon: self.radiance(h, "sky.horizon")?,
                up,
            }),
            (Some(l), _, _) => Err(self.err(
                l.span(),
                "sky.radiance",
                "give either `radiance` (uniform) or `zenith` and `horizon`, not both",
            )),
            _ => Err(self.err(
                raw.span(),
                "sky",
                "needs `radiance` (uniform) or both `zenith` and `horizon`",
            )),
        }
    }

    fn sun(&self, r: &RawSun) -> Result<Sun> {
        let direction = self.direction(&r.direction, "sun.direction")?;
        let e = *r.irradiance.get_ref();
        // One number: checked as one, against the range f32 holds (the solver's type).
        if !(e.is_finite() && e >= 0.0 && e <= f32::MAX as f64) {
            return Err(self.err(
                r.irradiance.span(),
                "sun.irradiance",
                format!("must be a number from 0 to {:e} W/m^2, got {e:e}", f32::MAX),
            ));
        }
        let irradiance = [e as f32; 3];
        let colour = match &r.colour {
            Some(c) => {
                to_rgb(*c.get_ref(), true).map_err(|m| self.err(c.span(), "sun.colour", m))?
            }
            None => [1.0; 3],
        };
        Ok(Sun {
            direction,
            irradiance: [0, 1, 2].map(|c| irradiance[c] * colour[c]),
        })
    }

    fn settings(&self, raw: &RawScene) -> Result<Settings> {
        let mut s = Settings::default();
        if let Some(v) = raw.voxels.as_ref().and_then(|v| v.resolution.as_ref()) {
            s.resolution = self.int(v, "voxels.resolution", 1, MAX_RESOLUTION)?;
        }
        if let Some(solver) = &raw.solver {
            if let Some(v) = &solver.directions {
                s.directions = self.int(v, "solver.directions", 1, MAX_DIRECTIONS)?;
            }
            if let Some(conserve) = solver.conserve {
                s.conserve = conserve;
            }
            if let Some(v) = &solver.bounces {
                s.bounces = self.int(v, "solver.bounces", 0, MAX_BOUNCES)?;
            }
        }
        Ok(s)
    }

    /// Adds the `[[materials]]` to `scene`; returns their indices by name.
    fn materials(
        &self,
        raw: &[Spanned<RawMaterial>],
        scene: &mut Scene,
    ) -> Result<HashMap<String, u32>> {
        let mut by_name = HashMap::new();
        for (i, m) in raw.iter().enumerate() {
            let m = m.get_ref();
            let name = m.name.get_ref();
            let field = |f: &str| format!("materials[{i}].{f}");
            if name.is_empty() {
                return Err(self.err(m.name.span(), &field("name"), "must not be empty"));
            }
            if by_name.contains_key(name) {
                return Err(self.err(
                    m.name.span(),
                    &field("name"),
                    format!("duplicate material name {name:?}"),
                ));
            }
            let reflectance = to_rgb(*m.reflectance.get_ref(), false)
                .map_err(|e| self.err(m.reflectance.span(), &field("reflectance"), e))?;
            let emission = match &m.emission {
                Some(e) => to_rgb(*e.get_ref(), true)
                    .map_err(|msg| self.err(e.span(), &field("emission"), msg))?,
                None => [0.0; 3],
            };
            by_name.insert(
                name.clone(),
                scene.add_material(name, reflectance, emission),
            );
        }
        Ok(by_name)
    }

    fn object(
        &self,
        i: usize,
        object: &Spanned<RawObject>,
        by_name: &HashMap<String, u32>,
        names: &mut HashMap<String, u32>,
        scene: &mut Scene,
    ) -> Result<()> {
        let o = object.get_ref();
        let field = |f: &str| format!("objects[{i}].{f}");
        let kind = o.kind.get_ref().as_str();
        let allowed: &[&str] = match kind {
            "quad" | "triangle" => &["vertices", "material", "two_sided"],
            "box" => &["min", "max", "material"],
            "mesh" => &["path", "material", "two_sided", "scale", "translate"],
            "vox" => &["path", "material", "voxel_size", "translate"],
            "volume" => &["path", "voxel_size", "translate", "labels", "dims", "dtype"],
            other => {
                return Err(self.err(
                    o.kind.span(),
                    &field("type"),
                    format!(
                        "unknown object type {other:?} (expected quad, triangle, box, mesh, vox \
                         or volume)"
                    ),
                ));
            }
        };
        for (name, span) in o.present() {
            if !allowed.contains(&name) {
                return Err(self.err(span, &field(name), format!("not a field of a {kind}")));
            }
        }
        let material = match &o.material {
            Some(m) => Some(*by_name.get(m.get_ref()).ok_or_else(|| {
                self.err(
                    m.span(),
                    &field("material"),
                    format!("unknown material {:?}", m.get_ref()),
                )
            })?),
            None => None,
        };
        let two_sided = o.two_sided.as_ref().is_some_and(|b| *b.get_ref());
        // Required fields are reported at the object's `type` line.
        let missing = |f: &str, what: &str| self.err(o.kind.span(), &field(f), what);
        match kind {
            "quad" | "triangle" => {
                let material = material.ok_or_else(|| missing("material", "missing (required)"))?;
                let n = if kind == "quad" { 4 } else { 3 };
                let verts = o.vertices.as_ref().ok_or_else(|| {
                    missing("vertices", &format!("missing: a {kind} needs {n} vertices"))
                })?;
                if verts.get_ref().len() != n {
                    return Err(self.err(
                        verts.span(),
                        &field("vertices"),
                        format!("a {kind} needs {n} vertices, got {}", verts.get_ref().len()),
                    ));
                }
                let mut p = [DVec3::ZERO; 4];
                for (k, v) in verts.get_ref().iter().enumerate() {
                    p[k] = self.vec3(v, &format!("objects[{i}].vertices[{k}]"))?;
                }
                let bad = |m: &str| self.err(verts.span(), &field("vertices"), m);
                if n == 4 {
                    check_quad(&p).map_err(bad)?;
                    scene.add_quad(p, material, two_sided);
                } else {
                    let t = [p[0], p[1], p[2]];
                    if is_degenerate(&t) {
                        return Err(bad("degenerate triangle (zero area)"));
                    }
                    scene.add_triangle(t, material, two_sided);
                }
            }
            "box" => {
                let material = material.ok_or_else(|| missing("material", "missing (required)"))?;
                let (Some(lo), Some(hi)) = (&o.min, &o.max) else {
                    return Err(missing("min", "a box needs both `min` and `max`"));
                };
                let (min, max) = (self.vec3(lo, &field("min"))?, self.vec3(hi, &field("max"))?);
                if !min.cmplt(max).all() {
                    return Err(self.err(
                        hi.span(),
                        &field("max"),
                        "must be greater than `min` in every axis",
                    ));
                }
                scene.add_box(min, max, material);
            }
            "vox" | "volume" => self.solid(i, o, material, by_name, scene)?,
            _ => self.mesh(i, o, material, names, scene)?,
        }
        Ok(())
    }

    /// Loads a `vox` or `volume` object into a [`Solid`] (see `docs/scene-format.md`).
    fn solid(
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
        let here = |msg: String| self.err(path_field.span(), &field("path"), msg);
        let folder = self.file.parent().unwrap_or(Path::new(""));
        let path = folder.join(path_field.get_ref());
        let shown = path.display().to_string();
        let bytes = std::fs::read(&path).map_err(|e| here(format!("{shown}: cannot read: {e}")))?;
        let kind = o.kind.get_ref().as_str();
        let solid = if kind == "vox" {
            let vox =
                crate::scene::input::vox::parse(&bytes, &shown).map_err(|e| here(e.to_string()))?;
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
                        let rgb = [0, 1, 2]
                            .map(|c| crate::base::colour::srgb_to_linear(vox.colours[l][c]));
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
        } else {
            let volume = match (&o.dims, &o.dtype) {
                (None, None) => crate::scene::input::volume::parse_npy(&bytes, &shown),
                (Some(d), Some(t)) => {
                    let dims = d.get_ref().map(|x| x.max(0) as u64);
                    if d.get_ref().iter().any(|&x| x <= 0) {
                        return Err(self.err(d.span(), &field("dims"), "each must be at least 1"));
                    }
                    let dtype = crate::scene::input::volume::Dtype::from_name(t.get_ref())
                        .ok_or_else(|| {
                            self.err(
                                t.span(),
                                &field("dtype"),
                                format!(
                                    "unknown dtype {:?} (expected u8, u16le or u16be)",
                                    t.get_ref()
                                ),
                            )
                        })?;
                    crate::scene::input::volume::parse_raw(&bytes, dims, dtype, &shown)
                }
                _ => {
                    return Err(self.err(
                        o.kind.span(),
                        &field("dims"),
                        "a raw volume needs both `dims` and `dtype` (an .npy file neither)",
                    ));
                }
            }
            .map_err(|e| here(e.to_string()))?;
            let table = o.labels.as_ref().ok_or_else(|| {
                self.err(
                    o.kind.span(),
                    &field("labels"),
                    "missing: map labels to materials, e.g. labels = { 1 = \"bone\" }",
                )
            })?;
            // Label -> compact solid label; unlisted labels are empty unless `default`.
            let mut to_material: HashMap<u16, u32> = HashMap::new();
            let mut default = None;
            let mut seen: HashMap<u16, String> = HashMap::new();
            let mut keys: Vec<_> = table.get_ref().iter().collect();
            keys.sort_by(|a, b| a.0.cmp(b.0));
            for (key, name) in keys {
                let m = *by_name.get(name.get_ref()).ok_or_else(|| {
                    self.err(
                        name.span(),
                        &field(&format!("labels.{key}")),
                        format!("unknown material {:?}", name.get_ref()),
                    )
                })?;
                if key == "default" {
                    default = Some(m);
                    continue;
                }
                match key.parse::<u16>() {
                    Ok(l) if l > 0 => {
                        if let Some(other) = seen.insert(l, key.clone()) {
                            return Err(self.err(
                                name.span(),
                                &field(&format!("labels.{key}")),
                                format!("label {l} is listed twice (keys {other:?} and {key:?})"),
                            ));
                        }
                        to_material.insert(l, m);
                    }
                    _ => {
                        return Err(self.err(
                            name.span(),
                            &field(&format!("labels.{key}")),
                            "keys must be labels 1 to 65535 or `default` (label 0 is empty)",
                        ));
                    }
                }
            }
            let mut compact = vec![0u16; 1 << 16];
            let mut materials = vec![u32::MAX];
            let mut by_material: HashMap<u32, u16> = HashMap::new();
            for l in 1..=u16::MAX {
                if let Some(m) = to_material.get(&l).copied().or(default) {
                    compact[l as usize] = *by_material.entry(m).or_insert_with(|| {
                        materials.push(m);
                        (materials.len() - 1) as u16
                    });
                }
            }
            let labels: Vec<u16> = volume.labels.iter().map(|&l| compact[l as usize]).collect();
            if labels.iter().all(|&l| l == 0) {
                return Err(here(format!(
                    "{shown}: no voxel has a label listed in objects[{i}].labels"
                )));
            }
            Solid {
                origin: translate,
                voxel_size,
                dims: volume.dims,
                labels,
                materials,
            }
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

    /// Loads a `mesh` object's file (OBJ with its MTL unless the material is
    /// overridden, PLY, glTF or GLB), by its extension.
    fn mesh(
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
            scene.add_triangle(t, m, sides);
        }
        if scene.triangles.len() == before {
            return Err(here(format!("{shown}: the mesh has no faces with area")));
        }
        Ok(())
    }

    fn camera(&self, raw: Option<&Spanned<RawCamera>>, scene: &Scene) -> Result<Camera> {
        let (min, max) = scene.bounds();
        let Some(raw) = raw else {
            let cam = Camera::looking_at_box(min, max);
            check_camera(&cam).map_err(|(f, m)| self.err(0..0, f, m))?;
            return Ok(cam);
        };
        let r = raw.get_ref();
        let fov_deg = match &r.fov {
            Some(v) => {
                let x = *v.get_ref();
                if !(x.is_finite() && x > 0.0 && x < 180.0) {
                    return Err(self.err(
                        v.span(),
                        "camera.fov",
                        format!("must be in (0, 180) degrees, got {x}"),
                    ));
                }
                x
            }
            None => Camera::looking_at_box(min, max).fov_deg,
        };
        // Unset fields come from the default camera for this field of view.
        let mut cam = Camera::framing(min, max, fov_deg);
        if let Some(v) = &r.position {
            cam.position = self.vec3(v, "camera.position")?;
        }
        if let Some(v) = &r.look_at {
            cam.look_at = self.vec3(v, "camera.look_at")?;
        }
        if let Some(v) = &r.up {
            cam.up = self.vec3(v, "camera.up")?;
        }
        if let Some(v) = &r.width {
            cam.width = self.int(v, "camera.width", 1, MAX_IMAGE_SIDE)?;
        }
        if let Some(v) = &r.height {
            cam.height = self.int(v, "camera.height", 1, MAX_IMAGE_SIDE)?;
        }
        check_camera(&cam).map_err(|(f, m)| {
            let span = match f {
                "camera.up" => r.up.as_ref().map(Spanned::span),
                _ => r.look_at.as_ref().map(Spanned::span),
            };
            self.err(span.unwrap_or(raw.span()), f, m)
        })?;
        Ok(cam)
    }
}

/// A quad must be planar (to 1e-6 of its size), non-degenerate and convex, so that
/// its two triangles tile it and face the same way.
fn check_quad(p: &[DVec3; 4]) -> std::result::Result<(), &'static str> {
    let t1 = [p[0], p[1], p[2]];
    let t2 = [p[0], p[2], p[3]];
    if is_degenerate(&t1) || is_degenerate(&t2) {
        return Err("degenerate quad (zero area, or repeated or collinear vertices)");
    }
    let size = (p[2] - p[0]).length().max((p[3] - p[1]).length());
    let n1 = (p[1] - p[0]).cross(p[2] - p[0]);
    let n2 = (p[2] - p[0]).cross(p[3] - p[0]);
    let off_plane = (p[3] - p[0]).dot(n1.normalize()).abs();
    if off_plane.is_nan() || off_plane > 1e-6 * size {
        return Err("quad is not planar");
    }
    if n1.dot(n2) <= 0.0 {
        return Err("quad is not convex, or its vertices do not go around it in order");
    }
    Ok(())
}

/// A camera must have a view direction and an up vector not along it.
fn check_camera(c: &Camera) -> std::result::Result<(), (&'static str, &'static str)> {
    let dir = c.look_at - c.position;
    if dir.length().is_nan() || dir.length() <= 0.0 {
        return Err(("camera.look_at", "must differ from camera.position"));
    }
    let sin = dir.normalize().cross(c.up.normalize_or_zero()).length();
    if sin.is_nan() || sin <= 1e-9 {
        return Err((
            "camera.up",
            "must be non-zero and not along the view direction",
        ));
    }
    Ok(())
}

/// Adds a mesh file's material to the scene under its own name, reusing an equal
/// material of that name; a clash with a different one gets a `#2`, `#3`... suffix.
fn intern_material(
    scene: &mut Scene,
    names: &mut HashMap<String, u32>,
    m: &crate::scene::input::MeshMaterial,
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

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    const MAT: &str = "[[materials]]\nname = \"white\"\nreflectance = [0.5, 0.5, 0.5]\n";
    const QUAD: &str = "[[objects]]\ntype = \"quad\"\nmaterial = \"white\"\n\
                        vertices = [[0,0,0], [1,0,0], [1,1,0], [0,1,0]]\n";

    fn parse(text: &str) -> Result<Scene> {
        Scene::from_toml_str(text, Path::new("test.toml"))
    }

    /// 1-based line of the first line containing `marker`.
    fn line_with(text: &str, marker: &str) -> usize {
        text.lines()
            .position(|l| l.contains(marker))
            .unwrap_or_else(|| panic!("marker {marker:?} not in text"))
            + 1
    }

    /// Asserts an input error naming `file`, the line holding `marker`, and `field`.
    fn assert_input_err(e: Error, file: &str, line: usize, field: &str) -> String {
        assert!(e.is_input(), "not an input error: {e:?}");
        let msg = e.to_string();
        assert!(!msg.contains('\n'), "more than one line: {msg}");
        assert!(
            msg.starts_with(&format!("{file}:{line}: ")),
            "expected {file}:{line}: in {msg}"
        );
        assert!(msg.contains(field), "expected {field:?} in {msg}");
        msg
    }

    fn bad(text: &str, marker: &str, field: &str) -> String {
        let e = match parse(text) {
            Ok(_) => panic!("accepted:\n{text}"),
            Err(e) => e,
        };
        assert_input_err(e, "test.toml", line_with(text, marker), field)
    }

    fn with(extra: &str) -> String {
        format!("{MAT}{QUAD}{extra}")
    }

    /// A fresh, empty folder under the system temp dir.
    fn temp_dir(tag: &str) -> tempfile::TempDir {
        tempfile::Builder::new()
            .prefix(&format!("voxrad-scene-{tag}-"))
            .tempdir_in(std::env::temp_dir())
            .expect("temp dir")
    }

    #[test]
    fn minimal_scene_takes_defaults() {
        let s = parse(&with("")).unwrap();
        assert_eq!(s.settings, Settings::default());
        assert_eq!(s.materials.len(), 1);
        assert_eq!(s.materials[0].emission, [0.0; 3]);
        assert_eq!(s.triangles.len(), 2);
        assert!(
            s.triangles
                .iter()
                .all(|t| t.cross().z > 0.0 && !t.two_sided)
        );
        // Default camera: on the -z side, looking at the centre.
        assert_eq!(s.camera.look_at, DVec3::new(0.5, 0.5, 0.0));
        assert!(s.camera.position.z < 0.0);
        assert_eq!((s.camera.width, s.camera.height), (512, 512));
        assert_eq!(s.bounds(), (DVec3::ZERO, DVec3::new(1.0, 1.0, 0.0)));
    }

    #[test]
    fn all_fields_parse() {
        let text = with(
            "[voxels]\nresolution = 64\n[solver]\ndirections = 100\nbounces = 0\n\
             [[materials]]\nname = \"lamp\"\nreflectance = [0, 0, 0]\nemission = [1, 2, 3]\n\
             [[objects]]\ntype = \"triangle\"\nmaterial = \"lamp\"\ntwo_sided = true\n\
             vertices = [[0,0,1], [1,0,1], [0,1,1]]\n\
             [[objects]]\ntype = \"box\"\nmaterial = \"white\"\nmin = [2,2,2]\nmax = [3,4,5]\n\
             [camera]\nposition = [0, 0, -5]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\n\
             fov = 30\nwidth = 320\nheight = 200\n",
        );
        let s = parse(&text).unwrap();
        assert_eq!(
            s.settings,
            Settings {
                resolution: 64,
                directions: 100,
                bounces: 0,
                conserve: false,
            }
        );
        assert_eq!(s.materials[1].emission, [1.0, 2.0, 3.0]);
        assert_eq!(s.triangles.len(), 2 + 1 + 12);
        assert!(s.triangles[2].two_sided);
        assert_eq!(s.camera.fov_deg, 30.0);
        assert_eq!((s.camera.width, s.camera.height), (320, 200));
        assert_eq!(s.bounds(), (DVec3::ZERO, DVec3::new(3.0, 4.0, 5.0)));
    }

    #[test]
    fn rejects_missing_file() {
        let e = Scene::load("no/such/scene.toml").unwrap_err();
        assert!(e.is_input());
        assert!(e.to_string().contains("no/such/scene.toml"), "{e}");
    }

    #[test]
    fn rejects_bad_syntax() {
        bad(&with("[voxels\nresolution = 3\n"), "[voxels", "");
        bad(&with("[solver]\nbounces = = 3\n"), "bounces", "");
    }

    #[test]
    fn rejects_unknown_fields() {
        bad(&with("colour = 3\n"), "colour", "colour");
        bad(
            &with("[voxels]\nresolutoin = 3\n"),
            "resolutoin",
            "resolutoin",
        );
        bad(&with("[camera]\nzoom = 3\n"), "zoom", "zoom");
        let text = format!("{MAT}[[objects]]\ntype = \"quad\"\ncolour = 1\n");
        bad(&text, "colour", "colour");
        let text = "[[materials]]\nname = \"a\"\nreflectance = [0,0,0]\nshiny = true\n";
        bad(text, "shiny", "shiny");
    }

    #[test]
    fn rejects_bad_materials() {
        let text = format!("{MAT}[[objects]]\ntype = \"quad\"\nmaterial = \"blu\"\n");
        let msg = bad(&text, "blu", "objects[0].material");
        assert!(msg.contains("unknown material \"blu\""), "{msg}");
        let dup = format!("{MAT}{MAT}{QUAD}");
        let line = MAT.lines().count() + 2;
        assert_input_err(
            parse(&dup).unwrap_err(),
            "test.toml",
            line,
            "materials[1].name",
        );
        let m = |r: &str, e: &str| {
            format!("[[materials]]\nname = \"white\"\nreflectance = {r}\nemission = {e}\n{QUAD}")
        };
        bad(
            &m("[1.0, 0, 0]", "[0,0,0]"),
            "reflectance",
            "materials[0].reflectance",
        );
        bad(
            &m("[0.5, -0.1, 0]", "[0,0,0]"),
            "reflectance",
            "materials[0].reflectance",
        );
        bad(
            &m("[0.5, 0.5, nan]", "[0,0,0]"),
            "reflectance",
            "materials[0].reflectance",
        );
        bad(
            &m("[0.5, 0.5, 0.5]", "[0,-1,0]"),
            "emission",
            "materials[0].emission",
        );
        bad(
            &m("[0.5, 0.5, 0.5]", "[0,inf,0]"),
            "emission",
            "materials[0].emission",
        );
        bad(
            &m("[0.5, 0.5, 0.5]", "[1e300,0,0]"),
            "emission",
            "materials[0].emission",
        );
        bad(&m("[0.5, 0.5]", "[0,0,0]"), "reflectance", "reflectance");
    }

    #[test]
    fn rejects_bad_settings() {
        for (table, line, field) in [
            ("voxels", "resolution = 0", "voxels.resolution"),
            ("voxels", "resolution = -3", "voxels.resolution"),
            ("voxels", "resolution = 5000", "voxels.resolution"),
            ("voxels", "resolution = 99999999999", "voxels.resolution"),
            ("solver", "directions = 0", "solver.directions"),
            ("solver", "directions = -1", "solver.directions"),
            ("solver", "bounces = -1", "solver.bounces"),
            ("solver", "bounces = 1.5", "bounces"),
        ] {
            bad(&with(&format!("[{table}]\n{line}\n")), line, field);
        }
    }

    #[test]
    fn rejects_non_finite_numbers() {
        let q = |v: &str| format!("{MAT}[[objects]]\ntype = \"quad\"\nmaterial = \"white\"\n{v}\n");
        bad(
            &q("vertices = [[0,0,0], [1,0,0], [1,nan,0], [0,1,0]]"),
            "vertices",
            "objects[0].vertices[2]",
        );
        bad(
            &q("vertices = [[0,0,0], [1,0,0], [1,1,0], [-inf,1,0]]"),
            "vertices",
            "objects[0].vertices[3]",
        );
        bad(
            &q("vertices = [[0,0,0], [1,0,0], [1,1,0], [1e300,1,0]]"),
            "vertices",
            "objects[0].vertices[3]",
        );
        bad(
            &with("[camera]\nposition = [0, inf, -1]\n"),
            "position",
            "camera.position",
        );
        bad(
            &with("[camera]\nlook_at = [nan, 0, 0]\n"),
            "look_at",
            "camera.look_at",
        );
        bad(&with("[camera]\nup = [0, nan, 0]\n"), "up =", "camera.up");
        bad(&with("[camera]\nfov = nan\n"), "fov", "camera.fov");
        let b =
            "[[objects]]\ntype = \"box\"\nmaterial = \"white\"\nmin = [0,0,0]\nmax = [1,inf,1]\n";
        bad(&with(b), "inf", "objects[1].max");
        let m = "[[objects]]\ntype = \"mesh\"\npath = \"x.obj\"\nscale = nan\n";
        bad(&with(m), "nan", "objects[1].scale");
        let m = "[[objects]]\ntype = \"mesh\"\npath = \"x.obj\"\ntranslate = [0, 0, -inf]\n";
        bad(&with(m), "inf", "objects[1].translate");
    }

    #[test]
    fn rejects_bad_geometry() {
        let q = |v: &str| format!("{MAT}[[objects]]\ntype = \"quad\"\nmaterial = \"white\"\n{v}\n");
        let msg = bad(
            &q("vertices = [[0,0,0], [1,0,0], [1,1,0], [0,1,0.001]]"),
            "vertices",
            "objects[0].vertices",
        );
        assert!(msg.contains("planar"), "{msg}");
        let msg = bad(
            &q("vertices = [[0,0,0], [1,0,0], [2,0,0], [3,0,0]]"),
            "vertices",
            "objects[0].vertices",
        );
        assert!(msg.contains("degenerate"), "{msg}");
        let msg = bad(
            &q("vertices = [[0,0,0], [1,1,0], [1,0,0], [0,1,0]]"),
            "vertices",
            "objects[0].vertices",
        );
        assert!(msg.contains("convex"), "{msg}");
        bad(
            &q("vertices = [[0,0,0], [1,0,0], [1,1,0]]"),
            "vertices",
            "objects[0].vertices",
        );
        let t = format!(
            "{MAT}[[objects]]\ntype = \"triangle\"\nmaterial = \"white\"\n\
             vertices = [[0,0,0], [1,1,1], [2,2,2]]\n"
        );
        let msg = bad(&t, "vertices", "objects[0].vertices");
        assert!(msg.contains("degenerate"), "{msg}");
        for max in ["[1,1,0]", "[1,-1,1]", "[0,1,1]"] {
            let b = format!(
                "[[objects]]\ntype = \"box\"\nmaterial = \"white\"\nmin = [0,0,0]\nmax = {max}\n"
            );
            bad(&with(&b), "max", "objects[1].max");
        }
    }

    #[test]
    fn rejects_bad_objects() {
        // The object under test starts on line 8; required fields are reported there.
        let o = |body: &str, line: usize, field: &str| {
            let text = with(&format!("[[objects]]\n{body}\n"));
            assert_input_err(parse(&text).unwrap_err(), "test.toml", line, field)
        };
        o("type = \"sphere\"", 9, "objects[1].type");
        o("material = \"white\"", 8, "type");
        o(
            "type = \"box\"\nmaterial = \"white\"\nvertices = []",
            11,
            "objects[1].vertices",
        );
        o("type = \"quad\"\nmin = [0,0,0]", 10, "objects[1].min");
        o(
            "type = \"box\"\nmin = [0,0,0]\nmax = [1,1,1]",
            9,
            "objects[1].material",
        );
        o(
            "type = \"box\"\nmaterial = \"white\"\nmin = [0,0,0]",
            9,
            "objects[1].min",
        );
        o(
            "type = \"quad\"\nmaterial = \"white\"",
            9,
            "objects[1].vertices",
        );
        o("type = \"mesh\"", 9, "objects[1].path");
        o(
            "type = \"mesh\"\npath = \"a.obj\"\nscale = 0",
            11,
            "objects[1].scale",
        );
        o("type = \"quad\"\ntwo_sided = 1", 10, "two_sided");
        bad(MAT, "[[materials]]", "objects");
    }

    #[test]
    fn sky_and_sun_parse() {
        let s = parse(&with("[sky]\nradiance = [0.1, 0.2, 0.3]\n")).unwrap();
        let sky = s.sky.unwrap();
        assert_eq!(
            (sky.zenith, sky.horizon),
            ([0.1, 0.2, 0.3], [0.1, 0.2, 0.3])
        );
        // The camera's up by default.
        assert_eq!(sky.up, s.camera.up.normalize());
        let s = parse(&with(
            "[sky]\nzenith = [1, 1, 1]\nhorizon = [0.5, 0.5, 0.5]\nup = [0, 0, 2]\n\
             [sun]\ndirection = [1, 1, 0]\nirradiance = 100\ncolour = [1, 0.5, 0.25]\n",
        ))
        .unwrap();
        assert_eq!(s.sky.unwrap().up, DVec3::Z);
        let sun = s.sun.unwrap();
        assert!((sun.direction - DVec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-12);
        assert_eq!(sun.irradiance, [100.0, 50.0, 25.0]);
    }

    #[test]
    fn rejects_bad_sky_and_sun() {
        for (body, marker, field) in [
            ("[sky]\nradiance = [1, -1, 1]", "radiance", "sky.radiance"),
            (
                "[sky]\nradiance = [1, 1, 1]\nzenith = [1, 1, 1]",
                "radiance",
                "sky.radiance",
            ),
            ("[sky]\nzenith = [1, 1, 1]", "[sky]", "sky"),
            (
                "[sky]\nradiance = [1, 1, 1]\nup = [0, 0, 0]",
                "up =",
                "sky.up",
            ),
            (
                "[sun]\ndirection = [0, 0, 0]\nirradiance = 1",
                "direction",
                "sun.direction",
            ),
            (
                "[sun]\ndirection = [0, 1, 0]\nirradiance = -1",
                "irradiance",
                "sun.irradiance",
            ),
            (
                "[sun]\ndirection = [0, 1, 0]\nirradiance = nan",
                "irradiance",
                "sun.irradiance",
            ),
            (
                "[sun]\ndirection = [0, 1, 0]\nirradiance = 1\ncolour = [1, 1, inf]",
                "colour",
                "sun.colour",
            ),
        ] {
            bad(&with(&format!("{body}\n")), marker, field);
        }
    }

    #[test]
    fn rejects_bad_camera() {
        let c = |body: &str| with(&format!("[camera]\n{body}\n"));
        for (body, field) in [
            ("width = 0", "camera.width"),
            ("width = 16385", "camera.width"),
            ("height = 0", "camera.height"),
            ("height = -5", "camera.height"),
            ("fov = 0", "camera.fov"),
            ("fov = 180", "camera.fov"),
            ("fov = -10", "camera.fov"),
        ] {
            bad(&c(body), body, field);
        }
        bad(
            &c("position = [1,2,3]\nlook_at = [1,2,3]"),
            "look_at",
            "camera.look_at",
        );
        bad(
            &c("position = [0,0,0]\nlook_at = [0,1,0]\nup = [0,2,0]"),
            "up",
            "camera.up",
        );
        bad(&c("up = [0,0,0]"), "up", "camera.up");
        // Largest accepted image.
        assert!(parse(&c("width = 16384\nheight = 16384")).is_ok());
    }

    #[test]
    fn quad_and_box_orientation() {
        let mut s = Scene::new("t");
        assert!(s.materials.is_empty() && s.triangles.is_empty());
        let m = s.add_material("m", [0.5; 3], [0.0; 3]);
        assert_eq!(m, 0);
        let q = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
        s.add_quad(q, m, true);
        assert_eq!(s.triangles.len(), 2);
        assert_eq!(s.triangles[0].vertices, [q[0], q[1], q[2]]);
        assert_eq!(s.triangles[1].vertices, [q[0], q[2], q[3]]);
        assert!(s.triangles.iter().all(|t| t.two_sided && t.cross().z > 0.0));

        let mut s = Scene::new("box");
        let (min, max) = (DVec3::new(-1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 7.0));
        s.add_box(min, max, 7);
        assert_eq!(s.triangles.len(), 12);
        assert_eq!(s.bounds(), (min, max));
        let centre = (min + max) / 2.0;
        let mut area = 0.0;
        for t in &s.triangles {
            let n = t.cross();
            let c = (t.vertices[0] + t.vertices[1] + t.vertices[2]) / 3.0;
            assert!(n.dot(c - centre) > 0.0, "inward face {t:?}");
            // Axis-aligned faces, each normal along one axis.
            assert_eq!(n.abs().max_element(), n.length());
            assert!(!t.two_sided && t.material == 7);
            area += n.length() / 2.0;
        }
        let d = max - min;
        assert!((area - 2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)).abs() < 1e-9);
    }

    fn centroid(t: &Triangle) -> DVec3 {
        (t.vertices[0] + t.vertices[1] + t.vertices[2]) / 3.0
    }

    #[test]
    fn builtins_parse_and_are_listed() {
        let names: Vec<&str> = Scene::builtin_names().iter().map(|(n, _)| *n).collect();
        assert_eq!(names, ["cornell", "furnace", "plates"]);
        for (name, desc) in Scene::builtin_names() {
            assert!(!desc.is_empty());
            let s = Scene::builtin(name).unwrap();
            assert_eq!(s.name, *name);
            s.settings.check().unwrap();
            assert!(Scene::load(name).is_ok());
        }
        assert!(Scene::builtin("nope").is_none());
    }

    #[test]
    fn cornell_faces_point_inwards() {
        let s = Scene::builtin("cornell").unwrap();
        assert_eq!(
            s.settings,
            Settings {
                resolution: 128,
                directions: 4000,
                bounces: 8,
                conserve: false,
            }
        );
        // floor 2, ceiling 4 x 2, light 2, back 2, right 2, left 2, blocks 2 x 5 x 2.
        assert_eq!(s.triangles.len(), 38);
        let room = DVec3::new(278.0, 274.0, 280.0);
        let short = DVec3::new(186.0, 82.5, 168.5);
        let tall = DVec3::new(368.5, 165.0, 351.5);
        let in_short = |c: DVec3| {
            c.y > 0.0
                && c.y <= 165.0
                && (82.0..=290.0).contains(&c.x)
                && (65.0..=272.0).contains(&c.z)
        };
        let in_tall = |c: DVec3| {
            c.y > 0.0
                && c.y <= 330.0
                && (265.0..=472.0).contains(&c.x)
                && (247.0..=456.0).contains(&c.z)
        };
        let mut blocks = 0;
        for t in &s.triangles {
            let (n, c) = (t.cross(), centroid(t));
            assert!(!t.two_sided);
            if in_short(c) {
                blocks += 1;
                assert!(
                    n.dot(c - short) > 0.0,
                    "short block face lit inwards: {t:?}"
                );
            } else if in_tall(c) {
                blocks += 1;
                assert!(n.dot(c - tall) > 0.0, "tall block face lit inwards: {t:?}");
            } else {
                assert!(n.dot(room - c) > 0.0, "room face lit outwards: {t:?}");
            }
        }
        assert_eq!(blocks, 20);

        let mat = |name: &str| s.materials.iter().position(|m| m.name == name).unwrap() as u32;
        let light = &s.materials[mat("light") as usize];
        assert_eq!(light.emission, [53.407075, 37.699112, 12.566371]);
        assert!((light.emission[0] as f64 - 17.0 * std::f64::consts::PI).abs() < 1e-5);
        assert_eq!(light.reflectance, [0.78; 3]);
        assert_eq!(
            s.materials[mat("white") as usize].reflectance,
            [0.725, 0.71, 0.68]
        );
        assert_eq!(
            s.materials[mat("red") as usize].reflectance,
            [0.63, 0.065, 0.05]
        );
        assert_eq!(
            s.materials[mat("green") as usize].reflectance,
            [0.14, 0.45, 0.091]
        );
        let area = |m: u32| -> f64 {
            s.triangles
                .iter()
                .filter(|t| t.material == m)
                .map(|t| t.cross().length() / 2.0)
                .sum()
        };
        assert!((area(mat("light")) - 130.0 * 105.0).abs() < 1e-6);
        // The ceiling pieces and the light tile the whole ceiling exactly.
        let ceiling: f64 = s
            .triangles
            .iter()
            .filter(|t| t.vertices.iter().all(|v| v.y == 548.8))
            .map(|t| t.cross().length() / 2.0)
            .sum();
        assert!((ceiling - 556.0 * 559.2).abs() < 1e-6, "{ceiling}");
        // Green wall at x = 0, red wall near x = 556.
        assert!(
            s.triangles
                .iter()
                .filter(|t| t.material == mat("green"))
                .all(|t| t.vertices.iter().all(|v| v.x == 0.0))
        );
        assert!(
            s.triangles
                .iter()
                .filter(|t| t.material == mat("red"))
                .all(|t| t.vertices.iter().all(|v| v.x > 549.0))
        );
        let (lo, hi) = s.bounds();
        assert_eq!(lo, DVec3::ZERO);
        assert_eq!(hi, DVec3::new(556.0, 548.8, 559.2));
        let c = &s.camera;
        assert_eq!(c.position, DVec3::new(278.0, 273.0, -800.0));
        assert_eq!((c.look_at - c.position).normalize(), DVec3::Z);
        assert_eq!(c.up, DVec3::Y);
        assert!((c.fov_deg - 2.0 * (12.5f64 / 35.0).atan().to_degrees()).abs() < 1e-3);
        assert_eq!((c.width, c.height), (512, 512));
    }

    #[test]
    fn furnace_is_closed_and_inward() {
        let s = Scene::builtin("furnace").unwrap();
        assert_eq!(s.materials.len(), 1);
        assert_eq!(s.materials[0].reflectance, [0.5; 3]);
        assert_eq!(s.materials[0].emission, [1.0; 3]);
        assert_eq!(s.triangles.len(), 12);
        assert_eq!(s.bounds(), (DVec3::ZERO, DVec3::ONE));
        let centre = DVec3::splat(0.5);
        let mut area = 0.0;
        for t in &s.triangles {
            assert!(t.cross().dot(centre - centroid(t)) > 0.0, "outward: {t:?}");
            area += t.cross().length() / 2.0;
        }
        assert!((area - 6.0).abs() < 1e-12);
        let p = s.camera.position;
        assert!(
            p.cmpgt(DVec3::ZERO).all() && p.cmplt(DVec3::ONE).all(),
            "camera outside: {p}"
        );
        assert_eq!(
            (
                s.settings.resolution,
                s.settings.directions,
                s.settings.bounces
            ),
            (32, 2000, 10)
        );
    }

    #[test]
    fn plates_face_each_other() {
        let s = Scene::builtin("plates").unwrap();
        assert_eq!(s.triangles.len(), 4);
        for t in &s.triangles {
            let m = &s.materials[t.material as usize];
            assert_eq!(m.reflectance, [0.0; 3]);
            let z = t.vertices[0].z;
            assert!(t.vertices.iter().all(|v| v.z == z));
            if z == 0.0 {
                assert_eq!(m.emission, [1.0; 3]);
                assert!(t.cross().z > 0.0);
            } else {
                assert_eq!(z, 1.0);
                assert_eq!(m.emission, [0.0; 3]);
                assert!(t.cross().z < 0.0);
            }
        }
        assert_eq!(s.bounds(), (DVec3::ZERO, DVec3::ONE));
        assert_eq!(
            (
                s.settings.resolution,
                s.settings.directions,
                s.settings.bounces
            ),
            (64, 4000, 1)
        );
    }

    const OBJ: &str = "mtllib m.mtl\n\
        v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
        g lamp\nusemtl glow\nf 1 2 3 4\n\
        v 0 0 1\nv 0 1 1\nv 1 1 1\n\
        g wall\n# a comment\nusemtl grey\nf -3 -2 -1\n";
    const MTL: &str = "newmtl glow\nKd 0.1 0.2 0.3\nKe 1 2 3 # radiance\n\n\
        newmtl grey\n  Kd 0.5\n";

    fn write_mesh(dir: &Path, obj: &str, mtl: Option<&str>) -> PathBuf {
        std::fs::write(dir.join("mesh.obj"), obj).unwrap();
        if let Some(mtl) = mtl {
            std::fs::write(dir.join("m.mtl"), mtl).unwrap();
        }
        let scene = dir.join("scene.toml");
        std::fs::write(
            &scene,
            format!("{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\n"),
        )
        .unwrap();
        scene
    }

    fn load_path(p: &Path) -> Result<Scene> {
        Scene::load(p.to_str().unwrap())
    }

    #[test]
    fn mesh_with_mtl_materials() {
        let dir = temp_dir("mtl");
        let scene = write_mesh(dir.path(), OBJ, Some(MTL));
        let s = load_path(&scene).unwrap();
        assert_eq!(s.name, scene.to_str().unwrap());
        assert_eq!(s.triangles.len(), 3);
        let names: Vec<&str> = s.materials.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["white", "glow", "grey"]);
        let pi = std::f32::consts::PI;
        assert_eq!(s.materials[1].reflectance, [0.1, 0.2, 0.3]);
        assert_eq!(
            s.materials[1].emission,
            [pi, 2.0 * pi, 3.0 * pi].map(|x| (x as f64) as f32)
        );
        assert_eq!(s.materials[2].reflectance, [0.5; 3]);
        assert_eq!(s.materials[2].emission, [0.0; 3]);
        assert_eq!(s.triangles[0].material, 1);
        assert_eq!(s.triangles[1].material, 1);
        assert_eq!(s.triangles[2].material, 2);
        // Face order is kept: the quad is lit towards +z.
        assert!(s.triangles[0].cross().z > 0.0);
        assert_eq!(
            s.triangles[2].vertices,
            [
                DVec3::new(0.0, 0.0, 1.0),
                DVec3::new(0.0, 1.0, 1.0),
                DVec3::new(1.0, 1.0, 1.0)
            ]
        );
    }

    #[test]
    fn mesh_override_scale_translate_and_dedupe() {
        let dir = temp_dir("override");
        write_mesh(dir.path(), OBJ, None);
        // Same mesh twice: MTL materials are shared; the override needs no MTL at all.
        let text = format!(
            "{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\nmaterial = \"white\"\n\
             scale = 2.0\ntranslate = [10, 0, 0]\ntwo_sided = true\n"
        );
        let s = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap();
        assert_eq!(s.materials.len(), 1);
        assert!(s.triangles.iter().all(|t| t.material == 0 && t.two_sided));
        assert_eq!(
            s.bounds(),
            (DVec3::new(10.0, 0.0, 0.0), DVec3::new(12.0, 2.0, 2.0))
        );

        std::fs::write(dir.path().join("m.mtl"), MTL).unwrap();
        let text = format!(
            "{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\n\
             [[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\ntranslate = [5, 0, 0]\n"
        );
        let s = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap();
        assert_eq!(s.materials.len(), 3);
        assert_eq!(s.triangles.len(), 6);
        // An MTL material named like an equal scene material is shared; one named
        // like a different material is renamed.
        std::fs::write(dir.path().join("mesh.obj"), OBJ.replace("grey", "white")).unwrap();
        let text = format!("{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\n");
        let names = |mtl: &str| -> Vec<String> {
            std::fs::write(dir.path().join("m.mtl"), mtl).unwrap();
            let s = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap();
            s.materials.into_iter().map(|m| m.name).collect()
        };
        assert_eq!(names(&MTL.replace("grey", "white")), ["white", "glow"]);
        let clash = MTL.replace("grey\n  Kd 0.5", "white\n  Kd 0.25");
        assert_eq!(names(&clash), ["white", "glow", "white#2"]);
    }

    /// A mesh scene in a temp dir must fail on the `path` line, naming `needle`.
    fn bad_mesh(obj: &str, mtl: Option<&str>, needle: &str) -> String {
        let dir = temp_dir("bad");
        let scene = write_mesh(dir.path(), obj, mtl);
        let text = std::fs::read_to_string(&scene).unwrap();
        let e = load_path(&scene).unwrap_err();
        let msg = assert_input_err(
            e,
            scene.to_str().unwrap(),
            line_with(&text, "path ="),
            "objects[0].path",
        );
        assert!(msg.contains(needle), "expected {needle:?} in {msg}");
        msg
    }

    #[test]
    fn rejects_bad_meshes() {
        let dir = temp_dir("missing");
        let text = format!("{MAT}[[objects]]\ntype = \"mesh\"\npath = \"gone.obj\"\n");
        let e = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap_err();
        let msg = assert_input_err(
            e,
            &dir.path().join("s.toml").display().to_string(),
            6,
            "objects[0].path",
        );
        assert!(msg.contains("gone.obj"), "{msg}");

        bad_mesh(
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            None,
            "mesh.obj:4: f: vertex index 4",
        );
        bad_mesh(
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n",
            None,
            "mesh.obj:4:",
        );
        bad_mesh("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n", None, "mesh.obj:3:");
        bad_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", None, "mesh.obj:4:");
        bad_mesh(
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/-9\n",
            None,
            "mesh.obj:5: f: texture",
        );
        bad_mesh(
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//1\n",
            None,
            "mesh.obj:5: f: normal",
        );
        bad_mesh("v 0 0 0\nv 1 x 0\n", None, "mesh.obj:2: v");
        bad_mesh("v 0 0 0\nv 1 0 nan\n", None, "mesh.obj:2: v");
        bad_mesh("v 0 0 0\nv 1 0 1e39\n", None, "mesh.obj:2: v");
        bad_mesh("v 0 0 0\nv 1 0 1 0\n", None, "mesh.obj:2:");
        bad_mesh(
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/4/5/6\n",
            None,
            "mesh.obj:4:",
        );
        bad_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl\n", None, "mesh.obj:4:");
        bad_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", None, "no material");
        bad_mesh(
            "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl nope\nf 1 2 3\n",
            Some(MTL),
            "no material",
        );
        bad_mesh("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", None, "no faces");
        bad_mesh("v 0 0 0\n", None, "no faces");
        bad_mesh("\u{0}\u{ff}\n", None, "");
        std::fs::write(dir.path().join("bin.obj"), b"v 0 0 0\n\xff\xfe\n").unwrap();
        let text = format!("{MAT}[[objects]]\ntype = \"mesh\"\npath = \"bin.obj\"\n");
        let e = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap_err();
        assert!(e.to_string().contains("bin.obj:2: not UTF-8"), "{e}");
        // MTL problems name the MTL file and line.
        let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
        bad_mesh(obj, None, "m.mtl: cannot read MTL");
        bad_mesh(obj, Some("newmtl a\nKd 0.5 0.5\n"), "m.mtl:2: Kd");
        bad_mesh(obj, Some("newmtl a\nKd 1 -0.5 1\n"), "m.mtl:2: Kd");
        // Reported as written, not after the pi of the emission (regression).
        let msg = bad_mesh(obj, Some("newmtl a\nKe 1 -1 1\n"), "m.mtl:2: Ke");
        assert!(msg.contains("-1") && !msg.contains("3.14"), "{msg}");
        bad_mesh(obj, Some("newmtl a\nKe 1 nan 1\n"), "m.mtl:2: Ke");
        bad_mesh(obj, Some("newmtl a\nKe 1 x 1\n"), "m.mtl:2: Ke");
        bad_mesh(obj, Some("Kd 0.5\nnewmtl a\n"), "m.mtl:1: Kd");
        bad_mesh(obj, Some("newmtl\n"), "m.mtl:1: newmtl");
    }

    /// Regression: `Kd 1 1 1`, common in real MTL files, was an error; it is capped like
    /// the other readers' colours.
    #[test]
    fn mtl_white_is_capped_not_refused() {
        let dir = temp_dir("white");
        let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
        let scene = write_mesh(dir.path(), obj, Some("newmtl a\nKd 1 1 1\n"));
        let s = load_path(&scene).unwrap();
        let m = &s.materials[s.triangles[0].material as usize];
        assert_eq!(m.reflectance, [crate::scene::input::MAX_REFLECTANCE; 3]);
    }

    #[test]
    fn cornell_obj_loads_with_mtl() {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../../shared/data/cornell-box/CornellBox-Original.obj"
        );
        if !Path::new(path).exists() {
            eprintln!("skipping cornell_obj_loads_with_mtl: {path} is absent");
            return;
        }
        let text = format!("[[objects]]\ntype = \"mesh\"\npath = {path:?}\n");
        let s = Scene::from_toml_str(&text, Path::new("obj.toml")).unwrap();
        let names: Vec<&str> = s.materials.iter().map(|m| m.name.as_str()).collect();
        for n in [
            "floor",
            "ceiling",
            "backWall",
            "leftWall",
            "rightWall",
            "shortBox",
            "tallBox",
            "light",
        ] {
            assert!(names.contains(&n), "{n} missing from {names:?}");
        }
        let kd = |n: &str| {
            s.materials
                .iter()
                .find(|m| m.name == n)
                .unwrap()
                .reflectance
        };
        assert_eq!(kd("leftWall"), [0.63, 0.065, 0.05]);
        assert_eq!(kd("rightWall"), [0.14, 0.45, 0.091]);
        assert_eq!(kd("floor"), [0.725, 0.71, 0.68]);
        assert!(s.warnings.is_empty(), "{:?}", s.warnings);
        let light = s.materials.iter().find(|m| m.name == "light").unwrap();
        let pi = std::f64::consts::PI;
        assert_eq!(
            light.emission,
            [17.0 * pi, 12.0 * pi, 4.0 * pi].map(|x| x as f32)
        );
        assert_eq!(light.reflectance, [0.78; 3]);
        let emitters: Vec<_> = s
            .triangles
            .iter()
            .filter(|t| s.materials[t.material as usize].emission[0] > 0.0)
            .collect();
        assert_eq!(emitters.len(), 2);
        // The light hangs just under the ceiling and faces down.
        assert!(emitters.iter().all(|t| t.cross().y < 0.0));
        let (lo, hi) = s.bounds();
        assert!(lo.y == 0.0 && hi.y > 1.9 && s.triangles.len() >= 30);
    }

    #[test]
    fn unreadable_mtl_falls_back_to_the_material_with_a_warning() {
        let dir = temp_dir("fallback");
        let obj = "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
        write_mesh(dir.path(), obj, None);
        let text = format!(
            "{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\nmaterial = \"white\"\n"
        );
        let file = dir.path().join("s.toml");
        let s = Scene::from_toml_str(&text, &file).unwrap();
        assert_eq!(s.triangles.len(), 1);
        assert_eq!(s.triangles[0].material, 0);
        assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
        let w = &s.warnings[0];
        assert!(
            w.starts_with(&format!("{}:6: objects[0].path: ", file.display())),
            "{w}"
        );
        assert!(w.contains("gone.mtl") && w.contains("mesh.obj:1:"), "{w}");
        // Without a material to fall back on, it stays an error.
        bad_mesh(obj, None, "gone.mtl: cannot read MTL");
    }

    #[test]
    fn mesh_formats_by_extension() {
        let dir = temp_dir("formats");
        let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n\
                   property float y\nproperty float z\nelement face 1\n\
                   property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
        std::fs::write(dir.path().join("tri.PLY"), ply).unwrap();
        std::fs::write(
            dir.path().join("quad.glb"),
            crate::scene::input::gltf::testdata::quad_glb(),
        )
        .unwrap();
        std::fs::write(dir.path().join("x.stl"), "solid").unwrap();
        let file = dir.path().join("s.toml");
        let scene = |obj: &str| {
            let text = format!("{MAT}[[objects]]\ntype = \"mesh\"\n{obj}\n");
            Scene::from_toml_str(&text, &file)
        };
        // A PLY without colours needs the scene's material.
        let s = scene("path = \"tri.PLY\"\nmaterial = \"white\"\nscale = 3.0").unwrap();
        assert_eq!(s.triangles.len(), 1);
        assert_eq!(s.triangles[0].vertices[1], DVec3::new(3.0, 0.0, 0.0));
        let e = scene("path = \"tri.PLY\"").unwrap_err();
        assert!(
            e.to_string()
                .contains("no vertex colours; set objects[0].material"),
            "{e}"
        );
        // A GLB brings its own materials; its double-sidedness can be overridden.
        let s = scene("path = \"quad.glb\"\ntranslate = [0, 0, 1]").unwrap();
        assert_eq!(s.triangles.len(), 2);
        assert!(s.triangles.iter().all(|t| t.two_sided));
        assert_eq!(s.triangles[0].vertices[0], DVec3::new(10.0, 0.0, 1.0));
        let glow = &s.materials[s.triangles[0].material as usize];
        assert!(glow.name.starts_with("quad.glb#glow#"), "{}", glow.name);
        assert!(glow.emission[0] > 12.0);
        let s = scene("path = \"quad.glb\"\ntwo_sided = false").unwrap();
        assert!(s.triangles.iter().all(|t| !t.two_sided));
        // Unknown extensions name the field.
        for p in ["x.stl", "noext"] {
            let e = scene(&format!("path = \"{p}\"")).unwrap_err();
            assert!(e.is_input());
            let msg = e.to_string();
            assert!(
                msg.contains("objects[0].path") && msg.contains("unknown mesh format"),
                "{msg}"
            );
        }
    }

    #[test]
    fn never_panics_on_truncated_input() {
        // Every prefix of a real scene either parses or fails with an input error.
        let (_, _, text) = BUILTINS[0];
        for (i, _) in text.char_indices().step_by(7) {
            if let Err(e) = parse(&text[..i]) {
                assert!(e.is_input(), "{e:?}");
                assert!(!e.to_string().contains('\n'));
            }
        }
        // Same for OBJ and MTL files.
        let dir = temp_dir("trunc");
        let scene = write_mesh(dir.path(), OBJ, Some(MTL));
        for cut in 0..=OBJ.len() {
            std::fs::write(dir.path().join("mesh.obj"), &OBJ[..cut]).unwrap();
            if let Err(e) = load_path(&scene) {
                assert!(e.is_input(), "{e:?}");
            }
        }
        std::fs::write(dir.path().join("mesh.obj"), OBJ).unwrap();
        for cut in 0..=MTL.len() {
            std::fs::write(dir.path().join("m.mtl"), &MTL[..cut]).unwrap();
            if let Err(e) = load_path(&scene) {
                assert!(e.is_input(), "{e:?}");
            }
        }
    }

    #[test]
    fn settings_check() {
        Settings::default().check().unwrap();
        let mut s = Settings {
            resolution: MAX_RESOLUTION + 1,
            ..Settings::default()
        };
        assert!(s.check().unwrap_err().to_string().contains("resolution"));
        s = Settings {
            directions: 0,
            ..Settings::default()
        };
        assert!(s.check().unwrap_err().to_string().contains("directions"));
    }
}
