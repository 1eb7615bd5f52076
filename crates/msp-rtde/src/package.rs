//! RTDE packages: a 3-byte header (`u16` size of the whole package, `u8` type) and a
//! payload, big-endian, in both directions over TCP port 30004.
//!
//! The same type byte names a request and its reply, so a package is decoded knowing who
//! sent it: [`decode_from_controller`] for a client, [`decode_from_client`] for a
//! controller (a simulated one). Both never panic on any bytes: every layout error is an
//! [`RtdeError`].

use crate::error::{Result, RtdeError};
use crate::types::take;

/// The TCP port of RTDE.
pub const PORT: u16 = 30_004;
/// The header's length: `u16` size and `u8` type.
pub const HEADER_LEN: usize = 3;
/// The largest package the size field can carry, header included.
pub const MAX_PACKAGE_LEN: usize = u16::MAX as usize;

/// The type byte of each package (ASCII letters).
pub mod code {
    /// `V`: request protocol version / its reply.
    pub const REQUEST_PROTOCOL_VERSION: u8 = b'V';
    /// `v`: get the controller's version / its reply.
    pub const GET_URCONTROL_VERSION: u8 = b'v';
    /// `M`: a text message.
    pub const TEXT_MESSAGE: u8 = b'M';
    /// `U`: a data package.
    pub const DATA_PACKAGE: u8 = b'U';
    /// `O`: set up the outputs / its reply.
    pub const SETUP_OUTPUTS: u8 = b'O';
    /// `I`: set up the inputs / its reply.
    pub const SETUP_INPUTS: u8 = b'I';
    /// `S`: start the synchronisation / its reply.
    pub const START: u8 = b'S';
    /// `P`: pause the synchronisation / its reply.
    pub const PAUSE: u8 = b'P';
}

/// The protocol versions this crate speaks, newest first.
pub const PROTOCOL_VERSIONS: [u16; 2] = [2, 1];

/// The controller's software version (`GET_URCONTROL_VERSION`'s reply).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub struct ControllerVersion {
    /// Major version (3 for a CB3, 5 for an e-Series).
    pub major: u32,
    /// Minor version.
    pub minor: u32,
    /// Bug-fix version.
    pub bugfix: u32,
    /// Build number.
    pub build: u32,
}

/// A text message's severity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Level {
    /// 0: an exception.
    Exception,
    /// 1: an error.
    Error,
    /// 2: a warning.
    Warning,
    /// 3: information.
    Info,
}

impl Level {
    fn code(self) -> u8 {
        match self {
            Level::Exception => 0,
            Level::Error => 1,
            Level::Warning => 2,
            Level::Info => 3,
        }
    }

    fn from_code(c: u8) -> Result<Self> {
        Ok(match c {
            0 => Level::Exception,
            1 => Level::Error,
            2 => Level::Warning,
            3 => Level::Info,
            _ => {
                return Err(RtdeError::PayloadLength {
                    package: "TEXT_MESSAGE",
                    len: usize::from(c),
                    expected: "a level of 0-3 (the value shown as the length)",
                });
            }
        })
    }
}

/// A text message (`TEXT_MESSAGE`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TextMessage {
    /// The text (at most 255 bytes in version 2).
    pub message: String,
    /// Who sent it (empty in version 1).
    pub source: String,
    /// Its severity.
    pub level: Level,
}

/// A package, as one side sends it.
#[derive(Debug, Clone, PartialEq)]
pub enum Package {
    /// Client: the protocol version it asks for.
    RequestProtocolVersion(u16),
    /// Controller: whether it accepted the version.
    ProtocolVersionAccepted(bool),
    /// Client: ask for the controller's version.
    GetControllerVersion,
    /// Controller: its version.
    ControllerVersion(ControllerVersion),
    /// Either side: a text message.
    TextMessage(TextMessage),
    /// Client: the outputs to stream and (version 2) at what frequency.
    SetupOutputs {
        /// Output frequency, Hz (version 2 only; the controller's rate divided down).
        frequency_hz: f64,
        /// The field names.
        names: Vec<String>,
    },
    /// Controller: the output recipe's id (version 2; 0 in version 1) and the fields' types
    /// as sent (`NOT_FOUND` for an unknown field), comma-separated.
    SetupOutputsReply {
        /// The recipe's id.
        recipe_id: u8,
        /// The types as the controller wrote them.
        types: String,
    },
    /// Client: the inputs it will write.
    SetupInputs {
        /// The field names.
        names: Vec<String>,
    },
    /// Controller: the input recipe's id (0 if any field failed) and the types
    /// (`NOT_FOUND`, `IN_USE` for a field another client writes).
    SetupInputsReply {
        /// The recipe's id.
        recipe_id: u8,
        /// The types as the controller wrote them.
        types: String,
    },
    /// Client: start the synchronisation.
    Start,
    /// Controller: whether it started.
    StartAccepted(bool),
    /// Client: pause the synchronisation.
    Pause,
    /// Controller: whether it paused.
    PauseAccepted(bool),
    /// Either side: the values of a recipe (outputs from the controller, inputs to it),
    /// after the recipe's id in both versions (version 1 does not announce the output
    /// recipe's id, so a client of version 1 does not check it).
    Data {
        /// The recipe's id.
        recipe_id: u8,
        /// The values, encoded in the recipe's order.
        payload: Vec<u8>,
    },
}

