//! The built-in scenes, and loading a scene by built-in name or file path.

use std::io;
use std::path::Path;

use crate::base::error::{Error, Result};
use crate::scene::model::Scene;

/// Built-in scenes: name, description, TOML text.
pub(crate) const BUILTINS: [(&str, &str, &str); 3] = [
    (
        "cornell",
        "the Cornell box from Cornell's published measurements (millimetres)",
        include_str!("../../scenes/cornell.toml"),
    ),
    (
        "furnace",
        "closed unit cube, every wall emits 1 and reflects 0.5 (exact B = 2)",
        include_str!("../../scenes/furnace.toml"),
    ),
    (
        "plates",
        "two opposed unit squares one apart, black; receiver irradiance = form factor",
        include_str!("../../scenes/plates.toml"),
    ),
];

const BUILTIN_NAMES: [(&str, &str); 3] = [
    (BUILTINS[0].0, BUILTINS[0].1),
    (BUILTINS[1].0, BUILTINS[1].1),
    (BUILTINS[2].0, BUILTINS[2].1),
];

impl Scene {
    /// Loads a built-in scene by name, or else the scene file at path `spec`.
    pub fn load(spec: &str) -> Result<Scene> {
        if let Some(scene) = Scene::builtin(spec) {
            return Ok(scene);
        }
        let path = Path::new(spec);
        let text = std::fs::read_to_string(path).map_err(|e| match e.kind() {
            // The user named a wrong file: their input, not an I/O failure.
            io::ErrorKind::NotFound
            | io::ErrorKind::IsADirectory
            | io::ErrorKind::InvalidData
            | io::ErrorKind::PermissionDenied => Error::input(format!(
                "{spec}: cannot read scene file: {e} (built-in scenes: {})",
                BUILTIN_NAMES.map(|(n, _)| n).join(", ")
            )),
            _ => Error::io(path, e),
        })?;
        let mut scene = Scene::from_toml_str(&text, path)?;
        scene.name = spec.to_string();
        Ok(scene)
    }

    /// A built-in scene by name (see [`Scene::builtin_names`]).
    pub fn builtin(name: &str) -> Option<Scene> {
        let (_, _, text) = BUILTINS.iter().find(|(n, _, _)| *n == name)?;
        // The embedded files are tested to parse; failing here is a bug in this crate.
        let scene = Scene::from_toml_str(text, Path::new(name))
            .unwrap_or_else(|e| panic!("built-in scene {name} is invalid: {e}"));
        Some(scene)
    }

    /// Names and one-line descriptions of the built-in scenes.
    pub fn builtin_names() -> &'static [(&'static str, &'static str)] {
        &BUILTIN_NAMES
    }
}
