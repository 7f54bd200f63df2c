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
//!
//! Submodules: [`go2`] (the Go2 link and its thread), [`go2_sequencer`] (the pure sport-call
//! sequencer), [`ros2`] (the twist link). The LCM links live here with the types every link
//! shares: [`Commanded`], [`LinkState`], [`Delivery`].

mod go2;
pub(crate) mod go2_sequencer;
mod ros2;

pub use go2::Go2Link;
#[cfg(test)]
pub(in crate::runtime) use go2::{Go2Cycle, SportTransport};
pub use ros2::Ros2TwistLink;
use ros2::STOP_MATCH_WAIT;

use std::sync::Arc;
use std::sync::mpsc::SyncSender;
use std::time::Instant;

use semgeonav_core::control::Command;

use super::RuntimeError;
use super::event::Event;
use super::inputs::Shared;
use crate::config::{BridgeConfig, LinkKind, RcCommandConfig};
use crate::msgs::{self, LcmMessage};
use crate::process::clock::Clock;
use crate::transport::go2::dds::{Destinations, Peers};
use crate::transport::lcm::Publisher;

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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use std::sync::Arc;

    use super::go2::LoggedRequests;
    use super::*;
    use crate::fieldlog::file::{EventLog, EventLogReader, LogSettings};
    use crate::msgs::{LcmMessage, LinkRequest};
    use crate::transport::go2::{Go2Error, LowState, Request, SportModeState};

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
