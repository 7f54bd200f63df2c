//! The robot links: where the runtime's commands go, chosen by `[robot] link`.
//!
//! Every command the geometric loop decides goes out as `velocity_command_t` on
//! `lcm.channels.command` (the bridge's record of what it commanded, which the console and
//! the benchmarks read), and is then handed to the one [`RobotLink`] of the configuration:
//!
//! | `[robot] link` | link | what the robot gets |
//! |---|---|---|
//! | `lcm` | [`LcmCommandLink`] | the `velocity_command_t` itself (a driver on the robot reads it) |
//! | `rc_command` | [`RcCommandLink`] | `rc_command_lcmt` sticks on `[robot.rc_command] channel` as well |
//! | `go2` | [`Go2Link`] | the Go2's sport requests over DDS, sequenced by [`go2_sequencer`] on a thread of its own, with SportModeState back as odometry |
//! | `ros2` | [`Ros2TwistLink`] | `geometry_msgs/Twist` (or `TwistStamped`) on `ros2.cmd_vel_topic`, a zero twist on every stop |

pub(crate) mod go2_sequencer;

use std::sync::atomic::Ordering;
use std::sync::mpsc::SyncSender;
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use semgeonav_core::control::Command;

use super::RuntimeError;
use super::inputs::{Event, Input, Shared, Stream};
use crate::config::{BridgeConfig, Go2LinkConfig, LinkKind, RcCommandConfig};
use crate::convert;
use crate::msgs::{self, LcmMessage};
use crate::process::clock::Clock;
use crate::process::sync::lock;
use crate::safety::monitor::reason;
use crate::transport::go2::dds::{Destinations, Peers};
use crate::transport::go2::{
    Go2Dds, Go2Error, LowState, REQUEST_TOPIC, REQUEST_TYPE_NAME, Request, RequestIds,
    SportModeState, resolve_networks,
};
use crate::transport::lcm::Publisher;
use go2_sequencer::{Go2Sequencer, SequencerConfig, SportCall};

/// A command handed to the robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Commanded {
    /// The velocity (zero while stopped).
    pub command: Command,
    /// The active stop reasons (0: running).
    pub reasons: u32,
    /// When it was decided.
    pub at: Instant,
}

/// Whether anyone on the robot's side hears the commands, as far as a link can know.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LinkState {
    /// The link cannot know (LCM has no subscriptions to look at): said as such.
    Unconfirmed,
    /// The robot's side is matched and announced our type.
    Delivering,
    /// Nobody on the robot's side hears the commands: the runtime holds `robot link` and
    /// sends only stops.
    NotDelivering,
}

impl LinkState {
    /// `telemetry_t.link_state`.
    pub fn wire(self) -> i8 {
        match self {
            Self::Unconfirmed => msgs::Telemetry::LINK_UNCONFIRMED,
            Self::Delivering => msgs::Telemetry::LINK_DELIVERING,
            Self::NotDelivering => msgs::Telemetry::LINK_NOT_DELIVERING,
        }
    }

    /// "delivering", "not delivering", "unconfirmed".
    pub fn name(self) -> &'static str {
        match self {
            Self::Unconfirmed => "unconfirmed",
            Self::Delivering => "delivering",
            Self::NotDelivering => "not delivering",
        }
    }
}

/// What a link knows about the robot's side: its state and the reason, in words.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Delivery {
    /// Delivering or not, or cannot know.
    pub state: LinkState,
    /// Who is matched, or who is missing and who is there instead.
    pub detail: String,
}

impl Delivery {
    fn new(state: LinkState, detail: String) -> Self {
        Self { state, detail }
    }

    /// A DDS link's state from the readers on `topic` for `ours`: delivering while at least
    /// one reader of our type is matched; `who` names the robot's side ("the Go2's sport
    /// service", "a subscriber").
    pub fn dds(peers: &Peers, who: &str, topic: &str, ours: &str) -> Self {
        if let (false, Destinations::Nobody(why)) = (peers.ours.is_empty(), peers.destinations()) {
            return Self::new(
                LinkState::NotDelivering,
                format!("{who} of {ours} on {topic} not written to: {why}"),
            );
        }
        let others = peers.others_text();
        if peers.ours.is_empty() {
            let instead = if others.is_empty() {
                String::new()
            } else {
                format!(" ({others}: it gets nothing)")
            };
            Self::new(
                LinkState::NotDelivering,
                format!("no {who} reads {ours} on {topic}{instead}"),
            )
        } else {
            let beside = if others.is_empty() {
                String::new()
            } else {
                format!("; {others} and gets nothing")
            };
            Self::new(
                LinkState::Delivering,
                format!(
                    "{} {who}{} of {ours} on {topic}{beside}",
                    peers.ours.len(),
                    if peers.ours.len() == 1 { "" } else { "s" }
                ),
            )
        }
    }
}

