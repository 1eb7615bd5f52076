//! Spiral search with force-threshold hole detection: the industrial standard for insertion
//! under position uncertainty, the third baseline (the paper does not show it).
//!
//! In the planar cross-section the spiral `r = pitch_m theta / (2 pi)` is seen through its
//! lateral projection `r sin(theta)`, a sweep of growing amplitude. The phases:
//! 1. **Approach**: the target advances along the insertion axis at `approach_speed_m_s` (or, when
//!    the inner controller has a [`crate::approach::GuardedApproach`], at the speed limit it
//!    sets), on the lateral line of the initial target (the estimate of the hole it is given),
//!    until the measured force exceeds `contact_force_n` (the surface is found at the end's
//!    depth).
//! 2. **Search**: the target sweeps laterally about the contact point while pushing with the
//!    desired force, until the end has advanced `hole_drop_m` past the surface depth (the hole is
//!    found), or the radius exceeds `max_radius_m` (the search restarts from the centre).
//! 3. **Insert**: force control along the axis: the target follows the end's depth at the
//!    found lateral position, so the compliance pushes with the desired force (it advances in
//!    free space, and settles at the desired force against the bottom). The task counts as
//!    finished once the axial push-back lies in `(F_preload, F_max)` with the end
//!    still (`|x_end'| < still_speed_m_s`) for `dwell_s`.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use msp_types::{Command, Controller, Decision, Robot, SensorFrame, TaskSpec};

use crate::cartesian::CartesianController;
use crate::error::{ControlError, Result, check_config};

/// Parameters of the spiral search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, remote = "Self")]
pub struct SpiralParams {
    /// Speed of the target along the insertion axis while approaching, m/s.
    pub approach_speed_m_s: f64,
    /// Force magnitude that marks the surface contact, N.
    pub contact_force_n: f64,
    /// Radial growth of the spiral per revolution, m.
    pub pitch_m: f64,
    /// Angular speed of the spiral, rad/s.
    pub angular_speed_rad_s: f64,
    /// Largest radius before the search restarts, m.
    pub max_radius_m: f64,
    /// Advance past the surface depth that means the hole is found, m.
    pub hole_drop_m: f64,
    /// End speed below which the tool counts as still, m/s.
    pub still_speed_m_s: f64,
    /// How long the seated condition must hold, s.
    pub dwell_s: f64,
}

msp_types::validated_serde!(SpiralParams);

impl Default for SpiralParams {
    /// 20 mm/s approach, 2 N contact (the paper's noise filter), 1 mm pitch at 2 Hz
    /// (12.6 rad/s), 15 mm maximum radius, 2 mm drop, 2 mm/s still, 50 ms dwell.
    fn default() -> Self {
        Self {
            approach_speed_m_s: 0.02,
            contact_force_n: 2.0,
            pitch_m: 1e-3,
            angular_speed_rad_s: 4.0 * core::f64::consts::PI,
            max_radius_m: 0.015,
            hole_drop_m: 2e-3,
            still_speed_m_s: 2e-3,
            dwell_s: 0.05,
        }
    }
}

impl SpiralParams {
    /// Checks every parameter is finite and positive.
    ///
    /// # Errors
    /// [`ControlError::Config`] naming the parameter.
    pub fn validate(&self) -> Result<()> {
        for (field, v) in [
            ("spiral.approach_speed_m_s", self.approach_speed_m_s),
            ("spiral.contact_force_n", self.contact_force_n),
            ("spiral.pitch_m", self.pitch_m),
            ("spiral.angular_speed_rad_s", self.angular_speed_rad_s),
            ("spiral.max_radius_m", self.max_radius_m),
            ("spiral.hole_drop_m", self.hole_drop_m),
            ("spiral.still_speed_m_s", self.still_speed_m_s),
            ("spiral.dwell_s", self.dwell_s),
        ] {
            check_config(field, v, 0.0, true)?;
        }
        Ok(())
    }
}

