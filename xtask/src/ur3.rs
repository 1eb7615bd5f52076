//! `cargo xtask ur3-sim`: the simulated UR3 controller on its ports until a signal.

use std::io::Write;
use std::sync::atomic::Ordering;

use msp_ur3::rtde::{ControllerState, FieldType, Value};
use msp_ur3::sim::SimUr3;

use msp_scenario::RobotKind;
use msp_scenario::link::{sim_spec, simulated_controller};
use msp_ur3::sim::server::{NetFtPorts, Pacing, Ports, ServerConfig, SimServer};
use msp_ur3::sim::{Generation, SimConfig};

use crate::cli::Ur3SimArgs;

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
