//! Edge voxels, where surfaces that are not parallel meet: which are edges, and which
//! edges are convex (a box's), whose voxels lines may partly pass.

use glam::{DVec3, Vec3};

use crate::geom::triangle::CREASE;
use crate::voxels::claims::Claim;
use crate::voxels::grid_triangle::GridTriangle;
use crate::voxels::model::NO_SURFACE;

/// Whether surfaces that are not parallel meet in this voxel (an edge or corner where a
/// floor meets a wall). Such a voxel stands on both surfaces, so what its centre sees is
/// not what either surface sees; it shows the radiosity of a neighbour instead.
///
/// Triangles of one curved smooth surface (`smooth`, per triangle) do not make an edge
/// however they turn within the voxel: a scanned mesh's triangles, smaller than a voxel,
/// turn by more than the crease angle from each other at random, and the bunny's voxels
/// that counted as edges (714 of its 12 496 at resolution 256), with their backings, hid
/// 6 % of the hemisphere from the surface around them.
pub(crate) fn on_an_edge(group: &[(u64, Claim)], tris: &[GridTriangle], smooth: &[u32]) -> bool {
    let mut surface = group
        .iter()
        .filter(|c| !c.1.backing)
        .map(|c| c.1.tri as usize);
    let Some(first) = surface.next() else {
        return false;
    };
    let (n, s) = (tris[first].normal, smooth[first]);
    surface.any(|t| (s == NO_SURFACE || smooth[t] != s) && tris[t].normal.dot(n).abs() < CREASE)
}

/// For an edge voxel whose two surfaces (`sides`, by plane) meet in a convex edge, each
/// one lying wholly behind the other's plane: the direction in which each leaves the edge.
/// `None` for concave edges, where a line through the voxel always meets one surface or
/// the other, and for crossings, corners and two-sided sheets, which keep full coverage.
pub(crate) fn convex_edge(
    group: &[(u64, Claim)],
    tris: &[GridTriangle],
    planes: &[u32],
    sides: &[(Vec3, f32, u32, f32)],
) -> Option<[Vec3; 2]> {
    // A vertex this close to the other plane (voxels) counts as on the edge.
    const ON_EDGE: f64 = 1e-6;
    let [a, b] = sides else {
        return None;
    };
    let claims = |plane: u32| {
        group
            .iter()
            .filter(move |c| !c.1.backing && planes[c.1.tri as usize] == plane)
            .map(|c| &tris[c.1.tri as usize])
    };
    // A plane id stands for both orientations of a plane: a side whose claims face
    // both ways (a box resting on another's top) is no face of one body.
    let plane_of = |plane: u32| {
        let first = claims(plane).next()?;
        claims(plane)
            .all(|t| t.normal.dot(first.normal) > 0.99)
            .then_some((first.normal, first.offset))
    };
    let (na, oa) = plane_of(a.2)?;
    let (nb, ob) = plane_of(b.2)?;
    let behind = |plane: u32, (n, o): (DVec3, f64)| {
        let mut deepest = 0.0f64;
        for t in claims(plane) {
            if t.two_sided {
                return false;
            }
            for v in t.v {
                let g = n.dot(v) - o;
                if g > ON_EDGE {
                    return false;
                }
                deepest = deepest.min(g);
            }
        }
        deepest < -ON_EDGE
    };
    if !behind(a.2, (nb, ob)) || !behind(b.2, (na, oa)) {
        return None;
    }
    let axis = na.cross(nb).normalize();
    let leaving = |n: DVec3, other: DVec3| {
        let u = axis.cross(n).normalize();
        if other.dot(u) < 0.0 { u } else { -u }
    };
    Some([leaving(na, nb).as_vec3(), leaving(nb, na).as_vec3()])
}
