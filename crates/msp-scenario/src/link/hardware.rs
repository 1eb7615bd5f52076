//! The hardware loop: a run's strategy driving a UR3 controller (real, URSim, or the
//! simulated one) through RTDE, the project's control script and a force source, one
//! strategy step per controller cycle.
//!
//! Each cycle it reads the arm's state from RTDE, the contact force from the
//! [`ForceSource`] and the camera from the [`VisionSource`], builds the frame the strategy
//! reads in simulation (the tool end by forward kinematics on the section plane, the contact
//! named by the world's classifier), steps the strategy behind the same safety layer as in
//! simulation ([`msp_control::Guarded`] with [`crate::setting::safety_limits`]), turns its
//! command position into the joint target nearest the last one, and writes it into the
//! script's registers with the watchdog counted on. Every cycle is recorded
//! ([`super::record::CycleRecord`]).
//!
//! - **Dry run** (the default): it connects, reads, plans and records for
//!   [`HardwareConfig::dry_run_s`], and sends nothing: no script, no inputs, nothing moves.
//! - **Motion** ([`HardwareConfig::enable_motion`]): optionally powers the arm on and
//!   releases the brakes over the dashboard, refuses to start unless the controller says the
//!   arm may move ([`msp_ur3::rtde::Modes::motion_allowed`]: running, normal safety, the
//!   slider at 100 %), sends the script, holds through the handshake, tares the force, then
//!   servoes until the strategy decides Finish (then it stops the script) or the run's time
//!   is up. A protective or emergency stop, a slider moved, the script stopping, a sensor
//!   going silent or the connection dropping ends the run with a typed error, after a stop
//!   command where the connection still allows one.

use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, SocketAddr};
use std::time::{Duration, Instant};

use msp_control::Guarded;
use msp_types::{Command, Controller, Decision, Robot, SensorFrame, Vision};
use msp_ur3::netft::{NetFt, NetFtConfig};
use msp_ur3::rtde::servo::{self, ScriptInputs, ServoCommand};
use msp_ur3::rtde::{
    self, Client, ControllerVersion, Modes, MotionBlocked, RobotMode, RtdeError, SafetyMode,
    ScriptState, ServoScript, Value,
};
use msp_ur3::{
    ArmReading, CameraStream, ForceError, ForceSource, Joints, NetFtForce, NoCamera, Payload,
    PlanarUr3, RtdeForce, SensorMount, VisionError, VisionSource,
};
use nalgebra::Vector2;

use super::record::{CycleRecord, Sent};
use crate::build::{RunController, build_ur3, world_config};
use crate::error::ScenarioError;
use crate::spec::{RobotKind, RunSpec};

/// Where the contact force comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ForceChoice {
    /// RTDE's `actual_TCP_force` (an e-Series' built-in sensor; a CB3's estimate).
    Rtde,
    /// An ATI Net F/T on the flange.
    NetFt {
        /// Its address (`None`: the controller's; in a real cell the sensor's box has an
        /// address of its own).
        host: Option<IpAddr>,
        /// Its RDT port (49152).
        rdt_port: u16,
        /// Its web server's port (80 on a real sensor).
        http_port: u16,
        /// Where it sits on the flange.
        mount: SensorMount,
        /// What hangs below it (identified with [`Payload::identify`]).
        payload: Payload,
    },
}

/// How the hardware loop connects and what it may do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HardwareConfig {
    /// The controller's address.
    pub host: IpAddr,
    /// RTDE's port (30004).
    pub rtde_port: u16,
    /// The dashboard's port (29999).
    pub dashboard_port: u16,
    /// The script port (30002).
    pub script_port: u16,
    /// The force source.
    pub force: ForceChoice,
    /// The project's camera stream at this UDP port on `host` (none: no camera).
    pub camera_port: Option<u16>,
    /// Move the arm (without it: a dry run).
    pub enable_motion: bool,
    /// With motion, power the arm on and release its brakes over the dashboard first.
    pub bring_up: bool,
    /// How long a dry run reads and plans, s.
    pub dry_run_s: f64,
    /// How long any read may wait (a stalled stream is an error after it).
    pub timeout: Duration,
}

impl HardwareConfig {
    /// A dry run against the controller at `host` on UR's ports, the force from RTDE, no
    /// camera.
    pub fn dry_run(host: IpAddr) -> Self {
        Self {
            host,
            rtde_port: 30_004,
            dashboard_port: rtde::dashboard::PORT,
            script_port: servo::SCRIPT_PORT,
            force: ForceChoice::Rtde,
            camera_port: None,
            enable_motion: false,
            bring_up: false,
            dry_run_s: 1.0,
            timeout: Duration::from_secs(2),
        }
    }
}

