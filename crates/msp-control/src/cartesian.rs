//! A Cartesian controller: a target `X_e` in, a command out, through the pliability model and
//! an inner loop. The MSP strategy and the baselines set the target; this turns it into motion.

use nalgebra::SVector;

use msp_types::{Command, Controller, Robot, SensorFrame};

use crate::approach::GuardedApproach;
use crate::error::{ControlError, Result};
use crate::pliability::{CartesianReference, PliabilityModel, ReferenceFilter};
use crate::sliding::{SlidingMode, SlidingState};
use crate::variable::VariableImpedance;

/// How the command position is shaped from the target.
#[derive(Debug, Clone, PartialEq)]
pub enum Compliance<const D: usize> {
    /// The pliability model of (61): `X_c` yields to the contact force.
    Impedance(PliabilityModel<D>),
    /// No impedance model (baseline 1 of Fig. 20): `X_c` is the smoothed target itself.
    Rigid(ReferenceFilter<D>),
    /// Variable impedance (baseline 2 of Fig. 20): the pliability model with its parameters
    /// adapted online from the force error.
    Variable(VariableImpedance<D>),
}

/// What turns `X_c` into a robot command.
#[derive(Debug, Clone, PartialEq)]
pub enum InnerLoop<const N: usize, const D: usize> {
    /// Joint torques from the sliding mode of (63)-(66) (simulation).
    SlidingMode(SlidingMode<N, D>),
    /// `X_c` sent to a robot with its own position servo (the UR3 of the experiments).
    PositionServo,
}

/// Target in, command out: compliance shaping, then the inner loop.
#[derive(Debug, Clone)]
pub struct CartesianController<R, const N: usize, const D: usize> {
    robot: R,
    compliance: Compliance<D>,
    inner: InnerLoop<N, D>,
    target: SVector<f64, D>,
    f_desired: SVector<f64, D>,
    command: CartesianReference<D>,
    sliding: Option<SlidingState<D>>,
    approach: Option<GuardedApproach>,
}

impl<R: Robot<N, D>, const N: usize, const D: usize> CartesianController<R, N, D> {
    /// A controller for `robot` (its kinematics only) holding `target` with desired force
    /// vector `f_desired` (pointing back out of the hole; zero for pure motion).
    ///
    /// # Errors
    /// When `target` or `f_desired` is not finite.
    pub fn new(
        robot: R,
        compliance: Compliance<D>,
        inner: InnerLoop<N, D>,
        target: SVector<f64, D>,
        f_desired: SVector<f64, D>,
    ) -> Result<Self> {
        msp_types::error::check_all_finite("controller.target", target.iter())?;
        msp_types::error::check_all_finite("controller.f_desired", f_desired.iter())?;
        Ok(Self {
            robot,
            compliance,
            inner,
            target,
            f_desired,
            command: CartesianReference::at_rest(target),
            sliding: None,
            approach: None,
        })
    }

    /// The same controller with a guarded approach: the target's speed limit is the
    /// approach's (fast before its guard depth, slow after it or once in contact), set every
    /// control period from the depth of the last command `X_c` (where the tool is heading).
    pub fn with_approach(mut self, approach: GuardedApproach) -> Self {
        self.approach = Some(approach);
        self
    }

    /// The guarded approach, if any.
    pub fn approach(&self) -> Option<&GuardedApproach> {
        self.approach.as_ref()
    }

    /// The guarded approach, if any, to move its guard.
    pub fn approach_mut(&mut self) -> Option<&mut GuardedApproach> {
        self.approach.as_mut()
    }

    /// The reference filter that smooths the target.
    pub fn reference(&self) -> &ReferenceFilter<D> {
        match &self.compliance {
            Compliance::Impedance(m) => m.reference(),
            Compliance::Rigid(f) => f,
            Compliance::Variable(v) => v.model().reference(),
        }
    }

    /// Changes the target's speed limit (see [`ReferenceFilter::set_max_speed`]); with a
    /// guarded approach the next control period sets its own.
    ///
    /// # Errors
    /// When `max_speed` is not positive.
    pub fn set_max_speed(&mut self, max_speed: f64) -> Result<()> {
        match &mut self.compliance {
            Compliance::Impedance(m) => m.set_max_speed(max_speed),
            Compliance::Rigid(f) => f.set_max_speed(max_speed),
            Compliance::Variable(v) => v.set_max_speed(max_speed),
        }
    }

    /// Moves the frame the target is given in: from the next period on, the compliance
    /// shapes the target within the frame and adds the frame's displacement, velocity and
    /// acceleration (a target on a moving object; see [`crate::motion`]).
    ///
    /// # Errors
    /// When `motion` is not finite; the old motion is kept.
    pub fn set_target_motion(&mut self, motion: &CartesianReference<D>) -> Result<()> {
        match &mut self.compliance {
            Compliance::Impedance(m) => m.set_motion(motion),
            Compliance::Rigid(f) => f.set_motion(motion),
            Compliance::Variable(v) => v.set_motion(motion),
        }
    }

