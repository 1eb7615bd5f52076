//! The crate's one error type.
//!
//! Every fallible function returns [`Result`]. Nothing in this crate panics on user data: a bad
//! input is a variant naming the field and the value that was rejected.

use thiserror::Error;

/// Shorthand for results of this crate.
pub type Result<T, E = EstimateError> = core::result::Result<T, E>;

/// Why an estimate could not be made.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum EstimateError {
    /// A shared-type check failed: a non-finite value (`NonFinite`, naming the field, e.g.
    /// `measurement.force[1]`), a value out of range (`OutOfRange`, e.g. `estimator.particles`
    /// = 0), or a covariance that is not symmetric positive definite (`NotPositiveDefinite`,
    /// e.g. the widened prior of (6)).
    #[error(transparent)]
    Types(#[from] msp_types::Error),
    /// No particle explains the measurement: every weight of (11) is zero or non-finite, or
    /// even the best particle's log-weight is below the estimator's outlier gate
    /// (`min_log_weight`). No refit (13)-(15) exists; the caller keeps its prior.
    #[error(
        "no particle explains the measurement: the best of {particles} log-weights is \
         {max_log_weight:.4e} (all weights zero, non-finite, or below the outlier gate)"
    )]
    NoParticleExplainsMeasurement {
        /// Number of particles that were weighted.
        particles: usize,
        /// The largest log-weight seen (`-inf` when every weight is exactly zero, NaN when
        /// none is a number).
        max_log_weight: f64,
    },
    /// A camera reading updated in closed form ([`crate::conjugate`]) lies beyond the
    /// outlier gate: its Mahalanobis distance from the predicted belief is more than the
    /// vision config's `gate_sigmas`. The caller keeps its prior.
    #[error(
        "the camera's reading is {mahalanobis:.1} standard deviations from the belief, beyond \
         the outlier gate of {gate:.1}"
    )]
    ReadingOutsideGate {
        /// The reading's Mahalanobis distance from the predicted belief.
        mahalanobis: f64,
        /// The gate.
        gate: f64,
    },
    /// A sampler's target gave a non-finite log-density or gradient at the starting point.
    #[error("the target's {what} is not finite at the starting point (value {value})")]
    TargetNotFinite {
        /// `"log_density"` or `"gradient"`.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
}
