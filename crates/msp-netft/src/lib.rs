//! ATI Industrial Automation's Net F/T: a 6-axis force/torque sensor's interface box that
//! streams its readings over UDP (the Raw Data Transfer protocol, port 49152) and reports its
//! calibration on a web page (`/netftapi2.xml`).
//!
//! | module | holds |
//! | --- | --- |
//! | [`rdt`] | the RDT request and record, big-endian, decoded without panicking on any bytes |
//! | [`calibration`] | [`Calibration`]: counts per unit and the units, read from the device's page; counts to N and N m and back |
//! | [`client`] | [`NetFt`]: a blocking client (the calibration fetched, the stream started, each record converted and stamped with its arrival, lost records counted, the software bias) |
//! | [`server`] | [`NetFtSim`]: a simulated sensor driven by its caller's loop, for tests and simulators |
//!
//! The crate needs std and thiserror only: a user with a Net F/T takes it alone.
//!
//! # Example
//!
//! A simulated sensor on loopback and the client reading it:
//!
//! ```
//! use std::net::{IpAddr, Ipv4Addr};
//! use msp_netft::{Calibration, NetFt, NetFtConfig, NetFtSim};
//! use msp_netft::calibration::{ForceUnit, TorqueUnit};
//!
//! let host = IpAddr::V4(Ipv4Addr::LOCALHOST);
//! let calibration = Calibration {
//!     counts_per_force: 1_000_000.0,
//!     counts_per_torque: 1_000_000.0,
//!     force_unit: ForceUnit::Newton,
//!     torque_unit: TorqueUnit::NewtonMetre,
//! };
//! let mut sensor = NetFtSim::bind(host, 0, 0, calibration)?;
//! let (rdt_port, http_port) = sensor.ports();
//! // The client fetches the page; the sensor answers on its next poll.
//! let fetch = std::thread::spawn(move || {
//!     NetFt::connect(host, NetFtConfig { rdt_port, http_port, ..NetFtConfig::default() })
//! });
//! while !sensor.streaming() {
//!     sensor.poll();
//!     std::thread::sleep(std::time::Duration::from_millis(1));
//! }
//! let mut client = fetch.join().unwrap()?;
//! assert_eq!(client.calibration(), &calibration);
//! sensor.publish(&[1.5, 0.0, -10.0, 0.0, 0.25, 0.0])?;
//! let sample = client.read()?;
//! assert_eq!(sample.wrench, [1.5, 0.0, -10.0, 0.0, 0.25, 0.0]);
//! assert!(sample.healthy());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod calibration;
pub mod client;
pub mod error;
pub mod rdt;
pub mod server;

pub use calibration::Calibration;
pub use client::{NetFt, NetFtConfig, Sample, fetch_calibration};
pub use error::{NetFtError, Result};
pub use server::NetFtSim;

/// The README's example, run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;
