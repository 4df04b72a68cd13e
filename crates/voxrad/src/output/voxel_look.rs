//! The voxel look: images ray-cast through the voxel grid, each pixel the first voxel
//! side its ray meets.
//!
//! Radiosity is view-independent (diffuse), so an image needs no shading: a pixel is the
//! radiance `B / pi` of the voxel side the ray sees. Rays walk the voxel grid cell by cell
//! (Amanatides & Woo 1987), so what is drawn is exactly the voxel surface that was solved.

use glam::DVec3;
use rayon::prelude::*;

use crate::output::camera::CameraBasis;
use crate::output::image::{Image, ImageSize};
use crate::scene::Camera;
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

/// Render `solution` of `scene` as seen from `camera`.
///
/// Each pixel is the radiance (`B / pi`) of the first voxel side hit by the ray through the
/// pixel centre: the front side when it faces the ray, else the back side of a two-sided
/// voxel, else black (the ray sees the unlit back of a one-sided surface). Rays that miss
/// are black. A degenerate camera (`look_at == position`, `up` parallel to the view) gives
/// a black image rather than a panic; scene validation is expected to reject those.
pub fn render(
    scene: &VoxelScene,
    solution: &Solution,
    camera: &Camera,
    options: &ImageSize,
) -> Image {
    let (image, _) = trace(scene, camera, options, |side| {
        // A solution that does not match the scene draws black instead of panicking.
        solution
            .radiosity
            .get(side)
            .map(|b| b.map(|c| c * std::f32::consts::FRAC_1_PI))
    });
    image
}

/// The irradiance `H` (W/m², RGB) of the voxel side each pixel sees, as [`render`] finds
/// it, and which pixels see a lit side at all (`false`: a miss, or the unlit back of a
/// one-sided surface; those pixels are 0). For the false-colour view and its EXR.
pub fn render_irradiance(
    scene: &VoxelScene,
    solution: &Solution,
    camera: &Camera,
    options: &ImageSize,
) -> (Image, Vec<bool>) {
    trace(scene, camera, options, |side| {
        solution.irradiance.get(side).copied()
    })
}

/// One primary ray per pixel; `value` gets the index `2 * voxel + side` of the side seen
/// and gives the pixel's value, `None` (and a black pixel) where it has none.
fn trace(
    scene: &VoxelScene,
    camera: &Camera,
    options: &ImageSize,
    value: impl Fn(usize) -> Option<[f32; 3]> + Sync,
) -> (Image, Vec<bool>) {
    let (width, height) = options.size(camera);
    let n = width as usize * height as usize;
    let mut pixels = vec![[0.0f32; 3]; n];
    let mut hit = vec![false; n];
    if let Some(basis) = CameraBasis::new(camera, width, height) {
        pixels
            .par_chunks_mut(width as usize)
            .zip(hit.par_chunks_mut(width as usize))
            .enumerate()
            .for_each(|(y, (row, hits))| {
                for (x, (pixel, h)) in row.iter_mut().zip(hits).enumerate() {
                    let dir = basis.ray(x as u32, y as u32);
                    if let Some(v) = seen_side(scene, camera.position, dir).and_then(&value) {
                        *pixel = v;
                        *h = true;
                    }
                }
            });
    }
    let image = Image {
        width,
        height,
        pixels,
        alpha: None,
    };
    (image, hit)
}

/// The side (`2 * voxel + side`) seen along the ray `origin + t dir`, `t >= 0`.
pub(crate) fn seen_side(scene: &VoxelScene, origin: DVec3, dir: DVec3) -> Option<usize> {
    let i = first_hit(scene, origin, dir)?;
    let (shown, side) = scene.shown_side(i, -dir.as_vec3())?;
    Some(2 * shown + side)
}

