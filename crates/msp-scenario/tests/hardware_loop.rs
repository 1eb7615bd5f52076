//! The hardware loop end to end on one machine: the project's RTDE client, control script,
//! force source and camera stream against the simulated UR3 controller, running the MSP
//! insertion of workpiece 1 with the platform moving 1 mm at 1 Hz; compared with the same
//! scenario in pure simulation, replayed offline from its record, and its faults typed.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::net::{IpAddr, Ipv4Addr};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

use msp_plant::{SimulateOptions, StopReason, simulate};
use msp_scenario::RobotKind;
use msp_scenario::build::build_ur3;
use msp_scenario::link::hardware::{
    ForceChoice, HardwareConfig, LinkError, guarded_controller, run_hardware,
};
use msp_scenario::link::record::{CycleRecord, replay};
use msp_scenario::link::{sim_spec, simulated_controller};
use msp_types::{Controller, Decision};
use msp_ur3::sim::server::{FaultSwitches, NetFtPorts, Pacing, Ports, ServerConfig, SimServer};
use msp_ur3::sim::{SimConfig, SimUr3};

const HOST: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

struct Running {
    config: HardwareConfig,
    stop: Arc<AtomicBool>,
    faults: Arc<FaultSwitches>,
    handle: JoinHandle<SimServer>,
}

fn serve(sim: SimUr3, pacing: Pacing) -> Running {
    serve_with(sim, pacing, false)
}

/// The server on ephemeral ports with its camera stream, and a Net F/T when `netft`; the
/// hardware loop's config for it, with motion (and the Net F/T's force when served).
fn serve_with(sim: SimUr3, pacing: Pacing, netft: bool) -> Running {
    let sim_config = *sim.config();
    let mut server = SimServer::bind(
        sim,
        ServerConfig {
            host: HOST,
            ports: Ports::ephemeral(),
            pacing,
            netft: netft.then_some(NetFtPorts { rdt: 0, http: 0 }),
            camera: Some(0),
        },
    )
    .unwrap();
    let p = server.ports();
    let force = match server.netft_ports() {
        Some(n) => ForceChoice::NetFt {
            host: None,
            rdt_port: n.rdt,
            http_port: n.http,
            mount: sim_config.sensor,
            payload: sim_config.payload,
        },
        None => ForceChoice::Rtde,
    };
    let config = HardwareConfig {
        rtde_port: p.rtde,
        dashboard_port: p.dashboard,
        script_port: p.script,
        camera_port: server.camera_port(),
        enable_motion: true,
        force,
        ..HardwareConfig::dry_run(HOST)
    };
    let faults = server.faults();
    let stop = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&stop);
    let handle = std::thread::spawn(move || {
        server.run(&flag, &mut |_| {}).unwrap();
        server
    });
    Running {
        config,
        stop,
        faults,
        handle,
    }
}

impl Running {
    fn finish(self) -> SimServer {
        self.stop.store(true, Ordering::Relaxed);
        self.handle.join().unwrap()
    }
}

