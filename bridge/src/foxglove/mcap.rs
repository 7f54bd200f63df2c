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
//! The topics, their schemas and the conversions are [`crate::foxglove::topics`]'. The
//! log's `log_info_t` becomes the MCAP metadata record [`topics::METADATA_NAME`]. The field log's
//! loop steps and the other inputs (goals, operator commands) are not exported: they are
//! counted in [`ExportSummary::ignored`].
//!
//! The MCAP is chunked and zstd-compressed (depth frames compress well) and is written to
//! `OUT.part` first, then renamed: a failed export leaves no partial file behind.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::config::{BridgeConfig, Channels};
use crate::fieldlog::INFO_CHANNEL;
use crate::fieldlog::file::{Event, EventLogError, LogFiles, rotated_path};
use crate::foxglove::topics::{self, EncodeError, Kind, TopicSink};
use crate::msgs::{LcmMessage, LogInfo};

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
    #[error(transparent)]
    Encode(#[from] EncodeError),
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
        let kinds = topics::kinds(&channels);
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
            name: topics::METADATA_NAME.to_owned(),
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
        if let Some(why) = topics::convert(self, kind, &e.data, topics::utime_ns(e.utime))? {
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
    type Error = ExportError;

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

#[cfg(test)]
mod tests {
    use super::*;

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
    fn the_part_file_is_beside_the_output() {
        assert_eq!(
            part_path(Path::new("/tmp/x/run.mcap")),
            Path::new("/tmp/x/run.mcap.part")
        );
    }
}
