//! A model of the UR controller's `servoj`, the arm's own position servo in the simulated
//! world ([`Ur3Plant`]).
//!
//! Universal Robots do not publish servoj's internals; this model is a stated assumption,
//! built from what the URScript manual says (a target every command period `t`, a
//! `lookahead_time` of 0.03-0.2 s that "smoothens the trajectory", a proportional `gain` of
//! 100-2000) and from what users measure (more lookahead: smoother and later; more gain:
//! faster and more oscillatory). Three stages:
//!
//! 1. **Sampling.** Every command period (8 ms on a CB3, 2 ms on an e-Series) the controller
//!    reads the commanded task position `X_c`, turns it into a tool pose on the plane with
//!    the held orientation, and takes the inverse-kinematics solution nearest the previous
//!    target as the joint target `q_t`, held until the next sample. A pose with no solution
//!    (out of reach, singular) keeps the previous target and is counted
//!    ([`Servoj::ik_failures`]); a real controller would stop the program.
//! 2. **Reference.** The joint reference follows the held target as a second-order filter,
//!    `q_r'' = k (q_t - q_r - T_la q_r')`, with `k` the gain (1/s^2) and `T_la` the lookahead
//!    time: natural frequency `sqrt(k)`, damping ratio `T_la sqrt(k) / 2`, and a ramp
//!    followed `T_la` late. At the defaults (`k = 300`, `T_la = 0.1 s`) that is 2.8 Hz at a
//!    damping ratio of 0.87; at `k = 2000`, `T_la = 0.03 s`, 7.1 Hz at 0.67.
//! 3. **Joint servo.** The drives track the reference stiffly: computed torque
//!    `tau = M(q) (q_r'' + K_v (q_r' - q') + K_p (q_r - q)) + C(q, q') q' + G(q)` with
//!    `K_p = w^2`, `K_v = 2 zeta w` at the joint bandwidth `w` (20 Hz, critically damped, by
//!    default). Against a contact the arm then yields with the task-space stiffness
//!    `Lambda w^2` (`Lambda` the task-space inertia), the first spring of the contact chain.
//!
//! The reference and the joint servo are integrated at the plant's step.

use msp_types::Dynamics;
use msp_types::memo::LastValue;
use nalgebra::{Matrix6, Vector2, Vector6};
use serde::{Deserialize, Serialize};

use crate::dynamics::ModelError;
use crate::kinematics::Joints;
use crate::planar::PlanarUr3;

/// The servoj model's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, remote = "Self")]
pub struct ServojConfig {
    /// The command period: how often the controller reads a new target, s.
    pub period_s: f64,
    /// servoj's `gain`, 100-2000 (the reference filter's `k`, 1/s^2).
    pub gain: f64,
    /// servoj's `lookahead_time`, 0.03-0.2 s.
    pub lookahead_s: f64,
    /// The joint position loop's bandwidth, Hz.
    pub joint_bandwidth_hz: f64,
    /// The joint position loop's damping ratio.
    pub joint_damping_ratio: f64,
}

msp_types::validated_serde!(ServojConfig);

impl ServojConfig {
    /// A CB3 controller (the paper's UR3): 125 Hz (8 ms), URScript's default gain 300 and
    /// lookahead 0.1 s.
    pub fn cb3() -> Self {
        Self {
            period_s: 0.008,
            gain: 300.0,
            lookahead_s: 0.1,
            joint_bandwidth_hz: 20.0,
            joint_damping_ratio: 1.0,
        }
    }

    /// An e-Series controller: 500 Hz (2 ms), the same defaults otherwise.
    pub fn e_series() -> Self {
        Self {
            period_s: 0.002,
            ..Self::cb3()
        }
    }

    /// The same controller with `gain` and `lookahead_s`.
    pub fn with_tuning(self, gain: f64, lookahead_s: f64) -> Self {
        Self {
            gain,
            lookahead_s,
            ..self
        }
    }

    /// Checks every field's range.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming the field: a non-positive period, bandwidth or damping
    /// ratio, a gain outside 100-2000 or a lookahead outside 0.03-0.2 s (URScript's ranges).
    pub fn validate(&self) -> Result<(), ModelError> {
        let check = |field: &str, value: f64, ok: bool, expected| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(ModelError::Invalid {
                    field: format!("servoj.{field}"),
                    value,
                    expected,
                })
            }
        };
        check("period_s", self.period_s, self.period_s > 0.0, "positive")?;
        check(
            "gain",
            self.gain,
            (100.0..=2000.0).contains(&self.gain),
            "within URScript's 100-2000",
        )?;
        check(
            "lookahead_s",
            self.lookahead_s,
            (0.03..=0.2).contains(&self.lookahead_s),
            "within URScript's 0.03-0.2 s",
        )?;
        check(
            "joint_bandwidth_hz",
            self.joint_bandwidth_hz,
            self.joint_bandwidth_hz > 0.0,
            "positive",
        )?;
        check(
            "joint_damping_ratio",
            self.joint_damping_ratio,
            self.joint_damping_ratio > 0.0,
            "positive",
        )
    }
}

