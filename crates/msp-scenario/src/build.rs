//! From a [`RunSpec`] to a world and a controller, joined later only through msp-types.
//!
//! Every controller is one [`AnyController`]: the MSP strategy (with or without the
//! impedance model), the variable-impedance baseline, or the spiral search, each on the
//! sliding-mode inner loop of (63)-(66) with `M-bar` of (69) on the planar arm, or sending
//! `X_c` to the UR3's own servo ([`build_ur3`]). None of them sees the plant's `M(q)`; they
//! get the arm's kinematics (the [`msp_types::Robot`] trait) and sensor frames.

use msp_estimate::Xoshiro256PlusPlusX4;
use nalgebra::{Vector2, Vector6};
use rand::SeedableRng;

use msp_control::{
    ApproachConfig, CartesianController, Compliance, ControlError, CorrectionPlacement,
    ExplorationRecord, GuardedApproach, InnerLoop, MotionConfig, MspConfig, MspController,
    NominalInertia, PliabilityModel, ReferenceFilter, ServoFilter, SlidingDrive, SlidingMode,
    SlidingModeGains, SpiralParams, SpiralSearch, VariableImpedance, VariableImpedanceParams,
    guard_depth, mouth_guard_depth,
};
use msp_estimate::{Integration, SamplerKind};
use msp_plant::{Arm4, PlantRobot, WorkpieceConfig, World, WorldConfig, planar_world_at};
use msp_types::{
    Command, Controller, Decision, FeatureBelief, Robot, SensorFrame, TaskSpec, feature_covariance,
};
use msp_ur3::{PlanarUr3, Ur3Plant, ur3_world_at};

use crate::error::{Result, ScenarioError};
use crate::setting::ControlSetting;
use crate::spec::{
    ErrorAxis, Fault, Inertia, Method, Placement, RunSpec, Sampler, Start, Uncertainty, Weighting,
    Workpiece,
};

/// The task of every run: preload 5 N (5.1.1), `F_d` of the setting, `F_max` 10 N.
pub fn task(setting: &ControlSetting) -> Result<TaskSpec> {
    TaskSpec::new(5.0, setting.f_desired_n, 10.0).map_err(|e| ScenarioError::Build {
        scenario: String::new(),
        index: 0,
        message: e.to_string(),
    })
}

/// The world of a run: the workpiece, the platform, the contact stiffness and step of its
/// setting, the sensors' noise, seeded by the run's seed.
pub fn world_config(spec: &RunSpec) -> WorldConfig {
    let s = ControlSetting::of_run(spec);
    let mut wc = WorldConfig {
        seed: spec.seed,
        dt_s: s.plant_step_s,
        ..WorldConfig::default()
    };
    wc.workpiece = match spec.workpiece {
        Workpiece::One => WorkpieceConfig::paper_1(),
        Workpiece::Two => WorkpieceConfig::paper_2(),
    };
    wc.contact.stiffness_n_m = s.contact_stiffness_n_m;
    wc.object.motion.axis = platform_axis(spec);
    wc.object.motion.amplitude_m = spec.amplitude_mm * 1e-3;
    wc.object.motion.frequency_hz = spec.frequency_hz;
    if spec.fault.includes(Fault::ObjectJump) {
        // Sideways in the task frame (`[depth, lateral]`) on both robots.
        wc.object.motion.jump_m = Fault::OBJECT_JUMP_M;
        wc.object.motion.jump_at_s = Fault::OBJECT_JUMP_AT_S;
        wc.object.motion.jump_duration_s = Fault::OBJECT_JUMP_DURATION_S;
    }
    wc.sensors.force_torque.rate_hz = s.ft_rate_hz;
    wc.sensors.force_torque.latency_s = s.ft_latency_s;
    wc.sensors.force_torque.noise_std_n = spec.ft_noise_n;
    wc.sensors.force_torque.bias_n = [spec.ft_bias_n; 2];
    wc.sensors.camera.noise_std_m = spec.vision_noise_mm * 1e-3;
    wc.sensors.camera.dropout_probability = spec.vision_dropout;
    if spec.camera == crate::spec::CameraKind::Depth {
        // The Kinect v2-like camera at its default pose (0.5 m from the mouth at rest, 15
        // degrees off the axis), or as far and as noisy as the spec says.
        let mouth = Vector2::from(wc.object.rim_center_m);
        let mut depth = msp_plant::DepthCameraConfig::kinect_default(mouth);
        let distance_mm = spec
            .camera_distance_mm
            .unwrap_or(crate::spec::DEFAULT_CAMERA_DISTANCE_MM);
        depth.camera_in_task =
            msp_plant::depth_camera::oblique_pose(mouth, distance_mm * 1e-3, 15f64.to_radians());
        depth.noise.sigma_at_1m_m = spec
            .depth_noise_mm
            .unwrap_or(crate::spec::DEFAULT_DEPTH_NOISE_MM)
            * 1e-3;
        wc.sensors.camera.depth = Some(depth);
    }
    if let Ok(t) = task(&s) {
        wc.task = t;
    }
    wc
}

