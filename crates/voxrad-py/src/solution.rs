//! A solved scene: its per-side arrays handed to NumPy without a copy, the dense grid,
//! statistics, images, probes and every export of the CLI.

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::DVec3;
use ndarray::{Array1, Array2, Array3, Array4, ArrayD, IxDyn};
use numpy::{IntoPyArray, PyArray, PyArray2, PyArrayDyn, PyArrayMethods};
use pyo3::exceptions::{PyImportError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use voxrad::base::colour::srgb_to_linear;
use voxrad::base::limits::{MAX_IMAGE_SIDE, MAX_PIXEL_SAMPLES};
use voxrad::output::display::{Display, ToneCurve};
use voxrad::output::falsecolour::FalseColourOptions;
use voxrad::output::render::DEFAULT_PIXEL_SAMPLES;
use voxrad::{ImageOptions, ImageSize, Look, Probe, SideArrays, SideField, Solved};

use crate::convert::{count, float_rows};
use crate::scene::{Scene, is_folder, warn};
use crate::values::Camera;
use crate::{check_output, guard, to_py};

/// A solved scene. Its arrays (one row per lit voxel side, as `--npy` writes them) are
/// read-only views of memory it owns: no copy is made, and each keeps it alive.
#[pyclass(frozen, module = "voxrad")]
pub(crate) struct Solution {
    solved: Solved,
    positions: Array2<f32>,
    normals: Array2<f32>,
    radiosity: Array2<f32>,
    irradiance: Array2<f32>,
    voxel_side: Array2<u32>,
    material: Array1<u32>,
    area: Array1<f32>,
    /// With light groups: their names, and each row's radiosity per group (n, G, 3).
    group_names: Vec<String>,
    group_radiosity: Array3<f32>,
    /// Seconds the whole `solve` call took, for `stats`.
    seconds: f64,
}

/// Rows of three (or two) as an (n, N) array, moved, not copied.
fn rows<T, const N: usize>(rows: Vec<[T; N]>) -> Array2<T> {
    let n = rows.len();
    Array2::from_shape_vec((n, N), rows.into_flattened()).expect("n rows of N make (n, N)")
}

impl Solution {
    pub(crate) fn new(solved: Solved, start: Instant) -> PyResult<Solution> {
        guard(|| {
            let SideArrays {
                positions,
                normals,
                radiosity,
                irradiance,
                voxel_side,
                material,
                area,
                group_names,
                group_radiosity,
            } = solved.arrays();
            let (n, g) = (positions.len(), group_names.len());
            let group_radiosity =
                Array3::from_shape_vec((n, g, 3), group_radiosity.into_flattened())
                    .expect("n rows of G groups of 3");
            Ok(Solution {
                positions: rows(positions),
                normals: rows(normals),
                radiosity: rows(radiosity),
                irradiance: rows(irradiance),
                voxel_side: rows(voxel_side),
                material: Array1::from_vec(material),
                area: Array1::from_vec(area),
                group_names,
                group_radiosity,
                solved,
                seconds: start.elapsed().as_secs_f64(),
            })
        })
    }
}

/// A read-only NumPy view of `array`, an array of the solution `owner`, whose base is the
/// solution: NumPy keeps it alive as long as the view lives.
fn view<'py, T: numpy::Element, D: ndarray::Dimension>(
    owner: &Bound<'py, Solution>,
    array: &ndarray::Array<T, D>,
) -> PyResult<Bound<'py, PyArray<T, D>>> {
    // SAFETY: `array` is a field of the frozen `Solution` that `owner` is: it is never
    // changed or moved while the solution lives, and the view holds the solution.
    let view = unsafe { PyArray::borrow_from_array(array, owner.clone().into_any()) };
    // Writing would change a solution its images and exports are made from.
    view.try_readwrite()
        .map_err(|e| PyValueError::new_err(e.to_string()))?
        .make_nonwriteable();
    Ok(view)
}

/// `probes`' radiosity and irradiance, (k, 3) each.
type ProbeArrays<'py> = (Bound<'py, PyArray2<f32>>, Bound<'py, PyArray2<f32>>);

