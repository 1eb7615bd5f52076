//! The safety layer every controller's output passes: plausible readings in, bounded commands
//! out, and a typed safe stop when a fault cannot be ridden out.
//!
//! [`Guarded`] wraps any [`Controller`] (the MSP strategy, the baselines, a drive around
//! them). Each frame is first checked against what the sensors and the robot can deliver
//! ([`SafetyLimits`]): finite values, the F/T sensor's range, the joint limits, joint and end
//! speeds, no jump between two frames larger than those speeds allow, and an F/T reading no
//! older than the sensor's latency and period allow (a stalled stream or a latency step). A frame that fails
//! is *rejected*: it never reaches the wrapped controller (so neither its estimator nor its
//! impedance state sees it; its state is exactly what it would be had the frame not come), and
//! the last command, which left bounded, is repeated. A camera reading whose features lie outside the workspace, or whose capture time is
//! not in the recent past, is dropped from an otherwise good frame. A reading beyond the F/T
//! sensor's range is no glitch to ride out but an overload: the arm stops at once. More than
//! [`SafetyLimits::max_rejected_frames`] rejected frames in a row stop it too, as does an
//! error of the wrapped controller or a non-finite command.
//!
//! Commands leave bounded: joint torques saturate at [`SafetyLimits::torque_n_m`] (as a drive
//! does); a position command is kept inside the workspace box, moves at most
//! [`SafetyLimits::command_speed_m_s`] per period, and in contact goes at most as far past the
//! contact point as keeps the force predicted from the contact's stiffness below `F_max`.
//!
//! A frame equal to the last accepted one (a loop restarted on its last state) gets the last
//! command again without stepping the wrapped controller.
//!
//! A safe stop holds: a robot commanded by positions is sent its last accepted position; a
//! torque-commanded arm gets a bounded joint-space hold (`K (q_stop - q) - B q'`) towards the
//! pose where it stopped while its joint readings are plausible (whatever the F/T sensor
//! says), or no torque at all while they are not. The hold's gains must suit the arm: its
//! damping is stable at the control period `T` only while `B T` stays below about twice the
//! smallest effective joint inertia (`1 / max_i (M^-1)_ii`). The reason
//! is kept ([`SafeStop`]); the layer never returns an error and never panics on a frame.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use msp_types::{Command, Controller, Decision, SensorFrame};

use crate::error::{ControlError, Result, check_config};

/// What the sensors and the robot can deliver, and the bounds on the commands.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, remote = "Self")]
pub struct SafetyLimits<const N: usize, const D: usize> {
    /// The F/T sensor's range on each axis, N: a reading beyond it is an overload.
    pub ft_range_n: f64,
    /// The joints' lower limits, rad.
    pub joint_lower_rad: SVector<f64, N>,
    /// The joints' upper limits, rad.
    pub joint_upper_rad: SVector<f64, N>,
    /// The fastest a joint can turn, rad/s: a reading faster, or a jump between frames wider
    /// than this speed allows (times [`SafetyLimits::jump_factor`]), is implausible.
    pub joint_speed_rad_s: f64,
    /// The fastest the tool end can move, m/s (the same test on the end's position).
    pub end_speed_m_s: f64,
    /// Slack on the speed tests: a step counts as a jump beyond `factor * speed * dt + 1 um`.
    pub jump_factor: f64,
    /// The oldest an F/T reading may be when its frame arrives, s (`t - t_force`; the
    /// sensor's latency plus its period, with slack): an older one is a stalled stream or a
    /// latency the force loop was not designed for, and a reading from the future is wrong.
    pub max_force_age_s: f64,
    /// The largest torque each joint may be commanded, N m.
    pub torque_n_m: SVector<f64, N>,
    /// The workspace box, lower corner, m: commanded positions stay inside it, and a camera
    /// feature outside it is dropped.
    pub workspace_lower_m: SVector<f64, D>,
    /// The workspace box, upper corner, m.
    pub workspace_upper_m: SVector<f64, D>,
    /// The fastest a commanded position may move, m/s.
    pub command_speed_m_s: f64,
    /// The contact chain's stiffness, N/m: in contact a commanded position goes at most
    /// `(0.95 F_max - |F_e|) / k` past the end along the contact's push (`None`: no bound).
    pub contact_stiffness_n_m: Option<f64>,
    /// The task's `F_max`, N.
    pub f_max_n: f64,
    /// Rejected frames in a row that stop the arm.
    pub max_rejected_frames: u32,
    /// The hold's joint stiffness after a safe stop on a torque-commanded arm, N m/rad.
    pub hold_stiffness_n_m_rad: f64,
    /// The hold's joint damping, N m s/rad.
    pub hold_damping_n_m_s_rad: f64,
}

