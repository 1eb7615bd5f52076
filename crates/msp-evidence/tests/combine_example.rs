//! The per-line logic of `examples/combine`, included from the example's own source.
#![cfg(test)]

#[path = "../examples/combine/case.rs"]
mod case;

use serde_json::Value;

fn run(line: &str) -> Value {
    let out = case::process_line(line);
    assert!(!out.contains('\n'), "one line per case: {out}");
    serde_json::from_str(&out).unwrap()
}

fn error_of(line: &str) -> String {
    run(line)["error"]
        .as_str()
        .unwrap_or_else(|| panic!("no error for {line}"))
        .to_owned()
}

#[test]
fn combines_two_sources() {
    let v = run(r#"{"frame": ["a","b"], "sources": [
        [{"set": ["a"], "mass": 0.6}, {"set": ["a","b"], "mass": 0.4}],
        [{"set": ["b"], "mass": 0.5}, {"set": ["a","b"], "mass": 0.5}]]}"#);
    // κ = 0.3; a 0.3, b 0.2, Θ 0.2 over 0.7.
    assert!((v["conflict"].as_f64().unwrap() - 0.3).abs() < 1e-12);
    let combined = v["combined"].as_array().unwrap();
    assert_eq!(combined.len(), 3);
    assert_eq!(combined[0]["set"], serde_json::json!(["a"]));
    assert!((combined[0]["mass"].as_f64().unwrap() - 3.0 / 7.0).abs() < 1e-12);
    assert_eq!(combined[2]["set"], serde_json::json!(["a", "b"]));
    let belief = v["belief"].as_array().unwrap();
    let plausibility = v["plausibility"].as_array().unwrap();
    assert_eq!(belief.len(), 3);
    assert_eq!(plausibility.len(), 3);
    // pl({a}) = (0.3 + 0.2) / 0.7.
    assert!((plausibility[0]["value"].as_f64().unwrap() - 5.0 / 7.0).abs() < 1e-12);
    assert!((belief[2]["value"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    let pignistic = v["pignistic"].as_array().unwrap();
    assert_eq!(pignistic[0]["element"], "a");
    assert!((pignistic[0]["p"].as_f64().unwrap() - 4.0 / 7.0).abs() < 1e-12);
}

#[test]
fn zadeh_case_and_a_single_source() {
    let v = run(r#"{"frame": ["M","T","C"], "sources": [
        [{"set": ["M"], "mass": 0.99}, {"set": ["T"], "mass": 0.01}],
        [{"set": ["C"], "mass": 0.99}, {"set": ["T"], "mass": 0.01}]]}"#);
    assert_eq!(
        v["combined"],
        serde_json::json!([{"set": ["T"], "mass": 1.0}])
    );
    assert!((v["conflict"].as_f64().unwrap() - 0.9999).abs() < 1e-12);
    let one = run(r#"{"frame": ["x","y"], "sources": [[{"set": ["x","y"], "mass": 1}]]}"#);
    assert_eq!(one["conflict"], 0.0);
    assert_eq!(one["pignistic"][1]["p"], 0.5);
}

#[test]
fn error_lines_are_json() {
    let v: Value = serde_json::from_str(&case::error_line("a \"quoted\" problem")).unwrap();
    assert_eq!(v["error"], "a \"quoted\" problem");
}

#[test]
fn total_conflict_is_reported_on_its_line() {
    let e = error_of(
        r#"{"frame": ["a","b"], "sources": [[{"set": ["a"], "mass": 1}], [{"set": ["b"], "mass": 1}]]}"#,
    );
    assert!(e.starts_with("total conflict"), "{e}");
}

#[test]
fn malformed_lines_name_the_problem() {
    let cases = [
        ("", "empty line"),
        ("not json", "invalid case"),
        (r#"{"frame": ["a"]}"#, "missing field `sources`"),
        (
            r#"{"frame": ["a"], "sources": [], "extra": 1}"#,
            "unknown field `extra`",
        ),
        (r#"{"frame": ["a"], "sources": []}"#, "no sources"),
        (r#"{"frame": [], "sources": [[]]}"#, "frame: frame size 0"),
        (r#"{"frame": ["a","a"], "sources": [[]]}"#, "listed twice"),
        (
            r#"{"frame": ["a","b"], "sources": [[{"set": ["z"], "mass": 1}]]}"#,
            "sources[0]: \"z\" is not an element",
        ),
        (
            r#"{"frame": ["a","b"], "sources": [[{"set": [], "mass": 1}]]}"#,
            "sources[0]: mass 1 on the empty set",
        ),
        (
            r#"{"frame": ["a","b"], "sources": [[{"set": ["a"], "mass": 1}], [{"set": ["a"], "mass": 0.5}]]}"#,
            "sources[1]: masses sum to 0.5",
        ),
        (
            r#"{"frame": ["a","b"], "sources": [[{"set": ["a"], "mass": -1}, {"set": ["b"], "mass": 2}]]}"#,
            "sources[0]: mass of focal set {0} is -1",
        ),
        (
            r#"{"frame": ["a","b"], "sources": [[{"set": ["a"], "mass": 0.5}, {"set": ["a"], "mass": 0.5}]]}"#,
            "sources[0]: focal set {0} is listed twice",
        ),
        (
            r#"{"frame": ["a"], "sources": [[{"set": ["a"], "mass": "1"}]]}"#,
            "invalid type",
        ),
    ];
    for (line, expected) in cases {
        let e = error_of(line);
        assert!(e.contains(expected), "{line}: {e}");
    }
}

#[test]
fn each_rule_of_a_case_combines_by_its_own_law() {
    let case = |rule: &str| {
        run(&format!(
            r#"{{"frame": ["a","b"], "rule": "{rule}", "sources": [
            [{{"set": ["a"], "mass": 0.6}}, {{"set": ["a","b"], "mass": 0.4}}],
            [{{"set": ["b"], "mass": 0.5}}, {{"set": ["a","b"], "mass": 0.5}}]]}}"#
        ))
    };
    let mass_of = |v: &Value, set: Value| -> f64 {
        v["combined"]
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["set"] == set)
            .map_or(0.0, |e| e["mass"].as_f64().unwrap())
    };
    // Products: a∩b = ∅ 0.3, a∩Θ = a 0.3, Θ∩b = b 0.2, Θ∩Θ = Θ 0.2.
    let conj = case("conjunctive");
    assert!((mass_of(&conj, serde_json::json!([])) - 0.3).abs() < 1e-12);
    // Yager and Dubois-Prade put the conflict on Θ = a ∪ b here.
    for rule in ["yager", "dubois_prade"] {
        let v = case(rule);
        assert!(
            (mass_of(&v, serde_json::json!(["a", "b"])) - 0.5).abs() < 1e-12,
            "{rule}"
        );
        assert!(
            (mass_of(&v, serde_json::json!(["a"])) - 0.3).abs() < 1e-12,
            "{rule}"
        );
    }
    // PCR6 returns the 0.3 to a and b in proportion 0.6 : 0.5.
    let p = case("pcr6");
    assert!((mass_of(&p, serde_json::json!(["a"])) - (0.3 + 0.3 * 0.6 / 1.1)).abs() < 1e-12);
    assert!((mass_of(&p, serde_json::json!(["b"])) - (0.2 + 0.3 * 0.5 / 1.1)).abs() < 1e-12);
    // Disjunctive: a∪b everywhere but nothing less.
    let d = case("disjunctive");
    assert!((mass_of(&d, serde_json::json!(["a", "b"])) - 1.0).abs() < 1e-12);
    // Cautious of two simple supports on different sets: their conjunctive combination.
    let c = case("cautious");
    assert!((mass_of(&c, serde_json::json!([])) - 0.3).abs() < 1e-12);
    assert!((mass_of(&c, serde_json::json!(["a"])) - 0.3).abs() < 1e-12);
    // The conflict is the sources' κ whatever the rule; the default is Dempster's.
    for v in [&conj, &p, &d, &c] {
        assert!((v["conflict"].as_f64().unwrap() - 0.3).abs() < 1e-12);
    }
    assert_eq!(
        case("dempster")["combined"],
        run(r#"{"frame": ["a","b"], "sources": [
            [{"set": ["a"], "mass": 0.6}, {"set": ["a","b"], "mass": 0.4}],
            [{"set": ["b"], "mass": 0.5}, {"set": ["a","b"], "mass": 0.5}]]}"#)["combined"]
    );
    assert!(
        error_of(r#"{"frame": ["a"], "rule": "pcr5", "sources": [[{"set": ["a"], "mass": 1}]]}"#)
            .contains("unknown variant")
    );
    // A dogmatic source has no canonical decomposition.
    assert!(
        error_of(
            r#"{"frame": ["a","b"], "rule": "cautious", "sources": [[{"set": ["a"], "mass": 1}]]}"#
        )
        .contains("dogmatic")
    );
}

/// A case on a 64-element frame of five sources, each `Θ \ {j}` for every `j` at 1/64: their
/// combination would hold over eight million focal sets.
fn too_large_case() -> String {
    let names: Vec<String> = (0..64).map(|i| format!("e{i}")).collect();
    let source: Vec<serde_json::Value> = (0..64)
        .map(|j| {
            let set: Vec<&String> = names
                .iter()
                .enumerate()
                .filter(|&(i, _)| i != j)
                .map(|(_, n)| n)
                .collect();
            serde_json::json!({"set": set, "mass": 1.0 / 64.0})
        })
        .collect();
    serde_json::json!({"frame": names, "sources": vec![source; 5]}).to_string()
}

#[test]
fn a_failing_line_is_answered_and_the_next_line_still_is() {
    let valid = r#"{"frame": ["a","b"], "sources": [[{"set": ["a"], "mass": 0.6}, {"set": ["a","b"], "mass": 0.4}]]}"#;
    let long = format!("{{\"frame\": [\"{}\"]}}", "x".repeat(300));
    let input = [
        valid.to_owned(),
        too_large_case(),
        valid.to_owned(),
        "{\"frame\": [\"a\"".to_owned(),
        r#"{"frame": ["a","b"], "sources": [[{"set": ["a"], "mass": 0.6}]]}"#.to_owned(),
        long,
        valid.to_owned(),
    ]
    .join("\n");
    // The example's own limit reads the large case whole: it is refused for its size.
    assert!(too_large_case().len() < case::MAX_LINE_BYTES);
    let limit = too_large_case().len() + 10;
    let mut out = Vec::new();
    // A long line beyond the limit: the limit here is just above the large case's length.
    let input = input.replace(&"x".repeat(300), &"x".repeat(limit));
    case::answer_all(input.as_bytes(), &mut out, limit).unwrap();
    let text = String::from_utf8(out).unwrap();
    let lines: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 7, "{text}");
    for i in [0, 2, 6] {
        assert_eq!(
            lines[i]["combined"][0]["mass"], 0.6,
            "line {i}: {}",
            lines[i]
        );
    }
    let error = |i: usize| lines[i]["error"].as_str().unwrap_or_default().to_owned();
    assert!(
        error(1).contains("focal sets") && error(1).contains("1048576"),
        "{}",
        error(1)
    );
    assert!(error(3).contains("invalid case"), "{}", error(3));
    assert!(error(4).contains("sum to 0.6"), "{}", error(4));
    assert!(error(5).contains("longer than"), "{}", error(5));
    // The last line without a newline, and a line of invalid UTF-8, are answered too.
    let mut out = Vec::new();
    case::answer_all(&b"\xff\xfe\n{}"[..], &mut out, 100).unwrap();
    let text = String::from_utf8(out).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 2, "{text}");
    assert!(
        lines[0].contains("UTF-8") && lines[1].contains("invalid case"),
        "{text}"
    );
}

proptest::proptest! {
    /// Any bytes (the CI side of `fuzz/`'s `combine_line`): one JSON object per input line,
    /// and a result (not an error) never carries `null` for a number.
    #[test]
    fn prop_any_bytes_get_one_json_answer_per_line(
        bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..400)
    ) {
        let mut out = Vec::new();
        case::answer_all(bytes.as_slice(), &mut out, 256).unwrap();
        let text = String::from_utf8(out).unwrap();
        let lines = if bytes.is_empty() {
            0
        } else {
            bytes.split(|b| *b == b'\n').count() - usize::from(bytes.ends_with(b"\n"))
        };
        proptest::prop_assert_eq!(text.lines().count(), lines);
        for line in text.lines() {
            let v: Value = serde_json::from_str(line).unwrap();
            proptest::prop_assert!(v.is_object());
            if v.get("error").is_none() {
                proptest::prop_assert!(!line.contains("null"), "{}", line);
            }
        }
    }
}
