//! Configuration of the whole geometric module, loadable from TOML.
//!
//! Every section has documented defaults (see each module's table); a missing key takes its
//! default, an unknown key is an error, and [`Config::validate`] names the offending key.
//!
//! ```toml
//! mode = "full"            # full | gradient | ttc | apf | raw
//! [camera.intrinsics]      # geometry::frame::Intrinsics
//! [camera.mount]           # geometry::frame::CameraMount
//! [backprojection]         # geometry::backproject
//! [memory]                 # geometry::memory
//! [ttc]                    # geometry::ttc
//! [reshape]                # planner::reshape
//! [cost.collision]         # planner::cost (and [cost.smoothness], [cost.deviation],
//! [cost.footprint]         #   [cost.progress], [cost.clearance])
//! [optimizer]              # planner::optimizer
//! [smoothing]              # planner::smoothing
//! [control]                # control
//! [apf]                    # planner::apf
//! ```
//!
//! # Modes (the paper's ablations and baselines)
//! | mode | TTC reshaping | gradient refinement | smoothing + increment limits | geometry |
//! |---|---|---|---|---|
//! | `full` | yes | yes | yes | SemGeoNav |
//! | `gradient` | no | yes | no | Gradient-Only |
//! | `ttc` | yes | no | yes | TTC-Only (selection by C without refinement) |
//! | `apf` | no | no | no | APF path toward the first candidate's end point |
//! | `raw` | no | no | no | none: NoMaD's first candidate, PD control only |

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::control::ControlConfig;
use crate::error::{ConfigError, Error};
use crate::geometry::{BackProjectionConfig, CameraMount, Intrinsics, MemoryConfig, TtcConfig};
use crate::planner::apf::ApfConfig;
use crate::planner::cost::CostConfig;
use crate::planner::optimizer::OptimizerConfig;
use crate::planner::reshape::ReshapeConfig;
use crate::planner::smoothing::SmoothingConfig;

/// Planner mode: the full method, its ablations and the baselines.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// SemGeoNav: TTC reshaping, refinement, selection, smoothing.
    #[default]
    Full,
    /// Gradient-Only: refinement and selection, no TTC, no smoothing.
    Gradient,
    /// TTC-Only: TTC reshaping, selection and smoothing, no refinement.
    Ttc,
    /// APF-Only: an artificial potential field planner instead of the geometric module.
    Apf,
    /// NoMaD: the first candidate's waypoint, no geometry.
    Raw,
}

impl Mode {
    /// Every mode, in the order of the paper's tables.
    pub const ALL: [Mode; 5] = [Mode::Full, Mode::Gradient, Mode::Ttc, Mode::Apf, Mode::Raw];

    /// Whether TTC reshaping and emergency handling apply.
    pub fn uses_ttc(self) -> bool {
        matches!(self, Mode::Full | Mode::Ttc)
    }

    /// Whether candidates are refined by the optimizer.
    pub fn uses_refinement(self) -> bool {
        matches!(self, Mode::Full | Mode::Gradient)
    }

    /// Whether temporal smoothing and increment limits apply.
    pub fn uses_smoothing(self) -> bool {
        matches!(self, Mode::Full | Mode::Ttc)
    }

    /// The configuration name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Full => "full",
            Mode::Gradient => "gradient",
            Mode::Ttc => "ttc",
            Mode::Apf => "apf",
            Mode::Raw => "raw",
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Mode {
    type Err = ConfigError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Mode::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                ConfigError::new(
                    "mode",
                    format!("unknown mode `{s}`; expected full, gradient, ttc, apf or raw"),
                )
            })
    }
}

/// The depth camera: intrinsics and mount (used by tools that build frames).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Pinhole intrinsics and image size.
    pub intrinsics: Intrinsics,
    /// Mount on the robot.
    pub mount: CameraMount,
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// Planner mode.
    pub mode: Mode,
    /// Depth camera.
    pub camera: CameraConfig,
    /// Back-projection and reduction.
    pub backprojection: BackProjectionConfig,
    /// Short-term obstacle memory.
    pub memory: MemoryConfig,
    /// TTC estimator.
    pub ttc: TtcConfig,
    /// TTC reshaping.
    pub reshape: ReshapeConfig,
    /// Cost terms.
    pub cost: CostConfig,
    /// Optimizer.
    pub optimizer: OptimizerConfig,
    /// Temporal smoothing and increment limits.
    pub smoothing: SmoothingConfig,
    /// Waypoint controller.
    pub control: ControlConfig,
    /// APF baseline.
    pub apf: ApfConfig,
}

