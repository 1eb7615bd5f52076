//! `cargo xtask scenarios` and `cargo xtask merge`: argument parsing and printing over
//! msp-scenario, which holds the runner, the configs and the report.

use std::path::{Path, PathBuf};
use std::time::Instant;

use msp_scenario::config::{self, Selection};
use msp_scenario::{report, run_many};

pub const USAGE: &str = "\
  scenarios [OPTIONS]   run the scenario matrix; report in target/msp-report/
      --quick           the small CI matrix (scenarios/quick.toml) instead of the default
      --config FILE     a TOML scenario file instead of the built-in matrix
      --filter TEXT     only scenarios whose name or study contains TEXT
      --seeds N         N seeds per grid point instead of the file's
      --shard I/N       only shard I of N (1-based), for job arrays; merge the shards after
      --threads N       worker threads (default: every core); results do not depend on it
      --plant-step-divisor D   every run's plant step divided by D (the convergence
                        study of docs/performance.md)
      --out DIR         report directory (default target/msp-report, or
                        target/msp-report/shard-I-of-N with --shard)
  merge --out DIR RUNS...   join shards' runs.jsonl (files or report directories) into one report
  convergence COARSE FINE   compare two runs of one matrix at two plant steps (report
                        directories or runs.jsonl), scenario by scenario; fails when one diverges
";

fn value<'a>(args: &'a [String], i: &mut usize, flag: &str) -> Result<&'a str, String> {
    *i += 1;
    args.get(*i)
        .map(String::as_str)
        .ok_or_else(|| format!("{flag} needs a value"))
}

fn default_out(root: &Path) -> PathBuf {
    root.join("target").join("msp-report")
}

fn write_report(out: &Path, results: &[msp_scenario::RunResult]) -> Result<(), String> {
    let r = report::write(out, results).map_err(|e| e.to_string())?;
    let summary = out.join("summary.md");
    eprintln!(
        "xtask: wrote {} runs to {}, {} and {} plots in {}",
        results.len(),
        out.join("runs.jsonl").display(),
        summary.display(),
        r.plots.len(),
        out.join("plots").display()
    );
    let mut head = String::new();
    report::headline(&mut head, results);
    println!("{head}");
    Ok(())
}