fn records(bytes: &[u8]) -> Vec<CycleRecord> {
    std::str::from_utf8(bytes)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// The same spec in pure simulation, the arm held where it starts until `t0` (as the
/// simulated controller holds it until the hardware loop's first step): the tool end at
/// every controller period, and the time of Finish from `t0`.
fn pure(spec: &msp_scenario::RunSpec, t0: f64) -> (Vec<(f64, [f64; 2])>, Option<f64>) {
    let (mut world, _) = build_ur3(spec).unwrap();
    let hold = msp_types::Command::Position(world.truth().x_end);
    for _ in 0..(t0 / world.dt()).round() as u64 {
        world.step(&hold).unwrap();
    }
    let mut c = guarded_controller(spec).unwrap();
    let period = c.period_s();
    let every = (period / world.dt()).round() as u32;
    let record = simulate(
        &mut world,
        &mut c,
        spec.duration_s,
        &SimulateOptions {
            trace_every_steps: every,
            trace_capacity: (spec.duration_s / period) as usize + 2,
        },
    )
    .unwrap();
    let finish = (record.stop == StopReason::Finished).then_some(record.truth.t - t0);
    (
        record
            .trace
            .iter()
            .map(|s| (s.t, [s.x_end[0], s.x_end[1]]))
            .collect(),
        finish,
    )
}

/// The largest distance between the hardware run's tool end and the pure simulation's at
/// the same time, m.
fn deviation(hw: &[CycleRecord], sim: &[(f64, [f64; 2])]) -> f64 {
    hw.iter()
        .filter(|r| r.stepped)
        .map(|r| {
            let (_, x) = sim
                .iter()
                .min_by(|a, b| (a.0 - r.frame.t).abs().total_cmp(&(b.0 - r.frame.t).abs()))
                .unwrap();
            ((r.frame.x_end[0] - x[0]).powi(2) + (r.frame.x_end[1] - x[1]).powi(2)).sqrt()
        })
        .fold(0.0, f64::max)
}

fn insertion(robot: RobotKind, pacing: Pacing) {
    let spec = msp_scenario::RunSpec {
        duration_s: 10.0,
        ..sim_spec(robot, 3)
    };
    let generation = msp_scenario::link::generation(robot).unwrap();
    let sim = simulated_controller(&spec, SimConfig::new(generation).running()).unwrap();
    let running = serve(sim, pacing);
    let mut record = Vec::new();
    let outcome = run_hardware(&spec, &running.config, &mut record, &mut |l| {
        eprintln!("{l}")
    })
    .unwrap_or_else(|e| panic!("{e}"));
    let server = running.finish();
    let truth = server.sim().world().truth();
    eprintln!("{outcome:?}");
    assert_eq!(outcome.decision, Some(Decision::Finish));
    assert!(outcome.moved);
    assert!(truth.seated, "the plant's truth says seated");
    assert!(outcome.peak_force_n < 10.0, "{}", outcome.peak_force_n);
    let hw = records(&record);
    let t0 = hw.iter().find(|r| r.stepped).unwrap().frame.t;
    let (trace, finish) = pure(&spec, t0);
    let dev = deviation(&hw, &trace);
    let t_sim = finish.expect("the pure simulation finishes");
    let t_hw = outcome.time_to_finish_s.unwrap();
    eprintln!(
        "{robot:?} {pacing:?}: first step at t = {t0:.3} s; finish {t_hw:.3} s through the link, {t_sim:.3} s in pure simulation; tool end within {:.3} mm; {} cycles, interval mean {:.0} us, max {:.0} us, compute mean {:.0} us, max {:.0} us",
        dev * 1e3,
        outcome.cycles,
        outcome.interval_mean_us,
        outcome.interval_max_us,
        outcome.compute_mean_us,
        outcome.compute_max_us
    );
    // The stated tolerance. Lock-step: simulated time depends only on the client, so the
    // link changes nothing but the tare (one noise sample) and the inverse kinematics' round
    // trip. Real time: a period the loaded machine serves late holds the last target one
    // period longer.
    let (tool_mm, finish_s) = match pacing {
        Pacing::LockStep => (0.01, 0.002),
        Pacing::RealTime => (2.0, 0.1),
    };
    assert!(dev * 1e3 < tool_mm, "tool end {} mm off", dev * 1e3);
    assert!(
        (t_hw - t_sim).abs() <= finish_s + 1e-9,
        "finish {t_hw} vs {t_sim}"
    );
    // The replay reproduces every command.
    let report = replay(&spec, &record[..]).unwrap();
    assert_eq!(report.stepped, outcome.stepped);
    assert_eq!(report.max_command_deviation_m, 0.0);
    assert_eq!(report.decision_mismatches, 0);
    assert_eq!(report.decision, Some(Decision::Finish));
}

#[test]
fn lock_step_at_500_hz_inserts_as_the_pure_simulation_does() {
    insertion(RobotKind::Ur3e, Pacing::LockStep);
}

#[test]
fn real_time_at_125_hz_inserts_as_the_pure_simulation_does() {
    insertion(RobotKind::Ur3Cb3, Pacing::RealTime);
}

#[test]
fn a_dry_run_reads_and_plans_and_moves_nothing() {
    let spec = sim_spec(RobotKind::Ur3e, 1);
    let sim =
        simulated_controller(&spec, SimConfig::new(msp_ur3::sim::Generation::ESeries)).unwrap();
    let start = sim.world().truth().q;
    let running = serve(sim, Pacing::RealTime);
    let config = HardwareConfig {
        enable_motion: false,
        dry_run_s: 0.2,
        ..running.config
    };
    let mut record = Vec::new();
    let outcome = run_hardware(&spec, &config, &mut record, &mut |_| {}).unwrap();
    let server = running.finish();
    assert!(!outcome.moved);
    assert!(outcome.first_command.is_some());
    assert!(outcome.stepped >= 90, "{}", outcome.stepped);
    assert!(
        records(&record)
            .iter()
            .all(|r| r.command == msp_scenario::link::record::Sent::None)
    );
    // Powered off, never sent a script: the arm stood still.
    assert!(!server.sim().script_running());
    assert!((server.sim().world().truth().q - start).abs().max() < 1e-9);
    assert_eq!(config.force, ForceChoice::Rtde);
}

#[test]
fn a_powered_off_arm_or_the_wrong_robot_is_refused_before_anything_moves() {
    // Powered off: motion is refused, typed.
    let spec = sim_spec(RobotKind::Ur3e, 1);
    let sim =
        simulated_controller(&spec, SimConfig::new(msp_ur3::sim::Generation::ESeries)).unwrap();
    let running = serve(sim, Pacing::RealTime);
    let e = run_hardware(&spec, &running.config, &mut Vec::new(), &mut |_| {}).unwrap_err();
    assert!(
        matches!(
            e,
            LinkError::Motion(msp_ur3::rtde::MotionBlocked::NotRunning(_))
        ),
        "{e}"
    );
    // A CB3 spec against an e-Series controller.
    let cb3 = sim_spec(RobotKind::Ur3Cb3, 1);
    let e = run_hardware(&cb3, &running.config, &mut Vec::new(), &mut |_| {}).unwrap_err();
    assert!(matches!(e, LinkError::Mismatch { .. }), "{e}");
    let server = running.finish();
    assert!(!server.sim().script_running());
}

/// A CB3 in real time, and a switch thrown 0.5 s into the insertion.
fn fault_mid_insertion(
    netft: bool,
    throw: impl FnOnce(&FaultSwitches) + Send + 'static,
) -> (LinkError, SimServer) {
    let spec = msp_scenario::RunSpec {
        duration_s: 10.0,
        ..sim_spec(RobotKind::Ur3Cb3, 5)
    };
    let sim = simulated_controller(
        &spec,
        SimConfig::new(msp_ur3::sim::Generation::Cb3).running(),
    )
    .unwrap();
    let running = serve_with(sim, Pacing::RealTime, netft);
    let faults = Arc::clone(&running.faults);
    let thrower = std::thread::spawn(move || {
        std::thread::sleep(std::time::Duration::from_millis(500));
        throw(&faults);
    });
    let e = run_hardware(&spec, &running.config, &mut Vec::new(), &mut |_| {}).unwrap_err();
    thrower.join().unwrap();
    // Give the watchdog and the stop time to act, then look at the arm.
    std::thread::sleep(std::time::Duration::from_millis(400));
    (e, running.finish())
}

fn at_rest(server: &SimServer) -> bool {
    server.sim().world().truth().qd.abs().max() < 1e-3
}

#[test]
fn a_dropped_connection_is_a_typed_error_and_the_watchdog_stops_the_arm() {
    let (e, server) = fault_mid_insertion(false, |f| f.drop_rtde.store(true, Ordering::Relaxed));
    assert!(matches!(e, LinkError::Rtde(_)), "{e}");
    let sim = server.sim();
    assert!(!sim.script_running());
    assert_eq!(
        msp_ur3::rtde::ControllerState::output(
            sim,
            "output_int_register_0",
            msp_ur3::rtde::FieldType::Int32
        ),
        Some(msp_ur3::rtde::Value::Int32(2)),
        "stopped by the watchdog"
    );
    assert!(at_rest(&server), "{}", sim.world().truth().qd);
}

#[test]
fn a_silent_force_sensor_is_a_typed_error_and_the_loop_stops_the_arm() {
    let (e, server) = fault_mid_insertion(true, |f| f.silence_netft.store(true, Ordering::Relaxed));
    assert!(
        matches!(
            e,
            LinkError::Force(msp_ur3::ForceError::Sensor(
                msp_ur3::netft::NetFtError::Silent { .. }
            ))
        ),
        "{e}"
    );
    let sim = server.sim();
    assert!(!sim.script_running());
    assert!(at_rest(&server), "{}", sim.world().truth().qd);
}

#[test]
fn the_external_net_ft_on_the_flange_drives_the_insertion_too() {
    let spec = msp_scenario::RunSpec {
        duration_s: 10.0,
        ..sim_spec(RobotKind::Ur3e, 7)
    };
    let sim = simulated_controller(
        &spec,
        SimConfig::new(msp_ur3::sim::Generation::ESeries).running(),
    )
    .unwrap();
    let running = serve_with(sim, Pacing::LockStep, true);
    assert!(matches!(running.config.force, ForceChoice::NetFt { .. }));
    let mut record = Vec::new();
    let outcome = run_hardware(&spec, &running.config, &mut record, &mut |_| {})
        .unwrap_or_else(|e| panic!("{e}"));
    let server = running.finish();
    assert_eq!(outcome.decision, Some(Decision::Finish));
    assert!(server.sim().world().truth().seated);
    assert!(outcome.peak_force_n < 10.0, "{}", outcome.peak_force_n);
    // The force reached the strategy through the sensor's frame and the payload's
    // compensation: the recorded frames carry the contact, the readings' skew is small.
    let hw = records(&record);
    let peak = hw.iter().map(|r| r.frame.f_e.norm()).fold(0.0, f64::max);
    assert!(peak > 2.0, "{peak}");
    assert!(hw.iter().all(|r| r.force_skew_s.abs() < 0.05));
}

#[test]
fn an_emergency_stop_a_protective_stop_and_the_slider_end_the_run_typed_with_the_arm_at_rest() {
    use msp_ur3::rtde::{MotionBlocked, SafetyMode};
    for (code, speed) in [
        (SafetyMode::RobotEmergencyStop.code(), None),
        (SafetyMode::ProtectiveStop.code(), None),
        (0, Some(500)),
    ] {
        let (e, server) = fault_mid_insertion(false, move |f| {
            if let Some(s) = speed {
                f.speed_permille.store(s, Ordering::Relaxed);
            } else {
                f.safety_mode.store(code, Ordering::Relaxed);
            }
        });
        match (&e, speed) {
            (LinkError::Motion(MotionBlocked::SpeedScaled(s)), Some(_)) => assert_eq!(*s, 0.5),
            (LinkError::Motion(MotionBlocked::Safety(m)), None) => assert_eq!(m.code(), code),
            _ => panic!("{e}"),
        }
        assert!(!server.sim().script_running(), "{e}");
        assert!(at_rest(&server), "{e}: {}", server.sim().world().truth().qd);
    }
}