/// The direction the platform moves along in the task frame: the platform's x axis of 5.2.1
/// read as the planar arm's base x, the insertion axis, and on the UR3 as its base frame's x,
/// the section plane's lateral axis (`msp_ur3::SectionPlane::paper`): the hole opens upwards
/// and the platform moves it sideways.
pub fn platform_axis(spec: &RunSpec) -> [f64; 2] {
    if spec.robot.is_ur3() {
        [0.0, 1.0]
    } else {
        [1.0, 0.0]
    }
}

/// Standard deviation of the shape's own uncertainty in a rigid initial belief, m: each
/// corner about its place in the shifted triangle.
pub const SHAPE_STD_M: f64 = 0.5e-3;

/// The run's initial error as a translation `[depth, lateral]`, m.
pub fn initial_shift(spec: &RunSpec) -> Vector2<f64> {
    let e = spec.initial_error_mm * 1e-3;
    match spec.error_axis {
        ErrorAxis::Depth => Vector2::new(e, 0.0),
        ErrorAxis::Lateral => Vector2::new(0.0, e),
    }
}

/// The initial belief (4): the true features (at time 0) shifted by the run's initial error.
/// Its standard deviation is the error's size (at least 1 mm): with [`Uncertainty::Rigid`]
/// as one translation of the whole triangle on both axes, plus [`SHAPE_STD_M`] per
/// coordinate for the shape; with [`Uncertainty::PerCorner`] on every coordinate alone.
pub fn initial_belief<P: PlantRobot<N>, const N: usize>(
    spec: &RunSpec,
    world: &World<P, N>,
) -> Result<FeatureBelief> {
    let shift = initial_shift(spec);
    let sigma = (spec.initial_error_mm * 1e-3).abs().max(1e-3);
    let mean = world.truth().features.translated(&shift).to_vector();
    let fail = |err: msp_types::Error| ScenarioError::Build {
        scenario: spec.scenario.clone(),
        index: spec.index,
        message: format!("initial belief: {err}"),
    };
    match spec.uncertainty {
        Uncertainty::PerCorner => {
            FeatureBelief::diagonal(mean, Vector6::repeat(sigma)).map_err(fail)
        }
        Uncertainty::Rigid => {
            FeatureBelief::new(mean, feature_covariance(&[SHAPE_STD_M; 6], &[sigma; 2]))
                .map_err(fail)
        }
    }
}

/// How far beyond the camera's occlusion distance the estimated target lies at the start
/// (with `clear_of_occlusion`), m.
pub const CLEARANCE_BEYOND_OCCLUSION_M: f64 = 0.03;

