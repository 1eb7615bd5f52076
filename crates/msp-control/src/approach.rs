//! The guarded approach: fast in free space, slow from a stand-off before the first place the
//! tool could touch the hole, slow for the rest of the task.
//!
//! A real cell does not cross 100 mm of free space at the speed it may hit a wall with. The
//! guard depth is where, along the insertion axis, the tool's line first meets the estimated
//! hole (the face beside the mouth, or a wall inside it), moved out by a stand-off and by a
//! margin of standard deviations of the estimate ([`guard_depth`]). The reference of the
//! Cartesian controller moves at `free_speed_m_s`, braking so that the command `X_c` reaches
//! the guard depth at `contact_speed_m_s`, and at `contact_speed_m_s` once the command has
//! passed it or a contact is felt ([`GuardedApproach::speed`]).

use serde::{Deserialize, Serialize};

use msp_types::{FeatureBelief, HoleFeatures};

use crate::error::{ControlError, Result, check_config};

/// Depth (axis 0) at which a tool moving along the insertion axis on the lateral line
/// `lateral` (axis 1) first meets the triangle `features`: a wall (`AB` on the `A` side of
/// `B`, `CB` on the other) when the line passes inside the mouth, the face at the rim
/// otherwise. Every input in metres.
pub fn first_contact_depth(features: &HoleFeatures, lateral: f64) -> f64 {
    let (a, b, c) = (features.a(), features.b(), features.c());
    if lateral >= a[1] || lateral <= c[1] {
        // Beside the mouth: the face, at the rim's depth on that side.
        return if lateral >= a[1] { a[0] } else { c[0] };
    }
    if lateral >= b[1] {
        a[0] + (b[0] - a[0]) * (a[1] - lateral) / (a[1] - b[1])
    } else {
        c[0] + (b[0] - c[0]) * (lateral - c[1]) / (b[1] - c[1])
    }
}

/// Depth past which the approach must be slow: the shallowest first contact of the tool's
/// line (see [`first_contact_depth`]) over the lateral band `lateral +- k sigma_lateral`
/// (the first contact depth is piecewise linear in the lateral position with its one maximum
/// at `B`, so the band's ends bound it), less `k sigma_depth` and the stand-off, with `k`
/// and the stand-off from `config`. `sigma` are the standard deviations of the target `B` in
/// `belief`.
///
/// # Errors
/// When `config` is invalid, `lateral` is not finite, or the belief's mean is not a valid
/// triangle.
pub fn guard_depth(belief: &FeatureBelief, lateral: f64, config: &ApproachConfig) -> Result<f64> {
    msp_types::error::check_all_finite("approach.lateral", [lateral].iter())?;
    let (features, s_depth, s_lateral) = target_spread(belief, config)?;
    let band = config.sigmas * s_lateral;
    let depth = first_contact_depth(&features, lateral - band)
        .min(first_contact_depth(&features, lateral + band));
    Ok(depth - config.sigmas * s_depth - config.standoff_m)
}

/// The belief's mean triangle and the standard deviations of `B`'s depth and lateral
/// position, once `config` is checked.
fn target_spread(
    belief: &FeatureBelief,
    config: &ApproachConfig,
) -> Result<(HoleFeatures, f64, f64)> {
    config.validate()?;
    let features = HoleFeatures::from_vector(belief.mean())?;
    let cov = belief.covariance();
    Ok((
        features,
        cov[(2, 2)].max(0.0).sqrt(),
        cov[(3, 3)].max(0.0).sqrt(),
    ))
}

/// Depth past which a tool not yet lined up with the hole must be slow: the shallowest place
/// the hole's features reach (the rim, where the face begins) less `k sigma_depth` and the
/// stand-off. A tool off the estimated axis meets the face there, wherever the target is.
///
/// # Errors
/// When `config` is invalid or the belief's mean is not a valid triangle.
pub fn mouth_guard_depth(belief: &FeatureBelief, config: &ApproachConfig) -> Result<f64> {
    let (features, s_depth, _) = target_spread(belief, config)?;
    let rim = features.a()[0].min(features.c()[0]);
    Ok(rim - config.sigmas * s_depth - config.standoff_m)
}

/// Settings of the guarded approach.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, remote = "Self")]
pub struct ApproachConfig {
    /// Largest speed of the reference in free space, before the guard depth, m/s.
    pub free_speed_m_s: f64,
    /// Largest speed once the guard depth is passed or a contact was felt, m/s.
    pub contact_speed_m_s: f64,
    /// Stand-off before the estimated first contact where the slow part begins, m.
    pub standoff_m: f64,
    /// Standard deviations of the estimate added to the stand-off.
    pub sigmas: f64,
    /// Force magnitude that counts as a contact (the approach turns slow for good), N.
    pub contact_force_n: f64,
    /// Deceleration from the free speed to the contact speed, ending at the guard depth,
    /// m/s^2 (the reference lags its goal in proportion to the goal's speed, so a goal that
    /// slows gradually arrives with the tool at the contact speed, not past it).
    pub brake_m_s2: f64,
    /// In free space the command may not pass the guard depth until its lateral distance
    /// to the target is at most this, m: the tool lines up with the estimated axis first,
    /// then goes in (a tool that corrected a large lateral error on the way would meet the
    /// face beside the mouth).
    pub align_tolerance_m: f64,
}

