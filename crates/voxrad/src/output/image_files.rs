//! Images to files: 8-bit sRGB PNG for viewing, linear OpenEXR for HDR tools.

use std::io::Cursor;
use std::path::Path;

use crate::base::error::{Error, Result};
use crate::base::files::write_atomic;
use crate::output::display::Display;
use crate::output::image::{Image, to_srgb8};

/// Write `image` as an 8-bit sRGB PNG, shown through `display` (exposure, tone curve);
/// with an alpha channel (a transparent background), as RGBA with straight alpha: each
/// colour is the mean of the samples that met a surface.
pub fn write_png(path: &Path, image: &Image, display: &Display) -> Result<()> {
    let Some(alpha) = &image.alpha else {
        return write_png_rgb8(path, image.width, image.height, &to_srgb8(image, display));
    };
    let rgba: Vec<u8> = image
        .pixels
        .iter()
        .zip(alpha)
        .flat_map(|(p, &a)| {
            let straight = if a > 0.0 { p.map(|c| c / a) } else { [0.0; 3] };
            let [r, g, b] = display.srgb8(straight);
            [r, g, b, crate::base::colour::to_8bit([a; 3])[0]]
        })
        .collect();
    encode_png(
        path,
        image.width,
        image.height,
        &rgba,
        image::ExtendedColorType::Rgba8,
    )
}

/// Write `rgb` (`RGBRGB...` 8-bit sRGB, row-major from the top) as a PNG.
pub fn write_png_rgb8(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<()> {
    encode_png(path, width, height, rgb, image::ExtendedColorType::Rgb8)
}

fn encode_png(
    path: &Path,
    width: u32,
    height: u32,
    bytes: &[u8],
    colour: image::ExtendedColorType,
) -> Result<()> {
    use image::ImageEncoder;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(bytes, width, height, colour)
        .map_err(|e| Error::Other(format!("{}: PNG encoding failed: {e}", path.display())))?;
    write_atomic(path, |w| w.write_all(&png))
}

/// Write `image` as an OpenEXR file of linear RGB `f32` radiance, for HDR viewing or
/// re-exposure without re-solving; with an alpha channel, as RGBA with the colours
/// premultiplied by it, OpenEXR's convention.
pub fn write_exr(path: &Path, image: &Image) -> Result<()> {
    use exr::prelude::{Image as ExrImage, SpecificChannels, Vec2, WritableImage};
    let (w, h) = (image.width as usize, image.height as usize);
    if image.pixels.len() != w * h || image.alpha.as_ref().is_some_and(|a| a.len() != w * h) {
        return Err(Error::Other(format!(
            "{}: image has {} pixels, expected {w} x {h}",
            path.display(),
            image.pixels.len()
        )));
    }
    let failed = |e: exr::error::Error| {
        Error::Other(format!("{}: EXR encoding failed: {e}", path.display()))
    };
    let mut exr = Cursor::new(Vec::new());
    // Compressed on one thread: parallel blocks land in the file in whatever order they
    // finish, so two runs would write different bytes for the same image.
    match &image.alpha {
        None => {
            let channels = SpecificChannels::rgb(|Vec2(x, y): Vec2<usize>| {
                let [r, g, b] = image.pixels[y * w + x];
                (r, g, b)
            });
            ExrImage::from_channels((w, h), channels)
                .write()
                .non_parallel()
                .to_buffered(&mut exr)
                .map_err(failed)?;
        }
        Some(alpha) => {
            let channels = SpecificChannels::rgba(|Vec2(x, y): Vec2<usize>| {
                let [r, g, b] = image.pixels[y * w + x];
                (r, g, b, alpha[y * w + x])
            });
            ExrImage::from_channels((w, h), channels)
                .write()
                .non_parallel()
                .to_buffered(&mut exr)
                .map_err(failed)?;
        }
    }
    write_atomic(path, |w| w.write_all(exr.get_ref()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gradient() -> Image {
        let (width, height) = (5, 3);
        let pixels = (0..width * height)
            .map(|i| [i as f32 / 15.0, 0.5, if i % 2 == 0 { 2.0 } else { 0.0 }])
            .collect();
        Image {
            width,
            height,
            pixels,
            alpha: None,
        }
    }

    #[test]
    fn png_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("img.png");
        let img = gradient();
        write_png(&path, &img, &Display::default()).unwrap();
        let back = image::open(&path).unwrap().into_rgb8();
        assert_eq!(back.dimensions(), (5, 3));
        assert_eq!(back.into_raw(), to_srgb8(&img, &Display::default()));
    }

    #[test]
    fn exr_round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("img.exr");
        let img = gradient();
        write_exr(&path, &img).unwrap();
        let back = exr::prelude::read_first_rgba_layer_from_file(
            &path,
            |res, _| vec![[0.0f32; 3]; res.width() * res.height()],
            move |px: &mut Vec<[f32; 3]>, pos, (r, g, b, _a): (f32, f32, f32, f32)| {
                px[pos.y() * 5 + pos.x()] = [r, g, b];
            },
        )
        .unwrap();
        let size = back.layer_data.size;
        assert_eq!((size.width(), size.height()), (5, 3));
        assert_eq!(back.layer_data.channel_data.pixels, img.pixels);
    }

    #[test]
    fn exr_bytes_do_not_depend_on_the_threads() {
        // Many blocks of scanlines: compressed in parallel, they came out in any order.
        let (width, height) = (64u32, 512u32);
        let image = Image {
            width,
            height,
            pixels: (0..width * height)
                .map(|i| [i as f32, (i % 7) as f32, (i % 13) as f32 * 0.5])
                .collect(),
            alpha: None,
        };
        let dir = tempfile::tempdir().unwrap();
        let first = dir.path().join("first.exr");
        write_exr(&first, &image).unwrap();
        let expected = std::fs::read(&first).unwrap();
        for k in 0..8 {
            let again = dir.path().join(format!("again{k}.exr"));
            write_exr(&again, &image).unwrap();
            assert!(
                std::fs::read(&again).unwrap() == expected,
                "write {k} differs"
            );
        }
    }
}
