//! One run, fully resolved: which controller, in which world, from which seed.
//!
//! A [`RunSpec`] is what a scenario file expands to (one per seed and grid point) and what
//! every line of `runs.jsonl` carries, so a run can be repeated from its line alone.

pub use msp_estimate::VisionSigma;
use serde::{Deserialize, Serialize};

use crate::error::{Result, ScenarioError};

/// The study of the paper a run belongs to (the report groups by it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Study {
    /// 5.1: a static object from initial target errors of -0.8 to 10 mm (Figs. 9-14).
    Simulation,
    /// 5.2: workpieces 1 and 2 on the moving platform (Figs. 18-19).
    Dynamic,
    /// 5.2.3, Fig. 20: MSP + impedance against the baselines.
    Comparison,
    /// 5.1.2's claim that MAC and ITC improve accuracy, and the estimator variants.
    Ablation,
    /// Beyond the paper: larger errors, faster platforms, noisier sensors.
    Stress,
    /// The tuning of each method's one parameter, on seeds apart from every other study's.
    Tuning,
    /// 5.2 on the simulated UR3: workpieces 1 and 2 at the four platform conditions of
    /// Fig. 19, the decisions of Fig. 18.
    Ur3Dynamic,
    /// 5.2.3, Fig. 20, on the simulated UR3.
    Ur3Comparison,
}

impl Study {
    /// Every study, in report order.
    pub const ALL: [Study; 8] = [
        Study::Tuning,
        Study::Simulation,
        Study::Dynamic,
        Study::Comparison,
        Study::Ur3Dynamic,
        Study::Ur3Comparison,
        Study::Ablation,
        Study::Stress,
    ];

    /// The heading the report gives the study.
    pub fn title(self) -> &'static str {
        match self {
            Study::Simulation => "Simulation study (5.1): static object, initial target errors",
            Study::Dynamic => "Dynamic effects (5.2): moving platform, workpieces 1 and 2",
            Study::Comparison => "Method comparison (5.2.3, Fig. 20)",
            Study::Ablation => "Ablations and variants (5.1.2)",
            Study::Stress => "Stress band (beyond the paper)",
            Study::Tuning => "Tuning of each method (tuning seeds)",
            Study::Ur3Dynamic => {
                "The UR3 (5.2) in simulation: servoj at its period, workpieces 1 and 2, the \
                 conditions of Fig. 19"
            }
            Study::Ur3Comparison => "Method comparison on the UR3 (Fig. 20) in simulation",
        }
    }
}

/// The controller of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The MSP strategy with the pliability model of (61) (the paper's method).
    MspImpedance,
    /// Baseline 1 of Fig. 20: the MSP strategy without the impedance model (`X_c = X_e`).
    MspRigid,
    /// Baseline 2 of Fig. 20: variable impedance (Duan et al. 2018) towards the initial
    /// estimate, without MSP.
    VariableImpedance,
    /// Baseline 3 (not in the paper): spiral search with force-threshold hole detection.
    Spiral,
}

impl Method {
    /// Every method, in the order of Fig. 20 (the paper's method first).
    pub const ALL: [Method; 4] = [
        Method::MspImpedance,
        Method::MspRigid,
        Method::VariableImpedance,
        Method::Spiral,
    ];

    /// Its label in the report.
    pub fn label(self) -> &'static str {
        match self {
            Method::MspImpedance => "MSP + impedance",
            Method::MspRigid => "MSP without impedance",
            Method::VariableImpedance => "variable impedance without MSP",
            Method::Spiral => "spiral search",
        }
    }

    /// The parameter the tuning study varies for this method (see [`Tuned`]).
    pub fn knob(self) -> &'static str {
        match self {
            Method::MspImpedance | Method::MspRigid => "approach_speed_mm_s",
            Method::VariableImpedance => "vi_rate_per_s",
            Method::Spiral => "spiral_pitch_mm",
        }
    }

    /// The method's tuned parameters: the values the tuning study (`tune-*` scenarios of
    /// the default matrix) chose by the rule of [`crate::report`], and the defaults every
    /// other study runs.
    pub fn tuned(self) -> Tuned {
        // Untuned parameters (not the method's knob) keep their defaults: 30 mm/s, 10 1/s,
        // 1 mm.
        let defaults = Tuned {
            approach_speed_mm_s: 30.0,
            vi_rate_per_s: 10.0,
            spiral_pitch_mm: 1.0,
        };
        match self {
            Method::MspImpedance => Tuned {
                approach_speed_mm_s: 60.0,
                ..defaults
            },
            // 60 since the exact sampler became the default (2026-12-24; 30 with HMC): no
            // speed succeeds, and the rule's next criterion, the seated runs, is 4 of 16 at 60
            // against 3 at 30 and 45.
            Method::MspRigid => Tuned {
                approach_speed_mm_s: 60.0,
                ..defaults
            },
            Method::VariableImpedance => Tuned {
                vi_rate_per_s: 100.0,
                ..defaults
            },
            Method::Spiral => Tuned {
                spiral_pitch_mm: 0.5,
                ..defaults
            },
        }
    }

    /// Whether the method runs the MSP strategy (and so estimates and decides).
    pub fn uses_msp(self) -> bool {
        matches!(self, Method::MspImpedance | Method::MspRigid)
    }
}

