//! Any bytes as an .npy volume, and as raw volumes of a few shapes and element types.
#![no_main]

use libfuzzer_sys::fuzz_target;
use voxrad::scene::input::volume::{Dtype, parse_npy, parse_raw};

fuzz_target!(|data: &[u8]| {
    let _ = parse_npy(data, "fuzz.npy");
    // The first bytes choose the dimensions, the rest is the data.
    if data.len() >= 4 {
        let dims = [data[0], data[1], data[2]].map(|d| u64::from(d) + 1);
        let dtype = [Dtype::U8, Dtype::U16Le, Dtype::U16Be][usize::from(data[3] % 3)];
        let _ = parse_raw(&data[4..], dims, dtype, "fuzz.raw");
    }
});
