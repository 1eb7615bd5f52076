//! The hole features `X_d` of equation (1): the triangle the tool tip can reach.
//!
//! Axis 0 is the insertion depth (the tool moves towards +axis 0), axis 1 is lateral.
//! Vertex `B` is the target (the tip's position when the tool is seated); `A` and `C` lie on
//! the rim, `A` on the +axis-1 side. A valid hole triangle has `B` deeper than both rim
//! vertices and laterally between them, so both wall angles lie in `(0, pi/2)`.

use nalgebra::{Matrix6, SVector, Vector2, Vector6};
use serde::{Deserialize, Serialize};

use crate::contact::Wall;
use crate::error::{Error, Result, check_all_finite};

/// The 6-vector of planar features `[A1, A2, B1, B2, C1, C2]` (the estimator's state; the
/// paper's "element 3" is `B1`, index 2 here).
pub type FeatureVector = Vector6<f64>;

/// A covariance of the six features, m^2 (ordered as [`FeatureVector`]).
pub type FeatureCovariance = Matrix6<f64>;

/// The covariance of the features when each coordinate `[A1, A2, B1, B2, C1, C2]` varies on
/// its own by `corner_std_m` and the whole triangle moves by one translation of
/// `translation_std_m` per axis `[depth, lateral]`: `diag(s_c^2) + T diag(s_t^2) T^T` with
/// `T = [I; I; I]` (6 x 2), the map of one translation onto the three corners. Symmetric
/// positive semidefinite; definite whenever every `corner_std_m` entry is non-zero. Any
/// difference of corners (the shape) carries the per-corner variance alone.
pub fn feature_covariance(corner_std_m: &[f64; 6], translation_std_m: &[f64; 2]) -> Matrix6<f64> {
    Matrix6::from_fn(|i, j| {
        let corner = if i == j {
            corner_std_m[i] * corner_std_m[i]
        } else {
            0.0
        };
        // Same axis (both depth or both lateral), any two corners: the shared translation.
        let shared = if i % 2 == j % 2 {
            translation_std_m[i % 2] * translation_std_m[i % 2]
        } else {
            0.0
        };
        corner + shared
    })
}

/// The planar hole features `X_d = [P^a P^b P^c]` of (1), `D = 2`.
pub type HoleFeatures = Triangle<2>;

/// Three vertices `A`, `B`, `C` of a hole cross-section in `D` dimensions, validated on
/// construction (finite, `B` deeper than `A` and `C`, `C` < `B` < `A` laterally).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawTriangle<D>", into = "RawTriangle<D>")]
pub struct Triangle<const D: usize> {
    a: SVector<f64, D>,
    b: SVector<f64, D>,
    c: SVector<f64, D>,
}

/// The unvalidated serde form of [`Triangle`].
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
struct RawTriangle<const D: usize> {
    a: SVector<f64, D>,
    b: SVector<f64, D>,
    c: SVector<f64, D>,
}

impl<const D: usize> TryFrom<RawTriangle<D>> for Triangle<D> {
    type Error = Error;
    fn try_from(raw: RawTriangle<D>) -> Result<Self> {
        Self::new(raw.a, raw.b, raw.c)
    }
}

impl<const D: usize> From<Triangle<D>> for RawTriangle<D> {
    fn from(t: Triangle<D>) -> Self {
        RawTriangle {
            a: t.a,
            b: t.b,
            c: t.c,
        }
    }
}

