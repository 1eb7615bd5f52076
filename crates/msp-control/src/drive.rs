//! The drive: the sliding mode of (63)-(66) as a robot's own servo, at its own period,
//! tracking the command positions `X_c` that an outer controller sends at the robot's period.
//!
//! The paper's 4.2 splits the loop in two: the perception strategy and the pliability model
//! produce `X_c`, and a fast inner loop makes the arm follow it. A real robot offers the outer
//! loop a command period (1 ms for a torque-controlled arm, 2 ms for a UR e-Series, 8 ms for a
//! CB3) and runs its servo much faster. [`SlidingDrive`] is that servo for the simulated arm:
//! it steps an outer [`Controller`] every `ratio` of its own periods, takes its
//! [`Command::Position`] (the typed interface a position-controlled robot accepts), and
//! interpolates between the last two commands, as a robot's servo does (UR's `servoj`
//! smooths its targets over a lookahead time in the same spirit): over each outer period the
//! reference follows the cubic Hermite segment from the previous command to the newest, with
//! the commands' difference quotients as the end velocities. Position and velocity are
//! continuous across the periods (a reference that jumps or whose velocity jumps at every
//! command kicks the stiff sliding mode, and the contact force with it), a stream of commands
//! at constant velocity is followed exactly, and the tool reaches each command one outer
//! period after it was sent. That period of delay is part of the force loop (see
//! [`crate::stability`]).

use nalgebra::SVector;

use msp_types::{Command, Controller, Decision, Robot, SensorFrame};

use crate::error::{ControlError, Result};
use crate::pliability::CartesianReference;
use crate::sliding::{SlidingMode, SlidingState};

/// Outer periods of delay the drive's interpolation adds between a command and the tool.
pub const INTERPOLATION_DELAY_PERIODS: usize = 1;

/// The sliding mode (63)-(66) at `period_s`, following an outer controller's command
/// positions interpolated over its longer period.
#[derive(Debug, Clone)]
pub struct SlidingDrive<R, C, const N: usize, const D: usize> {
    robot: R,
    sliding: SlidingMode<N, D>,
    outer: C,
    period_s: f64,
    ratio: u64,
    tick: u64,
    from: Option<SVector<f64, D>>,
    from_velocity: SVector<f64, D>,
    to: SVector<f64, D>,
    to_velocity: SVector<f64, D>,
    reference: CartesianReference<D>,
    state: Option<SlidingState<D>>,
}

impl<R: Robot<N, D>, C: Controller<N, D>, const N: usize, const D: usize> SlidingDrive<R, C, N, D> {
    /// A drive for `robot` (its kinematics) with the sliding mode `sliding` at `period_s`,
    /// stepping `outer` at the outer's own period.
    ///
    /// # Errors
    /// [`ControlError::Config`] when `period_s` is not finite and positive, or the outer
    /// period is not a whole multiple (at least 1) of it.
    pub fn new(robot: R, sliding: SlidingMode<N, D>, outer: C, period_s: f64) -> Result<Self> {
        crate::error::check_config("drive.period_s", period_s, 0.0, true)?;
        let outer_period = outer.period_s();
        let ratio = msp_types::whole_periods(outer_period, period_s).ok_or_else(|| {
            ControlError::Config {
                field: "drive.outer.period_s".into(),
                value: outer_period,
                requirement: "must be a whole multiple (>= 1) of the drive's period",
            }
        })?;
        Ok(Self {
            robot,
            sliding,
            outer,
            period_s,
            ratio,
            tick: 0,
            from: None,
            from_velocity: SVector::zeros(),
            to: SVector::zeros(),
            to_velocity: SVector::zeros(),
            reference: CartesianReference::at_rest(SVector::zeros()),
            state: None,
        })
    }

    /// The outer controller.
    pub fn outer(&self) -> &C {
        &self.outer
    }

    /// The outer controller, mutable.
    pub fn outer_mut(&mut self) -> &mut C {
        &mut self.outer
    }

    /// Drive periods per outer period.
    pub fn ratio(&self) -> u64 {
        self.ratio
    }

    /// The reference the sliding mode tracked at the last step (the interpolated `X_c`).
    pub fn reference(&self) -> &CartesianReference<D> {
        &self.reference
    }

    /// The latest sliding variables.
    pub fn sliding_state(&self) -> Option<&SlidingState<D>> {
        self.state.as_ref()
    }

