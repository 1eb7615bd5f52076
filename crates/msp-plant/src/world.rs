//! The simulated world: it owns time, the robot's state, the moving object and the sensors.
//!
//! **Dynamics** (57) with the brief's force sign: `M q'' + C q' + G + D = tau + J^T F_e`,
//! `F_e` the contact force on the tool tip.
//!
//! **Integrator.** Symplectic Euler in momentum form at a fixed step `dt` (default 5 us).
//! The state is `(q, p)` with the generalised momentum `p = M(q) q'`:
//! `p_{n+1} = p_n + dt (tau + J^T F_e - G - D + C(q_n, v)^T v)` and
//! `q_{n+1} = q_n + dt v`, with `v = M(q_n)^-1 p_{n+1}` (found by a predictor from
//! `v = q'_n` and one refinement: two evaluations of `C`) and `q'_{n+1} = M(q_{n+1})^-1 p_{n+1}`. The term `C^T v` is `dT/dq`: any
//! `C` with `M-dot - 2C` skew has `M-dot = C + C^T`, so `dT/dq = M-dot q' - C q' = C^T q'`,
//! and the scheme needs nothing beyond the [`Dynamics`] trait. Unlike the velocity form of
//! semi-implicit Euler (whose energy drifts at a relative rate of about `dt omega^2` when
//! `M` depends on `q`), it keeps the energy error bounded; see the energy tests.
//! The contact's normal penalty force is explicit and its friction linearly implicit: in the
//! stick region the friction is `-C_f w` with `C_f = sum_i (mu F_n,i / v_s) t_i t_i^T` and `w`
//! the tip's velocity relative to the object at the end of the step, so
//! `(I + dt Lambda^-1 C_f) w = w*` with `Lambda^-1 = J M^-1 J^T` and `w*` the velocity without
//! friction; each contact's friction is then clipped to its cone `mu F_n`. The stiff stick
//! slope never limits the step; the penalty spring needs `dt sqrt(k / m_eff) << 2`, which
//! at `k = 1e5` N/m and the default arm's smallest effective tip mass (about 0.02 kg) is
//! `dt << 900 us`, and the penalty damper `dt c / m_eff << 2` (`dt << 800 us`).
//!
//! **Command.** [`Command::Torque`] applies `tau`; [`Command::Position`] goes through a
//! built-in servo, a robot's own position controller: a task-space PD on the true end point
//! with the true model's gravity compensation and joint damping,
//! `tau = J^T (K_p (X_c - X_end) - K_v X'_end) + G(q) - b q'`.
//!
//! **Ground truth** ([`Truth`]) rides along every step: the true features at the object's
//! current pose, the true contact force, whether the task is finished (the tool seated at `B`
//! with an axial force inside `(F_preload, F_max)` for a dwell time), the contact episodes and
//! the energy. The sensor frame's contact is the [`WallClassifier`] applied to the *measured*
//! force, never the truth.

use nalgebra::{Matrix2, SMatrix, SVector, Vector2};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use msp_types::{
    Command, Contact, Dynamics, HoleFeatures, Robot, SensorFrame, TaskSpec, Vision, WallClassifier,
};

use crate::arm::PlanarArm;
use crate::cholesky::Cholesky;
use crate::contact::{ContactConfig, ContactSet, detect, friction_force};
use crate::error::{PlantError, Result, non_negative, positive};
use crate::object::{ObjectConfig, ObjectPose};
use crate::sensor::{
    Channel, EncoderModel, SensorsConfig, camera_reading, latency_steps, noise, period_steps,
    validate_camera, validate_encoders, validate_force_torque,
};
use crate::workpiece::{Workpiece, WorkpieceConfig};

/// Largest `latency / period` of a sensor (the length of its preallocated delay line): 1e5
/// samples, 0.5 s of latency for a sensor sampled every 5 us step (about 7 MB of encoder
/// samples for four joints), so no config can make the world allocate without bound.
const MAX_SAMPLES_IN_FLIGHT: u64 = 100_000;

/// A robot the world can simulate: kinematics, true dynamics, its potential energy (for the
/// energy in the ground truth) and, optionally, its own position servo.
pub trait PlantRobot<const N: usize>: Robot<N, 2> + Dynamics<N> {
    /// Potential energy `V(q)` whose gradient is [`Dynamics::gravity`], J.
    fn potential_energy(&self, q: &SVector<f64, N>) -> f64;

