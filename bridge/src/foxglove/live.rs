//! `[foxglove]`: a live Foxglove WebSocket server on the bridge (the Foxglove SDK's server,
//! `foxglove.sdk.v1`), showing a run as it happens in the topics and schemas of
//! `semgeonav-bridge export --mcap` ([`crate::foxglove::topics`]): the camera images, the
//! obstacle set P_t, the candidate, refined and selected trajectories, `odom` -> `base_link`, and the
//! plottable telemetry and commands.
//!
//! The bridge's threads hand their messages over as they pass (the inputs as received, the
//! outputs as published, what comes from ROS 2 or the Go2 as the LCM message it stands for)
//! through [`LiveView::record`] and its kin, which never wait: a full queue drops and counts
//! ([`LiveView::dropped`]), and each camera's images are thinned to
//! `foxglove.image_hz` before they are copied. One thread converts them and gives them to
//! the server, whose tokio runtime has one worker thread; clients that subscribe get them.
//! A topic is advertised with its first message; after that, messages whose topics no client
//! subscribes to are neither copied nor converted (the conversion thread looks at the
//! subscriptions at least every [`WATCH_EVERY`]).
//! The server listens on `foxglove.host` (loopback unless configured otherwise): operators
//! reach it through an SSH tunnel.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicI64, AtomicU8, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::thread::JoinHandle;
use std::time::Duration;

use foxglove::{Context, PartialMetadata, RawChannel, WebSocketServer, WebSocketServerHandle};
use semgeonav_core::geometry::DepthFrame;

use crate::config::{Channels, FoxgloveConfig};
use crate::foxglove::topics::{self, EncodeError, Kind, TopicSink};
use crate::msgs;

/// How often the conversion thread looks at which topics clients subscribe to, at least.
pub const WATCH_EVERY: Duration = Duration::from_millis(200);

/// What a message kind's topics are to clients: not yet advertised (its next message is
/// sent, to advertise them), advertised and watched by nobody, watched.
const UNADVERTISED: u8 = 0;
const UNWATCHED: u8 = 1;
const WATCHED: u8 = 2;

/// The kinds, in [`kind_index`] order.
const KINDS: [Kind; 5] = [
    Kind::Depth,
    Kind::Rgb,
    Kind::State,
    Kind::Command,
    Kind::Telemetry,
];

fn kind_index(kind: Kind) -> usize {
    match kind {
        Kind::Depth => 0,
        Kind::Rgb => 1,
        Kind::State => 2,
        Kind::Command => 3,
        Kind::Telemetry => 4,
    }
}

/// Failures to start the server.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// Its runtime or thread could not start.
    #[error("cannot start the Foxglove server's threads")]
    Thread(#[source] std::io::Error),
    /// It could not listen (an address not on this computer, a port in use).
    #[error("cannot listen on {host}:{port}")]
    Listen {
        /// `foxglove.host`.
        host: String,
        /// `foxglove.port`.
        port: u16,
        /// Why.
        #[source]
        source: foxglove::FoxgloveError,
    },
}

/// A message on its way to the server.
enum Item {
    /// The bytes of an LCM message of an exported channel, and its time (µs).
    Lcm(Kind, i64, Vec<u8>),
    /// A depth frame from elsewhere (ROS 2) and its capture time.
    Depth(Box<DepthFrame>, i64),
    /// A colour frame from elsewhere (ROS 2, the Go2), as its LCM message.
    Rgb(Arc<msgs::RgbImage>, i64),
    /// Odometry from elsewhere, as its LCM message.
    State(msgs::RobotState, i64),
    /// The end.
    Stop,
}

