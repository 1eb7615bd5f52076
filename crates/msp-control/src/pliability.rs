//! The pliability (impedance) model of (61)-(62), discretised exactly.
//!
//! With `y = X_c - X_e`, (61) reads, per axis, `M_d y'' + B_d y' + K_d y = F_e - F_d`
//! (forces are the environment's reaction on the tool; the desired force points back out of
//! the hole, `F_d = -F_d n_insert`). In free space `F_e = 0`, so the command settles
//! `F_d / K_d` *past* the target along the insertion direction; in contact the reaction pulls
//! it back: negative feedback. The initial conditions of (62), `X_c(0) = X_e(0)` and
//! `X_c'(0) = X_e'(0)`, are `y(0) = y'(0) = 0`.
//!
//! `X_e` from the perception strategy is piecewise constant (it jumps at each exploration), so
//! it first passes through a [`ReferenceFilter`] (critically damped, second order) that gives
//! the smooth `X_e`, `X_e'` and `X_e''` that (61) needs. Then `X_c = X_e + y`,
//! `X_c' = X_e' + y'`, `X_c'' = X_e'' + y''`.

use nalgebra::{SVector, Vector2};
use serde::{Deserialize, Serialize};

use crate::error::{Result, check_config};
use crate::second_order::SecondOrder;

/// Diagonal impedance parameters `M_d`, `B_d`, `K_d` of (61), one entry per task axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, remote = "Self")]
pub struct ImpedanceParams<const D: usize> {
    /// Inertia `M_d`, kg.
    pub m_d: SVector<f64, D>,
    /// Damping `B_d`, N s/m.
    pub b_d: SVector<f64, D>,
    /// Stiffness `K_d`, N/m.
    pub k_d: SVector<f64, D>,
}

msp_types::validated_serde!(ImpedanceParams<const D: usize>);

impl<const D: usize> ImpedanceParams<D> {
    /// The simulation values of 5.1.1: `M_d = 1e-7`, `B_d = 5.05`, `K_d = 1500` on every axis.
    pub fn simulation() -> Self {
        Self {
            m_d: SVector::repeat(1e-7),
            b_d: SVector::repeat(5.05),
            k_d: SVector::repeat(1500.0),
        }
    }

    /// The experiment values of 5.2.1: `M_d = 0.2`, `B_d = 101`, `K_d = 300` on every axis (the
    /// paper lists two `K_d` entries for three axes; the third is read as 300 too).
    pub fn experiment() -> Self {
        Self {
            m_d: SVector::repeat(0.2),
            b_d: SVector::repeat(101.0),
            k_d: SVector::repeat(300.0),
        }
    }

    /// Checks that every entry is finite, `M_d > 0`, `B_d >= 0`, `K_d > 0`.
    ///
    /// # Errors
    /// [`ControlError::Config`](crate::ControlError::Config) naming the entry.
    pub fn validate(&self) -> Result<()> {
        for i in 0..D {
            check_config(&format!("impedance.m_d[{i}]"), self.m_d[i], 0.0, true)?;
            check_config(&format!("impedance.b_d[{i}]"), self.b_d[i], 0.0, false)?;
            check_config(&format!("impedance.k_d[{i}]"), self.k_d[i], 0.0, true)?;
        }
        Ok(())
    }
}

/// A Cartesian reference: position, velocity and acceleration.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CartesianReference<const D: usize> {
    /// Position, m.
    pub x: SVector<f64, D>,
    /// Velocity, m/s.
    pub xd: SVector<f64, D>,
    /// Acceleration, m/s^2.
    pub xdd: SVector<f64, D>,
}

impl<const D: usize> CartesianReference<D> {
    /// At rest at `x`.
    pub fn at_rest(x: SVector<f64, D>) -> Self {
        Self {
            x,
            xd: SVector::zeros(),
            xdd: SVector::zeros(),
        }
    }

    /// Checks that position, velocity and acceleration are finite.
    ///
    /// # Errors
    /// [`ControlError::Types`](crate::ControlError::Types) naming `field` and the first entry
    /// that is not.
    pub fn check_finite(&self, field: &str) -> Result<()> {
        msp_types::error::check_all_finite(
            field,
            self.x.iter().chain(self.xd.iter()).chain(self.xdd.iter()),
        )?;
        Ok(())
    }
}

