//! The runtime's field log (`[log]`): every input message as it arrived (on its channel,
//! as received), every output (commands, telemetry, robot-link requests) and each step of
//! the geometric loop with every reading of its clock and the inputs it handled, so that a
//! replay ([`super::replay`]) feeds the same loop the same inputs at the same times.
//!
//! Recording never waits: [`EventLog::record`] copies and queues, and drops (counted in the
//! `field_log` telemetry stream) when the disk is behind.

use std::sync::Arc;
use std::time::Instant;

use semgeonav_core::geometry::{DepthFrame, Pose2};
use semgeonav_core::semantic::source::{RouteStatus, SourceError};
use semgeonav_core::semantic::topomap::TopoStep;

use super::event::{CandidateSet, Event, Input};
use crate::fieldlog::file::EventLog;
use crate::fieldlog::{LINK_CHANNEL, LOOP_CHANNEL, SEMANTIC_CHANNEL};
use crate::msgs::{LcmMessage, LogInfo, LoopEvent, LoopStep, SemanticOp};
use crate::process::clock::{Clock, TapeClock, at_ns, ns_since};
use crate::safety::monitor::OperatorInput;
use crate::safety::robot_health::Health;
use crate::transport::estop::{EstopEvent, Trip};

/// The telemetry stream of the field log: records written (`received`) and dropped.
pub const LOG_STREAM: &str = "field_log";

/// The log of the inputs that do not come over LCM.
pub(super) struct InputLog {
    pub(super) log: Arc<EventLog>,
    /// The depth channel's name (`lcm.channels.depth`).
    pub(super) depth_channel: String,
    /// The RGB channel's name (`lcm.channels.rgb`).
    pub(super) rgb_channel: String,
    /// The robot state channel's name (`lcm.channels.state`).
    pub(super) state_channel: String,
    /// The next semantic op's `seq`.
    semantic_seq: std::sync::atomic::AtomicI64,
}

impl InputLog {
    /// Logs a request written to the robot over DDS or ROS 2.
    pub(super) fn link_request(&self, request: crate::msgs::LinkRequest) {
        self.message(LINK_CHANNEL, request.utime, &request);
    }