    /// The joint torques of the robot's own position servo for the task position `x_c`
    /// held at time `t_s` over a plant step of `dt_s`, at the state `(q, q')`; called once per
    /// plant step while a [`Command::Position`] is held. `None` (the default) hands the
    /// command to the world's built-in task-space servo ([`ServoConfig`]). A robot whose
    /// controller interpolates targets at its own rate (a UR's servoj) keeps that state here.
    fn servo_torque(
        &mut self,
        t_s: f64,
        dt_s: f64,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        x_c: &Vector2<f64>,
    ) -> Option<SVector<f64, N>> {
        let _ = (t_s, dt_s, q, qd, x_c);
        None
    }
}

impl<const N: usize> PlantRobot<N> for PlanarArm<N> {
    fn potential_energy(&self, q: &SVector<f64, N>) -> f64 {
        PlanarArm::potential_energy(self, q)
    }
}

/// The built-in position servo used for [`Command::Position`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ServoConfig {
    /// Task-space stiffness `K_p`, N/m.
    pub stiffness_n_m: f64,
    /// Task-space damping `K_v`, N s/m.
    pub damping_n_s_m: f64,
    /// Joint damping `b` (it also damps the arm's null-space motion), N m s/rad.
    pub joint_damping_n_m_s: f64,
}

impl Default for ServoConfig {
    /// `K_p = 3000` N/m, `K_v = 30` N s/m (near critical damping at the default arm's
    /// effective tip mass of about 0.1 kg), `b = 0.005` N m s/rad.
    fn default() -> Self {
        Self {
            stiffness_n_m: 3000.0,
            damping_n_s_m: 30.0,
            joint_damping_n_m_s: 0.005,
        }
    }
}

/// When the ground truth calls the task finished.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FinishConfig {
    /// The tool end must be within this distance of the true target `B`, m, less the
    /// contact's penetration (a tool pressed `F / k` into a compliant contact at `B` is
    /// seated).
    pub position_tolerance_m: f64,
    /// For at least this long, with the axial force inside `(F_preload, F_max)`, s.
    pub dwell_s: f64,
}

impl Default for FinishConfig {
    /// 0.5 mm (half the paper's 1 mm accuracy) for 50 ms.
    fn default() -> Self {
        Self {
            position_tolerance_m: 5e-4,
            dwell_s: 0.05,
        }
    }
}

/// How contact episodes (explorations) are cut from the true contact force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EpisodeConfig {
    /// The tool is in contact while the true contact force exceeds this, N.
    pub force_threshold_n: f64,
    /// An episode ends once the force has stayed below the threshold this long (so a bounce
    /// does not split it), s.
    pub min_gap_s: f64,
}

impl Default for EpisodeConfig {
    /// 0.1 N (1 um of penetration at the default stiffness), 5 ms.
    fn default() -> Self {
        Self {
            force_threshold_n: 0.1,
            min_gap_s: 0.005,
        }
    }
}

/// Everything about the world but the robot. Validated by [`World::new`] and on
/// deserialisation ([`WorldConfig::validate`]; a missing field takes its default, an unknown
/// one is refused).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawWorldConfig")]
pub struct WorldConfig {
    /// Plant step, s.
    pub dt_s: f64,
    /// Seed of the world's random number generator (sensor noise).
    pub seed: u64,
    /// The hole and the tool.
    pub workpiece: WorkpieceConfig,
    /// Where the object is and how it moves.
    pub object: ObjectConfig,
    /// Contact parameters.
    pub contact: ContactConfig,
    /// Sensors.
    pub sensors: SensorsConfig,
    /// The classifier that names the contact in each sensor frame from the measured force.
    pub classifier: WallClassifier,
    /// The task's forces (3) for the ground-truth "finished".
    pub task: TaskSpec,
    /// The ground-truth "finished" tolerance and dwell.
    pub finish: FinishConfig,
    /// Contact-episode detection.
    pub episodes: EpisodeConfig,
    /// The position servo for [`Command::Position`].
    pub servo: ServoConfig,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            dt_s: 5e-6,
            seed: 0,
            workpiece: WorkpieceConfig::default(),
            object: ObjectConfig::default(),
            contact: ContactConfig::default(),
            sensors: SensorsConfig::default(),
            classifier: WallClassifier::default(),
            task: TaskSpec::default(),
            finish: FinishConfig::default(),
            episodes: EpisodeConfig::default(),
            servo: ServoConfig::default(),
        }
    }
}

/// The parts of a checked [`WorldConfig`] the world is built from.
struct Checked {
    dt: f64,
    workpiece: Workpiece,
    pose: ObjectPose,
    /// Sampling period and latency in plant steps: encoders, F/T sensor, camera.
    periods: [(u64, u64); 3],
}

impl WorldConfig {
    /// Checks every field but the encoders' bias length (one entry per joint, checked by
    /// [`World::new`] against the robot).
    ///
    /// Deserialisation runs this check too: a config read from JSON or TOML is valid.
    ///
    /// # Errors
    /// [`PlantError::InvalidConfig`] (or another variant) naming the field and the value, as
    /// [`World::new`].
    pub fn validate(&self) -> Result<()> {
        self.checked().map(|_| ())
    }

