//! A scenario file: parsed, and when it parses, expanded into its runs (the run-count cap is
//! checked before expansion), with every run validated.
#![no_main]

use libfuzzer_sys::fuzz_target;
use msp_scenario::config;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(parsed) = config::parse(text, "fuzz.toml") {
        let _ = config::select(&parsed, &config::Selection::default());
    }
});
