//! Smooth reconstruction: images of a solution drawn on the scene's own triangles.
//!
//! [`crate::render`] shows the first voxel a ray meets, so every voxel is a flat square
//! on screen. Here rays are traced against the original triangles (through a bounding
//! volume hierarchy, [`Bvh`]) and the radiosity at the hit point is interpolated from the
//! voxels of the same surface around it, by the same neighbour rule as the baked mesh
//! ([`crate::export::bake_mesh`]) with a tent that fades to zero at its radius, so shading
//! varies continuously across a wall instead of in voxel-sized steps.
//!
//! Both looks ([`Look`]) take several samples per pixel ([`subpixel_offsets`]) and
//! average them (a box filter), which smooths the staircase along silhouettes.
//!
//! The BVH is written here rather than taken from a crate: the maintained `bvh` crate
//! works in `nalgebra` types and needs a newer Rust than this workspace's minimum, while
//! the scene is in `glam` `f64`; a median-split tree over a few thousand to a few million
//! triangles is short and fast enough for one image.

use glam::DVec3;
use rayon::prelude::*;

use crate::export::surface_radiosity;
use crate::render::{CameraBasis, Image, RenderOptions, shade};
use crate::scene::{Camera, Scene, Triangle};
use crate::solver::Solution;
use crate::voxelize::VoxelScene;

/// How an image is reconstructed from the solution.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Look {
    /// The scene's triangles, radiosity interpolated from the voxels of each surface.
    Smooth,
    /// The voxels themselves, each side one flat colour (the natural look of voxel art).
    Voxels,
}

impl Look {
    /// The look a scene gets unless one is asked for: smooth when it is made of triangles
    /// only; voxels when it has voxel solids (.vox models, volumes), which have no
    /// triangles to trace.
    pub fn default_for(scene: &Scene) -> Look {
        if scene.triangles.is_empty() || !scene.solids.is_empty() {
            Look::Voxels
        } else {
            Look::Smooth
        }
    }
}

/// Most samples per pixel accepted: past this an image gains nothing visible.
pub const MAX_SAMPLES: u32 = 256;

/// Samples per pixel when none are asked for.
pub const DEFAULT_SAMPLES: u32 = 4;

/// Everything that shapes an image besides the scene, solution and camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImageOptions {
    pub size: RenderOptions,
    pub look: Look,
    /// Samples per pixel, at least 1 (0 is taken as 1).
    pub samples: u32,
}

/// Interpolation radius (voxels) of the smooth look: wide enough that a point between
/// voxel centres always has several neighbours on its surface, narrow enough that light
/// does not bleed far past shadow edges.
const SMOOTH_RADIUS: f64 = 2.0;

/// The sub-pixel sample positions for `samples` per pixel, in `[0, 1)^2`.
///
/// Stratified in x (one sample per column of width `1 / n`) and spread in y by the golden
/// ratio (a rank-1 Kronecker lattice): a rotated-grid pattern with no two samples on one
/// row or column, so near-horizontal and near-vertical edges get `n` distinct coverage
/// levels. Deterministic: the same image every run. One sample is the pixel centre.
pub fn subpixel_offsets(samples: u32) -> Vec<(f64, f64)> {
    let n = samples.max(1);
    let golden = 0.5 * (5f64.sqrt() - 1.0);
    (0..n)
        .map(|k| {
            let x = (f64::from(k) + 0.5) / f64::from(n);
            let y = (0.5 + f64::from(k) * golden).fract();
            (x, y)
        })
        .collect()
}

