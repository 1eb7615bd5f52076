//! Where the hardware loop's camera reading comes from: a [`VisionSource`], read once per
//! cycle, giving the latest features the camera delivered (or none while it does not see the
//! hole), as msp-plant's world holds them.
//!
//! The project's own camera stream ([`CameraStream`]) carries a camera's readings to the
//! hardware loop: the simulated UR3 controller serves its world's camera on UDP, one datagram
//! per controller period, to every client that subscribed by sending [`SUBSCRIBE`]; a camera
//! process running msp-vision's extractor on a real depth camera sends the same datagrams. A
//! datagram is big-endian:
//!
//! | bytes | field |
//! | --- | --- |
//! | 0-3 | `u32` sequence number (from 1) |
//! | 4 | `u8` flag: 0 the camera holds no reading (the hole occluded or unseen), 1 a reading, 2 a reading with its covariance |
//! | 5-12 | `f64` capture time, s, on the controller's clock (RTDE's `timestamp`) |
//! | 13-60 | six `f64`: the features `A`, `B`, `C` (x, y each), m, in the section plane |
//! | 61-228 | flag 2 only: 21 `f64`, the covariance's upper triangle row by row, m^2 |
//!
//! Flags 0 and 1 make a [`DATAGRAM_LEN`]-byte datagram, flag 2 a [`COVARIANCE_DATAGRAM_LEN`]-byte
//! one. The covariance is raw data, like the features: decoding checks that it is finite;
//! whether it is a covariance (symmetric positive definite) the safety layer judges, and
//! drops the reading when it is not.

use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};

use msp_types::{FeatureCovariance, FeatureVector, Vision};

/// What a client sends to subscribe.
pub const SUBSCRIBE: &[u8; 4] = b"MSPC";
/// A datagram's length without a covariance (flags 0 and 1).
pub const DATAGRAM_LEN: usize = 61;
/// A datagram's length with the covariance (flag 2).
pub const COVARIANCE_DATAGRAM_LEN: usize = DATAGRAM_LEN + 21 * 8;

/// Why there is no camera reading.
#[derive(Debug, thiserror::Error)]
pub enum VisionError {
    /// A datagram of the wrong length or flag.
    #[error(
        "a camera datagram of {len} bytes or flag {flag}: expected {DATAGRAM_LEN} bytes with flag 0 or 1, or {COVARIANCE_DATAGRAM_LEN} with flag 2"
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

/// One encoded datagram of the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Datagram {
    bytes: [u8; COVARIANCE_DATAGRAM_LEN],
    len: usize,
}

