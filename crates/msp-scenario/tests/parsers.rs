//! The parsers a user's files reach, against random and mutated bytes (the CI side of the
//! fuzzing in `fuzz/`: the same properties, run by `cargo test` and `cargo xtask props`):
//! the scenario TOML, `runs.jsonl` and `manifest.json` never panic, and what parses is
//! consistent (a runs file round-trips byte for byte, a manifest that parses is valid).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_scenario::manifest::Manifest;
use msp_scenario::{config, report};
use proptest::prelude::*;

/// `text` with `edits` applied: each `(at, byte)` overwrites, inserts or deletes one byte.
fn mutated(text: &str, edits: &[(usize, u8, u8)]) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for &(at, kind, byte) in edits {
        if b.is_empty() {
            b.push(byte);
            continue;
        }
        let i = at % b.len();
        match kind % 3 {
            0 => b[i] = byte,
            1 => b.insert(i, byte),
            _ => {
                b.remove(i);
            }
        }
    }
    b
}

/// A small valid runs file: the default run, short (run once).
fn one_run() -> &'static str {
    static RUN: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    RUN.get_or_init(|| {
        let run = msp_scenario::run(&msp_scenario::RunSpec {
            duration_s: 0.02,
            ..msp_scenario::RunSpec::default()
        });
        report::to_jsonl(&[run]).unwrap()
    })
}

fn parse_scenarios(bytes: &[u8]) {
    if let Ok(text) = std::str::from_utf8(bytes)
        && let Ok(parsed) = config::parse(text, "prop.toml")
    {
        let _ = config::select(&parsed, &config::Selection::default());
    }
}

fn parse_runs(bytes: &[u8]) {
    if let Ok(text) = std::str::from_utf8(bytes)
        && let Ok(runs) = report::from_jsonl(text, "prop.jsonl")
    {
        let written = report::to_jsonl(&runs).unwrap();
        let again = report::from_jsonl(&written, "again").unwrap();
        assert_eq!(report::to_jsonl(&again).unwrap(), written);
    }
}

proptest! {
    #[test]
    fn prop_a_scenario_file_of_any_bytes_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..512)) {
        parse_scenarios(&bytes);
    }

    #[test]
    fn prop_a_mutated_scenario_file_never_panics(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..12)
    ) {
        parse_scenarios(&mutated(config::QUICK_MATRIX, &edits));
    }

    #[test]
    fn prop_a_mutated_runs_file_never_panics_and_what_parses_round_trips(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..12)
    ) {
        parse_runs(&mutated(one_run(), &edits));
    }

    #[test]
    fn prop_a_manifest_that_parses_is_valid(
        edits in proptest::collection::vec((any::<usize>(), any::<u8>(), any::<u8>()), 1..8)
    ) {
        let m = Manifest::new("x", &config::Selection::default(), 3).with_build("b");
        let text = serde_json::to_string(&m).unwrap();
        if let Ok(m) = serde_json::from_slice::<Manifest>(&mutated(&text, &edits)) {
            prop_assert!(m.validate().is_ok(), "{m:?}");
        }
    }
}
