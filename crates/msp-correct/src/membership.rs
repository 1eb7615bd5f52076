//! The two-rule fuzzy system of (20)-(22) (and (28) for depths): how near an error is to zero.
//!
//! A tiny trapezoid pair on the error magnitude `|e|`, duplicated on purpose from
//! `msp-evidence` so that this crate stands alone. With `0 <= nu_1 < nu_2`:
//!
//! ```text
//!  mu^1 (true, "near")   1 ____                 mu^2 (false, "far")        ______ 1
//!                             \                                           /
//!                              \____ 0                             0 ____/
//!                          nu_1  nu_2                                nu_1  nu_2
//! ```
//!
//! The two are complementary (`mu^1 + mu^2 = 1`), so the label of (20) is "true" (`j = 1`)
//! exactly when `|e| <= (nu_1 + nu_2) / 2`; the tie at that midpoint goes to "true".

use serde::{Deserialize, Serialize};

use crate::error::{CorrectError, Result};

/// The label `j` of (20): which of the two fuzzy rules an error belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Label {
    /// `j = 1`: the estimate agrees with the reference ("true").
    True,
    /// `j = 2`: the estimate disagrees with the reference ("false").
    False,
}

/// The memberships of one error in both rules, and what (20) makes of them.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Grade {
    /// `mu^1(e)` of (21): membership in "true".
    pub near: f64,
    /// `mu^2(e)` of (22): membership in "false".
    pub far: f64,
}

impl Grade {
    /// The label `j` of (20): [`Label::True`] when `mu^1 >= mu^2` (ties go to "true").
    pub fn label(&self) -> Label {
        if self.near >= self.far {
            Label::True
        } else {
            Label::False
        }
    }

    /// The posterior `p_i = max_j mu^j(e)` of (20) / (28).
    pub fn posterior(&self) -> f64 {
        self.near.max(self.far)
    }
}

/// The membership parameters `nu_1 < nu_2` of (21)-(22) for one quantity (angle or depth).
///
/// Deserializing goes through [`Membership::new`] (field name `membership`), so a
/// deserialized value satisfies `0 <= nu_1 < nu_2` like a constructed one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "MembershipParams")]
pub struct Membership {
    nu_1: f64,
    nu_2: f64,
}

/// The unchecked serde form of a [`Membership`].
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct MembershipParams {
    nu_1: f64,
    nu_2: f64,
}

impl TryFrom<MembershipParams> for Membership {
    type Error = CorrectError;

    fn try_from(p: MembershipParams) -> Result<Self> {
        Self::new("membership", p.nu_1, p.nu_2)
    }
}

impl Membership {
    /// A membership pair with plateau end `nu_1` and support end `nu_2`.
    ///
    /// # Errors
    /// [`CorrectError::MembershipOrder`] naming `field` unless `0 <= nu_1 < nu_2` and both
    /// are finite.
    pub fn new(field: &'static str, nu_1: f64, nu_2: f64) -> Result<Self> {
        // The negated comparison also rejects NaN.
        if !(nu_1 >= 0.0 && nu_1 < nu_2 && nu_2.is_finite()) {
            return Err(CorrectError::MembershipOrder { field, nu_1, nu_2 });
        }
        Ok(Self { nu_1, nu_2 })
    }

    /// `nu_1`: up to this error magnitude the estimate is fully "true".
    pub fn nu_1(&self) -> f64 {
        self.nu_1
    }

    /// `nu_2`: beyond this error magnitude the estimate is fully "false".
    pub fn nu_2(&self) -> f64 {
        self.nu_2
    }

    /// `mu^1(|e|)` of (21): 1 up to `nu_1`, linear down to 0 at `nu_2`, 0 beyond.
    pub fn near(&self, error: f64) -> f64 {
        let e = error.abs();
        if e <= self.nu_1 {
            1.0
        } else if e <= self.nu_2 {
            (e - self.nu_2) / (self.nu_1 - self.nu_2)
        } else {
            0.0
        }
    }

    /// `mu^2(|e|)` of (22): 0 up to `nu_1`, linear up to 1 at `nu_2`, 1 beyond.
    pub fn far(&self, error: f64) -> f64 {
        let e = error.abs();
        if e <= self.nu_1 {
            0.0
        } else if e <= self.nu_2 {
            (e - self.nu_1) / (self.nu_2 - self.nu_1)
        } else {
            1.0
        }
    }

