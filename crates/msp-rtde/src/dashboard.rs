//! The dashboard server of a UR controller (TCP port 29999): one text line per command,
//! one line per reply. What a user needs to bring an arm up and down around the project's
//! control script: power, brakes, load, play, stop, the robot's and the safety system's state.

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

use crate::error::{Result, RtdeError};

/// The dashboard server's TCP port.
pub const PORT: u16 = 29_999;

/// The longest reply line read, bytes (a longer one is refused, never buffered without end).
pub const MAX_REPLY_LEN: usize = 4096;

/// A dashboard command, with the start of the reply that means it was done.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Command {
    /// `power on` (the arm from power off to idle).
    PowerOn,
    /// `power off`.
    PowerOff,
    /// `brake release` (idle to running).
    BrakeRelease,
    /// `load <program>`: a program file on the controller (the one that runs the project's
    /// control script).
    Load(String),
    /// `play`: start the loaded program.
    Play,
    /// `pause`.
    Pause,
    /// `stop`: stop the program (the arm stops on its path).
    Stop,
    /// `unlock protective stop`.
    UnlockProtectiveStop,
    /// `close safety popup`.
    CloseSafetyPopup,
    /// `robotmode`: the robot's mode (`Robotmode: RUNNING`, ...).
    RobotMode,
    /// `safetystatus`: the safety system's state (`Safetystatus: NORMAL`, ...).
    SafetyStatus,
    /// `programState`: `PLAYING`, `PAUSED` or `STOPPED` and the program's name.
    ProgramState,
}

impl Command {
    /// The line sent (without the newline).
    ///
    /// # Errors
    /// [`RtdeError::BadName`] for a program name that is empty or holds a line break.
    pub fn line(&self) -> Result<String> {
        Ok(match self {
            Command::PowerOn => "power on".into(),
            Command::PowerOff => "power off".into(),
            Command::BrakeRelease => "brake release".into(),
            Command::Load(p) => {
                if p.is_empty() || p.contains(['\n', '\r']) {
                    return Err(RtdeError::BadName { name: p.clone() });
                }
                format!("load {p}")
            }
            Command::Play => "play".into(),
            Command::Pause => "pause".into(),
            Command::Stop => "stop".into(),
            Command::UnlockProtectiveStop => "unlock protective stop".into(),
            Command::CloseSafetyPopup => "close safety popup".into(),
            Command::RobotMode => "robotmode".into(),
            Command::SafetyStatus => "safetystatus".into(),
            Command::ProgramState => "programState".into(),
        })
    }

    /// The command of `line` as a dashboard server reads it (without case, surrounding
    /// whitespace and the line break ignored); `None` for a line that is none of these.
    pub fn parse(line: &str) -> Option<Self> {
        let line = line.trim();
        let lower = line.to_ascii_lowercase();
        Some(match lower.as_str() {
            "power on" => Command::PowerOn,
            "power off" => Command::PowerOff,
            "brake release" => Command::BrakeRelease,
            "play" => Command::Play,
            "pause" => Command::Pause,
            "stop" => Command::Stop,
            "unlock protective stop" => Command::UnlockProtectiveStop,
            "close safety popup" => Command::CloseSafetyPopup,
            "robotmode" => Command::RobotMode,
            "safetystatus" => Command::SafetyStatus,
            "programstate" => Command::ProgramState,
            _ => {
                let program = lower.strip_prefix("load ").map(|_| line[5..].trim())?;
                Command::Load(program.to_owned()).line().ok()?;
                Command::Load(program.to_owned())
            }
        })
    }

    /// The starts of a reply that mean the command was done (compared without case).
    pub fn accepted(&self) -> &'static [&'static str] {
        match self {
            Command::PowerOn => &["Powering on"],
            Command::PowerOff => &["Powering off"],
            Command::BrakeRelease => &["Brake releasing"],
            Command::Load(_) => &["Loading program"],
            Command::Play => &["Starting program"],
            Command::Pause => &["Pausing program"],
            Command::Stop => &["Stopped"],
            Command::UnlockProtectiveStop => &["Protective stop releasing"],
            Command::CloseSafetyPopup => &["closing safety popup"],
            Command::RobotMode => &["Robotmode:"],
            Command::SafetyStatus => &["Safetystatus:"],
            Command::ProgramState => &["PLAYING", "PAUSED", "STOPPED"],
        }
    }
}

/// A connection to the dashboard server.
#[derive(Debug)]
pub struct Dashboard<S = TcpStream> {
    reader: BufReader<S>,
    greeting: String,
}

impl Dashboard<TcpStream> {
    /// Connects to `addr` ([`PORT`]) within `timeout` (also the read timeout) and reads the
    /// server's greeting.
    ///
    /// # Errors
    /// [`RtdeError::Io`] when the connection fails or no greeting comes.
    pub fn connect(addr: impl ToSocketAddrs, timeout: Duration) -> Result<Self> {
        Self::over(crate::net::connect(addr, timeout)?)
    }
}

impl<S: std::io::Read + Write> Dashboard<S> {
    /// A dashboard on a connected `stream`: reads the greeting line.
    ///
    /// # Errors
    /// [`RtdeError::Io`] and the line errors of [`Dashboard::send`].
    pub fn over(stream: S) -> Result<Self> {
        let mut d = Self {
            reader: BufReader::new(stream),
            greeting: String::new(),
        };
        d.greeting = d.read_line()?;
        Ok(d)
    }

    /// The server's greeting (`Connected: Universal Robots Dashboard Server`).
    pub fn greeting(&self) -> &str {
        &self.greeting
    }