    /// Logs `msg` on `channel` at `utime`; one that does not encode counts as dropped.
    fn message(&self, channel: &str, utime: i64, msg: &impl LcmMessage) {
        match msg.encode() {
            Ok(bytes) => self.log.record(channel, utime, &bytes),
            Err(_) => {
                let stats = self.log.stats();
                stats
                    .dropped
                    .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
        }
    }

    /// Logs a depth frame that came from elsewhere (ROS 2) as the `depth_image_t` it stands
    /// for, on the depth channel, queued before the loop sees it (so before the step that
    /// plans on it): the caller pays one copy of the frame; the message is built and encoded
    /// on the log's writer thread.
    pub(super) fn depth(&self, frame: &DepthFrame, utime: i64) {
        let frame = frame.clone();
        let size = (frame.width() as u64) * u64::from(frame.height()) * 2 + 128;
        self.log.record_with(
            &self.depth_channel,
            crate::process::clock::utime_now(),
            size,
            move || {
                crate::convert::depth_message(&frame, utime, 0)
                    .encode()
                    .ok()
            },
        );
    }

    /// The log of the inputs that do not come over LCM, on `log`, with the channels of
    /// `channels`.
    pub(super) fn new(log: &Arc<EventLog>, channels: &crate::config::Channels) -> Self {
        Self {
            log: Arc::clone(log),
            depth_channel: channels.depth.clone(),
            rgb_channel: channels.rgb.clone(),
            state_channel: channels.state.clone(),
            semantic_seq: std::sync::atomic::AtomicI64::new(0),
        }
    }

    /// Logs a colour frame that came from elsewhere (ROS 2, the Go2's video service) as the
    /// `rgb_image_t` it became, on the RGB channel, before the semantic loop can take it:
    /// the caller pays a reference count; the message is encoded on the log's thread.
    pub(super) fn rgb(&self, msg: &Arc<crate::msgs::RgbImage>) {
        let msg = Arc::clone(msg);
        let size = msg.data.len() as u64 + 64;
        self.log.record_with(
            &self.rgb_channel,
            crate::process::clock::utime_now(),
            size,
            move || msg.encode().ok(),
        );
    }

    /// Logs what the semantic loop did with its candidate source, in the order it did it.
    /// The message (with its images: a route's nodes, a goal image) is built and encoded on
    /// the log's thread.
    pub(super) fn semantic(&self, utime: i64, op: SemanticRecord) {
        let size = op.size();
        let seq = self
            .semantic_seq
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.log
            .record_with(SEMANTIC_CHANNEL, utime, size, move || {
                op.message(utime, seq).encode().ok()
            });
    }

    /// Logs odometry that came from elsewhere (ROS 2, the Go2's SportModeState) as the
    /// `robot_state_t` it stands for, on the state channel.
    pub(super) fn state(&self, msg: &crate::msgs::RobotState) {
        self.message(&self.state_channel, crate::process::clock::utime_now(), msg);
    }
}

/// One thing the semantic loop did with its candidate source (a `semantic_op_t`).
#[derive(Debug, Clone, PartialEq)]
pub(super) enum SemanticRecord {
    /// `reset(seed)`.
    Reset(u64),
    /// `set_route`: the route's name, its nodes (none: back to goal images) and the
    /// destination.
    Route(String, Vec<semgeonav_core::image::RgbImage>, Option<usize>),
    /// A new goal (its id) and its image, the observations' goal image from now on.
    Goal(i64, Option<semgeonav_core::image::RgbImage>),
    /// `propose` about to be called: the cycle's number, the observation's time and pose,
    /// the RGB frame observed (its message's utime and seq).
    Cycle {
        /// The cycle's number.
        number: i64,
        /// Seconds since the source started.
        time_s: f64,
        /// The pose of the candidates' frame.
        pose: Pose2,
        /// The RGB frame's message: utime, seq.
        rgb: Option<(i64, i64)>,
    },
}

impl SemanticRecord {
    /// About how many bytes its message takes.
    fn size(&self) -> u64 {
        let images: u64 = match self {
            Self::Route(_, nodes, _) => nodes.iter().map(|n| n.data.len() as u64 + 40).sum(),
            Self::Goal(_, Some(image)) => image.data.len() as u64 + 40,
            _ => 0,
        };
        images + 160
    }

    /// Its `semantic_op_t`, stamped `utime`, the run's op number `seq`.
    pub(super) fn message(&self, utime: i64, seq: i64) -> SemanticOp {
        let image = |img: &semgeonav_core::image::RgbImage| crate::convert::rgb_message(img, 0, 0);
        let mut op = SemanticOp {
            utime,
            seq,
            destination: -1,
            ..SemanticOp::default()
        };
        match self {
            Self::Reset(seed) => {
                op.kind = SemanticOp::RESET;
                // The seed's bits as they are: a u64 seed goes through an int64_t.
                op.number = *seed as i64;
            }
            Self::Route(name, nodes, destination) => {
                op.kind = SemanticOp::ROUTE;
                op.text.clone_from(name);
                op.images = nodes.iter().map(image).collect();
                op.destination = index(*destination);
            }
            Self::Goal(id, img) => {
                op.kind = SemanticOp::GOAL;
                op.number = *id;
                op.images = img.iter().map(image).collect();
            }
            Self::Cycle {
                number,
                time_s,
                pose,
                rgb,
            } => {
                op.kind = SemanticOp::CYCLE;
                op.number = *number;
                op.time_s = *time_s;
                op.pose = pose3(pose);
                op.has_rgb = rgb.is_some();
                (op.rgb_utime, op.rgb_seq) = rgb.unwrap_or((0, 0));
            }
        }
        op
    }
}

/// What the geometric loop decided on the frame of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct FrameOutcome {
    /// The frame's capture time, µs.
    pub(super) depth_utime: i64,
    /// The candidate selected (-1: none was planned on).
    pub(super) selected: i32,
    /// The command sent for it.
    pub(super) command: semgeonav_core::control::Command,
    /// Its stop reasons.
    pub(super) reasons: u32,
}

/// The geometric loop's side of the log.
pub(super) struct Journal {
    log: Arc<EventLog>,
    /// The loop's clock, which writes its readings down.
    tape: Arc<TapeClock>,
    /// The clock behind the tape, for the records' own stamps (not part of any step).
    inner: Arc<dyn Clock>,
    number: i64,
    encode_failed: bool,
}