/// Where commands go on the robot.
pub trait RobotLink: Send {
    /// Hands `cmd` (just published as `velocity_command_t`) to the robot.
    fn send(&mut self, cmd: Commanded) -> Result<(), RuntimeError>;
    /// Whether the robot's side hears the commands now.
    fn delivery(&mut self) -> Delivery;
    /// Ends the link after the exit stops (a link with a thread sends its last stop and
    /// joins it).
    fn close(&mut self) {}
}

/// Opens the link `cfg` names.
pub(super) fn open(
    cfg: &BridgeConfig,
    publisher: &Publisher,
    shared: &Arc<Shared>,
    tx: &SyncSender<Event>,
    clock: &Arc<dyn Clock>,
) -> Result<Box<dyn RobotLink>, RuntimeError> {
    Ok(match cfg.robot.link {
        LinkKind::Lcm => Box::new(LcmCommandLink {
            channel: cfg.lcm.channels.command.clone(),
            shared: Some(Arc::clone(shared)),
        }),
        LinkKind::RcCommand => Box::new(RcCommandLink {
            cfg: cfg.robot.rc_command.clone(),
            publisher: publisher.clone(),
            shared: Some(Arc::clone(shared)),
        }),
        LinkKind::Go2 => Box::new(Go2Link::start(
            &cfg.robot.go2,
            cfg.runtime.command_hz,
            cfg.runtime.realtime_priority,
            Arc::clone(shared),
            tx.clone(),
            Arc::clone(clock),
        )?),
        LinkKind::Ros2 => Box::new(Ros2TwistLink::open(
            &cfg.ros2,
            Some(Arc::clone(shared)),
            Arc::clone(clock),
        )?),
    })
}

/// The link for stop commands when the runtime cannot start: the LCM outputs, and zero
/// twists with `link = "ros2"` (a Go2 link needs the runtime's thread; the Go2 stops on its
/// own when Moves cease).
pub(super) fn open_for_stops(cfg: &BridgeConfig, publisher: &Publisher) -> Box<dyn RobotLink> {
    match cfg.robot.link {
        LinkKind::RcCommand => Box::new(RcCommandLink {
            cfg: cfg.robot.rc_command.clone(),
            publisher: publisher.clone(),
            shared: None,
        }),
        LinkKind::Ros2 => {
            let clock: Arc<dyn Clock> = Arc::new(crate::process::clock::SystemClock);
            match Ros2TwistLink::open(&cfg.ros2, None, clock) {
                Ok(mut link) => {
                    // Stops written before the robot's subscriber is matched are lost.
                    if !link.wait_matched(STOP_MATCH_WAIT) {
                        tracing::warn!(
                            topic = cfg.ros2.cmd_vel_topic,
                            "no ROS 2 subscriber matched the command topic: the stops may not \
                             reach the robot"
                        );
                    }
                    Box::new(link)
                }
                Err(e) => {
                    tracing::error!(
                        "cannot send the stops over ROS 2: {}",
                        semgeonav_core::error::chain(&e)
                    );
                    Box::new(LcmCommandLink {
                        channel: cfg.lcm.channels.command.clone(),
                        shared: None,
                    })
                }
            }
        }
        LinkKind::Lcm | LinkKind::Go2 => Box::new(LcmCommandLink {
            channel: cfg.lcm.channels.command.clone(),
            shared: None,
        }),
    }
}

/// How long the stop-only ROS 2 link waits for the robot's subscriber.
const STOP_MATCH_WAIT: Duration = Duration::from_secs(1);
/// How long closing the ROS 2 link waits for the robot to acknowledge the last stops.
const CLOSE_ACK_WAIT: Duration = Duration::from_millis(300);

