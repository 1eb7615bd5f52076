//! Where the hardware loop's camera reading comes from: a [`VisionSource`], read once per
//! cycle, giving the latest features the camera delivered (or none while it does not see the
//! hole), as msp-plant's world holds them.
//!
//! The project's own camera stream ([`CameraStream`]) is a stand-in until a depth camera's
//! feature extractor exists: the simulated UR3 controller serves its world's camera on UDP,
//! one datagram per controller period, to every client that subscribed by sending
//! [`SUBSCRIBE`]. A datagram is 61 bytes, big-endian:
//!
//! | bytes | field |
//! | --- | --- |
//! | 0-3 | `u32` sequence number (from 1) |
//! | 4 | `u8` 1 when a reading follows, 0 when the camera holds none (the hole occluded or unseen) |
//! | 5-12 | `f64` capture time, s, on the controller's clock (RTDE's `timestamp`) |
//! | 13-60 | six `f64`: the features `A`, `B`, `C` (x, y each), m, in the section plane |

use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};

use msp_types::{FeatureVector, Vision};

/// What a client sends to subscribe.
pub const SUBSCRIBE: &[u8; 4] = b"MSPC";
/// A datagram's length.
pub const DATAGRAM_LEN: usize = 61;

/// Why there is no camera reading.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// A datagram of the wrong length or flag.
    #[error(
        "a camera datagram of {len} bytes or flag {flag}: expected {DATAGRAM_LEN} bytes, flag 0 or 1"
    )]
    Malformed {
        /// Its length.
        len: usize,
        /// Its flag byte.
        flag: u8,
    },
    /// A reading that is not finite.
    #[error("the camera's reading is not finite")]
    NotFinite,
    /// The socket.
    #[error("camera stream: {0}")]
    Io(#[from] std::io::Error),
}

/// One datagram of the stream.
pub fn encode(sequence: u32, vision: Option<&Vision>) -> [u8; DATAGRAM_LEN] {
    let mut b = [0u8; DATAGRAM_LEN];
    b[..4].copy_from_slice(&sequence.to_be_bytes());
    if let Some(v) = vision {
        b[4] = 1;
        b[5..13].copy_from_slice(&v.t_capture.to_be_bytes());
        for (i, x) in v.features.iter().enumerate() {
            b[13 + 8 * i..21 + 8 * i].copy_from_slice(&x.to_be_bytes());
        }
    }
    b
}

/// The sequence number and the reading of a datagram.
///
/// # Errors
/// [`VisionError::Malformed`], [`VisionError::NotFinite`].
pub fn decode(bytes: &[u8]) -> Result<(u32, Option<Vision>), VisionError> {
    let flag = bytes.get(4).copied().unwrap_or(0);
    if bytes.len() != DATAGRAM_LEN || flag > 1 {
        return Err(VisionError::Malformed {
            len: bytes.len(),
            flag,
        });
    }
    let f64_at = |i: usize| {
        let mut w = [0u8; 8];
        w.copy_from_slice(&bytes[i..i + 8]);
        f64::from_be_bytes(w)
    };
    let sequence = u32::from_be_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]);
    if flag == 0 {
        return Ok((sequence, None));
    }
    let v = Vision {
        t_capture: f64_at(5),
        features: FeatureVector::from_fn(|i, _| f64_at(13 + 8 * i)),
    };
    if !(v.t_capture.is_finite() && v.features.iter().all(|x| x.is_finite())) {
        return Err(VisionError::NotFinite);
    }
    Ok((sequence, Some(v)))
}

/// A camera read once per cycle (module docs).
pub trait VisionSource {
    /// The latest reading the camera holds (`None` while it sees no hole).
    ///
    /// # Errors
    /// [`VisionError`] for a broken stream or a malformed reading.
    fn latest(&mut self) -> Result<Option<Vision>, VisionError>;
}

/// No camera: the strategy runs on its initial belief and the contacts.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoCamera;

impl VisionSource for NoCamera {
    fn latest(&mut self) -> Result<Option<Vision>, VisionError> {
        Ok(None)
    }
}

/// The project's camera stream (module docs), subscribed to at a simulated controller.
#[derive(Debug)]
pub struct CameraStream {
    socket: UdpSocket,
    held: Option<Vision>,
    sequence: u32,
    buf: [u8; 128],
}

impl CameraStream {
    /// Subscribes to the stream at `addr`.
    ///
    /// # Errors
    /// [`VisionError::Io`].
    pub fn subscribe(addr: impl ToSocketAddrs) -> Result<Self, VisionError> {
        let addr: SocketAddr = addr.to_socket_addrs()?.next().ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::NotFound, "no camera address")
        })?;
        let local: SocketAddr = if addr.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let socket = UdpSocket::bind(local)?;
        socket.connect(addr)?;
        socket.set_nonblocking(true)?;
        socket.send(SUBSCRIBE)?;
        Ok(Self {
            socket,
            held: None,
            sequence: 0,
            buf: [0; 128],
        })
    }

    /// The last sequence number read (0 before any).
    pub fn sequence(&self) -> u32 {
        self.sequence
    }
}

impl VisionSource for CameraStream {
    fn latest(&mut self) -> Result<Option<Vision>, VisionError> {
        loop {
            match self.socket.recv(&mut self.buf) {
                Ok(n) => {
                    let (seq, v) = decode(&self.buf[..n])?;
                    // A datagram overtaken on the way keeps the newer reading.
                    if seq > self.sequence {
                        self.sequence = seq;
                        self.held = v;
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(self.held),
                Err(e) => return Err(e.into()),
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reading_and_its_absence_round_trip() {
        let v = Vision {
            t_capture: 1.25,
            features: FeatureVector::new(0.3, -0.01, 0.32, 0.0, 0.3, 0.01),
        };
        assert_eq!(decode(&encode(7, Some(&v))).unwrap(), (7, Some(v)));
        assert_eq!(decode(&encode(8, None)).unwrap(), (8, None));
        let mut bad = encode(9, Some(&v));
        bad[4] = 3;
        assert!(matches!(
            decode(&bad),
            Err(VisionError::Malformed { flag: 3, .. })
        ));
        assert!(decode(&bad[..10]).is_err());
        let nan = Vision {
            t_capture: f64::NAN,
            ..v
        };
        assert!(matches!(
            decode(&encode(1, Some(&nan))),
            Err(VisionError::NotFinite)
        ));
        assert_eq!(NoCamera.latest().unwrap(), None);
    }

    proptest::proptest! {
        #[test]
        fn any_bytes_decode_or_fail_without_panic(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..80)) {
            let _ = decode(&bytes);
        }

        #[test]
        fn readings_round_trip(seq in 1u32.., t in -1e6f64..1e6, f in proptest::array::uniform6(-10.0f64..10.0)) {
            let v = Vision { t_capture: t, features: FeatureVector::from(f) };
            proptest::prop_assert_eq!(decode(&encode(seq, Some(&v))).unwrap(), (seq, Some(v)));
        }
    }
}