/// The tunable parameters of the methods (each method's own is its [`Method::knob`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Tuned {
    /// Largest speed of the smoothed reference (the approach), mm/s; the spiral's approach
    /// speed too.
    pub approach_speed_mm_s: f64,
    /// Adaptation rate `sigma / T` of the variable impedance (Duan et al. 2018), 1/s.
    pub vi_rate_per_s: f64,
    /// Radial growth of the spiral per revolution, mm.
    pub spiral_pitch_mm: f64,
}

impl Tuned {
    /// The value of `knob` (one of [`Method::knob`]'s names).
    pub fn get(&self, knob: &str) -> Option<f64> {
        match knob {
            "approach_speed_mm_s" => Some(self.approach_speed_mm_s),
            "vi_rate_per_s" => Some(self.vi_rate_per_s),
            "spiral_pitch_mm" => Some(self.spiral_pitch_mm),
            _ => None,
        }
    }
}

/// The control and plant setting: the paper's own numbers, or the scaled setting the bulk of
/// the matrix runs (see [`crate::setting`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Setting {
    /// The experiment impedance of 5.2.1 with `lambda` scaled to 2000, 2 us steps, a
    /// 1e5 N/m contact.
    Scaled,
    /// The simulation values of 5.1.1: `M_d = 1e-7`, `B_d = 5.05`, `K_d = 1500`,
    /// `lambda = 50000`, at a 1 us step.
    Paper,
    /// The paper's `lambda = 50000` (67) with the experiment impedance, at a 1 us step.
    PaperLambda,
}

/// The robot of a run.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum RobotKind {
    /// The planar 4-DOF arm of the paper's simulation, torque-controlled.
    #[default]
    Planar,
    /// The CB3 UR3 of the paper's experiments (5.2), its servoj commanded every 8 ms.
    Ur3Cb3,
    /// A UR3e, its servoj commanded every 2 ms.
    Ur3e,
}

impl RobotKind {
    /// Whether this is a UR3 (with its own servo).
    pub fn is_ur3(self) -> bool {
        self != RobotKind::Planar
    }
}

/// Which workpiece of 5.2.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum Workpiece {
    /// Workpiece 1 (the simulation's hole too).
    One,
    /// Workpiece 2.
    Two,
}

impl TryFrom<u8> for Workpiece {
    type Error = String;
    fn try_from(v: u8) -> core::result::Result<Self, String> {
        match v {
            1 => Ok(Workpiece::One),
            2 => Ok(Workpiece::Two),
            _ => Err(format!("workpiece must be 1 or 2, got {v}")),
        }
    }
}

impl From<Workpiece> for u8 {
    fn from(w: Workpiece) -> u8 {
        match w {
            Workpiece::One => 1,
            Workpiece::Two => 2,
        }
    }
}

/// The axis the initial target error lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorAxis {
    /// Across the hole (base y).
    Lateral,
    /// Along the insertion axis (base x, the platform's axis of 5.2.1).
    Depth,
}

/// The estimator's weighting (11).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Weighting {
    /// (11) as printed.
    AsPrinted,
    /// The plain Bayesian product.
    Product,
}

/// A sensor fault injected between the plant and the controller (before the safety layer),
/// the fault rows of the matrix: what the controller's frames carry during the fault, the
/// plant itself untouched.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Fault {
    /// No fault.
    #[default]
    None,
    /// One frame at 1.2 s with 60 N more on the insertion axis (inside the sensor's range).
    FtSpike,
    /// From 1.0 s on, 0.8 N more on both axes (a bias step after the tare).
    FtBiasStep,
    /// From 1.2 s for 50 ms the F/T reading frozen at its last value (a stalled stream).
    FtDropout,
    /// One frame at 1.2 s with a NaN joint reading.
    NanReading,
    /// From 0.1 s to 0.3 s the camera sees the hole 20 mm off (a wrong hole pose).
    VisionOutlier,
    /// From 1.2 s for 10 ms each joint reading off by up to 2 mrad (an encoder burst).
    EncoderBurst,
    /// From 1.0 s on, the F/T readings arrive 5 ms later than before (a latency step: a
    /// congested bus or a slower filter).
    LatencyStep,
    /// At 1.25 s the object jumps 3 mm sideways within 10 ms (a knock of the platform): a
    /// fault of the world, not of a sensor, so it may cause a force peak no controller
    /// prevents.
    ObjectJump,
    /// Every fault above in one run.
    All,
}

impl Fault {
    /// Every fault, [`Fault::None`] first.
    pub const ALL: [Fault; 10] = [
        Fault::None,
        Fault::FtSpike,
        Fault::FtBiasStep,
        Fault::FtDropout,
        Fault::NanReading,
        Fault::VisionOutlier,
        Fault::EncoderBurst,
        Fault::LatencyStep,
        Fault::ObjectJump,
        Fault::All,
    ];

