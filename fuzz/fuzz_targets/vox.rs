//! Any bytes as a MagicaVoxel file: an error or a volume, never a panic or a huge allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = voxrad::scene::input::vox::parse(data, "fuzz.vox");
});
