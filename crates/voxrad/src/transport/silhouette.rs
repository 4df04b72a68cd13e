//! Convex edges seen along a line: the part of the line each face covers, and the part
//! that passes the body's outline.

use glam::Vec3;

use crate::transport::shown::Shown;

/// A convex edge of a body as a voxel on it sees it: the edge's direction, the direction
/// in which each face leaves it, the faces' planes, and the voxel centre's offset from
/// the edge line (voxels, square to it).
///
/// The conservative voxels of a convex edge stand up to a voxel proud of the body, and
/// each showed one face. Covering every line through them, they made a box look about a
/// voxel larger each way: the Cornell box's ceiling saw the blocks' bright tops 3 % too
/// large, and a floor under a glowing box got 10 % too much of its light at resolution
/// 64 (6 % at 128). Seen along a
/// line, the edge splits the line's cross-section: each face covers the part on its side
/// of the projected edge, and where a face is turned away (the edge is the body's
/// outline), that part of the line passes the body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Silhouette {
    /// The two faces' planes: a line passes from the edge voxel into their voxels as
    /// into its own run (see [`Prepared::linked`]).
    pub planes: [u32; 2],
    normals: [Vec3; 2],
    axis: Vec3,
    leaves: [Vec3; 2],
    pub(crate) offset: Vec3,
    /// The voxels of the two faces whose radiosity the edge shows.
    pub(crate) proxies: [u32; 2],
}

impl Silhouette {
    /// What a receiver sees of a voxel `offset` from the edge line, of which face `k`
    /// shows side `src[k]`: each face it stands in front of (`facing(normal, height)` not
    /// negative) covers the line's part on its side of the projected edge; where it
    /// stands in front of one face only, the edge is the body's outline and the rest of
    /// the line passes.
    #[inline]
    pub(crate) fn shown(
        &self,
        offset: Vec3,
        src: [usize; 2],
        light: Vec3,
        facing: impl Fn(Vec3, f32) -> f32,
    ) -> Option<Shown> {
        let f = [0, 1].map(|k| facing(self.normals[k], self.normals[k].dot(offset)));
        let nearest = usize::from(f[1] > f[0]);
        let Some((lies, share)) = self.split_at(offset, light) else {
            // Along the edge: the face the receiver stands most in front of.
            return (f[nearest] >= 0.0).then(|| Shown::passing(src[nearest], 1.0));
        };
        // Seen as the body's outline (both faces on one side of the projected edge, or
        // one edge-on), the body covers that side's part.
        let outline_cover = share[0].max(share[1]);
        match [f[0] >= 0.0, f[1] >= 0.0] {
            // Both faces towards the receiver, on either side of the edge: each covers
            // the line's part on its side.
            [true, true] if lies[0] * lies[1] < 0.0 => Some(Shown {
                blend: Some((src[1], share[1])),
                ..Shown::passing(src[0], 1.0)
            }),
            // Both towards it but one seen edge-on: the other covers its side.
            [true, true] if lies[0] * lies[1] == 0.0 => {
                let k = usize::from(share[1] > share[0]);
                Some(Shown::passing(src[k], share[k]))
            }
            [true, true] => Some(Shown::passing(src[nearest], outline_cover)),
            [true, false] => Some(Shown::passing(src[0], outline_cover)),
            [false, true] => Some(Shown::passing(src[1], outline_cover)),
            [false, false] => None,
        }
    }

    /// The outline of an edge voxel's two surfaces, when the voxeliser found them convex
    /// and each has a voxel to show.
    pub(crate) fn new(surfaces: &[crate::voxels::model::EdgeSurface]) -> Option<Silhouette> {
        let [a, b] = surfaces else {
            return None;
        };
        if a.leaves_along == Vec3::ZERO || b.leaves_along == Vec3::ZERO {
            return None;
        }
        let proxies = [a.proxy?, b.proxy?];
        // The centre's offset from the edge: the vector across it whose components along
        // the two normals are the centre's heights over the two planes.
        let k = a.normal.dot(b.normal);
        let det = 1.0 - k * k;
        let alpha = (a.height - k * b.height) / det;
        let beta = (b.height - k * a.height) / det;
        Some(Silhouette {
            planes: [a.plane, b.plane],
            normals: [a.normal, b.normal],
            axis: a.normal.cross(b.normal).normalize(),
            leaves: [a.leaves_along, b.leaves_along],
            offset: alpha * a.normal + beta * b.normal,
            proxies,
        })
    }