    /// The extra F/T latency of [`Fault::LatencyStep`], s.
    pub const LATENCY_STEP_S: f64 = 5e-3;
    /// When [`Fault::LatencyStep`] starts, s.
    pub const LATENCY_STEP_AT_S: f64 = 1.0;
    /// The jump of [`Fault::ObjectJump`], m (sideways, across the hole's axis).
    pub const OBJECT_JUMP_M: [f64; 2] = [0.0, 3e-3];
    /// When [`Fault::ObjectJump`] starts, s.
    pub const OBJECT_JUMP_AT_S: f64 = 1.25;
    /// How long [`Fault::ObjectJump`] takes, s.
    pub const OBJECT_JUMP_DURATION_S: f64 = 0.01;

    /// Its name as written in a scenario file.
    pub fn label(self) -> &'static str {
        match self {
            Fault::None => "none",
            Fault::FtSpike => "ft_spike",
            Fault::FtBiasStep => "ft_bias_step",
            Fault::FtDropout => "ft_dropout",
            Fault::NanReading => "nan_reading",
            Fault::VisionOutlier => "vision_outlier",
            Fault::EncoderBurst => "encoder_burst",
            Fault::LatencyStep => "latency_step",
            Fault::ObjectJump => "object_jump",
            Fault::All => "all",
        }
    }

    /// Whether this fault is (or includes) `kind`.
    pub fn includes(self, kind: Fault) -> bool {
        self == kind || (self == Fault::All && kind != Fault::None)
    }
}

/// The estimator's particle sampler.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sampler {
    /// Hybrid Monte Carlo (the paper's).
    Hmc,
    /// Exact Gaussian draws by Cholesky (the default: independent draws of the Gaussian (6)).
    Exact,
}

/// Where the corrections (16)-(45) act (see `msp_control::CorrectionPlacement`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Placement {
    /// On the commanded target only; the filter keeps its own prior (the default).
    #[default]
    Target,
    /// As printed (44): the corrected features are also the next prior.
    Prior,
}

/// How the uncertainty of the hole's pose is modelled: the initial belief (4) and the random
/// walk (6).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Uncertainty {
    /// One translation of the whole triangle (the initial error and the platform's motion
    /// are rigid), plus a smaller uncertainty of the shape itself (the default).
    #[default]
    Rigid,
    /// Every corner on its own, as (6) is printed: the initial belief and the walk
    /// independent per coordinate.
    PerCorner,
}

/// Where the planar arm's inner loop takes its nominal inertia `M-bar` from (66).
///
/// The practice of a torque-controlled arm is the model, and it is the default; (69) as
/// printed runs beside it as measured rows (`docs/equations.md`, (69)): its constant leaves
/// the sliding mode's gains anywhere from 0.7 to 200 over the planar arm's postures, which
/// flings the joints at the start of a workpiece-2 run and lets a sensor bias make the loop
/// run away.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Inertia {
    /// The constant `M-bar` of (69) as printed (a measured row beside the default: on the
    /// planar arm its task gains reach 11 and its null-space gains 200, so the start of a
    /// workpiece-2 run flings the joints at up to 285 rad/s, and a sensor bias can make the
    /// loop run away; `docs/equations.md` under (69)).
    Paper,
    /// The controller's model of the arm, `M(q)` at each step, with its masses 10 % heavier
    /// and its link inertias 10 % lighter than the plant's
    /// (`msp_control::NominalInertia::Model`): the default, as on a torque-controlled arm.
    #[default]
    Model,
}

/// The depth camera's distance from the mouth at rest when a spec gives none, mm.
pub const DEFAULT_CAMERA_DISTANCE_MM: f64 = 500.0;
/// The depth camera's depth noise at 1 m when a spec gives none, mm (Kinect v2-like).
pub const DEFAULT_DEPTH_NOISE_MM: f64 = 1.5;

/// The world's camera.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum CameraKind {
    /// The features plus Gaussian noise of (2), occluded within `d_v` of (10): the paper's
    /// camera model, the default.
    #[default]
    Features,
    /// A rendered depth camera (msp-plant's Kinect v2-like model at its default oblique
    /// pose) whose features msp-vision fits from each image, the tool masked where the
    /// encoders put it; the hole seen or not as the image says.
    Depth,
}

/// Where the tool starts.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
#[serde(rename_all = "snake_case")]
pub enum Start {
    /// On the axis of the hole the initial belief says, `standoff_mm` in front of its mouth
    /// (the default: the tool goes where the estimate says, as on a real cell).
    #[default]
    EstimatedAxis,
    /// On the true axis, `standoff_mm` in front of the true mouth (only the belief is off).
    TrueAxis,
}