/// How an image is drawn, from `render`'s and `save`'s arguments.
struct ImageArgs {
    camera: Option<voxrad::Camera>,
    options: ImageOptions,
    false_colour: Option<FalseColourOptions>,
}

#[allow(clippy::too_many_arguments)]
fn image_args(
    solved: &Solved,
    camera: Option<&Bound<'_, Camera>>,
    width: Option<i64>,
    height: Option<i64>,
    look: Option<&str>,
    samples: i64,
    false_color: bool,
    log_scale: bool,
    scale_max: Option<f32>,
) -> PyResult<ImageArgs> {
    let size = ImageSize {
        width: count(width, "width", 1, MAX_IMAGE_SIDE)?,
        height: count(height, "height", 1, MAX_IMAGE_SIDE)?,
    };
    let default = Look::default_for(solved.scene());
    let look = match look {
        None => default,
        Some("voxels") => Look::Voxels,
        Some("smooth") if default == Look::Smooth => Look::Smooth,
        Some("smooth") => {
            return Err(PyValueError::new_err(format!(
                "--look smooth: {} has voxel solids, which have no triangles to trace; \
                 use --look voxels",
                solved.scene().name
            )));
        }
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "--look: unknown look {other:?}: use smooth or voxels"
            )));
        }
    };
    if scale_max.is_some_and(|m| !(m.is_finite() && m > 0.0)) {
        return Err(PyValueError::new_err(
            "--scale-max: must be a positive number of W/m²",
        ));
    }
    Ok(ImageArgs {
        camera: camera.map(|c| c.get().0.clone()),
        options: ImageOptions {
            size,
            look,
            samples: count(Some(samples), "samples", 1, MAX_PIXEL_SAMPLES)?.unwrap_or(1),
            // The scene's sky where rays escape, as `voxrad render` draws it by default.
            background: Default::default(),
        },
        false_colour: false_color.then_some(FalseColourOptions {
            scale_max,
            log: log_scale,
        }),
    })
}

/// An exposure and tone curve, checked.
fn display(exposure: f32, tone_map: &str) -> PyResult<Display> {
    if !exposure.is_finite() {
        return Err(PyValueError::new_err("--exposure: must be a finite number"));
    }
    let curve: ToneCurve = tone_map
        .parse()
        .map_err(|e: String| PyValueError::new_err(format!("--tone-map: {e}")))?;
    Ok(Display::new(exposure, curve))
}

/// An image's pixels as an (height, width, 3) array.
fn pixels(width: u32, height: u32, pixels: Vec<[f32; 3]>) -> Array3<f32> {
    let shape = (height as usize, width as usize, 3);
    Array3::from_shape_vec(shape, pixels.into_flattened()).expect("width x height pixels")
}