impl<const D: usize> Triangle<D> {
    /// Builds a triangle from its vertices, checking that it is a valid hole triangle.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming the vertex coordinate, or [`Error::DegenerateTriangle`]
    /// when `D < 2`, `B` is not deeper than `A` and `C` (axis 0), or `B` is not strictly
    /// between `C` and `A` laterally (axis 1).
    pub fn new(a: SVector<f64, D>, b: SVector<f64, D>, c: SVector<f64, D>) -> Result<Self> {
        if D < 2 {
            return Err(Error::DegenerateTriangle {
                reason: "a hole triangle needs D >= 2",
            });
        }
        check_all_finite("triangle.a", a.iter())?;
        check_all_finite("triangle.b", b.iter())?;
        check_all_finite("triangle.c", c.iter())?;
        // All finite from here, so `<=` is the exact negation of `>`.
        if b[0] <= a[0] {
            return Err(Error::DegenerateTriangle {
                reason: "B must be deeper than A (b[0] > a[0])",
            });
        }
        if b[0] <= c[0] {
            return Err(Error::DegenerateTriangle {
                reason: "B must be deeper than C (b[0] > c[0])",
            });
        }
        if a[1] <= b[1] {
            return Err(Error::DegenerateTriangle {
                reason: "A must lie on the +lateral side of B (a[1] > b[1])",
            });
        }
        if b[1] <= c[1] {
            return Err(Error::DegenerateTriangle {
                reason: "C must lie on the -lateral side of B (b[1] > c[1])",
            });
        }
        Ok(Self { a, b, c })
    }

    /// Vertex `A` (rim, +lateral side).
    pub fn a(&self) -> &SVector<f64, D> {
        &self.a
    }

    /// Vertex `B`, the target position `X_e` (the paper's `P^b`).
    pub fn b(&self) -> &SVector<f64, D> {
        &self.b
    }

    /// Vertex `C` (rim, -lateral side).
    pub fn c(&self) -> &SVector<f64, D> {
        &self.c
    }

    /// The target position `X_e = P^b` (section 2).
    pub fn target(&self) -> &SVector<f64, D> {
        &self.b
    }

    /// The end points of a wall, rim vertex first: `(A, B)` or `(C, B)`.
    pub fn wall(&self, wall: Wall) -> (&SVector<f64, D>, &SVector<f64, D>) {
        match wall {
            Wall::Ab => (&self.a, &self.b),
            Wall::Cb => (&self.c, &self.b),
        }
    }

    /// Length of a wall, `|AB|` or `|CB|` (the means `d_AB`, `d_CB` of (8)).
    pub fn wall_length(&self, wall: Wall) -> f64 {
        let (p, b) = self.wall(wall);
        (b - p).norm()
    }

    /// Depth of a wall along the insertion axis: `l_e1 = |B1 - A1|` or `l_e2 = |B1 - C1|`
    /// ((24), (25)).
    pub fn wall_depth(&self, wall: Wall) -> f64 {
        let (p, b) = self.wall(wall);
        b[0] - p[0]
    }

    /// Angle of a wall to the insertion axis, in `(0, pi/2)`: `atan((A2 - B2) / (B1 - A1))`
    /// for `AB` and `atan((B2 - C2) / (B1 - C1))` for `CB`.
    ///
    /// These are (16) and (17) with the sign erratum of (16) applied, so that both are the
    /// same positive wall angle for a symmetric hole.
    pub fn wall_angle(&self, wall: Wall) -> f64 {
        let (p, b) = self.wall(wall);
        let lateral = match wall {
            Wall::Ab => p[1] - b[1],
            Wall::Cb => b[1] - p[1],
        };
        lateral.atan2(b[0] - p[0])
    }

    /// The same triangle moved by `delta`. A translation keeps every validity condition, so
    /// the result is valid for any finite `delta`; a non-finite `delta` gives a non-finite
    /// triangle, which callers handling untrusted shifts re-validate (`from_vector`).
    pub fn translated(&self, delta: &SVector<f64, D>) -> Self {
        Self {
            a: self.a + delta,
            b: self.b + delta,
            c: self.c + delta,
        }
    }
}

impl Triangle<2> {
    /// A triangle with its tip at `b` and the same wall angle and depth on both sides:
    /// `A = (b1 - depth, b2 + depth tan(angle))`, `C = (b1 - depth, b2 - depth tan(angle))`.
    ///
    /// # Errors
    /// When `angle` is not in `(0, pi/2)`, `depth` is not positive, or a value is not finite.
    pub fn symmetric(b: Vector2<f64>, angle: f64, depth: f64) -> Result<Self> {
        Self::from_shape(b, angle, depth, angle, depth)
    }

