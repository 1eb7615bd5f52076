//! The MSP strategy of Fig. 2: explore, correct, decide, once per exploration; the corrected
//! target drives the Cartesian controller every control period.
//!
//! An *exploration* is one contact episode (the measured force rises above
//! `contact_on_n` and settles), a camera frame while the camera sees the hole, or a stall (the
//! end at rest in free space: no contact where the target said there would be one). Each one
//! is a single update of the estimator (4)-(15) with that episode's position and force, then
//! the corrections (16)-(45), then the fusion decision (46)-(56):
//!
//! ```text
//! prior N(mu^{t-1}, Sigma^{t-1}) --estimate--> X_d0, Sigma --correct--> mu_z^t, X_e^t --> target
//!        ^                                        |
//!        +-- next prior N(X_d0, Sigma) (default; N(mu_z^t, Sigma) as printed) --> decide
//! ```
//!
//! By default ([`CorrectionPlacement::Target`]) the corrections steer the commanded target
//! only and the filter's next prior is its own refit; [`CorrectionPlacement::Prior`] is the
//! paper's placement, where the corrected features also become the next prior. Rule 1 of the
//! corrections uses the previous exploration's decision (the current one is made after them).
//! The F/T reading is tared over the first `tare_s` and low-passed; settling and the preload
//! are judged on the filtered axial force. A [`crate::approach::GuardedApproach`] on the inner
//! controller has its guard moved to each new estimate. On an estimator error (no particle
//! explains the measurement) the previous estimate is kept and its covariance widened. A safety layer retreats along the insertion
//! axis whenever the measured force reaches `F_max`, and re-explores instead of pushing.

use nalgebra::Vector2;
use rand::Rng;
use serde::{Deserialize, Serialize};

use msp_correct::{Correction, Corrector, CorrectorConfig, Observation};
use msp_estimate::{Estimate, Estimator, EstimatorConfig, Measurement};
use msp_evidence::decision::{Assessment, Decider, DecisionConfig, ForceReading};
use msp_types::{
    Command, Contact, Controller, Decision, DecisionRecord, FeatureBelief, Robot, SensorFrame,
    TaskSpec,
};

use crate::cartesian::CartesianController;
use crate::error::{ControlError, Result, check_config};
use crate::motion::{HarmonicMotion, MotionConfig, ServoFilter};
use crate::pliability::CartesianReference;
use crate::search::{FaceSearch, FaceSearchConfig, SearchStep};

/// When an exploration happens.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, remote = "Self")]
pub struct ExplorationConfig {
    /// Force magnitude that starts a contact episode, N (the paper filters contacts below
    /// 2 N as noise, 5.2.3).
    pub contact_on_n: f64,
    /// Force magnitude below which an episode ends, N (hysteresis, below `contact_on_n`).
    pub contact_off_n: f64,
    /// Largest change of the filtered axial force over `settle_s` that counts as settled, N
    /// (the absolute part of the tolerance; see `settle_relative`).
    pub settle_tolerance_n: f64,
    /// Relative part of the settling tolerance: the filtered axial force has settled while it
    /// stays within `max(settle_tolerance_n, settle_relative |F_ref|)` of its value `F_ref`
    /// at the start of the window.
    pub settle_relative: f64,
    /// Margin inside `(F_preload, F_max)` on both sides that the filtered axial force must
    /// keep to count as in range, N: a force hovering at the preload (the true force rippling
    /// across it while its filtered reading stays above) never decides Finish.
    pub preload_margin_n: f64,
    /// The margin grows to this many standard deviations of the axial force about its
    /// filtered value (sensor noise and the force's own ripple, tracked over `settle_s`) when
    /// that is wider than `preload_margin_n`: a noisy reading must hold the range by more.
    pub ripple_sigmas: f64,
    /// Time constant of the first-order low-pass filter on the measured force that the
    /// settling test, the preload test and the settled exploration read, s (0: no filter).
    pub force_filter_s: f64,
    /// How long the force must stay settled before the exploration is taken, s.
    pub settle_s: f64,
    /// How long after the onset of a contact its first touch exploration is taken (past the
    /// impact transient), s.
    pub touch_delay_s: f64,
    /// In a contact that goes on, the end must move this far from the last exploration's
    /// point before another is taken, m.
    pub min_move_m: f64,
    /// End speed below which the tool counts as at rest, m/s.
    pub still_speed_m_s: f64,
    /// A contact's end faster than `still_speed_m_s` relative to the object still counts as
    /// settled while it stays within this distance, on the object, of where its settling
    /// window began, m: a tool seated in a hole that shakes (5 Hz on a UR3's servo) rides
    /// with it a few hundredths of a millimetre off, at relative speeds of a few mm/s that
    /// average out, where a sliding tool leaves the band within milliseconds.
    pub still_band_m: f64,
    /// How long the end must rest in free space before a stall exploration, s.
    pub stall_s: f64,
    /// Shortest time between two explorations, s (a chattering contact is one exploration,
    /// not dozens).
    pub min_interval_s: f64,
}

msp_types::validated_serde!(ExplorationConfig);

impl Default for ExplorationConfig {
    /// 2 N on, 1 N off, the axial force (low-passed with a 5 ms time constant) settled within
    /// 0.3 N or 10 % and in range 0.5 N (or three standard deviations of its ripple) inside
    /// `(F_preload, F_max)` for 50 ms (the plant's
    /// ground-truth dwell, so a decision is judged on the same footing), first touch 5 ms
    /// after onset, 0.5 mm between explorations in one contact, at rest below 2 mm/s, stall
    /// after 0.2 s, at least 20 ms between explorations.
    fn default() -> Self {
        Self {
            contact_on_n: 2.0,
            contact_off_n: 1.0,
            settle_tolerance_n: 0.3,
            settle_relative: 0.1,
            preload_margin_n: 0.5,
            ripple_sigmas: 3.0,
            force_filter_s: 0.005,
            settle_s: 0.05,
            touch_delay_s: 0.005,
            min_move_m: 5e-4,
            still_speed_m_s: 2e-3,
            still_band_m: 2.5e-4,
            stall_s: 0.2,
            min_interval_s: 0.02,
        }
    }
}

