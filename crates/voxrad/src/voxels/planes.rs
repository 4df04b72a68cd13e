//! Plane ids and curved smooth surface ids per triangle: which voxels a line passes
//! through as its own surface's.

use std::collections::HashMap;

use glam::DVec3;

use crate::geom::triangle::CREASE;
use crate::voxels::grid_triangle::GridTriangle;
use crate::voxels::model::NO_SURFACE;

/// Curved smooth surface id per triangle (`NO_SURFACE` for none): the connected pieces of
/// triangles sharing an edge (vertices welded by position) across which the normal turns
/// by less than [`CREASE`], except the pieces that lie in one plane, which the plane ids
/// already pass through.
pub(crate) fn smooth_surface_ids(tris: &[GridTriangle], planes: &[u32]) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..tris.len() as u32).collect();
    fn root(parent: &mut [u32], mut a: u32) -> u32 {
        while parent[a as usize] != a {
            let up = parent[parent[a as usize] as usize];
            parent[a as usize] = up;
            a = up;
        }
        a
    }
    let mut vertices: HashMap<[u64; 3], u32> = HashMap::new();
    let mut edges: HashMap<(u32, u32), u32> = HashMap::new();
    for (ti, t) in tris.iter().enumerate() {
        let ids = t.v.map(|v| {
            let next = vertices.len() as u32;
            *vertices
                .entry([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
                .or_insert(next)
        });
        for k in 0..3 {
            let (a, b) = (ids[k], ids[(k + 1) % 3]);
            if a == b {
                continue;
            }
            let other = *edges.entry((a.min(b), a.max(b))).or_insert(ti as u32);
            if other != ti as u32 && tris[other as usize].normal.dot(t.normal) >= CREASE {
                let (ra, rb) = (root(&mut parent, other), root(&mut parent, ti as u32));
                parent[ra.max(rb) as usize] = ra.min(rb);
            }
        }
    }
    let roots: Vec<u32> = (0..tris.len() as u32)
        .map(|t| root(&mut parent, t))
        .collect();
    // A piece is curved when its triangles lie in more than one plane.
    let mut first_plane: HashMap<u32, (u32, bool)> = HashMap::new();
    for (t, &r) in roots.iter().enumerate() {
        let entry = first_plane.entry(r).or_insert((planes[t], false));
        if entry.0 != planes[t] {
            entry.1 = true;
        }
    }
    roots
        .iter()
        .map(|r| if first_plane[r].1 { *r } else { NO_SURFACE })
        .collect()
}

/// Plane id per triangle: coplanar triangles (either orientation) share one.
///
/// "Coplanar" has a tolerance: a quad given slightly out of plane (the published Cornell
/// box's left wall is 3 mm off) must not shadow itself at grazing angles. A triangle joins
/// a plane when their normals are within half a degree and its vertices lie within a
/// quarter voxel of it.
pub(crate) fn plane_ids(tris: &[GridTriangle]) -> Vec<u32> {
    const CELL_N: f64 = 0.02;
    const CELL_D: f64 = 2.0;
    let canonical = |n: DVec3, d: f64| {
        let a = n.abs();
        let dom = if a.x >= a.y && a.x >= a.z {
            n.x
        } else if a.y >= a.z {
            n.y
        } else {
            n.z
        };
        let s = if dom < 0.0 { -1.0 } else { 1.0 };
        (n * s, d * s)
    };
    let cell = |n: DVec3, d: f64| {
        [
            (n.x / CELL_N).round() as i64,
            (n.y / CELL_N).round() as i64,
            (n.z / CELL_N).round() as i64,
            (d / CELL_D).round() as i64,
        ]
    };
    let mut planes: Vec<(DVec3, f64)> = Vec::new();
    let mut grid: HashMap<[i64; 4], Vec<u32>> = HashMap::new();
    tris.iter()
        .map(|t| {
            let (n, d) = canonical(t.normal, t.offset);
            let c = cell(n, d);
            let mut found = None;
            'search: for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        for dd in -1..=1 {
                            let key = [c[0] + dx, c[1] + dy, c[2] + dz, c[3] + dd];
                            for &id in grid.get(&key).map_or(&[][..], Vec::as_slice) {
                                let (pn, pd) = planes[id as usize];
                                let close = t.v.iter().all(|v| (pn.dot(*v) - pd).abs() <= 0.25);
                                if pn.dot(n) >= 0.99996 && close {
                                    found = Some(id);
                                    break 'search;
                                }
                            }
                        }
                    }
                }
            }
            found.unwrap_or_else(|| {
                let id = planes.len() as u32;
                planes.push((n, d));
                grid.entry(c).or_default().push(id);
                id
            })
        })
        .collect()
}
