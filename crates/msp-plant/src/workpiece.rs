//! The uncertain object's cross-section: the hole as the region the tool tip can reach.
//!
//! The hole is a truncated cone with a flat bottom (section 5.2.1); the tool is tapered and
//! held along the insertion axis (base x). In the object frame (origin at the centre of the
//! hole mouth, x along the insertion depth before tilt, y lateral) the hole's axis is turned
//! by `tilt_rad`: `a = (cos t, sin t)`, lateral `l = (-sin t, cos t)`, and its walls lean in
//! at `alpha = atan((r_top - r_bottom) / depth)`.
//!
//! **Reachable region.** A tool whose taper `beta` does not exceed the walls' angles to its
//! own axis (`beta <= alpha - |t|`) touches a wall first with a corner of its tip face, so the
//! set of tip-centre positions it can reach is bounded by the hole walls translated inwards by
//! the tip radius `r_tool` along the base lateral axis, and by the floor moved back by
//! `r_tool |sin t|` (the deeper tip corner). Its vertices are the features `X_d` of (1):
//! `A` and `C` where the translated walls cross the mouth line `a . p = 0` (`A` on the
//! +lateral side), and `B` where the tip stops when the tool is seated: the apex where the
//! translated walls meet, or, when the floor is reached first (a hole bottom wider than the
//! tool tip), the centre of the flat floor between them (then the features' walls `AB`, `CB`
//! are the chords from the rim to that centre, and the physical walls end at the floor corners).
//! With the paper's workpieces the tip and the hole bottom have the same diameter, so the
//! translated walls meet exactly on the floor and `B` is the centre of the hole bottom.

use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

use msp_types::{HoleFeatures, Wall};

use crate::error::{PlantError, Result, finite, non_negative, positive};

/// The sizes of a workpiece (hole) and its operating tool, as read from a config.
/// [`Workpiece::new`] validates them and derives the reachable region. Lengths in m, angles
/// in rad. The default is workpiece 1 of section 5.2.1.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorkpieceConfig {
    /// Hole depth from the mouth to the flat bottom, m.
    pub hole_depth_m: f64,
    /// Hole diameter at the bottom, m.
    pub hole_bottom_diameter_m: f64,
    /// Hole diameter at the mouth (top), m.
    pub hole_top_diameter_m: f64,
    /// Tilt of the hole's axis from the insertion axis, rad (positive turns the bottom
    /// towards +lateral). Zero for the paper's workpieces.
    pub tilt_rad: f64,
    /// Diameter of the tool's tip face (its narrow, inserted end), m.
    pub tool_tip_diameter_m: f64,
    /// Half-angle of the tool's taper, rad (it widens away from the tip).
    pub tool_taper_rad: f64,
}

impl Default for WorkpieceConfig {
    /// Workpiece 1 of section 5.2.1.
    fn default() -> Self {
        Self::paper_1()
    }
}

impl WorkpieceConfig {
    /// Workpiece 1 of 5.2.1: hole 80 mm deep, 20 mm at the bottom, 40 mm at the top; tool 1
    /// with a 20 mm tip and the printed taper 0.12 rad. The walls' angle from the sizes is
    /// `atan(10 / 80) = 0.1244` rad (the paper rounds to 0.12); the reachable triangle has
    /// its apex `B` at the centre of the hole bottom and a 10 mm half-width at the rim.
    pub fn paper_1() -> Self {
        Self {
            hole_depth_m: 0.080,
            hole_bottom_diameter_m: 0.020,
            hole_top_diameter_m: 0.040,
            tilt_rad: 0.0,
            tool_tip_diameter_m: 0.020,
            tool_taper_rad: 0.12,
        }
    }

    /// Workpiece 2 of 5.2.1, read as documented in `docs/equations.md`: hole 32 mm deep,
    /// 13 mm at the bottom, 20 mm at the top (walls at `atan(3.5 / 32) = 0.109` rad, printed
    /// 0.11); tool 2 printed as "bottom 19 mm, top 13 mm, 0.1 rad" is read as a 13 mm tip
    /// widening at 0.10 rad (the printed ends are swapped: 19 mm is where its taper ends,
    /// about 30 mm up). Seated, the tip corners touch the walls at the bottom and the
    /// narrower taper leaves a clearance that grows to 0.29 mm a side at the mouth.
    pub fn paper_2() -> Self {
        Self {
            hole_depth_m: 0.032,
            hole_bottom_diameter_m: 0.013,
            hole_top_diameter_m: 0.020,
            tilt_rad: 0.0,
            tool_tip_diameter_m: 0.013,
            tool_taper_rad: 0.10,
        }
    }
}

/// A half-plane `n . p <= offset` of the object frame, with `n` the unit outward normal (the
/// force a penetrated boundary exerts on the tool points along `-n`): msp-types' boundary of
/// the reachable region.
pub use msp_types::Boundary as HalfPlane;