/// Smooths a piecewise-constant target into a twice-differentiable reference:
/// `x_f'' = omega^2 (x_g - x_f) - 2 omega x_f'` (critically damped, no overshoot), discretised
/// exactly. The filter's goal `x_g` moves towards the target at most at `max_speed` (a
/// "carrot"; infinite by default), so a far target is approached at a bounded speed.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceFilter<const D: usize> {
    omega: f64,
    max_speed: f64,
    dt: f64,
    system: SecondOrder,
    goal: SVector<f64, D>,
    /// The smoothed target in the moving frame.
    smooth: CartesianReference<D>,
    /// The frame's motion, added to `smooth` to give `state`.
    motion: CartesianReference<D>,
    state: CartesianReference<D>,
}

impl<const D: usize> ReferenceFilter<D> {
    /// A filter of natural frequency `omega` (rad/s) stepped every `dt` s, at rest at `x0`.
    ///
    /// # Errors
    /// When `omega` or `dt` is not finite and positive.
    pub fn new(omega: f64, dt: f64, x0: SVector<f64, D>) -> Result<Self> {
        check_config("reference.omega", omega, 0.0, true)?;
        let system = SecondOrder::new(1.0, 2.0 * omega, omega * omega, dt)?;
        Ok(Self {
            omega,
            max_speed: f64::INFINITY,
            dt,
            system,
            goal: x0,
            smooth: CartesianReference::at_rest(x0),
            motion: CartesianReference::at_rest(SVector::zeros()),
            state: CartesianReference::at_rest(x0),
        })
    }

    /// Moves the frame the target is given in, from the next step on: the filter smooths the
    /// target within the frame (its speed limit applies there), and its output is the
    /// smoothed target plus the frame's displacement, velocity and acceleration (a target
    /// on a moving object; see [`crate::motion`]). Zero by default.
    ///
    /// # Errors
    /// When `motion` is not finite; the old motion is kept.
    pub fn set_motion(&mut self, motion: &CartesianReference<D>) -> Result<()> {
        motion.check_finite("reference.motion")?;
        self.motion = *motion;
        Ok(())
    }

    /// Jumps to rest at `target` (given in the moving frame, like [`ReferenceFilter::step`]'s):
    /// the goal and the smoothed target both, the output the target plus the frame's motion.
    pub fn jump_to(&mut self, target: &SVector<f64, D>) {
        self.goal = *target;
        self.smooth = CartesianReference::at_rest(*target);
        self.state = CartesianReference {
            x: self.smooth.x + self.motion.x,
            xd: self.motion.xd,
            xdd: self.motion.xdd,
        };
    }

    /// The frame's motion last set.
    pub fn motion(&self) -> &CartesianReference<D> {
        &self.motion
    }

    /// The estimate of the frame's motion changed by `delta` at this instant (a new fit, not
    /// a motion): the output stays where it is, the smoothed target within the frame takes
    /// the opposite step and converges back to the goal at the filter's pace, so a new
    /// estimate of the object's motion never makes the reference jump.
    ///
    /// # Errors
    /// When `delta` is not finite; nothing changes.
    pub fn shift_frame(&mut self, delta: &CartesianReference<D>) -> Result<()> {
        delta.check_finite("reference.shift")?;
        self.smooth.x -= delta.x;
        self.smooth.xd -= delta.xd;
        self.motion.x += delta.x;
        self.motion.xd += delta.xd;
        self.motion.xdd += delta.xdd;
        Ok(())
    }

    /// The same filter whose goal moves towards the target at most at `max_speed`, m/s.
    ///
    /// # Errors
    /// When `max_speed` is not positive (infinity is allowed).
    pub fn with_max_speed(mut self, max_speed: f64) -> Result<Self> {
        self.set_max_speed(max_speed)?;
        Ok(self)
    }

    /// Changes the speed limit of the goal from the next step on, m/s (the guarded approach).
    ///
    /// # Errors
    /// When `max_speed` is not positive (infinity is allowed); the old limit is kept.
    pub fn set_max_speed(&mut self, max_speed: f64) -> Result<()> {
        if max_speed.is_nan() || max_speed <= 0.0 {
            return Err(crate::ControlError::Config {
                field: "reference.max_speed".into(),
                value: max_speed,
                requirement: "must be > 0 (infinity for no limit)",
            });
        }
        self.max_speed = max_speed;
        Ok(())
    }

