//! Field logs: what a run leaves behind, for replay and for people.
//!
//! - [`file`]: the log file, in the LCM log file format (what `lcm-logger` writes,
//!   `lcm-logplayer` replays and Python's `lcm.EventLog` reads): the writer thread, rotation,
//!   the reader.
//! - [`naming`]: the file of each run (`bridge-YYYYMMDD-HHMMSS.lcmlog`, its UTC start) and
//!   the retention of `log.max_runs`.
//! - [`plot`]: the PNG plots of a replayed log (`semgeonav-bridge replay --plot DIR`).
//! - The channels of the bridge's own records: [`INFO_CHANNEL`], [`LOOP_CHANNEL`],
//!   [`LINK_CHANNEL`], [`SEMANTIC_CHANNEL`].
//!
//! The runtime's record of each run (`runtime::journal`) and the replay through the same loop
//! (`runtime::replay`) stay with the loops they record. May import [`crate::msgs`],
//! [`crate::config`], [`crate::image_codec`] and [`crate::process`].

pub mod file;
pub mod naming;
pub mod plot;

// The channels of a field log beside the LCM inputs and outputs it records.

/// Channel of the log's first message (`log_info_t`).
pub const INFO_CHANNEL: &str = "SEMGEONAV_LOG_INFO";
/// Channel of the geometric loop's steps (`loop_step_t`).
pub const LOOP_CHANNEL: &str = "SEMGEONAV_LOOP";
/// Channel of the requests written to the robot over DDS or ROS 2 (`link_request_t`).
pub const LINK_CHANNEL: &str = "SEMGEONAV_LINK";
/// Channel of what the semantic loop did with its candidate source (`semantic_op_t`).
pub const SEMANTIC_CHANNEL: &str = "SEMGEONAV_SEMANTIC";
