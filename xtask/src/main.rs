//! `cargo xtask`: the workspace's task runner, kept thin (argument parsing and process calls).
//!
//! ```text
//! cargo xtask test            fmt check, clippy -D warnings, every test and doctest, cargo doc -D warnings
//! cargo xtask props [CASES]   the property tests (names starting with `prop_`), 10000 cases each
//! cargo xtask bench [FILTER]  the criterion benchmarks, medians to target/msp-bench.json
//! cargo xtask scenarios       the scenario matrix, report in target/msp-report/
//! cargo xtask merge           join sharded scenario runs into one report
//! cargo xtask convergence     compare a matrix at two plant steps
//! ```

mod bench;
mod scenarios;

use std::env;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

const USAGE: &str = "\
usage: cargo xtask <task>

tasks:
  test            cargo fmt --check, cargo clippy --all-targets -D warnings, cargo test --workspace,
                  cargo doc --workspace --no-deps with warnings denied
  props [CASES]   property tests (test names starting with `prop_`) with PROPTEST_CASES=CASES
                  (default 10000)
  bench [FILTER]  criterion benchmarks (short timings), medians written to target/msp-bench.json
";

fn main() -> ExitCode {
    let args: Vec<String> = env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("test") => match &args[1..] {
            [] => test(),
            [h] if h == "-h" || h == "--help" => {
                print!("{USAGE}");
                Ok(())
            }
            extra => Err(format!(
                "test takes no arguments, got `{}`\n\n{USAGE}",
                extra.join(" ")
            )),
        },
        Some("props") => match &args[1..] {
            [] => props(None),
            [h] if h == "-h" || h == "--help" => {
                print!("{USAGE}");
                Ok(())
            }
            [cases] => props(Some(cases)),
            extra => Err(format!(
                "props takes at most one argument (CASES), got `{}`\n\n{USAGE}",
                extra.join(" ")
            )),
        },
        Some("bench") => bench::bench(&args[1..]),
        Some("scenarios") => scenarios::scenarios(&args[1..], &root()),
        Some("merge") => scenarios::merge(&args[1..], &root()),
        Some("convergence") => scenarios::convergence(&args[1..]),
        Some("help" | "-h" | "--help") | None => {
            print!("{USAGE}{}", scenarios::USAGE);
            Ok(())
        }
        Some(other) => Err(format!("unknown task `{other}`\n\n{USAGE}")),
    };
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

fn props(cases: Option<&str>) -> Result<(), String> {
    let cases = cases.unwrap_or("10000");
    if cases.parse::<u32>().map_or(true, |n| n == 0) {
        return Err(format!("CASES must be a positive integer, got `{cases}`"));
    }
    let mut test = cargo();
    test.env("PROPTEST_CASES", cases)
        .args(["test", "--workspace", "--", "prop_"]);
    run(test)
}
