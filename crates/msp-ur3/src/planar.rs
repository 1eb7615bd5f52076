//! The UR3 seen in the cross-section plane of the hole: the `Robot<6, 2>` that the planar
//! strategy and the simulated world use.
//!
//! **The plane.** The planar task frame of msp-types (axis 0 the insertion depth, axis 1
//! lateral) sits in the base frame as `p = o + d x_0 + l x_1` ([`SectionPlane`]): `o` the
//! task frame's origin, `d` the depth axis, `l` the lateral axis (unit, orthogonal). The
//! paper's setting ([`SectionPlane::paper`]): the hole opens upwards, so the depth axis is the
//! base frame's `-z`; the platform of 5.2.1 moves "in the x direction", read as the base
//! frame's x axis, and the lateral axis is that x axis, so the platform moves the hole within
//! the plane. The plane's normal `l x d` (the base frame's `+y` here) is the out-of-plane
//! direction.
//!
//! **What is held.** The tool's position along the normal and its orientation are not task
//! coordinates: the arm's servo holds them at the values of the plane and of the held
//! rotation ([`PlanarUr3::tool_rotation`]: the tool's z axis along the depth axis, its x axis
//! along the lateral axis, by default). The pliability model's `K_d` of 5.2.1 has two entries,
//! one per task axis; the third Cartesian axis and the three rotations are the servo's, never
//! the impedance's. Contact stays in the plane: the world's contact forces are planar, so
//! they act through the 2 x 6 Jacobian and never push the tool out of the plane.

use nalgebra::{Isometry3, Matrix2x6, Rotation3, Translation3, UnitQuaternion, Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::dynamics::{ModelError, UrDynamics};
use crate::kinematics::{Joints, KinematicsError};

/// The joint positions the paper's setting starts its inverse kinematics from: shoulder towards
/// the plane, elbow up, wrist down (`q2, q3, q4, q5` about `-90, 90, -90, -90` degrees), the
/// branch that stays away from the singularities over the whole workpiece.
pub const ELBOW_UP_SEED_RAD: [f64; 6] = [1.2, -1.65, 1.64, -1.56, -1.57, 2.76];

/// Where the planar task frame lies in the base frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, remote = "Self")]
pub struct SectionPlane {
    /// The task frame's origin in the base frame, m.
    pub origin_m: [f64; 3],
    /// The depth axis (task axis 0) in the base frame, unit.
    pub depth_axis: [f64; 3],
    /// The lateral axis (task axis 1) in the base frame, unit, orthogonal to the depth axis.
    pub lateral_axis: [f64; 3],
}

msp_types::validated_serde!(SectionPlane);

impl SectionPlane {
    /// The paper's setting (module docs): depth along the base frame's `-z`, lateral along
    /// its `x`, the plane at `y = -0.30` m; the task origin 0.42 m above the base, so the
    /// default workpiece's mouth (0.32 m deep in the task frame) lies at base `(0, -0.30,
    /// 0.10)` m, in front of the arm, within easy reach of a tool pointing down.
    pub fn paper() -> Self {
        Self {
            origin_m: [0.0, -0.30, 0.42],
            depth_axis: [0.0, 0.0, -1.0],
            lateral_axis: [1.0, 0.0, 0.0],
        }
    }

    /// Checks that the axes are unit and orthogonal and every value finite.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] naming the field.
    pub fn validate(&self) -> Result<(), ModelError> {
        let invalid = |field: &str, value: f64, expected| ModelError::Invalid {
            field: format!("plane.{field}"),
            value,
            expected,
        };
        for (name, v) in [
            ("origin_m", &self.origin_m),
            ("depth_axis", &self.depth_axis),
            ("lateral_axis", &self.lateral_axis),
        ] {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err(invalid(name, *x, "finite"));
            }
        }
        let (d, l) = (self.depth(), self.lateral());
        for (name, v) in [("depth_axis", d), ("lateral_axis", l)] {
            if (v.norm() - 1.0).abs() > 1e-9 {
                return Err(invalid(name, v.norm(), "a unit vector (norm 1)"));
            }
        }
        if d.dot(&l).abs() > 1e-9 {
            return Err(invalid(
                "lateral_axis",
                d.dot(&l),
                "orthogonal to depth_axis (dot product 0)",
            ));
        }
        Ok(())
    }

    fn depth(&self) -> Vector3<f64> {
        Vector3::from(self.depth_axis)
    }

    fn lateral(&self) -> Vector3<f64> {
        Vector3::from(self.lateral_axis)
    }

    /// The out-of-plane direction `l x d`.
    pub fn normal(&self) -> Vector3<f64> {
        self.lateral().cross(&self.depth())
    }

    /// The base-frame point of task position `x`.
    pub fn to_base(&self, x: &Vector2<f64>) -> Vector3<f64> {
        Vector3::from(self.origin_m) + self.depth() * x[0] + self.lateral() * x[1]
    }

    /// The task position of base-frame point `p` (its projection on the plane).
    pub fn to_task(&self, p: &Vector3<f64>) -> Vector2<f64> {
        self.vector_to_task(&(p - Vector3::from(self.origin_m)))
    }

    /// A base-frame vector (a force, a velocity) in the task frame: its depth and lateral
    /// components.
    pub fn vector_to_task(&self, v: &Vector3<f64>) -> Vector2<f64> {
        self.projection() * v
    }

    /// A task-frame vector (a force, a velocity) in the base frame.
    pub fn vector_to_base(&self, v: &Vector2<f64>) -> Vector3<f64> {
        self.depth() * v[0] + self.lateral() * v[1]
    }

    /// The base-frame point's distance from the plane along its normal, m.
    pub fn out_of_plane_m(&self, p: &Vector3<f64>) -> f64 {
        self.normal().dot(&(p - Vector3::from(self.origin_m)))
    }

    fn projection(&self) -> nalgebra::Matrix2x3<f64> {
        let (d, l) = (self.depth(), self.lateral());
        nalgebra::Matrix2x3::new(d.x, d.y, d.z, l.x, l.y, l.z)
    }
}

