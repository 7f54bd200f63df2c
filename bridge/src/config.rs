//! The bridge's configuration: one TOML file, every key documented in
//! `bridge/config/default.toml`, validated on load with messages that name the key.
//!
//! | section | what |
//! |---|---|
//! | `[lcm]` | provider URL and channel names |
//! | `[lcm.limits]` | largest accepted payload per input stream, bytes |
//! | `[operator]` | the operator key that START and goals must be signed with |
//! | `[runtime]` | command and telemetry rates, operator start |
//! | `[safety]` | stream deadlines and the planner-error latch |
//! | `[semantic]` | candidate source (model directory, samples, rate, threads, seed) |
//! | `[estop]` | serial e-stop (`transport::estop`) |
//! | `[inputs]` | where each sensor stream comes from: `lcm` or `ros2` |
//! | `[ros2]` | ROS 2 domain, networks, topics and QoS (`crate::transport::ros2`) |
//! | `[planner]` | the geometric module: `semgeonav_core::Config` (mode, TTC, cost terms, ...) |
//!
//! A missing key takes its default; an unknown key is an error.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A configuration that failed to load, naming the offending key where there is one.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read configuration {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why (shown by `{:#}` chains as the cause).
        source: std::io::Error,
    },
    /// Not TOML, a wrong type, or an unknown key (the message names it).
    #[error("invalid configuration")]
    Parse(#[source] toml::de::Error),
    /// A value out of range.
    #[error("invalid configuration `{key}`: {message}")]
    Invalid {
        /// Dotted key, e.g. `safety.depth_timeout_s`.
        key: String,
        /// What is wrong.
        message: String,
    },
}

impl ConfigError {
    pub(crate) fn invalid(key: &str, message: impl Into<String>) -> Self {
        Self::Invalid {
            key: key.to_owned(),
            message: message.into(),
        }
    }
}

/// The whole file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeConfig {
    /// LCM provider and channels.
    pub lcm: LcmConfig,
    /// The operator key.
    pub operator: OperatorConfig,
    /// Loop rates.
    pub runtime: RuntimeConfig,
    /// Safety monitor.
    pub safety: SafetyConfig,
    /// Semantic module.
    pub semantic: SemanticConfig,
    /// Serial e-stop.
    pub estop: crate::transport::estop::EstopConfig,
    /// The robot's command link.
    pub robot: RobotConfig,
    /// Where each sensor stream comes from.
    pub inputs: InputsConfig,
    /// ROS 2 topics, for streams and links that use them.
    pub ros2: Ros2Config,
    /// The field log.
    pub log: LogConfig,
    /// The live Foxglove WebSocket server.
    pub foxglove: FoxgloveConfig,
    /// Geometric module.
    pub planner: semgeonav_core::Config,
}

/// `[lcm]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LcmConfig {
    /// liblcm provider URL: `udpm://group:port?ttl=0...` or `memq://` (in-process).
    pub url: String,
    /// Channel names.
    pub channels: Channels,
    /// Payload limits.
    pub limits: Limits,
    /// Run even when the `udpm://` group is routed to an interface other than loopback, where
    /// other computers can send depth, odometry and operator messages (false: refuse).
    pub allow_lan: bool,
}

impl Default for LcmConfig {
    fn default() -> Self {
        Self {
            url: "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304".into(),
            channels: Channels::default(),
            limits: Limits::default(),
            allow_lan: false,
        }
    }
}

/// `[operator]`: STARTs and goals are obeyed only when signed with this key
/// ([`crate::safety::auth`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OperatorConfig {
    /// The key file (64 hexadecimal digits; mode 0600 or 0640); a relative path is taken from
    /// the configuration file's folder.
    pub key_file: PathBuf,
    /// A signed message stamped further than this from the bridge's clock is refused,
    /// seconds.
    pub max_skew_s: f64,
}

impl Default for OperatorConfig {
    fn default() -> Self {
        Self {
            key_file: PathBuf::from(crate::safety::auth::DEFAULT_KEY_FILE),
            max_skew_s: 5.0,
        }
    }
}

/// `[lcm.channels]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Channels {
    /// Depth frames in (`depth_image_t`).
    pub depth: String,
    /// Colour frames in (`rgb_image_t`).
    pub rgb: String,
    /// Odometry in (`robot_state_t`).
    pub state: String,
    /// Goal images in (`goal_selection_t`).
    pub goal: String,
    /// Operator commands in (`operator_command_t`).
    pub operator: String,
    /// Velocity commands out (`velocity_command_t`).
    pub command: String,
    /// Telemetry out (`telemetry_t`).
    pub telemetry: String,
}

impl Default for Channels {
    fn default() -> Self {
        Self {
            depth: "SEMGEONAV_DEPTH".into(),
            rgb: "SEMGEONAV_RGB".into(),
            state: "SEMGEONAV_STATE".into(),
            goal: "SEMGEONAV_GOAL".into(),
            operator: "SEMGEONAV_OPERATOR".into(),
            command: "SEMGEONAV_COMMAND".into(),
            telemetry: "SEMGEONAV_TELEMETRY".into(),
        }
    }
}

impl Channels {
    /// `(key, name)` of every channel.
    pub fn all(&self) -> [(&'static str, &str); 7] {
        [
            ("depth", &self.depth),
            ("rgb", &self.rgb),
            ("state", &self.state),
            ("goal", &self.goal),
            ("operator", &self.operator),
            ("command", &self.command),
            ("telemetry", &self.telemetry),
        ]
    }

    /// The same channels with `prefix` in front of every name.
    pub fn with_prefix(&self, prefix: &str) -> Self {
        let p = |s: &str| format!("{prefix}{s}");
        Self {
            depth: p(&self.depth),
            rgb: p(&self.rgb),
            state: p(&self.state),
            goal: p(&self.goal),
            operator: p(&self.operator),
            command: p(&self.command),
            telemetry: p(&self.telemetry),
        }
    }
}

/// `[lcm.limits]`: payloads above these are counted as malformed and dropped undecoded.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Depth frame, bytes (1280 x 720 Z16 is 1.8 MB).
    pub depth_bytes: usize,
    /// Colour frame, bytes.
    pub rgb_bytes: usize,
    /// Goal selection, bytes.
    pub goal_bytes: usize,
    /// Robot state and operator commands, bytes.
    pub small_bytes: usize,
    /// Longest side of an RGB frame or goal image, pixels: checked from the message (and a
    /// JPEG's header) before anything is decoded.
    pub image_side: usize,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            depth_bytes: 4 << 20,
            rgb_bytes: 4 << 20,
            goal_bytes: 4 << 20,
            small_bytes: 4096,
            image_side: DEFAULT_IMAGE_SIDE,
        }
    }
}

