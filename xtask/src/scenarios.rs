//! `cargo xtask scenarios`, `merge` and `convergence`: printing over msp-scenario, which holds
//! the runner, the configs and the report (the arguments are parsed in `cli`).

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use msp_scenario::config;
use msp_scenario::manifest::{self, Manifest};
use msp_scenario::{RunSpec, RunStatus, report, run_many_until};

use crate::cli::ScenariosArgs;

fn default_out(root: &Path) -> PathBuf {
    root.join("target").join("msp-report")
}

/// Writes the report of `results` (marked partial when they are fewer than `total`).
fn write_report(
    out: &Path,
    results: &[msp_scenario::RunResult],
    total: usize,
) -> Result<(), String> {
    let r = if results.len() < total {
        report::write_partial(out, results, total)
    } else {
        report::write(out, results)
    }
    .map_err(|e| e.to_string())?;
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

/// The build that runs the batch, for the manifest: the commit (with a hash of uncommitted
/// changes to tracked files), the compiler and the target.
fn build_info(root: &Path) -> String {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .current_dir(root)
            .args(args)
            .output()
            .ok()
            .filter(|o| o.status.success())
            .map(|o| o.stdout)
    };
    let commit = git(&["rev-parse", "--short=12", "HEAD"])
        .and_then(|o| String::from_utf8(o).ok())
        .map_or_else(|| "commit unknown".to_owned(), |c| c.trim().to_owned());
    let changes = match git(&["diff", "HEAD"]) {
        Some(diff) if !diff.is_empty() => {
            format!("+changes-{:016x}", manifest::fnv1a64(&diff))
        }
        _ => String::new(),
    };
    format!(
        "{commit}{changes}, {}, {} ({})",
        env!("MSP_BUILD_RUSTC"),
        env!("MSP_BUILD_TARGET"),
        env!("MSP_BUILD_PROFILE")
    )
}

/// A flag that SIGINT and SIGTERM set; a second signal ends the process at once (status 130).
pub(crate) fn interrupt_flag() -> Result<Arc<AtomicBool>, String> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(signal, 130, Arc::clone(&stop))
            .and_then(|_| signal_hook::flag::register(signal, Arc::clone(&stop)))
            .map_err(|e| format!("cannot handle signal {signal}: {e}"))?;
    }
    Ok(stop)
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
        // The manifest records both files' text.
        None if args.full => (
            format!("{}\n{}", config::DEFAULT_MATRIX, config::FULL_MATRIX_EXTRA),
            "scenarios/default.toml + scenarios/full.toml".into(),
        ),
        None => (
            config::DEFAULT_MATRIX.to_owned(),
            "scenarios/default.toml".into(),
        ),
    };
    let parsed = if args.full && file.is_none() {
        config::parse_full()
    } else {
        config::parse(&text, &name)
    }
    .map_err(|e| e.to_string())?;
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
    let manifest = Manifest::new(&text, &selection, total).with_build(build_info(root));
    // The runs an interrupted batch of the same command already finished.
    let carried = if args.resume {
        manifest::recorded(&out, &manifest, &runs).map_err(|e| e.to_string())?
    } else {
        Vec::new()
    };
    let have: BTreeSet<(&str, u32)> = carried
        .iter()
        .map(|r| (r.spec.scenario.as_str(), r.spec.index))
        .collect();
    let todo: Vec<RunSpec> = runs
        .iter()
        .filter(|s| !have.contains(&(s.scenario.as_str(), s.index)))
        .cloned()
        .collect();
    // Before any run: an unusable --out fails now, and an earlier report does not stay
    // behind looking like this batch's.
    let partial = report::prepare_resumed(&out, &manifest, &carried).map_err(|e| e.to_string())?;
    let stop = interrupt_flag()?;
    if args.resume {
        eprintln!(
            "xtask: resuming: {} of the {} runs are in {} already",
            carried.len(),
            runs.len(),
            out.display()
        );
    }
    eprintln!(
        "xtask: {} runs from {name} on {threads} threads; each finished run goes to {} at once",
        todo.len(),
        partial.path().display()
    );
    let start = Instant::now();
    let every = (todo.len() / 20).max(1);
    let lost = AtomicBool::new(false);
    let ran = run_many_until(
        &todo,
        threads,
        &stop,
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
                && !lost.swap(true, Ordering::Relaxed)
            {
                eprintln!("xtask: {e}");
            }
        },
    );
    let mut results = carried;
    results.extend(ran.into_iter().flatten());
    eprintln!(
        "xtask: {} runs in {:.1} s",
        results.len(),
        start.elapsed().as_secs_f64()
    );
    write_report(&out, &results, runs.len())?;
    if lost.load(Ordering::Relaxed) {
        return Err(format!(
            "some finished runs could not be written to {} as they ended (the report has them)",
            partial.path().display()
        ));
    }
    if results.len() < runs.len() {
        return Err(format!(
            "interrupted: {} of {} runs finished; the report in {} is marked partial, and the \
             same command with --resume runs the other {}",
            results.len(),
            runs.len(),
            out.display(),
            runs.len() - results.len()
        ));
    }
    outcome(&results)
}

/// The batch's exit status: an error when a run failed to run (it could not be built, it
/// panicked or its worker was lost: a fault of the code or the config, not a result). A run
/// that diverged or ended in a safe stop is an outcome, reported as such.
fn outcome(results: &[msp_scenario::RunResult]) -> Result<(), String> {
    let failed: Vec<&msp_scenario::RunResult> = results
        .iter()
        .filter(|r| matches!(r.status, RunStatus::Failed(_)))
        .collect();
    let diverged = results
        .iter()
        .filter(|r| matches!(r.status, RunStatus::Diverged(_)))
        .count();
    if diverged > 0 {
        eprintln!(
            "xtask: {diverged} of {} runs diverged (an outcome: listed in summary.md)",
            results.len()
        );
    }
    match failed.first() {
        None => Ok(()),
        Some(first) => Err(format!(
            "{} of {} runs failed to run (listed in summary.md); the first, `{}` #{}: {}",
            failed.len(),
            results.len(),
            first.spec.scenario,
            first.spec.index,
            first.status.message().unwrap_or_default()
        )),
    }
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
    write_report(&out, &merged, m.total_runs)?;
    m.write(&out).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_batch_fails_when_a_run_failed_to_run_and_not_when_one_diverged() {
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
        let mut diverged = ok.clone();
        diverged.status = RunStatus::Diverged("the plant diverged".into());
        assert!(outcome(&[ok.clone(), diverged]).is_ok());
        let e = outcome(&[ok.clone(), bad.clone()]).unwrap_err();
        assert!(
            e.contains("1 of 2 runs failed to run") && e.contains("broken"),
            "{e}"
        );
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
