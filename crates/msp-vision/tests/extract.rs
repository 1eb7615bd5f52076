//! The extractor against the rendered depth camera's ground truth: the features of
//! workpiece 1 over many seeds, their error at two distances, the covariance's calibration,
//! and the typed answers for an occluded hole, a mouth out of view and images without a hole.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_plant::depth_camera::oblique_pose;
use msp_plant::{
    DepthCamera, DepthCameraConfig, DepthImage, DepthNoise, HoleScene, Workpiece, WorkpieceConfig,
};
use msp_types::FeatureVector;
use msp_vision::{DepthView, ExtractConfig, ExtractError, Extraction, Extractor};
use nalgebra::Vector2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn mouth() -> Vector2<f64> {
    Vector2::new(0.32, 0.0)
}

fn truth() -> FeatureVector {
    let f = *Workpiece::new(&WorkpieceConfig::paper_1())
        .unwrap()
        .features();
    f.translated(&mouth()).to_vector()
}

fn camera(distance: f64, noise: DepthNoise) -> DepthCamera {
    DepthCamera::new(DepthCameraConfig {
        camera_in_task: oblique_pose(mouth(), distance, 15f64.to_radians()),
        noise,
        ..DepthCameraConfig::kinect_default(mouth())
    })
    .unwrap()
}

fn scene(tool_tip: Option<Vector2<f64>>) -> HoleScene {
    HoleScene {
        mouth: mouth(),
        axis: Vector2::x(),
        workpiece: WorkpieceConfig::paper_1(),
        tool_tip,
    }
}

fn image(c: &DepthCamera, s: &HoleScene, seed: u64) -> DepthImage {
    let mut img = c.image();
    c.render(s, &mut ChaCha8Rng::seed_from_u64(seed), &mut img)
        .unwrap();
    img
}

fn extract(
    c: &DepthCamera,
    img: &DepthImage,
    prior: Vector2<f64>,
) -> Result<Extraction, ExtractError> {
    let view = DepthView {
        width: img.width,
        height: img.height,
        depth_m: &img.depth_m,
    };
    extract_view(ExtractConfig::default(), c, &view, prior)
}

/// One view through an extractor with `config`, seen by `c`.
fn extract_view(
    config: ExtractConfig,
    c: &DepthCamera,
    view: &DepthView<'_>,
    prior: Vector2<f64>,
) -> Result<Extraction, ExtractError> {
    Extractor::new(config).extract(
        view,
        &c.config().intrinsics,
        &c.config().camera_in_task,
        &prior,
    )
}

/// The errors over `seeds` at `distance`.
struct Errors {
    /// The largest feature component's error, m.
    worst: f64,
    /// The mean error norm, m.
    mean: f64,
    /// The normalised errors' spread, per component by the reported variances.
    spread: f64,
    /// The mean joint normalised error `e^T Sigma^-1 e` (5 for a calibrated covariance of
    /// the five dimensions the features span; the floor's sixth adds almost nothing).
    joint: f64,
}

/// The covariance's scale was calibrated, and its floor chosen, on seeds 0 to 19 at 0.5 m;
/// the tests judge them on seeds from 100.
fn errors(distance: f64, seeds: std::ops::Range<u64>) -> Errors {
    let c = camera(distance, DepthNoise::kinect_v2());
    let t = truth();
    let (mut worst, mut z2, mut n, mut sum, mut joint) = (0.0f64, 0.0, 0usize, 0.0, 0.0);
    let count = seeds.end - seeds.start;
    for seed in seeds {
        let img = image(&c, &scene(None), seed);
        // A prior 5 mm off, as the strategy's belief would be.
        let x = extract(&c, &img, mouth() + Vector2::new(0.003, -0.004))
            .unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        let e = x.features - t;
        worst = worst.max(e.amax());
        sum += e.norm();
        for i in 0..6 {
            let s = x.covariance[(i, i)].sqrt();
            z2 += (e[i] / s).powi(2);
            n += 1;
        }
        // A covariance a likelihood can invert.
        let chol = x
            .covariance
            .cholesky()
            .unwrap_or_else(|| panic!("seed {seed}: not positive definite"));
        joint += e.dot(&chol.solve(&e));
    }
    Errors {
        worst,
        mean: sum / count as f64,
        spread: (z2 / n as f64).sqrt(),
        joint: joint / count as f64,
    }
}

#[test]
fn the_features_of_workpiece_1_are_fitted_from_the_default_view_with_a_calibrated_covariance() {
    let Errors {
        worst,
        mean,
        spread,
        joint,
    } = errors(0.5, 100..140);
    eprintln!(
        "0.5 m: worst component {:.3} mm, mean error {:.3} mm, normalised spread {spread:.2}, \
         joint {joint:.2}",
        worst * 1e3,
        mean * 1e3
    );
    assert!(worst < 2e-3 && mean < 0.5e-3, "{worst} {mean}");
    assert!((0.6..1.6).contains(&spread), "{spread}");
    assert!((2.0..8.0).contains(&joint), "{joint}");
}

