//! Radiosity and irradiance at given points of the surfaces: what a radiometer, or a
//! sensor of a radiative-exchange model, would read there.
//!
//! A probe is a point and the normal of the surface side it reads. The value is the
//! renderer's reconstruction at that point (see [`render_image`](crate::output::render::render_image)): for a scene of
//! triangles, the triangle met from just in front of the point along `-normal`, the
//! voxels of its surface interpolated there, and the small emitters' direct light
//! recomputed at the point by shadow rays (on the mesh's shading normal) when the solve
//! gathered it that way; for a
//! scene of voxel solids, the voxel side met. A probe file is JSON:
//!
//! ```json
//! [{"name": "floor centre", "point": [278, 0, 280], "normal": [0, 1, 0]}]
//! ```
//!
//! (`name` optional). The values are written as JSON too, one object per probe with its
//! `name`, `point`, `normal`, `radiosity` and `irradiance` (linear RGB; `null` where no
//! surface facing the normal lies within a voxel of the point).

use std::path::Path;

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::output::lookup::surface_hit;
use crate::output::render::Look;
use crate::output::surface_values::SurfaceValues;
use crate::scene::Scene;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;
use crate::{Error, Result};

/// A point of a surface and the normal of the side to read.
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    /// A name for the probe's value (`probe i` when the file gives none).
    pub name: String,
    /// The point on a surface, world coordinates.
    pub point: DVec3,
    /// Unit normal of the side read.
    pub normal: DVec3,
}

/// What a probe reads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeValue {
    /// Radiosity B (exitance), linear RGB.
    pub radiosity: [f32; 3],
    /// Irradiance H (incident), linear RGB.
    pub irradiance: [f32; 3],
}

/// Shadow rays a probe spends on the direct light, per shadow ray of the solve's sides: a
/// probe is one point, not averaged with its neighbours.
const RAYS_PER_SIDE_RAY: u32 = 64;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawProbe {
    #[serde(default)]
    name: Option<String>,
    point: [f64; 3],
    normal: [f64; 3],
}

/// Read a probe file (see the module documentation); errors name the file and the probe.
pub fn read_probes(path: &Path) -> Result<Vec<Probe>> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Error::input(format!("{}: {e}", path.display())))?;
    let raw: Vec<RawProbe> = serde_json::from_str(&text)
        .map_err(|e| Error::input(format!("{}: {e}", path.display())))?;
    raw.into_iter()
        .enumerate()
        .map(|(i, p)| {
            let name = p.name.unwrap_or_else(|| format!("probe {i}"));
            let bad = |what: &str| Error::input(format!("{}: probe {i}: {what}", path.display()));
            let point = DVec3::from(p.point);
            if !point.is_finite() {
                return Err(bad("point is not finite"));
            }
            let normal = DVec3::from(p.normal)
                .try_normalize()
                .ok_or_else(|| bad("normal is zero or not finite"))?;
            Ok(Probe {
                name,
                point,
                normal,
            })
        })
        .collect()
}

/// The value at every probe of `solution` (of `scene`, voxelised as `voxels`); `None`
/// where no surface facing the probe's normal lies within a voxel of its point.
pub fn probe_values(
    scene: &Scene,
    voxels: &VoxelScene,
    solution: &Solution,
    probes: &[Probe],
) -> Vec<Option<ProbeValue>> {
    let h = voxels.grid().voxel_size;
    let sides = 2 * voxels.voxels().len();
    if solution.radiosity.len() < sides || solution.irradiance.len() < sides {
        return vec![None; probes.len()];
    }
    if Look::default_for(scene) == Look::Voxels {
        return probes
            .iter()
            .map(|p| {
                let k = crate::output::voxel_look::seen_side(
                    voxels,
                    p.point + p.normal * h,
                    -p.normal,
                )?;
                // The first voxel met may be anywhere below: only one at the point reads.
                let cell = DVec3::from(voxels.voxels()[k / 2].pos.map(f64::from)) + 0.5;
                let centre = voxels.grid().origin + cell * h;
                if (centre - p.point).length() > 2.0 * h {
                    return None;
                }
                Some(ProbeValue {
                    radiosity: solution.radiosity[k],
                    irradiance: solution.irradiance[k],
                })
            })
            .collect();
    }
    let values = SurfaceValues::new(scene, voxels, solution);
    let rays = RAYS_PER_SIDE_RAY
        .saturating_mul(solution.shadow_rays)
        .min(crate::base::limits::MAX_SHADOW_RAYS);
    // Each probe's rays are seeded by its index: the values do not depend on the threads.
    probes
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let hit = surface_hit(values.bvh(), p.point + p.normal * h, -p.normal)
                .filter(|hit| hit.t <= 2.0 * h)?;
            let (radiosity, irradiance) = values.at(&hit, (i, rays))?;
            Some(ProbeValue {
                radiosity,
                irradiance,
            })
        })
        .collect()
}