/// Where the search is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SpiralPhase {
    /// Moving along the insertion axis towards the surface.
    Approach,
    /// Sweeping about the contact point.
    Search {
        /// Depth of the surface contact, m.
        surface_depth: f64,
        /// Lateral centre of the sweep, m.
        centre: f64,
        /// Time the sweep started, s.
        t0: f64,
    },
    /// Pushing in at the found lateral position.
    Insert {
        /// Time the seated condition first held, s.
        seated_since: Option<f64>,
        /// Lateral position where the hole was found, m.
        lateral: f64,
    },
    /// Seated: the search is over.
    Done,
}

/// The spiral-search controller (planar: axis 0 depth, axis 1 lateral).
#[derive(Debug, Clone)]
pub struct SpiralSearch<R, const N: usize> {
    inner: CartesianController<R, N, 2>,
    params: SpiralParams,
    task: TaskSpec,
    phase: SpiralPhase,
    start: Option<(f64, SVector<f64, 2>)>,
    /// The approach's target depth and the time it was advanced to, m and s.
    carrot: Option<(f64, f64)>,
}

impl<R: Robot<N, 2>, const N: usize> SpiralSearch<R, N> {
    /// A spiral search driving `inner` (whose compliance pushes with the task's desired force)
    /// from the lateral position of `inner`'s target (the estimate of the hole).
    ///
    /// # Errors
    /// When a parameter is out of range.
    pub fn new(
        inner: CartesianController<R, N, 2>,
        params: SpiralParams,
        task: TaskSpec,
    ) -> Result<Self> {
        params.validate()?;
        Ok(Self {
            inner,
            params,
            task,
            phase: SpiralPhase::Approach,
            start: None,
            carrot: None,
        })
    }

    /// The current phase.
    pub fn phase(&self) -> SpiralPhase {
        self.phase
    }

    /// The inner Cartesian controller.
    pub fn inner(&self) -> &CartesianController<R, N, 2> {
        &self.inner
    }

    fn plan(&mut self, frame: &SensorFrame<N, 2>) -> SVector<f64, 2> {
        let p = &self.params;
        // The approach runs along the insertion axis from the end's depth, on the lateral
        // line of the target `inner` was built with (the initial estimate of the hole).
        let lateral = self.inner.target()[1];
        let (t_start, x_start) = *self
            .start
            .get_or_insert((frame.t, SVector::<f64, 2>::new(frame.x_end[0], lateral)));
        let force = frame.f_e.norm();
        match self.phase {
            SpiralPhase::Approach => {
                if force >= p.contact_force_n {
                    self.phase = SpiralPhase::Search {
                        surface_depth: frame.x_end[0],
                        centre: frame.x_end[1],
                        t0: frame.t,
                    };
                    return frame.x_end;
                }
                // With a guarded approach on `inner`, the approach target advances at the speed
                // limit that approach last set (one guard, in one place); without, at
                // `approach_speed_m_s`.
                let (depth, t) = *self.carrot.get_or_insert((x_start[0], t_start));
                let speed = match self.inner.approach() {
                    Some(_) => self.inner.reference().max_speed(),
                    None => p.approach_speed_m_s,
                };
                let depth = depth + speed * (frame.t - t).max(0.0);
                self.carrot = Some((depth, frame.t));
                SVector::<f64, 2>::new(depth, x_start[1])
            }
            SpiralPhase::Search {
                surface_depth,
                centre,
                t0,
            } => {
                if frame.x_end[0] >= surface_depth + p.hole_drop_m {
                    self.phase = SpiralPhase::Insert {
                        seated_since: None,
                        lateral: frame.x_end[1],
                    };
                    return frame.x_end;
                }
                let theta = p.angular_speed_rad_s * (frame.t - t0);
                let radius = p.pitch_m * theta / core::f64::consts::TAU;
                if radius > p.max_radius_m {
                    self.phase = SpiralPhase::Search {
                        surface_depth,
                        centre,
                        t0: frame.t,
                    };
                }
                SVector::<f64, 2>::new(
                    surface_depth,
                    centre + radius.min(p.max_radius_m) * theta.sin(),
                )
            }
            SpiralPhase::Insert {
                seated_since,
                lateral,
            } => {
                let axial = -frame.f_e[0];
                let seated =
                    self.task.force_satisfied(axial) && frame.xd_end.norm() < p.still_speed_m_s;
                self.phase = match (seated, seated_since) {
                    (false, _) => SpiralPhase::Insert {
                        seated_since: None,
                        lateral,
                    },
                    (true, None) => SpiralPhase::Insert {
                        seated_since: Some(frame.t),
                        lateral,
                    },
                    (true, Some(t)) if frame.t - t >= p.dwell_s => SpiralPhase::Done,
                    (true, since) => SpiralPhase::Insert {
                        seated_since: since,
                        lateral,
                    },
                };
                SVector::<f64, 2>::new(frame.x_end[0], lateral)
            }
            SpiralPhase::Done => *self.inner.target(),
        }
    }
}

