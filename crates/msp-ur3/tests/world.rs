//! The UR3 in msp-plant's world: energy of the free arm, servoj's step responses at both
//! command periods against the model's closed form, and the servo holding the plane and the
//! tool's orientation in contact.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_plant::{World, WorldConfig};
use msp_types::{Command, Dynamics, Robot};
use msp_ur3::{ELBOW_UP_SEED_RAD, Joints, PlanarUr3, ServojConfig, Ur3Plant, ur3_world_at};
use nalgebra::Vector2;

/// Ideal sensors, no camera, a 50 us plant step.
fn quiet() -> WorldConfig {
    let mut c = WorldConfig::default();
    c.sensors.force_torque.noise_std_n = 0.0;
    c.sensors.camera.enabled = false;
    c.dt_s = 5e-5;
    c
}

fn world(c: &WorldConfig, servo: ServojConfig, tip_offset: Vector2<f64>) -> World<Ur3Plant, 6> {
    ur3_world_at(c, PlanarUr3::paper(), servo, tip_offset).unwrap()
}

#[test]
fn the_free_arm_conserves_energy_under_gravity() {
    let mut c = quiet();
    c.dt_s = 2e-5;
    c.object.rim_center_m = [5.0, 5.0]; // no contact
    let arm = PlanarUr3::paper();
    let q = arm
        .posture(&Vector2::new(0.25, 0.0), &Joints::from(ELBOW_UP_SEED_RAD))
        .unwrap();
    let plant = Ur3Plant::new(arm, ServojConfig::cb3(), &q).unwrap();
    let mut w = World::new(plant, &c, q).unwrap();
    w.set_state(q, Joints::new(0.5, -0.4, 0.8, 1.0, -0.6, 0.3))
        .unwrap();
    let e0 = w.truth().energy.total();
    let kinetic0 = w.truth().energy.kinetic;
    let zero = Command::Torque(Joints::zeros());
    let mut worst: f64 = 0.0;
    let mut swing: f64 = 0.0;
    for _ in 0..50_000 {
        w.step(&zero).unwrap(); // 1 s, falling and swinging
        worst = worst.max((w.truth().energy.total() - e0).abs());
        swing = swing.max((w.truth().energy.kinetic - kinetic0).abs());
    }
    assert_eq!(w.truth().contact, None);
    // Kinetic and potential energy trade several joules; their sum holds to 1e-3 of that.
    assert!(swing > 1.0, "the arm falls: {swing} J exchanged");
    assert!(
        worst < 1e-3 * swing,
        "energy error {worst} J of {swing} J exchanged"
    );
}

/// The lateral step response of the tool end: a 5 mm step commanded at `t_cmd`, the position
/// recorded every plant step until `t_end`.
fn step_response(
    servo: ServojConfig,
    t_cmd: f64,
    t_end: f64,
) -> (World<Ur3Plant, 6>, Vec<(f64, f64)>) {
    let c = quiet();
    let mut w = world(&c, servo, Vector2::new(-0.05, 0.0));
    let x0 = w.truth().x_end;
    let mut trace = Vec::new();
    while w.time() < t_end {
        let target = if w.time() + 0.5 * w.dt() >= t_cmd {
            x0 + Vector2::new(0.0, 0.005)
        } else {
            x0
        };
        w.step(&Command::Position(target)).unwrap();
        trace.push((w.time(), w.truth().x_end[1] - x0[1]));
    }
    (w, trace)
}

/// The model's reference response to a unit step at `t0`: `1 - e^(-zeta w t) (cos w_d t +
/// zeta w / w_d sin w_d t)` with `w = sqrt(k)`, `zeta = T_la sqrt(k) / 2` (underdamped here).
fn closed_form(servo: &ServojConfig, t0: f64, t: f64) -> f64 {
    if t <= t0 {
        return 0.0;
    }
    let w = servo.gain.sqrt();
    let zeta = servo.lookahead_s * w / 2.0;
    assert!(zeta < 1.0);
    let wd = w * (1.0 - zeta * zeta).sqrt();
    let s = t - t0;
    1.0 - (-zeta * w * s).exp() * ((wd * s).cos() + zeta * w / wd * (wd * s).sin())
}

