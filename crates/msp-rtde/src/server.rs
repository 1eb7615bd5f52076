//! The controller's side of one RTDE connection: what a simulated UR controller serves.
//!
//! A [`Session`] answers a client's packages (the protocol version, the controller's
//! version, the output and input setups checked against the field table, start and pause)
//! from a [`ControllerState`], takes the client's data packages into it, and publishes the
//! output recipe's values when asked (the caller decides when: every controller period in
//! real time, or once per client cycle in lock-step).

use std::io::{Read, Write};

use crate::error::{Result, RtdeError};
use crate::fields;
use crate::package::{
    ControllerVersion, HEADER_LEN, PROTOCOL_VERSIONS, Package, TextMessage, code,
    decode_from_client, header,
};
use crate::recipe::Recipe;
use crate::types::{FieldType, Value};

/// What a controller serves to a session.
pub trait ControllerState {
    /// The current value of output field `name`, of type `t` (the field table's), or `None`
    /// when this controller does not serve it (the setup then answers `NOT_FOUND`).
    fn output(&self, name: &str, t: FieldType) -> Option<Value>;

    /// A client wrote input field `name`.
    fn input(&mut self, name: &str, value: Value);

    /// Whether input field `name` is already written by another client (`IN_USE`).
    fn input_in_use(&self, _name: &str) -> bool {
        false
    }

    /// Whether this controller speaks protocol `version` (2 and 1 by default; a CB3 before
    /// 3.5 speaks only 1).
    fn accepts_protocol(&self, version: u16) -> bool {
        PROTOCOL_VERSIONS.contains(&version)
    }

    /// The controller's software version.
    fn version(&self) -> ControllerVersion {
        ControllerVersion {
            major: 5,
            minor: 11,
            bugfix: 0,
            build: 0,
        }
    }
}

/// Input recipes a session keeps, at most (ids 1 to 255; 0 answers a refused setup).
pub const MAX_INPUT_RECIPES: usize = 254;

/// One client's connection, seen from the controller.
#[derive(Debug)]
pub struct Session<S> {
    stream: S,
    version: u16,
    outputs: Option<Recipe>,
    frequency_hz: f64,
    inputs: Vec<Recipe>,
    started: bool,
    data_packages: u64,
    payload: Vec<u8>,
    out: Vec<u8>,
    values: Vec<Value>,
}

impl<S: Read + Write> Session<S> {
    /// A session on an accepted `stream` (version 1 until the client asks for another).
    pub fn new(stream: S) -> Self {
        Self {
            stream,
            version: 1,
            outputs: None,
            frequency_hz: 0.0,
            inputs: Vec::new(),
            started: false,
            data_packages: 0,
            payload: Vec::with_capacity(4096),
            out: Vec::with_capacity(4096),
            values: Vec::new(),
        }
    }

    /// Whether the client started the synchronisation.
    pub fn started(&self) -> bool {
        self.started
    }

    /// The output recipe, once set up.
    pub fn outputs(&self) -> Option<&Recipe> {
        self.outputs.as_ref()
    }

    /// The output frequency the client asked for in its accepted setup, Hz (0 before one;
    /// protocol version 1 has none and asks for the controller's own rate, which the caller
    /// applies).
    pub fn frequency_hz(&self) -> f64 {
        self.frequency_hz
    }

    /// The protocol version in use (1 until the client asks for another).
    pub fn protocol_version(&self) -> u16 {
        self.version
    }

    /// How many data packages of inputs the client has sent (a lock-step controller advances
    /// one period per package).
    pub fn data_packages(&self) -> u64 {
        self.data_packages
    }

    /// The connection's stream.
    pub fn stream(&self) -> &S {
        &self.stream
    }

