//! Recovery when the tool lands on the face beside the mouth: recognise the landing from the
//! contact's depth, then search along the face at a light force until the tool drops into
//! the mouth, within a bound on the search's reach and time.
//!
//! An axial contact is classified as the seat whether it is the floor at `B` or the face
//! beside the mouth: the force direction alone cannot tell them apart. Its depth can: the face
//! lies at the rim's depth, the seat a hole's depth beyond it. [`FaceSearch::landed`] calls an
//! axial contact a face landing when it lies shallower than the estimated `B` by more than a
//! margin (a stand-off plus some standard deviations of `B`'s depth) and no deeper than the
//! estimated rim by that margin. The search then sweeps the lateral axis in legs of growing
//! reach about the landing point (`+s, -2s, +3s, ...`), each leg held for a time in
//! proportion to its length (friction on the face holds the tool until the impedance's spring
//! has built up the friction force, so the tool's arrival is no signal), pressing on the face
//! with a light force, and ends when the tool has dropped past the face by `entered_m` (the hole is
//! under the tool: the caller moves its belief there), or gives up after `max_time_s` or
//! once a leg would reach beyond `max_reach_m`.

use serde::{Deserialize, Serialize};

use crate::error::{Result, check_config};

/// Settings of the face search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default, remote = "Self")]
pub struct FaceSearchConfig {
    /// Search at all.
    pub enabled: bool,
    /// A contact this much shallower than the estimated `B` (plus `sigmas` standard
    /// deviations of its depth) and no deeper than the estimated rim by as much is the face,
    /// m.
    pub depth_margin_m: f64,
    /// Standard deviations of `B`'s depth added to the margin.
    pub sigmas: f64,
    /// Growth of the sweep's reach per leg, m.
    pub step_m: f64,
    /// The sweep's largest reach from the landing point, m.
    pub max_reach_m: f64,
    /// How long each millimetre of a leg is held, s/m (a leg of `d` metres lasts
    /// `d * leg_time_s_per_m + leg_dwell_s`): the legs are timed, not judged by the tool's
    /// arrival, since friction on the face holds the tool until the impedance's spring has
    /// built up the friction force.
    pub leg_time_s_per_m: f64,
    /// Time added to every leg, s.
    pub leg_dwell_s: f64,
    /// The search's longest duration, s.
    pub max_time_s: f64,
    /// The desired force on the face while searching, N (light: the tool slides).
    pub force_n: f64,
    /// The tool has dropped into the mouth once it is this much deeper than the face, m.
    pub entered_m: f64,
    /// How many searches one task may start.
    pub max_searches: u32,
}

msp_types::validated_serde!(FaceSearchConfig);

impl Default for FaceSearchConfig {
    /// On; the face when 5 mm plus 3 standard deviations short of `B`; legs growing by 2 mm
    /// up to 30 mm, each held 50 ms per mm plus 0.1 s; at most 3 s at 3 N; entered 3 mm past
    /// the face; two searches per task.
    fn default() -> Self {
        Self {
            enabled: true,
            depth_margin_m: 5e-3,
            sigmas: 3.0,
            step_m: 2e-3,
            max_reach_m: 0.03,
            leg_time_s_per_m: 50.0,
            leg_dwell_s: 0.1,
            max_time_s: 3.0,
            force_n: 3.0,
            entered_m: 3e-3,
            max_searches: 2,
        }
    }
}

