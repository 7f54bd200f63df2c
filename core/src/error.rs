//! Error types of the core library. Every fallible entry point returns [`Error`]; callers on
//! the robot turn any error into a stop command.

use thiserror::Error;

/// A configuration value that failed validation, naming its TOML key.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("invalid configuration `{key}`: {message}")]
pub struct ConfigError {
    /// Dotted TOML key, e.g. `ttc.tau_ttc_s`.
    pub key: String,
    /// What is wrong with it.
    pub message: String,
}

impl ConfigError {
    /// Builds an error for `key`.
    pub fn new(key: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            message: message.into(),
        }
    }

    /// Fails on the first `(name, value)` that is not finite and `>= 0`; the key is
    /// `section.name`.
    pub(crate) fn require_non_negative(section: &str, values: &[(&str, f64)]) -> Result<(), Self> {
        Self::require(section, values, |v| v >= 0.0, "finite and non-negative")
    }

    /// Fails on the first `(name, value)` that is not finite and `> 0`.
    pub(crate) fn require_positive(section: &str, values: &[(&str, f64)]) -> Result<(), Self> {
        Self::require(section, values, |v| v > 0.0, "finite and positive")
    }

    fn require(
        section: &str,
        values: &[(&str, f64)],
        ok: impl Fn(f64) -> bool,
        what: &str,
    ) -> Result<(), Self> {
        match values.iter().find(|(_, v)| !(v.is_finite() && ok(*v))) {
            Some((name, v)) => Err(Self::new(
                format!("{section}.{name}"),
                format!("must be {what}, got {v}"),
            )),
            None => Ok(()),
        }
    }
}

/// Errors of the core library.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A depth frame that cannot be used (size mismatch, bad intrinsics, bad time stamp).
    #[error("invalid depth frame: {0}")]
    InvalidFrame(String),
    /// Candidate trajectories that cannot be planned on (none, ragged, empty, non-finite).
    #[error("invalid candidates: {0}")]
    InvalidCandidates(String),
    /// An obstacle point that is not finite.
    #[error("invalid obstacle point {index}: ({x}, {y})")]
    InvalidObstacle {
        /// Index of the point in the input.
        index: usize,
        /// Its x coordinate.
        x: f64,
        /// Its y coordinate.
        y: f64,
    },
    /// The KD-tree over the obstacle points could not be built.
    #[error("obstacle index could not be built: {0}")]
    ObstacleIndex(String),
    /// A goal direction that is not finite.
    #[error("invalid goal direction ({0}, {1})")]
    InvalidGoalDirection(f64, f64),
    /// Configuration that failed validation.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// TOML that does not parse into the configuration schema.
    #[error("configuration does not parse")]
    ConfigParse(#[source] toml::de::Error),
    /// The configuration could not be written as TOML.
    #[error("configuration cannot be written as TOML")]
    ConfigPrint(#[source] toml::ser::Error),
}

/// `e` and its sources, joined by ": " (what anyhow's `{:#}` prints), for messages that
/// carry an error as text.
pub fn chain(e: &dyn std::error::Error) -> String {
    let mut text = e.to_string();
    let mut source = e.source();
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}
