//! `model.toml`: what a model directory's ONNX graphs expect and how their outputs are read.
//!
//! ```toml
//! layout = "nomad3"              # nomad3 (encoder, noise_pred, distance) or split
//! image_size = [96, 96]          # width, height of every encoder input
//! context_size = 3               # P past frames plus the current one
//! context_spacing = 1            # keep every k-th camera frame in the context
//! trajectory_length = 8          # T waypoints per candidate
//! encoding_size = 256            # D, the context vector
//! waypoint_spacing_m = 0.05      # metres per unit of the decoded waypoints
//! [action_stats]
//! min = [-2.5, -4.0]
//! max = [5.0, 4.0]
//! [normalization]
//! mean = [0.485, 0.456, 0.406]
//! std = [0.229, 0.224, 0.225]
//! [diffusion]
//! train_steps = 10
//! beta_schedule = "squaredcos_cap_v2"
//! clip_sample = true
//! prediction = "epsilon"
//! variance = "fixed_small"
//! ```
//!
//! The defaults are NoMaD's deployment values (the waypoint spacing is upstream's
//! MAX_V / RATE = 0.2 / 4 m).

use serde::{Deserialize, Serialize};

use super::preprocess::{Normalization, Resize};
use super::sampler::ActionStats;
use super::schedule::{BetaSchedule, DdpmSchedule};
use crate::error::{ConfigError, Error};

/// Graph layout of a model directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Layout {
    /// Upstream NoMaD exports: `encoder.onnx`, `noise_pred.onnx`, `distance.onnx`.
    Nomad3,
    /// Per-frame encoder, goal fusion, transformer fusion, noise net, distance.
    Split,
}

/// What the noise network predicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Prediction {
    /// The added noise (NoMaD).
    Epsilon,
}

/// Posterior variance of the reverse step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variance {
    /// diffusers' `fixed_small`.
    FixedSmall,
}

/// The `[diffusion]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DiffusionConfig {
    /// Train (and inference) timesteps K.
    pub train_steps: usize,
    /// Beta schedule.
    pub beta_schedule: BetaSchedule,
    /// Clip the predicted x0 to [-1, 1].
    pub clip_sample: bool,
    /// Prediction type.
    pub prediction: Prediction,
    /// Variance type.
    pub variance: Variance,
}

impl Default for DiffusionConfig {
    fn default() -> Self {
        Self {
            train_steps: 10,
            beta_schedule: BetaSchedule::SquaredcosCapV2,
            clip_sample: true,
            prediction: Prediction::Epsilon,
            variance: Variance::FixedSmall,
        }
    }
}

/// A model directory's `model.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModelConfig {
    /// Graph layout.
    pub layout: Layout,
    /// Encoder input size (width, height).
    pub image_size: [usize; 2],
    /// Past frames P.
    pub context_size: usize,
    /// Camera frames between kept context frames.
    pub context_spacing: usize,
    /// Waypoints T.
    pub trajectory_length: usize,
    /// Context size D.
    pub encoding_size: usize,
    /// Metres per decoded waypoint unit.
    pub waypoint_spacing_m: f64,
    /// Unnormalization of the actions.
    pub action_stats: ActionStats,
    /// Image normalization.
    pub normalization: Normalization,
    /// How camera frames are resized (the model's training resize; default upstream's,
    /// Pillow's bicubic).
    pub resize: Resize,
    /// Diffusion settings.
    pub diffusion: DiffusionConfig,
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            layout: Layout::Nomad3,
            image_size: [96, 96],
            context_size: 3,
            context_spacing: 1,
            trajectory_length: 8,
            encoding_size: 256,
            waypoint_spacing_m: 0.05,
            action_stats: ActionStats::default(),
            normalization: Normalization::default(),
            resize: Resize::default(),
            diffusion: DiffusionConfig::default(),
        }
    }
}

