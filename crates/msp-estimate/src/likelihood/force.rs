//! The force likelihood (9): the measured force must lie in the friction cone about the
//! particle's wall normal.
//!
//! `theta` is the angle between `F_e` and the particle's inward normal of the wall the
//! measurement names; `theta_f = atan(mu)`. Inside the cone the likelihood is 1; outside it is
//! the *unnormalised* Gaussian `exp(-(theta - theta_f)^2 / (2 sigma_f^2))`, which equals 1 at
//! `theta = theta_f` (the brief's erratum for (9): a normalised density would jump there).
//!
//! For a seat ([`Contact::Seat`], the tip at the apex against both walls) the admissible forces
//! are the cone spanned by both walls' friction cones: its axis is the bisector of the two
//! inward normals and its half-angle is half the angle between them plus `theta_f`.

use msp_types::error::check_positive;
use msp_types::{Contact, FeatureBelief, FeatureVector};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::{Channel, Likelihood};
use crate::error::Result;
use crate::measurement::Measurement;
use crate::particle::ContactFrames;

/// Force-likelihood settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ForceConfig {
    /// Coulomb friction coefficient `mu` of tool on hole; `theta_f = atan(mu)`. Default 0.3.
    pub friction_mu: f64,
    /// `sigma_f` of (9), rad. Default 0.05 rad.
    pub sigma_f_rad: f64,
}

impl Default for ForceConfig {
    /// `friction_mu = 0.3`, `sigma_f = 0.05` rad (the direction noise of a 0.1 N force noise at
    /// a 2 N contact).
    fn default() -> Self {
        Self {
            friction_mu: 0.3,
            sigma_f_rad: 0.05,
        }
    }
}

impl ForceConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// `OutOfRange`/`NonFinite` naming `force.friction_mu` or `force.sigma_f_rad`.
    pub fn validate(&self) -> Result<()> {
        check_positive("force.friction_mu", self.friction_mu)?;
        check_positive("force.sigma_f_rad", self.sigma_f_rad)?;
        Ok(())
    }
}

/// `ln p(F_e | z)` of (9) from the angle `theta` to the cone axis, the cone half-angle
/// `theta_f` and `sigma_f`: 0 inside, `-(theta - theta_f)^2 / (2 sigma_f^2)` outside
/// (continuous at `theta_f`).
#[inline]
pub fn cone_log_likelihood(theta: f64, theta_f: f64, sigma_f: f64) -> f64 {
    if theta <= theta_f {
        0.0
    } else {
        let e = (theta - theta_f) / sigma_f;
        -0.5 * e * e
    }
}

/// The friction-cone force likelihood (9).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceCone {
    theta_f: f64,
    cos_theta_f: f64,
    sigma_f: f64,
    reading: Option<(Vector2<f64>, Contact)>,
}

impl ForceCone {
    /// From the settings.
    ///
    /// # Errors
    /// As [`ForceConfig::validate`].
    pub fn new(config: &ForceConfig) -> Result<Self> {
        config.validate()?;
        let theta_f = config.friction_mu.atan();
        Ok(Self {
            theta_f,
            cos_theta_f: theta_f.cos(),
            sigma_f: config.sigma_f_rad,
            reading: None,
        })
    }

    /// The friction-cone half-angle `theta_f = atan(mu)`, rad.
    pub fn theta_f(&self) -> f64 {
        self.theta_f
    }

    /// `ln p(F_e | z)` for a given unit force direction and contact.
    #[inline]
    pub fn log_likelihood_at(
        &self,
        z: &FeatureVector,
        force_dir: &Vector2<f64>,
        contact: Contact,
    ) -> f64 {
        self.log_likelihood_frames(&ContactFrames::of(z, contact), force_dir)
    }

    /// As [`log_likelihood_at`](Self::log_likelihood_at) on precomputed wall frames.
    #[inline]
    pub fn log_likelihood_frames(&self, frames: &ContactFrames, force_dir: &Vector2<f64>) -> f64 {
        match frames {
            ContactFrames::Wall(f) => {
                let cos = force_dir.dot(&f.normal);
                // Inside the cone without any trigonometry (NaN falls through to the slow path).
                if cos >= self.cos_theta_f {
                    return 0.0;
                }
                cone_log_likelihood(cos.clamp(-1.0, 1.0).acos(), self.theta_f, self.sigma_f)
            }
            ContactFrames::Seat(ab, cb) => {
                let axis = (ab.normal + cb.normal).normalize();
                let half = ab.normal.dot(&axis).clamp(-1.0, 1.0).acos() + self.theta_f;
                let theta = force_dir.dot(&axis).clamp(-1.0, 1.0).acos();
                cone_log_likelihood(theta, half, self.sigma_f)
            }
        }
    }

    /// The prepared reading `(unit force direction, contact)`, if any.
    pub fn reading(&self) -> Option<(Vector2<f64>, Contact)> {
        self.reading
    }

    /// `cos theta_f`: a wall's force term is 0 when the cosine between the force and the
    /// inward normal is at least this.
    pub(crate) fn cos_theta_f(&self) -> f64 {
        self.cos_theta_f
    }

    /// A wall's force term for a cosine `cos` below [`ForceCone::cos_theta_f`] (or NaN), as
    /// [`ForceCone::log_likelihood_frames`] computes it there.
    #[inline]
    pub(crate) fn outside_wall_cone(&self, cos: f64) -> f64 {
        cone_log_likelihood(cos.clamp(-1.0, 1.0).acos(), self.theta_f, self.sigma_f)
    }
}

impl Likelihood for ForceCone {
    fn channel(&self) -> Channel {
        Channel::Touch
    }

