//! The client against a controller on 127.0.0.1 served by this crate's own `Session` (the
//! controller's side, answering from the field table and a state): the handshake, the
//! fallback to version 1, `NOT_FOUND` and `IN_USE`, data both ways, text messages on the way.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::net::TcpListener;
use std::sync::mpsc;
use std::thread;
use std::time::Duration;

use msp_rtde::{
    Client, ControllerState, ControllerVersion, FieldType, Level, RtdeError, Session, TextMessage,
    Value,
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

/// The test controller's state: a clock and a joint vector that count with each package,
/// and the inputs it was sent.
struct State {
    b: Behaviour,
    k: u32,
    inputs: Vec<Value>,
}

impl ControllerState for State {
    fn output(&self, name: &str, t: FieldType) -> Option<Value> {
        Some(match (name, t) {
            ("timestamp", FieldType::Double) => Value::Double(f64::from(self.k) * 0.002),
            (_, FieldType::Vector6d) => Value::Vector6d([f64::from(self.k); 6]),
            _ => Value::zero(t),
        })
    }

    fn input(&mut self, _name: &str, value: Value) {
        self.inputs.push(value);
    }

    fn input_in_use(&self, name: &str) -> bool {
        self.b.register_0_in_use && name == "input_int_register_0"
    }

    fn accepts_protocol(&self, version: u16) -> bool {
        (1..=self.b.max_version).contains(&version)
    }

    fn version(&self) -> ControllerVersion {
        ControllerVersion {
            major: 5,
            minor: 11,
            bugfix: 3,
            build: 1234,
        }
    }
}

/// Serves one client through msp-rtde's own `Session`; sends each data package's input
/// values back through `inputs`.
fn serve(listener: TcpListener, b: Behaviour, inputs: mpsc::Sender<Vec<Value>>) {
    let (s, _) = listener.accept().unwrap();
    let mut session = Session::new(s);
    let mut state = State {
        b,
        k: 0,
        inputs: Vec::new(),
    };
    // The version first, then a log line: the client must set it aside while it waits for
    // its next reply.
    assert!(session.handle(&mut state).unwrap());
    session
        .send_message(TextMessage {
            message: "hello".into(),
            source: "test controller".into(),
            level: Level::Info,
        })
        .unwrap();
    let mut streamed = false;
    while session.handle(&mut state).unwrap_or(false) {
        if session.started() && !streamed {
            streamed = true;
            for k in 0..b.packages {
                state.k = k;
                session.publish(&state).unwrap();
            }
        }
        if !state.inputs.is_empty() {
            inputs.send(core::mem::take(&mut state.inputs)).unwrap();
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