/// The running server.
pub struct LiveView {
    tx: SyncSender<Item>,
    kinds: HashMap<String, Kind>,
    /// The last message sent per kind, µs (kept for the cameras, whose images are thinned).
    last_image: [AtomicI64; 5],
    image_every_us: i64,
    /// Per kind: [`UNADVERTISED`], [`UNWATCHED`] or [`WATCHED`] (the conversion thread's).
    watch: Arc<[AtomicU8; 5]>,
    dropped: AtomicU64,
    port: u16,
    thread: std::sync::Mutex<Option<JoinHandle<()>>>,
    server: std::sync::Mutex<Option<WebSocketServerHandle>>,
    runtime: std::sync::Mutex<Option<tokio::runtime::Runtime>>,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView")
            .field("port", &self.port)
            .field("dropped", &self.dropped.load(Ordering::Relaxed))
            .finish_non_exhaustive()
    }
}

impl LiveView {
    /// Starts the server of `cfg`, for the LCM channels `channels`.
    ///
    /// # Errors
    /// [`LiveError::Listen`] where it cannot listen; [`LiveError::Thread`].
    pub fn start(cfg: &FoxgloveConfig, channels: &Channels) -> Result<Self, LiveError> {
        let runtime = tokio::runtime::Builder::new_multi_thread()
            .worker_threads(1)
            .thread_name("foxglove")
            .enable_all()
            .build()
            .map_err(LiveError::Thread)?;
        let ctx = Context::new();
        let server = WebSocketServer::new()
            .name(format!("semgeonav-bridge {}", env!("CARGO_PKG_VERSION")))
            .context(&ctx)
            .tokio_runtime(runtime.handle())
            .bind(cfg.host.clone(), cfg.port)
            .start_blocking()
            .map_err(|source| LiveError::Listen {
                host: cfg.host.clone(),
                port: cfg.port,
                source,
            })?;
        let port = server.port();
        let (tx, rx) = mpsc::sync_channel(cfg.queue);
        let watch: Arc<[AtomicU8; 5]> =
            Arc::new(std::array::from_fn(|_| AtomicU8::new(UNADVERTISED)));
        let thread = {
            let watch = Arc::clone(&watch);
            std::thread::Builder::new()
                .name("foxglove-conv".into())
                .spawn(move || convert_loop(&rx, &mut LiveSink::new(ctx), &watch))
                .map_err(LiveError::Thread)?
        };
        tracing::info!(
            "Foxglove live view on ws://{}:{port} (Foxglove: Open connection, Foxglove WebSocket)",
            cfg.host
        );
        let image_every_us = if cfg.image_hz > 0.0 {
            (1e6 / cfg.image_hz) as i64
        } else {
            0
        };
        Ok(Self {
            tx,
            kinds: topics::kinds(channels),
            last_image: std::array::from_fn(|_| AtomicI64::new(i64::MIN)),
            image_every_us,
            watch,
            dropped: AtomicU64::new(0),
            port,
            thread: std::sync::Mutex::new(Some(thread)),
            server: std::sync::Mutex::new(Some(server)),
            runtime: std::sync::Mutex::new(Some(runtime)),
        })
    }

    /// The port it listens on.
    pub fn port(&self) -> u16 {
        self.port
    }

    /// Messages dropped because the server's thread was behind.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Whether a message of `kind` at `utime` goes out: every one but the cameras' images,
    /// of which at most one per `foxglove.image_hz` period per camera.
    fn image_due(&self, kind: Kind, utime: i64) -> bool {
        if !matches!(kind, Kind::Depth | Kind::Rgb) {
            return true;
        }
        let last = &self.last_image[kind_index(kind)];
        let before = last.load(Ordering::Relaxed);
        if before != i64::MIN && utime.saturating_sub(before) < self.image_every_us {
            return false;
        }
        last.compare_exchange(before, utime, Ordering::Relaxed, Ordering::Relaxed)
            .is_ok()
    }

    /// Whether messages of `kind` are wanted now: not when their topics are advertised and
    /// no client subscribes to them.
    fn wanted(&self, kind: Kind) -> bool {
        self.watch[kind_index(kind)].load(Ordering::Relaxed) != UNWATCHED
    }