impl Journal {
    pub(super) fn new(log: Arc<EventLog>, tape: Arc<TapeClock>, inner: Arc<dyn Clock>) -> Self {
        Self {
            log,
            tape,
            inner,
            number: 0,
            encode_failed: false,
        }
    }

    /// The log's counters as a telemetry stream: records written and dropped.
    pub(super) fn stream_stat(&self) -> crate::msgs::StreamStat {
        let stats = self.log.stats();
        crate::msgs::StreamStat {
            name: LOG_STREAM.to_owned(),
            age_s: -1.0,
            received: stats.written.load(std::sync::atomic::Ordering::Relaxed) as i64,
            dropped: stats.dropped.load(std::sync::atomic::Ordering::Relaxed) as i64,
            ..crate::msgs::StreamStat::default()
        }
    }

    /// Forgets the readings made outside a step (the loop's own wait for its queue).
    pub(super) fn discard(&self) {
        let _ = self.tape.take();
    }

    /// Logs one step: its readings so far, `events` (in the order handled), the fast-path
    /// counters and what it decided on its frame.
    pub(super) fn record(
        &mut self,
        kind: i8,
        events: Vec<LoopEvent>,
        counters: (u64, u64),
        frame: Option<FrameOutcome>,
        link: &super::link::Delivery,
    ) {
        let (readings_ns, utimes) = self.tape.take();
        let utime = self.inner.utime();
        let mut step = step_record(
            utime,
            self.number,
            kind,
            (readings_ns, utimes),
            events,
            counters,
            frame,
        );
        step.link_state = link.state.wire();
        step.link_detail.clone_from(&link.detail);
        self.number += 1;
        match step.encode() {
            Ok(bytes) => self.log.record(LOOP_CHANNEL, utime, &bytes),
            Err(e) => {
                if !self.encode_failed {
                    self.encode_failed = true;
                    tracing::error!("field log: cannot encode a loop step: {e}");
                }
            }
        }
    }
}

/// A `loop_step_t`.
pub(super) fn step_record(
    utime: i64,
    number: i64,
    kind: i8,
    (readings_ns, utimes): (Vec<i64>, Vec<i64>),
    events: Vec<LoopEvent>,
    (estops, trips): (u64, u64),
    frame: Option<FrameOutcome>,
) -> LoopStep {
    let f = frame.unwrap_or(FrameOutcome {
        depth_utime: 0,
        selected: -1,
        command: semgeonav_core::control::Command::STOP,
        reasons: 0,
    });
    LoopStep {
        utime,
        number,
        kind,
        readings_ns,
        utimes,
        estops: estops as i64,
        serial_trips: trips as i64,
        events,
        depth_utime: f.depth_utime,
        selected: f.selected,
        v: f.command.v,
        w: f.command.w,
        stop_reasons: f.reasons as i32,
        ..LoopStep::default()
    }
}

/// The log's first message.
pub(super) fn info(
    utime: i64,
    cfg: &crate::config::BridgeConfig,
    source: &str,
    needs_goal: bool,
) -> LogInfo {
    LogInfo {
        utime,
        version: env!("CARGO_PKG_VERSION").to_owned(),
        config: toml::to_string(cfg).unwrap_or_default(),
        source: source.to_owned(),
        needs_goal,
    }
}

fn pose3(p: &Pose2) -> [f64; 3] {
    [p.x, p.y, p.yaw]
}

pub(super) fn pose2(p: [f64; 3]) -> Pose2 {
    Pose2 {
        x: p[0],
        y: p[1],
        yaw: p[2],
    }
}

fn index(n: Option<usize>) -> i32 {
    n.map_or(-1, |n| i32::try_from(n).unwrap_or(i32::MAX))
}

fn usize_of(n: i32) -> usize {
    usize::try_from(n).unwrap_or(0)
}