#[test]
fn servoj_step_responses_follow_the_model_at_both_command_periods() {
    // Commanded at 0.101 s: the CB3 reads it at its next 8 ms sample (0.104 s), the e-Series
    // at its next 2 ms sample (0.102 s).
    for (servo, sampled) in [
        (ServojConfig::cb3().with_tuning(2000.0, 0.03), 0.104),
        (ServojConfig::e_series().with_tuning(2000.0, 0.03), 0.102),
        (ServojConfig::cb3(), 0.104),
        (ServojConfig::e_series(), 0.102),
    ] {
        let (w, trace) = step_response(servo, 0.101, 1.5);
        let mut worst: f64 = 0.0;
        for &(t, y) in &trace {
            worst = worst.max((y / 0.005 - closed_form(&servo, sampled, t)).abs());
            // Nothing moves before the controller reads the command.
            if t < sampled - 1e-9 {
                assert!(y.abs() < 1e-12, "{servo:?}: moved {y} m at {t} s");
            }
        }
        // The arm follows the joint reference exactly (computed torque); a 5 mm step through
        // the joints bends the path a little: within 2 % of the closed form.
        assert!(
            worst < 0.02,
            "{servo:?}: worst deviation {worst} of the step"
        );
        let end = trace.last().unwrap().1;
        assert!((end - 0.005).abs() < 2e-5, "{servo:?}: settles at {end}");
        let (off, rot) = w.robot().arm().held_errors(&w.truth().q);
        assert!(off.abs() < 1e-6 && rot < 1e-5, "held: {off} m, {rot} rad");
        assert_eq!(w.robot().servo().ik_failures(), 0);
    }
    // The faster tuning overshoots (damping ratio 0.67: 5.8 %), the default barely (0.87: 0.4 %).
    let (_, fast) = step_response(ServojConfig::e_series().with_tuning(2000.0, 0.03), 0.0, 0.5);
    let peak = fast.iter().map(|p| p.1).fold(0.0, f64::max) / 0.005 - 1.0;
    assert!((peak - 0.058).abs() < 0.01, "overshoot {peak}");
}

#[test]
fn the_servo_seats_the_tool_and_holds_the_plane_in_contact() {
    let c = quiet();
    let mut w = world(&c, ServojConfig::e_series(), Vector2::new(-0.03, 0.0));
    let b = *w.truth().features.b();
    // A target 0.3 mm past B: the arm's servo stiffness in series with the contact presses.
    let command = Command::Position(b + Vector2::new(0.0003, 0.0));
    let mut peak: f64 = 0.0;
    for _ in 0..40_000 {
        w.step(&command).unwrap(); // 2 s
        peak = peak.max(w.truth().axial_force_n);
    }
    let t = w.truth();
    assert!(
        t.target_distance_m - t.penetration_m < 5e-4,
        "seated: {}",
        t.target_distance_m
    );
    assert!(t.axial_force_n > 1.0, "pressing: {} N", t.axial_force_n);
    // The servo is stiff in joint space: at rest, `M(q) K_p (q_r - q) = -J^T F_e` (computed
    // torque), so the joints yield by `(K_p M)^-1 J^T F_e`, and that deflection, mapped
    // through the full 6-D Jacobian, also moves the tool off the plane and turns it a little.
    let arm = *w.robot().arm();
    let kp = (2.0 * std::f64::consts::PI * ServojConfig::e_series().joint_bandwidth_hz).powi(2);
    let m = arm.mass_matrix(&t.q);
    let dq_model =
        (m * kp).try_inverse().unwrap() * arm.jacobian(&t.q).transpose() * t.contact_force;
    let dq = t.q - w.robot().servo().reference();
    assert!(
        (dq - dq_model).amax() < 0.05 * dq_model.amax(),
        "joint deflection {dq} vs the static model {dq_model}"
    );
    let j6 = arm.dynamics().kinematics().jacobian(&t.q, arm.tool());
    let dx = j6 * dq_model;
    let normal = arm.plane().normal();
    let off_model = normal.dot(&dx.fixed_rows::<3>(0).into_owned());
    let rot_model = dx.fixed_rows::<3>(3).norm();
    let (off, rot) = arm.held_errors(&t.q);
    println!(
        "{:.2} N: servo deflection {:.3} mm in the plane, {:.3} mm off it (model {:.3}), \
         {:.2} mrad (model {:.2}); peak {peak:.1} N",
        t.contact_force.norm(),
        (arm.end_position(&t.q) - arm.end_position(w.robot().servo().reference())).norm() * 1e3,
        off * 1e3,
        off_model * 1e3,
        rot * 1e3,
        rot_model * 1e3
    );
    // Against the model's deflection off the plane (the reference itself lies on it).
    assert!(
        (off - off_model).abs() < 0.05 * off_model.abs() + 1e-7,
        "{off} vs {off_model}"
    );
    assert!(
        (rot - rot_model).abs() < 0.05 * rot_model + 1e-6,
        "{rot} vs {rot_model}"
    );
    // Bounded: under 50 um and 0.2 mrad per newton at this posture.
    let f = t.contact_force.norm();
    assert!(
        off.abs() < 5e-5 * f && rot < 2e-4 * f,
        "{off} m, {rot} rad at {f} N"
    );
}

#[test]
fn a_controller_must_command_the_servo_at_its_period() {
    let w = world(&quiet(), ServojConfig::cb3(), Vector2::new(-0.05, 0.0));
    let servo = w.robot().servo();
    assert!(servo.check_command_period(0.008).is_ok());
    assert!(servo.check_command_period(0.016).is_ok());
    for bad in [0.004, 0.012, 0.0, -0.008, f64::NAN] {
        let e = servo.check_command_period(bad).unwrap_err().to_string();
        assert!(e.contains("controller.period_s"), "{bad}: {e}");
    }
}

