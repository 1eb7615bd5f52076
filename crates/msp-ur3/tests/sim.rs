//! The simulated UR3 controller without sockets: the control script's register protocol
//! (handshake, servo, watchdog, stop), the modes and the dashboard's replies, the protective
//! stop, and every output field of UR's guide served with its type.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_plant::WorldConfig;
use msp_rtde::servo::command;
use msp_rtde::{ControllerState, FieldType, RobotMode, SafetyMode, ServoScript, Value, fields};
use msp_ur3::sim::{Generation, ScriptRefused, SimConfig, SimError, SimUr3, dashboard};
use msp_ur3::{Joints, PlanarUr3, ServojConfig, ur3_world_at};
use nalgebra::Vector2;

fn quiet() -> WorldConfig {
    let mut c = WorldConfig::default();
    c.sensors.force_torque.noise_std_n = 0.0;
    c.sensors.camera.enabled = false;
    c.dt_s = 5e-5;
    c
}

/// An e-Series controller, the tool 50 mm in front of the mouth.
fn sim(config: SimConfig) -> SimUr3 {
    let world = ur3_world_at(
        &quiet(),
        PlanarUr3::paper(),
        ServojConfig::e_series(),
        Vector2::new(-0.05, 0.0),
    )
    .unwrap();
    SimUr3::new(world, config).unwrap()
}

fn running() -> SimUr3 {
    sim(SimConfig::new(Generation::ESeries).running())
}

fn int(s: &SimUr3, name: &str) -> i32 {
    match s.output(name, FieldType::Int32) {
        Some(Value::Int32(v)) => v,
        v => panic!("{name}: {v:?}"),
    }
}

/// One client cycle: the watchdog counted, a command and a joint target written.
fn cycle(s: &mut SimUr3, watchdog: i32, cmd: i32, q: &Joints) {
    s.input("input_int_register_0", Value::Int32(watchdog));
    s.input("input_int_register_1", Value::Int32(cmd));
    for (i, x) in q.iter().enumerate() {
        s.input(&format!("input_double_register_{i}"), Value::Double(*x));
    }
    s.advance().unwrap();
}

#[test]
fn the_script_hands_shake_and_servoes_the_arm_to_joint_targets() {
    let mut s = running();
    assert_eq!(int(&s, "output_int_register_0"), 0);
    let script = ServoScript::e_series();
    assert_eq!(s.run_script(&script.text().unwrap()), Ok(script));
    assert!(s.script_running());
    assert_eq!(int(&s, "output_int_register_0"), 1);
    let start = s.world().truth().x_end;
    let arm = *s.world().robot().arm();
    let goal = start + Vector2::new(0.0, 0.005);
    let q_goal = arm.posture(&goal, &s.world().truth().q).unwrap();
    for k in 1..=500 {
        cycle(&mut s, k, command::SERVO, &q_goal); // 1 s
        assert_eq!(
            int(&s, "output_int_register_1"),
            k,
            "the script echoes the watchdog"
        );
    }
    assert!((s.world().truth().x_end - goal).norm() < 5e-5);
    assert!((s.world().time() - 1.0).abs() < 1e-9);
    assert_eq!(s.runtime_state(), msp_rtde::RuntimeState::Playing);
    // Hold keeps the target; stop ends the script with state 3.
    for k in 501..=510 {
        cycle(&mut s, k, command::HOLD, &Joints::zeros());
    }
    assert!((s.world().truth().x_end - goal).norm() < 5e-5);
    cycle(&mut s, 511, command::STOP, &q_goal);
    assert_eq!(int(&s, "output_int_register_0"), 3);
    assert!(!s.script_running());
    assert_eq!(s.runtime_state(), msp_rtde::RuntimeState::Stopped);
}

