//! The probe points parser on arbitrary text: an error naming a line, or
//! points with finite coordinates and non-zero normals; never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(file) = skylit::points::parse_points("fuzz.csv", text) {
        for p in &file.points {
            assert!(p.p_source.iter().all(|c| c.is_finite()));
            assert!(p.n_enu.iter().any(|&c| c != 0.0));
        }
    }
});
