//! Light groups: a solve that keeps each group's light apart adds up to the plain solve,
//! and relighting its checkpoint gives the solution of the scene with its lights changed,
//! to float rounding (radiosity is linear in the emission).

use std::path::{Path, PathBuf};

use voxrad::pipeline::{Hooks, Relight, Request, relight, solve};
use voxrad::scene::Scene;
use voxrad::transport::options::Scheme;
use voxrad::transport::solution::Solution;

/// An open-topped room with two lamps on its floor: `lamps` declared, `cold` left to the
/// `emitters` group, and a sky and a sun through the top (`examples/lamps.toml`, solved here at resolution 20).
const LAMPS: &str = include_str!("../../../examples/lamps.toml");

fn lamps() -> Scene {
    Scene::from_toml_str(LAMPS, Path::new("lamps.toml")).unwrap()
}

/// A fresh folder for this test's files.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("voxrad-groups-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn request(scheme: Scheme, conserve: bool, light_groups: bool) -> Request {
    Request {
        resolution: Some(20),
        directions: Some(200),
        bounces: Some(4),
        scheme,
        conserve,
        light_groups,
        ..Request::default()
    }
}

fn solved(scene: Scene, request: &Request) -> Solution {
    let mut scene = scene;
    request.apply(&mut scene).unwrap();
    solve(scene, request, Hooks::default())
        .unwrap()
        .into_parts()
        .2
}

/// The largest difference between two per-side arrays, relative to the largest value.
fn relative_difference(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    assert_eq!(a.len(), b.len());
    let top = a.iter().flatten().fold(0.0f32, |m, v| m.max(v.abs()));
    let diff = a
        .iter()
        .flatten()
        .zip(b.iter().flatten())
        .fold(0.0f32, |m, (x, y)| m.max((x - y).abs()));
    diff / top.max(f32::MIN_POSITIVE)
}

#[test]
fn groups_are_named_and_add_up_to_the_whole() {
    for conserve in [false, true] {
        let whole = solved(lamps(), &request(Scheme::Plain, conserve, false));
        let grouped = solved(lamps(), &request(Scheme::Plain, conserve, true));
        let groups = grouped.groups().expect("solved with light groups");
        assert_eq!(groups.names(), ["lamps", "emitters", "sky", "sun"]);
        // Every group's share carries light, and the shares add up to the plain solve.
        for g in 0..groups.len() {
            let share = groups.radiosity_of(g);
            assert!(
                share.iter().flatten().any(|&c| c > 0.0),
                "group {g} is dark"
            );
        }
        let d = relative_difference(grouped.radiosity(), whole.radiosity());
        assert!(d < 1e-5, "conserve {conserve}: groups sum off by {d}");
        let d = relative_difference(grouped.irradiance(), whole.irradiance());
        assert!(d < 1e-5, "conserve {conserve}: irradiance off by {d}");
        let (a, b) = (grouped.bounce_flux(), whole.bounce_flux());
        for (a, b) in a.iter().zip(b) {
            for c in 0..3 {
                assert!(
                    (a[c] - b[c]).abs() <= 1e-5 * b[c].abs(),
                    "{a:?} against {b:?}"
                );
            }
        }
    }
}

#[test]
fn direct_scheme_groups_match_the_whole_within_sampling_noise() {
    // With groups, shadow rays are spread over the emitters by area rather than power,
    // so the two agree within the direct light's noise, not bit for bit.
    let whole = solved(lamps(), &request(Scheme::Direct, false, false));
    let grouped = solved(lamps(), &request(Scheme::Direct, false, true));
    let (a, b) = (
        grouped.bounce_flux().last().unwrap(),
        whole.bounce_flux().last().unwrap(),
    );
    for c in 0..3 {
        assert!((a[c] - b[c]).abs() < 0.02 * b[c], "{a:?} against {b:?}");
    }
}

/// `scene` with its lights changed as the relight test changes them.
fn changed(mut scene: Scene) -> Scene {
    scene.materials[1].emission = scene.materials[1].emission.map(|e| e * 2.0);
    let sky = scene.sky.as_mut().unwrap();
    let tint = [0.8, 0.9, 1.0];
    for (c, t) in tint.iter().enumerate() {
        sky.zenith[c] *= t;
        sky.horizon[c] *= t;
    }
    scene.sun.as_mut().unwrap().irradiance = [0.0; 3];
    scene
}

fn changes() -> Relight {
    Relight::new()
        .scale("lamps", 2.0)
        .tint("sky", [0.8, 0.9, 1.0])
        .off("sun")
}