#[test]
fn a_watchdog_that_stops_counting_stops_the_arm_within_the_watchdog_time() {
    let mut s = running();
    let script = ServoScript::e_series();
    s.run_script(&script.text().unwrap()).unwrap();
    let arm = *s.world().robot().arm();
    let far = arm
        .posture(
            &(s.world().truth().x_end + Vector2::new(0.0, 0.03)),
            &s.world().truth().q,
        )
        .unwrap();
    for k in 1..=100 {
        cycle(&mut s, k, command::SERVO, &far); // moving at speed
    }
    assert!(s.world().truth().xd_end.norm() > 0.02);
    // The client hangs: the same watchdog value from now on.
    let hung_at = s.world().time();
    let mut stopped_at = None;
    for _ in 0..100 {
        cycle(&mut s, 100, command::SERVO, &far);
        if stopped_at.is_none() && int(&s, "output_int_register_0") == 2 {
            stopped_at = Some(s.world().time());
        }
    }
    let stopped_at = stopped_at.expect("the watchdog fired");
    let waited = stopped_at - hung_at;
    assert!(
        waited >= script.watchdog_s - 1e-9
            && waited <= script.watchdog_s + 2.0 * script.period_s + 1e-9,
        "stopped {waited} s after the client hung"
    );
    assert!(!s.script_running());
    // 0.2 s later the arm is at rest, and it stays there: the script has ended, so a client
    // that comes back counting is not followed.
    assert!(
        s.world().truth().qd.abs().max() < 1e-3,
        "{}",
        s.world().truth().qd
    );
    let rest = s.world().truth().x_end;
    for k in 101..=200 {
        cycle(&mut s, k, command::SERVO, &far);
    }
    assert!((s.world().truth().x_end - rest).norm() < 1e-6);
    assert_eq!(int(&s, "output_int_register_0"), 2);
}

#[test]
fn a_script_runs_only_when_it_is_the_control_script_and_the_arm_may_move() {
    let mut s = sim(SimConfig::new(Generation::ESeries));
    let text = ServoScript::e_series().text().unwrap();
    assert!(matches!(
        s.run_script(&text),
        Err(ScriptRefused::NotReady(
            msp_rtde::MotionBlocked::NotRunning(RobotMode::PowerOff)
        ))
    ));
    assert_eq!(
        s.run_script("def other():\n  sync()\nend\n"),
        Err(ScriptRefused::Unknown)
    );
    // The dashboard brings the arm up: power on, then brake release.
    assert_eq!(
        dashboard::reply(&mut s, "robotmode"),
        "Robotmode: POWER_OFF"
    );
    assert!(dashboard::reply(&mut s, "brake release").starts_with("Failed"));
    assert_eq!(dashboard::reply(&mut s, "power on\n"), "Powering on");
    assert_eq!(s.modes().robot, RobotMode::Idle);
    assert_eq!(dashboard::reply(&mut s, "brake release"), "Brake releasing");
    assert_eq!(int(&s, "robot_mode"), RobotMode::Running.code());
    assert!(s.run_script(&text).is_ok());
    assert_eq!(
        dashboard::reply(&mut s, "programState"),
        "PLAYING msp_servo"
    );
    // A stop of the safety system ends the script and refuses a new one.
    s.set_safety_mode(SafetyMode::RobotEmergencyStop);
    assert!(!s.script_running());
    assert_eq!(int(&s, "safety_mode"), 7);
    assert_eq!(
        dashboard::reply(&mut s, "safetystatus"),
        "Safetystatus: ROBOT_EMERGENCY_STOP"
    );
    assert!(matches!(
        s.run_script(&text),
        Err(ScriptRefused::NotReady(msp_rtde::MotionBlocked::Safety(_)))
    ));
    s.set_safety_mode(SafetyMode::Normal);
    // The speed slider below 100 % refuses it too.
    s.input("speed_slider_fraction", Value::Double(0.5));
    assert!(matches!(
        s.run_script(&text),
        Err(ScriptRefused::NotReady(
            msp_rtde::MotionBlocked::SpeedScaled(_)
        ))
    ));
    assert_eq!(
        dashboard::reply(&mut s, "fly"),
        "could not understand: 'fly'"
    );
    assert_eq!(dashboard::reply(&mut s, "power off"), "Powering off");
    assert_eq!(s.modes().robot, RobotMode::PowerOff);
}

