//! The scene parser against good and bad files.

use std::path::Path;

use glam::DVec3;

use crate::base::error::{Error, Result};
use crate::base::limits::MAX_RESOLUTION;
use crate::geom::triangle::Triangle;
use crate::scene::builtin::BUILTINS;
use crate::scene::{Scene, Settings};
use std::path::PathBuf;

const MAT: &str = "[[materials]]\nname = \"white\"\nreflectance = [0.5, 0.5, 0.5]\n";
const QUAD: &str = "[[objects]]\ntype = \"quad\"\nmaterial = \"white\"\n\
                    vertices = [[0,0,0], [1,0,0], [1,1,0], [0,1,0]]\n";

fn parse(text: &str) -> Result<Scene> {
    Scene::from_toml_str(text, Path::new("test.toml"))
}

/// 1-based line of the first line containing `marker`.
fn line_with(text: &str, marker: &str) -> usize {
    text.lines()
        .position(|l| l.contains(marker))
        .unwrap_or_else(|| panic!("marker {marker:?} not in text"))
        + 1
}

/// Asserts an input error naming `file`, the line holding `marker`, and `field`.
fn assert_input_err(e: Error, file: &str, line: usize, field: &str) -> String {
    assert!(e.is_input(), "not an input error: {e:?}");
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "more than one line: {msg}");
    assert!(
        msg.starts_with(&format!("{file}:{line}: ")),
        "expected {file}:{line}: in {msg}"
    );
    assert!(msg.contains(field), "expected {field:?} in {msg}");
    msg
}

fn bad(text: &str, marker: &str, field: &str) -> String {
    let e = match parse(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    };
    assert_input_err(e, "test.toml", line_with(text, marker), field)
}

fn with(extra: &str) -> String {
    format!("{MAT}{QUAD}{extra}")
}

/// A fresh, empty folder under the system temp dir.
fn temp_dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("voxrad-scene-{tag}-"))
        .tempdir_in(std::env::temp_dir())
        .expect("temp dir")
}

#[test]
fn minimal_scene_takes_defaults() {
    let s = parse(&with("")).unwrap();
    assert_eq!(s.settings, Settings::default());
    assert_eq!(s.materials.len(), 1);
    assert_eq!(s.materials[0].emission, [0.0; 3]);
    assert_eq!(s.triangles.len(), 2);
    assert!(
        s.triangles
            .iter()
            .all(|t| t.cross().z > 0.0 && !t.two_sided)
    );
    // Default camera: on the -z side, looking at the centre.
    assert_eq!(s.camera.look_at, DVec3::new(0.5, 0.5, 0.0));
    assert!(s.camera.position.z < 0.0);
    assert_eq!((s.camera.width, s.camera.height), (512, 512));
    assert_eq!(s.bounds(), (DVec3::ZERO, DVec3::new(1.0, 1.0, 0.0)));
}

#[test]
fn all_fields_parse() {
    let text = with(
        "[voxels]\nresolution = 64\n[solver]\ndirections = 100\nbounces = 0\n\
         [[materials]]\nname = \"lamp\"\nreflectance = [0, 0, 0]\nemission = [1, 2, 3]\n\
         [[objects]]\ntype = \"triangle\"\nmaterial = \"lamp\"\ntwo_sided = true\n\
         vertices = [[0,0,1], [1,0,1], [0,1,1]]\n\
         [[objects]]\ntype = \"box\"\nmaterial = \"white\"\nmin = [2,2,2]\nmax = [3,4,5]\n\
         [camera]\nposition = [0, 0, -5]\nlook_at = [0, 0, 0]\nup = [0, 1, 0]\n\
         fov = 30\nwidth = 320\nheight = 200\n",
    );
    let s = parse(&text).unwrap();
    assert_eq!(
        s.settings,
        Settings {
            resolution: 64,
            directions: 100,
            bounces: 0,
            conserve: false,
            later_directions: None,
        }
    );
    assert_eq!(s.materials[1].emission, [1.0, 2.0, 3.0]);
    assert_eq!(s.triangles.len(), 2 + 1 + 12);
    assert!(s.triangles[2].two_sided);
    assert_eq!(s.camera.fov_deg, 30.0);
    assert_eq!((s.camera.width, s.camera.height), (320, 200));
    assert_eq!(s.bounds(), (DVec3::ZERO, DVec3::new(3.0, 4.0, 5.0)));
}

#[test]
fn rejects_missing_file() {
    let e = Scene::load("no/such/scene.toml").unwrap_err();
    assert!(e.is_input());
    assert!(e.to_string().contains("no/such/scene.toml"), "{e}");
}

#[test]
fn rejects_bad_syntax() {
    bad(&with("[voxels\nresolution = 3\n"), "[voxels", "");
    bad(&with("[solver]\nbounces = = 3\n"), "bounces", "");
}

