//! Position likelihoods: the end point `X_end` lies on the wall the robot collided with.
//!
//! [`SumOfDistances`] is (7)-(8): `d = |X - P| + |X - B|` (the paper's `d_up = d_a + d_b` for
//! wall `AB`, `d_down = d_c + d_b` for `CB`) against the wall length `mu_d = |PB|`,
//! `p = exp(-(d - mu_d)^2 / (2 sigma_d^2))`. As the brief notes, the residual `d - |PB|` is
//! second order in the perpendicular distance `h` of the point from the wall, about
//! `h^2 / 2 (1/d_p + 1/d_b)`; so `sigma_d` must be small (default 5 um, derivation in
//! `docs/equations.md`). [`Perpendicular`] is the selectable alternative: the perpendicular
//! distance to the wall segment, first order in `h`.
//!
//! Both read the measured end point through the contact model: the tip penetrates the wall by
//! `contact_offset_m + contact_compliance_m_per_n * F_n` on average (a constant part, and a
//! penalty contact's `F_n / k`), so the point is moved back by that offset along the
//! particle's inward wall normal before scoring (0 disables this). `F_n` is `|F_e|`: for a
//! wall contact its normal force, for a seat the whole push the hole bottom carries.
//!
//! A seat contact ([`Contact::Seat`], the tip at the apex touching both walls) says the tip is
//! *at* `B`: both models score it by `|X - B|` with `sigma_seat` (the point moved back along the
//! walls' mean normal). Scoring each wall's residual instead is one-sided: a particle whose `B`
//! lies deeper than the tip keeps the point near both of its walls and is barely penalised, so
//! a seated tool would pull the estimate of `B` deeper than the seat.

use core::marker::PhantomData;

use msp_types::error::{check_non_negative, check_positive};
use msp_types::{Contact, FeatureBelief, FeatureVector, Wall};
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use super::{Channel, Likelihood};
use crate::error::Result;
use crate::measurement::Measurement;
use crate::particle::{ContactFrames, WallFrame};

/// Which position likelihood the estimator uses.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PositionModel {
    /// The paper's (7)-(8): `d_a + d_b` against `|AB|` ([`SumOfDistances`]).
    #[default]
    SumOfDistances,
    /// Perpendicular distance to the wall segment ([`Perpendicular`]).
    Perpendicular,
}

/// Position-likelihood settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PositionConfig {
    /// The model used.
    pub model: PositionModel,
    /// `sigma_d` of (7), m: the standard deviation of `d - mu_d`. Default 5 um.
    pub sigma_d_m: f64,
    /// Standard deviation of the perpendicular distance for [`PositionModel::Perpendicular`],
    /// m. Default 0.2 mm.
    pub sigma_perpendicular_m: f64,
    /// Mean penetration of the tip into the wall at contact, m (the point is moved back by it
    /// along the wall normal). Default 0.1 mm.
    pub contact_offset_m: f64,
    /// Penetration per newton of normal force (`1 / k` of a penalty contact), m/N, added to
    /// `contact_offset_m`. Default 0 (the synthetic model's penetration does not depend on the
    /// force); msp-plant's default contact (`k = 1e5` N/m) is `1e-5` with an offset of 0.
    pub contact_compliance_m_per_n: f64,
    /// Standard deviation of the tip's distance from `B` at a seat contact, m. Default 0.1 mm.
    pub sigma_seat_m: f64,
}

impl Default for PositionConfig {
    /// The values derived from the synthetic contact model (penetration uniform in
    /// `[0, 0.2]` mm, position noise 0.05 mm per axis; derivation in `docs/equations.md`):
    /// `sigma_d = 5 um` (the RMS residual of the true triangle, 4.2 um), `sigma_perpendicular =
    /// 0.2 mm` (the measured 76 um widened against particle degeneracy at N = 1000),
    /// `contact_offset = 0.1 mm` (the mean penetration).
    fn default() -> Self {
        Self {
            model: PositionModel::SumOfDistances,
            sigma_d_m: 5e-6,
            sigma_perpendicular_m: 0.2e-3,
            contact_offset_m: 0.1e-3,
            contact_compliance_m_per_n: 0.0,
            sigma_seat_m: 0.1e-3,
        }
    }
}

