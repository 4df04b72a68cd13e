//! Light from outside the scene: a sky and a sun.

use glam::DVec3;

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
