//! Ambient occlusion (`Request::ambient_occlusion`) against exact view factors: the
//! unoccluded fraction at the centre of a square facing an equal square is one minus the
//! point-to-square form factor; inside a closed room nothing is open.

use glam::DVec3;
use voxrad::pipeline::{Hooks, Request, solve};
use voxrad::scene::Scene;

/// The form factor from a point to a rectangle a x b in a parallel plane at distance 1,
/// the point facing one of its corners (Howell's catalogue, C-11).
fn to_corner(a: f64, b: f64) -> f64 {
    let (sa, sb) = ((1.0 + a * a).sqrt(), (1.0 + b * b).sqrt());
    (a / sa * (b / sa).atan() + b / sb * (a / sb).atan()) / (2.0 * std::f64::consts::PI)
}

fn occlusion(scene: &str, resolution: u32, directions: u32) -> (voxrad::VoxelScene, Vec<[f32; 3]>) {
    let request = Request {
        resolution: Some(resolution),
        directions: Some(directions),
        ambient_occlusion: true,
        ..Request::default()
    };
    let scene = request.load(scene).unwrap();
    let (_, voxels, solution) = solve(scene, &request, Hooks::default())
        .unwrap()
        .into_parts();
    assert_eq!(solution.bounces(), 1, "one pass, no bounce");
    (voxels, solution.radiosity().to_vec())
}

#[test]
fn the_centre_of_a_plate_facing_a_plate_is_open_by_one_minus_the_form_factor() {
    let exact = 1.0 - 4.0 * to_corner(0.5, 0.5);
    let (voxels, ao) = occlusion("plates", 64, 4000);
    let grid = voxels.grid();
    let mut centre = Vec::new();
    for (i, v) in voxels.voxels().iter().enumerate() {
        let p = grid.center(v.pos);
        let facing = v.side_normal(0);
        if (p.x - 0.5).abs() < 0.02 && (p.y - 0.5).abs() < 0.02 && facing.z.abs() > 0.9 {
            centre.push(ao[2 * i][0] as f64);
        }
    }
    assert!(!centre.is_empty());
    let mean = centre.iter().sum::<f64>() / centre.len() as f64;
    assert!(
        (mean - exact).abs() < 0.015 * exact,
        "ambient occlusion {mean} against the exact {exact}"
    );
    // A fraction: never above 1 nor below 0, the same in every channel.
    for a in &ao {
        assert!(a[0] >= 0.0 && a[0] <= 1.0 + 1e-5, "{a:?}");
        assert_eq!(a[0], a[1]);
        assert_eq!(a[1], a[2]);
    }
}

#[test]
fn nothing_is_open_inside_a_closed_room_whatever_its_materials() {
    // The furnace's walls emit and reflect; neither matters to the occlusion.
    let (voxels, ao) = occlusion("furnace", 12, 500);
    for (i, _) in voxels.voxels().iter().enumerate() {
        assert!(ao[2 * i][0].abs() < 1e-6, "voxel {i}: {:?}", ao[2 * i]);
    }
}

#[test]
fn an_unblocked_side_is_fully_open() {
    // One quad alone: its lit side sees nothing but itself, so all of its hemisphere
    // is open.
    let mut scene = Scene::new("one quad");
    let white = scene.add_material("white", [0.5; 3], [0.0; 3]);
    let corners = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    scene.add_quad(corners.map(DVec3::from_array), white, false);
    let request = Request {
        resolution: Some(16),
        directions: Some(500),
        ambient_occlusion: true,
        ..Request::default()
    };
    request.apply(&mut scene).unwrap();
    let (_, voxels, solution) = solve(scene, &request, Hooks::default())
        .unwrap()
        .into_parts();
    for i in 0..voxels.len() {
        let a = solution.radiosity()[2 * i][0];
        assert!((a - 1.0).abs() < 1e-4, "voxel {i}: {a}");
    }
}

#[test]
fn a_reach_leaves_open_what_lies_beyond_it() {
    // Within a reach R of the centre of a plate, the facing plate one unit away is the
    // disc of radius a = sqrt(R^2 - 1) under it (a < 0.5: inside the square), whose form
    // factor from the point is a^2 / (a^2 + 1).
    let reach = 1.1f64;
    let a2 = reach * reach - 1.0;
    let exact = 1.0 - a2 / (a2 + 1.0);
    let request = Request {
        resolution: Some(64),
        directions: Some(4000),
        ambient_occlusion: true,
        ao_distance: Some(reach),
        ..Request::default()
    };
    let scene = request.load("plates").unwrap();
    let (_, voxels, solution) = solve(scene, &request, Hooks::default())
        .unwrap()
        .into_parts();
    let grid = voxels.grid();
    let centre: Vec<f64> = voxels
        .voxels()
        .iter()
        .enumerate()
        .filter(|(_, v)| {
            let p = grid.center(v.pos);
            (p.x - 0.5).abs() < 0.02 && (p.y - 0.5).abs() < 0.02 && v.side_normal(0).z.abs() > 0.9
        })
        .map(|(i, _)| solution.radiosity()[2 * i][0] as f64)
        .collect();
    let mean = centre.iter().sum::<f64>() / centre.len() as f64;
    assert!(
        (mean - exact).abs() < 0.01 * exact,
        "{mean} against the exact {exact}"
    );
    // Beyond the plates' distance nothing occludes; and the reach needs --ao.
    let open = Request {
        ao_distance: Some(0.5),
        ..request.clone()
    };
    let scene = open.load("plates").unwrap();
    let (_, _, solution) = solve(scene, &open, Hooks::default()).unwrap().into_parts();
    assert!(
        solution
            .radiosity()
            .iter()
            .all(|b| b[0] == 0.0 || (b[0] - 1.0).abs() < 1e-4)
    );
    let wrong = Request {
        ambient_occlusion: false,
        ..request
    };
    let scene = wrong.load("plates").unwrap();
    let e = solve(scene, &wrong, Hooks::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("--ao-distance"), "{e}");
}

/// Regression: a scene's `[solver] later_directions` (here a request's) refused an
/// occlusion pass whose directions it did not undercut, though one pass has no later
/// bounce to use it.
#[test]
fn later_directions_do_not_concern_the_one_pass() {
    let request = Request {
        resolution: Some(12),
        directions: Some(200),
        later_directions: Some(300),
        ambient_occlusion: true,
        ..Request::default()
    };
    let scene = request.load("plates").unwrap();
    let (_, _, solution) = solve(scene, &request, Hooks::default())
        .unwrap()
        .into_parts();
    assert_eq!(solution.bounces(), 1);
    assert_eq!(solution.later_directions(), None);
}