#[test]
fn rejects_unknown_fields() {
    bad(&with("colour = 3\n"), "colour", "colour");
    bad(
        &with("[voxels]\nresolutoin = 3\n"),
        "resolutoin",
        "resolutoin",
    );
    bad(&with("[camera]\nzoom = 3\n"), "zoom", "zoom");
    let text = format!("{MAT}[[objects]]\ntype = \"quad\"\ncolour = 1\n");
    bad(&text, "colour", "colour");
    let text = "[[materials]]\nname = \"a\"\nreflectance = [0,0,0]\nshiny = true\n";
    bad(text, "shiny", "shiny");
}

#[test]
fn rejects_bad_materials() {
    let text = format!("{MAT}[[objects]]\ntype = \"quad\"\nmaterial = \"blu\"\n");
    let msg = bad(&text, "blu", "objects[0].material");
    assert!(msg.contains("unknown material \"blu\""), "{msg}");
    let dup = format!("{MAT}{MAT}{QUAD}");
    let line = MAT.lines().count() + 2;
    assert_input_err(
        parse(&dup).unwrap_err(),
        "test.toml",
        line,
        "materials[1].name",
    );
    let m = |r: &str, e: &str| {
        format!("[[materials]]\nname = \"white\"\nreflectance = {r}\nemission = {e}\n{QUAD}")
    };
    bad(
        &m("[1.0, 0, 0]", "[0,0,0]"),
        "reflectance",
        "materials[0].reflectance",
    );
    bad(
        &m("[0.5, -0.1, 0]", "[0,0,0]"),
        "reflectance",
        "materials[0].reflectance",
    );
    bad(
        &m("[0.5, 0.5, nan]", "[0,0,0]"),
        "reflectance",
        "materials[0].reflectance",
    );
    bad(
        &m("[0.5, 0.5, 0.5]", "[0,-1,0]"),
        "emission",
        "materials[0].emission",
    );
    bad(
        &m("[0.5, 0.5, 0.5]", "[0,inf,0]"),
        "emission",
        "materials[0].emission",
    );
    bad(
        &m("[0.5, 0.5, 0.5]", "[1e300,0,0]"),
        "emission",
        "materials[0].emission",
    );
    bad(&m("[0.5, 0.5]", "[0,0,0]"), "reflectance", "reflectance");
}

#[test]
fn rejects_bad_settings() {
    for (table, line, field) in [
        ("voxels", "resolution = 0", "voxels.resolution"),
        ("voxels", "resolution = -3", "voxels.resolution"),
        ("voxels", "resolution = 5000", "voxels.resolution"),
        ("voxels", "resolution = 99999999999", "voxels.resolution"),
        ("solver", "directions = 0", "solver.directions"),
        ("solver", "directions = -1", "solver.directions"),
        ("solver", "bounces = -1", "solver.bounces"),
        ("solver", "bounces = 1.5", "bounces"),
        ("solver", "later_directions = 0", "solver.later_directions"),
        (
            "solver",
            "later_directions = 2000000",
            "solver.later_directions",
        ),
    ] {
        bad(&with(&format!("[{table}]\n{line}\n")), line, field);
    }
}

#[test]
fn rejects_non_finite_numbers() {
    let q = |v: &str| format!("{MAT}[[objects]]\ntype = \"quad\"\nmaterial = \"white\"\n{v}\n");
    bad(
        &q("vertices = [[0,0,0], [1,0,0], [1,nan,0], [0,1,0]]"),
        "vertices",
        "objects[0].vertices[2]",
    );
    bad(
        &q("vertices = [[0,0,0], [1,0,0], [1,1,0], [-inf,1,0]]"),
        "vertices",
        "objects[0].vertices[3]",
    );
    bad(
        &q("vertices = [[0,0,0], [1,0,0], [1,1,0], [1e300,1,0]]"),
        "vertices",
        "objects[0].vertices[3]",
    );
    bad(
        &with("[camera]\nposition = [0, inf, -1]\n"),
        "position",
        "camera.position",
    );
    bad(
        &with("[camera]\nlook_at = [nan, 0, 0]\n"),
        "look_at",
        "camera.look_at",
    );
    bad(&with("[camera]\nup = [0, nan, 0]\n"), "up =", "camera.up");
    bad(&with("[camera]\nfov = nan\n"), "fov", "camera.fov");
    let b = "[[objects]]\ntype = \"box\"\nmaterial = \"white\"\nmin = [0,0,0]\nmax = [1,inf,1]\n";
    bad(&with(b), "inf", "objects[1].max");
    let m = "[[objects]]\ntype = \"mesh\"\npath = \"x.obj\"\nscale = nan\n";
    bad(&with(m), "nan", "objects[1].scale");
    let m = "[[objects]]\ntype = \"mesh\"\npath = \"x.obj\"\ntranslate = [0, 0, -inf]\n";
    bad(&with(m), "inf", "objects[1].translate");
}

