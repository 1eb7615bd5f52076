//! A blocking RTDE client over any byte stream (a [`TcpStream`] to a controller, or an
//! in-memory pipe in a test).

use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

use crate::error::{Result, RtdeError};
use crate::package::{
    ControllerVersion, HEADER_LEN, Level, PROTOCOL_VERSIONS, Package, TextMessage, code,
    decode_from_controller, header,
};
use crate::recipe::Recipe;
use crate::types::Value;

/// Text messages kept for [`Client::take_messages`]; older ones are dropped first.
pub const MAX_KEPT_MESSAGES: usize = 64;

/// A connection to a controller's RTDE interface.
#[derive(Debug)]
pub struct Client<S = TcpStream> {
    stream: S,
    version: u16,
    outputs: Option<Recipe>,
    started: bool,
    /// One package's bytes, reused for every package read.
    payload: Vec<u8>,
    /// One package's bytes, reused for every package sent.
    out: Vec<u8>,
    messages: Vec<TextMessage>,
    dropped_messages: u64,
}

impl Client<TcpStream> {
    /// Connects to `addr` (the controller's RTDE port, [`crate::package::PORT`]) within
    /// `timeout`, with `TCP_NODELAY`, a read timeout of `timeout`, and negotiates the
    /// protocol version.
    ///
    /// # Errors
    /// [`RtdeError::Io`] when the connection fails, and the errors of [`Client::over`].
    pub fn connect(addr: impl ToSocketAddrs, timeout: Duration) -> Result<Self> {
        Self::over(crate::net::connect(addr, timeout)?)
    }
}

impl<S: Read + Write> Client<S> {
    /// A client on a connected `stream`: asks for protocol version 2, then 1.
    ///
    /// # Errors
    /// [`RtdeError::Refused`] when the controller accepts neither, [`RtdeError::Io`] and the
    /// decoding errors for a broken stream.
    pub fn over(stream: S) -> Result<Self> {
        let mut c = Self {
            stream,
            version: PROTOCOL_VERSIONS[0],
            outputs: None,
            started: false,
            payload: Vec::with_capacity(4096),
            out: Vec::with_capacity(4096),
            messages: Vec::new(),
            dropped_messages: 0,
        };
        for v in PROTOCOL_VERSIONS {
            c.version = v;
            c.send(&Package::RequestProtocolVersion(v))?;
            if let Package::ProtocolVersionAccepted(true) =
                c.reply(code::REQUEST_PROTOCOL_VERSION)?
            {
                return Ok(c);
            }
        }
        Err(RtdeError::Refused {
            what: "protocol versions 2 and 1",
        })
    }

    /// The negotiated protocol version.
    pub fn protocol_version(&self) -> u16 {
        self.version
    }

    /// The controller's software version.
    ///
    /// # Errors
    /// [`RtdeError::Io`] and the decoding errors.
    pub fn controller_version(&mut self) -> Result<ControllerVersion> {
        self.send(&Package::GetControllerVersion)?;
        match self.reply(code::GET_URCONTROL_VERSION)? {
            Package::ControllerVersion(v) => Ok(v),
            _ => Err(RtdeError::State(
                "GET_URCONTROL_VERSION answered with another package",
            )),
        }
    }

    /// Sets up the outputs `names` at `frequency_hz` (version 2; version 1 streams at
    /// 125 Hz); replaces an earlier output setup.
    ///
    /// # Errors
    /// [`RtdeError::State`] while started, [`RtdeError::NotFound`] naming a field the
    /// controller does not know, and the encoding and stream errors.
    pub fn setup_outputs(&mut self, names: &[&str], frequency_hz: f64) -> Result<&Recipe> {
        if self.started {
            return Err(RtdeError::State(
                "pause before setting up the outputs again",
            ));
        }
        let names: Vec<String> = names.iter().map(|s| (*s).to_owned()).collect();
        self.send(&Package::SetupOutputs {
            frequency_hz,
            names: names.clone(),
        })?;
        let Package::SetupOutputsReply { recipe_id, types } = self.reply(code::SETUP_OUTPUTS)?
        else {
            return Err(RtdeError::State(
                "SETUP_OUTPUTS answered with another package",
            ));
        };
        Ok(self
            .outputs
            .insert(Recipe::from_reply(recipe_id, &names, &types)?))
    }

    /// Sets up an input recipe of `names`; the recipe is what [`Client::send_inputs`] takes.
    ///
    /// # Errors
    /// [`RtdeError::NotFound`] or [`RtdeError::InUse`] naming the field, and the encoding and
    /// stream errors.
    pub fn setup_inputs(&mut self, names: &[&str]) -> Result<Recipe> {
        let names: Vec<String> = names.iter().map(|s| (*s).to_owned()).collect();
        self.send(&Package::SetupInputs {
            names: names.clone(),
        })?;
        let Package::SetupInputsReply { recipe_id, types } = self.reply(code::SETUP_INPUTS)? else {
            return Err(RtdeError::State(
                "SETUP_INPUTS answered with another package",
            ));
        };
        Recipe::from_reply(recipe_id, &names, &types)
    }

    /// The output recipe, once set up.
    pub fn outputs(&self) -> Option<&Recipe> {
        self.outputs.as_ref()
    }

