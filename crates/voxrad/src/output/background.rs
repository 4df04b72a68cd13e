//! What an image shows where a camera ray leaves the scene: the scene's sky by default,
//! one colour, or nothing (an alpha channel).

use glam::DVec3;

use crate::base::error::{Error, Result};
use crate::scene::Sky;

/// What an image shows where a camera ray escapes the scene without meeting a surface.
/// The unlit back of a one-sided surface is black whatever the background: it is a
/// surface, not a way out.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Background {
    /// The scene's sky, its radiance along the ray (black for a scene without one): an
    /// outdoor scene looks as lit as it is.
    #[default]
    Sky,
    /// One colour everywhere, linear radiance (W/(m² sr), RGB), drawn like any pixel:
    /// through the exposure and tone curve in the PNG, as is in the EXR.
    Colour([f32; 3]),
    /// Nothing: the image gets an alpha channel, the fraction of each pixel's samples
    /// that met a surface, and its colours are premultiplied by it.
    Transparent,
}

impl Background {
    /// `R,G,B` (linear radiance, each a finite number ≥ 0) or `transparent`; the error
    /// says what was expected.
    pub fn parse(s: &str) -> Result<Background> {
        if s.eq_ignore_ascii_case("transparent") {
            return Ok(Background::Transparent);
        }
        let bad = || {
            Error::input(format!(
                "--background: expected R,G,B (linear radiance, numbers >= 0) or \
                 `transparent`, got {s:?}"
            ))
        };
        let values: Vec<f32> = s
            .split(',')
            .map(|x| x.trim().parse::<f32>().map_err(|_| bad()))
            .collect::<Result<_>>()?;
        match values[..] {
            [r, g, b] if [r, g, b].iter().all(|x| x.is_finite() && *x >= 0.0) => {
                Ok(Background::Colour([r, g, b]))
            }
            _ => Err(bad()),
        }
    }

    /// The radiance seen along unit direction `dir` of a ray that escapes a scene lit by
    /// `sky`; `None` when the background is transparent.
    pub fn radiance(&self, sky: Option<&Sky>, dir: DVec3) -> Option<[f32; 3]> {
        match self {
            Background::Sky => Some(sky.map_or([0.0; 3], |s| s.radiance(dir))),
            Background::Colour(c) => Some(*c),
            Background::Transparent => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_colours_and_transparent() {
        assert_eq!(
            Background::parse("0.5, 1,2").unwrap(),
            Background::Colour([0.5, 1.0, 2.0])
        );
        assert_eq!(
            Background::parse("Transparent").unwrap(),
            Background::Transparent
        );
        for bad in ["", "1,2", "1,2,3,4", "-1,0,0", "nan,0,0", "red"] {
            let e = Background::parse(bad).unwrap_err();
            assert!(
                e.is_input() && e.to_string().contains("--background"),
                "{e}"
            );
        }
    }

    #[test]
    fn the_sky_is_seen_where_rays_escape() {
        let sky = Sky {
            zenith: [0.0, 0.0, 2.0],
            horizon: [1.0, 0.0, 0.0],
            up: DVec3::Z,
        };
        let bg = Background::Sky;
        assert_eq!(bg.radiance(Some(&sky), DVec3::Z), Some([0.0, 0.0, 2.0]));
        assert_eq!(bg.radiance(Some(&sky), DVec3::X), Some([1.0, 0.0, 0.0]));
        assert_eq!(bg.radiance(None, DVec3::Z), Some([0.0; 3]));
        assert_eq!(Background::Transparent.radiance(Some(&sky), DVec3::Z), None);
    }
}
