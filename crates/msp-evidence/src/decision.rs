//! The Finish/Unfinish decision of the paper's 3.2 on plain numeric inputs.
//!
//! Two sources of evidence on the frame Θ = {Finish, Unfinish} of (46):
//!
//! * **position**: the position error on each axis (metres). Each axis has a Finish
//!   membership, the falling shoulder (21) of |e| (1 within `nu1`, 0 from `nu2` on);
//! * **force**: the contact force's magnitude (newtons) and direction, the angle (radians)
//!   between the force the environment exerts on the tool and the direction back out along the
//!   insertion axis. Seated, the force points back along the axis (angle near 0); a wall contact
//!   has a large angle. Finish memberships: for the magnitude a trapezoid that lies inside the
//!   open interval F_preload < F_e < F_max of (3) (0 at and below the preload, 0 at and above
//!   the maximum: a force that violates (3) never counts for Finish), the falling shoulder (21)
//!   for the angle.
//!
//! **Within a source** the features' Finish memberships combine by a t-norm
//! ([`FeatureCombination`]): by default their product, the fuzzy naive-Bayes reading of (48)
//! (features independent given the hypothesis: every feature must say Finish). Unfinish is the
//! negation of Finish, μ_U = 1 - μ_F: the De Morgan dual (probabilistic sum, or max for the
//! minimum) of the per-feature Unfinish memberships, each the complement (22) of its Finish
//! shoulder. So one feature far from Finish is enough for Unfinish. (The naive product of the
//! per-feature Unfinish memberships would instead demand that *every* feature be far: with one
//! axis on target and the other far off it gives μ_F = μ_U = 0 and L = 0.) Because
//! μ_F + μ_U = 1, the normalisation L of (52) is at least 1 here.
//!
//! Each source's fuzzy BPA (48)-(52) is discounted by its reliability factor, so that a
//! certain Finish from one source and a certain Unfinish from the other cannot conflict
//! totally; the two are fused by Dempster's rule (53). The decision is Finish when the
//! conflict κ between the sources is at most `max_conflict` and the fused m({Finish}) reaches
//! the threshold and exceeds m({Unfinish}); Unfinish otherwise, and on total conflict (possible
//! only with a reliability of 1). A threshold of 0 is the paper's rule (the hypothesis of
//! greatest mass); 5.2.2 traces its wrong decisions to a Finish of low mass and prescribes a
//! higher threshold, 0.7 by default.
//!
//! The threshold alone does not catch the case 5.2.2 describes, one source sure and the other
//! not: a force source that is 86 % Unfinish (μ_F = 1/7) still passes its discounted Θ mass
//! to the position source's certain Finish, and normalising away the conflict κ = 0.61 leaves
//! m({Finish}) = 0.77. Sources that agree do not conflict (κ = 0 when both say Finish), so a
//! bound on κ, 0.5 by default, refuses a Finish that only the normalisation of (53) produced.

use core::fmt;

use serde::{Deserialize, Serialize};

use crate::combine;
use crate::error::{EvidenceError, Result, finite, in_range};
use crate::focal::FocalSet;
use crate::frame::Frame;
use crate::fuzzy::{FeatureCombination, Trapezoid, fuzzy_bpa, ramp};
use crate::mass::MassFunction;

/// The outcome of the task assessment ξ of 3.2 (1 = Finish, 0 = Unfinish).
///
/// (A decision value also lives in another crate of the project on purpose, so that this crate
/// can be used alone.) Both have one wire form: serde writes and reads the variant names,
/// `"Finish"` and `"Unfinish"`, exactly as `msp_types::Decision` does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Decision {
    /// The task is done: stop.
    Finish,
    /// Not done: go on exploring.
    Unfinish,
}

impl fmt::Display for Decision {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Decision::Finish => "Finish",
            Decision::Unfinish => "Unfinish",
        })
    }
}

/// {Finish}: element 0 of the decision frame [`Frame::BINARY`].
pub const FINISH: FocalSet = FocalSet::from_bits(0b01);
/// {Unfinish}: element 1 of the decision frame.
pub const UNFINISH: FocalSet = FocalSet::from_bits(0b10);
/// {Finish, Unfinish} = Θ: the uncertain hypothesis of (47).
pub const EITHER: FocalSet = FocalSet::from_bits(0b11);