    /// How the edge splits the line of direction `d` through the voxel: per face, the
    /// side of the projected edge it lies on (+1 or -1; 0 seen edge-on) and the part of
    /// the line's cross-section on that side (0 edge-on). `None` along the edge.
    ///
    /// The discrete line through the voxel stands for the real lines that cross the
    /// voxel's square in its slice (square to `d`'s dominant axis): their cross-section is
    /// that square's shadow, centred on the centre's projection. A side's part is taken
    /// to rise linearly across the shadow's width along the projected edge's normal:
    /// exact when the edge's normal in the view runs along one side of the square, as
    /// for a box's edges seen square to one axis; otherwise the shadow is a trapezoid and
    /// the linear share is off by up to 1/8 of the line, as much too high as too low. A
    /// line straight down past a box's top edge at `x = a` of a voxel `[0, 1]` wide falls
    /// on the top `a`, the part of the voxel over the box.
    #[cfg(test)]
    fn split(&self, d: Vec3) -> Option<([f32; 2], [f32; 2])> {
        self.split_at(self.offset, d)
    }

    /// [`split`](Self::split) for the line through a voxel whose centre lies `offset`
    /// from the edge line (square to it).
    #[inline]
    pub fn split_at(&self, offset: Vec3, d: Vec3) -> Option<([f32; 2], [f32; 2])> {
        let across = self.axis.cross(d);
        let len = across.length();
        if len < 1e-6 {
            return None;
        }
        let across = across / len;
        let dominant = crate::geom::directions::dominant_axis_f32(d);
        let width = (0..3)
            .filter(|&k| k != dominant)
            .map(|k| across[k].abs())
            .sum::<f32>();
        if width < 1e-6 {
            return None;
        }
        let side = offset.dot(across) / width;
        let lies = self.leaves.map(|u| {
            let c = u.dot(across);
            if c.abs() < 1e-6 { 0.0 } else { c.signum() }
        });
        let share = lies.map(|l| {
            if l == 0.0 {
                0.0
            } else {
                (0.5 + l * side).clamp(0.0, 1.0)
            }
        });
        Some((lies, share))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::voxels::model::EdgeSurface;

    /// The top edge of a box in a voxel `[0, 1]^2` (z along the edge): the body is
    /// `x < 0.3, y < 0.8`; the voxel centre is at (0.5, 0.5).
    fn box_top_edge() -> Silhouette {
        let face = |normal: Vec3, height: f32, leaves_along: Vec3, plane: u32| EdgeSurface {
            normal,
            height,
            area: 1.0,
            proxy: Some(0),
            leaves_along,
            plane,
        };
        Silhouette::new(&[
            face(Vec3::Y, 0.5 - 0.8, -Vec3::X, 1),
            face(Vec3::X, 0.5 - 0.3, -Vec3::Y, 2),
        ])
        .expect("convex")
    }

    #[test]
    fn a_convex_edge_splits_each_line_as_the_real_lines_through_the_voxel() {
        let edge = box_top_edge();
        let close =
            |a: [f32; 2], b: [f32; 2]| (a[0] - b[0]).abs() < 1e-5 && (a[1] - b[1]).abs() < 1e-5;
        // Straight down: the part of the voxel over the box, 0.3; the side is seen edge-on.
        let (lies, share) = edge.split(-Vec3::Y).unwrap();
        assert_eq!(lies, [1.0, 0.0]);
        assert!(close(share, [0.3, 0.0]), "{share:?}");
        // Down and away from the side: the outline. The real lines crossing the voxel's
        // slice (x = 0.5, y in [0, 1]) have x + y in [0.5, 1.5]; the body has x + y <= 1.1.
        let (lies, share) = edge.split(Vec3::new(1.0, -1.0, 0.0).normalize()).unwrap();
        assert_eq!(lies, [1.0, 1.0]);
        assert!(close(share, [0.6, 0.6]), "{share:?}");
        // Down and towards the side: both faces seen, on either side of the edge. Those
        // lines have x - y in [-0.5, 0.5], all on the side's part (x - y > -0.5).
        let (lies, share) = edge.split(Vec3::new(-1.0, -1.0, 0.0).normalize()).unwrap();
        assert_eq!(lies[0] * lies[1], -1.0);
        assert!(close(share, [0.0, 1.0]), "{share:?}");
        // Level: the top is seen edge-on and covers nothing; the side covers y < 0.8.
        let (lies, share) = edge.split(Vec3::X).unwrap();
        assert_eq!(lies, [0.0, 1.0]);
        assert!(close(share, [0.0, 0.8]), "{share:?}");
        // Along the edge: no split.
        assert!(edge.split(Vec3::Z).is_none());
        // Either way along a line splits it the same.
        let d = Vec3::new(0.3, -1.0, 0.2).normalize();
        assert!(close(edge.split(d).unwrap().1, edge.split(-d).unwrap().1));
    }
}
