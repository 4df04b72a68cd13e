//! The voxel model: surface voxels sorted by position, with what the solver needs to
//! know of each (sides, planes, coverage, heights, edges, proxies, smooth surfaces). Its
//! tables stay in step behind private fields; only this layer builds them.

use std::collections::HashMap;

use glam::Vec3;

use crate::geom::grid::Grid;
use crate::scene::{LightGroups, Material, Sky, Sun};

/// No proxy (see [`VoxelScene::proxy`]).
pub(crate) const NO_PROXY: u32 = u32::MAX;
/// No curved smooth surface (see [`VoxelScene::smooth_surface`]).
pub(crate) const NO_SURFACE: u32 = u32::MAX;
/// The smooth surface of solid `k` is `SOLID_SURFACES + k`, past any mesh's.
pub(crate) const SOLID_SURFACES: u32 = 1 << 31;

/// One of the surfaces meeting in an edge voxel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeSurface {
    /// The surface's unit normal (its front).
    pub normal: Vec3,
    /// Signed distance (voxels) from the edge voxel's centre to this surface's plane.
    pub height: f32,
    /// Area of this surface inside the edge voxel, scene units squared.
    pub area: f32,
    /// The voxel of this surface whose radiosity the edge voxel shows for it; `None` when
    /// the surface has no voxel of its own nearby, as on the rim of a thin slab: it is
    /// then never shown.
    pub proxy: Option<u32>,
    /// On a convex edge of two one-sided surfaces (a box's): the unit direction in this
    /// surface's plane, square to the edge, in which the surface leaves it. Zero elsewhere
    /// (concave edges, corners, crossings), where the voxel covers every line through it.
    pub leaves_along: Vec3,
    /// The surface's plane (the `plane` of its own voxels).
    pub plane: u32,
}

/// The free rim of a surface through a partly covered voxel, as a straight line.
///
/// A partly covered voxel showed its radiosity over its covered fraction of every line
/// and counted the rest dark, so a plate in the sky looked half a voxel larger all round
/// and more at grazing angles: a point under a floating plate got 1 to 5.6 % too little sky
/// at resolution 64. With the rim, a line covers what crosses the plane on the surface's
/// side of it, and the rest sees past the voxel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FreeRim {
    /// Unit direction of the rim line.
    pub axis: Vec3,
    /// Unit direction in the surface's plane, square to the rim, into the surface.
    pub into: Vec3,
    /// The voxel centre's offset from the rim line, square to it (voxels).
    pub offset: Vec3,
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

/// One surface voxel. Side 0 (front) has normal `normal`; side 1 (back), present only for
/// two-sided surfaces, has normal `-normal`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Voxel {
    /// Integer grid position.
    pub pos: [u32; 3],
    /// Unit normal of the front side.
    pub normal: Vec3,
    /// Id of the geometric plane the voxel's surface lies in (coplanar surfaces share it).
    pub plane: u32,
    /// The material of each side; the back only for two-sided surfaces.
    pub material: SideMaterials,
    /// Surface area carried by each side, in scene units squared (0 for a backing voxel).
    pub area: [f32; 2],
}

/// The materials of a voxel's two sides, indices into the scene's materials: the
/// front always, the back only on two-sided surfaces (a thin slab, a two-sided quad).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SideMaterials([u32; 2]);

impl SideMaterials {
    /// Marks the absent back side, in the compact two-word layout.
    const ABSENT: u32 = u32::MAX;

    /// A one-sided voxel of `front`; its back is black.
    pub fn one_sided(front: u32) -> SideMaterials {
        SideMaterials([front, Self::ABSENT])
    }

    /// A voxel lit on both sides.
    pub fn two_sided(front: u32, back: u32) -> SideMaterials {
        SideMaterials([front, back])
    }

    /// `front`, with `back` when there is one.
    pub fn new(front: u32, back: Option<u32>) -> SideMaterials {
        SideMaterials([front, back.unwrap_or(Self::ABSENT)])
    }

    /// The front side's material.
    pub fn front(&self) -> u32 {
        self.0[0]
    }

    /// The back side's material, if the voxel is two-sided.
    pub fn back(&self) -> Option<u32> {
        self.side(1)
    }

    /// Side `s`'s material (0 front, 1 back), if that side exists.
    pub fn side(&self, s: usize) -> Option<u32> {
        let m = self.0[s];
        (m != Self::ABSENT).then_some(m)
    }
}

