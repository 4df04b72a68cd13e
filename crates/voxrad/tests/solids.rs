//! Voxel inputs: MagicaVoxel files and labelled volumes as solids, their surfaces on the
//! voxel grid, and what the solver makes of them (no leaks, energy balance).

mod common;

use std::path::{Path, PathBuf};

use common::run;
use dot_vox::{Dict, DotVoxData, Frame, Model, SceneNode, ShapeModel, Size, Voxel};
use glam::DVec3;
use voxrad::scene::Scene;
use voxrad::scene::solid::Solid;
use voxrad::voxels::estimate::estimate_voxels;
use voxrad::voxels::voxelize::voxelize;

fn data_dir() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/vox");
    if dir.is_dir() {
        Some(dir)
    } else {
        println!("skipped: {} is absent", dir.display());
        None
    }
}

/// A hollow box: `n^3` cells, walls `wall` thick; the wall's cavity-side layer is label 2.
fn hollow_box(n: u32, wall: u32, origin: DVec3, materials: Vec<u32>) -> Solid {
    let mut labels = Vec::new();
    let inside = |c: u32, w: u32| c >= w && c < n - w;
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let l = if [x, y, z].iter().all(|&c| inside(c, wall)) {
                    0
                } else if [x, y, z].iter().all(|&c| inside(c, wall - 1)) {
                    2
                } else {
                    1
                };
                labels.push(l);
            }
        }
    }
    Solid {
        origin,
        voxel_size: 0.25,
        dims: [n; 3],
        labels,
        materials,
    }
}

#[test]
fn hollow_emitting_box_leaks_nothing() {
    let mut s = Scene::new("hollow box");
    let grey = s.add_material("grey", [0.5; 3], [0.0; 3]);
    let light = s.add_material("light", [0.5; 3], [3.0; 3]);
    let floor = s.add_material("floor", [0.5; 3], [0.0; 3]);
    // The box floats over a floor quad (triangles, merged into the same grid), which
    // would see any light leaking through the walls.
    s.solids.push(hollow_box(
        16,
        3,
        DVec3::new(0.0, 0.0, 1.0),
        vec![u32::MAX, grey, light],
    ));
    s.add_quad(
        [
            DVec3::new(-2.0, -2.0, 0.0),
            DVec3::new(6.0, -2.0, 0.0),
            DVec3::new(6.0, 6.0, 0.0),
            DVec3::new(-2.0, 6.0, 0.0),
        ],
        floor,
        false,
    );
    let native = s.native_resolution().expect("one lattice");
    assert_eq!(native, 32);
    let (vs, sol) = run(&s, native, 800, 6);
    assert!((vs.grid().voxel_size - 0.25).abs() < 1e-12);
    let (mut lit_inside, mut outer, mut floors) = (0, 0, 0);
    for (i, v) in vs.voxels().iter().enumerate() {
        let m = v.material.front();
        if m == light {
            lit_inside += 1;
            assert_eq!(
                sol.escape()[2 * i],
                0.0,
                "cavity voxel {:?} sees out",
                v.pos
            );
        } else if m == grey {
            outer += 1;
            assert_eq!(
                sol.radiosity()[2 * i],
                [0.0; 3],
                "outer voxel {:?} is lit",
                v.pos
            );
            assert_eq!(
                sol.irradiance()[2 * i],
                [0.0; 3],
                "outer voxel {:?} is lit",
                v.pos
            );
        } else {
            assert_eq!(m, floor);
            floors += 1;
            for s in 0..2 {
                assert_eq!(
                    sol.irradiance()[2 * i + s],
                    [0.0; 3],
                    "floor {:?} is lit",
                    v.pos
                );
            }
        }
    }
    println!(
        "hollow box: {lit_inside} cavity voxels, {outer} outer voxels and {floors} floor \
         voxels; every outer and floor voxel receives exactly 0"
    );
    assert!(lit_inside > 0 && outer > 0 && floors > 0);
    // Inside, the light is absorbed: nothing escapes.
    let pb = sol.power_balance(&vs);
    println!(
        "hollow box: emitted {:.3}, absorbed {:.3}, escaped {:.3e}",
        pb.emitted[0], pb.absorbed[0], pb.escaped[0]
    );
    assert_eq!(pb.escaped[0], 0.0);
}

#[test]
fn sphere_lit_from_outside_balances_its_energy() {
    let mut s = Scene::new("sphere");
    let white = s.add_material("white", [0.7; 3], [0.0; 3]);
    let light = s.add_material("light", [0.0; 3], [1.0; 3]);
    let (n, r) = (24u32, 10.0);
    let mut labels = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = DVec3::new(x as f64, y as f64, z as f64) + 0.5 - n as f64 / 2.0;
                labels.push(u16::from(p.length() <= r));
            }
        }
    }
    s.solids.push(Solid {
        origin: DVec3::ZERO,
        voxel_size: 1.0,
        dims: [n; 3],
        labels,
        materials: vec![u32::MAX, white],
    });
    // An emitting quad above, facing down.
    s.add_quad(
        [
            DVec3::new(4.0, 4.0, 30.0),
            DVec3::new(4.0, 20.0, 30.0),
            DVec3::new(20.0, 20.0, 30.0),
            DVec3::new(20.0, 4.0, 30.0),
        ],
        light,
        false,
    );
    let native = s.native_resolution().unwrap();
    let (vs, sol) = run(&s, native, 2000, 4);
    let pb = sol.power_balance(&vs);
    let out = pb.absorbed[0] + pb.escaped[0];
    println!(
        "lit sphere: emitted {:.2}, absorbed {:.2} + escaped {:.2} = {:.2} ({:+.2} %)",
        pb.emitted[0],
        pb.absorbed[0],
        pb.escaped[0],
        out,
        100.0 * (out / pb.emitted[0] - 1.0)
    );
    assert!((out / pb.emitted[0] - 1.0).abs() < 0.05);
    // Top lit, bottom dark (nothing below it to bounce light up).
    let (mut top, mut bottom) = (0.0f32, 0.0f32);
    for (i, v) in vs.voxels().iter().enumerate() {
        if v.material.front() != white {
            continue;
        }
        if v.normal.z > 0.9 {
            top = top.max(sol.irradiance()[2 * i][0]);
        }
        if v.normal.z < -0.5 {
            bottom = bottom.max(sol.irradiance()[2 * i][0]);
        }
    }
    assert!(top > 0.0 && bottom == 0.0, "top {top}, bottom {bottom}");
}

