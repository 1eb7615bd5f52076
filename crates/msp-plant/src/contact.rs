//! Penalty contact with regularised Coulomb friction between the tool tip and the hole.
//!
//! The tip is a point; the boundaries of the reachable [`Region`] (both walls, the floor) and
//! the workpiece's top face beside the mouth are rigid surfaces made compliant by a penalty:
//! for penetration `pen > 0` along the outward normal `n`, the normal force on the tool is
//! `F_n = max(0, k pen + c pen')` along `-n` (a spring-damper that never pulls), and the
//! friction force along the tangent `t` is `-clamp(mu F_n v_t / v_s, -mu F_n, mu F_n)`: Coulomb
//! friction regularised by a linear stick region of width `v_s`, so the contact force always
//! lies in the friction cone `|F_t| <= mu F_n`. The seat is the apex, where both walls (and,
//! for the paper's workpieces, the floor) push at once: that is what lets the axial preload
//! build. The world integrates the stick region's steep slope `mu F_n / v_s` implicitly (see
//! [`crate::world`]), so the explicit step limit `2 m_eff v_s / (mu F_n)` does not apply.
//!
//! Self-locking: a taper wedges when `mu > tan(alpha)` (0.3 against 0.125 here). The
//! regularised model has no true static friction, so a released, wedged tool creeps out at a
//! speed of order `v_s` times the ratio of the tangential load to `mu F_n` instead of staying
//! locked, and a pushed one creeps to the frictionless equilibrium.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use msp_types::{Contact, Wall};

use crate::error::{Result, non_negative, positive};
use crate::workpiece::Region;

/// Contact parameters, validated on deserialisation ([`ContactConfig::validate`]; a missing
/// field takes its default, an unknown one is refused).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawContactConfig")]
pub struct ContactConfig {
    /// Penalty stiffness `k`, N/m. The default `1e5` gives 0.1 mm of penetration at 10 N.
    pub stiffness_n_m: f64,
    /// Penalty damping `c`, N s/m (the default 50 damps the tip's wall contact at about a
    /// quarter of critical for the default arm's effective tip mass of about 0.1 kg).
    pub damping_n_s_m: f64,
    /// Coulomb friction coefficient `mu` (default 0.3, the friction angle `atan(mu) = 0.29`
    /// rad the classifier and the force likelihood (9) assume).
    pub friction_coefficient: f64,
    /// Width `v_s` of the linear stick region of the regularised friction, m/s.
    pub stick_velocity_m_s: f64,
}

impl Default for ContactConfig {
    fn default() -> Self {
        Self {
            stiffness_n_m: 1e5,
            damping_n_s_m: 50.0,
            friction_coefficient: 0.3,
            stick_velocity_m_s: 1e-4,
        }
    }
}

/// The wire form of a [`ContactConfig`], before validation.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
struct RawContactConfig {
    stiffness_n_m: f64,
    damping_n_s_m: f64,
    friction_coefficient: f64,
    stick_velocity_m_s: f64,
}

impl Default for RawContactConfig {
    fn default() -> Self {
        let ContactConfig {
            stiffness_n_m,
            damping_n_s_m,
            friction_coefficient,
            stick_velocity_m_s,
        } = ContactConfig::default();
        RawContactConfig {
            stiffness_n_m,
            damping_n_s_m,
            friction_coefficient,
            stick_velocity_m_s,
        }
    }
}

impl TryFrom<RawContactConfig> for ContactConfig {
    type Error = crate::PlantError;
    fn try_from(r: RawContactConfig) -> Result<Self> {
        let config = ContactConfig {
            stiffness_n_m: r.stiffness_n_m,
            damping_n_s_m: r.damping_n_s_m,
            friction_coefficient: r.friction_coefficient,
            stick_velocity_m_s: r.stick_velocity_m_s,
        };
        config.validate()?;
        Ok(config)
    }
}

