//! Scenes: loaded from files, built-in names or TOML text, or built from arrays, with
//! their materials, sky, sun, camera and settings.

use std::collections::HashMap;
use std::path::Path;

use glam::DVec3;
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use voxrad::base::limits::{MAX_BOUNCES, MAX_DIRECTIONS, MAX_RESOLUTION};
use voxrad::pipeline::Request;

use crate::convert::{count, float_rows, index_rows, label_volume, vec3};
use crate::values::{Camera, Material, Sky, Sun, tuple};
use crate::{guard, to_py};

// `solve`'s default of shadow_rays, written as a literal so that Python's signature (and
// the stub that stubtest checks against it) shows the number: the library's default.
const _: () = assert!(voxrad::transport::options::DEFAULT_SHADOW_RAYS == 64);

/// A scene: materials, triangles, voxel solids, sky, sun, camera and the settings its
/// solve uses unless told otherwise.
#[pyclass(module = "voxrad")]
#[derive(Clone)]
pub(crate) struct Scene {
    pub(crate) scene: voxrad::Scene,
    /// The camera a user or the scene file set; `None` frames the scene's bounds.
    pub(crate) camera: Option<voxrad::Camera>,
    /// Whether the resolution was given (by the file or the user); otherwise a scene of
    /// solids is solved on their own lattice, as a scene file without one is.
    pub(crate) resolution_given: bool,
}

impl Scene {
    fn built(scene: voxrad::Scene) -> Scene {
        Scene {
            scene,
            camera: None,
            resolution_given: false,
        }
    }

    fn loaded(scene: voxrad::Scene) -> Scene {
        Scene {
            camera: Some(scene.camera.clone()),
            scene,
            resolution_given: true,
        }
    }

    /// The scene as it is solved: the camera and resolution decided.
    pub(crate) fn resolved(&self) -> voxrad::Scene {
        let mut scene = self.scene.clone();
        scene.camera = self.effective_camera();
        if !self.resolution_given {
            if let Some(native) = scene.native_resolution() {
                scene.settings.resolution = native.min(MAX_RESOLUTION);
            }
        }
        scene
    }

    fn effective_camera(&self) -> voxrad::Camera {
        self.camera.clone().unwrap_or_else(|| {
            let (min, max) = self.scene.bounds();
            voxrad::Camera::looking_at_box(min, max)
        })
    }

    /// The index of `material`: a `Material` (added unless the scene has it), the name of
    /// one of the scene's materials, or its index.
    fn material(&mut self, material: &Bound<'_, PyAny>) -> PyResult<u32> {
        if let Ok(m) = material.cast::<Material>() {
            return self.scene.intern_material(&m.get().0).map_err(to_py);
        }
        if let Ok(name) = material.cast::<PyString>() {
            let name = name.to_str()?;
            return self.scene.material_index(name).ok_or_else(|| {
                let known: Vec<&str> = self
                    .scene
                    .materials
                    .iter()
                    .map(|m| m.name.as_str())
                    .collect();
                PyValueError::new_err(format!(
                    "unknown material {name:?} (the scene's materials: {})",
                    if known.is_empty() {
                        "none".to_string()
                    } else {
                        known.join(", ")
                    }
                ))
            });
        }
        if let Ok(index) = material.extract::<i64>() {
            return match u32::try_from(index) {
                Ok(i) if (i as usize) < self.scene.materials.len() => Ok(i),
                _ => Err(PyValueError::new_err(format!(
                    "material {index} does not exist ({} materials)",
                    self.scene.materials.len()
                ))),
            };
        }
        Err(PyTypeError::new_err(format!(
            "material: expected a Material, a material's name or its index, got {}",
            material.get_type().name()?
        )))
    }

    /// Label → material index of a `{label: Material | name | index}` table.
    fn label_table(&mut self, materials: &Bound<'_, PyDict>) -> PyResult<HashMap<u16, u32>> {
        let mut table = HashMap::new();
        for (label, material) in materials.iter() {
            let l: i64 = label.extract().map_err(|_| {
                PyTypeError::new_err(format!(
                    "materials: keys must be labels (integers), got {label}"
                ))
            })?;
            let l = u16::try_from(l).ok().filter(|&l| l > 0).ok_or_else(|| {
                PyValueError::new_err(format!(
                    "materials: label {l}: must be 1 to 65535 (label 0 is empty)"
                ))
            })?;
            let m = self.material(&material)?;
            table.insert(l, m);
        }
        if table.is_empty() {
            return Err(PyValueError::new_err(
                "materials: map labels to materials, e.g. {1: Material(\"bone\", 0.6)}",
            ));
        }
        Ok(table)
    }

