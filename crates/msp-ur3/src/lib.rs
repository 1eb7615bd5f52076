//! The UR3 of the MSP peg-in-hole experiments (section 5.2 of the paper), in the controller's
//! base frame.
//!
//! | module | holds |
//! | --- | --- |
//! | [`experiment`] | [`Experiment`]: the settings of 5.2.1 (impedance, forces, platform, occlusion distance, tools) as plain values; [`Frames`]: the camera `T_R^C` and the F/T sensor's mount as calibration values |
//! | [`kinematics`] | [`UrKinematics`]: UR's standard DH for the CB3 UR3 and the UR3e, forward kinematics of the flange and a tool, every closed-form inverse solution (up to eight) and the one nearest a seed, the geometric Jacobian, typed singularity errors |
//! | [`dynamics`] | [`UrDynamics`]: `M`, `C`, `G` of (57) from UR's masses and centres of mass, cylinder inertias, armature; [`UrArm`] as `Robot<6, 6>` |
//! | [`planar`] | [`PlanarUr3`]: the arm as a `Robot<6, 2>` in the hole's section plane ([`SectionPlane`]), the tools of 5.2.1 ([`Tool`]) |
//! | [`force`] | [`ForceSource`]: the hardware loop's contact force, from RTDE's `actual_TCP_force` ([`RtdeForce`]), an external ATI Net F/T ([`NetFtForce`]) or the simulated sensor ([`SimulatedForce`]), compensated, tared, time-stamped |
//! | [`payload`] | [`SensorMount`] (`T_R^F`), [`Payload`]: the tool's weight and the sensor's offsets identified from static poses and compensated out of the F/T reading |
//! | [`servo`] | [`Servoj`]: a model of the UR controller's servoj; [`Ur3Plant`]: the UR3 as msp-plant's world robot with its own servo |
//! | [`vision`] | [`VisionSource`]: the hardware loop's camera reading; [`CameraStream`], the project's stand-in stream of a simulated camera's features over UDP |
//! | [`world`] | [`ur3_world_at`]: msp-plant's world around the UR3 |
//! | [`sim`] | [`sim::SimUr3`]: a simulated UR3 controller around that world (RTDE's fields, the dashboard, the project's control script emulated), served on TCP by [`sim::server::SimServer`] in real time or lock-step |
//!
//! # Example
//!
//! The UR3 of the paper's setting in the simulated world, its servoj at the CB3's 8 ms,
//! commanded 5 mm sideways in free space:
//!
//! ```
//! use msp_plant::WorldConfig;
//! use msp_types::Command;
//! use msp_ur3::{PlanarUr3, ServojConfig, ur3_world_at};
//! use nalgebra::Vector2;
//!
//! let config = WorldConfig { dt_s: 5e-5, ..WorldConfig::default() };
//! // The tool end 50 mm above the hole's mouth, pointing down.
//! let mut world = ur3_world_at(&config, PlanarUr3::paper(), ServojConfig::cb3(), Vector2::new(-0.05, 0.0))?;
//! let start = world.truth().x_end;
//! let command = Command::Position(start + Vector2::new(0.0, 0.005));
//! for _ in 0..20_000 {
//!     world.step(&command)?; // 1 s
//! }
//! let moved = world.truth().x_end - start;
//! assert!((moved - Vector2::new(0.0, 0.005)).norm() < 2e-5);
//! // The servo held the tool on the plane and pointing down.
//! let (off_plane_m, turned_rad) = world.robot().arm().held_errors(&world.truth().q);
//! assert!(off_plane_m.abs() < 1e-6 && turned_rad < 1e-5);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod dynamics;
pub mod experiment;
pub mod force;
pub mod kinematics;
pub mod payload;
pub mod planar;
pub mod servo;
pub mod sim;
pub mod vision;
pub mod world;

pub use dynamics::{ARMATURE_KG_M2, Axis, LinkInertia, ModelError, UrArm, UrDynamics};
pub use experiment::{Experiment, Frames};
pub use force::{
    ArmReading, ForceError, ForceReading, ForceSource, NetFtForce, RtdeForce, SimulatedForce,
};
pub use kinematics::{DhJoint, Joints, KinematicsError, Singularity, UrKinematics};
pub use payload::{Payload, PayloadError, SensorMount, Wrench};
pub use planar::{ELBOW_UP_SEED_RAD, PlanarUr3, SectionPlane, Tool};
pub use servo::{Servoj, ServojConfig, Ur3Plant};
pub use vision::{CameraStream, NoCamera, VisionError, VisionSource};
pub use world::{SetupError, ur3_world_at};

/// The RTDE crate the simulated controller serves with, for a user who drives it.
pub use msp_rtde as rtde;

/// The Net F/T crate of the external sensor.
pub use msp_netft as netft;

/// The README's example, run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
