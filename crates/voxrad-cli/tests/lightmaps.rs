//! End-to-end tests of `voxrad solve --lightmap`: the textures read back and checked
//! against the physics (a floor under a uniform sky), against the probes at the same
//! points (the Cornell box on a generated atlas), the gutters, the GLB that shows them,
//! and the bad inputs.

use std::path::Path;

use tempfile::TempDir;

mod common;
use common::{assert_ok, files, stderr, voxrad};

/// A 1 x 1 floor facing up, its texture coordinates the middle of the map (0.1 to 0.9
/// both ways), and a cube below it without any, which hides none of the floor's sky.
const FLOOR_OBJ: &str = "mtllib floor.mtl
v 0 0 0
v 1 0 0
v 1 0 1
v 0 0 1
vt 0.1 0.1
vt 0.9 0.1
vt 0.9 0.9
vt 0.1 0.9
usemtl grey
f 1/1 4/4 3/3 2/2
";
const FLOOR_MTL: &str = "newmtl grey\nKd 0.5 0.5 0.5\n";
const CUBE_OBJ: &str = "v 0.4 -0.6 0.4
v 0.6 -0.6 0.4
v 0.6 -0.4 0.4
v 0.4 -0.4 0.4
v 0.4 -0.6 0.6
v 0.6 -0.6 0.6
v 0.6 -0.4 0.6
v 0.4 -0.4 0.6
f 1 4 3 2
f 5 6 7 8
f 1 2 6 5
f 4 8 7 3
f 1 5 8 4
f 2 3 7 6
";
const SKY_SCENE: &str = r#"
[voxels]
resolution = 40

[solver]
directions = 600
bounces = 2

[sky]
radiance = [1, 1, 1]

[[materials]]
name = "white"
reflectance = [0.6, 0.6, 0.6]

[[objects]]
type = "mesh"
path = "floor.obj"

[[objects]]
type = "mesh"
path = "cube.obj"
material = "white"
"#;

