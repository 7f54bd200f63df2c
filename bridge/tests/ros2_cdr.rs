//! The ROS 2 messages' CDR bytes (`semgeonav_bridge::transport::ros2::msg`) against an independent
//! implementation: the PyPI `rosbags` package with its own ROS 2 Humble type definitions
//! (`tests/python/ros2_rosbags.py`). For every message the bridge reads or writes, our bytes
//! must equal rosbags' little-endian serialization of the same values, rosbags must decode
//! our bytes to those values, and we must decode rosbags' big-endian serialization to them.
//!
//! Needs a Python with `rosbags==0.11.9` (`SEMGEONAV_PYTHON`, else
//! `$HOME/.cache/semgeonav/venv/bin/python`). No network.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

mod common;

use std::time::{Duration, Instant};

use common::{Python, hex, unhex};
use semgeonav_bridge::transport::ros2::msg::{
    CameraInfo, CompressedImage, Header, Image, Odometry, Quaternion, RegionOfInterest,
    Ros2Message, Time, Twist, TwistStamped, Vector3,
};
use serde_json::{Value, json};

fn header(sec: i32, nanosec: u32, frame: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame.into(),
    }
}

fn header_json(h: &Header) -> Value {
    json!({"stamp": {"sec": h.stamp.sec, "nanosec": h.stamp.nanosec}, "frame_id": h.frame_id})
}

fn v3(v: &Vector3) -> Value {
    json!({"x": v.x, "y": v.y, "z": v.z})
}

fn twist_json(t: &Twist) -> Value {
    json!({"linear": v3(&t.linear), "angular": v3(&t.angular)})
}

/// One value of every message, with odd lengths so that every alignment rule is exercised.
struct Values {
    depth: Vec<u8>,
    jpeg: Vec<u8>,
}

impl Values {
    fn new() -> Self {
        Self {
            // 3 x 2 16UC1 with a row step of 8 (padding) and distinctive bytes.
            depth: (0..16u8)
                .map(|i| i.wrapping_mul(17).wrapping_add(3))
                .collect(),
            jpeg: vec![0xFF, 0xD8, 0xFF, 0xE0, 1, 2, 3],
        }
    }

    fn image(&self) -> Image<'_> {
        Image {
            header: header(1_700_000_001, 999_999_999, "camera_depth_optical_frame"),
            height: 2,
            width: 3,
            encoding: "16UC1".into(),
            is_bigendian: 0,
            step: 8,
            data: &self.depth,
        }
    }

    fn compressed(&self) -> CompressedImage<'_> {
        CompressedImage {
            header: header(-5, 1, "c"),
            format: "rgb8; jpeg compressed bgr8".into(),
            data: &self.jpeg,
        }
    }
}

fn camera_info() -> CameraInfo {
    CameraInfo {
        header: header(42, 7, "camera_color_optical_frame"),
        height: 480,
        width: 848,
        distortion_model: "plumb_bob".into(),
        d: vec![0.125, -0.25, 0.001, -0.002, 0.0],
        k: [421.5, 0.0, 424.25, 0.0, 421.75, 240.5, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            421.5, 0.0, 424.25, 0.0, 0.0, 421.75, 240.5, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 1,
        binning_y: 2,
        roi: RegionOfInterest {
            x_offset: 3,
            y_offset: 4,
            height: 5,
            width: 6,
            do_rectify: true,
        },
    }
}

fn odometry() -> Odometry {
    let mut pose_covariance = [0.0; 36];
    let mut twist_covariance = [0.0; 36];
    for i in 0..36 {
        pose_covariance[i] = i as f64 * 0.5;
        twist_covariance[i] = -(i as f64) * 0.25;
    }
    Odometry {
        header: header(100, 200, "odom"),
        child_frame_id: "base".into(),
        position: Vector3 {
            x: 1.5,
            y: -2.25,
            z: 0.3125,
        },
        orientation: Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.6,
            w: 0.8,
        },
        pose_covariance,
        linear: Vector3 {
            x: 0.375,
            y: -0.0625,
            z: 0.0,
        },
        angular: Vector3 {
            x: 0.0,
            y: 0.0,
            z: -0.75,
        },
        twist_covariance,
    }
}

