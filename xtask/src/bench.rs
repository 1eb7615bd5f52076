//! `cargo xtask bench [FILTER]`: runs the workspace's criterion benchmarks with short timings and
//! writes their medians and least times to `target/msp-bench.json`, the figures
//! `docs/performance.md` quotes, with the wall times of the quick matrix (median and least of
//! five) and of the default matrix (one run) as `matrix/quick` and `matrix/default` (`n`: the
//! matrix's runs).
//!
//! The medians are read from criterion's saved estimates, `<criterion>/<dir>/new/estimates.json`
//! (`median.point_estimate`, in ns), with the benchmark's id from `new/benchmark.json`
//! (`full_id`; the directory names are sanitised, so the path is never parsed). The least time
//! is the least of criterion's samples, `new/sample.json` (`times[i] / iters[i]`: each sample
//! the mean of many consecutive iterations), the figure that a shared machine's noise leaves
//! alone where it moves the median. Only results written by this run count: an
//! `estimates.json` older than the run's start is skipped, so a stale figure never leaks into
//! the file.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::time::SystemTime;

use serde_json::Value;

/// Criterion's command-line options: timings for a run that finishes in a few minutes on two
/// cores (criterion's defaults are 3 s warm-up and 5 s measurement per benchmark), and a baseline
/// of its own so these short runs never replace the `base` that a crate's own `cargo bench`
/// compares against (criterion still writes `new/`, which is what is read).
const CRITERION_ARGS: [&str; 7] = [
    "--warm-up-time",
    "1",
    "--measurement-time",
    "2",
    "--noplot",
    "--save-baseline",
    "xtask",
];

/// Benchmark groups whose last id segment is a particle count (`n` in the output).
const PARTICLE_GROUPS: [&str; 2] = ["estimate/update/", "msp/cycle/"];

/// Criterion ids every full run must produce.
const REQUIRED: [&str; 25] = [
    "evidence/combine/2",
    "evidence/combine/10",
    "estimate/update/exact/256",
    "estimate/update/exact/1000",
    "estimate/update/exact/4096",
    "estimate/update/hmc/256",
    "estimate/update/hmc/1000",
    "estimate/update/hmc/4096",
    "correct/step",
    "plant/step/free",
    "plant/step/contact",
    "control/step",
    "msp/cycle/1000",
    "ur3/fk",
    "ur3/ik",
    "ur3/jacobian",
    "ur3/dynamics",
    "ur3/plant_100_steps",
    "ur3/sim_period",
    "rtde/decode_58",
    "rtde/encode_58",
    "vision/render",
    "vision/extract",
    "matrix/quick",
    "matrix/default",
];

/// Times of the quick matrix taken (the median is recorded); the default matrix runs once.
const QUICK_MATRIX_RUNS: usize = 5;

/// One benchmark's result.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Entry {
    /// Criterion's full id (`estimate/update/exact/256`).
    id: String,
    /// The name written to the JSON file (`estimate/update/exact`).
    name: String,
    /// The particle count, for the particle groups only.
    n: Option<u64>,
    /// Criterion's median estimate, ns.
    median_ns: f64,
    /// The least of criterion's sample means, ns (of the timed runs, for the matrices).
    least_ns: f64,
}

