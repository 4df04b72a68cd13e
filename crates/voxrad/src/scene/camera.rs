//! The pinhole camera an image is drawn from.

use glam::DVec3;

use crate::base::check::check_point;
use crate::base::error::{Error, Result};
use crate::base::limits::MAX_IMAGE_SIDE;

/// A pinhole camera.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    /// Where the camera is, world coordinates.
    pub position: DVec3,
    /// The point at the image's centre.
    pub look_at: DVec3,
    /// Which way is up in the image (need not be square to the view).
    pub up: DVec3,
    /// Vertical field of view, degrees.
    pub fov_deg: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl Camera {
    /// The default camera: 40 degrees vertical field of view, 512 x 512, on the -z
    /// side of the box `min..max`, looking at its centre along +z, far enough back
    /// for the box's x-y extent to fit the view.
    pub fn looking_at_box(min: DVec3, max: DVec3) -> Camera {
        Camera::framing(min, max, 40.0)
    }

    /// Checks the camera as a scene file's is: finite points, a field of view in
    /// `(0, 180)` degrees, an image side from 1 to [`MAX_IMAGE_SIDE`], a view direction,
    /// and an up vector not along it. The message names the field (`camera.up: ...`).
    pub fn check(&self) -> Result<()> {
        let bad = |f: &str, m: &str| Err(Error::input(format!("camera.{f}: {m}")));
        for (f, p) in [
            ("position", self.position),
            ("look_at", self.look_at),
            ("up", self.up),
        ] {
            if let Err(m) = check_point(p) {
                return bad(f, &m);
            }
        }
        if !(self.fov_deg.is_finite() && self.fov_deg > 0.0 && self.fov_deg < 180.0) {
            return bad(
                "fov",
                &format!("must be in (0, 180) degrees, got {}", self.fov_deg),
            );
        }
        for (f, side) in [("width", self.width), ("height", self.height)] {
            if !(1..=MAX_IMAGE_SIDE).contains(&side) {
                return bad(
                    f,
                    &format!("must be between 1 and {MAX_IMAGE_SIDE}, got {side}"),
                );
            }
        }
        check_camera(self).map_err(|(f, m)| Error::input(format!("{f}: {m}")))
    }

    pub(crate) fn framing(min: DVec3, max: DVec3, fov_deg: f64) -> Camera {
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

/// A camera must have a view direction and an up vector not along it.
pub(crate) fn check_camera(c: &Camera) -> std::result::Result<(), (&'static str, &'static str)> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cameras_are_checked() {
        let good = Camera::looking_at_box(DVec3::ZERO, DVec3::ONE);
        assert!(good.check().is_ok());
        let with = |f: &dyn Fn(&mut Camera)| {
            let mut c = good.clone();
            f(&mut c);
            c.check().unwrap_err().to_string()
        };
        assert!(with(&|c| c.fov_deg = 180.0).starts_with("camera.fov: "));
        assert!(with(&|c| c.width = 0).starts_with("camera.width: "));
        assert!(with(&|c| c.look_at = c.position).starts_with("camera.look_at: "));
        assert!(with(&|c| c.up = DVec3::Z).starts_with("camera.up: "));
        assert!(with(&|c| c.position.x = f64::NAN).starts_with("camera.position: "));
    }
}
