//! Time, as an argument.
//!
//! Every loop of the runtime reads time from one [`Clock`] that its caller injects:
//! [`SystemClock`] on the robot and in the hardware-in-the-loop tests, [`ManualClock`] in
//! unit tests, which set the time and assert exact deadlines without sleeping. A clock gives
//! two times: a monotonic [`Instant`] for deadlines and rates, and the wall-clock time in
//! microseconds since the Unix epoch for the `utime` stamps of outgoing messages.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::sync::lock;

/// A source of time.
pub trait Clock: Send + Sync {
    /// Monotonic time: deadlines, periods, ages.
    fn now(&self) -> Instant;
    /// Wall-clock time, microseconds since the Unix epoch (message stamps).
    fn utime(&self) -> i64;
    /// Waits `d` on this clock (a manual clock moves forward by `d` instead).
    fn sleep(&self, d: Duration);
}

/// The computer's clocks.
#[derive(Debug, Clone, Copy, Default)]
pub struct SystemClock;

impl Clock for SystemClock {
    fn now(&self) -> Instant {
        Instant::now()
    }

    fn utime(&self) -> i64 {
        utime_now()
    }

    fn sleep(&self, d: Duration) {
        std::thread::sleep(d);
    }
}

/// The wall-clock time now, microseconds since the Unix epoch (0 before 1970).
pub fn utime_now() -> i64 {
    unix_nanos_now() / 1000
}

/// The wall-clock time now, nanoseconds since the Unix epoch (0 before 1970); the stamp
/// unitree_sdk2 uses for request ids.
pub fn unix_nanos_now() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

/// A clock that moves only when told to; clones share the same time.
#[derive(Debug, Clone)]
pub struct ManualClock {
    inner: Arc<Mutex<ManualTime>>,
}

#[derive(Debug)]
struct ManualTime {
    start: Instant,
    start_utime: i64,
    elapsed: Duration,
}

impl ManualClock {
    /// A clock at `start_utime` (wall clock, µs) whose monotonic time starts at an arbitrary
    /// instant.
    pub fn new(start_utime: i64) -> Self {
        Self {
            inner: Arc::new(Mutex::new(ManualTime {
                start: Instant::now(),
                start_utime,
                elapsed: Duration::ZERO,
            })),
        }
    }

    /// Moves the clock forward by `d`.
    pub fn advance(&self, d: Duration) {
        lock(&self.inner).elapsed += d;
    }

    /// Moves the clock to `elapsed` after its start (never backwards).
    pub fn set_elapsed(&self, elapsed: Duration) {
        let mut t = lock(&self.inner);
        t.elapsed = t.elapsed.max(elapsed);
    }

    /// Time since the clock's start.
    pub fn elapsed(&self) -> Duration {
        lock(&self.inner).elapsed
    }

    /// The clock's start instant.
    pub fn start(&self) -> Instant {
        lock(&self.inner).start
    }
}

impl Clock for ManualClock {
    fn now(&self) -> Instant {
        let t = lock(&self.inner);
        t.start + t.elapsed
    }

    fn utime(&self) -> i64 {
        let t = lock(&self.inner);
        t.start_utime + i64::try_from(t.elapsed.as_micros()).unwrap_or(i64::MAX)
    }

    fn sleep(&self, d: Duration) {
        self.advance(d);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_manual_clock_moves_only_when_told_and_clones_share_it() {
        let c = ManualClock::new(1_000_000);
        let d = c.clone();
        let t0 = c.now();
        assert_eq!(c.now(), t0);
        d.advance(Duration::from_millis(250));
        assert_eq!(c.now() - t0, Duration::from_millis(250));
        assert_eq!(c.utime(), 1_250_000);
        c.set_elapsed(Duration::from_millis(100));
        assert_eq!(c.elapsed(), Duration::from_millis(250), "never backwards");
    }

    #[test]
    fn the_system_clock_reads_the_wall_clock() {
        assert!(SystemClock.utime() > 1_600_000_000_000_000);
    }
}
