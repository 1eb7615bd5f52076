//! The numbers behind [`Setting`]: impedance, sliding-mode gains, plant step, contact
//! stiffness, reference speed and desired force.
//!
//! The inner loop must track faster than the outer force loop moves. With the contact
//! stiffness `k` and the command tracked, the force loop of (61) is the second-order
//! `M_d y'' + B_d y' + (k + K_d) y = ...`; the sliding surface (64) closes at `lambda`.
//! - **Scaled** (the bulk of the matrix): the experiment impedance of 5.2.1 on a 1e5 N/m
//!   contact: `omega_n = sqrt((k + K_d) / M_d) = 708` rad/s, damping ratio 0.36 (an
//!   underdamped loop: a step of `F_d` overshoots by about 30 %, the 8.6 N peaks of the
//!   report), with `lambda = 2000` at 2 us plant and control steps (`lambda dt = 0.004`).
//! - **Paper** (5.1.1 as printed): `M_d = 1e-7`, `B_d = 5.05`, `K_d = 1500`, `lambda = 50000`
//!   at a 1 us step (`lambda dt = 0.05`) on the same contact. The loop is overdamped with poles
//!   at about `-(k + K_d) / B_d = -2e4` and `-B_d / M_d = -5e7` 1/s: the fast pole lies 1000x
//!   beyond `lambda`. The model passes every change of the measured force straight into the
//!   command's acceleration (`X_c'' = (F_e - F_d - B_d y' - K_d y) / M_d`), and the sliding mode
//!   feeds that acceleration forward: at 1 us the tool chatters in contact (the report's
//!   `sim-paper-values` rows: thousands of collisions, three of five runs diverge), at 0.1 us
//!   it is quiet but the stiff `K_d` holds the seat force near the preload. The report shows
//!   these rows as measured; they do not reach the paper's bounds.
//! - **PaperLambda**: the paper's `lambda = 50000` with the experiment impedance, at 1 us:
//!   the inner loop of (63)-(68) exactly as printed. 2x slower per simulated second than the
//!   scaled setting.

use nalgebra::{Matrix4, Vector4};

use msp_control::ImpedanceParams;

use crate::spec::Setting;

/// The resolved numbers of a [`Setting`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlSetting {
    /// `M_d`, `B_d`, `K_d` of (61).
    pub impedance: ImpedanceParams<2>,
    /// `lambda` of (64) on both axes, 1/s (the boundary layer is `K-hat / lambda`).
    pub lambda: f64,
    /// Plant and control step, s.
    pub dt_s: f64,
    /// Contact stiffness of the plant, N/m.
    pub contact_stiffness_n_m: f64,
    /// Natural frequency of the reference filter that smooths `X_e`, rad/s.
    pub reference_omega: f64,
    /// Desired contact force `F_d`, N (between the preload 5 N and `F_max` 10 N).
    pub f_desired_n: f64,
    /// `M-bar` of (69), kg m^2.
    pub m_bar: Matrix4<f64>,
}

impl ControlSetting {
    /// The numbers of `setting`.
    pub fn of(setting: Setting) -> Self {
        let m_bar = Matrix4::from_diagonal(&Vector4::new(0.005, 0.0015, 0.0015, 0.01));
        match setting {
            Setting::Scaled => Self {
                impedance: ImpedanceParams::experiment(),
                lambda: 2000.0,
                dt_s: 2e-6,
                contact_stiffness_n_m: 1e5,
                reference_omega: 40.0,
                f_desired_n: 6.5,
                m_bar,
            },
            Setting::Paper => Self {
                impedance: ImpedanceParams::simulation(),
                lambda: 50_000.0,
                dt_s: 1e-6,
                ..Self::of(Setting::Scaled)
            },
            Setting::PaperLambda => Self {
                lambda: 50_000.0,
                dt_s: 1e-6,
                ..Self::of(Setting::Scaled)
            },
        }
    }

    /// The magnitudes of the two poles of the force loop
    /// `M_d s^2 + B_d s + (k + K_d)` on the insertion axis, slower first, 1/s (equal for an
    /// underdamped loop: `omega_n`).
    pub fn force_loop_poles(&self) -> (f64, f64) {
        let (m, b) = (self.impedance.m_d[0], self.impedance.b_d[0]);
        let k = self.contact_stiffness_n_m + self.impedance.k_d[0];
        let disc = b * b - 4.0 * m * k;
        if disc <= 0.0 {
            let wn = (k / m).sqrt();
            (wn, wn)
        } else {
            let r = disc.sqrt();
            let slow = (b - r) / (2.0 * m);
            let fast = (b + r) / (2.0 * m);
            (slow, fast)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_setting_is_inside_the_stable_region_of_the_contact_loop() {
        // The force loop of (61) closed around the contact spring with the force one control
        // period late: its spectral radius must stay below 1 at the setting's period (close
        // to 1 is expected: the slow pole decays by exp(-dt / tau) per step), also at 4x the
        // stiffness (two walls of a wedge stiffening the seat).
        for s in [Setting::Scaled, Setting::Paper, Setting::PaperLambda] {
            let c = ControlSetting::of(s);
            for k in [c.contact_stiffness_n_m, 4.0 * c.contact_stiffness_n_m] {
                let rho = msp_control::pliability::contact_loop_spectral_radius(
                    c.impedance.m_d[0],
                    c.impedance.b_d[0],
                    c.impedance.k_d[0],
                    k,
                    c.dt_s,
                )
                .unwrap();
                assert!(rho < 1.0, "{s:?} at k = {k}: spectral radius {rho}");
            }
        }
        // And the same check fails where it should: a period past the critical 0.1 ms.
        let c = ControlSetting::of(Setting::Paper);
        let rho = msp_control::pliability::contact_loop_spectral_radius(
            c.impedance.m_d[0],
            c.impedance.b_d[0],
            c.impedance.k_d[0],
            c.contact_stiffness_n_m,
            300.0 * c.dt_s,
        )
        .unwrap();
        assert!(rho > 1.0, "unstable at 0.3 ms on 1e5 N/m: {rho}");
    }

    #[test]
    fn the_inner_loop_is_faster_than_the_force_loop_and_resolved_by_the_step() {
        for s in [Setting::Scaled, Setting::Paper, Setting::PaperLambda] {
            let c = ControlSetting::of(s);
            let (slow, fast) = c.force_loop_poles();
            assert!(slow <= fast);
            assert!(
                c.lambda >= 2.0 * slow,
                "{s:?}: lambda {} against the force loop's {slow} 1/s",
                c.lambda
            );
            assert!(c.lambda * c.dt_s <= 0.05, "{s:?}: lambda dt");
            assert!(c.f_desired_n > 5.0 && c.f_desired_n < 10.0);
            // Only the printed 5.1.1 impedance puts a pole far beyond lambda: the reason its
            // rows chatter.
            assert_eq!(
                fast > 100.0 * c.lambda,
                s == Setting::Paper,
                "{s:?}: {fast}"
            );
        }
        let scaled = ControlSetting::of(Setting::Scaled).force_loop_poles();
        assert!((scaled.0 - 708.2).abs() < 1.0, "omega_n {}", scaled.0);
        let p = ControlSetting::of(Setting::Paper);
        assert_eq!(ControlSetting::of(Setting::PaperLambda).lambda, 50_000.0);
        assert_eq!(p.lambda, 50_000.0, "the paper's own lambda (67)");
        assert_eq!(p.impedance, ImpedanceParams::simulation());
    }
}
