//! The simulated peg-in-hole world of the MSP workspace: a planar 4-DOF arm with its true
//! dynamics (57), the uncertain object as the region the tool tip can reach (section 2 and
//! the workpieces of 5.2.1), penalty contact with regularised Coulomb friction, the moving
//! platform of 5.2.1, sensor models (encoders, F/T, depth camera with occlusion, (2) and
//! (10)), ground truth, and a minimal closed loop generic over msp-types' [`Controller`].
//!
//! | module | holds | paper |
//! | --- | --- | --- |
//! | [`arm`] | [`PlanarArm`]: kinematics ([`Robot`]) and closed-form Lagrangian dynamics ([`Dynamics`]) | (57)-(58), 5.1.1 |
//! | [`workpiece`] | [`Workpiece`]: hole + tool sizes to the reachable region and the features `X_d` | (1), 5.2.1 |
//! | [`object`] | [`ObjectPose`]: the platform motion `x = A sin(2 pi f t)` plus drift | 5.2.1 |
//! | [`contact`] | penalty normal force, regularised Coulomb friction | |
//! | [`sensor`] | encoders, F/T, camera: noise, bias, rate, latency, occlusion | (2), (10) |
//! | [`depth_camera`] | [`DepthCamera`]: a pinhole depth camera ray-casting the hole in 3D (face, conical wall, floor) and the tool, with distance-dependent noise, grazing losses, flying pixels, and each pixel's surface as ground truth | 5.2 |
//! | [`world`] | [`World`]: time, integrator, servo, ground truth ([`Truth`]) | (57) |
//! | [`simulate`](mod@simulate) | [`simulate()`]: the closed loop | |
//! | [`error`] | [`PlantError`] | |
//!
//! Conventions (msp-types'): the task frame is the arm's base frame, axis 0 (base x) the
//! insertion depth, axis 1 lateral; `F_e` is the force the environment exerts on the tool.
//!
//! # Example
//!
//! Push the tool of the default arm into the bottom of workpiece 1 through the built-in
//! position servo and watch the seat build the preload:
//!
//! ```
//! use msp_plant::{planar_world, WorldConfig};
//! use msp_types::{Command, Contact};
//! use nalgebra::Vector2;
//!
//! let config = WorldConfig { dt_s: 1e-5, ..WorldConfig::default() };
//! let mut world = planar_world(&config, 0.0)?; // tip at the hole mouth
//! let b = *world.truth().features.b(); // the target, 80 mm deep
//! // Command a point 2.5 mm past B: the servo's 3000 N/m then presses with about 7.5 N.
//! let command = Command::Position(b + Vector2::new(0.0025, 0.0));
//! let mut frame = *world.frame();
//! for _ in 0..100_000 {
//!     frame = world.step(&command)?; // 1 s
//! }
//! let truth = world.truth();
//! assert!(truth.target_distance_m < 5e-4, "seated at B");
//! assert!(truth.axial_force_n > 5.0 && truth.axial_force_n < 10.0);
//! assert!(truth.finished);
//! assert_eq!(frame.contact, Some(Contact::Seat)); // from the measured force
//! # Ok::<(), msp_plant::PlantError>(())
//! ```

pub mod arm;
mod cholesky;
pub mod contact;
pub mod depth_camera;
pub mod error;
pub mod object;
pub mod sensor;
pub mod simulate;
pub mod workpiece;
pub mod world;

pub use arm::{Arm4, ArmConfig, Link, PlanarArm};
pub use contact::{ActiveContact, Boundary, ContactConfig, ContactSet};
pub use depth_camera::{
    DepthCamera, DepthCameraConfig, DepthImage, DepthNoise, HoleScene, Intrinsics, Surface,
};
pub use error::{PlantError, Result};
pub use object::{ObjectConfig, ObjectPose, PlatformMotion};
pub use sensor::{CameraConfig, EncoderConfig, ForceTorqueConfig, SensorsConfig};
pub use simulate::{
    SimulateError, SimulateOptions, SimulationRecord, StopReason, TraceSample,
    control_period_steps, simulate, simulate_observed,
};
pub use workpiece::{HalfPlane, Region, Workpiece, WorkpieceConfig};
pub use world::{
    ContactEpisode, Energy, EpisodeConfig, FinishConfig, PlantRobot, ServoConfig, Truth, World,
    WorldConfig, planar_world, planar_world_at,
};

pub use msp_types::{Controller, Dynamics, Robot};

/// The README's example, run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