/// The servoj model's state: the held target, the reference and the next sampling time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Servoj {
    config: ServojConfig,
    kp: f64,
    kv: f64,
    target: Joints,
    q_ref: Joints,
    qd_ref: Joints,
    next_sample_s: f64,
    ik_failures: u64,
    braking_rad_s2: Option<f64>,
}

impl Servoj {
    /// A servo at rest at `q0` (target and reference), its first sample at time 0.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] for an invalid config or a non-finite `q0`.
    pub fn new(config: ServojConfig, q0: &Joints) -> Result<Self, ModelError> {
        config.validate()?;
        if let Some((i, v)) = q0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(ModelError::Invalid {
                field: format!("q0[{i}]"),
                value: *v,
                expected: "finite",
            });
        }
        let w = 2.0 * core::f64::consts::PI * config.joint_bandwidth_hz;
        Ok(Self {
            config,
            kp: w * w,
            kv: 2.0 * config.joint_damping_ratio * w,
            target: *q0,
            q_ref: *q0,
            qd_ref: Joints::zeros(),
            next_sample_s: 0.0,
            ik_failures: 0,
            braking_rad_s2: None,
        })
    }

    /// The config.
    pub fn config(&self) -> &ServojConfig {
        &self.config
    }

    /// The joint target held since the last sample.
    pub fn target(&self) -> &Joints {
        &self.target
    }

    /// The joint reference the drives track.
    pub fn reference(&self) -> &Joints {
        &self.q_ref
    }

    /// The joint reference's velocity, rad/s.
    pub fn reference_velocity(&self) -> &Joints {
        &self.qd_ref
    }

    /// Stops the arm as URScript's `stopj(a)`: from now on the servo reads no command, and
    /// each joint's reference decelerates at `deceleration_rad_s2` to rest, where it holds
    /// until [`Servoj::resume`].
    ///
    /// # Errors
    /// [`ModelError::Invalid`] for a deceleration that is not finite and positive.
    pub fn stop(&mut self, deceleration_rad_s2: f64) -> Result<(), ModelError> {
        if !(deceleration_rad_s2.is_finite() && deceleration_rad_s2 > 0.0) {
            return Err(ModelError::Invalid {
                field: "stop.deceleration_rad_s2".into(),
                value: deceleration_rad_s2,
                expected: "finite and positive",
            });
        }
        self.braking_rad_s2 = Some(deceleration_rad_s2);
        Ok(())
    }

    /// Whether the servo is stopping or stopped ([`Servoj::stop`]).
    pub fn is_stopped(&self) -> bool {
        self.braking_rad_s2.is_some()
    }

    /// Reads commands again after [`Servoj::stop`], the target where the reference stands.
    pub fn resume(&mut self) {
        if self.braking_rad_s2.take().is_some() {
            self.target = self.q_ref;
        }
    }

    /// Checks that a controller of period `period_s` can command this servo: the period is
    /// a whole number of the servo's command periods (a faster or unaligned controller would
    /// have commands the servo never reads).
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming `controller.period_s`.
    pub fn check_command_period(&self, period_s: f64) -> Result<(), ModelError> {
        match msp_types::whole_periods(period_s, self.config.period_s) {
            Some(n) if n >= 1 => Ok(()),
            _ => Err(ModelError::Invalid {
                field: "controller.period_s".into(),
                value: period_s,
                expected: "a whole number of the servo's command periods (8 ms CB3, 2 ms e-Series)",
            }),
        }
    }

    /// How many samples had no inverse-kinematics solution (their target was kept).
    pub fn ik_failures(&self) -> u64 {
        self.ik_failures
    }

    /// One plant step of `dt_s` at time `t_s`: samples `x_c` if a command period has begun,
    /// advances the reference and returns the drives' torques at the state `(q, q')`.
    pub fn torque(
        &mut self,
        arm: &PlanarUr3,
        t_s: f64,
        dt_s: f64,
        q: &Joints,
        qd: &Joints,
        x_c: &Vector2<f64>,
    ) -> Vector6<f64> {
        self.torque_with(arm, arm.dynamics(), t_s, dt_s, q, qd, x_c)
    }

    /// [`Servoj::torque`] with the arm's `M`, `C` and `G` taken from `dynamics` (the same
    /// arm's, memoised by [`Ur3Plant`]).
    #[allow(clippy::too_many_arguments)]
    fn torque_with(
        &mut self,
        arm: &PlanarUr3,
        dynamics: &impl Dynamics<6>,
        t_s: f64,
        dt_s: f64,
        q: &Joints,
        qd: &Joints,
        x_c: &Vector2<f64>,
    ) -> Vector6<f64> {
        if let Some(a) = self.braking_rad_s2 {
            return self.brake(dynamics, a, dt_s, q, qd);
        }
        // A half step of slack: the sample lands on the step nearest each period boundary.
        if t_s + 0.5 * dt_s >= self.next_sample_s {
            match arm.posture(x_c, &self.target) {
                Ok(target) => self.target = target,
                Err(_) => self.ik_failures += 1,
            }
            // The next period boundary ahead (more than one when resuming after a stop).
            while self.next_sample_s <= t_s + 0.5 * dt_s {
                self.next_sample_s += self.config.period_s;
            }
        }
        let k = self.config.gain;
        let qdd_ref = (self.target - self.q_ref - self.qd_ref * self.config.lookahead_s) * k;
        self.qd_ref += qdd_ref * dt_s;
        self.q_ref += self.qd_ref * dt_s;
        self.joint_servo(dynamics, &qdd_ref, q, qd)
    }

    /// The drives' computed torque tracking the reference, with its acceleration `qdd_ref`.
    fn joint_servo(
        &self,
        d: &impl Dynamics<6>,
        qdd_ref: &Joints,
        q: &Joints,
        qd: &Joints,
    ) -> Vector6<f64> {
        let a = qdd_ref + (self.qd_ref - qd) * self.kv + (self.q_ref - q) * self.kp;
        d.mass_matrix(q) * a + d.coriolis_matrix(q, qd) * qd + d.gravity(q)
    }

    /// One step of a stop: each joint's reference speed falls by `a dt` to zero, the
    /// commands unread.
    fn brake(
        &mut self,
        dynamics: &impl Dynamics<6>,
        a: f64,
        dt_s: f64,
        q: &Joints,
        qd: &Joints,
    ) -> Vector6<f64> {
        let mut qdd_ref = Joints::zeros();
        for (acc, v) in qdd_ref.iter_mut().zip(self.qd_ref.iter()) {
            let dv = (a * dt_s).min(v.abs());
            *acc = -v.signum() * dv / dt_s;
        }
        self.qd_ref += qdd_ref * dt_s;
        self.q_ref += self.qd_ref * dt_s;
        self.target = self.q_ref;
        self.joint_servo(dynamics, &qdd_ref, q, qd)
    }
}