impl ExplorationConfig {
    /// Checks every value.
    ///
    /// # Errors
    /// [`ControlError::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_config("exploration.contact_on_n", self.contact_on_n, 0.0, true)?;
        check_config("exploration.contact_off_n", self.contact_off_n, 0.0, false)?;
        if self.contact_off_n >= self.contact_on_n {
            return Err(ControlError::Config {
                field: "exploration.contact_off_n".into(),
                value: self.contact_off_n,
                requirement: "must be below exploration.contact_on_n",
            });
        }
        check_config(
            "exploration.settle_tolerance_n",
            self.settle_tolerance_n,
            0.0,
            true,
        )?;
        check_config("exploration.ripple_sigmas", self.ripple_sigmas, 0.0, false)?;
        check_config(
            "exploration.settle_relative",
            self.settle_relative,
            0.0,
            false,
        )?;
        check_config(
            "exploration.force_filter_s",
            self.force_filter_s,
            0.0,
            false,
        )?;
        check_config(
            "exploration.preload_margin_n",
            self.preload_margin_n,
            0.0,
            false,
        )?;
        check_config("exploration.settle_s", self.settle_s, 0.0, false)?;
        check_config("exploration.touch_delay_s", self.touch_delay_s, 0.0, false)?;
        check_config("exploration.min_move_m", self.min_move_m, 0.0, false)?;
        check_config(
            "exploration.still_speed_m_s",
            self.still_speed_m_s,
            0.0,
            true,
        )?;
        check_config("exploration.still_band_m", self.still_band_m, 0.0, false)?;
        check_config("exploration.stall_s", self.stall_s, 0.0, true)?;
        check_config(
            "exploration.min_interval_s",
            self.min_interval_s,
            0.0,
            false,
        )?;
        Ok(())
    }
}

/// Where the corrections (16)-(45) act.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CorrectionPlacement {
    /// On the commanded target only: the controller aims at the corrected `X_e^t` (45), the
    /// filter's next prior is its own refit (13)-(15). A consistent Bayesian recursion (the
    /// default; `docs/equations.md` says why).
    #[default]
    Target,
    /// As the paper prints (44): the corrected `mu_z^t` is also the next prior, so every
    /// correction feeds back into the filter.
    Prior,
}

/// Every setting of the MSP strategy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, remote = "Self")]
pub struct MspConfig {
    /// The estimator (4)-(15).
    pub estimator: EstimatorConfig,
    /// The corrections (16)-(45).
    pub corrector: CorrectorConfig,
    /// The fusion decision (46)-(56).
    pub decision: DecisionConfig,
    /// Where the corrections act: the commanded target (default) or also the next prior.
    pub placement: CorrectionPlacement,
    /// When explorations happen.
    pub exploration: ExplorationConfig,
    /// Factor on the covariance when an update fails and the previous estimate is kept.
    pub failure_widening: f64,
    /// Largest standard deviation the widening may reach on any feature, m.
    pub max_std_m: f64,
    /// How far the safety layer retreats along the insertion axis, m.
    pub retreat_m: f64,
    /// Capacity of the exploration log (records beyond it are counted, not stored).
    pub log_capacity: usize,
    /// How long the F/T reading is averaged at the start (the tool in free space) into the
    /// offset subtracted from every later reading, s (0: no tare).
    pub tare_s: f64,
    /// A Finish needs the estimated target `B` within this many standard deviations
    /// (Mahalanobis, on `B`'s marginal of the initial belief) of the initial belief's `B`: an
    /// estimate that ran off to explain a contact on the face beside the hole as the seat is
    /// not credible enough to stop on (infinity: no gate).
    pub finish_gate_sigmas: f64,
    /// What the controller is told of the object's motion (`None`: a static object). With it
    /// the strategy fits the motion online ([`crate::motion`]), moves the belief with it
    /// between explorations, and aims at a target that moves with the object: (61) sees the
    /// target's velocity, and the approach matches the object's motion.
    #[serde(default)]
    pub motion: Option<MotionConfig>,
    /// On a seat contact, hand the rest of the approach to the impedance
    /// ([`CartesianController::jump_reference`]): the seat force reaches `F_d` in tens of
    /// milliseconds instead of rising at `K_d` times the approach speed.
    pub jump_when_seated: bool,
    /// Recovery from a landing on the face beside the mouth ([`crate::search`]).
    #[serde(default)]
    pub face_search: FaceSearchConfig,
    /// After Finish the tool is released (no desired force) and retracted this far back along
    /// the insertion axis, m.
    pub retract_m: f64,
    /// The robot servo's reference filter, when the robot has one (a UR's servoj): the
    /// object's fitted motion goes to the commanded target through the filter's inverse
    /// ([`ServoFilter::inverse`], half a hold period ahead), so the arm, which follows its
    /// command late (by about the lookahead time), meets the moving object where it is.
    /// `None` (the default): the motion as it is. The object's velocity the contact detection
    /// compares against is the present one either way.
    pub servo_feedforward: Option<ServoFilter>,
}

msp_types::validated_serde!(MspConfig);

impl MspConfig {
    /// Checks every value (the nested configs with their own checks).
    ///
    /// # Errors
    /// [`ControlError::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        self.exploration.validate()?;
        check_config("msp.failure_widening", self.failure_widening, 1.0, false)?;
        check_config("msp.retreat_m", self.retreat_m, 0.0, false)?;
        check_config("msp.max_std_m", self.max_std_m, 0.0, true)?;
        check_config("msp.tare_s", self.tare_s, 0.0, false)?;
        self.face_search.validate()?;
        check_config("msp.retract_m", self.retract_m, 0.0, false)?;
        if let Some(f) = &self.servo_feedforward {
            f.validate()?;
        }
        if let Some(m) = &self.motion {
            m.validate()?;
        }
        if self.finish_gate_sigmas.is_nan() || self.finish_gate_sigmas <= 0.0 {
            return Err(ControlError::Config {
                field: "msp.finish_gate_sigmas".into(),
                value: self.finish_gate_sigmas,
                requirement: "must be > 0 (infinity for no gate)",
            });
        }
        Ok(())
    }
}

