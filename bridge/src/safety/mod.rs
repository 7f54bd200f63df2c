//! Safety: what stops the robot, and who may make it move.
//!
//! - [`monitor`]: the safety monitor: deadlines on every input, the operator's start / stop /
//!   e-stop, the latches, and the stop-reason bits ([`monitor::reason`]).
//! - [`auth`]: the operator key and the signatures START and goals need (anyone may stop).
//! - [`robot_health`]: robot health from the Go2's `rt/lowstate` (battery, motors) and its
//!   thresholds.
//!
//! Pure logic, tested without threads or sockets. May import [`crate::config`],
//! [`crate::msgs`] and the Go2's state type from [`crate::transport::go2`]; never the runtime.

pub mod auth;
pub mod monitor;
pub mod robot_health;