msp_types::validated_serde!(SafetyLimits<const N: usize, const D: usize>);

impl<const N: usize, const D: usize> SafetyLimits<N, D> {
    /// Checks every value.
    ///
    /// # Errors
    /// [`ControlError::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_config("safety.ft_range_n", self.ft_range_n, 0.0, true)?;
        for i in 0..N {
            check_interval(
                format!("safety.joint_lower_rad[{i}]"),
                self.joint_lower_rad[i],
                self.joint_upper_rad[i],
            )?;
            check_config(
                &format!("safety.torque_n_m[{i}]"),
                self.torque_n_m[i],
                0.0,
                true,
            )?;
        }
        for i in 0..D {
            check_interval(
                format!("safety.workspace_lower_m[{i}]"),
                self.workspace_lower_m[i],
                self.workspace_upper_m[i],
            )?;
        }
        check_config(
            "safety.joint_speed_rad_s",
            self.joint_speed_rad_s,
            0.0,
            true,
        )?;
        check_config("safety.end_speed_m_s", self.end_speed_m_s, 0.0, true)?;
        check_config("safety.jump_factor", self.jump_factor, 1.0, false)?;
        check_config("safety.max_force_age_s", self.max_force_age_s, 0.0, true)?;
        check_config(
            "safety.command_speed_m_s",
            self.command_speed_m_s,
            0.0,
            true,
        )?;
        if let Some(k) = self.contact_stiffness_n_m {
            check_config("safety.contact_stiffness_n_m", k, 0.0, true)?;
        }
        check_config("safety.f_max_n", self.f_max_n, 0.0, true)?;
        check_config(
            "safety.hold_stiffness_n_m_rad",
            self.hold_stiffness_n_m_rad,
            0.0,
            false,
        )?;
        check_config(
            "safety.hold_damping_n_m_s_rad",
            self.hold_damping_n_m_s_rad,
            0.0,
            false,
        )?;
        Ok(())
    }
}

/// `lo < hi`, both finite; the error names `field` (the lower end).
fn check_interval(field: String, lo: f64, hi: f64) -> Result<()> {
    if lo.is_finite() && hi.is_finite() && lo < hi {
        Ok(())
    } else {
        Err(ControlError::Config {
            field,
            value: lo,
            requirement: "must be finite and below its finite upper end",
        })
    }
}

/// Why the arm stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum StopReason {
    /// The F/T reading passed the sensor's range on `axis`.
    Overload {
        /// The axis.
        axis: usize,
        /// The reading, N.
        value_n: f64,
    },
    /// Too many implausible frames in a row; the last one's first bad field.
    SensorFault {
        /// The field, as [`Rejection::field`].
        field: String,
        /// Its value.
        value: f64,
    },
    /// The wrapped controller failed on a plausible frame.
    ControllerFault {
        /// Its error.
        message: String,
    },
    /// The wrapped controller commanded a non-finite value.
    CommandFault {
        /// Which entry.
        index: usize,
    },
}

/// A safe stop: why, when, and where the arm holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SafeStop<const N: usize, const D: usize> {
    /// Why.
    pub reason: StopReason,
    /// The frame time of the stop, s.
    pub t: f64,
    /// The joint positions held (the last plausible ones), rad.
    pub q: SVector<f64, N>,
    /// The end position held, m.
    pub x_end: SVector<f64, D>,
}

/// Why a frame was not passed on: its first implausible field.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rejection {
    /// The field (`frame.q[2]`, `frame.x_end (jump)`, ...).
    pub field: String,
    /// Its value.
    pub value: f64,
}

/// What the layer has done so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SafetyCounts {
    /// Frames rejected.
    pub rejected_frames: u64,
    /// Camera readings dropped from good frames.
    pub dropped_vision: u64,
    /// Commands bounded (a torque saturated, a position clamped or rate-limited).
    pub bounded_commands: u64,
    /// The largest joint torque sent, N m (0 for a robot commanded by positions).
    pub peak_torque_n_m: f64,
    /// The largest joint speed of an accepted frame, rad/s.
    pub peak_joint_speed_rad_s: f64,
    /// The largest end speed of an accepted frame, m/s.
    pub peak_end_speed_m_s: f64,
}