impl Package {
    /// The type byte.
    pub fn code(&self) -> u8 {
        use Package::*;
        match self {
            RequestProtocolVersion(_) | ProtocolVersionAccepted(_) => {
                code::REQUEST_PROTOCOL_VERSION
            }
            GetControllerVersion | ControllerVersion(_) => code::GET_URCONTROL_VERSION,
            TextMessage(_) => code::TEXT_MESSAGE,
            SetupOutputs { .. } | SetupOutputsReply { .. } => code::SETUP_OUTPUTS,
            SetupInputs { .. } | SetupInputsReply { .. } => code::SETUP_INPUTS,
            Start | StartAccepted(_) => code::START,
            Pause | PauseAccepted(_) => code::PAUSE,
            Data { .. } => code::DATA_PACKAGE,
        }
    }

    /// Appends the whole package (header and payload) under protocol `version` to `out`.
    ///
    /// # Errors
    /// [`RtdeError::TooLarge`] beyond 65535 bytes, [`RtdeError::BadName`] for a field name
    /// that is empty or holds a comma, [`RtdeError::PayloadLength`] for a version-2 text
    /// longer than 255 bytes, [`RtdeError::Frequency`] for a frequency that is not finite and
    /// positive. `out` is unchanged on error.
    pub fn encode(&self, version: u16, out: &mut Vec<u8>) -> Result<()> {
        let start = out.len();
        out.extend_from_slice(&[0, 0, self.code()]);
        if let Err(e) = self.encode_payload(version, out) {
            out.truncate(start);
            return Err(e);
        }
        let len = out.len() - start;
        let Ok(size) = u16::try_from(len) else {
            out.truncate(start);
            return Err(RtdeError::TooLarge { len });
        };
        out[start..start + 2].copy_from_slice(&size.to_be_bytes());
        Ok(())
    }

    fn encode_payload(&self, version: u16, out: &mut Vec<u8>) -> Result<()> {
        use Package::*;
        let flag = |b: bool| u8::from(b);
        match self {
            RequestProtocolVersion(v) => out.extend_from_slice(&v.to_be_bytes()),
            ProtocolVersionAccepted(b) | StartAccepted(b) | PauseAccepted(b) => out.push(flag(*b)),
            GetControllerVersion | Start | Pause => {}
            ControllerVersion(v) => {
                for x in [v.major, v.minor, v.bugfix, v.build] {
                    out.extend_from_slice(&x.to_be_bytes());
                }
            }
            TextMessage(m) => {
                if version >= 2 {
                    let short = |s: &str| {
                        u8::try_from(s.len()).map_err(|_| RtdeError::PayloadLength {
                            package: "TEXT_MESSAGE",
                            len: s.len(),
                            expected: "at most 255 bytes of text",
                        })
                    };
                    out.push(short(&m.message)?);
                    out.extend_from_slice(m.message.as_bytes());
                    out.push(short(&m.source)?);
                    out.extend_from_slice(m.source.as_bytes());
                    out.push(m.level.code());
                } else {
                    out.push(m.level.code());
                    out.extend_from_slice(m.message.as_bytes());
                }
            }
            SetupOutputs {
                frequency_hz,
                names,
            } => {
                if version >= 2 {
                    if !(frequency_hz.is_finite() && *frequency_hz > 0.0) {
                        return Err(RtdeError::Frequency { hz: *frequency_hz });
                    }
                    out.extend_from_slice(&frequency_hz.to_be_bytes());
                }
                join_names(names, out)?;
            }
            SetupInputs { names } => join_names(names, out)?,
            SetupOutputsReply { recipe_id, types } => {
                if version >= 2 {
                    out.push(*recipe_id);
                }
                out.extend_from_slice(types.as_bytes());
            }
            SetupInputsReply { recipe_id, types } => {
                out.push(*recipe_id);
                out.extend_from_slice(types.as_bytes());
            }
            Data { recipe_id, payload } => {
                out.push(*recipe_id);
                out.extend_from_slice(payload);
            }
        }
        Ok(())
    }
}

