//! The simulated controller on TCP: RTDE, the dashboard and the script port, served from a
//! [`SimUr3`] by one thread, in real time or in lock-step.
//!
//! One loop serves everything, so the world is stepped by one owner and every client sees
//! the same period: each period it accepts new connections, answers every whole package
//! and line that has arrived (nothing blocks on a slow client), steps the controller one
//! period and publishes the output recipes.
//!
//! - [`Pacing::RealTime`] (the default): a period per period of the wall clock, so the
//!   `timestamp` advances with it as a third-party client expects; each session gets its
//!   recipe at the frequency it asked for (the controller's rate divided down).
//! - [`Pacing::LockStep`]: a period per data package a client sends (its cycle), then one
//!   output package to every session; a session that starts gets one package at once.
//!   Simulated time then depends only on what the client sends, so traces are deterministic.

use std::io::{ErrorKind, Read, Write};
use std::net::{IpAddr, Ipv4Addr, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use msp_rtde::Session;

use super::{SimError, SimUr3, dashboard};

/// How simulated time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pacing {
    /// One controller period per period of the wall clock.
    #[default]
    RealTime,
    /// One controller period per data package from a client.
    LockStep,
}

/// The TCP ports served.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ports {
    /// RTDE (30004).
    pub rtde: u16,
    /// The dashboard server (29999).
    pub dashboard: u16,
    /// The secondary interface, which takes scripts (30002).
    pub script: u16,
}

impl Default for Ports {
    fn default() -> Self {
        Self {
            rtde: 30_004,
            dashboard: msp_rtde::dashboard::PORT,
            script: msp_rtde::servo::SCRIPT_PORT,
        }
    }
}

impl Ports {
    /// Ports the system picks (for tests that run side by side).
    pub fn ephemeral() -> Self {
        Self {
            rtde: 0,
            dashboard: 0,
            script: 0,
        }
    }
}

/// The simulated Net F/T's ports: RDT on UDP, the calibration page on HTTP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NetFtPorts {
    /// The RDT port (a real sensor's: 49152).
    pub rdt: u16,
    /// The web server's port (a real sensor's: 80, which needs privileges to bind; 8080
    /// here by default).
    pub http: u16,
}

impl Default for NetFtPorts {
    fn default() -> Self {
        Self {
            rdt: msp_netft::rdt::PORT,
            http: 8080,
        }
    }
}

/// The simulated Net F/T's calibration: one million counts per newton and per newton-metre
/// (an ATI Mini45's), in N and N m.
pub const SIM_CALIBRATION: msp_netft::Calibration = msp_netft::Calibration {
    counts_per_force: 1_000_000.0,
    counts_per_torque: 1_000_000.0,
    force_unit: msp_netft::calibration::ForceUnit::Newton,
    torque_unit: msp_netft::calibration::TorqueUnit::NewtonMetre,
};

/// Where and how the simulator serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServerConfig {
    /// The address bound (loopback by default; any 127.0.0.N works on Linux).
    pub host: IpAddr,
    /// The ports.
    pub ports: Ports,
    /// Real time or lock-step.
    pub pacing: Pacing,
    /// A simulated Net F/T on the flange, served on these ports (none by default).
    pub netft: Option<NetFtPorts>,
    /// The world's camera as the project's camera stream ([`crate::vision`]) on this UDP
    /// port (none by default).
    pub camera: Option<u16>,
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self {
            host: IpAddr::V4(Ipv4Addr::LOCALHOST),
            ports: Ports::default(),
            pacing: Pacing::RealTime,
            netft: None,
            camera: None,
        }
    }
}

/// What the server counted while it ran.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ServerStats {
    /// Output packages sent.
    pub published: u64,
    /// RTDE, dashboard and script connections accepted.
    pub accepted: u64,
    /// Connections closed for an error (a malformed package, a client not reading).
    pub dropped: u64,
    /// Periods that began more than one period late (real time only).
    pub late_periods: u64,
    /// The latest start of a period after its due time, s (real time only).
    pub worst_lateness_s: f64,
}

