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

use crate::scene::{Material, Scene, Sky, Sun, Triangle};
use crate::{Error, Result};

/// Marks an absent back side.
pub const NO_MATERIAL: u32 = u32::MAX;

const NO_PROXY: u32 = u32::MAX;
/// No curved smooth surface (see [`VoxelScene::smooth_surface`]).
pub(crate) const NO_SURFACE: u32 = u32::MAX;
/// The smooth surface of solid `k` is `SOLID_SURFACES + k`, past any mesh's.
const SOLID_SURFACES: u32 = 1 << 31;

/// Largest accepted resolution (voxels along the longest side).
pub const MAX_RESOLUTION: u32 = 16_384;

/// Empty voxels kept around the scene bounds, so backings and lines near the boundary fit.
const MARGIN: u32 = 2;

/// The voxel grid: voxel `(i, j, k)` covers `origin + voxel_size * [i, i+1] x [j, j+1] x [k, k+1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub origin: DVec3,
    pub voxel_size: f64,
    pub dims: [u32; 3],
}

impl Grid {
    /// A grid with `resolution` voxels across the longest side of `[min, max]`, placed so
    /// that the bounds' faces pass through voxel centres (a wall on the bounds is one voxel
    /// thick rather than two).
    pub fn for_bounds(min: DVec3, max: DVec3, resolution: u32) -> Result<Grid> {
        if resolution == 0 || resolution > MAX_RESOLUTION {
            return Err(Error::input(format!(
                "resolution: must be in 1..={MAX_RESOLUTION}, got {resolution}"
            )));
        }
        let extent = max - min;
        let longest = extent.max_element();
        if !(longest.is_finite() && longest > 0.0) {
            return Err(Error::input(
                "scene: has no extent (no geometry, or all of it in one point)",
            ));
        }
        let voxel_size = longest / resolution as f64;
        let origin = min - (MARGIN as f64 + 0.5) * voxel_size;
        let dims = [0, 1, 2].map(|a| {
            let last = ((max[a] - origin[a]) / voxel_size).floor() as u32;
            last + MARGIN + 1
        });
        Ok(Grid {
            origin,
            voxel_size,
            dims,
        })
    }

    /// The grid [`voxelize`] uses for `scene` at `resolution`. With solids on one lattice
    /// (see [`solid_lattice`]) and `resolution` their native one ([`native_resolution`]),
    /// the grid is that lattice: same voxel size, origin on a lattice point, an empty
    /// margin around the bounds. Otherwise [`Grid::for_bounds`], and solids are resampled.
    pub fn for_scene(scene: &Scene, resolution: u32) -> Result<Grid> {
        let (min, max) = scene.bounds();
        match solid_lattice(scene) {
            Some((h, anchor)) if native_resolution(scene) == Some(resolution) => {
                let lo = ((min - anchor) / h).floor() - MARGIN as f64;
                let origin = anchor + lo * h;
                let dims = [0, 1, 2].map(|a| {
                    let cells = ((max[a] - origin[a]) / h - 1e-9).ceil().max(1.0);
                    cells as u32 + MARGIN
                });
                Ok(Grid {
                    origin,
                    voxel_size: h,
                    dims,
                })
            }
            _ => Grid::for_bounds(min, max, resolution),
        }
    }

    /// World position of the centre of voxel `p`.
    pub fn center(&self, p: [u32; 3]) -> DVec3 {
        self.origin + (DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64) + 0.5) * self.voxel_size
    }

    /// World point to continuous grid coordinates (voxel `i` spans `[i, i+1]`).
    pub fn to_grid(&self, p: DVec3) -> DVec3 {
        (p - self.origin) / self.voxel_size
    }

    fn contains(&self, p: [i64; 3]) -> bool {
        (0..3).all(|a| p[a] >= 0 && p[a] < self.dims[a] as i64)
    }
}

/// One of the surfaces meeting in an edge voxel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeSurface {
    pub normal: Vec3,
    /// Signed distance (voxels) from the edge voxel's centre to this surface's plane.
    pub height: f32,
    /// Area of this surface inside the edge voxel, scene units squared.
    pub area: f32,
    /// The voxel of this surface whose radiosity the edge voxel shows for it (`u32::MAX`
    /// when the surface has no voxel of its own nearby, as on the rim of a thin slab: it
    /// is then never shown).
    pub proxy: u32,
    /// On a convex edge of two one-sided surfaces (a box's): the unit direction in this
    /// surface's plane, square to the edge, in which the surface leaves it. Zero elsewhere
    /// (concave edges, corners, crossings), where the voxel covers every line through it.
    pub leaves_along: Vec3,
    /// The surface's plane (the `plane` of its own voxels).
    pub plane: u32,
}

/// A surface voxel with the heights of its sides, as a solid's surface extraction makes
/// it (no proxies, no edges, full coverage).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SurfaceVoxel {
    pub voxel: Voxel,
    pub height: f32,
    pub back_height: f32,
    /// The smooth surface it lies on: its solid's (see [`VoxelScene::smooth_surface`]).
    pub smooth: u32,
}

