//! The hole's shape and the region the tool tip can reach in it: the geometry that turns a
//! conical hole's sizes into the features `X_d` of (1), shared by the simulated workpiece
//! (msp-plant) and a camera's feature extractor (msp-vision), so both mean the same `A`,
//! `B`, `C`.
//!
//! In the hole's frame (origin at the mouth's centre, x along the insertion depth before
//! tilt, y lateral) the axis is turned by `tilt`: `a = (cos t, sin t)`, lateral
//! `l = (-sin t, cos t)`, the walls leaning in at `alpha = atan((r_top - r_bottom) / depth)`.
//! The tip centre's reachable region is bounded by the walls translated inwards by the tip
//! radius along the lateral axis, and by the floor moved back by `r_tool |sin t|`. `A` and
//! `C` are where the translated walls cross the mouth line (`A` on the +lateral side); `B`
//! is where the translated walls meet, or, when the floor comes first, the centre of the
//! reachable floor.

use nalgebra::{Matrix2, Vector2};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::triangle::HoleFeatures;

/// A conical hole with a flat floor, and the tool tip that goes into it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HoleShape {
    /// From the mouth to the floor along the axis, m.
    pub depth_m: f64,
    /// The mouth's radius, m.
    pub top_radius_m: f64,
    /// The floor's radius, m.
    pub bottom_radius_m: f64,
    /// The axis' tilt from the insertion axis, rad.
    pub tilt_rad: f64,
    /// The tool tip's radius, m.
    pub tool_tip_radius_m: f64,
}

/// A boundary `normal . p = offset` of the reachable region, `normal` unit and outward.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Boundary {
    /// Unit outward normal.
    pub normal: Vector2<f64>,
    /// The boundary is `normal . p = offset`.
    pub offset: f64,
}

impl Boundary {
    /// Signed distance of `p` outside (positive: beyond the boundary).
    #[inline]
    pub fn outside(&self, p: &Vector2<f64>) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// The region the tool tip can reach, in the hole's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reachable {
    /// The translated wall on the +lateral side (feature wall `AB`).
    pub wall_ab: Boundary,
    /// The translated wall on the -lateral side (feature wall `CB`).
    pub wall_cb: Boundary,
    /// The floor, moved back by `r_tool |sin tilt|`.
    pub floor: Boundary,
    /// The hole's axis (unit, into the hole).
    pub axis: Vector2<f64>,
    /// The features `A`, `B`, `C`.
    pub features: HoleFeatures,
    /// The width of the reachable floor (0 when the translated walls meet first), m.
    pub floor_width_m: f64,
}

fn intersect(p: &Boundary, q: &Boundary) -> Option<Vector2<f64>> {
    Matrix2::new(p.normal[0], p.normal[1], q.normal[0], q.normal[1])
        .try_inverse()
        .map(|inv| inv * Vector2::new(p.offset, q.offset))
}

impl HoleShape {
    /// The reachable region and its features (module docs).
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `top_radius_m` for walls that are parallel, and
    /// `tool_tip_radius_m` for a tip that does not fit into the mouth (the translated walls
    /// meet in front of it); [`Error::NonFinite`] for a size that is not finite.
    pub fn reachable(&self) -> Result<Reachable> {
        for (field, v) in [
            ("depth_m", self.depth_m),
            ("top_radius_m", self.top_radius_m),
            ("bottom_radius_m", self.bottom_radius_m),
            ("tilt_rad", self.tilt_rad),
            ("tool_tip_radius_m", self.tool_tip_radius_m),
        ] {
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    field: field.into(),
                    value: v,
                });
            }
        }
        let (h, rt, rb, r, t) = (
            self.depth_m,
            self.top_radius_m,
            self.bottom_radius_m,
            self.tool_tip_radius_m,
            self.tilt_rad,
        );
        let tan_alpha = (rt - rb) / h;
        let a = Vector2::new(t.cos(), t.sin());
        let l = Vector2::new(-t.sin(), t.cos());
        let ey = Vector2::new(0.0, 1.0);
        let norm = (1.0 + tan_alpha * tan_alpha).sqrt();
        let n_ab = (a * tan_alpha + l) / norm;
        let n_cb = (a * tan_alpha - l) / norm;
        let wall_ab = Boundary {
            normal: n_ab,
            offset: n_ab.dot(&(l * rt - ey * r)),
        };
        let wall_cb = Boundary {
            normal: n_cb,
            offset: n_cb.dot(&(-l * rt + ey * r)),
        };
        let floor = Boundary {
            normal: a,
            offset: h - r * t.sin().abs(),
        };
        let mouth = Boundary {
            normal: a,
            offset: 0.0,
        };
        let parallel = || Error::OutOfRange {
            field: "top_radius_m".into(),
            value: rt,
            requirement: "walls that are not parallel",
        };
        let apex = intersect(&wall_ab, &wall_cb).ok_or_else(parallel)?;
        if a.dot(&apex) <= 0.0 {
            return Err(Error::OutOfRange {
                field: "tool_tip_radius_m".into(),
                value: r,
                requirement: "a tool tip that fits into the hole mouth",
            });
        }
        let (b, floor_width_m) = if floor.outside(&apex) <= 1e-12 {
            (apex, 0.0)
        } else {
            let p_ab = intersect(&floor, &wall_ab).ok_or_else(parallel)?;
            let p_cb = intersect(&floor, &wall_cb).ok_or_else(parallel)?;
            ((p_ab + p_cb) * 0.5, (p_ab - p_cb).norm())
        };
        let pa = intersect(&mouth, &wall_ab).ok_or_else(parallel)?;
        let pc = intersect(&mouth, &wall_cb).ok_or_else(parallel)?;
        Ok(Reachable {
            wall_ab,
            wall_cb,
            floor,
            axis: a,
            features: HoleFeatures::new(pa, b, pc)?,
            floor_width_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn workpiece_1_s_tip_reaches_the_centre_of_the_floor() {
        let s = HoleShape {
            depth_m: 0.08,
            top_radius_m: 0.02,
            bottom_radius_m: 0.01,
            tilt_rad: 0.0,
            tool_tip_radius_m: 0.01,
        };
        let r = s.reachable().unwrap();
        assert!((r.features.b() - Vector2::new(0.08, 0.0)).norm() < 1e-12);
        assert!((r.features.a() - Vector2::new(0.0, 0.01)).norm() < 1e-12);
        assert!((r.features.c() - Vector2::new(0.0, -0.01)).norm() < 1e-12);
        assert_eq!(r.floor_width_m, 0.0);
        // A narrower tip reaches a strip of floor: B at its centre, on the floor.
        let narrow = HoleShape {
            tool_tip_radius_m: 0.006,
            ..s
        }
        .reachable()
        .unwrap();
        assert!((narrow.floor_width_m - 0.008).abs() < 1e-12);
        assert!(narrow.floor.outside(narrow.features.b()).abs() < 1e-12);
        // A tip wider than the mouth, and parallel walls, are named.
        let e = HoleShape {
            tool_tip_radius_m: 0.03,
            ..s
        }
        .reachable()
        .unwrap_err();
        assert!(e.to_string().contains("tool_tip_radius_m"), "{e}");
        let e = HoleShape {
            bottom_radius_m: 0.02,
            ..s
        }
        .reachable()
        .unwrap_err();
        assert!(e.to_string().contains("top_radius_m"), "{e}");
        assert!(
            HoleShape {
                depth_m: f64::NAN,
                ..s
            }
            .reachable()
            .is_err()
        );
    }
}