/// One run, fully resolved.
///
/// Deserialisation validates it ([`RunSpec::validate`]): a spec read back from `runs.jsonl`
/// (`cargo xtask merge`) with a value out of range, or an unknown field, is an error naming
/// the field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawRunSpec")]
pub struct RunSpec {
    /// Name of the scenario the run belongs to.
    pub scenario: String,
    /// The study it belongs to.
    pub study: Study,
    /// Index of the run within its scenario (0-based).
    pub index: u32,
    /// Which seed of its grid point the run is (0-based; replica 0 keeps a trace for plots).
    pub replica: u32,
    /// Seed of the world and the controller.
    pub seed: u64,
    /// The controller.
    pub method: Method,
    /// The control and plant setting.
    pub setting: Setting,
    /// The robot (the planar arm unless a UR3 is named).
    #[serde(default, skip_serializing_if = "is_planar")]
    pub robot: RobotKind,
    /// The workpiece.
    pub workpiece: Workpiece,
    /// Initial error of the target (all three vertices shifted), mm.
    pub initial_error_mm: f64,
    /// The axis of the initial error.
    pub error_axis: ErrorAxis,
    /// Platform amplitude `A`, mm (0: static).
    pub amplitude_mm: f64,
    /// Platform frequency `f`, Hz.
    pub frequency_hz: f64,
    /// Longest simulated time, s.
    pub duration_s: f64,
    /// Tool tip in front of the hole mouth at the start, mm (at least; see
    /// `clear_of_occlusion`).
    pub standoff_mm: f64,
    /// The start moves back along the axis until the estimated target lies 30 mm beyond the
    /// camera's occlusion distance `d_v`, so the camera sees the hole before the tool comes
    /// near it (a shallow hole needs a longer stand-off than a deep one); `false` keeps
    /// `standoff_mm` as it is (a start inside `d_v`).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub clear_of_occlusion: bool,
    /// Where the tool starts.
    #[serde(default)]
    pub start: Start,
    /// Where the corrections act.
    #[serde(default)]
    pub placement: Placement,
    /// How the hole's uncertainty is modelled.
    #[serde(default)]
    pub uncertainty: Uncertainty,
    /// On a moving platform, the tool waits where it starts, moving with the object, until
    /// the fitted motion is known before it sets off (`msp_control::MotionConfig::
    /// converged_speed_std_m_s`; the default); `false` sets off at once, as the paper's robot
    /// does.
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub observe_motion: bool,
    /// A sensor fault injected into the controller's frames ([`Fault`]; none by default).
    #[serde(default, skip_serializing_if = "is_no_fault")]
    pub fault: Fault,
    /// The planar arm's nominal inertia in its inner loop ([`Inertia`]; the arm model's
    /// `M(q)` by default; the UR3 runs its own servo).
    #[serde(default, skip_serializing_if = "is_model_inertia")]
    pub inertia: Inertia,
    /// The world's camera ([`CameraKind`]; the feature-plus-noise model by default).
    #[serde(default, skip_serializing_if = "is_feature_camera")]
    pub camera: CameraKind,
    /// The depth camera's distance from the mouth at rest, mm (`camera = "depth"` only;
    /// [`DEFAULT_CAMERA_DISTANCE_MM`] otherwise), at the default pose's 15 degrees off the axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub camera_distance_mm: Option<f64>,
    /// The depth camera's depth noise at 1 m, mm, growing with the square of the depth
    /// (`camera = "depth"` only; the Kinect v2-like [`DEFAULT_DEPTH_NOISE_MM`] otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depth_noise_mm: Option<f64>,
    /// Where the vision likelihood's `Sigma` of (10) comes from: the image's covariance when
    /// the reading carries one (the depth camera's fit; the default) or the constant
    /// `sigma_v` of the paper.
    #[serde(default, skip_serializing_if = "is_image_sigma")]
    pub vision_sigma: VisionSigma,
    /// Memory adjustment (16)-(35) on.
    pub mac: bool,
    /// Inertia thinking (36)-(45) on.
    pub itc: bool,
    /// The weighting (11).
    pub weighting: Weighting,
    /// The sampler.
    pub sampler: Sampler,
    /// Camera noise `omega_e`, mm per coordinate.
    pub vision_noise_mm: f64,
    /// Probability that a camera frame is lost.
    pub vision_dropout: f64,
    /// F/T sensor noise, N.
    pub ft_noise_n: f64,
    /// F/T sensor bias on each axis, N.
    pub ft_bias_n: f64,
    /// Override of the method's tuned approach speed, mm/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub approach_speed_mm_s: Option<f64>,
    /// Override of the tuned variable-impedance adaptation rate, 1/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vi_rate_per_s: Option<f64>,
    /// Override of the tuned spiral pitch, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spiral_pitch_mm: Option<f64>,
    /// Override of the setting's command period (the MSP strategy, the pliability model and
    /// `X_c`), ms: 1 for a torque-controlled arm, 2 for a UR e-Series, 8 for a CB3.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub control_period_ms: Option<f64>,
    /// Override of the setting's contact stiffness, N/m (it must lie inside the stable region
    /// of the force loop at the control period).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub contact_stiffness_n_m: Option<f64>,
    /// Override of the F/T sensor's rate, Hz (the setting's otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ft_rate_hz: Option<f64>,
    /// Override of the F/T sensor's latency, ms (the setting's otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ft_latency_ms: Option<f64>,
    /// Override of the setting's impedance inertia `M_d` of (61) on both axes, kg (the sweep
    /// of `M_d` against `lambda` that explains 5.1.1's values).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impedance_m_d: Option<f64>,
    /// Override of the impedance damping `B_d` of (61), N s/m: the insertion axis's (and the
    /// UR3's lateral axis's; the planar arm's lateral axis takes it times
    /// `setting::PLANAR_LATERAL_DAMPING_FACTOR`) (the
    /// setting's otherwise: at a sensor's or robot's period, the damping designed for its
    /// delay).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub impedance_b_d: Option<f64>,
    /// Override of the setting's sliding-mode `lambda` of (64), 1/s (`lambda T` at the
    /// setting's sliding-mode period must stay at most 0.1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lambda: Option<f64>,
    /// The plant step is the setting's divided by this (1: the setting's own; 2 for the
    /// convergence study of `docs/performance.md`).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub plant_step_divisor: u32,
}