#[test]
fn every_shared_vox_file_loads_and_voxelises() {
    let Some(dir) = data_dir() else { return };
    let mut names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "vox"))
        .collect();
    names.sort();
    assert!(!names.is_empty());
    for path in names {
        let bytes = std::fs::read(&path).unwrap();
        let v = voxrad::scene::input::vox::parse(&bytes, &path.display().to_string()).unwrap();
        let filled = v.labels.iter().filter(|&&l| l != 0).count();
        let text = format!(
            "[[objects]]\ntype = \"vox\"\npath = {:?}\nvoxel_size = 0.1\n",
            path.display().to_string()
        );
        let scene = Scene::from_toml_str(&text, Path::new("scene.toml")).unwrap();
        let res = scene.settings.resolution;
        assert_eq!(Some(res), scene.native_resolution());
        let guess = estimate_voxels(&scene, res).unwrap();
        let vs = voxelize(&scene, res).unwrap();
        println!(
            "{}: {:?} cells, {filled} filled, {} surface voxels (estimate {guess}), \
             {} materials",
            path.file_name().unwrap().to_string_lossy(),
            v.dims,
            vs.voxels().len(),
            scene.materials.len()
        );
        assert_eq!(guess, vs.voxels().len() as u64);
        assert!(!vs.voxels().is_empty());
        assert!(
            vs.voxels()
                .iter()
                .all(|v| v.area[0].is_finite() && v.normal.is_normalized())
        );
    }
}

fn cube(n: u8, i: u8) -> Model {
    let mut voxels = Vec::new();
    for x in 0..n {
        for y in 0..n {
            for z in 0..n {
                voxels.push(Voxel { x, y, z, i });
            }
        }
    }
    Model {
        size: Size {
            x: n as u32,
            y: n as u32,
            z: n as u32,
        },
        voxels,
    }
}

