//! The controller interface: a sensor frame in, a command out.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::decision::Decision;
use crate::sensor::SensorFrame;

/// What a controller asks of the robot for the next control period.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Command<const N: usize, const D: usize> {
    /// Joint torques `tau`, N m (the simulated arm, through the sliding-mode loop of (66)).
    Torque(SVector<f64, N>),
    /// A Cartesian command position `X_c` for a robot with its own position servo (the UR3 of
    /// the experiments received the command positions directly, section 4.2), m.
    Position(SVector<f64, D>),
}

/// How many periods of `short_s` make `long_s`, when that is a whole number of at least 1
/// (within a relative 1e-6, the rounding of a period written in decimal); `None` otherwise
/// (also for a non-finite or non-positive ratio). The check every loop's period must pass
/// against the loop that runs it: no period is rounded silently.
pub fn whole_periods(long_s: f64, short_s: f64) -> Option<u64> {
    let ratio = long_s / short_s;
    let whole = ratio.round();
    (ratio.is_finite() && whole >= 1.0 && (ratio - whole).abs() <= 1e-6 * whole)
        .then_some(whole as u64)
}

/// A controller of a robot with `N` joints in task dimension `D`.
///
/// It sees only what a real controller would: the sensor frames and whatever models it was
/// built with (kinematics through [`crate::Robot`], its own nominal inertia), never the plant.
pub trait Controller<const N: usize, const D: usize> {
    /// Why a step failed.
    type Error: std::error::Error + Send + Sync + 'static;

    /// One control step: the latest frame in, the command for the next period out.
    ///
    /// # Errors
    /// Controller-specific; a frame with non-finite readings must give an error, not a panic.
    fn step(&mut self, frame: &SensorFrame<N, D>) -> Result<Command<N, D>, Self::Error>;

    /// The period this controller is stepped at, s: the `dt` its models were discretised
    /// with. A loop that runs it (a simulator, a robot driver) must step it at exactly this
    /// period and refuse a mismatch rather than run it at another.
    fn period_s(&self) -> f64;

    /// The controller's latest task assessment, if it makes one. A closed loop stops once
    /// this says [`Decision::Finish`].
    fn decision(&self) -> Option<Decision> {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;
    use nalgebra::Vector2;

    /// Holds a fixed Cartesian position and reports Finish once the end is close to it.
    struct Hold {
        target: Vector2<f64>,
        done: bool,
    }

    impl Controller<4, 2> for Hold {
        type Error = Error;
        fn step(&mut self, frame: &SensorFrame<4, 2>) -> Result<Command<4, 2>, Error> {
            frame.validate()?;
            self.done = (frame.x_end - self.target).norm() < 1e-3;
            Ok(Command::Position(self.target))
        }
        fn period_s(&self) -> f64 {
            1e-3
        }
        fn decision(&self) -> Option<Decision> {
            Some(if self.done {
                Decision::Finish
            } else {
                Decision::Unfinish
            })
        }
    }

    #[test]
    fn whole_periods_accepts_only_whole_multiples() {
        assert_eq!(whole_periods(1e-3, 50e-6), Some(20));
        assert_eq!(
            whole_periods(0.3e-3, 0.1e-3),
            Some(3),
            "decimal rounding is whole"
        );
        assert_eq!(whole_periods(5e-6, 5e-6), Some(1));
        for (long, short) in [(75e-6, 50e-6), (1e-6, 5e-6), (0.0, 1e-6), (f64::NAN, 1e-6)] {
            assert_eq!(whole_periods(long, short), None, "{long} / {short}");
        }
        assert_eq!(whole_periods(1e-3, 0.0), None);
    }

    #[test]
    fn a_controller_through_the_trait() {
        let mut c = Hold {
            target: Vector2::new(0.1, 0.0),
            done: false,
        };
        let mut f = SensorFrame::zeroed(0.0);
        assert_eq!(
            c.step(&f).unwrap(),
            Command::Position(Vector2::new(0.1, 0.0))
        );
        assert_eq!(c.decision(), Some(Decision::Unfinish));
        assert_eq!(c.period_s(), 1e-3);
        f.x_end = Vector2::new(0.1, 0.0);
        c.step(&f).unwrap();
        assert_eq!(c.decision(), Some(Decision::Finish));
        f.qd[0] = f64::NAN;
        assert!(c.step(&f).is_err());
    }
}
