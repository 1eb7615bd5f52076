//! Measurement likelihoods `p(measurement | z_i)`, each its own type behind one trait.
//!
//! | sensor | paper | type |
//! | --- | --- | --- |
//! | end position on the collided wall | (7)-(8) | [`SumOfDistances`] |
//! | end position, perpendicular distance (alternative to (7)) | - | [`Perpendicular`] |
//! | contact force in the friction cone | (9) | [`ForceCone`] |
//! | camera feature estimate | (10) | [`VisionLikelihood`] |
//!
//! Each model is prepared once per update with the measurement and the prior (it caches what
//! it reads, and says whether it has a reading at all), then scores particles. A model belongs
//! to a [`Channel`]: the touch terms multiply into `p(z | X_end) p(z | X_end, F_e)` of (11), the
//! vision terms form `p(X_e,vision | z)`; [`crate::Integration`] combines the two. A user adds
//! a sensor by implementing [`Likelihood`] and handing it to
//! [`crate::Estimator::add_likelihood`].

mod force;
mod position;
mod vision;

pub use force::{ForceCone, ForceConfig, cone_log_likelihood};
pub use position::{
    ContactOffset, Perpendicular, PerpendicularResidual, PositionConfig, PositionLikelihood,
    PositionModel, PositionTerm, SumOfDistances, SumOfDistancesResidual, WallResidual,
    perpendicular_residuals, perpendicular_residuals_in, sum_of_distances_residual,
    sum_of_distances_residual_in,
};
pub use vision::{VisionConfig, VisionLikelihood, VisionSigma};

use msp_types::{FeatureBelief, FeatureVector};

use crate::measurement::Measurement;

/// Which term of the weighted integration (11) a likelihood belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Channel {
    /// A touch term: multiplied into `p(z | X_end) p(z | X_end, F_e)`; when no touch model
    /// has a reading the term is 1 (uninformative).
    Touch,
    /// A vision term: multiplied into `p(X_e,vision | z)`; when no vision model has a reading
    /// (occluded) the term is 0 in (11) as written and 1 in the Bayesian product.
    Vision,
}

/// A measurement likelihood `p(measurement | z)` over particles `z = [A1, A2, B1, B2, C1, C2]`.
///
/// Values are natural logarithms of *unnormalised* likelihoods (at most 1 for the paper's
/// models, so that a particle that explains the measurement perfectly scores `0`); `-inf` is
/// "impossible". Implementations must be pure per particle and must not allocate.
pub trait Likelihood {
    /// The term of (11) this likelihood contributes to.
    fn channel(&self) -> Channel;

    /// Reads this sensor's part of `measurement` (and, where the model needs it, the prior of
    /// this update). Returns `false` when the sensor has no reading (no contact, camera
    /// occluded); then [`log_likelihood`](Self::log_likelihood) is not called this update.
    fn prepare(&mut self, measurement: &Measurement, prior: &FeatureBelief) -> bool;

    /// `ln p(measurement | z)` for one particle, after a successful `prepare`.
    fn log_likelihood(&self, particle: &FeatureVector) -> f64;

    /// Adds `ln p(measurement | z_i)` to `log_out[i]` for every particle (override for a
    /// vectorised version).
    fn accumulate(&self, particles: &[FeatureVector], log_out: &mut [f64]) {
        for (z, out) in particles.iter().zip(log_out.iter_mut()) {
            *out += self.log_likelihood(z);
        }
    }
}
