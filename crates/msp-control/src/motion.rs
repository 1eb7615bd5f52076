//! The object's motion: a harmonic model of the platform, fitted online, so the impedance (61)
//! sees the target move and the approach matches the object's motion.
//!
//! The paper's platform (5.2) moves the workpiece as `x(t) = A sin(2 pi f t)`. The controller is
//! told the frequency `f`, the amplitude `A` and the direction the platform moves along (as an
//! integrator configures a known conveyor or platform), not the phase. The target's position
//! along that direction is the linear model
//! `p(t) = c + a sin(omega t) + b cos(omega t)` with unknown `theta = [c, a, b]`, fitted by a
//! Kalman filter on the constant parameters (recursive least squares with a prior): `c` starts
//! at the initial estimate with a wide prior, `a` and `b` at zero with standard deviation `A`.
//! Observations are positions of the target `B` with their variance: camera frames (at their
//! capture time) and, once the tool is seated, the seat's position (the end less the contact's
//! penetration) a few times per period. The controller uses only the oscillating part: the
//! displacement `d(t) = a sin(omega t) + b cos(omega t)` and its derivatives, relative between
//! two times, so an offset in `c` (a face taken for the seat, say) never moves the target.
//!
//! The model's velocity is a fitted sinusoid, not the seated end's velocity: feeding the
//! latter into (61) as `X_e'` would cancel the model's damping on every contact transient.

use nalgebra::{Matrix3, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{ControlError, Result, check_config};
use crate::pliability::CartesianReference;

/// What the controller is told of the object's motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, remote = "Self")]
pub struct MotionConfig {
    /// The platform's frequency `f`, Hz.
    pub frequency_hz: f64,
    /// The platform's amplitude `A`: the prior standard deviation of `a` and `b`, m.
    pub amplitude_m: f64,
    /// The direction the platform moves along, in the task frame (normalised on use).
    pub direction: [f64; 2],
    /// Prior standard deviation of the offset `c`, m.
    pub offset_std_m: f64,
    /// Standard deviation of a seated position as an observation of `B`, m.
    pub seated_std_m: f64,
    /// Shortest time between two seated observations, s.
    pub seated_interval_s: f64,
    /// Before its first contact the strategy holds the tool where it starts, moving with the
    /// object, until the fitted velocity is known to this standard deviation at every phase
    /// (`omega` times [`HarmonicMotion::displacement_std_max`]), m/s: a tool that sets off
    /// while the motion is still a guess meets the seat with the guess's error in its speed,
    /// and an unmatched speed `v` adds about `v sqrt(k M_d)` to the impact (0.5 N for 8 mm/s
    /// on a 2e4 N/m chain with `M_d = 0.2`).
    #[serde(default = "default_converged_speed_std_m_s")]
    pub converged_speed_std_m_s: f64,
    /// The hold ends after this long whatever the fit (0: no hold), s.
    #[serde(default = "default_observe_max_s")]
    pub observe_max_s: f64,
    /// The hold also ends when no fresh camera frame has come for this long (the hole is
    /// occluded or out of view: waiting would learn nothing), s.
    #[serde(default = "default_vision_gap_s")]
    pub vision_gap_s: f64,
}

msp_types::validated_serde!(MotionConfig);

fn default_converged_speed_std_m_s() -> f64 {
    8e-3
}

fn default_observe_max_s() -> f64 {
    1.5
}

fn default_vision_gap_s() -> f64 {
    0.1
}

impl MotionConfig {
    /// A platform of frequency `frequency_hz` and amplitude `amplitude_m` along the insertion
    /// axis (the task frame's first axis, the platform's x axis of 5.2.1); the offset's prior
    /// 20 mm, seated positions to 50 um every 5 ms; before the first contact the tool waits,
    /// moving with the object, until the fitted velocity is known to 8 mm/s (at most 1.5 s,
    /// or until the camera has sent nothing for 0.1 s).
    pub fn platform(frequency_hz: f64, amplitude_m: f64) -> Self {
        Self {
            frequency_hz,
            amplitude_m,
            direction: [1.0, 0.0],
            offset_std_m: 0.02,
            seated_std_m: 5e-5,
            seated_interval_s: 0.005,
            converged_speed_std_m_s: default_converged_speed_std_m_s(),
            observe_max_s: default_observe_max_s(),
            vision_gap_s: default_vision_gap_s(),
        }
    }

    /// Checks every value.
    ///
    /// # Errors
    /// [`ControlError::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_config("motion.frequency_hz", self.frequency_hz, 0.0, true)?;
        check_config("motion.amplitude_m", self.amplitude_m, 0.0, true)?;
        let norm = self.direction[0].hypot(self.direction[1]);
        if !(norm.is_finite() && norm > 0.0) {
            return Err(ControlError::Config {
                field: "motion.direction".into(),
                value: norm,
                requirement: "must be a finite, non-zero vector",
            });
        }
        check_config("motion.offset_std_m", self.offset_std_m, 0.0, true)?;
        check_config("motion.seated_std_m", self.seated_std_m, 0.0, true)?;
        check_config(
            "motion.seated_interval_s",
            self.seated_interval_s,
            0.0,
            false,
        )?;
        check_config(
            "motion.converged_speed_std_m_s",
            self.converged_speed_std_m_s,
            0.0,
            true,
        )?;
        check_config("motion.observe_max_s", self.observe_max_s, 0.0, false)?;
        check_config("motion.vision_gap_s", self.vision_gap_s, 0.0, true)?;
        Ok(())
    }
}

