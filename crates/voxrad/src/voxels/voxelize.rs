//! Voxelisation: a scene's triangles and solids made into one voxel scene.

use crate::base::error::{Error, Result};
use crate::scene::Scene;
use crate::voxels::grid::scene_grid;
use crate::voxels::model::{SOLID_SURFACES, VoxelScene};
use crate::voxels::triangles::voxelize_triangles;

/// Voxelise `scene` with `resolution` voxels along the longest side of its bounds (on
/// the grid of [`scene_grid`]).
///
/// Solids' surfaces are extracted on the grid (the digital surface's voxels, with normals estimated on it) and
/// merged with the triangles' voxels. Where a solid's cell (surface or interior) and a
/// triangle both claim a voxel, the solid wins: its surface is the exact one there, and
/// a triangle voxel inside a solid would only be a sink no light reaches. Where solids
/// overlap, the first one listed wins.
///
/// ```
/// let scene = voxrad::Scene::builtin("furnace").unwrap();
/// let voxels = voxrad::voxelize(&scene, 16)?;
/// // A closed unit cube: its six walls' area, whatever the voxels.
/// assert!((voxels.total_area() - 6.0).abs() < 1e-3);
/// # Ok::<(), voxrad::Error>(())
/// ```
pub fn voxelize(scene: &Scene, resolution: u32) -> Result<VoxelScene> {
    let mut vs = voxelize_surfaces(scene, resolution)?;
    // Light from outside travels with the voxels to the solver, whatever made them.
    vs.sky = scene.sky;
    vs.sun = scene.sun;
    vs.light_groups = scene.light_groups().ok();
    if scene.solids.is_empty() {
        vs.occluders = scene.triangles.clone();
    }
    Ok(vs)
}

