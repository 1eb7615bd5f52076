//! Control for MSP peg-in-hole: the pliability (impedance) model of (61)-(62), discretised
//! exactly so that both the paper's stiff simulation setting and its experiment setting are
//! stable at any control period; the sliding-mode inner loop of (63)-(66); the baselines of
//! Fig. 20; and the MSP strategy loop of Fig. 2 (see the README and `docs/equations.md`).
//!
//! ```
//! use msp_control::pliability::{ImpedanceParams, PliabilityModel};
//! use nalgebra::Vector2;
//!
//! // The simulation impedance of 5.1.1 at a 1 ms control period, starting at the target.
//! let target = Vector2::new(0.08, 0.0);
//! let mut model = PliabilityModel::new(ImpedanceParams::simulation(), 40.0, 1e-3, target)?;
//! let desired = Vector2::new(-7.5, 0.0); // F_d points back out of the hole
//! for _ in 0..1000 {
//!     model.step(&target, &Vector2::zeros(), &desired)?;
//! }
//! // In free space the command leads past the target by F_d / K_d = 5 mm.
//! assert!((model.command().x[0] - (0.08 + 7.5 / 1500.0)).abs() < 1e-9);
//! # Ok::<(), msp_control::ControlError>(())
//! ```

pub mod approach;
pub mod cartesian;
pub mod drive;
pub mod error;
pub mod motion;
pub mod pliability;
pub mod safety;
pub mod search;
pub mod second_order;
pub mod sliding;
pub mod spiral;
pub mod stability;
pub mod strategy;
#[cfg(test)]
mod test_stage;
pub mod variable;

pub use approach::{
    ApproachConfig, GuardedApproach, first_contact_depth, guard_depth, mouth_guard_depth,
};
pub use cartesian::{CartesianController, Compliance, InnerLoop};
pub use drive::SlidingDrive;
pub use error::{ControlError, Result};
pub use motion::{HarmonicMotion, MotionConfig, ServoFilter};
pub use pliability::{CartesianReference, ImpedanceParams, PliabilityModel, ReferenceFilter};
pub use safety::{Guarded, Rejection, SafeStop, SafetyCounts, SafetyLimits, StopReason};
pub use search::{FaceSearch, FaceSearchConfig, SearchStep};
pub use second_order::SecondOrder;
pub use sliding::{
    ContactCompensation, NominalInertia, SlidingMode, SlidingModeGains, SlidingState, m_bar_69,
};
pub use spiral::{SpiralParams, SpiralPhase, SpiralSearch};
pub use stability::ForceLoop;
pub use strategy::{
    CorrectionPlacement, ExplorationConfig, ExplorationRecord, MspConfig, MspController, Trigger,
};
pub use variable::{VariableImpedance, VariableImpedanceParams};

/// The README's example, run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
