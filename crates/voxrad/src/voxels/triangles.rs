//! Conservative, leak-free voxelisation of triangles into surface voxels.
//!
//! **Leaks.** The solver's lines are naive (26-connected): consecutive voxels of a line are
//! 26-neighbours, and the segment between their centres lies in the union of their two
//! closed cubes. A voxel is therefore made a surface voxel when its *closed* cube meets the
//! triangle (a separating-axis test): any line whose centre-to-centre polyline crosses a
//! surface then holds a voxel of that surface, so a wall of any orientation stops all light.
//!
//! **Corners.** Where two surfaces meet (a floor and a wall), a voxel can lie in both, and a
//! line leaving it through the back of the other surface would step straight into empty
//! space. Around such voxels each one-sided surface gets a *backing*: the 26-neighbours
//! behind it, under its footprint, become blocking voxels of that surface (zero area).
//!
//! **Ownership.** A voxel touched by several triangles takes the nearest one's normal,
//! material and plane (ties by triangle order): coplanar primitives sharing an edge leave no
//! gap and no double voxel. A surface facing the other way through the same voxel (a thin
//! box, a two-sided quad) becomes the voxel's back side. Each side carries the exact area of
//! the triangles clipped to the voxel, so the voxels' areas add up to the scene's.

use std::collections::{HashMap, HashSet};

use glam::{DVec3, Vec3};

use crate::base::error::Result;
use crate::geom::grid::Grid;
use crate::scene::Material;
use crate::scene::Scene;
use crate::voxels::claims::{Claim, cover, key, neighbours, resolve, unkey};
use crate::voxels::edges::{convex_edge, on_an_edge};
use crate::voxels::free_rim::free_rim;
use crate::voxels::grid_triangle::GridTriangle;
use crate::voxels::model::{EdgeSurface, FreeRim, NO_PROXY, NO_SURFACE, Voxel, VoxelScene};
use crate::voxels::planes::{plane_ids, smooth_surface_ids};
use crate::voxels::proxies::{near_other_surface, nearest_surface_voxel};

/// The triangles of `scene` voxelised on `grid`.
pub(crate) fn voxelize_triangles(scene: &Scene, grid: Grid) -> Result<VoxelScene> {
    let tris: Vec<GridTriangle> = scene
        .triangles
        .iter()
        .filter_map(|t| GridTriangle::new(t, &grid))
        .collect();
    let planes = plane_ids(&tris);
    let smooth_ids = smooth_surface_ids(&tris, &planes);
    let mut claims = surface_claims(&tris, &grid);
    add_backings(&mut claims, &tris, &planes, &grid);
    let built = Built::from_claims(&claims, &tris, &planes, &smooth_ids, &grid);
    Ok(built.into_scene(grid, scene.materials.clone(), &planes))
}

/// Every (voxel, triangle) whose closed cube and triangle meet, by voxel key and then
/// triangle.
fn surface_claims(tris: &[GridTriangle], grid: &Grid) -> Vec<(u64, Claim)> {
    let mut claims: Vec<(u64, Claim)> = Vec::new();
    for (ti, t) in tris.iter().enumerate() {
        t.for_each_touched_voxel(grid, |p, area, dist| {
            claims.push((
                key(p, grid),
                Claim {
                    tri: ti as u32,
                    dist,
                    area,
                    backing: false,
                },
            ));
        });
    }
    claims.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.tri.cmp(&b.1.tri)));
    claims
}

