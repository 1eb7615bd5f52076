//! A simulated UR3 controller: the UR3 model in msp-plant's world behind the controller's
//! interfaces, so the whole hardware loop runs on one machine.
//!
//! [`SimUr3`] is the controller's state, stepped one controller period at a time: the world
//! (arm, servoj, moving platform, F/T sensor), the modes (`robot_mode`, `safety_mode`,
//! `runtime_state`), the RTDE registers, and an emulation of the project's control script
//! ([`msp_rtde::ServoScript`]): it recognises the script's text and carries out its register
//! protocol (watchdog, commands, joint targets) without interpreting URScript. It serves
//! RTDE as a [`msp_rtde::ControllerState`], every output field of UR's guide with UR's types
//! ([`output`]), and answers the dashboard ([`dashboard`]). [`server::SimServer`] puts it on
//! TCP ports in real time or lock-step.
//!
//! What it models and what it does not:
//! - a joint target is servoed as the world's UR3 servoes a task position: the target's
//!   tool-end position on the section plane (its forward kinematics), which the servoj
//!   model turns back into joints nearest its last target ([`crate::Servoj`]); a target off
//!   the plane is projected onto it;
//! - `actual_TCP_force` is the world's F/T reading (its noise, rate and latency) in the base
//!   frame at the tool end, the torques zero (the contact acts at the tip). On an e-Series
//!   that field comes from the built-in sensor; on a CB3 the controller only estimates it
//!   from the motor currents, far noisier than this;
//! - a contact force above [`SimConfig::protective_force_n`] is a protective stop;
//! - fields the model has no value for (currents, voltages, temperatures, I/O) are served
//!   as constants of their type.

pub mod dashboard;
pub mod output;
pub mod server;

use msp_plant::{PlantError, World};
use msp_rtde::{
    ControllerState, ControllerVersion, FieldType, RobotMode, RuntimeState, SafetyMode,
    ServoScript, Value,
};
use msp_types::{Command, Robot, SensorFrame};
use nalgebra::Vector2;

use crate::dynamics::ModelError;
use crate::payload::{Payload, SensorMount, Wrench};
use crate::servo::Ur3Plant;

/// One F/T sample the world's sensor took during a period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FtSample {
    /// When it was measured, s (simulated time).
    pub t_s: f64,
    /// The contact force on the tool in the section plane, N.
    pub f_e: Vector2<f64>,
    /// The joints when it was read.
    pub q: crate::Joints,
}

/// At most this many F/T samples are kept per period (a 1 kHz sensor takes 8 in a CB3's).
const FT_SAMPLES_PER_PERIOD: usize = 64;

/// The controller generations the simulator answers as.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Generation {
    /// A CB3 (the paper's UR3): 125 Hz, software 3.15.
    Cb3,
    /// An e-Series: 500 Hz, software 5.11.
    ESeries,
}

impl Generation {
    /// The controller's period, s.
    pub fn period_s(self) -> f64 {
        match self {
            Generation::Cb3 => 0.008,
            Generation::ESeries => 0.002,
        }
    }

    /// The software version it reports (a client picks its fields and rate by it).
    pub fn version(self) -> ControllerVersion {
        match self {
            Generation::Cb3 => ControllerVersion {
                major: 3,
                minor: 15,
                bugfix: 7,
                build: 0,
            },
            Generation::ESeries => ControllerVersion {
                major: 5,
                minor: 11,
                bugfix: 0,
                build: 0,
            },
        }
    }
}

