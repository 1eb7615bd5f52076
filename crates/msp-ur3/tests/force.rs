//! The force sources: RTDE's field projected and tared; an external Net F/T's reading turned
//! from its frame into the base frame, its payload removed, against what the simulated
//! sensor on the flange sends; the simulated sensor; and every failure typed.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::net::{IpAddr, Ipv4Addr};
use std::time::{Duration, Instant};

use msp_netft::{NetFt, NetFtConfig, NetFtError, NetFtSim};
use msp_plant::WorldConfig;
use msp_ur3::sim::server::SIM_CALIBRATION;
use msp_ur3::sim::{FtSample, Generation, SimConfig, SimUr3};
use msp_ur3::{
    ArmReading, ForceError, ForceSource, NetFtForce, PlanarUr3, RtdeForce, ServojConfig,
    SimulatedForce, ur3_world_at,
};
use nalgebra::{Vector2, Vector3};

const HOST: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

fn sim() -> SimUr3 {
    let mut c = WorldConfig::default();
    c.sensors.camera.enabled = false;
    c.dt_s = 5e-5;
    let world = ur3_world_at(
        &c,
        PlanarUr3::paper(),
        ServojConfig::e_series(),
        Vector2::new(-0.05, 0.0),
    )
    .unwrap();
    SimUr3::new(world, SimConfig::new(Generation::ESeries)).unwrap()
}

fn arm_reading(s: &SimUr3, tcp_force: [f64; 6]) -> ArmReading {
    ArmReading {
        t_s: s.world().time(),
        q: s.world().truth().q,
        tcp_force,
        received: Instant::now(),
    }
}

#[test]
fn rtde_s_field_is_projected_onto_the_plane_and_tared() {
    let s = sim();
    let plane = *s.world().robot().arm().plane();
    let mut f = RtdeForce::new(plane);
    // At rest: an offset of the controller's estimate, taken as zero.
    f.tare(&arm_reading(&s, [0.3, -0.2, 1.0, 0.0, 0.0, 0.0]))
        .unwrap();
    // Pressed down the hole's axis (base -z) with 4 N and 1 N sideways (+x).
    let r = f
        .read(&arm_reading(&s, [1.3, -0.2, -3.0, 0.1, 0.0, 0.0]))
        .unwrap();
    assert!((r.base_n - Vector3::new(1.0, 0.0, -4.0)).norm() < 1e-12);
    assert!(
        (r.task_n - Vector2::new(4.0, 1.0)).norm() < 1e-12,
        "{}",
        r.task_n
    );
    assert_eq!(r.skew_s, 0.0);
    let e = f
        .read(&arm_reading(&s, [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]))
        .unwrap_err();
    assert!(matches!(e, ForceError::NotFinite { .. }), "{e}");
}

/// A simulated Net F/T with a client streaming from it.
fn netft() -> (NetFtSim, NetFt) {
    let mut sensor = NetFtSim::bind(HOST, 0, 0, SIM_CALIBRATION).unwrap();
    let (rdt_port, http_port) = sensor.ports();
    let client = std::thread::spawn(move || {
        NetFt::connect(
            HOST,
            NetFtConfig {
                rdt_port,
                http_port,
                timeout: Duration::from_millis(300),
            },
        )
    });
    while !sensor.streaming() {
        sensor.poll();
        std::thread::sleep(Duration::from_micros(200));
    }
    (sensor, client.join().unwrap().unwrap())
}

fn publish(sensor: &mut NetFtSim, s: &SimUr3, f_e: Vector2<f64>) {
    let sample = FtSample {
        t_s: s.world().time(),
        f_e,
        q: s.world().truth().q,
    };
    let w = s.sensor_wrench(&sample);
    let (f, t) = (w.force_n, w.torque_n_m);
    sensor.publish(&[f.x, f.y, f.z, t.x, t.y, t.z]).unwrap();
}

#[test]
fn an_external_sensor_s_reading_becomes_the_contact_force_in_the_base_frame() {
    let s = sim();
    let (mut sensor, client) = netft();
    let config = *s.config();
    let mut f = NetFtForce::new(
        client,
        *s.world().robot().arm(),
        config.sensor,
        config.payload,
    );
    let arm = arm_reading(&s, [0.0; 6]);
    // At rest: the tool's weight and the offsets are compensated; what is left is tared.
    publish(&mut sensor, &s, Vector2::zeros());
    let first = f.read(&arm).unwrap();
    assert!(first.base_n.norm() < 1e-5, "{}", first.base_n);
    // The tare takes a sample of its own (the first was consumed by the read).
    publish(&mut sensor, &s, Vector2::zeros());
    f.tare(&arm).unwrap();
    for f_e in [Vector2::new(4.0, -1.5), Vector2::new(0.5, 2.0)] {
        publish(&mut sensor, &s, f_e);
        let r = f.read(&arm).unwrap();
        // One count is 1e-6 N.
        assert!((r.task_n - f_e).norm() < 1e-5, "{} vs {f_e}", r.task_n);
        let plane = s.world().robot().arm().plane();
        assert!((r.base_n - plane.vector_to_base(&f_e)).norm() < 1e-5);
        assert!(r.skew_s.abs() < 1.0);
    }
    // With nothing new queued, the last sample stands for the sensor's state.
    let again = f.read(&arm).unwrap();
    assert!((again.task_n - Vector2::new(0.5, 2.0)).norm() < 1e-5);
    // A fault in the status word holds until a healthy sample comes.
    sensor.set_status(0x4000_0000);
    publish(&mut sensor, &s, Vector2::zeros());
    for _ in 0..2 {
        assert!(matches!(
            f.read(&arm),
            Err(ForceError::Fault {
                status: 0x4000_0000
            })
        ));
    }
    // Nothing for longer than the client's timeout: the sensor is silent.
    std::thread::sleep(Duration::from_millis(350));
    let e = f.read(&arm).unwrap_err();
    assert!(
        matches!(e, ForceError::Sensor(NetFtError::Silent { .. })),
        "{e}"
    );
    assert_eq!(f.client().lost(), 0);
}

#[test]
fn the_simulated_sensor_reads_what_it_was_fed() {
    let s = sim();
    let plane = *s.world().robot().arm().plane();
    let mut f = SimulatedForce::new(plane);
    let arm = arm_reading(&s, [0.0; 6]);
    assert!(matches!(f.read(&arm), Err(ForceError::NoReading(_))));
    f.push(Vector2::new(0.2, 0.1), arm.received);
    f.tare(&arm).unwrap();
    f.push(Vector2::new(5.2, -0.9), arm.received);
    let r = f.read(&arm).unwrap();
    assert!((r.task_n - Vector2::new(5.0, -1.0)).norm() < 1e-12);
    assert!((r.base_n - plane.vector_to_base(&Vector2::new(5.0, -1.0))).norm() < 1e-12);
    assert_eq!(r.skew_s, 0.0);
    f.push(Vector2::new(f64::INFINITY, 0.0), arm.received);
    assert!(matches!(f.read(&arm), Err(ForceError::NotFinite { .. })));
}