#[test]
fn rejects_bad_geometry() {
    let q = |v: &str| format!("{MAT}[[objects]]\ntype = \"quad\"\nmaterial = \"white\"\n{v}\n");
    let msg = bad(
        &q("vertices = [[0,0,0], [1,0,0], [1,1,0], [0,1,0.001]]"),
        "vertices",
        "objects[0].vertices",
    );
    assert!(msg.contains("planar"), "{msg}");
    let msg = bad(
        &q("vertices = [[0,0,0], [1,0,0], [2,0,0], [3,0,0]]"),
        "vertices",
        "objects[0].vertices",
    );
    assert!(msg.contains("degenerate"), "{msg}");
    let msg = bad(
        &q("vertices = [[0,0,0], [1,1,0], [1,0,0], [0,1,0]]"),
        "vertices",
        "objects[0].vertices",
    );
    assert!(msg.contains("convex"), "{msg}");
    bad(
        &q("vertices = [[0,0,0], [1,0,0], [1,1,0]]"),
        "vertices",
        "objects[0].vertices",
    );
    let t = format!(
        "{MAT}[[objects]]\ntype = \"triangle\"\nmaterial = \"white\"\n\
         vertices = [[0,0,0], [1,1,1], [2,2,2]]\n"
    );
    let msg = bad(&t, "vertices", "objects[0].vertices");
    assert!(msg.contains("degenerate"), "{msg}");
    for max in ["[1,1,0]", "[1,-1,1]", "[0,1,1]"] {
        let b = format!(
            "[[objects]]\ntype = \"box\"\nmaterial = \"white\"\nmin = [0,0,0]\nmax = {max}\n"
        );
        bad(&with(&b), "max", "objects[1].max");
    }
}

#[test]
fn rejects_bad_objects() {
    // The object under test starts on line 8; required fields are reported there.
    let o = |body: &str, line: usize, field: &str| {
        let text = with(&format!("[[objects]]\n{body}\n"));
        assert_input_err(parse(&text).unwrap_err(), "test.toml", line, field)
    };
    o("type = \"sphere\"", 9, "objects[1].type");
    o("material = \"white\"", 8, "type");
    o(
        "type = \"box\"\nmaterial = \"white\"\nvertices = []",
        11,
        "objects[1].vertices",
    );
    o("type = \"quad\"\nmin = [0,0,0]", 10, "objects[1].min");
    o(
        "type = \"box\"\nmin = [0,0,0]\nmax = [1,1,1]",
        9,
        "objects[1].material",
    );
    o(
        "type = \"box\"\nmaterial = \"white\"\nmin = [0,0,0]",
        9,
        "objects[1].min",
    );
    o(
        "type = \"quad\"\nmaterial = \"white\"",
        9,
        "objects[1].vertices",
    );
    o("type = \"mesh\"", 9, "objects[1].path");
    o(
        "type = \"mesh\"\npath = \"a.obj\"\nscale = 0",
        11,
        "objects[1].scale",
    );
    o("type = \"quad\"\ntwo_sided = 1", 10, "two_sided");
    bad(MAT, "[[materials]]", "objects");
}

#[test]
fn sky_and_sun_parse() {
    let s = parse(&with("[sky]\nradiance = [0.1, 0.2, 0.3]\n")).unwrap();
    let sky = s.sky.unwrap();
    assert_eq!(
        (sky.zenith, sky.horizon),
        ([0.1, 0.2, 0.3], [0.1, 0.2, 0.3])
    );
    // The camera's up by default.
    assert_eq!(sky.up, s.camera.up.normalize());
    let s = parse(&with(
        "[sky]\nzenith = [1, 1, 1]\nhorizon = [0.5, 0.5, 0.5]\nup = [0, 0, 2]\n\
         [sun]\ndirection = [1, 1, 0]\nirradiance = 100\ncolour = [1, 0.5, 0.25]\n",
    ))
    .unwrap();
    assert_eq!(s.sky.unwrap().up, DVec3::Z);
    let sun = s.sun.unwrap();
    assert!((sun.direction - DVec3::new(1.0, 1.0, 0.0).normalize()).length() < 1e-12);
    assert_eq!(sun.irradiance, [100.0, 50.0, 25.0]);
}

#[test]
fn rejects_bad_sky_and_sun() {
    for (body, marker, field) in [
        ("[sky]\nradiance = [1, -1, 1]", "radiance", "sky.radiance"),
        (
            "[sky]\nradiance = [1, 1, 1]\nzenith = [1, 1, 1]",
            "radiance",
            "sky.radiance",
        ),
        ("[sky]\nzenith = [1, 1, 1]", "[sky]", "sky"),
        (
            "[sky]\nradiance = [1, 1, 1]\nup = [0, 0, 0]",
            "up =",
            "sky.up",
        ),
        (
            "[sun]\ndirection = [0, 0, 0]\nirradiance = 1",
            "direction",
            "sun.direction",
        ),
        (
            "[sun]\ndirection = [0, 1, 0]\nirradiance = -1",
            "irradiance",
            "sun.irradiance",
        ),
        (
            "[sun]\ndirection = [0, 1, 0]\nirradiance = nan",
            "irradiance",
            "sun.irradiance",
        ),
        (
            "[sun]\ndirection = [0, 1, 0]\nirradiance = 1\ncolour = [1, 1, inf]",
            "colour",
            "sun.colour",
        ),
    ] {
        bad(&with(&format!("{body}\n")), marker, field);
    }
}