/// The task: run the benchmarks, collect this run's medians, check the required ids, write
/// `<target>/msp-bench.json` and print the table.
pub(crate) fn bench(filter: Option<&str>) -> Result<(), String> {
    let target = target_dir()?;
    let criterion =
        std::env::var_os("CRITERION_HOME").map_or_else(|| target.join("criterion"), PathBuf::from);

    let started = std::time::Instant::now();
    let start = SystemTime::now();
    let mut cmd = crate::cargo();
    // Every bench target of every workspace package (no lib or test harnesses, which would
    // reject criterion's options), then criterion's options and the filter.
    cmd.args(["bench", "--workspace", "--bench", "*", "--"]);
    cmd.args(CRITERION_ARGS);
    cmd.args(filter);
    crate::run(cmd)?;

    let mut entries = collect(&criterion, start)?;
    if filter.is_none_or(|f| "matrix/quick matrix/default".contains(f)) {
        entries.extend(matrix_times()?);
    }
    if !entries.is_empty() {
        print!("{}", table(&entries));
    }
    let out = target.join("msp-bench.json");
    check_required(&entries, filter).map_err(|e| format!("{e}; {} not written", out.display()))?;
    fs::write(&out, to_json(&entries))
        .map_err(|e| format!("could not write {}: {e}", out.display()))?;
    println!(
        "{} benchmarks in {:.0} s; wrote {}",
        entries.len(),
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// The wall times of the quick matrix (median of [`QUICK_MATRIX_RUNS`]) and of the default
/// matrix (one run), in-process on every core as `cargo xtask scenarios` runs them; the
/// results are dropped. `n` is the number of runs in the matrix.
fn matrix_times() -> Result<Vec<Entry>, String> {
    use msp_scenario::config;
    let threads = std::thread::available_parallelism().map_or(1, usize::from);
    let time = |text: &str, name: &str| -> Result<(usize, f64), String> {
        let parsed = config::parse(text, name).map_err(|e| e.to_string())?;
        let runs =
            config::select(&parsed, &config::Selection::default()).map_err(|e| e.to_string())?;
        let t0 = std::time::Instant::now();
        let results = msp_scenario::run_many(&runs, threads, &|_| {});
        let ns = t0.elapsed().as_secs_f64() * 1e9;
        let failed = results
            .iter()
            .filter(|r| matches!(r.status, msp_scenario::RunStatus::Failed(_)))
            .count();
        eprintln!(
            "xtask: {name}: {} runs in {:.2} s ({failed} failed to run)",
            runs.len(),
            ns * 1e-9
        );
        Ok((runs.len(), ns))
    };
    let mut quick = Vec::with_capacity(QUICK_MATRIX_RUNS);
    let mut quick_runs = 0;
    for _ in 0..QUICK_MATRIX_RUNS {
        let (n, ns) = time(config::QUICK_MATRIX, "scenarios/quick.toml")?;
        quick_runs = n;
        quick.push(ns);
    }
    quick.sort_by(f64::total_cmp);
    let (default_runs, default_ns) = time(config::DEFAULT_MATRIX, "scenarios/default.toml")?;
    let entry = |id: &str, n: usize, median_ns: f64, least_ns: f64| Entry {
        id: id.to_owned(),
        name: id.to_owned(),
        n: Some(n as u64),
        median_ns,
        least_ns,
    };
    Ok(vec![
        entry(
            "matrix/quick",
            quick_runs,
            quick[QUICK_MATRIX_RUNS / 2],
            quick[0],
        ),
        entry("matrix/default", default_runs, default_ns, default_ns),
    ])
}

/// The workspace's target directory, as cargo reports it (honours `CARGO_TARGET_DIR` and
/// `build.target-dir`).
fn target_dir() -> Result<PathBuf, String> {
    let mut cmd = crate::cargo();
    cmd.args(["metadata", "--no-deps", "--format-version", "1"]);
    let output = cmd
        .output()
        .map_err(|e| format!("could not start `cargo metadata`: {e}"))?;
    if !output.status.success() {
        return Err(format!(
            "`cargo metadata` failed ({}): {}",
            output.status,
            String::from_utf8_lossy(&output.stderr)
        ));
    }
    let meta: Value = serde_json::from_slice(&output.stdout)
        .map_err(|e| format!("`cargo metadata` printed invalid JSON: {e}"))?;
    meta.get("target_directory")
        .and_then(Value::as_str)
        .map(PathBuf::from)
        .ok_or_else(|| "`cargo metadata` gave no `target_directory`".into())
}

/// Splits a criterion id into the output's name and particle count: the last segment is `n`
/// only for the particle groups (`estimate/update/exact/256` gives `estimate/update/exact` and
/// 256, `msp/cycle/1000` gives `msp/cycle` and 1000); every other id is its own name with no
/// `n` (`evidence/combine/2`: 2 is a count of sources, not of particles).
pub(crate) fn parse_id(id: &str) -> (String, Option<u64>) {
    if let Some((head, last)) = id.rsplit_once('/') {
        let grouped = PARTICLE_GROUPS.iter().any(|g| id.starts_with(g));
        if grouped
            && !last.is_empty()
            && last.bytes().all(|b| b.is_ascii_digit())
            && let Ok(n) = last.parse()
        {
            return (head.to_owned(), Some(n));
        }
    }
    (id.to_owned(), None)
}

/// Every result under `criterion` whose `new/estimates.json` was written at or after `start`,
/// sorted by name and `n`. Stale results are skipped; an unreadable or malformed fresh file is
/// an error naming the file. A missing directory holds no results (criterion creates it only
/// once a benchmark has run).
pub(crate) fn collect(criterion: &Path, start: SystemTime) -> Result<Vec<Entry>, String> {
    let mut dirs = Vec::new();
    if !criterion.exists() {
        return Ok(Vec::new());
    }
    find_new_dirs(criterion, &mut dirs)?;
    let mut entries: Vec<Entry> = Vec::new();
    for dir in dirs {
        let estimates = dir.join("estimates.json");
        let modified = fs::metadata(&estimates)
            .and_then(|m| m.modified())
            .map_err(|e| format!("{}: {e}", estimates.display()))?;
        if modified < start {
            continue;
        }
        let benchmark = dir.join("benchmark.json");
        let id = read_json(&benchmark)?
            .get("full_id")
            .and_then(Value::as_str)
            .map(str::to_owned)
            .ok_or_else(|| format!("{}: no string field `full_id`", benchmark.display()))?;
        let median_ns = read_json(&estimates)?
            .get("median")
            .and_then(|m| m.get("point_estimate"))
            .and_then(Value::as_f64)
            .ok_or_else(|| {
                format!(
                    "{}: no number field `median.point_estimate`",
                    estimates.display()
                )
            })?;
        if !(median_ns.is_finite() && median_ns > 0.0) {
            return Err(format!(
                "{}: `median.point_estimate` is {median_ns}, not a positive time",
                estimates.display()
            ));
        }
        let least_ns = least_sample(&dir.join("sample.json"))?;
        if let Some(other) = entries.iter().find(|e| e.id == id) {
            return Err(format!(
                "{}: id `{id}` appears twice in this run (also {} ns)",
                benchmark.display(),
                other.median_ns
            ));
        }
        let (name, n) = parse_id(&id);
        entries.push(Entry {
            id,
            name,
            n,
            median_ns,
            least_ns,
        });
    }
    entries.sort_by(|a, b| a.name.cmp(&b.name).then(a.n.cmp(&b.n)));
    Ok(entries)
}

/// The least per-iteration time of criterion's samples (`times[i] / iters[i]`, ns) in
/// `sample.json`; an error naming the file when it is unreadable, the two arrays are missing,
/// empty or of different lengths, or a sample is not a positive time.
fn least_sample(path: &Path) -> Result<f64, String> {
    let sample = read_json(path)?;
    let array = |key: &str| -> Result<Vec<f64>, String> {
        sample
            .get(key)
            .and_then(Value::as_array)
            .and_then(|a| a.iter().map(Value::as_f64).collect::<Option<Vec<f64>>>())
            .ok_or_else(|| format!("{}: no number array `{key}`", path.display()))
    };
    let (iters, times) = (array("iters")?, array("times")?);
    if iters.is_empty() || iters.len() != times.len() {
        return Err(format!(
            "{}: `iters` ({}) and `times` ({}) are not samples of one run",
            path.display(),
            iters.len(),
            times.len()
        ));
    }
    let mut least = f64::INFINITY;
    for (i, (&n, &t)) in iters.iter().zip(&times).enumerate() {
        let per = t / n;
        if !(n > 0.0 && per.is_finite() && per > 0.0) {
            return Err(format!(
                "{}: sample {i} ({t} ns over {n} iterations) is not a positive time",
                path.display()
            ));
        }
        least = least.min(per);
    }
    Ok(least)
}

/// Collects every `new` directory holding an `estimates.json` below `dir` (criterion nests
/// groups: `estimate_update_exact/256/new`).
fn find_new_dirs(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), String> {
    let read = fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    let mut children = Vec::new();
    for item in read {
        let item = item.map_err(|e| format!("{}: {e}", dir.display()))?;
        let kind = item
            .file_type()
            .map_err(|e| format!("{}: {e}", item.path().display()))?;
        if kind.is_dir() {
            children.push(item.path());
        }
    }
    children.sort();
    for child in children {
        if child.file_name().is_some_and(|n| n == "new") {
            if child.join("estimates.json").is_file() {
                out.push(child);
            }
        } else if child.file_name().is_some_and(|n| n != "report") {
            find_new_dirs(&child, out)?;
        }
    }
    Ok(())
}

fn read_json(path: &Path) -> Result<Value, String> {
    let text = fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: invalid JSON: {e}", path.display()))
}

/// Fails naming every required id missing from `entries`; with a filter, only the required ids
/// the filter selects (criterion runs the ids that contain it).
pub(crate) fn check_required(entries: &[Entry], filter: Option<&str>) -> Result<(), String> {
    if entries.is_empty() {
        return Err(match filter {
            Some(f) => format!("no benchmark results from this run (filter `{f}`)"),
            None => "no benchmark results from this run".into(),
        });
    }
    let missing: Vec<&str> = REQUIRED
        .iter()
        .copied()
        .filter(|id| filter.is_none_or(|f| id.contains(f)))
        .filter(|id| !entries.iter().any(|e| e.id == *id))
        .collect();
    if missing.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "required benchmarks missing from this run: {}",
            missing.join(", ")
        ))
    }
}

