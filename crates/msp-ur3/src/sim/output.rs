//! The simulated controller's output fields: every field of UR's RTDE guide
//! ([`msp_rtde::fields::OUTPUTS`]) with its type, from the world where the model has a value
//! and as a constant of the type where it has none.

use msp_rtde::{RobotMode, SafetyMode, Value, fields};
use msp_types::Robot;
use nalgebra::{Isometry3, Vector2, Vector3};

use super::SimUr3;

/// A pose as RTDE sends it: position, m, then the rotation vector (axis times angle), rad.
pub fn pose_vector(pose: &Isometry3<f64>) -> [f64; 6] {
    let t = pose.translation.vector;
    let r = pose.rotation.scaled_axis();
    [t.x, t.y, t.z, r.x, r.y, r.z]
}

/// A task-frame vector as a base-frame vector with three zeros after it (a force without
/// torques, a velocity without rotation).
fn linear(sim: &SimUr3, v: &Vector2<f64>) -> [f64; 6] {
    let b = sim.world().robot().arm().plane().vector_to_base(v);
    [b.x, b.y, b.z, 0.0, 0.0, 0.0]
}

/// The joint mode of every joint: running, idle or powered off (UR's codes 253, 250, 239).
fn joint_mode(robot: RobotMode) -> i32 {
    match robot {
        RobotMode::Running | RobotMode::Backdrive => 253,
        RobotMode::Idle | RobotMode::PowerOn => 250,
        _ => 239,
    }
}

/// `robot_status_bits`: bit 0 powered on, bit 1 a program running.
fn robot_status_bits(sim: &SimUr3) -> u32 {
    let powered = matches!(
        sim.modes().robot,
        RobotMode::PowerOn | RobotMode::Idle | RobotMode::Running | RobotMode::Backdrive
    );
    u32::from(powered) | u32::from(sim.runtime_state() == msp_rtde::RuntimeState::Playing) << 1
}

/// `safety_status_bits`: one bit per stop the safety system holds (UR's bit order), bit
/// 10 for any stop.
fn safety_status_bits(mode: SafetyMode) -> u32 {
    let bit = match mode {
        SafetyMode::Normal => 0,
        SafetyMode::Reduced => 1,
        SafetyMode::ProtectiveStop => 2,
        SafetyMode::Recovery => 3,
        SafetyMode::SafeguardStop | SafetyMode::AutomaticModeSafeguardStop => 4,
        SafetyMode::SystemEmergencyStop => 5,
        SafetyMode::RobotEmergencyStop => 6,
        SafetyMode::Violation => 8,
        SafetyMode::Fault => 9,
        _ => return 1 << 10,
    };
    let stopped = if mode.allows_motion() { 0 } else { 1 << 10 };
    (1 << bit) | stopped
}

/// The value of fixed-name output field `name` (not a register), `None` for a name the
/// guide does not list.
pub fn value(sim: &SimUr3, name: &str) -> Option<Value> {
    let t = fields::OUTPUTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)?;
    let world = sim.world();
    let arm = world.robot().arm();
    let servo = world.robot().servo();
    let frame = sim.frame();
    let modes = sim.modes();
    let v6 = |v: &crate::Joints| Value::Vector6d(v.as_slice().try_into().unwrap_or([0.0; 6]));
    let tool = arm.tool_pose(&frame.q);
    Some(match name {
        "timestamp" => Value::Double(world.time()),
        "actual_q" => v6(&frame.q),
        "actual_qd" => v6(&frame.qd),
        "target_q" => v6(servo.target()),
        "target_qd" => v6(servo.reference_velocity()),
        "actual_TCP_pose" => Value::Vector6d(pose_vector(&tool)),
        "target_TCP_pose" => Value::Vector6d(pose_vector(&arm.tool_pose(servo.target()))),
        "actual_TCP_speed" => Value::Vector6d(linear(sim, &frame.xd_end)),
        "target_TCP_speed" => {
            let v = arm.jacobian(servo.reference()) * servo.reference_velocity();
            Value::Vector6d(linear(sim, &v))
        }
        "actual_TCP_force" => Value::Vector6d(linear(sim, &frame.f_e)),
        "tcp_force_scalar" => Value::Double(frame.f_e.norm()),
        "ft_raw_wrench" => {
            // The sensor's own frame: the tool's.
            let b = arm.plane().vector_to_base(&frame.f_e);
            let f = tool.rotation.inverse() * b;
            Value::Vector6d([f.x, f.y, f.z, 0.0, 0.0, 0.0])
        }
        "actual_tool_accelerometer" => {
            // At rest an accelerometer reads the reaction to gravity, in the tool's frame.
            let a = tool.rotation.inverse() * Vector3::new(0.0, 0.0, 9.81);
            Value::Vector3d([a.x, a.y, a.z])
        }
        "robot_mode" => Value::Int32(modes.robot.code()),
        "joint_mode" => Value::Vector6Int32([joint_mode(modes.robot); 6]),
        "safety_mode" | "safety_status" => Value::Int32(modes.safety.code()),
        "runtime_state" => Value::Uint32(sim.runtime_state().code()),
        "robot_status_bits" => Value::Uint32(robot_status_bits(sim)),
        "safety_status_bits" => Value::Uint32(safety_status_bits(modes.safety)),
        "speed_scaling" | "target_speed_fraction" => Value::Double(modes.speed_scaling),
        "joint_temperatures" => Value::Vector6d([35.0; 6]),
        "actual_main_voltage" | "actual_robot_voltage" => Value::Double(48.0),
        "actual_joint_voltage" => Value::Vector6d([48.0; 6]),
        "tool_temperature" => Value::Double(30.0),
        _ => Value::zero(t),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn a_pose_vector_is_position_and_rotation_vector() {
        let r = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), core::f64::consts::PI * 0.75);
        let p = Isometry3::from_parts(Translation3::new(0.1, -0.3, 0.2), r);
        let v = pose_vector(&p);
        assert_eq!(&v[..3], &[0.1, -0.3, 0.2]);
        assert!((v[3] - core::f64::consts::PI * 0.75).abs() < 1e-15);
        assert_eq!(&v[4..], &[0.0, 0.0]);
    }

    #[test]
    fn the_safety_bits_mark_the_mode_and_any_stop() {
        assert_eq!(safety_status_bits(SafetyMode::Normal), 1);
        assert_eq!(safety_status_bits(SafetyMode::Reduced), 2);
        assert_eq!(safety_status_bits(SafetyMode::ProtectiveStop), 4 | 1 << 10);
        assert_eq!(
            safety_status_bits(SafetyMode::RobotEmergencyStop),
            1 << 6 | 1 << 10
        );
        assert_eq!(joint_mode(RobotMode::Running), 253);
        assert_eq!(joint_mode(RobotMode::PowerOff), 239);
    }
}
