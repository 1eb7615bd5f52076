//! Connecting to one of the controller's TCP interfaces.

use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

use crate::error::{Result, RtdeError};

/// A stream to the first of `addr`'s addresses that answers within `timeout`, with read and
/// write timeouts of `timeout` and `TCP_NODELAY` (every interface here sends small packages).
///
/// # Errors
/// [`RtdeError::Io`] with the last address's error, or when `addr` names none.
pub(crate) fn connect(addr: impl ToSocketAddrs, timeout: Duration) -> Result<TcpStream> {
    let mut last = None;
    for a in addr.to_socket_addrs()? {
        match TcpStream::connect_timeout(&a, timeout) {
            Ok(s) => {
                s.set_nodelay(true)?;
                s.set_read_timeout(Some(timeout))?;
                s.set_write_timeout(Some(timeout))?;
                return Ok(s);
            }
            Err(e) => last = Some(e),
        }
    }
    Err(RtdeError::Io(last.unwrap_or_else(|| {
        std::io::Error::new(std::io::ErrorKind::NotFound, "no address to connect to")
    })))
}
