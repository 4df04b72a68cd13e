//! Lines passing the proud voxels of a curved mesh.
//!
//! A curved mesh's conservative voxels stand up to a voxel proud of its surface, so a
//! line grazing the surface would meet it early and the body would hide a voxel's width
//! more of what lies behind it (the sky under an animal's belly, the ground past a leg).
//! Here a line meets a curved voxel where it crosses the voxel's local plane:
//!
//! * **Cover.** The discrete line through voxel `q` stands for the real lines crossing
//!   `q`'s square in its slice (square to the direction's dominant axis). `q` covers the
//!   part of them that cross its plane within its own slice ([`crossing_cover`]); the
//!   rest passes on.
//! * **Exit.** The part passed sees past the run that `q` starts (the surface's next
//!   voxels along the line) only where the line leaves that run into an empty cell on the
//!   viewer's side of the run's last voxel's plane ([`Prepared::curved_closed`]). Such a
//!   cell touches no triangle of the surface, so the real lines there have not crossed
//!   it. Otherwise (the line goes on into the body, or meets another voxel at once) the
//!   run covers the whole line, as before. So a closed surface never lets light through.
//! * **Past a run.** A curved voxel met past a run, where the sweep looks no further,
//!   covers all of the line there: what it would pass meets the surface again.
//! * **Own run.** A receiver's voxel may stand behind its own surface (an inward-facing
//!   shell's voxels stand outside it), so its line, passing its own run, may leave the
//!   surface's back: into an empty cell behind the plane of the run's last voxel, as the
//!   receiver sees it ([`turns_back`]). The real line from its surface point meets the
//!   surface there instead, and the receiver sees that voxel's side facing it. Before,
//!   a closed inward shell under a sky let up to 8.6e-3 of it onto its own inner sides.
//! * **The receiver's line.** Covers are measured about the real line from the
//!   receiver's surface point where it crosses the voxel's slice ([`in_slice`]), the
//!   centre of the real lines the receiver's discrete line stands for.
//! * **Own surface.** A receiver behind the plane of a voxel of its own smooth surface
//!   meets it from the side its real line crosses the voxel's slice on
//!   ([`Prepared::curved_front`]): on a convex body every receiver stands behind the
//!   planes of the others, yet its lines rise above them. Elsewhere the side is where the
//!   receiver stands, so a line that has crossed a closed surface stays closed.
//!
//! [`Prepared::curved_front`]: crate::transport::prepared::Prepared::curved_front
//!
//! Only voxels of a mesh's curved surface whose normal turns by more than a degree from
//! a neighbour's take the rule ([`passing_voxels`]): a nearly flat mesh stays with the
//! plane rules, which are exact for it, and voxel solids are left out, since their voxels
//! are the body's own cells and stand nowhere proud of it (on a labelled sphere under a
//! lamp the rule made the lamp see 13 % less of the sphere than it intercepts).
//! Edge, backing and rim voxels keep their own rules.

use glam::Vec3;
use rayon::prelude::*;

use crate::geom::directions::dominant_axis_f32;
use crate::voxels::model::VoxelScene;

/// Normals of neighbouring voxels closer than this (cosine of 1 degree) count as one
/// plane: the surface is not bent there.
const BENT_COS: f32 = 0.999_85;

/// Per voxel: whether lines may pass part of it (see the module's notes).
pub(crate) fn passing_voxels(scene: &VoxelScene) -> Vec<bool> {
    let voxels = scene.voxels();
    (0..voxels.len())
        .into_par_iter()
        .map(|i| {
            let Some(s) = scene.curved_mesh_surface(i) else {
                return false;
            };
            if scene.proxy(i).is_some()
                || scene.edge_surfaces(i).is_some()
                || scene.free_rim(i).is_some()
            {
                return false;
            }
            let p = voxels[i].pos.map(i64::from);
            let n = voxels[i].normal;
            (-1..=1i64).any(|dx| {
                (-1..=1i64).any(|dy| {
                    (-1..=1i64).any(|dz| {
                        scene
                            .find([p[0] + dx, p[1] + dy, p[2] + dz])
                            .is_some_and(|j| {
                                scene.smooth_surface(j) == Some(s)
                                    && voxels[j].normal.dot(n) < BENT_COS
                            })
                    })
                })
            })
        })
        .collect()
}

