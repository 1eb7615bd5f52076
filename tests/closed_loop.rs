//! Closed-loop integration: the MSP strategy with the pliability model and the sliding-mode
//! inner loop inserting the tool into msp-plant's simulated hole, joined only through
//! `msp_plant::simulate` (plant and controller meet through msp-types).
//!
//! The setting used here (stated, not tuned per case): the experiment impedance of 5.2.1
//! (`M_d = 0.2`, `B_d = 101`, `K_d = 300`) with the sliding mode at a scaled `lambda = 2000`
//! (`phi = K-hat / lambda`), the controller at 50 us (`lambda T = 0.1`) on a 50 us plant
//! step (the matrix's scaled setting), the F/T sensor at 1 kHz with 1 ms of latency, a 2e4 N/m
//! contact chain, the guarded approach (100 mm/s in free space, 60 mm/s near and in contact),
//! `F_d = 7.5` N (the middle of `(F_preload, F_max)`), the random walk `Sigma_Delta` of
//! (6) a shared translation at the platform's peak speed times one settling time, the
//! platform's motion (frequency, amplitude, axis) told to the controller and fitted online, the
//! Bayesian product as the weighting. As in the matrix the tool starts on the axis the initial
//! belief says, 50 mm in front of its mouth (the camera sees the hole until the tool is within
//! `d_v`), and the belief is a rigid shift of the hole by the initial error. The seeds (0-40,
//! 5000-5099, 6000-6099, 7000-7039) are apart from the matrix's. The force loop closes at the
//! sensor's 1 ms with one period of latency, stable below about 7.5e4 N/m
//! (`msp_control::ForceLoop`); see docs/equations.md.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp::control::{
    ApproachConfig, CartesianController, Compliance, GuardedApproach, ImpedanceParams, InnerLoop,
    MotionConfig, MspConfig, MspController, PliabilityModel, SlidingMode, SlidingModeGains,
    guard_depth, mouth_guard_depth,
};
use msp::estimate::Integration;
use msp::plant::{SimulateOptions, StopReason, WorldConfig, planar_world_at, simulate};
use msp::types::{Controller, Decision, FeatureBelief, TaskSpec, feature_covariance};
use msp_estimate::Xoshiro256PlusPlusX4;
use nalgebra::Vector2;
use rand::SeedableRng;

/// The plant's step, s.
const PLANT_STEP: f64 = 50e-6;
/// The controller's period (the pliability model and the sliding mode), s.
const DT: f64 = 50e-6;
const STIFFNESS: f64 = 2e4;
/// The F/T sensor's rate, Hz, and latency, s.
const FT_RATE_HZ: f64 = 1000.0;
const FT_LATENCY_S: f64 = 1e-3;
/// The approach's speed near and in contact (the tuning study's choice), m/s.
const CONTACT_SPEED: f64 = 0.06;
const DURATION_S: f64 = 5.0;

struct Run {
    stop: StopReason,
    truth_finished: bool,
    decided: Option<Decision>,
    t: f64,
    peak_force: f64,
    target_error: f64,
    explorations: u64,
}

/// Where a run starts and what the hole does.
#[derive(Debug, Clone, Copy)]
struct Conditions {
    /// Initial feature error, m (the whole triangle shifted).
    error: Vector2<f64>,
    /// Platform amplitude, m, and frequency, Hz.
    amplitude_m: f64,
    frequency_hz: f64,
    /// Tool tip in front of the estimated mouth, on the estimated axis, m (50 mm: beyond the
    /// camera's occlusion distance, as in the matrix; 5 mm: inside it, no camera frame).
    standoff_m: f64,
}

impl Conditions {
    fn static_hole(error: Vector2<f64>) -> Self {
        Self {
            error,
            amplitude_m: 0.0,
            frequency_hz: 1.0,
            standoff_m: 0.05,
        }
    }

    fn moving(error: Vector2<f64>, amplitude_m: f64, frequency_hz: f64) -> Self {
        Self {
            amplitude_m,
            frequency_hz,
            ..Self::static_hole(error)
        }
    }
}

