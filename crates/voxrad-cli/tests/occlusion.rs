//! `--ao` through the real binary: the fraction in the PLY's floats, shown as grey (1 is
//! white) in its colours, and refused with light groups.

use tempfile::TempDir;

mod common;
use common::{assert_ok, files, stderr, voxrad};

/// One quad, lit side up, emitting and reflecting: neither matters to the occlusion.
const QUAD: &str = r#"
[[materials]]
name = "lamp"
reflectance = [0.5, 0.5, 0.5]
emission = [3.0, 3.0, 3.0]

[[objects]]
type = "quad"
material = "lamp"
vertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
"#;

#[test]
fn an_open_quad_is_white_and_one() {
    let dir = TempDir::new().unwrap();
    std::fs::write(dir.path().join("quad.toml"), QUAD).unwrap();
    let args = [
        "solve",
        "quad.toml",
        "--ao",
        "--resolution",
        "12",
        "--directions",
        "300",
    ];
    let out = voxrad(
        dir.path(),
        &[&args[..], &["--ascii", "-o", "ao.ply"]].concat(),
    );
    assert_ok(&out);
    let text = std::fs::read_to_string(dir.path().join("ao.ply")).unwrap();
    let (_, body) = text.split_once("end_header\n").unwrap();
    let rows: Vec<Vec<f64>> = body
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(!rows.is_empty());
    for row in rows {
        // radiosity and irradiance are the open fraction; the colour shows it as grey.
        for value in &row[6..12] {
            assert!((value - 1.0).abs() < 1e-4, "{row:?}");
        }
        assert_eq!(&row[12..15], &[255.0, 255.0, 255.0], "{row:?}");
    }
    // A reach changes nothing for a side that sees nothing; without --ao it is refused.
    let out = voxrad(
        dir.path(),
        &[&args[..], &["--ao-distance", "0.5", "-o", "near.ply"]].concat(),
    );
    assert_ok(&out);
    let out = voxrad(
        dir.path(),
        &["solve", "quad.toml", "--ao-distance", "0.5", "-o", "x.ply"],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    // Light groups have nothing to keep apart here.
    let before = files(dir.path());
    let out = voxrad(
        dir.path(),
        &[&args[..], &["--light-groups", "-o", "x.ply"]].concat(),
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert_eq!(stderr(&out).trim().lines().count(), 1, "{}", stderr(&out));
    assert!(stderr(&out).contains("--ao"), "{}", stderr(&out));
    assert_eq!(files(dir.path()), before);
}