impl PositionConfig {
    /// Checks every field.
    ///
    /// # Errors
    /// `OutOfRange`/`NonFinite` naming `position.sigma_d_m`, `position.sigma_perpendicular_m`
    /// `position.contact_offset_m` or `position.contact_compliance_m_per_n`.
    pub fn validate(&self) -> Result<()> {
        check_positive("position.sigma_d_m", self.sigma_d_m)?;
        check_positive("position.sigma_perpendicular_m", self.sigma_perpendicular_m)?;
        check_non_negative("position.contact_offset_m", self.contact_offset_m)?;
        check_non_negative(
            "position.contact_compliance_m_per_n",
            self.contact_compliance_m_per_n,
        )?;
        check_positive("position.sigma_seat_m", self.sigma_seat_m)?;
        Ok(())
    }

    /// The configured likelihood.
    ///
    /// # Errors
    /// As [`PositionConfig::validate`].
    pub fn build(&self) -> Result<PositionLikelihood> {
        self.validate()?;
        Ok(match self.model {
            PositionModel::SumOfDistances => PositionLikelihood::SumOfDistances(
                SumOfDistances::new(self.sigma_d_m, self.contact_offset_m)?
                    .with_compliance(self.contact_compliance_m_per_n)?
                    .with_seat_sigma(self.sigma_seat_m)?,
            ),
            PositionModel::Perpendicular => PositionLikelihood::Perpendicular(
                Perpendicular::new(self.sigma_perpendicular_m, self.contact_offset_m)?
                    .with_compliance(self.contact_compliance_m_per_n)?
                    .with_seat_sigma(self.sigma_seat_m)?,
            ),
        })
    }
}

/// The expected penetration of a contact: `base + compliance * F_n`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactOffset {
    /// Constant part, m.
    pub base: f64,
    /// Per newton of normal force, m/N.
    pub compliance: f64,
}

impl ContactOffset {
    /// The offset for measurement `m` (`base` without a contact).
    pub fn at(&self, m: &Measurement, _prior: &FeatureBelief) -> f64 {
        let f = m.force.norm();
        let normal_force = match m.contact {
            Some(Contact::Wall(_)) => f,
            // A seat: the hole bottom carries the push (the paper's workpieces seat on it), so
            // the tip sinks along the axis by the compliance times the whole force.
            Some(Contact::Seat) => f,
            None => 0.0,
        };
        let offset = self.base + self.compliance * normal_force;
        if offset.is_finite() {
            offset
        } else {
            self.base
        }
    }
}

/// The residual `|X - P| + |X - B| - |PB|` of (7)-(8) for wall `P B` of particle `z`, with
/// `X = x_end + offset n` (`n` the particle's inward wall normal). Non-negative; zero exactly
/// on the segment.
#[inline]
pub fn sum_of_distances_residual(
    z: &FeatureVector,
    x_end: &Vector2<f64>,
    wall: Wall,
    offset: f64,
) -> f64 {
    sum_of_distances_residual_in(&WallFrame::of(z, wall), x_end, offset)
}

/// [`sum_of_distances_residual`] on a precomputed wall frame.
#[inline]
pub fn sum_of_distances_residual_in(f: &WallFrame, x_end: &Vector2<f64>, offset: f64) -> f64 {
    let x = x_end + f.normal * offset;
    (x - f.rim).norm() + (x - f.b).norm() - f.length
}

/// The seat residual: the distance from `B` of the end point moved back by `offset` along the
/// mean inward normal of the two walls (`a` is `AB`'s frame, `c` `CB`'s).
#[inline]
pub fn seat_residual_in(a: &WallFrame, c: &WallFrame, x_end: &Vector2<f64>, offset: f64) -> f64 {
    let n = a.normal + c.normal;
    let norm = n.norm();
    let back = if norm > 0.0 {
        n * (offset / norm)
    } else {
        Vector2::zeros()
    };
    (x_end + back - a.b).norm()
}

