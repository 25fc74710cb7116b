//! The scenario parser and validation (`eccentric check`) on arbitrary bytes: any input
//! must be accepted or refused with an error, never panic or hang.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let _ = eccentric_sim::scenario::Scenario::from_toml(&text, Path::new("fuzz.toml"));
});