/// The boundaries of the region the tool tip can reach, in the object frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// The wall on the +lateral side (feature wall `AB`), translated by the tip radius.
    pub wall_ab: HalfPlane,
    /// The wall on the -lateral side (feature wall `CB`).
    pub wall_cb: HalfPlane,
    /// The hole bottom, moved back by `r_tool |sin tilt|`.
    pub floor: HalfPlane,
    /// The hole's axis `a` (unit, pointing into the hole); the mouth is `a . p = 0`.
    pub axis: Vector2<f64>,
}

impl Region {
    /// The half-plane of a wall.
    pub fn wall(&self, wall: Wall) -> &HalfPlane {
        match wall {
            Wall::Ab => &self.wall_ab,
            Wall::Cb => &self.wall_cb,
        }
    }
}

/// A validated workpiece: its sizes, the reachable [`Region`] and the true features `X_d` of
/// (1) in the object frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "WorkpieceConfig", into = "WorkpieceConfig")]
pub struct Workpiece {
    config: WorkpieceConfig,
    region: Region,
    features: HoleFeatures,
    floor_width: f64,
}

impl TryFrom<WorkpieceConfig> for Workpiece {
    type Error = PlantError;
    fn try_from(c: WorkpieceConfig) -> Result<Self> {
        Self::new(&c)
    }
}

impl From<Workpiece> for WorkpieceConfig {
    fn from(w: Workpiece) -> Self {
        w.config
    }
}

impl Workpiece {
    /// Validates the sizes and derives the reachable region and the features.
    ///
    /// # Errors
    /// [`PlantError::InvalidConfig`] for a non-finite or non-positive size;
    /// [`PlantError::ImpossibleWorkpiece`] when the hole does not taper (top not wider than
    /// bottom), the tilt reaches the wall angle, the tool's taper exceeds the walls' angle to
    /// the insertion axis (it would bind above its tip, which the point model cannot
    /// represent), or the tool tip does not fit into the mouth.
    pub fn new(c: &WorkpieceConfig) -> Result<Self> {
        let h = positive("workpiece.hole_depth_m", c.hole_depth_m)?;
        let db = positive("workpiece.hole_bottom_diameter_m", c.hole_bottom_diameter_m)?;
        let dt = positive("workpiece.hole_top_diameter_m", c.hole_top_diameter_m)?;
        let tilt = finite("workpiece.tilt_rad", c.tilt_rad)?;
        let dtool = positive("workpiece.tool_tip_diameter_m", c.tool_tip_diameter_m)?;
        let beta = non_negative("workpiece.tool_taper_rad", c.tool_taper_rad)?;
        if dt <= db {
            return Err(PlantError::ImpossibleWorkpiece {
                field: "hole_top_diameter_m",
                value: dt,
                reason: "the hole must widen towards its mouth (top diameter > bottom diameter)",
            });
        }
        if dtool >= dt {
            return Err(PlantError::ImpossibleWorkpiece {
                field: "tool_tip_diameter_m",
                value: dtool,
                reason: "the tool tip must be narrower than the hole mouth",
            });
        }
        let (rb, rt, r) = (0.5 * db, 0.5 * dt, 0.5 * dtool);
        let tan_alpha = (rt - rb) / h;
        let alpha = tan_alpha.atan();
        if tilt.abs() >= alpha {
            return Err(PlantError::ImpossibleWorkpiece {
                field: "tilt_rad",
                value: tilt,
                reason: "the tilt must be smaller than the wall angle atan((top - bottom) / (2 depth))",
            });
        }
        if beta >= core::f64::consts::FRAC_PI_2 || beta > alpha - tilt.abs() + 1e-12 {
            return Err(PlantError::ImpossibleWorkpiece {
                field: "tool_taper_rad",
                value: beta,
                reason: "the tool's taper exceeds the walls' angle to the insertion axis: it would \
                         bind above its tip (not modelled)",
            });
        }
        let reachable = msp_types::HoleShape {
            depth_m: h,
            top_radius_m: rt,
            bottom_radius_m: rb,
            tilt_rad: tilt,
            tool_tip_radius_m: r,
        }
        .reachable()
        .map_err(|e| match &e {
            msp_types::Error::OutOfRange { field, .. } if field == "tool_tip_radius_m" => {
                PlantError::ImpossibleWorkpiece {
                    field: "tool_tip_diameter_m",
                    value: dtool,
                    reason: "the tool tip does not fit into the hole mouth",
                }
            }
            _ => PlantError::ImpossibleWorkpiece {
                field: "hole_top_diameter_m",
                value: dt,
                reason: "the walls are parallel",
            },
        })?;
        let region = Region {
            wall_ab: reachable.wall_ab,
            wall_cb: reachable.wall_cb,
            floor: reachable.floor,
            axis: reachable.axis,
        };
        let (features, floor_width) = (reachable.features, reachable.floor_width_m);
        Ok(Self {
            config: *c,
            region,
            features,
            floor_width,
        })
    }