impl ModelConfig {
    /// Parses and validates `model.toml` text.
    pub fn from_toml_str(text: &str) -> Result<Self, Error> {
        let cfg: Self = toml::from_str(text).map_err(Error::ConfigParse)?;
        cfg.validate()?;
        Ok(cfg)
    }

    /// Checks sizes, stats and normalization; names the offending key.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let [w, h] = self.image_size;
        if !(1..=4096).contains(&w) || !(1..=4096).contains(&h) {
            return Err(ConfigError::new(
                "image_size",
                "width and height must be 1-4096",
            ));
        }
        if self.context_size > 64 {
            return Err(ConfigError::new("context_size", "must be at most 64"));
        }
        if self.context_spacing == 0 {
            return Err(ConfigError::new("context_spacing", "must be at least 1"));
        }
        if !(1..=256).contains(&self.trajectory_length) {
            return Err(ConfigError::new("trajectory_length", "must be 1-256"));
        }
        if !(1..=65536).contains(&self.encoding_size) {
            return Err(ConfigError::new("encoding_size", "must be 1-65536"));
        }
        ConfigError::require_positive("model", &[("waypoint_spacing_m", self.waypoint_spacing_m)])
            .map_err(|e| ConfigError::new("waypoint_spacing_m", e.message))?;
        let s = &self.action_stats;
        for axis in 0..2 {
            if !(s.min[axis].is_finite() && s.max[axis].is_finite() && s.max[axis] > s.min[axis]) {
                return Err(ConfigError::new(
                    "action_stats",
                    "min and max must be finite with max > min on both axes",
                ));
            }
        }
        let n = &self.normalization;
        if n.mean.iter().any(|m| !m.is_finite()) {
            return Err(ConfigError::new("normalization.mean", "must be finite"));
        }
        if n.std.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(ConfigError::new(
                "normalization.std",
                "must be finite and positive",
            ));
        }
        self.schedule().map(|_| ())
    }

    /// The DDPM schedule of `[diffusion]`.
    pub fn schedule(&self) -> Result<DdpmSchedule, ConfigError> {
        DdpmSchedule::new(
            self.diffusion.beta_schedule,
            self.diffusion.train_steps,
            self.diffusion.clip_sample,
        )
    }

    /// Channels of the observation input: 3 (P + 1).
    pub fn obs_channels(&self) -> usize {
        3 * (self.context_size + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_nomad_and_round_trip() {
        let c = ModelConfig::default();
        c.validate().unwrap();
        assert_eq!(c.obs_channels(), 12);
        let text = toml::to_string(&c).unwrap();
        assert_eq!(ModelConfig::from_toml_str(&text).unwrap(), c);
        assert_eq!(ModelConfig::from_toml_str("").unwrap(), c);
        let split = ModelConfig::from_toml_str("layout = \"split\"\ncontext_size = 5\n").unwrap();
        assert_eq!((split.layout, split.context_size), (Layout::Split, 5));
    }

    #[test]
    fn bad_model_files_name_the_key() {
        for (text, key) in [
            ("image_size = [0, 96]\n", "image_size"),
            ("waypoint_spacing_m = -1.0\n", "waypoint_spacing_m"),
            (
                "[action_stats]\nmin = [1.0, 1.0]\nmax = [0.0, 2.0]\n",
                "action_stats",
            ),
            (
                "[normalization]\nmean = [0.0, 0.0, 0.0]\nstd = [0.2, 0.0, 0.2]\n",
                "normalization.std",
            ),
            ("[diffusion]\ntrain_steps = 0\n", "diffusion.train_steps"),
        ] {
            let e = ModelConfig::from_toml_str(text).unwrap_err();
            assert!(e.to_string().contains(key), "{text}: {e}");
        }
        assert!(ModelConfig::from_toml_str("layout = \"other\"\n").is_err());
        assert!(ModelConfig::from_toml_str("[diffusion]\nbeta_schedule = \"linear\"\n").is_err());
    }
}