/// `[robot] link = "ros2"`: every command also as `geometry_msgs/Twist` (or `TwistStamped`,
/// stamped with the clock's wall time and `ros2.cmd_frame_id`) on `ros2.cmd_vel_topic`:
/// linear.x = v, angular.z = w, everything else zero; a stop is an explicit zero twist.
/// The geometric loop re-sends commands at `runtime.command_hz`, so the robot's driver sees
/// the command rate, and its exit stops are the last twists written.
pub struct Ros2TwistLink {
    writer: crate::transport::ros2::node::RawWriter,
    /// The ROS 2 topic, its DDS topic and the DDS type written.
    topic: String,
    dds_topic: String,
    dds_type: &'static str,
    stamped: bool,
    frame_id: String,
    matched: crate::transport::go2::dds::MatchState,
    shared: Option<Arc<Shared>>,
    clock: Arc<dyn Clock>,
    // Dropped last: the writer belongs to it.
    node: crate::transport::ros2::node::Ros2Node,
}

impl Ros2TwistLink {
    /// Joins the ROS 2 domain and creates the command writer.
    ///
    /// # Errors
    /// [`RuntimeError::Ros2`].
    pub(super) fn open(
        cfg: &crate::config::Ros2Config,
        shared: Option<Arc<Shared>>,
        clock: Arc<dyn Clock>,
    ) -> Result<Self, RuntimeError> {
        use crate::transport::ros2::msg::{Ros2Message, Twist, TwistStamped};
        use crate::transport::ros2::node::{Ros2Node, qos};
        let node = Ros2Node::new(cfg.domain_id, &cfg.networks)?;
        let dds_type = if cfg.cmd_vel_stamped {
            TwistStamped::DDS_TYPE
        } else {
            Twist::DDS_TYPE
        };
        let writer = node.writer(
            &cfg.cmd_vel_topic,
            dds_type,
            qos(cfg.command_reliability, cfg.history_depth),
        )?;
        Ok(Self {
            writer,
            topic: cfg.cmd_vel_topic.clone(),
            dds_topic: crate::transport::ros2::node::dds_topic(&cfg.cmd_vel_topic)?,
            dds_type,
            stamped: cfg.cmd_vel_stamped,
            frame_id: cfg.cmd_frame_id.clone(),
            matched: crate::transport::go2::dds::MatchState::default(),
            shared,
            clock,
            node,
        })
    }

    /// Subscribers of the command topic matched now that announced the twist's type name.
    pub fn subscribers(&mut self) -> i32 {
        self.peers().ours.len() as i32
    }

    /// The matched subscribers of the command topic, split by their announced type name.
    fn peers(&mut self) -> Peers {
        self.matched.update_writer(&self.writer, &self.dds_topic);
        self.matched
            .reader_peers(self.node.participant(), &self.dds_topic, self.dds_type)
    }

    /// Waits until a subscriber is matched, at most `timeout`.
    pub fn wait_matched(&mut self, timeout: Duration) -> bool {
        crate::transport::go2::dds::poll_until(timeout, || self.subscribers() > 0)
    }

    /// The serialized command for `cmd`.
    fn message(&self, cmd: &Commanded) -> Vec<u8> {
        use crate::transport::ros2::msg::{Header, Time, Twist, TwistStamped};
        let c = if cmd.reasons != 0 {
            Command::STOP
        } else {
            cmd.command
        };
        let twist = Twist::planar(c.v, c.w);
        if self.stamped {
            TwistStamped {
                header: Header {
                    stamp: Time::from_utime(self.clock.utime()),
                    frame_id: self.frame_id.clone(),
                },
                twist,
            }
            .encode()
        } else {
            twist.encode()
        }
    }
}

impl RobotLink for Ros2TwistLink {
    fn send(&mut self, cmd: Commanded) -> Result<(), RuntimeError> {
        // Only to the subscribers of our type: a plain write would reach every reader on the
        // topic. With nobody to write to, nothing is written and nothing counts as delivered.
        let to = self.peers().destinations();
        if matches!(to, Destinations::Nobody(_)) {
            return Ok(());
        }
        let result = crate::transport::ros2::node::write_to(
            &self.writer,
            &to,
            &self.topic,
            self.message(&cmd),
        );
        match (&result, &self.shared) {
            (Ok(()), Some(s)) => {
                s.link.good(cmd.at);
                if let Some(log) = &s.log {
                    log.link_request(crate::msgs::LinkRequest {
                        utime: crate::process::clock::utime_now(),
                        link: "ros2".into(),
                        parameter: self.topic.clone(),
                        v: cmd.command.v,
                        w: cmd.command.w,
                        ..Default::default()
                    });
                }
            }
            (Err(e), Some(s)) => {
                s.link.malformed.fetch_add(1, Ordering::Relaxed);
                tracing::warn!("{}", semgeonav_core::error::chain(e));
            }
            _ => {}
        }
        // A failed write is counted, not fatal: the next period writes again.
        Ok(())
    }