    /// A new estimate of the target frame's motion, `delta` from the last at this instant:
    /// the command stays continuous (see [`ReferenceFilter::shift_frame`]).
    ///
    /// # Errors
    /// When `delta` is not finite.
    pub fn shift_target_frame(&mut self, delta: &CartesianReference<D>) -> Result<()> {
        match &mut self.compliance {
            Compliance::Impedance(m) => m.shift_frame(delta),
            Compliance::Rigid(f) => f.shift_frame(delta),
            Compliance::Variable(v) => v.shift_frame(delta),
        }
    }

    /// Hands the rest of the approach to the compliance: with the impedance, the smoothed
    /// target jumps to the target and the command stays continuous
    /// ([`PliabilityModel::jump_reference`]); the other compliances are unchanged (without the
    /// impedance the jump would be a step of the command itself).
    pub fn jump_reference(&mut self) {
        if let Compliance::Impedance(m) = &mut self.compliance {
            m.jump_reference(&self.target);
        }
    }

    /// The target in the fixed frame: [`CartesianController::target`] plus the frame's
    /// displacement last set.
    pub fn moving_target(&self) -> SVector<f64, D> {
        self.target + self.reference().motion().x
    }

    /// The inner loop that turns `X_c` into the command.
    pub fn inner_loop(&self) -> &InnerLoop<N, D> {
        &self.inner
    }

    /// The robot model the controller was built with.
    pub fn robot(&self) -> &R {
        &self.robot
    }

    /// The current target `X_e`.
    pub fn target(&self) -> &SVector<f64, D> {
        &self.target
    }

    /// Sets a new target `X_e` (it is smoothed before use).
    ///
    /// # Errors
    /// When `target` is not finite; the old target is kept.
    pub fn set_target(&mut self, target: SVector<f64, D>) -> Result<()> {
        msp_types::error::check_all_finite("controller.target", target.iter())?;
        self.target = target;
        Ok(())
    }

    /// Sets the desired force vector.
    ///
    /// # Errors
    /// When `f_desired` is not finite.
    pub fn set_desired_force(&mut self, f_desired: SVector<f64, D>) -> Result<()> {
        msp_types::error::check_all_finite("controller.f_desired", f_desired.iter())?;
        self.f_desired = f_desired;
        Ok(())
    }

    /// Restarts the compliance shaping at rest at `x0` (e.g. the measured end position).
    pub fn reset(&mut self, x0: SVector<f64, D>) {
        match &mut self.compliance {
            Compliance::Impedance(m) => m.reset(x0),
            Compliance::Rigid(f) => f.reset(x0),
            Compliance::Variable(v) => v.reset(x0),
        }
        self.command = CartesianReference::at_rest(x0);
    }

    /// The latest command `X_c` with its derivatives.
    pub fn command(&self) -> &CartesianReference<D> {
        &self.command
    }

    /// The smoothed target `X_e` with its derivatives, as the compliance last used it.
    pub fn smoothed_target(&self) -> &CartesianReference<D> {
        match &self.compliance {
            Compliance::Impedance(m) => m.target(),
            Compliance::Rigid(f) => f.state(),
            Compliance::Variable(v) => v.target(),
        }
    }

    /// The latest sliding variables (sliding-mode inner loop only).
    pub fn sliding_state(&self) -> Option<&SlidingState<D>> {
        self.sliding.as_ref()
    }

    /// The target the compliance steers to this period: the target itself, or, during a
    /// guarded approach in free space while the command is not yet lined up with it
    /// (laterally farther than `align_tolerance_m`), the target held back so the command
    /// stays before the mouth's guard depth (the command leads the smoothed target by the lead the
    /// compliance has built up, `F_d / K_d` in free space with the impedance).
    fn aligned_target(&self) -> SVector<f64, D> {
        let mut target = self.target;
        if let Some(a) = &self.approach
            && !a.engaged()
            && self.lateral_offset() > a.config().align_tolerance_m
        {
            let lead = (self.command.x[0] - self.smoothed_target().x[0]).max(0.0);
            target[0] = target[0].min(a.mouth_guard_depth_m() - lead);
        }
        target
    }

    /// The command's distance from the target's line (the axes other than the insertion
    /// axis 0), m.
    fn lateral_offset(&self) -> f64 {
        (1..D)
            .map(|i| (self.command.x[i] - self.target[i]).powi(2))
            .sum::<f64>()
            .sqrt()
    }

