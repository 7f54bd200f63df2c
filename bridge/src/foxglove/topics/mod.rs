//! The Foxglove topics of a run: their names, which LCM channel feeds which, the
//! conversions from the LCM messages to Foxglove's well-known schemas, and the JSON schemas
//! of the plottable messages. The MCAP export ([`crate::foxglove::mcap`]) and the live view
//! ([`crate::foxglove::live`]) both write through a [`TopicSink`].
//!
//! Every message's `timestamp` is the message's own `utime` (capture or publication time),
//! or the log time where that is not positive.
//!
//! | topic | schema | from (frame) |
//! | --- | --- | --- |
//! | `/camera/rgb` | `foxglove.RawImage`, `rgb8` | `rgb_image_t`, RGB8 (`camera`) |
//! | `/camera/rgb/compressed` | `foxglove.CompressedImage`, `jpeg` | `rgb_image_t`, JPEG (`camera`) |
//! | `/camera/depth` | `foxglove.RawImage`, `16UC1`, millimetres | `depth_image_t` (`camera`) |
//! | `/tf` | `foxglove.FrameTransform`, `odom` -> `base_link` | `robot_state_t` |
//! | `/planner/obstacles` | `foxglove.PointCloud`, float32 x y z (z = 0) | `telemetry_t` points (`base_link`) |
//! | `/planner/candidates` | `foxglove.SceneUpdate`, thin grey lines | candidates before refinement (`base_link`) |
//! | `/planner/refined` | `foxglove.SceneUpdate`, blue lines | refined candidates (`base_link`) |
//! | `/planner/selected` | `foxglove.SceneUpdate`, one thick green line | the selected refined one (`base_link`) |
//! | `/planner/telemetry` | `semgeonav.Telemetry` (JSON) | `telemetry_t` |
//! | `/command` | `semgeonav.VelocityCommand` (JSON) | `velocity_command_t` |
//!
//! The `foxglove.*` schemas are protobuf, with the descriptors Foxglove publishes (from the
//! `foxglove` SDK crate); the JSON topics carry a JSON schema (`jsonschema`, draft 2020-12).
//!
//! The three trajectory topics hold one scene entity each (`candidates`, `refined`,
//! `selected`), replaced by every telemetry message (empty when there is nothing to draw);
//! the selected entity's metadata carries its cost terms. The JSON topics are for plots
//! (`/planner/telemetry.ttc_s`, `/command.v`, `/planner/telemetry.selected_cost.total`):
//! TTC, the region distances, the approach speed, the commanded `(v, w)`, the stop reasons
//! as bits and as text, and the selected candidate's cost terms (`null` when none is
//! selected). The JSON schemas are made from the `.lcm` types: each member's type and its
//! documentation in its `.lcm` file (`json`).

use std::collections::HashMap;

use foxglove::Encode;
use foxglove::bytes::Bytes;
use foxglove::messages::{
    Color, CompressedImage, FrameTransform, KeyValuePair, LinePrimitive, PackedElementField,
    Point3, PointCloud, Pose, Quaternion, RawImage, SceneEntity, SceneUpdate, Timestamp, Vector3,
    line_primitive, packed_element_field,
};
use serde::Serialize;

mod json;

use crate::config::Channels;
use crate::msgs::{
    Candidate, DepthImage, LcmMessage, RgbImage, RobotState, Telemetry, VelocityCommand,
};
use json::{command_json, command_schema, telemetry_json, telemetry_schema};

