//! What the sensors report each control step.

use nalgebra::SVector;
use serde::{Deserialize, Serialize};

use crate::contact::Contact;
use crate::error::{Result, check_all_finite, check_finite};
use crate::triangle::{FeatureCovariance, FeatureVector};

/// A depth-camera reading: the hole features as the camera sees them, `X_e,vision` of (2)
/// (true features plus the error `omega_e`), as a raw 6-vector `[A1, A2, B1, B2, C1, C2]`,
/// with the covariance of `omega_e` when the camera's feature extraction reports one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vision {
    /// Time the image was taken, s (earlier than the frame's time by the camera latency).
    pub t_capture: f64,
    /// The features the camera estimates.
    pub features: FeatureVector,
    /// The covariance of `features`' error, m^2, as the image's fit gives it (the vision
    /// likelihood's `Sigma` of (10) then comes from the image); `None` when the camera
    /// reports features alone.
    #[serde(default)]
    pub covariance: Option<FeatureCovariance>,
}

impl Vision {
    /// A reading of features alone (no covariance).
    pub fn new(t_capture: f64, features: FeatureVector) -> Self {
        Self {
            t_capture,
            features,
            covariance: None,
        }
    }

    /// The same reading with the covariance of its features' error, m^2.
    pub fn with_covariance(self, covariance: FeatureCovariance) -> Self {
        Self {
            covariance: Some(covariance),
            ..self
        }
    }
}

/// One sample of every sensor, as a controller receives it: `N` joints, task dimension `D`.
///
/// A frame is raw measurement: its fields are public and it may carry NaN or infinite values
/// from a faulty sensor. Consumers call [`SensorFrame::validate`] before using it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SensorFrame<const N: usize, const D: usize> {
    /// Time, s.
    pub t: f64,
    /// Joint positions from the encoders, rad.
    pub q: SVector<f64, N>,
    /// Joint velocities, rad/s.
    pub qd: SVector<f64, N>,
    /// Tool-end position `X_end` (from the encoders through forward kinematics), m.
    pub x_end: SVector<f64, D>,
    /// Tool-end velocity, m/s.
    pub xd_end: SVector<f64, D>,
    /// Measured contact force `F_e` on the tool (the environment's reaction), N.
    pub f_e: SVector<f64, D>,
    /// When `f_e` was measured, s (its sample's capture time, on the clock of `t`): a reading
    /// that stops advancing is a stalled stream, one too old a latency beyond the force loop's.
    pub t_force: f64,
    /// What the force says the tool touches, from [`crate::WallClassifier`] applied to `f_e`.
    pub contact: Option<Contact>,
    /// The latest camera reading, when the camera sees the hole (`d_r > d_v`).
    pub vision: Option<Vision>,
}

impl<const N: usize, const D: usize> SensorFrame<N, D> {
    /// A frame at rest at the origin with no contact and no vision (a starting point for
    /// building frames field by field).
    pub fn zeroed(t: f64) -> Self {
        Self {
            t,
            q: SVector::zeros(),
            qd: SVector::zeros(),
            x_end: SVector::zeros(),
            xd_end: SVector::zeros(),
            f_e: SVector::zeros(),
            t_force: t,
            contact: None,
            vision: None,
        }
    }