/// The common voxel size and a lattice point of the scene's solids, when they share one
/// lattice (same voxel size, origins a whole number of voxels apart); `None` otherwise or
/// without solids.
pub fn solid_lattice(scene: &Scene) -> Option<(f64, DVec3)> {
    let first = scene.solids.first()?;
    let h = first.voxel_size;
    let aligned = scene.solids.iter().all(|s| {
        let steps = (s.origin - first.origin) / h;
        (s.voxel_size - h).abs() <= 1e-9 * h && (steps - steps.round()).abs().max_element() < 1e-6
    });
    aligned.then_some((h, first.origin))
}

/// The resolution at which the grid is the solids' own lattice: the scene's longest extent
/// in solid voxels. `None` without solids, or when they are on different lattices.
pub fn native_resolution(scene: &Scene) -> Option<u32> {
    let (h, _) = solid_lattice(scene)?;
    let (min, max) = scene.bounds();
    let cells = ((max - min).max_element() / h - 1e-9).ceil().max(1.0);
    Some(cells.min(u32::MAX as f64) as u32)
}

/// One surface voxel. Side 0 (front) has normal `normal`; side 1 (back), present only for
/// two-sided surfaces, has normal `-normal`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Voxel {
    pub pos: [u32; 3],
    /// Unit normal of the front side.
    pub normal: Vec3,
    /// Id of the geometric plane the voxel's surface lies in (coplanar surfaces share it).
    pub plane: u32,
    /// Material of the front and back side; `NO_MATERIAL` for an absent back side.
    pub material: [u32; 2],
    /// Surface area carried by each side, in scene units squared (0 for a backing voxel).
    pub area: [f32; 2],
}

impl Voxel {
    pub fn two_sided(&self) -> bool {
        self.material[1] != NO_MATERIAL
    }

    /// Normal of side `s` (0 front, 1 back).
    pub fn side_normal(&self, s: usize) -> Vec3 {
        if s == 0 { self.normal } else { -self.normal }
    }
}

/// The voxelised scene: surface voxels sorted lexicographically by `(x, y, z)`.
#[derive(Clone, Debug)]
pub struct VoxelScene {
    pub grid: Grid,
    pub voxels: Vec<Voxel>,
    pub materials: Vec<Material>,
    /// The scene's sky and sun (light from outside it), as the solver needs them.
    pub sky: Option<Sky>,
    pub sun: Option<Sun>,
    /// The triangles the voxels were made from, in world units, against which the direct
    /// scheme's shadow rays test exact visibility; empty when the scene has voxel solids
    /// (their voxels are the geometry, and rays walk the grid instead).
    pub occluders: Vec<crate::scene::Triangle>,
    /// `voxels[columns[x * dims_y + y]..columns[x * dims_y + y + 1]]` is the column `(x, y)`.
    columns: Vec<u32>,
    /// Per voxel: for a backing voxel, the surface voxel whose radiosity it shows; else NONE.
    proxy: Vec<u32>,
    /// Per voxel: the fraction of a line's cross-section its surfaces cover (below 1 on the
    /// free edges of a surface, so that conservative voxels do not dilate emitters).
    coverage: Vec<f32>,
    /// Per voxel: signed distance (grid units) from its centre to its surface's plane.
    height: Vec<f32>,
    /// Per voxel: the same for the back side's plane, along the back normal.
    back_height: Vec<f32>,
    /// Edge voxels: every surface through them.
    edges: HashMap<u32, Vec<EdgeSurface>>,
    /// Per voxel: the curved smooth surface it lies on (see [`VoxelScene::smooth_surface`]),
    /// or `NO_SURFACE`.
    smooth: Vec<u32>,
}

impl VoxelScene {
    /// Assemble a voxel scene (voxels in any order; they are sorted here).
    pub fn new(grid: Grid, mut voxels: Vec<Voxel>, materials: Vec<Material>) -> VoxelScene {
        voxels.sort_by_key(|v| v.pos);
        voxels.dedup_by_key(|v| v.pos);
        let [dx, dy, _] = grid.dims.map(|d| d as usize);
        let mut columns = vec![0u32; dx * dy + 1];
        for v in &voxels {
            columns[v.pos[0] as usize * dy + v.pos[1] as usize + 1] += 1;
        }
        for c in 0..dx * dy {
            columns[c + 1] += columns[c];
        }
        let n = voxels.len();
        VoxelScene {
            grid,
            voxels,
            materials,
            sky: None,
            sun: None,
            occluders: Vec::new(),
            columns,
            proxy: vec![NO_PROXY; n],
            coverage: vec![1.0; n],
            height: vec![0.0; n],
            back_height: vec![0.0; n],
            edges: HashMap::new(),
            smooth: vec![NO_SURFACE; n],
        }
    }

    /// A voxel scene of surface voxels only (any order, one per cell).
    pub(crate) fn from_surface(
        grid: Grid,
        surface: Vec<SurfaceVoxel>,
        materials: Vec<Material>,
    ) -> VoxelScene {
        let mut surface = surface;
        surface.sort_by_key(|v| v.voxel.pos);
        VoxelScene::new(grid, Vec::new(), materials).with_surface(surface, |_| false)
    }