/// A falling membership ramp (21): 1 up to `nu1`, 0 from `nu2` on, linear between.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ramp {
    /// End of the plateau of full membership ν₁.
    pub nu1: f64,
    /// End of the ramp, where membership reaches 0, ν₂ > ν₁.
    pub nu2: f64,
}

/// The Finish membership of the force magnitude, in newtons, a trapezoid inside the open
/// interval F_preload < F_e < F_max of (3): 0 at and below `preload_n`, rising to 1 at
/// `full_from_n`, 1 up to `full_to_n`, falling to 0 at `max_n`, 0 above it.
///
/// [`Decider::new`] requires `preload_n < full_from_n <= full_to_n < max_n`, so that no force
/// outside (3) has any Finish membership.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceBand {
    /// The preload F_preload of (3), to be exceeded when seated (default 5 N, 5.1.1 and
    /// 5.2.1). Membership 0 at and below it.
    pub preload_n: f64,
    /// Where the membership reaches 1 (default 6 N).
    pub full_from_n: f64,
    /// Where the membership starts to fall from 1 (default 9 N).
    pub full_to_n: f64,
    /// The maximum contact force F_max of (3) (default 10 N, 5.1.4). Membership 0 at and
    /// above it.
    pub max_n: f64,
}

/// Configuration of the [`Decider`]; every field has a documented default.
///
/// Serde reads it from TOML or JSON, a missing field taking its default, an unknown field
/// refused, and validates it as [`Decider::new`] does ([`DecisionConfig::validate`]): a config
/// that deserialises is one a decider accepts, and an invalid one is an error naming the
/// field.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawDecisionConfig")]
pub struct DecisionConfig {
    /// Finish ramp of |position error| for each axis, metres. Default two axes (insertion
    /// depth, lateral), each ν₁ = 0.5 mm and ν₂ = 1 mm: full membership within the 0.5 mm
    /// of the target that the simulated plant's ground truth calls seated, none from the
    /// paper's accuracy bound of 1 mm on (5.1.2, 5.2.2), so that an error of a few millimetres
    /// is plainly Unfinish.
    pub position_tolerance_m: Vec<Ramp>,
    /// Finish membership of the force magnitude, newtons. Default 0 at 5 N, 1 from 6 to 9 N,
    /// 0 at 10 N: inside the open interval (5 N, 10 N) of (3), 1 N ramps at each end.
    pub force_magnitude_n: ForceBand,
    /// Finish ramp of the force's angle to the outward insertion axis, radians. Default
    /// ν₁ = 0.25 rad, ν₂ = 0.6 rad: a seated tool pushes back along the axis; the reaction of a
    /// tapered wall (taper 0.12 rad) lies within a friction cone about a normal nearly
    /// perpendicular to the axis, far beyond 0.6 rad.
    pub force_angle_rad: Ramp,
    /// How features combine within a source. Default: product (fuzzy naive Bayes).
    pub features: FeatureCombination,
    /// Reliability factor α of the position source, in [0, 1]. Default 0.9.
    pub position_reliability: f64,
    /// Reliability factor α of the force source, in [0, 1]. Default 0.9.
    pub force_reliability: f64,
    /// Least fused m({Finish}) that decides Finish, in [0, 1]. Default 0.7; 0 is the paper's
    /// rule of the greatest mass.
    pub finish_threshold: f64,
    /// Largest conflict κ (55) between the two sources that may still decide Finish, in
    /// [0, 1]. Default 0.5: sources that agree on Finish have κ = 0; one sure of Finish and the
    /// other sure of Unfinish have κ = 0.81 with the default reliabilities. 1 disables the
    /// bound.
    pub max_conflict: f64,
}

/// The wire form of a [`DecisionConfig`], before validation.
#[derive(Deserialize)]
#[serde(default, deny_unknown_fields)]
struct RawDecisionConfig {
    position_tolerance_m: Vec<Ramp>,
    force_magnitude_n: ForceBand,
    force_angle_rad: Ramp,
    features: FeatureCombination,
    position_reliability: f64,
    force_reliability: f64,
    finish_threshold: f64,
    max_conflict: f64,
}

impl Default for RawDecisionConfig {
    fn default() -> Self {
        let DecisionConfig {
            position_tolerance_m,
            force_magnitude_n,
            force_angle_rad,
            features,
            position_reliability,
            force_reliability,
            finish_threshold,
            max_conflict,
        } = DecisionConfig::default();
        RawDecisionConfig {
            position_tolerance_m,
            force_magnitude_n,
            force_angle_rad,
            features,
            position_reliability,
            force_reliability,
            finish_threshold,
            max_conflict,
        }
    }
}

