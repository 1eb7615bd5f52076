//! Runs: one [`RunSpec`] through msp-plant's closed loop to a [`RunResult`], and many of them
//! on every core with results that do not depend on the thread count.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use msp_control::{ExplorationRecord, Guarded, SafetyCounts, Trigger};
use msp_plant::{PlantRobot, SimulateOptions, StopReason, World, simulate, simulate_observed};
use msp_types::{Controller, Decision, FeatureVector, HoleFeatures, Robot};

use crate::build::{AnyController, RunController, build, build_ur3};
use crate::metrics::{
    COLLISION_OFF_N, COLLISION_ON_N, Confusion, PEAK_PROMINENCE_N, collisions, force_peaks,
    force_stats, shape_error, tracking,
};
use crate::setting::ControlSetting;
use crate::spec::RunSpec;

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// The controller decided Finish.
    Finished,
    /// The duration elapsed without a Finish.
    Timeout,
    /// The plant or the controller failed part-way (a divergence of the simulated plant, the
    /// message says which): an outcome of the run, not a fault of the batch. Its metrics are
    /// not defined (NaN or empty), as for [`RunStatus::Failed`].
    Diverged(String),
    /// The run could not be run: it could not be built, it panicked, or the worker running it
    /// was lost (the message says which). Such a run makes `cargo xtask scenarios` exit
    /// non-zero.
    Failed(String),
}

impl RunStatus {
    /// Whether the run ended without defined metrics: [`RunStatus::Failed`] or
    /// [`RunStatus::Diverged`] (the report counts it against every bound it belongs to).
    pub fn cut_short(&self) -> bool {
        matches!(self, RunStatus::Failed(_) | RunStatus::Diverged(_))
    }

    /// The message of a run that failed or diverged.
    pub fn message(&self) -> Option<&str> {
        match self {
            RunStatus::Failed(m) | RunStatus::Diverged(m) => Some(m),
            RunStatus::Finished | RunStatus::Timeout => None,
        }
    }
}

/// One exploration of an MSP run, judged against the ground truth at that moment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExplorationPoint {
    /// Time, s.
    pub t_s: f64,
    /// What triggered it (`touch`, `settled`, `overload`, `bounce`, `vision`, `stall`).
    pub trigger: String,
    /// `|X_e^t - B|` after the exploration, mm.
    pub target_error_mm: f64,
    /// `|B_estimate - B|` of the estimate (13) before the corrections, mm (`None`: the update
    /// failed).
    pub raw_target_error_mm: Option<f64>,
    /// `|X_e^t - X_e^(t-1)|`: how far this exploration moved the target, mm.
    pub target_jump_mm: f64,
    /// Largest wall-angle error of the corrected features, degrees (`None`: update failed).
    pub angle_error_deg: Option<f64>,
    /// Largest wall-depth error of the corrected features, mm.
    pub depth_error_mm: Option<f64>,
    /// Largest wall-angle error of the estimate before the corrections, degrees.
    pub raw_angle_error_deg: Option<f64>,
    /// Largest wall-depth error of the estimate before the corrections, mm.
    pub raw_depth_error_mm: Option<f64>,
    /// Whether this exploration made a decision (a settled contact).
    pub decided: bool,
    /// The decision (or the masses' verdict, if not `decided`) was Finish.
    pub finish: bool,
    /// Fused mass on Finish.
    pub m_finish: f64,
    /// The plant's ground truth said finished.
    pub truth_finished: bool,
}

/// A decimated trace of the run, for plots (kept for replica 0 of each grid point).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RunTrace {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// True contact-force magnitude, N.
    pub force_n: Vec<f64>,
    /// `|X_c - X|`, mm.
    pub tracking_mm: Vec<f64>,
    /// `|X_e - B|`: the controller's target against the true target, mm.
    pub target_error_mm: Vec<f64>,
}

