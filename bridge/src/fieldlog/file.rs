//! Field logs in the LCM log file format (what `lcm-logger` writes, `lcm-logplayer` replays
//! and Python's `lcm.EventLog` reads).
//!
//! A file is a sequence of events, each
//!
//! ```text
//! sync word  0xEDA1DA01   u32, big-endian
//! event number            i64, big-endian, from 0, consecutive within a file
//! timestamp               i64, big-endian, microseconds since the Unix epoch
//! channel length          i32, big-endian
//! data length             i32, big-endian
//! channel                 UTF-8, no terminator
//! data                    the message as it went over the bus (an LCM-encoded message)
//! ```
//!
//! [`EventLog`] writes on its own thread behind a bounded queue, so recording never delays
//! the caller (the geometric loop, the bus thread): when the queue is full, or the disk is
//! slow, full or read-only, the record is dropped and counted ([`LogStats`]) and the first
//! failure is logged once. The file is flushed every `flush_interval` and rotated at
//! `max_file_bytes` (`NAME.lcmlog`, `NAME.1.lcmlog`, `NAME.2.lcmlog`, ...; the oldest beyond
//! `max_files` are removed). After a crash (`kill -9`) the file reads back cleanly up to the
//! last flush: [`EventLogReader`] stops at a partial last event and reports its size.
//!
//! A run's log never fills its disk: past `budget_bytes` (all files of the run together),
//! or where a record would leave less than `min_free_bytes` free on the log's file system
//! (checked with `statvfs` when a file begins and every [`FREE_CHECK_BYTES`] written), the
//! writer stops for the rest of the run: it says why once, and every later record is
//! dropped and counted.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The LCM log sync word.
pub const SYNC: u32 = 0xEDA1_DA01;
/// Bytes before the channel name: sync, event number, timestamp, two lengths.
pub const HEADER_LEN: usize = 4 + 8 + 8 + 4 + 4;
/// Longest channel name accepted (LCM's own limit is 63 bytes).
pub const MAX_CHANNEL: usize = 255;
/// The free space of the log's file system is asked again after this many bytes written.
pub const FREE_CHECK_BYTES: u64 = 8 << 20;

/// Failures of the log files.
#[derive(Debug, thiserror::Error)]
pub enum EventLogError {
    /// A file could not be opened, read or written (the cause is the source).
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// Bytes where an event should start are not one.
    #[error("{path}: no event at byte {offset} ({what})")]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Where.
        offset: u64,
        /// What is wrong there.
        what: String,
    },
    /// An event that cannot be written as one.
    #[error("event on channel {channel:?} not recordable: {what}")]
    Unrecordable {
        /// Its channel.
        channel: String,
        /// Why.
        what: String,
    },
}

/// One logged message.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Event {
    /// Its number in its file (from 0).
    pub number: i64,
    /// When it was received or sent, microseconds since the Unix epoch.
    pub utime: i64,
    /// The LCM channel.
    pub channel: String,
    /// The encoded message.
    pub data: Vec<u8>,
}

/// Appends `event` in the log format to `out`.
pub fn encode(event: &Event, out: &mut Vec<u8>) -> Result<(), EventLogError> {
    encode_header(
        event.number,
        event.utime,
        &event.channel,
        event.data.len(),
        out,
    )?;
    out.extend_from_slice(&event.data);
    Ok(())
}

/// Appends the header and channel of an event whose data is `data_len` bytes (the data
/// follows them unchanged).
fn encode_header(
    number: i64,
    utime: i64,
    channel: &str,
    data_len: usize,
    out: &mut Vec<u8>,
) -> Result<(), EventLogError> {
    let unrecordable = |what: &str| EventLogError::Unrecordable {
        channel: channel.to_owned(),
        what: what.to_owned(),
    };
    if channel.is_empty() || channel.len() > MAX_CHANNEL {
        return Err(unrecordable("channel name must be 1-255 bytes"));
    }
    let data_len = i32::try_from(data_len).map_err(|_| unrecordable("over 2 GiB"))?;
    out.reserve(HEADER_LEN + channel.len());
    out.extend_from_slice(&SYNC.to_be_bytes());
    out.extend_from_slice(&number.to_be_bytes());
    out.extend_from_slice(&utime.to_be_bytes());
    // The channel length fits: at most MAX_CHANNEL.
    out.extend_from_slice(&(channel.len() as i32).to_be_bytes());
    out.extend_from_slice(&data_len.to_be_bytes());
    out.extend_from_slice(channel.as_bytes());
    Ok(())
}