/// RGB8 colour frames.
pub const RGB_TOPIC: &str = "/camera/rgb";
/// JPEG colour frames.
pub const RGB_JPEG_TOPIC: &str = "/camera/rgb/compressed";
/// Depth frames, millimetres.
pub const DEPTH_TOPIC: &str = "/camera/depth";
/// The odometry pose, `odom` -> `base_link`.
pub const TF_TOPIC: &str = "/tf";
/// The obstacle set of each planning cycle.
pub const OBSTACLES_TOPIC: &str = "/planner/obstacles";
/// The candidates before refinement.
pub const CANDIDATES_TOPIC: &str = "/planner/candidates";
/// The refined candidates.
pub const REFINED_TOPIC: &str = "/planner/refined";
/// The selected (refined) candidate.
pub const SELECTED_TOPIC: &str = "/planner/selected";
/// The telemetry's plottable values (JSON).
pub const TELEMETRY_TOPIC: &str = "/planner/telemetry";
/// The velocity commands (JSON).
pub const COMMAND_TOPIC: &str = "/command";

/// The camera's frame (images).
pub const CAMERA_FRAME: &str = "camera";
/// The robot's frame (x forward, y left; the planner's points and trajectories).
pub const BASE_FRAME: &str = "base_link";
/// The odometry frame.
pub const ODOM_FRAME: &str = "odom";

/// Name of the MCAP metadata record holding the log's `log_info_t`.
pub const METADATA_NAME: &str = "semgeonav.log_info";

/// Name of the JSON schema of [`TELEMETRY_TOPIC`].
pub const TELEMETRY_SCHEMA_NAME: &str = "semgeonav.Telemetry";
/// Name of the JSON schema of [`COMMAND_TOPIC`].
pub const COMMAND_SCHEMA_NAME: &str = "semgeonav.VelocityCommand";

/// A message that could not be encoded for its topic.
#[derive(Debug, thiserror::Error)]
#[error("cannot encode a message on {topic}")]
pub struct EncodeError {
    /// Its topic.
    pub topic: &'static str,
    /// Why.
    #[source]
    pub source: Box<dyn std::error::Error + Send + Sync>,
}

/// Which message type an LCM channel carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    Depth,
    Rgb,
    State,
    Command,
    Telemetry,
}

/// The exported channels of `channels` and what they carry.
pub(crate) fn kinds(channels: &Channels) -> HashMap<String, Kind> {
    [
        (&channels.depth, Kind::Depth),
        (&channels.rgb, Kind::Rgb),
        (&channels.state, Kind::State),
        (&channels.command, Kind::Command),
        (&channels.telemetry, Kind::Telemetry),
    ]
    .into_iter()
    .map(|(c, k)| (c.clone(), k))
    .collect()
}

/// Where the Foxglove messages of a log go: an MCAP file
/// ([`crate::foxglove::mcap::export_mcap`]) or a live Foxglove WebSocket server
/// ([`crate::foxglove::live`]).
pub(crate) trait TopicSink {
    /// What a write, or the encoding before it, fails with.
    type Error: From<EncodeError>;

    /// One message of `topic` in `schema` and `message_encoding`, at `log_time` (ns).
    fn write(
        &mut self,
        topic: &'static str,
        schema: &foxglove::Schema,
        message_encoding: &str,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), Self::Error>;
}

/// The Foxglove messages of one LCM message of `kind` (its bytes `data`, logged at
/// `log_time` ns), written to `sink`: `Ok(Some(why))` when it does not decode or is invalid
/// (skipped).
pub(crate) fn convert<S: TopicSink + ?Sized>(
    sink: &mut S,
    kind: Kind,
    data: &[u8],
    log_time: u64,
) -> Result<Option<String>, S::Error> {
    let decoded = match kind {
        Kind::Depth => DepthImage::decode(data).map(|m| write_depth(sink, m, log_time)),
        Kind::Rgb => RgbImage::decode(data).map(|m| write_rgb(sink, m, log_time)),
        Kind::State => RobotState::decode(data).map(|m| write_state(sink, &m, log_time)),
        Kind::Command => VelocityCommand::decode(data).map(|m| write_command(sink, &m, log_time)),
        Kind::Telemetry => Telemetry::decode(data).map(|m| write_telemetry(sink, &m, log_time)),
    };
    match decoded {
        Ok(result) => result,
        Err(codec) => Ok(Some(codec.to_string())),
    }
}