#[test]
fn the_error_grows_with_distance() {
    let near = errors(0.5, 100..120);
    let far = errors(0.8, 100..120);
    eprintln!(
        "0.5 m: worst {:.3} mm, mean {:.3} mm; 0.8 m: worst {:.3} mm, mean {:.3} mm, spread {:.2}, joint {:.2}",
        near.worst * 1e3,
        near.mean * 1e3,
        far.worst * 1e3,
        far.mean * 1e3,
        far.spread,
        far.joint
    );
    assert!(far.mean > near.mean);
    // The covariance grows with it: the spreads stay near 1 at 0.8 m too.
    assert!((0.5..2.0).contains(&far.spread), "{}", far.spread);
    assert!((2.0..8.0).contains(&far.joint), "{}", far.joint);
}

#[test]
fn an_ideal_image_gives_the_features_within_a_fraction_of_a_pixel() {
    let c = camera(0.5, DepthNoise::ideal());
    let x = extract(&c, &image(&c, &scene(None), 0), mouth()).unwrap();
    let e = x.features - truth();
    eprintln!(
        "ideal: error {:.4} mm, shape {:?}, points {:?}",
        e.amax() * 1e3,
        x.shape,
        x.points
    );
    assert!(e.amax() < 0.5e-3, "{e}");
}

#[test]
fn an_occluded_hole_a_mouth_out_of_view_and_holeless_images_are_typed() {
    let c = camera(0.5, DepthNoise::kinect_v2());
    // The tool 50 mm inside the mouth (masked, where the kinematics put it) hides its floor.
    let tip = mouth() + Vector2::new(0.05, 0.0);
    let occluded = image(&c, &scene(Some(tip)), 1);
    let view = DepthView {
        width: occluded.width,
        height: occluded.height,
        depth_m: &occluded.depth_m,
    };
    let mask = msp_vision::ToolMask {
        tip,
        radius_m: 0.01,
        length_m: 0.176,
        margin_m: 0.002,
    };
    let e = Extractor::new(ExtractConfig::default())
        .extract_masked(
            &view,
            &c.config().intrinsics,
            &c.config().camera_in_task,
            &mouth(),
            Some(&mask),
        )
        .unwrap_err();
    assert!(e.no_hole_visible(), "{e}");
    // A prior behind the camera.
    let img = image(&c, &scene(None), 1);
    assert_eq!(
        extract(&c, &img, mouth() - Vector2::new(2.0, 0.0)).unwrap_err(),
        ExtractError::OutOfView
    );
    // Every pixel lost, and NaN everywhere.
    let mut lost = img.clone();
    lost.depth_m.fill(f32::NAN);
    assert!(matches!(
        extract(&c, &lost, mouth()).unwrap_err(),
        ExtractError::TooFewPoints {
            surface: "face",
            found: 0,
            ..
        }
    ));
    // A buffer of the wrong size.
    let view = DepthView {
        width: img.width,
        height: img.height,
        depth_m: &img.depth_m[..100],
    };
    let e = extract_view(ExtractConfig::default(), &c, &view, mouth()).unwrap_err();
    assert!(matches!(e, ExtractError::Size { got: 100, .. }));
}

#[test]
fn the_error_grows_with_the_depth_noise() {
    let mean_error = |sigma_at_1m_m: f64| {
        let c = camera(
            0.5,
            DepthNoise {
                sigma_at_1m_m,
                ..DepthNoise::kinect_v2()
            },
        );
        (100..115)
            .map(|seed| {
                let x = extract(&c, &image(&c, &scene(None), seed), mouth()).unwrap();
                (x.features - truth()).norm()
            })
            .sum::<f64>()
            / 15.0
    };
    let (quiet, noisy) = (mean_error(0.5e-3), mean_error(4.5e-3));
    eprintln!(
        "depth noise 0.5 mm at 1 m: {:.3} mm; 4.5 mm: {:.3} mm",
        quiet * 1e3,
        noisy * 1e3
    );
    assert!(noisy > quiet);
}

#[test]
fn a_floor_out_of_sight_is_answered_not_guessed_from_the_deepest_wall() {
    // 35 degrees off the axis the floor is out of sight behind the near rim: the deepest
    // points are the far wall's, and taking them for the floor would put B too shallow.
    let c = DepthCamera::new(DepthCameraConfig {
        camera_in_task: oblique_pose(mouth(), 0.5, 35f64.to_radians()),
        noise: DepthNoise::kinect_v2(),
        ..DepthCameraConfig::kinect_default(mouth())
    })
    .unwrap();
    let img = image(&c, &scene(None), 3);
    assert!(
        !img.truth
            .iter()
            .zip(&img.depth_m)
            .any(|(t, d)| *t == msp_plant::Surface::Floor && d.is_finite())
    );
    let e = extract(&c, &img, mouth()).unwrap_err();
    assert!(
        matches!(
            e,
            ExtractError::TooFewPoints {
                surface: "floor",
                ..
            }
        ),
        "{e}"
    );
}