/// The output file: a JSON list of `{"name", "n", "median_ns", "least_ns"}`, one object a
/// line, keys in that order.
pub(crate) fn to_json(entries: &[Entry]) -> String {
    let lines: Vec<String> = entries
        .iter()
        .map(|e| {
            format!(
                r#"  {{"name": {}, "n": {}, "median_ns": {}, "least_ns": {}}}"#,
                Value::from(e.name.as_str()),
                e.n.map_or(Value::Null, Value::from),
                Value::from(e.median_ns),
                Value::from(e.least_ns)
            )
        })
        .collect();
    if lines.is_empty() {
        "[]\n".to_owned()
    } else {
        format!("[\n{}\n]\n", lines.join(",\n"))
    }
}

/// The printed table: name, n, median and least time with a unit.
pub(crate) fn table(entries: &[Entry]) -> String {
    let width = entries
        .iter()
        .map(|e| e.name.len())
        .chain([4])
        .max()
        .unwrap_or(4);
    let mut s = format!(
        "{:width$}  {:>5}  {:>10}  {:>10}\n",
        "name", "n", "median", "least"
    );
    for e in entries {
        let n = e.n.map_or_else(|| "-".to_owned(), |n| n.to_string());
        let _ = writeln!(
            s,
            "{:width$}  {n:>5}  {:>10}  {:>10}",
            e.name,
            human(e.median_ns),
            human(e.least_ns)
        );
    }
    s
}

