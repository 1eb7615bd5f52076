//! The robot model, split in two so that a controller can be handed the kinematics and its own
//! nominal inertia without ever reaching the plant's true dynamics.

use nalgebra::{SMatrix, SVector};

/// Kinematics of the tool end: `N` joints, task dimension `D` (the planar arm is `N = 4`,
/// `D = 2`; the UR3 `N = 6` with a 6-D pose).
///
/// The end is the tip of the operating tool (the robot and tool as a whole, section 4.1).
///
/// A spatial robot (`D = 6`) reports its end pose as `[p; phi]`, the position and the rotation
/// vector, and its geometric Jacobian (linear rows, then angular rows): the angular rows map
/// `q'` to the angular velocity, which is `phi'` only at `phi = 0`, so there
/// [`Robot::end_velocity`] is the twist `[p'; w]` and "`dX_end / dq`" holds for the linear
/// rows.
pub trait Robot<const N: usize, const D: usize> {
    /// Forward kinematics `X_end(q)`.
    fn end_position(&self, q: &SVector<f64, N>) -> SVector<f64, D>;

    /// The Jacobian `J(q) = dX_end / dq` (`D x N`).
    fn jacobian(&self, q: &SVector<f64, N>) -> SMatrix<f64, D, N>;

    /// Its time derivative `J-dot(q, q-dot)`.
    fn jacobian_dot(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SMatrix<f64, D, N>;

    /// The model's joint-space inertia at `q`, when this kinematic model carries one (a
    /// robot description with link masses): a controller's nominal inertia, which may differ
    /// from the plant's true `M(q)`. `None` (the default): kinematics only.
    fn model_inertia(&self, _q: &SVector<f64, N>) -> Option<SMatrix<f64, N, N>> {
        None
    }

    /// End velocity `X-dot_end = J q-dot`.
    fn end_velocity(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SVector<f64, D> {
        self.jacobian(q) * qd
    }
}

/// Rigid-body dynamics of (57) under the brief's force sign:
/// `M(q) q'' + C(q, q') q' + G(q) + D(q, q') = tau + J^T F_e`.
///
/// Only plants implement this; controllers use a nominal inertia such as `M-bar` of (69).
pub trait Dynamics<const N: usize> {
    /// The symmetric positive definite inertia matrix `M(q)`.
    fn mass_matrix(&self, q: &SVector<f64, N>) -> SMatrix<f64, N, N>;

    /// The Coriolis and centrifugal matrix `C(q, q')`, chosen so that `M-dot - 2C` is
    /// skew-symmetric.
    fn coriolis_matrix(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SMatrix<f64, N, N>;

    /// The gravity torques `G(q)`.
    fn gravity(&self, q: &SVector<f64, N>) -> SVector<f64, N>;

    /// The joint friction torques `D(q, q')` (opposing the motion).
    fn friction(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SVector<f64, N>;

    /// The Coriolis and centrifugal torques `C(q, q') q'`.
    fn coriolis_torque(&self, q: &SVector<f64, N>, qd: &SVector<f64, N>) -> SVector<f64, N> {
        self.coriolis_matrix(q, qd) * qd
    }

    /// Inverse dynamics without contact: `M q'' + C q' + G + D`.
    fn inverse_dynamics(
        &self,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
        qdd: &SVector<f64, N>,
    ) -> SVector<f64, N> {
        self.mass_matrix(q) * qdd
            + self.coriolis_torque(q, qd)
            + self.gravity(q)
            + self.friction(q, qd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    /// A point mass on a prismatic 2-D stage: the simplest robot with both traits.
    struct Stage {
        mass: f64,
        damping: f64,
    }

    impl Robot<2, 2> for Stage {
        fn end_position(&self, q: &Vector2<f64>) -> Vector2<f64> {
            *q
        }
        fn jacobian(&self, _q: &Vector2<f64>) -> Matrix2<f64> {
            Matrix2::identity()
        }
        fn jacobian_dot(&self, _q: &Vector2<f64>, _qd: &Vector2<f64>) -> Matrix2<f64> {
            Matrix2::zeros()
        }
    }

    impl Dynamics<2> for Stage {
        fn mass_matrix(&self, _q: &Vector2<f64>) -> Matrix2<f64> {
            Matrix2::identity() * self.mass
        }
        fn coriolis_matrix(&self, _q: &Vector2<f64>, _qd: &Vector2<f64>) -> Matrix2<f64> {
            Matrix2::zeros()
        }
        fn gravity(&self, _q: &Vector2<f64>) -> Vector2<f64> {
            Vector2::new(0.0, 9.81 * self.mass)
        }
        fn friction(&self, _q: &Vector2<f64>, qd: &Vector2<f64>) -> Vector2<f64> {
            qd * self.damping
        }
    }

    #[test]
    fn provided_methods_compose_the_required_ones() {
        let s = Stage {
            mass: 2.0,
            damping: 0.5,
        };
        let q = Vector2::new(0.1, 0.2);
        let qd = Vector2::new(1.0, -1.0);
        assert_eq!(s.end_velocity(&q, &qd), qd);
        assert_eq!(s.coriolis_torque(&q, &qd), Vector2::zeros());
        let tau = s.inverse_dynamics(&q, &qd, &Vector2::new(1.0, 0.0));
        assert!((tau - Vector2::new(2.0 + 0.5, 2.0 * 9.81 - 0.5)).norm() < 1e-12);
    }
}