    fn delivery(&mut self) -> Delivery {
        let peers = self.peers();
        Delivery::dds(&peers, "subscriber", &self.topic, self.dds_type)
    }

    fn close(&mut self) {
        // The exit stops went out last; give a reliable subscriber the time to get them.
        let _ = self.writer.wait_for_acknowledgments(CLOSE_ACK_WAIT);
    }
}

/// `[robot] link = "lcm"`: the robot's driver reads `velocity_command_t`.
pub struct LcmCommandLink {
    channel: String,
    shared: Option<Arc<Shared>>,
}

impl RobotLink for LcmCommandLink {
    fn send(&mut self, cmd: Commanded) -> Result<(), RuntimeError> {
        if let Some(s) = &self.shared {
            s.link.good(cmd.at);
        }
        Ok(())
    }

    fn delivery(&mut self) -> Delivery {
        Delivery::new(
            LinkState::Unconfirmed,
            format!(
                "velocity_command_t on LCM {}: LCM cannot tell whether a driver listens",
                self.channel
            ),
        )
    }
}

/// `[robot] link = "rc_command"`: each command also as walk-these-ways' `rc_command_lcmt`
/// (a stop is all zeros: the stack's own joystick-released state).
pub struct RcCommandLink {
    cfg: RcCommandConfig,
    publisher: Publisher,
    shared: Option<Arc<Shared>>,
}

impl RobotLink for RcCommandLink {
    fn send(&mut self, cmd: Commanded) -> Result<(), RuntimeError> {
        let c = if cmd.reasons != 0 {
            Command::STOP
        } else {
            cmd.command
        };
        let msg =
            msgs::RcCommand::velocity(c.v, c.w, self.cfg.forward_scale_mps, self.cfg.yaw_scale_rps);
        let bytes = msg.encode().map_err(|source| RuntimeError::Encode {
            what: "rc_command",
            source,
        })?;
        self.publisher.publish(&self.cfg.channel, bytes)?;
        if let Some(s) = &self.shared {
            s.link.good(cmd.at);
        }
        Ok(())
    }

    fn delivery(&mut self) -> Delivery {
        Delivery::new(
            LinkState::Unconfirmed,
            format!(
                "rc_command_lcmt on LCM {}: LCM cannot tell whether the robot listens",
                self.cfg.channel
            ),
        )
    }
}

/// The latest command for the Go2 thread, and a wake-up for every new one.
#[derive(Debug, Default)]
struct CommandSlot {
    latest: Mutex<Option<Commanded>>,
    changed: Condvar,
}

/// `[robot] link = "go2"`: the Go2's sport service over DDS.
///
/// Every command period the sequencer's sport calls for the latest command go out over DDS,
/// and SportModeState comes back as odometry (same checks and stream accounting as LCM
/// odometry). Before the robot's request reader is matched nothing is sent (requests are
/// volatile: they would be lost). A new stop wakes the thread at once. A command older than
/// three periods (a stalled geometric loop) counts as a stop. On exit the last command (the
/// exit stop) is sequenced once more, so StopMove is the final request.
pub struct Go2Link {
    slot: Arc<CommandSlot>,
    /// What the link's thread last saw of the sport service.
    delivery: Arc<Mutex<Delivery>>,
    thread: Option<JoinHandle<()>>,
}

