//! Model directories on disk: `model.toml` and the graphs of its layout (see
//! `models/README.md` for the contract). The core runtime does no file I/O; this module reads
//! the files and hands their bytes to [`NomadModel::load`].

use std::path::{Path, PathBuf};

use semgeonav_core::semantic::SemanticError;
use semgeonav_core::semantic::runtime::NomadModel;
use thiserror::Error;

/// Why a model directory could not be loaded.
#[derive(Debug, Error)]
pub enum ModelDirError {
    /// The directory is missing or not a directory.
    #[error("model directory {0} does not exist")]
    Missing(PathBuf),
    /// A file of the model could not be read.
    #[error("cannot read {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: std::io::Error,
    },
    /// The files were read, but the model is not usable.
    #[error("model {dir}")]
    Model {
        /// The directory.
        dir: PathBuf,
        /// Why.
        #[source]
        source: SemanticError,
    },
}

/// Loads the model directory `dir` for `samples` candidates per cycle.
pub fn load_model_dir(dir: &Path, samples: usize) -> Result<NomadModel, ModelDirError> {
    if !dir.is_dir() {
        return Err(ModelDirError::Missing(dir.to_path_buf()));
    }
    let toml_path = dir.join("model.toml");
    let text = std::fs::read_to_string(&toml_path).map_err(|source| ModelDirError::Read {
        path: toml_path.clone(),
        source,
    })?;
    // The graph reader reports through the core's error type; the first read error is kept
    // with its source here so the message names the file and the cause.
    let mut read_error: Option<ModelDirError> = None;
    let loaded = NomadModel::load(
        &text,
        |name| {
            let path = dir.join(name);
            std::fs::read(&path).map_err(|source| {
                let text = format!("cannot read {}: {source}", path.display());
                read_error.get_or_insert(ModelDirError::Read { path, source });
                SemanticError::Model(text)
            })
        },
        samples,
    );
    match (loaded, read_error) {
        (Ok(model), _) => Ok(model),
        (Err(_), Some(e)) => Err(e),
        (Err(source), None) => Err(ModelDirError::Model {
            dir: dir.to_path_buf(),
            source,
        }),
    }
}

/// Why the runtime's learned source could not be made: which setting, and why.
#[derive(Debug, Error)]
pub enum SourceSetupError {
    /// `semantic.model_dir` did not load.
    #[error("semantic.model_dir = {}", dir.display())]
    Load {
        /// The directory.
        dir: PathBuf,
        /// Why.
        #[source]
        source: ModelDirError,
    },
    /// `semantic.threads` was refused.
    #[error("semantic.threads = {threads}")]
    Threads {
        /// The setting.
        threads: usize,
        /// Why.
        #[source]
        source: SemanticError,
    },
}

/// The learned policy of `[semantic]` (`model_dir`, `samples`, `threads`) as the runtime's
/// candidate source.
pub fn learned_source(
    cfg: &crate::config::SemanticConfig,
) -> Result<semgeonav_core::semantic::source::ModelSource, SourceSetupError> {
    let dir = &cfg.model_dir;
    let mut model = load_model_dir(dir, cfg.samples).map_err(|source| SourceSetupError::Load {
        dir: dir.clone(),
        source,
    })?;
    model
        .set_threads(cfg.threads)
        .map_err(|source| SourceSetupError::Threads {
            threads: cfg.threads,
            source,
        })?;
    Ok(semgeonav_core::semantic::source::ModelSource::new(model))
}
