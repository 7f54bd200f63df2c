//! The bridge's configuration: one TOML file, every key documented in
//! `bridge/config/default.toml` and `docs/configuration.md`, validated on load with messages
//! that name the key. A missing key takes its default; an unknown key is an error.
//!
//! | section | what | module |
//! |---|---|---|
//! | `[lcm]`, `[lcm.channels]`, `[lcm.limits]` | provider URL, channel names, largest payload per input stream | [`lcm`] |
//! | `[operator]` | the operator key that START and goals must be signed with | [`safety`] |
//! | `[runtime]` | command and telemetry rates, operator start, exit stops, real-time priority | [`runtime`] |
//! | `[safety]`, `[safety.depth]`, `[safety.calibration]` | stream deadlines, the planner-error latch, the blind-camera and calibration checks | [`safety`] |
//! | `[semantic]`, `[semantic.topomap]` | candidate source (model directory, samples, rate, threads, seed), routes | [`semantic`] |
//! | `[estop]` | serial e-stop ([`crate::transport::estop`]) | [`safety`] |
//! | `[robot]`, `[robot.go2]`, `[robot.health]`, `[robot.rc_command]` | the robot link and its settings | [`robot`] |
//! | `[inputs]` | where each sensor stream comes from: `lcm`, `ros2` or `go2` | [`inputs`] |
//! | `[ros2]` | ROS 2 domain, networks, topics and QoS ([`crate::transport::ros2`]) | [`inputs`] |
//! | `[log]` | the field log ([`crate::fieldlog`]) | [`field_log`] |
//! | `[foxglove]` | the live Foxglove server ([`crate::foxglove::live`]) | [`field_log`] |
//! | `[planner]` | the geometric module: `semgeonav_core::Config` (mode, TTC, cost terms, ...) | `semgeonav_core::config` |
//!
//! [`error`] holds [`ConfigError`]. Each section module has the section's types and its own
//! checks; [`BridgeConfig::validate`] runs them in the file's order and then the checks
//! between sections. May import the section types and checks of [`crate::transport`]
//! (the e-stop's section, ROS 2 names and QoS), [`crate::process::realtime`]'s limit,
//! [`crate::convert`]'s size limit and `semgeonav_core`'s configuration; the subsystems
//! import it, never the other way round.

use std::path::Path;

use serde::{Deserialize, Serialize};

pub mod error;
pub mod field_log;
pub mod inputs;
pub mod lcm;
pub mod robot;
pub mod runtime;
pub mod safety;
pub mod semantic;

#[cfg(test)]
mod tests;

pub use error::ConfigError;
pub use field_log::{FoxgloveConfig, LogConfig};
pub use inputs::{InputSource, InputsConfig, Ros2Config};
pub use lcm::{Channels, DEFAULT_IMAGE_SIDE, LcmConfig, Limits, MAX_CHANNEL_LEN};
pub use robot::{Go2LinkConfig, HealthConfig, LinkKind, RcCommandConfig, RobotConfig};
pub use runtime::RuntimeConfig;
pub use safety::{DEFAULT_KEY_FILE, OperatorConfig, SafetyConfig};
pub use semantic::{DEFAULT_ROUTE_ROOT, SemanticConfig, SourceKind};

/// The whole file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BridgeConfig {
    /// LCM provider and channels.
    pub lcm: LcmConfig,
    /// The operator key.
    pub operator: OperatorConfig,
    /// Loop rates.
    pub runtime: RuntimeConfig,
    /// Safety monitor.
    pub safety: SafetyConfig,
    /// Semantic module.
    pub semantic: SemanticConfig,
    /// Serial e-stop.
    pub estop: crate::transport::estop::EstopConfig,
    /// The robot's command link.
    pub robot: RobotConfig,
    /// Where each sensor stream comes from.
    pub inputs: InputsConfig,
    /// ROS 2 topics, for streams and links that use them.
    pub ros2: Ros2Config,
    /// The field log.
    pub log: LogConfig,
    /// The live Foxglove WebSocket server.
    pub foxglove: FoxgloveConfig,
    /// Geometric module.
    pub planner: semgeonav_core::Config,
}

