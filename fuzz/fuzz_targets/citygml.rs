//! The CityGML reader on arbitrary bytes: an error or a model that keeps the
//! readers' contract (`skylit_testkit::fuzz`), never a panic, a hang or
//! unbounded memory.
#![no_main]

use libfuzzer_sys::fuzz_target;
use skylit_read::{read_bytes, CollectedModel, ReadOptions};

fuzz_target!(|data: &[u8]| {
    let mut model = CollectedModel::default();
    let textures = std::path::Path::new("/nonexistent/skylit-fuzz");
    if let Ok(report) = read_bytes("fuzz.gml", data, textures, &ReadOptions::default(), &mut model) {
        skylit_testkit::fuzz::assert_read_contract(&model, &report);
    }
});
