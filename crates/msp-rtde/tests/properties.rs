//! Laws of the codec: every package round-trips in both directions and both versions, a
//! recipe's values round-trip bit for bit, and no byte string makes a decoder panic.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use msp_rtde::package::{self, split};
use msp_rtde::{
    ControllerVersion, FieldType, Level, Package, Recipe, TextMessage, Value, decode_from_client,
    decode_from_controller,
};
use proptest::prelude::*;

fn name() -> impl Strategy<Value = String> {
    "[a-zA-Z_][a-zA-Z0-9_]{0,30}"
}

fn text() -> impl Strategy<Value = String> {
    proptest::collection::vec(any::<char>(), 0..40)
        .prop_map(|c| c.into_iter().collect::<String>())
        .prop_filter("at most 255 bytes", |s| s.len() <= 255)
}

fn level() -> impl Strategy<Value = Level> {
    prop_oneof![
        Just(Level::Exception),
        Just(Level::Error),
        Just(Level::Warning),
        Just(Level::Info)
    ]
}

fn field_type() -> impl Strategy<Value = FieldType> {
    proptest::sample::select(FieldType::ALL.to_vec())
}

fn value_of(t: FieldType) -> BoxedStrategy<Value> {
    match t {
        FieldType::Bool => any::<bool>().prop_map(Value::Bool).boxed(),
        FieldType::Uint8 => any::<u8>().prop_map(Value::Uint8).boxed(),
        FieldType::Uint32 => any::<u32>().prop_map(Value::Uint32).boxed(),
        FieldType::Uint64 => any::<u64>().prop_map(Value::Uint64).boxed(),
        FieldType::Int32 => any::<i32>().prop_map(Value::Int32).boxed(),
        FieldType::Double => any::<u64>()
            .prop_map(|b| Value::Double(f64::from_bits(b)))
            .boxed(),
        FieldType::Vector3d => any::<[u64; 3]>()
            .prop_map(|b| Value::Vector3d(b.map(f64::from_bits)))
            .boxed(),
        FieldType::Vector6d => any::<[u64; 6]>()
            .prop_map(|b| Value::Vector6d(b.map(f64::from_bits)))
            .boxed(),
        FieldType::Vector6Int32 => any::<[i32; 6]>().prop_map(Value::Vector6Int32).boxed(),
        FieldType::Vector6Uint32 => any::<[u32; 6]>().prop_map(Value::Vector6Uint32).boxed(),
    }
}

/// A value compared by its bytes (a NaN equals itself).
fn wire(v: &Value) -> Vec<u8> {
    let mut out = Vec::new();
    v.encode(&mut out);
    out
}

/// Packages a client sends (the frequency a positive finite double).
fn client_package() -> impl Strategy<Value = Package> {
    prop_oneof![
        any::<u16>().prop_map(Package::RequestProtocolVersion),
        Just(Package::GetControllerVersion),
        (1e-3f64..1e4, proptest::collection::vec(name(), 1..8)).prop_map(
            |(frequency_hz, names)| Package::SetupOutputs {
                frequency_hz,
                names
            }
        ),
        proptest::collection::vec(name(), 1..8).prop_map(|names| Package::SetupInputs { names }),
        Just(Package::Start),
        Just(Package::Pause),
        data(),
        message(),
    ]
}

/// A data package of any recipe id and payload (sent both ways).
fn data() -> impl Strategy<Value = Package> {
    (any::<u8>(), proptest::collection::vec(any::<u8>(), 0..200))
        .prop_map(|(recipe_id, payload)| Package::Data { recipe_id, payload })
}

/// A text message (sent both ways).
fn message() -> impl Strategy<Value = Package> {
    (text(), text(), level()).prop_map(|(message, source, level)| {
        Package::TextMessage(TextMessage {
            message,
            source,
            level,
        })
    })
}

/// A setup reply's recipe id and its comma-separated types.
fn reply() -> impl Strategy<Value = (u8, String)> {
    (any::<u8>(), proptest::collection::vec(field_type(), 1..8))
        .prop_map(|(id, t)| (id, t.iter().map(|t| t.name()).collect::<Vec<_>>().join(",")))
}

/// Packages a controller sends.
fn controller_package() -> impl Strategy<Value = Package> {
    prop_oneof![
        any::<bool>().prop_map(Package::ProtocolVersionAccepted),
        any::<[u32; 4]>().prop_map(|v| Package::ControllerVersion(ControllerVersion {
            major: v[0],
            minor: v[1],
            bugfix: v[2],
            build: v[3]
        })),
        reply().prop_map(|(recipe_id, types)| Package::SetupOutputsReply { recipe_id, types }),
        reply().prop_map(|(recipe_id, types)| Package::SetupInputsReply { recipe_id, types }),
        any::<bool>().prop_map(Package::StartAccepted),
        any::<bool>().prop_map(Package::PauseAccepted),
        data(),
        message(),
    ]
}

/// What version 1 keeps of a package: no source in a text message, no recipe id on an
/// output setup reply, no frequency on an output setup (125 Hz).
fn as_version(p: Package, version: u16) -> Package {
    if version >= 2 {
        return p;
    }
    match p {
        Package::TextMessage(m) => Package::TextMessage(TextMessage {
            source: String::new(),
            ..m
        }),
        Package::SetupOutputsReply { types, .. } => Package::SetupOutputsReply {
            recipe_id: 0,
            types,
        },
        Package::SetupOutputs { names, .. } => Package::SetupOutputs {
            frequency_hz: 125.0,
            names,
        },
        p => p,
    }
}