#[test]
fn rejects_bad_camera() {
    let c = |body: &str| with(&format!("[camera]\n{body}\n"));
    for (body, field) in [
        ("width = 0", "camera.width"),
        ("width = 16385", "camera.width"),
        ("height = 0", "camera.height"),
        ("height = -5", "camera.height"),
        ("fov = 0", "camera.fov"),
        ("fov = 180", "camera.fov"),
        ("fov = -10", "camera.fov"),
    ] {
        bad(&c(body), body, field);
    }
    bad(
        &c("position = [1,2,3]\nlook_at = [1,2,3]"),
        "look_at",
        "camera.look_at",
    );
    bad(
        &c("position = [0,0,0]\nlook_at = [0,1,0]\nup = [0,2,0]"),
        "up",
        "camera.up",
    );
    bad(&c("up = [0,0,0]"), "up", "camera.up");
    // Largest accepted image.
    assert!(parse(&c("width = 16384\nheight = 16384")).is_ok());
}

#[test]
fn quad_and_box_orientation() {
    let mut s = Scene::new("t");
    assert!(s.materials.is_empty() && s.triangles.is_empty());
    let m = s.add_material("m", [0.5; 3], [0.0; 3]);
    assert_eq!(m, 0);
    let q = [DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y];
    s.add_quad(q, m, true);
    assert_eq!(s.triangles.len(), 2);
    assert_eq!(s.triangles[0].vertices, [q[0], q[1], q[2]]);
    assert_eq!(s.triangles[1].vertices, [q[0], q[2], q[3]]);
    assert!(s.triangles.iter().all(|t| t.two_sided && t.cross().z > 0.0));

    let mut s = Scene::new("box");
    let (min, max) = (DVec3::new(-1.0, 2.0, 3.0), DVec3::new(4.0, 5.0, 7.0));
    s.add_box(min, max, 7);
    assert_eq!(s.triangles.len(), 12);
    assert_eq!(s.bounds(), (min, max));
    let centre = (min + max) / 2.0;
    let mut area = 0.0;
    for t in &s.triangles {
        let n = t.cross();
        let c = (t.vertices[0] + t.vertices[1] + t.vertices[2]) / 3.0;
        assert!(n.dot(c - centre) > 0.0, "inward face {t:?}");
        // Axis-aligned faces, each normal along one axis.
        assert_eq!(n.abs().max_element(), n.length());
        assert!(!t.two_sided && t.material == 7);
        area += n.length() / 2.0;
    }
    let d = max - min;
    assert!((area - 2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)).abs() < 1e-9);
}

fn centroid(t: &Triangle) -> DVec3 {
    (t.vertices[0] + t.vertices[1] + t.vertices[2]) / 3.0
}

#[test]
fn builtins_parse_and_are_listed() {
    let names: Vec<&str> = Scene::builtin_names().iter().map(|(n, _)| *n).collect();
    assert_eq!(names, ["cornell", "furnace", "plates"]);
    for (name, desc) in Scene::builtin_names() {
        assert!(!desc.is_empty());
        let s = Scene::builtin(name).unwrap();
        assert_eq!(s.name, *name);
        s.settings.check().unwrap();
        assert!(Scene::load(name).is_ok());
    }
    assert!(Scene::builtin("nope").is_none());
}