impl FaceSearchConfig {
    /// Checks every value.
    ///
    /// # Errors
    /// [`crate::ControlError::Config`] naming the field.
    pub fn validate(&self) -> Result<()> {
        check_config(
            "face_search.depth_margin_m",
            self.depth_margin_m,
            0.0,
            false,
        )?;
        check_config("face_search.sigmas", self.sigmas, 0.0, false)?;
        check_config("face_search.step_m", self.step_m, 0.0, true)?;
        check_config("face_search.max_reach_m", self.max_reach_m, 0.0, true)?;
        check_config("face_search.max_time_s", self.max_time_s, 0.0, true)?;
        check_config(
            "face_search.leg_time_s_per_m",
            self.leg_time_s_per_m,
            0.0,
            false,
        )?;
        check_config("face_search.leg_dwell_s", self.leg_dwell_s, 0.0, false)?;
        check_config("face_search.force_n", self.force_n, 0.0, true)?;
        check_config("face_search.entered_m", self.entered_m, 0.0, true)?;
        Ok(())
    }
}

/// What the search asks for this period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SearchStep {
    /// Keep pressing on the face at this lateral position, m.
    Sweep {
        /// The lateral target.
        lateral_m: f64,
    },
    /// The tool dropped into the mouth at this lateral position, m: the search is over.
    Entered {
        /// Where it entered.
        lateral_m: f64,
    },
    /// The bound on time or reach was met without finding the mouth.
    GaveUp,
}

/// One search along the face.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceSearch {
    config: FaceSearchConfig,
    started_s: f64,
    face_depth_m: f64,
    origin_m: f64,
    leg: u32,
    leg_started_s: f64,
}

impl FaceSearch {
    /// Whether an axial contact at depth `depth_m` is a landing on the face, given the
    /// estimated depths of `B` and of the rim and the standard deviation of `B`'s depth.
    pub fn landed(
        config: &FaceSearchConfig,
        depth_m: f64,
        target_depth_m: f64,
        rim_depth_m: f64,
        target_depth_std_m: f64,
    ) -> bool {
        let margin = config.depth_margin_m + config.sigmas * target_depth_std_m;
        config.enabled && depth_m < target_depth_m - margin && depth_m <= rim_depth_m + margin
    }

    /// A search from a landing at depth `face_depth_m` and lateral position `origin_m` at
    /// time `t`.
    ///
    /// # Errors
    /// When the config is invalid or an input is not finite.
    pub fn start(
        config: FaceSearchConfig,
        t: f64,
        face_depth_m: f64,
        origin_m: f64,
    ) -> Result<Self> {
        config.validate()?;
        msp_types::error::check_all_finite(
            "face_search.start",
            [t, face_depth_m, origin_m].iter(),
        )?;
        Ok(Self {
            config,
            started_s: t,
            face_depth_m,
            origin_m,
            leg: 1,
            leg_started_s: t,
        })
    }

    /// The depth of the face where the tool landed, m.
    pub fn face_depth_m(&self) -> f64 {
        self.face_depth_m
    }

    /// The lateral target of the current leg: `+s, -2s, +3s, ...` about the landing point.
    pub fn leg_target_m(&self) -> f64 {
        let reach = self.config.step_m * f64::from(self.leg);
        let side = if self.leg % 2 == 1 { 1.0 } else { -1.0 };
        self.origin_m + side * reach
    }

    /// How long the current leg lasts, s: its length (from the previous leg's end, or from the
    /// landing point for the first) times `leg_time_s_per_m`, plus `leg_dwell_s`.
    pub fn leg_duration_s(&self) -> f64 {
        let length =
            self.config.step_m * f64::from(if self.leg == 1 { 1 } else { 2 * self.leg - 1 });
        length * self.config.leg_time_s_per_m + self.config.leg_dwell_s
    }