impl Default for HardwareConfig {
    fn default() -> Self {
        Self::dry_run(IpAddr::V4(Ipv4Addr::LOCALHOST))
    }
}

/// How a hardware run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct HardwareOutcome {
    /// Whether it moved the arm.
    pub moved: bool,
    /// The strategy's last decision.
    pub decision: Option<Decision>,
    /// Packages read.
    pub cycles: u64,
    /// Cycles the strategy was stepped on.
    pub stepped: u64,
    /// The controller's time from the first package to the last, s.
    pub duration_s: f64,
    /// The controller's time when the strategy decided Finish, from its first step, s.
    pub time_to_finish_s: Option<f64>,
    /// The tool end at the last cycle (section plane), m.
    pub final_x_end: [f64; 2],
    /// The strategy's target at the end, m.
    pub final_target: [f64; 2],
    /// The largest contact force read, N.
    pub peak_force_n: f64,
    /// The mean and largest wall time between packages, us (the loop's period and its
    /// jitter as the client sees them).
    pub interval_mean_us: f64,
    /// The largest wall time between packages, us.
    pub interval_max_us: f64,
    /// The mean wall time from a package's arrival to the command's send, us (the strategy's
    /// step, the force and camera reads, the record's line).
    pub compute_mean_us: f64,
    /// The largest wall time from a package's arrival to the command's send, us.
    pub compute_max_us: f64,
    /// The safety layer's stop, if it stopped the strategy.
    pub safe_stop: Option<String>,
    /// The first command position the strategy planned, m.
    pub first_command: Option<[f64; 2]>,
}