    fn checked(&self) -> Result<Checked> {
        let dt = positive("dt_s", self.dt_s)?;
        let workpiece = Workpiece::new(&self.workpiece)?;
        let pose = ObjectPose::new(&self.object)?;
        self.contact.validate()?;
        positive(
            "finish.position_tolerance_m",
            self.finish.position_tolerance_m,
        )?;
        non_negative("finish.dwell_s", self.finish.dwell_s)?;
        non_negative(
            "episodes.force_threshold_n",
            self.episodes.force_threshold_n,
        )?;
        non_negative("episodes.min_gap_s", self.episodes.min_gap_s)?;
        non_negative("servo.stiffness_n_m", self.servo.stiffness_n_m)?;
        non_negative("servo.damping_n_s_m", self.servo.damping_n_s_m)?;
        non_negative("servo.joint_damping_n_m_s", self.servo.joint_damping_n_m_s)?;
        let s = &self.sensors;
        validate_encoders(&s.encoders)?;
        validate_force_torque(&s.force_torque)?;
        validate_camera(&s.camera)?;
        let enc_p = period_steps("sensors.encoders.rate_hz", s.encoders.rate_hz, dt)?;
        let enc_l = latency_steps("sensors.encoders.latency_s", s.encoders.latency_s, dt)?;
        let ft_p = period_steps("sensors.force_torque.rate_hz", s.force_torque.rate_hz, dt)?;
        let ft_l = latency_steps(
            "sensors.force_torque.latency_s",
            s.force_torque.latency_s,
            dt,
        )?;
        let cam_p = period_steps("sensors.camera.rate_hz", Some(s.camera.rate_hz), dt)?;
        let cam_l = latency_steps("sensors.camera.latency_s", s.camera.latency_s, dt)?;
        for (field, period, latency) in [
            ("sensors.encoders.latency_s", enc_p, enc_l),
            ("sensors.force_torque.latency_s", ft_p, ft_l),
            ("sensors.camera.latency_s", cam_p, cam_l),
        ] {
            if latency / period > MAX_SAMPLES_IN_FLIGHT {
                return Err(PlantError::InvalidConfig {
                    field: field.into(),
                    value: latency as f64 * dt,
                    requirement: "too many samples in flight (latency / sampling period must \
                                  stay below 1e5)",
                });
            }
        }
        Ok(Checked {
            dt,
            workpiece,
            pose,
            periods: [(enc_p, enc_l), (ft_p, ft_l), (cam_p, cam_l)],
        })
    }
}

/// The wire form of a [`WorldConfig`], before validation.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawWorldConfig {
    dt_s: f64,
    seed: u64,
    workpiece: WorkpieceConfig,
    object: ObjectConfig,
    contact: ContactConfig,
    sensors: SensorsConfig,
    classifier: WallClassifier,
    task: TaskSpec,
    finish: FinishConfig,
    episodes: EpisodeConfig,
    servo: ServoConfig,
}

impl Default for RawWorldConfig {
    fn default() -> Self {
        let WorldConfig {
            dt_s,
            seed,
            workpiece,
            object,
            contact,
            sensors,
            classifier,
            task,
            finish,
            episodes,
            servo,
        } = WorldConfig::default();
        RawWorldConfig {
            dt_s,
            seed,
            workpiece,
            object,
            contact,
            sensors,
            classifier,
            task,
            finish,
            episodes,
            servo,
        }
    }
}

impl TryFrom<RawWorldConfig> for WorldConfig {
    type Error = PlantError;
    fn try_from(r: RawWorldConfig) -> Result<Self> {
        let config = WorldConfig {
            dt_s: r.dt_s,
            seed: r.seed,
            workpiece: r.workpiece,
            object: r.object,
            contact: r.contact,
            sensors: r.sensors,
            classifier: r.classifier,
            task: r.task,
            finish: r.finish,
            episodes: r.episodes,
            servo: r.servo,
        };
        config.validate()?;
        Ok(config)
    }
}

/// Energy of the system, J.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Energy {
    /// `1/2 q'^T M q'`.
    pub kinetic: f64,
    /// Gravity potential `V(q)`.
    pub potential: f64,
    /// Elastic energy in the contact springs.
    pub contact: f64,
}

impl Energy {
    /// The total.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential + self.contact
    }
}

/// One contact episode (an exploration): from the first step above the force threshold to
/// the last, with the peak force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactEpisode {
    /// Onset, s.
    pub start_s: f64,
    /// Last time the force was above the threshold (`None` while the episode is open), s.
    pub end_s: Option<f64>,
    /// Peak true contact force magnitude, N.
    pub peak_force_n: f64,
}