impl Default for MspConfig {
    /// The crates' defaults; widen by 2 on failure up to 20 mm standard deviation, retreat
    /// 2 mm, log 4096 explorations, tare the F/T sensor over the first 20 ms, Finish only
    /// with `B` within 3 standard deviations of the initial belief's.
    fn default() -> Self {
        Self {
            estimator: EstimatorConfig::default(),
            corrector: CorrectorConfig::default(),
            decision: DecisionConfig::default(),
            placement: CorrectionPlacement::Target,
            exploration: ExplorationConfig::default(),
            failure_widening: 2.0,
            max_std_m: 0.02,
            retreat_m: 2e-3,
            log_capacity: 4096,
            tare_s: 0.02,
            finish_gate_sigmas: 3.0,
            motion: None,
            jump_when_seated: true,
            face_search: FaceSearchConfig::default(),
            retract_m: 0.02,
            servo_feedforward: None,
        }
    }
}

/// What triggered an exploration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Trigger {
    /// A contact past its impact transient, or one that has slid `min_move_m` since the last
    /// exploration.
    Touch(Contact),
    /// A contact whose force has been steady, and the end still, for `settle_s`: the only
    /// exploration that may decide Finish.
    Settled(Contact),
    /// A contact that made the safety layer retreat (its force reached `F_max`).
    Overload(Contact),
    /// A contact that ended before it settled (its peak-force sample is used).
    Bounce(Contact),
    /// A camera frame.
    Vision,
    /// The end at rest in free space.
    Stall,
}

/// One exploration: what was measured, estimated, corrected and decided.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExplorationRecord {
    /// Time of the sample used, s.
    pub t: f64,
    /// What triggered it.
    pub trigger: Trigger,
    /// The end position used, m.
    pub x_end: Vector2<f64>,
    /// The force used, N.
    pub f_e: Vector2<f64>,
    /// The estimator's mean `X_d0` (13), or `None` when the update failed.
    pub estimate: Option<[f64; 6]>,
    /// Effective sample size of the update.
    pub effective_sample_size: Option<f64>,
    /// The corrected features `mu_z^t` (44) and target `X_e^t` (45).
    pub corrected: Option<[f64; 6]>,
    /// The target sent to the controller afterwards, m.
    pub target: Vector2<f64>,
    /// The fused masses, and the verdict they give (Unfinish unless `decided`).
    pub decision: DecisionRecord,
    /// Whether this exploration made a decision (a settled contact).
    pub decided: bool,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Episode {
    Free {
        still_since: Option<f64>,
    },
    Contact {
        onset: Sample,
        onset_velocity: Vector2<f64>,
        peak: Sample,
        reference: Sample,
        /// The filtered axial force at `reference`, N.
        reference_axial_n: f64,
        explored_at: Option<Vector2<f64>>,
        /// Whether a settled exploration was taken in this settling window, and whether its
        /// force was inside (F_preload, F_max) then.
        settled_explored: Option<bool>,
    },
}

/// The running mean of the F/T reading over the tare window.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Tare {
    start: Option<f64>,
    done: bool,
    samples: u64,
    offset: Vector2<f64>,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    t: f64,
    x_end: Vector2<f64>,
    f_e: Vector2<f64>,
    contact: Option<Contact>,
}

impl Sample {
    fn of<const N: usize>(frame: &SensorFrame<N, 2>) -> Self {
        Self {
            t: frame.t,
            x_end: frame.x_end,
            f_e: frame.f_e,
            contact: frame.contact,
        }
    }
}

/// The MSP strategy as a controller: perception and decision around a
/// [`CartesianController`].
pub struct MspController<R, G, const N: usize> {
    inner: CartesianController<R, N, 2>,
    estimator: Estimator,
    corrector: Corrector,
    decider: Decider,
    config: MspConfig,
    task: TaskSpec,
    rng: G,
    belief: FeatureBelief,
    episode: Episode,
    /// The measured force through the first-order low-pass of `force_filter_s`, N.
    filtered_force: Vector2<f64>,
    tare: Tare,
    last_force_t: Option<f64>,
    last_vision: Option<f64>,
    last_exploration_t: Option<f64>,
    in_range_since: Option<f64>,
    /// Running variance of the axial force about its filtered value, N^2.
    ripple_variance: f64,
    /// `B` of the initial belief and the inverse of its marginal covariance (the Finish gate).
    initial_target: Vector2<f64>,
    initial_target_precision: nalgebra::Matrix2<f64>,
    decision: Option<Decision>,
    retreating: bool,
    /// The object's fitted motion, when the controller was told of one.
    motion: Option<HarmonicMotion>,
    /// When the last seated position was given to the motion model.
    last_seated_observation: Option<f64>,
    /// The capture time of the last camera frame given to the motion model.
    last_motion_vision: Option<f64>,
    /// The object's fitted motion at the current period (zero for a static object).
    motion_now: CartesianReference<2>,
    /// The object's fitted motion through the servo's inverse (`servo_feedforward`): what the
    /// commanded target follows.
    motion_led: CartesianReference<2>,
    /// The time the belief refers to (the object has moved since by the motion model's
    /// displacement).
    belief_t: f64,
    /// Where the controller aims: a target in the fixed frame at a time (the motion model
    /// carries it along with the object from then).
    aim: (Vector2<f64>, f64),
    /// The aim of the last correction (the retreat returns to it).
    corrected_aim: (Vector2<f64>, f64),
    /// While the object's motion is still being learnt before the first contact: where the
    /// tool waits (a point in the fixed frame at a time, carried with the object like the aim).
    hold: Option<(Vector2<f64>, f64)>,
    /// The hold is over (or there is none): it never starts again.
    hold_done: bool,
    /// The capture time of the latest camera frame seen, and when it arrived, s.
    vision_arrival: Option<(f64, f64)>,
    /// The search along the face, while one runs.
    search: Option<FaceSearch>,
    /// Searches started.
    searches: u32,
    /// The tool was released after Finish.
    released: bool,
    log: Vec<ExplorationRecord>,
    explorations: u64,
    failures: u64,
    retreats: u64,
}