    fn send(&self, item: Item) {
        if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) = self.tx.try_send(item) {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// An LCM message on `channel` as it passed at `utime` (µs): an input as received or an
    /// output as published. Channels the view does not show are ignored.
    pub fn record(&self, channel: &str, utime: i64, bytes: &[u8]) {
        let Some(&kind) = self.kinds.get(channel) else {
            return;
        };
        if self.wanted(kind) && self.image_due(kind, utime) {
            self.send(Item::Lcm(kind, utime, bytes.to_vec()));
        }
    }

    /// A depth frame that came from elsewhere (ROS 2), captured at `utime`.
    pub(crate) fn depth(&self, frame: &DepthFrame, utime: i64) {
        if self.wanted(Kind::Depth)
            && self.image_due(Kind::Depth, crate::process::clock::utime_now())
        {
            self.send(Item::Depth(Box::new(frame.clone()), utime));
        }
    }

    /// A colour frame that came from elsewhere (ROS 2, the Go2's video service).
    pub(crate) fn rgb(&self, msg: &Arc<msgs::RgbImage>) {
        let now = crate::process::clock::utime_now();
        if self.wanted(Kind::Rgb) && self.image_due(Kind::Rgb, now) {
            self.send(Item::Rgb(Arc::clone(msg), now));
        }
    }

    /// Odometry that came from elsewhere (ROS 2, the Go2's SportModeState).
    pub(crate) fn state(&self, msg: &msgs::RobotState) {
        if !self.wanted(Kind::State) {
            return;
        }
        self.send(Item::State(msg.clone(), crate::process::clock::utime_now()));
    }

    /// Stops the server and its thread (also on drop).
    pub fn stop(&self) {
        let _ = self.tx.send(Item::Stop);
        if let Some(t) = crate::process::sync::lock(&self.thread).take() {
            let _ = t.join();
        }
        if let Some(server) = crate::process::sync::lock(&self.server).take() {
            server.stop().wait_blocking();
        }
        if let Some(rt) = crate::process::sync::lock(&self.runtime).take() {
            rt.shutdown_background();
        }
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        self.stop();
    }
}

/// The server's side: one raw channel per topic, advertised on its first message.
struct LiveSink {
    ctx: Arc<Context>,
    channels: HashMap<&'static str, Arc<RawChannel>>,
    failed: bool,
}

impl LiveSink {
    fn new(ctx: Arc<Context>) -> Self {
        Self {
            ctx,
            channels: HashMap::new(),
            failed: false,
        }
    }

    /// What a message of `kind` becomes to clients: [`UNADVERTISED`] (none of its topics
    /// advertised yet), [`WATCHED`] (a client subscribes to one of them) or [`UNWATCHED`].
    fn state(&self, kind: Kind) -> u8 {
        let mut advertised = false;
        for topic in topics_of(kind) {
            if let Some(c) = self.channels.get(topic) {
                if c.has_sinks() {
                    return WATCHED;
                }
                advertised = true;
            }
        }
        if advertised { UNWATCHED } else { UNADVERTISED }
    }
}

/// The topics a message of `kind` becomes.
fn topics_of(kind: Kind) -> &'static [&'static str] {
    match kind {
        Kind::Depth => &[topics::DEPTH_TOPIC],
        Kind::Rgb => &[topics::RGB_TOPIC, topics::RGB_JPEG_TOPIC],
        Kind::State => &[topics::TF_TOPIC],
        Kind::Command => &[topics::COMMAND_TOPIC],
        Kind::Telemetry => &[
            topics::OBSTACLES_TOPIC,
            topics::CANDIDATES_TOPIC,
            topics::REFINED_TOPIC,
            topics::SELECTED_TOPIC,
            topics::TELEMETRY_TOPIC,
        ],
    }
}

impl TopicSink for LiveSink {
    type Error = EncodeError;