/// A message in one of Foxglove's well-known (protobuf) schemas.
fn proto<S, T>(sink: &mut S, topic: &'static str, msg: &T, log_time: u64) -> Result<(), S::Error>
where
    S: TopicSink + ?Sized,
    T: Encode,
    T::Error: Send + Sync + 'static,
{
    let schema = T::get_schema().ok_or_else(|| EncodeError {
        topic,
        source: "the message type has no schema".into(),
    })?;
    let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(0));
    msg.encode(&mut buf).map_err(|e| EncodeError {
        topic,
        source: Box::new(e),
    })?;
    sink.write(topic, &schema, &T::get_message_encoding(), log_time, &buf)
}

/// A JSON message with its JSON schema.
fn json<S: TopicSink + ?Sized>(
    sink: &mut S,
    topic: &'static str,
    schema: &foxglove::Schema,
    msg: &impl Serialize,
    log_time: u64,
) -> Result<(), S::Error> {
    let buf = serde_json::to_vec(msg).map_err(|e| EncodeError {
        topic,
        source: Box::new(e),
    })?;
    sink.write(topic, schema, "json", log_time, &buf)
}

/// `Ok(Some(why))`: the message is invalid and skipped.
pub(crate) fn write_depth<S: TopicSink + ?Sized>(
    sink: &mut S,
    m: DepthImage,
    log_time: u64,
) -> Result<Option<String>, S::Error> {
    let image = match depth_image(m, log_time) {
        Ok(image) => image,
        Err(why) => return Ok(Some(why)),
    };
    proto(sink, DEPTH_TOPIC, &image, log_time)?;
    Ok(None)
}

pub(crate) fn write_rgb<S: TopicSink + ?Sized>(
    sink: &mut S,
    m: RgbImage,
    log_time: u64,
) -> Result<Option<String>, S::Error> {
    match rgb_image(m, log_time) {
        Ok(Image::Raw(image)) => proto(sink, RGB_TOPIC, &image, log_time)?,
        Ok(Image::Jpeg(image)) => proto(sink, RGB_JPEG_TOPIC, &image, log_time)?,
        Err(why) => return Ok(Some(why)),
    }
    Ok(None)
}

pub(crate) fn write_state<S: TopicSink + ?Sized>(
    sink: &mut S,
    m: &RobotState,
    log_time: u64,
) -> Result<Option<String>, S::Error> {
    proto(sink, TF_TOPIC, &pose_transform(m, log_time), log_time)?;
    Ok(None)
}

pub(crate) fn write_command<S: TopicSink + ?Sized>(
    sink: &mut S,
    m: &VelocityCommand,
    log_time: u64,
) -> Result<Option<String>, S::Error> {
    let schema = command_schema();
    json(sink, COMMAND_TOPIC, &schema, &command_json(m), log_time)?;
    Ok(None)
}

pub(crate) fn write_telemetry<S: TopicSink + ?Sized>(
    sink: &mut S,
    m: &Telemetry,
    log_time: u64,
) -> Result<Option<String>, S::Error> {
    let stamp = timestamp(m.utime, log_time);
    proto(sink, OBSTACLES_TOPIC, &obstacle_cloud(m, stamp), log_time)?;
    let [candidates, refined, selected] = trajectory_updates(m, stamp);
    proto(sink, CANDIDATES_TOPIC, &candidates, log_time)?;
    proto(sink, REFINED_TOPIC, &refined, log_time)?;
    proto(sink, SELECTED_TOPIC, &selected, log_time)?;
    let schema = telemetry_schema();
    json(sink, TELEMETRY_TOPIC, &schema, &telemetry_json(m), log_time)?;
    Ok(None)
}

/// Microseconds since the epoch to nanoseconds (0 for a negative time).
pub fn utime_ns(utime: i64) -> u64 {
    u64::try_from(utime).unwrap_or(0).saturating_mul(1000)
}