/// Default of `lcm.limits.image_side`: the Go2's front camera and the usual RealSense colour
/// modes are 1280 x 720 at most (the model itself takes 96 x 96 after a 4:3 crop).
pub const DEFAULT_IMAGE_SIDE: usize = 1280;

/// `[runtime]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RuntimeConfig {
    /// Velocity commands are re-sent at this rate while running, Hz (20-50).
    pub command_hz: f64,
    /// Telemetry rate, Hz (telemetry also goes out on every stop change).
    pub telemetry_hz: f64,
    /// Wait for the operator's START before the first motion (false: start at once).
    pub require_start: bool,
    /// Explicit stop commands sent on exit.
    pub exit_stop_repeats: u32,
    /// `SCHED_FIFO` priority of the frame path's threads (1-89; 0: normal priority), see
    /// [`crate::process::realtime`].
    pub realtime_priority: u8,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        Self {
            command_hz: 30.0,
            telemetry_hz: 10.0,
            require_start: true,
            exit_stop_repeats: 5,
            realtime_priority: 0,
        }
    }
}

/// `[foxglove]`: a live Foxglove WebSocket server on the bridge ([`crate::foxglove::live`]): the
/// camera images, the obstacle set, the trajectories, the pose, telemetry and commands as
/// they happen, in the topics and schemas of `semgeonav-bridge export --mcap`. Bound to
/// loopback by default: operators reach it through an SSH tunnel
/// (`ssh -L 8765:localhost:8765 ROBOT`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FoxgloveConfig {
    /// Run the server.
    pub enabled: bool,
    /// Address to listen on (an IP address; `127.0.0.1`: this computer only).
    pub host: String,
    /// TCP port (0: any free one, said in the bridge's log).
    pub port: u16,
    /// Each camera's images are sent at most this often, Hz (0: every frame).
    pub image_hz: f64,
    /// Messages waiting for the server's thread before new ones are dropped (and counted).
    pub queue: usize,
}

impl Default for FoxgloveConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            host: "127.0.0.1".into(),
            port: 8765,
            image_hz: 5.0,
            queue: 64,
        }
    }
}

/// `[log]`: the field log (LCM log files: every input as received, every output, the
/// geometric loop's steps; see [`crate::fieldlog::file`] and `semgeonav-bridge replay`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LogConfig {
    /// Keep a field log.
    pub enabled: bool,
    /// Folder of the logs: every run writes `bridge-YYYYMMDD-HHMMSS.lcmlog` (UTC) there.
    pub dir: PathBuf,
    /// One fixed file instead (what `--log FILE` sets); empty: a new file per run in `dir`.
    pub file: PathBuf,
    /// A file is closed and the next begun at this size, MiB (`NAME.1.lcmlog`, ...).
    pub max_file_mb: u64,
    /// Files of a run kept, the oldest removed beyond (0: all).
    pub max_files: u32,
    /// Runs whose logs are kept in `dir`: when a run begins, the logs of the oldest runs
    /// beyond are removed (0: all kept). Not applied to a fixed `file`.
    pub max_runs: u32,
    /// Bytes waiting for the disk before new records are dropped (and counted), MiB.
    pub queue_mb: u64,
    /// Written records reach the file at least this often, seconds (what survives a crash).
    pub flush_s: f64,
}

impl Default for LogConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            dir: PathBuf::from("/var/log/semgeonav"),
            file: PathBuf::new(),
            max_file_mb: 1024,
            max_files: 0,
            max_runs: 20,
            queue_mb: 64,
            flush_s: 0.5,
        }
    }
}

impl LogConfig {
    /// The first file of a run that starts at `utime` (µs since the Unix epoch).
    pub fn path_at(&self, utime: i64) -> PathBuf {
        if !self.file.as_os_str().is_empty() {
            return self.file.clone();
        }
        self.dir.join(format!(
            "bridge-{}.lcmlog",
            utc_stamp(utime.div_euclid(1_000_000))
        ))
    }
}

impl LogConfig {
    /// Removes the logs of the oldest runs in `dir` so that, with the run about to begin,
    /// at most `max_runs` are there; returns the files removed. Only files this bridge
    /// names (`bridge-YYYYMMDD-HHMMSS.lcmlog` and their rotated `....K.lcmlog`) are touched.
    pub fn prune_runs(&self) -> Vec<PathBuf> {
        if self.max_runs == 0 || !self.file.as_os_str().is_empty() {
            return Vec::new();
        }
        let Ok(entries) = std::fs::read_dir(&self.dir) else {
            return Vec::new();
        };
        // Run stamp -> its files.
        let mut runs: std::collections::BTreeMap<String, Vec<PathBuf>> = Default::default();
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let Some(rest) = name.strip_prefix("bridge-") else {
                continue;
            };
            let stamp = rest.get(..15).unwrap_or_default();
            let tail = rest.get(15..).unwrap_or_default();
            let ours = stamp.len() == 15
                && stamp.bytes().enumerate().all(|(i, b)| {
                    if i == 8 {
                        b == b'-'
                    } else {
                        b.is_ascii_digit()
                    }
                })
                && (tail == ".lcmlog"
                    || tail
                        .strip_prefix('.')
                        .and_then(|t| t.strip_suffix(".lcmlog"))
                        .is_some_and(|k| !k.is_empty() && k.bytes().all(|b| b.is_ascii_digit())));
            if ours {
                runs.entry(stamp.to_owned()).or_default().push(e.path());
            }
        }
        let keep = self.max_runs as usize - 1;
        let old = runs.len().saturating_sub(keep);
        let mut removed = Vec::new();
        for (_, files) in runs.into_iter().take(old) {
            for f in files {
                if std::fs::remove_file(&f).is_ok() {
                    removed.push(f);
                }
            }
        }
        removed
    }
}

