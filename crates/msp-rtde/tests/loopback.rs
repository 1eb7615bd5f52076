//! The client against a minimal controller on 127.0.0.1 that speaks the protocol through
//! this crate's own decoder and field table: the handshake, the fallback to version 1,
//! `NOT_FOUND` and `IN_USE`, data both ways, text messages on the way.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::{Read, Write};
use std::net::{TcpListener, TcpStream};
use std::sync::mpsc;
use std::thread;
use std::time::Duration;

use msp_rtde::package::{HEADER_LEN, header};
use msp_rtde::{
    Client, ControllerVersion, Level, Package, Recipe, RtdeError, TextMessage, Value,
    decode_from_client, fields,
};

/// How the test controller behaves.
#[derive(Clone, Copy)]
struct Behaviour {
    /// The highest protocol version it accepts.
    max_version: u16,
    /// Whether `input_int_register_0` is taken by another client.
    register_0_in_use: bool,
    /// Data packages it streams after a start.
    packages: u32,
}

fn read_package(s: &mut TcpStream) -> Option<(u8, Vec<u8>)> {
    let mut h = [0u8; HEADER_LEN];
    s.read_exact(&mut h).ok()?;
    let (size, code) = header(&h).ok()??;
    let mut payload = vec![0; size - HEADER_LEN];
    s.read_exact(&mut payload).ok()?;
    Some((code, payload))
}

fn write(s: &mut TcpStream, p: &Package, version: u16) {
    let mut out = Vec::new();
    p.encode(version, &mut out).unwrap();
    s.write_all(&out).unwrap();
}

/// Serves one client; sends the input values it received back through `inputs`.
fn serve(listener: TcpListener, b: Behaviour, inputs: mpsc::Sender<Vec<Value>>) {
    let (mut s, _) = listener.accept().unwrap();
    let mut version = 1;
    let mut outputs: Option<Recipe> = None;
    let mut input_recipes: Vec<Recipe> = Vec::new();
    while let Some((code, payload)) = read_package(&mut s) {
        let Ok(p) = decode_from_client(code, &payload, version) else {
            return;
        };
        match p {
            Package::RequestProtocolVersion(v) => {
                let ok = v <= b.max_version;
                if ok {
                    version = v;
                }
                write(&mut s, &Package::ProtocolVersionAccepted(ok), version);
            }
            Package::GetControllerVersion => {
                // A message first: the client must set it aside.
                let m = TextMessage {
                    message: "hello".into(),
                    source: "test controller".into(),
                    level: Level::Info,
                };
                write(&mut s, &Package::TextMessage(m), version);
                let v = ControllerVersion {
                    major: 5,
                    minor: 11,
                    bugfix: 3,
                    build: 1234,
                };
                write(&mut s, &Package::ControllerVersion(v), version);
            }
            Package::SetupOutputs { names, .. } => {
                let types: Vec<&str> = names
                    .iter()
                    .map(|n| fields::output_type(n).map_or("NOT_FOUND", |t| t.name()))
                    .collect();
                if let Some(t) = names
                    .iter()
                    .map(|n| fields::output_type(n))
                    .collect::<Option<Vec<_>>>()
                {
                    outputs = Some(Recipe::new(1, names.clone(), t));
                }
                let reply = Package::SetupOutputsReply {
                    recipe_id: 1,
                    types: types.join(","),
                };
                write(&mut s, &reply, version);
            }
            Package::SetupInputs { names } => {
                let types: Vec<&str> = names
                    .iter()
                    .map(|n| {
                        if b.register_0_in_use && n == "input_int_register_0" {
                            "IN_USE"
                        } else {
                            fields::input_type(n).map_or("NOT_FOUND", |t| t.name())
                        }
                    })
                    .collect();
                let ok = types.iter().all(|t| *t != "IN_USE" && *t != "NOT_FOUND");
                let id = if ok { input_recipes.len() as u8 + 2 } else { 0 };
                if ok {
                    let t = names.iter().filter_map(|n| fields::input_type(n)).collect();
                    input_recipes.push(Recipe::new(id, names.clone(), t));
                }
                let reply = Package::SetupInputsReply {
                    recipe_id: id,
                    types: types.join(","),
                };
                write(&mut s, &reply, version);
            }
            Package::Start => {
                write(&mut s, &Package::StartAccepted(outputs.is_some()), version);
                let Some(r) = &outputs else { continue };
                for k in 0..b.packages {
                    let values: Vec<Value> = r
                        .types()
                        .iter()
                        .map(|t| match Value::zero(*t) {
                            Value::Double(_) => Value::Double(f64::from(k) * 0.002),
                            Value::Vector6d(_) => Value::Vector6d([f64::from(k); 6]),
                            z => z,
                        })
                        .collect();
                    let mut payload = Vec::new();
                    r.encode(&values, &mut payload).unwrap();
                    write(
                        &mut s,
                        &Package::Data {
                            recipe_id: r.id(),
                            payload,
                        },
                        version,
                    );
                }
            }
            Package::Pause => write(&mut s, &Package::PauseAccepted(true), version),
            Package::Data { recipe_id, payload } => {
                if let Some(r) = input_recipes.iter().find(|r| r.id() == recipe_id) {
                    let mut values = Vec::new();
                    r.decode_into(&payload, &mut values).unwrap();
                    inputs.send(values).unwrap();
                }
            }
            Package::TextMessage(_) => {}
            _ => return,
        }
    }
}

