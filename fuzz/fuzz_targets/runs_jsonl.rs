//! A `runs.jsonl` as `cargo xtask merge` and `--resume` read it; a file that parses is written
//! back and must read back to the same runs.
#![no_main]

use libfuzzer_sys::fuzz_target;
use msp_scenario::report;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(runs) = report::from_jsonl(text, "fuzz.jsonl") {
        let written = report::to_jsonl(&runs).expect("runs serialise");
        let again = report::from_jsonl(&written, "again").expect("written runs parse");
        assert_eq!(
            report::to_jsonl(&again).expect("runs serialise"),
            written,
            "a round trip changes nothing"
        );
    }
});
