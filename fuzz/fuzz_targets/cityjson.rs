//! The CityJSON and CityJSONSeq readers on arbitrary bytes (the first byte
//! chooses which): an error or a model that keeps the readers' contract
//! (`skylit_testkit::fuzz`), never a panic.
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
    if let Ok(report) = read_bytes(name, text, textures, &ReadOptions::default(), &mut model) {
        skylit_testkit::fuzz::assert_read_contract(&model, &report);
    }
});
