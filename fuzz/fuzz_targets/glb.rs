//! The GLB reader of `skylit render` on arbitrary bytes: an error or a
//! model, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = skylit_render::read_glb_bytes(data, "fuzz.glb");
});
