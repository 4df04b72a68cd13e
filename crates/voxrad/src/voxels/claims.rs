//! Claims: every (voxel, triangle) whose closed cube and triangle meet, and how the
//! claims on one voxel decide what it is (owner, back side, areas, coverage).

use glam::DVec3;

use crate::geom::grid::Grid;
use crate::voxels::grid_triangle::GridTriangle;
use crate::voxels::model::{SideMaterials, Voxel};

/// Fraction of the voxel's footprint covered by its surface claims, each measured in the
/// projection along its own dominant normal axis (capped at 1). Backing voxels count as
/// covered: they stand for the surface in front of them.
pub(crate) fn cover(pos: [u32; 3], group: &[(u64, Claim)], tris: &[GridTriangle]) -> f32 {
    if group.iter().all(|c| c.1.backing) {
        return 1.0;
    }
    let centre = DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64) + 0.5;
    let total: f64 = group
        .iter()
        .filter(|c| !c.1.backing)
        .map(|c| tris[c.1.tri as usize].footprint_coverage(centre))
        .sum();
    total.min(1.0) as f32
}

/// One triangle touching one voxel.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Claim {
    pub tri: u32,
    /// Distance from the voxel centre to the triangle, grid units.
    pub dist: f64,
    /// Area of the triangle inside the voxel's cube, scene units squared.
    pub area: f64,
    pub backing: bool,
}

/// Decide the voxel made by a group of claims on one position.
/// The voxel a group of claims makes, and the triangle that owns it.
pub(crate) fn resolve(
    pos: [u32; 3],
    group: &[(u64, Claim)],
    tris: &[GridTriangle],
    planes: &[u32],
) -> (Voxel, u32) {
    let nearest = |backing: bool| {
        group
            .iter()
            .map(|c| c.1)
            .filter(|c| c.backing == backing)
            .min_by(|a, b| a.dist.total_cmp(&b.dist).then(a.tri.cmp(&b.tri)))
    };
    let first = nearest(false)
        .or_else(|| nearest(true))
        .expect("a claim group is never empty");
    let centre = DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64) + 0.5;
    let height = |c: &Claim| {
        let t = &tris[c.tri as usize];
        t.normal.dot(centre) - t.offset
    };
    let parallel = |c: &Claim, by: &Claim| {
        let (a, b) = (&tris[c.tri as usize], &tris[by.tri as usize]);
        a.normal.dot(b.normal) > PARALLEL
    };
    // `by`'s surface stands in front of `c`'s: parallel, facing the same way, further
    // along the normal (not merely coplanar within rounding).
    let hides = |c: &Claim, by: &Claim| parallel(c, by) && height(c) - height(by) > 1e-3;
    // Of parallel surfaces facing the same way through one voxel (a lamp hung just under
    // a ceiling, closer than the plane merging's quarter voxel), the front one is what
    // its side sees: it owns the voxel, not the nearest, and the one behind is hidden.
    let owner = group
        .iter()
        .map(|c| c.1)
        .filter(|c| !c.backing && !first.backing && parallel(c, &first))
        .chain([first])
        .min_by(|a, b| {
            height(a)
                .total_cmp(&height(b))
                .then(a.dist.total_cmp(&b.dist))
                .then(a.tri.cmp(&b.tri))
        })
        .expect("the nearest claim is a candidate");
    let t = &tris[owner.tri as usize];
    let back = if t.two_sided {
        Some(t.material)
    } else {
        group
            .iter()
            .map(|c| c.1)
            .filter(|c| !c.backing && tris[c.tri as usize].normal.dot(t.normal) < -0.5)
            .min_by(|a, b| a.dist.total_cmp(&b.dist).then(a.tri.cmp(&b.tri)))
            .map(|c| tris[c.tri as usize].material)
    };
    let mut area = [0.0f64; 2];
    // A surface hidden behind the owner's (see above) carries no light here.
    for c in group
        .iter()
        .map(|c| c.1)
        .filter(|c| !c.backing && !hides(c, &owner))
    {
        let ct = &tris[c.tri as usize];
        let side = if ct.normal.dot(t.normal) < 0.0 && back.is_some() {
            1
        } else {
            0
        };
        area[side] += c.area;
        if ct.two_sided && back.is_some() {
            area[1 - side] += c.area;
        }
    }
    let voxel = Voxel {
        pos,
        normal: t.normal.as_vec3(),
        plane: planes[owner.tri as usize],
        material: SideMaterials::new(t.material, back),
        area: area.map(|a| a as f32),
    };
    (voxel, owner.tri)
}

/// Normals closer than this (cosine) are parallel for [`resolve`].
const PARALLEL: f64 = 1.0 - 1e-6;

pub(crate) fn key(p: [i64; 3], grid: &Grid) -> u64 {
    let [_, dy, dz] = grid.dims.map(|d| d as u64);
    (p[0] as u64 * dy + p[1] as u64) * dz + p[2] as u64
}

pub(crate) fn unkey(k: u64, grid: &Grid) -> [u32; 3] {
    let [_, dy, dz] = grid.dims.map(|d| d as u64);
    [
        (k / (dy * dz)) as u32,
        ((k / dz) % dy) as u32,
        (k % dz) as u32,
    ]
}

pub(crate) fn neighbours(p: [u32; 3]) -> impl Iterator<Item = [i64; 3]> {
    let p = p.map(|c| c as i64);
    (-1..=1).flat_map(move |dx| {
        (-1..=1).flat_map(move |dy| {
            (-1..=1)
                .filter(move |&dz| (dx, dy, dz) != (0, 0, 0))
                .map(move |dz| [p[0] + dx, p[1] + dy, p[2] + dz])
        })
    })
}