#[pymethods]
impl Solution {
    /// Voxel centres, (n, 3) float32, scene units: one row per lit voxel side.
    #[getter]
    fn positions<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        view(slf, &slf.get().positions)
    }

    /// The side's unit normal, (n, 3) float32.
    #[getter]
    fn normals<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        view(slf, &slf.get().normals)
    }

    /// Radiosity B (exitance), W/m², linear RGB, (n, 3) float32.
    #[getter]
    fn radiosity<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        view(slf, &slf.get().radiosity)
    }

    /// Irradiance H, W/m², linear RGB, (n, 3) float32.
    #[getter]
    fn irradiance<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        view(slf, &slf.get().irradiance)
    }

    /// Voxel index and side (0 front, 1 back), (n, 2) uint32.
    #[getter]
    fn voxel_side<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyArray2<u32>>> {
        view(slf, &slf.get().voxel_side)
    }

    /// The side's material, an index into `scene.materials`, (n,) uint32.
    #[getter]
    fn material<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, numpy::PyArray1<u32>>> {
        view(slf, &slf.get().material)
    }

    /// The surface area each side carries, (n,) float32, scene units²: the weight for
    /// sums of power and averages over a surface.
    #[getter]
    fn area<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, numpy::PyArray1<f32>>> {
        view(slf, &slf.get().area)
    }

    /// The light groups kept apart by `solve(light_groups=True)`, in order (the scene's
    /// `[[lights]]`, then `emitters`, `sky`, `sun`); empty without.
    #[getter]
    fn light_groups(&self) -> Vec<String> {
        self.group_names.clone()
    }

    /// Each row's radiosity per light group, (n, G, 3) float32, G = `len(light_groups)`:
    /// the groups add up to `radiosity`, and `(group_radiosity * factors[:, None]).sum(1)`
    /// (factors (G, 3)) is the radiosity with each group's light so scaled.
    #[getter]
    fn group_radiosity<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, numpy::PyArray3<f32>>> {
        view(slf, &slf.get().group_radiosity)
    }

    /// The number of rows (lit voxel sides).
    fn __len__(&self) -> usize {
        self.positions.nrows()
    }

    /// Surface voxels.
    #[getter]
    fn voxel_count(&self) -> usize {
        self.solved.voxels().len()
    }

    /// Bounces computed.
    #[getter]
    fn bounces(&self) -> u32 {
        self.solved.solution().bounces()
    }

    /// Sphere directions used.
    #[getter]
    fn directions(&self) -> usize {
        self.solved.solution().directions()
    }

    /// Sphere directions of the light reflected twice or more (`later_directions=`), or None
    /// when every bounce used `directions`.
    #[getter]
    fn later_directions(&self) -> Option<usize> {
        self.solved.solution().later_directions()
    }

    /// Voxels along x, y and z: the shape of `dense`.
    #[getter]
    fn dims(&self) -> (u32, u32, u32) {
        let [x, y, z] = self.solved.voxels().grid().dims;
        (x, y, z)
    }

    /// World position of voxel (0, 0, 0)'s lowest corner.
    #[getter]
    fn origin(&self) -> (f64, f64, f64) {
        let o = self.solved.voxels().grid().origin;
        (o.x, o.y, o.z)
    }

    /// Edge of one voxel, scene units.
    #[getter]
    fn voxel_size(&self) -> f64 {
        self.solved.voxels().grid().voxel_size
    }

    /// The scene as solved (a copy): its materials, camera and settings.
    #[getter]
    fn scene(&self) -> Scene {
        let scene = self.solved.scene().clone();
        Scene {
            camera: Some(scene.camera.clone()),
            scene,
            resolution_given: true,
        }
    }

    /// What the solve fell back on.
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.solved.warnings().to_vec()
    }

    /// This solution relit without a new solve (it must come from
    /// `solve(light_groups=True)`): each group named in `scale` (a factor) or `tint` (R, G,
    /// B factors) scaled, each in `off` turned off; a new `Solution` whose arrays, images
    /// and exports show the changed lights, as `voxrad relight` writes them.
    #[pyo3(signature = (*, scale = None, tint = None, off = None))]
    fn relight(
        &self,
        py: Python<'_>,
        scale: Option<std::collections::HashMap<String, f32>>,
        tint: Option<std::collections::HashMap<String, [f32; 3]>>,
        off: Option<Vec<String>>,
    ) -> PyResult<Solution> {
        let start = Instant::now();
        let mut changes = voxrad::pipeline::Relight::new();
        // Sorted: the changes to one group multiply, and a fixed order rounds the same.
        let mut scales: Vec<_> = scale.unwrap_or_default().into_iter().collect();
        scales.sort_by(|a, b| a.0.cmp(&b.0));
        for (name, f) in scales {
            changes = changes.scale(&name, f);
        }
        let mut tints: Vec<_> = tint.unwrap_or_default().into_iter().collect();
        tints.sort_by(|a, b| a.0.cmp(&b.0));
        for (name, rgb) in tints {
            changes = changes.tint(&name, rgb);
        }
        for name in off.unwrap_or_default() {
            changes = changes.off(&name);
        }
        let relit = py.detach(|| self.solved.relit(&changes)).map_err(to_py)?;
        Solution::new(relit, start)
    }

    /// The run's statistics, with the keys of the CLI's `--stats` JSON.
    #[getter]
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let stats = self.solved.stats(self.seconds, None);
        let json = guard(|| {
            serde_json::to_string(&stats).map_err(|e| PyValueError::new_err(e.to_string()))
        })?;
        py.import("json")?.call_method1("loads", (json,))
    }

    /// `field` ("radiosity", "irradiance" or "normals") of side `side` (0 front, 1 back)
    /// on the whole voxel grid, (nx, ny, nz, 3) float32, NaN where there is no surface.
    #[pyo3(signature = (field = "radiosity", side = 0))]
    fn dense<'py>(
        &self,
        py: Python<'py>,
        field: &str,
        side: i64,
    ) -> PyResult<Bound<'py, numpy::PyArray4<f32>>> {
        let field = SideField::from_name(field).map_err(to_py)?;
        let side = usize::try_from(side).unwrap_or(usize::MAX);
        let grid = py.detach(|| guard(|| self.solved.dense(field, side).map_err(to_py)))?;
        let [x, y, z] = grid.dims.map(|d| d as usize);
        let array = Array4::from_shape_vec((x, y, z, 3), grid.values.into_flattened())
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(array.into_pyarray(py))
    }

    /// An image of the lit scene, (height, width, 3) float32 linear radiance (see the
    /// package's documentation for each argument).
    #[pyo3(signature = (
        camera = None, *, width = None, height = None, look = None, samples = DEFAULT_PIXEL_SAMPLES as i64,
        tone_map = None, exposure = None, false_color = false, log_scale = false, scale_max = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        camera: Option<&Bound<'_, Camera>>,
        width: Option<i64>,
        height: Option<i64>,
        look: Option<&str>,
        samples: i64,
        tone_map: Option<&str>,
        exposure: Option<f32>,
        false_color: bool,
        log_scale: bool,
        scale_max: Option<f32>,
    ) -> PyResult<Bound<'py, numpy::PyArray3<f32>>> {
        let args = image_args(
            &self.solved,
            camera,
            width,
            height,
            look,
            samples,
            false_color,
            log_scale,
            scale_max,
        )?;
        let shown = match (tone_map, exposure) {
            (None, None) => None,
            (t, e) => Some(display(e.unwrap_or(0.0), t.unwrap_or("clamp"))?),
        };
        if false_color && shown.is_some() {
            return Err(PyValueError::new_err(
                "false_color: its colours are a scale of irradiance; no tone_map or exposure",
            ));
        }
        let image = py.detach(|| {
            guard(|| {
                let camera = args.camera.as_ref();
                if let Some(fc) = &args.false_colour {
                    let (_, picture) = self.solved.false_colour(camera, &args.options.size, fc);
                    // Decoded, so that to_srgb8 gives back the picture's own bytes.
                    let linear = picture
                        .rgb
                        .chunks_exact(3)
                        .map(|c| [0, 1, 2].map(|k| srgb_to_linear(c[k])))
                        .collect();
                    return Ok(pixels(picture.width, picture.height, linear));
                }
                let mut image = self.solved.render(camera, &args.options);
                if let Some(d) = shown {
                    for p in &mut image.pixels {
                        *p = d.linear(*p);
                    }
                }
                Ok(pixels(image.width, image.height, image.pixels))
            })
        })?;
        Ok(image.into_pyarray(py))
    }

    /// Write an export chosen by `path`'s extension: `.ply`, `.vox`, `.glb`, `.gltf` (the
    /// lit voxels, or with `baked` the scene's triangles with the radiosity baked in),
    /// `.png`, `.exr` (an image), `.json` (the statistics), or a folder (no extension) of
    /// `.npy` files.
    #[pyo3(signature = (
        path, *, baked = false, ascii = false, exposure = 0.0, tone_map = "clamp", camera = None,
        width = None, height = None, look = None, samples = DEFAULT_PIXEL_SAMPLES as i64,
        false_color = false, log_scale = false, scale_max = None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn save(
        &self,
        py: Python<'_>,
        path: PathBuf,
        baked: bool,
        ascii: bool,
        exposure: f32,
        tone_map: &str,
        camera: Option<&Bound<'_, Camera>>,
        width: Option<i64>,
        height: Option<i64>,
        look: Option<&str>,
        samples: i64,
        false_color: bool,
        log_scale: bool,
        scale_max: Option<f32>,
    ) -> PyResult<()> {
        let display = display(exposure, tone_map)?;
        let image = image_args(
            &self.solved,
            camera,
            width,
            height,
            look,
            samples,
            false_color,
            log_scale,
            scale_max,
        )?;
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        let solved = &self.solved;
        let unmatched = py.detach(|| {
            guard(|| {
                let result = match ext.as_deref() {
                    _ if is_folder(&path) => {
                        check_folder(&path)?;
                        voxrad::base::files::write_group(|| solved.write_npy(&path)).map(|()| None)
                    }
                    Some("ply" | "glb" | "gltf") if baked => {
                        check_output(&path)?;
                        solved.write_baked_mesh(&path, &display).map(Some)
                    }
                    Some("ply" | "vox" | "glb" | "gltf") => {
                        check_output(&path)?;
                        solved.write_voxels(&path, ascii, &display).map(|()| None)
                    }
                    Some(ext @ ("png" | "exr")) => {
                        check_output(&path)?;
                        save_image(solved, &path, ext == "png", &image, &display).map(|()| None)
                    }
                    Some("json") => {
                        check_output(&path)?;
                        let stats = solved.stats(self.seconds, None);
                        voxrad::output::stats::write_stats(&path, &stats).map(|()| None)
                    }
                    _ => Err(voxrad::Error::input(format!(
                        "{}: unknown output format: use .ply, .vox, .glb, .gltf, .png, .exr, \
                         .json, or a folder (no extension) for the .npy arrays",
                        path.display()
                    ))),
                };
                result.map_err(to_py)
            })
        })?;
        if let Some((missed, of)) = unmatched.filter(|(missed, _)| *missed > 0) {
            warn(
                py,
                &[format!(
                    "{}: {missed} of {of} vertices found no voxel of their surface and are black",
                    path.display()
                )],
            )?;
        }
        Ok(())
    }

    /// Radiosity and irradiance at points on the surfaces, each read on the side its
    /// normal points to: two (k, 3) float32 arrays, NaN where no surface facing the
    /// normal lies within a voxel of the point.
    fn probes<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        normals: &Bound<'py, PyAny>,
    ) -> PyResult<ProbeArrays<'py>> {
        let points = float_rows::<3>(points, "points", None)?;
        let normals = float_rows::<3>(normals, "normals", None)?;
        if points.len() != normals.len() {
            return Err(PyValueError::new_err(format!(
                "points and normals: {} points but {} normals",
                points.len(),
                normals.len()
            )));
        }
        let probes = points
            .iter()
            .zip(&normals)
            .enumerate()
            .map(|(i, (p, n))| {
                let normal = DVec3::from_array(*n).try_normalize().ok_or_else(|| {
                    PyValueError::new_err(format!("normals[{i}]: is zero: {n:?}"))
                })?;
                Ok(Probe {
                    name: format!("probe {i}"),
                    point: DVec3::from_array(*p),
                    normal,
                })
            })
            .collect::<PyResult<Vec<Probe>>>()?;
        let values = py.detach(|| guard(|| Ok(self.solved.probes(&probes))))?;
        let nan = [f32::NAN; 3];
        let b = values
            .iter()
            .map(|v| v.map_or(nan, |v| v.radiosity))
            .collect();
        let h = values
            .iter()
            .map(|v| v.map_or(nan, |v| v.irradiance))
            .collect();
        Ok((rows(b).into_pyarray(py), rows(h).into_pyarray(py)))
    }

    /// A `pyvista.PolyData` point cloud of the voxel centres with the normals,
    /// radiosity, irradiance, material and area attached (copies); an ImportError without
    /// PyVista.
    fn to_pyvista<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyAny>> {
        let py = slf.py();
        let pyvista = py.import("pyvista").map_err(|e| {
            PyImportError::new_err(format!(
                "Solution.to_pyvista needs PyVista, which is not installed \
                 (pip install pyvista): {e}"
            ))
        })?;
        let numpy = py.import("numpy")?;
        let copy = |a: Bound<'py, PyAny>| numpy.call_method1("array", (a,));
        let cloud = pyvista
            .getattr("PolyData")?
            .call1((copy(Solution::positions(slf)?.into_any())?,))?;
        let data = cloud.getattr("point_data")?;
        data.set_item("normals", copy(Solution::normals(slf)?.into_any())?)?;
        data.set_item("radiosity", copy(Solution::radiosity(slf)?.into_any())?)?;
        data.set_item("irradiance", copy(Solution::irradiance(slf)?.into_any())?)?;
        data.set_item("material", copy(Solution::material(slf)?.into_any())?)?;
        data.set_item("area", copy(Solution::area(slf)?.into_any())?)?;
        Ok(cloud)
    }

    fn __repr__(&self) -> String {
        format!(
            "Solution({:?}: {} voxels, {} sides, {} directions, {} bounces)",
            self.solved.scene().name,
            self.solved.voxels().len(),
            self.positions.nrows(),
            self.directions(),
            self.bounces()
        )
    }
}