fn join_names(names: &[String], out: &mut Vec<u8>) -> Result<()> {
    for (i, n) in names.iter().enumerate() {
        if n.is_empty() || n.contains(',') {
            return Err(RtdeError::BadName { name: n.clone() });
        }
        if i > 0 {
            out.push(b',');
        }
        out.extend_from_slice(n.as_bytes());
    }
    Ok(())
}

/// The size and type of the package at the front of `bytes`, if its header is there.
///
/// # Errors
/// [`RtdeError::BadSize`] for a size below the header's 3 bytes.
pub fn header(bytes: &[u8]) -> Result<Option<(usize, u8)>> {
    if bytes.len() < HEADER_LEN {
        return Ok(None);
    }
    let size = u16::from_be_bytes([bytes[0], bytes[1]]);
    if usize::from(size) < HEADER_LEN {
        return Err(RtdeError::BadSize { size });
    }
    Ok(Some((usize::from(size), bytes[2])))
}

/// One whole package split off the front of a byte stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Framed<'a> {
    /// The type byte.
    pub code: u8,
    /// The payload after the header.
    pub payload: &'a [u8],
    /// The bytes after the package.
    pub rest: &'a [u8],
}

/// Splits the first whole package off `bytes`; `None` while the package is not complete.
///
/// # Errors
/// [`RtdeError::BadSize`] as [`header`].
pub fn split(bytes: &[u8]) -> Result<Option<Framed<'_>>> {
    let Some((size, code)) = header(bytes)? else {
        return Ok(None);
    };
    if bytes.len() < size {
        return Ok(None);
    }
    let (package, rest) = bytes.split_at(size);
    Ok(Some(Framed {
        code,
        payload: &package[HEADER_LEN..],
        rest,
    }))
}

fn utf8(bytes: &[u8], what: &'static str) -> Result<String> {
    core::str::from_utf8(bytes)
        .map(str::to_owned)
        .map_err(|_| RtdeError::Utf8 { what })
}

fn exact<const K: usize>(
    payload: &[u8],
    package: &'static str,
    expected: &'static str,
) -> Result<[u8; K]> {
    <[u8; K]>::try_from(payload).map_err(|_| RtdeError::PayloadLength {
        package,
        len: payload.len(),
        expected,
    })
}

fn accepted(payload: &[u8], package: &'static str) -> Result<bool> {
    let [b] = exact::<1>(payload, package, "1 byte")?;
    Ok(b != 0)
}

/// A data package's payload: the recipe's id, then its values (the same in both directions
/// and versions).
fn data(payload: &[u8]) -> Result<Package> {
    let (id, rest) = take(payload, 1, "DATA_PACKAGE recipe id")?;
    Ok(Package::Data {
        recipe_id: id[0],
        payload: rest.to_vec(),
    })
}

fn text_message(payload: &[u8], version: u16) -> Result<TextMessage> {
    if version >= 2 {
        let (n, rest) = take(payload, 1, "TEXT_MESSAGE message length")?;
        let (message, rest) = take(rest, usize::from(n[0]), "TEXT_MESSAGE message")?;
        let (n, rest) = take(rest, 1, "TEXT_MESSAGE source length")?;
        let (source, rest) = take(rest, usize::from(n[0]), "TEXT_MESSAGE source")?;
        let [level] = exact::<1>(
            rest,
            "TEXT_MESSAGE",
            "the message, the source and 1 level byte",
        )?;
        Ok(TextMessage {
            message: utf8(message, "TEXT_MESSAGE message")?,
            source: utf8(source, "TEXT_MESSAGE source")?,
            level: Level::from_code(level)?,
        })
    } else {
        let (level, message) = take(payload, 1, "TEXT_MESSAGE level")?;
        Ok(TextMessage {
            message: utf8(message, "TEXT_MESSAGE message")?,
            source: String::new(),
            level: Level::from_code(level[0])?,
        })
    }
}

