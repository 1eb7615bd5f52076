//! Sensor models: joint encoders, the 6-axis force/torque sensor reduced to the plane, and
//! the depth camera of (2) with its occlusion at `d_v` (10).
//!
//! Every sensor has a noise standard deviation, a bias, a rate and a latency. Time is the
//! plant's step counter: a sensor with period `P` steps samples the true signal at steps
//! `0, P, 2P, ...` (its rate `1 / (P dt)`, the configured rate rounded to whole plant steps),
//! and a sample taken at step `n` is delivered at step `n + L` with `L` the latency in whole
//! steps (rounded to the nearest). Between deliveries the last delivered sample is held. The
//! delay line is a ring buffer sized when the world is built, so sampling allocates nothing.

use nalgebra::SVector;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use msp_types::FeatureVector;

use crate::error::{PlantError, Result, finite, non_negative, positive};

/// Joint encoders.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderConfig {
    /// Standard deviation of the joint-position noise, rad.
    pub position_noise_std_rad: f64,
    /// Standard deviation of the joint-velocity noise, rad/s.
    pub velocity_noise_std_rad_s: f64,
    /// Constant position bias per joint, rad (empty: none; otherwise one entry per joint).
    pub position_bias_rad: Vec<f64>,
    /// Sampling rate, Hz (`None`: every plant step).
    pub rate_hz: Option<f64>,
    /// Latency, s.
    pub latency_s: f64,
}

impl Default for EncoderConfig {
    /// Ideal encoders: no noise or bias, every step, no latency.
    fn default() -> Self {
        Self {
            position_noise_std_rad: 0.0,
            velocity_noise_std_rad_s: 0.0,
            position_bias_rad: Vec::new(),
            rate_hz: None,
            latency_s: 0.0,
        }
    }
}

/// The force/torque sensor at the tool. The plant's contact is a force at the tool tip in the
/// plane, so of the 6-axis wrench only the two in-plane force components carry information;
/// they are reported in the base frame (as a robot controller reports a tared F/T sensor).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceTorqueConfig {
    /// Standard deviation of the noise on each force component, N.
    pub noise_std_n: f64,
    /// Constant bias of each component, N.
    pub bias_n: [f64; 2],
    /// Sampling rate, Hz (`None`: every plant step).
    pub rate_hz: Option<f64>,
    /// Latency, s.
    pub latency_s: f64,
}

impl Default for ForceTorqueConfig {
    /// 0.05 N noise (a small 6-axis sensor's resolution; well below the classifier's 0.5 N
    /// contact threshold), no bias, every step, no latency.
    fn default() -> Self {
        Self {
            noise_std_n: 0.05,
            bias_n: [0.0, 0.0],
            rate_hz: None,
            latency_s: 0.0,
        }
    }
}

/// The depth camera: the hole features `X_e,vision = X_e,reality + omega_e` of (2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraConfig {
    /// Whether the world has a camera at all.
    pub enabled: bool,
    /// Standard deviation of `omega_e` on each of the six feature coordinates, m.
    pub noise_std_m: f64,
    /// Constant part of `omega_e`, per coordinate `[A1, A2, B1, B2, C1, C2]`, m.
    pub bias_m: [f64; 6],
    /// Frame rate, Hz (a Kinect 2 gives 30).
    pub rate_hz: f64,
    /// Latency from capture to delivery, s.
    pub latency_s: f64,
    /// Occlusion distance `d_v` of (10), m: the camera sees the hole only while the distance
    /// `d_r` from the true tool end to the true target `B` exceeds it (at capture time).
    pub occlusion_distance_m: f64,
    /// Probability that a frame is lost (never delivered), in `[0, 1]`.
    pub dropout_probability: f64,
    /// A depth camera instead of the feature-plus-noise model of (2): each frame is
    /// rendered ([`crate::DepthCamera`]) and its features fitted by msp-vision's extractor
    /// (the tool masked where the encoders put it), the hole seen or not as the image says;
    /// a frame whose extraction fails delivers nothing. The occlusion distance, the noise and
    /// the bias above are then unused. `None` (the default): the model of (2).
    pub depth: Option<crate::DepthCameraConfig>,
}