/// Render `solution` of `scene` (voxelised as `voxels`) from `camera`.
///
/// With [`Look::Voxels`] and one sample this is exactly [`crate::render::render`]. With
/// [`Look::Smooth`] each sample is traced against `scene.triangles`: a front side shows
/// the radiosity of its surface at the hit point (see [`crate::export::surface_radiosity`]),
/// the back of a two-sided triangle that of its back side, the back of a one-sided
/// triangle is black, and so are misses. Pixels are the mean of their samples.
pub fn render_image(
    scene: &Scene,
    voxels: &VoxelScene,
    solution: &Solution,
    camera: &Camera,
    options: &ImageOptions,
) -> Image {
    let (width, height) = options.size.size(camera);
    let mut pixels = vec![[0.0f32; 3]; width as usize * height as usize];
    // A solution that does not match the scene draws black instead of panicking (the
    // voxel look checks each lookup itself).
    let mismatched = solution.radiosity.len() < 2 * voxels.voxels.len();
    let basis = CameraBasis::new(camera, width, height);
    let Some(basis) = basis.filter(|_| !(mismatched && options.look == Look::Smooth)) else {
        return Image {
            width,
            height,
            pixels,
        };
    };
    let bvh = match options.look {
        Look::Smooth => Some(Bvh::new(&scene.triangles)),
        Look::Voxels => None,
    };
    let offsets = subpixel_offsets(options.samples);
    let scale = 1.0 / offsets.len() as f32;
    let origin = camera.position;
    pixels
        .par_chunks_mut(width as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, pixel) in row.iter_mut().enumerate() {
                let mut sum = [0.0f32; 3];
                for &(dx, dy) in &offsets {
                    let dir = basis.ray_through(x as f64 + dx, y as f64 + dy);
                    let value = match &bvh {
                        Some(bvh) => shade_smooth(bvh, voxels, solution, origin, dir),
                        None => shade(voxels, solution, origin, dir),
                    };
                    for c in 0..3 {
                        sum[c] += value[c];
                    }
                }
                *pixel = sum.map(|c| c * scale);
            }
        });
    Image {
        width,
        height,
        pixels,
    }
}

/// Radiance seen along `origin + t dir` on the triangles, interpolated from the voxels.
fn shade_smooth(
    bvh: &Bvh,
    voxels: &VoxelScene,
    solution: &Solution,
    origin: DVec3,
    dir: DVec3,
) -> [f32; 3] {
    let Some(hit) = bvh.nearest_hit(origin, dir) else {
        return [0.0; 3];
    };
    let triangle = &bvh.triangles[hit.triangle];
    let normal = triangle.normal;
    let facing = if normal.dot(dir) < 0.0 {
        normal
    } else if triangle.two_sided {
        -normal
    } else {
        return [0.0; 3];
    };
    let point = origin + dir * hit.t;
    surface_radiosity(
        voxels,
        solution,
        point,
        facing.as_vec3(),
        Some(triangle.material),
        SMOOTH_RADIUS,
        SMOOTH_RADIUS,
    )
    .map_or([0.0; 3], |b| b.map(|c| c * std::f32::consts::FRAC_1_PI))
}

// ---------------------------------------------------------------------------------------
// Bounding volume hierarchy
// ---------------------------------------------------------------------------------------

/// A triangle prepared for intersection: one vertex, two edges, its unit normal.
#[derive(Clone, Copy, Debug)]
struct TracedTriangle {
    origin: DVec3,
    edge1: DVec3,
    edge2: DVec3,
    normal: DVec3,
    two_sided: bool,
    material: u32,
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug)]
struct Aabb {
    min: DVec3,
    max: DVec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        min: DVec3::INFINITY,
        max: DVec3::NEG_INFINITY,
    };

    fn grow(self, p: DVec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    fn union(self, other: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Entry distance of the ray (given by `origin` and `1 / dir`) if it meets the box
    /// before `t_max`.
    fn entry(&self, origin: DVec3, inv_dir: DVec3, t_max: f64) -> Option<f64> {
        let t0 = (self.min - origin) * inv_dir;
        let t1 = (self.max - origin) * inv_dir;
        // NaN (0 * inf on a slab face) compares false and is ignored by min/max.
        let near = t0.min(t1).max_element().max(0.0);
        let far = t0.max(t1).min_element().min(t_max);
        (near <= far).then_some(near)
    }
}

/// A node: its box and either two children (`count == 0`, left child next in the array,
/// right at `index`) or a leaf of `count` triangles from `index` in the order list.
#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    index: u32,
    count: u32,
}

