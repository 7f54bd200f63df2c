//! The ROS 2 messages the bridge reads and writes, field for field as `sensor_msgs`,
//! `nav_msgs`, `geometry_msgs`, `std_msgs` and `builtin_interfaces` define them (the same in
//! Humble and Jazzy), with their CDR encoding ([`super::cdr`]).
//!
//! Decoded images borrow their pixel bytes from the sample ([`Image::data`],
//! [`CompressedImage::data`]): a 640 x 480 depth frame is not copied before it is converted.

use super::cdr::{CdrError, CdrReader, CdrWriter};

/// `builtin_interfaces/msg/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, 0..1e9.
    pub nanosec: u32,
}

impl Time {
    /// Microseconds since the epoch of the stamp's clock.
    pub fn utime(&self) -> i64 {
        i64::from(self.sec) * 1_000_000 + i64::from(self.nanosec) / 1000
    }

    /// The stamp of `utime` microseconds.
    pub fn from_utime(utime: i64) -> Self {
        let sec = utime.div_euclid(1_000_000);
        let us = utime.rem_euclid(1_000_000);
        Self {
            sec: i32::try_from(sec).unwrap_or(if sec < 0 { i32::MIN } else { i32::MAX }),
            // 0..1e6 microseconds: always fits.
            nanosec: u32::try_from(us * 1000).unwrap_or(0),
        }
    }
}

/// `std_msgs/msg/Header`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    /// Capture time.
    pub stamp: Time,
    /// Coordinate frame.
    pub frame_id: String,
}

fn read_header(r: &mut CdrReader<'_>) -> Result<Header, CdrError> {
    Ok(Header {
        stamp: Time {
            sec: r.i32("header.stamp.sec")?,
            nanosec: r.u32("header.stamp.nanosec")?,
        },
        frame_id: r.string("header.frame_id")?,
    })
}

fn write_header(w: &mut CdrWriter, h: &Header) {
    w.i32(h.stamp.sec);
    w.u32(h.stamp.nanosec);
    w.string(&h.frame_id);
}

/// A ROS 2 message type: its names and CDR encoding.
pub trait Ros2Message: Sized {
    /// The ROS name (`sensor_msgs/msg/Image`).
    const ROS_TYPE: &'static str;
    /// The DDS type name ROS 2 middlewares announce (`sensor_msgs::msg::dds_::Image_`).
    const DDS_TYPE: &'static str;
}

/// `sensor_msgs/msg/Image`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Image<'a> {
    /// Capture time and optical frame.
    pub header: Header,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Pixel encoding (`16UC1`, `32FC1`, `rgb8`, `bgr8`, `rgba8`, `bgra8`, `mono8`,
    /// `yuv422_yuy2`, ...).
    pub encoding: String,
    /// 1 if multi-byte pixel values are big endian.
    pub is_bigendian: u8,
    /// Bytes per row.
    pub step: u32,
    /// `step * height` bytes.
    pub data: &'a [u8],
}

impl Ros2Message for Image<'_> {
    const ROS_TYPE: &'static str = "sensor_msgs/msg/Image";
    const DDS_TYPE: &'static str = "sensor_msgs::msg::dds_::Image_";
}

impl<'a> Image<'a> {
    /// Decodes a whole serialized message (encapsulation header first).
    ///
    /// # Errors
    /// [`CdrError`] for anything that is not an `Image`.
    pub fn decode(message: &'a [u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::with_header(message)?;
        let m = Self {
            header: read_header(&mut r)?,
            height: r.u32("height")?,
            width: r.u32("width")?,
            encoding: r.string("encoding")?,
            is_bigendian: r.u8("is_bigendian")?,
            step: r.u32("step")?,
            data: r.bytes("data")?,
        };
        r.finish()?;
        Ok(m)
    }

    /// The serialized message, encapsulation header included.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        write_header(&mut w, &self.header);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.encoding);
        w.u8(self.is_bigendian);
        w.u32(self.step);
        w.bytes(self.data);
        w.into_bytes()
    }
}

/// `sensor_msgs/msg/CompressedImage`.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct CompressedImage<'a> {
    /// Capture time and optical frame.
    pub header: Header,
    /// `jpeg`, `png`, or image_transport's `rgb8; jpeg compressed bgr8` style.
    pub format: String,
    /// The compressed file.
    pub data: &'a [u8],
}