/// The folder `save` writes the arrays into: it exists or its parent does.
fn check_folder(dir: &Path) -> PyResult<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(pyo3::exceptions::PyOSError::new_err((
            20, // ENOTDIR: NotADirectoryError
            format!("{}: exists and is not a directory", dir.display()),
        )));
    }
    if dir.is_dir() {
        return Ok(());
    }
    check_output(dir)
}

/// Draw and write a PNG (8-bit sRGB through `display`, or the false-colour picture) or
/// an EXR (linear: radiance, or the irradiance a false-colour picture shows).
fn save_image(
    solved: &Solved,
    path: &Path,
    png: bool,
    args: &ImageArgs,
    display: &Display,
) -> voxrad::Result<()> {
    let camera = args.camera.as_ref();
    use voxrad::output::image_files::{write_exr, write_png, write_png_rgb8};
    match (&args.false_colour, png) {
        (Some(fc), true) => {
            let (_, picture) = solved.false_colour(camera, &args.options.size, fc);
            write_png_rgb8(path, picture.width, picture.height, &picture.rgb)
        }
        (Some(fc), false) => {
            let (irradiance, _) = solved.false_colour(camera, &args.options.size, fc);
            write_exr(path, &irradiance)
        }
        (None, true) => write_png(path, &solved.render(camera, &args.options), display),
        (None, false) => write_exr(path, &solved.render(camera, &args.options)),
    }
}

