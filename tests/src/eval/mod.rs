//! Closed-loop evaluation: episodes in simulated time at the camera rate through the same
//! core planner API the bridge uses, and the paper's tables (per-trial success indicator and
//! time, average time of the successful trials, success rate).
//!
//! One episode: every camera period (1/30 s) the renderer makes a depth frame at the robot's
//! pose; every semantic period (1/4 s, NoMaD's model loop) the candidate source proposes new
//! candidates; between ticks the latest candidates are moved by odometry into the current
//! robot frame; the planner turns frame + candidates into a command; the robot integrates it
//! in two substeps. A trial succeeds when the candidate source declared its goal reached
//! (the learned model's distance head in both goal modes; the oracle within `arrive_m` of
//! the true goal) and the robot then came to rest within the goal tolerance; a declaration
//! elsewhere is `stopped_short`, a run through the tolerance without one is `passed`. It also
//! ends on a collision (footprint overlapping an obstacle or wall) or at the time limit; that
//! bookkeeping is [`crate::sim::episode::Episode`]'s, shared with the real-time [`crate::sim::endpoint`].
//! `reach_rate` keeps the older measure, the share of trials that entered the tolerance at
//! all. In exploration (`--goal explore`) nothing is declared; a trial runs until a
//! collision or the time limit, and what counts is the collision-free time and the distance
//! walked.
//!
//! Training data and plots live beside the evaluation: [`datagen`] (expert trajectories in
//! randomized worlds), [`dagger`] (on-policy relabelling by the route expert),
//! [`route_rec`] (routes recorded by the expert's steady drive) and [`plot`] (top-down maps
//! of trials).
//!
//! # Configuration (`EvalConfig`)
//! | key | default | why |
//! |---|---|---|
//! | `camera_hz` | 30 | the depth stream rate |
//! | `semantic_hz` | 4 | NoMaD's model loop |
//! | `goal_tolerance_m` | 0.5 | a declared stop counts when the robot centre is this close to the goal |
//! | `time_limit_s` | 60 | twice the paper's ~30 s runs |
//! | `substeps` | 2 | robot integration steps per camera frame |

pub mod dagger;
pub mod datagen;
pub mod plot;
pub mod route_rec;

use anyhow::{Context, Result};
use semgeonav_core::control::Command;
use semgeonav_core::geometry::{Pose2, reframe};
use semgeonav_core::planner::{Planner, Trajectory};
use semgeonav_core::{Config, Mode};
use serde::{Deserialize, Serialize};

use semgeonav_core::semantic::source::{CandidateSource, ModelSource, Observation};

use crate::sim::episode::Episode;
pub use crate::sim::episode::EvalConfig;
use crate::sim::oracle::OracleSource;
use crate::sim::render::Renderer;
use crate::sim::scenario::Scenario;
use crate::sim::world::World;

/// One trial.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrialResult {
    /// Seed of the world, the noise and the candidates.
    pub seed: u64,
    /// Declared the goal reached and came to rest within the tolerance, without collision,
    /// within the time limit.
    pub success: bool,
    /// Time to rest at the goal (successful trials), seconds.
    pub time_s: Option<f64>,
    /// Declared the goal reached and came to rest outside the tolerance.
    pub stopped_short: bool,
    /// Entered the tolerance but never declared the goal reached.
    pub passed: bool,
    /// When the goal was declared reached, seconds.
    pub declared_s: Option<f64>,
    /// When the robot centre first came within the tolerance, seconds.
    pub reached_s: Option<f64>,
    /// Robot centre to goal at the end, metres.
    pub final_goal_distance_m: f64,
    /// Robot centre at the end in the goal's frame: (ahead, left), metres.
    pub final_goal_offset_m: (f64, f64),
    /// Nodes of the trial's route (route mode).
    pub nodes: Option<usize>,
    /// The closest node after each semantic cycle (route mode).
    pub closest_trace: Vec<usize>,
    /// Per semantic cycle of a source with a distance head: (robot centre to the goal,
    /// metres; the head's distance for the goal image, or for the closest node of a route,
    /// in the model's units).
    pub distance_trace: Vec<(f64, f64)>,
    /// Ended by a collision.
    pub collided: bool,
    /// Ended by the time limit.
    pub timed_out: bool,
    /// Smallest footprint-to-obstacle-or-wall distance, metres.
    pub min_clearance_m: f64,
    /// Distance walked, metres.
    pub path_length_m: f64,
    /// Frames on which the planner returned an error (a stop command was sent instead).
    pub planner_errors: usize,
    /// Simulated seconds.
    pub simulated_s: f64,
    /// Robot poses, one per frame.
    #[serde(skip)]
    pub path: Vec<Pose2>,
    /// The world of the trial.
    #[serde(skip)]
    pub world: Option<World>,
}