impl Go2Link {
    fn start(
        cfg: &Go2LinkConfig,
        command_hz: f64,
        realtime_priority: u8,
        shared: Arc<Shared>,
        tx: SyncSender<Event>,
        clock: Arc<dyn Clock>,
    ) -> Result<Self, RuntimeError> {
        // A network that is not on this computer is a configuration error: refuse to start.
        let networks = resolve_networks(&cfg.networks)?;
        let domain = cfg.domain_id;
        let period = Duration::from_secs_f64(1.0 / command_hz);
        let slot = Arc::new(CommandSlot::default());
        let thread_slot = Arc::clone(&slot);
        let delivery = Arc::new(Mutex::new(Delivery::new(
            LinkState::NotDelivering,
            "joining the Go2's DDS domain".into(),
        )));
        let thread_delivery = Arc::clone(&delivery);
        let thread = std::thread::Builder::new()
            .name("go2-link".into())
            .spawn(move || {
                crate::process::realtime::promote("Go2 link", realtime_priority);
                go2_loop(
                    domain,
                    &networks,
                    period,
                    &shared,
                    &tx,
                    (&thread_slot, &thread_delivery),
                    &*clock,
                );
            })
            .map_err(RuntimeError::Thread)?;
        Ok(Self {
            slot,
            delivery,
            thread: Some(thread),
        })
    }
}

impl RobotLink for Go2Link {
    fn send(&mut self, cmd: Commanded) -> Result<(), RuntimeError> {
        *lock(&self.slot.latest) = Some(cmd);
        self.slot.changed.notify_all();
        Ok(())
    }

    fn delivery(&mut self) -> Delivery {
        lock(&self.delivery).clone()
    }

    fn close(&mut self) {
        self.slot.changed.notify_all();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// What the Go2 link needs of the sport service's transport ([`Go2Dds`] on the robot).
pub(super) trait SportTransport {
    /// Matched request readers, by announced type name (ours: the robot's sport service).
    fn request_readers(&mut self) -> Peers;
    /// Writes one request to `to` (the period's destinations, from [`Self::request_readers`]).
    fn send(&mut self, request: &Request, to: &Destinations) -> Result<(), Go2Error>;
    /// The next SportModeState received, if any.
    fn poll_state(&mut self) -> Option<SportModeState>;
    /// The newest low-level state received since the last call, if any.
    fn poll_low_state(&mut self) -> Option<LowState>;
}

impl SportTransport for Go2Dds {
    fn request_readers(&mut self) -> Peers {
        Go2Dds::request_peers(self)
    }

    fn send(&mut self, request: &Request, to: &Destinations) -> Result<(), Go2Error> {
        Go2Dds::send_to(self, request, to)
    }

    fn poll_state(&mut self) -> Option<SportModeState> {
        Go2Dds::poll_state(self)
    }

    fn poll_low_state(&mut self) -> Option<LowState> {
        Go2Dds::poll_low_state(self)
    }
}

/// A transport whose every request written is also logged (`link_request_t`).
struct LoggedRequests<'a> {
    inner: &'a mut dyn SportTransport,
    log: &'a super::journal::InputLog,
}

impl SportTransport for LoggedRequests<'_> {
    fn request_readers(&mut self) -> Peers {
        self.inner.request_readers()
    }

    fn send(&mut self, request: &Request, to: &Destinations) -> Result<(), Go2Error> {
        let sent = self.inner.send(request, to);
        if sent.is_ok() {
            self.log.link_request(crate::msgs::LinkRequest {
                utime: crate::process::clock::utime_now(),
                link: "go2".into(),
                id: request.header.identity.id,
                api_id: request.header.identity.api_id,
                parameter: request.parameter.clone(),
                ..Default::default()
            });
        }
        sent
    }

    fn poll_state(&mut self) -> Option<SportModeState> {
        self.inner.poll_state()
    }

    fn poll_low_state(&mut self) -> Option<LowState> {
        self.inner.poll_low_state()
    }
}

/// One period of the Go2 link: the sequencer's calls for the latest command, and the robot's
/// states back as odometry. Pure but for the transport, on the injected clock.
pub(super) struct Go2Cycle {
    start: Instant,
    period: Duration,
    matched: bool,
    ids: RequestIds,
    seq: Go2Sequencer,
    /// The stop reasons of the command last acted on.
    last_reasons: u32,
    /// What the last period saw of the sport service.
    delivery: Delivery,
}

impl Go2Cycle {
    pub(super) fn new(start: Instant, period: Duration) -> Self {
        Self {
            start,
            period,
            matched: false,
            ids: RequestIds::new(),
            seq: Go2Sequencer::new(SequencerConfig::default()),
            last_reasons: reason::SHUTDOWN,
            delivery: Delivery::new(
                LinkState::NotDelivering,
                "waiting for the Go2's sport service".into(),
            ),
        }
    }