#[test]
fn cornell_faces_point_inwards() {
    let s = Scene::builtin("cornell").unwrap();
    assert_eq!(
        s.settings,
        Settings {
            resolution: 128,
            directions: 4000,
            bounces: 8,
            conserve: false,
            later_directions: None,
        }
    );
    // floor 2, ceiling 4 x 2, light 2, back 2, right 2, left 2, blocks 2 x 5 x 2.
    assert_eq!(s.triangles.len(), 38);
    let room = DVec3::new(278.0, 274.0, 280.0);
    let short = DVec3::new(186.0, 82.5, 168.5);
    let tall = DVec3::new(368.5, 165.0, 351.5);
    let in_short = |c: DVec3| {
        c.y > 0.0 && c.y <= 165.0 && (82.0..=290.0).contains(&c.x) && (65.0..=272.0).contains(&c.z)
    };
    let in_tall = |c: DVec3| {
        c.y > 0.0
            && c.y <= 330.0
            && (265.0..=472.0).contains(&c.x)
            && (247.0..=456.0).contains(&c.z)
    };
    let mut blocks = 0;
    for t in &s.triangles {
        let (n, c) = (t.cross(), centroid(t));
        assert!(!t.two_sided);
        if in_short(c) {
            blocks += 1;
            assert!(
                n.dot(c - short) > 0.0,
                "short block face lit inwards: {t:?}"
            );
        } else if in_tall(c) {
            blocks += 1;
            assert!(n.dot(c - tall) > 0.0, "tall block face lit inwards: {t:?}");
        } else {
            assert!(n.dot(room - c) > 0.0, "room face lit outwards: {t:?}");
        }
    }
    assert_eq!(blocks, 20);

    let mat = |name: &str| s.materials.iter().position(|m| m.name == name).unwrap() as u32;
    let light = &s.materials[mat("light") as usize];
    assert_eq!(light.emission, [53.407075, 37.699112, 12.566371]);
    assert!((light.emission[0] as f64 - 17.0 * std::f64::consts::PI).abs() < 1e-5);
    assert_eq!(light.reflectance, [0.78; 3]);
    assert_eq!(
        s.materials[mat("white") as usize].reflectance,
        [0.725, 0.71, 0.68]
    );
    assert_eq!(
        s.materials[mat("red") as usize].reflectance,
        [0.63, 0.065, 0.05]
    );
    assert_eq!(
        s.materials[mat("green") as usize].reflectance,
        [0.14, 0.45, 0.091]
    );
    let area = |m: u32| -> f64 {
        s.triangles
            .iter()
            .filter(|t| t.material == m)
            .map(|t| t.cross().length() / 2.0)
            .sum()
    };
    assert!((area(mat("light")) - 130.0 * 105.0).abs() < 1e-6);
    // The ceiling pieces and the light tile the whole ceiling exactly.
    let ceiling: f64 = s
        .triangles
        .iter()
        .filter(|t| t.vertices.iter().all(|v| v.y == 548.8))
        .map(|t| t.cross().length() / 2.0)
        .sum();
    assert!((ceiling - 556.0 * 559.2).abs() < 1e-6, "{ceiling}");
    // Green wall at x = 0, red wall near x = 556.
    assert!(
        s.triangles
            .iter()
            .filter(|t| t.material == mat("green"))
            .all(|t| t.vertices.iter().all(|v| v.x == 0.0))
    );
    assert!(
        s.triangles
            .iter()
            .filter(|t| t.material == mat("red"))
            .all(|t| t.vertices.iter().all(|v| v.x > 549.0))
    );
    let (lo, hi) = s.bounds();
    assert_eq!(lo, DVec3::ZERO);
    assert_eq!(hi, DVec3::new(556.0, 548.8, 559.2));
    let c = &s.camera;
    assert_eq!(c.position, DVec3::new(278.0, 273.0, -800.0));
    assert_eq!((c.look_at - c.position).normalize(), DVec3::Z);
    assert_eq!(c.up, DVec3::Y);
    assert!((c.fov_deg - 2.0 * (12.5f64 / 35.0).atan().to_degrees()).abs() < 1e-3);
    assert_eq!((c.width, c.height), (512, 512));
}

#[test]
fn furnace_is_closed_and_inward() {
    let s = Scene::builtin("furnace").unwrap();
    assert_eq!(s.materials.len(), 1);
    assert_eq!(s.materials[0].reflectance, [0.5; 3]);
    assert_eq!(s.materials[0].emission, [1.0; 3]);
    assert_eq!(s.triangles.len(), 12);
    assert_eq!(s.bounds(), (DVec3::ZERO, DVec3::ONE));
    let centre = DVec3::splat(0.5);
    let mut area = 0.0;
    for t in &s.triangles {
        assert!(t.cross().dot(centre - centroid(t)) > 0.0, "outward: {t:?}");
        area += t.cross().length() / 2.0;
    }
    assert!((area - 6.0).abs() < 1e-12);
    let p = s.camera.position;
    assert!(
        p.cmpgt(DVec3::ZERO).all() && p.cmplt(DVec3::ONE).all(),
        "camera outside: {p}"
    );
    assert_eq!(
        (
            s.settings.resolution,
            s.settings.directions,
            s.settings.bounces
        ),
        (32, 2000, 10)
    );
}

#[test]
fn plates_face_each_other() {
    let s = Scene::builtin("plates").unwrap();
    assert_eq!(s.triangles.len(), 4);
    for t in &s.triangles {
        let m = &s.materials[t.material as usize];
        assert_eq!(m.reflectance, [0.0; 3]);
        let z = t.vertices[0].z;
        assert!(t.vertices.iter().all(|v| v.z == z));
        if z == 0.0 {
            assert_eq!(m.emission, [1.0; 3]);
            assert!(t.cross().z > 0.0);
        } else {
            assert_eq!(z, 1.0);
            assert_eq!(m.emission, [0.0; 3]);
            assert!(t.cross().z < 0.0);
        }
    }
    assert_eq!(s.bounds(), (DVec3::ZERO, DVec3::ONE));
    assert_eq!(
        (
            s.settings.resolution,
            s.settings.directions,
            s.settings.bounces
        ),
        (64, 4000, 1)
    );
}

const OBJ: &str = "mtllib m.mtl\n\
    v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n\
    g lamp\nusemtl glow\nf 1 2 3 4\n\
    v 0 0 1\nv 0 1 1\nv 1 1 1\n\
    g wall\n# a comment\nusemtl grey\nf -3 -2 -1\n";
const MTL: &str = "newmtl glow\nKd 0.1 0.2 0.3\nKe 1 2 3 # radiance\n\n\
    newmtl grey\n  Kd 0.5\n";

