//! The minimal closed loop: a world and a controller joined only by sensor frames and
//! commands (msp-types), the world owning time.
//!
//! The controller declares its period ([`Controller::period_s`]); it must be a whole number
//! of plant steps (a mismatch is an error, never rounded away), and the controller runs
//! every that many steps with its command held over the period (zero-order hold). The loop stops when the controller's
//! [`Controller::decision`] says [`Decision::Finish`] or the duration has elapsed.

use nalgebra::{SVector, Vector2};
use serde::{Deserialize, Serialize};

use msp_types::{Contact, Controller, Decision};

use crate::error::PlantError;
use crate::world::{ContactEpisode, PlantRobot, Truth, World};

/// How [`simulate`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimulateOptions {
    /// A trace sample every this many plant steps (0: no trace).
    pub trace_every_steps: u32,
    /// At most this many trace samples are kept (the buffer is allocated once, up front).
    pub trace_capacity: usize,
}

impl Default for SimulateOptions {
    /// A trace sample every 200 steps (1 ms at the default step), at most 100 000 samples.
    fn default() -> Self {
        Self {
            trace_every_steps: 200,
            trace_capacity: 100_000,
        }
    }
}

/// One decimated sample of a run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TraceSample<const N: usize> {
    /// Time, s.
    pub t: f64,
    /// True joint positions, rad.
    pub q: SVector<f64, N>,
    /// True tool-end position, m.
    pub x_end: Vector2<f64>,
    /// True target `B`, m.
    pub target: Vector2<f64>,
    /// True contact force, N.
    pub force: Vector2<f64>,
    /// Measured contact force, N.
    pub force_measured: Vector2<f64>,
    /// The contact the measured force names.
    pub contact_measured: Option<Contact>,
    /// Ground-truth finished.
    pub finished: bool,
}

/// Why a run stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// The controller decided Finish.
    Finished,
    /// The duration elapsed.
    Duration,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimulationRecord<const N: usize> {
    /// Decimated trace.
    pub trace: Vec<TraceSample<N>>,
    /// The ground truth at the end.
    pub truth: Truth<N>,
    /// Contact episodes, closed ones first, then the open one (with `end_s = None`) if any.
    pub episodes: Vec<ContactEpisode>,
    /// Why it stopped.
    pub stop: StopReason,
    /// Plant steps taken.
    pub steps: u64,
    /// Controller steps taken.
    pub control_steps: u64,
}

/// Why a run failed.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError<E: std::error::Error + 'static> {
    /// The plant failed (divergence, a non-finite command) or the options are invalid.
    #[error("plant: {0}")]
    Plant(#[from] PlantError),
    /// The controller returned an error.
    #[error("controller: {0}")]
    Controller(#[source] E),
}

/// Plant steps per control period: `period_s / dt_s`, which must be a whole number of at
/// least 1 (within a relative 1e-6, the rounding of a period written in decimal).
///
/// # Errors
/// [`PlantError::InvalidConfig`] naming `controller.period_s` when it is not finite, shorter
/// than the step, or not a whole multiple of it.
pub fn control_period_steps(period_s: f64, dt_s: f64) -> Result<u64, PlantError> {
    msp_types::whole_periods(period_s, dt_s).ok_or_else(|| PlantError::InvalidConfig {
        field: "controller.period_s".into(),
        value: period_s,
        requirement: "must be a whole multiple (>= 1) of the plant step dt_s",
    })
}

/// Runs `controller` against `world` for `duration_s` of simulated time (rounded to whole
/// plant steps) or until the controller decides Finish.
///
/// # Errors
/// [`SimulateError::Plant`] for a controller period that is not a whole number of plant
/// steps (see [`control_period_steps`]), a negative or non-finite duration, or a failed
/// plant step; [`SimulateError::Controller`] with the
/// controller's own error.
pub fn simulate<R, C, const N: usize>(
    world: &mut World<R, N>,
    controller: &mut C,
    duration_s: f64,
    options: &SimulateOptions,
) -> Result<SimulationRecord<N>, SimulateError<C::Error>>
where
    R: PlantRobot<N>,
    C: Controller<N, 2>,
{
    simulate_observed(world, controller, duration_s, options, |_, _| {})
}

/// [`simulate`], calling `observe(world, controller)` at every trace sample (after the plant
/// step the sample records), so a caller can log the controller's own state (its command,
/// its estimates) on the same clock as the trace without the plant knowing the controller's
/// type.
///
/// # Errors
/// As [`simulate`].
pub fn simulate_observed<R, C, F, const N: usize>(
    world: &mut World<R, N>,
    controller: &mut C,
    duration_s: f64,
    options: &SimulateOptions,
    mut observe: F,
) -> Result<SimulationRecord<N>, SimulateError<C::Error>>
where
    R: PlantRobot<N>,
    C: Controller<N, 2>,
    F: FnMut(&World<R, N>, &C),
{
    crate::error::non_negative("duration_s", duration_s)?;
    let period_steps = control_period_steps(controller.period_s(), world.dt())?;
    let total = (duration_s / world.dt()).round() as u64;
    let expected = if options.trace_every_steps == 0 {
        0
    } else {
        usize::try_from(total / u64::from(options.trace_every_steps) + 1).unwrap_or(usize::MAX)
    };
    let mut trace = Vec::with_capacity(expected.min(options.trace_capacity));
    let mut frame = *world.frame();
    let mut k = 0u64;
    let mut control_steps = 0u64;
    let mut stop = StopReason::Duration;
    while k < total {
        let command = controller.step(&frame).map_err(SimulateError::Controller)?;
        control_steps += 1;
        if controller.decision() == Some(Decision::Finish) {
            stop = StopReason::Finished;
            break;
        }
        for _ in 0..period_steps {
            if k >= total {
                break;
            }
            frame = world.step(&command)?;
            k += 1;
            if options.trace_every_steps > 0
                && k.is_multiple_of(u64::from(options.trace_every_steps))
                && trace.len() < options.trace_capacity
            {
                let t = world.truth();
                trace.push(TraceSample {
                    t: t.t,
                    q: t.q,
                    x_end: t.x_end,
                    target: *t.features.b(),
                    force: t.contact_force,
                    force_measured: frame.f_e,
                    contact_measured: frame.contact,
                    finished: t.finished,
                });
                observe(world, controller);
            }
        }
    }
    let mut episodes = world.episodes().to_vec();
    if let Some(e) = world.open_episode() {
        episodes.push(*e);
    }
    Ok(SimulationRecord {
        trace,
        truth: *world.truth(),
        episodes,
        stop,
        steps: k,
        control_steps,
    })
}
