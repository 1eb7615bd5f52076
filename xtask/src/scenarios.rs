//! `cargo xtask scenarios`, `merge` and `convergence`: printing over msp-scenario, which holds
//! the runner, the configs and the report (the arguments are parsed in `cli`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use msp_scenario::config;
use msp_scenario::manifest::{self, Manifest};
use msp_scenario::{report, run_many_with};

use crate::cli::ScenariosArgs;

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

/// `cargo xtask scenarios`: runs the selected matrix and writes its report.
pub fn scenarios(args: &ScenariosArgs, root: &Path) -> Result<(), String> {
    let selection = args.selection.clone();
    let threads = args
        .threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, usize::from));
    let quick = args.quick;
    let file = args.config.as_ref().map(|p| p.display().to_string());
    let out = args.out.clone();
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
    // The whole selection's run count, for the manifest that lets merge check the shards.
    let total = match selection.shard {
        None => runs.len(),
        Some(_) => config::select(
            &parsed,
            &config::Selection {
                shard: None,
                ..selection.clone()
            },
        )
        .map_err(|e| e.to_string())?
        .len(),
    };
    let manifest = Manifest::new(&text, &selection, total);
    // Before any run: an unusable --out fails now, and an earlier report does not stay
    // behind looking like this batch's.
    let partial = report::prepare(&out, &manifest).map_err(|e| e.to_string())?;
    eprintln!(
        "xtask: {} runs from {name} on {threads} threads; each finished run goes to {} at once",
        runs.len(),
        partial.path().display()
    );
    let start = Instant::now();
    let every = (runs.len() / 20).max(1);
    let lost = std::sync::atomic::AtomicBool::new(false);
    let results = run_many_with(
        &runs,
        threads,
        &|p| {
            if p.done % every == 0 || p.done == p.total {
                eprintln!(
                    "  [{}/{}] {:.0} s elapsed, ETA {:.0} s (last: {})",
                    p.done, p.total, p.elapsed_s, p.eta_s, p.last
                );
            }
        },
        &|r| {
            if let Err(e) = partial.append(r)
                && !lost.swap(true, std::sync::atomic::Ordering::Relaxed)
            {
                eprintln!("xtask: {e}");
            }
        },
    );
    eprintln!(
        "xtask: {} runs in {:.1} s",
        results.len(),
        start.elapsed().as_secs_f64()
    );
    write_report(&out, &results)?;
    outcome(&results)
}

/// The batch's exit status: an error when every run failed to run (a broken config or
/// build, not a result); a warning line when some did.
fn outcome(results: &[msp_scenario::RunResult]) -> Result<(), String> {
    let failed = results
        .iter()
        .filter(|r| matches!(r.status, msp_scenario::RunStatus::Failed(_)))
        .count();
    if !results.is_empty() && failed == results.len() {
        return Err(format!(
            "every one of the {failed} runs failed to run (the report says why)"
        ));
    }
    if failed > 0 {
        eprintln!(
            "xtask: {failed} of {} runs failed to run (listed in summary.md)",
            results.len()
        );
    }
    Ok(())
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

/// `cargo xtask convergence`: compares two runs of one matrix scenario by scenario.
pub fn convergence(coarse: &Path, fine: &Path) -> Result<(), String> {
    let c = msp_scenario::convergence::compare(
        &read_runs(coarse)?,
        &read_runs(fine)?,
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

/// `cargo xtask merge`: joins shards' runs into one report, after checking (by their
/// manifests) that they are every shard of one selection, each once, complete.
pub fn merge(out: Option<PathBuf>, inputs: &[PathBuf], root: &Path) -> Result<(), String> {
    let out = out.unwrap_or_else(|| default_out(root));
    let shards = inputs
        .iter()
        .map(|p| manifest::read_shard(p))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| e.to_string())?;
    let (m, merged) = manifest::merge_shards(shards).map_err(|e| e.to_string())?;
    if merged.len() < m.total_runs {
        eprintln!(
            "xtask: a partial log: {} of the selection's {} runs",
            merged.len(),
            m.total_runs
        );
    }
    write_report(&out, &merged)?;
    m.write(&out).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use msp_scenario::{RunSpec, RunStatus};

    #[test]
    fn a_batch_fails_only_when_every_run_failed() {
        let ok = msp_scenario::run(&RunSpec {
            duration_s: 0.01,
            ..RunSpec::default()
        });
        assert!(
            !matches!(ok.status, RunStatus::Failed(_)),
            "{:?}",
            ok.status
        );
        let mut bad = ok.clone();
        bad.status = RunStatus::Failed("broken".into());
        assert!(outcome(&[ok.clone(), bad.clone()]).is_ok());
        let e = outcome(&[bad.clone(), bad]).unwrap_err();
        assert!(e.contains("every one of the 2 runs"), "{e}");
        assert!(outcome(&[]).is_ok());
    }

    #[test]
    fn merge_checks_the_shards_by_their_manifests() {
        let base = std::env::temp_dir().join(format!("xtask-merge-test-{}", std::process::id()));
        std::fs::remove_dir_all(&base).ok();
        let run = msp_scenario::run(&RunSpec {
            duration_s: 0.01,
            ..RunSpec::default()
        });
        let all: Vec<_> = (0..3)
            .map(|index| {
                let mut r = run.clone();
                r.spec.index = index;
                r
            })
            .collect();
        let text = "[[scenario]]\nname = \"run\"\n";
        let folder = |i: usize, n: usize, text: &str| {
            let dir = base.join(format!("shard-{i}-of-{n}-{}", text.len()));
            let selection = config::Selection {
                shard: Some((i - 1, n)),
                ..config::Selection::default()
            };
            report::prepare(&dir, &Manifest::new(text, &selection, all.len())).unwrap();
            let runs: Vec<_> = all.iter().skip(i - 1).step_by(n).cloned().collect();
            report::write(&dir, &runs).unwrap();
            dir
        };
        let (one, two) = (folder(1, 2, text), folder(2, 2, text));
        let out = base.join("merged");
        merge(Some(out.clone()), &[one.clone(), two.clone()], &base).unwrap();
        let m = Manifest::read(&out).unwrap();
        assert_eq!((m.shard, m.shards, m.total_runs), (1, 1, 3));
        let e = merge(Some(out.clone()), std::slice::from_ref(&one), &base).unwrap_err();
        assert!(e.contains("shard 2 of 2 missing"), "{e}");
        let e = merge(Some(out.clone()), &[one.clone(), one.clone()], &base).unwrap_err();
        assert!(e.contains("given twice"), "{e}");
        let other = folder(2, 2, "[[scenario]]\nname = \"other\"\n");
        let e = merge(Some(out.clone()), &[one.clone(), other.clone()], &base).unwrap_err();
        assert!(
            e.contains(&other.display().to_string()) && e.contains("another config"),
            "{e}"
        );
        // The merged folder is itself a complete shard 1 of 1: it merges into itself.
        merge(Some(base.join("again")), std::slice::from_ref(&out), &base).unwrap();
        assert_eq!(
            std::fs::read(out.join("summary.md")).unwrap(),
            std::fs::read(base.join("again").join("summary.md")).unwrap()
        );
        std::fs::remove_dir_all(&base).ok();
    }
}
