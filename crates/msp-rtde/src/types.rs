//! RTDE's field types and their values on the wire (big-endian).

use crate::error::{Result, RtdeError};

/// The type of an RTDE field, as the controller names it in a setup reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FieldType {
    /// `BOOL`: one byte, 0 or 1.
    Bool,
    /// `UINT8`.
    Uint8,
    /// `UINT32`.
    Uint32,
    /// `UINT64`.
    Uint64,
    /// `INT32`.
    Int32,
    /// `DOUBLE`: IEEE 754 binary64.
    Double,
    /// `VECTOR3D`: three doubles.
    Vector3d,
    /// `VECTOR6D`: six doubles (joints, or a pose `x, y, z, rx, ry, rz`).
    Vector6d,
    /// `VECTOR6INT32`: six `INT32`.
    Vector6Int32,
    /// `VECTOR6UINT32`: six `UINT32`.
    Vector6Uint32,
}

impl FieldType {
    /// Every type, in the order of UR's guide.
    pub const ALL: [FieldType; 10] = [
        FieldType::Bool,
        FieldType::Uint8,
        FieldType::Uint32,
        FieldType::Uint64,
        FieldType::Int32,
        FieldType::Double,
        FieldType::Vector3d,
        FieldType::Vector6d,
        FieldType::Vector6Int32,
        FieldType::Vector6Uint32,
    ];

    /// The name on the wire (`"DOUBLE"`, `"VECTOR6D"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            FieldType::Bool => "BOOL",
            FieldType::Uint8 => "UINT8",
            FieldType::Uint32 => "UINT32",
            FieldType::Uint64 => "UINT64",
            FieldType::Int32 => "INT32",
            FieldType::Double => "DOUBLE",
            FieldType::Vector3d => "VECTOR3D",
            FieldType::Vector6d => "VECTOR6D",
            FieldType::Vector6Int32 => "VECTOR6INT32",
            FieldType::Vector6Uint32 => "VECTOR6UINT32",
        }
    }

    /// The type of a wire name, `None` for a name that is not a type (including the
    /// answers `NOT_FOUND` and `IN_USE`).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|t| t.name() == name)
    }

    /// Bytes one value takes.
    pub fn size(self) -> usize {
        match self {
            FieldType::Bool | FieldType::Uint8 => 1,
            FieldType::Uint32 | FieldType::Int32 => 4,
            FieldType::Uint64 | FieldType::Double => 8,
            FieldType::Vector3d => 24,
            FieldType::Vector6d => 48,
            FieldType::Vector6Int32 | FieldType::Vector6Uint32 => 24,
        }
    }
}

impl core::fmt::Display for FieldType {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// One field's value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Value {
    /// A `BOOL`.
    Bool(bool),
    /// A `UINT8`.
    Uint8(u8),
    /// A `UINT32`.
    Uint32(u32),
    /// A `UINT64`.
    Uint64(u64),
    /// An `INT32`.
    Int32(i32),
    /// A `DOUBLE`.
    Double(f64),
    /// A `VECTOR3D`.
    Vector3d([f64; 3]),
    /// A `VECTOR6D`.
    Vector6d([f64; 6]),
    /// A `VECTOR6INT32`.
    Vector6Int32([i32; 6]),
    /// A `VECTOR6UINT32`.
    Vector6Uint32([u32; 6]),
}

impl Value {
    /// The value's type.
    pub fn field_type(&self) -> FieldType {
        match self {
            Value::Bool(_) => FieldType::Bool,
            Value::Uint8(_) => FieldType::Uint8,
            Value::Uint32(_) => FieldType::Uint32,
            Value::Uint64(_) => FieldType::Uint64,
            Value::Int32(_) => FieldType::Int32,
            Value::Double(_) => FieldType::Double,
            Value::Vector3d(_) => FieldType::Vector3d,
            Value::Vector6d(_) => FieldType::Vector6d,
            Value::Vector6Int32(_) => FieldType::Vector6Int32,
            Value::Vector6Uint32(_) => FieldType::Vector6Uint32,
        }
    }

    /// The zero of a type (`false`, 0, the zero vector).
    pub fn zero(t: FieldType) -> Self {
        match t {
            FieldType::Bool => Value::Bool(false),
            FieldType::Uint8 => Value::Uint8(0),
            FieldType::Uint32 => Value::Uint32(0),
            FieldType::Uint64 => Value::Uint64(0),
            FieldType::Int32 => Value::Int32(0),
            FieldType::Double => Value::Double(0.0),
            FieldType::Vector3d => Value::Vector3d([0.0; 3]),
            FieldType::Vector6d => Value::Vector6d([0.0; 6]),
            FieldType::Vector6Int32 => Value::Vector6Int32([0; 6]),
            FieldType::Vector6Uint32 => Value::Vector6Uint32([0; 6]),
        }
    }

