//! The corrector's configuration: membership parameters of (21)-(22)/(28), the thresholds and
//! margins of rules 1 and 2, and switches for the ablation study.
//!
//! The paper gives no values except the credibility 0.9 of MAC case 22. The defaults are
//! chosen for the paper's holes (tens of millimetres deep, walls near 0.1 rad, a target
//! accuracy of 1 mm, section 5.1.2):
//!
//! | field | default | why |
//! | --- | --- | --- |
//! | `nu_angle_1_rad`, `nu_angle_2_rad` | 0.02, 0.08 | an angle within 0.02 rad (1.1 deg) of the reference is fully trusted; beyond 0.08 rad (two thirds of the 0.12 rad taper of workpiece 1) it is rejected; the label flips at 0.05 rad |
//! | `nu_depth_1_m`, `nu_depth_2_m` | 2 mm, 8 mm | 2.5 % and 10 % of the 80 mm depth of workpiece 1; the label flips at 5 mm |
//! | `reference_credibility` | 0.9 | the paper's credibility of case 22 |
//! | `zeta_m` | 1 mm | "the end has reached the target" within the paper's accuracy of 1 mm |
//! | `epsilon_m` | 0.2 mm | a margin below the accuracy target, about the tool's seated clearance |
//! | `push_forward_m` | 0.5 mm | half the accuracy target: a push cannot overshoot a target by more than 1 mm |
//! | `advance_speed_m_s` | 1 mm/s | an approach slower than this is not "advancing" (see [`crate::itc::rule1`]); 0 reproduces the printed `X_end_dot >= 0` |
//! | `slide_anchor` | `Corrected` | rule 2 shifts the MAC target away from the wall, the literal `P_cor,2^b` of (38)-(39) (by (32) the estimate's `B`): the estimator's lateral coordinate is kept, not discarded for the previous target's |

use serde::{Deserialize, Serialize};

use crate::error::{CorrectError, Result};
use crate::membership::Membership;

/// Where rule 2 ((38)-(39)) starts its slide from: the lateral coordinate it adds to.
///
/// In either case the new target is never closer to the collided wall than the MAC target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum SlideAnchor {
    /// The MAC-corrected target of this step (the literal symbol `P_cor,2^b` of (38)-(39),
    /// by (32) the estimate's `B`): the new target is the corrected one shifted laterally
    /// away from the wall. The default.
    #[default]
    Corrected,
    /// The previous target `X_e^{t-1}` (the "inertial position" of Fig. 11): the new target
    /// lies on the line through the previous target along a wall direction, at the new depth;
    /// but when the MAC target lies farther from the collided wall than the previous one, the
    /// slide starts from the MAC target (as with [`SlideAnchor::Corrected`]).
    Previous,
}

/// Configuration of a [`crate::Corrector`]; validated by [`CorrectorConfig::validate`] and
/// by [`crate::Corrector::new`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, remote = "Self")]
pub struct CorrectorConfig {
    /// Run the memory adjustment correction (16)-(35). When off, the estimate's own shape is
    /// kept and no history is recorded.
    pub enable_mac: bool,
    /// Run the inertia thinking correction (36)-(43). When off, `B` is the (MAC-corrected)
    /// estimate's.
    pub enable_itc: bool,
    /// `nu_delta,1` of (21), rad: end of the "true" plateau for angle errors.
    pub nu_angle_1_rad: f64,
    /// `nu_delta,2` of (21)-(22), rad: start of the "false" plateau for angle errors.
    pub nu_angle_2_rad: f64,
    /// `nu_l,1` of (28), m: end of the "true" plateau for depth errors.
    pub nu_depth_1_m: f64,
    /// `nu_l,2` of (28), m: start of the "false" plateau for depth errors.
    pub nu_depth_2_m: f64,
    /// Credibility recorded when MAC falls back to the reference (case 22); the paper's 0.9.
    /// In `(0, 1]`.
    pub reference_credibility: f64,
    /// `zeta` of (37), m: the end has reached the target when the target is at most this far
    /// ahead of it along the insertion axis. `>= 0`.
    pub zeta_m: f64,
    /// `epsilon` of (38)-(39), m: the margin by which rule 2 moves the target away from the
    /// collided wall. `> 0`.
    pub epsilon_m: f64,
    /// The positive parameter of rule 1 (37), m: how far the target is pushed forward when
    /// the end has reached it and the previous decision was Unfinish. `> 0`.
    pub push_forward_m: f64,
    /// Rule 1 (36) counts the end as advancing when its insertion-axis approach velocity
    /// ([`crate::Observation::end_velocity`]) is at least this, m/s. `>= 0`.
    pub advance_speed_m_s: f64,
    /// Where rule 2 slides from.
    pub slide_anchor: SlideAnchor,
}

msp_types::validated_serde!(CorrectorConfig);

impl Default for CorrectorConfig {
    fn default() -> Self {
        Self {
            enable_mac: true,
            enable_itc: true,
            nu_angle_1_rad: 0.02,
            nu_angle_2_rad: 0.08,
            nu_depth_1_m: 0.002,
            nu_depth_2_m: 0.008,
            reference_credibility: 0.9,
            zeta_m: 0.001,
            epsilon_m: 0.0002,
            push_forward_m: 0.0005,
            advance_speed_m_s: 0.001,
            slide_anchor: SlideAnchor::Corrected,
        }
    }
}

fn config_err(source: msp_types::Error) -> CorrectError {
    CorrectError::InvalidConfig { source }
}

