//! The simulated UR3 controller on TCP, driven by the project's own RTDE client, script
//! sender and dashboard client: the script's handshake and servo in lock-step (its trace
//! deterministic), and in real time a client that drops its connection mid-motion, after
//! which the arm stops within the watchdog time.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use msp_plant::WorldConfig;
use msp_rtde::dashboard::Command as Dash;
use msp_rtde::servo::{self, ScriptInputs, ServoCommand};
use msp_rtde::{Client, Dashboard, ScriptState, ServoScript, Value};
use msp_types::Robot;
use msp_ur3::sim::server::{Pacing, Ports, ServerConfig, SimServer};
use msp_ur3::sim::{Generation, SimConfig, SimUr3};
use msp_ur3::{Joints, PlanarUr3, ServojConfig, ur3_world_at};
use nalgebra::Vector2;

const LOCALHOST: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);
const TIMEOUT: Duration = Duration::from_secs(5);

fn sim(generation: Generation, start: SimConfig) -> SimUr3 {
    let mut c = WorldConfig::default();
    c.sensors.camera.enabled = false;
    c.sensors.force_torque.rate_hz = Some(1000.0);
    c.dt_s = 5e-5;
    let servo = match generation {
        Generation::Cb3 => ServojConfig::cb3(),
        Generation::ESeries => ServojConfig::e_series(),
    };
    let world = ur3_world_at(&c, PlanarUr3::paper(), servo, Vector2::new(-0.05, 0.0)).unwrap();
    SimUr3::new(world, start).unwrap()
}

struct Running {
    ports: Ports,
    stop: Arc<AtomicBool>,
    handle: JoinHandle<SimServer>,
}

fn serve(sim: SimUr3, pacing: Pacing) -> Running {
    let mut server = SimServer::bind(
        sim,
        ServerConfig {
            host: LOCALHOST,
            ports: Ports::ephemeral(),
            pacing,
            netft: None,
            camera: None,
        },
    )
    .unwrap();
    let ports = server.ports();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let handle = std::thread::spawn(move || {
        server.run(&flag, &mut |_| {}).unwrap();
        server
    });
    Running {
        ports,
        stop,
        handle,
    }
}