    /// Sends `command` and returns the reply line, checked against what means done.
    ///
    /// # Errors
    /// [`RtdeError::Dashboard`] naming the command and the reply when it was not done,
    /// [`RtdeError::Io`] for a broken stream or a reply longer than [`MAX_REPLY_LEN`].
    pub fn send(&mut self, command: &Command) -> Result<String> {
        let line = command.line()?;
        let stream = self.reader.get_mut();
        stream.write_all(line.as_bytes())?;
        stream.write_all(b"\n")?;
        stream.flush()?;
        let reply = self.read_line()?;
        let lower = reply.to_ascii_lowercase();
        if command
            .accepted()
            .iter()
            .any(|a| lower.starts_with(&a.to_ascii_lowercase()))
        {
            Ok(reply)
        } else {
            Err(RtdeError::Dashboard {
                command: line,
                reply,
            })
        }
    }

    /// One reply line, without its line break.
    fn read_line(&mut self) -> Result<String> {
        let mut buf = Vec::new();
        let n = std::io::Read::take(&mut self.reader, MAX_REPLY_LEN as u64 + 1)
            .read_until(b'\n', &mut buf)?;
        if n == 0 {
            return Err(RtdeError::Io(std::io::Error::new(
                std::io::ErrorKind::UnexpectedEof,
                "the dashboard server closed the connection",
            )));
        }
        if !buf.ends_with(b"\n") && buf.len() > MAX_REPLY_LEN {
            return Err(RtdeError::Io(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                format!("a dashboard reply longer than {MAX_REPLY_LEN} bytes"),
            )));
        }
        let text = String::from_utf8(buf).map_err(|_| RtdeError::Utf8 {
            what: "dashboard reply",
        })?;
        Ok(text.trim_end_matches(['\n', '\r']).to_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stream whose reads come from `input` and whose writes are kept.
    struct Pipe {
        input: std::io::Cursor<Vec<u8>>,
        output: Vec<u8>,
    }

    impl std::io::Read for Pipe {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            self.input.read(buf)
        }
    }

    impl Write for Pipe {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            self.output.extend_from_slice(buf);
            Ok(buf.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn dashboard(replies: &str) -> Dashboard<Pipe> {
        let text = format!("Connected: Universal Robots Dashboard Server\n{replies}");
        Dashboard::over(Pipe {
            input: std::io::Cursor::new(text.into_bytes()),
            output: Vec::new(),
        })
        .unwrap()
    }

    #[test]
    fn commands_are_lines_and_replies_are_checked() {
        let mut d = dashboard("Powering on\r\nBrake releasing\nFailed to execute: play\n");
        assert!(d.greeting().starts_with("Connected"));
        assert_eq!(d.send(&Command::PowerOn).unwrap(), "Powering on");
        assert_eq!(d.send(&Command::BrakeRelease).unwrap(), "Brake releasing");
        let e = d.send(&Command::Play).unwrap_err();
        assert!(
            matches!(&e, RtdeError::Dashboard { command, reply } if command == "play" && reply.starts_with("Failed")),
            "{e}"
        );
        assert_eq!(
            d.reader.get_ref().output,
            b"power on\nbrake release\nplay\n"
        );
        // The connection's end is an error, not an empty reply.
        assert!(matches!(d.send(&Command::Stop), Err(RtdeError::Io(_))));
    }

    #[test]
    fn a_program_name_cannot_break_the_line_and_a_reply_cannot_grow_without_end() {
        assert!(Command::Load("a\nstop".into()).line().is_err());
        assert!(Command::Load(String::new()).line().is_err());
        assert_eq!(
            Command::Load("msp.urp".into()).line().unwrap(),
            "load msp.urp"
        );
        let long = "x".repeat(MAX_REPLY_LEN + 10);
        let mut d = dashboard(&long);
        assert!(matches!(d.send(&Command::RobotMode), Err(RtdeError::Io(_))));
    }

    #[test]
    fn every_command_line_parses_back_to_its_command() {
        for c in [
            Command::PowerOn,
            Command::PowerOff,
            Command::BrakeRelease,
            Command::Load("/programs/msp.urp".into()),
            Command::Play,
            Command::Pause,
            Command::Stop,
            Command::UnlockProtectiveStop,
            Command::CloseSafetyPopup,
            Command::RobotMode,
            Command::SafetyStatus,
            Command::ProgramState,
        ] {
            assert_eq!(Command::parse(&c.line().unwrap()), Some(c.clone()));
            assert_eq!(
                Command::parse(&format!("{}\r\n", c.line().unwrap())),
                Some(c)
            );
        }
        assert_eq!(Command::parse("PROGRAMSTATE"), Some(Command::ProgramState));
        assert_eq!(
            Command::parse("load  Msp.urp "),
            Some(Command::Load("Msp.urp".into()))
        );
        for bad in ["", "load ", "load", "fly", "power"] {
            assert_eq!(Command::parse(bad), None, "{bad:?}");
        }
    }

    #[test]
    fn state_queries_accept_their_answers() {
        let mut d = dashboard("Robotmode: RUNNING\nSafetystatus: NORMAL\nSTOPPED msp.urp\n");
        assert_eq!(d.send(&Command::RobotMode).unwrap(), "Robotmode: RUNNING");
        assert_eq!(
            d.send(&Command::SafetyStatus).unwrap(),
            "Safetystatus: NORMAL"
        );
        assert_eq!(d.send(&Command::ProgramState).unwrap(), "STOPPED msp.urp");
    }
}