/// A tool on the flange: a rigid peg along the flange's z axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tool {
    /// From the flange to the tool's end (the robot's end of (57)), m; an F/T sensor between
    /// flange and tool adds its height here.
    pub length_m: f64,
}

impl Tool {
    /// Operation tool 1 of 5.2.1: 176 mm long.
    pub fn paper_tool_1() -> Self {
        Self { length_m: 0.176 }
    }

    /// Operation tool 2 of 5.2.1: 197 mm long.
    pub fn paper_tool_2() -> Self {
        Self { length_m: 0.197 }
    }

    /// The tool's end in the flange frame.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] for a negative or non-finite length.
    pub fn transform(&self) -> Result<Isometry3<f64>, ModelError> {
        if !(self.length_m.is_finite() && self.length_m >= 0.0) {
            return Err(ModelError::Invalid {
                field: "tool.length_m".into(),
                value: self.length_m,
                expected: "finite and non-negative",
            });
        }
        Ok(Isometry3::translation(0.0, 0.0, self.length_m))
    }
}

/// The UR3 with a tool, restricted to the hole's cross-section plane: [`msp_types::Robot`]
/// `<6, 2>` (the tool end's task position and its 2 x 6 Jacobian) and
/// [`msp_types::Dynamics`]`<6>` (the whole arm's).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarUr3 {
    dynamics: UrDynamics,
    tool: Isometry3<f64>,
    plane: SectionPlane,
    rotation: UnitQuaternion<f64>,
}

impl PlanarUr3 {
    /// The arm `dynamics` with `tool` in `plane`, the tool held with its z axis along the
    /// depth axis and its x axis along the lateral axis.
    ///
    /// # Errors
    /// [`ModelError::Invalid`] for an invalid plane or tool.
    pub fn new(dynamics: UrDynamics, tool: &Tool, plane: SectionPlane) -> Result<Self, ModelError> {
        plane.validate()?;
        Ok(Self::assemble(dynamics, tool.transform()?, plane))
    }

    /// The paper's setting: the CB3 UR3, tool 1, [`SectionPlane::paper`].
    pub fn paper() -> Self {
        let tool = Isometry3::translation(0.0, 0.0, Tool::paper_tool_1().length_m);
        Self::assemble(UrDynamics::ur3_cb3(), tool, SectionPlane::paper())
    }

    /// The parts, checked by the caller.
    fn assemble(dynamics: UrDynamics, tool: Isometry3<f64>, plane: SectionPlane) -> Self {
        let (d, l) = (plane.depth(), plane.lateral());
        let rotation = Rotation3::from_basis_unchecked(&[l, d.cross(&l), d]);
        Self {
            dynamics,
            tool,
            plane,
            rotation: UnitQuaternion::from_rotation_matrix(&rotation),
        }
    }

    /// The same arm holding the tool at `rotation` (base frame) instead of the default (its z
    /// axis down the depth axis, its x axis along the lateral axis): a tool mounted turned on
    /// the flange, or a cell whose tool must point otherwise.
    pub fn with_tool_rotation(self, rotation: UnitQuaternion<f64>) -> Self {
        Self { rotation, ..self }
    }

