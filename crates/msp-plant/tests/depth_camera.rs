//! The depth camera against closed forms: a camera on the hole's axis reads the face at its
//! distance exactly, the floor one hole-depth farther, a wall pixel where the ray meets the
//! cone, the tool's back face at its distance; the walls lost at grazing incidence on the
//! axis and seen from the default oblique pose; the noise growing with the square of the
//! depth; flying pixels only at edges; a seeded render repeating; bad configs named.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_plant::depth_camera::oblique_pose;
use msp_plant::{
    DepthCamera, DepthCameraConfig, DepthImage, DepthNoise, HoleScene, Surface, WorkpieceConfig,
};
use nalgebra::Vector2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn mouth() -> Vector2<f64> {
    Vector2::new(0.32, 0.0)
}

fn scene(tool_tip: Option<Vector2<f64>>) -> HoleScene {
    HoleScene {
        mouth: mouth(),
        axis: Vector2::x(),
        workpiece: WorkpieceConfig::paper_1(),
        tool_tip,
    }
}

/// A camera `distance` from the mouth, `off_axis_deg` off the axis, with `noise`.
fn camera(distance: f64, off_axis_deg: f64, noise: DepthNoise) -> DepthCamera {
    DepthCamera::new(DepthCameraConfig {
        camera_in_task: oblique_pose(mouth(), distance, off_axis_deg.to_radians()),
        noise,
        ..DepthCameraConfig::kinect_default(mouth())
    })
    .unwrap()
}

fn render(c: &DepthCamera, s: &HoleScene, seed: u64) -> DepthImage {
    let mut img = c.image();
    c.render(s, &mut ChaCha8Rng::seed_from_u64(seed), &mut img)
        .unwrap();
    img
}

/// Every angle of incidence kept.
fn all_angles() -> DepthNoise {
    DepthNoise {
        max_incidence_rad: core::f64::consts::FRAC_PI_2,
        ..DepthNoise::ideal()
    }
}

#[test]
fn on_the_axis_the_face_floor_and_wall_read_their_closed_forms() {
    let d = 0.5;
    let c = camera(d, 0.0, all_angles());
    let img = render(&c, &scene(None), 0);
    let w = WorkpieceConfig::paper_1();
    let i = c.config().intrinsics;
    let (mut face, mut floor, mut wall) = (0, 0, 0);
    for v in 0..i.height {
        for u in 0..i.width {
            let k = (v * i.width + u) as usize;
            let z = f64::from(img.depth_m[k]);
            match img.truth[k] {
                // A plane square to the optical axis: one depth everywhere on it.
                Surface::Face => {
                    face += 1;
                    assert!((z - d).abs() < 1e-6, "face at ({u}, {v}): {z}");
                }
                Surface::Floor => {
                    floor += 1;
                    assert!((z - d - w.hole_depth_m).abs() < 1e-6, "floor: {z}");
                }
                Surface::Wall => {
                    wall += 1;
                    // The ray at tan(theta) off the axis meets the wall r(s) = r_top - k s
                    // where (d + s) tan(theta) = r(s).
                    let tx = (f64::from(u) - i.cx) / i.fx;
                    let ty = (f64::from(v) - i.cy) / i.fy;
                    let tan = tx.hypot(ty);
                    let r_top = 0.5 * w.hole_top_diameter_m;
                    let k_w = (r_top - 0.5 * w.hole_bottom_diameter_m) / w.hole_depth_m;
                    let s = (r_top - d * tan) / (tan + k_w);
                    assert!(
                        (z - (d + s)).abs() < 1e-6,
                        "wall at ({u}, {v}): {z} vs {}",
                        d + s
                    );
                }
                _ => {}
            }
        }
    }
    // The mouth, 40 mm at 0.5 m, is about 29 pixels across; the floor, 20 mm at 0.58 m,
    // about 12.6: areas of about 660 and 125 pixels.
    let floor_expected = core::f64::consts::PI * (i.fx * 0.01 / 0.58).powi(2);
    assert!(
        (f64::from(floor) - floor_expected).abs() < 0.1 * floor_expected,
        "{floor} floor pixels, {floor_expected:.0} expected"
    );
    let mouth_expected = core::f64::consts::PI * (i.fx * 0.02 / d).powi(2);
    assert!(
        (f64::from(floor + wall) - mouth_expected).abs() < 0.1 * mouth_expected,
        "{} pixels inside the mouth, {mouth_expected:.0} expected",
        floor + wall
    );
    assert!(face > 10_000);
}

#[test]
fn on_the_axis_the_walls_are_lost_at_grazing_incidence_and_an_oblique_view_sees_them() {
    let count = |img: &DepthImage, s: Surface| {
        img.truth
            .iter()
            .zip(&img.depth_m)
            .filter(|(t, d)| **t == s && d.is_finite())
            .count()
    };
    let on_axis = render(&camera(0.5, 0.0, DepthNoise::ideal()), &scene(None), 0);
    assert_eq!(
        count(&on_axis, Surface::Wall),
        0,
        "walls at 83 degrees are lost"
    );
    assert!(count(&on_axis, Surface::Floor) > 100);
    let default = DepthCamera::new(DepthCameraConfig {
        noise: DepthNoise::ideal(),
        ..DepthCameraConfig::kinect_default(mouth())
    })
    .unwrap();
    let oblique = render(&default, &scene(None), 0);
    let (face, wall, floor) = (
        count(&oblique, Surface::Face),
        count(&oblique, Surface::Wall),
        count(&oblique, Surface::Floor),
    );
    eprintln!("default pose: {face} face, {wall} wall, {floor} floor pixels");
    assert!(
        face > 5_000 && wall > 100 && floor > 5,
        "{face} {wall} {floor}"
    );
}