/// `event` as the loop handles it, times as ns since `epoch`.
pub(super) fn loop_event(event: &Event, epoch: Instant) -> LoopEvent {
    let ns = |at: Instant| ns_since(epoch, at);
    let mut e = LoopEvent::default();
    match event {
        Event::Depth(_, utime, at) => {
            e.kind = LoopEvent::DEPTH;
            e.utime = *utime;
            e.at_ns = ns(*at);
        }
        Event::Input(input) => match input {
            Input::State(pose, at) => {
                e.kind = LoopEvent::STATE;
                e.pose = pose3(pose);
                e.at_ns = ns(*at);
            }
            Input::Operator(op, source, n) => {
                e.kind = LoopEvent::OPERATOR;
                e.code = match op {
                    OperatorInput::Start => LoopEvent::START,
                    OperatorInput::Stop => LoopEvent::STOP,
                    OperatorInput::Estop => LoopEvent::ESTOP,
                };
                e.text.clone_from(source);
                e.number = *n as i64;
            }
            Input::Goal(id, name) => {
                e.kind = LoopEvent::GOAL;
                e.number = *id;
                e.text.clone_from(name);
            }
            Input::Candidates(set, at) => {
                e.kind = LoopEvent::CANDIDATES;
                e.at_ns = ns(*at);
                candidates_into(set, &mut e);
            }
            Input::SemanticError(err, cycle, at) => {
                e.kind = LoopEvent::SEMANTIC_ERROR;
                e.text = semgeonav_core::error::chain(err);
                e.cycle = *cycle;
                e.at_ns = ns(*at);
            }
            Input::Estop(EstopEvent::Tripped(trip), n) => {
                e.kind = LoopEvent::ESTOP_TRIPPED;
                e.number = *n as i64;
                e.code = match trip {
                    Trip::StopPressed => LoopEvent::TRIP_STOP_PRESSED,
                    Trip::HeartbeatLost => LoopEvent::TRIP_HEARTBEAT_LOST,
                    Trip::PortLost(why) => {
                        e.text.clone_from(why);
                        LoopEvent::TRIP_PORT_LOST
                    }
                };
            }
            Input::Estop(EstopEvent::Healthy(h), _) => {
                e.kind = LoopEvent::ESTOP_HEALTHY;
                e.code = i8::from(*h);
            }
            Input::Note(text) => {
                e.kind = LoopEvent::NOTE;
                e.text.clone_from(text);
            }
            Input::Health(h, at) => {
                e.kind = LoopEvent::HEALTH;
                e.at_ns = ns(*at);
                e.soc_pct = h.soc_pct;
                e.voltage_v = h.voltage_v;
                e.current_a = h.current_a;
                e.motor_max_c = h.motor_max_c;
                e.motor_max_index = index(Some(h.motor_max_index));
                e.foot_force = h.foot_force;
            }
        },
    }
    e
}

fn candidates_into(set: &CandidateSet, e: &mut LoopEvent) {
    e.number = set.goal_id;
    e.cycle = set.cycle;
    e.pose = pose3(&set.pose);
    for t in &set.trajectories {
        e.candidate_len
            .push(i32::try_from(t.len()).unwrap_or(i32::MAX));
        for p in t {
            e.x.push(p.x);
            e.y.push(p.y);
        }
    }
    e.has_distance = set.distance.is_some();
    e.distance = set.distance.unwrap_or(0.0);
    e.reached = set.reached;
    e.cycle_ms = set.cycle_ms;
    if let Some((name, status)) = &set.route {
        e.route.clone_from(name);
        e.route_nodes = index(Some(status.nodes));
        e.route_destination = index(Some(status.destination));
        e.route_closest = index(status.step.map(|s| s.closest));
        e.route_subgoal = index(status.step.map(|s| s.subgoal));
        e.route_distance = status.step.map_or(0.0, |s| s.distance);
        e.route_in_reach = status.step.is_some_and(|s| s.in_reach);
        e.window_first = index(Some(status.window_first));
        e.window_distances.clone_from(&status.window_distances);
    }
}

/// Why a logged input cannot be handed to the loop again.
#[derive(Debug, thiserror::Error)]
pub enum EventError {
    /// A depth event whose frame is not in the log (dropped by a full disk, or cut off).
    #[error("the depth frame of {0} µs is not in the log")]
    MissingDepth(i64),
    /// An event kind this bridge does not know.
    #[error("unknown loop event kind {0}")]
    Kind(i8),
    /// Candidates whose lengths do not add up to their points.
    #[error("candidate lengths do not match their {0} points")]
    Candidates(usize),
}

