//! Long runs from the outside: checkpoints and resuming, signals, the memory limit and
//! the benchmark suite.

use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use tempfile::TempDir;

mod common;
use common::{assert_ok, files, stderr, voxrad};

fn spawn(dir: &Path, args: &[&str]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_voxrad"))
        .current_dir(dir)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("cannot run the voxrad binary")
}

/// Wait until `path` exists while `child` runs; panics if the child ends first.
fn wait_for(child: &mut Child, path: &Path) {
    let start = Instant::now();
    while !path.exists() {
        if let Some(status) = child.try_wait().unwrap() {
            panic!("voxrad ended ({status}) before writing {}", path.display());
        }
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "no checkpoint after two minutes"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// A solve long enough to be stopped: many cheap bounces of a small scene.
const LONG: [&str; 8] = [
    "solve",
    "cornell",
    "--resolution",
    "48",
    "--directions",
    "1000",
    "--bounces",
    "30",
];

fn long(extra: &[&str]) -> Vec<String> {
    LONG.iter().chain(extra).map(|s| s.to_string()).collect()
}

fn strs(v: &[String]) -> Vec<&str> {
    v.iter().map(String::as_str).collect()
}

/// The bounce a resumed run says it went on from.
fn resumed_at(out: &Output) -> u32 {
    let err = stderr(out);
    let at = err
        .split("(resumed at bounce ")
        .nth(1)
        .unwrap_or_else(|| panic!("no resume in {err}"));
    at.split(')').next().unwrap().parse().unwrap()
}

#[test]
fn killed_solve_resumes_to_the_same_ply() {
    let dir = TempDir::new().unwrap();
    for sub in ["ck", "out"] {
        std::fs::create_dir(dir.path().join(sub)).unwrap();
    }
    let ck = dir.path().join("ck/ck.bin");
    let mut child = spawn(
        dir.path(),
        &strs(&long(&[
            "-q",
            "-o",
            "out/x.ply",
            "--checkpoint",
            "ck/ck.bin",
        ])),
    );
    wait_for(&mut child, &ck);
    // SIGKILL: no chance to clean up, the hardest case for the checkpoint.
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(files(&dir.path().join("out")).is_empty());

    let resumed = voxrad(
        dir.path(),
        &strs(&long(&[
            "-o",
            "out/x.ply",
            "--resume",
            "ck/ck.bin",
            "--checkpoint",
            "ck/ck.bin",
        ])),
    );
    assert_ok(&resumed);
    let k = resumed_at(&resumed);
    assert!((1..30).contains(&k), "resumed at bounce {k}");

    let full = voxrad(dir.path(), &strs(&long(&["-q", "-o", "full.ply"])));
    assert_ok(&full);
    let a = std::fs::read(dir.path().join("full.ply")).unwrap();
    let b = std::fs::read(dir.path().join("out/x.ply")).unwrap();
    assert!(a == b, "resumed PLY differs from the uninterrupted one");

    // The final checkpoint holds every bounce: resuming it only finishes.
    let again = voxrad(
        dir.path(),
        &strs(&long(&["-o", "again.ply", "--resume", "ck/ck.bin"])),
    );
    assert_ok(&again);
    assert_eq!(resumed_at(&again), 30);
    assert!(std::fs::read(dir.path().join("again.ply")).unwrap() == a);
}

fn signal(child: &Child, name: &str) {
    let status = Command::new("kill")
        .args([&format!("-{name}"), &child.id().to_string()])
        .status()
        .expect("cannot run kill");
    assert!(status.success());
}

#[test]
fn interrupt_leaves_no_output_and_a_valid_checkpoint() {
    for (name, code) in [("INT", 130), ("TERM", 143)] {
        let dir = TempDir::new().unwrap();
        for sub in ["ck", "out"] {
            std::fs::create_dir(dir.path().join(sub)).unwrap();
        }
        let ck = dir.path().join("ck/ck.bin");
        let args = long(&[
            "-o",
            "out/x.ply",
            "--stats",
            "out/s.json",
            "--checkpoint",
            "ck/ck.bin",
        ]);
        let mut child = spawn(dir.path(), &strs(&args));
        wait_for(&mut child, &ck);
        signal(&child, name);
        let out = child.wait_with_output().unwrap();
        assert_eq!(out.status.code(), Some(code), "SIG{name}: {}", stderr(&out));
        let err = stderr(&out);
        assert!(
            err.trim_end().ends_with("unfinished outputs removed"),
            "{err}"
        );
        assert!(files(&dir.path().join("out")).is_empty(), "SIG{name}");
        // Nothing half-written beside the checkpoint either, and it is still good.
        assert_eq!(files(&dir.path().join("ck")), ["ck.bin"], "SIG{name}");
        if name == "INT" {
            let resumed = voxrad(
                dir.path(),
                &strs(&long(&["-o", "out/x.ply", "--resume", "ck/ck.bin"])),
            );
            assert_ok(&resumed);
            assert!(resumed_at(&resumed) < 30);
        }
    }
}

/// Check the bad-input contract: exit 2, one `error:` line containing every part, and
/// no file written in `dir` other than `keep`.
fn assert_refused(dir: &Path, args: &[&str], parts: &[&str], keep: &[&str]) {
    let before = files(dir);
    let out = voxrad(dir, args);
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert_eq!(err.lines().count(), 1, "{args:?}: not one line:\n{err}");
    assert!(err.starts_with("error: "), "{err}");
    for part in parts {
        assert!(err.contains(part), "{args:?}: {part:?} not in {err}");
    }
    assert_eq!(files(dir), before, "{args:?}: wrote something");
    for k in keep {
        assert!(before.contains(&k.to_string()));
    }
}

fn small(extra: &[&str]) -> Vec<String> {
    [
        "solve",
        "cornell",
        "--resolution",
        "16",
        "--directions",
        "100",
        "--bounces",
        "3",
        "-q",
        "-o",
        "out.ply",
    ]
    .iter()
    .chain(extra)
    .map(|s| s.to_string())
    .collect()
}

/// `base` with `flag`'s value (or the argument `flag` itself if it has no value, like
/// the scene) set to `value`.
fn with(base: &[String], flag: &str, value: &str) -> Vec<String> {
    let mut v = base.to_vec();
    if flag == "cornell" {
        v = v
            .into_iter()
            .map(|a| if a == flag { value.into() } else { a })
            .collect();
        return v;
    }
    match v.iter().position(|a| a == flag) {
        Some(i) => v[i + 1] = value.into(),
        None => v.extend([flag.to_string(), value.to_string()]),
    }
    v
}

#[test]
fn mismatched_checkpoint_is_refused() {
    let dir = TempDir::new().unwrap();
    let made = voxrad(
        dir.path(),
        &strs(&with(&small(&["--checkpoint", "ck.bin"]), "--bounces", "2")),
    );
    assert_ok(&made);
    std::fs::remove_file(dir.path().join("out.ply")).unwrap();
    let resume = small(&["--resume", "ck.bin"]);
    let cases: [(Vec<String>, &str); 6] = [
        (with(&resume, "--resolution", "17"), "voxels"),
        (with(&resume, "--directions", "300"), "directions"),
        (with(&resume, "cornell", "plates"), "does not match"),
        (
            [resume.clone(), vec!["--conserve".into()]].concat(),
            "conserve",
        ),
        (with(&resume, "--bounces", "1"), "more than the 1"),
        // Same voxel count and sphere, another scene: another material.
        (with(&resume, "cornell", "bright.toml"), "another scene"),
    ];
    write_brighter_cornell(dir.path());
    for (args, expect) in &cases {
        assert_refused(dir.path(), &strs(args), &["ck.bin", expect], &["ck.bin"]);
    }
    // The right run resumes.
    assert_ok(&voxrad(dir.path(), &strs(&resume)));
}

/// The built-in cornell box with one reflectance changed: same voxels, other light.
fn write_brighter_cornell(dir: &Path) {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../voxrad/scenes/cornell.toml"),
    )
    .unwrap();
    let (from, to) = ("reflectance = [0.725,", "reflectance = [0.7,");
    assert!(
        text.contains(from),
        "cornell.toml changed: update this test"
    );
    std::fs::write(dir.join("bright.toml"), text.replacen(from, to, 1)).unwrap();
}

#[test]
fn garbage_or_truncated_checkpoint_is_refused() {
    let dir = TempDir::new().unwrap();
    assert_ok(&voxrad(
        dir.path(),
        &strs(&with(
            &small(&["--checkpoint", "ck.bin"]),
            "-o",
            "first.ply",
        )),
    ));
    let good = std::fs::read(dir.path().join("ck.bin")).unwrap();
    let garbage: Vec<u8> = (0..good.len()).map(|i| (i * 7919 % 251) as u8).collect();
    let mut flipped = good.clone();
    let middle = flipped.len() / 2;
    flipped[middle] ^= 1;
    let cases: [(&str, &[u8], &str); 5] = [
        ("empty.bin", &[], "not a voxrad checkpoint"),
        ("garbage.bin", &garbage, "not a voxrad checkpoint"),
        ("short.bin", &good[..good.len() - 9], "truncated"),
        ("header.bin", &good[..40], "truncated"),
        ("flipped.bin", &flipped, "checksum"),
    ];
    for (name, bytes, expect) in cases {
        std::fs::write(dir.path().join(name), bytes).unwrap();
        let args = small(&["--resume", name]);
        assert_refused(dir.path(), &strs(&args), &[name, expect], &[name]);
    }
    let args = small(&["--resume", "missing.bin"]);
    assert_refused(dir.path(), &strs(&args), &["--resume", "missing.bin"], &[]);
}

#[test]
fn max_memory_refuses_before_the_work() {
    let dir = TempDir::new().unwrap();
    // The default render: about 50 MB.
    assert_refused(
        dir.path(),
        &["render", "--max-memory", "1M", "-o", "x.png"],
        &["cornell", "MiB", "limit of 1.0 MiB", "--max-memory"],
        &[],
    );
    // Refused before voxelising: this one would take minutes and gigabytes.
    let start = Instant::now();
    assert_refused(
        dir.path(),
        &[
            "solve",
            "--resolution",
            "4096",
            "--max-memory",
            "2G",
            "-o",
            "x.ply",
        ],
        &["GiB", "voxels expected", "--max-memory"],
        &[],
    );
    assert!(start.elapsed() < Duration::from_secs(60));
    for bad in ["lots", "0", "12Q", "0.1", "5MM"] {
        let out = voxrad(dir.path(), &["solve", "--max-memory", bad, "-o", "x.ply"]);
        assert_eq!(out.status.code(), Some(2), "{bad}: {}", stderr(&out));
        assert!(stderr(&out).contains("--max-memory"), "{}", stderr(&out));
    }
    assert!(files(dir.path()).is_empty());
    // A limit above the need lets it run.
    let out = voxrad(dir.path(), &strs(&small(&["--max-memory", "512M"])));
    assert_ok(&out);
}

#[test]
fn max_voxels_refuses_oversized_voxelisations() {
    let dir = TempDir::new().unwrap();
    let scene = voxrad::scene::Scene::builtin("cornell").unwrap();
    let guess = voxrad::voxels::estimate::estimate_voxels(&scene, 16).unwrap();
    let count = voxrad::voxels::voxelize::voxelize(&scene, 16)
        .unwrap()
        .voxels()
        .len() as u64;
    // Refused on the estimate, before voxelising.
    let below = (guess / 2).to_string();
    assert_refused(
        dir.path(),
        &strs(&small(&["--max-voxels", &below])),
        &["cornell", "about", "--max-voxels", &below],
        &[],
    );
    // The estimate passes but the exact count does not: refused before the solve.
    assert!(
        count > guess,
        "the cornell box has more voxels than estimated"
    );
    let between = guess.to_string();
    assert_refused(
        dir.path(),
        &strs(&small(&["--max-voxels", &between])),
        &["voxelised to", &count.to_string(), "--max-voxels"],
        &[],
    );
    let enough = count.to_string();
    assert_ok(&voxrad(
        dir.path(),
        &strs(&small(&["--max-voxels", &enough])),
    ));
    let out = voxrad(dir.path(), &strs(&small(&["--max-voxels", "-3"])));
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

/// The estimate that `--max-memory` checks is within 15 % of the peak it estimates
/// (docs/cli.md, Memory limit), for the default scheme, the plain one, and the options
/// that add arrays.
#[test]
fn memory_estimate_is_honest() {
    let dir = TempDir::new().unwrap();
    let runs: [&[&str]; 5] = [
        &["--threads", "1", "--bounces", "1"],
        &["--threads", "2", "--bounces", "1"],
        &[
            "--threads",
            "2",
            "--bounces",
            "1",
            "--directions-scheme",
            "plain",
        ],
        &["--threads", "2", "--bounces", "1", "--conserve"],
        &["--threads", "1", "--bounces", "3", "--remainder"],
    ];
    for options in runs {
        let mut args = vec![
            "solve",
            "cornell",
            "--resolution",
            "128",
            "--directions",
            "300",
            "-q",
            "-o",
            "x.ply",
            "--stats",
            "s.json",
        ];
        args.extend_from_slice(options);
        assert_ok(&voxrad(dir.path(), &args));
        let stats: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.path().join("s.json")).unwrap()).unwrap();
        let peak = stats["peak_rss_bytes"].as_f64().unwrap();
        let estimate = stats["estimated_bytes"].as_f64().unwrap();
        if peak > 0.0 {
            let ratio = estimate / peak;
            assert!(
                (0.85..=1.15).contains(&ratio),
                "{options:?}: peak {peak}, estimate {estimate}"
            );
        }
    }
}

