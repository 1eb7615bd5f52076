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
use crate::refit::floored_gaussian;

/// The exact update of one reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GaussianUpdate {
    /// The posterior, its covariance floored.
    pub belief: FeatureBelief,
    /// `ln` of the likelihood's integral under the prior,
    /// `ln E[exp(-(z - v)^T S^-1 (z - v) / 2)] = (ln det S - ln det (P + S)) / 2 - m^2 / 2`.
    pub log_evidence: f64,
    /// The reading's Mahalanobis distance from the prediction, `m = sqrt((v - mu)^T
    /// (P + S)^-1 (v - mu))` (what the outlier gate judges; before any widening).
    pub mahalanobis: f64,
}

/// The outlier gate of [`gaussian_reading`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gate {
    /// A reading more than this many standard deviations from the prediction (its
    /// Mahalanobis distance under `P + S`) is rejected.
    Reject(f64),
    /// A reading beyond this many is taken with the prior widened just enough to put it at
    /// the gate, `P' = lambda (P + S) - S` with `lambda = (m / gate)^2` (so `P' >= P`): the
    /// readings have disagreed with the belief for long enough that the belief, not the
    /// camera, is likelier wrong.
    Widen(f64),
}

/// The exact posterior of `predicted` and a reading `reading` with covariance `sigma`, behind
/// `gate`. `None` when `P + S` has no Cholesky factor in floating point, or the posterior mean
/// is not a hole triangle (the particles' truncation to valid triangles then matters: the
/// caller weights particles instead, the gate already passed).
///
/// # Errors
/// `OutOfRange` naming `refit.floor_std_m` when `floor_std` is not positive;
/// [`crate::EstimateError::ReadingOutsideGate`] beyond a [`Gate::Reject`]; a non-finite
/// result.
pub fn gaussian_reading(
    predicted: &FeatureBelief,
    reading: &FeatureVector,
    sigma: &FeatureCovariance,
    floor_std: f64,
    gate: Gate,
) -> Result<Option<GaussianUpdate>> {
    msp_types::error::check_positive("refit.floor_std_m", floor_std)?;
    let sigma = (sigma + sigma.transpose()) * 0.5;
    let innovation = reading - predicted.mean();
    let mut p = *predicted.covariance();
    let Some(mut total) = (p + sigma).cholesky() else {
        return Ok(None);
    };
    let m2 = innovation.dot(&total.solve(&innovation)).max(0.0);
    let mahalanobis = m2.sqrt();
    match gate {
        Gate::Reject(g) if mahalanobis > g => {
            return Err(crate::EstimateError::ReadingOutsideGate {
                mahalanobis,
                gate: g,
            });
        }
        Gate::Widen(g) if mahalanobis > g => {
            let lambda = m2 / (g * g);
            p = (p + sigma) * lambda - sigma;
            let Some(widened) = (p + sigma).cholesky() else {
                return Ok(None);
            };
            total = widened;
        }
        _ => {}
    }
    // K = P (P + S)^-1, so K^T = (P + S)^-1 P (both symmetric).
    let gain = total.solve(&p).transpose();
    let mean = predicted.mean() + gain * innovation;
    if !particle::is_hole_triangle(&mean) {
        return Ok(None);
    }
    let rest = FeatureCovariance::identity() - gain;
    let joseph = rest * p * rest.transpose() + gain * sigma * gain.transpose();
    let ln_det = |l: &FeatureCovariance| 2.0 * l.diagonal().iter().map(|d| d.ln()).sum::<f64>();
    let ln_det_s = sigma.cholesky().map_or(f64::NAN, |c| ln_det(&c.l()));
    // The evidence under the prior the reading was taken with (the widened one, if widened).
    let m2_used = innovation.dot(&total.solve(&innovation)).max(0.0);
    let log_evidence = 0.5 * (ln_det_s - ln_det(&total.l())) - 0.5 * m2_used;
    let belief = floored_gaussian(mean, &((joseph + joseph.transpose()) * 0.5), floor_std)?;
    msp_types::error::check_finite("estimator.log_normaliser", log_evidence)?;
    Ok(Some(GaussianUpdate {
        belief,
        log_evidence,
        mahalanobis,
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
        let u = gaussian_reading(&prior, &truth, &s, 1e-9, Gate::Reject(f64::INFINITY))
            .unwrap()
            .unwrap();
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
        let post = gaussian_reading(&prior, &truth, &s, 50e-6, Gate::Reject(6.0))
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
        let wide = Gate::Reject(f64::INFINITY);
        assert!(
            gaussian_reading(&prior, &flipped, &s, 50e-6, wide)
                .unwrap()
                .is_none()
        );
        assert!(gaussian_reading(&prior, &prior.mean().clone(), &s, 0.0, wide).is_err());
        // The gate is judged before the triangle: a far reading is rejected, not left over.
        assert!(matches!(
            gaussian_reading(&prior, &flipped, &s, 50e-6, Gate::Reject(6.0)),
            Err(crate::EstimateError::ReadingOutsideGate { .. })
        ));
    }

    /// A correlated prior and reading: the posterior against the information form
    /// `(P^-1 + S^-1)^-1`, `Sigma (P^-1 mu + S^-1 v)`, and the evidence against determinants
    /// and an inverse computed apart (LU, not Cholesky).
    #[test]
    fn correlated_readings_agree_with_the_information_form() {
        let mean = FeatureVector::new(0.001, 0.012, 0.081, 0.002, 0.0005, -0.008);
        let mut p = FeatureCovariance::from_diagonal_element(4e-6);
        for i in 0..6 {
            for j in 0..6 {
                if i != j && i % 2 == j % 2 {
                    p[(i, j)] = 3e-6;
                }
            }
        }
        let prior = FeatureBelief::new(mean, p).unwrap();
        let truth = FeatureVector::new(0.0, 0.01, 0.08, 0.0, 0.0, -0.01);
        let mut s = FeatureCovariance::from_diagonal(&FeatureVector::new(
            1e-6, 0.04e-6, 9e-6, 0.25e-6, 1e-6, 0.04e-6,
        ));
        s[(1, 5)] = 0.02e-6;
        s[(5, 1)] = 0.02e-6;
        s[(0, 2)] = -0.5e-6;
        s[(2, 0)] = -0.5e-6;
        let u = gaussian_reading(&prior, &truth, &s, 1e-9, Gate::Reject(f64::INFINITY))
            .unwrap()
            .unwrap();
        let (pi, si) = (p.lu().try_inverse().unwrap(), s.lu().try_inverse().unwrap());
        let cov = (pi + si).lu().try_inverse().unwrap();
        let want = cov * (pi * mean + si * truth);
        assert!(
            (u.belief.mean() - want).amax() < 1e-12,
            "{}",
            u.belief.mean() - want
        );
        assert!((u.belief.covariance() - cov).amax() < 1e-15);
        let total = p + s;
        let d = truth - mean;
        let m2 = (d.transpose() * total.lu().try_inverse().unwrap() * d)[0];
        let evidence = 0.5 * (s.determinant() / total.determinant()).ln() - 0.5 * m2;
        assert!(
            (u.log_evidence - evidence).abs() < 1e-8,
            "{} {evidence}",
            u.log_evidence
        );
        assert!((u.mahalanobis - m2.sqrt()).abs() < 1e-9);
    }

    /// Past the gate, [`Gate::Widen`] takes the reading with the prior widened to put it at
    /// the gate: the mean moves further towards it than the narrow prior's would, and the
    /// posterior is wider than the narrow prior's.
    #[test]
    fn the_widened_gate_takes_the_reading_with_a_wider_prior() {
        let narrow = FeatureBelief::diagonal(
            FeatureVector::new(0.0, 0.013, 0.08, 0.003, 0.0, -0.007),
            FeatureVector::repeat(0.1e-3),
        )
        .unwrap();
        let truth = FeatureVector::new(0.0, 0.01, 0.08, 0.0, 0.0, -0.01);
        let s = FeatureCovariance::identity() * (0.1e-3f64).powi(2);
        assert!(matches!(
            gaussian_reading(&narrow, &truth, &s, 1e-9, Gate::Reject(6.0)),
            Err(crate::EstimateError::ReadingOutsideGate { .. })
        ));
        let open = gaussian_reading(&narrow, &truth, &s, 1e-9, Gate::Reject(f64::INFINITY))
            .unwrap()
            .unwrap();
        let widened = gaussian_reading(&narrow, &truth, &s, 1e-9, Gate::Widen(6.0))
            .unwrap()
            .unwrap();
        assert!(widened.mahalanobis > 6.0);
        let err = |u: &GaussianUpdate| (u.belief.mean() - truth).norm();
        assert!(
            err(&widened) < 0.5 * err(&open),
            "{} {}",
            err(&widened),
            err(&open)
        );
        assert!(widened.belief.covariance()[(3, 3)] > open.belief.covariance()[(3, 3)]);
        // Within the gate, widening changes nothing.
        let near = FeatureBelief::diagonal(truth, FeatureVector::repeat(1e-3)).unwrap();
        assert_eq!(
            gaussian_reading(&near, &truth, &s, 1e-9, Gate::Widen(6.0)).unwrap(),
            gaussian_reading(&near, &truth, &s, 1e-9, Gate::Reject(6.0)).unwrap()
        );
    }
}
