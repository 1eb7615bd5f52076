//! Behaviour of whole updates: vision in both integration rules, occlusion, few particles
//! carrying the weight, user likelihoods, the refit's consistency and the random walk.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{ContactModel, shifted_prior, target, workpiece};
use msp_estimate::refit::{refit, symmetric_eigen};
use msp_estimate::{
    Channel, Estimator, EstimatorConfig, Integration, Likelihood, Measurement, SamplerKind,
};
use msp_types::{FeatureBelief, FeatureVector, Wall};
use nalgebra::Vector2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn config(integration: Integration) -> EstimatorConfig {
    EstimatorConfig {
        integration,
        ..EstimatorConfig::default()
    }
}

#[test]
fn vision_pulls_towards_the_camera_strongly_as_a_product_weakly_as_printed() {
    let truth = workpiece();
    let prior = shifted_prior(&truth, Vector2::new(0.0, 3e-3), 3e-3, 0.5e-3);
    // Far from the hole: the camera sees (d_r = 0.38 m > d_v = 0.1 m) and reports the truth.
    let m = Measurement::from_vision(Vector2::new(-0.3, 0.0), truth.to_vector());
    let err0 = (target(prior.mean()) - truth.b()).norm();
    let mut errors = Vec::new();
    for integration in [Integration::Product, Integration::Weighted] {
        let mut est = Estimator::new(config(integration)).unwrap();
        let e = est
            .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(1))
            .unwrap();
        assert!(e.vision && !e.touch);
        errors.push((target(e.mean()) - truth.b()).norm());
        // (11) as printed: w = 1 + p_v, so weights differ by at most a factor 2.
        if integration == Integration::Weighted {
            let (lo, hi) = est
                .weights()
                .iter()
                .fold((f64::INFINITY, 0.0f64), |(lo, hi), &w| {
                    (lo.min(w), hi.max(w))
                });
            assert!(hi / lo <= 2.0 + 1e-9, "{}", hi / lo);
        }
    }
    eprintln!(
        "vision: prior error {err0:.2e}, product {:.2e}, weighted {:.2e}",
        errors[0], errors[1]
    );
    assert!(errors[0] < 0.3 * err0, "the product trusts the camera");
    assert!(errors[1] < err0 && errors[1] > errors[0], "(11) moves less");
}

#[test]
fn occluded_camera_without_contact_leaves_the_weights_uniform() {
    let truth = workpiece();
    let prior = shifted_prior(&truth, Vector2::zeros(), 1e-3, 0.2e-3);
    // Near B: d_r < d_v, the frame does not count.
    let m = Measurement::from_vision(Vector2::new(0.05, 0.0), truth.to_vector());
    for integration in [Integration::Product, Integration::Weighted] {
        let mut est = Estimator::new(config(integration)).unwrap();
        let e = est
            .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(2))
            .unwrap();
        assert!(!e.vision && !e.touch);
        assert!(
            (e.effective_sample_size - 1000.0).abs() < 1e-6,
            "{}",
            e.effective_sample_size
        );
    }
}

#[test]
fn occluded_vision_is_zero_in_11_and_one_in_the_product_with_a_contact() {
    let truth = workpiece();
    let prior = shifted_prior(&truth, Vector2::new(0.0, 1e-3), 2e-3, 0.5e-3);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut m = ContactModel::default().contact_on(&truth, Wall::Cb, &mut rng);
    // A camera frame with the contact, but the tool is at the hole: occluded.
    m.vision = Some(truth.translated(&Vector2::new(0.0, 5e-3)).to_vector());
    let mut a = Estimator::new(config(Integration::Weighted)).unwrap();
    let mut b = Estimator::new(config(Integration::Product)).unwrap();
    let ea = a
        .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(4))
        .unwrap();
    let eb = b
        .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(4))
        .unwrap();
    assert!(!ea.vision && ea.touch);
    // Both reduce to the touch term.
    assert_eq!(ea.belief, eb.belief);
}

