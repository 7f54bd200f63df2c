//! Commands: `velocity_command_t`, `goal_selection_t`, `operator_command_t`, and the
//! walk-these-ways `rc_command_lcmt` (`bridge/lcm/external/`).

use serde::{Deserialize, Serialize};

use super::schema::{Dim, Member, MemberType, Primitive as P, Schema};
use super::sensors::RGB_IMAGE_SCHEMA;
use super::wire::{
    put_bool, put_bytes, put_f32, put_f64, put_i8, put_i16, put_i32, put_i64, put_string,
};
use super::{CodecError, LcmMessage, Reader, RgbImage};

/// Bytes of the `mac` member of the signed types (HMAC-SHA256).
pub const MAC_LEN: usize = 32;
const MAC_DIM: &[Dim] = &[Dim::Const("32")];

const VELOCITY_COMMAND_SCHEMA: Schema = Schema {
    type_name: "semgeonav.velocity_command_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("seq", P::Int64),
        Member::scalar("depth_utime", P::Int64),
        Member::scalar("v", P::Double),
        Member::scalar("w", P::Double),
        Member::scalar("stop", P::Boolean),
        Member::scalar("stop_reasons", P::Int32),
    ],
};

/// `semgeonav.velocity_command_t`: the bridge's velocity command, bounded by 0.4 m/s and
/// 0.8 rad/s.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct VelocityCommand {
    /// Time of publication, microseconds.
    pub utime: i64,
    /// Command counter.
    pub seq: i64,
    /// Capture time of the depth frame the command was planned on (0: sent between frames).
    pub depth_utime: i64,
    /// Forward speed, m/s.
    pub v: f64,
    /// Yaw rate (positive = left), rad/s.
    pub w: f64,
    /// True for an explicit stop (`v = w = 0`); `stop_reasons` then says why.
    pub stop: bool,
    /// `Telemetry::STOP_*` bits, 0 for an ordinary zero command.
    pub stop_reasons: i32,
}

impl LcmMessage for VelocityCommand {
    const SCHEMA: &'static Schema = &VELOCITY_COMMAND_SCHEMA;

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_i64(out, self.seq);
        put_i64(out, self.depth_utime);
        put_f64(out, self.v);
        put_f64(out, self.w);
        put_bool(out, self.stop);
        put_i32(out, self.stop_reasons);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Self {
            utime: r.read_i64()?,
            seq: r.read_i64()?,
            depth_utime: r.read_i64()?,
            v: r.read_f64()?,
            w: r.read_f64()?,
            stop: r.read_bool("stop")?,
            stop_reasons: r.read_i32()?,
        })
    }
}

const GOAL_SELECTION_SCHEMA: Schema = Schema {
    type_name: "semgeonav.goal_selection_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("goal_id", P::Int64),
        Member::scalar("name", P::String),
        Member::nested("image", &RGB_IMAGE_SCHEMA),
        Member::scalar("route", P::String),
        Member::scalar("destination", P::Int32),
        Member::scalar("source", P::String),
        Member::scalar("counter", P::Int64),
        Member::array("mac", MemberType::Primitive(P::Byte), MAC_DIM),
    ],
};

/// `semgeonav.goal_selection_t`: a new goal for the semantic module (sent by the console or
/// a simulator): a goal image, or a route recorded on the robot and its destination node.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct GoalSelection {
    /// Time of selection, microseconds.
    pub utime: i64,
    /// Identifier chosen by the sender; a goal with a new id replaces the current goal.
    pub goal_id: i64,
    /// Human-readable name (for example the image's file name).
    pub name: String,
    /// The goal image (0 x 0 when a route is the goal).
    pub image: RgbImage,
    /// A route to follow instead: a route directory's name under the bridge's
    /// `semantic.route_root` (empty: the image is the goal).
    pub route: String,
    /// The route's destination node (-1: its last node).
    pub destination: i32,
    /// Who sent it (for the log), for example `"console@host"`.
    pub source: String,
    /// The sender's counter, strictly increasing per source (0: unsigned); see
    /// [`crate::safety::auth`].
    pub counter: i64,
    /// HMAC-SHA256 over the encoded message up to this field (all zero: unsigned).
    pub mac: [u8; MAC_LEN],
}

