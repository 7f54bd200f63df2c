//! Logging for the binaries: `tracing` to stderr, filtered by `RUST_LOG` (default level
//! given by the binary).
//!
//! Colour codes only when stderr is a terminal; under systemd (`$JOURNAL_STREAM` set) no time
//! stamps either, since journald adds its own. A binary's fatal error is printed once, as one
//! `error:` line on stderr, by the binary itself, not through this log.

use std::io::IsTerminal;

use tracing_subscriber::EnvFilter;

/// Installs the subscriber. Does nothing when one is already installed.
pub fn init(default_level: &str) {
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(default_level));
    let terminal = std::io::stderr().is_terminal();
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(terminal);
    let _ = if std::env::var_os("JOURNAL_STREAM").is_some() {
        builder.without_time().try_init()
    } else {
        builder.try_init()
    };
}
