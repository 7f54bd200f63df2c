//! The runtime with every sensor stream from ROS 2 and Twist commands out, over real RTPS on
//! loopback: a peer publishes camera info, depth frames, colour frames and odometry the way
//! `realsense2_camera` and a robot driver do (ROS 2 topic and type names), and reads the
//! bridge's `TwistStamped` commands.
//!
//! Checked: depth frames wait for their camera info, then are planned on; the robot is driven
//! (forward twists at the command rate); malformed images and NaN odometry are counted per
//! stream and never planned on while the robot keeps driving; the exit stops are the last
//! twists the robot gets, and they are zero.
//!
//! Needs multicast on loopback (the test command's network namespace). Its own DDS domain.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use common::{KEY, SMALL_CAMERA, Straight, ros2_config};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use semgeonav_bridge::config::BridgeConfig;
use semgeonav_bridge::msgs::{self, LcmMessage};
use semgeonav_bridge::runtime::{Hooks, Runtime, Stream};
use semgeonav_bridge::transport::go2::dds::{MatchState, poll_until};
use semgeonav_bridge::transport::lcm::Publisher;
use semgeonav_bridge::transport::ros2::msg::{
    CameraInfo, Header, Image, Odometry, Ros2Message, Time, TwistStamped, yaw_quaternion,
};
use semgeonav_bridge::transport::ros2::node::{self, RawWriter, Reliable, Ros2Node};
use semgeonav_core::geometry::Intrinsics;

const DOMAIN: u16 = 71;
const CAMERA: Intrinsics = SMALL_CAMERA;

fn now_stamp() -> Time {
    let us = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_micros() as i64;
    Time::from_utime(us)
}

fn header(frame: &str) -> Header {
    Header {
        stamp: now_stamp(),
        frame_id: frame.into(),
    }
}

/// A wall 8 m ahead, sloping 1 mm a column (a plausible frame), 16UC1.
fn depth_bytes() -> Vec<u8> {
    (0..80 * 60)
        .flat_map(|i| (8000u16 + (i % 80) as u16).to_le_bytes())
        .collect()
}

fn camera_info() -> CameraInfo {
    CameraInfo {
        header: header("camera_depth_optical_frame"),
        width: CAMERA.width,
        height: CAMERA.height,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: [
            CAMERA.fx, 0.0, CAMERA.cx, 0.0, CAMERA.fy, CAMERA.cy, 0.0, 0.0, 1.0,
        ],
        ..CameraInfo::default()
    }
}

fn odometry(x: f64, nan: bool) -> Odometry {
    let mut o = Odometry {
        header: header("odom"),
        child_frame_id: "base_link".into(),
        orientation: yaw_quaternion(0.0),
        ..Odometry::default()
    };
    o.position.x = if nan { f64::NAN } else { x };
    o
}

struct Peer {
    /// The match states of the four writers and the reader (events are consumed once).
    matches: Vec<MatchState>,
    depth: RawWriter,
    info: RawWriter,
    colour: RawWriter,
    odom: RawWriter,
    cmd: node::RawReader,
    node: Ros2Node,
}

impl Peer {
    fn new(cfg: &BridgeConfig) -> Self {
        Self::reading(cfg, DOMAIN, TwistStamped::DDS_TYPE)
    }

    /// The sensors, and a command reader that announces `cmd_type`, on `domain`.
    fn reading(cfg: &BridgeConfig, domain: u16, cmd_type: &'static str) -> Self {
        let node = Ros2Node::new(domain, &["lo".into()]).unwrap();
        // Reliable writers (realsense2_camera's SYSTEM_DEFAULT), which the bridge's
        // best-effort readers match; nothing is lost on loopback.
        let q = || node::qos(Reliable::Reliable, 10);
        let r = &cfg.ros2;
        Self {
            matches: (0..5).map(|_| MatchState::default()).collect(),
            depth: node.writer(&r.depth_topic, Image::DDS_TYPE, q()).unwrap(),
            info: node
                .writer(&r.depth_info_topic, CameraInfo::DDS_TYPE, q())
                .unwrap(),
            colour: node.writer(&r.color_topic, Image::DDS_TYPE, q()).unwrap(),
            odom: node.writer(&r.odom_topic, Odometry::DDS_TYPE, q()).unwrap(),
            cmd: node
                .reader(
                    &r.cmd_vel_topic,
                    cmd_type,
                    node::qos(Reliable::Reliable, 100),
                )
                .unwrap(),
            node,
        }
    }