fn dict(pairs: &[(&str, &str)]) -> Dict {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

fn transform(child: u32, frame: &[(&str, &str)], attributes: &[(&str, &str)]) -> SceneNode {
    SceneNode::Transform {
        attributes: dict(attributes),
        frames: vec![Frame::new(dict(frame))],
        child,
        layer_id: u32::MAX,
    }
}

fn shape(model: u32) -> SceneNode {
    SceneNode::Shape {
        attributes: Dict::new(),
        models: vec![ShapeModel {
            model_id: model,
            attributes: Dict::new(),
        }],
    }
}

#[test]
fn scene_graph_places_rotates_and_hides_models() {
    let rod = Model {
        size: Size { x: 3, y: 1, z: 1 },
        voxels: (0..3)
            .map(|x| Voxel {
                x,
                y: 0,
                z: 0,
                i: 4,
            })
            .collect(),
    };
    let mut palette = dot_vox::DEFAULT_PALETTE.to_vec();
    palette[4] = dot_vox::Color {
        r: 255,
        g: 0,
        b: 0,
        a: 255,
    };
    let data = DotVoxData {
        version: 150,
        index_map: dot_vox::DEFAULT_INDEX_MAP.to_vec(),
        models: vec![cube(2, 0), rod],
        palette,
        materials: Vec::new(),
        scenes: vec![
            transform(1, &[], &[]),
            SceneNode::Group {
                attributes: Dict::new(),
                children: vec![2, 4, 6],
            },
            // The cube's centre cell (1, 1, 1) at (10, 0, 0).
            transform(3, &[("_t", "10 0 0")], &[]),
            shape(0),
            // The rod, x and y swapped, its centre cell (1, 0, 0) at (0, 0, 5).
            transform(5, &[("_t", "0 0 5"), ("_r", "1")], &[]),
            shape(1),
            // A hidden copy of the cube far away.
            transform(7, &[("_t", "300 300 300")], &[("_hidden", "1")]),
            shape(0),
        ],
        layers: Vec::new(),
    };
    let mut bytes = Vec::new();
    data.write_vox(&mut bytes).unwrap();
    let v = voxrad::scene::input::vox::parse(&bytes, "graph.vox").unwrap();
    assert_eq!(v.min, [0, -1, -1]);
    assert_eq!(v.dims, [11, 3, 7]);
    let at = |p: [i64; 3]| {
        let q = [0, 1, 2].map(|a| (p[a] - v.min[a]) as usize);
        v.labels[(q[2] * 3 + q[1]) * 11 + q[0]]
    };
    for p in [[9, -1, -1], [10, 0, 0], [9, 0, -1]] {
        assert_eq!(at(p), 1, "cube cell {p:?}");
    }
    for y in -1..=1 {
        assert_eq!(at([0, y, 5]), 5, "rod cell y = {y}");
    }
    assert_eq!(v.labels.iter().filter(|&&l| l != 0).count(), 8 + 3);
    assert_eq!(v.colours[5], [255, 0, 0, 255]);
}

/// A .vox file of the given chunks inside MAIN.
fn vox_bytes(chunks: &[(&[u8; 4], Vec<u8>)]) -> Vec<u8> {
    let mut children = Vec::new();
    for (id, content) in chunks {
        children.extend(*id);
        children.extend((content.len() as u32).to_le_bytes());
        children.extend(0u32.to_le_bytes());
        children.extend(content);
    }
    let mut out = b"VOX ".to_vec();
    out.extend(150u32.to_le_bytes());
    out.extend(b"MAIN");
    out.extend(0u32.to_le_bytes());
    out.extend((children.len() as u32).to_le_bytes());
    out.extend(children);
    out
}

fn words(w: &[u32]) -> Vec<u8> {
    w.iter().flat_map(|x| x.to_le_bytes()).collect()
}

#[test]
fn hostile_vox_files_are_refused_with_one_line() {
    let mut xyzi = words(&[1 << 31]);
    xyzi.extend([0, 0, 0, 1]);
    let mut outside = words(&[1]);
    outside.extend([5, 0, 0, 1]);
    let mut good = words(&[1]);
    good.extend([0, 0, 0, 1]);
    let valid = vox_bytes(&[(b"SIZE", words(&[2, 2, 2])), (b"XYZI", good.clone())]);
    assert!(voxrad::scene::input::vox::parse(&valid, "ok.vox").is_ok());
    let mut lying_main = valid.clone();
    lying_main[16..20].copy_from_slice(&u32::MAX.to_le_bytes());
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        ("empty", Vec::new(), "magic"),
        (
            "garbage",
            b"VOX \x96\x00\x00\x00garbage!garbage!".to_vec(),
            "chunk",
        ),
        ("truncated", valid[..valid.len() - 3].to_vec(), "claims"),
        ("lying MAIN", lying_main, "claims"),
        (
            "2^31 voxels",
            vox_bytes(&[(b"SIZE", words(&[256, 256, 256])), (b"XYZI", xyzi)]),
            "claims 2147483648 voxels",
        ),
        (
            "2^31 size",
            vox_bytes(&[(b"SIZE", words(&[1 << 31, 1, 1])), (b"XYZI", good.clone())]),
            "each side must be 1 to 256",
        ),
        (
            "size 257",
            vox_bytes(&[(b"SIZE", words(&[257, 1, 1])), (b"XYZI", good)]),
            "each side must be 1 to 256",
        ),
        (
            "voxel outside",
            vox_bytes(&[(b"SIZE", words(&[2, 2, 2])), (b"XYZI", outside)]),
            "outside its size",
        ),
        (
            "no voxels",
            vox_bytes(&[(b"SIZE", words(&[2, 2, 2])), (b"XYZI", words(&[0]))]),
            "no visible voxels",
        ),
    ];
    for (what, bytes, needle) in cases {
        let e = voxrad::scene::input::vox::parse(&bytes, "bad.vox").unwrap_err();
        let msg = e.to_string();
        assert!(e.is_input(), "{what}: {msg}");
        assert!(
            msg.starts_with("bad.vox: ") && !msg.contains('\n'),
            "{what}: {msg}"
        );
        assert!(msg.contains(needle), "{what}: {msg:?} lacks {needle:?}");
    }
    // Every prefix of a valid file: an error or a model, never a panic.
    for k in 0..valid.len() {
        let _ = voxrad::scene::input::vox::parse(&valid[..k], "prefix.vox");
    }
}

fn write_scene(dir: &Path, body: &str) -> voxrad::Result<Scene> {
    let path = dir.join("scene.toml");
    std::fs::write(&path, body).unwrap();
    Scene::load(path.to_str().unwrap())
}