/// The UR3 as the simulated world's robot: the planar arm with its servoj
/// ([`msp_plant::PlantRobot`] with its own servo).
///
/// It keeps `M`, `C` and `G` at the last state each was asked about, which the servo and the
/// world's integrator share within a step (the same values bit for bit); that memo makes it
/// `Clone` and `Send` but neither `Copy` nor `Sync`.
#[derive(Debug, Clone, PartialEq)]
pub struct Ur3Plant {
    arm: PlanarUr3,
    servo: Servoj,
    memo: DynamicsMemo,
}

/// The arm's `M(q)`, `C(q, q')` and `G(q)` at the last state each was asked about. A plant
/// step asks the servo's computed torque and the world's integrator for them at the same
/// states (`M` at the state the last step ended in, `G` and `C(q, q')` at the step's start),
/// and the UR3's composite-body dynamics are most of its step's time.
#[derive(Debug, Clone, Default, PartialEq)]
struct DynamicsMemo {
    mass: LastValue<6, Matrix6<f64>>,
    coriolis: LastValue<12, Matrix6<f64>>,
    gravity: LastValue<6, Joints>,
}

/// The arm's dynamics through the plant's memo.
struct Memoised<'a> {
    arm: &'a PlanarUr3,
    memo: &'a DynamicsMemo,
}

