//! A blocking Net F/T client: the calibration read from the device's web page, then the RDT
//! stream over UDP, each record converted to newtons and newton-metres and stamped with the
//! time it arrived.

use std::io::{Read, Write};
use std::net::{IpAddr, SocketAddr, TcpStream, UdpSocket};
use std::time::{Duration, Instant};

use crate::calibration::{Calibration, PATH};
use crate::error::{NetFtError, Result};
use crate::rdt::{self, Command, Record, Request};

/// Where the sensor's two interfaces listen, and how long to wait for them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NetFtConfig {
    /// The RDT port (49152).
    pub rdt_port: u16,
    /// The web server's port (80).
    pub http_port: u16,
    /// How long a read waits before the sensor counts as silent.
    pub timeout: Duration,
}

impl Default for NetFtConfig {
    fn default() -> Self {
        Self {
            rdt_port: rdt::PORT,
            http_port: 80,
            timeout: Duration::from_millis(100),
        }
    }
}

/// One reading of the stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// The record as sent.
    pub record: Record,
    /// Fx, Fy, Fz in N and Tx, Ty, Tz in N m, in the sensor's frame.
    pub wrench: [f64; 6],
    /// When the datagram was read (the client's clock: align it with the robot's state by
    /// this, and measure the stream's jitter).
    pub received: Instant,
}

impl Sample {
    /// Whether the sensor reports no fault (status 0).
    pub fn healthy(&self) -> bool {
        self.record.status == 0
    }
}

/// The calibration page of the sensor at `host:port`, over HTTP/1.0.
///
/// # Errors
/// [`NetFtError::Io`] for the connection, [`NetFtError::Http`] for a status other than 200,
/// [`NetFtError::Calibration`] for a page without a usable calibration.
pub fn fetch_calibration(host: IpAddr, port: u16, timeout: Duration) -> Result<Calibration> {
    let addr = SocketAddr::new(host, port);
    let mut s = TcpStream::connect_timeout(&addr, timeout)?;
    s.set_read_timeout(Some(timeout))?;
    s.set_write_timeout(Some(timeout))?;
    write!(
        s,
        "GET {PATH} HTTP/1.0\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    )?;
    let mut body = Vec::new();
    s.take(1 << 20).read_to_end(&mut body)?;
    let text = String::from_utf8_lossy(&body);
    let status_line = text.lines().next().unwrap_or("").to_owned();
    let ok = status_line
        .split_whitespace()
        .nth(1)
        .is_some_and(|code| code == "200");
    let page = text.split_once("\r\n\r\n").map(|(_, b)| b);
    match (ok, page) {
        (true, Some(page)) => Calibration::from_xml(page),
        _ => Err(NetFtError::Http {
            path: PATH.into(),
            status_line,
        }),
    }
}

/// A connection to one Net F/T streaming in real time.
#[derive(Debug)]
pub struct NetFt {
    socket: UdpSocket,
    calibration: Calibration,
    timeout: Duration,
    last_rdt: Option<u32>,
    lost: u64,
    buf: [u8; 64],
}

impl NetFt {
    /// Reads the calibration from the sensor at `host`, then starts its real-time stream.
    ///
    /// # Errors
    /// The errors of [`fetch_calibration`], and [`NetFtError::Io`] for the UDP socket.
    pub fn connect(host: IpAddr, config: NetFtConfig) -> Result<Self> {
        let calibration = fetch_calibration(host, config.http_port, config.timeout)?;
        Self::with_calibration(host, config, calibration)
    }

    /// Starts the stream of the sensor at `host` with a calibration known otherwise (a
    /// sensor whose web server is off).
    ///
    /// # Errors
    /// [`NetFtError::Io`] for the UDP socket.
    pub fn with_calibration(
        host: IpAddr,
        config: NetFtConfig,
        calibration: Calibration,
    ) -> Result<Self> {
        let local: SocketAddr = if host.is_ipv4() {
            "0.0.0.0:0"
        } else {
            "[::]:0"
        }
        .parse()
        .map_err(|_| std::io::Error::other("local address"))?;
        let socket = UdpSocket::bind(local)?;
        socket.connect(SocketAddr::new(host, config.rdt_port))?;
        socket.set_read_timeout(Some(config.timeout))?;
        let c = Self {
            socket,
            calibration,
            timeout: config.timeout,
            last_rdt: None,
            lost: 0,
            buf: [0; 64],
        };
        c.send(Command::RealTime)?;
        Ok(c)
    }

    /// The calibration in use.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// Records lost on the way (gaps in the RDT sequence).
    pub fn lost(&self) -> u64 {
        self.lost
    }

    fn send(&self, command: Command) -> Result<()> {
        let r = Request {
            command,
            sample_count: 0,
        };
        self.socket.send(&r.encode())?;
        Ok(())
    }

    /// Asks the sensor to take its current reading as zero (the software bias).
    ///
    /// # Errors
    /// [`NetFtError::Io`].
    pub fn bias(&self) -> Result<()> {
        self.send(Command::SetSoftwareBias)
    }

    /// Stops the stream.
    ///
    /// # Errors
    /// [`NetFtError::Io`].
    pub fn stop(&self) -> Result<()> {
        self.send(Command::Stop)
    }

    /// The next record, waiting up to the timeout.
    ///
    /// # Errors
    /// [`NetFtError::Silent`] when none comes, [`NetFtError::Length`] for a datagram that is
    /// not a record, [`NetFtError::Io`].
    pub fn read(&mut self) -> Result<Sample> {
        let n = match self.socket.recv(&mut self.buf) {
            Ok(n) => n,
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) =>
            {
                return Err(NetFtError::Silent {
                    timeout_ms: self.timeout.as_millis() as u64,
                });
            }
            Err(e) => return Err(e.into()),
        };
        let received = Instant::now();
        let record = Record::decode(&self.buf[..n.min(self.buf.len())])?;
        if let Some(last) = self.last_rdt {
            self.lost += u64::from(record.rdt_sequence.wrapping_sub(last).saturating_sub(1));
        }
        self.last_rdt = Some(record.rdt_sequence);
        Ok(Sample {
            record,
            wrench: self.calibration.wrench(&record.counts),
            received,
        })
    }

    /// The newest record already queued, without waiting (`None` when none is queued);
    /// the older ones queued are read and dropped.
    ///
    /// # Errors
    /// As [`NetFt::read`], but for a silent sensor, which is `Ok(None)`.
    pub fn poll_latest(&mut self) -> Result<Option<Sample>> {
        self.socket.set_nonblocking(true)?;
        let mut newest = None;
        let drained = loop {
            match self.read() {
                Ok(s) => newest = Some(s),
                // Nothing more queued.
                Err(NetFtError::Silent { .. }) => break Ok(()),
                Err(e) => break Err(e),
            }
        };
        self.socket.set_nonblocking(false)?;
        drained.map(|()| newest)
    }

    /// The newest record: every one already queued is read and the last returned; with none
    /// queued, waits for the next as [`NetFt::read`].
    ///
    /// # Errors
    /// As [`NetFt::read`].
    pub fn latest(&mut self) -> Result<Sample> {
        match self.poll_latest()? {
            Some(s) => Ok(s),
            None => self.read(),
        }
    }

    /// How long a read waits before the sensor counts as silent.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }
}

impl Drop for NetFt {
    fn drop(&mut self) {
        // Best effort: a sensor left streaming to a closed port costs only its bandwidth.
        let _ = self.stop();
    }
}