/// A robot servo's reference filter between the command `y` and the arm's position `p`,
/// `p'' = k (y - p - T_la p')`, its command held over each period `T_h` (a UR's servoj:
/// `k` its gain, `T_la` its lookahead time, `T_h` its command period). The strategy feeds the
/// object's motion through the filter's inverse ([`ServoFilter::inverse`]), so that the arm,
/// not the command, follows the object.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, remote = "Self")]
pub struct ServoFilter {
    /// The filter's gain `k`, 1/s^2.
    pub gain_per_s2: f64,
    /// Its lookahead time `T_la`, s.
    pub lookahead_s: f64,
    /// How long each command is held, s (it lags the command by half of it on average).
    pub hold_s: f64,
}

msp_types::validated_serde!(ServoFilter);

impl ServoFilter {
    /// Checks every value.
    ///
    /// # Errors
    /// [`ControlError::Config`] naming the field: a non-positive gain, a negative lookahead
    /// or hold time.
    pub fn validate(&self) -> Result<()> {
        check_config("servo_filter.gain_per_s2", self.gain_per_s2, 0.0, true)?;
        check_config("servo_filter.lookahead_s", self.lookahead_s, 0.0, false)?;
        check_config("servo_filter.hold_s", self.hold_s, 0.0, false)?;
        Ok(())
    }

    /// The command whose filtered response is the harmonic motion `d` of angular frequency
    /// `omega` (in steady state): `y = x + T_la x' + x'' / k`, with its derivatives from
    /// `x''' = -omega^2 x'` and `x'''' = -omega^2 x''`. The hold's half-period lag is the
    /// caller's to add (evaluate `d` at `t + T_h / 2`).
    pub fn inverse(&self, d: &CartesianReference<2>, omega: f64) -> CartesianReference<2> {
        let (k, la) = (self.gain_per_s2, self.lookahead_s);
        let w2 = omega * omega;
        CartesianReference {
            x: d.x + d.xd * la + d.xdd / k,
            xd: d.xd * (1.0 - w2 / k) + d.xdd * la,
            xdd: d.xdd * (1.0 - w2 / k) - d.xd * (la * w2),
        }
    }
}

/// The fitted harmonic motion of the target in the plane.
#[derive(Debug, Clone, PartialEq)]
pub struct HarmonicMotion {
    config: MotionConfig,
    omega: f64,
    direction: Vector2<f64>,
    theta: Vector3<f64>,
    covariance: Matrix3<f64>,
    observations: u64,
}

impl HarmonicMotion {
    /// The model of `config` with the offset's prior at `initial` (the initial estimate of
    /// `B`, projected on the direction of motion).
    ///
    /// # Errors
    /// When the config is invalid or `initial` is not finite.
    pub fn new(config: MotionConfig, initial: &Vector2<f64>) -> Result<Self> {
        config.validate()?;
        msp_types::error::check_all_finite("motion.initial", initial.iter())?;
        let direction = Vector2::from(config.direction).normalize();
        let prior = Matrix3::from_diagonal(&Vector3::new(
            config.offset_std_m.powi(2),
            config.amplitude_m.powi(2),
            config.amplitude_m.powi(2),
        ));
        Ok(Self {
            config,
            omega: core::f64::consts::TAU * config.frequency_hz,
            direction,
            theta: Vector3::new(direction.dot(initial), 0.0, 0.0),
            covariance: prior,
            observations: 0,
        })
    }