#[derive(Serialize)]
struct RawValue<'a> {
    name: &'a str,
    point: [f64; 3],
    normal: [f64; 3],
    radiosity: Option<[f32; 3]>,
    irradiance: Option<[f32; 3]>,
}

/// Write the probes' values as JSON, atomically.
pub fn write_probe_values(
    path: &Path,
    probes: &[Probe],
    values: &[Option<ProbeValue>],
) -> Result<()> {
    let rows: Vec<RawValue> = probes
        .iter()
        .zip(values)
        .map(|(p, v)| RawValue {
            name: &p.name,
            point: p.point.to_array(),
            normal: p.normal.to_array(),
            radiosity: v.map(|v| v.radiosity),
            irradiance: v.map(|v| v.irradiance),
        })
        .collect();
    crate::base::files::write_atomic(path, |w| {
        serde_json::to_writer_pretty(&mut *w, &rows).map_err(std::io::Error::other)?;
        writeln!(w)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::options::{Scheme, SolveOptions};
    use crate::transport::progress::NoProgress;
    use crate::transport::solve::solve;
    use crate::voxels::voxelize::voxelize;

    #[test]
    fn a_probe_under_a_small_lamp_reads_its_form_factor() {
        // A unit floor, a small lamp 0.5 above its centre; only the floor reflects and it
        // sees nothing else, so B = rho E F and H = E F at every point.
        let mut scene = Scene::new("lamp over floor");
        let floor = scene.add_material("floor", [0.5; 3], [0.0; 3]);
        let lamp = scene.add_material("lamp", [0.0; 3], [10.0; 3]);
        let (a, b) = (0.45, 0.55);
        scene.add_quad(
            [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
            ],
            floor,
            false,
        );
        scene.add_quad(
            [
                DVec3::new(a, a, 0.5),
                DVec3::new(a, b, 0.5),
                DVec3::new(b, b, 0.5),
                DVec3::new(b, a, 0.5),
            ],
            lamp,
            false,
        );
        let voxels = voxelize(&scene, 32).unwrap();
        // The direct scheme: the lamp's light at each probe by its own shadow rays.
        {
            let scheme = Scheme::Direct;
            let options = SolveOptions {
                scheme,
                ..SolveOptions::new(4000, 1)
            };
            let solution = solve(&voxels, &options, &NoProgress).unwrap();
            let probes: Vec<Probe> = [(0.5, 0.5), (0.2, 0.7), (0.9, 0.1)]
                .iter()
                .map(|&(x, y)| Probe {
                    name: format!("{x},{y}"),
                    point: DVec3::new(x, y, 0.0),
                    normal: DVec3::Z,
                })
                .collect();
            let values = probe_values(&scene, &voxels, &solution, &probes);
            for (p, v) in probes.iter().zip(&values) {
                // The form factor of the 0.1 x 0.1 lamp seen from (x, y), 0.5 below it,
                // by the point-to-disc formula of an equal area (within 0.2 % here).
                let d = DVec3::new((a + b) / 2.0, (a + b) / 2.0, 0.5) - p.point;
                let (r2, cos) = (d.length_squared(), d.z / d.length());
                let f = 0.01 * cos * cos / (std::f64::consts::PI * r2 + 0.01);
                let v = v.expect("the floor is there");
                let tolerance = 0.02;
                let h = v.irradiance[0] as f64;
                assert!(
                    (h / (10.0 * f) - 1.0).abs() < tolerance,
                    "{scheme:?} {}: H {h} for {}",
                    p.name,
                    10.0 * f
                );
                let b = v.radiosity[0] as f64;
                assert!(
                    (b / (5.0 * f) - 1.0).abs() < tolerance,
                    "{scheme:?} {}: B {b}",
                    p.name
                );
            }
        }
        // Off the surfaces, or reading the back of a one-sided floor: no value.
        let solution = solve(&voxels, &SolveOptions::new(100, 1), &NoProgress).unwrap();
        let off = [
            Probe {
                name: "air".into(),
                point: DVec3::new(0.5, 0.5, 0.25),
                normal: DVec3::Z,
            },
            Probe {
                name: "under".into(),
                point: DVec3::new(0.5, 0.5, 0.0),
                normal: -DVec3::Z,
            },
        ];
        assert_eq!(
            probe_values(&scene, &voxels, &solution, &off),
            vec![None, None]
        );
    }

    #[test]
    fn probes_of_voxel_solids_read_the_voxel_at_the_point() {
        // A solid slab, 4 cells thick, lit from above; a probe on its top reads it, one
        // in the air above it reads nothing (regression: it read the slab below).
        let mut scene = Scene::new("slab");
        let grey = scene.add_material("grey", [0.5; 3], [0.0; 3]);
        let (n, t) = (8u32, 4u32);
        let labels = (0..n * n * n).map(|i| u16::from((i / n) % n < t)).collect();
        scene.solids.push(crate::scene::solid::Solid {
            origin: DVec3::ZERO,
            voxel_size: 1.0,
            dims: [n; 3],
            labels,
            materials: vec![u32::MAX, grey],
        });
        scene.sky = Some(crate::scene::Sky {
            zenith: [1.0; 3],
            horizon: [1.0; 3],
            up: DVec3::Y,
        });
        let voxels = voxelize(&scene, n).unwrap();
        let solution = solve(&voxels, &SolveOptions::new(200, 1), &NoProgress).unwrap();
        let probe = |y: f64| Probe {
            name: format!("y = {y}"),
            point: DVec3::new(4.0, y, 4.0),
            normal: DVec3::Y,
        };
        let values = probe_values(&scene, &voxels, &solution, &[probe(4.0), probe(6.5)]);
        let top = values[0].expect("the slab's top");
        assert!(top.irradiance[0] > 0.5, "{top:?}");
        assert_eq!(values[1], None);
    }

    #[test]
    fn bad_probe_files_name_the_file_and_the_probe() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("p.json");
        for (text, expected) in [
            ("[{\"point\": [0, 0, 0]}]", "missing field `normal`"),
            (
                "[{\"point\": [0, 0, 0], \"normal\": [0, 0, 0]}]",
                "probe 0: normal is zero",
            ),
            ("[{\"point\": [0, 0], \"normal\": [0, 0, 1]}]", "line 1"),
            ("{}", "expected a sequence"),
            (
                "[{\"point\": [0, 0, 0], \"normal\": [0, 0, 1], \"colour\": 1}]",
                "unknown field `colour`",
            ),
        ] {
            std::fs::write(&path, text).unwrap();
            let err = read_probes(&path).unwrap_err().to_string();
            assert!(
                err.contains("p.json") && err.contains(expected),
                "{text}: {err}"
            );
        }
        std::fs::write(&path, "[{\"point\": [1, 2, 3], \"normal\": [0, 0, 2]}]").unwrap();
        let probes = read_probes(&path).unwrap();
        assert_eq!(probes[0].normal, DVec3::Z);
        assert_eq!(probes[0].name, "probe 0");
    }
}