/// Runs one episode of `world` with the planner in `planner_config`'s mode.
pub fn run_episode(
    world: &World,
    planner_config: &Config,
    source: &mut dyn CandidateSource,
    seed: u64,
    cfg: &EvalConfig,
) -> Result<TrialResult> {
    run_episode_observed(world, planner_config, source, seed, cfg, &mut |_, _| ())
}

/// [`run_episode`], calling `observe` at each semantic cycle, before the source proposes,
/// with the robot as it is then and the RGB frame the source is given (for a source that
/// takes one).
pub fn run_episode_observed(
    world: &World,
    planner_config: &Config,
    source: &mut dyn CandidateSource,
    seed: u64,
    cfg: &EvalConfig,
    observe: &mut dyn FnMut(&crate::sim::robot::Robot, Option<&crate::sim::render::RgbImage>),
) -> Result<TrialResult> {
    let mut renderer = Renderer::new(cfg.render.clone(), seed ^ 0xde97_4000)?;
    let mut planner = Planner::new(planner_config.clone())?;
    let mut episode = Episode::new(world, cfg);
    source.reset(seed);
    let goal_image = source
        .needs_goal_image()
        .then(|| renderer.rgb(world, &world.goal));
    let frame_dt = 1.0 / cfg.camera_hz;
    let semantic_dt = 1.0 / cfg.semantic_hz;
    let mut next_semantic = 0.0;
    let mut candidates: Option<(Vec<Trajectory>, Pose2)> = None;
    let mut planner_errors = 0;
    let mut declared = false;
    let mut closest_trace = Vec::new();
    let mut distance_trace = Vec::new();
    while episode.check_end().is_none() {
        let t = episode.time_s();
        let pose = episode.robot().pose();
        if t + 1e-9 >= next_semantic && !declared {
            let rgb = source.needs_rgb().then(|| renderer.rgb(world, &pose));
            observe(episode.robot(), rgb.as_ref());
            let obs = Observation {
                time_s: t,
                pose,
                rgb: rgb.as_ref(),
                goal_image: goal_image.as_ref(),
            };
            candidates = Some((source.propose(&obs)?, pose));
            next_semantic += semantic_dt;
            if let Some(step) = source.route_step() {
                closest_trace.push(step.closest);
            }
            if let Some(d) = source.goal_distance() {
                distance_trace.push((episode.goal_distance_m(), d));
            }
        }
        // A source that declared its destination reached stops the robot, and it stays
        // stopped: where it comes to rest decides the trial.
        declared |= source.goal_reached();
        if declared {
            episode.declare();
            candidates = None;
        }
        let frame = renderer.depth(world, &pose, t)?;
        let command = match &candidates {
            Some((cands, at)) => {
                let current: Vec<Trajectory> =
                    cands.iter().map(|c| reframe(c, at, &pose)).collect();
                match planner.plan_with_pose(&frame, &pose, &current, None) {
                    Ok(out) => out.command,
                    Err(_) => {
                        planner_errors += 1;
                        planner.reset();
                        Command::STOP
                    }
                }
            }
            None => Command::STOP,
        };
        episode.command(command);
        episode.step(frame_dt);
    }
    let time_s = episode.time_s();
    Ok(TrialResult {
        seed,
        success: episode.success(),
        time_s: episode.success().then_some(time_s),
        stopped_short: episode.stopped_short(),
        passed: episode.passed(),
        declared_s: episode.declared_s(),
        reached_s: episode.reached_s(),
        final_goal_distance_m: episode.goal_distance_m(),
        final_goal_offset_m: episode.goal_offset_m(),
        nodes: None,
        closest_trace,
        distance_trace,
        collided: episode.collided(),
        timed_out: episode.timed_out(),
        min_clearance_m: episode.min_clearance_m(),
        path_length_m: episode.path_length_m(),
        planner_errors,
        simulated_s: time_s,
        path: episode.into_path(),
        world: Some(world.clone()),
    })
}

