//! Variable impedance control, the second baseline of Fig. 20 ("adjusts the impedance
//! parameters online by contact forces").
//!
//! The law is the adaptive variable impedance of Duan, Gan, Zheng et al., "Adaptive variable
//! impedance control for dynamic contact force tracking in uncertain environment" (Robotics
//! and Autonomous Systems 102, 2018): the damping is varied as
//! `B(t) = B_d + Delta-B(t)`, `Delta-B(t) = B_d Phi(t) / e'(t)`, with the adaptation
//! `Phi(t) = Phi(t - T) + sigma (F_d(t - T) - F_e(t - T)) / B_d` once per sampling period `T`.
//! The gain `sigma` belongs to its period (Duan et al. sample at about 1 ms), so it is given
//! here as the rate `sigma / T` (1/s) and applied as `rate * dt` at the control period `dt`:
//! the same law integrates at the same speed whatever the period (a per-period `sigma` of
//! 0.01 at a 2 us period integrates 500 times faster and diverges against a stiff wall).
//! Substituted into (61), the varying damping term `Delta-B e'` is exactly `B_d Phi(t)`, so the
//! law is implemented in that division-free form: the model's input becomes
//! `F_e - F_d - B_d Phi`, and in steady contact the force converges to `F_d` itself instead of
//! the `k / (k + K_d) F_d` of the fixed model. The adaptation runs only in contact
//! (`|F_e| >= contact_threshold_n`); in free space `Phi` is held, as the law is defined for
//! contact.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::error::{Result, check_config};
use crate::pliability::{CartesianReference, ImpedanceParams, PliabilityModel};

/// Parameters of the adaptation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VariableImpedanceParams {
    /// Adaptation rate `sigma / T`, 1/s (Duan et al.'s `sigma` of about 0.01 at `T = 1` ms is
    /// 10 1/s).
    pub adaptation_rate_per_s: f64,
    /// Force magnitude above which the tool counts as in contact, N.
    pub contact_threshold_n: f64,
}

impl Default for VariableImpedanceParams {
    /// `adaptation_rate_per_s = 10` (`sigma = 0.01` at 1 ms), `contact_threshold_n = 0.5`.
    fn default() -> Self {
        Self {
            adaptation_rate_per_s: 10.0,
            contact_threshold_n: 0.5,
        }
    }
}

/// The pliability model with the adaptive damping term of Duan et al. (2018).
#[derive(Debug, Clone, PartialEq)]
pub struct VariableImpedance<const D: usize> {
    model: PliabilityModel<D>,
    params: VariableImpedanceParams,
    /// The control period, s.
    dt: f64,
    /// `B_d Phi`, the adapted force offset per axis, N.
    offset: SVector<f64, D>,
}

impl<const D: usize> VariableImpedance<D> {
    /// The adaptive model around base impedance `base`, reference filter `omega_ref`, period
    /// `dt`, at rest at `x0`.
    ///
    /// # Errors
    /// When a parameter is not finite or out of range.
    pub fn new(
        base: ImpedanceParams<D>,
        params: VariableImpedanceParams,
        omega_ref: f64,
        dt: f64,
        x0: SVector<f64, D>,
    ) -> Result<Self> {
        check_config(
            "variable.adaptation_rate_per_s",
            params.adaptation_rate_per_s,
            0.0,
            false,
        )?;
        check_config(
            "variable.contact_threshold_n",
            params.contact_threshold_n,
            0.0,
            false,
        )?;
        Ok(Self {
            model: PliabilityModel::new(base, omega_ref, dt, x0)?,
            params,
            dt,
            offset: SVector::zeros(),
        })
    }

    /// The same law with the target approached at most at `max_speed`, m/s.
    ///
    /// # Errors
    /// When `max_speed` is not positive.
    pub fn with_max_speed(mut self, max_speed: f64) -> Result<Self> {
        self.model = self.model.with_max_speed(max_speed)?;
        Ok(self)
    }

    /// The pliability model inside (its reference filter, its parameters).
    pub fn model(&self) -> &PliabilityModel<D> {
        &self.model
    }