#[test]
fn volume_objects_load_and_refuse_bad_fields() {
    let dir = tempfile::tempdir().unwrap();
    // A 4 x 3 x 2 raw u8 volume: labels 1 and 2 and an unlisted 9.
    let mut raw = vec![0u8; 24];
    raw[0] = 1;
    raw[5] = 2;
    raw[23] = 9;
    std::fs::write(dir.path().join("v.raw"), &raw).unwrap();
    let head = "[[materials]]\nname = \"bone\"\nreflectance = [0.8, 0.8, 0.7]\n\
                [[materials]]\nname = \"tissue\"\nreflectance = [0.6, 0.3, 0.3]\n\
                [[objects]]\ntype = \"volume\"\npath = \"v.raw\"\n";
    let ok = format!(
        "{head}dims = [4, 3, 2]\ndtype = \"u8\"\nvoxel_size = 0.5\ntranslate = [1, 2, 3]\n\
         labels = {{ 1 = \"bone\", 2 = \"tissue\" }}\n"
    );
    let s = write_scene(dir.path(), &ok).unwrap();
    assert_eq!(s.solids.len(), 1);
    let solid = &s.solids[0];
    assert_eq!(solid.dims, [4, 3, 2]);
    assert_eq!(solid.origin, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(
        solid.labels.iter().filter(|&&l| l != 0).count(),
        2,
        "9 is unlisted"
    );
    assert_eq!(s.settings.resolution, 4);
    let vs = voxelize(&s, s.settings.resolution).unwrap();
    assert_eq!(vs.voxels().len(), 2);
    assert!(
        vs.voxels()
            .iter()
            .all(|v| v.material.back().is_none() || v.two_sided())
    );
    // With `default`, label 9 gets a material too.
    let with_default = ok.replace("2 = \"tissue\" }", "2 = \"tissue\", default = \"bone\" }");
    let s = write_scene(dir.path(), &with_default).unwrap();
    assert_eq!(s.solids[0].labels.iter().filter(|&&l| l != 0).count(), 3);
    // An explicit resolution resamples.
    let s = write_scene(dir.path(), &format!("[voxels]\nresolution = 8\n{ok}")).unwrap();
    let vs = voxelize(&s, s.settings.resolution).unwrap();
    assert!((vs.grid().voxel_size - 0.25).abs() < 1e-9);

    let bad = |text: String, needle: &str| {
        let e = write_scene(dir.path(), &text).unwrap_err();
        let msg = e.to_string();
        assert!(e.is_input(), "{msg}");
        assert!(!msg.contains('\n') && msg.contains("scene.toml:"), "{msg}");
        assert!(msg.contains(needle), "{msg:?} lacks {needle:?}");
    };
    bad(
        ok.replace("[4, 3, 2]", "[4, 3, 3]"),
        "24 data bytes, but dimensions [4, 3, 3] of u8 need 36",
    );
    bad(
        ok.replace("[4, 3, 2]", "[4000000, 3000000, 2000000]"),
        "exceed",
    );
    bad(
        ok.replace("voxel_size = 0.5", "voxel_size = nan"),
        "voxel_size: must be a finite",
    );
    bad(
        ok.replace("voxel_size = 0.5", "voxel_size = inf"),
        "voxel_size: must be a finite",
    );
    bad(
        ok.replace("voxel_size = 0.5", "voxel_size = [1, 1, 2]"),
        "voxels are cubes",
    );
    bad(
        ok.replace("[1, 2, 3]", "[1, nan, 3]"),
        "objects[0].translate",
    );
    bad(
        ok.replace("[1, 2, 3]", "[1, -inf, 3]"),
        "objects[0].translate",
    );
    // Voxels too small to place, or too large: the field is named, the limit shown short.
    bad(
        ok.replace("voxel_size = 0.5", "voxel_size = 1e-300"),
        "objects[0].voxel_size: too small",
    );
    let huge = write_scene(
        dir.path(),
        &ok.replace("voxel_size = 0.5", "voxel_size = 1e300"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        huge.contains("objects[0].voxel_size: must be a finite number > 0 and at most 1e12")
            && huge.len() < 200,
        "{huge}"
    );
    // Two keys for one label.
    for twin in ["01 = \"tissue\"", "\"+1\" = \"tissue\""] {
        bad(
            ok.replace("2 = \"tissue\"", twin),
            "label 1 is listed twice",
        );
    }
    // Resampled past the cell cap: the error names the scene file and the object.
    let s = write_scene(dir.path(), &ok).unwrap();
    let e = voxelize(&s, 4096).unwrap_err().to_string();
    assert!(
        e.contains("scene.toml: objects[0]") && e.contains("resampled to"),
        "{e}"
    );
    bad(ok.replace("\"u8\"", "\"f32\""), "unknown dtype");
    bad(
        ok.replace("\"tissue\" }", "\"skin\" }"),
        "unknown material \"skin\"",
    );
    bad(
        ok.replace("1 = \"bone\"", "0 = \"bone\""),
        "label 0 is empty",
    );
    bad(
        ok.replace("dtype = \"u8\"\n", ""),
        "both `dims` and `dtype`",
    );
    bad(ok.replace("v.raw", "missing.raw"), "cannot read");
    // An .npy whose shape lies about its data.
    let mut npy = b"\x93NUMPY\x01\x00".to_vec();
    let header = "{'descr': '|u1', 'fortran_order': False, 'shape': (1000, 1000, 1000), }\n";
    npy.extend((header.len() as u16).to_le_bytes());
    npy.extend(header.as_bytes());
    npy.extend([1u8; 8]);
    std::fs::write(dir.path().join("lie.npy"), &npy).unwrap();
    let npy_scene = format!("{head}labels = {{ 1 = \"bone\" }}\n").replace("v.raw", "lie.npy");
    bad(
        npy_scene,
        "8 data bytes, but dimensions [1000, 1000, 1000] of u8 need 1000000000",
    );
}

#[test]
fn vox_objects_take_palette_colours_or_an_override() {
    let dir = tempfile::tempdir().unwrap();
    let mut good = words(&[2]);
    good.extend([0, 0, 0, 1, 1, 0, 0, 2]);
    let bytes = vox_bytes(&[(b"SIZE", words(&[2, 1, 1])), (b"XYZI", good)]);
    std::fs::write(dir.path().join("m.vox"), &bytes).unwrap();
    let text = "[[objects]]\ntype = \"vox\"\npath = \"m.vox\"\nvoxel_size = 2\n";
    let s = write_scene(dir.path(), text).unwrap();
    assert_eq!(s.materials.len(), 2, "one material per palette entry used");
    assert!(
        s.materials
            .iter()
            .all(|m| m.reflectance.iter().all(|&r| r <= 0.99))
    );
    assert_eq!(s.solids[0].bounds().1, DVec3::new(4.0, 2.0, 2.0));
    let text = format!(
        "[[materials]]\nname = \"w\"\nreflectance = [0.5, 0.5, 0.5]\n{text}material = \"w\"\n"
    );
    let s = write_scene(dir.path(), &text).unwrap();
    assert_eq!(s.materials.len(), 1);
    std::fs::write(dir.path().join("m.vox"), &bytes[..bytes.len() - 2]).unwrap();
    let e = write_scene(dir.path(), &text).unwrap_err();
    assert!(
        e.is_input() && e.to_string().contains("m.vox: chunk"),
        "{e}"
    );
}

#[test]
fn a_solid_cubes_flat_top_receives_the_form_factor() {
    // A 16^3 cube under a wide emitter: each voxel of its flat top receives what a point
    // of the face receives from the rectangle (no self-shadowing between voxels of one
    // face, heights right).
    let mut s = Scene::new("cube");
    let white = s.add_material("white", [0.5; 3], [0.0; 3]);
    let light = s.add_material("light", [0.0; 3], [1.0; 3]);
    s.solids.push(Solid {
        origin: DVec3::ZERO,
        voxel_size: 1.0,
        dims: [16; 3],
        labels: vec![1; 16 * 16 * 16],
        materials: vec![u32::MAX, white],
    });
    s.add_quad(
        [
            DVec3::new(-12.0, -12.0, 24.0),
            DVec3::new(-12.0, 28.0, 24.0),
            DVec3::new(28.0, 28.0, 24.0),
            DVec3::new(28.0, -12.0, 24.0),
        ],
        light,
        false,
    );
    let (vs, sol) = run(&s, s.native_resolution().unwrap(), 3000, 1);
    // The point-to-parallel-rectangle form factor, summed over the four corner rectangles.
    let corner = |a: f64, b: f64, h: f64| {
        let (x, y) = (a / h, b / h);
        let (sx, sy) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
        (x / sx * (y / sx).atan() + y / sy * (x / sy).atan()) / (2.0 * std::f64::consts::PI)
    };
    let (mut top, mut worst) = (0, 0.0f64);
    for (i, v) in vs.voxels().iter().enumerate() {
        if v.material.front() != white || v.normal.z != 1.0 {
            continue;
        }
        top += 1;
        let c = vs.grid().center(v.pos);
        let h = 24.0 - (c.z + 0.5 * vs.grid().voxel_size);
        let f = corner(c.x + 12.0, c.y + 12.0, h)
            + corner(28.0 - c.x, c.y + 12.0, h)
            + corner(c.x + 12.0, 28.0 - c.y, h)
            + corner(28.0 - c.x, 28.0 - c.y, h);
        let got = sol.irradiance()[2 * i][0] as f64;
        worst = worst.max((got / f - 1.0).abs());
    }
    println!(
        "cube top: {top} flat voxels, irradiance within {:.2} % of the form factor",
        100.0 * worst
    );
    // Only the rim (45-degree normals at the edges) differs from the face's normal.
    assert_eq!(top, 14 * 14);
    assert!(worst < 0.05, "{worst}");
}

#[test]
fn emissive_matl_gives_emission_strength_times_ten_to_the_flux() {
    let mut palette = dot_vox::DEFAULT_PALETTE.to_vec();
    palette[0] = dot_vox::Color {
        r: 255,
        g: 128,
        b: 0,
        a: 255,
    };
    let data = DotVoxData {
        version: 200,
        index_map: dot_vox::DEFAULT_INDEX_MAP.to_vec(),
        models: vec![cube(2, 0)],
        palette,
        materials: vec![dot_vox::Material {
            id: 1,
            properties: dict(&[
                ("_type", "_emit"),
                ("_emit", "2"),
                ("_flux", "1"),
                ("_ldr", "0.5"),
            ]),
        }],
        scenes: Vec::new(),
        layers: Vec::new(),
    };
    let mut bytes = Vec::new();
    data.write_vox(&mut bytes).unwrap();
    let v = voxrad::scene::input::vox::parse(&bytes, "lamp.vox").unwrap();
    assert_eq!(v.emission[1], 20.0);
    assert!(
        v.emission
            .iter()
            .enumerate()
            .all(|(l, &e)| l == 1 || e == 0.0)
    );
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("lamp.vox"), &bytes).unwrap();
    let s = write_scene(
        dir.path(),
        "[[objects]]\ntype = \"vox\"\npath = \"lamp.vox\"\n",
    )
    .unwrap();
    let m = &s.materials[0];
    let pi = std::f32::consts::PI;
    assert_eq!(m.emission[0], pi * 20.0);
    assert!((m.emission[1] - pi * 20.0 * voxrad::base::colour::srgb_to_linear(128)).abs() < 1e-4);
    assert_eq!(m.emission[2], 0.0);
    assert_eq!(m.reflectance[0], 0.99, "capped");
}

#[test]
fn models_spread_beyond_256_load_and_hidden_layers_are_skipped() {
    let on_layer = |child: u32, t: &str, layer_id: u32| SceneNode::Transform {
        attributes: Dict::new(),
        frames: vec![Frame::new(dict(&[("_t", t)]))],
        child,
        layer_id,
    };
    let data = DotVoxData {
        version: 200,
        index_map: dot_vox::DEFAULT_INDEX_MAP.to_vec(),
        models: vec![cube(2, 0)],
        palette: dot_vox::DEFAULT_PALETTE.to_vec(),
        materials: Vec::new(),
        scenes: vec![
            transform(1, &[], &[]),
            SceneNode::Group {
                attributes: Dict::new(),
                children: vec![2, 4, 6],
            },
            on_layer(3, "0 0 0", 0),
            shape(0),
            on_layer(5, "400 0 300", 0),
            shape(0),
            // On the hidden layer 1: skipped.
            on_layer(7, "-900 0 0", 1),
            shape(0),
        ],
        layers: vec![
            dot_vox::Layer {
                attributes: Dict::new(),
            },
            dot_vox::Layer {
                attributes: dict(&[("_hidden", "1")]),
            },
        ],
    };
    let mut bytes = Vec::new();
    data.write_vox(&mut bytes).unwrap();
    let v = voxrad::scene::input::vox::parse(&bytes, "wide.vox").unwrap();
    assert_eq!(v.min, [-1, -1, -1]);
    assert_eq!(v.dims, [402, 2, 302]);
    assert_eq!(v.labels.iter().filter(|&&l| l != 0).count(), 16);
}

#[test]
fn far_apart_models_cannot_claim_a_huge_grid() {
    // Two one-voxel models 1000 voxels apart: a 300-byte file claiming a 1001^3 grid.
    let one = || Model {
        size: Size { x: 1, y: 1, z: 1 },
        voxels: vec![Voxel {
            x: 0,
            y: 0,
            z: 0,
            i: 0,
        }],
    };
    let data = |far: &str| DotVoxData {
        version: 150,
        index_map: dot_vox::DEFAULT_INDEX_MAP.to_vec(),
        models: vec![one(), one()],
        palette: dot_vox::DEFAULT_PALETTE.to_vec(),
        materials: Vec::new(),
        scenes: vec![
            transform(1, &[], &[]),
            SceneNode::Group {
                attributes: Dict::new(),
                children: vec![2, 4],
            },
            transform(3, &[("_t", "0 0 0")], &[]),
            shape(0),
            transform(5, &[("_t", far)], &[]),
            shape(1),
        ],
        layers: Vec::new(),
    };
    let mut bytes = Vec::new();
    data("1000 1000 1000").write_vox(&mut bytes).unwrap();
    // 1.4 kB, most of it the palette dot_vox writes (the reviewer's file was 325 bytes).
    assert!(bytes.len() < 2000, "{} bytes", bytes.len());
    let e = voxrad::scene::input::vox::parse(&bytes, "far.vox").unwrap_err();
    let msg = e.to_string();
    assert!(e.is_input() && !msg.contains('\n'), "{msg}");
    assert!(
        msg.starts_with("far.vox: ") && msg.contains("too far apart"),
        "{msg}"
    );
    // A sparse file within 2^24 cells still loads (256^3 cells for 2 voxels).
    let mut bytes = Vec::new();
    data("255 255 255").write_vox(&mut bytes).unwrap();
    let v = voxrad::scene::input::vox::parse(&bytes, "near.vox").unwrap();
    assert_eq!(v.dims, [256; 3]);
}

/// A `n^3` volume of voxel size 1: a one-voxel plate at x = `n/2` (label 1) and two corner
/// voxels (label 2) that fix the bounds.
fn plate(n: u32) -> Solid {
    let mut labels = vec![0u16; (n * n * n) as usize];
    let at = |x: u32, y: u32, z: u32| ((z * n + y) * n + x) as usize;
    for z in 0..n {
        for y in 0..n {
            labels[at(n / 2, y, z)] = 1;
        }
    }
    labels[at(0, 0, 0)] = 2;
    labels[at(n - 1, n - 1, n - 1)] = 2;
    Solid {
        origin: DVec3::ZERO,
        voxel_size: 1.0,
        dims: [n; 3],
        labels,
        materials: vec![u32::MAX, 0, 1],
    }
}

#[test]
fn downsampling_keeps_a_plate_thinner_than_a_voxel() {
    let mut s = Scene::new("plate");
    s.add_material("plate", [0.5; 3], [0.0; 3]);
    s.add_material("corner", [0.5; 3], [0.0; 3]);
    s.solids.push(plate(100));
    // Resolutions at which no output centre fell in the plate (1 surface voxel was left).
    for r in [31, 33, 37, 45, 47, 16, 64, 99] {
        let vs = voxelize(&s, r).unwrap();
        let on_plate = vs
            .voxels()
            .iter()
            .filter(|v| v.material.front() == 0)
            .count();
        let side = (100.0 / vs.grid().voxel_size).floor() as usize;
        println!("plate at resolution {r}: {on_plate} surface voxels ({side}^2 expected)");
        assert!(on_plate >= side * side, "resolution {r}: {on_plate} voxels");
    }
}

#[test]
fn upsampling_keeps_a_plate_too() {
    let mut s = Scene::new("plate");
    s.add_material("plate", [0.5; 3], [0.0; 3]);
    s.add_material("corner", [0.5; 3], [0.0; 3]);
    s.solids.push(plate(20));
    for r in [21, 29, 41, 57] {
        let vs = voxelize(&s, r).unwrap();
        let on_plate = vs
            .voxels()
            .iter()
            .filter(|v| v.material.front() == 0)
            .count();
        // Centres on the plate's rim may fall just outside it: a row less each way.
        let side = (20.0 / vs.grid().voxel_size).floor() as usize - 1;
        assert!(on_plate >= side * side, "resolution {r}: {on_plate} voxels");
    }
}

#[test]
fn resampled_closed_room_leaks_nothing() {
    // A 34^3 room, walls 2 voxels thick, a 6^3 lamp inside; a receiver above, outside.
    let n = 34u32;
    let mut labels = Vec::new();
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = [x, y, z];
                labels.push(if p.iter().any(|&c| !(2..n - 2).contains(&c)) {
                    1
                } else if p.iter().all(|&c| (14..20).contains(&c)) {
                    2
                } else {
                    0
                });
            }
        }
    }
    let mut s = Scene::new("room with a lamp");
    let wall = s.add_material("wall", [0.5; 3], [0.0; 3]);
    let lamp = s.add_material("lamp", [0.5; 3], [100.0; 3]);
    let receiver = s.add_material("receiver", [0.5; 3], [0.0; 3]);
    s.solids.push(Solid {
        origin: DVec3::ZERO,
        voxel_size: 1.0,
        dims: [n; 3],
        labels,
        materials: vec![u32::MAX, wall, lamp],
    });
    s.add_quad(
        [
            DVec3::new(-10.0, -10.0, 40.0),
            DVec3::new(44.0, -10.0, 40.0),
            DVec3::new(44.0, 44.0, 40.0),
            DVec3::new(-10.0, 44.0, 40.0),
        ],
        receiver,
        true,
    );
    for r in 16..=28 {
        let (vs, sol) = run(&s, r, 120, 2);
        let leaked = common::max_irradiance(&vs, &sol, receiver);
        assert_eq!(leaked, 0.0, "resolution {r}: the receiver gets {leaked}");
        assert!(common::max_irradiance(&vs, &sol, wall) > 0.0);
    }
}

