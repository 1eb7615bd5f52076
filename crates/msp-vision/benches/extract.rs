//! Benchmark `vision/extract`: the features of workpiece 1 from one 512 x 424 depth image
//! rendered from the default oblique pose with Kinect v2-like noise (the points, the face by
//! RANSAC, the rim, the floor, the cone by Levenberg-Marquardt, the covariance).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use msp_plant::{DepthCamera, DepthCameraConfig, HoleScene, WorkpieceConfig};
use msp_vision::{DepthView, ExtractConfig, Extractor};
use nalgebra::Vector2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn bench_extract(c: &mut Criterion) {
    let mouth = Vector2::new(0.32, 0.0);
    let camera = DepthCamera::new(DepthCameraConfig::kinect_default(mouth)).unwrap();
    let scene = HoleScene {
        mouth,
        axis: Vector2::x(),
        workpiece: WorkpieceConfig::paper_1(),
        tool_tip: None,
    };
    let mut image = camera.image();
    camera
        .render(&scene, &mut ChaCha8Rng::seed_from_u64(1), &mut image)
        .unwrap();
    let view = DepthView {
        width: image.width,
        height: image.height,
        depth_m: &image.depth_m,
    };
    let mut x = Extractor::new(ExtractConfig::default());
    let cfg = camera.config();
    c.bench_function("vision/extract", |b| {
        b.iter(|| {
            x.extract(&view, &cfg.intrinsics, &cfg.camera_in_task, &mouth)
                .unwrap()
        })
    });
}

criterion_group!(benches, bench_extract);
criterion_main!(benches);
