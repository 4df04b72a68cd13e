//! The values a scene is made of: materials, the sky, the sun and the camera, each
//! checked by the library's constructors as a scene file's are.

use glam::DVec3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::convert::{rgb, vec3};
use crate::to_py;

/// A vector or colour as the tuple Python shows.
pub(crate) fn tuple<T: Copy>(v: [T; 3]) -> (T, T, T) {
    (v[0], v[1], v[2])
}

/// A diffuse material: linear RGB reflectance in [0, 1) and emitted radiosity (exitance,
/// W/m²) per channel. A single number is a grey.
#[pyclass(frozen, eq, module = "voxrad")]
#[derive(Clone, PartialEq)]
pub(crate) struct Material(pub(crate) voxrad::Material);

#[pymethods]
impl Material {
    #[new]
    #[pyo3(signature = (name, reflectance, emission = None))]
    fn new(
        name: &str,
        reflectance: &Bound<'_, PyAny>,
        emission: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let reflectance = rgb(reflectance, "reflectance")?;
        let emission = match emission {
            Some(e) => rgb(e, "emission")?,
            None => [0.0; 3],
        };
        voxrad::Material::new(name, reflectance, emission)
            .map(Material)
            .map_err(to_py)
    }

    /// The name scenes refer to it by.
    #[getter]
    fn name(&self) -> &str {
        &self.0.name
    }

    /// Linear RGB diffuse reflectance.
    #[getter]
    fn reflectance(&self) -> (f32, f32, f32) {
        tuple(self.0.reflectance)
    }

    /// Emitted radiosity (exitance), W/m², linear RGB.
    #[getter]
    fn emission(&self) -> (f32, f32, f32) {
        tuple(self.0.emission)
    }

    fn __repr__(&self) -> String {
        format!(
            "Material({:?}, reflectance={:?}, emission={:?})",
            self.0.name,
            self.reflectance(),
            self.emission()
        )
    }
}

/// Light from outside the scene: radiance (W/(m² sr), linear RGB) blending from
/// `horizon` (and below) to `zenith` straight up. `Sky(radiance)` is uniform.
#[pyclass(frozen, eq, module = "voxrad")]
#[derive(Clone, PartialEq)]
pub(crate) struct Sky(pub(crate) voxrad::Sky);

#[pymethods]
impl Sky {
    #[new]
    #[pyo3(signature = (radiance = None, *, zenith = None, horizon = None, up = None))]
    fn new(
        radiance: Option<&Bound<'_, PyAny>>,
        zenith: Option<&Bound<'_, PyAny>>,
        horizon: Option<&Bound<'_, PyAny>>,
        up: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let up = match up {
            Some(u) => vec3(u, "up")?,
            None => DVec3::Y,
        };
        let (zenith, horizon) = match (radiance, zenith, horizon) {
            (Some(l), None, None) => {
                let l = rgb(l, "radiance")?;
                (l, l)
            }
            (None, Some(z), Some(h)) => (rgb(z, "zenith")?, rgb(h, "horizon")?),
            _ => {
                return Err(PyValueError::new_err(
                    "Sky: give either radiance (uniform) or both zenith and horizon",
                ));
            }
        };
        voxrad::Sky::new(zenith, horizon, up)
            .map(Sky)
            .map_err(to_py)
    }

    /// Radiance straight up, W/(m² sr), linear RGB.
    #[getter]
    fn zenith(&self) -> (f32, f32, f32) {
        tuple(self.0.zenith)
    }

    /// Radiance on the horizon and below it.
    #[getter]
    fn horizon(&self) -> (f32, f32, f32) {
        tuple(self.0.horizon)
    }

    /// Unit vector towards the zenith.
    #[getter]
    fn up(&self) -> (f64, f64, f64) {
        tuple(self.0.up.to_array())
    }

    fn __repr__(&self) -> String {
        format!(
            "Sky(zenith={:?}, horizon={:?}, up={:?})",
            self.zenith(),
            self.horizon(),
            self.up()
        )
    }
}

/// A directional light with exact hard shadows: `irradiance` (W/m², one number or linear
/// RGB) on a surface facing it, arriving from `direction` (towards the sun).
#[pyclass(frozen, eq, module = "voxrad")]
#[derive(Clone, PartialEq)]
pub(crate) struct Sun(pub(crate) voxrad::Sun);

#[pymethods]
impl Sun {
    #[new]
    fn new(direction: &Bound<'_, PyAny>, irradiance: &Bound<'_, PyAny>) -> PyResult<Self> {
        let direction = vec3(direction, "direction")?;
        let irradiance = rgb(irradiance, "irradiance")?;
        voxrad::Sun::new(direction, irradiance)
            .map(Sun)
            .map_err(to_py)
    }

    /// Unit vector from the scene towards the sun.
    #[getter]
    fn direction(&self) -> (f64, f64, f64) {
        tuple(self.0.direction.to_array())
    }

    /// Irradiance on a surface facing the sun, W/m², linear RGB.
    #[getter]
    fn irradiance(&self) -> (f32, f32, f32) {
        tuple(self.0.irradiance)
    }

    fn __repr__(&self) -> String {
        format!(
            "Sun(direction={:?}, irradiance={:?})",
            self.direction(),
            self.irradiance()
        )
    }
}

/// A pinhole camera: where it is, the point at the image's centre, which way is up, the
/// vertical field of view in degrees, and the image size in pixels.
#[pyclass(frozen, eq, module = "voxrad")]
#[derive(Clone, PartialEq)]
pub(crate) struct Camera(pub(crate) voxrad::Camera);

#[pymethods]
impl Camera {
    #[new]
    #[pyo3(signature = (position, look_at, *, up = None, fov = 40.0, width = 512, height = 512))]
    fn new(
        position: &Bound<'_, PyAny>,
        look_at: &Bound<'_, PyAny>,
        up: Option<&Bound<'_, PyAny>>,
        fov: f64,
        width: i64,
        height: i64,
    ) -> PyResult<Self> {
        let side = |v: i64| u32::try_from(v).unwrap_or(0);
        let camera = voxrad::Camera {
            position: vec3(position, "position")?,
            look_at: vec3(look_at, "look_at")?,
            up: match up {
                Some(u) => vec3(u, "up")?,
                None => DVec3::Y,
            },
            fov_deg: fov,
            width: side(width),
            height: side(height),
        };
        camera.check().map_err(to_py)?;
        Ok(Camera(camera))
    }

    /// Where the camera is.
    #[getter]
    fn position(&self) -> (f64, f64, f64) {
        tuple(self.0.position.to_array())
    }

    /// The point at the image's centre.
    #[getter]
    fn look_at(&self) -> (f64, f64, f64) {
        tuple(self.0.look_at.to_array())
    }

    /// Which way is up in the image.
    #[getter]
    fn up(&self) -> (f64, f64, f64) {
        tuple(self.0.up.to_array())
    }

    /// Vertical field of view, degrees.
    #[getter]
    fn fov(&self) -> f64 {
        self.0.fov_deg
    }

    /// Image width, pixels.
    #[getter]
    fn width(&self) -> u32 {
        self.0.width
    }

    /// Image height, pixels.
    #[getter]
    fn height(&self) -> u32 {
        self.0.height
    }

    fn __repr__(&self) -> String {
        format!(
            "Camera(position={:?}, look_at={:?}, up={:?}, fov={}, width={}, height={})",
            self.position(),
            self.look_at(),
            self.up(),
            self.0.fov_deg,
            self.0.width,
            self.0.height
        )
    }
}