impl Config {
    /// Parses TOML (missing keys take their defaults) and validates the result.
    pub fn from_toml_str(s: &str) -> Result<Self, Error> {
        let cfg: Config = toml::from_str(s).map_err(Error::ConfigParse)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Serializes to TOML (every key, with its current value).
    pub fn to_toml_string(&self) -> Result<String, Error> {
        toml::to_string(self).map_err(Error::ConfigPrint)
    }

    /// Checks every section; the error names the first offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.camera.intrinsics.validate("camera.intrinsics")?;
        self.camera.mount.validate("camera.mount")?;
        self.backprojection.validate()?;
        self.memory.validate()?;
        self.ttc.validate()?;
        self.reshape.validate()?;
        self.cost.validate()?;
        self.optimizer.validate()?;
        self.smoothing.validate()?;
        self.control.validate()?;
        self.apf.validate()
    }

    /// The same configuration in another mode.
    pub fn with_mode(mut self, mode: Mode) -> Self {
        self.mode = mode;
        self
    }
}

/// Deserializes a fixed-length array of numbers, refusing any other length (serde's own
/// array impl stops reading after `N` and leaves the rest unread, so `[0.1, 0.5, 0.9]` would
/// become `[0.1, 0.5]` without a word). Use as `#[serde(deserialize_with =
/// "crate::config::exact_array")]`.
///
/// # Errors
/// The deserializer's invalid-length error ("invalid length 3, expected exactly 2 numbers"),
/// which the TOML parser reports with the key and line.
pub fn exact_array<'de, D, const N: usize>(d: D) -> Result<[f64; N], D::Error>
where
    D: serde::Deserializer<'de>,
{
    use serde::Deserialize;
    use serde::de::Error;
    let v = Vec::<f64>::deserialize(d)?;
    <[f64; N]>::try_from(v.as_slice())
        .map_err(|_| D::Error::invalid_length(v.len(), &format!("exactly {N} numbers").as_str()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip_through_toml() {
        let cfg = Config::default();
        cfg.validate().unwrap();
        let text = cfg.to_toml_string().unwrap();
        assert_eq!(Config::from_toml_str(&text).unwrap(), cfg);
        assert_eq!(Config::from_toml_str("").unwrap(), cfg);
    }

    #[test]
    fn partial_toml_overrides_only_its_keys() {
        let cfg = Config::from_toml_str(
            "mode = \"gradient\"\n[cost.collision]\nweight = 10.0\n[ttc]\ntau_ttc_s = 2.0\n",
        )
        .unwrap();
        assert_eq!(cfg.mode, Mode::Gradient);
        assert_eq!(cfg.cost.collision.weight, 10.0);
        assert_eq!(cfg.cost.collision.d_s_m, 0.25);
        assert_eq!(cfg.ttc.tau_ttc_s, 2.0);
        assert_eq!(cfg.ttc.d_safe_m, 0.5);
    }

    #[test]
    fn bad_values_and_unknown_keys_are_named() {
        let err = Config::from_toml_str("[ttc]\ntau_ttc_s = -1.0\n").unwrap_err();
        assert!(crate::error::chain(&err).contains("ttc.tau_ttc_s"), "{err}");
        let err = Config::from_toml_str("[control]\nmax_v_mps = 1.0\n").unwrap_err();
        assert!(
            crate::error::chain(&err).contains("control.max_v_mps"),
            "{err}"
        );
        let err = Config::from_toml_str("[ttc]\ntau = 1.0\n").unwrap_err();
        assert!(crate::error::chain(&err).contains("tau"), "{err}");
        let err = Config::from_toml_str("mode = \"fast\"\n").unwrap_err();
        assert!(crate::error::chain(&err).contains("fast"), "{err}");
        let err = Config::from_toml_str("[cost.smoothness]\nweight = nan\n").unwrap_err();
        assert!(
            crate::error::chain(&err).contains("cost.smoothness.weight"),
            "{err}"
        );
    }

    #[test]
    fn modes_parse_and_switch_components() {
        for m in Mode::ALL {
            assert_eq!(m.name().parse::<Mode>().unwrap(), m);
        }
        assert!(Mode::Full.uses_ttc() && Mode::Full.uses_refinement());
        assert!(!Mode::Gradient.uses_ttc() && !Mode::Gradient.uses_smoothing());
        assert!(!Mode::Ttc.uses_refinement() && Mode::Ttc.uses_smoothing());
        assert!("fast".parse::<Mode>().is_err());
    }
}