pub fn scenarios(args: &[String], root: &Path) -> Result<(), String> {
    let mut quick = false;
    let mut file: Option<String> = None;
    let mut selection = Selection::default();
    let mut threads = std::thread::available_parallelism().map_or(1, usize::from);
    let mut out: Option<PathBuf> = None;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "-h" | "--help" => {
                print!("usage: cargo xtask scenarios [OPTIONS]\n\n{USAGE}");
                return Ok(());
            }
            "--quick" => quick = true,
            "--config" => file = Some(value(args, &mut i, "--config")?.to_owned()),
            "--filter" => selection.filter = Some(value(args, &mut i, "--filter")?.to_owned()),
            "--seeds" => {
                let v = value(args, &mut i, "--seeds")?;
                selection.seeds = Some(
                    v.parse()
                        .ok()
                        .filter(|n| *n > 0)
                        .ok_or_else(|| format!("--seeds expects a positive integer, got `{v}`"))?,
                );
            }
            "--shard" => {
                selection.shard = Some(
                    config::parse_shard(value(args, &mut i, "--shard")?)
                        .map_err(|e| e.to_string())?,
                );
            }
            "--threads" => {
                let v = value(args, &mut i, "--threads")?;
                threads =
                    v.parse().ok().filter(|n| *n > 0).ok_or_else(|| {
                        format!("--threads expects a positive integer, got `{v}`")
                    })?;
            }
            "--out" => out = Some(PathBuf::from(value(args, &mut i, "--out")?)),
            "--plant-step-divisor" => {
                let v = value(args, &mut i, "--plant-step-divisor")?;
                selection.plant_step_divisor =
                    Some(v.parse().ok().filter(|n| *n > 0).ok_or_else(|| {
                        format!("--plant-step-divisor expects a positive integer, got `{v}`")
                    })?);
            }
            other => return Err(format!("unknown option `{other}`\n\n{USAGE}")),
        }
        i += 1;
    }
    if quick && file.is_some() {
        return Err("--quick and --config name two matrices: give one".into());
    }
    // Shards of one job array must not overwrite each other's report.
    let out = out.unwrap_or_else(|| match selection.shard {
        Some((i, n)) => default_out(root).join(format!("shard-{}-of-{n}", i + 1)),
        None => default_out(root),
    });
    let (text, name) = match &file {
        Some(f) => (
            std::fs::read_to_string(f).map_err(|e| format!("{f}: {e}"))?,
            f.clone(),
        ),
        None if quick => (
            config::QUICK_MATRIX.to_owned(),
            "scenarios/quick.toml".into(),
        ),
        None => (
            config::DEFAULT_MATRIX.to_owned(),
            "scenarios/default.toml".into(),
        ),
    };
    let parsed = config::parse(&text, &name).map_err(|e| e.to_string())?;
    let runs = config::select(&parsed, &selection).map_err(|e| e.to_string())?;
    eprintln!(
        "xtask: {} runs from {name} on {threads} threads",
        runs.len()
    );
    let start = Instant::now();
    let every = (runs.len() / 20).max(1);
    let results = run_many(&runs, threads, &|p| {
        if p.done % every == 0 || p.done == p.total {
            eprintln!(
                "  [{}/{}] {:.0} s elapsed, ETA {:.0} s (last: {})",
                p.done, p.total, p.elapsed_s, p.eta_s, p.last
            );
        }
    });
    eprintln!(
        "xtask: {} runs in {:.1} s",
        results.len(),
        start.elapsed().as_secs_f64()
    );
    write_report(&out, &results)
}

/// Reads a report directory's or a file's runs.
fn read_runs(p: &Path) -> Result<Vec<msp_scenario::RunResult>, String> {
    let file = if p.is_dir() {
        p.join("runs.jsonl")
    } else {
        p.to_path_buf()
    };
    let text = std::fs::read_to_string(&file).map_err(|e| format!("{}: {e}", file.display()))?;
    report::from_jsonl(&text, &file.display().to_string()).map_err(|e| e.to_string())
}

pub fn convergence(args: &[String]) -> Result<(), String> {
    if args.iter().any(|a| a == "-h" || a == "--help") {
        print!("usage: cargo xtask convergence COARSE FINE\n\n{USAGE}");
        return Ok(());
    }
    let [coarse, fine] = args else {
        return Err(format!(
            "convergence needs two report directories\n\n{USAGE}"
        ));
    };
    let c = msp_scenario::convergence::compare(
        &read_runs(Path::new(coarse))?,
        &read_runs(Path::new(fine))?,
        &msp_scenario::convergence::Tolerance::default(),
    );
    println!("{}", c.table());
    let diverging = c.diverging();
    if diverging.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "scenarios outside the tolerance: {}",
            diverging.join(", ")
        ))
    }
}

pub fn merge(args: &[String], root: &Path) -> Result<(), String> {
    let mut out = default_out(root);
    let mut inputs: Vec<PathBuf> = Vec::new();
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--out" => out = PathBuf::from(value(args, &mut i, "--out")?),
            "-h" | "--help" => {
                print!("usage: cargo xtask merge --out DIR RUNS...\n\n{USAGE}");
                return Ok(());
            }
            other if other.starts_with("--") => {
                return Err(format!("unknown option `{other}`\n\n{USAGE}"));
            }
            path => inputs.push(PathBuf::from(path)),
        }
        i += 1;
    }
    if inputs.is_empty() {
        return Err(format!("merge needs at least one runs.jsonl\n\n{USAGE}"));
    }
    let mut parts = Vec::new();
    for p in &inputs {
        parts.push(read_runs(p)?);
    }
    let merged = report::merge(parts).map_err(|e| e.to_string())?;
    write_report(&out, &merged)
}