/// The ground truth at the current time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Truth<const N: usize> {
    /// Time, s.
    pub t: f64,
    /// True joint positions, rad.
    pub q: SVector<f64, N>,
    /// True joint velocities, rad/s.
    pub qd: SVector<f64, N>,
    /// True tool-end position, base frame, m.
    pub x_end: Vector2<f64>,
    /// True tool-end velocity, m/s.
    pub xd_end: Vector2<f64>,
    /// True features `X_d` at the object's current pose, base frame: the reference for
    /// every metric.
    pub features: HoleFeatures,
    /// Platform displacement from the rest pose, m.
    pub object_offset: Vector2<f64>,
    /// True contact force on the tool over the last step (normal plus friction), N: computed at
    /// the start of that step, so it lags `contact`, `penetration_m` and the energy (which are
    /// at the new state) by one step.
    pub contact_force: Vector2<f64>,
    /// The axial force `-F_e . a` (`a` the hole's axis, pointing in), N.
    pub axial_force_n: f64,
    /// What the tool touches, geometrically.
    pub contact: Option<Contact>,
    /// Largest penetration, m.
    pub penetration_m: f64,
    /// Distance from the tool end to the true target `B`, m.
    pub target_distance_m: f64,
    /// The end is within the tolerance of `B` and the axial force inside
    /// `(F_preload, F_max)` now.
    pub seated: bool,
    /// How long `seated` has held without a break, s.
    pub seated_for_s: f64,
    /// `seated` has held for at least the dwell time.
    pub finished: bool,
    /// Energy of the system.
    pub energy: Energy,
}

/// The simulated world around a robot `R` with `N` joints in the plane.
#[derive(Debug, Clone)]
pub struct World<R, const N: usize> {
    robot: R,
    dt: f64,
    step: u64,
    q: SVector<f64, N>,
    /// Generalised momentum `p = M(q) q'`, the integrated state.
    p: SVector<f64, N>,
    /// `q' = M(q)^-1 p` of the current state.
    qd: SVector<f64, N>,
    workpiece: Workpiece,
    pose: ObjectPose,
    contact_cfg: ContactConfig,
    classifier: WallClassifier,
    task: TaskSpec,
    finish: FinishConfig,
    episode_cfg: EpisodeConfig,
    servo: ServoConfig,
    sensors_cfg: SensorsConfig,
    encoder: EncoderModel<N>,
    enc: Channel<(SVector<f64, N>, SVector<f64, N>)>,
    /// The F/T readings with their capture times.
    ft: Channel<(f64, Vector2<f64>)>,
    cam: Channel<Option<Vision>>,
    depth: Option<DepthPipeline>,
    rng: ChaCha8Rng,
    contacts: ContactSet,
    /// `M(q)` and `J(q)` of the current state (computed once per step, used by the truth's
    /// energy and the next step).
    chol: Cholesky<N>,
    jac: SMatrix<f64, 2, N>,
    force: Vector2<f64>,
    seated_since: Option<f64>,
    episodes: Vec<ContactEpisode>,
    open_episode: Option<ContactEpisode>,
    last_above: f64,
    x_meas: Vector2<f64>,
    xd_meas: Vector2<f64>,
    frame: SensorFrame<N, 2>,
    truth: Truth<N>,
}

