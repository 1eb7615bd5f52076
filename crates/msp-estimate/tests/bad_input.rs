//! Bad input gives typed errors naming the field, never a panic, and leaves the estimator
//! usable.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{ContactModel, shifted_prior, workpiece};
use msp_estimate::{
    EstimateError, Estimator, EstimatorConfig, Hmc, HmcConfig, Measurement, Target,
};
use msp_types::{Contact, FeatureBelief, FeatureVector, Wall};
use nalgebra::{Matrix6, SVector, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn setup() -> (Estimator, FeatureBelief, Measurement, ChaCha8Rng) {
    let truth = workpiece();
    let prior = shifted_prior(&truth, Vector2::new(0.0, 1e-3), 2e-3, 0.5e-3);
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let m = ContactModel::default().contact_on(&truth, Wall::Ab, &mut rng);
    let estimator = Estimator::new(EstimatorConfig::default()).unwrap();
    (estimator, prior, m, rng)
}

fn field_of(e: &EstimateError) -> String {
    match e {
        EstimateError::Types(msp_types::Error::NonFinite { field, .. })
        | EstimateError::Types(msp_types::Error::OutOfRange { field, .. })
        | EstimateError::Types(msp_types::Error::NotPositiveDefinite { field, .. }) => {
            field.clone()
        }
        other => format!("{other:?}"),
    }
}

#[test]
fn non_finite_positions_forces_and_vision_are_rejected_by_field() {
    let (mut est, prior, good, mut rng) = setup();
    for (edit, field) in [
        (
            Box::new(|m: &mut Measurement| m.x_end[0] = f64::NAN) as Box<dyn Fn(&mut Measurement)>,
            "measurement.x_end[0]",
        ),
        (
            Box::new(|m: &mut Measurement| m.x_end[1] = f64::INFINITY),
            "measurement.x_end[1]",
        ),
        (
            Box::new(|m: &mut Measurement| m.force[1] = f64::NEG_INFINITY),
            "measurement.force[1]",
        ),
        (
            Box::new(|m: &mut Measurement| m.force[0] = f64::NAN),
            "measurement.force[0]",
        ),
        (
            Box::new(|m: &mut Measurement| {
                m.vision = Some(FeatureVector::new(0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0))
            }),
            "measurement.vision[2]",
        ),
        (
            Box::new(|m: &mut Measurement| m.force = Vector2::zeros()),
            "measurement.force",
        ),
    ] {
        let mut m = good;
        edit(&mut m);
        let e = est.update(&prior, &m, &mut rng).unwrap_err();
        assert_eq!(field_of(&e), field, "{e}");
        assert!(e.to_string().contains(field));
    }
    // Still usable.
    assert!(est.update(&prior, &good, &mut rng).is_ok());
}

#[test]
fn non_finite_or_indefinite_covariances_are_rejected() {
    let mean = workpiece().to_vector();
    let mut cov = Matrix6::identity() * 1e-6;
    cov[(2, 3)] = f64::NAN;
    assert!(matches!(
        FeatureBelief::new(mean, cov),
        Err(msp_types::Error::NonFinite { .. })
    ));
    let mut cov = Matrix6::identity() * 1e-6;
    cov[(4, 4)] = -1e-6;
    assert!(matches!(
        FeatureBelief::new(mean, cov),
        Err(msp_types::Error::NotPositiveDefinite { .. })
    ));
    // Sigma_Delta in the config.
    let mut config = EstimatorConfig::default();
    config.random_walk_std_m[3] = f64::INFINITY;
    let e = Estimator::new(config).unwrap_err();
    assert_eq!(field_of(&e), "estimator.random_walk_std_m[3]");
    // A valid but absurdly wide prior: no panic, a typed error or an estimate.
    let (mut est, _, m, mut rng) = setup();
    let huge = FeatureBelief::new(mean, Matrix6::identity() * 1e300).unwrap();
    match est.update(&huge, &m, &mut rng) {
        Ok(e) => assert!(e.belief.covariance().iter().all(|v| v.is_finite())),
        Err(e) => eprintln!("wide prior: {e}"),
    }
}

#[test]
fn zero_particles_is_a_config_error() {
    let config = EstimatorConfig {
        particles: 0,
        ..EstimatorConfig::default()
    };
    let e = Estimator::new(config).unwrap_err();
    assert_eq!(field_of(&e), "estimator.particles");
    assert!(serde_json::from_str::<EstimatorConfig>(r#"{"particles": 0}"#).is_err());
}

#[test]
fn every_weight_zero_is_no_particle_explains_and_the_prior_survives() {
    let (mut est, good_prior, m, mut rng) = setup();
    // A prior of inverted triangles (B above the rim): every particle is invalid, weight 0.
    let inverted = FeatureVector::new(0.08, 0.01, 0.0, 0.0, 0.08, -0.01);
    let prior = FeatureBelief::diagonal(inverted, FeatureVector::repeat(1e-5)).unwrap();
    let e = est.update(&prior, &m, &mut rng).unwrap_err();
    assert!(
        matches!(e, EstimateError::NoParticleExplainsMeasurement { particles: 1000, max_log_weight } if max_log_weight == f64::NEG_INFINITY),
        "{e}"
    );
    // The caller keeps its prior and carries on.
    assert!(est.update(&good_prior, &m, &mut rng).is_ok());
}

#[test]
fn an_outlier_contact_trips_the_gate() {
    let (mut est, prior, mut m, mut rng) = setup();
    m.x_end += Vector2::new(0.0, 0.5);
    let e = est.update(&prior, &m, &mut rng).unwrap_err();
    assert!(
        matches!(e, EstimateError::NoParticleExplainsMeasurement { max_log_weight, .. } if max_log_weight < -200.0),
        "{e}"
    );
    // With the gate disabled the best particle takes the weight.
    let mut open = Estimator::new(EstimatorConfig {
        min_log_weight: f64::NEG_INFINITY,
        ..EstimatorConfig::default()
    })
    .unwrap();
    let r = open.update(&prior, &m, &mut rng).unwrap();
    assert!(r.effective_sample_size < 2.0);
}

#[test]
fn seat_and_frames() {
    let (mut est, prior, _, mut rng) = setup();
    let truth = workpiece();
    let m = Measurement {
        x_end: *truth.b(),
        force: Vector2::new(-6.0, 0.1),
        contact: Some(Contact::Seat),
        vision: None,
        vision_covariance: None,
    };
    let e = est.update(&prior, &m, &mut rng).unwrap();
    assert!(e.touch && !e.vision);
    let mut frame = msp_types::SensorFrame::<4, 2>::zeroed(0.0);
    frame.x_end = *truth.b();
    frame.f_e = Vector2::new(-6.0, 0.0);
    frame.contact = Some(Contact::Seat);
    assert!(est.update_frame(&prior, &frame, &mut rng).is_ok());
    frame.qd[2] = f64::NAN;
    let e = est.update_frame(&prior, &frame, &mut rng).unwrap_err();
    assert_eq!(field_of(&e), "frame.qd[2]");
}

#[test]
fn hmc_rejects_a_non_finite_start() {
    struct Bad;
    impl Target<2> for Bad {
        fn log_density(&self, _x: &SVector<f64, 2>) -> f64 {
            0.0
        }
        fn gradient(&self, _x: &SVector<f64, 2>) -> SVector<f64, 2> {
            SVector::from([f64::NAN, 0.0])
        }
    }
    let e = Hmc::new(HmcConfig::default(), &Bad, SVector::zeros()).unwrap_err();
    assert!(matches!(
        e,
        EstimateError::TargetNotFinite {
            what: "gradient",
            ..
        }
    ));
    let e = Hmc::new(HmcConfig::default(), &Bad, SVector::from([f64::NAN, 0.0])).unwrap_err();
    assert_eq!(field_of(&e), "hmc.start[0]");
}