impl ContactConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// [`crate::PlantError::InvalidConfig`] naming the field (`contact.stiffness_n_m` must be
    /// positive, damping and friction non-negative, the stick velocity positive).
    pub fn validate(&self) -> Result<()> {
        positive("contact.stiffness_n_m", self.stiffness_n_m)?;
        non_negative("contact.damping_n_s_m", self.damping_n_s_m)?;
        non_negative("contact.friction_coefficient", self.friction_coefficient)?;
        positive("contact.stick_velocity_m_s", self.stick_velocity_m_s)?;
        Ok(())
    }
}

/// Which surface a contact is with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Boundary {
    /// A hole wall (`AB` on the +lateral side, `CB` on the other).
    Wall(Wall),
    /// The hole bottom.
    Floor,
    /// The workpiece's top face beside the mouth.
    Top,
}

/// One penetrated boundary, with its normal force.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ActiveContact {
    /// The surface.
    pub boundary: Boundary,
    /// Unit outward normal of the reachable region (the normal force is along `-normal`).
    pub normal: Vector2<f64>,
    /// Penetration, m (> 0).
    pub penetration_m: f64,
    /// Normal force magnitude `F_n >= 0`, N.
    pub normal_force_n: f64,
}

impl ActiveContact {
    /// Unit tangent (the normal turned by +90 degrees).
    #[inline]
    pub fn tangent(&self) -> Vector2<f64> {
        Vector2::new(-self.normal[1], self.normal[0])
    }
}

/// Every contact of one step, in a fixed-size buffer (at most the two walls, the floor and the
/// top face).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ContactSet {
    items: [Option<ActiveContact>; 4],
    len: usize,
}

impl ContactSet {
    fn push(&mut self, c: ActiveContact) {
        if self.len < self.items.len() {
            self.items[self.len] = Some(c);
            self.len += 1;
        }
    }

    /// The active contacts.
    pub fn iter(&self) -> impl Iterator<Item = &ActiveContact> {
        self.items[..self.len].iter().flatten()
    }

    /// Number of active contacts.
    pub fn len(&self) -> usize {
        self.len
    }

    /// No contact.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Whether a boundary is penetrated.
    pub fn touches(&self, b: Boundary) -> bool {
        self.iter().any(|c| c.boundary == b)
    }

    /// The sum of the normal forces on the tool, `sum -F_n n`, N.
    pub fn normal_force(&self) -> Vector2<f64> {
        self.iter()
            .fold(Vector2::zeros(), |f, c| f - c.normal * c.normal_force_n)
    }

    /// The elastic energy stored in the penalty springs, `sum k pen^2 / 2`, J.
    pub fn spring_energy(&self, stiffness: f64) -> f64 {
        self.iter()
            .map(|c| 0.5 * stiffness * c.penetration_m * c.penetration_m)
            .sum()
    }

    /// The largest penetration, m (0 without contact).
    pub fn max_penetration(&self) -> f64 {
        self.iter().map(|c| c.penetration_m).fold(0.0, f64::max)
    }

    /// What the contacts are, geometrically (the ground truth, never used for a sensor frame):
    /// both walls or the floor is the seat, one wall is that wall; the top face alone is
    /// `None`.
    pub fn truth(&self) -> Option<Contact> {
        let ab = self.touches(Boundary::Wall(Wall::Ab));
        let cb = self.touches(Boundary::Wall(Wall::Cb));
        if (ab && cb) || self.touches(Boundary::Floor) {
            Some(Contact::Seat)
        } else if ab {
            Some(Contact::Wall(Wall::Ab))
        } else if cb {
            Some(Contact::Wall(Wall::Cb))
        } else {
            None
        }
    }
}

