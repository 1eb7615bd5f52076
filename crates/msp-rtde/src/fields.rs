//! The field names of UR's RTDE guide and their types: what a controller streams
//! ([`output_type`]) and what a client may write ([`input_type`]).
//!
//! The controller is the authority: a newer software version serves fields this table does
//! not list, so a client sends any name and reads the types from the setup reply. The table
//! serves a simulated controller (which answers `NOT_FOUND` for a name it does not know)
//! and checks a recipe before it is sent.

use crate::types::FieldType;
use FieldType::*;

/// Output fields with fixed names, as UR's guide lists them.
pub const OUTPUTS: &[(&str, FieldType)] = &[
    ("timestamp", Double),
    ("target_q", Vector6d),
    ("target_qd", Vector6d),
    ("target_qdd", Vector6d),
    ("target_current", Vector6d),
    ("target_moment", Vector6d),
    ("actual_q", Vector6d),
    ("actual_qd", Vector6d),
    ("actual_current", Vector6d),
    ("joint_control_output", Vector6d),
    ("actual_TCP_pose", Vector6d),
    ("actual_TCP_speed", Vector6d),
    ("actual_TCP_force", Vector6d),
    ("target_TCP_pose", Vector6d),
    ("target_TCP_speed", Vector6d),
    ("actual_digital_input_bits", Uint64),
    ("joint_temperatures", Vector6d),
    ("actual_execution_time", Double),
    ("robot_mode", Int32),
    ("joint_mode", Vector6Int32),
    ("safety_mode", Int32),
    ("safety_status", Int32),
    ("actual_tool_accelerometer", Vector3d),
    ("speed_scaling", Double),
    ("target_speed_fraction", Double),
    ("actual_momentum", Double),
    ("actual_main_voltage", Double),
    ("actual_robot_voltage", Double),
    ("actual_robot_current", Double),
    ("actual_joint_voltage", Vector6d),
    ("actual_digital_output_bits", Uint64),
    ("runtime_state", Uint32),
    ("elbow_position", Vector3d),
    ("elbow_velocity", Vector3d),
    ("robot_status_bits", Uint32),
    ("safety_status_bits", Uint32),
    ("analog_io_types", Uint32),
    ("standard_analog_input0", Double),
    ("standard_analog_input1", Double),
    ("standard_analog_output0", Double),
    ("standard_analog_output1", Double),
    ("io_current", Double),
    ("euromap67_input_bits", Uint32),
    ("euromap67_output_bits", Uint32),
    ("euromap67_24V_voltage", Double),
    ("euromap67_24V_current", Double),
    ("tool_mode", Uint32),
    ("tool_analog_input_types", Uint32),
    ("tool_analog_input0", Double),
    ("tool_analog_input1", Double),
    ("tool_output_voltage", Int32),
    ("tool_output_current", Double),
    ("tool_temperature", Double),
    ("tcp_force_scalar", Double),
    ("output_bit_registers0_to_31", Uint32),
    ("output_bit_registers32_to_63", Uint32),
    ("input_bit_registers0_to_31", Uint32),
    ("input_bit_registers32_to_63", Uint32),
    ("payload", Double),
    ("payload_cog", Vector3d),
    ("payload_inertia", Vector6d),
    ("script_control_line", Uint32),
    ("ft_raw_wrench", Vector6d),
];

/// Input fields with fixed names.
pub const INPUTS: &[(&str, FieldType)] = &[
    ("speed_slider_mask", Uint32),
    ("speed_slider_fraction", Double),
    ("standard_digital_output_mask", Uint8),
    ("standard_digital_output", Uint8),
    ("configurable_digital_output_mask", Uint8),
    ("configurable_digital_output", Uint8),
    ("tool_digital_output_mask", Uint8),
    ("tool_digital_output", Uint8),
    ("standard_analog_output_mask", Uint8),
    ("standard_analog_output_type", Uint8),
    ("standard_analog_output_0", Double),
    ("standard_analog_output_1", Double),
    ("input_bit_registers0_to_31", Uint32),
    ("input_bit_registers32_to_63", Uint32),
    ("external_force_torque", Vector6d),
];