    /// Checks that every reading is finite. Whether a camera's covariance is a covariance
    /// (symmetric positive definite, [`crate::check_covariance`]) is its consumers' to judge,
    /// once per reading: a safety layer drops the reading, an estimator names it.
    ///
    /// # Errors
    /// [`crate::Error::NonFinite`] naming the first offending field, e.g. `frame.f_e[1]` or
    /// `frame.vision.covariance[14]`.
    pub fn validate(&self) -> Result<()> {
        check_finite("frame.t", self.t)?;
        check_all_finite("frame.q", self.q.iter())?;
        check_all_finite("frame.qd", self.qd.iter())?;
        check_all_finite("frame.x_end", self.x_end.iter())?;
        check_all_finite("frame.xd_end", self.xd_end.iter())?;
        check_all_finite("frame.f_e", self.f_e.iter())?;
        check_finite("frame.t_force", self.t_force)?;
        if let Some(v) = &self.vision {
            check_finite("frame.vision.t_capture", v.t_capture)?;
            check_all_finite("frame.vision.features", v.features.iter())?;
            if let Some(c) = &v.covariance {
                check_all_finite("frame.vision.covariance", c.iter())?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Error;

    #[test]
    fn validate_names_the_bad_field() {
        let mut f = SensorFrame::<4, 2>::zeroed(0.1);
        assert!(f.validate().is_ok());
        f.f_e[1] = f64::NAN;
        let e = f.validate().unwrap_err();
        assert!(
            matches!(e, Error::NonFinite { ref field, .. } if field == "frame.f_e[1]"),
            "{e}"
        );
        f.f_e[1] = 0.0;
        f.vision = Some(Vision::new(0.0, FeatureVector::repeat(f64::INFINITY)));
        let e = f.validate().unwrap_err();
        assert!(
            matches!(e, Error::NonFinite { ref field, .. } if field == "frame.vision.features[0]")
        );
        f.vision = Some(Vision::new(f64::NAN, FeatureVector::zeros()));
        let e = f.validate().unwrap_err();
        assert!(
            matches!(e, Error::NonFinite { ref field, .. } if field == "frame.vision.t_capture")
        );
        // A camera's covariance: finite is the frame's check; an indefinite one is raw data
        // its consumers judge (the frame stays valid).
        let seen = Vision::new(0.0, FeatureVector::zeros());
        f.vision = Some(seen.with_covariance(FeatureCovariance::identity() * 1e-8));
        assert!(f.validate().is_ok());
        let mut c = FeatureCovariance::identity() * 1e-8;
        c[(2, 2)] = -1e-8;
        f.vision = Some(seen.with_covariance(c));
        assert!(f.validate().is_ok());
        assert!(matches!(
            crate::check_covariance("frame.vision.covariance", &c),
            Err(Error::NotPositiveDefinite { .. })
        ));
        c[(2, 2)] = f64::NAN;
        f.vision = Some(seen.with_covariance(c));
        let e = f.validate().unwrap_err();
        assert!(
            matches!(e, Error::NonFinite { ref field, .. } if field == "frame.vision.covariance[14]"),
            "{e}"
        );
        c[(2, 2)] = 1e-8;
        c[(0, 1)] = 5e-9;
        assert!(matches!(
            crate::check_covariance("frame.vision.covariance", &c),
            Err(Error::NotPositiveDefinite {
                reason: "not symmetric",
                ..
            })
        ));
        f.vision = None;
        f.t = f64::NEG_INFINITY;
        assert!(f.validate().is_err());
        let mut g = SensorFrame::<6, 6>::zeroed(0.0);
        g.q[5] = f64::NAN;
        assert!(
            matches!(g.validate(), Err(Error::NonFinite { ref field, .. }) if field == "frame.q[5]")
        );
    }

    #[test]
    fn frames_serialise() {
        let mut f = SensorFrame::<4, 2>::zeroed(1.0);
        let s = serde_json::to_string(&f).unwrap();
        assert_eq!(serde_json::from_str::<SensorFrame<4, 2>>(&s).unwrap(), f);
        // A reading with its covariance, and one written before readings carried it.
        let v = Vision::new(0.9, FeatureVector::repeat(0.01))
            .with_covariance(FeatureCovariance::identity() * 4e-8);
        f.vision = Some(v);
        let s = serde_json::to_string(&f).unwrap();
        assert_eq!(serde_json::from_str::<SensorFrame<4, 2>>(&s).unwrap(), f);
        let old = r#"{"t_capture":0.5,"features":[0,0,0.08,0,0,0]}"#;
        let v: Vision = serde_json::from_str(old).unwrap();
        assert_eq!(v.covariance, None);
        assert_eq!(v.features[2], 0.08);
    }
}