#[test]
fn a_contact_force_above_the_limit_is_a_protective_stop_until_unlocked() {
    let mut s = sim(SimConfig {
        protective_force_n: 20.0,
        ..SimConfig::new(Generation::ESeries).running()
    });
    s.run_script(&ServoScript::e_series().text().unwrap())
        .unwrap();
    let arm = *s.world().robot().arm();
    // 30 mm past the hole's floor along the axis: the tool hits the workpiece.
    let x = s.world().truth().x_end;
    let into = arm
        .posture(&(x + Vector2::new(0.25, 0.0)), &s.world().truth().q)
        .unwrap();
    let mut k = 0;
    while s.modes().safety == SafetyMode::Normal && k < 5_000 {
        k += 1;
        cycle(&mut s, k, command::SERVO, &into);
    }
    assert_eq!(
        s.modes().safety,
        SafetyMode::ProtectiveStop,
        "after {k} periods"
    );
    assert_eq!(s.protective_stops(), 1);
    assert!(!s.script_running());
    assert!(s.world().truth().contact_force.norm() > 20.0);
    assert_eq!(
        dashboard::reply(&mut s, "unlock protective stop"),
        "Protective stop releasing"
    );
    assert_eq!(s.modes().safety, SafetyMode::Normal);
    assert!(dashboard::reply(&mut s, "unlock protective stop").starts_with("Cannot"));
}

#[test]
fn every_output_field_of_the_guide_is_served_with_its_type() {
    let s = running();
    for (name, t) in fields::OUTPUTS {
        let v = s.output(name, *t).unwrap_or_else(|| panic!("{name}"));
        assert_eq!(v.field_type(), *t, "{name}");
    }
    for n in fields::REGISTERS {
        for dir in ["input", "output"] {
            assert_eq!(
                s.output(&format!("{dir}_int_register_{n}"), FieldType::Int32),
                Some(Value::Int32(0))
            );
            assert_eq!(
                s.output(&format!("{dir}_double_register_{n}"), FieldType::Double),
                Some(Value::Double(0.0))
            );
        }
    }
    assert_eq!(
        s.output("input_bit_register_64", FieldType::Bool),
        Some(Value::Bool(false))
    );
    // A wrong type or an unknown name is not served.
    assert_eq!(s.output("actual_q", FieldType::Double), None);
    assert_eq!(s.output("actual_joy", FieldType::Double), None);
    // The pose is the tool's, the force the F/T reading in the base frame.
    let Some(Value::Vector6d(pose)) = s.output("actual_TCP_pose", FieldType::Vector6d) else {
        panic!()
    };
    let arm = s.world().robot().arm();
    let p = arm.plane().to_base(&s.world().frame().x_end);
    assert!((pose[0] - p.x).abs() < 1e-12 && (pose[2] - p.z).abs() < 1e-12);
    // Pointing down: a half turn about a horizontal axis.
    let angle = (pose[3] * pose[3] + pose[4] * pose[4] + pose[5] * pose[5]).sqrt();
    assert!((angle - core::f64::consts::PI).abs() < 1e-9, "{pose:?}");
    // Bit registers 0 to 31 through their word.
    let mut s = s;
    s.input("input_bit_registers0_to_31", Value::Uint32(0b101));
    assert_eq!(
        s.output("input_bit_registers0_to_31", FieldType::Uint32),
        Some(Value::Uint32(0b101))
    );
}

