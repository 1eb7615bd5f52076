//! The object's base pose: where the hole is, and how the platform moves it (section 5.2.1).
//!
//! The object frame is the base frame translated to the hole's mouth centre
//! `rim_center_m + offset(t)`, with the platform motion
//! `offset(t) = axis A sin(2 pi f t + phi) + drift t + jump s(t)` (the paper's
//! `x = A sin(2 pi f t)` along a chosen axis, plus an optional slow drift and an optional jump,
//! a knock of the platform, by the smooth step `s`). Position and velocity are closed-form, so the
//! object follows its law exactly whatever the plant step.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::error::{PlantError, Result, finite, non_negative};

/// The platform motion of 5.2.1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlatformMotion {
    /// Direction of the oscillation in the base frame (normalised on validation; the paper's
    /// platform moves along x, the insertion axis here).
    pub axis: [f64; 2],
    /// Amplitude `A`, m (the experiments use 1-3 mm; zero: a still object).
    pub amplitude_m: f64,
    /// Frequency `f`, Hz (1-5 Hz in the experiments).
    pub frequency_hz: f64,
    /// Phase `phi`, rad.
    pub phase_rad: f64,
    /// Constant drift velocity in the base frame, m/s.
    pub drift_m_s: [f64; 2],
    /// A jump of the object (a knock of the platform), m: added to the offset by a smooth
    /// step from `jump_at_s` over `jump_duration_s` (zero: no jump).
    pub jump_m: [f64; 2],
    /// When the jump starts, s.
    pub jump_at_s: f64,
    /// How long the jump takes, s (positive; a smooth step `3 u^2 - 2 u^3`).
    pub jump_duration_s: f64,
}

impl Default for PlatformMotion {
    /// A still object (`A = 0`), with `f = 1` Hz along x ready to be switched on.
    fn default() -> Self {
        Self {
            axis: [1.0, 0.0],
            amplitude_m: 0.0,
            frequency_hz: 1.0,
            phase_rad: 0.0,
            drift_m_s: [0.0, 0.0],
            jump_m: [0.0, 0.0],
            jump_at_s: 0.0,
            jump_duration_s: 0.01,
        }
    }
}

impl PlatformMotion {
    /// The paper's platform: `x = A sin(2 pi f t)` along the base x axis.
    pub fn sinusoid(amplitude_m: f64, frequency_hz: f64) -> Self {
        Self {
            amplitude_m,
            frequency_hz,
            ..Self::default()
        }
    }
}

/// Where the object is: the mouth centre at rest and the platform motion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObjectConfig {
    /// Centre of the hole mouth at `t = 0` without motion, in the base frame, m. The default
    /// puts it 0.32 m in front of the arm on the base x axis, where the default arm reaches
    /// the whole depth of workpiece 1 with its elbow well bent.
    pub rim_center_m: [f64; 2],
    /// The platform motion.
    pub motion: PlatformMotion,
}

impl Default for ObjectConfig {
    fn default() -> Self {
        Self {
            rim_center_m: [0.32, 0.0],
            motion: PlatformMotion::default(),
        }
    }
}

/// The validated object pose law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectPose {
    rim: Vector2<f64>,
    axis: Vector2<f64>,
    amplitude: f64,
    omega: f64,
    phase: f64,
    drift: Vector2<f64>,
    jump: Vector2<f64>,
    jump_at: f64,
    jump_duration: f64,
}

impl ObjectPose {
    /// Validates the config.
    ///
    /// # Errors
    /// [`PlantError::InvalidConfig`] naming the field for a non-finite value, a negative
    /// amplitude or frequency, or a zero motion axis with a non-zero amplitude.
    pub fn new(c: &ObjectConfig) -> Result<Self> {
        let rim = Vector2::new(
            finite("object.rim_center_m[0]", c.rim_center_m[0])?,
            finite("object.rim_center_m[1]", c.rim_center_m[1])?,
        );
        let m = &c.motion;
        let axis = Vector2::new(
            finite("object.motion.axis[0]", m.axis[0])?,
            finite("object.motion.axis[1]", m.axis[1])?,
        );
        let amplitude = non_negative("object.motion.amplitude_m", m.amplitude_m)?;
        let f = non_negative("object.motion.frequency_hz", m.frequency_hz)?;
        let phase = finite("object.motion.phase_rad", m.phase_rad)?;
        let drift = Vector2::new(
            finite("object.motion.drift_m_s[0]", m.drift_m_s[0])?,
            finite("object.motion.drift_m_s[1]", m.drift_m_s[1])?,
        );
        let jump = Vector2::new(
            finite("object.motion.jump_m[0]", m.jump_m[0])?,
            finite("object.motion.jump_m[1]", m.jump_m[1])?,
        );
        let jump_at = finite("object.motion.jump_at_s", m.jump_at_s)?;
        let jump_duration = finite("object.motion.jump_duration_s", m.jump_duration_s)?;
        if jump_duration <= 0.0 {
            return Err(PlantError::InvalidConfig {
                field: "object.motion.jump_duration_s".into(),
                value: jump_duration,
                requirement: "the jump must take a positive time",
            });
        }
        let n = axis.norm();
        let axis = if n > 0.0 {
            axis / n
        } else if amplitude == 0.0 {
            Vector2::new(1.0, 0.0)
        } else {
            return Err(PlantError::InvalidConfig {
                field: "object.motion.axis".into(),
                value: n,
                requirement: "the motion axis must be non-zero",
            });
        };
        Ok(Self {
            rim,
            axis,
            amplitude,
            omega: 2.0 * core::f64::consts::PI * f,
            phase,
            drift,
            jump,
            jump_at,
            jump_duration,
        })
    }