/// The default seat `1 / (2 sigma_seat^2)`, for `sigma_seat = 0.1 mm`.
const DEFAULT_INV_TWO_VAR_SEAT: f64 = 0.5 / (0.1e-3 * 0.1e-3);

/// The perpendicular and along-wall residuals of `X = x_end + offset n` against wall `P B` of
/// particle `z`: `(h, e)` with `h` the signed distance from the wall line (positive inside the
/// hole) and `e >= 0` how far the foot of the perpendicular lies beyond the segment's ends.
#[inline]
pub fn perpendicular_residuals(
    z: &FeatureVector,
    x_end: &Vector2<f64>,
    wall: Wall,
    offset: f64,
) -> (f64, f64) {
    perpendicular_residuals_in(&WallFrame::of(z, wall), x_end, offset)
}

/// [`perpendicular_residuals`] on a precomputed wall frame.
#[inline]
pub fn perpendicular_residuals_in(f: &WallFrame, x_end: &Vector2<f64>, offset: f64) -> (f64, f64) {
    let v = x_end - f.rim;
    let along = v.dot(&f.along);
    let h = v.dot(&f.normal) + offset;
    let e = (-along).max(0.0) + (along - f.length).max(0.0);
    (h, e)
}

/// How a position model scores a contact point against one wall: the squared residual that
/// enters `exp(-r^2 / (2 sigma^2))`. The two models differ only here.
pub trait WallResidual {
    /// The config field of the model's standard deviation, for error messages.
    const SIGMA_FIELD: &'static str;
    /// The squared residual of `x_end` (moved back by `offset`) against wall frame `f`.
    fn squared(f: &WallFrame, x_end: &Vector2<f64>, offset: f64) -> f64;
}

/// The residual of (7)-(8): `d - mu_d = |X - P| + |X - B| - |PB|`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SumOfDistancesResidual;

impl WallResidual for SumOfDistancesResidual {
    const SIGMA_FIELD: &'static str = "position.sigma_d_m";
    #[inline]
    fn squared(f: &WallFrame, x_end: &Vector2<f64>, offset: f64) -> f64 {
        let r = sum_of_distances_residual_in(f, x_end, offset);
        r * r
    }
}

/// The perpendicular residual: `h^2 + e^2` from [`perpendicular_residuals`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PerpendicularResidual;

impl WallResidual for PerpendicularResidual {
    const SIGMA_FIELD: &'static str = "position.sigma_perpendicular_m";
    #[inline]
    fn squared(f: &WallFrame, x_end: &Vector2<f64>, offset: f64) -> f64 {
        let (h, e) = perpendicular_residuals_in(f, x_end, offset);
        h * h + e * e
    }
}

/// A position likelihood: `exp(-r^2 / (2 sigma^2))` with the residual `r` of the model `W` on
/// the collided wall, or the distance from `B` with `sigma_seat` for a seat; the contact point
/// is moved back by the expected penetration ([`ContactOffset`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PositionTerm<W> {
    inv_two_var: f64,
    inv_two_var_seat: f64,
    model: ContactOffset,
    offset: f64,
    reading: Option<(Vector2<f64>, Contact)>,
    residual: PhantomData<W>,
}

/// The paper's position likelihood (7)-(8): `N(d | mu_d, sigma_d^2)` unnormalised, with
/// `d = d_a + d_b` (`AB`) or `d_c + d_b` (`CB`) and `mu_d = |AB|` or `|CB|`.
pub type SumOfDistances = PositionTerm<SumOfDistancesResidual>;

/// Perpendicular-distance position likelihood (the alternative to (7)):
/// `exp(-(h^2 + e^2) / (2 sigma^2))` with `(h, e)` from [`perpendicular_residuals`].
pub type Perpendicular = PositionTerm<PerpendicularResidual>;

