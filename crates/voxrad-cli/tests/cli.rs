//! End-to-end tests of the `voxrad` binary: outputs, exit codes, error lines.
//!
//! Scenes are kept tiny (resolution <= 24, directions <= 300) so the suite stays fast.

use tempfile::TempDir;

mod common;
use common::{assert_ok, files, stderr, voxrad};

/// A valid one-quad scene; `material`, `reflectance` and `vertex` are spliced in.
fn scene_toml(material: &str, reflectance: &str, vertex: &str) -> String {
    format!(
        r#"
[[materials]]
name = "white"
reflectance = {reflectance}
emission = [1.0, 1.0, 1.0]

[[objects]]
type = "quad"
material = "{material}"
vertices = [{vertex}, [1, 0, 0], [1, 1, 0], [0, 1, 0]]
"#
    )
}

fn good_toml() -> String {
    scene_toml("white", "[0.5, 0.5, 0.5]", "[0, 0, 0]")
}

fn mesh_toml(obj: &str) -> String {
    format!(
        r#"
[[materials]]
name = "white"
reflectance = [0.5, 0.5, 0.5]
emission = [1.0, 1.0, 1.0]

[[objects]]
type = "mesh"
path = "{obj}"
material = "white"
"#
    )
}

/// Split a PLY file into its header text and binary body.
fn split_ply(bytes: &[u8]) -> (String, &[u8]) {
    let end = b"end_header\n";
    let at = bytes
        .windows(end.len())
        .position(|w| w == end)
        .expect("no end_header")
        + end.len();
    (
        String::from_utf8(bytes[..at].to_vec()).unwrap(),
        &bytes[at..],
    )
}

#[test]
fn scenes_lists_the_builtins() {
    let dir = TempDir::new().unwrap();
    let out = voxrad(dir.path(), &["scenes"]);
    assert_ok(&out);
    let text = String::from_utf8(out.stdout).unwrap();
    for name in ["cornell", "furnace", "plates"] {
        assert!(
            text.lines()
                .any(|l| l.starts_with(name) && l.len() > name.len() + 2),
            "{name} missing or undescribed in:\n{text}"
        );
    }
}

#[test]
fn solve_writes_ply_and_stats() {
    let dir = TempDir::new().unwrap();
    let args = [
        "solve",
        "plates",
        "--resolution",
        "16",
        "--directions",
        "200",
        "--bounces",
        "1",
        "-o",
        "x.ply",
        "--stats",
        "s.json",
    ];
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    assert_eq!(files(dir.path()), ["s.json", "x.ply"]);

    let ply = std::fs::read(dir.path().join("x.ply")).unwrap();
    let (header, body) = split_ply(&ply);
    assert!(header.starts_with("ply\nformat binary_little_endian 1.0\n"));
    let count: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .expect("no vertex element")
        .parse()
        .unwrap();
    assert!(count > 0);
    let properties = header
        .lines()
        .filter_map(|l| l.strip_prefix("property "))
        .collect::<Vec<_>>();
    assert_eq!(properties[..3], ["float x", "float y", "float z"]);
    assert_eq!(properties[12..], ["uchar red", "uchar green", "uchar blue"]);
    assert_eq!(body.len(), count * (12 * 4 + 3));

    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
    for key in [
        "voxels",
        "directions",
        "bounces",
        "resolution",
        "voxel_size",
        "peak_rss_bytes",
        "bounce_flux",
    ] {
        assert!(stats.get(key).is_some(), "stats lack {key}: {stats}");
    }
    for key in ["voxelize", "solve", "total"] {
        assert!(
            stats["seconds"][key].is_number(),
            "stats lack seconds.{key}"
        );
    }
    assert_eq!(stats["resolution"], 16);
    assert_eq!(stats["bounces"], 1);
    assert!(stats["directions"].as_u64().unwrap() >= 200);
    // Every voxel gives at least one vertex (plates are one-sided: exactly one).
    assert_eq!(stats["voxels"].as_u64().unwrap(), count as u64);
    assert_eq!(stats["bounce_flux"].as_array().unwrap().len(), 2);
    // Not quiet: one summary line.
    assert_eq!(stderr(&out).lines().count(), 1, "{}", stderr(&out));
}