/// Everything measured in one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The run.
    pub spec: RunSpec,
    /// How it ended.
    pub status: RunStatus,
    /// Finish decided while the ground truth said finished, within the duration, and the
    /// contact force (at every plant step) never reached `F_max`. (Every method commands a
    /// desired force `F_d` below `F_max`; what can exceed it is the contact force.)
    pub success: bool,
    /// A Finish while the ground truth said unfinished.
    pub false_finish: bool,
    /// Time of the Finish decision, s.
    pub time_to_finish_s: Option<f64>,
    /// First time the plant's ground truth said finished (seated with the preload held for
    /// the dwell), s: the measure for a controller that never decides.
    pub seated_at_s: Option<f64>,
    /// `|X_e - B|` at the end, mm.
    #[serde(deserialize_with = "nan_if_null")]
    pub final_target_error_mm: f64,
    /// `|X - B|`: the tool end against the true target at the end, mm (Fig. 14's "reach the
    /// target position").
    #[serde(deserialize_with = "nan_if_null")]
    pub final_position_error_mm: f64,
    /// Largest move of the target `X_e` at one exploration, mm (Fig. 14's jumps), the first
    /// exploration's included.
    pub max_target_jump_mm: f64,
    /// The same after the first update (the first camera frame moves the target by the whole
    /// initial error, by design), mm.
    #[serde(default)]
    pub max_target_jump_after_first_mm: f64,
    /// Largest wall-angle error of the final belief, degrees (MSP only).
    pub angle_error_deg: Option<f64>,
    /// Largest wall-depth error of the final belief, mm (MSP only).
    pub depth_error_mm: Option<f64>,
    /// Peak contact force over every plant step, N.
    #[serde(deserialize_with = "nan_if_null")]
    pub peak_force_n: f64,
    /// Time with the contact force above `F_max`, s (in 0.1 ms samples).
    #[serde(default, deserialize_with = "nan_if_null")]
    pub time_above_f_max_s: f64,
    /// The largest force the command asked for in contact, N: the measured force plus the
    /// contact stiffness times how deep the command position lies past the tool's end along
    /// the force's push (what the command would press with if held; 0 out of contact).
    #[serde(default, deserialize_with = "nan_if_null")]
    pub peak_commanded_force_n: f64,
    /// Mean contact force above the 2 N filter, N.
    pub mean_contact_force_n: Option<f64>,
    /// Collisions: contact onsets above 2 N.
    pub collisions: u32,
    /// Peak force of each collision, N.
    pub collision_peaks_n: Vec<f64>,
    /// The mean force of each collision, N (Fig. 19's force per collision).
    #[serde(default)]
    pub collision_means_n: Vec<f64>,
    /// After a Finish: the largest contact force while the tool was released and retracted
    /// (the [`RELEASE_S`] after the decision), N.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub release_peak_force_n: Option<f64>,
    /// After a Finish: whether the tool was out of contact (below [`RELEASED_BELOW_N`]) at the
    /// end of the release.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub released: Option<bool>,
    /// Force peaks above 2 N with 1 N prominence (several within one held contact count
    /// separately: Fig. 20's "multiple peaks").
    #[serde(default)]
    pub force_peaks: u32,
    /// RMS of `|X_c - X|`, mm.
    #[serde(deserialize_with = "nan_if_null")]
    pub tracking_rms_mm: f64,
    /// Largest `|X_c - X|`, mm.
    #[serde(deserialize_with = "nan_if_null")]
    pub tracking_max_mm: f64,
    /// Largest step of `X_c` between trace samples (0.1 ms apart), mm.
    #[serde(deserialize_with = "nan_if_null")]
    pub command_max_jump_mm: f64,
    /// Decisions against the ground truth.
    pub confusion: Confusion,
    /// The explorations (MSP only).
    pub explorations: Vec<ExplorationPoint>,
    /// Safety retreats (MSP only).
    pub retreats: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// What the safety layer did (rejected frames, dropped camera readings, bounded commands,
    /// the largest torque sent).
    #[serde(default)]
    pub safety: SafetyCounts,
    /// Why the safety layer stopped the arm, if it did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub safe_stop: Option<msp_control::StopReason>,
    /// The decimated trace (replica 0 of each grid point only).
    pub trace: Option<RunTrace>,
}

/// Reads a number that JSON wrote as `null` (serde_json writes NaN, a failed run's metric, as
/// `null`) back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Trace samples every 0.1 ms of simulated time.
const TRACE_PERIOD_S: f64 = 1e-4;
/// The kept trace: one point per 5 ms.
const KEEP_EVERY: usize = 50;

/// What the runner logs beside the plant's own trace: the controller's command `X_c` at each
/// trace sample (the trace holds time, force and the end position), and the explorations.
struct Observed {
    previous_target: Vector2<f64>,
    command: Vec<Vector2<f64>>,
    explorations: Vec<ExplorationPoint>,
    confusion: Confusion,
    seen: usize,
    trace: Option<RunTrace>,
}

fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}

fn trigger_name(t: &Trigger) -> &'static str {
    match t {
        Trigger::Touch(_) => "touch",
        Trigger::Settled(_) => "settled",
        Trigger::Overload(_) => "overload",
        Trigger::Bounce(_) => "bounce",
        Trigger::Vision => "vision",
        Trigger::Stall => "stall",
    }
}

fn features_error(v: &Option<[f64; 6]>, truth: &HoleFeatures) -> Option<(f64, f64)> {
    let f = HoleFeatures::from_vector(&FeatureVector::from_row_slice(v.as_ref()?)).ok()?;
    let (a, d) = shape_error(&f, truth);
    Some((deg(a), d * 1e3))
}

