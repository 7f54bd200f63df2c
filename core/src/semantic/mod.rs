//! The semantic reasoning module's model-independent parts (paper section 3.1): the DDPM
//! schedule and reverse process (eq. 4), NoMaD's action decoding, image preprocessing and the
//! observation context queue. The ONNX graphs that compute the encodings (eq. 1), the
//! context (eq. 2) and the noise run in [`nomad`], the noise behind
//! [`sampler::NoisePredictor`]. The training objective (eq. 5) is Python only:
//! `models/training/train.py`.
//!
//! - [`model_config`]: `model.toml`, the contract of a model directory.
//! - [`nomad`]: the ONNX graphs on tract (both layouts), the context (eq. 1-2), distance
//!   and candidates (samples of eq. 3).
//! - [`schedule`]: `squaredcos_cap_v2` constants and one reverse step (eq. 4).
//! - [`sampler`]: the K-step loop of eq. 4 over N batched samples and the action decoding.
//! - [`source`]: the candidate-source interface of the loops and the learned policy as a
//!   source (eq. 1-4 per cycle).
//! - [`preprocess`]: RGB -> model input (crop, resize, ImageNet normalization) and the
//!   context queue.
//! - [`topomap`]: localization on a route of node images (window, closest node, subgoal,
//!   destination reached), as NoMaD deploys it.

pub mod model_config;
pub mod nomad;
pub mod preprocess;
pub mod sampler;
pub mod schedule;
pub mod source;
pub mod topomap;

use thiserror::Error;

/// Errors of the semantic module.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SemanticError {
    /// A tensor or image of the wrong size.
    #[error("shape mismatch: {0}")]
    Shape(String),
    /// NaN or infinity where a finite value is required.
    #[error("non-finite values in {0}")]
    NonFinite(&'static str),
    /// The model failed to run.
    #[error("model error: {0}")]
    Model(String),
}