fn write_mesh(dir: &Path, obj: &str, mtl: Option<&str>) -> PathBuf {
    std::fs::write(dir.join("mesh.obj"), obj).unwrap();
    if let Some(mtl) = mtl {
        std::fs::write(dir.join("m.mtl"), mtl).unwrap();
    }
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        format!("{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\n"),
    )
    .unwrap();
    scene
}

fn load_path(p: &Path) -> Result<Scene> {
    Scene::load(p.to_str().unwrap())
}

#[test]
fn mesh_with_mtl_materials() {
    let dir = temp_dir("mtl");
    let scene = write_mesh(dir.path(), OBJ, Some(MTL));
    let s = load_path(&scene).unwrap();
    assert_eq!(s.name, scene.to_str().unwrap());
    assert_eq!(s.triangles.len(), 3);
    let names: Vec<&str> = s.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["white", "glow", "grey"]);
    let pi = std::f32::consts::PI;
    assert_eq!(s.materials[1].reflectance, [0.1, 0.2, 0.3]);
    assert_eq!(
        s.materials[1].emission,
        [pi, 2.0 * pi, 3.0 * pi].map(|x| (x as f64) as f32)
    );
    assert_eq!(s.materials[2].reflectance, [0.5; 3]);
    assert_eq!(s.materials[2].emission, [0.0; 3]);
    assert_eq!(s.triangles[0].material, 1);
    assert_eq!(s.triangles[1].material, 1);
    assert_eq!(s.triangles[2].material, 2);
    // Face order is kept: the quad is lit towards +z.
    assert!(s.triangles[0].cross().z > 0.0);
    assert_eq!(
        s.triangles[2].vertices,
        [
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(0.0, 1.0, 1.0),
            DVec3::new(1.0, 1.0, 1.0)
        ]
    );
}

#[test]
fn mesh_override_scale_translate_and_dedupe() {
    let dir = temp_dir("override");
    write_mesh(dir.path(), OBJ, None);
    // Same mesh twice: MTL materials are shared; the override needs no MTL at all.
    let text = format!(
        "{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\nmaterial = \"white\"\n\
         scale = 2.0\ntranslate = [10, 0, 0]\ntwo_sided = true\n"
    );
    let s = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap();
    assert_eq!(s.materials.len(), 1);
    assert!(s.triangles.iter().all(|t| t.material == 0 && t.two_sided));
    assert_eq!(
        s.bounds(),
        (DVec3::new(10.0, 0.0, 0.0), DVec3::new(12.0, 2.0, 2.0))
    );

    std::fs::write(dir.path().join("m.mtl"), MTL).unwrap();
    let text = format!(
        "{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\n\
         [[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\ntranslate = [5, 0, 0]\n"
    );
    let s = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap();
    assert_eq!(s.materials.len(), 3);
    assert_eq!(s.triangles.len(), 6);
    // An MTL material named like an equal scene material is shared; one named
    // like a different material is renamed.
    std::fs::write(dir.path().join("mesh.obj"), OBJ.replace("grey", "white")).unwrap();
    let text = format!("{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\n");
    let names = |mtl: &str| -> Vec<String> {
        std::fs::write(dir.path().join("m.mtl"), mtl).unwrap();
        let s = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap();
        s.materials.into_iter().map(|m| m.name).collect()
    };
    assert_eq!(names(&MTL.replace("grey", "white")), ["white", "glow"]);
    let clash = MTL.replace("grey\n  Kd 0.5", "white\n  Kd 0.25");
    assert_eq!(names(&clash), ["white", "glow", "white#2"]);
}

/// A mesh scene in a temp dir must fail on the `path` line, naming `needle`.
fn bad_mesh(obj: &str, mtl: Option<&str>, needle: &str) -> String {
    let dir = temp_dir("bad");
    let scene = write_mesh(dir.path(), obj, mtl);
    let text = std::fs::read_to_string(&scene).unwrap();
    let e = load_path(&scene).unwrap_err();
    let msg = assert_input_err(
        e,
        scene.to_str().unwrap(),
        line_with(&text, "path ="),
        "objects[0].path",
    );
    assert!(msg.contains(needle), "expected {needle:?} in {msg}");
    msg
}

