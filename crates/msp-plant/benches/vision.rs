//! Benchmark `vision/render`: one 512 x 424 depth image of workpiece 1 from the default
//! oblique pose, the tool 30 mm in front of the mouth, Kinect v2-like noise and flying
//! pixels (217 088 rays against the face, the cone, the floor and the tool).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use msp_plant::{DepthCamera, DepthCameraConfig, HoleScene, WorkpieceConfig};
use nalgebra::Vector2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn bench_vision(c: &mut Criterion) {
    let mouth = Vector2::new(0.32, 0.0);
    let camera = DepthCamera::new(DepthCameraConfig::kinect_default(mouth)).unwrap();
    let scene = HoleScene {
        mouth,
        axis: Vector2::x(),
        workpiece: WorkpieceConfig::paper_1(),
        tool_tip: Some(mouth - Vector2::new(0.03, 0.0)),
    };
    let mut image = camera.image();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    c.bench_function("vision/render", |b| {
        b.iter(|| camera.render(&scene, &mut rng, &mut image).unwrap())
    });
}

criterion_group!(benches, bench_vision);
criterion_main!(benches);