#[test]
fn solve_ascii_quiet() {
    let dir = TempDir::new().unwrap();
    let args = [
        "solve",
        "plates",
        "--resolution",
        "8",
        "--directions",
        "100",
        "--ascii",
        "-q",
        "--threads",
        "2",
        "-o",
        "a.ply",
    ];
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    assert!(out.stderr.is_empty(), "-q printed: {}", stderr(&out));
    let text = std::fs::read_to_string(dir.path().join("a.ply")).unwrap();
    assert!(text.starts_with("ply\nformat ascii 1.0\n"));
    let (header, body) = text.split_once("end_header\n").unwrap();
    let count: usize = header
        .lines()
        .find_map(|l| l.strip_prefix("element vertex "))
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(body.lines().count(), count);
}

#[test]
fn render_writes_png_and_exr() {
    let dir = TempDir::new().unwrap();
    let args = [
        "render",
        "furnace",
        "--resolution",
        "16",
        "--directions",
        "200",
        "--bounces",
        "2",
        "--width",
        "32",
        "-o",
        "x.png",
        "--exr",
        "x.exr",
        "--stats",
        "s.json",
    ];
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    assert_eq!(files(dir.path()), ["s.json", "x.exr", "x.png"]);
    let png = std::fs::read(dir.path().join("x.png")).unwrap();
    assert_eq!(png[..8], *b"\x89PNG\r\n\x1a\n");
    // IHDR: width and height, big-endian; the furnace camera is square.
    assert_eq!(png[16..24], [0, 0, 0, 32, 0, 0, 0, 32]);
    let exr = std::fs::read(dir.path().join("x.exr")).unwrap();
    assert_eq!(exr[..4], [0x76, 0x2f, 0x31, 0x01]);
}

/// Regression: `render -o x.exr` wrote PNG bytes under the EXR name.
#[test]
fn render_refuses_an_output_that_is_not_png() {
    let mut args = vec!["render", "furnace", "-o", "x.exr", "--width", "8"];
    args.extend(FAST);
    assert_bad_input(&[], &args, "-o x.exr: render writes a PNG");
}

#[test]
fn render_defaults_to_cornell_png() {
    let dir = TempDir::new().unwrap();
    let args = [
        "render",
        "--resolution",
        "12",
        "--directions",
        "50",
        "--bounces",
        "1",
        "--width",
        "16",
        "-q",
    ];
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    assert_eq!(files(dir.path()), ["cornell.png"]);
}

#[test]
fn scene_file_with_obj_mesh() {
    let dir = TempDir::new().unwrap();
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n";
    std::fs::write(dir.path().join("quad.obj"), obj).unwrap();
    std::fs::write(dir.path().join("mesh.toml"), mesh_toml("quad.obj")).unwrap();
    let args = [
        "solve",
        "mesh.toml",
        "--resolution",
        "8",
        "--directions",
        "50",
        "-q",
    ];
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    assert!(
        dir.path().join("mesh.ply").is_file(),
        "{:?}",
        files(dir.path())
    );
}