/// A package the controller sent, of type `code` with `payload`, under protocol `version`.
///
/// # Errors
/// [`RtdeError::UnexpectedPackage`] for a type a controller never sends,
/// [`RtdeError::PayloadLength`], [`RtdeError::Truncated`] or [`RtdeError::Utf8`] for a
/// payload that does not fit its layout.
pub fn decode_from_controller(code: u8, payload: &[u8], version: u16) -> Result<Package> {
    Ok(match code {
        code::REQUEST_PROTOCOL_VERSION => {
            Package::ProtocolVersionAccepted(accepted(payload, "REQUEST_PROTOCOL_VERSION")?)
        }
        code::GET_URCONTROL_VERSION => {
            let b = exact::<16>(payload, "GET_URCONTROL_VERSION", "16 bytes")?;
            let w = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
            Package::ControllerVersion(ControllerVersion {
                major: w(0),
                minor: w(4),
                bugfix: w(8),
                build: w(12),
            })
        }
        code::TEXT_MESSAGE => Package::TextMessage(text_message(payload, version)?),
        code::SETUP_OUTPUTS | code::SETUP_INPUTS => {
            let with_id = version >= 2 || code == code::SETUP_INPUTS;
            let (recipe_id, types) = if with_id {
                let (id, rest) = take(payload, 1, "setup reply recipe id")?;
                (id[0], rest)
            } else {
                (0, payload)
            };
            let types = utf8(types, "setup reply types")?;
            if code == code::SETUP_OUTPUTS {
                Package::SetupOutputsReply { recipe_id, types }
            } else {
                Package::SetupInputsReply { recipe_id, types }
            }
        }
        code::START => Package::StartAccepted(accepted(payload, "CONTROL_PACKAGE_START")?),
        code::PAUSE => Package::PauseAccepted(accepted(payload, "CONTROL_PACKAGE_PAUSE")?),
        code::DATA_PACKAGE => data(payload)?,
        _ => {
            return Err(RtdeError::UnexpectedPackage {
                code,
                side: "client",
            });
        }
    })
}

/// A setup's comma-separated names. One trailing comma is taken as the list's end, not an
/// empty name: ur_rtde sends one, and a controller accepts it.
fn names(bytes: &[u8], what: &'static str) -> Result<Vec<String>> {
    let s = utf8(bytes, what)?;
    let s = s.strip_suffix(',').unwrap_or(&s);
    if s.is_empty() {
        return Ok(Vec::new());
    }
    Ok(s.split(',').map(str::to_owned).collect())
}