/// Where candidates come from.
#[derive(Debug, Clone, PartialEq)]
pub enum CandidateKind {
    /// [`OracleSource`].
    Oracle,
    /// The learned policy in this model directory heading for the goal image
    /// ([`ModelSource`]), declaring it reached below this predicted distance.
    Model(std::path::PathBuf, f64),
    /// The learned policy in this model directory without a goal ([`ModelSource::explore`]).
    Explore(std::path::PathBuf),
    /// The learned policy in this model directory following a route
    /// ([`semgeonav_core::semantic::source::RouteSource`]) recorded per trial by
    /// [`crate::eval::route_rec`] in the trial's world (without obstacles unless the options say
    /// so), with these localization settings.
    Route(
        std::path::PathBuf,
        crate::eval::route_rec::RouteOptions,
        semgeonav_core::semantic::topomap::TopoConfig,
    ),
}

/// The summary of one method in one scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodSummary {
    /// Scenario name.
    pub scenario: String,
    /// Method (planner mode).
    pub method: String,
    /// Number of trials.
    pub trials_run: usize,
    /// Fraction of successful trials.
    pub success_rate: f64,
    /// Mean time of the successful trials, seconds.
    pub mean_time_s: Option<f64>,
    /// Trials ended by a collision.
    pub collisions: usize,
    /// Trials ended by the time limit.
    pub timeouts: usize,
    /// Trials that declared the goal and stopped outside the tolerance.
    pub stopped_short: usize,
    /// Trials that entered the tolerance without declaring the goal.
    pub passed: usize,
    /// Fraction of trials that entered the tolerance at all (declared or not).
    pub reach_rate: f64,
    /// Mean time without a collision (the time limit for trials without one), seconds.
    pub mean_collision_free_s: f64,
    /// Mean distance walked, metres.
    pub mean_path_length_m: f64,
    /// Every trial.
    pub trials: Vec<TrialResult>,
}

impl MethodSummary {
    /// Summarizes `trials`.
    pub fn new(scenario: &str, method: Mode, trials: Vec<TrialResult>) -> Self {
        let ok: Vec<f64> = trials.iter().filter_map(|t| t.time_s).collect();
        let n = trials.len().max(1) as f64;
        let count = |f: fn(&TrialResult) -> bool| trials.iter().filter(|t| f(t)).count();
        Self {
            stopped_short: count(|t| t.stopped_short),
            passed: count(|t| t.passed),
            reach_rate: count(|t| t.reached_s.is_some()) as f64 / n,
            mean_collision_free_s: trials.iter().map(|t| t.simulated_s).sum::<f64>() / n,
            mean_path_length_m: trials.iter().map(|t| t.path_length_m).sum::<f64>() / n,
            scenario: scenario.to_string(),
            method: method.name().to_string(),
            trials_run: trials.len(),
            success_rate: if trials.is_empty() {
                0.0
            } else {
                trials.iter().filter(|t| t.success).count() as f64 / trials.len() as f64
            },
            mean_time_s: (!ok.is_empty()).then(|| ok.iter().sum::<f64>() / ok.len() as f64),
            collisions: trials.iter().filter(|t| t.collided).count(),
            timeouts: trials.iter().filter(|t| t.timed_out).count(),
            trials,
        }
    }

