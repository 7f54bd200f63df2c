//! `[operator]`, `[safety]` (with `[safety.depth]` and `[safety.calibration]`) and
//! `[estop]`: who may start the robot, the deadlines and checks that stop it, and the
//! serial e-stop.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// Where the installed bridge and console look for the operator key.
pub const DEFAULT_KEY_FILE: &str = "/etc/semgeonav/operator.key";

/// `[operator]`: STARTs and goals are obeyed only when signed with this key
/// ([`crate::safety::auth`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OperatorConfig {
    /// The key file (64 hexadecimal digits; mode 0600 or 0640); a relative path is taken from
    /// the configuration file's folder.
    pub key_file: PathBuf,
    /// A signed message stamped further than this from the bridge's clock is refused,
    /// seconds.
    pub max_skew_s: f64,
}

impl Default for OperatorConfig {
    fn default() -> Self {
        Self {
            key_file: PathBuf::from(DEFAULT_KEY_FILE),
            max_skew_s: 5.0,
        }
    }
}

impl OperatorConfig {
    /// Checks the section.
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        let skew = self.max_skew_s;
        if !(skew > 0.0 && skew <= 300.0) {
            return Err(ConfigError::invalid(
                "operator.max_skew_s",
                format!("must be within (0, 300] s, got {skew}"),
            ));
        }
        if self.key_file.as_os_str().is_empty() {
            return Err(ConfigError::invalid(
                "operator.key_file",
                "must name the operator key file",
            ));
        }
        Ok(())
    }
}

/// `[safety]`: deadlines after which the robot is stopped.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyConfig {
    /// Depth older than this stops the robot, seconds.
    pub depth_timeout_s: f64,
    /// Candidates older than this stop the robot, seconds.
    pub candidates_timeout_s: f64,
    /// Robot state older than this stops the robot, seconds.
    pub state_timeout_s: f64,
    /// This many planner errors in a row latch a stop until the operator's START.
    pub planner_error_latch: u32,
    /// `[safety.depth]`: frames that do not show the world stop the robot.
    pub depth: semgeonav_core::geometry::DepthCheckConfig,
    /// `[safety.calibration]`: how far a frame's own intrinsics and mount may be from the
    /// configured camera (`[planner.camera]`) before the frame is refused.
    pub calibration: semgeonav_core::geometry::CalibrationTolerance,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        Self {
            depth_timeout_s: 0.2,
            candidates_timeout_s: 1.0,
            state_timeout_s: 0.5,
            planner_error_latch: 10,
            depth: semgeonav_core::geometry::DepthCheckConfig::default(),
            calibration: semgeonav_core::geometry::CalibrationTolerance::default(),
        }
    }
}

impl SafetyConfig {
    /// Checks the section and its subsections.
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        for (key, value) in [
            ("depth_timeout_s", self.depth_timeout_s),
            ("candidates_timeout_s", self.candidates_timeout_s),
            ("state_timeout_s", self.state_timeout_s),
        ] {
            if !(value > 0.0 && value <= 10.0) {
                return Err(ConfigError::invalid(
                    &format!("safety.{key}"),
                    format!("must be within (0, 10] s, got {value}"),
                ));
            }
        }
        self.depth
            .validate("safety.depth")
            .map_err(ConfigError::from_core)?;
        self.calibration
            .validate("safety.calibration")
            .map_err(ConfigError::from_core)?;
        if !(1..=1000).contains(&self.planner_error_latch) {
            return Err(ConfigError::invalid(
                "safety.planner_error_latch",
                format!(
                    "must be within 1 and 1000, got {}",
                    self.planner_error_latch
                ),
            ));
        }
        Ok(())
    }
}

/// Checks `[estop]` (the section's type is the e-stop's own,
/// [`crate::transport::estop::EstopConfig`]).
pub(super) fn validate_estop(e: &crate::transport::estop::EstopConfig) -> Result<(), ConfigError> {
    if e.enabled && e.device.is_empty() {
        return Err(ConfigError::invalid(
            "estop.device",
            "must name the serial port",
        ));
    }
    if !(1200..=4_000_000).contains(&e.baud) {
        return Err(ConfigError::invalid(
            "estop.baud",
            format!("must be within 1200 and 4000000, got {}", e.baud),
        ));
    }
    if !(0.05..=2.0).contains(&e.heartbeat_timeout_s) {
        return Err(ConfigError::invalid(
            "estop.heartbeat_timeout_s",
            format!("must be within 0.05 and 2 s, got {}", e.heartbeat_timeout_s),
        ));
    }
    if !(0.05..=10.0).contains(&e.reopen_s) {
        return Err(ConfigError::invalid(
            "estop.reopen_s",
            format!("must be within 0.05 and 10 s, got {}", e.reopen_s),
        ));
    }
    Ok(())
}
