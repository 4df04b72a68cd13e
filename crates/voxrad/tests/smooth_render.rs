//! The smooth reconstruction on the built-in Cornell box: smoother than the voxel look,
//! no holes, correct occlusion; and the voxel look unchanged at one sample.

mod common;

use std::sync::OnceLock;

use glam::DVec3;
use voxrad::geom::bvh::Bvh;
use voxrad::output::image::{Image, ImageSize};
use voxrad::output::render::{ImageOptions, Look, render_image};
use voxrad::output::voxel_look::render;
use voxrad::scene::Scene;
use voxrad::transport::solution::Solution;
use voxrad::voxels::model::VoxelScene;

const SIDE: u32 = 160;

/// The Cornell box, solved coarsely once for all the tests here.
fn cornell() -> &'static (Scene, VoxelScene, Solution) {
    static SOLVED: OnceLock<(Scene, VoxelScene, Solution)> = OnceLock::new();
    SOLVED.get_or_init(|| {
        let scene = Scene::builtin("cornell").unwrap();
        let (voxels, solution) = common::run(&scene, 64, 3000, 2);
        (scene, voxels, solution)
    })
}

fn image(look: Look, samples: u32) -> Image {
    let (scene, voxels, solution) = cornell();
    let options = ImageOptions {
        size: ImageSize {
            width: Some(SIDE),
            height: Some(SIDE),
        },
        look,
        samples,
        background: Default::default(),
    };
    render_image(scene, voxels, solution, &scene.camera, &options)
}

fn luminance(p: [f32; 3]) -> f64 {
    f64::from(0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2])
}

/// Pixels of the back wall between the ceiling and the tall block's top, as fractions of
/// the image (read off a render of the built-in camera).
fn back_wall() -> (std::ops::Range<u32>, std::ops::Range<u32>) {
    let at = |f: f64| (f * f64::from(SIDE)) as u32;
    (at(0.32)..at(0.70), at(0.27)..at(0.38))
}

/// Mean absolute jump between horizontal neighbours over the back wall beyond the local
/// slope, `|L(x+1) - 2 L(x) + L(x-1)|`, relative to the wall's mean luminance: a voxel
/// edge is a jump, while the wall's real brightness gradient (which plain neighbour
/// differences would also count) costs nothing.
fn horizontal_jumps(img: &Image) -> f64 {
    let (xs, ys) = back_wall();
    let px = |x: u32, y: u32| luminance(img.pixels[(y * img.width + x) as usize]);
    let (mut jumps, mut sum, mut n) = (0.0, 0.0, 0.0);
    for y in ys {
        for x in xs.start + 1..xs.end - 1 {
            jumps += (px(x + 1, y) - 2.0 * px(x, y) + px(x - 1, y)).abs();
            sum += px(x, y);
            n += 1.0;
        }
    }
    (jumps / n) / (sum / n)
}

#[test]
fn smooth_back_wall_has_far_fewer_jumps_than_voxels() {
    let voxels = horizontal_jumps(&image(Look::Voxels, 1));
    let smooth = horizontal_jumps(&image(Look::Smooth, 4));
    println!("relative neighbour jumps on the back wall: voxels {voxels:.4}, smooth {smooth:.4}");
    assert!(
        smooth * 4.0 < voxels,
        "smooth {smooth:.4} is not several times below voxels {voxels:.4}"
    );
}

#[test]
fn lit_back_wall_has_no_dark_pixels() {
    let img = image(Look::Smooth, 4);
    let (xs, ys) = back_wall();
    let mut values = Vec::new();
    for y in ys {
        for x in xs.clone() {
            values.push(luminance(img.pixels[(y * SIDE + x) as usize]));
        }
    }
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    assert!(mean > 0.0);
    let darkest = values.iter().copied().fold(f64::INFINITY, f64::min);
    // The wall darkens towards the ceiling's corner, but a hole (a sample that found no
    // voxel, or hit nothing) would be black.
    assert!(
        darkest > 0.25 * mean,
        "a wall pixel at {darkest} against a mean of {mean}"
    );
}