/// Adds the backings around voxels shared by non-coplanar surfaces: each one-sided
/// surface through such a voxel claims the empty 26-neighbours behind it, under its
/// footprint, for its nearest triangle. The claims stay sorted.
fn add_backings(
    claims: &mut Vec<(u64, Claim)>,
    tris: &[GridTriangle],
    planes: &[u32],
    grid: &Grid,
) {
    let surface: HashSet<u64> = claims.iter().map(|c| c.0).collect();
    let mut backing: HashMap<u64, Claim> = HashMap::new();
    for group in claims.chunk_by(|a, b| a.0 == b.0) {
        let first_plane = planes[group[0].1.tri as usize];
        if group
            .iter()
            .all(|c| planes[c.1.tri as usize] == first_plane)
        {
            continue;
        }
        let p = unkey(group[0].0, grid);
        for c in group {
            let t = &tris[c.1.tri as usize];
            if t.two_sided {
                continue;
            }
            for n in neighbours(p) {
                if !grid.contains(n) {
                    continue;
                }
                let k = key(n, grid);
                if surface.contains(&k) {
                    continue;
                }
                let centre = DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64) + 0.5;
                if t.normal.dot(centre) - t.offset >= 0.0 || !t.backing_touches(centre) {
                    continue;
                }
                let dist = t.distance(centre);
                let entry = backing.entry(k).or_insert(Claim {
                    tri: c.1.tri,
                    dist,
                    area: 0.0,
                    backing: true,
                });
                if dist < entry.dist {
                    entry.tri = c.1.tri;
                    entry.dist = dist;
                }
            }
        }
    }
    claims.extend(backing);
    claims.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.tri.cmp(&b.1.tri)));
}

/// Every surface through an edge voxel: `(normal, height of the centre over its plane,
/// plane, area inside the voxel)`, one entry per plane.
type EdgeClaims = Vec<(Vec3, f32, u32, f32)>;

/// The voxels the claims make, in key order, which is (x, y, z) order: voxel indices
/// are final here. Per voxel what [`VoxelScene`] keeps, and what its proxies are found by.
#[derive(Default)]
struct Built {
    voxels: Vec<Voxel>,
    coverage: Vec<f32>,
    height: Vec<f32>,
    back_height: Vec<f32>,
    smooth: Vec<u32>,
    /// Backing and edge voxels show another voxel's radiosity.
    needs_proxy: Vec<bool>,
    /// The smooth surface of the voxel's owning triangle, even where `smooth` has none.
    owner_smooth: Vec<u32>,
    /// Edge voxels: the voxel, its surfaces, and where each face leaves a convex edge.
    edges: Vec<(u32, EdgeClaims, Option<[Vec3; 2]>)>,
    /// Partly covered voxels: where their surface's rim runs.
    rims: Vec<(u32, FreeRim)>,
}