impl<R: PlantRobot<N>, const N: usize> World<R, N> {
    /// A world around `robot`, starting at rest at joint positions `q0`, time 0.
    ///
    /// # Errors
    /// [`PlantError::InvalidConfig`] (or another variant) naming the field and value of any
    /// invalid part of `config` (non-positive `dt_s`, an impossible workpiece, a negative
    /// noise, a sensor rate above the plant rate, ...), or a non-finite `q0`.
    pub fn new(robot: R, config: &WorldConfig, q0: SVector<f64, N>) -> Result<Self> {
        let Checked {
            dt,
            workpiece,
            pose,
            periods: [(enc_p, enc_l), (ft_p, ft_l), (cam_p, cam_l)],
        } = config.checked()?;
        for (i, v) in q0.iter().enumerate() {
            crate::error::finite(&format!("q0[{i}]"), *v)?;
        }
        let encoder = EncoderModel::<N>::new(&config.sensors.encoders)?;
        let qd0 = SVector::<f64, N>::zeros();
        let chol = Cholesky::new(&robot.mass_matrix(&q0)).ok_or(PlantError::Diverged {
            t: 0.0,
            reason: "the inertia matrix M(q0) is not positive definite",
        })?;
        let mut world = Self {
            robot,
            dt,
            step: 0,
            q: q0,
            p: qd0,
            qd: qd0,
            workpiece,
            pose,
            contact_cfg: config.contact,
            classifier: config.classifier,
            task: config.task,
            finish: config.finish,
            episode_cfg: config.episodes,
            servo: config.servo,
            sensors_cfg: config.sensors.clone(),
            encoder,
            enc: Channel::new(enc_p, enc_l, (q0, qd0)),
            ft: Channel::new(ft_p, ft_l, (0.0, Vector2::zeros())),
            cam: Channel::new(cam_p, cam_l, None),
            depth: match config.sensors.camera.depth {
                Some(c) => Some(DepthPipeline::new(c, &config.object, &workpiece)?),
                None => None,
            },
            rng: ChaCha8Rng::seed_from_u64(config.seed),
            contacts: ContactSet::default(),
            chol,
            jac: SMatrix::zeros(),
            force: Vector2::zeros(),
            seated_since: None,
            episodes: Vec::with_capacity(256),
            open_episode: None,
            last_above: 0.0,
            x_meas: Vector2::zeros(),
            xd_meas: Vector2::zeros(),
            frame: SensorFrame::zeroed(0.0),
            truth: Truth {
                t: 0.0,
                q: q0,
                qd: qd0,
                x_end: Vector2::zeros(),
                xd_end: Vector2::zeros(),
                features: *workpiece.features(),
                object_offset: Vector2::zeros(),
                contact_force: Vector2::zeros(),
                axial_force_n: 0.0,
                contact: None,
                penetration_m: 0.0,
                target_distance_m: 0.0,
                seated: false,
                seated_for_s: 0.0,
                finished: false,
                energy: Energy::default(),
            },
        };
        world.refresh_state()?;
        world.refresh_truth();
        world.prime_sensors()?;
        Ok(world)
    }

    /// Sets the robot's state (keeping time and sensor histories) and refreshes the truth.
    ///
    /// # Errors
    /// [`PlantError::InvalidConfig`] naming `q[i]` or `qd[i]` for a non-finite value.
    pub fn set_state(&mut self, q: SVector<f64, N>, qd: SVector<f64, N>) -> Result<()> {
        for i in 0..N {
            crate::error::finite(&format!("q[{i}]"), q[i])?;
            crate::error::finite(&format!("qd[{i}]"), qd[i])?;
        }
        let m = self.robot.mass_matrix(&q);
        self.q = q;
        self.p = m * qd;
        self.refresh_state()?;
        self.refresh_truth();
        Ok(())
    }

    /// The robot.
    pub fn robot(&self) -> &R {
        &self.robot
    }

    /// The robot, to change its own servo's state (a controller that stops its arm, say);
    /// the arm's state `q`, `q'` stays the world's ([`World::set_state`]).
    pub fn robot_mut(&mut self) -> &mut R {
        &mut self.robot
    }

    /// The workpiece (sizes, reachable region, features in the object frame).
    pub fn workpiece(&self) -> &Workpiece {
        &self.workpiece
    }

    /// The object's pose law.
    pub fn object(&self) -> &ObjectPose {
        &self.pose
    }

    /// The task forces used for "finished".
    pub fn task(&self) -> &TaskSpec {
        &self.task
    }

    /// The sensors' configuration.
    pub fn sensors_config(&self) -> &SensorsConfig {
        &self.sensors_cfg
    }

    /// The contact parameters.
    pub fn contact_config(&self) -> &ContactConfig {
        &self.contact_cfg
    }

    /// Plant step, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Current time, s (`steps * dt`, exact multiples: no drift).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// The latest sensor frame (at construction: the frame at time 0).
    pub fn frame(&self) -> &SensorFrame<N, 2> {
        &self.frame
    }

    /// The ground truth at the current time.
    pub fn truth(&self) -> &Truth<N> {
        &self.truth
    }

    /// The contacts of the current state.
    pub fn contacts(&self) -> &ContactSet {
        &self.contacts
    }

    /// The closed contact episodes so far.
    pub fn episodes(&self) -> &[ContactEpisode] {
        &self.episodes
    }

    /// The episode in progress, if the tool is (or was within the gap) in contact.
    pub fn open_episode(&self) -> Option<&ContactEpisode> {
        self.open_episode.as_ref()
    }

    /// Plant steps of each sensor's sampling period and latency:
    /// `[(encoders), (force/torque), (camera)]` as `(period, latency)`.
    pub fn sensor_timing(&self) -> [(u64, u64); 3] {
        [
            (self.enc.period(), self.enc.latency()),
            (self.ft.period(), self.ft.latency()),
            (self.cam.period(), self.cam.latency()),
        ]
    }