impl Default for CameraConfig {
    /// 1 mm noise, no bias, 30 Hz, 33 ms latency, `d_v = 0.1` m (the tool end 20 mm above
    /// the mouth of workpiece 1), no frames lost.
    fn default() -> Self {
        Self {
            enabled: true,
            noise_std_m: 1e-3,
            bias_m: [0.0; 6],
            rate_hz: 30.0,
            latency_s: 0.033,
            occlusion_distance_m: 0.1,
            dropout_probability: 0.0,
            depth: None,
        }
    }
}

/// All sensors of the world.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorsConfig {
    /// Joint encoders.
    pub encoders: EncoderConfig,
    /// Force/torque sensor.
    pub force_torque: ForceTorqueConfig,
    /// Depth camera.
    pub camera: CameraConfig,
}

/// Whole plant steps of a sampling period: `round(1 / (rate dt))`, at least one.
pub(crate) fn period_steps(field: &str, rate_hz: Option<f64>, dt: f64) -> Result<u64> {
    match rate_hz {
        None => Ok(1),
        Some(r) => {
            positive(field, r)?;
            let p = (1.0 / (r * dt)).round();
            if p < 1.0 {
                return Err(PlantError::InvalidConfig {
                    field: field.to_owned(),
                    value: r,
                    requirement: "a sensor cannot sample faster than the plant steps (1 / dt_s)",
                });
            }
            if p > 1e15 {
                return Err(PlantError::InvalidConfig {
                    field: field.to_owned(),
                    value: r,
                    requirement: "rate too low",
                });
            }
            Ok(p as u64)
        }
    }
}

/// Whole plant steps of a latency: `round(latency / dt)`.
pub(crate) fn latency_steps(field: &str, latency_s: f64, dt: f64) -> Result<u64> {
    non_negative(field, latency_s)?;
    let l = (latency_s / dt).round();
    if l > 1e12 {
        return Err(PlantError::InvalidConfig {
            field: field.to_owned(),
            value: latency_s,
            requirement: "latency too long for the plant step",
        });
    }
    Ok(l as u64)
}

/// A sampled, delayed, held signal: samples at every `period`-th step, delivered `latency`
/// steps later through a preallocated ring buffer.
#[derive(Debug, Clone)]
pub(crate) struct Channel<T: Copy> {
    period: u64,
    latency: u64,
    ring: Vec<(u64, T)>,
    head: usize,
    len: usize,
    held: T,
}

impl<T: Copy> Channel<T> {
    /// A channel whose held value starts as `initial` (the value at step 0, as if the sensor
    /// had been sampling the resting system before).
    pub(crate) fn new(period: u64, latency: u64, initial: T) -> Self {
        // Samples in flight: at most latency / period + 1, plus one for the step's capture.
        let cap = usize::try_from(latency / period.max(1))
            .unwrap_or(usize::MAX / 2)
            .saturating_add(2);
        Self {
            period: period.max(1),
            latency,
            ring: vec![(0, initial); cap],
            head: 0,
            len: 0,
            held: initial,
        }
    }

    /// Whether the sensor samples at `step`.
    #[inline]
    pub(crate) fn due(&self, step: u64) -> bool {
        step.is_multiple_of(self.period)
    }

    /// Records a sample taken at `step`, then delivers everything due by `step`.
    #[inline]
    pub(crate) fn capture(&mut self, step: u64, value: T) {
        if self.latency == 0 {
            self.held = value;
            return;
        }
        if self.len == self.ring.len() {
            // Cannot happen with the capacity above; keep the newest samples if it did.
            self.held = self.ring[self.head].1;
            self.head = (self.head + 1) % self.ring.len();
            self.len -= 1;
        }
        let tail = (self.head + self.len) % self.ring.len();
        self.ring[tail] = (step, value);
        self.len += 1;
    }