#[test]
fn a_relit_checkpoint_is_a_fresh_solve_of_the_changed_lights() {
    for (scheme, conserve) in [
        (Scheme::Plain, false),
        (Scheme::Direct, false),
        (Scheme::Direct, true),
    ] {
        let dir = folder(&format!("relit-{scheme:?}-{conserve}"));
        let ckpt = dir.join("solve.ckpt");
        let mut req = request(scheme, conserve, true);
        req.checkpoint = Some(ckpt.clone());
        let kept = solved(lamps(), &req);
        let mut scene = lamps();
        let plain = request(scheme, conserve, false);
        plain.apply(&mut scene).unwrap();
        let relit = relight(scene, &plain, &ckpt, &changes(), Hooks::default()).unwrap();
        let fresh = solved(changed(lamps()), &request(scheme, conserve, true));
        let what = format!("{scheme:?}, conserve {conserve}");
        let relit_solution = relit.solution();
        assert_eq!(relit_solution.bounces(), kept.bounces());
        let d = relative_difference(relit_solution.radiosity(), fresh.radiosity());
        assert!(d < 1e-5, "{what}: relit radiosity off by {d}");
        let d = relative_difference(relit_solution.irradiance(), fresh.irradiance());
        assert!(d < 1e-5, "{what}: relit irradiance off by {d}");
        let d = relative_difference(relit_solution.direct(), fresh.direct());
        assert!(d < 1e-5, "{what}: relit direct light off by {d}");
        let (a, b) = (relit_solution.groups().unwrap(), fresh.groups().unwrap());
        for g in 0..a.len() {
            let d = relative_difference(&a.radiosity_of(g), &b.radiosity_of(g));
            assert!(d < 1e-5, "{what}: group {g} off by {d}");
        }
        // The relit scene is the changed one, so images and exports show its lights.
        assert_eq!(relit.scene().materials[1].emission, [8.0, 6.0, 4.0]);
        assert_eq!(relit.scene().sun.unwrap().irradiance, [0.0; 3]);
        // And with the Plain scheme, the relit solution is the ungrouped fresh solve too.
        if scheme == Scheme::Plain {
            let ungrouped = solved(changed(lamps()), &request(scheme, conserve, false));
            let d = relative_difference(relit_solution.radiosity(), ungrouped.radiosity());
            assert!(
                d < 1e-5,
                "{what}: relit against an ungrouped solve off by {d}"
            );
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn relighting_twice_multiplies() {
    let whole = solved(lamps(), &request(Scheme::Plain, false, true));
    let factors = [[2.0; 3], [1.0; 3], [0.5, 0.6, 0.7], [0.0; 3]];
    let once = whole.relit(&factors).unwrap();
    let twice = once.relit(&factors).unwrap();
    let squared = factors.map(|f| f.map(|c| c * c));
    let direct = whole.relit(&squared).unwrap();
    assert!(relative_difference(twice.radiosity(), direct.radiosity()) < 1e-6);
    // Unit factors change nothing.
    let same = whole.relit(&[[1.0; 3]; 4]).unwrap();
    assert_eq!(same.radiosity(), whole.radiosity());
}

#[test]
fn a_grouped_solve_resumes_bit_for_bit() {
    let dir = folder("resume");
    let ckpt = dir.join("two.ckpt");
    let mut first = request(Scheme::Direct, false, true);
    first.bounces = Some(2);
    first.checkpoint = Some(ckpt.clone());
    solved(lamps(), &first);
    let mut rest = request(Scheme::Direct, false, true);
    rest.resume = Some(ckpt);
    let resumed = solved(lamps(), &rest);
    let whole = solved(lamps(), &request(Scheme::Direct, false, true));
    assert_eq!(resumed.radiosity(), whole.radiosity());
    assert_eq!(resumed.irradiance(), whole.irradiance());
    assert_eq!(resumed.bounce_flux(), whole.bounce_flux());
    assert_eq!(resumed.groups(), whole.groups());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn relighting_refuses_what_it_cannot_do() {
    let dir = folder("refused");
    let ckpt = dir.join("plain.ckpt");
    let mut req = request(Scheme::Plain, false, false);
    req.checkpoint = Some(ckpt.clone());
    let plain = solved(lamps(), &req);
    // A solution without groups cannot be relit.
    let e = plain.relit(&[[1.0; 3]]).unwrap_err().to_string();
    assert!(e.contains("no light groups"), "{e}");
    // Nor a checkpoint of a solve without them.
    let mut scene = lamps();
    let plain_request = request(Scheme::Plain, false, false);
    plain_request.apply(&mut scene).unwrap();
    let e = relight(
        scene,
        &plain_request,
        &ckpt,
        &Relight::new(),
        Hooks::default(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("plain.ckpt") && e.contains("light group"), "{e}");
    // A group the scene does not have is named, with the ones it has.
    let e = relight(
        lamps(),
        &plain_request,
        &ckpt,
        &Relight::new().scale("lamp", 2.0),
        Hooks::default(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.contains("`lamp`") && e.contains("lamps, emitters, sky, sun"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn relighting_in_memory_is_relighting_the_checkpoint() {
    let dir = folder("in-memory");
    let ckpt = dir.join("solve.ckpt");
    let mut req = request(Scheme::Direct, false, true);
    req.checkpoint = Some(ckpt.clone());
    let mut scene = lamps();
    req.apply(&mut scene).unwrap();
    let kept = solve(scene, &req, Hooks::default()).unwrap();
    let in_memory = kept.relit(&changes()).unwrap();
    let mut scene = lamps();
    let plain = request(Scheme::Direct, false, false);
    plain.apply(&mut scene).unwrap();
    let from_file = relight(scene, &plain, &ckpt, &changes(), Hooks::default()).unwrap();
    let (a, b) = (in_memory.solution(), from_file.solution());
    assert!(relative_difference(a.radiosity(), b.radiosity()) < 1e-6);
    assert!(relative_difference(a.irradiance(), b.irradiance()) < 1e-6);
    assert_eq!(in_memory.scene().materials, from_file.scene().materials);
    // A solve without groups cannot be relit.
    let mut scene = lamps();
    plain.apply(&mut scene).unwrap();
    let ungrouped = solve(scene, &plain, Hooks::default()).unwrap();
    let e = ungrouped.relit(&changes()).err().unwrap().to_string();
    assert!(e.contains("no light groups"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
