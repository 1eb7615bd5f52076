//! `cargo xtask`: the workspace's task runner, kept thin (argument parsing and process calls).
//!
//! ```text
//! cargo xtask test            fmt check, clippy -D warnings, every test and doctest, cargo doc -D warnings
//! cargo xtask props [CASES]   the property tests (names starting with `prop_`), 10000 cases each
//! cargo xtask bench [FILTER]  the criterion benchmarks, medians and least times to target/msp-bench.json
//! cargo xtask scenarios       the scenario matrix, report in target/msp-report/
//! cargo xtask fuzz [SECONDS]  every cargo-fuzz target of fuzz/, SECONDS each
//! cargo xtask merge           join sharded scenario runs into one report
//! cargo xtask convergence     compare a matrix at two plant steps
//! cargo xtask ur3-sim         a simulated UR3 controller on loopback
//! cargo xtask ur3 --host H    the MSP insertion on a UR3 controller (a dry run by default)
//! ```

mod bench;
mod cli;
mod scenarios;
mod ur3;

use std::env;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use cli::Task;

fn main() -> ExitCode {
    let result = cli::parse(env::args_os().skip(1)).and_then(|task| match task {
        Task::Help(text) => {
            print!("{text}");
            Ok(())
        }
        Task::Test => test(),
        Task::Props(cases) => props(cases),
        Task::Bench(filter) => bench::bench(filter.as_deref()),
        Task::Fuzz(seconds) => fuzz(seconds),
        Task::Scenarios(args) => scenarios::scenarios(&args, &root()),
        Task::Merge { out, inputs } => scenarios::merge(out, &inputs, &root()),
        Task::Convergence { coarse, fine } => scenarios::convergence(&coarse, &fine),
        Task::Ur3Sim(args) => ur3::ur3_sim(&args),
        Task::Ur3(args) => ur3::ur3(&args, &root()),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("xtask: {message}");
            ExitCode::FAILURE
        }
    }
}

/// The workspace root (the parent of this crate's manifest directory).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

fn cargo() -> Command {
    let mut cmd = Command::new(env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
    cmd.current_dir(root());
    cmd
}

/// Runs a command, echoing it, and fails with its exit status.
fn run(mut cmd: Command) -> Result<(), String> {
    let shown = format!(
        "{} {}",
        cmd.get_program().to_string_lossy(),
        cmd.get_args()
            .map(|a| a.to_string_lossy().into_owned())
            .collect::<Vec<_>>()
            .join(" ")
    );
    eprintln!("xtask: running `{shown}`");
    let status = cmd
        .status()
        .map_err(|e| format!("could not start `{shown}`: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("`{shown}` failed ({status})"))
    }
}

fn test() -> Result<(), String> {
    let mut fmt = cargo();
    fmt.args(["fmt", "--all", "--", "--check"]);
    run(fmt)?;
    let mut clippy = cargo();
    clippy.args([
        "clippy",
        "--workspace",
        "--all-targets",
        "--",
        "-D",
        "warnings",
    ]);
    run(clippy)?;
    let mut test = cargo();
    test.args(["test", "--workspace"]);
    run(test)?;
    // The docs cannot rot unseen: every intra-doc link resolves, every doc comment renders.
    let mut doc = cargo();
    doc.env("RUSTDOCFLAGS", "-D warnings")
        .args(["doc", "--workspace", "--no-deps"]);
    run(doc)
}

fn props(cases: Option<u64>) -> Result<(), String> {
    let cases = cases.unwrap_or(10_000);
    let mut test = cargo();
    test.env("PROPTEST_CASES", cases.to_string())
        .args(["test", "--workspace", "--", "prop_"]);
    run(test)
}

/// The cargo-fuzz targets of `fuzz/` (its Cargo.toml's `[[bin]]`s).
const FUZZ_TARGETS: [&str; 5] = [
    "scenario_toml",
    "runs_jsonl",
    "manifest_json",
    "combine_line",
    "rtde_packages",
];

fn fuzz(seconds: Option<u64>) -> Result<(), String> {
    let seconds = seconds.unwrap_or(60);
    let found = Command::new(env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
        .args(["fuzz", "--version"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !found {
        return Err("cargo-fuzz is not installed: `cargo install cargo-fuzz` first".into());
    }
    let dir = root().join("fuzz");
    for target in FUZZ_TARGETS {
        let corpus = dir.join("corpus").join(target);
        std::fs::create_dir_all(&corpus).map_err(|e| format!("{}: {e}", corpus.display()))?;
        let mut cmd = cargo();
        cmd.current_dir(&dir)
            .env("RUSTC_BOOTSTRAP", "1")
            .args(["fuzz", "run", "-O", target])
            .arg(&corpus)
            .arg(dir.join("seeds").join(target))
            .arg("--")
            .arg(format!("-max_total_time={seconds}"))
            .args(["-rss_limit_mb=2048", "-max_len=65536"]);
        run(cmd)?;
    }
    Ok(())
}