    /// The four sensor writers matched with the bridge's readers.
    fn sensors_matched(&mut self, cfg: &BridgeConfig) -> bool {
        let r = &cfg.ros2;
        let mut all = true;
        for (i, (w, topic, ty)) in [
            (&self.depth, &r.depth_topic, Image::DDS_TYPE),
            (&self.info, &r.depth_info_topic, CameraInfo::DDS_TYPE),
            (&self.colour, &r.color_topic, Image::DDS_TYPE),
            (&self.odom, &r.odom_topic, Odometry::DDS_TYPE),
        ]
        .into_iter()
        .enumerate()
        {
            let m = &mut self.matches[i];
            m.update_writer(w, topic);
            all &= m.typed_readers(self.node.participant(), topic, ty) > 0;
        }
        all
    }

    fn matched(&mut self, cfg: &BridgeConfig) -> bool {
        let r = &cfg.ros2;
        let all = self.sensors_matched(cfg);
        let m = &mut self.matches[4];
        m.update_reader(&self.cmd, &r.cmd_vel_topic);
        all && m.typed_writers(
            self.node.participant(),
            &r.cmd_vel_topic,
            TwistStamped::DDS_TYPE,
        ) > 0
    }

    fn send(&self, w: &RawWriter, bytes: Vec<u8>) {
        node::write(w, "test", bytes).unwrap();
    }

    fn depth_frame(&self, data: &[u8], width: u32) {
        let img = Image {
            header: header("camera_depth_optical_frame"),
            height: CAMERA.height,
            width,
            encoding: "16UC1".into(),
            is_bigendian: 0,
            step: width * 2,
            data,
        };
        self.send(&self.depth, img.encode());
    }

    fn colour(&self, encoding: &str, data: &[u8]) {
        let img = Image {
            header: header("camera_color_optical_frame"),
            height: 4,
            width: 4,
            encoding: encoding.into(),
            is_bigendian: 0,
            step: 12,
            data,
        };
        self.send(&self.colour, img.encode());
    }

    fn twists(&mut self) -> Vec<TwistStamped> {
        node::take(&mut self.cmd, 1024)
            .into_iter()
            .map(|s| TwistStamped::decode(&s.0).unwrap())
            .collect()
    }
}

