//! The exact update for a camera reading with its own covariance: linear and Gaussian in the
//! features, so under the Bayesian product of (11) its posterior is Gaussian in closed form.
//!
//! The likelihood (10) with the image's `Sigma = S` is `exp(-(z - v)^T S^-1 (z - v) / 2)`,
//! and the predicted prior (6) is `N(mu, P)`. Their product is the Gaussian
//! `N(mu + K (v - mu), (I - K) P)` with the gain `K = P (P + S)^-1` (the Kalman update with
//! the identity as its measurement model), the posterior the particles of (5)-(15) can only
//! approximate, and cannot at all when the image is much surer than the prior: no particle
//! then lands where the likelihood is. The covariance is formed as Joseph's
//! `(I - K) P (I - K)^T + K S K^T`, which stays symmetric positive definite in floating
//! point, and floored as the refit's (13)-(15) is.

use msp_types::{FeatureBelief, FeatureCovariance, FeatureVector};

use crate::error::Result;
use crate::particle;
use crate::refit::floor_covariance;

/// The exact update of one reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianUpdate {
    /// The posterior, its covariance floored.
    pub belief: FeatureBelief,
    /// `ln` of the likelihood's integral under the prior,
    /// `ln E[exp(-(z - v)^T S^-1 (z - v) / 2)] = (ln det S - ln det (P + S)) / 2 - m^2 / 2`.
    pub log_evidence: f64,
    /// The reading's Mahalanobis distance from the prior, `m = sqrt((v - mu)^T (P + S)^-1
    /// (v - mu))` (what an outlier gate judges).
    pub mahalanobis: f64,
}

/// The exact posterior of `predicted` and a reading `reading` with covariance `sigma`. `None`
/// when `P + S` has no Cholesky factor in floating point, or the posterior mean is not a hole
/// triangle (the particles' truncation to valid triangles then matters: the caller weights
/// particles instead).
///
/// # Errors
/// `floor_std` not positive; a non-finite result.
pub fn gaussian_reading(
    predicted: &FeatureBelief,
    reading: &FeatureVector,
    sigma: &FeatureCovariance,
    floor_std: f64,
) -> Result<Option<GaussianUpdate>> {
    let p = predicted.covariance();
    let Some(total) = (p + sigma).cholesky() else {
        return Ok(None);
    };
    // K = P (P + S)^-1, so K^T = (P + S)^-1 P (both symmetric).
    let gain = total.solve(p).transpose();
    let innovation = reading - predicted.mean();
    let mean = predicted.mean() + gain * innovation;
    if !particle::is_hole_triangle(&mean) {
        return Ok(None);
    }
    let rest = FeatureCovariance::identity() - gain;
    let joseph = rest * p * rest.transpose() + gain * sigma * gain.transpose();
    let covariance = floor_covariance(&((joseph + joseph.transpose()) * 0.5), floor_std)?;
    let ln_det = |l: &FeatureCovariance| 2.0 * l.diagonal().iter().map(|d| d.ln()).sum::<f64>();
    let ln_det_s = sigma.cholesky().map_or(f64::NAN, |c| ln_det(&c.l()));
    let m2 = innovation.dot(&total.solve(&innovation)).max(0.0);
    let log_evidence = 0.5 * (ln_det_s - ln_det(&total.l())) - 0.5 * m2;
    let belief = FeatureBelief::new(mean, covariance)?;
    msp_types::error::check_finite("estimator.log_normaliser", log_evidence)?;
    Ok(Some(GaussianUpdate {
        belief,
        log_evidence,
        mahalanobis: m2.sqrt(),
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prior() -> FeatureBelief {
        let mean = FeatureVector::new(0.0, 0.012, 0.08, 0.002, 0.0, -0.008);
        FeatureBelief::diagonal(mean, FeatureVector::repeat(2e-3)).unwrap()
    }

    /// One dimension at a time (a diagonal prior and reading): the scalar Kalman update
    /// `mu + p / (p + s) (v - mu)`, `p s / (p + s)`, and the evidence of a 1-D Gaussian.
    #[test]
    fn diagonal_readings_update_each_coordinate_as_the_scalar_formula() {
        let prior = prior();
        let truth = FeatureVector::new(0.0, 0.01, 0.08, 0.0, 0.0, -0.01);
        let s_std = FeatureVector::new(1e-3, 0.2e-3, 3e-3, 0.5e-3, 1e-3, 0.2e-3);
        let s = FeatureCovariance::from_diagonal(&s_std.component_mul(&s_std));
        let u = gaussian_reading(&prior, &truth, &s, 1e-9).unwrap().unwrap();
        let (post, log_evidence) = (u.belief, u.log_evidence);
        let mut m2 = 0.0;
        let mut expected_evidence = 0.0;
        for i in 0..6 {
            let (p, si) = (4e-6, s[(i, i)]);
            let mu = prior.mean()[i];
            let want = mu + p / (p + si) * (truth[i] - mu);
            assert!((post.mean()[i] - want).abs() < 1e-15, "{i}");
            let var = p * si / (p + si);
            assert!(
                (post.covariance()[(i, i)] - var).abs() < 1e-12 * var.max(1e-9),
                "{i}"
            );
            expected_evidence +=
                0.5 * (si / (p + si)).ln() - 0.5 * (truth[i] - mu).powi(2) / (p + si);
            m2 += (truth[i] - mu).powi(2) / (p + si);
        }
        assert!(
            (log_evidence - expected_evidence).abs() < 1e-9,
            "{log_evidence}"
        );
        assert!((u.mahalanobis - m2.sqrt()).abs() < 1e-9);
        // Off the diagonal nothing is created.
        assert!(post.covariance()[(0, 3)].abs() < 1e-18);
    }

    #[test]
    fn a_sure_image_moves_the_belief_onto_it_and_the_floor_holds() {
        let prior = prior();
        let truth = FeatureVector::new(0.0, 0.01, 0.08, 0.0, 0.0, -0.01);
        let s = FeatureCovariance::identity() * 1e-14;
        let post = gaussian_reading(&prior, &truth, &s, 50e-6)
            .unwrap()
            .unwrap()
            .belief;
        assert!((post.mean() - truth).amax() < 1e-9);
        let eig = post.covariance().symmetric_eigenvalues();
        assert!(eig.min() >= 50e-6f64.powi(2) * (1.0 - 1e-9), "{eig}");
    }

    #[test]
    fn a_posterior_that_is_no_hole_triangle_is_left_to_the_particles() {
        let prior = prior();
        // A reading with A and C swapped: no hole, and the mean follows it.
        let flipped = FeatureVector::new(0.0, -0.01, 0.08, 0.0, 0.0, 0.01);
        let s = FeatureCovariance::identity() * 1e-10;
        assert!(
            gaussian_reading(&prior, &flipped, &s, 50e-6)
                .unwrap()
                .is_none()
        );
        assert!(gaussian_reading(&prior, &prior.mean().clone(), &s, 0.0).is_err());
    }
}