impl CorrectorConfig {
    /// The angle membership of (21)-(22).
    ///
    /// # Errors
    /// [`CorrectError::MembershipOrder`] unless `0 <= nu_angle_1_rad < nu_angle_2_rad`.
    pub fn angle_membership(&self) -> Result<Membership> {
        Membership::new("config.nu_angle", self.nu_angle_1_rad, self.nu_angle_2_rad)
    }

    /// The depth membership of (28).
    ///
    /// # Errors
    /// [`CorrectError::MembershipOrder`] unless `0 <= nu_depth_1_m < nu_depth_2_m`.
    pub fn depth_membership(&self) -> Result<Membership> {
        Membership::new("config.nu_depth", self.nu_depth_1_m, self.nu_depth_2_m)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`CorrectError::MembershipOrder`] for unordered `nu` parameters,
    /// [`CorrectError::InvalidConfig`] naming the field for any other value out of range.
    pub fn validate(&self) -> Result<()> {
        use msp_types::error::{check_non_negative, check_positive};
        self.angle_membership()?;
        self.depth_membership()?;
        let p = check_positive("config.reference_credibility", self.reference_credibility)
            .map_err(config_err)?;
        if p > 1.0 {
            return Err(config_err(msp_types::Error::OutOfRange {
                field: "config.reference_credibility".to_owned(),
                value: p,
                requirement: "a credibility must lie in (0, 1]",
            }));
        }
        check_non_negative("config.zeta_m", self.zeta_m).map_err(config_err)?;
        check_positive("config.epsilon_m", self.epsilon_m).map_err(config_err)?;
        check_positive("config.push_forward_m", self.push_forward_m).map_err(config_err)?;
        check_non_negative("config.advance_speed_m_s", self.advance_speed_m_s)
            .map_err(config_err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_credibility_of_one_is_the_largest_allowed() {
        let at = |p: f64| {
            CorrectorConfig {
                reference_credibility: p,
                ..CorrectorConfig::default()
            }
            .validate()
        };
        assert!(at(1.0).is_ok());
        assert!(at(1.0 + f64::EPSILON).is_err());
        assert!(at(0.0).is_err() && at(1e-9).is_ok());
    }

    #[test]
    fn an_invalid_config_is_refused_as_it_is_read_naming_the_field() {
        let mut json = serde_json::to_value(CorrectorConfig::default()).unwrap();
        json["reference_credibility"] = serde_json::json!(1.5);
        let e = serde_json::from_value::<CorrectorConfig>(json).unwrap_err();
        assert!(
            e.to_string().contains("config.reference_credibility"),
            "{e}"
        );
    }

    #[test]
    fn default_is_valid_and_round_trips_through_json() {
        let c = CorrectorConfig::default();
        c.validate().unwrap();
        let json = serde_json::to_string(&c).unwrap();
        let back: CorrectorConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, c);
        // Missing fields take their defaults; unknown fields are rejected.
        let partial: CorrectorConfig =
            serde_json::from_str(r#"{"epsilon_m": 0.0005, "slide_anchor": "Previous"}"#).unwrap();
        assert_eq!(partial.epsilon_m, 0.0005);
        assert_eq!(partial.slide_anchor, SlideAnchor::Previous);
        assert_eq!(c.slide_anchor, SlideAnchor::Corrected);
        assert_eq!(SlideAnchor::default(), SlideAnchor::Corrected);
        assert_eq!(partial.nu_angle_2_rad, 0.08);
        assert!(serde_json::from_str::<CorrectorConfig>(r#"{"nu": 1}"#).is_err());
    }

    #[test]
    fn every_bad_field_is_a_typed_error_naming_it() {
        let base = CorrectorConfig::default();
        let e = CorrectorConfig {
            nu_angle_1_rad: 0.08,
            nu_angle_2_rad: 0.02,
            ..base
        }
        .validate()
        .unwrap_err();
        assert!(matches!(
            e,
            CorrectError::MembershipOrder {
                field: "config.nu_angle",
                ..
            }
        ));
        let e = CorrectorConfig {
            nu_depth_1_m: 0.008,
            ..base
        }
        .validate()
        .unwrap_err();
        assert!(matches!(
            e,
            CorrectError::MembershipOrder {
                field: "config.nu_depth",
                nu_1: 0.008,
                nu_2: 0.008
            }
        ));
        let cases: [(CorrectorConfig, &str); 7] = [
            (
                CorrectorConfig {
                    reference_credibility: 0.0,
                    ..base
                },
                "config.reference_credibility",
            ),
            (
                CorrectorConfig {
                    reference_credibility: 1.1,
                    ..base
                },
                "config.reference_credibility",
            ),
            (
                CorrectorConfig {
                    zeta_m: -1e-3,
                    ..base
                },
                "config.zeta_m",
            ),
            (
                CorrectorConfig {
                    epsilon_m: 0.0,
                    ..base
                },
                "config.epsilon_m",
            ),
            (
                CorrectorConfig {
                    push_forward_m: f64::NAN,
                    ..base
                },
                "config.push_forward_m",
            ),
            (
                CorrectorConfig {
                    advance_speed_m_s: -1.0,
                    ..base
                },
                "config.advance_speed_m_s",
            ),
            (
                CorrectorConfig {
                    zeta_m: f64::INFINITY,
                    ..base
                },
                "config.zeta_m",
            ),
        ];
        for (cfg, field) in cases {
            let e = cfg.validate().unwrap_err();
            assert!(matches!(e, CorrectError::InvalidConfig { .. }), "{e}");
            assert!(e.to_string().contains(field), "{e} should name {field}");
        }
    }
}
