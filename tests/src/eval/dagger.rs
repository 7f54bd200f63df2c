//! On-policy relabelling (DAgger) for the semantic module: the current system drives, the
//! expert labels what it saw.
//!
//! One episode per training world ([`crate::eval::datagen::training_world`]): the world's reference
//! route ([`crate::eval::datagen::reference_route`]) is recorded as a route of node images
//! ([`crate::eval::route_rec::record_route`], under the world's own lighting), and the learned
//! model follows it through the full planner ([`crate::eval::run_episode_observed`]) among
//! the world's obstacles, exactly as `eval --goal route` runs it. Every `fork_every`-th
//! semantic cycle the world is forked: from the robot as it is then (pose, velocity, clock)
//! the route expert ([`crate::eval::datagen::route_field`]: back onto the route's line, around the
//! obstacles) drives on, without noise or perturbations, for up to `fork_frames` frames.
//!
//! Each fork is written as one trajectory folder, `dag_SEED_CYCLE`: the policy's own last
//! frames before the fork (its context, at most the model's context size) followed by the
//! expert's drive from the fork, with the route's views beside them (`route/`) as the route
//! expert writes them, and `labels.json` naming the frames that are labelled states:
//! `sample_from` is the fork, and `sample_to` leaves the model's action horizon of expert
//! frames after every labelled state (all frames when the expert reached the goal, where the
//! data ends standing). Training (`train.py`) samples only those states: the states the
//! policy visits, with the expert's next waypoints and its time to each later place on the
//! route as labels.
//!
//! # Configuration (`DaggerConfig`)
//! | key | default | why |
//! |---|---|---|
//! | `fork_every` | 6 | a fork every 1.5 s of the policy's drive: its states, not near-copies |
//! | `fork_frames` | 32 | 8 s of expert driving: the 4 s action horizon after each of 16 states |
//! | `context_frames` | 3 | the model's context size: the policy frames kept before a fork |
//! | `action_frames` | 16 | 8 waypoints, 2 frames apart: the frames a labelled state needs after it |

use std::path::Path;
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};

use anyhow::{Context, Result, bail};
use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;
use semgeonav_core::Config;
use semgeonav_core::semantic::source::RouteSource;
use semgeonav_core::semantic::topomap::TopoConfig;
use serde::{Deserialize, Serialize};

use crate::eval::datagen::{
    DATASET_NAME, DatagenConfig, DriveSpec, ExpertRun, drive, reference_route, route_field,
    training_world, world_render, write_run,
};
use crate::eval::route_rec::{RouteOptions, record_route};
use crate::eval::{EvalConfig, run_episode_observed};
use crate::sim::render::{Renderer, RgbImage};
use crate::sim::robot::Robot;
use semgeonav_bridge::dataset::writer::write_data_config;

/// Settings of the relabelling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaggerConfig {
    /// A fork every this many semantic cycles of the policy's drive.
    pub fork_every: usize,
    /// Frames of expert driving after a fork (the fork's own frame included).
    pub fork_frames: usize,
    /// Policy frames kept before a fork.
    pub context_frames: usize,
    /// Expert frames a labelled state needs after it.
    pub action_frames: usize,
}

impl Default for DaggerConfig {
    fn default() -> Self {
        Self {
            fork_every: 6,
            fork_frames: 32,
            context_frames: 3,
            action_frames: 16,
        }
    }
}

/// How one policy episode went and what it gave.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStats {
    /// World seed.
    pub seed: u64,
    /// The policy declared the goal reached and came to rest within the tolerance.
    pub success: bool,
    /// It declared the goal reached short of it.
    pub stopped_short: bool,
    /// It collided.
    pub collided: bool,
    /// It ran out of time.
    pub timed_out: bool,
    /// Where it came to rest in the goal's frame (ahead, left), metres.
    pub final_goal_offset_m: (f64, f64),
    /// Semantic cycles driven.
    pub cycles: usize,
    /// Forks written (trajectory folders).
    pub forks: usize,
    /// Forks dropped: the expert collided from there, or had no path.
    pub forks_dropped: usize,
    /// Frames written, prefixes included.
    pub frames: usize,
}

/// A finished relabelling round.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DaggerSummary {
    /// The model that drove.
    pub model: String,
    /// Every episode, by seed.
    pub episodes: Vec<EpisodeStats>,
    /// Worlds skipped: no feasible route drive.
    pub skipped: usize,
}

