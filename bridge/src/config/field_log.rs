//! `[log]` and `[foxglove]`: the field log and the live Foxglove server. The log's file
//! names and retention are the field log's own ([`crate::fieldlog::naming`]).

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::ConfigError;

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
    /// Bytes one run may write, all its files together, MiB; past it the log stops for the
    /// run, counted and said (0: no limit).
    pub max_run_mb: u64,
    /// Free space the log leaves on its disk, MiB: a record that would leave less stops the
    /// log for the run, counted and said (0: not checked).
    pub min_free_mb: u64,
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
            max_run_mb: 0,
            min_free_mb: 512,
        }
    }
}

impl LogConfig {
    /// Checks the section.
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        if self.enabled && self.file.as_os_str().is_empty() && self.dir.as_os_str().is_empty() {
            return Err(ConfigError::invalid(
                "log.dir",
                "must name a folder (or log.file a file)",
            ));
        }
        if !(1..=1 << 20).contains(&self.max_file_mb) {
            return Err(ConfigError::invalid(
                "log.max_file_mb",
                format!("must be within 1 and 1048576 MiB, got {}", self.max_file_mb),
            ));
        }
        if !(1..=4096).contains(&self.queue_mb) {
            return Err(ConfigError::invalid(
                "log.queue_mb",
                format!("must be within 1 and 4096 MiB, got {}", self.queue_mb),
            ));
        }
        if self.min_free_mb > 1 << 20 {
            return Err(ConfigError::invalid(
                "log.min_free_mb",
                format!("must be within 0 and 1048576 MiB, got {}", self.min_free_mb),
            ));
        }
        if self.max_run_mb > 1 << 30 {
            return Err(ConfigError::invalid(
                "log.max_run_mb",
                format!(
                    "must be within 0 and 1073741824 MiB, got {}",
                    self.max_run_mb
                ),
            ));
        }
        if !(self.flush_s > 0.0 && self.flush_s <= 60.0) {
            return Err(ConfigError::invalid(
                "log.flush_s",
                format!("must be within (0, 60] s, got {}", self.flush_s),
            ));
        }
        Ok(())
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

impl FoxgloveConfig {
    /// Checks the section.
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        if self.host.parse::<std::net::IpAddr>().is_err() {
            return Err(ConfigError::invalid(
                "foxglove.host",
                format!(
                    "must be an IP address (127.0.0.1: this computer only), got {:?}",
                    self.host
                ),
            ));
        }
        if !(self.image_hz >= 0.0 && self.image_hz <= 1000.0) {
            return Err(ConfigError::invalid(
                "foxglove.image_hz",
                format!(
                    "must be within 0 (every frame) and 1000 Hz, got {}",
                    self.image_hz
                ),
            ));
        }
        if !(1..=65_536).contains(&self.queue) {
            return Err(ConfigError::invalid(
                "foxglove.queue",
                format!("must be within 1 and 65536 messages, got {}", self.queue),
            ));
        }
        Ok(())
    }
}