    /// The value as a double, for `DOUBLE`.
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Value::Double(v) => Some(v),
            _ => None,
        }
    }

    /// The value as six doubles, for `VECTOR6D`.
    pub fn as_vector6(&self) -> Option<[f64; 6]> {
        match *self {
            Value::Vector6d(v) => Some(v),
            _ => None,
        }
    }

    /// The value as an integer, for every integer type and `BOOL`.
    pub fn as_i64(&self) -> Option<i64> {
        match *self {
            Value::Bool(b) => Some(i64::from(b)),
            Value::Uint8(v) => Some(i64::from(v)),
            Value::Uint32(v) => Some(i64::from(v)),
            Value::Int32(v) => Some(i64::from(v)),
            Value::Uint64(v) => i64::try_from(v).ok(),
            _ => None,
        }
    }

    /// Appends the value's bytes (big-endian) to `out`.
    pub fn encode(&self, out: &mut Vec<u8>) {
        match self {
            Value::Bool(b) => out.push(u8::from(*b)),
            Value::Uint8(v) => out.push(*v),
            Value::Uint32(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Uint64(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Int32(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Double(v) => out.extend_from_slice(&v.to_be_bytes()),
            Value::Vector3d(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Value::Vector6d(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Value::Vector6Int32(v) => v
                .iter()
                .for_each(|x| out.extend_from_slice(&x.to_be_bytes())),
            Value::Vector6Uint32(v) => {
                v.iter()
                    .for_each(|x| out.extend_from_slice(&x.to_be_bytes()));
            }
        }
    }

    /// Reads a value of type `t` from the front of `bytes`; returns it and the bytes left.
    ///
    /// # Errors
    /// [`RtdeError::Truncated`] when `bytes` is shorter than the type, [`RtdeError::Value`]
    /// for a `BOOL` byte other than 0 or 1.
    pub fn decode(t: FieldType, bytes: &[u8]) -> Result<(Self, &[u8])> {
        let (head, rest) = take(bytes, t.size(), t.name())?;
        let v = match t {
            FieldType::Bool => match head[0] {
                0 => Value::Bool(false),
                1 => Value::Bool(true),
                b => {
                    return Err(RtdeError::Value {
                        index: 0,
                        reason: format!("a BOOL byte of {b}, not 0 or 1"),
                    });
                }
            },
            FieldType::Uint8 => Value::Uint8(head[0]),
            FieldType::Uint32 => Value::Uint32(u32::from_be_bytes(array(head))),
            FieldType::Uint64 => Value::Uint64(u64::from_be_bytes(array(head))),
            FieldType::Int32 => Value::Int32(i32::from_be_bytes(array(head))),
            FieldType::Double => Value::Double(f64::from_be_bytes(array(head))),
            FieldType::Vector3d => Value::Vector3d(doubles(head)),
            FieldType::Vector6d => Value::Vector6d(doubles(head)),
            FieldType::Vector6Int32 => Value::Vector6Int32(core::array::from_fn(|i| {
                i32::from_be_bytes(array(&head[4 * i..]))
            })),
            FieldType::Vector6Uint32 => Value::Vector6Uint32(core::array::from_fn(|i| {
                u32::from_be_bytes(array(&head[4 * i..]))
            })),
        };
        Ok((v, rest))
    }
}

/// Splits `n` bytes off the front of `bytes`.
pub(crate) fn take<'a>(
    bytes: &'a [u8],
    n: usize,
    what: &'static str,
) -> Result<(&'a [u8], &'a [u8])> {
    if bytes.len() < n {
        return Err(RtdeError::Truncated {
            what,
            need: n,
            have: bytes.len(),
        });
    }
    Ok(bytes.split_at(n))
}

/// The first `K` bytes of `b` (the caller has checked the length).
fn array<const K: usize>(b: &[u8]) -> [u8; K] {
    core::array::from_fn(|i| b[i])
}

fn doubles<const K: usize>(b: &[u8]) -> [f64; K] {
    core::array::from_fn(|i| f64::from_be_bytes(array(&b[8 * i..])))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_type_round_trips_its_name_and_its_size() {
        for t in FieldType::ALL {
            assert_eq!(FieldType::from_name(t.name()), Some(t));
            let mut out = Vec::new();
            Value::zero(t).encode(&mut out);
            assert_eq!(out.len(), t.size(), "{t}");
        }
        assert_eq!(FieldType::from_name("NOT_FOUND"), None);
        assert_eq!(FieldType::from_name("double"), None);
    }

    #[test]
    fn values_are_big_endian() {
        let mut out = Vec::new();
        Value::Uint32(0x0102_0304).encode(&mut out);
        Value::Int32(-2).encode(&mut out);
        Value::Double(1.0).encode(&mut out);
        assert_eq!(
            out,
            [
                1, 2, 3, 4, 0xff, 0xff, 0xff, 0xfe, 0x3f, 0xf0, 0, 0, 0, 0, 0, 0
            ]
        );
        let (v, rest) = Value::decode(FieldType::Uint32, &out).unwrap();
        assert_eq!(v, Value::Uint32(0x0102_0304));
        let (v, rest) = Value::decode(FieldType::Int32, rest).unwrap();
        assert_eq!(v, Value::Int32(-2));
        let (v, rest) = Value::decode(FieldType::Double, rest).unwrap();
        assert_eq!((v, rest.len()), (Value::Double(1.0), 0));
    }

    #[test]
    fn a_short_buffer_and_a_bad_bool_are_typed_errors() {
        let e = Value::decode(FieldType::Vector6d, &[0; 47]).unwrap_err();
        assert!(
            matches!(
                e,
                RtdeError::Truncated {
                    need: 48,
                    have: 47,
                    ..
                }
            ),
            "{e}"
        );
        let e = Value::decode(FieldType::Bool, &[2]).unwrap_err();
        assert!(e.to_string().contains("BOOL byte of 2"), "{e}");
    }

    #[test]
    fn accessors_read_their_types_only() {
        assert_eq!(Value::Double(2.5).as_f64(), Some(2.5));
        assert_eq!(Value::Int32(3).as_f64(), None);
        assert_eq!(Value::Vector6d([1.0; 6]).as_vector6(), Some([1.0; 6]));
        assert_eq!(Value::Uint8(7).as_i64(), Some(7));
        assert_eq!(Value::Bool(true).as_i64(), Some(1));
        assert_eq!(Value::Uint64(u64::MAX).as_i64(), None);
        assert_eq!(Value::Double(1.0).as_i64(), None);
    }
}