/// One labelled fork, ready to write.
pub struct Fork {
    /// Semantic cycle of the policy's drive at the fork.
    pub cycle: usize,
    /// Prefix and expert frames, with the route's views.
    pub run: ExpertRun,
    /// Labelled states: `[sample_from, sample_to)`.
    pub sample_from: usize,
    /// See `sample_from`.
    pub sample_to: usize,
}

/// Runs the policy of `model_dir` through training world `seed` and relabels its states.
/// `None` when the world has no route drive to follow.
pub fn relabel_episode(
    seed: u64,
    model_dir: &Path,
    planner: &Config,
    datagen: &DatagenConfig,
    dagger: &DaggerConfig,
    eval: &EvalConfig,
) -> Result<Option<(EpisodeStats, Vec<Fork>)>> {
    let world = training_world(seed)?;
    let Some(route) = reference_route(&world, seed, datagen)? else {
        return Ok(None);
    };
    let (render, _) = world_render(seed, datagen);
    let eval = EvalConfig {
        render: render.clone(),
        ..eval.clone()
    };
    let (nodes, _) = match record_route(&world, seed, &RouteOptions::default(), &eval) {
        Ok(r) => r,
        Err(_) => return Ok(None),
    };
    let model = semgeonav_bridge::model_dir::load_model_dir(model_dir, eval.oracle.samples)?;
    let mut source = RouteSource::new(model, &nodes, None, TopoConfig::default())?;
    let mut cycles: Vec<(Robot, RgbImage)> = Vec::new();
    let result = run_episode_observed(
        &world,
        planner,
        &mut source,
        seed,
        &eval,
        &mut |robot, rgb| {
            if let Some(rgb) = rgb {
                cycles.push((robot.clone(), rgb.clone()));
            }
        },
    )?;
    // The expert labels with its intended actions: no noise, no perturbations.
    let expert = DatagenConfig {
        heading_noise_radps: 0.0,
        perturbation_per_s: 0.0,
        clear_views: false,
        ..datagen.clone()
    };
    let field = route_field(&world, &route, &datagen.route_expert);
    let mut clear = world.clone();
    clear.obstacles.clear();
    let mut route_view = Renderer::new(render.clone(), seed)?;
    let mut forks = Vec::new();
    let mut dropped = 0;
    let every = dagger.fork_every.max(1);
    for c in (0..cycles.len()).step_by(every) {
        let robot = cycles[c].0.clone();
        let pose = robot.pose();
        if !field.cost_at(pose.position()).is_finite() {
            dropped += 1;
            continue;
        }
        let run = drive(
            DriveSpec {
                world: &world,
                field: &field,
                robot,
                render: &render,
                render_seed: seed,
                record: true,
                route: Some(&route),
                max_frames: Some(dagger.fork_frames.max(1)),
                noise: Pcg64Mcg::seed_from_u64(seed ^ c as u64),
            },
            &expert,
        );
        let run = match run {
            Ok(Ok(run)) => run,
            Ok(Err(_)) | Err(_) => {
                dropped += 1;
                continue;
            }
        };
        let at_goal =
            run.poses.last().is_some_and(|p| {
                (p.position() - world.goal.position()).norm() <= expert.goal_radius_m
            }) && run.poses.len() < dagger.fork_frames;
        let first = c.saturating_sub(dagger.context_frames);
        let prefix = &cycles[first..c];
        let mut joined = ExpertRun {
            poses: Vec::new(),
            frames: Vec::new(),
            clear_frames: Vec::new(),
            route_poses: Vec::new(),
            route_frames: Vec::new(),
            stats: run.stats.clone(),
        };
        let mut progress = 0.0;
        for (robot, rgb) in prefix {
            let p = robot.pose();
            progress = route.project(p.position(), progress).0;
            let at = route.at(progress);
            joined.poses.push(p);
            joined.frames.push(rgb.clone());
            joined.route_poses.push(at);
            joined.route_frames.push(route_view.rgb(&clear, &at));
        }
        let sample_from = joined.poses.len();
        joined.poses.extend(run.poses);
        joined.frames.extend(run.frames);
        joined.route_poses.extend(run.route_poses);
        joined.route_frames.extend(run.route_frames);
        let len = joined.poses.len();
        let sample_to = if at_goal {
            len
        } else {
            len.saturating_sub(dagger.action_frames)
        };
        if sample_to <= sample_from {
            dropped += 1;
            continue;
        }
        joined.stats.seed = seed;
        joined.stats.frames = len;
        forks.push(Fork {
            cycle: c,
            run: joined,
            sample_from,
            sample_to,
        });
    }
    let stats = EpisodeStats {
        seed,
        success: result.success,
        stopped_short: result.stopped_short,
        collided: result.collided,
        timed_out: result.timed_out,
        final_goal_offset_m: result.final_goal_offset_m,
        cycles: cycles.len(),
        forks: forks.len(),
        forks_dropped: dropped,
        frames: forks.iter().map(|f| f.run.poses.len()).sum(),
    };
    Ok(Some((stats, forks)))
}