    /// Starts the synchronisation.
    ///
    /// # Errors
    /// [`RtdeError::State`] before an output setup, [`RtdeError::Refused`] when the
    /// controller does not start.
    pub fn start(&mut self) -> Result<()> {
        if self.outputs.is_none() {
            return Err(RtdeError::State("set up the outputs before starting"));
        }
        self.send(&Package::Start)?;
        match self.reply(code::START)? {
            Package::StartAccepted(true) => {
                self.started = true;
                Ok(())
            }
            _ => Err(RtdeError::Refused { what: "start" }),
        }
    }

    /// Pauses the synchronisation (data packages already on their way are skipped).
    ///
    /// # Errors
    /// [`RtdeError::Refused`] when the controller does not pause.
    pub fn pause(&mut self) -> Result<()> {
        self.send(&Package::Pause)?;
        match self.reply(code::PAUSE)? {
            Package::PauseAccepted(true) => {
                self.started = false;
                Ok(())
            }
            _ => Err(RtdeError::Refused { what: "pause" }),
        }
    }

    /// The next output data package's values into `out` (text messages on the way are kept
    /// for [`Client::take_messages`]). No allocation per package once `out` holds the
    /// recipe's length.
    ///
    /// # Errors
    /// [`RtdeError::State`] before [`Client::start`], [`RtdeError::Recipe`] for another
    /// recipe's package, and the stream and decoding errors.
    pub fn receive(&mut self, out: &mut Vec<Value>) -> Result<()> {
        if !self.started {
            return Err(RtdeError::State(
                "start the synchronisation before receiving",
            ));
        }
        loop {
            let code = self.read_package()?;
            if code == code::DATA_PACKAGE {
                let recipe = self
                    .outputs
                    .as_ref()
                    .ok_or(RtdeError::State("no output recipe"))?;
                let (&id, values) = self.payload.split_first().ok_or(RtdeError::Truncated {
                    what: "DATA_PACKAGE recipe id",
                    need: 1,
                    have: 0,
                })?;
                // Version 1 does not announce the output recipe's id: only version 2 checks it.
                if self.version >= 2 && id != recipe.id() {
                    return Err(RtdeError::Recipe {
                        expected: recipe.id(),
                        got: id,
                    });
                }
                return recipe.decode_into(values, out);
            }
            self.other_package(code)?;
        }
    }

    /// Writes `values` of an input `recipe` (from [`Client::setup_inputs`]).
    ///
    /// # Errors
    /// [`RtdeError::Value`] for values that do not fit the recipe, and the stream errors.
    pub fn send_inputs(&mut self, recipe: &Recipe, values: &[Value]) -> Result<()> {
        recipe.data_package(values, &mut self.out)?;
        self.stream.write_all(&self.out)?;
        Ok(())
    }

    /// Sends a text message to the controller's log.
    ///
    /// # Errors
    /// The encoding and stream errors.
    pub fn send_message(&mut self, message: &str, source: &str, level: Level) -> Result<()> {
        self.send(&Package::TextMessage(TextMessage {
            message: message.to_owned(),
            source: source.to_owned(),
            level,
        }))
    }

    /// The text messages received so far (at most [`MAX_KEPT_MESSAGES`]), oldest first.
    pub fn take_messages(&mut self) -> Vec<TextMessage> {
        core::mem::take(&mut self.messages)
    }

    /// Text messages dropped because more than [`MAX_KEPT_MESSAGES`] were waiting.
    pub fn dropped_messages(&self) -> u64 {
        self.dropped_messages
    }

    /// The stream, for its socket options.
    pub fn stream(&self) -> &S {
        &self.stream
    }

    fn send(&mut self, p: &Package) -> Result<()> {
        self.out.clear();
        p.encode(self.version, &mut self.out)?;
        self.stream.write_all(&self.out)?;
        Ok(())
    }

    /// Reads one package into `self.payload`; returns its type.
    fn read_package(&mut self) -> Result<u8> {
        let mut h = [0u8; HEADER_LEN];
        self.stream.read_exact(&mut h)?;
        let Some((size, code)) = header(&h)? else {
            return Err(RtdeError::State("a header shorter than 3 bytes"));
        };
        self.payload.resize(size - HEADER_LEN, 0);
        self.stream.read_exact(&mut self.payload)?;
        Ok(code)
    }

    /// A package that is not the one awaited: a text message is kept, a data package
    /// (streaming before a pause took effect) skipped, anything else refused.
    fn other_package(&mut self, code: u8) -> Result<()> {
        match code {
            code::TEXT_MESSAGE => {
                if let Package::TextMessage(m) =
                    decode_from_controller(code, &self.payload, self.version)?
                {
                    if self.messages.len() == MAX_KEPT_MESSAGES {
                        self.messages.remove(0);
                        self.dropped_messages += 1;
                    }
                    self.messages.push(m);
                }
                Ok(())
            }
            code::DATA_PACKAGE => Ok(()),
            _ => Err(RtdeError::UnexpectedPackage {
                code,
                side: "client",
            }),
        }
    }

    /// The reply of type `code` (text messages and data packages on the way set aside).
    fn reply(&mut self, code: u8) -> Result<Package> {
        loop {
            let got = self.read_package()?;
            if got == code {
                return decode_from_controller(got, &self.payload, self.version);
            }
            self.other_package(got)?;
        }
    }
}
