//! The runtime's inputs: the LCM bus handlers, the stream accounting, and the state the
//! handlers share with the loops.
//!
//! Each handler checks the packet's size against `[lcm.limits]`, decodes it
//! ([`crate::msgs`], [`crate::convert`]), counts what is malformed or refused, and passes the
//! result on: depth frames, odometry and operator input go into the geometric loop's queue;
//! the latest RGB frame, pose and goal packet wait in single slots for the semantic loop.
//!
//! Nothing slow runs on the bus thread, so an e-stop never waits behind a decoder: RGB frames
//! are only checked here (size, encoding, byte count) and a JPEG is decoded by the semantic
//! loop, for the one frame per cycle it uses; goal packets are only size- and type-checked
//! here, and their signature check and image decoding run on the semantic loop's thread too.
//! E-stops also bump a counter the geometric loop reads before every command, so an e-stop
//! never waits behind other messages in the queue.
//!
//! Every packet a handler sees is counted once as received (it passed the size and type
//! checks), malformed (it did not) or refused (well-formed, but a depth frame whose
//! calibration is not the configured camera's, or a START or goal without a valid signature,
//! [`crate::safety::auth`]); a received one can later be counted once more as dropped (a full queue,
//! a newer packet in its slot), or as malformed or refused by the semantic loop.
//!
//! The streams that do not come from LCM have their own modules, with the same accounting:
//! [`ros2`] (a reader thread per ROS 2 stream of `[inputs]`; depth waits for its camera
//! info) and [`go2_video`] (`[inputs] rgb = "go2"`: the Go2's front camera, one
//! GetImageSample at the semantic rate).

pub(super) mod go2_video;
pub(super) mod ros2;

use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use semgeonav_core::geometry::health::check_calibration;
use semgeonav_core::geometry::{CalibrationMismatch, DepthFrame, Pose2};
use thiserror::Error;

use super::event::{Event, Goal, Input};
use crate::config::{BridgeConfig, InputSource};
use crate::convert;
use crate::msgs::{self, LcmMessage};
use crate::process::clock::Clock;
use crate::process::logging::LogLimit;
use crate::process::sync::lock;
use crate::safety::auth::{AuthError, Signed, Verifier};
use crate::safety::monitor::OperatorInput;
use crate::transport::estop::EstopEvent;
use crate::transport::lcm::Subscription;

