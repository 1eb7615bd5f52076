//! The vision likelihood (10): the camera's feature estimate `X_e,vision` against the particle.
//!
//! While the camera sees the hole (`d_r > d_v`, with `d_r` the distance from the tool end to
//! the prior's target `B` -- "the target position of the uncertain object at the previous
//! moment"), the likelihood is the *unnormalised* Gaussian
//! `exp(-(z - X_e,vision)^T Sigma^-1 (z - X_e,vision) / 2)` (at most 1, the brief's reading of
//! (10)). `Sigma` is the image's: the covariance a depth camera's feature fit reports with its
//! reading ([`msp_types::Vision::covariance`]), so a frame that saw the hole badly counts for
//! less, and such a reading counts at any `d_r` (the fit answers occlusion itself). A reading
//! without one (a camera that reports features alone), or [`VisionSigma::Constant`] (the
//! paper's reading: one `sigma_v` for every coordinate and frame), takes
//! `Sigma = sigma_v^2 I` and the distance rule. When occluded or without a camera frame the
//! model has no reading: (11) as written then uses a vision term of 0, the Bayesian product a
//! factor of 1 ([`crate::Integration`]).

use msp_types::error::check_positive;
use msp_types::{FeatureBelief, FeatureCovariance, FeatureVector};
use serde::{Deserialize, Serialize};

use super::{Channel, Likelihood};
use crate::error::Result;
use crate::measurement::Measurement;
use crate::particle;

/// Where the vision likelihood's `Sigma` of (10) comes from, and with it who says the camera
/// is occluded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum VisionSigma {
    /// The reading's own covariance when it carries one (a depth camera's fit; the
    /// default). Such a reading is the fit's own answer to occlusion too (an image whose hole
    /// the tool hides gives no features), so it counts whatever `d_r`; a reading without a
    /// covariance takes `sigma_v^2 I` and the distance rule `d_r > d_v`.
    #[default]
    Image,
    /// The paper's (10) for every reading: `sigma_v^2 I`, and `d_r > d_v`.
    Constant,
}

/// Vision-likelihood settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VisionConfig {
    /// `sigma_v` of (10): the standard deviation of each reported coordinate, m, for a reading
    /// without a covariance (or every reading, with [`VisionSigma::Constant`]). Default 2 mm
    /// (a depth camera of the Kinect 2 class at about 1 m; the paper gives no value).
    pub sigma_v_m: f64,
    /// `d_v`: the smallest tool-to-target distance at which the camera is not occluded, m.
    /// Default 0.1 m (the paper gives no value).
    pub d_v_m: f64,
    /// Where `Sigma` comes from (default [`VisionSigma::Image`]).
    pub sigma: VisionSigma,
    /// With the Bayesian product, a camera reading that carries its own `Sigma` (and no
    /// contact) updates the belief in closed form ([`crate::conjugate`]) instead of through
    /// weighted particles (default true; false weights particles by it, as every other term).
    pub exact_update: bool,
    /// The exact update's outlier gate: a reading more than this many standard deviations
    /// from the predicted belief (its Mahalanobis distance under `P + Sigma`) is rejected and
    /// the prior kept. Default 6 (a chi-square of 36 on 6 degrees of freedom: one reading in
    /// about 360 000 of a calibrated camera).
    pub gate_sigmas: f64,
    /// After this many readings rejected in a row, the next is taken with the prior widened
    /// to put it at the gate ([`crate::conjugate::Gate::Widen`]): a camera that keeps
    /// contradicting the belief says the belief is wrong. Default 3 (0.1 s of a 30 Hz
    /// camera).
    pub gate_patience: u32,
}

impl Default for VisionConfig {
    /// `sigma_v = 2 mm`, `d_v = 0.1 m`, `Sigma` from the image, updated exactly.
    fn default() -> Self {
        Self {
            sigma_v_m: 2e-3,
            d_v_m: 0.1,
            sigma: VisionSigma::Image,
            exact_update: true,
            gate_sigmas: 6.0,
            gate_patience: 3,
        }
    }
}

