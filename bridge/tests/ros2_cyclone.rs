//! The bridge's ROS 2 inputs and Twist output against Eclipse Cyclone DDS (PyPI `cyclonedds`,
//! the DDS under `rmw_cyclonedds_cpp`), through `tests/python/ros2_cyclone.py`: a peer that
//! declares the ROS 2 types under their DDS names on ROS 2's topics, defined from the .msg
//! files independently of our code, publishes depth with its camera info, colour and
//! odometry the way `realsense2_camera` and a robot driver do, and reads our twists.
//!
//! Checked: the bridge plans on Cyclone's depth frames (every stream received, nothing
//! malformed), drives forward, and Cyclone decodes every twist to values whose
//! re-serialization is byte for byte our encoding.
//!
//! Needs a Python with `cyclonedds==11.0.1` (`SEMGEONAV_PYTHON`, else
//! `$HOME/.cache/semgeonav/venv/bin/python`) and multicast on loopback (the test command's
//! network namespace). Its own DDS domain.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::ffi::OsStr;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use common::{KEY, Python, Straight, hex, ros2_config};
use semgeonav_bridge::runtime::{Hooks, Runtime, Stream};
use semgeonav_bridge::transport::lcm::Publisher;
use semgeonav_bridge::transport::ros2::msg::Twist;

const DOMAIN: u16 = 72;

#[test]
fn cyclone_dds_ros2_topics_drive_the_bridge_and_decode_its_twists() {
    let until = Instant::now() + Duration::from_secs(40);
    // The peer's camera is ros2_cyclone.py's: 80 x 60, fx = fy = 48, centre (40, 30).
    let cfg = ros2_config(DOMAIN);
    cfg.validate().unwrap();

    let rt = Runtime::new(cfg.clone(), Box::new(Straight), KEY).unwrap();
    let (publisher, _out) = Publisher::in_memory();
    let shutdown = Arc::new(AtomicBool::new(false));
    let flag = Arc::clone(&shutdown);
    let bridge = std::thread::spawn(move || rt.run(publisher, flag, Hooks::default()));

    let domain = DOMAIN.to_string();
    let mut py = Python::spawn("ros2_cyclone.py", &[OsStr::new(&domain), OsStr::new("2.5")]);
    py.line_starting("ready", until);
    let done = py.line_starting("done ", until);
    let frames: u64 = done["done ".len()..].trim().parse().unwrap();
    py.finish(until);
    shutdown.store(true, Ordering::SeqCst);
    let summary = bridge.join().unwrap().unwrap();

    // Every twist Cyclone got: its re-serialization is our encoding of the same values.
    let mut twists = 0;
    let mut moving = 0;
    for line in py.stdout.iter().filter(|l| l.starts_with("twist ")) {
        let parts: Vec<&str> = line.split(' ').collect();
        let (v, w): (f64, f64) = (parts[1].parse().unwrap(), parts[2].parse().unwrap());
        let ours = hex(&Twist::planar(v, w).encode());
        assert_eq!(parts[3], ours, "Cyclone's bytes of ({v}, {w})");
        assert!(v <= 0.4 + 1e-9 && w.abs() <= 0.8 + 1e-9, "{line}");
        twists += 1;
        moving += usize::from(v > 0.05);
    }
    assert!(twists >= 50, "{twists} twists in 2.5 s\n{summary:?}");
    assert!(
        moving >= 20,
        "{moving} of {twists} twists drove forward\n{summary:?}"
    );

    // The bridge planned on Cyclone's frames; nothing it sent was malformed.
    let d = Stream::Depth as usize;
    assert!(
        summary.received[d] * 10 >= frames * 9,
        "{} of {frames} depth frames\n{summary:?}",
        summary.received[d]
    );
    assert!(summary.frames_planned >= 50, "{summary:?}");
    assert!(summary.received[Stream::Rgb as usize] >= 10, "{summary:?}");
    assert!(
        summary.received[Stream::State as usize] * 10 >= frames * 9,
        "{summary:?}"
    );
    assert_eq!(summary.malformed, [0; 6], "{summary:?}");
    assert_eq!(summary.refused, [0; 6], "{summary:?}");
    eprintln!(
        "Cyclone: {frames} depth frames, {} received, {} planned; {twists} twists ({moving} \
         forward), bytes equal",
        summary.received[d], summary.frames_planned
    );
}