#[test]
fn few_particles_carrying_weight_still_refit_to_a_valid_belief() {
    let truth = workpiece();
    // A wide prior and the sharp default likelihood: only a handful of particles count.
    let prior = shifted_prior(&truth, Vector2::new(0.0, 8e-3), 10e-3, 2e-3);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let m = ContactModel::default().contact_on(&truth, Wall::Ab, &mut rng);
    let mut est = Estimator::new(EstimatorConfig {
        particles: 200,
        ..EstimatorConfig::default()
    })
    .unwrap();
    let e = est.update(&prior, &m, &mut rng).unwrap();
    eprintln!(
        "ESS {:.2} of 200, max weight {:.3}",
        e.effective_sample_size, e.max_weight
    );
    assert!(e.effective_sample_size < 20.0);
    let (eig, _) = symmetric_eigen(e.belief.covariance());
    let floor = est.config().floor_std_m;
    assert!(eig.min() >= floor * floor * (1.0 - 1e-9));
    // The belief is the refit of the stored particles and weights, centred on their mean.
    let again = refit(est.particles(), est.weights(), floor).unwrap();
    assert!((again.mean() - e.belief.mean()).amax() < 1e-15);
    assert!((again.covariance() - e.belief.covariance()).amax() < 1e-18);
    let mean: FeatureVector = est
        .particles()
        .iter()
        .zip(est.weights())
        .map(|(z, w)| z * *w)
        .sum();
    assert!((mean - e.belief.mean()).amax() < 1e-15);
}

/// A user sensor that says nothing (log-likelihood 0).
struct Silent(Channel);

impl Likelihood for Silent {
    fn channel(&self) -> Channel {
        self.0
    }
    fn prepare(&mut self, _m: &Measurement, _prior: &FeatureBelief) -> bool {
        true
    }
    fn log_likelihood(&self, _z: &FeatureVector) -> f64 {
        0.0
    }
}

/// A user sensor that knows B is no deeper than `depth`.
struct DepthStop(f64);

impl Likelihood for DepthStop {
    fn channel(&self) -> Channel {
        Channel::Touch
    }
    fn prepare(&mut self, m: &Measurement, _prior: &FeatureBelief) -> bool {
        m.contact.is_some()
    }
    fn log_likelihood(&self, z: &FeatureVector) -> f64 {
        if z[2] <= self.0 {
            0.0
        } else {
            f64::NEG_INFINITY
        }
    }
}

#[test]
fn user_likelihoods_join_their_channel() {
    let truth = workpiece();
    let prior = shifted_prior(&truth, Vector2::new(2e-3, 1e-3), 2e-3, 0.5e-3);
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let m = ContactModel::default().contact_on(&truth, Wall::Ab, &mut rng);
    for integration in [Integration::Weighted, Integration::Product] {
        // A silent extra sensor leaves the result exactly as the built-in (fused) path.
        let mut plain = Estimator::new(config(integration)).unwrap();
        let mut extra = Estimator::new(config(integration)).unwrap();
        extra.add_likelihood(Box::new(Silent(Channel::Touch)));
        let a = plain
            .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(7))
            .unwrap();
        let b = extra
            .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(7))
            .unwrap();
        assert_eq!(a.belief, b.belief, "{integration:?}");
        assert_eq!(plain.weights(), extra.weights());
        // A silent vision sensor turns on the vision term: in (11), touch + 1.
        let mut vis = Estimator::new(config(integration)).unwrap();
        vis.add_likelihood(Box::new(Silent(Channel::Vision)));
        let c = vis
            .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(7))
            .unwrap();
        assert!(c.vision);
        match integration {
            Integration::Product => assert_eq!(c.belief, a.belief),
            Integration::Weighted => assert!(c.effective_sample_size > a.effective_sample_size),
        }
    }
    // An informative one moves the estimate.
    let mut stop = Estimator::new(EstimatorConfig::default()).unwrap();
    let depth = prior.mean()[2] - 1e-3;
    stop.add_likelihood(Box::new(DepthStop(depth)));
    let e = stop
        .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(8))
        .unwrap();
    assert!(
        stop.particles()
            .iter()
            .zip(stop.weights())
            .all(|(z, w)| *w == 0.0 || z[2] <= depth)
    );
    assert!(e.mean()[2] <= depth);
}

