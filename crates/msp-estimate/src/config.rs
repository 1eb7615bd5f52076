//! The estimator's settings: one serde config, validated on construction and deserialisation.

use msp_types::error::{check_non_negative, check_positive};
use serde::{Deserialize, Serialize};

use crate::error::{EstimateError, Result};
use crate::integration::Integration;
use crate::likelihood::{ForceConfig, PositionConfig, VisionConfig};
use crate::sampling::SamplerConfig;

/// Every parameter of [`crate::Estimator`].
///
/// The paper gives no numerical value for any of them (5.1.1 lists only control gains); the
/// defaults are derived from the synthetic contact model (penetration up to 0.2 mm, position
/// noise 0.05 mm) and recorded in `docs/equations.md`. Reads from TOML or JSON; unknown keys
/// are rejected, missing ones take their defaults, and the whole is validated:
///
/// ```
/// let cfg: msp_estimate::EstimatorConfig = toml::from_str(r#"
///     particles = 2000
///     integration = "product"
///     [position]
///     model = "perpendicular"
///     [sampler]
///     kind = "exact"
/// "#).unwrap();
/// assert_eq!(cfg.particles, 2000);
/// assert!(toml::from_str::<msp_estimate::EstimatorConfig>("particles = 0").is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawEstimatorConfig")]
pub struct EstimatorConfig {
    /// Number of particles `N` of (5). Default 1000.
    pub particles: usize,
    /// Standard deviations of the per-corner part of the random walk `Sigma_Delta` of (6),
    /// per feature `[A1, A2, B1, B2, C1, C2]`, m: each corner drifting on its own (the shape's
    /// own uncertainty). Default 20 um each. The paper's (6) is this part alone.
    pub random_walk_std_m: [f64; 6],
    /// Standard deviations of the shared part of the random walk, per axis `[depth,
    /// lateral]`, m: one translation of the whole triangle (a platform moves the hole
    /// rigidly). `Sigma_Delta = diag(random_walk_std_m^2) + T diag(s^2) T^T` with `T = [I; I;
    /// I]` (6 x 2). Default 0 (a static object).
    pub translation_walk_std_m: [f64; 2],
    /// How the particles are drawn (5): exact (default) or HMC (the paper's).
    pub sampler: SamplerConfig,
    /// Position likelihood (7)-(8) or its perpendicular alternative.
    pub position: PositionConfig,
    /// Force likelihood (9).
    pub force: ForceConfig,
    /// Vision likelihood (10).
    pub vision: VisionConfig,
    /// The weighted integration rule (11): as printed (default) or the Bayesian product.
    pub integration: Integration,
    /// Floor on the refit's standard deviation in every direction (13)-(15), m. Default 50 um.
    pub floor_std_m: f64,
    /// Outlier gate: when even the best particle's log-weight is below this, no particle
    /// explains the measurement and the update fails with
    /// [`crate::EstimateError::NoParticleExplainsMeasurement`] (the caller keeps its prior).
    /// Default -200 (no particle within about 20 standard deviations); `-inf` accepts any
    /// measurement that some particle gives a non-zero weight.
    pub min_log_weight: f64,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            particles: 1000,
            random_walk_std_m: [20e-6; 6],
            translation_walk_std_m: [0.0; 2],
            sampler: SamplerConfig::default(),
            position: PositionConfig::default(),
            force: ForceConfig::default(),
            vision: VisionConfig::default(),
            integration: Integration::Weighted,
            floor_std_m: 50e-6,
            min_log_weight: -200.0,
        }
    }
}

impl EstimatorConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// `OutOfRange`/`NonFinite` naming the field: `estimator.particles` (must be >= 1),
    /// `estimator.random_walk_std_m[i]` (>= 0), `estimator.floor_std_m` (> 0), and those of
    /// the sub-configs.
    pub fn validate(&self) -> Result<()> {
        if self.particles == 0 {
            return Err(msp_types::Error::OutOfRange {
                field: "estimator.particles".into(),
                value: 0.0,
                requirement: "must be >= 1",
            }
            .into());
        }
        for (i, &s) in self.random_walk_std_m.iter().enumerate() {
            check_non_negative(&format!("estimator.random_walk_std_m[{i}]"), s)?;
        }
        for (i, &s) in self.translation_walk_std_m.iter().enumerate() {
            check_non_negative(&format!("estimator.translation_walk_std_m[{i}]"), s)?;
        }
        check_positive("estimator.floor_std_m", self.floor_std_m)?;
        if self.min_log_weight.is_nan() || self.min_log_weight == f64::INFINITY {
            return Err(msp_types::Error::OutOfRange {
                field: "estimator.min_log_weight".into(),
                value: self.min_log_weight,
                requirement: "must be a number below +inf (-inf disables the gate)",
            }
            .into());
        }
        self.sampler.validate()?;
        self.position.validate()?;
        self.force.validate()?;
        self.vision.validate()?;
        Ok(())
    }
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawEstimatorConfig {
    particles: usize,
    random_walk_std_m: [f64; 6],
    translation_walk_std_m: [f64; 2],
    sampler: SamplerConfig,
    position: PositionConfig,
    force: ForceConfig,
    vision: VisionConfig,
    integration: Integration,
    floor_std_m: f64,
    min_log_weight: f64,
}