    /// The config.
    pub fn config(&self) -> &MotionConfig {
        &self.config
    }

    /// Observations taken.
    pub fn observations(&self) -> u64 {
        self.observations
    }

    /// The unit direction of motion (the platform's axis) in the task frame.
    pub fn direction(&self) -> &Vector2<f64> {
        &self.direction
    }

    /// The standard deviation along the direction of motion of a position observed with
    /// covariance `covariance`, m: `sqrt(d^T covariance d)`.
    pub fn std_along(&self, covariance: &nalgebra::Matrix2<f64>) -> f64 {
        self.direction
            .dot(&(covariance * self.direction))
            .max(0.0)
            .sqrt()
    }

    /// Takes the target's position `position` observed at time `t` with standard deviation
    /// `std_m` along the direction of motion (the component across it says nothing of the
    /// motion and is dropped).
    ///
    /// # Errors
    /// When an input is not finite or `std_m` is not positive; the model is unchanged.
    pub fn observe(&mut self, t: f64, position: &Vector2<f64>, std_m: f64) -> Result<()> {
        msp_types::error::check_all_finite("motion.position", position.iter())?;
        check_config("motion.observation_std_m", std_m, 0.0, true)?;
        if !t.is_finite() {
            return Err(ControlError::Config {
                field: "motion.t".into(),
                value: t,
                requirement: "must be finite",
            });
        }
        let h = Vector3::new(1.0, (self.omega * t).sin(), (self.omega * t).cos());
        let r = std_m * std_m;
        let p = self.covariance;
        let ph = p * h;
        let gain = ph / (h.dot(&ph) + r);
        let innovation = self.direction.dot(position) - h.dot(&self.theta);
        self.theta += gain * innovation;
        // Joseph form keeps the covariance symmetric positive definite.
        let ikh = Matrix3::identity() - gain * h.transpose();
        let updated = ikh * p * ikh.transpose() + gain * gain.transpose() * r;
        self.covariance = (updated + updated.transpose()) * 0.5;
        self.observations += 1;
        Ok(())
    }

    /// The oscillating part of the motion at `t`: displacement, velocity and acceleration in
    /// the task frame.
    pub fn displacement(&self, t: f64) -> CartesianReference<2> {
        let (s, c) = (self.omega * t).sin_cos();
        let w = self.omega;
        let (a, b) = (self.theta[1], self.theta[2]);
        let u = self.direction;
        CartesianReference {
            x: u * (a * s + b * c),
            xd: u * (w * (a * c - b * s)),
            xdd: u * (-w * w * (a * s + b * c)),
        }
    }

    /// The motion's angular frequency `2 pi f`, rad/s.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// The fitted amplitude, m.
    pub fn amplitude(&self) -> f64 {
        self.theta[1].hypot(self.theta[2])
    }

    /// The largest standard deviation of the displacement's fit over a period, m: the
    /// square root of the larger eigenvalue of the covariance of `(a, b)` (the displacement at
    /// phase `phi` is `(sin phi, cos phi) . (a, b)`, a unit vector against that covariance).
    pub fn displacement_std_max(&self) -> f64 {
        let (p, q, r) = (
            self.covariance[(1, 1)],
            self.covariance[(1, 2)],
            self.covariance[(2, 2)],
        );
        let half = 0.5 * (p - r);
        (0.5 * (p + r) + half.hypot(q)).max(0.0).sqrt()
    }