    /// The speed limit of the goal, m/s.
    pub fn max_speed(&self) -> f64 {
        self.max_speed
    }

    /// The period the filter is stepped at, s.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Restarts at rest at `x0` (given in the fixed frame; within the moving frame it sits at
    /// `x0` less the frame's displacement).
    pub fn reset(&mut self, x0: SVector<f64, D>) {
        let inside = x0 - self.motion.x;
        self.goal = inside;
        self.smooth = CartesianReference::at_rest(inside);
        self.state = CartesianReference {
            x: x0,
            ..self.motion
        };
    }

    /// The current smoothed reference.
    pub fn state(&self) -> &CartesianReference<D> {
        &self.state
    }

    /// Advances one step towards `target` and returns the smoothed reference.
    pub fn step(&mut self, target: &SVector<f64, D>) -> &CartesianReference<D> {
        let w2 = self.omega * self.omega;
        let gap = target - self.goal;
        let reach = self.max_speed * self.dt;
        let norm = gap.norm();
        if norm > reach {
            self.goal += gap * (reach / norm);
        } else {
            self.goal = *target;
        }
        for i in 0..D {
            let s = Vector2::new(self.smooth.x[i], self.smooth.xd[i]);
            let u = w2 * self.goal[i];
            let n = self.system.step(&s, u);
            self.smooth.x[i] = n[0];
            self.smooth.xd[i] = n[1];
            self.smooth.xdd[i] = self.system.acceleration(&n, u);
        }
        self.state = CartesianReference {
            x: self.smooth.x + self.motion.x,
            xd: self.smooth.xd + self.motion.xd,
            xdd: self.smooth.xdd + self.motion.xdd,
        };
        &self.state
    }
}

/// The pliability model: target `X_e` and measured force `F_e` in, command `X_c` (with its
/// velocity and acceleration) out, once per control period.
#[derive(Debug, Clone, PartialEq)]
pub struct PliabilityModel<const D: usize> {
    params: ImpedanceParams<D>,
    axes: Vec<SecondOrder>,
    reference: ReferenceFilter<D>,
    y: SVector<f64, D>,
    yd: SVector<f64, D>,
    command: CartesianReference<D>,
}

impl<const D: usize> PliabilityModel<D> {
    /// A model with impedance `params`, reference filter frequency `omega_ref` (rad/s) and
    /// control period `dt` (s), starting at rest with `X_c = X_e = x0`.
    ///
    /// # Errors
    /// When a parameter is not finite or out of range, or `x0` is not finite.
    pub fn new(
        params: ImpedanceParams<D>,
        omega_ref: f64,
        dt: f64,
        x0: SVector<f64, D>,
    ) -> Result<Self> {
        params.validate()?;
        msp_types::error::check_all_finite("pliability.x0", x0.iter())?;
        let axes = (0..D)
            .map(|i| SecondOrder::new(params.m_d[i], params.b_d[i], params.k_d[i], dt))
            .collect::<Result<Vec<_>>>()?;
        Ok(Self {
            params,
            axes,
            reference: ReferenceFilter::new(omega_ref, dt, x0)?,
            y: SVector::zeros(),
            yd: SVector::zeros(),
            command: CartesianReference::at_rest(x0),
        })
    }

    /// The same model with the target approached at most at `max_speed`, m/s (see
    /// [`ReferenceFilter::with_max_speed`]).
    ///
    /// # Errors
    /// When `max_speed` is not positive.
    pub fn with_max_speed(mut self, max_speed: f64) -> Result<Self> {
        self.reference = self.reference.with_max_speed(max_speed)?;
        Ok(self)
    }

    /// The reference filter that smooths the target.
    pub fn reference(&self) -> &ReferenceFilter<D> {
        &self.reference
    }