/// Triangles a leaf holds at most.
const LEAF_SIZE: usize = 4;

/// A ray's nearest triangle: its index among the traced triangles and the distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub triangle: usize,
    pub t: f64,
}

/// A bounding volume hierarchy over a scene's triangles, split at the median centroid
/// along the longest axis of each node.
pub struct Bvh {
    triangles: Vec<TracedTriangle>,
    /// Triangle indices in leaf order.
    order: Vec<u32>,
    nodes: Vec<Node>,
}

impl Bvh {
    /// Build over `triangles`; degenerate ones (no area, non-finite) are left out, so a
    /// [`Hit`] names an index into the kept ones, which keep their relative order.
    pub fn new(triangles: &[Triangle]) -> Bvh {
        let traced: Vec<TracedTriangle> = triangles
            .iter()
            .filter_map(|t| {
                let normal = t.cross().try_normalize()?;
                let [a, b, c] = t.vertices;
                Some(TracedTriangle {
                    origin: a,
                    edge1: b - a,
                    edge2: c - a,
                    normal,
                    two_sided: t.two_sided,
                    material: t.material,
                })
            })
            .collect();
        let boxes: Vec<Aabb> = traced
            .iter()
            .map(|t| {
                Aabb::EMPTY
                    .grow(t.origin)
                    .grow(t.origin + t.edge1)
                    .grow(t.origin + t.edge2)
            })
            .collect();
        let centroids: Vec<DVec3> = boxes.iter().map(|b| (b.min + b.max) * 0.5).collect();
        let mut order: Vec<u32> = (0..traced.len() as u32).collect();
        let mut nodes = Vec::with_capacity(2 * traced.len() / LEAF_SIZE + 1);
        if !order.is_empty() {
            build(&mut nodes, &mut order, 0, &boxes, &centroids);
        }
        Bvh {
            triangles: traced,
            order,
            nodes,
        }
    }

    /// The nearest triangle the ray `origin + t dir`, `t > 0`, meets (either side).
    pub fn nearest_hit(&self, origin: DVec3, dir: DVec3) -> Option<Hit> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv_dir = dir.recip();
        let mut best: Option<Hit> = None;
        let mut t_max = f64::INFINITY;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if node.bounds.entry(origin, inv_dir, t_max).is_none() {
                continue;
            }
            if node.count > 0 {
                let range = node.index as usize..(node.index + node.count) as usize;
                for &k in &self.order[range] {
                    if let Some(t) = intersect(&self.triangles[k as usize], origin, dir)
                        && t < t_max
                    {
                        t_max = t;
                        best = Some(Hit {
                            triangle: k as usize,
                            t,
                        });
                    }
                }
                continue;
            }
            // Visit the nearer child first so the farther is often culled by `t_max`.
            let (left, right) = (n + 1, node.index);
            let entry = |c: u32| self.nodes[c as usize].bounds.entry(origin, inv_dir, t_max);
            match (entry(left), entry(right)) {
                (Some(l), Some(r)) if l <= r => stack.extend([right, left]),
                (Some(_), Some(_)) => stack.extend([left, right]),
                (Some(_), None) => stack.push(left),
                (None, Some(_)) => stack.push(right),
                (None, None) => {}
            }
        }
        best
    }
}

