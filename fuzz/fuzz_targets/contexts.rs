//! The contexts file loader (`train --contexts`, `show`).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = templar_cli::commands::contexts::from_bytes(data, std::path::Path::new("fuzz.json"));
});