/// One insertion under `c`: the tool starts on the axis the initial belief says, the belief a
/// rigid shift of the hole by the error (its standard deviation the error's size, one shared
/// translation plus 0.5 mm for the shape), the guarded approach, the platform's motion told
/// to the controller (frequency, amplitude, axis) and fitted online.
fn insert(seed: u64, c: Conditions) -> Run {
    let mut wc = WorldConfig {
        seed,
        dt_s: PLANT_STEP,
        ..WorldConfig::default()
    };
    wc.contact.stiffness_n_m = STIFFNESS;
    wc.sensors.force_torque.rate_hz = Some(FT_RATE_HZ);
    wc.sensors.force_torque.latency_s = FT_LATENCY_S;
    wc.object.motion.amplitude_m = c.amplitude_m;
    wc.object.motion.frequency_hz = c.frequency_hz;
    let start = Vector2::new(-c.standoff_m, 0.0) + c.error;
    let mut world = planar_world_at(&wc, start).unwrap();

    let mean = world.truth().features.translated(&c.error).to_vector();
    let sigma = c.error.norm().max(1e-3);
    let initial = FeatureBelief::new(mean, feature_covariance(&[0.5e-3; 6], &[sigma; 2])).unwrap();

    let x0 = world.frame().x_end;
    let model = PliabilityModel::new(ImpedanceParams::experiment(), 40.0, DT, x0)
        .unwrap()
        .with_max_speed(CONTACT_SPEED)
        .unwrap();
    // M-bar of (69); the controller never sees the plant's M(q).
    let m_bar = msp::control::m_bar_69();
    let sliding = SlidingMode::new(
        SlidingModeGains::paper().with_lambda(2000.0),
        m_bar,
        world.frame().q,
    )
    .unwrap();
    let approach = ApproachConfig {
        contact_speed_m_s: CONTACT_SPEED,
        ..ApproachConfig::default()
    };
    let mut guarded =
        GuardedApproach::new(approach, guard_depth(&initial, mean[3], &approach).unwrap()).unwrap();
    guarded.set_mouth_guard_depth(mouth_guard_depth(&initial, &approach).unwrap());
    let inner = CartesianController::new(
        world.robot().clone(),
        Compliance::Impedance(model),
        InnerLoop::SlidingMode(sliding),
        x0,
        Vector2::zeros(),
    )
    .unwrap()
    .with_approach(guarded);
    let mut config = MspConfig::default();
    // Sigma_Delta of (6): the platform's peak speed over one settling time, one translation.
    let peak_speed = core::f64::consts::TAU * c.frequency_hz * c.amplitude_m;
    config.estimator.translation_walk_std_m = [peak_speed * config.exploration.settle_s; 2];
    if c.amplitude_m > 0.0 {
        config.motion = Some(MotionConfig::platform(c.frequency_hz, c.amplitude_m));
    }
    // The plant's contact: penetration F / k, no constant offset; the camera's noise.
    config.estimator.position.contact_offset_m = 0.0;
    config.estimator.position.contact_compliance_m_per_n = 1.0 / STIFFNESS;
    config.estimator.vision.sigma_v_m = 1e-3;
    // The Bayesian product (the matrix's default): a camera frame counts.
    config.estimator.integration = Integration::Product;
    let task = TaskSpec::new(5.0, 7.5, 10.0).unwrap();
    // The world draws its noise from ChaCha8 on the seed, the particles from xoshiro256++.
    let rng = Xoshiro256PlusPlusX4::seed_from_u64(seed);
    let mut msp = MspController::new(inner, config, task, initial, rng).unwrap();

    let options = SimulateOptions {
        trace_every_steps: 1,
        trace_capacity: 100_000,
    };
    let record = simulate(&mut world, &mut msp, DURATION_S, &options).unwrap();
    Run {
        stop: record.stop,
        truth_finished: record.truth.finished,
        decided: msp.decision(),
        t: record.truth.t,
        peak_force: record
            .trace
            .iter()
            .map(|s| s.force.norm())
            .fold(0.0, f64::max),
        target_error: (msp.inner().moving_target() - record.truth.features.target()).norm(),
        explorations: msp.explorations(),
    }
}

fn check(label: &str, run: &Run) {
    let summary = format!(
        "{label}: stop {:?} at {:.2} s, truth finished {}, peak {:.2} N, target error {:.3} mm, {} explorations",
        run.stop,
        run.t,
        run.truth_finished,
        run.peak_force,
        run.target_error * 1e3,
        run.explorations
    );
    eprintln!("{summary}");
    assert_eq!(run.stop, StopReason::Finished, "{summary}");
    assert_eq!(run.decided, Some(Decision::Finish), "{summary}");
    assert!(
        run.truth_finished,
        "Finish only once the ground truth says finished: {summary}"
    );
    assert!(run.t < 4.0, "within 4 s: {summary}");
    assert!(
        run.peak_force < 10.0,
        "peak contact force under F_max: {summary}"
    );
    assert!(
        run.target_error < 1e-3,
        "target estimate within 1 mm: {summary}"
    );
}

#[test]
fn inserts_into_a_static_hole_from_3_mm_errors() {
    for (i, error) in [
        Vector2::new(0.0, 0.003),
        Vector2::new(0.0, -0.003),
        Vector2::new(0.003, 0.0),
        Vector2::new(-0.003, 0.0),
    ]
    .into_iter()
    .enumerate()
    {
        check(
            &format!("static, error {:?} m", error.as_slice()),
            &insert(i as u64, Conditions::static_hole(error)),
        );
    }
}