#[test]
fn the_tool_occludes_the_hole_and_reads_at_its_back_face() {
    let d = 0.8;
    let c = camera(d, 0.0, DepthNoise::ideal());
    // The tip 50 mm in front of the mouth on the axis; the tool 176 mm long behind it.
    let tip = mouth() - Vector2::new(0.05, 0.0);
    let img = render(&c, &scene(Some(tip)), 0);
    let i = c.config().intrinsics;
    let centre = (i.height / 2 * i.width + i.width / 2) as usize;
    assert_eq!(img.truth[centre], Surface::Tool);
    let back = d - 0.05 - c.config().tool_length_m;
    assert!((f64::from(img.depth_m[centre]) - back).abs() < 1e-6);
    // The tool's 20 mm disk at 0.574 m hides the mouth's 40 mm ring's centre: no floor.
    assert!(!img.truth.contains(&Surface::Floor));
    assert!(img.truth.contains(&Surface::Wall));
}

#[test]
fn the_noise_grows_with_the_square_of_the_depth() {
    let sigma_of = |d: f64| {
        let noisy = render(
            &camera(
                d,
                0.0,
                DepthNoise {
                    flying_pixel_probability: 0.0,
                    ..DepthNoise::kinect_v2()
                },
            ),
            &scene(None),
            3,
        );
        let ideal = render(&camera(d, 0.0, DepthNoise::ideal()), &scene(None), 3);
        let e: Vec<f64> = noisy
            .depth_m
            .iter()
            .zip(&ideal.depth_m)
            .zip(&ideal.truth)
            .filter(|((a, b), t)| a.is_finite() && b.is_finite() && **t == Surface::Face)
            .map(|((a, b), _)| f64::from(*a) - f64::from(*b))
            .collect();
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / e.len() as f64).sqrt()
    };
    for d in [0.6, 1.2] {
        let s = sigma_of(d);
        let expected = 1.5e-3 * d * d;
        assert!(
            (s - expected).abs() < 0.05 * expected,
            "{d} m: {s} vs {expected}"
        );
    }
}

#[test]
fn flying_pixels_appear_only_beside_depth_edges() {
    let noise = DepthNoise {
        flying_pixel_probability: 1.0,
        ..DepthNoise::ideal()
    };
    // The tool 50 mm in front of the mouth: its outline is an edge against the face.
    let s = scene(Some(mouth() - Vector2::new(0.05, 0.0)));
    let c = camera(0.5, 15.0, noise);
    let flying = render(&c, &s, 5);
    let clean = render(&camera(0.5, 15.0, DepthNoise::ideal()), &s, 5);
    let (w, h) = (clean.width as usize, clean.height as usize);
    let (mut moved, mut edges) = (0, 0);
    for v in 0..h {
        for u in 0..w {
            let k = v * w + u;
            let (a, b) = (flying.depth_m[k], clean.depth_m[k]);
            let edge = b.is_finite()
                && [
                    (u > 0).then(|| k - 1),
                    (u + 1 < w).then(|| k + 1),
                    (v > 0).then(|| k - w),
                    (v + 1 < h).then(|| k + w),
                ]
                .into_iter()
                .flatten()
                .any(|j| clean.depth_m[j].is_finite() && clean.depth_m[j] - b > 0.02);
            edges += usize::from(edge);
            if a.is_finite() && b.is_finite() && a != b {
                moved += 1;
                assert!(edge, "pixel ({u}, {v}) moved off an edge");
                assert!(a > b, "a flying pixel lies between its two sides");
            }
        }
    }
    // At a chance of 1, every edge pixel flies (the tool's outline itself is mostly lost at
    // grazing incidence, so the edges are where two surfaces are both read).
    assert!(moved > 10 && moved == edges, "{moved} of {edges}");
}

#[test]
fn a_seeded_render_repeats_and_another_seed_differs() {
    let c = DepthCamera::new(DepthCameraConfig::kinect_default(mouth())).unwrap();
    let s = scene(Some(mouth() - Vector2::new(0.03, 0.002)));
    let bits = |img: DepthImage| img.depth_m.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(render(&c, &s, 11)), bits(render(&c, &s, 11)));
    assert_ne!(bits(render(&c, &s, 11)), bits(render(&c, &s, 12)));
}

#[test]
fn bad_configs_and_scenes_are_named() {
    let base = DepthCameraConfig::kinect_default(mouth());
    let mut zero_f = base;
    zero_f.intrinsics.fx = 0.0;
    let mut off_image = base;
    off_image.intrinsics.cx = 900.0;
    let mut bad_noise = base;
    bad_noise.noise.flying_pixel_probability = 1.5;
    let mut ranges = base;
    ranges.noise.min_range_m = 9.0;
    for (c, field) in [
        (zero_f, "fx"),
        (off_image, "cx"),
        (bad_noise, "flying_pixel_probability"),
        (ranges, "min_range_m"),
    ] {
        let e = DepthCamera::new(c).unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
    }
    let cam = DepthCamera::new(base).unwrap();
    let mut img = cam.image();
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let tilted = HoleScene {
        axis: Vector2::new(1.0, 1.0),
        ..scene(None)
    };
    assert!(cam.render(&tilted, &mut rng, &mut img).is_err());
    let nan = scene(Some(Vector2::new(f64::NAN, 0.0)));
    assert!(cam.render(&nan, &mut rng, &mut img).is_err());
    let mut small = DepthImage::new(10, 10);
    assert!(cam.render(&scene(None), &mut rng, &mut small).is_err());
}
