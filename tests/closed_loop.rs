//! Closed-loop integration: the MSP strategy with the pliability model and the sliding-mode
//! inner loop inserting the tool into msp-plant's simulated hole, joined only through
//! `msp_plant::simulate` (plant and controller meet through msp-types).
//!
//! The setting used here (stated, not tuned per case): the experiment impedance of 5.2.1
//! (`M_d = 0.2`, `B_d = 101`, `K_d = 300`) with the sliding mode at a scaled `lambda = 2000`
//! (`phi = K-hat / lambda`), the controller at 50 us (`lambda T = 0.1`) on a 50 us plant
//! step (the matrix's scaled setting), contact stiffness 1e5 N/m, the
//! reference approaching at 30 mm/s, `F_d = 6.5` N, and the random walk `Sigma_Delta` of (6)
//! set to the platform's peak speed times one settling time. The inner loop must track faster
//! than the outer force loop closes (`B_d / (k + K_d)` = 1 ms here); see docs/equations.md.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp::control::{
    CartesianController, Compliance, ImpedanceParams, InnerLoop, MspConfig, MspController,
    PliabilityModel, SlidingMode, SlidingModeGains,
};
use msp::plant::{SimulateOptions, StopReason, WorldConfig, planar_world, simulate};
use msp::types::{Controller, Decision, FeatureBelief, TaskSpec};
use nalgebra::{Matrix4, Vector2, Vector4, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The plant's step, s.
const PLANT_STEP: f64 = 50e-6;
/// The controller's period (the pliability model and the sliding mode), s.
const DT: f64 = 50e-6;
const STIFFNESS: f64 = 1e5;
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

/// One insertion from an initial feature error `error` (m, applied to every vertex), with the
/// platform moving `amplitude_m` at `frequency_hz` along the insertion axis.
fn insert(seed: u64, error: Vector2<f64>, amplitude_m: f64, frequency_hz: f64) -> Run {
    let mut wc = WorldConfig {
        seed,
        dt_s: PLANT_STEP,
        ..WorldConfig::default()
    };
    wc.contact.stiffness_n_m = STIFFNESS;
    wc.object.motion.amplitude_m = amplitude_m;
    wc.object.motion.frequency_hz = frequency_hz;
    let mut world = planar_world(&wc, 0.005).unwrap();

    let mut mean = world.truth().features.to_vector();
    for i in 0..3 {
        mean[2 * i] += error[0];
        mean[2 * i + 1] += error[1];
    }
    let initial = FeatureBelief::diagonal(mean, Vector6::repeat(error.norm().max(1e-3))).unwrap();

    let x0 = world.frame().x_end;
    let model = PliabilityModel::new(ImpedanceParams::experiment(), 40.0, DT, x0)
        .unwrap()
        .with_max_speed(0.03)
        .unwrap();
    // M-bar of (69); the controller never sees the plant's M(q).
    let m_bar = Matrix4::from_diagonal(&Vector4::new(0.005, 0.0015, 0.0015, 0.01));
    let sliding = SlidingMode::new(
        SlidingModeGains::paper().with_lambda(2000.0),
        m_bar,
        world.frame().q,
    )
    .unwrap();
    let inner = CartesianController::new(
        world.robot().clone(),
        Compliance::Impedance(model),
        InnerLoop::SlidingMode(sliding),
        x0,
        Vector2::zeros(),
    )
    .unwrap();
    let mut config = MspConfig::default();
    // Sigma_Delta of (6) is the object's motion between explorations: the platform's peak speed
    // over one settling time, at least the static default.
    let motion = core::f64::consts::TAU * frequency_hz * amplitude_m * config.exploration.settle_s;
    config.estimator.random_walk_std_m = [motion.max(config.estimator.random_walk_std_m[0]); 6];
    // The plant's contact: penetration F / k, no constant offset.
    config.estimator.position.contact_offset_m = 0.0;
    config.estimator.position.contact_compliance_m_per_n = 1.0 / STIFFNESS;
    let task = TaskSpec::new(5.0, 6.5, 10.0).unwrap();
    let mut msp = MspController::new(
        inner,
        config,
        task,
        initial,
        ChaCha8Rng::seed_from_u64(seed),
    )
    .unwrap();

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
        target_error: (msp.inner().target() - record.truth.features.target()).norm(),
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
            &insert(i as u64, error, 0.0, 1.0),
        );
    }
}

#[test]
fn inserts_into_a_hole_moving_1_mm_at_1_hz() {
    for (i, error) in [Vector2::new(0.0, 0.003), Vector2::new(0.003, 0.0)]
        .into_iter()
        .enumerate()
    {
        check(
            &format!("A = 1 mm, f = 1 Hz, error {:?} m", error.as_slice()),
            &insert(10 + i as u64, error, 0.001, 1.0),
        );
    }
}

/// Runs `n` seeded insertions from `seed0` (3 mm errors cycled over the four directions) and
/// checks: no Finish while the ground truth says unfinished, Finish within 4 s in at least 95 %,
/// and no contact force at or above F_max.
fn over_seeds(seed0: u64, n: u64, amplitude_m: f64) {
    let errors = [
        Vector2::new(0.0, 0.003),
        Vector2::new(0.0, -0.003),
        Vector2::new(0.003, 0.0),
        Vector2::new(-0.003, 0.0),
    ];
    let (mut finished, mut false_finish, mut peak, mut time) = (0u64, 0u64, 0.0f64, 0.0);
    for k in 0..n {
        let run = insert(seed0 + k, errors[(k % 4) as usize], amplitude_m, 1.0);
        let decided = run.decided == Some(Decision::Finish);
        if decided && !run.truth_finished {
            false_finish += 1;
        }
        if decided && run.truth_finished && run.t < 4.0 {
            finished += 1;
            time += run.t;
        }
        peak = peak.max(run.peak_force);
    }
    let summary = format!(
        "A = {amplitude_m} m, seeds {seed0}..{}: {finished}/{n} finished within 4 s (mean {:.2} s), \
         {false_finish} false Finish, peak force {peak:.2} N",
        seed0 + n,
        time / finished.max(1) as f64
    );
    eprintln!("{summary}");
    assert_eq!(false_finish, 0, "{summary}");
    assert!(finished * 100 >= 95 * n, "{summary}");
    assert!(peak < 10.0, "{summary}");
}

#[test]
fn over_100_seeds_a_static_hole_never_finishes_falsely() {
    over_seeds(5000, 100, 0.0);
}

#[test]
fn over_100_seeds_a_moving_hole_never_finishes_falsely() {
    over_seeds(6000, 100, 0.001);
}