/// The simulated controller's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimConfig {
    /// Which controller it answers as.
    pub generation: Generation,
    /// The contact force above which the safety system stops the arm, N (UR's default
    /// force limit: 150 N).
    pub protective_force_n: f64,
    /// The deceleration of a protective stop and of powering off, rad/s^2.
    pub stop_deceleration_rad_s2: f64,
    /// The mode at start: [`RobotMode::PowerOff`] as a real arm after booting (a client
    /// powers it on and releases the brakes through the dashboard), or [`RobotMode::Running`].
    pub start_mode: RobotMode,
    /// The speed slider, 0 to 1.
    pub speed_scaling: f64,
    /// Where the external F/T sensor sits on the flange (the simulated Net F/T's frame).
    pub sensor: SensorMount,
    /// What hangs below that sensor: the simulated Net F/T reads its weight and offsets
    /// besides the contact, which a client compensates ([`crate::Payload::compensate`]).
    pub payload: Payload,
}

/// The payload the simulated external sensor carries by default: a 0.35 kg tool holder
/// and peg, its centre of mass 60 mm out along the tool, with offsets of a few newtons (a
/// real sensor's are of that order before its bias is set). Stated values, not the paper's.
pub const SIM_PAYLOAD: Payload = Payload {
    mass_kg: 0.35,
    com_m: [0.0, 0.0, 0.06],
    force_offset_n: [0.8, -1.1, 2.4],
    torque_offset_n_m: [0.02, -0.015, 0.004],
};

impl SimConfig {
    /// A controller of `generation`, powered off, the slider at 100 %.
    pub fn new(generation: Generation) -> Self {
        Self {
            generation,
            protective_force_n: 150.0,
            stop_deceleration_rad_s2: 10.0,
            start_mode: RobotMode::PowerOff,
            speed_scaling: 1.0,
            sensor: crate::Frames::paper().sensor,
            payload: SIM_PAYLOAD,
        }
    }

    /// The same, running from the start (brakes released).
    pub fn running(self) -> Self {
        Self {
            start_mode: RobotMode::Running,
            ..self
        }
    }
}

/// Why a simulated controller could not be built or stepped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// A setting out of its range, named.
    #[error("sim.{field} = {value}: {expected}")]
    Invalid {
        /// The setting.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// The world's servo or step.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The world.
    #[error(transparent)]
    Plant(#[from] PlantError),
}

/// A script the simulator was sent and could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ScriptRefused {
    /// Not the project's control script: the simulator does not interpret URScript.
    #[error("not the project's control script (the simulator emulates only msp_servo)")]
    Unknown,
    /// The arm is not running, or the safety system holds it.
    #[error("the arm cannot run a program now: {0}")]
    NotReady(msp_rtde::MotionBlocked),
}

/// The emulated control script while it runs.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ScriptRun {
    params: ServoScript,
    last_watchdog: i32,
    stale_s: f64,
}

/// The registers of RTDE, both directions.
#[derive(Debug, Clone, PartialEq)]
struct Registers {
    int: [i32; 48],
    double: [f64; 48],
    /// Bit registers 0 to 127 (0 to 63 also as the two words).
    bits: [bool; 128],
}

impl Default for Registers {
    fn default() -> Self {
        Self {
            int: [0; 48],
            double: [0.0; 48],
            bits: [false; 128],
        }
    }
}

impl Registers {
    fn get(&self, kind: &str, n: usize) -> Option<Value> {
        match kind {
            "int" => self.int.get(n).map(|v| Value::Int32(*v)),
            "double" => self.double.get(n).map(|v| Value::Double(*v)),
            "bit" => self.bits.get(n).map(|v| Value::Bool(*v)),
            _ => None,
        }
    }

    fn set(&mut self, kind: &str, n: usize, v: Value) {
        match (kind, v) {
            ("int", Value::Int32(x)) => {
                if let Some(r) = self.int.get_mut(n) {
                    *r = x;
                }
            }
            ("double", Value::Double(x)) => {
                if let Some(r) = self.double.get_mut(n) {
                    *r = x;
                }
            }
            ("bit", Value::Bool(x)) => {
                if let Some(r) = self.bits.get_mut(n) {
                    *r = x;
                }
            }
            _ => {}
        }
    }

    fn word(&self, first: usize) -> u32 {
        (0..32).fold(0, |w, i| w | (u32::from(self.bits[first + i]) << i))
    }

