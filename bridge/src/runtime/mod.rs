//! The bridge's runtime: a geometric safety loop on every depth frame and a semantic loop on
//! the latest RGB frame, joined by bounded queues, with the safety monitor in front of every
//! command.
//!
//! | module | concern |
//! |---|---|
//! | [`event`] | what the loops hand each other: `Event` (depth frames and every other `Input`), `CandidateSet`, the operator's `Goal` |
//! | [`inputs`] | the LCM bus handlers (size limits, decoding, malformed counters), stream accounting, the state shared between the threads; `inputs::ros2`: the streams `[inputs]` takes from ROS 2, a reader thread per stream; `inputs::go2_video`: the Go2's front camera through its video service, as the RGB stream |
//! | [`semantic`] | the semantic loop: the candidate source at `semantic.rate_hz` on the latest RGB frame |
//! | [`geometric`] | the geometric loop: safety monitor, planner, command re-sends, deadlines, exit stops |
//! | [`telemetry`] | the loop's state as `telemetry_t` |
//! | [`link`] | the [`RobotLink`] of `[robot] link`: `velocity_command_t` only, `rc_command_lcmt`, the Go2 over DDS (sequenced by `link::go2_sequencer`), or ROS 2 twists |
//! | [`journal`] | the field log's record of every loop step, input and output |
//! | [`replay`] | a field log through the same geometric loop on its recorded clock |
//! | [`recompute`] | candidates recomputed by a model on a log's observations |
//!
//! Replay and recompute stay here rather than in [`crate::fieldlog`]: they drive the loop's
//! private state (`geometric::Geometric`, the journal's records) step by step, which no other
//! module may reach. May import every other module of the crate but [`crate::foxglove::mcap`]
//! and the binaries' commands.
//!
//! Threads: the LCM bus thread ([`crate::transport::lcm::LcmBus`]) runs the handlers; the
//! semantic loop and (with `link = "go2"`) the Go2 link have a thread each; the geometric
//! loop runs on the caller's thread in [`Runtime::run`]. Depth frames, odometry, operator
//! input and goal changes reach the geometric loop through its queue (bounded,
//! [`QUEUE`]); the latest RGB frame, pose and goal image wait in single slots.
//!
//! Time: every loop reads one [`Clock`] that the caller injects ([`Runtime::with_clock`];
//! [`Runtime::new`] uses the system clock). The unit tests drive the loops step by step on a
//! [`crate::process::clock::ManualClock`] and assert exact deadlines without sleeping.
//!
//! On shutdown (the flag given to [`Runtime::run`], set by SIGINT / SIGTERM) the loop sends
//! `runtime.exit_stop_repeats` explicit stop commands and a last telemetry message.

mod event;
mod geometric;
mod inputs;
mod journal;
mod link;
mod recompute;
mod replay;
mod semantic;
mod telemetry;

#[cfg(test)]
mod tests;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::time::Instant;

use semgeonav_core::control::Command;
use semgeonav_core::planner::Planner;
use semgeonav_core::semantic::source::CandidateSource;
use serde::Serialize;
use thiserror::Error;

pub use inputs::{LINK_STREAM, Stream};
pub use journal::{EventError, LOG_STREAM};
pub use link::{Commanded, Go2Link, LcmCommandLink, RcCommandLink, RobotLink, Ros2TwistLink};
pub use recompute::{RecomputeError, RecomputeReport};
pub use replay::{FrameDiff, ReplayError, ReplayOptions, ReplayReport, replay};
pub use semantic::RGB_MAX_AGE_S;

use crate::config::BridgeConfig;
use crate::fieldlog::file::{EventLog, LogSettings};
use crate::msgs::{self, LcmMessage};
use crate::process::clock::{Clock, SystemClock, TapeClock};
use crate::safety::auth::{OperatorKey, Verifier};
use crate::transport::estop;
use crate::transport::lcm::{Publisher, Subscription, TransportError};
use event::Event;
use geometric::Geometric;
use inputs::Shared;
use semantic::SemanticLoop;

/// Depth of the geometric loop's queue.
pub const QUEUE: usize = 64;
/// Stops listed in the run summary (all are counted).
pub const STOPS_KEPT: usize = 32;
/// Records the field log's queue holds at most (its size in bytes is `log.queue_mb`).
const LOG_QUEUE: usize = 8192;

