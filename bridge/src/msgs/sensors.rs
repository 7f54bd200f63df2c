//! Sensor inputs: `depth_image_t`, `rgb_image_t`, `robot_state_t`.

use serde::{Deserialize, Serialize};

use super::schema::{Dim, Member, MemberType, Primitive as P, Schema};
use super::wire::{put_bytes, put_f64, put_i8, put_i32, put_i64, put_len};
use super::{CodecError, LcmMessage, Reader};

const DEPTH_IMAGE_SCHEMA: Schema = Schema {
    type_name: "semgeonav.depth_image_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("seq", P::Int64),
        Member::scalar("width", P::Int32),
        Member::scalar("height", P::Int32),
        Member::scalar("fx", P::Double),
        Member::scalar("fy", P::Double),
        Member::scalar("cx", P::Double),
        Member::scalar("cy", P::Double),
        Member::scalar("mount_forward_m", P::Double),
        Member::scalar("mount_lateral_m", P::Double),
        Member::scalar("mount_height_m", P::Double),
        Member::scalar("mount_pitch_rad", P::Double),
        Member::scalar("data_size", P::Int32),
        Member::array(
            "data",
            MemberType::Primitive(P::Byte),
            &[Dim::Var("data_size")],
        ),
    ],
};

/// `semgeonav.depth_image_t`: one depth frame, with the intrinsics and camera mount it was
/// taken with. The bridge's geometric loop runs once per received depth frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DepthImage {
    /// Capture time, microseconds (the sender's clock; staleness is judged on receipt).
    pub utime: i64,
    /// Frame counter of the sender.
    pub seq: i64,
    /// Image width, pixels.
    pub width: i32,
    /// Image height, pixels.
    pub height: i32,
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
    /// Camera position forward of the robot origin, metres.
    pub mount_forward_m: f64,
    /// Camera position left of the robot origin, metres.
    pub mount_lateral_m: f64,
    /// Camera height, metres.
    pub mount_height_m: f64,
    /// Camera pitch (positive = looking down), radians.
    pub mount_pitch_rad: f64,
    /// Z16: `width * height` little-endian `u16` depths in millimetres, row-major,
    /// 0 = no depth (RealSense's format, copied without conversion). Its length is
    /// `data_size` on the wire.
    pub data: Vec<u8>,
}

impl LcmMessage for DepthImage {
    const SCHEMA: &'static Schema = &DEPTH_IMAGE_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN.saturating_add(self.data.len())
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_i64(out, self.seq);
        put_i32(out, self.width);
        put_i32(out, self.height);
        put_f64(out, self.fx);
        put_f64(out, self.fy);
        put_f64(out, self.cx);
        put_f64(out, self.cy);
        put_f64(out, self.mount_forward_m);
        put_f64(out, self.mount_lateral_m);
        put_f64(out, self.mount_height_m);
        put_f64(out, self.mount_pitch_rad);
        put_len(out, "data_size", self.data.len())?;
        put_bytes(out, &self.data);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Self {
            utime: r.read_i64()?,
            seq: r.read_i64()?,
            width: r.read_i32()?,
            height: r.read_i32()?,
            fx: r.read_f64()?,
            fy: r.read_f64()?,
            cx: r.read_f64()?,
            cy: r.read_f64()?,
            mount_forward_m: r.read_f64()?,
            mount_lateral_m: r.read_f64()?,
            mount_height_m: r.read_f64()?,
            mount_pitch_rad: r.read_f64()?,
            data: {
                let n = r.read_len("data_size", 1)?;
                r.read_bytes(n)?
            },
        })
    }
}

pub(super) const RGB_IMAGE_SCHEMA: Schema = Schema {
    type_name: "semgeonav.rgb_image_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("seq", P::Int64),
        Member::scalar("width", P::Int32),
        Member::scalar("height", P::Int32),
        Member::scalar("encoding", P::Int8),
        Member::scalar("data_size", P::Int32),
        Member::array(
            "data",
            MemberType::Primitive(P::Byte),
            &[Dim::Var("data_size")],
        ),
    ],
};

/// `semgeonav.rgb_image_t`: one colour frame for the semantic module (raw RGB8 or JPEG).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RgbImage {
    /// Capture time, microseconds.
    pub utime: i64,
    /// Frame counter of the sender.
    pub seq: i64,
    /// Image width, pixels (for JPEG: the width the JPEG decodes to).
    pub width: i32,
    /// Image height, pixels (for JPEG: the height the JPEG decodes to).
    pub height: i32,
    /// [`Self::ENCODING_RGB8`] or [`Self::ENCODING_JPEG`].
    pub encoding: i8,
    /// RGB8: `width * height * 3` bytes, row-major, R G B; JPEG: a baseline JPEG file.
    /// Its length is `data_size` on the wire.
    pub data: Vec<u8>,
}

impl RgbImage {
    /// `encoding`: raw RGB8, `width * height * 3` bytes.
    pub const ENCODING_RGB8: i8 = 0;
    /// `encoding`: a baseline JPEG file.
    pub const ENCODING_JPEG: i8 = 1;
}

impl LcmMessage for RgbImage {
    const SCHEMA: &'static Schema = &RGB_IMAGE_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN.saturating_add(self.data.len())
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_i64(out, self.seq);
        put_i32(out, self.width);
        put_i32(out, self.height);
        put_i8(out, self.encoding);
        put_len(out, "data_size", self.data.len())?;
        put_bytes(out, &self.data);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Self {
            utime: r.read_i64()?,
            seq: r.read_i64()?,
            width: r.read_i32()?,
            height: r.read_i32()?,
            encoding: r.read_i8()?,
            data: {
                let n = r.read_len("data_size", 1)?;
                r.read_bytes(n)?
            },
        })
    }
}

const ROBOT_STATE_SCHEMA: Schema = Schema {
    type_name: "semgeonav.robot_state_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("x", P::Double),
        Member::scalar("y", P::Double),
        Member::scalar("yaw", P::Double),
        Member::scalar("vx", P::Double),
        Member::scalar("vy", P::Double),
        Member::scalar("yaw_rate", P::Double),
        Member::scalar("mode", P::Int32),
        Member::scalar("error_code", P::Int32),
    ],
};

/// `semgeonav.robot_state_t`: odometry and locomotion state of the robot.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RobotState {
    /// Time of the state, microseconds.
    pub utime: i64,
    /// Odometry x, metres.
    pub x: f64,
    /// Odometry y, metres.
    pub y: f64,
    /// Odometry yaw, radians (counter-clockwise).
    pub yaw: f64,
    /// Body-frame forward velocity, m/s.
    pub vx: f64,
    /// Body-frame leftward velocity, m/s.
    pub vy: f64,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
    /// Locomotion mode as the robot reports it (Go2 `SportModeState`).
    pub mode: i32,
    /// Error code as the robot reports it.
    pub error_code: i32,
}

impl LcmMessage for RobotState {
    const SCHEMA: &'static Schema = &ROBOT_STATE_SCHEMA;

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_f64(out, self.x);
        put_f64(out, self.y);
        put_f64(out, self.yaw);
        put_f64(out, self.vx);
        put_f64(out, self.vy);
        put_f64(out, self.yaw_rate);
        put_i32(out, self.mode);
        put_i32(out, self.error_code);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Self {
            utime: r.read_i64()?,
            x: r.read_f64()?,
            y: r.read_f64()?,
            yaw: r.read_f64()?,
            vx: r.read_f64()?,
            vy: r.read_f64()?,
            yaw_rate: r.read_f64()?,
            mode: r.read_i32()?,
            error_code: r.read_i32()?,
        })
    }
}