#[test]
fn rejects_bad_meshes() {
    let dir = temp_dir("missing");
    let text = format!("{MAT}[[objects]]\ntype = \"mesh\"\npath = \"gone.obj\"\n");
    let e = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap_err();
    let msg = assert_input_err(
        e,
        &dir.path().join("s.toml").display().to_string(),
        6,
        "objects[0].path",
    );
    assert!(msg.contains("gone.obj"), "{msg}");

    bad_mesh(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
        None,
        "mesh.obj:4: f: vertex index 4",
    );
    bad_mesh(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n",
        None,
        "mesh.obj:4:",
    );
    bad_mesh("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n", None, "mesh.obj:3:");
    bad_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n", None, "mesh.obj:4:");
    bad_mesh(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/-9\n",
        None,
        "mesh.obj:5: f: texture",
    );
    bad_mesh(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//1\n",
        None,
        "mesh.obj:5: f: normal",
    );
    bad_mesh("v 0 0 0\nv 1 x 0\n", None, "mesh.obj:2: v");
    bad_mesh("v 0 0 0\nv 1 0 nan\n", None, "mesh.obj:2: v");
    bad_mesh("v 0 0 0\nv 1 0 1e39\n", None, "mesh.obj:2: v");
    bad_mesh("v 0 0 0\nv 1 0 1 0\n", None, "mesh.obj:2:");
    bad_mesh(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/4/5/6\n",
        None,
        "mesh.obj:4:",
    );
    bad_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl\n", None, "mesh.obj:4:");
    bad_mesh("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", None, "no material");
    bad_mesh(
        "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl nope\nf 1 2 3\n",
        Some(MTL),
        "no material",
    );
    bad_mesh("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", None, "no faces");
    bad_mesh("v 0 0 0\n", None, "no faces");
    bad_mesh("\u{0}\u{ff}\n", None, "");
    std::fs::write(dir.path().join("bin.obj"), b"v 0 0 0\n\xff\xfe\n").unwrap();
    let text = format!("{MAT}[[objects]]\ntype = \"mesh\"\npath = \"bin.obj\"\n");
    let e = Scene::from_toml_str(&text, &dir.path().join("s.toml")).unwrap_err();
    assert!(e.to_string().contains("bin.obj:2: not UTF-8"), "{e}");
    // MTL problems name the MTL file and line.
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
    bad_mesh(obj, None, "m.mtl: cannot read MTL");
    bad_mesh(obj, Some("newmtl a\nKd 0.5 0.5\n"), "m.mtl:2: Kd");
    bad_mesh(obj, Some("newmtl a\nKd 1 -0.5 1\n"), "m.mtl:2: Kd");
    // Reported as written, not after the pi of the emission (regression).
    let msg = bad_mesh(obj, Some("newmtl a\nKe 1 -1 1\n"), "m.mtl:2: Ke");
    assert!(msg.contains("-1") && !msg.contains("3.14"), "{msg}");
    bad_mesh(obj, Some("newmtl a\nKe 1 nan 1\n"), "m.mtl:2: Ke");
    bad_mesh(obj, Some("newmtl a\nKe 1 x 1\n"), "m.mtl:2: Ke");
    bad_mesh(obj, Some("Kd 0.5\nnewmtl a\n"), "m.mtl:1: Kd");
    bad_mesh(obj, Some("newmtl\n"), "m.mtl:1: newmtl");
}

/// Regression: `Kd 1 1 1`, common in real MTL files, was an error; it is capped like
/// the other readers' colours.
#[test]
fn mtl_white_is_capped_not_refused() {
    let dir = temp_dir("white");
    let obj = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
    let scene = write_mesh(dir.path(), obj, Some("newmtl a\nKd 1 1 1\n"));
    let s = load_path(&scene).unwrap();
    let m = &s.materials[s.triangles[0].material as usize];
    assert_eq!(m.reflectance, [crate::scene::input::MAX_REFLECTANCE; 3]);
}

#[test]
fn cornell_obj_loads_with_mtl() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/cornell-box/CornellBox-Original.obj"
    );
    if !Path::new(path).exists() {
        eprintln!("skipping cornell_obj_loads_with_mtl: {path} is absent");
        return;
    }
    let text = format!("[[objects]]\ntype = \"mesh\"\npath = {path:?}\n");
    let s = Scene::from_toml_str(&text, Path::new("obj.toml")).unwrap();
    let names: Vec<&str> = s.materials.iter().map(|m| m.name.as_str()).collect();
    for n in [
        "floor",
        "ceiling",
        "backWall",
        "leftWall",
        "rightWall",
        "shortBox",
        "tallBox",
        "light",
    ] {
        assert!(names.contains(&n), "{n} missing from {names:?}");
    }
    let kd = |n: &str| {
        s.materials
            .iter()
            .find(|m| m.name == n)
            .unwrap()
            .reflectance
    };
    assert_eq!(kd("leftWall"), [0.63, 0.065, 0.05]);
    assert_eq!(kd("rightWall"), [0.14, 0.45, 0.091]);
    assert_eq!(kd("floor"), [0.725, 0.71, 0.68]);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    let light = s.materials.iter().find(|m| m.name == "light").unwrap();
    let pi = std::f64::consts::PI;
    assert_eq!(
        light.emission,
        [17.0 * pi, 12.0 * pi, 4.0 * pi].map(|x| x as f32)
    );
    assert_eq!(light.reflectance, [0.78; 3]);
    let emitters: Vec<_> = s
        .triangles
        .iter()
        .filter(|t| s.materials[t.material as usize].emission[0] > 0.0)
        .collect();
    assert_eq!(emitters.len(), 2);
    // The light hangs just under the ceiling and faces down.
    assert!(emitters.iter().all(|t| t.cross().y < 0.0));
    let (lo, hi) = s.bounds();
    assert!(lo.y == 0.0 && hi.y > 1.9 && s.triangles.len() >= 30);
}

