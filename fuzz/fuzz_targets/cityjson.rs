//! The CityJSON and CityJSONSeq readers on arbitrary bytes (the first byte
//! chooses which): an error or a well-formed model, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use skylit_read::{read_bytes, CollectedModel, ReadOptions};

fuzz_target!(|data: &[u8]| {
    let Some((&first, text)) = data.split_first() else {
        return;
    };
    let name = if first & 1 == 0 { "fuzz.json" } else { "fuzz.jsonl" };
    let mut model = CollectedModel::default();
    let textures = std::path::Path::new("/nonexistent/skylit-fuzz");
    if read_bytes(name, text, textures, &ReadOptions::default(), &mut model).is_ok() {
        for o in &model.objects {
            for s in &o.surfaces {
                for p in &s.polygons {
                    assert!(p.exterior.points.len() >= 3);
                    assert!(p.exterior.points.iter().all(|q| q.is_finite()));
                }
            }
        }
    }
});