/// A duration in ns with three significant digits and a unit (`17.0 ns`, `41.2 us`).
fn human(ns: f64) -> String {
    let (v, unit) = if ns < 1e3 {
        (ns, "ns")
    } else if ns < 1e6 {
        (ns / 1e3, "us")
    } else if ns < 1e9 {
        (ns / 1e6, "ms")
    } else {
        (ns / 1e9, "s")
    };
    let digits = if v < 10.0 {
        2
    } else if v < 100.0 {
        1
    } else {
        0
    };
    format!("{v:.digits$} {unit}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    /// A scratch directory removed on drop.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new(name: &str) -> Self {
            let dir =
                std::env::temp_dir().join(format!("xtask-bench-{name}-{}", std::process::id()));
            let _ = fs::remove_dir_all(&dir);
            fs::create_dir_all(&dir).unwrap();
            Scratch(dir)
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    /// Writes a criterion result as criterion lays it out:
    /// `<dir>/new/{benchmark,estimates,sample}.json`, plus the `base` copy and a `change`
    /// estimate that must be ignored.
    fn write_result(root: &Path, dir: &str, id: &str, median: f64, stale: bool) {
        let new = root.join(dir).join("new");
        fs::create_dir_all(&new).unwrap();
        let benchmark = format!(r#"{{"group_id":"g","function_id":null,"full_id":"{id}"}}"#);
        let estimates = format!(
            r#"{{"mean":{{"point_estimate":{}}},"median":{{"point_estimate":{median},"standard_error":1.0}}}}"#,
            median * 1.1
        );
        fs::write(new.join("benchmark.json"), &benchmark).unwrap();
        fs::write(new.join("estimates.json"), &estimates).unwrap();
        // Three samples of 10, 20 and 30 iterations; the least mean is the median's 0.9.
        let sample = format!(
            r#"{{"sampling_mode":"Linear","iters":[10.0,20.0,30.0],"times":[{},{},{}]}}"#,
            10.0 * median,
            20.0 * median * 0.9,
            30.0 * median * 1.2
        );
        fs::write(new.join("sample.json"), sample).unwrap();
        let base = root.join(dir).join("base");
        fs::create_dir_all(&base).unwrap();
        fs::write(base.join("benchmark.json"), &benchmark).unwrap();
        fs::write(
            base.join("estimates.json"),
            r#"{"median":{"point_estimate":1e12}}"#,
        )
        .unwrap();
        let change = root.join(dir).join("change");
        fs::create_dir_all(&change).unwrap();
        fs::write(change.join("estimates.json"), "not json").unwrap();
        if stale {
            let old = SystemTime::UNIX_EPOCH + Duration::from_secs(1_000_000_000);
            for f in ["benchmark.json", "estimates.json"] {
                fs::File::options()
                    .write(true)
                    .open(new.join(f))
                    .unwrap()
                    .set_modified(old)
                    .unwrap();
            }
        }
    }

    /// Criterion's directory name for an id (slashes of a group kept as nesting only for the
    /// parameter, the rest replaced), to make the paths differ from the ids as they do.
    fn sanitised(id: &str) -> String {
        match parse_id(id) {
            (name, Some(n)) => format!("{}/{n}", name.replace('/', "_")),
            (name, None) => name.replace('/', "_"),
        }
    }

    fn full_tree(root: &Path) {
        for (i, id) in REQUIRED.iter().enumerate() {
            write_result(root, &sanitised(id), id, 100.0 + i as f64, false);
        }
        write_result(
            root,
            "evidence_combine-pairwise/10",
            "evidence/combine-pairwise/10",
            6.7e5,
            false,
        );
        write_result(root, "evidence_decide", "evidence/decide", 148.0, false);
        fs::create_dir_all(root.join("report")).unwrap();
        fs::write(root.join("report").join("index.html"), "<html>").unwrap();
    }

    fn before_now() -> SystemTime {
        SystemTime::now() - Duration::from_secs(60)
    }

    #[test]
    fn ids_split_into_name_and_particle_count() {
        let cases: [(&str, &str, Option<u64>); 10] = [
            (
                "estimate/update/exact/256",
                "estimate/update/exact",
                Some(256),
            ),
            (
                "estimate/update/hmc/4096",
                "estimate/update/hmc",
                Some(4096),
            ),
            ("msp/cycle/1000", "msp/cycle", Some(1000)),
            ("evidence/combine/2", "evidence/combine/2", None),
            ("evidence/combine/10", "evidence/combine/10", None),
            (
                "evidence/combine-pairwise/10",
                "evidence/combine-pairwise/10",
                None,
            ),
            ("correct/step", "correct/step", None),
            (
                "estimate/update/exact/many",
                "estimate/update/exact/many",
                None,
            ),
            ("msp/cycle", "msp/cycle", None),
            ("msp/cycle/+5", "msp/cycle/+5", None),
        ];
        for (id, name, n) in cases {
            assert_eq!(parse_id(id), (name.to_owned(), n), "{id}");
        }
    }

    #[test]
    fn a_full_tree_gives_every_id_sorted_with_its_median() {
        let dir = Scratch::new("full");
        full_tree(&dir.0);
        let entries = collect(&dir.0, before_now()).unwrap();
        assert_eq!(entries.len(), REQUIRED.len() + 2);
        check_required(&entries, None).unwrap();
        let exact: Vec<_> = entries
            .iter()
            .filter(|e| e.name == "estimate/update/exact")
            .map(|e| (e.n, e.median_ns))
            .collect();
        assert_eq!(
            exact,
            [(Some(256), 102.0), (Some(1000), 103.0), (Some(4096), 104.0)]
        );
        // The least of the sample means (the 20-iteration sample's, 0.9 of the median).
        for e in &entries {
            assert!(
                (e.least_ns - 0.9 * e.median_ns).abs() < 1e-9 * e.median_ns,
                "{e:?}"
            );
        }
        let cycle = entries.iter().find(|e| e.name == "msp/cycle").unwrap();
        assert_eq!((cycle.n, cycle.median_ns), (Some(1000), 112.0));
        let two = entries
            .iter()
            .find(|e| e.id == "evidence/combine/2")
            .unwrap();
        assert_eq!((two.name.as_str(), two.n), ("evidence/combine/2", None));
        assert!(
            entries
                .windows(2)
                .all(|w| (&w[0].name, w[0].n) <= (&w[1].name, w[1].n))
        );
    }

    #[test]
    fn stale_results_are_skipped() {
        let dir = Scratch::new("stale");
        full_tree(&dir.0);
        // A leftover from an earlier run, and an id of this run whose figure is old.
        write_result(&dir.0, "ur3_fk", "ur3/fk", 50.0, true);
        fs::remove_dir_all(dir.0.join("control_step")).unwrap();
        write_result(&dir.0, "control_step", "control/step", 7.0, true);
        let entries = collect(&dir.0, before_now()).unwrap();
        assert!(entries.iter().all(|e| e.id != "ur3/fk"));
        assert!(entries.iter().all(|e| e.id != "control/step"));
        let err = check_required(&entries, None).unwrap_err();
        assert!(err.contains("control/step"), "{err}");
        // Everything is stale for a run that starts now.
        let later = collect(&dir.0, SystemTime::now() + Duration::from_secs(5)).unwrap();
        assert!(later.is_empty());
        assert!(check_required(&later, None).is_err());
    }

    #[test]
    fn missing_required_ids_are_all_named() {
        let dir = Scratch::new("missing");
        full_tree(&dir.0);
        fs::remove_dir_all(dir.0.join("estimate_update_hmc").join("4096")).unwrap();
        fs::remove_dir_all(dir.0.join("evidence_combine_2")).unwrap();
        let entries = collect(&dir.0, before_now()).unwrap();
        let err = check_required(&entries, None).unwrap_err();
        assert!(err.contains("estimate/update/hmc/4096"), "{err}");
        assert!(err.contains("evidence/combine/2"), "{err}");
        assert!(!err.contains("estimate/update/hmc/1000"), "{err}");
        // A filter checks only the required ids it selects.
        check_required(&entries, Some("exact")).unwrap();
        let err = check_required(&entries, Some("hmc")).unwrap_err();
        assert!(err.contains("estimate/update/hmc/4096") && !err.contains("combine"));
        let none = check_required(&[], Some("nothing")).unwrap_err();
        assert!(none.contains("no benchmark results"), "{none}");
    }

    #[test]
    fn bad_files_are_errors_naming_the_file() {
        let dir = Scratch::new("bad");
        full_tree(&dir.0);
        let estimates = dir
            .0
            .join("correct_step")
            .join("new")
            .join("estimates.json");
        let benchmark = dir
            .0
            .join("plant_step_free")
            .join("new")
            .join("benchmark.json");

        fs::write(&estimates, "{ truncated").unwrap();
        let err = collect(&dir.0, before_now()).unwrap_err();
        assert!(err.contains(&estimates.display().to_string()), "{err}");
        assert!(err.contains("invalid JSON"), "{err}");

        fs::write(&estimates, r#"{"mean":{"point_estimate":3.0}}"#).unwrap();
        let err = collect(&dir.0, before_now()).unwrap_err();
        assert!(err.contains(&estimates.display().to_string()), "{err}");
        assert!(err.contains("median.point_estimate"), "{err}");

        fs::write(&estimates, r#"{"median":{"point_estimate":-1.0}}"#).unwrap();
        let err = collect(&dir.0, before_now()).unwrap_err();
        assert!(err.contains("not a positive time"), "{err}");

        fs::write(&estimates, r#"{"median":{"point_estimate":129.0}}"#).unwrap();
        fs::write(&benchmark, r#"{"full_id":7}"#).unwrap();
        let err = collect(&dir.0, before_now()).unwrap_err();
        assert!(err.contains(&benchmark.display().to_string()), "{err}");
        assert!(err.contains("full_id"), "{err}");

        fs::remove_file(&benchmark).unwrap();
        let err = collect(&dir.0, before_now()).unwrap_err();
        assert!(err.contains(&benchmark.display().to_string()), "{err}");
        write_result(&dir.0, "plant_step_free", "plant/step/free", 129.0, false);
        collect(&dir.0, before_now()).unwrap();

        // The samples: missing, malformed, of two lengths, empty, or not a positive time.
        let sample = dir.0.join("correct_step").join("new").join("sample.json");
        for (text, needle) in [
            (r#"{"iters":[1.0]}"#, "`times`"),
            (r#"{"iters":[1.0],"times":["a"]}"#, "`times`"),
            (
                r#"{"iters":[1.0,2.0],"times":[3.0]}"#,
                "not samples of one run",
            ),
            (r#"{"iters":[],"times":[]}"#, "not samples of one run"),
            (r#"{"iters":[0.0],"times":[3.0]}"#, "sample 0"),
            (r#"{"iters":[1.0,2.0],"times":[3.0,-1.0]}"#, "sample 1"),
        ] {
            fs::write(&sample, text).unwrap();
            let err = collect(&dir.0, before_now()).unwrap_err();
            assert!(err.contains(&sample.display().to_string()), "{err}");
            assert!(err.contains(needle), "{text}: {err}");
        }
        fs::remove_file(&sample).unwrap();
        let err = collect(&dir.0, before_now()).unwrap_err();
        assert!(err.contains(&sample.display().to_string()), "{err}");

        // A criterion directory that does not exist yet holds no results (no benchmark ran).
        assert_eq!(
            collect(&dir.0.join("absent"), before_now()).unwrap(),
            Vec::new()
        );
    }

    #[test]
    fn json_has_name_n_median_and_least() {
        let entries = [
            Entry {
                id: "estimate/update/hmc/1000".into(),
                name: "estimate/update/hmc".into(),
                n: Some(1000),
                median_ns: 76_400.5,
                least_ns: 70_260.0,
            },
            Entry {
                id: "evidence/combine/2".into(),
                name: "evidence/combine/2".into(),
                n: None,
                median_ns: 17.0,
                least_ns: 16.5,
            },
        ];
        let text = to_json(&entries);
        assert_eq!(
            text,
            concat!(
                "[\n",
                r#"  {"name": "estimate/update/hmc", "n": 1000, "median_ns": 76400.5, "least_ns": 70260.0},"#,
                "\n",
                r#"  {"name": "evidence/combine/2", "n": null, "median_ns": 17.0, "least_ns": 16.5}"#,
                "\n]\n"
            )
        );
        let parsed: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(parsed[0]["n"], 1000);
        assert!(parsed[1]["n"].is_null());
        assert_eq!(parsed[1]["median_ns"], 17.0);
        assert_eq!(parsed[0]["least_ns"], 70_260.0);
        assert_eq!(to_json(&[]), "[]\n");
        let _: Value = serde_json::from_str(&to_json(&[])).unwrap();
        let printed = table(&entries);
        assert!(
            printed.contains("estimate/update/hmc   1000     76.4 us     70.3 us"),
            "{printed}"
        );
        assert!(
            printed.contains("evidence/combine/2       -     17.0 ns     16.5 ns"),
            "{printed}"
        );
    }

    #[test]
    fn durations_print_with_a_unit() {
        assert_eq!(human(17.04), "17.0 ns");
        assert_eq!(human(148.0), "148 ns");
        assert_eq!(human(8_400.0), "8.40 us");
        assert_eq!(human(670_000.0), "670 us");
        assert_eq!(human(1.01e6), "1.01 ms");
        assert_eq!(human(2.5e9), "2.50 s");
    }
}
