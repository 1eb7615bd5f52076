//! Interactive exploration for peg-in-hole: exact or hybrid Monte Carlo sampling, multi-sensor
//! likelihoods and the Gaussian refit of the hole features (MSP equations 4-15).
//!
//! Section 3.1 of the paper is a Gaussian particle filter over the six hole features
//! `z = [A1, A2, B1, B2, C1, C2]` (the triangle `A`, `B`, `C` of (1), `B` the target). One
//! update per exploration (a contact episode, or a camera frame while the camera sees):
//!
//! 1. widen the prior by the random walk, `N(mu, Sigma + Sigma_Delta)` (6);
//! 2. draw `N` particles from it (5) exactly by the Cholesky factor (the default) or by the
//!    paper's Hamiltonian Monte Carlo ([`hmc`], in whitened coordinates; [`sampling`]);
//! 3. weight them by the position (7)-(8), force (9) and vision (10) likelihoods
//!    ([`likelihood`]), combined by (11) as printed or as a Bayesian product
//!    ([`Integration`]), in log space ([`weights`]);
//! 4. refit the Gaussian from the weighted moments (13)-(15), floored to stay positive
//!    definite ([`refit`]), and report the effective sample size.
//!
//! A camera reading that carries its own covariance (a depth camera's fit) is weighted by it
//! (the vision likelihood's `Sigma` from the image); alone, under the Bayesian product, it
//! updates the belief in closed form instead of through particles ([`conjugate`]).
//!
//! The [`Estimator`] owns its buffers and allocates nothing per update. Its prior is whatever
//! the caller hands it: in the MSP, the corrected mean of (44).
//!
//! ```
//! use msp_estimate::{Estimator, EstimatorConfig, Measurement};
//! use msp_types::{FeatureBelief, FeatureVector, HoleFeatures, Wall, WallClassifier};
//! use nalgebra::{Rotation2, Vector2};
//! use rand::SeedableRng;
//!
//! // Workpiece 1 as the tip sees it: B = (80 mm, 0), rim 20 mm wide.
//! let truth = HoleFeatures::new(Vector2::new(0.0, 0.01), Vector2::new(0.08, 0.0),
//!                               Vector2::new(0.0, -0.01))?;
//! // The prior believes the hole is 3 mm off laterally, with 3 mm of doubt.
//! let shifted = truth.translated(&Vector2::new(0.0, 0.003));
//! let mut prior = FeatureBelief::diagonal(shifted.to_vector(), FeatureVector::repeat(3e-3))?;
//!
//! let mut estimator = Estimator::new(EstimatorConfig::default())?;
//! let classifier = WallClassifier::default();
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
//! for k in 0..30 {
//!     // Touch the true walls, alternating, at points spread along them.
//!     let wall = if k % 2 == 0 { Wall::Ab } else { Wall::Cb };
//!     let (p, b) = truth.wall(wall);
//!     let s = 0.1 + 0.8 * ((k * 7) % 10) as f64 / 10.0;
//!     let x_end = p + (b - p) * s - truth.inward_normal(wall) * 0.1e-3;
//!     let force = Rotation2::new(0.1) * truth.inward_normal(wall) * 5.0;
//!     let m = Measurement::from_contact(x_end, force, &classifier)?;
//!     prior = estimator.update(&prior, &m, &mut rng)?.belief;
//! }
//! let error = (prior.mean().fixed_rows::<2>(2) - truth.b()).norm();
//! assert!(error < 1e-3, "target error {error} m");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod chains;
pub mod config;
pub mod conjugate;
pub mod diagnostics;
pub mod error;
pub mod estimator;
pub mod generator;
pub mod hmc;
pub mod integration;
pub mod likelihood;
pub mod measurement;
pub mod normal;
pub mod particle;
pub mod refit;
pub mod sampling;
mod soa;
pub mod target;
pub mod weights;

pub use config::EstimatorConfig;
pub use error::{EstimateError, Result};
pub use estimator::{Estimate, Estimator};
pub use generator::Xoshiro256PlusPlusX4;
pub use hmc::{Hmc, HmcConfig};
pub use integration::Integration;
pub use likelihood::{Channel, Likelihood, PositionModel, VisionSigma};
pub use measurement::Measurement;
pub use sampling::{SamplerConfig, SamplerKind};
pub use target::{GaussianTarget, StandardGaussian, Target};

/// The README's example, run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctest;
