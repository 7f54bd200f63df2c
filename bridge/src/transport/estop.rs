//! The wireless e-stop on a USB serial adapter.
//!
//! # Protocol
//! The e-stop receiver writes to its serial port (default 115200 baud, 8N1):
//! - a **heartbeat**, the two bytes `0xA5 0x5A`, at least 10 times a second (20 Hz is usual)
//!   while the hand-held transmitter is in range and its button is released;
//! - the **STOP** byte `0xE5` when the button is pressed (repeated while it stays pressed).
//!
//! Any other byte is ignored (and counted). The bridge trips the e-stop, which is a latched stop
//! (`telemetry_t.STOP_SERIAL_ESTOP`, and Damp on the Go2 link), when:
//! - a STOP byte arrives;
//! - no heartbeat has arrived for `estop.heartbeat_timeout_s` (0.3 s);
//! - the port cannot be read or vanishes (adapter unplugged).
//!
//! The stop stays latched until the operator re-arms (START), and START cannot re-arm while
//! the e-stop is unhealthy (no fresh heartbeat or no port). The reader reopens a vanished port
//! every `estop.reopen_s`, so a re-plugged adapter comes back without a restart.
//!
//! [`EstopParser`] and [`EstopMonitor`] are pure (bytes and times in, state out); [`spawn`] is
//! the thread that moves bytes from the port into them.
//!
//! | key (`[estop]`) | default | what |
//! |---|---|---|
//! | `enabled` | false | use a serial e-stop |
//! | `device` | `/dev/semgeonav-estop` | the port (the udev rules in `udev/` make this name) |
//! | `baud` | 115200 | baud rate |
//! | `heartbeat_timeout_s` | 0.3 | heartbeat deadline |
//! | `reopen_s` | 1.0 | how often a vanished port is retried |

use std::io::Read;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

/// The heartbeat frame.
pub const HEARTBEAT: [u8; 2] = [0xA5, 0x5A];
/// The STOP byte.
pub const STOP: u8 = 0xE5;

/// `[estop]` configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstopConfig {
    /// Use a serial e-stop.
    pub enabled: bool,
    /// Serial device.
    pub device: String,
    /// Baud rate.
    pub baud: u32,
    /// Heartbeat deadline, seconds.
    pub heartbeat_timeout_s: f64,
    /// Retry period for a vanished port, seconds.
    pub reopen_s: f64,
}

impl Default for EstopConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            device: "/dev/semgeonav-estop".into(),
            baud: 115_200,
            heartbeat_timeout_s: 0.3,
            reopen_s: 1.0,
        }
    }
}

/// A frame of the protocol.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Frame {
    /// `0xA5 0x5A`.
    Heartbeat,
    /// `0xE5`.
    Stop,
}

/// Splits the byte stream into frames; keeps a heartbeat split across reads.
#[derive(Debug, Default, Clone)]
pub struct EstopParser {
    after_a5: bool,
    ignored: u64,
}

impl EstopParser {
    /// Parses `bytes`, appending the frames found to `out`.
    pub fn feed(&mut self, bytes: &[u8], out: &mut Vec<Frame>) {
        for &b in bytes {
            if self.after_a5 {
                self.after_a5 = false;
                if b == HEARTBEAT[1] {
                    out.push(Frame::Heartbeat);
                    continue;
                }
                self.ignored += 1;
            }
            match b {
                STOP => out.push(Frame::Stop),
                b if b == HEARTBEAT[0] => self.after_a5 = true,
                _ => self.ignored += 1,
            }
        }
    }

    /// Bytes that were not part of a frame.
    pub fn ignored(&self) -> u64 {
        self.ignored
    }
}

/// Why the e-stop tripped.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Trip {
    /// The STOP byte.
    StopPressed,
    /// No heartbeat within the deadline.
    HeartbeatLost,
    /// The port failed or vanished.
    PortLost(String),
}

impl std::fmt::Display for Trip {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Trip::StopPressed => f.write_str("e-stop button pressed"),
            Trip::HeartbeatLost => f.write_str("e-stop heartbeat lost"),
            Trip::PortLost(why) => write!(f, "e-stop port lost: {why}"),
        }
    }
}

/// The e-stop's state from frames and port events (times in seconds, monotonic).
#[derive(Debug, Clone)]
pub struct EstopMonitor {
    timeout_s: f64,
    last_heartbeat: Option<f64>,
    port_ok: bool,
    stop_pressed: bool,
    tripped: bool,
}

impl EstopMonitor {
    /// A monitor that starts unhealthy (no heartbeat yet).
    pub fn new(timeout_s: f64) -> Self {
        Self {
            timeout_s,
            last_heartbeat: None,
            port_ok: false,
            stop_pressed: false,
            tripped: false,
        }
    }

    /// The port opened.
    pub fn port_opened(&mut self) {
        self.port_ok = true;
    }

