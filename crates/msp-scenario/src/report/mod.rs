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

/// The file that holds each run's line as soon as the run is done, in the order runs finish:
/// what an interrupted batch leaves (`cargo xtask merge` turns it into a report). Removed once
/// the full report is written.
pub const PARTIAL_FILE: &str = "runs.partial.jsonl";

/// The files of a report that [`prepare`] removes before a new batch.
const REPORT_FILES: [&str; 2] = ["runs.jsonl", "summary.md"];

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
    prepare_resumed(dir, manifest, &[])
}

/// [`prepare`] for a resumed batch: the partial file starts with `carried`, the runs an
/// earlier, interrupted batch finished (read from this folder by
/// [`crate::manifest::recorded`]). The new partial file replaces the old one in one rename
/// before any other file is removed, so no finished run is lost at any moment.
///
/// # Errors
/// As [`prepare`].
pub fn prepare_resumed(
    dir: &Path,
    manifest: &crate::manifest::Manifest,
    carried: &[RunResult],
) -> Result<PartialLog> {
    std::fs::create_dir_all(dir).map_err(|e| ScenarioError::io(dir, e))?;
    let path = dir.join(PARTIAL_FILE);
    let fresh = dir.join(format!("{PARTIAL_FILE}.new"));
    std::fs::write(&fresh, to_jsonl(carried)?).map_err(|e| ScenarioError::io(&fresh, e))?;
    std::fs::rename(&fresh, &path).map_err(|e| ScenarioError::io(&path, e))?;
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
    let file = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .map_err(|e| ScenarioError::io(&path, e))?;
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
/// The files are written into a fresh folder inside `dir` first and then renamed into place,
/// plots first and `runs.jsonl` last, so a report interrupted while being written never
/// leaves a mixture of two batches' files ([`prepare`] has removed the earlier batch's).
///
/// # Errors
/// [`ScenarioError::Io`] naming the path that could not be written.
pub fn write(dir: &Path, results: &[RunResult]) -> Result<Report> {
    write_with(dir, results, None)
}

/// Writes the report of an interrupted batch: `results` are the runs that finished of a
/// batch of `total`, and `summary.md` opens by saying so (`Partial report: K of N runs`). The
/// partial file is removed: `runs.jsonl` holds every finished run, and `--resume` reads it.
///
/// # Errors
/// [`ScenarioError::Io`] naming the path that could not be written.
pub fn write_partial(dir: &Path, results: &[RunResult], total: usize) -> Result<Report> {
    write_with(dir, results, Some(total))
}

/// The line that marks a partial report's `summary.md`.
pub fn partial_marker(done: usize, total: usize) -> String {
    format!(
        "**Partial report: {done} of {total} runs.** The batch was interrupted; the same \
         command with `--resume` runs the other {} and writes the whole report.\n\n",
        total.saturating_sub(done)
    )
}

fn write_with(dir: &Path, results: &[RunResult], partial_of: Option<usize>) -> Result<Report> {
    let mut results = results.to_vec();
    sort(&mut results);
    let mut report = build(&results);
    if let Some(total) = partial_of {
        let at = report.summary.find('\n').map_or(0, |i| i + 1);
        let at = at + usize::from(report.summary[at..].starts_with('\n'));
        report
            .summary
            .insert_str(at, &partial_marker(results.len(), total));
    }
    let staging = dir.join(format!(".report-{}", std::process::id()));
    if staging.exists() {
        std::fs::remove_dir_all(&staging).map_err(|e| ScenarioError::io(&staging, e))?;
    }
    let staged_plots = staging.join("plots");
    std::fs::create_dir_all(&staged_plots).map_err(|e| ScenarioError::io(&staged_plots, e))?;
    let put = |name: &Path, bytes: &[u8]| {
        let p = staging.join(name);
        std::fs::write(&p, bytes).map_err(|e| ScenarioError::io(&p, e))
    };
    for (name, svg) in &report.plots {
        put(&Path::new("plots").join(name), svg.as_bytes())?;
    }
    put(Path::new("summary.md"), report.summary.as_bytes())?;
    put(Path::new("runs.jsonl"), to_jsonl(&results)?.as_bytes())?;
    let plots_dir = dir.join("plots");
    std::fs::create_dir_all(&plots_dir).map_err(|e| ScenarioError::io(&plots_dir, e))?;
    let rename = |name: &Path| {
        let (from, to) = (staging.join(name), dir.join(name));
        std::fs::rename(&from, &to).map_err(|e| ScenarioError::io(&to, e))
    };
    for (name, _) in &report.plots {
        rename(&Path::new("plots").join(name))?;
    }
    rename(Path::new("summary.md"))?;
    rename(Path::new("runs.jsonl"))?;
    std::fs::remove_dir_all(&staging).map_err(|e| ScenarioError::io(&staging, e))?;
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
    let diverged = results
        .iter()
        .filter(|r| matches!(r.status, RunStatus::Diverged(_)))
        .count();
    let stopped = results.iter().filter(|r| r.safe_stop.is_some()).count();
    let _ = writeln!(
        md,
        "{} runs; {} failed to run; {} diverged (the simulated plant); {} ended in a safe stop of the safety layer (every \
         method's commands pass it: msp_control::safety). Every run is seeded: `runs.jsonl` \
         holds each run's full spec, so any line can be re-run. Success: Finish decided while \
         the plant's ground truth said finished (seated, preload held for the dwell), within \
         the run's duration, with the contact force below F_max = 10 N.\n",
        results.len(),
        failed,
        diverged,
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
    let failures: Vec<&RunResult> = results.iter().filter(|r| r.status.cut_short()).collect();
    if !failures.is_empty() {
        md.push_str("## Runs that failed or diverged\n\n");
        for r in failures {
            let how = if matches!(r.status, RunStatus::Failed(_)) {
                "failed to run"
            } else {
                "diverged"
            };
            let _ = writeln!(
                md,
                "- `{}` #{} (seed {}), {how}: {}",
                r.spec.scenario,
                r.spec.index,
                r.spec.seed,
                r.status.message().unwrap_or_default()
            );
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
