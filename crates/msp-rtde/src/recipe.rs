//! A recipe: the fields of one setup (outputs the controller streams, or inputs the client
//! writes), their types from the controller's reply, and the codec of its data packages.

use crate::error::{Result, RtdeError};
use crate::types::{FieldType, Value};

/// One configured recipe.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recipe {
    id: u8,
    names: Vec<String>,
    types: Vec<FieldType>,
    payload_len: usize,
}

impl Recipe {
    /// The recipe `id` of `names` from the controller's comma-separated `types` reply.
    ///
    /// # Errors
    /// [`RtdeError::NotFound`] or [`RtdeError::InUse`] naming the first field the controller
    /// refused, [`RtdeError::UnknownType`] for any other name, [`RtdeError::TypeCount`] when
    /// the reply has another number of types than `names`.
    pub fn from_reply(id: u8, names: &[String], types: &str) -> Result<Self> {
        let parts: Vec<&str> = if types.is_empty() {
            Vec::new()
        } else {
            types.split(',').collect()
        };
        if parts.len() != names.len() {
            return Err(RtdeError::TypeCount {
                asked: names.len(),
                got: parts.len(),
            });
        }
        let mut parsed = Vec::with_capacity(parts.len());
        for (name, t) in names.iter().zip(&parts) {
            parsed.push(match *t {
                "NOT_FOUND" => {
                    return Err(RtdeError::NotFound {
                        field: name.clone(),
                    });
                }
                "IN_USE" => {
                    return Err(RtdeError::InUse {
                        field: name.clone(),
                    });
                }
                other => FieldType::from_name(other).ok_or_else(|| RtdeError::UnknownType {
                    name: other.to_owned(),
                })?,
            });
        }
        Ok(Self::new(id, names.to_vec(), parsed))
    }

    /// A recipe of known types (what a controller builds from its own table).
    pub fn new(id: u8, names: Vec<String>, types: Vec<FieldType>) -> Self {
        let payload_len = types.iter().map(|t| t.size()).sum();
        Self {
            id,
            names,
            types,
            payload_len,
        }
    }

    /// The recipe's id.
    pub fn id(&self) -> u8 {
        self.id
    }

    /// The field names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The field types, in order.
    pub fn types(&self) -> &[FieldType] {
        &self.types
    }

    /// Where `name` sits in the recipe.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Bytes of one data package's values.
    pub fn payload_len(&self) -> usize {
        self.payload_len
    }

    /// The values of a data package's `payload` into `out` (cleared first; no allocation
    /// once `out` holds the recipe's length).
    ///
    /// # Errors
    /// [`RtdeError::PayloadLength`] for a payload of another length than the recipe's,
    /// [`RtdeError::Value`] for a `BOOL` byte other than 0 or 1.
    pub fn decode_into(&self, payload: &[u8], out: &mut Vec<Value>) -> Result<()> {
        if payload.len() != self.payload_len {
            return Err(RtdeError::PayloadLength {
                package: "DATA_PACKAGE",
                len: payload.len(),
                expected: "the recipe's length",
            });
        }
        out.clear();
        let mut rest = payload;
        for (index, t) in self.types.iter().enumerate() {
            let (v, r) = Value::decode(*t, rest).map_err(|e| match e {
                RtdeError::Value { reason, .. } => RtdeError::Value { index, reason },
                e => e,
            })?;
            out.push(v);
            rest = r;
        }
        Ok(())
    }

    /// A whole data package of `values` (header, the recipe's id, the values) in `out`,
    /// replacing what it held: what a client sends its inputs in and a controller its outputs,
    /// in both protocol versions, without allocating once `out` has grown to it.
    ///
    /// # Errors
    /// As [`Recipe::encode`], and [`RtdeError::TooLarge`] beyond 65535 bytes.
    pub fn data_package(&self, values: &[Value], out: &mut Vec<u8>) -> Result<()> {
        out.clear();
        out.extend_from_slice(&[0, 0, crate::package::code::DATA_PACKAGE, self.id]);
        self.encode(values, out)?;
        let len = out.len();
        let size = u16::try_from(len).map_err(|_| RtdeError::TooLarge { len })?;
        out[..2].copy_from_slice(&size.to_be_bytes());
        Ok(())
    }

    /// The encoded `values` (in the recipe's order and types) appended to `out`.
    ///
    /// # Errors
    /// [`RtdeError::Value`] for a count or a type that does not match the recipe; `out` is
    /// unchanged then.
    pub fn encode(&self, values: &[Value], out: &mut Vec<u8>) -> Result<()> {
        if values.len() != self.types.len() {
            return Err(RtdeError::Value {
                index: values.len().min(self.types.len()),
                reason: format!("{} values for {} fields", values.len(), self.types.len()),
            });
        }
        if let Some((index, (v, t))) = values
            .iter()
            .zip(&self.types)
            .enumerate()
            .find(|(_, (v, t))| v.field_type() != **t)
        {
            return Err(RtdeError::Value {
                index,
                reason: format!(
                    "a {} for field `{}` of type {t}",
                    v.field_type(),
                    self.names[index]
                ),
            });
        }
        values.iter().for_each(|v| v.encode(out));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: &[&str]) -> Vec<String> {
        n.iter().map(|s| (*s).to_owned()).collect()
    }

    #[test]
    fn a_reply_names_the_field_it_refused() {
        let n = names(&["timestamp", "bogus"]);
        let e = Recipe::from_reply(1, &n, "DOUBLE,NOT_FOUND").unwrap_err();
        assert!(
            matches!(&e, RtdeError::NotFound { field } if field == "bogus"),
            "{e}"
        );
        let n = names(&["input_int_register_0"]);
        let e = Recipe::from_reply(1, &n, "IN_USE").unwrap_err();
        assert!(matches!(&e, RtdeError::InUse { field } if field == "input_int_register_0"));
        let e = Recipe::from_reply(1, &n, "DOUBLE,DOUBLE").unwrap_err();
        assert!(matches!(e, RtdeError::TypeCount { asked: 1, got: 2 }));
        let e = Recipe::from_reply(1, &n, "FLOAT").unwrap_err();
        assert!(matches!(e, RtdeError::UnknownType { .. }));
    }

    #[test]
    fn data_round_trips_and_wrong_values_are_refused() {
        let r = Recipe::from_reply(
            3,
            &names(&["timestamp", "actual_q", "robot_mode"]),
            "DOUBLE,VECTOR6D,INT32",
        )
        .unwrap();
        assert_eq!(
            (r.id(), r.payload_len(), r.index_of("actual_q")),
            (3, 60, Some(1))
        );
        let values = [
            Value::Double(12.5),
            Value::Vector6d([0.1, -0.2, 0.3, -0.4, 0.5, -0.6]),
            Value::Int32(7),
        ];
        let mut bytes = vec![];
        r.encode(&values, &mut bytes).unwrap();
        let mut back = Vec::new();
        r.decode_into(&bytes, &mut back).unwrap();
        assert_eq!(back, values);
        let e = r.encode(&values[..2], &mut bytes).unwrap_err();
        assert!(e.to_string().contains("2 values for 3 fields"), "{e}");
        let wrong = [values[0], values[1], Value::Uint32(7)];
        let e = r.encode(&wrong, &mut bytes).unwrap_err();
        assert!(e.to_string().contains("robot_mode"), "{e}");
        assert!(r.decode_into(&bytes[..59], &mut back).is_err());
    }
}
