//! A bounding volume hierarchy over triangles: the nearest hit for the smooth render,
//! any hit for the direct scheme's exact shadow rays.
//!
//! Written here rather than taken from a crate: the maintained `bvh` crate works in
//! `nalgebra` types and needs a newer Rust than this workspace's minimum, while the scene
//! is in `glam` `f64`; a median-split tree over a few thousand to a few million triangles
//! is short and fast enough.

use glam::DVec3;

use crate::geom::triangle::Triangle;

/// A triangle prepared for intersection: one vertex, two edges, its unit normal.
#[derive(Clone, Copy, Debug)]
pub(crate) struct TracedTriangle {
    origin: DVec3,
    edge1: DVec3,
    edge2: DVec3,
    pub normal: DVec3,
    pub two_sided: bool,
    pub material: u32,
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
    /// Index of the triangle hit, in the order given to [`Bvh::new`].
    pub triangle: usize,
    /// Distance along the ray (in units of its direction's length).
    pub t: f64,
}

/// A bounding volume hierarchy over a scene's triangles, split at the median centroid
/// along the longest axis of each node.
pub struct Bvh {
    pub(crate) triangles: Vec<TracedTriangle>,
    /// Per kept triangle, its index in the triangles the hierarchy was built over.
    source: Vec<u32>,
    /// Triangle indices in leaf order.
    order: Vec<u32>,
    nodes: Vec<Node>,
}

