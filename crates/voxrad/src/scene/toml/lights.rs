//! `[[lights]]`: named groups of emitting materials.

use std::collections::HashMap;

use toml::Spanned;

use super::schema::RawLights;
use super::source::Src;
use crate::base::error::Result;
use crate::scene::groups::{LightGroup, OTHER_GROUP, SKY_GROUP, SUN_GROUP};
use crate::scene::model::Scene;

impl Src<'_> {
    /// The `[[lights]]` groups: unique names other than the built-in ones, each listing
    /// emitting materials of the scene (declared, or read from its mesh and voxel files),
    /// no material in two groups.
    pub(super) fn light_groups(
        &self,
        raw: &[Spanned<RawLights>],
        scene: &Scene,
    ) -> Result<Vec<LightGroup>> {
        let by_name: HashMap<&str, u32> = scene
            .materials
            .iter()
            .enumerate()
            .map(|(k, m)| (m.name.as_str(), k as u32))
            .collect();
        let mut groups: Vec<LightGroup> = Vec::new();
        let mut owner: HashMap<u32, usize> = HashMap::new();
        for (i, g) in raw.iter().enumerate() {
            let g = g.get_ref();
            let field = |f: &str| format!("lights[{i}].{f}");
            let name = g.name.get_ref();
            let valid = !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !valid {
                return Err(self.err(
                    g.name.span(),
                    &field("name"),
                    format!("{name:?}: use letters, digits, '_' and '-' (it names PLY properties and files)"),
                ));
            }
            if [SKY_GROUP, SUN_GROUP, OTHER_GROUP].contains(&name.as_str()) {
                return Err(self.err(
                    g.name.span(),
                    &field("name"),
                    format!(
                        "{name:?} is a built-in group (`sky`, `sun`, and `emitters` for the \
                         emitters no group lists)"
                    ),
                ));
            }
            if groups.iter().any(|other| &other.name == name) {
                return Err(self.err(
                    g.name.span(),
                    &field("name"),
                    format!("duplicate light group {name:?}"),
                ));
            }
            if g.materials.get_ref().is_empty() {
                return Err(self.err(g.materials.span(), &field("materials"), "lists no material"));
            }
            let mut materials = Vec::new();
            for (k, m) in g.materials.get_ref().iter().enumerate() {
                let at = |msg: String| self.err(m.span(), &field(&format!("materials[{k}]")), msg);
                let index = *by_name
                    .get(m.get_ref().as_str())
                    .ok_or_else(|| at(format!("unknown material {:?}", m.get_ref())))?;
                let emits = scene.materials[index as usize]
                    .emission
                    .iter()
                    .any(|&c| c > 0.0);
                if !emits {
                    return Err(at(format!(
                        "material {:?} emits no light: there is nothing of it to relight",
                        m.get_ref()
                    )));
                }
                if let Some(&first) = owner.get(&index) {
                    return Err(at(format!(
                        "material {:?} is already in light group {:?}",
                        m.get_ref(),
                        groups[first].name
                    )));
                }
                owner.insert(index, i);
                materials.push(index);
            }
            groups.push(LightGroup {
                name: name.clone(),
                materials,
            });
        }
        Ok(groups)
    }
}
