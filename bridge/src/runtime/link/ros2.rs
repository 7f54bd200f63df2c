//! `[robot] link = "ros2"`: every command also as a ROS 2 twist on `ros2.cmd_vel_topic`,
//! delivering only while a subscriber of the twist type written is matched.

use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::Duration;

use semgeonav_core::control::Command;

use super::{Commanded, Delivery, RobotLink};
use crate::process::clock::Clock;
use crate::runtime::RuntimeError;
use crate::runtime::inputs::Shared;
use crate::transport::go2::dds::{Destinations, Peers};

/// How long the stop-only ROS 2 link waits for the robot's subscriber.
pub(super) const STOP_MATCH_WAIT: Duration = Duration::from_secs(1);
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
    pub(in crate::runtime) fn open(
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
