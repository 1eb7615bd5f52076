//! The controller on the simulated arm without the perception strategy: free-space tracking
//! of the sliding-mode loop with `M-bar != M(q)` and its step-size convergence, the sign of the
//! contact term of (66), and the distance from singularities along a whole insertion.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp::control::{
    CartesianController, Compliance, ContactCompensation, ImpedanceParams, InnerLoop,
    PliabilityModel, ReferenceFilter, SlidingMode, SlidingModeGains,
};
use msp::plant::{WorldConfig, planar_world};
use msp::types::{Dynamics, Robot};
use nalgebra::{Matrix4, Vector2};

fn m_bar() -> Matrix4<f64> {
    msp::control::m_bar_69()
}

/// Tracks a 5 mm circle at 1 Hz in free space, 20 mm in front of the hole, for 2 s at plant
/// and control step `dt`; returns the largest tracking error `|X_c - X_end|` after 0.5 s.
fn free_space_tracking(dt: f64) -> f64 {
    let wc = WorldConfig {
        dt_s: dt,
        ..WorldConfig::default()
    };
    let mut world = planar_world(&wc, 0.02).unwrap();
    let x0 = world.frame().x_end;
    let q0 = world.frame().q;
    // The controller's model is M-bar, not the plant's M(q): show they differ.
    let m = world.robot().mass_matrix(&q0);
    assert!((m - m_bar()).amax() > 1e-3, "M-bar must differ from M(q)");
    let filter = ReferenceFilter::new(200.0, dt, x0).unwrap();
    let sm = SlidingMode::new(SlidingModeGains::paper().with_lambda(2000.0), m_bar(), q0).unwrap();
    let mut c = CartesianController::new(
        world.robot().clone(),
        Compliance::Rigid(filter),
        InnerLoop::SlidingMode(sm),
        x0,
        Vector2::zeros(),
    )
    .unwrap();
    let mut frame = *world.frame();
    let mut worst: f64 = 0.0;
    let steps = (2.0 / dt).round() as usize;
    for n in 0..steps {
        let t = n as f64 * dt;
        let w = core::f64::consts::TAU;
        let circle = Vector2::new((w * t).cos() - 1.0, (w * t).sin()) * 0.005;
        c.set_target(x0 - Vector2::new(0.005, 0.0) + circle)
            .unwrap();
        let cmd = c.compute(&frame).unwrap();
        if t > 0.5 {
            worst = worst.max((c.command().x - frame.x_end).norm());
        }
        frame = world.step(&cmd).unwrap();
    }
    worst
}

#[test]
fn sliding_mode_tracks_in_free_space_and_halving_dt_changes_little() {
    let coarse = free_space_tracking(2e-6);
    let fine = free_space_tracking(1e-6);
    eprintln!(
        "free-space tracking: max |X_c - X_end| = {:.2} um at 2 us, {:.2} um at 1 us",
        coarse * 1e6,
        fine * 1e6
    );
    // The paper's tracking bound is 0.5 mm (Fig. 14); the boundary layer bounds the error by
    // phi / lambda = K-hat / lambda^2 = 1.75 mm in the worst case.
    assert!(coarse < 0.05e-3 && fine < 0.05e-3, "{coarse} {fine}");
    assert!(
        (coarse - fine).abs() < 0.1 * coarse.max(fine) + 1e-7,
        "{coarse} vs {fine}"
    );
}

