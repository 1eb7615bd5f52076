//! A report folder's `manifest.json`: it parses only when valid.
#![no_main]

use libfuzzer_sys::fuzz_target;
use msp_scenario::manifest::Manifest;

fuzz_target!(|data: &[u8]| {
    if let Ok(m) = serde_json::from_slice::<Manifest>(data) {
        assert!(
            m.validate().is_ok(),
            "a manifest that parses is valid: {m:?}"
        );
    }
});
