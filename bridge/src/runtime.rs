//! The bridge's runtime: a geometric safety loop on every depth frame and a semantic loop
//! on the latest RGB frame, joined by bounded queues, with the safety monitor in front of
//! every command.
//!
//! Threads:
//! - the LCM bus thread ([`crate::transport::lcm::LcmBus`]) runs this module's handlers: they
//!   check each packet's size, decode it ([`crate::msgs`], [`crate::convert`]), count what
//!   is malformed, and pass the result on. Depth frames, odometry, operator input and goal
//!   changes go into the geometric loop's queue (bounded, 64); the latest RGB frame, pose and
//!   goal image wait in single slots for the semantic loop, so nothing piles up.
//! - the semantic loop runs the candidate source at `semantic.rate_hz` at most on the latest
//!   RGB frame and posts candidates (with the odometry pose they were made at) to the
//!   geometric loop. A slow model only makes candidates older: it never holds a command.
//! - the geometric loop (the caller's thread) plans on each depth frame: the latest
//!   candidates are moved by odometry into the current frame, the planner refines and selects,
//!   and the command is published at once. Between frames it re-sends the command at
//!   `runtime.command_hz` and wakes up at the safety monitor's next deadline, so a stale
//!   stream turns into a stop command right when it expires. Telemetry goes out at
//!   `runtime.telemetry_hz` and on every change of the stop reasons.
//!
//! On shutdown (the flag given to [`Runtime::run`], set by SIGINT / SIGTERM) the loop sends
//! `runtime.exit_stop_repeats` explicit stop commands and a last telemetry message.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use semgeonav_core::control::Command;
use semgeonav_core::geometry::{DepthFrame, ObstacleSet, Pose2, RiskEstimate, reframe};
use semgeonav_core::image::RgbImage;
use semgeonav_core::planner::{PlanOutput, Planner, Trajectory};
use semgeonav_core::semantic::source::{CandidateSource, Observation};
use serde::Serialize;
use thiserror::Error;

use crate::config::{BridgeConfig, LinkKind, SemanticConfig};
use crate::convert;
use crate::go2link::{Go2Sequencer, SequencerConfig, SportCall};
use crate::msgs::{self, LcmMessage};
use crate::safety::{OperatorInput, SafetyMonitor, reason};
use crate::transport::estop::{self, EstopEvent};
use crate::transport::go2::{Go2Dds, RequestIds, resolve_networks};
use crate::transport::lcm::{Publisher, Subscription, TransportError};

/// Depth of the geometric loop's queue.
const QUEUE: usize = 64;
/// Latency samples kept for the percentiles.
const LATENCY_WINDOW: usize = 256;
/// Recent events kept for telemetry.
const EVENTS_KEPT: usize = 16;
/// Stops listed in the run summary (all are counted).
pub const STOPS_KEPT: usize = 32;
/// Obstacle points sent in telemetry at most.
const TELEMETRY_POINTS: usize = 400;
/// RGB frames older than this are not used by the semantic loop, seconds.
const RGB_MAX_AGE_S: f64 = 1.0;

/// Runtime failures. When [`Runtime::run`] returns one, it has already tried to send the
/// exit stops.
#[derive(Debug, Error)]
pub enum RuntimeError {
    /// The transport failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// A message could not be encoded.
    #[error("cannot encode {0}")]
    Encode(String),
    /// The planner configuration was rejected.
    #[error("planner: {0}")]
    Planner(String),
    /// A thread could not be started.
    #[error("cannot start thread: {0}")]
    Thread(String),
    /// The Go2 link's configuration (for example a network that is not on this computer).
    #[error(transparent)]
    Go2(#[from] crate::transport::go2::Go2Error),
}

/// Why an input packet was dropped.
#[derive(Debug, Error)]
enum Malformed {
    /// Not a valid encoding of the channel's type.
    #[error(transparent)]
    Codec(#[from] msgs::CodecError),
    /// Decoded, but unusable.
    #[error(transparent)]
    Input(#[from] convert::InputError),
    /// Too large, or an unknown value.
    #[error("{0}")]
    Other(String),
}

/// The input streams, in telemetry order.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Depth frames.
    Depth = 0,
    /// RGB frames.
    Rgb = 1,
    /// Robot state.
    State = 2,
    /// Candidates from the semantic loop.
    Candidates = 3,
    /// Goal selections.
    Goal = 4,
    /// Operator commands.
    Operator = 5,
}

const STREAM_NAMES: [&str; 6] = ["depth", "rgb", "state", "candidates", "goal", "operator"];
/// The telemetry stream of commands handed to the robot (after [`STREAM_NAMES`]).
pub const LINK_STREAM: &str = "robot_link";

#[derive(Debug, Default)]
struct StreamCounters {
    received: AtomicU64,
    malformed: AtomicU64,
    dropped: AtomicU64,
    arrivals: Mutex<VecDeque<Instant>>,
    last: Mutex<Option<Instant>>,
}

impl StreamCounters {
    fn good(&self, at: Instant) {
        self.received.fetch_add(1, Ordering::Relaxed);
        *lock(&self.last) = Some(at);
        let mut a = lock(&self.arrivals);
        a.push_back(at);
        while a.len() > 512 {
            a.pop_front();
        }
    }

