//! Where the force loop of the pliability model is stable: the loop (61) closed around a
//! contact spring at the robot's period, with the measured force some whole periods late.
//!
//! One axis of (61) with `y = X_c - X_e`, discretised exactly at the period `T`, is
//! `[y, y']_{n+1} = Phi [y, y']_n + Gamma u_n`; in steady contact with a spring of stiffness
//! `k` at the target, `u_n = -k y_{n-d}`: the force read at period `n` belongs to the command
//! of `d` periods before. `d = 0` is an ideal servo and an instant sensor (the closed form of
//! [`crate::pliability::contact_loop_spectral_radius`]); each period of sensor latency adds
//! one, and so does a drive that interpolates between commands
//! ([`crate::drive::INTERPOLATION_DELAY_PERIODS`]). The loop is the `(2 + d)`-state linear map
//! `z_{n+1} = A z_n` with `z = [y, y', y_{n-1}, ..., y_{n-d}]`; it is stable exactly when the
//! spectral radius of `A` is below 1.

use nalgebra::DMatrix;

use crate::error::{ControlError, Result, check_config};
use crate::second_order::SecondOrder;

/// Longest delay [`ForceLoop`] accepts, in periods.
pub const MAX_DELAY_PERIODS: usize = 64;

/// One axis of the pliability model's force loop at a period, with its delay.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceLoop {
    system: SecondOrder,
    delay_periods: usize,
}

impl ForceLoop {
    /// The loop of the impedance `m_d`, `b_d`, `k_d` at `period_s` with the force
    /// `delay_periods` periods late.
    ///
    /// # Errors
    /// When a parameter is not finite or out of range, or the delay exceeds
    /// [`MAX_DELAY_PERIODS`].
    pub fn new(m_d: f64, b_d: f64, k_d: f64, period_s: f64, delay_periods: usize) -> Result<Self> {
        if delay_periods > MAX_DELAY_PERIODS {
            return Err(ControlError::Config {
                field: "force_loop.delay_periods".into(),
                value: delay_periods as f64,
                requirement: "must be at most MAX_DELAY_PERIODS (64)",
            });
        }
        Ok(Self {
            system: SecondOrder::new(m_d, b_d, k_d, period_s)?,
            delay_periods,
        })
    }

    /// The loop's period, s.
    pub fn period_s(&self) -> f64 {
        self.system.dt()
    }

    /// The force's delay, periods.
    pub fn delay_periods(&self) -> usize {
        self.delay_periods
    }

    /// Spectral radius of the loop closed around a spring of stiffness `k_env`, N/m.
    ///
    /// # Errors
    /// When `k_env` is negative or not finite.
    pub fn spectral_radius(&self, k_env: f64) -> Result<f64> {
        check_config("force_loop.k_env", k_env, 0.0, false)?;
        let d = self.delay_periods;
        let n = 2 + d;
        let (phi, gamma) = (self.system.phi(), self.system.gamma());
        let mut a = DMatrix::<f64>::zeros(n, n);
        a[(0, 0)] = phi[(0, 0)];
        a[(0, 1)] = phi[(0, 1)];
        a[(1, 0)] = phi[(1, 0)];
        a[(1, 1)] = phi[(1, 1)];
        // The force acts through the oldest stored position (the current one without delay).
        let oldest = if d == 0 { 0 } else { n - 1 };
        a[(0, oldest)] -= k_env * gamma[0];
        a[(1, oldest)] -= k_env * gamma[1];
        if d > 0 {
            a[(2, 0)] = 1.0;
            for i in 3..n {
                a[(i, i - 1)] = 1.0;
            }
        }
        let eig = a.complex_eigenvalues();
        Ok(eig.iter().map(|z| z.norm()).fold(0.0, f64::max))
    }

    /// Whether the loop is stable on a spring of stiffness `k_env`.
    ///
    /// # Errors
    /// As [`ForceLoop::spectral_radius`].
    pub fn is_stable(&self, k_env: f64) -> Result<bool> {
        Ok(self.spectral_radius(k_env)? < 1.0)
    }