    /// The `--json` object; `goal_mode` is `image`, `route` or `explore`.
    pub fn to_json(&self, goal_mode: &str) -> serde_json::Value {
        serde_json::json!({
            "scenario": self.scenario,
            "method": self.method,
            "goal_mode": goal_mode,
            "trials": self.trials.iter().map(|t| serde_json::json!({
                "seed": t.seed,
                "success": t.success,
                "time_s": t.time_s,
                "stopped_short": t.stopped_short,
                "passed": t.passed,
                "declared_s": t.declared_s,
                "reached_s": t.reached_s,
                "final_goal_distance_m": t.final_goal_distance_m,
                "final_goal_offset_m": [t.final_goal_offset_m.0, t.final_goal_offset_m.1],
                "nodes": t.nodes,
                "closest_trace": t.closest_trace,
                "distance_trace": t.distance_trace,
                "simulated_s": t.simulated_s,
                "collided": t.collided,
                "timed_out": t.timed_out,
                "min_clearance_m": t.min_clearance_m,
                "path_length_m": t.path_length_m,
                "planner_errors": t.planner_errors,
            })).collect::<Vec<_>>(),
            "trial_count": self.trials_run,
            "success_rate": self.success_rate,
            "mean_time_s": self.mean_time_s,
            "collisions": self.collisions,
            "timeouts": self.timeouts,
            "stopped_short": self.stopped_short,
            "passed": self.passed,
            "reach_rate": self.reach_rate,
            "mean_collision_free_s": self.mean_collision_free_s,
            "mean_path_length_m": self.mean_path_length_m,
        })
    }
}

/// One trial of `method` in `scenario` with seed `seed`.
pub fn run_trial(
    scenario: &Scenario,
    method: Mode,
    kind: &CandidateKind,
    planner_config: &Config,
    seed: u64,
    cfg: &EvalConfig,
) -> Result<TrialResult> {
    let mut world = scenario
        .world(seed)
        .with_context(|| format!("scenario {scenario}, seed {seed}"))?;
    let load = |dir: &std::path::Path| {
        semgeonav_bridge::model_dir::load_model_dir(dir, cfg.oracle.samples)
    };
    let mut nodes = None;
    let mut source: Box<dyn CandidateSource> = match kind {
        CandidateKind::Oracle => Box::new(OracleSource::new(cfg.oracle.clone(), seed, world.goal)),
        CandidateKind::Model(dir, arrive) => {
            Box::new(ModelSource::new(load(dir)?).with_arrival(*arrive))
        }
        CandidateKind::Explore(dir) => Box::new(ModelSource::explore(load(dir)?)),
        CandidateKind::Route(dir, options, topo) => {
            let (route, _) = match &options.return_start {
                Some(r) => {
                    let route_world = r.route_world(&world);
                    let recorded =
                        crate::eval::route_rec::record_route(&route_world, seed, options, cfg)?;
                    world = route_world;
                    world.start = r.robot_start(&world);
                    world
                        .check_free("<route-return start>")
                        .map_err(|e| anyhow::anyhow!("{e}"))?;
                    recorded
                }
                None => crate::eval::route_rec::record_route(&world, seed, options, cfg)?,
            };
            nodes = Some(route.len());
            Box::new(semgeonav_core::semantic::source::RouteSource::new(
                load(dir)?,
                &route,
                None,
                topo.clone(),
            )?)
        }
    };
    let mut r = run_episode(
        &world,
        &planner_config.clone().with_mode(method),
        source.as_mut(),
        seed,
        cfg,
    )?;
    r.nodes = nodes;
    Ok(r)
}

