//! Every scene in `examples/` solves and renders through the real binary, at reduced
//! settings. The examples read models from `../shared/data`; without it they are skipped,
//! saying so.

mod common;

use std::path::{Path, PathBuf};

use common::{assert_ok, stderr, voxrad};
use tempfile::TempDir;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn data_present() -> bool {
    root().join("../shared/data").is_dir()
}

/// Makes, once, what the examples that read `derived/` need (`make-derived.sh`: Spot
/// baked by the binary itself as PLY and GLB, and a phantom volume), in `dir/derived`.
fn make_derived(dir: &Path) {
    let out = std::process::Command::new("bash")
        .arg(root().join("examples/make-derived.sh"))
        .arg(dir.join("derived"))
        .env("VOXRAD", env!("CARGO_BIN_EXE_voxrad"))
        .env("RESOLUTION", "40")
        .env("DIRECTIONS", "200")
        .output()
        .expect("cannot run make-derived.sh");
    assert_ok(&out);
}

fn python_present() -> bool {
    std::process::Command::new("python3")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Mean of the 8-bit channels of a PNG: a rendered picture must not be black.
fn mean_brightness(png: &Path) -> f64 {
    let img = image::open(png).expect("a PNG voxrad wrote").to_rgb8();
    let raw = img.as_raw();
    raw.iter().map(|&b| b as f64).sum::<f64>() / raw.len() as f64
}

#[test]
fn every_example_solves_and_renders() {
    if !data_present() {
        eprintln!("skipped: ../shared/data is absent (the examples read their models from it)");
        return;
    }
    let mut names: Vec<PathBuf> = std::fs::read_dir(root().join("examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    names.sort();
    assert!(names.len() >= 2, "examples/ holds scene files");
    let dir = TempDir::new().unwrap();
    if !python_present() {
        eprintln!("skipped: the examples that read derived/ (make-derived.sh needs python3)");
    }
    let mut derived = false;
    for scene in &names {
        let name = scene.file_stem().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(scene).unwrap();
        // Those reading derived/ run from a copy beside the derived files.
        let scene = if text.contains("\"derived/") {
            if !python_present() {
                continue;
            }
            if !derived {
                make_derived(dir.path());
                derived = true;
            }
            let copy = dir.path().join(scene.file_name().unwrap());
            std::fs::write(&copy, &text).unwrap();
            copy
        } else {
            scene.clone()
        };
        let scene = scene.to_str().unwrap();
        let png = dir.path().join(format!("{name}.png"));
        let quick = [
            "--resolution",
            "48",
            "--directions",
            "300",
            "--bounces",
            "2",
            "-q",
        ];
        let mut args = vec![
            "render",
            scene,
            "--width",
            "96",
            "-o",
            png.to_str().unwrap(),
        ];
        args.extend(quick);
        let out = voxrad(&root(), &args);
        assert_ok(&out);
        let brightness = mean_brightness(&png);
        assert!(
            brightness > 5.0,
            "{name}: the picture is black ({brightness})"
        );
        let ply = dir.path().join(format!("{name}.ply"));
        let mut args = vec!["solve", scene, "-o", ply.to_str().unwrap()];
        args.extend(quick);
        let out = voxrad(&root(), &args);
        assert_ok(&out);
        assert!(stderr(&out).is_empty(), "{name}: {}", stderr(&out));
        eprintln!("{name}: ok, mean brightness {brightness:.1}");
    }
}