/// The event `e` stood for, at times `epoch` + its ns; a depth frame comes from `depth`.
pub(super) fn event_of(
    e: &LoopEvent,
    epoch: Instant,
    depth: &mut dyn FnMut(i64) -> Option<Box<DepthFrame>>,
) -> Result<Event, EventError> {
    let at = at_ns(epoch, e.at_ns);
    Ok(match e.kind {
        LoopEvent::DEPTH => {
            let frame = depth(e.utime).ok_or(EventError::MissingDepth(e.utime))?;
            Event::Depth(frame, e.utime, at)
        }
        LoopEvent::STATE => Input::State(pose2(e.pose), at).into(),
        LoopEvent::OPERATOR => {
            let op = match e.code {
                LoopEvent::START => OperatorInput::Start,
                LoopEvent::STOP => OperatorInput::Stop,
                _ => OperatorInput::Estop,
            };
            Input::Operator(op, e.text.clone(), e.number.max(0) as u64).into()
        }
        LoopEvent::GOAL => Input::Goal(e.number, e.text.clone()).into(),
        LoopEvent::CANDIDATES => Input::Candidates(Box::new(candidate_set(e)?), at).into(),
        LoopEvent::SEMANTIC_ERROR => {
            Input::SemanticError(SourceError::Logged(e.text.clone()), e.cycle, at).into()
        }
        LoopEvent::ESTOP_TRIPPED => {
            let trip = match e.code {
                LoopEvent::TRIP_STOP_PRESSED => Trip::StopPressed,
                LoopEvent::TRIP_HEARTBEAT_LOST => Trip::HeartbeatLost,
                _ => Trip::PortLost(e.text.clone()),
            };
            Input::Estop(EstopEvent::Tripped(trip), e.number.max(0) as u64).into()
        }
        LoopEvent::ESTOP_HEALTHY => Input::Estop(EstopEvent::Healthy(e.code != 0), 0).into(),
        LoopEvent::NOTE => Input::Note(e.text.clone()).into(),
        LoopEvent::HEALTH => Input::Health(
            Health {
                soc_pct: e.soc_pct,
                voltage_v: e.voltage_v,
                current_a: e.current_a,
                motor_max_c: e.motor_max_c,
                motor_max_index: usize_of(e.motor_max_index),
                foot_force: e.foot_force,
            },
            at,
        )
        .into(),
        other => return Err(EventError::Kind(other)),
    })
}