/// Where the tool tip starts, relative to the true mouth on the true axis at time 0, m: on
/// the estimated axis in front of the estimated mouth ([`Start::EstimatedAxis`]) or on the
/// true axis ([`Start::TrueAxis`]), `standoff_mm` in front, or farther when
/// `clear_of_occlusion` asks the target to lie [`CLEARANCE_BEYOND_OCCLUSION_M`] beyond the
/// camera's occlusion distance (the stand-off is then `d_v` + 30 mm less the hole's depth).
///
/// # Errors
/// When the run's workpiece is invalid.
pub fn start_offset(spec: &RunSpec) -> Result<Vector2<f64>> {
    let mut standoff = spec.standoff_mm * 1e-3;
    if spec.clear_of_occlusion {
        let wc = world_config(spec);
        let depth = msp_plant::Workpiece::new(&wc.workpiece)
            .map_err(|e| ScenarioError::Build {
                scenario: spec.scenario.clone(),
                index: spec.index,
                message: format!("workpiece: {e}"),
            })?
            .features()
            .b()[0];
        let clear = wc.sensors.camera.occlusion_distance_m + CLEARANCE_BEYOND_OCCLUSION_M - depth;
        standoff = standoff.max(clear);
    }
    let standoff = Vector2::new(-standoff, 0.0);
    Ok(match spec.start {
        Start::EstimatedAxis => standoff + initial_shift(spec),
        Start::TrueAxis => standoff,
    })
}

/// The guarded approach of a run: 100 mm/s in free space, the method's tuned approach speed
/// from a stand-off of 5 mm plus three standard deviations before the first place the tool's
/// line could meet the hole of `belief`.
///
/// # Errors
/// When the tuned speed is above the free speed or the belief is not a valid triangle.
pub fn approach(spec: &RunSpec, belief: &FeatureBelief) -> Result<GuardedApproach> {
    let config = ApproachConfig {
        contact_speed_m_s: spec.tuned().approach_speed_mm_s * 1e-3,
        ..ApproachConfig::default()
    };
    guard_depth(belief, belief.mean()[3], &config)
        .and_then(|depth| GuardedApproach::new(config, depth))
        .and_then(|mut a| {
            a.set_mouth_guard_depth(mouth_guard_depth(belief, &config)?);
            Ok(a)
        })
        .map_err(|e| ScenarioError::Build {
            scenario: spec.scenario.clone(),
            index: spec.index,
            message: format!("approach: {e}"),
        })
}

/// The MSP settings of a run: the estimator told the plant's contact compliance `1 / k` and
/// the camera's noise, the random walk of (6) set to the platform's peak speed over one
/// settling time (a shared translation, or per corner and at least the static default), the
/// placement of the corrections, the ablation switches.
pub fn msp_config(spec: &RunSpec) -> MspConfig {
    let s = ControlSetting::of_run(spec);
    let mut config = MspConfig::default();
    let peak_speed = core::f64::consts::TAU * spec.frequency_hz * spec.amplitude_mm * 1e-3;
    let walk = peak_speed * config.exploration.settle_s;
    match spec.uncertainty {
        // The platform moves the hole rigidly: one shared translation (on both axes: the
        // controller knows the platform's speed, not its direction); the corners keep the
        // static default for the shape.
        Uncertainty::Rigid => config.estimator.translation_walk_std_m = [walk; 2],
        Uncertainty::PerCorner => {
            config.estimator.random_walk_std_m =
                [walk.max(config.estimator.random_walk_std_m[0]); 6];
        }
    }
    config.placement = match spec.placement {
        Placement::Target => CorrectionPlacement::Target,
        Placement::Prior => CorrectionPlacement::Prior,
    };
    config.estimator.position.contact_offset_m = 0.0;
    config.estimator.position.contact_compliance_m_per_n = 1.0 / s.contact_stiffness_n_m;
    config.estimator.vision.sigma_v_m = (spec.vision_noise_mm * 1e-3).max(1e-4);
    config.estimator.vision.sigma = spec.vision_sigma;
    config.estimator.integration = match spec.weighting {
        Weighting::AsPrinted => Integration::Weighted,
        Weighting::Product => Integration::Product,
    };
    config.estimator.sampler.kind = match spec.sampler {
        Sampler::Hmc => SamplerKind::Hmc,
        Sampler::Exact => SamplerKind::Exact,
    };
    // The controller is told the platform's frequency and amplitude (not its phase) and fits
    // the motion online; it waits for the fit before it sets off unless `observe_motion` is
    // off.
    if spec.amplitude_mm > 0.0 {
        let platform = MotionConfig::platform(spec.frequency_hz, spec.amplitude_mm * 1e-3);
        config.motion = Some(MotionConfig {
            direction: platform_axis(spec),
            observe_max_s: if spec.observe_motion {
                platform.observe_max_s
            } else {
                0.0
            },
            ..platform
        });
    }
    // A UR3's servoj follows its command late (by its lookahead time on a ramp, half a
    // command period more for holding each target): the object's motion goes to the command
    // through the inverse of the servo's filter.
    if let Some(servo) = s.servo {
        config.servo_feedforward = Some(ServoFilter {
            gain_per_s2: servo.gain,
            lookahead_s: servo.lookahead_s,
            hold_s: servo.period_s,
        });
    }
    config.corrector.enable_mac = spec.mac;
    config.corrector.enable_itc = spec.itc;
    config
}

