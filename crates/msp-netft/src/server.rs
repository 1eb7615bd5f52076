//! A simulated Net F/T: the RDT stream on UDP and the calibration page on HTTP, driven by
//! its caller's loop (nothing blocks), so a simulator publishes its sensor's readings
//! through the same protocol a real sensor speaks.

use std::io::{ErrorKind, Read, Write};
use std::net::{IpAddr, SocketAddr, TcpListener, TcpStream, UdpSocket};

use crate::calibration::{Calibration, PATH};
use crate::rdt::{Command, REQUEST_LEN, Record, Request};

/// Where a stream goes and how much of it is left.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Stream {
    to: SocketAddr,
    remaining: Option<u32>,
    rdt_sequence: u32,
}

/// The simulated sensor.
#[derive(Debug)]
pub struct NetFtSim {
    udp: UdpSocket,
    http: TcpListener,
    calibration: Calibration,
    stream: Option<Stream>,
    ft_sequence: u32,
    last_counts: [i32; 6],
    bias: [i32; 6],
    status: u32,
    pages: Vec<(TcpStream, Vec<u8>)>,
    sent: u64,
}

impl NetFtSim {
    /// Binds the RDT port and the web server's port on `host` (0 for the system's choice).
    ///
    /// # Errors
    /// The binds' I/O errors.
    pub fn bind(
        host: IpAddr,
        rdt_port: u16,
        http_port: u16,
        calibration: Calibration,
    ) -> std::io::Result<Self> {
        let udp = UdpSocket::bind(SocketAddr::new(host, rdt_port))?;
        udp.set_nonblocking(true)?;
        let http = TcpListener::bind(SocketAddr::new(host, http_port))?;
        http.set_nonblocking(true)?;
        Ok(Self {
            udp,
            http,
            calibration,
            stream: None,
            ft_sequence: 0,
            last_counts: [0; 6],
            bias: [0; 6],
            status: 0,
            pages: Vec::new(),
            sent: 0,
        })
    }

    /// The RDT and web ports bound.
    pub fn ports(&self) -> (u16, u16) {
        let port = |a: std::io::Result<SocketAddr>| a.map_or(0, |a| a.port());
        (port(self.udp.local_addr()), port(self.http.local_addr()))
    }

    /// The calibration it serves.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Whether a client's stream is running.
    pub fn streaming(&self) -> bool {
        self.stream.is_some()
    }

    /// Records sent.
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Sets the status word the records carry (0 healthy; a fault to inject).
    pub fn set_status(&mut self, status: u32) {
        self.status = status;
    }

    /// Answers the requests and page fetches that have arrived; a malformed request is
    /// ignored, as the device does.
    pub fn poll(&mut self) {
        let mut buf = [0u8; 64];
        while let Ok((n, from)) = self.udp.recv_from(&mut buf) {
            let Ok(r) = Request::decode(&buf[..n.min(REQUEST_LEN + 1)]) else {
                continue;
            };
            match r.command {
                c if c.streams() => {
                    self.stream = Some(Stream {
                        to: from,
                        remaining: (r.sample_count > 0).then_some(r.sample_count),
                        rdt_sequence: 0,
                    });
                }
                Command::Stop => self.stream = None,
                Command::SetSoftwareBias => self.bias = self.last_counts,
                _ => {}
            }
        }
        while let Ok((s, _)) = self.http.accept() {
            if s.set_nonblocking(true).is_ok() {
                self.pages.push((s, Vec::new()));
            }
        }
        let page = self.calibration.to_xml();
        self.pages.retain_mut(|(s, req)| {
            let mut chunk = [0u8; 1024];
            loop {
                match s.read(&mut chunk) {
                    Ok(0) => return false,
                    Ok(n) => req.extend_from_slice(&chunk[..n]),
                    Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                    Err(_) => return false,
                }
                if req.len() > 16 * 1024 {
                    return false;
                }
            }
            if !req.windows(4).any(|w| w == b"\r\n\r\n") {
                return true;
            }
            let text = String::from_utf8_lossy(req);
            let path = text.split_whitespace().nth(1).unwrap_or("");
            let wanted = text.starts_with("GET ") && path.split('?').next() == Some(PATH);
            let (status, body) = if wanted {
                ("200 OK", page.as_str())
            } else {
                ("404 Not Found", "not found\n")
            };
            let reply = format!(
                "HTTP/1.0 {status}\r\nContent-Type: text/xml\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
                body.len()
            );
            // The reply is small: one write, then the connection closes.
            let _ = s.set_nonblocking(false);
            let _ = s.write_all(reply.as_bytes());
            let _ = s.shutdown(std::net::Shutdown::Write);
            false
        });
    }

    /// One sample of the sensor: `wrench` (N, N m, the sensor's frame) as counts, less the
    /// software bias, sent to the streaming client if there is one.
    ///
    /// # Errors
    /// The send's I/O error (the client's port closed is not one: UDP does not say).
    pub fn publish(&mut self, wrench: &[f64; 6]) -> std::io::Result<()> {
        self.ft_sequence = self.ft_sequence.wrapping_add(1);
        self.last_counts = self.calibration.counts(wrench);
        let Some(stream) = self.stream.as_mut() else {
            return Ok(());
        };
        stream.rdt_sequence = stream.rdt_sequence.wrapping_add(1);
        let mut counts = [0i32; 6];
        for ((c, raw), b) in counts.iter_mut().zip(self.last_counts).zip(self.bias) {
            *c = raw.saturating_sub(b);
        }
        let record = Record {
            rdt_sequence: stream.rdt_sequence,
            ft_sequence: self.ft_sequence,
            status: self.status,
            counts,
        };
        let to = stream.to;
        if let Some(left) = stream.remaining.as_mut() {
            *left -= 1;
            if *left == 0 {
                self.stream = None;
            }
        }
        match self.udp.send_to(&record.encode(), to) {
            Ok(_) => {
                self.sent += 1;
                Ok(())
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => Ok(()),
            Err(e) => Err(e),
        }
    }
}
