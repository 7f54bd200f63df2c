//! LCM: publishing through liblcm (the `lcm` crate); receiving through liblcm for `memq://`,
//! and through this crate's own reader of the wire protocol for `udpm://`
//! ([`super::udpm`]), so that no packet is discarded uncounted.

use std::io::{Read, Write};

/// An LCM payload passed through undecoded: fingerprint and body, exactly as on the wire.
///
/// The `lcm` crate decodes inside its callback and drops what fails; subscribing with
/// `RawBytes` hands every packet to our own decoder, so malformed ones are counted.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RawBytes(pub Vec<u8>);

impl lcm::Message for RawBytes {
    fn encode_with_hash(&self) -> std::io::Result<Vec<u8>> {
        Ok(self.0.clone())
    }

    fn decode_with_hash(buffer: &mut dyn Read) -> std::io::Result<Self> {
        let mut bytes = Vec::new();
        buffer.read_to_end(&mut bytes)?;
        Ok(Self(bytes))
    }

    fn encode(&self, buffer: &mut dyn Write) -> std::io::Result<()> {
        buffer.write_all(&self.0)
    }

    fn decode(buffer: &mut dyn Read) -> std::io::Result<Self> {
        Self::decode_with_hash(buffer)
    }

    fn size(&self) -> usize {
        self.0.len()
    }
}

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use thiserror::Error;

/// liblcm's provider when `LCM_DEFAULT_URL` is not set.
pub const LIBLCM_DEFAULT_URL: &str = "udpm://239.255.76.67:7667?ttl=0";

/// Environment variable liblcm reads its provider from.
pub const URL_ENV: &str = "LCM_DEFAULT_URL";

/// Makes liblcm use `url` as this process's provider (liblcm reads it from
/// [`URL_ENV`] when an instance is created).
///
/// # Safety
/// The caller must be the process's only thread: call it from `main` before any thread (the
/// bus, signal handling threads, loggers that spawn threads) is started, since changing the
/// environment while another thread reads it is undefined behaviour.
#[allow(unsafe_code)]
pub unsafe fn set_provider_url(url: &str) {
    if std::env::var(URL_ENV).ok().as_deref() == Some(url) {
        return;
    }
    // SAFETY: the caller guarantees no other thread exists (see the function's contract).
    unsafe { std::env::set_var(URL_ENV, url) };
}

/// How long the bus thread waits in liblcm before it looks at the outgoing queue again.
const POLL: Duration = Duration::from_millis(1);
/// How long the `udpm://` reader waits for a datagram before it looks at the stop flag.
const UDPM_POLL: Duration = Duration::from_millis(20);

/// Transport failures.
#[derive(Debug, Error)]
pub enum TransportError {
    /// liblcm could not create the provider.
    #[error("cannot open LCM provider {url}: {source}")]
    Open {
        /// The provider URL.
        url: String,
        /// liblcm's error.
        source: std::io::Error,
    },
    /// The requested URL is not the one liblcm will use.
    #[error(
        "LCM provider {wanted} requested but {URL_ENV} is {actual:?}; the process must set it \
         before starting any thread (see `set_provider_url`)"
    )]
    UrlMismatch {
        /// Requested.
        wanted: String,
        /// What liblcm would read.
        actual: Option<String>,
    },
    /// A channel name liblcm cannot take.
    #[error("invalid LCM channel name {0:?}")]
    Channel(String),
    /// The bus thread is gone.
    #[error("the LCM bus has stopped")]
    Closed,
    /// The bus thread failed.
    #[error("cannot start the LCM bus thread")]
    Thread(#[source] std::io::Error),
    /// The bus thread ended while starting.
    #[error("the LCM bus thread exited during start")]
    ThreadExited,
    /// The `udpm://` receive socket could not be opened.
    #[error(transparent)]
    Udpm(#[from] super::udpm::UdpmError),
}

/// Called in the bus thread for every packet on a subscribed channel, with the payload
/// (fingerprint + body) and the receive time.
pub type Handler = Box<dyn FnMut(&[u8], Instant) + Send>;

/// A channel and its handler.
pub struct Subscription {
    /// Channel name.
    pub channel: String,
    /// Called for every packet.
    pub handler: Handler,
}

impl Subscription {
    /// Subscribes `handler` to `channel`.
    pub fn new(
        channel: impl Into<String>,
        handler: impl FnMut(&[u8], Instant) + Send + 'static,
    ) -> Self {
        Self {
            channel: channel.into(),
            handler: Box::new(handler),
        }
    }
}

/// Counters of the bus.
#[derive(Debug, Default)]
pub struct BusStats {
    /// Packets published.
    pub published: AtomicU64,
    /// Publications liblcm refused.
    pub publish_errors: AtomicU64,
    /// Receive errors.
    pub receive_errors: AtomicU64,
    /// `udpm://`: datagrams that are not LCM packets.
    pub bad_packets: AtomicU64,
    /// `udpm://`: fragmented messages given up before all their fragments arrived.
    pub lost_messages: AtomicU64,
}

/// A publication: channel and payload.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Outgoing {
    /// Channel name.
    pub channel: String,
    /// Fingerprint + body.
    pub bytes: Vec<u8>,
}

