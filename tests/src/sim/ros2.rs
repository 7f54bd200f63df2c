//! The simulated robot's ROS 2 side, as a RealSense driver and a robot's ROS 2 driver present
//! themselves: depth (`16UC1` millimetres) with its `CameraInfo` on every frame, colour
//! (`rgb8`), `nav_msgs/Odometry`, and `geometry_msgs/Twist` (or `TwistStamped`) commands in,
//! on the topics of the bridge's `[ros2]` section. Built from the bridge's ROS 2 endpoints
//! (`semgeonav_bridge::transport::ros2`), so topic names, type names and QoS are the bridge's; the
//! bytes themselves are checked against rosbags and Cyclone DDS elsewhere.
//!
//! Writers are reliable (as `realsense2_camera`'s default SYSTEM_DEFAULT profile), which the
//! bridge's best-effort readers match.

use anyhow::{Context, Result};
use semgeonav_bridge::config::Ros2Config;
use semgeonav_bridge::transport::ros2::msg::{
    CameraInfo, Header, Image, Odometry, Ros2Message, Time, Twist, TwistStamped, Vector3,
    yaw_quaternion,
};
use semgeonav_bridge::transport::ros2::node::{self, RawReader, RawWriter, Reliable, Ros2Node};
use semgeonav_core::control::Command;
use semgeonav_core::geometry::{DepthFrame, Intrinsics, Pose2};
use semgeonav_core::image::RgbImage;

/// The simulated robot's ROS 2 publishers and its command subscriber.
pub struct SimRos2 {
    depth: RawWriter,
    info: RawWriter,
    colour: RawWriter,
    odom: RawWriter,
    cmd: RawReader,
    stamped: bool,
    /// Commands received that did not decode.
    pub bad_commands: u64,
    /// Commands received.
    pub commands: u64,
    // Dropped last: the endpoints above belong to it.
    _node: Ros2Node,
}

impl SimRos2 {
    /// Joins `cfg`'s domain on its networks and creates the endpoints. Callers check first
    /// that the networks stay on this computer ([`crate::network::check_dds_networks`]).
    ///
    /// # Errors
    /// When rustdds cannot create an entity, or a network is not on this computer.
    pub fn new(cfg: &Ros2Config) -> Result<Self> {
        let node = Ros2Node::new(cfg.domain_id, &cfg.networks).context("ROS 2 participant")?;
        let q = || node::qos(Reliable::Reliable, cfg.history_depth);
        let cmd_type = if cfg.cmd_vel_stamped {
            TwistStamped::DDS_TYPE
        } else {
            Twist::DDS_TYPE
        };
        Ok(Self {
            depth: node.writer(&cfg.depth_topic, Image::DDS_TYPE, q())?,
            info: node.writer(&cfg.depth_info_topic, CameraInfo::DDS_TYPE, q())?,
            colour: node.writer(&cfg.color_topic, Image::DDS_TYPE, q())?,
            odom: node.writer(&cfg.odom_topic, Odometry::DDS_TYPE, q())?,
            // A deep history: commands are taken once a camera period.
            cmd: node.reader(
                &cfg.cmd_vel_topic,
                cmd_type,
                node::qos(Reliable::Reliable, 64),
            )?,
            stamped: cfg.cmd_vel_stamped,
            bad_commands: 0,
            commands: 0,
            _node: node,
        })
    }

    fn header(utime: i64, frame: &str) -> Header {
        Header {
            stamp: Time::from_utime(utime),
            frame_id: frame.into(),
        }
    }

    fn write(w: &RawWriter, what: &str, bytes: Vec<u8>) -> Result<()> {
        node::write(w, what, bytes).with_context(|| format!("publishing {what}"))
    }