#[test]
fn unreadable_mtl_falls_back_to_the_material_with_a_warning() {
    let dir = temp_dir("fallback");
    let obj = "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
    write_mesh(dir.path(), obj, None);
    let text =
        format!("{MAT}[[objects]]\ntype = \"mesh\"\npath = \"mesh.obj\"\nmaterial = \"white\"\n");
    let file = dir.path().join("s.toml");
    let s = Scene::from_toml_str(&text, &file).unwrap();
    assert_eq!(s.triangles.len(), 1);
    assert_eq!(s.triangles[0].material, 0);
    assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
    let w = &s.warnings[0];
    assert!(
        w.starts_with(&format!("{}:6: objects[0].path: ", file.display())),
        "{w}"
    );
    assert!(w.contains("gone.mtl") && w.contains("mesh.obj:1:"), "{w}");
    // Without a material to fall back on, it stays an error.
    bad_mesh(obj, None, "gone.mtl: cannot read MTL");
}

#[test]
fn mesh_formats_by_extension() {
    let dir = temp_dir("formats");
    let ply = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n\
               property float y\nproperty float z\nelement face 1\n\
               property list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    std::fs::write(dir.path().join("tri.PLY"), ply).unwrap();
    std::fs::write(
        dir.path().join("quad.glb"),
        crate::scene::input::gltf::testdata::quad_glb(),
    )
    .unwrap();
    std::fs::write(dir.path().join("x.stl"), "solid").unwrap();
    let file = dir.path().join("s.toml");
    let scene = |obj: &str| {
        let text = format!("{MAT}[[objects]]\ntype = \"mesh\"\n{obj}\n");
        Scene::from_toml_str(&text, &file)
    };
    // A PLY without colours needs the scene's material.
    let s = scene("path = \"tri.PLY\"\nmaterial = \"white\"\nscale = 3.0").unwrap();
    assert_eq!(s.triangles.len(), 1);
    assert_eq!(s.triangles[0].vertices[1], DVec3::new(3.0, 0.0, 0.0));
    let e = scene("path = \"tri.PLY\"").unwrap_err();
    assert!(
        e.to_string()
            .contains("no vertex colours; set objects[0].material"),
        "{e}"
    );
    // A GLB brings its own materials; its double-sidedness can be overridden.
    let s = scene("path = \"quad.glb\"\ntranslate = [0, 0, 1]").unwrap();
    assert_eq!(s.triangles.len(), 2);
    assert!(s.triangles.iter().all(|t| t.two_sided));
    assert_eq!(s.triangles[0].vertices[0], DVec3::new(10.0, 0.0, 1.0));
    let glow = &s.materials[s.triangles[0].material as usize];
    assert!(glow.name.starts_with("quad.glb#glow#"), "{}", glow.name);
    assert!(glow.emission[0] > 12.0);
    let s = scene("path = \"quad.glb\"\ntwo_sided = false").unwrap();
    assert!(s.triangles.iter().all(|t| !t.two_sided));
    // Unknown extensions name the field.
    for p in ["x.stl", "noext"] {
        let e = scene(&format!("path = \"{p}\"")).unwrap_err();
        assert!(e.is_input());
        let msg = e.to_string();
        assert!(
            msg.contains("objects[0].path") && msg.contains("unknown mesh format"),
            "{msg}"
        );
    }
}

#[test]
fn never_panics_on_truncated_input() {
    // Every prefix of a real scene either parses or fails with an input error.
    let (_, _, text) = BUILTINS[0];
    for (i, _) in text.char_indices().step_by(7) {
        if let Err(e) = parse(&text[..i]) {
            assert!(e.is_input(), "{e:?}");
            assert!(!e.to_string().contains('\n'));
        }
    }
    // Same for OBJ and MTL files.
    let dir = temp_dir("trunc");
    let scene = write_mesh(dir.path(), OBJ, Some(MTL));
    for cut in 0..=OBJ.len() {
        std::fs::write(dir.path().join("mesh.obj"), &OBJ[..cut]).unwrap();
        if let Err(e) = load_path(&scene) {
            assert!(e.is_input(), "{e:?}");
        }
    }
    std::fs::write(dir.path().join("mesh.obj"), OBJ).unwrap();
    for cut in 0..=MTL.len() {
        std::fs::write(dir.path().join("m.mtl"), &MTL[..cut]).unwrap();
        if let Err(e) = load_path(&scene) {
            assert!(e.is_input(), "{e:?}");
        }
    }
}

#[test]
fn settings_check() {
    Settings::default().check().unwrap();
    let mut s = Settings {
        resolution: MAX_RESOLUTION + 1,
        ..Settings::default()
    };
    assert!(s.check().unwrap_err().to_string().contains("resolution"));
    s = Settings {
        directions: 0,
        ..Settings::default()
    };
    assert!(s.check().unwrap_err().to_string().contains("directions"));
}

#[test]
fn later_directions_are_read_from_the_solver_table() {
    let s = parse(&with("[solver]\ndirections = 100\nlater_directions = 30\n")).unwrap();
    assert_eq!(s.settings.later_directions, Some(30));
    assert_eq!(parse(&with("")).unwrap().settings.later_directions, None);
}