    /// A triangle from its tip `b` and the angle and depth of each wall (the inverse of
    /// [`wall_angle`](Self::wall_angle) and [`wall_depth`](Self::wall_depth); the rebuild of
    /// (30)-(35) and (40)-(43)).
    ///
    /// # Errors
    /// When an angle is not in `(0, pi/2)`, a depth is not positive, or a value is not finite.
    pub fn from_shape(
        b: Vector2<f64>,
        angle_ab: f64,
        depth_ab: f64,
        angle_cb: f64,
        depth_cb: f64,
    ) -> Result<Self> {
        for (field, angle) in [
            ("triangle.angle_ab", angle_ab),
            ("triangle.angle_cb", angle_cb),
        ] {
            crate::error::check_finite(field, angle)?;
            if !(angle > 0.0 && angle < core::f64::consts::FRAC_PI_2) {
                return Err(Error::OutOfRange {
                    field: field.to_owned(),
                    value: angle,
                    requirement: "a wall angle must lie in (0, pi/2) rad",
                });
            }
        }
        crate::error::check_positive("triangle.depth_ab", depth_ab)?;
        crate::error::check_positive("triangle.depth_cb", depth_cb)?;
        let a = Vector2::new(b[0] - depth_ab, b[1] + depth_ab * angle_ab.tan());
        let c = Vector2::new(b[0] - depth_cb, b[1] - depth_cb * angle_cb.tan());
        Self::new(a, b, c)
    }

    /// The features as the estimator's 6-vector `[A1, A2, B1, B2, C1, C2]`.
    pub fn to_vector(&self) -> FeatureVector {
        FeatureVector::new(
            self.a[0], self.a[1], self.b[0], self.b[1], self.c[0], self.c[1],
        )
    }

    /// Builds the triangle from a 6-vector `[A1, A2, B1, B2, C1, C2]`, validating it.
    ///
    /// # Errors
    /// As [`Triangle::new`].
    pub fn from_vector(v: &FeatureVector) -> Result<Self> {
        Self::new(
            Vector2::new(v[0], v[1]),
            Vector2::new(v[2], v[3]),
            Vector2::new(v[4], v[5]),
        )
    }

