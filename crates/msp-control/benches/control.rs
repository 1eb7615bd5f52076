//! Benchmarks: one control step of the Cartesian controller (pliability model + sliding mode on
//! a planar 4-joint arm), and one MSP exploration cycle (estimate at N = 1000, correct, decide).

#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::needless_range_loop,
    missing_docs
)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use msp_control::{
    CartesianController, Compliance, ImpedanceParams, InnerLoop, PliabilityModel, SlidingMode,
    SlidingModeGains,
};
use msp_correct::{Corrector, CorrectorConfig, Observation};
use msp_estimate::Xoshiro256PlusPlusX4;
use msp_estimate::{Estimator, EstimatorConfig, Measurement};
use msp_evidence::decision::{Decider, DecisionConfig, ForceReading};
use msp_types::{FeatureBelief, HoleFeatures, Robot, SensorFrame, WallClassifier};
use nalgebra::{Matrix2x4, Vector2, Vector4, Vector6};
use rand::SeedableRng;

/// Kinematics of a planar serial arm with four revolute joints (the bench's own model: this
/// crate never depends on the plant).
#[derive(Clone)]
struct Planar4 {
    links: [f64; 4],
}

impl Planar4 {
    fn angles(q: &Vector4<f64>) -> [f64; 4] {
        let mut a = [0.0; 4];
        let mut s = 0.0;
        for i in 0..4 {
            s += q[i];
            a[i] = s;
        }
        a
    }
}

impl Robot<4, 2> for Planar4 {
    fn end_position(&self, q: &Vector4<f64>) -> Vector2<f64> {
        let a = Self::angles(q);
        (0..4)
            .map(|i| Vector2::new(a[i].cos(), a[i].sin()) * self.links[i])
            .sum()
    }
    fn jacobian(&self, q: &Vector4<f64>) -> Matrix2x4<f64> {
        let a = Self::angles(q);
        let mut j = Matrix2x4::zeros();
        for col in 0..4 {
            for i in col..4 {
                j[(0, col)] -= self.links[i] * a[i].sin();
                j[(1, col)] += self.links[i] * a[i].cos();
            }
        }
        j
    }
    fn jacobian_dot(&self, q: &Vector4<f64>, qd: &Vector4<f64>) -> Matrix2x4<f64> {
        let a = Self::angles(q);
        let mut rate = [0.0; 4];
        let mut s = 0.0;
        for i in 0..4 {
            s += qd[i];
            rate[i] = s;
        }
        let mut j = Matrix2x4::zeros();
        for col in 0..4 {
            for i in col..4 {
                j[(0, col)] -= self.links[i] * a[i].cos() * rate[i];
                j[(1, col)] -= self.links[i] * a[i].sin() * rate[i];
            }
        }
        j
    }
}

fn control_step(c: &mut Criterion) {
    let robot = Planar4 {
        links: [0.14, 0.12, 0.08, 0.12],
    };
    let q = Vector4::new(-0.96, 2.24, -1.28, 0.0);
    let x0 = robot.end_position(&q);
    let model = PliabilityModel::new(ImpedanceParams::experiment(), 40.0, 2e-6, x0).unwrap();
    let m_bar = msp_control::m_bar_69();
    let sliding =
        SlidingMode::new(SlidingModeGains::paper().with_lambda(2000.0), m_bar, q).unwrap();
    let mut controller = CartesianController::new(
        robot.clone(),
        Compliance::Impedance(model),
        InnerLoop::SlidingMode(sliding),
        x0 + Vector2::new(0.01, 0.0),
        Vector2::new(-6.5, 0.0),
    )
    .unwrap();
    let mut frame = SensorFrame::<4, 2>::zeroed(0.0);
    frame.q = q;
    frame.qd = Vector4::new(0.01, -0.02, 0.01, 0.0);
    frame.x_end = x0;
    frame.xd_end = robot.end_velocity(&q, &frame.qd);
    frame.f_e = Vector2::new(-3.0, 1.0);
    c.bench_function("control/step", |b| {
        b.iter(|| {
            frame.t += 2e-6;
            black_box(controller.compute(black_box(&frame)).unwrap())
        })
    });
}

fn msp_cycle(c: &mut Criterion) {
    let truth = HoleFeatures::symmetric(Vector2::new(0.08, 0.0), 0.1244, 0.08).unwrap();
    let mut mean = truth.to_vector();
    for i in 0..3 {
        mean[2 * i + 1] += 1e-3;
    }
    let prior = FeatureBelief::diagonal(mean, Vector6::repeat(1e-3)).unwrap();
    let mut estimator = Estimator::new(EstimatorConfig::default()).unwrap();
    let mut corrector = Corrector::with_prior(CorrectorConfig::default(), truth).unwrap();
    let decider = Decider::new(DecisionConfig::default()).unwrap();
    // A contact on wall AB halfway down.
    let (a, b) = truth.wall(msp_types::Wall::Ab);
    let x = a + (b - a) * 0.5;
    let force = truth.inward_normal(msp_types::Wall::Ab) * 4.0;
    let measurement = Measurement::from_contact(x, force, &WallClassifier::default()).unwrap();
    let observation =
        Observation::new(x, Vector2::new(0.02, 0.0)).with_contact(measurement.contact);
    let mut rng = Xoshiro256PlusPlusX4::seed_from_u64(1);
    let mut group = c.benchmark_group("msp/cycle");
    group.bench_function("1000", |bench| {
        bench.iter(|| {
            let e = estimator
                .update(black_box(&prior), black_box(&measurement), &mut rng)
                .unwrap();
            let corrected = corrector.step(e.mean(), &observation).unwrap();
            let error = x - corrected.target();
            let reading = ForceReading::from_vectors(force.as_slice(), &[1.0, 0.0]).unwrap();
            black_box(decider.decide(error.as_slice(), reading).unwrap())
        })
    });
    group.finish();
}

criterion_group!(benches, control_step, msp_cycle);
criterion_main!(benches);
