//! systemd notifications (`sd_notify` protocol) over the datagram socket
//! named by `$NOTIFY_SOCKET`, written by hand: one connected
//! `UnixDatagram`, so a send is one `send(2)` with no allocation (the
//! watchdog ping comes from the control loop).
//!
//! Without `$NOTIFY_SOCKET` (not started by systemd) every call is a no-op.

use std::os::unix::net::UnixDatagram;

/// A connection to the service manager, or nothing.
#[derive(Debug, Default)]
pub struct Notifier {
    socket: Option<UnixDatagram>,
    watchdog_usec: Option<u64>,
}

impl Notifier {
    /// Connects to `$NOTIFY_SOCKET` if set (a path, or `@name` for an
    /// abstract socket). A socket that cannot be reached is logged and
    /// ignored: notifications are never fatal.
    pub fn from_env() -> Self {
        let watchdog_usec = std::env::var("WATCHDOG_USEC")
            .ok()
            .and_then(|v| v.parse().ok());
        let Some(path) = std::env::var_os("NOTIFY_SOCKET") else {
            return Self {
                socket: None,
                watchdog_usec,
            };
        };
        match Self::connect(&path) {
            Ok(socket) => Self {
                socket: Some(socket),
                watchdog_usec,
            },
            Err(e) => {
                tracing::warn!(socket = ?path, error = %e, "cannot reach NOTIFY_SOCKET; systemd notifications off");
                Self {
                    socket: None,
                    watchdog_usec,
                }
            }
        }
    }

    fn connect(path: &std::ffi::OsStr) -> std::io::Result<UnixDatagram> {
        use std::os::unix::ffi::OsStrExt;
        let socket = UnixDatagram::unbound()?;
        let bytes = path.as_bytes();
        if let Some(name) = bytes.strip_prefix(b"@") {
            use std::os::linux::net::SocketAddrExt;
            let addr = std::os::unix::net::SocketAddr::from_abstract_name(name)?;
            socket.connect_addr(&addr)?;
        } else {
            socket.connect(path)?;
        }
        socket.set_nonblocking(true)?;
        Ok(socket)
    }

    /// Whether a service manager listens.
    pub fn is_active(&self) -> bool {
        self.socket.is_some()
    }

    /// `WATCHDOG_USEC` from the environment, if systemd set one.
    pub fn watchdog_usec(&self) -> Option<u64> {
        self.watchdog_usec
    }

    /// Sends raw `KEY=VALUE` lines. Never blocks (a full socket drops the
    /// message), never allocates.
    #[inline]
    pub fn send(&self, message: &[u8]) {
        if let Some(s) = &self.socket {
            let _ = s.send(message);
        }
    }

    /// `READY=1` (after every service exists).
    pub fn ready(&self) {
        self.send(b"READY=1\n");
    }

    /// `WATCHDOG=1` (from the control loop).
    #[inline]
    pub fn watchdog(&self) {
        self.send(b"WATCHDOG=1\n");
    }

    /// `STOPPING=1`.
    pub fn stopping(&self) {
        self.send(b"STOPPING=1\n");
    }

    /// `STATUS=<text>` (formats: not for the control loop).
    pub fn status(&self, text: &str) {
        if self.socket.is_some() {
            let line = format!("STATUS={}\n", text.replace('\n', " "));
            self.send(line.as_bytes());
        }
    }

    /// A second handle on the same socket (for the recorder thread's
    /// `STATUS=` lines).
    pub fn try_clone(&self) -> Self {
        Self {
            socket: self.socket.as_ref().and_then(|s| s.try_clone().ok()),
            watchdog_usec: self.watchdog_usec,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_reach_a_bound_socket() {
        let dir = std::env::temp_dir().join(format!("rorag-notify-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("notify.sock");
        let _ = std::fs::remove_file(&path);
        let server = UnixDatagram::bind(&path).unwrap();
        let n = Notifier {
            socket: Some(Notifier::connect(path.as_os_str()).unwrap()),
            watchdog_usec: None,
        };
        n.ready();
        n.status("running 3 samples");
        n.watchdog();
        let mut buf = [0u8; 256];
        let mut got = Vec::new();
        for _ in 0..3 {
            let len = server.recv(&mut buf).unwrap();
            got.push(String::from_utf8_lossy(&buf[..len]).into_owned());
        }
        assert_eq!(
            got,
            ["READY=1\n", "STATUS=running 3 samples\n", "WATCHDOG=1\n"]
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn no_socket_is_a_no_op() {
        let n = Notifier::default();
        assert!(!n.is_active());
        n.ready();
        n.watchdog();
    }
}
