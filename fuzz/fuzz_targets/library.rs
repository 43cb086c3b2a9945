//! The capability library loader: any bytes give a library or a typed error, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = templar::library::CapabilityLibrary::from_bytes(data, std::path::Path::new("fuzz.json"));
});
