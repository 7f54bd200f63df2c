//! `[semantic]` and `[semantic.topomap]`: where candidates come from (the model directory
//! or the simulator's oracle), how often, and the route to follow.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::ConfigError;

/// Where candidates come from (`semantic.source`, and `semgeonav-hil eval --candidates`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SourceKind {
    /// The learned policy of a model directory (`semantic.model_dir`, `eval --model`).
    #[default]
    Model,
    /// The simulator's goal-knowing oracle (only in `semgeonav-hil`).
    Oracle,
}

/// `semantic.route_root` by default: where `record-route` output is kept on the robot.
pub const DEFAULT_ROUTE_ROOT: &str = "/var/lib/semgeonav/routes";

/// `[semantic]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SemanticConfig {
    /// `model` or `oracle`.
    pub source: SourceKind,
    /// Model directory (`model.toml` + ONNX graphs); relative paths are taken from the
    /// configuration file's folder.
    pub model_dir: PathBuf,
    /// N candidates per cycle.
    pub samples: usize,
    /// Semantic cycles per second at most: the context queue is filled at this rate, which
    /// must match the frame rate the model was trained on (4 Hz for NoMaD data).
    pub rate_hz: f64,
    /// tract threads for the model.
    pub threads: usize,
    /// Seed of the diffusion noise.
    pub seed: u64,
    /// Niceness of the semantic thread (0-19): the geometric loop preempts the model.
    pub nice: i32,
    /// A route to follow (a directory of node images, `crate::route`) instead of the
    /// operator's goal image; empty: none. A relative path is taken from the configuration
    /// file's folder.
    pub route_dir: PathBuf,
    /// The route's destination node (-1: its last node).
    pub route_destination: i64,
    /// Where the routes the operator can pick live: a goal naming route `R` follows
    /// `route_root/R` (a plain directory name, nothing else). A relative path is taken from
    /// the configuration file's folder.
    pub route_root: PathBuf,
    /// `[semantic.topomap]`: localization on the route; its `arrive_threshold` also ends a
    /// goal-image run (the distance head below it declares the goal reached).
    pub topomap: semgeonav_core::semantic::topomap::TopoConfig,
}

impl SemanticConfig {
    /// The name of the route in `route_dir`: its folder's name (empty without one).
    pub fn route_name(&self) -> String {
        self.route_dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

impl Default for SemanticConfig {
    fn default() -> Self {
        Self {
            source: SourceKind::Model,
            model_dir: PathBuf::from("../../models/sim-nomad"),
            samples: 8,
            rate_hz: 4.0,
            threads: 1,
            seed: 0,
            nice: 10,
            route_dir: PathBuf::new(),
            route_destination: -1,
            route_root: PathBuf::from(DEFAULT_ROUTE_ROOT),
            topomap: semgeonav_core::semantic::topomap::TopoConfig::default(),
        }
    }
}

impl SemanticConfig {
    /// Checks the section.
    pub(super) fn validate(&self) -> Result<(), ConfigError> {
        if !(1..=64).contains(&self.samples) {
            return Err(ConfigError::invalid(
                "semantic.samples",
                format!("must be within 1 and 64, got {}", self.samples),
            ));
        }
        if !(0.1..=30.0).contains(&self.rate_hz) {
            return Err(ConfigError::invalid(
                "semantic.rate_hz",
                format!("must be within 0.1 and 30 Hz, got {}", self.rate_hz),
            ));
        }
        if !(1..=16).contains(&self.threads) {
            return Err(ConfigError::invalid(
                "semantic.threads",
                format!("must be within 1 and 16, got {}", self.threads),
            ));
        }
        if self.route_destination < -1 {
            return Err(ConfigError::invalid(
                "semantic.route_destination",
                format!(
                    "must be a node number or -1, got {}",
                    self.route_destination
                ),
            ));
        }
        self.topomap
            .validate("semantic.topomap")
            .map_err(ConfigError::from_core)?;
        if !(0..=19).contains(&self.nice) {
            return Err(ConfigError::invalid(
                "semantic.nice",
                format!("must be within 0 and 19, got {}", self.nice),
            ));
        }
        Ok(())
    }
}