fn candidate_set(e: &LoopEvent) -> Result<CandidateSet, EventError> {
    let total: usize = e.candidate_len.iter().map(|&n| usize_of(n)).sum();
    if total != e.x.len() || e.x.len() != e.y.len() {
        return Err(EventError::Candidates(e.x.len()));
    }
    let mut trajectories = Vec::with_capacity(e.candidate_len.len());
    let mut k = 0;
    for &n in &e.candidate_len {
        let n = usize_of(n);
        trajectories.push(
            (k..k + n)
                .map(|i| semgeonav_core::Vec2::new(e.x[i], e.y[i]))
                .collect(),
        );
        k += n;
    }
    let route = (!e.route.is_empty()).then(|| {
        let step = (e.route_closest >= 0).then(|| TopoStep {
            closest: usize_of(e.route_closest),
            subgoal: usize_of(e.route_subgoal),
            distance: e.route_distance,
            in_reach: e.route_in_reach,
        });
        (
            e.route.clone(),
            RouteStatus {
                nodes: usize_of(e.route_nodes),
                destination: usize_of(e.route_destination),
                step,
                window_first: usize_of(e.window_first),
                window_distances: e.window_distances.clone(),
            },
        )
    });
    Ok(CandidateSet {
        trajectories,
        pose: pose2(e.pose),
        goal_id: e.number,
        distance: e.has_distance.then_some(e.distance),
        reached: e.reached,
        route,
        cycle_ms: e.cycle_ms,
        cycle: e.cycle,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::panic)]

    use std::time::Duration;

    use super::*;
    use crate::msgs::LcmMessage;

    /// Every kind of input, logged and handed back, is the input it was (checked through
    /// its log form again, which holds every field).
    #[test]
    fn every_loop_input_survives_the_log_exactly() {
        let epoch = Instant::now();
        let at = epoch + Duration::from_nanos(1_234_567_891);
        let route = RouteStatus {
            nodes: 12,
            destination: 11,
            step: Some(TopoStep {
                closest: 3,
                subgoal: 4,
                distance: 1.0 / 3.0,
                in_reach: false,
            }),
            window_first: 1,
            window_distances: vec![4.0, 3.25, 2.5],
        };
        let set = CandidateSet {
            trajectories: vec![
                vec![
                    semgeonav_core::Vec2::new(0.1, 0.2),
                    semgeonav_core::Vec2::new(0.3, -1.0 / 7.0),
                ],
                vec![semgeonav_core::Vec2::new(f64::MIN_POSITIVE, 5.0)],
            ],
            pose: Pose2 {
                x: 1.5,
                y: -2.0,
                yaw: 0.7,
            },
            goal_id: 9,
            distance: Some(6.5),
            reached: true,
            route: Some(("hall".into(), route)),
            cycle_ms: 81.25,
            cycle: 17,
        };
        let events: Vec<Event> = vec![
            Event::Depth(
                Box::new({
                    let k = semgeonav_core::geometry::Intrinsics::default();
                    let n = (k.width * k.height) as usize;
                    let mount = semgeonav_core::geometry::CameraMount::default();
                    DepthFrame::new(vec![1000; n], k, mount, 0.5).unwrap()
                }),
                1_700_000_000_000_042,
                at,
            ),
            Input::State(
                Pose2 {
                    x: 0.25,
                    y: 0.5,
                    yaw: -3.0,
                },
                at,
            )
            .into(),
            Input::Operator(OperatorInput::Estop, "console@host".into(), 3).into(),
            Input::Operator(OperatorInput::Start, "console@host".into(), 0).into(),
            Input::Goal(9, "kitchen.png".into()).into(),
            Input::Candidates(Box::new(set), at).into(),
            Input::SemanticError(SourceError::Logged("model: bad input".into()), 18, at).into(),
            Input::Estop(EstopEvent::Tripped(Trip::PortLost("unplugged".into())), 2).into(),
            Input::Estop(EstopEvent::Tripped(Trip::HeartbeatLost), 3).into(),
            Input::Estop(EstopEvent::Healthy(true), 0).into(),
            Input::Note("route recorded".into()).into(),
            Input::Health(
                Health {
                    soc_pct: 42.5,
                    voltage_v: 28.1,
                    current_a: -2.5,
                    motor_max_c: 71.0,
                    motor_max_index: 7,
                    foot_force: [1, -2, 3, 4],
                },
                at,
            )
            .into(),
        ];
        let logged: Vec<LoopEvent> = events.iter().map(|e| loop_event(e, epoch)).collect();
        // Through the wire format and back.
        let step = step_record(
            1,
            0,
            LoopStep::STEP,
            (vec![], vec![]),
            logged.clone(),
            (0, 0),
            None,
        );
        let decoded = LoopStep::decode(&step.encode().unwrap()).unwrap();
        assert_eq!(decoded.events, logged);
        // A replay on another epoch: the same times after it.
        let epoch2 = Instant::now() + Duration::from_secs(5);
        let mut depth_asked = Vec::new();
        let mut frames = |utime: i64| {
            depth_asked.push(utime);
            match &events[0] {
                Event::Depth(f, ..) => Some(f.clone()),
                Event::Input(_) => None,
            }
        };
        for (original, logged) in events.iter().zip(&decoded.events) {
            let back = event_of(logged, epoch2, &mut frames).unwrap();
            assert_eq!(&loop_event(&back, epoch2), logged);
            if let (Event::Depth(a, ua, ta), Event::Depth(b, ub, tb)) = (original, &back) {
                assert_eq!(a, b);
                assert_eq!((ua, *ta - epoch), (ub, *tb - epoch2));
            }
        }
        assert_eq!(depth_asked, vec![1_700_000_000_000_042]);
        // A frame the log does not hold is said so, not made up.
        let mut none = |_: i64| None;
        assert!(matches!(
            event_of(&decoded.events[0], epoch2, &mut none),
            Err(EventError::MissingDepth(1_700_000_000_000_042))
        ));
        let mut bad = decoded.events[5].clone();
        bad.candidate_len[0] = 5;
        assert!(matches!(
            event_of(&bad, epoch2, &mut none),
            Err(EventError::Candidates(3))
        ));
    }
}
