//! The matrix as a whole: results that do not depend on the thread count, shards that merge
//! into the same report as one run, and a report that reads back from its own `runs.jsonl`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_scenario::config::{Selection, parse, select};
use msp_scenario::report::{self, from_jsonl, merge, to_jsonl};
use msp_scenario::{RunResult, RunSpec, RunStatus, run_many};

/// Short runs of three methods and a moving platform: enough to exercise every code path.
const SMALL: &str = r#"
[defaults]
duration_s = 0.6
seeds = 2

[[scenario]]
name = "small-simulation"
study = "simulation"
error_axis = ["lateral", "depth"]
initial_error_mm = 3

[[scenario]]
name = "small-comparison"
study = "comparison"
seeds = 1
method = ["msp_impedance", "variable_impedance", "spiral"]
amplitude_mm = 1
"#;

fn specs(selection: &Selection) -> Vec<RunSpec> {
    select(&parse(SMALL, "small.toml").unwrap(), selection).unwrap()
}

fn json(results: &[RunResult]) -> String {
    to_jsonl(results).unwrap()
}

#[test]
fn results_do_not_depend_on_the_thread_count_and_shards_merge_into_the_same_report() {
    let all = specs(&Selection::default());
    assert_eq!(all.len(), 7);
    let one = run_many(&all, 1, &|_| {});
    let two = run_many(&all, 2, &|_| {});
    assert!(
        one.iter()
            .all(|r| !matches!(r.status, RunStatus::Failed(_))),
        "{:?}",
        one.iter().map(|r| &r.status).collect::<Vec<_>>()
    );
    assert_eq!(json(&one), json(&two), "same results on 1 and 2 threads");
    // The runs really differ (the seed drives the F/T noise the impedance model sees, the
    // initial error its target): a constant result would pass the above.
    assert_ne!(one[0].tracking_rms_mm, one[1].tracking_rms_mm);
    assert_ne!(one[0].final_target_error_mm, one[2].final_target_error_mm);

    // Three shards, run separately, merged.
    let shards: Vec<Vec<RunResult>> = (0..3)
        .map(|i| {
            let part = specs(&Selection {
                shard: Some((i, 3)),
                ..Selection::default()
            });
            run_many(&part, 2, &|_| {})
        })
        .collect();
    assert_eq!(shards.iter().map(Vec::len).sum::<usize>(), all.len());
    let merged = merge(shards.clone()).unwrap();
    let mut single = one.clone();
    report::sort(&mut single);
    assert_eq!(json(&merged), json(&single));
    assert_eq!(report::build(&merged), report::build(&single));

    // A shard given twice merges to the same set; a tampered duplicate is refused.
    let again = merge(vec![merged.clone(), shards[0].clone()]).unwrap();
    assert_eq!(json(&again), json(&merged));
    let mut tampered = shards[0].clone();
    tampered[0].peak_force_n += 1.0;
    assert!(merge(vec![merged.clone(), tampered]).is_err());

    // The report reads back from its own runs.jsonl.
    let dir = std::env::temp_dir().join(format!("msp-report-test-{}", std::process::id()));
    let written = report::write(&dir, &single).unwrap();
    let text = std::fs::read_to_string(dir.join("runs.jsonl")).unwrap();
    let back = from_jsonl(&text, "runs.jsonl").unwrap();
    assert_eq!(report::build(&back), written);
    assert!(written.summary.contains("Method comparison"));
    assert!(dir.join("plots").join("fig20a_methods_force.svg").exists());
    let bad = from_jsonl("{\"spec\": 3}\n", "bad.jsonl")
        .unwrap_err()
        .to_string();
    assert!(bad.contains("bad.jsonl:1"), "{bad}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_run_that_cannot_be_built_is_reported_not_lost() {
    let bad = RunSpec {
        scenario: "bad".into(),
        standoff_mm: 500.0,
        ..RunSpec::default()
    };
    let r = run_many(std::slice::from_ref(&bad), 1, &|_| {});
    assert_eq!(r.len(), 1);
    match &r[0].status {
        RunStatus::Failed(m) => assert!(m.contains("standoff_mm"), "{m}"),
        s => panic!("expected a failure, got {s:?}"),
    }
    assert!(!r[0].success);
    assert!(report::build(&r).summary.contains("Runs that failed"));
    // A line whose spec is invalid does not read back: the spec is validated, naming the
    // field and the line.
    let e = from_jsonl(&to_jsonl(&r).unwrap(), "runs.jsonl")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("runs.jsonl:1") && e.contains("standoff_mm"),
        "{e}"
    );
    // A failed run's NaN metrics survive runs.jsonl (written as null, read back as NaN).
    let mut r = r;
    r[0].spec.standoff_mm = 50.0;
    let back = from_jsonl(&to_jsonl(&r).unwrap(), "runs.jsonl").unwrap();
    assert!(back[0].peak_force_n.is_nan() && back[0].final_target_error_mm.is_nan());
    assert_eq!(back[0].status, r[0].status);
    assert_eq!(report::build(&back), report::build(&r));
}

#[test]
fn a_batch_leaves_every_finished_run_on_disk_and_no_stale_report() {
    let dir = std::env::temp_dir().join(format!("msp-partial-test-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    // An earlier report in the folder.
    std::fs::create_dir_all(dir.join("plots")).unwrap();
    std::fs::write(dir.join("summary.md"), "old").unwrap();
    std::fs::write(dir.join("runs.jsonl"), "old").unwrap();
    std::fs::write(dir.join("plots").join("old.svg"), "<svg/>").unwrap();
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    let manifest = msp_scenario::manifest::Manifest::new(SMALL, &Selection::default(), 7);
    let log = report::prepare(&dir, &manifest).unwrap();
    assert!(!dir.join("summary.md").exists() && !dir.join("runs.jsonl").exists());
    assert!(!dir.join("plots").join("old.svg").exists());
    assert!(
        dir.join("notes.txt").exists(),
        "only the report's own files go"
    );
    assert_eq!(
        msp_scenario::manifest::Manifest::read(&dir).unwrap(),
        manifest,
        "the batch's manifest is there before any run"
    );
    // Each finished run is on disk at once, in the order runs finish, and reads back.
    let specs: Vec<RunSpec> = specs(&Selection::default()).into_iter().take(3).collect();
    let results = msp_scenario::run_many_with(&specs, 2, &|_| {}, &|r| log.append(r).unwrap());
    let partial = std::fs::read_to_string(dir.join(report::PARTIAL_FILE)).unwrap();
    let back = report::from_jsonl(&partial, "partial").unwrap();
    assert_eq!(back.len(), 3);
    let mut sorted = back.clone();
    report::sort(&mut sorted);
    let mut expected = results.clone();
    report::sort(&mut expected);
    // Every number comes back exactly (serde_json's float_roundtrip parsing).
    assert_eq!(json(&sorted), json(&expected));
    // The full report replaces it.
    report::write(&dir, &results).unwrap();
    assert!(dir.join("summary.md").exists() && !dir.join(report::PARTIAL_FILE).exists());
    std::fs::remove_dir_all(&dir).ok();
    // An --out that is a file fails before anything runs, naming it.
    let file = std::env::temp_dir().join(format!("msp-not-a-dir-{}", std::process::id()));
    std::fs::write(&file, "x").unwrap();
    let e = report::prepare(&file, &manifest).unwrap_err().to_string();
    assert!(e.contains(&file.display().to_string()), "{e}");
    std::fs::remove_file(&file).ok();
}