impl<R: Robot<N, 2>, G: Rng, const N: usize> MspController<R, G, N> {
    /// The strategy around `inner`, starting from the initial belief `initial` (4) (the camera's
    /// features and error; its target is set as the first `X_e`), for task `task`, drawing
    /// particles from `rng`.
    ///
    /// # Errors
    /// When a config is invalid.
    pub fn new(
        mut inner: CartesianController<R, N, 2>,
        config: MspConfig,
        task: TaskSpec,
        initial: FeatureBelief,
        rng: G,
    ) -> Result<Self> {
        config.validate()?;
        let initial_target = Vector2::new(initial.mean()[2], initial.mean()[3]);
        let initial_target_precision = initial
            .covariance()
            .fixed_view::<2, 2>(2, 2)
            .into_owned()
            .try_inverse()
            .ok_or_else(|| {
                ControlError::Types(msp_types::Error::NotPositiveDefinite {
                    field: "initial.covariance[B]".into(),
                    reason: "B's marginal must be invertible",
                })
            })?;
        let prior = msp_types::HoleFeatures::from_vector(initial.mean())?;
        let estimator = Estimator::new(config.estimator).map_err(|e| ControlError::Component {
            component: "estimator",
            message: e.to_string(),
        })?;
        let corrector = Corrector::with_prior(config.corrector, prior).map_err(|e| {
            ControlError::Component {
                component: "corrector",
                message: e.to_string(),
            }
        })?;
        let decider =
            Decider::new(config.decision.clone()).map_err(|e| ControlError::Component {
                component: "decider",
                message: e.to_string(),
            })?;
        inner.set_target(*prior.target())?;
        inner.set_desired_force(Vector2::new(-task.f_desired(), 0.0))?;
        let motion = config
            .motion
            .map(|m| HarmonicMotion::new(m, prior.target()))
            .transpose()?;
        let log = Vec::with_capacity(config.log_capacity);
        let hold_done = config.motion.is_none_or(|m| m.observe_max_s <= 0.0);
        let mut msp = Self {
            inner,
            estimator,
            corrector,
            decider,
            config,
            task,
            rng,
            belief: initial,
            episode: Episode::Free { still_since: None },
            filtered_force: Vector2::zeros(),
            tare: Tare::default(),
            last_force_t: None,
            last_vision: None,
            last_exploration_t: None,
            in_range_since: None,
            ripple_variance: 0.0,
            initial_target,
            initial_target_precision,
            decision: None,
            retreating: false,
            motion,
            last_seated_observation: None,
            last_motion_vision: None,
            motion_now: CartesianReference::at_rest(Vector2::zeros()),
            motion_led: CartesianReference::at_rest(Vector2::zeros()),
            belief_t: 0.0,
            aim: (*prior.target(), 0.0),
            corrected_aim: (*prior.target(), 0.0),
            hold: None,
            hold_done,
            vision_arrival: None,
            search: None,
            searches: 0,
            released: false,
            log,
            explorations: 0,
            failures: 0,
            retreats: 0,
        };
        msp.move_guard();
        Ok(msp)
    }

    /// The current belief over the features (the next prior).
    pub fn belief(&self) -> &FeatureBelief {
        &self.belief
    }

    /// The inner Cartesian controller (its target is the latest `X_e^t`).
    pub fn inner(&self) -> &CartesianController<R, N, 2> {
        &self.inner
    }

    /// The target the strategy aims at now, in the task frame: the inner controller's target
    /// carried with the object's fitted motion at the present time (the commanded target
    /// runs ahead of it through the servo's inverse with `servo_feedforward`).
    pub fn aimed_target(&self) -> Vector2<f64> {
        self.inner.target() + self.motion_now.x
    }

    /// The exploration log (up to `log_capacity` records).
    pub fn log(&self) -> &[ExplorationRecord] {
        &self.log
    }

    /// Number of explorations taken.
    pub fn explorations(&self) -> u64 {
        self.explorations
    }

    /// Number of explorations whose estimator update failed (the prior was kept).
    pub fn failures(&self) -> u64 {
        self.failures
    }

    /// Number of safety retreats.
    pub fn retreats(&self) -> u64 {
        self.retreats
    }

    /// Watches the frame for the end of an exploration; returns the sample and its trigger.
    fn detect(&mut self, frame: &SensorFrame<N, 2>) -> Option<(Sample, Trigger, Vector2<f64>)> {
        let c = self.config.exploration;
        let force = frame.f_e.norm();
        let sample = Sample::of(frame);
        let filtered = self.filtered_force;
        // The axial force: the push back out of the hole along the insertion axis (axis 0).
        let axial = -filtered[0];
        // A settled contact with a force inside (F_preload, F_max) waits until the force has
        // held there for the settling time, as the ground truth's "finished" does, so a
        // decision is never taken on a force still rising through the preload.
        let in_range = self.in_range_since.is_some();
        let in_range_for = self.in_range_since.map_or(0.0, |t0| frame.t - t0);
        let object_velocity = self.motion_now.xd;
        match &mut self.episode {
            Episode::Free { still_since } => {
                if force >= c.contact_on_n {
                    self.episode = Episode::Contact {
                        onset: sample,
                        onset_velocity: frame.xd_end,
                        peak: sample,
                        reference: sample,
                        reference_axial_n: axial,
                        explored_at: None,
                        settled_explored: None,
                    };
                    return None;
                }
                if (frame.xd_end - object_velocity).norm() < c.still_speed_m_s {
                    let since = *still_since.get_or_insert(frame.t);
                    if frame.t - since >= c.stall_s {
                        *still_since = None;
                        return Some((sample, Trigger::Stall, frame.xd_end));
                    }
                } else {
                    *still_since = None;
                }
                None
            }
            Episode::Contact {
                onset,
                onset_velocity,
                peak,
                reference,
                explored_at,
                settled_explored,
                ..
            } => {
                let approach = *onset_velocity;
                if force < c.contact_off_n {
                    let unexplored = explored_at.is_none();
                    let peak = *peak;
                    self.episode = Episode::Free { still_since: None };
                    return match (unexplored, peak.contact) {
                        (true, Some(contact)) => Some((peak, Trigger::Bounce(contact), approach)),
                        _ => None,
                    };
                }
                if force > peak.f_e.norm() {
                    *peak = sample;
                }
                let contact = frame.contact?;
                // A settled contact: the only exploration that may decide Finish.
                let held = !in_range || in_range_for >= c.settle_s;
                // Once per settling window, and once more if the force has since come to hold
                // inside the range (a steady force drifting slowly into it).
                let due = match *settled_explored {
                    None => true,
                    Some(was_in_range) => !was_in_range && in_range && held,
                };
                if due && frame.t - reference.t >= c.settle_s && held {
                    *settled_explored = Some(in_range);
                    *explored_at = Some(frame.x_end);
                    // The settled force is the filtered one (a noisy sensor's single sample
                    // says less about a steady contact than its recent mean).
                    let settled = Sample {
                        f_e: filtered,
                        ..sample
                    };
                    return Some((settled, Trigger::Settled(contact), approach));
                }
                // A touch: the first once past the impact transient, then one per `min_move_m`
                // of travel along the contact (a sliding contact keeps informing the estimate).
                let due = match explored_at {
                    None => frame.t - onset.t >= c.touch_delay_s,
                    Some(p) => (frame.x_end - *p).norm() >= c.min_move_m,
                };
                if due {
                    *explored_at = Some(frame.x_end);
                    return Some((sample, Trigger::Touch(contact), approach));
                }
                None
            }
        }
    }