thread_local! {
    /// This thread's publish-only liblcm instance (UDP providers).
    static DIRECT: std::cell::RefCell<Option<lcm::Lcm>> = const { std::cell::RefCell::new(None) };
}

/// Publishes payloads. Cheap to clone; `Send`.
///
/// With a UDP provider every publishing thread gets a publish-only liblcm instance of its
/// own (liblcm opens no receive socket until something subscribes), so a publication goes
/// out at once from the caller's thread. `memq://` delivers only within one instance, so
/// there publications are queued to the bus thread, which sends them within a millisecond.
#[derive(Clone)]
pub struct Publisher {
    tx: mpsc::Sender<Outgoing>,
    direct: bool,
    stats: Arc<BusStats>,
    tap: Option<Tap>,
}

/// Sees every publication of a [`Publisher`] (channel, payload) before it goes out: the
/// field log. It must not block.
pub type Tap = Arc<dyn Fn(&str, &[u8]) + Send + Sync>;

impl Publisher {
    /// A publisher that hands every publication to the returned receiver instead of liblcm
    /// (for driving the runtime in tests without a network).
    pub fn in_memory() -> (Self, mpsc::Receiver<Outgoing>) {
        let (tx, rx) = mpsc::channel();
        let publisher = Self {
            tx,
            direct: false,
            stats: Arc::default(),
            tap: None,
        };
        (publisher, rx)
    }

    /// The counters of the bus this publisher belongs to.
    pub fn stats(&self) -> Arc<BusStats> {
        Arc::clone(&self.stats)
    }

    /// The same publisher, with `tap` seeing every publication first.
    pub fn tapped(&self, tap: Tap) -> Self {
        Self {
            tap: Some(tap),
            ..self.clone()
        }
    }

    /// Publishes `bytes` (fingerprint + body) on `channel`.
    pub fn publish(&self, channel: &str, bytes: Vec<u8>) -> Result<(), TransportError> {
        if let Some(tap) = &self.tap {
            tap(channel, &bytes);
        }
        if !self.direct {
            return self
                .tx
                .send(Outgoing {
                    channel: channel.to_owned(),
                    bytes,
                })
                .map_err(|_| TransportError::Closed);
        }
        DIRECT.with(|cell| {
            let mut slot = cell.borrow_mut();
            if slot.is_none() {
                let l = lcm::Lcm::new().map_err(|source| TransportError::Open {
                    url: effective_url().unwrap_or_else(|| LIBLCM_DEFAULT_URL.to_owned()),
                    source,
                })?;
                *slot = Some(l);
            }
            let Some(l) = slot.as_mut() else {
                return Err(TransportError::Closed);
            };
            match l.publish(channel, &RawBytes(bytes)) {
                Ok(()) => {
                    self.stats.published.fetch_add(1, Ordering::Relaxed);
                    Ok(())
                }
                Err(_) => {
                    // A refused datagram (full socket buffer) is counted, not fatal: the
                    // next command follows within one period.
                    self.stats.publish_errors.fetch_add(1, Ordering::Relaxed);
                    Ok(())
                }
            }
        })
    }
}

/// The provider URL liblcm will use in this process.
pub fn effective_url() -> Option<String> {
    std::env::var(URL_ENV).ok()
}

/// One liblcm instance owned by one thread (liblcm handles are not thread-safe, and the
/// `memq://` provider delivers only within one instance): it dispatches received packets to
/// the subscriptions' handlers and publishes what the [`Publisher`]s queue.
pub struct LcmBus {
    publisher: Publisher,
    stop: Arc<AtomicBool>,
    stats: Arc<BusStats>,
    thread: Option<JoinHandle<()>>,
}

impl LcmBus {
    /// Opens the provider and starts the bus thread. With `url`, liblcm must be going to use
    /// exactly it (`LCM_DEFAULT_URL`, set by the process before it started threads); with
    /// `None`, whatever the environment says.
    pub fn start(
        url: Option<&str>,
        subscriptions: Vec<Subscription>,
    ) -> Result<Self, TransportError> {
        Self::start_with_priority(url, subscriptions, 0)
    }

