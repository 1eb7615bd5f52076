//! The MSP workspace as one dependency: re-exports every crate of the project.
//!
//! Most users pick a single crate (`msp-evidence` for belief functions, `msp-types` for the
//! shared types, `msp-plant` for the simulated world); this facade is for programs that use
//! them together, and its `tests/` hold the cross-crate integration tests.
//!
//! ```
//! use msp::types::Decision;
//! assert_ne!(Decision::Finish, Decision::Unfinish);
//! ```

pub use msp_chart as chart;
pub use msp_control as control;
pub use msp_correct as correct;
pub use msp_estimate as estimate;
pub use msp_evidence as evidence;
pub use msp_netft as netft;
pub use msp_plant as plant;
pub use msp_rtde as rtde;
pub use msp_scenario as scenario;
pub use msp_types as types;
pub use msp_ur3 as ur3;
pub use msp_vision as vision;
