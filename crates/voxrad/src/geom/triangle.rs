//! Triangles, the geometry every surface is made of, and the exact geometric queries on
//! them that the voxeliser and the ray tracers share.

use glam::DVec3;

/// One planar triangle. Its lit side is where `(v1 - v0) x (v2 - v0)` points;
/// `two_sided` surfaces are lit on both sides, each side with its own radiosity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Triangle {
    /// The corners, world coordinates.
    pub vertices: [DVec3; 3],
    /// Index into the scene's materials ([`Scene::materials`](crate::scene::Scene::materials)).
    pub material: u32,
    /// Whether both sides are lit surfaces (else the back is black).
    pub two_sided: bool,
}

impl Triangle {
    /// Unnormalised normal `(v1 - v0) x (v2 - v0)`; its length is twice the area.
    pub fn cross(&self) -> DVec3 {
        let [a, b, c] = self.vertices;
        (b - a).cross(c - a)
    }
}

/// Whether a triangle's area is zero relative to its size (or not computable).
pub fn is_degenerate(t: &[DVec3; 3]) -> bool {
    let [a, b, c] = *t;
    let longest = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    let cross = (b - a).cross(c - a).length();
    // Written so that NaN counts as degenerate.
    cross.is_nan() || cross <= 1e-10 * longest
}

/// Surfaces meeting at a smaller angle than this (cosine of 40 degrees) in a voxel are one
/// smooth surface there, not an edge: the triangles of a finely tessellated curved mesh
/// each make their own plane, and treating every voxel of a bunny as an edge between
/// planes left most of it showing no surface at all.
pub const CREASE: f64 = 0.766;

/// Whether the convex hull of `pts` and the closed unit cube centred at `c` overlap, by the
/// separating axes `axes` (degenerate axes are skipped).
pub fn convex_touches_cube(pts: &[DVec3], axes: &[DVec3], c: DVec3) -> bool {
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
pub fn clipped_area(tri: &[DVec3; 3], corner: DVec3) -> f64 {
    clipped_moment(tri, corner).0
}

/// The triangle clipped to the cube `[corner, corner + 1]`: its area and its centroid
/// (`corner` when the area is 0).
pub fn clipped_moment(tri: &[DVec3; 3], corner: DVec3) -> (f64, DVec3) {
    let none = (0.0, corner);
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
                return none;
            }
        }
    }
    // A polygon lying in the cube's upper face in some axis is counted by the cube above
    // (whose lower face it is), not twice: triangles on the faces of a solid's lattice
    // (a ground quad under a .vox model) keep their area.
    if (0..3).any(|a| poly.iter().all(|p| p[a] == corner[a] + 1.0)) {
        return none;
    }
    // A fan from the first vertex: the area is the length of the summed cross products,
    // the centroid the mean of the fan triangles' centroids weighted by their signed areas
    // along that sum.
    let mut sum = DVec3::ZERO;
    let parts: Vec<(DVec3, DVec3)> = (1..poly.len() - 1)
        .map(|i| {
            let cross = (poly[i] - poly[0]).cross(poly[i + 1] - poly[0]);
            sum += cross;
            (cross, (poly[0] + poly[i] + poly[i + 1]) / 3.0)
        })
        .collect();
    let len = sum.length();
    if len == 0.0 {
        return none;
    }
    let axis = sum / len;
    let centroid = parts
        .iter()
        .map(|(cross, c)| *c * cross.dot(axis))
        .sum::<DVec3>()
        / len;
    (0.5 * len, centroid)
}

/// Closest point of triangle `t` to `p` (Ericson, Real-Time Collision Detection, 5.1.5).
pub fn closest_point_on_triangle(p: DVec3, t: [DVec3; 3]) -> DVec3 {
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
