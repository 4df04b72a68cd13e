//! Fuzz target: the gltf reader on arbitrary bytes must return an input error of
//! one line or a mesh, never panic or allocate by a declared size. (The reader's
//! panic backstop does not hide panics here: libfuzzer-sys's panic hook aborts.)
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = voxrad::scene::input::gltf::parse(data, None, "fuzz.glb") {
        assert!(e.is_input(), "{e:?}");
        assert!(!e.to_string().contains('\n'), "{e}");
    }
});