/// Writes `fork` of world `seed` into dataset `out`.
pub fn write_fork(out: &Path, seed: u64, fork: &Fork, quality: u8) -> Result<()> {
    let dir = out.join(format!("dag_{seed:07}_{:03}", fork.cycle));
    write_run(&fork.run, &dir, quality)?;
    let labels = serde_json::json!({
        "sample_from": fork.sample_from,
        "sample_to": fork.sample_to,
        "world_seed": seed,
        "cycle": fork.cycle,
    });
    std::fs::write(
        dir.join("labels.json"),
        serde_json::to_string_pretty(&labels)?,
    )
    .with_context(|| format!("cannot write {}", dir.display()))?;
    Ok(())
}

/// One relabelling round: `episodes` policy episodes in training worlds `seed, seed + 1,
/// ...` on `workers` threads, written into the new dataset `out`. The dataset does not
/// depend on the worker count. Calls `progress` after each episode.
#[allow(clippy::too_many_arguments)]
pub fn generate_dagger(
    out: &Path,
    episodes: usize,
    seed: u64,
    workers: usize,
    model_dir: &Path,
    planner: &Config,
    datagen: &DatagenConfig,
    dagger: &DaggerConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<DaggerSummary> {
    if out.exists() && std::fs::read_dir(out)?.next().is_some() {
        bail!(
            "{} exists and is not empty; choose a new output folder",
            out.display()
        );
    }
    // Fail early with the loader's own message.
    semgeonav_bridge::model_dir::load_model_dir(model_dir, 8)?;
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    let eval = EvalConfig::default();
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<(u64, Option<EpisodeStats>)>> = Mutex::new(Vec::new());
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..workers.max(1) {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    if i >= episodes || failure.lock().map(|f| f.is_some()).unwrap_or(true) {
                        break;
                    }
                    let s = seed + i as u64;
                    let step = || -> Result<Option<EpisodeStats>> {
                        let Some((stats, forks)) =
                            relabel_episode(s, model_dir, planner, datagen, dagger, &eval)?
                        else {
                            return Ok(None);
                        };
                        for f in &forks {
                            write_fork(out, s, f, datagen.jpeg_quality)?;
                        }
                        Ok(Some(stats))
                    };
                    match step() {
                        Ok(r) => {
                            if let Ok(mut v) = results.lock() {
                                v.push((s, r));
                            }
                            progress();
                        }
                        Err(e) => {
                            if let Ok(mut f) = failure.lock() {
                                f.get_or_insert(e.context(format!("world {s}")));
                            }
                        }
                    }
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e);
    }
    let mut results = results
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a relabelling worker panicked"))?;
    results.sort_by_key(|(s, _)| *s);
    let skipped = results.iter().filter(|(_, r)| r.is_none()).count();
    let summary = DaggerSummary {
        model: model_dir.display().to_string(),
        episodes: results.into_iter().filter_map(|(_, r)| r).collect(),
        skipped,
    };
    if summary.episodes.iter().all(|e| e.forks == 0) {
        bail!("no fork was labelled in {episodes} episodes");
    }
    write_data_config(out, DATASET_NAME, datagen.metric_waypoint_spacing())?;
    let mut names: Vec<String> = std::fs::read_dir(out)?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().join("traj_data.pkl").is_file())
        .filter_map(|e| e.file_name().into_string().ok())
        .collect();
    names.sort();
    std::fs::write(
        out.join("traj_names.txt"),
        names.iter().map(|n| format!("{n}\n")).collect::<String>(),
    )?;
    std::fs::write(
        out.join("dagger.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    Ok(summary)
}