/// Presses the tool into the seat of the static hole with the pliability model (experiment
/// impedance) and the sliding mode using `contact`, for 2.5 s; returns the RMS of
/// `|X_c - X_end|` while in contact (force above 2 N) and the smallest singular value of `J`
/// along the way.
fn press_into_the_seat(contact: ContactCompensation) -> (f64, f64) {
    let dt = 2e-6;
    let wc = WorldConfig {
        dt_s: dt,
        ..WorldConfig::default()
    };
    let mut world = planar_world(&wc, 0.005).unwrap();
    let x0 = world.frame().x_end;
    let q0 = world.frame().q;
    let b = *world.truth().features.target();
    let model = PliabilityModel::new(ImpedanceParams::experiment(), 40.0, dt, x0)
        .unwrap()
        .with_max_speed(0.03)
        .unwrap();
    let gains = SlidingModeGains {
        contact,
        ..SlidingModeGains::paper().with_lambda(2000.0)
    };
    let sm = SlidingMode::new(gains, m_bar(), q0).unwrap();
    let mut c = CartesianController::new(
        world.robot().clone(),
        Compliance::Impedance(model),
        InnerLoop::SlidingMode(sm),
        b,
        Vector2::new(-6.5, 0.0),
    )
    .unwrap();
    let mut frame = *world.frame();
    let (mut sum, mut count, mut smallest) = (0.0, 0u64, f64::INFINITY);
    for n in 0..(3.5 / dt) as usize {
        let cmd = c.compute(&frame).unwrap();
        if frame.f_e.norm() > 2.0 {
            sum += (c.command().x - frame.x_end).norm_squared();
            count += 1;
        }
        if n % 500 == 0 {
            let s = world.robot().jacobian(&world.truth().q).singular_values();
            smallest = smallest.min(s.min());
        }
        frame = world.step(&cmd).unwrap();
    }
    assert!(
        count > 100_000,
        "the tool reached the seat ({count} contact steps)"
    );
    ((sum / count as f64).sqrt(), smallest)
}

#[test]
fn the_contact_term_cancels_the_load_and_the_printed_sign_tracks_worse() {
    let (cancel, sv_cancel) = press_into_the_seat(ContactCompensation::Cancel);
    let (printed, _) = press_into_the_seat(ContactCompensation::AsPrinted);
    eprintln!(
        "tracking in contact, RMS |X_c - X_end|: {:.2} um with -J^T F_e, {:.2} um with +J^T F_e as printed; smallest singular value of J {sv_cancel:.3} m",
        cancel * 1e6,
        printed * 1e6
    );
    assert!(printed > 2.0 * cancel, "{printed} vs {cancel}");
    // A whole insertion stays away from singularities (the default arm's J has singular
    // values of 0.07-0.10 m over the hole).
    assert!(sv_cancel > 0.05, "{sv_cancel}");
}

/// A 5 mm circle at 1 Hz in front of `x0`, at time `t`.
fn circle(x0: Vector2<f64>, t: f64) -> Vector2<f64> {
    let w = core::f64::consts::TAU;
    x0 - Vector2::new(0.005, 0.0) + Vector2::new((w * t).cos() - 1.0, (w * t).sin()) * 0.005
}

/// The outer loop of a position-controlled robot: its target on the circle, `X_c` sent as a
/// position command at the controller's period.
struct CircleAtRobotPeriod {
    x0: Vector2<f64>,
    inner: CartesianController<msp::plant::Arm4, 4, 2>,
}

impl msp::types::Controller<4, 2> for CircleAtRobotPeriod {
    type Error = msp::control::ControlError;
    fn step(
        &mut self,
        frame: &msp::types::SensorFrame<4, 2>,
    ) -> Result<msp::types::Command<4, 2>, Self::Error> {
        self.inner.set_target(circle(self.x0, frame.t))?;
        self.inner.compute(frame)
    }
    fn period_s(&self) -> f64 {
        msp::types::Controller::period_s(&self.inner)
    }
}

