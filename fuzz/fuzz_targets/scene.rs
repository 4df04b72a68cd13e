//! Scene TOML: any text must parse or give an error, never panic or allocate without bound.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        // Mesh and model paths resolve against a folder that does not exist: the fuzzer
        // explores the TOML and its checks, not the file system.
        let _ = voxrad::scene::Scene::from_toml_str(
            text,
            std::path::Path::new("/nonexistent-voxrad-fuzz/scene.toml"),
        );
    }
});