#[test]
fn bench_quick_json() {
    let dir = TempDir::new().unwrap();
    let out = voxrad(dir.path(), &["bench", "--quick", "--json"]);
    assert_ok(&out);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = report["rows"].as_array().unwrap();
    assert!(rows.len() >= 2);
    let mut threads = Vec::new();
    for row in rows {
        let num = |k: &str| {
            row[k]
                .as_f64()
                .unwrap_or_else(|| panic!("no number {k} in {row}"))
        };
        assert_eq!(row["scene"], "cornell");
        for k in [
            "voxels",
            "directions",
            "bounces",
            "threads",
            "solve_seconds",
            "visits",
            "visits_per_second_per_core",
            "bytes_per_voxel",
            "vs_reference",
            "vs_seed",
        ] {
            assert!(num(k) > 0.0 && num(k).is_finite(), "{k} in {row}");
        }
        // One visit per voxel per line partition (direction pair) per bounce.
        assert_eq!(
            num("visits"),
            num("voxels") * num("directions") / 2.0 * num("bounces")
        );
        let per_core = num("visits") / num("solve_seconds") / num("threads");
        assert!((num("visits_per_second_per_core") / per_core - 1.0).abs() < 1e-9);
        if cfg!(target_os = "linux") {
            assert!(num("peak_rss_bytes") > num("voxels"));
            assert!((num("bytes_per_voxel") - num("peak_rss_bytes") / num("voxels")).abs() < 1e-6);
        }
        threads.push(num("threads") as u32);
    }
    assert_eq!(threads, [1, 2]);
    let reference = &report["reference"];
    assert!(reference["visits_per_second_per_core"].as_f64().unwrap() > 0.0);
    assert_eq!(report["seed"]["seconds"], 97_200.0);
    // The table is the same suite for people.
    let out = voxrad(dir.path(), &["bench", "--quick"]);
    assert_ok(&out);
    let table = String::from_utf8(out.stdout).unwrap();
    for column in [
        "voxels",
        "visits/s/core",
        "peak RSS",
        "vs reference",
        "vs seed",
    ] {
        assert!(table.contains(column), "{column} missing in\n{table}");
    }
    assert_eq!(
        table.lines().filter(|l| l.starts_with("cornell")).count(),
        2
    );
    assert!(files(dir.path()).is_empty());
}