    /// Both memberships of an error (its sign is ignored: (19)-(22) are read on `|e|`).
    pub fn grade(&self, error: f64) -> Grade {
        Grade {
            near: self.near(error),
            far: self.far(error),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn the_accessors_return_the_parameters() {
        let m = Membership::new("m", 0.02, 0.08).unwrap();
        assert_eq!((m.nu_1(), m.nu_2()), (0.02, 0.08));
    }

    #[test]
    fn trapezoids_by_hand() {
        let m = Membership::new("m", 0.02, 0.08).unwrap();
        // Plateau, ramps, tails; the sign of the error does not matter.
        assert_eq!(
            m.grade(0.0),
            Grade {
                near: 1.0,
                far: 0.0
            }
        );
        assert_eq!(
            m.grade(-0.02),
            Grade {
                near: 1.0,
                far: 0.0
            }
        );
        // e = 0.035: near = (0.035 - 0.08) / (0.02 - 0.08) = 0.75, far = 0.015 / 0.06 = 0.25.
        let g = m.grade(-0.035);
        assert!((g.near - 0.75).abs() < 1e-12 && (g.far - 0.25).abs() < 1e-12);
        assert_eq!(g.label(), Label::True);
        assert!((g.posterior() - 0.75).abs() < 1e-12);
        // e = 0.065: near = 0.25, far = 0.75, label false, posterior 0.75.
        let g = m.grade(0.065);
        assert!((g.near - 0.25).abs() < 1e-12 && (g.far - 0.75).abs() < 1e-12);
        assert_eq!(g.label(), Label::False);
        assert_eq!(m.grade(0.08).near, 0.0);
        assert_eq!(
            m.grade(1.0),
            Grade {
                near: 0.0,
                far: 1.0
            }
        );
        // The midpoint is a tie, and a tie is "true" (binary-exact numbers: 0.5 between
        // 0.25 and 0.75 gives mu^1 = mu^2 = 0.5 exactly).
        let m = Membership::new("m", 0.25, 0.75).unwrap();
        let g = m.grade(0.5);
        assert_eq!((g.near, g.far), (0.5, 0.5));
        assert_eq!(g.label(), Label::True);
        assert_eq!(m.grade(0.5 + 1e-12).label(), Label::False);
    }

    #[test]
    fn bad_parameters_are_typed_errors() {
        for (a, b) in [
            (0.08, 0.02),
            (0.05, 0.05),
            (-0.01, 0.02),
            (f64::NAN, 0.1),
            (0.0, f64::NAN),
            (0.0, f64::INFINITY),
        ] {
            let e = Membership::new("config.nu_angle", a, b).unwrap_err();
            assert!(
                matches!(
                    e,
                    CorrectError::MembershipOrder {
                        field: "config.nu_angle",
                        ..
                    }
                ),
                "{a} {b}: {e}"
            );
        }
        assert!(Membership::new("m", 0.0, 1e-9).is_ok());
    }

    #[test]
    fn deserializing_checks_the_order() {
        let m = Membership::new("m", 0.02, 0.08).unwrap();
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(serde_json::from_str::<Membership>(&json).unwrap(), m);
        for bad in [
            r#"{"nu_1": 0.08, "nu_2": 0.02}"#,
            r#"{"nu_1": 0.05, "nu_2": 0.05}"#,
            r#"{"nu_1": -0.01, "nu_2": 0.02}"#,
        ] {
            let e = serde_json::from_str::<Membership>(bad).unwrap_err();
            assert!(e.to_string().contains("0 <= nu_1 < nu_2"), "{bad}: {e}");
        }
        assert!(
            serde_json::from_str::<Membership>(r#"{"nu_1": 0.0, "nu_2": 0.1, "x": 1}"#).is_err()
        );
    }

    proptest! {
        #[test]
        fn prop_memberships_are_complementary_and_monotone(
            nu_1 in 0.0..1.0f64, gap in 1e-6..1.0f64, e1 in -3.0..3.0f64, e2 in -3.0..3.0f64,
        ) {
            let m = Membership::new("m", nu_1, nu_1 + gap).unwrap();
            let g = m.grade(e1);
            prop_assert!((0.0..=1.0).contains(&g.near) && (0.0..=1.0).contains(&g.far));
            prop_assert!((g.near + g.far - 1.0).abs() < 1e-9);
            prop_assert!(g.posterior() >= 0.5);
            // The label is "true" exactly up to the midpoint (within rounding).
            let mid = nu_1 + gap / 2.0;
            if e1.abs() < mid - 1e-9 { prop_assert_eq!(g.label(), Label::True); }
            if e1.abs() > mid + 1e-9 { prop_assert_eq!(g.label(), Label::False); }
            // Farther errors are never nearer.
            if e1.abs() <= e2.abs() { prop_assert!(m.near(e1) >= m.near(e2)); }
        }
    }
}