    /// Restarts the settling window of a contact whenever the end moves or the filtered axial
    /// force leaves its tolerance; runs every control period (explorations may be held back by
    /// `min_interval_s`, the settling clock is not).
    fn track_settling(&mut self, frame: &SensorFrame<N, 2>) {
        let c = self.config.exploration;
        let axial = -self.filtered_force[0];
        let object_velocity = self.motion_now.xd;
        // How far the end has moved on the object since the settling window began.
        let drift = match &self.episode {
            Episode::Contact { reference, .. } => {
                let then = reference.x_end - self.displacement(reference.t).x;
                (frame.x_end - self.motion_now.x - then).norm()
            }
            Episode::Free { .. } => 0.0,
        };
        if let Episode::Contact {
            reference,
            reference_axial_n,
            settled_explored,
            ..
        } = &mut self.episode
        {
            // At rest relative to the object (a tool seated in a moving hole moves with it):
            // slow, or within the band where the window began.
            let moving = (frame.xd_end - object_velocity).norm() >= c.still_speed_m_s
                && drift > c.still_band_m;
            let tolerance = c
                .settle_tolerance_n
                .max(c.settle_relative * reference_axial_n.abs());
            if moving || (axial - *reference_axial_n).abs() > tolerance {
                *reference = Sample::of(frame);
                *reference_axial_n = axial;
                *settled_explored = None;
            }
        }
    }

    /// Explore, correct, decide: one pass of Fig. 2.
    fn explore(
        &mut self,
        now: f64,
        sample: Sample,
        trigger: Trigger,
        velocity: Vector2<f64>,
        vision: Option<msp_types::Vision>,
    ) -> Result<()> {
        self.explorations += 1;
        self.last_exploration_t = Some(now);
        // The object moved since the belief's time: carry the belief along (a shared
        // translation of every corner, by the fitted motion).
        let shift = self.motion_now.x - self.displacement(self.belief_t).x;
        if shift != Vector2::zeros() {
            let mean = shifted(self.belief.mean(), &shift);
            self.belief = FeatureBelief::new(mean, *self.belief.covariance())?;
        }
        self.belief_t = now;
        let measurement = match &vision {
            Some(v) => Measurement::from_reading(sample.x_end, v),
            None => Measurement {
                x_end: sample.x_end,
                force: sample.f_e,
                contact: sample.contact,
                vision: None,
                vision_covariance: None,
            },
        };
        // An update that fails (no particle explains the measurement) keeps the prior.
        let estimate: Option<Estimate> = self
            .estimator
            .update(&self.belief, &measurement, &mut self.rng)
            .ok();
        // The corrections compare this exploration with the last (rule 1's hold, rule 2's
        // slide): on a moving object that holds only in the object's frame, so the estimate,
        // the end and its velocity go to the corrector relative to the object's fitted motion
        // now, and its target comes back into the task frame. (In the task frame a platform
        // moving the hole along the axis made rule 1 hold a depth the hole had left, up to
        // twice the amplitude away.)
        let object = self.motion_now;
        let observation = Observation::new(sample.x_end - object.x, velocity - object.xd)
            .with_contact(sample.contact)
            .with_previous_decision(self.decision)
            .with_preload_reached(self.task.force_satisfied(sample.f_e.norm()));
        let correction: Option<Correction> = match &estimate {
            Some(e) => self
                .corrector
                .step(&shifted(e.mean(), &-object.x), &observation)
                .ok(),
            None => None,
        };
        let corrected_mean = correction.as_ref().map(|c| shifted(&c.mean(), &object.x));
        let corrected_target = correction.as_ref().map(|c| c.target() + object.x);
        match (&estimate, corrected_mean, corrected_target) {
            (Some(e), Some(mean), Some(target)) => {
                self.belief = match self.config.placement {
                    CorrectionPlacement::Target => e.belief,
                    CorrectionPlacement::Prior => FeatureBelief::new(mean, *e.belief.covariance())?,
                };
                self.aim = (target, now);
                self.corrected_aim = self.aim;
                self.inner.set_target(target - self.motion_now.x)?;
                // Seated: the impedance takes the force to F_d from here, not the slow
                // reference.
                if self.config.jump_when_seated
                    && matches!(
                        trigger,
                        Trigger::Touch(Contact::Seat) | Trigger::Settled(Contact::Seat)
                    )
                {
                    self.inner.jump_reference();
                }
            }
            _ => {
                self.failures += 1;
                let cov = self.belief.covariance();
                let largest = cov.diagonal().max();
                let cap = self.config.max_std_m * self.config.max_std_m;
                let factor = self.config.failure_widening.min((cap / largest).max(1.0));
                let widened = cov * factor;
                self.belief = FeatureBelief::new(*self.belief.mean(), widened)?;
            }
        }
        self.move_guard();
        let target = *self.inner.target();
        // The position evidence of the decision: the end against the estimated target. With
        // the corrections on the commanded target only, that is the filter's own estimate
        // (rule 1's push past it steers the tool; it is no evidence of where `B` is); as
        // printed, the corrected target.
        let estimated = match self.config.placement {
            CorrectionPlacement::Target => {
                Vector2::new(self.belief.mean()[2], self.belief.mean()[3])
            }
            CorrectionPlacement::Prior => target,
        };
        // Where the tool meets the surface: a compliant contact lets the end sink `F / k`
        // past it (2 mm at 6 N on the UR3 rows' 3e3 N/m chain), which is no distance from
        // the target (the ground truth judges the seat the same way).
        let compliance = self.config.estimator.position.contact_compliance_m_per_n;
        let error = sample.x_end + sample.f_e * compliance - estimated;
        let force =
            ForceReading::from_vectors(sample.f_e.as_slice(), &[1.0, 0.0]).map_err(|e| {
                ControlError::Component {
                    component: "decider",
                    message: e.to_string(),
                }
            })?;
        let assessment: Assessment =
            self.decider
                .decide(error.as_slice(), force)
                .map_err(|e| ControlError::Component {
                    component: "decider",
                    message: e.to_string(),
                })?;
        // Only a settled contact can finish the task: a bounce, a stall or a camera frame says
        // nothing about a seated preload (the brief: decide once the contact has settled).
        let settled = matches!(trigger, Trigger::Settled(_));
        // And only once the filtered axial force has held inside the range (narrowed by the
        // margin) for the settling time: a contact settled just below the range is explored,
        // and its verdict is Unfinish whatever the fused masses say.
        let held = self
            .in_range_since
            .is_some_and(|t0| now - t0 >= self.config.exploration.settle_s);
        // And only with an estimate of `B` that stays credible against the initial belief.
        let offset = estimated - self.initial_target;
        let credible = offset.dot(&(self.initial_target_precision * offset))
            <= self.config.finish_gate_sigmas * self.config.finish_gate_sigmas;
        let record = decision_record(&assessment, settled && held && credible)?;
        // Only a settled contact's verdict is a decision: it stops the task on Finish, and
        // rule 1 of the next correction reads it (an unsettled contact's masses are logged).
        if settled {
            self.decision = Some(record.decision());
        }
        if self.log.len() < self.log.capacity() {
            self.log.push(ExplorationRecord {
                t: sample.t,
                trigger,
                x_end: sample.x_end,
                f_e: sample.f_e,
                estimate: estimate.map(|e| vector6(e.mean())),
                effective_sample_size: estimate.map(|e| e.effective_sample_size),
                corrected: corrected_mean.map(|m| vector6(&m)),
                target,
                decision: record,
                decided: settled,
            });
        }
        Ok(())
    }
}

