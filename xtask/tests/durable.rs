//! The runner as a user drives it, through the real `xtask` binary: a batch interrupted by
//! SIGINT keeps only whole lines and a report marked partial, `--resume` then reproduces the
//! uninterrupted batch's files byte for byte, and shards run as separate processes under a
//! scheduler's index variables merge into the unsharded batch's files byte for byte.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The scheduler variables a test process might inherit, removed from every child.
const SCHEDULER_VARS: [&str; 4] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_COUNT",
    "JOB_COMPLETION_INDEX",
];

fn xtask(args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_xtask"));
    cmd.args(args).stdout(Stdio::null()).stderr(Stdio::piped());
    for v in SCHEDULER_VARS {
        cmd.env_remove(v);
    }
    cmd
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("xtask-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    dir
}

fn refs(a: &[String]) -> Vec<&str> {
    a.iter().map(String::as_str).collect()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// Runs to the end; panics with its stderr unless it succeeds, else returns it.
fn succeed(mut cmd: Command) -> String {
    let out = cmd.output().expect("xtask starts");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
    stderr
}

#[test]
fn an_interrupted_batch_keeps_whole_lines_and_resume_reproduces_the_whole_run() {
    let (cut, whole) = (scratch("interrupted"), scratch("whole"));
    // 200 runs on one thread: a few seconds, interrupted well before the end.
    let batch = [
        "scenarios",
        "--filter",
        "sim-errors",
        "--threads",
        "1",
        "--out",
    ];
    let args = |dir: &Path| {
        let mut a: Vec<String> = batch.iter().map(|s| (*s).to_owned()).collect();
        a.push(dir.display().to_string());
        a
    };
    let a = args(&cut);
    let mut child = xtask(&refs(&a)).spawn().expect("xtask starts");
    let partial = cut.join("runs.partial.jsonl");
    let start = Instant::now();
    loop {
        let lines = std::fs::read_to_string(&partial).map_or(0, |t| t.lines().count());
        if lines >= 5 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no runs after 300 s"
        );
        assert!(
            child.try_wait().expect("wait").is_none(),
            "the batch ended before it was interrupted"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    let pid = child.id().to_string();
    let kill = Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .expect("kill runs");
    assert!(kill.success());
    let out = child.wait_with_output().expect("the batch ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "an interrupted batch exits non-zero");
    assert!(stderr.contains("interrupted:"), "{stderr}");
    // Only whole lines, each a run; the summary says how many of how many.
    let runs = read(&cut.join("runs.jsonl"));
    assert!(runs.ends_with('\n'));
    let k = runs.lines().count();
    assert!((5..200).contains(&k), "{k} runs kept");
    for line in runs.lines() {
        let v: serde_json::Value = serde_json::from_str(line).expect("a whole JSON line");
        assert!(v.get("spec").is_some(), "{line}");
    }
    let summary = read(&cut.join("summary.md"));
    assert!(
        summary.contains(&format!("Partial report: {k} of 200 runs")),
        "{summary}"
    );
    // --resume runs the rest; an uninterrupted batch (on two threads) gives the same files.
    let mut resumed = args(&cut);
    resumed.push("--resume".into());
    let said = succeed(xtask(&refs(&resumed)));
    assert!(
        said.contains(&format!("resuming: {k} of the 200 runs")),
        "{said}"
    );
    let mut w = args(&whole);
    w[4] = "2".into();
    succeed(xtask(&refs(&w)));
    for file in ["runs.jsonl", "summary.md"] {
        assert!(
            read(&cut.join(file)) == read(&whole.join(file)),
            "{file} differs after the resume"
        );
    }
    assert!(!cut.join("runs.partial.jsonl").exists());
    // A resume of another selection is refused, naming why.
    let mut other = args(&cut);
    other.extend(["--seeds".into(), "1".into(), "--resume".into()]);
    let out = xtask(&refs(&other)).output().expect("xtask starts");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("cannot resume"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&cut).ok();
    std::fs::remove_dir_all(&whole).ok();
}

#[test]
fn shards_from_scheduler_indices_merge_into_the_unsharded_batch() {
    let base = scratch("shards");
    let dir = |name: &str| base.join(name).display().to_string();
    succeed(xtask(&["scenarios", "--quick", "--out", &dir("whole")]));
    // Shard 1 from a Kubernetes Indexed Job, shard 2 from a Slurm array `--array=1-2`.
    let mut k8s = xtask(&[
        "scenarios",
        "--quick",
        "--shard",
        "auto/2",
        "--out",
        &dir("a"),
    ]);
    k8s.env("JOB_COMPLETION_INDEX", "0");
    let mut slurm = xtask(&[
        "scenarios",
        "--quick",
        "--shard",
        "auto/2",
        "--out",
        &dir("b"),
    ]);
    slurm
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_MIN", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2");
    let (a, b) = (k8s.spawn().expect("starts"), slurm.spawn().expect("starts"));
    for child in [a, b] {
        let out = child.wait_with_output().expect("ends");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let manifest = read(&base.join("b").join("manifest.json"));
    assert!(manifest.contains("\"shard\": 2"), "{manifest}");
    succeed(xtask(&[
        "merge",
        "--out",
        &dir("merged"),
        &dir("a"),
        &dir("b"),
    ]));
    // Every number survives the merge bit for bit: the files are the same bytes.
    for file in ["runs.jsonl", "summary.md"] {
        assert!(
            read(&base.join("merged").join(file)) == read(&base.join("whole").join(file)),
            "{file} differs after the merge"
        );
    }
    // One shard alone is refused, naming the missing one.
    let out = xtask(&["merge", "--out", &dir("lone"), &dir("a")])
        .output()
        .expect("starts");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && stderr.contains("shard 2 of 2 missing"),
        "{stderr}"
    );
    std::fs::remove_dir_all(&base).ok();
}