fn point(
    r: &ExplorationRecord,
    previous_target: Vector2<f64>,
    truth: &HoleFeatures,
    truth_finished: bool,
) -> ExplorationPoint {
    let corrected = features_error(&r.corrected, truth);
    let raw = features_error(&r.estimate, truth);
    ExplorationPoint {
        t_s: r.t,
        trigger: trigger_name(&r.trigger).into(),
        target_error_mm: (r.target - truth.target()).norm() * 1e3,
        raw_target_error_mm: r
            .estimate
            .map(|e| (Vector2::new(e[2], e[3]) - truth.target()).norm() * 1e3),
        target_jump_mm: (r.target - previous_target).norm() * 1e3,
        angle_error_deg: corrected.map(|c| c.0),
        depth_error_mm: corrected.map(|c| c.1),
        raw_angle_error_deg: raw.map(|c| c.0),
        raw_depth_error_mm: raw.map(|c| c.1),
        decided: r.decided,
        finish: r.decision.decision() == Decision::Finish,
        m_finish: r.decision.m_finish(),
        truth_finished,
    }
}

impl Observed {
    fn new(keep_trace: bool, initial_target: Vector2<f64>, samples: usize) -> Self {
        Self {
            previous_target: initial_target,
            command: Vec::with_capacity(samples),
            explorations: Vec::new(),
            confusion: Confusion::default(),
            seen: 0,
            trace: keep_trace.then(|| {
                let n = samples / KEEP_EVERY + 1;
                RunTrace {
                    t_s: Vec::with_capacity(n),
                    force_n: Vec::with_capacity(n),
                    tracking_mm: Vec::with_capacity(n),
                    target_error_mm: Vec::with_capacity(n),
                }
            }),
        }
    }

    /// New exploration records, judged against `truth`: the truth at the first trace sample
    /// after the control step that made them (at most 0.1 ms later; the plant's "finished"
    /// needs a 50 ms dwell, so it does not flip in between), or the final truth for the step
    /// that decided Finish.
    fn take_explorations(
        &mut self,
        log: &[ExplorationRecord],
        truth: &HoleFeatures,
        finished: bool,
    ) {
        for r in log.iter().skip(self.seen) {
            let p = point(r, self.previous_target, truth, finished);
            self.previous_target = r.target;
            if p.decided {
                self.confusion.add(p.finish, finished);
            }
            self.explorations.push(p);
        }
        self.seen = log.len();
    }

    fn observe<P: PlantRobot<N>, R: Robot<N, 2>, const N: usize>(
        &mut self,
        world: &World<P, N>,
        c: &AnyController<R, N>,
    ) {
        let truth = world.truth();
        let xc = c.command_position();
        self.command.push(xc);
        self.take_explorations(c.log(), &truth.features, truth.finished);
        if let Some(trace) = &mut self.trace
            && self.command.len() % KEEP_EVERY == 1
        {
            trace.t_s.push(truth.t);
            trace.force_n.push(truth.contact_force.norm());
            trace.tracking_mm.push((xc - truth.x_end).norm() * 1e3);
            trace
                .target_error_mm
                .push((c.aimed_target() - truth.features.target()).norm() * 1e3);
        }
    }
}

/// A result for a run that could not be run at all.
/// A blank result of `spec` for other modules' tests.
#[cfg(test)]
pub(crate) fn failed_for_tests(spec: &RunSpec) -> RunResult {
    failed(spec, String::new())
}

fn failed(spec: &RunSpec, message: String) -> RunResult {
    cut_short(spec, RunStatus::Failed(message))
}

/// The result of a run whose plant or controller failed part-way.
fn diverged(spec: &RunSpec, message: String) -> RunResult {
    cut_short(spec, RunStatus::Diverged(message))
}

/// A result without metrics, ending in `status`.
fn cut_short(spec: &RunSpec, status: RunStatus) -> RunResult {
    RunResult {
        spec: spec.clone(),
        status,
        success: false,
        false_finish: false,
        time_to_finish_s: None,
        seated_at_s: None,
        final_target_error_mm: f64::NAN,
        final_position_error_mm: f64::NAN,
        max_target_jump_mm: 0.0,
        max_target_jump_after_first_mm: 0.0,
        angle_error_deg: None,
        depth_error_mm: None,
        peak_force_n: f64::NAN,
        time_above_f_max_s: f64::NAN,
        peak_commanded_force_n: f64::NAN,
        mean_contact_force_n: None,
        collisions: 0,
        collision_peaks_n: Vec::new(),
        collision_means_n: Vec::new(),
        release_peak_force_n: None,
        released: None,
        force_peaks: 0,
        tracking_rms_mm: f64::NAN,
        tracking_max_mm: f64::NAN,
        command_max_jump_mm: f64::NAN,
        confusion: Confusion::default(),
        explorations: Vec::new(),
        retreats: 0,
        sim_time_s: 0.0,
        safety: SafetyCounts::default(),
        safe_stop: None,
        trace: None,
    }
}

/// How long a finished run is simulated on while the tool is released and retracted, s.
pub const RELEASE_S: f64 = 0.3;
/// A contact force below this at the end of the release counts as released, N.
pub const RELEASED_BELOW_N: f64 = 0.5;

/// A finished controller during its release: it keeps stepping (its own release and retract)
/// and reports no decision, so the loop runs the release's whole duration.
struct Releasing<'a, C>(&'a mut C);