impl TryFrom<RawDecisionConfig> for DecisionConfig {
    type Error = EvidenceError;
    fn try_from(r: RawDecisionConfig) -> Result<Self> {
        let config = DecisionConfig {
            position_tolerance_m: r.position_tolerance_m,
            force_magnitude_n: r.force_magnitude_n,
            force_angle_rad: r.force_angle_rad,
            features: r.features,
            position_reliability: r.position_reliability,
            force_reliability: r.force_reliability,
            finish_threshold: r.finish_threshold,
            max_conflict: r.max_conflict,
        };
        config.validate()?;
        Ok(config)
    }
}

impl DecisionConfig {
    /// Checks the config as [`Decider::new`] does.
    ///
    /// # Errors
    /// As [`Decider::new`], naming the field and the value.
    pub fn validate(&self) -> Result<()> {
        Decider::new(self.clone()).map(|_| ())
    }
}

impl Default for DecisionConfig {
    fn default() -> Self {
        DecisionConfig {
            position_tolerance_m: vec![
                Ramp {
                    nu1: 0.0005,
                    nu2: 0.001
                };
                2
            ],
            force_magnitude_n: ForceBand {
                preload_n: 5.0,
                full_from_n: 6.0,
                full_to_n: 9.0,
                max_n: 10.0,
            },
            force_angle_rad: Ramp {
                nu1: 0.25,
                nu2: 0.6,
            },
            features: FeatureCombination::Product,
            position_reliability: 0.9,
            force_reliability: 0.9,
            finish_threshold: 0.7,
            max_conflict: 0.5,
        }
    }
}

/// A force reading: magnitude and angle to the outward insertion axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceReading {
    /// |F_e|, newtons, >= 0.
    pub magnitude_n: f64,
    /// Angle between F_e (the force on the tool) and -n_insert, radians, in [-π, π]; its
    /// absolute value is used. 0 when seated.
    pub angle_rad: f64,
}

impl ForceReading {
    /// The reading of a force vector `force_n` (the environment on the tool) given the
    /// insertion direction `insertion_axis` (the way the tool moves in; any length but zero).
    /// A zero force gets the angle π/2 (no push back along the axis).
    pub fn from_vectors(force_n: &[f64], insertion_axis: &[f64]) -> Result<Self> {
        if force_n.len() != insertion_axis.len() {
            return Err(EvidenceError::LengthMismatch {
                field: "force_n".into(),
                expected: insertion_axis.len(),
                actual: force_n.len(),
            });
        }
        // The field names are formatted only on the error path: a reading allocates nothing.
        for (i, (&f, &a)) in force_n.iter().zip(insertion_axis).enumerate() {
            if !f.is_finite() {
                finite(&format!("force_n[{i}]"), f)?;
            }
            if !a.is_finite() {
                finite(&format!("insertion_axis[{i}]"), a)?;
            }
        }
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let (magnitude, axis) = (norm(force_n), norm(insertion_axis));
        if axis == 0.0 {
            return Err(EvidenceError::ZeroVector {
                field: "insertion_axis".into(),
            });
        }
        let angle = if magnitude > 0.0 {
            let outward: f64 = force_n
                .iter()
                .zip(insertion_axis)
                .map(|(f, a)| -f * a)
                .sum();
            (outward / (magnitude * axis)).clamp(-1.0, 1.0).acos()
        } else {
            core::f64::consts::FRAC_PI_2
        };
        Ok(ForceReading {
            magnitude_n: magnitude,
            angle_rad: angle,
        })
    }
}

/// The three masses of a BPA on {Finish, Unfinish}.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BinaryMass {
    /// m({Finish}).
    pub finish: f64,
    /// m({Unfinish}).
    pub unfinish: f64,
    /// m({Finish, Unfinish}) = m(Θ), the ignorance.
    pub either: f64,
}

impl BinaryMass {
    /// The masses of [`FINISH`], [`UNFINISH`] and [`EITHER`] in `m`.
    pub fn of(m: &MassFunction) -> Self {
        BinaryMass {
            finish: m.mass(FINISH),
            unfinish: m.mass(UNFINISH),
            either: m.mass(EITHER),
        }
    }
}