    fn add_labels_checked(
        &mut self,
        volume: &Bound<'_, PyAny>,
        materials: &Bound<'_, PyDict>,
        voxel_size: f64,
        origin: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        let (labels, dims) = label_volume(volume, "volume")?;
        let origin = match origin {
            Some(o) => vec3(o, "origin")?,
            None => DVec3::ZERO,
        };
        // Materials are interned into a copy: nothing changes on an error.
        let mut trial = self.clone();
        let table = trial.label_table(materials)?;
        let name = format!("volume {dims:?}");
        trial
            .scene
            .add_label_volume(&name, &labels, dims, voxel_size, origin, |l| {
                table.get(&l).copied()
            })
            .map_err(to_py)?;
        *self = trial;
        Ok(())
    }
}

/// A scene by built-in name (cornell, furnace, plates) or scene-file path, with settings
/// overridden. A missing file is a `FileNotFoundError`.
#[pyfunction]
#[pyo3(signature = (path_or_builtin, *, resolution = None, directions = None, bounces = None, conserve = None))]
pub(crate) fn load(
    py: Python<'_>,
    path_or_builtin: &Bound<'_, PyAny>,
    resolution: Option<i64>,
    directions: Option<i64>,
    bounces: Option<i64>,
    conserve: Option<bool>,
) -> PyResult<Scene> {
    guard(|| {
        let spec: String = match path_or_builtin.extract::<std::path::PathBuf>() {
            Ok(p) => p.to_string_lossy().into_owned(),
            Err(_) => {
                return Err(PyTypeError::new_err(
                    "load: expected a path or a built-in scene's name",
                ));
            }
        };
        let request = Request {
            resolution: count(resolution, "resolution", 1, MAX_RESOLUTION)?,
            directions: count(directions, "directions", 1, MAX_DIRECTIONS)?,
            bounces: count(bounces, "bounces", 0, MAX_BOUNCES)?,
            conserve: conserve.unwrap_or(false),
            ..Request::default()
        };
        let mut scene = match voxrad::Scene::load(&spec) {
            Ok(scene) => scene,
            Err(e) => {
                // The top-level file's absence is a file error in Python; a file it
                // names, and anything in it, stay errors of the scene (ValueError).
                if voxrad::Scene::builtin(&spec).is_none() {
                    if let Err(io) = std::fs::metadata(&spec) {
                        let errno = io.raw_os_error().unwrap_or(2);
                        return Err(PyOSError::new_err((errno, e.to_string())));
                    }
                }
                return Err(to_py(e));
            }
        };
        if conserve == Some(false) {
            scene.settings.conserve = false;
        }
        request.apply(&mut scene).map_err(to_py)?;
        warn(py, &scene.warnings)?;
        Ok(Scene::loaded(scene))
    })
}

/// The built-in scenes: name and one-line description.
#[pyfunction]
pub(crate) fn builtin_scenes() -> Vec<(&'static str, &'static str)> {
    voxrad::Scene::builtin_names().to_vec()
}

/// Each message as a Python `UserWarning`.
pub(crate) fn warn(py: Python<'_>, messages: &[String]) -> PyResult<()> {
    if messages.is_empty() {
        return Ok(());
    }
    let warnings = py.import("warnings")?;
    for m in messages {
        warnings.call_method1("warn", (m.as_str(),))?;
    }
    Ok(())
}

#[pymethods]
impl Scene {
    /// An empty scene; add materials and surfaces to it.
    #[new]
    #[pyo3(signature = (name = "scene"))]
    fn new(name: &str) -> Self {
        Scene::built(voxrad::Scene::new(name))
    }

