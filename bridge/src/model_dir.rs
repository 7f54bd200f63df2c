//! Model directories on disk: `model.toml` and the graphs of its layout (see
//! `models/README.md` for the contract). The core runtime does no file I/O; this module reads
//! the files and hands their bytes to [`NomadModel::load`].

use std::path::{Path, PathBuf};

use semgeonav_core::semantic::SemanticError;
use semgeonav_core::semantic::nomad::NomadModel;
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
    /// `semantic.route_dir` did not load.
    #[error("semantic.route_dir")]
    Route(#[source] crate::route::RouteError),
    /// The route cannot be followed (`semantic.route_destination` off the route).
    #[error("semantic.route_destination")]
    RouteSource(#[source] semgeonav_core::semantic::source::SourceError),
}

/// The model of `[semantic]` (`model_dir`, `samples`, `threads`), loaded and checked.
pub fn learned_model(
    cfg: &crate::config::SemanticConfig,
) -> Result<semgeonav_core::semantic::nomad::NomadModel, SourceSetupError> {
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
    Ok(model)
}

/// The learned policy of `[semantic]` (`model_dir`, `samples`, `threads`) as the runtime's
/// candidate source; it declares the goal image reached when its distance head predicts less
/// than `[semantic.topomap] arrive_threshold`, as a route's destination.
pub fn learned_source(
    cfg: &crate::config::SemanticConfig,
) -> Result<semgeonav_core::semantic::source::ModelSource, SourceSetupError> {
    Ok(
        semgeonav_core::semantic::source::ModelSource::new(learned_model(cfg)?)
            .with_arrival(cfg.topomap.arrive_threshold),
    )
}

/// The runtime's candidate source for `[semantic]` ([`semantic_source`]), and the route it
/// follows from the start.
pub struct SemanticSource {
    /// The source.
    pub source: Box<dyn semgeonav_core::semantic::source::CandidateSource + Send>,
    /// The route in `route_dir`, when one is set: what the field log keeps of it
    /// (`Runtime::log_start_route`), so that a replay can recompute the candidates.
    pub start_route: Option<crate::route::Route>,
}

/// The runtime's candidate source for `[semantic]`: the learned policy heading for the
/// operator's goal, a goal image or a route picked at run time
/// ([`semgeonav_core::semantic::source::GoalSource`]), following the route in `route_dir`
/// from the start when one is set.
pub fn semantic_source(
    cfg: &crate::config::SemanticConfig,
) -> Result<SemanticSource, SourceSetupError> {
    use semgeonav_core::semantic::source::{CandidateSource, GoalSource, RouteGoal};
    let mut source = GoalSource::new(learned_model(cfg)?, cfg.topomap.clone());
    let mut start_route = None;
    if !cfg.route_dir.as_os_str().is_empty() {
        let route = crate::route::Route::load(&cfg.route_dir, crate::convert::SIZE_LIMIT)
            .map_err(SourceSetupError::Route)?;
        source
            .set_route(Some(RouteGoal {
                nodes: &route.nodes,
                destination: usize::try_from(cfg.route_destination).ok(),
            }))
            .map_err(SourceSetupError::RouteSource)?;
        start_route = Some(route);
    }
    Ok(SemanticSource {
        source: Box::new(source),
        start_route,
    })
}

#[cfg(test)]
mod route_tests {
    use super::*;
    use semgeonav_core::image::RgbImage;

    fn cfg(route: &std::path::Path) -> crate::config::SemanticConfig {
        crate::config::SemanticConfig {
            model_dir: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../models/sim-nomad"),
            route_dir: route.to_owned(),
            ..Default::default()
        }
    }

    #[test]
    fn a_configured_route_makes_a_route_source_and_a_bad_one_is_refused() {
        let dir = std::env::temp_dir().join(format!("semgeonav-route-src-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let node = |v: u8| RgbImage {
            width: 16,
            height: 12,
            data: vec![v; 16 * 12 * 3],
        };
        crate::route::Route::write(&dir, &[node(10), node(90), node(200)], &Default::default())
            .unwrap();
        let made = semantic_source(&cfg(&dir)).unwrap();
        assert_eq!(made.source.name(), "route");
        assert!(!made.source.needs_goal_image());
        // The route it follows, for the field log.
        assert_eq!(made.start_route.map(|r| r.nodes.len()), Some(3));
        // No route: the goal-image policy.
        let plain = semantic_source(&cfg(std::path::Path::new(""))).unwrap();
        assert_eq!(plain.source.name(), "model");
        assert!(plain.start_route.is_none());
        // A destination off the route.
        let mut far = cfg(&dir);
        far.route_destination = 3;
        let e = semantic_source(&far).err().unwrap();
        let chain = semgeonav_core::error::chain(&e);
        assert!(
            chain.contains("semantic.route_destination") && chain.contains("3"),
            "{chain}"
        );
        // A gap in the route.
        std::fs::remove_file(dir.join("1.png")).unwrap();
        let e = semantic_source(&cfg(&dir)).err().unwrap();
        let chain = semgeonav_core::error::chain(&e);
        assert!(
            chain.contains("semantic.route_dir") && chain.contains("1.png is missing"),
            "{chain}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
