//! Why a Net F/T exchange failed.

/// A failed exchange with a Net F/T, or bytes that are not what the protocol says.
#[derive(Debug, thiserror::Error)]
pub enum NetFtError {
    /// A datagram of the wrong length.
    #[error("{what}: {len} bytes, expected {expected}")]
    Length {
        /// What was decoded.
        what: &'static str,
        /// Its length.
        len: usize,
        /// The protocol's length.
        expected: usize,
    },
    /// A request whose header is not 0x1234.
    #[error("an RDT request's header is {got:#06x}, expected 0x1234")]
    Header {
        /// The header read.
        got: u16,
    },
    /// A command code the RDT interface does not define.
    #[error("RDT command {0:#06x} is not one the interface defines")]
    Command(u16),
    /// The calibration page lacks a value, or holds one that is not usable.
    #[error("the calibration page's <{tag}>: {reason}")]
    Calibration {
        /// The XML tag.
        tag: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The HTTP server answered something other than 200.
    #[error("HTTP {path}: {status_line}")]
    Http {
        /// The path requested.
        path: String,
        /// The status line (or what came instead).
        status_line: String,
    },
    /// No record within the timeout: the sensor is silent.
    #[error("no RDT record within {timeout_ms} ms: the sensor is silent")]
    Silent {
        /// The timeout, ms.
        timeout_ms: u64,
    },
    /// The socket.
    #[error("Net F/T connection: {0}")]
    Io(#[from] std::io::Error),
}

/// A result of this crate.
pub type Result<T> = std::result::Result<T, NetFtError>;
