//! Free rims: where a surface ends in mid-air inside a voxel (a plate's edge), the line
//! along which it ends, so that a line through the voxel can tell whether it crosses the
//! surface's plane on the surface or beyond its rim.

use glam::DVec3;

use crate::geom::directions::dominant_axis_f64;
use crate::geom::grid::Grid;
use crate::voxels::claims::{Claim, key};
use crate::voxels::grid_triangle::GridTriangle;
use crate::voxels::model::FreeRim;

/// Footprint coverage this close to 1 is full: rounding, not a rim.
const COVERED: f64 = 1e-4;

/// The rim of the surface through the voxel at `pos`, `owner` its owning triangle, when
/// the voxel's footprint (the square across the normal's dominant axis) is partly
/// covered by the owner's plane and the covered part lies clearly to one side of it (not
/// a strip through its middle, as a plate narrower than a voxel makes). `claims` holds
/// every voxel's claims sorted by key: the plane's triangles through the voxel's column
/// count, since on a steep plane a voxel touches only some of the triangles whose
/// projections cover its footprint (along a quad's diagonal), and that is no rim.
///
/// The rim is taken straight, square to the covered part's centroid offset in the
/// footprint, and placed so that a line along that axis covers what the footprint's
/// covered fraction says: the sweep splits each line linearly across its cross-section
/// (see `transport::rim`).
pub(crate) fn free_rim(
    pos: [u32; 3],
    claims: &[(u64, Claim)],
    (tris, planes): (&[GridTriangle], &[u32]),
    owner: usize,
    grid: &Grid,
) -> Option<FreeRim> {
    let centre = DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64) + 0.5;
    let w = dominant_axis_f64(tris[owner].normal);
    let mut column: Vec<u32> = Vec::new();
    for step in -2i64..=2 {
        let mut p = pos.map(i64::from);
        p[w] += step;
        if p[w] < 0 || p[w] >= i64::from(grid.dims[w]) {
            continue;
        }
        let k = key(p, grid);
        let from = claims.partition_point(|c| c.0 < k);
        column.extend(
            claims[from..]
                .iter()
                .take_while(|c| c.0 == k)
                .filter(|c| !c.1.backing && planes[c.1.tri as usize] == planes[owner])
                .map(|c| c.1.tri),
        );
    }
    column.sort_unstable();
    column.dedup();
    let (mut area, mut moment) = (0.0, DVec3::ZERO);
    for &tri in &column {
        let (a, offset) = tris[tri as usize].footprint_moment(centre);
        area += a;
        moment += offset * a;
    }
    // Triangles meeting inside the footprint (a quad's diagonal) cover it in parts whose
    // sum can round just under 1: that is no rim.
    if area <= 0.0 || area >= 1.0 - COVERED {
        return None;
    }
    let offset = moment / area;
    // A half-plane covering `area` of the square along an axis has its centroid
    // (1 - area) / 2 from the centre; much less means both sides are open.
    if offset.length() < 0.25 * (1.0 - area) / 2.0 {
        return None;
    }
    let t = &tris[owner];
    let n = t.normal;
    let towards = offset.normalize(); // in the footprint, its `w` component 0
    let width: f64 = (0..3).filter(|&k| k != w).map(|k| towards[k].abs()).sum();
    // The footprint centre's distance from the rim's footprint, positive inside.
    let inside = (area - 0.5) * width;
    // Footprint points and directions lifted onto the owner's plane along `w`.
    let lift_point = |p: DVec3| {
        let mut q = p;
        q[w] = (t.offset - (0..3).filter(|&k| k != w).map(|k| n[k] * p[k]).sum::<f64>()) / n[w];
        q
    };
    let lift_direction = |d: DVec3| {
        let mut q = d;
        q[w] = -(0..3).filter(|&k| k != w).map(|k| n[k] * d[k]).sum::<f64>() / n[w];
        q
    };
    let on_rim = lift_point(centre - towards * inside);
    let along = {
        let mut a = DVec3::ZERO;
        let (u, v) = match w {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        a[u] = -towards[v];
        a[v] = towards[u];
        lift_direction(a).normalize()
    };
    let mut into = n.cross(along).normalize();
    if into.dot(towards) < 0.0 {
        into = -into;
    }
    let from_rim = centre - on_rim;
    let offset = from_rim - along * from_rim.dot(along);
    Some(FreeRim {
        axis: along.as_vec3(),
        into: into.as_vec3(),
        offset: offset.as_vec3(),
    })
}