impl Datagram {
    /// Its bytes, as sent.
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

/// The upper triangle's `(row, column)` in the datagram's order.
fn upper_triangle() -> impl Iterator<Item = (usize, usize)> {
    (0..6).flat_map(|i| (i..6).map(move |j| (i, j)))
}

/// One datagram of the stream.
pub fn encode(sequence: u32, vision: Option<&Vision>) -> Datagram {
    let mut b = [0u8; COVARIANCE_DATAGRAM_LEN];
    b[..4].copy_from_slice(&sequence.to_be_bytes());
    let mut len = DATAGRAM_LEN;
    if let Some(v) = vision {
        b[4] = 1;
        b[5..13].copy_from_slice(&v.t_capture.to_be_bytes());
        for (i, x) in v.features.iter().enumerate() {
            b[13 + 8 * i..21 + 8 * i].copy_from_slice(&x.to_be_bytes());
        }
        if let Some(c) = &v.covariance {
            b[4] = 2;
            for (k, (i, j)) in upper_triangle().enumerate() {
                let at = DATAGRAM_LEN + 8 * k;
                b[at..at + 8].copy_from_slice(&c[(i, j)].to_be_bytes());
            }
            len = COVARIANCE_DATAGRAM_LEN;
        }
    }
    Datagram { bytes: b, len }
}

/// The sequence number and the reading of a datagram.
///
/// # Errors
/// [`VisionError::Malformed`], [`VisionError::NotFinite`] (the features, the time or the
/// covariance).
pub fn decode(bytes: &[u8]) -> Result<(u32, Option<Vision>), VisionError> {
    let flag = bytes.get(4).copied().unwrap_or(0);
    let expected = match flag {
        0 | 1 => DATAGRAM_LEN,
        2 => COVARIANCE_DATAGRAM_LEN,
        _ => 0,
    };
    if bytes.len() != expected {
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
    let mut v = Vision::new(f64_at(5), FeatureVector::from_fn(|i, _| f64_at(13 + 8 * i)));
    if !(v.t_capture.is_finite() && v.features.iter().all(|x| x.is_finite())) {
        return Err(VisionError::NotFinite);
    }
    if flag == 2 {
        let mut c = FeatureCovariance::zeros();
        for (k, (i, j)) in upper_triangle().enumerate() {
            c[(i, j)] = f64_at(DATAGRAM_LEN + 8 * k);
            c[(j, i)] = c[(i, j)];
        }
        if !c.iter().all(|x| x.is_finite()) {
            return Err(VisionError::NotFinite);
        }
        v = v.with_covariance(c);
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
    buf: [u8; 256],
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
            buf: [0; 256],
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
        let v = Vision::new(1.25, FeatureVector::new(0.3, -0.01, 0.32, 0.0, 0.3, 0.01));
        assert_eq!(encode(7, Some(&v)).as_bytes().len(), DATAGRAM_LEN);
        assert_eq!(
            decode(encode(7, Some(&v)).as_bytes()).unwrap(),
            (7, Some(v))
        );
        assert_eq!(decode(encode(8, None).as_bytes()).unwrap(), (8, None));
        let mut bad = encode(9, Some(&v)).as_bytes().to_vec();
        bad[4] = 3;
        assert!(matches!(
            decode(&bad),
            Err(VisionError::Malformed { flag: 3, .. })
        ));
        assert!(decode(&bad[..10]).is_err());
        // A flag that promises a covariance on a short datagram, and the reverse.
        bad[4] = 2;
        assert!(matches!(
            decode(&bad),
            Err(VisionError::Malformed {
                flag: 2,
                len: DATAGRAM_LEN
            })
        ));
        let nan = Vision {
            t_capture: f64::NAN,
            ..v
        };
        assert!(matches!(
            decode(encode(1, Some(&nan)).as_bytes()),
            Err(VisionError::NotFinite)
        ));
        assert_eq!(NoCamera.latest().unwrap(), None);
    }

    #[test]
    fn a_reading_with_its_covariance_round_trips_and_a_bad_covariance_is_named() {
        let mut c = FeatureCovariance::from_diagonal_element(4e-8);
        c[(0, 4)] = 1e-8;
        c[(4, 0)] = 1e-8;
        let v = Vision::new(2.0, FeatureVector::repeat(0.02)).with_covariance(c);
        let d = encode(3, Some(&v));
        assert_eq!(d.as_bytes().len(), COVARIANCE_DATAGRAM_LEN);
        assert_eq!(d.as_bytes()[4], 2);
        assert_eq!(decode(d.as_bytes()).unwrap(), (3, Some(v)));
        let mut short = d.as_bytes().to_vec();
        short[4] = 1;
        assert!(matches!(
            decode(&short),
            Err(VisionError::Malformed {
                flag: 1,
                len: COVARIANCE_DATAGRAM_LEN
            })
        ));
        // An indefinite covariance is delivered as sent (the safety layer judges it); a NaN
        // in it is not finite.
        let mut indefinite = c;
        indefinite[(3, 3)] = -1e-8;
        let odd = v.with_covariance(indefinite);
        assert_eq!(
            decode(encode(4, Some(&odd)).as_bytes()).unwrap(),
            (4, Some(odd))
        );
        let mut nan = c;
        nan[(2, 5)] = f64::NAN;
        assert!(matches!(
            decode(encode(5, Some(&v.with_covariance(nan))).as_bytes()),
            Err(VisionError::NotFinite)
        ));
    }

    #[test]
    fn the_stream_delivers_each_reading_as_sent_and_fails_on_a_malformed_datagram() {
        let server = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut stream = CameraStream::subscribe(server.local_addr().unwrap()).unwrap();
        let mut buf = [0u8; 16];
        let (n, client) = server.recv_from(&mut buf).unwrap();
        assert_eq!(&buf[..n], SUBSCRIBE);
        let sigma = FeatureCovariance::identity() * 1e-8;
        let good = Vision::new(0.5, FeatureVector::repeat(0.01)).with_covariance(sigma);
        let bad = good.with_covariance(-sigma);
        let wait = |stream: &mut CameraStream, seq: u32| {
            for _ in 0..1000 {
                let v = stream.latest().unwrap();
                if stream.sequence() == seq {
                    return v;
                }
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            panic!("datagram {seq} never arrived");
        };
        server
            .send_to(encode(1, Some(&good)).as_bytes(), client)
            .unwrap();
        assert_eq!(wait(&mut stream, 1), Some(good));
        server
            .send_to(encode(2, Some(&bad)).as_bytes(), client)
            .unwrap();
        assert_eq!(wait(&mut stream, 2), Some(bad));
        server
            .send_to(encode(3, Some(&good)).as_bytes(), client)
            .unwrap();
        assert_eq!(wait(&mut stream, 3), Some(good));
        // A malformed datagram is still an error.
        server.send_to(&[0u8; 7], client).unwrap();
        let mut failed = false;
        for _ in 0..1000 {
            if stream.latest().is_err() {
                failed = true;
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert!(failed);
    }

    proptest::proptest! {
        #[test]
        fn any_bytes_decode_or_fail_without_panic(bytes in proptest::collection::vec(proptest::prelude::any::<u8>(), 0..240)) {
            let _ = decode(&bytes);
        }

        #[test]
        fn covariance_datagrams_decode_or_fail_without_panic(head in proptest::collection::vec(proptest::prelude::any::<u8>(), COVARIANCE_DATAGRAM_LEN..=COVARIANCE_DATAGRAM_LEN)) {
            // Flag 2 at its length: the covariance's branch, on any bytes.
            let mut bytes = head;
            bytes[4] = 2;
            if let Ok((_, Some(v))) = decode(&bytes) {
                let c = v.covariance.expect("flag 2 carries a covariance");
                proptest::prop_assert!(c.iter().all(|x| x.is_finite()));
                proptest::prop_assert_eq!(c, c.transpose());
            }
        }

        #[test]
        fn readings_round_trip(seq in 1u32.., t in -1e6f64..1e6, f in proptest::array::uniform6(-10.0f64..10.0)) {
            let v = Vision::new(t, FeatureVector::from(f));
            proptest::prop_assert_eq!(decode(encode(seq, Some(&v)).as_bytes()).unwrap(), (seq, Some(v)));
        }
    }
}