    /// One control period: shape `X_c`, then command the robot.
    ///
    /// # Errors
    /// A non-finite reading, or a singular Jacobian.
    pub fn compute(&mut self, frame: &SensorFrame<N, D>) -> Result<Command<N, D>> {
        frame.validate()?;
        // The approach reads the command's depth: the tool tracks `X_c`, which in free space
        // leads the smoothed target by `F_d / K_d` (the pliability model pushes for its force).
        let depth = self.command.x[0];
        let lateral = self.lateral_offset();
        if let Some(speed) = self
            .approach
            .as_mut()
            .map(|a| a.speed(depth, frame.f_e.norm(), lateral))
            && speed != self.reference().max_speed()
        {
            self.set_max_speed(speed)?;
        }
        let target = self.aligned_target();
        self.command = match &mut self.compliance {
            Compliance::Impedance(m) => *m.step(&target, &frame.f_e, &self.f_desired)?,
            Compliance::Rigid(f) => *f.step(&target),
            Compliance::Variable(v) => *v.step(&target, &frame.f_e, &self.f_desired)?,
        };
        match &self.inner {
            InnerLoop::SlidingMode(sm) => {
                let (tau, state) = sm.torque(&self.robot, frame, &self.command)?;
                // A diverged law must stop here with an error, not reach the robot.
                msp_types::error::check_all_finite("controller.torque", tau.iter())?;
                self.sliding = Some(state);
                Ok(Command::Torque(tau))
            }
            InnerLoop::PositionServo => {
                msp_types::error::check_all_finite("controller.command", self.command.x.iter())?;
                Ok(Command::Position(self.command.x))
            }
        }
    }
}

impl<R: Robot<N, D>, const N: usize, const D: usize> Controller<N, D>
    for CartesianController<R, N, D>
{
    type Error = ControlError;

    fn step(&mut self, frame: &SensorFrame<N, D>) -> Result<Command<N, D>> {
        self.compute(frame)
    }

    /// The period the compliance models were discretised with.
    fn period_s(&self) -> f64 {
        self.reference().dt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pliability::ImpedanceParams;
    use nalgebra::Vector2;

    use crate::test_stage::Stage;

    #[test]
    fn position_servo_sends_the_compliant_command() {
        let model =
            PliabilityModel::new(ImpedanceParams::simulation(), 40.0, 1e-3, Vector2::zeros())
                .unwrap();
        let mut c = CartesianController::new(
            Stage,
            Compliance::Impedance(model),
            InnerLoop::PositionServo,
            Vector2::zeros(),
            Vector2::new(-7.5, 0.0),
        )
        .unwrap();
        let frame = SensorFrame::zeroed(0.0);
        let mut last = Vector2::zeros();
        for _ in 0..3000 {
            if let Command::Position(x) = c.step(&frame).unwrap() {
                last = x;
            }
        }
        assert!((last[0] - 7.5 / 1500.0).abs() < 1e-9);
        c.set_target(Vector2::new(0.01, 0.0)).unwrap();
        assert!(c.set_target(Vector2::new(f64::NAN, 0.0)).is_err());
        assert_eq!(c.target(), &Vector2::new(0.01, 0.0));
    }

    #[test]
    fn rigid_compliance_ignores_the_force() {
        let f = ReferenceFilter::new(40.0, 1e-3, Vector2::zeros()).unwrap();
        let mut c = CartesianController::new(
            Stage,
            Compliance::Rigid(f),
            InnerLoop::PositionServo,
            Vector2::new(0.002, 0.0),
            Vector2::new(-7.5, 0.0),
        )
        .unwrap();
        let mut frame = SensorFrame::zeroed(0.0);
        frame.f_e = Vector2::new(-20.0, 3.0);
        for _ in 0..3000 {
            c.step(&frame).unwrap();
        }
        assert!((c.command().x - Vector2::new(0.002, 0.0)).norm() < 1e-9);
        frame.qd[1] = f64::INFINITY;
        assert!(c.step(&frame).is_err());
    }

    #[test]
    fn a_guarded_approach_lines_up_with_the_target_before_the_mouth() {
        use crate::approach::{ApproachConfig, GuardedApproach};
        // From (0, 15 mm) to a target 120 mm deep on the axis; the mouth's guard at 40 mm,
        // the guard on the axis at 110 mm. The impedance's command leads its reference by
        // F_d / K_d, so the hold must account for the lead too.
        let model = PliabilityModel::new(
            ImpedanceParams::experiment(),
            40.0,
            1e-3,
            Vector2::new(0.0, 0.015),
        )
        .unwrap();
        let mut approach = GuardedApproach::new(ApproachConfig::default(), 0.11).unwrap();
        approach.set_mouth_guard_depth(0.04);
        let mut c = CartesianController::new(
            Stage,
            Compliance::Impedance(model),
            InnerLoop::PositionServo,
            Vector2::new(0.12, 0.0),
            Vector2::new(-6.5, 0.0),
        )
        .unwrap()
        .with_approach(approach);
        let frame = SensorFrame::zeroed(0.0);
        let (mut deepest_unaligned, mut aligned_at) = (0.0_f64, None);
        for n in 0..6000 {
            c.compute(&frame).unwrap();
            let x = c.command().x;
            if x[1].abs() > 5e-4 {
                deepest_unaligned = deepest_unaligned.max(x[0]);
            } else if aligned_at.is_none() {
                aligned_at = Some(n);
            }
        }
        assert!(aligned_at.is_some(), "it lines up");
        assert!(
            deepest_unaligned <= 0.04 + 1e-3,
            "off the axis it stays before the mouth's guard: {deepest_unaligned}"
        );
        // Then it goes in: past the mouth, towards the target.
        assert!(c.command().x[0] > 0.1, "{}", c.command().x[0]);
    }
}