impl<W: WallResidual> PositionTerm<W> {
    /// With the model's standard deviation `sigma` (m: `sigma_d` for (7), the perpendicular
    /// distance's for the alternative) and the mean penetration `contact_offset` (m).
    ///
    /// # Errors
    /// `OutOfRange`/`NonFinite` naming the model's sigma field or `position.contact_offset_m`.
    pub fn new(sigma: f64, contact_offset: f64) -> Result<Self> {
        check_positive(W::SIGMA_FIELD, sigma)?;
        check_non_negative("position.contact_offset_m", contact_offset)?;
        Ok(Self {
            inv_two_var: 0.5 / (sigma * sigma),
            inv_two_var_seat: DEFAULT_INV_TWO_VAR_SEAT,
            model: ContactOffset {
                base: contact_offset,
                compliance: 0.0,
            },
            offset: contact_offset,
            reading: None,
            residual: PhantomData,
        })
    }
}

impl<W: WallResidual> PositionTerm<W> {
    /// Sets the standard deviation of the tip's distance from `B` at a seat contact, m.
    ///
    /// # Errors
    /// `OutOfRange`/`NonFinite` naming `position.sigma_seat_m`.
    pub fn with_seat_sigma(mut self, sigma_seat: f64) -> Result<Self> {
        check_positive("position.sigma_seat_m", sigma_seat)?;
        self.inv_two_var_seat = 0.5 / (sigma_seat * sigma_seat);
        Ok(self)
    }

    /// Adds a force-dependent penetration, `compliance` m per newton of normal force.
    ///
    /// # Errors
    /// `OutOfRange`/`NonFinite` naming `position.contact_compliance_m_per_n`.
    pub fn with_compliance(mut self, compliance: f64) -> Result<Self> {
        check_non_negative("position.contact_compliance_m_per_n", compliance)?;
        self.model.compliance = compliance;
        Ok(self)
    }

    /// The offset in use: the constant part, or after [`Likelihood::prepare`] the offset for
    /// that measurement's force.
    pub fn offset(&self) -> f64 {
        self.offset
    }

    /// `ln p(X_end | z)` for a given end point and contact: `-r^2 / (2 sigma^2)` on the
    /// collided wall, the distance from `B` for a seat, with the current
    /// [`offset`](Self::offset).
    #[inline]
    pub fn log_likelihood_at(
        &self,
        z: &FeatureVector,
        x_end: &Vector2<f64>,
        contact: Contact,
    ) -> f64 {
        self.log_likelihood_frames(&ContactFrames::of(z, contact), x_end)
    }

    /// As [`log_likelihood_at`](Self::log_likelihood_at) on precomputed wall frames.
    #[inline]
    pub fn log_likelihood_frames(&self, frames: &ContactFrames, x_end: &Vector2<f64>) -> f64 {
        match frames {
            ContactFrames::Wall(f) => -W::squared(f, x_end, self.offset) * self.inv_two_var,
            ContactFrames::Seat(a, c) => {
                let r = seat_residual_in(a, c, x_end, self.offset);
                -r * r * self.inv_two_var_seat
            }
        }
    }
}

impl<W: WallResidual> Likelihood for PositionTerm<W> {
    fn channel(&self) -> Channel {
        Channel::Touch
    }

    fn prepare(&mut self, m: &Measurement, prior: &FeatureBelief) -> bool {
        self.offset = self.model.at(m, prior);
        self.reading = m.contact.map(|c| (m.x_end, c));
        self.reading.is_some()
    }

    #[inline]
    fn log_likelihood(&self, z: &FeatureVector) -> f64 {
        match &self.reading {
            Some((x, c)) => self.log_likelihood_at(z, x, *c),
            None => 0.0,
        }
    }
}

/// The configured position likelihood (static dispatch over the two models).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PositionLikelihood {
    /// (7)-(8).
    SumOfDistances(SumOfDistances),
    /// The perpendicular-distance alternative.
    Perpendicular(Perpendicular),
}