    /// One period of the search, given the time and the tool's depth and lateral position.
    /// The legs are timed ([`FaceSearch::leg_duration_s`]).
    pub fn step(&mut self, t: f64, depth_m: f64, lateral_m: f64) -> SearchStep {
        if depth_m > self.face_depth_m + self.config.entered_m {
            return SearchStep::Entered { lateral_m };
        }
        if t - self.started_s > self.config.max_time_s {
            return SearchStep::GaveUp;
        }
        if t - self.leg_started_s >= self.leg_duration_s() {
            self.leg += 1;
            self.leg_started_s = t;
            if self.config.step_m * f64::from(self.leg) > self.config.max_reach_m {
                return SearchStep::GaveUp;
            }
        }
        SearchStep::Sweep {
            lateral_m: self.leg_target_m(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_contact_at_the_rim_far_short_of_b_is_the_face() {
        let c = FaceSearchConfig::default();
        // B estimated at 400 mm (std 1 mm), the rim at 320 mm.
        assert!(FaceSearch::landed(&c, 0.320, 0.400, 0.320, 1e-3));
        assert!(
            FaceSearch::landed(&c, 0.327, 0.400, 0.320, 1e-3),
            "within the margin"
        );
        // The seat, or a wall deep inside the hole: not the face.
        assert!(!FaceSearch::landed(&c, 0.399, 0.400, 0.320, 1e-3));
        assert!(!FaceSearch::landed(&c, 0.360, 0.400, 0.320, 1e-3));
        // A wide belief widens the margin: a contact 6 mm short of B at 10 mm std may be B.
        assert!(!FaceSearch::landed(&c, 0.394, 0.400, 0.390, 1e-2));
        let off = FaceSearchConfig {
            enabled: false,
            ..c
        };
        assert!(!FaceSearch::landed(&off, 0.320, 0.400, 0.320, 1e-3));
    }

    #[test]
    fn the_sweep_alternates_with_growing_reach_and_ends_on_a_drop_or_a_bound() {
        let c = FaceSearchConfig::default();
        let mut s = FaceSearch::start(c, 1.0, 0.320, 0.012).unwrap();
        // Leg 1: +2 mm for 2 mm x 50 ms/mm + 0.1 s = 0.2 s; leg 2: 6 mm of travel, 0.4 s.
        assert!((s.leg_duration_s() - 0.2).abs() < 1e-12);
        let mut t = 1.0;
        let mut legs = Vec::new();
        while legs.len() < 4 {
            t += 1e-3;
            match s.step(t, 0.320, 0.012) {
                SearchStep::Sweep { lateral_m } => {
                    if legs.last() != Some(&lateral_m) {
                        legs.push(lateral_m);
                    }
                }
                other => panic!("{other:?} at {t}"),
            }
        }
        let expected = [0.012 + 0.002, 0.012 - 0.004, 0.012 + 0.006, 0.012 - 0.008];
        for (l, e) in legs.iter().zip(expected) {
            assert!((l - e).abs() < 1e-12, "{legs:?}");
        }
        // The fourth leg began after 0.2 + 0.4 + 0.6 s (legs of 2, 6 and 10 mm of travel).
        assert!((t - 2.2).abs() < 5e-3, "{t}");
        // Dropping 3 mm past the face: entered, where the tool is.
        assert_eq!(
            s.step(t, 0.3235, 0.0095),
            SearchStep::Entered { lateral_m: 0.0095 }
        );
        // Time runs out.
        assert_eq!(s.step(4.1, 0.320, 0.0), SearchStep::GaveUp);
        // Reach runs out before the time when the legs are quick: the 16th leg would reach
        // 32 mm.
        let quick = FaceSearchConfig {
            leg_time_s_per_m: 0.0,
            leg_dwell_s: 0.001,
            ..c
        };
        let mut r = FaceSearch::start(quick, 0.0, 0.320, 0.0).unwrap();
        let mut gave_up = false;
        for n in 0..100 {
            if r.step(n as f64 * 1e-3, 0.320, 0.0) == SearchStep::GaveUp {
                gave_up = true;
                break;
            }
            assert!(r.leg_target_m().abs() <= c.max_reach_m + 1e-12);
        }
        assert!(gave_up);
        assert!(FaceSearch::start(c, f64::NAN, 0.32, 0.0).is_err());
        let bad = FaceSearchConfig { step_m: 0.0, ..c };
        assert!(FaceSearch::start(bad, 0.0, 0.32, 0.0).is_err());
    }
}