impl LcmMessage for GoalSelection {
    const SCHEMA: &'static Schema = &GOAL_SELECTION_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN
            .saturating_add(self.name.len())
            .saturating_add(self.source.len())
            .saturating_add(self.route.len())
            .saturating_add(self.image.data.len())
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_i64(out, self.goal_id);
        put_string(out, "name", &self.name)?;
        self.image.encode_body(out)?;
        put_string(out, "route", &self.route)?;
        put_i32(out, self.destination);
        put_string(out, "source", &self.source)?;
        put_i64(out, self.counter);
        put_bytes(out, &self.mac);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Self {
            utime: r.read_i64()?,
            goal_id: r.read_i64()?,
            name: r.read_string("name")?,
            image: RgbImage::decode_body(r)?,
            route: r.read_string("route")?,
            destination: r.read_i32()?,
            source: r.read_string("source")?,
            counter: r.read_i64()?,
            mac: r.read_array()?,
        })
    }
}

const OPERATOR_COMMAND_SCHEMA: Schema = Schema {
    type_name: "semgeonav.operator_command_t",
    members: &[
        Member::scalar("utime", P::Int64),
        Member::scalar("command", P::Int8),
        Member::scalar("route", P::String),
        Member::scalar("spacing_m", P::Double),
        Member::scalar("source", P::String),
        Member::scalar("counter", P::Int64),
        Member::array("mac", MemberType::Primitive(P::Byte), MAC_DIM),
    ],
};

/// `semgeonav.operator_command_t`: operator input: start (also re-arms after an e-stop),
/// stop, e-stop, and starting and stopping a route recording.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OperatorCommand {
    /// Time of the command, microseconds.
    pub utime: i64,
    /// [`Self::START`], [`Self::STOP`], [`Self::ESTOP`], [`Self::RECORD_START`] or
    /// [`Self::RECORD_STOP`].
    pub command: i8,
    /// [`Self::RECORD_START`]: the new route directory's name under the bridge's
    /// `semantic.route_root` (empty otherwise).
    pub route: String,
    /// [`Self::RECORD_START`]: odometry distance between nodes, metres (<= 0: 0.5).
    pub spacing_m: f64,
    /// Who sent it (for the log), for example `"console@host"`.
    pub source: String,
    /// The sender's counter, strictly increasing per source (0: unsigned); see
    /// [`crate::safety::auth`].
    pub counter: i64,
    /// HMAC-SHA256 over the encoded message up to this field (all zero: unsigned).
    pub mac: [u8; MAC_LEN],
}

impl OperatorCommand {
    /// `command`: start, also re-arms after an e-stop.
    pub const START: i8 = 1;
    /// `command`: stop.
    pub const STOP: i8 = 2;
    /// `command`: emergency stop (latched until the next START).
    pub const ESTOP: i8 = 3;
    /// `command`: start recording the route `route` (signed).
    pub const RECORD_START: i8 = 4;
    /// `command`: end the recording and write the route (signed).
    pub const RECORD_STOP: i8 = 5;
}

impl LcmMessage for OperatorCommand {
    const SCHEMA: &'static Schema = &OPERATOR_COMMAND_SCHEMA;

    fn body_len_hint(&self) -> usize {
        Self::MIN_BODY_LEN
            .saturating_add(self.route.len())
            .saturating_add(self.source.len())
    }

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i64(out, self.utime);
        put_i8(out, self.command);
        put_string(out, "route", &self.route)?;
        put_f64(out, self.spacing_m);
        put_string(out, "source", &self.source)?;
        put_i64(out, self.counter);
        put_bytes(out, &self.mac);
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        Ok(Self {
            utime: r.read_i64()?,
            command: r.read_i8()?,
            route: r.read_string("route")?,
            spacing_m: r.read_f64()?,
            source: r.read_string("source")?,
            counter: r.read_i64()?,
            mac: r.read_array()?,
        })
    }
}

