//! Foxglove: a run in Foxglove's well-known schemas, after the fact and live.
//!
//! - [`topics`]: the topics, which LCM channel feeds which, the LCM -> Foxglove conversions
//!   and the JSON schemas of the plottable messages (from the `.lcm` types), written through
//!   a `TopicSink`.
//! - [`mcap`]: a field log as an MCAP file (`semgeonav-bridge export --mcap`).
//! - [`live`]: the same topics on a Foxglove WebSocket server while the bridge runs
//!   (`[foxglove]`).
//!
//! [`mcap`] and [`live`] import [`topics`], never each other.
//!
//! May import [`crate::msgs`], [`crate::fieldlog`], [`crate::config`], [`crate::convert`],
//! [`crate::process`] and the stop-reason names of [`crate::safety`]; the runtime holds a
//! [`live::LiveView`], never the other way round.

pub mod live;
pub mod mcap;
pub mod topics;
