//! The GeoJSON world loader, parse and geometry checks (`--world`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let spec = templar_nav::spec::NavSpec::default();
        let _ = templar_nav::geojson::read::from_str(std::path::Path::new("fuzz.geojson"), text, &spec);
    }
});
