//! End-to-end tests of `voxrad solve`'s baked exports: `.vox`, `.glb`, `.gltf`, the baked
//! mesh and the NumPy arrays, read back with the crates other tools use.
//!
//! The cornell box at resolution 24, 200 directions and 2 bounces: small but lit.

use std::path::Path;

use tempfile::TempDir;

mod common;
use common::{assert_ok, files, stderr, voxrad};

const LOW: [&str; 7] = [
    "cornell",
    "--resolution",
    "24",
    "--directions",
    "200",
    "--bounces",
    "2",
];

/// `voxrad solve cornell <LOW> extra...` in a fresh folder.
fn solve(extra: &[&str]) -> TempDir {
    let dir = TempDir::new().unwrap();
    let mut args = vec!["solve"];
    args.extend(LOW);
    args.extend(extra);
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    dir
}

/// An NPY v1.0 file's dtype, shape and data.
fn npy(path: &Path) -> (String, Vec<usize>, Vec<u8>) {
    let bytes = std::fs::read(path).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00", "{}", path.display());
    let len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + len]).unwrap();
    let field = |key: &str, open: char, close: char| {
        let rest = &header[header.find(key).unwrap() + key.len()..];
        let rest = &rest[rest.find(open).unwrap() + 1..];
        rest[..rest.find(close).unwrap()].to_string()
    };
    let shape = field("'shape'", '(', ')')
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().unwrap())
        .collect();
    (
        field("'descr'", '\'', '\''),
        shape,
        bytes[10 + len..].to_vec(),
    )
}

fn f32s(data: &[u8]) -> Vec<f32> {
    data.chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect()
}

#[test]
fn vox_and_npy_in_one_run() {
    let dir = solve(&["-o", "box.vox", "--npy", "arrays", "-q"]);
    assert_eq!(files(dir.path()), ["arrays", "box.vox"]);

    let data = dot_vox::load_bytes(&std::fs::read(dir.path().join("box.vox")).unwrap()).unwrap();
    let voxels: Vec<_> = data.models.iter().flat_map(|m| &m.voxels).collect();
    let used: std::collections::HashSet<u8> = voxels.iter().map(|v| v.i).collect();
    assert!(
        used.len() <= 255 && used.len() > 3,
        "{} colours",
        used.len()
    );
    // The light is the brightest colour in the box, brighter than the darkest.
    let lum = |i: u8| {
        let c = data.palette[i as usize];
        u32::from(c.r) + u32::from(c.g) + u32::from(c.b)
    };
    let (lo, hi) = used
        .iter()
        .map(|&i| lum(i))
        .fold((u32::MAX, 0), |(lo, hi), l| (lo.min(l), hi.max(l)));
    assert!(hi > lo + 100, "{lo} .. {hi}");

    let arrays = dir.path().join("arrays");
    assert_eq!(
        files(&arrays),
        [
            "area.npy",
            "irradiance.npy",
            "material.npy",
            "normals.npy",
            "positions.npy",
            "radiosity.npy",
            "voxel_side.npy"
        ]
    );
    let (descr, shape, data) = npy(&arrays.join("voxel_side.npy"));
    assert_eq!(descr, "<u4");
    assert_eq!(shape[1], 2);
    let rows = shape[0];
    let ints: Vec<u32> = data
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    // One .vox voxel per exported voxel, one array row per lit side.
    let distinct: std::collections::HashSet<u32> = ints.chunks(2).map(|r| r[0]).collect();
    assert_eq!(distinct.len(), voxels.len());
    for name in ["positions", "normals", "radiosity", "irradiance"] {
        let (descr, shape, data) = npy(&arrays.join(format!("{name}.npy")));
        assert_eq!((descr.as_str(), shape), ("<f4", vec![rows, 3]), "{name}");
        let values = f32s(&data);
        assert_eq!(values.len(), rows * 3);
        assert!(values.iter().all(|v| v.is_finite()), "{name}");
    }
    // One material a side, an index into the Cornell box's materials (white, red, green,
    // light), all four of them seen.
    let (descr, shape, data) = npy(&arrays.join("material.npy"));
    assert_eq!((descr.as_str(), shape), ("<u4", vec![rows]));
    let materials: std::collections::BTreeSet<u32> = data
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(materials.into_iter().collect::<Vec<_>>(), [0, 1, 2, 3]);
    // Areas in square millimetres: together at least the box's five walls (each about
    // 0.3 m²), and not much more than those plus the two blocks and the lamp.
    let (descr, shape, data) = npy(&arrays.join("area.npy"));
    assert_eq!((descr.as_str(), shape), ("<f4", vec![rows]));
    let areas = f32s(&data);
    assert!(areas.iter().all(|&a| a.is_finite() && a >= 0.0));
    let total: f64 = areas.iter().map(|&a| f64::from(a)).sum();
    assert!((1.5e6..2.5e6).contains(&total), "{total} mm²");
    // Centres inside the box (millimetres), give or take the margin voxels.
    let (_, _, data) = npy(&arrays.join("positions.npy"));
    for p in f32s(&data).chunks(3) {
        assert!(p.iter().all(|&c| (-60.0..620.0).contains(&c)), "{p:?}");
    }
}

