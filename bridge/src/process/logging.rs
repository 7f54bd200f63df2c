//! Logging for the binaries: `tracing` to stderr, filtered by `RUST_LOG` (default level
//! given by the binary).
//!
//! Colour codes only when stderr is a terminal; under systemd (`$JOURNAL_STREAM` set) no time
//! stamps either, since journald adds its own. A binary's fatal error is printed once, as one
//! `error:` line on stderr, by the binary itself, not through this log.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

/// Installs the subscriber. Does nothing when one is already installed.
pub fn init(default_level: &str) {
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default_level));
    let terminal = std::io::stderr().is_terminal();
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(terminal);
    let _ = if std::env::var_os("JOURNAL_STREAM").is_some() {
        builder.without_time().try_init()
    } else {
        builder.try_init()
    };
}

/// Rate limit for a log line that a sender can trigger per message (operator commands,
/// goals, stop-reason changes): at most one line per `period`, and the line that goes out
/// says how many were held back since the last one.
#[derive(Debug, Clone)]
pub struct LogLimit {
    period: std::time::Duration,
    last: Option<std::time::Instant>,
    held_back: u64,
}

impl LogLimit {
    /// At most one line per `period`.
    pub fn new(period: std::time::Duration) -> Self {
        Self {
            period,
            last: None,
            held_back: 0,
        }
    }

    /// Whether a line may go out at `now`: `Some(n)` with the `n` lines held back since the
    /// last one, `None` to hold this one back.
    pub fn allow(&mut self, now: std::time::Instant) -> Option<u64> {
        if self
            .last
            .is_some_and(|t| now.saturating_duration_since(t) < self.period)
        {
            self.held_back += 1;
            return None;
        }
        self.last = Some(now);
        Some(std::mem::take(&mut self.held_back))
    }
}

#[cfg(test)]
mod tests {
    use std::time::{Duration, Instant};

    use super::*;

    #[test]
    fn one_line_per_period_and_the_count_of_the_held_back_ones() {
        let mut l = LogLimit::new(Duration::from_secs(1));
        let t0 = Instant::now();
        assert_eq!(l.allow(t0), Some(0));
        // 10,000 messages in the next second: none goes out.
        for i in 1..=10_000u64 {
            assert_eq!(l.allow(t0 + Duration::from_micros(99 * i)), None);
        }
        assert_eq!(l.allow(t0 + Duration::from_secs(1)), Some(10_000));
        assert_eq!(l.allow(t0 + Duration::from_millis(1500)), None);
        assert_eq!(l.allow(t0 + Duration::from_secs(3)), Some(1));
    }
}