/// Trials `seed, seed + 1, ...` of every method, on `workers` threads; `progress` is called
/// after each finished trial. Results are in trial order whatever the thread count.
#[allow(clippy::too_many_arguments)]
pub fn evaluate(
    scenario: &Scenario,
    methods: &[Mode],
    kind: &CandidateKind,
    planner_config: &Config,
    trials: usize,
    seed: u64,
    workers: usize,
    cfg: &EvalConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<MethodSummary>> {
    let jobs: Vec<(usize, Mode, u64)> = methods
        .iter()
        .enumerate()
        .flat_map(|(mi, &m)| (0..trials).map(move |i| (mi, m, seed + i as u64)))
        .collect();
    let results = parallel(jobs.len(), workers, progress, |j| {
        let (_, method, trial_seed) = jobs[j];
        run_trial(scenario, method, kind, planner_config, trial_seed, cfg)
    })?;
    let mut per_method: Vec<Vec<TrialResult>> = methods.iter().map(|_| Vec::new()).collect();
    for ((mi, _, _), r) in jobs.iter().zip(results) {
        per_method[*mi].push(r);
    }
    let name = scenario.to_string();
    Ok(methods
        .iter()
        .zip(per_method)
        .map(|(m, t)| MethodSummary::new(&name, *m, t))
        .collect())
}

/// Route return, one lateral offset: trials started beside a clear route
/// ([`crate::eval::route_rec::ReturnStart`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ReturnSummary {
    /// Lateral offset from the route, metres (trials alternate left and right).
    pub offset_m: f64,
    /// Planner mode.
    pub method: String,
    /// Every trial with where it started.
    pub trials: Vec<(crate::eval::route_rec::ReturnStart, TrialResult)>,
}

impl ReturnSummary {
    /// Share of trials that declared the destination reached and came to rest within the
    /// tolerance.
    pub fn success_rate(&self) -> f64 {
        let n = self.trials.len().max(1) as f64;
        self.trials.iter().filter(|(_, t)| t.success).count() as f64 / n
    }

    /// Lateral errors at rest, metres, in the destination's frame (left positive), trial by
    /// trial.
    pub fn lateral_errors(&self) -> Vec<f64> {
        self.trials
            .iter()
            .map(|(_, t)| t.final_goal_offset_m.1)
            .collect()
    }

    /// Trials whose outcome `f` says.
    pub fn count(&self, f: fn(&TrialResult) -> bool) -> usize {
        self.trials.iter().filter(|(_, t)| f(t)).count()
    }

    /// The `--json` object.
    pub fn to_json(&self) -> serde_json::Value {
        let lat = self.lateral_errors();
        let abs: Vec<f64> = lat.iter().map(|x| x.abs()).collect();
        serde_json::json!({
            "offset_m": self.offset_m,
            "method": self.method,
            "trial_count": self.trials.len(),
            "success_rate": self.success_rate(),
            "mean_abs_lateral_error_m": abs.iter().sum::<f64>() / abs.len().max(1) as f64,
            "max_abs_lateral_error_m": abs.iter().cloned().fold(0.0, f64::max),
            "stopped_short": self.count(|t| t.stopped_short),
            "passed": self.count(|t| t.passed),
            "timeouts": self.count(|t| t.timed_out),
            "collisions": self.count(|t| t.collided),
            "trials": self.trials.iter().map(|(r, t)| serde_json::json!({
                "seed": t.seed,
                "start_offset_m": r.offset_m,
                "start_heading_deg": r.heading_rad.to_degrees(),
                "success": t.success,
                "stopped_short": t.stopped_short,
                "passed": t.passed,
                "timed_out": t.timed_out,
                "collided": t.collided,
                "final_goal_offset_m": [t.final_goal_offset_m.0, t.final_goal_offset_m.1],
                "time_s": t.time_s,
                "simulated_s": t.simulated_s,
                "nodes": t.nodes,
                "closest_trace": t.closest_trace,
                "distance_trace": t.distance_trace,
            })).collect::<Vec<_>>(),
        })
    }
}