impl VisionConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// `OutOfRange`/`NonFinite` naming `vision.sigma_v_m`, `vision.d_v_m` or
    /// `vision.gate_sigmas`.
    pub fn validate(&self) -> Result<()> {
        check_positive("vision.sigma_v_m", self.sigma_v_m)?;
        check_positive("vision.d_v_m", self.d_v_m)?;
        check_positive("vision.gate_sigmas", self.gate_sigmas)?;
        Ok(())
    }
}

/// The vision likelihood (10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VisionLikelihood {
    inv_two_var: f64,
    d_v: f64,
    sigma: VisionSigma,
    reading: Option<FeatureVector>,
    /// The reading's own `Sigma`, when it is used, with `W = L^-1 / sqrt(2)` for
    /// `Sigma = L L^T` (lower triangular): the log-likelihood is then `-|W (z - v)|^2`.
    image: Option<ImageSigma>,
}

/// A reading's own `Sigma` and its whitening.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ImageSigma {
    sigma: FeatureCovariance,
    whiten: FeatureCovariance,
}

impl VisionLikelihood {
    /// From the settings.
    ///
    /// # Errors
    /// As [`VisionConfig::validate`].
    pub fn new(config: &VisionConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            inv_two_var: 0.5 / (config.sigma_v_m * config.sigma_v_m),
            d_v: config.d_v_m,
            sigma: config.sigma,
            reading: None,
            image: None,
        })
    }

    /// Whether the camera sees at tool-to-target distance `d_r` (m): `d_r > d_v`.
    pub fn visible(&self, d_r: f64) -> bool {
        d_r > self.d_v
    }

    /// `p(X_e,vision | z)` of (10) for a given camera estimate (with `Sigma = sigma_v^2 I`) and
    /// distance `d_r`: the unnormalised Gaussian while visible, exactly 0 when occluded.
    pub fn likelihood_at(&self, z: &FeatureVector, vision: &FeatureVector, d_r: f64) -> f64 {
        if self.visible(d_r) {
            (-(z - vision).norm_squared() * self.inv_two_var).exp()
        } else {
            0.0
        }
    }

    /// Whether the prepared reading's `Sigma` is its own covariance (not `sigma_v^2 I`).
    pub fn uses_image_sigma(&self) -> bool {
        self.image_reading().is_some()
    }

    /// The prepared reading and its own `Sigma`, when it counts and `Sigma` is the image's.
    pub fn image_reading(&self) -> Option<(&FeatureVector, &FeatureCovariance)> {
        match (&self.reading, &self.image) {
            (Some(v), Some(image)) => Some((v, &image.sigma)),
            _ => None,
        }
    }
}

/// `L^-1 / sqrt(2)` for `Sigma = L L^T`, or `None` when `Sigma` has no Cholesky factor.
fn whitening(sigma: &FeatureCovariance) -> Option<FeatureCovariance> {
    let l = sigma.cholesky()?.l();
    let mut w = FeatureCovariance::identity() * std::f64::consts::FRAC_1_SQRT_2;
    // Forward substitution column by column: L W = I / sqrt(2).
    if !l.solve_lower_triangular_mut(&mut w) {
        return None;
    }
    Some(w)
}

impl Likelihood for VisionLikelihood {
    fn channel(&self) -> Channel {
        Channel::Vision
    }

    fn prepare(&mut self, m: &Measurement, prior: &FeatureBelief) -> bool {
        let d_r = (m.x_end - particle::b(prior.mean())).norm();
        // The image's Sigma, symmetrised as it was validated.
        let image = match (self.sigma, &m.vision_covariance) {
            (VisionSigma::Image, Some(c)) => {
                let sigma = (c + c.transpose()) * 0.5;
                whitening(&sigma).map(|whiten| ImageSigma { sigma, whiten })
            }
            _ => None,
        };
        // A reading with its own Sigma comes from a fit of the image, which answers occlusion
        // itself (no features when the tool hides the hole): the distance rule is the feature
        // camera's model of it. With a contact the rule stands (the particles would have to
        // carry a likelihood far sharper than the touch's).
        let own_answer = image.is_some() && m.contact.is_none();
        self.reading = m.vision.filter(|_| own_answer || self.visible(d_r));
        self.image = image.filter(|_| self.reading.is_some());
        self.reading.is_some()
    }

