//! `semgeonav-hil datagen`: expert trajectories in randomized worlds, written in the
//! visualnav-transformer format for training the semantic module.
//!
//! ```text
//! semgeonav-hil datagen --out DIR --trajectories N --seed S [--workers K] [--config FILE.toml]
//! ```

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};

use semgeonav_hil::datagen::{DatagenConfig, generate};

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
}

/// Runs `datagen`.
pub fn run(args: &DatagenArgs) -> Result<()> {
    let cfg: DatagenConfig = match &args.config {
        Some(p) => {
            let text = std::fs::read_to_string(p)
                .with_context(|| format!("cannot read {}", p.display()))?;
            toml::from_str(&text).with_context(|| format!("{}", p.display()))?
        }
        None => DatagenConfig::default(),
    };
    if args.trajectories == 0 {
        anyhow::bail!("--trajectories must be at least 1");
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