    /// The same as `voxrad.load`.
    #[staticmethod]
    #[pyo3(signature = (path_or_builtin, *, resolution = None, directions = None, bounces = None, conserve = None))]
    fn load(
        py: Python<'_>,
        path_or_builtin: &Bound<'_, PyAny>,
        resolution: Option<i64>,
        directions: Option<i64>,
        bounces: Option<i64>,
        conserve: Option<bool>,
    ) -> PyResult<Scene> {
        load(
            py,
            path_or_builtin,
            resolution,
            directions,
            bounces,
            conserve,
        )
    }

    /// A scene from scene-file TOML text; `path` names it in messages and is the folder
    /// relative mesh and volume paths are read from (the current folder by default).
    #[staticmethod]
    #[pyo3(signature = (text, path = None))]
    fn from_toml(py: Python<'_>, text: &str, path: Option<std::path::PathBuf>) -> PyResult<Scene> {
        guard(|| {
            let path = path.unwrap_or_else(|| "<string>".into());
            let scene = voxrad::Scene::from_toml_str(text, &path).map_err(to_py)?;
            warn(py, &scene.warnings)?;
            Ok(Scene::loaded(scene))
        })
    }

    /// A scene of one triangle mesh: vertices (n, 3) and faces (m, 3) indices into them.
    #[staticmethod]
    #[pyo3(signature = (vertices, faces, material, *, two_sided = false, name = "triangles"))]
    fn from_triangles(
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        material: &Bound<'_, PyAny>,
        two_sided: bool,
        name: &str,
    ) -> PyResult<Scene> {
        let mut scene = Scene::built(voxrad::Scene::new(name));
        scene.add_mesh(vertices, faces, material, two_sided)?;
        Ok(scene)
    }

    /// A scene of one label volume (nx, ny, nz) of uint8 or uint16 labels, 0 empty, whose
    /// labels `materials` maps to materials; cells of `voxel_size`, the first's corner at
    /// `origin`. Labels not in `materials` are empty. It is solved on its own lattice
    /// unless a resolution is given.
    #[staticmethod]
    #[pyo3(signature = (volume, materials, *, voxel_size = 1.0, origin = None, name = "labels"))]
    fn from_labels(
        volume: &Bound<'_, PyAny>,
        materials: &Bound<'_, PyDict>,
        voxel_size: f64,
        origin: Option<&Bound<'_, PyAny>>,
        name: &str,
    ) -> PyResult<Scene> {
        let mut scene = Scene::built(voxrad::Scene::new(name));
        scene.add_labels_checked(volume, materials, voxel_size, origin)?;
        Ok(scene)
    }

    /// Add a material (reusing an equal one of its name); returns its index.
    fn add_material(&mut self, material: &Bound<'_, Material>) -> PyResult<u32> {
        self.scene.intern_material(&material.get().0).map_err(to_py)
    }

    /// Add one triangle, corners (3, 3), lit on the side from which they turn
    /// counter-clockwise (or on both).
    #[pyo3(signature = (corners, material, *, two_sided = false))]
    fn add_triangle(
        &mut self,
        corners: &Bound<'_, PyAny>,
        material: &Bound<'_, PyAny>,
        two_sided: bool,
    ) -> PyResult<()> {
        let c = float_rows::<3>(corners, "corners", Some(&[3, 3]))?;
        let vertices: Vec<DVec3> = c.into_iter().map(DVec3::from_array).collect();
        self.add_checked(&vertices, &[[0, 1, 2]], material, two_sided)
            .map(drop)
    }

    /// Add a planar convex quad, corners (4, 3) in order, as two triangles.
    #[pyo3(signature = (corners, material, *, two_sided = false))]
    fn add_quad(
        &mut self,
        corners: &Bound<'_, PyAny>,
        material: &Bound<'_, PyAny>,
        two_sided: bool,
    ) -> PyResult<()> {
        let c = float_rows::<3>(corners, "corners", Some(&[4, 3]))?;
        let vertices: Vec<DVec3> = c.into_iter().map(DVec3::from_array).collect();
        self.add_checked(&vertices, &[[0, 1, 2], [0, 2, 3]], material, two_sided)
            .map(drop)
    }