    /// Hands the rest of the approach to the impedance: the smoothed target jumps to `target`
    /// and `y` takes the opposite step, so the command `X_c` and its velocity stay where they
    /// are and (61) closes on the contact force from there. Used once the tool is seated: the
    /// speed-limited reference would otherwise raise the seat force at only `K_d` times its
    /// speed (6 N/s at 20 mm/s), while (61) takes it to `F_d` in tens of milliseconds.
    pub fn jump_reference(&mut self, target: &SVector<f64, D>) {
        self.reference.jump_to(target);
        let r = *self.reference.state();
        self.y = self.command.x - r.x;
        self.yd = self.command.xd - r.xd;
    }

    /// A new estimate of the frame's motion (see [`ReferenceFilter::shift_frame`]).
    ///
    /// # Errors
    /// When `delta` is not finite.
    pub fn shift_frame(&mut self, delta: &CartesianReference<D>) -> Result<()> {
        self.reference.shift_frame(delta)
    }

    /// Moves the frame the target is given in (see [`ReferenceFilter::set_motion`]): the
    /// target's velocity and acceleration in (61) include the frame's.
    ///
    /// # Errors
    /// When `motion` is not finite.
    pub fn set_motion(&mut self, motion: &CartesianReference<D>) -> Result<()> {
        self.reference.set_motion(motion)
    }

    /// Changes the target's speed limit (see [`ReferenceFilter::set_max_speed`]).
    ///
    /// # Errors
    /// When `max_speed` is not positive.
    pub fn set_max_speed(&mut self, max_speed: f64) -> Result<()> {
        self.reference.set_max_speed(max_speed)
    }

    /// The impedance parameters.
    pub fn params(&self) -> &ImpedanceParams<D> {
        &self.params
    }

    /// Restarts at rest with `X_c = X_e = x0`.
    pub fn reset(&mut self, x0: SVector<f64, D>) {
        self.reference.reset(x0);
        self.y = SVector::zeros();
        self.yd = SVector::zeros();
        self.command = CartesianReference::at_rest(x0);
    }

    /// The smoothed target `X_e` with its derivatives.
    pub fn target(&self) -> &CartesianReference<D> {
        self.reference.state()
    }

    /// The latest command `X_c` with its derivatives.
    pub fn command(&self) -> &CartesianReference<D> {
        &self.command
    }

    /// One control period of (61): `x_e` is the (piecewise-constant) target from the perception
    /// strategy, `f_e` the measured contact force, `f_d` the desired force vector.
    ///
    /// # Errors
    /// [`ControlError::Types`](crate::ControlError::Types) naming the input that is not finite; the state is unchanged.
    pub fn step(
        &mut self,
        x_e: &SVector<f64, D>,
        f_e: &SVector<f64, D>,
        f_d: &SVector<f64, D>,
    ) -> Result<&CartesianReference<D>> {
        msp_types::error::check_all_finite("pliability.x_e", x_e.iter())?;
        msp_types::error::check_all_finite("pliability.f_e", f_e.iter())?;
        msp_types::error::check_all_finite("pliability.f_d", f_d.iter())?;
        let r = *self.reference.step(x_e);
        for (i, axis) in self.axes.iter().enumerate() {
            let u = f_e[i] - f_d[i];
            let n = axis.step(&Vector2::new(self.y[i], self.yd[i]), u);
            self.y[i] = n[0];
            self.yd[i] = n[1];
            self.command.x[i] = r.x[i] + n[0];
            self.command.xd[i] = r.xd[i] + n[1];
            self.command.xdd[i] = r.xdd[i] + axis.acceleration(&n, u);
        }
        Ok(&self.command)
    }
}

