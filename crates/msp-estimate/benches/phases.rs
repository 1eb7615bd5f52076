//! The phases of one update at N = 1000 on the strategy's generator (four xoshiro256++
//! streams), timed one at a time (the per-phase breakdown of `docs/performance.md`):
//! `phase/generator` (the 3000 random words alone, by one `fill_bytes`), `phase/normals` (6000
//! ziggurat normals, words included), `phase/normals_x1` (the same from one xoshiro256++
//! stream), `phase/draw_exact` (normals and the map `z = mu + L u`), `phase/draw_hmc` (the HMC
//! chains' 1000 draws and the map), `phase/refit` (normalisation (11) and refit (12)-(15) of
//! the update's own log-weights) and `phase/update_exact` (the whole update).
//! `phase/draw_exact`, `phase/draw_hmc` and `phase/refit` time the public per-particle
//! functions (`sampling::draw_exact`, `sampling::draw_hmc`, `refit::normalise_and_refit`),
//! which the estimator's own loops over its structure of arrays replaced; the estimator's
//! phases are read from a profile of `phase/update_exact` (`docs/performance.md`).
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use msp_estimate::normal::ZigguratNormal;
use msp_estimate::refit::normalise_and_refit;
use msp_estimate::sampling::{SamplerConfig, draw_exact, draw_hmc};
use msp_estimate::{Estimator, EstimatorConfig, Measurement, SamplerKind, Xoshiro256PlusPlusX4};
use msp_types::{FeatureBelief, FeatureVector, HoleFeatures, Wall, WallClassifier};
use nalgebra::{Rotation2, Vector2};
use rand::{Rng, SeedableRng};

const N: usize = 1000;

fn bench_phases(c: &mut Criterion) {
    let truth = HoleFeatures::new(
        Vector2::new(0.0, 0.01),
        Vector2::new(0.08, 0.0),
        Vector2::new(0.0, -0.01),
    )
    .unwrap();
    let prior = FeatureBelief::diagonal(
        truth.translated(&Vector2::new(0.0, 1e-3)).to_vector(),
        FeatureVector::repeat(1e-3),
    )
    .unwrap();
    let (p, b) = truth.wall(Wall::Ab);
    let x_end = p + (b - p) * 0.6 - truth.inward_normal(Wall::Ab) * 0.1e-3;
    let force = Rotation2::new(0.1) * truth.inward_normal(Wall::Ab) * 5.0;
    let m = Measurement::from_contact(x_end, force, &WallClassifier::default()).unwrap();
    let mut config = EstimatorConfig {
        particles: N,
        ..EstimatorConfig::default()
    };
    config.sampler.kind = SamplerKind::Exact;
    let mut estimator = Estimator::new(config).unwrap();
    let mut rng = Xoshiro256PlusPlusX4::seed_from_u64(1);
    let predicted = prior.widened(estimator.sigma_delta()).unwrap();
    let lower = predicted.covariance().cholesky().unwrap().l();

    c.bench_function("phase/generator", |bench| {
        let mut words = vec![0u8; 8 * 3 * N];
        bench.iter(|| {
            rng.fill_bytes(&mut words);
            black_box(&words);
        });
    });
    let mut u = vec![0.0; 6 * N];
    c.bench_function("phase/normals", |bench| {
        bench.iter(|| {
            ZigguratNormal.fill(&mut rng, &mut u);
            black_box(&u);
        });
    });
    let mut x1 = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(1);
    c.bench_function("phase/normals_x1", |bench| {
        bench.iter(|| {
            ZigguratNormal.fill(&mut x1, &mut u);
            black_box(&u);
        });
    });
    let mut out = vec![FeatureVector::zeros(); N];
    c.bench_function("phase/draw_exact", |bench| {
        bench.iter(|| {
            draw_exact(predicted.mean(), &lower, &mut rng, &mut out);
            black_box(&out);
        });
    });
    let hmc = SamplerConfig {
        kind: SamplerKind::Hmc,
        ..SamplerConfig::default()
    };
    c.bench_function("phase/draw_hmc", |bench| {
        bench.iter(|| {
            black_box(draw_hmc(predicted.mean(), &lower, &hmc, &mut rng, &mut out));
            black_box(&out);
        });
    });
    // The update's own particles and weights, as log-weights for the refit.
    estimator.update(&prior, &m, &mut rng).unwrap();
    let particles = estimator.particles().to_vec();
    let logs: Vec<f64> = estimator.weights().iter().map(|w| w.ln()).collect();
    let max = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut w = vec![0.0; N];
    let floor = estimator.config().floor_std_m;
    c.bench_function("phase/refit", |bench| {
        bench.iter(|| {
            black_box(normalise_and_refit(&particles, &logs, max, &mut w, floor).unwrap())
        });
    });
    c.bench_function("phase/update_exact", |bench| {
        bench.iter(|| {
            black_box(
                estimator
                    .update(black_box(&prior), black_box(&m), &mut rng)
                    .unwrap(),
            )
        });
    });
}

criterion_group!(benches, bench_phases);
criterion_main!(benches);