    /// Add the axis-aligned box min..max, each face lit on the outside.
    fn add_box(
        &mut self,
        min: &Bound<'_, PyAny>,
        max: &Bound<'_, PyAny>,
        material: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let (lo, hi) = (vec3(min, "min")?, vec3(max, "max")?);
        for p in [lo, hi] {
            voxrad::base::check::check_point(p)
                .map_err(|m| PyValueError::new_err(format!("add_box: corner {m}")))?;
        }
        if !(lo.cmplt(hi).all()) {
            return Err(PyValueError::new_err(format!(
                "add_box: min {lo} must be below max {hi} on every axis"
            )));
        }
        let m = self.material(material)?;
        self.scene.add_box(lo, hi, m);
        Ok(())
    }

    /// Add a triangle mesh: vertices (n, 3), faces (m, 3) indices into them. Faces of
    /// zero area are dropped; returns how many were added.
    #[pyo3(signature = (vertices, faces, material, *, two_sided = false))]
    fn add_mesh(
        &mut self,
        vertices: &Bound<'_, PyAny>,
        faces: &Bound<'_, PyAny>,
        material: &Bound<'_, PyAny>,
        two_sided: bool,
    ) -> PyResult<usize> {
        let v: Vec<DVec3> = float_rows::<3>(vertices, "vertices", None)?
            .into_iter()
            .map(DVec3::from_array)
            .collect();
        let f = index_rows(faces, "faces")?;
        self.add_checked(&v, &f, material, two_sided)
    }

    /// Add a label volume as a voxel solid (see `Scene.from_labels`).
    #[pyo3(signature = (volume, materials, *, voxel_size = 1.0, origin = None))]
    fn add_labels(
        &mut self,
        volume: &Bound<'_, PyAny>,
        materials: &Bound<'_, PyDict>,
        voxel_size: f64,
        origin: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<()> {
        self.add_labels_checked(volume, materials, voxel_size, origin)
    }

    /// The scene's name, for messages.
    #[getter]
    fn name(&self) -> &str {
        &self.scene.name
    }

    /// Every material, in index order.
    #[getter]
    fn materials(&self) -> Vec<Material> {
        self.scene.materials.iter().cloned().map(Material).collect()
    }

    /// How many triangles the scene has (quads are two, boxes twelve).
    #[getter]
    fn triangle_count(&self) -> usize {
        self.scene.triangles.len()
    }

    /// How many voxel solids (label volumes, .vox models) the scene has.
    #[getter]
    fn solid_count(&self) -> usize {
        self.scene.solids.len()
    }

    /// Axis-aligned bounds (min, max) of every surface.
    #[getter]
    fn bounds(&self) -> ((f64, f64, f64), (f64, f64, f64)) {
        let (lo, hi) = self.scene.bounds();
        (tuple(lo.to_array()), tuple(hi.to_array()))
    }

    /// What loading the scene fell back on.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.scene.warnings.clone()
    }

    /// Voxels along the longest side of the bounds (a scene of solids: their own lattice
    /// unless set).
    #[getter]
    fn resolution(&self) -> u32 {
        self.resolved().settings.resolution
    }

    #[setter]
    fn set_resolution(&mut self, value: i64) -> PyResult<()> {
        self.scene.settings.resolution =
            count(Some(value), "resolution", 1, MAX_RESOLUTION)?.unwrap_or(1);
        self.resolution_given = true;
        Ok(())
    }

    /// At least this many directions of the discrete sphere.
    #[getter]
    fn directions(&self) -> u32 {
        self.scene.settings.directions
    }

    #[setter]
    fn set_directions(&mut self, value: i64) -> PyResult<()> {
        self.scene.settings.directions =
            count(Some(value), "directions", 1, MAX_DIRECTIONS)?.unwrap_or(1);
        Ok(())
    }

    /// Bounces (Jacobi iterations).
    #[getter]
    fn bounces(&self) -> u32 {
        self.scene.settings.bounces
    }

    #[setter]
    fn set_bounces(&mut self, value: i64) -> PyResult<()> {
        self.scene.settings.bounces = count(Some(value), "bounces", 0, MAX_BOUNCES)?.unwrap_or(0);
        Ok(())
    }

    /// Whether energy is conserved exactly (Sinkhorn balancing).
    #[getter]
    fn conserve(&self) -> bool {
        self.scene.settings.conserve
    }

