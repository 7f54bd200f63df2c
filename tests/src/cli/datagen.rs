//! `semgeonav-hil datagen`: expert trajectories in randomized worlds, written in the
//! visualnav-transformer format for training the semantic module.
//!
//! ```text
//! semgeonav-hil datagen --out DIR --trajectories N --seed S [--workers K] [--config FILE.toml]
//!     [--expert goal|route]
//! semgeonav-hil datagen --dagger MODEL_DIR --out DIR --trajectories N --seed S [--workers K]
//!     [--config FILE.toml] [--dagger-config FILE.toml]
//! ```
//!
//! With `--dagger`, N is the number of policy episodes: the model drives training worlds
//! along their routes through the full planner and the route expert relabels its states
//! (`semgeonav_hil::eval::dagger`).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use semgeonav_hil::eval::dagger::{DaggerConfig, generate_dagger};
use semgeonav_hil::eval::datagen::{DatagenConfig, Expert, generate};

/// Arguments of `datagen`.
#[derive(Debug, Args)]
pub struct DatagenArgs {
    /// Output dataset folder (new or empty).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Trajectories to write.
    #[arg(long)]
    trajectories: usize,
    /// First world seed (seeds S, S+1, ...; discarded runs are replaced by later seeds).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Worker threads (the dataset does not depend on it).
    #[arg(long, default_value_t = 1)]
    workers: usize,
    /// Expert and recording settings (TOML, keys of `DatagenConfig`).
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// The expert, over the configuration's `expert`: `goal` steers to the goal point,
    /// `route` follows the world's route recorded on a clear run (and writes `route/`
    /// views).
    #[arg(long, value_enum)]
    expert: Option<ExpertName>,
    /// On-policy relabelling: this model directory drives (route mode, full planner) and
    /// the route expert labels the states it visits.
    #[arg(long, value_name = "MODEL_DIR")]
    dagger: Option<PathBuf>,
    /// Relabelling settings (TOML, keys of `DaggerConfig`).
    #[arg(long, value_name = "FILE.toml", requires = "dagger")]
    dagger_config: Option<PathBuf>,
}

/// `--expert`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum ExpertName {
    Goal,
    Route,
}

/// Runs `datagen`.
pub fn run(args: &DatagenArgs) -> Result<()> {
    let mut cfg: DatagenConfig = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            toml::from_str(&text).with_context(|| format!("{}", p.display()))?
        }
        None => DatagenConfig::default(),
    };
    match args.expert {
        Some(ExpertName::Goal) => cfg.expert = Expert::Goal,
        Some(ExpertName::Route) => cfg.expert = Expert::Route,
        None => {}
    }
    if args.trajectories == 0 {
        anyhow::bail!("--trajectories must be at least 1");
    }
    if let Some(model) = &args.dagger {
        return run_dagger(args, model, &cfg);
    }
    let bar = ProgressBar::new(args.trajectories as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} trajectories, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let summary = generate(
        &args.out,
        args.trajectories,
        args.seed,
        args.workers,
        &cfg,
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    let frames: usize = summary.trajectories.iter().map(|t| t.frames).sum();
    let metres: f64 = summary.trajectories.iter().map(|t| t.path_length_m).sum();
    println!(
        "wrote {} trajectories ({frames} frames, {metres:.0} m) to {} in {:.1} s; \
         discarded {} (collision) + {} (timeout)",
        summary.trajectories.len(),
        args.out.display(),
        started.elapsed().as_secs_f64(),
        summary.discarded_collision,
        summary.discarded_timeout
    );
    Ok(())
}

fn run_dagger(args: &DatagenArgs, model: &std::path::Path, cfg: &DatagenConfig) -> Result<()> {
    let dagger: DaggerConfig = match &args.dagger_config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            toml::from_str(&text).with_context(|| format!("{}", p.display()))?
        }
        None => DaggerConfig::default(),
    };
    let bar = ProgressBar::new(args.trajectories as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} episodes, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let summary = generate_dagger(
        &args.out,
        args.trajectories,
        args.seed,
        args.workers,
        model,
        &semgeonav_core::Config::default(),
        cfg,
        &dagger,
        &|| bar.inc(1),
    )?;
    bar.finish_and_clear();
    let e = &summary.episodes;
    let count = |f: fn(&semgeonav_hil::eval::dagger::EpisodeStats) -> bool| {
        e.iter().filter(|x| f(x)).count()
    };
    println!(
        "relabelled {} episodes of {} in {:.1} s: {} forks ({} dropped), {} frames, to {}; \
         the policy: {} succeeded, {} stopped short, {} timed out, {} collided; {} worlds skipped",
        e.len(),
        model.display(),
        started.elapsed().as_secs_f64(),
        e.iter().map(|x| x.forks).sum::<usize>(),
        e.iter().map(|x| x.forks_dropped).sum::<usize>(),
        e.iter().map(|x| x.frames).sum::<usize>(),
        args.out.display(),
        count(|x| x.success),
        count(|x| x.stopped_short),
        count(|x| x.timed_out),
        count(|x| x.collided),
        summary.skipped
    );
    Ok(())
}