/// Faults a test injects into a running server from another thread.
#[derive(Debug)]
pub struct FaultSwitches {
    /// Close every RTDE connection at the next period (a cable pulled), then clear.
    pub drop_rtde: AtomicBool,
    /// The simulated Net F/T stops sending (a sensor gone silent) while set.
    pub silence_netft: AtomicBool,
    /// A `safety_mode` code to enter at the next period (a protective or emergency stop),
    /// then cleared; 0 for none.
    pub safety_mode: std::sync::atomic::AtomicI32,
    /// A speed slider to set at the next period, in thousandths, then cleared; `u32::MAX`
    /// for none.
    pub speed_permille: std::sync::atomic::AtomicU32,
}

impl FaultSwitches {
    /// No fault thrown.
    pub fn new() -> Self {
        Self {
            drop_rtde: AtomicBool::new(false),
            silence_netft: AtomicBool::new(false),
            safety_mode: std::sync::atomic::AtomicI32::new(0),
            speed_permille: std::sync::atomic::AtomicU32::new(u32::MAX),
        }
    }
}

impl Default for FaultSwitches {
    fn default() -> Self {
        Self::new()
    }
}

/// Whether a whole package waits on a stream.
enum Waiting {
    Nothing,
    Package,
    Closed,
}

/// Whether an I/O error is the peer going away (a reset or a broken pipe), not a fault.
fn is_disconnect(kind: ErrorKind) -> bool {
    matches!(
        kind,
        ErrorKind::ConnectionReset | ErrorKind::ConnectionAborted | ErrorKind::BrokenPipe
    )
}

/// Whether an RTDE error is the peer going away.
fn rtde_disconnect(e: &msp_rtde::RtdeError) -> bool {
    matches!(e, msp_rtde::RtdeError::Io(io) if is_disconnect(io.kind()))
}

/// Peeks whether a whole RTDE package (its size from the header) has arrived.
fn package_waiting(stream: &TcpStream, buf: &mut [u8]) -> std::io::Result<Waiting> {
    match stream.peek(&mut buf[..3]) {
        Ok(0) => Ok(Waiting::Closed),
        Ok(n) if n < 3 => Ok(Waiting::Nothing),
        Ok(_) => {
            let size = usize::from(u16::from_be_bytes([buf[0], buf[1]]));
            if size < 3 {
                // A malformed header: let the session read it and refuse it.
                return Ok(Waiting::Package);
            }
            let n = stream.peek(&mut buf[..size])?;
            Ok(if n >= size {
                Waiting::Package
            } else {
                Waiting::Nothing
            })
        }
        Err(e) if e.kind() == ErrorKind::WouldBlock => Ok(Waiting::Nothing),
        Err(e) if is_disconnect(e.kind()) => Ok(Waiting::Closed),
        Err(e) => Err(e),
    }
}