/// Area-weighted mean, minimum and 5th percentile of the radiosity over the front sides
/// of `material` that carry area.
fn radiosity_stats(
    vs: &voxrad::voxels::model::VoxelScene,
    sol: &voxrad::transport::solution::Solution,
    material: u32,
) -> (f64, f64, f64) {
    let (mut sum, mut area, mut all) = (0.0, 0.0, Vec::new());
    for (i, v) in vs.voxels().iter().enumerate() {
        if v.material.front() == material && v.area[0] > 0.0 {
            let b = sol.radiosity()[2 * i][0] as f64;
            sum += v.area[0] as f64 * b;
            area += v.area[0] as f64;
            all.push(b);
        }
    }
    all.sort_by(f64::total_cmp);
    (sum / area, all[0], all[all.len() / 20])
}

#[test]
fn solid_furnace_matches_the_geometric_series() {
    // A closed room built from a volume (walls 2 voxels, interior 30^3): every cavity
    // voxel emits 1 with reflectance 0.5, so after k bounces B = (1 - 0.5^(k+1)) / 0.5.
    let mut s = Scene::new("solid furnace");
    let outer = s.add_material("outer", [0.0; 3], [0.0; 3]);
    let inner = s.add_material("inner", [0.5; 3], [1.0; 3]);
    s.solids
        .push(hollow_box(34, 2, DVec3::ZERO, vec![u32::MAX, outer, inner]));
    let native = s.native_resolution().unwrap();
    let k = 12;
    let expect = (1.0 - 0.5f64.powi(k as i32 + 1)) / 0.5;
    for conserve in [false, true] {
        let (vs, sol) = if conserve {
            common::run_conserving(&s, native, 800, k)
        } else {
            run(&s, native, 800, k)
        };
        let (mean, min, p5) = radiosity_stats(&vs, &sol, inner);
        println!(
            "solid furnace (conserve {conserve}): mean {mean:.4}, min {min:.4}, p5 {p5:.4}, \
             expected {expect:.4}"
        );
        // Measured: mean 1.9904, min 1.9638, p5 1.9789 (conserving: 1.9998, 1.9981,
        // 1.9995), against 1.8519, 1.0522 and 1.1709 before concave creases were fixed.
        let tol = if conserve { 0.005 } else { 0.03 };
        assert!((mean / expect - 1.0).abs() <= 0.01, "mean {mean}");
        assert!(min >= (1.0 - tol) * expect, "min {min}");
    }
}

