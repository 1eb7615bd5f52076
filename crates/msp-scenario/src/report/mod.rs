//! The report of a batch of runs: `runs.jsonl` (one line per run: its spec and every
//! metric), `summary.md` (per study, our figures beside the paper's, with pass/fail against
//! the paper's bounds) and SVG plots in the form of the paper's figures.
//!
//! The report is a pure function of the set of runs: runs are put in a canonical order
//! first, so one run of the matrix and the merge of its shards give the same files.
//!
//! | module | holds |
//! | --- | --- |
//! | [`tables`] | the headline table, the per-condition tables, the confusion matrices |
//! | [`claims`] | the paper's claims as checks, study by study (the sections of `summary.md`) |
//! | [`figures`] | the SVG plots in the form of the paper's figures |

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Result, ScenarioError};
use crate::metrics::{Confusion, median};
use crate::runner::{RunResult, RunStatus};
use crate::spec::{ErrorAxis, Method, RunSpec, Setting, Study};
use msp_chart::{BarChart, BarGroup, LineChart, Mark, Matrix, Series};

pub mod claims;
pub mod figures;
pub mod tables;

pub use claims::tuning_choice;
pub use tables::headline;

use claims::*;
use figures::*;
use tables::*;

/// The canonical order: by study, scenario, run index.
pub fn sort(results: &mut [RunResult]) {
    results.sort_by(|a, b| {
        (a.spec.study, &a.spec.scenario, a.spec.index).cmp(&(
            b.spec.study,
            &b.spec.scenario,
            b.spec.index,
        ))
    });
}

/// `runs.jsonl`: one JSON object per line.
///
/// # Errors
/// When a result does not serialise (it always does).
pub fn to_jsonl(results: &[RunResult]) -> Result<String> {
    let mut out = String::new();
    for r in results {
        let line = serde_json::to_string(r).map_err(|e| ScenarioError::Record {
            path: "runs.jsonl".into(),
            line: out.lines().count() + 1,
            message: e.to_string(),
        })?;
        out.push_str(&line);
        out.push('\n');
    }
    Ok(out)
}

/// Parses `runs.jsonl` text (`path` names it in errors); blank lines are skipped.
///
/// # Errors
/// [`ScenarioError::Record`] naming the line that does not parse.
pub fn from_jsonl(text: &str, path: &str) -> Result<Vec<RunResult>> {
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| {
            serde_json::from_str(l).map_err(|e| ScenarioError::Record {
                path: path.to_owned(),
                line: i + 1,
                message: e.to_string(),
            })
        })
        .collect()
}

/// Joins several `runs.jsonl` (shards) into one set; a run present twice (same scenario and
/// index) is an error unless both copies are identical. No check that the parts are the
/// shards of one selection: [`crate::manifest::merge_shards`] makes those.
///
/// # Errors
/// [`ScenarioError::Record`] for a conflicting duplicate.
pub fn merge(parts: Vec<Vec<RunResult>>) -> Result<Vec<RunResult>> {
    let mut by_key: BTreeMap<(String, u32), RunResult> = BTreeMap::new();
    for r in parts.into_iter().flatten() {
        let key = (r.spec.scenario.clone(), r.spec.index);
        match by_key.get(&key) {
            Some(existing) if *existing != r => {
                return Err(ScenarioError::Record {
                    path: "merge".into(),
                    line: 0,
                    message: format!(
                        "run `{}` #{} appears twice with different results",
                        key.0, key.1
                    ),
                });
            }
            _ => {
                by_key.insert(key, r);
            }
        }
    }
    let mut out: Vec<RunResult> = by_key.into_values().collect();
    sort(&mut out);
    Ok(out)
}

/// The files of a report: `summary.md` and the plots (file name, SVG).
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// `summary.md`.
    pub summary: String,
    /// `plots/<name>.svg`.
    pub plots: Vec<(String, String)>,
}

/// Writes `runs.jsonl`, `summary.md` and `plots/*.svg` into `dir` (created if missing).
///
/// # Errors
/// [`ScenarioError::Io`] naming the file.
/// The file that holds each run's line as soon as the run is done, in the order runs finish:
/// what an interrupted batch leaves (`cargo xtask merge` turns it into a report). Removed once
/// the full report is written.
pub const PARTIAL_FILE: &str = "runs.partial.jsonl";

/// The files of a report that [`prepare`] removes before a new batch.
const REPORT_FILES: [&str; 3] = ["runs.jsonl", "summary.md", PARTIAL_FILE];