    /// The sizes this workpiece was built from.
    pub fn config(&self) -> &WorkpieceConfig {
        &self.config
    }

    /// The reachable region in the object frame.
    pub fn region(&self) -> &Region {
        &self.region
    }

    /// The true features `X_d` of (1) in the object frame (origin at the mouth centre).
    pub fn features(&self) -> &HoleFeatures {
        &self.features
    }

    /// The hole walls' half-angle `atan((r_top - r_bottom) / depth)`, rad.
    pub fn wall_angle(&self) -> f64 {
        (0.5 * (self.config.hole_top_diameter_m - self.config.hole_bottom_diameter_m)
            / self.config.hole_depth_m)
            .atan()
    }

    /// Width of the flat floor the tip centre can reach (zero when the translated walls meet
    /// before the floor, as for the paper's workpieces), m.
    pub fn floor_width_m(&self) -> f64 {
        self.floor_width
    }

    /// Lateral clearance between the seated tool and each wall at the mouth (untilted hole):
    /// `r_top - r_tip - depth_B tan(beta)` with `depth_B` the seated tip's depth, m.
    pub fn seated_mouth_clearance_m(&self) -> f64 {
        let c = &self.config;
        let depth_b = self.region.axis.dot(self.features.b());
        0.5 * (c.hole_top_diameter_m - c.tool_tip_diameter_m) - depth_b * c.tool_taper_rad.tan()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn workpiece_1_is_the_briefs_triangle() {
        let w = Workpiece::new(&WorkpieceConfig::paper_1()).unwrap();
        let f = w.features();
        assert!(
            (f.b() - Vector2::new(0.08, 0.0)).norm() < 1e-12,
            "B at the hole bottom"
        );
        assert!((f.a() - Vector2::new(0.0, 0.01)).norm() < 1e-12);
        assert!((f.c() - Vector2::new(0.0, -0.01)).norm() < 1e-12);
        let alpha = (0.01f64 / 0.08).atan();
        assert!((alpha - 0.1244).abs() < 1e-4);
        assert!((f.wall_angle(Wall::Ab) - alpha).abs() < 1e-12);
        assert!((f.wall_angle(Wall::Cb) - alpha).abs() < 1e-12);
        assert!((w.wall_angle() - alpha).abs() < 1e-15);
        assert_eq!(w.floor_width_m(), 0.0);
        // The region's outward normals are minus the features' inward normals.
        let r = w.region();
        assert!((r.wall_ab.normal + f.inward_normal(Wall::Ab)).norm() < 1e-12);
        assert!((r.wall_cb.normal + f.inward_normal(Wall::Cb)).norm() < 1e-12);
        // Vertices lie on their boundaries; B on the floor too.
        assert!(r.wall_ab.outside(f.a()).abs() < 1e-15 && r.wall_ab.outside(f.b()).abs() < 1e-15);
        assert!(r.floor.outside(f.b()).abs() < 1e-15);
        // Seated tool 1 (taper 0.12 < 0.1244) leaves 0.38 mm at the mouth.
        assert!((w.seated_mouth_clearance_m() - (0.01 - 0.08 * 0.12f64.tan())).abs() < 1e-15);
    }

    #[test]
    fn workpiece_2_reading() {
        let w = Workpiece::new(&WorkpieceConfig::paper_2()).unwrap();
        let f = w.features();
        assert!((f.b() - Vector2::new(0.032, 0.0)).norm() < 1e-12);
        assert!((f.a()[1] - 0.0035).abs() < 1e-12);
        assert!((w.wall_angle() - 0.1090).abs() < 1e-4, "printed 0.11");
        let clearance = w.seated_mouth_clearance_m();
        assert!((clearance - 0.00029).abs() < 1e-5, "{clearance}");
        // As printed (a 19 mm tip), the tool would not fit the 20 mm mouth past 3.6 mm.
        let printed = WorkpieceConfig {
            tool_tip_diameter_m: 0.019,
            ..WorkpieceConfig::paper_2()
        };
        let p = Workpiece::new(&printed).unwrap();
        assert!(p.features().b()[0] < 0.005);
    }

    #[test]
    fn a_narrow_tool_in_a_wide_bottom_sees_a_floor() {
        let c = WorkpieceConfig {
            tool_tip_diameter_m: 0.016,
            ..WorkpieceConfig::paper_1()
        };
        let w = Workpiece::new(&c).unwrap();
        assert!((w.floor_width_m() - 0.004).abs() < 1e-12);
        let f = w.features();
        assert!(
            (f.b() - Vector2::new(0.08, 0.0)).norm() < 1e-12,
            "B at the floor centre"
        );
        assert!((f.a()[1] - 0.012).abs() < 1e-12);
    }

    #[test]
    fn a_wide_tool_stops_above_the_bottom() {
        let c = WorkpieceConfig {
            tool_tip_diameter_m: 0.024,
            ..WorkpieceConfig::paper_1()
        };
        let w = Workpiece::new(&c).unwrap();
        // Half-width reachable at depth s: 0.02 - 0.012 - s/8 => apex at s = 0.064.
        assert!((w.features().b()[0] - 0.064).abs() < 1e-12);
        assert!(w.region().floor.outside(w.features().b()) < 0.0);
    }

    #[test]
    fn tilted_hole_is_asymmetric_and_consistent() {
        let c = WorkpieceConfig {
            tilt_rad: 0.03,
            tool_taper_rad: 0.05,
            tool_tip_diameter_m: 0.022,
            ..WorkpieceConfig::paper_1()
        };
        let w = Workpiece::new(&c).unwrap();
        let f = w.features();
        let alpha = (0.125f64).atan();
        // The +lateral wall leans at alpha - tilt to the base x axis, the other at alpha + tilt.
        assert!((f.wall_angle(Wall::Ab) - (alpha - 0.03)).abs() < 1e-12);
        assert!((f.wall_angle(Wall::Cb) - (alpha + 0.03)).abs() < 1e-12);
        assert!(f.b()[1] > 0.0, "the bottom turned towards +lateral");
        assert_eq!(
            w.floor_width_m(),
            0.0,
            "a tip wider than the bottom stops on the walls"
        );
        // The seated tip's corners lie on or inside the physical hole (walls and floor).
        let (a, l) = (
            Vector2::new(0.03f64.cos(), 0.03f64.sin()),
            Vector2::new(-0.03f64.sin(), 0.03f64.cos()),
        );
        for corner in [
            f.b() + Vector2::new(0.0, 0.011),
            f.b() - Vector2::new(0.0, 0.011),
        ] {
            let s = a.dot(&corner);
            let lat = l.dot(&corner);
            assert!(s <= 0.08 + 1e-12);
            assert!(lat.abs() <= 0.01 + (0.08 - s) * 0.125 + 1e-12);
        }
        // The corner on the +lateral side touches its wall: the seat is where both do.
        let corner = f.b() + Vector2::new(0.0, 0.011);
        assert!((l.dot(&corner) - (0.01 + (0.08 - a.dot(&corner)) * 0.125)).abs() < 1e-12);
    }

    #[test]
    fn impossible_workpieces_are_typed_errors() {
        let base = WorkpieceConfig::paper_1();
        let cases = [
            (
                WorkpieceConfig {
                    hole_depth_m: -0.08,
                    ..base
                },
                "workpiece.hole_depth_m",
            ),
            (
                WorkpieceConfig {
                    hole_top_diameter_m: 0.02,
                    ..base
                },
                "hole_top_diameter_m",
            ),
            (
                WorkpieceConfig {
                    tool_tip_diameter_m: 0.04,
                    ..base
                },
                "tool_tip_diameter_m",
            ),
            (
                WorkpieceConfig {
                    tool_taper_rad: 0.2,
                    ..base
                },
                "tool_taper_rad",
            ),
            (
                WorkpieceConfig {
                    tilt_rad: 0.13,
                    ..base
                },
                "tilt_rad",
            ),
            (
                WorkpieceConfig {
                    tool_taper_rad: 0.12,
                    tilt_rad: 0.01,
                    ..base
                },
                "tool_taper_rad",
            ),
            (
                WorkpieceConfig {
                    hole_bottom_diameter_m: f64::NAN,
                    ..base
                },
                "workpiece.hole_bottom_diameter_m",
            ),
        ];
        for (c, field) in cases {
            let e = Workpiece::new(&c).unwrap_err();
            match &e {
                PlantError::InvalidConfig { field: f, .. } => assert_eq!(f, field),
                PlantError::ImpossibleWorkpiece { field: f, .. } => assert_eq!(*f, field),
                other => panic!("{other}"),
            }
            assert!(e.to_string().contains(field), "{e}");
        }
        let e = serde_json::from_str::<Workpiece>(r#"{"hole_depth_m": 0}"#).unwrap_err();
        assert!(e.to_string().contains("hole_depth_m"), "{e}");
        assert!(serde_json::from_str::<WorkpieceConfig>(r#"{"depth": 0.1}"#).is_err());
        let w: Workpiece = serde_json::from_str("{}").unwrap();
        assert_eq!(w, Workpiece::new(&WorkpieceConfig::paper_1()).unwrap());
    }
}