#[test]
fn settings_out_of_range_and_a_servo_of_another_period_are_refused_by_name() {
    let world = || {
        ur3_world_at(
            &quiet(),
            PlanarUr3::paper(),
            ServojConfig::cb3(),
            Vector2::new(-0.05, 0.0),
        )
        .unwrap()
    };
    // A CB3's servo behind an e-Series controller.
    let e = SimUr3::new(world(), SimConfig::new(Generation::ESeries)).unwrap_err();
    assert!(
        matches!(
            e,
            SimError::Invalid {
                field: "servo.period_s",
                ..
            }
        ),
        "{e}"
    );
    assert!(SimUr3::new(world(), SimConfig::new(Generation::Cb3)).is_ok());
    for (config, field) in [
        (
            SimConfig {
                protective_force_n: f64::NAN,
                ..SimConfig::new(Generation::Cb3)
            },
            "protective_force_n",
        ),
        (
            SimConfig {
                stop_deceleration_rad_s2: 0.0,
                ..SimConfig::new(Generation::Cb3)
            },
            "stop_deceleration_rad_s2",
        ),
        (
            SimConfig {
                speed_scaling: 1.5,
                ..SimConfig::new(Generation::Cb3)
            },
            "speed_scaling",
        ),
    ] {
        let e = SimUr3::new(world(), config).unwrap_err();
        assert!(e.to_string().contains(field), "{e}");
    }
    // A plant step that does not divide the period.
    let mut c = quiet();
    c.dt_s = 3e-4;
    let w = ur3_world_at(
        &c,
        PlanarUr3::paper(),
        ServojConfig::cb3(),
        Vector2::new(-0.05, 0.0),
    )
    .unwrap();
    let e = SimUr3::new(w, SimConfig::new(Generation::Cb3)).unwrap_err();
    assert!(e.to_string().contains("world.dt_s"), "{e}");
}

#[test]
fn the_external_sensor_reads_the_contact_and_the_payload_that_compensation_removes() {
    // The F/T sensor at 1 kHz, as the scenario rows read it.
    let mut c = quiet();
    c.sensors.force_torque.rate_hz = Some(1000.0);
    let world = ur3_world_at(
        &c,
        PlanarUr3::paper(),
        ServojConfig::e_series(),
        Vector2::new(-0.05, 0.0),
    )
    .unwrap();
    let mut s = SimUr3::new(world, SimConfig::new(Generation::ESeries).running()).unwrap();
    s.run_script(&ServoScript::e_series().text().unwrap())
        .unwrap();
    let arm = *s.world().robot().arm();
    let x = s.world().truth().x_end;
    // 25 mm beside the mouth's centre and 60 mm on: onto the workpiece's face.
    let into = arm
        .posture(&(x + Vector2::new(0.06, 0.025)), &s.world().truth().q)
        .unwrap();
    // Pressed onto the workpiece's face: a force of some newtons.
    let mut k = 0;
    while s.world().truth().contact_force.norm() < 3.0 && k < 5_000 {
        k += 1;
        cycle(&mut s, k, command::SERVO, &into);
    }
    let samples = s.ft_samples().to_vec();
    // A 1 kHz sensor takes two samples in an e-Series' 2 ms period.
    assert_eq!(samples.len(), 2, "{samples:?}");
    let config = *s.config();
    for sample in &samples {
        let reading = s.sensor_wrench(sample);
        // The payload's weight and offsets are in the reading, and compensation removes them.
        let (_, task) = config
            .sensor
            .contact_force(&arm, &config.payload, &sample.q, &reading)
            .unwrap();
        assert!(
            (task - sample.f_e).norm() < 1e-9,
            "{task} vs {}",
            sample.f_e
        );
        assert!(sample.f_e.norm() > 1.0);
        assert!(
            (reading.force_n.z - sample.f_e.norm()).abs() > 1.0,
            "the weight is read too"
        );
        // The contact acts at the tool end: its torque about the sensor is the lever's.
        let sensor = config.sensor.sensor_in_base(&arm, &sample.q).unwrap();
        let r = sensor.rotation().to_rotation_matrix();
        let g = nalgebra::Vector3::from(arm.dynamics().gravity_m_s2());
        let contact = config.payload.compensate(&reading, &r, &g);
        let lever =
            r.inverse() * (arm.tool_pose(&sample.q).translation.vector - sensor.translation());
        assert!((contact.torque_n_m - lever.cross(&contact.force_n)).norm() < 1e-9);
    }
}
