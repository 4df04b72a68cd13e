//! The scene file's sections besides its objects: settings, materials, camera, sky, sun.

use std::collections::HashMap;

use glam::DVec3;
use toml::Spanned;

use super::schema::{RawCamera, RawMaterial, RawScene, RawSky, RawSun};
use super::source::Src;
use crate::base::check::to_rgb;
use crate::base::error::Result;
use crate::base::limits::{MAX_BOUNCES, MAX_DIRECTIONS, MAX_IMAGE_SIDE, MAX_RESOLUTION};
use crate::scene::camera::{Camera, check_camera};
use crate::scene::light::{Sky, Sun};
use crate::scene::model::{Scene, Settings};

impl Src<'_> {
    pub(super) fn sky(&self, raw: &Spanned<RawSky>, camera_up: DVec3) -> Result<Sky> {
        let r = raw.get_ref();
        let up = match &r.up {
            Some(u) => self.direction(u, "sky.up")?,
            None => camera_up.normalize(),
        };
        match (&r.radiance, &r.zenith, &r.horizon) {
            (Some(l), None, None) => {
                let l = self.radiance(l, "sky.radiance")?;
                Ok(Sky {
                    zenith: l,
                    horizon: l,
                    up,
                })
            }
            (None, Some(z), Some(h)) => Ok(Sky {
                zenith: self.radiance(z, "sky.zenith")?,
                horizon: self.radiance(h, "sky.horizon")?,
                up,
            }),
            (Some(l), _, _) => Err(self.err(
                l.span(),
                "sky.radiance",
                "give either `radiance` (uniform) or `zenith` and `horizon`, not both",
            )),
            _ => Err(self.err(
                raw.span(),
                "sky",
                "needs `radiance` (uniform) or both `zenith` and `horizon`",
            )),
        }
    }

    pub(super) fn sun(&self, r: &RawSun) -> Result<Sun> {
        let direction = self.direction(&r.direction, "sun.direction")?;
        let e = *r.irradiance.get_ref();
        // One number: checked as one, against the range f32 holds (the solver's type).
        if !(e.is_finite() && e >= 0.0 && e <= f32::MAX as f64) {
            return Err(self.err(
                r.irradiance.span(),
                "sun.irradiance",
                format!("must be a number from 0 to {:e} W/m^2, got {e:e}", f32::MAX),
            ));
        }
        let irradiance = [e as f32; 3];
        let colour = match &r.colour {
            Some(c) => {
                to_rgb(*c.get_ref(), true).map_err(|m| self.err(c.span(), "sun.colour", m))?
            }
            None => [1.0; 3],
        };
        Ok(Sun {
            direction,
            irradiance: [0, 1, 2].map(|c| irradiance[c] * colour[c]),
        })
    }

    pub(super) fn settings(&self, raw: &RawScene) -> Result<Settings> {
        let mut s = Settings::default();
        if let Some(v) = raw.voxels.as_ref().and_then(|v| v.resolution.as_ref()) {
            s.resolution = self.int(v, "voxels.resolution", 1, MAX_RESOLUTION)?;
        }
        if let Some(solver) = &raw.solver {
            if let Some(v) = &solver.directions {
                s.directions = self.int(v, "solver.directions", 1, MAX_DIRECTIONS)?;
            }
            if let Some(v) = &solver.later_directions {
                s.later_directions =
                    Some(self.int(v, "solver.later_directions", 1, MAX_DIRECTIONS)?);
            }
            if let Some(conserve) = solver.conserve {
                s.conserve = conserve;
            }
            if let Some(v) = &solver.bounces {
                s.bounces = self.int(v, "solver.bounces", 0, MAX_BOUNCES)?;
            }
        }
        Ok(s)
    }

    /// Adds the `[[materials]]` to `scene`; returns their indices by name.
    pub(super) fn materials(
        &self,
        raw: &[Spanned<RawMaterial>],
        scene: &mut Scene,
    ) -> Result<HashMap<String, u32>> {
        let mut by_name = HashMap::new();
        for (i, m) in raw.iter().enumerate() {
            let m = m.get_ref();
            let name = m.name.get_ref();
            let field = |f: &str| format!("materials[{i}].{f}");
            if name.is_empty() {
                return Err(self.err(m.name.span(), &field("name"), "must not be empty"));
            }
            if by_name.contains_key(name) {
                return Err(self.err(
                    m.name.span(),
                    &field("name"),
                    format!("duplicate material name {name:?}"),
                ));
            }
            let reflectance = to_rgb(*m.reflectance.get_ref(), false)
                .map_err(|e| self.err(m.reflectance.span(), &field("reflectance"), e))?;
            let emission = match &m.emission {
                Some(e) => to_rgb(*e.get_ref(), true)
                    .map_err(|msg| self.err(e.span(), &field("emission"), msg))?,
                None => [0.0; 3],
            };
            by_name.insert(
                name.clone(),
                scene.add_material(name, reflectance, emission),
            );
        }
        Ok(by_name)
    }

    pub(super) fn camera(&self, raw: Option<&Spanned<RawCamera>>, scene: &Scene) -> Result<Camera> {
        let (min, max) = scene.bounds();
        let Some(raw) = raw else {
            let cam = Camera::looking_at_box(min, max);
            check_camera(&cam).map_err(|(f, m)| self.err(0..0, f, m))?;
            return Ok(cam);
        };
        let r = raw.get_ref();
        let fov_deg = match &r.fov {
            Some(v) => {
                let x = *v.get_ref();
                if !(x.is_finite() && x > 0.0 && x < 180.0) {
                    return Err(self.err(
                        v.span(),
                        "camera.fov",
                        format!("must be in (0, 180) degrees, got {x}"),
                    ));
                }
                x
            }
            None => Camera::looking_at_box(min, max).fov_deg,
        };
        // Unset fields come from the default camera for this field of view.
        let mut cam = Camera::framing(min, max, fov_deg);
        if let Some(v) = &r.position {
            cam.position = self.vec3(v, "camera.position")?;
        }
        if let Some(v) = &r.look_at {
            cam.look_at = self.vec3(v, "camera.look_at")?;
        }
        if let Some(v) = &r.up {
            cam.up = self.vec3(v, "camera.up")?;
        }
        if let Some(v) = &r.width {
            cam.width = self.int(v, "camera.width", 1, MAX_IMAGE_SIDE)?;
        }
        if let Some(v) = &r.height {
            cam.height = self.int(v, "camera.height", 1, MAX_IMAGE_SIDE)?;
        }
        check_camera(&cam).map_err(|(f, m)| {
            let span = match f {
                "camera.up" => r.up.as_ref().map(Spanned::span),
                _ => r.look_at.as_ref().map(Spanned::span),
            };
            self.err(span.unwrap_or(raw.span()), f, m)
        })?;
        Ok(cam)
    }
}
