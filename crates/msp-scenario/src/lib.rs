//! The MSP scenario matrix: seeded closed-loop runs of the paper's studies on msp-plant's
//! simulated arm, their metrics, and the report.

pub mod build;
pub mod error;
pub mod setting;
pub mod spec;

pub use error::{Result, ScenarioError};
pub use setting::ControlSetting;
pub use spec::{ErrorAxis, Method, RunSpec, Sampler, Setting, Study, Weighting, Workpiece};
pub mod metrics;
pub mod runner;
pub use runner::{Progress, RunResult, RunStatus, run, run_many};
pub mod config;
pub use config::{Scenario, Selection, parse, select};
pub mod plot;
pub mod report;
