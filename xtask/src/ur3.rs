//! `cargo xtask ur3-sim`: the simulated UR3 controller on its ports until a signal;
//! `cargo xtask ur3`: the hardware loop against a controller, or a recorded run replayed.

use std::io::Write;
use std::sync::atomic::Ordering;

use msp_ur3::rtde::{ControllerState, FieldType, Value};
use msp_ur3::sim::SimUr3;

use msp_scenario::RobotKind;
use msp_scenario::link::{sim_spec, simulated_controller};
use msp_ur3::sim::server::{NetFtPorts, Pacing, Ports, ServerConfig, SimServer};
use msp_ur3::sim::{Generation, SimConfig};

use crate::cli::{Ur3Args, Ur3SimArgs};

/// Serves until SIGINT or SIGTERM.
pub fn ur3_sim(args: &Ur3SimArgs) -> Result<(), String> {
    let stop = crate::scenarios::interrupt_flag()?;
    let (robot, generation) = if args.e_series {
        (RobotKind::Ur3e, Generation::ESeries)
    } else {
        (RobotKind::Ur3Cb3, Generation::Cb3)
    };
    let mut config = SimConfig::new(generation);
    if args.running {
        config = config.running();
    }
    let sim =
        simulated_controller(&sim_spec(robot, args.seed), config).map_err(|e| e.to_string())?;
    let [rtde, dashboard, script] = args.ports;
    let server_config = ServerConfig {
        host: args.host,
        ports: Ports {
            rtde,
            dashboard,
            script,
        },
        pacing: if args.lock_step {
            Pacing::LockStep
        } else {
            Pacing::RealTime
        },
        netft: args.netft.map(|[rdt, http]| NetFtPorts { rdt, http }),
        camera: args.camera,
    };
    let mut server = SimServer::bind(sim, server_config)
        .map_err(|e| format!("cannot bind {}: {e}", args.host))?;
    let p = server.ports();
    eprintln!(
        "xtask: ur3-sim as a {generation:?} ({} Hz, {:?}); rtde {}, dashboard {}, script {}; robot mode {}",
        1.0 / server.sim().period_s(),
        server_config.pacing,
        p.rtde,
        p.dashboard,
        p.script,
        server.sim().modes().robot.dashboard_name(),
    );
    let mut record = match &args.record {
        Some(path) => Some(std::io::BufWriter::new(
            std::fs::File::create(path).map_err(|e| format!("--record {}: {e}", path.display()))?,
        )),
        None => None,
    };
    let mut record_error = None;
    let netft = args.netft.is_some();
    let mut ft_sequence = 0u32;
    let mut on_period = |sim: &SimUr3| {
        let mut state = served_state(sim);
        if netft {
            // The external sensor's samples of this period, numbered as the simulated Net F/T
            // numbers them (its F/T sequence), in N and N m in the sensor's frame.
            let samples: Vec<serde_json::Value> = sim
                .ft_samples()
                .iter()
                .map(|s| {
                    ft_sequence = ft_sequence.wrapping_add(1);
                    let w = sim.sensor_wrench(s);
                    let (f, t) = (w.force_n, w.torque_n_m);
                    serde_json::json!([ft_sequence, f.x, f.y, f.z, t.x, t.y, t.z])
                })
                .collect();
            state["netft"] = serde_json::json!(samples);
        }
        if let (Some(w), None) = (record.as_mut(), &record_error)
            && let Err(e) = writeln!(w, "{state}").and_then(|()| w.flush())
        {
            record_error = Some(e.to_string());
        }
    };
    if let Some(n) = server.netft_ports() {
        eprintln!(
            "xtask: ur3-sim: a simulated Net F/T on the flange: RDT on UDP {}, its calibration on http://{}:{}/netftapi2.xml",
            n.rdt, args.host, n.http
        );
    }
    if let Some(port) = server.camera_port() {
        eprintln!(
            "xtask: ur3-sim: the camera's features on UDP {port} (the project's camera stream)"
        );
    }
    println!("listening on {}", args.host);
    std::io::stdout().flush().map_err(|e| e.to_string())?;
    let result = server.run_observed(
        &stop,
        &mut |line| eprintln!("ur3-sim: {line}"),
        &mut on_period,
    );
    if let Some(e) = record_error {
        return Err(format!("--record: {e}"));
    }
    let s = server.stats();
    eprintln!(
        "xtask: ur3-sim stopped at t = {:.3} s: {} periods, {} packages published, {} connections, {} dropped, {} late periods (worst {:.2} ms late)",
        server.sim().world().time(),
        server.sim().periods(),
        s.published,
        s.accepted,
        s.dropped,
        s.late_periods,
        s.worst_lateness_s * 1e3,
    );
    if stop.load(Ordering::Relaxed) {
        eprintln!("xtask: ur3-sim stopped by a signal");
    }
    result.map_err(|e| e.to_string())
}