/// One of the compared controllers, as one type the runner can drive, on a robot `R` with
/// `N` joints (the planar arm's by default).
pub enum AnyController<R = Arm4, const N: usize = 4> {
    /// The MSP strategy (with the impedance model or without).
    Msp(Box<MspController<R, Xoshiro256PlusPlusX4, N>>),
    /// Variable impedance towards a fixed target, no perception.
    Plain(Box<CartesianController<R, N, 2>>),
    /// Spiral search.
    Spiral(Box<SpiralSearch<R, N>>),
}

impl<R: Robot<N, 2>, const N: usize> AnyController<R, N> {
    /// The Cartesian controller inside.
    pub fn cartesian(&self) -> &CartesianController<R, N, 2> {
        match self {
            AnyController::Msp(c) => c.inner(),
            AnyController::Plain(c) => c,
            AnyController::Spiral(c) => c.inner(),
        }
    }

    /// The target aimed at now: the MSP strategy's without the servo feedforward's lead
    /// ([`MspController::aimed_target`]), the Cartesian controller's moving target otherwise.
    pub fn aimed_target(&self) -> Vector2<f64> {
        match self {
            AnyController::Msp(c) => c.aimed_target(),
            _ => self.cartesian().moving_target(),
        }
    }

    /// The command position `X_c` (what the inner loop tracks).
    pub fn command_position(&self) -> Vector2<f64> {
        self.cartesian().command().x
    }

    /// The exploration log (empty without MSP).
    pub fn log(&self) -> &[ExplorationRecord] {
        match self {
            AnyController::Msp(c) => c.log(),
            _ => &[],
        }
    }

    /// The belief over the features (MSP only).
    pub fn belief(&self) -> Option<&FeatureBelief> {
        match self {
            AnyController::Msp(c) => Some(c.belief()),
            _ => None,
        }
    }

    /// Safety retreats (MSP only; 0 otherwise).
    pub fn retreats(&self) -> u64 {
        match self {
            AnyController::Msp(c) => c.retreats(),
            _ => 0,
        }
    }
}

impl<R: Robot<N, 2>, const N: usize> Controller<N, 2> for AnyController<R, N> {
    type Error = ControlError;

    fn period_s(&self) -> f64 {
        self.cartesian().period_s()
    }

    fn step(
        &mut self,
        frame: &SensorFrame<N, 2>,
    ) -> core::result::Result<Command<N, 2>, Self::Error> {
        match self {
            AnyController::Msp(c) => c.step(frame),
            AnyController::Plain(c) => c.step(frame),
            AnyController::Spiral(c) => c.step(frame),
        }
    }

    fn decision(&self) -> Option<Decision> {
        match self {
            AnyController::Msp(c) => c.decision(),
            AnyController::Plain(c) => c.decision(),
            AnyController::Spiral(c) => c.decision(),
        }
    }
}