    /// The standard deviation of the displacement's fit at `t`, m.
    pub fn displacement_std(&self, t: f64) -> f64 {
        let g = Vector3::new(0.0, (self.omega * t).sin(), (self.omega * t).cos());
        g.dot(&(self.covariance * g)).max(0.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn an_observation_covariance_counts_along_the_motion_only() {
        let m = HarmonicMotion::new(MotionConfig::platform(1.0, 1e-3), &Vector2::new(0.4, 0.0))
            .unwrap();
        let d = *m.direction();
        assert!((d.norm() - 1.0).abs() < 1e-15);
        // 2 mm along the motion, 3 mm across it, correlated: only d^T C d counts.
        let across = Vector2::new(-d.y, d.x);
        let c = d * d.transpose() * 4e-6 + across * across.transpose() * 9e-6;
        assert!(
            (m.std_along(&c) - 2e-3).abs() < 1e-15,
            "{}",
            m.std_along(&c)
        );
    }

    #[test]
    fn the_largest_displacement_std_is_the_maximum_over_the_phases() {
        // A fit from a few noisy frames over part of a period: a correlated covariance of
        // (a, b). The closed form against a fine sweep of the phase (an independent
        // computation), and it only shrinks with more frames.
        let config = MotionConfig::platform(5.0, 3e-3);
        let mut m = HarmonicMotion::new(config, &Vector2::new(0.35, 0.0)).unwrap();
        let sweep = |m: &HarmonicMotion| {
            (0..20_000)
                .map(|i| m.displacement_std(f64::from(i) * 0.2 / 20_000.0))
                .fold(0.0, f64::max)
        };
        // Before any frame: the prior's A at every phase.
        assert!((m.displacement_std_max() - 3e-3).abs() < 1e-12);
        let mut last = m.displacement_std_max();
        for k in 0..12 {
            let t = 0.033 * f64::from(k);
            m.observe(t, &Vector2::new(0.35, 0.0), 1e-3).unwrap();
            let closed = m.displacement_std_max();
            let swept = sweep(&m);
            assert!(
                (closed - swept).abs() < 1e-9 * closed.max(1e-9) + 1e-12,
                "{closed} {swept}"
            );
            assert!(closed <= last + 1e-15);
            last = closed;
        }
        // Twelve frames of 1 mm noise over two periods: a few tenths of a millimetre.
        assert!(last > 1e-4 && last < 6e-4, "{last}");
    }

    #[test]
    fn the_servo_filter_driven_by_its_inverse_follows_the_motion() {
        // The filter stepped finely on the inverse command (held over each period, evaluated
        // half a period ahead): after its transient the arm's position is the motion, where
        // the plain motion as the command leaves it behind by about the lookahead time.
        let filter = ServoFilter {
            gain_per_s2: 2000.0,
            lookahead_s: 0.03,
            hold_s: 0.008,
        };
        let (amp, f) = (1e-3, 5.0);
        let w = core::f64::consts::TAU * f;
        let d = |t: f64| CartesianReference {
            x: Vector2::new(0.0, amp * (w * t).sin()),
            xd: Vector2::new(0.0, amp * w * (w * t).cos()),
            xdd: Vector2::new(0.0, -amp * w * w * (w * t).sin()),
        };
        let run = |compensate: bool| {
            let (dt, hold): (f64, f64) = (1e-5, 0.008);
            let (mut p, mut v) = (0.0, 0.0);
            let mut y = 0.0;
            let mut worst: f64 = 0.0;
            let steps = (2.0 / dt) as usize;
            let every = (hold / dt).round() as usize;
            for i in 0..steps {
                let t = i as f64 * dt;
                if i % every == 0 {
                    y = if compensate {
                        filter.inverse(&d(t + hold / 2.0), w).x[1]
                    } else {
                        d(t).x[1]
                    };
                }
                let a = filter.gain_per_s2 * (y - p - filter.lookahead_s * v);
                v += a * dt;
                p += v * dt;
                if t > 1.0 {
                    worst = worst.max((p - d(t).x[1]).abs());
                }
            }
            worst
        };
        let (with, without) = (run(true), run(false));
        // Measured: 3 um against 1.09 mm.
        assert!(with < 0.01 * amp, "compensated: {with}");
        assert!(without > 0.5 * amp, "uncompensated: {without}");
        assert!(filter.validate().is_ok());
        assert!(
            ServoFilter {
                gain_per_s2: 0.0,
                ..filter
            }
            .validate()
            .is_err()
        );
        assert!(
            ServoFilter {
                hold_s: -1.0,
                ..filter
            }
            .validate()
            .is_err()
        );
    }

    #[test]
    fn camera_frames_then_seated_positions_recover_the_platform() {
        // x = 3 mm sin(2 pi 5 t + 0.7) about 0.4 m; camera frames at 30 Hz with 1 mm noise for
        // 0.3 s, then seated positions (50 um) every 5 ms for 0.2 s.
        let (amp, f, phase) = (3e-3, 5.0, 0.7);
        let w = core::f64::consts::TAU * f;
        let truth = |t: f64| Vector2::new(0.4 + amp * (w * t + phase).sin(), 0.0);
        let mut m =
            HarmonicMotion::new(MotionConfig::platform(f, amp), &Vector2::new(0.41, 0.0)).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let noise = Normal::new(0.0, 1e-3).unwrap();
        for k in 0..9 {
            let t = k as f64 / 30.0;
            let z = truth(t) + Vector2::new(noise.sample(&mut rng), noise.sample(&mut rng));
            m.observe(t, &z, 1e-3).unwrap();
        }
        let after_camera = (m.amplitude() - amp).abs();
        let seated = Normal::new(0.0, 5e-5).unwrap();
        for k in 0..40 {
            let t = 0.3 + k as f64 * 0.005;
            let z = truth(t) + Vector2::new(seated.sample(&mut rng), 0.0);
            m.observe(t, &z, 5e-5).unwrap();
        }
        assert_eq!(m.observations(), 49);
        let t = 0.6;
        let d = m.displacement(t);
        let expected_v = amp * w * (w * t + phase).cos();
        assert!((m.amplitude() - amp).abs() < 5e-5, "{}", m.amplitude());
        assert!(after_camera < 1.5e-3, "the camera alone: {after_camera}");
        assert!(
            (d.xd[0] - expected_v).abs() < 0.02 * amp * w,
            "{} vs {expected_v}",
            d.xd[0]
        );
        // Relative displacement between two times matches the truth's.
        let (t0, t1) = (0.61, 0.67);
        let rel = m.displacement(t1).x - m.displacement(t0).x;
        let true_rel = truth(t1) - truth(t0);
        assert!((rel[0] - true_rel[0]).abs() < 3e-5);
        // The motion lies along the platform's axis only: nothing across it, however noisy
        // the lateral readings.
        assert_eq!(d.x[1], 0.0);
        assert_eq!(d.xd[1], 0.0);
        assert!(m.displacement_std(t) < 2e-5);
    }

    #[test]
    fn an_offset_in_the_observations_does_not_move_the_displacement() {
        // Seated on the face 80 mm short of B: the same oscillation, another offset.
        let (amp, f) = (2e-3, 2.0);
        let w = core::f64::consts::TAU * f;
        let run = |offset: f64| {
            let mut m =
                HarmonicMotion::new(MotionConfig::platform(f, amp), &Vector2::new(0.4, 0.0))
                    .unwrap();
            for k in 0..100 {
                let t = k as f64 * 0.005;
                let z = Vector2::new(0.4 + offset + amp * (w * t).sin(), 0.003);
                m.observe(t, &z, 5e-5).unwrap();
            }
            m.displacement(0.55)
        };
        let (a, b) = (run(0.0), run(-0.08));
        assert!((a.x[0] - b.x[0]).abs() < 1e-6 && (a.xd[0] - b.xd[0]).abs() < 1e-4);
    }

    #[test]
    fn bad_inputs_are_refused_and_leave_the_model_unchanged() {
        let mut m =
            HarmonicMotion::new(MotionConfig::platform(1.0, 1e-3), &Vector2::zeros()).unwrap();
        let before = m.clone();
        assert!(m.observe(0.0, &Vector2::new(f64::NAN, 0.0), 1e-3).is_err());
        assert!(m.observe(f64::INFINITY, &Vector2::zeros(), 1e-3).is_err());
        assert!(m.observe(0.0, &Vector2::zeros(), 0.0).is_err());
        assert_eq!(m, before);
        for bad in [0.0, -1.0, f64::NAN] {
            assert!(MotionConfig::platform(bad, 1e-3).validate().is_err());
            assert!(MotionConfig::platform(1.0, bad).validate().is_err());
        }
        assert!(
            HarmonicMotion::new(
                MotionConfig::platform(1.0, 1e-3),
                &Vector2::new(f64::NAN, 0.0)
            )
            .is_err()
        );
    }
}