/// Readies `dir` for a new batch before any run starts: creates it, removes an earlier
/// report's files (its `runs.jsonl`, `summary.md`, plots and partial file), so a report that
/// is there afterwards is this batch's, writes the batch's `manifest` (so that even an
/// interrupted batch's partial file can be merged), and opens the partial file, which proves
/// the directory writable.
///
/// # Errors
/// [`ScenarioError::Io`] naming the path: `dir` is a file, its parent is missing and cannot
/// be created, or it cannot be written.
pub fn prepare(dir: &Path, manifest: &crate::manifest::Manifest) -> Result<PartialLog> {
    std::fs::create_dir_all(dir).map_err(|e| ScenarioError::io(dir, e))?;
    for name in REPORT_FILES {
        let p = dir.join(name);
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| ScenarioError::io(&p, e))?;
        }
    }
    let plots = dir.join("plots");
    if plots.is_dir() {
        let entries = std::fs::read_dir(&plots).map_err(|e| ScenarioError::io(&plots, e))?;
        for entry in entries.flatten() {
            let p = entry.path();
            if p.extension().is_some_and(|x| x == "svg") {
                std::fs::remove_file(&p).map_err(|e| ScenarioError::io(&p, e))?;
            }
        }
    }
    manifest.write(dir)?;
    let path = dir.join(PARTIAL_FILE);
    let file = std::fs::File::create(&path).map_err(|e| ScenarioError::io(&path, e))?;
    Ok(PartialLog {
        path,
        file: std::sync::Mutex::new(file),
    })
}

/// Each finished run's line, appended and flushed as the run ends ([`PARTIAL_FILE`]).
#[derive(Debug)]
pub struct PartialLog {
    path: std::path::PathBuf,
    file: std::sync::Mutex<std::fs::File>,
}

impl PartialLog {
    /// Appends `result`'s line (safe from several threads).
    ///
    /// # Errors
    /// [`ScenarioError::Io`] when the line cannot be written.
    pub fn append(&self, result: &RunResult) -> Result<()> {
        use std::io::Write as _;
        let line = to_jsonl(std::slice::from_ref(result))?;
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.write_all(line.as_bytes())
            .and_then(|()| f.flush())
            .map_err(|e| ScenarioError::io(&self.path, e))
    }

    /// The partial file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Writes the report of `results` to `dir` and removes the partial file of the batch.
///
/// # Errors
/// [`ScenarioError::Io`] naming the path that could not be written.
pub fn write(dir: &Path, results: &[RunResult]) -> Result<Report> {
    let mut results = results.to_vec();
    sort(&mut results);
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir).map_err(|e| ScenarioError::io(&plots_dir, e))?;
    let jsonl = dir.join("runs.jsonl");
    std::fs::write(&jsonl, to_jsonl(&results)?).map_err(|e| ScenarioError::io(&jsonl, e))?;
    let report = build(&results);
    let summary = dir.join("summary.md");
    std::fs::write(&summary, &report.summary).map_err(|e| ScenarioError::io(&summary, e))?;
    for (name, svg) in &report.plots {
        let p = plots_dir.join(name);
        std::fs::write(&p, svg).map_err(|e| ScenarioError::io(&p, e))?;
    }
    let partial = dir.join(PARTIAL_FILE);
    if partial.exists() {
        std::fs::remove_file(&partial).map_err(|e| ScenarioError::io(&partial, e))?;
    }
    Ok(report)
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => "-".into(),
    }
}

fn mean(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let (mut s, mut n) = (0.0, 0u32);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        s += v;
        n += 1;
    }
    (n > 0).then(|| s / f64::from(n))
}

fn max(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))))
}

/// `k` of `n` with the rate and its 95 % Wilson score interval, so a reader knows what `n`
/// runs can and cannot show.
fn pct(k: usize, n: usize) -> String {
    match wilson(k, n) {
        None => "-".into(),
        Some((lo, hi)) => format!(
            "{k}/{n} ({:.0} %, CI {:.0}-{:.0} %)",
            100.0 * k as f64 / n as f64,
            100.0 * lo,
            100.0 * hi
        ),
    }
}

/// The 95 % Wilson score interval of a proportion `k / n` (`z = 1.96`): `None` for `n = 0`.
pub fn wilson(k: usize, n: usize) -> Option<(f64, f64)> {
    if n == 0 {
        return None;
    }
    let (k, n) = (k.min(n) as f64, n as f64);
    let z = 1.959_963_984_540_054_f64;
    let p = k / n;
    let z2n = z * z / n;
    let centre = (p + z2n / 2.0) / (1.0 + z2n);
    let half = z / (1.0 + z2n) * (p * (1.0 - p) / n + z2n / (4.0 * n)).sqrt();
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

fn of_study(results: &[RunResult], study: Study) -> Vec<&RunResult> {
    results.iter().filter(|r| r.spec.study == study).collect()
}

fn msp_imp<'a>(runs: &[&'a RunResult]) -> Vec<&'a RunResult> {
    runs.iter()
        .copied()
        .filter(|r| r.spec.method == Method::MspImpedance)
        .collect()
}

