//! The sliding-mode inner loop of (63)-(66), used in simulation to make the arm follow the
//! command `X_c` of the pliability model despite the unknown dynamics.
//!
//! With `e = X_c - X_end` (63), `S = e' + lambda e` (64) and `X_r'' = X_c'' + lambda e'` (65),
//! the torque is (66) read with the brief's force sign and with the `J-dot q-dot` term that (58)
//! calls for:
//!
//! ```text
//! tau = M-bar [ J^+ (X_r'' + A S + K sat(S / phi) - J-dot q-dot)
//!              + (I - J^+ J) (-k_n q-dot - k_p (q - q_rest)) ]  -  J^T F_e
//! ```
//!
//! `M-bar` is the constant of (69) ([`NominalInertia::Constant`]) or the robot model's own
//! `M(q)` at each step ([`NominalInertia::Model`], the practice for a torque-controlled arm).
//! `J^+ = J^T (J J^T + rho^2 I)^-1` is the (damped) pseudo-inverse; `rho = 0` gives the paper's
//! `J^T (J J^T)^-1`. `sat` is the boundary layer of width `phi` that replaces `sign(S)` against
//! chattering. The null-space term keeps the redundant arm (4 joints, 2-D task) from drifting
//! into singularities, which (66) alone does not. `-J^T F_e` cancels the contact load that
//! enters the plant as `+J^T F_e`; the printed `+J^T F_e` would double it.

use nalgebra::{SMatrix, SVector};
use serde::{Deserialize, Serialize};

use msp_types::{Robot, SensorFrame};

use crate::error::{ControlError, Result, check_config};
use crate::pliability::CartesianReference;

/// What the controller does with the measured contact force in (66).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ContactCompensation {
    /// `-J^T F_e`: cancels the contact load (the brief's reading; the default).
    Cancel,
    /// `+J^T F_e` as printed in (66): doubles the load under the force convention used here.
    AsPrinted,
    /// No contact term.
    Off,
}

/// Gains of (64)-(68) and the additions that make (66) usable on a redundant arm.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, remote = "Self")]
pub struct SlidingModeGains<const D: usize> {
    /// `lambda` of (64), 1/s (the paper: 50000 on each axis, (67)).
    pub lambda: SVector<f64, D>,
    /// `A` of (66), 1/s (the paper: 20, (67)).
    pub a: SVector<f64, D>,
    /// `K-hat` of (66), m/s^2 (the paper: 7000, (68)).
    pub k_hat: f64,
    /// Boundary-layer width `phi` replacing `sign(S)` by `sat(S / phi)`, m/s.
    pub boundary_layer: f64,
    /// Null-space joint damping `k_n`, 1/s.
    pub null_space_damping: f64,
    /// Null-space posture stiffness `k_p` towards `q_rest`, 1/s^2.
    pub posture_stiffness: f64,
    /// Damping `rho` of the pseudo-inverse, m (0 gives the plain `J^T (J J^T)^-1`).
    pub pinv_damping: f64,
    /// The contact term of (66).
    pub contact: ContactCompensation,
}

msp_types::validated_serde!(SlidingModeGains<const D: usize>);

impl<const D: usize> SlidingModeGains<D> {
    /// The paper's gains (67)-(68): `lambda = 50000`, `A = 20`, `K-hat = 7000`, with a
    /// boundary layer `phi = K-hat / lambda = 0.14` m/s (inside it the switching term is the
    /// linear gain `K-hat / phi = lambda`, so the loop's fastest rate is about `2 lambda` and a
    /// plant step well below `1 / (2 lambda)` resolves it), null-space damping 20 1/s, posture
    /// stiffness 25 1/s^2, and `rho = 1e-3` m.
    pub fn paper() -> Self {
        Self {
            lambda: SVector::repeat(50_000.0),
            a: SVector::repeat(20.0),
            k_hat: 7000.0,
            boundary_layer: 7000.0 / 50_000.0,
            null_space_damping: 20.0,
            posture_stiffness: 25.0,
            pinv_damping: 1e-3,
            contact: ContactCompensation::Cancel,
        }
    }

    /// The same gains with `lambda` replaced and the boundary layer rescaled to
    /// `phi = K-hat / lambda` (scaled settings for coarser plant steps).
    pub fn with_lambda(mut self, lambda: f64) -> Self {
        self.lambda = SVector::repeat(lambda);
        self.boundary_layer = self.k_hat / lambda;
        self
    }

