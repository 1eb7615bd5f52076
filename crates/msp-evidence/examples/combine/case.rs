//! The `combine` example's work: a JSON case in, a JSON result (or error) out, line by line.
//!
//! Kept apart from `main.rs` so that `tests/combine_example.rs` can include and test it.

use std::io::{self, BufRead, Write};

use msp_evidence::{
    ConjunctiveMass, EvidenceError, FocalSet, MassFunction, NamedFrame, combine, rules,
};
use serde::{Deserialize, Serialize};

/// A case: `{"frame": ["a", ...], "sources": [[{"set": ["a"], "mass": 0.6}, ...], ...],
/// "rule": "dempster"}` (the rule optional).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Case {
    frame: Vec<String>,
    sources: Vec<Vec<Focal>>,
    #[serde(default)]
    rule: Rule,
}

/// The combination rule of a case.
#[derive(Deserialize, Default, Clone, Copy)]
#[serde(rename_all = "snake_case")]
enum Rule {
    /// Dempster's rule (the default).
    #[default]
    Dempster,
    /// The unnormalised conjunctive rule (the empty set keeps the conflict).
    Conjunctive,
    /// The disjunctive rule.
    Disjunctive,
    /// Yager's rule (conflict to Θ).
    Yager,
    /// Dubois and Prade's rule (conflict to the unions).
    DuboisPrade,
    /// PCR6 (conflict back to the sets that made it).
    Pcr6,
    /// Denœux's cautious rule (non-dogmatic sources; the empty set keeps the conflict).
    Cautious,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Focal {
    set: Vec<String>,
    mass: f64,
}

#[derive(Serialize)]
struct Output {
    combined: Vec<SetMass>,
    conflict: f64,
    belief: Vec<SetValue>,
    plausibility: Vec<SetValue>,
    pignistic: Vec<ElementProbability>,
}

#[derive(Serialize)]
struct SetMass {
    set: Vec<String>,
    mass: f64,
}

#[derive(Serialize)]
struct SetValue {
    set: Vec<String>,
    value: f64,
}

#[derive(Serialize)]
struct ElementProbability {
    element: String,
    p: f64,
}

#[derive(Serialize)]
struct Failure {
    error: String,
}

/// The longest input line read, bytes (16 MiB): a longer line is answered with an error and
/// skipped without being held in memory.
pub const MAX_LINE_BYTES: usize = 16 << 20;

/// Answers every line of `input` on `output`, one line each, in order: the result, or
/// `{"error": "..."}` for a line that fails (malformed, invalid masses, too large to combine,
/// longer than `max_line` bytes, not UTF-8), and the next line is answered all the same.
///
/// # Errors
/// Only an I/O error of `input` or `output`.
pub fn answer_all(
    mut input: impl BufRead,
    mut output: impl Write,
    max_line: usize,
) -> io::Result<()> {
    let mut buffer = Vec::new();
    loop {
        buffer.clear();
        let limit = u64::try_from(max_line)
            .unwrap_or(u64::MAX)
            .saturating_add(1);
        if io::Read::take(&mut input, limit).read_until(b'\n', &mut buffer)? == 0 {
            break;
        }
        let answer = if buffer.len() > max_line && !buffer.ends_with(b"\n") {
            skip_line(&mut input)?;
            error_line(&format!("line longer than {max_line} bytes: skipped"))
        } else {
            let line = buffer.strip_suffix(b"\n").unwrap_or(&buffer);
            let line = line.strip_suffix(b"\r").unwrap_or(line);
            match std::str::from_utf8(line) {
                Ok(text) => process_line(text),
                Err(e) => error_line(&format!("line is not valid UTF-8: {e}")),
            }
        };
        writeln!(output, "{answer}")?;
    }
    output.flush()
}

/// Reads through the end of the current line (its newline included) without keeping it.
fn skip_line(input: &mut impl BufRead) -> io::Result<()> {
    loop {
        let chunk = input.fill_buf()?;
        if chunk.is_empty() {
            return Ok(());
        }
        match chunk.iter().position(|&b| b == b'\n') {
            Some(i) => {
                input.consume(i + 1);
                return Ok(());
            }
            None => {
                let n = chunk.len();
                input.consume(n);
            }
        }
    }
}

/// The output line for one input line: the result, or `{"error": "..."}` naming the problem.
pub fn process_line(line: &str) -> String {
    match evaluate(line) {
        Ok(output) => serde_json::to_string(&output)
            .unwrap_or_else(|e| error_line(&format!("cannot write the result: {e}"))),
        Err(error) => error_line(&error),
    }
}

/// The line `{"error": message}`.
pub fn error_line(message: &str) -> String {
    let failure = Failure {
        error: message.to_owned(),
    };
    // A struct of one string always serialises.
    serde_json::to_string(&failure).unwrap_or_else(|_| r#"{"error": "unprintable error"}"#.into())
}

fn evaluate(line: &str) -> Result<Output, String> {
    if line.trim().is_empty() {
        return Err("empty line: expected one JSON case".into());
    }
    let case: Case = serde_json::from_str(line).map_err(|e| format!("invalid case: {e}"))?;
    let frame = NamedFrame::new(case.frame.iter().cloned()).map_err(|e| format!("frame: {e}"))?;
    if case.sources.is_empty() {
        return Err("sources: no sources to combine".into());
    }
    let sources = case
        .sources
        .iter()
        .enumerate()
        .map(|(i, focal)| source(&frame, focal).map_err(|e| format!("sources[{i}]: {e}")))
        .collect::<Result<Vec<_>, _>>()?;
    let failed = |e: EvidenceError| match e {
        EvidenceError::TotalConflict => e.to_string(),
        other => format!("combination: {other}"),
    };
    // The conflict κ of the sources' conjunctive combination, whatever the rule.
    let conflict = combine::conjunctive_all(&sources)
        .map_err(failed)?
        .conflict();
    // The combined masses (the empty set listed when an unnormalised rule keeps mass on it),
    // and the normalised mass function the measures are computed on.
    let unnormalised =
        |c: ConjunctiveMass| -> Result<(Vec<(FocalSet, f64)>, MassFunction), String> {
            Ok((c.focal_sets().collect(), c.normalise().map_err(failed)?))
        };
    let normalised = |m: MassFunction| (m.focal_sets().collect::<Vec<_>>(), m);
    let (combined, m) = match case.rule {
        Rule::Dempster => normalised(combine::dempster_all(&sources).map_err(failed)?.mass),
        Rule::Conjunctive => unnormalised(combine::conjunctive_all(&sources).map_err(failed)?)?,
        Rule::Disjunctive => normalised(combine::disjunctive_all(&sources).map_err(failed)?),
        Rule::Yager => normalised(combine::yager(&sources).map_err(failed)?),
        Rule::DuboisPrade => normalised(rules::dubois_prade(&sources).map_err(failed)?),
        Rule::Pcr6 => normalised(rules::pcr6(&sources).map_err(failed)?),
        Rule::Cautious => unnormalised(rules::cautious_all(&sources).map_err(failed)?)?,
    };
    let m = &m;
    let names = |set: FocalSet| frame.names_of(set).into_iter().map(String::from).collect();
    let over_focal = |measure: &dyn Fn(FocalSet) -> f64| {
        m.focal_sets()
            .map(|(set, _)| SetValue {
                set: names(set),
                value: measure(set),
            })
            .collect()
    };
    let pignistic = m.pignistic();
    Ok(Output {
        combined: combined
            .into_iter()
            .map(|(set, mass)| SetMass {
                set: names(set),
                mass,
            })
            .collect(),
        conflict,
        belief: over_focal(&|set| m.belief(set)),
        plausibility: over_focal(&|set| m.plausibility(set)),
        pignistic: frame
            .names()
            .iter()
            .enumerate()
            .map(|(i, name)| ElementProbability {
                element: name.clone(),
                p: pignistic.probability(i),
            })
            .collect(),
    })
}

fn source(frame: &NamedFrame, focal: &[Focal]) -> Result<MassFunction, EvidenceError> {
    let masses = focal
        .iter()
        .map(|f| Ok((frame.set(&f.set)?, f.mass)))
        .collect::<Result<Vec<_>, EvidenceError>>()?;
    MassFunction::new(frame.frame(), masses)
}