/// Why a hardware run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// RTDE or the dashboard (a dropped connection, a stalled stream, a refusal).
    #[error("rtde: {0}")]
    Rtde(#[from] RtdeError),
    /// The force source.
    #[error("force: {0}")]
    Force(#[from] ForceError),
    /// The camera stream.
    #[error("camera: {0}")]
    Vision(#[from] VisionError),
    /// The run's spec or its strategy's build.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The controller does not let the arm move.
    #[error("motion not allowed: {0}")]
    Motion(#[from] MotionBlocked),
    /// The control script stopped or never started.
    #[error("the control script: {0}")]
    Script(String),
    /// The controller is not the robot the spec names.
    #[error("the controller reports software {found}, the spec's robot is a {expected}")]
    Mismatch {
        /// What the spec names.
        expected: &'static str,
        /// What the controller reported.
        found: String,
    },
    /// The strategy failed, or commanded something a UR3 cannot take.
    #[error("the strategy: {0}")]
    Controller(String),
    /// A command position with no joint solution.
    #[error("inverse kinematics of the command: {0}")]
    Kinematics(String),
    /// Writing or reading the record.
    #[error("record: {0}")]
    Record(std::io::Error),
}

/// The strategy of a UR3 `spec` behind the safety layer, as the scenario runner builds it.
///
/// # Errors
/// [`LinkError::Scenario`] for a spec that is not a UR3 run or does not build.
pub fn guarded_controller(
    spec: &RunSpec,
) -> Result<Guarded<RunController<PlanarUr3, 6>, 6, 2>, LinkError> {
    let (_, controller) = build_ur3(spec)?;
    Guarded::new(controller, crate::setting::safety_limits::<6>(spec)).map_err(|e| {
        LinkError::Scenario(ScenarioError::Build {
            scenario: spec.scenario.clone(),
            index: spec.index,
            message: format!("safety: {e}"),
        })
    })
}

/// The output fields the loop reads, in this order.
const OUTPUTS: [&str; 10] = [
    "timestamp",
    "actual_q",
    "actual_qd",
    "actual_TCP_force",
    "robot_mode",
    "safety_mode",
    "speed_scaling",
    "runtime_state",
    "output_int_register_0",
    "output_int_register_1",
];

/// One package's values.
struct Package {
    t_s: f64,
    q: Joints,
    qd: Joints,
    tcp_force: [f64; 6],
    modes: Modes,
    script: ScriptState,
    received: Instant,
}

fn package(values: &[Value], received: Instant) -> Result<Package, LinkError> {
    let bad = || LinkError::Rtde(RtdeError::State("an output package of another layout"));
    let double = |i: usize| match values.get(i) {
        Some(Value::Double(x)) => Ok(*x),
        _ => Err(bad()),
    };
    let v6 = |i: usize| match values.get(i) {
        Some(Value::Vector6d(x)) => Ok(*x),
        _ => Err(bad()),
    };
    let int = |i: usize| match values.get(i) {
        Some(Value::Int32(x)) => Ok(*x),
        _ => Err(bad()),
    };
    Ok(Package {
        t_s: double(0)?,
        q: Joints::from(v6(1)?),
        qd: Joints::from(v6(2)?),
        tcp_force: v6(3)?,
        modes: Modes {
            robot: RobotMode::from_code(int(4)?),
            safety: SafetyMode::from_code(int(5)?),
            speed_scaling: double(6)?,
        },
        script: ScriptState::of(&values[8..10]).ok_or_else(bad)?,
        received,
    })
}

/// The script state register's code.
fn script_code(s: ScriptState) -> i32 {
    match s {
        ScriptState::NotRunning => 0,
        ScriptState::Running { .. } => 1,
        ScriptState::WatchdogStopped => 2,
        ScriptState::Stopped => 3,
        ScriptState::Unknown(c) => c,
    }
}

/// The robot the controller's software is: a major version of 5 or more an e-Series.
fn check_robot(spec: &RunSpec, v: ControllerVersion) -> Result<(), LinkError> {
    let e_series = v.major >= 5;
    let (ok, expected) = match spec.robot {
        RobotKind::Ur3e => (e_series, "UR3e (software 5.x)"),
        RobotKind::Ur3Cb3 => (!e_series, "CB3 UR3 (software 3.x)"),
        RobotKind::Planar => (false, "UR3 (the spec names the planar arm)"),
    };
    if ok {
        Ok(())
    } else {
        Err(LinkError::Mismatch {
            expected,
            found: format!("{}.{}.{}", v.major, v.minor, v.bugfix),
        })
    }
}

/// The loop's state between cycles.
struct Loop<'a> {
    spec: &'a RunSpec,
    arm: PlanarUr3,
    classifier: msp_types::WallClassifier,
    client: Client,
    values: Vec<Value>,
    force: Box<dyn ForceSource>,
    vision: Box<dyn VisionSource>,
    record: &'a mut dyn Write,
    cycle: u64,
    last_received: Option<Instant>,
    outcome: HardwareOutcome,
    interval_sum_us: f64,
    intervals: u64,
    last_interval_us: f64,
    compute_sum_us: f64,
}

impl Loop<'_> {
    fn receive(&mut self) -> Result<Package, LinkError> {
        self.client.receive(&mut self.values)?;
        let received = Instant::now();
        let p = package(&self.values, received)?;
        self.last_interval_us = 0.0;
        if let Some(last) = self.last_received {
            let us = received.duration_since(last).as_secs_f64() * 1e6;
            self.outcome.interval_max_us = self.outcome.interval_max_us.max(us);
            self.interval_sum_us += us;
            self.intervals += 1;
            self.last_interval_us = us;
        }
        self.last_received = Some(received);
        self.outcome.cycles += 1;
        Ok(p)
    }

    /// The frame of package `p` with the force source's and the camera's readings.
    fn frame(&mut self, p: &Package) -> Result<(SensorFrame<6, 2>, f64), LinkError> {
        let arm_reading = ArmReading {
            t_s: p.t_s,
            q: p.q,
            tcp_force: p.tcp_force,
            received: p.received,
        };
        let force = self.force.read(&arm_reading)?;
        let vision: Option<Vision> = self.vision.latest()?;
        let f_e = force.task_n;
        let frame = SensorFrame {
            t: p.t_s,
            q: p.q,
            qd: p.qd,
            x_end: self.arm.end_position(&p.q),
            xd_end: self.arm.jacobian(&p.q) * p.qd,
            f_e,
            // A reading that arrived after the arm state (a later datagram of the same
            // period) is as current as that state: its time is never the state's future.
            t_force: p.t_s + force.skew_s.min(0.0),
            contact: self
                .classifier
                .classify(&f_e)
                .map_err(|e| LinkError::Controller(e.to_string()))?,
            vision,
        };
        self.outcome.peak_force_n = self.outcome.peak_force_n.max(f_e.norm());
        self.outcome.final_x_end = [frame.x_end[0], frame.x_end[1]];
        Ok((frame, force.skew_s))
    }

    /// A cycle's record with package `p`'s modes and timing, its `frame` and force `skew`,
    /// and `command` sent; not stepped (the caller fills in a step's fields).
    fn cycle_record(
        &self,
        p: &Package,
        frame: SensorFrame<6, 2>,
        skew: f64,
        command: Sent,
    ) -> CycleRecord {
        CycleRecord {
            cycle: self.cycle,
            frame,
            stepped: false,
            x_c: None,
            q_target: None,
            command,
            decision: None,
            robot_mode: p.modes.robot.code(),
            safety_mode: p.modes.safety.code(),
            script_state: script_code(p.script),
            force_skew_s: skew,
            interval_us: self.last_interval_us,
            compute_us: p.received.elapsed().as_secs_f64() * 1e6,
        }
    }

    /// One JSON line, written straight to the record (nothing allocated per cycle).
    fn write(&mut self, r: &CycleRecord) -> Result<(), LinkError> {
        serde_json::to_writer(&mut *self.record, r).map_err(|e| LinkError::Record(e.into()))?;
        self.record.write_all(b"\n").map_err(LinkError::Record)
    }

    fn finish(mut self) -> HardwareOutcome {
        if self.intervals > 0 {
            self.outcome.interval_mean_us = self.interval_sum_us / self.intervals as f64;
        }
        if self.outcome.stepped > 0 {
            self.outcome.compute_mean_us = self.compute_sum_us / self.outcome.stepped as f64;
        }
        let _ = self.record.flush();
        let _ = self.client.pause();
        self.outcome
    }
}

/// Runs the strategy of the UR3 run `spec` against the controller of `config`, recording
/// every cycle to `record` and reporting progress to `log` (module docs).
///
/// # Errors
/// [`LinkError`]: the connection, the controller's modes, the script, the force source,
/// the camera, the strategy; after motion began, a stop command was sent first where the
/// connection allowed it.
pub fn run_hardware(
    spec: &RunSpec,
    config: &HardwareConfig,
    record: &mut dyn Write,
    log: &mut dyn FnMut(&str),
) -> Result<HardwareOutcome, LinkError> {
    let mut controller = guarded_controller(spec)?;
    let arm = PlanarUr3::paper();
    let rtde_addr = SocketAddr::new(config.host, config.rtde_port);
    let mut client = Client::connect(rtde_addr, config.timeout)?;
    let version = client.controller_version()?;
    check_robot(spec, version)?;
    let period_s = controller.period_s();
    log(&format!(
        "connected to {rtde_addr}: software {}.{}.{}, protocol {}, {:.0} Hz",
        version.major,
        version.minor,
        version.bugfix,
        client.protocol_version(),
        1.0 / period_s
    ));
    client.setup_outputs(&OUTPUTS, 1.0 / period_s)?;
    let inputs = if config.enable_motion {
        Some(client.setup_inputs(&servo::INPUTS)?)
    } else {
        None
    };
    let force: Box<dyn ForceSource> = match config.force {
        ForceChoice::Rtde => Box::new(RtdeForce::new(*arm.plane())),
        ForceChoice::NetFt {
            host,
            rdt_port,
            http_port,
            mount,
            payload,
        } => {
            let netft = NetFt::connect(
                host.unwrap_or(config.host),
                NetFtConfig {
                    rdt_port,
                    http_port,
                    timeout: config.timeout,
                },
            )
            .map_err(ForceError::from)?;
            log(&format!(
                "net f/t: {:?} counts per force unit, {:?} per torque unit (read from the sensor)",
                netft.calibration().counts_per_force,
                netft.calibration().counts_per_torque
            ));
            Box::new(NetFtForce::new(netft, arm, mount, payload))
        }
    };
    let vision: Box<dyn VisionSource> = match config.camera_port {
        Some(port) => Box::new(CameraStream::subscribe(SocketAddr::new(config.host, port))?),
        None => Box::new(NoCamera),
    };
    if config.enable_motion && config.bring_up {
        let mut d = rtde::Dashboard::connect(
            SocketAddr::new(config.host, config.dashboard_port),
            config.timeout,
        )?;
        d.send(&rtde::dashboard::Command::PowerOn)?;
        d.send(&rtde::dashboard::Command::BrakeRelease)?;
        log("dashboard: powered on, brakes released");
    }
    client.start()?;
    let mut l = Loop {
        spec,
        arm,
        classifier: world_config(spec).classifier,
        client,
        values: Vec::with_capacity(OUTPUTS.len()),
        force,
        vision,
        record,
        cycle: 0,
        last_received: None,
        outcome: HardwareOutcome {
            moved: false,
            decision: None,
            cycles: 0,
            stepped: 0,
            duration_s: 0.0,
            time_to_finish_s: None,
            final_x_end: [0.0; 2],
            final_target: [0.0; 2],
            peak_force_n: 0.0,
            interval_mean_us: 0.0,
            interval_max_us: 0.0,
            compute_mean_us: 0.0,
            compute_max_us: 0.0,
            safe_stop: None,
            first_command: None,
        },
        interval_sum_us: 0.0,
        intervals: 0,
        last_interval_us: 0.0,
        compute_sum_us: 0.0,
    };
    match inputs {
        None => dry_run(&mut l, &mut controller, config, log)?,
        Some(recipe) => {
            let result = servo_run(&mut l, &mut controller, &recipe, config, log);
            if let Err(e) = result {
                // Stop the arm where the connection still allows it, then report.
                let mut stop = ScriptInputs::default();
                if let Ok(v) = stop.values(ServoCommand::Stop) {
                    let _ = l.client.send_inputs(&recipe, &v);
                }
                return Err(e);
            }
        }
    }
    let t = controller.inner().outer().aimed_target();
    l.outcome.final_target = [t[0], t[1]];
    l.outcome.decision = controller.decision();
    l.outcome.safe_stop = controller.safe_stop().map(|s| format!("{:?}", s.reason));
    Ok(l.finish())
}

/// Reads and plans for `config.dry_run_s`, sending nothing.
fn dry_run(
    l: &mut Loop<'_>,
    controller: &mut Guarded<RunController<PlanarUr3, 6>, 6, 2>,
    config: &HardwareConfig,
    log: &mut dyn FnMut(&str),
) -> Result<(), LinkError> {
    let first = l.receive()?;
    log(&format!(
        "dry run: robot {}, safety {}, speed scaling {:.2}; motion would be {}",
        first.modes.robot.dashboard_name(),
        first.modes.safety.dashboard_name(),
        first.modes.speed_scaling,
        match first.modes.motion_allowed() {
            Ok(()) => "allowed".to_owned(),
            Err(e) => format!("refused: {e}"),
        }
    ));
    l.force.tare(&ArmReading {
        t_s: first.t_s,
        q: first.q,
        tcp_force: first.tcp_force,
        received: first.received,
    })?;
    let t0 = first.t_s;
    let mut p = first;
    loop {
        let (frame, skew) = l.frame(&p)?;
        let x_c = step(controller, &frame)?.unwrap_or(frame.x_end);
        if l.outcome.first_command.is_none() {
            l.outcome.first_command = Some([x_c[0], x_c[1]]);
            log(&format!(
                "dry run: the tool at ({:.4}, {:.4}) m; the strategy's first command ({:.4}, {:.4}) m, its target ({:.4}, {:.4}) m (section plane, [depth, lateral])",
                frame.x_end[0],
                frame.x_end[1],
                x_c[0],
                x_c[1],
                controller.inner().outer().aimed_target()[0],
                controller.inner().outer().aimed_target()[1],
            ));
        }
        l.outcome.stepped += 1;
        let compute_us = p.received.elapsed().as_secs_f64() * 1e6;
        l.outcome.compute_max_us = l.outcome.compute_max_us.max(compute_us);
        l.compute_sum_us += compute_us;
        let r = CycleRecord {
            stepped: true,
            x_c: Some([x_c[0], x_c[1]]),
            decision: controller.decision(),
            compute_us,
            ..l.cycle_record(&p, frame, skew, Sent::None)
        };
        l.write(&r)?;
        l.cycle += 1;
        l.outcome.duration_s = p.t_s - t0;
        if p.t_s - t0 >= config.dry_run_s {
            break;
        }
        p = l.receive()?;
    }
    log(&format!(
        "dry run: {} cycles planned in {:.2} s, nothing sent",
        l.outcome.stepped, l.outcome.duration_s
    ));
    Ok(())
}

/// One step of the strategy: its command position, or `None` for a hold. The UR3's
/// strategy commands positions; a torque command can only be the safety layer's hold before
/// it accepted a first frame, which for a position-servoed arm means: keep the target.
fn step(
    controller: &mut Guarded<RunController<PlanarUr3, 6>, 6, 2>,
    frame: &SensorFrame<6, 2>,
) -> Result<Option<Vector2<f64>>, LinkError> {
    match controller
        .step(frame)
        .map_err(|e| LinkError::Controller(e.to_string()))?
    {
        Command::Position(x) => Ok(Some(x)),
        Command::Torque(_) => Ok(None),
    }
}

/// The motion run: handshake, tare, servo until Finish or the run's time.
fn servo_run(
    l: &mut Loop<'_>,
    controller: &mut Guarded<RunController<PlanarUr3, 6>, 6, 2>,
    recipe: &rtde::Recipe,
    config: &HardwareConfig,
    log: &mut dyn FnMut(&str),
) -> Result<(), LinkError> {
    let period_s = controller.period_s();
    let script = ServoScript {
        period_s,
        watchdog_s: if period_s >= 0.008 {
            ServoScript::cb3().watchdog_s
        } else {
            ServoScript::e_series().watchdog_s
        },
        ..ServoScript::cb3()
    };
    let text = script.text()?;
    let mut inputs = ScriptInputs::default();
    // The first package: the arm must be allowed to move before the script is sent.
    let first = l.receive()?;
    first.modes.motion_allowed()?;
    servo::send_script(
        SocketAddr::new(config.host, config.script_port),
        &text,
        config.timeout,
    )?;
    log("script: msp_servo sent");
    // The handshake: hold until the script runs and echoes a watchdog value sent.
    let mut p = first;
    let handshake_cycles = (2.0 / period_s) as u64;
    let mut waited = 0;
    loop {
        if let ScriptState::Running { seen } = p.script
            && seen == inputs.watchdog()
            && seen != 0
        {
            break;
        }
        waited += 1;
        if waited > handshake_cycles {
            return Err(LinkError::Script(format!(
                "not running after 2 s (state {:?})",
                p.script
            )));
        }
        let v = inputs.values(ServoCommand::Hold)?;
        l.client.send_inputs(recipe, &v)?;
        let (frame, skew) = l.frame(&p)?;
        let r = l.cycle_record(&p, frame, skew, Sent::Hold);
        l.write(&r)?;
        l.cycle += 1;
        p = l.receive()?;
    }
    log(&format!("script: running after {waited} cycles"));
    l.force.tare(&ArmReading {
        t_s: p.t_s,
        q: p.q,
        tcp_force: p.tcp_force,
        received: p.received,
    })?;
    l.outcome.moved = true;
    let t0 = p.t_s;
    let mut target = p.q;
    loop {
        p.modes.motion_allowed()?;
        if !matches!(p.script, ScriptState::Running { .. }) {
            return Err(LinkError::Script(format!("stopped: {:?}", p.script)));
        }
        let (frame, skew) = l.frame(&p)?;
        let planned = step(controller, &frame)?;
        // A hold keeps the last target (the tool where it is, before any).
        let x_c = planned.unwrap_or_else(|| l.arm.end_position(&target));
        if l.outcome.first_command.is_none() {
            l.outcome.first_command = Some([x_c[0], x_c[1]]);
        }
        l.outcome.stepped += 1;
        if planned.is_some() {
            target = l
                .arm
                .posture(&x_c, &target)
                .map_err(|e| LinkError::Kinematics(e.to_string()))?;
        }
        let decision = controller.decision();
        let finished = decision == Some(Decision::Finish);
        let command = if finished {
            ServoCommand::Stop
        } else {
            ServoCommand::Joints(target.into())
        };
        let v = inputs.values(command)?;
        l.client.send_inputs(recipe, &v)?;
        let compute_us = p.received.elapsed().as_secs_f64() * 1e6;
        l.outcome.compute_max_us = l.outcome.compute_max_us.max(compute_us);
        l.compute_sum_us += compute_us;
        let sent = if finished { Sent::Stop } else { Sent::Servo };
        let r = CycleRecord {
            stepped: true,
            x_c: Some([x_c[0], x_c[1]]),
            q_target: (!finished).then(|| target.into()),
            decision,
            compute_us,
            ..l.cycle_record(&p, frame, skew, sent)
        };
        l.write(&r)?;
        l.cycle += 1;
        l.outcome.duration_s = p.t_s - t0;
        if finished {
            l.outcome.time_to_finish_s = Some(p.t_s - t0);
            log(&format!(
                "finish after {:.3} s, {} cycles; the script stopped",
                p.t_s - t0,
                l.outcome.stepped
            ));
            return Ok(());
        }
        if p.t_s - t0 >= l.spec.duration_s {
            let v = inputs.values(ServoCommand::Stop)?;
            l.client.send_inputs(recipe, &v)?;
            log(&format!(
                "no finish within the run's {} s; the script stopped",
                l.spec.duration_s
            ));
            return Ok(());
        }
        p = l.receive()?;
    }
}