/// `YYYYMMDD-HHMMSS` in UTC for `secs` since the Unix epoch (proleptic Gregorian).
pub fn utc_stamp(secs: i64) -> String {
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's civil_from_days.
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}{month:02}{day:02}-{:02}{:02}{:02}",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// `[safety]`: deadlines after which the robot is stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyConfig {
    /// Depth older than this stops the robot, seconds.
    pub depth_timeout_s: f64,
    /// Candidates older than this stop the robot, seconds.
    pub candidates_timeout_s: f64,
    /// Robot state older than this stops the robot, seconds.
    pub state_timeout_s: f64,
    /// This many planner errors in a row latch a stop until the operator's START.
    pub planner_error_latch: u32,
    /// `[safety.depth]`: frames that do not show the world stop the robot.
    pub depth: semgeonav_core::geometry::DepthCheckConfig,
    /// `[safety.calibration]`: how far a frame's own intrinsics and mount may be from the
    /// configured camera (`[planner.camera]`) before the frame is refused.
    pub calibration: semgeonav_core::geometry::CalibrationTolerance,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            depth_timeout_s: 0.2,
            candidates_timeout_s: 1.0,
            state_timeout_s: 0.5,
            planner_error_latch: 10,
            depth: semgeonav_core::geometry::DepthCheckConfig::default(),
            calibration: semgeonav_core::geometry::CalibrationTolerance::default(),
        }
    }
}

/// Where candidates come from (`semantic.source`, and `semgeonav-hil eval --candidates`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    /// The learned policy of a model directory (`semantic.model_dir`, `eval --model`).
    #[default]
    Model,
    /// The simulator's goal-knowing oracle (only in `semgeonav-hil`).
    Oracle,
}

/// `semantic.route_root` by default: where `record-route` output is kept on the robot.
pub const DEFAULT_ROUTE_ROOT: &str = "/var/lib/semgeonav/routes";

/// `[semantic]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SemanticConfig {
    /// `model` or `oracle`.
    pub source: SourceKind,
    /// Model directory (`model.toml` + ONNX graphs); relative paths are taken from the
    /// configuration file's folder.
    pub model_dir: PathBuf,
    /// N candidates per cycle.
    pub samples: usize,
    /// Semantic cycles per second at most: the context queue is filled at this rate, which
    /// must match the frame rate the model was trained on (4 Hz for NoMaD data).
    pub rate_hz: f64,
    /// tract threads for the model.
    pub threads: usize,
    /// Seed of the diffusion noise.
    pub seed: u64,
    /// Niceness of the semantic thread (0-19): the geometric loop preempts the model.
    pub nice: i32,
    /// A route to follow (a directory of node images, `crate::route`) instead of the
    /// operator's goal image; empty: none. A relative path is taken from the configuration
    /// file's folder.
    pub route_dir: PathBuf,
    /// The route's destination node (-1: its last node).
    pub route_destination: i64,
    /// Where the routes the operator can pick live: a goal naming route `R` follows
    /// `route_root/R` (a plain directory name, nothing else). A relative path is taken from
    /// the configuration file's folder.
    pub route_root: PathBuf,
    /// `[semantic.topomap]`: localization on the route; its `arrive_threshold` also ends a
    /// goal-image run (the distance head below it declares the goal reached).
    pub topomap: semgeonav_core::semantic::topomap::TopoConfig,
}

impl SemanticConfig {
    /// The name of the route in `route_dir`: its folder's name (empty without one).
    pub fn route_name(&self) -> String {
        self.route_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

impl Default for SemanticConfig {
    fn default() -> Self {
        Self {
            source: SourceKind::Model,
            model_dir: PathBuf::from("../../models/sim-nomad"),
            samples: 8,
            rate_hz: 4.0,
            threads: 1,
            seed: 0,
            nice: 10,
            route_dir: PathBuf::new(),
            route_destination: -1,
            route_root: PathBuf::from(DEFAULT_ROUTE_ROOT),
            topomap: semgeonav_core::semantic::topomap::TopoConfig::default(),
        }
    }
}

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

/// Where velocity commands go.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinkKind {
    /// `velocity_command_t` on `lcm.channels.command` only.
    #[default]
    Lcm,
    /// Also the Go2's sport service over DDS (`[robot.go2]`), with odometry from its
    /// SportModeState.
    Go2,
    /// Also `rc_command_lcmt` on `[robot.rc_command] channel`, for LCM locomotion stacks in the
    /// style of walk-these-ways; odometry from `lcm.channels.state`.
    RcCommand,
    /// Also `geometry_msgs/Twist` (or `TwistStamped`) on `ros2.cmd_vel_topic`, for a ROS 2
    /// robot driver; odometry from `[inputs] state`.
    Ros2,
}

/// `[robot]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotConfig {
    /// `lcm`, `go2`, `rc_command` or `ros2`.
    pub link: LinkKind,
    /// The Go2 DDS link.
    pub go2: Go2LinkConfig,
    /// The `rc_command_lcmt` output.
    pub rc_command: RcCommandConfig,
    /// Robot health thresholds (the Go2's `rt/lowstate`, with `link = "go2"`).
    pub health: crate::safety::robot_health::HealthConfig,
}

/// `[robot.go2]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Go2LinkConfig {
    /// DDS domain (the Go2 uses 0).
    pub domain_id: u16,
    /// The local networks DDS may use, each an interface name (`eth0`) or one of this
    /// computer's IPv4 addresses (`192.168.123.99`): discovery and data go only through them.
    /// Empty: every interface.
    pub networks: Vec<String>,
}