impl<R: Robot<N, 2>, const N: usize> Controller<N, 2> for SpiralSearch<R, N> {
    type Error = ControlError;

    fn step(&mut self, frame: &SensorFrame<N, 2>) -> Result<Command<N, 2>> {
        frame.validate()?;
        let target = self.plan(frame);
        self.inner.set_target(target)?;
        self.inner.compute(frame)
    }

    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    fn decision(&self) -> Option<Decision> {
        Some(if self.phase == SpiralPhase::Done {
            Decision::Finish
        } else {
            Decision::Unfinish
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cartesian::{Compliance, InnerLoop};
    use crate::pliability::{ImpedanceParams, PliabilityModel};
    use nalgebra::Vector2;

    use crate::test_stage::Stage;

    /// A flat surface at depth 0.01 m with a hole of half-width 1 mm at lateral 3 mm whose
    /// bottom is at 0.02 m; an ideal position servo follows X_c (first-order lag).
    fn environment(x: &Vector2<f64>) -> Vector2<f64> {
        let k = 2e4;
        let in_hole = (x[1] - 0.003).abs() < 1e-3;
        let floor = if in_hole { 0.02 } else { 0.01 };
        Vector2::new(-k * (x[0] - floor).max(0.0), 0.0)
    }

    #[test]
    fn finds_an_offset_hole_and_seats() {
        let dt = 1e-3;
        let model = PliabilityModel::new(ImpedanceParams::experiment(), 40.0, dt, Vector2::zeros())
            .unwrap();
        let inner = CartesianController::new(
            Stage,
            Compliance::Impedance(model),
            InnerLoop::PositionServo,
            Vector2::zeros(),
            Vector2::new(-7.5, 0.0),
        )
        .unwrap();
        let mut s = SpiralSearch::new(inner, SpiralParams::default(), TaskSpec::default()).unwrap();
        let mut frame = SensorFrame::<2, 2>::zeroed(0.0);
        let mut x = Vector2::zeros();
        let mut finished_at = None;
        for n in 0..60_000 {
            frame.t = n as f64 * dt;
            frame.f_e = environment(&x);
            let Command::Position(xc) = s.step(&frame).unwrap() else {
                panic!("position servo")
            };
            // Servo: the end follows X_c, blocked by the surface (penalty above).
            let prev = x;
            x += (xc - x) * 0.2;
            frame.x_end = x;
            frame.xd_end = (x - prev) / dt;
            if s.decision() == Some(Decision::Finish) {
                finished_at = Some(frame.t);
                break;
            }
        }
        let t = finished_at.unwrap_or_else(|| {
            panic!(
                "not finished: phase {:?} x {x:?} f {:?}",
                s.phase(),
                frame.f_e
            )
        });
        assert!(
            (x[1] - 0.003).abs() < 1e-3 && x[0] > 0.019,
            "seated in the hole at {x:?} after {t} s"
        );
    }

    #[test]
    fn rejects_bad_params() {
        let p = SpiralParams {
            pitch_m: 0.0,
            ..Default::default()
        };
        assert!(p.validate().is_err());
        let p = SpiralParams {
            dwell_s: f64::NAN,
            ..Default::default()
        };
        assert!(
            p.validate()
                .unwrap_err()
                .to_string()
                .contains("spiral.dwell_s")
        );
        assert!(SpiralParams::default().validate().is_ok());
    }
}
