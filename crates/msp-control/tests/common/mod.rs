//! Fixtures shared by the integration tests.

use msp_types::Robot;
use nalgebra::{Matrix2, Vector2};

/// A Cartesian stage: the end is the joint vector.
#[derive(Clone)]
pub struct Stage;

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