    /// One drive period: the outer controller's step when one is due, then the sliding
    /// mode's torque towards the interpolated command.
    ///
    /// # Errors
    /// The outer controller's error (as [`ControlError::Component`] with its text), a
    /// [`Command::Torque`] from it (a drive takes positions only), a non-finite command, a
    /// bad frame, or a singular Jacobian.
    pub fn compute(&mut self, frame: &SensorFrame<N, D>) -> Result<Command<N, D>> {
        frame.validate()?;
        if self.tick == 0 {
            let command = self
                .outer
                .step(frame)
                .map_err(|e| ControlError::Component {
                    component: "drive.outer",
                    message: e.to_string(),
                })?;
            let Command::Position(x) = command else {
                return Err(ControlError::Config {
                    field: "drive.outer.command".into(),
                    value: f64::NAN,
                    requirement: "must be Command::Position (a drive servos positions)",
                });
            };
            msp_types::error::check_all_finite("drive.outer.command", x.iter())?;
            let period = self.period_s * self.ratio as f64;
            match self.from {
                // The first command starts at rest where it is.
                None => {
                    self.from = Some(x);
                    self.to = x;
                }
                Some(_) => {
                    self.from = Some(self.to);
                    self.from_velocity = self.to_velocity;
                    self.to_velocity = (x - self.to) / period;
                    self.to = x;
                }
            }
        }
        let from = self.from.unwrap_or(self.to);
        let period = self.period_s * self.ratio as f64;
        let tau = self.tick as f64 / self.ratio as f64;
        self.reference = hermite(
            &from,
            &self.from_velocity,
            &self.to,
            &self.to_velocity,
            period,
            tau,
        );
        self.tick = (self.tick + 1) % self.ratio;
        let (tau, state) = self.sliding.torque(&self.robot, frame, &self.reference)?;
        msp_types::error::check_all_finite("drive.torque", tau.iter())?;
        self.state = Some(state);
        Ok(Command::Torque(tau))
    }
}

/// The cubic Hermite segment from `p0` (velocity `v0`) to `p1` (velocity `v1`) over `period`
/// at the fraction `tau` in `[0, 1)`: position, velocity and acceleration.
fn hermite<const D: usize>(
    p0: &SVector<f64, D>,
    v0: &SVector<f64, D>,
    p1: &SVector<f64, D>,
    v1: &SVector<f64, D>,
    period: f64,
    tau: f64,
) -> CartesianReference<D> {
    let (t2, t3) = (tau * tau, tau * tau * tau);
    let (m0, m1) = (v0 * period, v1 * period);
    let x = p0 * (2.0 * t3 - 3.0 * t2 + 1.0)
        + m0 * (t3 - 2.0 * t2 + tau)
        + p1 * (-2.0 * t3 + 3.0 * t2)
        + m1 * (t3 - t2);
    let xd = (p0 * (6.0 * t2 - 6.0 * tau)
        + m0 * (3.0 * t2 - 4.0 * tau + 1.0)
        + p1 * (-6.0 * t2 + 6.0 * tau)
        + m1 * (3.0 * t2 - 2.0 * tau))
        / period;
    let xdd = (p0 * (12.0 * tau - 6.0)
        + m0 * (6.0 * tau - 4.0)
        + p1 * (-12.0 * tau + 6.0)
        + m1 * (6.0 * tau - 2.0))
        / (period * period);
    CartesianReference { x, xd, xdd }
}