    /// Checks every gain is finite and positive (`rho`, `k_p` may be 0).
    ///
    /// # Errors
    /// [`ControlError::Config`] naming the gain.
    pub fn validate(&self) -> Result<()> {
        for i in 0..D {
            check_config(&format!("sliding.lambda[{i}]"), self.lambda[i], 0.0, true)?;
            check_config(&format!("sliding.a[{i}]"), self.a[i], 0.0, false)?;
        }
        check_config("sliding.k_hat", self.k_hat, 0.0, false)?;
        check_config("sliding.boundary_layer", self.boundary_layer, 0.0, true)?;
        check_config(
            "sliding.null_space_damping",
            self.null_space_damping,
            0.0,
            false,
        )?;
        check_config(
            "sliding.posture_stiffness",
            self.posture_stiffness,
            0.0,
            false,
        )?;
        check_config("sliding.pinv_damping", self.pinv_damping, 0.0, false)?;
        Ok(())
    }
}

/// The nominal inertia `M-bar` of (69) for the paper's 4-DOF arm,
/// `diag(0.005, 0.0015, 0.0015, 0.01)` kg m^2 (the controller's model; it never sees the
/// plant's `M(q)`).
pub fn m_bar_69() -> nalgebra::Matrix4<f64> {
    nalgebra::Matrix4::from_diagonal(&nalgebra::Vector4::new(0.005, 0.0015, 0.0015, 0.01))
}

/// The sliding variables of one step, for traces and tests.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SlidingState<const D: usize> {
    /// Tracking error `e = X_c - X_end` (63), m.
    pub e: SVector<f64, D>,
    /// Sliding variable `S` (64), m/s.
    pub s: SVector<f64, D>,
}

/// Where the nominal inertia `M-bar` of (66) comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NominalInertia {
    /// A constant matrix, as (69) prints it: `M-bar = diag(0.005, 0.0015, 0.0015, 0.01)`.
    Constant,
    /// The robot model's own `M(q)` at each step ([`msp_types::Robot::model_inertia`]: a
    /// description with link masses, which may differ from the plant's), the constant where
    /// the model has none. The usual practice for a torque-controlled arm: the loop's gain
    /// `J M^-1 M-bar J^+` stays near the identity at every posture, where a constant one
    /// leaves it anywhere from 0.7 to 11 over the insertion postures of the planar arm (and
    /// the null space's near 200), beyond what `lambda T = 0.1` tolerates.
    Model,
}

/// The sliding-mode controller of (63)-(66) with its nominal inertia `M-bar` (69).
#[derive(Debug, Clone, PartialEq)]
pub struct SlidingMode<const N: usize, const D: usize> {
    gains: SlidingModeGains<D>,
    m_bar: SMatrix<f64, N, N>,
    q_rest: SVector<f64, N>,
    inertia: NominalInertia,
}

impl<const N: usize, const D: usize> SlidingMode<N, D> {
    /// A controller with `gains`, nominal inertia `m_bar` (symmetric positive definite) and
    /// null-space rest posture `q_rest`.
    ///
    /// # Errors
    /// When a gain is out of range, or `m_bar` is not finite and positive definite.
    pub fn new(
        gains: SlidingModeGains<D>,
        m_bar: SMatrix<f64, N, N>,
        q_rest: SVector<f64, N>,
    ) -> Result<Self> {
        gains.validate()?;
        msp_types::error::check_all_finite("sliding.m_bar", m_bar.iter())?;
        msp_types::error::check_all_finite("sliding.q_rest", q_rest.iter())?;
        if m_bar != m_bar.transpose() || m_bar.cholesky().is_none() {
            return Err(ControlError::Types(msp_types::Error::NotPositiveDefinite {
                field: "sliding.m_bar".into(),
                reason: "M-bar must be symmetric positive definite",
            }));
        }
        Ok(Self {
            gains,
            m_bar,
            q_rest,
            inertia: NominalInertia::Constant,
        })
    }

    /// The same controller taking `M-bar` from `inertia` ([`NominalInertia::Model`]: the
    /// robot model's `M(q)`, `m_bar` where it has none).
    #[must_use]
    pub fn with_inertia(mut self, inertia: NominalInertia) -> Self {
        self.inertia = inertia;
        self
    }

    /// Where `M-bar` comes from.
    pub fn inertia(&self) -> NominalInertia {
        self.inertia
    }

    /// The gains.
    pub fn gains(&self) -> &SlidingModeGains<D> {
        &self.gains
    }

