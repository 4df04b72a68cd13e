//! Output files through the public API, on real voxelised scenes.

use voxrad::scene::Scene;
use voxrad::transport::options::SolveOptions;
use voxrad::transport::progress::NoProgress;
use voxrad::transport::solve::solve;
use voxrad::voxels::voxelize::voxelize;

#[test]
fn ply_exports_surface_voxels_not_backings() {
    let scene = Scene::builtin("furnace").unwrap();
    let vs = voxelize(&scene, 12).unwrap();
    let sol = solve(&vs, &SolveOptions::new(200, 1), &NoProgress).unwrap();
    let backings = (0..vs.voxels().len())
        .filter(|&i| vs.proxy(i).is_some() && vs.edge_surfaces(i).is_none())
        .count();
    assert!(backings > 0, "a closed box has backings at its edges");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("f.ply");
    voxrad::output::ply::write_ply(
        &path,
        &vs,
        &sol,
        true,
        &voxrad::output::display::Display::default(),
    )
    .unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    let count: usize = text
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .unwrap()
        .parse()
        .unwrap();
    // The furnace's walls are one-sided: one vertex per voxel that is not a backing.
    assert_eq!(count, vs.voxels().len() - backings);
    let body = text.split("end_header\n").nth(1).unwrap();
    assert_eq!(body.lines().count(), count);
}