    /// This scene with the surface voxels `surface` (sorted by position, one per cell)
    /// added, and its own voxels at `covered` cells (or at a surface voxel's) dropped.
    /// The surface's plane ids are moved past this scene's, so none is shared.
    pub(crate) fn with_surface(
        self,
        surface: Vec<SurfaceVoxel>,
        covered: impl Fn([u32; 3]) -> bool,
    ) -> VoxelScene {
        let base = self.voxels.iter().map(|v| v.plane + 1).max().unwrap_or(0);
        let n = self.voxels.len() + surface.len();
        let mut remap = vec![NO_PROXY; self.voxels.len()];
        let (mut voxels, mut height, mut back_height) = (
            Vec::with_capacity(n),
            Vec::with_capacity(n),
            Vec::with_capacity(n),
        );
        let (mut coverage, mut proxy) = (Vec::with_capacity(n), Vec::with_capacity(n));
        let mut smooth = Vec::with_capacity(n);
        let mut extra = surface.into_iter().peekable();
        let mut own = 0..self.voxels.len();
        let mut next_own = own.next();
        loop {
            let take_surface = match (next_own, extra.peek()) {
                (None, None) => break,
                (Some(i), Some(e)) => e.voxel.pos <= self.voxels[i].pos,
                (None, Some(_)) => true,
                (Some(_), None) => false,
            };
            if take_surface {
                let e = extra.next().expect("peeked");
                if next_own.is_some_and(|i| self.voxels[i].pos == e.voxel.pos) {
                    next_own = own.next(); // the solid wins the cell
                }
                let mut v = e.voxel;
                v.plane += base;
                voxels.push(v);
                height.push(e.height);
                back_height.push(e.back_height);
                coverage.push(1.0);
                proxy.push(NO_PROXY);
                smooth.push(e.smooth);
            } else {
                let i = next_own.expect("checked");
                next_own = own.next();
                if covered(self.voxels[i].pos) {
                    continue;
                }
                remap[i] = voxels.len() as u32;
                voxels.push(self.voxels[i]);
                height.push(self.height[i]);
                back_height.push(self.back_height[i]);
                coverage.push(self.coverage[i]);
                proxy.push(self.proxy[i]);
                smooth.push(self.smooth[i]);
            }
        }
        let moved = |p: u32| {
            if p == NO_PROXY {
                NO_PROXY
            } else {
                remap[p as usize]
            }
        };
        for p in &mut proxy {
            *p = moved(*p);
        }
        let edges = self
            .edges
            .into_iter()
            .filter(|(i, _)| remap[*i as usize] != NO_PROXY)
            .map(|(i, mut surfaces)| {
                for s in &mut surfaces {
                    s.proxy = moved(s.proxy);
                }
                (remap[i as usize], surfaces)
            })
            .collect();
        let mut vs = VoxelScene::new(self.grid, voxels, self.materials);
        debug_assert_eq!(vs.voxels.len(), proxy.len());
        vs.height = height;
        vs.back_height = back_height;
        vs.coverage = coverage;
        vs.proxy = proxy;
        vs.edges = edges;
        vs.smooth = smooth;
        vs
    }

    /// The side of voxel `i` seen from direction `towards_viewer` (unit, from the voxel to
    /// the viewer), or `None` for the back of a one-sided voxel. Where surfaces meet, the
    /// voxel faces the viewer if any of them does.
    pub fn side_facing(&self, i: usize, towards_viewer: Vec3) -> Option<usize> {
        let v = &self.voxels[i];
        if v.normal.dot(towards_viewer) >= 0.0 {
            Some(0)
        } else if v.two_sided() {
            Some(1)
        } else {
            None
        }
    }

    /// The voxel side whose radiosity voxel `i` shows to a viewer in direction
    /// `towards_viewer`: its own side, its surface's (backing voxels), or, where surfaces
    /// meet, that of the surface facing the viewer most.
    pub fn shown_side(&self, i: usize, towards_viewer: Vec3) -> Option<(usize, usize)> {
        if let Some(surfaces) = self.edge_surfaces(i) {
            let best = surfaces
                .iter()
                .filter(|s| s.proxy != NO_PROXY)
                .max_by(|a, b| {
                    a.normal
                        .dot(towards_viewer)
                        .total_cmp(&b.normal.dot(towards_viewer))
                });
            return best
                .filter(|b| b.normal.dot(towards_viewer) >= 0.0)
                .map(|b| (b.proxy as usize, 0));
        }
        let side = self.side_facing(i, towards_viewer)?;
        Some((self.proxy(i).unwrap_or(i), side))
    }

    /// Signed distance, in voxels, from the centre of voxel `i` to the plane of side `s`,
    /// along that side's normal (the back of a thin slab is the slab's other face).
    pub fn side_height(&self, i: usize, s: usize) -> f32 {
        if s == 0 {
            self.height[i]
        } else {
            self.back_height[i]
        }
    }