/// Runtime failures. When [`Runtime::run`] returns one, it has already tried to send the
/// exit stops.
#[derive(Debug, Error)]
pub enum RuntimeError {
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// A message could not be encoded.
    #[error("cannot encode the {what}")]
    Encode {
        /// Which message.
        what: &'static str,
        /// Why.
        #[source]
        source: msgs::CodecError,
    },
    /// The planner configuration was rejected.
    #[error("planner")]
    Planner(#[from] semgeonav_core::Error),
    /// A thread could not be started.
    #[error("cannot start a thread")]
    Thread(#[source] std::io::Error),
    /// The Go2 link's configuration (for example a network that is not on this computer).
    #[error(transparent)]
    Go2(#[from] crate::transport::go2::Go2Error),
    /// A ROS 2 input or link could not be set up.
    #[error(transparent)]
    Ros2(#[from] crate::transport::ros2::node::Ros2Error),
    /// The live Foxglove view (`[foxglove]`) could not start.
    #[error("the live Foxglove view ([foxglove])")]
    Live(#[from] crate::foxglove::live::LiveError),
}

/// What a run did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct RunSummary {
    /// Depth frames received.
    pub depth_frames: u64,
    /// Depth frames skipped because a newer one was already queued.
    pub depth_skipped: u64,
    /// Frames the planner planned on.
    pub frames_planned: u64,
    /// Planner errors.
    pub planner_errors: u64,
    /// Velocity commands published.
    pub commands: u64,
    /// Times the robot was stopped after running.
    pub stop_count: u64,
    /// The reasons of the first [`STOPS_KEPT`] of them.
    pub stops: Vec<String>,
    /// Whether the robot link ever delivered a command (or could not know: LCM).
    pub link_delivered: bool,
    /// The robot link's last state and what it saw ("not delivering: no sport service reads
    /// ...").
    pub link: String,
    /// Depth frame received -> command queued, milliseconds: median.
    pub latency_p50_ms: f64,
    /// The same, 99th percentile.
    pub latency_p99_ms: f64,
    /// Good packets per stream (depth, rgb, state, candidates, goal, operator).
    pub received: [u64; 6],
    /// Malformed packets per stream (depth, rgb, state, candidates, goal, operator).
    pub malformed: [u64; 6],
    /// Well-formed packets refused per stream (calibration mismatch, unsigned or replayed
    /// START or goal).
    pub refused: [u64; 6],
    /// Messages dropped because a queue was full, or a newer goal packet took the place of one
    /// not yet looked at.
    pub dropped: u64,
    /// Datagrams the kernel dropped on this process's sockets (a full receive buffer), as of
    /// the last telemetry message.
    pub kernel_dropped: u64,
    /// Datagrams the bus read that were not LCM packets.
    pub bus_bad_packets: u64,
    /// Fragmented messages the bus gave up before all their fragments arrived.
    pub bus_lost_messages: u64,
    /// Semantic cycles.
    pub semantic_cycles: u64,
    /// Mean semantic cycle, milliseconds.
    pub semantic_mean_ms: f64,
    /// The field log, when one was kept.
    pub log: Option<LogSummary>,
    /// The live Foxglove view, when it ran.
    pub foxglove: Option<LiveSummary>,
}

/// What passes a tap (an input as received, an output as published) goes to the field log
/// and the live view, stamped with `clock`'s wall time.
fn tap(
    log: &Option<Arc<EventLog>>,
    live: &Option<Arc<crate::foxglove::live::LiveView>>,
    clock: &Arc<dyn Clock>,
) -> impl Fn(&str, &[u8]) + Send + Sync + 'static {
    let (log, live, clock) = (log.clone(), live.clone(), Arc::clone(clock));
    move |channel: &str, bytes: &[u8]| {
        let utime = clock.utime();
        if let Some(log) = &log {
            log.record(channel, utime, bytes);
        }
        if let Some(live) = &live {
            live.record(channel, utime, bytes);
        }
    }
}

/// What the live Foxglove view did.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LiveSummary {
    /// The port it listened on.
    pub port: u16,
    /// Messages dropped because its thread was behind.
    pub dropped: u64,
}

/// What the field log wrote.
#[derive(Debug, Clone, Default, Serialize)]
pub struct LogSummary {
    /// The first file (rotated files are `NAME.1.lcmlog`, ...).
    pub path: std::path::PathBuf,
    /// Files begun.
    pub files: u64,
    /// Records written.
    pub written: u64,
    /// Records dropped (a full queue, a disk that is full or not writable).
    pub dropped: u64,
    /// Bytes written.
    pub bytes: u64,
}

impl LogSummary {
    fn of(log: &EventLog) -> Self {
        let s = log.stats();
        Self {
            path: log.path().to_owned(),
            files: s.files.load(Ordering::Relaxed),
            written: s.written.load(Ordering::Relaxed),
            dropped: s.dropped.load(Ordering::Relaxed),
            bytes: s.bytes.load(Ordering::Relaxed),
        }
    }
}

/// A telemetry observer.
pub type TelemetryHook = Box<dyn FnMut(&msgs::Telemetry) + Send>;

/// Hooks the binary attaches to the geometric loop.
#[derive(Default)]
pub struct Hooks {
    /// Called once the loops run (service readiness).
    pub on_ready: Option<Box<dyn FnMut() + Send>>,
    /// Called on every loop wake-up (service watchdog).
    pub on_tick: Option<Box<dyn FnMut() + Send>>,
    /// Called with every telemetry message published.
    pub on_telemetry: Option<TelemetryHook>,
}

/// The runtime before it runs: configuration, candidate source, clock and the inputs' state.
pub struct Runtime {
    cfg: BridgeConfig,
    source: Box<dyn CandidateSource + Send>,
    shared: Arc<Shared>,
    tx: SyncSender<Event>,
    rx: Receiver<Event>,
    clock: Arc<dyn Clock>,
    epoch: Instant,
    log: Option<Arc<EventLog>>,
    live: Option<Arc<crate::foxglove::live::LiveView>>,
}

/// The loops of a runtime, built but not running: what [`Runtime::run`] starts threads for,
/// and what unit tests step by hand.
struct Loops {
    geometric: Geometric,
    semantic: SemanticLoop,
    /// The threads of the streams that come from ROS 2.
    ros2: Option<inputs::ros2::Ros2Inputs>,
    /// The Go2 video thread (`[inputs] rgb = "go2"`).
    video: Option<inputs::go2_video::Go2VideoInput>,
}

impl Runtime {
    /// A runtime for `cfg` with candidates from `source`, on the system clock, obeying STARTs
    /// and goals signed with `key` ([`crate::safety::auth`]). A source that needs RGB waits for a goal
    /// image.
    pub fn new(
        cfg: BridgeConfig,
        source: Box<dyn CandidateSource + Send>,
        key: OperatorKey,
    ) -> Result<Self, RuntimeError> {
        Self::with_clock(cfg, source, key, Arc::new(SystemClock))
    }

    /// A runtime whose loops read time from `clock`.
    pub fn with_clock(
        cfg: BridgeConfig,
        source: Box<dyn CandidateSource + Send>,
        key: OperatorKey,
        clock: Arc<dyn Clock>,
    ) -> Result<Self, RuntimeError> {
        Planner::new(cfg.planner.clone())?;
        let (tx, rx) = mpsc::sync_channel(QUEUE);
        let epoch = clock.now();
        let started = clock.utime();
        // Nothing signed before this runtime started is obeyed (a recording replayed after a
        // restart).
        let verifier = Verifier::new(key, cfg.operator.max_skew_s).not_before(started);
        // Before the field log: a server that cannot listen (a port in use, a restart loop)
        // must not cost an old run's log to `log.max_runs`.
        let live = if cfg.foxglove.enabled {
            Some(Arc::new(crate::foxglove::live::LiveView::start(
                &cfg.foxglove,
                &cfg.lcm.channels,
            )?))
        } else {
            None
        };
        let log = if cfg.log.enabled {
            let l = &cfg.log;
            for f in l.prune_runs() {
                tracing::info!("field log: removed {} (log.max_runs)", f.display());
            }
            let log = EventLog::start(LogSettings {
                path: l.path_at(started),
                max_file_bytes: l.max_file_mb.saturating_mul(1 << 20),
                max_files: l.max_files,
                queue: LOG_QUEUE,
                queue_bytes: l.queue_mb.saturating_mul(1 << 20),
                flush_interval: std::time::Duration::from_secs_f64(l.flush_s),
                budget_bytes: l.max_run_mb.saturating_mul(1 << 20),
                min_free_bytes: l.min_free_mb.saturating_mul(1 << 20),
            })
            .map_err(|e| RuntimeError::Thread(std::io::Error::other(e.to_string())))?;
            let info = journal::info(started, &cfg, source.name(), source.needs_goal_image());
            match info.encode() {
                Ok(bytes) => log.record(crate::fieldlog::INFO_CHANNEL, started, &bytes),
                Err(source) => {
                    return Err(RuntimeError::Encode {
                        what: "field log header",
                        source,
                    });
                }
            }
            tracing::info!("field log: {}", log.path().display());
            Some(Arc::new(log))
        } else {
            None
        };
        let mut shared = Shared::new(verifier);
        shared.live = live.clone();
        shared.log = log
            .as_ref()
            .map(|log| journal::InputLog::new(log, &cfg.lcm.channels));
        Ok(Self {
            cfg,
            source,
            shared: Arc::new(shared),
            tx,
            rx,
            clock,
            epoch,
            log,
            live,
        })
    }

    /// Tells the field log the route the source was built to follow from the start (the one
    /// in `semantic.route_dir`, or one made in hand): a replay that recomputes candidates
    /// then follows it too. Call it before [`Self::run`]; without a field log it does
    /// nothing.
    pub fn log_start_route(
        &self,
        name: &str,
        nodes: &[semgeonav_core::image::RgbImage],
        destination: Option<usize>,
    ) {
        if let Some(log) = &self.shared.log {
            let record =
                journal::SemanticRecord::Route(name.to_owned(), nodes.to_vec(), destination);
            log.semantic(self.clock.utime(), record);
        }
    }

    /// The port of the live Foxglove view, when `[foxglove]` runs one.
    pub fn foxglove_port(&self) -> Option<u16> {
        self.live.as_ref().map(|l| l.port())
    }

    /// The field log's first file, when `[log]` keeps one.
    pub fn log_path(&self) -> Option<&std::path::Path> {
        self.log.as_deref().map(EventLog::path)
    }

    /// The handlers for the bus: one per input channel.
    pub fn subscriptions(&self) -> Vec<Subscription> {
        let subs = inputs::subscriptions(&self.cfg, &self.shared, &self.tx, &self.clock);
        if self.log.is_none() && self.live.is_none() {
            return subs;
        }
        // Every packet as received, before anything looks at it.
        subs.into_iter()
            .map(|mut s| {
                let tap = tap(&self.log, &self.live, &self.clock);
                let channel = s.channel.clone();
                Subscription::new(s.channel, move |bytes: &[u8], at: Instant| {
                    tap(&channel, bytes);
                    (s.handler)(bytes, at);
                })
            })
            .collect()
    }

    /// Builds the loops and the robot link (which may start the Go2 link's thread).
    fn loops(
        cfg: &BridgeConfig,
        source: Box<dyn CandidateSource + Send>,
        publisher: Publisher,
        shared: &Arc<Shared>,
        tx: &SyncSender<Event>,
        clock: &Arc<dyn Clock>,
        epoch: Instant,
    ) -> Result<Loops, RuntimeError> {
        let needs_goal = source.needs_goal_image();
        let link = link::open(cfg, &publisher, shared, tx, clock)?;
        let geometric = Geometric::new(
            cfg,
            publisher,
            link,
            Arc::clone(shared),
            Arc::clone(clock),
            epoch,
            needs_goal,
        )?;
        let semantic = SemanticLoop::new(
            source,
            cfg,
            Arc::clone(shared),
            tx.clone(),
            Arc::clone(clock),
        );
        let ros2 = inputs::ros2::start(cfg, shared, tx, clock)?;
        let video = inputs::go2_video::start(cfg, shared, tx, clock)?;
        Ok(Loops {
            geometric,
            semantic,
            ros2,
            video,
        })
    }

    /// Runs until `shutdown` is set, publishing through `publisher`.
    pub fn run(
        self,
        publisher: Publisher,
        shutdown: Arc<AtomicBool>,
        mut hooks: Hooks,
    ) -> Result<RunSummary, RuntimeError> {
        let Runtime {
            cfg,
            source,
            shared,
            tx,
            rx,
            clock,
            epoch,
            log,
            live,
        } = self;
        // Every output as published.
        let publisher = if log.is_some() || live.is_some() {
            publisher.tapped(Arc::new(tap(&log, &live, &clock)))
        } else {
            publisher
        };
        let estop = if cfg.estop.enabled {
            let (shared, tx) = (Arc::clone(&shared), tx.clone());
            let stop = Arc::new(AtomicBool::new(false));
            let priority = cfg.runtime.realtime_priority;
            let thread = estop::spawn(
                cfg.estop.clone(),
                Arc::clone(&stop),
                move |e| {
                    shared.serial_estop(e, &tx);
                },
                priority,
            )
            .map_err(RuntimeError::Thread)?;
            Some((thread, stop))
        } else {
            None
        };
        let stops = publisher.clone();
        let Loops {
            mut geometric,
            semantic,
            ros2,
            video,
        } = match Self::loops(&cfg, source, publisher, &shared, &tx, &clock, epoch) {
            Ok(loops) => loops,
            Err(e) => {
                // The robot link could not start (a Go2 network not on this computer): the
                // robot is still told to stop before the error goes up.
                let reasons = crate::safety::monitor::reason::PLANNER_ERROR
                    | crate::safety::monitor::reason::SHUTDOWN;
                let _ = send_stops(&cfg, &stops, reasons, cfg.runtime.exit_stop_repeats);
                shared.stop.store(true, Ordering::SeqCst);
                if let Some((thread, stop)) = estop {
                    stop.store(true, Ordering::SeqCst);
                    drop(rx);
                    let _ = thread.join();
                }
                return Err(e);
            }
        };
        drop(tx);
        if let Some(log) = &log {
            // The loop reads a clock that writes its readings down, step by step.
            let tape = Arc::new(TapeClock::recording(Arc::clone(&clock), epoch));
            geometric.clock = Arc::clone(&tape) as Arc<dyn Clock>;
            geometric.journal = Some(journal::Journal::new(
                Arc::clone(log),
                tape,
                Arc::clone(&clock),
            ));
        }
        let semantic = std::thread::Builder::new()
            .name("semantic".into())
            .spawn(move || semantic.run())
            .map_err(RuntimeError::Thread)?;
        if let Some(f) = hooks.on_ready.as_mut() {
            f();
        }
        tracing::info!(
            mode = cfg.planner.mode.name(),
            command_hz = cfg.runtime.command_hz,
            link = ?cfg.robot.link,
            "bridge running"
        );
        let result = geometric.run(&rx, &shutdown, &mut hooks);
        shared.stop.store(true, Ordering::SeqCst);
        geometric.link.close();
        if let Some(r) = ros2 {
            // Their deliveries never block (sensor data is dropped when the queue is full).
            r.join();
        }
        if let Some(v) = video {
            v.join();
        }
        if let Some((thread, stop)) = estop {
            stop.store(true, Ordering::SeqCst);
            // Unblocks a reader waiting for room in the queue.
            drop(rx);
            let _ = thread.join();
        }
        let sem_stats = semantic.join().unwrap_or_default();
        let mut summary = geometric.summary();
        summary.semantic_cycles = sem_stats.0;
        summary.semantic_mean_ms = sem_stats.1;
        if let Some(log) = &log {
            // Everything recorded so far reaches the disk; the bus may still hold handlers.
            log.close();
            summary.log = Some(LogSummary::of(log));
            tracing::info!(
                written = summary.log.as_ref().map_or(0, |l| l.written),
                dropped = summary.log.as_ref().map_or(0, |l| l.dropped),
                "field log closed: {}",
                log.path().display()
            );
        }
        if let Some(live) = &live {
            // The bus may still hold handlers: what they send from now on is dropped.
            live.stop();
            summary.foxglove = Some(LiveSummary {
                port: live.port(),
                dropped: live.dropped(),
            });
        }
        result.map(|()| summary)
    }
}

/// Publishes `repeats` explicit stop commands with `reasons` on the configured command
/// channel (and the rc_command output where configured): what the process sends when it
/// cannot run at all (for example a model that does not load), so the robot is told to stop
/// rather than left on its last command.
pub fn send_stops(
    cfg: &BridgeConfig,
    publisher: &Publisher,
    reasons: u32,
    repeats: u32,
) -> Result<(), RuntimeError> {
    let clock = SystemClock;
    let mut link = link::open_for_stops(cfg, publisher);
    for seq in 0..repeats.max(1) {
        geometric::publish_velocity(
            cfg,
            publisher,
            clock.utime(),
            i64::from(seq) + 1,
            0,
            Command::STOP,
            reasons,
        )?;
        link.send(Commanded {
            command: Command::STOP,
            reasons,
            at: clock.now(),
        })?;
        clock.sleep(std::time::Duration::from_millis(5));
    }
    // A link that must flush (the ROS 2 twists) gets its acknowledgements before it goes.
    link.close();
    Ok(())
}