#[test]
fn the_random_walk_widens_an_uninformative_update() {
    let truth = workpiece();
    let prior = shifted_prior(&truth, Vector2::zeros(), 1e-3, 0.2e-3);
    let mut config = EstimatorConfig {
        particles: 20_000,
        ..EstimatorConfig::default()
    };
    config.random_walk_std_m = [0.5e-3; 6];
    config.sampler.kind = SamplerKind::Exact;
    let mut est = Estimator::new(config).unwrap();
    // Nothing to see: the refit is the predicted Gaussian (6), Sigma + Sigma_Delta.
    let m = Measurement::from_vision(Vector2::new(0.05, 0.0), truth.to_vector());
    let e = est
        .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(9))
        .unwrap();
    let expected = prior.covariance() + est.sigma_delta();
    for i in 0..6 {
        let rel = e.belief.covariance()[(i, i)] / expected[(i, i)] - 1.0;
        assert!(rel.abs() < 0.05, "{i}: {rel}");
    }
}

#[test]
fn updates_without_a_reading_return_the_predicted_prior_exactly() {
    // Fifty explorations that read nothing (no contact, camera occluded) must not wander:
    // sampling and refitting an uninformative update would add Monte Carlo noise each time.
    let truth = workpiece();
    let mut belief = shifted_prior(&truth, Vector2::zeros(), 1e-3, 0.2e-3);
    let start = belief;
    let mut est = Estimator::new(EstimatorConfig::default()).unwrap();
    let m = Measurement::from_vision(Vector2::new(0.05, 0.0), truth.to_vector());
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for _ in 0..50 {
        let e = est.update(&belief, &m, &mut rng).unwrap();
        assert!(!e.touch && !e.vision && e.acceptance_rate.is_none());
        belief = e.belief;
    }
    assert_eq!(belief.mean(), start.mean());
    let expected = start.covariance() + est.sigma_delta() * 50.0;
    assert!(
        (belief.covariance() - expected).amax() < 1e-18,
        "{}",
        (belief.covariance() - expected).amax()
    );
}

