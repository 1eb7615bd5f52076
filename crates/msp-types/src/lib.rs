//! Shared value types and traits of the MSP peg-in-hole workspace.
//!
//! Every other crate of the project meets the others only through these types: the hole
//! features `X_d` of (1) ([`HoleFeatures`]), the Gaussian belief of (4) ([`Gaussian`]), the
//! [`SensorFrame`] a controller receives, the [`WallClassifier`] that tells from the force which
//! wall the tool touches, the [`Decision`] of section 3.2, the force requirements of (3)
//! ([`TaskSpec`]), the robot model traits ([`Robot`] for kinematics, [`Dynamics`] for the true
//! dynamics that only a plant knows), the [`Controller`] trait, and the [`RigidTransform`]
//! between the frames the paper names (camera, F/T sensor, tool).
//!
//! Conventions: SI units; in the planar cross-section axis 0 is the insertion depth (the tool
//! moves towards +axis 0) and axis 1 is lateral; `B` is the target, `A` the rim vertex on the
//! +lateral side; forces are those the environment exerts on the tool.
//!
//! Values with invariants are validated on construction (and on deserialisation) and report
//! an [`Error`] naming the field and value:
//!
//! ```
//! use msp_types::{Contact, HoleFeatures, TaskSpec, Wall, WallClassifier};
//! use nalgebra::Vector2;
//!
//! // Workpiece 1 of section 5.2.1 as the tip sees it: 80 mm deep, walls at 0.12 rad.
//! let hole = HoleFeatures::symmetric(Vector2::new(0.08, 0.0), 0.12, 0.08)?;
//! assert!((hole.wall_angle(Wall::Ab) - 0.12).abs() < 1e-12);
//!
//! // A force pushing the tool towards -lateral comes from wall AB.
//! let classifier = WallClassifier::default();
//! let contact = classifier.classify(&(hole.inward_normal(Wall::Ab) * 3.0))?;
//! assert_eq!(contact, Some(Contact::Wall(Wall::Ab)));
//!
//! // F_preload < F_d < F_max, or an error that says which force is wrong.
//! assert!(TaskSpec::new(5.0, 12.0, 10.0).is_err());
//! # Ok::<(), msp_types::Error>(())
//! ```

pub mod camera;
pub mod cholesky;
pub mod contact;
pub mod controller;
pub mod decision;
pub mod error;
pub mod frame;
pub mod gaussian;
pub mod hole;
pub mod memo;
pub mod robot;
pub mod sensor;
pub mod task;
pub mod triangle;

pub use camera::Intrinsics;
pub use contact::{Contact, Wall, WallClassifier};
pub use controller::{Command, Controller, whole_periods};
pub use decision::{Decision, DecisionRecord};
pub use error::{Error, Result};
pub use frame::RigidTransform;
pub use gaussian::{FeatureBelief, Gaussian, check_covariance, check_covariance_factored};
pub use hole::{Boundary, HoleShape, Reachable};
pub use robot::{Dynamics, Robot};
pub use sensor::{SensorFrame, Vision};
pub use task::TaskSpec;
pub use triangle::{FeatureCovariance, FeatureVector, HoleFeatures, Triangle, feature_covariance};

/// The README's example, run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

/// The linear-algebra crate the types are built on, re-exported so users match its version.
pub use nalgebra;

/// `Serialize` and a validating `Deserialize` for a config that derives both with
/// `#[serde(remote = "Self")]` (which makes the derived code inherent functions): a value
/// read from a file is checked by its `validate()` before anyone sees it, and an invalid one
/// is a deserialisation error naming the field and value. The crate calling it depends on
/// serde; `validate()` returns a `Result` whose error is `Display`.
///
/// ```
/// use serde::{Deserialize, Serialize};
///
/// #[derive(Debug, PartialEq, Serialize, Deserialize)]
/// #[serde(deny_unknown_fields, remote = "Self")]
/// struct Rate {
///     hz: f64,
/// }
///
/// impl Rate {
///     fn validate(&self) -> Result<(), String> {
///         if self.hz > 0.0 { Ok(()) } else { Err(format!("rate.hz must be > 0, got {}", self.hz)) }
///     }
/// }
///
/// msp_types::validated_serde!(Rate);
///
/// assert_eq!(serde_json::from_str::<Rate>(r#"{"hz": 2.0}"#).unwrap(), Rate { hz: 2.0 });
/// let e = serde_json::from_str::<Rate>(r#"{"hz": -1.0}"#).unwrap_err();
/// assert!(e.to_string().contains("rate.hz must be > 0"));
/// ```
#[macro_export]
macro_rules! validated_serde {
    ($ty:ident $(< $(const $p:ident : $t:ty),* >)?) => {
        impl $(< $(const $p: $t),* >)? serde::Serialize for $ty $(< $($p),* >)? {
            fn serialize<S: serde::Serializer>(
                &self,
                serializer: S,
            ) -> core::result::Result<S::Ok, S::Error> {
                Self::serialize(self, serializer)
            }
        }

        impl<'de $(, $(const $p: $t),*)?> serde::Deserialize<'de> for $ty $(< $($p),* >)? {
            fn deserialize<De: serde::Deserializer<'de>>(
                deserializer: De,
            ) -> core::result::Result<Self, De::Error> {
                let value = Self::deserialize(deserializer)?;
                value.validate().map_err(serde::de::Error::custom)?;
                Ok(value)
            }
        }
    };
}
