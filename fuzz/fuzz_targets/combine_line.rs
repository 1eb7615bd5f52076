//! One line of `examples/combine` (msp-evidence): whatever the bytes, one answer line that is
//! JSON, and no panic.
#![no_main]

#[path = "../../crates/msp-evidence/examples/combine/case.rs"]
#[allow(dead_code)]
mod case;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut out = Vec::new();
    case::answer_all(data, &mut out, 1 << 16).expect("in-memory I/O does not fail");
    let text = String::from_utf8(out).expect("answers are UTF-8");
    for line in text.lines() {
        let v: serde_json::Value = serde_json::from_str(line).expect("every answer is JSON");
        assert!(v.is_object(), "{line}");
        // A result (not an error) never carries a number that is not one.
        if v.get("error").is_none() {
            assert!(!has_null(&v), "a result with null: {line}");
        }
    }
});

fn has_null(v: &serde_json::Value) -> bool {
    match v {
        serde_json::Value::Null => true,
        serde_json::Value::Array(a) => a.iter().any(has_null),
        serde_json::Value::Object(o) => o.values().any(has_null),
        _ => false,
    }
}
