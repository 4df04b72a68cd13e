//! Light groups: named sets of emitting materials (`[[lights]]`) whose light a solve
//! keeps apart, beside the sky's and the sun's, so that scaling or tinting any of them
//! later gives a new solution without solving again (radiosity is linear in emission).

use crate::base::error::{Error, Result};
use crate::scene::material::Material;

/// The group of the sky's light, whenever the scene has a sky.
pub const SKY_GROUP: &str = "sky";
/// The group of the sun's light, whenever the scene has a sun.
pub const SUN_GROUP: &str = "sun";
/// The group of the emitting materials that no declared group lists.
pub const OTHER_GROUP: &str = "emitters";

/// A named group of emitting materials.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LightGroup {
    /// The group's name: what `voxrad relight --scale NAME=...` and the exports call it.
    pub name: String,
    /// The materials whose emission it holds: indices into the scene's materials.
    pub materials: Vec<u32>,
}

/// The light groups of a solve: the scene's declared groups in order, then
/// [`OTHER_GROUP`] for the emitters no group lists (when there are any), then
/// [`SKY_GROUP`] and [`SUN_GROUP`] when the scene has a sky and a sun.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LightGroups {
    names: Vec<String>,
    /// Per scene material: the group of its emission (`None` for one that does not emit).
    of_material: Vec<Option<u16>>,
    sky: Option<usize>,
    sun: Option<usize>,
}

/// Most light groups a solve may carry: each costs a colour a voxel side in every array.
pub const MAX_LIGHT_GROUPS: usize = 64;

impl LightGroups {
    /// The groups of a scene named `scene` with `materials`, `declared` groups and a sky
    /// and a sun when `sky` and `sun` (see [`LightGroups`]; [`Scene::light_groups`] for a
    /// scene's own).
    ///
    /// [`Scene::light_groups`]: crate::scene::Scene::light_groups
    pub fn new(
        scene: &str,
        materials: &[Material],
        declared: &[LightGroup],
        (sky, sun): (bool, bool),
    ) -> Result<LightGroups> {
        let emits = |m: u32| {
            materials
                .get(m as usize)
                .is_some_and(|m| m.emission.iter().any(|&c| c > 0.0))
        };
        let mut names = Vec::new();
        let mut of_material = vec![None; materials.len()];
        for group in declared {
            let g = names.len() as u16;
            names.push(group.name.clone());
            for &m in &group.materials {
                if let Some(slot) = of_material.get_mut(m as usize) {
                    *slot = Some(g);
                }
            }
        }
        let unlisted: Vec<usize> = (0..materials.len())
            .filter(|&m| of_material[m].is_none() && emits(m as u32))
            .collect();
        if !unlisted.is_empty() {
            let g = names.len() as u16;
            names.push(OTHER_GROUP.to_string());
            for m in unlisted {
                of_material[m] = Some(g);
            }
        }
        let mut push = |name: &str| {
            names.push(name.to_string());
            Some(names.len() - 1)
        };
        let sky = sky.then(|| push(SKY_GROUP)).flatten();
        let sun = sun.then(|| push(SUN_GROUP)).flatten();
        if names.is_empty() {
            return Err(Error::input(format!(
                "{scene}: --light-groups: the scene has no light (no emitter, sky or sun)"
            )));
        }
        if names.len() > MAX_LIGHT_GROUPS {
            return Err(Error::input(format!(
                "{scene}: {} light groups, more than {MAX_LIGHT_GROUPS}",
                names.len()
            )));
        }
        Ok(LightGroups {
            names,
            of_material,
            sky,
            sun,
        })
    }

    /// The number of groups.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are none (never, for groups made by [`LightGroups::of`]).
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The groups' names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The index of the group called `name`.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// The group of material `m`'s emission, if it emits.
    pub fn of_material(&self, m: u32) -> Option<usize> {
        self.of_material
            .get(m as usize)
            .copied()
            .flatten()
            .map(usize::from)
    }

    /// The sky's group, if the scene has a sky.
    pub fn sky(&self) -> Option<usize> {
        self.sky
    }

    /// The sun's group, if the scene has a sun.
    pub fn sun(&self) -> Option<usize> {
        self.sun
    }
}