#[test]
fn bad_servo_configs_and_starts_are_named() {
    let e = ServojConfig::cb3()
        .with_tuning(50.0, 0.1)
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("servoj.gain = 50"), "{e}");
    let e = ServojConfig::cb3()
        .with_tuning(300.0, 0.5)
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("servoj.lookahead_s"), "{e}");
    let q = Joints::repeat(f64::NAN);
    assert!(Ur3Plant::new(PlanarUr3::paper(), ServojConfig::cb3(), &q).is_err());
    // A start out of the arm's reach.
    let far = ur3_world_at(
        &quiet(),
        PlanarUr3::paper(),
        ServojConfig::cb3(),
        Vector2::new(-1.5, 0.0),
    );
    assert!(far.is_err());
    // A NaN command position is refused by the world, naming it.
    let mut w = world(&quiet(), ServojConfig::cb3(), Vector2::new(-0.05, 0.0));
    let e = w
        .step(&Command::Position(Vector2::new(f64::NAN, 0.0)))
        .unwrap_err()
        .to_string();
    assert!(e.contains("command.position"), "{e}");
}

#[test]
fn the_servo_and_plane_configs_are_refused_as_they_are_read_when_invalid() {
    let mut servo = serde_json::to_value(msp_ur3::ServojConfig::cb3()).unwrap();
    assert!(serde_json::from_value::<msp_ur3::ServojConfig>(servo.clone()).is_ok());
    servo["gain"] = serde_json::json!(5000.0);
    let e = serde_json::from_value::<msp_ur3::ServojConfig>(servo).unwrap_err();
    assert!(e.to_string().contains("gain"), "{e}");
    let mut plane = serde_json::to_value(msp_ur3::SectionPlane::paper()).unwrap();
    assert!(serde_json::from_value::<msp_ur3::SectionPlane>(plane.clone()).is_ok());
    // An axis that is not a unit vector.
    plane["depth_axis"] = serde_json::json!([2.0, 0.0, 0.0]);
    let e = serde_json::from_value::<msp_ur3::SectionPlane>(plane).unwrap_err();
    assert!(e.to_string().contains("plane.depth_axis"), "{e}");
}

#[test]
fn a_stop_brakes_every_joint_at_its_deceleration_and_a_resume_follows_commands_again() {
    let c = quiet();
    let mut w = world(&c, ServojConfig::e_series(), Vector2::new(-0.05, 0.0));
    let start = w.truth().x_end;
    // Moving sideways at speed: 30 mm in 0.2 s.
    let far = Command::Position(start + Vector2::new(0.0, 0.03));
    for _ in 0..2_000 {
        w.step(&far).unwrap(); // 0.1 s
    }
    let speed = w.robot().servo().reference_velocity().abs().max();
    assert!(speed > 0.05, "moving: {speed} rad/s");
    let a = 3.0;
    let v0 = *w.robot().servo().reference_velocity();
    let r0 = *w.robot().servo().reference();
    w.robot_mut().servo_mut().stop(a).unwrap();
    assert!(w.robot().servo().is_stopped());
    // Each joint's reference stops in |v| / a, having gone v |v| / 2a, and the commands are
    // not read.
    let steps = (speed / a / c.dt_s).ceil() as usize + 2;
    for _ in 0..steps {
        w.step(&far).unwrap();
    }
    assert_eq!(w.robot().servo().reference_velocity().abs().max(), 0.0);
    let moved = w.robot().servo().reference() - r0;
    for i in 0..6 {
        let expected = v0[i] * v0[i].abs() / (2.0 * a);
        assert!(
            (moved[i] - expected).abs() < v0[i].abs() * c.dt_s + 1e-9,
            "joint {i}: {} rad, expected {expected}",
            moved[i]
        );
    }
    for _ in 0..4_000 {
        w.step(&far).unwrap(); // 0.2 s for the drives to settle
    }
    let stopped_at = w.truth().x_end;
    assert!(w.truth().qd.abs().max() < 1e-3, "{}", w.truth().qd);
    for _ in 0..2_000 {
        w.step(&far).unwrap();
    }
    assert!((w.truth().x_end - stopped_at).norm() < 1e-5);
    // Resumed, it follows the command again.
    w.robot_mut().servo_mut().resume();
    assert!(!w.robot().servo().is_stopped());
    for _ in 0..40_000 {
        w.step(&far).unwrap(); // 2 s
    }
    assert!((w.truth().x_end - (start + Vector2::new(0.0, 0.03))).norm() < 1e-4);
    // A deceleration that is no deceleration is refused.
    for bad in [0.0, -1.0, f64::NAN] {
        assert!(w.robot_mut().servo_mut().stop(bad).is_err());
    }
}