impl PositionLikelihood {
    /// The model, its `1 / (2 sigma^2)` and the prepared offset, for the particle loops.
    pub(crate) fn wall_parameters(&self) -> (crate::soa::WallModel, f64, f64) {
        match self {
            Self::SumOfDistances(l) => (
                crate::soa::WallModel::SumOfDistances,
                l.inv_two_var,
                l.offset,
            ),
            Self::Perpendicular(l) => (
                crate::soa::WallModel::Perpendicular,
                l.inv_two_var,
                l.offset,
            ),
        }
    }

    /// The prepared reading `(X_end, contact)`, if any.
    pub fn reading(&self) -> Option<(Vector2<f64>, Contact)> {
        match self {
            Self::SumOfDistances(l) => l.reading,
            Self::Perpendicular(l) => l.reading,
        }
    }

    /// `ln p(X_end | z)` on precomputed wall frames of the prepared contact.
    #[inline]
    pub fn log_likelihood_frames(&self, frames: &ContactFrames, x_end: &Vector2<f64>) -> f64 {
        match self {
            Self::SumOfDistances(l) => l.log_likelihood_frames(frames, x_end),
            Self::Perpendicular(l) => l.log_likelihood_frames(frames, x_end),
        }
    }
}

impl Likelihood for PositionLikelihood {
    fn channel(&self) -> Channel {
        Channel::Touch
    }

    fn prepare(&mut self, m: &Measurement, prior: &FeatureBelief) -> bool {
        match self {
            Self::SumOfDistances(l) => l.prepare(m, prior),
            Self::Perpendicular(l) => l.prepare(m, prior),
        }
    }