/// Reads a log file event by event.
pub struct EventLogReader {
    path: PathBuf,
    bytes: Vec<u8>,
    offset: usize,
    truncated: usize,
}

impl EventLogReader {
    /// Reads `path` (the whole file: a field log of a run is read once, front to back).
    pub fn open(path: &Path) -> Result<Self, EventLogError> {
        let io = |source| EventLogError::Io {
            path: path.to_owned(),
            source,
        };
        let mut bytes = Vec::new();
        File::open(path)
            .and_then(|mut f| f.read_to_end(&mut bytes))
            .map_err(io)?;
        Ok(Self {
            path: path.to_owned(),
            bytes,
            offset: 0,
            truncated: 0,
        })
    }

    /// Bytes of a partial last event that were not returned (a file cut by a crash), once
    /// the reader has reached the end.
    pub fn truncated_bytes(&self) -> usize {
        self.truncated
    }

    fn corrupt(&self, what: impl Into<String>) -> EventLogError {
        EventLogError::Corrupt {
            path: self.path.clone(),
            offset: self.offset as u64,
            what: what.into(),
        }
    }

    /// The next event, `None` at the end (or at a partial last event).
    pub fn next_event(&mut self) -> Result<Option<Event>, EventLogError> {
        let rest = &self.bytes[self.offset..];
        if rest.is_empty() {
            return Ok(None);
        }
        if rest.len() < HEADER_LEN {
            return self.partial();
        }
        let word = |i: usize| [rest[i], rest[i + 1], rest[i + 2], rest[i + 3]];
        let long = |i: usize| {
            let mut b = [0u8; 8];
            b.copy_from_slice(&rest[i..i + 8]);
            i64::from_be_bytes(b)
        };
        let sync = u32::from_be_bytes(word(0));
        if sync != SYNC {
            return Err(self.corrupt(format!("sync word {sync:#010x}")));
        }
        let number = long(4);
        let utime = long(12);
        let channel_len = i32::from_be_bytes(word(20));
        let data_len = i32::from_be_bytes(word(24));
        let (Ok(channel_len), Ok(data_len)) =
            (usize::try_from(channel_len), usize::try_from(data_len))
        else {
            return Err(self.corrupt(format!("lengths {channel_len}, {data_len}")));
        };
        if channel_len == 0 || channel_len > MAX_CHANNEL {
            return Err(self.corrupt(format!("channel length {channel_len}")));
        }
        let end = HEADER_LEN + channel_len + data_len;
        if rest.len() < end {
            return self.partial();
        }
        let channel = std::str::from_utf8(&rest[HEADER_LEN..HEADER_LEN + channel_len])
            .map_err(|_| self.corrupt("channel name is not UTF-8"))?
            .to_owned();
        let data = rest[HEADER_LEN + channel_len..end].to_vec();
        self.offset += end;
        Ok(Some(Event {
            number,
            utime,
            channel,
            data,
        }))
    }

    /// The file ends inside an event: what a crash between two flushes leaves.
    fn partial(&mut self) -> Result<Option<Event>, EventLogError> {
        self.truncated = self.bytes.len() - self.offset;
        self.offset = self.bytes.len();
        Ok(None)
    }
}

impl Iterator for EventLogReader {
    type Item = Result<Event, EventLogError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.next_event().transpose()
    }
}

/// The events of a log with its rotated files (`NAME.lcmlog`, then `NAME.1.lcmlog`, ...
/// while they exist), in order, one file in memory at a time.
pub struct LogFiles {
    first: PathBuf,
    next: u32,
    reader: Option<EventLogReader>,
    files: u32,
    truncated: u64,
}

impl LogFiles {
    /// Opens the first file (an error if it cannot be read).
    pub fn open(first: &Path) -> Result<Self, EventLogError> {
        Ok(Self {
            first: first.to_owned(),
            next: 1,
            reader: Some(EventLogReader::open(first)?),
            files: 1,
            truncated: 0,
        })
    }

    /// The next event, from the next file when one ends (`None`: no more).
    pub fn next_event(&mut self) -> Result<Option<Event>, EventLogError> {
        loop {
            let Some(r) = self.reader.as_mut() else {
                return Ok(None);
            };
            if let Some(e) = r.next_event()? {
                return Ok(Some(e));
            }
            self.truncated += r.truncated_bytes() as u64;
            // The finished file's bytes are freed before the next is read.
            self.reader = None;
            let path = rotated_path(&self.first, self.next);
            if path.exists() {
                self.next += 1;
                self.files += 1;
                self.reader = Some(EventLogReader::open(&path)?);
            }
        }
    }