/// Build the subtree over `order` (which starts at `offset` in the full order list) and
/// append it to `nodes`, root first. Recursion depth is about `log2(n / LEAF_SIZE)`:
/// median splits halve the list.
fn build(
    nodes: &mut Vec<Node>,
    order: &mut [u32],
    offset: usize,
    boxes: &[Aabb],
    centroids: &[DVec3],
) {
    let bounds = order
        .iter()
        .fold(Aabb::EMPTY, |b, &k| b.union(boxes[k as usize]));
    let me = nodes.len();
    nodes.push(Node {
        bounds,
        index: offset as u32,
        count: order.len() as u32,
    });
    if order.len() <= LEAF_SIZE {
        return;
    }
    let spread = order
        .iter()
        .fold(Aabb::EMPTY, |b, &k| b.grow(centroids[k as usize]));
    let extent = spread.max - spread.min;
    let axis = if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    };
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
    });
    let (left, right) = order.split_at_mut(mid);
    build(nodes, left, offset, boxes, centroids);
    let right_index = nodes.len() as u32;
    build(nodes, right, offset + mid, boxes, centroids);
    nodes[me].index = right_index;
    nodes[me].count = 0;
}

/// Distance along the ray to triangle `tri` (Möller & Trumbore 1997), either side.
fn intersect(tri: &TracedTriangle, origin: DVec3, dir: DVec3) -> Option<f64> {
    let p = dir.cross(tri.edge2);
    let det = tri.edge1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - tri.origin;
    let u = s.dot(p) * inv;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(tri.edge1);
    let v = dir.dot(q) * inv;
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = tri.edge2.dot(q) * inv;
    (t > 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::voxelize::voxelize;

    /// A unit quad in the plane z = 0 facing +z, alone in its scene, voxelised.
    fn quad_scene(two_sided: bool) -> (Scene, VoxelScene) {
        let mut scene = Scene::new("quad");
        let m = scene.add_material("m", [0.5; 3], [0.0; 3]);
        let v = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ];
        scene.add_quad(v, m, two_sided);
        let voxels = voxelize(&scene, 16).unwrap();
        (scene, voxels)
    }

    /// Every front side `pi * (1, 0, 0)`, every back side `pi * (0, 1, 0)`.
    fn front_red_back_green(voxels: &VoxelScene) -> Solution {
        let pi = std::f32::consts::PI;
        Solution {
            radiosity: (0..2 * voxels.voxels.len())
                .map(|k| {
                    if k % 2 == 0 {
                        [pi, 0.0, 0.0]
                    } else {
                        [0.0, pi, 0.0]
                    }
                })
                .collect(),
            irradiance: vec![[0.0; 3]; 2 * voxels.voxels.len()],
            ..Solution::default()
        }
    }

    fn centre_pixel(scene: &Scene, voxels: &VoxelScene, solution: &Solution, z: f64) -> [f32; 3] {
        let camera = Camera {
            position: DVec3::new(0.5, 0.5, z),
            look_at: DVec3::new(0.5, 0.5, 0.0),
            up: DVec3::Y,
            fov_deg: 10.0,
            width: 3,
            height: 3,
        };
        let options = ImageOptions {
            size: RenderOptions::default(),
            look: Look::Smooth,
            samples: 4,
        };
        render_image(scene, voxels, solution, &camera, &options).pixels[4]
    }

    fn approx(a: [f32; 3], b: [f32; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn two_sided_back_shows_its_own_radiosity() {
        let (scene, voxels) = quad_scene(true);
        let solution = front_red_back_green(&voxels);
        let front = centre_pixel(&scene, &voxels, &solution, 5.0);
        assert!(approx(front, [1.0, 0.0, 0.0]), "{front:?}");
        let back = centre_pixel(&scene, &voxels, &solution, -5.0);
        assert!(approx(back, [0.0, 1.0, 0.0]), "{back:?}");
    }

    #[test]
    fn one_sided_back_is_black() {
        let (scene, voxels) = quad_scene(false);
        let solution = front_red_back_green(&voxels);
        let front = centre_pixel(&scene, &voxels, &solution, 5.0);
        assert!(approx(front, [1.0, 0.0, 0.0]), "{front:?}");
        assert_eq!(centre_pixel(&scene, &voxels, &solution, -5.0), [0.0; 3]);
    }

    /// Regression: a lamp set into a ceiling, in the same plane, bled into the ceiling
    /// around it (the interpolation took every voxel of the plane), which haloed the
    /// Cornell box's lamp by two voxels.
    #[test]
    fn coplanar_materials_do_not_bleed_into_each_other() {
        let mut scene = Scene::new("ceiling and lamp");
        let ceiling = scene.add_material("ceiling", [0.5; 3], [0.0; 3]);
        let lamp = scene.add_material("lamp", [0.5; 3], [10.0; 3]);
        let quad = |x0: f64, x1: f64| {
            [
                DVec3::new(x0, 0.0, 0.0),
                DVec3::new(x1, 0.0, 0.0),
                DVec3::new(x1, 1.0, 0.0),
                DVec3::new(x0, 1.0, 0.0),
            ]
        };
        scene.add_quad(quad(0.0, 0.5), ceiling, false);
        scene.add_quad(quad(0.5, 1.0), lamp, false);
        let voxels = voxelize(&scene, 16).unwrap();
        let pi = std::f32::consts::PI;
        let solution = Solution {
            radiosity: (0..2 * voxels.voxels.len())
                .map(|k| {
                    let m = voxels.voxels[k / 2].material[k % 2];
                    if m == lamp {
                        [10.0 * pi; 3]
                    } else {
                        [0.1 * pi; 3]
                    }
                })
                .collect(),
            irradiance: vec![[0.0; 3]; 2 * voxels.voxels.len()],
            ..Solution::default()
        };
        // Half a voxel from the boundary, on either side.
        for (x, expect) in [(0.47, 0.1), (0.53, 10.0)] {
            let camera = Camera {
                position: DVec3::new(x, 0.5, 5.0),
                look_at: DVec3::new(x, 0.5, 0.0),
                up: DVec3::Y,
                fov_deg: 0.05,
                width: 1,
                height: 1,
            };
            let options = ImageOptions {
                size: RenderOptions::default(),
                look: Look::Smooth,
                samples: 1,
            };
            let pixel = render_image(&scene, &voxels, &solution, &camera, &options).pixels[0];
            assert!(approx(pixel, [expect; 3]), "x = {x}: {pixel:?}");
        }
    }

    #[test]
    fn mismatched_solution_draws_black() {
        let (scene, voxels) = quad_scene(false);
        let pixel = centre_pixel(&scene, &voxels, &Solution::default(), 5.0);
        assert_eq!(pixel, [0.0; 3]);
    }

    #[test]
    fn offsets_are_stratified_and_deterministic() {
        assert_eq!(subpixel_offsets(1), vec![(0.5, 0.5)]);
        assert_eq!(subpixel_offsets(0), subpixel_offsets(1));
        for n in [2, 4, 9, 16, 256] {
            let offsets = subpixel_offsets(n);
            assert_eq!(offsets.len(), n as usize);
            assert_eq!(offsets, subpixel_offsets(n));
            let mut rows: Vec<usize> = Vec::new();
            for (k, &(x, y)) in offsets.iter().enumerate() {
                assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
                // One sample per column.
                assert_eq!((x * f64::from(n)) as usize, k);
                rows.push((y * f64::from(n)) as usize);
            }
            rows.sort_unstable();
            rows.dedup();
            // Nearly every row too: the golden-ratio sequence fills rows evenly.
            assert!(
                rows.len() * 10 >= offsets.len() * 6,
                "{n}: {} rows",
                rows.len()
            );
        }
    }

    #[test]
    fn bvh_of_nothing_and_of_degenerate_triangles_hits_nothing() {
        assert!(Bvh::new(&[]).nearest_hit(DVec3::ZERO, DVec3::Z).is_none());
        let flat = Triangle {
            vertices: [DVec3::ZERO, DVec3::X, DVec3::X * 2.0],
            material: 0,
            two_sided: false,
        };
        let bvh = Bvh::new(&[flat]);
        assert!(
            bvh.nearest_hit(DVec3::new(1.0, 0.0, -1.0), DVec3::Z)
                .is_none()
        );
    }
}
