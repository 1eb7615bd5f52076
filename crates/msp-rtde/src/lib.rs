//! Universal Robots' Real-Time Data Exchange (RTDE): the interface on TCP port 30004
//! through which a client reads a UR controller's state (joint positions, the TCP pose and
//! force, modes, registers) and writes its inputs (registers, I/O), at up to 125 Hz on a
//! CB3 and 500 Hz on an e-Series.
//!
//! | module | holds |
//! | --- | --- |
//! | [`package`] | the packages of protocol versions 2 and 1, their framing, and decoding by direction ([`decode_from_controller`], [`decode_from_client`]) that never panics |
//! | [`types`] | [`FieldType`] and [`Value`]: RTDE's types and their big-endian encoding |
//! | [`fields`] | the field names of UR's guide and their types, registers included |
//! | [`modes`] | `robot_mode`, `safety_mode`, `runtime_state` with UR's codes, and whether the arm may move ([`Modes::motion_allowed`]) |
//! | [`recipe`] | [`Recipe`]: one setup's fields and types, and the codec of its data packages |
//! | [`client`] | [`Client`]: a blocking client (version 2 with a fallback to 1, setup, start, pause, data both ways, text messages) |
//! | [`server`] | [`Session`]: the controller's side of one connection, answering from a [`ControllerState`] (what a simulated UR controller serves) and publishing the output recipe when the caller says |
//! | [`servo`] | [`ServoScript`]: the project's URScript control script that servos to joint targets written into input registers and stops the arm when the client's watchdog stops counting; its register protocol, the inputs of each cycle, the script's state, and sending it to port 30002 |
//! | [`dashboard`] | [`Dashboard`]: the dashboard server on port 29999 (power, brakes, load, play, stop, the robot's and the safety system's state), each reply checked |
//!
//! The crate needs std and thiserror only: a user talking to a UR takes it alone.
//!
//! # Example
//!
//! The bytes of an output setup, and the controller's reply read into a recipe that
//! decodes a data package:
//!
//! ```
//! use msp_rtde::{Package, Recipe, Value, decode_from_controller, package::split};
//!
//! let mut wire = Vec::new();
//! Package::SetupOutputs { frequency_hz: 500.0, names: vec!["timestamp".into(), "actual_q".into()] }
//!     .encode(2, &mut wire)?;
//! assert_eq!(&wire[..3], &[0, 29, b'O']); // size 29, type 'O'
//!
//! // The controller answers recipe 1 with the two types.
//! let mut reply = Vec::new();
//! Package::SetupOutputsReply { recipe_id: 1, types: "DOUBLE,VECTOR6D".into() }.encode(2, &mut reply)?;
//! let framed = split(&reply)?.expect("a whole package");
//! let Package::SetupOutputsReply { recipe_id, types } =
//!     decode_from_controller(framed.code, framed.payload, 2)?
//! else {
//!     unreachable!()
//! };
//! let names = ["timestamp".to_owned(), "actual_q".to_owned()];
//! let recipe = Recipe::from_reply(recipe_id, &names, &types)?;
//!
//! // One data package's values, encoded and decoded.
//! let values = [Value::Double(1.5), Value::Vector6d([0.0, -1.57, 1.57, -1.57, -1.57, 0.0])];
//! let mut bytes = Vec::new();
//! recipe.encode(&values, &mut bytes)?;
//! let mut back = Vec::new();
//! recipe.decode_into(&bytes, &mut back)?;
//! assert_eq!(back, values);
//! # Ok::<(), msp_rtde::RtdeError>(())
//! ```

pub mod client;
pub mod dashboard;
pub mod error;
pub mod fields;
pub mod modes;
mod net;
pub mod package;
pub mod recipe;
pub mod server;
pub mod servo;
pub mod types;

pub use client::Client;
pub use dashboard::Dashboard;
pub use error::{Result, RtdeError};
pub use modes::{Modes, MotionBlocked, RobotMode, RuntimeState, SafetyMode};
pub use package::{
    ControllerVersion, Level, Package, TextMessage, decode_from_client, decode_from_controller,
};
pub use recipe::Recipe;
pub use server::{ControllerState, Session};
pub use servo::{ScriptInputs, ScriptState, ServoCommand, ServoScript};
pub use types::{FieldType, Value};

/// The README's example, run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