/// What the world runs: the controller itself (its sliding mode inside, at its period, or
/// its `X_c` straight to a robot's own servo), or the controller sending `X_c` at the robot's
/// period to a [`SlidingDrive`] at the drive's.
pub enum RunController<R = Arm4, const N: usize = 4> {
    /// The controller itself.
    Direct(AnyController<R, N>),
    /// The controller's command positions through the drive.
    Driven(Box<SlidingDrive<R, AnyController<R, N>, N, 2>>),
}

impl<R: Robot<N, 2>, const N: usize> RunController<R, N> {
    /// The controller that plans (the MSP strategy or a baseline).
    pub fn outer(&self) -> &AnyController<R, N> {
        match self {
            RunController::Direct(c) => c,
            RunController::Driven(d) => d.outer(),
        }
    }
}

impl<R: Robot<N, 2>, const N: usize> Controller<N, 2> for RunController<R, N> {
    type Error = ControlError;

    fn step(
        &mut self,
        frame: &SensorFrame<N, 2>,
    ) -> core::result::Result<Command<N, 2>, Self::Error> {
        match self {
            RunController::Direct(c) => c.step(frame),
            RunController::Driven(d) => d.step(frame),
        }
    }

    fn period_s(&self) -> f64 {
        match self {
            RunController::Direct(c) => c.period_s(),
            RunController::Driven(d) => d.period_s(),
        }
    }

    fn decision(&self) -> Option<Decision> {
        match self {
            RunController::Direct(c) => c.decision(),
            RunController::Driven(d) => d.decision(),
        }
    }
}

fn build_error(spec: &RunSpec, what: &str, e: &dyn std::fmt::Display) -> ScenarioError {
    ScenarioError::Build {
        scenario: spec.scenario.clone(),
        index: spec.index,
        message: format!("{what}: {e}"),
    }
}

/// The world and the controller of a run on the planar arm.
///
/// # Errors
/// [`ScenarioError::Invalid`] for an invalid spec or one that names a UR3 ([`build_ur3`]),
/// [`ScenarioError::Build`] when the plant or a controller rejects its config.
pub fn build(spec: &RunSpec) -> Result<(World<Arm4, 4>, RunController)> {
    spec.validate()?;
    if spec.robot.is_ur3() {
        return Err(ScenarioError::Invalid {
            scenario: spec.scenario.clone(),
            field: "robot",
            value: format!("{:?}", spec.robot),
            rule: "the planar arm here; a UR3 run is built by build_ur3",
        });
    }
    let s = ControlSetting::of_run(spec);
    let world = planar_world_at(&world_config(spec), start_offset(spec)?)
        .map_err(|e| build_error(spec, "world", &e))?;
    let q0 = world.frame().q;
    let (inertia, model) = match spec.inertia {
        Inertia::Model => (
            NominalInertia::Model,
            model_arm(world.robot()).map_err(|e| build_error(spec, "arm model", &e))?,
        ),
        Inertia::Paper => (NominalInertia::Constant, world.robot().clone()),
    };
    let sliding = SlidingMode::new(SlidingModeGains::paper().with_lambda(s.lambda), s.m_bar, q0)
        .map_err(|e| build_error(spec, "sliding mode", &e))?
        .with_inertia(inertia);
    let inner = if s.drive_period_s.is_some() {
        InnerLoop::PositionServo
    } else {
        InnerLoop::SlidingMode(sliding.clone())
    };
    let controller = controller(spec, &world, model.clone(), &inner)?;
    let controller = match s.drive_period_s {
        None => RunController::Direct(controller),
        Some(period) => RunController::Driven(Box::new(
            SlidingDrive::new(model, sliding, controller, period)
                .map_err(|e| build_error(spec, "drive", &e))?,
        )),
    };
    Ok((world, controller))
}

/// The mass error of the controller's model of the planar arm: its links this much heavier
/// than the plant's.
pub const MODEL_MASS_ERROR: f64 = 0.10;
/// The inertia error of the controller's model: its links' own inertias this much lighter.
pub const MODEL_INERTIA_ERROR: f64 = 0.10;

