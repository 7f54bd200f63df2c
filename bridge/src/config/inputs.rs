//! `[inputs]` and `[ros2]`: where each sensor stream comes from, and the ROS 2 domain,
//! networks, topics and QoS of the streams and the link that use ROS 2.

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// Where a sensor stream comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputSource {
    /// Its `[lcm.channels]` channel.
    #[default]
    Lcm,
    /// Its `[ros2]` topic.
    Ros2,
    /// The Go2 itself over DDS (`[robot.go2]`): for `rgb`, the front camera through its video
    /// service (`videohub`, a JPEG at `semantic.rate_hz`).
    Go2,
}

/// `[inputs]`: the source of each sensor stream. A stream reads only its own source (its LCM
/// channel is not subscribed when it comes from ROS 2); with `robot.link = "go2"` the Go2's
/// SportModeState is odometry as well.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InputsConfig {
    /// Depth frames: `depth_image_t`, or `sensor_msgs/Image` with its `CameraInfo`.
    pub depth: InputSource,
    /// Colour frames: `rgb_image_t`, `sensor_msgs/Image` / `CompressedImage`, or the Go2's
    /// front camera.
    pub rgb: InputSource,
    /// Odometry: `robot_state_t`, or `nav_msgs/Odometry`.
    pub state: InputSource,
}

impl InputsConfig {
    /// Whether any stream comes from ROS 2.
    pub fn any_ros2(&self) -> bool {
        [self.depth, self.rgb, self.state].contains(&InputSource::Ros2)
    }
}

/// `[ros2]`: ROS 2 over DDS, no ROS installation needed. The defaults match
/// `realsense2_camera` on Humble and Jazzy (`/camera/camera/...`) and a Go2 ROS 2 driver
/// (`/odom`, `/cmd_vel`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Ros2Config {
    /// `ROS_DOMAIN_ID`.
    pub domain_id: u16,
    /// The local networks DDS may use (as `robot.go2.networks`); empty: every interface.
    pub networks: Vec<String>,
    /// Depth image topic (`16UC1` millimetres or `32FC1` metres).
    pub depth_topic: String,
    /// The depth camera's `CameraInfo` topic (a depth frame waits for it).
    pub depth_info_topic: String,
    /// Colour image topic.
    pub color_topic: String,
    /// The colour topic carries `sensor_msgs/CompressedImage` (JPEG or PNG), not `Image`.
    pub color_compressed: bool,
    /// `nav_msgs/Odometry` topic.
    pub odom_topic: String,
    /// Velocity command topic (`robot.link = "ros2"`).
    pub cmd_vel_topic: String,
    /// Send `geometry_msgs/TwistStamped` (current Nav2) instead of `Twist`.
    pub cmd_vel_stamped: bool,
    /// `header.frame_id` of stamped commands.
    pub cmd_frame_id: String,
    /// Reliability of the image readers (`best_effort` matches every publisher).
    pub sensor_reliability: crate::transport::ros2::node::Reliable,
    /// Reliability of the odometry reader.
    pub odom_reliability: crate::transport::ros2::node::Reliable,
    /// Reliability of the command writer (`reliable` matches every subscriber).
    pub command_reliability: crate::transport::ros2::node::Reliable,
    /// Keep-last depth of every reader and writer.
    pub history_depth: i32,
}

impl Default for Ros2Config {
    fn default() -> Self {
        use crate::transport::ros2::node::Reliable;
        Self {
            domain_id: 0,
            networks: Vec::new(),
            depth_topic: "/camera/camera/depth/image_rect_raw".into(),
            depth_info_topic: "/camera/camera/depth/camera_info".into(),
            color_topic: "/camera/camera/color/image_raw".into(),
            color_compressed: false,
            odom_topic: "/odom".into(),
            cmd_vel_topic: "/cmd_vel".into(),
            cmd_vel_stamped: false,
            cmd_frame_id: "base_link".into(),
            sensor_reliability: Reliable::BestEffort,
            odom_reliability: Reliable::BestEffort,
            command_reliability: Reliable::Reliable,
            history_depth: 5,
        }
    }
}

impl InputsConfig {
    /// Checks the section.
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        for (key, source) in [("inputs.depth", self.depth), ("inputs.state", self.state)] {
            if source == InputSource::Go2 {
                return Err(ConfigError::invalid(
                    key,
                    "only rgb can come from the Go2 (its front camera); the Go2's odometry \
                     comes with robot.link = \"go2\"",
                ));
            }
        }
        Ok(())
    }
}

impl Ros2Config {
    /// Checks the section.
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        for (key, topic) in [
            ("ros2.depth_topic", &self.depth_topic),
            ("ros2.depth_info_topic", &self.depth_info_topic),
            ("ros2.color_topic", &self.color_topic),
            ("ros2.odom_topic", &self.odom_topic),
            ("ros2.cmd_vel_topic", &self.cmd_vel_topic),
        ] {
            crate::transport::ros2::node::dds_topic(topic)
                .map_err(|e| ConfigError::invalid(key, e.to_string()))?;
        }
        if self.depth_topic == self.depth_info_topic || self.depth_topic == self.color_topic {
            return Err(ConfigError::invalid(
                "ros2.depth_topic",
                "must differ from depth_info_topic and color_topic",
            ));
        }
        if !(1..=100).contains(&self.history_depth) {
            return Err(ConfigError::invalid(
                "ros2.history_depth",
                format!("must be within 1 and 100, got {}", self.history_depth),
            ));
        }
        if self.networks.len() > 16 {
            return Err(ConfigError::invalid(
                "ros2.networks",
                format!("at most 16 entries, got {}", self.networks.len()),
            ));
        }
        if self.domain_id > 232 {
            return Err(ConfigError::invalid(
                "ros2.domain_id",
                format!("must be within 0 and 232, got {}", self.domain_id),
            ));
        }
        Ok(())
    }
}