    /// Delivers the samples whose latency has elapsed by `step`; returns whether the held
    /// value changed.
    #[inline]
    pub(crate) fn deliver(&mut self, step: u64) -> bool {
        let mut changed = false;
        while self.len > 0 {
            let (taken, value) = self.ring[self.head];
            if taken + self.latency > step {
                break;
            }
            self.held = value;
            self.head = (self.head + 1) % self.ring.len();
            self.len -= 1;
            changed = true;
        }
        changed
    }

    /// The value currently held at the output.
    #[inline]
    pub(crate) fn held(&self) -> &T {
        &self.held
    }

    pub(crate) fn period(&self) -> u64 {
        self.period
    }

    pub(crate) fn latency(&self) -> u64 {
        self.latency
    }
}

/// `std * N(0, 1)`, skipping the draw when `std == 0` (ideal sensors cost nothing).
#[inline]
pub(crate) fn noise<R: Rng + ?Sized>(rng: &mut R, std: f64) -> f64 {
    if std == 0.0 {
        0.0
    } else {
        let z: f64 = StandardNormal.sample(rng);
        std * z
    }
}

/// Validated encoder parameters for `N` joints.
#[derive(Debug, Clone, Copy)]
pub(crate) struct EncoderModel<const N: usize> {
    pub(crate) pos_std: f64,
    pub(crate) vel_std: f64,
    pub(crate) bias: SVector<f64, N>,
}

impl<const N: usize> EncoderModel<N> {
    pub(crate) fn new(c: &EncoderConfig) -> Result<Self> {
        non_negative(
            "sensors.encoders.position_noise_std_rad",
            c.position_noise_std_rad,
        )?;
        non_negative(
            "sensors.encoders.velocity_noise_std_rad_s",
            c.velocity_noise_std_rad_s,
        )?;
        let bias = match c.position_bias_rad.len() {
            0 => SVector::zeros(),
            n if n == N => {
                for (i, &b) in c.position_bias_rad.iter().enumerate() {
                    finite(&format!("sensors.encoders.position_bias_rad[{i}]"), b)?;
                }
                SVector::from_fn(|i, _| c.position_bias_rad[i])
            }
            n => {
                return Err(PlantError::WrongLength {
                    field: "sensors.encoders.position_bias_rad".into(),
                    expected: N,
                    got: n,
                });
            }
        };
        Ok(Self {
            pos_std: c.position_noise_std_rad,
            vel_std: c.velocity_noise_std_rad_s,
            bias,
        })
    }

    #[inline]
    pub(crate) fn measure<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        q: &SVector<f64, N>,
        qd: &SVector<f64, N>,
    ) -> (SVector<f64, N>, SVector<f64, N>) {
        let mut qm = q + self.bias;
        let mut qdm = *qd;
        if self.pos_std > 0.0 {
            for v in qm.iter_mut() {
                *v += noise(rng, self.pos_std);
            }
        }
        if self.vel_std > 0.0 {
            for v in qdm.iter_mut() {
                *v += noise(rng, self.vel_std);
            }
        }
        (qm, qdm)
    }
}

/// Checks the encoders' config but the bias length (which needs the robot's joint count).
pub(crate) fn validate_encoders(c: &EncoderConfig) -> Result<()> {
    non_negative(
        "sensors.encoders.position_noise_std_rad",
        c.position_noise_std_rad,
    )?;
    non_negative(
        "sensors.encoders.velocity_noise_std_rad_s",
        c.velocity_noise_std_rad_s,
    )?;
    for (i, &b) in c.position_bias_rad.iter().enumerate() {
        finite(&format!("sensors.encoders.position_bias_rad[{i}]"), b)?;
    }
    Ok(())
}

/// Checks the F/T config.
pub(crate) fn validate_force_torque(c: &ForceTorqueConfig) -> Result<()> {
    non_negative("sensors.force_torque.noise_std_n", c.noise_std_n)?;
    finite("sensors.force_torque.bias_n[0]", c.bias_n[0])?;
    finite("sensors.force_torque.bias_n[1]", c.bias_n[1])?;
    Ok(())
}