    /// The arm's dynamics (and, through it, its kinematics).
    pub fn dynamics(&self) -> &UrDynamics {
        &self.dynamics
    }

    /// The tool's end in the flange frame.
    pub fn tool(&self) -> &Isometry3<f64> {
        &self.tool
    }

    /// The plane.
    pub fn plane(&self) -> &SectionPlane {
        &self.plane
    }

    /// The tool orientation the servo holds (base frame).
    pub fn tool_rotation(&self) -> &UnitQuaternion<f64> {
        &self.rotation
    }

    /// The tool end's pose at `q` (base frame).
    pub fn tool_pose(&self, q: &Joints) -> Isometry3<f64> {
        self.dynamics.kinematics().tool(q, &self.tool)
    }

    /// The flange pose that puts the tool end at task position `x` with the held rotation.
    pub fn flange_for(&self, x: &Vector2<f64>) -> Isometry3<f64> {
        let p = self.plane.to_base(x);
        Isometry3::from_parts(Translation3::from(p), self.rotation) * self.tool.inverse()
    }

    /// The joint positions nearest `seed` that put the tool end at task position `x` with the
    /// held rotation, on the plane.
    ///
    /// # Errors
    /// [`KinematicsError`] for a non-finite `x` or `seed`, an unreachable or singular pose.
    pub fn posture(&self, x: &Vector2<f64>, seed: &Joints) -> Result<Joints, KinematicsError> {
        if x.iter().any(|v| !v.is_finite()) {
            return Err(KinematicsError::NotFinite { field: "x" });
        }
        self.dynamics
            .kinematics()
            .inverse_nearest(&self.flange_for(x), seed, 1e-6)
    }

    /// How far the tool end at `q` is off the plane, m, and its rotation off the held one,
    /// rad: what the servo must keep at zero.
    pub fn held_errors(&self, q: &Joints) -> (f64, f64) {
        let pose = self.tool_pose(q);
        (
            self.plane.out_of_plane_m(&pose.translation.vector),
            pose.rotation.angle_to(&self.rotation),
        )
    }
}

impl msp_types::Robot<6, 2> for PlanarUr3 {
    fn end_position(&self, q: &Joints) -> Vector2<f64> {
        self.plane.to_task(&self.tool_pose(q).translation.vector)
    }

    fn jacobian(&self, q: &Joints) -> Matrix2x6<f64> {
        let j = self.dynamics.kinematics().jacobian(q, &self.tool);
        self.plane.projection() * j.fixed_view::<3, 6>(0, 0)
    }

    fn jacobian_dot(&self, q: &Joints, qd: &Joints) -> Matrix2x6<f64> {
        let (_, j_dot) = self.dynamics.tool_jacobian_and_dot(q, qd, &self.tool);
        self.plane.projection() * j_dot.fixed_view::<3, 6>(0, 0)
    }
}

impl msp_types::Dynamics<6> for PlanarUr3 {
    fn mass_matrix(&self, q: &Joints) -> nalgebra::Matrix6<f64> {
        self.dynamics.mass_matrix(q)
    }

    fn coriolis_matrix(&self, q: &Joints, qd: &Joints) -> nalgebra::Matrix6<f64> {
        self.dynamics.coriolis_matrix(q, qd)
    }

    fn gravity(&self, q: &Joints) -> Joints {
        self.dynamics.gravity(q)
    }

