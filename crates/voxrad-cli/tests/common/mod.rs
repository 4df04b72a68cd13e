//! Helpers shared by the binary's integration tests.

#![allow(dead_code)] // each test crate uses its own subset

use std::path::Path;
use std::process::Output;

/// Run `voxrad args...` in `dir`.
pub fn voxrad(dir: &Path, args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_voxrad"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("cannot run the voxrad binary")
}

pub fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

pub fn assert_ok(out: &Output) {
    assert!(
        out.status.success(),
        "failed: {:?}\n{}",
        out.status,
        stderr(out)
    );
}

/// Names of the files in `dir`, sorted.
pub fn files(dir: &Path) -> Vec<String> {
    let mut names = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect::<Vec<_>>();
    names.sort();
    names
}