/// The last voxel of a curved voxel's run along a line: its smooth surface, grid
/// position, normal and front height.
#[derive(Clone, Copy)]
pub(crate) struct RunEnd {
    pub smooth: u32,
    pub pos: [i64; 3],
    pub normal: Vec3,
    pub height: f32,
}

impl RunEnd {
    /// How far cell `cell`'s centre stands in front of this voxel's plane.
    #[inline]
    fn height_of(&self, cell: [i64; 3]) -> f32 {
        let d = Vec3::new(
            (cell[0] - self.pos[0]) as f32,
            (cell[1] - self.pos[1]) as f32,
            (cell[2] - self.pos[2]) as f32,
        );
        self.normal.dot(d) + self.height
    }
}

/// Whether the run of a curved voxel on smooth surface `smooth`, which ends at `far`,
/// covers the part of a line its first voxel passes: unless the line leaves `far` into
/// cell `exit`, empty (`exit_empty`) and on the viewer's side of `far`'s plane (`front`:
/// the viewer stands in front of the first voxel's plane).
#[inline]
pub(crate) fn run_covers(
    smooth: u32,
    far: RunEnd,
    exit: [i64; 3],
    exit_empty: bool,
    front: bool,
) -> bool {
    if !exit_empty || far.smooth != smooth {
        return true;
    }
    let s = far.height_of(exit);
    if front { s <= 0.0 } else { s >= 0.0 }
}

/// Where the real line from a receiver's surface point at `at` (from a voxel's centre)
/// along `d` crosses the voxel's slice, from the voxel's centre: the centre of the real
/// lines the receiver's discrete line stands for there.
#[inline]
pub(crate) fn in_slice(at: Vec3, d: Vec3) -> Vec3 {
    let dominant = dominant_axis_f32(d);
    at - d * (at[dominant] / d[dominant])
}

/// Whether a receiver on side `side` of a curved run, which ends at `end`, turns its line
/// behind the surface: the line leaves `end` into cell `exit`, empty (`exit_empty`) and
/// behind `end`'s plane as that side sees it.
#[inline]
pub(crate) fn turns_back(end: RunEnd, exit: [i64; 3], exit_empty: bool, side: usize) -> bool {
    if !exit_empty {
        return false;
    }
    let s = end.height_of(exit);
    if side == 0 { s < 0.0 } else { s > 0.0 }
}

/// `4 a b` times the CDF of `A + B` at `x`, `A` uniform on `[-a, a]` and `B` on `[-b, b]`.
#[inline]
fn scaled_sum_cdf(x: f32, a: f32, b: f32) -> f32 {
    let ramp = |t: f32| {
        let t = t.max(0.0);
        0.5 * t * t
    };
    ramp(x + a + b) - ramp(x + a - b) - ramp(x - a + b) + ramp(x - a - b)
}