/// Finds the penetrated boundaries for a tip at `p` (object frame) moving at `v_rel` relative
/// to the object, with the normal forces of the penalty law.
///
/// Above the mouth (`a . p <= 0`) nothing is touched. Below it, a wall penetrated deeper than
/// the tip's depth under the mouth is read as the top face beside the mouth instead (the
/// nearest surface of the solid).
pub fn detect(
    region: &Region,
    cfg: &ContactConfig,
    p: &Vector2<f64>,
    v_rel: &Vector2<f64>,
) -> ContactSet {
    let mut set = ContactSet::default();
    let depth = region.axis.dot(p);
    if depth <= 0.0 {
        return set;
    }
    let add = |set: &mut ContactSet, boundary, normal: Vector2<f64>, pen: f64| {
        let f = (cfg.stiffness_n_m * pen + cfg.damping_n_s_m * normal.dot(v_rel)).max(0.0);
        set.push(ActiveContact {
            boundary,
            normal,
            penetration_m: pen,
            normal_force_n: f,
        });
    };
    let mut top = false;
    for wall in [Wall::Ab, Wall::Cb] {
        let hp = region.wall(wall);
        let pen = hp.outside(p);
        if pen > 0.0 {
            if pen > depth {
                top = true;
            } else {
                add(&mut set, Boundary::Wall(wall), hp.normal, pen);
            }
        }
    }
    if top {
        add(&mut set, Boundary::Top, region.axis, depth);
    }
    let pen = region.floor.outside(p);
    if pen > 0.0 {
        add(&mut set, Boundary::Floor, region.floor.normal, pen);
    }
    set
}

