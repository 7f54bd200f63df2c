//! `semgeonav-bridge export --mcap OUT.mcap LOG`: a field log (the LCM log the runtime
//! writes, or one `lcm-logger` wrote) as an MCAP file that Foxglove opens, in Foxglove's
//! well-known schemas.
//!
//! The channel names are those of the configuration the log recorded (its
//! [`INFO_CHANNEL`] message, `lcm.channels`); a log without one (`lcm-logger`'s) is read
//! with the default names. Every message keeps its LCM event's time: the MCAP log time and
//! publish time are the event's `utime` in nanoseconds; the `timestamp` inside a message
//! is the message's own `utime` (capture or publication time), or the event's where that is
//! not positive. A message that does not decode (or an image whose size disagrees with its
//! bytes) is skipped and counted ([`ExportSummary::skipped`]); only an unreadable log or an
//! unwritable output is an error.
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
//! selected). The log's `log_info_t` becomes the MCAP metadata record [`METADATA_NAME`].
//! The field log's loop steps and the other inputs (goals, operator commands) are not
//! exported: they are counted in [`ExportSummary::ignored`].
//!
//! The MCAP is chunked and zstd-compressed (depth frames compress well) and is written to
//! `OUT.part` first, then renamed: a failed export leaves no partial file behind.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use foxglove::Encode;
use foxglove::bytes::Bytes;
use foxglove::messages::{
    Color, CompressedImage, FrameTransform, KeyValuePair, LinePrimitive, PackedElementField,
    Point3, PointCloud, Pose, Quaternion, RawImage, SceneEntity, SceneUpdate, Timestamp, Vector3,
    line_primitive, packed_element_field,
};
use serde::Serialize;
use serde_json::{Value, json};

use crate::config::{BridgeConfig, Channels};
use crate::fieldlog::INFO_CHANNEL;
use crate::fieldlog::file::{Event, EventLogError, LogFiles, rotated_path};
use crate::msgs::{
    Candidate, DepthImage, LcmMessage, LogInfo, RgbImage, RobotState, Telemetry, VelocityCommand,
};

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

/// Failures of an export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The field log could not be read (missing, unreadable or corrupt; names the file).
    #[error("cannot read the field log")]
    Log(#[source] EventLogError),
    /// The output is the log itself.
    #[error("{0}: the output would replace the log")]
    OutputIsLog(PathBuf),
    /// The output file could not be created, written or renamed.
    #[error("cannot write {path}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP writer failed (usually the disk).
    #[error("cannot write {path}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: mcap::McapError,
    },
    /// A message could not be encoded.
    #[error("cannot encode a message on {topic}")]
    Encode {
        /// Its topic.
        topic: &'static str,
        /// Why.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
}

/// Where the LCM channel names came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "from")]
pub enum ChannelNames {
    /// The configuration the log recorded.
    Recorded,
    /// The `[lcm.channels]` table of a recorded configuration that does not load as a
    /// whole (another version's keys, for example).
    RecordedChannelsOnly {
        /// Why the whole configuration did not load.
        why: String,
    },
    /// The defaults.
    Defaults {
        /// Why (no `log_info_t`, or one that does not decode).
        why: String,
    },
}

/// One topic of the MCAP.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct TopicSummary {
    /// Its schema's name.
    pub schema: String,
    /// Messages written.
    pub messages: u64,
}

/// The LCM messages of one channel that were not exported.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct Skipped {
    /// How many.
    pub count: u64,
    /// Why the first one was skipped.
    pub first: String,
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ExportSummary {
    /// The MCAP file.
    pub out: PathBuf,
    /// Log files read (the first and its rotated followers).
    pub files: u32,
    /// Events read.
    pub events: u64,
    /// Bytes of cut-off last events (a crash before a flush), all files together.
    pub truncated_bytes: u64,
    /// Where the channel names came from.
    pub channel_names: ChannelNames,
    /// The bridge version the log recorded, if it has a `log_info_t`.
    pub version: Option<String>,
    /// Per topic written: its schema and message count.
    pub topics: BTreeMap<String, TopicSummary>,
    /// Per LCM channel: messages that did not decode or were invalid, skipped.
    pub skipped: BTreeMap<String, Skipped>,
    /// Per LCM channel: messages not exported (loop steps, goals, operator commands, other
    /// channels).
    pub ignored: BTreeMap<String, u64>,
    /// Size of the MCAP file, bytes.
    pub bytes: u64,
}