/// The general-purpose integer and double registers are numbered 0 to 47.
pub const REGISTERS: core::ops::RangeInclusive<u32> = 0..=47;
/// The single bit registers are numbered 64 to 127 (0 to 63 are the two `UINT32` words).
pub const BIT_REGISTERS: core::ops::RangeInclusive<u32> = 64..=127;

/// `name` as `prefix` followed by a register number without leading zeros, in `range`.
fn register(name: &str, prefix: &str, range: &core::ops::RangeInclusive<u32>) -> bool {
    let Some(digits) = name.strip_prefix(prefix) else {
        return false;
    };
    let canonical = !digits.is_empty()
        && digits.bytes().all(|b| b.is_ascii_digit())
        && (digits == "0" || !digits.starts_with('0'));
    canonical && digits.parse::<u32>().is_ok_and(|n| range.contains(&n))
}

/// The registers' type for `name` in either direction (`dir` is `"input"` or `"output"`).
fn register_type(name: &str, dir: &str) -> Option<FieldType> {
    let is = |kind: &str, range| register(name, &format!("{dir}_{kind}_register_"), range);
    if is("int", &REGISTERS) {
        Some(Int32)
    } else if is("double", &REGISTERS) {
        Some(Double)
    } else if is("bit", &BIT_REGISTERS) {
        Some(Bool)
    } else {
        None
    }
}

/// The type of output field `name`, `None` for a name the guide does not list. The input
/// registers can be read back as outputs too.
pub fn output_type(name: &str) -> Option<FieldType> {
    OUTPUTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .or_else(|| register_type(name, "output"))
        .or_else(|| register_type(name, "input"))
}

/// The type of input field `name`, `None` for a name the guide does not list.
pub fn input_type(name: &str) -> Option<FieldType> {
    INPUTS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, t)| *t)
        .or_else(|| register_type(name, "input"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fields_the_strategy_reads_have_the_guide_s_types() {
        assert_eq!(output_type("timestamp"), Some(Double));
        assert_eq!(output_type("actual_q"), Some(Vector6d));
        assert_eq!(output_type("actual_TCP_force"), Some(Vector6d));
        assert_eq!(output_type("robot_mode"), Some(Int32));
        assert_eq!(output_type("safety_mode"), Some(Int32));
        assert_eq!(output_type("runtime_state"), Some(Uint32));
        assert_eq!(output_type("joint_mode"), Some(Vector6Int32));
        assert_eq!(output_type("actual_digital_input_bits"), Some(Uint64));
    }

    #[test]
    fn registers_are_numbered_within_their_ranges_without_leading_zeros() {
        assert_eq!(input_type("input_double_register_0"), Some(Double));
        assert_eq!(input_type("input_int_register_47"), Some(Int32));
        assert_eq!(input_type("input_int_register_48"), None);
        assert_eq!(input_type("input_int_register_07"), None);
        assert_eq!(input_type("input_int_register_"), None);
        assert_eq!(input_type("input_int_register_+1"), None);
        assert_eq!(input_type("input_bit_register_64"), Some(Bool));
        assert_eq!(input_type("input_bit_register_63"), None);
        assert_eq!(output_type("output_double_register_23"), Some(Double));
        // Inputs read back as outputs; outputs cannot be written.
        assert_eq!(output_type("input_int_register_3"), Some(Int32));
        assert_eq!(input_type("output_int_register_3"), None);
        assert_eq!(input_type("actual_q"), None);
        assert_eq!(output_type("speed_slider_fraction"), None);
    }

    #[test]
    fn no_name_is_listed_twice() {
        for table in [OUTPUTS, INPUTS] {
            let mut names: Vec<&str> = table.iter().map(|(n, _)| *n).collect();
            names.sort_unstable();
            let before = names.len();
            names.dedup();
            assert_eq!(names.len(), before);
        }
    }
}