/// Run with `args` in a folder holding `inputs`, and check the bad-input contract:
/// exit code 2, exactly one `error:` line on stderr, and no output file.
fn assert_bad_input(inputs: &[(&str, &str)], args: &[&str], expect: &str) {
    let dir = TempDir::new().unwrap();
    for (name, text) in inputs {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let out = voxrad(dir.path(), args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: not one line:\n{err}");
    assert!(err.starts_with("error: "), "{args:?}: {err}");
    assert!(
        err.to_lowercase().contains(&expect.to_lowercase()),
        "{args:?}: expected {expect:?} in {err}"
    );
    let mut expected = inputs
        .iter()
        .map(|(n, _)| n.to_string())
        .collect::<Vec<_>>();
    expected.sort();
    assert_eq!(files(dir.path()), expected, "{args:?}: output written");
}

const FAST: [&str; 4] = ["--resolution", "8", "--directions", "50"];

fn solve_args(scene: &str) -> Vec<&str> {
    let mut args = vec!["solve", scene, "-o", "out.ply", "--stats", "s.json"];
    args.extend(FAST);
    args
}

#[test]
fn missing_scene_file() {
    assert_bad_input(&[], &solve_args("nope.toml"), "nope.toml");
}

#[test]
fn bad_toml_syntax() {
    let text = "[[materials]\nname = \"white\"\n";
    assert_bad_input(&[("bad.toml", text)], &solve_args("bad.toml"), "bad.toml");
}

#[test]
fn unknown_field() {
    let text = good_toml().replace("emission =", "colour = 1\nemission =");
    assert_bad_input(
        &[("s.toml", text.as_str())],
        &solve_args("s.toml"),
        "colour",
    );
}

#[test]
fn unknown_material() {
    let text = scene_toml("black", "[0.5, 0.5, 0.5]", "[0, 0, 0]");
    assert_bad_input(&[("s.toml", text.as_str())], &solve_args("s.toml"), "black");
}

#[test]
fn reflectance_of_one() {
    let text = scene_toml("white", "[1.0, 0.5, 0.5]", "[0, 0, 0]");
    assert_bad_input(
        &[("s.toml", text.as_str())],
        &solve_args("s.toml"),
        "reflectance",
    );
}

#[test]
fn nan_coordinate() {
    let text = scene_toml("white", "[0.5, 0.5, 0.5]", "[nan, 0, 0]");
    assert_bad_input(
        &[("s.toml", text.as_str())],
        &solve_args("s.toml"),
        "s.toml",
    );
}

#[test]
fn obj_that_does_not_parse() {
    let obj = "v 0 0 0\nv 1 0 zero\nv 0 1 0\nf 1 2 3\n";
    let inputs = [("m.toml", mesh_toml("m.obj")), ("m.obj", obj.into())];
    let inputs = inputs
        .iter()
        .map(|(n, t)| (*n, t.as_str()))
        .collect::<Vec<_>>();
    assert_bad_input(&inputs, &solve_args("m.toml"), "m.obj");
}

#[test]
fn obj_face_index_past_the_end() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n";
    let inputs = [("m.toml", mesh_toml("m.obj")), ("m.obj", obj.into())];
    let inputs = inputs
        .iter()
        .map(|(n, t)| (*n, t.as_str()))
        .collect::<Vec<_>>();
    assert_bad_input(&inputs, &solve_args("m.toml"), "m.obj");
}

#[test]
fn zero_counts() {
    for flag in ["--resolution", "--directions", "--threads"] {
        let args = ["solve", "plates", flag, "0", "-o", "out.ply"];
        assert_bad_input(&[], &args, &format!("error: {flag}: must be at least 1"));
    }
    let args = ["render", "plates", "--width", "0", "-o", "out.png"];
    assert_bad_input(&[], &args, "--width");
}

#[test]
fn usage_errors() {
    assert_bad_input(&[], &["solve", "plates", "--frobnicate"], "--frobnicate");
    assert_bad_input(&[], &["solve", "plates", "--resolution", "many"], "many");
    assert_bad_input(&[], &["transmogrify"], "transmogrify");
}

#[test]
fn missing_output_directory() {
    let mut args = vec!["render", "plates", "-o", "no/such/dir/out.png"];
    args.extend(FAST);
    assert_bad_input(&[], &args, "no/such/dir");
    let mut args = vec!["solve", "plates", "-o", "out.ply", "--stats", "gone/s.json"];
    args.extend(FAST);
    assert_bad_input(&[], &args, "gone");
}

#[test]
fn conserve_closes_the_energy_balance_of_a_closed_room() {
    // The furnace is a closed room: with --conserve, the flux after each bounce follows
    // emitted power x (1 + rho + ... + rho^k) exactly as a whole.
    let dir = TempDir::new().unwrap();
    let args = [
        "solve",
        "furnace",
        "--resolution",
        "12",
        "--directions",
        "300",
        "--bounces",
        "3",
        "--conserve",
        "-q",
        "-o",
        "f.ply",
        "--stats",
        "s.json",
    ];
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
    let flux = stats["bounce_flux"].as_array().unwrap();
    let f0 = flux[0][0].as_f64().unwrap();
    let mut expect = 0.0;
    for (k, f) in flux.iter().enumerate() {
        expect += f0 * 0.5f64.powi(k as i32);
        let got = f[0].as_f64().unwrap();
        assert!(
            (got - expect).abs() < 1e-3 * expect,
            "bounce {k}: flux {got}, expected {expect}"
        );
    }
}

#[test]
fn tolerance_stops_early_and_stats_show_the_residuals() {
    let dir = TempDir::new().unwrap();
    let args = [
        "solve",
        "furnace",
        "--resolution",
        "10",
        "--directions",
        "200",
        "--tolerance",
        "0.001",
        "--remainder",
        "-q",
        "-o",
        "f.ply",
        "--stats",
        "s.json",
    ];
    assert_ok(&voxrad(dir.path(), &args));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
    // rho = 0.5: the relative change after bounce k is 2^-k / (2 - 2^-k): 0.00196 at 8,
    // 0.00098 at 9.
    assert_eq!(stats["bounces"], 9, "{stats}");
    let residual = stats["bounce_residual"].as_array().unwrap();
    assert_eq!(residual.len(), 9);
    assert!(residual[8][0].as_f64().unwrap() < 1e-3);
    assert!(residual[7][0].as_f64().unwrap() >= 1e-3);
    let ratio = stats["remainder"]["ratio"][0].as_f64().unwrap();
    assert!((ratio - 0.5).abs() < 1e-2, "{stats}");
    let power = &stats["power"];
    assert!(power["emitted"][0].as_f64().unwrap() > 0.0, "{stats}");
    for bad in ["0", "1", "-0.1", "nan", "x"] {
        let flag = format!("--tolerance={bad}");
        let out = voxrad(dir.path(), &["solve", "furnace", &flag]);
        assert_eq!(out.status.code(), Some(2), "{bad}: {}", stderr(&out));
        assert!(stderr(&out).contains("--tolerance"), "{}", stderr(&out));
    }
}

/// `--stats` says how much of the sweep its fast tier served: most of a larger Cornell
/// box's visits (plain walls seeing plain walls), not all (edges, rims, backings).
#[test]
fn stats_report_the_fast_tier_share() {
    let dir = TempDir::new().unwrap();
    let args = [
        "solve",
        "cornell",
        "--resolution",
        "48",
        "--directions",
        "100",
        "--bounces",
        "3",
        "--directions-scheme",
        "plain",
        "-q",
        "-o",
        "c.ply",
        "--stats",
        "s.json",
    ];
    assert_ok(&voxrad(dir.path(), &args));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
    let share = stats["fast_tier_share"].as_f64().unwrap();
    assert!(share > 0.4 && share < 0.95, "{stats}");
}

/// Regression: --remainder with fewer than two bounces silently did nothing.
#[test]
fn remainder_without_two_bounces_warns() {
    let dir = TempDir::new().unwrap();
    let args = [
        "solve",
        "furnace",
        "--resolution",
        "8",
        "--directions",
        "50",
    ];
    let out = voxrad(
        dir.path(),
        &[&args[..], &["--bounces", "1", "--remainder", "-o", "a.ply"]].concat(),
    );
    assert_ok(&out);
    assert!(
        stderr(&out).contains("warning: --remainder"),
        "{}",
        stderr(&out)
    );
    let out = voxrad(
        dir.path(),
        &[&args[..], &["--bounces", "3", "--remainder", "-o", "b.ply"]].concat(),
    );
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
}

/// Regression: an unwritable --npy or --baked-mesh failed after the solve (exit 1, the
/// cause printed twice) and left the PLY; two outputs on one file replaced each other.
#[test]
fn unwritable_or_clashing_outputs_are_refused_before_the_work() {
    let dir = TempDir::new().unwrap();
    let quick = [
        "solve",
        "furnace",
        "--resolution",
        "8",
        "--directions",
        "50",
        "-q",
    ];
    for extra in [
        &["-o", "x.ply", "--npy", "/proc/npy"][..],
        &["-o", "x.ply", "--baked-mesh", "/proc/b.ply"],
        &["-o", "x.ply", "--baked-mesh", "./x.ply"],
        &["-o", "x.ply", "--stats", "x.ply"],
    ] {
        let args: Vec<&str> = quick.iter().chain(extra).copied().collect();
        let out = voxrad(dir.path(), &args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{extra:?}: {err}");
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(
            files(dir.path()).is_empty(),
            "{extra:?} wrote {:?}",
            files(dir.path())
        );
        // The cause appears once.
        if let Some(cause) = err.split(": ").last() {
            assert_eq!(err.matches(cause).count(), 1, "{err}");
        }
    }
}

#[test]
fn command_line_limits_match_the_scene_file_limits() {
    let dir = TempDir::new().unwrap();
    for args in [
        &["solve", "plates", "--resolution", "5000", "-o", "x.ply"][..],
        &["render", "plates", "--width", "20000", "-o", "x.png"][..],
        &["solve", "plates", "--bounces", "200000", "-o", "x.ply"][..],
    ] {
        let out = voxrad(dir.path(), args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(stderr.lines().count(), 1, "{args:?}: {stderr}");
        assert!(stderr.contains("must be"), "{args:?}: {stderr}");
        assert!(files(dir.path()).is_empty());
    }
}

#[test]
fn bare_voxrad_shows_its_commands() {
    let dir = TempDir::new().unwrap();
    let out = voxrad(dir.path(), &[]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("render") && stderr.contains("solve"),
        "{stderr}"
    );
}

#[test]
fn loader_warnings_are_printed_unless_quiet() {
    let dir = TempDir::new().unwrap();
    let obj = "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n";
    std::fs::write(dir.path().join("tri.obj"), obj).unwrap();
    let scene = "[[materials]]\nname = \"white\"\nreflectance = [0.5, 0.5, 0.5]\n\
                 emission = [1, 1, 1]\n[[objects]]\ntype = \"mesh\"\npath = \"tri.obj\"\n\
                 material = \"white\"\ntwo_sided = true\n";
    std::fs::write(dir.path().join("s.toml"), scene).unwrap();
    let args = [
        "solve",
        "s.toml",
        "--resolution",
        "8",
        "--directions",
        "100",
        "--bounces",
        "1",
        "--threads",
        "2",
        "-o",
        "a.ply",
    ];
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    let err = stderr(&out);
    let warning = err
        .lines()
        .find(|l| l.starts_with("warning: "))
        .unwrap_or("");
    assert!(
        warning.contains("s.toml:7: objects[0].path:") && warning.contains("gone.mtl"),
        "{err}"
    );
    let mut quiet = args.to_vec();
    quiet.push("-q");
    let out = voxrad(dir.path(), &quiet);
    assert_ok(&out);
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
}

/// Decode the PNG at `path` to 8-bit RGB.
fn read_png(path: &std::path::Path) -> image::RgbImage {
    image::load_from_memory(&std::fs::read(path).unwrap())
        .unwrap()
        .to_rgb8()
}

const RENDER_FAST: [&str; 8] = [
    "--resolution",
    "12",
    "--directions",
    "100",
    "--bounces",
    "2",
    "--width",
    "48",
];

#[test]
fn tone_map_changes_the_png_and_rejects_unknown_curves() {
    let dir = TempDir::new().unwrap();
    let mut pictures = Vec::new();
    for curve in ["clamp", "aces", "reinhard"] {
        let name = format!("{curve}.png");
        let mut args = vec!["render", "cornell", "-q", "--tone-map", curve, "-o", &name];
        args.extend(RENDER_FAST);
        assert_ok(&voxrad(dir.path(), &args));
        pictures.push(read_png(&dir.path().join(&name)));
    }
    assert_ne!(pictures[0], pictures[1], "aces looks like clamp");
    assert_ne!(pictures[0], pictures[2], "reinhard looks like clamp");
    assert_ne!(pictures[1], pictures[2]);
    // The default is clamp.
    let mut args = vec!["render", "cornell", "-q", "-o", "default.png"];
    args.extend(RENDER_FAST);
    assert_ok(&voxrad(dir.path(), &args));
    assert_eq!(read_png(&dir.path().join("default.png")), pictures[0]);

    let mut args = vec!["render", "plates", "--tone-map", "filmic"];
    args.extend(FAST);
    assert_bad_input(&[], &args, "filmic");
    assert_bad_input(&[], &["solve", "plates", "--tone-map", ""], "--tone-map");
}

#[test]
fn false_colour_draws_irradiance_with_a_bar_and_reports_its_scale() {
    let dir = TempDir::new().unwrap();
    let mut args = vec![
        "render",
        "cornell",
        "--false-color",
        "-o",
        "fc.png",
        "--exr",
        "fc.exr",
        "--stats",
        "s.json",
    ];
    args.extend(RENDER_FAST);
    // Wide enough for the labels.
    *args.last_mut().unwrap() = "240";
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
    let max = stats["false_colour"]["max"].as_f64().unwrap();
    assert!(max > 0.0, "{stats}");
    assert_eq!(stats["false_colour"]["min"].as_f64(), Some(0.0));
    let err = stderr(&out);
    assert!(
        err.contains(&format!("false colour linear 0 to {}", max as f32)),
        "{err}"
    );
    assert!(std::fs::read(dir.path().join("fc.exr")).unwrap()[..4] == [0x76, 0x2f, 0x31, 0x01]);

    // The bar: the rightmost column runs from the top of viridis down to its bottom, its
    // green (the map's lightness) falling monotonically; panel and label pixels aside.
    let png = read_png(&dir.path().join("fc.png"));
    let (w, h) = png.dimensions();
    let panel = [24, 24, 24];
    let ink = [235, 235, 235];
    let bar: Vec<[u8; 3]> = (0..h)
        .map(|y| png.get_pixel(w - 1, y).0)
        .filter(|p| *p != panel && *p != ink)
        .collect();
    assert!(bar.len() > h as usize / 2, "{}", bar.len());
    assert_eq!(bar[0], [0xfd, 0xe7, 0x25]);
    assert_eq!(*bar.last().unwrap(), [0x44, 0x01, 0x54]);
    assert!(bar.windows(2).all(|p| p[0][1] >= p[1][1]));

    // A tiny --scale-max puts every lit pixel at the top of the map (alias spelling too).
    let mut args = vec![
        "render",
        "cornell",
        "--false-colour",
        "--scale-max",
        "1e-9",
        "-q",
        "-o",
        "top.png",
    ];
    args.extend(RENDER_FAST);
    assert_ok(&voxrad(dir.path(), &args));
    let png = read_png(&dir.path().join("top.png"));
    assert_eq!(
        png.get_pixel(png.width() / 2, png.height() / 2).0,
        [0xfd, 0xe7, 0x25]
    );

    // --log-scale reports its range; the scale flags need --false-color.
    let mut args = vec![
        "render",
        "cornell",
        "--false-color",
        "--log-scale",
        "-o",
        "log.png",
    ];
    args.extend(RENDER_FAST);
    let out = voxrad(dir.path(), &args);
    assert_ok(&out);
    assert!(
        stderr(&out).contains("false colour log "),
        "{}",
        stderr(&out)
    );
    let mut args = vec!["render", "plates", "--scale-max", "10"];
    args.extend(FAST);
    assert_bad_input(&[], &args, "--false-color");
    let mut args = vec!["render", "plates", "--false-color", "--scale-max", "0"];
    args.extend(FAST);
    assert_bad_input(&[], &args, "--scale-max");
}

#[test]
fn render_looks_and_samples() {
    let dir = TempDir::new().unwrap();
    let render = |extra: &[&str], output: &str| {
        let mut args = vec![
            "render",
            "cornell",
            "--resolution",
            "16",
            "--directions",
            "100",
            "--bounces",
            "1",
            "--width",
            "24",
            "-q",
            "-o",
            output,
        ];
        args.extend(extra);
        assert_ok(&voxrad(dir.path(), &args));
        std::fs::read(dir.path().join(output)).unwrap()
    };
    let default = render(&[], "default.png");
    let smooth = render(&["--look", "smooth", "--samples", "4"], "smooth.png");
    let voxels = render(&["--look", "voxels", "--samples", "1"], "voxels.png");
    let voxels_aa = render(&["--look", "voxels", "--samples", "9"], "voxels9.png");
    // Triangles: smooth at 4 samples is the default; the looks and sample counts differ.
    assert_eq!(default, smooth);
    assert_ne!(smooth, voxels);
    assert_ne!(voxels, voxels_aa);
}

#[test]
fn bad_looks_and_sample_counts() {
    let mut args = vec!["render", "plates", "-o", "out.png"];
    args.extend(FAST);
    for (flag, value) in [
        ("--samples", "0"),
        ("--samples", "257"),
        ("--samples", "four"),
        ("--look", "blurry"),
    ] {
        let mut bad = args.clone();
        bad.extend([flag, value]);
        assert_bad_input(&[], &bad, value);
    }
    // A scene of voxel solids has no triangles to draw smoothly.
    let volume = "[[materials]]\nname = \"bone\"\nreflectance = [0.8, 0.8, 0.7]\n\
                  [[objects]]\ntype = \"volume\"\npath = \"v.raw\"\ndims = [2, 2, 2]\n\
                  dtype = \"u8\"\nvoxel_size = 0.5\nlabels = { 1 = \"bone\" }\n";
    let raw = "\u{1}".repeat(8);
    let mut smooth = vec!["render", "v.toml", "--look", "smooth", "-o", "out.png"];
    smooth.extend(FAST);
    assert_bad_input(
        &[("v.toml", volume), ("v.raw", &raw)],
        &smooth,
        "--look smooth",
    );
}

#[test]
fn directions_scheme_and_shadow_rays() {
    // The built-in Cornell box's lamp is small: the default scheme shoots shadow rays at
    // it, the plain one does not, and the stats say which.
    let dir = TempDir::new().unwrap();
    let shot = |extra: &[&str]| {
        let mut args = vec![
            "solve",
            "cornell",
            "--resolution",
            "16",
            "--directions",
            "100",
            "--bounces",
            "1",
            "-q",
            "-o",
            "c.ply",
            "--stats",
            "s.json",
        ];
        args.extend(extra);
        assert_ok(&voxrad(dir.path(), &args));
        let stats: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
        stats["shadow_rays"].as_u64().unwrap()
    };
    assert_eq!(
        shot(&[]),
        voxrad::transport::options::DEFAULT_SHADOW_RAYS as u64
    );
    assert_eq!(shot(&["--shadow-rays", "16"]), 16);
    assert_eq!(shot(&["--directions-scheme", "plain"]), 0);
    for (flag, value) in [
        ("--shadow-rays", "0"),
        ("--shadow-rays", "65537"),
        ("--directions-scheme", "jittery"),
    ] {
        assert_bad_input(&[], &["solve", "plates", flag, value], value);
    }
}

/// A lamp quad seen from the front with room around it, under a blue sky: the corners of
/// the image are rays that escape.
const FRAMED_TOML: &str = r#"
[voxels]
resolution = 8

[solver]
directions = 50
bounces = 1

[[materials]]
name = "lamp"
reflectance = [0.5, 0.5, 0.5]
emission = [3.0, 3.0, 3.0]

[[objects]]
type = "quad"
material = "lamp"
vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]

[sky]
radiance = [0.0, 0.0, 0.5]

[camera]
position = [0.5, 0.5, 3.0]
look_at = [0.5, 0.5, 0.0]
up = [0, 1, 0]
fov = 40
width = 16
height = 16
"#;

#[test]
fn background_shows_the_sky_a_colour_or_transparency() {
    let dir = TempDir::new().unwrap();
    std::fs::write(dir.path().join("framed.toml"), FRAMED_TOML).unwrap();
    let render = |out: &str, extra: &[&str]| {
        let mut args = vec!["render", "framed.toml", "-o", out, "-q"];
        args.extend(extra);
        assert_ok(&voxrad(dir.path(), &args));
        image::open(dir.path().join(out)).unwrap()
    };
    // By default the sky: blue corners (radiance 0.5 is sRGB 188), the lamp in the middle.
    let sky = render("sky.png", &[]).to_rgb8();
    assert_eq!(sky.get_pixel(0, 0).0, [0, 0, 188]);
    assert!(sky.get_pixel(8, 8).0[0] > 200, "{:?}", sky.get_pixel(8, 8));
    let red = render("red.png", &["--background", "1,0,0"]).to_rgb8();
    assert_eq!(red.get_pixel(0, 0).0, [255, 0, 0]);
    // Transparent: an RGBA PNG, escaped pixels clear, the lamp opaque.
    let clear = render(
        "clear.png",
        &["--background", "transparent", "--exr", "clear.exr"],
    );
    assert_eq!(clear.color(), image::ColorType::Rgba8);
    let clear = clear.to_rgba8();
    assert_eq!(clear.get_pixel(0, 0).0[3], 0);
    assert_eq!(clear.get_pixel(8, 8).0[3], 255);
    assert_eq!(clear.get_pixel(8, 8).0[..3], sky.get_pixel(8, 8).0);
    // The EXR has an alpha channel: 0 where rays escaped, 1 on the lamp.
    let exr = exr::prelude::read_first_rgba_layer_from_file(
        dir.path().join("clear.exr"),
        |size, _| {
            (
                size.width(),
                vec![[0.0f32; 4]; size.width() * size.height()],
            )
        },
        |(w, px), pos, (r, g, b, a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b, a]
        },
    )
    .unwrap();
    let (_, px) = &exr.layer_data.channel_data.pixels;
    assert!(
        exr.layer_data.channel_data.channels.3.is_some(),
        "no A channel"
    );
    assert_eq!(px[0], [0.0; 4]);
    assert_eq!(px[8 * 16 + 8][3], 1.0);
    for bad in ["red", "1,2", "0,-1,0"] {
        let args = [
            "render",
            "framed.toml",
            "-o",
            "bad.png",
            "--background",
            bad,
        ];
        let out = voxrad(dir.path(), &args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert_eq!(err.lines().count(), 1, "{bad}: {err}");
        assert!(err.contains("--background"), "{bad}: {err}");
    }
    assert!(!dir.path().join("bad.png").exists());
}

#[test]
fn later_directions_show_in_the_stats_and_bad_ones_are_refused() {
    let dir = TempDir::new().unwrap();
    let args = [
        "solve",
        "furnace",
        "--resolution",
        "10",
        "--directions",
        "200",
        "--later-directions",
        "40",
        "--bounces",
        "3",
        "-q",
        "-o",
        "f.ply",
        "--stats",
        "s.json",
    ];
    assert_ok(&voxrad(dir.path(), &args));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
    let (full, later) = (
        stats["directions"].as_u64().unwrap(),
        stats["later_directions"].as_u64().unwrap(),
    );
    assert!(later >= 40 && later < full, "{stats}");
    // The furnace (rho 0.5, E 1) stays exact: B(3) = 2 - 2^-3 on every side.
    let flux = stats["bounce_flux"].as_array().unwrap();
    let ratio = flux[3][0].as_f64().unwrap() / flux[0][0].as_f64().unwrap();
    assert!((ratio - 1.875).abs() < 0.01, "{stats}");
    let toml = format!("[solver]\nlater_directions = 0\n{}", good_toml());
    for (inputs, extra, expect) in [
        (
            vec![],
            vec!["--later-directions", "300"],
            "fewer than the directions (50)",
        ),
        (
            vec![],
            vec!["--later-directions", "0"],
            "--later-directions",
        ),
        (
            vec![],
            vec!["--later-directions", "20", "--conserve"],
            "conserve",
        ),
        (
            vec![("s.toml", toml.as_str())],
            vec![],
            "solver.later_directions",
        ),
    ] {
        let scene = if inputs.is_empty() {
            "furnace"
        } else {
            "s.toml"
        };
        let mut args = solve_args(scene);
        args.extend(extra);
        assert_bad_input(&inputs, &args, expect);
    }
}