/// Read a glTF or GLB file and check the voxel-surface contract; returns the positions.
fn read_gltf(path: &Path) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let (doc, buffers, _) = gltf::import(path).unwrap();
    assert_eq!(doc.meshes().count(), 1);
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let colours: Vec<[f32; 3]> = reader.read_colors(0).unwrap().into_rgb_f32().collect();
    let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
    assert!(!positions.is_empty());
    assert_eq!(colours.len(), positions.len());
    assert_eq!(indices.len() % 3, 0);
    assert!(indices.iter().all(|&i| (i as usize) < positions.len()));
    assert!(colours.iter().flatten().all(|c| (0.0..=1.0).contains(c)));
    (positions, colours)
}

#[test]
fn glb_and_gltf_voxel_surfaces() {
    let dir = solve(&["-o", "box.glb", "-q"]);
    let (positions, colours) = read_gltf(&dir.path().join("box.glb"));
    for p in &positions {
        assert!(p.iter().all(|&c| (-60.0..620.0).contains(&c)), "{p:?}");
    }
    // Some faces are lit, and the light is much brighter than the darkest lit face.
    let lum = |c: &[f32; 3]| c.iter().sum::<f32>();
    assert!(colours.iter().map(lum).fold(0.0, f32::max) > 1.0);

    let dir2 = solve(&["-o", "box.gltf", "-q"]);
    assert_eq!(files(dir2.path()), ["box.gltf"]);
    let (again, colours2) = read_gltf(&dir2.path().join("box.gltf"));
    // The same solve: the same mesh in both encodings.
    assert_eq!(again, positions);
    assert_eq!(colours2, colours);
}

#[test]
fn baked_mesh_as_ply_and_glb() {
    let dir = solve(&["-o", "v.ply", "--baked-mesh", "mesh.ply"]);
    let bytes = std::fs::read(dir.path().join("mesh.ply")).unwrap();
    let end = bytes
        .windows(11)
        .position(|w| w == b"end_header\n")
        .unwrap()
        + 11;
    let header = std::str::from_utf8(&bytes[..end]).unwrap();
    let count = |element: &str| -> usize {
        header
            .lines()
            .find_map(|l| l.strip_prefix(&format!("element {element} ")))
            .unwrap()
            .parse()
            .unwrap()
    };
    let (vertices, faces) = (count("vertex"), count("face"));
    // The cornell box has 32 triangles; subdivided to about a voxel there are far more.
    assert!(faces > 32 * 10, "{faces}");
    assert_eq!(bytes.len() - end, vertices * (9 * 4 + 3) + faces * 13);
    let body = &bytes[end..];
    for k in 0..vertices {
        let floats = f32s(&body[k * 39..k * 39 + 36]);
        assert!(
            floats.iter().all(|f| f.is_finite()),
            "vertex {k}: {floats:?}"
        );
    }

    let dir = solve(&["-o", "v.vox", "--baked-mesh", "mesh.glb", "-q"]);
    assert_eq!(files(dir.path()), ["mesh.glb", "v.vox"]);
    let (positions, _) = read_gltf(&dir.path().join("mesh.glb"));
    assert_eq!(positions.len(), vertices);
}

/// Exit code 2, one `error:` line naming `expect`, and nothing written.
fn assert_refused(args: &[&str], expect: &str) {
    let dir = TempDir::new().unwrap();
    std::fs::write(dir.path().join("file"), b"x").unwrap();
    let mut all = vec!["solve"];
    all.extend(LOW);
    all.extend(args);
    let out = voxrad(dir.path(), &all);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert!(
        err.starts_with("error: ") && err.contains(expect),
        "{args:?}: {expect:?} not in {err}"
    );
    assert_eq!(files(dir.path()), ["file"], "{args:?}: something written");
}

#[test]
fn bad_export_paths_fail_before_any_work() {
    assert_refused(&["-o", "out.obj"], "out.obj: unknown output format");
    assert_refused(&["-o", "noext"], "use .ply, .vox, .glb or .gltf");
    assert_refused(&["-o", "out.vox", "--ascii"], "--ascii");
    assert_refused(
        &["--baked-mesh", "m.vox"],
        "m.vox: unknown baked mesh format",
    );
    assert_refused(&["--baked-mesh", "gone/m.ply"], "gone");
    assert_refused(&["--npy", "file"], "not a directory");
    assert_refused(&["--npy", "gone/arrays"], "gone");
    assert_refused(
        &["--probes", "file", "--probes-out", "v.json"],
        "file: expected value",
    );
    assert_refused(
        &["--probes", "gone.json", "--probes-out", "v.json"],
        "gone.json",
    );
    assert_refused(&["--probes", "file"], "--probes-out");
}