    /// What the last period saw of the sport service.
    pub(super) fn delivery(&self) -> &Delivery {
        &self.delivery
    }

    /// Acts at `now` on `latest` (none yet: a stop); with `stopping`, the last request is an
    /// explicit stop.
    pub(super) fn run(
        &mut self,
        transport: &mut dyn SportTransport,
        now: Instant,
        latest: Option<Commanded>,
        stopping: bool,
        shared: &Shared,
        tx: &SyncSender<Event>,
    ) {
        let peers = transport.request_readers();
        // Looked up once a period: every request of the period goes there.
        let to = peers.destinations();
        self.delivery = Delivery::dds(&peers, "sport service", REQUEST_TOPIC, REQUEST_TYPE_NAME);
        match (self.matched, self.delivery.state != LinkState::Delivering) {
            (false, false) => {
                self.matched = true;
                tracing::info!("Go2 sport service matched");
            }
            (true, true) => {
                // Gone (the robot rebooted, the cable came out): requests written now reach
                // nobody, and a robot that comes back is stood up again before it moves.
                self.matched = false;
                self.seq = Go2Sequencer::new(SequencerConfig::default());
                tracing::warn!("Go2 sport service lost: {}", self.delivery.detail);
            }
            _ => {}
        }
        let latest = latest.unwrap_or(Commanded {
            command: Command::STOP,
            reasons: reason::SHUTDOWN,
            at: now,
        });
        let mut reasons = latest.reasons;
        self.last_reasons = reasons;
        if now.saturating_duration_since(latest.at) > self.period * 3 {
            reasons |= reason::ROBOT_LINK;
        }
        let t = now.saturating_duration_since(self.start).as_secs_f64();
        if self.matched {
            let mut calls = self.seq.step(t, latest.command, reasons);
            let estop = reasons & (reason::ESTOP | reason::SERIAL_ESTOP) != 0;
            if stopping && !estop && !calls.contains(&SportCall::StopMove) {
                // The last request on exit is always an explicit stop.
                calls.push(SportCall::StopMove);
            }
            for call in calls {
                match call
                    .request(self.ids.next_id())
                    .and_then(|r| transport.send(&r, &to))
                {
                    Ok(()) => shared.link.good(now),
                    Err(e) => {
                        shared.link.malformed.fetch_add(1, Ordering::Relaxed);
                        tracing::warn!(
                            "Go2 request {call:?}: {}",
                            semgeonav_core::error::chain(&e)
                        );
                    }
                }
            }
        }
        while let Some(state) = transport.poll_state() {
            self.seq.observe(t, state.mode);
            let Ok(pose) = convert::sport_state_pose(&state) else {
                shared.streams[Stream::State as usize]
                    .malformed
                    .fetch_add(1, Ordering::Relaxed);
                continue;
            };
            if shared.noting() {
                shared.note_state(&convert::sport_state_message(
                    &state,
                    crate::process::clock::utime_now(),
                ));
            }
            *lock(&shared.pose) = Some(pose);
            shared.deliver(Stream::State, now, Some(Input::State(pose, now).into()), tx);
        }
        if let Some(low) = transport.poll_low_state() {
            // Newest only: the Go2 publishes it at 500 Hz. A full queue drops it (the next
            // period brings another).
            let health = crate::safety::robot_health::Health::from_low_state(&low);
            let _ = tx.try_send(Input::Health(health, now).into());
        }
    }

    /// Whether a new stop in `reasons` must go out before the next period.
    fn stop_is_new(&self, reasons: u32) -> bool {
        self.matched && reasons != self.last_reasons && reasons != 0
    }
}

