//! Images of a solution in either look ([`Look`]): several samples per pixel
//! ([`subpixel_offsets`]) averaged (a box filter), which smooths the staircase along
//! silhouettes, and pixels across high-contrast edges resampled more finely.

use rayon::prelude::*;

use crate::output::background::Background;
use crate::output::camera::CameraBasis;
use crate::output::image::{Image, ImageSize};
use crate::output::triangle_look::{PIXEL_RAYS, TriangleLook};
use crate::output::voxel_look::shade;
use crate::scene::{Camera, Scene, Sky};
use crate::transport::solution::Solution;
use crate::voxels::model::VoxelScene;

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

/// Samples per pixel when none are asked for (`--samples`).
pub const DEFAULT_PIXEL_SAMPLES: u32 = 4;

/// Everything that shapes an image besides the scene, solution and camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImageOptions {
    /// The image size (the camera's unless overridden).
    pub size: ImageSize,
    /// How the image is drawn.
    pub look: Look,
    /// Samples per pixel, at least 1 (0 is taken as 1).
    pub samples: u32,
    /// What rays that leave the scene show: by default the scene's sky.
    pub background: Background,
}

/// A pixel whose samples' luminances spread over more than this fraction of their mean is
/// resampled with [`REFINE`] times as many samples (at most [`REFINED_SAMPLES`]).
const REFINE_CONTRAST: f32 = 0.25;
const REFINE: u32 = 16;
const REFINED_SAMPLES: u32 = 256;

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
/// ```
/// use voxrad::{ImageOptions, ImageSize, Look, NoProgress, Scene, SolveOptions};
///
/// let scene = Scene::builtin("cornell").unwrap();
/// let voxels = voxrad::voxelize(&scene, 24)?;
/// let solution = voxrad::solve(&voxels, &SolveOptions::new(200, 2), &NoProgress)?;
/// let options = ImageOptions {
///     size: ImageSize { width: Some(32), height: None },
///     look: Look::Smooth,
///     samples: 1,
///     background: Default::default(),
/// };
/// let image = voxrad::render_image(&scene, &voxels, &solution, &scene.camera, &options);
/// assert_eq!((image.width, image.height), (32, 32));
/// // The lamp is in view: the brightest pixel is far above the mean.
/// let luminance = |p: &[f32; 3]| p[0] + p[1] + p[2];
/// let brightest = image.pixels.iter().map(luminance).fold(0.0, f32::max);
/// let mean = image.pixels.iter().map(luminance).sum::<f32>() / image.pixels.len() as f32;
/// assert!(brightest > 5.0 * mean);
/// # Ok::<(), voxrad::Error>(())
/// ```
///
/// With [`Look::Voxels`], one sample and a scene without a sky this is exactly
/// [`crate::output::voxel_look::render`]. With [`Look::Smooth`] each sample is traced
/// against `scene.triangles`: a front side shows the radiosity of its surface at the hit
/// point, from the voxels of its surface around it, the back of a two-sided
/// triangle that of its back side, and the back of a one-sided triangle is black. A ray
/// that meets nothing shows `options.background`: the sky's radiance along it unless
/// another is asked for. Pixels are the mean of their samples; with a transparent
/// background the image has an alpha channel, each pixel's share of samples that met a
/// surface, and its colours are premultiplied by it.
pub fn render_image(
    scene: &Scene,
    voxels: &VoxelScene,
    solution: &Solution,
    camera: &Camera,
    options: &ImageOptions,
) -> Image {
    let (width, height) = options.size.size(camera);
    let n = width as usize * height as usize;
    let transparent = options.background == Background::Transparent;
    let mut image = Image {
        width,
        height,
        pixels: vec![[0.0f32; 3]; n],
        alpha: transparent.then(|| vec![0.0; n]),
    };
    // A solution that does not match the scene draws black instead of panicking (the
    // voxel look checks each lookup itself).
    let mismatched = solution.radiosity.len() < 2 * voxels.voxels().len();
    let basis = CameraBasis::new(camera, width, height);
    let Some(basis) = basis.filter(|_| !(mismatched && options.look == Look::Smooth)) else {
        return image;
    };
    let look = match options.look {
        Look::Smooth => Some(TriangleLook::new(scene, voxels, solution)),
        Look::Voxels => None,
    };
    let sampler = Sampler {
        basis,
        origin: camera.position,
        width: width as usize,
        look,
        voxels,
        solution,
        background: options.background,
        sky: scene.sky,
    };
    let offsets = subpixel_offsets(options.samples);
    let mut coverage = vec![0.0f32; n];
    let contrasted = sampler.sample_all(&mut image.pixels, &mut coverage, &offsets);
    // Pixels across a high-contrast edge (a lamp's rim is a hundred times brighter than
    // the ceiling around it) are resampled more finely.
    let refined = options.samples.saturating_mul(REFINE).min(REFINED_SAMPLES);
    if options.samples >= 2 && refined > options.samples {
        sampler.refine(
            &mut image.pixels,
            &mut coverage,
            &contrasted,
            &subpixel_offsets(refined),
        );
    }
    if let Some(alpha) = &mut image.alpha {
        *alpha = coverage;
    }
    image
}

