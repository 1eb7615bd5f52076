//! One full estimator update (sample, weight, refit) at N = 256, 1000, 4096 particles, with
//! exact and with HMC sampling, on the strategy's generator (xoshiro256++):
//! `estimate/update/exact/<n>` and `estimate/update/hmc/<n>`; and at N = 1000 on ChaCha8
//! (`estimate/update_chacha8/{exact,hmc}`), the generator before.
#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use msp_estimate::Xoshiro256PlusPlusX4;
use msp_estimate::{Estimator, EstimatorConfig, Measurement, SamplerKind};
use msp_types::{FeatureBelief, FeatureVector, HoleFeatures, Wall, WallClassifier};
use nalgebra::{Rotation2, Vector2};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn bench_updates(c: &mut Criterion) {
    let truth = HoleFeatures::new(
        Vector2::new(0.0, 0.01),
        Vector2::new(0.08, 0.0),
        Vector2::new(0.0, -0.01),
    )
    .unwrap();
    // A prior 1 mm off with 1 mm of doubt: a mid-exploration update.
    let prior = FeatureBelief::diagonal(
        truth.translated(&Vector2::new(0.0, 1e-3)).to_vector(),
        FeatureVector::repeat(1e-3),
    )
    .unwrap();
    let (p, b) = truth.wall(Wall::Ab);
    let x_end = p + (b - p) * 0.6 - truth.inward_normal(Wall::Ab) * 0.1e-3;
    let force = Rotation2::new(0.1) * truth.inward_normal(Wall::Ab) * 5.0;
    let m = Measurement::from_contact(x_end, force, &WallClassifier::default()).unwrap();
    for (name, kind) in [("exact", SamplerKind::Exact), ("hmc", SamplerKind::Hmc)] {
        let mut group = c.benchmark_group(format!("estimate/update/{name}"));
        for n in [256usize, 1000, 4096] {
            let mut config = EstimatorConfig {
                particles: n,
                ..EstimatorConfig::default()
            };
            config.sampler.kind = kind;
            let mut estimator = Estimator::new(config).unwrap();
            let mut rng = Xoshiro256PlusPlusX4::seed_from_u64(1);
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::from_parameter(n), &n, |bench, _| {
                bench.iter(|| {
                    black_box(
                        estimator
                            .update(black_box(&prior), black_box(&m), &mut rng)
                            .unwrap(),
                    )
                });
            });
        }
        group.finish();
        let mut config = EstimatorConfig {
            particles: 1000,
            ..EstimatorConfig::default()
        };
        config.sampler.kind = kind;
        let mut estimator = Estimator::new(config).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        c.bench_function(&format!("estimate/update_chacha8/{name}"), |bench| {
            bench.iter(|| {
                black_box(
                    estimator
                        .update(black_box(&prior), black_box(&m), &mut rng)
                        .unwrap(),
                )
            });
        });
    }
}

criterion_group!(benches, bench_updates);
criterion_main!(benches);