fn voxelize_surfaces(scene: &Scene, resolution: u32) -> Result<VoxelScene> {
    let grid = scene_grid(scene, resolution)?;
    if scene.solids.is_empty() {
        return voxelize_triangles(scene, grid);
    }
    let mut placed = Vec::with_capacity(scene.solids.len());
    for (i, s) in scene.solids.iter().enumerate() {
        // The solid's own words, prefixed with the scene file and object it came from.
        let named = |e: Error| match e {
            Error::Input(m) => Error::input(match scene.solid_names.get(i) {
                Some(who) => format!("{who}: {m}"),
                None => format!("{}: solids[{i}]: {m}", scene.name),
            }),
            e => e,
        };
        placed.push(s.placed_on(&grid).map_err(named)?);
    }
    let mut estimated = Vec::new();
    for (k, (s, offset)) in placed.iter().enumerate() {
        // A solid's surface voxels all lie on its one smooth surface: its voxels' normals
        // are estimated, so a curved solid's planes are as many as a mesh's triangles.
        let body = SOLID_SURFACES.saturating_add(k as u32);
        estimated.extend(
            crate::voxels::solid_surface::extract(s, *offset, grid.voxel_size)
                .into_iter()
                .map(|mut e| {
                    e.voxel.smooth = body;
                    e
                }),
        );
    }
    let mut surface = crate::voxels::solid_surface::assign_planes(estimated);
    surface.sort_by_key(|v| v.voxel.pos);
    surface.dedup_by_key(|v| v.voxel.pos);
    let covered = |p: [u32; 3]| {
        placed
            .iter()
            .any(|(s, o)| s.label([0, 1, 2].map(|a| p[a] as i64 - o[a])) != 0)
    };
    if scene.triangles.is_empty() {
        return Ok(VoxelScene::from_surface(
            grid,
            surface,
            scene.materials.clone(),
        ));
    }
    Ok(voxelize_triangles(scene, grid)?.with_surface(surface, covered))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec3, Vec3};
    use std::collections::HashSet;

    fn quad_scene(v: [DVec3; 4], two_sided: bool) -> Scene {
        let mut s = Scene::new("test");
        let m = s.add_material("white", [0.5; 3], [0.0; 3]);
        s.add_quad(v, m, two_sided);
        s
    }

    #[test]
    fn convex_edges_know_where_their_faces_go_and_concave_ones_do_not() {
        // A box's edges are convex: each face leaves the edge square to it, away from the
        // other face. The inside corners of a room (inward quads) are concave.
        let mut s = Scene::new("t");
        let m = s.add_material("white", [0.5; 3], [0.0; 3]);
        s.add_box(
            DVec3::new(0.31, 0.27, 0.33),
            DVec3::new(0.69, 0.71, 0.66),
            m,
        );
        let vs = voxelize(&s, 32).unwrap();
        let mut convex = 0;
        for i in 0..vs.voxels.len() {
            let Some(surfaces) = vs.edge_surfaces(i) else {
                continue;
            };
            if surfaces.len() != 2 {
                assert!(surfaces.iter().all(|s| s.leaves_along == Vec3::ZERO));
                continue; // a corner
            }
            convex += 1;
            let [a, b] = [surfaces[0], surfaces[1]];
            for (s, other) in [(a, b), (b, a)] {
                assert!((s.leaves_along.length() - 1.0).abs() < 1e-5, "{s:?}");
                assert!(s.leaves_along.dot(s.normal).abs() < 1e-5);
                assert!(s.leaves_along.dot(other.normal) < -0.99, "{s:?} {other:?}");
                assert_ne!(s.plane, other.plane);
            }
        }
        assert!(convex > 12 * 8, "only {convex} convex edge voxels");

        let room = {
            let mut s = Scene::new("room");
            let m = s.add_material("white", [0.5; 3], [0.0; 3]);
            let (lo, hi) = (DVec3::splat(0.0), DVec3::splat(1.0));
            for axis in 0..3 {
                let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                for (at, inward) in [(lo[axis], 1.0), (hi[axis], -1.0)] {
                    let corner = |a: f64, b: f64| {
                        let mut c = DVec3::ZERO;
                        c[axis] = at;
                        c[u] = a;
                        c[v] = b;
                        c
                    };
                    let mut q = [
                        corner(0.0, 0.0),
                        corner(1.0, 0.0),
                        corner(1.0, 1.0),
                        corner(0.0, 1.0),
                    ];
                    let n = (q[1] - q[0]).cross(q[3] - q[0]);
                    if n[axis] * inward < 0.0 {
                        q.reverse();
                    }
                    s.add_quad(q, m, false);
                }
            }
            s
        };
        let vs = voxelize(&room, 24).unwrap();
        let mut edges = 0;
        for i in 0..vs.voxels.len() {
            if let Some(surfaces) = vs.edge_surfaces(i) {
                edges += 1;
                assert!(surfaces.iter().all(|s| s.leaves_along == Vec3::ZERO));
            }
        }
        assert!(edges > 12 * 20, "only {edges} edge voxels in the room");
    }

    #[test]
    fn only_curved_pieces_are_smooth_surfaces() {
        let mut s = Scene::new("t");
        let m = s.add_material("white", [0.5; 3], [0.0; 3]);
        // A quarter cylinder of nine strips, 10 degrees apart: one curved smooth surface.
        let arc = |k: u32| {
            let a = f64::from(k) * std::f64::consts::FRAC_PI_2 / 9.0;
            DVec3::new(0.5 + 0.4 * a.cos(), 0.1 + 0.4 * a.sin(), 0.0)
        };
        for k in 0..9 {
            let (a, b) = (arc(k), arc(k + 1));
            s.add_quad([a, a + DVec3::Z, b + DVec3::Z, b], m, false);
        }
        // A box (faces at 90 degrees) and a lone quad: flat pieces, no smooth surface.
        s.add_box(DVec3::new(0.0, 0.6, 0.2), DVec3::new(0.3, 0.9, 0.5), m);
        s.add_quad(
            [
                DVec3::new(0.0, 0.0, 0.7),
                DVec3::new(0.3, 0.0, 0.7),
                DVec3::new(0.3, 0.0, 1.0),
                DVec3::new(0.0, 0.0, 1.0),
            ],
            m,
            false,
        );
        let vs = voxelize(&s, 32).unwrap();
        let h = vs.grid().voxel_size;
        let mut ids = HashSet::new();
        let (mut curved, mut flat) = (0, 0);
        for (i, v) in vs.voxels.iter().enumerate() {
            let c = vs.grid().origin + (DVec3::from(v.pos.map(f64::from)) + 0.5) * h;
            let on_arc = ((c - DVec3::new(0.5, 0.1, c.z)).length() - 0.4).abs() < 1.5 * h;
            let id = vs.smooth_surface(i);
            if on_arc && vs.proxy(i).is_none() && c.x > 0.5 + h && c.y > 0.1 + h {
                ids.insert(id.expect("a voxel of the curved strip"));
                curved += 1;
            } else if !on_arc {
                assert_eq!(id, None, "flat voxel at {c}");
                flat += 1;
            }
        }
        assert_eq!(ids.len(), 1, "one surface: {ids:?}");
        assert!(curved > 100 && flat > 100, "{curved} curved, {flat} flat");
    }

    #[test]
    fn clipped_areas_add_up_to_the_surface() {
        // An oblique triangle: the voxels' areas must sum to its area.
        let mut s = Scene::new("t");
        let m = s.add_material("white", [0.5; 3], [0.0; 3]);
        let v = [
            DVec3::new(0.1, 0.2, 0.3),
            DVec3::new(5.3, 1.1, 2.2),
            DVec3::new(1.7, 4.9, 3.1),
        ];
        s.add_triangle(v, m, false);
        let area = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
        let vs = voxelize(&s, 20).unwrap();
        let total = vs.total_area();
        assert!((total - area).abs() < 1e-4 * area, "{total} vs {area}");
    }

    #[test]
    fn axis_aligned_wall_on_centres_is_one_voxel_thick() {
        let s = quad_scene(
            [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
            ],
            false,
        );
        let vs = voxelize(&s, 16).unwrap();
        assert!(vs.voxels.iter().all(|v| v.pos[2] == vs.voxels[0].pos[2]));
        assert_eq!(vs.voxels.len(), 17 * 17);
        assert!((vs.total_area() - 1.0).abs() < 1e-5);
    }

    #[test]
    fn coplanar_quads_sharing_an_edge_leave_no_gap_and_no_double() {
        let mut s = Scene::new("t");
        let white = s.add_material("white", [0.5; 3], [0.0; 3]);
        let light = s.add_material("light", [0.5; 3], [1.0; 3]);
        let z = 0.0;
        let q = |x0: f64, x1: f64| {
            [
                DVec3::new(x0, 0.0, z),
                DVec3::new(x1, 0.0, z),
                DVec3::new(x1, 1.0, z),
                DVec3::new(x0, 1.0, z),
            ]
        };
        s.add_quad(q(0.0, 0.37), white, false);
        s.add_quad(q(0.37, 0.61), light, false);
        s.add_quad(q(0.61, 1.0), white, false);
        let vs = voxelize(&s, 23).unwrap();
        // One layer, every column present once (no gap, no double).
        assert_eq!(vs.voxels.len(), 24 * 24);
        let plane = vs.voxels[0].plane;
        assert!(
            vs.voxels.iter().all(|v| v.plane == plane),
            "coplanar quads share a plane"
        );
        assert!((vs.total_area() - 1.0).abs() < 1e-5);
        assert!(vs.voxels.iter().any(|v| v.material.front() == light));
    }

    #[test]
    fn two_sided_quad_has_a_back_side() {
        let s = quad_scene(
            [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.2),
                DVec3::new(1.0, 1.0, 0.2),
                DVec3::new(0.0, 1.0, 0.0),
            ],
            true,
        );
        let vs = voxelize(&s, 12).unwrap();
        assert!(vs.voxels.iter().all(|v| v.two_sided()));
        let area: f64 = (1.0f64 + 0.04).sqrt();
        assert!((vs.total_area() - 2.0 * area).abs() < 1e-4);
    }

    #[test]
    fn find_locates_every_voxel() {
        let s = quad_scene(
            [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.3, 0.5),
                DVec3::new(1.0, 1.3, 0.9),
                DVec3::new(0.0, 1.0, 0.4),
            ],
            false,
        );
        let vs = voxelize(&s, 10).unwrap();
        for (i, v) in vs.voxels.iter().enumerate() {
            assert_eq!(vs.find(v.pos.map(|c| c as i64)), Some(i));
        }
        assert_eq!(vs.find([-1, 0, 0]), None);
    }

    /// Regression: on a finely tessellated curved mesh every triangle is its own plane, and
    /// every voxel was an "edge" between planes whose surfaces had no voxel of their own to
    /// show: most of the Stanford bunny rendered black.
    #[test]
    fn fine_curved_mesh_shows_its_surface_from_outside() {
        let mut s = Scene::new("sphere");
        let m = s.add_material("white", [0.5; 3], [1.0; 3]);
        let (rings, segments) = (40, 80);
        let point = |i: u32, j: u32| {
            let theta = std::f64::consts::PI * i as f64 / rings as f64;
            let phi = 2.0 * std::f64::consts::PI * j as f64 / segments as f64;
            DVec3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            )
        };
        for i in 0..rings {
            for j in 0..segments {
                let (a, b, c, d) = (
                    point(i, j),
                    point(i + 1, j),
                    point(i + 1, j + 1),
                    point(i, j + 1),
                );
                // Outward: counter-clockwise seen from outside.
                for t in [[a, c, b], [a, d, c]] {
                    if !crate::geom::triangle::is_degenerate(&t) {
                        s.add_triangle(t, m, false);
                    }
                }
            }
        }
        assert!(
            s.triangles
                .iter()
                .all(|t| t.cross().dot(t.vertices[0]) > 0.0)
        );
        let vs = voxelize(&s, 32).unwrap();
        let hidden = (0..vs.voxels.len())
            .filter(|&i| {
                let out = vs.grid().center(vs.voxels[i].pos).normalize().as_vec3();
                // A voxel with area faces outwards: it must show some surface's front.
                vs.voxels[i].area[0] > 0.0 && vs.shown_side(i, out).is_none()
            })
            .count();
        assert!(
            hidden * 100 <= vs.voxels.len(),
            "{hidden} of {} voxels show nothing from outside",
            vs.voxels.len()
        );
    }

    /// Regression: the Cornell box OBJ hangs its lamp 0.01 under the ceiling, a quarter
    /// voxel at resolution 48, where the two merge into one plane; the ceiling, nearer the
    /// voxel centres, owned every voxel and the box was dark.
    #[test]
    fn lamp_just_under_a_ceiling_owns_its_voxels() {
        let mut s = Scene::new("lamp");
        let ceiling = s.add_material("ceiling", [0.7; 3], [0.0; 3]);
        let lamp = s.add_material("lamp", [0.7; 3], [10.0; 3]);
        let quad = |y: f64, a: f64, b: f64| {
            // Facing down (-y).
            [
                DVec3::new(a, y, a),
                DVec3::new(b, y, a),
                DVec3::new(b, y, b),
                DVec3::new(a, y, b),
            ]
        };
        s.add_quad(quad(1.0, 0.0, 1.0), ceiling, false);
        s.add_quad(quad(0.995, 0.3, 0.7), lamp, false);
        assert!(s.triangles.iter().all(|t| t.cross().y < 0.0));
        let vs = voxelize(&s, 48).unwrap();
        let area = |m: u32| -> f64 {
            vs.voxels
                .iter()
                .filter(|v| v.material.front() == m)
                .map(|v| v.area[0] as f64)
                .sum()
        };
        // The lamp keeps its area (0.16) up to its rim's voxels; the ceiling loses what
        // the lamp hides.
        assert!((area(lamp) / 0.16 - 1.0).abs() < 0.1, "{}", area(lamp));
        assert!(
            (area(ceiling) / 0.84 - 1.0).abs() < 0.1,
            "{}",
            area(ceiling)
        );
        let centre = vs.grid().to_grid(DVec3::new(0.51, 0.995, 0.51)).floor();
        let lamp_voxel = vs.find(centre.to_array().map(|c| c as i64));
        let v = vs.voxels[lamp_voxel.expect("a voxel at the lamp's centre")];
        assert_eq!(v.material.front(), lamp);
    }

    #[test]
    fn closed_box_corners_get_a_backing() {
        // Floor and wall meeting at an edge: voxels behind the wall next to the shared
        // edge must exist so lines leaving the corner voxel are stopped.
        let mut s = Scene::new("t");
        let m = s.add_material("white", [0.5; 3], [0.0; 3]);
        s.add_quad(
            [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(1.0, 1.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
            ],
            m,
            false,
        );
        s.add_quad(
            [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(0.0, 1.0, 0.0),
                DVec3::new(0.0, 1.0, 1.0),
                DVec3::new(0.0, 0.0, 1.0),
            ],
            m,
            false,
        );
        let vs = voxelize(&s, 8).unwrap();
        let edge_x = vs.voxels.iter().map(|v| v.pos[0]).min().unwrap();
        assert!(
            vs.voxels
                .iter()
                .any(|v| v.area == [0.0, 0.0] && v.pos[0] == edge_x)
        );
    }
}