/// Reads what a nonblocking stream has into `buf`; `Ok(true)` when the peer closed it.
fn read_available(
    stream: &mut TcpStream,
    buf: &mut Vec<u8>,
    limit: usize,
) -> std::io::Result<bool> {
    let mut chunk = [0u8; 4096];
    loop {
        match stream.read(&mut chunk) {
            Ok(0) => return Ok(true),
            Ok(n) => {
                buf.extend_from_slice(&chunk[..n]);
                if buf.len() > limit {
                    return Err(std::io::Error::new(
                        ErrorKind::InvalidData,
                        format!("more than {limit} bytes without an end"),
                    ));
                }
            }
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                return Ok(false);
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
}

/// How a session ended.
enum End {
    /// The client closed or reset the connection.
    Disconnected,
    /// An error closed it (counted as dropped).
    Dropped(String),
}

/// Logs the end of `peer`'s session and counts a drop; `false`, for `retain_mut`.
fn ended(peer: SocketAddr, end: End, dropped: &mut u64, log: &mut dyn FnMut(&str)) -> bool {
    match end {
        End::Disconnected => log(&format!("rtde: {peer} disconnected")),
        End::Dropped(e) => {
            log(&format!("rtde: {peer} dropped: {e}"));
            *dropped += 1;
        }
    }
    false
}

struct RtdeClient {
    session: Session<TcpStream>,
    peer: SocketAddr,
    data_packages: u64,
    published: u64,
}

struct TextClient {
    stream: TcpStream,
    peer: SocketAddr,
    buf: Vec<u8>,
    /// The buffer's length at the last period (a script that stops growing is whole).
    last_len: usize,
}

/// The longest script or dashboard line taken, bytes.
const TEXT_LIMIT: usize = 1 << 20;

/// The simulated controller on its ports (module docs).
pub struct SimServer {
    sim: SimUr3,
    config: ServerConfig,
    listeners: [TcpListener; 3],
    rtde: Vec<RtdeClient>,
    dashboards: Vec<TextClient>,
    scripts: Vec<TextClient>,
    peek: Vec<u8>,
    cycles_due: u64,
    stats: ServerStats,
    netft: Option<msp_netft::NetFtSim>,
    camera: Option<Camera>,
    faults: std::sync::Arc<FaultSwitches>,
}

/// The camera stream's socket and its subscribers.
#[derive(Debug)]
struct Camera {
    socket: std::net::UdpSocket,
    subscribers: Vec<SocketAddr>,
    sequence: u32,
}

/// At most this many camera subscribers are kept (the oldest goes first).
const MAX_CAMERA_SUBSCRIBERS: usize = 8;

impl std::fmt::Debug for SimServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimServer")
            .field("config", &self.config)
            .field("ports", &self.ports())
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

impl SimServer {
    /// Binds the three ports of `config` around `sim`; nothing is served until
    /// [`SimServer::run`] or [`SimServer::poll`].
    ///
    /// # Errors
    /// The bind's I/O error (a port in use, an address not on this machine).
    pub fn bind(sim: SimUr3, config: ServerConfig) -> std::io::Result<Self> {
        let bind = |port| {
            let l = TcpListener::bind(SocketAddr::new(config.host, port))?;
            l.set_nonblocking(true)?;
            Ok::<_, std::io::Error>(l)
        };
        let listeners = [
            bind(config.ports.rtde)?,
            bind(config.ports.dashboard)?,
            bind(config.ports.script)?,
        ];
        let netft = match config.netft {
            Some(p) => Some(msp_netft::NetFtSim::bind(
                config.host,
                p.rdt,
                p.http,
                SIM_CALIBRATION,
            )?),
            None => None,
        };
        let camera = match config.camera {
            Some(port) => {
                let socket = std::net::UdpSocket::bind(SocketAddr::new(config.host, port))?;
                socket.set_nonblocking(true)?;
                Some(Camera {
                    socket,
                    subscribers: Vec::new(),
                    sequence: 0,
                })
            }
            None => None,
        };
        Ok(Self {
            sim,
            config,
            listeners,
            rtde: Vec::new(),
            dashboards: Vec::new(),
            scripts: Vec::new(),
            peek: vec![0; 1 << 16],
            cycles_due: 0,
            stats: ServerStats::default(),
            netft,
            camera,
            faults: std::sync::Arc::default(),
        })
    }

    /// The ports bound (the system's choice for a port of 0).
    pub fn ports(&self) -> Ports {
        let port = |l: &TcpListener| l.local_addr().map_or(0, |a| a.port());
        Ports {
            rtde: port(&self.listeners[0]),
            dashboard: port(&self.listeners[1]),
            script: port(&self.listeners[2]),
        }
    }

    /// The simulated Net F/T's RDT and web ports, when it serves one.
    pub fn netft_ports(&self) -> Option<NetFtPorts> {
        self.netft.as_ref().map(|n| {
            let (rdt, http) = n.ports();
            NetFtPorts { rdt, http }
        })
    }

    /// The switches that inject faults into this server while it runs.
    pub fn faults(&self) -> std::sync::Arc<FaultSwitches> {
        std::sync::Arc::clone(&self.faults)
    }

    /// The camera stream's UDP port, when it serves one.
    pub fn camera_port(&self) -> Option<u16> {
        self.camera
            .as_ref()
            .and_then(|c| c.socket.local_addr().ok())
            .map(|a| a.port())
    }

    /// The simulated Net F/T, when it serves one (to inject a fault, say).
    pub fn netft_mut(&mut self) -> Option<&mut msp_netft::NetFtSim> {
        self.netft.as_mut()
    }

    /// The controller.
    pub fn sim(&self) -> &SimUr3 {
        &self.sim
    }

    /// The controller, to change its state between polls (a fault injected, say).
    pub fn sim_mut(&mut self) -> &mut SimUr3 {
        &mut self.sim
    }

    /// What the server counted.
    pub fn stats(&self) -> &ServerStats {
        &self.stats
    }

    /// Serves until `stop` is set, reporting connections and events to `log`.
    ///
    /// # Errors
    /// [`SimError`] when the world refuses a step; a client's error closes only its
    /// connection.
    pub fn run(&mut self, stop: &AtomicBool, log: &mut dyn FnMut(&str)) -> Result<(), SimError> {
        self.run_observed(stop, log, &mut |_| {})
    }

    /// [`SimServer::run`], calling `on_period` with the controller after each period it
    /// steps, before that period's outputs are published (a record of what the clients read).
    ///
    /// # Errors
    /// As [`SimServer::run`].
    pub fn run_observed(
        &mut self,
        stop: &AtomicBool,
        log: &mut dyn FnMut(&str),
        on_period: &mut dyn FnMut(&SimUr3),
    ) -> Result<(), SimError> {
        let period = Duration::from_secs_f64(self.sim.period_s());
        let mut due = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            match self.config.pacing {
                Pacing::RealTime => {
                    let now = Instant::now();
                    if now < due {
                        std::thread::sleep(due - now);
                        continue;
                    }
                    let late = (now - due).as_secs_f64();
                    self.stats.worst_lateness_s = self.stats.worst_lateness_s.max(late);
                    if now > due + period {
                        self.stats.late_periods += 1;
                    }
                    // Behind by more than ten periods: start again from now rather than
                    // race through the backlog.
                    due = if now > due + 10 * period { now } else { due } + period;
                    self.poll_observed(log, on_period)?;
                }
                Pacing::LockStep => {
                    if !self.poll_observed(log, on_period)? {
                        std::thread::sleep(Duration::from_micros(50));
                    }
                }
            }
        }
        Ok(())
    }

    /// One turn of the loop: accepts, answers what has arrived, and (in real time, or in
    /// lock-step when a client cycle is due) steps one period and publishes; `Ok(true)`
    /// when it stepped.
    ///
    /// # Errors
    /// As [`SimServer::run`].
    pub fn poll(&mut self, log: &mut dyn FnMut(&str)) -> Result<bool, SimError> {
        self.poll_observed(log, &mut |_| {})
    }

    /// [`SimServer::poll`] with the observer of [`SimServer::run_observed`].
    ///
    /// # Errors
    /// As [`SimServer::run`].
    pub fn poll_observed(
        &mut self,
        log: &mut dyn FnMut(&str),
        on_period: &mut dyn FnMut(&SimUr3),
    ) -> Result<bool, SimError> {
        if self.faults.drop_rtde.swap(false, Ordering::Relaxed) {
            for c in self.rtde.drain(..) {
                log(&format!("rtde: {} dropped (injected)", c.peer));
                let _ = c.session.stream().shutdown(std::net::Shutdown::Both);
            }
        }
        let mode = self.faults.safety_mode.swap(0, Ordering::Relaxed);
        if mode != 0 {
            let mode = msp_rtde::SafetyMode::from_code(mode);
            log(&format!("safety: {} (injected)", mode.dashboard_name()));
            self.sim.set_safety_mode(mode);
        }
        let speed = self.faults.speed_permille.swap(u32::MAX, Ordering::Relaxed);
        if speed != u32::MAX {
            self.sim.set_speed_scaling(f64::from(speed) / 1000.0);
        }
        self.accept(log);
        self.serve_dashboards(log);
        self.serve_scripts(self.config.pacing == Pacing::LockStep, log);
        self.serve_rtde(log);
        let step = match self.config.pacing {
            Pacing::RealTime => true,
            Pacing::LockStep => self.cycles_due > 0,
        };
        if let Some(n) = self.netft.as_mut() {
            n.poll();
        }
        if step {
            self.cycles_due = self.cycles_due.saturating_sub(1);
            self.sim.advance()?;
            on_period(&self.sim);
            self.publish_ft(log);
            self.publish_camera(log);
        }
        self.publish(step, log);
        Ok(step)
    }

    fn accept(&mut self, log: &mut dyn FnMut(&str)) {
        for (i, l) in self.listeners.iter().enumerate() {
            while let Ok((stream, peer)) = l.accept() {
                let ready = stream
                    .set_nonblocking(true)
                    .and_then(|()| stream.set_nodelay(true));
                if let Err(e) = ready {
                    log(&format!("{peer}: {e}"));
                    continue;
                }
                self.stats.accepted += 1;
                match i {
                    0 => {
                        log(&format!("rtde: {peer} connected"));
                        self.rtde.push(RtdeClient {
                            session: Session::new(stream),
                            peer,
                            data_packages: 0,
                            published: 0,
                        });
                    }
                    1 => {
                        let mut stream = stream;
                        let greeting = format!("{}\n", dashboard::GREETING);
                        if stream.write_all(greeting.as_bytes()).is_ok() {
                            self.dashboards.push(TextClient {
                                stream,
                                peer,
                                buf: Vec::new(),
                                last_len: 0,
                            });
                        }
                    }
                    _ => self.scripts.push(TextClient {
                        stream,
                        peer,
                        buf: Vec::new(),
                        last_len: 0,
                    }),
                }
            }
        }
    }

    fn serve_rtde(&mut self, log: &mut dyn FnMut(&str)) {
        let (sim, peek) = (&mut self.sim, &mut self.peek);
        let mut dropped = 0;
        let mut cycles = 0;
        self.rtde.retain_mut(|c| {
            let result = loop {
                match package_waiting(c.session.stream(), peek) {
                    Ok(Waiting::Nothing) => break Ok(true),
                    Ok(Waiting::Closed) => break Ok(false),
                    Ok(Waiting::Package) => match c.session.handle(sim) {
                        Ok(true) => {}
                        Ok(false) => break Ok(false),
                        Err(e) if rtde_disconnect(&e) => break Ok(false),
                        Err(e) => break Err(e.to_string()),
                    },
                    Err(e) => break Err(e.to_string()),
                }
            };
            cycles += c.session.data_packages() - c.data_packages;
            c.data_packages = c.session.data_packages();
            match result {
                Ok(true) => true,
                Ok(false) => ended(c.peer, End::Disconnected, &mut dropped, log),
                Err(e) => ended(c.peer, End::Dropped(e), &mut dropped, log),
            }
        });
        self.stats.dropped += dropped;
        self.cycles_due += cycles;
    }

    /// The camera's held reading to every subscriber (new subscribers taken first).
    fn publish_camera(&mut self, log: &mut dyn FnMut(&str)) {
        let Some(c) = self.camera.as_mut() else {
            return;
        };
        let mut buf = [0u8; 16];
        while let Ok((n, from)) = c.socket.recv_from(&mut buf) {
            if &buf[..n] == crate::vision::SUBSCRIBE && !c.subscribers.contains(&from) {
                if c.subscribers.len() == MAX_CAMERA_SUBSCRIBERS {
                    c.subscribers.remove(0);
                }
                log(&format!("camera: {from} subscribed"));
                c.subscribers.push(from);
            }
        }
        c.sequence = c.sequence.wrapping_add(1);
        let datagram = crate::vision::encode(c.sequence, self.sim.frame().vision.as_ref());
        for to in &c.subscribers {
            // UDP: a subscriber gone away is not an error the sender sees reliably.
            let _ = c.socket.send_to(datagram.as_bytes(), to);
        }
    }

    /// The period's F/T samples through the simulated Net F/T, in the sensor's frame.
    fn publish_ft(&mut self, log: &mut dyn FnMut(&str)) {
        let Some(n) = self.netft.as_mut() else {
            return;
        };
        if self.faults.silence_netft.load(Ordering::Relaxed) {
            return;
        }
        for s in self.sim.ft_samples() {
            let w = self.sim.sensor_wrench(s);
            let (f, t) = (w.force_n, w.torque_n_m);
            if let Err(e) = n.publish(&[f.x, f.y, f.z, t.x, t.y, t.z]) {
                log(&format!("netft: {e}"));
            }
        }
    }

    fn publish(&mut self, stepped: bool, log: &mut dyn FnMut(&str)) {
        let rate_hz = 1.0 / self.sim.period_s();
        let periods = self.sim.periods();
        let lock_step = self.config.pacing == Pacing::LockStep;
        let sim = &self.sim;
        let mut published = 0;
        let mut dropped = 0;
        self.rtde.retain_mut(|c| {
            if !c.session.started() {
                c.published = 0;
                return true;
            }
            let due = if lock_step {
                stepped || c.published == 0
            } else {
                let f = c.session.frequency_hz();
                let every = if f > 0.0 {
                    (rate_hz / f).round().max(1.0) as u64
                } else {
                    1
                };
                periods.is_multiple_of(every)
            };
            if !due {
                return true;
            }
            match c.session.publish(sim) {
                Ok(()) => {
                    c.published += 1;
                    published += 1;
                    true
                }
                Err(e) if rtde_disconnect(&e) => {
                    ended(c.peer, End::Disconnected, &mut dropped, log)
                }
                Err(e) => ended(c.peer, End::Dropped(e.to_string()), &mut dropped, log),
            }
        });
        self.stats.published += published;
        self.stats.dropped += dropped;
    }

    fn serve_dashboards(&mut self, log: &mut dyn FnMut(&str)) {
        let sim = &mut self.sim;
        self.dashboards.retain_mut(|c| {
            let closed = match read_available(&mut c.stream, &mut c.buf, TEXT_LIMIT) {
                Ok(closed) => closed,
                Err(e) => {
                    log(&format!("dashboard: {} dropped: {e}", c.peer));
                    return false;
                }
            };
            while let Some(end) = c.buf.iter().position(|b| *b == b'\n') {
                let line: Vec<u8> = c.buf.drain(..=end).collect();
                let line = String::from_utf8_lossy(&line);
                let reply = dashboard::reply(sim, &line);
                log(&format!("dashboard: {} -> {reply}", line.trim()));
                if c.stream.write_all(format!("{reply}\n").as_bytes()).is_err() {
                    return false;
                }
            }
            !closed
        });
    }

    /// Takes the scripts that have arrived. With `wait` (lock-step), a script connection is
    /// read to its end (for up to a second) as soon as it is accepted: a client sends its
    /// script before it starts the synchronisation, so the script is taken before the
    /// client's first cycle, whatever the timing, and the trace does not depend on it.
    fn serve_scripts(&mut self, wait: bool, log: &mut dyn FnMut(&str)) {
        let sim = &mut self.sim;
        self.scripts.retain_mut(|c| {
            if wait
                && c.buf.is_empty()
                && let Err(e) = c
                    .stream
                    .set_nonblocking(false)
                    .and_then(|()| c.stream.set_read_timeout(Some(Duration::from_secs(1))))
            {
                log(&format!("script: {} dropped: {e}", c.peer));
                return false;
            }
            let closed = match read_available(&mut c.stream, &mut c.buf, TEXT_LIMIT) {
                Ok(closed) => closed,
                Err(e) => {
                    log(&format!("script: {} dropped: {e}", c.peer));
                    return false;
                }
            };
            // A script is whole when its sender closes, or when it ends a line and nothing
            // more came for a period.
            let settled = c.buf.len() == c.last_len && c.buf.ends_with(b"\n");
            c.last_len = c.buf.len();
            if !c.buf.is_empty() && (closed || settled) {
                let text = String::from_utf8_lossy(&c.buf).into_owned();
                c.buf.clear();
                c.last_len = 0;
                match sim.run_script(&text) {
                    Ok(p) => log(&format!(
                        "script: msp_servo running (period {} s, lookahead {} s, gain {}, watchdog {} s)",
                        p.period_s, p.lookahead_s, p.gain, p.watchdog_s
                    )),
                    Err(e) => log(&format!("script: refused: {e}")),
                }
            }
            !closed
        });
    }
}