impl Dynamics<6> for Memoised<'_> {
    fn mass_matrix(&self, q: &Joints) -> Matrix6<f64> {
        self.memo
            .mass
            .get_or(q.data.0[0], || self.arm.mass_matrix(q))
    }

    fn coriolis_matrix(&self, q: &Joints, qd: &Joints) -> Matrix6<f64> {
        let at = core::array::from_fn(|i| if i < 6 { q[i] } else { qd[i - 6] });
        self.memo
            .coriolis
            .get_or(at, || self.arm.coriolis_matrix(q, qd))
    }

    fn gravity(&self, q: &Joints) -> Joints {
        self.memo
            .gravity
            .get_or(q.data.0[0], || self.arm.gravity(q))
    }

    fn friction(&self, q: &Joints, qd: &Joints) -> Joints {
        self.arm.friction(q, qd)
    }
}

impl Ur3Plant {
    fn memoised(&self) -> Memoised<'_> {
        Memoised {
            arm: &self.arm,
            memo: &self.memo,
        }
    }

    /// The arm with a servo at rest at `q0`.
    ///
    /// # Errors
    /// As [`Servoj::new`].
    pub fn new(arm: PlanarUr3, servo: ServojConfig, q0: &Joints) -> Result<Self, ModelError> {
        Ok(Self {
            arm,
            servo: Servoj::new(servo, q0)?,
            memo: DynamicsMemo::default(),
        })
    }

    /// The arm.
    pub fn arm(&self) -> &PlanarUr3 {
        &self.arm
    }

    /// The servo's state.
    pub fn servo(&self) -> &Servoj {
        &self.servo
    }

    /// The servo, to stop and resume it ([`Servoj::stop`]).
    pub fn servo_mut(&mut self) -> &mut Servoj {
        &mut self.servo
    }
}

impl msp_types::Robot<6, 2> for Ur3Plant {
    fn end_position(&self, q: &Joints) -> Vector2<f64> {
        self.arm.end_position(q)
    }

    fn jacobian(&self, q: &Joints) -> nalgebra::Matrix2x6<f64> {
        self.arm.jacobian(q)
    }

    fn jacobian_dot(&self, q: &Joints, qd: &Joints) -> nalgebra::Matrix2x6<f64> {
        self.arm.jacobian_dot(q, qd)
    }
}

impl Dynamics<6> for Ur3Plant {
    fn mass_matrix(&self, q: &Joints) -> nalgebra::Matrix6<f64> {
        self.memoised().mass_matrix(q)
    }

    fn coriolis_matrix(&self, q: &Joints, qd: &Joints) -> nalgebra::Matrix6<f64> {
        self.memoised().coriolis_matrix(q, qd)
    }

    fn gravity(&self, q: &Joints) -> Joints {
        self.memoised().gravity(q)
    }

    fn friction(&self, q: &Joints, qd: &Joints) -> Joints {
        self.arm.friction(q, qd)
    }
}

impl msp_plant::PlantRobot<6> for Ur3Plant {
    fn potential_energy(&self, q: &Joints) -> f64 {
        self.arm.dynamics().potential_energy(q)
    }

    fn servo_torque(
        &mut self,
        t_s: f64,
        dt_s: f64,
        q: &Joints,
        qd: &Joints,
        x_c: &Vector2<f64>,
    ) -> Option<Joints> {
        let dynamics = Memoised {
            arm: &self.arm,
            memo: &self.memo,
        };
        Some(
            self.servo
                .torque_with(&self.arm, &dynamics, t_s, dt_s, q, qd, x_c),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ELBOW_UP_SEED_RAD;

    #[test]
    fn the_plants_memo_answers_for_its_own_state_only() {
        let arm = PlanarUr3::paper();
        let q0 = arm
            .posture(&Vector2::new(0.25, 0.0), &Joints::from(ELBOW_UP_SEED_RAD))
            .unwrap();
        let plant = Ur3Plant::new(arm, ServojConfig::cb3(), &q0).unwrap();
        let d = arm.dynamics();
        let q1 = q0 + Joints::repeat(1e-3);
        let v0 = Joints::new(0.5, -0.4, 0.8, 1.0, -0.6, 0.3);
        let v1 = v0 + Joints::repeat(1e-12);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        // Each state asked twice in a row, then after another one.
        for (q, v) in [(q0, v0), (q0, v0), (q0, v1), (q1, v1), (q0, v0), (q1, v0)] {
            assert_eq!(
                bits(plant.mass_matrix(&q).as_slice()),
                bits(d.mass_matrix(&q).as_slice())
            );
            assert_eq!(
                bits(plant.coriolis_matrix(&q, &v).as_slice()),
                bits(d.coriolis_matrix(&q, &v).as_slice())
            );
            assert_eq!(
                bits(plant.gravity(&q).as_slice()),
                bits(d.gravity(&q).as_slice())
            );
        }
        assert_eq!(plant, Ur3Plant::new(arm, ServojConfig::cb3(), &q0).unwrap());
    }
}