    /// A frame arrived at `now`; returns a trip it causes.
    pub fn frame(&mut self, frame: Frame, now: f64) -> Option<Trip> {
        match frame {
            Frame::Heartbeat => {
                self.last_heartbeat = Some(now);
                self.stop_pressed = false;
                None
            }
            Frame::Stop => {
                self.stop_pressed = true;
                self.trip(Trip::StopPressed)
            }
        }
    }

    /// The port failed; returns the trip.
    pub fn port_lost(&mut self, why: String) -> Option<Trip> {
        self.port_ok = false;
        self.last_heartbeat = None;
        self.trip(Trip::PortLost(why))
    }

    /// Checks the heartbeat deadline at `now`; returns a trip it causes.
    pub fn check(&mut self, now: f64) -> Option<Trip> {
        let fresh = self
            .last_heartbeat
            .is_some_and(|t| now - t <= self.timeout_s);
        if self.last_heartbeat.is_some() && !fresh {
            self.last_heartbeat = None;
            return self.trip(Trip::HeartbeatLost);
        }
        None
    }

    /// Port open, heartbeat fresh, button released: re-arming is allowed.
    pub fn healthy(&self, now: f64) -> bool {
        self.port_ok
            && !self.stop_pressed
            && self
                .last_heartbeat
                .is_some_and(|t| now - t <= self.timeout_s)
    }

    fn trip(&mut self, why: Trip) -> Option<Trip> {
        // Each loss of health trips once; a healthy period in between arms it again.
        if self.tripped {
            return None;
        }
        self.tripped = true;
        Some(why)
    }

    /// Healthy again: the next loss trips anew.
    pub fn rearm_if_healthy(&mut self, now: f64) {
        if self.healthy(now) {
            self.tripped = false;
        }
    }
}

/// What the reader thread reports.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum EstopEvent {
    /// Tripped: stop now, latched.
    Tripped(Trip),
    /// Health changed (re-arming is allowed only while healthy).
    Healthy(bool),
}