#[test]
fn a_shared_translation_walk_moves_the_triangle_without_deforming_it() {
    // A platform moves the hole rigidly: the shared walk adds s^2 to every same-axis pair of
    // corners, so any difference of corners (the shape) keeps the per-corner variance alone.
    let config = EstimatorConfig {
        random_walk_std_m: [10e-6; 6],
        translation_walk_std_m: [1e-3, 2e-3],
        ..EstimatorConfig::default()
    };
    let est = Estimator::new(config).unwrap();
    let s = est.sigma_delta();
    assert_eq!(s, &s.transpose());
    for i in 0..6 {
        for j in 0..6 {
            let shared = match (i % 2, j % 2) {
                (0, 0) => 1e-6,
                (1, 1) => 4e-6,
                _ => 0.0,
            };
            let corner = if i == j { 1e-10 } else { 0.0 };
            assert!((s[(i, j)] - shared - corner).abs() < 1e-18, "({i}, {j})");
        }
    }
    assert!(s.cholesky().is_some());
    // The depth of B below A (B1 - A1) and the width A2 - C2: per-corner variance only.
    let depth = FeatureVector::from_row_slice(&[-1.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
    let width = FeatureVector::from_row_slice(&[0.0, 1.0, 0.0, 0.0, 0.0, -1.0]);
    for d in [depth, width] {
        let v = (d.transpose() * s * d)[(0, 0)];
        assert!((v - 2e-10).abs() < 1e-18, "{v}");
    }
    // The translation itself (the mean of the corners) carries the shared variance.
    let lateral = FeatureVector::from_row_slice(&[0.0, 1.0, 0.0, 1.0, 0.0, 1.0]) / 3.0;
    let v = (lateral.transpose() * s * lateral)[(0, 0)];
    assert!((v - (4e-6 + 1e-10 / 3.0)).abs() < 1e-15, "{v}");
}

/// A depth camera's own covariance as the vision likelihood's `Sigma`: weighted particles
/// agree with the closed-form Gaussian posterior `mu + P (P + S)^-1 (v - mu)` (the predicted
/// prior `P` against the reading's `S`), which the estimator takes by default; a reading sure
/// only across the hole moves the belief across it and hardly along it, where the constant
/// `sigma_v` would move both.
#[test]
fn the_image_covariance_weights_the_camera_as_the_closed_form_posterior() {
    use msp_estimate::likelihood::VisionConfig;
    use msp_types::FeatureCovariance;
    let truth = workpiece();
    // The prior 3 mm off in both axes; the camera reports the truth.
    let prior = shifted_prior(&truth, Vector2::new(3e-3, 3e-3), 3e-3, 0.5e-3);
    // Sure across the hole (0.4 mm), unsure along it (6 mm), as an oblique view can be.
    let s = FeatureCovariance::from_diagonal(&FeatureVector::new(
        36e-6, 0.16e-6, 36e-6, 0.16e-6, 36e-6, 0.16e-6,
    ));
    let mut m = Measurement::from_vision(Vector2::new(-0.3, 0.0), truth.to_vector());
    m.vision_covariance = Some(s);
    let particles = EstimatorConfig {
        particles: 4000,
        integration: Integration::Product,
        sampler: msp_estimate::SamplerConfig {
            kind: SamplerKind::Exact,
            ..Default::default()
        },
        vision: VisionConfig {
            exact_update: false,
            ..Default::default()
        },
        ..EstimatorConfig::default()
    };
    let mut est = Estimator::new(particles).unwrap();
    let e = est
        .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(21))
        .unwrap();
    assert!(e.vision && e.effective_sample_size < 1000.0);
    let mut exact = Estimator::new(EstimatorConfig {
        vision: VisionConfig::default(),
        ..particles
    })
    .unwrap();
    let x = exact
        .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(21))
        .unwrap();
    assert!(x.vision && x.acceptance_rate.is_none());
    // The closed form, computed here on its own.
    let p = prior.covariance() + est.sigma_delta();
    let v = truth.to_vector();
    let closed = prior.mean() + p * (p + s).try_inverse().unwrap() * (v - prior.mean());
    assert!(
        (x.mean() - closed).amax() < 1e-9,
        "{} against {closed}",
        x.mean()
    );
    let got = target(e.mean()) - truth.b();
    let want = target(&closed) - truth.b();
    eprintln!(
        "image Sigma: B error {:.3} / {:.3} mm by particles, {:.3} / {:.3} mm exactly, ESS {:.0}",
        got[0] * 1e3,
        got[1] * 1e3,
        want[0] * 1e3,
        want[1] * 1e3,
        e.effective_sample_size
    );
    // Within four Monte Carlo standard errors of the weighted mean: the exact posterior's
    // standard deviation of B on that axis over the square root of the ESS (0.21 mm along
    // the hole, where the posterior is 2.3 mm wide, and 0.03 mm across it).
    for k in 0..2 {
        let se = (x.belief.covariance()[(2 + k, 2 + k)] / e.effective_sample_size).sqrt();
        assert!(
            (got[k] - want[k]).abs() < 4.0 * se,
            "axis {k}: {got} against {want} (standard error {se})"
        );
    }
    // The covariances agree too: the particles' spread of B across the hole is the exact one's.
    let (pv, xv) = (e.belief.covariance()[(3, 3)], x.belief.covariance()[(3, 3)]);
    assert!((pv / xv - 1.0).abs() < 0.3, "{pv} against {xv}");
    // Across the hole the error shrinks below 0.1 mm; along it more than 1.2 of the 3 mm stay
    // (three depth coordinates of 6 mm each weigh like one of 3.5 mm).
    assert!(want[1].abs() < 0.1e-3 && want[0] > 1.2e-3, "{want}");

    // The constant sigma_v (2 mm) pulls both axes alike.
    let mut constant = Estimator::new(EstimatorConfig {
        vision: VisionConfig {
            sigma: msp_estimate::VisionSigma::Constant,
            ..Default::default()
        },
        ..particles
    })
    .unwrap();
    let c = constant
        .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(21))
        .unwrap();
    let gc = target(c.mean()) - truth.b();
    eprintln!(
        "constant sigma_v: B error {:.3} / {:.3} mm",
        gc[0] * 1e3,
        gc[1] * 1e3
    );
    assert!(
        gc[0] < want[0] - 0.5e-3 && gc[1] > want[1] + 0.2e-3,
        "{gc} against {want}"
    );
}