    /// The curved smooth surface voxel `i` lies on, if any: an id shared by the voxels of
    /// one connected piece of a mesh whose neighbouring triangles meet at less than 40
    /// degrees and are not all in one plane, or by the surface voxels of one solid. Edge
    /// and backing voxels lie on none.
    ///
    /// Every triangle of a curved mesh is its own plane, so a grazing line from one of its
    /// voxels meets the surface's next voxels, a voxel thick, and the voxel would shadow
    /// itself (a convex body in a furnace lost half its light). Lines pass through such
    /// neighbours, as they pass through a plane's own voxels: see the solver's `linked`.
    pub fn smooth_surface(&self, i: usize) -> Option<u32> {
        let s = self.smooth[i];
        (s != NO_SURFACE).then_some(s)
    }

    /// For a voxel where non-parallel surfaces meet, each surface's (normal, signed distance
    /// of the voxel centre to its plane).
    pub fn edge_surfaces(&self, i: usize) -> Option<&[EdgeSurface]> {
        self.edges.get(&(i as u32)).map(Vec::as_slice)
    }

    /// For a backing voxel (a blocker behind a one-sided surface, where surfaces meet) or a
    /// voxel on an edge between surfaces, the surface voxel whose radiosity it shows.
    pub fn proxy(&self, i: usize) -> Option<usize> {
        let p = self.proxy[i];
        (p != NO_PROXY).then_some(p as usize)
    }

    /// Fraction of a line's cross-section that the voxel's surfaces cover (1 inside a
    /// surface, about 1/2 on a free edge, 1/4 at a free corner).
    pub fn coverage(&self, i: usize) -> f32 {
        self.coverage[i]
    }

    /// Index of the voxel at integer grid position `p`, if any.
    pub fn find(&self, p: [i64; 3]) -> Option<usize> {
        if !self.grid.contains(p) {
            return None;
        }
        let col = p[0] as usize * self.grid.dims[1] as usize + p[1] as usize;
        let (lo, hi) = (self.columns[col] as usize, self.columns[col + 1] as usize);
        let z = p[2] as u32;
        self.voxels[lo..hi]
            .binary_search_by_key(&z, |v| v.pos[2])
            .ok()
            .map(|i| lo + i)
    }

    /// Material of side `s` of voxel `i`, if that side exists.
    pub fn side_material(&self, i: usize, s: usize) -> Option<&Material> {
        let m = self.voxels[i].material[s];
        (m != NO_MATERIAL).then(|| &self.materials[m as usize])
    }

    /// Total surface area (both sides of two-sided surfaces counted).
    pub fn total_area(&self) -> f64 {
        self.voxels
            .iter()
            .map(|v| v.area[0] as f64 + v.area[1] as f64)
            .sum()
    }
}

/// About how many surface voxels [`voxelize`] makes of `scene` at `resolution`, without
/// voxelising: to refuse a run too big for memory before the big allocations.
///
/// A plane of area `A` with unit normal `n` crosses about `A |n|_1 / h^2` closed voxel
/// cubes of edge `h` (one layer seen along its dominant axis, thickened by its tilt); a
/// two-sided surface shares its voxels. The backings and edges where surfaces meet, and
/// triangles smaller than a voxel, add some: the cornell box at resolutions 128 to 580 has
/// 5 to 15 % more voxels than this. Capped at the grid's size.
pub fn estimate_voxels(scene: &Scene, resolution: u32) -> Result<u64> {
    let grid = Grid::for_scene(scene, resolution)?;
    let h2 = grid.voxel_size * grid.voxel_size;
    // A solid's surface voxels are its 26-boundary cells (counted, O(cells)), in
    // proportion to the area: resampled by a factor k, about k^2 as many.
    let solid_voxels: f64 = scene
        .solids
        .iter()
        .map(|s| {
            let k = s.voxel_size / grid.voxel_size;
            crate::voxels::solid_surface::count_boundary(s) as f64 * k * k
        })
        .sum();
    let voxels: f64 = scene
        .triangles
        .iter()
        .map(|t| {
            let c = t.cross();
            let l1 = c.x.abs() + c.y.abs() + c.z.abs();
            // |cross| is twice the area, and its L1 over L2 norm is |n|_1: so the area
            // times |n|_1 is half the cross product's L1 norm.
            0.5 * l1 / h2
        })
        .sum();
    let cells = grid.dims.iter().map(|&d| d as f64).product::<f64>();
    Ok((voxels + solid_voxels).min(cells).ceil() as u64)
}

/// Voxelise `scene` with `resolution` voxels along the longest side of its bounds (on
/// the grid of [`Grid::for_scene`]).
///
/// Solids' surfaces are extracted on the grid (module [`surface`](crate::voxels::solid_surface)) and
/// merged with the triangles' voxels. Where a solid's cell (surface or interior) and a
/// triangle both claim a voxel, the solid wins: its surface is the exact one there, and
/// a triangle voxel inside a solid would only be a sink no light reaches. Where solids
/// overlap, the first one listed wins.
pub fn voxelize(scene: &Scene, resolution: u32) -> Result<VoxelScene> {
    let mut vs = voxelize_surfaces(scene, resolution)?;
    // Light from outside travels with the voxels to the solver, whatever made them.
    vs.sky = scene.sky;
    vs.sun = scene.sun;
    if scene.solids.is_empty() {
        vs.occluders = scene.triangles.clone();
    }
    Ok(vs)
}

