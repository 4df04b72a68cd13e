//! Free rims seen along a line: the part of the line that crosses the surface's plane on
//! the surface, and the part that passes beyond its rim.

use glam::Vec3;

use crate::geom::directions::dominant_axis_f32;
use crate::voxels::FreeRim;

/// The part of the line of direction `d` through a partly covered voxel (coverage
/// `coverage`) that crosses its surface's plane on the surface's side of the rim `rim`.
///
/// As for a convex edge ([`Silhouette`](crate::transport::silhouette::Silhouette)), the
/// line stands for the real lines crossing the voxel's square in its slice; projected
/// along `d`, the rim splits their cross-section, and a real line crosses the plane on
/// the surface exactly when its projection lies on the surface's side of the projected
/// rim. The share rises linearly across the cross-section, so a line along the normal's
/// dominant axis covers the voxel's coverage; a grazing line over the voxel's centre
/// crosses the plane far from it and covers all of it or none. Along the rim, or with the
/// plane seen edge-on, the coverage stands.
#[inline]
pub(crate) fn rim_cover(rim: &FreeRim, coverage: f32, d: Vec3) -> f32 {
    let across = rim.axis.cross(d);
    let len = across.length();
    if len < 1e-6 {
        return coverage;
    }
    let across = across / len;
    let dominant = dominant_axis_f32(d);
    let width = (0..3)
        .filter(|&k| k != dominant)
        .map(|k| across[k].abs())
        .sum::<f32>();
    let lies = rim.into.dot(across);
    if width < 1e-6 || lies.abs() < 1e-6 {
        return coverage;
    }
    (0.5 + lies.signum() * rim.offset.dot(across) / width).clamp(0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plate `x < 0.3` in the plane `y = 0.2` through a voxel `[0, 1]^3` (centre at
    /// 0.5): coverage 0.3, the rim along z.
    fn plate_rim() -> FreeRim {
        FreeRim {
            axis: Vec3::Z,
            into: -Vec3::X,
            offset: Vec3::new(0.5 - 0.3, 0.5 - 0.2, 0.0),
        }
    }

    #[test]
    fn a_line_covers_what_crosses_the_plane_on_the_surface() {
        let rim = plate_rim();
        let close = |a: f32, b: f32| (a - b).abs() < 1e-5;
        // Straight down: the coverage.
        assert!(close(rim_cover(&rim, 0.3, -Vec3::Y), 0.3));
        // Down at 45 degrees towards +x: the real lines through the voxel's slice square
        // (y = 0.5, x in [0, 1]) cross y = 0.2 at x + 0.3, on the plate for x < 0: none.
        let d = Vec3::new(1.0, -1.0, 0.0).normalize();
        assert!(
            close(rim_cover(&rim, 0.3, d), 0.0),
            "{}",
            rim_cover(&rim, 0.3, d)
        );
        // Towards -x they cross at x - 0.3, on the plate for x < 0.6.
        let d = Vec3::new(-1.0, -1.0, 0.0).normalize();
        assert!(
            close(rim_cover(&rim, 0.3, d), 0.6),
            "{}",
            rim_cover(&rim, 0.3, d)
        );
        // Either way along the line, the same.
        assert!(close(rim_cover(&rim, 0.3, -d), 0.6));
        // Along the rim and edge-on, the coverage.
        assert!(close(rim_cover(&rim, 0.3, Vec3::Z), 0.3));
        assert!(close(rim_cover(&rim, 0.3, Vec3::X), 0.3));
    }
}
