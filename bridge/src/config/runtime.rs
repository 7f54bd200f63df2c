//! `[runtime]`: the command and telemetry rates, the operator's START, the exit stops and
//! the real-time priority of the frame path.

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// `[runtime]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RuntimeConfig {
    /// Velocity commands are re-sent at this rate while running, Hz (20-50).
    pub command_hz: f64,
    /// Telemetry rate, Hz (telemetry also goes out on every stop change).
    pub telemetry_hz: f64,
    /// Wait for the operator's START before the first motion (false: start at once).
    pub require_start: bool,
    /// Explicit stop commands sent on exit.
    pub exit_stop_repeats: u32,
    /// `SCHED_FIFO` priority of the frame path's threads (1-89; 0: normal priority), see
    /// [`crate::process::realtime`].
    pub realtime_priority: u8,
}

impl Default for RuntimeConfig {
    fn default() -> Self {
        Self {
            command_hz: 30.0,
            telemetry_hz: 10.0,
            require_start: true,
            exit_stop_repeats: 5,
            realtime_priority: 0,
        }
    }
}

impl RuntimeConfig {
    /// Checks the section.
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        if !(20.0..=50.0).contains(&self.command_hz) {
            return Err(ConfigError::invalid(
                "runtime.command_hz",
                format!("must be within 20 and 50 Hz, got {}", self.command_hz),
            ));
        }
        if !(0.1..=100.0).contains(&self.telemetry_hz) {
            return Err(ConfigError::invalid(
                "runtime.telemetry_hz",
                format!("must be within 0.1 and 100 Hz, got {}", self.telemetry_hz),
            ));
        }
        // The exit stops go out 5 ms apart: at most half a second, then the process exits.
        if !(1..=100).contains(&self.exit_stop_repeats) {
            return Err(ConfigError::invalid(
                "runtime.exit_stop_repeats",
                format!("must be within 1 and 100, got {}", self.exit_stop_repeats),
            ));
        }
        if self.realtime_priority > crate::process::realtime::MAX_PRIORITY {
            return Err(ConfigError::invalid(
                "runtime.realtime_priority",
                format!(
                    "must be within 0 (normal priority) and {}, got {}",
                    crate::process::realtime::MAX_PRIORITY,
                    self.realtime_priority
                ),
            ));
        }
        Ok(())
    }
}