impl Ros2Message for CompressedImage<'_> {
    const ROS_TYPE: &'static str = "sensor_msgs/msg/CompressedImage";
    const DDS_TYPE: &'static str = "sensor_msgs::msg::dds_::CompressedImage_";
}

impl<'a> CompressedImage<'a> {
    /// Decodes a whole serialized message.
    ///
    /// # Errors
    /// [`CdrError`].
    pub fn decode(message: &'a [u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::with_header(message)?;
        let m = Self {
            header: read_header(&mut r)?,
            format: r.string("format")?,
            data: r.bytes("data")?,
        };
        r.finish()?;
        Ok(m)
    }

    /// The serialized message.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        write_header(&mut w, &self.header);
        w.string(&self.format);
        w.bytes(self.data);
        w.into_bytes()
    }
}

/// `sensor_msgs/msg/RegionOfInterest`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RegionOfInterest {
    /// Leftmost column.
    pub x_offset: u32,
    /// Topmost row.
    pub y_offset: u32,
    /// Rows.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// Whether the region should be rectified.
    pub do_rectify: bool,
}

/// `sensor_msgs/msg/CameraInfo`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CameraInfo {
    /// Time and optical frame.
    pub header: Header,
    /// Rows of the calibrated image.
    pub height: u32,
    /// Columns.
    pub width: u32,
    /// `plumb_bob`, `rational_polynomial`, `equidistant`, ...
    pub distortion_model: String,
    /// Distortion coefficients.
    pub d: Vec<f64>,
    /// Intrinsic matrix, row-major: `[fx 0 cx; 0 fy cy; 0 0 1]`.
    pub k: [f64; 9],
    /// Rectification matrix.
    pub r: [f64; 9],
    /// Projection matrix, 3 x 4 row-major.
    pub p: [f64; 12],
    /// Horizontal binning.
    pub binning_x: u32,
    /// Vertical binning.
    pub binning_y: u32,
    /// Region of interest.
    pub roi: RegionOfInterest,
}

impl Ros2Message for CameraInfo {
    const ROS_TYPE: &'static str = "sensor_msgs/msg/CameraInfo";
    const DDS_TYPE: &'static str = "sensor_msgs::msg::dds_::CameraInfo_";
}

impl CameraInfo {
    /// Decodes a whole serialized message.
    ///
    /// # Errors
    /// [`CdrError`].
    pub fn decode(message: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::with_header(message)?;
        let m = Self {
            header: read_header(&mut r)?,
            height: r.u32("height")?,
            width: r.u32("width")?,
            distortion_model: r.string("distortion_model")?,
            d: r.f64_seq("d")?,
            k: r.f64_array("k")?,
            r: r.f64_array("r")?,
            p: r.f64_array("p")?,
            binning_x: r.u32("binning_x")?,
            binning_y: r.u32("binning_y")?,
            roi: RegionOfInterest {
                x_offset: r.u32("roi.x_offset")?,
                y_offset: r.u32("roi.y_offset")?,
                height: r.u32("roi.height")?,
                width: r.u32("roi.width")?,
                do_rectify: r.u8("roi.do_rectify")? != 0,
            },
        };
        r.finish()?;
        Ok(m)
    }

    /// The serialized message.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        write_header(&mut w, &self.header);
        w.u32(self.height);
        w.u32(self.width);
        w.string(&self.distortion_model);
        w.u32(u32::try_from(self.d.len()).unwrap_or(u32::MAX));
        for v in &self.d {
            w.f64(*v);
        }
        for v in self.k.iter().chain(&self.r).chain(&self.p) {
            w.f64(*v);
        }
        w.u32(self.binning_x);
        w.u32(self.binning_y);
        w.u32(self.roi.x_offset);
        w.u32(self.roi.y_offset);
        w.u32(self.roi.height);
        w.u32(self.roi.width);
        w.u8(u8::from(self.roi.do_rectify));
        w.into_bytes()
    }
}

/// `geometry_msgs/msg/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/msg/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0,
        }
    }
}

fn read_vector3(r: &mut CdrReader<'_>, what: &'static str) -> Result<Vector3, CdrError> {
    Ok(Vector3 {
        x: r.f64(what)?,
        y: r.f64(what)?,
        z: r.f64(what)?,
    })
}

fn write_vector3(w: &mut CdrWriter, v: &Vector3) {
    w.f64(v.x);
    w.f64(v.y);
    w.f64(v.z);
}