/// A decision with its evidence.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Assessment {
    /// Finish or Unfinish.
    pub decision: Decision,
    /// The position source's BPA, after discounting.
    pub position: BinaryMass,
    /// The force source's BPA, after discounting.
    pub force: BinaryMass,
    /// Dempster's combination of the two, `None` on total conflict.
    pub fused: Option<BinaryMass>,
    /// The conflict κ between the two sources (1 on total conflict).
    pub conflict: f64,
}

/// The fusion decision of 3.2, built from a validated [`DecisionConfig`].
///
/// ```
/// use msp_evidence::decision::{Decider, DecisionConfig, Decision, ForceReading};
///
/// let decider = Decider::new(DecisionConfig::default())?;
/// let seated = ForceReading { magnitude_n: 6.0, angle_rad: 0.05 };
/// let at_target = [0.0002, -0.0004]; // metres, per axis
/// assert_eq!(decider.decide(&at_target, seated)?.decision, Decision::Finish);
/// // The same force 18 mm from the target: a contact that only looks like a seat.
/// assert_eq!(decider.decide(&[0.018, 0.0], seated)?.decision, Decision::Unfinish);
/// # Ok::<(), msp_evidence::EvidenceError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Decider {
    config: DecisionConfig,
    position: Vec<Trapezoid>,
    magnitude: Trapezoid,
    angle: Trapezoid,
}