    /// The torque of (66) for the reference `command` (`X_c` and its derivatives from the
    /// pliability model), given the robot's kinematics and the latest frame.
    ///
    /// # Errors
    /// [`ControlError::Types`] for a non-finite reading, [`ControlError::Singular`] when
    /// `J J^T + rho^2 I` cannot be inverted.
    pub fn torque<R: Robot<N, D>>(
        &self,
        robot: &R,
        frame: &SensorFrame<N, D>,
        command: &CartesianReference<D>,
    ) -> Result<(SVector<f64, N>, SlidingState<D>)> {
        frame.validate()?;
        let g = &self.gains;
        let (q, qd) = (&frame.q, &frame.qd);
        let j = robot.jacobian(q);
        let j_dot = robot.jacobian_dot(q, qd);
        let jjt = j * j.transpose()
            + SMatrix::<f64, D, D>::identity() * (g.pinv_damping * g.pinv_damping);
        let inv = jjt.try_inverse().ok_or_else(|| ControlError::Singular {
            q: q.iter().copied().collect(),
        })?;
        let j_pinv = j.transpose() * inv;

        let e = command.x - frame.x_end;
        let e_dot = command.xd - frame.xd_end;
        let s = e_dot + g.lambda.component_mul(&e);
        let xr_dd = command.xdd + g.lambda.component_mul(&e_dot);
        let switching = s.map(|si| (si / g.boundary_layer).clamp(-1.0, 1.0)) * g.k_hat;
        let task_acc = xr_dd + g.a.component_mul(&s) + switching - j_dot * qd;

        let null = SMatrix::<f64, N, N>::identity() - j_pinv * j;
        let posture = -qd * g.null_space_damping - (q - self.q_rest) * g.posture_stiffness;
        let qdd = j_pinv * task_acc + null * posture;

        let contact = match g.contact {
            ContactCompensation::Cancel => -(j.transpose() * frame.f_e),
            ContactCompensation::AsPrinted => j.transpose() * frame.f_e,
            ContactCompensation::Off => SVector::zeros(),
        };
        let m_bar = match self.inertia {
            NominalInertia::Constant => self.m_bar,
            NominalInertia::Model => robot.model_inertia(q).unwrap_or(self.m_bar),
        };
        Ok((m_bar * qdd + contact, SlidingState { e, s }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// A Cartesian stage: X_end = q, J = I.
    use crate::test_stage::Stage;

    fn frame(q: Vector2<f64>, qd: Vector2<f64>, f_e: Vector2<f64>) -> SensorFrame<2, 2> {
        let mut f = SensorFrame::zeroed(0.0);
        f.q = q;
        f.qd = qd;
        f.x_end = q;
        f.xd_end = qd;
        f.f_e = f_e;
        f
    }

    fn gains() -> SlidingModeGains<2> {
        SlidingModeGains {
            pinv_damping: 0.0,
            boundary_layer: 0.05,
            ..SlidingModeGains::paper().with_lambda(200.0)
        }
    }

    /// The stage with a model inertia that grows with `q[0]`.
    struct HeavyStage;

    impl Robot<2, 2> for HeavyStage {
        fn end_position(&self, q: &Vector2<f64>) -> Vector2<f64> {
            Stage.end_position(q)
        }
        fn jacobian(&self, q: &Vector2<f64>) -> Matrix2<f64> {
            Stage.jacobian(q)
        }
        fn jacobian_dot(&self, q: &Vector2<f64>, qd: &Vector2<f64>) -> Matrix2<f64> {
            Stage.jacobian_dot(q, qd)
        }
        fn model_inertia(&self, q: &Vector2<f64>) -> Option<Matrix2<f64>> {
            Some(Matrix2::from_diagonal(&Vector2::new(1.0 + q[0], 4.0)))
        }
    }

    #[test]
    fn the_model_inertia_replaces_the_constant_where_the_robot_has_one() {
        let m_bar = Matrix2::from_diagonal(&Vector2::new(2.0, 3.0));
        let constant = SlidingMode::new(gains(), m_bar, Vector2::zeros()).unwrap();
        let model = constant.clone().with_inertia(NominalInertia::Model);
        assert_eq!(model.inertia(), NominalInertia::Model);
        let cmd = CartesianReference {
            x: Vector2::new(0.5 + 1e-4, 0.0),
            xd: Vector2::zeros(),
            xdd: Vector2::new(0.5, 0.2),
        };
        let f = frame(Vector2::new(0.5, 0.0), Vector2::zeros(), Vector2::zeros());
        let (tc, _) = constant.torque(&HeavyStage, &f, &cmd).unwrap();
        let (tm, _) = model.torque(&HeavyStage, &f, &cmd).unwrap();
        // The same acceleration scaled by each inertia: 2 and 3 against 1.5 and 4.
        assert!((tm[0] / tc[0] - 1.5 / 2.0).abs() < 1e-12, "{tm} {tc}");
        assert!((tm[1] / tc[1] - 4.0 / 3.0).abs() < 1e-12, "{tm} {tc}");
        // A robot without a model inertia keeps the constant.
        assert_eq!(model.torque(&Stage, &f, &cmd).unwrap().0, tc);
    }

    #[test]
    fn torque_is_m_bar_times_the_reaching_law_on_a_stage() {
        let m_bar = Matrix2::from_diagonal(&Vector2::new(2.0, 3.0));
        let c = SlidingMode::new(gains(), m_bar, Vector2::zeros()).unwrap();
        let cmd = CartesianReference {
            x: Vector2::new(1e-4, 0.0),
            xd: Vector2::zeros(),
            xdd: Vector2::new(0.5, 0.0),
        };
        let (tau, st) = c
            .torque(
                &Stage,
                &frame(Vector2::zeros(), Vector2::zeros(), Vector2::zeros()),
                &cmd,
            )
            .unwrap();
        // S = lambda e = 0.02 m/s (inside the 0.05 m/s layer): K sat = 7000 * 0.4.
        assert!((st.s[0] - 0.02).abs() < 1e-15);
        let acc = 0.5 + 20.0 * 0.02 + 7000.0 * 0.4;
        assert!((tau[0] - 2.0 * acc).abs() < 1e-9, "{}", tau[0]);
        assert!(tau[1].abs() < 1e-12);
    }

    #[test]
    fn with_lambda_keeps_the_layer_gain_equal_to_lambda() {
        let g = SlidingModeGains::<2>::paper();
        assert!((g.k_hat / g.boundary_layer - 50_000.0).abs() < 1e-6);
        let g = g.with_lambda(5000.0);
        assert!((g.k_hat / g.boundary_layer - 5000.0).abs() < 1e-9);
        assert_eq!(g.lambda, SVector::<f64, 2>::repeat(5000.0));
    }

    #[test]
    fn contact_term_signs() {
        let m_bar = Matrix2::identity();
        let f_e = Vector2::new(-5.0, 1.0);
        let cmd = CartesianReference::at_rest(Vector2::zeros());
        let fr = frame(Vector2::zeros(), Vector2::zeros(), f_e);
        let mk = |contact| {
            let g = SlidingModeGains { contact, ..gains() };
            SlidingMode::new(g, m_bar, Vector2::zeros())
                .unwrap()
                .torque(&Stage, &fr, &cmd)
                .unwrap()
                .0
        };
        assert_eq!(mk(ContactCompensation::Cancel), -f_e);
        assert_eq!(mk(ContactCompensation::AsPrinted), f_e);
        assert_eq!(mk(ContactCompensation::Off), Vector2::zeros());
    }

    #[test]
    fn tracks_a_trajectory_with_a_wrong_inertia_estimate() {
        // True plant: m q'' = tau + disturbance, with m 3x the nominal and a constant
        // disturbance; the sliding mode keeps the error inside its boundary-layer bound.
        let m_true = 3.0;
        let c = SlidingMode::new(gains(), Matrix2::identity(), Vector2::zeros()).unwrap();
        let dt = 1e-5;
        let (mut q, mut qd) = (Vector2::zeros(), Vector2::zeros());
        let mut worst: f64 = 0.0;
        for n in 0..200_000 {
            let t = n as f64 * dt;
            let w = 3.0;
            let cmd = CartesianReference {
                x: Vector2::new(0.01 * (w * t).sin(), 0.005 * (1.0 - (w * t).cos())),
                xd: Vector2::new(0.01 * w * (w * t).cos(), 0.005 * w * (w * t).sin()),
                xdd: Vector2::new(-0.01 * w * w * (w * t).sin(), 0.005 * w * w * (w * t).cos()),
            };
            let (tau, st) = c
                .torque(&Stage, &frame(q, qd, Vector2::zeros()), &cmd)
                .unwrap();
            let qdd = (tau + Vector2::new(0.3, -0.2)) / m_true;
            qd += qdd * dt;
            q += qd * dt;
            if t > 0.2 {
                worst = worst.max(st.e.amax());
            }
        }
        // Inside the layer, S settles where the gains balance the residual; |e| <= phi / lambda.
        let bound = 0.05 / 200.0;
        assert!(worst < bound, "tracking error {worst} above {bound}");
    }

    #[test]
    fn rejects_bad_gains_and_inertia_and_frames() {
        let m = Matrix2::identity();
        let mut g = gains();
        g.boundary_layer = 0.0;
        assert!(SlidingMode::new(g, m, Vector2::zeros()).is_err());
        assert!(
            SlidingMode::new(gains(), Matrix2::new(1.0, 2.0, 2.0, 1.0), Vector2::zeros()).is_err()
        );
        let c = SlidingMode::new(gains(), m, Vector2::zeros()).unwrap();
        let mut fr = frame(Vector2::zeros(), Vector2::zeros(), Vector2::zeros());
        fr.f_e[0] = f64::NAN;
        let e = c
            .torque(&Stage, &fr, &CartesianReference::at_rest(Vector2::zeros()))
            .unwrap_err();
        assert!(e.to_string().contains("frame.f_e[0]"), "{e}");
    }
}