#[test]
fn the_tool_in_front_of_the_mouth_neither_hides_nor_biases_the_hole_from_the_side() {
    // From 15 degrees off the axis the tool, on the axis 50 to 150 mm in front of the mouth,
    // covers part of the face and casts its outline over it; the rim and the wall stay in
    // view. Its outline (lost at grazing incidence) must not be taken for the hole.
    let c = camera(0.5, DepthNoise::kinect_v2());
    let mut worst = 0.0f64;
    for d in [0.05, 0.07, 0.09, 0.11, 0.13, 0.15] {
        for seed in 200..204 {
            let img = image(&c, &scene(Some(mouth() - Vector2::new(d, 0.0))), seed);
            let x =
                extract(&c, &img, mouth()).unwrap_or_else(|e| panic!("{d} m, seed {seed}: {e}"));
            worst = worst.max((x.features - truth()).amax());
        }
    }
    eprintln!("the tool in front: worst component {:.3} mm", worst * 1e3);
    assert!(worst < 2e-3, "{worst}");
}

#[test]
fn with_the_tool_masked_an_approach_into_the_mouth_is_fitted_or_answered_never_guessed() {
    // The tool on the axis from 40 mm in front of the mouth to 50 mm inside it, masked by
    // where the robot's kinematics put it: each image gives features whose error its
    // covariance covers, or says that no hole is visible.
    let c = camera(0.5, DepthNoise::kinect_v2());
    let (mut fitted, mut answered, mut worst, mut worst_z) = (0, 0, 0.0f64, 0.0f64);
    for d in [-0.04, -0.03, -0.02, -0.01, 0.0, 0.01, 0.03, 0.05] {
        for seed in 300..306 {
            let tip = mouth() + Vector2::new(d, 0.0);
            let img = image(&c, &scene(Some(tip)), seed);
            let view = DepthView {
                width: img.width,
                height: img.height,
                depth_m: &img.depth_m,
            };
            let mask = msp_vision::ToolMask {
                tip,
                radius_m: 0.01,
                length_m: 0.176,
                margin_m: 0.002,
            };
            match Extractor::new(ExtractConfig::default()).extract_masked(
                &view,
                &c.config().intrinsics,
                &c.config().camera_in_task,
                &mouth(),
                Some(&mask),
            ) {
                Ok(x) => {
                    fitted += 1;
                    let e = x.features - truth();
                    worst = worst.max(e.amax());
                    for i in 0..6 {
                        worst_z = worst_z.max(e[i].abs() / x.covariance[(i, i)].sqrt());
                    }
                }
                Err(e) => {
                    assert!(e.no_hole_visible(), "{d} m, seed {seed}: {e}");
                    answered += 1;
                }
            }
        }
    }
    eprintln!(
        "{fitted} fitted (worst component {:.2} mm, {worst_z:.1} standard deviations), {answered} without a hole",
        worst * 1e3
    );
    assert!(fitted > 20 && answered > 5, "{fitted} {answered}");
    assert!(worst_z < 6.0, "an error of {worst_z} standard deviations");
}

#[test]
fn an_invalid_config_is_named_before_any_image_is_read() {
    assert!(ExtractConfig::default().validate().is_ok());
    let c = camera(0.5, DepthNoise::ideal());
    let img = image(&c, &scene(None), 0);
    let view = DepthView {
        width: img.width,
        height: img.height,
        depth_m: &img.depth_m,
    };
    let base = ExtractConfig::default();
    for (config, field) in [
        (
            ExtractConfig {
                roi_radius_m: f64::NAN,
                ..base
            },
            "roi_radius_m",
        ),
        (
            ExtractConfig {
                covariance_scale: 0.0,
                ..base
            },
            "covariance_scale",
        ),
        (
            ExtractConfig {
                floor_std_m: -1e-5,
                ..base
            },
            "floor_std_m",
        ),
        (
            ExtractConfig {
                max_rim_gap_rad: 7.0,
                ..base
            },
            "max_rim_gap_rad",
        ),
        (
            ExtractConfig {
                ransac_iterations: 0,
                ..base
            },
            "ransac_iterations",
        ),
        (
            ExtractConfig {
                min_points: [500, 0, 30, 5],
                ..base
            },
            "min_points[rim]",
        ),
    ] {
        let e = extract_view(config, &c, &view, mouth()).unwrap_err();
        assert!(
            matches!(e, ExtractError::Config { field: f, .. } if f == field),
            "{field}: {e}"
        );
        assert!(!e.no_hole_visible());
        assert!(e.to_string().contains(field), "{e}");
    }
    // A floor of 0 would leave the fit's own covariance, which is singular.
    let zero = ExtractConfig {
        floor_std_m: 0.0,
        ..base
    };
    assert!(matches!(
        zero.validate(),
        Err(ExtractError::Config {
            field: "floor_std_m",
            ..
        })
    ));
}