/// `[robot.rc_command]`: joystick-style velocity for walk-these-ways style stacks, which
/// read forward speed as `left_stick[1] * forward_scale` and yaw rate as
/// `-right_stick[0] * yaw_scale`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RcCommandConfig {
    /// LCM channel.
    pub channel: String,
    /// Forward speed at full stick (the stack's own scale), m/s.
    pub forward_scale_mps: f64,
    /// Yaw rate at full stick, rad/s.
    pub yaw_scale_rps: f64,
}

impl Default for RcCommandConfig {
    fn default() -> Self {
        Self {
            channel: "rc_command".into(),
            forward_scale_mps: 1.0,
            yaw_scale_rps: 1.0,
        }
    }
}

/// LCM's channel-name limit.
pub const MAX_CHANNEL_LEN: usize = 63;

fn check_channel(key: &str, name: &str) -> Result<(), ConfigError> {
    if name.is_empty() || name.len() > MAX_CHANNEL_LEN {
        return Err(ConfigError::invalid(
            key,
            format!("channel names have 1 to {MAX_CHANNEL_LEN} characters"),
        ));
    }
    if name.contains('\0') {
        return Err(ConfigError::invalid(key, "channel name contains NUL"));
    }
    Ok(())
}

/// Checks the part of a `udpm://` URL after the scheme: `GROUP:PORT[?options]` with a
/// multicast IPv4 group, a port 1-65535 and, if given, `ttl` 0-255 (liblcm only says
/// "Failed to initialize LCM." for any of these).
fn check_udpm(rest: &str) -> Result<(), String> {
    let (addr, options) = rest.split_once('?').unwrap_or((rest, ""));
    let (group, port) = addr
        .rsplit_once(':')
        .ok_or_else(|| "expected udpm://GROUP:PORT".to_owned())?;
    let group: std::net::Ipv4Addr = group
        .parse()
        .map_err(|_| format!("{group:?} is not an IPv4 address"))?;
    if !group.is_multicast() {
        return Err(format!(
            "{group} is not a multicast group (224.0.0.0-239.255.255.255)"
        ));
    }
    match port.parse::<u16>() {
        Ok(p) if p > 0 => {}
        _ => return Err(format!("{port:?} is not a port (1-65535)")),
    }
    for option in options.split('&').filter(|o| !o.is_empty()) {
        if let Some(ttl) = option.strip_prefix("ttl=")
            && ttl.parse::<u8>().is_err()
        {
            return Err(format!("ttl {ttl:?} is not 0-255"));
        }
    }
    Ok(())
}