#[test]
fn the_runtime_plans_on_ros2_sensors_and_drives_a_ros2_robot() {
    let mut cfg = ros2_config(DOMAIN);
    cfg.ros2.cmd_vel_stamped = true;
    // With a field log: ROS 2 depth frames go in as the depth_image_t they stand for.
    let log_dir = common::scratch("ros2-field-log");
    cfg.log.enabled = true;
    cfg.log.file = log_dir.join("run.lcmlog");
    cfg.validate().unwrap();

    let mut peer = Peer::new(&cfg);
    let rt = Runtime::new(cfg.clone(), Box::new(Straight), KEY).unwrap();
    let (publisher, out) = Publisher::in_memory();
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&shutdown);
    let bridge = std::thread::spawn(move || rt.run(publisher, flag, Hooks::default()));
    assert!(
        poll_until(Duration::from_secs(10), || peer.matched(&cfg)),
        "the bridge's ROS 2 endpoints never matched"
    );

    // Depth before any camera info waits (only the newest is held).
    std::thread::sleep(Duration::from_millis(300));
    let depth = depth_bytes();
    for _ in 0..3 {
        peer.depth_frame(&depth, CAMERA.width);
    }
    std::thread::sleep(Duration::from_millis(200));
    peer.send(&peer.info, camera_info().encode());

    // 2 s at 30 Hz: depth, odometry; colour now and then; the bad ones in between.
    let period = Duration::from_micros(33_333);
    let start = Instant::now();
    let mut x = 0.0;
    let mut driving = Vec::new();
    let mut xs_sent = Vec::new();
    for i in 0..60u32 {
        driving.extend(peer.twists());
        peer.send(&peer.odom, odometry(x, i == 20).encode());
        if i != 20 {
            xs_sent.push(x);
        }
        x += 0.01;
        peer.depth_frame(&depth, CAMERA.width);
        match i {
            10 => peer.colour("rgb8", &[7; 48]),
            15 => peer.colour("bayer_rggb8", &[7; 48]),
            25 => peer.colour("rgb8", &[7; 47]),
            // A depth frame of another size than its camera info.
            30 => peer.depth_frame(&depth[..2 * 79 * 60], 79),
            _ => {}
        }
        if i % 15 == 0 {
            peer.send(&peer.info, camera_info().encode());
        }
        let next = start + period * (i + 1);
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
    driving.extend(peer.twists());
    shutdown.store(true, Ordering::SeqCst);
    // The exit stops go out 5 ms apart; collected while the bridge is still there.
    let mut exit = Vec::new();
    while !bridge.is_finished() {
        exit.extend(peer.twists());
        std::thread::sleep(Duration::from_millis(2));
    }
    let summary = bridge.join().unwrap().unwrap();
    exit.extend(peer.twists());

    let moving = driving.iter().filter(|t| t.twist.linear.x > 0.05).count();
    assert!(
        moving >= 20,
        "{moving} forward twists of {} (summary {summary:?})",
        driving.len()
    );
    assert!(
        driving.len() >= 40,
        "commands at the command rate: {} in 2 s",
        driving.len()
    );
    for t in driving.iter().chain(&exit) {
        assert_eq!(t.header.frame_id, "base_link");
        assert!(t.header.stamp.sec > 1_600_000_000, "{:?}", t.header);
        assert_eq!(
            (
                t.twist.linear.y,
                t.twist.linear.z,
                t.twist.angular.x,
                t.twist.angular.y
            ),
            (0.0, 0.0, 0.0, 0.0)
        );
        assert!(t.twist.linear.x <= 0.4 + 1e-9 && t.twist.angular.z.abs() <= 0.8 + 1e-9);
    }
    let last = exit.last().or(driving.last()).unwrap();
    assert_eq!((last.twist.linear.x, last.twist.angular.z), (0.0, 0.0));
    let repeats = cfg.runtime.exit_stop_repeats as usize;
    assert!(
        exit.len() >= repeats
            && exit[exit.len() - repeats..]
                .iter()
                .all(|t| t.twist.linear.x == 0.0 && t.twist.angular.z == 0.0),
        "the exit stops: {exit:?}"
    );

    // Accounting: the bad messages were counted on their streams, not planned on.
    let d = Stream::Depth as usize;
    let rgb = Stream::Rgb as usize;
    let state = Stream::State as usize;
    assert_eq!(summary.malformed[d], 1, "{summary:?}");
    assert_eq!(summary.malformed[rgb], 2, "{summary:?}");
    assert_eq!(summary.malformed[state], 1, "{summary:?}");
    assert_eq!(summary.received[rgb], 1, "{summary:?}");
    assert_eq!(summary.received[state], 59, "{summary:?}");
    // 60 frames after the info, and the three sent before it: the newest held and planned,
    // the two it replaced received and dropped (fewer if the bridge's reader had not yet
    // matched the writer: best-effort data before that is lost).
    assert!((60..=63).contains(&summary.received[d]), "{summary:?}");
    // Every received frame was either handed to the geometric loop or dropped: the two
    // replaced while waiting, and any that found the loop's queue full.
    assert!(
        summary.dropped >= summary.received[d].saturating_sub(61),
        "{summary:?}"
    );
    assert_eq!(
        summary.depth_frames + summary.dropped,
        summary.received[d],
        "{summary:?}"
    );
    assert!(summary.frames_planned >= 40, "{summary:?}");
    // The LCM record of what was commanded is there too.
    let cmds = out
        .try_iter()
        .filter(|o| o.channel == cfg.lcm.channels.command)
        .filter_map(|o| msgs::VelocityCommand::decode(&o.bytes).ok())
        .count();
    assert!(cmds >= 40, "{cmds} velocity_command_t");

    // The field log holds every frame the loop saw, and replays to the same commands.
    let log = summary.log.as_ref().unwrap();
    assert_eq!(log.dropped, 0, "{log:?}");
    let events: Vec<_> = semgeonav_bridge::fieldlog::file::EventLogReader::open(&log.path)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let ch = &cfg.lcm.channels;
    // The good colour frame and every good odometry message are in it as the LCM messages
    // they stand for, on their channels (the malformed ones never became messages).
    let colour: Vec<_> = events
        .iter()
        .filter(|e| e.channel == ch.rgb)
        .map(|e| msgs::RgbImage::decode(&e.data).unwrap())
        .collect();
    assert_eq!(colour.len(), 1, "{colour:?}");
    assert_eq!(
        (colour[0].width, colour[0].height, colour[0].encoding),
        (4, 4, msgs::RgbImage::ENCODING_RGB8)
    );
    assert_eq!(colour[0].data, vec![7; 48]);
    assert!(colour[0].utime > 1_600_000_000_000_000, "{:?}", colour[0]);
    let states: Vec<_> = events
        .iter()
        .filter(|e| e.channel == ch.state)
        .map(|e| msgs::RobotState::decode(&e.data).unwrap())
        .collect();
    let xs_logged: Vec<f64> = states.iter().map(|m| m.x).collect();
    assert_eq!(xs_logged, xs_sent);
    assert!(
        states
            .iter()
            .all(|m| m.y == 0.0 && m.yaw == 0.0 && m.utime > 1_600_000_000_000_000)
    );
    let depth_logged = events
        .iter()
        .filter(|e| e.channel == ch.depth)
        .inspect(|e| {
            let m = msgs::DepthImage::decode(&e.data).unwrap();
            assert_eq!(
                (m.width, m.height),
                (CAMERA.width as i32, CAMERA.height as i32)
            );
        })
        .count() as u64;
    assert!(
        depth_logged >= summary.depth_frames,
        "{depth_logged} {summary:?}"
    );
    let r = semgeonav_bridge::runtime::replay(&log.path, &Default::default()).unwrap();
    assert!(r.frames >= summary.depth_frames.min(40), "{r:?}");
    assert_eq!(r.missing_depth, 0);
    assert!(
        r.identical(),
        "{} frames differ, {} commands differ",
        r.frames_differing,
        r.commands_differing
    );
    let _ = std::fs::remove_dir_all(&log_dir);
}