/// Any controller behind the safety layer (see the module's documentation).
#[derive(Debug, Clone)]
pub struct Guarded<C, const N: usize, const D: usize> {
    inner: C,
    limits: SafetyLimits<N, D>,
    last: Option<SensorFrame<N, D>>,
    last_command: Option<Command<N, D>>,
    streak: u32,
    last_rejection: Option<Rejection>,
    stop: Option<SafeStop<N, D>>,
    counts: SafetyCounts,
    /// The last camera covariance judged, and whether it is one (a camera holds its reading
    /// over many frames: it is factored once, not every step).
    judged_covariance: Option<(msp_types::FeatureCovariance, bool)>,
}

impl<C: Controller<N, D>, const N: usize, const D: usize> Guarded<C, N, D> {
    /// `inner` behind `limits`.
    ///
    /// # Errors
    /// When the limits are invalid.
    pub fn new(inner: C, limits: SafetyLimits<N, D>) -> Result<Self> {
        limits.validate()?;
        Ok(Self {
            inner,
            limits,
            last: None,
            last_command: None,
            streak: 0,
            last_rejection: None,
            stop: None,
            counts: SafetyCounts::default(),
            judged_covariance: None,
        })
    }

    /// The wrapped controller.
    pub fn inner(&self) -> &C {
        &self.inner
    }

    /// The limits.
    pub fn limits(&self) -> &SafetyLimits<N, D> {
        &self.limits
    }

    /// The safe stop, once there is one.
    pub fn safe_stop(&self) -> Option<&SafeStop<N, D>> {
        self.stop.as_ref()
    }

    /// What the layer has done so far.
    pub fn counts(&self) -> SafetyCounts {
        self.counts
    }

    /// The last frame's rejection, if it was rejected.
    pub fn last_rejection(&self) -> Option<&Rejection> {
        (self.streak > 0)
            .then_some(())
            .and(self.last_rejection.as_ref())
    }

    /// The first implausible field of `frame` against the limits and the last accepted
    /// frame, or `None`.
    pub fn check(&self, frame: &SensorFrame<N, D>) -> Option<Rejection> {
        let bad = |field: String, value: f64| Some(Rejection { field, value });
        // (A camera covariance that is not one is the camera's fault: its reading is dropped
        // by `plausible_vision`, the frame kept.)
        if let Err(e) = frame.validate() {
            return bad(e.to_string(), f64::NAN);
        }
        let l = &self.limits;
        for i in 0..N {
            let q = frame.q[i];
            if q < l.joint_lower_rad[i] || q > l.joint_upper_rad[i] {
                return bad(format!("frame.q[{i}]"), q);
            }
            if frame.qd[i].abs() > l.joint_speed_rad_s * l.jump_factor {
                return bad(format!("frame.qd[{i}]"), frame.qd[i]);
            }
        }
        if frame.xd_end.amax() > l.end_speed_m_s * l.jump_factor {
            return bad("frame.xd_end".into(), frame.xd_end.amax());
        }
        let age = frame.t - frame.t_force;
        if !(-1e-9..=l.max_force_age_s).contains(&age) {
            return bad("frame.t_force (age)".into(), age);
        }
        if let Some(last) = &self.last {
            let dt = frame.t - last.t;
            if dt <= 0.0 {
                return bad("frame.t".into(), frame.t);
            }
            let dq = (frame.q - last.q).amax();
            if dq > l.jump_factor * l.joint_speed_rad_s * dt + 1e-6 {
                return bad("frame.q (jump)".into(), dq);
            }
            let dx = (frame.x_end - last.x_end).amax();
            if dx > l.jump_factor * l.end_speed_m_s * dt + 1e-6 {
                return bad("frame.x_end (jump)".into(), dx);
            }
        }
        None
    }

    /// The frame as the wrapped controller may see it: its camera reading dropped when a
    /// feature lies outside the workspace, its capture time is not in the last second, or
    /// its covariance is not symmetric positive definite.
    fn plausible_vision(&mut self, frame: &SensorFrame<N, D>) -> SensorFrame<N, D> {
        let mut out = *frame;
        if let Some(v) = &frame.vision {
            let covariance_ok = v.covariance.is_none_or(|c| match self.judged_covariance {
                Some((judged, ok)) if judged == c => ok,
                _ => {
                    let ok = msp_types::check_covariance("vision.covariance", &c).is_ok();
                    self.judged_covariance = Some((c, ok));
                    ok
                }
            });
            let l = &self.limits;
            let inside = v.features.as_slice().chunks(D).all(|corner| {
                corner
                    .iter()
                    .enumerate()
                    .all(|(i, x)| *x >= l.workspace_lower_m[i] && *x <= l.workspace_upper_m[i])
            });
            let recent = v.t_capture <= frame.t && v.t_capture >= frame.t - 1.0;
            if !(inside && recent && covariance_ok) {
                out.vision = None;
                self.counts.dropped_vision += 1;
            }
        }
        out
    }