impl Decider {
    /// Validates `config`: every number finite, each ramp ν₁ < ν₂ with ν₁ >= 0, angles at most
    /// π, at least one position axis, reliabilities, threshold and `max_conflict` in [0, 1],
    /// and the force band inside (3): `0 <= preload_n < full_from_n <= full_to_n < max_n`
    /// (a plateau end at or beyond the preload or the maximum is
    /// [`EvidenceError::InvalidRamp`], naming the two fields of the edge).
    pub fn new(config: DecisionConfig) -> Result<Self> {
        if config.position_tolerance_m.is_empty() {
            return Err(EvidenceError::Empty {
                field: "position_tolerance_m".into(),
            });
        }
        let position = config
            .position_tolerance_m
            .iter()
            .enumerate()
            .map(|(i, r)| falling(&format!("position_tolerance_m[{i}]"), *r, f64::INFINITY))
            .collect::<Result<Vec<_>>>()?;
        let angle = falling(
            "force_angle_rad",
            config.force_angle_rad,
            core::f64::consts::PI,
        )?;
        let magnitude = force_band(config.force_magnitude_n)?;
        in_range(
            "position_reliability",
            config.position_reliability,
            0.0,
            1.0,
        )?;
        in_range("force_reliability", config.force_reliability, 0.0, 1.0)?;
        in_range("finish_threshold", config.finish_threshold, 0.0, 1.0)?;
        in_range("max_conflict", config.max_conflict, 0.0, 1.0)?;
        Ok(Decider {
            config,
            position,
            magnitude,
            angle,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &DecisionConfig {
        &self.config
    }

    /// μ_Finish of the position source: the t-norm of the axes' memberships of |eᵢ|.
    /// `position_error_m` has one finite error per configured axis, metres.
    pub fn position_finish(&self, position_error_m: &[f64]) -> Result<f64> {
        if position_error_m.len() != self.position.len() {
            return Err(EvidenceError::LengthMismatch {
                field: "position_error_m".into(),
                expected: self.position.len(),
                actual: position_error_m.len(),
            });
        }
        for (i, &e) in position_error_m.iter().enumerate() {
            if !e.is_finite() {
                finite(&format!("position_error_m[{i}]"), e)?;
            }
        }
        let memberships = self
            .position
            .iter()
            .zip(position_error_m)
            .map(|(t, e)| t.membership(e.abs()));
        Ok(self.config.features.combine(memberships))
    }

    /// μ_Finish of the force source: the t-norm of the magnitude's and the angle's memberships.
    pub fn force_finish(&self, force: ForceReading) -> Result<f64> {
        let magnitude = in_range("force.magnitude_n", force.magnitude_n, 0.0, f64::MAX)?;
        let pi = core::f64::consts::PI;
        let angle = in_range("force.angle_rad", force.angle_rad, -pi, pi)?.abs();
        Ok(self.config.features.combine([
            self.magnitude.membership(magnitude),
            self.angle.membership(angle),
        ]))
    }

    /// The position source's fuzzy BPA (48)-(52), before discounting.
    pub fn position_bpa(&self, position_error_m: &[f64]) -> Result<MassFunction> {
        source_bpa(self.position_finish(position_error_m)?)
    }

    /// The force source's fuzzy BPA (48)-(52), before discounting.
    pub fn force_bpa(&self, force: ForceReading) -> Result<MassFunction> {
        source_bpa(self.force_finish(force)?)
    }

    /// Discounts two BPAs on {Finish, Unfinish} by the configured reliabilities, fuses them by
    /// Dempster's rule (53) and applies the conflict bound and the threshold.
    pub fn fuse(&self, position: &MassFunction, force: &MassFunction) -> Result<Assessment> {
        for m in [position, force] {
            if m.frame() != Frame::BINARY {
                return Err(EvidenceError::FrameMismatch {
                    left: m.frame().size(),
                    right: Frame::BINARY.size(),
                });
            }
        }
        let position = position.discount(self.config.position_reliability)?;
        let force = force.discount(self.config.force_reliability)?;
        let (fused, conflict) = match combine::dempster(&position, &force) {
            Ok(c) => (Some(BinaryMass::of(&c.mass)), c.conflict),
            Err(EvidenceError::TotalConflict) => (None, 1.0),
            Err(e) => return Err(e),
        };
        let decision = match fused {
            Some(m)
                if conflict <= self.config.max_conflict
                    && m.finish >= self.config.finish_threshold
                    && m.finish > m.unfinish =>
            {
                Decision::Finish
            }
            _ => Decision::Unfinish,
        };
        Ok(Assessment {
            decision,
            position: BinaryMass::of(&position),
            force: BinaryMass::of(&force),
            fused,
            conflict,
        })
    }

    /// The decision from the position error per axis (metres) and the force reading.
    pub fn decide(&self, position_error_m: &[f64], force: ForceReading) -> Result<Assessment> {
        let position = self.position_bpa(position_error_m)?;
        let force = self.force_bpa(force)?;
        self.fuse(&position, &force)
    }
}

/// The fuzzy BPA of a source whose Finish membership is `finish`: μ_U = 1 - μ_F.
fn source_bpa(finish: f64) -> Result<MassFunction> {
    fuzzy_bpa(&[finish, 1.0 - finish])
}

/// The Finish membership of a configured force band, which must lie inside the open interval
/// (`preload_n`, `max_n`) of (3).
fn force_band(band: ForceBand) -> Result<Trapezoid> {
    let corners = [
        ("preload_n", band.preload_n),
        ("full_from_n", band.full_from_n),
        ("full_to_n", band.full_to_n),
        ("max_n", band.max_n),
    ];
    for (name, value) in corners {
        if !value.is_finite() {
            finite(&format!("force_magnitude_n.{name}"), value)?;
        }
    }
    in_range("force_magnitude_n.preload_n", band.preload_n, 0.0, f64::MAX)?;
    // The rising and the falling edge are ramps that must not be vertical: the membership is
    // then 0 at the preload and at the maximum themselves.
    ramp(
        "force_magnitude_n (preload_n, full_from_n)",
        band.preload_n,
        band.full_from_n,
    )?;
    ramp(
        "force_magnitude_n (full_to_n, max_n)",
        band.full_to_n,
        band.max_n,
    )?;
    if band.full_to_n < band.full_from_n {
        return Err(EvidenceError::OutOfRange {
            field: "force_magnitude_n.full_to_n".into(),
            value: band.full_to_n,
            min: band.full_from_n,
            max: band.max_n,
        });
    }
    Trapezoid::new(band.preload_n, band.full_from_n, band.full_to_n, band.max_n)
}

/// The falling shoulder of a configured ramp, with 0 <= ν₁ < ν₂ <= `max`.
fn falling(field: &str, r: Ramp, max: f64) -> Result<Trapezoid> {
    finite(&format!("{field}.nu1"), r.nu1)?;
    finite(&format!("{field}.nu2"), r.nu2)?;
    in_range(&format!("{field}.nu1"), r.nu1, 0.0, max)?;
    in_range(&format!("{field}.nu2"), r.nu2, 0.0, max)?;
    ramp(field, r.nu1, r.nu2)?;
    Trapezoid::falling(r.nu1, r.nu2)
}
