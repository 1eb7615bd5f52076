//! The hole's features from one depth image.
//!
//! A depth camera sees the workpiece's face, the mouth's rim and part of the conical wall
//! and the floor, not the features `A`, `B`, `C` the strategy uses. [`Extractor::extract`]
//! turns one image into them:
//!
//! 1. **Points.** Every read pixel back-projected ([`msp_types::Intrinsics`]) and moved into
//!    the task frame by the camera's pose `T_R^C`; the region of interest is a ball around
//!    the expected mouth (the strategy's belief).
//! 2. **The face.** A plane by RANSAC, then least squares on its inliers; its normal toward
//!    the camera is the hole's axis, reversed.
//! 3. **The rim.** Where a face pixel borders a pixel behind the face, the mouth's edge lies
//!    between the two: the midpoint of the face point and of the other pixel's ray where it
//!    crosses the face's plane.
//! 4. **The cone and the floor.** The floor is the deepest cluster of points behind the
//!    face. The rim (radius `r_top` at depth 0) and the wall (radius `r_top - k s` at depth
//!    `s`) are fitted together by Levenberg-Marquardt with a robust second pass: the mouth's
//!    centre, `r_top` and the wall's slope `k`.
//! 5. **The features.** The hole's shape (depth, radii, tilt) and the tool's tip turned into
//!    `A`, `B`, `C` by the same geometry as the simulated workpiece
//!    ([`msp_types::HoleShape::reachable`]), with their covariance propagated from the fit's.
//!
//! An image without a hole in it (occluded, out of view, too few points of a surface) is a
//! typed answer ([`ExtractError`]), never a guess.
//!
//! # Example
//!
//! ```
//! use msp_types::{Intrinsics, RigidTransform};
//! use msp_vision::{DepthView, ExtractConfig, ExtractError, Extractor};
//! use nalgebra::Vector2;
//!
//! // A flat wall 0.5 m in front of a camera looking along the task frame's +x: no hole.
//! let intrinsics = Intrinsics::kinect_v2();
//! let pose = RigidTransform::new([0.0; 3], [0.0, std::f64::consts::FRAC_PI_2, 0.0])?;
//! let depth = vec![0.5f32; 512 * 424];
//! let view = DepthView { width: 512, height: 424, depth_m: &depth };
//! let mut x = Extractor::new(ExtractConfig::default());
//! let e = x.extract(&view, &intrinsics, &pose, &Vector2::new(0.5, 0.0)).unwrap_err();
//! assert!(matches!(e, ExtractError::TooFewPoints { surface: "rim", .. }), "{e}");
//! # Ok::<(), msp_types::Error>(())
//! ```

pub mod extract;
pub mod fit;

pub use extract::{DepthView, ExtractConfig, ExtractError, Extraction, Extractor, ToolMask};

/// The README's example, run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
