//! The scene model: materials, triangles, solids, lights, camera and settings, and the
//! builders that add to it.

use glam::DVec3;

use crate::base::error::{Error, Result};
use crate::base::limits::{MAX_BOUNCES, MAX_DIRECTIONS, MAX_RESOLUTION};
use crate::geom::triangle::Triangle;
use crate::scene::camera::Camera;
use crate::scene::groups::{LightGroup, LightGroups};
use crate::scene::light::{Sky, Sun};
use crate::scene::material::Material;
use crate::scene::mesh_part::MeshPart;
use crate::scene::solid::Solid;

/// Discretisation and solver settings (`[voxels]` and `[solver]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Voxels along the longest side of the scene bounds.
    pub resolution: u32,
    /// At least this many directions of the discrete sphere.
    pub directions: u32,
    /// Jacobi iterations; B(0) = E.
    pub bounces: u32,
    /// Conserve energy exactly (`[solver] conserve`, `--conserve`).
    pub conserve: bool,
    /// A coarser sphere for the light reflected twice or more (`[solver]
    /// later_directions`, `--later-directions`; see `SolveOptions::later_directions`).
    pub later_directions: Option<u32>,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            resolution: 128,
            directions: 4000,
            bounces: 8,
            conserve: false,
            later_directions: None,
        }
    }
}

/// A parsed, validated scene: every surface a triangle, or a voxel solid.
///
/// Scenes come from files ([`Scene::load`]) or are built in code:
///
/// ```
/// use glam::DVec3;
/// use voxrad::Scene;
///
/// let mut scene = Scene::new("lamp over a floor");
/// let lamp = scene.add_material("lamp", [0.0; 3], [10.0; 3]);
/// let grey = scene.add_material("grey", [0.6; 3], [0.0; 3]);
/// // A quad is lit on the side from which its corners turn counter-clockwise.
/// let at = |x, y, z| DVec3::new(x, y, z);
/// scene.add_quad([at(0., 2., 0.), at(1., 2., 0.), at(1., 2., 1.), at(0., 2., 1.)], lamp, false);
/// scene.add_quad([at(-1., 0., -1.), at(-1., 0., 2.), at(2., 0., 2.), at(2., 0., -1.)], grey, false);
/// scene.add_box(DVec3::splat(0.25), DVec3::new(0.75, 0.5, 0.75), grey);
/// assert_eq!(scene.triangles.len(), 2 + 2 + 12);
/// ```
#[derive(Clone, Debug)]
pub struct Scene {
    /// The name it was loaded by (built-in name or file path), for messages.
    pub name: String,
    /// Every material; triangles and solids refer to them by index.
    pub materials: Vec<Material>,
    /// Every surface, as triangles (quads and boxes become two and twelve).
    pub triangles: Vec<Triangle>,
    /// Voxel inputs (MagicaVoxel models, labelled volumes): solids whose surface is
    /// extracted on the voxel grid rather than voxelised from triangles.
    pub solids: Vec<Solid>,
    /// Where each solid came from, for messages (`scene.toml: objects[2]`), index for
    /// index with `solids`; solids added without one are named `solids[i]`.
    pub solid_names: Vec<String>,
    /// The parts of the mesh files the scene's triangles came from, and their texture
    /// coordinates, for lightmaps; empty for a scene without mesh objects.
    pub mesh_parts: Vec<MeshPart>,
    /// Light arriving from outside the scene along every direction that leaves it.
    pub sky: Option<Sky>,
    /// A directional light with exact hard shadows.
    pub sun: Option<Sun>,
    /// Named groups of emitting materials (`[[lights]]`), solved apart with
    /// `--light-groups` (see [`LightGroups`](crate::scene::groups::LightGroups)).
    pub light_groups: Vec<LightGroup>,
    /// Things the loader fell back on (a missing MTL, say), for the front end to show.
    pub warnings: Vec<String>,
    /// The camera images are drawn from unless another is given.
    pub camera: Camera,
    /// Discretisation and solver settings.
    pub settings: Settings,
}

impl Settings {
    /// Checks every value against its range, e.g. after command-line overrides.
    /// The message names the setting (`resolution`, `directions`, `bounces`).
    pub fn check(&self) -> Result<()> {
        let checks = [
            ("resolution", self.resolution, 1, MAX_RESOLUTION),
            ("directions", self.directions, 1, MAX_DIRECTIONS),
            ("bounces", self.bounces, 0, MAX_BOUNCES),
            (
                "later-directions",
                self.later_directions.unwrap_or(1),
                1,
                MAX_DIRECTIONS,
            ),
        ];
        for (name, value, lo, hi) in checks {
            if !(lo..=hi).contains(&value) {
                return Err(Error::input(format!(
                    "{name}: must be between {lo} and {hi}, got {value}"
                )));
            }
        }
        Ok(())
    }
}