/// Radiance (`B / pi`) seen along the ray `origin + t dir`, `t >= 0`: the voxel look of a
/// single ray, for renderers that shade their own samples; `None` when the ray leaves the
/// grid without meeting a voxel (it escapes the scene).
pub(crate) fn shade(
    scene: &VoxelScene,
    solution: &Solution,
    origin: DVec3,
    dir: DVec3,
) -> Option<[f32; 3]> {
    let i = first_hit(scene, origin, dir)?;
    // A solution that does not match the scene draws black instead of panicking.
    Some(
        scene
            .shown_side(i, -dir.as_vec3())
            .and_then(|(shown, side)| solution.radiosity.get(2 * shown + side))
            .map_or([0.0; 3], |b| b.map(|c| c * std::f32::consts::FRAC_1_PI)),
    )
}

/// Index of the first occupied voxel along the ray `origin + t dir`, `t >= 0`: a 3D DDA
/// started where the ray enters the grid bounds.
///
/// Occupancy is [`VoxelScene::find`]: a per-column index with a binary search in `z`, which
/// stays small on grids (up to ~1000^3) where a dense bitset would not.
fn first_hit(scene: &VoxelScene, origin: DVec3, dir: DVec3) -> Option<usize> {
    let grid = &scene.grid();
    let dims = grid.dims;
    if dims.contains(&0) || !grid.voxel_size.is_finite() || grid.voxel_size <= 0.0 {
        return None;
    }
    // Work in grid units: voxel (i, j, k) is the unit cube [i, i+1) x [j, j+1) x [k, k+1).
    let o = grid.to_grid(origin).to_array();
    let d = (dir / grid.voxel_size).to_array();
    let size = dims.map(f64::from);

    // Slab test against [0, dims].
    let (mut t_enter, mut t_exit) = (0.0f64, f64::INFINITY);
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < 0.0 || o[a] >= size[a] {
                return None;
            }
        } else {
            let (t0, t1) = ((0.0 - o[a]) / d[a], (size[a] - o[a]) / d[a]);
            t_enter = t_enter.max(t0.min(t1));
            t_exit = t_exit.min(t0.max(t1));
        }
    }
    if t_enter.is_nan() || t_enter > t_exit {
        return None;
    }

    let mut cell = [0i64; 3];
    let mut step = [0i64; 3];
    let mut t_max = [f64::INFINITY; 3];
    let mut t_delta = [f64::INFINITY; 3];
    for a in 0..3 {
        let entry = o[a] + d[a] * t_enter;
        cell[a] = (entry.floor() as i64).clamp(0, i64::from(dims[a]) - 1);
        if d[a] > 0.0 {
            step[a] = 1;
            t_max[a] = (cell[a] as f64 + 1.0 - o[a]) / d[a];
            t_delta[a] = 1.0 / d[a];
        } else if d[a] < 0.0 {
            step[a] = -1;
            t_max[a] = (cell[a] as f64 - o[a]) / d[a];
            t_delta[a] = -1.0 / d[a];
        }
    }

    loop {
        if let Some(i) = scene.find(cell) {
            return Some(i);
        }
        // Step along the axis whose next cell boundary is nearest.
        let a = if t_max[0] < t_max[1] {
            if t_max[0] < t_max[2] { 0 } else { 2 }
        } else if t_max[1] < t_max[2] {
            1
        } else {
            2
        };
        if t_max[a] > t_exit {
            return None;
        }
        cell[a] += step[a];
        if cell[a] < 0 || cell[a] >= i64::from(dims[a]) {
            return None;
        }
        t_max[a] += t_delta[a];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::grid::Grid;
    use crate::scene::Material;
    use crate::voxels::model::{SideMaterials, Voxel};
    use glam::Vec3;

    fn voxel(pos: [u32; 3], normal: Vec3, two_sided: bool) -> Voxel {
        Voxel {
            pos,
            normal,
            plane: 0,
            material: SideMaterials::new(0, two_sided.then_some(0)),
            area: [1.0, if two_sided { 1.0 } else { 0.0 }],
        }
    }

    fn scene(voxels: Vec<Voxel>, dims: [u32; 3]) -> VoxelScene {
        let grid = Grid {
            origin: DVec3::ZERO,
            voxel_size: 1.0,
            dims,
        };
        let materials = vec![Material {
            name: "m".into(),
            reflectance: [0.5; 3],
            emission: [0.0; 3],
        }];
        VoxelScene::new(grid, voxels, materials)
    }

    fn camera(position: DVec3, look_at: DVec3, width: u32, height: u32) -> Camera {
        Camera {
            position,
            look_at,
            up: DVec3::Y,
            fov_deg: 40.0,
            width,
            height,
        }
    }

    /// A solution where side `s` of voxel `i` has radiosity `pi * (i + 1, s, 0)`.
    fn solution(n: usize) -> Solution {
        let pi = std::f32::consts::PI;
        Solution {
            radiosity: (0..2 * n)
                .map(|k| [pi * (k / 2 + 1) as f32, pi * (k % 2) as f32, 0.0])
                .collect(),
            irradiance: vec![[0.0; 3]; 2 * n],
            ..Solution::default()
        }
    }

    fn approx(a: [f32; 3], b: [f32; 3]) -> bool {
        a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5)
    }

    #[test]
    fn wall_facing_camera_is_front_radiance() {
        // A 4x4 wall at z = 0 facing +z, camera on +z looking down -z.
        let voxels = (0..4)
            .flat_map(|x| (0..4).map(move |y| voxel([x, y, 0], Vec3::Z, false)))
            .collect::<Vec<_>>();
        let n = voxels.len();
        let s = scene(voxels, [4, 4, 4]);
        let cam = camera(DVec3::new(2.0, 2.0, 20.0), DVec3::new(2.0, 2.0, 0.0), 8, 6);
        let img = render(&s, &solution(n), &cam, &ImageSize::default());
        assert_eq!((img.width, img.height, img.pixels.len()), (8, 6, 48));
        // The centre pixels see voxels near (2, 2); all hits are front sides (green = 0).
        let centre = img.pixels[3 * 8 + 4];
        assert!(centre[0] > 0.5 && centre[1] == 0.0, "{centre:?}");
        // Top-left pixel at 40 deg fov from 20 units away misses the 4-unit wall.
        assert_eq!(img.pixels[0], [0.0; 3]);
    }

    #[test]
    fn exact_voxel_through_centre() {
        // One voxel in a big grid; the central ray hits it exactly.
        let s = scene(vec![voxel([5, 6, 7], Vec3::X, true)], [10, 10, 10]);
        let target = s.grid().center([5, 6, 7]);
        let sol = solution(1);
        // From +x: front side.
        let cam = camera(target + DVec3::new(30.0, 0.0, 0.0), target, 1, 1);
        let img = render(&s, &sol, &cam, &ImageSize::default());
        assert!(
            approx(img.pixels[0], [1.0, 0.0, 0.0]),
            "{:?}",
            img.pixels[0]
        );
        // From -x: back side of the two-sided voxel.
        let cam = camera(target - DVec3::new(30.0, 0.0, 0.0), target, 1, 1);
        let img = render(&s, &sol, &cam, &ImageSize::default());
        assert!(
            approx(img.pixels[0], [1.0, 1.0, 0.0]),
            "{:?}",
            img.pixels[0]
        );
        // Camera inside the grid, next to the voxel, negative direction components.
        let cam = camera(target + DVec3::new(3.0, 0.2, -0.1), target, 1, 1);
        let img = render(&s, &sol, &cam, &ImageSize::default());
        assert!(
            approx(img.pixels[0], [1.0, 0.0, 0.0]),
            "{:?}",
            img.pixels[0]
        );
    }

    #[test]
    fn back_of_one_sided_is_black_and_occludes() {
        // Two voxels on the same line of sight: the nearer one, seen from behind, hides the other.
        let voxels = vec![
            voxel([2, 2, 2], Vec3::X, false),
            voxel([2, 2, 5], Vec3::Z, false),
        ];
        let s = scene(voxels, [6, 6, 6]);
        let far = s.grid().center([2, 2, 5]);
        let near = s.grid().center([2, 2, 2]);
        let cam = camera(near - DVec3::Z * 10.0, far, 1, 1);
        let img = render(&s, &solution(2), &cam, &ImageSize::default());
        // Voxel 0's front faces +x; the ray goes +z: normal . -dir = 0 counts as facing.
        assert!(
            approx(img.pixels[0], [1.0, 0.0, 0.0]),
            "{:?}",
            img.pixels[0]
        );
        let voxels = vec![
            voxel([2, 2, 2], -Vec3::Z, false),
            voxel([2, 2, 5], -Vec3::Z, false),
        ];
        let s = scene(voxels, [6, 6, 6]);
        let img = render(
            &s,
            &solution(2),
            &camera(near - DVec3::Z * 10.0, far, 1, 1),
            &ImageSize::default(),
        );
        assert!(approx(img.pixels[0], [1.0, 0.0, 0.0]));
        // From +z, both voxels show their unlit backs: the near one (index 1) is black.
        let img = render(
            &s,
            &solution(2),
            &camera(far + DVec3::Z * 10.0, near, 1, 1),
            &ImageSize::default(),
        );
        assert_eq!(img.pixels[0], [0.0; 3]);
    }

    #[test]
    fn misses_and_degenerate_cameras_are_black() {
        let s = scene(vec![voxel([0, 0, 0], Vec3::Z, false)], [1, 1, 1]);
        let sol = solution(1);
        // Looking away from the grid.
        let cam = camera(DVec3::new(0.5, 0.5, 5.0), DVec3::new(0.5, 0.5, 10.0), 4, 4);
        assert!(
            render(&s, &sol, &cam, &ImageSize::default())
                .pixels
                .iter()
                .all(|p| *p == [0.0; 3])
        );
        // look_at == position, and up parallel to the view direction.
        let cam = camera(DVec3::ONE, DVec3::ONE, 4, 4);
        assert_eq!(
            render(&s, &sol, &cam, &ImageSize::default()).pixels.len(),
            16
        );
        let cam = camera(DVec3::new(0.5, 5.0, 0.5), DVec3::new(0.5, 0.0, 0.5), 4, 4);
        assert_eq!(
            render(&s, &sol, &cam, &ImageSize::default()).pixels.len(),
            16
        );
        // A solution that is too short does not panic.
        let cam = camera(DVec3::new(0.5, 0.5, 5.0), DVec3::new(0.5, 0.5, 0.0), 2, 2);
        let img = render(&s, &Solution::default(), &cam, &ImageSize::default());
        assert!(img.pixels.iter().all(|p| *p == [0.0; 3]));
        // Empty grid.
        let empty = scene(vec![], [0, 0, 0]);
        assert_eq!(
            render(&empty, &sol, &cam, &ImageSize::default())
                .pixels
                .len(),
            4
        );
    }

    #[test]
    fn dda_visits_diagonal_voxel() {
        // A ray along the main diagonal from outside the grid hits a voxel on the diagonal.
        let s = scene(
            vec![voxel([7, 7, 7], Vec3::ONE.normalize(), false)],
            [8, 8, 8],
        );
        let cam = camera(DVec3::splat(-3.0), DVec3::splat(7.5), 1, 1);
        let mut c = cam.clone();
        c.up = DVec3::Z;
        let img = render(&s, &solution(1), &c, &ImageSize::default());
        assert_eq!(img.pixels[0], [0.0; 3], "seen from behind: black");
        c.position = DVec3::splat(30.0);
        c.look_at = DVec3::splat(0.0);
        let img = render(&s, &solution(1), &c, &ImageSize::default());
        assert!(approx(img.pixels[0], [1.0, 0.0, 0.0]));
    }
}