#[allow(clippy::too_many_arguments)]
fn go2_loop(
    domain: u16,
    networks: &[std::net::IpAddr],
    period: Duration,
    shared: &Shared,
    tx: &SyncSender<Event>,
    (slot, delivery): (&CommandSlot, &Mutex<Delivery>),
    clock: &dyn Clock,
) {
    let start = clock.now();
    let mut dds: Option<Go2Dds> = None;
    let mut cycle = Go2Cycle::new(start, period);
    let mut next = start;
    let mut last_error: Option<Instant> = None;
    let mut next_create = start;
    loop {
        let stopping = shared.stop.load(Ordering::SeqCst);
        let now = clock.now();
        if dds.is_none() && now >= next_create {
            // A failed participant is retried once a second, not every period.
            next_create = now + Duration::from_secs(1);
            match Go2Dds::new(domain, networks) {
                Ok(d) => dds = Some(d),
                Err(e) => {
                    *lock(delivery) = Delivery::new(
                        LinkState::NotDelivering,
                        format!(
                            "cannot join the Go2's DDS domain: {}",
                            semgeonav_core::error::chain(&e)
                        ),
                    );
                    if last_error
                        .is_none_or(|t| now.saturating_duration_since(t) > Duration::from_secs(5))
                    {
                        tracing::error!("Go2 DDS link: {}", semgeonav_core::error::chain(&e));
                        last_error = Some(now);
                    }
                }
            }
        }
        if let Some(d) = dds.as_mut() {
            let latest = *lock(&slot.latest);
            let now = clock.now();
            match &shared.log {
                // Every request written goes into the field log too.
                Some(log) => cycle.run(
                    &mut LoggedRequests { inner: d, log },
                    now,
                    latest,
                    stopping,
                    shared,
                    tx,
                ),
                None => cycle.run(d, now, latest, stopping, shared, tx),
            }
            let seen = cycle.delivery();
            let mut guard = lock(delivery);
            if *guard != *seen {
                guard.clone_from(seen);
            }
        }
        if stopping {
            break;
        }
        next += period;
        let now = clock.now();
        if next <= now {
            next = now;
            continue;
        }
        // Sleep to the next period, but wake for a new stop reason: a stop goes out as soon
        // as the geometric loop decides it, not a period later.
        let mut guard = lock(&slot.latest);
        loop {
            let now = clock.now();
            if now >= next || shared.stop.load(Ordering::SeqCst) {
                break;
            }
            let reasons = guard.as_ref().map_or(reason::SHUTDOWN, |c| c.reasons);
            if cycle.stop_is_new(reasons) {
                next = now;
                break;
            }
            guard = match slot.changed.wait_timeout(guard, next - now) {
                Ok((g, _)) => g,
                Err(e) => e.into_inner().0,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use std::sync::Arc;

    use super::*;
    use crate::fieldlog::file::{EventLog, EventLogReader, LogSettings};
    use crate::msgs::{LcmMessage, LinkRequest};

    /// A sport service that takes every request.
    #[derive(Default)]
    struct Taker(Vec<i64>);

    impl SportTransport for Taker {
        fn request_readers(&mut self) -> Peers {
            Peers {
                ours: vec![rustdds::GUID::GUID_UNKNOWN],
                others: Vec::new(),
            }
        }
        fn send(&mut self, request: &Request, _to: &Destinations) -> Result<(), Go2Error> {
            self.0.push(request.header.identity.api_id);
            Ok(())
        }
        fn poll_state(&mut self) -> Option<SportModeState> {
            None
        }
        fn poll_low_state(&mut self) -> Option<LowState> {
            None
        }
    }

    #[test]
    fn every_go2_request_written_is_in_the_field_log() {
        let dir = std::env::temp_dir().join(format!("semgeonav-link-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.lcmlog");
        let log = Arc::new(EventLog::start(LogSettings::small(path.clone())).unwrap());
        let input_log =
            super::super::journal::InputLog::new(&log, &crate::config::Channels::default());
        let mut robot = Taker::default();
        let request = Request::move_cmd(77, 0.25, 0.0, -0.5).unwrap();
        let mut logged = LoggedRequests {
            inner: &mut robot,
            log: &input_log,
        };
        logged.send(&request, &Destinations::All).unwrap();
        log.close();
        assert_eq!(robot.0, vec![request.header.identity.api_id]);
        let events: Vec<_> = EventLogReader::open(&path)
            .unwrap()
            .map(Result::unwrap)
            .collect();
        assert_eq!(events.len(), 1);
        assert_eq!(events[0].channel, crate::fieldlog::LINK_CHANNEL);
        let r = LinkRequest::decode(&events[0].data).unwrap();
        assert_eq!(
            (r.link.as_str(), r.id, r.api_id),
            ("go2", 77, request.header.identity.api_id)
        );
        assert_eq!(r.parameter, request.parameter);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