/// `geometry_msgs/msg/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Linear velocity, m/s (x forward).
    pub linear: Vector3,
    /// Angular velocity, rad/s (z counter-clockwise).
    pub angular: Vector3,
}

impl Ros2Message for Twist {
    const ROS_TYPE: &'static str = "geometry_msgs/msg/Twist";
    const DDS_TYPE: &'static str = "geometry_msgs::msg::dds_::Twist_";
}

fn read_twist(r: &mut CdrReader<'_>) -> Result<Twist, CdrError> {
    Ok(Twist {
        linear: read_vector3(r, "twist.linear")?,
        angular: read_vector3(r, "twist.angular")?,
    })
}

fn write_twist(w: &mut CdrWriter, t: &Twist) {
    write_vector3(w, &t.linear);
    write_vector3(w, &t.angular);
}

impl Twist {
    /// Forward speed `v` (m/s) and yaw rate `w` (rad/s).
    pub fn planar(v: f64, w: f64) -> Self {
        Self {
            linear: Vector3 {
                x: v,
                ..Vector3::default()
            },
            angular: Vector3 {
                z: w,
                ..Vector3::default()
            },
        }
    }

    /// Decodes a whole serialized message.
    ///
    /// # Errors
    /// [`CdrError`].
    pub fn decode(message: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::with_header(message)?;
        let t = read_twist(&mut r)?;
        r.finish()?;
        Ok(t)
    }

    /// The serialized message.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        write_twist(&mut w, self);
        w.into_bytes()
    }
}

/// `geometry_msgs/msg/TwistStamped`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TwistStamped {
    /// Time and frame.
    pub header: Header,
    /// The velocity.
    pub twist: Twist,
}

impl Ros2Message for TwistStamped {
    const ROS_TYPE: &'static str = "geometry_msgs/msg/TwistStamped";
    const DDS_TYPE: &'static str = "geometry_msgs::msg::dds_::TwistStamped_";
}

impl TwistStamped {
    /// Decodes a whole serialized message.
    ///
    /// # Errors
    /// [`CdrError`].
    pub fn decode(message: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::with_header(message)?;
        let header = read_header(&mut r)?;
        let twist = read_twist(&mut r)?;
        r.finish()?;
        Ok(Self { header, twist })
    }

    /// The serialized message.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        write_header(&mut w, &self.header);
        write_twist(&mut w, &self.twist);
        w.into_bytes()
    }
}

/// `nav_msgs/msg/Odometry`.
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry {
    /// Time and the pose's frame (`odom`).
    pub header: Header,
    /// The twist's frame (`base_link`).
    pub child_frame_id: String,
    /// Position, m.
    pub position: Vector3,
    /// Orientation.
    pub orientation: Quaternion,
    /// Pose covariance, 6 x 6 row-major.
    pub pose_covariance: [f64; 36],
    /// Linear velocity in the child frame, m/s.
    pub linear: Vector3,
    /// Angular velocity in the child frame, rad/s.
    pub angular: Vector3,
    /// Twist covariance.
    pub twist_covariance: [f64; 36],
}

impl Default for Odometry {
    fn default() -> Self {
        Self {
            header: Header::default(),
            child_frame_id: String::new(),
            position: Vector3::default(),
            orientation: Quaternion::default(),
            pose_covariance: [0.0; 36],
            linear: Vector3::default(),
            angular: Vector3::default(),
            twist_covariance: [0.0; 36],
        }
    }
}

impl Ros2Message for Odometry {
    const ROS_TYPE: &'static str = "nav_msgs/msg/Odometry";
    const DDS_TYPE: &'static str = "nav_msgs::msg::dds_::Odometry_";
}

impl Odometry {
    /// Decodes a whole serialized message.
    ///
    /// # Errors
    /// [`CdrError`].
    pub fn decode(message: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::with_header(message)?;
        let header = read_header(&mut r)?;
        let child_frame_id = r.string("child_frame_id")?;
        let position = read_vector3(&mut r, "pose.position")?;
        let orientation = Quaternion {
            x: r.f64("pose.orientation")?,
            y: r.f64("pose.orientation")?,
            z: r.f64("pose.orientation")?,
            w: r.f64("pose.orientation")?,
        };
        let pose_covariance = r.f64_array("pose.covariance")?;
        let linear = read_vector3(&mut r, "twist.linear")?;
        let angular = read_vector3(&mut r, "twist.angular")?;
        let twist_covariance = r.f64_array("twist.covariance")?;
        r.finish()?;
        Ok(Self {
            header,
            child_frame_id,
            position,
            orientation,
            pose_covariance,
            linear,
            angular,
            twist_covariance,
        })
    }