    /// The torque the built-in servo applies for a command position `x_c`.
    fn servo_torque(
        &self,
        x_c: &Vector2<f64>,
        x: &Vector2<f64>,
        v: &Vector2<f64>,
    ) -> SVector<f64, N> {
        let j = &self.jac;
        let f = (x_c - x) * self.servo.stiffness_n_m - v * self.servo.damping_n_s_m;
        j.transpose() * f + self.robot.gravity(&self.q) - self.qd * self.servo.joint_damping_n_m_s
    }

    /// One plant step under `command` (held over the step); returns the sensor frame at the
    /// new time.
    ///
    /// # Errors
    /// [`PlantError::Types`] with [`msp_types::Error::NonFinite`] naming `command.torque[i]`
    /// or `command.position[i]` for a non-finite command; [`PlantError::Diverged`] if the
    /// state stops being finite or `M(q)` has no Cholesky factor.
    pub fn step(&mut self, command: &Command<N, 2>) -> Result<SensorFrame<N, 2>> {
        let t = self.time();
        let (q, qd) = (self.q, self.qd);
        let x = self.truth.x_end;
        let v = self.truth.xd_end;
        let tau = match command {
            Command::Torque(tau) => {
                msp_types::error::check_all_finite("command.torque", tau.iter())?;
                *tau
            }
            Command::Position(x_c) => {
                msp_types::error::check_all_finite("command.position", x_c.iter())?;
                match self.robot.servo_torque(t, self.dt, &q, &qd, x_c) {
                    Some(tau) => {
                        msp_types::error::check_all_finite("servo torque", tau.iter())?;
                        tau
                    }
                    None => self.servo_torque(x_c, &x, &v),
                }
            }
        };
        let jac = self.jac;
        let f_normal = self.contacts.normal_force();
        let dt = self.dt;
        // Symplectic Euler in momentum form: p_{n+1} = p_n + dt (Q - G - D + dT/dq) with
        // dT/dq = C(q, v)^T v (any C with M-dot - 2C skew has M-dot = C + C^T) evaluated at
        // the new velocity v = M^-1 p_{n+1}: a predictor from q'_n and one refinement.
        let forces = tau + jac.transpose() * f_normal
            - self.robot.gravity(&q)
            - self.robot.friction(&q, &qd);
        let mut v = qd;
        let mut p_new = self.p;
        for _ in 0..2 {
            p_new = self.p + (forces + self.robot.coriolis_matrix(&q, &v).transpose() * v) * dt;
            v = self.chol.solve(&p_new);
        }
        let mut f_fric = Vector2::zeros();
        if !self.contacts.is_empty() && self.contact_cfg.friction_coefficient > 0.0 {
            // Linearly implicit friction (module docs).
            let y = self.chol.solve_columns(&jac.transpose());
            let lambda_inv = jac * y;
            let mut c_f = Matrix2::zeros();
            for c in self.contacts.iter() {
                let ct = self.contact_cfg.friction_coefficient * c.normal_force_n
                    / self.contact_cfg.stick_velocity_m_s;
                let tg = c.tangent();
                c_f += tg * tg.transpose() * ct;
            }
            let v_obj = self.pose.velocity(t);
            let w_star = jac * v - v_obj;
            let a = Matrix2::identity() + lambda_inv * c_f * dt;
            let w = a.try_inverse().map_or(w_star, |inv| inv * w_star);
            for c in self.contacts.iter() {
                f_fric += friction_force(c, &self.contact_cfg, c.tangent().dot(&w));
            }
            p_new += jac.transpose() * f_fric * dt;
            v += y * f_fric * dt;
        }
        let q_new = q + v * dt;
        if !(q_new.iter().all(|v| v.is_finite()) && p_new.iter().all(|v| v.is_finite())) {
            return Err(PlantError::Diverged {
                t,
                reason: "the joint state is not finite",
            });
        }
        self.q = q_new;
        self.p = p_new;
        self.step += 1;
        self.force = f_normal + f_fric;
        self.refresh_state()?;
        self.refresh_truth();
        self.sample_sensors()?;
        Ok(self.frame)
    }

    /// Inertia, velocity, kinematics and contacts of the current state `(q, p)`.
    fn refresh_state(&mut self) -> Result<()> {
        let t = self.time();
        self.chol =
            Cholesky::new(&self.robot.mass_matrix(&self.q)).ok_or(PlantError::Diverged {
                t,
                reason: "the inertia matrix M(q) is not positive definite",
            })?;
        self.qd = self.chol.solve(&self.p);
        if !self.qd.iter().all(|v| v.is_finite()) {
            return Err(PlantError::Diverged {
                t,
                reason: "the joint velocity is not finite",
            });
        }
        let x = self.robot.end_position(&self.q);
        self.jac = self.robot.jacobian(&self.q);
        let v = self.jac * self.qd;
        let origin = self.pose.origin(t);
        let v_rel = v - self.pose.velocity(t);
        self.contacts = detect(
            self.workpiece.region(),
            &self.contact_cfg,
            &(x - origin),
            &v_rel,
        );
        self.truth.x_end = x;
        self.truth.xd_end = v;
        Ok(())
    }