impl BridgeConfig {
    /// The safety checks this configuration switches off, each said as what it leaves the
    /// robot open to (empty: every check on). `check-config` and `run` print them.
    pub fn safety_warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if !self.safety.depth.enabled {
            w.push(
                "safety.depth.enabled = false: the depth check is off; a covered, dead or \
                 stuck depth camera reads as open space and the robot drives blind"
                    .to_owned(),
            );
        }
        w
    }

    /// Where stop commands go when the file at `path` does not load: its `[lcm]` and
    /// `[robot]` sections where each parses and validates on its own, the defaults
    /// otherwise. The bridge sends its start-up stops there before it exits.
    pub fn for_stops(path: &Path) -> Self {
        let mut cfg = Self::default();
        let Some(table) = std::fs::read_to_string(path)
            .ok()
            .and_then(|text| text.parse::<toml::Table>().ok())
        else {
            return cfg;
        };
        let valid_lcm = |lcm: LcmConfig| {
            let candidate = Self {
                lcm,
                ..Self::default()
            };
            candidate.validate().is_ok().then_some(candidate.lcm)
        };
        let lcm_table = table.get("lcm");
        if let Some(lcm) = lcm_table
            .and_then(|v| v.clone().try_into::<LcmConfig>().ok())
            .and_then(valid_lcm)
        {
            cfg.lcm = lcm;
        } else if let Some(lcm_table) = lcm_table {
            // Another key of the section is bad (the limits, say): the URL and the channels
            // still count where each parses and validates.
            if let Some(url) = lcm_table.get("url").and_then(|v| v.as_str()).and_then(|u| {
                valid_lcm(LcmConfig {
                    url: u.to_owned(),
                    ..LcmConfig::default()
                })
            }) {
                cfg.lcm.url = url.url;
            }
            if let Some(lcm) = lcm_table
                .get("channels")
                .and_then(|v| v.clone().try_into::<Channels>().ok())
                .and_then(|channels| {
                    valid_lcm(LcmConfig {
                        url: cfg.lcm.url.clone(),
                        channels,
                        ..LcmConfig::default()
                    })
                })
            {
                cfg.lcm.channels = lcm.channels;
            }
        }
        if let Some(robot) = table
            .get("robot")
            .and_then(|v| v.clone().try_into::<RobotConfig>().ok())
        {
            let candidate = Self {
                lcm: cfg.lcm.clone(),
                robot,
                ..Self::default()
            };
            if candidate.validate().is_ok() {
                cfg.robot = candidate.robot;
            }
        }
        cfg
    }

    /// Parses and validates TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let cfg: Self = toml::from_str(text).map_err(ConfigError::Parse)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads, parses and validates `path`; a relative `semantic.model_dir` or
    /// `operator.key_file` is resolved against the file's folder.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_owned(),
            source,
        })?;
        let mut cfg = Self::from_toml_str(&text)?;
        if cfg.semantic.model_dir.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            cfg.semantic.model_dir = base.join(&cfg.semantic.model_dir);
        }
        if !cfg.semantic.route_dir.as_os_str().is_empty() && cfg.semantic.route_dir.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            cfg.semantic.route_dir = base.join(&cfg.semantic.route_dir);
        }
        if cfg.semantic.route_root.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            cfg.semantic.route_root = base.join(&cfg.semantic.route_root);
        }
        for p in [&mut cfg.log.dir, &mut cfg.log.file] {
            if !p.as_os_str().is_empty() && p.is_relative() {
                *p = path.parent().unwrap_or(Path::new(".")).join(&*p);
            }
        }
        if cfg.operator.key_file.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            cfg.operator.key_file = base.join(&cfg.operator.key_file);
        }
        Ok(cfg)
    }

    /// Checks every value; the error names the first offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let url = &self.lcm.url;
        if let Some(rest) = url.strip_prefix("udpm://") {
            check_udpm(rest)
                .map_err(|why| ConfigError::invalid("lcm.url", format!("{url:?}: {why}")))?;
        } else if !url.starts_with("memq://") {
            return Err(ConfigError::invalid(
                "lcm.url",
                format!("must be a udpm:// or memq:// URL, got {url:?}"),
            ));
        }
        let mut seen: Vec<&str> = Vec::new();
        let rc = (
            "robot.rc_command.channel".to_owned(),
            self.robot.rc_command.channel.as_str(),
        );
        let channels = self
            .lcm
            .channels
            .all()
            .into_iter()
            .map(|(key, name)| (format!("lcm.channels.{key}"), name));
        for (key, name) in channels.chain(std::iter::once(rc)) {
            check_channel(&key, name)?;
            if seen.contains(&name) {
                return Err(ConfigError::invalid(
                    &key,
                    format!("channel {name:?} is used twice"),
                ));
            }
            seen.push(name);
        }
        let limits = &self.lcm.limits;
        for (key, value) in [
            ("depth_bytes", limits.depth_bytes),
            ("rgb_bytes", limits.rgb_bytes),
            ("goal_bytes", limits.goal_bytes),
            ("small_bytes", limits.small_bytes),
        ] {
            if !(64..=(64 << 20)).contains(&value) {
                return Err(ConfigError::invalid(
                    &format!("lcm.limits.{key}"),
                    format!("must be within 64 B and 64 MiB, got {value}"),
                ));
            }
        }
        let skew = self.operator.max_skew_s;
        if !(skew > 0.0 && skew <= 300.0) {
            return Err(ConfigError::invalid(
                "operator.max_skew_s",
                format!("must be within (0, 300] s, got {skew}"),
            ));
        }
        if self.operator.key_file.as_os_str().is_empty() {
            return Err(ConfigError::invalid(
                "operator.key_file",
                "must name the operator key file",
            ));
        }
        let side = self.lcm.limits.image_side;
        let max_side = crate::convert::MAX_SIDE as usize;
        if !(16..=max_side).contains(&side) {
            return Err(ConfigError::invalid(
                "lcm.limits.image_side",
                format!("must be within 16 and {max_side} pixels, got {side}"),
            ));
        }
        let rt = &self.runtime;
        if !(20.0..=50.0).contains(&rt.command_hz) {
            return Err(ConfigError::invalid(
                "runtime.command_hz",
                format!("must be within 20 and 50 Hz, got {}", rt.command_hz),
            ));
        }
        if !(0.1..=100.0).contains(&rt.telemetry_hz) {
            return Err(ConfigError::invalid(
                "runtime.telemetry_hz",
                format!("must be within 0.1 and 100 Hz, got {}", rt.telemetry_hz),
            ));
        }
        for (key, value) in [
            ("depth_timeout_s", self.safety.depth_timeout_s),
            ("candidates_timeout_s", self.safety.candidates_timeout_s),
            ("state_timeout_s", self.safety.state_timeout_s),
        ] {
            if !(value > 0.0 && value <= 10.0) {
                return Err(ConfigError::invalid(
                    &format!("safety.{key}"),
                    format!("must be within (0, 10] s, got {value}"),
                ));
            }
        }
        let core_err = |e: semgeonav_core::ConfigError| ConfigError::Invalid {
            key: e.key,
            message: e.message,
        };
        self.safety
            .depth
            .validate("safety.depth")
            .map_err(core_err)?;
        self.safety
            .calibration
            .validate("safety.calibration")
            .map_err(core_err)?;
        if !(1..=1000).contains(&self.safety.planner_error_latch) {
            return Err(ConfigError::invalid(
                "safety.planner_error_latch",
                format!(
                    "must be within 1 and 1000, got {}",
                    self.safety.planner_error_latch
                ),
            ));
        }
        // The exit stops go out 5 ms apart: at most half a second, then the process exits.
        if !(1..=100).contains(&self.runtime.exit_stop_repeats) {
            return Err(ConfigError::invalid(
                "runtime.exit_stop_repeats",
                format!(
                    "must be within 1 and 100, got {}",
                    self.runtime.exit_stop_repeats
                ),
            ));
        }
        let log = &self.log;
        if log.enabled && log.file.as_os_str().is_empty() && log.dir.as_os_str().is_empty() {
            return Err(ConfigError::invalid(
                "log.dir",
                "must name a folder (or log.file a file)",
            ));
        }
        if !(1..=1 << 20).contains(&log.max_file_mb) {
            return Err(ConfigError::invalid(
                "log.max_file_mb",
                format!("must be within 1 and 1048576 MiB, got {}", log.max_file_mb),
            ));
        }
        if !(1..=4096).contains(&log.queue_mb) {
            return Err(ConfigError::invalid(
                "log.queue_mb",
                format!("must be within 1 and 4096 MiB, got {}", log.queue_mb),
            ));
        }
        if !(log.flush_s > 0.0 && log.flush_s <= 60.0) {
            return Err(ConfigError::invalid(
                "log.flush_s",
                format!("must be within (0, 60] s, got {}", log.flush_s),
            ));
        }
        let fox = &self.foxglove;
        if fox.host.parse::<std::net::IpAddr>().is_err() {
            return Err(ConfigError::invalid(
                "foxglove.host",
                format!(
                    "must be an IP address (127.0.0.1: this computer only), got {:?}",
                    fox.host
                ),
            ));
        }
        if !(fox.image_hz >= 0.0 && fox.image_hz <= 1000.0) {
            return Err(ConfigError::invalid(
                "foxglove.image_hz",
                format!(
                    "must be within 0 (every frame) and 1000 Hz, got {}",
                    fox.image_hz
                ),
            ));
        }
        if !(1..=65_536).contains(&fox.queue) {
            return Err(ConfigError::invalid(
                "foxglove.queue",
                format!("must be within 1 and 65536 messages, got {}", fox.queue),
            ));
        }
        if self.runtime.realtime_priority > crate::process::realtime::MAX_PRIORITY {
            return Err(ConfigError::invalid(
                "runtime.realtime_priority",
                format!(
                    "must be within 0 (normal priority) and {}, got {}",
                    crate::process::realtime::MAX_PRIORITY,
                    self.runtime.realtime_priority
                ),
            ));
        }
        for (key, source) in [
            ("inputs.depth", self.inputs.depth),
            ("inputs.state", self.inputs.state),
        ] {
            if source == InputSource::Go2 {
                return Err(ConfigError::invalid(
                    key,
                    "only rgb can come from the Go2 (its front camera); the Go2's odometry \
                     comes with robot.link = \"go2\"",
                ));
            }
        }
        if self.inputs.state == InputSource::Ros2 && self.robot.link == LinkKind::Go2 {
            return Err(ConfigError::invalid(
                "inputs.state",
                "with robot.link = \"go2\" the Go2's SportModeState is the odometry: a second \
                 source from ROS 2 would interleave two poses (use state = \"lcm\" or another \
                 link)",
            ));
        }
        let r = &self.ros2;
        for (key, topic) in [
            ("ros2.depth_topic", &r.depth_topic),
            ("ros2.depth_info_topic", &r.depth_info_topic),
            ("ros2.color_topic", &r.color_topic),
            ("ros2.odom_topic", &r.odom_topic),
            ("ros2.cmd_vel_topic", &r.cmd_vel_topic),
        ] {
            crate::transport::ros2::node::dds_topic(topic)
                .map_err(|e| ConfigError::invalid(key, e.to_string()))?;
        }
        if r.depth_topic == r.depth_info_topic || r.depth_topic == r.color_topic {
            return Err(ConfigError::invalid(
                "ros2.depth_topic",
                "must differ from depth_info_topic and color_topic",
            ));
        }
        if !(1..=100).contains(&r.history_depth) {
            return Err(ConfigError::invalid(
                "ros2.history_depth",
                format!("must be within 1 and 100, got {}", r.history_depth),
            ));
        }
        if r.networks.len() > 16 {
            return Err(ConfigError::invalid(
                "ros2.networks",
                format!("at most 16 entries, got {}", r.networks.len()),
            ));
        }
        if self.ros2.domain_id > 232 {
            return Err(ConfigError::invalid(
                "ros2.domain_id",
                format!("must be within 0 and 232, got {}", self.ros2.domain_id),
            ));
        }
        self.robot.health.validate()?;
        if self.robot.go2.networks.len() > 16 {
            return Err(ConfigError::invalid(
                "robot.go2.networks",
                format!("at most 16 entries, got {}", self.robot.go2.networks.len()),
            ));
        }
        let sem = &self.semantic;
        if !(1..=64).contains(&sem.samples) {
            return Err(ConfigError::invalid(
                "semantic.samples",
                format!("must be within 1 and 64, got {}", sem.samples),
            ));
        }
        if !(0.1..=30.0).contains(&sem.rate_hz) {
            return Err(ConfigError::invalid(
                "semantic.rate_hz",
                format!("must be within 0.1 and 30 Hz, got {}", sem.rate_hz),
            ));
        }
        if !(1..=16).contains(&sem.threads) {
            return Err(ConfigError::invalid(
                "semantic.threads",
                format!("must be within 1 and 16, got {}", sem.threads),
            ));
        }
        if sem.route_destination < -1 {
            return Err(ConfigError::invalid(
                "semantic.route_destination",
                format!("must be a node number or -1, got {}", sem.route_destination),
            ));
        }
        sem.topomap
            .validate("semantic.topomap")
            .map_err(|e| ConfigError::Invalid {
                key: e.key,
                message: e.message,
            })?;
        if !(0..=19).contains(&sem.nice) {
            return Err(ConfigError::invalid(
                "semantic.nice",
                format!("must be within 0 and 19, got {}", sem.nice),
            ));
        }
        let e = &self.estop;
        if e.enabled && e.device.is_empty() {
            return Err(ConfigError::invalid(
                "estop.device",
                "must name the serial port",
            ));
        }
        if !(1200..=4_000_000).contains(&e.baud) {
            return Err(ConfigError::invalid(
                "estop.baud",
                format!("must be within 1200 and 4000000, got {}", e.baud),
            ));
        }
        if !(0.05..=2.0).contains(&e.heartbeat_timeout_s) {
            return Err(ConfigError::invalid(
                "estop.heartbeat_timeout_s",
                format!("must be within 0.05 and 2 s, got {}", e.heartbeat_timeout_s),
            ));
        }
        let rc = &self.robot.rc_command;
        for (key, scale) in [
            ("robot.rc_command.forward_scale_mps", rc.forward_scale_mps),
            ("robot.rc_command.yaw_scale_rps", rc.yaw_scale_rps),
        ] {
            if !(scale.is_finite() && scale > 0.0 && scale <= 10.0) {
                return Err(ConfigError::invalid(
                    key,
                    format!("must be within 0 and 10, got {scale}"),
                ));
            }
        }
        for (i, net) in self.robot.go2.networks.iter().enumerate() {
            if net.trim().is_empty() || net.len() > 64 {
                return Err(ConfigError::invalid(
                    &format!("robot.go2.networks[{i}]"),
                    "must be an interface name or an IPv4 address",
                ));
            }
        }
        if self.robot.go2.domain_id > 232 {
            return Err(ConfigError::invalid(
                "robot.go2.domain_id",
                format!("DDS domains are 0-232, got {}", self.robot.go2.domain_id),
            ));
        }
        if !(0.05..=10.0).contains(&e.reopen_s) {
            return Err(ConfigError::invalid(
                "estop.reopen_s",
                format!("must be within 0.05 and 10 s, got {}", e.reopen_s),
            ));
        }
        self.planner.validate().map_err(|e| ConfigError::Invalid {
            key: format!("planner.{}", e.key),
            message: e.message,
        })
    }
}