/// The feature vector `v` with every corner moved by `d`.
fn shifted(v: &msp_types::FeatureVector, d: &Vector2<f64>) -> msp_types::FeatureVector {
    let mut out = *v;
    for i in 0..3 {
        out[2 * i] += d[0];
        out[2 * i + 1] += d[1];
    }
    out
}

fn vector6(v: &msp_types::FeatureVector) -> [f64; 6] {
    [v[0], v[1], v[2], v[3], v[4], v[5]]
}

/// The msp-types record of an msp-evidence assessment (total conflict: all mass on Theta);
/// Unfinish whatever the masses unless the contact had settled.
fn decision_record(a: &Assessment, settled: bool) -> Result<DecisionRecord> {
    let decision = match a.decision {
        msp_evidence::decision::Decision::Finish if settled => Decision::Finish,
        _ => Decision::Unfinish,
    };
    let (f, u, t) = a
        .fused
        .map_or((0.0, 0.0, 1.0), |m| (m.finish, m.unfinish, m.either));
    // Round-off can leave the sum a few ulps from 1; renormalise before validating.
    let sum = f + u + t;
    Ok(DecisionRecord::new(
        decision,
        f / sum,
        u / sum,
        t / sum,
        a.conflict.clamp(0.0, 1.0),
    )?)
}

impl<R: Robot<N, 2>, G: Rng, const N: usize> Controller<N, 2> for MspController<R, G, N> {
    type Error = ControlError;

    fn step(&mut self, raw: &SensorFrame<N, 2>) -> Result<Command<N, 2>> {
        raw.validate()?;
        let tared = self.tare(raw);
        let frame = &tared;
        self.observe_motion(frame)?;
        // The object's fitted motion now, computed once per period for every use below.
        self.motion_now = self.displacement(frame.t);
        self.motion_led = match (&self.config.servo_feedforward, &self.motion) {
            (Some(f), Some(m)) => f.inverse(&m.displacement(frame.t + 0.5 * f.hold_s), m.omega()),
            _ => self.motion_now,
        };
        if self.decision == Some(Decision::Finish) {
            if !self.released {
                // Finished: from the next period on, release the tool (no desired force) and
                // retract it along the axis, as a cell does before the next part.
                self.released = true;
                self.inner.set_desired_force(Vector2::zeros())?;
                let back = frame.x_end - Vector2::new(self.config.retract_m, 0.0);
                self.aim = (back, frame.t);
            }
            self.apply_aim()?;
            return self.inner.compute(frame);
        }
        self.filter_force(frame);
        self.track_settling(frame);
        self.update_hold(frame)?;
        // How long the filtered axial force has been inside (F_preload, F_max), narrowed by
        // the margin on both sides, tracked every step.
        let axial = -self.filtered_force[0];
        let e = &self.config.exploration;
        let margin = e
            .preload_margin_n
            .max(e.ripple_sigmas * self.ripple_variance.sqrt());
        if axial > self.task.f_preload() + margin && axial < self.task.f_max() - margin {
            self.in_range_since.get_or_insert(frame.t);
        } else {
            self.in_range_since = None;
        }
        // Safety: never push past F_max. The overload is itself a contact worth exploring;
        // then back off along the axis with no desired force until the contact releases.
        let force = frame.f_e.norm();
        let rested = self
            .last_exploration_t
            .is_none_or(|t| frame.t - t >= self.config.exploration.min_interval_s);
        if force >= self.task.f_max() && !self.retreating {
            // An overload ends a search (the retreat takes over).
            self.search = None;
            if let (Some(contact), true) = (frame.contact, rested) {
                self.explore(
                    frame.t,
                    Sample::of(frame),
                    Trigger::Overload(contact),
                    frame.xd_end,
                    None,
                )?;
            }
            self.retreating = true;
            self.retreats += 1;
            self.episode = Episode::Free { still_since: None };
            let back = frame.x_end - Vector2::new(self.config.retreat_m, 0.0);
            self.aim = (back, frame.t);
            self.inner.set_desired_force(Vector2::zeros())?;
        } else if self.retreating && force < self.config.exploration.contact_off_n {
            self.retreating = false;
            self.aim = self.corrected_aim;
            self.inner
                .set_desired_force(Vector2::new(-self.task.f_desired(), 0.0))?;
        }
        let rested = self
            .last_exploration_t
            .is_none_or(|t| frame.t - t >= self.config.exploration.min_interval_s);
        if !self.retreating && self.face_search(frame)? {
            self.apply_aim()?;
            return self.inner.compute(frame);
        }
        if !self.retreating && rested {
            let fresh_vision = frame
                .vision
                .filter(|v| self.last_vision != Some(v.t_capture));
            if let Some(v) = fresh_vision {
                self.last_vision = Some(v.t_capture);
                self.explore(
                    frame.t,
                    Sample::of(frame),
                    Trigger::Vision,
                    frame.xd_end,
                    Some(v),
                )?;
            } else if let Some((sample, trigger, velocity)) = self.detect(frame) {
                self.explore(frame.t, sample, trigger, velocity, None)?;
            }
        }
        self.apply_aim()?;
        self.inner.compute(frame)
    }

    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    fn decision(&self) -> Option<Decision> {
        self.decision
    }
}

