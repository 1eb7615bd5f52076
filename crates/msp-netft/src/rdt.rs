//! ATI's Raw Data Transfer (RDT) protocol on UDP port 49152: an 8-byte request starts or
//! stops a stream of 36-byte records, every field big-endian.
//!
//! | datagram | layout |
//! | --- | --- |
//! | request | `u16` header 0x1234, `u16` command, `u32` sample count (0: without end) |
//! | record | `u32` RDT sequence, `u32` F/T sequence, `u32` status, `i32` counts of Fx, Fy, Fz, Tx, Ty, Tz |
//!
//! The counts become newtons and newton-metres through the device's calibration
//! ([`crate::Calibration`]).

use crate::error::{NetFtError, Result};

/// The RDT interface's UDP port.
pub const PORT: u16 = 49_152;
/// The first field of every request.
pub const HEADER: u16 = 0x1234;
/// A request's length, bytes.
pub const REQUEST_LEN: usize = 8;
/// A record's length, bytes.
pub const RECORD_LEN: usize = 36;

/// An RDT command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// 0x0000: stop streaming.
    Stop,
    /// 0x0002: stream in real time, a record per sample.
    RealTime,
    /// 0x0003: stream in buffered mode (several records per datagram on a real device;
    /// answered here as real time).
    Buffered,
    /// 0x0004: multi-unit streaming (as real time for one unit).
    MultiUnit,
    /// 0x0041: reset the threshold latch.
    ResetThresholdLatch,
    /// 0x0042: set the software bias (the next readings are relative to the current one).
    SetSoftwareBias,
}

impl Command {
    /// The command's code.
    pub fn code(self) -> u16 {
        match self {
            Command::Stop => 0x0000,
            Command::RealTime => 0x0002,
            Command::Buffered => 0x0003,
            Command::MultiUnit => 0x0004,
            Command::ResetThresholdLatch => 0x0041,
            Command::SetSoftwareBias => 0x0042,
        }
    }

    /// The command of `code`.
    ///
    /// # Errors
    /// [`NetFtError::Command`] for a code the interface does not define.
    pub fn from_code(code: u16) -> Result<Self> {
        Ok(match code {
            0x0000 => Command::Stop,
            0x0002 => Command::RealTime,
            0x0003 => Command::Buffered,
            0x0004 => Command::MultiUnit,
            0x0041 => Command::ResetThresholdLatch,
            0x0042 => Command::SetSoftwareBias,
            c => return Err(NetFtError::Command(c)),
        })
    }

    /// Whether the command starts a stream.
    pub fn streams(self) -> bool {
        matches!(
            self,
            Command::RealTime | Command::Buffered | Command::MultiUnit
        )
    }
}

/// A request to the sensor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Request {
    /// What to do.
    pub command: Command,
    /// How many records to send (0: until stopped).
    pub sample_count: u32,
}

impl Request {
    /// The request's bytes.
    pub fn encode(&self) -> [u8; REQUEST_LEN] {
        let mut b = [0u8; REQUEST_LEN];
        b[..2].copy_from_slice(&HEADER.to_be_bytes());
        b[2..4].copy_from_slice(&self.command.code().to_be_bytes());
        b[4..].copy_from_slice(&self.sample_count.to_be_bytes());
        b
    }

    /// The request of `bytes`.
    ///
    /// # Errors
    /// [`NetFtError::Length`], [`NetFtError::Header`], [`NetFtError::Command`].
    pub fn decode(bytes: &[u8]) -> Result<Self> {
        let b: &[u8; REQUEST_LEN] = bytes.try_into().map_err(|_| NetFtError::Length {
            what: "RDT request",
            len: bytes.len(),
            expected: REQUEST_LEN,
        })?;
        let header = u16::from_be_bytes([b[0], b[1]]);
        if header != HEADER {
            return Err(NetFtError::Header { got: header });
        }
        Ok(Self {
            command: Command::from_code(u16::from_be_bytes([b[2], b[3]]))?,
            sample_count: u32::from_be_bytes([b[4], b[5], b[6], b[7]]),
        })
    }
}