/// A version-150 file with a `PACK` chunk announcing two models of one size and no scene
/// graph, as the editor's animations were saved: frame 0 an L of three voxels, frame 1 a
/// bar of four.
fn two_frame_vox() -> Vec<u8> {
    let frame = |cells: &[[u8; 3]]| {
        let mut xyzi = words(&[cells.len() as u32]);
        for c in cells {
            xyzi.extend([c[0], c[1], c[2], 1]);
        }
        xyzi
    };
    vox_bytes(&[
        (b"PACK", words(&[2])),
        (b"SIZE", words(&[4, 4, 4])),
        (b"XYZI", frame(&[[0, 0, 0], [1, 0, 0], [0, 1, 0]])),
        (b"SIZE", words(&[4, 4, 4])),
        (
            b"XYZI",
            frame(&[[0, 0, 3], [1, 0, 3], [2, 0, 3], [3, 0, 3]]),
        ),
    ])
}

/// The filled cells of a label grid, in the file's coordinates.
fn filled(v: &voxrad::scene::input::vox::VoxVolume) -> Vec<[i64; 3]> {
    let [nx, ny, _] = v.dims.map(|d| d as usize);
    let mut out: Vec<[i64; 3]> = (0..v.labels.len())
        .filter(|&k| v.labels[k] != 0)
        .map(|k| {
            let (x, y, z) = (k % nx, (k / nx) % ny, k / (nx * ny));
            [
                x as i64 + v.min[0],
                y as i64 + v.min[1],
                z as i64 + v.min[2],
            ]
        })
        .collect();
    out.sort();
    out
}

