//! Ambient occlusion (`--ao`): the cosine-weighted fraction of each voxel side's
//! hemisphere through which nothing of the scene is seen, from the same line partition
//! as the solve, in one gathering pass with no bounce.
//!
//! It is the solve of a scene with the same geometry under a uniform sky of radiance
//! 1/pi, with no emitter, no sun, and every reflectance 1, stopped after one bounce: a
//! side then gathers the sky through exactly its open directions, cosine-weighted and
//! normalised by its hemisphere (so a side that sees nothing of the scene gets 1), and
//! its radiosity B = rho H is that fraction. Every export then carries it in place of
//! the radiosity.

use glam::DVec3;

use crate::scene::{Scene, Sky};
use crate::transport::options::{Scheme, SolveOptions};

/// `scene` turned into the one whose one-bounce solve is its ambient occlusion.
pub(super) fn occlusion_scene(mut scene: Scene) -> Scene {
    for m in &mut scene.materials {
        // Not a physical reflectance: the one bounce that is computed passes on H as is.
        m.reflectance = [1.0; 3];
        m.emission = [0.0; 3];
    }
    let radiance = std::f32::consts::FRAC_1_PI;
    scene.sky = Some(Sky {
        zenith: [radiance; 3],
        horizon: [radiance; 3],
        up: DVec3::Y,
    });
    scene.sun = None;
    scene.light_groups.clear();
    scene.settings.bounces = 1;
    scene.settings.conserve = false;
    scene
}

/// The options of an ambient-occlusion solve: one plain gather, nothing estimated beyond
/// it and nothing balanced (the fraction is geometric, not a power balance).
pub(super) fn occlusion_options(options: SolveOptions, reach: Option<f64>) -> SolveOptions {
    SolveOptions {
        bounces: 1,
        conserve: false,
        tolerance: None,
        remainder: false,
        scheme: Scheme::Plain,
        light_groups: false,
        ao_reach: reach,
        // One pass: no later bounce to take a coarser sphere.
        later_directions: None,
        ..options
    }
}
