//! The CityGML reader on arbitrary bytes: an error or a well-formed model,
//! never a panic, a hang or unbounded memory.
#![no_main]

use libfuzzer_sys::fuzz_target;
use skylit_read::{read_bytes, CollectedModel, ReadOptions};

fuzz_target!(|data: &[u8]| {
    let mut model = CollectedModel::default();
    let textures = std::path::Path::new("/nonexistent/skylit-fuzz");
    if read_bytes("fuzz.gml", data, textures, &ReadOptions::default(), &mut model).is_ok() {
        skylit_fuzz_check(&model);
    }
});

fn skylit_fuzz_check(model: &CollectedModel) {
    for o in &model.objects {
        for s in &o.surfaces {
            for p in &s.polygons {
                assert!(p.exterior.points.len() >= 3);
                assert!(p.exterior.points.iter().all(|q| q.is_finite()));
            }
        }
    }
}