/// Follows the circle through the drive: the reference filter at a robot's 1 ms period sends
/// `X_c` as position commands, the sliding mode follows them at `drive_period` on a
/// `plant_step` plant; returns the largest distance of the end from the drive's interpolated reference
/// and from the command itself after 0.5 s.
fn drive_tracking(plant_step: f64, drive_period: f64) -> (f64, f64) {
    use msp::control::SlidingDrive;
    use msp::plant::{SimulateOptions, simulate_observed};
    let wc = WorldConfig {
        dt_s: plant_step,
        ..WorldConfig::default()
    };
    let mut world = planar_world(&wc, 0.02).unwrap();
    let x0 = world.frame().x_end;
    let q0 = world.frame().q;
    let filter = ReferenceFilter::new(200.0, 1e-3, x0).unwrap();
    let inner = CartesianController::new(
        world.robot().clone(),
        Compliance::Rigid(filter),
        InnerLoop::PositionServo,
        x0,
        Vector2::zeros(),
    )
    .unwrap();
    let outer = CircleAtRobotPeriod { x0, inner };
    let sm = SlidingMode::new(SlidingModeGains::paper().with_lambda(2000.0), m_bar(), q0).unwrap();
    let mut drive = SlidingDrive::new(world.robot().clone(), sm, outer, drive_period).unwrap();
    // The observer runs at every trace sample, so the trace holds every plant step.
    let options = SimulateOptions {
        trace_every_steps: 1,
        trace_capacity: (2.0 / plant_step) as usize + 1,
    };
    let (mut to_reference, mut to_command) = (0.0_f64, 0.0_f64);
    simulate_observed(&mut world, &mut drive, 2.0, &options, |w, d| {
        let t = w.truth();
        if t.t > 0.5 {
            to_reference = to_reference.max((d.reference().x - t.x_end).norm());
            to_command = to_command.max((d.outer().inner.command().x - t.x_end).norm());
        }
    })
    .unwrap();
    (to_reference, to_command)
}

#[test]
fn the_drive_follows_position_commands_at_a_robot_period_on_the_arm() {
    let (coarse_ref, coarse_cmd) = drive_tracking(50e-6, 50e-6);
    let (fine_ref, fine_cmd) = drive_tracking(25e-6, 50e-6);
    eprintln!(
        "drive: max |X_ref - X_end| = {:.2} / {:.2} um, |X_c - X_end| = {:.1} / {:.1} um \
         at 50 / 25 us plant steps",
        coarse_ref * 1e6,
        fine_ref * 1e6,
        coarse_cmd * 1e6,
        fine_cmd * 1e6
    );
    // The sliding mode holds its interpolated reference closely; the command itself leads by
    // one period of interpolation: the circle's 31 mm/s times 1 ms, about 31 um.
    assert!(
        coarse_ref < 20e-6 && fine_ref < 20e-6,
        "{coarse_ref} {fine_ref}"
    );
    assert!(coarse_cmd < 60e-6 && coarse_cmd > 15e-6, "{coarse_cmd}");
    assert!(
        (coarse_cmd - fine_cmd).abs() < 0.1 * coarse_cmd,
        "{coarse_cmd} vs {fine_cmd}"
    );
    // A drive period that is not a whole number of plant steps is refused by the plant.
    let wc = WorldConfig {
        dt_s: 30e-6,
        ..WorldConfig::default()
    };
    let mut world = planar_world(&wc, 0.02).unwrap();
    let x0 = world.frame().x_end;
    let inner = CartesianController::new(
        world.robot().clone(),
        Compliance::Rigid(ReferenceFilter::new(200.0, 1e-3, x0).unwrap()),
        InnerLoop::PositionServo,
        x0,
        Vector2::zeros(),
    )
    .unwrap();
    let sm = SlidingMode::new(
        SlidingModeGains::paper().with_lambda(2000.0),
        m_bar(),
        world.frame().q,
    )
    .unwrap();
    let mut drive = msp::control::SlidingDrive::new(
        world.robot().clone(),
        sm,
        CircleAtRobotPeriod { x0, inner },
        100e-6,
    )
    .unwrap();
    let e = msp::plant::simulate(
        &mut world,
        &mut drive,
        0.1,
        &msp::plant::SimulateOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("controller.period_s"), "{e}");
}