impl ExportSummary {
    /// Messages written, all topics.
    pub fn messages(&self) -> u64 {
        self.topics.values().map(|t| t.messages).sum()
    }
}

/// Converts the field log `log` (its first file; `NAME.1.lcmlog`, ... follow while they
/// exist) to the MCAP file `out` (replaced if it exists).
pub fn export_mcap(log: &Path, out: &Path) -> Result<ExportSummary, ExportError> {
    if let Ok(target) = out.canonicalize() {
        let mut k = 0;
        while let Ok(file) = rotated_path(log, k).canonicalize() {
            if file == target {
                return Err(ExportError::OutputIsLog(out.to_owned()));
            }
            k += 1;
        }
    }
    let mut files = LogFiles::open(log).map_err(ExportError::Log)?;
    let part = part_path(out);
    let result = (|| {
        let file = File::create(&part).map_err(|source| ExportError::Io {
            path: part.clone(),
            source,
        })?;
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .library(format!(
                "semgeonav-bridge {}; {}",
                env!("CARGO_PKG_VERSION"),
                mcap::LIBRARY_IDENTIFIER
            ));
        let writer = options
            .create(BufWriter::new(file))
            .map_err(|source| ExportError::Mcap {
                path: part.clone(),
                source,
            })?;
        let mut export = Export::new(writer, part.clone());
        export.run(&mut files)?;
        export.finish()
    })();
    let mut summary = match result {
        Ok(summary) => summary,
        Err(e) => {
            let _ = std::fs::remove_file(&part);
            return Err(e);
        }
    };
    std::fs::rename(&part, out).map_err(|source| {
        let _ = std::fs::remove_file(&part);
        ExportError::Io {
            path: out.to_owned(),
            source,
        }
    })?;
    summary.out = out.to_owned();
    summary.files = files.files();
    summary.truncated_bytes = files.truncated_bytes();
    summary.bytes = std::fs::metadata(out).map(|m| m.len()).unwrap_or(0);
    Ok(summary)
}