impl<C: Controller<N, 2>, const N: usize> Controller<N, 2> for Releasing<'_, C> {
    type Error = C::Error;

    fn step(
        &mut self,
        frame: &msp_types::SensorFrame<N, 2>,
    ) -> core::result::Result<msp_types::Command<N, 2>, Self::Error> {
        self.0.step(frame)
    }

    fn period_s(&self) -> f64 {
        self.0.period_s()
    }
}

/// The run's [`crate::spec::Fault`] injected into the frames on their way to the controller
/// (before the safety layer): the plant is untouched, only what the controller reads.
struct Faulty<C> {
    inner: C,
    fault: crate::spec::Fault,
    /// The last F/T reading before a dropout began, with its capture time (both held while it
    /// lasts: a stalled stream).
    frozen: Option<(f64, Vector2<f64>)>,
    /// Frames seen at or after the one-frame faults' time.
    spiked: bool,
    nan_done: bool,
    /// The F/T readings of the last [`crate::spec::Fault::LATENCY_STEP_S`] and a little more,
    /// oldest first (allocated once).
    history: std::collections::VecDeque<(f64, (f64, Vector2<f64>))>,
}

impl<C> Faulty<C> {
    /// The fault injector in front of `inner`, stepped every `period_s`.
    fn new(inner: C, fault: crate::spec::Fault, period_s: f64) -> Self {
        let kept = if fault.includes(crate::spec::Fault::LatencyStep) {
            (crate::spec::Fault::LATENCY_STEP_S / period_s).ceil() as usize + 2
        } else {
            0
        };
        Self {
            inner,
            fault,
            frozen: None,
            spiked: false,
            nan_done: false,
            history: std::collections::VecDeque::with_capacity(kept),
        }
    }

    /// The F/T reading (capture time and value) that arrived `LATENCY_STEP_S` before the frame
    /// at `t` (the oldest kept at first), after recording the frame's own.
    fn delayed(&mut self, t: f64, reading: (f64, Vector2<f64>)) -> (f64, Vector2<f64>) {
        use crate::spec::Fault;
        if self.history.len() == self.history.capacity() {
            self.history.pop_front();
        }
        self.history.push_back((t, reading));
        let due = t - Fault::LATENCY_STEP_S;
        self.history
            .iter()
            .rev()
            .find(|(ti, _)| *ti <= due + 1e-12)
            .or_else(|| self.history.front())
            .map_or(reading, |(_, r)| *r)
    }

    fn inner(&self) -> &C {
        &self.inner
    }

    fn corrupt<const N: usize>(&mut self, f: &mut msp_types::SensorFrame<N, 2>) {
        use crate::spec::Fault;
        let t = f.t;
        let at = 1.2;
        if self.fault.includes(Fault::FtSpike) && !self.spiked && t >= at {
            self.spiked = true;
            f.f_e[0] -= 60.0;
        }
        if self.fault.includes(Fault::FtBiasStep) && t >= 1.0 {
            f.f_e += Vector2::repeat(0.8);
        }
        if self.fault.includes(Fault::FtDropout) {
            if (at..at + 0.05).contains(&t) {
                let (t_force, held) = *self.frozen.get_or_insert((f.t_force, f.f_e));
                f.f_e = held;
                f.t_force = t_force;
            } else if t < at {
                self.frozen = None;
            }
        }
        if self.fault.includes(Fault::NanReading) && !self.nan_done && t >= at {
            self.nan_done = true;
            f.q[0] = f64::NAN;
        }
        if self.fault.includes(Fault::VisionOutlier)
            && let Some(v) = &mut f.vision
            && (0.1..0.3).contains(&v.t_capture)
        {
            for i in 0..3 {
                v.features[2 * i + 1] += 0.02;
            }
        }
        if self.fault.includes(Fault::LatencyStep) {
            // Every frame is recorded; from the step on, the older reading is what arrives.
            let (t_force, late) = self.delayed(t, (f.t_force, f.f_e));
            if t >= Fault::LATENCY_STEP_AT_S {
                f.f_e = late;
                f.t_force = t_force;
            }
        }
        if self.fault.includes(Fault::EncoderBurst) && (at..at + 0.01).contains(&t) {
            // A deterministic burst: each joint off by up to 2 mrad, changing every frame.
            let phase = (t * 1e5).round();
            for i in 0..N {
                f.q[i] += 2e-3 * (phase * (1.0 + i as f64)).sin();
            }
        }
    }
}

impl<C: Controller<N, 2>, const N: usize> Controller<N, 2> for Faulty<C> {
    type Error = C::Error;

    fn step(
        &mut self,
        frame: &msp_types::SensorFrame<N, 2>,
    ) -> core::result::Result<msp_types::Command<N, 2>, Self::Error> {
        if self.fault == crate::spec::Fault::None {
            return self.inner.step(frame);
        }
        let mut f = *frame;
        self.corrupt(&mut f);
        self.inner.step(&f)
    }

    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    fn decision(&self) -> Option<Decision> {
        self.inner.decision()
    }
}