/// Healthy sensors for `n` periods: odometry and depth each period, camera info now and then.
fn sensors_for(peer: &Peer, period: Duration, n: u32) {
    let depth = depth_bytes();
    let start = Instant::now();
    for i in 0..n {
        peer.send(&peer.odom, odometry(0.0, false).encode());
        peer.depth_frame(&depth, CAMERA.width);
        if i % 15 == 0 {
            peer.send(&peer.info, camera_info().encode());
        }
        let next = start + period * (i + 1);
        std::thread::sleep(next.saturating_duration_since(Instant::now()));
    }
}

/// The bridge writes `Twist` (or `TwistStamped` with `stamped`); the only command reader
/// announces the other type, then none at all, then a reader of the right type comes late.
fn a_mistyped_or_missing_driver_is_never_running(domain: u16, stamped: bool) {
    use semgeonav_bridge::transport::ros2::msg::Twist;
    let mut cfg = ros2_config(domain);
    cfg.ros2.cmd_vel_stamped = stamped;
    cfg.validate().unwrap();
    let (ours, theirs) = if stamped {
        (TwistStamped::DDS_TYPE, Twist::DDS_TYPE)
    } else {
        (Twist::DDS_TYPE, TwistStamped::DDS_TYPE)
    };
    let mut peer = Peer::reading(&cfg, domain, theirs);
    let rt = Runtime::new(cfg.clone(), Box::new(Straight), KEY).unwrap();
    let (publisher, _out) = Publisher::in_memory();
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&shutdown);
    let seen: Arc<std::sync::Mutex<Vec<msgs::Telemetry>>> = Arc::default();
    let sink = Arc::clone(&seen);
    let hooks = Hooks {
        on_telemetry: Some(Box::new(move |t: &msgs::Telemetry| {
            sink.lock().unwrap().push(t.clone());
        })),
        ..Hooks::default()
    };
    let bridge = std::thread::spawn(move || rt.run(publisher, flag, hooks));
    assert!(
        poll_until(Duration::from_secs(10), || peer.sensors_matched(&cfg)),
        "the bridge's ROS 2 readers never matched"
    );
    let period = Duration::from_micros(33_333);
    let take =
        |seen: &std::sync::Mutex<Vec<msgs::Telemetry>>| std::mem::take(&mut *seen.lock().unwrap());
    // 1.5 s with healthy sensors and only the mistyped driver.
    sensors_for(&peer, period, 45);
    let mistyped = take(&seen);
    assert!(mistyped.len() > 5, "{} telemetry messages", mistyped.len());
    for t in &mistyped {
        assert_ne!(t.state, msgs::Telemetry::STATE_RUNNING, "{t:?}");
        assert!(t.stop_reasons & msgs::Telemetry::STOP_ROBOT_LINK != 0);
        assert_eq!((t.v, t.w), (0.0, 0.0));
        assert_eq!(t.link_state, msgs::Telemetry::LINK_NOT_DELIVERING);
    }
    let detail = &mistyped.last().unwrap().link_detail;
    assert!(
        detail.contains(ours) && detail.contains(theirs),
        "both type names: {detail}"
    );
    let link = |t: &msgs::Telemetry| {
        t.streams
            .iter()
            .find(|s| s.name == "robot_link")
            .map_or(-1, |s| s.received)
    };
    assert_eq!(
        link(mistyped.last().unwrap()),
        0,
        "writes counted as delivered"
    );
    // The mistyped reader is never written to.
    assert!(peer.twists().is_empty(), "the mistyped driver got commands");

    // No driver at all: the same.
    let elsewhere = peer
        .node
        .reader("/elsewhere", theirs, node::qos(Reliable::Reliable, 1))
        .unwrap();
    drop(std::mem::replace(&mut peer.cmd, elsewhere));
    sensors_for(&peer, period, 30);
    let alone = take(&seen);
    let last = alone.last().unwrap();
    assert_eq!(last.link_state, msgs::Telemetry::LINK_NOT_DELIVERING);
    assert_ne!(last.state, msgs::Telemetry::STATE_RUNNING);
    assert!(last.link_detail.contains(ours), "{}", last.link_detail);

    // A driver of the right type comes late: delivering, running, twists reach it.
    let late = Ros2Node::new(domain, &["lo".into()]).unwrap();
    let mut reader = late
        .reader(
            &cfg.ros2.cmd_vel_topic,
            ours,
            node::qos(Reliable::Reliable, 100),
        )
        .unwrap();
    sensors_for(&peer, period, 45);
    let matched = take(&seen);
    let last = matched.last().unwrap();
    assert_eq!(
        last.link_state,
        msgs::Telemetry::LINK_DELIVERING,
        "{}",
        last.link_detail
    );
    assert_eq!(last.state, msgs::Telemetry::STATE_RUNNING);
    assert!(link(last) > 0);
    let got = node::take(&mut reader, 1024);
    assert!(got.len() > 10, "{} twists to the late driver", got.len());
    shutdown.store(true, Ordering::SeqCst);
    let summary = bridge.join().unwrap().unwrap();
    assert!(summary.link_delivered, "{summary:?}");
}

#[test]
fn a_twist_stamped_driver_gets_nothing_from_a_twist_bridge_and_it_is_never_running() {
    a_mistyped_or_missing_driver_is_never_running(DOMAIN + 1, false);
}

#[test]
fn a_twist_driver_gets_nothing_from_a_twist_stamped_bridge_and_it_is_never_running() {
    a_mistyped_or_missing_driver_is_never_running(DOMAIN + 2, true);
}