const STICK: &[Dim] = &[Dim::Const("2")];

const RC_COMMAND_SCHEMA: Schema = Schema {
    type_name: "rc_command_lcmt",
    members: &[
        Member::scalar("mode", P::Int16),
        Member::array("left_stick", MemberType::Primitive(P::Float), STICK),
        Member::array("right_stick", MemberType::Primitive(P::Float), STICK),
        Member::array("knobs", MemberType::Primitive(P::Float), STICK),
        Member::scalar("left_upper_switch", P::Int16),
        Member::scalar("left_lower_left_switch", P::Int16),
        Member::scalar("left_lower_right_switch", P::Int16),
        Member::scalar("right_upper_switch", P::Int16),
        Member::scalar("right_lower_left_switch", P::Int16),
        Member::scalar("right_lower_right_switch", P::Int16),
    ],
};

/// `rc_command_lcmt`: the operator joystick message of walk-these-ways style LCM
/// locomotion stacks (no package; fingerprint `0x8ee4d605d87cfbc5`). Such a stack takes
/// forward speed from `left_stick[1]` and yaw rate from `-right_stick[0]`, each within
/// [-1, 1] and scaled by the stack.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RcCommand {
    /// Controller mode (0).
    pub mode: i16,
    /// Left stick (x, y); y is forward.
    pub left_stick: [f32; 2],
    /// Right stick (x, y); -x is the yaw rate (positive = left).
    pub right_stick: [f32; 2],
    /// Knobs.
    pub knobs: [f32; 2],
    /// Switches: left upper, left lower left, left lower right, right upper, right lower left,
    /// right lower right.
    pub switches: [i16; 6],
}

impl RcCommand {
    /// The sticks for forward speed `v` (m/s) and yaw rate `w` (rad/s, positive = left) on a
    /// stack whose full stick means `forward_scale` m/s and `yaw_scale` rad/s; each stick is
    /// clamped to [-1, 1], and anything not finite gives zero (a stop).
    pub fn velocity(v: f64, w: f64, forward_scale: f64, yaw_scale: f64) -> Self {
        let stick = |value: f64, scale: f64| {
            let s = value / scale;
            if s.is_finite() {
                s.clamp(-1.0, 1.0) as f32
            } else {
                0.0
            }
        };
        Self {
            left_stick: [0.0, stick(v, forward_scale)],
            right_stick: [-stick(w, yaw_scale), 0.0],
            ..Self::default()
        }
    }
}

impl LcmMessage for RcCommand {
    const SCHEMA: &'static Schema = &RC_COMMAND_SCHEMA;

    fn encode_body(&self, out: &mut Vec<u8>) -> Result<(), CodecError> {
        put_i16(out, self.mode);
        for v in self
            .left_stick
            .iter()
            .chain(&self.right_stick)
            .chain(&self.knobs)
        {
            put_f32(out, *v);
        }
        for s in self.switches {
            put_i16(out, s);
        }
        Ok(())
    }

    fn decode_body(r: &mut Reader<'_>) -> Result<Self, CodecError> {
        let mode = r.read_i16()?;
        let mut pair = || -> Result<[f32; 2], CodecError> { Ok([r.read_f32()?, r.read_f32()?]) };
        let (left_stick, right_stick, knobs) = (pair()?, pair()?, pair()?);
        let mut switches = [0i16; 6];
        for s in &mut switches {
            *s = r.read_i16()?;
        }
        Ok(Self {
            mode,
            left_stick,
            right_stick,
            knobs,
            switches,
        })
    }
}