    #[setter]
    fn set_conserve(&mut self, value: bool) {
        self.scene.settings.conserve = value;
    }

    /// The sky, or None.
    #[getter]
    fn sky(&self) -> Option<Sky> {
        self.scene.sky.map(Sky)
    }

    #[setter]
    fn set_sky(&mut self, sky: Option<&Bound<'_, Sky>>) {
        self.scene.sky = sky.map(|s| s.get().0);
    }

    /// The sun, or None.
    #[getter]
    fn sun(&self) -> Option<Sun> {
        self.scene.sun.map(Sun)
    }

    #[setter]
    fn set_sun(&mut self, sun: Option<&Bound<'_, Sun>>) {
        self.scene.sun = sun.map(|s| s.get().0);
    }

    /// The camera images are drawn from: the scene file's or the one set, else one framing
    /// the scene's bounds. Setting None goes back to framing the bounds.
    #[getter]
    fn camera(&self) -> Camera {
        Camera(self.effective_camera())
    }

    #[setter]
    fn set_camera(&mut self, camera: Option<&Bound<'_, Camera>>) {
        self.camera = camera.map(|c| c.get().0.clone());
    }

    /// Voxelise and solve; see the package's documentation for each argument.
    #[pyo3(signature = (
        *, resolution = None, directions = None, bounces = None, tolerance = None,
        conserve = None, remainder = false, scheme = "direct", shadow_rays = 64,
        threads = None, progress = None, checkpoint = None, resume = None, cancel = None,
        max_memory = None, max_voxels = None, light_groups = false, ambient_occlusion = false,
        ao_distance = None, comm = None, later_directions = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn solve(
        slf: &Bound<'_, Self>,
        resolution: Option<i64>,
        directions: Option<i64>,
        bounces: Option<i64>,
        tolerance: Option<f64>,
        conserve: Option<bool>,
        remainder: bool,
        scheme: &str,
        shadow_rays: i64,
        threads: Option<i64>,
        progress: Option<Bound<'_, PyAny>>,
        checkpoint: Option<std::path::PathBuf>,
        resume: Option<std::path::PathBuf>,
        cancel: Option<Bound<'_, crate::solve::CancelToken>>,
        max_memory: Option<Bound<'_, PyAny>>,
        max_voxels: Option<i64>,
        light_groups: bool,
        ambient_occlusion: bool,
        ao_distance: Option<f64>,
        comm: Option<Bound<'_, PyAny>>,
        later_directions: Option<i64>,
    ) -> PyResult<crate::solution::Solution> {
        let args = crate::solve::SolveArgs {
            resolution,
            directions,
            bounces,
            tolerance,
            conserve,
            remainder,
            scheme,
            shadow_rays,
            threads,
            progress,
            checkpoint,
            resume,
            cancel,
            max_memory,
            max_voxels,
            light_groups,
            ambient_occlusion,
            ao_distance,
            comm,
            later_directions,
        };
        // Copied and let go: the scene stays usable (and mutable) during the solve.
        let scene = slf.borrow().clone();
        crate::solve::solve(slf.py(), scene, args)
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene({:?}: {} materials, {} triangles, {} solids)",
            self.scene.name,
            self.scene.materials.len(),
            self.scene.triangles.len(),
            self.scene.solids.len()
        )
    }
}

impl Scene {
    /// Add a mesh through the library's checked builder, the material resolved first
    /// (in a copy, so that a failed mesh adds no material either).
    fn add_checked(
        &mut self,
        vertices: &[DVec3],
        faces: &[[usize; 3]],
        material: &Bound<'_, PyAny>,
        two_sided: bool,
    ) -> PyResult<usize> {
        let before = self.scene.materials.len();
        let m = self.material(material)?;
        self.scene
            .add_mesh(vertices, faces, m, two_sided)
            .inspect_err(|_| self.scene.materials.truncate(before))
            .map_err(to_py)
    }
}

/// Whether `path` names a folder or has no extension: where `Solution.save` writes the
/// NumPy arrays.
pub(crate) fn is_folder(path: &Path) -> bool {
    path.is_dir() || path.extension().is_none()
}
