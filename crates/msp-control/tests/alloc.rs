//! The control loop allocates nothing per step: the Cartesian controller and the whole MSP
//! strategy (explorations included) after warm-up, counted by a global allocator on the
//! measuring thread only (the test harness's own threads may allocate meanwhile).

#![allow(unsafe_code, clippy::unwrap_used, clippy::expect_used)]

mod common;
use common::Stage;
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

use msp_control::{
    CartesianController, Compliance, Guarded, ImpedanceParams, InnerLoop, MotionConfig, MspConfig,
    MspController, PliabilityModel, SafetyLimits,
};
use msp_types::{
    Controller, FeatureBelief, HoleFeatures, SensorFrame, TaskSpec, Wall, WallClassifier,
};
use nalgebra::{Vector2, Vector6};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Whether this thread's allocations are counted (const-initialised: reading it never
    /// allocates, so the allocator may).
    static COUNTED: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Counts this thread's allocations from now on.
fn count_this_thread() {
    COUNTED.with(|c| c.set(true));
}

// SAFETY: forwards to the system allocator and only counts calls.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTED.try_with(std::cell::Cell::get).unwrap_or(false) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_msp_loop_behind_the_safety_layer_allocates_nothing_per_step_after_warm_up() {
    let hole = HoleFeatures::symmetric(Vector2::new(0.08, 0.0), 0.1244, 0.08).unwrap();
    let x0 = Vector2::zeros();
    let model = PliabilityModel::new(ImpedanceParams::simulation(), 40.0, 1e-3, x0).unwrap();
    let inner = CartesianController::new(
        Stage,
        Compliance::Impedance(model),
        InnerLoop::PositionServo,
        x0,
        x0,
    )
    .unwrap();
    let initial = FeatureBelief::diagonal(hole.to_vector(), Vector6::repeat(1e-3)).unwrap();
    let c = MspController::new(
        inner,
        // With a platform's motion to fit: the motion model runs every period too.
        MspConfig {
            motion: Some(MotionConfig::platform(2.0, 1e-3)),
            ..MspConfig::default()
        },
        TaskSpec::default(),
        initial,
        ChaCha8Rng::seed_from_u64(1),
    )
    .unwrap();
    // Behind the safety layer, as every method runs in the matrix.
    let limits = SafetyLimits {
        ft_range_n: 150.0,
        joint_lower_rad: Vector2::repeat(-1.0),
        joint_upper_rad: Vector2::repeat(1.0),
        joint_speed_rad_s: 10.0,
        end_speed_m_s: 1.0,
        jump_factor: 2.0,
        max_force_age_s: 0.01,
        torque_n_m: Vector2::repeat(50.0),
        workspace_lower_m: Vector2::repeat(-1.0),
        workspace_upper_m: Vector2::repeat(1.0),
        command_speed_m_s: 0.5,
        contact_stiffness_n_m: Some(1e5),
        f_max_n: 10.0,
        max_rejected_frames: 10,
        hold_stiffness_n_m_rad: 50.0,
        hold_damping_n_m_s_rad: 5.0,
    };
    let mut c = Guarded::new(c, limits).unwrap();
    let classifier = WallClassifier::default();
    let (a, b) = hole.wall(Wall::Ab);
    let mut frame = SensorFrame::<2, 2>::zeroed(0.0);
    // Slide along AB under a wall force: an exploration every 0.5 mm of travel.
    let mut run =
        |c: &mut Guarded<MspController<Stage, ChaCha8Rng, 2>, 2, 2>, from: usize, to: usize| {
            for n in from..to {
                let s = 0.2 + 0.6 * (n as f64 / 4000.0);
                frame.t = n as f64 * 1e-3;
                frame.t_force = frame.t;
                frame.x_end = a + (b - a) * s;
                frame.q = frame.x_end;
                frame.f_e = hole.inward_normal(Wall::Ab) * 3.0;
                frame.contact = classifier.classify(&frame.f_e).unwrap();
                c.step(&frame).unwrap();
            }
        };
    run(&mut c, 0, 200);
    let before_explorations = c.inner().explorations();
    count_this_thread();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    run(&mut c, 200, 2000);
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    let explored = c.inner().explorations() - before_explorations;
    assert!(explored >= 20, "the run explored ({explored} explorations)");
    assert_eq!(
        c.counts().rejected_frames,
        0,
        "every frame passed the layer"
    );
    assert_eq!(
        allocations, 0,
        "{allocations} allocations over 1800 steps and {explored} explorations"
    );
    // The negative control: the counter sees this thread's allocations.
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let v = std::hint::black_box(vec![0u8; 64]);
    drop(v);
    assert!(ALLOCATIONS.load(Ordering::Relaxed) > before);
}
