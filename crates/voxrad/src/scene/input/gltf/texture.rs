//! Textures: decoded once each within the limits, sampled over a triangle.

use gltf::texture::WrappingMode;

use super::{MAX_IMAGE_BYTES, MAX_TEXTURE_SIDE, Reader, Texture};
use crate::base::error::Result;

impl Reader<'_> {
    /// The texture of a glTF texture's image, decoded once; its key in `textures`.
    pub(super) fn texture(&mut self, texture: gltf::Texture, what: &str) -> Result<usize> {
        let image = texture.source();
        let i = image.index();
        if self.textures.contains_key(&i) {
            return Ok(i);
        }
        let what = format!("{what}: image {i}");
        // The crate's `Image::source` unwraps these; validation does not check them.
        let json = self.doc.as_json().images.get(i);
        match json.map(|j| {
            (
                j.buffer_view.is_some(),
                j.uri.is_some(),
                j.mime_type.is_some(),
            )
        }) {
            Some((true, _, true)) | Some((false, true, _)) => {}
            _ => {
                return Err(self.err(format!(
                    "{what}: needs a uri, or a bufferView with a mimeType"
                )));
            }
        }
        let bytes: Vec<u8> = match image.source() {
            gltf::image::Source::View { view, .. } => {
                let data = self.buffers.get(view.buffer().index());
                let end = view.offset().checked_add(view.length());
                end.and_then(|e| data?.get(view.offset()..e))
                    .ok_or_else(|| self.err(format!("{what}: bufferView outside its buffer")))?
                    .to_vec()
            }
            gltf::image::Source::Uri { uri, .. } => self.fetch(uri, MAX_IMAGE_BYTES, &what)?,
        };
        let mut limits = image::Limits::default();
        limits.max_image_width = Some(MAX_TEXTURE_SIDE);
        limits.max_image_height = Some(MAX_TEXTURE_SIDE);
        limits.max_alloc = Some(MAX_IMAGE_BYTES.saturating_sub(self.texture_bytes));
        let mut decoder = image::ImageReader::new(std::io::Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| self.err(format!("{what}: {e}")))?;
        decoder.limits(limits);
        let decoded = decoder
            .decode()
            .map_err(|e| {
                self.err(format!(
                    "{what}: cannot decode (PNG and JPEG are read): {e}"
                ))
            })?
            .into_rgb8();
        let (width, height) = (decoded.width() as usize, decoded.height() as usize);
        self.texture_bytes += decoded.as_raw().len() as u64;
        if width == 0 || height == 0 {
            return Err(self.err(format!("{what}: empty image")));
        }
        self.textures.insert(
            i,
            Texture {
                width,
                height,
                rgb: decoded.into_raw(),
            },
        );
        Ok(i)
    }

    /// The linear colour of `tex` averaged over a triangle with these texture
    /// coordinates: nine samples, the centroids of its 3 x 3 subdivision.
    pub(super) fn average(
        &self,
        tex: &Texture,
        uv: [[f32; 2]; 3],
        ws: WrappingMode,
        wt: WrappingMode,
    ) -> [f32; 3] {
        const N: usize = 3;
        let mut sum = [0.0f32; 3];
        let mut count = 0.0f32;
        let mut sample = |a: f32, b: f32| {
            let at = |k: usize| (1.0 - a - b) * uv[0][k] + a * uv[1][k] + b * uv[2][k];
            let x = texel(wrap(at(0), ws), tex.width);
            let y = texel(wrap(at(1), wt), tex.height);
            let o = 3 * (y * tex.width + x);
            for (k, s) in sum.iter_mut().enumerate() {
                *s += self.srgb[tex.rgb[o + k] as usize];
            }
            count += 1.0;
        };
        let n = N as f32;
        for i in 0..N {
            for j in 0..N - i {
                sample((i as f32 + 1.0 / 3.0) / n, (j as f32 + 1.0 / 3.0) / n);
                if i + j + 1 < N {
                    sample((i as f32 + 2.0 / 3.0) / n, (j as f32 + 2.0 / 3.0) / n);
                }
            }
        }
        sum.map(|s| s / count)
    }
}

/// A texture coordinate brought into [0, 1] by a wrap mode (NaN counts as 0).
fn wrap(u: f32, mode: WrappingMode) -> f32 {
    let u = if u.is_finite() { u } else { 0.0 };
    match mode {
        WrappingMode::ClampToEdge => u.clamp(0.0, 1.0),
        WrappingMode::Repeat => u - u.floor(),
        WrappingMode::MirroredRepeat => {
            let t = u - 2.0 * (u / 2.0).floor();
            if t > 1.0 { 2.0 - t } else { t }
        }
    }
}

/// The texel holding coordinate `u` in [0, 1] of a row `size` texels long.
fn texel(u: f32, size: usize) -> usize {
    ((u * size as f32) as usize).min(size - 1)
}