    fn stat(&self, name: &str, now: Instant) -> msgs::StreamStat {
        let mut a = lock(&self.arrivals);
        while a
            .front()
            .is_some_and(|t| now.saturating_duration_since(*t) > Duration::from_secs(5))
        {
            a.pop_front();
        }
        let last_s = a
            .iter()
            .filter(|t| now.saturating_duration_since(**t) <= Duration::from_secs(1))
            .count();
        msgs::StreamStat {
            name: name.to_owned(),
            age_s: lock(&self.last)
                .map_or(-1.0, |t| now.saturating_duration_since(t).as_secs_f64()),
            rate_hz: last_s as f64,
            received: self.received.load(Ordering::Relaxed) as i64,
            malformed: self.malformed.load(Ordering::Relaxed) as i64,
            dropped: self.dropped.load(Ordering::Relaxed) as i64,
        }
    }
}

/// A goal image.
#[derive(Debug, Clone)]
struct Goal {
    id: i64,
    image: RgbImage,
}

/// State shared between the bus handlers, the semantic loop and the geometric loop.
#[derive(Debug, Default)]
struct Shared {
    streams: [StreamCounters; 6],
    /// Commands handed to the robot: LCM velocity commands, or Go2 requests written
    /// (malformed: writes that failed).
    link: StreamCounters,
    /// The latest RGB frame, the odometry pose when it arrived, and its arrival time.
    rgb: Mutex<Option<RgbSlot>>,
    pose: Mutex<Option<Pose2>>,
    goal: Mutex<Option<Goal>>,
    /// E-stops received so far: set by the bus thread the moment one arrives, read by the
    /// geometric loop before every command, so an e-stop never waits in the queue.
    estops: AtomicU64,
    /// Serial e-stop trips so far (the same fast path).
    serial_trips: AtomicU64,
    /// The latest command with its stop reasons and time, for the Go2 link.
    command: Mutex<Option<(Command, u32, Instant)>>,
    /// Notified at every new command, so the Go2 link sends a stop at once.
    command_changed: Condvar,
    stop: AtomicBool,
}

#[derive(Debug, Clone)]
struct RgbSlot {
    image: RgbImage,
    pose: Option<Pose2>,
    at: Instant,
}

/// Longest goal name or operator source kept, bytes.
const MAX_LABEL: usize = 128;

fn label(text: String) -> String {
    if text.len() <= MAX_LABEL {
        return text;
    }
    let mut end = MAX_LABEL;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}...", &text[..end])
}

impl Shared {
    /// Counts a good message of `stream` and passes its event on. Operator input and goal
    /// changes are rare and must not be lost: they wait for room in the queue (the geometric
    /// loop drains it at every frame); sensor data is dropped instead when it is full.
    fn deliver(&self, stream: Stream, at: Instant, event: Option<Event>, tx: &SyncSender<Event>) {
        let counters = &self.streams[stream as usize];
        counters.good(at);
        let lost = match event {
            Some(e @ (Event::Operator(..) | Event::Goal(..))) => tx.send(e).is_err(),
            Some(e) => matches!(tx.try_send(e), Err(TrySendError::Full(_))),
            None => false,
        };
        if lost {
            counters.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // A handler that panicked cannot leave these plain values half-written.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Candidates from the semantic loop.
#[derive(Debug, Clone)]
struct CandidateSet {
    trajectories: Vec<Trajectory>,
    /// Odometry pose the candidates' frame is at (the pose when their RGB frame arrived).
    pose: Pose2,
    /// The goal they head for (-1: a source without goal images).
    goal_id: i64,
    distance: Option<f64>,
    cycle_ms: f64,
}

enum Event {
    Depth(Box<DepthFrame>, i64, Instant),
    State(Pose2, Instant),
    /// Operator input; e-stops carry their number in `Shared::estops`.
    Operator(OperatorInput, String, u64),
    Goal(i64, String),
    Candidates(Box<CandidateSet>, Instant),
    SemanticError(String),
    /// The serial e-stop; trips carry their number in `Shared::serial_trips`.
    Estop(EstopEvent, u64),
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
    /// Depth frame received -> command queued, milliseconds: median.
    pub latency_p50_ms: f64,
    /// The same, 99th percentile.
    pub latency_p99_ms: f64,
    /// Malformed packets per stream (depth, rgb, state, candidates, goal, operator).
    pub malformed: [u64; 6],
    /// Messages dropped because a queue was full.
    pub dropped: u64,
    /// Semantic cycles.
    pub semantic_cycles: u64,
    /// Mean semantic cycle, milliseconds.
    pub semantic_mean_ms: f64,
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

/// The runtime before it runs: configuration, candidate source and the inputs' state.
pub struct Runtime {
    cfg: BridgeConfig,
    source: Box<dyn CandidateSource + Send>,
    shared: Arc<Shared>,
    tx: SyncSender<Event>,
    rx: Receiver<Event>,
    epoch: Instant,
}

impl Runtime {
    /// A runtime for `cfg` with candidates from `source`. A source that needs RGB waits for
    /// a goal image.
    pub fn new(
        cfg: BridgeConfig,
        source: Box<dyn CandidateSource + Send>,
    ) -> Result<Self, RuntimeError> {
        Planner::new(cfg.planner.clone()).map_err(|e| RuntimeError::Planner(e.to_string()))?;
        let (tx, rx) = mpsc::sync_channel(QUEUE);
        Ok(Self {
            cfg,
            source,
            shared: Arc::new(Shared::default()),
            tx,
            rx,
            epoch: Instant::now(),
        })
    }

    /// The handlers for the bus: one per input channel.
    pub fn subscriptions(&self) -> Vec<Subscription> {
        let ch = &self.cfg.lcm.channels;
        let limits = &self.cfg.lcm.limits;
        vec![
            self.handler(&ch.depth, Stream::Depth, limits.depth_bytes, |m, at, _| {
                let msg = msgs::DepthImage::decode(m)?;
                let frame = convert::depth_frame(&msg)?;
                Ok(Some(Event::Depth(Box::new(frame), msg.utime, at)))
            }),
            self.handler(&ch.rgb, Stream::Rgb, limits.rgb_bytes, |m, at, shared| {
                let msg = msgs::RgbImage::decode(m)?;
                let image = convert::rgb_image(&msg)?;
                let pose = *lock(&shared.pose);
                *lock(&shared.rgb) = Some(RgbSlot { image, pose, at });
                Ok(None)
            }),
            self.handler(
                &ch.state,
                Stream::State,
                limits.small_bytes,
                |m, at, shared| {
                    let msg = msgs::RobotState::decode(m)?;
                    let pose = convert::pose(&msg)?;
                    *lock(&shared.pose) = Some(pose);
                    Ok(Some(Event::State(pose, at)))
                },
            ),
            self.handler(&ch.goal, Stream::Goal, limits.goal_bytes, |m, _, shared| {
                let msg = msgs::GoalSelection::decode(m)?;
                // Senders repeat the current goal; only a new id is decoded and applied.
                if lock(&shared.goal)
                    .as_ref()
                    .is_some_and(|g| g.id == msg.goal_id)
                {
                    return Ok(None);
                }
                let image = convert::rgb_image(&msg.image)?;
                let mut slot = lock(&shared.goal);
                *slot = Some(Goal {
                    id: msg.goal_id,
                    image,
                });
                Ok(Some(Event::Goal(msg.goal_id, label(msg.name))))
            }),
            self.handler(
                &ch.operator,
                Stream::Operator,
                limits.small_bytes,
                |m, _, shared| {
                    let msg = msgs::OperatorCommand::decode(m)?;
                    let input = match msg.command {
                        msgs::OperatorCommand::START => OperatorInput::Start,
                        msgs::OperatorCommand::STOP => OperatorInput::Stop,
                        msgs::OperatorCommand::ESTOP => OperatorInput::Estop,
                        other => {
                            return Err(Malformed::Other(format!(
                                "unknown operator command {other}"
                            )));
                        }
                    };
                    let n = if input == OperatorInput::Estop {
                        shared.estops.fetch_add(1, Ordering::SeqCst) + 1
                    } else {
                        0
                    };
                    Ok(Some(Event::Operator(input, label(msg.source), n)))
                },
            ),
        ]
    }

    fn handler(
        &self,
        channel: &str,
        stream: Stream,
        limit: usize,
        decode: impl Fn(&[u8], Instant, &Shared) -> Result<Option<Event>, Malformed> + Send + 'static,
    ) -> Subscription {
        let shared = Arc::clone(&self.shared);
        let tx = self.tx.clone();
        let name = STREAM_NAMES[stream as usize];
        let mut last_warning: Option<Instant> = None;
        Subscription::new(channel, move |bytes: &[u8], at: Instant| {
            let counters = &shared.streams[stream as usize];
            let result = if bytes.len() > limit {
                Err(Malformed::Other(format!(
                    "{} bytes, the limit is {limit}",
                    bytes.len()
                )))
            } else {
                decode(bytes, at, &shared)
            };
            match result {
                Ok(event) => shared.deliver(stream, at, event, &tx),
                Err(why) => {
                    counters.malformed.fetch_add(1, Ordering::Relaxed);
                    if last_warning.is_none_or(|t| at.duration_since(t) > Duration::from_secs(1)) {
                        tracing::warn!(stream = name, "dropped a malformed message: {why}");
                        last_warning = Some(at);
                    }
                }
            }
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
            epoch,
        } = self;
        let needs_goal = source.needs_rgb();
        let estop = if cfg.estop.enabled {
            let shared = Arc::clone(&shared);
            let tx = tx.clone();
            let stop = Arc::new(AtomicBool::new(false));
            let thread = estop::spawn(cfg.estop.clone(), Arc::clone(&stop), move |e| {
                let n = match e {
                    EstopEvent::Tripped(_) => {
                        shared.serial_trips.fetch_add(1, Ordering::SeqCst) + 1
                    }
                    EstopEvent::Healthy(_) => 0,
                };
                // Rare and never to be lost: wait for room in the queue.
                let _ = tx.send(Event::Estop(e, n));
            })
            .map_err(|e| RuntimeError::Thread(e.to_string()))?;
            Some((thread, stop))
        } else {
            None
        };
        let go2 = if cfg.robot.link == LinkKind::Go2 {
            Some(spawn_go2(&cfg, Arc::clone(&shared), tx.clone())?)
        } else {
            None
        };
        let semantic = spawn_semantic(source, &cfg.semantic, Arc::clone(&shared), tx)?;
        let mut geo = Geometric::new(&cfg, publisher, Arc::clone(&shared), epoch, needs_goal)?;
        if cfg.estop.enabled {
            // Unhealthy until the first heartbeat.
            geo.safety.hold(reason::SERIAL_ESTOP, true);
        }
        if let Some(f) = hooks.on_ready.as_mut() {
            f();
        }
        tracing::info!(
            mode = cfg.planner.mode.name(),
            command_hz = cfg.runtime.command_hz,
            "bridge running"
        );
        let result = geo.run(&rx, &shutdown, &mut hooks);
        shared.stop.store(true, Ordering::SeqCst);
        if let Some(thread) = go2 {
            let _ = thread.join();
        }
        if let Some((thread, stop)) = estop {
            stop.store(true, Ordering::SeqCst);
            // Unblocks a reader waiting for room in the queue.
            drop(rx);
            let _ = thread.join();
        }
        let sem_stats = semantic.join().unwrap_or_default();
        let mut summary = geo.summary();
        summary.semantic_cycles = sem_stats.0;
        summary.semantic_mean_ms = sem_stats.1;
        result.map(|()| summary)
    }
}

/// The Go2 link: every command period, the sequencer's sport calls for the latest command go
/// out over DDS, and SportModeState comes back as odometry. Before the robot's request reader
/// is matched nothing is sent (requests are volatile: they would be lost). A command older
/// than three periods (a stalled geometric loop) counts as a stop. On exit, the last command
/// (the exit stop) is sequenced once more, so StopMove is the final request.
fn spawn_go2(
    cfg: &BridgeConfig,
    shared: Arc<Shared>,
    tx: SyncSender<Event>,
) -> Result<JoinHandle<()>, RuntimeError> {
    let go2 = cfg.robot.go2.clone();
    // A network that is not on this computer is a configuration error: refuse to start.
    let networks = resolve_networks(&go2.networks)?;
    let period = Duration::from_secs_f64(1.0 / cfg.runtime.command_hz);
    std::thread::Builder::new()
        .name("go2-link".into())
        .spawn(move || {
            let start = Instant::now();
            let mut dds: Option<Go2Dds> = None;
            let mut matched = false;
            let mut ids = RequestIds::new();
            let mut seq = Go2Sequencer::new(SequencerConfig::default());
            let mut next = Instant::now();
            let mut last_error: Option<Instant> = None;
            let mut next_create = Instant::now();
            let mut last_reasons = reason::SHUTDOWN;
            loop {
                let stopping = shared.stop.load(Ordering::SeqCst);
                if dds.is_none() && Instant::now() >= next_create {
                    // A failed participant is retried once a second, not every period.
                    next_create = Instant::now() + Duration::from_secs(1);
                    match Go2Dds::new(go2.domain_id, &networks) {
                        Ok(d) => dds = Some(d),
                        Err(e) => {
                            if last_error.is_none_or(|t| t.elapsed() > Duration::from_secs(5)) {
                                tracing::error!("Go2 DDS link: {e}");
                                last_error = Some(Instant::now());
                            }
                        }
                    }
                }
                if let Some(d) = dds.as_mut() {
                    if !matched && d.request_readers() > 0 {
                        matched = true;
                        tracing::info!("Go2 sport service matched");
                    }
                    let now = Instant::now();
                    let (cmd, mut reasons, at) =
                        lock(&shared.command).unwrap_or((Command::STOP, reason::SHUTDOWN, now));
                    last_reasons = reasons;
                    if now.duration_since(at) > period * 3 {
                        reasons |= reason::ROBOT_LINK;
                    }
                    if matched {
                        let t = now.duration_since(start).as_secs_f64();
                        let mut calls = seq.step(t, cmd, reasons);
                        let estop = reasons & (reason::ESTOP | reason::SERIAL_ESTOP) != 0;
                        if stopping && !estop && !calls.contains(&SportCall::StopMove) {
                            // The last request on exit is always an explicit stop.
                            calls.push(SportCall::StopMove);
                        }
                        for call in calls {
                            match call.request(ids.next_id()).and_then(|r| d.send(&r)) {
                                Ok(()) => shared.link.good(Instant::now()),
                                Err(e) => {
                                    shared.link.malformed.fetch_add(1, Ordering::Relaxed);
                                    tracing::warn!("Go2 request {call:?}: {e}");
                                }
                            }
                        }
                    }
                    while let Some(state) = d.poll_state() {
                        seq.observe(now.duration_since(start).as_secs_f64(), state.mode);
                        let Ok(pose) = convert::sport_state_pose(&state) else {
                            shared.streams[Stream::State as usize]
                                .malformed
                                .fetch_add(1, Ordering::Relaxed);
                            continue;
                        };
                        let at = Instant::now();
                        *lock(&shared.pose) = Some(pose);
                        shared.deliver(Stream::State, at, Some(Event::State(pose, at)), &tx);
                    }
                }
                if stopping {
                    break;
                }
                next += period;
                let now = Instant::now();
                if next <= now {
                    next = now;
                    continue;
                }
                // Sleep to the next period, but wake for a new stop reason: a stop goes out
                // as soon as the geometric loop decides it, not a period later.
                let mut guard = lock(&shared.command);
                loop {
                    let now = Instant::now();
                    if now >= next || shared.stop.load(Ordering::SeqCst) {
                        break;
                    }
                    let reasons = guard.as_ref().map_or(reason::SHUTDOWN, |c| c.1);
                    if matched && reasons != last_reasons && reasons != 0 {
                        next = now;
                        break;
                    }
                    guard = match shared.command_changed.wait_timeout(guard, next - now) {
                        Ok((g, _)) => g,
                        Err(e) => e.into_inner().0,
                    };
                }
            }
        })
        .map_err(|e| RuntimeError::Thread(e.to_string()))
}

fn spawn_semantic(
    mut source: Box<dyn CandidateSource + Send>,
    cfg: &SemanticConfig,
    shared: Arc<Shared>,
    tx: SyncSender<Event>,
) -> Result<JoinHandle<(u64, f64)>, RuntimeError> {
    let period = Duration::from_secs_f64(1.0 / cfg.rate_hz);
    let (seed, nice) = (cfg.seed, cfg.nice);
    std::thread::Builder::new()
        .name("semantic".into())
        .spawn(move || {
            // Linux niceness is per thread: this one yields to the geometric loop.
            if nice != 0 {
                let tid = rustix::thread::gettid();
                if let Err(e) = rustix::process::setpriority_process(Some(tid), nice) {
                    tracing::warn!("cannot lower the semantic thread's priority: {e}");
                }
            }
            let start = Instant::now();
            let mut next = Instant::now();
            let mut goal_id: Option<i64> = None;
            let mut goal_image: Option<RgbImage> = None;
            let (mut cycles, mut total_ms) = (0u64, 0.0);
            source.reset(seed);
            while !shared.stop.load(Ordering::SeqCst) {
                let now = Instant::now();
                if now < next {
                    std::thread::sleep((next - now).min(Duration::from_millis(20)));
                    continue;
                }
                next = (next + period).max(now);
                // The candidates' frame is the robot's pose when their input was taken, and
                // their age counts from then.
                let (rgb, pose, taken) = if source.needs_rgb() {
                    let slot = lock(&shared.rgb).clone();
                    match slot {
                        Some(RgbSlot {
                            image,
                            pose: Some(pose),
                            at,
                        }) if now.duration_since(at).as_secs_f64() <= RGB_MAX_AGE_S => {
                            (Some(image), pose, at)
                        }
                        _ => continue,
                    }
                } else {
                    let Some(pose) = *lock(&shared.pose) else {
                        continue;
                    };
                    (None, pose, now)
                };
                if source.needs_rgb() {
                    let goal = lock(&shared.goal).clone();
                    let Some(goal) = goal else { continue };
                    if goal_id != Some(goal.id) {
                        source.reset(seed ^ goal.id as u64);
                        goal_id = Some(goal.id);
                        goal_image = Some(goal.image);
                    }
                }
                let obs = Observation {
                    time_s: now.duration_since(start).as_secs_f64(),
                    pose,
                    rgb: rgb.as_ref(),
                    goal_image: goal_image.as_ref(),
                };
                let t0 = Instant::now();
                let result = source.propose(&obs);
                let cycle_ms = t0.elapsed().as_secs_f64() * 1e3;
                cycles += 1;
                total_ms += cycle_ms;
                let event = match result {
                    Ok(trajectories) => Event::Candidates(
                        Box::new(CandidateSet {
                            trajectories,
                            pose,
                            goal_id: goal_id.unwrap_or(-1),
                            distance: source.goal_distance(),
                            cycle_ms,
                        }),
                        taken,
                    ),
                    Err(e) => Event::SemanticError(format!("{e:#}")),
                };
                if let Err(TrySendError::Full(_)) = tx.try_send(event) {
                    shared.streams[Stream::Candidates as usize]
                        .dropped
                        .fetch_add(1, Ordering::Relaxed);
                }
            }
            let mean = if cycles > 0 {
                total_ms / cycles as f64
            } else {
                0.0
            };
            (cycles, mean)
        })
        .map_err(|e| RuntimeError::Thread(e.to_string()))
}

/// The last planning cycle, for telemetry.
struct LastPlan {
    output: Option<PlanOutput>,
    risk: RiskEstimate,
    points: Vec<[f64; 2]>,
}

struct Geometric {
    cfg: BridgeConfig,
    planner: Planner,
    safety: SafetyMonitor,
    publisher: Publisher,
    shared: Arc<Shared>,
    epoch: Instant,
    pose: Option<Pose2>,
    candidates: Option<CandidateSet>,
    command: Command,
    reasons: u32,
    was_running: bool,
    last_command_at: Option<Instant>,
    last_telemetry_at: Option<Instant>,
    command_seq: i64,
    telemetry_seq: i64,
    latencies: VecDeque<f64>,
    events: VecDeque<String>,
    last: LastPlan,
    goal: Option<(i64, String)>,
    last_semantic_error: Option<Instant>,
    estops_seen: u64,
    serial_trips_seen: u64,
    summary: RunSummary,
}

/// Publishes `repeats` explicit stop commands with `reasons` on the configured command
/// channel: what the process sends when it cannot run at all (for example a model that does
/// not load), so the robot is told to stop rather than left on its last command.
pub fn send_stops(
    cfg: &BridgeConfig,
    publisher: &Publisher,
    reasons: u32,
    repeats: u32,
) -> Result<(), RuntimeError> {
    for seq in 0..repeats.max(1) {
        let msg = msgs::VelocityCommand {
            utime: utime_now(),
            seq: i64::from(seq) + 1,
            stop: true,
            stop_reasons: reasons as i32,
            ..Default::default()
        };
        let bytes = msg
            .encode()
            .map_err(|e| RuntimeError::Encode(format!("command: {e}")))?;
        publisher.publish(&cfg.lcm.channels.command, bytes)?;
        publish_rc_command(cfg, publisher, Command::STOP)?;
        std::thread::sleep(Duration::from_millis(5));
    }
    Ok(())
}

/// With `[robot] link = "rc_command"`, `cmd` as `rc_command_lcmt` as well (a stop is all
/// zeros: the stack's own joystick-released state).
fn publish_rc_command(
    cfg: &BridgeConfig,
    publisher: &Publisher,
    cmd: Command,
) -> Result<(), RuntimeError> {
    if cfg.robot.link != LinkKind::RcCommand {
        return Ok(());
    }
    let rc = &cfg.robot.rc_command;
    let msg = msgs::RcCommand::velocity(cmd.v, cmd.w, rc.forward_scale_mps, rc.yaw_scale_rps);
    let bytes = msg
        .encode()
        .map_err(|e| RuntimeError::Encode(format!("rc_command: {e}")))?;
    publisher.publish(&rc.channel, bytes)?;
    Ok(())
}

fn utime_now() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_micros() as i64)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

impl Geometric {
    fn new(
        cfg: &BridgeConfig,
        publisher: Publisher,
        shared: Arc<Shared>,
        epoch: Instant,
        needs_goal: bool,
    ) -> Result<Self, RuntimeError> {
        let planner =
            Planner::new(cfg.planner.clone()).map_err(|e| RuntimeError::Planner(e.to_string()))?;
        let safety = SafetyMonitor::new(cfg.safety.clone(), !cfg.runtime.require_start, needs_goal);
        Ok(Self {
            cfg: cfg.clone(),
            planner,
            safety,
            publisher,
            shared,
            epoch,
            pose: None,
            candidates: None,
            command: Command::STOP,
            reasons: u32::MAX,
            was_running: false,
            last_command_at: None,
            last_telemetry_at: None,
            command_seq: 0,
            telemetry_seq: 0,
            latencies: VecDeque::with_capacity(LATENCY_WINDOW),
            events: VecDeque::with_capacity(EVENTS_KEPT),
            last: LastPlan {
                output: None,
                risk: RiskEstimate::default(),
                points: Vec::new(),
            },
            goal: None,
            last_semantic_error: None,
            estops_seen: 0,
            serial_trips_seen: 0,
            summary: RunSummary::default(),
        })
    }

    fn secs(&self, at: Instant) -> f64 {
        at.saturating_duration_since(self.epoch).as_secs_f64()
    }

    fn event(&mut self, text: String) {
        let line = format!("{:8.3} s {text}", self.secs(Instant::now()));
        if self.events.len() == EVENTS_KEPT {
            self.events.pop_front();
        }
        self.events.push_back(line);
    }

    /// The loop, then the exit stops, which are sent whatever ended the loop (a shutdown
    /// request, a closed queue or an error).
    fn run(
        &mut self,
        rx: &Receiver<Event>,
        shutdown: &AtomicBool,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        let result = self.run_loop(rx, shutdown, hooks);
        if let Err(e) = &result {
            tracing::error!("runtime error: {e}");
        }
        self.safety.shutdown();
        self.event("shutting down: stop sent".into());
        tracing::info!("shutting down: sending stop");
        let now = Instant::now();
        self.reasons_changed(self.safety.reasons(self.secs(now)));
        let mut sent = Ok(());
        for _ in 0..self.cfg.runtime.exit_stop_repeats.max(1) {
            sent = sent.and(self.publish_command(Instant::now()));
            std::thread::sleep(Duration::from_millis(5));
        }
        let _ = self.publish_telemetry(Instant::now(), hooks);
        result.and(sent)
    }

    fn run_loop(
        &mut self,
        rx: &Receiver<Event>,
        shutdown: &AtomicBool,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        let period = Duration::from_secs_f64(1.0 / self.cfg.runtime.command_hz);
        let telemetry_period = Duration::from_secs_f64(1.0 / self.cfg.runtime.telemetry_hz);
        self.update_reasons(Instant::now(), hooks)?;
        loop {
            if shutdown.load(Ordering::SeqCst) {
                break;
            }
            let now = Instant::now();
            let next_command = self.last_command_at.map_or(now, |t| t + period);
            let mut wake = next_command;
            if let Some(d) = self.safety.next_deadline(self.secs(now)) {
                // Just past the deadline, so the check sees it expired.
                let at = self.epoch + Duration::from_secs_f64(d) + Duration::from_micros(200);
                wake = wake.min(at);
            }
            let timeout = wake.saturating_duration_since(now);
            match rx.recv_timeout(timeout) {
                Ok(event) => self.handle_all(event, rx, hooks)?,
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            let now = Instant::now();
            self.update_reasons(now, hooks)?;
            if self
                .last_command_at
                .is_none_or(|t| now.duration_since(t) >= period)
            {
                self.publish_command(now)?;
            }
            if self
                .last_telemetry_at
                .is_none_or(|t| now.duration_since(t) >= telemetry_period)
            {
                self.publish_telemetry(now, hooks)?;
            }
            if let Some(f) = hooks.on_tick.as_mut() {
                f();
            }
        }
        Ok(())
    }

    /// Handles `first` and everything else already queued, in order, except that only the
    /// newest depth frame is planned on: older ones count as received but are skipped, so a
    /// slow cycle never leaves the loop planning on a backlog of old frames.
    fn handle_all(
        &mut self,
        first: Event,
        rx: &Receiver<Event>,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        let mut depth: Option<(Box<DepthFrame>, i64, Instant)> = None;
        let mut next = Some(first);
        while let Some(event) = next {
            match event {
                Event::Depth(frame, utime, at) => {
                    self.summary.depth_frames += 1;
                    self.safety.depth(self.secs(at));
                    if depth.replace((frame, utime, at)).is_some() {
                        self.summary.depth_skipped += 1;
                    }
                }
                other => self.handle(other, hooks)?,
            }
            next = rx.try_recv().ok();
        }
        if let Some((frame, utime, at)) = depth {
            self.on_depth(&frame, utime, at, hooks)?;
        }
        Ok(())
    }

    fn handle(&mut self, event: Event, hooks: &mut Hooks) -> Result<(), RuntimeError> {
        match event {
            Event::Depth(frame, utime, at) => {
                self.summary.depth_frames += 1;
                self.safety.depth(self.secs(at));
                self.on_depth(&frame, utime, at, hooks)?;
            }
            Event::State(pose, at) => {
                self.safety.state(self.secs(at));
                self.pose = Some(pose);
            }
            Event::Candidates(set, at) => {
                let current_goal = self.goal.as_ref().map_or(-1, |g| g.0);
                if set.goal_id != current_goal {
                    // Made for the previous goal while the goal changed.
                    return Ok(());
                }
                self.shared.streams[Stream::Candidates as usize].good(at);
                self.safety.candidates(self.secs(at));
                self.candidates = Some(*set);
            }
            Event::SemanticError(e) => {
                let now = Instant::now();
                if self
                    .last_semantic_error
                    .is_none_or(|t| now.duration_since(t) > Duration::from_secs(1))
                {
                    tracing::error!("semantic module: {e}");
                    self.event(format!("semantic error: {e}"));
                    self.last_semantic_error = Some(now);
                }
            }
            Event::Operator(input, source, estop) => {
                let what = match input {
                    OperatorInput::Start => "start",
                    OperatorInput::Stop => "stop",
                    OperatorInput::Estop => "E-STOP",
                };
                tracing::warn!(source = %source, "operator {what}");
                self.event(format!("operator {what} ({source})"));
                if input == OperatorInput::Estop {
                    // Already applied when the fast path saw it.
                    self.estops_seen = self.estops_seen.max(estop);
                }
                self.safety.operator(input);
                if input != OperatorInput::Start {
                    // Stop now, not at the next tick.
                    let now = Instant::now();
                    self.update_reasons(now, hooks)?;
                    self.publish_command(now)?;
                }
            }
            Event::Estop(EstopEvent::Tripped(trip), n) => {
                tracing::error!("serial e-stop: {trip}");
                self.event(format!("SERIAL E-STOP: {trip}"));
                self.serial_trips_seen = self.serial_trips_seen.max(n);
                self.safety.latch(reason::SERIAL_ESTOP);
                let now = Instant::now();
                self.update_reasons(now, hooks)?;
                self.publish_command(now)?;
            }
            Event::Estop(EstopEvent::Healthy(healthy), _) => {
                let text = if healthy {
                    "serial e-stop healthy (START re-arms)"
                } else {
                    "serial e-stop unhealthy"
                };
                tracing::warn!("{text}");
                self.event(text.into());
                self.safety.hold(reason::SERIAL_ESTOP, !healthy);
            }
            Event::Goal(id, name) => {
                tracing::info!(goal_id = id, name = %name, "new goal");
                self.event(format!("goal {id}: {name}"));
                self.goal = Some((id, name));
                self.candidates = None;
                self.safety.goal(true);
            }
        }
        Ok(())
    }

    fn on_depth(
        &mut self,
        frame: &DepthFrame,
        utime: i64,
        received: Instant,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        let now = Instant::now();
        self.update_reasons(now, hooks)?;
        let Some(pose) = self.pose else {
            self.command = Command::STOP;
            return self.finish_frame(utime, received, hooks);
        };
        match self.planner.perceive(frame, Some(&pose)) {
            Ok((obstacles, risk)) => {
                self.last.risk = risk;
                self.last.points = subsample(&obstacles);
                let planned = self.plan_on(&obstacles, risk, frame.stamp_s(), &pose);
                self.command = planned;
            }
            Err(e) => self.planner_failed(&e.to_string()),
        }
        self.finish_frame(utime, received, hooks)
    }

    fn plan_on(
        &mut self,
        obstacles: &ObstacleSet,
        risk: RiskEstimate,
        stamp_s: f64,
        pose: &Pose2,
    ) -> Command {
        let Some(set) = self.candidates.as_ref() else {
            self.last.output = None;
            return Command::STOP;
        };
        let current: Vec<Trajectory> = set
            .trajectories
            .iter()
            .map(|c| reframe(c, &set.pose, pose))
            .collect();
        match self
            .planner
            .plan_on(obstacles, risk, stamp_s, &current, None)
        {
            Ok(out) => {
                self.safety.planner_result(true);
                self.summary.frames_planned += 1;
                let cmd = out.command;
                self.last.output = Some(out);
                cmd
            }
            Err(e) => {
                self.planner_failed(&e.to_string());
                Command::STOP
            }
        }
    }

    fn planner_failed(&mut self, why: &str) {
        self.summary.planner_errors += 1;
        self.safety.planner_result(false);
        self.planner.reset();
        self.last.output = None;
        if self.reasons & reason::PLANNER_ERROR == 0 {
            tracing::error!("planner error: {why}");
            self.event(format!("planner error: {why}"));
        }
    }

    fn finish_frame(
        &mut self,
        utime: i64,
        received: Instant,
        hooks: &mut Hooks,
    ) -> Result<(), RuntimeError> {
        // Deadlines are checked again after planning, which took time.
        let now = Instant::now();
        self.update_reasons(now, hooks)?;
        self.publish(now, utime)?;
        let ms = received.elapsed().as_secs_f64() * 1e3;
        if self.latencies.len() == LATENCY_WINDOW {
            self.latencies.pop_front();
        }
        self.latencies.push_back(ms);
        Ok(())
    }

    fn update_reasons(&mut self, now: Instant, hooks: &mut Hooks) -> Result<(), RuntimeError> {
        let r = self.safety.reasons(self.secs(now));
        if r != self.reasons {
            self.reasons_changed(r);
            self.publish_command(now)?;
            self.publish_telemetry(now, hooks)?;
        }
        Ok(())
    }

    fn reasons_changed(&mut self, r: u32) {
        let old = self.reasons;
        self.reasons = r;
        if r == 0 {
            tracing::info!("running");
            self.event("running".into());
            // Smoothing and TTC history from before the stop no longer describe the motion.
            self.planner.reset();
            self.was_running = true;
        } else {
            let text = reason::describe(r);
            if old == 0 || old == u32::MAX {
                tracing::warn!(reasons = %text, "stopped");
            } else {
                tracing::info!(reasons = %text, "stop reasons changed");
            }
            self.event(format!("stop: {text}"));
            if old == 0 && self.was_running && r != reason::SHUTDOWN {
                self.summary.stop_count += 1;
                if self.summary.stops.len() < STOPS_KEPT {
                    self.summary.stops.push(text);
                }
            }
        }
    }

    fn publish_command(&mut self, now: Instant) -> Result<(), RuntimeError> {
        self.publish(now, 0)
    }

    /// Publishes the current command (a stop while any reason is active); `depth_utime` is the
    /// capture time of the frame it was planned on, 0 between frames.
    fn publish(&mut self, now: Instant, depth_utime: i64) -> Result<(), RuntimeError> {
        let estops = self.shared.estops.load(Ordering::SeqCst);
        if estops > self.estops_seen {
            // An e-stop still in the queue: apply it now.
            self.estops_seen = estops;
            self.safety.operator(OperatorInput::Estop);
            tracing::warn!("operator E-STOP");
            self.reasons_changed(self.safety.reasons(self.secs(now)));
        }
        let trips = self.shared.serial_trips.load(Ordering::SeqCst);
        if trips > self.serial_trips_seen {
            self.serial_trips_seen = trips;
            self.safety.latch(reason::SERIAL_ESTOP);
            self.safety.hold(reason::SERIAL_ESTOP, true);
            tracing::error!("serial e-stop tripped");
            self.reasons_changed(self.safety.reasons(self.secs(now)));
        }
        let stop = self.reasons != 0;
        if stop {
            // What was planned before a stop must not go out when it ends.
            self.command = Command::STOP;
        }
        *lock(&self.shared.command) = Some((self.command, self.reasons, now));
        self.shared.command_changed.notify_all();
        let cmd = if stop { Command::STOP } else { self.command };
        self.command_seq += 1;
        let msg = msgs::VelocityCommand {
            utime: utime_now(),
            seq: self.command_seq,
            depth_utime,
            v: cmd.v,
            w: cmd.w,
            stop,
            stop_reasons: self.reasons as i32,
        };
        let bytes = msg
            .encode()
            .map_err(|e| RuntimeError::Encode(format!("command: {e}")))?;
        self.publisher
            .publish(&self.cfg.lcm.channels.command, bytes)?;
        publish_rc_command(&self.cfg, &self.publisher, cmd)?;
        if self.cfg.robot.link != LinkKind::Go2 {
            self.shared.link.good(now);
        }
        self.summary.commands += 1;
        self.last_command_at = Some(now);
        Ok(())
    }

    fn publish_telemetry(&mut self, now: Instant, hooks: &mut Hooks) -> Result<(), RuntimeError> {
        let msg = self.telemetry(now);
        let bytes = msg
            .encode()
            .map_err(|e| RuntimeError::Encode(format!("telemetry: {e}")))?;
        self.publisher
            .publish(&self.cfg.lcm.channels.telemetry, bytes)?;
        self.last_telemetry_at = Some(now);
        if let Some(f) = hooks.on_telemetry.as_mut() {
            f(&msg);
        }
        Ok(())
    }

    fn latency(&self) -> (f64, f64) {
        let mut v: Vec<f64> = self.latencies.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        (percentile(&v, 0.5), percentile(&v, 0.99))
    }

    fn telemetry(&mut self, now: Instant) -> msgs::Telemetry {
        self.telemetry_seq += 1;
        let risk = &self.last.risk;
        let state = if self.reasons & (reason::ESTOP | reason::SERIAL_ESTOP) != 0 {
            msgs::Telemetry::STATE_ESTOP
        } else if self.reasons == 0 {
            msgs::Telemetry::STATE_RUNNING
        } else if self.was_running {
            msgs::Telemetry::STATE_STOPPED
        } else {
            msgs::Telemetry::STATE_IDLE
        };
        let f32s = |t: &[semgeonav_core::Vec2], x: bool| -> Vec<f32> {
            t.iter().map(|p| if x { p.x } else { p.y } as f32).collect()
        };
        let (candidates, selected) = match &self.last.output {
            Some(out) => (
                out.candidates
                    .iter()
                    .map(|c| msgs::Candidate {
                        index: c.index as i32,
                        input_x: f32s(&c.reshaped, true),
                        input_y: f32s(&c.reshaped, false),
                        refined_x: f32s(&c.refined, true),
                        refined_y: f32s(&c.refined, false),
                        collision: c.cost.collision,
                        smoothness: c.cost.smoothness,
                        deviation: c.cost.deviation,
                        progress: c.cost.progress,
                        clearance: c.cost.clearance,
                        total: c.cost.total,
                        min_clearance_m: if c.cost.min_clearance_m.is_finite() {
                            c.cost.min_clearance_m
                        } else {
                            -1.0
                        },
                        iterations: c.iterations as i32,
                    })
                    .collect(),
                out.selected as i32,
            ),
            None => (Vec::new(), -1),
        };
        let pose = self.pose.unwrap_or_default();
        let (p50, p99) = self.latency();
        let cmd = if self.reasons != 0 {
            Command::STOP
        } else {
            self.command
        };
        msgs::Telemetry {
            utime: utime_now(),
            seq: self.telemetry_seq,
            state,
            planner_mode: self.cfg.planner.mode.name().to_owned(),
            stop_reasons: self.reasons as i32,
            latched_reasons: self.safety.latched() as i32,
            ttc_s: risk.ttc_s.unwrap_or(-1.0),
            center_m: risk.depths.center.unwrap_or(-1.0),
            left_m: risk.depths.left.unwrap_or(-1.0),
            right_m: risk.depths.right.unwrap_or(-1.0),
            approach_speed_mps: risk.approach_speed_mps.unwrap_or(0.0),
            emergency: risk.emergency,
            suppress_left: risk.suppress_left,
            suppress_right: risk.suppress_right,
            blind: risk.blind,
            v: cmd.v,
            w: cmd.w,
            selected,
            candidates,
            points_x: self.last.points.iter().map(|p| p[0] as f32).collect(),
            points_y: self.last.points.iter().map(|p| p[1] as f32).collect(),
            x: pose.x,
            y: pose.y,
            yaw: pose.yaw,
            goal_id: self.goal.as_ref().map_or(-1, |g| g.0),
            goal_name: self.goal.as_ref().map(|g| g.1.clone()).unwrap_or_default(),
            goal_distance: self
                .candidates
                .as_ref()
                .and_then(|c| c.distance)
                .unwrap_or(-1.0),
            streams: STREAM_NAMES
                .iter()
                .zip(&self.shared.streams)
                .map(|(n, s)| s.stat(n, now))
                .chain(std::iter::once(self.shared.link.stat(LINK_STREAM, now)))
                .collect(),
            latency_p50_ms: p50,
            latency_p99_ms: p99,
            semantic_cycle_ms: self.candidates.as_ref().map_or(-1.0, |c| c.cycle_ms),
            events: self.events.iter().cloned().collect(),
        }
    }

    fn summary(&self) -> RunSummary {
        let mut s = self.summary.clone();
        let (p50, p99) = self.latency();
        s.latency_p50_ms = p50;
        s.latency_p99_ms = p99;
        for (i, c) in self.shared.streams.iter().enumerate() {
            s.malformed[i] = c.malformed.load(Ordering::Relaxed);
            s.dropped += c.dropped.load(Ordering::Relaxed);
        }
        s
    }
}

/// At most [`TELEMETRY_POINTS`] evenly strided obstacle points.
fn subsample(obstacles: &ObstacleSet) -> Vec<[f64; 2]> {
    let pts = obstacles.points();
    let stride = pts.len().div_ceil(TELEMETRY_POINTS).max(1);
    pts.iter().step_by(stride).copied().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transport::lcm::Outgoing;
    use semgeonav_core::Vec2;
    use semgeonav_core::geometry::{CameraMount, Intrinsics};

    /// Eight straight candidates, no RGB needed.
    struct Straight;

    impl CandidateSource for Straight {
        fn name(&self) -> &str {
            "straight"
        }
        fn needs_rgb(&self) -> bool {
            false
        }
        fn reset(&mut self, _seed: u64) {}
        fn propose(
            &mut self,
            _obs: &Observation<'_>,
        ) -> Result<Vec<Trajectory>, semgeonav_core::semantic::source::SourceError> {
            Ok((0..8)
                .map(|k| {
                    (1..=8)
                        .map(|j| Vec2::new(0.2 * j as f64, 0.01 * (k as f64 - 3.5)))
                        .collect()
                })
                .collect())
        }
    }

    /// The runtime driven through its own bus handlers, publishing into memory.
    struct Harness {
        subs: Vec<Subscription>,
        out: Receiver<Outgoing>,
        shutdown: Arc<AtomicBool>,
        thread: Option<JoinHandle<Result<RunSummary, RuntimeError>>>,
        cfg: BridgeConfig,
        seq: i64,
    }

    impl Harness {
        fn new(require_start: bool) -> Self {
            let mut cfg = BridgeConfig::default();
            cfg.runtime.require_start = require_start;
            Self::with(cfg)
        }

        fn with(cfg: BridgeConfig) -> Self {
            let rt = Runtime::new(cfg.clone(), Box::new(Straight)).unwrap();
            let subs = rt.subscriptions();
            let (publisher, out) = Publisher::in_memory();
            let shutdown = Arc::new(AtomicBool::new(false));
            let flag = Arc::clone(&shutdown);
            let thread = std::thread::spawn(move || rt.run(publisher, flag, Hooks::default()));
            Self {
                subs,
                out,
                shutdown,
                thread: Some(thread),
                cfg,
                seq: 0,
            }
        }

        fn feed(&mut self, channel: &str, bytes: &[u8]) {
            let sub = self.subs.iter_mut().find(|s| s.channel == channel).unwrap();
            (sub.handler)(bytes, Instant::now());
        }

        /// One depth frame (a far wall: no obstacle in range) and one odometry state.
        fn frame(&mut self) -> i64 {
            let state = msgs::RobotState::default().encode().unwrap();
            let ch = self.cfg.lcm.channels.state.clone();
            self.feed(&ch, &state);
            self.frame_depth_only()
        }

        /// One depth frame without odometry (odometry comes from elsewhere); its capture time.
        fn frame_depth_only(&mut self) -> i64 {
            self.seq += 1;
            let intr = Intrinsics {
                width: 80,
                height: 60,
                fx: 48.0,
                fy: 48.0,
                cx: 40.0,
                cy: 30.0,
            };
            let utime = 1_000_000 + self.seq * 33_333;
            let frame =
                DepthFrame::new(vec![8000; 80 * 60], intr, CameraMount::default(), 0.0).unwrap();
            let bytes = convert::depth_message(&frame, utime, self.seq)
                .encode()
                .unwrap();
            let ch = self.cfg.lcm.channels.depth.clone();
            self.feed(&ch, &bytes);
            utime
        }

        /// Feeds frames at 30 Hz for `secs`.
        fn run_frames(&mut self, secs: f64) -> i64 {
            let mut last = 0;
            let start = Instant::now();
            while start.elapsed().as_secs_f64() < secs {
                last = self.frame();
                std::thread::sleep(Duration::from_millis(33));
            }
            last
        }

        fn operator(&mut self, command: i8) {
            let msg = msgs::OperatorCommand {
                utime: 0,
                command,
                source: "test".into(),
            };
            let ch = self.cfg.lcm.channels.operator.clone();
            self.feed(&ch, &msg.encode().unwrap());
        }

        /// The velocity commands published so far, with when they were taken out.
        fn commands(&self) -> Vec<(msgs::VelocityCommand, Instant)> {
            self.out
                .try_iter()
                .filter(|o| o.channel == self.cfg.lcm.channels.command)
                .map(|o| {
                    (
                        msgs::VelocityCommand::decode(&o.bytes).unwrap(),
                        Instant::now(),
                    )
                })
                .collect()
        }

        fn stop(mut self) -> RunSummary {
            self.shutdown.store(true, Ordering::SeqCst);
            self.thread.take().unwrap().join().unwrap().unwrap()
        }
    }

    #[test]
    fn stale_depth_stops_at_the_deadline_and_recovery_waits_for_a_fresh_plan() {
        let mut h = Harness::new(false);
        h.run_frames(1.5);
        let moving = h.commands();
        assert!(
            moving.iter().any(|(c, _)| !c.stop && c.v > 0.05),
            "moving before the stall"
        );
        // The stall: watch the commands as they come.
        let stalled = Instant::now();
        let mut first_stop = None;
        while stalled.elapsed() < Duration::from_millis(600) {
            if let Ok(o) = h.out.recv_timeout(Duration::from_millis(5))
                && o.channel == h.cfg.lcm.channels.command
            {
                let c = msgs::VelocityCommand::decode(&o.bytes).unwrap();
                if c.stop && first_stop.is_none() {
                    first_stop = Some((stalled.elapsed(), c.stop_reasons));
                }
            }
        }
        let (after, reasons) = first_stop.expect("a stop after the depth stream stalled");
        assert!(reasons as u32 & reason::DEPTH_STALE != 0, "{reasons}");
        assert!(
            after >= Duration::from_millis(150) && after <= Duration::from_millis(260),
            "stop {after:?} after the last frame"
        );
        // Depth returns: no command planned before the stall goes out again; the first
        // moving command is planned on a frame sent after the stall.
        let first_fresh = h.frame();
        h.run_frames(0.5);
        let after_recovery = h.commands();
        let first_moving = after_recovery
            .iter()
            .find(|(c, _)| !c.stop && (c.v != 0.0 || c.w != 0.0))
            .map(|(c, _)| c.clone())
            .expect("moving again");
        assert!(
            first_moving.depth_utime >= first_fresh,
            "first moving command after recovery came from frame {} (fresh from {first_fresh})",
            first_moving.depth_utime
        );
        let summary = h.stop();
        assert_eq!(summary.stop_count, 1);
        assert_eq!(summary.stops[0], "depth stale");
    }

    #[test]
    fn estop_takes_effect_at_the_next_command_and_latches_until_start() {
        let mut h = Harness::new(true);
        h.run_frames(0.5);
        assert!(h.commands().iter().all(|(c, _)| c.stop), "not started");
        h.operator(msgs::OperatorCommand::START);
        h.run_frames(1.0);
        assert!(h.commands().iter().any(|(c, _)| !c.stop && c.v > 0.05));
        h.operator(msgs::OperatorCommand::ESTOP);
        let utime = h.frame();
        let cmds = h.commands();
        let planned = cmds
            .iter()
            .find(|(c, _)| c.depth_utime == utime)
            .map(|(c, _)| c.clone())
            .unwrap_or_else(|| {
                // The frame may still be in the loop's queue.
                std::thread::sleep(Duration::from_millis(50));
                h.commands()
                    .into_iter()
                    .find(|(c, _)| c.depth_utime == utime)
                    .unwrap()
                    .0
            });
        assert!(planned.stop, "{planned:?}");
        assert!(planned.stop_reasons as u32 & reason::ESTOP != 0);
        h.run_frames(0.5);
        assert!(h.commands().iter().all(|(c, _)| c.stop), "latched");
        h.operator(msgs::OperatorCommand::START);
        h.run_frames(1.0);
        assert!(h.commands().iter().any(|(c, _)| !c.stop), "re-armed");
        let summary = h.stop();
        assert_eq!(summary.malformed, [0; 6]);
    }

    #[test]
    fn the_serial_estop_stops_latches_and_rearms_only_with_a_heartbeat() {
        use crate::transport::estop::HEARTBEAT;
        use std::io::Write;
        let (mut master, slave) = serialport::TTYPort::pair().unwrap();
        let mut cfg = BridgeConfig::default();
        cfg.runtime.require_start = false;
        cfg.estop.enabled = true;
        cfg.estop.device = serialport::SerialPort::name(&slave).unwrap();
        let mut h = Harness::with(cfg);
        // Frames and heartbeats together, `secs` long.
        let drive = |h: &mut Harness, master: &mut serialport::TTYPort, secs: f64, beat: bool| {
            let start = Instant::now();
            while start.elapsed().as_secs_f64() < secs {
                h.frame();
                if beat {
                    master.write_all(&HEARTBEAT).unwrap();
                }
                std::thread::sleep(Duration::from_millis(33));
            }
        };
        drive(&mut h, &mut master, 0.6, false);
        let before = h.commands();
        assert!(
            before.iter().all(|(c, _)| c.stop),
            "no motion without a heartbeat"
        );
        assert!(
            before
                .iter()
                .any(|(c, _)| c.stop_reasons as u32 & reason::SERIAL_ESTOP != 0)
        );
        // The heartbeat arrives: the robot may go (the unhealthy start is not a latched trip).
        drive(&mut h, &mut master, 1.2, true);
        assert!(
            h.commands().iter().any(|(c, _)| !c.stop && c.v > 0.05),
            "moving"
        );
        // Heartbeat lost: stopped within the deadline plus a frame or two.
        drive(&mut h, &mut master, 0.6, false);
        let lost = h.commands();
        assert!(lost.last().unwrap().0.stop);
        assert!(lost.last().unwrap().0.stop_reasons as u32 & reason::SERIAL_ESTOP != 0);
        let stopped_after = lost
            .iter()
            .position(|(c, _)| c.stop)
            .expect("a stop after the heartbeat stopped");
        let moving_frames = lost[..stopped_after]
            .iter()
            .filter(|(c, _)| c.depth_utime != 0)
            .count();
        assert!(
            moving_frames <= 12,
            "stopped after {moving_frames} frames (0.3 s = 9 frames)"
        );
        // START while the heartbeat is missing does not re-arm.
        h.operator(msgs::OperatorCommand::START);
        drive(&mut h, &mut master, 0.3, false);
        assert!(
            h.commands().iter().all(|(c, _)| c.stop),
            "not re-armed without a heartbeat"
        );
        // The heartbeat is back, but the trip is latched until START.
        drive(&mut h, &mut master, 0.6, true);
        assert!(h.commands().iter().all(|(c, _)| c.stop), "latched");
        h.operator(msgs::OperatorCommand::START);
        drive(&mut h, &mut master, 1.0, true);
        assert!(
            h.commands().iter().any(|(c, _)| !c.stop && c.v > 0.05),
            "re-armed"
        );
        h.stop();
    }

    #[test]
    fn the_rc_command_link_mirrors_every_command_as_sticks() {
        let mut cfg = BridgeConfig::default();
        cfg.robot.link = LinkKind::RcCommand;
        cfg.robot.rc_command.forward_scale_mps = 0.8;
        cfg.robot.rc_command.yaw_scale_rps = 2.0;
        cfg.runtime.require_start = false;
        let mut h = Harness::with(cfg.clone());
        h.run_frames(1.5);
        let out_rx = std::mem::replace(&mut h.out, std::sync::mpsc::channel().1);
        h.stop();
        let (command, rc) = (&cfg.lcm.channels.command, &cfg.robot.rc_command.channel);
        let out: Vec<Outgoing> = out_rx
            .try_iter()
            .filter(|o| o.channel == *command || o.channel == *rc)
            .collect();
        // Each velocity command is followed by its rc_command_lcmt.
        assert!(out.len() > 40, "{}", out.len());
        assert_eq!(out.len() % 2, 0);
        let mut moving = 0;
        for pair in out.chunks(2) {
            assert_eq!((&pair[0].channel, &pair[1].channel), (command, rc));
            let c = msgs::VelocityCommand::decode(&pair[0].bytes).unwrap();
            let r = msgs::RcCommand::decode(&pair[1].bytes).unwrap();
            assert_eq!(r, msgs::RcCommand::velocity(c.v, c.w, 0.8, 2.0));
            assert!((f64::from(r.left_stick[1]) * 0.8 - c.v).abs() < 1e-6);
            assert!((-f64::from(r.right_stick[0]) * 2.0 - c.w).abs() < 1e-6);
            moving += usize::from(c.v > 0.05);
        }
        assert!(moving > 10, "the robot was driven: {moving}");
        // The exit stops are released sticks.
        let last = msgs::RcCommand::decode(&out[out.len() - 1].bytes).unwrap();
        assert_eq!(last, msgs::RcCommand::default());
    }

    #[test]
    fn the_go2_link_stands_moves_stops_and_damps_over_dds() {
        use crate::transport::go2::{Go2Endpoint, LOOPBACK, SportModeState, api_id};
        let domain = 71;
        let mut endpoint = Go2Endpoint::new(domain, &LOOPBACK).unwrap();
        let mut cfg = BridgeConfig::default();
        cfg.runtime.require_start = false;
        cfg.robot.link = LinkKind::Go2;
        cfg.robot.go2.domain_id = domain;
        cfg.robot.go2.networks = vec!["127.0.0.1".into()];
        let mut h = Harness::with(cfg);
        assert!(
            endpoint.wait_matched(Duration::from_secs(10)).unwrap(),
            "DDS match"
        );
        let mut requests = Vec::new();
        // The robot's odometry comes over DDS; the depth frames over the bus handlers.
        let run = |h: &mut Harness,
                   endpoint: &mut Go2Endpoint,
                   requests: &mut Vec<crate::transport::go2::Request>,
                   secs: f64,
                   depth: bool| {
            let start = Instant::now();
            while start.elapsed().as_secs_f64() < secs {
                let state = SportModeState {
                    position: [1.0, 2.0, 0.3],
                    ..Default::default()
                };
                endpoint.publish_state(&state).unwrap();
                if depth {
                    h.frame_depth_only();
                }
                requests.extend(endpoint.take_requests());
                std::thread::sleep(Duration::from_millis(33));
            }
        };
        run(&mut h, &mut endpoint, &mut requests, 2.5, true);
        let ids: Vec<i64> = requests.iter().map(|r| r.header.identity.api_id).collect();
        let first_move = ids.iter().position(|&a| a == api_id::MOVE).expect("Moves");
        // Stopped at start (no streams yet): StopMove; then BalanceStand before any Move.
        let stand = ids
            .iter()
            .position(|&a| a == api_id::BALANCE_STAND)
            .expect("BalanceStand");
        assert!(stand < first_move, "no Move before BalanceStand: {ids:?}");
        assert!(
            ids[..stand].iter().all(|&a| a == api_id::STOP_MOVE),
            "{ids:?}"
        );
        let moving = requests[first_move..]
            .iter()
            .filter(|r| r.header.identity.api_id == api_id::MOVE)
            .filter_map(|r| r.move_params().ok())
            .any(|p| p.x > 0.05);
        assert!(moving, "{ids:?}");
        // Depth stalls: StopMove.
        let before = requests.len();
        run(&mut h, &mut endpoint, &mut requests, 0.6, false);
        assert!(
            requests[before..]
                .iter()
                .any(|r| r.header.identity.api_id == api_id::STOP_MOVE),
            "StopMove after the depth stall"
        );
        // E-stop: Damp.
        h.operator(msgs::OperatorCommand::ESTOP);
        let before = requests.len();
        run(&mut h, &mut endpoint, &mut requests, 0.5, true);
        let after: Vec<i64> = requests[before..]
            .iter()
            .map(|r| r.header.identity.api_id)
            .collect();
        assert!(after.contains(&api_id::DAMP), "{after:?}");
        assert!(!after.contains(&api_id::MOVE), "{after:?}");
        let summary = h.stop();
        assert_eq!(summary.malformed, [0; 6]);
    }

    #[test]
    fn labels_are_truncated_on_a_character_boundary() {
        assert_eq!(label("goal".into()), "goal");
        let long = "é".repeat(100);
        let l = label(long);
        assert!(l.len() <= MAX_LABEL + 3 && l.ends_with("..."), "{l}");
    }

    #[test]
    fn percentiles_pick_nearest_ranks() {
        let v: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.5), 51.0);
        assert_eq!(percentile(&v, 0.99), 99.0);
        assert_eq!(percentile(&[], 0.5), 0.0);
    }

    #[test]
    fn stream_stats_report_age_rate_and_counts() {
        let c = StreamCounters::default();
        let t0 = Instant::now();
        for i in 0..10 {
            c.good(t0 + Duration::from_millis(100 * i));
        }
        c.malformed.fetch_add(2, Ordering::Relaxed);
        let s = c.stat("depth", t0 + Duration::from_millis(1000));
        assert_eq!(s.received, 10);
        assert_eq!(s.malformed, 2);
        assert!((s.age_s - 0.1).abs() < 1e-9);
        assert_eq!(s.rate_hz, 10.0);
        let none = StreamCounters::default().stat("rgb", t0);
        assert_eq!(none.age_s, -1.0);
        // Past the 5 s rate window the age still counts from the last message.
        let later = c.stat("depth", t0 + Duration::from_millis(20_900));
        assert!((later.age_s - 20.0).abs() < 1e-9, "{}", later.age_s);
        assert_eq!(later.rate_hz, 0.0);
    }
}