    fn set_word(&mut self, first: usize, w: u32) {
        for i in 0..32 {
            self.bits[first + i] = w >> i & 1 == 1;
        }
    }
}

/// A register field's direction, kind and number: `input_int_register_3` is
/// `("input", "int", 3)`.
fn register(name: &str) -> Option<(&str, &str, usize)> {
    let (dir, rest) = name.split_once('_')?;
    let (kind, n) = rest.split_once("_register_")?;
    Some((dir, kind, n.parse().ok()?))
}

/// The simulated controller's state (module docs).
#[derive(Debug, Clone)]
pub struct SimUr3 {
    world: World<Ur3Plant, 6>,
    config: SimConfig,
    steps_per_period: u64,
    frame: SensorFrame<6, 2>,
    robot_mode: RobotMode,
    safety_mode: SafetyMode,
    program: Option<String>,
    program_playing: bool,
    script: Option<ScriptRun>,
    inputs: Registers,
    outputs: Registers,
    x_c: Vector2<f64>,
    periods: u64,
    protective_stops: u64,
    ft: Vec<FtSample>,
}

impl SimUr3 {
    /// A controller around `world` (its servo at the generation's period, its plant step a
    /// whole fraction of that period), at the world's current state.
    ///
    /// # Errors
    /// [`SimError::Invalid`] for a setting out of range or a plant step that does not divide
    /// the period; [`SimError::Model`] when the world's servo has another period.
    pub fn new(world: World<Ur3Plant, 6>, config: SimConfig) -> Result<Self, SimError> {
        let invalid = |field, value, expected| SimError::Invalid {
            field,
            value,
            expected,
        };
        if !(config.protective_force_n.is_finite() && config.protective_force_n > 0.0) {
            return Err(invalid(
                "protective_force_n",
                config.protective_force_n,
                "finite and positive",
            ));
        }
        if !(config.stop_deceleration_rad_s2.is_finite() && config.stop_deceleration_rad_s2 > 0.0) {
            return Err(invalid(
                "stop_deceleration_rad_s2",
                config.stop_deceleration_rad_s2,
                "finite and positive",
            ));
        }
        if !(0.0..=1.0).contains(&config.speed_scaling) {
            return Err(invalid(
                "speed_scaling",
                config.speed_scaling,
                "within 0 to 1",
            ));
        }
        let period = config.generation.period_s();
        let servo = world.robot().servo().config().period_s;
        if msp_types::whole_periods(servo, period) != Some(1) {
            return Err(invalid(
                "servo.period_s",
                servo,
                "the generation's period (8 ms CB3, 2 ms e-Series)",
            ));
        }
        let Some(steps_per_period) = msp_types::whole_periods(period, world.dt()) else {
            return Err(invalid(
                "world.dt_s",
                world.dt(),
                "a whole fraction of the controller's period",
            ));
        };
        let frame = *world.frame();
        Ok(Self {
            x_c: world.truth().x_end,
            frame,
            world,
            config,
            steps_per_period,
            robot_mode: config.start_mode,
            safety_mode: SafetyMode::Normal,
            program: None,
            program_playing: false,
            script: None,
            inputs: Registers::default(),
            outputs: Registers::default(),
            periods: 0,
            protective_stops: 0,
            ft: Vec::with_capacity(FT_SAMPLES_PER_PERIOD),
        })
    }

    /// The world.
    pub fn world(&self) -> &World<Ur3Plant, 6> {
        &self.world
    }

    /// The settings.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The controller's period, s.
    pub fn period_s(&self) -> f64 {
        self.config.generation.period_s()
    }

    /// The sensors' latest reading.
    pub fn frame(&self) -> &SensorFrame<6, 2> {
        &self.frame
    }

    /// The modes now.
    pub fn modes(&self) -> msp_rtde::Modes {
        msp_rtde::Modes {
            robot: self.robot_mode,
            safety: self.safety_mode,
            speed_scaling: self.config.speed_scaling,
        }
    }