msp_types::validated_serde!(ApproachConfig);

impl Default for ApproachConfig {
    /// 100 mm/s in free space, braking at 0.5 m/s^2 to 20 mm/s near and in contact, 5 mm
    /// stand-off plus 3 standard deviations, 2 N contact, lined up within 0.5 mm before the
    /// guard.
    fn default() -> Self {
        Self {
            free_speed_m_s: 0.1,
            contact_speed_m_s: 0.02,
            standoff_m: 5e-3,
            sigmas: 3.0,
            contact_force_n: 2.0,
            brake_m_s2: 0.5,
            align_tolerance_m: 5e-4,
        }
    }
}

impl ApproachConfig {
    /// Checks every value.
    ///
    /// # Errors
    /// [`ControlError::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_config("approach.free_speed_m_s", self.free_speed_m_s, 0.0, true)?;
        check_config(
            "approach.contact_speed_m_s",
            self.contact_speed_m_s,
            0.0,
            true,
        )?;
        if self.contact_speed_m_s > self.free_speed_m_s {
            return Err(ControlError::Config {
                field: "approach.contact_speed_m_s".into(),
                value: self.contact_speed_m_s,
                requirement: "must not exceed approach.free_speed_m_s",
            });
        }
        check_config("approach.standoff_m", self.standoff_m, 0.0, false)?;
        check_config("approach.sigmas", self.sigmas, 0.0, false)?;
        check_config("approach.contact_force_n", self.contact_force_n, 0.0, true)?;
        check_config("approach.brake_m_s2", self.brake_m_s2, 0.0, true)?;
        check_config(
            "approach.align_tolerance_m",
            self.align_tolerance_m,
            0.0,
            true,
        )?;
        Ok(())
    }
}

/// The state of one guarded approach.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuardedApproach {
    config: ApproachConfig,
    guard_depth_m: f64,
    /// The guard for a tool not lined up with the target ([`mouth_guard_depth`]).
    mouth_guard_depth_m: f64,
    /// A contact was felt: slow for good.
    touched: bool,
    /// The last command's depth had passed the guard.
    past_guard: bool,
}

impl GuardedApproach {
    /// An approach that turns slow at `guard_depth_m` (see [`guard_depth`]).
    ///
    /// # Errors
    /// When the config is invalid or the guard depth is not finite.
    pub fn new(config: ApproachConfig, guard_depth_m: f64) -> Result<Self> {
        config.validate()?;
        msp_types::error::check_all_finite("approach.guard_depth_m", [guard_depth_m].iter())?;
        Ok(Self {
            config,
            guard_depth_m,
            mouth_guard_depth_m: guard_depth_m,
            touched: false,
            past_guard: false,
        })
    }

    /// The settings.
    pub fn config(&self) -> &ApproachConfig {
        &self.config
    }

    /// The current guard depth, m.
    pub fn guard_depth_m(&self) -> f64 {
        self.guard_depth_m
    }

    /// Moves the guard (a new estimate); a non-finite depth is ignored. Once a contact was
    /// felt the approach stays slow wherever the guard moves; before, a guard moved deeper
    /// (a sharper estimate) lets it speed up again, braking to the new guard.
    pub fn set_guard_depth(&mut self, guard_depth_m: f64) {
        if guard_depth_m.is_finite() {
            self.guard_depth_m = guard_depth_m;
        }
    }

    /// Moves the guard for a tool not lined up with the target (see [`mouth_guard_depth`]);
    /// a non-finite depth is ignored. Until it is first set it equals the guard depth.
    pub fn set_mouth_guard_depth(&mut self, depth_m: f64) {
        if depth_m.is_finite() {
            self.mouth_guard_depth_m = depth_m;
        }
    }

    /// The guard for a tool not lined up with the target, m (never deeper than the guard).
    pub fn mouth_guard_depth_m(&self) -> f64 {
        self.mouth_guard_depth_m.min(self.guard_depth_m)
    }

    /// The guard that holds for a tool `lateral_offset_m` from the target's line: the guard
    /// depth once lined up (within `align_tolerance_m`), the mouth's guard before.
    pub fn guard_for(&self, lateral_offset_m: f64) -> f64 {
        if lateral_offset_m.abs() <= self.config.align_tolerance_m {
            self.guard_depth_m
        } else {
            self.mouth_guard_depth_m()
        }
    }

    /// Whether the approach is slow: a contact was felt, or the last command had passed the
    /// guard.
    pub fn engaged(&self) -> bool {
        self.touched || self.past_guard
    }