impl BridgeConfig {
    /// The safety checks this configuration switches off, each said as what it leaves the
    /// robot open to (empty: every check on). `check-config` and `run` print them.
    pub fn safety_warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if !self.safety.depth.enabled {
            w.push(
                "safety.depth.enabled = false: the depth check is off; a covered, dead or \
                 stuck depth camera reads as open space and the robot drives blind"
                    .to_owned(),
            );
        }
        w
    }

    /// Where stop commands go when the file at `path` does not load: its `[lcm]` and
    /// `[robot]` sections where each parses and validates on its own, the defaults
    /// otherwise. The bridge sends its start-up stops there before it exits.
    pub fn for_stops(path: &Path) -> Self {
        let mut cfg = Self::default();
        let Some(table) = std::fs::read_to_string(path)
            .ok()
            .and_then(|text| text.parse::<toml::Table>().ok())
        else {
            return cfg;
        };
        let valid_lcm = |lcm: LcmConfig| {
            let candidate = Self {
                lcm,
                ..Self::default()
            };
            candidate.validate().is_ok().then_some(candidate.lcm)
        };
        let lcm_table = table.get("lcm");
        if let Some(lcm) = lcm_table
            .and_then(|v| v.clone().try_into::<LcmConfig>().ok())
            .and_then(valid_lcm)
        {
            cfg.lcm = lcm;
        } else if let Some(lcm_table) = lcm_table {
            // Another key of the section is bad (the limits, say): the URL and the channels
            // still count where each parses and validates.
            if let Some(url) = lcm_table.get("url").and_then(|v| v.as_str()).and_then(|u| {
                valid_lcm(LcmConfig {
                    url: u.to_owned(),
                    ..LcmConfig::default()
                })
            }) {
                cfg.lcm.url = url.url;
            }
            if let Some(lcm) = lcm_table
                .get("channels")
                .and_then(|v| v.clone().try_into::<Channels>().ok())
                .and_then(|channels| {
                    valid_lcm(LcmConfig {
                        url: cfg.lcm.url.clone(),
                        channels,
                        ..LcmConfig::default()
                    })
                })
            {
                cfg.lcm.channels = lcm.channels;
            }
        }
        if let Some(robot) = table
            .get("robot")
            .and_then(|v| v.clone().try_into::<RobotConfig>().ok())
        {
            let candidate = Self {
                lcm: cfg.lcm.clone(),
                robot,
                ..Self::default()
            };
            if candidate.validate().is_ok() {
                cfg.robot = candidate.robot;
            }
        }
        cfg
    }

    /// Parses and validates TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self, ConfigError> {
        let cfg: Self = toml::from_str(text).map_err(ConfigError::Parse)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Reads, parses and validates `path`; a relative `semantic.model_dir` or
    /// `operator.key_file` is resolved against the file's folder.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_owned(),
            source,
        })?;
        let mut cfg = Self::from_toml_str(&text)?;
        if cfg.semantic.model_dir.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            cfg.semantic.model_dir = base.join(&cfg.semantic.model_dir);
        }
        if !cfg.semantic.route_dir.as_os_str().is_empty() && cfg.semantic.route_dir.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            cfg.semantic.route_dir = base.join(&cfg.semantic.route_dir);
        }
        if cfg.semantic.route_root.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            cfg.semantic.route_root = base.join(&cfg.semantic.route_root);
        }
        for p in [&mut cfg.log.dir, &mut cfg.log.file] {
            if !p.as_os_str().is_empty() && p.is_relative() {
                *p = path.parent().unwrap_or(Path::new(".")).join(&*p);
            }
        }
        if cfg.operator.key_file.is_relative() {
            let base = path.parent().unwrap_or(Path::new("."));
            cfg.operator.key_file = base.join(&cfg.operator.key_file);
        }
        Ok(cfg)
    }

    /// Checks every value, section by section in the file's order, then what one section
    /// asks of another; the error names the first offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.lcm.validate(&self.robot.rc_command.channel)?;
        self.operator.validate()?;
        self.runtime.validate()?;
        self.safety.validate()?;
        self.semantic.validate()?;
        safety::validate_estop(&self.estop)?;
        self.robot.validate()?;
        self.inputs.validate()?;
        if self.inputs.state == InputSource::Ros2 && self.robot.link == LinkKind::Go2 {
            return Err(ConfigError::invalid(
                "inputs.state",
                "with robot.link = \"go2\" the Go2's SportModeState is the odometry: a second \
                 source from ROS 2 would interleave two poses (use state = \"lcm\" or another \
                 link)",
            ));
        }
        self.ros2.validate()?;
        self.log.validate()?;
        self.foxglove.validate()?;
        self.planner.validate().map_err(|e| ConfigError::Invalid {
            key: format!("planner.{}", e.key),
            message: e.message,
        })
    }
}