/// Builds the summary and the plots (the runs in canonical order).
pub fn build(results: &[RunResult]) -> Report {
    let mut md = String::new();
    md.push_str("# MSP scenario report\n\n");
    let failed = results
        .iter()
        .filter(|r| matches!(r.status, RunStatus::Failed(_)))
        .count();
    let stopped = results.iter().filter(|r| r.safe_stop.is_some()).count();
    let _ = writeln!(
        md,
        "{} runs; {} failed to run; {} ended in a safe stop of the safety layer (every \
         method's commands pass it: msp_control::safety). Every run is seeded: `runs.jsonl` \
         holds each run's full spec, so any line can be re-run. Success: Finish decided while \
         the plant's ground truth said finished (seated, preload held for the dwell), within \
         the run's duration, with the contact force below F_max = 10 N.\n",
        results.len(),
        failed,
        stopped
    );
    headline(&mut md, results);
    for study in Study::ALL {
        let runs = of_study(results, study);
        if runs.is_empty() {
            continue;
        }
        let _ = writeln!(md, "## {}\n", study.title());
        match study {
            Study::Simulation => simulation(&mut md, &runs),
            Study::Dynamic => dynamic(&mut md, &runs),
            Study::Comparison => comparison(&mut md, &runs),
            Study::Ablation => ablation(&mut md, &runs),
            Study::Stress => {}
            Study::Tuning => tuning(&mut md, &runs),
            Study::Ur3Dynamic => ur3_dynamic(&mut md, &runs),
            Study::Ur3Comparison => comparison(&mut md, &runs),
        }
        table(&mut md, &runs);
    }
    faults(&mut md, results);
    let failures: Vec<&RunResult> = results
        .iter()
        .filter(|r| matches!(r.status, RunStatus::Failed(_)))
        .collect();
    if !failures.is_empty() {
        md.push_str("## Runs that failed\n\n");
        for r in failures {
            if let RunStatus::Failed(m) = &r.status {
                let _ = writeln!(
                    md,
                    "- `{}` #{} (seed {}): {m}",
                    r.spec.scenario, r.spec.index, r.spec.seed
                );
            }
        }
        md.push('\n');
    }
    let stops: Vec<&RunResult> = results.iter().filter(|r| r.safe_stop.is_some()).collect();
    if !stops.is_empty() {
        md.push_str(
            "## Runs the safety layer stopped

",
        );
        for r in stops {
            if let Some(reason) = &r.safe_stop {
                let _ = writeln!(
                    md,
                    "- `{}` #{} (seed {}): {reason:?}",
                    r.spec.scenario, r.spec.index, r.spec.seed
                );
            }
        }
        md.push('\n');
    }
    Report {
        summary: md,
        plots: plots(results),
    }
}

#[cfg(test)]
/// A finished run of `method` with the knob at `value`, a success or not, seated or not,
/// its peak force.
pub(super) fn tuning_run(
    method: Method,
    value: f64,
    success: bool,
    seated: bool,
    peak: f64,
) -> RunResult {
    let spec = RunSpec {
        method,
        study: Study::Tuning,
        approach_speed_mm_s: Some(value),
        ..RunSpec::default()
    };
    let mut r = crate::runner::failed_for_tests(&spec);
    r.status = crate::runner::RunStatus::Finished;
    r.success = success;
    r.seated_at_s = seated.then_some(1.0);
    r.peak_force_n = peak;
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_intervals_match_the_closed_form_and_published_values() {
        // 5 of 10: 0.2366-0.7634 (Newcombe 1998, Table I's method 3 gives the same).
        let (lo, hi) = wilson(5, 10).unwrap();
        assert!(
            (lo - 0.2366).abs() < 1e-4 && (hi - 0.7634).abs() < 1e-4,
            "{lo} {hi}"
        );
        // 0 of n: the upper bound is z^2 / (n + z^2); n of n mirrors it.
        let z2 = 1.959_963_984_540_054_f64.powi(2);
        let (lo, hi) = wilson(0, 10).unwrap();
        assert_eq!(lo, 0.0);
        assert!((hi - z2 / (10.0 + z2)).abs() < 1e-12);
        let (lo, hi) = wilson(10, 10).unwrap();
        assert!((lo - 10.0 / (10.0 + z2)).abs() < 1e-12 && (hi - 1.0).abs() < 1e-12);
        // 200 of 200 cannot show better than 98.1 %.
        assert!((wilson(200, 200).unwrap().0 - 0.9812).abs() < 1e-4);
        assert!(wilson(0, 0).is_none());
        assert_eq!(pct(5, 10), "5/10 (50 %, CI 24-76 %)");
        assert_eq!(pct(0, 0), "-");
    }
}