    /// The speed limit for this control period, given the depth the tool is heading to
    /// (`depth_m`: the command's), the measured force magnitude (`force_n`) and the command's
    /// lateral distance to the target's line (`lateral_offset_m`; the guard is the mouth's
    /// until it is lined up, [`GuardedApproach::guard_for`]), m/s: the free speed, braking to arrive at the guard depth at the contact
    /// speed (`v = min(v_free, sqrt(v_contact^2 + 2 a (guard - depth)))`), and the contact
    /// speed while the depth is past the guard and for good once a contact was felt.
    pub fn speed(&mut self, depth_m: f64, force_n: f64, lateral_offset_m: f64) -> f64 {
        let guard = self.guard_for(lateral_offset_m);
        let c = &self.config;
        self.touched |= force_n >= c.contact_force_n;
        self.past_guard = depth_m >= guard;
        if self.engaged() {
            return c.contact_speed_m_s;
        }
        let to_go = (guard - depth_m).max(0.0);
        let braking =
            (c.contact_speed_m_s * c.contact_speed_m_s + 2.0 * c.brake_m_s2 * to_go).sqrt();
        braking.min(c.free_speed_m_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msp_types::FeatureVector;
    use nalgebra::Vector6;

    /// Workpiece 1's reachable region: mouth at depth 0, +-10 mm, B at 80 mm.
    fn hole() -> HoleFeatures {
        HoleFeatures::from_vector(&FeatureVector::from_row_slice(&[
            0.0, 0.01, 0.08, 0.0, 0.0, -0.01,
        ]))
        .unwrap()
    }

    #[test]
    fn the_first_contact_is_the_wall_inside_the_mouth_and_the_face_beside_it() {
        let h = hole();
        assert!((first_contact_depth(&h, 0.0) - 0.08).abs() < 1e-12);
        // Half-width 10 mm (1 - d / 80 mm): 3 mm off the axis meets the wall at 56 mm.
        assert!((first_contact_depth(&h, 0.003) - 0.056).abs() < 1e-12);
        assert!((first_contact_depth(&h, -0.003) - 0.056).abs() < 1e-12);
        assert_eq!(first_contact_depth(&h, 0.012), 0.0);
        assert_eq!(first_contact_depth(&h, -0.02), 0.0);
    }

    #[test]
    fn the_guard_is_the_shallowest_contact_of_the_band_less_margins() {
        let belief = FeatureBelief::diagonal(
            hole().to_vector(),
            Vector6::new(1e-3, 1e-3, 2e-3, 1e-3, 1e-3, 1e-3),
        )
        .unwrap();
        // Band +-3 mm about the axis: 56 mm; less 3 x 2 mm and 5 mm.
        let c = ApproachConfig::default();
        let g = guard_depth(&belief, 0.0, &c).unwrap();
        assert!((g - (0.056 - 0.006 - 0.005)).abs() < 1e-12, "{g}");
        let bad = ApproachConfig {
            standoff_m: -1.0,
            ..c
        };
        assert!(guard_depth(&belief, 0.0, &bad).is_err());
        assert!(guard_depth(&belief, f64::NAN, &c).is_err());
    }

    #[test]
    fn the_approach_turns_slow_at_the_guard_and_for_good_at_a_contact() {
        let c = ApproachConfig::default();
        let mut a = GuardedApproach::new(c, 0.05).unwrap();
        assert_eq!(a.speed(0.0, 0.0, 0.0), c.free_speed_m_s);
        // Braking: (0.1^2 - 0.02^2) / (2 x 0.5) = 9.6 mm before the guard the free speed ends.
        assert_eq!(a.speed(0.05 - 0.0097, 1.0, 0.0), c.free_speed_m_s);
        let v = a.speed(0.05 - 0.004, 1.0, 0.0);
        assert!(
            (v - (0.02f64.powi(2) + 2.0 * 0.5 * 0.004).sqrt()).abs() < 1e-12,
            "{v}"
        );
        assert!(!a.engaged());
        assert_eq!(a.speed(0.05, 0.0, 0.0), c.contact_speed_m_s);
        assert!(a.engaged());
        // A sharper estimate moves the guard deeper: free again, braking to the new guard.
        a.set_guard_depth(1.0);
        assert_eq!(a.speed(0.05, 0.0, 0.0), c.free_speed_m_s);
        assert!(!a.engaged());
        let mut b = GuardedApproach::new(c, 0.05).unwrap();
        assert_eq!(b.speed(0.0, 2.5, 0.0), c.contact_speed_m_s);
        assert!(b.engaged());
        // After a contact the guard no longer matters.
        b.set_guard_depth(1.0);
        assert_eq!(b.speed(0.0, 0.0, 0.0), c.contact_speed_m_s);
        // Off the target's line the mouth's guard holds: slow past it, wherever the guard.
        let mut m = GuardedApproach::new(c, 0.08).unwrap();
        m.set_mouth_guard_depth(0.03);
        assert_eq!(m.mouth_guard_depth_m(), 0.03);
        assert_eq!(m.guard_for(0.01), 0.03);
        assert_eq!(m.guard_for(1e-4), 0.08);
        assert_eq!(m.speed(0.04, 0.0, 0.01), c.contact_speed_m_s);
        assert_eq!(m.speed(0.04, 0.0, 0.0), c.free_speed_m_s);
        let bad = ApproachConfig {
            contact_speed_m_s: 1.0,
            ..c
        };
        assert!(GuardedApproach::new(bad, 0.0).is_err());
        assert!(GuardedApproach::new(c, f64::INFINITY).is_err());
    }
}
