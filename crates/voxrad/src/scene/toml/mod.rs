//! Scene files: TOML parsed and validated into a [`Scene`], every error naming its file,
//! line and field. See `docs/scene-format.md` for the format.

use std::path::Path;

use crate::base::error::Result;
use crate::base::limits::MAX_RESOLUTION;
use crate::scene::model::Scene;

mod lights;
mod meshes;
mod objects;
mod schema;
mod sections;
mod solids;
mod source;
#[cfg(test)]
mod tests;

use schema::RawScene;
use source::Src;

impl Scene {
    /// Parses and validates scene TOML. `path` names the file in messages, and
    /// relative mesh paths are resolved against its folder.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Scene> {
        let src = Src { file: path, text };
        let raw: RawScene = toml::from_str(text).map_err(|e| src.toml_error(&e))?;
        let mut scene = Scene::new(&path.display().to_string());
        scene.settings = src.settings(&raw)?;
        let by_name = src.materials(&raw.materials, &mut scene)?;
        let mut names = by_name.clone();
        for (i, object) in raw.objects.iter().enumerate() {
            src.object(i, object, &by_name, &mut names, &mut scene)?;
        }
        if scene.triangles.is_empty() && scene.solids.is_empty() {
            return Err(src.err(0..0, "objects", "the scene has no surfaces"));
        }
        // Without `[voxels] resolution`, solids are solved on their own lattice.
        let explicit = raw.voxels.as_ref().is_some_and(|v| v.resolution.is_some());
        if let Some(native) = scene.native_resolution().filter(|_| !explicit) {
            scene.settings.resolution = native.min(MAX_RESOLUTION);
            if native > MAX_RESOLUTION {
                scene.warnings.push(format!(
                    "the solids span {native} voxels, more than {MAX_RESOLUTION}: resampled"
                ));
            }
        }
        scene.camera = src.camera(raw.camera.as_ref(), &scene)?;
        if let Some(sky) = &raw.sky {
            scene.sky = Some(src.sky(sky, scene.camera.up)?);
        }
        if let Some(sun) = &raw.sun {
            scene.sun = Some(src.sun(sun.get_ref())?);
        }
        scene.light_groups = src.light_groups(&raw.lights, &scene)?;
        Ok(scene)
    }
}