/// An image of linear values (any shape (..., 3), e.g. `render`'s) as 8-bit sRGB, uint8 of
/// the same shape, through an exposure (stops) and a tone curve (clamp, reinhard, aces).
#[pyfunction]
#[pyo3(signature = (image, *, exposure = 0.0, tone_map = "clamp"))]
pub(crate) fn to_srgb8<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    exposure: f32,
    tone_map: &str,
) -> PyResult<Bound<'py, PyArrayDyn<u8>>> {
    let display = display(exposure, tone_map)?;
    let numpy = py.import("numpy")?;
    let array = numpy.call_method1("asarray", (image,))?;
    let kind: String = array.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        return Err(PyTypeError::new_err(format!(
            "image: must be real numbers, got an array of {}",
            array.getattr("dtype")?.str()?
        )));
    }
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    if shape.last() != Some(&3) {
        return Err(PyValueError::new_err(format!(
            "image: must have shape (..., 3), got {shape:?}"
        )));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float32")?;
    let floats = numpy
        .call_method("ascontiguousarray", (array,), Some(&kwargs))?
        .cast_into::<PyArrayDyn<f32>>()?;
    let readonly = floats.readonly();
    let values = readonly.as_slice()?;
    // With the GIL held: the array may be the caller's own, which another thread could
    // write to while it is read.
    let bytes: Vec<u8> = values
        .chunks_exact(3)
        .flat_map(|p| display.srgb8([p[0], p[1], p[2]]))
        .collect();
    let out = ArrayD::from_shape_vec(IxDyn(&shape), bytes)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(out.into_pyarray(py))
}