impl Default for RawEstimatorConfig {
    fn default() -> Self {
        let d = EstimatorConfig::default();
        Self {
            particles: d.particles,
            random_walk_std_m: d.random_walk_std_m,
            translation_walk_std_m: d.translation_walk_std_m,
            sampler: d.sampler,
            position: d.position,
            force: d.force,
            vision: d.vision,
            integration: d.integration,
            floor_std_m: d.floor_std_m,
            min_log_weight: d.min_log_weight,
        }
    }
}

impl TryFrom<RawEstimatorConfig> for EstimatorConfig {
    type Error = EstimateError;
    fn try_from(r: RawEstimatorConfig) -> Result<Self> {
        let c = Self {
            particles: r.particles,
            random_walk_std_m: r.random_walk_std_m,
            translation_walk_std_m: r.translation_walk_std_m,
            sampler: r.sampler,
            position: r.position,
            force: r.force,
            vision: r.vision,
            integration: r.integration,
            floor_std_m: r.floor_std_m,
            min_log_weight: r.min_log_weight,
        };
        c.validate()?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::likelihood::PositionModel;
    use crate::sampling::SamplerKind;

    #[test]
    fn defaults_round_trip_through_json_and_toml() {
        let d = EstimatorConfig::default();
        assert!(d.validate().is_ok());
        let json = serde_json::to_string(&d).unwrap();
        assert_eq!(serde_json::from_str::<EstimatorConfig>(&json).unwrap(), d);
        let toml_text = toml::to_string(&d).unwrap();
        assert_eq!(toml::from_str::<EstimatorConfig>(&toml_text).unwrap(), d);
        assert_eq!(serde_json::from_str::<EstimatorConfig>("{}").unwrap(), d);
        let c: EstimatorConfig = serde_json::from_str(
            r#"{"sampler": {"kind": "hmc"}, "position": {"model": "perpendicular"}}"#,
        )
        .unwrap();
        assert_eq!(c.sampler.kind, SamplerKind::Hmc);
        assert_eq!(c.position.model, PositionModel::Perpendicular);
        assert_eq!(c.position.sigma_d_m, d.position.sigma_d_m);
    }

    #[test]
    fn invalid_values_and_unknown_keys_are_rejected_by_name() {
        for (text, field) in [
            (r#"{"particles": 0}"#, "estimator.particles"),
            (r#"{"floor_std_m": 0.0}"#, "estimator.floor_std_m"),
            (
                r#"{"random_walk_std_m": [0,0,-1e-3,0,0,0]}"#,
                "estimator.random_walk_std_m[2]",
            ),
            (
                r#"{"translation_walk_std_m": [0, -1e-3]}"#,
                "estimator.translation_walk_std_m[1]",
            ),
            (r#"{"force": {"friction_mu": -0.3}}"#, "force.friction_mu"),
            (r#"{"vision": {"sigma_v_m": 0.0}}"#, "vision.sigma_v_m"),
            (r#"{"position": {"sigma_d_m": -1.0}}"#, "position.sigma_d_m"),
            (r#"{"sampler": {"thin": 0}}"#, "sampler.thin"),
            (r#"{"sampler": {"hmc": {"steps": 0}}}"#, "hmc.steps"),
            (r#"{"particle": 10}"#, "unknown field"),
            (r#"{"force": {"mu": 0.3}}"#, "unknown field"),
        ] {
            let e = serde_json::from_str::<EstimatorConfig>(text).unwrap_err();
            assert!(e.to_string().contains(field), "{text}: {e}");
        }
        let mut c = EstimatorConfig::default();
        c.random_walk_std_m[4] = f64::NAN;
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("random_walk_std_m[4]")
        );
    }
}