impl Built {
    fn from_claims(
        claims: &[(u64, Claim)],
        tris: &[GridTriangle],
        planes: &[u32],
        smooth_ids: &[u32],
        grid: &Grid,
    ) -> Built {
        let mut b = Built::default();
        for group in claims.chunk_by(|a, b| a.0 == b.0) {
            let pos = unkey(group[0].0, grid);
            let (voxel, owner) = resolve(pos, group, tris, planes);
            let owner = owner as usize;
            let centre = DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64) + 0.5;
            let h = tris[owner].normal.dot(centre) - tris[owner].offset;
            b.height.push(h as f32);
            // The back side's own plane: the opposite face of a thin slab, or the same plane.
            let back = group
                .iter()
                .map(|c| c.1)
                .filter(|c| {
                    !c.backing && tris[c.tri as usize].normal.dot(tris[owner].normal) < -0.5
                })
                .min_by(|a, b| a.dist.total_cmp(&b.dist).then(a.tri.cmp(&b.tri)));
            b.back_height.push(match back {
                Some(c) if !tris[owner].two_sided => {
                    let t = &tris[c.tri as usize];
                    (t.normal.dot(centre) - t.offset) as f32
                }
                _ => -h as f32,
            });
            let edge = on_an_edge(group, tris, smooth_ids);
            let backing = group.iter().all(|c| c.1.backing);
            b.needs_proxy.push(backing || edge);
            // A backing voxel lies inside the body: a line reaching it has crossed the
            // surface, so it stays an occluder; so does an edge, where surfaces meet.
            b.owner_smooth.push(smooth_ids[owner]);
            b.smooth.push(if backing || edge {
                NO_SURFACE
            } else {
                smooth_ids[owner]
            });
            // Where surfaces meet, the voxel is not a free edge: it covers the whole line.
            let coverage = if edge { 1.0 } else { cover(pos, group, tris) };
            if coverage < 1.0 && !backing {
                if let Some(rim) = free_rim(pos, claims, (tris, planes), owner, grid) {
                    b.rims.push((b.voxels.len() as u32, rim));
                }
            }
            b.coverage.push(coverage);
            if edge {
                let sides = edge_claims(group, tris, planes, centre);
                let leaves = convex_edge(group, tris, planes, &sides);
                b.edges.push((b.voxels.len() as u32, sides, leaves));
            }
            b.voxels.push(voxel);
        }
        b
    }

    /// The voxel scene: edge voxels on planes of their own, each edge surface's proxy,
    /// the free edges' coverage, and the proxies of backing and edge voxels.
    fn into_scene(self, grid: Grid, materials: Vec<Material>, planes: &[u32]) -> VoxelScene {
        let mut vs = VoxelScene::new(grid, self.voxels, materials);
        vs.coverage = self.coverage;
        vs.height = self.height;
        vs.back_height = self.back_height;
        vs.smooth = self.smooth;
        let (needs_proxy, owner_smooth) = (self.needs_proxy, self.owner_smooth);
        let owner_planes: Vec<u32> = vs.voxels.iter().map(|v| v.plane).collect();
        // An edge voxel belongs to no single plane: nobody passes through it as their own.
        let first_free = planes.iter().max().map_or(0, |m| m + 1);
        for (plane, (i, _, _)) in (first_free..).zip(&self.edges) {
            vs.voxels[*i as usize].plane = plane;
        }
        let owners = (&owner_planes[..], &owner_smooth[..]);
        vs.edges = self
            .edges
            .into_iter()
            .map(|(i, sides, leaves)| {
                let surfaces = sides
                    .into_iter()
                    .enumerate()
                    .map(|(k, (normal, height, plane, area))| EdgeSurface {
                        normal,
                        height,
                        area,
                        leaves_along: leaves.map_or(Vec3::ZERO, |l| l[k]),
                        plane,
                        proxy: nearest_surface_voxel(
                            &vs,
                            i as usize,
                            (plane, NO_SURFACE, normal),
                            &needs_proxy,
                            owners,
                        )
                        .map(|j| j as u32),
                    })
                    .collect();
                (i, surfaces)
            })
            .collect();
        // A partly covered voxel next to another surface is not on a free edge: the line's
        // uncovered part meets that surface right there.
        for i in 0..vs.voxels.len() {
            if vs.coverage[i] < 1.0 && near_other_surface(&vs, i, &owner_planes) {
                vs.coverage[i] = 1.0;
            }
        }
        vs.rims = self
            .rims
            .into_iter()
            .filter(|&(i, _)| vs.coverage[i as usize] < 1.0)
            .collect();
        for i in 0..vs.voxels.len() {
            if needs_proxy[i] {
                let surface = (owner_planes[i], owner_smooth[i], vs.voxels[i].normal);
                vs.proxy[i] = nearest_surface_voxel(&vs, i, surface, &needs_proxy, owners)
                    .map_or(NO_PROXY, |j| j as u32);
            }
        }
        vs
    }
}

/// Every surface through the edge voxel at `centre` whose claims are `group`, for
/// deciding which side a viewer sees.
fn edge_claims(
    group: &[(u64, Claim)],
    tris: &[GridTriangle],
    planes: &[u32],
    centre: DVec3,
) -> EdgeClaims {
    let mut sides: EdgeClaims = Vec::new();
    for c in group.iter().filter(|c| !c.1.backing) {
        let t = &tris[c.1.tri as usize];
        let plane = planes[c.1.tri as usize];
        match sides.iter_mut().find(|s| s.2 == plane) {
            Some(side) => side.3 += c.1.area as f32,
            None => sides.push((
                t.normal.as_vec3(),
                (t.normal.dot(centre) - t.offset) as f32,
                plane,
                c.1.area as f32,
            )),
        }
    }
    sides
}
