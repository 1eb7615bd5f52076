//! What one exploration tells the estimator: the end position `X_end` (3.1.3), the measured
//! force `F_e` (3.1.4) with the contact the classifier read from it (7)-(8), and the camera's
//! feature estimate `X_e,vision` (3.1.5) when there is one.

use msp_types::error::{check_all_finite, check_positive};
use msp_types::{Contact, FeatureCovariance, FeatureVector, SensorFrame, Vision, WallClassifier};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use crate::error::Result;

/// One exploration's measurement (a contact episode, or a camera frame while the camera sees).
///
/// Raw data with public fields, like [`SensorFrame`]: [`Measurement::validate`] checks it, and
/// [`crate::Estimator::update`] calls that first.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Tool-end position `X_end`, m (axis 0 depth, axis 1 lateral).
    pub x_end: Vector2<f64>,
    /// Measured contact force `F_e` on the tool (the environment's reaction), N.
    pub force: Vector2<f64>,
    /// The contact the [`WallClassifier`] read from `force` (`None`: no contact).
    pub contact: Option<Contact>,
    /// The camera's feature estimate `X_e,vision` as `[A1, A2, B1, B2, C1, C2]`, m, when a
    /// frame arrived. Whether it counts is decided by (10): only while `d_r > d_v`.
    pub vision: Option<FeatureVector>,
    /// The covariance of `vision`'s error, m^2, when the camera reported one (the vision
    /// likelihood's `Sigma` of (10) then comes from the image).
    #[serde(default)]
    pub vision_covariance: Option<FeatureCovariance>,
}

impl Measurement {
    /// A contact measurement: the wall is read from `force` by `classifier` (so it comes from
    /// the measurement, never from ground truth).
    ///
    /// # Errors
    /// `NonFinite` naming `measurement.x_end[i]` or `force[i]`.
    pub fn from_contact(
        x_end: Vector2<f64>,
        force: Vector2<f64>,
        classifier: &WallClassifier,
    ) -> Result<Self> {
        check_all_finite("measurement.x_end", x_end.iter())?;
        let contact = classifier.classify(&force)?;
        Ok(Self {
            x_end,
            force,
            contact,
            vision: None,
            vision_covariance: None,
        })
    }

    /// A camera frame without contact (features alone).
    pub fn from_vision(x_end: Vector2<f64>, features: FeatureVector) -> Self {
        Self {
            x_end,
            force: Vector2::zeros(),
            contact: None,
            vision: Some(features),
            vision_covariance: None,
        }
    }

    /// A camera reading without contact: its features, and its covariance when it has one.
    pub fn from_reading(x_end: Vector2<f64>, reading: &Vision) -> Self {
        Self {
            vision_covariance: reading.covariance,
            ..Self::from_vision(x_end, reading.features)
        }
    }

    /// The measurement carried by a planar sensor frame (its contact is the classifier's
    /// reading already stored in the frame).
    ///
    /// # Errors
    /// As [`SensorFrame::validate`].
    pub fn from_frame<const N: usize>(frame: &SensorFrame<N, 2>) -> Result<Self> {
        frame.validate()?;
        Ok(Self {
            x_end: frame.x_end,
            force: frame.f_e,
            contact: frame.contact,
            vision: frame.vision.map(|v| v.features),
            vision_covariance: frame.vision.and_then(|v| v.covariance),
        })
    }

    /// Checks that every value is finite and that a contact carries a non-zero force (the
    /// force cone of (9) needs its direction).
    ///
    /// # Errors
    /// `NonFinite` naming `measurement.x_end[i]`, `measurement.force[i]` or
    /// `measurement.vision[i]`; `OutOfRange` naming `measurement.force` for a zero force with
    /// a contact; `NonFinite` or `NotPositiveDefinite` naming `measurement.vision_covariance`
    /// when the camera's covariance is not one.
    pub fn validate(&self) -> Result<()> {
        check_all_finite("measurement.x_end", self.x_end.iter())?;
        check_all_finite("measurement.force", self.force.iter())?;
        if let Some(v) = &self.vision {
            check_all_finite("measurement.vision", v.iter())?;
        }
        if let Some(c) = &self.vision_covariance {
            msp_types::check_covariance("measurement.vision_covariance", c)?;
        }
        if self.contact.is_some() {
            check_positive("measurement.force", self.force.norm())?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msp_types::Wall;

    #[test]
    fn constructors_and_validation() {
        let c = WallClassifier::default();
        let m = Measurement::from_contact(Vector2::new(0.05, 0.004), Vector2::new(-1.0, -4.0), &c)
            .unwrap();
        assert_eq!(m.contact, Some(Contact::Wall(Wall::Ab)));
        assert!(m.validate().is_ok());
        let e =
            Measurement::from_contact(Vector2::new(f64::NAN, 0.0), Vector2::new(-1.0, -4.0), &c)
                .unwrap_err();
        assert!(e.to_string().contains("measurement.x_end[0]"), "{e}");
        let e = Measurement::from_contact(Vector2::zeros(), Vector2::new(-1.0, f64::INFINITY), &c)
            .unwrap_err();
        assert!(e.to_string().contains("force[1]"), "{e}");
        let mut bad = m;
        bad.force = Vector2::zeros();
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .contains("measurement.force")
        );
        let mut v = Measurement::from_vision(Vector2::zeros(), FeatureVector::zeros());
        assert!(v.validate().is_ok());
        v.vision = Some(FeatureVector::repeat(f64::NAN));
        assert!(
            v.validate()
                .unwrap_err()
                .to_string()
                .contains("measurement.vision[0]")
        );
        let mut f = SensorFrame::<4, 2>::zeroed(0.0);
        f.x_end = Vector2::new(0.01, 0.0);
        let m = Measurement::from_frame(&f).unwrap();
        assert_eq!(m.contact, None);
        assert_eq!(m.x_end, f.x_end);
        f.f_e[0] = f64::NAN;
        assert!(Measurement::from_frame(&f).is_err());
    }

    #[test]
    fn a_reading_brings_its_covariance_and_a_bad_one_is_named() {
        let features = FeatureVector::repeat(0.01);
        let sigma = FeatureCovariance::from_diagonal_element(1e-8);
        let reading = Vision::new(0.2, features).with_covariance(sigma);
        let m = Measurement::from_reading(Vector2::new(-0.1, 0.0), &reading);
        assert_eq!(m.vision, Some(features));
        assert_eq!(m.vision_covariance, Some(sigma));
        assert!(m.validate().is_ok());
        let mut f = SensorFrame::<4, 2>::zeroed(0.3);
        f.vision = Some(reading);
        assert_eq!(
            Measurement::from_frame(&f).unwrap().vision_covariance,
            Some(sigma)
        );
        let plain = Measurement::from_reading(Vector2::zeros(), &Vision::new(0.2, features));
        assert_eq!(plain.vision_covariance, None);
        let mut bad = m;
        bad.vision_covariance = Some(-sigma);
        let e = bad.validate().unwrap_err();
        assert!(
            e.to_string().contains("measurement.vision_covariance"),
            "{e}"
        );
        bad.vision_covariance = Some(FeatureCovariance::repeat(f64::INFINITY));
        let e = bad.validate().unwrap_err();
        assert!(
            e.to_string().contains("measurement.vision_covariance[0]"),
            "{e}"
        );
    }
}
