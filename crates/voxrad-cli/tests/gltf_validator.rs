//! Every glTF voxrad writes passes the Khronos glTF validator with no error: the voxel
//! faces (`.glb` and `.gltf`), the baked mesh, and a relit export.
//!
//! The validator is an npm package, installed by `(cd scripts/gltf-validator && npm
//! install)` (`.ci/run` does it). Without Node.js or the package the test is skipped,
//! saying so, unless `VOXRAD_REQUIRE_GLTF_VALIDATOR=1`, which CI sets, makes that a
//! failure.

use std::path::{Path, PathBuf};
use std::process::Command;

use tempfile::TempDir;

mod common;
use common::{assert_ok, voxrad};

fn validator() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/gltf-validator");
    let installed = dir.join("node_modules/gltf-validator").is_dir();
    let node = Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if installed && node {
        return Some(dir.join("validate.js"));
    }
    let why = "Node.js or scripts/gltf-validator/node_modules (npm install there) is missing";
    if std::env::var("VOXRAD_REQUIRE_GLTF_VALIDATOR").is_ok_and(|v| v == "1") {
        panic!("VOXRAD_REQUIRE_GLTF_VALIDATOR=1 but {why}");
    }
    eprintln!("skipped: {why}");
    None
}

#[test]
fn every_gltf_export_validates() {
    let Some(script) = validator() else {
        return;
    };
    let dir = TempDir::new().unwrap();
    let d = dir.path();
    let low = [
        "--resolution",
        "20",
        "--directions",
        "200",
        "--bounces",
        "2",
        "-q",
    ];
    let run = |args: &[&str]| assert_ok(&voxrad(d, &[args, &low[..]].concat()));
    run(&[
        "solve",
        "cornell",
        "-o",
        "voxels.glb",
        "--baked-mesh",
        "mesh.glb",
    ]);
    run(&[
        "solve",
        "cornell",
        "-o",
        "voxels.gltf",
        "--baked-mesh",
        "mesh.gltf",
    ]);
    let lamps = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/lamps.toml");
    let lamps = lamps.to_str().unwrap();
    run(&[
        "solve",
        lamps,
        "--light-groups",
        "--checkpoint",
        "l.ckpt",
        "-o",
        "l.ply",
    ]);
    run(&[
        "relight",
        lamps,
        "l.ckpt",
        "--scale",
        "lamps=3",
        "-o",
        "relit.glb",
    ]);
    let files = [
        "voxels.glb",
        "mesh.glb",
        "voxels.gltf",
        "mesh.gltf",
        "relit.glb",
    ];
    let out = Command::new("node")
        .arg(&script)
        .args(files.iter().map(|f| d.join(f)))
        .output()
        .expect("cannot run node");
    let report = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "the validator found errors:\n{report}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        report.matches(": 0 errors").count(),
        files.len(),
        "{report}"
    );
}