impl<R: Robot<N, 2>, G: Rng, const N: usize> MspController<R, G, N> {
    /// The frame with the F/T offset removed: over the first `tare_s` of the run (the tool
    /// in free space, before the approach meets anything) the mean reading is the offset,
    /// subtracted from every reading (a reading of `contact_on_n` or more ends the tare early:
    /// a contact is no offset).
    fn tare(&mut self, frame: &SensorFrame<N, 2>) -> SensorFrame<N, 2> {
        let t0 = *self.tare.start.get_or_insert(frame.t);
        if !self.tare.done {
            // A reading that looks like a contact is no offset: it ends the tare.
            if frame.t - t0 >= self.config.tare_s
                || (frame.f_e - self.tare.offset).norm() >= self.config.exploration.contact_on_n
            {
                self.tare.done = true;
            } else {
                self.tare.samples += 1;
                self.tare.offset += (frame.f_e - self.tare.offset) / self.tare.samples as f64;
            }
        }
        SensorFrame {
            f_e: frame.f_e - self.tare.offset,
            ..*frame
        }
    }

    /// The F/T offset the tare measured, N (zero before it and with `tare_s = 0`).
    pub fn tare_offset(&self) -> &Vector2<f64> {
        &self.tare.offset
    }

    /// Low-passes the measured force (first order, time constant `force_filter_s`, exact for
    /// a reading held over the frame interval).
    fn filter_force(&mut self, frame: &SensorFrame<N, 2>) {
        let tau = self.config.exploration.force_filter_s;
        let alpha = match self.last_force_t {
            Some(t0) if tau > 0.0 => 1.0 - (-(frame.t - t0).max(0.0) / tau).exp(),
            _ => 1.0,
        };
        self.filtered_force += (frame.f_e - self.filtered_force) * alpha;
        // The ripple about the filtered force, averaged over the settling time.
        let window = self.config.exploration.settle_s;
        let beta = match self.last_force_t {
            Some(t0) if window > 0.0 => 1.0 - (-(frame.t - t0).max(0.0) / window).exp(),
            _ => 1.0,
        };
        let d = frame.f_e[0] - self.filtered_force[0];
        self.ripple_variance += (d * d - self.ripple_variance) * beta;
        self.last_force_t = Some(frame.t);
    }

    /// Moves the guard of the inner controller's approach (if it has one) to the current
    /// belief, on the lateral line of the current target.
    fn move_guard(&mut self) {
        let lateral = self.inner.target()[1];
        let Some(config) = self.inner.approach().map(|a| *a.config()) else {
            return;
        };
        // A mean that is not a valid triangle (possible in principle for a widely spread
        // cloud) keeps the old guards.
        let guard = crate::approach::guard_depth(&self.belief, lateral, &config);
        let mouth = crate::approach::mouth_guard_depth(&self.belief, &config);
        if let Some(a) = self.inner.approach_mut() {
            if let Ok(depth) = guard {
                a.set_guard_depth(depth);
            }
            if let Ok(depth) = mouth {
                a.set_mouth_guard_depth(depth);
            }
        }
    }

    /// Recognises a landing on the face and runs the search along it (see [`crate::search`]);
    /// returns whether a search is running this period (the explorations wait meanwhile).
    fn face_search(&mut self, frame: &SensorFrame<N, 2>) -> Result<bool> {
        let (depth, lateral) = (frame.x_end[0], frame.x_end[1]);
        if let Some(search) = self.search.as_mut() {
            match search.step(frame.t, depth, lateral) {
                SearchStep::Sweep { lateral_m } => {
                    self.aim = (Vector2::new(search.face_depth_m(), lateral_m), frame.t);
                    return Ok(true);
                }
                SearchStep::Entered { lateral_m } => {
                    // The mouth is under the tool: the belief's triangle moves there across
                    // the axis, and the approach resumes towards its B.
                    let shift = Vector2::new(0.0, lateral_m - self.belief.mean()[3]);
                    let mean = shifted(self.belief.mean(), &shift);
                    self.belief = FeatureBelief::new(mean, *self.belief.covariance())?;
                    self.aim = (Vector2::new(mean[2], mean[3]), frame.t);
                    self.corrected_aim = self.aim;
                }
                SearchStep::GaveUp => self.aim = self.corrected_aim,
            }
            self.search = None;
            self.inner
                .set_desired_force(Vector2::new(-self.task.f_desired(), 0.0))?;
            return Ok(false);
        }
        let c = self.config.face_search;
        let axial = frame.contact == Some(Contact::Seat)
            && frame.f_e.norm() >= self.config.exploration.contact_on_n;
        if !axial || self.searches >= c.max_searches {
            return Ok(false);
        }
        let m = self.belief.mean();
        let rim = m[0].min(m[4]);
        let std = self.belief.covariance()[(2, 2)].max(0.0).sqrt();
        if FaceSearch::landed(&c, depth, m[2], rim, std) {
            self.search = Some(FaceSearch::start(c, frame.t, depth, lateral)?);
            self.searches += 1;
            self.inner
                .set_desired_force(Vector2::new(-c.force_n, 0.0))?;
            self.aim = (Vector2::new(depth, lateral), frame.t);
            return Ok(true);
        }
        Ok(false)
    }