/// A package a client sent, of type `code` with `payload`, under protocol `version` (the
/// version the client asked for in `REQUEST_PROTOCOL_VERSION` is read whatever `version`).
///
/// # Errors
/// [`RtdeError::UnexpectedPackage`] for a type a client never sends,
/// [`RtdeError::PayloadLength`], [`RtdeError::Truncated`] or [`RtdeError::Utf8`] for a
/// payload that does not fit its layout.
pub fn decode_from_client(code: u8, payload: &[u8], version: u16) -> Result<Package> {
    let empty = |package: &'static str, p: Package| {
        if payload.is_empty() {
            Ok(p)
        } else {
            Err(RtdeError::PayloadLength {
                package,
                len: payload.len(),
                expected: "no payload",
            })
        }
    };
    Ok(match code {
        code::REQUEST_PROTOCOL_VERSION => Package::RequestProtocolVersion(u16::from_be_bytes(
            exact::<2>(payload, "REQUEST_PROTOCOL_VERSION", "2 bytes")?,
        )),
        code::GET_URCONTROL_VERSION => {
            empty("GET_URCONTROL_VERSION", Package::GetControllerVersion)?
        }
        code::TEXT_MESSAGE => Package::TextMessage(text_message(payload, version)?),
        code::SETUP_OUTPUTS => {
            let (frequency_hz, rest) = if version >= 2 {
                let (f, rest) = take(payload, 8, "SETUP_OUTPUTS frequency")?;
                let f = f64::from_be_bytes([f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7]]);
                (f, rest)
            } else {
                (125.0, payload)
            };
            Package::SetupOutputs {
                frequency_hz,
                names: names(rest, "SETUP_OUTPUTS names")?,
            }
        }
        code::SETUP_INPUTS => Package::SetupInputs {
            names: names(payload, "SETUP_INPUTS names")?,
        },
        code::START => empty("CONTROL_PACKAGE_START", Package::Start)?,
        code::PAUSE => empty("CONTROL_PACKAGE_PAUSE", Package::Pause)?,
        code::DATA_PACKAGE => data(payload)?,
        _ => {
            return Err(RtdeError::UnexpectedPackage {
                code,
                side: "controller",
            });
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bytes(p: &Package, version: u16) -> Vec<u8> {
        let mut out = Vec::new();
        p.encode(version, &mut out).unwrap();
        out
    }

    #[test]
    fn a_protocol_request_is_the_guide_s_five_bytes() {
        // Size 5, 'V', version 2.
        assert_eq!(
            bytes(&Package::RequestProtocolVersion(2), 2),
            [0, 5, b'V', 0, 2]
        );
        assert_eq!(bytes(&Package::Start, 2), [0, 3, b'S']);
    }

    #[test]
    fn an_output_setup_carries_the_frequency_in_version_2_only() {
        let p = Package::SetupOutputs {
            frequency_hz: 500.0,
            names: vec!["timestamp".into(), "actual_q".into()],
        };
        let v2 = bytes(&p, 2);
        assert_eq!(&v2[3..11], &500.0f64.to_be_bytes());
        assert_eq!(&v2[11..], b"timestamp,actual_q");
        assert_eq!(usize::from(u16::from_be_bytes([v2[0], v2[1]])), v2.len());
        let v1 = bytes(&p, 1);
        assert_eq!(&v1[3..], b"timestamp,actual_q");
    }

    #[test]
    fn a_setup_s_trailing_comma_ends_its_list_as_ur_rtde_sends_it() {
        let payload = [&500.0f64.to_be_bytes()[..], b"timestamp,actual_q,"].concat();
        let Package::SetupOutputs { names, .. } =
            decode_from_client(code::SETUP_OUTPUTS, &payload, 2).unwrap()
        else {
            panic!()
        };
        assert_eq!(names, ["timestamp", "actual_q"]);
        // Only one: an empty name inside the list stays a name (which no table has).
        let Package::SetupInputs { names } =
            decode_from_client(code::SETUP_INPUTS, b"a,,", 2).unwrap()
        else {
            panic!()
        };
        assert_eq!(names, ["a", ""]);
    }

    #[test]
    fn split_waits_for_a_whole_package_and_refuses_a_size_below_the_header() {
        let b = bytes(&Package::RequestProtocolVersion(2), 2);
        assert_eq!(split(&b[..4]).unwrap(), None);
        assert_eq!(split(&b[..2]).unwrap(), None);
        let mut two = b.clone();
        two.extend_from_slice(&[0, 3, b'S']);
        let f = split(&two).unwrap().unwrap();
        assert_eq!(
            (f.code, f.payload, f.rest),
            (b'V', &[0u8, 2][..], &[0u8, 3, b'S'][..])
        );
        assert!(matches!(
            split(&[0, 2, b'S']),
            Err(RtdeError::BadSize { size: 2 })
        ));
    }

    #[test]
    fn bad_names_long_texts_and_frequencies_are_refused_and_leave_the_buffer() {
        let mut out = vec![9];
        for p in [
            Package::SetupInputs {
                names: vec!["a,b".into()],
            },
            Package::SetupInputs {
                names: vec![String::new()],
            },
            Package::SetupOutputs {
                frequency_hz: f64::NAN,
                names: vec!["timestamp".into()],
            },
            Package::TextMessage(TextMessage {
                message: "x".repeat(256),
                source: String::new(),
                level: Level::Info,
            }),
            Package::Data {
                recipe_id: 1,
                payload: vec![0; MAX_PACKAGE_LEN],
            },
        ] {
            assert!(p.encode(2, &mut out).is_err(), "{p:?}");
            assert_eq!(out, [9]);
        }
    }

    #[test]
    fn the_direction_decides_what_a_type_byte_means() {
        assert_eq!(
            decode_from_controller(b'S', &[1], 2).unwrap(),
            Package::StartAccepted(true)
        );
        assert_eq!(decode_from_client(b'S', &[], 2).unwrap(), Package::Start);
        assert!(decode_from_client(b'S', &[1], 2).is_err());
        let e = decode_from_controller(b'Z', &[], 2).unwrap_err();
        assert!(e.to_string().contains("'Z'"), "{e}");
    }

    #[test]
    fn version_1_replies_carry_no_output_recipe_id() {
        assert_eq!(
            decode_from_controller(b'O', b"DOUBLE", 1).unwrap(),
            Package::SetupOutputsReply {
                recipe_id: 0,
                types: "DOUBLE".into()
            }
        );
        assert_eq!(
            decode_from_controller(b'O', b"\x01DOUBLE", 2).unwrap(),
            Package::SetupOutputsReply {
                recipe_id: 1,
                types: "DOUBLE".into()
            }
        );
        // A version-1 message: the level, then the text.
        assert_eq!(
            decode_from_controller(b'M', b"\x02hot", 1).unwrap(),
            Package::TextMessage(TextMessage {
                message: "hot".into(),
                source: String::new(),
                level: Level::Warning
            })
        );
    }
}