    /// Files opened so far.
    pub fn files(&self) -> u32 {
        self.files
    }

    /// Bytes of cut-off last events so far (a crash before the last flush).
    pub fn truncated_bytes(&self) -> u64 {
        self.truncated
    }
}

/// Where and how the log is written.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSettings {
    /// The first file (`NAME.lcmlog`); rotated files are `NAME.1.lcmlog`, `NAME.2.lcmlog`, ...
    pub path: PathBuf,
    /// A file is closed and the next begun at this size.
    pub max_file_bytes: u64,
    /// Files kept; the oldest beyond are removed (0: all kept).
    pub max_files: u32,
    /// Records waiting for the writer before new ones are dropped.
    pub queue: usize,
    /// Bytes waiting for the writer before new records are dropped (0: no limit but
    /// `queue`).
    pub queue_bytes: u64,
    /// Written data reaches the file at least this often.
    pub flush_interval: Duration,
    /// Bytes the run may write, all files together; past it the writer stops (0: no limit).
    pub budget_bytes: u64,
    /// Free space the log leaves on its file system: a record that would leave less stops
    /// the writer (0: not checked).
    pub min_free_bytes: u64,
}

#[cfg(test)]
impl LogSettings {
    /// A small log at `path` for unit tests elsewhere in the crate: 1 MiB files, 16
    /// records queued, flushed every 10 ms.
    pub(crate) fn small(path: PathBuf) -> Self {
        Self {
            path,
            max_file_bytes: 1 << 20,
            max_files: 0,
            queue: 16,
            queue_bytes: 0,
            flush_interval: Duration::from_millis(10),
            budget_bytes: 0,
            min_free_bytes: 0,
        }
    }
}

/// What the log did, shared with the caller (telemetry).
#[derive(Debug, Default)]
pub struct LogStats {
    /// Events written.
    pub written: AtomicU64,
    /// Events dropped: queue full, or the file not writable.
    pub dropped: AtomicU64,
    /// Bytes written, all files.
    pub bytes: AtomicU64,
    /// Files begun.
    pub files: AtomicU64,
    /// Bytes waiting for the writer now.
    pub queued_bytes: AtomicU64,
}

/// One record on its way to the writer.
enum Record {
    /// A message.
    Message {
        utime: i64,
        channel: String,
        data: Vec<u8>,
    },
    /// A message whose bytes the writer thread makes (an encoding too slow for the
    /// caller's thread); `None`: it could not be made (counted as dropped).
    Deferred {
        utime: i64,
        channel: String,
        size: u64,
        make: Box<dyn FnOnce() -> Option<Vec<u8>> + Send>,
    },
    /// Write what came before, flush and end.
    Close,
}

/// How often a writer that could not begin its file tries again.
const RETRY: Duration = Duration::from_secs(5);

/// The log writer: [`EventLog::record`] never blocks. Shared by reference between the
/// threads that record (`Sync`).
pub struct EventLog {
    tx: SyncSender<Record>,
    queue_bytes: u64,
    closed: AtomicBool,
    stats: Arc<LogStats>,
    path: PathBuf,
    thread: Mutex<Option<JoinHandle<()>>>,
}

impl EventLog {
    /// Starts the writer thread and begins the first file. A location that cannot be
    /// written is not an error: the failure is logged once and every record is dropped and
    /// counted, and the writer tries to begin the file again every few seconds (a disk
    /// remounted writable). Only a thread that cannot start is an error.
    pub fn start(settings: LogSettings) -> Result<Self, EventLogError> {
        let writer = Writer::open(settings.clone());
        let stats = Arc::clone(&writer.stats);
        let (tx, rx) = std::sync::mpsc::sync_channel(settings.queue.max(1));
        let thread = std::thread::Builder::new()
            .name("event-log".into())
            .spawn(move || writer.run(&rx))
            .map_err(|source| EventLogError::Io {
                path: settings.path.clone(),
                source,
            })?;
        Ok(Self {
            tx,
            queue_bytes: settings.queue_bytes,
            closed: AtomicBool::new(false),
            stats,
            path: settings.path,
            thread: Mutex::new(Some(thread)),
        })
    }