#[cfg(test)]
mod tests {
    use semgeonav_core::error::chain;

    use super::*;

    #[test]
    fn the_shipped_default_file_is_the_default_configuration() {
        let text = include_str!("../config/default.toml");
        let cfg = BridgeConfig::from_toml_str(text).unwrap();
        assert_eq!(cfg, BridgeConfig::default());
    }

    #[test]
    fn a_fixed_length_array_of_another_length_is_refused_naming_its_key() {
        for (text, key) in [
            ("[safety.depth]\nrows = [0.1, 0.5, 0.9]\n", "rows"),
            ("[safety.depth]\ncolumns = [0.3]\n", "columns"),
            (
                "[planner.ttc]\nrow_band = [0.2, 0.4, 0.6, 0.8]\n",
                "row_band",
            ),
        ] {
            let err = BridgeConfig::from_toml_str(text).unwrap_err();
            let said = chain(&err);
            assert!(
                said.contains(key) && said.contains("invalid length") && said.contains("exactly 2"),
                "{text}: {said}"
            );
        }
        let ok = BridgeConfig::from_toml_str("[safety.depth]\nrows = [0.5, 0.9]\n").unwrap();
        assert_eq!(ok.safety.depth.rows, [0.5, 0.9]);
    }

    #[test]
    fn a_depth_check_switched_off_is_said_loudly() {
        let text = include_str!("../config/default.toml");
        let cfg = BridgeConfig::from_toml_str(text).unwrap();
        assert!(cfg.safety_warnings().is_empty());
        let off = BridgeConfig::from_toml_str("[safety.depth]\nenabled = false\n").unwrap();
        let w = off.safety_warnings();
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(
            w[0].contains("safety.depth.enabled") && w[0].contains("blind"),
            "{w:?}"
        );
    }