impl Scene {
    /// Axis-aligned bounds `(min, max)` of all triangles and solids; `(0, 0)` when there
    /// are none.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        let solid_corners = self.solids.iter().flat_map(|s| {
            let (lo, hi) = s.bounds();
            [lo, hi]
        });
        let mut points = self
            .triangles
            .iter()
            .flat_map(|t| t.vertices)
            .chain(solid_corners);
        let Some(first) = points.next() else {
            return (DVec3::ZERO, DVec3::ZERO);
        };
        points.fold((first, first), |(lo, hi), p| (lo.min(p), hi.max(p)))
    }

    /// The common voxel size and a lattice point of the scene's solids, when they share one
    /// lattice (same voxel size, origins a whole number of voxels apart); `None` otherwise or
    /// without solids.
    pub fn solid_lattice(&self) -> Option<(f64, DVec3)> {
        let first = self.solids.first()?;
        let h = first.voxel_size;
        let aligned = self.solids.iter().all(|s| {
            let steps = (s.origin - first.origin) / h;
            (s.voxel_size - h).abs() <= 1e-9 * h
                && (steps - steps.round()).abs().max_element() < 1e-6
        });
        aligned.then_some((h, first.origin))
    }

    /// The resolution at which the grid is the solids' own lattice: the scene's longest extent
    /// in solid voxels. `None` without solids, or when they are on different lattices.
    pub fn native_resolution(&self) -> Option<u32> {
        let (h, _) = self.solid_lattice()?;
        let (min, max) = self.bounds();
        let cells = ((max - min).max_element() / h - 1e-9).ceil().max(1.0);
        Some(cells.min(u32::MAX as f64) as u32)
    }

    /// The light groups a solve with `--light-groups` keeps apart: the declared ones,
    /// then the other emitters, the sky and the sun (see [`LightGroups`]). An input error
    /// when the scene has no light at all.
    pub fn light_groups(&self) -> Result<LightGroups> {
        LightGroups::new(
            &self.name,
            &self.materials,
            &self.light_groups,
            (self.sky.is_some(), self.sun.is_some()),
        )
    }

    /// An empty scene: no materials or triangles, default settings, and a camera
    /// looking at the unit cube.
    pub fn new(name: &str) -> Scene {
        Scene {
            name: name.to_string(),
            materials: Vec::new(),
            triangles: Vec::new(),
            solids: Vec::new(),
            solid_names: Vec::new(),
            mesh_parts: Vec::new(),
            sky: None,
            sun: None,
            light_groups: Vec::new(),
            warnings: Vec::new(),
            camera: Camera::looking_at_box(DVec3::ZERO, DVec3::ONE),
            settings: Settings::default(),
        }
    }

    /// Adds a material and returns its index. Values are not checked here.
    pub fn add_material(&mut self, name: &str, reflectance: [f32; 3], emission: [f32; 3]) -> u32 {
        self.materials.push(Material {
            name: name.to_string(),
            reflectance,
            emission,
        });
        index_u32(self.materials.len() - 1)
    }

    /// Adds a planar convex quad as triangles `v0 v1 v2` and `v0 v2 v3`; its lit
    /// side is where `(v1 - v0) x (v2 - v0)` points.
    pub fn add_quad(&mut self, v: [DVec3; 4], material: u32, two_sided: bool) {
        self.add_triangle([v[0], v[1], v[2]], material, two_sided);
        self.add_triangle([v[0], v[2], v[3]], material, two_sided);
    }

    /// Adds one triangle; its lit side is where `(v1 - v0) x (v2 - v0)` points.
    pub fn add_triangle(&mut self, v: [DVec3; 3], material: u32, two_sided: bool) {
        self.triangles.push(Triangle {
            vertices: v,
            material,
            two_sided,
        });
    }

    /// Adds the six faces of the axis-aligned box `min..max` (12 one-sided
    /// triangles), each lit on the outside.
    pub fn add_box(&mut self, min: DVec3, max: DVec3, material: u32) {
        for axis in 0..3 {
            // (axis, u, v) is a cyclic permutation, so e_u x e_v = +e_axis.
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            for at_max in [false, true] {
                let corner = |cu: bool, cv: bool| {
                    let mut p = DVec3::ZERO;
                    p[axis] = if at_max { max[axis] } else { min[axis] };
                    p[u] = if cu { max[u] } else { min[u] };
                    p[v] = if cv { max[v] } else { min[v] };
                    p
                };
                let (a, b, c, d) = (
                    corner(false, false),
                    corner(true, false),
                    corner(true, true),
                    corner(false, true),
                );
                // a b c d turns around +axis; reverse it on the min side.
                let quad = if at_max { [a, b, c, d] } else { [a, d, c, b] };
                self.add_quad(quad, material, false);
            }
        }
    }
}

fn index_u32(i: usize) -> u32 {
    // Material counts are bounded by the input size, far below 2^32.
    u32::try_from(i).unwrap_or(u32::MAX)
}