/// Spectral radius of one axis of the pliability model closed around a spring environment
/// of stiffness `k_env` (N/m) through an ideal position servo, with the force measured at the
/// start of each control period of length `dt` and held over it.
///
/// In steady contact the loop is linear,
/// `[y, y']_{n+1} = (Phi - k_env Gamma e_1^T) [y, y']_n + const`, and it is stable exactly when this radius is below 1; the scenario runner uses it to
/// keep every setting inside the stable region.
///
/// # Errors
/// When a parameter is not finite or out of range.
pub fn contact_loop_spectral_radius(
    m_d: f64,
    b_d: f64,
    k_d: f64,
    k_env: f64,
    dt: f64,
) -> Result<f64> {
    check_config("contact_loop.k_env", k_env, 0.0, false)?;
    let s = SecondOrder::new(m_d, b_d, k_d, dt)?;
    let mut a = *s.phi();
    a[(0, 0)] -= k_env * s.gamma()[0];
    a[(1, 0)] -= k_env * s.gamma()[1];
    // Eigenvalues of a real 2 x 2 matrix from its trace and determinant.
    let (tr, det) = (a.trace(), a.determinant());
    let disc = tr * tr / 4.0 - det;
    Ok(if disc >= 0.0 {
        (tr / 2.0).abs() + disc.sqrt()
    } else {
        det.abs().sqrt()
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    const DT: f64 = 1e-3;

    fn desired(f: f64) -> Vector2<f64> {
        Vector2::new(-f, 0.0)
    }

    #[test]
    fn free_space_command_leads_past_the_target_by_fd_over_kd() {
        for params in [
            ImpedanceParams::<2>::simulation(),
            ImpedanceParams::experiment(),
        ] {
            let target = Vector2::new(0.05, 0.002);
            let mut m = PliabilityModel::new(params, 40.0, DT, target).unwrap();
            // 10 s: the experiment setting's slow pole is at -3 1/s.
            for _ in 0..10_000 {
                m.step(&target, &Vector2::zeros(), &desired(7.5)).unwrap();
            }
            let c = m.command();
            let lead = 7.5 / params.k_d[0];
            assert!(
                (c.x[0] - (target[0] + lead)).abs() < 1e-9,
                "{} vs {}",
                c.x[0],
                target[0] + lead
            );
            assert!(
                c.x[0] > target[0],
                "past the target along the insertion direction"
            );
            assert!((c.x[1] - target[1]).abs() < 1e-12, "no lateral lead");
        }
    }

    #[test]
    fn against_a_spring_the_force_settles_at_k_over_k_plus_kd_times_fd() {
        // Ideal position servo (X_end = X_c), environment of stiffness k with its surface at
        // X_e; the force is fed back one control period late.
        for (params, dt) in [
            (ImpedanceParams::<2>::simulation(), 1e-4),
            (ImpedanceParams::experiment(), 2e-3),
        ] {
            for k in [1e3, 1e4] {
                let surface = 0.05;
                let target = Vector2::new(surface, 0.0);
                let mut m = PliabilityModel::new(params, 40.0, dt, target).unwrap();
                let mut f_e = Vector2::zeros();
                for _ in 0..(5.0 / dt) as usize {
                    let x = m.step(&target, &f_e, &desired(7.5)).unwrap().x[0];
                    f_e = Vector2::new(-k * (x - surface).max(0.0), 0.0);
                }
                let expected = k / (k + params.k_d[0]) * 7.5;
                assert!(
                    (-f_e[0] - expected).abs() < 1e-6 * expected,
                    "k {k}: {} vs {expected}",
                    -f_e[0]
                );
            }
        }
    }

    #[test]
    fn a_target_jump_gives_a_smooth_bounded_command() {
        let mut m = PliabilityModel::new(
            ImpedanceParams::<2>::simulation(),
            40.0,
            DT,
            Vector2::zeros(),
        )
        .unwrap();
        let target = Vector2::new(0.003, -0.001);
        let mut peak_v: f64 = 0.0;
        let mut prev = *m.command();
        for _ in 0..2000 {
            let c = *m
                .step(&target, &Vector2::zeros(), &Vector2::zeros())
                .unwrap();
            // Critically damped: never overshoots the new target.
            assert!(c.x[0] <= target[0] + 1e-12);
            assert!(
                (c.x - prev.x).norm() < 1e-3 * 0.05,
                "no jump in X_c per step"
            );
            peak_v = peak_v.max(c.xd.norm());
            prev = c;
        }
        // Peak speed of a critically damped step of size s: s omega / e.
        let expected = target.norm() * 40.0 / core::f64::consts::E;
        assert!(
            (peak_v - expected).abs() < 0.02 * expected,
            "{peak_v} vs {expected}"
        );
        assert!((m.command().x - target).norm() < 1e-9);
    }

    #[test]
    fn a_speed_limited_reference_approaches_at_the_limit() {
        let mut f = ReferenceFilter::<2>::new(40.0, DT, Vector2::zeros())
            .unwrap()
            .with_max_speed(0.02)
            .unwrap();
        let target = Vector2::new(0.08, 0.0);
        let mut peak: f64 = 0.0;
        for _ in 0..2000 {
            peak = peak.max(f.step(&target).xd.norm());
        }
        assert!(
            peak <= 0.02 * (1.0 + 1e-9) && peak > 0.0199,
            "peak speed {peak}"
        );
        for _ in 0..3000 {
            f.step(&target);
        }
        assert!(
            (f.state().x - target).norm() < 1e-9,
            "arrives: {:?}",
            f.state().x
        );
        assert!(
            ReferenceFilter::<2>::new(40.0, DT, Vector2::zeros())
                .unwrap()
                .with_max_speed(0.0)
                .is_err()
        );
    }

    #[test]
    fn reference_filter_matches_its_closed_form() {
        // Critically damped step response: x(t) = s (1 - (1 + w t) e^{-w t}).
        let w = 25.0;
        let mut f = ReferenceFilter::<1>::new(w, DT, SVector::zeros()).unwrap();
        let s = SVector::<f64, 1>::new(0.01);
        for n in 1..=400 {
            let r = f.step(&s);
            let t = n as f64 * DT;
            let x = 0.01 * (1.0 - (1.0 + w * t) * (-w * t).exp());
            let v = 0.01 * w * w * t * (-w * t).exp();
            let a = 0.01 * w * w * (1.0 - w * t) * (-w * t).exp();
            assert!((r.x[0] - x).abs() < 1e-14);
            assert!((r.xd[0] - v).abs() < 1e-12);
            assert!((r.xdd[0] - a).abs() < 1e-9);
        }
    }

    #[test]
    fn bad_inputs_and_parameters_are_typed_errors() {
        let mut p = ImpedanceParams::<2>::simulation();
        p.k_d[1] = 0.0;
        let e = PliabilityModel::new(p, 40.0, DT, Vector2::zeros()).unwrap_err();
        assert!(e.to_string().contains("impedance.k_d[1]"), "{e}");
        let p = ImpedanceParams::<2>::simulation();
        assert!(PliabilityModel::new(p, 0.0, DT, Vector2::zeros()).is_err());
        assert!(PliabilityModel::new(p, 40.0, f64::NAN, Vector2::zeros()).is_err());
        let mut m = PliabilityModel::new(p, 40.0, DT, Vector2::zeros()).unwrap();
        let before = m.clone();
        let e = m
            .step(
                &Vector2::zeros(),
                &Vector2::new(f64::NAN, 0.0),
                &desired(7.5),
            )
            .unwrap_err();
        assert!(e.to_string().contains("pliability.f_e[0]"), "{e}");
        assert_eq!(m, before, "a rejected input leaves the state unchanged");
    }

    /// A sinusoidal frame motion of amplitude `a` (m) at `w` (rad/s) along the first axis.
    fn wave(a: f64, w: f64, t: f64) -> CartesianReference<2> {
        CartesianReference {
            x: Vector2::new(a * (w * t).sin(), 0.0),
            xd: Vector2::new(a * w * (w * t).cos(), 0.0),
            xdd: Vector2::new(-a * w * w * (w * t).sin(), 0.0),
        }
    }

    #[test]
    fn a_target_fixed_on_a_moving_frame_is_followed_with_its_velocity() {
        // The frame moves 3 mm at 5 Hz (94 mm/s), beyond the filter's 20 mm/s speed limit:
        // the limit applies within the frame, so the output follows the frame exactly.
        let (a, w) = (3e-3, core::f64::consts::TAU * 5.0);
        let target = Vector2::new(0.4, 0.0);
        let mut f = ReferenceFilter::new(40.0, DT, target)
            .unwrap()
            .with_max_speed(0.02)
            .unwrap();
        let mut worst: f64 = 0.0;
        for n in 0..2000 {
            let t = n as f64 * DT;
            f.set_motion(&wave(a, w, t)).unwrap();
            let r = *f.step(&target);
            let expected = wave(a, w, t);
            worst = worst
                .max((r.x - (target + expected.x)).norm())
                .max((r.xd - expected.xd).norm() * 1e-3);
        }
        assert!(worst < 1e-12, "{worst}");
        // The pliability model sees the target's velocity: seated on the moving target with
        // the contact force equal to the desired force, y stays at rest (no B_d v force).
        let mut m =
            PliabilityModel::new(ImpedanceParams::<2>::experiment(), 40.0, DT, target).unwrap();
        let mut y_max: f64 = 0.0;
        for n in 0..2000 {
            let t = n as f64 * DT;
            m.set_motion(&wave(a, w, t)).unwrap();
            let c = *m.step(&target, &desired(6.5), &desired(6.5)).unwrap();
            y_max = y_max.max((c.x - (target + wave(a, w, t).x)).norm());
        }
        assert!(y_max < 1e-12, "{y_max}");
    }

    #[test]
    fn a_new_estimate_of_the_frame_keeps_the_output_continuous() {
        let target = Vector2::new(0.4, 0.0);
        let mut f = ReferenceFilter::new(40.0, DT, target).unwrap();
        for _ in 0..100 {
            f.step(&target);
        }
        let before = *f.state();
        // The estimate of the frame's motion moves by 0.7 mm and 5 mm/s at once.
        let delta = CartesianReference {
            x: Vector2::new(7e-4, 0.0),
            xd: Vector2::new(5e-3, 0.0),
            xdd: Vector2::zeros(),
        };
        f.shift_frame(&delta).unwrap();
        assert_eq!(f.state(), &before, "nothing moves at the instant");
        let mut prev = before;
        for _ in 0..1000 {
            let r = *f.step(&target);
            assert!((r.x - prev.x).norm() < 3e-5, "no jump per 1 ms step");
            prev = r;
        }
        // And it converges to the target on the shifted frame.
        assert!((f.state().x - (target + delta.x)).norm() < 1e-9);
        assert!(
            f.shift_frame(&CartesianReference {
                x: Vector2::new(f64::NAN, 0.0),
                ..delta
            })
            .is_err()
        );
        assert!(
            f.set_motion(&CartesianReference {
                xd: Vector2::new(f64::INFINITY, 0.0),
                ..delta
            })
            .is_err()
        );
    }

    #[test]
    fn jumping_the_reference_keeps_the_command_and_lets_the_impedance_take_the_force() {
        // The experiment impedance approaching a 1e5 N/m seat at 20 mm/s; the tool touches at
        // the target's depth. Without the jump the seat force rises at K_d v = 6 N/s; with it,
        // (61) takes it to k / (k + K_d) F_d within 0.1 s, overshooting by less than 40 %.
        let (k, fd) = (1e5, 6.5);
        let dt = 5e-5;
        let surface = 0.08;
        let run = |jump: bool| {
            let mut m = PliabilityModel::new(
                ImpedanceParams::<2>::experiment(),
                40.0,
                dt,
                Vector2::zeros(),
            )
            .unwrap()
            .with_max_speed(0.02)
            .unwrap();
            let target = Vector2::new(surface, 0.0);
            let mut f_e = Vector2::<f64>::zeros();
            let (mut touched, mut peak, mut at_100ms) = (None, 0.0_f64, 0.0);
            for n in 0..200_000 {
                let t = n as f64 * dt;
                let before = *m.command();
                if touched.is_none() && -f_e[0] > 2.0 {
                    touched = Some(t);
                    if jump {
                        m.jump_reference(&target);
                        assert_eq!(m.command(), &before, "the command stays where it is");
                    }
                }
                let x = m.step(&target, &f_e, &desired(fd)).unwrap().x[0];
                f_e = Vector2::new(-k * (x - surface).max(0.0), 0.0);
                if let Some(t0) = touched {
                    peak = peak.max(-f_e[0]);
                    if (t - t0 - 0.1).abs() < dt / 2.0 {
                        at_100ms = -f_e[0];
                    }
                }
            }
            (peak, at_100ms, -f_e[0])
        };
        let expected = k / (k + 300.0) * fd;
        let (peak, at_100ms, last) = run(true);
        assert!(
            (at_100ms - expected).abs() < 0.05 * expected,
            "{at_100ms} vs {expected}"
        );
        assert!(peak < 1.4 * expected, "{peak}");
        assert!((last - expected).abs() < 1e-6 * expected);
        let (_, slow, last) = run(false);
        assert!(
            slow < 0.5 * expected,
            "without the jump: {slow} N after 0.1 s"
        );
        assert!((last - expected).abs() < 1e-3 * expected, "{last}");
    }
}