/// `OUT.part` beside `OUT`.
fn part_path(out: &Path) -> PathBuf {
    let mut name = out.file_name().map_or_else(
        || std::ffi::OsString::from("export.mcap"),
        std::ffi::OsStr::to_os_string,
    );
    name.push(".part");
    out.with_file_name(name)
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

/// Where the Foxglove messages of a log go: an MCAP file ([`export_mcap`]) or a live
/// Foxglove WebSocket server ([`crate::foxglove::live`]).
pub(crate) trait TopicSink {
    /// One message of `topic` in `schema` and `message_encoding`, at `log_time` (ns).
    fn write(
        &mut self,
        topic: &'static str,
        schema: &foxglove::Schema,
        message_encoding: &str,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), ExportError>;
}

/// The channel names to read the log with, from its first event.
fn channel_names(first: Option<&Event>) -> (Channels, ChannelNames, Option<LogInfo>) {
    let Some(event) = first.filter(|e| e.channel == INFO_CHANNEL) else {
        let why = format!("the log does not begin with a {INFO_CHANNEL} message");
        return (Channels::default(), ChannelNames::Defaults { why }, None);
    };
    let info = match LogInfo::decode(&event.data) {
        Ok(info) => info,
        Err(e) => {
            let why = format!("its {INFO_CHANNEL} message does not decode: {e}");
            return (Channels::default(), ChannelNames::Defaults { why }, None);
        }
    };
    let (channels, names) = match BridgeConfig::from_toml_str(&info.config) {
        Ok(cfg) => (cfg.lcm.channels, ChannelNames::Recorded),
        Err(e) => {
            let why = semgeonav_core::error::chain(&e);
            match recorded_channels(&info.config) {
                Some(channels) => (channels, ChannelNames::RecordedChannelsOnly { why }),
                None => (Channels::default(), ChannelNames::Defaults { why }),
            }
        }
    };
    (channels, names, Some(info))
}

/// The `[lcm.channels]` table of a configuration, on its own (missing keys default).
fn recorded_channels(text: &str) -> Option<Channels> {
    let table: toml::Table = text.parse().ok()?;
    let channels = table.get("lcm")?.get("channels")?.clone();
    channels.try_into().ok()
}

/// The export in progress.
struct Export {
    writer: mcap::Writer<BufWriter<File>>,
    path: PathBuf,
    /// Topic -> channel id and the next sequence number.
    channels: HashMap<&'static str, (u16, u32)>,
    summary: ExportSummary,
}

impl Export {
    fn new(writer: mcap::Writer<BufWriter<File>>, path: PathBuf) -> Self {
        Self {
            writer,
            path,
            channels: HashMap::new(),
            summary: ExportSummary {
                out: PathBuf::new(),
                files: 0,
                events: 0,
                truncated_bytes: 0,
                channel_names: ChannelNames::Recorded,
                version: None,
                topics: BTreeMap::new(),
                skipped: BTreeMap::new(),
                ignored: BTreeMap::new(),
                bytes: 0,
            },
        }
    }

    fn mcap_error(&self) -> impl FnOnce(mcap::McapError) -> ExportError + use<> {
        let path = self.path.clone();
        move |source| ExportError::Mcap { path, source }
    }

    fn run(&mut self, files: &mut LogFiles) -> Result<(), ExportError> {
        let first = files.next_event().map_err(ExportError::Log)?;
        let (channels, names, info) = channel_names(first.as_ref());
        self.summary.channel_names = names;
        let mut pending = first;
        if let Some(info) = info {
            self.summary.version = Some(info.version.clone());
            self.write_info(&info)?;
            // The info event is consumed.
            self.summary.events += 1;
            pending = None;
        } else if let Some(e) = pending.as_ref()
            && e.channel == INFO_CHANNEL
        {
            // A log info that does not decode.
            self.skip(&e.channel, "log_info_t does not decode".to_owned());
            self.summary.events += 1;
            pending = None;
        }
        let kinds = kinds(&channels);
        loop {
            let event = match pending.take() {
                Some(e) => e,
                None => match files.next_event().map_err(ExportError::Log)? {
                    Some(e) => e,
                    None => return Ok(()),
                },
            };
            self.summary.events += 1;
            match kinds.get(&event.channel) {
                Some(&kind) => self.event(kind, &event)?,
                None => *self.summary.ignored.entry(event.channel).or_default() += 1,
            }
        }
    }

    fn write_info(&mut self, info: &LogInfo) -> Result<(), ExportError> {
        let names = serde_json::to_string(&self.summary.channel_names).unwrap_or_default();
        let metadata = BTreeMap::from([
            ("utime".to_owned(), info.utime.to_string()),
            ("version".to_owned(), info.version.clone()),
            ("source".to_owned(), info.source.clone()),
            ("needs_goal".to_owned(), info.needs_goal.to_string()),
            ("config".to_owned(), info.config.clone()),
            ("channel_names".to_owned(), names),
        ]);
        let record = mcap::records::Metadata {
            name: METADATA_NAME.to_owned(),
            metadata,
        };
        self.writer
            .write_metadata(&record)
            .map_err(self.mcap_error())
    }

    fn skip(&mut self, channel: &str, why: String) {
        let s = self.summary.skipped.entry(channel.to_owned()).or_default();
        if s.count == 0 {
            s.first = why;
        }
        s.count += 1;
    }

    /// One event of an exported channel; a message that does not decode is skipped.
    fn event(&mut self, kind: Kind, e: &Event) -> Result<(), ExportError> {
        if let Some(why) = convert(self, kind, &e.data, utime_ns(e.utime))? {
            self.skip(&e.channel, why);
        }
        Ok(())
    }

    /// The channel of `topic`, added on its first message.
    fn channel(
        &mut self,
        topic: &'static str,
        schema: &foxglove::Schema,
        message_encoding: &str,
    ) -> Result<(u16, u32), ExportError> {
        if let Some(&(id, seq)) = self.channels.get(topic) {
            return Ok((id, seq));
        }
        let schema_id = self
            .writer
            .add_schema(&schema.name, &schema.encoding, &schema.data)
            .map_err(self.mcap_error())?;
        let id = self
            .writer
            .add_channel(schema_id, topic, message_encoding, &BTreeMap::new())
            .map_err(self.mcap_error())?;
        self.channels.insert(topic, (id, 0));
        self.summary.topics.insert(
            topic.to_owned(),
            TopicSummary {
                schema: schema.name.clone(),
                messages: 0,
            },
        );
        Ok((id, 0))
    }

    fn finish(mut self) -> Result<ExportSummary, ExportError> {
        self.writer.finish().map_err(self.mcap_error())?;
        let path = self.path.clone();
        // Flush and close: a full disk shows here, not after the rename.
        let file = self
            .writer
            .into_inner()
            .into_inner()
            .map_err(|e| ExportError::Io {
                path: path.clone(),
                source: e.into_error(),
            })?;
        file.sync_all()
            .map_err(|source| ExportError::Io { path, source })?;
        Ok(self.summary)
    }
}

impl TopicSink for Export {
    fn write(
        &mut self,
        topic: &'static str,
        schema: &foxglove::Schema,
        message_encoding: &str,
        log_time: u64,
        data: &[u8],
    ) -> Result<(), ExportError> {
        let (channel_id, sequence) = self.channel(topic, schema, message_encoding)?;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence,
            log_time,
            publish_time: log_time,
        };
        self.writer
            .write_to_known_channel(&header, data)
            .map_err(self.mcap_error())?;
        self.channels
            .insert(topic, (channel_id, sequence.wrapping_add(1)));
        if let Some(t) = self.summary.topics.get_mut(topic) {
            t.messages += 1;
        }
        Ok(())
    }
}

