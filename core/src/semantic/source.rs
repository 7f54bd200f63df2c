//! Sources of semantic candidates: what the semantic loop runs every cycle.
//!
//! [`CandidateSource`] is the interface between the loops and a semantic module: given the
//! [`Observation`] of one cycle it returns N candidate trajectories of M waypoints in the
//! robot frame at the observation's pose (metres, x forward, y left). An observation holds
//! only what a robot has: its odometry pose, the current RGB frame and the goal image. A
//! source that knows more (the simulator's oracle knows the goal's position) is handed that
//! knowledge in its own constructor, on the simulator's side of the dependency graph.
//!
//! [`ModelSource`] is the learned policy (paper section 3.1, eq. 1-4): it preprocesses each
//! RGB frame and the goal image, keeps the context queue, computes the context c_t, runs the
//! distance head and samples N candidates with seeded noise. Loading a model directory from
//! disk is the caller's business (the bridge's `model_dir`).

use thiserror::Error;

use super::SemanticError;
use super::preprocess::{ContextQueue, preprocess};
use super::runtime::NomadModel;
use super::sampler::SeededNoise;
use crate::geometry::Pose2;
use crate::image::RgbImage;
use crate::planner::Trajectory;

/// What a candidate source sees at one semantic cycle.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Seconds since the source started.
    pub time_s: f64,
    /// The robot's odometry pose when the observation was taken; candidates are in the robot
    /// frame at this pose.
    pub pose: Pose2,
    /// The current RGB frame, when the source needs it.
    pub rgb: Option<&'a RgbImage>,
    /// The goal image, when the source needs it.
    pub goal_image: Option<&'a RgbImage>,
}

/// Why a source produced no candidates.
#[derive(Debug, Error)]
pub enum SourceError {
    /// The observation lacks an input the source needs.
    #[error("the {source_name} source needs {input}")]
    MissingInput {
        /// The source.
        source_name: &'static str,
        /// What is missing ("RGB frames", "the goal image").
        input: &'static str,
    },
    /// The model failed on this input.
    #[error(transparent)]
    Semantic(#[from] SemanticError),
    /// The source's noise settings are not usable.
    #[error("invalid noise settings")]
    Noise(#[from] rand_distr::NormalError),
}

/// A semantic module in the loop.
pub trait CandidateSource {
    /// Name for reports.
    fn name(&self) -> &str;
    /// Whether observations must carry RGB frames and the goal image.
    fn needs_rgb(&self) -> bool;
    /// Starts a new episode (a new goal): forgets the context, reseeds the noise.
    fn reset(&mut self, seed: u64);
    /// Candidates in the robot frame at `obs.pose`.
    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError>;
    /// The predicted temporal distance to the goal at the last proposal, if the source
    /// predicts one.
    fn goal_distance(&self) -> Option<f64> {
        None
    }
}

/// Preprocesses an RGB image for `model` (crop, resize, normalization).
pub fn model_input(model: &NomadModel, img: &RgbImage) -> Result<Vec<f32>, SemanticError> {
    let cfg = model.config();
    preprocess(
        &img.data,
        img.width as usize,
        img.height as usize,
        cfg.image_size[0],
        cfg.image_size[1],
        &cfg.normalization,
    )
}

/// The learned policy as a candidate source.
pub struct ModelSource {
    model: NomadModel,
    queue: ContextQueue,
    goal: Option<Vec<f32>>,
    noise: SeededNoise,
    distance: Option<f64>,
}

impl std::fmt::Debug for ModelSource {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModelSource")
            .field("model", &self.model)
            .field("distance", &self.distance)
            .finish_non_exhaustive()
    }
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

    /// The model.
    pub fn model(&self) -> &NomadModel {
        &self.model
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

    fn propose(&mut self, obs: &Observation<'_>) -> Result<Vec<Trajectory>, SourceError> {
        let missing = |input| SourceError::MissingInput {
            source_name: "model",
            input,
        };
        let rgb = obs.rgb.ok_or_else(|| missing("RGB frames"))?;
        if self.goal.is_none() {
            let g = obs.goal_image.ok_or_else(|| missing("the goal image"))?;
            self.goal = Some(model_input(&self.model, g)?);
        }
        let frame = model_input(&self.model, rgb)?;
        // Until the queue is full, the first frame stands in for the missing past.
        while !self.queue.is_full() {
            self.queue.push(frame.clone());
        }
        self.queue.push(frame);
        let stacked = self
            .queue
            .stacked()
            .ok_or_else(|| SemanticError::Shape("context queue not full".into()))?;
        let goal = self.goal.as_deref().unwrap_or_default();
        let ctx = self.model.context(&stacked, goal)?;
        self.distance = Some(f64::from(self.model.distance(&ctx)?));
        Ok(self.model.candidates(&ctx, &mut self.noise)?)
    }

    fn goal_distance(&self) -> Option<f64> {
        self.distance
    }
}