    fn friction(&self, q: &Joints, qd: &Joints) -> Joints {
        msp_types::Dynamics::friction(&self.dynamics, q, qd)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use msp_types::Robot;
    use proptest::prelude::*;

    /// A posture above the default mouth, tool down.
    pub(crate) fn start(arm: &PlanarUr3) -> Joints {
        arm.posture(&Vector2::new(0.28, 0.0), &Joints::from(ELBOW_UP_SEED_RAD))
            .unwrap()
    }

    #[test]
    fn the_paper_plane_puts_the_mouth_in_front_of_the_arm() {
        let arm = PlanarUr3::paper();
        let mouth = arm.plane().to_base(&Vector2::new(0.32, 0.0));
        assert!((mouth - Vector3::new(0.0, -0.30, 0.10)).norm() < 1e-15);
        assert_eq!(arm.plane().normal(), Vector3::new(0.0, 1.0, 0.0));
        // A vector there and back, and a point's offset as a vector.
        let v = Vector2::new(0.3, -0.7);
        let p = arm.plane();
        assert!((p.vector_to_task(&p.vector_to_base(&v)) - v).norm() < 1e-15);
        assert_eq!(
            p.vector_to_base(&v),
            p.to_base(&v) - p.to_base(&Vector2::zeros())
        );
        let q = start(&arm);
        let x = arm.end_position(&q);
        assert!((x - Vector2::new(0.28, 0.0)).norm() < 1e-9, "{x}");
        let (off, rot) = arm.held_errors(&q);
        assert!(off.abs() < 1e-9 && rot < 1e-9, "{off} {rot}");
        // The tool points down the depth axis.
        let z = arm.tool_pose(&q).rotation * Vector3::z();
        assert!((z - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9);
        assert!(arm.dynamics().kinematics().singularity(&q, 0.05).is_none());
        assert_eq!(
            PlanarUr3::new(
                UrDynamics::ur3_cb3(),
                &Tool::paper_tool_1(),
                SectionPlane::paper()
            )
            .unwrap(),
            arm
        );
    }

    #[test]
    fn the_held_rotation_is_config() {
        // The tool turned a quarter about its own axis: the postures hold that instead.
        let turn =
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), core::f64::consts::FRAC_PI_2);
        let arm = PlanarUr3::paper();
        let turned = arm.with_tool_rotation(arm.tool_rotation() * turn);
        let q = turned
            .posture(&Vector2::new(0.28, 0.0), &Joints::from(ELBOW_UP_SEED_RAD))
            .unwrap();
        assert!(turned.held_errors(&q).1 < 1e-9);
        assert!((arm.held_errors(&q).1 - core::f64::consts::FRAC_PI_2).abs() < 1e-9);
        assert!((turned.end_position(&q) - Vector2::new(0.28, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn bad_planes_and_tools_are_named() {
        let d = UrDynamics::ur3_cb3();
        let mut plane = SectionPlane::paper();
        plane.lateral_axis = [0.0, 0.0, 1.0];
        let e = PlanarUr3::new(d, &Tool::paper_tool_1(), plane).unwrap_err();
        assert!(e.to_string().contains("plane.lateral_axis"), "{e}");
        let mut plane = SectionPlane::paper();
        plane.depth_axis = [0.0, 0.0, -2.0];
        assert!(PlanarUr3::new(d, &Tool::paper_tool_1(), plane).is_err());
        let mut plane = SectionPlane::paper();
        plane.origin_m[0] = f64::NAN;
        assert!(PlanarUr3::new(d, &Tool::paper_tool_1(), plane).is_err());
        let e = PlanarUr3::new(d, &Tool { length_m: -0.1 }, SectionPlane::paper()).unwrap_err();
        assert!(e.to_string().contains("tool.length_m = -0.1"), "{e}");
        let arm = PlanarUr3::paper();
        assert!(
            arm.posture(&Vector2::new(f64::NAN, 0.0), &Joints::zeros())
                .is_err()
        );
        // Far below the base: out of reach.
        let seed = start(&arm);
        assert!(matches!(
            arm.posture(&Vector2::new(2.0, 0.0), &seed),
            Err(KinematicsError::Unreachable { .. })
        ));
    }

    proptest! {
        #[test]
        fn prop_the_planar_jacobians_match_finite_differences(
            dq in prop::array::uniform6(-0.3f64..0.3),
            qd in prop::array::uniform6(-2.0f64..2.0),
        ) {
            let arm = PlanarUr3::paper();
            let q = start(&arm) + Joints::from(dq);
            let qd = Joints::from(qd);
            let h = 1e-6;
            let j = arm.jacobian(&q);
            for i in 0..6 {
                let mut e = Joints::zeros();
                e[i] = h;
                let col = (arm.end_position(&(q + e)) - arm.end_position(&(q - e))) / (2.0 * h);
                prop_assert!((col - j.column(i)).amax() < 1e-9);
            }
            let jd_ref = (arm.jacobian(&(q + qd * h)) - arm.jacobian(&(q - qd * h))) / (2.0 * h);
            prop_assert!((arm.jacobian_dot(&q, &qd) - jd_ref).amax() < 1e-7);
        }

        #[test]
        fn prop_postures_reach_the_task_point_on_the_plane(
            depth in 0.22f64..0.41,
            lateral in -0.03f64..0.03,
        ) {
            let arm = PlanarUr3::paper();
            let x = Vector2::new(depth, lateral);
            let q = arm.posture(&x, &start(&arm)).unwrap();
            prop_assert!((arm.end_position(&q) - x).norm() < 1e-9);
            let (off, rot) = arm.held_errors(&q);
            prop_assert!(off.abs() < 1e-9 && rot < 1e-8);
            // The same branch as the start: no joint turns by more than a fraction of a turn.
            prop_assert!((q - start(&arm)).amax() < 1.0, "{q}");
        }
    }
}
