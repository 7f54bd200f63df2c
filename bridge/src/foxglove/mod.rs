//! Foxglove: a run in Foxglove's well-known schemas, after the fact and live.
//!
//! - [`mcap`]: a field log as an MCAP file (`semgeonav-bridge export --mcap`): the topics,
//!   the LCM -> Foxglove conversions and the JSON schemas of the plottable messages.
//! - [`live`]: the same topics on a Foxglove WebSocket server while the bridge runs
//!   (`[foxglove]`), built from [`mcap`]'s conversions.
//!
//! May import [`crate::msgs`], [`crate::fieldlog`], [`crate::config`], [`crate::convert`],
//! [`crate::process`] and the stop-reason names of [`crate::safety`]; the runtime holds a
//! [`live::LiveView`], never the other way round.

pub mod live;
pub mod mcap;