/// The Foxglove messages of one LCM message of `kind` (its bytes `data`, logged at
/// `log_time` ns), written to `sink`: `Ok(Some(why))` when it does not decode or is invalid
/// (skipped).
pub(crate) fn convert<S: TopicSink + ?Sized>(
    sink: &mut S,
    kind: Kind,
    data: &[u8],
    log_time: u64,
) -> Result<Option<String>, ExportError> {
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
fn proto<S, T>(sink: &mut S, topic: &'static str, msg: &T, log_time: u64) -> Result<(), ExportError>
where
    S: TopicSink + ?Sized,
    T: Encode,
    T::Error: Send + Sync + 'static,
{
    let schema = T::get_schema().ok_or_else(|| ExportError::Encode {
        topic,
        source: "the message type has no schema".into(),
    })?;
    let mut buf = Vec::with_capacity(msg.encoded_len().unwrap_or(0));
    msg.encode(&mut buf).map_err(|e| ExportError::Encode {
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
) -> Result<(), ExportError> {
    let buf = serde_json::to_vec(msg).map_err(|e| ExportError::Encode {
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
) -> Result<Option<String>, ExportError> {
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
) -> Result<Option<String>, ExportError> {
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
) -> Result<Option<String>, ExportError> {
    proto(sink, TF_TOPIC, &pose_transform(m, log_time), log_time)?;
    Ok(None)
}

pub(crate) fn write_command<S: TopicSink + ?Sized>(
    sink: &mut S,
    m: &VelocityCommand,
    log_time: u64,
) -> Result<Option<String>, ExportError> {
    let schema = command_schema();
    json(sink, COMMAND_TOPIC, &schema, &command_json(m), log_time)?;
    Ok(None)
}

pub(crate) fn write_telemetry<S: TopicSink + ?Sized>(
    sink: &mut S,
    m: &Telemetry,
    log_time: u64,
) -> Result<Option<String>, ExportError> {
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

/// The cost terms of the selected candidate (JSON).
#[derive(Debug, Serialize)]
struct CostJson {
    index: i32,
    collision: f64,
    smoothness: f64,
    deviation: f64,
    progress: f64,
    clearance: f64,
    total: f64,
    min_clearance_m: f64,
    iterations: i32,
}

/// The plottable values of a telemetry message ([`TELEMETRY_TOPIC`]).
#[derive(Debug, Serialize)]
struct TelemetryJson<'a> {
    seq: i64,
    state: i8,
    state_text: &'static str,
    planner_mode: &'a str,
    ttc_s: f64,
    center_m: f64,
    left_m: f64,
    right_m: f64,
    approach_speed_mps: f64,
    emergency: bool,
    suppress_left: bool,
    suppress_right: bool,
    blind: bool,
    v: f64,
    w: f64,
    stop_reasons: i32,
    stop_reasons_text: String,
    latched_reasons: i32,
    latched_reasons_text: String,
    selected: i32,
    num_candidates: usize,
    num_points: usize,
    selected_cost: Option<CostJson>,
    x: f64,
    y: f64,
    yaw: f64,
    goal_id: i64,
    goal_distance: f64,
    latency_p50_ms: f64,
    latency_p99_ms: f64,
    semantic_cycle_ms: f64,
}

fn telemetry_json(m: &Telemetry) -> TelemetryJson<'_> {
    TelemetryJson {
        seq: m.seq,
        state: m.state,
        state_text: state_text(m.state),
        planner_mode: &m.planner_mode,
        ttc_s: m.ttc_s,
        center_m: m.center_m,
        left_m: m.left_m,
        right_m: m.right_m,
        approach_speed_mps: m.approach_speed_mps,
        emergency: m.emergency,
        suppress_left: m.suppress_left,
        suppress_right: m.suppress_right,
        blind: m.blind,
        v: m.v,
        w: m.w,
        stop_reasons: m.stop_reasons,
        stop_reasons_text: stop_reason_text(m.stop_reasons),
        latched_reasons: m.latched_reasons,
        latched_reasons_text: stop_reason_text(m.latched_reasons),
        selected: m.selected,
        num_candidates: m.candidates.len(),
        num_points: m.points_x.len(),
        selected_cost: selected(m).map(|c| CostJson {
            index: c.index,
            collision: c.collision,
            smoothness: c.smoothness,
            deviation: c.deviation,
            progress: c.progress,
            clearance: c.clearance,
            total: c.total,
            min_clearance_m: c.min_clearance_m,
            iterations: c.iterations,
        }),
        x: m.x,
        y: m.y,
        yaw: m.yaw,
        goal_id: m.goal_id,
        goal_distance: m.goal_distance,
        latency_p50_ms: m.latency_p50_ms,
        latency_p99_ms: m.latency_p99_ms,
        semantic_cycle_ms: m.semantic_cycle_ms,
    }
}

/// A velocity command ([`COMMAND_TOPIC`]).
#[derive(Debug, Serialize)]
struct CommandJson {
    seq: i64,
    depth_utime: i64,
    v: f64,
    w: f64,
    stop: bool,
    stop_reasons: i32,
    stop_reasons_text: String,
}

fn command_json(m: &VelocityCommand) -> CommandJson {
    CommandJson {
        seq: m.seq,
        depth_utime: m.depth_utime,
        v: m.v,
        w: m.w,
        stop: m.stop,
        stop_reasons: m.stop_reasons,
        stop_reasons_text: stop_reason_text(m.stop_reasons),
    }
}

/// A JSON schema (draft 2020-12) of an object with exactly `properties`, all required.
fn object_schema(title: &str, properties: &[(&str, Value)]) -> Value {
    let props: serde_json::Map<String, Value> = properties
        .iter()
        .map(|(k, v)| ((*k).to_owned(), v.clone()))
        .collect();
    let required: Vec<&str> = properties.iter().map(|(k, _)| *k).collect();
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": title,
        "type": "object",
        "properties": props,
        "required": required,
        "additionalProperties": false,
    })
}

fn json_schema(name: &str, schema: &Value) -> foxglove::Schema {
    foxglove::Schema::new(name, "jsonschema", schema.to_string().into_bytes())
}

/// A float (JSON has no NaN nor infinity: those are written as `null`).
fn number(description: &str) -> Value {
    json!({"type": ["number", "null"], "description": description})
}

fn integer(description: &str) -> Value {
    json!({"type": "integer", "description": description})
}

fn boolean(description: &str) -> Value {
    json!({"type": "boolean", "description": description})
}

fn string(description: &str) -> Value {
    json!({"type": "string", "description": description})
}

/// The JSON schema of [`TELEMETRY_TOPIC`].
fn telemetry_schema() -> foxglove::Schema {
    let cost = object_schema(
        "the selected candidate's cost terms",
        &[
            ("index", integer("index in the semantic module's output")),
            ("collision", number("collision cost")),
            ("smoothness", number("smoothness cost")),
            ("deviation", number("deviation cost")),
            ("progress", number("progress cost")),
            ("clearance", number("clearance cost")),
            ("total", number("weighted sum C(q)")),
            (
                "min_clearance_m",
                number("min clearance, m (negative: none in range)"),
            ),
            ("iterations", integer("optimizer iterations")),
        ],
    );
    let mut cost_or_null = cost;
    if let Some(o) = cost_or_null.as_object_mut() {
        o.remove("$schema");
        o.insert("type".to_owned(), json!(["object", "null"]));
    }
    let schema = object_schema(
        TELEMETRY_SCHEMA_NAME,
        &[
            ("seq", integer("publication counter")),
            (
                "state",
                integer("0 idle, 1 running, 2 stopped, 3 e-stopped"),
            ),
            ("state_text", string("the state as text")),
            ("planner_mode", string("full, gradient, ttc, apf or raw")),
            (
                "ttc_s",
                number("time to contact, s (negative: not approaching)"),
            ),
            (
                "center_m",
                number("centre region depth, m (negative: no depth)"),
            ),
            (
                "left_m",
                number("left region depth, m (negative: no depth)"),
            ),
            (
                "right_m",
                number("right region depth, m (negative: no depth)"),
            ),
            ("approach_speed_mps", number("approach speed, m/s")),
            ("emergency", boolean("TTC emergency")),
            ("suppress_left", boolean("left turns suppressed")),
            ("suppress_right", boolean("right turns suppressed")),
            ("blind", boolean("no usable depth")),
            ("v", number("forward speed commanded, m/s")),
            ("w", number("yaw rate commanded, rad/s")),
            ("stop_reasons", integer("active stop reason bits")),
            ("stop_reasons_text", string("active stop reasons")),
            ("latched_reasons", integer("latched stop reason bits")),
            ("latched_reasons_text", string("latched stop reasons")),
            (
                "selected",
                integer("index of the selected candidate (-1: none)"),
            ),
            ("num_candidates", integer("candidates this cycle")),
            ("num_points", integer("obstacle points (subsampled)")),
            ("selected_cost", cost_or_null),
            ("x", number("odometry x, m")),
            ("y", number("odometry y, m")),
            ("yaw", number("odometry yaw, rad")),
            ("goal_id", integer("current goal (-1: none)")),
            (
                "goal_distance",
                number("predicted temporal distance to the goal"),
            ),
            (
                "latency_p50_ms",
                number("depth -> command latency, median, ms"),
            ),
            (
                "latency_p99_ms",
                number("depth -> command latency, p99, ms"),
            ),
            ("semantic_cycle_ms", number("last semantic cycle, ms")),
        ],
    );
    json_schema(TELEMETRY_SCHEMA_NAME, &schema)
}

/// The JSON schema of [`COMMAND_TOPIC`].
fn command_schema() -> foxglove::Schema {
    let schema = object_schema(
        COMMAND_SCHEMA_NAME,
        &[
            ("seq", integer("command counter")),
            (
                "depth_utime",
                integer("capture time of the depth frame planned on, µs (0: none)"),
            ),
            ("v", number("forward speed, m/s")),
            ("w", number("yaw rate (positive = left), rad/s")),
            ("stop", boolean("an explicit stop")),
            ("stop_reasons", integer("stop reason bits")),
            ("stop_reasons_text", string("stop reasons")),
        ],
    );
    json_schema(COMMAND_SCHEMA_NAME, &schema)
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

    #[test]
    fn channel_names_from_the_first_event() {
        let mut cfg = BridgeConfig::default();
        cfg.lcm.channels.depth = "MY_DEPTH".into();
        let info = LogInfo {
            config: toml::to_string(&cfg).unwrap(),
            version: "9.9".into(),
            ..Default::default()
        };
        let event = |channel: &str, data: Vec<u8>| Event {
            number: 0,
            utime: 1,
            channel: channel.to_owned(),
            data,
        };
        let (channels, names, got) =
            channel_names(Some(&event(INFO_CHANNEL, info.encode().unwrap())));
        assert_eq!(
            (channels.depth.as_str(), names, got.map(|i| i.version)),
            ("MY_DEPTH", ChannelNames::Recorded, Some("9.9".to_owned()))
        );
        // A configuration of another version: its channels table alone.
        let other = LogInfo {
            config: "[lcm.channels]\ndepth = \"D2\"\n[no_such_table]\nx = 1\n".into(),
            ..Default::default()
        };
        let (channels, names, _) =
            channel_names(Some(&event(INFO_CHANNEL, other.encode().unwrap())));
        assert_eq!(channels.depth, "D2");
        assert_eq!(channels.rgb, Channels::default().rgb);
        assert!(matches!(names, ChannelNames::RecordedChannelsOnly { .. }));
        // No info (lcm-logger's log), or one that does not decode: the defaults.
        let (channels, names, _) = channel_names(Some(&event("SEMGEONAV_DEPTH", vec![1, 2])));
        assert_eq!(channels, Channels::default());
        assert!(matches!(names, ChannelNames::Defaults { .. }));
        let (_, names, got) = channel_names(Some(&event(INFO_CHANNEL, vec![1, 2])));
        assert!(matches!(names, ChannelNames::Defaults { .. }) && got.is_none());
    }

    #[test]
    fn json_messages_have_every_schema_property() {
        let m = Telemetry {
            candidates: vec![Candidate::default()],
            selected: 0,
            ..Default::default()
        };
        let check = |schema: &foxglove::Schema, value: Value| {
            let schema: Value = serde_json::from_slice(&schema.data).unwrap();
            let props = schema["properties"].as_object().unwrap();
            let obj = value.as_object().unwrap();
            let mut a: Vec<_> = props.keys().collect();
            let mut b: Vec<_> = obj.keys().collect();
            a.sort();
            b.sort();
            assert_eq!(a, b);
        };
        check(
            &telemetry_schema(),
            serde_json::to_value(telemetry_json(&m)).unwrap(),
        );
        check(
            &command_schema(),
            serde_json::to_value(command_json(&VelocityCommand::default())).unwrap(),
        );
    }

    #[test]
    fn the_part_file_is_beside_the_output() {
        assert_eq!(
            part_path(Path::new("/tmp/x/run.mcap")),
            Path::new("/tmp/x/run.mcap.part")
        );
    }
}