/// A message's own time `utime` (µs) as a Foxglove timestamp; `fallback_ns` where it is not
/// positive.
fn timestamp(utime: i64, fallback_ns: u64) -> Timestamp {
    let ns = if utime > 0 {
        utime_ns(utime)
    } else {
        fallback_ns
    };
    ns_timestamp(ns)
}

/// Nanoseconds since the epoch as a Foxglove timestamp (saturating after 2106).
fn ns_timestamp(ns: u64) -> Timestamp {
    let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
    // Below 10^9: fits.
    let nsec = (ns % 1_000_000_000) as u32;
    Timestamp::new(sec, nsec)
}

/// The rotation by `yaw` radians about +z (counter-clockwise seen from above).
pub fn yaw_quaternion(yaw: f64) -> Quaternion {
    let half = 0.5 * yaw;
    Quaternion {
        x: 0.0,
        y: 0.0,
        z: half.sin(),
        w: half.cos(),
    }
}

/// Stop-reason bits as text: their names, comma-separated, `"none"` for 0, and the bits no
/// name knows in hexadecimal.
pub fn stop_reason_text(bits: i32) -> String {
    // The bits as they are on the wire.
    let bits = bits as u32;
    if bits == 0 {
        return "none".to_owned();
    }
    let known = crate::safety::monitor::reason::NAMES
        .iter()
        .fold(0u32, |acc, (b, _)| acc | b);
    let mut text = crate::safety::monitor::reason::describe(bits);
    let unknown = bits & !known;
    if unknown != 0 {
        if !text.is_empty() {
            text.push_str(", ");
        }
        text.push_str(&format!("unknown {unknown:#x}"));
    }
    text
}

/// The telemetry `state` as text.
fn state_text(state: i8) -> &'static str {
    match state {
        Telemetry::STATE_IDLE => "idle",
        Telemetry::STATE_RUNNING => "running",
        Telemetry::STATE_STOPPED => "stopped",
        Telemetry::STATE_ESTOP => "estop",
        _ => "unknown",
    }
}

/// A depth frame as a `16UC1` raw image; `Err(why)` when its bytes are not
/// `width * height` u16s.
fn depth_image(m: DepthImage, log_time: u64) -> Result<RawImage, String> {
    let (width, height) = image_size(m.width, m.height)?;
    let expected = u64::from(width) * u64::from(height) * 2;
    if m.data.len() as u64 != expected {
        return Err(format!(
            "depth frame {width}x{height} has {} bytes, not {expected}",
            m.data.len()
        ));
    }
    Ok(RawImage {
        timestamp: Some(timestamp(m.utime, log_time)),
        frame_id: CAMERA_FRAME.to_owned(),
        width,
        height,
        encoding: "16UC1".to_owned(),
        step: width.saturating_mul(2),
        data: Bytes::from(m.data),
    })
}

/// A colour frame in one of Foxglove's image schemas.
enum Image {
    Raw(RawImage),
    Jpeg(CompressedImage),
}

/// A colour frame as an `rgb8` raw image or a `jpeg` compressed one; `Err(why)` for an
/// unknown encoding or RGB8 bytes that are not `width * height * 3`.
fn rgb_image(m: RgbImage, log_time: u64) -> Result<Image, String> {
    let stamp = Some(timestamp(m.utime, log_time));
    match m.encoding {
        RgbImage::ENCODING_RGB8 => {
            let (width, height) = image_size(m.width, m.height)?;
            let expected = u64::from(width) * u64::from(height) * 3;
            if m.data.len() as u64 != expected {
                return Err(format!(
                    "RGB8 frame {width}x{height} has {} bytes, not {expected}",
                    m.data.len()
                ));
            }
            Ok(Image::Raw(RawImage {
                timestamp: stamp,
                frame_id: CAMERA_FRAME.to_owned(),
                width,
                height,
                encoding: "rgb8".to_owned(),
                step: width.saturating_mul(3),
                data: Bytes::from(m.data),
            }))
        }
        RgbImage::ENCODING_JPEG => Ok(Image::Jpeg(CompressedImage {
            timestamp: stamp,
            frame_id: CAMERA_FRAME.to_owned(),
            data: Bytes::from(m.data),
            format: "jpeg".to_owned(),
        })),
        other => Err(format!("unknown RGB encoding {other}")),
    }
}