    /// Unit normal of a wall pointing into the reachable region: the direction of the normal
    /// force that wall exerts on the tool. For `AB` it points to -lateral and -depth, for `CB`
    /// to +lateral and -depth.
    pub fn inward_normal(&self, wall: Wall) -> Vector2<f64> {
        let (p, b) = self.wall(wall);
        let d = (b - p).normalize();
        match wall {
            Wall::Ab => Vector2::new(d[1], -d[0]),
            Wall::Cb => Vector2::new(-d[1], d[0]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    fn workpiece() -> HoleFeatures {
        Triangle::symmetric(Vector2::new(0.08, 0.0), 0.12, 0.08).unwrap()
    }

    #[test]
    fn symmetric_triangle_has_equal_positive_wall_angles_and_depths() {
        let t = workpiece();
        assert!(close(t.wall_angle(Wall::Ab), 0.12, 1e-12));
        assert!(close(t.wall_angle(Wall::Cb), 0.12, 1e-12));
        assert!(close(t.wall_depth(Wall::Ab), 0.08, 1e-12));
        assert!(close(t.wall_depth(Wall::Cb), 0.08, 1e-12));
        assert!(close(t.wall_length(Wall::Ab), 0.08 / 0.12f64.cos(), 1e-12));
        assert_eq!(t.target(), &Vector2::new(0.08, 0.0));
        assert!(t.a()[1] > 0.0 && t.c()[1] < 0.0);
    }

    #[test]
    fn from_shape_inverts_angle_and_depth() {
        let t = Triangle::from_shape(Vector2::new(0.1, 0.003), 0.2, 0.05, 0.1, 0.07).unwrap();
        assert!(close(t.wall_angle(Wall::Ab), 0.2, 1e-12));
        assert!(close(t.wall_depth(Wall::Ab), 0.05, 1e-12));
        assert!(close(t.wall_angle(Wall::Cb), 0.1, 1e-12));
        assert!(close(t.wall_depth(Wall::Cb), 0.07, 1e-12));
    }

    #[test]
    fn vector_round_trip_uses_paper_order() {
        let t = workpiece();
        let v = t.to_vector();
        assert_eq!(v[2], 0.08, "element 3 of the paper is B1");
        assert_eq!(HoleFeatures::from_vector(&v).unwrap(), t);
    }

    #[test]
    fn inward_normals_point_into_the_hole_and_against_insertion() {
        let t = workpiece();
        let n_ab = t.inward_normal(Wall::Ab);
        let n_cb = t.inward_normal(Wall::Cb);
        assert!(close(n_ab.norm(), 1.0, 1e-12));
        assert!(n_ab[0] < 0.0 && n_ab[1] < 0.0);
        assert!(n_cb[0] < 0.0 && n_cb[1] > 0.0);
        // Perpendicular to the wall.
        let (a, b) = t.wall(Wall::Ab);
        assert!(close(n_ab.dot(&(b - a)), 0.0, 1e-15));
        // For a wall at angle delta, the normal makes angle pi/2 - delta with -axis 0.
        assert!(close(
            (-n_ab[0]).acos(),
            core::f64::consts::FRAC_PI_2 - 0.12,
            1e-12
        ));
    }

    #[test]
    fn invalid_triangles_are_rejected_with_reason() {
        let b = Vector2::new(0.08, 0.0);
        let a = Vector2::new(0.0, 0.01);
        let c = Vector2::new(0.0, -0.01);
        assert!(Triangle::new(a, b, c).is_ok());
        // B not deeper than A.
        let e = Triangle::new(Vector2::new(0.08, 0.01), b, c).unwrap_err();
        assert!(
            matches!(e, Error::DegenerateTriangle { reason } if reason.contains("deeper than A"))
        );
        // Zero depth on the C side.
        assert!(Triangle::new(a, b, Vector2::new(0.08, -0.01)).is_err());
        // Inverted: A on the wrong side.
        assert!(Triangle::new(c, b, a).is_err());
        // B outside the rim laterally.
        assert!(Triangle::new(a, Vector2::new(0.08, 0.02), c).is_err());
        // Non-finite.
        let e = Triangle::new(a, Vector2::new(f64::NAN, 0.0), c).unwrap_err();
        assert!(
            matches!(e, Error::NonFinite { ref field, value } if field == "triangle.b[0]" && value.is_nan())
        );
        // Too few dimensions.
        assert!(
            Triangle::<1>::new(
                nalgebra::SVector::<f64, 1>::new(0.0),
                nalgebra::SVector::<f64, 1>::new(1.0),
                nalgebra::SVector::<f64, 1>::new(0.0)
            )
            .is_err()
        );
    }

    #[test]
    fn shape_constructor_rejects_bad_angles_and_depths() {
        let b = Vector2::new(0.08, 0.0);
        assert!(Triangle::symmetric(b, 0.0, 0.08).is_err());
        assert!(Triangle::symmetric(b, core::f64::consts::FRAC_PI_2, 0.08).is_err());
        assert!(Triangle::symmetric(b, 0.12, 0.0).is_err());
        assert!(Triangle::symmetric(b, 0.12, -1.0).is_err());
        assert!(Triangle::symmetric(b, f64::NAN, 0.08).is_err());
    }

    #[test]
    fn three_dimensional_triangle_validates_the_same_axes() {
        use nalgebra::Vector3;
        let t = Triangle::<3>::new(
            Vector3::new(0.0, 0.01, 0.5),
            Vector3::new(0.08, 0.0, 0.5),
            Vector3::new(0.0, -0.01, 0.5),
        )
        .unwrap();
        assert!(close(t.wall_depth(Wall::Cb), 0.08, 1e-15));
        let moved = t.translated(&Vector3::new(0.001, 0.0, 0.0));
        assert!(close(moved.b()[0], 0.081, 1e-15));
    }

    #[test]
    fn serde_validates_on_the_way_in() {
        let t = workpiece();
        let json = serde_json::to_string(&t).unwrap();
        let back: HoleFeatures = serde_json::from_str(&json).unwrap();
        assert_eq!(back, t);
        let bad = r#"{"a":[0.08,0.01],"b":[0.08,0.0],"c":[0.0,-0.01]}"#;
        let err = serde_json::from_str::<HoleFeatures>(bad).unwrap_err();
        assert!(err.to_string().contains("deeper than A"), "{err}");
    }
}