    /// A new estimate of the frame's motion (see [`PliabilityModel::shift_frame`]).
    ///
    /// # Errors
    /// When `delta` is not finite.
    pub fn shift_frame(&mut self, delta: &CartesianReference<D>) -> Result<()> {
        self.model.shift_frame(delta)
    }

    /// Moves the frame the target is given in (see [`PliabilityModel::set_motion`]).
    ///
    /// # Errors
    /// When `motion` is not finite.
    pub fn set_motion(&mut self, motion: &CartesianReference<D>) -> Result<()> {
        self.model.set_motion(motion)
    }

    /// Changes the target's speed limit (see [`crate::ReferenceFilter::set_max_speed`]).
    ///
    /// # Errors
    /// When `max_speed` is not positive.
    pub fn set_max_speed(&mut self, max_speed: f64) -> Result<()> {
        self.model.set_max_speed(max_speed)
    }

    /// Restarts at rest at `x0` with no adaptation.
    pub fn reset(&mut self, x0: SVector<f64, D>) {
        self.model.reset(x0);
        self.offset = SVector::zeros();
    }

    /// The smoothed target `X_e` with its derivatives.
    pub fn target(&self) -> &CartesianReference<D> {
        self.model.target()
    }

    /// The adapted force offset `B_d Phi`, N.
    pub fn offset(&self) -> &SVector<f64, D> {
        &self.offset
    }

    /// One control period.
    ///
    /// # Errors
    /// When an input is not finite; the state is unchanged.
    pub fn step(
        &mut self,
        x_e: &SVector<f64, D>,
        f_e: &SVector<f64, D>,
        f_d: &SVector<f64, D>,
    ) -> Result<&CartesianReference<D>> {
        let shifted = f_d + self.offset;
        self.model.step(x_e, f_e, &shifted)?;
        if f_e.norm() >= self.params.contact_threshold_n {
            // Phi(t) = Phi(t - T) + sigma (F_d - F_e) / B_d: B_d Phi grows by
            // (sigma / T) dt (F_d - F_e) per control period.
            self.offset += (f_d - f_e) * (self.params.adaptation_rate_per_s * self.dt);
        }
        Ok(self.model.command())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn tracks_the_desired_force_exactly_where_the_fixed_model_falls_short() {
        let (k, dt, surface) = (1e4, 1e-3, 0.0);
        let target = Vector2::new(surface, 0.0);
        let f_d = Vector2::new(-7.5, 0.0);
        let mut v = VariableImpedance::new(
            ImpedanceParams::experiment(),
            VariableImpedanceParams::default(),
            40.0,
            dt,
            target,
        )
        .unwrap();
        let mut f_e = Vector2::zeros();
        for _ in 0..20_000 {
            let x = v.step(&target, &f_e, &f_d).unwrap().x[0];
            f_e = Vector2::new(-k * (x - surface).max(0.0), 0.0);
        }
        assert!((-f_e[0] - 7.5).abs() < 1e-3, "force {}", -f_e[0]);
        // The fixed model would settle at k / (k + K_d) F_d = 7.28 N.
        assert!(7.5 - k / (k + 300.0) * 7.5 > 0.2);
    }

    #[test]
    fn no_adaptation_in_free_space() {
        let mut v = VariableImpedance::new(
            ImpedanceParams::<2>::simulation(),
            VariableImpedanceParams::default(),
            40.0,
            1e-3,
            Vector2::zeros(),
        )
        .unwrap();
        for _ in 0..1000 {
            v.step(
                &Vector2::zeros(),
                &Vector2::zeros(),
                &Vector2::new(-7.5, 0.0),
            )
            .unwrap();
        }
        assert_eq!(v.offset(), &Vector2::zeros());
        let bad = VariableImpedanceParams {
            adaptation_rate_per_s: -1.0,
            ..Default::default()
        };
        assert!(
            VariableImpedance::new(
                ImpedanceParams::<2>::simulation(),
                bad,
                40.0,
                1e-3,
                Vector2::zeros()
            )
            .is_err()
        );
    }
}