    fn stop_with(&mut self, reason: StopReason, t: f64) {
        if self.stop.is_some() {
            return;
        }
        let (q, x_end) = self
            .last
            .as_ref()
            .map_or((SVector::zeros(), SVector::zeros()), |f| (f.q, f.x_end));
        self.stop = Some(SafeStop {
            reason,
            t,
            q,
            x_end,
        });
    }

    /// Whether the frame's joint readings are plausible (finite, inside the joint limits, no
    /// faster than the joints can turn): what a joint-space hold needs, whatever the other
    /// sensors say.
    fn joints_plausible(&self, frame: &SensorFrame<N, D>) -> bool {
        let l = &self.limits;
        (0..N).all(|i| {
            let (q, qd) = (frame.q[i], frame.qd[i]);
            q.is_finite()
                && qd.is_finite()
                && q >= l.joint_lower_rad[i]
                && q <= l.joint_upper_rad[i]
                && qd.abs() <= l.joint_speed_rad_s * l.jump_factor
        })
    }

    /// The command while stopped: hold (see the module's documentation).
    fn hold(&self, frame: &SensorFrame<N, D>) -> Command<N, D> {
        let stop = self.stop.as_ref();
        let (q_stop, x_stop) = stop.map_or((frame.q, frame.x_end), |s| (s.q, s.x_end));
        match self.last_command {
            Some(Command::Position(_)) => Command::Position(x_stop),
            _ if self.joints_plausible(frame) => {
                let l = &self.limits;
                let tau = (q_stop - frame.q) * l.hold_stiffness_n_m_rad
                    - frame.qd * l.hold_damping_n_m_s_rad;
                Command::Torque(tau.zip_map(&l.torque_n_m, |t, m| t.clamp(-m, m)))
            }
            _ => Command::Torque(SVector::zeros()),
        }
    }

    /// `command` within the bounds, or the index of its first non-finite entry.
    fn bound(
        &mut self,
        command: Command<N, D>,
        frame: &SensorFrame<N, D>,
    ) -> core::result::Result<Command<N, D>, usize> {
        let l = self.limits;
        match command {
            Command::Torque(tau) => {
                if let Some(i) = tau.iter().position(|t| !t.is_finite()) {
                    return Err(i);
                }
                let bounded = tau.zip_map(&l.torque_n_m, |t, m| t.clamp(-m, m));
                if bounded != tau {
                    self.counts.bounded_commands += 1;
                }
                self.counts.peak_torque_n_m = self.counts.peak_torque_n_m.max(bounded.amax());
                Ok(Command::Torque(bounded))
            }
            Command::Position(x) => {
                if let Some(i) = x.iter().position(|v| !v.is_finite()) {
                    return Err(i);
                }
                let mut out =
                    x.zip_zip_map(&l.workspace_lower_m, &l.workspace_upper_m, |v, lo, hi| {
                        v.clamp(lo, hi)
                    });
                // The rate limit from the last command sent (the end's position at first).
                let from = match self.last_command {
                    Some(Command::Position(p)) => p,
                    _ => frame.x_end,
                };
                let reach = l.command_speed_m_s * self.inner.period_s();
                let step = out - from;
                if step.norm() > reach {
                    out = from + step * (reach / step.norm());
                }
                // In contact: no deeper past the end than the force budget allows.
                if let Some(k) = l.contact_stiffness_n_m {
                    let f = frame.f_e.norm();
                    if f >= 1.0 {
                        let push = -frame.f_e / f;
                        let allowed = ((0.95 * l.f_max_n - f) / k).max(0.0);
                        let depth = (out - frame.x_end).dot(&push);
                        if depth > allowed {
                            out -= push * (depth - allowed);
                        }
                    }
                }
                if out != x {
                    self.counts.bounded_commands += 1;
                }
                Ok(Command::Position(out))
            }
        }
    }
}

