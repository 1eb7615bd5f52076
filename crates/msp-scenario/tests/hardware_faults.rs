//! The hardware loop against controllers that misbehave: a field answered `NOT_FOUND`, the
//! protocol versions refused, a stream that stalls after the start, a malformed package.
//! Each is a typed error, nothing panics, and no script reaches the script port: nothing
//! moves.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::Write;
use std::net::{IpAddr, Ipv4Addr, TcpListener};
use std::time::Duration;

use msp_scenario::RobotKind;
use msp_scenario::link::hardware::{HardwareConfig, LinkError, run_hardware};
use msp_scenario::link::sim_spec;
use msp_ur3::rtde::{ControllerState, ControllerVersion, FieldType, RtdeError, Session, Value};

const HOST: IpAddr = IpAddr::V4(Ipv4Addr::LOCALHOST);

/// What the fake controller does wrong.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fault {
    NotFound,
    RefusesVersions,
    Stalls,
    Malformed,
}

struct Fake(Fault);

impl ControllerState for Fake {
    fn output(&self, name: &str, t: FieldType) -> Option<Value> {
        if self.0 == Fault::NotFound && name == "actual_TCP_force" {
            return None;
        }
        Some(match t {
            FieldType::Double => Value::Double(1.0),
            FieldType::Int32 => Value::Int32(0),
            FieldType::Uint32 => Value::Uint32(0),
            FieldType::Vector6d => Value::Vector6d([0.0; 6]),
            _ => return None,
        })
    }

    fn input(&mut self, _name: &str, _value: Value) {}

    fn accepts_protocol(&self, _version: u16) -> bool {
        self.0 != Fault::RefusesVersions
    }

    fn version(&self) -> ControllerVersion {
        ControllerVersion {
            major: 5,
            minor: 11,
            bugfix: 0,
            build: 0,
        }
    }
}

/// Runs the loop with motion enabled against a fake controller with `fault`; the error, and
/// whether anything connected to the script port.
fn against(fault: Fault) -> (LinkError, bool) {
    let rtde = TcpListener::bind((HOST, 0)).unwrap();
    let script = TcpListener::bind((HOST, 0)).unwrap();
    script.set_nonblocking(true).unwrap();
    let config = HardwareConfig {
        rtde_port: rtde.local_addr().unwrap().port(),
        script_port: script.local_addr().unwrap().port(),
        enable_motion: true,
        timeout: Duration::from_millis(300),
        ..HardwareConfig::dry_run(HOST)
    };
    let server = std::thread::spawn(move || {
        let (stream, _) = rtde.accept().unwrap();
        let mut session = Session::new(stream);
        let mut state = Fake(fault);
        let mut acted = false;
        while let Ok(true) = session.handle(&mut state) {
            if session.started() && !acted {
                acted = true;
                if fault == Fault::Malformed {
                    // A package whose size is below its own header.
                    let mut stream = session.stream();
                    let _ = stream.write_all(&[0, 2, b'U']);
                }
                // Fault::Stalls: started, and never a data package.
            }
        }
    });
    let spec = sim_spec(RobotKind::Ur3e, 0);
    let e = run_hardware(&spec, &config, &mut Vec::new(), &mut |_| {}).unwrap_err();
    server.join().unwrap();
    (e, script.accept().is_ok())
}

#[test]
fn a_field_the_controller_does_not_know_is_named() {
    let (e, scripted) = against(Fault::NotFound);
    assert!(
        matches!(&e, LinkError::Rtde(RtdeError::NotFound { field }) if field == "actual_TCP_force"),
        "{e}"
    );
    assert!(!scripted);
}

#[test]
fn a_controller_refusing_both_protocol_versions_is_refused() {
    let (e, scripted) = against(Fault::RefusesVersions);
    assert!(
        matches!(e, LinkError::Rtde(RtdeError::Refused { .. })),
        "{e}"
    );
    assert!(!scripted);
}

#[test]
fn a_stream_that_stalls_is_a_timeout() {
    let (e, scripted) = against(Fault::Stalls);
    assert!(
        matches!(&e, LinkError::Rtde(RtdeError::Io(io)) if matches!(io.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut)),
        "{e}"
    );
    assert!(!scripted);
}

#[test]
fn a_malformed_package_is_a_decoding_error() {
    let (e, scripted) = against(Fault::Malformed);
    assert!(
        matches!(e, LinkError::Rtde(RtdeError::BadSize { size: 2 })),
        "{e}"
    );
    assert!(!scripted);
}