#[test]
fn inserts_into_a_hole_moving_1_mm_at_1_hz_and_3_mm_at_5_hz() {
    for (i, (a, f)) in [(0.001, 1.0), (0.003, 5.0)].into_iter().enumerate() {
        for (j, error) in [Vector2::new(0.0, 0.003), Vector2::new(0.003, 0.0)]
            .into_iter()
            .enumerate()
        {
            check(
                &format!("A = {a} m, f = {f} Hz, error {:?} m", error.as_slice()),
                &insert(
                    10 + 2 * i as u64 + j as u64,
                    Conditions::moving(error, a, f),
                ),
            );
        }
    }
}

#[test]
fn a_15_mm_lateral_error_lines_up_before_the_mouth_and_inserts() {
    check(
        "static, error 15 mm lateral",
        &insert(20, Conditions::static_hole(Vector2::new(0.0, 0.015))),
    );
}

#[test]
fn a_tool_that_lands_on_the_face_searches_along_it_and_inserts() {
    // Started inside the camera's occlusion distance with a 12 mm lateral error, no frame
    // corrects the belief: the tool lines up with the wrong axis and lands on the face beside
    // the mouth. The face's axial force is classified as a seat; the strategy recognises the
    // landing from its depth (far short of the estimated B), never says Finish there, searches
    // along the face at a light force until the tool drops into the mouth, and inserts.
    for (seed, lateral) in [(30, 0.012), (31, -0.012)] {
        let run = insert(
            seed,
            Conditions {
                standoff_m: 0.005,
                ..Conditions::static_hole(Vector2::new(0.0, lateral))
            },
        );
        check(&format!("face landing at {lateral} m (seed {seed})"), &run);
    }
}

/// Runs `n` seeded insertions from `seed0` (3 mm errors cycled over the four directions) and
/// checks: no Finish while the ground truth says unfinished, and success (Finish within 4 s
/// while the ground truth says finished, the contact force below F_max throughout) in at
/// least 95 %; returns the largest peak force.
fn over_seeds(seed0: u64, n: u64, amplitude_m: f64, frequency_hz: f64) -> f64 {
    let errors = [
        Vector2::new(0.0, 0.003),
        Vector2::new(0.0, -0.003),
        Vector2::new(0.003, 0.0),
        Vector2::new(-0.003, 0.0),
    ];
    let (mut succeeded, mut false_finish, mut peak, mut time) = (0u64, 0u64, 0.0f64, 0.0);
    let mut far = 0u64;
    for k in 0..n {
        let c = Conditions::moving(errors[(k % 4) as usize], amplitude_m, frequency_hz);
        let run = insert(seed0 + k, c);
        let decided = run.decided == Some(Decision::Finish);
        if decided && !run.truth_finished {
            false_finish += 1;
        }
        if decided && run.truth_finished && run.t < 4.0 && run.peak_force < 10.0 {
            succeeded += 1;
            time += run.t;
        }
        peak = peak.max(run.peak_force);
        if run.target_error >= 1e-3 {
            far += 1;
        }
    }
    let summary = format!(
        "A = {amplitude_m} m, f = {frequency_hz} Hz, seeds {seed0}..{}: {succeeded}/{n} \
         succeeded within 4 s (mean {:.2} s), {false_finish} false Finish, peak force {peak:.2} N, \
         {far} targets 1 mm or more off at the end",
        seed0 + n,
        time / succeeded.max(1) as f64
    );
    eprintln!("{summary}");
    assert_eq!(false_finish, 0, "{summary}");
    assert!(succeeded * 100 >= 95 * n, "{summary}");
    // The target the strategy aims at, carried with the object's fitted motion, ends within
    // 1 mm of the true one in at least 95 % of the runs (the corrections compare explorations
    // in the object's frame; compared in the task frame, 12 of the 40 runs on a hole moving
    // 3 mm at 5 Hz ended 1 mm or more off, up to 6 mm, measured before the wait for the
    // object's motion and the change of generator).
    assert!(far * 100 <= 5 * n, "{summary}");
    peak
}

#[test]
fn over_100_seeds_a_static_hole_never_finishes_falsely() {
    assert!(over_seeds(5000, 100, 0.0, 1.0) < 10.0);
}

#[test]
fn over_100_seeds_a_moving_hole_never_finishes_falsely() {
    assert!(over_seeds(6000, 100, 0.001, 1.0) < 10.0);
}

#[test]
fn over_40_seeds_a_hole_moving_3_mm_at_5_hz_inserts() {
    // 94 mm/s at the platform's peak: an impact at that speed alone can pass F_max, so the
    // bound here is the success rate (force included) and a peak bounded by the safety layer.
    assert!(over_seeds(7000, 40, 0.003, 5.0) < 12.0);
}