    /// The camera info of `k` at `utime`.
    fn camera_info(k: &Intrinsics, utime: i64) -> CameraInfo {
        CameraInfo {
            header: Self::header(utime, "camera_depth_optical_frame"),
            width: k.width,
            height: k.height,
            distortion_model: "plumb_bob".into(),
            d: vec![0.0; 5],
            k: [k.fx, 0.0, k.cx, 0.0, k.fy, k.cy, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [
                k.fx, 0.0, k.cx, 0.0, 0.0, k.fy, k.cy, 0.0, 0.0, 0.0, 1.0, 0.0,
            ],
            ..CameraInfo::default()
        }
    }

    /// Publishes `frame` as a `16UC1` image and its camera info, stamped `utime`.
    ///
    /// # Errors
    /// When a write fails.
    pub fn publish_depth(&self, frame: &DepthFrame, utime: i64) -> Result<()> {
        let k = frame.intrinsics();
        let data: Vec<u8> = frame
            .depth_mm()
            .iter()
            .flat_map(|d| d.to_le_bytes())
            .collect();
        Self::write(
            &self.info,
            "depth camera info",
            Self::camera_info(k, utime).encode(),
        )?;
        let img = Image {
            header: Self::header(utime, "camera_depth_optical_frame"),
            height: k.height,
            width: k.width,
            encoding: "16UC1".into(),
            is_bigendian: 0,
            step: k.width * 2,
            data: &data,
        };
        Self::write(&self.depth, "depth", img.encode())
    }

    /// Publishes `img` as an `rgb8` image stamped `utime`.
    ///
    /// # Errors
    /// When the write fails.
    pub fn publish_rgb(&self, img: &RgbImage, utime: i64) -> Result<()> {
        let m = Image {
            header: Self::header(utime, "camera_color_optical_frame"),
            height: img.height,
            width: img.width,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: img.width * 3,
            data: &img.data,
        };
        Self::write(&self.colour, "colour", m.encode())
    }

    /// Publishes the odometry: `pose` and the body velocity (`v` forward, `w` yaw rate).
    ///
    /// # Errors
    /// When the write fails.
    pub fn publish_odom(&self, pose: Pose2, v: f64, w: f64, utime: i64) -> Result<()> {
        let o = Odometry {
            header: Self::header(utime, "odom"),
            child_frame_id: "base_link".into(),
            position: Vector3 {
                x: pose.x,
                y: pose.y,
                z: 0.0,
            },
            orientation: yaw_quaternion(pose.yaw),
            linear: Vector3 {
                x: v,
                y: 0.0,
                z: 0.0,
            },
            angular: Vector3 {
                x: 0.0,
                y: 0.0,
                z: w,
            },
            ..Odometry::default()
        };
        Self::write(&self.odom, "odometry", o.encode())
    }

    /// Malformed messages on the input topics, as a faulty driver might send them: a colour
    /// image in an encoding the bridge does not read, one shorter than its size, a depth image
    /// that is not CDR at all, a depth image of another size than its camera info, and
    /// odometry with NaN. Returns how many were sent.
    ///
    /// # Errors
    /// When a write fails.
    pub fn publish_malformed(&self, k: &Intrinsics, utime: i64) -> Result<usize> {
        let colour = |encoding: &str, data: &[u8]| {
            Image {
                header: Self::header(utime, "camera_color_optical_frame"),
                height: 2,
                width: 2,
                encoding: encoding.into(),
                is_bigendian: 0,
                step: 6,
                data,
            }
            .encode()
        };
        Self::write(&self.colour, "colour", colour("bayer_rggb8", &[0; 12]))?;
        Self::write(&self.colour, "colour", colour("rgb8", &[0; 11]))?;
        Self::write(&self.depth, "depth", vec![0, 1, 0, 0, 0xde, 0xad])?;
        let narrow = vec![0u8; (k.width as usize - 1) * k.height as usize * 2];
        let img = Image {
            header: Self::header(utime, "camera_depth_optical_frame"),
            height: k.height,
            width: k.width - 1,
            encoding: "16UC1".into(),
            is_bigendian: 0,
            step: (k.width - 1) * 2,
            data: &narrow,
        };
        Self::write(&self.depth, "depth", img.encode())?;
        let mut o = Odometry {
            header: Self::header(utime, "odom"),
            ..Odometry::default()
        };
        o.position.x = f64::NAN;
        Self::write(&self.odom, "odometry", o.encode())?;
        Ok(5)
    }

    /// The newest command received since the last call (`None`: none came).
    pub fn latest_command(&mut self) -> Option<Command> {
        let mut latest = None;
        for s in node::take(&mut self.cmd, 1024) {
            let twist = if self.stamped {
                TwistStamped::decode(&s.0).map(|t| t.twist)
            } else {
                Twist::decode(&s.0)
            };
            match twist {
                Ok(t) => {
                    self.commands += 1;
                    latest = Some(Command {
                        v: t.linear.x,
                        w: t.angular.z,
                    });
                }
                Err(_) => self.bad_commands += 1,
            }
        }
        latest
    }
}