/// The friction force of one contact for a tangential velocity `v_t` (relative to the
/// object): `-clamp(mu F_n v_t / v_s, -mu F_n, mu F_n)` along the tangent.
#[inline]
pub fn friction_force(c: &ActiveContact, cfg: &ContactConfig, v_t: f64) -> Vector2<f64> {
    let limit = cfg.friction_coefficient * c.normal_force_n;
    let f = (limit * v_t / cfg.stick_velocity_m_s).clamp(-limit, limit);
    -c.tangent() * f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_is_validated_as_it_is_read() {
        let json = serde_json::to_string(&ContactConfig::default()).unwrap();
        let back: ContactConfig = serde_json::from_str(&json).unwrap();
        assert_eq!(back, ContactConfig::default());
        let c: ContactConfig = serde_json::from_str(r#"{"damping_n_s_m": 20}"#).unwrap();
        assert_eq!((c.damping_n_s_m, c.stiffness_n_m), (20.0, 1e5));
        for (json, field) in [
            (r#"{"stiffness_n_m": 0}"#, "contact.stiffness_n_m"),
            (r#"{"damping_n_s_m": -1}"#, "contact.damping_n_s_m"),
            (
                r#"{"friction_coefficient": -0.3}"#,
                "contact.friction_coefficient",
            ),
            (r#"{"stick_velocity_m_s": 0}"#, "contact.stick_velocity_m_s"),
        ] {
            let e = serde_json::from_str::<ContactConfig>(json)
                .unwrap_err()
                .to_string();
            assert!(e.contains(field), "{json}: {e}");
        }
        assert!(serde_json::from_str::<ContactConfig>(r#"{"mu": 0.3}"#).is_err());
    }
    use crate::workpiece::{Workpiece, WorkpieceConfig};
    use proptest::prelude::*;

    fn hole() -> Workpiece {
        Workpiece::new(&WorkpieceConfig::paper_1()).unwrap()
    }

    #[test]
    fn free_inside_and_above() {
        let w = hole();
        let cfg = ContactConfig::default();
        assert!(
            detect(
                w.region(),
                &cfg,
                &Vector2::new(0.04, 0.0),
                &Vector2::zeros()
            )
            .is_empty()
        );
        assert!(
            detect(
                w.region(),
                &cfg,
                &Vector2::new(-0.01, 0.05),
                &Vector2::zeros()
            )
            .is_empty()
        );
    }

    #[test]
    fn wall_penetration_gives_k_pen_along_the_inward_normal() {
        let w = hole();
        let cfg = ContactConfig::default();
        let f = w.features();
        // A point 0.1 mm outside the middle of wall AB.
        let mid = (f.a() + f.b()) * 0.5;
        let n = w.region().wall_ab.normal;
        let p = mid + n * 1e-4;
        let set = detect(w.region(), &cfg, &p, &Vector2::zeros());
        assert_eq!(set.len(), 1);
        assert_eq!(set.truth(), Some(Contact::Wall(Wall::Ab)));
        let force = set.normal_force();
        assert!(
            (force - f.inward_normal(Wall::Ab) * 10.0).norm() < 1e-9,
            "{force}"
        );
        assert!((set.spring_energy(cfg.stiffness_n_m) - 0.5 * 1e5 * 1e-8).abs() < 1e-15);
        // Moving out of the wall at 1 m/s would make the damper pull: clamped to zero.
        let set = detect(w.region(), &cfg, &p, &(-n));
        assert_eq!(set.normal_force(), Vector2::zeros());
    }

    #[test]
    fn the_seat_touches_both_walls_and_the_floor() {
        let w = hole();
        let cfg = ContactConfig::default();
        let p = w.features().b() + Vector2::new(1e-4, 0.0);
        let set = detect(w.region(), &cfg, &p, &Vector2::zeros());
        assert_eq!(set.len(), 3);
        assert_eq!(set.truth(), Some(Contact::Seat));
        let f = set.normal_force();
        assert!(f[0] < 0.0 && f[1].abs() < 1e-9, "axial push back: {f}");
    }

    #[test]
    fn beside_the_mouth_is_the_top_face() {
        let w = hole();
        let cfg = ContactConfig::default();
        let set = detect(
            w.region(),
            &cfg,
            &Vector2::new(1e-4, 0.02),
            &Vector2::zeros(),
        );
        assert_eq!(set.len(), 1);
        assert!(set.touches(Boundary::Top));
        assert_eq!(set.truth(), None);
        assert!((set.normal_force() - Vector2::new(-10.0, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn bad_contact_configs() {
        let c = ContactConfig {
            stiffness_n_m: 0.0,
            ..ContactConfig::default()
        };
        assert!(
            c.validate()
                .unwrap_err()
                .to_string()
                .contains("contact.stiffness_n_m")
        );
        let c = ContactConfig {
            friction_coefficient: -0.1,
            ..ContactConfig::default()
        };
        assert!(c.validate().is_err());
        assert!(ContactConfig::default().validate().is_ok());
    }

    proptest! {
        #[test]
        fn prop_contact_force_lies_in_the_friction_cone_and_friction_opposes_sliding(
            pen in 1e-7f64..1e-3, s in 0.05f64..0.95, vt in -0.1f64..0.1, vn in -0.01f64..0.01,
            mu in 0.0f64..1.0,
        ) {
            let w = hole();
            let cfg = ContactConfig { friction_coefficient: mu, ..ContactConfig::default() };
            let f = w.features();
            let n = w.region().wall_cb.normal;
            let p = f.c() + (f.b() - f.c()) * s + n * pen;
            let c0 = detect(w.region(), &cfg, &p, &Vector2::zeros());
            prop_assert_eq!(c0.truth(), Some(Contact::Wall(Wall::Cb)));
            let c = c0.iter().next().copied().unwrap();
            let t = c.tangent();
            let v = t * vt + n * vn;
            let set = detect(w.region(), &cfg, &p, &v);
            let c = set.iter().next().copied().unwrap();
            let ff = friction_force(&c, &cfg, t.dot(&v));
            let total = set.normal_force() + ff;
            let f_n = -total.dot(&n);
            let f_t = total.dot(&t);
            prop_assert!(f_n >= 0.0);
            prop_assert!(f_t.abs() <= mu * f_n * (1.0 + 1e-12) + 1e-15);
            // Friction opposes the tangential velocity.
            prop_assert!(ff.dot(&t) * vt <= 0.0);
            if vt.abs() > cfg.stick_velocity_m_s {
                prop_assert!((f_t.abs() - mu * f_n).abs() <= 1e-9 * (1.0 + f_n), "sliding: on the cone");
            }
        }
    }
}