    #[inline]
    fn log_likelihood(&self, z: &FeatureVector) -> f64 {
        match self {
            Self::SumOfDistances(l) => l.log_likelihood(z),
            Self::Perpendicular(l) => l.log_likelihood(z),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msp_types::HoleFeatures;

    fn hole() -> HoleFeatures {
        HoleFeatures::new(
            Vector2::new(0.0, 0.01),
            Vector2::new(0.08, 0.0),
            Vector2::new(0.0, -0.01),
        )
        .unwrap()
    }

    /// A point on wall `wall` at fraction `s` from the rim, moved `h` along the inward normal.
    fn point(t: &HoleFeatures, wall: Wall, s: f64, h: f64) -> Vector2<f64> {
        let (p, b) = t.wall(wall);
        p + (b - p) * s + t.inward_normal(wall) * h
    }

    #[test]
    fn a_point_on_the_wall_scores_highest() {
        let t = hole();
        let z = t.to_vector();
        let sod = SumOfDistances::new(10e-6, 0.0).unwrap();
        let perp = Perpendicular::new(80e-6, 0.0).unwrap();
        for wall in [Wall::Ab, Wall::Cb] {
            for s in [0.1, 0.5, 0.9] {
                let on = point(&t, wall, s, 0.0);
                let c = Contact::Wall(wall);
                assert!(sod.log_likelihood_at(&z, &on, c).abs() < 1e-12);
                assert!(perp.log_likelihood_at(&z, &on, c).abs() < 1e-12);
                let mut last_sod = 0.0;
                let mut last_perp = 0.0;
                for h in [0.1e-3, 0.3e-3, 1e-3, 3e-3] {
                    for sign in [1.0, -1.0] {
                        let off = point(&t, wall, s, sign * h);
                        let l1 = sod.log_likelihood_at(&z, &off, c);
                        let l2 = perp.log_likelihood_at(&z, &off, c);
                        assert!(l1 < 0.0 && l2 < 0.0);
                        if sign > 0.0 {
                            assert!(l1 < last_sod && l2 < last_perp, "falls with distance");
                            last_sod = l1;
                            last_perp = l2;
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn residuals_match_their_closed_forms() {
        let t = hole();
        let z = t.to_vector();
        let (p, b) = t.wall(Wall::Ab);
        let h = 0.4e-3;
        let s = 0.3;
        let x = point(&t, Wall::Ab, s, h);
        let da = (x - p).norm();
        let db = (x - b).norm();
        let r = sum_of_distances_residual(&z, &x, Wall::Ab, 0.0);
        assert!((r - (da + db - t.wall_length(Wall::Ab))).abs() < 1e-15);
        // Second order in h: h^2 / 2 (1/d_a + 1/d_b), to within a few percent.
        let approx = h * h / 2.0 * (1.0 / da + 1.0 / db);
        assert!((r / approx - 1.0).abs() < 0.01, "{r} vs {approx}");
        let (hp, e) = perpendicular_residuals(&z, &x, Wall::Ab, 0.0);
        assert!((hp - h).abs() < 1e-15 && e == 0.0);
        // The offset moves the point inward: a point penetrating by the offset scores as on.
        let pen = point(&t, Wall::Cb, 0.5, -0.1e-3);
        let (hp, _) = perpendicular_residuals(&z, &pen, Wall::Cb, 0.1e-3);
        assert!(hp.abs() < 1e-15);
        assert!(sum_of_distances_residual(&z, &pen, Wall::Cb, 0.1e-3) < 1e-15);
        // Beyond the segment ends the along-wall excess counts (first order for both).
        let beyond = b + (b - p).normalize() * 1e-3;
        let (hp, e) = perpendicular_residuals(&z, &beyond, Wall::Ab, 0.0);
        assert!(hp.abs() < 1e-15 && (e - 1e-3).abs() < 1e-15);
        assert!((sum_of_distances_residual(&z, &beyond, Wall::Ab, 0.0) - 2e-3).abs() < 1e-12);
        let before = p - (b - p).normalize() * 2e-3;
        let (_, e) = perpendicular_residuals(&z, &before, Wall::Ab, 0.0);
        assert!((e - 2e-3).abs() < 1e-15);
    }

    #[test]
    fn the_wall_is_the_measured_one_and_a_seat_is_the_distance_to_b() {
        let t = hole();
        let z = t.to_vector();
        let sod = SumOfDistances::new(10e-6, 0.0).unwrap();
        let on_ab = point(&t, Wall::Ab, 0.5, 0.0);
        // Scored against CB, a point on AB is far off.
        assert!(sod.log_likelihood_at(&z, &on_ab, Contact::Wall(Wall::Cb)) < -1e3);
        // A seat scores |X - B| with sigma_seat (0.1 mm by default), in both models.
        let perp = Perpendicular::new(80e-6, 0.0).unwrap();
        let x = t.b() - Vector2::new(0.1e-3, 0.0);
        for l in [
            sod.log_likelihood_at(&z, &x, Contact::Seat),
            perp.log_likelihood_at(&z, &x, Contact::Seat),
        ] {
            assert!((l + 0.5).abs() < 1e-9, "one sigma off B: {l}");
        }
        assert!(perp.log_likelihood_at(&z, t.b(), Contact::Seat).abs() < 1e-12);
        let wide = sod.with_seat_sigma(0.2e-3).unwrap();
        assert!((wide.log_likelihood_at(&z, &x, Contact::Seat) + 0.125).abs() < 1e-9);
        assert!(sod.with_seat_sigma(0.0).is_err());
    }

    #[test]
    fn a_seat_is_two_sided_in_depth() {
        // A particle whose B lies h deeper than the seated tip scores as badly as one h
        // shallower: the seat says the tip is at B, not merely inside the hole.
        let t = hole();
        let x = *t.b();
        for model in [PositionModel::SumOfDistances, PositionModel::Perpendicular] {
            let cfg = PositionConfig {
                model,
                contact_offset_m: 0.0,
                ..PositionConfig::default()
            };
            let l = cfg.build().unwrap();
            let score = |h: f64| {
                let z = t.translated(&Vector2::new(h, 0.0)).to_vector();
                match &l {
                    PositionLikelihood::SumOfDistances(m) => {
                        m.log_likelihood_at(&z, &x, Contact::Seat)
                    }
                    PositionLikelihood::Perpendicular(m) => {
                        m.log_likelihood_at(&z, &x, Contact::Seat)
                    }
                }
            };
            for h in [0.2e-3, 1e-3, 3e-3] {
                assert!(
                    (score(h) - score(-h)).abs() < 1e-9 * score(h).abs(),
                    "{model:?} {h}"
                );
                assert!(score(h) < score(h / 2.0));
            }
        }
    }

    #[test]
    fn compliance_adds_the_force_dependent_penetration() {
        let t = hole();
        let z = t.to_vector();
        let prior = FeatureBelief::diagonal(z, FeatureVector::repeat(1e-3)).unwrap();
        // A 6 N push into a 1e5 N/m wall penetrates 60 um.
        let n = t.inward_normal(Wall::Ab);
        let x_end = point(&t, Wall::Ab, 0.4, -60e-6);
        let m = Measurement {
            x_end,
            force: n * 6.0,
            contact: Some(Contact::Wall(Wall::Ab)),
            vision: None,
            vision_covariance: None,
        };
        let mut l = Perpendicular::new(20e-6, 0.0)
            .unwrap()
            .with_compliance(1e-5)
            .unwrap();
        assert_eq!(l.offset(), 0.0);
        assert!(l.prepare(&m, &prior));
        assert!((l.offset() - 60e-6).abs() < 1e-15);
        assert!(l.log_likelihood(&z).abs() < 1e-12);
        let mut s = SumOfDistances::new(5e-6, 0.0)
            .unwrap()
            .with_compliance(1e-5)
            .unwrap();
        assert!(s.prepare(&m, &prior));
        assert!(s.log_likelihood(&z).abs() < 1e-12);
        // A seat: the hole bottom carries the whole push, so the tip sinks by |F| / k.
        let seat = Measurement {
            contact: Some(Contact::Seat),
            ..m
        };
        assert!(l.prepare(&seat, &prior));
        assert!((l.offset() - 1e-5 * 6.0).abs() < 1e-12);
        assert!(
            Perpendicular::new(1e-4, 0.0)
                .unwrap()
                .with_compliance(-1.0)
                .is_err()
        );
        let cfg = PositionConfig {
            contact_compliance_m_per_n: f64::NAN,
            ..PositionConfig::default()
        };
        assert!(
            cfg.build()
                .unwrap_err()
                .to_string()
                .contains("contact_compliance_m_per_n")
        );
    }

    #[test]
    fn prepare_reads_the_contact() {
        let t = hole();
        let prior = FeatureBelief::diagonal(t.to_vector(), FeatureVector::repeat(1e-3)).unwrap();
        let mut l = PositionConfig::default().build().unwrap();
        assert_eq!(l.channel(), Channel::Touch);
        let mut m = Measurement::from_vision(Vector2::zeros(), t.to_vector());
        assert!(!l.prepare(&m, &prior));
        m.contact = Some(Contact::Wall(Wall::Ab));
        m.force = Vector2::new(-1.0, -3.0);
        m.x_end = point(&t, Wall::Ab, 0.5, 0.0);
        assert!(l.prepare(&m, &prior));
        let on = l.log_likelihood(&t.to_vector());
        let moved = l.log_likelihood(&t.translated(&Vector2::new(0.0, 1e-3)).to_vector());
        assert!(on > moved);
        let mut cfg = PositionConfig {
            model: PositionModel::Perpendicular,
            ..PositionConfig::default()
        };
        assert!(matches!(
            cfg.build().unwrap(),
            PositionLikelihood::Perpendicular(_)
        ));
        cfg.sigma_d_m = 0.0;
        assert!(
            cfg.build()
                .unwrap_err()
                .to_string()
                .contains("position.sigma_d_m")
        );
        cfg.sigma_d_m = 1e-5;
        cfg.contact_offset_m = -1.0;
        assert!(
            cfg.build()
                .unwrap_err()
                .to_string()
                .contains("contact_offset_m")
        );
        assert!(Perpendicular::new(f64::NAN, 0.0).is_err());
    }
}