/// The wire form of a [`RunSpec`], before validation (the same fields and defaults).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRunSpec {
    scenario: String,
    study: Study,
    index: u32,
    replica: u32,
    seed: u64,
    method: Method,
    setting: Setting,
    #[serde(default)]
    robot: RobotKind,
    workpiece: Workpiece,
    initial_error_mm: f64,
    error_axis: ErrorAxis,
    amplitude_mm: f64,
    frequency_hz: f64,
    duration_s: f64,
    standoff_mm: f64,
    #[serde(default = "yes")]
    clear_of_occlusion: bool,
    #[serde(default)]
    start: Start,
    #[serde(default)]
    placement: Placement,
    #[serde(default)]
    uncertainty: Uncertainty,
    #[serde(default = "yes")]
    observe_motion: bool,
    #[serde(default)]
    fault: Fault,
    #[serde(default)]
    inertia: Inertia,
    #[serde(default)]
    camera: CameraKind,
    #[serde(default)]
    camera_distance_mm: Option<f64>,
    #[serde(default)]
    depth_noise_mm: Option<f64>,
    #[serde(default)]
    vision_sigma: VisionSigma,
    mac: bool,
    itc: bool,
    weighting: Weighting,
    sampler: Sampler,
    vision_noise_mm: f64,
    vision_dropout: f64,
    ft_noise_n: f64,
    ft_bias_n: f64,
    #[serde(default)]
    approach_speed_mm_s: Option<f64>,
    #[serde(default)]
    vi_rate_per_s: Option<f64>,
    #[serde(default)]
    spiral_pitch_mm: Option<f64>,
    #[serde(default)]
    control_period_ms: Option<f64>,
    #[serde(default)]
    contact_stiffness_n_m: Option<f64>,
    #[serde(default)]
    ft_rate_hz: Option<f64>,
    #[serde(default)]
    ft_latency_ms: Option<f64>,
    #[serde(default)]
    impedance_m_d: Option<f64>,
    #[serde(default)]
    impedance_b_d: Option<f64>,
    #[serde(default)]
    lambda: Option<f64>,
    #[serde(default = "one")]
    plant_step_divisor: u32,
}

impl TryFrom<RawRunSpec> for RunSpec {
    type Error = ScenarioError;
    fn try_from(r: RawRunSpec) -> Result<Self> {
        let spec = RunSpec {
            scenario: r.scenario,
            study: r.study,
            index: r.index,
            replica: r.replica,
            seed: r.seed,
            method: r.method,
            setting: r.setting,
            robot: r.robot,
            workpiece: r.workpiece,
            initial_error_mm: r.initial_error_mm,
            error_axis: r.error_axis,
            amplitude_mm: r.amplitude_mm,
            frequency_hz: r.frequency_hz,
            duration_s: r.duration_s,
            standoff_mm: r.standoff_mm,
            clear_of_occlusion: r.clear_of_occlusion,
            start: r.start,
            placement: r.placement,
            uncertainty: r.uncertainty,
            observe_motion: r.observe_motion,
            inertia: r.inertia,
            camera: r.camera,
            camera_distance_mm: r.camera_distance_mm,
            depth_noise_mm: r.depth_noise_mm,
            vision_sigma: r.vision_sigma,
            fault: r.fault,
            mac: r.mac,
            itc: r.itc,
            weighting: r.weighting,
            sampler: r.sampler,
            vision_noise_mm: r.vision_noise_mm,
            vision_dropout: r.vision_dropout,
            ft_noise_n: r.ft_noise_n,
            ft_bias_n: r.ft_bias_n,
            approach_speed_mm_s: r.approach_speed_mm_s,
            vi_rate_per_s: r.vi_rate_per_s,
            spiral_pitch_mm: r.spiral_pitch_mm,
            control_period_ms: r.control_period_ms,
            contact_stiffness_n_m: r.contact_stiffness_n_m,
            ft_rate_hz: r.ft_rate_hz,
            ft_latency_ms: r.ft_latency_ms,
            impedance_m_d: r.impedance_m_d,
            impedance_b_d: r.impedance_b_d,
            lambda: r.lambda,
            plant_step_divisor: r.plant_step_divisor,
        };
        spec.validate()?;
        Ok(spec)
    }
}

