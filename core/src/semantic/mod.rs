//! The semantic reasoning module's model-independent parts (paper section 3.1): the DDPM
//! schedule and reverse process, NoMaD's action decoding, image preprocessing and the
//! observation context queue. The ONNX graphs that compute the context and the noise run
//! behind [`sampler::NoisePredictor`].
//!
//! - [`model_config`]: `model.toml`, the contract of a model directory.
//! - [`runtime`]: the ONNX graphs on tract (both layouts), the context, distance and
//!   candidates.
//! - [`schedule`]: `squaredcos_cap_v2` constants and one reverse step.
//! - [`sampler`]: the K-step loop over N batched samples and the action decoding.
//! - [`source`]: the candidate-source interface of the loops and the learned policy as a
//!   source.
//! - [`preprocess`]: RGB -> model input (crop, resize, ImageNet normalization) and the
//!   context queue.

pub mod model_config;
pub mod preprocess;
pub mod runtime;
pub mod sampler;
pub mod schedule;
pub mod source;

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