proptest! {
    #[test]
    fn prop_client_packages_round_trip(p in client_package(), version in 1u16..=2) {
        let mut bytes = Vec::new();
        p.encode(version, &mut bytes).unwrap();
        let f = split(&bytes).unwrap().unwrap();
        prop_assert!(f.rest.is_empty());
        prop_assert_eq!(f.code, p.code());
        let back = decode_from_client(f.code, f.payload, version).unwrap();
        prop_assert_eq!(back, as_version(p, version));
    }

    #[test]
    fn prop_controller_packages_round_trip(p in controller_package(), version in 1u16..=2) {
        let mut bytes = Vec::new();
        p.encode(version, &mut bytes).unwrap();
        let f = split(&bytes).unwrap().unwrap();
        prop_assert!(f.rest.is_empty());
        let back = decode_from_controller(f.code, f.payload, version).unwrap();
        prop_assert_eq!(back, as_version(p, version));
    }

    #[test]
    fn prop_recipe_values_round_trip_bit_for_bit(
        values in proptest::collection::vec(field_type(), 0..12)
            .prop_flat_map(|t| t.into_iter().map(value_of).collect::<Vec<_>>())
    ) {
        let names: Vec<String> = (0..values.len()).map(|i| format!("f{i}")).collect();
        let recipe = Recipe::new(1, names, values.iter().map(Value::field_type).collect());
        let mut bytes = Vec::new();
        recipe.encode(&values, &mut bytes).unwrap();
        prop_assert_eq!(bytes.len(), recipe.payload_len());
        let mut back = Vec::new();
        recipe.decode_into(&bytes, &mut back).unwrap();
        prop_assert_eq!(back.iter().map(wire).collect::<Vec<_>>(), values.iter().map(wire).collect::<Vec<_>>());
    }

    #[test]
    fn prop_no_bytes_make_a_decoder_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300), version in 0u16..4) {
        // Framing, then both directions, over every package in the stream.
        let mut rest = &bytes[..];
        while let Ok(Some(f)) = split(rest) {
            let _ = decode_from_controller(f.code, f.payload, version);
            let _ = decode_from_client(f.code, f.payload, version);
            rest = f.rest;
        }
        // Every type byte on the raw bytes as a payload.
        for code in [b'V', b'v', b'M', b'U', b'O', b'I', b'S', b'P', b'?'] {
            let _ = decode_from_controller(code, &bytes, version);
            let _ = decode_from_client(code, &bytes, version);
        }
        // A reply's type list against names of any count.
        if let Ok(s) = core::str::from_utf8(&bytes) {
            let names: Vec<String> = (0..s.split(',').count()).map(|i| format!("f{i}")).collect();
            let _ = Recipe::from_reply(1, &names, s);
        }
        let recipe = Recipe::new(1, vec!["b".into(), "q".into()], vec![FieldType::Bool, FieldType::Vector6d]);
        let mut out = Vec::new();
        let _ = recipe.decode_into(&bytes, &mut out);
    }

    #[test]
    fn prop_a_valid_header_frames_exactly_its_size(size in 3u16..600, extra in 0usize..20, code in any::<u8>()) {
        let mut bytes = size.to_be_bytes().to_vec();
        bytes.push(code);
        bytes.resize(usize::from(size) + extra, 0xAB);
        let f = split(&bytes).unwrap().unwrap();
        prop_assert_eq!(f.code, code);
        prop_assert_eq!(f.payload.len(), usize::from(size) - package::HEADER_LEN);
        prop_assert_eq!(f.rest.len(), extra);
        // One byte short of the package: not yet complete.
        prop_assert_eq!(split(&bytes[..usize::from(size) - 1]).unwrap(), None);
    }
}

/// A stream whose reads come from a byte string and whose writes are dropped.
struct Replay(std::io::Cursor<Vec<u8>>);

impl std::io::Read for Replay {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.0.read(buf)
    }
}

impl std::io::Write for Replay {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

/// A controller that serves every field the table lists, as zeros.
struct Zeros;

impl msp_rtde::ControllerState for Zeros {
    fn output(&self, _name: &str, t: FieldType) -> Option<Value> {
        Some(Value::zero(t))
    }
    fn input(&mut self, _name: &str, _value: Value) {}
}

proptest! {
    #[test]
    fn prop_a_controller_session_never_panics_on_any_bytes(
        bytes in proptest::collection::vec(any::<u8>(), 0..400),
        session_start in proptest::collection::vec(client_package(), 0..6),
    ) {
        // A valid start (so the hostile bytes meet a session in every state), then noise.
        let mut stream = Vec::new();
        for p in &session_start {
            let _ = p.encode(2, &mut stream);
        }
        stream.extend_from_slice(&bytes);
        let mut session = msp_rtde::Session::new(Replay(std::io::Cursor::new(stream)));
        let mut state = Zeros;
        for _ in 0..64 {
            match session.handle(&mut state) {
                Ok(true) => {
                    let _ = session.publish(&state);
                }
                Ok(false) | Err(_) => break,
            }
        }
    }
}
