//! Model directories on disk and the learned policy as a closed-loop candidate source.
//!
//! [`load_model_dir`] reads `model.toml` and the graphs of its layout (the core runtime does
//! no file I/O). [`ModelSource`] implements [`CandidateSource`]: it preprocesses each RGB
//! frame and the goal image, keeps the context queue, computes the context, and samples N
//! candidates with seeded noise.

use std::path::Path;

use anyhow::{Context, Result, bail};
use semgeonav_core::planner::Trajectory;
use semgeonav_core::semantic::SemanticError;
use semgeonav_core::semantic::preprocess::{ContextQueue, preprocess};
use semgeonav_core::semantic::runtime::NomadModel;
use semgeonav_core::semantic::sampler::SeededNoise;

use crate::candidates::{CandidateSource, Observation};
use crate::render::RgbImage;

/// Loads the model directory `dir` for `samples` candidates per cycle.
pub fn load_model_dir(dir: &Path, samples: usize) -> Result<NomadModel> {
    if !dir.is_dir() {
        bail!("model directory {} does not exist", dir.display());
    }
    let toml_path = dir.join("model.toml");
    let text = std::fs::read_to_string(&toml_path)
        .with_context(|| format!("cannot read {}", toml_path.display()))?;
    let model = NomadModel::load(
        &text,
        |name| {
            std::fs::read(dir.join(name)).map_err(|e| {
                SemanticError::Model(format!("cannot read {}: {e}", dir.join(name).display()))
            })
        },
        samples,
    )
    .with_context(|| format!("model {}", dir.display()))?;
    Ok(model)
}

/// Preprocesses an RGB image for `model`.
pub fn model_input(model: &NomadModel, img: &RgbImage) -> Result<Vec<f32>> {
    let cfg = model.config();
    Ok(preprocess(
        &img.data,
        img.width as usize,
        img.height as usize,
        cfg.image_size[0],
        cfg.image_size[1],
        &cfg.normalization,
    )?)
}

/// The learned policy in the closed loop.
pub struct ModelSource {
    model: NomadModel,
    queue: ContextQueue,
    goal: Option<Vec<f32>>,
    noise: SeededNoise,
    distance: Option<f64>,
}

impl ModelSource {
    /// Wraps a loaded model.
    pub fn new(model: NomadModel) -> Self {
        let cfg = model.config();
        let queue = ContextQueue::new(cfg.context_size, cfg.context_spacing);
        Self {
            model,
            queue,
            goal: None,
            noise: SeededNoise::new(0),
            distance: None,
        }
    }
}

impl CandidateSource for ModelSource {
    fn name(&self) -> &str {
        "model"
    }

    fn needs_rgb(&self) -> bool {
        true
    }

    fn reset(&mut self, seed: u64) {
        self.queue.clear();
        self.goal = None;
        self.distance = None;
        self.noise = SeededNoise::new(seed ^ 0x006d_0de1);
    }

    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>> {
        let rgb = obs.rgb.context("the model source needs RGB frames")?;
        if self.goal.is_none() {
            let g = obs
                .goal_image
                .context("the model source needs the goal image")?;
            self.goal = Some(model_input(&self.model, g)?);
        }
        let frame = model_input(&self.model, rgb)?;
        // Until the queue is full, the first frame stands in for the missing past.
        while !self.queue.is_full() {
            self.queue.push(frame.clone());
        }
        self.queue.push(frame);
        let stacked = self.queue.stacked().context("context queue not full")?;
        let goal = self.goal.as_deref().unwrap_or_default();
        let ctx = self.model.context(&stacked, goal)?;
        self.distance = Some(f64::from(self.model.distance(&ctx)?));
        Ok(self.model.candidates(&ctx, &mut self.noise)?)
    }

    fn goal_distance(&self) -> Option<f64> {
        self.distance
    }
}