fn one() -> u32 {
    1
}

fn is_model_inertia(i: &Inertia) -> bool {
    *i == Inertia::Model
}

fn is_feature_camera(c: &CameraKind) -> bool {
    *c == CameraKind::Features
}

fn is_image_sigma(s: &VisionSigma) -> bool {
    *s == VisionSigma::Image
}

fn is_no_fault(f: &Fault) -> bool {
    *f == Fault::None
}

fn yes() -> bool {
    true
}

fn is_true(v: &bool) -> bool {
    *v
}

fn is_one(v: &u32) -> bool {
    *v == 1
}

fn is_planar(r: &RobotKind) -> bool {
    *r == RobotKind::Planar
}

impl Default for RunSpec {
    /// MSP + impedance in the scaled setting on workpiece 1, a 3 mm lateral error, static,
    /// 5 s at most, starting on the estimated axis 50 mm in front of the estimated mouth (the
    /// camera sees the hole until the tool comes within `d_v` of it), both corrections on the
    /// commanded target, a rigid uncertainty, (11) as the Bayesian product (the camera's
    /// frames count; as printed they barely move the weights), exact draws (HMC is the
    /// paper's), 1 mm camera noise,
    /// 0.05 N F/T noise, no bias.
    fn default() -> Self {
        Self {
            scenario: "run".into(),
            study: Study::Simulation,
            index: 0,
            replica: 0,
            seed: 0,
            method: Method::MspImpedance,
            setting: Setting::Scaled,
            robot: RobotKind::Planar,
            workpiece: Workpiece::One,
            initial_error_mm: 3.0,
            error_axis: ErrorAxis::Lateral,
            amplitude_mm: 0.0,
            frequency_hz: 1.0,
            duration_s: 5.0,
            standoff_mm: 50.0,
            clear_of_occlusion: true,
            start: Start::EstimatedAxis,
            placement: Placement::Target,
            uncertainty: Uncertainty::Rigid,
            observe_motion: true,
            inertia: Inertia::Model,
            camera: CameraKind::Features,
            camera_distance_mm: None,
            depth_noise_mm: None,
            vision_sigma: VisionSigma::Image,
            fault: Fault::None,
            mac: true,
            itc: true,
            weighting: Weighting::Product,
            sampler: Sampler::Exact,
            vision_noise_mm: 1.0,
            vision_dropout: 0.0,
            ft_noise_n: 0.05,
            ft_bias_n: 0.0,
            approach_speed_mm_s: None,
            vi_rate_per_s: None,
            spiral_pitch_mm: None,
            control_period_ms: None,
            contact_stiffness_n_m: None,
            ft_rate_hz: None,
            ft_latency_ms: None,
            impedance_m_d: None,
            impedance_b_d: None,
            lambda: None,
            plant_step_divisor: 1,
        }
    }
}