/// The part of the real lines along `d` through a voxel's slice square that cross its
/// plane (`normal . u = -height` about its centre) within its own slice.
///
/// Over the square, `normal . u` (in-slice components) is the sum of two uniform
/// variables; the crossing lies within half a slice when that sum is within
/// `-height +- reach`, `reach = |normal . d| / (2 |d_dominant|)`.
#[inline]
pub(crate) fn crossing_cover(normal: Vec3, height: f32, d: Vec3) -> f32 {
    let dominant = dominant_axis_f32(d);
    let (e, f) = ((dominant + 1) % 3, (dominant + 2) % 3);
    let reach = 0.5 * normal.dot(d).abs() / d[dominant].abs();
    // Floored so that a plane square to the line (a + b = 0) keeps a smooth CDF.
    let a = (0.5 * normal[e].abs()).max(1e-4);
    let b = (0.5 * normal[f].abs()).max(1e-4);
    let hi = scaled_sum_cdf(-height + reach, a, b).min(4.0 * a * b);
    let lo = scaled_sum_cdf(-height - reach, a, b).min(4.0 * a * b);
    ((hi - lo) / (4.0 * a * b)).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::Scene;
    use crate::scene::solid::Solid;
    use crate::voxels::voxelize::voxelize;
    use glam::DVec3;

    #[test]
    fn only_a_bent_mesh_passes_lines() {
        let mut s = Scene::new("t");
        let m = s.add_material("white", [0.5; 3], [0.0; 3]);
        // A quarter cylinder of 36 strips, 2.5 degrees apart: a curved mesh.
        let arc = |k: u32| {
            let a = f64::from(k) * std::f64::consts::FRAC_PI_2 / 36.0;
            DVec3::new(0.5 + 0.4 * a.cos(), 0.1 + 0.4 * a.sin(), 0.0)
        };
        for k in 0..36 {
            let (a, b) = (arc(k), arc(k + 1));
            s.add_quad([a, a + DVec3::Z * 0.5, b + DVec3::Z * 0.5, b], m, false);
        }
        // A box and a quad (flat), and a labelled ball (a solid: its cells are the body).
        s.add_box(DVec3::new(0.0, 0.6, 0.1), DVec3::new(0.3, 0.9, 0.4), m);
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
        let n = 10u32;
        let labels = (0..n * n * n)
            .map(|k| {
                let p = DVec3::new(f64::from(k % n), f64::from(k / n % n), f64::from(k / n / n));
                u16::from((p + 0.5 - f64::from(n) / 2.0).length() <= 4.0)
            })
            .collect();
        s.solids.push(Solid {
            origin: DVec3::new(0.6, 0.6, 0.6),
            voxel_size: 0.03,
            dims: [n; 3],
            labels,
            materials: vec![u32::MAX, m],
        });
        let vs = voxelize(&s, 48).unwrap();
        let passing = passing_voxels(&vs);
        let h = vs.grid().voxel_size;
        let (mut on_arc, mut passes) = (0, 0);
        for (i, v) in vs.voxels().iter().enumerate() {
            let c = vs.grid().origin + (DVec3::from(v.pos.map(f64::from)) + 0.5) * h;
            let arc_voxel =
                c.z < 0.5 && ((c - DVec3::new(0.5, 0.1, c.z)).length() - 0.4).abs() < 1.5 * h;
            if !arc_voxel {
                assert!(
                    !passing[i],
                    "a voxel off the curved mesh passes lines, at {c}"
                );
            } else if vs.curved_mesh_surface(i).is_some() {
                on_arc += 1;
                passes += usize::from(passing[i]);
            }
        }
        assert!(
            on_arc > 300 && passes > on_arc * 9 / 10,
            "{passes} of {on_arc} pass"
        );
    }

    #[test]
    fn a_plane_square_to_the_line_covers_it_all_and_one_along_it_none() {
        // A floor through the centre seen from above: every line crosses it in the slice.
        assert!((crossing_cover(Vec3::Y, 0.0, -Vec3::Y) - 1.0).abs() < 1e-5);
        // Half a voxel up or down, still in the slice; beyond it, out of it.
        assert!((crossing_cover(Vec3::Y, 0.45, -Vec3::Y) - 1.0).abs() < 1e-5);
        assert!(crossing_cover(Vec3::Y, 0.55, -Vec3::Y) < 1e-5);
        // Seen edge-on: none.
        assert!(crossing_cover(Vec3::Y, 0.0, Vec3::X) < 1e-5);
    }

    #[test]
    fn a_tilted_plane_covers_the_lines_crossing_it_in_the_slice() {
        // 45 degrees to the line, through the centre: every crossing is within the slice.
        let d = Vec3::new(1.0, -1.0, 0.0).normalize();
        assert!((crossing_cover(Vec3::Y, 0.0, d) - 1.0).abs() < 1e-4);
        // Normal (1, 3, 0) / sqrt(10), line along x: the plane x = -3 y crosses the
        // slice |x| <= 1/2 for |y| <= 1/6, a third of the square.
        let c = crossing_cover(Vec3::new(1.0, 3.0, 0.0).normalize(), 0.0, Vec3::X);
        assert!((c - 1.0 / 3.0).abs() < 1e-3, "{c}");
    }

    #[test]
    fn the_cover_is_a_fraction_that_falls_away_from_the_plane() {
        let n = Vec3::new(0.3, 0.8, 0.52).normalize();
        let d = Vec3::new(0.9, -0.2, 0.4).normalize();
        let mut last = f32::INFINITY;
        for k in 0..20 {
            let c = crossing_cover(n, k as f32 * 0.1, d);
            assert!((0.0..=1.0).contains(&c));
            assert!(c <= last + 1e-6, "{k}: {c} after {last}");
            let mirrored = crossing_cover(n, -(k as f32) * 0.1, d);
            assert!((c - mirrored).abs() < 1e-6, "symmetric: {c}, {mirrored}");
            last = c;
        }
    }
}