    /// [`Self::start`] with the bus thread at `realtime_priority` (see
    /// [`crate::process::realtime`]; 0: normal priority): `run`'s bus, which carries depth, state and
    /// the operator's stops.
    pub fn start_with_priority(
        url: Option<&str>,
        subscriptions: Vec<Subscription>,
        realtime_priority: u8,
    ) -> Result<Self, TransportError> {
        let actual = effective_url();
        if let Some(wanted) = url
            && actual.as_deref() != Some(wanted)
        {
            return Err(TransportError::UrlMismatch {
                wanted: wanted.to_owned(),
                actual,
            });
        }
        for s in &subscriptions {
            if s.channel.is_empty() || s.channel.contains('\0') {
                return Err(TransportError::Channel(s.channel.clone()));
            }
        }
        let shown_url = actual.unwrap_or_else(|| LIBLCM_DEFAULT_URL.to_owned());
        let thread_url = shown_url.clone();
        let (tx, rx) = mpsc::channel::<Outgoing>();
        let (ready_tx, ready_rx) = mpsc::sync_channel::<Result<(), TransportError>>(1);
        let stop = Arc::new(AtomicBool::new(false));
        let stats = Arc::new(BusStats::default());
        let thread = {
            let stop = Arc::clone(&stop);
            let stats = Arc::clone(&stats);
            std::thread::Builder::new()
                .name("lcm-bus".into())
                .spawn(move || {
                    crate::process::realtime::promote("LCM bus", realtime_priority);
                    if thread_url.starts_with("udpm://") {
                        let socket = match super::udpm::open(&thread_url, UDPM_POLL) {
                            Ok(s) => s,
                            Err(e) => {
                                let _ = ready_tx.send(Err(TransportError::Udpm(e)));
                                return;
                            }
                        };
                        let _ = ready_tx.send(Ok(()));
                        udpm_loop(&socket, subscriptions, &stop, &stats);
                        return;
                    }
                    let mut lcm = match lcm::Lcm::new() {
                        Ok(l) => l,
                        Err(source) => {
                            let _ = ready_tx.send(Err(TransportError::Open {
                                url: thread_url,
                                source,
                            }));
                            return;
                        }
                    };
                    for mut s in subscriptions {
                        lcm.subscribe(&s.channel, move |m: RawBytes| {
                            (s.handler)(&m.0, Instant::now())
                        });
                    }
                    let _ = ready_tx.send(Ok(()));
                    bus_loop(&mut lcm, &rx, &stop, &stats);
                })
                .map_err(TransportError::Thread)?
        };
        match ready_rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                let _ = thread.join();
                return Err(e);
            }
            Err(_) => {
                let _ = thread.join();
                return Err(TransportError::ThreadExited);
            }
        }
        let direct = shown_url.starts_with("udpm://");
        Ok(Self {
            publisher: Publisher {
                tx,
                direct,
                stats: Arc::clone(&stats),
                tap: None,
            },
            stop,
            stats,
            thread: Some(thread),
        })
    }

    /// A publisher for this bus.
    pub fn publisher(&self) -> Publisher {
        self.publisher.clone()
    }

    /// The bus counters.
    pub fn stats(&self) -> Arc<BusStats> {
        Arc::clone(&self.stats)
    }

    /// Publishes what is queued, then stops the thread.
    pub fn shutdown(mut self) {
        self.stop_thread();
    }

    fn stop_thread(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for LcmBus {
    fn drop(&mut self) {
        self.stop_thread();
    }
}

/// The `udpm://` bus thread: reads datagrams, reassembles fragments, hands each message on a
/// subscribed channel to its handler and counts what is not an LCM packet. (With `udpm://`
/// every [`Publisher`] publishes from its own thread: nothing is queued to this one.)
fn udpm_loop(
    socket: &std::net::UdpSocket,
    subscriptions: Vec<Subscription>,
    stop: &AtomicBool,
    stats: &BusStats,
) {
    use super::udpm::{Outcome, Reassembler};
    let mut handlers: std::collections::HashMap<String, Handler> = subscriptions
        .into_iter()
        .map(|s| (s.channel, s.handler))
        .collect();
    let mut reassembler = Reassembler::default();
    // The largest UDP datagram.
    let mut buf = vec![0u8; 65_536];
    while !stop.load(Ordering::SeqCst) {
        match socket.recv_from(&mut buf) {
            Ok((n, from)) => match reassembler.push(from, &buf[..n], &stats.lost_messages) {
                Outcome::Message(channel, payload) => {
                    if let Some(h) = handlers.get_mut(channel.as_ref()) {
                        h(&payload, Instant::now());
                    }
                }
                Outcome::Pending => {}
                Outcome::Bad => {
                    stats.bad_packets.fetch_add(1, Ordering::Relaxed);
                }
            },
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock
                        | std::io::ErrorKind::TimedOut
                        | std::io::ErrorKind::Interrupted
                ) => {}
            Err(_) => {
                stats.receive_errors.fetch_add(1, Ordering::Relaxed);
                std::thread::sleep(UDPM_POLL);
            }
        }
    }
}

fn bus_loop(
    lcm: &mut lcm::Lcm,
    rx: &mpsc::Receiver<Outgoing>,
    stop: &AtomicBool,
    stats: &BusStats,
) {
    loop {
        let stopping = stop.load(Ordering::SeqCst);
        while let Ok(out) = rx.try_recv() {
            match lcm.publish(&out.channel, &RawBytes(out.bytes)) {
                Ok(()) => stats.published.fetch_add(1, Ordering::Relaxed),
                Err(_) => stats.publish_errors.fetch_add(1, Ordering::Relaxed),
            };
        }
        if stopping {
            return;
        }
        if let Err(e) = lcm.handle_timeout(POLL) {
            // The crate reports a timeout as an error with this text.
            if e.to_string() != "LCM Timeout" {
                stats.receive_errors.fetch_add(1, Ordering::Relaxed);
                std::thread::sleep(POLL);
            }
        }
    }
}