    /// The stiffest spring the loop is stable on, N/m (bisection on a log scale to a relative
    /// 1e-6 between 1 N/m and 1e12 N/m; 1e12 when stable on all of them).
    ///
    /// # Errors
    /// [`ControlError::Config`] when the loop is unstable even on 1 N/m.
    pub fn critical_stiffness(&self) -> Result<f64> {
        let (mut lo, mut hi) = (1.0_f64, 1e12_f64);
        if !self.is_stable(lo)? {
            return Err(ControlError::Config {
                field: "force_loop".into(),
                value: lo,
                requirement: "the loop must be stable on a 1 N/m spring",
            });
        }
        if self.is_stable(hi)? {
            return Ok(hi);
        }
        while hi / lo > 1.0 + 1e-6 {
            let mid = (lo * hi).sqrt();
            if self.is_stable(mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pliability::{ImpedanceParams, contact_loop_spectral_radius};

    fn experiment(period: f64, delay: usize) -> ForceLoop {
        let p = ImpedanceParams::<1>::experiment();
        ForceLoop::new(p.m_d[0], p.b_d[0], p.k_d[0], period, delay).unwrap()
    }

    #[test]
    fn without_delay_it_agrees_with_the_closed_form() {
        for (period, k) in [(1e-3, 1e5), (2e-3, 3e4), (8e-3, 1e4), (1e-4, 1e6)] {
            let p = ImpedanceParams::<1>::experiment();
            let closed =
                contact_loop_spectral_radius(p.m_d[0], p.b_d[0], p.k_d[0], k, period).unwrap();
            let general = experiment(period, 0).spectral_radius(k).unwrap();
            assert!((closed - general).abs() < 1e-9, "{closed} vs {general}");
        }
    }

    #[test]
    fn critical_stiffness_of_the_experiment_impedance() {
        // Without delay: 2.2e5 N/m at 1 ms, 1.2e5 at 2 ms, 4.8e4 at 8 ms; each period of
        // delay lowers it (independently computed with a matrix exponential and a general
        // eigenvalue solver: 7.55e4 and 4.73e4 at 1 ms with one and two periods).
        let cases = [
            (1e-3, 0, 2.21e5),
            (2e-3, 0, 1.21e5),
            (8e-3, 0, 4.80e4),
            (1e-3, 1, 7.55e4),
            (1e-3, 2, 4.73e4),
            (2e-3, 2, 2.57e4),
            (8e-3, 2, 7.52e3),
        ];
        for (period, delay, expected) in cases {
            let k = experiment(period, delay).critical_stiffness().unwrap();
            assert!(
                (k / expected - 1.0).abs() < 0.01,
                "T {period} d {delay}: {k} vs {expected}"
            );
            let l = experiment(period, delay);
            assert!(l.is_stable(0.99 * k).unwrap() && !l.is_stable(1.01 * k).unwrap());
        }
    }

    #[test]
    fn a_simulated_delayed_loop_diverges_exactly_outside_the_region() {
        // The loop run step by step: inside the region the force converges, outside it grows.
        let run = |k: f64, delay: usize| {
            let l = experiment(1e-3, delay);
            let s = l.system;
            let (mut z, mut past) = (nalgebra::Vector2::zeros(), vec![0.0; delay + 1]);
            let mut last = 0.0;
            for _ in 0..20_000 {
                let y_old = past[0];
                // u = F_e - F_d with F_d = -6.5 N and F_e = -k y (the spring pushes back).
                z = s.step(&z, -k * y_old + 6.5);
                past.remove(0);
                past.push(z[0]);
                last = k * z[0];
            }
            last
        };
        for delay in [0, 1, 2] {
            let k = experiment(1e-3, delay).critical_stiffness().unwrap();
            let inside = run(0.8 * k, delay);
            let expected = 0.8 * k / (0.8 * k + 300.0) * 6.5;
            assert!((inside - expected).abs() < 1e-6, "d {delay}: {inside}");
            let outside = run(1.25 * k, delay);
            assert!(
                outside.is_nan() || outside.abs() >= 100.0,
                "d {delay} should diverge"
            );
        }
    }

    #[test]
    fn bad_parameters_are_refused() {
        assert!(ForceLoop::new(0.2, 101.0, 300.0, 1e-3, 65).is_err());
        assert!(ForceLoop::new(0.2, 101.0, 300.0, 0.0, 1).is_err());
        assert!(experiment(1e-3, 1).spectral_radius(-1.0).is_err());
        assert!(experiment(1e-3, 1).spectral_radius(f64::NAN).is_err());
    }
}