#[test]
fn tall_block_hides_the_wall_behind_it() {
    let (scene, voxels, solution) = cornell();
    let camera = &scene.camera;
    // A pixel on the tall block's front face (left in the picture, mid-height).
    let (x, y) = (0.39, 0.62);
    let img = image(Look::Smooth, 1);
    let pixel =
        img.pixels[((y * f64::from(SIDE)) as u32 * SIDE + (x * f64::from(SIDE)) as u32) as usize];

    // The same ray by hand: it must stop on the block, not on the back wall at z = 559.2.
    let forward = (camera.look_at - camera.position).normalize();
    let right = forward.cross(camera.up).normalize();
    let up = right.cross(forward);
    let half = (camera.fov_deg.to_radians() * 0.5).tan();
    let px = ((x * f64::from(SIDE)).floor() + 0.5) / f64::from(SIDE);
    let py = ((y * f64::from(SIDE)).floor() + 0.5) / f64::from(SIDE);
    let dir =
        (forward + (2.0 * px - 1.0) * half * right + (1.0 - 2.0 * py) * half * up).normalize();
    let hit = Bvh::new(&scene.triangles)
        .nearest_hit(camera.position, dir)
        .expect("the ray meets the scene");
    let point = camera.position + dir * hit.t;
    assert!(
        point.z < 460.0 && (265.0..=472.0).contains(&point.x) && point.y < 330.0,
        "hit {point} is not on the tall block"
    );
    // Its colour is the block's: the voxel look (which occludes by construction) agrees,
    // and it differs from the back wall's, which the block hides.
    let voxel_pixel = image(Look::Voxels, 1).pixels
        [(py * f64::from(SIDE)) as usize * SIDE as usize + (px * f64::from(SIDE)) as usize];
    let (lum, voxel_lum) = (luminance(pixel), luminance(voxel_pixel));
    assert!(
        (lum - voxel_lum).abs() < 0.2 * voxel_lum,
        "smooth {pixel:?} vs voxels {voxel_pixel:?}"
    );
    let wall = voxrad::output::voxel_look::render(
        voxels,
        solution,
        &voxrad::scene::Camera {
            position: DVec3::new(point.x, point.y, 500.0),
            look_at: DVec3::new(point.x, point.y, 600.0),
            ..camera.clone()
        },
        &ImageSize {
            width: Some(1),
            height: Some(1),
        },
    )
    .pixels[0];
    assert!(
        (luminance(wall) - lum).abs() > 0.1 * luminance(wall),
        "block {pixel:?} looks like the wall behind it {wall:?}"
    );
}

#[test]
fn voxel_look_at_one_sample_is_the_plain_ray_cast() {
    let (scene, voxels, solution) = cornell();
    let size = ImageSize {
        width: Some(SIDE),
        height: Some(SIDE / 2),
    };
    let plain = render(voxels, solution, &scene.camera, &size);
    let options = ImageOptions {
        size,
        look: Look::Voxels,
        samples: 1,
        background: Default::default(),
    };
    assert_eq!(
        render_image(scene, voxels, solution, &scene.camera, &options),
        plain
    );
}

#[test]
fn bvh_finds_the_same_nearest_triangle_as_brute_force() {
    let scene = Scene::builtin("cornell").unwrap();
    let bvh = Bvh::new(&scene.triangles);
    // Rays from a fixed grid of origins inside and outside the box, in many directions.
    let mut checked = 0;
    for k in 0..2000u32 {
        let f = |m: u32| f64::from((k * m) % 1000) / 1000.0;
        let origin = DVec3::new(
            f(7) * 700.0 - 70.0,
            f(13) * 600.0 - 30.0,
            f(17) * 900.0 - 300.0,
        );
        let dir = DVec3::new(f(31) - 0.5, f(37) - 0.5, f(41) - 0.5).normalize_or(DVec3::Z);
        let brute = scene
            .triangles
            .iter()
            .filter_map(|t| {
                // Plane hit, then inside test by barycentric signs.
                let n = t.cross();
                let denom = n.dot(dir);
                if denom == 0.0 {
                    return None;
                }
                let s = n.dot(t.vertices[0] - origin) / denom;
                let p = origin + dir * s;
                let inside = (0..3).all(|e| {
                    let (a, b) = (t.vertices[e], t.vertices[(e + 1) % 3]);
                    (b - a).cross(p - a).dot(n) >= -1e-9 * n.length_squared()
                });
                (s > 0.0 && inside).then_some(s)
            })
            .fold(f64::INFINITY, f64::min);
        match bvh.nearest_hit(origin, dir) {
            Some(hit) => {
                assert!(
                    (hit.t - brute).abs() < 1e-6 * brute.max(1.0),
                    "ray {k}: {} vs {brute}",
                    hit.t
                );
                checked += 1;
            }
            None => assert!(brute.is_infinite(), "ray {k}: missed a hit at {brute}"),
        }
    }
    assert!(checked > 500, "only {checked} rays hit anything");
}

#[test]
fn scenes_of_solids_default_to_the_voxel_look() {
    let cornell = Scene::builtin("cornell").unwrap();
    assert_eq!(Look::default_for(&cornell), Look::Smooth);
    let mut solids_only = cornell.clone();
    solids_only.triangles.clear();
    assert_eq!(Look::default_for(&solids_only), Look::Voxels);
}