/// The starts of `trials` route-return trials at lateral offset `offset_m`: trial i starts
/// to the left for even i and to the right for odd i, with heading
/// `headings_rad[(i / 2) % len]`, so every side and heading is tried in turn.
pub fn return_starts(
    offset_m: f64,
    headings_rad: &[f64],
    length_m: f64,
    trials: usize,
) -> Vec<crate::eval::route_rec::ReturnStart> {
    let headings = if headings_rad.is_empty() {
        &[0.0][..]
    } else {
        headings_rad
    };
    (0..trials)
        .map(|i| crate::eval::route_rec::ReturnStart {
            length_m,
            offset_m: if i % 2 == 0 { offset_m } else { -offset_m },
            heading_rad: headings[(i / 2) % headings.len()],
        })
        .collect()
}

/// Route return (`eval --goal route --route-return`): for each offset, `trials` trials of
/// `method` (seeds `seed, seed + 1, ...`) on a clear route of `length_m` ending at the free
/// room's goal, started beside its first node ([`return_starts`]), with the model of `kind`
/// (a [`CandidateKind::Route`]).
#[allow(clippy::too_many_arguments)]
pub fn evaluate_return(
    offsets_m: &[f64],
    headings_rad: &[f64],
    length_m: f64,
    method: Mode,
    kind: &CandidateKind,
    planner_config: &Config,
    trials: usize,
    seed: u64,
    workers: usize,
    cfg: &EvalConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Vec<ReturnSummary>> {
    let CandidateKind::Route(dir, options, topo) = kind else {
        anyhow::bail!("route return needs the model following a route");
    };
    let jobs: Vec<(usize, u64, crate::eval::route_rec::ReturnStart)> = offsets_m
        .iter()
        .enumerate()
        .flat_map(|(oi, &o)| {
            return_starts(o, headings_rad, length_m, trials)
                .into_iter()
                .enumerate()
                .map(move |(i, r)| (oi, seed + i as u64, r))
        })
        .collect();
    let results = parallel(jobs.len(), workers, progress, |j| {
        let (_, trial_seed, start) = jobs[j];
        let kind = CandidateKind::Route(
            dir.clone(),
            crate::eval::route_rec::RouteOptions {
                return_start: Some(start),
                ..options.clone()
            },
            topo.clone(),
        );
        run_trial(
            &Scenario::Free,
            method,
            &kind,
            planner_config,
            trial_seed,
            cfg,
        )
    })?;
    let mut out: Vec<ReturnSummary> = offsets_m
        .iter()
        .map(|&o| ReturnSummary {
            offset_m: o,
            method: method.name().to_string(),
            trials: Vec::new(),
        })
        .collect();
    for ((oi, _, start), r) in jobs.into_iter().zip(results) {
        out[oi].trials.push((start, r));
    }
    Ok(out)
}

/// Runs `job(0..count)` on `workers` threads; results in job order.
fn parallel<T: Send>(
    count: usize,
    workers: usize,
    progress: &(dyn Fn() + Sync),
    job: impl Fn(usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<std::sync::Mutex<Option<Result<T>>>> =
        (0..count).map(|_| std::sync::Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..workers.max(1) {
            s.spawn(|| {
                loop {
                    let j = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                    if j >= count {
                        break;
                    }
                    let r = job(j);
                    if let Ok(mut slot) = results[j].lock() {
                        *slot = Some(r);
                    }
                    progress();
                }
            });
        }
    });
    results
        .into_iter()
        .map(|slot| {
            slot.into_inner()
                .map_err(|_| anyhow::anyhow!("a trial worker panicked"))?
                .ok_or_else(|| anyhow::anyhow!("a trial did not run"))?
        })
        .collect()
}

/// Route return's table: per offset, the success rate and the lateral error at rest.
pub fn return_table(summaries: &[ReturnSummary]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:>8} | {:>6} | {:>5} | {:>24} | {:>13} | {:>6} | {:>8} | {:>10}",
        "offset",
        "trials",
        "SR",
        "|lateral| mean / max (m)",
        "stopped short",
        "passed",
        "timeouts",
        "collisions"
    );
    for m in summaries {
        let abs: Vec<f64> = m.lateral_errors().iter().map(|x| x.abs()).collect();
        let mean = abs.iter().sum::<f64>() / abs.len().max(1) as f64;
        let max = abs.iter().cloned().fold(0.0, f64::max);
        let _ = writeln!(
            s,
            "{:>6.2} m | {:>6} | {:>4.0}% | {:>11.2} / {:<10.2} | {:>13} | {:>6} | {:>8} | {:>10}",
            m.offset_m,
            m.trials.len(),
            100.0 * m.success_rate(),
            mean,
            max,
            m.count(|t| t.stopped_short),
            m.count(|t| t.passed),
            m.count(|t| t.timed_out),
            m.count(|t| t.collided),
        );
    }
    s
}

