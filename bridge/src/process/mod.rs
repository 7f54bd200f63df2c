//! The process around the loops: time, threads and the operating system.
//!
//! - [`clock`]: the injected clock (system time on the robot, a manual clock in tests).
//! - [`sync`]: the one lock helper for state shared between the runtime's threads.
//! - [`realtime`]: real-time scheduling of the frame path (`[runtime] realtime_priority`).
//! - [`signals`]: the SIGINT / SIGTERM shutdown flag the binaries' loops watch.
//! - [`notify`]: systemd readiness and watchdog notifications.
//! - [`logging`]: the binaries' log set-up (no colour codes unless stderr is a terminal).
//!
//! Imports nothing else of the crate.

pub mod clock;
pub mod logging;
pub mod notify;
pub mod realtime;
pub mod signals;
pub mod sync;