/// One period's served state as a JSON object: the fields the ur_rtde check compares.
fn served_state(sim: &SimUr3) -> serde_json::Value {
    let get = |name: &str, t: FieldType| match sim.output(name, t) {
        Some(Value::Double(x)) => serde_json::json!(x),
        Some(Value::Int32(x)) => serde_json::json!(x),
        Some(Value::Uint32(x)) => serde_json::json!(x),
        Some(Value::Vector6d(v)) => serde_json::json!(v),
        _ => serde_json::Value::Null,
    };
    serde_json::json!({
        "timestamp": get("timestamp", FieldType::Double),
        "actual_q": get("actual_q", FieldType::Vector6d),
        "actual_TCP_pose": get("actual_TCP_pose", FieldType::Vector6d),
        "actual_TCP_force": get("actual_TCP_force", FieldType::Vector6d),
        "robot_mode": get("robot_mode", FieldType::Int32),
        "safety_mode": get("safety_mode", FieldType::Int32),
        "runtime_state": get("runtime_state", FieldType::Uint32),
    })
}

/// `cargo xtask ur3`: the hardware loop (a dry run unless `--enable-motion`), or a replay.
pub fn ur3(args: &Ur3Args, root: &std::path::Path) -> Result<(), String> {
    use msp_scenario::link::hardware::{ForceChoice, HardwareConfig, run_hardware};
    let robot = if args.e_series {
        RobotKind::Ur3e
    } else {
        RobotKind::Ur3Cb3
    };
    let spec = sim_spec(robot, args.seed);
    if let Some(path) = &args.replay {
        let file =
            std::fs::File::open(path).map_err(|e| format!("--replay {}: {e}", path.display()))?;
        let r = msp_scenario::link::record::replay(&spec, std::io::BufReader::new(file))
            .map_err(|e| format!("--replay {}: {e}", path.display()))?;
        println!(
            "replayed {}: {} cycles, {} strategy steps; largest command difference {:.3e} m, {} decisions differ; last decision {:?}",
            path.display(),
            r.cycles,
            r.stepped,
            r.max_command_deviation_m,
            r.decision_mismatches,
            r.decision
        );
        return Ok(());
    }
    let Some(host) = args.host else {
        return Err("ur3 needs --host".into());
    };
    let sim = SimConfig::new(if args.e_series {
        Generation::ESeries
    } else {
        Generation::Cb3
    });
    let config = HardwareConfig {
        force: match args.netft {
            Some([rdt_port, http_port]) => ForceChoice::NetFt {
                host: args.netft_host,
                rdt_port,
                http_port,
                // The cell's calibration: the simulated controller's values; on a real arm,
                // the mount and the payload identified for it (msp_ur3::Payload::identify).
                mount: sim.sensor,
                payload: sim.payload,
            },
            None => ForceChoice::Rtde,
        },
        camera_port: args.camera,
        enable_motion: args.enable_motion,
        bring_up: args.bring_up,
        dry_run_s: args.dry_run_s,
        ..HardwareConfig::dry_run(host)
    };
    let path = args
        .record
        .clone()
        .unwrap_or_else(|| root.join("target/msp-ur3/last-run.jsonl"));
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file =
        std::fs::File::create(&path).map_err(|e| format!("--record {}: {e}", path.display()))?;
    let mut record = std::io::BufWriter::new(file);
    eprintln!(
        "xtask: ur3 at {host} as a {robot:?}, {}; cycles recorded to {}",
        if args.enable_motion {
            "MOTION ENABLED"
        } else {
            "dry run (nothing moves)"
        },
        path.display()
    );
    let outcome = run_hardware(&spec, &config, &mut record, &mut |line| {
        eprintln!("ur3: {line}")
    })
    .map_err(|e| format!("ur3: {e} (the cycles so far are in {})", path.display()))?;
    record.flush().map_err(|e| e.to_string())?;
    println!(
        "{}: {} cycles, {} strategy steps in {:.3} s; decision {:?}{}; tool end ({:.4}, {:.4}) m, target ({:.4}, {:.4}) m; peak force {:.2} N; packages every {:.0} us on average (at most {:.0}), computed in {:.0} us on average (at most {:.0}){}",
        if outcome.moved { "run" } else { "dry run" },
        outcome.cycles,
        outcome.stepped,
        outcome.duration_s,
        outcome.decision,
        outcome
            .time_to_finish_s
            .map_or(String::new(), |t| format!(" after {t:.3} s")),
        outcome.final_x_end[0],
        outcome.final_x_end[1],
        outcome.final_target[0],
        outcome.final_target[1],
        outcome.peak_force_n,
        outcome.interval_mean_us,
        outcome.interval_max_us,
        outcome.compute_mean_us,
        outcome.compute_max_us,
        outcome
            .safe_stop
            .map_or(String::new(), |s| format!("; safety layer stopped: {s}")),
    );
    Ok(())
}