/// Starts the reader thread for `cfg.device`; `report` is called from it with every event.
/// The thread ends when `stop` is set. It runs at `realtime_priority` (see
/// [`crate::process::realtime`]; 0: normal priority).
pub fn spawn(
    cfg: EstopConfig,
    stop: Arc<AtomicBool>,
    mut report: impl FnMut(EstopEvent) + Send + 'static,
    realtime_priority: u8,
) -> std::io::Result<JoinHandle<()>> {
    std::thread::Builder::new()
        .name("estop".into())
        .spawn(move || {
            crate::process::realtime::promote("serial e-stop", realtime_priority);
            let start = Instant::now();
            let now = || start.elapsed().as_secs_f64();
            let mut monitor = EstopMonitor::new(cfg.heartbeat_timeout_s);
            let mut parser = EstopParser::default();
            let mut frames = Vec::new();
            let mut healthy = false;
            let mut buf = [0u8; 256];
            let mut port: Option<Box<dyn serialport::SerialPort>> = None;
            let mut next_open = 0.0;
            let mut last_error = String::new();
            while !stop.load(Ordering::SeqCst) {
                if port.is_none() && now() >= next_open {
                    match serialport::new(&cfg.device, cfg.baud)
                        .timeout(Duration::from_millis(20))
                        .open()
                    {
                        Ok(p) => {
                            tracing::info!(device = %cfg.device, "e-stop port open");
                            monitor.port_opened();
                            port = Some(p);
                        }
                        Err(e) => {
                            let why = format!("{}: {e}", cfg.device);
                            if why != last_error {
                                tracing::error!("cannot open the e-stop port {why}");
                                last_error = why.clone();
                            }
                            if let Some(t) = monitor.port_lost(why) {
                                report(EstopEvent::Tripped(t));
                            }
                            next_open = now() + cfg.reopen_s;
                        }
                    }
                }
                match port.as_mut() {
                    Some(p) => match p.read(&mut buf) {
                        Ok(0) => {
                            port = None;
                            if let Some(t) = monitor.port_lost("end of file".into()) {
                                report(EstopEvent::Tripped(t));
                            }
                            next_open = now() + cfg.reopen_s;
                        }
                        Ok(n) => {
                            parser.feed(&buf[..n], &mut frames);
                            for f in frames.drain(..) {
                                if let Some(t) = monitor.frame(f, now()) {
                                    report(EstopEvent::Tripped(t));
                                }
                            }
                        }
                        Err(e) if e.kind() == std::io::ErrorKind::TimedOut => {}
                        Err(e) => {
                            port = None;
                            if let Some(t) = monitor.port_lost(e.to_string()) {
                                report(EstopEvent::Tripped(t));
                            }
                            next_open = now() + cfg.reopen_s;
                        }
                    },
                    None => std::thread::sleep(Duration::from_millis(20)),
                }
                let t = now();
                if let Some(trip) = monitor.check(t) {
                    report(EstopEvent::Tripped(trip));
                }
                monitor.rearm_if_healthy(t);
                let h = monitor.healthy(t);
                if h != healthy {
                    healthy = h;
                    report(EstopEvent::Healthy(h));
                }
            }
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_found_across_reads_and_noise_is_ignored() {
        let mut p = EstopParser::default();
        let mut out = Vec::new();
        p.feed(&[0x00, 0xA5], &mut out);
        assert!(out.is_empty());
        p.feed(&[0x5A, 0xA5, 0x5A, 0x12, 0xE5, 0xA5, 0x00], &mut out);
        assert_eq!(out, vec![Frame::Heartbeat, Frame::Heartbeat, Frame::Stop]);
        // 0x00, 0x12, and the 0xA5 0x00 pair (a broken heartbeat, both bytes).
        assert_eq!(p.ignored(), 4);
        // 0xA5 0xE5: the STOP byte still counts.
        out.clear();
        p.feed(&[0xA5, 0xE5], &mut out);
        assert_eq!(out, vec![Frame::Stop]);
    }

    #[test]
    fn the_monitor_trips_once_per_loss_and_rearms_only_when_healthy() {
        let mut m = EstopMonitor::new(0.3);
        m.port_opened();
        assert!(!m.healthy(0.0), "no heartbeat yet");
        assert_eq!(m.frame(Frame::Heartbeat, 0.0), None);
        m.rearm_if_healthy(0.0);
        assert!(m.healthy(0.3));
        assert_eq!(m.check(0.3), None);
        assert_eq!(m.check(0.301), Some(Trip::HeartbeatLost));
        assert_eq!(m.check(0.5), None, "tripped once");
        assert!(!m.healthy(0.5));
        m.frame(Frame::Heartbeat, 0.6);
        m.rearm_if_healthy(0.6);
        assert!(m.healthy(0.6));
        assert_eq!(m.frame(Frame::Stop, 0.65), Some(Trip::StopPressed));
        assert!(!m.healthy(0.66), "button held");
        m.frame(Frame::Heartbeat, 0.7);
        m.rearm_if_healthy(0.7);
        assert_eq!(
            m.port_lost("gone".into()),
            Some(Trip::PortLost("gone".into()))
        );
        assert!(!m.healthy(0.7));
    }

    fn collect(rx: &std::sync::mpsc::Receiver<(EstopEvent, Instant)>) -> Vec<EstopEvent> {
        rx.try_iter().map(|(e, _)| e).collect()
    }

    #[test]
    fn the_reader_on_a_pseudo_terminal_trips_on_loss_stop_and_unplug() {
        use std::io::Write;
        let (mut master, slave) = serialport::TTYPort::pair().unwrap();
        let device = serialport::SerialPort::name(&slave).unwrap();
        let cfg = EstopConfig {
            enabled: true,
            device,
            reopen_s: 0.1,
            ..EstopConfig::default()
        };
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = std::sync::mpsc::channel();
        let reader = spawn(
            cfg,
            Arc::clone(&stop),
            move |e| {
                let _ = tx.send((e, Instant::now()));
            },
            0,
        )
        .unwrap();
        // Heartbeats at 20 Hz: healthy.
        let mut last_beat = Instant::now();
        for _ in 0..10 {
            master.write_all(&HEARTBEAT).unwrap();
            last_beat = Instant::now();
            std::thread::sleep(Duration::from_millis(50));
        }
        assert!(collect(&rx).contains(&EstopEvent::Healthy(true)));
        // Silence: tripped 0.3 s after the reader got the last heartbeat, which is after it
        // was written (timed from the write: the sleep after it may overrun).
        let (event, at) = rx.recv_timeout(Duration::from_secs(2)).unwrap();
        assert_eq!(event, EstopEvent::Tripped(Trip::HeartbeatLost));
        let after = at.duration_since(last_beat);
        assert!(
            after >= Duration::from_millis(300) && after <= Duration::from_millis(450),
            "{after:?}"
        );
        // Back, then the button.
        for _ in 0..6 {
            master.write_all(&HEARTBEAT).unwrap();
            std::thread::sleep(Duration::from_millis(50));
        }
        master.write_all(&[STOP]).unwrap();
        let deadline = Instant::now() + Duration::from_secs(2);
        let mut seen = Vec::new();
        while Instant::now() < deadline && !seen.contains(&EstopEvent::Tripped(Trip::StopPressed)) {
            if let Ok((e, _)) = rx.recv_timeout(Duration::from_millis(50)) {
                seen.push(e);
            }
        }
        assert!(
            seen.contains(&EstopEvent::Tripped(Trip::StopPressed)),
            "{seen:?}"
        );
        // Healthy again, then the adapter goes away.
        for _ in 0..6 {
            master.write_all(&HEARTBEAT).unwrap();
            std::thread::sleep(Duration::from_millis(50));
        }
        drop(master);
        let deadline = Instant::now() + Duration::from_secs(2);
        let mut lost = false;
        while Instant::now() < deadline && !lost {
            if let Ok((EstopEvent::Tripped(t), _)) = rx.recv_timeout(Duration::from_millis(50)) {
                lost = matches!(t, Trip::PortLost(_) | Trip::HeartbeatLost);
            }
        }
        assert!(lost, "unplugging trips the e-stop");
        stop.store(true, Ordering::SeqCst);
        reader.join().unwrap();
    }
}