    fn refresh_truth(&mut self) {
        let t = self.time();
        let offset = self.pose.offset(t);
        let origin = self.pose.origin(t);
        let features = self.workpiece.features().translated(&origin);
        let x = self.truth.x_end;
        let axial = -self.force.dot(&self.workpiece.region().axis);
        // Pressed into the penalty contact the end sits `F / k` past the surface it touches:
        // the seat is judged where the tool meets the surface, not where the spring puts it.
        let dist = (x - features.b()).norm();
        let gap = (dist - self.contacts.max_penetration()).max(0.0);
        let seated = gap <= self.finish.position_tolerance_m && self.task.force_satisfied(axial);
        if seated {
            if self.seated_since.is_none() {
                self.seated_since = Some(t);
            }
        } else {
            self.seated_since = None;
        }
        let seated_for = self.seated_since.map_or(0.0, |s| t - s);
        // Contact episodes from the true force.
        let f = self.force.norm();
        if f > self.episode_cfg.force_threshold_n {
            match &mut self.open_episode {
                Some(e) => e.peak_force_n = e.peak_force_n.max(f),
                None => {
                    self.open_episode = Some(ContactEpisode {
                        start_s: t,
                        end_s: None,
                        peak_force_n: f,
                    });
                }
            }
            self.last_above = t;
        } else if let Some(mut e) = self.open_episode
            && t - self.last_above >= self.episode_cfg.min_gap_s
        {
            e.end_s = Some(self.last_above);
            self.episodes.push(e);
            self.open_episode = None;
        }
        self.truth = Truth {
            t,
            q: self.q,
            qd: self.qd,
            x_end: x,
            xd_end: self.truth.xd_end,
            features,
            object_offset: offset,
            contact_force: self.force,
            axial_force_n: axial,
            contact: self.contacts.truth(),
            penetration_m: self.contacts.max_penetration(),
            target_distance_m: dist,
            seated,
            seated_for_s: seated_for,
            finished: seated && seated_for >= self.finish.dwell_s,
            energy: Energy {
                kinetic: 0.5 * self.qd.dot(&self.p),
                potential: self.robot.potential_energy(&self.q),
                contact: self.contacts.spring_energy(self.contact_cfg.stiffness_n_m),
            },
        };
    }

    /// Samples every sensor due at the current step, delivers what is due and rebuilds the
    /// frame.
    fn sample_sensors(&mut self) -> Result<()> {
        let n = self.step;
        let t = self.time();
        if self.enc.due(n) {
            let m = self.encoder.measure(&mut self.rng, &self.q, &self.qd);
            self.enc.capture(n, m);
        }
        let enc_new = self.enc.deliver(n) || self.enc.latency() == 0 && self.enc.due(n);
        if self.ft.due(n) {
            let c = &self.sensors_cfg.force_torque;
            let f = Vector2::new(
                self.force[0] + c.bias_n[0] + noise(&mut self.rng, c.noise_std_n),
                self.force[1] + c.bias_n[1] + noise(&mut self.rng, c.noise_std_n),
            );
            self.ft.capture(n, (t, f));
        }
        self.ft.deliver(n);
        if self.sensors_cfg.camera.enabled && self.cam.due(n) && !self.camera_frame_lost() {
            let c = self.sensors_cfg.camera;
            let reading = if let Some(d) = self.depth.as_mut() {
                let scene = crate::HoleScene {
                    mouth: self.pose.origin(t),
                    axis: self.workpiece.region().axis,
                    workpiece: *self.workpiece.config(),
                    tool_tip: Some(self.truth.x_end),
                };
                // The tool masked where the encoders last put it.
                d.capture(&scene, &self.x_meas, &mut self.rng)?
                    .map(|x| Vision::new(t, x.features).with_covariance(x.covariance))
            } else if self.truth.target_distance_m > c.occlusion_distance_m {
                Some(Vision::new(
                    t,
                    camera_reading(&mut self.rng, &c, &self.truth.features.to_vector()),
                ))
            } else {
                None
            };
            self.cam.capture(n, reading);
        }
        self.cam.deliver(n);
        let (qm, qdm) = *self.enc.held();
        if qm == self.q && qdm == self.qd {
            // Ideal, undelayed encoders: the measured end is the true one.
            self.x_meas = self.truth.x_end;
            self.xd_meas = self.truth.xd_end;
        } else if enc_new || n == 0 {
            self.x_meas = self.robot.end_position(&qm);
            self.xd_meas = self.robot.end_velocity(&qm, &qdm);
        }
        let (t_force, f) = *self.ft.held();
        self.frame = SensorFrame {
            t,
            q: qm,
            qd: qdm,
            x_end: self.x_meas,
            xd_end: self.xd_meas,
            f_e: f,
            t_force,
            contact: self.classifier.classify(&f)?,
            vision: *self.cam.held(),
        };
        Ok(())
    }