/// The controller's model of the planar arm `plant`: the same kinematics (a controller knows
/// its arm's geometry), the link masses [`MODEL_MASS_ERROR`] heavier and their inertias
/// [`MODEL_INERTIA_ERROR`] lighter, so the inner loop's `M(q)` ([`Inertia::Model`]) is a
/// description's, never the plant's own.
///
/// # Errors
/// The arm's error if the perturbed arm is rejected (it never is for a valid plant).
pub fn model_arm(plant: &Arm4) -> core::result::Result<Arm4, msp_plant::PlantError> {
    let mut c = msp_plant::ArmConfig::from(plant.clone());
    for l in &mut c.links {
        l.mass_kg *= 1.0 + MODEL_MASS_ERROR;
        l.inertia_kg_m2 *= 1.0 - MODEL_INERTIA_ERROR;
    }
    Arm4::try_from(c)
}

/// The world and the controller of a run on a UR3 ([`crate::spec::RobotKind`]): the UR3 of
/// the paper's setting (`msp_ur3::PlanarUr3::paper`) with its servoj at the robot's period
/// in msp-plant's world; the controller sends `X_c` to it.
///
/// # Errors
/// [`ScenarioError::Invalid`] for an invalid spec or one on the planar arm,
/// [`ScenarioError::Build`] when the plant or a controller rejects its config.
pub fn build_ur3(spec: &RunSpec) -> Result<(World<Ur3Plant, 6>, RunController<PlanarUr3, 6>)> {
    spec.validate()?;
    let s = ControlSetting::of_run(spec);
    let Some(servo) = s.servo else {
        return Err(ScenarioError::Invalid {
            scenario: spec.scenario.clone(),
            field: "robot",
            value: format!("{:?}", spec.robot),
            rule: "a UR3 here; a planar run is built by build",
        });
    };
    let world = ur3_world_at(
        &world_config(spec),
        PlanarUr3::paper(),
        servo,
        start_offset(spec)?,
    )
    .map_err(|e| build_error(spec, "world", &e))?;
    let arm = *world.robot().arm();
    let controller = controller(spec, &world, arm, &InnerLoop::PositionServo)?;
    world
        .robot()
        .servo()
        .check_command_period(controller.period_s())
        .map_err(|e| build_error(spec, "controller period", &e))?;
    Ok((world, RunController::Direct(controller)))
}