impl RunSpec {
    /// Checks every value.
    ///
    /// # Errors
    /// [`ScenarioError::Invalid`] naming the field, the value and the rule.
    pub fn validate(&self) -> Result<()> {
        let check = |field: &'static str, v: f64, ok: bool, rule: &'static str| {
            if v.is_finite() && ok {
                Ok(())
            } else {
                Err(ScenarioError::Invalid {
                    scenario: self.scenario.clone(),
                    field,
                    value: v.to_string(),
                    rule,
                })
            }
        };
        check(
            "initial_error_mm",
            self.initial_error_mm,
            self.initial_error_mm.abs() <= 30.0,
            "within +-30 mm",
        )?;
        check(
            "amplitude_mm",
            self.amplitude_mm,
            (0.0..=10.0).contains(&self.amplitude_mm),
            "in [0, 10] mm",
        )?;
        check(
            "frequency_hz",
            self.frequency_hz,
            self.frequency_hz > 0.0 && self.frequency_hz <= 50.0,
            "in (0, 50] Hz",
        )?;
        check(
            "duration_s",
            self.duration_s,
            self.duration_s > 0.0 && self.duration_s <= 120.0,
            "in (0, 120] s",
        )?;
        check(
            "standoff_mm",
            self.standoff_mm,
            (1.0..=100.0).contains(&self.standoff_mm),
            "in [1, 100] mm",
        )?;
        check(
            "vision_noise_mm",
            self.vision_noise_mm,
            (0.0..=50.0).contains(&self.vision_noise_mm),
            "in [0, 50] mm",
        )?;
        check(
            "vision_dropout",
            self.vision_dropout,
            (0.0..=1.0).contains(&self.vision_dropout),
            "in [0, 1]",
        )?;
        check(
            "ft_noise_n",
            self.ft_noise_n,
            (0.0..=5.0).contains(&self.ft_noise_n),
            "in [0, 5] N (half of F_max)",
        )?;
        check(
            "ft_bias_n",
            self.ft_bias_n,
            self.ft_bias_n.abs() <= 5.0,
            "within +-5 N",
        )?;
        for (field, v, range, rule) in [
            (
                "camera_distance_mm",
                self.camera_distance_mm,
                350.0..=2000.0,
                "in [350, 2000] mm (the face must lie beyond the camera's 0.3 m range), and only with camera = \"depth\"",
            ),
            (
                "depth_noise_mm",
                self.depth_noise_mm,
                0.0..=20.0,
                "in [0, 20] mm at 1 m, and only with camera = \"depth\"",
            ),
        ] {
            if let Some(v) = v {
                check(
                    field,
                    v,
                    range.contains(&v) && self.camera == CameraKind::Depth,
                    rule,
                )?;
            }
        }
        if self.vision_sigma != VisionSigma::Image && self.camera != CameraKind::Depth {
            return Err(ScenarioError::Invalid {
                scenario: self.scenario.clone(),
                field: "vision_sigma",
                value: format!("{:?}", self.vision_sigma),
                rule: "image (the default) unless camera = \"depth\": the feature camera's readings carry no covariance",
            });
        }
        if let Some(v) = self.approach_speed_mm_s {
            check(
                "approach_speed_mm_s",
                v,
                v > 0.0 && v <= 1000.0,
                "in (0, 1000] mm/s",
            )?;
        }
        if let Some(v) = self.vi_rate_per_s {
            check("vi_rate_per_s", v, v > 0.0 && v <= 1e4, "in (0, 1e4] 1/s")?;
        }
        if let Some(v) = self.spiral_pitch_mm {
            check("spiral_pitch_mm", v, v > 0.0 && v <= 20.0, "in (0, 20] mm")?;
        }
        if self.scenario.is_empty() {
            return Err(ScenarioError::Invalid {
                scenario: String::new(),
                field: "scenario",
                value: "\"\"".into(),
                rule: "a non-empty name",
            });
        }
        if let Some(ms) = self.control_period_ms {
            check(
                "control_period_ms",
                ms,
                ms > 0.0 && ms <= 100.0 && self.setting != Setting::Paper,
                "in (0, 100] ms, and not with the paper setting (its controller runs at the \
                 plant step)",
            )?;
            check(
                "control_period_ms",
                ms,
                !self.robot.is_ur3(),
                "not given for a UR3: its period is its controller's (8 ms CB3, 2 ms e-Series)",
            )?;
        }
        if self.robot.is_ur3() && self.setting != Setting::Scaled {
            return Err(ScenarioError::Invalid {
                scenario: self.scenario.clone(),
                field: "setting",
                value: format!("{:?}", self.setting),
                rule: "scaled for a UR3 (the paper's 1 us settings are the planar arm's)",
            });
        }
        if let Some(k) = self.contact_stiffness_n_m {
            check(
                "contact_stiffness_n_m",
                k,
                (1e2..=1e7).contains(&k),
                "in [1e2, 1e7] N/m",
            )?;
        }
        if let Some(r) = self.ft_rate_hz {
            check("ft_rate_hz", r, r > 0.0 && r <= 1e5, "in (0, 1e5] Hz")?;
        }
        if let Some(l) = self.ft_latency_ms {
            check(
                "ft_latency_ms",
                l,
                (0.0..=100.0).contains(&l),
                "in [0, 100] ms",
            )?;
        }
        if let Some(m) = self.impedance_m_d {
            check("impedance_m_d", m, m > 0.0 && m <= 10.0, "in (0, 10] kg")?;
        }
        if let Some(b) = self.impedance_b_d {
            check("impedance_b_d", b, b > 0.0 && b <= 1e5, "in (0, 1e5] N s/m")?;
        }
        if let Some(l) = self.lambda {
            check("lambda", l, l > 0.0 && l <= 1e6, "in (0, 1e6] 1/s")?;
        }
        check(
            "plant_step_divisor",
            f64::from(self.plant_step_divisor),
            (1..=16).contains(&self.plant_step_divisor),
            "in 1..=16",
        )?;
        crate::setting::ControlSetting::of_run(self).validate(self)
    }

    /// The method's tuned parameters with this run's overrides.
    pub fn tuned(&self) -> Tuned {
        let t = self.method.tuned();
        Tuned {
            approach_speed_mm_s: self.approach_speed_mm_s.unwrap_or(t.approach_speed_mm_s),
            vi_rate_per_s: self.vi_rate_per_s.unwrap_or(t.vi_rate_per_s),
            spiral_pitch_mm: self.spiral_pitch_mm.unwrap_or(t.spiral_pitch_mm),
        }
    }