/// Regression: the frames of an animation saved without a scene graph were all drawn
/// overlaid at the origin.
#[test]
fn an_animation_without_a_scene_graph_shows_one_frame() {
    use voxrad::scene::input::vox::{VoxFile, parse};
    let bytes = two_frame_vox();
    let file = VoxFile::read(&bytes, "walk.vox").unwrap();
    assert_eq!(file.frames(), 2);
    assert_eq!(
        filled(&parse(&bytes, "walk.vox").unwrap()),
        [[0, 0, 0], [0, 1, 0], [1, 0, 0]]
    );
    let bar = filled(&file.volume(1).unwrap());
    assert_eq!(bar, [[0, 0, 3], [1, 0, 3], [2, 0, 3], [3, 0, 3]]);
    let err = file.volume(2).unwrap_err();
    assert!(
        err.is_input() && err.to_string().contains("walk.vox: has 2 animation frames"),
        "{err}"
    );

    // From a scene file: frame 0 unless `frame` says, and voxelised as such.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("walk.vox"), &bytes).unwrap();
    let object = |extra: &str| format!("[[objects]]\ntype = \"vox\"\npath = \"walk.vox\"\n{extra}");
    let cells = |s: &Scene| s.solids[0].labels.iter().filter(|&&l| l != 0).count();
    let first = write_scene(dir.path(), &object("")).unwrap();
    assert_eq!(cells(&first), 3);
    let second = write_scene(dir.path(), &object("frame = 1\n")).unwrap();
    assert_eq!(cells(&second), 4);
    // The L is three cells of one layer; the bar four in a row: their surfaces differ.
    let l_voxels = voxelize(&first, first.settings.resolution).unwrap().len();
    let bar_voxels = voxelize(&second, second.settings.resolution).unwrap().len();
    assert_eq!((l_voxels, bar_voxels), (3, 4));
    for bad in ["frame = 2\n", "frame = -1\n"] {
        let err = write_scene(dir.path(), &object(bad)).unwrap_err();
        let msg = err.to_string();
        assert!(err.is_input(), "{msg}");
        assert!(
            msg.contains(":4: objects[0].frame: walk.vox has 2 animation frames (0 to 1)"),
            "{msg}"
        );
    }
    // `frame` is a field of vox objects only.
    let err = write_scene(
        dir.path(),
        "[[materials]]\nname = \"w\"\nreflectance = [0.5, 0.5, 0.5]\n\
         [[objects]]\ntype = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nmaterial = \"w\"\nframe = 1\n",
    )
    .unwrap_err();
    assert!(
        err.to_string()
            .contains("objects[0].frame: not a field of a box"),
        "{err}"
    );
}