    /// The serialized message.
    pub fn encode(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        write_header(&mut w, &self.header);
        w.string(&self.child_frame_id);
        write_vector3(&mut w, &self.position);
        let q = &self.orientation;
        for v in [q.x, q.y, q.z, q.w] {
            w.f64(v);
        }
        for v in &self.pose_covariance {
            w.f64(*v);
        }
        write_vector3(&mut w, &self.linear);
        write_vector3(&mut w, &self.angular);
        for v in &self.twist_covariance {
            w.f64(*v);
        }
        w.into_bytes()
    }

    /// Yaw of the orientation (rotation about z), radians.
    pub fn yaw(&self) -> f64 {
        let q = &self.orientation;
        (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z))
    }
}

/// The quaternion of a rotation by `yaw` about z.
pub fn yaw_quaternion(yaw: f64) -> Quaternion {
    let (s, c) = (yaw / 2.0).sin_cos();
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: s,
        w: c,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_convert_to_microseconds_and_back() {
        let t = Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        };
        assert_eq!(t.utime(), 1_700_000_000_123_456);
        assert_eq!(
            Time::from_utime(t.utime()),
            Time {
                sec: 1_700_000_000,
                nanosec: 123_456_000
            }
        );
    }

    #[test]
    fn every_message_decodes_what_it_encodes() {
        let header = Header {
            stamp: Time {
                sec: 12,
                nanosec: 34,
            },
            frame_id: "camera_depth_optical_frame".into(),
        };
        let data = [1u8, 2, 3, 4, 5, 6];
        let img = Image {
            header: header.clone(),
            height: 1,
            width: 3,
            encoding: "16UC1".into(),
            is_bigendian: 0,
            step: 6,
            data: &data,
        };
        assert_eq!(Image::decode(&img.encode()).unwrap(), img);
        let c = CompressedImage {
            header: header.clone(),
            format: "jpeg".into(),
            data: &data,
        };
        assert_eq!(CompressedImage::decode(&c.encode()).unwrap(), c);
        let info = CameraInfo {
            header: header.clone(),
            height: 480,
            width: 640,
            distortion_model: "plumb_bob".into(),
            d: vec![0.1, -0.2, 0.0, 0.0, 0.0],
            k: [600.0, 0.0, 320.0, 0.0, 601.0, 240.0, 0.0, 0.0, 1.0],
            r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            p: [
                600.0, 0.0, 320.0, 0.0, 0.0, 601.0, 240.0, 0.0, 0.0, 0.0, 1.0, 0.0,
            ],
            binning_x: 0,
            binning_y: 0,
            roi: RegionOfInterest::default(),
        };
        assert_eq!(CameraInfo::decode(&info.encode()).unwrap(), info);
        let t = TwistStamped {
            header: header.clone(),
            twist: Twist::planar(0.4, -0.8),
        };
        assert_eq!(TwistStamped::decode(&t.encode()).unwrap(), t);
        assert_eq!(Twist::decode(&t.twist.encode()).unwrap(), t.twist);
        let o = Odometry {
            header,
            child_frame_id: "base_link".into(),
            position: Vector3 {
                x: 1.0,
                y: 2.0,
                z: 0.3,
            },
            orientation: yaw_quaternion(0.5),
            ..Odometry::default()
        };
        let back = Odometry::decode(&o.encode()).unwrap();
        assert_eq!(back, o);
        assert!((back.yaw() - 0.5).abs() < 1e-12);
    }

    #[test]
    fn a_message_of_another_type_does_not_decode() {
        let t = Twist::planar(0.1, 0.2).encode();
        assert!(Image::decode(&t).is_err());
        assert!(Odometry::decode(&t).is_err());
        let info = CameraInfo::default().encode();
        assert!(Twist::decode(&info).is_err());
        // A truncated image: the data count runs past the end.
        let data = [0u8; 8];
        let img = Image {
            data: &data,
            ..Image::default()
        }
        .encode();
        assert!(Image::decode(&img[..img.len() - 1]).is_err());
    }
}
