//! The MSP scenario matrix: seeded closed-loop runs of the paper's studies on msp-plant's
//! simulated arm, their metrics, and the report.
//!
//! | module | what it holds |
//! | --- | --- |
//! | [`spec`] | [`RunSpec`]: one run, fully resolved (method, setting, world, seed) |
//! | [`setting`] | [`ControlSetting`]: the numbers behind the scaled and the paper's settings, every loop's period, the stability check |
//! | [`build`](mod@build) | the world and the controller of a run ([`build::AnyController`], [`build::RunController`]) |
//! | [`runner`] | [`run`] one spec, [`run_many`] on every core (thread-count independent) |
//! | [`metrics`] | collisions (2 N filter), force statistics, tracking, confusion matrix |
//! | [`config`] | TOML scenario files: grids, seeds, filters, shards |
//! | [`report`] | `runs.jsonl`, `summary.md`, plots; merging shards |
//! | [`manifest`] | a report folder's `manifest.json` (the matrix's fingerprint, the shard); the checked merge of shards |
//! | [`convergence`] | the same runs at two plant steps, compared per scenario |
//! | [`link`] | the UR3 link: the simulated UR3 controller built from a run's spec |
//!
//! `cargo xtask scenarios` is the command-line front end; everything here is usable from a
//! program of your own:
//!
//! ```
//! use msp_scenario::{RunStatus, config, run_many};
//!
//! let matrix = config::parse(
//!     r#"
//!     [[scenario]]
//!     name = "short"
//!     study = "simulation"
//!     initial_error_mm = [3, -3]
//!     duration_s = 0.05
//!     "#,
//!     "example.toml",
//! )?;
//! let runs = config::select(&matrix, &config::Selection::default())?;
//! assert_eq!(runs.len(), 2);
//! let results = run_many(&runs, 2, &|p| eprintln!("{}/{} done", p.done, p.total));
//! // 50 ms is too short to reach the hole: both runs time out, seeded and reproducible.
//! assert!(results.iter().all(|r| r.status == RunStatus::Timeout && !r.success));
//! assert_eq!(results[0].spec.initial_error_mm, 3.0);
//! # Ok::<(), msp_scenario::ScenarioError>(())
//! ```

pub mod build;
pub mod config;
pub mod convergence;
pub mod error;
pub mod link;
pub mod manifest;
pub mod metrics;
pub mod report;
pub mod runner;
pub mod setting;
pub mod spec;

pub use config::{Scenario, Selection, parse, select};
pub use error::{Result, ScenarioError};
pub use runner::{Progress, RunResult, RunStatus, run, run_many, run_many_until, run_many_with};
pub use setting::ControlSetting;
pub use spec::{
    CameraKind, ErrorAxis, Fault, Inertia, Method, Placement, RobotKind, RunSpec, Sampler, Setting,
    Start, Study, Uncertainty, Weighting, Workpiece,
};