fn twist_stamped() -> TwistStamped {
    TwistStamped {
        header: header(7, 8, "base_link"),
        twist: Twist::planar(0.4, -0.8),
    }
}

#[test]
fn our_cdr_bytes_equal_rosbags_and_we_decode_its_big_endian_bytes() {
    let until = Instant::now() + Duration::from_secs(60);
    let v = Values::new();
    let (image, compressed, info, odom, stamped) = (
        v.image(),
        v.compressed(),
        camera_info(),
        odometry(),
        twist_stamped(),
    );
    let twist = Twist {
        linear: Vector3 {
            x: 0.1,
            y: 0.2,
            z: 0.3,
        },
        angular: Vector3 {
            x: -0.1,
            y: -0.2,
            z: -0.3,
        },
    };
    let cases: Vec<(&str, Value, Vec<u8>)> = vec![
        (
            Image::ROS_TYPE,
            json!({
                "header": header_json(&image.header), "height": image.height,
                "width": image.width, "encoding": image.encoding,
                "is_bigendian": image.is_bigendian, "step": image.step, "data": image.data,
            }),
            image.encode(),
        ),
        (
            CompressedImage::ROS_TYPE,
            json!({"header": header_json(&compressed.header), "format": compressed.format,
                   "data": compressed.data}),
            compressed.encode(),
        ),
        (
            CameraInfo::ROS_TYPE,
            json!({
                "header": header_json(&info.header), "height": info.height, "width": info.width,
                "distortion_model": info.distortion_model, "d": info.d, "k": info.k,
                "r": info.r, "p": info.p.to_vec(), "binning_x": info.binning_x,
                "binning_y": info.binning_y,
                "roi": {"x_offset": info.roi.x_offset, "y_offset": info.roi.y_offset,
                        "height": info.roi.height, "width": info.roi.width,
                        "do_rectify": info.roi.do_rectify},
            }),
            info.encode(),
        ),
        (Twist::ROS_TYPE, twist_json(&twist), twist.encode()),
        (
            TwistStamped::ROS_TYPE,
            json!({"header": header_json(&stamped.header), "twist": twist_json(&stamped.twist)}),
            stamped.encode(),
        ),
        (
            Odometry::ROS_TYPE,
            json!({
                "header": header_json(&odom.header), "child_frame_id": odom.child_frame_id,
                "position": v3(&odom.position),
                "orientation": {"x": odom.orientation.x, "y": odom.orientation.y,
                                "z": odom.orientation.z, "w": odom.orientation.w},
                "pose_covariance": odom.pose_covariance.to_vec(),
                "linear": v3(&odom.linear), "angular": v3(&odom.angular),
                "twist_covariance": odom.twist_covariance.to_vec(),
            }),
            odom.encode(),
        ),
    ];
    let doc = json!({
        "cases": cases
            .iter()
            .map(|(t, f, ours)| json!({"type": t, "fields": f, "ours": hex(ours)}))
            .collect::<Vec<_>>()
    });
    let mut py = Python::spawn("ros2_rosbags.py", &[]);
    py.send_line(&doc.to_string());
    let mut big = Vec::new();
    for i in 0..cases.len() {
        let line = py.line_starting(&format!("case {i} "), until);
        big.push(unhex(&line[format!("case {i} ").len()..]));
    }
    py.wait_for_line("done", until);
    py.finish(until);

    // Big endian: header 00 00, then our reader must give back every value.
    for b in &big {
        assert_eq!(&b[..2], &[0, 0], "rosbags' big-endian header");
    }
    assert_eq!(Image::decode(&big[0]).unwrap(), image);
    assert_eq!(CompressedImage::decode(&big[1]).unwrap(), compressed);
    assert_eq!(CameraInfo::decode(&big[2]).unwrap(), info);
    assert_eq!(Twist::decode(&big[3]).unwrap(), twist);
    assert_eq!(TwistStamped::decode(&big[4]).unwrap(), stamped);
    assert_eq!(Odometry::decode(&big[5]).unwrap(), odom);
}