    #[inline]
    fn log_likelihood(&self, z: &FeatureVector) -> f64 {
        match (&self.reading, &self.image) {
            (Some(v), Some(ImageSigma { whiten: w, .. })) => {
                // W is lower triangular: only its 21 entries on and below the diagonal count.
                let d = z - v;
                let mut sum = 0.0;
                for i in 0..6 {
                    let mut e = 0.0;
                    for j in 0..=i {
                        e += w[(i, j)] * d[j];
                    }
                    sum += e * e;
                }
                -sum
            }
            (Some(v), None) => -(z - v).norm_squared() * self.inv_two_var,
            (None, _) => f64::NEG_INFINITY,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn scores_one_at_the_camera_estimate_and_zero_when_occluded() {
        let l = VisionLikelihood::new(&VisionConfig::default()).unwrap();
        let v = FeatureVector::new(0.0, 0.01, 0.08, 0.0, 0.0, -0.01);
        assert_eq!(l.likelihood_at(&v, &v, 0.5), 1.0);
        let off = v + FeatureVector::repeat(1e-3);
        let p = l.likelihood_at(&off, &v, 0.5);
        assert!((p - (-6.0f64 * 1e-6 / (2.0 * 4e-6)).exp()).abs() < 1e-12);
        assert!(p < 1.0 && p > 0.0);
        // Occluded: exactly zero, however good the particle.
        assert_eq!(l.likelihood_at(&v, &v, 0.1), 0.0);
        assert_eq!(l.likelihood_at(&v, &v, 0.05), 0.0);
    }

    #[test]
    fn prepare_uses_the_distance_to_the_prior_target() {
        let v = FeatureVector::new(0.0, 0.01, 0.08, 0.0, 0.0, -0.01);
        let prior = FeatureBelief::diagonal(v, FeatureVector::repeat(1e-3)).unwrap();
        let mut l = VisionLikelihood::new(&VisionConfig::default()).unwrap();
        assert_eq!(l.channel(), Channel::Vision);
        // Far from B = (0.08, 0): visible.
        let far = Measurement::from_vision(Vector2::new(-0.2, 0.0), v);
        assert!(l.prepare(&far, &prior));
        assert_eq!(l.log_likelihood(&v), 0.0);
        // Near B: occluded, no reading.
        let near = Measurement::from_vision(Vector2::new(0.03, 0.0), v);
        assert!(!l.prepare(&near, &prior));
        assert_eq!(l.log_likelihood(&v), f64::NEG_INFINITY);
        let mut none = far;
        none.vision = None;
        assert!(!l.prepare(&none, &prior));
        let bad = VisionConfig {
            d_v_m: -1.0,
            ..VisionConfig::default()
        };
        assert!(
            VisionLikelihood::new(&bad)
                .unwrap_err()
                .to_string()
                .contains("vision.d_v_m")
        );
    }

    /// The image's `Sigma` against the closed form `-(d^T Sigma^-1 d) / 2` (an independent
    /// inverse), and the constant `sigma_v` when the reading has none or the config says so.
    #[test]
    fn the_image_sigma_is_the_mahalanobis_distance() {
        let v = FeatureVector::new(0.0, 0.01, 0.08, 0.0, 0.0, -0.01);
        let prior = FeatureBelief::diagonal(v, FeatureVector::repeat(1e-3)).unwrap();
        // A correlated covariance: B sure along the axis, the corners less sure, A and C
        // correlated laterally (a rim fit).
        let mut sigma = FeatureCovariance::from_diagonal(&FeatureVector::new(
            4e-7, 9e-8, 1e-8, 2.5e-7, 4e-7, 9e-8,
        ));
        sigma[(1, 5)] = 5e-8;
        sigma[(5, 1)] = 5e-8;
        sigma[(0, 2)] = -1e-8;
        sigma[(2, 0)] = -1e-8;
        let mut m = Measurement::from_vision(nalgebra::Vector2::new(-0.2, 0.0), v);
        m.vision_covariance = Some(sigma);
        let mut l = VisionLikelihood::new(&VisionConfig::default()).unwrap();
        assert!(l.prepare(&m, &prior));
        assert!(l.uses_image_sigma());
        let p = sigma.try_inverse().unwrap();
        for d in [
            FeatureVector::new(1e-3, 0.0, 0.0, 0.0, 0.0, 0.0),
            FeatureVector::new(0.0, -2e-4, 1e-4, 3e-4, 0.0, 5e-4),
            FeatureVector::repeat(-7e-4),
        ] {
            let expected = -0.5 * (d.transpose() * p * d)[0];
            let got = l.log_likelihood(&(v + d));
            assert!(
                (got - expected).abs() <= 1e-9 * expected.abs(),
                "{got} {expected}"
            );
        }
        assert_eq!(l.log_likelihood(&v), 0.0);

        // The paper's constant sigma_v ignores the covariance.
        let constant = VisionConfig {
            sigma: VisionSigma::Constant,
            ..VisionConfig::default()
        };
        let mut c = VisionLikelihood::new(&constant).unwrap();
        assert!(c.prepare(&m, &prior));
        assert!(!c.uses_image_sigma());
        let d = FeatureVector::repeat(1e-3);
        assert!((c.log_likelihood(&(v + d)) + 6e-6 / 8e-6).abs() < 1e-12);
        // A reading without a covariance takes sigma_v too.
        m.vision_covariance = None;
        assert!(l.prepare(&m, &prior));
        assert!(!l.uses_image_sigma());
        assert!((l.log_likelihood(&(v + d)) + 6e-6 / 8e-6).abs() < 1e-12);
        // Within d_v: a reading with its own Sigma still counts (its fit answered occlusion);
        // without one, or with the paper's constant sigma_v, it does not.
        m.vision_covariance = Some(sigma);
        m.x_end = nalgebra::Vector2::new(0.05, 0.0);
        assert!(l.prepare(&m, &prior));
        assert!(l.uses_image_sigma());
        assert!(!c.prepare(&m, &prior));
        assert_eq!(c.log_likelihood(&v), f64::NEG_INFINITY);
        // With a contact the distance rule stands even for such a reading.
        let mut touching = m;
        touching.contact = Some(msp_types::Contact::Seat);
        touching.force = nalgebra::Vector2::new(-5.0, 0.0);
        assert!(!l.prepare(&touching, &prior));
        // A covariance with no Cholesky factor: sigma_v and the distance rule.
        let mut singular = m;
        singular.vision_covariance = Some(FeatureCovariance::zeros());
        assert!(!l.prepare(&singular, &prior));
        singular.x_end = nalgebra::Vector2::new(-0.2, 0.0);
        assert!(l.prepare(&singular, &prior));
        assert!(!l.uses_image_sigma());
        m.vision_covariance = None;
        assert!(!l.prepare(&m, &prior));
        assert!(!l.uses_image_sigma());
        assert_eq!(l.log_likelihood(&v), f64::NEG_INFINITY);
    }

    #[test]
    fn the_sigma_source_reads_from_config_files() {
        let c: VisionConfig = serde_json::from_str(r#"{"sigma": "constant"}"#).unwrap();
        assert_eq!(c.sigma, VisionSigma::Constant);
        let c: VisionConfig = serde_json::from_str("{}").unwrap();
        assert_eq!(c.sigma, VisionSigma::Image);
        assert!(serde_json::from_str::<VisionConfig>(r#"{"sigma": "exact"}"#).is_err());
    }
}