fn voxelize_surfaces(scene: &Scene, resolution: u32) -> Result<VoxelScene> {
    let grid = Grid::for_scene(scene, resolution)?;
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

/// The triangles of `scene` voxelised on `grid`.
fn voxelize_triangles(scene: &Scene, grid: Grid) -> Result<VoxelScene> {
    let tris: Vec<GridTriangle> = scene
        .triangles
        .iter()
        .filter_map(|t| GridTriangle::new(t, &grid))
        .collect();
    let planes = plane_ids(&tris);
    let smooth_ids = smooth_surface_ids(&tris, &planes);

    // Surface claims: every (voxel, triangle) whose closed cube and triangle meet.
    let mut claims: Vec<(u64, Claim)> = Vec::new();
    for (ti, t) in tris.iter().enumerate() {
        t.for_each_touched_voxel(&grid, |p, area, dist| {
            claims.push((
                key(p, &grid),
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

    // Backings around voxels shared by non-coplanar surfaces.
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
        let p = unkey(group[0].0, &grid);
        for c in group {
            let t = &tris[c.1.tri as usize];
            if t.two_sided {
                continue;
            }
            for n in neighbours(p) {
                if !grid.contains(n) {
                    continue;
                }
                let k = key(n, &grid);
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

    // Claims are in key order, which is (x, y, z) order: voxel indices are final here.
    let mut voxels = Vec::new();
    let mut coverage = Vec::new();
    let mut height = Vec::new();
    let mut back_height = Vec::new();
    let mut needs_proxy = Vec::new();
    let mut smooth = Vec::new();
    let mut owner_smooth = Vec::new();
    // Edge voxels: (voxel, [(normal, height, plane)] of each surface through it).
    type EdgeClaims = Vec<(Vec3, f32, u32, f32)>;
    let mut edges: Vec<(u32, EdgeClaims, Option<[Vec3; 2]>)> = Vec::new();
    for group in claims.chunk_by(|a, b| a.0 == b.0) {
        let pos = unkey(group[0].0, &grid);
        let (voxel, owner) = resolve(pos, group, &tris, &planes);
        let owner = owner as usize;
        let centre = DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64) + 0.5;
        let h = tris[owner].normal.dot(centre) - tris[owner].offset;
        height.push(h as f32);
        // The back side's own plane: the opposite face of a thin slab, or the same plane.
        let back = group
            .iter()
            .map(|c| c.1)
            .filter(|c| !c.backing && tris[c.tri as usize].normal.dot(tris[owner].normal) < -0.5)
            .min_by(|a, b| a.dist.total_cmp(&b.dist).then(a.tri.cmp(&b.tri)));
        back_height.push(match back {
            Some(c) if !tris[owner].two_sided => {
                let t = &tris[c.tri as usize];
                (t.normal.dot(centre) - t.offset) as f32
            }
            _ => -h as f32,
        });
        let edge = on_an_edge(group, &tris);
        let backing = group.iter().all(|c| c.1.backing);
        needs_proxy.push(backing || edge);
        // A backing voxel lies inside the body: a line reaching it has crossed the
        // surface, so it stays an occluder; so does an edge, where surfaces meet.
        owner_smooth.push(smooth_ids[owner]);
        smooth.push(if backing || edge {
            NO_SURFACE
        } else {
            smooth_ids[owner]
        });
        // Where surfaces meet, the voxel is not a free edge: it covers the whole line.
        coverage.push(if edge { 1.0 } else { cover(pos, group, &tris) });
        if edge {
            // Every surface through an edge voxel, for deciding which side a viewer sees.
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
            let leaves = convex_edge(group, &tris, &planes, &sides);
            edges.push((voxels.len() as u32, sides, leaves));
        }
        voxels.push(voxel);
    }
    let mut vs = VoxelScene::new(grid, voxels, scene.materials.clone());
    vs.coverage = coverage;
    vs.height = height;
    vs.back_height = back_height;
    vs.smooth = smooth;
    let owner_planes: Vec<u32> = vs.voxels.iter().map(|v| v.plane).collect();
    // An edge voxel belongs to no single plane: nobody passes through it as their own.
    let first_free = planes.iter().max().map_or(0, |m| m + 1);
    for (plane, (i, _, _)) in (first_free..).zip(&edges) {
        vs.voxels[*i as usize].plane = plane;
    }
    vs.edges = edges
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
                        (&owner_planes, &owner_smooth),
                    )
                    .map_or(NO_PROXY, |j| j as u32),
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
    for i in 0..vs.voxels.len() {
        if needs_proxy[i] {
            let surface = (owner_planes[i], owner_smooth[i], vs.voxels[i].normal);
            let owners = (&owner_planes[..], &owner_smooth[..]);
            vs.proxy[i] = nearest_surface_voxel(&vs, i, surface, &needs_proxy, owners)
                .map_or(NO_PROXY, |j| j as u32);
        }
    }
    Ok(vs)
}

/// Whether surfaces that are not parallel meet in this voxel (an edge or corner where a
/// floor meets a wall). Such a voxel stands on both surfaces, so what its centre sees is
/// not what either surface sees; it shows the radiosity of a neighbour instead.
fn on_an_edge(group: &[(u64, Claim)], tris: &[GridTriangle]) -> bool {
    let mut surface = group.iter().filter(|c| !c.1.backing);
    let Some(first) = surface.next() else {
        return false;
    };
    let n = tris[first.1.tri as usize].normal;
    surface.any(|c| tris[c.1.tri as usize].normal.dot(n).abs() < CREASE)
}

/// For an edge voxel whose two surfaces (`sides`, by plane) meet in a convex edge, each
/// one lying wholly behind the other's plane: the direction in which each leaves the edge.
/// `None` for concave edges, where a line through the voxel always meets one surface or
/// the other, and for crossings, corners and two-sided sheets, which keep full coverage.
fn convex_edge(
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

/// Surfaces meeting at a smaller angle than this (cosine of 40 degrees) in a voxel are one
/// smooth surface there, not an edge: the triangles of a finely tessellated curved mesh
/// each make their own plane, and treating every voxel of a bunny as an edge between
/// planes left most of it showing no surface at all.
pub(crate) const CREASE: f64 = 0.766;

/// Whether a voxel of another plane lies within two voxels of voxel `i`.
fn near_other_surface(vs: &VoxelScene, i: usize, planes: &[u32]) -> bool {
    let p = vs.voxels[i].pos.map(|c| c as i64);
    (-2..=2).any(|dx| {
        (-2..=2).any(|dy| {
            (-2..=2).any(|dz| {
                vs.find([p[0] + dx, p[1] + dy, p[2] + dz])
                    .is_some_and(|j| planes[j] != planes[i])
            })
        })
    })
}

/// The surface voxel of `plane`, front along `normal`, that a proxied voxel `i` shows: among the nearest voxels of it that
/// need no proxy themselves, one well inside the surface (at least a quarter of a voxel
/// face of area), the nearest such; a voxel that merely grazes the surface would not do.
/// On a curved smooth surface (`smooth`, not `NO_SURFACE`), whose triangles are each a
/// plane, a voxel of the same smooth surface with a normal within 30 degrees will do too:
/// the triangle's own plane may have no voxel within reach.
fn nearest_surface_voxel(
    vs: &VoxelScene,
    i: usize,
    (plane, smooth, normal): (u32, u32, Vec3),
    needs_proxy: &[bool],
    (planes, smooths): (&[u32], &[u32]),
) -> Option<usize> {
    let p = vs.voxels[i].pos.map(|c| c as i64);
    let full = (vs.grid.voxel_size * vs.grid.voxel_size) as f32;
    let mut fallback: Option<(i64, usize)> = None;
    for reach in [1i64, 2, 3, 4] {
        let mut best: Option<(i64, usize)> = None;
        for dx in -reach..=reach {
            for dy in -reach..=reach {
                for dz in -reach..=reach {
                    let Some(j) = vs.find([p[0] + dx, p[1] + dy, p[2] + dz]) else {
                        continue;
                    };
                    // Same plane and same orientation: the two faces of a slab thinner
                    // than a voxel share a plane but not a front.
                    let same = (planes[j] == plane && vs.voxels[j].normal.dot(normal) > 0.0)
                        || crate::transport::solver::smooth_alike(
                            (smooth, normal),
                            (smooths[j], vs.voxels[j].normal),
                        );
                    if needs_proxy[j] || !same {
                        continue;
                    }
                    let d2 = dx * dx + dy * dy + dz * dz;
                    let area = vs.voxels[j].area[0];
                    if area >= 0.25 * full && best.is_none_or(|b| (d2, j) < b) {
                        best = Some((d2, j));
                    }
                    if fallback.is_none_or(|b| (d2, j) < b) {
                        fallback = Some((d2, j));
                    }
                }
            }
        }
        if let Some(b) = best {
            return Some(b.1);
        }
    }
    fallback.map(|b| b.1)
}

/// Fraction of the voxel's footprint covered by its surface claims, each measured in the
/// projection along its own dominant normal axis (capped at 1). Backing voxels count as
/// covered: they stand for the surface in front of them.
fn cover(pos: [u32; 3], group: &[(u64, Claim)], tris: &[GridTriangle]) -> f32 {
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
struct Claim {
    tri: u32,
    /// Distance from the voxel centre to the triangle, grid units.
    dist: f64,
    /// Area of the triangle inside the voxel's cube, scene units squared.
    area: f64,
    backing: bool,
}

/// Decide the voxel made by a group of claims on one position.
/// The voxel a group of claims makes, and the triangle that owns it.
fn resolve(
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
        material: [t.material, back.unwrap_or(NO_MATERIAL)],
        area: area.map(|a| a as f32),
    };
    (voxel, owner.tri)
}

/// Normals closer than this (cosine) are parallel for [`resolve`].
const PARALLEL: f64 = 1.0 - 1e-6;

fn key(p: [i64; 3], grid: &Grid) -> u64 {
    let [_, dy, dz] = grid.dims.map(|d| d as u64);
    (p[0] as u64 * dy + p[1] as u64) * dz + p[2] as u64
}

fn unkey(k: u64, grid: &Grid) -> [u32; 3] {
    let [_, dy, dz] = grid.dims.map(|d| d as u64);
    [
        (k / (dy * dz)) as u32,
        ((k / dz) % dy) as u32,
        (k % dz) as u32,
    ]
}

fn neighbours(p: [u32; 3]) -> impl Iterator<Item = [i64; 3]> {
    let p = p.map(|c| c as i64);
    (-1..=1).flat_map(move |dx| {
        (-1..=1).flat_map(move |dy| {
            (-1..=1)
                .filter(move |&dz| (dx, dy, dz) != (0, 0, 0))
                .map(move |dz| [p[0] + dx, p[1] + dy, p[2] + dz])
        })
    })
}

/// Curved smooth surface id per triangle (`NO_SURFACE` for none): the connected pieces of
/// triangles sharing an edge (vertices welded by position) across which the normal turns
/// by less than [`CREASE`], except the pieces that lie in one plane, which the plane ids
/// already pass through.
fn smooth_surface_ids(tris: &[GridTriangle], planes: &[u32]) -> Vec<u32> {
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
fn plane_ids(tris: &[GridTriangle]) -> Vec<u32> {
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

/// A triangle in grid coordinates.
#[derive(Clone, Debug)]
struct GridTriangle {
    v: [DVec3; 3],
    normal: DVec3,
    /// `normal . x = offset` on the plane.
    offset: f64,
    material: u32,
    two_sided: bool,
    /// Scene units squared per grid unit squared.
    area_scale: f64,
}

impl GridTriangle {
    fn new(t: &Triangle, grid: &Grid) -> Option<GridTriangle> {
        let v = t.vertices.map(|p| grid.to_grid(p));
        let cross = (v[1] - v[0]).cross(v[2] - v[0]);
        let len = cross.length();
        if len.is_nan() || len <= 1e-12 {
            return None; // degenerate: no area, nothing to voxelise
        }
        let normal = cross / len;
        Some(GridTriangle {
            v,
            normal,
            offset: normal.dot(v[0]),
            material: t.material,
            two_sided: t.two_sided,
            area_scale: grid.voxel_size * grid.voxel_size,
        })
    }

    /// Half the projection of a unit cube on the normal.
    fn half_thickness(&self) -> f64 {
        0.5 * (self.normal.x.abs() + self.normal.y.abs() + self.normal.z.abs())
    }

    /// Call `f(voxel, area, distance)` for every voxel whose closed cube meets the triangle.
    fn for_each_touched_voxel(&self, grid: &Grid, mut f: impl FnMut([i64; 3], f64, f64)) {
        let n = self.normal;
        let w = if n.x.abs() >= n.y.abs() && n.x.abs() >= n.z.abs() {
            0
        } else if n.y.abs() >= n.z.abs() {
            1
        } else {
            2
        };
        let (u, v) = match w {
            0 => (1, 2),
            1 => (0, 2),
            _ => (0, 1),
        };
        let lo = self.v.iter().fold(DVec3::INFINITY, |m, p| m.min(*p));
        let hi = self.v.iter().fold(DVec3::NEG_INFINITY, |m, p| m.max(*p));
        let range = |a: usize| {
            let first = (lo[a].floor() as i64 - 1).max(0);
            let last = (hi[a].floor() as i64 + 1).min(grid.dims[a] as i64 - 1);
            first..=last
        };
        let h = self.half_thickness() + 1e-9;
        for iu in range(u) {
            for iv in range(v) {
                let (cu, cv) = (iu as f64 + 0.5, iv as f64 + 0.5);
                // Centres within the band |n . c - offset| <= h, solved for c_w.
                let rest = self.offset - n[u] * cu - n[v] * cv;
                let (a, b) = ((rest - h) / n[w], (rest + h) / n[w]);
                let (cw0, cw1) = (a.min(b), a.max(b));
                let first = ((cw0 - 0.5).ceil() as i64).max(*range(w).start());
                let last = ((cw1 - 0.5).floor() as i64).min(*range(w).end());
                for iw in first..=last {
                    let mut p = [0i64; 3];
                    p[u] = iu;
                    p[v] = iv;
                    p[w] = iw;
                    let corner = DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64);
                    if !self.touches(corner + 0.5) {
                        continue;
                    }
                    let area = clipped_area(&self.v, corner) * self.area_scale;
                    f(p, area, self.distance(corner + 0.5));
                }
            }
        }
    }

    /// Separating-axis test of the triangle against the closed unit cube centred at `c`.
    fn touches(&self, c: DVec3) -> bool {
        let e = [
            self.v[1] - self.v[0],
            self.v[2] - self.v[1],
            self.v[0] - self.v[2],
        ];
        let mut axes = vec![DVec3::X, DVec3::Y, DVec3::Z, self.normal];
        for edge in e {
            for box_axis in [DVec3::X, DVec3::Y, DVec3::Z] {
                axes.push(edge.cross(box_axis));
            }
        }
        convex_touches_cube(&self.v, &axes, c)
    }

    /// Whether the cube at `c` meets the prism swept by the triangle backwards (against its
    /// normal) over the depth a line can step in one move.
    fn backing_touches(&self, c: DVec3) -> bool {
        let depth = 4.0 * self.half_thickness();
        let back = self.v.map(|p| p - self.normal * depth);
        let pts = [self.v[0], self.v[1], self.v[2], back[0], back[1], back[2]];
        let e = [
            self.v[1] - self.v[0],
            self.v[2] - self.v[1],
            self.v[0] - self.v[2],
            self.normal,
        ];
        let mut axes = vec![DVec3::X, DVec3::Y, DVec3::Z, self.normal];
        for edge in &e[..3] {
            axes.push(edge.cross(self.normal));
        }
        for edge in e {
            for box_axis in [DVec3::X, DVec3::Y, DVec3::Z] {
                axes.push(edge.cross(box_axis));
            }
        }
        convex_touches_cube(&pts, &axes, c)
    }

    /// Area of the triangle inside the unit square around `c`, both projected along the
    /// normal's dominant axis.
    fn footprint_coverage(&self, c: DVec3) -> f64 {
        let n = self.normal.abs();
        let (u, v) = if n.x >= n.y && n.x >= n.z {
            (1, 2)
        } else if n.y >= n.z {
            (0, 2)
        } else {
            (0, 1)
        };
        // Reuse the 3D clipper on the flattened triangle: put it in the cube's mid-plane.
        let w = 3 - u - v;
        let flat = self.v.map(|p| {
            let mut q = DVec3::ZERO;
            q[u] = p[u];
            q[v] = p[v];
            q[w] = c[w];
            q
        });
        clipped_area(&flat, c - 0.5)
    }

    /// Distance from `p` to the triangle.
    fn distance(&self, p: DVec3) -> f64 {
        (closest_point_on_triangle(p, self.v) - p).length()
    }
}

/// Whether the convex hull of `pts` and the closed unit cube centred at `c` overlap, by the
/// separating axes `axes` (degenerate axes are skipped).
fn convex_touches_cube(pts: &[DVec3], axes: &[DVec3], c: DVec3) -> bool {
    const EPS: f64 = 1e-9;
    axes.iter().all(|&axis| {
        let len = axis.length();
        if len < 1e-12 {
            return true;
        }
        let axis = axis / len;
        let r = 0.5 * (axis.x.abs() + axis.y.abs() + axis.z.abs());
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in pts {
            let s = axis.dot(*p - c);
            lo = lo.min(s);
            hi = hi.max(s);
        }
        lo <= r + EPS && hi >= -r - EPS
    })
}

/// Area (grid units squared) of the triangle clipped to the cube `[corner, corner + 1]`.
fn clipped_area(tri: &[DVec3; 3], corner: DVec3) -> f64 {
    let mut poly: Vec<DVec3> = tri.to_vec();
    for axis in 0..3 {
        for (bound, keep_below) in [(corner[axis], false), (corner[axis] + 1.0, true)] {
            let inside = |p: &DVec3| {
                if keep_below {
                    p[axis] <= bound
                } else {
                    p[axis] >= bound
                }
            };
            let mut out = Vec::with_capacity(poly.len() + 2);
            for i in 0..poly.len() {
                let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
                let (ia, ib) = (inside(&a), inside(&b));
                if ia {
                    out.push(a);
                }
                if ia != ib {
                    let t = (bound - a[axis]) / (b[axis] - a[axis]);
                    out.push(a + (b - a) * t);
                }
            }
            poly = out;
            if poly.len() < 3 {
                return 0.0;
            }
        }
    }
    // A polygon lying in the cube's upper face in some axis is counted by the cube above
    // (whose lower face it is), not twice: triangles on the faces of a solid's lattice
    // (a ground quad under a .vox model) keep their area.
    if (0..3).any(|a| poly.iter().all(|p| p[a] == corner[a] + 1.0)) {
        return 0.0;
    }
    let mut sum = DVec3::ZERO;
    for i in 1..poly.len() - 1 {
        sum += (poly[i] - poly[0]).cross(poly[i + 1] - poly[0]);
    }
    0.5 * sum.length()
}

/// Closest point of triangle `t` to `p` (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_point_on_triangle(p: DVec3, t: [DVec3; 3]) -> DVec3 {
    let [a, b, c] = t;
    let (ab, ac, ap) = (b - a, c - a, p - a);
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let h = vs.grid.voxel_size;
        let mut ids = HashSet::new();
        let (mut curved, mut flat) = (0, 0);
        for (i, v) in vs.voxels.iter().enumerate() {
            let c = vs.grid.origin + (DVec3::from(v.pos.map(f64::from)) + 0.5) * h;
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
        assert!(vs.voxels.iter().any(|v| v.material[0] == light));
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
                    if !crate::scene::is_degenerate(&t) {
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
                let out = vs.grid.center(vs.voxels[i].pos).normalize().as_vec3();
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
                .filter(|v| v.material[0] == m)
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
        let centre = vs.grid.to_grid(DVec3::new(0.51, 0.995, 0.51)).floor();
        let lamp_voxel = vs.find(centre.to_array().map(|c| c as i64));
        let v = vs.voxels[lamp_voxel.expect("a voxel at the lamp's centre")];
        assert_eq!(v.material[0], lamp);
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