impl Bvh {
    /// Build over `triangles`; degenerate ones (no area, non-finite) are left out, so a
    /// [`Hit`] names an index into the kept ones, which keep their relative order.
    pub fn new(triangles: &[Triangle]) -> Bvh {
        let (traced, source): (Vec<TracedTriangle>, Vec<u32>) = triangles
            .iter()
            .enumerate()
            .filter_map(|(i, t)| {
                let normal = t.cross().try_normalize()?;
                let [a, b, c] = t.vertices;
                let traced = TracedTriangle {
                    origin: a,
                    edge1: b - a,
                    edge2: c - a,
                    normal,
                    two_sided: t.two_sided,
                    material: t.material,
                };
                Some((traced, i as u32))
            })
            .unzip();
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
            source,
            order,
            nodes,
        }
    }

    /// Per triangle of the `count` it was built over, its index among the traced ones
    /// (what a [`Hit`] names); `None` for a degenerate one left out.
    pub(crate) fn traced_indices(&self, count: usize) -> Vec<Option<u32>> {
        let mut traced = vec![None; count];
        for (k, &i) in self.source.iter().enumerate() {
            if let Some(slot) = traced.get_mut(i as usize) {
                *slot = Some(k as u32);
            }
        }
        traced
    }

    /// Per triangle (in [`Hit`] order), a normal at each corner for smooth shading: the
    /// area-weighted mean normal of the triangles sharing that corner (vertices welded by
    /// position) that turn from this one by less than 40 degrees. A curved mesh then
    /// shades smoothly, as renderers shade meshes; a box keeps its flat faces.
    /// `triangles` are those the hierarchy was built over: their own vertices are welded
    /// (a corner rebuilt as `origin + edge` is not always the same number).
    pub(crate) fn corner_normals(&self, triangles: &[Triangle]) -> Vec<[DVec3; 3]> {
        let key = |v: DVec3| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        let corners = |i: usize| triangles[self.source[i] as usize].vertices;
        let mut at: std::collections::HashMap<[u64; 3], Vec<u32>> = Default::default();
        for i in 0..self.triangles.len() {
            for v in corners(i) {
                at.entry(key(v)).or_default().push(i as u32);
            }
        }
        self.triangles
            .iter()
            .enumerate()
            .map(|(i, t)| {
                corners(i).map(|v| {
                    let sum: DVec3 = at[&key(v)]
                        .iter()
                        .map(|&j| &self.triangles[j as usize])
                        .filter(|s| s.normal.dot(t.normal) >= crate::geom::triangle::CREASE)
                        .map(|s| s.edge1.cross(s.edge2))
                        .sum();
                    sum.try_normalize().unwrap_or(t.normal)
                })
            })
            .collect()
    }

    /// The shading normal of triangle `i` (front side) at the point `p` on it, from its
    /// corner normals ([`Bvh::corner_normals`]) by barycentric weights.
    pub(crate) fn shading_normal(&self, corners: &[[DVec3; 3]], i: usize, p: DVec3) -> DVec3 {
        let t = &self.triangles[i];
        let d = p - t.origin;
        let (e1, e2) = (t.edge1, t.edge2);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (d1, d2) = (d.dot(e1), d.dot(e2));
        let det = d11 * d22 - d12 * d12;
        if det <= 0.0 {
            return t.normal;
        }
        let v = ((d22 * d1 - d12 * d2) / det).clamp(0.0, 1.0);
        let w = ((d11 * d2 - d12 * d1) / det).clamp(0.0, 1.0 - v);
        let n = corners[i];
        (n[0] * (1.0 - v - w) + n[1] * v + n[2] * w)
            .try_normalize()
            .unwrap_or(t.normal)
    }

    /// Whether any triangle meets the segment `origin + t dir`, `t_min < t < t_max`, either
    /// side. A hit within `1e-7` of a triangle's edge counts, so that a ray through the
    /// diagonal of a quad, or the edge two walls share, cannot slip between them.
    pub fn occluded(&self, origin: DVec3, dir: DVec3, t_min: f64, t_max: f64) -> bool {
        let mut found = false;
        self.walk(origin, dir, t_max, |_, t, _| {
            found = t > t_min;
            found
        });
        found
    }

    /// The nearest triangle the ray `origin + t dir`, `t > 0`, meets (either side). As
    /// for [`Bvh::occluded`], a hit within `1e-7` of an edge counts: a ray aimed at a
    /// quad's centre, on its diagonal, found neither triangle.
    pub fn nearest_hit(&self, origin: DVec3, dir: DVec3) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        self.walk(origin, dir, f64::INFINITY, |triangle, t, t_max| {
            *t_max = t;
            best = Some(Hit { triangle, t });
            false
        });
        best
    }

    /// Walk the nodes the ray `origin + t dir` enters before `t_max`, the nearer child
    /// first, and call `hit(triangle, t, t_max)` for every triangle it meets at `t`
    /// below `t_max` (either side, edges with their slack). `hit` may lower `t_max`, which
    /// culls what lies beyond, and returns whether to stop.
    fn walk(
        &self,
        origin: DVec3,
        dir: DVec3,
        mut t_max: f64,
        mut hit: impl FnMut(usize, f64, &mut f64) -> bool,
    ) {
        if self.nodes.is_empty() {
            return;
        }
        let inv_dir = dir.recip();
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
                    let tri = &self.triangles[k as usize];
                    if let Some(t) = intersect_within(tri, origin, dir, EDGE_SLACK)
                        && t < t_max
                        && hit(k as usize, t, &mut t_max)
                    {
                        return;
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

/// Barycentric slack of [`Bvh::occluded`].
const EDGE_SLACK: f64 = 1e-7;

/// Distance along the ray to triangle `tri` (Möller & Trumbore 1997), either side, the
/// triangle grown by `slack` in barycentric terms.
fn intersect_within(tri: &TracedTriangle, origin: DVec3, dir: DVec3, slack: f64) -> Option<f64> {
    let p = dir.cross(tri.edge2);
    let det = tri.edge1.dot(p);
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - tri.origin;
    let u = s.dot(p) * inv;
    if !(-slack..=1.0 + slack).contains(&u) {
        return None;
    }
    let q = s.cross(tri.edge1);
    let v = dir.dot(q) * inv;
    if v < -slack || u + v > 1.0 + slack {
        return None;
    }
    let t = tri.edge2.dot(q) * inv;
    (t > 0.0).then_some(t)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(vertices: [DVec3; 3]) -> Triangle {
        Triangle {
            vertices,
            material: 0,
            two_sided: false,
        }
    }

    /// Regression: a probe at the centre of the Cornell short block's front face, which is
    /// on the diagonal its quad is cut along, met neither triangle.
    #[test]
    fn rays_along_a_quads_diagonal_hit_it() {
        let [a, b, c, d] = [
            DVec3::new(130.0, 0.0, 65.0),
            DVec3::new(130.0, 165.0, 65.0),
            DVec3::new(290.0, 165.0, 114.0),
            DVec3::new(290.0, 0.0, 114.0),
        ];
        let bvh = Bvh::new(&[tri([a, b, c]), tri([a, c, d])]);
        let n = (b - a).cross(c - a).normalize();
        for k in 1..200 {
            let p = a + (c - a) * (k as f64 / 200.0);
            for scale in [0.5, 2.9, 4.369] {
                let normal = n + DVec3::splat(1e-17 * k as f64);
                let hit = bvh.nearest_hit(p + normal * scale, -normal);
                assert!(
                    hit.is_some_and(|h| (h.t - scale).abs() < 1e-6),
                    "{k} {scale}"
                );
            }
        }
    }

    #[test]
    fn shading_normals_are_smooth_across_gentle_edges_and_flat_across_creases() {
        // Two triangles folded 20 degrees along the x axis (a gentle edge), and a third
        // meeting the first at 90 degrees along its far edge (a crease); at the origin,
        // and moved and scaled to where a vertex rebuilt as `origin + edge` from another
        // corner is not the same number (regression: those corners were not welded, and
        // showed facets).
        let a = 10f64.to_radians();
        for (shift, scale) in [(DVec3::ZERO, 1.0), (DVec3::new(5.74, 0.18, 29.768), 4.3837)] {
            let at = |p: DVec3| shift + p * scale;
            let (o, x) = (at(DVec3::ZERO), at(DVec3::X));
            let left = at(DVec3::new(0.0, -a.cos(), a.sin()));
            let right = at(DVec3::new(0.0, a.cos(), a.sin()));
            let up_right = right + DVec3::Z * scale;
            let triangles = [
                tri([o, x, right]),
                tri([left, x, o]),
                tri([right, x, up_right]),
            ];
            let bvh = Bvh::new(&triangles);
            let corners = bvh.corner_normals(&triangles);
            let up = DVec3::Z;
            // On the fold the two share the mean normal, straight up.
            for (i, k) in [(0, 0), (0, 1), (1, 2), (1, 1)] {
                assert!(
                    (corners[i][k] - up).length() < 1e-9,
                    "{i} {k}: {}",
                    corners[i][k]
                );
            }
            // The far corners keep their own triangle's normal: no smoothing over a crease.
            assert!((corners[0][2] - bvh.triangles[0].normal).length() < 1e-9);
            assert!((corners[2][0] - bvh.triangles[2].normal).length() < 1e-9);
            // Between the corners, by barycentric weights: on the fold, straight up;
            // halfway to the far corner, between the two.
            let mid = (o + x) * 0.5;
            let on_fold = bvh.shading_normal(&corners, 0, mid);
            assert!((on_fold - up).length() < 1e-9);
            let half = bvh.shading_normal(&corners, 0, (mid + right) * 0.5);
            let n0 = bvh.triangles[0].normal;
            assert!(
                half.dot(up) > n0.dot(up) && half.dot(n0) > up.dot(n0) - 1e-12,
                "{half}"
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

    #[test]
    fn occlusion_sees_triangles_between_the_ends_only() {
        let wall = |z: f64| Triangle {
            vertices: [
                DVec3::new(-1.0, -1.0, z),
                DVec3::new(1.0, -1.0, z),
                DVec3::new(1.0, 1.0, z),
            ],
            material: 0,
            two_sided: false,
        };
        let bvh = Bvh::new(&[wall(0.5)]);
        let (o, d) = (DVec3::new(0.5, -0.5, 0.0), DVec3::Z);
        assert!(bvh.occluded(o, d, 1e-9, 1.0));
        assert!(!bvh.occluded(o, d, 1e-9, 0.4), "the wall is past the end");
        assert!(!bvh.occluded(o, -d, 1e-9, 1.0), "the wall is behind");
        // Exactly through the triangle's hypotenuse: still stopped.
        assert!(bvh.occluded(DVec3::new(0.25, 0.25, 0.0), d, 1e-9, 1.0));
    }
}