/// The run's controller on `robot` (the kinematics it is handed) in `world` at its start,
/// each Cartesian controller on a copy of `inner`.
fn controller<P: PlantRobot<N>, R: Robot<N, 2> + Clone, const N: usize>(
    spec: &RunSpec,
    world: &World<P, N>,
    robot: R,
    inner: &InnerLoop<N, 2>,
) -> Result<AnyController<R, N>> {
    let fail = |what: &str, e: &dyn std::fmt::Display| build_error(spec, what, e);
    let s = ControlSetting::of_run(spec);
    let dt = s.control_period_s;
    let tuned = spec.tuned();
    let max_speed = tuned.approach_speed_mm_s * 1e-3;
    let task = task(&s)?;
    let initial = initial_belief(spec, world)?;
    let guarded = approach(spec, &initial)?;
    let x0 = world.frame().x_end;
    let impedance = || {
        PliabilityModel::new(s.impedance, s.reference_omega, dt, x0)
            .and_then(|m| m.with_max_speed(max_speed))
    };
    let f_desired = Vector2::new(-s.f_desired_n, 0.0);
    let cartesian = |compliance: Compliance<2>, target: Vector2<f64>, f_d: Vector2<f64>| {
        CartesianController::new(robot.clone(), compliance, inner.clone(), target, f_d)
    };
    Ok(match spec.method {
        Method::MspImpedance | Method::MspRigid => {
            let compliance = if spec.method == Method::MspImpedance {
                Compliance::Impedance(impedance().map_err(|e| fail("impedance", &e))?)
            } else {
                Compliance::Rigid(
                    ReferenceFilter::new(s.reference_omega, dt, x0)
                        .and_then(|f| f.with_max_speed(max_speed))
                        .map_err(|e| fail("reference filter", &e))?,
                )
            };
            let inner = cartesian(compliance, x0, Vector2::zeros())
                .map_err(|e| fail("controller", &e))?
                .with_approach(guarded);
            // The world draws its sensor noise from ChaCha8 on the run's seed; the particles
            // from four xoshiro256++ streams on it (seeded through SplitMix64): another
            // generator, so the two never read the same numbers, and a block of its words
            // costs a vector step per four.
            let rng = Xoshiro256PlusPlusX4::seed_from_u64(spec.seed);
            let msp = MspController::new(inner, msp_config(spec), task, initial, rng)
                .map_err(|e| fail("msp", &e))?;
            AnyController::Msp(Box::new(msp))
        }
        Method::VariableImpedance => {
            let model = VariableImpedance::new(
                s.impedance,
                VariableImpedanceParams {
                    adaptation_rate_per_s: tuned.vi_rate_per_s,
                    ..VariableImpedanceParams::default()
                },
                s.reference_omega,
                dt,
                x0,
            )
            .and_then(|m| m.with_max_speed(max_speed))
            .map_err(|e| fail("variable impedance", &e))?;
            // Towards the initial estimate of the target: no perception updates it.
            let target = Vector2::new(initial.mean()[2], initial.mean()[3]);
            let c = cartesian(Compliance::Variable(model), target, f_desired)
                .map_err(|e| fail("controller", &e))?
                .with_approach(guarded);
            AnyController::Plain(Box::new(c))
        }
        Method::Spiral => {
            let model = impedance().map_err(|e| fail("impedance", &e))?;
            // The search starts on the lateral line of the initial estimate of the hole.
            let start = Vector2::new(x0[0], initial.mean()[3]);
            let inner = cartesian(Compliance::Impedance(model), start, f_desired)
                .map_err(|e| fail("controller", &e))?
                .with_approach(guarded);
            let params = SpiralParams {
                pitch_m: tuned.spiral_pitch_mm * 1e-3,
                approach_speed_m_s: max_speed,
                ..SpiralParams::default()
            };
            let c = SpiralSearch::new(inner, params, task).map_err(|e| fail("spiral", &e))?;
            AnyController::Spiral(Box::new(c))
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use msp_types::Dynamics as _;
    use nalgebra::Vector4;

    #[test]
    fn the_arm_model_has_the_plants_kinematics_and_other_masses() {
        let plant = Arm4::default();
        let model = model_arm(&plant).unwrap();
        let q = Vector4::new(-0.6, 1.5, -1.1, 0.2);
        assert_eq!(model.end_position(&q), plant.end_position(&q));
        assert_eq!(model.jacobian(&q), plant.jacobian(&q));
        let (mp, mm) = (plant.mass_matrix(&q), model.mass_matrix(&q));
        // Heavier links, lighter own inertias: every entry off, none by more than 10 %.
        for (p, m) in mp.iter().zip(mm.iter()) {
            assert!(*m != *p && ((m - p) / p).abs() <= 0.1 + 1e-12, "{p} {m}");
        }
    }

    #[test]
    fn the_inertia_of_a_run_chooses_the_inner_loops_m_bar() {
        let model = RunSpec::default();
        assert_eq!(model.inertia, Inertia::Model);
        let paper = RunSpec {
            inertia: Inertia::Paper,
            ..RunSpec::default()
        };
        for (spec, expected) in [
            (paper, NominalInertia::Constant),
            (model, NominalInertia::Model),
        ] {
            let (_, c) = build(&spec).unwrap();
            let RunController::Direct(AnyController::Msp(m)) = c else {
                panic!("the default run is MSP, direct")
            };
            let InnerLoop::SlidingMode(s) = m.inner().inner_loop() else {
                panic!("the scaled setting's inner loop is the sliding mode")
            };
            assert_eq!(s.inertia(), expected);
        }
    }
}