    fn write(
        &mut self,
        topic: &'static str,
        schema: &foxglove::Schema,
        message_encoding: &str,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), EncodeError> {
        let channel = match self.channels.get(topic) {
            Some(c) => Arc::clone(c),
            None => {
                let built = self
                    .ctx
                    .channel_builder(topic)
                    .message_encoding(message_encoding)
                    .schema(schema.clone())
                    .build_raw();
                match built {
                    Ok(c) => {
                        self.channels.insert(topic, Arc::clone(&c));
                        c
                    }
                    Err(e) => {
                        if !self.failed {
                            self.failed = true;
                            tracing::error!("Foxglove live view: cannot add {topic}: {e}");
                        }
                        return Ok(());
                    }
                }
            }
        };
        channel.log_with_meta(
            data,
            PartialMetadata {
                log_time: Some(log_time),
            },
        );
        Ok(())
    }
}

/// Converts what comes until [`Item::Stop`] (or every sender is gone), and keeps `watch`
/// (what clients subscribe to) up to date.
fn convert_loop(rx: &Receiver<Item>, sink: &mut LiveSink, watch: &[AtomicU8; 5]) {
    // Said once per kind: the same message type fails the same way every time.
    let mut warned = [false; 5];
    let mut looked = std::time::Instant::now();
    loop {
        if looked.elapsed() >= WATCH_EVERY {
            looked = std::time::Instant::now();
            for kind in KINDS {
                watch[kind_index(kind)].store(sink.state(kind), Ordering::Relaxed);
            }
        }
        let item = match rx.recv_timeout(WATCH_EVERY) {
            Ok(item) => item,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let kind = match &item {
            Item::Stop => break,
            Item::Lcm(kind, ..) => *kind,
            Item::Depth(..) => Kind::Depth,
            Item::Rgb(..) => Kind::Rgb,
            Item::State(..) => Kind::State,
        };
        if sink.state(kind) == UNWATCHED {
            continue;
        }
        let result = match item {
            Item::Stop => break,
            Item::Lcm(kind, utime, bytes) => {
                topics::convert(sink, kind, &bytes, topics::utime_ns(utime))
            }
            Item::Depth(frame, utime) => {
                let m = crate::convert::depth_message(&frame, utime, 0);
                topics::write_depth(sink, m, topics::utime_ns(utime))
            }
            Item::Rgb(msg, utime) => {
                topics::write_rgb(sink, (*msg).clone(), topics::utime_ns(utime))
            }
            Item::State(msg, utime) => topics::write_state(sink, &msg, topics::utime_ns(utime)),
        };
        let why = match result {
            Ok(None) => continue,
            Ok(Some(why)) => why,
            Err(e) => semgeonav_core::error::chain(&e),
        };
        if !warned[kind_index(kind)] {
            warned[kind_index(kind)] = true;
            tracing::warn!("Foxglove live view: a message was not shown: {why}");
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    fn cfg(port: u16) -> FoxgloveConfig {
        FoxgloveConfig {
            enabled: true,
            port,
            ..FoxgloveConfig::default()
        }
    }

    #[test]
    fn a_port_in_use_is_a_clear_error_and_images_are_thinned() {
        let live = LiveView::start(&cfg(0), &Channels::default()).unwrap();
        let port = live.port();
        assert_ne!(port, 0);
        let e = LiveView::start(&cfg(port), &Channels::default()).unwrap_err();
        let text = semgeonav_core::error::chain(&e);
        assert!(
            text.contains(&format!("cannot listen on 127.0.0.1:{port}")),
            "{text}"
        );
        // 5 Hz: one image per 200 ms per camera, the cameras apart.
        assert!(live.image_due(Kind::Depth, 1_000_000));
        assert!(!live.image_due(Kind::Depth, 1_199_999));
        assert!(live.image_due(Kind::Rgb, 1_100_000));
        assert!(live.image_due(Kind::Depth, 1_200_000));
        assert!(!live.image_due(Kind::Rgb, 1_250_000));
        // Only the cameras are thinned.
        assert!(live.image_due(Kind::Telemetry, 1_250_000));
        assert!(live.image_due(Kind::Telemetry, 1_250_001));
        live.stop();
        // Stopped: what comes now is dropped and counted, nothing waits.
        live.record(&Channels::default().telemetry, 1, &[1, 2, 3]);
        assert_eq!(live.dropped(), 1);
    }
}