impl<C: Controller<N, D>, const N: usize, const D: usize> Controller<N, D> for Guarded<C, N, D> {
    type Error = ControlError;

    /// One step behind the layer: never an error, never an unbounded command.
    fn step(&mut self, frame: &SensorFrame<N, D>) -> Result<Command<N, D>> {
        // The same frame again (a loop restarted on the last state): the same answer.
        if let (Some(last), Some(command)) = (&self.last, self.last_command)
            && last == frame
            && self.stop.is_none()
        {
            return Ok(command);
        }
        let rejection = self.check(frame);
        let plausible = rejection.is_none();
        if plausible {
            // A reading beyond the F/T sensor's range is an overload: stop.
            if let Some(axis) = frame
                .f_e
                .iter()
                .position(|f| f.abs() > self.limits.ft_range_n)
            {
                self.last = Some(*frame);
                self.stop_with(
                    StopReason::Overload {
                        axis,
                        value_n: frame.f_e[axis],
                    },
                    frame.t,
                );
            }
        }
        if self.stop.is_some() {
            if plausible {
                self.last = Some(*frame);
            }
            return Ok(self.hold(frame));
        }
        if let Some(r) = rejection {
            self.counts.rejected_frames += 1;
            self.streak += 1;
            if self.streak > self.limits.max_rejected_frames {
                let reason = StopReason::SensorFault {
                    field: r.field.clone(),
                    value: r.value,
                };
                self.last_rejection = Some(r);
                self.stop_with(reason, frame.t);
                return Ok(self.hold(frame));
            }
            self.last_rejection = Some(r);
            // Ride it out: the last command again (it left bounded).
            return Ok(self.last_command.unwrap_or_else(|| self.hold(frame)));
        }
        self.streak = 0;
        self.counts.peak_joint_speed_rad_s =
            self.counts.peak_joint_speed_rad_s.max(frame.qd.amax());
        self.counts.peak_end_speed_m_s = self.counts.peak_end_speed_m_s.max(frame.xd_end.amax());
        let seen = self.plausible_vision(frame);
        let outcome = self.inner.step(&seen);
        self.last = Some(*frame);
        let command = match outcome {
            Ok(c) => c,
            Err(e) => {
                self.stop_with(
                    StopReason::ControllerFault {
                        message: e.to_string(),
                    },
                    frame.t,
                );
                return Ok(self.hold(frame));
            }
        };
        match self.bound(command, frame) {
            Ok(c) => {
                self.last_command = Some(c);
                Ok(c)
            }
            Err(index) => {
                self.stop_with(StopReason::CommandFault { index }, frame.t);
                Ok(self.hold(frame))
            }
        }
    }

    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    fn decision(&self) -> Option<Decision> {
        self.inner.decision()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pliability::{ImpedanceParams, PliabilityModel};
    use crate::test_stage::Stage;
    use crate::{CartesianController, Compliance, InnerLoop};
    use nalgebra::{Vector2, Vector6};

    /// Sends a set command and remembers what it saw.
    #[derive(Debug, Clone)]
    struct Scripted {
        command: Command<2, 2>,
        steps: u32,
        seen: Option<SensorFrame<2, 2>>,
        fail: bool,
    }

    impl Controller<2, 2> for Scripted {
        type Error = ControlError;
        fn step(&mut self, frame: &SensorFrame<2, 2>) -> Result<Command<2, 2>> {
            self.steps += 1;
            self.seen = Some(*frame);
            if self.fail {
                return Err(ControlError::Config {
                    field: "scripted".into(),
                    value: 0.0,
                    requirement: "fails on purpose",
                });
            }
            Ok(self.command)
        }
        fn period_s(&self) -> f64 {
            1e-3
        }
    }

    fn limits() -> SafetyLimits<2, 2> {
        SafetyLimits {
            ft_range_n: 100.0,
            joint_lower_rad: Vector2::repeat(-1.0),
            joint_upper_rad: Vector2::repeat(1.0),
            joint_speed_rad_s: 2.0,
            end_speed_m_s: 2.0,
            jump_factor: 1.5,
            max_force_age_s: 0.01,
            torque_n_m: Vector2::new(10.0, 5.0),
            workspace_lower_m: Vector2::repeat(-0.5),
            workspace_upper_m: Vector2::repeat(0.5),
            command_speed_m_s: 0.1,
            contact_stiffness_n_m: Some(1e4),
            f_max_n: 10.0,
            max_rejected_frames: 3,
            hold_stiffness_n_m_rad: 50.0,
            hold_damping_n_m_s_rad: 5.0,
        }
    }

    fn frame(t: f64, x: f64) -> SensorFrame<2, 2> {
        let mut f = SensorFrame::zeroed(t);
        f.q = Vector2::new(x, 0.0);
        f.x_end = Vector2::new(x, 0.0);
        f
    }

    fn scripted(command: Command<2, 2>) -> Guarded<Scripted, 2, 2> {
        Guarded::new(
            Scripted {
                command,
                steps: 0,
                seen: None,
                fail: false,
            },
            limits(),
        )
        .unwrap()
    }

    #[test]
    fn a_glitched_frame_never_reaches_the_controller_and_the_last_command_repeats() {
        let mut g = scripted(Command::Torque(Vector2::new(1.0, -1.0)));
        assert_eq!(
            g.step(&frame(0.0, 0.0)).unwrap(),
            Command::Torque(Vector2::new(1.0, -1.0))
        );
        for (field, set) in [
            (
                "frame.q[0]",
                (|f: &mut SensorFrame<2, 2>| f.q[0] = 1e300) as fn(&mut _),
            ),
            ("frame.q (jump)", |f| f.q[1] = 0.5),
            ("frame.x_end (jump)", |f| f.x_end[0] = 0.3),
            ("frame.qd[1]", |f| f.qd[1] = -1e4),
            ("frame.xd_end", |f| f.xd_end[0] = 1e300),
            ("frame.t", |f| {
                f.t = -1.0;
                f.t_force = -1.0;
            }),
            ("frame.f_e", |f| f.f_e[0] = f64::NAN),
            // A stalled F/T stream (its reading 20 ms old), and one from the future.
            ("frame.t_force (age)", |f| f.t_force -= 0.02),
            ("frame.t_force (age)", |f| f.t_force += 1e-3),
        ] {
            g.inner.command = Command::Torque(Vector2::new(9.0, 9.0));
            let mut bad = frame(1e-3, 0.0);
            set(&mut bad);
            let c = g.step(&bad).unwrap();
            assert_eq!(c, Command::Torque(Vector2::new(1.0, -1.0)), "{field}");
            assert!(
                g.last_rejection().unwrap().field.contains(field),
                "{field}: {:?}",
                g.last_rejection()
            );
            assert_eq!(
                g.inner.steps, 1,
                "{field}: the controller never stepped on it"
            );
            g.streak = 0;
        }
        assert_eq!(g.counts().rejected_frames, 9);
        assert!(g.safe_stop().is_none());
    }

    #[test]
    fn the_wrapped_state_after_a_rejected_frame_is_the_state_without_it() {
        // A Cartesian controller (impedance, position servo) with and without a spike frame
        // between two good ones: the same state and the same next command.
        let x0 = Vector2::new(0.0, 0.0);
        let make = || {
            let model =
                PliabilityModel::new(ImpedanceParams::experiment(), 40.0, 1e-3, x0).unwrap();
            let inner = CartesianController::new(
                Stage,
                Compliance::Impedance(model),
                InnerLoop::PositionServo,
                Vector2::new(0.05, 0.0),
                Vector2::new(-5.0, 0.0),
            )
            .unwrap();
            Guarded::new(inner, limits()).unwrap()
        };
        let (mut a, mut b) = (make(), make());
        let good = |t: f64| {
            let mut f = frame(t, 0.0);
            f.f_e = Vector2::new(-3.0, 0.5);
            f
        };
        for g in [&mut a, &mut b] {
            g.step(&good(0.0)).unwrap();
        }
        let mut spike = good(1e-3);
        spike.f_e = Vector2::new(-1e300, 0.0);
        // 1e300 N is beyond the sensor's range: a spike of plausible size instead, 1e4 N on
        // a sensor of range 1e5 N, is what must be ridden out without touching the state.
        a.limits.ft_range_n = 1e6;
        b.limits.ft_range_n = 1e6;
        spike.f_e = Vector2::new(-1e4, 0.0);
        spike.x_end[0] = 0.2; // and a position glitch, so the frame is rejected
        a.step(&spike).unwrap();
        let ca = a.step(&good(2e-3)).unwrap();
        let cb = b.step(&good(2e-3)).unwrap();
        assert_eq!(ca, cb);
        // Every field of the two controllers (their Debug output: the whole state).
        assert_eq!(format!("{:?}", a.inner()), format!("{:?}", b.inner()));
    }

    #[test]
    fn an_overload_stops_the_arm_and_holds_it_bounded() {
        let mut g = scripted(Command::Torque(Vector2::new(1.0, 1.0)));
        g.step(&frame(0.0, 0.1)).unwrap();
        let mut over = frame(1e-3, 0.1);
        over.f_e[1] = 1e4;
        let c = g.step(&over).unwrap();
        let stop = g.safe_stop().unwrap();
        assert_eq!(
            stop.reason,
            StopReason::Overload {
                axis: 1,
                value_n: 1e4
            }
        );
        assert_eq!(stop.q, Vector2::new(0.1, 0.0));
        // The hold: towards the stop pose, damped, within the torque limits.
        assert_eq!(c, Command::Torque(Vector2::zeros()));
        let mut moved = frame(2e-3, 0.1015);
        moved.qd = Vector2::new(0.5, 0.0);
        let Command::Torque(tau) = g.step(&moved).unwrap() else {
            panic!("a torque hold")
        };
        assert!(
            (tau[0] - (50.0 * -0.0015 - 5.0 * 0.5)).abs() < 1e-12,
            "{tau}"
        );
        // A stiff hold saturates at the joints' limits.
        g.limits.hold_stiffness_n_m_rad = 1e6;
        let mut back = frame(3e-3, 0.1);
        back.q[1] = 1e-3;
        let Command::Torque(tau) = g.step(&back).unwrap() else {
            panic!("a torque hold")
        };
        assert_eq!(tau, Vector2::new(0.0, -5.0));
        // An implausible frame while stopped: no torque at all.
        let mut bad = frame(4e-3, 0.1);
        bad.q[0] = 1e300;
        assert_eq!(g.step(&bad).unwrap(), Command::Torque(Vector2::zeros()));
        // The controller was never stepped after the stop.
        assert_eq!(g.inner.steps, 1);
        // And a position robot holds its last accepted position.
        let mut p = scripted(Command::Position(Vector2::new(0.1, 0.0)));
        p.step(&frame(0.0, 0.1)).unwrap();
        let mut over = frame(1e-3, 0.1);
        over.f_e[0] = -500.0;
        assert_eq!(
            p.step(&over).unwrap(),
            Command::Position(Vector2::new(0.1, 0.0))
        );
    }

    #[test]
    fn a_fault_that_lasts_or_a_failing_controller_ends_in_a_typed_stop() {
        let mut g = scripted(Command::Torque(Vector2::new(1.0, 1.0)));
        g.step(&frame(0.0, 0.0)).unwrap();
        for k in 1..=4 {
            let mut bad = frame(f64::from(k) * 1e-3, 0.0);
            bad.q[0] = f64::NAN;
            g.step(&bad).unwrap();
            assert_eq!(g.safe_stop().is_some(), k == 4, "{k}");
        }
        assert!(matches!(
            g.safe_stop().unwrap().reason,
            StopReason::SensorFault { .. }
        ));
        // A controller that fails on a good frame.
        let mut f = scripted(Command::Torque(Vector2::zeros()));
        f.inner.fail = true;
        f.step(&frame(0.0, 0.0)).unwrap();
        assert!(matches!(
            f.safe_stop().unwrap().reason,
            StopReason::ControllerFault { .. }
        ));
        // A non-finite command.
        let mut n = scripted(Command::Torque(Vector2::new(0.0, f64::INFINITY)));
        assert_eq!(
            n.step(&frame(0.0, 0.0)).unwrap(),
            Command::Torque(Vector2::zeros())
        );
        assert_eq!(
            n.safe_stop().unwrap().reason,
            StopReason::CommandFault { index: 1 }
        );
    }

    #[test]
    fn commands_leave_bounded() {
        // Torques saturate per joint.
        let mut g = scripted(Command::Torque(Vector2::new(1e302, -7.0)));
        assert_eq!(
            g.step(&frame(0.0, 0.0)).unwrap(),
            Command::Torque(Vector2::new(10.0, -5.0))
        );
        assert_eq!(g.counts().bounded_commands, 1);
        // Positions: inside the box and at most 0.1 m/s (0.1 mm per 1 ms period).
        let mut p = scripted(Command::Position(Vector2::new(3.0, 0.0)));
        let Command::Position(x) = p.step(&frame(0.0, 0.0)).unwrap() else {
            panic!("a position")
        };
        assert!((x - Vector2::new(1e-4, 0.0)).norm() < 1e-15, "{x}");
        // In contact (3 N pushing back along -x): at most (9.5 - 3) / 1e4 = 0.65 mm deeper.
        let mut c = scripted(Command::Position(Vector2::new(0.05, 0.0)));
        c.limits.command_speed_m_s = 1e3;
        let mut touching = frame(0.0, 0.0);
        touching.f_e = Vector2::new(-3.0, 0.0);
        let Command::Position(x) = c.step(&touching).unwrap() else {
            panic!("a position")
        };
        assert!((x[0] - 6.5e-4).abs() < 1e-12, "{x}");
        // A camera reading outside the workspace never reaches the controller.
        let mut v = scripted(Command::Torque(Vector2::zeros()));
        let mut seen = frame(0.1, 0.0);
        seen.vision = Some(msp_types::Vision::new(
            0.07,
            Vector6::new(0.0, 0.01, 0.08, 0.0, 1e300, -0.01),
        ));
        v.step(&seen).unwrap();
        assert!(v.inner.seen.unwrap().vision.is_none());
        assert_eq!(v.counts().dropped_vision, 1);
        // Its capture time in the future: dropped too; a good one passes.
        let mut later = frame(0.2, 0.0);
        later.vision = Some(msp_types::Vision::new(
            0.17,
            Vector6::new(0.0, 0.01, 0.08, 0.0, 0.0, -0.01),
        ));
        v.step(&later).unwrap();
        assert!(v.inner.seen.unwrap().vision.is_some());
        // A covariance that is no covariance (a camera's singular fit): the reading dropped,
        // the frame itself accepted, again while the camera holds it; a proper one passes
        // with its reading; a NaN in it rejects the frame, as a NaN feature does.
        let good = later.vision.unwrap();
        let mut singular = frame(0.3, 0.0);
        singular.vision = Some(
            msp_types::Vision::new(0.27, good.features)
                .with_covariance(msp_types::FeatureCovariance::zeros()),
        );
        v.step(&singular).unwrap();
        assert!(v.inner.seen.unwrap().vision.is_none());
        assert_eq!(
            (v.counts().dropped_vision, v.counts().rejected_frames),
            (2, 0)
        );
        let mut held = frame(0.31, 0.0);
        held.vision = singular.vision;
        v.step(&held).unwrap();
        assert!(v.inner.seen.unwrap().vision.is_none());
        assert_eq!(v.counts().dropped_vision, 3);
        let mut proper = frame(0.4, 0.0);
        let sigma = msp_types::FeatureCovariance::identity() * 1e-8;
        proper.vision = Some(msp_types::Vision::new(0.37, good.features).with_covariance(sigma));
        v.step(&proper).unwrap();
        assert_eq!(
            v.inner.seen.unwrap().vision.unwrap().covariance,
            Some(sigma)
        );
        let mut nan = frame(0.5, 0.0);
        let mut bad = sigma;
        bad[(3, 3)] = f64::NAN;
        nan.vision = Some(msp_types::Vision::new(0.47, good.features).with_covariance(bad));
        v.step(&nan).unwrap();
        assert_eq!(v.counts().rejected_frames, 1);
    }

    #[test]
    fn the_same_frame_again_gets_the_same_command_without_a_step() {
        let mut g = scripted(Command::Torque(Vector2::new(1.0, 2.0)));
        let f = frame(0.5, 0.1);
        let first = g.step(&f).unwrap();
        g.inner.command = Command::Torque(Vector2::new(3.0, 3.0));
        assert_eq!(g.step(&f).unwrap(), first);
        assert_eq!((g.inner.steps, g.counts().rejected_frames), (1, 0));
        // The same time with other readings is no repeat: rejected.
        let mut other = f;
        other.qd[0] = 0.1;
        g.step(&other).unwrap();
        assert_eq!(g.counts().rejected_frames, 1);
    }

    #[test]
    fn bad_limits_are_refused_naming_the_field() {
        let mut l = limits();
        l.joint_upper_rad[1] = -2.0;
        let e = Guarded::new(scripted(Command::Torque(Vector2::zeros())).inner, l).unwrap_err();
        assert!(e.to_string().contains("safety.joint_lower_rad[1]"), "{e}");
        let mut l = limits();
        l.torque_n_m[0] = f64::NAN;
        assert!(
            l.validate()
                .unwrap_err()
                .to_string()
                .contains("torque_n_m[0]")
        );
        let mut l = limits();
        l.contact_stiffness_n_m = Some(-1.0);
        assert!(l.validate().is_err());
    }
}
