//! `voxrad solve --light-groups` and `voxrad relight` through the real binary: the groups
//! in the PLY and the arrays, a relit PLY that is the stored groups recombined, images,
//! and the refusals (exit 2, one line, no output file).

use std::path::{Path, PathBuf};

use tempfile::TempDir;

mod common;
use common::{assert_ok, files, stderr, voxrad};

fn example() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/lamps.toml")
}

const LOW: [&str; 6] = [
    "--resolution",
    "16",
    "--directions",
    "150",
    "--bounces",
    "3",
];

/// `voxrad <command> lamps.toml <LOW> extra...` in `dir`.
fn run(dir: &Path, command: &str, extra: &[&str]) -> std::process::Output {
    let scene = example();
    let mut args = vec![command, scene.to_str().unwrap()];
    args.extend(LOW);
    args.extend(extra);
    voxrad(dir, &args)
}

/// An ASCII PLY's property names and rows of numbers.
fn read_ply(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let (header, body) = text.split_once("end_header\n").unwrap();
    let names = header
        .lines()
        .filter_map(|l| l.strip_prefix("property "))
        .map(|l| l.split_whitespace().nth(1).unwrap().to_string())
        .collect();
    let rows = body
        .lines()
        .map(|l| l.split_whitespace().map(|x| x.parse().unwrap()).collect())
        .collect();
    (names, rows)
}

#[test]
fn a_relit_ply_is_the_stored_groups_recombined() {
    let dir = TempDir::new().unwrap();
    let d = dir.path();
    assert_ok(&run(
        d,
        "solve",
        &[
            "--light-groups",
            "--checkpoint",
            "s.ckpt",
            "--ascii",
            "-o",
            "s.ply",
            "--npy",
            "arrays",
        ],
    ));
    let (names, rows) = read_ply(&d.join("s.ply"));
    for g in ["lamps", "emitters", "sky", "sun"] {
        for c in ["r", "g", "b"] {
            assert!(names.contains(&format!("radiosity_{g}_{c}")), "{names:?}");
        }
        assert!(
            d.join("arrays")
                .join(format!("radiosity_{g}.npy"))
                .is_file()
        );
    }
    let col = |names: &[String], n: &str| names.iter().position(|x| x == n).unwrap();
    // The groups add up to the radiosity.
    for row in &rows {
        for c in ["r", "g", "b"] {
            let sum: f64 = ["lamps", "emitters", "sky", "sun"]
                .iter()
                .map(|g| row[col(&names, &format!("radiosity_{g}_{c}"))])
                .sum();
            let total = row[col(&names, &format!("radiosity_{c}"))];
            assert!(
                (sum - total).abs() <= 1e-4 * (1.0 + total.abs()),
                "{sum} against {total}"
            );
        }
    }

    let out = run(
        d,
        "relight",
        &[
            "s.ckpt",
            "--scale",
            "lamps=2",
            "--tint",
            "sky=0.5,1,2",
            "--off",
            "sun",
            "--ascii",
            "-o",
            "r.ply",
            "-o",
            "r.png",
            "--width",
            "40",
            "--height",
            "30",
        ],
    );
    assert_ok(&out);
    assert!(d.join("r.png").is_file());
    let (relit_names, relit) = read_ply(&d.join("r.ply"));
    assert_eq!(relit_names, names);
    assert_eq!(relit.len(), rows.len());
    let tint = [0.5, 1.0, 2.0];
    for (row, relit) in rows.iter().zip(&relit) {
        for (k, c) in ["r", "g", "b"].iter().enumerate() {
            let at = |g: &str| row[col(&names, &format!("radiosity_{g}_{c}"))];
            let want = 2.0 * at("lamps") + at("emitters") + tint[k] * at("sky");
            let got = relit[col(&names, &format!("radiosity_{c}"))];
            assert!(
                (got - want).abs() <= 1e-4 * (1.0 + want.abs()),
                "{got} against {want}"
            );
            // The sun is off.
            assert_eq!(relit[col(&names, &format!("radiosity_sun_{c}"))], 0.0);
        }
    }
}

#[test]
fn relight_refuses_with_one_line_and_no_file() {
    let dir = TempDir::new().unwrap();
    let d = dir.path();
    assert_ok(&run(
        d,
        "solve",
        &["--light-groups", "--checkpoint", "s.ckpt", "-o", "s.ply"],
    ));
    assert_ok(&run(
        d,
        "solve",
        &["--checkpoint", "plain.ckpt", "-o", "plain.ply"],
    ));
    let before = files(d);
    let cases: [(&[&str], &str); 7] = [
        (
            &["s.ckpt", "--width", "100000", "-o", "x.png"],
            "--width: must be at most",
        ),
        (
            &["s.ckpt", "--scale", "lamp=2", "-o", "x.ply"],
            "no light group `lamp`",
        ),
        (
            &["s.ckpt", "--scale", "lamps=-1", "-o", "x.ply"],
            "lamps=-1",
        ),
        (&["s.ckpt", "--tint", "sky=1,2", "-o", "x.ply"], "R,G,B"),
        (&["s.ckpt", "-o", "x.txt"], "unknown output format"),
        (&["plain.ckpt", "-o", "x.ply"], "light group"),
        (&["missing.ckpt", "-o", "x.ply"], "missing.ckpt"),
    ];
    for (args, message) in cases {
        let out = run(d, "relight", args);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
        assert_eq!(files(d), before, "{args:?} left a file");
    }
    // Another resolution than the solve's is another scene.
    let scene = example();
    let out = voxrad(
        d,
        &[
            "relight",
            scene.to_str().unwrap(),
            "s.ckpt",
            "--resolution",
            "18",
            "--directions",
            "150",
            "-o",
            "x.ply",
        ],
    );
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("does not match"), "{}", stderr(&out));
}