/// An image much surer than the belief (0.05 mm against 3 mm): no particle lands where the
/// likelihood is, so weighting them fails or leaves a few carrying everything; the exact
/// update moves the belief onto the image. A reading far outside the belief is gated.
#[test]
fn a_sure_image_is_taken_exactly_where_particles_cannot_and_an_outlier_is_gated() {
    use msp_estimate::EstimateError;
    use msp_estimate::likelihood::VisionConfig;
    use msp_types::FeatureCovariance;
    let truth = workpiece();
    let prior = shifted_prior(&truth, Vector2::new(2e-3, 3e-3), 3e-3, 0.5e-3);
    let s = FeatureCovariance::identity() * (50e-6f64).powi(2);
    let mut m = Measurement::from_vision(Vector2::new(-0.3, 0.0), truth.to_vector());
    m.vision_covariance = Some(s);
    let config = EstimatorConfig {
        integration: Integration::Product,
        ..EstimatorConfig::default()
    };
    let mut particles = Estimator::new(EstimatorConfig {
        vision: VisionConfig {
            exact_update: false,
            ..Default::default()
        },
        ..config
    })
    .unwrap();
    match particles.update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(8)) {
        Err(EstimateError::NoParticleExplainsMeasurement { .. }) => {}
        Ok(e) => assert!(
            e.effective_sample_size < 3.0 && (target(e.mean()) - truth.b()).norm() > 0.1e-3,
            "ESS {}, error {:.3} mm",
            e.effective_sample_size,
            (target(e.mean()) - truth.b()).norm() * 1e3
        ),
        Err(e) => panic!("{e}"),
    }
    let mut exact = Estimator::new(config).unwrap();
    let e = exact
        .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(8))
        .unwrap();
    assert!(
        (target(e.mean()) - truth.b()).norm() < 0.06e-3,
        "{}",
        e.mean()
    );
    // 25 mm off, 22 mm from the belief whose shared translation has 3 mm on each corner
    // (5.2 mm for the three together): about 7.3 standard deviations, beyond the gate of 6,
    // so the prior is kept; 15 mm off (4 standard deviations) is taken.
    m.vision = Some(truth.translated(&Vector2::new(0.0, 0.025)).to_vector());
    let err = exact
        .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(8))
        .unwrap_err();
    assert!(
        matches!(err, EstimateError::ReadingOutsideGate { mahalanobis, gate } if mahalanobis > gate && gate == 6.0),
        "{err}"
    );
    m.vision = Some(truth.translated(&Vector2::new(0.0, 0.015)).to_vector());
    assert!(
        exact
            .update(&prior, &m, &mut ChaCha8Rng::seed_from_u64(8))
            .is_ok()
    );
}

/// A camera that keeps contradicting a sure belief (a belief 3 mm off with 0.1 mm of doubt):
/// the first `gate_patience` readings are rejected, the next is taken with the prior widened
/// to meet the gate, and the count starts again.
#[test]
fn a_camera_that_keeps_disagreeing_reopens_the_gate() {
    use msp_estimate::EstimateError;
    use msp_types::FeatureCovariance;
    let truth = workpiece();
    let sure = shifted_prior(&truth, Vector2::new(0.0, 3e-3), 0.1e-3, 0.05e-3);
    let mut m = Measurement::from_vision(Vector2::new(-0.3, 0.0), truth.to_vector());
    m.vision_covariance = Some(FeatureCovariance::identity() * (0.1e-3f64).powi(2));
    let mut est = Estimator::new(EstimatorConfig {
        integration: Integration::Product,
        ..EstimatorConfig::default()
    })
    .unwrap();
    let patience = est.config().vision.gate_patience;
    assert_eq!(patience, 3);
    for k in 1..=patience {
        let e = est
            .update(&sure, &m, &mut ChaCha8Rng::seed_from_u64(u64::from(k)))
            .unwrap_err();
        assert!(matches!(e, EstimateError::ReadingOutsideGate { .. }), "{e}");
        assert_eq!(est.gated_readings(), (k, u64::from(k)));
    }
    let e = est
        .update(&sure, &m, &mut ChaCha8Rng::seed_from_u64(9))
        .unwrap();
    let before = (target(sure.mean()) - truth.b()).norm();
    let after = (target(e.mean()) - truth.b()).norm();
    assert!(after < 0.2 * before, "{after} of {before}");
    assert_eq!(est.gated_readings(), (0, 3));
}