    /// The first file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Queues one message for the log; dropped and counted when the writer is behind.
    /// Nothing is recorded (nor counted) once the log is closed.
    pub fn record(&self, channel: &str, utime: i64, data: &[u8]) {
        // Not even copied when the disk is behind by more than the limit.
        self.enqueue(data.len() as u64, || Record::Message {
            utime,
            channel: channel.to_owned(),
            data: data.to_vec(),
        });
    }

    /// Queues a message whose bytes `make` produces on the writer thread, in order with the
    /// other records (an encoding that must not run on the caller's real-time thread);
    /// `size` is about how many bytes it will be, for the queue's byte limit.
    pub fn record_with(
        &self,
        channel: &str,
        utime: i64,
        size: u64,
        make: impl FnOnce() -> Option<Vec<u8>> + Send + 'static,
    ) {
        self.enqueue(size, || Record::Deferred {
            utime,
            channel: channel.to_owned(),
            size,
            make: Box::new(make),
        });
    }

    /// Queues the record `make` builds, of about `size` bytes, unless the log is closed;
    /// drops and counts it when the queue is full in records or in bytes.
    fn enqueue(&self, size: u64, make: impl FnOnce() -> Record) {
        if self.closed.load(Ordering::Relaxed) {
            return;
        }
        let queued = self.stats.queued_bytes.fetch_add(size, Ordering::Relaxed) + size;
        let fits = self.queue_bytes == 0 || queued <= self.queue_bytes;
        if !fits || self.tx.try_send(make()).is_err() {
            self.stats.queued_bytes.fetch_sub(size, Ordering::Relaxed);
            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The counters.
    pub fn stats(&self) -> Arc<LogStats> {
        Arc::clone(&self.stats)
    }

    /// Writes what is queued, flushes and closes the file, and waits for the writer. Later
    /// records are ignored. Safe to call more than once.
    pub fn close(&self) {
        if self.closed.swap(true, Ordering::SeqCst) {
            return;
        }
        // Waits for room: everything queued before is written first.
        let _ = self.tx.send(Record::Close);
        let thread = crate::process::sync::lock(&self.thread).take();
        if let Some(t) = thread {
            let _ = t.join();
        }
    }
}

impl Drop for EventLog {
    fn drop(&mut self) {
        self.close();
    }
}

/// The writer thread's state.
struct Writer {
    settings: LogSettings,
    stats: Arc<LogStats>,
    file: Option<BufWriter<File>>,
    /// Index of the current file (0: `NAME.lcmlog`).
    index: u32,
    /// Next event number and bytes in the current file.
    number: i64,
    size: u64,
    failed: bool,
    buf: Vec<u8>,
    /// When a file was last begun or tried.
    last_try: Instant,
    /// Records written into the buffer since the last successful flush (lost with it if
    /// the flush fails).
    pending: u64,
    /// The index the next try begins (after an I/O failure, the next file: one that holds
    /// data is never truncated).
    retry_index: u32,
    /// The run's budget or the disk's reserve is reached: nothing more is written.
    stopped: bool,
    /// The file system's free bytes when last asked (`None`: not known), and the bytes
    /// written since.
    free: Option<u64>,
    since_free: u64,
}

impl Writer {
    fn open(settings: LogSettings) -> Self {
        let mut w = Self {
            settings,
            stats: Arc::default(),
            file: None,
            index: 0,
            number: 0,
            size: 0,
            failed: false,
            buf: Vec::new(),
            last_try: Instant::now(),
            pending: 0,
            retry_index: 0,
            stopped: false,
            free: None,
            since_free: 0,
        };
        if let Err(e) = w.begin(0) {
            w.fail(&e);
        }
        w
    }

    /// The path of file `index`.
    fn path_of(&self, index: u32) -> PathBuf {
        rotated_path(&self.settings.path, index)
    }

    fn begin(&mut self, index: u32) -> Result<(), EventLogError> {
        self.last_try = Instant::now();
        let path = self.path_of(index);
        let file = File::create(&path).map_err(|source| EventLogError::Io { path, source })?;
        self.file = Some(BufWriter::with_capacity(1 << 20, file));
        self.index = index;
        self.number = 0;
        self.size = 0;
        self.stats.files.fetch_add(1, Ordering::Relaxed);
        self.free = None;
        let keep = self.settings.max_files;
        if keep > 0 && index >= keep {
            let _ = std::fs::remove_file(self.path_of(index - keep));
        }
        Ok(())
    }

    fn run(mut self, rx: &Receiver<Record>) {
        let mut last_flush = Instant::now();
        loop {
            let wait = self
                .settings
                .flush_interval
                .saturating_sub(last_flush.elapsed());
            match rx.recv_timeout(wait) {
                Ok(Record::Message {
                    utime,
                    channel,
                    data,
                }) => {
                    self.write(utime, &channel, &data);
                    self.stats
                        .queued_bytes
                        .fetch_sub(data.len() as u64, Ordering::Relaxed);
                }
                Ok(Record::Deferred {
                    utime,
                    channel,
                    size,
                    make,
                }) => {
                    match make() {
                        Some(data) => self.write(utime, &channel, &data),
                        None => {
                            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                    self.stats.queued_bytes.fetch_sub(size, Ordering::Relaxed);
                }
                Ok(Record::Close) | Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) => {}
            }
            if last_flush.elapsed() >= self.settings.flush_interval {
                self.flush();
                last_flush = Instant::now();
            }
        }
        self.flush();
    }

    /// Writes one record; one that cannot be written is counted as dropped.
    fn write(&mut self, utime: i64, channel: &str, data: &[u8]) {
        let n = (HEADER_LEN + channel.len() + data.len()) as u64;
        if !self.stopped
            && let Some(why) = self.past_limit(n)
        {
            self.stopped = true;
            self.flush();
            tracing::error!(
                "field log: {why}; the log stops here for this run, later records are \
                 dropped and counted"
            );
        }
        if self.stopped {
            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
            return;
        }
        if self.file.is_none() && self.last_try.elapsed() >= RETRY {
            // The file could not be begun: try again now and then.
            if self.begin(self.retry_index).is_ok() {
                tracing::warn!(
                    "field log: writing to {} again",
                    self.path_of(self.index).display()
                );
                self.failed = false;
            }
        }
        if let Err(e) = self.try_write(utime, channel, data) {
            self.stats.dropped.fetch_add(1, Ordering::Relaxed);
            if matches!(e, EventLogError::Io { .. }) && self.file.is_some() {
                self.abandon();
            }
            self.fail(&e);
        }
    }

    /// After an I/O failure: what the buffer held is lost (counted as dropped, no longer as
    /// written), the file is given up, and the next try begins the next file.
    fn abandon(&mut self) {
        let lost = std::mem::take(&mut self.pending);
        self.stats.written.fetch_sub(lost, Ordering::Relaxed);
        self.stats.dropped.fetch_add(lost, Ordering::Relaxed);
        if let Some(f) = self.file.take() {
            // Its buffer is dropped unwritten (the device refused it).
            let _ = f.into_parts();
        }
        self.retry_index = self.index + 1;
        self.last_try = Instant::now();
    }

    fn try_write(&mut self, utime: i64, channel: &str, data: &[u8]) -> Result<(), EventLogError> {
        self.buf.clear();
        encode_header(self.number, utime, channel, data.len(), &mut self.buf)?;
        let n = (self.buf.len() + data.len()) as u64;
        if self.size > 0 && self.size + n > self.settings.max_file_bytes {
            self.flush();
            self.file = None;
            self.begin(self.index + 1)?;
            // Numbered from 0 in the new file.
            self.buf.clear();
            encode_header(self.number, utime, channel, data.len(), &mut self.buf)?;
        }
        let io = |path, source| EventLogError::Io { path, source };
        let Some(file) = self.file.as_mut() else {
            let why = std::io::Error::other("the file could not be begun");
            return Err(io(self.path_of(self.index), why));
        };
        if let Err(e) = file
            .write_all(&self.buf)
            .and_then(|()| file.write_all(data))
        {
            return Err(io(self.path_of(self.index), e));
        }
        self.number += 1;
        self.size += n;
        self.since_free += n;
        self.pending += 1;
        self.stats.written.fetch_add(1, Ordering::Relaxed);
        self.stats.bytes.fetch_add(n, Ordering::Relaxed);
        Ok(())
    }

    /// Why a record of `n` bytes would pass the run's budget or the disk's reserve, if it
    /// would.
    fn past_limit(&mut self, n: u64) -> Option<String> {
        const MIB: u64 = 1 << 20;
        let budget = self.settings.budget_bytes;
        let written = self.stats.bytes.load(Ordering::Relaxed);
        if budget > 0 && written + n > budget {
            return Some(format!(
                "the run's budget of {} MiB (log.max_run_mb) is used",
                budget / MIB
            ));
        }
        let reserve = self.settings.min_free_bytes;
        if reserve == 0 {
            return None;
        }
        if self.free.is_none() || self.since_free + n > FREE_CHECK_BYTES {
            self.free = free_bytes(self.log_dir());
            self.since_free = 0;
        }
        let free = self.free?.saturating_sub(self.since_free);
        (free < reserve.saturating_add(n)).then(|| {
            format!(
                "{} has {} MiB free, and the log leaves {} MiB (log.min_free_mb)",
                self.log_dir().display(),
                free / MIB,
                reserve / MIB
            )
        })
    }

    /// The folder of the log's files.
    fn log_dir(&self) -> &Path {
        match self.settings.path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        }
    }

    fn flush(&mut self) {
        let Some(f) = self.file.as_mut() else {
            return;
        };
        match f.flush() {
            Ok(()) => self.pending = 0,
            Err(source) => {
                let path = self.path_of(self.index);
                self.abandon();
                self.fail(&EventLogError::Io { path, source });
            }
        }
    }

    /// The first failure is logged; later ones are only counted.
    fn fail(&mut self, e: &EventLogError) {
        if !self.failed {
            self.failed = true;
            tracing::error!(
                "field log: {}; records are dropped and counted from now on",
                semgeonav_core::error::chain(e)
            );
        }
    }
}

/// Bytes an unprivileged writer may still use on the file system holding `dir` (`None`:
/// not known).
fn free_bytes(dir: &Path) -> Option<u64> {
    let s = rustix::fs::statvfs(dir).ok()?;
    Some(s.f_bavail.saturating_mul(s.f_frsize))
}

/// `NAME.lcmlog` for index 0, `NAME.K.lcmlog` after (the extension kept last, so every file
/// opens as a log).
pub fn rotated_path(first: &Path, index: u32) -> PathBuf {
    if index == 0 {
        return first.to_owned();
    }
    let stem = first
        .file_stem()
        .map_or_else(|| "log".into(), |s| s.to_string_lossy().into_owned());
    let name = match first.extension() {
        Some(ext) => format!("{stem}.{index}.{}", ext.to_string_lossy()),
        None => format!("{stem}.{index}"),
    };
    first.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory, removed at the end of the test.
    struct Scratch(PathBuf);

    impl Scratch {
        fn new() -> Self {
            static N: AtomicU64 = AtomicU64::new(0);
            let dir = std::env::temp_dir().join(format!(
                "semgeonav-eventlog-{}-{}",
                std::process::id(),
                N.fetch_add(1, Ordering::Relaxed)
            ));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            Self(dir)
        }

        fn path(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    fn settings(dir: &Path, max_file_bytes: u64) -> LogSettings {
        LogSettings {
            path: dir.join("run.lcmlog"),
            max_file_bytes,
            max_files: 0,
            queue: 1024,
            queue_bytes: 0,
            flush_interval: Duration::from_millis(20),
            budget_bytes: 0,
            min_free_bytes: 0,
        }
    }

    fn read_all(path: &Path) -> (Vec<Event>, usize) {
        let mut r = EventLogReader::open(path).unwrap();
        let events: Vec<Event> = r.by_ref().map(Result::unwrap).collect();
        (events, r.truncated_bytes())
    }

    /// The format by hand: event 1 at utime 0x0102030405060708 on "AB" with data [9, 10].
    #[test]
    fn one_event_has_the_lcm_log_layout() {
        let mut out = Vec::new();
        let e = Event {
            number: 1,
            utime: 0x0102_0304_0506_0708,
            channel: "AB".into(),
            data: vec![9, 10],
        };
        encode(&e, &mut out).unwrap();
        assert_eq!(
            out,
            [
                0xED, 0xA1, 0xDA, 0x01, // sync
                0, 0, 0, 0, 0, 0, 0, 1, // event number
                1, 2, 3, 4, 5, 6, 7, 8, // utime
                0, 0, 0, 2, // channel length
                0, 0, 0, 2, // data length
                b'A', b'B', 9, 10,
            ]
        );
        let dir = Scratch::new();
        let path = dir.path().join("one.lcmlog");
        std::fs::write(&path, &out).unwrap();
        assert_eq!(read_all(&path), (vec![e], 0));
    }

    #[test]
    fn written_events_read_back_in_order_and_rotate_at_the_size() {
        let dir = Scratch::new();
        // Each event: 28 header + 5 channel ("DEPTH") + 100 data = 133 bytes; 4 per file.
        let log = EventLog::start(settings(dir.path(), 4 * 133)).unwrap();
        for i in 0..10u8 {
            log.record("DEPTH", 1000 + i64::from(i), &[i; 100]);
        }
        let stats = log.stats();
        log.close();
        assert_eq!(stats.written.load(Ordering::Relaxed), 10);
        assert_eq!(stats.dropped.load(Ordering::Relaxed), 0);
        assert_eq!(stats.files.load(Ordering::Relaxed), 3);
        let mut all = Vec::new();
        for (k, want) in [(0, 4), (1, 4), (2, 2)] {
            let (events, cut) = read_all(&rotated_path(&dir.path().join("run.lcmlog"), k));
            assert_eq!((events.len(), cut), (want, 0), "file {k}");
            // Event numbers restart in every file, as lcm-logger's do.
            let numbers: Vec<i64> = events.iter().map(|e| e.number).collect();
            assert_eq!(numbers, (0..want as i64).collect::<Vec<_>>());
            all.extend(events);
        }
        for (i, e) in all.iter().enumerate() {
            assert_eq!((e.utime, e.channel.as_str()), (1000 + i as i64, "DEPTH"));
            assert_eq!(e.data, vec![i as u8; 100]);
        }
    }

    #[test]
    fn only_the_newest_files_are_kept() {
        let dir = Scratch::new();
        let mut s = settings(dir.path(), 133);
        s.max_files = 2;
        let log = EventLog::start(s).unwrap();
        for i in 0..5u8 {
            log.record("DEPTH", i64::from(i), &[i; 100]);
        }
        log.close();
        let first = dir.path().join("run.lcmlog");
        let present: Vec<u32> = (0..5)
            .filter(|&k| rotated_path(&first, k).exists())
            .collect();
        assert_eq!(present, vec![3, 4]);
    }

    /// A crash between flushes leaves a partial last event: the reader returns every whole
    /// one and reports the rest.
    #[test]
    fn a_file_cut_inside_an_event_reads_up_to_it() {
        let mut bytes = Vec::new();
        for n in 0..3 {
            let e = Event {
                number: n,
                utime: n,
                channel: "STATE".into(),
                data: vec![7; 50],
            };
            encode(&e, &mut bytes).unwrap();
        }
        let whole = bytes.len();
        let dir = Scratch::new();
        let path = dir.path().join("cut.lcmlog");
        for cut in [whole - 1, whole - 60, whole - 83 + 10] {
            std::fs::write(&path, &bytes[..cut]).unwrap();
            let (events, rest) = read_all(&path);
            assert_eq!(events.len(), 2, "cut at {cut}");
            assert_eq!(rest, cut - 2 * 83, "cut at {cut}");
        }
    }

    #[test]
    fn bytes_that_are_not_an_event_are_an_error_naming_the_offset() {
        let mut bytes = Vec::new();
        let e = Event {
            number: 0,
            utime: 0,
            channel: "A".into(),
            data: vec![1, 2, 3],
        };
        encode(&e, &mut bytes).unwrap();
        let first = bytes.len();
        bytes.extend_from_slice(&[0u8; 40]);
        let dir = Scratch::new();
        let path = dir.path().join("bad.lcmlog");
        std::fs::write(&path, &bytes).unwrap();
        let mut r = EventLogReader::open(&path).unwrap();
        assert!(r.next().unwrap().is_ok());
        let err = r.next().unwrap().unwrap_err().to_string();
        assert!(err.contains(&format!("byte {first}")), "{err}");
    }

    /// A full disk (`/dev/full`: every write fails with ENOSPC): `record` keeps returning at
    /// once and every record is counted as dropped.
    #[test]
    fn a_full_disk_drops_and_counts() {
        let log = EventLog::start(LogSettings {
            path: PathBuf::from("/dev/full"),
            max_file_bytes: u64::MAX,
            max_files: 0,
            queue: 4,
            queue_bytes: 0,
            flush_interval: Duration::from_millis(1),
            budget_bytes: 0,
            min_free_bytes: 0,
        })
        .unwrap();
        // 8 MiB of records through a 1 MiB buffer: the writes reach the device and fail.
        for i in 0..64 {
            log.record("DEPTH", i, &[0; 128 * 1024]);
        }
        let stats = log.stats();
        log.close();
        let (written, dropped) = (
            stats.written.load(Ordering::Relaxed),
            stats.dropped.load(Ordering::Relaxed),
        );
        // Nothing reached the device: every record is dropped, none counted as written
        // (those that sat in the buffer when it failed included).
        assert_eq!((written, dropped), (0, 64));
    }

    /// A record is 28 + 5 + 1000 bytes here: a budget of 10,000 bytes holds 9 of them; the
    /// rest are dropped and counted, and the file holds exactly the 9.
    #[test]
    fn a_run_past_its_budget_stops_logging_and_counts_the_rest() {
        let dir = Scratch::new();
        let log = EventLog::start(LogSettings {
            budget_bytes: 10_000,
            ..settings(dir.path(), u64::MAX)
        })
        .unwrap();
        for i in 0..50 {
            log.record("DEPTH", i, &[7; 1000]);
        }
        let stats = log.stats();
        log.close();
        let load = |a: &AtomicU64| a.load(Ordering::Relaxed);
        assert_eq!((load(&stats.written), load(&stats.dropped)), (9, 41));
        assert_eq!(load(&stats.bytes), 9 * 1033);
        let (events, truncated) = read_all(&dir.path().join("run.lcmlog"));
        assert_eq!((events.len(), truncated), (9, 0));
    }

    /// The reserve against the real file system of the scratch folder: one larger than any
    /// disk stops the log at the first record; a reserve of one byte writes everything.
    #[test]
    fn a_record_that_would_leave_less_than_the_reserve_free_is_not_written() {
        let dir = Scratch::new();
        assert!(free_bytes(dir.path()).is_some_and(|f| f > 0));
        for (reserve, written) in [(u64::MAX / 2, 0), (1, 20)] {
            let log = EventLog::start(LogSettings {
                min_free_bytes: reserve,
                ..settings(dir.path(), u64::MAX)
            })
            .unwrap();
            for i in 0..20 {
                log.record("DEPTH", i, &[1; 4096]);
            }
            let stats = log.stats();
            log.close();
            let load = |a: &AtomicU64| a.load(Ordering::Relaxed);
            assert_eq!(
                (load(&stats.written), load(&stats.dropped)),
                (written, 20 - written),
                "reserve {reserve}"
            );
        }
    }

    #[test]
    fn deferred_records_are_made_on_the_writer_thread_in_order() {
        let dir = Scratch::new();
        let log = EventLog::start(settings(dir.path(), 1 << 20)).unwrap();
        let caller = std::thread::current().id();
        log.record("A", 1, b"first");
        log.record_with("B", 2, 6, move || {
            assert_ne!(std::thread::current().id(), caller);
            Some(b"second".to_vec())
        });
        log.record_with("C", 3, 5, || None);
        log.record("D", 4, b"fourth");
        let stats = log.stats();
        log.close();
        let (events, _) = read_all(&dir.path().join("run.lcmlog"));
        let got: Vec<(&str, &[u8])> = events
            .iter()
            .map(|e| (e.channel.as_str(), e.data.as_slice()))
            .collect();
        assert_eq!(
            got,
            [("A", &b"first"[..]), ("B", b"second"), ("D", b"fourth")]
        );
        // The one that could not be made is counted, and nothing stays queued.
        assert_eq!(stats.dropped.load(Ordering::Relaxed), 1);
        assert_eq!(stats.queued_bytes.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn a_location_that_cannot_be_written_drops_and_counts_every_record() {
        let log = EventLog::start(settings(Path::new("/proc/no-such-dir"), 1 << 20)).unwrap();
        assert_eq!(log.path(), Path::new("/proc/no-such-dir/run.lcmlog"));
        for i in 0..5 {
            log.record("CH", i, b"data");
        }
        let stats = log.stats();
        log.close();
        assert_eq!(stats.written.load(Ordering::Relaxed), 0);
        assert_eq!(stats.dropped.load(Ordering::Relaxed), 5);
        assert_eq!(stats.files.load(Ordering::Relaxed), 0);
        // Closed: nothing more is recorded or counted, and closing again is harmless.
        log.record("CH", 6, b"data");
        log.close();
        assert_eq!(stats.dropped.load(Ordering::Relaxed), 5);
    }

    #[test]
    fn rotated_names_keep_the_extension_last() {
        let p = Path::new("/var/log/semgeonav/run.lcmlog");
        assert_eq!(rotated_path(p, 0), p);
        assert_eq!(
            rotated_path(p, 12),
            Path::new("/var/log/semgeonav/run.12.lcmlog")
        );
        assert_eq!(rotated_path(Path::new("x"), 1), Path::new("x.1"));
    }
}
