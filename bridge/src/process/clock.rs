//! Time, as an argument.
//!
//! Every loop of the runtime reads time from one [`Clock`] that its caller injects:
//! [`SystemClock`] on the robot and in the hardware-in-the-loop tests, [`ManualClock`] in
//! unit tests, which set the time and assert exact deadlines without sleeping. A clock gives
//! two times: a monotonic [`Instant`] for deadlines and rates, and the wall-clock time in
//! microseconds since the Unix epoch for the `utime` stamps of outgoing messages.

use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use crate::process::sync::lock;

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

/// Nanoseconds from `epoch` to `at` (negative before it).
pub fn ns_since(epoch: Instant, at: Instant) -> i64 {
    match at.checked_duration_since(epoch) {
        Some(d) => i64::try_from(d.as_nanos()).unwrap_or(i64::MAX),
        None => -i64::try_from(epoch.duration_since(at).as_nanos()).unwrap_or(i64::MAX),
    }
}

/// The instant `ns` nanoseconds after `epoch` (before it when negative, as far as the
/// platform's instants reach).
pub fn at_ns(epoch: Instant, ns: i64) -> Instant {
    let d = Duration::from_nanos(ns.unsigned_abs());
    if ns >= 0 {
        epoch + d
    } else {
        epoch.checked_sub(d).unwrap_or(epoch)
    }
}

/// A clock that keeps a tape of its readings (field logs, exact replay).
///
/// [`TapeClock::recording`] reads the clock it wraps and writes every reading down
/// (monotonic readings as nanoseconds since `epoch`, wall-clock readings in µs), for
/// [`TapeClock::take`] to hand over; [`TapeClock::playing`] gives back readings
/// [`TapeClock::load`]ed into it, in order, so a loop replayed on it sees exactly the times it
/// saw when it ran. A playing tape that runs out repeats its last reading (a replay with
/// another configuration may read the clock more often), and its `sleep` does nothing.
pub struct TapeClock {
    inner: Option<Arc<dyn Clock>>,
    epoch: Instant,
    tape: Mutex<Tape>,
}

#[derive(Default)]
struct Tape {
    readings: std::collections::VecDeque<i64>,
    utimes: std::collections::VecDeque<i64>,
    last_ns: i64,
    last_utime: i64,
}

impl TapeClock {
    /// Reads `inner` and records; `epoch` is the zero of the monotonic readings.
    pub fn recording(inner: Arc<dyn Clock>, epoch: Instant) -> Self {
        Self {
            inner: Some(inner),
            epoch,
            tape: Mutex::new(Tape::default()),
        }
    }

    /// Plays back what is loaded; `epoch` is where reading 0 lies.
    pub fn playing(epoch: Instant) -> Self {
        Self {
            inner: None,
            epoch,
            tape: Mutex::new(Tape::default()),
        }
    }

    /// The zero of the monotonic readings.
    pub fn epoch(&self) -> Instant {
        self.epoch
    }

    /// The readings made since the last call (recording), or those not yet played back.
    pub fn take(&self) -> (Vec<i64>, Vec<i64>) {
        let mut t = lock(&self.tape);
        (t.readings.drain(..).collect(), t.utimes.drain(..).collect())
    }

    /// Readings to play back next, after those still loaded.
    pub fn load(&self, readings: &[i64], utimes: &[i64]) {
        let mut t = lock(&self.tape);
        t.readings.extend(readings);
        t.utimes.extend(utimes);
    }
}

impl Clock for TapeClock {
    fn now(&self) -> Instant {
        let mut t = lock(&self.tape);
        match &self.inner {
            Some(inner) => {
                let now = inner.now();
                t.readings.push_back(ns_since(self.epoch, now));
                now
            }
            None => {
                if let Some(ns) = t.readings.pop_front() {
                    t.last_ns = ns;
                }
                at_ns(self.epoch, t.last_ns)
            }
        }
    }

    fn utime(&self) -> i64 {
        let mut t = lock(&self.tape);
        match &self.inner {
            Some(inner) => {
                let u = inner.utime();
                t.utimes.push_back(u);
                u
            }
            None => {
                if let Some(u) = t.utimes.pop_front() {
                    t.last_utime = u;
                }
                t.last_utime
            }
        }
    }

    fn sleep(&self, d: Duration) {
        if let Some(inner) = &self.inner {
            inner.sleep(d);
        }
    }
}

/// `YYYYMMDD-HHMMSS` in UTC for `secs` since the Unix epoch (proleptic Gregorian).
pub fn utc_stamp(secs: i64) -> String {
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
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

    #[test]
    fn a_tape_plays_back_what_it_recorded() {
        let manual = ManualClock::new(1_000_000);
        let epoch = manual.now();
        let rec = TapeClock::recording(Arc::new(manual.clone()), epoch);
        manual.advance(Duration::from_micros(1500));
        let a = rec.now();
        let ua = rec.utime();
        manual.advance(Duration::from_nanos(7));
        let b = rec.now();
        let (readings, utimes) = rec.take();
        assert_eq!(readings, vec![1_500_000, 1_500_007]);
        assert_eq!(utimes, vec![1_001_500]);
        assert!(rec.take().0.is_empty());

        let play_epoch = Instant::now();
        let play = TapeClock::playing(play_epoch);
        play.load(&readings, &utimes);
        assert_eq!(play.now() - play_epoch, a - epoch);
        assert_eq!(play.utime(), ua);
        assert_eq!(play.now() - play_epoch, b - epoch);
        // Run out: the last reading again; sleeping does not move it.
        play.sleep(Duration::from_secs(1));
        assert_eq!(play.now() - play_epoch, b - epoch);
        assert_eq!(play.utime(), ua);
        assert_eq!(ns_since(epoch, at_ns(epoch, 42)), 42);
        assert_eq!(ns_since(b, a), -7);
    }

    #[test]
    fn utc_stamps_are_calendar_dates() {
        // 2026-12-22 04:31:36 UTC.
        assert_eq!(utc_stamp(1_797_913_896), "20261222-043136");
        assert_eq!(utc_stamp(0), "19700101-000000");
        // 2024-02-29, a leap day.
        assert_eq!(utc_stamp(1_709_210_096), "20240229-123456");
    }
}