/// One record of the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Record {
    /// The datagram's number since the stream started (RDT sequence).
    pub rdt_sequence: u32,
    /// The sample's number since the sensor booted (F/T sequence).
    pub ft_sequence: u32,
    /// The status word: 0 when healthy; any bit set is a fault the sensor reports.
    pub status: u32,
    /// Fx, Fy, Fz, Tx, Ty, Tz in counts.
    pub counts: [i32; 6],
}

impl Record {
    /// The record's bytes.
    pub fn encode(&self) -> [u8; RECORD_LEN] {
        let mut b = [0u8; RECORD_LEN];
        b[..4].copy_from_slice(&self.rdt_sequence.to_be_bytes());
        b[4..8].copy_from_slice(&self.ft_sequence.to_be_bytes());
        b[8..12].copy_from_slice(&self.status.to_be_bytes());
        for (i, c) in self.counts.iter().enumerate() {
            b[12 + 4 * i..16 + 4 * i].copy_from_slice(&c.to_be_bytes());
        }
        b
    }

    /// The record of `bytes`.
    ///
    /// # Errors
    /// [`NetFtError::Length`] for a datagram that is not 36 bytes.
    pub fn decode(bytes: &[u8]) -> Result<Self> {
        if bytes.len() != RECORD_LEN {
            return Err(NetFtError::Length {
                what: "RDT record",
                len: bytes.len(),
                expected: RECORD_LEN,
            });
        }
        let word = |i: usize| [bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]];
        let mut counts = [0i32; 6];
        for (k, c) in counts.iter_mut().enumerate() {
            *c = i32::from_be_bytes(word(12 + 4 * k));
        }
        Ok(Self {
            rdt_sequence: u32::from_be_bytes(word(0)),
            ft_sequence: u32::from_be_bytes(word(4)),
            status: u32::from_be_bytes(word(8)),
            counts,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn a_start_request_is_ati_s_eight_bytes() {
        let r = Request {
            command: Command::RealTime,
            sample_count: 0,
        };
        assert_eq!(r.encode(), [0x12, 0x34, 0, 2, 0, 0, 0, 0]);
        assert_eq!(Request::decode(&r.encode()).unwrap(), r);
        assert!(matches!(
            Request::decode(&[0x43, 0x21, 0, 2, 0, 0, 0, 0]),
            Err(NetFtError::Header { got: 0x4321 })
        ));
        assert!(matches!(
            Request::decode(&[0x12, 0x34, 0, 9, 0, 0, 0, 0]),
            Err(NetFtError::Command(9))
        ));
        assert!(matches!(
            Request::decode(&[0x12, 0x34, 0, 2]),
            Err(NetFtError::Length { len: 4, .. })
        ));
        for c in [
            Command::Stop,
            Command::RealTime,
            Command::Buffered,
            Command::MultiUnit,
            Command::ResetThresholdLatch,
            Command::SetSoftwareBias,
        ] {
            assert_eq!(Command::from_code(c.code()).unwrap(), c);
        }
    }

    #[test]
    fn a_record_s_fields_sit_where_the_manual_puts_them() {
        let r = Record {
            rdt_sequence: 1,
            ft_sequence: 0x0102_0304,
            status: 0x8000_0000,
            counts: [-1, 2, -3, 4, -5, 6],
        };
        let b = r.encode();
        assert_eq!(&b[4..8], &[1, 2, 3, 4]);
        assert_eq!(&b[8..12], &[0x80, 0, 0, 0]);
        assert_eq!(&b[12..16], &[0xff; 4]);
        assert_eq!(Record::decode(&b).unwrap(), r);
        assert!(Record::decode(&b[..35]).is_err());
    }

    proptest! {
        #[test]
        fn records_round_trip(
            rdt in any::<u32>(), ft in any::<u32>(), status in any::<u32>(),
            counts in any::<[i32; 6]>(),
        ) {
            let r = Record { rdt_sequence: rdt, ft_sequence: ft, status, counts };
            prop_assert_eq!(Record::decode(&r.encode()).unwrap(), r);
        }

        #[test]
        fn any_bytes_decode_or_fail_without_panic(bytes in proptest::collection::vec(any::<u8>(), 0..64)) {
            let _ = Record::decode(&bytes);
            let _ = Request::decode(&bytes);
        }
    }
}