/// A folder holding the sky scene and its meshes.
fn sky_scene() -> TempDir {
    let dir = TempDir::new().unwrap();
    for (name, text) in [
        ("floor.obj", FLOOR_OBJ),
        ("floor.mtl", FLOOR_MTL),
        ("cube.obj", CUBE_OBJ),
        ("sky.toml", SKY_SCENE),
    ] {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    dir
}

/// An EXR's size and RGB texels, row-major from the top.
fn read_exr(path: &Path) -> (usize, usize, Vec<[f32; 3]>) {
    use exr::prelude::*;
    let image = read_first_rgba_layer_from_file(
        path,
        |size, _| {
            (
                size.width(),
                vec![[0.0f32; 3]; size.width() * size.height()],
            )
        },
        |(w, texels), pos, (r, g, b, _): (f32, f32, f32, f32)| {
            texels[pos.y() * *w + pos.x()] = [r, g, b];
        },
    )
    .unwrap();
    let size = image.layer_data.size;
    let (_, texels) = image.layer_data.channel_data.pixels;
    (size.width(), size.height(), texels)
}

/// One part of the lightmaps' GLB: its triangles' corners and lightmap coordinates, and
/// the stem of its texture files.
struct Part {
    stem: String,
    triangles: Vec<Corners>,
}

/// A triangle's corners: positions and lightmap coordinates.
type Corners = ([[f32; 3]; 3], [[f32; 2]; 3]);

fn read_glb(path: &Path) -> Vec<Part> {
    let gltf = gltf::Gltf::open(path).unwrap();
    let blob = gltf.blob.clone().unwrap();
    let mut parts = Vec::new();
    for mesh in gltf.document.meshes() {
        for prim in mesh.primitives() {
            let material = prim.material();
            let texture = material.emissive_texture().expect("an emissive lightmap");
            assert_eq!(texture.tex_coord(), 0);
            let uri = match texture.texture().source().source() {
                gltf::image::Source::Uri { uri, .. } => uri.to_string(),
                other => panic!("lightmap not referenced by URI: {other:?}"),
            };
            let reader = prim.reader(|_| Some(&blob));
            let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
            let uvs: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
            let second: Vec<[f32; 2]> = reader.read_tex_coords(1).unwrap().into_f32().collect();
            assert_eq!(second, uvs, "TEXCOORD_1 repeats the lightmap coordinates");
            let indices: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
            let triangles = indices
                .chunks_exact(3)
                .map(|c| {
                    let k = [c[0], c[1], c[2]].map(|i| i as usize);
                    (k.map(|i| positions[i]), k.map(|i| uvs[i]))
                })
                .collect();
            parts.push(Part {
                stem: uri.strip_suffix(".png").unwrap().to_string(),
                triangles,
            });
        }
    }
    parts
}

/// Barycentric weights of `p` in the triangle `t` (2D).
fn barycentric(p: [f64; 2], t: [[f32; 2]; 3]) -> [f64; 3] {
    let [a, b, c] = t.map(|q| [f64::from(q[0]), f64::from(q[1])]);
    let cross = |o: [f64; 2], u: [f64; 2], v: [f64; 2]| {
        (u[0] - o[0]) * (v[1] - o[1]) - (u[1] - o[1]) * (v[0] - o[0])
    };
    let area = cross(a, b, c);
    let wa = cross(p, b, c) / area;
    let wb = cross(p, c, a) / area;
    [wa, wb, 1.0 - wa - wb]
}

/// Texels whose centres lie inside `uv` (a `w` x `h` map) by at least `margin` in every
/// barycentric weight, with those weights.
fn texels_inside(uv: [[f32; 2]; 3], w: usize, h: usize, margin: f64) -> Vec<(usize, [f64; 3])> {
    let xs = uv.map(|q| f64::from(q[0]) * w as f64);
    let ys = uv.map(|q| f64::from(q[1]) * h as f64);
    let lo = |v: [f64; 3]| {
        v.iter()
            .copied()
            .fold(f64::INFINITY, f64::min)
            .floor()
            .max(0.0)
    };
    let hi = |v: [f64; 3], n: usize| v.iter().copied().fold(0.0, f64::max).ceil().min(n as f64);
    let mut out = Vec::new();
    for y in lo(ys) as usize..hi(ys, h) as usize {
        for x in lo(xs) as usize..hi(xs, w) as usize {
            let centre = [(x as f64 + 0.5) / w as f64, (y as f64 + 0.5) / h as f64];
            let weights = barycentric(centre, uv);
            if weights.iter().all(|&l| l > margin) {
                out.push((y * w + x, weights));
            }
        }
    }
    out
}

/// Every texel whose centre lies on a triangle of `part` holds light: no hole in an
/// island's footprint.
fn assert_islands_filled(part: &Part, w: usize, h: usize, texels: &[[f32; 3]]) {
    let mut checked = 0;
    for (_, uv) in &part.triangles {
        for (k, _) in texels_inside(*uv, w, h, 0.0) {
            assert!(
                texels[k].iter().all(|&c| c > 0.0 && c.is_finite()),
                "{}: texel {k} inside an island is {:?}",
                part.stem,
                texels[k]
            );
            checked += 1;
        }
    }
    assert!(checked > 0, "{}: no texel on any triangle", part.stem);
}

/// A uniform sky of radiance 1 over an open floor: irradiance π and radiosity ρπ on its
/// upper side, wherever its island lies in the map, and the gutter around the island as
/// bright, so that bilinear filtering at its edge shows no seam.
#[test]
fn a_floor_under_a_uniform_sky_bakes_pi() {
    let dir = sky_scene();
    let out = voxrad(
        dir.path(),
        &[
            "solve",
            "sky.toml",
            "-o",
            "sky.ply",
            "--lightmap",
            "maps",
            "--lightmap-size",
            "64",
            "--lightmap-quantity",
            "irradiance",
            "-q",
        ],
    );
    assert_ok(&out);
    let maps = dir.path().join("maps");
    assert_eq!(
        files(&maps),
        [
            "cube.exr",
            "cube.png",
            "floor.exr",
            "floor.png",
            "lightmaps.glb"
        ]
    );
    let (w, h, texels) = read_exr(&maps.join("floor.exr"));
    assert_eq!((w, h), (64, 64));
    let pi = std::f32::consts::PI;
    // The island spans texels 6.4 to 57.6 both ways: texels touching it are read on it,
    // and the three rings around them copy their light.
    for y in 0..h {
        for x in 0..w {
            let t = texels[y * w + x];
            let beyond = [x, y]
                .map(|c| {
                    let c = c as f64 + 0.5;
                    (6.4 - c).max(c - 57.6)
                })
                .into_iter()
                .fold(f64::NEG_INFINITY, f64::max);
            if beyond > 3.5 {
                assert_eq!(t, [0.0; 3], "({x}, {y}) beyond the gutter");
            } else {
                for c in t {
                    assert!((c - pi).abs() < 0.03 * pi, "({x}, {y}): {t:?}, not pi");
                }
            }
        }
    }
    // The PNG is the same map in display colours: lit where the EXR is.
    let png = image::open(maps.join("floor.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (64, 64));
    assert!(
        png.get_pixel(10, 10).0[0] > 100,
        "{:?}",
        png.get_pixel(10, 10)
    );
    assert_eq!(png.get_pixel(1, 1).0, [0, 0, 0]);

    // The cube had no coordinates: it got a generated atlas, every face filled.
    let parts = read_glb(&maps.join("lightmaps.glb"));
    assert_eq!(parts.len(), 2);
    for part in &parts {
        let (w, h, texels) = read_exr(&maps.join(format!("{}.exr", part.stem)));
        assert_islands_filled(part, w, h, &texels);
        for (_, uv) in &part.triangles {
            assert!(
                uv.iter().flatten().all(|c| (0.0..=1.0).contains(c)),
                "{uv:?}"
            );
        }
    }
    let cube = parts.iter().find(|p| p.stem == "cube").unwrap();
    assert_eq!(cube.triangles.len(), 12);
    // The cube's bottom sees only sky: irradiance π there too.
    let (w, h, texels) = read_exr(&maps.join("cube.exr"));
    assert!(w <= 64 && h <= 64, "{w} x {h}");
    let bottom = (cube.triangles.iter())
        .filter(|(p, _)| p.iter().all(|q| (q[1] + 0.6).abs() < 1e-6))
        .flat_map(|(_, uv)| texels_inside(*uv, w, h, 0.05))
        .collect::<Vec<_>>();
    assert!(!bottom.is_empty());
    for (k, _) in bottom {
        assert!(
            (texels[k][0] - pi).abs() < 0.05 * pi,
            "cube bottom: {:?}",
            texels[k]
        );
    }
}

/// `voxrad solve SCENE -q extra...` in `dir`, which must succeed.
fn solve_in(dir: &Path, scene: &str, extra: &[&str]) {
    let mut args = vec!["solve", scene, "-q"];
    args.extend(extra);
    assert_ok(&voxrad(dir, &args));
}

/// The OBJ Cornell box (no texture coordinates: every part on a generated atlas): each
/// lightmap, read at the centre of a texel, equals the probe at the same surface point
/// within 2 %, and two runs give the same atlas.
#[test]
fn cornell_obj_lightmaps_equal_its_probes() {
    let obj = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/cornell-box/CornellBox-Original.obj");
    if !obj.is_file() {
        println!("skipped: {} is absent", obj.display());
        return;
    }
    let dir = TempDir::new().unwrap();
    let scene = format!(
        "[voxels]\nresolution = 40\n[solver]\ndirections = 300\nbounces = 3\n\
         [[objects]]\ntype = \"mesh\"\npath = \"{}\"\n",
        obj.display()
    );
    std::fs::write(dir.path().join("box.toml"), scene).unwrap();
    let lightmap = [
        "--lightmap",
        "maps",
        "--lightmap-size",
        "64",
        "--shadow-rays",
        "256",
    ];
    let mut first = vec!["-o", "first.ply"];
    first.extend(lightmap);
    solve_in(dir.path(), "box.toml", &first);
    let maps = dir.path().join("maps");
    let parts = read_glb(&maps.join("lightmaps.glb"));
    assert_eq!(parts.len(), 8, "one part per material");

    // Probes at texel centres well inside triangles, a few per part.
    let mut probes = Vec::new();
    let mut expected: Vec<(String, usize)> = Vec::new();
    for part in &parts {
        let (w, h, _) = read_exr(&maps.join(format!("{}.exr", part.stem)));
        for (corners, uv) in &part.triangles {
            let e1: [f64; 3] = std::array::from_fn(|c| f64::from(corners[1][c] - corners[0][c]));
            let e2: [f64; 3] = std::array::from_fn(|c| f64::from(corners[2][c] - corners[0][c]));
            let n = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            let inside = texels_inside(*uv, w, h, 0.1);
            for &(k, weights) in inside.iter().step_by(inside.len().div_ceil(3).max(1)) {
                let point: [f64; 3] = std::array::from_fn(|c| {
                    (0..3).map(|i| weights[i] * f64::from(corners[i][c])).sum()
                });
                probes.push(serde_json::json!({"point": point, "normal": n}));
                expected.push((part.stem.clone(), k));
            }
        }
    }
    assert!(probes.len() > 30, "{} probes", probes.len());
    std::fs::write(
        dir.path().join("probes.json"),
        serde_json::to_string(&probes).unwrap(),
    )
    .unwrap();
    let before: Vec<Vec<u8>> = (parts.iter())
        .map(|p| std::fs::read(maps.join(format!("{}.exr", p.stem))).unwrap())
        .collect();
    let mut second = vec!["-o", "second.ply", "--probes", "probes.json"];
    second.extend(["--probes-out", "values.json"]);
    second.extend(lightmap);
    solve_in(dir.path(), "box.toml", &second);
    // The same scene and settings: the same atlas and texels, bit for bit.
    for (p, bytes) in parts.iter().zip(&before) {
        let again = std::fs::read(maps.join(format!("{}.exr", p.stem))).unwrap();
        assert!(
            &again == bytes,
            "{}: a second run baked other texels",
            p.stem
        );
    }
    let values: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("values.json")).unwrap())
            .unwrap();
    let values = values.as_array().unwrap();
    let mut worst = 0.0f64;
    for ((stem, k), value) in expected.iter().zip(values) {
        let (_, _, texels) = read_exr(&maps.join(format!("{stem}.exr")));
        let probe: Vec<f64> = (value["radiosity"].as_array())
            .unwrap_or_else(|| panic!("{stem}: probe at texel {k} found no surface"))
            .iter()
            .map(|c| c.as_f64().unwrap())
            .collect();
        let texel = texels[*k];
        for c in 0..3 {
            let (t, p) = (f64::from(texel[c]), probe[c]);
            // Relative, with a floor for the darkest channels (a red wall's blue); under
            // the boxes, where no light reaches, both are 0.
            let scale = 0.05 * probe.iter().copied().fold(0.0, f64::max);
            let error = (t - p).abs() / p.abs().max(scale).max(1e-3);
            worst = worst.max(error);
            assert!(
                error < 0.02,
                "{stem} texel {k}: {texel:?} vs probe {probe:?}"
            );
        }
    }
    println!(
        "{} probes, worst relative difference {worst:.4}",
        values.len()
    );
}

/// Exit code 2, one `error:` line naming `expect`, and nothing written.
fn assert_refused(dir: &Path, args: &[&str], expect: &str) {
    let before = files(dir);
    let out = voxrad(dir, args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    assert!(
        err.starts_with("error: ") && err.contains(expect),
        "{args:?}: {expect:?} not in {err}"
    );
    assert_eq!(files(dir), before, "{args:?}: something written");
}

#[test]
fn bad_lightmap_requests_are_refused_before_any_work() {
    let dir = sky_scene();
    std::fs::write(dir.path().join("file"), b"x").unwrap();
    let solve = |extra: &[&'static str]| {
        let mut args = vec!["solve", "sky.toml", "-o", "out.ply"];
        args.extend(extra);
        args
    };
    let d = dir.path();
    assert_refused(
        d,
        &solve(&["--lightmap", "m", "--lightmap-size", "8"]),
        "16..=8192",
    );
    assert_refused(
        d,
        &solve(&["--lightmap", "m", "--lightmap-size", "9000"]),
        "--lightmap-size",
    );
    assert_refused(
        d,
        &solve(&["--lightmap", "m", "--lightmap-size", "x"]),
        "--lightmap-size",
    );
    assert_refused(d, &solve(&["--lightmap-size", "64"]), "--lightmap");
    assert_refused(
        d,
        &solve(&["--lightmap", "m", "--lightmap-quantity", "x"]),
        "radiosity",
    );
    assert_refused(d, &solve(&["--lightmap", "file"]), "not a directory");
    assert_refused(d, &solve(&["--lightmap", "gone/m"]), "gone");
    // A scene of quads and boxes has no mesh to lay a lightmap on.
    assert_refused(
        d,
        &["solve", "cornell", "-o", "out.ply", "--lightmap", "m"],
        "no mesh objects",
    );
}

/// A lightmap already in the folder that cannot be replaced (a directory where the EXR
/// goes) fails the run after the solve, and takes back the outputs it wrote.
#[test]
fn a_failed_lightmap_write_leaves_no_outputs() {
    let dir = sky_scene();
    std::fs::create_dir_all(dir.path().join("maps/cube.exr")).unwrap();
    let out = voxrad(
        dir.path(),
        &[
            "solve",
            "sky.toml",
            "-o",
            "out.ply",
            "--lightmap",
            "maps",
            "--lightmap-size",
            "16",
        ],
    );
    assert_ne!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(stderr(&out).lines().count(), 1, "{}", stderr(&out));
    assert!(!dir.path().join("out.ply").exists());
    assert_eq!(files(&dir.path().join("maps")), ["cube.exr"]);
}

/// The Khronos glTF validator passes the lightmaps' GLB with no errors and no warnings.
/// It runs where `scripts/gltf-validator` has its npm package installed (`npm ci` there;
/// `.ci/run` does it) and is skipped otherwise, saying so, unless
/// `VOXRAD_REQUIRE_GLTF_VALIDATOR=1` (as in CI) makes that a failure.
#[test]
fn the_lightmap_glb_validates() {
    let validator = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scripts/gltf-validator");
    if !validator.join("node_modules/gltf-validator").is_dir() {
        let why = "scripts/gltf-validator/node_modules is missing (npm ci there)";
        if std::env::var("VOXRAD_REQUIRE_GLTF_VALIDATOR").is_ok_and(|v| v == "1") {
            panic!("VOXRAD_REQUIRE_GLTF_VALIDATOR=1 but {why}");
        }
        println!("skipped: {why}");
        return;
    }
    let dir = sky_scene();
    let args = ["solve", "sky.toml", "-o", "out.ply", "--lightmap", "maps"];
    assert_ok(&voxrad(dir.path(), &args));
    let script = r#"
const fs = require('fs'), path = require('path');
const validator = require(path.join(process.argv[1], 'node_modules', 'gltf-validator'));
const file = process.argv[2];
validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: path.basename(file),
    externalResourceFunction: (uri) => new Promise((ok, fail) => {
        fs.readFile(path.join(path.dirname(file), decodeURIComponent(uri)),
            (err, data) => err ? fail(err.toString()) : ok(new Uint8Array(data)));
    }),
}).then((report) => {
    console.log(JSON.stringify(report.issues));
    process.exit(report.issues.numErrors + report.issues.numWarnings > 0 ? 1 : 0);
}, (err) => { console.error(err); process.exit(2); });
"#;
    let out = std::process::Command::new("node")
        .arg("-e")
        .arg(script)
        .arg(&validator)
        .arg(dir.path().join("maps/lightmaps.glb"))
        .output()
        .expect("cannot run node");
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