/// Samples the pixels of one image.
struct Sampler<'a> {
    basis: CameraBasis,
    origin: glam::DVec3,
    width: usize,
    /// The smooth look's tracer; the voxel look when `None`.
    look: Option<TriangleLook<'a>>,
    voxels: &'a VoxelScene,
    solution: &'a Solution,
    background: Background,
    sky: Option<Sky>,
}

/// A pixel's value: its mean radiance, whether its samples disagree, and the share of
/// them that met a surface.
type PixelValue = ([f32; 3], bool, f32);

impl Sampler<'_> {
    /// Pixel `(x, y)` as the mean of the samples at `offsets`, whether its samples'
    /// luminances spread over more than [`REFINE_CONTRAST`] of their mean, and the share
    /// of its samples that met a surface.
    fn pixel(&self, x: usize, y: usize, offsets: &[(f64, f64)]) -> PixelValue {
        let mut sum = [0.0f32; 3];
        let mut hits = 0u32;
        let (mut lo, mut hi) = (f32::INFINITY, 0.0f32);
        let rays = PIXEL_RAYS
            .saturating_mul(self.solution.shadow_rays)
            .div_ceil(offsets.len() as u32)
            .max(1);
        for (k, &(dx, dy)) in offsets.iter().enumerate() {
            let dir = self.basis.ray_through(x as f64 + dx, y as f64 + dy);
            // Each sample of each pixel its own jitter, whatever the sample count.
            let key = (y * self.width + x)
                * (REFINED_SAMPLES.max(crate::base::limits::MAX_PIXEL_SAMPLES) as usize + 1)
                + k;
            let seen = match &self.look {
                Some(look) => look.shade(self.origin, dir, key, rays),
                None => shade(self.voxels, self.solution, self.origin, dir),
            };
            hits += u32::from(seen.is_some());
            // An escaped ray shows the background; a transparent one adds nothing.
            let value = match seen {
                Some(value) => value,
                None => self
                    .background
                    .radiance(self.sky.as_ref(), dir)
                    .unwrap_or([0.0; 3]),
            };
            for c in 0..3 {
                sum[c] += value[c];
            }
            let l = value[0] + value[1] + value[2];
            (lo, hi) = (lo.min(l), hi.max(l));
        }
        let mean = sum.map(|c| c / offsets.len() as f32);
        (
            mean,
            hi - lo > REFINE_CONTRAST * (mean[0] + mean[1] + mean[2]),
            hits as f32 / offsets.len() as f32,
        )
    }

    /// Every pixel at `offsets`, and its `coverage`; returns which pixels' samples
    /// disagree.
    fn sample_all(
        &self,
        pixels: &mut [[f32; 3]],
        coverage: &mut [f32],
        offsets: &[(f64, f64)],
    ) -> Vec<bool> {
        let w = self.width;
        let mut contrasted = vec![false; pixels.len()];
        pixels
            .par_chunks_mut(w)
            .zip(contrasted.par_chunks_mut(w))
            .zip(coverage.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, ((row, flags), covered))| {
                for x in 0..row.len() {
                    (row[x], flags[x], covered[x]) = self.pixel(x, y, offsets);
                }
            });
        contrasted
    }

    /// Resample at `fine` offsets the pixels whose own samples disagree (`contrasted`) or
    /// that differ from a neighbour by as much: a thin bright edge can fall between all of
    /// one pixel's samples.
    fn refine(
        &self,
        pixels: &mut [[f32; 3]],
        coverage: &mut [f32],
        contrasted: &[bool],
        fine: &[(f64, f64)],
    ) {
        let w = self.width;
        let h = pixels.len() / w.max(1);
        let lum = |p: [f32; 3]| p[0] + p[1] + p[2];
        let refine: Vec<bool> = (0..pixels.len())
            .into_par_iter()
            .map(|i| {
                let (x, y) = (i % w, i / w);
                contrasted[i]
                    || [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)]
                        .iter()
                        .any(|&(dx, dy)| {
                            let (nx, ny) = (x as i64 + dx, y as i64 + dy);
                            if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                                return false;
                            }
                            let (a, b) =
                                (lum(pixels[i]), lum(pixels[ny as usize * w + nx as usize]));
                            (a - b).abs() > REFINE_CONTRAST * a.max(b)
                        })
            })
            .collect();
        pixels
            .par_chunks_mut(w)
            .zip(coverage.par_chunks_mut(w))
            .enumerate()
            .for_each(|(y, (row, covered))| {
                for (x, (pixel, c)) in row.iter_mut().zip(covered).enumerate() {
                    if refine[y * w + x] {
                        (*pixel, _, *c) = self.pixel(x, y, fine);
                    }
                }
            });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::voxels::voxelize::voxelize;
    use glam::DVec3;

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
            radiosity: (0..2 * voxels.voxels().len())
                .map(|k| {
                    if k % 2 == 0 {
                        [pi, 0.0, 0.0]
                    } else {
                        [0.0, pi, 0.0]
                    }
                })
                .collect(),
            irradiance: vec![[0.0; 3]; 2 * voxels.voxels().len()],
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
            size: ImageSize::default(),
            look: Look::Smooth,
            samples: 4,
            background: Background::Sky,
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
            radiosity: (0..2 * voxels.voxels().len())
                .map(|k| {
                    let m = voxels.voxels()[k / 2].material.side(k % 2);
                    if m == Some(lamp) {
                        [10.0 * pi; 3]
                    } else {
                        [0.1 * pi; 3]
                    }
                })
                .collect(),
            irradiance: vec![[0.0; 3]; 2 * voxels.voxels().len()],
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
                size: ImageSize::default(),
                look: Look::Smooth,
                samples: 1,
                background: Background::Sky,
            };
            let pixel = render_image(&scene, &voxels, &solution, &camera, &options).pixels[0];
            assert!(approx(pixel, [expect; 3]), "x = {x}: {pixel:?}");
        }
    }

    /// Form factor from a point to a parallel rectangle `[x0, x1] x [y0, y1]` at height `c`
    /// above it (corner decomposition of the standard corner formula).
    fn point_to_rectangle(
        p: (f64, f64),
        (x0, x1): (f64, f64),
        (y0, y1): (f64, f64),
        c: f64,
    ) -> f64 {
        let corner = |a: f64, b: f64| {
            let sign = a.signum() * b.signum();
            let (a, b) = (a.abs(), b.abs());
            let (ra, rb) = ((a * a + c * c).sqrt(), (b * b + c * c).sqrt());
            sign * (a / ra * (b / ra).atan() + b / rb * (a / rb).atan())
                / (2.0 * std::f64::consts::PI)
        };
        let (dx0, dx1, dy0, dy1) = (x0 - p.0, x1 - p.0, y0 - p.1, y1 - p.1);
        corner(dx1, dy1) - corner(dx0, dy1) - corner(dx1, dy0) + corner(dx0, dy0)
    }

    #[test]
    fn direct_light_is_exact_where_the_camera_ray_lands() {
        // A floor under a small lamp, a wall casting a hard shadow on it; nothing else
        // reflects, so the floor's radiance is rho E F / pi where the lamp is in view.
        let mut scene = Scene::new("shadow");
        let floor = scene.add_material("floor", [0.5; 3], [0.0; 3]);
        let black = scene.add_material("black", [0.0; 3], [0.0; 3]);
        let lamp = scene.add_material("lamp", [0.0; 3], [40.0; 3]);
        let quad = |z: f64, (x0, x1): (f64, f64), up: bool| {
            let (a, b) = (DVec3::new(x0, x0, z), DVec3::new(x1, x1, z));
            let (p, q) = (DVec3::new(b.x, a.y, z), DVec3::new(a.x, b.y, z));
            if up { [a, p, b, q] } else { [a, q, b, p] }
        };
        scene.add_quad(quad(0.0, (0.0, 1.0), true), floor, false);
        let (l0, l1, height) = (0.49, 0.51, 0.6);
        scene.add_quad(quad(height, (l0, l1), false), lamp, false);
        scene.add_box(DVec3::new(0.6, 0.0, 0.0), DVec3::new(0.62, 1.0, 0.3), black);
        let voxels = voxelize(&scene, 32).unwrap();
        let options = crate::transport::options::SolveOptions {
            scheme: crate::transport::options::Scheme::Direct,
            ..crate::transport::options::SolveOptions::new(500, 1)
        };
        let solution = crate::transport::solve::solve(
            &voxels,
            &options,
            &crate::transport::progress::NoProgress,
        )
        .unwrap();
        assert!(solution.shadow_rays > 0 && !solution.direct.is_empty());
        let camera = Camera {
            position: DVec3::new(0.5, 0.5, 10.0),
            look_at: DVec3::new(0.5, 0.5, 0.0),
            up: DVec3::Y,
            fov_deg: 2.0 * (0.5f64 / 10.0).atan().to_degrees(),
            width: 64,
            height: 64,
        };
        let options = ImageOptions {
            size: ImageSize::default(),
            look: Look::Smooth,
            samples: 1,
            background: Default::default(),
        };
        let image = render_image(&scene, &voxels, &solution, &camera, &options);
        let basis = CameraBasis::new(&camera, 64, 64).unwrap();
        // The wall's far top edge (x = 0.62, z = 0.3) shadows the floor from x = 0.74,
        // give or take the lamp's half width: 0.73 to 0.75.
        let mut checked = [0; 2];
        for px in 0..64 {
            let dir = basis.ray_through(px as f64 + 0.5, 32.5);
            let hit = camera.position + dir * (-camera.position.z / dir.z);
            let pixel = image.pixels[32 * 64 + px][0] as f64;
            // The lamp's black back hides the floor under it from the camera.
            let under_lamp = hit.x > l0 - 0.02 && hit.x < l1 + 0.02;
            let lit = (hit.x < 0.6 || hit.x > 0.76) && !under_lamp;
            if (0.64..0.72).contains(&hit.x) {
                assert!(pixel < 1e-6, "umbra at x = {}: {pixel}", hit.x);
                checked[0] += 1;
            } else if lit && hit.y > 0.05 {
                let f = point_to_rectangle((hit.x, hit.y), (l0, l1), (l0, l1), height);
                let expected = 0.5 * 40.0 * f / std::f64::consts::PI;
                let error = (pixel - expected).abs() / expected;
                assert!(error < 0.02, "x = {}: {pixel} for {expected}", hit.x);
                checked[1] += 1;
            }
        }
        // A voxel is 1/32 wide: the lit pixels from x = 0.76 are within a voxel of the
        // penumbra, where the voxels' interpolation would mix in the shadow.
        assert!(checked[0] >= 4 && checked[1] >= 40, "{checked:?}");
    }

    /// Regression: with 4 samples a pixel that a lamp's edge crosses near its border
    /// could miss the lamp entirely (the Cornell box's lamp rim was most of the image's
    /// error against Mitsuba): pixels that disagree with a neighbour are resampled.
    #[test]
    fn high_contrast_edges_are_resampled() {
        let mut scene = Scene::new("lamp edge");
        let lamp = scene.add_material("lamp", [0.0; 3], [1.0; 3]);
        // A square whose edges cut pixels of an 8 x 8 image (1/8 wide) part-way: 0.355 is
        // 0.84 pixels in, 0.655 is 0.24.
        let (lo, hi) = (0.355, 0.655);
        scene.add_quad(
            [
                DVec3::new(lo, lo, 0.0),
                DVec3::new(hi, lo, 0.0),
                DVec3::new(hi, hi, 0.0),
                DVec3::new(lo, hi, 0.0),
            ],
            lamp,
            false,
        );
        let voxels = voxelize(&scene, 16).unwrap();
        let solution = Solution {
            radiosity: vec![[100.0; 3]; 2 * voxels.voxels().len()],
            irradiance: vec![[0.0; 3]; 2 * voxels.voxels().len()],
            ..Solution::default()
        };
        let camera = Camera {
            position: DVec3::new(0.5, 0.5, 10.0),
            look_at: DVec3::new(0.5, 0.5, 0.0),
            up: DVec3::Y,
            fov_deg: 2.0 * (0.5f64 / 10.0).atan().to_degrees(),
            width: 8,
            height: 8,
        };
        let image = |samples| {
            let options = ImageOptions {
                size: ImageSize::default(),
                look: Look::Smooth,
                samples,
                background: Default::default(),
            };
            render_image(&scene, &voxels, &solution, &camera, &options).pixels
        };
        let (coarse, fine) = (image(4), image(REFINED_SAMPLES));
        let bright = 100.0 / std::f32::consts::PI;
        for (i, (a, b)) in coarse.iter().zip(&fine).enumerate() {
            assert!(
                (a[0] - b[0]).abs() < 0.07 * bright,
                "pixel {i}: {} with 4 samples, {} with {REFINED_SAMPLES}",
                a[0],
                b[0]
            );
        }
    }

    #[test]
    fn mismatched_solution_draws_black() {
        let (scene, voxels) = quad_scene(false);
        let pixel = centre_pixel(&scene, &voxels, &Solution::default(), 5.0);
        assert_eq!(pixel, [0.0; 3]);
    }

    /// A 9 x 9 image of the quad from `z = 3` with a 40 degree view: the quad fills the
    /// middle, rays past its edges escape.
    fn framed(scene: &Scene, voxels: &VoxelScene, look: Look, background: Background) -> Image {
        let camera = Camera {
            position: DVec3::new(0.5, 0.5, 3.0),
            look_at: DVec3::new(0.5, 0.5, 0.0),
            up: DVec3::Y,
            fov_deg: 40.0,
            width: 9,
            height: 9,
        };
        let options = ImageOptions {
            size: ImageSize::default(),
            look,
            samples: 4,
            background,
        };
        render_image(
            scene,
            voxels,
            &front_red_back_green(voxels),
            &camera,
            &options,
        )
    }

    #[test]
    fn escaped_rays_show_the_sky_a_colour_or_nothing() {
        let (mut scene, voxels) = quad_scene(false);
        // Seen from +z the sky straight ahead of the camera (-z) is its horizon colour.
        scene.sky = Some(Sky {
            zenith: [0.0, 0.0, 3.0],
            horizon: [0.0, 0.0, 1.0],
            up: DVec3::Z,
        });
        let (corner, centre) = (0, 4 * 9 + 4);
        for look in [Look::Smooth, Look::Voxels] {
            let sky = framed(&scene, &voxels, look, Background::Sky);
            assert!(sky.alpha.is_none());
            let below = sky.pixels[corner];
            // Rays below the horizon see the horizon's colour; the quad stays red.
            assert!(approx(below, [0.0, 0.0, 1.0]), "{look:?}: {below:?}");
            assert!(approx(sky.pixels[centre], [1.0, 0.0, 0.0]), "{look:?}");
            let grey = framed(&scene, &voxels, look, Background::Colour([0.25; 3]));
            assert!(approx(grey.pixels[corner], [0.25; 3]), "{look:?}");
            let clear = framed(&scene, &voxels, look, Background::Transparent);
            let alpha = clear.alpha.as_ref().unwrap();
            assert_eq!((alpha[corner], alpha[centre]), (0.0, 1.0), "{look:?}");
            assert_eq!(clear.pixels[corner], [0.0; 3]);
            assert!(approx(clear.pixels[centre], [1.0, 0.0, 0.0]));
            // A pixel across the quad's edge is partly covered, its colour premultiplied.
            let edge = (0..81).find(|&k| alpha[k] > 0.0 && alpha[k] < 1.0);
            let k = edge.expect("a pixel across the edge");
            assert!((clear.pixels[k][0] - alpha[k]).abs() < 1e-5, "{look:?}");
        }
        // Without a sky, the default background is black, as before.
        scene.sky = None;
        let black = framed(&scene, &voxels, Look::Smooth, Background::Sky);
        assert_eq!(black.pixels[corner], [0.0; 3]);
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
}
