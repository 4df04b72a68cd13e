//! Camera rays: the camera's frame scaled so that image points map to ray directions.

use glam::DVec3;

use crate::scene::Camera;

/// The camera's orthonormal frame, scaled so that pixel centres map to ray directions.
pub(crate) struct CameraBasis {
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    width: f64,
    height: f64,
}

impl CameraBasis {
    pub(crate) fn new(camera: &Camera, width: u32, height: u32) -> Option<Self> {
        let forward = (camera.look_at - camera.position).try_normalize()?;
        let right = forward.cross(camera.up).try_normalize()?;
        let up = right.cross(forward);
        let half_height = (camera.fov_deg.to_radians() * 0.5).tan();
        if !half_height.is_finite() || half_height <= 0.0 || width == 0 || height == 0 {
            return None;
        }
        let aspect = f64::from(width) / f64::from(height);
        Some(CameraBasis {
            forward,
            right: right * half_height * aspect,
            up: up * half_height,
            width: f64::from(width),
            height: f64::from(height),
        })
    }

    /// Unit direction of the ray through the centre of pixel `(x, y)` (y down from the top).
    pub(crate) fn ray(&self, x: u32, y: u32) -> DVec3 {
        self.ray_through(f64::from(x) + 0.5, f64::from(y) + 0.5)
    }

    /// Unit direction of the ray through image point `(px, py)`, in pixels from the
    /// top-left corner: sub-pixel positions for anti-aliasing.
    pub(crate) fn ray_through(&self, px: f64, py: f64) -> DVec3 {
        let sx = 2.0 * px / self.width - 1.0;
        let sy = 1.0 - 2.0 * py / self.height;
        (self.forward + sx * self.right + sy * self.up).normalize()
    }
}