    /// A short label of what varies between runs: method, error, platform.
    pub fn label(&self) -> String {
        format!(
            "{} | {:+} mm {} | A {} mm f {} Hz | wp {}",
            self.method.label(),
            self.initial_error_mm,
            match self.error_axis {
                ErrorAxis::Lateral => "lateral",
                ErrorAxis::Depth => "depth",
            },
            self.amplitude_mm,
            self.frequency_hz,
            u8::from(self.workpiece)
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_is_valid_and_round_trips_through_json() {
        let s = RunSpec::default();
        s.validate().unwrap();
        let j = serde_json::to_string(&s).unwrap();
        assert!(j.contains("\"workpiece\":1"), "{j}");
        assert!(j.contains("\"method\":\"msp_impedance\""), "{j}");
        let back: RunSpec = serde_json::from_str(&j).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn the_robot_is_written_only_when_it_is_a_ur3() {
        let planar = serde_json::to_string(&RunSpec::default()).unwrap();
        assert!(!planar.contains("robot"), "{planar}");
        let ur3 = RunSpec {
            robot: RobotKind::Ur3Cb3,
            ..RunSpec::default()
        };
        let j = serde_json::to_string(&ur3).unwrap();
        assert!(j.contains("\"robot\":\"ur3_cb3\""), "{j}");
        assert_eq!(serde_json::from_str::<RunSpec>(&j).unwrap(), ur3);
        assert!(serde_json::from_str::<RobotKind>("\"ur5\"").is_err());
        assert!(RobotKind::Ur3e.is_ur3() && !RobotKind::Planar.is_ur3());
    }

    #[test]
    fn a_spec_read_back_is_validated_naming_the_field() {
        let good = serde_json::to_value(RunSpec::default()).unwrap();
        for (field, value) in [
            ("duration_s", serde_json::json!(-1.0)),
            ("approach_speed_mm_s", serde_json::json!(0.0)),
            ("approach_speed_mm_s", serde_json::json!(1e6)),
            ("vi_rate_per_s", serde_json::json!(-10.0)),
            ("spiral_pitch_mm", serde_json::json!(100.0)),
            ("ft_noise_n", serde_json::json!(1e9)),
            ("vision_noise_mm", serde_json::json!(1e9)),
            ("plant_step_divisor", serde_json::json!(0)),
            ("standoff_mm", serde_json::json!(500.0)),
        ] {
            let mut v = good.clone();
            v[field] = value.clone();
            let e = serde_json::from_value::<RunSpec>(v)
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{field} = {value}: {e}");
        }
        let mut v = good.clone();
        v["speed"] = serde_json::json!(3.0);
        let e = serde_json::from_value::<RunSpec>(v)
            .unwrap_err()
            .to_string();
        assert!(e.contains("speed"), "{e}");
        // The overrides at the tuning study's values are valid.
        for (field, value) in [
            ("approach_speed_mm_s", 60.0),
            ("vi_rate_per_s", 100.0),
            ("spiral_pitch_mm", 0.5),
        ] {
            let mut v = good.clone();
            v[field] = serde_json::json!(value);
            serde_json::from_value::<RunSpec>(v).unwrap();
        }
    }

    #[test]
    fn invalid_values_name_the_field() {
        let s = RunSpec {
            amplitude_mm: -1.0,
            ..RunSpec::default()
        };
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("amplitude_mm") && e.contains("-1"), "{e}");
        let s = RunSpec {
            duration_s: f64::NAN,
            ..RunSpec::default()
        };
        assert!(s.validate().unwrap_err().to_string().contains("duration_s"));
        assert!(serde_json::from_str::<Workpiece>("3").is_err());
    }

    #[test]
    fn the_depth_cameras_settings_apply_to_the_depth_camera_only() {
        let depth = RunSpec {
            camera: CameraKind::Depth,
            camera_distance_mm: Some(800.0),
            depth_noise_mm: Some(4.5),
            vision_sigma: VisionSigma::Constant,
            ..RunSpec::default()
        };
        depth.validate().unwrap();
        let j = serde_json::to_string(&depth).unwrap();
        assert!(j.contains("\"vision_sigma\":\"constant\""), "{j}");
        assert_eq!(serde_json::from_str::<RunSpec>(&j).unwrap(), depth);
        // The defaults are not written, and a spec without them reads back to them.
        let plain = serde_json::to_string(&RunSpec::default()).unwrap();
        assert!(!plain.contains("vision_sigma") && !plain.contains("camera_distance"));
        for (spec, field) in [
            (
                RunSpec {
                    camera_distance_mm: Some(200.0),
                    ..depth.clone()
                },
                "camera_distance_mm",
            ),
            (
                RunSpec {
                    depth_noise_mm: Some(f64::NAN),
                    ..depth.clone()
                },
                "depth_noise_mm",
            ),
            // Meaningless without the depth camera: named, not ignored.
            (
                RunSpec {
                    camera: CameraKind::Features,
                    ..depth.clone()
                },
                "camera_distance_mm",
            ),
            (
                RunSpec {
                    camera: CameraKind::Features,
                    camera_distance_mm: None,
                    ..depth.clone()
                },
                "depth_noise_mm",
            ),
            (
                RunSpec {
                    camera: CameraKind::Features,
                    camera_distance_mm: None,
                    depth_noise_mm: None,
                    ..depth.clone()
                },
                "vision_sigma",
            ),
        ] {
            let e = spec.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{field}: {e}");
        }
    }
}