    #[test]
    fn field_log_files_are_named_by_their_utc_start() {
        // 2026-12-22 04:31:36 UTC.
        assert_eq!(utc_stamp(1_797_913_896), "20261222-043136");
        assert_eq!(utc_stamp(0), "19700101-000000");
        // 2024-02-29, a leap day.
        assert_eq!(utc_stamp(1_709_210_096), "20240229-123456");
        let log = LogConfig {
            dir: "/var/log/semgeonav".into(),
            ..LogConfig::default()
        };
        assert_eq!(
            log.path_at(1_797_913_896_123_456),
            PathBuf::from("/var/log/semgeonav/bridge-20261222-043136.lcmlog")
        );
        let fixed = LogConfig {
            file: "/tmp/run.lcmlog".into(),
            ..log
        };
        assert_eq!(fixed.path_at(0), PathBuf::from("/tmp/run.lcmlog"));
        // The oldest runs go, whole (rotated files too); nothing else in the folder.
        let dir = std::env::temp_dir().join(format!("semgeonav-prune-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        for name in [
            "bridge-20261220-090000.lcmlog",
            "bridge-20261220-090000.1.lcmlog",
            "bridge-20261221-090000.lcmlog",
            "bridge-20261222-090000.lcmlog",
            "bridge-notes.lcmlog",
            "other.lcmlog",
        ] {
            std::fs::write(dir.join(name), b"x").unwrap();
        }
        let runs = LogConfig {
            dir: dir.clone(),
            max_runs: 2,
            ..LogConfig::default()
        };
        let mut removed: Vec<String> = runs
            .prune_runs()
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        removed.sort();
        assert_eq!(
            removed,
            [
                "bridge-20261220-090000.1.lcmlog",
                "bridge-20261220-090000.lcmlog",
                "bridge-20261221-090000.lcmlog"
            ]
        );
        let mut left: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(
            left,
            [
                "bridge-20261222-090000.lcmlog",
                "bridge-notes.lcmlog",
                "other.lcmlog"
            ]
        );
        let _ = std::fs::remove_dir_all(&dir);
        for (text, key) in [
            ("[log]\nflush_s = 0.0\n", "log.flush_s"),
            ("[log]\nqueue_mb = 0\n", "log.queue_mb"),
            ("[log]\nmax_file_mb = 0\n", "log.max_file_mb"),
            ("[log]\nenabled = true\ndir = \"\"\n", "log.dir"),
            ("[foxglove]\nhost = \"localhost\"\n", "foxglove.host"),
            ("[foxglove]\nimage_hz = -1.0\n", "foxglove.image_hz"),
            ("[foxglove]\nqueue = 0\n", "foxglove.queue"),
        ] {
            let err = chain(&BridgeConfig::from_toml_str(text).unwrap_err());
            assert!(err.contains(key), "{text}: {err}");
        }
    }

    #[test]
    fn only_rgb_comes_from_the_go2_and_ros2_topics_are_checked() {
        let ok = "[inputs]\nrgb = \"go2\"\ndepth = \"ros2\"\nstate = \"ros2\"\n";
        assert!(BridgeConfig::from_toml_str(ok).is_ok());
        for (text, key) in [
            ("[inputs]\ndepth = \"go2\"\n", "inputs.depth"),
            ("[inputs]\nstate = \"go2\"\n", "inputs.state"),
            ("[ros2]\ndepth_topic = \"/a//b\"\n", "ros2.depth_topic"),
            ("[ros2]\ncmd_vel_topic = \"~/cmd\"\n", "ros2.cmd_vel_topic"),
            ("[ros2]\nhistory_depth = 0\n", "ros2.history_depth"),
            ("[ros2]\ndomain_id = 233\n", "ros2.domain_id"),
            (
                "[robot.health]\nbattery_critical_pct = 40.0\n",
                "robot.health.battery_critical_pct",
            ),
            (
                "[robot]\nlink = \"go2\"\n[inputs]\nstate = \"ros2\"\n",
                "inputs.state",
            ),
        ] {
            let err = chain(&BridgeConfig::from_toml_str(text).unwrap_err());
            assert!(err.contains(key), "{text}: {err}");
        }
    }

    #[test]
    fn lcm_urls_are_checked_before_liblcm_sees_them() {
        for (url, says) in [
            ("udpm://999.1.1.1:7667", "not an IPv4 address"),
            ("udpm://192.0.2.1:7667?ttl=0", "not a multicast group"),
            ("udpm://239.255.76.67", "GROUP:PORT"),
            ("udpm://239.255.76.67:0", "not a port"),
            ("udpm://239.255.76.67:7667?ttl=300", "ttl"),
        ] {
            let err =
                BridgeConfig::from_toml_str(&format!("[lcm]\nurl = \"{url}\"\n")).unwrap_err();
            let text = chain(&err);
            assert!(
                text.contains("lcm.url") && text.contains(says),
                "{url}: {text}"
            );
        }
        let ok = "[lcm]\nurl = \"udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304\"\n";
        assert!(BridgeConfig::from_toml_str(ok).is_ok());
    }

    #[test]
    fn counts_have_upper_bounds() {
        for (text, key) in [
            (
                "[runtime]\nexit_stop_repeats = 4294967295\n",
                "runtime.exit_stop_repeats",
            ),
            (
                "[runtime]\nexit_stop_repeats = 0\n",
                "runtime.exit_stop_repeats",
            ),
            (
                "[safety]\nplanner_error_latch = 1001\n",
                "safety.planner_error_latch",
            ),
            (
                "[runtime]\nrealtime_priority = 90\n",
                "runtime.realtime_priority",
            ),
        ] {
            let err = BridgeConfig::from_toml_str(text).unwrap_err();
            assert!(chain(&err).contains(key), "{text}: {err}");
        }
        let many = format!(
            "[robot.go2]\nnetworks = [{}]\n",
            vec!["\"lo\""; 17].join(", ")
        );
        let err = BridgeConfig::from_toml_str(&many).unwrap_err();
        assert!(chain(&err).contains("robot.go2.networks"), "{err}");
    }

    #[test]
    fn stops_of_a_file_that_does_not_load_go_where_its_lcm_section_says() {
        let dir = std::env::temp_dir().join(format!("semgeonav-stops-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.toml");
        std::fs::write(
            &path,
            "[lcm]\nurl = \"udpm://239.255.76.67:7999?ttl=0\"\n[lcm.channels]\ncommand = \"CMD\"\n\
             [robot]\nlink = \"rc_command\"\n[safety]\ndepth_timeout_s = -1\n",
        )
        .unwrap();
        assert!(BridgeConfig::load(&path).is_err());
        let stops = BridgeConfig::for_stops(&path);
        assert_eq!(stops.lcm.url, "udpm://239.255.76.67:7999?ttl=0");
        assert_eq!(stops.lcm.channels.command, "CMD");
        assert_eq!(stops.robot.link, LinkKind::RcCommand);
        // Not TOML at all, or a bad [lcm]: the defaults.
        std::fs::write(&path, "[lcm\n").unwrap();
        assert_eq!(BridgeConfig::for_stops(&path), BridgeConfig::default());
        std::fs::write(&path, "[lcm]\nurl = \"tcp://x\"\n").unwrap();
        assert_eq!(BridgeConfig::for_stops(&path).lcm, LcmConfig::default());
        // Only the limits are bad: the URL and the channels that parse still count.
        std::fs::write(
            &path,
            "[lcm]\nurl = \"udpm://239.255.76.67:7999?ttl=0\"\n[lcm.channels]\ncommand = \"CMD\"\n\
             [lcm.limits]\ndepth_bytes = \"many\"\n",
        )
        .unwrap();
        assert!(BridgeConfig::load(&path).is_err());
        let stops = BridgeConfig::for_stops(&path);
        assert_eq!(stops.lcm.url, "udpm://239.255.76.67:7999?ttl=0");
        assert_eq!(stops.lcm.channels.command, "CMD");
        assert_eq!(stops.lcm.limits, Limits::default());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn errors_name_the_key() {
        let err = BridgeConfig::from_toml_str("[safety]\ndepth_timeout_s = -1\n").unwrap_err();
        assert!(chain(&err).contains("safety.depth_timeout_s"), "{err}");
        let err = BridgeConfig::from_toml_str("[runtime]\ncommand_hz = 100\n").unwrap_err();
        assert!(chain(&err).contains("runtime.command_hz"), "{err}");
        let err = BridgeConfig::from_toml_str("[safety]\ndepth_timeout = 1\n").unwrap_err();
        assert!(chain(&err).contains("depth_timeout"), "{err}");
        let err = BridgeConfig::from_toml_str("[planner.ttc]\ntau_ttc_s = -1\n").unwrap_err();
        assert!(chain(&err).contains("planner.ttc.tau_ttc_s"), "{err}");
        let err =
            BridgeConfig::from_toml_str("[lcm.channels]\nrgb = \"SEMGEONAV_DEPTH\"\n").unwrap_err();
        assert!(chain(&err).contains("lcm.channels.rgb"), "{err}");
        let err = BridgeConfig::from_toml_str("[lcm]\nurl = \"tcp://x\"\n").unwrap_err();
        assert!(chain(&err).contains("lcm.url"), "{err}");
    }

    #[test]
    fn prefixed_channels_stay_distinct() {
        let c = Channels::default().with_prefix("T1_");
        assert_eq!(c.depth, "T1_SEMGEONAV_DEPTH");
        let mut cfg = BridgeConfig::default();
        cfg.lcm.channels = c;
        cfg.validate().unwrap();
    }
}