impl<R: Robot<N, D>, C: Controller<N, D>, const N: usize, const D: usize> Controller<N, D>
    for SlidingDrive<R, C, N, D>
{
    type Error = ControlError;

    fn step(&mut self, frame: &SensorFrame<N, D>) -> Result<Command<N, D>> {
        self.compute(frame)
    }

    fn period_s(&self) -> f64 {
        self.period_s
    }

    fn decision(&self) -> Option<Decision> {
        self.outer.decision()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sliding::SlidingModeGains;
    use crate::test_stage::Stage;
    use nalgebra::{Matrix2, Vector2};

    /// Sends a scripted position every `period_s`, counting its steps.
    struct Script {
        positions: Vec<Vector2<f64>>,
        steps: usize,
        period_s: f64,
        torque: bool,
    }

    impl Controller<2, 2> for Script {
        type Error = msp_types::Error;
        fn step(
            &mut self,
            _: &SensorFrame<2, 2>,
        ) -> core::result::Result<Command<2, 2>, Self::Error> {
            let x = self.positions[self.steps.min(self.positions.len() - 1)];
            self.steps += 1;
            Ok(if self.torque {
                Command::Torque(x)
            } else {
                Command::Position(x)
            })
        }
        fn period_s(&self) -> f64 {
            self.period_s
        }
        fn decision(&self) -> Option<Decision> {
            Some(Decision::Unfinish)
        }
    }

    fn drive(script: Script, period: f64) -> Result<SlidingDrive<Stage, Script, 2, 2>> {
        let gains = SlidingModeGains {
            pinv_damping: 0.0,
            ..SlidingModeGains::paper().with_lambda(200.0)
        };
        let sliding = SlidingMode::new(gains, Matrix2::identity(), Vector2::zeros())?;
        SlidingDrive::new(Stage, sliding, script, period)
    }

    fn script(period_s: f64) -> Script {
        Script {
            positions: vec![
                Vector2::new(0.0, 0.0),
                Vector2::new(0.01, 0.0),
                Vector2::new(0.03, -0.01),
            ],
            steps: 0,
            period_s,
            torque: false,
        }
    }

    #[test]
    fn the_reference_reaches_each_command_one_period_later_smoothly() {
        let mut d = drive(script(1e-3), 1e-4).unwrap();
        assert_eq!(d.ratio(), 10);
        assert_eq!(d.period_s(), 1e-4);
        let frame = SensorFrame::zeroed(0.0);
        let mut refs = Vec::new();
        for _ in 0..40 {
            d.step(&frame).unwrap();
            refs.push(*d.reference());
        }
        assert_eq!(
            d.outer().steps,
            4,
            "the outer loop ran once per 10 drive steps"
        );
        // First period: at rest at the first command.
        assert!(
            refs[..10]
                .iter()
                .all(|r| r.x.norm() == 0.0 && r.xd.norm() == 0.0)
        );
        // Each period starts where the previous command was (one period late).
        assert_eq!(refs[20].x, Vector2::new(0.01, 0.0));
        assert_eq!(refs[30].x, Vector2::new(0.03, -0.01));
        // C1: position and velocity continuous across every boundary. One drive step moves
        // the reference by its Taylor expansion up to the jerk term (the segments' jerk here
        // is at most 6 * 0.03 m / (1 ms)^3 = 1.8e8 m/s^3: 3e-5 m and 0.9 m/s over 0.1 ms),
        // against moves of about 1 mm and speeds of 10-20 m/s of this fast script.
        for k in [10, 20, 30] {
            let (before, after) = (refs[k - 1], refs[k]);
            let predicted = before.x + before.xd * 1e-4 + before.xdd * 0.5e-8;
            assert!((after.x - predicted).norm() < 3e-5, "x at {k}");
            assert!(
                (after.xd - (before.xd + before.xdd * 1e-4)).norm() < 0.9,
                "v at {k}"
            );
        }
        // The segment from 0.01 (velocity 10 mm/ms) to 0.03 (20 mm/ms) arrives with the last
        // command's secant velocity.
        let end = hermite(
            &Vector2::new(0.01, 0.0),
            &Vector2::new(10.0, 0.0),
            &Vector2::new(0.03, -0.01),
            &Vector2::new(20.0, -10.0),
            1e-3,
            1.0,
        );
        assert!((end.x - Vector2::new(0.03, -0.01)).norm() < 1e-15);
        assert!((end.xd - Vector2::new(20.0, -10.0)).norm() < 1e-9);
        assert_eq!(d.decision(), Some(Decision::Unfinish));
    }

    #[test]
    fn a_command_stream_at_constant_velocity_is_followed_exactly_one_period_late() {
        // The Hermite segment of a straight line at constant speed is that line.
        let positions = (0..20).map(|k| Vector2::new(0.001 * f64::from(k), -0.0005 * f64::from(k)));
        let mut d = drive(
            Script {
                positions: positions.collect(),
                steps: 0,
                period_s: 1e-3,
                torque: false,
            },
            2.5e-4,
        )
        .unwrap();
        let frame = SensorFrame::zeroed(0.0);
        for n in 0..60 {
            d.step(&frame).unwrap();
            // From the third period on: the line, one period (4 drive steps) late.
            if n >= 8 {
                let t = (n as f64 - 4.0) * 2.5e-4;
                let line = Vector2::new(1.0, -0.5) * t;
                assert!((d.reference().x - line).norm() < 1e-12, "{n}");
                assert!((d.reference().xd - Vector2::new(1.0, -0.5)).norm() < 1e-9);
                assert!(d.reference().xdd.norm() < 1e-6);
            }
        }
    }

    #[test]
    fn the_drive_follows_the_commands_on_a_stage() {
        // An ideal stage integrated at the drive's period: the tool ends on the last command.
        let mut d = drive(script(1e-3), 1e-4).unwrap();
        let mut frame = SensorFrame::zeroed(0.0);
        for _ in 0..5000 {
            let Command::Torque(acc) = d.step(&frame).unwrap() else {
                panic!("a drive sends torques")
            };
            frame.qd += acc * 1e-4;
            frame.q += frame.qd * 1e-4;
            frame.x_end = frame.q;
            frame.xd_end = frame.qd;
        }
        assert!((frame.x_end - Vector2::new(0.03, -0.01)).norm() < 1e-5);
    }

    #[test]
    fn mismatched_periods_and_torque_commands_are_refused() {
        for period in [3e-4, 2e-3, 0.0, f64::NAN] {
            assert!(drive(script(1e-3), period).is_err(), "{period}");
        }
        let mut torque = script(1e-3);
        torque.torque = true;
        let mut d = drive(torque, 1e-4).unwrap();
        let e = d.step(&SensorFrame::zeroed(0.0)).unwrap_err();
        assert!(e.to_string().contains("drive.outer.command"), "{e}");
        let mut bad = script(1e-3);
        bad.positions = vec![Vector2::new(f64::NAN, 0.0)];
        assert!(
            drive(bad, 1e-4)
                .unwrap()
                .step(&SensorFrame::zeroed(0.0))
                .is_err()
        );
    }
}