/// A client connected to a test controller behaving as `b`.
fn session(b: Behaviour) -> (Client, mpsc::Receiver<Vec<Value>>, thread::JoinHandle<()>) {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = mpsc::channel();
    let server = thread::spawn(move || serve(listener, b, tx));
    let client = Client::connect(addr, Duration::from_secs(5)).unwrap();
    (client, rx, server)
}

const V2: Behaviour = Behaviour {
    max_version: 2,
    register_0_in_use: false,
    packages: 5,
};

#[test]
fn a_version_2_session_streams_outputs_and_writes_inputs() {
    let (mut c, inputs, server) = session(V2);
    assert_eq!(c.protocol_version(), 2);
    let v = c.controller_version().unwrap();
    assert_eq!((v.major, v.minor, v.bugfix, v.build), (5, 11, 3, 1234));
    let messages = c.take_messages();
    assert_eq!(messages.len(), 1);
    assert_eq!(messages[0].source, "test controller");
    let recipe = c
        .setup_outputs(&["timestamp", "actual_q", "robot_mode"], 500.0)
        .unwrap();
    assert_eq!(recipe.payload_len(), 8 + 48 + 4);
    let regs = c
        .setup_inputs(&["input_double_register_0", "input_int_register_1"])
        .unwrap();
    c.start().unwrap();
    let mut values = Vec::new();
    for k in 0..5 {
        c.receive(&mut values).unwrap();
        assert_eq!(values[0], Value::Double(f64::from(k) * 0.002));
        assert_eq!(values[1], Value::Vector6d([f64::from(k); 6]));
        assert_eq!(values[2], Value::Int32(0));
    }
    c.send_inputs(&regs, &[Value::Double(0.25), Value::Int32(-3)])
        .unwrap();
    assert_eq!(
        inputs.recv_timeout(Duration::from_secs(5)).unwrap(),
        [Value::Double(0.25), Value::Int32(-3)]
    );
    // Values that do not fit the recipe never reach the wire.
    assert!(
        c.send_inputs(&regs, &[Value::Int32(1), Value::Int32(2)])
            .is_err()
    );
    c.pause().unwrap();
    drop(c);
    server.join().unwrap();
}

#[test]
fn a_controller_of_version_1_only_is_spoken_to_in_version_1() {
    let (mut c, _, server) = session(Behaviour {
        max_version: 1,
        ..V2
    });
    assert_eq!(c.protocol_version(), 1);
    c.setup_outputs(&["timestamp", "actual_TCP_force"], 125.0)
        .unwrap();
    c.start().unwrap();
    let mut values = Vec::new();
    c.receive(&mut values).unwrap();
    assert_eq!(values, [Value::Double(0.0), Value::Vector6d([0.0; 6])]);
    c.receive(&mut values).unwrap();
    assert_eq!(values[0], Value::Double(0.002));
    drop(c);
    server.join().unwrap();
}

#[test]
fn unknown_and_taken_fields_are_typed_errors_that_name_them() {
    let (mut c, _, server) = session(Behaviour {
        register_0_in_use: true,
        ..V2
    });
    let e = c
        .setup_outputs(&["timestamp", "actual_qq"], 125.0)
        .unwrap_err();
    assert!(
        matches!(&e, RtdeError::NotFound { field } if field == "actual_qq"),
        "{e}"
    );
    assert!(c.outputs().is_none());
    let e = c.setup_inputs(&["input_int_register_0"]).unwrap_err();
    assert!(
        matches!(&e, RtdeError::InUse { field } if field == "input_int_register_0"),
        "{e}"
    );
    // Receiving or starting before a good output setup is refused without a round trip.
    assert!(matches!(c.start(), Err(RtdeError::State(_))));
    assert!(matches!(
        c.receive(&mut Vec::new()),
        Err(RtdeError::State(_))
    ));
    // A bad name is refused before it is sent.
    assert!(matches!(
        c.setup_inputs(&["a,b"]),
        Err(RtdeError::BadName { .. })
    ));
    drop(c);
    server.join().unwrap();
}

#[test]
fn no_controller_is_an_io_error() {
    // A port that was just free.
    let addr = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap();
    let e = Client::connect(addr, Duration::from_millis(500)).unwrap_err();
    assert!(matches!(e, RtdeError::Io(_)), "{e}");
}
