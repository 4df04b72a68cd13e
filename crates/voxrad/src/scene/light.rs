//! Light from outside the scene: a sky and a sun.

use glam::DVec3;

use crate::base::check::{check_direction, to_rgb};
use crate::base::error::{Error, Result};

/// Radiance of the sky, linear RGB, W/(m^2 sr): `horizon` on the horizon and below it,
/// blending linearly in the sine of the elevation to `zenith` straight up (`up`). A
/// uniform sky has `zenith == horizon`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sky {
    /// Radiance straight up, W/(m² sr), linear RGB.
    pub zenith: [f32; 3],
    /// Radiance on the horizon and below it.
    pub horizon: [f32; 3],
    /// Unit vector towards the zenith.
    pub up: DVec3,
}

impl Sky {
    /// A sky checked as a scene file's is: radiances `>= 0` per channel (finite), `up` a
    /// nonzero vector (made unit). The message names the field (`sky.zenith: ...`).
    pub fn new(zenith: [f64; 3], horizon: [f64; 3], up: DVec3) -> Result<Sky> {
        let field = |f: &'static str| move |m: String| Error::input(format!("sky.{f}: {m}"));
        Ok(Sky {
            zenith: to_rgb(zenith, true).map_err(field("zenith"))?,
            horizon: to_rgb(horizon, true).map_err(field("horizon"))?,
            up: check_direction(up).map_err(field("up"))?,
        })
    }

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
    /// Unit vector from the scene towards the sun.
    pub direction: DVec3,
    /// Irradiance on a surface facing the sun, W/m², linear RGB, colour included.
    pub irradiance: [f32; 3],
}

impl Sun {
    /// A sun checked as a scene file's is: `direction` (towards the sun) a nonzero vector
    /// (made unit), `irradiance` `>= 0` per channel (finite). The message names the field.
    pub fn new(direction: DVec3, irradiance: [f64; 3]) -> Result<Sun> {
        let field = |f: &'static str| move |m: String| Error::input(format!("sun.{f}: {m}"));
        Ok(Sun {
            direction: check_direction(direction).map_err(field("direction"))?,
            irradiance: to_rgb(irradiance, true).map_err(field("irradiance"))?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn skies_and_suns_are_checked() {
        let sky = Sky::new([1.0; 3], [0.5; 3], DVec3::new(0.0, 0.0, 3.0)).unwrap();
        assert_eq!(sky.up, DVec3::Z);
        assert_eq!(sky.radiance(DVec3::Z), [1.0; 3]);
        let err = Sky::new([-1.0, 0.0, 0.0], [0.0; 3], DVec3::Y).unwrap_err();
        assert!(err.to_string().starts_with("sky.zenith: "), "{err}");
        let err = Sky::new([1.0; 3], [1.0; 3], DVec3::ZERO).unwrap_err();
        assert_eq!(err.to_string(), "sky.up: must be a nonzero vector");
        let sun = Sun::new(DVec3::new(1.0, 1.0, 0.0), [100.0; 3]).unwrap();
        assert!((sun.direction.length() - 1.0).abs() < 1e-12);
        let err = Sun::new(DVec3::Y, [f64::INFINITY, 0.0, 0.0]).unwrap_err();
        assert!(err.to_string().starts_with("sun.irradiance: "), "{err}");
        assert!(Sun::new(DVec3::new(f64::NAN, 0.0, 0.0), [1.0; 3]).is_err());
    }
}