/// Checks the camera config.
pub(crate) fn validate_camera(c: &CameraConfig) -> Result<()> {
    non_negative("sensors.camera.noise_std_m", c.noise_std_m)?;
    for (i, &b) in c.bias_m.iter().enumerate() {
        finite(&format!("sensors.camera.bias_m[{i}]"), b)?;
    }
    positive("sensors.camera.rate_hz", c.rate_hz)?;
    non_negative(
        "sensors.camera.occlusion_distance_m",
        c.occlusion_distance_m,
    )?;
    if !(0.0..=1.0).contains(&c.dropout_probability) {
        return Err(PlantError::InvalidConfig {
            field: "sensors.camera.dropout_probability".into(),
            value: c.dropout_probability,
            requirement: "must be in [0, 1]",
        });
    }
    Ok(())
}

/// The camera's reading of true features: `X + bias + omega`, `omega ~ N(0, std^2 I)`.
#[inline]
pub(crate) fn camera_reading<R: Rng + ?Sized>(
    rng: &mut R,
    c: &CameraConfig,
    truth: &FeatureVector,
) -> FeatureVector {
    FeatureVector::from_fn(|i, _| truth[i] + c.bias_m[i] + noise(rng, c.noise_std_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn channel_delays_by_exactly_the_latency_and_holds_between_samples() {
        let mut ch = Channel::new(3, 7, -1.0);
        let mut out = Vec::new();
        for step in 0..40u64 {
            if ch.due(step) {
                ch.capture(step, step as f64);
            }
            ch.deliver(step);
            out.push(*ch.held());
        }
        for (step, &v) in out.iter().enumerate() {
            let step = step as i64;
            // The newest sample taken at a multiple of 3 no later than step - 7.
            let expected = if step < 7 {
                -1.0
            } else {
                (((step - 7) / 3) * 3) as f64
            };
            assert_eq!(v, expected, "step {step}");
        }
        assert_eq!((ch.period(), ch.latency()), (3, 7));
    }

    #[test]
    fn zero_latency_is_immediate() {
        let mut ch = Channel::new(1, 0, 0.0);
        ch.capture(5, 2.5);
        assert_eq!(*ch.held(), 2.5);
    }

    #[test]
    fn periods_and_latencies_round_to_steps() {
        assert_eq!(period_steps("r", None, 1e-5).unwrap(), 1);
        assert_eq!(period_steps("r", Some(1000.0), 1e-5).unwrap(), 100);
        assert!(period_steps("r", Some(1e6), 1e-5).is_err());
        assert!(period_steps("r", Some(0.0), 1e-5).is_err());
        assert_eq!(latency_steps("l", 0.033, 1e-5).unwrap(), 3300);
        assert!(latency_steps("l", -1.0, 1e-5).is_err());
    }

    #[test]
    fn encoder_bias_length_is_checked() {
        let c = EncoderConfig {
            position_bias_rad: vec![0.1, 0.2],
            ..EncoderConfig::default()
        };
        assert!(matches!(
            EncoderModel::<4>::new(&c),
            Err(PlantError::WrongLength {
                expected: 4,
                got: 2,
                ..
            })
        ));
        let c = EncoderConfig {
            position_noise_std_rad: -1.0,
            ..EncoderConfig::default()
        };
        assert!(EncoderModel::<4>::new(&c).is_err());
    }

    #[test]
    fn noise_statistics_match() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n {
            let x = noise(&mut rng, 0.05);
            s += x;
            s2 += x * x;
        }
        let mean = s / n as f64;
        let std = (s2 / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 4.0 * 0.05 / (n as f64).sqrt(), "{mean}");
        assert!((std - 0.05).abs() < 0.05 * 0.01, "{std}");
        assert_eq!(noise(&mut rng, 0.0), 0.0);
    }
}
