//! Benchmarks `ur3/fk` (the flange pose), `ur3/ik` (every closed-form solution and the one
//! nearest a seed), `ur3/jacobian` (the geometric Jacobian of a tool point) and
//! `ur3/dynamics` (`M`, `C q'` and `G` at one state) of the CB3 UR3, and `ur3/plant_100_steps`
//! (100 steps of 50 us of the simulated world around the UR3 under a position command, its
//! servoj model included), and `ur3/sim_period` (one 2 ms period of the simulated e-Series
//! controller: the control script's loop and 40 plant steps).
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use msp_plant::WorldConfig;
use msp_rtde::{ControllerState, ServoScript, Value};
use msp_types::Command;
use msp_ur3::sim::{Generation, SimConfig, SimUr3};
use msp_ur3::{Joints, PlanarUr3, ServojConfig, UrDynamics, UrKinematics, ur3_world_at};
use nalgebra::{Isometry3, Vector2};

fn bench_ur3(c: &mut Criterion) {
    let k = UrKinematics::ur3_cb3();
    let d = UrDynamics::ur3_cb3();
    let tool = Isometry3::translation(0.0, 0.0, 0.1);
    let q = Joints::new(0.3, -1.1, 1.4, -0.9, 1.2, 0.4);
    let qd = Joints::new(0.5, -0.4, 0.8, 1.0, -0.6, 0.3);
    let pose = k.flange(&q);
    let seed = q + Joints::repeat(0.01);
    c.bench_function("ur3/fk", |b| b.iter(|| k.flange(black_box(&q))));
    c.bench_function("ur3/ik", |b| {
        b.iter(|| k.inverse_nearest(black_box(&pose), &seed, 1e-9).unwrap())
    });
    c.bench_function("ur3/jacobian", |b| {
        b.iter(|| k.jacobian(black_box(&q), &tool))
    });
    c.bench_function("ur3/dynamics", |b| {
        b.iter(|| {
            let q = black_box(&q);
            (
                d.mass_matrix(q),
                d.coriolis_matrix(q, &qd) * qd,
                d.gravity(q),
            )
        })
    });
    let config = WorldConfig {
        dt_s: 5e-5,
        ..WorldConfig::default()
    };
    let start = Vector2::new(-0.03, 0.0);
    let world = ur3_world_at(&config, PlanarUr3::paper(), ServojConfig::cb3(), start).unwrap();
    let target = Command::Position(world.truth().x_end + Vector2::new(0.002, 0.001));
    c.bench_function("ur3/plant_100_steps", |b| {
        b.iter_batched_ref(
            || world.clone(),
            |w| {
                for _ in 0..100 {
                    w.step(&target).unwrap();
                }
            },
            criterion::BatchSize::LargeInput,
        )
    });
    let sim_world =
        ur3_world_at(&config, PlanarUr3::paper(), ServojConfig::e_series(), start).unwrap();
    let mut sim = SimUr3::new(sim_world, SimConfig::new(Generation::ESeries).running()).unwrap();
    sim.run_script(&ServoScript::e_series().text().unwrap())
        .unwrap();
    let arm = PlanarUr3::paper();
    let goal = arm
        .posture(
            &(sim.world().truth().x_end + Vector2::new(0.0, 0.002)),
            &sim.world().truth().q,
        )
        .unwrap();
    let mut watchdog = 0;
    c.bench_function("ur3/sim_period", |b| {
        b.iter_batched_ref(
            || sim.clone(),
            |s| {
                watchdog += 1;
                s.input("input_int_register_0", Value::Int32(watchdog));
                s.input("input_int_register_1", Value::Int32(1));
                for (i, x) in goal.iter().enumerate() {
                    s.input(&format!("input_double_register_{i}"), Value::Double(*x));
                }
                s.advance().unwrap();
            },
            criterion::BatchSize::LargeInput,
        )
    });
}

criterion_group!(benches, bench_ur3);
criterion_main!(benches);