impl Voxel {
    /// Whether both sides are lit surfaces (else the back is black).
    pub fn two_sided(&self) -> bool {
        self.material.back().is_some()
    }

    /// Normal of side `s` (0 front, 1 back).
    pub fn side_normal(&self, s: usize) -> Vec3 {
        if s == 0 { self.normal } else { -self.normal }
    }
}

/// The voxelised scene: surface voxels sorted lexicographically by `(x, y, z)`.
#[derive(Clone, Debug)]
pub struct VoxelScene {
    grid: Grid,
    /// Sorted by position, one per cell: `find` and the sweep's slice orders rely on it.
    pub(super) voxels: Vec<Voxel>,
    materials: Vec<Material>,
    /// The scene's sky and sun (light from outside it), as the solver needs them.
    pub(super) sky: Option<Sky>,
    pub(super) sun: Option<Sun>,
    /// The triangles the voxels were made from, in world units, against which the direct
    /// scheme's shadow rays test exact visibility; empty when the scene has voxel solids
    /// (their voxels are the geometry, and rays walk the grid instead).
    pub(super) occluders: Vec<crate::geom::triangle::Triangle>,
    /// The scene's light groups (`None` when it has no light at all).
    pub(super) light_groups: Option<LightGroups>,
    /// `voxels[columns[x * dims_y + y]..columns[x * dims_y + y + 1]]` is the column `(x, y)`.
    pub(super) columns: Vec<u32>,
    /// Per voxel: for a backing voxel, the surface voxel whose radiosity it shows; else NONE.
    pub(super) proxy: Vec<u32>,
    /// Per voxel: the fraction of a line's cross-section its surfaces cover (below 1 on the
    /// free edges of a surface, so that conservative voxels do not dilate emitters).
    pub(super) coverage: Vec<f32>,
    /// Per voxel: signed distance (grid units) from its centre to its surface's plane.
    pub(super) height: Vec<f32>,
    /// Per voxel: the same for the back side's plane, along the back normal.
    pub(super) back_height: Vec<f32>,
    /// Edge voxels: every surface through them.
    pub(super) edges: HashMap<u32, Vec<EdgeSurface>>,
    /// Partly covered voxels on a free rim: where the rim runs.
    pub(super) rims: HashMap<u32, FreeRim>,
    /// Per voxel: the curved smooth surface it lies on (see [`VoxelScene::smooth_surface`]),
    /// or `NO_SURFACE`.
    pub(super) smooth: Vec<u32>,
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
            light_groups: None,
            columns,
            proxy: vec![NO_PROXY; n],
            coverage: vec![1.0; n],
            height: vec![0.0; n],
            back_height: vec![0.0; n],
            edges: HashMap::new(),
            rims: HashMap::new(),
            smooth: vec![NO_SURFACE; n],
        }
    }

    /// A voxel scene of surface voxels only (any order, one per cell).
    pub(super) fn from_surface(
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
    pub(super) fn with_surface(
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
                    s.proxy = s.proxy.map(moved).filter(|&q| q != NO_PROXY);
                }
                (remap[i as usize], surfaces)
            })
            .collect();
        let rims = self
            .rims
            .into_iter()
            .filter(|(i, _)| remap[*i as usize] != NO_PROXY)
            .map(|(i, rim)| (remap[i as usize], rim))
            .collect();
        let mut vs = VoxelScene::new(self.grid, voxels, self.materials);
        debug_assert_eq!(vs.voxels.len(), proxy.len());
        vs.rims = rims;
        vs.height = height;
        vs.back_height = back_height;
        vs.coverage = coverage;
        vs.proxy = proxy;
        vs.edges = edges;
        vs.smooth = smooth;
        vs
    }

    /// The grid the voxels lie on.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The surface voxels, sorted lexicographically by position, one per cell.
    pub fn voxels(&self) -> &[Voxel] {
        &self.voxels
    }

    /// The number of surface voxels.
    pub fn len(&self) -> usize {
        self.voxels.len()
    }

    /// Whether there are no surface voxels.
    pub fn is_empty(&self) -> bool {
        self.voxels.is_empty()
    }

    /// The scene's materials, which [`Voxel::material`] indexes.
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The sky: light arriving from outside the scene along every escaping direction.
    pub fn sky(&self) -> Option<&Sky> {
        self.sky.as_ref()
    }

    /// The sun: a directional light with exact hard shadows.
    pub fn sun(&self) -> Option<&Sun> {
        self.sun.as_ref()
    }

    /// The scene's triangles, in world units, against which shadow rays test exact
    /// visibility; empty when the scene has voxel solids, whose voxels are the geometry.
    pub fn occluders(&self) -> &[crate::geom::triangle::Triangle] {
        &self.occluders
    }

    /// The voxels to edit in place, for tests that change a voxel's sides (never its
    /// position, which the tables index).
    #[cfg(test)]
    pub(crate) fn voxels_mut(&mut self) -> &mut [Voxel] {
        &mut self.voxels
    }

    /// The occluders to edit, for tests.
    #[cfg(test)]
    pub(crate) fn occluders_mut(&mut self) -> &mut Vec<crate::geom::triangle::Triangle> {
        &mut self.occluders
    }

    /// The scene's light groups, which a solve with
    /// [`light_groups`](crate::transport::options::SolveOptions::light_groups) keeps apart;
    /// `None` when the scene has no light.
    pub fn light_groups(&self) -> Option<&LightGroups> {
        self.light_groups.as_ref()
    }

    /// These voxels with no triangles to test shadow rays against: the direct light's rays
    /// then walk the voxel grid, as they do for scenes of voxel solids.
    pub fn without_occluders(mut self) -> VoxelScene {
        self.occluders = Vec::new();
        self
    }

    /// This voxel scene with its materials' emission from `materials` (the same
    /// materials, in the same order, with other emission: a relit scene's), which keeps
    /// every voxel's geometry.
    pub(crate) fn with_emission(mut self, materials: &[Material]) -> VoxelScene {
        for (m, new) in self.materials.iter_mut().zip(materials) {
            m.emission = new.emission;
        }
        self
    }

    /// This voxel scene lit from outside by `sky` and `sun` (each optional).
    pub fn with_light(mut self, sky: Option<Sky>, sun: Option<Sun>) -> VoxelScene {
        self.sky = sky;
        self.sun = sun;
        self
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
                .filter(|s| s.proxy.is_some())
                .max_by(|a, b| {
                    a.normal
                        .dot(towards_viewer)
                        .total_cmp(&b.normal.dot(towards_viewer))
                });
            return best
                .filter(|b| b.normal.dot(towards_viewer) >= 0.0)
                .and_then(|b| Some((b.proxy? as usize, 0)));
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

    /// The curved smooth surface of a mesh that voxel `i` lies on, if any (a solid's
    /// surface is not one).
    pub fn curved_mesh_surface(&self, i: usize) -> Option<u32> {
        self.smooth_surface(i).filter(|&s| s < SOLID_SURFACES)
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

    /// Per voxel, [`proxy`](Self::proxy) with `u32::MAX` for none: the solvers read the
    /// scene's arrays as they are.
    pub(crate) fn proxies(&self) -> &[u32] {
        &self.proxy
    }

    /// Per voxel, [`coverage`](Self::coverage).
    pub(crate) fn coverages(&self) -> &[f32] {
        &self.coverage
    }

    /// Per voxel, [`smooth_surface`](Self::smooth_surface) with `u32::MAX` for none.
    pub(crate) fn smooth_surfaces(&self) -> &[u32] {
        &self.smooth
    }

    /// Per side (front, back) and voxel, [`side_height`](Self::side_height).
    pub(crate) fn heights(&self) -> [&[f32]; 2] {
        [&self.height, &self.back_height]
    }

    /// Fraction of a line's cross-section that the voxel's surfaces cover (1 inside a
    /// surface, about 1/2 on a free edge, 1/4 at a free corner).
    pub fn coverage(&self, i: usize) -> f32 {
        self.coverage[i]
    }

    /// Where the surface's free rim runs through partly covered voxel `i` (`None` inside
    /// a surface, where surfaces meet, and where no rim stands clearly to one side).
    pub fn free_rim(&self, i: usize) -> Option<&FreeRim> {
        self.rims.get(&(i as u32))
    }

    /// Every free rim voxel's rim, by voxel index.
    pub(crate) fn free_rims(&self) -> &HashMap<u32, FreeRim> {
        &self.rims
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
        let m = self.voxels[i].material.side(s)?;
        Some(&self.materials[m as usize])
    }

    /// Total surface area (both sides of two-sided surfaces counted).
    pub fn total_area(&self) -> f64 {
        self.voxels
            .iter()
            .map(|v| v.area[0] as f64 + v.area[1] as f64)
            .sum()
    }
}
