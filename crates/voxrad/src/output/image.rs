//! Images: linear radiance per pixel, their size, and their 8-bit display colours.

use crate::output::display::Display;
use crate::scene::Camera;

/// A linear-radiance RGB image, row-major from the top row.
#[derive(Clone, Debug, PartialEq)]
pub struct Image {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `width * height` pixels; pixel `(x, y)` is at `y * width + x`.
    pub pixels: Vec<[f32; 3]>,
    /// With a transparent background, each pixel's coverage in `[0, 1]` (the share of its
    /// samples that met a surface), by which `pixels` are premultiplied; `None` for an
    /// opaque image.
    pub alpha: Option<Vec<f32>>,
}

/// Overrides of the camera's image size.
///
/// With only one of the two given, the other follows the camera's aspect ratio, so
/// `--width 400` on an 800x600 camera gives 400x300 rather than a stretched image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ImageSize {
    /// Width in pixels, instead of the camera's.
    pub width: Option<u32>,
    /// Height in pixels, instead of the camera's.
    pub height: Option<u32>,
}

impl ImageSize {
    /// The image size for `camera` with these overrides.
    pub fn size(&self, camera: &Camera) -> (u32, u32) {
        let aspect = f64::from(camera.width.max(1)) / f64::from(camera.height.max(1));
        match (self.width, self.height) {
            (Some(w), Some(h)) => (w, h),
            (Some(w), None) => (w, ((f64::from(w) / aspect).round() as u32).max(1)),
            (None, Some(h)) => (((f64::from(h) * aspect).round() as u32).max(1), h),
            (None, None) => (camera.width, camera.height),
        }
    }
}

/// The image as 8-bit sRGB, `RGBRGB...` row-major from the top, for PNG output: each
/// pixel through [`Display::srgb8`].
pub fn to_srgb8(image: &Image, display: &Display) -> Vec<u8> {
    image
        .pixels
        .iter()
        .flat_map(|&p| display.srgb8(p))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::output::display::ToneCurve;
    use glam::DVec3;

    fn camera(position: DVec3, look_at: DVec3, width: u32, height: u32) -> Camera {
        Camera {
            position,
            look_at,
            up: DVec3::Y,
            fov_deg: 40.0,
            width,
            height,
        }
    }

    #[test]
    fn size_overrides_keep_aspect() {
        let cam = camera(DVec3::ZERO, DVec3::Z, 800, 600);
        let size = |width, height| ImageSize { width, height }.size(&cam);
        assert_eq!(size(None, None), (800, 600));
        assert_eq!(size(Some(400), None), (400, 300));
        assert_eq!(size(None, Some(60)), (80, 60));
        assert_eq!(size(Some(10), Some(10)), (10, 10));
    }

    #[test]
    fn tone_mapping_scales_and_clamps() {
        let img = Image {
            width: 2,
            height: 1,
            pixels: vec![[0.0, 0.5, 1.0], [0.25, 4.0, f32::INFINITY]],
            alpha: None,
        };
        let clamp = |ev| to_srgb8(&img, &Display::clamp(ev));
        assert_eq!(clamp(0.0), vec![0, 188, 255, 137, 255, 255]);
        // +1 EV doubles: 0.25 -> 0.5.
        assert_eq!(clamp(1.0)[3], 188);
        let aces = to_srgb8(&img, &Display::new(0.0, ToneCurve::Aces));
        assert_eq!(aces[0], 0);
        assert_ne!(aces, clamp(0.0));
    }
}