/// Runs one spec. Never panics and never fails: a run that cannot be built comes back with
/// [`RunStatus::Failed`], one whose plant or controller fails part-way with
/// [`RunStatus::Diverged`], each with its message.
pub fn run(spec: &RunSpec) -> RunResult {
    let built = if spec.robot.is_ur3() {
        build_ur3(spec).map(|(w, c)| run_built(spec, w, c))
    } else {
        build(spec).map(|(w, c)| run_built(spec, w, c))
    };
    built.unwrap_or_else(|e| failed(spec, e.to_string()))
}

/// Runs a built world and controller to the end of `spec`.
fn run_built<P: PlantRobot<N>, R: Robot<N, 2>, const N: usize>(
    spec: &RunSpec,
    mut world: World<P, N>,
    controller: RunController<R, N>,
) -> RunResult {
    // Every method's output passes the safety layer.
    let guarded = match Guarded::new(controller, crate::setting::safety_limits::<N>(spec)) {
        Ok(c) => c,
        Err(e) => return failed(spec, format!("safety: {e}")),
    };
    // The run's sensor fault, if any, reaches the controller's frames before the layer.
    let period = guarded.period_s();
    let mut controller = Faulty::new(guarded, spec.fault, period);
    let setting = ControlSetting::of_run(spec);
    let every = ((TRACE_PERIOD_S / setting.plant_step_s).round() as u32).max(1);
    let options = SimulateOptions {
        trace_every_steps: every,
        trace_capacity: (spec.duration_s / TRACE_PERIOD_S) as usize + 2,
    };
    let mut obs = Observed::new(
        spec.replica == 0,
        controller.inner().inner().outer().aimed_target(),
        options.trace_capacity,
    );
    let outcome = simulate_observed(
        &mut world,
        &mut controller,
        spec.duration_s,
        &options,
        |w, c| obs.observe(w, c.inner().inner().outer()),
    );
    let record = match outcome {
        Ok(r) => r,
        Err(e) => return diverged(spec, e.to_string()),
    };
    // The explorations of the last control step (a Finish stops the loop before the next
    // trace sample): judged against the final truth.
    obs.take_explorations(
        controller.inner().inner().outer().log(),
        &record.truth.features,
        record.truth.finished,
    );
    let finished = record.stop == StopReason::Finished;
    let truth = record.truth;
    let truth = &truth;
    // The controller's target at the end of the task (before the release moves it back).
    let final_target = controller.inner().inner().outer().aimed_target();
    // After Finish the controller releases and retracts the tool: simulated for a further
    // RELEASE_S, judged by the contact force then.
    let release = if finished {
        let mut releasing = Releasing(&mut controller);
        let release_options = SimulateOptions {
            trace_every_steps: every,
            trace_capacity: (RELEASE_S / TRACE_PERIOD_S) as usize + 2,
        };
        match simulate(&mut world, &mut releasing, RELEASE_S, &release_options) {
            Ok(r) => Some((
                r.trace.iter().map(|s| s.force.norm()).fold(0.0, f64::max),
                r.truth.contact_force.norm(),
            )),
            Err(e) => return diverged(spec, format!("release: {e}")),
        }
    } else {
        None
    };
    let false_finish = finished && !truth.finished;
    // The observer ran once per trace sample, so `command[i]` belongs to `trace[i]`.
    let force = || record.trace.iter().map(|s| s.force.norm());
    let fs = force_stats(force());
    let cols = collisions(
        record.trace.iter().map(|s| (s.t, s.force.norm())),
        COLLISION_ON_N,
        COLLISION_OFF_N,
    );
    let tr = tracking(
        obs.command
            .iter()
            .copied()
            .zip(record.trace.iter().map(|s| s.x_end)),
    );
    let seated_at_s = record
        .trace
        .iter()
        .find(|s| s.finished)
        .map(|s| s.t)
        .or((finished && truth.finished).then_some(truth.t));
    let shape = controller
        .inner()
        .inner()
        .outer()
        .belief()
        .and_then(|b| HoleFeatures::from_vector(b.mean()).ok())
        .map(|f| shape_error(&f, &truth.features));
    // The peak over every plant step (the plant's episodes), not only the 0.1 ms samples.
    let peak_n = record
        .episodes
        .iter()
        .map(|e| e.peak_force_n)
        .fold(fs.peak_n, f64::max);
    let f_max = world.task().f_max();
    let success = finished && truth.finished && peak_n < f_max;
    let sample_s = f64::from(every) * setting.plant_step_s;
    let time_above_f_max_s = force().filter(|f| *f > f_max).count() as f64 * sample_s;
    let peak_commanded_force_n = commanded_force(
        obs.command
            .iter()
            .copied()
            .zip(record.trace.iter().map(|s| (s.x_end, s.force))),
        setting.contact_stiffness_n_m,
    );
    let max_target_jump_mm = obs
        .explorations
        .iter()
        .map(|p| p.target_jump_mm)
        .fold(0.0, f64::max);
    let max_target_jump_after_first_mm = obs
        .explorations
        .iter()
        .skip(1)
        .map(|p| p.target_jump_mm)
        .fold(0.0, f64::max);
    RunResult {
        spec: spec.clone(),
        status: if finished {
            RunStatus::Finished
        } else {
            RunStatus::Timeout
        },
        success,
        false_finish,
        time_to_finish_s: finished.then_some(truth.t),
        seated_at_s,
        final_target_error_mm: (final_target - truth.features.target()).norm() * 1e3,
        final_position_error_mm: (truth.x_end - truth.features.target()).norm() * 1e3,
        max_target_jump_mm,
        max_target_jump_after_first_mm,
        angle_error_deg: shape.map(|s| deg(s.0)),
        depth_error_mm: shape.map(|s| s.1 * 1e3),
        peak_force_n: peak_n,
        time_above_f_max_s,
        peak_commanded_force_n,
        mean_contact_force_n: fs.mean_contact_n,
        collisions: cols.len() as u32,
        collision_peaks_n: cols.iter().map(|c| c.peak_n).collect(),
        collision_means_n: cols.iter().map(|c| c.mean_n).collect(),
        force_peaks: force_peaks(force(), COLLISION_ON_N, PEAK_PROMINENCE_N).len() as u32,
        tracking_rms_mm: tr.rms_m * 1e3,
        tracking_max_mm: tr.max_m * 1e3,
        command_max_jump_mm: tr.max_jump_m * 1e3,
        confusion: obs.confusion,
        explorations: obs.explorations,
        retreats: controller.inner().inner().outer().retreats(),
        release_peak_force_n: release.map(|r| r.0),
        released: release.map(|r| r.1 < RELEASED_BELOW_N),
        sim_time_s: truth.t,
        safety: controller.inner().counts(),
        safe_stop: controller.inner().safe_stop().map(|s| s.reason.clone()),
        trace: obs.trace,
    }
}