    /// The program's state: playing while the control script (or a loaded program) runs.
    pub fn runtime_state(&self) -> RuntimeState {
        if self.script.is_some() || self.program_playing {
            RuntimeState::Playing
        } else {
            RuntimeState::Stopped
        }
    }

    /// Whether the emulated control script runs.
    pub fn script_running(&self) -> bool {
        self.script.is_some()
    }

    /// Controller periods stepped.
    pub fn periods(&self) -> u64 {
        self.periods
    }

    /// Protective stops so far.
    pub fn protective_stops(&self) -> u64 {
        self.protective_stops
    }

    /// The task position the servo is commanded to.
    pub fn commanded(&self) -> &Vector2<f64> {
        &self.x_c
    }

    /// Takes a program sent to the script port: the project's control script starts its
    /// register protocol (writing state 1), anything else is refused.
    ///
    /// # Errors
    /// [`ScriptRefused`]: not the control script, or an arm that may not move.
    pub fn run_script(&mut self, text: &str) -> Result<ServoScript, ScriptRefused> {
        let params = ServoScript::from_text(text).ok_or(ScriptRefused::Unknown)?;
        self.modes()
            .motion_allowed()
            .map_err(ScriptRefused::NotReady)?;
        self.outputs.int[0] = 1;
        self.script = Some(ScriptRun {
            params,
            last_watchdog: self.inputs.int[0],
            stale_s: 0.0,
        });
        self.x_c = self.world.truth().x_end;
        self.world.robot_mut().servo_mut().resume();
        Ok(params)
    }

    /// Stops the arm at `deceleration` and ends the script, its state register left as is
    /// or set to `state`.
    fn stop(&mut self, deceleration: f64, state: Option<i32>) {
        if let Some(s) = state {
            self.outputs.int[0] = s;
        }
        self.script = None;
        // The deceleration is validated (the script's by its ranges, the config's at build).
        let _ = self.world.robot_mut().servo_mut().stop(deceleration);
    }

    /// One loop of the emulated script, as `msp_servo` runs it once per period.
    fn script_cycle(&mut self) {
        let Some(mut run) = self.script else {
            return;
        };
        let p = run.params;
        let w = self.inputs.int[0];
        if w == run.last_watchdog {
            run.stale_s += p.period_s;
        } else {
            run.last_watchdog = w;
            run.stale_s = 0.0;
        }
        self.outputs.int[1] = w;
        let cmd = self.inputs.int[1];
        if run.stale_s > p.watchdog_s {
            self.stop(p.stop_deceleration_rad_s2, Some(2));
            return;
        }
        if cmd == msp_rtde::servo::command::STOP {
            self.stop(p.stop_deceleration_rad_s2, Some(3));
            return;
        }
        if cmd == msp_rtde::servo::command::SERVO {
            let q = crate::Joints::from_iterator(self.inputs.double[..6].iter().copied());
            if q.iter().all(|v| v.is_finite()) {
                self.x_c = self.world.robot().arm().end_position(&q);
            }
        }
        self.script = Some(run);
    }

    /// Steps one controller period: the script's loop, the world's steps under the command,
    /// the safety system's check of the contact force.
    ///
    /// # Errors
    /// [`SimError::Plant`] when the world refuses a step (a diverged state).
    pub fn advance(&mut self) -> Result<(), SimError> {
        if self.script.is_some() {
            if self.modes().motion_allowed().is_err() {
                self.stop(self.config.stop_deceleration_rad_s2, None);
            } else {
                self.script_cycle();
            }
        }
        let command = Command::Position(self.x_c);
        self.ft.clear();
        for _ in 0..self.steps_per_period {
            let last = self.frame.t_force;
            self.frame = self.world.step(&command)?;
            if self.frame.t_force != last && self.ft.len() < FT_SAMPLES_PER_PERIOD {
                self.ft.push(FtSample {
                    t_s: self.frame.t_force,
                    f_e: self.frame.f_e,
                    q: self.frame.q,
                });
            }
        }
        self.periods += 1;
        let force = self.world.truth().contact_force.norm();
        if force > self.config.protective_force_n && self.safety_mode == SafetyMode::Normal {
            self.safety_mode = SafetyMode::ProtectiveStop;
            self.protective_stops += 1;
            self.program_playing = false;
            self.stop(self.config.stop_deceleration_rad_s2, None);
        }
        Ok(())
    }