fn paper_name(m: &str) -> &str {
    match m {
        "full" => "SemGeoNav (full)",
        "gradient" => "Gradient-Only",
        "ttc" => "TTC-Only",
        "apf" => "APF-Only",
        "raw" => "NoMaD (raw)",
        other => other,
    }
}

/// One cell of a table's footer row, from a method's summary.
type Cell = fn(&MethodSummary) -> String;

/// The paper's table layout: one SI/Time column pair per method, a row per trial, then the
/// average time of the successful trials and the success rate.
pub fn table(summaries: &[MethodSummary]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let width = 18;
    let _ = write!(s, "{:<18}", "");
    for m in summaries {
        let _ = write!(s, "| {:^w$}", paper_name(&m.method), w = width);
    }
    let _ = writeln!(s);
    let _ = write!(s, "{:<18}", "Sequence");
    for _ in summaries {
        let _ = write!(s, "| {:>4} {:>8}{:>5}", "SI", "Time", "");
    }
    let _ = writeln!(s);
    let rows = summaries.iter().map(|m| m.trials.len()).max().unwrap_or(0);
    for i in 0..rows {
        let _ = write!(s, "{:<18}", i + 1);
        for m in summaries {
            match m.trials.get(i) {
                Some(t) => {
                    let time = t.time_s.map_or("-".to_string(), |x| format!("{x:.2}"));
                    let why = if t.collided {
                        " (c)"
                    } else if t.timed_out {
                        " (t)"
                    } else {
                        ""
                    };
                    let _ = write!(s, "| {:>4} {:>8}{:<5}", u8::from(t.success), time, why);
                }
                None => {
                    let _ = write!(s, "| {:>18}", "");
                }
            }
        }
        let _ = writeln!(s);
    }
    let footer: [(&str, Cell); 5] = [
        ("Average time", |m| {
            m.mean_time_s
                .map_or("--".to_string(), |x| format!("{x:.2}"))
        }),
        ("SR (success rate)", |m| {
            format!("{:.0}%", 100.0 * m.success_rate)
        }),
        ("Collisions/timeout", |m| {
            format!("{} / {}", m.collisions, m.timeouts)
        }),
        ("Passed/short", |m| {
            format!("{} / {}", m.passed, m.stopped_short)
        }),
        ("Reached tolerance", |m| {
            format!("{:.0}%", 100.0 * m.reach_rate)
        }),
    ];
    for (label, cell) in footer {
        let _ = write!(s, "{label:<18}");
        for m in summaries {
            let _ = write!(s, "| {:^w$}", cell(m), w = width);
        }
        let _ = writeln!(s);
    }
    s
}

/// Exploration's table: per method, the mean collision-free time and distance walked, and
/// the collisions.
pub fn explore_table(summaries: &[MethodSummary], time_limit_s: f64) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<18}| {:>22} | {:>18} | {:>10}",
        "Method", "collision-free time (s)", "distance (m)", "collisions"
    );
    for m in summaries {
        let _ = writeln!(
            s,
            "{:<18}| {:>15.1} of {:>4.0} | {:>18.2} | {:>4} of {:<3}",
            paper_name(&m.method),
            m.mean_collision_free_s,
            time_limit_s,
            m.mean_path_length_m,
            m.collisions,
            m.trials_run
        );
    }
    s
}