    /// Whether the camera frame due now is lost (drawn only when `dropout_probability > 0`, so
    /// a world without dropout keeps its random stream). A lost frame is never delivered: the
    /// last delivered frame stays held, with its old capture time.
    fn camera_frame_lost(&mut self) -> bool {
        let p = self.sensors_cfg.camera.dropout_probability;
        p > 0.0 && self.rng.random::<f64>() < p
    }

    /// Builds the frame at time 0 (sensor histories start from the resting state).
    fn prime_sensors(&mut self) -> Result<()> {
        self.sample_sensors()
    }
}

/// The default world: the default 4-DOF arm ([`PlanarArm::default`]), its tool along the
/// insertion axis with the tip `standoff_m` in front of the hole mouth on the hole's axis.
///
/// # Errors
/// As [`World::new`], or [`PlantError::Unreachable`] when the start is out of reach.
pub fn planar_world(config: &WorldConfig, standoff_m: f64) -> Result<World<PlanarArm<4>, 4>> {
    planar_world_at(config, Vector2::new(-standoff_m, 0.0))
}

/// The default world with the tool tip at `tip_offset` from the hole's mouth on its axis at
/// time 0 (`[-standoff, 0]` is [`planar_world`]; a lateral offset starts the tool beside the
/// true axis, where an estimate of the hole would put it), the tool along the insertion axis.
///
/// # Errors
/// As [`World::new`], a non-finite offset, or [`PlantError::Unreachable`] when the start is
/// out of reach.
pub fn planar_world_at(
    config: &WorldConfig,
    tip_offset: Vector2<f64>,
) -> Result<World<PlanarArm<4>, 4>> {
    crate::error::finite("tip_offset[0]", tip_offset[0])?;
    crate::error::finite("tip_offset[1]", tip_offset[1])?;
    let arm = PlanarArm::<4>::default();
    let pose = ObjectPose::new(&config.object)?;
    let tip = pose.origin(0.0) + tip_offset;
    let q0 = arm.posture(&tip, 0.0, true)?;
    World::new(arm, config, q0)
}

/// The depth camera and the feature extractor behind a world's camera
/// ([`crate::CameraConfig::depth`]), with their buffers.
#[derive(Debug, Clone)]
struct DepthPipeline {
    camera: crate::DepthCamera,
    image: crate::DepthImage,
    extractor: msp_vision::Extractor,
    /// Where the mouth is expected: its rest pose (the region of interest a user sets up).
    prior: Vector2<f64>,
    tool_radius_m: f64,
}

impl DepthPipeline {
    fn new(
        config: crate::DepthCameraConfig,
        object: &ObjectConfig,
        workpiece: &Workpiece,
    ) -> Result<Self> {
        let camera = crate::DepthCamera::new(config)?;
        let tool_radius_m = 0.5 * workpiece.config().tool_tip_diameter_m;
        Ok(Self {
            image: camera.image(),
            camera,
            extractor: msp_vision::Extractor::new(msp_vision::ExtractConfig {
                tool_tip_radius_m: tool_radius_m,
                ..msp_vision::ExtractConfig::default()
            }),
            prior: Vector2::from(object.rim_center_m),
            tool_radius_m,
        })
    }

    /// One frame, the tool's tip at `tool_tip` by the robot's kinematics: the features with
    /// their covariance, or `None` when the image shows no hole (or its extraction fails).
    fn capture(
        &mut self,
        scene: &crate::HoleScene,
        tool_tip: &Vector2<f64>,
        rng: &mut ChaCha8Rng,
    ) -> Result<Option<msp_vision::Extraction>> {
        self.camera.render(scene, rng, &mut self.image)?;
        let c = self.camera.config();
        let view = msp_vision::DepthView {
            width: self.image.width,
            height: self.image.height,
            depth_m: &self.image.depth_m,
        };
        let mask = msp_vision::ToolMask {
            tip: *tool_tip,
            radius_m: self.tool_radius_m,
            length_m: c.tool_length_m,
            margin_m: 0.002,
        };
        Ok(self
            .extractor
            .extract_masked(
                &view,
                &c.intrinsics,
                &c.camera_in_task,
                &self.prior,
                Some(&mask),
            )
            .ok())
    }
}