#[test]
fn probes_read_the_surfaces_at_their_points() {
    let dir = TempDir::new().unwrap();
    // The Cornell box in millimetres: the floor's centre, the tall block's top, a point in
    // the air, and the floor read from below (its unlit back).
    let probes = r#"[
        {"name": "floor", "point": [278, 0, 280], "normal": [0, 1, 0]},
        {"name": "tall block top", "point": [350, 330, 350], "normal": [0, 1, 0]},
        {"name": "air", "point": [278, 300, 280], "normal": [0, 1, 0]},
        {"point": [278, 0, 280], "normal": [0, -1, 0]}
    ]"#;
    std::fs::write(dir.path().join("p.json"), probes).unwrap();
    let mut args = vec!["solve"];
    args.extend(LOW);
    args.extend(["--probes", "p.json", "--probes-out", "v.json"]);
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    assert!(
        stderr(&out).contains("v.json: 2 of 4 probes found no surface"),
        "{}",
        stderr(&out)
    );
    let text = std::fs::read_to_string(dir.path().join("v.json")).unwrap();
    let values: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rows = values.as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let b = |k: usize| {
        rows[k]["radiosity"]
            .as_array()
            .map(|a| a[0].as_f64().unwrap())
    };
    let (floor, top) = (b(0).unwrap(), b(1).unwrap());
    // The block's top is nearer the lamp than the floor and unshadowed.
    assert!(floor > 0.0 && top > floor, "floor {floor}, block top {top}");
    assert!(rows[0]["irradiance"][0].as_f64().unwrap() > floor);
    assert_eq!((b(2), b(3)), (None, None));
    assert_eq!(rows[1]["name"], "tall block top");
    assert_eq!(rows[3]["name"], "probe 3");
}

/// A real scanned mesh (curved, finely cut, noisy normals): every baked vertex finds
/// voxels of its surface, and the side facing the light is brighter than the far side.
#[test]
fn baked_bunny_from_shared_data() {
    let bunny = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/meshes/stanford-bunny.obj");
    if !bunny.is_file() {
        println!("skipped: {} is absent", bunny.display());
        return;
    }
    let dir = TempDir::new().unwrap();
    // The bunny spans about x -0.09..0.06, y 0.03..0.19; an emitter above it, facing down.
    let toml = format!(
        r#"
[[materials]]
name = "white"
reflectance = [0.7, 0.7, 0.7]

[[materials]]
name = "light"
reflectance = [0.0, 0.0, 0.0]
emission = [10.0, 10.0, 10.0]

[[objects]]
type = "mesh"
path = "{}"
material = "white"

[[objects]]
type = "quad"
material = "light"
vertices = [[-0.1, 0.25, -0.1], [0.1, 0.25, -0.1], [0.1, 0.25, 0.1], [-0.1, 0.25, 0.1]]
"#,
        bunny.display()
    );
    std::fs::write(dir.path().join("bunny.toml"), toml).unwrap();
    let out = voxrad(
        dir.path(),
        &[
            "solve",
            "bunny.toml",
            "--resolution",
            "48",
            "--directions",
            "200",
            "--bounces",
            "1",
            "-o",
            "b.ply",
            "--baked-mesh",
            "m.glb",
        ],
    );
    assert_ok(&out);
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
    let (doc, buffers, _) = gltf::import(dir.path().join("m.glb")).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let normals: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
    let colours: Vec<[f32; 3]> = reader.read_colors(0).unwrap().into_rgb_f32().collect();
    // The emitter (y = 0.25) is baked too: saturated white.
    let light: Vec<usize> = (0..positions.len())
        .filter(|&k| positions[k][1] > 0.2)
        .collect();
    assert!(!light.is_empty() && light.iter().all(|&k| colours[k] == [1.0; 3]));
    // The bunny, welded: far fewer vertices than three per triangle (69 451 triangles).
    let body = positions.len() - light.len();
    assert!(body < 69_451, "{body}");
    let mean = |up: bool| {
        let sel: Vec<f32> = (0..normals.len())
            .filter(|&k| positions[k][1] < 0.2)
            .filter(|&k| {
                if up {
                    normals[k][1] > 0.7
                } else {
                    normals[k][1] < -0.7
                }
            })
            .map(|k| colours[k].iter().sum())
            .collect();
        sel.iter().sum::<f32>() / sel.len() as f32
    };
    let (top, bottom) = (mean(true), mean(false));
    assert!(top > 2.0 * bottom, "top {top}, bottom {bottom}");
}
