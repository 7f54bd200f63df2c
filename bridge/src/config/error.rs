//! The error of a configuration that does not load: the file, its TOML, or a value, with
//! the dotted key of the value.

use std::path::PathBuf;

use thiserror::Error;

/// A configuration that failed to load, naming the offending key where there is one.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read configuration {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why (shown by `{:#}` chains as the cause).
        source: std::io::Error,
    },
    /// Not TOML, a wrong type, or an unknown key (the message names it).
    #[error("invalid configuration")]
    Parse(#[source] toml::de::Error),
    /// A value out of range.
    #[error("invalid configuration `{key}`: {message}")]
    Invalid {
        /// Dotted key, e.g. `safety.depth_timeout_s`.
        key: String,
        /// What is wrong.
        message: String,
    },
}

impl ConfigError {
    pub(crate) fn invalid(key: &str, message: impl Into<String>) -> Self {
        Self::Invalid {
            key: key.to_owned(),
            message: message.into(),
        }
    }

    /// A check of `semgeonav-core`'s, whose key is already the full dotted key.
    pub(crate) fn from_core(e: semgeonav_core::ConfigError) -> Self {
        Self::Invalid {
            key: e.key,
            message: e.message,
        }
    }
}
