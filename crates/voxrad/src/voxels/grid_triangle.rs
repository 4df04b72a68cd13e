//! A triangle in grid coordinates, and the voxels its closed cube tests find.

use glam::DVec3;

use crate::geom::grid::Grid;
use crate::geom::triangle::{
    Triangle, clipped_area, clipped_moment, closest_point_on_triangle, convex_touches_cube,
};

/// A triangle in grid coordinates.
#[derive(Clone, Debug)]
pub(crate) struct GridTriangle {
    pub v: [DVec3; 3],
    pub normal: DVec3,
    /// `normal . x = offset` on the plane.
    pub offset: f64,
    pub material: u32,
    pub two_sided: bool,
    /// Scene units squared per grid unit squared.
    pub area_scale: f64,
}

impl GridTriangle {
    pub fn new(t: &Triangle, grid: &Grid) -> Option<GridTriangle> {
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
    pub fn half_thickness(&self) -> f64 {
        0.5 * (self.normal.x.abs() + self.normal.y.abs() + self.normal.z.abs())
    }

    /// Call `f(voxel, area, distance)` for every voxel whose closed cube meets the triangle.
    pub fn for_each_touched_voxel(&self, grid: &Grid, mut f: impl FnMut([i64; 3], f64, f64)) {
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
    pub fn touches(&self, c: DVec3) -> bool {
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
    pub fn backing_touches(&self, c: DVec3) -> bool {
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
    pub fn footprint_coverage(&self, c: DVec3) -> f64 {
        self.footprint_moment(c).0
    }

    /// [`footprint_coverage`](Self::footprint_coverage) and the offset of that covered
    /// part's centroid from `c`, in the square's plane (the dominant axis' component 0).
    pub fn footprint_moment(&self, c: DVec3) -> (f64, DVec3) {
        let w = crate::geom::directions::dominant_axis_f64(self.normal);
        // Reuse the 3D clipper on the flattened triangle: put it in the cube's mid-plane.
        let flat = self.v.map(|p| {
            let mut q = p;
            q[w] = c[w];
            q
        });
        let (area, centroid) = clipped_moment(&flat, c - 0.5);
        let mut offset = centroid - c;
        offset[w] = 0.0;
        (area, offset)
    }

    /// Distance from `p` to the triangle.
    pub fn distance(&self, p: DVec3) -> f64 {
        (closest_point_on_triangle(p, self.v) - p).length()
    }
}