impl Running {
    fn finish(self) -> SimServer {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

const OUTPUTS: [&str; 5] = [
    "timestamp",
    "actual_q",
    "output_int_register_0",
    "output_int_register_1",
    "robot_mode",
];

/// A client with the script's recipes, the script sent, synchronisation started.
fn connect(ports: Ports, script: &ServoScript, frequency_hz: f64) -> (Client, msp_rtde::Recipe) {
    let mut c = Client::connect((LOCALHOST, ports.rtde), TIMEOUT).unwrap();
    assert_eq!(c.protocol_version(), 2);
    c.setup_outputs(&OUTPUTS, frequency_hz).unwrap();
    let inputs = c.setup_inputs(&servo::INPUTS).unwrap();
    servo::send_script((LOCALHOST, ports.script), &script.text().unwrap(), TIMEOUT).unwrap();
    c.start().unwrap();
    (c, inputs)
}

fn joints(v: &Value) -> Joints {
    let Value::Vector6d(q) = v else {
        panic!("{v:?}")
    };
    Joints::from(*q)
}

/// Servoes 5 mm sideways for `cycles` client cycles; the timestamps read and the final
/// joints.
fn servo_run(ports: Ports, cycles: usize) -> (Vec<f64>, Joints) {
    let script = ServoScript::e_series();
    let (mut c, recipe) = connect(ports, &script, 500.0);
    let mut out = Vec::new();
    let mut inputs = ScriptInputs::default();
    let arm = PlanarUr3::paper();
    let mut timestamps = Vec::new();
    // The handshake: hold until the script runs and echoes a watchdog value this client
    // sent.
    let mut goal = None;
    for _ in 0..cycles {
        c.receive(&mut out).unwrap();
        let Value::Double(t) = out[0] else { panic!() };
        timestamps.push(t);
        let q = joints(&out[1]);
        let state = ScriptState::of(&out[2..4]).unwrap();
        let command = match (state, goal) {
            (ScriptState::Running { seen }, None) if seen == inputs.watchdog() && seen != 0 => {
                let x = arm.end_position(&q) + Vector2::new(0.0, 0.005);
                let g = arm.posture(&x, &q).unwrap();
                goal = Some(g);
                ServoCommand::Joints(g.into())
            }
            (_, Some(g)) => ServoCommand::Joints(g.into()),
            _ => ServoCommand::Hold,
        };
        let v = inputs.values(command).unwrap();
        c.send_inputs(&recipe, &v).unwrap();
    }
    assert!(goal.is_some(), "the script never ran");
    // One more package: the server has taken the last inputs and stepped, and steps no
    // more (nothing else is sent), so its state at the end is fixed.
    c.receive(&mut out).unwrap();
    (timestamps, joints(&out[1]))
}

#[test]
fn in_lock_step_each_client_cycle_is_one_period_and_the_trace_repeats() {
    let mut traces = Vec::new();
    for _ in 0..2 {
        let running = serve(
            sim(
                Generation::ESeries,
                SimConfig::new(Generation::ESeries).running(),
            ),
            Pacing::LockStep,
        );
        let (timestamps, q) = servo_run(running.ports, 600);
        let server = running.finish();
        // One period per cycle, from the first package at t = 0.
        for (k, t) in timestamps.iter().enumerate() {
            assert!((t - 0.002 * k as f64).abs() < 1e-9, "cycle {k}: t = {t}");
        }
        let arm = PlanarUr3::paper();
        let x = arm.end_position(&q);
        let start = server.sim().world().robot().arm().end_position(&q);
        assert_eq!(x, start);
        traces.push((timestamps, q, server.sim().world().truth().x_end));
    }
    assert_eq!(traces[0].0, traces[1].0, "the same timestamps");
    assert_eq!(
        (traces[0].1, traces[0].2),
        (traces[1].1, traces[1].2),
        "lock-step traces are deterministic"
    );
    // It moved the 5 mm (within the servo's settling after 1.2 s).
    let (_, _, x_end) = traces[0];
    let start_x = {
        let s = sim(Generation::ESeries, SimConfig::new(Generation::ESeries));
        s.world().truth().x_end
    };
    assert!(
        ((x_end - start_x)[1] - 0.005).abs() < 2e-4,
        "{}",
        x_end - start_x
    );
}

#[test]
fn a_client_that_drops_mid_motion_has_the_arm_stopped_within_the_watchdog_time() {
    // A CB3 in real time, brought up through the dashboard.
    let running = serve(
        sim(Generation::Cb3, SimConfig::new(Generation::Cb3)),
        Pacing::RealTime,
    );
    let mut d = Dashboard::connect((LOCALHOST, running.ports.dashboard), TIMEOUT).unwrap();
    assert!(
        d.greeting()
            .starts_with("Connected: Universal Robots Dashboard Server")
    );
    assert_eq!(d.send(&Dash::RobotMode).unwrap(), "Robotmode: POWER_OFF");
    d.send(&Dash::PowerOn).unwrap();
    d.send(&Dash::BrakeRelease).unwrap();
    assert_eq!(d.send(&Dash::RobotMode).unwrap(), "Robotmode: RUNNING");
    assert_eq!(d.send(&Dash::SafetyStatus).unwrap(), "Safetystatus: NORMAL");

    let script = ServoScript::cb3();
    let (mut c, recipe) = connect(running.ports, &script, 125.0);
    let mut out = Vec::new();
    let mut inputs = ScriptInputs::default();
    let arm = PlanarUr3::paper();
    let mut goal: Option<Joints> = None;
    let mut moving = 0;
    // 80 mm sideways; drop the connection while the arm moves.
    while moving < 15 {
        c.receive(&mut out).unwrap();
        let q = joints(&out[1]);
        let command = match (ScriptState::of(&out[2..4]).unwrap(), goal) {
            (ScriptState::Running { seen }, None) if seen == inputs.watchdog() && seen != 0 => {
                let x = arm.end_position(&q) + Vector2::new(0.0, 0.08);
                goal = Some(arm.posture(&x, &q).unwrap());
                ServoCommand::Joints(goal.unwrap().into())
            }
            (_, Some(g)) => {
                moving += 1;
                ServoCommand::Joints(g.into())
            }
            _ => ServoCommand::Hold,
        };
        c.send_inputs(&recipe, &inputs.values(command).unwrap())
            .unwrap();
    }
    drop(c);
    // The watchdog (40 ms) stops the arm; give it 0.5 s to come to rest.
    std::thread::sleep(Duration::from_millis(500));
    assert_eq!(d.send(&Dash::ProgramState).unwrap(), "STOPPED null");
    let server = running.finish();
    let sim = server.sim();
    assert!(!sim.script_running());
    assert!(sim.world().robot().servo().is_stopped());
    assert!(
        sim.world().truth().qd.abs().max() < 1e-3,
        "{}",
        sim.world().truth().qd
    );
    let goal_x = arm.end_position(&goal.unwrap());
    assert!(
        (sim.world().truth().x_end - goal_x).norm() > 5e-3,
        "stopped short of the goal"
    );
    assert_eq!(
        msp_rtde::ControllerState::output(sim, "output_int_register_0", msp_rtde::FieldType::Int32),
        Some(Value::Int32(2)),
        "stopped by the watchdog"
    );
    assert!(server.stats().published > 15);
    assert_eq!(server.stats().dropped, 0);
}

#[test]
fn the_simulated_net_ft_streams_the_flange_sensor_with_its_calibration() {
    let mut server = SimServer::bind(
        sim(
            Generation::ESeries,
            SimConfig::new(Generation::ESeries).running(),
        ),
        ServerConfig {
            host: LOCALHOST,
            ports: Ports::ephemeral(),
            pacing: Pacing::RealTime,
            netft: Some(msp_ur3::sim::server::NetFtPorts { rdt: 0, http: 0 }),
            camera: None,
        },
    )
    .unwrap();
    let ports = server.netft_ports().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let handle = std::thread::spawn(move || {
        server.run(&flag, &mut |_| {}).unwrap();
        server
    });
    let mut client = msp_netft::NetFt::connect(
        LOCALHOST,
        msp_netft::NetFtConfig {
            rdt_port: ports.rdt,
            http_port: ports.http,
            timeout: Duration::from_millis(500),
        },
    )
    .unwrap();
    assert_eq!(client.calibration(), &msp_ur3::sim::server::SIM_CALIBRATION);
    let config = SimConfig::new(Generation::ESeries);
    let arm = PlanarUr3::paper();
    let q = sim(Generation::ESeries, config).world().truth().q;
    let mut last = 0;
    for _ in 0..200 {
        let s = client.read().unwrap();
        assert!(s.healthy());
        assert!(s.record.ft_sequence > last);
        last = s.record.ft_sequence;
        // No contact: compensated, the reading is the sensor's noise only (0.05 N).
        let w = msp_ur3::Wrench {
            force_n: nalgebra::Vector3::new(s.wrench[0], s.wrench[1], s.wrench[2]),
            torque_n_m: nalgebra::Vector3::new(s.wrench[3], s.wrench[4], s.wrench[5]),
        };
        let (base, _) = config
            .sensor
            .contact_force(&arm, &config.payload, &q, &w)
            .unwrap();
        assert!(base.norm() < 0.3, "{base}");
        assert!(
            w.force_n.norm() > 3.0,
            "the tool's weight is in the raw reading"
        );
    }
    assert_eq!(client.lost(), 0);
    stop.store(true, Ordering::Relaxed);
    let server = handle.join().unwrap();
    // 200 samples of a 1 kHz sensor: 100 periods of 2 ms at least.
    assert!(server.sim().periods() >= 99, "{}", server.sim().periods());
}

#[test]
fn hostile_bytes_on_every_port_close_only_their_connection() {
    use std::io::{Read, Write};
    let running = serve(
        sim(
            Generation::ESeries,
            SimConfig::new(Generation::ESeries).running(),
        ),
        Pacing::RealTime,
    );
    let p = running.ports;
    // Seeded garbage: packages of every size and type, lines without end, a script that
    // is not one.
    let mut s: u64 = 7;
    let mut byte = || {
        s = s.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        (s >> 56) as u8
    };
    for port in [p.rtde, p.dashboard, p.script] {
        for _ in 0..5 {
            let mut c = std::net::TcpStream::connect((LOCALHOST, port)).unwrap();
            let junk: Vec<u8> = (0..2000).map(|_| byte()).collect();
            let _ = c.write_all(&junk);
            std::thread::sleep(Duration::from_millis(5));
            let mut sink = [0u8; 4096];
            c.set_read_timeout(Some(Duration::from_millis(20))).unwrap();
            let _ = c.read(&mut sink);
        }
    }
    // A well-behaved client is served as ever.
    let mut d = Dashboard::connect((LOCALHOST, p.dashboard), TIMEOUT).unwrap();
    assert_eq!(d.send(&Dash::RobotMode).unwrap(), "Robotmode: RUNNING");
    let mut c = Client::connect((LOCALHOST, p.rtde), TIMEOUT).unwrap();
    c.setup_outputs(&OUTPUTS, 500.0).unwrap();
    c.start().unwrap();
    let mut out = Vec::new();
    c.receive(&mut out).unwrap();
    assert!(matches!(out[0], Value::Double(t) if t > 0.0));
    let server = running.finish();
    assert!(!server.sim().script_running(), "no garbage ran as a script");
    assert!(server.stats().accepted >= 17);
}
