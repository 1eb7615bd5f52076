//! Benchmarks `rtde/decode_58` and `rtde/encode_58`: one data package of the 58 output
//! fields ur_rtde's `RTDEReceiveInterface` subscribes to on an e-Series, decoded into a
//! reused buffer (the client's side, every cycle) and encoded from the values (a simulated
//! controller's side).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use msp_rtde::{FieldType, Recipe, Value, fields};

/// ur_rtde 1.6's default outputs for a 5.x controller, as it sent them to the simulator.
const UR_RTDE: &str = "timestamp,target_q,target_qd,target_qdd,target_current,target_moment,actual_q,actual_qd,actual_current,joint_control_output,actual_TCP_pose,actual_TCP_speed,actual_TCP_force,target_TCP_pose,target_TCP_speed,actual_digital_input_bits,joint_temperatures,actual_execution_time,robot_mode,joint_mode,safety_mode,actual_tool_accelerometer,speed_scaling,target_speed_fraction,actual_momentum,actual_main_voltage,actual_robot_voltage,actual_robot_current,actual_joint_voltage,actual_digital_output_bits,runtime_state,standard_analog_input0,standard_analog_input1,standard_analog_output0,standard_analog_output1,robot_status_bits,safety_status_bits,ft_raw_wrench,payload,payload_cog,payload_inertia,output_int_register_2,output_int_register_12,output_int_register_13,output_int_register_14,output_int_register_15,output_int_register_16,output_int_register_17,output_int_register_18,output_int_register_19,output_double_register_12,output_double_register_13,output_double_register_14,output_double_register_15,output_double_register_16,output_double_register_17,output_double_register_18,output_double_register_19";

fn value(t: FieldType, k: usize) -> Value {
    let x = k as f64 * 0.1;
    match t {
        FieldType::Bool => Value::Bool(k.is_multiple_of(2)),
        FieldType::Uint8 => Value::Uint8(k as u8),
        FieldType::Uint32 => Value::Uint32(k as u32),
        FieldType::Uint64 => Value::Uint64(k as u64),
        FieldType::Int32 => Value::Int32(k as i32),
        FieldType::Double => Value::Double(x),
        FieldType::Vector3d => Value::Vector3d([x; 3]),
        FieldType::Vector6d => Value::Vector6d([x; 6]),
        FieldType::Vector6Int32 => Value::Vector6Int32([k as i32; 6]),
        FieldType::Vector6Uint32 => Value::Vector6Uint32([k as u32; 6]),
    }
}

fn bench_rtde(c: &mut Criterion) {
    let names: Vec<String> = UR_RTDE.split(',').map(str::to_owned).collect();
    let types: Vec<FieldType> = names
        .iter()
        .map(|n| fields::output_type(n).unwrap())
        .collect();
    assert_eq!(names.len(), 58);
    let values: Vec<Value> = types
        .iter()
        .enumerate()
        .map(|(k, t)| value(*t, k))
        .collect();
    let recipe = Recipe::new(1, names, types);
    let mut payload = Vec::new();
    recipe.encode(&values, &mut payload).unwrap();
    let mut out = Vec::with_capacity(values.len());
    c.bench_function("rtde/decode_58", |b| {
        b.iter(|| recipe.decode_into(black_box(&payload), &mut out).unwrap())
    });
    let mut package = Vec::with_capacity(payload.len() + 4);
    c.bench_function("rtde/encode_58", |b| {
        b.iter(|| {
            recipe
                .data_package(black_box(&values), &mut package)
                .unwrap()
        })
    });
}

criterion_group!(benches, bench_rtde);
criterion_main!(benches);