#[test]
fn a_scene_graph_animation_shows_the_keyframes_of_its_frame() {
    use voxrad::scene::input::vox::VoxFile;
    // One transform with keyframes at frames 0 (at the origin) and 2 (10 voxels along
    // x), above a shape showing the cube at frames 0 and 1 and the rod from frame 3.
    let rod = Model {
        size: Size { x: 3, y: 1, z: 1 },
        voxels: (0..3)
            .map(|x| Voxel {
                x,
                y: 0,
                z: 0,
                i: 4,
            })
            .collect(),
    };
    let keyed = |model_id: u32, f: &str| ShapeModel {
        model_id,
        attributes: dict(&[("_f", f)]),
    };
    let data = DotVoxData {
        version: 150,
        index_map: dot_vox::DEFAULT_INDEX_MAP.to_vec(),
        models: vec![cube(2, 0), rod],
        palette: dot_vox::DEFAULT_PALETTE.to_vec(),
        materials: Vec::new(),
        scenes: vec![
            SceneNode::Transform {
                attributes: Dict::new(),
                frames: vec![
                    Frame::new(dict(&[("_f", "0")])),
                    Frame::new(dict(&[("_f", "2"), ("_t", "10 0 0")])),
                ],
                child: 1,
                layer_id: u32::MAX,
            },
            SceneNode::Shape {
                attributes: Dict::new(),
                models: vec![keyed(0, "0"), keyed(1, "3")],
            },
        ],
        layers: Vec::new(),
    };
    let mut bytes = Vec::new();
    data.write_vox(&mut bytes).unwrap();
    let file = VoxFile::read(&bytes, "anim.vox").unwrap();
    assert_eq!(file.frames(), 4);
    let at = |frame| filled(&file.volume(frame).unwrap());
    // The cube's centre cell (1, 1, 1) at the origin, then at x = 10.
    let cube_at = |x: i64| {
        let mut c: Vec<[i64; 3]> = (0..8)
            .map(|k| [x - 1 + (k & 1), -1 + (k >> 1 & 1), -1 + (k >> 2 & 1)])
            .collect();
        c.sort();
        c
    };
    assert_eq!(at(0), cube_at(0));
    assert_eq!(at(1), cube_at(0));
    assert_eq!(at(2), cube_at(10));
    // The rod's centre cell (1, 0, 0) at x = 10.
    assert_eq!(at(3), [[9, 0, 0], [10, 0, 0], [11, 0, 0]]);
    assert!(file.volume(4).is_err());
}