    fn prepare(&mut self, m: &Measurement, _prior: &FeatureBelief) -> bool {
        let norm = m.force.norm();
        self.reading = match m.contact {
            Some(c) if norm > 0.0 && norm.is_finite() => Some((m.force / norm, c)),
            _ => None,
        };
        self.reading.is_some()
    }

    #[inline]
    fn log_likelihood(&self, z: &FeatureVector) -> f64 {
        match &self.reading {
            Some((f, c)) => self.log_likelihood_at(z, f, *c),
            None => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msp_types::{HoleFeatures, Wall};
    use nalgebra::Rotation2;

    fn hole() -> HoleFeatures {
        HoleFeatures::symmetric(Vector2::new(0.08, 0.0), 0.1244, 0.08).unwrap()
    }

    #[test]
    fn inside_the_cone_scores_one_and_outside_falls_continuously() {
        let t = hole();
        let z = t.to_vector();
        let cone = ForceCone::new(&ForceConfig::default()).unwrap();
        let theta_f = 0.3f64.atan();
        assert!((cone.theta_f() - theta_f).abs() < 1e-15);
        for wall in [Wall::Ab, Wall::Cb] {
            let n = t.inward_normal(wall);
            let c = Contact::Wall(wall);
            for tilt in [-0.999 * theta_f, -0.5 * theta_f, 0.0, 0.1, 0.999 * theta_f] {
                let f = Rotation2::new(tilt) * n;
                assert_eq!(cone.log_likelihood_at(&z, &f, c), 0.0, "{tilt}");
            }
            // Just past the edge: still about 1; then strictly falling.
            let mut last = 0.0;
            for excess in [1e-9, 1e-3, 0.02, 0.05, 0.1, 0.3, 1.0] {
                for sign in [1.0, -1.0] {
                    let f = Rotation2::new(sign * (theta_f + excess)) * n;
                    let l = cone.log_likelihood_at(&z, &f, c);
                    let expected = -0.5 * (excess / 0.05f64).powi(2);
                    assert!(
                        (l - expected).abs() < 1e-6 * (1.0 + expected.abs()),
                        "{l} {expected}"
                    );
                    if sign > 0.0 {
                        assert!(l < last || excess == 1e-9);
                        last = l;
                    }
                }
            }
            assert!(cone.log_likelihood_at(&z, &(Rotation2::new(theta_f + 1e-9) * n), c) > -1e-12);
        }
        // The scalar form is continuous at theta_f and 1 inside.
        assert_eq!(cone_log_likelihood(0.1, 0.29, 0.05), 0.0);
        assert_eq!(cone_log_likelihood(0.29, 0.29, 0.05), 0.0);
        assert!(cone_log_likelihood(0.29 + 1e-12, 0.29, 0.05) > -1e-18);
    }

    #[test]
    fn a_wrong_wall_or_direction_is_unlikely() {
        let t = hole();
        let z = t.to_vector();
        let cone = ForceCone::new(&ForceConfig::default()).unwrap();
        let f_ab = t.inward_normal(Wall::Ab);
        assert!(cone.log_likelihood_at(&z, &f_ab, Contact::Wall(Wall::Cb)) < -100.0);
        assert!(cone.log_likelihood_at(&z, &(-f_ab), Contact::Wall(Wall::Ab)) < -100.0);
        // A particle whose wall is tilted by more than the cone rejects the same force.
        let tilted = HoleFeatures::from_shape(*t.b(), 0.1244 + 0.5, 0.08, 0.1244, 0.08)
            .unwrap()
            .to_vector();
        assert!(cone.log_likelihood_at(&tilted, &f_ab, Contact::Wall(Wall::Ab)) < -5.0);
    }

    #[test]
    fn seat_cone_spans_both_walls() {
        let t = hole();
        let z = t.to_vector();
        let cone = ForceCone::new(&ForceConfig::default()).unwrap();
        // Straight back out of the hole, and along either wall normal: inside.
        for f in [
            Vector2::new(-1.0, 0.0),
            t.inward_normal(Wall::Ab),
            t.inward_normal(Wall::Cb),
        ] {
            assert_eq!(cone.log_likelihood_at(&z, &f, Contact::Seat), 0.0);
        }
        // Pushing the tool deeper into the hole is impossible for a seat.
        assert!(cone.log_likelihood_at(&z, &Vector2::new(1.0, 0.0), Contact::Seat) < -100.0);
    }

    #[test]
    fn prepare_needs_a_contact_and_config_is_validated() {
        let t = hole();
        let prior = FeatureBelief::diagonal(t.to_vector(), FeatureVector::repeat(1e-3)).unwrap();
        let mut cone = ForceCone::new(&ForceConfig::default()).unwrap();
        let mut m = Measurement::from_vision(Vector2::zeros(), t.to_vector());
        assert!(!cone.prepare(&m, &prior));
        m.contact = Some(Contact::Wall(Wall::Ab));
        m.force = t.inward_normal(Wall::Ab) * 5.0;
        assert!(cone.prepare(&m, &prior));
        assert_eq!(cone.log_likelihood(&z_of(&t)), 0.0);
        for (cfg, field) in [
            (
                ForceConfig {
                    friction_mu: 0.0,
                    ..ForceConfig::default()
                },
                "force.friction_mu",
            ),
            (
                ForceConfig {
                    sigma_f_rad: f64::NAN,
                    ..ForceConfig::default()
                },
                "force.sigma_f_rad",
            ),
        ] {
            assert!(
                ForceCone::new(&cfg)
                    .unwrap_err()
                    .to_string()
                    .contains(field)
            );
        }
    }

    fn z_of(t: &HoleFeatures) -> FeatureVector {
        t.to_vector()
    }
}