fn image_size(width: i32, height: i32) -> Result<(u32, u32), String> {
    match (u32::try_from(width), u32::try_from(height)) {
        (Ok(w), Ok(h)) if w > 0 && h > 0 => Ok((w, h)),
        _ => Err(format!("image size {width}x{height}")),
    }
}

/// The odometry pose as the transform `odom` -> `base_link`.
fn pose_transform(m: &RobotState, log_time: u64) -> FrameTransform {
    FrameTransform {
        timestamp: Some(timestamp(m.utime, log_time)),
        parent_frame_id: ODOM_FRAME.to_owned(),
        child_frame_id: BASE_FRAME.to_owned(),
        translation: Some(Vector3 {
            x: m.x,
            y: m.y,
            z: 0.0,
        }),
        rotation: Some(yaw_quaternion(m.yaw)),
    }
}

fn identity_pose() -> Pose {
    Pose {
        position: Some(Vector3 {
            x: 0.0,
            y: 0.0,
            z: 0.0,
        }),
        orientation: Some(yaw_quaternion(0.0)),
    }
}

/// The telemetry's obstacle points (robot frame) as a point cloud of float32 x, y, z (0).
fn obstacle_cloud(m: &Telemetry, stamp: Timestamp) -> PointCloud {
    let field = |name: &str, offset: u32| PackedElementField {
        name: name.to_owned(),
        offset,
        r#type: packed_element_field::NumericType::Float32 as i32,
    };
    let mut data = Vec::with_capacity(m.points_x.len() * 12);
    for (x, y) in m.points_x.iter().zip(&m.points_y) {
        data.extend_from_slice(&x.to_le_bytes());
        data.extend_from_slice(&y.to_le_bytes());
        data.extend_from_slice(&0f32.to_le_bytes());
    }
    PointCloud {
        timestamp: Some(stamp),
        frame_id: BASE_FRAME.to_owned(),
        pose: Some(identity_pose()),
        point_stride: 12,
        fields: vec![field("x", 0), field("y", 4), field("z", 8)],
        data: Bytes::from(data),
    }
}