/// The largest force a command asked for in contact over `(X_c, (X_end, F))` samples, N:
/// `|F| + k max(0, (X_c - X_end) . p)` with `p = -F / |F|` the force's push, where
/// `|F| >= 1` N (out of contact: none). The safety layer bounds this by `0.95 F_max`.
pub fn commanded_force(
    samples: impl IntoIterator<Item = (Vector2<f64>, (Vector2<f64>, Vector2<f64>))>,
    stiffness_n_m: f64,
) -> f64 {
    samples
        .into_iter()
        .filter_map(|(xc, (x, f))| {
            let n = f.norm();
            (n >= 1.0).then(|| n + stiffness_n_m * (xc - x).dot(&(-f / n)).max(0.0))
        })
        .fold(0.0, f64::max)
}

/// Where a batch of runs is.
#[derive(Debug, Clone)]
pub struct Progress {
    /// Runs done.
    pub done: usize,
    /// Runs in the batch.
    pub total: usize,
    /// Wall time so far, s.
    pub elapsed_s: f64,
    /// Estimated wall time left, s.
    pub eta_s: f64,
    /// The label of the run just done.
    pub last: String,
}

/// Runs every spec on `threads` workers (at least one). The result `i` is the run of
/// `specs[i]`, the same whatever the thread count: each run depends only on its spec.
/// `progress` is called after each run.
pub fn run_many(
    specs: &[RunSpec],
    threads: usize,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Vec<RunResult> {
    run_many_with(specs, threads, progress, &|_| {})
}

/// [`run_many`], handing each result to `finished` as its run ends (in the order runs
/// finish), before the progress call: a caller that writes it there loses no finished run to
/// an interruption.
pub fn run_many_with(
    specs: &[RunSpec],
    threads: usize,
    progress: &(dyn Fn(&Progress) + Sync),
    finished: &(dyn Fn(&RunResult) + Sync),
) -> Vec<RunResult> {
    let never = AtomicBool::new(false);
    run_many_until(specs, threads, &never, progress, finished)
        .into_iter()
        .zip(specs)
        .map(|(r, s)| r.unwrap_or_else(|| failed(s, "the worker running it stopped".into())))
        .collect()
}

/// [`run_many_with`] that stops scheduling once `stop` is set (a signal handler sets it):
/// the runs in progress finish, no new one starts. The result `i` is `None` for a spec that
/// was not run; a worker lost to a panic outside the run leaves its spec as
/// [`RunStatus::Failed`].
pub fn run_many_until(
    specs: &[RunSpec],
    threads: usize,
    stop: &AtomicBool,
    progress: &(dyn Fn(&Progress) + Sync),
    finished: &(dyn Fn(&RunResult) + Sync),
) -> Vec<Option<RunResult>> {
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let slots: Mutex<Vec<Option<RunResult>>> = Mutex::new(vec![None; specs.len()]);
    // The specs a worker took: one not in `slots` at the end was lost with its worker.
    let taken: Mutex<Vec<bool>> = Mutex::new(vec![false; specs.len()]);
    let start = Instant::now();
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1).min(specs.len().max(1)) {
            scope.spawn(|| {
                while !stop.load(Ordering::SeqCst) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(spec) = specs.get(i) else { break };
                    if let Ok(mut t) = taken.lock() {
                        t[i] = true;
                    }
                    // A bug in a component must not take the batch down with it.
                    let result =
                        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(spec)))
                            .unwrap_or_else(|payload| {
                                let message = payload
                                    .downcast_ref::<&str>()
                                    .map(|s| (*s).to_owned())
                                    .or_else(|| payload.downcast_ref::<String>().cloned())
                                    .unwrap_or_else(|| "unknown payload".into());
                                failed(spec, format!("the run panicked: {message}"))
                            });
                    let label = format!("{} #{}", spec.scenario, spec.index);
                    finished(&result);
                    if let Ok(mut s) = slots.lock() {
                        s[i] = Some(result);
                    }
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    let elapsed = start.elapsed().as_secs_f64();
                    progress(&Progress {
                        done: d,
                        total: specs.len(),
                        elapsed_s: elapsed,
                        eta_s: elapsed / d as f64 * (specs.len() - d) as f64,
                        last: label,
                    });
                }
            });
        }
    });
    let slots = slots.into_inner().unwrap_or_else(|p| p.into_inner());
    let taken = taken.into_inner().unwrap_or_else(|p| p.into_inner());
    slots
        .into_iter()
        .zip(specs)
        .zip(taken)
        .map(|((r, s), taken)| match r {
            Some(r) => Some(r),
            None if taken => Some(failed(s, "the worker running it stopped".into())),
            None => None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_fault_corrupts_the_frames_it_names_and_only_those() {
        use crate::spec::Fault;
        use msp_types::{SensorFrame, Vision};
        let frame = |t: f64| {
            let mut f = SensorFrame::<4, 2>::zeroed(t);
            f.f_e = Vector2::new(-5.0, 0.5);
            f.vision = Some(Vision::new(t - 0.033, FeatureVector::repeat(0.01)));
            f
        };
        let seen = |fault: Fault, times: &[f64]| -> Vec<SensorFrame<4, 2>> {
            let mut inj = Faulty::new((), fault, 1e-3);
            times
                .iter()
                .map(|&t| {
                    let mut f = frame(t);
                    inj.corrupt(&mut f);
                    f
                })
                .collect()
        };
        let times = [0.2, 1.1, 1.2, 1.205, 1.26];
        // None: untouched.
        assert!(
            seen(Fault::None, &times)
                .iter()
                .zip(times)
                .all(|(f, t)| *f == frame(t))
        );
        // A spike on the first frame at 1.2 s only.
        let s = seen(Fault::FtSpike, &times);
        assert_eq!(s[2].f_e[0], -65.0);
        assert_eq!((s[1], s[3]), (frame(1.1), frame(1.205)));
        // A stalled stream from 1.2 s for 50 ms: the reading and its time stop advancing.
        let d = seen(Fault::FtDropout, &times);
        assert_eq!((d[2].t_force, d[3].t_force, d[4].t_force), (1.2, 1.2, 1.26));
        assert_eq!(d[1], frame(1.1));
        // A bias step from 1.0 s on.
        let b = seen(Fault::FtBiasStep, &times);
        assert_eq!(b[0], frame(0.2));
        assert!(b[1..].iter().all(|f| f.f_e == Vector2::new(-4.2, 1.3)));
        // A NaN joint reading on one frame.
        let n = seen(Fault::NanReading, &times);
        assert!(n[2].q[0].is_nan() && !n[3].q[0].is_nan());
        // The camera 20 mm off laterally for captures in [0.1, 0.3) s.
        let v = seen(Fault::VisionOutlier, &times);
        let f = v[0].vision.unwrap().features;
        assert!((f[1] - 0.03).abs() < 1e-12 && (f[0] - 0.01).abs() < 1e-12);
        assert_eq!(v[1], frame(1.1));
        // The encoder burst inside its 10 ms only.
        let e = seen(Fault::EncoderBurst, &times);
        assert!(e[2].q.amax() <= 2e-3 && e[3].q.amax() > 0.0 && e[3].q.amax() <= 2e-3);
        assert_eq!(e[4], frame(1.26));
        // The object's jump is the world's: no frame changes.
        assert!(
            seen(Fault::ObjectJump, &times)
                .iter()
                .zip(times)
                .all(|(f, t)| *f == frame(t))
        );
        // All of them at once: the spike arrives 5 ms late with the latency step.
        let a = seen(Fault::All, &times);
        assert!(a[2].q[0].is_nan() && a[2].f_e[0] > -60.0 && a[3].f_e[0] < -60.0);
    }

    #[test]
    fn the_commanded_force_adds_the_command_depth_past_the_end_along_the_push() {
        let x = Vector2::new(0.4, 0.0);
        // A wall ahead along +x pushes back with -x: 5 N measured, the command 1 mm deeper.
        let f = Vector2::new(-5.0, 0.0);
        let k = 2e4;
        let deeper = (x + Vector2::new(1e-3, 0.0), (x, f));
        assert!((commanded_force([deeper], k) - 25.0).abs() < 1e-9);
        // A command behind the end (retreating) or sideways asks for the measured force only.
        let behind = (x - Vector2::new(1e-3, 0.0), (x, f));
        let sideways = (x + Vector2::new(0.0, 1e-3), (x, f));
        assert!((commanded_force([behind, sideways], k) - 5.0).abs() < 1e-12);
        // Out of contact (below 1 N) nothing; the largest sample wins.
        let free = (x + Vector2::new(0.01, 0.0), (x, Vector2::new(-0.5, 0.0)));
        assert_eq!(commanded_force([free], k), 0.0);
        assert!((commanded_force([free, behind, deeper], k) - 25.0).abs() < 1e-9);
    }

    #[test]
    fn a_latency_step_delays_the_force_readings_from_its_time_on() {
        use crate::spec::Fault;
        use msp_types::SensorFrame;
        let mut inj = Faulty::new((), Fault::LatencyStep, 1e-3);
        let reading = |t: f64| Vector2::new(t * 100.0, -t);
        for i in 0..40 {
            let t = 0.98 + f64::from(i) * 1e-3;
            let mut f = SensorFrame::<4, 2>::zeroed(t);
            f.f_e = reading(t);
            inj.corrupt(&mut f);
            if t < Fault::LATENCY_STEP_AT_S - 1e-9 {
                assert_eq!(
                    (f.f_e, f.t_force),
                    (reading(t), t),
                    "before the step, at {t}"
                );
            } else {
                // The older reading arrives with its own capture time: the age grows.
                let late = reading(t - Fault::LATENCY_STEP_S);
                assert!((f.f_e - late).norm() < 1e-9, "at {t}: {:?}", f.f_e);
                assert!(
                    (t - f.t_force - Fault::LATENCY_STEP_S).abs() < 1e-9,
                    "at {t}"
                );
            }
        }
        // Its history never grows past what the delay needs.
        assert!(inj.history.len() <= inj.history.capacity() && inj.history.capacity() <= 8);
    }
    use msp_types::{Contact, DecisionRecord, Wall};

    fn record(
        t: f64,
        trigger: Trigger,
        target: Vector2<f64>,
        estimate_b: Option<Vector2<f64>>,
        finish: bool,
        decided: bool,
    ) -> ExplorationRecord {
        let decision = if finish {
            DecisionRecord::new(Decision::Finish, 0.9, 0.05, 0.05, 0.0)
        } else {
            DecisionRecord::new(Decision::Unfinish, 0.1, 0.8, 0.1, 0.0)
        }
        .unwrap();
        ExplorationRecord {
            t,
            trigger,
            x_end: target,
            f_e: Vector2::new(-6.0, 0.0),
            estimate: estimate_b.map(|b| [b[0] - 0.08, 0.01, b[0], b[1], b[0] - 0.08, -0.01]),
            effective_sample_size: Some(100.0),
            corrected: None,
            target,
            decision,
            decided,
        }
    }

    #[test]
    fn explorations_are_judged_against_the_truth_of_their_moment() {
        let truth = HoleFeatures::symmetric(Vector2::new(0.4, 0.0), 0.12, 0.08).unwrap();
        let start = Vector2::new(0.3, 0.0);
        let mut obs = Observed::new(false, start, 0);
        let b = Vector2::new(0.4, 0.0);
        let log = [
            // A touch: logged, not a decision.
            record(
                1.0,
                Trigger::Touch(Contact::Wall(Wall::Ab)),
                b + Vector2::new(0.0, 0.003),
                Some(b + Vector2::new(0.0, 0.004)),
                false,
                false,
            ),
            // A settled Unfinish while the truth says unfinished.
            record(1.1, Trigger::Settled(Contact::Seat), b, None, false, true),
        ];
        obs.take_explorations(&log, &truth, false);
        // The same log again (the next trace sample) adds nothing.
        obs.take_explorations(&log, &truth, false);
        assert_eq!(obs.explorations.len(), 2);
        let mut longer = log.to_vec();
        // A settled Finish, judged at a later moment when the truth says finished.
        longer.push(record(
            2.0,
            Trigger::Settled(Contact::Seat),
            b,
            Some(b),
            true,
            true,
        ));
        obs.take_explorations(&longer, &truth, true);
        assert_eq!(
            obs.confusion.rows(),
            [[1, 0], [0, 1]],
            "the touch is not a decision"
        );
        let p = &obs.explorations;
        assert!((p[0].target_error_mm - 3.0).abs() < 1e-9);
        assert!((p[0].raw_target_error_mm.unwrap() - 4.0).abs() < 1e-9);
        assert!((p[0].target_jump_mm - (0.1f64.hypot(0.003) * 1e3)).abs() < 1e-9);
        assert!((p[1].target_jump_mm - 3.0).abs() < 1e-9);
        assert_eq!(
            p[1].raw_target_error_mm, None,
            "a failed update has no estimate"
        );
        assert_eq!(p[0].trigger, "touch");
        assert!(p[2].finish && p[2].decided && p[2].truth_finished);
        assert!(!p[1].truth_finished);
    }
}