    /// The jump's smooth step at `t`: its fraction done and that fraction's rate, 1/s.
    #[inline]
    fn jump_step(&self, t: f64) -> (f64, f64) {
        let u = ((t - self.jump_at) / self.jump_duration).clamp(0.0, 1.0);
        (
            u * u * (3.0 - 2.0 * u),
            6.0 * u * (1.0 - u) / self.jump_duration,
        )
    }

    /// The platform displacement `offset(t)`, m.
    #[inline]
    pub fn offset(&self, t: f64) -> Vector2<f64> {
        self.axis * (self.amplitude * (self.omega * t + self.phase).sin())
            + self.drift * t
            + self.jump * self.jump_step(t).0
    }

    /// The object-frame origin (mouth centre) in the base frame at time `t`, m.
    #[inline]
    pub fn origin(&self, t: f64) -> Vector2<f64> {
        self.rim + self.offset(t)
    }

    /// Its velocity, m/s.
    #[inline]
    pub fn velocity(&self, t: f64) -> Vector2<f64> {
        self.axis * (self.amplitude * self.omega * (self.omega * t + self.phase).cos())
            + self.drift
            + self.jump * self.jump_step(t).1
    }

    /// Mouth centre at rest, m.
    pub fn rim_center(&self) -> Vector2<f64> {
        self.rim
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn motion_follows_its_law() {
        let c = ObjectConfig {
            rim_center_m: [0.3, 0.01],
            motion: PlatformMotion {
                axis: [2.0, 0.0],
                amplitude_m: 0.002,
                frequency_hz: 5.0,
                phase_rad: 0.0,
                drift_m_s: [0.0, 1e-4],
                ..PlatformMotion::default()
            },
        };
        let p = ObjectPose::new(&c).unwrap();
        for t in [0.0, 0.05, 0.123, 1.0] {
            let expected = Vector2::new(
                0.3 + 0.002 * (2.0 * core::f64::consts::PI * 5.0 * t).sin(),
                0.01 + 1e-4 * t,
            );
            assert!((p.origin(t) - expected).norm() < 1e-15);
            let h = 1e-7;
            let v = (p.origin(t + h) - p.origin(t - h)) / (2.0 * h);
            assert!((p.velocity(t) - v).norm() < 1e-7);
        }
    }

    #[test]
    fn a_jump_is_a_smooth_step_of_its_size_and_duration() {
        let c = ObjectConfig {
            motion: PlatformMotion {
                jump_m: [0.0, 0.003],
                jump_at_s: 1.2,
                jump_duration_s: 0.01,
                ..PlatformMotion::default()
            },
            ..ObjectConfig::default()
        };
        let p = ObjectPose::new(&c).unwrap();
        assert_eq!(p.offset(1.2), Vector2::zeros());
        assert_eq!(p.offset(1.0), Vector2::zeros());
        assert!((p.offset(1.205) - Vector2::new(0.0, 0.0015)).norm() < 1e-15);
        assert!((p.offset(1.21) - Vector2::new(0.0, 0.003)).norm() < 1e-15);
        assert!((p.offset(3.0) - Vector2::new(0.0, 0.003)).norm() < 1e-15);
        // The peak speed of the smooth step: 1.5 d / T at mid-way.
        assert!((p.velocity(1.205).y - 1.5 * 0.003 / 0.01).abs() < 1e-12);
        for t in [1.201, 1.2033, 1.207, 1.2099] {
            let h = 1e-7;
            let v = (p.origin(t + h) - p.origin(t - h)) / (2.0 * h);
            assert!((p.velocity(t) - v).norm() < 1e-6, "{t}");
        }
        let mut bad = c;
        bad.motion.jump_duration_s = 0.0;
        assert!(
            matches!(ObjectPose::new(&bad), Err(PlantError::InvalidConfig { ref field, .. }) if field == "object.motion.jump_duration_s")
        );
    }

    #[test]
    fn bad_motion_is_rejected() {
        let mut c = ObjectConfig::default();
        c.motion.amplitude_m = -0.001;
        assert!(
            matches!(ObjectPose::new(&c), Err(PlantError::InvalidConfig { ref field, .. }) if field == "object.motion.amplitude_m")
        );
        let mut c = ObjectConfig::default();
        c.motion.amplitude_m = 0.001;
        c.motion.axis = [0.0, 0.0];
        assert!(ObjectPose::new(&c).is_err());
        c.motion.amplitude_m = 0.0;
        assert!(ObjectPose::new(&c).is_ok());
        let mut c = ObjectConfig::default();
        c.rim_center_m[1] = f64::NAN;
        assert!(ObjectPose::new(&c).is_err());
    }
}