fn line(xs: &[f32], ys: &[f32], thickness: f64, color: Color) -> LinePrimitive {
    LinePrimitive {
        r#type: line_primitive::Type::LineStrip as i32,
        pose: Some(identity_pose()),
        thickness,
        scale_invariant: false,
        points: xs
            .iter()
            .zip(ys)
            .map(|(&x, &y)| Point3 {
                x: f64::from(x),
                y: f64::from(y),
                z: 0.0,
            })
            .collect(),
        color: Some(color),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

fn entity(id: &str, stamp: Timestamp, lines: Vec<LinePrimitive>) -> SceneEntity {
    SceneEntity {
        timestamp: Some(stamp),
        frame_id: BASE_FRAME.to_owned(),
        id: id.to_owned(),
        lifetime: None,
        frame_locked: true,
        lines,
        ..SceneEntity::default()
    }
}

/// The candidates before refinement, refined, and the selected one (thicker), one scene
/// entity each, replacing the previous cycle's.
fn trajectory_updates(m: &Telemetry, stamp: Timestamp) -> [SceneUpdate; 3] {
    const GREY: Color = Color {
        r: 0.6,
        g: 0.6,
        b: 0.6,
        a: 0.7,
    };
    const BLUE: Color = Color {
        r: 0.2,
        g: 0.5,
        b: 1.0,
        a: 0.9,
    };
    const GREEN: Color = Color {
        r: 0.1,
        g: 0.9,
        b: 0.2,
        a: 1.0,
    };
    let input = m
        .candidates
        .iter()
        .map(|c| line(&c.input_x, &c.input_y, 0.01, GREY))
        .collect();
    let refined = m
        .candidates
        .iter()
        .map(|c| line(&c.refined_x, &c.refined_y, 0.02, BLUE))
        .collect();
    let chosen = selected(m);
    let mut selected_entity = entity(
        "selected",
        stamp,
        chosen
            .map(|c| vec![line(&c.refined_x, &c.refined_y, 0.06, GREEN)])
            .unwrap_or_default(),
    );
    if let Some(c) = chosen {
        let kv = |key: &str, value: String| KeyValuePair {
            key: key.to_owned(),
            value,
        };
        selected_entity.metadata = vec![
            kv("index", c.index.to_string()),
            kv("total", c.total.to_string()),
            kv("collision", c.collision.to_string()),
            kv("smoothness", c.smoothness.to_string()),
            kv("deviation", c.deviation.to_string()),
            kv("progress", c.progress.to_string()),
            kv("clearance", c.clearance.to_string()),
            kv("min_clearance_m", c.min_clearance_m.to_string()),
        ];
    }
    let update = |e: SceneEntity| SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    };
    [
        update(entity("candidates", stamp, input)),
        update(entity("refined", stamp, refined)),
        update(selected_entity),
    ]
}

/// The selected candidate, if `selected` indexes one.
fn selected(m: &Telemetry) -> Option<&Candidate> {
    usize::try_from(m.selected)
        .ok()
        .and_then(|i| m.candidates.get(i))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn yaw_quaternions_by_hand() {
        // yaw 0: identity.
        let q = yaw_quaternion(0.0);
        assert_eq!((q.x, q.y, q.z, q.w), (0.0, 0.0, 0.0, 1.0));
        // 90 degrees left: z = w = sin 45 = cos 45 = sqrt(1/2).
        let q = yaw_quaternion(std::f64::consts::FRAC_PI_2);
        let half = 0.5f64.sqrt();
        assert!(close(q.z, half) && close(q.w, half));
        assert_eq!((q.x, q.y), (0.0, 0.0));
        // 180 degrees: z = 1, w = cos 90 = 0.
        let q = yaw_quaternion(std::f64::consts::PI);
        assert!(close(q.z, 1.0) && close(q.w, 0.0));
        // -60 degrees: z = sin(-30) = -0.5, w = cos(-30) = 0.8660254...
        let q = yaw_quaternion(-std::f64::consts::FRAC_PI_3);
        assert!(close(q.z, -0.5) && close(q.w, 0.866_025_403_784_438_6));
        // Unit norm whatever the yaw.
        for yaw in [-7.0, -1.0, 0.3, 2.0, 12.0] {
            let q = yaw_quaternion(yaw);
            assert!(close(q.z * q.z + q.w * q.w, 1.0));
        }
    }

    #[test]
    fn stop_reason_texts() {
        assert_eq!(stop_reason_text(0), "none");
        assert_eq!(stop_reason_text(Telemetry::STOP_DEPTH_STALE), "depth stale");
        assert_eq!(
            stop_reason_text(Telemetry::STOP_OPERATOR | Telemetry::STOP_NO_GOAL),
            "operator stop, no goal"
        );
        assert_eq!(
            stop_reason_text(Telemetry::STOP_ESTOP | 1 << 20),
            "e-stop, unknown 0x100000"
        );
        assert_eq!(stop_reason_text(1 << 30), "unknown 0x40000000");
        // The sign bit is a bit like any other.
        assert_eq!(stop_reason_text(i32::MIN), "unknown 0x80000000");
    }

    #[test]
    fn times_in_nanoseconds() {
        assert_eq!(utime_ns(1_700_000_000_123_456), 1_700_000_000_123_456_000);
        assert_eq!(utime_ns(-5), 0);
        let t = timestamp(1_700_000_000_123_456, 7);
        assert_eq!((t.sec(), t.nsec()), (1_700_000_000, 123_456_000));
        // Not positive: the event's time.
        let t = timestamp(0, 3_000_000_001);
        assert_eq!((t.sec(), t.nsec()), (3, 1));
    }

    #[test]
    fn images_check_their_sizes() {
        let depth = DepthImage {
            width: 4,
            height: 2,
            data: vec![0; 16],
            ..Default::default()
        };
        let image = depth_image(depth.clone(), 1).unwrap();
        assert_eq!(
            (
                image.width,
                image.height,
                image.step,
                image.encoding.as_str()
            ),
            (4, 2, 8, "16UC1")
        );
        let short = DepthImage {
            data: vec![0; 15],
            ..depth.clone()
        };
        assert!(depth_image(short, 1).unwrap_err().contains("15 bytes"));
        let negative = DepthImage { width: -4, ..depth };
        assert!(depth_image(negative, 1).is_err());

        let rgb = RgbImage {
            width: 2,
            height: 2,
            encoding: RgbImage::ENCODING_RGB8,
            data: vec![7; 12],
            ..Default::default()
        };
        let Ok(Image::Raw(raw)) = rgb_image(rgb.clone(), 1) else {
            panic!("rgb8 is a raw image")
        };
        assert_eq!((raw.step, raw.encoding.as_str()), (6, "rgb8"));
        let jpeg = RgbImage {
            encoding: RgbImage::ENCODING_JPEG,
            data: vec![0xff, 0xd8],
            ..rgb.clone()
        };
        let Ok(Image::Jpeg(c)) = rgb_image(jpeg, 1) else {
            panic!("JPEG is a compressed image")
        };
        assert_eq!(c.format, "jpeg");
        let other = RgbImage { encoding: 9, ..rgb };
        assert!(rgb_image(other, 1).is_err());
    }

    #[test]
    fn trajectories_highlight_the_selected_candidate() {
        let candidate = |k: f32| Candidate {
            index: k as i32,
            input_x: vec![0.2, 0.4],
            input_y: vec![k, k],
            refined_x: vec![0.2, 0.4],
            refined_y: vec![k + 0.5, k + 0.5],
            total: f64::from(k),
            ..Default::default()
        };
        let mut m = Telemetry {
            candidates: vec![candidate(0.0), candidate(1.0), candidate(2.0)],
            selected: 1,
            ..Default::default()
        };
        let [input, refined, chosen] = trajectory_updates(&m, Timestamp::new(1, 0));
        assert_eq!(input.entities[0].lines.len(), 3);
        assert_eq!(refined.entities[0].lines[2].points[1].y, 2.5);
        let sel = &chosen.entities[0];
        assert_eq!(sel.lines.len(), 1);
        assert_eq!(sel.lines[0].points[0].y, 1.5);
        assert!(sel.lines[0].thickness > refined.entities[0].lines[0].thickness);
        assert!(
            sel.metadata
                .iter()
                .any(|kv| kv.key == "total" && kv.value == "1")
        );
        // None selected: the entity is emptied (it replaces the last one).
        m.selected = -1;
        let [_, _, chosen] = trajectory_updates(&m, Timestamp::new(1, 0));
        assert!(chosen.entities[0].lines.is_empty());
        m.selected = 3;
        assert!(selected(&m).is_none());
    }

    #[test]
    fn obstacle_points_are_packed_float32() {
        let m = Telemetry {
            points_x: vec![1.0, 2.5],
            points_y: vec![-0.5, 0.25],
            ..Default::default()
        };
        let cloud = obstacle_cloud(&m, Timestamp::new(1, 0));
        assert_eq!(cloud.point_stride, 12);
        assert_eq!(cloud.data.len(), 24);
        assert_eq!(&cloud.data[12..16], &2.5f32.to_le_bytes());
        assert_eq!(&cloud.data[16..20], &0.25f32.to_le_bytes());
        assert_eq!(&cloud.data[20..24], &0f32.to_le_bytes());
    }
}