/// Why an input packet was dropped as malformed.
#[derive(Debug, Error)]
pub(super) enum Malformed {
    /// Not a valid encoding of the channel's type.
    #[error(transparent)]
    Codec(#[from] msgs::CodecError),
    /// Not a valid CDR encoding of the ROS 2 topic's type.
    #[error("ROS 2 message: {0}")]
    Cdr(#[from] crate::transport::ros2::cdr::CdrError),
    /// Decoded, but unusable.
    #[error(transparent)]
    Input(#[from] convert::InputError),
    /// Larger than the channel's limit.
    #[error("{size} bytes, the limit is {limit}")]
    TooLarge {
        /// Packet size.
        size: usize,
        /// `[lcm.limits]` for the channel.
        limit: usize,
    },
    /// An operator command code the protocol does not define.
    #[error("unknown operator command {0}")]
    UnknownOperatorCommand(i8),
}

/// Why a well-formed input packet was refused.
#[derive(Debug, Error)]
pub(super) enum Refused {
    /// A depth frame whose calibration is not the configured camera's.
    #[error(transparent)]
    Calibration(#[from] CalibrationMismatch),
    /// A route goal that names no route the source can follow.
    #[error("route {name:?}: {why}")]
    Route {
        /// The route's name.
        name: String,
        /// Why (the cause chain).
        why: String,
    },
    /// A message that can make the robot move, without a valid signature.
    #[error("{kind} from {sender:?}: {why}")]
    Auth {
        /// `operator command`, `goal`.
        kind: &'static str,
        /// The claimed sender.
        sender: String,
        /// Why.
        why: AuthError,
    },
}

/// Why a handler passed nothing on.
#[derive(Debug, Error)]
pub(super) enum Rejected {
    /// Counted as malformed.
    #[error(transparent)]
    Malformed(#[from] Malformed),
    /// Counted as refused.
    #[error(transparent)]
    Refused(#[from] Refused),
}

impl From<msgs::CodecError> for Rejected {
    fn from(e: msgs::CodecError) -> Self {
        Self::Malformed(e.into())
    }
}

impl From<convert::InputError> for Rejected {
    fn from(e: convert::InputError) -> Self {
        Self::Malformed(e.into())
    }
}

impl From<CalibrationMismatch> for Rejected {
    fn from(e: CalibrationMismatch) -> Self {
        Self::Refused(e.into())
    }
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

/// The streams' names in telemetry, in [`Stream`] order.
pub(super) const STREAM_NAMES: [&str; 6] =
    ["depth", "rgb", "state", "candidates", "goal", "operator"];
/// The telemetry stream of commands handed to the robot (after the input streams).
pub const LINK_STREAM: &str = "robot_link";
/// Arrival times kept per stream for the rate.
const ARRIVALS_KEPT: usize = 512;
/// Longest goal name or operator source kept, bytes.
pub(super) const MAX_LABEL: usize = 128;

/// Counters of one stream.
#[derive(Debug, Default)]
pub(super) struct StreamCounters {
    pub(super) received: AtomicU64,
    pub(super) malformed: AtomicU64,
    pub(super) dropped: AtomicU64,
    pub(super) refused: AtomicU64,
    arrivals: Mutex<VecDeque<Instant>>,
    last: Mutex<Option<Instant>>,
}

impl StreamCounters {
    /// Counts a good message that arrived `at`.
    pub(super) fn good(&self, at: Instant) {
        self.received.fetch_add(1, Ordering::Relaxed);
        *lock(&self.last) = Some(at);
        let mut a = lock(&self.arrivals);
        a.push_back(at);
        while a.len() > ARRIVALS_KEPT {
            a.pop_front();
        }
    }

    /// Counts a malformed message of the stream `name` and logs why, at most once per
    /// `limit`'s period.
    pub(super) fn malformed(
        &self,
        name: &str,
        why: &dyn std::error::Error,
        limit: &mut LogLimit,
        now: Instant,
    ) {
        self.malformed.fetch_add(1, Ordering::Relaxed);
        if limit.allow(now).is_some() {
            tracing::warn!(
                stream = name,
                "dropped a malformed message: {}",
                semgeonav_core::error::chain(why)
            );
        }
    }

    /// Counts a refused message of the stream `name` and logs why (the claimed sender
    /// included), at most once per `limit`'s period.
    pub(super) fn refused(&self, name: &str, why: &Refused, limit: &mut LogLimit, now: Instant) {
        self.refused.fetch_add(1, Ordering::Relaxed);
        if let Some(held) = limit.allow(now) {
            tracing::warn!(
                stream = name,
                held_back = held,
                "refused a message: {}",
                semgeonav_core::error::chain(why)
            );
        }
    }

    /// Counts `why` as malformed or refused.
    pub(super) fn rejected(
        &self,
        name: &str,
        why: &Rejected,
        logs: &mut (LogLimit, LogLimit),
        now: Instant,
    ) {
        match why {
            Rejected::Malformed(m) => self.malformed(name, m, &mut logs.0, now),
            Rejected::Refused(r) => self.refused(name, r, &mut logs.1, now),
        }
    }

    /// Age, rate over the last second and counts at `now`, for telemetry.
    pub(super) fn stat(&self, name: &str, now: Instant) -> msgs::StreamStat {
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
            refused: self.refused.load(Ordering::Relaxed) as i64,
        }
    }
}

/// The latest RGB frame as it arrived (a JPEG is decoded only by the semantic loop, and only
/// the frame it uses), the odometry pose when it arrived, and its arrival time.
#[derive(Debug, Clone)]
pub(super) struct RgbSlot {
    pub(super) msg: Arc<msgs::RgbImage>,
    pub(super) pose: Option<Pose2>,
    pub(super) at: Instant,
    /// Whether the semantic loop took it (a frame replaced before that is dropped).
    pub(super) used: bool,
}

impl RgbSlot {
    /// A frame just arrived, not yet taken.
    pub(super) fn new(msg: Arc<msgs::RgbImage>, pose: Option<Pose2>, at: Instant) -> Self {
        Self {
            msg,
            pose,
            at,
            used: false,
        }
    }
}

/// State shared between the bus handlers, the semantic loop, the robot link and the
/// geometric loop.
pub(super) struct Shared {
    pub(super) streams: [StreamCounters; 6],
    /// Commands handed to the robot: LCM velocity commands, or Go2 requests written
    /// (malformed: writes that failed).
    pub(super) link: StreamCounters,
    pub(super) rgb: Mutex<Option<RgbSlot>>,
    pub(super) pose: Mutex<Option<Pose2>>,
    pub(super) goal: Mutex<Option<Goal>>,
    /// The newest goal packet not yet looked at by the semantic loop (checked for size and
    /// type only).
    pub(super) goal_packet: Mutex<Option<Vec<u8>>>,
    /// Checks the signatures of STARTs and goals.
    pub(super) auth: Mutex<Verifier>,
    /// E-stops received so far: set by the bus thread the moment one arrives, read by the
    /// geometric loop before every command.
    pub(super) estops: AtomicU64,
    /// Serial e-stop trips so far (the same fast path).
    pub(super) serial_trips: AtomicU64,
    /// Set when the runtime ends: the other threads finish.
    pub(super) stop: AtomicBool,
    /// A signed RECORD_START (route name, spacing) or RECORD_STOP (`None`) for the semantic
    /// loop, which records routes.
    pub(super) record_request: Mutex<Option<Option<(String, f64)>>>,
    /// The route being recorded and its nodes so far, for telemetry.
    pub(super) recording: Mutex<Option<(String, usize)>>,
    /// The field log, for inputs that do not come over LCM (whose handlers log the packets
    /// themselves: see [`Shared::note_depth`] and its kin) and the semantic loop's
    /// operations.
    pub(super) log: Option<super::journal::InputLog>,
    /// The live Foxglove view (`[foxglove]`), for the same inputs.
    pub(super) live: Option<Arc<crate::foxglove::live::LiveView>>,
}

impl Shared {
    /// Puts the newest RGB frame in the slot; one the semantic loop never took is dropped and
    /// counted so (`rgb` stream, `dropped`).
    pub(super) fn put_rgb(&self, slot: RgbSlot) {
        let old = lock(&self.rgb).replace(slot);
        if old.is_some_and(|o| !o.used) {
            self.streams[Stream::Rgb as usize]
                .dropped
                .fetch_add(1, Ordering::Relaxed);
        }
    }

    /// The state of a runtime whose STARTs and goals `auth` checks.
    pub(super) fn new(auth: Verifier) -> Self {
        Self {
            streams: Default::default(),
            link: StreamCounters::default(),
            rgb: Mutex::new(None),
            pose: Mutex::new(None),
            goal: Mutex::new(None),
            goal_packet: Mutex::new(None),
            auth: Mutex::new(auth),
            estops: AtomicU64::new(0),
            serial_trips: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            record_request: Mutex::new(None),
            recording: Mutex::new(None),
            log: None,
            live: None,
        }
    }

    /// Whether anything takes the inputs that do not come over LCM (the field log, the
    /// live view).
    pub(super) fn noting(&self) -> bool {
        self.log.is_some() || self.live.is_some()
    }

    /// A depth frame from elsewhere (ROS 2) to the field log and the live view.
    pub(super) fn note_depth(&self, frame: &DepthFrame, utime: i64) {
        if let Some(log) = &self.log {
            log.depth(frame, utime);
        }
        if let Some(live) = &self.live {
            live.depth(frame, utime);
        }
    }

    /// A colour frame from elsewhere (ROS 2, the Go2) to the field log and the live view.
    pub(super) fn note_rgb(&self, msg: &Arc<crate::msgs::RgbImage>) {
        if let Some(log) = &self.log {
            log.rgb(msg);
        }
        if let Some(live) = &self.live {
            live.rgb(msg);
        }
    }

    /// Odometry from elsewhere (ROS 2, the Go2) to the field log and the live view.
    pub(super) fn note_state(&self, msg: &crate::msgs::RobotState) {
        if let Some(log) = &self.log {
            log.state(msg);
        }
        if let Some(live) = &self.live {
            live.state(msg);
        }
    }

    /// Counts a good message of `stream` and passes its event on. Operator input and goal
    /// changes are rare and must not be lost: they wait for room in the queue (the geometric
    /// loop drains it at every wake-up); sensor data is dropped instead when it is full.
    pub(super) fn deliver(
        &self,
        stream: Stream,
        at: Instant,
        event: Option<Event>,
        tx: &SyncSender<Event>,
    ) {
        let counters = &self.streams[stream as usize];
        counters.good(at);
        let lost = match event {
            Some(e @ Event::Input(Input::Operator(..) | Input::Goal(..))) => tx.send(e).is_err(),
            Some(e) => matches!(tx.try_send(e), Err(TrySendError::Full(_))),
            None => false,
        };
        if lost {
            counters.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    /// Passes a serial e-stop event on: a trip bumps the fast-path counter first.
    pub(super) fn serial_estop(&self, e: EstopEvent, tx: &SyncSender<Event>) {
        let n = match e {
            EstopEvent::Tripped(_) => self.serial_trips.fetch_add(1, Ordering::SeqCst) + 1,
            EstopEvent::Healthy(_) => 0,
        };
        // Rare and never to be lost: wait for room in the queue.
        let _ = tx.send(Input::Estop(e, n).into());
    }
}

/// `text`, cut to [`MAX_LABEL`] bytes on a character boundary.
pub(super) fn label(text: String) -> String {
    if text.len() <= MAX_LABEL {
        return text;
    }
    let mut end = MAX_LABEL;
    while !text.is_char_boundary(end) {
        end -= 1;
    }
    format!("{}...", &text[..end])
}

/// Checks `packet`, the signed message `msg` received on `channel`, with `shared`'s verifier
/// at `now_utime`.
pub(super) fn verify<T: Signed>(
    shared: &Shared,
    channel: &str,
    packet: &[u8],
    msg: &T,
    now_utime: i64,
) -> Result<(), Refused> {
    lock(&shared.auth)
        .verify(channel, packet, msg, now_utime)
        .map_err(|why| Refused::Auth {
            kind: T::KIND,
            sender: label(msg.source().to_owned()),
            why,
        })
}

/// The bus handlers: one per input channel of `cfg` whose stream comes from LCM
/// (`[inputs]`); signatures are checked against `clock`'s wall-clock time.
pub(super) fn subscriptions(
    cfg: &BridgeConfig,
    shared: &Arc<Shared>,
    tx: &SyncSender<Event>,
    clock: &Arc<dyn Clock>,
) -> Vec<Subscription> {
    let ch = &cfg.lcm.channels;
    let limits = &cfg.lcm.limits;
    let camera = cfg.planner.camera.clone();
    let tolerance = cfg.safety.calibration.clone();
    let handler =
        |channel: &str, stream, limit, decode| handler(shared, tx, channel, stream, limit, decode);
    let operator_channel = ch.operator.clone();
    let image_side = limits.image_side;
    let clock = Arc::clone(clock);
    let from_lcm = |source: InputSource| source == InputSource::Lcm;
    let (depth, rgb, state) = (
        from_lcm(cfg.inputs.depth),
        from_lcm(cfg.inputs.rgb),
        from_lcm(cfg.inputs.state),
    );
    let subs = vec![
        handler(
            &ch.depth,
            Stream::Depth,
            limits.depth_bytes,
            Box::new(move |m, at, _| {
                let msg = msgs::DepthImage::decode(m)?;
                let frame = convert::depth_frame(&msg)?;
                // The configured camera is the truth: a frame that says otherwise is refused.
                check_calibration(&frame, &camera.intrinsics, &camera.mount, &tolerance)?;
                Ok(Some(Event::Depth(Box::new(frame), msg.utime, at)))
            }),
        ),
        handler(
            &ch.rgb,
            Stream::Rgb,
            limits.rgb_bytes,
            Box::new(move |m, at, shared| {
                let msg = msgs::RgbImage::decode(m)?;
                // No image decoding on the bus thread: an e-stop behind this frame must not
                // wait for a JPEG decoder.
                convert::check_rgb_message(&msg, image_side)?;
                let pose = *lock(&shared.pose);
                shared.put_rgb(RgbSlot::new(Arc::new(msg), pose, at));
                Ok(None)
            }),
        ),
        handler(
            &ch.state,
            Stream::State,
            limits.small_bytes,
            Box::new(|m, at, shared| {
                let msg = msgs::RobotState::decode(m)?;
                let pose = convert::pose(&msg)?;
                *lock(&shared.pose) = Some(pose);
                Ok(Some(Input::State(pose, at).into()))
            }),
        ),
        handler(
            &ch.goal,
            Stream::Goal,
            limits.goal_bytes,
            Box::new(|m, _, shared| {
                // Only the type here: the signature (a hash over up to megabytes) and the
                // image are checked by the semantic loop, off the bus thread.
                msgs::GoalSelection::read_fingerprint(&mut msgs::Reader::new(m))?;
                let replaced = lock(&shared.goal_packet).replace(m.to_vec());
                if replaced.is_some() {
                    // A newer goal packet took the place of one never looked at.
                    shared.streams[Stream::Goal as usize]
                        .dropped
                        .fetch_add(1, Ordering::Relaxed);
                }
                Ok(None)
            }),
        ),
        handler(
            &ch.operator,
            Stream::Operator,
            limits.small_bytes,
            Box::new(move |m, _, shared| {
                let msg = msgs::OperatorCommand::decode(m)?;
                let input = match msg.command {
                    msgs::OperatorCommand::START => OperatorInput::Start,
                    msgs::OperatorCommand::STOP => OperatorInput::Stop,
                    msgs::OperatorCommand::ESTOP => OperatorInput::Estop,
                    c @ (msgs::OperatorCommand::RECORD_START
                    | msgs::OperatorCommand::RECORD_STOP) => {
                        // Recording writes files on the robot: only the operator may.
                        verify(shared, &operator_channel, m, &msg, clock.utime())?;
                        let request = (c == msgs::OperatorCommand::RECORD_START)
                            .then(|| (msg.route.clone(), msg.spacing_m));
                        *lock(&shared.record_request) = Some(request);
                        return Ok(None);
                    }
                    other => return Err(Malformed::UnknownOperatorCommand(other).into()),
                };
                // Anyone may stop the robot; only the operator may start it.
                let checked = verify(shared, &operator_channel, m, &msg, clock.utime());
                let source = match checked {
                    Ok(()) => label(msg.source),
                    Err(e) if input == OperatorInput::Start => return Err(e.into()),
                    Err(Refused::Auth { sender, why, .. }) => {
                        format!("{sender} (unverified: {why})")
                    }
                    Err(e) => format!("{} (unverified: {e})", label(msg.source)),
                };
                let n = if input == OperatorInput::Estop {
                    shared.estops.fetch_add(1, Ordering::SeqCst) + 1
                } else {
                    0
                };
                Ok(Some(Input::Operator(input, source, n).into()))
            }),
        ),
    ];
    // A stream from another source is not read from LCM at all: nobody on the bus can feed
    // it.
    let keep = [depth, rgb, state, true, true];
    subs.into_iter()
        .zip(keep)
        .filter_map(|(s, k)| k.then_some(s))
        .collect()
}

/// Decodes one packet into the event to pass on (if any).
type Decode = Box<dyn Fn(&[u8], Instant, &Shared) -> Result<Option<Event>, Rejected> + Send>;

fn handler(
    shared: &Arc<Shared>,
    tx: &SyncSender<Event>,
    channel: &str,
    stream: Stream,
    limit: usize,
    decode: Decode,
) -> Subscription {
    let shared = Arc::clone(shared);
    let tx = tx.clone();
    let name = STREAM_NAMES[stream as usize];
    let mut logs = (
        LogLimit::new(Duration::from_secs(1)),
        LogLimit::new(Duration::from_secs(1)),
    );
    Subscription::new(channel, move |bytes: &[u8], at: Instant| {
        let counters = &shared.streams[stream as usize];
        let result = if bytes.len() > limit {
            Err(Malformed::TooLarge {
                size: bytes.len(),
                limit,
            }
            .into())
        } else {
            decode(bytes, at, &shared)
        };
        match result {
            Ok(event) => shared.deliver(stream, at, event, &tx),
            Err(why) => counters.rejected(name, &why, &mut logs, at),
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn labels_are_truncated_on_a_character_boundary() {
        assert_eq!(label("goal".into()), "goal");
        let long = "é".repeat(100);
        let l = label(long);
        assert!(l.len() <= MAX_LABEL + 3 && l.ends_with("..."), "{l}");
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