    /// Puts the safety system in `mode` (a test's emergency stop, say); a mode that stops
    /// the arm stops it and the script.
    pub fn set_safety_mode(&mut self, mode: SafetyMode) {
        self.safety_mode = mode;
        if !mode.allows_motion() {
            self.program_playing = false;
            self.stop(self.config.stop_deceleration_rad_s2, None);
        }
    }

    /// The F/T samples the world's sensor took in the last period, oldest first.
    pub fn ft_samples(&self) -> &[FtSample] {
        &self.ft
    }

    /// What an external F/T sensor on the flange ([`SimConfig::sensor`]) reads for `sample`,
    /// in its own frame: the contact force on the tool, its torque about the sensor's origin
    /// (the contact acts at the tool end), and the payload's weight and offsets
    /// ([`SimConfig::payload`]).
    pub fn sensor_wrench(&self, sample: &FtSample) -> Wrench {
        let arm = self.world.robot().arm();
        let Ok(sensor) = self.config.sensor.sensor_in_base(arm, &sample.q) else {
            return Wrench::default();
        };
        let r = sensor.rotation().to_rotation_matrix();
        let force_base = arm.plane().vector_to_base(&sample.f_e);
        let tip = arm.tool_pose(&sample.q).translation.vector;
        let f = r.inverse() * force_base;
        let lever = r.inverse() * (tip - sensor.translation());
        let g = nalgebra::Vector3::from(arm.dynamics().gravity_m_s2());
        let weight = self.config.payload.expected(&r, &g);
        Wrench {
            force_n: f + weight.force_n,
            torque_n_m: lever.cross(&f) + weight.torque_n_m,
        }
    }

    /// Sets the speed slider, 0 to 1 (out-of-range values are clamped).
    pub fn set_speed_scaling(&mut self, s: f64) {
        self.config.speed_scaling = if s.is_nan() { 0.0 } else { s.clamp(0.0, 1.0) };
    }
}

impl ControllerState for SimUr3 {
    fn output(&self, name: &str, t: FieldType) -> Option<Value> {
        if let Some((dir, kind, n)) = register(name) {
            let regs = match dir {
                "input" => &self.inputs,
                "output" => &self.outputs,
                _ => return None,
            };
            return regs.get(kind, n).filter(|v| v.field_type() == t);
        }
        let v = match name {
            "input_bit_registers0_to_31" => Value::Uint32(self.inputs.word(0)),
            "input_bit_registers32_to_63" => Value::Uint32(self.inputs.word(32)),
            "output_bit_registers0_to_31" => Value::Uint32(self.outputs.word(0)),
            "output_bit_registers32_to_63" => Value::Uint32(self.outputs.word(32)),
            _ => output::value(self, name)?,
        };
        (v.field_type() == t).then_some(v)
    }

    fn input(&mut self, name: &str, value: Value) {
        if let Some(("input", kind, n)) = register(name) {
            self.inputs.set(kind, n, value);
            return;
        }
        match (name, value) {
            ("input_bit_registers0_to_31", Value::Uint32(w)) => self.inputs.set_word(0, w),
            ("input_bit_registers32_to_63", Value::Uint32(w)) => self.inputs.set_word(32, w),
            ("speed_slider_fraction", Value::Double(s)) => self.set_speed_scaling(s),
            _ => {}
        }
    }

    fn version(&self) -> ControllerVersion {
        self.config.generation.version()
    }
}