    /// Reads and answers one package from the client; `Ok(false)` when the client closed
    /// the connection.
    ///
    /// # Errors
    /// [`RtdeError::Io`], and the decoding errors of a package that does not fit its layout
    /// (the session cannot go on after one).
    pub fn handle(&mut self, state: &mut impl ControllerState) -> Result<bool> {
        let mut h = [0u8; HEADER_LEN];
        match self.stream.read_exact(&mut h) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(false),
            Err(e) => return Err(e.into()),
        }
        let Some((size, c)) = header(&h)? else {
            return Ok(false);
        };
        self.payload.resize(size - HEADER_LEN, 0);
        self.stream.read_exact(&mut self.payload)?;
        if c == code::DATA_PACKAGE {
            // A client's inputs, every cycle: decoded in place, nothing allocated.
            self.take_inputs(state)?;
            self.data_packages += 1;
            return Ok(true);
        }
        let reply = match decode_from_client(c, &self.payload, self.version)? {
            Package::RequestProtocolVersion(v) => {
                let ok = state.accepts_protocol(v);
                if ok {
                    self.version = v;
                }
                Some(Package::ProtocolVersionAccepted(ok))
            }
            Package::GetControllerVersion => Some(Package::ControllerVersion(state.version())),
            Package::SetupOutputs {
                names,
                frequency_hz,
            } => Some(self.setup_outputs(names, frequency_hz, state)),
            Package::SetupInputs { names } => Some(self.setup_inputs(names, state)),
            Package::Start => {
                self.started = self.outputs.is_some();
                Some(Package::StartAccepted(self.started))
            }
            Package::Pause => {
                self.started = false;
                Some(Package::PauseAccepted(true))
            }
            Package::TextMessage(_) => None,
            _ => {
                return Err(RtdeError::UnexpectedPackage {
                    code: c,
                    side: "controller",
                });
            }
        };
        if let Some(p) = reply {
            self.send(&p)?;
        }
        Ok(true)
    }

    /// Sends one data package of the output recipe's current values, if started.
    ///
    /// # Errors
    /// [`RtdeError::State`] when the state stops serving a field the setup accepted, and
    /// [`RtdeError::Io`].
    pub fn publish(&mut self, state: &impl ControllerState) -> Result<()> {
        let Some(r) = self.outputs.as_ref().filter(|_| self.started) else {
            return Ok(());
        };
        self.values.clear();
        for (name, t) in r.names().iter().zip(r.types()) {
            self.values.push(
                state
                    .output(name, *t)
                    .ok_or(RtdeError::State("an output field stopped being served"))?,
            );
        }
        r.data_package(&self.values, &mut self.out)?;
        self.stream.write_all(&self.out)?;
        Ok(())
    }

    /// A data package of the client's (in `self.payload`) into the state; one of a recipe
    /// it never set up is dropped, as a controller does.
    fn take_inputs(&mut self, state: &mut impl ControllerState) -> Result<()> {
        let (&id, values) = self.payload.split_first().ok_or(RtdeError::Truncated {
            what: "DATA_PACKAGE recipe id",
            need: 1,
            have: 0,
        })?;
        if let Some(r) = self.inputs.iter().find(|r| r.id() == id) {
            r.decode_into(values, &mut self.values)?;
            for (name, v) in r.names().iter().zip(&self.values) {
                state.input(name, *v);
            }
        }
        Ok(())
    }

    fn setup_outputs(
        &mut self,
        names: Vec<String>,
        frequency_hz: f64,
        state: &impl ControllerState,
    ) -> Package {
        let types: Vec<Option<FieldType>> = names
            .iter()
            .map(|n| fields::output_type(n).filter(|t| state.output(n, *t).is_some()))
            .collect();
        let text = join(&types, |t| t.map_or("NOT_FOUND", FieldType::name));
        if let Some(t) = types.into_iter().collect::<Option<Vec<_>>>() {
            self.outputs = Some(Recipe::new(1, names, t));
            self.frequency_hz = frequency_hz;
        }
        Package::SetupOutputsReply {
            recipe_id: 1,
            types: text,
        }
    }

    fn setup_inputs(&mut self, names: Vec<String>, state: &impl ControllerState) -> Package {
        let types: Vec<core::result::Result<FieldType, &'static str>> = names
            .iter()
            .map(|n| match fields::input_type(n) {
                None => Err("NOT_FOUND"),
                Some(_) if state.input_in_use(n) => Err("IN_USE"),
                Some(t) => Ok(t),
            })
            .collect();
        let text = join(&types, |t| t.map_or_else(|e| e, FieldType::name));
        let accepted = types
            .into_iter()
            .collect::<core::result::Result<Vec<_>, _>>();
        let recipe_id = match accepted {
            Ok(t) if self.inputs.len() < MAX_INPUT_RECIPES => {
                let id = (self.inputs.len() + 1) as u8;
                self.inputs.push(Recipe::new(id, names, t));
                id
            }
            _ => 0,
        };
        Package::SetupInputsReply {
            recipe_id,
            types: text,
        }
    }

    /// Sends a text message to the client (a controller's log line).
    ///
    /// # Errors
    /// The encoding and stream errors.
    pub fn send_message(&mut self, message: TextMessage) -> Result<()> {
        self.send(&Package::TextMessage(message))
    }

    fn send(&mut self, p: &Package) -> Result<()> {
        self.out.clear();
        p.encode(self.version, &mut self.out)?;
        self.stream.write_all(&self.out)?;
        Ok(())
    }
}

fn join<T: Copy>(items: &[T], name: impl Fn(T) -> &'static str) -> String {
    items.iter().map(|t| name(*t)).collect::<Vec<_>>().join(",")
}
