//! Relighting: how a solve's light groups, kept in its checkpoint, are scaled and tinted
//! (see [`relight`](super::relight) for the run). Radiosity is linear in the emission for a fixed geometry and fixed reflectances, so only the
//! strength and colour of each group can change: moving a light, turning the sun, or
//! changing a reflectance needs a new solve.

use crate::base::error::{Error, Result};
use crate::scene::{LightGroups, Scene};

/// How to change a solve's light groups: per group, a factor a channel. Changes to one
/// group multiply.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Relight {
    changes: Vec<(String, [f32; 3])>,
}

impl Relight {
    /// No change: the solution as solved.
    pub fn new() -> Relight {
        Relight::default()
    }

    /// Multiply group `name`'s light by `factor` (`--scale NAME=F`).
    pub fn scale(mut self, name: &str, factor: f32) -> Relight {
        self.changes.push((name.to_string(), [factor; 3]));
        self
    }

    /// Multiply group `name`'s light per channel by `rgb` (`--tint NAME=R,G,B`).
    pub fn tint(mut self, name: &str, rgb: [f32; 3]) -> Relight {
        self.changes.push((name.to_string(), rgb));
        self
    }

    /// Turn group `name` off (`--off NAME`).
    pub fn off(self, name: &str) -> Relight {
        self.scale(name, 0.0)
    }

    /// The factor of each of `groups`, in their order. An error names a group that is not
    /// one of them, or a factor that is negative or not finite.
    pub fn factors(&self, groups: &LightGroups) -> Result<Vec<[f32; 3]>> {
        let mut factors = vec![[1.0f32; 3]; groups.len()];
        for (name, f) in &self.changes {
            let Some(g) = groups.index(name) else {
                return Err(Error::input(format!(
                    "relight: no light group `{name}`; the groups are {}",
                    groups.names().join(", ")
                )));
            };
            if f.iter().any(|c| !c.is_finite() || *c < 0.0) {
                return Err(Error::input(format!(
                    "relight: group `{name}`: factor {f:?}; factors are finite and at least 0"
                )));
            }
            for c in 0..3 {
                factors[g][c] *= f[c];
            }
        }
        Ok(factors)
    }
}

/// `scene` with each light group's emission, sky or sun scaled by its factor.
pub(super) fn relit_scene(mut scene: Scene, groups: &LightGroups, factors: &[[f32; 3]]) -> Scene {
    let times = |x: [f32; 3], f: [f32; 3]| [x[0] * f[0], x[1] * f[1], x[2] * f[2]];
    for (m, material) in scene.materials.iter_mut().enumerate() {
        if let Some(g) = groups.of_material(m as u32) {
            material.emission = times(material.emission, factors[g]);
        }
    }
    if let (Some(sky), Some(g)) = (scene.sky.as_mut(), groups.sky()) {
        sky.zenith = times(sky.zenith, factors[g]);
        sky.horizon = times(sky.horizon, factors[g]);
    }
    if let (Some(sun), Some(g)) = (scene.sun.as_mut(), groups.sun()) {
        sun.irradiance = times(sun.irradiance, factors[g]);
    }
    scene
}
