//! systemd service notifications (`sd_notify`): readiness, watchdog keep-alives and the
//! stopping notice, sent as datagrams to `$NOTIFY_SOCKET` (a path, or `@name` for the abstract
//! namespace). Outside systemd there is no socket and every call does nothing.
//!
//! With `WatchdogSec=` in the unit, systemd sets `$WATCHDOG_USEC`; [`Notifier::watchdog`]
//! sends `WATCHDOG=1` at most every half of it, from the geometric loop, so a hung loop gets
//! the service restarted.

use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::time::{Duration, Instant};

/// A connection to the service manager.
#[derive(Debug)]
pub struct Notifier {
    socket: UnixDatagram,
    addr: SocketAddr,
    watchdog_every: Option<Duration>,
    last_ping: Option<Instant>,
}

impl Notifier {
    /// The notifier systemd asked for, or `None` when not run by systemd with
    /// `Type=notify`.
    pub fn from_env() -> Option<Self> {
        let path = std::env::var_os("NOTIFY_SOCKET")?;
        let path = path.to_str()?;
        let addr = if let Some(name) = path.strip_prefix('@') {
            use std::os::linux::net::SocketAddrExt;
            SocketAddr::from_abstract_name(name.as_bytes()).ok()?
        } else {
            SocketAddr::from_pathname(path).ok()?
        };
        let socket = UnixDatagram::unbound().ok()?;
        let watchdog_every = std::env::var("WATCHDOG_USEC")
            .ok()
            .and_then(|v| v.parse::<u64>().ok())
            .filter(|&us| us > 0)
            .map(|us| Duration::from_micros(us / 2));
        Some(Self {
            socket,
            addr,
            watchdog_every,
            last_ping: None,
        })
    }

    fn send(&self, text: &str) {
        if let Err(e) = self.socket.send_to_addr(text.as_bytes(), &self.addr) {
            tracing::warn!("sd_notify failed: {e}");
        }
    }

    /// `READY=1`.
    pub fn ready(&self) {
        self.send("READY=1\nSTATUS=running");
    }

    /// `WATCHDOG=1`, at most every half watchdog period.
    pub fn watchdog(&mut self) {
        let Some(every) = self.watchdog_every else {
            return;
        };
        let now = Instant::now();
        if self
            .last_ping
            .is_none_or(|t| now.duration_since(t) >= every)
        {
            self.send("WATCHDOG=1");
            self.last_ping = Some(now);
        }
    }

    /// `STOPPING=1`.
    pub fn stopping(&self) {
        self.send("STOPPING=1");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn notifications_reach_the_socket() {
        let dir = std::env::temp_dir().join(format!("semgeonav-notify-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("notify.sock");
        let _ = std::fs::remove_file(&path);
        let server = UnixDatagram::bind(&path).unwrap();
        server
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        let mut n = Notifier {
            socket: UnixDatagram::unbound().unwrap(),
            addr: SocketAddr::from_pathname(&path).unwrap(),
            watchdog_every: Some(Duration::from_secs(60)),
            last_ping: None,
        };
        let mut buf = [0u8; 128];
        n.ready();
        let len = server.recv(&mut buf).unwrap();
        assert_eq!(&buf[..len], b"READY=1\nSTATUS=running");
        n.watchdog();
        n.watchdog();
        let len = server.recv(&mut buf).unwrap();
        assert_eq!(&buf[..len], b"WATCHDOG=1");
        n.stopping();
        let len = server.recv(&mut buf).unwrap();
        assert_eq!(
            &buf[..len],
            b"STOPPING=1",
            "the second watchdog call was rate limited"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