    /// Searches along the face started so far.
    pub fn face_searches(&self) -> u32 {
        self.searches
    }

    /// The object's displacement at `t` by the fitted motion (zero for a static object).
    fn displacement(&self, t: f64) -> CartesianReference<2> {
        self.motion.as_ref().map_or_else(
            || CartesianReference::at_rest(Vector2::zeros()),
            |m| m.displacement(t),
        )
    }

    /// Feeds the motion model: every fresh camera frame's `B` (at its capture time), and the
    /// seat's position (the end less the contact's penetration) while the tool is seated.
    fn observe_motion(&mut self, frame: &SensorFrame<N, 2>) -> Result<()> {
        let Some(motion) = self.motion.as_mut() else {
            return Ok(());
        };
        let config = *motion.config();
        let before = motion.displacement(frame.t);
        let mut observed = false;
        if let Some(v) = frame
            .vision
            .filter(|v| self.last_motion_vision != Some(v.t_capture))
        {
            self.last_motion_vision = Some(v.t_capture);
            // B's uncertainty along the motion: the image's when the reading carries it and
            // the estimator takes the image's Sigma, sigma_v otherwise.
            let vision = &self.config.estimator.vision;
            let sigma = match (vision.sigma, &v.covariance) {
                // Floored as the estimator floors its belief: no observation is surer.
                (msp_estimate::VisionSigma::Image, Some(c)) => motion
                    .std_along(&c.fixed_view::<2, 2>(2, 2).into_owned())
                    .max(self.config.estimator.floor_std_m),
                _ => vision.sigma_v_m,
            };
            let b = Vector2::new(v.features[2], v.features[3]);
            motion.observe(v.t_capture, &b, sigma)?;
            observed = true;
        }
        let due = self
            .last_seated_observation
            .is_none_or(|t| frame.t - t >= config.seated_interval_s);
        if due
            && frame.contact == Some(Contact::Seat)
            && frame.f_e.norm() >= self.config.exploration.contact_on_n
        {
            let compliance = self.config.estimator.position.contact_compliance_m_per_n;
            let seat = frame.x_end + frame.f_e * compliance;
            motion.observe(frame.t, &seat, config.seated_std_m)?;
            self.last_seated_observation = Some(frame.t);
            observed = true;
        }
        if observed {
            // A new fit moves the estimate of the object, not the object: the command stays
            // continuous and converges to the new estimate at the reference filter's pace.
            let after = motion.displacement(frame.t);
            let delta = CartesianReference {
                x: after.x - before.x,
                xd: after.xd - before.xd,
                xdd: after.xdd - before.xdd,
            };
            self.inner.shift_target_frame(&delta)?;
        }
        Ok(())
    }

    /// Holds the tool where it starts, moving with the object, until the object's motion is
    /// known ([`MotionConfig::converged_speed_std_m_s`]), the hold has lasted
    /// [`MotionConfig::observe_max_s`], the camera has gone quiet for
    /// [`MotionConfig::vision_gap_s`], or a contact begins; then never again. While it holds
    /// there is no desired force: in free space (61) would otherwise lead the command
    /// `F_d / K_d` past the target (25 mm), towards the hole.
    fn update_hold(&mut self, frame: &SensorFrame<N, 2>) -> Result<()> {
        if self.hold_done {
            return Ok(());
        }
        let Some(motion) = &self.motion else {
            self.hold_done = true;
            return Ok(());
        };
        let config = *motion.config();
        if self.hold.is_none() {
            self.hold = Some((frame.x_end, frame.t));
            self.inner.set_desired_force(Vector2::zeros())?;
        }
        let since = self.hold.map_or(frame.t, |(_, t)| t);
        if let Some(v) = &frame.vision
            && self
                .vision_arrival
                .is_none_or(|(capture, _)| capture != v.t_capture)
        {
            self.vision_arrival = Some((v.t_capture, frame.t));
        }
        let quiet_since = self.vision_arrival.map_or(since, |(_, at)| at);
        let done = motion.omega() * motion.displacement_std_max() <= config.converged_speed_std_m_s
            || frame.t - since >= config.observe_max_s
            || frame.t - quiet_since >= config.vision_gap_s
            || frame.f_e.norm() >= self.config.exploration.contact_on_n
            || matches!(self.episode, Episode::Contact { .. });
        if done {
            self.hold = None;
            self.hold_done = true;
            self.inner
                .set_desired_force(Vector2::new(-self.task.f_desired(), 0.0))?;
        }
        Ok(())
    }

    /// Whether the tool is waiting for the object's motion to be learnt (see
    /// [`MotionConfig::converged_speed_std_m_s`]).
    pub fn holding(&self) -> bool {
        self.hold.is_some()
    }

    /// Sets the inner controller's target for this period: the aim carried along with the
    /// object from its time, as a fixed target in the object's frame plus the frame's motion
    /// now (through the servo's inverse, with `servo_feedforward`); while the tool holds, the
    /// hold's point instead.
    fn apply_aim(&mut self) -> Result<()> {
        let (target, at) = self.hold.unwrap_or(self.aim);
        self.inner.set_target(target - self.displacement(at).x)?;
        self.inner.set_target_motion(&self.motion_led)
    }
}
